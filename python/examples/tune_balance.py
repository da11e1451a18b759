"""Tunes the balance and leg posture gains with CMA-ES and validates the result on seeds the
tuning did not see; writes the best configuration as a preset for the page and the CLI.

    python examples/tune_balance.py [--engine process|ray|serial] [--workers N]
        [--address ADDR] [--generations G] [--popsize P] [--out tuned_preset.json]

The objective (aaubot.tune): worst tracking error [deg] + 1 deg per second the drives spend at
their current limit (mean over runs); a run that falls makes the candidate infeasible.
Tuned on `ideal` and `mass-to-torso` (the heavy-torso perturbation of Section 9.2.2) at
250 Hz, sensor seeds 1-2, one 30 s cycle each; validated on seeds 3-6.
"""

import argparse
import json
import time

import aaubot
from aaubot import tune

SCENARIOS = ["ideal", "mass-to-torso"]
TUNE_SEEDS = [1, 2]
VALIDATION_SEEDS = [3, 4, 5, 6]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", default="process", choices=["serial", "process", "ray"])
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--address", default=None)
    ap.add_argument("--generations", type=int, default=6)
    ap.add_argument("--popsize", type=int, default=6)
    ap.add_argument("--out", default="tuned_preset.json")
    ap.add_argument("--history", default=None, help="write every evaluation as JSON here")
    a = ap.parse_args()
    engine = {"engine": a.engine, "workers": a.workers, "address": a.address}
    start = time.monotonic()
    result = tune.tune(scenarios=SCENARIOS, seeds=TUNE_SEEDS, generations=a.generations,
                       popsize=a.popsize, **engine)
    took = time.monotonic() - start
    result.save_preset(a.out)
    if a.history:
        with open(a.history, "w") as f:
            f.write(tune.history_json(result))
    base = tune.validate(aaubot.Config(), SCENARIOS, VALIDATION_SEEDS, **engine)
    best = tune.validate(result, SCENARIOS, VALIDATION_SEEDS, **engine)
    summary = {
        "scenarios": SCENARIOS,
        "tune_seeds": TUNE_SEEDS,
        "validation_seeds": VALIDATION_SEEDS,
        "evaluations": len(result.history),
        "tuning_seconds": round(took, 1),
        "tuned": {k: result.best.get(k) for k in tune.DEFAULT_KEYS},
        "defaults": {k: aaubot.Config().get(k) for k in tune.DEFAULT_KEYS},
        "objective_tuning_seeds": {"defaults": result.baseline_objective,
                                   "tuned": result.best_objective},
        "objective_validation_seeds": {"defaults": base["objective"], "tuned": best["objective"]},
        "worst_error_deg_validation": {
            "defaults": max(r["max_tracking_error_deg_all"] for r in base["runs"]),
            "tuned": max(r["max_tracking_error_deg_all"] for r in best["runs"]),
        },
        "seconds_at_limit_validation_mean": {
            "defaults": sum(sum(r["seconds_at_limit"]) for r in base["runs"]) / len(base["runs"]),
            "tuned": sum(sum(r["seconds_at_limit"]) for r in best["runs"]) / len(best["runs"]),
        },
    }
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
