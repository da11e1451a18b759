"""Gain optimisation: CMA-ES (the ``cma`` package) over controller parameters, each candidate
judged by closed-loop runs over a set of scenarios and seeds, in parallel through
:mod:`aaubot.sweep`'s engines.

The objective (smaller is better), over every run of a candidate, with e the largest
tracking error of any run [deg] and L the mean over runs of the seconds the joints spent at
the current limit (summed over joints):

    J = e + limit_weight * L + excess_weight * max(0, e - target_deg)

and a run that does not complete (falls, or its contact pattern leaves the plan) makes the
candidate infeasible: ``J = INFEASIBLE + (the fraction of the runs' time not walked) * 100``,
so that among infeasible candidates the ones that walk longer still rank better. The defaults:
1 deg per second at the drives' current limit (Eq. 6.17) trades tracking against saturation,
and 10 per degree beyond the thesis's 2 deg target (Chapter 9) keeps a candidate from buying
less saturation with tracking worse than the thesis asks for. Both figures are in every run
report.

The parameters are searched in ``[0, 1]`` per key (linear between the bounds given, or
logarithmic for keys given as ``("log", lo, hi)``), starting from the base configuration's
values. The best configuration is written as a preset that the page and
``aaubot run --preset`` load.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

from . import _aaubot, sweep

#: Objective value of a candidate with a run that does not complete.
INFEASIBLE = 1000.0

#: The balance (Section 6.2) and posture (Eq. 6.3) gains a default tuning varies, with bounds.
DEFAULT_KEYS = {
    "control/balance/kp_rad_per_m/0": (0.0, 3.0),
    "control/balance/kp_rad_per_m/1": (0.0, 3.0),
    "control/balance/ki_rad_per_m_s/0": (0.0, 10.0),
    "control/balance/ki_rad_per_m_s/1": (0.0, 10.0),
    "control/balance/filter_time_constant_s": (0.05, 1.0),
    "control/posture/legs/rate": ("log", 20.0, 2000.0),
}


@dataclass
class Space:
    """The searched parameters: key -> (lo, hi) or ("log", lo, hi)."""

    keys: dict

    def bounds(self, key):
        spec = self.keys[key]
        log = spec[0] == "log"
        lo, hi = spec[1:] if log else spec
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi and (not log or lo > 0)):
            raise _aaubot.ConfigError(f"{key}: bounds {spec!r} are not lo < hi (lo > 0 for log)")
        return log, float(lo), float(hi)

    def to_unit(self, key, value):
        log, lo, hi = self.bounds(key)
        if log:
            return (math.log(value) - math.log(lo)) / (math.log(hi) - math.log(lo))
        return (value - lo) / (hi - lo)

    def from_unit(self, key, u):
        log, lo, hi = self.bounds(key)
        u = min(1.0, max(0.0, u))
        if log:
            return math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo)))
        return lo + u * (hi - lo)

    def config(self, base, x):
        """``base`` with the parameters at unit coordinates ``x`` (raises on a refused value)."""
        c = base.copy()
        for key, u in zip(self.keys, x):
            c.set(key, round(self.from_unit(key, u), 12))
        return c

    def start(self, base):
        return [min(1.0, max(0.0, self.to_unit(k, float(base.get(k))))) for k in self.keys]


@dataclass
class Result:
    """What a tuning found: the best configuration and its objective, the defaults' objective,
    and every evaluation (``history``: parameters, objective, per-run summaries)."""

    best: object
    best_objective: float
    baseline_objective: float
    history: list = field(default_factory=list)

    def save_preset(self, path):
        """Writes the best configuration as a preset (whole or not at all)."""
        sweep._atomic_write(path, lambda f: f.write(self.best.to_json() + "\n"))


#: The thesis's tracking target [deg] (Chapter 9: the ideal scenario within 2 deg).
TARGET_DEG = 2.0


def objective(results, limit_weight=1.0, excess_weight=10.0, target_deg=TARGET_DEG) -> float:
    """The objective of one candidate from its runs' results (see the module's text)."""
    if not results:
        raise ValueError("objective of no runs")
    if not all(r["completed"] for r in results):
        planned = [r.get("planned_seconds") or r["seconds"] for r in results]
        missing = sum(max(0.0, p - r["seconds"]) / p for r, p in zip(results, planned) if p > 0)
        return INFEASIBLE + 100.0 * missing / len(results)
    worst = max(r["max_tracking_error_deg_all"] for r in results)
    at_limit = sum(sum(r["seconds_at_limit"]) for r in results) / len(results)
    return worst + limit_weight * at_limit + excess_weight * max(0.0, worst - target_deg)


def evaluate(configs, scenarios, seeds, seconds=None, rate_hz=250.0, limit_weight=1.0,
             excess_weight=10.0, **engine):
    """The objective of each configuration over ``scenarios`` x ``seeds``, all runs of all
    candidates in one sweep (so every worker stays busy)."""
    jobs, owners = [], []
    for k, config in enumerate(configs):
        for name in scenarios:
            c = config.copy()
            c.set("scenario", name)
            run_s = seconds if seconds is not None else c.cycle_s
            for seed in seeds:
                jobs.append(sweep.Job(c.to_json(), int(seed), run_s, float(rate_hz)))
                owners.append(k)
    results = sweep.run_jobs(jobs, **engine)
    for r, job in zip(results, jobs):
        r["planned_seconds"] = job.seconds
    per = [[r for r, o in zip(results, owners) if o == k] for k in range(len(configs))]
    return [objective(rs, limit_weight, excess_weight) for rs in per], per


def tune(
    base=None,
    keys=None,
    scenarios=("ideal", "mass-to-legs"),
    seeds=(1, 2),
    seconds=None,
    rate_hz=250.0,
    generations=6,
    popsize=6,
    sigma0=0.2,
    seed=1,
    limit_weight=1.0,
    excess_weight=10.0,
    log=print,
    **engine,
) -> Result:
    """CMA-ES over ``keys`` (default :data:`DEFAULT_KEYS`) from ``base`` (default ``Config()``),
    each candidate run on ``scenarios`` x ``seeds`` for ``seconds`` (default one cycle) at
    ``rate_hz``. ``generations`` x ``popsize`` candidates plus the base; ``seed`` makes the
    search repeatable. ``engine``: :func:`aaubot.sweep.run_jobs`' keywords (``engine="process"``,
    ``workers=2``, ``engine="ray"``, ``address="auto"``, ...)."""
    try:
        import cma
    except ImportError as e:
        raise ImportError("aaubot.tune needs cma: pip install 'aaubot[tune]'") from e
    base = base if base is not None else _aaubot.Config()
    space = Space(dict(keys if keys is not None else DEFAULT_KEYS))
    for k in space.keys:
        space.bounds(k)
        base.get(k)  # an unknown key raises ConfigError naming it
    engine.setdefault("progress", False)
    weights = {"limit_weight": limit_weight, "excess_weight": excess_weight}
    (baseline,), _ = evaluate([base], scenarios, seeds, seconds, rate_hz, **weights, **engine)
    log(f"tune: defaults J = {baseline:.4f}")
    best, best_j = base, baseline
    history = [{"params": {k: base.get(k) for k in space.keys}, "objective": baseline}]
    es = cma.CMAEvolutionStrategy(
        space.start(base),
        sigma0,
        {"bounds": [0.0, 1.0], "popsize": popsize, "seed": seed, "verbose": -9},
    )
    for generation in range(generations):
        xs = es.ask()
        configs = []
        for x in xs:
            try:
                configs.append(space.config(base, x))
            except _aaubot.ConfigError as e:
                # A combination the configuration refuses (its own cross-checks): ranked last.
                log(f"tune: candidate refused: {e}")
                configs.append(None)
        valid = [c for c in configs if c is not None]
        js, _ = evaluate(valid, scenarios, seeds, seconds, rate_hz, **weights, **engine)
        it = iter(js)
        values = [next(it) if c is not None else 2 * INFEASIBLE for c in configs]
        es.tell(xs, values)
        for c, j in zip(configs, values):
            if c is None:
                continue
            history.append({"params": {k: c.get(k) for k in space.keys}, "objective": j})
            if j < best_j:
                best, best_j = c, j
        log(f"tune: generation {generation + 1}/{generations}: best J = {best_j:.4f}")
    return Result(best, best_j, baseline, history)


def validate(result_or_config, scenarios, seeds, seconds=None, rate_hz=250.0, **engine):
    """The objective of a configuration (or a :class:`Result`'s best and its base) on other
    seeds: ``{"objective": J, "runs": [...]}``."""
    config = getattr(result_or_config, "best", result_or_config)
    engine.setdefault("progress", False)
    (j,), (runs,) = evaluate([config], scenarios, seeds, seconds, rate_hz, **engine)
    return {"objective": j, "runs": runs}


def history_json(result: Result) -> str:
    """A tuning's history as JSON (for plots)."""
    return json.dumps(
        {
            "baseline_objective": result.baseline_objective,
            "best_objective": result.best_objective,
            "history": result.history,
        },
        indent=1,
    )


__all__ = [
    "DEFAULT_KEYS",
    "INFEASIBLE",
    "Result",
    "Space",
    "evaluate",
    "history_json",
    "objective",
    "tune",
    "validate",
]
