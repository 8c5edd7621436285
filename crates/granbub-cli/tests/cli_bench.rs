//! `granbub bench scaling`: two beds timed in turns in one process; the JSON reports both with the
//! steps each ran (turns × its block; the small bed's block scaled by N_large/N_small) and the
//! cost growth; bad options exit 2 naming the option.

use std::path::PathBuf;
use std::process::Command;

fn excerpt() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../granbub-dem/tests/fixtures/bed_excerpt.data")
}

fn granbub(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_granbub"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn scaling_times_two_beds_in_turns_and_reports_the_cost_growth() {
    let bed = excerpt();
    let bed = bed.to_str().unwrap();
    let o = granbub(&[
        "bench",
        "scaling",
        "--small",
        bed,
        "--large",
        bed,
        "--large-tile",
        "2",
        "--turns",
        "2",
        "--block",
        "5",
        "--warm",
        "5",
        "--threads",
        "1",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (small, large) = (&v["small"], &v["large"]);
    let ns = small["particles"].as_u64().unwrap();
    assert!(ns > 10, "{v}");
    assert_eq!(large["particles"].as_u64().unwrap(), 2 * ns);
    assert_eq!(large["steps"], 10, "turns × block");
    assert_eq!(small["steps"], 20, "turns × block × N_large/N_small");
    assert_eq!(v["turns"], 2);
    let g = v["cost_growth_percent"].as_f64().unwrap();
    let want = 100.0
        * (small["particle_steps_per_second"].as_f64().unwrap()
            / large["particle_steps_per_second"].as_f64().unwrap()
            - 1.0);
    assert!(
        (g - want).abs() < 1e-9 * want.abs().max(1.0),
        "{g} vs {want}"
    );
}

#[test]
fn scaling_refuses_bad_options_with_exit_2() {
    let bed = excerpt();
    let bed = bed.to_str().unwrap();
    for (args, needle) in [
        (vec!["--turns", "0"], "--turns"),
        (vec!["--block", "0"], "--block"),
        (vec!["--large-tile", "0"], "--large"),
        (vec!["--threads", "0"], "--threads"),
    ] {
        let mut a = vec!["bench", "scaling", "--small", bed, "--large", bed];
        a.extend(args);
        let o = granbub(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{a:?}: {err}");
    }
    let o = granbub(&["bench", "scaling", "--small", "bed.data.gz", "--large", bed]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("gzip -dk"));
}
