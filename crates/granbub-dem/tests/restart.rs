//! Bit-exact restart of the DEM state: running 2n steps in one go and running n steps, saving a
//! checkpoint, restoring it into a freshly built system and running n more give identical state
//! hashes, for 1 and 2 threads. Damaged checkpoints are refused; the older one is used instead.

mod common;
use granbub_dem::checkpoint::{self, CheckpointError};
use granbub_dem::container::BoxContainer;
use granbub_dem::material::{Material, MaterialTable};
use granbub_dem::system::{DemConfig, DemSystem};

fn fresh(threads: usize) -> DemSystem {
    common::vibrated_bed(1200, 5, threads)
}

#[test]
fn restart_is_bit_exact_for_1_and_2_threads() {
    let mut straight = fresh(1);
    straight.run(3000).unwrap();
    let want = straight.state_hash();
    for threads in [1, 2] {
        let mut first = fresh(threads);
        first.run(1500).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let bytes = checkpoint::seal(&[("dem", &first.save_state())]);
        let path = checkpoint::save_rotating(dir.path(), first.step, &bytes, 2).unwrap();
        drop(first);
        let loaded = checkpoint::load_newest_valid(dir.path()).unwrap();
        assert_eq!(loaded.path, path);
        let dem = checkpoint::section(&loaded.sections, "dem").unwrap();
        let t = DemSystem::saved_time(dem).unwrap();
        assert_eq!(
            t,
            1500.0 * straight.dt,
            "the section's head gives the time of step 1500"
        );
        let mut resumed = fresh(threads);
        resumed
            .load_state(checkpoint::section(&loaded.sections, "dem").unwrap())
            .unwrap();
        resumed.run(1500).unwrap();
        assert_eq!(resumed.step, 3000);
        assert_eq!(
            resumed.state_hash(),
            want,
            "{threads} thread(s): resumed state differs"
        );
    }
}

#[test]
fn damaged_newest_checkpoint_falls_back_to_the_older_one() {
    let mut sys = fresh(1);
    let dir = tempfile::tempdir().unwrap();
    sys.run(100).unwrap();
    let older = checkpoint::save_rotating(
        dir.path(),
        sys.step,
        &checkpoint::seal(&[("dem", &sys.save_state())]),
        2,
    )
    .unwrap();
    sys.run(100).unwrap();
    let newer = checkpoint::save_rotating(
        dir.path(),
        sys.step,
        &checkpoint::seal(&[("dem", &sys.save_state())]),
        2,
    )
    .unwrap();
    sys.run(100).unwrap();
    let newest = checkpoint::save_rotating(
        dir.path(),
        sys.step,
        &checkpoint::seal(&[("dem", &sys.save_state())]),
        2,
    )
    .unwrap();
    assert!(!older.exists(), "only the newest two are kept");
    // flip one byte in the newest
    let mut b = std::fs::read(&newest).unwrap();
    let k = b.len() / 2;
    b[k] ^= 0xff;
    std::fs::write(&newest, &b).unwrap();
    let loaded = checkpoint::load_newest_valid(dir.path()).unwrap();
    assert_eq!(loaded.path, newer);
    assert_eq!(loaded.skipped.len(), 1);
    assert!(
        loaded.skipped[0].contains("checksum"),
        "{:?}",
        loaded.skipped
    );
    // truncated and foreign files are refused with clear errors
    let t = checkpoint::unseal("t", &b[..b.len() - 10]).unwrap_err();
    assert!(matches!(t, CheckpointError::Truncated(_)), "{t}");
    let f = checkpoint::unseal("f", b"hello world, not a checkpoint").unwrap_err();
    assert!(matches!(f, CheckpointError::Foreign(_)), "{f}");
    // a checkpoint of another case is refused
    let mut other = DemSystem::new(
        {
            let mut p = granbub_dem::particles::Particles::new();
            p.push([0.01, 0.01, 0.004], 0.58e-3, 6000.0, 0, 0);
            p
        },
        MaterialTable::new(vec![Material::paper_bulk()]).unwrap(),
        BoxContainer::open_top(0.02, 0.05, 0.008, 0),
        DemConfig::default(),
    )
    .unwrap();
    let e = other
        .load_state(checkpoint::section(&loaded.sections, "dem").unwrap())
        .unwrap_err();
    assert!(e.to_string().contains("particles"), "{e}");
}

/// A checkpoint whose checksum is right but whose neighbour lists break the invariants the force
/// pass relies on (rows i < j < N with partners ascending: no pair twice) is refused.
#[test]
fn a_checkpoint_with_inconsistent_neighbour_lists_is_refused() {
    let mut sys = fresh(1);
    sys.run(50).unwrap();
    let first_row = (0..sys.particles.len())
        .find(|&i| !sys.neighbours.row(i).is_empty())
        .unwrap();
    let q = sys.neighbours.row(first_row).start;

    // each damaged list is refused with the message, and the target stays as it was
    let mut target = fresh(1);
    let before = target.state_hash();
    let mut refused = |damage: &dyn Fn(&mut DemSystem)| {
        let mut bad = fresh(1);
        bad.run(50).unwrap();
        damage(&mut bad);
        let e = target.load_state(&bad.save_state()).unwrap_err();
        assert!(e.to_string().contains("half list"), "{e}");
        assert_eq!(
            target.state_hash(),
            before,
            "a refused checkpoint changes nothing"
        );
    };
    // a row that points back at (or before) its own particle
    refused(&|bad| bad.neighbours.partner[q] = first_row as u32);
    // a pair listed twice (its contact would be added twice)
    assert!(
        sys.neighbours.row(first_row).len() >= 2,
        "fixture: a row of two pairs"
    );
    refused(&|bad| bad.neighbours.partner[q + 1] = bad.neighbours.partner[q]);

    // the untouched state loads and continues
    let mut good = fresh(1);
    good.load_state(&sys.save_state()).unwrap();
    good.run(10).unwrap();
}

/// A particle sliding on the bottom wall builds up wall history; leaving the wall drops it, also
/// after a restore (the system's record of which wall slots hold history is rebuilt from the
/// checkpoint's history).
#[test]
fn wall_history_is_dropped_when_a_particle_leaves_the_wall() {
    let sliding = || {
        let mut p = granbub_dem::particles::Particles::new();
        let r = 0.6e-3;
        // 1 % of the radius into the bottom wall, sliding along x and pressing on it
        p.push([0.01, 0.99 * r, 0.004], r, 2500.0, 0, 0);
        p.velocity[0] = [0.05, -0.05, 0.0];
        DemSystem::new(
            p,
            MaterialTable::new(vec![Material::paper_bulk()]).unwrap(),
            BoxContainer::open_top(0.02, 0.05, 0.008, 0),
            DemConfig {
                gravity: [0.0, -9.81, 0.0],
                ..DemConfig::default()
            },
        )
        .unwrap()
    };
    let mut sys = sliding();
    sys.run(5).unwrap();
    assert_ne!(sys.wall_history[0][1], [0.0; 3], "sliding builds history");
    let saved = sys.save_state();

    let leave = |s: &mut DemSystem| {
        s.particles.position[0][1] += 2e-3;
        s.step().unwrap();
        assert_eq!(
            s.wall_history[0], [[0.0; 3]; 3],
            "history kept after leaving the wall"
        );
    };
    leave(&mut sys);
    let mut restored = sliding();
    restored.load_state(&saved).unwrap();
    assert_ne!(restored.wall_history[0][1], [0.0; 3]);
    leave(&mut restored);
}
