//! Reliability of `granbub run` / `granbub resume` as real child processes on a tiny coupled case
//! (about 4000 particles, 0.04 s): a run killed with SIGKILL at a random moment after a checkpoint
//! and resumed ends in the bitwise same state (summary.json `state_hash`, cluster.csv, VTK series)
//! as the run that was never stopped, with 1 or 2 threads; SIGTERM/SIGINT leave a checkpoint and
//! exit 143/130; a damaged newest checkpoint falls back to the older one; truncated and foreign
//! checkpoints are refused (exit 2); each guard stops a constructed case with exit 3; hostile
//! paths (unreadable case, unwritable or full out folder, a folder of another run) exit 2 and
//! leave earlier files untouched.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const TINY: [&str; 14] = [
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
    let mut c = Command::new(exe());
    c.args(["run", "--case", "demo"]);
    for s in TINY.iter().chain(extra) {
        c.args(["--set", s]);
    }
    c.arg("--out")
        .arg(out)
        .args(["--threads", &threads.to_string()])
        .arg("--cache")
        .arg(cache());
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

/// The VTK series, the strips and cluster.csv of a resumed run equal the reference's.
fn assert_same_outputs(dir: &Path, r: &Reference) {
    assert_eq!(hash(dir), r.hash, "state hash");
    assert_eq!(
        std::fs::read_to_string(dir.join("cluster.csv")).unwrap(),
        r.cluster_csv,
        "cluster.csv"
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

#[test]
fn sigterm_and_sigint_write_a_checkpoint_and_exit_143_and_130() {
    let r = reference();
    for (sig, code, name) in [
        (libc::SIGTERM, 143, "SIGTERM"),
        (libc::SIGINT, 130, "SIGINT"),
    ] {
        let dir = root().join(format!("signal-{code}"));
        let mut child = spawn(run_cmd(&dir, 2, &[]));
        wait_for_checkpoints(&mut child, &dir, 1);
        let before = checkpoints(&dir).last().map(|p| step_of(p)).unwrap();
        signal(&child, sig);
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(code), "{}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(&format!("stopped by {name}")) && err.contains("granbub resume"),
            "{err}"
        );
        let after = checkpoints(&dir).last().map(|p| step_of(p)).unwrap();
        assert!(after >= before, "a checkpoint at the stop");
        assert!(!dir.join("summary.json").exists());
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
    let mut c = resume_cmd(&ext, 2);
    c.args(["--end-time", "0.05"]);
    ok(c);
    let s = summary(&ext);
    // the run ends at the first coupling interval (30 steps) at or after the end time
    let t_end = s["simulated_time"].as_f64().unwrap();
    let interval = 30.0 * s["dt"].as_f64().unwrap();
    assert!((0.05 - 1e-9..0.05 + interval).contains(&t_end), "{s}");
    assert_ne!(hash(&ext), r.hash);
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
