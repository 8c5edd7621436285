//! `benchmark::time_interleaved`: timing beds in turns runs each exactly turns × its block steps
//! and leaves the same state as running them one after the other (the turns change nothing).

mod common;
use granbub_dem::benchmark::time_interleaved;

#[test]
fn beds_timed_in_turns_run_their_steps_and_end_in_the_state_of_a_straight_run() {
    let mut systems = vec![
        common::vibrated_bed(300, 3, 1),
        common::vibrated_bed(500, 4, 1),
    ];
    let r = time_interleaved(&mut systems, 10, 3, &[7, 4], true).unwrap();
    assert_eq!((r[0].steps, r[1].steps), (21, 12));
    assert_eq!((systems[0].step, systems[1].step), (31, 22));
    assert_eq!((r[0].particles, r[1].particles), (300, 500));
    assert!(r
        .iter()
        .all(|x| x.particle_steps_per_second > 0.0 && x.vibrated));
    for (sys, (n, seed, steps)) in systems.iter().zip([(300, 3, 31), (500, 4, 22)]) {
        let mut straight = common::vibrated_bed(n, seed, 1);
        straight.container.frame = granbub_dem::container::VibrationFrame::Lab;
        straight.run(steps).unwrap();
        assert_eq!(sys.state_hash(), straight.state_hash(), "{n} particles");
    }
}
