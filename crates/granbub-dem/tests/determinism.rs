//! Same seed, 1, 2 and 3 threads: bitwise identical state after 2000 steps of a settling,
//! vibrated, polydisperse bed (with re-sorting and neighbour rebuilds).

mod common;

fn run(threads: usize) -> (u64, u64) {
    let mut sys = common::vibrated_bed(1500, 42, threads);
    sys.run(2000).unwrap();
    // the pair pass runs in blocks, even ones at once, then odd ones: have both rounds parallel
    // or at least several blocks (1500 particles, blocks of >= 512 rows)
    let blocks = sys.particles.len().div_ceil(sys.neighbours.block);
    assert!(
        blocks >= 3,
        "{blocks} blocks of {} rows",
        sys.neighbours.block
    );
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

#[test]
fn fused_run_equals_single_steps() {
    let mut a = common::vibrated_bed(1500, 8, 2);
    let mut b = common::vibrated_bed(1500, 8, 2);
    a.run(700).unwrap();
    for _ in 0..700 {
        b.step().unwrap();
    }
    assert!(
        a.neighbours.builds > 2,
        "no rebuild inside the run: {}",
        a.neighbours.builds
    );
    assert_eq!(a.state_hash(), b.state_hash());
}
