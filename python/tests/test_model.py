"""`aaubot.Model` and `aaubot.Plant`: checked against independent relations, not against
themselves: M symmetric positive definite, RNEA = M qdd + V + G, IK inverted by FK, the static
ZMP at the GCoM, the plant standing still on its feet."""

import numpy as np
import pytest

import aaubot


@pytest.fixture(scope="module")
def model():
    return aaubot.Model()


@pytest.fixture(scope="module")
def posture():
    rng = np.random.default_rng(7)
    return rng.uniform(-0.3, 0.3, 19)


def test_tables(model):
    assert model.mass_kg == pytest.approx(64.2, abs=0.05)
    assert model.link_masses_kg.sum() == pytest.approx(model.mass_kg)
    assert len(model.joint_names) == 19 and len(model.link_names) == 20
    lo, hi = model.joint_limits
    assert np.all(lo < hi)
    params = model.params()
    assert len(params["joints"]) == 19


@pytest.mark.parametrize("kind,n", [("right_foot", 17), ("left_foot", 17), ("floating", 25)])
def test_mass_matrix_is_symmetric_positive_definite(model, posture, kind, n):
    m = model.mass_matrix(posture, kind=kind)
    assert m.shape == (n, n)
    np.testing.assert_allclose(m, m.T, atol=1e-12)
    assert np.linalg.eigvalsh(m).min() > 0


def test_rnea_is_m_qdd_plus_v_plus_g(model, posture):
    rng = np.random.default_rng(3)
    qd, qdd = rng.normal(size=17), rng.normal(size=17)
    tau = model.inverse_dynamics(posture, qd, qdd)
    m = model.mass_matrix(posture)
    v = model.velocity_term(posture, qd)
    g = model.gravity_term(posture)
    np.testing.assert_allclose(tau, m @ qdd + v + g, rtol=1e-9, atol=1e-9)
    # V is quadratic in the rates.
    np.testing.assert_allclose(model.velocity_term(posture, 2 * qd), 4 * v, rtol=1e-9, atol=1e-9)


def pose(rotation, origin):
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = rotation, origin
    return m


def test_ik_is_inverted_by_fk(model):
    # The gait's first posture: FK gives the foot frames (origin at the toe joints, j01 and
    # j14), the pelvis and the torso; IK must give the same angles back.
    q0 = aaubot.Plant().state()["q"]
    q0[[0, 13]] = 0.0  # toes flat, as IK assumes
    fk = model.fk(q0)
    right = pose(fk["link_rotation"][1], fk["joint_origin"][0])
    left = pose(fk["link_rotation"][13], fk["joint_origin"][13])
    pelvis = model.link_pose(q0, 7)
    q = model.ik(right, left, pelvis, fk["link_rotation"][17], (q0[17], q0[18]))
    np.testing.assert_allclose(q, q0, atol=1e-9)
    with pytest.raises(aaubot.ConfigError) as e:
        far = left.copy()
        far[0, 3] += 2.0
        model.ik(right, far, pelvis)
    assert e.value.key == "ik"
    with pytest.raises(aaubot.ConfigError) as e:
        model.ik(right, 2 * left, pelvis)
    assert e.value.key == "left_foot"


def test_static_zmp_is_the_gcom(model, posture):
    z = np.zeros(19)
    zmp = model.zmp(posture, z, z)
    gcom = model.gcom(posture)
    np.testing.assert_allclose(zmp[:2], gcom[:2], atol=1e-12)
    com = model.com(posture)
    np.testing.assert_allclose(gcom[:2], com[:2])


def test_fk_shapes_and_rotations(model, posture):
    fk = model.fk(posture)
    assert fk["link_rotation"].shape == (20, 3, 3)
    for r in fk["link_rotation"]:
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert fk["link_com"].shape == (20, 3) and fk["joint_origin"].shape == (19, 3)


def test_plant_stands_on_its_feet_holding_its_posture():
    p = aaubot.Plant()
    q0 = p.state()["q"]
    for _ in range(2000):  # 1 s at 0.5 ms, the EPOS position mode holding the first posture
        p.step(p.hold_currents(q0))
    s = p.state()
    assert p.fall() is None
    assert s["time_s"] == pytest.approx(1.0)
    # Both feet carry the robot's weight.
    assert s["foot_normal_n"].sum() == pytest.approx(64.2 * 9.81, rel=0.02)
    r = p.read()
    # The sensors sit above the soles: they carry all but the feet below them.
    fz = r["fts_force_n"][:, 2].sum()
    assert 0.85 * 64.2 * 9.81 < fz < 64.2 * 9.81
    # The actuated joints hold within 1 deg (the passive toes, j01 and j14, settle on their
    # springs).
    actuated = [j for j in range(19) if j not in (0, 13)]
    assert np.max(np.abs(s["q"] - q0)[actuated]) < np.radians(1.0)
    # step_n is n steps.
    a, b = aaubot.Plant(), aaubot.Plant()
    i = np.zeros(19)
    a.step_n(i, 10)
    for _ in range(10):
        b.step(i)
    np.testing.assert_array_equal(a.state()["q"], b.state()["q"])
