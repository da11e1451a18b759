"""The examples run (shortened) and write what they say."""

import csv
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run(script, *args, cwd):
    out = subprocess.run([sys.executable, str(EXAMPLES / script), *args], cwd=cwd,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_plot_telemetry_writes_a_png(tmp_path):
    stdout = run("plot_telemetry.py", "--seconds", "2", "--out", "t.png", cwd=tmp_path)
    png = (tmp_path / "t.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    assert "500 samples" in stdout


def test_sweep_matrix_writes_csv_and_parquet(tmp_path):
    stdout = run("sweep_matrix.py", "--engine", "serial", "--scenarios", "ideal", "--seeds",
                 "1-2", "--rates", "250", "--cycles", "1", "--out", "m", cwd=tmp_path)
    assert "2 of 2 points pass" in stdout
    rows = list(csv.DictReader(open(tmp_path / "m.csv")))
    assert [r["seed"] for r in rows] == ["1", "2"] and rows[0]["pass"] == "True"
    assert (tmp_path / "m.parquet").exists()
