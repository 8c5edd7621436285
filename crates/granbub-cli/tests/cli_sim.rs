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
        (
            vec!["check", "--case", "demo", "--set", "gas.drag=ergun"],
            "gas.drag = \"ergun\": must be one of koch_hill, di_felice, beetstra, gidaspow, wen_yu",
        ),
        (
            vec![
                "check",
                "--case",
                "demo",
                "--set",
                "gas.void_fraction=center",
            ],
            "gas.void_fraction = \"center\": must be one of divided, centre",
        ),
        (
            vec!["run", "--case", "demo", "--set", "gas.inlet_frame=wall"],
            "gas.inlet_frame = \"wall\": must be one of box, lab",
        ),
        (
            vec![
                "check",
                "--case",
                "demo",
                "--set",
                "contact.normal_force=hooke",
            ],
            "contact.normal_force = \"hooke\": must be one of liggghts, clip_attractive",
        ),
        (
            vec!["check", "--case", "demo", "--set", "stop.decided_hold=-1"],
            "stop.decided_hold = -1: must be >= 0 s",
        ),
        (
            vec![
                "check",
                "--case",
                "demo",
                "--set",
                "output.gas_window_end=0.01",
            ],
            "output.gas_window_end = 0.01: must be > the window's start, 0.05 s",
        ),
        (
            vec!["check", "--case", "demo", "--eps", "0.95", "--no-probe"],
            "--eps 0.95",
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

#[test]
fn check_gives_u_over_umf_under_both_laws_and_a_measured_rate() {
    let cache = tempfile::tempdir().unwrap();
    let out = granbub()
        .args([
            "check", "--case", "demo", "--json", "--rate", "2e6", "--cache",
        ])
        .arg(cache.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["fluidization"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    let mid = &rows[1];
    assert!((mid["eps"].as_f64().unwrap() - 0.4).abs() < 1e-12);
    // Ergun (Eq. 4.2) U_mf,b = 1.148 m/s at ε = 0.4; Koch-Hill's homogeneous U_mf is higher
    // (1.18 m/s), so U = 1.13 m/s sits further below it.
    let ergun = mid["u_over_umf_ergun"].as_f64().unwrap();
    let kh = mid["u_over_umf_drag"].as_f64().unwrap();
    assert!((ergun - 1.13 / 1.148).abs() < 2e-3, "{ergun}");
    assert!(kh < ergun && kh > 0.9, "{kh}");
    // U_mf grows with ε: U/U_mf falls.
    assert!(rows[0]["u_over_umf_drag"].as_f64() > rows[2]["u_over_umf_drag"].as_f64());
    let wall = v["estimated_wall_seconds"].as_f64().unwrap();
    let ps = v["particle_steps"].as_f64().unwrap();
    assert!((wall - ps / 2e6).abs() < 1e-6 * wall);
    assert_eq!(v["rate"]["source"], "--rate");
    // Another drag law changes the second column only.
    let out = granbub()
        .args(["check", "--case", "demo", "--json", "--rate", "2e6"])
        .args(["--set", "gas.drag=wen_yu", "--cache"])
        .arg(cache.path())
        .output()
        .unwrap();
    let w: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let wy = &w["fluidization"][1];
    assert_eq!(wy["u_over_umf_ergun"].as_f64(), Some(ergun));
    assert!((wy["u_over_umf_drag"].as_f64().unwrap() - kh).abs() > 1e-3);
    // Without --rate and without a probe no estimate is invented.
    let out = granbub()
        .args(["check", "--case", "demo", "--no-probe", "--cache"])
        .arg(cache.path())
        .output()
        .unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(s.contains("no rate measured on this machine"), "{s}");
    assert!(s.contains("koch_hill"), "{s}");
}
