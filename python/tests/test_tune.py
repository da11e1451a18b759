"""`aaubot.tune`: the objective, the parameter space, and a small tuning end to end (its
preset loads in Python and in the CLI and reruns to the same objective)."""

import json

import pytest

import aaubot
from aaubot import tune


def fake(completed=True, seconds=30.0, err=1.5, at_limit=(0.0, 0.2)):
    return {"completed": completed, "seconds": seconds, "max_tracking_error_deg_all": err,
            "seconds_at_limit": list(at_limit)}


def test_objective_by_hand():
    runs = [fake(err=1.5, at_limit=(0.1, 0.2)), fake(err=2.5, at_limit=(0.0, 0.1))]
    # worst error 2.5 deg + 1 deg/s x mean of (0.3, 0.1) s, no excess weight.
    assert tune.objective(runs, excess_weight=0.0) == pytest.approx(2.5 + 0.2)
    # ... + 10 per degree over the 2 deg target.
    assert tune.objective(runs, excess_weight=10.0) == pytest.approx(2.7 + 10 * 0.5)
    assert tune.objective(runs, limit_weight=10.0, excess_weight=0.0) == pytest.approx(2.5 + 2.0)
    within = [fake(err=1.9, at_limit=(0.0, 0.0))]
    assert tune.objective(within) == pytest.approx(1.9)
    fell = [fake(), dict(fake(completed=False, seconds=7.5), planned_seconds=30.0)]
    # Infeasible: one run walked a quarter of its 30 s.
    assert tune.objective(fell) == pytest.approx(tune.INFEASIBLE + 100.0 * 0.75 / 2)
    longer = [fake(), dict(fake(completed=False, seconds=15.0), planned_seconds=30.0)]
    assert tune.INFEASIBLE < tune.objective(longer) < tune.objective(fell)
    assert tune.objective(runs) < tune.INFEASIBLE


def test_space_maps_bounds_both_ways():
    s = tune.Space({"a": (0.0, 4.0), "b": ("log", 10.0, 1000.0)})
    assert s.from_unit("a", 0.25) == pytest.approx(1.0)
    assert s.from_unit("b", 0.5) == pytest.approx(100.0)
    assert s.to_unit("b", 100.0) == pytest.approx(0.5)
    assert s.from_unit("a", 1.7) == 4.0  # clipped to the bounds
    with pytest.raises(aaubot.ConfigError):
        tune.Space({"a": (1.0, 1.0)}).bounds("a")
    with pytest.raises(aaubot.ConfigError):
        tune.Space({"b": ("log", 0.0, 1.0)}).bounds("b")


def test_unknown_keys_are_refused_before_any_run():
    with pytest.raises(aaubot.ConfigError) as e:
        tune.tune(keys={"control/balance/nonsense": (0.0, 1.0)}, generations=1)
    assert e.value.key == "control/balance/nonsense"


def test_evaluate_matches_a_direct_run():
    c = aaubot.Config()
    (j,), (runs,) = tune.evaluate([c], ["ideal"], [1], seconds=2.0, progress=False)
    r = aaubot.run(c, seconds=2.0, telemetry=False)
    assert runs[0]["state_hash"] == r["state_hash"]
    e = r["max_tracking_error_deg_all"]
    assert j == pytest.approx(e + sum(r["seconds_at_limit"]) + 10 * max(0.0, e - 2.0))


def test_a_small_tuning_writes_a_preset_that_replays(cli, tmp_path):
    keys = {"control/balance/kp_rad_per_m/0": (0.0, 2.0), "control/balance/limit_rad": (0.05, 0.2)}
    result = tune.tune(keys=keys, scenarios=["ideal"], seeds=[1], seconds=2.0, generations=2,
                       popsize=3, log=lambda *_: None, engine="process", workers=2)
    assert len(result.history) == 1 + 2 * 3
    assert result.best_objective == min(h["objective"] for h in result.history)
    assert result.history[0]["objective"] == result.baseline_objective
    path = tmp_path / "tuned.json"
    result.save_preset(path)
    loaded = aaubot.Config.from_json(path.read_text())
    assert loaded == result.best
    (again,), _ = tune.evaluate([loaded], ["ideal"], [1], seconds=2.0, progress=False)
    assert again == result.best_objective
    out = cli("run", "--preset", str(path), "--seconds", "2", "--hash")
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == aaubot.run(loaded, seconds=2.0)["state_hash"]
    h = json.loads(tune.history_json(result))
    assert h["best_objective"] == result.best_objective
