//! Settled bed: the bottom wall carries the total weight (within 1 %); under vibration, its average
//! over whole periods equals the weight (within 2 %); lab-frame (moving walls) and box-frame (g_eff)
//! vibration agree on the mean bed height relative to the box and on the bottom-force history
//! (within 1 %).

use granbub_dem::bed::{insert_lattice, settle, BedSpec, Fill, SettleOptions};
use granbub_dem::container::{BoxContainer, Vibration, VibrationFrame, BOTTOM};
use granbub_dem::distribution::SizeDistribution;
use granbub_dem::material::{Material, MaterialTable};
use granbub_dem::system::{DemConfig, DemSystem};
use granbub_dem::timestep::TimeStep;

const G: f64 = 9.81;
/// One 10 Hz period at the benchmark's dt = 0.1/6500 s.
const PERIOD_STEPS: u64 = 6500;

/// A settled bed of 1200 paper particles in a 16 mm x 8 mm box. The side walls are frictionless so
/// that they carry no weight (with friction they would hold part of it, the Janssen effect); the
/// bottom has the paper's friction.
fn settled_bed() -> DemSystem {
    let bulk = Material::paper_bulk();
    let slippery = Material {
        friction: 0.0,
        ..bulk
    };
    let mats = MaterialTable::new(vec![bulk, slippery]).unwrap();
    let mut c = BoxContainer::open_top(0.016, 0.05, 0.008, 1);
    c.wall_material[BOTTOM] = 0;
    let spec = BedSpec {
        fill: Fill::Count(1200),
        distribution: SizeDistribution::paper(1.16e-3),
        density: 6000.0,
        material: 0,
        phase: 0,
        seed: 3,
        initial_speed: 0.02,
    };
    let p = insert_lattice(&spec, &c).unwrap();
    let cfg = DemConfig {
        time_step: TimeStep::Fixed(0.1 / PERIOD_STEPS as f64),
        threads: Some(2),
        ..Default::default()
    };
    let mut sys = DemSystem::new(p, mats, c, cfg).unwrap();
    // settled: rms speed ~0.1 mm/s (100x below the benchmark's criterion in energy)
    let opts = SettleOptions {
        ke_threshold: Some(2.5e-14),
        ..Default::default()
    };
    let rep = settle(&mut sys, &opts).unwrap();
    assert!(
        rep.solid_fraction > 0.5 && rep.solid_fraction < 0.66,
        "{rep:?}"
    );
    sys
}

fn weight(sys: &DemSystem) -> f64 {
    sys.particles.total_mass() * G
}

#[test]
fn bottom_wall_carries_the_weight_static_and_vibrated() {
    let mut sys = settled_bed();
    let w = weight(&sys);
    let f = -sys.wall_load[BOTTOM][1];
    assert!(
        (f - w).abs() / w < 0.01,
        "static: bottom force {f} vs weight {w}"
    );

    // vibrated, lab frame, average over two whole periods after one period of transient
    sys.container.vibration = Some(Vibration::paper());
    sys.container.frame = VibrationFrame::Lab;
    let t0 = sys.time();
    // the bed was at rest in the box: in the lab frame it moves with the box
    let vb = sys.container.box_velocity(t0);
    let y_off = sys.container.box_displacement(t0);
    for i in 0..sys.particles.len() {
        sys.particles.velocity[i][1] += vb;
        sys.particles.position[i][1] += y_off;
    }
    sys.run(PERIOD_STEPS).unwrap();
    let mut sum = 0.0;
    for _ in 0..2 * PERIOD_STEPS {
        sys.step().unwrap();
        sum += -sys.wall_load[BOTTOM][1];
    }
    let mean = sum / (2 * PERIOD_STEPS) as f64;
    assert!(
        (mean - w).abs() / w < 0.02,
        "vibrated: period-averaged bottom force {mean} vs weight {w}"
    );
}

#[test]
fn lab_frame_and_box_frame_vibration_agree() {
    let base = settled_bed();
    let w = weight(&base);
    let run = |frame: VibrationFrame| {
        let mut sys = DemSystem::new(
            base.particles.clone(),
            base.materials.clone(),
            base.container.clone(),
            base.config.clone(),
        )
        .unwrap();
        sys.step = base.step;
        sys.container.vibration = Some(Vibration::paper());
        sys.container.frame = frame;
        let t0 = sys.time();
        if frame == VibrationFrame::Lab {
            let vb = sys.container.box_velocity(t0);
            let yb = sys.container.box_displacement(t0);
            for i in 0..sys.particles.len() {
                sys.particles.velocity[i][1] += vb;
                sys.particles.position[i][1] += yb;
            }
        }
        let mut heights = Vec::new();
        let mut forces = Vec::new();
        for _ in 0..40 {
            sys.run(PERIOD_STEPS / 20).unwrap();
            let t = sys.time();
            let yb = if frame == VibrationFrame::Lab {
                sys.container.box_displacement(t)
            } else {
                0.0
            };
            let n = sys.particles.len() as f64;
            heights.push(
                sys.particles
                    .position
                    .iter()
                    .map(|x| x[1] - yb)
                    .sum::<f64>()
                    / n,
            );
            forces.push(-sys.wall_load[BOTTOM][1]);
        }
        (heights, forces)
    };
    let (h_lab, f_lab) = run(VibrationFrame::Lab);
    let (h_box, f_box) = run(VibrationFrame::Box);
    let mut moved = 0.0f64;
    for k in 0..h_lab.len() {
        assert!(
            (h_lab[k] - h_box[k]).abs() / h_box[k] < 0.01,
            "sample {k}: mean height {} vs {}",
            h_lab[k],
            h_box[k]
        );
        // force samples compared relative to the weight (the force passes near zero in free flight)
        assert!(
            (f_lab[k] - f_box[k]).abs() / w < 0.01,
            "sample {k}: bottom force {} vs {}",
            f_lab[k],
            f_box[k]
        );
        moved = moved.max((f_box[k] - w).abs() / w);
    }
    assert!(
        moved > 0.1,
        "vibration did not change the bottom force: {moved}"
    );
}
