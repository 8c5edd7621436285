"""Shared fixtures: the granbub CLI binary (to compare with), a shared bed cache, the tiny case
and one CLI run of it. Under CI=true a missing wheel or binary is a failure, never a skip."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[4]

# A tiny case: a 3 cm bed, 0.02 s simulated (seconds of wall time on one thread).
TINY = {
    "geometry.width": 0.03,
    "geometry.fill_height": 0.02,
    "geometry.freeboard": 0.01,
    "cluster.width": 0.01,
    "cluster.bottom_offset": 0.005,
    "time.end_time": 0.02,
    "output.checkpoint_interval": 0.01,
}
TINY_SETS = [f"--set={k}={v}" for k, v in TINY.items()]


def in_ci() -> bool:
    return os.environ.get("CI", "").lower() in ("true", "1")


def _find_cli():
    env = os.environ.get("GRANBUB_BIN")
    if env:
        return Path(env)
    found = [REPO / "target" / p / "granbub" for p in ("debug", "release")]
    found = [p for p in found if p.is_file()]
    if found:
        return max(found, key=lambda p: p.stat().st_mtime)
    w = shutil.which("granbub")
    return Path(w) if w else None


@pytest.fixture(scope="session")
def cli() -> Path:
    p = _find_cli()
    if p is None or not p.is_file():
        msg = "the granbub binary was not found (set GRANBUB_BIN or build it: cargo build -p granbub-cli)"
        if in_ci():
            pytest.fail(msg)
        pytest.skip(msg)
    return p


@pytest.fixture(scope="session")
def cache(tmp_path_factory) -> Path:
    """One bulk-bed cache for every run of the session (the bed is settled once)."""
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="session")
def cli_run(cli, cache, tmp_path_factory) -> Path:
    """The tiny case run by the CLI on one thread."""
    out = tmp_path_factory.mktemp("cli") / "run"
    r = subprocess.run(
        [str(cli), "run", "--case", "demo", *TINY_SETS, "--threads", "1", "--cache", str(cache), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    return out


def summary(run_dir: Path) -> dict:
    return json.loads((Path(run_dir) / "summary.json").read_text())
