"""Many closed-loop runs: serially, on local processes, or on Ray (local or a cluster).

A *job* is one run: a configuration (as its preset JSON), a sensor seed, a control rate and a
duration. :func:`run` makes the jobs of configurations x seeds; :func:`run_jobs` runs any list
of jobs. Every engine returns the same results in the same order (each run is deterministic
and independent of the others); only ``wall_seconds`` differs from run to run.

With ``checkpoint=PATH`` every finished run is appended to a JSON Lines file at once, and a
later call with the same jobs reads it back instead of running them again: a sweep that was
interrupted (or lost a machine) resumes where it stopped.

Ray: ``address=None`` starts Ray in local mode on this machine (``workers`` CPUs); ``"auto"``
joins the cluster this machine belongs to (``ray start --head`` / ``ray start --address``);
``"ray://host:10001"`` or ``"host:6379"`` a cluster by address. A task whose worker dies is
retried (``retries`` times) and the sweep completes.
"""

from __future__ import annotations

import concurrent.futures as cf
from concurrent.futures.process import BrokenProcessPool
import csv
import hashlib
import itertools
import json
import multiprocessing
import os
import sys
import time
from dataclasses import dataclass, field

from . import _aaubot

ENGINES = ("serial", "process", "ray")

#: The Chapter 9 scenarios and Appendix E: the robustness matrix's default rows.
MATRIX_SCENARIOS = tuple(name for name, _ in _aaubot.scenarios("thesis"))


@dataclass(frozen=True)
class Job:
    """One closed-loop run.

    ``preset``: the configuration's preset JSON (``Config.to_json()``); ``seed``: the sensor
    noise seed (>= 1); ``seconds``: simulated time (``None``: 30 s, one Table 7.3 cycle);
    ``rate_hz``: the control rate; ``labels``: carried into the result unchanged (e.g. the
    grid values that made the configuration).
    """

    preset: str
    seed: int = 1
    seconds: float | None = None
    rate_hz: float = 250.0
    labels: dict = field(default_factory=dict, compare=False, hash=False)

    def key(self) -> str:
        """What identifies the run's outcome (the checkpoint's key): everything but labels."""
        text = json.dumps([self.preset, self.seed, self.seconds, self.rate_hz])
        return hashlib.sha256(text.encode()).hexdigest()[:24]


def run_job(job: Job) -> dict:
    """Runs one job; the report as ``aaubot run --json`` writes it, plus ``state_hash``,
    ``seed``, ``job_key`` and the job's labels (no telemetry: sweeps keep summaries)."""
    config = _aaubot.Config.from_json(job.preset)
    result = _aaubot.run(config, job.seconds, job.seed, job.rate_hz, telemetry=False)
    result["seed"] = job.seed
    result["job_key"] = job.key()
    result.update(job.labels)
    return result


def jobs_of(configs, seeds=None, seconds=None, rate_hz=250.0) -> list[Job]:
    """The jobs of ``configs`` x ``seeds`` (configuration-major). A configuration may be a
    ``Config``, a preset JSON text, or a ``(labels, config)`` pair as :func:`grid` makes."""
    seeds = [1] if seeds is None else list(seeds)
    jobs = []
    for index, item in enumerate(configs):
        labels, config = item if isinstance(item, tuple) else ({}, item)
        preset = config if isinstance(config, str) else config.to_json()
        for seed in seeds:
            tags = {"config_index": index, **labels}
            jobs.append(Job(preset, int(seed), seconds, float(rate_hz), tags))
    return jobs


def run(
    configs,
    seeds=None,
    seconds=None,
    engine="serial",
    address=None,
    workers=None,
    rate_hz=250.0,
    checkpoint=None,
    progress=True,
    retries=3,
) -> list[dict]:
    """Runs every configuration for every seed; one result per (configuration, seed), in
    order. See the module's text for the engines, ``address`` and ``checkpoint``."""
    jobs = jobs_of(configs, seeds, seconds, rate_hz)
    return run_jobs(jobs, engine, address, workers, checkpoint, progress, retries)


def run_jobs(
    jobs,
    engine="serial",
    address=None,
    workers=None,
    checkpoint=None,
    progress=True,
    retries=3,
) -> list[dict]:
    """Runs ``jobs`` (a list of :class:`Job`) on ``engine``; results in the jobs' order."""
    if engine not in ENGINES:
        raise _aaubot.ConfigError(f"engine {engine!r}: not one of {', '.join(ENGINES)}")
    if workers is not None and (int(workers) != workers or workers < 1):
        raise _aaubot.ConfigError(f"workers {workers!r}: a whole number >= 1")
    jobs = list(jobs)
    for job in jobs:
        # A refused configuration fails here, before any run, naming its field.
        _aaubot.Config.from_json(job.preset)
    done = _read_checkpoint(checkpoint)
    todo = [i for i, job in enumerate(jobs) if job.key() not in done]
    bar = _Progress(len(jobs), len(jobs) - len(todo), progress)
    runner = {"serial": _serial, "process": _processes, "ray": _ray}[engine]
    with _Checkpoint(checkpoint) as sink:
        for i, result in runner([jobs[i] for i in todo], workers, address, retries):
            job = jobs[todo[i]]
            done[job.key()] = result
            sink.append(job.key(), result)
            bar.step()
    bar.close()
    # Labels come from the jobs asked for, not from the checkpoint (they do not change runs).
    return [{**done[job.key()], "job_key": job.key(), **job.labels} for job in jobs]


def grid(base, axes: dict) -> list[tuple[dict, object]]:
    """Every combination of ``axes`` (key -> values, the ``Config.set`` keys) applied to
    ``base``, in ``itertools.product`` order, as ``(labels, config)`` pairs for :func:`run`."""
    keys = list(axes)
    out = []
    for values in itertools.product(*(list(axes[k]) for k in keys)):
        config = base.copy()
        for k, v in zip(keys, values):
            config.set(k, v)
        out.append((dict(zip(keys, values)), config))
    return out


def robustness_matrix(
    config=None,
    scenarios=None,
    seeds=range(1, 11),
    rates=(250.0, 400.0, 500.0),
    cycles=3,
    **engine,
) -> list[dict]:
    """The robustness matrix of ``aaubot matrix``: scenarios (default the 7 Chapter 9 ones and
    Appendix E) x seeds x control rates, ``cycles`` gait cycles each, on ``config`` (its model,
    gait and control; each scenario its own plant). A point passes when the run completes
    (``completed``: no fall, contact as planned), as the CLI's. ``engine``: :func:`run_jobs`'
    keywords. Results in (scenario, rate, seed) order, each with ``scenario``, ``rate_hz``,
    ``seed`` and ``pass``."""
    base = config if config is not None else _aaubot.Config()
    scenarios = list(MATRIX_SCENARIOS if scenarios is None else scenarios)
    jobs = []
    for name in scenarios:
        c = base.copy()
        c.set("scenario", name)
        for rate in rates:
            for seed in seeds:
                labels = {"scenario": name, "rate_hz": float(rate)}
                jobs.append(Job(c.to_json(), int(seed), cycles * c.cycle_s, float(rate), labels))
    results = run_jobs(jobs, **engine)
    for r in results:
        r["pass"] = bool(r["completed"])
    return results


#: The dysfunctional gait patterns (docs/gait-analysis.md), in the CLI's order.
PATTERNS = ("stiff-knee", "drop-foot", "trendelenburg", "antalgic", "leg-length", "crouch")


def pattern_severity(
    config=None,
    patterns=PATTERNS,
    sides=("right", "left"),
    severities=(0.25, 0.5, 0.75, 1.0),
    seeds=range(1, 4),
    rates=(250.0,),
    cycles=1,
    **engine,
) -> list[dict]:
    """The pattern-severity sweep of ``aaubot patterns``: every pattern x side x severity
    planned on ``config`` (scenario ``pattern:NAME:SIDE:SEVERITY``: Table 7.3's gait where it
    holds under the pattern, else search A's most stable variant), then walked ``cycles`` gait
    cycles at every seed and rate. A pattern no gait holds under gives one row with
    ``planned`` False and ``plan_failure`` (the reason, naming the joint and time) instead of
    runs. Results in (pattern, side, severity, rate, seed) order, each with ``pattern``,
    ``side``, ``severity``, ``planned`` and ``pass``; ``engine``: :func:`run_jobs`' keywords."""
    base = config if config is not None else _aaubot.Config()
    slots = []
    jobs = []
    for name in patterns:
        for side in sides:
            for severity in severities:
                labels = {"pattern": name, "side": side, "severity": float(severity)}
                c = base.copy()
                try:
                    # `g`: the scenario names the CLI gives (0.5, 1), not Python's 1.0.
                    c.set("scenario", f"pattern:{name}:{side}:{severity:g}")
                except _aaubot.ConfigError as e:
                    slots.append({**labels, "planned": False, "plan_failure": str(e), "pass": False})
                    continue
                for rate in rates:
                    for seed in seeds:
                        job_labels = {**labels, "rate_hz": float(rate)}
                        jobs.append(Job(c.to_json(), int(seed), cycles * c.cycle_s, float(rate), job_labels))
                        slots.append(None)
    results = iter(run_jobs(jobs, **engine))
    out = []
    for slot in slots:
        if slot is None:
            r = next(results)
            r["planned"] = True
            r["plan_failure"] = None
            r["pass"] = bool(r["completed"])
            out.append(r)
        else:
            out.append(slot)
    return out


def pattern_table(results) -> str:
    """A text table of :func:`pattern_severity` results, as ``aaubot patterns`` prints: a row
    per pattern and side, a column per severity; ``ok E`` (every run completed, E the worst
    tracking error [deg]), ``fell K/N`` or ``plan`` (no gait within the limits and margin)."""
    severities = sorted({r["severity"] for r in results})
    cells = {}
    for r in results:
        cells.setdefault((r["pattern"], r["side"], r["severity"]), []).append(r)
    rows = list(dict.fromkeys((r["pattern"], r["side"]) for r in results))
    lines = [f"{'pattern':<16}{'side':<7}" + "".join(f"{s:>11g}" for s in severities)]
    for pattern, side in rows:
        line = f"{pattern:<16}{side:<7}"
        for sev in severities:
            rs = cells.get((pattern, side, sev), [])
            if not rs:
                cell = "-"
            elif not rs[0]["planned"]:
                cell = "plan"
            elif all(r["pass"] for r in rs):
                cell = f"ok {max(r['max_tracking_error_deg_all'] for r in rs):.1f}"
            else:
                cell = f"fell {sum(not r['pass'] for r in rs)}/{len(rs)}"
            line += f"{cell:>11}"
        lines.append(line)
    return "\n".join(lines) + "\n"


def matrix_table(results) -> str:
    """A text table of :func:`robustness_matrix` results: per scenario and rate the points
    that pass, the worst tracking error [deg] and peak current [i_N]."""
    rows = {}
    for r in results:
        rows.setdefault((r["scenario"], r["rate_hz"]), []).append(r)
    lines = [f"{'scenario':<20}{'rate':>6}{'pass':>8}{'max err':>10}{'i/iN':>7}"]
    for (name, rate), rs in rows.items():
        passed = sum(r["pass"] for r in rs)
        err = max(r["max_tracking_error_deg_all"] for r in rs)
        cur = max(max(r["peak_current_over_nominal"]) for r in rs)
        lines.append(f"{name:<20}{rate:>6.0f}{passed:>4}/{len(rs):<3}{err:>10.2f}{cur:>7.2f}")
    total = sum(r["pass"] for r in results)
    lines.append(f"{total} of {len(results)} points pass")
    return "\n".join(lines) + "\n"


def flatten(result: dict) -> dict:
    """One result as flat columns for CSV / Parquet: per-joint lists as ``name[joint]``,
    nested dicts as ``name.field``, other lists and ``None`` as JSON text / empty."""
    joints = result.get("joints", [])
    flat = {}
    for k, v in result.items():
        if k == "joints":
            continue
        if isinstance(v, list) and len(v) == len(joints) and all(
            isinstance(x, (int, float, bool)) for x in v
        ):
            for j, x in zip(joints, v):
                flat[f"{k}[{j}]"] = x
        elif isinstance(v, dict):
            for f, x in v.items():
                flat[f"{k}.{f}"] = x if isinstance(x, (int, float, str, bool)) else json.dumps(x)
        elif isinstance(v, (list, tuple)):
            flat[k] = json.dumps(v)
        else:
            flat[k] = v
    return flat


def to_csv(results, path) -> None:
    """Writes results as CSV (one row per run, :func:`flatten`'s columns), whole or not at all."""
    rows = [flatten(r) for r in results]
    columns = list(dict.fromkeys(c for row in rows for c in row))

    def write(f):
        w = csv.DictWriter(f, fieldnames=columns, restval="")
        w.writeheader()
        w.writerows(rows)

    _atomic_write(path, write, newline="")


def to_parquet(results, path) -> None:
    """Writes results as Parquet (needs ``pyarrow``), whole or not at all."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as e:
        raise ImportError("to_parquet needs pyarrow: pip install 'aaubot[parquet]'") from e
    rows = [flatten(r) for r in results]
    columns = list(dict.fromkeys(c for row in rows for c in row))
    table = pa.table({c: [row.get(c) for row in rows] for c in columns})
    tmp = _partial_path(path)
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


# --- engines: each yields (index into its job list, result) as runs finish ---------------


def _serial(jobs, workers, address, retries):
    for i, job in enumerate(jobs):
        yield i, run_job(job)


def _processes(jobs, workers, address, retries):
    """A pool of spawned processes; a pool broken by a dead worker is replaced and the runs
    that had not finished are submitted again (``retries`` times)."""
    workers = int(workers or os.cpu_count() or 1)
    pending = dict(enumerate(jobs))
    for attempt in itertools.count():
        context = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
            futures = {pool.submit(run_job, job): i for i, job in pending.items()}
            try:
                for f in cf.as_completed(futures):
                    i = futures[f]
                    result = f.result()
                    del pending[i]
                    yield i, result
                return
            except BrokenProcessPool:
                if attempt >= retries:
                    raise
                print(
                    f"sweep: a worker process died; resubmitting {len(pending)} runs",
                    file=sys.stderr,
                )


def _ray(jobs, workers, address, retries):
    try:
        import ray
    except ImportError as e:
        raise ImportError("engine='ray' needs Ray: pip install 'aaubot[ray]'") from e
    started_here = not ray.is_initialized()
    if started_here:
        options = {"address": address, "log_to_driver": False, "ignore_reinit_error": True}
        if address is None:
            # Local mode: this machine only, no dashboard, a small object store (the results
            # are a few kB each).
            options.update(
                num_cpus=int(workers or os.cpu_count() or 1),
                include_dashboard=False,
                object_store_memory=100 * 1024 * 1024,
            )
        ray.init(**options)
    try:
        remote = ray.remote(max_retries=retries, num_cpus=1)(run_job)
        refs = {remote.remote(job): i for i, job in enumerate(jobs)}
        waiting = list(refs)
        while waiting:
            ready, waiting = ray.wait(waiting, num_returns=1)
            for ref in ready:
                yield refs[ref], ray.get(ref)
    finally:
        if started_here:
            ray.shutdown()


# --- checkpoint, progress, files -----------------------------------------------------------


def _read_checkpoint(path) -> dict:
    """Finished runs of an earlier call: key -> result. A torn last line (the process was
    killed while writing it) is ignored; that run is simply done again."""
    done = {}
    if path is None or not os.path.exists(path):
        return done
    with open(path, encoding="utf-8") as f:
        for line in f:
            try:
                entry = json.loads(line)
                done[entry["key"]] = entry["result"]
            except (json.JSONDecodeError, KeyError, TypeError):
                continue
    return done


class _Checkpoint:
    """Appends each finished run to the checkpoint file and flushes it at once."""

    def __init__(self, path):
        self.path = path
        self.file = None

    def __enter__(self):
        if self.path is not None:
            self.file = open(self.path, "a", encoding="utf-8")
        return self

    def append(self, key, result):
        if self.file is not None:
            self.file.write(json.dumps({"key": key, "result": result}) + "\n")
            self.file.flush()
            os.fsync(self.file.fileno())

    def __exit__(self, *exc):
        if self.file is not None:
            self.file.close()


class _Progress:
    """A progress bar on standard error: tqdm's when installed, else one rewritten line."""

    def __init__(self, total, already, enabled):
        self.total, self.done, self.enabled = total, already, bool(enabled) and total > 0
        self.start = time.monotonic()
        self.bar = None
        if self.enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, initial=already, unit="run", desc="sweep")
            except ImportError:
                self._line()

    def step(self):
        self.done += 1
        if self.bar is not None:
            self.bar.update(1)
        elif self.enabled:
            self._line()

    def _line(self):
        elapsed = time.monotonic() - self.start
        sys.stderr.write(f"\rsweep: {self.done}/{self.total} runs, {elapsed:.1f} s")
        sys.stderr.flush()

    def close(self):
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            sys.stderr.write("\n")


def _partial_path(path):
    head, tail = os.path.split(os.fspath(path))
    return os.path.join(head, f".{tail}.partial")


def _atomic_write(path, write, newline=None):
    """Writes through ``.NAME.partial`` and renames: the file is whole or absent."""
    tmp = _partial_path(path)
    try:
        with open(tmp, "w", encoding="utf-8", newline=newline) as f:
            write(f)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
