//! Plan naming, resume, failures, invalid points, collect and the sbatch script, through the
//! library with a stand-in runner (tests/common).

mod common;

use common::*;
use granbub_sweep::exec::{self, point_state, PointState, PoolOptions, Runner, Status};
use granbub_sweep::plan::{self, point_name, Manifest};
use granbub_sweep::spec::Sweep;
use granbub_sweep::{collect, slurm};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

fn pool(dir: &Path, runner: &Runner, jobs: usize, rerun_failed: bool) -> exec::PoolReport {
    pool_until(dir, runner, jobs, rerun_failed, &AtomicBool::new(false))
}

/// The pool with a stop flag another thread may set.
fn pool_until(
    dir: &Path,
    runner: &Runner,
    jobs: usize,
    rerun_failed: bool,
    stop: &AtomicBool,
) -> exec::PoolReport {
    exec::run_pool(
        dir,
        runner,
        &PoolOptions { jobs, rerun_failed },
        stop,
        &|s| eprintln!("{s}"),
    )
    .unwrap()
}

/// The pid the stand-in runner in `checkpointing` mode wrote to `run/pid` (waits for it).
fn runner_pid(run: &Path) -> String {
    loop {
        match std::fs::read_to_string(run.join("pid")) {
            Ok(p) if p.ends_with('\n') => return p.trim().to_string(),
            _ => std::thread::sleep(std::time::Duration::from_millis(20)),
        }
    }
}

/// SIGTERM to one process.
fn sigterm(pid: &str) {
    let killed = std::process::Command::new("kill")
        .args(["-TERM", pid])
        .status()
        .unwrap();
    assert!(killed.success());
}

#[test]
fn plan_names_are_stable_and_collision_free() {
    let tmp = tempfile::tempdir().unwrap();
    let text = r#"
base = "demo"
[axes]
cluster.d_star = { start = 0.5, stop = 2.0, step = 0.25 }
cluster.drho_star = [0.1, 0.3, 0.30000000000000004, 1, 1.25]
"#;
    let sweep = sweep_file(tmp.path(), text);
    let out = tmp.path().join("plan");
    let (m, r) = plan::plan(&sweep, &out).unwrap();
    assert_eq!(m.points.len(), 7 * 5);
    assert_eq!(r.written, 35);
    let names: std::collections::HashSet<_> = m.points.iter().map(|p| p.name.clone()).collect();
    assert_eq!(names.len(), 35, "names collide");
    assert_eq!(m.points[0].name, "d_star=0.5__drho_star=0.1");
    // The range has no float noise: 0.5 + 3 × 0.25 is 1.25.
    assert!(names.contains("d_star=1.25__drho_star=1"), "{names:?}");
    // 0.3 and 0.30000000000000004 are distinct values: distinct names.
    assert!(names.contains("d_star=0.5__drho_star=0.3"));
    assert!(names.contains("d_star=0.5__drho_star=0.30000000000000004"));
    // Each point's case is the resolved case with that point's values.
    let c = std::fs::read_to_string(out.join("points/d_star=1.25__drho_star=1/case.toml")).unwrap();
    let case = granbub_sim::Case::from_toml_str(&c, &[]).unwrap();
    assert_eq!(case.d_star(), 1.25);
    assert_eq!(case.drho_star(), 1.0);
    // Manifest CSV: header + one row per point.
    let csv = std::fs::read_to_string(out.join("manifest.csv")).unwrap();
    assert!(csv.starts_with("index,name,cluster.d_star,cluster.drho_star,valid"));
    assert_eq!(csv.lines().count(), 36);

    // Re-planning: same names, no file rewritten (bytes and modification times unchanged).
    let mtime = |p: &Path| std::fs::metadata(p).unwrap().modified().unwrap();
    let files = [
        out.join("manifest.json"),
        out.join("manifest.csv"),
        out.join("points/d_star=0.5__drho_star=0.1/case.toml"),
    ];
    let before: Vec<_> = files.iter().map(|p| mtime(p)).collect();
    std::thread::sleep(std::time::Duration::from_millis(20));
    let (m2, r2) = plan::plan(&sweep, &out).unwrap();
    assert_eq!(m2, m);
    assert_eq!(r2.written, 0);
    let after: Vec<_> = files.iter().map(|p| mtime(p)).collect();
    assert_eq!(before, after);

    // A name depends on the point only: adding values to an axis keeps the old names.
    let bigger = text.replace("1.25]", "1.25, 1.5]");
    let sweep2 = sweep_file(tmp.path(), &bigger);
    let (m3, _) = plan::plan(&sweep2, &tmp.path().join("plan2")).unwrap();
    for p in &m.points {
        assert!(
            m3.points.iter().any(|q| q.name == p.name),
            "{} renamed",
            p.name
        );
    }
}

#[test]
fn lossy_names_get_a_hash_and_stay_distinct() {
    let keys = vec!["case.label".to_string(), "other.label".to_string()];
    let p = |a: &str, b: &str| {
        vec![
            ("case.label".to_string(), toml::Value::String(a.into())),
            ("other.label".to_string(), toml::Value::String(b.into())),
        ]
    };
    // Same last segment: full keys are used.
    let plain = point_name(&p("x", "y"), &keys);
    assert_eq!(plain, "case.label=x__other.label=y");
    let a = point_name(&p("a/b", "y"), &keys);
    let b = point_name(&p("a_b", "y"), &keys);
    let c = point_name(&p("a b", "y"), &keys);
    assert_ne!(a, b);
    assert_ne!(a, c);
    assert!(a.starts_with("case.label=a_b__other.label=y__h"), "{a}");
    assert_eq!(b, "case.label=a_b__other.label=y");
    assert_eq!(a, point_name(&p("a/b", "y"), &keys), "not stable");
    let long = "v".repeat(300);
    let l = point_name(&p(&long, "y"), &keys);
    assert!(l.len() < 140 && l.contains("__h"), "{l}");
    // Repeated points are refused.
    let tmp = tempfile::tempdir().unwrap();
    let s = sweep_file(
        tmp.path(),
        "base = \"demo\"\npoints = [{cluster.d_star = 1.5}, {\"cluster.d_star\" = 1.5}]\n",
    );
    let e = plan::plan(&s, &tmp.path().join("o")).unwrap_err();
    assert!(e.0.contains("repeats"), "{e}");
}

#[test]
fn sweep_file_errors_are_clear() {
    let bad = |t: &str| Sweep::parse(t).unwrap_err().0;
    assert!(bad("base = \"demo\"\naxis = 1\n").contains("axis"));
    assert!(bad("base = \"demo\"\n").contains("no axes"));
    assert!(bad("base = \"demo\"\n[axes]\ncluster.d_star = []\n").contains("empty"));
    assert!(
        bad("base = \"demo\"\n[axes]\ncluster.d_star = {start = 1, stop = 0, step = 0.5}\n")
            .contains("step")
    );
    assert!(bad("base = \"demo\"\n[run]\nthreads = 1\nfoo = 2\n").contains("foo"));
    let s = Sweep::parse(
        "base = \"demo\"\nmode = \"points\"\npoints = [{cluster.d_star = 2, cluster.drho_star = 0.9}]\n",
    )
    .unwrap();
    assert_eq!(s.keys, ["cluster.d_star", "cluster.drho_star"]);
    assert_eq!(s.points.len(), 1);
}

#[test]
fn invalid_point_is_reported_and_the_others_run() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(
        tmp.path(),
        "base = \"demo\"\n[axes]\ncluster.d_star = [-1.0, 1.5, 2.0]\n",
    );
    let dir = tmp.path().join("sw");
    let (m, r) = plan::plan(&sweep, &dir).unwrap();
    assert_eq!(r.invalid, 1);
    let bad = &m.points[0];
    assert!(!bad.valid);
    assert!(
        bad.error.as_deref().unwrap().contains("cluster.d_star"),
        "{:?}",
        bad.error
    );
    let st = Status::load(&Manifest::point_dir(&dir, bad)).unwrap();
    assert_eq!(st.state, "invalid");
    let runner = Runner {
        exe: fake_runner(tmp.path()),
        threads: Some(1),
    };
    let rep = pool(&dir, &runner, 2, false);
    assert_eq!(rep.invalid, vec![0]);
    assert_eq!(rep.done, vec![1, 2]);
    assert_eq!(runs_logged(&dir).len(), 2);
    let c = collect::collect(&dir).unwrap();
    assert_eq!(c.rows[0].status, "invalid");
    assert!(c.rows[0]
        .note
        .as_deref()
        .unwrap()
        .contains("cluster.d_star"));
    // The sbatch array leaves the invalid point out.
    let (_, idx) = slurm::write_sbatch(
        &dir,
        &slurm::SlurmOptions {
            exe: runner.exe.clone(),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(idx, vec![1, 2]);
}

#[test]
fn resume_skips_finished_points_and_reruns_failed_ones_on_request() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(tmp.path(), GRID_2X2);
    let dir = tmp.path().join("sw");
    let (m, _) = plan::plan(&sweep, &dir).unwrap();
    let runner = Runner {
        exe: fake_runner(tmp.path()),
        threads: None,
    };
    let failing = m.points[2].name.clone();
    std::fs::write(dir.join("fail-when"), &failing).unwrap();

    let r1 = pool(&dir, &runner, 2, false);
    assert_eq!(r1.done, vec![0, 1, 3]);
    assert_eq!(r1.failed, vec![2]);
    let st = Status::load(&Manifest::point_dir(&dir, &m.points[2])).unwrap();
    assert_eq!(st.state, "failed");
    assert!(
        st.error.as_deref().unwrap().contains("injected failure"),
        "{st:?}"
    );
    assert_eq!(st.exit_code, Some(3));
    assert_eq!(runs_logged(&dir).len(), 4);

    // Second call: nothing reruns (finished skipped, failed not rerun without the flag).
    let r2 = pool(&dir, &runner, 2, false);
    assert_eq!(r2.skipped_done, vec![0, 1, 3]);
    assert_eq!(r2.skipped_failed, vec![2]);
    assert!(r2.done.is_empty());
    assert_eq!(runs_logged(&dir).len(), 4);

    // The failed point alone is rerun on request.
    std::fs::remove_file(dir.join("fail-when")).unwrap();
    let r3 = pool(&dir, &runner, 2, true);
    assert_eq!(r3.done, vec![2]);
    assert_eq!(runs_logged(&dir)[4], failing);
    assert_eq!(runs_logged(&dir).len(), 5);
    assert_eq!(point_state(&dir, &m.points[2]), PointState::Done);
    let st = Status::load(&Manifest::point_dir(&dir, &m.points[2])).unwrap();
    assert_eq!((st.state.as_str(), st.attempts), ("done", 2));
}

#[test]
fn a_stop_kills_the_running_point_and_a_later_call_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(tmp.path(), GRID_2X2);
    let dir = tmp.path().join("sw");
    plan::plan(&sweep, &dir).unwrap();
    let runner = Runner {
        exe: fake_runner(tmp.path()),
        threads: None,
    };
    std::fs::write(dir.join("slow"), "").unwrap();
    let stop = AtomicBool::new(false);
    let rep = std::thread::scope(|s| {
        let h = s.spawn(|| pool_until(&dir, &runner, 1, false, &stop));
        while runs_logged(&dir).is_empty() {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        stop.store(true, Ordering::SeqCst);
        h.join().unwrap()
    });
    assert!(rep.done.is_empty(), "{rep:?}");
    assert_eq!(rep.interrupted, vec![0, 1, 2, 3], "{rep:?}");
    let m = Manifest::load(&dir).unwrap();
    assert_eq!(point_state(&dir, &m.points[0]), PointState::Interrupted);
    std::fs::remove_file(dir.join("slow")).unwrap();
    let r2 = pool(&dir, &runner, 2, false);
    assert_eq!(r2.done, vec![0, 1, 2, 3]);
}

/// The 2×2 grid in `root/sw` with the stand-in runner in `checkpointing` mode: the plan, the
/// runner and the first point's run folder.
fn checkpointing_sweep(root: &Path) -> (std::path::PathBuf, Manifest, Runner, std::path::PathBuf) {
    let sweep = sweep_file(root, GRID_2X2);
    let dir = root.join("sw");
    let (m, _) = plan::plan(&sweep, &dir).unwrap();
    let runner = Runner {
        exe: fake_runner(root),
        threads: None,
    };
    std::fs::write(dir.join("checkpointing"), "").unwrap();
    let run = dir.join("points").join(&m.points[0].name).join("run");
    (dir, m, runner, run)
}

/// A terminal's Ctrl-C and Slurm's SIGTERM reach the runs as well as the pool. The pool's own
/// stop request must then not count as a second signal, which would end a run that is still
/// writing its checkpoint (at the paper's scale that takes longer than the pool's 2 s grace).
#[test]
fn a_run_that_got_the_signal_itself_finishes_its_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, m, runner, run) = checkpointing_sweep(tmp.path());
    let stop = AtomicBool::new(false);
    let rep = std::thread::scope(|s| {
        let h = s.spawn(|| pool_until(&dir, &runner, 1, false, &stop));
        let pid = runner_pid(&run);
        // the signal reaches the run and the pool at once, like a process group's
        sigterm(&pid);
        stop.store(true, Ordering::SeqCst);
        h.join().unwrap()
    });
    assert!(
        run.join("checkpoint").exists(),
        "the run was ended before it wrote its checkpoint: {rep:?}"
    );
    assert_eq!(rep.interrupted, vec![0, 1, 2, 3], "{rep:?}");
    assert_eq!(point_state(&dir, &m.points[0]), PointState::Interrupted);
}

/// A run stopped by a signal sent to it alone (`kill PID`) exits 143 after its checkpoint: the
/// point is interrupted (resumed by the next call), not failed (skipped), and the pool goes on.
#[test]
fn a_run_signalled_alone_is_interrupted_not_failed_and_the_pool_goes_on() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, m, runner, run) = checkpointing_sweep(tmp.path());
    let rep = std::thread::scope(|s| {
        let h = s.spawn(|| pool(&dir, &runner, 1, false));
        let pid = runner_pid(&run);
        // the other points run normally
        std::fs::remove_file(dir.join("checkpointing")).unwrap();
        sigterm(&pid);
        h.join().unwrap()
    });
    assert!(run.join("checkpoint").exists());
    assert_eq!(rep.interrupted, vec![0], "{rep:?}");
    assert_eq!(rep.done, vec![1, 2, 3], "{rep:?}");
    assert_eq!(point_state(&dir, &m.points[0]), PointState::Interrupted);
    // the next call resumes it (without --rerun-failed)
    let r2 = pool(&dir, &runner, 1, false);
    assert_eq!(r2.done, vec![0], "{r2:?}");
}

#[test]
fn collect_tolerates_missing_and_partial_outputs_and_says_which() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(
        tmp.path(),
        "base = \"demo\"\n[axes]\ncluster.d_star = [1.5, 2.0, 2.5]\ncluster.drho_star = [0.5, 1.25, 1.5, 2.0]\n",
    );
    let dir = tmp.path().join("sw");
    let (m, _) = plan::plan(&sweep, &dir).unwrap();
    let runner = Runner {
        exe: fake_runner(tmp.path()),
        threads: None,
    };
    assert_eq!(pool(&dir, &runner, 2, false).done.len(), 12);
    let pd = |i: usize| Manifest::point_dir(&dir, &m.points[i]);
    // 0: summary removed, run folder left (killed run); 1: damaged summary; 2: summary without
    // regime; 3: never run.
    std::fs::remove_file(pd(0).join("run/summary.json")).unwrap();
    std::fs::remove_file(pd(0).join("status.json")).unwrap();
    std::fs::write(pd(1).join("run/summary.json"), "{\"regime\": ").unwrap();
    std::fs::write(
        pd(2).join("run/summary.json"),
        "{\"d_star\": 1.5, \"drho_star\": 1.5}",
    )
    .unwrap();
    std::fs::remove_dir_all(pd(3).join("run")).unwrap();
    std::fs::remove_file(pd(3).join("status.json")).unwrap();

    let c = collect::collect(&dir).unwrap();
    let st: Vec<&str> = c.rows.iter().map(|r| r.status.as_str()).collect();
    assert_eq!(&st[..4], ["partial", "partial", "partial", "pending"]);
    assert!(st[4..].iter().all(|s| *s == "done"), "{st:?}");
    assert!(c.rows[0]
        .note
        .as_deref()
        .unwrap()
        .contains("without summary.json"));
    assert!(c.rows[1].note.as_deref().unwrap().contains("unreadable"));
    assert!(c.rows[2].note.as_deref().unwrap().contains("regime"));
    assert!(c.rows[3].note.as_deref().unwrap().contains("not run"));
    let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 13);
    assert!(csv.lines().next().unwrap().contains(
        "status,regime,confidence,analytic_regime,u_c_star_sim,u_c_star_model,u_c_star_line,centroid_rise_w_c,u_c_over_u_mf_c,wall_seconds"
    ));
    assert!(csv.contains(",partial,"));
    // Map drawn; agreement counts the 8 finished runs.
    assert_eq!(c.maps, vec![dir.join("regime_map.png")]);
    assert!(std::fs::metadata(dir.join("regime_map.png")).unwrap().len() > 1000);
    let total: usize = c.agreement.values().flat_map(|m| m.values()).sum();
    assert_eq!(total, 8);
    let table = collect::agreement_table(&c.agreement);
    assert!(table.contains("rising_bubble"), "{table}");
    // Cone band: stagnant cones (d* > 1, 1 ≤ Δρ* ≤ 1.5) at d* = 2 and 2.5, upper bound 1.5.
    assert_eq!(c.cone_band, vec![(2.0, 1.5), (2.5, 1.5)]);
    // ... written for `granbub map --cone`, which reads it back as the same band.
    let text = std::fs::read_to_string(dir.join(collect::CONE_BAND_CSV)).unwrap();
    let band = granbub_plot::parse_cone_csv(&text).unwrap();
    assert!((band.upper(2.25).unwrap() - 1.5).abs() < 1e-12, "{text}");
}

#[test]
fn collect_with_counts_another_sweeps_points_in_the_map_table_and_cone_band() {
    let tmp = tempfile::tempdir().unwrap();
    let plan_run = |sub: &str, axes: &str| {
        let root = tmp.path().join(sub);
        std::fs::create_dir_all(&root).unwrap();
        let sweep = sweep_file(&root, &format!("base = \"demo\"\n[axes]\n{axes}"));
        let dir = root.join("sw");
        plan::plan(&sweep, &dir).unwrap();
        let runner = Runner {
            exe: fake_runner(&root),
            threads: None,
        };
        assert_eq!(pool(&dir, &runner, 1, false).done.len(), 2);
        dir
    };
    // its own two points (both rise) and another folder's two (stagnant cones at d* = 2, 2.5)
    let own = plan_run(
        "a",
        "cluster.d_star = [1.5]\ncluster.drho_star = [0.5, 0.75]\n",
    );
    let other = plan_run(
        "b",
        "cluster.d_star = [2.0, 2.5]\ncluster.drho_star = [1.5]\n",
    );
    let alone = collect::collect(&own).unwrap();
    assert_eq!(alone.rows.len(), 2);
    assert!(alone.cone_band.is_empty());
    let c = collect::collect_with(&own, std::slice::from_ref(&other)).unwrap();
    assert_eq!(c.rows.len(), 4);
    assert_eq!(
        c.rows.iter().map(|r| r.index).collect::<Vec<_>>(),
        [0, 1, 2, 3]
    );
    assert!(
        c.rows[2].name.starts_with("sw/d_star=2"),
        "{}",
        c.rows[2].name
    );
    // the note names the folder as the row names do, not by its path on this machine
    let note = c.rows[2].note.as_deref().unwrap();
    assert!(
        note.starts_with("from sw") && !note.contains(&other.display().to_string()),
        "{note}"
    );
    assert!(c.rows.iter().all(|r| r.status == "done"));
    let total: usize = c.agreement.values().flat_map(|m| m.values()).sum();
    assert_eq!(total, 4);
    assert_eq!(c.cone_band, vec![(2.0, 1.5), (2.5, 1.5)]);
    let csv = std::fs::read_to_string(own.join(collect::RESULTS_CSV)).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    assert!(own.join(collect::CONE_BAND_CSV).is_file());
    // the other folder is only read
    assert!(!other.join(collect::RESULTS_CSV).exists());
    assert!(!other.join("regime_map.png").exists());
}

#[test]
fn sbatch_script_passes_bash_n_with_array_range_and_logs() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(tmp.path(), GRID_2X2);
    let dir = tmp.path().join("sw");
    let (m, _) = plan::plan(&sweep, &dir).unwrap();
    let exe = fake_runner(tmp.path());
    let o = slurm::SlurmOptions {
        partition: Some("debug".into()),
        time: Some("00:10:00".into()),
        cpus_per_task: Some(1),
        throttle: Some(2),
        only_failed: false,
        exe: exe.clone(),
    };
    let (path, idx) = slurm::write_sbatch(&dir, &o).unwrap();
    assert_eq!(idx, vec![0, 1, 2, 3]);
    let s = std::fs::read_to_string(&path).unwrap();
    let abs = std::fs::canonicalize(&dir).unwrap();
    assert!(s.starts_with("#!/bin/bash\n"));
    assert!(s.contains("#SBATCH --array=0-3%2\n"), "{s}");
    assert!(s.contains(&format!(
        "#SBATCH --output={}/logs/%A_%a.out\n",
        abs.display()
    )));
    assert!(s.contains("#SBATCH --partition=debug\n#SBATCH --time=00:10:00\n"));
    assert!(s.contains("sweep run-one"));
    assert!(s.contains("--index \"$SLURM_ARRAY_TASK_ID\""));
    assert!(s.contains(&std::fs::canonicalize(&exe).unwrap().display().to_string()));
    assert!(abs.join("logs").is_dir());
    let ok = std::process::Command::new("bash")
        .arg("-n")
        .arg(&path)
        .status()
        .unwrap();
    assert!(ok.success());

    // --only-failed: just the failed indices.
    let runner = Runner { exe, threads: None };
    std::fs::write(dir.join("fail-when"), &m.points[2].name).unwrap();
    pool(&dir, &runner, 1, false);
    let (path, idx) = slurm::write_sbatch(
        &dir,
        &slurm::SlurmOptions {
            only_failed: true,
            ..o.clone()
        },
    )
    .unwrap();
    assert_eq!(idx, vec![2]);
    let s = std::fs::read_to_string(&path).unwrap();
    assert!(s.contains("#SBATCH --array=2%2\n"), "{s}");
    assert_eq!(slurm::compress(&[0, 1, 2, 5, 7, 8]), "0-2,5,7-8");
    // Nothing failed: --only-failed refuses.
    std::fs::remove_file(dir.join("fail-when")).unwrap();
    pool(&dir, &runner, 1, true);
    assert!(slurm::write_sbatch(
        &dir,
        &slurm::SlurmOptions {
            only_failed: true,
            ..o
        }
    )
    .is_err());
}

/// A grid of two points over d* at the end time `t`.
fn two_points_ending_at(t: f64) -> String {
    format!(
        r#"
base = "demo"
[set]
time.end_time = {t:?}
[axes]
cluster.d_star = [0.5, 1.5]
"#
    )
}

#[test]
fn a_longer_end_time_continues_a_finished_run_and_a_decided_one_stays_finished() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(tmp.path(), &two_points_ending_at(0.1));
    let dir = tmp.path().join("sw");
    let (m, _) = plan::plan(&sweep, &dir).unwrap();
    let runner = Runner {
        exe: extending_runner(tmp.path()),
        threads: None,
    };
    // the second point stops as decided
    std::fs::write(dir.join("decided"), &m.points[1].name).unwrap();
    assert_eq!(pool(&dir, &runner, 1, false).done, vec![0, 1]);
    let (a, b) = (&m.points[0].name, &m.points[1].name);
    assert_eq!(
        runs_logged(&dir),
        vec![format!("run {a} 0.1"), format!("run {b} 0.1")]
    );

    // Twice the end time: both runs are kept; the one that ran to its end continues from its
    // checkpoint, the decided one is finished.
    sweep_file(tmp.path(), &two_points_ending_at(0.2));
    let (m2, r) = plan::plan(&sweep, &dir).unwrap();
    assert!(r.stale.is_empty(), "{r:?}");
    assert_eq!(r.end_time_changed, vec![a.clone(), b.clone()]);
    assert_eq!(point_state(&dir, &m2.points[0]), PointState::Interrupted);
    assert_eq!(point_state(&dir, &m2.points[1]), PointState::Done);
    let table = collect::collect(&dir).unwrap();
    assert_eq!(table.rows[0].status, "interrupted");
    assert!(
        table.rows[0]
            .note
            .as_deref()
            .unwrap()
            .contains("continued to the planned 0.2 s"),
        "{:?}",
        table.rows[0].note
    );
    assert_eq!(table.rows[1].status, "done");
    let rep = pool(&dir, &runner, 1, false);
    assert_eq!((rep.done, rep.skipped_done), (vec![0], vec![1]));
    assert_eq!(runs_logged(&dir)[2], format!("resume {a} 0.2"));
    assert_eq!(point_state(&dir, &m2.points[0]), PointState::Done);

    // A shorter end time than the run went: finished, nothing runs.
    sweep_file(tmp.path(), &two_points_ending_at(0.15));
    plan::plan(&sweep, &dir).unwrap();
    let rep = pool(&dir, &runner, 1, false);
    assert_eq!(rep.skipped_done, vec![0, 1], "{rep:?}");
    assert_eq!(runs_logged(&dir).len(), 3);

    // A run without a checkpoint is never deleted to be run longer.
    let run0 = Manifest::point_dir(&dir, &m2.points[0]).join("run");
    std::fs::remove_dir_all(run0.join("checkpoints")).unwrap();
    sweep_file(tmp.path(), &two_points_ending_at(0.3));
    plan::plan(&sweep, &dir).unwrap();
    let rep = pool(&dir, &runner, 1, true);
    assert_eq!(rep.failed, vec![0], "{rep:?}");
    assert!(run0.join("summary.json").exists());
    assert_eq!(runs_logged(&dir).len(), 3);
}

/// Two explicit points with their own end times (as `granbub reproduce fig5` plans them).
fn points_with_end_times(t0: f64, t1: f64) -> String {
    format!(
        r#"
base = "demo"
mode = "points"
points = [
  {{ "cluster.d_star" = 1.5, "time.end_time" = {t0:?} }},
  {{ "cluster.d_star" = 0.5, "time.end_time" = {t1:?} }},
]
"#
    )
}

#[test]
fn a_swept_end_time_renames_the_point_and_its_run_moves_with_it() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = sweep_file(tmp.path(), &points_with_end_times(0.1, 0.1));
    let dir = tmp.path().join("sw");
    let (m, _) = plan::plan(&sweep, &dir).unwrap();
    let runner = Runner {
        exe: extending_runner(tmp.path()),
        threads: None,
    };
    assert_eq!(pool(&dir, &runner, 1, false).done, vec![0, 1]);
    let old = m.points[0].name.clone();
    assert_eq!(old, "d_star=1.5__end_time=0.1");

    // While a process runs the point (a sweep holds the point's lock, `granbub resume` the
    // run's), the rename is refused.
    sweep_file(tmp.path(), &points_with_end_times(0.25, 0.1));
    for held in ["", "run"] {
        let held = granbub_sim::lock::lock_dir(&dir.join("points").join(&old).join(held)).unwrap();
        let e = plan::plan(&sweep, &dir).unwrap_err();
        assert!(e.0.contains("running now"), "{}", e.0);
        drop(held);
    }

    let (m2, r) = plan::plan(&sweep, &dir).unwrap();
    let new = m2.points[0].name.clone();
    assert_eq!(new, "d_star=1.5__end_time=0.25");
    assert_eq!(r.renamed, vec![(old.clone(), new.clone())]);
    assert!(r.stale.is_empty(), "{r:?}");
    assert!(!dir.join("points").join(&old).exists());
    assert!(dir
        .join("points")
        .join(&new)
        .join("run/summary.json")
        .exists());
    let rep = pool(&dir, &runner, 1, false);
    assert_eq!((rep.done, rep.skipped_done), (vec![0], vec![1]));
    assert_eq!(
        runs_logged(&dir).last().unwrap(),
        &format!("resume {new} 0.25")
    );

    // A change beyond the end time is another point: the old one with its run is not adopted.
    let other = r#"
base = "demo"
mode = "points"
points = [
  { "cluster.d_star" = 1.25, "time.end_time" = 0.25 },
  { "cluster.d_star" = 0.5, "time.end_time" = 0.1 },
]
"#;
    sweep_file(tmp.path(), other);
    let e = plan::plan(&sweep, &dir).unwrap_err();
    assert!(e.0.contains("would leave the manifest"), "{}", e.0);
}
