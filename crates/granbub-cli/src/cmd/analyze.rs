//! `granbub analyze DIR [--json]`: re-reads a run folder (case.toml, cluster.csv), classifies the
//! cluster's history into a regime (thresholds: `granbub_sim::classifier`) and prints it; it
//! writes nothing (the run's summary.json stays as the run wrote it) and refuses files that
//! disagree with each other. A run that has not finished (running, or stopped with a
//! checkpoint) is classified from the frames of its newest checkpoint of the same case, as if it
//! ended now.

use crate::error::{CliError, CliResult};
use clap::Args;
use granbub_sim::output::RunAnalysis;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// Run folder.
    dir: PathBuf,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Measure the gas around the cluster again at each checkpoint of the run (its complete
    /// state): per checkpoint the extent and lead width, U* and ε of the cluster cells and of
    /// the cells of its leading part (the highest 20 % of its particles), and the fluidization
    /// numbers u/U_mf,c of both under the case's drag law (the paper's mechanism of the finger),
    /// and U*, ε and U/U_mf of the bulk beneath the cluster (that of the stagnant cone).
    /// Reads the checkpoints only; writes nothing.
    #[arg(long)]
    checkpoints: bool,
}

pub fn run(mut a: AnalyzeArgs) -> CliResult {
    // a sweep or reproduce point (POINT/case.toml, POINT/run/): its run folder is meant
    let run = a.dir.join(granbub_sweep::exec::RUN_DIR);
    if !a.dir.join(granbub_sim::output::SUMMARY_JSON).exists()
        && granbub_sim::restart::newest(&a.dir).is_none()
        && (run.join("case.toml").exists() || run.join(granbub_sim::output::SUMMARY_JSON).exists())
    {
        eprintln!(
            "{}: a sweep point; analysing its run folder {}",
            a.dir.display(),
            run.display()
        );
        a.dir = run;
    }
    if !a.dir.join("case.toml").exists() {
        return Err(CliError::usage(format!(
            "DIR {}: not a run folder (no case.toml)",
            a.dir.display()
        )));
    }
    if a.checkpoints {
        return checkpoints(&a);
    }
    // a run without a summary.json (not finished, or the file damaged) is looked at so far from
    // its checkpoint
    let sp = a.dir.join(granbub_sim::output::SUMMARY_JSON);
    if granbub_sim::restart::newest(&a.dir).is_some() && !finished(&a.dir) {
        return so_far(&a);
    }
    let text = std::fs::read_to_string(&sp).map_err(|e| {
        CliError::usage(if granbub_sim::restart::newest(&a.dir).is_none() {
            format!(
                "{}: {e} (the run has no checkpoint yet: it is preparing its bed, or it stopped before its first checkpoint; wait for it, or start it again with `granbub run`)",
                sp.display()
            )
        } else {
            format!(
                "{}: {e} (the run has not finished: `granbub resume {}` completes it and writes it)",
                sp.display(),
                a.dir.display()
            )
        })
    })?;
    if let Err(e) = serde_json::from_str::<serde_json::Map<String, serde_json::Value>>(&text) {
        return Err(CliError::usage(format!(
            "{}: damaged ({e}); rerun the case (`granbub run --force`) to write it again",
            sp.display()
        )));
    }
    let r = granbub_sim::output::analyze_dir(&a.dir).map_err(CliError::usage)?;
    print(&r, a.json, None)
}

/// `analyze --checkpoints`: the table of the checkpoints' frames.
fn checkpoints(a: &AnalyzeArgs) -> CliResult {
    use granbub_sim::error::SimError;
    let (frames, warnings) =
        granbub_sim::replay::checkpoint_frames(&a.dir).map_err(|e| match e {
            SimError::Input(m) => CliError::usage(m),
            e => CliError::failure(e.to_string()),
        })?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&frames).map_err(|e| CliError::failure(e.to_string()))?
        );
        return Ok(());
    }
    let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
    println!("t [s]   centroid [mm]  extent/W_c  lead/W_c  U*_c   eps_c  u_c/U_mf,c  U*_lead  eps_lead  u_lead/U_mf,c  U*_below  eps_below  U_below/U_mf,b");
    for f in &frames {
        println!(
            "{:6.3}  {:13.1}  {:10.2}  {:8.2}  {:5.3}  {:5.3}  {:>10}  {:7.3}  {:8.3}  {:>13}  {:8.3}  {:9.3}  {:>14}",
            f.time,
            1e3 * f.centroid_y,
            f.extent_over_w_c,
            f.lead_width_over_w_c,
            f.u_c_star,
            f.eps_cluster,
            opt(f.fluidization_cluster),
            f.u_lead_star,
            f.eps_lead,
            opt(f.fluidization_lead),
            f.u_below_star,
            f.eps_below,
            opt(f.fluidization_below)
        );
    }
    Ok(())
}

/// Prints an analysis: one JSON object (with `finished`, and for a run not finished its
/// newest checkpoint's time `checkpoint_time` and `end_time`) or the text lines.
fn print(r: &RunAnalysis, json: bool, so_far: Option<(f64, f64)>) -> CliResult {
    if json {
        let mut v = serde_json::to_value(r).map_err(|e| CliError::failure(e.to_string()))?;
        if let Some(m) = v.as_object_mut() {
            m.insert("finished".into(), so_far.is_none().into());
            if let Some((t, end)) = so_far {
                m.insert("checkpoint_time".into(), t.into());
                m.insert("end_time".into(), end.into());
            }
        }
        println!("{v}");
        return Ok(());
    }
    let frames = match so_far {
        None => format!("{} frames", r.frames),
        Some((t, end)) => format!(
            "not finished; newest checkpoint at t = {t:.3} s of {end} s, {} frames so far, classified as if the run ended there",
            r.frames
        ),
    };
    println!(
        "{}: {frames}; regime {} ({} confidence); analytic model {}",
        r.case,
        r.verdict.name(),
        r.verdict.confidence,
        r.analytic_regime.as_deref().unwrap_or("-")
    );
    println!("  {}", r.verdict.reason);
    super::run::print_point_line(
        [r.d_star, r.drho_star, r.w_star],
        r.u_c_star_sim,
        r.u_c_star_model,
    );
    let m = &r.measured;
    if let (Some(line), Some(nb)) = (m.u_c_star_line, m.drho_nb_at_u_c_line) {
        let moved = m.observables.as_ref().map_or(String::new(), |o| {
            format!("; its centroid moved {:+.2} W_c", o.dy)
        });
        println!(
            "  the paper's criterion at the measured U_c* (centre line {line:.3}): Δρ*_NB = {nb:.3}, so a cluster of Δρ* = {:.3} would {}{moved}",
            r.drho_star,
            granbub_sim::output::criterion_direction(r.drho_star, nb)
        );
    }
    Ok(())
}

/// Whether the run folder `dir` holds a finished run: a summary.json of a run that did not end
/// short of the end time of the folder's case.toml (`resume --end-time` lengthens that case and
/// keeps the old summary until the longer run ends). A damaged summary counts as finished here,
/// so that it is reported as damaged.
fn finished(dir: &std::path::Path) -> bool {
    use granbub_sim::output::{Summary, CASE_FILE, SUMMARY_JSON};
    let sp = dir.join(SUMMARY_JSON);
    if !sp.exists() {
        return false;
    }
    let end = granbub_sim::Case::read_file(&dir.join(CASE_FILE)).map(|c| c.time.end_time);
    match (Summary::read(&sp), end) {
        (Ok(s), Some(end)) => !s.summary.ended_short_of(end),
        _ => true,
    }
}

/// An unfinished run (running, or stopped with a checkpoint): the frames of its newest valid
/// checkpoint classified as if the run had ended at that checkpoint; nothing is written.
fn so_far(a: &AnalyzeArgs) -> CliResult {
    let p = granbub_sim::restart::analyze_partial(&a.dir).map_err(|e| {
        CliError::usage(format!(
            "{}: not finished, and none of its checkpoints is readable ({e})",
            a.dir.display()
        ))
    })?;
    for w in &p.warnings {
        eprintln!("{w}");
    }
    print(&p.analysis, a.json, Some((p.time, p.end_time)))?;
    if !a.json {
        println!(
            "  nothing written; `granbub resume {}` continues the run (if it is not running)",
            a.dir.display()
        );
    }
    Ok(())
}
