//! Same seed, 1, 2 and 3 threads: bitwise identical state after 2000 steps of a settling,
//! vibrated, polydisperse bed (with re-sorting and neighbour rebuilds).

use granbub_dem::bed::{insert_lattice, BedSpec, Fill};
use granbub_dem::container::{BoxContainer, Vibration};
use granbub_dem::distribution::SizeDistribution;
use granbub_dem::material::{Material, MaterialTable};
use granbub_dem::system::{DemConfig, DemSystem};

fn run(threads: usize) -> (u64, u64) {
    let mut c = BoxContainer::open_top(0.02, 0.05, 0.008, 0);
    c.vibration = Some(Vibration::paper());
    let spec = BedSpec {
        fill: Fill::Count(1500),
        distribution: SizeDistribution::paper(1.16e-3),
        density: 6000.0,
        material: 0,
        phase: 0,
        seed: 42,
        initial_speed: 0.05,
    };
    let p = insert_lattice(&spec, &c).unwrap();
    let cfg = DemConfig {
        threads: Some(threads),
        resort_every: 2,
        ..Default::default()
    };
    let mats = MaterialTable::new(vec![Material::paper_bulk()]).unwrap();
    let mut sys = DemSystem::new(p, mats, c, cfg).unwrap();
    sys.run(2000).unwrap();
    (sys.state_hash(), sys.neighbours.builds)
}

#[test]
fn bitwise_identical_for_1_2_3_threads() {
    let (h1, b1) = run(1);
    let (h2, b2) = run(2);
    let (h3, b3) = run(3);
    assert!(b1 > 3, "expected several rebuilds/re-sorts, got {b1}");
    assert_eq!((h1, b1), (h2, b2), "1 vs 2 threads");
    assert_eq!((h1, b1), (h3, b3), "1 vs 3 threads");
}
