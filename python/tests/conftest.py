"""Shared fixtures: the `aaubot` CLI to compare against, and run comparison helpers."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def cli_path():
    """The CLI binary: $AAUBOT_BIN (cargo xtask test sets it), else one built in target/."""
    env = os.environ.get("AAUBOT_BIN")
    if env:
        return env
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    for profile in ("release", "debug"):
        p = target / profile / "aaubot"
        if p.exists():
            return str(p)
    return shutil.which("aaubot")


@pytest.fixture(scope="session")
def cli():
    path = cli_path()
    if path is None:
        pytest.fail("no aaubot binary: build it (cargo build -p aaubot-native) or set AAUBOT_BIN")

    def run(*args):
        out = subprocess.run([path, *args], capture_output=True, text=True, timeout=600)
        return out

    return run


def without_wall(result):
    """A result without what differs from run to run (the wall-clock time)."""
    return {k: v for k, v in result.items() if k != "wall_seconds"}
