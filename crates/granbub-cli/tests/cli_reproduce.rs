//! `granbub reproduce FIGURE --scale tiny --out DIR` end to end as a child process: the plan, the
//! runs, the figure and the table; the same command again runs nothing and writes the same
//! table; fig2d on a fig3a folder uses its runs; bad figure, scale, --out and --jobs exit 2.

use std::path::Path;
use std::process::{Command, Output};

fn granbub(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granbub"))
        .args(args)
        .env_remove("GRANBUB_CACHE")
        .env_remove("GRANBUB_SWEEP_RUNNER")
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{out}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// Asserts exit 2 (bad input) with `needle` in the one-line error.
fn usage_error(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(needle), "{needle:?} not in: {err}");
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The data rows of a Markdown table (after the header and the rule).
fn md_rows(md: &str) -> Vec<Vec<String>> {
    md.lines()
        .filter(|l| l.starts_with("| "))
        .skip(1)
        .map(|l| {
            l.trim_matches('|')
                .split(" | ")
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect()
}

/// The fields of a CSV line (quoted fields may hold commas).
fn csv_line(l: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut quoted = false;
    let mut chars = l.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                chars.next();
                out.last_mut().unwrap().push('"');
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(String::new()),
            c => out.last_mut().unwrap().push(c),
        }
    }
    out
}

/// The files (not folders) under `root`, at any depth.
fn files_under(root: &Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                files.push(p);
            }
        }
    }
    files
}

fn summaries(dir: &Path) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = std::fs::read_dir(dir.join("points"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("run/summary.json").exists())
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                read(&p.join("run/summary.json")),
            )
        })
        .collect();
    v.sort();
    v
}

const RUN: [&str; 4] = ["--scale", "tiny", "--threads-per-run", "1"];

fn reproduce(figure: &str, dir: &Path) -> Output {
    reproduce_with(figure, dir, &[])
}

/// `reproduce FIGURE --out DIR EXTRA...` at the tiny scale.
fn reproduce_with(figure: &str, dir: &Path, extra: &[&str]) -> Output {
    let d = dir.to_str().unwrap();
    let mut args = vec!["reproduce", figure, "--out", d];
    args.extend(extra);
    args.extend(RUN);
    granbub(&args)
}

#[test]
fn fig5_runs_end_to_end_and_the_same_command_resumes_without_new_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("fig5");
    let out = ok(&reproduce("fig5", &dir));
    assert!(out.contains("5 points: 5 done now"), "{out}");
    // the case and the sweep a user can read
    let case = read(&dir.join("case.toml"));
    assert_eq!(
        case,
        read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/tiny.toml"))
    );
    let sweep = read(&dir.join("sweep.toml"));
    for p in [
        "\"cluster.d_star\" = 1.75, \"cluster.drho_star\" = 0.5",
        "\"cluster.d_star\" = 2.0, \"cluster.drho_star\" = 0.9",
        "\"cluster.d_star\" = 0.5, \"cluster.drho_star\" = 1.1",
        "\"cluster.d_star\" = 1.25, \"cluster.drho_star\" = 1.75",
        "\"cluster.d_star\" = 1.75, \"cluster.drho_star\" = 1.2",
    ] {
        assert!(sweep.contains(p), "{p} not in\n{sweep}");
    }
    for r in [
        "rising_bubble",
        "rising_finger",
        "disintegrating_bubble",
        "sinking_droplet",
        "stagnant_cone",
    ] {
        let png = std::fs::read(dir.join("fig5").join(format!("{r}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG") && png.len() > 1000, "{r}");
    }
    let md = read(&dir.join("table.md"));
    let rows = md_rows(&md);
    assert_eq!(rows.len(), 5, "{md}");
    let csv = read(&dir.join("table.csv"));
    let head = csv_line(csv.lines().next().unwrap());
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let lines: Vec<Vec<String>> = csv.lines().skip(1).map(csv_line).collect();
    assert_eq!(lines.len(), 5);
    // the table is the runs' summaries: regime, U_c*, scale, simulated time, stop reason
    let sums = summaries(&dir);
    assert_eq!(sums.len(), 5);
    for l in &lines {
        let point = &l[col("point (d*, Δρ*)")];
        let (d, rho) = point
            .trim_matches(|c| c == '(' || c == ')')
            .split_once(", ")
            .unwrap();
        let name = format!("d_star={d}__drho_star={rho}");
        let s: serde_json::Value = serde_json::from_str(
            &sums
                .iter()
                .find(|(n, _)| *n == name)
                .unwrap_or_else(|| panic!("{name}"))
                .1,
        )
        .unwrap();
        assert_eq!(l[col("ours")], s["regime"].as_str().unwrap());
        assert_eq!(l[col("scale")], "tiny");
        assert_eq!(l[col("stop reason")], s["stop_reason"].as_str().unwrap());
        let t: f64 = l[col("simulated time [s]")].parse().unwrap();
        assert!((t - 0.03).abs() < 2e-3, "{t}");
        let uc: f64 = l[col("U_c* ours (centre line)")].parse().unwrap();
        assert_eq!(uc, s["u_c_star_line"].as_f64().unwrap());
        let nb: f64 = l[col("Δρ*_NB at our U_c*")].parse().unwrap();
        let want = s["drho_nb_at_u_c_line"].as_f64().unwrap();
        assert!((nb / want - 1.0).abs() < 1e-9, "{nb} {want}");
        let agrees = l[col("agrees")] == "true";
        assert_eq!(agrees, l[col("paper's regime")] == l[col("ours")]);
    }
    // a difference from the paper is said in the table
    if lines.iter().any(|l| l[col("agrees")] == "false") {
        assert!(md.contains("Where granbub differs from the paper"), "{md}");
        assert!(md.contains("**no**"));
    }
    // the same command again: nothing run, the same table, the runs untouched
    let again = ok(&reproduce("fig5", &dir));
    assert!(again.contains("0 done now, 5 already done"), "{again}");
    assert_eq!(read(&dir.join("table.md")), md);
    assert_eq!(read(&dir.join("table.csv")), csv);
    assert_eq!(summaries(&dir), sums);
    // --points 1 runs the rising bubble only; --compare puts the other folder's rows beside it
    let one = tmp.path().join("one");
    let o = reproduce_with(
        "fig5",
        &one,
        &["--points", "1", "--compare", dir.to_str().unwrap()],
    );
    let out = ok(&o);
    assert!(out.contains("5 points: 1 done now"), "{out}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("--points 1: 4 of the 5 points not run"));
    assert_eq!(summaries(&one).len(), 1);
    let t = read(&one.join("table.md"));
    assert_eq!(md_rows(&t).len(), 10, "{t}");
    // the same case run twice gives the same run: the same rise speed at both
    let rise = col("rise speed [W_c/s]");
    let first = &lines[0][rise];
    let v: f64 = first.parse().unwrap();
    let same = format!("rise speed {v:.3} / {v:.3} W_c/s");
    assert!(
        t.contains("Rows in pairs") && t.contains(&same),
        "{same} not in\n{t}"
    );
    // --draw-only draws from the finished point and runs none of the other four
    let draw = |out: &Path| reproduce_with("fig5", out, &["--draw-only"]);
    let out = ok(&draw(&one));
    assert!(
        out.contains("--draw-only: 1 of the 5 points finished"),
        "{out}"
    );
    assert_eq!(summaries(&one).len(), 1);
    let runs = std::fs::read_dir(one.join("points"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().join("run").exists())
        .count();
    assert_eq!(runs, 1, "--draw-only started a run");
    assert!(std::fs::read(one.join("fig5/rising_bubble.png"))
        .unwrap()
        .starts_with(b"\x89PNG"));
    // ... and refuses a folder without a reproduction
    let o = draw(&tmp.path().join("empty"));
    usage_error(&o, "holds no reproduction to draw");
}

#[test]
fn fig3a_draws_the_simulated_gas_shift_and_fig2d_reuses_its_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("gas");
    let out = ok(&reproduce("fig3a", &dir));
    assert!(out.contains("2 points: 2 done now"), "{out}");
    let png = std::fs::read(dir.join("fig3a.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
    let csv = read(&dir.join("table.csv"));
    let head = csv_line(csv.lines().next().unwrap());
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let sums = summaries(&dir);
    let mut ds = Vec::new();
    for l in csv.lines().skip(1) {
        let c = csv_line(l);
        let d = c[0].clone();
        ds.push(d.clone());
        let s: serde_json::Value = serde_json::from_str(
            &sums
                .iter()
                .find(|(n, _)| *n == format!("d_star={d}__drho_star=1"))
                .unwrap()
                .1,
        )
        .unwrap();
        let line: f64 = c[col("U_c* granbub (centre line)")].parse().unwrap();
        assert_eq!(line, s["u_c_star_line"].as_f64().unwrap());
        let vol: f64 = c[col("U_c* granbub (cluster cells)")].parse().unwrap();
        assert_eq!(vol, s["u_c_star_sim"].as_f64().unwrap());
        // the model column is the model's gas shift at the run's W*
        let model: f64 = c[col("U_c* model (this W*)")].parse().unwrap();
        assert!((model - s["u_c_star_model"].as_f64().unwrap()).abs() < 1e-9);
        let zero: f64 = c[col("U_c* model (W* → 0)")].parse().unwrap();
        // a finite cluster shifts less gas than an isolated one (section 3): |U_c* − 1| smaller
        assert!((model - 1.0).abs() < (zero - 1.0).abs(), "{model} {zero}");
    }
    assert_eq!(ds, ["0.5", "1.5"]);
    let table = read(&dir.join("table.md"));
    // fig2d on the fig3a folder: no new runs, its own figure and table beside fig3a's
    let out = ok(&reproduce("fig2d", &dir));
    assert!(out.contains("0 done now, 2 already done"), "{out}");
    let png = std::fs::read(dir.join("fig2d.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
    let t2 = read(&dir.join("table_fig2d.md"));
    let rows = md_rows(&t2);
    assert_eq!(rows.len(), 2, "{t2}");
    assert_eq!(rows[0][0], "1.5");
    assert_eq!(rows[1][0], "0.5");
    assert!(rows.iter().all(|r| r.last().unwrap() == "done"));
    assert_eq!(read(&dir.join("table.md")), table);
    assert_eq!(summaries(&dir), sums);
    // fig2d on its own folder plans its two points (the same names as fig3a's)
    let own = tmp.path().join("fig2d");
    ok(&reproduce_with("fig2d", &own, &["--plan-only"]));
    let m: serde_json::Value = serde_json::from_str(&read(&own.join("manifest.json"))).unwrap();
    let names: Vec<&str> = m["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["d_star=1.5__drho_star=1", "d_star=0.5__drho_star=1"]
    );
}

#[test]
fn fig4_stopped_by_sigterm_resumes_then_draws_the_map_and_the_agreement_table() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("fig4");
    // SIGTERM to the process group (as Slurm's scancel or a terminal's Ctrl-C) once the first
    // point runs (its first checkpoint is written): exit 143, the point interrupted
    use std::os::unix::process::CommandExt;
    let child = Command::new(env!("CARGO_BIN_EXE_granbub"))
        .process_group(0)
        .args(["reproduce", "fig4", "--out", dir.to_str().unwrap()])
        .args(RUN)
        .env_remove("GRANBUB_CACHE")
        .env_remove("GRANBUB_SWEEP_RUNNER")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let first = dir.join("points/d_star=1.5__drho_star=0.8");
    let t0 = std::time::Instant::now();
    while !first
        .join("run/checkpoints")
        .read_dir()
        .is_ok_and(|mut d| d.next().is_some())
    {
        assert!(t0.elapsed().as_secs() < 120, "no checkpoint in 120 s");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: kill(2) on the process group of our own child; no memory is touched.
    unsafe {
        libc::kill(-(child.id() as i32), libc::SIGTERM);
    }
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(143), "{err}");
    assert!(err.contains("again to resume"), "{err}");
    assert!(!first.join("run/summary.json").exists());
    let st: serde_json::Value = serde_json::from_str(&read(&first.join("status.json"))).unwrap();
    assert_eq!(st["state"], "interrupted", "{st}");
    // --plan-only tells how far the interrupted point got: its newest checkpoint's time
    let o = reproduce_with("fig4", &dir, &["--plan-only"]);
    ok(&o);
    let plan = String::from_utf8_lossy(&o.stderr);
    let line = plan
        .lines()
        .find(|l| l.contains("d_star=1.5__drho_star=0.8:"))
        .unwrap_or_else(|| panic!("{plan}"));
    let t: f64 = line
        .split("interrupted (newest checkpoint at t = ")
        .nth(1)
        .and_then(|r| r.strip_suffix(" s of 0.03 s)"))
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!((0.0..=0.03).contains(&t), "{line}");
    let other = plan
        .lines()
        .find(|l| l.contains("d_star=2__drho_star=1.7:"));
    assert!(other.is_some_and(|l| l.ends_with("pending")), "{plan}");
    // analyze of the point's folder looks at its run so far, from the same checkpoint
    let o = granbub(&["analyze", first.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&ok(&o)).unwrap();
    assert_eq!(v["finished"], false, "{v}");
    let tc = v["checkpoint_time"].as_f64().unwrap();
    assert!((tc - t).abs() < 5e-4, "{tc} against the plan's {t:.3}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("a sweep point"));
    // the same command continues the point from its checkpoint and runs the other
    let out = ok(&reproduce("fig4", &dir));
    assert!(out.contains("2 points: 2 done now"), "{out}");
    let s: serde_json::Value =
        serde_json::from_str(&read(&first.join("run/summary.json"))).unwrap();
    assert_eq!(s["resumes"], 1, "{s}");
    assert!(std::fs::read(dir.join("fig4.png"))
        .unwrap()
        .starts_with(b"\x89PNG"));
    let results = read(&dir.join("results.csv"));
    assert_eq!(results.lines().count(), 3, "{results}");
    let md = read(&dir.join("table.md"));
    assert!(md.contains("Agreement"), "{md}");
    let rows = md_rows(&md);
    assert_eq!(rows.len(), 2, "{md}");
    // the model column is the analytic map at the run's W*: (1.5, 0.8) rises, (2, 1.7) sinks
    assert_eq!(rows[0][0], "(1.5, 0.8)");
    assert_eq!(rows[0][3], "rising bubble");
    assert_eq!(rows[1][0], "(2, 1.7)");
    assert_eq!(rows[1][3], "sinking droplet");
    // the paper's criterion on the run's own gas shift: Δρ*_NB at the measured U_c* (the
    // summary's), the direction it gives, how the centroid moved, whether the two agree
    let csv = read(&dir.join("table.csv"));
    let head = csv_line(csv.lines().next().unwrap());
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let sums = summaries(&dir);
    for (l, (d, rho)) in csv
        .lines()
        .skip(1)
        .map(csv_line)
        .zip([(1.5, 0.8), (2.0, 1.7)])
    {
        let name = format!("d_star={d}__drho_star={rho}");
        let s: serde_json::Value =
            serde_json::from_str(&sums.iter().find(|(n, _)| *n == name).unwrap().1).unwrap();
        let nb: f64 = l[col("Δρ*_NB at our U_c*")].parse().unwrap();
        let want = s["drho_nb_at_u_c_line"].as_f64().unwrap();
        assert!((nb / want - 1.0).abs() < 1e-9, "{nb} {want}");
        let dir_ = &l[col("criterion at our U_c*")];
        assert_eq!(dir_, if rho < nb { "rise" } else { "sink" });
        let dy: f64 = l[col("moved (Δȳ [W_c])")].parse().unwrap();
        assert_eq!(dy, s["observables"]["dy"].as_f64().unwrap());
        let holds = &l[col("criterion holds")];
        let expect = if dy.abs() < 0.25 {
            ""
        } else if (dy > 0.0) == (dir_ == "rise") {
            "yes"
        } else {
            "no"
        };
        assert_eq!(holds, expect, "{l:?}");
        let fl: f64 = l[col("u_c/U_mf,c (drag law, ε_c)")].parse().unwrap();
        assert_eq!(fl, s["u_c_over_u_mf_c"].as_f64().unwrap());
    }
    assert!(
        md.contains("The paper's criterion on our own gas shift"),
        "{md}"
    );
    // --export copies the small results only: no new runs, no checkpoints, beds or logs
    let docs = tmp.path().join("docs");
    let out = ok(&reproduce_with(
        "fig4",
        &dir,
        &["--export", docs.to_str().unwrap()],
    ));
    assert!(out.contains("0 done now, 2 already done"), "{out}");
    let root = docs.join("fig4-tiny");
    assert_eq!(read(&root.join("table.md")), md);
    assert!(root.join("fig4.png").is_file() && root.join("case.toml").is_file());
    let mut files: Vec<String> = files_under(&root)
        .iter()
        .map(|p| p.strip_prefix(&root).unwrap().display().to_string())
        .collect();
    files.sort();
    for f in &files {
        assert!(
            !f.contains("checkpoint") && !f.contains("bed-cache") && !f.ends_with(".log"),
            "{f}"
        );
    }
    let points: Vec<&String> = files
        .iter()
        .filter(|f| f.ends_with("summary.json"))
        .collect();
    assert_eq!(points.len(), 2, "{files:?}");
    for p in points {
        let run = dir.join(p.replace("/summary.json", "/run/summary.json"));
        assert_eq!(read(&root.join(p)), read(&run));
    }
    assert!(
        files.iter().any(|f| f.ends_with("time_strip.png")),
        "{files:?}"
    );
    // each exported point carries its resolved case
    for f in files.iter().filter(|f| f.ends_with("summary.json")) {
        let case = f.replace("/summary.json", "/case.toml");
        let planned = dir.join(&case);
        assert_eq!(read(&root.join(&case)), read(&planned), "{case}");
    }
    // --seed-from: a fresh folder takes the exported points as finished and runs nothing
    let seed = |out: &Path, from: &Path, draw_only: bool| {
        let mut args = vec![
            "reproduce",
            "fig4",
            "--out",
            out.to_str().unwrap(),
            "--seed-from",
            from.to_str().unwrap(),
        ];
        if draw_only {
            args.push("--draw-only");
        }
        args.extend(RUN);
        granbub(&args)
    };
    let fresh = tmp.path().join("fresh");
    let out = ok(&seed(&fresh, &docs, true));
    assert!(
        out.contains("seeded 2 finished point(s)") && out.contains("2 of the 2 points finished"),
        "{out}"
    );
    assert_eq!(read(&fresh.join("table.md")), md);
    assert_eq!(summaries(&fresh), summaries(&dir));
    for p in std::fs::read_dir(fresh.join("points")).unwrap() {
        let run = p.unwrap().path().join("run");
        assert!(run.join("seeded_from.txt").is_file() && !run.join("checkpoints").exists());
        // a seeded point is a run folder: analyze classifies it again, to the same verdict
        let before: serde_json::Value =
            serde_json::from_str(&read(&run.join("summary.json"))).unwrap();
        let point = run.parent().unwrap();
        let v: serde_json::Value = serde_json::from_str(&ok(&granbub(&[
            "analyze",
            point.to_str().unwrap(),
            "--json",
        ])))
        .unwrap();
        assert_eq!(v["verdict"]["regime"], before["regime"], "{v}");
        assert_eq!(v["finished"], true);
        // analyze left summary.json as the run wrote it
        let after: serde_json::Value =
            serde_json::from_str(&read(&run.join("summary.json"))).unwrap();
        assert_eq!(after, before);
        // the text says what the paper's criterion makes of the measured gas shift
        let text = ok(&granbub(&["analyze", point.to_str().unwrap()]));
        let nb = v["drho_nb_at_u_c_line"].as_f64().unwrap();
        let rises = v["drho_star"].as_f64().unwrap() < nb;
        let want = format!(
            "Δρ*_NB = {nb:.3}, so a cluster of Δρ* = {:.3} would {}",
            v["drho_star"].as_f64().unwrap(),
            if rises { "rise" } else { "sink" }
        );
        assert!(text.contains(&want), "{want}\n{text}");
    }
    // ... the same command without --draw-only runs none; seeding again changes nothing
    let out = ok(&seed(&fresh, &docs, false));
    assert!(
        out.contains("seeded 0 finished point(s)") && out.contains("0 done now, 2 already done"),
        "{out}"
    );
    // a point exported from another case is not seeded (and says why); the other is
    let other = tmp.path().join("other-docs");
    for f in files_under(&docs) {
        let to = other.join(f.strip_prefix(&docs).unwrap());
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(&f, &to).unwrap();
    }
    let changed = other.join("fig4-tiny/points/d_star=1.5__drho_star=0.8/case.toml");
    let text = read(&changed);
    assert!(text.contains("seed = 1"), "{text}");
    std::fs::write(&changed, text.replace("seed = 1", "seed = 2")).unwrap();
    let half = tmp.path().join("half");
    let out = ok(&seed(&half, &other, true));
    assert!(
        out.contains("seeded 1 finished point(s)")
            && out.contains("not seeded: d_star=1.5__drho_star=0.8: the exported run is of another case (`seed` differs")
            && out.contains("1 of the 2 points finished"),
        "{out}"
    );
    // an export of another figure or none at all: exit 2, naming the option
    let o = seed(&tmp.path().join("none"), &tmp.path().join("nothing"), true);
    usage_error(&o, "--seed-from");
    // --with-fig5: a fig5 folder's finished example (one of its five) joins the map and tables
    let f5 = tmp.path().join("fig5");
    let mut args = vec![
        "reproduce",
        "fig5",
        "--out",
        f5.to_str().unwrap(),
        "--points",
        "1",
    ];
    args.extend(RUN);
    ok(&granbub(&args));
    let with = |from: &Path, figure: &str| {
        reproduce_with(
            figure,
            &dir,
            &["--draw-only", "--with-fig5", from.to_str().unwrap()],
        )
    };
    ok(&with(&f5, "fig4"));
    let md = read(&dir.join("table.md"));
    let rows = md_rows(&md);
    assert_eq!(rows.len(), 3, "{md}");
    assert_eq!(rows[2][0], "(1.75, 0.5)");
    assert_eq!(rows[2][1], "Fig. 5 example (paper: rising bubble)");
    assert!(
        md.contains("(3 points)")
            && md.contains("of the fig5 folder fig5 (same case")
            && !md.contains(f5.to_str().unwrap()),
        "{md}"
    );
    let results = read(&dir.join("results.csv"));
    assert_eq!(results.lines().count(), 1 + 2 + 5, "{results}");
    assert!(
        results.contains("fig5/d_star=1.75__drho_star=0.5")
            && results.contains(",from fig5")
            && !results.contains(f5.to_str().unwrap()),
        "{results}"
    );
    // the fig5 folder is only read
    assert!(!f5.join("results.csv").exists());
    // its case is compared as resolved, not as text: another comment is the same case, another
    // time step is not (the case a fig5 folder of an older version would mean now)
    let case = f5.join("case.toml");
    let text = read(&case);
    std::fs::write(&case, format!("# a comment of another version\n{text}")).unwrap();
    ok(&with(&f5, "fig4"));
    assert!(text.contains("rayleigh_fraction = 0.15"), "{text}");
    std::fs::write(
        &case,
        text.replace("rayleigh_fraction = 0.15", "rayleigh_fraction = 0.2"),
    )
    .unwrap();
    let o = with(&f5, "fig4");
    usage_error(&o, "--with-fig5");
    assert!(String::from_utf8_lossy(&o.stderr).contains("--plan-only"));
    std::fs::write(&case, &text).unwrap();
    // not a fig5 folder, or not for fig4: exit 2
    for o in [
        with(&dir, "fig4"),
        with(&tmp.path().join("none"), "fig4"),
        with(&f5, "fig5"),
    ] {
        usage_error(&o, "--with-fig5");
    }
}

#[test]
fn plan_only_at_the_reduced_scale_lists_the_map_points_at_w_star_0_15() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("map");
    let o = granbub(&[
        "reproduce",
        "fig4",
        "--scale",
        "reduced",
        "--out",
        dir.to_str().unwrap(),
        "--plan-only",
    ]);
    let out = ok(&o);
    assert!(out.contains("planned 14 points"), "{out}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("particles") && err.contains("in all"), "{err}");
    let m: serde_json::Value = serde_json::from_str(&read(&dir.join("manifest.json"))).unwrap();
    let pts = m["points"].as_array().unwrap();
    assert_eq!(pts.len(), 14);
    for p in pts {
        assert!((p["w_star"].as_f64().unwrap() - 0.15).abs() < 1e-12);
        assert!(p["valid"].as_bool().unwrap());
        let n = p["particles"].as_u64().unwrap();
        assert!((1.2e5..1.6e5).contains(&(n as f64)), "{n}");
    }
    assert!(!dir.join("points").read_dir().unwrap().any(|e| e
        .unwrap()
        .path()
        .join("run")
        .exists()));
    // the help teaches the figures, the scales, the cost, resuming and Slurm
    let help = ok(&granbub(&["reproduce", "--help"]));
    for s in [
        "Fig. 5",
        "Fig. 3a",
        "Fig. 2d",
        "Fig. 4",
        "(1.75, 0.5)",
        "cases/reduced.toml",
        "EXPECTED COST",
        "run the same command again",
        "granbub sweep slurm DIR",
        "dt = 0.15 T_R",
    ] {
        assert!(help.contains(s), "{s} not in\n{help}");
    }
}

#[test]
fn bad_figure_scale_out_and_jobs_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path().join("x");
    let ds = d.to_str().unwrap();
    let code = |args: &[&str]| granbub(args).status.code();
    assert_eq!(
        code(&["reproduce", "fig6", "--scale", "tiny", "--out", ds]),
        Some(2)
    );
    assert_eq!(
        code(&["reproduce", "fig5", "--scale", "huge", "--out", ds]),
        Some(2)
    );
    assert_eq!(
        code(&[
            "reproduce",
            "fig5",
            "--scale",
            "tiny",
            "--out",
            ds,
            "--jobs",
            "0"
        ]),
        Some(2)
    );
    let file = tmp.path().join("file");
    std::fs::write(&file, "x").unwrap();
    assert_eq!(
        code(&[
            "reproduce",
            "fig5",
            "--scale",
            "tiny",
            "--out",
            file.to_str().unwrap()
        ]),
        Some(2)
    );
    // a folder that holds another figure (or scale) is refused, naming what it holds
    ok(&granbub(&[
        "reproduce",
        "fig4",
        "--scale",
        "tiny",
        "--out",
        ds,
        "--plan-only",
    ]));
    let e = tmp.path().join("e");
    let es = e.to_str().unwrap();
    for args in [
        &[
            "reproduce",
            "fig5",
            "--scale",
            "tiny",
            "--out",
            es,
            "--points",
            "0",
        ][..],
        &[
            "reproduce",
            "fig5",
            "--scale",
            "tiny",
            "--out",
            es,
            "--compare",
            ds,
        ],
        &[
            "reproduce",
            "fig4",
            "--scale",
            "tiny",
            "--out",
            es,
            "--compare",
            ds,
        ],
    ] {
        let o = granbub(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(!e.join("points").exists(), "{args:?}");
    }
    for args in [
        ["reproduce", "fig5", "--scale", "tiny", "--out", ds],
        ["reproduce", "fig4", "--scale", "reduced", "--out", ds],
    ] {
        let o = granbub(&args);
        usage_error(&o, "holds the reproduction of fig4 at scale tiny");
    }
}

/// A point planned again with a longer end time continues its finished run from the run's last
/// checkpoint (`granbub resume --end-time`), and ends in the state of a run made straight to the
/// longer end time; the point keeps its folder when the end time is swept (its name changes).
#[test]
fn a_longer_end_time_continues_a_finished_sweep_point_bit_for_bit() {
    let tmp = tempfile::tempdir().unwrap();
    let tiny = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/tiny.toml");
    std::fs::copy(&tiny, tmp.path().join("tiny.toml")).unwrap();
    let sweep = tmp.path().join("sweep.toml");
    let write_sweep = |t: &str| {
        let text = format!(
            "base = \"tiny.toml\"\nmode = \"points\"\npoints = [ {{ \"cluster.d_star\" = 1.5, \"time.end_time\" = {t} }} ]\n"
        );
        std::fs::write(&sweep, text).unwrap();
    };
    let s = sweep.to_str().unwrap();
    let dir = tmp.path().join("sw");
    let d = dir.to_str().unwrap();
    write_sweep("0.02");
    ok(&granbub(&["sweep", "plan", s, "--out", d]));
    ok(&granbub(&["sweep", "run", d, "--threads-per-run", "1"]));
    let short = dir.join("points/d_star=1.5__end_time=0.02/run");
    let summary = |run: &Path| -> serde_json::Value {
        serde_json::from_str(&read(&run.join("summary.json"))).unwrap()
    };
    let t_short = summary(&short)["simulated_time"].as_f64().unwrap();
    assert!((0.02..0.021).contains(&t_short), "{t_short}");

    write_sweep("0.03");
    let o = granbub(&["sweep", "plan", s, "--out", d]);
    ok(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("was d_star=1.5__end_time=0.02") && err.contains("run moved with it"),
        "{err}"
    );
    let long = dir.join("points/d_star=1.5__end_time=0.03/run");
    assert!(!short.exists() && long.join("summary.json").exists());
    ok(&granbub(&["sweep", "run", d, "--threads-per-run", "1"]));
    let extended = summary(&long);
    assert_eq!(extended["resumes"].as_u64(), Some(1), "{extended}");
    // the continued run carries the point's new name
    assert_eq!(extended["case"], "d_star=1.5__end_time=0.03", "{extended}");
    let t_long = extended["simulated_time"].as_f64().unwrap();
    assert!((0.03..0.031).contains(&t_long), "{t_long}");

    // the same point run straight to 0.03 s (the same settled bed, from the sweep's cache)
    let straight = tmp.path().join("straight");
    let case = dir.join("points/d_star=1.5__end_time=0.03/case.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_granbub"))
        .args(["run", case.to_str().unwrap(), "--out"])
        .arg(&straight)
        .args(["--threads", "1"])
        .env("GRANBUB_CACHE", dir.join("bed-cache"))
        .output()
        .unwrap();
    ok(&o);
    let s2 = summary(&straight);
    assert_eq!(extended["state_hash"], s2["state_hash"], "{extended}\n{s2}");
    assert_eq!(extended["steps"], s2["steps"]);
}
