//! A short real run (a few thousand particles, gas coupled) end to end: every output exists and
//! parses, cluster.csv is monotone in time, summary.json has the keys; a second preparation hits
//! the bulk-bed cache; the out folder is refused without --force.

use granbub_sim::analysis::from_csv;
use granbub_sim::case::Case;
use granbub_sim::output::{analyze_dir, read_snapshot};
use granbub_sim::run::{run_case, RunOptions};

fn small_case() -> Case {
    let sets: Vec<String> = [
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
        "output.vtk_interval=0.02",
        "output.strip_interval=0.02",
        "stop.min_time=1.0",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    Case::builtin_with("demo", &sets).unwrap()
}

#[test]
fn short_coupled_run_writes_every_output() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let cache = tmp.path().join("cache");
    let case = small_case();
    let d = case.derived();
    assert!(d.particles > 2000 && d.particles < 8000, "{}", d.particles);
    let t0 = std::time::Instant::now();
    let mut log = |m: &str| eprintln!("[{:7.2} s] {m}", t0.elapsed().as_secs_f64());
    let mut prog = |_: &granbub_sim::run::Progress| {};
    let mut opts = RunOptions {
        out: out.clone(),
        cache_dir: cache.clone(),
        threads: Some(2),
        force: false,
        log: &mut log,
        progress: &mut prog,
        stop: None,
        after_interval: None,
    };
    let s = run_case(&case, &mut opts).unwrap();
    assert!(!s.prepare.cache_hit);
    assert!(s.prepare.overlap_criterion_met, "{:?}", s.prepare);
    assert!(s.particles_cluster > 10, "{:?}", s.prepare);
    assert!(s.gas);
    assert!(
        (s.simulated_time - 0.04).abs() < 1e-3,
        "{}",
        s.simulated_time
    );
    // the step profile: every DEM step of the segment, the parts within the time loop, the
    // force pass the largest part of a coupled step, each coupling task timed
    let p = s.step_profile;
    assert_eq!(p.steps, s.steps, "{p:?}");
    assert_eq!(p.threads, 2);
    let parts: f64 = p.parts().iter().map(|x| x.1).sum();
    assert!(
        (parts - p.time_loop).abs() < 1e-9 * p.time_loop.max(1.0),
        "{p:?}"
    );
    assert!(p.other >= 0.0 && p.other < 0.2 * p.time_loop, "{p:?}");
    assert!(p.parts().iter().all(|x| x.1 >= 0.0), "{p:?}");
    assert!(
        p.parts().iter().all(|x| x.1 <= p.force_pass),
        "the force pass is the largest part: {p:?}"
    );
    for x in [
        p.neighbour_build,
        p.exchange,
        p.void_fraction,
        p.gas_solve,
        p.particle_update,
    ] {
        assert!(x > 0.0, "{p:?}");
    }

    // case.toml: the resolved case, parses back to the same case.
    let text = std::fs::read_to_string(out.join("case.toml")).unwrap();
    assert_eq!(Case::from_toml_str(&text, &[]).unwrap(), case);
    // cluster.csv: parses, monotone in time, one row per metrics interval.
    let frames = from_csv(&std::fs::read_to_string(out.join("cluster.csv")).unwrap()).unwrap();
    assert!(frames.len() >= 8, "{}", frames.len());
    assert!(frames.windows(2).all(|w| w[1].time > w[0].time));
    assert!(frames
        .iter()
        .all(|f| f.coherence > 0.0 && f.coherence <= 1.0));
    assert!(frames
        .iter()
        .all(|f| f.bed_surface > 0.015 && f.bed_surface < 0.03));
    // summary.json has the keys.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for k in [
        "regime",
        "d_star",
        "drho_star",
        "w_star",
        "u_c_star_sim",
        "u_c_star_model",
        "analytic_regime",
        "gas",
    ] {
        assert!(v.get(k).is_some(), "summary.json lacks {k}: {v}");
    }
    assert!(v["u_c_star_sim"].as_f64().unwrap() > 0.0, "{v}");
    // The measurements of sections 3 and 5, physical on a real packed, aerated bed.
    for k in [
        "u_c_star_line",
        "eps_cluster",
        "eps_bulk",
        "u_c_star_model_measured_eps",
        "drho_nb_at_u_c_line",
        "u_c_over_u_mf_c",
        "rise_speed",
        "rise_speed_w_c_per_s",
        "observables",
        "gas_window",
        "u_over_umf_ergun",
        "u_over_umf_drag",
    ] {
        assert!(!v[k].is_null(), "summary.json lacks {k}: {v}");
    }
    for k in ["eps_cluster", "eps_bulk"] {
        let e = v[k].as_f64().unwrap();
        assert!(e > 0.3 && e < 0.6, "{k} = {e}");
    }
    let line = v["u_c_star_line"].as_f64().unwrap();
    assert!(line > 0.5 && line < 2.0, "{line}");
    // Δρ*_NB at the measured gas shift: the model's formula (App. B) with that U_c*
    let nb = v["drho_nb_at_u_c_line"].as_f64().unwrap();
    let inputs = case.model_inputs().unwrap();
    assert_eq!(inputs, granbub_model::ModelInputs::paper());
    assert_eq!(nb, inputs.delta_rho_nb_at_u_c(case.d_star(), line).unwrap());
    // more gas than the model's (U_c* above the model's) supports a denser cluster, less a lighter
    let model_nb = inputs.delta_rho_nb(case.d_star(), case.w_star()).unwrap();
    let model_uc = v["u_c_star_model"].as_f64().unwrap();
    assert_eq!(
        nb > model_nb,
        line > model_uc,
        "{nb} {model_nb} {line} {model_uc}"
    );
    // the cluster's fluidization number under the run's drag law at its measured ε_c
    let fl = v["u_c_over_u_mf_c"].as_f64().unwrap();
    let eps_c = v["eps_cluster"].as_f64().unwrap();
    assert_eq!(
        Some(fl),
        granbub_sim::output::cluster_fluidization_number(&case, Some(line), Some(eps_c))
    );
    assert!(fl > 0.2 && fl < 5.0, "{fl}");
    assert!(frames[1..].iter().all(|f| f.rise_speed.is_finite()));
    assert!(frames
        .iter()
        .all(|f| f.lead_width > 0.0 && f.eps_cluster > 0.3));
    assert!((v["d_star"].as_f64().unwrap() - 1.5).abs() < 1e-9);
    // VTK series and strip snapshots.
    let pvd = std::fs::read_to_string(out.join("vtk/series.pvd")).unwrap();
    assert!(
        pvd.contains("particles_000000.vtu") && pvd.contains("gas_000000.vti"),
        "{pvd}"
    );
    assert!(out.join("vtk/particles_000002.vtu").exists());
    let snap = read_snapshot(&out.join("strip/strip_000.bin")).unwrap();
    assert!(snap.particles.iter().any(|p| p.3 == 1));
    assert!(out.join("gas_profile.csv").exists());
    assert!(out.join("gas_map.csv").exists());
    // analyze re-reads the folder.
    let a = analyze_dir(&out).unwrap();
    assert_eq!(a.frames, frames.len());
    assert_eq!(a.verdict.name(), v["regime"].as_str().unwrap());
    // figures
    let figs = granbub_sim::render::render_dir(&out).unwrap();
    assert!(figs.len() >= 5, "{figs:?}");
    for name in ["u_star_profile.png", "gas_map.png", "gas_parts.png"] {
        assert!(figs.contains(&out.join(name)), "{name} not drawn: {figs:?}");
    }
    for f in &figs {
        let b = std::fs::read(f).unwrap();
        assert_eq!(&b[..4], b"\x89PNG", "{}", f.display());
    }
    // the checkpoints measured again: the last one is the run's end, its cluster-cell U* and ε
    // those of the run's last frame (the same state, the same measurement), the leading part's
    // cells a subset of the cluster's
    let (cf, warnings) = granbub_sim::replay::checkpoint_frames(&out).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let last = cf.last().unwrap();
    assert!(
        (last.time - s.simulated_time).abs() < 1e-9,
        "{} {}",
        last.time,
        s.simulated_time
    );
    let lf = frames.last().unwrap();
    // (cluster.csv holds 7 significant digits)
    assert!(
        (last.u_c_star - lf.u_c_star).abs() < 1e-6,
        "{} {}",
        last.u_c_star,
        lf.u_c_star
    );
    assert!((last.eps_cluster - lf.eps_cluster).abs() < 1e-6);
    assert!(
        last.u_lead_star.is_finite() && last.eps_lead > 0.2 && last.eps_lead < 1.0,
        "{last:?}"
    );
    // gas_parts.csv holds the leading part and the bulk beneath per frame: a row per frame of
    // cluster.csv, the last one the last checkpoint's measurement
    let parts = std::fs::read_to_string(out.join("gas_parts.csv")).unwrap();
    let rows: Vec<Vec<f64>> = parts
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(parts.starts_with(
        "time,u_star_lead,eps_lead,u_over_umf_lead,u_star_below,eps_below,u_over_umf_below\n"
    ));
    assert_eq!(rows.len(), frames.len());
    for (r, f) in rows.iter().zip(&frames) {
        assert!((r[0] - f.time).abs() < 1e-9 * f.time.max(1.0), "{r:?}");
    }
    let lr = rows.last().unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs().max(1e-12);
    assert!(
        close(lr[1], last.u_lead_star) && close(lr[2], last.eps_lead),
        "{lr:?} {last:?}"
    );
    assert!(
        close(lr[3], last.fluidization_lead.unwrap()),
        "{lr:?} {last:?}"
    );
    match last.fluidization_below {
        Some(fb) => assert!(
            close(lr[4], last.u_below_star) && close(lr[6], fb),
            "{lr:?} {last:?}"
        ),
        None => assert!(lr[6].is_nan(), "{lr:?}"),
    }
    let fl = last.fluidization_lead.unwrap();
    let fc = last.fluidization_cluster.unwrap();
    assert!(
        fl > 0.0 && fc > 0.0 && (fl / fc - 1.0).abs() < 2.0,
        "{last:?}"
    );
    // bench threads continues the final checkpoint on 1 and 2 threads and writes nothing
    let listing = |d: &std::path::Path| {
        let mut v: Vec<_> = walkdir(d);
        v.sort();
        v
    };
    let before = listing(&out);
    let r = granbub_sim::scaling::measure(&out, 2, 1, &mut |m: &str| eprintln!("{m}")).unwrap();
    assert_eq!(
        listing(&out),
        before,
        "bench threads wrote to the run folder"
    );
    assert_eq!(r.particles, s.particles);
    assert_eq!(r.measured.len(), 2);
    assert_eq!([r.measured[0].threads, r.measured[1].threads], [1, 2]);
    assert!(r
        .measured
        .iter()
        .all(|m| m.steps == r.steps_per_turn && m.steps > 0));
    assert!(r.blocks >= 1 && r.block_rows >= 512, "{r:?}");
    assert!(r.block_work_min_mean_max[0] <= r.block_work_min_mean_max[2]);
    assert!(
        (r.estimate[0].step - 1.0).abs() < 1e-9 && (r.estimate[0].force_pass - 1.0).abs() < 1e-12
    );
    assert!(r
        .estimate
        .windows(2)
        .all(|w| w[1].force_pass >= w[0].force_pass - 1e-12));
    assert!(r
        .estimate
        .iter()
        .all(|e| e.force_pass <= r.blocks as f64 + 1e-9));

    // The folder holds a run: refused without force.
    let mut opts = RunOptions {
        out: out.clone(),
        cache_dir: cache.clone(),
        threads: Some(2),
        force: false,
        log: &mut log,
        progress: &mut prog,
        stop: None,
        after_interval: None,
    };
    let e = run_case(&case, &mut opts).unwrap_err().to_string();
    assert!(e.contains("holds another run"), "{e}");
    // A different cluster on the same bulk bed hits the cache.
    let case2 = Case::from_toml_str(&case.to_toml(), &["cluster.drho_star=1.5".into()]).unwrap();
    let (_, rep) = granbub_sim::prepare::prepare(&case2, &cache, Some(2), &mut log).unwrap();
    assert!(rep.cache_hit);
    assert_eq!(rep.cache_key, s.prepare.cache_key);
}

/// The NaN guard: a NaN injected into one particle's velocity after the third coupling interval
/// stops the run with a blow-up naming the quantity, the particle id, the time and step, and
/// the last good checkpoint (t = 0) is kept; cluster.csv holds the frames up to the stop.
#[test]
fn a_nan_stops_the_run_with_a_blow_up_and_keeps_the_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let case =
        Case::from_toml_str(&small_case().to_toml(), &["time.end_time=0.01".into()]).unwrap();
    let mut log = |_: &str| {};
    let mut prog = |_: &granbub_sim::run::Progress| {};
    let mut calls = 0;
    let mut inject = |d: &mut granbub_dem::system::DemSystem| {
        calls += 1;
        if calls == 3 {
            let i = d.particles.len() / 2;
            d.particles.velocity[i][1] = f64::NAN;
        }
    };
    let mut opts = RunOptions {
        out: out.clone(),
        cache_dir: tmp.path().join("cache"),
        threads: Some(2),
        force: false,
        log: &mut log,
        progress: &mut prog,
        stop: None,
        after_interval: Some(&mut inject),
    };
    let e = run_case(&case, &mut opts).unwrap_err();
    let msg = e.to_string();
    match &e {
        granbub_sim::run::SimError::BlowUp { checkpoint, .. } => {
            let p = checkpoint.as_ref().expect("the t = 0 checkpoint");
            assert!(p.exists(), "{}", p.display());
        }
        other => panic!("not a blow-up: {other}"),
    }
    for want in [
        "non-finite velocity",
        "particle id",
        "t = ",
        "DEM step 90",
        "last good checkpoint",
    ] {
        assert!(msg.contains(want), "`{want}` missing: {msg}");
    }
    assert!(!out.join("summary.json").exists());
    assert!(out.join("cluster.csv").exists());
}

/// Every file under `d` with its size, relative to `d`.
fn walkdir(d: &std::path::Path) -> Vec<(String, u64)> {
    let mut out = Vec::new();
    let mut stack = vec![d.to_path_buf()];
    while let Some(p) = stack.pop() {
        for e in std::fs::read_dir(&p).unwrap() {
            let e = e.unwrap();
            let m = e.metadata().unwrap();
            if m.is_dir() {
                stack.push(e.path());
            } else {
                let rel = e.path().strip_prefix(d).unwrap().display().to_string();
                out.push((rel, m.len()));
            }
        }
    }
    out
}
