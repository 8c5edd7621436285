//! `granbub check/run/analyze/render`: derived numbers, one-line usage errors naming the field
//! (exit 2), refusal of an out folder that holds another run.

use assert_cmd::Command;

fn granbub() -> Command {
    Command::cargo_bin("granbub").unwrap()
}

#[test]
fn check_json_has_the_derived_numbers() {
    let out = granbub()
        .args([
            "check",
            "--case",
            "paper",
            "--json",
            "--set",
            "cluster.d_star=2",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "particles",
        "dt",
        "dt_over_rayleigh",
        "w_star",
        "d_star",
        "drho_star",
        "u_over_umf",
    ] {
        assert!(v.get(k).is_some(), "no {k}: {v}");
    }
    assert_eq!(v["d_star"].as_f64().unwrap(), 2.0);
    assert!((v["w_star"].as_f64().unwrap() - 0.15).abs() < 1e-12);
    assert!(v["dt_over_rayleigh"].as_f64().unwrap() <= 0.3);
    let text = granbub()
        .args(["check", "--case", "demo"])
        .output()
        .unwrap();
    assert!(text.status.success());
    let s = String::from_utf8_lossy(&text.stdout);
    assert!(
        s.contains("particles") && s.contains("T_R") && s.contains("U/U_mf,b"),
        "{s}"
    );
}

#[test]
fn bad_input_is_one_line_naming_the_field_exit_2() {
    for (args, want) in [
        (
            vec!["check", "--case", "demo", "--set", "cluster.d_star=-1"],
            "cluster.d_star = -1: must be > 0",
        ),
        (
            vec!["check", "--case", "demo", "--set", "cluster.d_star=abc"],
            "cluster.d_star",
        ),
        (
            vec!["check", "--case", "demo", "--set", "gas.inlet_velocty=1"],
            "did you mean `inlet_velocity`",
        ),
        (vec!["check", "--case", "nope"], "unknown case `nope`"),
        (vec!["check"], "no case"),
        (
            vec!["run", "--case", "demo", "--set", "time.dt=1"],
            "time.dt = 1: must be <= 0.3 T_R",
        ),
        (vec!["analyze", "/nonexistent/run"], "not a run folder"),
        (vec!["render", "/nonexistent/run"], "not a run folder"),
    ] {
        let out = granbub().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn case_file_errors_name_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("c.toml");
    std::fs::write(&f, "[cluster]\nd_star = 2\ndrho = 0.9\n").unwrap();
    let out = granbub()
        .args(["check", f.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cluster.drho") && err.contains("`drho_star`"),
        "{err}"
    );
}

#[test]
fn run_refuses_a_folder_holding_another_run() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("case.toml"), "name = \"x\"\n").unwrap();
    let out = granbub()
        .args([
            "run",
            "--case",
            "demo",
            "--out",
            dir.path().to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("holds another run") && err.contains("--force"),
        "{err}"
    );
}
