//! Coupling: Newton's third law across the coupling, vibration frame, bad input.

use granbub_cfd::coupling::{CfdDem, CouplingConfig};
use granbub_cfd::validate::settled_bed;
use granbub_cfd::CfdError;
use granbub_dem::container::{BoxContainer, Vibration, VibrationFrame};
use granbub_dem::material::{Material, MaterialTable};
use granbub_dem::particles::Particles;
use granbub_dem::system::{DemConfig, DemSystem};

fn mats() -> MaterialTable {
    MaterialTable::new(vec![Material::paper_bulk()]).unwrap()
}

#[test]
fn momentum_balance_particles_gas() {
    let mut dem = settled_bed(0.015, 0.030, 0.015, 21).unwrap();
    dem.container.vibration = Some(Vibration::paper());
    dem.container.frame = VibrationFrame::Box;
    let cfg = CouplingConfig {
        inlet_velocity: 1.6,
        ..Default::default()
    };
    let mut s = CfdDem::new(dem, cfg).unwrap();
    let t0 = s.time;
    for _ in 0..25 {
        s.step().unwrap();
    }
    let l = s.ledger;
    // the exchange is real and vertical
    assert!(l.to_particles[1] > 1e-6, "{l:?}");
    assert!(
        l.pending.iter().any(|&x| x != 0.0),
        "particles moved, so a correction is pending"
    );
    assert!(
        l.relative_imbalance() < 1e-12,
        "{l:?} -> {}",
        l.relative_imbalance()
    );
    // above U_mf the gas carries the bed: model A drag ≈ ε × weight (the rest is −V_p ∇p)
    let w: f64 = s.dem.particles.mass.iter().sum::<f64>() * 9.81;
    let mean_drag = l.to_particles[1] / (s.time - t0);
    assert!(
        mean_drag > 0.2 * w && mean_drag < 1.5 * w,
        "{mean_drag} vs weight {w}"
    );
}

fn lattice_dem(n_per_axis: usize, d: f64, lab: bool) -> DemSystem {
    let h = 5e-3;
    let mut p = Particles::new();
    for k in 0..2 * n_per_axis {
        for j in 0..2 * n_per_axis {
            for i in 0..4 * n_per_axis {
                let a = h / n_per_axis as f64;
                p.push(
                    [
                        (i as f64 + 0.5) * a,
                        (j as f64 + 0.5) * a,
                        (k as f64 + 0.5) * a,
                    ],
                    0.5 * d,
                    6000.0,
                    0,
                    0,
                );
            }
        }
    }
    let mut c = BoxContainer::open_top(4.0 * h, 4.0 * h, 2.0 * h, 0);
    if lab {
        c.vibration = Some(Vibration::paper());
        c.frame = VibrationFrame::Lab;
    }
    DemSystem::new(p, mats(), c, DemConfig::default()).unwrap()
}

#[test]
fn void_fraction_floor_in_many_cells_is_an_error() {
    // 6³ spheres of 1.16 mm per 5 mm cell: solid fraction 1.3 > 0.9 in 16 cells
    let e = CfdDem::new(lattice_dem(6, 1.16e-3, false), CouplingConfig::default())
        .err()
        .expect("must refuse");
    let m = e.to_string();
    assert!(m.contains("floor") && m.contains("cells"), "{m}");
    // allowed when the limit is raised (the floor then applies and is counted)
    let cfg = CouplingConfig {
        max_floor_cells: 100,
        ..Default::default()
    };
    let s = CfdDem::new(lattice_dem(6, 1.16e-3, false), cfg).unwrap();
    assert_eq!(s.last.floor.floor_cells, 16);
    assert!(s.fields.eps.iter().all(|&e| e >= 0.1));
}

#[test]
fn coupling_step_too_large_is_an_error() {
    let cfg = CouplingConfig {
        dem_steps_per_gas_step: 200_000,
        ..Default::default()
    };
    match CfdDem::new(lattice_dem(4, 1.16e-3, false), cfg) {
        Err(CfdError::Unstable { what, .. }) => assert!(what.contains("relaxation"), "{what}"),
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("must refuse"),
    }
    let cfg = CouplingConfig {
        dem_steps_per_gas_step: 0,
        ..Default::default()
    };
    assert!(CfdDem::new(lattice_dem(4, 1.16e-3, false), cfg).is_err());
}

#[test]
fn gas_step_with_too_large_courant_number_is_an_error() {
    let cfg = CouplingConfig {
        dem_steps_per_gas_step: 600,
        inlet_velocity: 1.13,
        ..Default::default()
    };
    // 600 × 1.5e-5 s = 9 ms: Courant number 1.13/0.58 × 9e-3/5e-3 > 1 in the bed
    let mut s = CfdDem::new(lattice_dem(4, 1.16e-3, false), cfg).unwrap();
    match s.step_fixed() {
        Err(CfdError::Unstable { what, .. }) => assert!(what.contains("Courant"), "{what}"),
        other => panic!("expected a Courant error, got {other:?}"),
    }
}

#[test]
fn lab_frame_vibration_and_bad_cell_size_are_refused() {
    let e = CfdDem::new(lattice_dem(4, 1.16e-3, true), CouplingConfig::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("box frame"), "{e}");
    let cfg = CouplingConfig {
        cell_size: 3e-3,
        ..Default::default()
    };
    let e = CfdDem::new(lattice_dem(4, 1.16e-3, false), cfg)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("cell size") && e.contains("divide"), "{e}");
}

/// Checkpoint of a coupled run: run 10 intervals, save, run 15 more; a system restored from the
/// saved bytes (particles from the DEM state alone, no bed) runs the same 15 intervals to the
/// bitwise same DEM and gas state, on 1 thread instead of the global pool.
#[test]
fn coupled_state_restores_bit_for_bit() {
    let mut dem = settled_bed(0.015, 0.030, 0.015, 21).unwrap();
    dem.container.vibration = Some(Vibration::paper());
    dem.container.frame = VibrationFrame::Box;
    let cfg = CouplingConfig {
        inlet_velocity: 1.4,
        ..Default::default()
    };
    let mut a = CfdDem::new(dem, cfg).unwrap();
    a.run(10).unwrap();
    let (dem_bytes, gas_bytes) = (a.dem.save_state(), a.save_state());
    a.run(15).unwrap();

    let d = &a.dem;
    let mut config = d.config.clone();
    config.threads = Some(1);
    let dem =
        DemSystem::restore(d.materials.clone(), d.container.clone(), config, &dem_bytes).unwrap();
    let mut b = CfdDem::new(dem, cfg).unwrap();
    b.load_state(&gas_bytes, &dem_bytes).unwrap();
    b.run(15).unwrap();
    // the coupling's tasks run on the DEM's threads: its one, or the global pool's
    assert_eq!(b.phase_seconds.threads, 1);
    assert_eq!(a.phase_seconds.threads, rayon::current_num_threads());
    assert_eq!(b.dem.step, a.dem.step);
    assert_eq!(b.dem.state_hash(), a.dem.state_hash());
    assert_eq!(b.gas_state_hash(), a.gas_state_hash());
    assert_eq!(b.ledger, a.ledger);

    // a gas state of another grid is refused, naming the section
    let mut other = CfdDem::new(lattice_dem(4, 1.16e-3, false), CouplingConfig::default()).unwrap();
    let e = other
        .load_state(&gas_bytes, &other.dem.save_state())
        .unwrap_err()
        .to_string();
    assert!(e.contains("gas") && e.contains("cells"), "{e}");
}
