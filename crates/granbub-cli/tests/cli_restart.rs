//! Reliability of `granbub run` / `granbub resume` as real child processes on a tiny coupled case
//! (about 4000 particles, 0.04 s): a run killed with SIGKILL at a random moment after a checkpoint
//! and resumed ends in the bitwise same state (summary.json `state_hash`, cluster.csv, VTK series)
//! as the run that was never stopped, with 1 or 2 threads; SIGTERM/SIGINT leave a checkpoint and
//! exit 143/130; a damaged newest checkpoint falls back to the older one; truncated and foreign
//! checkpoints are refused (exit 2); each guard stops a constructed case with exit 3; hostile
//! paths (unreadable case, unwritable or full out folder, a folder of another run) exit 2 and
//! leave earlier files untouched. Faults around the runs: a damaged or truncated bed cache is
//! named and rebuilt; SIGTERM during the bed preparation stops it within seconds; two runs,
//! resumes or sweep pools of one folder started together, the second refused naming the first;
//! SIGKILL inside a checkpoint write, then a resume that removes the temporary file; a foreign
//! checkpoint copied over the newest one.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const TINY: [&str; 15] = [
    "name=\"tiny\"",
    "geometry.width=0.03",
    "geometry.fill_height=0.02",
    "geometry.freeboard=0.01",
    "cluster.width=0.01",
    "cluster.bottom_offset=0.005",
    "cluster.d_star=1.5",
    "cluster.drho_star=0.5",
    "time.end_time=0.04",
    "output.metrics_interval=0.005",
    "output.gas_window_start=0.01",
    "output.vtk_interval=0.01",
    "output.strip_interval=0.02",
    "stop.min_time=1.0",
    "output.checkpoint_interval=0.01",
];

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_granbub")
}

/// `granbub run --case demo --set TINY... --set extra... --out OUT --cache CACHE`.
fn run_cmd(out: &Path, threads: usize, extra: &[&str]) -> Command {
    run_cmd_cache(out, threads, extra, &cache())
}

/// `run_cmd` with another bed cache.
fn run_cmd_cache(out: &Path, threads: usize, extra: &[&str], cache: &Path) -> Command {
    let mut c = Command::new(exe());
    c.args(["run", "--case", "demo"]);
    for s in TINY.iter().chain(extra) {
        c.args(["--set", s]);
    }
    c.arg("--out")
        .arg(out)
        .args(["--threads", &threads.to_string()])
        .arg("--cache")
        .arg(cache);
    c
}

fn resume_cmd(dir: &Path, threads: usize) -> Command {
    let mut c = Command::new(exe());
    c.arg("resume")
        .arg(dir)
        .args(["--threads", &threads.to_string()])
        .env("GRANBUB_CACHE", cache());
    c
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn ok(mut c: Command) -> Output {
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    o
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn hash(dir: &Path) -> String {
    summary(dir)["state_hash"].as_str().unwrap().to_string()
}

/// A temp folder that lives for the whole test binary (shared bed cache, reference run).
fn root() -> &'static Path {
    static ROOT: OnceLock<tempfile::TempDir> = OnceLock::new();
    ROOT.get_or_init(|| tempfile::tempdir().unwrap()).path()
}

fn cache() -> PathBuf {
    root().join("cache")
}

/// The reference: the tiny case run in one go on 1 thread.
struct Reference {
    dir: PathBuf,
    hash: String,
    cluster_csv: String,
    parts_csv: String,
    pvd: String,
    strips: usize,
}

fn reference() -> &'static Reference {
    static REF: OnceLock<Reference> = OnceLock::new();
    REF.get_or_init(|| {
        let dir = root().join("reference");
        ok(run_cmd(&dir, 1, &[]));
        Reference {
            hash: hash(&dir),
            cluster_csv: std::fs::read_to_string(dir.join("cluster.csv")).unwrap(),
            parts_csv: std::fs::read_to_string(dir.join("gas_parts.csv")).unwrap(),
            pvd: std::fs::read_to_string(dir.join("vtk/series.pvd")).unwrap(),
            strips: std::fs::read_dir(dir.join("strip")).unwrap().count(),
            dir,
        }
    })
}

fn checkpoints(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("checkpoints"))
        .map(|r| {
            r.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "ckpt"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Step number of a checkpoint file name `checkpoint-STEP.ckpt`.
fn step_of(p: &Path) -> u64 {
    let n = p.file_stem().unwrap().to_str().unwrap();
    n.trim_start_matches("checkpoint-").parse().unwrap()
}

/// Waits until the run has written `count` checkpoints after t = 0.
fn wait_for_checkpoints(child: &mut Child, dir: &Path, count: usize) {
    let t0 = Instant::now();
    loop {
        let n = checkpoints(dir).iter().filter(|p| step_of(p) > 0).count();
        if n >= count {
            return;
        }
        if let Ok(Some(s)) = child.try_wait() {
            panic!("the run ended ({s}) before {count} checkpoints");
        }
        assert!(t0.elapsed() < Duration::from_secs(300), "no checkpoint");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) on our own child's pid.
    let r = unsafe { libc::kill(child.id() as i32, sig) };
    assert_eq!(r, 0);
}

fn spawn(mut c: Command) -> Child {
    c.stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The VTK series, the strips, cluster.csv and gas_parts.csv of a resumed run equal the
/// reference's.
fn assert_same_outputs(dir: &Path, r: &Reference) {
    assert_eq!(hash(dir), r.hash, "state hash");
    assert_eq!(
        std::fs::read_to_string(dir.join("cluster.csv")).unwrap(),
        r.cluster_csv,
        "cluster.csv"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("gas_parts.csv")).unwrap(),
        r.parts_csv,
        "gas_parts.csv"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("vtk/series.pvd")).unwrap(),
        r.pvd,
        "series.pvd (no duplicate or missing frames)"
    );
    assert_eq!(
        std::fs::read_dir(dir.join("strip")).unwrap().count(),
        r.strips
    );
    assert_eq!(
        comparable_summary(dir),
        comparable_summary(&r.dir),
        "summary.json apart from wall time, resumes and the cache hit"
    );
}

/// summary.json without the keys that differ between equal runs: the wall time (and the rate and
/// the step profile from it), the resume count, and whether the bed came from the cache.
fn comparable_summary(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let m = v.as_object_mut().unwrap();
    // what depends on the process (timing, how often it was resumed, the cache), not the run
    for k in [
        "wall_seconds",
        "particle_steps_per_second",
        "resumes",
        "step_profile",
    ] {
        m.remove(k);
    }
    if let Some(p) = m.get_mut("prepare").and_then(|p| p.as_object_mut()) {
        p.remove("cache_hit");
    }
    serde_json::to_string_pretty(&v).unwrap()
}

#[test]
fn sigkill_at_a_random_moment_then_resume_is_bit_exact_for_1_and_2_threads() {
    let r = reference();
    // 2 threads in one go: the same state as 1 thread
    let two = root().join("two-threads");
    ok(run_cmd(&two, 2, &[]));
    assert_eq!(hash(&two), r.hash, "1 vs 2 threads");

    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let mut killed_mid_run = 0;
    for (attempt, threads) in [(0u32, 2usize), (1, 1)] {
        let dir = root().join(format!("killed-{attempt}"));
        let mut child = spawn(run_cmd(&dir, threads, &[]));
        wait_for_checkpoints(&mut child, &dir, 1);
        // a random moment after the first checkpoint past t = 0
        let delay = (nanos.wrapping_mul(2654435761).rotate_left(7 * attempt) % 400) as u64;
        std::thread::sleep(Duration::from_millis(delay));
        let still_running = child.try_wait().unwrap().is_none();
        child.kill().unwrap();
        let status = child.wait().unwrap();
        if still_running {
            assert_eq!(status.code(), None, "killed by a signal");
            killed_mid_run += 1;
        }
        let ckpts = checkpoints(&dir);
        eprintln!(
            "attempt {attempt}: killed {delay} ms after the first checkpoint (threads {threads}); checkpoints {:?}",
            ckpts.iter().map(|p| step_of(p)).collect::<Vec<_>>()
        );
        if dir.join("summary.json").exists() {
            continue; // it finished before the kill: nothing to resume
        }
        // resume with the other thread count
        let o = ok(resume_cmd(&dir, 3 - threads));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("resuming tiny from"),
            "{}",
            text(&o)
        );
        assert_same_outputs(&dir, r);
        eprintln!(
            "resumed: state_hash {} = reference {} (resumes {})",
            hash(&dir),
            r.hash,
            summary(&dir)["resumes"]
        );
        assert_eq!(summary(&dir)["resumes"], 1);
    }
    assert!(killed_mid_run >= 1, "no kill landed mid-run");
}

/// SIGTERM and SIGINT write a checkpoint and stop; so does SIGTERM followed at once by SIGUSR1
/// (the sweep pool's stop request after a process group's SIGTERM): SIGUSR1 is never the
/// "second signal" that ends a run at once.
#[test]
fn a_run_whose_output_pipes_close_at_once_still_finishes_the_same() {
    // `granbub run ... 2>&1 | tee run.log` with tee gone at once: every log, progress and report
    // line meets a closed pipe; the run goes on to the end and makes the reference's state
    let r = reference();
    let dir = root().join("closed-pipes");
    let mut c = run_cmd(&dir, 1, &[]);
    let mut child = c
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(0), "{status:?}");
    assert_same_outputs(&dir, r);
}

#[test]
fn sigterm_and_sigint_write_a_checkpoint_and_exit_143_and_130() {
    let r = reference();
    for (sigs, code, name) in [
        (&[libc::SIGTERM][..], 143, "SIGTERM"),
        (&[libc::SIGINT][..], 130, "SIGINT"),
        (&[libc::SIGTERM, libc::SIGUSR1][..], 143, "SIGTERM"),
    ] {
        let dir = root().join(format!("signal-{code}-{}", sigs.len()));
        let mut child = spawn(run_cmd(&dir, 2, &[]));
        wait_for_checkpoints(&mut child, &dir, 1);
        let before = checkpoints(&dir).last().map(|p| step_of(p)).unwrap();
        for &sig in sigs {
            signal(&child, sig);
        }
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(code), "{}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(&format!("stopped by {name}")) && err.contains("granbub resume"),
            "{err}"
        );
        let after = checkpoints(&dir).last().map(|p| step_of(p)).unwrap();
        assert!(after >= before, "a checkpoint at the stop");
        // analyze looks at the stopped run so far: the newest checkpoint's time and frames, the
        // reference's frames up to that time; it writes nothing
        let o = ok({
            let mut c = Command::new(exe());
            c.args(["analyze", dir.to_str().unwrap(), "--json"]);
            c
        });
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["finished"], false, "{v}");
        let t = v["checkpoint_time"].as_f64().unwrap();
        assert_eq!(t, after as f64 * summary(&r.dir)["dt"].as_f64().unwrap());
        let frames_to_t = granbub_sim::analysis::from_csv(&r.cluster_csv)
            .unwrap()
            .iter()
            .filter(|f| f.time <= t + 1e-9)
            .count();
        assert_eq!(v["frames"], frames_to_t, "{v}");
        assert!(!dir.join("summary.json").exists());
        // render of a run still going (its checkpoints and strip, no cluster.csv yet, as the
        // stopped run's folder without the cluster.csv written at the stop) draws the figures
        // so far from the newest checkpoint's frames
        if code == 143 && sigs.len() == 1 {
            let going = root().join("going");
            copy_dir(&dir, &going);
            std::fs::remove_file(going.join("cluster.csv")).unwrap();
            let o = ok({
                let mut c = Command::new(exe());
                c.args(["render", going.to_str().unwrap()]);
                c
            });
            let figs = String::from_utf8_lossy(&o.stdout).into_owned();
            for f in ["time_strip.png", "centroid_height.png"] {
                assert!(figs.contains(f), "{f} not drawn: {}", text(&o));
                let png = std::fs::read(going.join(f)).unwrap();
                assert!(png.starts_with(b"\x89PNG"));
            }
            assert!(String::from_utf8_lossy(&o.stderr).contains("not finished"));
        }
        ok(resume_cmd(&dir, 2));
        assert_same_outputs(&dir, r);
    }
}

#[test]
fn a_damaged_newest_checkpoint_falls_back_to_the_older_one() {
    let r = reference();
    let dir = root().join("damaged");
    let mut child = spawn(run_cmd(&dir, 2, &[]));
    wait_for_checkpoints(&mut child, &dir, 2);
    child.kill().unwrap();
    child.wait().unwrap();
    if dir.join("summary.json").exists() {
        std::fs::remove_file(dir.join("summary.json")).unwrap();
    }
    let ck = checkpoints(&dir);
    // The newest two are kept; a SIGKILL that lands between writing a checkpoint and removing the
    // oldest leaves three (the write is atomic, the pruning comes after it).
    assert!(
        (2..=3).contains(&ck.len()),
        "the newest two are kept (three if killed mid-prune): {ck:?}"
    );
    let newest = ck.last().unwrap();
    let mut b = std::fs::read(newest).unwrap();
    let mid = b.len() / 2;
    b[mid] ^= 0x40;
    std::fs::write(newest, &b).unwrap();
    let o = ok(resume_cmd(&dir, 1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("skipped a damaged checkpoint") && err.contains("checksum"),
        "{err}"
    );
    assert!(
        err.contains(ck[ck.len() - 2].file_name().unwrap().to_str().unwrap()),
        "{err}"
    );
    assert_same_outputs(&dir, r);
}

#[test]
fn resume_refuses_truncated_foreign_or_missing_checkpoints_and_finished_runs() {
    let r = reference();
    let real = checkpoints(&r.dir).pop().unwrap();
    let dir = root().join("unusable");
    std::fs::create_dir_all(dir.join("checkpoints")).unwrap();
    std::fs::copy(r.dir.join("case.toml"), dir.join("case.toml")).unwrap();
    let b = std::fs::read(&real).unwrap();
    std::fs::write(
        dir.join("checkpoints/checkpoint-000000000660.ckpt"),
        &b[..b.len() / 3],
    )
    .unwrap();
    std::fs::write(
        dir.join("checkpoints/checkpoint-000000001320.ckpt"),
        b"PK\x03\x04 not a checkpoint",
    )
    .unwrap();
    let o = resume_cmd(&dir, 1).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no valid checkpoint")
            && err.contains("truncated")
            && err.contains("not a granbub checkpoint"),
        "{err}"
    );
    // nothing was written into the folder
    assert!(!dir.join("summary.json").exists() && !dir.join("vtk").exists());

    // not a run folder
    let o = resume_cmd(&root().join("nothing-here"), 1)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("case.toml"));

    // a finished run: refused without --end-time, extended with it
    let ext = root().join("extended");
    ok(run_cmd(&ext, 2, &[]));
    let o = resume_cmd(&ext, 2).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--end-time"));
    // while an extension runs, case.toml has the longer end time and summary.json is the old
    // run's: analyze looks at it as not finished and leaves summary.json alone
    let during = root().join("extending");
    copy_dir(&ext, &during);
    let case = std::fs::read_to_string(during.join("case.toml")).unwrap();
    let longer = case.replacen("end_time = 0.04", "end_time = 0.05", 1);
    assert_ne!(case, longer);
    std::fs::write(during.join("case.toml"), longer).unwrap();
    let before = std::fs::read(during.join("summary.json")).unwrap();
    let o = ok({
        let mut c = Command::new(exe());
        c.args(["analyze", during.to_str().unwrap(), "--json"]);
        c
    });
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        (&v["finished"], &v["end_time"]),
        (&false.into(), &0.05.into()),
        "{v}"
    );
    assert_eq!(std::fs::read(during.join("summary.json")).unwrap(), before);
    let mut c = resume_cmd(&ext, 2);
    c.args(["--end-time", "0.05"]);
    ok(c);
    let s = summary(&ext);
    // the run ends at the first coupling interval (30 steps) at or after the end time
    let t_end = s["simulated_time"].as_f64().unwrap();
    let interval = 30.0 * s["dt"].as_f64().unwrap();
    assert!((0.05 - 1e-9..0.05 + interval).contains(&t_end), "{s}");
    assert_ne!(hash(&ext), r.hash);
    // the extended run has finished: analyze classifies all its frames and says so
    let o = ok({
        let mut c = Command::new(exe());
        c.args(["analyze", ext.to_str().unwrap(), "--json"]);
        c
    });
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["finished"], true, "{v}");
    let csv = std::fs::read_to_string(ext.join("cluster.csv")).unwrap();
    assert_eq!(v["frames"], csv.lines().count() - 1, "{v}");
    assert_eq!(v["verdict"]["regime"], summary(&ext)["regime"], "{v}");
    // a case edited after its checkpoint (other than time.end_time) is refused
    let case = std::fs::read_to_string(ext.join("case.toml")).unwrap();
    let edited = case.replace("friction = 0.15", "friction = 0.3");
    assert_ne!(edited, case);
    std::fs::write(ext.join("case.toml"), edited).unwrap();
    let mut c = resume_cmd(&ext, 2);
    c.args(["--end-time", "0.06"]);
    let o = c.output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("was changed"),
        "{}",
        text(&o)
    );
}

/// Runs a constructed case that must blow up: exit 3, one line naming the quantity, the time
/// and step, and the kept checkpoint.
fn blow_up(name: &str, extra: &[&str], expect: &[&str]) {
    let _ = reference(); // the bed cache
    let dir = root().join(name);
    let o = run_cmd(&dir, 2, extra).output().unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    let line = err
        .lines()
        .find(|l| l.starts_with("error: blow-up"))
        .unwrap_or_else(|| panic!("{err}"));
    for e in expect
        .iter()
        .chain(&["t = ", "step", "last good checkpoint"])
    {
        assert!(line.contains(e), "`{e}` missing in: {line}");
    }
    assert!(
        !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
        "{err}"
    );
    assert!(!checkpoints(&dir).is_empty(), "the checkpoint is kept");
    assert!(!dir.join("summary.json").exists());
}

#[test]
fn guard_overlap_stops_with_exit_3_naming_the_pair() {
    blow_up(
        "guard-overlap",
        &["guard.max_overlap=0.001"],
        &["overlap", "exceeds the guard 0.1 %", "id "],
    );
}

#[test]
fn guard_gas_residual_stops_with_exit_3() {
    blow_up(
        "guard-gas",
        &["guard.max_gas_mass_error=1e-300"],
        &["gas mass residual", "guard.max_gas_mass_error", "gas step"],
    );
}

#[test]
fn guard_particle_outside_the_box_stops_with_exit_3() {
    // DEM alone, Γ = A ω²/g ≈ 32: the bed is thrown out of the open top
    blow_up(
        "guard-outside",
        &[
            "gas.enabled=false",
            "vibration.amplitude=0.005",
            "vibration.frequency=40",
        ],
        &["outside the box", "particle id", "open top"],
    );
}

#[test]
fn hostile_paths_exit_2_and_leave_earlier_files_alone() {
    let tmp = tempfile::tempdir().unwrap();
    // an unreadable case file
    let o = Command::new(exe())
        .args(["run", "/nonexistent/case.toml"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/case.toml"));
    // --out below a regular file
    let file = tmp.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let o = run_cmd(&file.join("run"), 1, &[]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--out"),
        "{}",
        text(&o)
    );
    // a folder of another run, without --force: refused, its files untouched
    let r = reference();
    let before: Vec<(PathBuf, Vec<u8>)> = ["case.toml", "summary.json", "cluster.csv"]
        .iter()
        .map(|f| (r.dir.join(f), std::fs::read(r.dir.join(f)).unwrap()))
        .collect();
    let o = run_cmd(&r.dir, 1, &["time.end_time=0.02"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    for (p, b) in before {
        assert_eq!(std::fs::read(&p).unwrap(), b, "{} changed", p.display());
    }
}

/// A full disk: the run folder on a 1 MiB tmpfs (mounted for the test; root, as on CI) fills up
/// at the first checkpoint: exit 2 with "no space left", no temporary files left behind.
#[test]
fn a_full_disk_is_a_clear_error_with_exit_2() {
    let _ = reference();
    let mnt = root().join("small-disk");
    std::fs::create_dir_all(&mnt).unwrap();
    let m = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs"])
        .arg(&mnt)
        .output()
        .expect("mount(8) runs");
    assert!(
        m.status.success(),
        "cannot mount a small tmpfs for the full-disk test (needs root): {}",
        text(&m)
    );
    struct Unmount(PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(&self.0).status();
        }
    }
    let _u = Unmount(mnt.clone());
    let dir = mnt.join("run");
    let o = run_cmd(&dir, 2, &[]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no space left on the device"), "{err}");
    let leftovers: Vec<String> = walk(&dir)
        .into_iter()
        .filter(|p| p.contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

fn walk(d: &Path) -> Vec<String> {
    let mut v = Vec::new();
    if let Ok(r) = std::fs::read_dir(d) {
        for e in r.flatten() {
            let p = e.path();
            if p.is_dir() {
                v.extend(walk(&p));
            } else {
                v.push(p.display().to_string());
            }
        }
    }
    v
}

/// The bulk-bed cache file of the shared cache (made by the reference run).
fn cached_bed() -> PathBuf {
    let _ = reference();
    std::fs::read_dir(cache())
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("bulk-") && n.ends_with(".bin"))
        })
        .expect("the reference run cached its bulk bed")
}

/// A copy of the shared cache with its bed file changed by `damage`.
fn damaged_cache(name: &str, damage: impl FnOnce(&mut Vec<u8>)) -> (PathBuf, PathBuf) {
    let bed = cached_bed();
    let dir = root().join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let mut b = std::fs::read(&bed).unwrap();
    damage(&mut b);
    let copy = dir.join(bed.file_name().unwrap());
    std::fs::write(&copy, &b).unwrap();
    (dir, copy)
}

/// Collects a child's stderr lines as they come.
fn stderr_lines(child: &mut Child) -> std::sync::mpsc::Receiver<String> {
    use std::io::BufRead;
    let err = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for l in std::io::BufReader::new(err).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    rx
}

/// Waits for a stderr line containing `what`; returns the lines seen up to it.
fn wait_for_line(rx: &std::sync::mpsc::Receiver<String>, what: &str) -> Vec<String> {
    let mut seen = Vec::new();
    loop {
        match rx.recv_timeout(Duration::from_secs(300)) {
            Ok(l) => {
                let hit = l.contains(what);
                seen.push(l);
                if hit {
                    return seen;
                }
            }
            Err(_) => panic!("no line with `{what}`; seen:\n{}", seen.join("\n")),
        }
    }
}

fn wait_timeout(child: &mut Child, limit: Duration) -> std::process::ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// One flipped bit in the bed cache: the run warns naming the file, rebuilds the bed and ends in
/// the reference's state; `--force` over the folder of a longer run leaves none of its frames.
#[test]
fn a_damaged_bed_cache_is_named_and_rebuilt_and_force_clears_old_frames() {
    let r = reference();
    let (cache, file) = damaged_cache("cache-flipped", |b| {
        let mid = b.len() / 2;
        b[mid] ^= 0x10;
    });
    // the folder of an earlier, longer run
    let dir = root().join("force-over-longer");
    for d in ["vtk", "strip", "checkpoints"] {
        std::fs::create_dir_all(dir.join(d)).unwrap();
    }
    std::fs::copy(r.dir.join("case.toml"), dir.join("case.toml")).unwrap();
    for f in [
        "vtk/particles_000099.vtu",
        "vtk/gas_000099.vti",
        "strip/strip_099.bin",
    ] {
        std::fs::write(dir.join(f), "old").unwrap();
    }
    let mut c = run_cmd_cache(&dir, 2, &[], &cache);
    c.arg("--force");
    let o = ok(c);
    let err = String::from_utf8_lossy(&o.stderr);
    let warning = err
        .lines()
        .find(|l| l.contains("warning: bulk-bed cache"))
        .unwrap_or_else(|| panic!("no warning: {err}"));
    assert!(
        warning.contains(file.to_str().unwrap())
            && warning.contains("checksum")
            && warning.contains("rebuilding"),
        "{warning}"
    );
    assert!(err.contains("settling the bulk bed"), "{err}");
    assert_eq!(hash(&dir), r.hash, "the rebuilt bed is the reference's");
    for f in [
        "vtk/particles_000099.vtu",
        "vtk/gas_000099.vti",
        "strip/strip_099.bin",
    ] {
        assert!(!dir.join(f).exists(), "{f} of the older run is still there");
    }
    assert_same_outputs(&dir, r);
    // the rebuilt cache file is whole again
    assert_eq!(
        std::fs::read(&file).unwrap(),
        std::fs::read(cached_bed()).unwrap()
    );
}

/// SIGTERM while the bed is prepared (settling a bulk bed, here after a truncated cache file
/// was reported; then inserting the cluster) stops the run within seconds with exit 143 and
/// leaves the folder as a fresh run finds it.
#[test]
fn sigterm_during_the_bed_preparation_stops_promptly() {
    let (cache, file) = damaged_cache("cache-truncated", |b| b.truncate(1000));
    for (name, cache, at) in [
        ("prep-settling", cache.clone(), "settling the bulk bed"),
        (
            "prep-inserting",
            cache_dir_of_reference(),
            "inserting the cluster",
        ),
    ] {
        let dir = root().join(name);
        let mut child = spawn(run_cmd_cache(&dir, 2, &[], &cache));
        let rx = stderr_lines(&mut child);
        let seen = wait_for_line(&rx, at);
        if name == "prep-settling" {
            let w = seen
                .iter()
                .find(|l| l.contains("warning: bulk-bed cache"))
                .unwrap_or_else(|| panic!("no warning: {seen:?}"));
            assert!(
                w.contains(file.to_str().unwrap()) && w.contains("truncated"),
                "{w}"
            );
        }
        std::thread::sleep(Duration::from_millis(200));
        let t0 = Instant::now();
        signal(&child, libc::SIGTERM);
        let status = wait_timeout(&mut child, Duration::from_secs(30));
        let stop = t0.elapsed().as_secs_f64();
        // the rest of stderr: the reader thread may still be passing on the last lines after
        // the exit, so read until it ends (at the pipe's end)
        let rest: Vec<String> =
            std::iter::from_fn(|| rx.recv_timeout(Duration::from_secs(30)).ok()).collect();
        assert_eq!(status.code(), Some(143), "{rest:?}");
        assert!(
            rest.iter()
                .any(|l| l.contains("during the bed preparation")),
            "{rest:?}"
        );
        eprintln!("{name}: stopped {stop:.2} s after SIGTERM");
        assert!(stop < 10.0, "took {stop:.1} s to stop");
        assert!(!dir.join("case.toml").exists() && !dir.join("checkpoints").exists());
    }
    // the bed stopped while settling was not cached
    assert_eq!(std::fs::read(&file).unwrap().len(), 1000);
}

fn cache_dir_of_reference() -> PathBuf {
    let _ = reference();
    cache()
}

/// Waits until one of two children exits; returns its index and output, the other still runs.
fn first_to_exit(a: &mut Child, b: &mut Child) -> (usize, std::process::ExitStatus) {
    let t0 = Instant::now();
    loop {
        if let Some(s) = a.try_wait().unwrap() {
            return (0, s);
        }
        if let Some(s) = b.try_wait().unwrap() {
            return (1, s);
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "neither exited");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn read_stderr(c: &mut Child) -> String {
    use std::io::Read;
    let mut s = String::new();
    c.stderr.take().unwrap().read_to_string(&mut s).unwrap();
    s
}

/// Two processes on one folder: the first to exit must be refused (exit 2, naming `needle`
/// and the other's PID); returns the other, still running.
fn refused_one_of(mut a: Child, mut b: Child, needle: &str) -> Child {
    let (i, status) = first_to_exit(&mut a, &mut b);
    let (mut loser, winner) = if i == 0 { (a, b) } else { (b, a) };
    let err = read_stderr(&mut loser);
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(
        err.contains(needle) && err.contains(&format!("pid {}", winner.id())),
        "{err}"
    );
    winner
}

/// Two runs (and two resumes) of one folder started together: one is refused with exit 2
/// naming the other's PID; after the holder is killed, the next run takes the stale lock over
/// with a warning. Two `sweep run` of one sweep: the second is refused the same way, and SIGTERM
/// to the first stops its point (status `interrupted`, the run's exit code 143) and exits 143.
#[test]
fn concurrent_runs_resumes_and_sweeps_of_one_folder_are_refused() {
    let r = reference();
    let dir = root().join("race");
    let mut winner = refused_one_of(
        spawn(run_cmd(&dir, 1, &[])),
        spawn(run_cmd(&dir, 1, &[])),
        "in use by another granbub process",
    );
    let holder = winner.id();
    winner.kill().unwrap();
    winner.wait().unwrap();
    // a stale lock of a dead process is taken over with a warning
    let mut c = run_cmd(&dir, 1, &[]);
    c.arg("--force");
    let mut child = spawn(c);
    let rx = stderr_lines(&mut child);
    let seen = wait_for_line(&rx, "stale lock");
    assert!(
        seen.last().unwrap().contains(&format!("pid {holder}")),
        "{seen:?}"
    );
    signal(&child, libc::SIGTERM);
    assert_eq!(
        wait_timeout(&mut child, Duration::from_secs(30)).code(),
        Some(143)
    );

    // two resumes of one folder
    let copy = root().join("race-resume");
    copy_dir(&r.dir, &copy);
    let resume = || {
        let mut c = resume_cmd(&copy, 1);
        c.args(["--end-time", "0.06"]);
        spawn(c)
    };
    let mut winner = refused_one_of(resume(), resume(), "in use by another granbub process");
    winner.kill().unwrap();
    winner.wait().unwrap();

    // two sweep pools on one sweep
    let sw = tiny_sweep("race-sweep");
    let pool = || {
        let mut c = Command::new(exe());
        c.args(["sweep", "run", "s"])
            .current_dir(&sw)
            .env("GRANBUB_CACHE", cache());
        spawn(c)
    };
    let mut winner = refused_one_of(pool(), pool(), "another `granbub sweep run`");
    let point = sw.join("s/points/d_star=1.5");
    let t0 = Instant::now();
    while !point.join("run/case.toml").exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the point never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    signal(&winner, libc::SIGTERM);
    let status = wait_timeout(&mut winner, Duration::from_secs(60));
    let err = read_stderr(&mut winner);
    assert_eq!(status.code(), Some(143), "{err}");
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(point.join("status.json")).unwrap()).unwrap();
    assert_eq!(st["state"], "interrupted", "{st}");
    assert_eq!(st["exit_code"], 143, "{st}");
    assert_eq!(st["attempts"], 1, "{st}");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        let name = e.file_name();
        if name.to_string_lossy().starts_with(".granbub.lock") {
            continue;
        }
        if p.is_dir() {
            copy_dir(&p, &to.join(&name));
        } else {
            std::fs::copy(&p, to.join(&name)).unwrap();
        }
    }
}

/// SIGKILL while a checkpoint is being written (the temporary file seen in checkpoints/; if no
/// kill lands inside a write, one is left there as a killed write leaves it): the resume
/// removes the temporary file and ends bit for bit in the reference's state.
#[test]
fn sigkill_during_a_checkpoint_write_then_a_clean_resume() {
    let r = reference();
    let dir = root().join("killed-in-write");
    let mut child = spawn(run_cmd(&dir, 2, &[]));
    let cdir = dir.join("checkpoints");
    let temp_in = |d: &Path| -> Vec<PathBuf> {
        std::fs::read_dir(d)
            .map(|r| {
                r.filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.to_string_lossy().contains(".tmp-"))
                    .collect()
            })
            .unwrap_or_default()
    };
    let mut landed = false;
    let t0 = Instant::now();
    loop {
        if !temp_in(&cdir).is_empty() && checkpoints(&dir).iter().any(|p| step_of(p) > 0) {
            child.kill().unwrap();
            landed = true;
            break;
        }
        if child.try_wait().unwrap().is_some() || t0.elapsed() > Duration::from_secs(300) {
            break;
        }
        if checkpoints(&dir).iter().filter(|p| step_of(p) > 0).count() >= 2 {
            child.kill().unwrap();
            break;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    let _ = child.wait();
    assert!(
        !dir.join("summary.json").exists(),
        "the run ended before the kill"
    );
    let mut temps = temp_in(&cdir);
    eprintln!("kill inside a checkpoint write: {landed}; temporary files {temps:?}");
    if temps.is_empty() {
        let newest = checkpoints(&dir).pop().unwrap();
        let b = std::fs::read(&newest).unwrap();
        let t = cdir.join(format!(
            ".{}.tmp-4000000-7",
            newest.file_name().unwrap().to_str().unwrap()
        ));
        std::fs::write(&t, &b[..b.len() / 2]).unwrap();
        temps.push(t);
    }
    let o = ok(resume_cmd(&dir, 2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("temporary file(s) left"), "{err}");
    let left: Vec<String> = walk(&dir)
        .into_iter()
        .filter(|p| p.contains(".tmp-"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
    assert_same_outputs(&dir, r);
}

/// A checkpoint of another run copied over the newest one is foreign: skipped with a warning
/// naming it, and the older valid checkpoint continues the run.
#[test]
fn a_foreign_newest_checkpoint_falls_back_to_the_older_one() {
    let r = reference();
    let dir = root().join("foreign");
    copy_dir(&r.dir, &dir);
    std::fs::remove_file(dir.join("summary.json")).unwrap();
    let ck = checkpoints(&dir);
    let newest = ck.last().unwrap();
    // the same checkpoint sealed with another case (another seed): a valid file of another run
    let bytes = std::fs::read(newest).unwrap();
    let sections = granbub_dem::checkpoint::unseal("x", &bytes).unwrap();
    let other: Vec<(String, Vec<u8>)> = sections
        .into_iter()
        .map(|(n, d)| {
            if n == "case" {
                let t = String::from_utf8(d).unwrap();
                let t2 = t.replacen("seed = ", "seed = 1", 1);
                assert_ne!(t, t2);
                (n, t2.into_bytes())
            } else {
                (n, d)
            }
        })
        .collect();
    let refs: Vec<(&str, &[u8])> = other
        .iter()
        .map(|(n, d)| (n.as_str(), d.as_slice()))
        .collect();
    std::fs::write(newest, granbub_dem::checkpoint::seal(&refs)).unwrap();
    let mut c = resume_cmd(&dir, 2);
    c.args(["--end-time", "0.045"]);
    let o = ok(c);
    let err = String::from_utf8_lossy(&o.stderr);
    let name = newest.file_name().unwrap().to_str().unwrap();
    assert!(
        err.lines()
            .any(|l| l.contains("skipped a foreign checkpoint") && l.contains(name)),
        "{err}"
    );
    let older = ck[ck.len() - 2]
        .file_name()
        .unwrap()
        .to_str()
        .unwrap()
        .to_string();
    assert!(
        err.lines()
            .any(|l| l.contains("resuming tiny from") && l.contains(&older)),
        "{err}"
    );
    assert!(summary(&dir)["simulated_time"].as_f64().unwrap() >= 0.045 - 1e-9);
}

/// Every output a finished run leaves, as bytes, by relative path: the CSVs, the VTK series and
/// its frames, the strips, and summary.json without the lines that differ between equal runs.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for f in ["cluster.csv", "gas_profile.csv", "gas_map.csv", "case.toml"] {
        v.push((
            f.to_string(),
            std::fs::read(dir.join(f)).unwrap_or_default(),
        ));
    }
    for sub in ["vtk", "strip"] {
        let mut names: Vec<PathBuf> = std::fs::read_dir(dir.join(sub))
            .map(|r| r.flatten().map(|e| e.path()).collect())
            .unwrap_or_default();
        names.sort();
        for p in names {
            let rel = format!("{sub}/{}", p.file_name().unwrap().to_string_lossy());
            v.push((rel, std::fs::read(&p).unwrap()));
        }
    }
    v.push(("summary.json".into(), comparable_summary(dir).into_bytes()));
    v
}

fn assert_outputs_equal(dir: &Path, reference: &Path, what: &str) {
    let (a, b) = (outputs(dir), outputs(reference));
    let names = |v: &[(String, Vec<u8>)]| v.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b), "{what}: the files");
    for ((n, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{what}: {n} differs from the uninterrupted run's");
    }
}

/// A copy of the finished run `from` in `to` as a kill right after its final checkpoint leaves
/// it: the checkpoints, frames and strips, but no summary.json, cluster.csv or gas CSVs.
fn killed_after_final_checkpoint(from: &Path, to: &Path) {
    copy_dir(from, to);
    remove_final_outputs(to);
}

/// Removes what a run writes after its final checkpoint: summary.json, cluster.csv, gas CSVs.
fn remove_final_outputs(dir: &Path) {
    for f in [
        "summary.json",
        "cluster.csv",
        "gas_profile.csv",
        "gas_map.csv",
    ] {
        std::fs::remove_file(dir.join(f)).unwrap();
    }
}

/// A run killed (or whose writes failed) after its final checkpoint but before its outputs:
/// `resume` (with or without the same `--end-time`) writes them from that checkpoint, to the
/// uninterrupted run's bytes; a complete run is still refused.
#[test]
fn a_kill_after_the_final_checkpoint_is_finished_by_resume() {
    let r = reference();
    for (i, damage) in ["missing", "damaged summary", "same end time"]
        .iter()
        .enumerate()
    {
        let dir = root().join(format!("after-final-{i}"));
        killed_after_final_checkpoint(&r.dir, &dir);
        if *damage == "damaged summary" {
            std::fs::copy(r.dir.join("cluster.csv"), dir.join("cluster.csv")).unwrap();
            std::fs::write(dir.join("summary.json"), "{\"regime\": ").unwrap();
        }
        let mut c = resume_cmd(&dir, 2);
        if *damage == "same end time" {
            c.args(["--end-time", "0.04"]);
        }
        let o = ok(c);
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("writing them from it"),
            "{damage}: {}",
            text(&o)
        );
        assert_outputs_equal(&dir, &r.dir, damage);
        // now complete: refused, nothing changed
        let o = resume_cmd(&dir, 1).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(String::from_utf8_lossy(&o.stderr).contains("--end-time"));
    }
}

/// `resume --end-time` gives the run made straight to that time: the same state, cluster.csv,
/// gas_profile.csv and gas_map.csv (the gas-shift window does not depend on the end time).
#[test]
fn an_extended_run_equals_the_run_made_straight() {
    let r = reference();
    let dir = root().join("short-then-extended");
    ok(run_cmd(&dir, 2, &["time.end_time=0.03"]));
    let mut c = resume_cmd(&dir, 1);
    c.args(["--end-time", "0.04"]);
    ok(c);
    assert_eq!(hash(&dir), r.hash, "state hash");
    for f in ["cluster.csv", "gas_profile.csv", "gas_map.csv"] {
        assert!(
            std::fs::read(dir.join(f)).unwrap() == std::fs::read(r.dir.join(f)).unwrap(),
            "{f} of the extended run differs from the straight run's"
        );
    }
    let s = summary(&dir);
    for k in ["u_c_star_line", "u_c_star_sim", "eps_cluster", "gas_window"] {
        assert_eq!(s[k], summary(&r.dir)[k], "{k}");
    }
    // the tiny run ends inside the window (0.01 s + two periods): it says so
    assert_eq!(s["gas_window_complete"], false);
}

/// `run --out DIR` without --force refuses a folder that holds anything granbub did not write,
/// and deletes nothing in it; a folder left by a run killed while it prepared the bed (only its
/// case.toml) is run again without --force.
#[test]
fn run_refuses_a_folder_with_files_it_did_not_write() {
    let _ = reference(); // the bed cache
    for (i, (file, body)) in [
        ("notes.txt", "my notes"),
        ("vtk/mine.vtu", "my frame"),
        ("strip/keep.bin", "mine"),
        ("summary.json/inner", "a folder named like an output"),
    ]
    .iter()
    .enumerate()
    {
        let dir = root().join(format!("foreign-{i}"));
        let path = dir.join(file);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, body).unwrap();
        std::fs::write(dir.join("gas_map.csv"), "x,y\n").unwrap();
        let o = run_cmd(&dir, 1, &[]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{file}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("did not write") && err.contains("--force"),
            "{err}"
        );
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            *body,
            "{file} kept"
        );
        if i == 0 {
            assert_eq!(
                std::fs::read_to_string(dir.join("gas_map.csv")).unwrap(),
                "x,y\n"
            );
        }
    }
    // killed while preparing: the folder holds the case.toml of the same case
    let dir = root().join("killed-preparing");
    ok(run_cmd(&dir, 1, &["time.end_time=0.01"]));
    for f in [
        "summary.json",
        "cluster.csv",
        "gas_profile.csv",
        "gas_map.csv",
    ] {
        let _ = std::fs::remove_file(dir.join(f));
    }
    std::fs::remove_dir_all(dir.join("checkpoints")).unwrap();
    for f in [
        "time_strip.png",
        "centroid_height.png",
        "u_star_profile.png",
        "gas_map.png",
        "regime_map.png",
    ] {
        let _ = std::fs::remove_file(dir.join(f));
    }
    ok(run_cmd(&dir, 1, &["time.end_time=0.01"]));
    assert!(dir.join("summary.json").exists());
    // another case's case.toml is still refused
    let o = run_cmd(&dir, 1, &["time.end_time=0.02"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

/// `reproduce FIG --out RUN` (even --plan-only) and `sweep plan --out RUN` refuse a run folder:
/// they would overwrite its case.toml, after which it could not be resumed.
#[test]
fn reproduce_and_sweep_plan_refuse_a_run_folder() {
    let r = reference();
    let dir = root().join("a-run-not-a-sweep");
    copy_dir(&r.dir, &dir);
    let before = std::fs::read(dir.join("case.toml")).unwrap();
    let mut c = Command::new(exe());
    c.args([
        "reproduce",
        "fig3a",
        "--scale",
        "tiny",
        "--plan-only",
        "--out",
    ])
    .arg(&dir);
    let o = c.output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("holds a run"),
        "{}",
        text(&o)
    );
    let sweep = root().join("plan-into-run.toml");
    std::fs::write(
        &sweep,
        "base = \"demo\"\nmode = \"points\"\npoints = [{ \"cluster.d_star\" = 1.5 }]\n",
    )
    .unwrap();
    let mut c = Command::new(exe());
    c.args(["sweep", "plan"]).arg(&sweep).arg("--out").arg(&dir);
    let o = c.output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("holds a run"),
        "{}",
        text(&o)
    );
    assert_eq!(std::fs::read(dir.join("case.toml")).unwrap(), before);
    let mut c = resume_cmd(&dir, 1);
    c.args(["--end-time", "0.045"]);
    ok(c);
}

/// Kills at random moments of a run (preparation, time loop, checkpoint writes, the final
/// outputs), each followed by `resume` (or, after a kill while preparing, `run` again): every
/// output file ends as the uninterrupted run's. Bounded to about a minute.
#[test]
fn random_kills_then_resume_give_the_uninterrupted_outputs() {
    let r = reference();
    let t0 = Instant::now();
    let mut seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos() as u64
        | 1;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let (mut kills, mut finished_outputs) = (0, 0);
    let mut i = 0;
    while t0.elapsed() < Duration::from_secs(45) && i < 8 {
        let dir = root().join(format!("random-kill-{i}"));
        let delay = Duration::from_millis(next() % 5000);
        let mut child = spawn(run_cmd(&dir, 1 + (i % 2), &[]));
        let start = Instant::now();
        while start.elapsed() < delay && child.try_wait().unwrap().is_none() {
            std::thread::sleep(Duration::from_millis(2));
        }
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            kills += 1;
        }
        child.wait().unwrap();
        let resumable = !checkpoints(&dir).is_empty();
        let o = if resumable {
            resume_cmd(&dir, 2 - (i % 2)).output().unwrap()
        } else {
            run_cmd(&dir, 1, &[]).output().unwrap()
        };
        let already = String::from_utf8_lossy(&o.stderr).contains("already reached");
        assert!(
            o.status.success() || already,
            "kill {i} after {delay:?}: {}",
            text(&o)
        );
        if String::from_utf8_lossy(&o.stderr).contains("writing them from it") {
            finished_outputs += 1;
        }
        assert_outputs_equal(&dir, &r.dir, &format!("kill {i} after {delay:?}"));
        eprintln!("kill {i} after {delay:?}: resumable {resumable}, equal outputs");
        i += 1;
    }
    eprintln!("{i} runs, {kills} killed, {finished_outputs} finished from the final checkpoint");
    assert!(kills >= 2, "too few kills landed ({kills} of {i})");
}

fn analyze(dir: &Path) -> Output {
    let mut c = Command::new(exe());
    c.args(["analyze", dir.to_str().unwrap(), "--json"]);
    c.output().unwrap()
}

/// `analyze` of a finished run leaves its summary.json byte for byte and refuses a truncated
/// cluster.csv or an edited case.toml; of an unfinished run it reads only checkpoints of the
/// folder's case and says which newer ones it skipped.
#[test]
fn analyze_changes_nothing_and_refuses_files_that_disagree() {
    let r = reference();
    let dir = root().join("analyzed");
    copy_dir(&r.dir, &dir);
    let before = std::fs::read(dir.join("summary.json")).unwrap();
    let o = analyze(&dir);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read(dir.join("summary.json")).unwrap(), before);
    // a truncated cluster.csv
    let csv = std::fs::read_to_string(dir.join("cluster.csv")).unwrap();
    let cut: String = csv.lines().take(4).map(|l| format!("{l}\n")).collect();
    std::fs::write(dir.join("cluster.csv"), cut).unwrap();
    let o = analyze(&dir);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("truncated"),
        "{}",
        text(&o)
    );
    std::fs::write(dir.join("cluster.csv"), &csv).unwrap();
    // an edited case.toml
    let case = std::fs::read_to_string(dir.join("case.toml")).unwrap();
    let edited = case.replacen("drho_star = 0.5", "drho_star = 0.9", 1);
    assert_ne!(edited, case);
    std::fs::write(dir.join("case.toml"), &edited).unwrap();
    let o = analyze(&dir);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("edited"),
        "{}",
        text(&o)
    );
    assert_eq!(std::fs::read(dir.join("summary.json")).unwrap(), before);

    // unfinished: the newest checkpoint damaged is skipped with a warning
    let part = root().join("analyzed-partial");
    copy_dir(&r.dir, &part);
    for f in ["summary.json", "cluster.csv"] {
        std::fs::remove_file(part.join(f)).unwrap();
    }
    let newest = checkpoints(&part).pop().unwrap();
    let b = std::fs::read(&newest).unwrap();
    std::fs::write(&newest, &b[..b.len() / 2]).unwrap();
    let o = analyze(&part);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("skipped a damaged checkpoint"),
        "{}",
        text(&o)
    );
    // every checkpoint of another case (case.toml edited): refused, not read
    let case = std::fs::read_to_string(part.join("case.toml")).unwrap();
    std::fs::write(
        part.join("case.toml"),
        case.replace("friction = 0.15", "friction = 0.3"),
    )
    .unwrap();
    let o = analyze(&part);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("a foreign checkpoint"),
        "{}",
        text(&o)
    );
}

/// A tiny one-point sweep planned in `root()/NAME/s`.
fn tiny_sweep(name: &str) -> PathBuf {
    let sw = root().join(name);
    std::fs::create_dir_all(&sw).unwrap();
    let mut body = String::from("base = \"demo\"\n[set]\n");
    for t in TINY
        .iter()
        .filter(|t| !t.starts_with("name=") && !t.starts_with("cluster.d_star="))
    {
        body.push_str(&format!("{t}\n").replacen('=', " = ", 1));
    }
    body.push_str("[axes]\n\"cluster.d_star\" = [1.5]\n[run]\nthreads = 1\n");
    std::fs::write(sw.join("s.toml"), body).unwrap();
    let o = Command::new(exe())
        .args(["sweep", "plan", "s.toml", "--out", "s"])
        .current_dir(&sw)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    sw
}

/// A pool killed with SIGKILL takes its run with it (no orphan goes on in the point), the point
/// is read from its run, and the next pool finishes it; re-planning while a pool works is
/// refused naming its PID.
#[test]
fn a_killed_pool_leaves_no_orphan_and_a_replan_waits_for_the_pool() {
    let _ = reference(); // the bed cache
    let sw = tiny_sweep("killed-pool");
    let pool = || {
        let mut c = Command::new(exe());
        c.args(["sweep", "run", "s"])
            .current_dir(&sw)
            .env("GRANBUB_CACHE", cache());
        spawn(c)
    };
    let mut p = pool();
    let point = sw.join("s/points/d_star=1.5");
    let t0 = Instant::now();
    while checkpoints(&point.join("run")).is_empty() {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the point never checkpointed"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // a re-plan while the pool works: refused, the live run stays
    let o = Command::new(exe())
        .args(["sweep", "plan", "s.toml", "--out", "s", "--force"])
        .current_dir(&sw)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("works on this sweep") && err.contains(&format!("pid {}", p.id())),
        "{err}"
    );
    assert!(!point.join("run.old").exists());
    p.kill().unwrap();
    p.wait().unwrap();
    // the run child dies with its pool: its folder lock is free within seconds
    let t0 = Instant::now();
    loop {
        match granbub_sim::lock::lock_dir(&point.join("run")) {
            Ok(_) => break,
            Err(_) => {
                assert!(
                    t0.elapsed() < Duration::from_secs(30),
                    "an orphan run still holds {}",
                    point.display()
                );
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
    // status.json still says running (the pool died): the point is read from its run
    let mut again = pool();
    let status = wait_timeout(&mut again, Duration::from_secs(300));
    let err = read_stderr(&mut again);
    assert!(status.success(), "{err}");
    assert!(point.join("run/summary.json").exists(), "{err}");
    let r = reference();
    assert_eq!(
        hash(&point.join("run")),
        r.hash,
        "the pool's resumed point is the uninterrupted run"
    );
}

/// The lock file is never followed through a symbolic link; a damaged summary.json of a sweep
/// point is not "done": the next pool finishes the point from its checkpoint.
#[test]
fn a_symlinked_lock_is_refused_and_a_damaged_point_summary_is_finished() {
    let r = reference();
    let dir = root().join("symlinked-lock");
    std::fs::create_dir_all(&dir).unwrap();
    let target = root().join("precious.txt");
    std::fs::write(&target, "keep me").unwrap();
    std::os::unix::fs::symlink(&target, dir.join(".granbub.lock")).unwrap();
    let o = run_cmd(&dir, 1, &[]).output().unwrap();
    assert_ne!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");

    let sw = tiny_sweep("damaged-point");
    let point = sw.join("s/points/d_star=1.5");
    copy_dir(&r.dir, &point.join("run"));
    let case = std::fs::read_to_string(point.join("case.toml")).unwrap();
    std::fs::write(point.join("run/case.toml"), &case).unwrap();
    std::fs::write(point.join("run/summary.json"), "{\"regime\": ").unwrap();
    let o = Command::new(exe())
        .args(["sweep", "run", "s"])
        .current_dir(&sw)
        .env("GRANBUB_CACHE", cache())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        granbub_sim::output::Summary::read(&point.join("run/summary.json")).is_ok(),
        "{}",
        text(&o)
    );
}

/// The smaller faults, one row each: what a user does, and what granbub must say (exit 2 and a
/// message naming the thing at fault), or do.
#[test]
fn small_faults_exit_2_naming_the_right_thing() {
    let r = reference();
    let tmp = root().join("small-faults");
    std::fs::create_dir_all(&tmp).unwrap();
    let tiny = env!("CARGO_MANIFEST_DIR").to_string() + "/../../cases/tiny.toml";
    let csv_out = tmp.join("x.png");
    let full = || std::fs::File::create("/dev/full").unwrap();
    let sw = tiny_sweep("slurm-options");
    let rows: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "check".into(),
                tiny.clone(),
                "--set".into(),
                "foo=1".into(),
                "--no-probe".into(),
            ],
            "--set foo",
        ),
        (
            vec![
                "check".into(),
                "--case".into(),
                tiny.clone(),
                "--no-probe".into(),
            ],
            "first argument",
        ),
        (
            vec![
                "check".into(),
                "--case".into(),
                "demo".into(),
                "--set".into(),
                "cluster.d_star=16".into(),
                "--no-probe".into(),
            ],
            "cluster.d_star = 16",
        ),
        (
            vec![
                "check".into(),
                "--case".into(),
                "demo".into(),
                "--set".into(),
                "gas.inlet_velocity=0".into(),
                "--no-probe".into(),
            ],
            "gas.inlet_velocity",
        ),
        (
            vec![
                "check".into(),
                "--case".into(),
                "demo".into(),
                "--set".into(),
                "cluster.d_star=1e-9".into(),
                "--no-probe".into(),
            ],
            "cluster.d_star",
        ),
        (
            vec![
                "check".into(),
                "--case".into(),
                "demo".into(),
                "--set".into(),
                "cluster.drho_star=1e-300".into(),
                "--no-probe".into(),
            ],
            "cluster.drho_star",
        ),
        (
            vec![
                "check".into(),
                "--case".into(),
                "demo".into(),
                "--set".into(),
                "time.end_time=5e-324".into(),
                "--no-probe".into(),
            ],
            "time.end_time",
        ),
        (
            vec![
                "run".into(),
                "--case".into(),
                "demo".into(),
                "--set".into(),
                "name=\" sp \"".into(),
            ],
            "no spaces",
        ),
        (
            vec![
                "run".into(),
                "--case".into(),
                "demo".into(),
                "--set".into(),
                "name=\"-rf\"".into(),
            ],
            "not starting with",
        ),
        (
            vec![
                "sweep".into(),
                "run".into(),
                sw.join("s").display().to_string(),
                "--jobs".into(),
                "100000".into(),
            ],
            "--jobs 100000",
        ),
        (
            vec![
                "compare".into(),
                r.dir.display().to_string(),
                "--out".into(),
                csv_out.display().to_string(),
                "--csv".into(),
                csv_out.display().to_string(),
            ],
            "the same file",
        ),
    ];
    for (args, want) in rows {
        let o = Command::new(exe())
            .args(&args)
            .current_dir(&tmp)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(want), "{args:?}: wants {want:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: one line: {err}");
    }
    // --set errors do not blame the case file
    let o = Command::new(exe())
        .args(["check", &tiny, "--set", "foo=1", "--no-probe"])
        .output()
        .unwrap();
    assert!(
        !String::from_utf8_lossy(&o.stderr).contains("case file"),
        "{}",
        text(&o)
    );
    // Slurm options that make a script that cannot run
    for (flag, v) in [("--time", "bogus"), ("--cpus-per-task", "0")] {
        let o = Command::new(exe())
            .args(["sweep", "slurm", "s", flag, v])
            .current_dir(&sw)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{flag} {v}: {}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(flag),
            "{}",
            text(&o)
        );
    }
    // a full disk under stdout: exit 2 with a message, no panic
    for args in [
        vec!["model", "--d-star", "1.5"],
        vec!["model", "curve", "--csv"],
        vec!["check", "--case", "demo", "--json", "--no-probe"],
        vec!["analyze", r.dir.to_str().unwrap(), "--json"],
        vec!["compare", r.dir.to_str().unwrap()],
    ] {
        let o = Command::new(exe())
            .args(&args)
            .stdout(full())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("cannot write"),
            "{args:?}: {}",
            text(&o)
        );
    }
    // analyze while the bed is prepared (only case.toml): no advice to resume
    let prep = tmp.join("preparing");
    std::fs::create_dir_all(&prep).unwrap();
    std::fs::copy(r.dir.join("case.toml"), prep.join("case.toml")).unwrap();
    let o = analyze(&prep);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no checkpoint yet") && !err.contains("resume"),
        "{err}"
    );
    // a rate of 1e-300 in rates.json gives no estimate of 1e306 s
    let rates = tmp.join("rates-cache");
    std::fs::create_dir_all(&rates).unwrap();
    std::fs::write(
        rates.join("rates.json"),
        "{\"case\": \"x\", \"particles\": 1, \"gas\": true, \"particle_steps_per_second\": 1e-300, \"unix_time\": 0}",
    )
    .unwrap();
    let o = Command::new(exe())
        .args(["check", "--case", "demo", "--no-probe"])
        .env("GRANBUB_CACHE", &rates)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        !String::from_utf8_lossy(&o.stdout).contains("e30"),
        "{}",
        text(&o)
    );
    // an empty GRANBUB_CACHE is the default cache folder, not the working folder
    let cwd = tmp.join("empty-cache-env");
    std::fs::create_dir_all(&cwd).unwrap();
    let mut c = run_cmd_cache(&cwd.join("out"), 1, &["time.end_time=0.002"], Path::new(""));
    c.env("GRANBUB_CACHE", "").current_dir(&cwd);
    let o = c.output().unwrap();
    let stray = std::fs::read_dir(&cwd)
        .unwrap()
        .flatten()
        .any(|e| e.file_name().to_string_lossy().starts_with("bulk-"));
    assert!(
        !stray,
        "a bed was cached in the working folder: {}",
        text(&o)
    );
    // a lost or damaged VTK series is rebuilt from its frames when the run is resumed
    for (i, damage) in ["missing", "damaged"].iter().enumerate() {
        let dir = tmp.join(format!("pvd-{i}"));
        killed_after_final_checkpoint(&r.dir, &dir);
        let pvd = dir.join("vtk/series.pvd");
        if *damage == "missing" {
            std::fs::remove_file(&pvd).unwrap();
        } else {
            std::fs::write(&pvd, "<VTKFile type=\"Collection\"><Coll").unwrap();
        }
        let o = ok(resume_cmd(&dir, 1));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("rebuilt"),
            "{}",
            text(&o)
        );
        assert_eq!(
            std::fs::read_to_string(&pvd).unwrap(),
            r.pvd,
            "{damage}: the rebuilt series"
        );
    }
}

/// A resume from an older checkpoint with a shorter `--end-time` leaves no strip or VTK frame of
/// the discarded trajectory: every frame in the folder is of the run that goes on.
#[test]
fn frames_past_the_checkpoint_resumed_from_are_removed() {
    let _ = reference(); // the bed cache
    let dir = root().join("shorter-from-older");
    // frames every 5 ms: the trajectory past the older checkpoint (0.03 s) holds two of each
    ok(run_cmd(
        &dir,
        2,
        &["output.vtk_interval=0.005", "output.strip_interval=0.005"],
    ));
    remove_final_outputs(&dir);
    let ck = checkpoints(&dir);
    std::fs::remove_file(ck.last().unwrap()).unwrap();
    let mut c = resume_cmd(&dir, 2);
    c.args(["--end-time", "0.032"]);
    ok(c);
    let end = summary(&dir)["simulated_time"].as_f64().unwrap();
    assert!(end < 0.04 - 1e-6, "{end}");
    let mut strips: Vec<PathBuf> = std::fs::read_dir(dir.join("strip"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    strips.sort();
    for p in &strips {
        let t = granbub_sim::output::read_snapshot(p).unwrap().time;
        assert!(
            t <= end + 1e-9,
            "{}: a frame of the discarded run at t = {t}",
            p.display()
        );
    }
    // the VTK frames on disk are exactly those of the series
    let series = std::fs::read_to_string(dir.join("vtk/series.pvd")).unwrap();
    for e in std::fs::read_dir(dir.join("vtk")).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        if n.ends_with(".vtu") || n.ends_with(".vti") {
            assert!(series.contains(&n), "{n} is on disk but not in the series");
            let t = granbub_dem::io::read_frame_time(&e.path()).unwrap();
            assert!(
                t <= end + 1e-9,
                "{n}: a frame of the discarded run at t = {t}"
            );
        }
    }
}
