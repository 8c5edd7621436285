//! Bad input to every command gives exit code 2 and one `error:` line that names the field or
//! flag at fault, with no 300-digit numbers and no megabyte-long echo: TOML syntax errors with
//! file, line and column; type errors (negative integers, unknown enum values) naming the key;
//! huge or tiny values; derived quantities blamed on the input they came from; results that are
//! not finite; unwritable `--out` images; resumes without checkpoints; case names that would
//! leave `runs/`; cases too large for the memory; thread counts beyond the machine; analyses of
//! unfinished runs; vibration and gas settings that would blow up at the first step.
//! None of these starts a simulation: the whole file runs in about a second.

use std::path::Path;
use std::process::Command;
use std::sync::Mutex;

/// The tests of this file run one at a time. One of them holds a point's lock (an `flock` on an
/// open file) in this process while it runs `granbub`; a process that the other test forks at
/// that moment shares the lock's file description until its `exec`, so under load the lock could
/// still be held when the test had released it and the next `sweep run` expected it free.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_granbub")
}

/// One row: what is run, and the texts the error line must contain (the field first).
struct Row {
    what: &'static str,
    args: Vec<String>,
    expect: Vec<&'static str>,
}

fn row(what: &'static str, args: &[&str], expect: &[&'static str]) -> Row {
    Row {
        what,
        args: args.iter().map(|s| s.to_string()).collect(),
        expect: expect.to_vec(),
    }
}

/// Longest run of digits in `s`.
fn longest_digits(s: &str) -> usize {
    s.split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0)
}

fn check_rows(rows: &[Row], cwd: &Path) {
    let mut failures = Vec::new();
    for r in rows {
        let t0 = std::time::Instant::now();
        let o = Command::new(exe())
            .args(&r.args)
            .current_dir(cwd)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        let line = err
            .lines()
            .find(|l| l.starts_with("error: "))
            .unwrap_or("")
            .to_string();
        let mut why = Vec::new();
        if o.status.code() != Some(2) {
            why.push(format!("exit {:?}", o.status.code()));
        }
        for e in &r.expect {
            if !line.contains(e) {
                why.push(format!("`{e}` missing"));
            }
        }
        if line.chars().count() > 1100 {
            why.push(format!("error line of {} characters", line.len()));
        }
        if longest_digits(&err) > 17 {
            why.push("a number written out with more than 17 digits".into());
        }
        if t0.elapsed().as_secs_f64() > 20.0 {
            why.push(format!("took {:.1} s", t0.elapsed().as_secs_f64()));
        }
        if !why.is_empty() {
            failures.push(format!(
                "{}: {}\n  granbub {}\n  stderr: {}",
                r.what,
                why.join(", "),
                r.args.join(" "),
                err.chars().take(600).collect::<String>()
            ));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
}

#[test]
fn bad_input_names_its_field_and_exits_2() {
    let _serial = one_at_a_time();
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let w = |name: &str, text: &str| {
        std::fs::write(d.join(name), text).unwrap();
        d.join(name).display().to_string()
    };
    let syntax = w("syntax.toml", "seed = 3\n[cluster\nd_star = 1\n");
    let seed = w("seed.toml", "seed = -1\n");
    let shape = w("shape.toml", "[cluster]\nshape = \"circle\"\n");
    let steps = w("steps.toml", "[gas]\ndem_steps_per_gas_step = -3\n");
    let too_big = w("too_big.toml", "seed = 99999999999999999999999\n");
    let huge = w(
        "huge.toml",
        &format!("name = \"{}\"\n", "x".repeat(2 << 20)),
    );
    let long_name = w(
        "long_name.toml",
        &format!(
            "name = \"{}\"\n[cluster]\nd_star = -1\n",
            "y".repeat(500_000)
        ),
    );
    // a run folder that crashed before its first checkpoint
    let crashed = d.join("crashed");
    std::fs::create_dir_all(&crashed).unwrap();
    std::fs::write(
        crashed.join("case.toml"),
        granbub_sim::Case::demo().to_toml(),
    )
    .unwrap();
    std::fs::create_dir_all(d.join("empty-ckpt/checkpoints")).unwrap();
    std::fs::copy(crashed.join("case.toml"), d.join("empty-ckpt/case.toml")).unwrap();
    // analyze: a run folder without summary.json, and one with a damaged one
    for (name, summary) in [("unfinished", None), ("corrupt", Some("{\"regime\": tru"))] {
        let r = d.join(name);
        std::fs::create_dir_all(&r).unwrap();
        std::fs::copy(crashed.join("case.toml"), r.join("case.toml")).unwrap();
        std::fs::write(
            r.join("cluster.csv"),
            granbub_sim::analysis::to_csv(&[granbub_sim::analysis::FrameMetrics::default()]),
        )
        .unwrap();
        if let Some(s) = summary {
            std::fs::write(r.join("summary.json"), s).unwrap();
        }
    }
    std::fs::create_dir_all(d.join("d.png")).unwrap();
    let s = |x: &str| x.to_string();
    let crashed_s = s(crashed.to_str().unwrap());
    let empty_s = s(d.join("empty-ckpt").to_str().unwrap());
    let unfinished = s(d.join("unfinished").to_str().unwrap());
    let corrupt = s(d.join("corrupt").to_str().unwrap());
    let dpng = s(d.join("d.png").to_str().unwrap());
    let big_bed = [
        "--case",
        "paper",
        "--set",
        "geometry.width=1.5",
        "--set",
        "geometry.fill_height=0.65",
        "--set",
        "geometry.depth=0.1",
    ];
    let run_big: Vec<&str> = ["run"].iter().chain(&big_bed).copied().collect();
    let mut rows = vec![
        // 12: syntax with file, line and column; type errors naming the key
        row(
            "toml syntax",
            &["check", &syntax],
            &["syntax.toml", "line 2, column 9"],
        ),
        row("negative seed", &["check", &seed], &["seed = -1"]),
        row(
            "enum value",
            &["check", &shape],
            &["cluster.shape = \"circle\""],
        ),
        row(
            "negative count",
            &["check", &steps],
            &["gas.dem_steps_per_gas_step = -3"],
        ),
        row(
            "integer too large",
            &["check", &too_big],
            &["too_big.toml", "line 1"],
        ),
        row(
            "negative count by --set",
            &[
                "check",
                "--case",
                "demo",
                "--set",
                "gas.dem_steps_per_gas_step=-3",
            ],
            &["gas.dem_steps_per_gas_step"],
        ),
        // 13: endless and huge files, long echoed values
        row(
            "/dev/zero",
            &["check", "/dev/zero"],
            &["/dev/zero", "larger than 1 MiB"],
        ),
        row(
            "huge case file",
            &["check", &huge],
            &["huge.toml", "larger than 1 MiB"],
        ),
        row(
            "long echoed value",
            &["check", &long_name],
            &["cluster.d_star = -1"],
        ),
        // 14: huge values in exponent form
        row(
            "end time 1e308",
            &["check", "--case", "demo", "--set", "time.end_time=1e308"],
            &["time.end_time = 1e308"],
        ),
        row("d* 1e308", &["model", "--d-star", "1e308"], &["--d-star"]),
        // 15: the input that was given is named
        row(
            "rayleigh fraction 5e-324",
            &[
                "check",
                "--case",
                "demo",
                "--set",
                "time.rayleigh_fraction=5e-324",
            ],
            &["time.rayleigh_fraction = 5e-324"],
        ),
        row(
            "--u 1e308",
            &["model", "--d-star", "1.5", "--u", "1e308"],
            &["invalid --u"],
        ),
        row(
            "--nu 1e-300",
            &["map", "--nu", "1e-300", "--out", "m.png"],
            &["invalid --nu"],
        ),
        // 16: results that are not finite
        row(
            "--re-b 1e308",
            &["model", "--d-star", "1.5", "--re-b", "1e308", "--json"],
            &["--re-b", "not finite"],
        ),
        row(
            "map --re-b 1e308",
            &["map", "--re-b", "1e308", "--out", "m.png"],
            &["--re-b"],
        ),
        // 17: --out of images
        row(
            "map into a missing folder",
            &["map", "--out", "nodir/m.png"],
            &["--out nodir/m.png"],
        ),
        row(
            "map onto a folder",
            &["map", "--out", &dpng],
            &["--out", "is a folder"],
        ),
        row(
            "plot into a missing folder",
            &["plot", "gas-shift", "--out", "nodir/p.png"],
            &["--out nodir/p.png"],
        ),
        // 18: resume before the first checkpoint
        row(
            "resume, no checkpoints/",
            &["resume", &crashed_s],
            &["no valid checkpoint", "checkpoints"],
        ),
        row(
            "resume, empty checkpoints/",
            &["resume", &empty_s],
            &["no valid checkpoint"],
        ),
        // 3: names that would leave runs/
        row(
            "name ../",
            &[
                "run",
                "--case",
                "demo",
                "--set",
                "name=\"../../../escaped\"",
            ],
            &["name = \"../../../escaped\"", "--out"],
        ),
        row(
            "absolute name",
            &["run", "--case", "demo", "--set", "name=\"/tmp/abs\""],
            &["name = \"/tmp/abs\""],
        ),
        row(
            "empty name",
            &["run", "--case", "demo", "--set", "name=\"\""],
            &["name = \"\""],
        ),
        // 4: memory
        row("7e7 particles", &run_big, &["memory", "geometry.width"]),
        row(
            "bench 1e9 particles",
            &["bench", "dem", "--particles", "1000000000"],
            &["--particles 1000000000", "memory"],
        ),
        // 20: threads
        row(
            "run --threads 100000",
            &["run", "--case", "demo", "--threads", "100000", "--out", "t"],
            &["--threads 100000"],
        ),
        row(
            "resume --threads 100000",
            &["resume", &crashed_s, "--threads", "100000"],
            &["--threads 100000"],
        ),
        row(
            "demo --threads 100000",
            &["demo", "--threads", "100000", "--out", "t"],
            &["--threads 100000"],
        ),
        row(
            "render before a frame",
            &["render", &crashed_s],
            &["cluster.csv"],
        ),
        // 22: analyze without a usable summary.json
        row(
            "analyze, no summary",
            &["analyze", &unfinished],
            &["summary.json", "no checkpoint yet"],
        ),
        row(
            "analyze, damaged summary",
            &["analyze", &corrupt],
            &["summary.json", "damaged"],
        ),
        // sweep commands on a folder that holds no plan
        row(
            "sweep collect, no plan",
            &["sweep", "collect", "nosweep"],
            &["nosweep", "sweep plan"],
        ),
        row(
            "sweep run, no plan",
            &["sweep", "run", "nosweep"],
            &["nosweep"],
        ),
        row(
            "sweep run-one, no plan",
            &["sweep", "run-one", "nosweep", "--index", "0"],
            &["nosweep"],
        ),
        // 23: bounds from the physics
        row(
            "vibration 1e9 Hz",
            &[
                "check",
                "--case",
                "demo",
                "--set",
                "vibration.frequency=1e9",
            ],
            &["vibration.frequency"],
        ),
        row(
            "gas at 1000 m/s",
            &[
                "check",
                "--case",
                "demo",
                "--set",
                "gas.inlet_velocity=1000",
            ],
            &["gas.inlet_velocity = 1000", "Courant"],
        ),
    ];
    // the big bed is larger than this machine's memory (the test's premise)
    let avail = granbub_sim::resources::available_memory().unwrap();
    let need = granbub_sim::resources::run_memory(
        &granbub_sim::Case::builtin_with(
            "paper",
            &[
                "geometry.width=1.5".into(),
                "geometry.fill_height=0.65".into(),
                "geometry.depth=0.1".into(),
            ],
        )
        .unwrap(),
    );
    assert!(
        need > avail,
        "the big case ({need:e} B) fits in {avail:e} B"
    );
    rows.push(row("check stays possible", &["check"], &["no case"]));
    check_rows(&rows, d);
    // nothing was written: no runs/ folder, no escaped folder, no big run
    for p in ["runs", "escaped", "t", "m.png", "nodir"] {
        assert!(!d.join(p).exists(), "{p} was created");
    }
    assert!(!crashed.join("vtk").exists() && !crashed.join("summary.json").exists());
}

fn granbub(args: &[&str], cwd: &Path) -> std::process::Output {
    Command::new(exe())
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

fn text(o: &std::process::Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Sweep files: a key the case does not know is an error of the file (exit 2, with the nearest
/// key), not a plan of invalid points; re-planning a folder of another sweep needs --force; a
/// point whose case.toml went missing gets a failed status.json that `collect` reports.
#[test]
fn sweep_files_with_unknown_keys_foreign_folders_and_missing_cases() {
    let _serial = one_at_a_time();
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let sweep = |name: &str, body: &str| {
        std::fs::write(d.join(name), format!("base = \"demo\"\n{body}")).unwrap();
        name.to_string()
    };
    let axes = sweep("axes.toml", "[axes]\n\"cluster.d_sta\" = [1.5, 2.0]\n");
    let set = sweep(
        "set.toml",
        "[set]\ntime.end_tme = 0.1\n[axes]\n\"cluster.d_star\" = [1.5]\n",
    );
    for (file, key, hint) in [
        (&axes, "cluster.d_sta", "d_star"),
        (&set, "time.end_tme", "end_time"),
    ] {
        let o = granbub(&["sweep", "plan", file, "--out", "s"], d);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(key) && err.contains(&format!("did you mean `{hint}`")),
            "{err}"
        );
        assert!(!d.join("s/manifest.json").exists());
    }
    // a folder planned from one sweep file is not re-planned from another without --force
    let a = sweep("a.toml", "[axes]\n\"cluster.drho_star\" = [0.5, 0.9]\n");
    let b = sweep("b.toml", "[axes]\n\"cluster.d_star\" = [1.2]\n");
    let o = granbub(&["sweep", "plan", &a, "--out", "s"], d);
    assert!(o.status.success(), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("estimated"));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("-0 s"));
    let manifest = std::fs::read_to_string(d.join("s/manifest.json")).unwrap();
    let o = granbub(&["sweep", "plan", &b, "--out", "s"], d);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--out s") && err.contains("--force"), "{err}");
    assert_eq!(
        std::fs::read_to_string(d.join("s/manifest.json")).unwrap(),
        manifest
    );
    // the same file again is fine (idempotent)
    let o = granbub(&["sweep", "plan", &a, "--out", "s"], d);
    assert!(o.status.success(), "{}", text(&o));
    // a point that another process runs (holds its lock) is left to it: run-one exits 2
    let point = d.join("s/points/drho_star=0.5");
    let held = granbub_sim::lock::lock_dir(&point).unwrap();
    let o = granbub(&["sweep", "run-one", "s", "--index", "0"], d);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("in use by another granbub process")
            && err.contains(&format!("pid {}", std::process::id())),
        "{err}"
    );
    assert!(!point.join("status.json").exists() && !point.join("run").exists());
    drop(held);
    // a point without its case.toml: failed, with the reason in its status.json
    std::fs::remove_file(point.join("case.toml")).unwrap();
    std::fs::remove_file(d.join("s/points/drho_star=0.9/case.toml")).unwrap();
    let o = granbub(&["sweep", "run", "s"], d);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("status.json"));
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(point.join("status.json")).unwrap()).unwrap();
    assert_eq!(st["state"], "failed", "{st}");
    assert!(st["error"].as_str().unwrap().contains("case.toml"), "{st}");
    let o = granbub(&["sweep", "collect", "s", "--json"], d);
    assert!(o.status.success(), "{}", text(&o));
    let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        c["rows"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["status"] == "failed"),
        "{c}"
    );
    let o = granbub(&["sweep", "run-one", "s", "--index", "7"], d);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--index 7"));
    // --force re-plans it
    let o = granbub(&["sweep", "plan", &b, "--out", "s", "--force"], d);
    assert!(o.status.success(), "{}", text(&o));
}
