"""`aaubot.run` against `aaubot run`: the same state hash and the same report."""

import json

import numpy as np
import pytest

import aaubot
from conftest import without_wall

CASES = [
    ("ideal", [], 1, 250.0, 3.0),
    ("ideal", ["control/balance/kp_rad_per_m/1=3.1"], 1, 250.0, 3.0),
    ("mass-to-legs", [], 2, 400.0, 2.0),
    ("gear-stiff-x10", ["control/posture/legs/rate=150"], 3, 500.0, 2.0),
    ("push-y-ssp", [], 1, 250.0, 2.0),
]


def config_of(scenario, sets):
    c = aaubot.Config()
    c.set("scenario", scenario)
    for s in sets:
        k, v = s.split("=")
        c.set(k, v)
    return c


@pytest.mark.parametrize("scenario,sets,seed,rate,seconds", CASES)
def test_hash_and_report_equal_the_cli(cli, tmp_path, scenario, sets, seed, rate, seconds):
    config = config_of(scenario, sets)
    preset = tmp_path / "p.json"
    preset.write_text(config.to_json())
    report = tmp_path / "r.json"
    args = ["run", "--preset", str(preset), "--seconds", str(seconds), "--seed", str(seed)]
    args += ["--rate", str(rate), "--hash", "--json", str(report)]
    out = cli(*args)
    assert out.returncode == 0, out.stderr
    cli_hash = out.stdout.strip().splitlines()[-1].split()[-1]
    py = aaubot.run(config, seconds=seconds, seed=seed, rate_hz=rate)
    assert py["state_hash"] == cli_hash
    cli_report = json.loads(report.read_text())
    py_report = {k: v for k, v in py.items() if k not in ("state_hash", "telemetry")}
    assert without_wall(py_report) == without_wall(cli_report)


def test_the_hash_depends_on_the_configuration():
    a = aaubot.run(seconds=1.0, telemetry=False)["state_hash"]
    b = aaubot.run(config_of("ideal", ["control/balance/kp_rad_per_m/1=3.1"]), seconds=3.0)
    c = aaubot.run(seconds=1.0, seed=2, telemetry=False)["state_hash"]
    assert a != c
    assert b["state_hash"] != aaubot.run(seconds=3.0, telemetry=False)["state_hash"]


def test_telemetry_columns_match_the_csv(cli, tmp_path):
    csv_path = tmp_path / "t.csv"
    out = cli("run", "--seconds", "1", "--csv", str(csv_path))
    assert out.returncode == 0, out.stderr
    header = csv_path.read_text().splitlines()[0].split(",")
    tel = aaubot.run(seconds=1.0)["telemetry"]
    assert list(tel) == header
    rows = np.genfromtxt(csv_path, delimiter=",", skip_header=1, dtype=float)
    assert rows.shape[0] == len(tel["t_s"]) == 250
    # The CSV rounds (4-6 significant digits); the arrays are the full values.
    for name in ("t_s", "j04_right_knee_pitch_rad", "j04_right_knee_pitch_current_a", "margin_m"):
        col = header.index(name)
        np.testing.assert_allclose(rows[:, col], tel[name], rtol=1e-4, atol=1e-5)
    assert set(np.unique(tel["phase"])) <= {0.0, 1.0, 2.0}
    assert set(np.unique(tel["phase_plan"])) <= {0.0, 1.0, 2.0}


def test_the_run_releases_the_gil():
    import threading
    import time

    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(1)
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    start = time.monotonic()
    aaubot.run(seconds=4.0, telemetry=False)
    elapsed = time.monotonic() - start
    stop.set()
    t.join()
    # With the GIL held the counter could not tick at all during the run.
    assert len(ticks) > 0.2 * elapsed / 0.001


@pytest.mark.parametrize(
    "call,key",
    [
        (lambda: aaubot.Config().set("control/balance/kp_rad_per_m/1", -1), "control/balance/kp_rad_per_m/1"),
        (lambda: aaubot.Config().set("control/nonsense", 1), "control/nonsense"),
        (lambda: aaubot.Config().set("scenario", "moonwalk"), "scenario"),
        (lambda: aaubot.Config().set("gait.step_length_m", "nan"), "gait.step_length_m"),
        (lambda: aaubot.Config('{"control": {"balance": {"limit_rad": -3}}}'), "control"),
        (lambda: aaubot.Config.from_json("{not json"), "preset"),
        (lambda: aaubot.Config('{"gait": {"step_length_m": 50}}'), "gait"),
        (lambda: aaubot.run(seconds=-1), "seconds"),
        (lambda: aaubot.run(rate_hz=20.0), "rate_hz"),
        (lambda: aaubot.run(seed=0), "seed"),
        (lambda: aaubot.run(aaubot.Config().set("scenario", "walk")), "scenario"),
        (lambda: aaubot.search("z"), "grid"),
        (lambda: aaubot.Model().com(np.zeros(18)), "q"),
        (lambda: aaubot.Model().com(np.full(19, np.nan)), "q"),
        (lambda: aaubot.Plant().step(np.zeros(3)), "current_a"),
        (lambda: aaubot.Plant(dt_s=-1.0), "dt_s"),
        (lambda: aaubot.Model().mass_matrix(np.zeros(19), kind="wobbly"), "kind"),
    ],
)
def test_bad_input_raises_config_error_naming_the_field(call, key):
    with pytest.raises(aaubot.ConfigError) as e:
        call()
    assert e.value.key == key
    assert isinstance(e.value, ValueError)


def test_a_refused_set_leaves_the_configuration_untouched():
    c = aaubot.Config()
    before = c.to_json()
    with pytest.raises(aaubot.ConfigError):
        c.set("control/balance/limit_rad", "-1")
    assert c.to_json() == before
    assert aaubot.Config.from_json(before) == c


def test_config_round_trips_and_pickles():
    import pickle

    c = aaubot.Config().set("control/balance/ki_rad_per_m_s/0", 4.5).set("scenario", "mass-to-legs")
    assert c.get("control/balance/ki_rad_per_m_s/0") == 4.5
    assert c.scenario == "mass-to-legs"
    assert aaubot.Config.from_json(c.to_json()) == c
    assert pickle.loads(pickle.dumps(c)) == c
    assert c.copy() == c and c.copy() is not c


def test_search_b_as_the_cli(cli, tmp_path):
    s = aaubot.search("b", threads=2)
    path = tmp_path / "b.json"
    out = cli("search", "--grid", "b", "--json", str(path))
    assert out.returncode == 0, out.stderr
    ref = json.loads(path.read_text())
    assert len(s["variants"]) == 693
    assert s["valid_count"] == ref["valid"] == 195
    assert s["best"]["params"]["pelvis_y_factor"] == 1.12
    assert s["best"]["index"] == ref["best"]["index"]
    assert s["best"]["min_margin_m"] == ref["best"]["min_margin_m"]
    assert [v["valid"] for v in s["variants"]] == [v["valid"] for v in ref["variants"]]
    one = aaubot.search("b", threads=1)
    assert [v["min_margin_m"] for v in one["variants"]] == [v["min_margin_m"] for v in s["variants"]]


def test_set_takes_python_and_numpy_values():
    c = aaubot.Config()
    c.set("control/balance/limit_rad", np.float64(0.123456789012345))
    assert c.get("control/balance/limit_rad") == 0.123456789012345
    c.set("control/filter/substeps", np.int64(3))
    assert c.get("control/filter/substeps") == 3
    c.set("control/filter/initial_covariance", 1e-11)
    assert c.get("control/filter/initial_covariance") == 1e-11
    c.set("frames", True)
    assert c.get("frames") is True
    with pytest.raises(aaubot.ConfigError):
        c.set("control/filter/substeps", 2.5)
