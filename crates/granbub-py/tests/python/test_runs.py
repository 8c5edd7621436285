"""Cases and runs from Python: the same derived numbers and the same state_hash as the CLI,
results read back, and Ctrl-C (SIGINT) during a run leaves a checkpoint that `granbub resume`
continues bit for bit."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import granbub
from conftest import TINY, TINY_SETS, summary


def test_case_check_equals_granbub_check(cli):
    case = granbub.Case.builtin("demo").set(**TINY).set(**{"cluster.d_star": 2})
    r = subprocess.run(
        [str(cli), "check", "--case", "demo", *TINY_SETS, "--set=cluster.d_star=2", "--json"],
        capture_output=True, text=True, timeout=60,
    )
    assert r.returncode == 0, r.stderr
    mine, theirs = case.check(), json.loads(r.stdout)
    # Every number both report is the same (the wall-time estimate depends on the machine).
    common = set(mine) & set(theirs) - {"estimated_wall_seconds"}
    assert {"particles", "particles_cluster", "dt", "d_star", "drho_star", "w_star", "u_over_umf",
            "re_b_sim", "ar_b_sim", "cells", "steps", "u_c_star_model", "analytic_regime", "case", "gas"} <= common
    assert {k: mine[k] for k in common} == {k: theirs[k] for k in common}
    assert mine["d_star"] == 2.0
    assert case["cluster.d_star"] == 2.0 and case.name == "demo"
    # The other ways to say the same override, and a case file round trip.
    assert granbub.Case.builtin("demo").set(**TINY).set("cluster.d_star", 2) == case
    assert granbub.Case.builtin("demo").set(**TINY).set(cluster={"d_star": 2}) == case
    assert granbub.Case.from_toml(case.to_toml()) == case
    assert granbub.Case.builtin("demo").set(**{"gas.enabled": False}).check()["gas"] is False


def test_python_run_gives_the_cli_state_hash(cli_run, cache, tmp_path):
    seen = []
    case = granbub.Case.builtin("demo").set(**TINY)
    # A Python thread keeps running while the simulation runs: the GIL is released.
    ticks, done = [0], threading.Event()

    def tick():
        while not done.is_set():
            ticks[0] += 1
            time.sleep(0.001)

    t = threading.Thread(target=tick)
    t.start()
    t0 = time.monotonic()
    try:
        run = granbub.run(case, out=tmp_path / "py", threads=1, cache=cache, progress=seen.append, log=False, figures=False)
    finally:
        done.set()
        t.join()
    wall = time.monotonic() - t0
    assert ticks[0] > 100 * wall, (ticks[0], wall)
    assert isinstance(run, granbub.Run)
    s = run.summary
    cli = summary(cli_run)
    assert s["state_hash"] == cli["state_hash"]
    assert s["steps"] == cli["steps"] and s["regime"] == cli["regime"]
    assert seen and all(isinstance(p, granbub.Progress) for p in seen)
    assert seen[-1].end_time == TINY["time.end_time"]
    assert all(a.time <= b.time for a, b in zip(seen, seen[1:]))
    # cluster.csv by its header (pandas or numpy columns).
    header = (run.dir / "cluster.csv").read_text().splitlines()[0].split(",")
    cl = run.clusters
    assert list(cl.keys()) == header
    assert len(np.asarray(cl["time"])) == len((run.dir / "cluster.csv").read_text().strip().splitlines()) - 1
    cols = granbub.read_csv(run.dir / "cluster.csv", frame=False)
    assert list(cols) == header and cols["centroid_y"].dtype == np.float64
    # VTK frames: positions, radii, phases, velocities.
    frames = list(run.frames())
    assert len(frames) >= 2 and frames[0].time == 0.0
    f = frames[-1]
    n = s["particles"]
    assert f.position.shape == (n, 3) and f.velocity.shape == (n, 3)
    assert f.radius.shape == (n,) and f.phase.shape == (n,)
    assert int((f.phase == 1).sum()) == s["particles_cluster"]
    assert np.all(f.radius > 0) and np.allclose(f.arrays["diameter"], 2 * f.radius)
    w = case["geometry.width"]
    assert np.all((f.position[:, 0] > 0) & (f.position[:, 0] < w))
    # Gas fields on the grid.
    g = run.gas()
    nx, ny, nz = g.cells
    assert g["eps"].shape == (nz, ny, nx) and g["u"].shape == (nz, ny, nx, 3)
    assert np.all((g["eps"] > 0.0) & (g["eps"] <= 1.0)) and g["eps"].min() < 0.9
    assert g.time == pytest.approx(f.time)
    assert run.gas(0.0).time == 0.0
    # Strip snapshots.
    strips = run.strips()
    assert strips and strips[0].x.shape == strips[0].phase.shape
    assert "state" in repr(run)
    # granbub.resume extends the finished run from its last checkpoint.
    assert run.checkpoints
    longer = granbub.resume(run.dir, end_time=0.025, threads=1, progress=False, log=False, figures=False)
    s2 = longer.summary
    assert s2["resumes"] == 1 and s2["simulated_time"] >= 0.025 > s["simulated_time"]
    assert s2["steps"] > s["steps"] and s2["state_hash"] != s["state_hash"]
    with pytest.raises(ValueError, match="case.toml"):
        granbub.resume(tmp_path / "not-a-run", progress=False, log=False)


SIGINT_SCRIPT = textwrap.dedent(
    """
    import json, sys
    import granbub
    case = granbub.Case.builtin("demo").set(**json.loads(sys.argv[3]))
    def progress(p):
        print("PROGRESS", p.time, flush=True)
    try:
        granbub.run(case, out=sys.argv[1], threads=1, cache=sys.argv[2], progress=progress, figures=False)
    except granbub.RunInterrupted as e:
        assert isinstance(e, KeyboardInterrupt)
        print("INTERRUPTED", e.checkpoint, e.time, flush=True)
        sys.exit(130)
    print("FINISHED", flush=True)
    """
)


def test_sigint_leaves_a_checkpoint_that_granbub_resume_continues(cli, cli_run, cache, tmp_path):
    out = tmp_path / "interrupted"
    p = subprocess.Popen(
        [sys.executable, "-c", SIGINT_SCRIPT, str(out), str(cache), json.dumps(TINY)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        for line in p.stdout:
            if line.startswith("PROGRESS"):
                p.send_signal(signal.SIGINT)
                break
        rest, err = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, (rest, err)
    assert "INTERRUPTED" in rest and "FINISHED" not in rest
    ckpts = list((out / "checkpoints").glob("*.ckpt"))
    assert ckpts, "no checkpoint written"
    assert not (out / "summary.json").exists()
    r = subprocess.run([str(cli), "resume", str(out), "--threads", "1"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    s = summary(out)
    assert s["state_hash"] == summary(cli_run)["state_hash"]
    assert s["resumes"] == 1
    assert granbub.open_run(out).summary["state_hash"] == s["state_hash"]


def test_automatic_progress_uses_tqdm_or_stderr_lines(capsys, monkeypatch):
    from granbub._case import _AutoProgress

    p = granbub.Progress(time=0.0, end_time=0.02, particle_steps_per_second=4e6, eta_seconds=3.0,
                         centroid_y=0.0101, coherence=1.0)
    auto = _AutoProgress()
    assert auto._tqdm is not None, "tqdm is in .ci/python-requirements.txt"
    auto(p)
    auto(p._replace(time=0.01))
    assert auto.bar.n == 0.01 and auto.bar.total == 0.02
    auto.close()
    plain = _AutoProgress()
    plain._tqdm = None
    plain(p)
    plain(p._replace(time=0.01))  # within 10 s of the last line: quiet
    err = capsys.readouterr().err
    assert "t = 0.000/0.02 s, 4.00e+06 particle-steps/s, centroid 10.1 mm, coherence 1.00" in err
    assert "t = 0.010" not in err


PREPARING_SCRIPT = textwrap.dedent(
    """
    import json, sys, time
    import granbub
    case = granbub.Case.builtin("demo").set(**json.loads(sys.argv[3]))
    def log(m):
        print("LOG", m, flush=True)
    try:
        granbub.run(case, out=sys.argv[1], threads=1, cache=sys.argv[2], log=log, progress=False, figures=False)
    except granbub.RunInterrupted:
        print("CHECKPOINTED", flush=True)
        sys.exit(3)
    except KeyboardInterrupt as e:
        print("STOPPED", e, flush=True)
        sys.exit(130)
    print("FINISHED", flush=True)
    """
)


def test_sigint_during_the_bed_preparation_stops_promptly(tmp_path):
    out = tmp_path / "prep"
    p = subprocess.Popen(
        [sys.executable, "-c", PREPARING_SCRIPT, str(out), str(tmp_path / "fresh-cache"), json.dumps(TINY)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        for line in p.stdout:
            if line.startswith("LOG settling the bulk bed"):
                t0 = time.monotonic()
                p.send_signal(signal.SIGINT)
                break
        rest, err = p.communicate(timeout=120)
        waited = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, (rest, err)
    assert "STOPPED" in rest and "FINISHED" not in rest
    # The settling takes many seconds; the stop comes within a few.
    assert waited < 5.0, waited
    assert not list(out.glob("checkpoints/*.ckpt")) and not (out / "case.toml").exists()
    assert not list((tmp_path / "fresh-cache").glob("bulk-*.bin"))
