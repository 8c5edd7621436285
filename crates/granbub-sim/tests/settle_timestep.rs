//! Settling the bulk bed at a larger time step (`time.settle_rayleigh_fraction`): the same packing
//! at rest in fewer steps up to 0.2 T_R, a denser one at 0.3 T_R (docs/timestep.md, section 3).
//! Only the packing is kept from that stage: the cluster is inserted into it and the bed with the
//! cluster relaxes again at the run's dt.

use granbub_dem::bed::packed_height;
use granbub_sim::case::Case;
use granbub_sim::prepare::{container, settled_bulk_bed};

const SEEDS: [u64; 2] = [1, 2];

/// A column of the demo's height settled at dt = f · T_R with seed `seed`: (steps, packed height
/// [m], solid fraction). The settling's dt error comes from the impacts of the collapsing lattice,
/// whose speed grows with the fall height (√(2 g · 0.4 H), 0.7 m/s at H = 60 mm), so the column
/// keeps the demo's H = 60 mm and narrows W to 15 mm (about 6e3 particles).
fn settle(seed: u64, f: f64) -> (u64, f64, f64) {
    let text = include_str!("../../../cases/tiny.toml");
    let sets = [
        format!("seed={seed}"),
        format!("time.settle_rayleigh_fraction={f}"),
        "geometry.width=0.015".to_string(),
        "geometry.fill_height=0.06".to_string(),
        "cluster.width=0.005".to_string(),
    ];
    let case = Case::from_toml_str(text, &sets).unwrap();
    let cache = tempfile::tempdir().unwrap();
    let mut lines = Vec::new();
    let (bed, height, hit, _) = settled_bulk_bed(&case, cache.path(), Some(1), &mut |l| {
        lines.push(l.to_string())
    })
    .unwrap();
    assert!(!hit, "a fresh cache folder");
    let steps = lines
        .iter()
        .find_map(|l| {
            l.strip_prefix("bulk bed settled in ")?
                .split(' ')
                .next()?
                .parse::<u64>()
                .ok()
        })
        .unwrap_or_else(|| panic!("no 'settled in N steps' line in {lines:?}"));
    let (h, phi) = packed_height(&bed, &container(&case));
    assert!(
        (h - height).abs() < 1e-12,
        "the reported height is the bed's"
    );
    (steps, h, phi)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn spread(v: &[f64]) -> f64 {
    let max = v.iter().cloned().fold(f64::MIN, f64::max);
    let min = v.iter().cloned().fold(f64::MAX, f64::min);
    max - min
}

/// The fractions compared: the run's default, the settling default, and the largest allowed.
const FRACTIONS: [f64; 3] = [0.15, 0.2, 0.3];

#[test]
fn settling_at_0_2_rayleigh_times_gives_the_same_packing_in_fewer_steps_and_0_3_does_not() {
    let rows: Vec<Vec<(u64, f64, f64)>> = FRACTIONS
        .iter()
        .map(|&f| SEEDS.iter().map(|&s| settle(s, f)).collect())
        .collect();
    let col = |i: usize, k: usize| -> Vec<f64> {
        rows[i].iter().map(|r| [r.0 as f64, r.1, r.2][k]).collect()
    };
    for (i, f) in FRACTIONS.iter().enumerate() {
        println!(
            "f = {f}: steps {:?}, height {:?} mm, solid fraction {:?}",
            col(i, 0),
            col(i, 1).iter().map(|h| h * 1e3).collect::<Vec<_>>(),
            col(i, 2)
        );
    }
    // the same packing: the mean solid fraction and height within twice the spread of the seeds
    // at 0.15 T_R, and at least 0.002 in φ (0.5 % of U_mf through Ergun's ε³) and 0.1 mm (a
    // tenth of a bulk diameter) in height
    let (phi_ref, h_ref) = (col(0, 2), col(0, 1));
    let tol_phi = (2.0 * spread(&phi_ref)).max(0.002);
    let tol_h = (2.0 * spread(&h_ref)).max(0.1e-3);
    let d_phi = |i: usize| mean(&col(i, 2)) - mean(&phi_ref);
    let d_h = |i: usize| mean(&col(i, 1)) - mean(&h_ref);
    assert!(
        d_phi(1).abs() <= tol_phi && d_h(1).abs() <= tol_h,
        "at 0.2 T_R: solid fraction {:+.4} (tolerance {tol_phi:.4}), height {:+.2e} m (tolerance {tol_h:.1e} m)",
        d_phi(1),
        d_h(1)
    );
    // in fewer steps: the settling is a fall and a decay over a physical time, so the steps
    // scale nearly as 1/dt (0.75 from 0.15 to 0.2 T_R)
    let ratio = mean(&col(1, 0)) / mean(&col(0, 0));
    assert!(ratio < 0.8, "steps at 0.2 / at 0.15 T_R = {ratio:.3}");
    // at 0.3 T_R the collapse's impacts (0.7 m/s, 6 steps per contact) are under-resolved and the
    // bed packs denser (measured +0.007): the comparison sees a change of packing
    assert!(
        d_phi(2) > tol_phi,
        "at 0.3 T_R: solid fraction {:+.4}, expected denser than the tolerance {tol_phi:.4}",
        d_phi(2)
    );
}
