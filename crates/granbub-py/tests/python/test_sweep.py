"""open_sweep reads a sweep folder planned by the CLI: the manifest, and results.csv (collected
by the Rust collector when missing) as a table by its header."""

import subprocess

import numpy as np

import granbub

SWEEP = """
base = "demo"
[set]
"time.end_time" = 0.02
[axes]
"cluster.d_star" = [1.0, 2.0]
"cluster.drho_star" = [0.5, 1.5]
"""


def test_open_sweep_collects_and_reads_results(cli, tmp_path):
    (tmp_path / "s.toml").write_text(SWEEP)
    out = tmp_path / "sweep"
    r = subprocess.run([str(cli), "sweep", "plan", str(tmp_path / "s.toml"), "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    s = granbub.open_sweep(out)
    m = s.manifest
    assert len(m["points"]) == 4 and "cluster.d_star" in m["keys"]
    assert not (out / "results.csv").exists()
    res = granbub.read_csv(s.collect(), frame=False)
    assert (out / "results.csv").is_file()
    assert sorted(res["d_star"].tolist()) == [1.0, 1.0, 2.0, 2.0]
    assert set(res["status"].tolist()) == {"pending"}
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert list(s.results.keys()) == header
    np.testing.assert_array_equal(np.sort(np.asarray(s.results["drho_star"])), [0.5, 0.5, 1.5, 1.5])
    name = m["points"][0]["name"]
    assert (out / "points" / name).is_dir()
