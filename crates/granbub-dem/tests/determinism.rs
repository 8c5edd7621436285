//! Same seed, 1, 2 and 3 threads: bitwise identical state after 2000 steps of a settling,
//! vibrated, polydisperse bed (with re-sorting and neighbour rebuilds).

mod common;

fn run(threads: usize) -> (u64, u64) {
    let mut sys = common::vibrated_bed(1500, 42, threads);
    sys.run(2000).unwrap();
    // the pair pass runs in blocks, non-adjacent ones at once, each odd one after its even
    // neighbours: have several blocks (1500 particles, blocks of >= 512 rows)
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

/// The per-particle work (body forces, kicks, drift) runs inside the pair pass, block by block as
/// each block's contact sums complete: every particle must get it exactly once whatever the number
/// of blocks (1 to 5, odd and even). Free fall on a sparse lattice (no contacts, no walls): after
/// k steps every particle has fallen g t²/2 and moves at g t, the same bits for all.
#[test]
fn every_block_is_integrated_once_for_any_block_count() {
    use granbub_dem::particles::Particles;
    let (dt, k, g) = (1e-5, 40u64, 9.81);
    for n in [1, 512, 513, 1100, 1600, 2100] {
        let mut p = Particles::new();
        let side = (n as f64).cbrt().ceil() as usize;
        for i in 0..n {
            let c = [i % side, (i / side) % side, i / (side * side)];
            p.push(
                c.map(|c| 0.1 + 4e-3 * c as f64),
                common::R,
                common::RHO,
                0,
                0,
            );
        }
        let mut sys = common::system(p, 0.5, 0.3, dt, [0.0; 3], [1.0; 3]);
        sys.config.gravity = [0.0, -g, 0.0];
        sys.run(k).unwrap();
        let blocks = n.div_ceil(sys.neighbours.block);
        let t = k as f64 * dt;
        let v0 = sys.particles.velocity[0];
        assert!(
            (v0[1] + g * t).abs() < 1e-9 * g * t,
            "n = {n} ({blocks} blocks): v_y {} != -g t = {}",
            v0[1],
            -g * t
        );
        for i in 0..n {
            assert_eq!(sys.particles.velocity[i], v0, "n = {n}, particle {i}");
            // (the particles are re-sorted by cell: the id is the index they were pushed at)
            let id = sys.particles.id[i] as usize;
            let fall = 0.1 + 4e-3 * ((id / side) % side) as f64 - sys.particles.position[i][1];
            assert!(
                (fall - 0.5 * g * t * t).abs() < 1e-6 * 0.5 * g * t * t,
                "n = {n} ({blocks} blocks), particle {i}: fell {fall} m, g t²/2 = {}",
                0.5 * g * t * t
            );
        }
    }
}

/// The AVX-512 versions of the pair pass and contact kernel (run where the CPU has AVX-512F)
/// give the same bits as the AVX2 baseline: 600 steps of the vibrated bed, forced to the baseline
/// and not. (On a CPU without AVX-512 both runs take the baseline.)
#[test]
fn avx512_and_baseline_kernels_give_the_same_bits() {
    let run = |baseline: bool| {
        granbub_dem::simd::force_baseline(baseline);
        let mut sys = common::vibrated_bed(1500, 5, 2);
        sys.run(600).unwrap();
        granbub_dem::simd::force_baseline(false);
        sys.state_hash()
    };
    eprintln!("AVX-512 on this CPU: {}", granbub_dem::simd::avx512());
    assert_eq!(run(false), run(true), "AVX-512 vs baseline");
}
