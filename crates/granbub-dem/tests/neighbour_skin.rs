//! The Verlet skin sets the cost of the neighbour search, not the physics: the list holds every
//! pair within R_i + R_j + skin and is rebuilt before any particle has moved skin/2, so two runs
//! with different skins compute the same contacts and differ only by the round-off of another
//! summation order. A list restored from a checkpoint keeps the skin it was built with until its
//! next build, so a run resumed with another skin misses no contact either.

mod common;
use granbub_dem::neighbour::{NeighbourList, DEFAULT_SKIN};
use granbub_dem::system::DemSystem;

fn bed_with_skin(skin: f64) -> DemSystem {
    let mut sys = common::vibrated_bed(1200, 5, 1);
    sys.config.skin = skin;
    sys.neighbours = NeighbourList::new(skin);
    sys
}

fn max_position_difference(a: &DemSystem, b: &DemSystem) -> f64 {
    // both keep the lattice's ids; the re-sorts may order them differently
    let mut at = vec![[0.0; 3]; a.particles.len()];
    for (k, &id) in a.particles.id.iter().enumerate() {
        at[id as usize] = a.particles.position[k];
    }
    b.particles
        .id
        .iter()
        .zip(&b.particles.position)
        .map(|(&id, x)| {
            let y = at[id as usize];
            (0..3).map(|k| (x[k] - y[k]).abs()).fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

#[test]
fn the_skin_changes_the_cost_not_the_contacts() {
    // a settling, vibrated lattice: fast particles, many rebuilds, contacts forming
    let mut wide = bed_with_skin(DEFAULT_SKIN);
    let mut narrow = bed_with_skin(0.08e-3);
    for _ in 0..4 {
        wide.run(300).unwrap();
        narrow.run(300).unwrap();
        assert_eq!(
            wide.stats.contacts, narrow.stats.contacts,
            "contacts at step {}",
            wide.step
        );
    }
    let (bw, bn) = (wide.neighbours.builds, narrow.neighbours.builds);
    assert!(
        bn >= 2 * bw && bw >= 3,
        "builds: {bw} at 0.3 mm, {bn} at 0.08 mm"
    );
    assert!(
        narrow.neighbours.n_pairs() < wide.neighbours.n_pairs(),
        "a narrower skin lists fewer candidates"
    );
    // Round-off only. The re-sorts come at other steps, so the contact sums are added in
    // another order, and a granular bed amplifies such differences ~100-fold every 300 steps
    // (1e-15 m after these 1200 steps, 1e-11 m after 1800, 1e-6 m after 2400): compare before
    // that growth reaches the contacts, far below the overlaps (~1e-5 m).
    let dx = max_position_difference(&wide, &narrow);
    assert!(dx < 1e-12, "positions differ by {dx:e} m");
}

#[test]
fn a_restored_list_is_rebuilt_when_its_own_skin_says() {
    let narrow = 0.08e-3;
    let mut original = bed_with_skin(narrow);
    original.run(300).unwrap();
    let saved = original.save_state();
    // the original's next build
    let b0 = original.neighbours.builds;
    let mut next_build = None;
    for _ in 0..2000 {
        original.step().unwrap();
        if original.neighbours.builds > b0 {
            next_build = Some(original.step);
            break;
        }
    }
    let next_build = next_build.expect("a build within 2000 steps");
    // resumed with the default (wider) skin: it must rebuild at the same step, not later
    let mut resumed = bed_with_skin(DEFAULT_SKIN);
    resumed.load_state(&saved).unwrap();
    assert_eq!(resumed.neighbours.built_skin, narrow);
    while resumed.neighbours.builds == b0 {
        resumed.step().unwrap();
        assert!(resumed.step <= next_build, "rebuilt too late");
    }
    assert_eq!(resumed.step, next_build);
    assert_eq!(resumed.neighbours.built_skin, DEFAULT_SKIN);
}

#[test]
fn a_checkpoint_without_the_skin_reads_as_the_default_skin() {
    let mut sys = bed_with_skin(DEFAULT_SKIN);
    sys.run(100).unwrap();
    let state = sys.save_state();
    // a checkpoint of an older version ends before the skin (one f64)
    let older = &state[..state.len() - 8];
    let mut restored = bed_with_skin(0.1e-3);
    restored.load_state(older).unwrap();
    assert_eq!(restored.neighbours.built_skin, DEFAULT_SKIN);
    assert_eq!(restored.state_hash(), sys.state_hash());
    // and a corrupt skin is refused
    let mut bad = state.clone();
    let n = bad.len();
    bad[n - 8..].copy_from_slice(&(-1.0f64).to_le_bytes());
    assert!(bed_with_skin(DEFAULT_SKIN).load_state(&bad).is_err());
}
