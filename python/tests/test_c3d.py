"""The C3D files of `aaubot export c3d` (issue 19) read back by ezc3d, the reference C++ reader
gait-lab tools build on: marker names, frame count and rate, the force platforms' forces
summing to the robot's weight in double support, their CoP under the feet, and the events."""

import ezc3d
import numpy as np
import pytest

PLUG_IN_GAIT_LOWER = [
    "LASI", "RASI", "LPSI", "RPSI",
    "LTHI", "LKNE", "LTIB", "LANK", "LHEE", "LTOE",
    "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE",
]


@pytest.fixture(scope="module", params=["ideal", "pattern:stiff-knee:right:0.5"])
def recording(request, cli, tmp_path_factory):
    path = tmp_path_factory.mktemp("c3d") / "walk.c3d"
    out = cli("export", "c3d", "--scenario", request.param, "-o", str(path))
    assert out.returncode == 0, out.stderr
    return request.param, ezc3d.c3d(str(path), extract_forceplat_data=True), out.stderr


def test_markers_frames_and_rate(recording):
    scenario, c, _ = recording
    assert c["parameters"]["POINT"]["LABELS"]["value"] == PLUG_IN_GAIT_LOWER
    assert c["parameters"]["POINT"]["UNITS"]["value"] == ["mm"]
    assert c["header"]["points"]["frame_rate"] == 250.0
    # One 30 s cycle at the 250 Hz control rate.
    assert c["data"]["points"].shape == (4, 16, 7500)
    pts = c["data"]["points"][:3]
    assert np.isfinite(pts).all()
    # Anatomy: the ASIS above the knees, the knees above the ankles, the heels behind the toes.
    z = dict(zip(PLUG_IN_GAIT_LOWER, pts[2].mean(axis=1)))
    x = dict(zip(PLUG_IN_GAIT_LOWER, pts[0].mean(axis=1)))
    for s in "LR":
        assert z[s + "ASI"] > z[s + "KNE"] > z[s + "ANK"] > z[s + "HEE"] > 0
        assert x[s + "HEE"] < x[s + "TOE"]
    # The robot walks forward: Table 7.3's 0.01 m/s for the 30 s cycle.
    pelvis_x = pts[0, :4].mean(axis=0)
    assert 250 < pelvis_x[-1] - pelvis_x[0] < 350


def test_platform_forces_carry_the_robot_in_double_support(recording):
    scenario, c, _ = recording
    # The body mass the file gives (Table 5.4 corrected: 64.2 kg).
    mass = c["parameters"]["PROCESSING"]["Bodymass"]["value"][0]
    assert abs(mass - 64.2) < 1e-3
    weight = mass * 9.82  # the model's gravity (g in Aalborg)
    plates = c["data"]["platform"]
    assert len(plates) == 2
    fz = plates[0]["force"][2] + plates[1]["force"][2]
    t = np.arange(fz.size) / 250.0 + 1 / 250.0
    # Mid double support (the first, 1.5-4.5 s; the second, 16.5-19.5 s): the robot moves
    # slowly, so the plates carry its weight (force on the plates: down, negative z).
    for lo, hi in [(1.5, 4.5), (16.5, 19.5)]:
        window = (t > lo) & (t < hi)
        mean = -fz[window].mean()
        assert abs(mean - weight) < 0.01 * weight, (scenario, lo, mean, weight)


def test_cop_lies_under_the_loaded_foot(recording):
    scenario, c, _ = recording
    pts = c["data"]["points"][:3]
    labels = PLUG_IN_GAIT_LOWER
    for plate, side in [(0, "R"), (1, "L")]:
        p = c["data"]["platform"][plate]
        loaded = -p["force"][2] > 200.0
        cop = p["center_of_pressure"][:, loaded]
        heel = pts[:, labels.index(side + "HEE"), loaded]
        toe = pts[:, labels.index(side + "TOE"), loaded]
        # Along the foot, between heel and toe (with the sole's 4 cm past each marker) and
        # within 10 cm of its line sideways.
        assert (cop[0] > heel[0] - 40).all() and (cop[0] < toe[0] + 60).all(), scenario
        assert (abs(cop[1] - 0.5 * (heel[1] + toe[1])) < 100).all(), scenario


def test_events_are_the_gait_events(recording):
    scenario, c, stderr = recording
    ev = c["parameters"]["EVENT"]
    labels, contexts = ev["LABELS"]["value"], ev["CONTEXTS"]["value"]
    times = np.asarray(ev["TIMES"]["value"])[1]
    assert ev["USED"]["value"][0] == len(labels) >= 3
    assert set(labels) <= {"Foot Strike", "Foot Off"}
    assert set(contexts) <= {"Left", "Right"}
    # In a cycle: the right foot lifts first (after the first double support, 6 s), then
    # strikes near 15 s; the left lifts near 21 s.
    assert (contexts[0], labels[0]) == ("Right", "Foot Off")
    assert 5.5 < times[0] < 7.5
    assert (contexts[1], labels[1]) == ("Right", "Foot Strike")
    assert 14.0 < times[1] < 16.5
    assert "events" in stderr and "kB" in stderr


def test_export_refuses_bad_arguments(cli, tmp_path):
    out = cli("export", "c3d", "--scenario", "ideal")
    assert out.returncode != 0 and "-o FILE" in out.stderr
    out = cli("export", "c3d", "--scenario", "pattern:limp:right:0.5", "-o", str(tmp_path / "x.c3d"))
    assert out.returncode != 0 and "unknown" in out.stderr
    assert not (tmp_path / "x.c3d").exists()
    out = cli("export", "c3d", "--cycles", "9", "-o", str(tmp_path / "x.c3d"))
    assert out.returncode != 0 and "cycles" in out.stderr


def test_opensim_trc_and_mot_agree_with_the_c3d(cli, tmp_path):
    """The `.trc` markers are the C3D's in OpenSim's axes (X forward, Y up, Z right); the
    `.mot` forces carry the weight in double support and put the CoP under the feet."""
    paths = {k: tmp_path / f"walk.{k}" for k in ("c3d", "trc", "mot")}
    for k, p in paths.items():
        out = cli("export", k, "--scenario", "ideal", "-o", str(p))
        assert out.returncode == 0, out.stderr
    c = ezc3d.c3d(str(paths["c3d"]))
    pts = c["data"]["points"][:3]  # (xyz, marker, frame), mm
    lines = paths["trc"].read_text().splitlines()
    assert lines[0].startswith("PathFileType\t4\t(X/Y/Z)")
    rate, _, frames, markers, units = lines[2].split("\t")[:5]
    assert (float(rate), int(frames), int(markers), units) == (250.0, 7500, 16, "mm")
    assert [n for n in lines[3].split("\t")[2:] if n] == PLUG_IN_GAIT_LOWER
    trc = np.loadtxt(paths["trc"], skiprows=5)
    assert trc.shape == (7500, 2 + 3 * 16)
    assert np.allclose(trc[:, 1], np.arange(7500) / 250.0)
    xyz = trc[:, 2:].reshape(7500, 16, 3)
    assert np.allclose(xyz[:, :, 0], pts[0].T, atol=1e-3)
    assert np.allclose(xyz[:, :, 1], pts[2].T, atol=1e-3)
    assert np.allclose(xyz[:, :, 2], -pts[1].T, atol=1e-3)

    text = paths["mot"].read_text().splitlines()
    end = text.index("endheader")
    names = text[end + 1].split("\t")
    mot = np.loadtxt(paths["mot"], skiprows=end + 2)
    assert mot.shape == (7500, 19) and names[0] == "time"
    col = {n: mot[:, i] for i, n in enumerate(names)}
    t = col["time"]
    weight = 64.2 * 9.82
    for lo, hi in [(1.5, 4.5), (16.5, 19.5)]:
        w = (t > lo) & (t < hi)
        vertical = col["ground_force_r_vy"][w] + col["ground_force_l_vy"][w]
        assert abs(vertical.mean() - weight) < 0.01 * weight
    # Mid right swing (8-13 s: the left foot stands): the left CoP lies between the left heel
    # and toe, on the ground; the swinging right foot carries nothing.
    w = (t > 8) & (t < 13)
    heel, toe = PLUG_IN_GAIT_LOWER.index("LHEE"), PLUG_IN_GAIT_LOWER.index("LTOE")
    cop_x = col["ground_force_l_px"][w] * 1000
    assert (cop_x > xyz[w, heel, 0] - 40).all() and (cop_x < xyz[w, toe, 0] + 60).all()
    assert np.allclose(col["ground_force_l_py"][w], 0.0)
    assert np.allclose(col["ground_force_r_vy"][w], 0.0)
