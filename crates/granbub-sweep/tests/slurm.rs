//! End to end through the `granbub` binary: a 4-point sweep of a tiny case (a few thousand
//! particles, a few seconds per run) submitted as a Slurm job array with
//! `granbub sweep slurm --submit --wait`, then collected; and the same sweep through the local
//! pool (`granbub sweep run --jobs 2`), including a Ctrl-C (SIGINT) and the resume after it.
//!
//! Slurm: `SLURM_CONF` from the environment, else from `/tmp/granbub-slurm/env` (written by
//! `.ci/slurm-up.sh`). Under `CI=true` a missing or stopped Slurm fails the test; elsewhere the
//! Slurm part prints a note and returns.
//!
//! The points run the real `granbub run` when the binary has it; a binary without that command
//! gets the stand-in runner of tests/common (via `GRANBUB_SWEEP_RUNNER`), with a note.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true")
}

/// The granbub binary next to this test's folder (target/PROFILE/granbub), built if needed.
fn granbub() -> PathBuf {
    if let Some(p) = std::env::var_os("GRANBUB_BIN") {
        return PathBuf::from(p);
    }
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().unwrap().parent().unwrap().to_path_buf();
    let bin = profile_dir.join("granbub");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let profile = if profile_dir.file_name().is_some_and(|n| n == "release") {
        "release"
    } else {
        "test"
    };
    // Keeps the binary up to date with this build (a no-op when `cargo test --workspace`
    // built it already).
    let st = Command::new(cargo)
        .args(["build", "-p", "granbub-cli", "--profile", profile])
        .status()
        .expect("cargo");
    assert!(st.success(), "cargo build -p granbub-cli failed");
    assert!(bin.exists(), "{} missing", bin.display());
    bin
}

fn has_real_run(bin: &Path) -> bool {
    Command::new(bin)
        .args(["run", "--help"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// The tiny case: the demo shrunk to 30 × 20 × 10 mm with a 10 mm cluster, 0.03 s simulated.
const TINY: &str = r#"
base = "demo"
name = "tiny"
[set]
geometry.width = 0.03
geometry.fill_height = 0.02
geometry.freeboard = 0.01
cluster.width = 0.01
cluster.bottom_offset = 0.005
time.end_time = 0.03
output.metrics_interval = 0.005
output.gas_window_start = 0.01
output.vtk_interval = 0.0
output.strip_interval = 0.015
stop.min_time = 1.0
[axes]
cluster.d_star = [1.5, 2.0]
cluster.drho_star = [0.5, 1.5]
[run]
threads = 1
"#;

struct Setup {
    _tmp: tempfile::TempDir,
    root: PathBuf,
    bin: PathBuf,
    /// GRANBUB_SWEEP_RUNNER when the binary has no `run`.
    runner: Option<PathBuf>,
}

fn setup() -> Setup {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().to_path_buf();
    let bin = granbub();
    let runner = if has_real_run(&bin) {
        None
    } else {
        eprintln!(
            "note: {} has no `run` command yet; the points run the stand-in runner",
            bin.display()
        );
        Some(common::fake_runner(&root))
    };
    Setup {
        _tmp: tmp,
        root,
        bin,
        runner,
    }
}

impl Setup {
    fn cmd(&self, args: &[&str]) -> Command {
        let mut c = Command::new(&self.bin);
        c.args(args);
        c.env_remove("GRANBUB_CACHE");
        if let Some(r) = &self.runner {
            c.env("GRANBUB_SWEEP_RUNNER", r);
        }
        c
    }
    fn ok(&self, args: &[&str]) -> String {
        let o = self.cmd(args).output().unwrap();
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        let err = String::from_utf8_lossy(&o.stderr);
        eprintln!("$ granbub {}\n{out}{err}", args.join(" "));
        assert!(o.status.success(), "granbub {args:?} failed: {err}");
        out
    }
    fn plan(&self, name: &str) -> PathBuf {
        let sweep = self.root.join(format!("{name}.toml"));
        std::fs::write(&sweep, TINY).unwrap();
        let dir = self.root.join(name);
        self.ok(&[
            "sweep",
            "plan",
            sweep.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ]);
        dir
    }
}

fn check_results(dir: &Path, collect_json: &str) {
    let v: serde_json::Value = serde_json::from_str(collect_json).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    for r in rows {
        assert_eq!(r["status"], "done", "{r}");
        assert!(r["regime"].is_string(), "{r}");
        assert!(r["analytic_regime"].is_string(), "{r}");
    }
    let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    eprintln!("results.csv:\n{csv}");
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 5);
    assert!(lines[0].starts_with("index,name,cluster.d_star,cluster.drho_star,d_star,drho_star"));
    assert!(lines[1..].iter().all(|l| l.contains(",done,")), "{csv}");
    assert!(std::fs::metadata(dir.join("regime_map.png")).unwrap().len() > 1000);
}

fn slurm_conf() -> Result<String, String> {
    if let Ok(c) = std::env::var("SLURM_CONF") {
        return Ok(c);
    }
    let env = std::fs::read_to_string("/tmp/granbub-slurm/env")
        .map_err(|e| format!("SLURM_CONF unset and /tmp/granbub-slurm/env: {e}"))?;
    env.lines()
        .find_map(|l| l.strip_prefix("export SLURM_CONF="))
        .map(|s| s.trim().to_string())
        .ok_or_else(|| "no SLURM_CONF in /tmp/granbub-slurm/env".into())
}

fn slurm_ready(conf: &str) -> Result<(), String> {
    let o = Command::new("sinfo")
        .args(["-h", "-o", "%t"])
        .env("SLURM_CONF", conf)
        .output()
        .map_err(|e| format!("sinfo: {e}"))?;
    let states = String::from_utf8_lossy(&o.stdout).into_owned();
    if !o.status.success() {
        return Err(format!(
            "sinfo failed: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    if !states
        .lines()
        .any(|s| ["idle", "mix", "alloc"].contains(&s.trim()))
    {
        return Err(format!("no usable node (sinfo: {})", states.trim()));
    }
    Ok(())
}

#[test]
fn slurm_job_array_runs_the_sweep_and_collects() {
    let conf = match slurm_conf().and_then(|c| slurm_ready(&c).map(|_| c)) {
        Ok(c) => c,
        Err(e) if ci() => panic!("CI=true and Slurm is not usable: {e} (run .ci/slurm-up.sh)"),
        Err(e) => {
            eprintln!("note: Slurm not usable here ({e}); the Slurm part is not run");
            return;
        }
    };
    let s = setup();
    let dir = s.plan("slurm-sweep");
    let out = {
        let mut c = s.cmd(&[
            "sweep",
            "slurm",
            dir.to_str().unwrap(),
            "--partition",
            "debug",
            "--time",
            "00:20:00",
            "--cpus-per-task",
            "1",
            "--throttle",
            "2",
            "--submit",
            "--wait",
        ]);
        c.env("SLURM_CONF", &conf);
        let o = c.output().unwrap();
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        eprintln!("$ granbub sweep slurm ... --submit --wait\n{out}{err}");
        let logs: Vec<_> = std::fs::read_dir(dir.join("logs"))
            .map(|d| d.flatten().map(|e| e.path()).collect())
            .unwrap_or_default();
        for l in &logs {
            eprintln!(
                "--- {}\n{}",
                l.display(),
                std::fs::read_to_string(l).unwrap_or_default()
            );
        }
        assert!(o.status.success(), "sweep slurm --submit failed: {err}");
        out
    };
    let id = out
        .lines()
        .find_map(|l| l.strip_prefix("submitted job "))
        .expect("a job id")
        .trim()
        .to_string();
    assert!(id.parse::<u64>().is_ok(), "{id}");
    eprintln!("Slurm job id {id}");
    // One log per array index.
    for i in 0..4 {
        let log = dir.join("logs").join(format!("{id}_{i}.out"));
        assert!(log.exists(), "{} missing", log.display());
    }
    let script = std::fs::read_to_string(dir.join("sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-3%2"));
    let json = s.ok(&["sweep", "collect", dir.to_str().unwrap(), "--json"]);
    check_results(&dir, &json);
    // Every task ran under the array job.
    for p in std::fs::read_dir(dir.join("points")).unwrap().flatten() {
        let st: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p.path().join("status.json")).unwrap())
                .unwrap();
        assert!(st["slurm_task"].as_str().unwrap().starts_with(&id), "{st}");
    }
    eprintln!("{}", s.ok(&["sweep", "collect", dir.to_str().unwrap()]));
}

#[test]
fn local_pool_runs_resumes_after_sigint_and_collects() {
    let s = setup();
    let dir = s.plan("local-sweep");
    // A first call interrupted by SIGINT as soon as a point runs.
    if s.runner.is_some() {
        std::fs::write(dir.join("slow"), "").unwrap();
    }
    let mut child = s
        .cmd(&["sweep", "run", dir.to_str().unwrap(), "--jobs", "2"])
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let running = |d: &Path| {
        std::fs::read_dir(d.join("points"))
            .unwrap()
            .flatten()
            .any(|p| {
                std::fs::read_to_string(p.path().join("status.json"))
                    .is_ok_and(|t| t.contains("\"running\""))
            })
    };
    while !running(&dir) {
        assert!(t0.elapsed() < Duration::from_secs(300), "no point started");
        assert!(
            child.try_wait().unwrap().is_none(),
            "sweep run exited early"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let st = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let code = child.wait().unwrap();
    assert!(!code.success(), "an interrupted sweep exits non-zero");
    let interrupted = std::fs::read_dir(dir.join("points"))
        .unwrap()
        .flatten()
        .filter(|p| {
            std::fs::read_to_string(p.path().join("status.json"))
                .is_ok_and(|t| t.contains("\"interrupted\""))
        })
        .count();
    assert!(interrupted >= 1, "no point marked interrupted");
    let _ = std::fs::remove_file(dir.join("slow"));

    // Resume: everything finishes.
    let out = s.ok(&["sweep", "run", dir.to_str().unwrap(), "--jobs", "2"]);
    assert!(out.contains("4 points:"), "{out}");
    // Again: nothing left to do.
    let out = s.ok(&["sweep", "run", dir.to_str().unwrap(), "--jobs", "2"]);
    assert!(out.contains("0 done now, 4 already done"), "{out}");
    let json = s.ok(&["sweep", "collect", dir.to_str().unwrap(), "--json"]);
    check_results(&dir, &json);
    eprintln!("{}", s.ok(&["sweep", "collect", dir.to_str().unwrap()]));
}
