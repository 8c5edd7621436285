//! The classifier and the decided stop on the metric histories of real runs of the engine
//! (`tests/fixtures/runs/*`: case.toml, cluster.csv and summary.json of full runs made with
//! `granbub run`, see that folder's README): the demo's rising bubble and a sinking droplet at the
//! demo scale. Ties the rules to what the engine produces, not only to constructed shapes.

use granbub_model::Regime;
use granbub_sim::analysis::from_csv;
use granbub_sim::case::Case;
use granbub_sim::classifier::{classify, decided, decision, StopReason};
use granbub_sim::output::measure;
use std::path::PathBuf;

struct RealRun {
    case: Case,
    frames: Vec<granbub_sim::analysis::FrameMetrics>,
    summary: serde_json::Value,
}

fn load(name: &str) -> RealRun {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/runs")
        .join(name);
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    RealRun {
        case: Case::from_toml_str(&read("case.toml"), &[]).unwrap(),
        frames: from_csv(&read("cluster.csv")).unwrap(),
        summary: serde_json::from_str(&read("summary.json")).unwrap(),
    }
}

fn stop_of(s: &serde_json::Value) -> StopReason {
    match s["stop_reason"].as_str().unwrap() {
        "reached_surface" => StopReason::ReachedSurface,
        "reached_bottom" => StopReason::ReachedBottom,
        "decided" => StopReason::Decided,
        _ => StopReason::EndTime,
    }
}

/// The time at which the decided stop would have ended the run, and its regime.
fn first_decided(r: &RealRun) -> Option<(f64, Regime)> {
    let mut verdicts = Vec::new();
    for k in 1..=r.frames.len() {
        verdicts.push(decision(&r.frames[..k], r.case.cluster.width));
        if let Some(g) = decided(
            &verdicts,
            r.case.stop.decided_after,
            r.case.stop.decided_hold,
            (r.case.d_star(), r.case.drho_star()),
        ) {
            return Some((r.frames[k - 1].time, g));
        }
    }
    None
}

fn check(name: &str, want: Regime) {
    let r = load(name);
    let v = classify(&r.frames, r.case.cluster.width, stop_of(&r.summary));
    assert_eq!(v.regime, Some(want), "{name}: {v:?}");
    // The summary written by the run says the same (the run used these rules).
    assert_eq!(r.summary["regime"].as_str(), Some(want.name()), "{name}");
    // The measurements recomputed from cluster.csv are the run's own, over the window the run
    // recorded (these runs predate the one window of every run, 0.05-0.25 s).
    let mut case = r.case.clone();
    let w = &r.summary["gas_window"];
    case.output.gas_window_start = w[0].as_f64();
    case.output.gas_window_end = w[1].as_f64();
    let m = measure(&r.frames, &case);
    for (k, x) in [
        ("u_c_star_line", m.u_c_star_line),
        ("eps_cluster", m.eps_cluster),
        ("eps_bulk", m.eps_bulk),
    ] {
        let s = r.summary[k].as_f64().unwrap();
        let x = x.unwrap();
        // cluster.csv stores 7 significant digits
        assert!((x - s).abs() < 1e-5 * s.abs(), "{name}: {k} {x} vs {s}");
        if k != "u_c_star_line" {
            assert!(x > 0.3 && x < 0.6, "{name}: {k} = {x}");
        }
    }
    // The decided stop would have ended the run earlier with the same regime.
    let (t, g) = first_decided(&r).unwrap_or_else(|| panic!("{name}: never decided"));
    assert_eq!(g, want, "{name}");
    let end = r.frames.last().unwrap().time;
    assert!(t < end, "{name}: decided at {t} of {end}");
    eprintln!("{name}: {} at t = {t:.2} s of {end:.2} s", want.name());
}

#[test]
fn demo_rising_bubble() {
    check("demo_rising_bubble", Regime::RisingBubble);
}

#[test]
fn demo_sinking_droplet() {
    check("demo_sinking_droplet", Regime::SinkingDroplet);
}

/// Every exported run under docs/reproduction, re-read with the current rules, gives the
/// verdict that docs/reproduction/verdicts.md publishes (a rule change must re-publish it).
#[test]
fn shipped_verdicts_are_the_table() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/reproduction");
    let rows = granbub_sim::output::reread_exports(std::path::Path::new(root));
    assert!(rows.len() >= 14, "{} exported runs found", rows.len());
    let doc = std::fs::read_to_string(format!("{root}/verdicts.md")).unwrap();
    let table = granbub_sim::output::reread_table(&rows);
    assert!(
        doc.contains(&table),
        "docs/reproduction/verdicts.md does not hold the current verdicts:\n{table}"
    );
}
