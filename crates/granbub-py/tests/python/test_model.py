"""The vectorised model equals the Rust crate (through `granbub model --json` and `granbub model
curve --csv`, which print round-trip floats) to 1e-12, on the paper's points and on arrays."""

import json
import subprocess

import numpy as np
import pytest

import granbub

REL = 1e-12

# Fig. 2d, Fig. 5's five examples, Fig. 3's widths, the validity range ends.
POINTS = [
    (1.5, 0.15, 0.9),
    (1.75, 0.15, 0.5),
    (2.0, 0.15, 0.9),
    (0.5, 0.15, 1.1),
    (1.25, 0.15, 1.75),
    (1.75, 0.15, 1.2),
    (1.0, 0.15, 1.0),
    (0.4, 0.05, 0.3),
    (2.5, 0.3, 1.4),
    (3.0, 0.5, 0.2),
]


def model_json(cli, *args):
    r = subprocess.run([str(cli), "model", "--json", *args], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def close(a, b):
    return abs(a - b) <= REL * max(1.0, abs(b))


@pytest.mark.parametrize("d,w,drho", POINTS)
def test_points_equal_the_cli(cli, d, w, drho):
    j = model_json(cli, f"--d-star={d}", f"--w-star={w}", f"--drho={drho}")
    gs = granbub.gas_shift(d, w)
    assert close(gs.u_c_star, j["U_c_star"]) and close(gs.u_b_star, j["U_b_star"])
    assert close(granbub.neutral_buoyancy(d, w), j["drho_nb"])
    assert granbub.regime(d, drho, w) == j["regime"]
    assert close(granbub.archimedes(), j["Ar_b"])
    assert close(granbub.re_mf(granbub.archimedes()), j["Re_b"])
    assert close(granbub.u_mf(), j["U_mf_b"])
    assert isinstance(gs.u_c_star, np.floating) and isinstance(granbub.regime(d, drho, w), str)


def test_other_inputs_equal_the_cli(cli):
    j = model_json(cli, "--d-star=1.5", "--w-star=0.2", "--drho=0.8", "--eps=0.45", "--re-b=87.4", "--ar-b=3e5")
    gs = granbub.gas_shift(1.5, 0.2, eps=0.45, re_b=87.4, ar_b=3e5)
    assert close(gs.u_c_star, j["U_c_star"])
    assert close(granbub.neutral_buoyancy(1.5, 0.2, 0.45, 87.4, 3e5), j["drho_nb"])
    assert granbub.regime(1.5, 0.8, 0.2, 0.45, 87.4, 3e5) == j["regime"]
    # A dimensional bed: --d-b etc. give Ar_b and U_mf,b.
    j = model_json(cli, "--d-star=1.5", "--d-b=2e-3", "--rho-b=2500", "--nu=1.6e-5", "--eps=0.42")
    ar = granbub.archimedes(d_b=2e-3, rho_b=2500, nu=1.6e-5)
    assert close(ar, j["Ar_b"])
    assert close(granbub.u_mf(d_b=2e-3, rho_b=2500, nu=1.6e-5, eps=0.42), j["U_mf_b"])
    assert close(granbub.gas_shift(1.5, eps=0.42, ar_b=ar).u_c_star, j["U_c_star"])


def curve(cli, w):
    r = subprocess.run(
        [str(cli), "model", "curve", "--csv", f"--w-star={w}", "--d-star-range=0.4:3:0.05"],
        capture_output=True, text=True, timeout=60,
    )
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0].split(",") == ["d_star", "U_c_star", "U_b_star", "drho_nb"]
    return np.array([[float(x) for x in line.split(",")] for line in lines[1:]])


def test_arrays_broadcast_and_equal_the_cli(cli):
    ws = np.array([0.05, 0.15, 0.3])
    tables = [curve(cli, w) for w in ws]
    d = tables[0][:, 0]
    gs = granbub.gas_shift(d[:, None], ws[None, :])
    nb = granbub.neutral_buoyancy(d[:, None], ws[None, :])
    assert gs.u_c_star.shape == (len(d), 3) and nb.shape == (len(d), 3)
    for k, t in enumerate(tables):
        np.testing.assert_allclose(gs.u_c_star[:, k], t[:, 1], rtol=REL, atol=0)
        np.testing.assert_allclose(gs.u_b_star[:, k], t[:, 2], rtol=REL, atol=0)
        np.testing.assert_allclose(nb[:, k], t[:, 3], rtol=REL, atol=0)
    # Element-wise values equal the scalar calls exactly.
    assert gs.u_c_star[7, 1] == granbub.gas_shift(d[7], 0.15).u_c_star
    # The regime map over a grid equals the per-point regimes.
    drho = np.linspace(0.0, 2.0, 21)
    grid = granbub.regime(d[:, None], drho[None, :])
    assert grid.shape == (len(d), 21)
    assert set(np.unique(grid)) <= set(granbub.REGIMES)
    for i in (0, 11, len(d) - 1):
        for j in (0, 9, 20):
            assert grid[i, j] == granbub.regime(float(d[i]), float(drho[j]))
    # Lists and 0-d arrays work like numpy.
    assert granbub.gas_shift([1.5, 2.0]).u_c_star.shape == (2,)
    assert np.ndim(granbub.neutral_buoyancy(np.float64(1.5))) == 0


def test_paper_values():
    # Fig. 2d: U_c* = 1.2935 at d* = 1.5, W* = 0.15; d* = 1 has no shift; Ar_b, Re_mf,b, U_mf,b.
    assert abs(granbub.gas_shift(1.5, 0.15).u_c_star - 1.2935) < 1e-4
    assert granbub.gas_shift(1.0).u_c_star == 1.0
    assert abs(granbub.archimedes() / 3.402e5 - 1) < 1e-3
    assert abs(granbub.re_mf(granbub.archimedes()) - 88.75) < 0.01
    assert abs(granbub.u_mf() - 1.148) < 1e-3
    # A rising cluster is neutrally buoyant below the bulk density (Fig. 3b).
    assert granbub.neutral_buoyancy(1.5) < 1.0


def test_neutral_buoyancy_at_a_given_gas_shift(cli):
    # The model's own U_c* gives the model's limit (the CLI's drho_nb), element-wise over arrays.
    d = np.array([0.5, 0.75, 1.5, 2.0])
    uc = granbub.gas_shift(d, 0.15).u_c_star
    np.testing.assert_array_equal(granbub.neutral_buoyancy_at(d, uc), granbub.neutral_buoyancy(d, 0.15))
    j = model_json(cli, "--d-star=0.75", "--w-star=0.15")
    assert close(granbub.neutral_buoyancy_at(0.75, j["U_c_star"]), j["drho_nb"])
    # Eq. 4.2 by hand at a measured U_c* (the reduced map point (0.75, 1.15): 0.897 on the centre line)
    re = 0.75 * granbub.re_mf(granbub.archimedes()) * 0.897
    ar_c = 1.75 / 0.4**3 * re**2 + 150 * 0.6 / 0.4**3 * re
    hand = ar_c / (0.75**3 * granbub.archimedes())
    assert close(granbub.neutral_buoyancy_at(0.75, 0.897), hand)
    assert abs(granbub.neutral_buoyancy_at(0.75, 0.897) - 1.265) < 1e-3
    # equal particles, no shift, inlet at U_mf,b: the limit is 1
    assert close(granbub.neutral_buoyancy_at(1.0, 1.0), 1.0)
    assert granbub.neutral_buoyancy_at([0.75, 0.75], [0.9, 1.0]).shape == (2,)
    with pytest.raises(ValueError, match="u_c_star"):
        granbub.neutral_buoyancy_at(1.0, 0.0)
    with pytest.raises(ValueError, match="d_star"):
        granbub.neutral_buoyancy_at(-1.0, 1.0)


def test_gas_shift_2d_equals_the_cli(cli):
    # `granbub model --finite-cluster --json` and granbub.gas_shift_2d solve the same problem:
    # equal to 1e-12, with both drag laws and a non-default geometry.
    for d, extra, kw in [
        (2.5, [], {}),
        (0.5, ["--drag=koch-hill", "--eps-b=0.396", "--eps-c=0.389"], dict(drag="koch-hill", eps_b=0.396, eps_c=0.389)),
        (2.0, ["--cluster-aspect=3", "--bed-aspect=1.5", "--cluster-bottom=0.1"], dict(cluster_aspect=3.0, bed_aspect=1.5, cluster_bottom=0.1)),
    ]:
        j = model_json(cli, f"--d-star={d}", "--w-star=0.15", "--finite-cluster", *extra)
        r = granbub.gas_shift_2d(d, 0.15, **kw)
        assert close(r.u_c_star, j["U_c_star_2d"])
        assert close(r.u_b_star, j["U_b_star_2d"])
        assert close(r.drho_nb, j["drho_nb_2d"])
    # Broadcasting like the other functions; a finite cluster shifts less than the columns.
    d = np.array([0.5, 1.5, 2.5])
    r = granbub.gas_shift_2d(d)
    assert r.u_c_star.shape == (3,)
    one_d = granbub.gas_shift(d).u_c_star
    assert np.all(np.abs(r.u_c_star - 1) < np.abs(one_d - 1))
    assert granbub.gas_shift_2d([[1.5], [2.0]], [0.1, 0.15]).u_c_star.shape == (2, 2)
    with pytest.raises(ValueError, match="eps_c"):
        granbub.gas_shift_2d(2.0, eps_c=1.5)
    with pytest.raises(ValueError, match="drag"):
        granbub.gas_shift_2d(2.0, drag="stokes")
    with pytest.raises(ValueError, match="cluster_bottom"):
        granbub.gas_shift_2d(2.0, cluster_bottom=1.2)
    with pytest.raises(ValueError, match="w_star"):
        granbub.gas_shift_2d(2.0, 0.0)
