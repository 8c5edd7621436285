//! `granbub compare DIR...`: runs side by side (table, CSV, rise figure) from the two full demo
//! runs shipped as fixtures (a rising bubble and a sinking droplet), and its usage errors.

use assert_cmd::Command;
use std::path::PathBuf;

fn granbub() -> Command {
    Command::cargo_bin("granbub").unwrap()
}

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../granbub-sim/tests/fixtures/runs")
        .join(name)
}

#[test]
fn compare_tabulates_and_draws_two_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let (png, csv) = (tmp.path().join("rise.png"), tmp.path().join("runs.csv"));
    let out = granbub()
        .arg("compare")
        .arg(fixture("demo_rising_bubble"))
        .arg(fixture("demo_sinking_droplet"))
        .args(["--label", "cluster.drho_star", "--out"])
        .arg(&png)
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("| cluster"))
        .collect();
    assert_eq!(rows.len(), 2, "{stdout}");
    assert!(rows[0].contains("cluster.drho_star = 0.5") && rows[0].contains("rising_bubble"));
    assert!(rows[1].contains("cluster.drho_star = 1.75") && rows[1].contains("sinking_droplet"));
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    // the CSV: one row per run; the rising run rose and the sinking one sank, over the whole run
    // and at the time both reached
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 2);
    let num = |r: &Vec<String>, c: &str| r[col(c)].parse::<f64>().unwrap();
    assert!(num(&rows[0], "rise_w_c") > 0.5, "{text}");
    assert!(num(&rows[1], "rise_w_c") < -0.3, "{text}");
    let t = num(&rows[0], "common_time");
    assert!(t > 1.0 && t <= num(&rows[0], "end_time").min(num(&rows[1], "end_time")));
    assert!(num(&rows[0], "rise_common_w_c") > 0.5 && num(&rows[1], "rise_common_w_c") < -0.3);
    assert!(num(&rows[0], "u_c_star_line") > 1.0 && num(&rows[1], "u_c_star_line") > 1.0);
}

#[test]
fn compare_names_the_bad_label_and_the_folder_that_is_not_a_run() {
    let out = granbub()
        .arg("compare")
        .arg(fixture("demo_rising_bubble"))
        .args(["--label", "time.no_such_key"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--label time.no_such_key: no such key"),
        "{err}"
    );
    let tmp = tempfile::tempdir().unwrap();
    let out = granbub().arg("compare").arg(tmp.path()).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("case.toml") && err.contains("not a run folder"),
        "{err}"
    );
}
