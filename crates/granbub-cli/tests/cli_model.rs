//! End-to-end tests of `granbub model`, `granbub map` and `granbub plot`.

use std::path::Path;

use assert_cmd::Command;
use serde_json::Value;

fn granbub() -> Command {
    Command::cargo_bin("granbub").expect("binary builds")
}

struct Out {
    code: i32,
    stdout: String,
    stderr: String,
}

fn run(args: &[&str]) -> Out {
    let o = granbub().args(args).output().expect("runs");
    Out {
        code: o.status.code().expect("exit code"),
        stdout: String::from_utf8(o.stdout).expect("utf8 stdout"),
        stderr: String::from_utf8(o.stderr).expect("utf8 stderr"),
    }
}

fn json(args: &[&str]) -> Value {
    let o = run(args);
    assert_eq!(o.code, 0, "{}", o.stderr);
    serde_json::from_str(&o.stdout).expect("stdout is one JSON object")
}

/// Asserts a usage error: exit code 2, a single `error: ...` line on stderr containing `needles`.
fn assert_usage_error(args: &[&str], needles: &[&str]) {
    let o = run(args);
    assert_eq!(o.code, 2, "args {args:?}: stderr {}", o.stderr);
    assert!(o.stdout.is_empty(), "args {args:?}: stdout {}", o.stdout);
    let lines: Vec<&str> = o.stderr.lines().collect();
    assert_eq!(
        lines.len(),
        1,
        "args {args:?}: one-line error, got {:?}",
        o.stderr
    );
    assert!(lines[0].starts_with("error: "), "{}", lines[0]);
    for n in needles {
        assert!(
            lines[0].contains(n),
            "args {args:?}: '{}' lacks '{n}'",
            lines[0]
        );
    }
}

fn f(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("key {key} missing in {v}"))
}

#[test]
fn json_has_exactly_the_documented_keys_and_paper_values() {
    let small = json(&["model", "--d-star", "0.5", "--w-star", "0.15", "--json"]);
    let keys: Vec<&str> = small
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    let mut sorted = keys.clone();
    sorted.sort_unstable();
    assert_eq!(
        sorted,
        ["Ar_b", "Re_b", "U_b_star", "U_c_star", "U_mf_b", "drho_nb", "k"],
        "{small}"
    );
    assert!((f(&small, "U_c_star") - 0.5320).abs() < 1e-4, "{small}");
    assert!((f(&small, "Ar_b") / 3.402e5 - 1.0).abs() < 1e-3);
    assert!((f(&small, "Re_b") - 88.75).abs() < 0.01);
    assert!((f(&small, "k") - 51.43).abs() < 0.005);
    assert!((f(&small, "U_mf_b") - 1.148).abs() < 1e-3);
    assert!(f(&small, "drho_nb") > 1.0 && f(&small, "U_b_star") > 1.0);

    let large = json(&["model", "--d-star", "1.5", "--w-star", "0.15", "--json"]);
    assert!((f(&large, "U_c_star") - 1.2935).abs() < 1e-4, "{large}");
    assert!(f(&large, "drho_nb") < 1.0);
}

#[test]
fn regime_appears_with_drho() {
    for (d, r, name) in [
        ("1.75", "0.5", "rising_bubble"),
        ("2", "0.9", "rising_finger"),
        ("0.5", "1.1", "disintegrating_bubble"),
        ("1.25", "1.75", "sinking_droplet"),
    ] {
        let v = json(&[
            "model", "--d-star", d, "--w-star", "0.15", "--drho", r, "--json",
        ]);
        assert_eq!(v["regime"], name, "({d}, {r}): {v}");
        assert_eq!(v.as_object().unwrap().len(), 8);
    }
}

#[test]
fn velocity_and_reynolds_inputs() {
    let v = json(&["model", "--d-star", "1.5", "--u", "1.13", "--json"]);
    assert!(
        (f(&v, "Re_b") - 1.13 * 1.16e-3 / 1.5e-5).abs() < 1e-9,
        "{v}"
    );
    // U_mf,b is a property of the bed, not of U.
    assert!((f(&v, "U_mf_b") - 1.148).abs() < 1e-3);
    let v = json(&[
        "model", "--d-star", "1.5", "--re-b", "50", "--ar-b", "1e5", "--json",
    ]);
    assert_eq!(f(&v, "Re_b"), 50.0);
    assert_eq!(f(&v, "Ar_b"), 1e5);
    let o = run(&["model", "--d-star", "1.5", "--u", "1.13", "--re-b", "80"]);
    assert_eq!(o.code, 2, "--u and --re-b conflict");
}

#[test]
fn table_output_is_readable() {
    let o = run(&["model", "--d-star", "2", "--drho", "0.9"]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    for key in [
        "Ar_b", "Re_b", "U_mf_b", "k", "U_c_star", "U_b_star", "drho_nb", "regime",
    ] {
        assert!(
            o.stdout.lines().any(|l| l.trim_start().starts_with(key)),
            "no row {key} in\n{}",
            o.stdout
        );
    }
    assert!(o.stdout.contains("rising_finger"), "{}", o.stdout);
    assert!(
        o.stderr.is_empty(),
        "no warning inside 0.4 < d* < 2.5: {}",
        o.stderr
    );
}

#[test]
fn bad_inputs_exit_2_with_one_line_naming_the_flag() {
    assert_usage_error(&["model", "--d-star", "0"], &["--d-star", "> 0"]);
    assert_usage_error(&["model", "--d-star", "-1"], &["--d-star", "> 0"]);
    assert_usage_error(
        &["model", "--d-star", "1", "--w-star", "1"],
        &["--w-star", "[0, 1)"],
    );
    assert_usage_error(
        &["model", "--d-star", "1", "--w-star", "-0.1"],
        &["--w-star", "[0, 1)"],
    );
    assert_usage_error(
        &["model", "--d-star", "1", "--eps", "0"],
        &["--eps", "(0, 1)"],
    );
    assert_usage_error(
        &["model", "--d-star", "1", "--eps", "1"],
        &["--eps", "(0, 1)"],
    );
    assert_usage_error(
        &["model", "--d-star", "1", "--rho-b", "1.0"],
        &["--rho-b", "ρ_g"],
    );
    assert_usage_error(&["model", "--d-star", "NaN"], &["--d-star", "finite"]);
    assert_usage_error(&["model", "--d-star", "inf"], &["--d-star", "finite"]);
    assert_usage_error(
        &["model", "--d-star", "1", "--re-b", "-5"],
        &["--re-b", "> 0"],
    );
    assert_usage_error(
        &["model", "--d-star", "1", "--re-b", "inf"],
        &["--re-b", "finite"],
    );
    assert_usage_error(
        &["model", "--d-star", "1", "--drho", "-0.5"],
        &["--drho", ">= 0"],
    );
    assert_usage_error(&["model", "--d-star", "1", "--nu", "0"], &["--nu", "> 0"]);
    for range in [
        "0.4:3",
        "a:3:0.1",
        "0.4:3:0",
        "3:0.4:0.1",
        "0:3:0.1",
        "0.4:nan:0.1",
    ] {
        assert_usage_error(
            &["model", "curve", "--d-star-range", range, "--csv"],
            &["--d-star-range", range],
        );
    }
    // clap's own parse errors exit 2 as well.
    let o = run(&["model", "--d-star", "abc"]);
    assert_eq!(o.code, 2);
}

#[test]
fn outside_validity_warns_but_answers() {
    let o = run(&["model", "--d-star", "3", "--json"]);
    assert_eq!(o.code, 0);
    assert!(
        o.stderr.starts_with("warning: ") && o.stderr.contains("0.4 < d* < 2.5"),
        "{}",
        o.stderr
    );
    let v: Value = serde_json::from_str(&o.stdout).unwrap();
    assert!(f(&v, "U_c_star") > 1.0);
}

#[test]
fn curve_csv_header_and_rows() {
    let o = run(&[
        "model",
        "curve",
        "--w-star",
        "0.15",
        "--d-star-range",
        "0.4:3:0.01",
        "--csv",
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let lines: Vec<&str> = o.stdout.lines().collect();
    assert_eq!(lines[0], "d_star,U_c_star,U_b_star,drho_nb");
    assert_eq!(lines.len(), 1 + 261, "0.4..=3 step 0.01");
    assert!(lines[1].starts_with("0.4,"), "{}", lines[1]);
    assert!(lines[2].starts_with("0.41,"), "{}", lines[2]);
    assert!(lines[261].starts_with("3,"), "{}", lines[261]);
    let row: Vec<f64> = lines[11].split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(row[0], 0.5);
    assert!((row[1] - 0.5320).abs() < 1e-4, "{row:?}");
    // 0.4 is on the edge of the validity range: one warning line.
    assert_eq!(o.stderr.lines().count(), 1, "{}", o.stderr);
}

fn assert_png(path: &Path) {
    let bytes = std::fs::read(path).expect("png written");
    assert!(
        bytes.len() > 10_000,
        "{} is only {} bytes",
        path.display(),
        bytes.len()
    );
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
}

fn assert_svg(path: &Path) {
    let text = std::fs::read_to_string(path).expect("svg written");
    assert!(
        text.starts_with("<svg") || text.starts_with("<?xml"),
        "{}",
        &text[..50]
    );
    assert!(
        text.contains("</svg>") && text.contains("<text"),
        "labels present"
    );
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn map_and_plots_write_png_and_svg() {
    let dir = tempfile::tempdir().unwrap();
    let points = dir.path().join("points.csv");
    std::fs::write(
        &points,
        "d_star,drho,regime,source\n1.75,0.5,rising_bubble,sim\n2,0.9,rising_finger,exp\n",
    )
    .unwrap();
    let cone = dir.path().join("cone.csv");
    std::fs::write(&cone, "d_star,drho_upper\n1.05,1.02\n2,1.3\n3,1.5\n").unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let png = dir.path().join("map.png");
    let svg = dir.path().join("map.svg");
    for out in [&png, &svg] {
        let o = run(&[
            "map",
            "--out",
            &s(out),
            "--points",
            &s(&points),
            "--cone",
            &s(&cone),
        ]);
        assert_eq!(o.code, 0, "{}", o.stderr);
    }
    assert_png(&png);
    assert_svg(&svg);
    for fig in ["gas-shift", "neutral-buoyancy"] {
        let png = dir.path().join(format!("{fig}.png"));
        let svg = dir.path().join(format!("{fig}.svg"));
        for out in [&png, &svg] {
            let o = run(&["plot", fig, "--out", &s(out)]);
            assert_eq!(o.code, 0, "{}", o.stderr);
        }
        assert_png(&png);
        assert_svg(&svg);
    }
    // No temp files left behind.
    assert!(
        entries(dir.path()).iter().all(|n| !n.contains(".tmp")),
        "{:?}",
        entries(dir.path())
    );
}

#[test]
fn no_output_file_on_error() {
    let dir = tempfile::tempdir().unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let out = dir.path().join("map.png");
    let bad = dir.path().join("bad.csv");
    std::fs::write(
        &bad,
        "d_star,drho,regime,source\n1.75,0.5,rising_bubble,sim\n\n2,0.9,boiling,sim\n",
    )
    .unwrap();
    assert_usage_error(
        &["map", "--out", &s(&out), "--points", &s(&bad)],
        &["--points", "line 4", "boiling"],
    );
    let bad_cone = dir.path().join("cone.csv");
    std::fs::write(&bad_cone, "d_star,drho_upper\n2,1.3\n1.5,1.2\n").unwrap();
    assert_usage_error(
        &["map", "--out", &s(&out), "--cone", &s(&bad_cone)],
        &["--cone", "line 3"],
    );
    assert_usage_error(
        &[
            "map",
            "--out",
            &s(&out),
            "--points",
            &s(&dir.path().join("missing.csv")),
        ],
        &["--points", "missing.csv"],
    );
    assert_usage_error(
        &["map", "--out", &s(&out), "--w-star", "1.5"],
        &["--w-star"],
    );
    assert_usage_error(
        &["map", "--out", &s(&out), "--eps", "nan"],
        &["--eps", "finite"],
    );
    let jpg = dir.path().join("map.jpg");
    assert_usage_error(&["map", "--out", &s(&jpg)], &["--out", ".png or .svg"]);
    assert_usage_error(
        &["plot", "gas-shift", "--out", &s(&jpg)],
        &["--out", ".png or .svg"],
    );
    assert_usage_error(
        &[
            "plot",
            "neutral-buoyancy",
            "--out",
            &s(&out),
            "--w-stars",
            "0,1.5",
        ],
        &["--w-stars", "[0, 1]"],
    );
    assert_eq!(
        entries(dir.path()),
        ["bad.csv", "cone.csv"],
        "no image, no temp file"
    );

    // An --out in a folder that does not exist is the user's input: exit 2 naming --out, and
    // nothing written.
    let o = run(&["map", "--out", &s(&dir.path().join("no/such/dir/map.png"))]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.starts_with("error: --out ") && o.stderr.lines().count() == 1,
        "{}",
        o.stderr
    );
    assert_eq!(entries(dir.path()), ["bad.csv", "cone.csv"]);
}

#[test]
fn existing_output_survives_a_failed_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("map.svg");
    std::fs::write(&out, "old").unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "d_star,drho,regime,source\n1,abc,rising_bubble,sim\n").unwrap();
    let o = run(&[
        "map",
        "--out",
        out.to_str().unwrap(),
        "--points",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("line 2"), "{}", o.stderr);
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
}

#[test]
fn a_reader_that_goes_away_ends_the_output_quietly() {
    // `granbub model curve --csv | head -1`: 1.6 MB of rows into a pipe whose reader leaves after
    // the first bytes; the process ends by SIGPIPE, as Unix filters do, and does not panic
    use std::io::Read;
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("granbub"))
        .args([
            "model",
            "curve",
            "--d-star-range",
            "0.5:2.5:0.0001",
            "--csv",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("runs");
    let mut head = [0u8; 32];
    child.stdout.take().unwrap().read_exact(&mut head).unwrap();
    assert!(head.starts_with(b"d_star,U_c_star"));
    // the pipe's read end is dropped here
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        o.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {err}",
        o.status
    );
}

/// `--finite-cluster`: the 2-D model's keys in the JSON, its columns in the curve, its curves in
/// the figures, and bad geometry or void fractions exit 2 naming the flag.
#[test]
fn finite_cluster_flags() {
    let j = json(&[
        "model",
        "--d-star",
        "2.5",
        "--w-star",
        "0.15",
        "--finite-cluster",
        "--json",
    ]);
    for k in [
        "U_c_star_2d",
        "U_b_star_2d",
        "drho_nb_2d",
        "U_c_star_2d_mean",
        "pressure_drop_2d",
    ] {
        assert!(j[k].is_f64(), "{k}: {j}");
    }
    // a finite square draws less gas than the paper's columns, and continuity holds on its line
    let (uc, ub) = (f(&j, "U_c_star_2d"), f(&j, "U_b_star_2d"));
    assert!(uc > 1.0 && uc < f(&j, "U_c_star"), "{j}");
    assert!((0.15 * uc + 0.85 * ub - 1.0).abs() < 1e-9, "{j}");
    assert!(f(&j, "drho_nb_2d") < f(&j, "drho_nb"), "{j}");
    // without the flag, no 2-D keys
    let plain = json(&["model", "--d-star", "2.5", "--json"]);
    assert!(plain.get("U_c_star_2d").is_none());
    // the drag law and the geometry are flags
    let kh = json(&[
        "model",
        "--d-star",
        "2",
        "--finite-cluster",
        "--drag",
        "koch-hill",
        "--cluster-aspect",
        "3",
        "--json",
    ]);
    assert_eq!(kh["drag_2d"], "koch-hill");
    let o = run(&[
        "model",
        "curve",
        "--d-star-range",
        "1:2:0.5",
        "--finite-cluster",
        "--csv",
    ]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let mut lines = o.stdout.lines();
    assert_eq!(
        lines.next(),
        Some("d_star,U_c_star,U_b_star,drho_nb,U_c_star_2d,U_b_star_2d,drho_nb_2d")
    );
    assert_eq!(lines.count(), 3);
    assert_usage_error(
        &[
            "model",
            "--d-star",
            "2",
            "--finite-cluster",
            "--eps-c",
            "1.2",
        ],
        &["--eps-c"],
    );
    assert_usage_error(
        &[
            "model",
            "--d-star",
            "2",
            "--finite-cluster",
            "--cluster-bottom",
            "1.2",
        ],
        &["--cluster-bottom"],
    );
    assert_usage_error(
        &[
            "model",
            "--d-star",
            "2",
            "--w-star",
            "0",
            "--finite-cluster",
        ],
        &["--w-star"],
    );
    let d = tempfile::tempdir().unwrap();
    for (args, name) in [
        (
            vec![
                "plot",
                "gas-shift",
                "--finite-cluster",
                "--w-stars",
                "0,0.15",
            ],
            "g.png",
        ),
        (vec!["map", "--finite-cluster"], "m.png"),
    ] {
        let out = d.path().join(name);
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap()]);
        let o = run(&a);
        assert_eq!(o.code, 0, "{a:?}: {}", o.stderr);
        assert_png(&out);
    }
}
