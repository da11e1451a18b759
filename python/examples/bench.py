"""Speed of the Python package: sweep throughput per engine and worker count, and the cost of
crossing from Python into Rust per `Plant.step` and per `run`. Prints JSON (medians).

    python examples/bench.py [--runs 16] [--seconds 10] [--repeats 3]
"""

import argparse
import json
import statistics
import time

import numpy as np

import aaubot
from aaubot import sweep


def timed(f, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    configs = [aaubot.Config()]
    seeds = range(1, a.runs + 1)
    out = {"runs": a.runs, "simulated_seconds_per_run": a.seconds}
    throughput = {}
    for engine, workers in [("serial", 1), ("process", 1), ("process", 2), ("ray", 1), ("ray", 2)]:
        s = timed(lambda: sweep.run(configs, seeds, a.seconds, engine=engine, workers=workers,
                                    progress=False), a.repeats)
        throughput[f"{engine}_{workers}"] = {"wall_s": round(s, 3), "runs_per_s": round(a.runs / s, 3)}
    # Ray with the cluster already up: its steady throughput without the start (a few s).
    import ray

    for workers in (1, 2):
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        s = timed(lambda: sweep.run(configs, seeds, a.seconds, engine="ray", progress=False),
                  a.repeats)
        ray.shutdown()
        throughput[f"ray-warm_{workers}"] = {"wall_s": round(s, 3), "runs_per_s": round(a.runs / s, 3)}
    for engine in ("process", "ray", "ray-warm"):
        one, two = throughput[f"{engine}_1"]["runs_per_s"], throughput[f"{engine}_2"]["runs_per_s"]
        throughput[f"{engine}_scaling_efficiency_2"] = round(two / (2 * one), 3)
    out["sweep"] = throughput

    # Plant.step from Python against the same steps in a Rust loop (step_n).
    n = 20000
    current = np.zeros(19)
    p = aaubot.Plant()
    py = timed(lambda: [p.step(current) for _ in range(n)], a.repeats) / n
    q = aaubot.Plant()
    rust = timed(lambda: q.step_n(current, n), a.repeats) / n
    out["plant_step_us"] = {"python_call": round(py * 1e6, 3), "rust_loop": round(rust * 1e6, 3),
                            "overhead": round((py - rust) * 1e6, 3)}

    # run(): the Rust loop's own time (the report's wall_seconds) against the whole call.
    def one_run(telemetry):
        t = time.perf_counter()
        r = aaubot.run(seconds=30.0, telemetry=telemetry)
        return time.perf_counter() - t, r["wall_seconds"]

    for telemetry in (False, True):
        pairs = [one_run(telemetry) for _ in range(a.repeats)]
        total = statistics.median(t for t, _ in pairs)
        inner = statistics.median(w for _, w in pairs)
        out[f"run_30s_telemetry_{str(telemetry).lower()}_s"] = {
            "call": round(total, 4), "rust_loop": round(inner, 4),
            "overhead_ms": round((total - inner) * 1e3, 2)}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
