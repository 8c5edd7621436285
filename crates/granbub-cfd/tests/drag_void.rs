//! Drag laws (Koch-Hill against hand computations) and the void-fraction schemes.

use granbub_cfd::drag::{
    homogeneous_pressure_gradient, homogeneous_u_mf, DragInput, DragModel, KochHill,
};
use granbub_cfd::grid::Grid;
use granbub_cfd::void_fraction::{
    divided_offsets, solid_volume, void_fraction, weights, VoidFractionScheme,
};
use granbub_cfd::Gas;
use std::f64::consts::PI;

const D: f64 = 1.16e-3;

fn input(phi: f64, re: f64) -> DragInput {
    let gas = Gas::paper();
    let eps = 1.0 - phi;
    DragInput {
        diameter: D,
        eps,
        slip: re * gas.viscosity / (D * eps),
        gas,
    }
}

#[test]
fn koch_hill_matches_hand_computation() {
    // (φ, Re_p, F0, F3, C_d) computed by hand from docs/physics.md §4
    // (μ = 1.8e-5 Pa s, d = 1.16 mm)
    let cases = [
        (0.6, 50.0, 93.75, 2.460125, 4.888346191992186e-06),
        (
            0.2,
            10.0,
            5.2160570565737086,
            0.18050078124999996,
            7.706033403988829e-07,
        ),
        (
            0.05,
            1.0,
            1.9384985361031097,
            0.10788264608967574,
            3.538621025305846e-07,
        ),
    ];
    let law = DragModel::KochHill.law();
    assert_eq!(law.name(), "koch-hill");
    for (phi, re, f0, f3, cd) in cases {
        assert!((KochHill::f0(phi) - f0).abs() < 1e-12 * f0, "F0({phi})");
        assert!((KochHill::f3(phi) - f3).abs() < 1e-12 * f3, "F3({phi})");
        let got = law.coefficient(&input(phi, re));
        assert!(
            (got - cd).abs() < 1e-11 * cd,
            "C_d({phi}, {re}) = {got}, want {cd}"
        );
    }
}

#[test]
fn homogeneous_minimum_fluidisation() {
    let gas = Gas::paper();
    let kh = homogeneous_u_mf(DragModel::KochHill.law(), D, 0.4, 6000.0, gas, 9.81);
    // closed form of the Koch-Hill balance 18μ(F0 U + F3 d U²/(2ν))/d² = (ρ_p − ρ_g) g
    let a = 0.5 * KochHill::f3(0.6) * D / gas.viscosity;
    let b = KochHill::f0(0.6);
    let c = (6000.0 - 1.2) * 9.81 * D * D / (18.0 * gas.mu());
    let closed = (-b + (b * b + 4.0 * a * c).sqrt()) / (2.0 * a);
    assert!((kh - closed).abs() < 1e-9, "{kh} vs {closed}");
    assert!((kh - 1.18).abs() < 0.01, "Koch-Hill U_mf = {kh}");
    // Ergun (granbub-model) gives 1.148 m/s
    let ar = granbub_model::fluidization::archimedes(D, 6000.0, 1.2, 1.5e-5, 9.81);
    let ergun = granbub_model::fluidization::u_mf(ar, 0.4, D, 1.5e-5);
    assert!((ergun - 1.148).abs() < 0.001, "Ergun U_mf = {ergun}");
    // at U_mf the dynamic gradient is the plateau (1 − ε)(ρ_p − ρ_g) g = 35.3 kPa/m
    let plateau = homogeneous_pressure_gradient(DragModel::KochHill.law(), D, 0.4, kh, gas);
    assert!((plateau - 35_308.9).abs() < 0.1, "{plateau}");
}

#[test]
fn every_law_is_positive_with_growing_force_and_near_stokes_when_dilute() {
    let gas = Gas::paper();
    let stokes = 3.0 * PI * gas.mu() * D;
    for m in DragModel::ALL {
        let law = m.law();
        assert_eq!(DragModel::parse(law.name()), Some(m));
        for phi in [0.02, 0.2, 0.45, 0.6] {
            let mut last = 0.0;
            for re in [0.1, 1.0, 10.0, 100.0, 500.0] {
                // the force C_d w grows with the slip w (C_d alone need not: Di Felice's χ(Re))
                let q = input(phi, re);
                let c = law.coefficient(&q);
                let f = c * q.slip;
                assert!(
                    c.is_finite() && c > 0.0 && f > last,
                    "{} at φ {phi}, Re {re}: {c}",
                    law.name()
                );
                last = f;
            }
        }
        let dilute = law.coefficient(&DragInput {
            diameter: D,
            eps: 1.0 - 1e-9,
            slip: 1e-9,
            gas,
        });
        assert!(
            (dilute / stokes - 1.0).abs() < 0.05,
            "{}: dilute {dilute} vs Stokes {stokes}",
            law.name()
        );
    }
}

fn grid() -> Grid {
    Grid::new([0.0; 3], [0.02, 0.02, 0.01], 5e-3).unwrap()
}

#[test]
fn divided_pieces_are_the_29_of_two_shells() {
    let o = divided_offsets();
    assert_eq!(o[0], [0.0; 3]);
    let r: Vec<f64> = o
        .iter()
        .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
        .collect();
    assert_eq!(r.iter().filter(|&&x| (x - 0.628).abs() < 1e-12).count(), 14);
    assert_eq!(r.iter().filter(|&&x| (x - 0.909).abs() < 1e-12).count(), 14);
}

#[test]
fn divided_void_fraction_of_one_sphere() {
    let g = grid();
    let rad = [0.8e-3_f64];
    let v = 4.0 / 3.0 * PI * rad[0].powi(3);
    // straddling a cell corner: the pieces spread over 8 cells, the sum is the volume
    let x = [[5e-3 + 1e-5, 10e-3 - 2e-5, 5e-3 + 3e-5]];
    let w = weights(&g, &x, &rad, VoidFractionScheme::Divided);
    let s = solid_volume(&g, &w, &rad);
    assert!(s.iter().filter(|&&c| c > 0.0).count() >= 4);
    assert!((s.iter().sum::<f64>() - v).abs() < 1e-15 * v / 1e-3);
    // fully inside a cell: exact in that cell, ε = 1 − V/h³
    let x = [[7.5e-3, 12.5e-3, 2.5e-3]];
    let w = weights(&g, &x, &rad, VoidFractionScheme::Divided);
    let (eps, rep) = void_fraction(&g, &w, &rad, 0.1);
    let c = g.cell(1, 2, 0);
    assert_eq!(rep.floor_cells, 0);
    assert!((eps[c] - (1.0 - v / g.cell_volume())).abs() < 1e-15);
    for (k, &e) in eps.iter().enumerate() {
        if k != c {
            assert_eq!(e, 1.0);
        }
    }
    // centre scheme: all in the cell of the centre even when straddling
    let x = [[5e-3 + 1e-5, 10e-3 - 2e-5, 5e-3 + 3e-5]];
    let w = weights(&g, &x, &rad, VoidFractionScheme::Centre);
    let s = solid_volume(&g, &w, &rad);
    assert!(
        (s[g.cell(1, 1, 1)] - v).abs() < 1e-15 * v / 1e-3
            && s.iter().sum::<f64>() == s[g.cell(1, 1, 1)]
    );
}

#[test]
fn floor_is_applied_and_counted() {
    let g = grid();
    // 200 spheres of 1.4 mm on one spot: 2.3 cells of solid
    let n = 200;
    let x = vec![[2.5e-3, 2.5e-3, 2.5e-3]; n];
    let rad = vec![0.7e-3; n];
    let w = weights(&g, &x, &rad, VoidFractionScheme::Divided);
    let (eps, rep) = void_fraction(&g, &w, &rad, 0.1);
    assert!(rep.floor_cells >= 1);
    assert!(eps.iter().all(|&e| e >= 0.1));
    let total: f64 = n as f64 * 4.0 / 3.0 * PI * 0.7e-3_f64.powi(3);
    let kept: f64 = eps.iter().map(|e| (1.0 - e) * g.cell_volume()).sum();
    assert!((total - kept - rep.dropped_volume).abs() < 1e-12 * total);
    assert!(rep.min_raw_eps < 0.1);
}

#[test]
fn divided_weights_equal_locating_every_piece() {
    // reference: locate each of the 29 pieces with Grid::locate
    let g = Grid::new([0.0; 3], [0.03, 0.04, 0.01], 5e-3).unwrap();
    let offs = divided_offsets();
    let mut x = Vec::new();
    let mut r = Vec::new();
    let mut seed: u64 = 12345;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for k in 0..2000 {
        let rad = 0.2e-3 + 2.3e-3 * rnd();
        let mut p = [0.03 * rnd(), 0.04 * rnd(), 0.01 * rnd()];
        if k % 10 == 0 {
            p[0] = 5e-3 * (1 + k % 5) as f64; // exactly on a face
        }
        x.push(p);
        r.push(rad);
    }
    let w = weights(&g, &x, &r, VoidFractionScheme::Divided);
    for j in 0..x.len() {
        let mut want = vec![0.0; g.n_cells()];
        for o in &offs {
            let q = g.locate([
                x[j][0] + r[j] * o[0],
                x[j][1] + r[j] * o[1],
                x[j][2] + r[j] * o[2],
            ]);
            want[g.cell(q[0], q[1], q[2])] += 1.0 / 29.0;
        }
        let mut got = vec![0.0; g.n_cells()];
        for (c, wt) in w.entries(j) {
            got[c] += wt;
        }
        for c in 0..g.n_cells() {
            assert!(
                (got[c] - want[c]).abs() < 1e-12,
                "particle {j} at {:?} r {}: cell {c} {} vs {}",
                x[j],
                r[j],
                got[c],
                want[c]
            );
        }
    }
}
