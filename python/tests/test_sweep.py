"""`aaubot.sweep`: the same results serially, on processes and on Ray (local and a cluster
started here), a killed worker's runs retried, a checkpoint resumed, CSV and Parquet read back."""

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import aaubot
from aaubot import sweep
from conftest import without_wall

SECONDS = 2.0


def configs():
    c = aaubot.Config()
    return [
        ({"label": "ideal"}, c.copy()),
        ({"label": "legs"}, c.copy().set("scenario", "mass-to-legs")),
    ]


def same(a, b):
    return [without_wall(r) for r in a] == [without_wall(r) for r in b]


@pytest.fixture(scope="module")
def serial():
    """16 runs (2 configurations x 8 seeds), serially: the reference."""
    return sweep.run(configs(), seeds=range(1, 9), seconds=SECONDS, progress=False)


def test_serial_results_are_the_runs_in_order(serial):
    assert len(serial) == 16
    assert [(r["config_index"], r["seed"]) for r in serial] == [
        (i, s) for i in range(2) for s in range(1, 9)
    ]
    assert [r["label"] for r in serial[:8]] == ["ideal"] * 8
    direct = aaubot.run(configs()[1][1], seconds=SECONDS, seed=3, telemetry=False)
    assert serial[8 + 2]["state_hash"] == direct["state_hash"]
    assert serial[0]["scenario"] == "ideal" and serial[8]["scenario"] == "mass-to-legs"
    assert len({r["state_hash"] for r in serial}) == 16


def test_two_processes_give_the_same_results(serial):
    r = sweep.run(configs(), seeds=range(1, 9), seconds=SECONDS, engine="process", workers=2,
                  progress=False)
    assert same(r, serial)


def test_ray_local_mode_gives_the_same_results(serial):
    r = sweep.run(configs(), seeds=range(1, 9), seconds=SECONDS, engine="ray", workers=2,
                  progress=False)
    assert same(r, serial)


def _kill_when(find, killed, done, timeout=90.0):
    """Kills (SIGKILL) the first process `find()` names, once, until `done` is set."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and not killed and not done.is_set():
        pid = find()
        if pid:
            try:
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
            except ProcessLookupError:
                pass
            return
        time.sleep(0.02)


def _ray_task_worker():
    """A Ray worker process running a sweep task (Ray titles it `ray::run_job`)."""
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes()
            except OSError:
                continue
            if cmd.startswith(b"ray::run_job"):
                return int(d.name)
    return None


def test_a_killed_ray_worker_is_retried_and_the_sweep_completes(serial):
    killed, done = [], threading.Event()
    t = threading.Thread(target=_kill_when, args=(_ray_task_worker, killed, done))
    t.start()
    try:
        r = sweep.run(configs(), seeds=range(1, 9), seconds=SECONDS, engine="ray", workers=2,
                      progress=False)
    finally:
        done.set()
        t.join()
    assert killed, "no Ray task worker was found to kill"
    assert same(r, serial)


def test_a_killed_process_worker_is_replaced_and_the_sweep_completes(serial, tmp_path, capfd):
    import multiprocessing

    killed, done = [], threading.Event()
    checkpoint = tmp_path / "c.jsonl"

    def child():
        # Once two runs are in, the workers are busy with the others.
        kids = multiprocessing.active_children()
        busy = checkpoint.exists() and len(checkpoint.read_text().splitlines()) >= 2
        return kids[0].pid if kids and busy else None

    t = threading.Thread(target=_kill_when, args=(child, killed, done))
    t.start()
    try:
        r = sweep.run(configs(), seeds=range(1, 9), seconds=SECONDS, engine="process",
                      workers=2, progress=False, checkpoint=checkpoint)
    finally:
        done.set()
        t.join()
    assert killed
    assert "a worker process died" in capfd.readouterr().err
    assert same(r, serial)


def test_a_checkpoint_resumes_without_redoing_runs(serial, tmp_path):
    path = tmp_path / "sweep.jsonl"
    jobs = sweep.jobs_of(configs(), seeds=range(1, 9), seconds=SECONDS)
    first = sweep.run_jobs(jobs[:5], checkpoint=path, progress=False)
    assert len(path.read_text().splitlines()) == 5
    # A run torn while being written (the process was killed) is ignored and done again.
    with open(path, "a") as f:
        f.write('{"key": "' + jobs[5].key() + '", "result": {"trunc')
    calls = []
    original = sweep.run_job

    def counted(job):
        calls.append(job.key())
        return original(job)

    sweep.run_job = counted
    try:
        resumed = sweep.run_jobs(jobs, checkpoint=path, progress=False)
    finally:
        sweep.run_job = original
    assert len(calls) == 11
    assert set(calls).isdisjoint(j.key() for j in jobs[:5])
    assert same(resumed, serial)
    assert same(first, serial[:5])


def test_csv_and_parquet_read_back(serial, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    sweep.to_csv(serial, tmp_path / "s.csv")
    sweep.to_parquet(serial, tmp_path / "s.parquet")
    rows = list(csv.DictReader(open(tmp_path / "s.csv")))
    table = pq.read_table(tmp_path / "s.parquet").to_pylist()
    assert len(rows) == len(table) == 16
    joint = serial[0]["joints"][3]
    col = f"max_tracking_error_deg[{joint}]"
    for row, back, r in zip(rows, table, serial):
        assert float(row[col]) == r["max_tracking_error_deg"][3] == back[col]
        assert row["state_hash"] == back["state_hash"] == r["state_hash"]
        assert back["phase_seconds.double_support"] == r["phase_seconds"]["double_support"]
    assert not list(tmp_path.glob(".*.partial"))


def test_bad_sweeps_are_refused_before_any_run():
    with pytest.raises(aaubot.ConfigError):
        sweep.run(configs(), engine="spark")
    with pytest.raises(aaubot.ConfigError):
        sweep.run(configs(), workers=0, engine="process")
    with pytest.raises(aaubot.ConfigError) as e:
        sweep.run_jobs([sweep.Job('{"control": {"balance": {"limit_rad": -1}}}')])
    assert e.value.key == "control"


def test_grid_is_the_product_of_its_axes():
    g = sweep.grid(aaubot.Config(), {
        "control/balance/kp_rad_per_m/0": [0.5, 1.0],
        "scenario": ["ideal", "mass-to-legs", "coulomb-plus10"],
    })
    assert len(g) == 6
    labels, c = g[5]
    assert labels == {"control/balance/kp_rad_per_m/0": 1.0, "scenario": "coulomb-plus10"}
    assert c.get("control/balance/kp_rad_per_m/0") == 1.0 and c.scenario == "coulomb-plus10"


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def ray_cluster():
    """A Ray cluster of two nodes on this machine: a head, and a second worker node joining it
    by address (one CPU each), stopped afterwards."""
    ray_cli = str(Path(sys.executable).parent / "ray")
    port = _free_port()
    common = ["--num-cpus=1", "--object-store-memory=100000000", "--disable-usage-stats"]
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    subprocess.run([ray_cli, "start", "--head", f"--port={port}", "--include-dashboard=false",
                    *common], check=True, env=env, capture_output=True, timeout=180)
    try:
        subprocess.run([ray_cli, "start", f"--address=127.0.0.1:{port}", *common], check=True,
                       env=env, capture_output=True, timeout=180)
        yield port
    finally:
        subprocess.run([ray_cli, "stop", "--force"], env=env, capture_output=True, timeout=180)


def test_a_ray_cluster_by_address_gives_the_same_results(serial, ray_cluster):
    import ray

    ray.init(address="auto", log_to_driver=False)
    try:
        alive = [n for n in ray.nodes() if n["Alive"]]
        assert len(alive) == 2
        assert ray.cluster_resources()["CPU"] == 2
    finally:
        ray.shutdown()
    r = sweep.run(configs(), seeds=range(1, 9), seconds=SECONDS, engine="ray", address="auto",
                  progress=False)
    assert same(r, serial)
    # And by the head's address.
    r2 = sweep.run(configs()[:1], seeds=[1, 2], seconds=SECONDS, engine="ray",
                   address=f"127.0.0.1:{ray_cluster}", progress=False)
    assert same(r2, serial[:2])


def test_the_pattern_severity_sweep_agrees_with_the_cli_on_any_engine(cli):
    """The ready pattern-severity sweep: a pattern that walks (stiff knee right 0.5) and one no
    gait holds under (crouch right 0.5), seeds 1-2; the same on 2 processes as serially, and
    the same verdicts, errors and tracking errors as ``aaubot patterns``."""
    kw = dict(patterns=("stiff-knee", "crouch"), sides=("right",), severities=(0.5,), seeds=(1, 2))
    serial = sweep.pattern_severity(**kw)
    assert [without_wall(r) for r in sweep.pattern_severity(engine="process", workers=2, **kw)] == [
        without_wall(r) for r in serial
    ]
    cells = {(r["pattern"], r["severity"]): r for r in serial}
    sk = [r for r in serial if r["pattern"] == "stiff-knee" and r["severity"] == 0.5]
    assert len(sk) == 2 and all(r["planned"] and r["pass"] for r in sk)
    assert [r["seed"] for r in sk] == [1, 2]
    crouch = cells[("crouch", 0.5)]
    assert not crouch["planned"] and "search A" in crouch["plan_failure"]
    out = cli(
        "patterns", "--patterns", "stiff-knee,crouch", "--sides", "right", "--severities", "0.5",
        "--seeds", "1,2", "--json", "-",
    )
    assert out.returncode == 0, out.stderr
    points = {(p["pattern"], p["severity"]): p for p in json.loads(out.stdout)}
    for (pattern, severity), p in points.items():
        rs = [r for r in serial if r["pattern"] == pattern and r["severity"] == severity]
        if p["runs"]:
            assert [r["completed"] for r in rs] == [q["pass"] for q in p["runs"]]
            for r, q in zip(rs, p["runs"]):
                assert abs(r["max_tracking_error_deg_all"] - q["max_tracking_error_deg"]) < 1e-9
        else:
            assert not rs[0]["planned"] and p["plan_failure"] in rs[0]["plan_failure"]
    table = sweep.pattern_table(serial)
    assert "stiff-knee" in table and "ok" in table and "plan" in table
