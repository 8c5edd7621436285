//! Gas solver alone: grid checks, plug flow, mass conservation with a moving void fraction, the
//! CG against a dense direct solve, the Courant guard.

#![allow(clippy::needless_range_loop)]

use granbub_cfd::boundary::Boundaries;
use granbub_cfd::fields::Fields;
use granbub_cfd::grid::Grid;
use granbub_cfd::linear::{dense_solve, FaceOperator};
use granbub_cfd::solver::{GasSolver, SolverConfig};
use granbub_cfd::{CfdError, Gas};

const G: [f64; 3] = [0.0, -9.81, 0.0];

fn column(n: [usize; 3]) -> Grid {
    let h = 5e-3;
    Grid::new(
        [0.0; 3],
        [n[0] as f64 * h, n[1] as f64 * h, n[2] as f64 * h],
        h,
    )
    .unwrap()
}

#[test]
fn cell_size_must_divide_the_box() {
    let e = Grid::new([0.0; 3], [0.02, 0.05, 0.0101], 5e-3).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("cell size") && msg.contains("z (depth)"),
        "{msg}"
    );
    assert!(
        Grid::new([0.0; 3], [0.02, 0.05, 0.005], 5e-3).is_err(),
        "one cell deep"
    );
    let g = Grid::new([0.0; 3], [0.2, 0.3, 0.01], 5e-3).unwrap();
    assert_eq!(g.n, [40, 60, 2]);
}

#[test]
fn empty_column_stays_uniform_plug_flow() {
    let g = column([4, 10, 2]);
    let gas = Gas::paper();
    let bc = Boundaries::table2(1.13, gas.density);
    let mut s = GasSolver::new(gas, bc, SolverConfig::default()).unwrap();
    let mut f = Fields::new(&g);
    s.initialize(&g, &mut f, G);
    // perturb the start: the solver must return to plug flow
    f.p.iter_mut()
        .enumerate()
        .for_each(|(c, p)| *p += (c % 3) as f64);
    for _ in 0..40 {
        let r = s.step(&g, &mut f, G).unwrap();
        assert!(r.mass_error < 1e-9, "{r:?}");
    }
    for (d, u) in f.u.iter().enumerate() {
        for &v in u {
            let want = if d == 1 { 1.13 } else { 0.0 };
            assert!((v - want).abs() < 1e-9, "u_{d} = {v}");
        }
    }
    // hydrostatic gas pressure: dp/dy = ρ_g g_y, p = p_out at the outlet
    let rho = gas.density;
    for j in 0..10 {
        let c = g.cell(1, j, 0);
        let y = (j as f64 + 0.5) * g.h;
        let want = bc.outlet_pressure + rho * 9.81 * (g.height() - y);
        assert!(
            (f.p[c] - want).abs() < 1e-6,
            "p[{j}] = {} want {want}",
            f.p[c]
        );
    }
}

#[test]
fn mass_is_conserved_with_a_changing_void_fraction() {
    let g = column([4, 8, 2]);
    let gas = Gas::paper();
    let bc = Boundaries::table2(1.0, gas.density);
    let mut s = GasSolver::new(gas, bc, SolverConfig::default()).unwrap();
    let mut f = Fields::new(&g);
    let eps_at = |c: usize, t: f64| 0.6 + 0.25 * ((c as f64 * 0.7) + 40.0 * t).sin();
    for c in 0..g.n_cells() {
        f.eps[c] = eps_at(c, 0.0);
    }
    s.initialize(&g, &mut f, G);
    // some drag, different per face
    for d in 0..3 {
        for (i, k) in f.k_face[d].iter_mut().enumerate() {
            *k = 500.0 + 300.0 * (i % 5) as f64;
        }
    }
    let dt = s.config.dt;
    for n in 1..=60 {
        f.eps_old = f.eps.clone();
        for c in 0..g.n_cells() {
            f.eps[c] = eps_at(c, n as f64 * dt);
        }
        let r = s.step(&g, &mut f, G).unwrap();
        assert!(
            r.mass_error < 1e-9,
            "step {n}: in {} out {} dV/dt {} error {}",
            r.inflow,
            r.outflow,
            r.gas_volume_rate,
            r.mass_error
        );
        assert!(r.gas_volume_rate.abs() > 1e-3 * r.inflow || n % 10 != 0);
    }
}

#[test]
fn cg_matches_a_dense_direct_solve() {
    let g = column([3, 4, 2]);
    let c: [Vec<f64>; 3] = [0, 1, 2].map(|d| {
        let m = g.face_dims(d);
        let mut v = vec![0.0; g.n_faces(d)];
        for k in 0..m[2] {
            for j in 0..m[1] {
                for i in 0..m[0] {
                    let ijk = [i, j, k];
                    let interior = ijk[d] > 0 && ijk[d] < g.n[d];
                    let top = d == 1 && ijk[d] == g.n[d];
                    if interior || top {
                        v[g.face(d, ijk)] = 1.0 + ((i * 7 + j * 3 + k * 5 + d) % 4) as f64;
                    }
                }
            }
        }
        v
    });
    let op = FaceOperator::new(&g, c);
    let n = g.n_cells();
    let b: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
    let mut x = vec![0.0; n];
    let st = op.solve_cg(&g, &b, &mut x, 1e-13, 1000).unwrap();
    assert!(st.iterations > 1);
    let xd = dense_solve(op.to_dense(&g), b.clone());
    let err = x
        .iter()
        .zip(&xd)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let scale = xd.iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(err < 1e-10 * scale, "max error {err} of {scale}");
    // symmetric
    let m = op.to_dense(&g);
    for i in 0..n {
        for j in 0..n {
            assert_eq!(m[i][j], m[j][i]);
        }
    }
}

#[test]
fn courant_number_too_large_is_an_error() {
    let g = column([2, 4, 2]);
    let gas = Gas::paper();
    let bc = Boundaries::table2(12.0, gas.density);
    let mut s = GasSolver::new(gas, bc, SolverConfig::default()).unwrap();
    let mut f = Fields::new(&g);
    s.initialize(&g, &mut f, G);
    match s.step(&g, &mut f, G) {
        Err(CfdError::Unstable { what, .. }) => assert!(what.contains("Courant"), "{what}"),
        other => panic!("expected a Courant error, got {other:?}"),
    }
}
