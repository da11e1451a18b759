"""The robustness matrix (the thesis's Chapter 9 scenarios and Appendix E x sensor seeds x
control rates x gait cycles) from Python, on any sweep engine; results to CSV and Parquet,
resumable through a checkpoint.

    python examples/sweep_matrix.py [--engine process|ray|serial] [--workers N]
        [--address auto|HOST:PORT] [--seeds 1-10] [--rates 250,400,500] [--cycles 3]
        [--scenarios ideal,mass-to-legs] [--out matrix] [--checkpoint matrix.jsonl]

The full default matrix is 8 x 10 x 3 x 3 cycles = 240 points of 90 s simulated each (about
17 minutes on 2 cores); interrupt it and run the same command again to resume.
"""

import argparse

from aaubot import sweep


def span(text):
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(x) for x in text.split(",")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engine", default="process", choices=list(sweep.ENGINES))
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--address", default=None)
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--rates", default="250,400,500")
    ap.add_argument("--cycles", type=int, default=3)
    ap.add_argument("--scenarios", default=None, help="comma-separated (default: all 8)")
    ap.add_argument("--out", default="matrix", help="writes OUT.csv and OUT.parquet")
    ap.add_argument("--checkpoint", default=None)
    a = ap.parse_args()
    results = sweep.robustness_matrix(
        scenarios=a.scenarios.split(",") if a.scenarios else None,
        seeds=span(a.seeds),
        rates=[float(r) for r in a.rates.split(",")],
        cycles=a.cycles,
        engine=a.engine,
        workers=a.workers,
        address=a.address,
        checkpoint=a.checkpoint,
    )
    print(sweep.matrix_table(results), end="")
    sweep.to_csv(results, f"{a.out}.csv")
    try:
        sweep.to_parquet(results, f"{a.out}.parquet")
    except ImportError as e:
        print(f"(no Parquet: {e})")


if __name__ == "__main__":
    main()
