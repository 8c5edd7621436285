//! `granbub reproduce fig5|fig3a|fig2d|fig4 --scale paper|reduced|tiny --out DIR`: the paper's
//! simulated figures (Metzger et al., JFM 2022) as one command each.
//!
//! A figure is a sweep with explicit points written as `DIR/sweep.toml` over the scale's case
//! (`DIR/case.toml`: the built-in `paper` case written out, or `cases/reduced.toml`,
//! `cases/tiny.toml` embedded in the binary), planned with `granbub_sweep::plan` and run with
//! the sweep pool, so that running the same command again resumes it (finished points are
//! skipped, interrupted ones continue from their checkpoint) and `granbub sweep slurm DIR` runs
//! the same points on a cluster. The figure and a table of paper vs granbub (`DIR/table.md`,
//! `DIR/table.csv`) are then drawn from the points' `summary.json`, `cluster.csv` and
//! `gas_profile.csv`.

use crate::cmd::sweep;
use crate::error::{CliError, CliResult};
use clap::{Args, ValueEnum};
use granbub_model::{ModelInputs, Regime, RegimeMap};
use granbub_sim::case::Case;
use granbub_sim::output::Summary;
use granbub_sweep::archive;
use granbub_sweep::exec::{self, PoolOptions};
use granbub_sweep::plan::{self, Manifest, PointEntry};
use granbub_sweep::{collect, write_if_changed};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

/// The reduced scale's case file (W* = 0.15, lengths of the paper × 0.6).
pub const REDUCED_TOML: &str = include_str!("../../../../cases/reduced.toml");
/// The tiny scale's case file (a test of the command, seconds per point).
pub const TINY_TOML: &str = include_str!("../../../../cases/tiny.toml");

/// Marker of a reproduction folder: which figure and scale it holds.
pub const MARKER: &str = "reproduce.json";

/// Which figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FigureName {
    /// Fig. 5: the five example clusters, one per regime, with time strips.
    Fig5,
    /// Fig. 3a: the gas shift U_c*(d*) simulated (triangles) on the model's curves.
    Fig3a,
    /// Fig. 2d: the centre-line U* profiles at d* = 1.5 and 0.5 with the model's levels.
    Fig2d,
    /// Fig. 4: the simulated regime map at W* = 0.15 with the agreement table.
    Fig4,
}

impl FigureName {
    fn name(self) -> &'static str {
        match self {
            FigureName::Fig5 => "fig5",
            FigureName::Fig3a => "fig3a",
            FigureName::Fig2d => "fig2d",
            FigureName::Fig4 => "fig4",
        }
    }
}

/// Which scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Scale {
    /// The paper's bed (built-in `paper` case): W = 200 mm, W_c = 30 mm, H = 250 mm.
    Paper,
    /// cases/reduced.toml: W* = 0.15 kept, lengths × 0.6 (W = 120 mm, W_c = 18 mm, H = 150 mm).
    Reduced,
    /// cases/tiny.toml: a check of the command in seconds per point (not a reproduction).
    Tiny,
}

impl Scale {
    fn name(self) -> &'static str {
        match self {
            Scale::Paper => "paper",
            Scale::Reduced => "reduced",
            Scale::Tiny => "tiny",
        }
    }

    /// Lengths relative to the paper's.
    fn length_ratio(self) -> f64 {
        match self {
            Scale::Paper => 1.0,
            Scale::Reduced => 0.6,
            Scale::Tiny => 0.0,
        }
    }

    /// Simulated times relative to the paper's (the end time of a point). The reduced scale
    /// runs the paper's times, not times × 0.6: its clusters move as many cluster widths per
    /// second as the paper scale's, not as many millimetres. Measured on the rising bubble
    /// (1.75, 0.5) at both scales (2026-12-20, the cluster.csv files of
    /// docs/reproduction/fig5-reduced and fig5-paper): once moving it rises 1.2 W_c/s at both
    /// (0.58-0.98 s at the reduced scale, 0.98-1.38 s at the paper's: 22 against 37 mm/s), and
    /// it has risen 0.99 W_c by 1.18 s at the reduced scale, 0.85 W_c by 1.58 s at the paper's.
    /// Times × 0.6 would end the reduced runs before the regime the paper describes has had its
    /// time.
    fn time_ratio(self) -> f64 {
        match self {
            Scale::Paper | Scale::Reduced => 1.0,
            Scale::Tiny => 0.0,
        }
    }

    /// The case file this scale uses, as written to `DIR/case.toml`.
    pub fn case_text(self) -> String {
        match self {
            Scale::Paper => format!(
                "# The paper scale of `granbub reproduce`: the built-in `paper` case (Metzger et al.,\n# JFM 2022, section 2: W = 200 mm, T = 10 mm, H = 250 mm, W_c = 30 mm, W* = 0.15), written\n# out in full.\n{}",
                Case::paper().to_toml()
            ),
            Scale::Reduced => REDUCED_TOML.to_string(),
            Scale::Tiny => TINY_TOML.to_string(),
        }
    }

    /// The scale's case, resolved.
    pub fn case(self) -> Case {
        Case::from_toml_str(&self.case_text(), &[]).expect("the built-in scale cases are valid")
    }
}

/// Simulated time of a tiny point \[s\].
const TINY_END: f64 = 0.03;

/// A point of a figure: (d*, Δρ*), the simulated time the paper's description needs at paper
/// scale, the paper's regime and its words.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigPoint {
    pub d_star: f64,
    pub drho_star: f64,
    /// Simulated time at paper scale \[s\].
    pub paper_end: f64,
    /// The paper's regime of this point (None: a gas-shift point, any regime).
    pub paper_regime: Option<Regime>,
    /// Where the point sits (fig4) or what the paper shows (fig5).
    pub what: &'static str,
}

const fn pt(
    d_star: f64,
    drho_star: f64,
    paper_end: f64,
    paper_regime: Option<Regime>,
    what: &'static str,
) -> FigPoint {
    FigPoint {
        d_star,
        drho_star,
        paper_end,
        paper_regime,
        what,
    }
}

/// Fig. 5's examples (section 5): end times from what each description needs (a rise over the
/// bed height, a finger's stream, a bubble that falls apart, a droplet that sinks, a cone that
/// must be shown not to sink slowly).
pub const FIG5: [FigPoint; 5] = [
    pt(
        1.75,
        0.5,
        2.0,
        Some(Regime::RisingBubble),
        "Fig. 5a: a roundish bubble rises to the top",
    ),
    pt(
        2.0,
        0.9,
        2.5,
        Some(Regime::RisingFinger),
        "Fig. 5b: strongly elongates, only a thin stream rises",
    ),
    pt(
        0.5,
        1.1,
        8.0,
        Some(Regime::DisintegratingBubble),
        "Fig. 5c: rises as a bubble first, then falls apart",
    ),
    pt(
        1.25,
        1.75,
        8.0,
        Some(Regime::SinkingDroplet),
        "Fig. 5d: sinks, flattens and splits",
    ),
    pt(
        1.75,
        1.2,
        8.0,
        Some(Regime::StagnantCone),
        "Fig. 5e: remains stagnant and forms a cone",
    ),
];

/// Fig. 3a's d* (the paper's triangles); Δρ* = 1 (only the gas field matters).
pub const FIG3A_D: [f64; 6] = [0.5, 0.75, 1.25, 1.5, 2.0, 2.5];
/// The tiny scale's Fig. 3a points (fig2d's two, to keep the test short).
pub const FIG3A_TINY: [f64; 2] = [0.5, 1.5];
/// Fig. 2d's d*.
pub const FIG2D_D: [f64; 2] = [1.5, 0.5];

/// Fig. 4's points at W* = 0.15: at d* = 0.5, 0.75 below Δρ* = 1 (rising bubble), between 1 and
/// Δρ*_NB (disintegrating bubble) and above Δρ*_NB (sinking droplet); at d* = 1.5, 2 below
/// Δρ*_NB (rising bubble), between Δρ*_NB and 1 (rising finger), just above 1 (where the paper
/// finds stagnant cones) and well above (sinking droplet). Δρ*_NB(W* = 0.15) = 1.139, 1.059,
/// 0.917, 0.859 at d* = 0.5, 0.75, 1.5, 2 (checked in the tests).
pub const FIG4: [FigPoint; 14] = [
    pt(0.5, 0.9, 8.0, None, "below Δρ* = 1"),
    pt(0.5, 1.07, 8.0, None, "between Δρ* = 1 and Δρ*_NB"),
    pt(0.5, 1.25, 8.0, None, "above Δρ*_NB"),
    pt(0.75, 0.95, 8.0, None, "below Δρ* = 1"),
    pt(0.75, 1.03, 8.0, None, "between Δρ* = 1 and Δρ*_NB"),
    pt(0.75, 1.15, 8.0, None, "above Δρ*_NB"),
    pt(1.5, 0.8, 8.0, None, "below Δρ*_NB"),
    pt(1.5, 0.96, 8.0, None, "between Δρ*_NB and Δρ* = 1"),
    pt(1.5, 1.15, 8.0, None, "just above Δρ* = 1 (cone band)"),
    pt(1.5, 1.6, 8.0, None, "well above Δρ* = 1"),
    pt(2.0, 0.75, 8.0, None, "below Δρ*_NB"),
    pt(2.0, 0.93, 8.0, None, "between Δρ*_NB and Δρ* = 1"),
    pt(2.0, 1.2, 8.0, None, "just above Δρ* = 1 (cone band)"),
    pt(2.0, 1.7, 8.0, None, "well above Δρ* = 1"),
];

/// The tiny scale's Fig. 4 points (two, to keep the test short).
pub const FIG4_TINY: [usize; 2] = [6, 13];

/// Simulated time of a gas-shift point (Figs. 3a, 2d) \[s\]: two whole vibration periods after the
/// start of the gas-shift window ([`granbub_sim::output::gas_shift_window`]), rounded up to 0.01 s;
/// the run sets `output.gas_window_end` to it, so the window is the run after its start (the gas
/// field does not scale with the box lengths, and it settles long before the cluster moves).
pub fn gas_shift_end_time(case: &Case) -> f64 {
    let f = case.vibration.frequency.max(1e-9);
    let (t0, _) = granbub_sim::output::first_part(1.0);
    let t = if case.vibration.amplitude > 0.0 {
        t0 + 2.0 / f
    } else {
        t0 + 0.2
    };
    (t * 100.0 - 1e-6).ceil() / 100.0
}

/// Whether a figure's points measure the gas shift only (Figs. 3a, 2d).
fn gas_shift_figure(figure: FigureName) -> bool {
    matches!(figure, FigureName::Fig3a | FigureName::Fig2d)
}

/// The points of a figure at a scale.
pub fn points(figure: FigureName, scale: Scale) -> Vec<FigPoint> {
    let gas = |d: &[f64]| -> Vec<FigPoint> {
        d.iter()
            .map(|&d| pt(d, 1.0, 1.0, None, "gas shift at Δρ* = 1"))
            .collect()
    };
    match (figure, scale) {
        (FigureName::Fig5, _) => FIG5.to_vec(),
        (FigureName::Fig3a, Scale::Tiny) => gas(&FIG3A_TINY),
        (FigureName::Fig3a, _) => gas(&FIG3A_D),
        (FigureName::Fig2d, _) => gas(&FIG2D_D),
        (FigureName::Fig4, Scale::Tiny) => FIG4_TINY.iter().map(|&i| FIG4[i]).collect(),
        (FigureName::Fig4, _) => FIG4.to_vec(),
    }
}

/// Simulated time of a point at a scale \[s\].
pub fn end_time(figure: FigureName, scale: Scale, p: &FigPoint) -> f64 {
    if scale == Scale::Tiny {
        return TINY_END;
    }
    match figure {
        FigureName::Fig3a | FigureName::Fig2d => gas_shift_end_time(&scale.case()),
        _ => {
            let t = p.paper_end * scale.time_ratio();
            (t * 100.0).round() / 100.0
        }
    }
}

/// Strip interval of a figure at a scale \[s\]: the cadence of the strip snapshots, of which the
/// time strip shows six picked evenly over the run (kept at 0.25 s × the length ratio, so that
/// the runs planned with it stay the same runs).
fn strip_interval(figure: FigureName, scale: Scale) -> f64 {
    match (figure, scale) {
        (_, Scale::Tiny) => 0.01,
        (FigureName::Fig3a | FigureName::Fig2d, _) => 0.25,
        (_, s) => (0.25 * s.length_ratio() * 100.0).round() / 100.0,
    }
}

fn fnum(x: f64) -> String {
    // TOML float: always with a decimal point
    let s = format!("{x}");
    if s.contains(['.', 'e', 'E']) {
        s
    } else {
        format!("{s}.0")
    }
}

/// The sweep file of a figure at a scale (`DIR/sweep.toml`).
pub fn sweep_text(figure: FigureName, scale: Scale) -> String {
    let pts = points(figure, scale);
    let per_point_end = matches!(figure, FigureName::Fig5) && scale != Scale::Tiny;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# `granbub reproduce {} --scale {}`: the points of the paper's {} (Metzger et al., JFM 2022)\n# over case.toml. Run the same command again to resume, or `granbub sweep slurm DIR` to run\n# the points as a Slurm job array, then the same command again to draw the figure.",
        figure.name(),
        scale.name(),
        match figure {
            FigureName::Fig5 => "Fig. 5 (the five examples)",
            FigureName::Fig3a => "Fig. 3a (gas shift)",
            FigureName::Fig2d => "Fig. 2d (U* profiles)",
            FigureName::Fig4 => "Fig. 4 (regime map at W* = 0.15)",
        }
    );
    let _ = writeln!(s, "name = \"reproduce-{}-{}\"", figure.name(), scale.name());
    let _ = writeln!(s, "base = \"case.toml\"");
    let _ = writeln!(s, "mode = \"points\"");
    let _ = writeln!(s, "points = [");
    for p in &pts {
        let _ = write!(
            s,
            "  {{ \"cluster.d_star\" = {}, \"cluster.drho_star\" = {}",
            fnum(p.d_star),
            fnum(p.drho_star)
        );
        if per_point_end {
            let _ = write!(
                s,
                ", \"time.end_time\" = {}",
                fnum(end_time(figure, scale, p))
            );
        }
        let _ = writeln!(s, " }},  # {}", p.what);
    }
    let _ = writeln!(s, "]\n\n[set]");
    if !per_point_end {
        let t = pts.first().map_or(TINY_END, |p| end_time(figure, scale, p));
        let _ = writeln!(s, "\"time.end_time\" = {}", fnum(t));
        if gas_shift_figure(figure) && scale != Scale::Tiny {
            let _ = writeln!(
                s,
                "\"output.gas_window_end\" = {}  # the gas-shift window is the run after 0.05 s",
                fnum(t)
            );
        }
    }
    let _ = writeln!(
        s,
        "\"output.strip_interval\" = {}",
        fnum(strip_interval(figure, scale))
    );
    let _ = writeln!(s, "\"output.vtk_interval\" = 0.0  # no VTK frames");
    s
}

#[derive(Debug, Args)]
#[command(
    long_about = "Reproduce one of the paper's simulated figures (Metzger et al., JFM 2022): plan its \
points as a sweep in --out DIR, run (or resume) them, and draw the figure with a table of paper vs \
granbub (DIR/table.md, DIR/table.csv).",
    after_long_help = help_text()
)]
pub struct ReproduceArgs {
    /// The figure: fig5, fig3a, fig2d or fig4.
    #[arg(value_enum)]
    figure: FigureName,
    /// paper (the paper's bed), reduced (W* = 0.15, lengths × 0.6) or tiny (a test of the command).
    #[arg(long, value_enum)]
    scale: Scale,
    /// The folder of the reproduction (created; the same folder again resumes it).
    #[arg(long)]
    out: PathBuf,
    /// Runs at a time.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Threads per run (default: the run's default).
    #[arg(long)]
    threads_per_run: Option<usize>,
    /// Write the plan (case.toml, sweep.toml, the points) and print the cost, run nothing.
    #[arg(long)]
    plan_only: bool,
    /// Draw the figure and the table (and --export) from the points finished so far and run
    /// nothing: for a folder whose points run elsewhere (Slurm, another `reproduce` or `sweep
    /// run-one`) or are not all done yet.
    #[arg(long, conflicts_with_all = ["plan_only", "points", "rerun_failed"])]
    draw_only: bool,
    /// Also rerun points that failed before.
    #[arg(long)]
    rerun_failed: bool,
    /// Run only the first N points (fig5: 1 = the rising bubble, the cheapest clear case); the
    /// plan holds all of them, a later call without --points runs the rest. Failed points among
    /// the N are rerun.
    #[arg(long, value_name = "N")]
    points: Option<usize>,
    /// fig5: add the rows of another fig5 folder (e.g. the other scale) to the table, point by
    /// point, to compare the scales (regime and rise speed side by side).
    #[arg(long, value_name = "DIR")]
    compare: Option<PathBuf>,
    /// fig4: also put the finished points of a `granbub reproduce fig5` folder of the same scale
    /// on the map and in the tables (the five examples are map points too, on the same case), so
    /// that they need not be run twice; that folder is only read.
    #[arg(long, value_name = "DIR")]
    with_fig5: Option<PathBuf>,
    /// Copy the small results (tables, figures, case and sweep files, each finished point's
    /// summary.json, cluster.csv, gas_profile.csv and time strip; no checkpoints, beds or VTK)
    /// to DEST/FIGURE-SCALE/, e.g. --export docs/reproduction.
    #[arg(long, value_name = "DEST")]
    export: Option<PathBuf>,
    /// Take the finished points of an export (`--export DEST` of the same figure and scale,
    /// e.g. docs/reproduction of the repository) as finished here: a fresh --out carries on
    /// from them and runs only the others. A point is seeded only where its exported case is
    /// the planned one (but for its end time) and its run did not stop short of the plan's end
    /// time (an export holds no checkpoint); a point with a run here is kept.
    #[arg(long, value_name = "DEST")]
    seed_from: Option<PathBuf>,
}

/// The rate for cost estimates: the last run's on this machine, else the benchmark's.
fn rate(cache: &Path) -> granbub_sim::rate::Measured {
    granbub_sim::rate::recorded(cache).unwrap_or_else(|| granbub_sim::rate::Measured {
        particle_steps_per_second: granbub_sim::case::BENCHMARK_PARTICLE_STEPS_PER_SECOND,
        source: "the DEM benchmark's rate; no run recorded on this machine".into(),
        coupled: false,
    })
}

/// What an estimate at rate `m` leaves out: a coupled run's rate includes the gas, the DEM's
/// does not.
fn rate_scope(m: &granbub_sim::rate::Measured) -> &'static str {
    if m.coupled {
        "the gas included"
    } else {
        "DEM only; the gas adds to it"
    }
}

/// (particles of the largest point, particle-steps in all) of a figure at a scale.
fn cost(figure: FigureName, scale: Scale) -> (usize, f64) {
    let base = scale.case_text();
    let mut particles = 0;
    let mut steps = 0.0;
    for p in points(figure, scale) {
        let sets = [
            format!("cluster.d_star={}", p.d_star),
            format!("cluster.drho_star={}", p.drho_star),
            format!("time.end_time={}", end_time(figure, scale, &p)),
        ];
        if let Ok(c) = Case::from_toml_str(&base, &sets) {
            let d = c.derived();
            particles = particles.max(d.particles);
            steps += d.particle_steps;
        }
    }
    (particles, steps)
}

use super::check::human_seconds as human;

fn point_list(figure: FigureName, scale: Scale) -> String {
    points(figure, scale)
        .iter()
        .map(|p| format!("({}, {})", p.d_star, p.drho_star))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The long help: figures, points, scales, cost, resuming, Slurm. Built only when the command
/// line names `reproduce` (it resolves every point's case for the cost).
fn help_text() -> String {
    if !std::env::args().any(|a| a == "reproduce") {
        return String::new();
    }
    let m = rate(&granbub_sim::prepare::default_cache_dir());
    let (r, source, scope) = (m.particle_steps_per_second, &m.source, rate_scope(&m));
    let mut s = String::new();
    let _ = writeln!(s, "FIGURES (the paper's simulations are all at W* = 0.15):");
    let _ = writeln!(
        s,
        "  fig5   Fig. 5, the five examples (d*, Δρ*), one per regime, each run for the time the"
    );
    let _ = writeln!(
        s,
        "         paper's description needs (the same at both scales), a decided stop ending clear ones early:"
    );
    for p in FIG5 {
        let _ = writeln!(
            s,
            "           {:<13}{:<22} {:>3} s  {}",
            format!("({}, {})", p.d_star, p.drho_star),
            p.paper_regime.map_or("", |r| r.label()),
            p.paper_end,
            p.what
        );
    }
    let _ = writeln!(
        s,
        "         Output: DIR/fig5/<regime>.png (each point's time strip) and the table (regime, confidence,"
    );
    let _ = writeln!(
        s,
        "         rise speed, U_c* ours vs model, ε_c, ε_b, U/U_mf, simulated and wall time, stop reason)."
    );
    let _ = writeln!(
        s,
        "  fig3a  Fig. 3a, the gas shift U_c* = u_c/U at d* = {} (Δρ* = 1), {} s each",
        FIG3A_D.map(|d| d.to_string()).join(", "),
        gas_shift_end_time(&Case::paper())
    );
    let _ = writeln!(
        s,
        "         (the gas-shift window then holds two whole vibration periods). Output: DIR/fig3a.png, the"
    );
    let _ = writeln!(
        s,
        "         model's curves at W* = 0.15 and W* → 0 with the simulated centre-line U_c* (triangles,"
    );
    let _ = writeln!(
        s,
        "         the paper's definition) and the mean over the cluster cells (open circles)."
    );
    let _ = writeln!(
        s,
        "  fig2d  Fig. 2d, the centre-line U* profiles at d* = 1.5 and 0.5 (Δρ* = 1, as fig3a) with the"
    );
    let _ = writeln!(
        s,
        "         model's U_c*, U_b* levels: DIR/fig2d.png. On a folder holding fig3a (same scale) it uses"
    );
    let _ = writeln!(s, "         fig3a's runs of these two points.");
    let _ = writeln!(
        s,
        "  fig4   Fig. 4, the regime map at W* = 0.15: {} points around both neutral-buoyancy lines and in",
        FIG4.len()
    );
    let _ = writeln!(
        s,
        "         the three transition regions, 8 s each (at both scales):"
    );
    let _ = writeln!(
        s,
        "           {}",
        point_list(FigureName::Fig4, Scale::Paper)
    );
    let _ = writeln!(
        s,
        "         Output: DIR/fig4.png (map with the simulated points and the cone band estimated from"
    );
    let _ = writeln!(
        s,
        "         them), the agreement table, results.csv. (Tiny scale: 2 of the fig3a and fig4 points.)"
    );
    let _ = writeln!(
        s,
        "         `--with-fig5 F` adds the finished points of the fig5 folder F (same scale) to the map."
    );
    let _ = writeln!(s, "\nSCALES (the case is written to DIR/case.toml):");
    let _ = writeln!(
        s,
        "  paper    the built-in `paper` case: W = 200 mm, W_c = 30 mm, H = 250 mm, T = 10 mm"
    );
    let _ = writeln!(
        s,
        "  reduced  cases/reduced.toml: W* = 0.15 kept, W = 120 mm, W_c = 18 mm, H = 150 mm, T = 10 mm, the"
    );
    let _ = writeln!(
        s,
        "           paper's particles, gas and vibration (every length × 0.6 except T)"
    );
    let _ = writeln!(
        s,
        "  tiny     cases/tiny.toml: W = 30 mm, W_c = 10 mm, 0.03 s per point: a check of the command only"
    );
    let _ = writeln!(
        s,
        "\nEXPECTED COST (`granbub check`'s estimate: particle-steps of the DEM at {r:.3e} particle-steps/s,"
    );
    let _ = writeln!(
        s,
        "{source}; {scope}; a decided stop shortens clear runs; `--plan-only` prints it per point):"
    );
    for f in [
        FigureName::Fig5,
        FigureName::Fig3a,
        FigureName::Fig2d,
        FigureName::Fig4,
    ] {
        let mut line = format!("  {:<6}", f.name());
        for sc in [Scale::Paper, Scale::Reduced, Scale::Tiny] {
            let (n, ps) = cost(f, sc);
            let _ = write!(
                line,
                " {}: {} pts, ≤ {:.1e} particles, ~{};",
                sc.name(),
                points(f, sc).len(),
                n as f64,
                human(ps / r)
            );
        }
        let _ = writeln!(s, "{}", line.trim_end_matches(';'));
    }
    let _ = writeln!(
        s,
        "\nSCALE CHECK (the reduced scale against the paper's on the cheapest clear case, the rising bubble):"
    );
    let _ = writeln!(
        s,
        "  granbub reproduce fig5 --scale paper --points 1 --out P     (only the first point, (1.75, 0.5))"
    );
    let _ = writeln!(
        s,
        "  granbub reproduce fig5 --scale reduced --out R --compare P  (R's table gets P's rows beside its own:"
    );
    let _ = writeln!(s, "  regime and rise speed side by side)");
    let _ = writeln!(
        s,
        "\nRESUMING: run the same command again (same FIGURE, --scale and --out). Finished points are"
    );
    let _ = writeln!(
        s,
        "skipped, interrupted ones (Ctrl-C, SIGTERM, a crash) continue from their newest checkpoint, and"
    );
    let _ = writeln!(
        s,
        "the figure and table are redrawn from what has finished. Points: DIR/points/NAME/run/."
    );
    let _ = writeln!(
        s,
        "\nRESULTS: `--export docs/reproduction` copies the small files (tables, figures, case and sweep"
    );
    let _ = writeln!(
        s,
        "files, each finished point's summary.json, cluster.csv, gas_profile.csv and time strip; no"
    );
    let _ = writeln!(
        s,
        "checkpoints, beds or VTK) to docs/reproduction/FIGURE-SCALE/, to ship them with the repository."
    );
    let _ = writeln!(
        s,
        "`--seed-from docs/reproduction` on a fresh --out takes those finished points as done (a new machine\nor a clean clone carries on from the repository's results and runs only the rest)."
    );
    let _ = writeln!(
        s,
        "\nSLURM: plan with `granbub reproduce FIGURE --scale S --out DIR --plan-only`, run the points with"
    );
    let _ = writeln!(
        s,
        "`granbub sweep slurm DIR --time 24:00:00 --cpus-per-task 8 --submit` (a job array, one task per"
    );
    let _ = writeln!(
        s,
        "point; `granbub sweep slurm DIR --only-failed --submit` resubmits the failed and interrupted ones,"
    );
    let _ = writeln!(
        s,
        "which continue from their checkpoints), then run the reproduce command again: it finds the points\ndone and draws the figure and table. While some still run, `--draw-only` draws what has finished\nand runs nothing."
    );
    s
}

/// What a reproduction folder's marker says.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Marker {
    figure: String,
    scale: String,
}

fn io_err(p: &Path, e: impl std::fmt::Display) -> CliError {
    CliError::failure(format!("{}: {e}", p.display()))
}

fn write_text(p: &Path, text: &str) -> CliResult {
    write_if_changed(p, text)
        .map(|_| ())
        .map_err(|e| CliError::failure(e.0))
}

/// `--with-fig5 DIR`: DIR must be a `reproduce fig5` folder of `scale` whose case is the scale's
/// (the same bed and gas as the map's points).
fn fig5_folder_of_scale(w: &Path, scale: Scale) -> CliResult<PathBuf> {
    match marker(w)? {
        Some(m) if m.figure == "fig5" && m.scale == scale.name() => {}
        Some(m) => {
            return Err(CliError::usage(format!(
                "--with-fig5 {}: holds {} at scale {}; give a `granbub reproduce fig5 --scale {}` folder",
                w.display(),
                m.figure,
                m.scale,
                scale.name()
            )))
        }
        None => {
            return Err(CliError::usage(format!(
                "--with-fig5 {}: not a `granbub reproduce fig5` folder (no {MARKER}); run `granbub reproduce fig5 --scale {} --out {}` first",
                w.display(),
                scale.name(),
                w.display()
            )))
        }
    }
    let case = w.join("case.toml");
    let text = std::fs::read_to_string(&case)
        .map_err(|e| CliError::usage(format!("--with-fig5: {}: {e}", case.display())))?;
    if text != scale.case_text() {
        return Err(CliError::usage(format!(
            "--with-fig5 {}: its case.toml differs from this version's {} case; rerun its points or leave --with-fig5 out",
            w.display(),
            scale.name()
        )));
    }
    Ok(w.to_path_buf())
}

/// The marker of DIR, if any.
fn marker(dir: &Path) -> CliResult<Option<Marker>> {
    let p = dir.join(MARKER);
    match std::fs::read_to_string(&p) {
        Ok(t) => serde_json::from_str(&t)
            .map(Some)
            .map_err(|e| CliError::usage(format!("--out {}: {MARKER}: {e}", dir.display()))),
        Err(_) => Ok(None),
    }
}

pub fn run(a: ReproduceArgs) -> CliResult {
    if a.jobs == 0 {
        return Err(CliError::usage("--jobs 0: must be >= 1"));
    }
    granbub_sim::resources::check_threads("--threads-per-run", a.threads_per_run)
        .map_err(CliError::usage)?;
    if a.points == Some(0) {
        return Err(CliError::usage("--points 0: must be >= 1"));
    }
    let compare = match (&a.compare, a.figure) {
        (None, _) => None,
        (Some(c), FigureName::Fig5) => match marker(c)? {
            Some(m) if m.figure == "fig5" => Some((c.clone(), m)),
            _ => {
                return Err(CliError::usage(format!(
                    "--compare {}: not a `granbub reproduce fig5` folder (no {MARKER} of fig5)",
                    c.display()
                )))
            }
        },
        (Some(_), f) => {
            return Err(CliError::usage(format!(
                "--compare: only for fig5 (the scales compared point by point), not {}",
                f.name()
            )))
        }
    };
    let with_fig5 = match (&a.with_fig5, a.figure) {
        (None, _) => None,
        (Some(w), FigureName::Fig4) => Some(fig5_folder_of_scale(w, a.scale)?),
        (Some(_), f) => {
            return Err(CliError::usage(format!(
                "--with-fig5: only for fig4 (the map takes the examples' points), not {}",
                f.name()
            )))
        }
    };
    let dir = a.out.clone();
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::usage(format!(
            "--out {}: is a file; give a folder",
            dir.display()
        )));
    }
    let want = Marker {
        figure: a.figure.name().into(),
        scale: a.scale.name().into(),
    };
    // fig2d on a fig3a folder of the same scale reads fig3a's runs
    let mut reuse_fig3a = false;
    match marker(&dir)? {
        Some(m) if m == want => {}
        Some(m) if m.scale == want.scale && m.figure == "fig3a" && a.figure == FigureName::Fig2d => {
            reuse_fig3a = true;
        }
        Some(m) => {
            return Err(CliError::usage(format!(
                "--out {}: holds the reproduction of {} at scale {}; give another --out for {} at scale {}",
                dir.display(),
                m.figure,
                m.scale,
                want.figure,
                want.scale
            )))
        }
        None if a.draw_only && a.seed_from.is_none() => {
            return Err(CliError::usage(format!(
                "--draw-only: {} holds no reproduction to draw; run `granbub reproduce {} --scale {} --out {}` (or with --plan-only) first",
                dir.display(),
                a.figure.name(),
                a.scale.name(),
                dir.display()
            )))
        }
        None => {
            if dir.join(plan::MANIFEST_JSON).exists() {
                return Err(CliError::usage(format!(
                    "--out {}: holds a sweep that `granbub reproduce` did not plan; give another --out",
                    dir.display()
                )));
            }
        }
    }
    std::fs::create_dir_all(&dir)
        .map_err(|e| CliError::usage(format!("--out {}: {e}", dir.display())))?;
    if !reuse_fig3a {
        write_text(&dir.join("case.toml"), &a.scale.case_text())?;
        write_text(&dir.join("sweep.toml"), &sweep_text(a.figure, a.scale))?;
        let (m, r) = plan::plan_with(&dir.join("sweep.toml"), &dir, false)
            .map_err(|e| CliError::usage(e.0))?;
        super::sweep::report_plan(&m, &r);
        let json = serde_json::to_string_pretty(&want).expect("marker serialises") + "\n";
        write_text(&dir.join(MARKER), &json)?;
    } else {
        eprintln!(
            "{}: holds fig3a at scale {}; fig2d uses its runs at d* = 1.5 and 0.5",
            dir.display(),
            a.scale.name()
        );
    }
    let manifest = Manifest::load(&dir).map_err(|e| CliError::usage(e.0))?;
    if let Some(dest) = &a.seed_from {
        let figure = if reuse_fig3a {
            "fig3a"
        } else {
            a.figure.name()
        };
        let root = dest.join(format!("{figure}-{}", a.scale.name()));
        if !root.join(plan::POINTS_DIR).is_dir() {
            return Err(CliError::usage(format!(
                "--seed-from {}: holds no {figure}-{}/points; give the folder that `--export` wrote to (e.g. docs/reproduction)",
                dest.display(),
                a.scale.name()
            )));
        }
        let s = archive::seed(&dir, &manifest, &root).map_err(|e| CliError::failure(e.0))?;
        println!(
            "--seed-from: seeded {} finished point(s) from {}",
            s.seeded.len(),
            root.display()
        );
        for (name, why) in &s.skipped {
            println!("  not seeded: {name}: {why}");
        }
    }
    print_plan(&dir, &manifest, a.scale);
    if a.plan_only {
        println!(
            "planned {} points in {}; run them with `granbub reproduce {} --scale {} --out {}` or `granbub sweep slurm {} --submit`",
            manifest.points.len(),
            dir.display(),
            a.figure.name(),
            a.scale.name(),
            dir.display(),
            dir.display()
        );
        return Ok(());
    }
    let report = if a.draw_only {
        let done = manifest
            .points
            .iter()
            .filter(|p| exec::point_state(&dir, p) == exec::PointState::Done)
            .count();
        println!(
            "--draw-only: {done} of the {} points finished; drawing from those",
            manifest.points.len()
        );
        exec::PoolReport::default()
    } else {
        let _lock = sweep::lock_pool(&dir)?;
        let runner = sweep::runner(&dir, a.threads_per_run)?;
        let stop = sweep::stop_flag();
        let log = |s: &str| eprintln!("{s}");
        let r = match a.points {
            None => exec::run_pool(
                &dir,
                &runner,
                &PoolOptions {
                    jobs: a.jobs,
                    rerun_failed: a.rerun_failed,
                },
                stop,
                &log,
            )
            .map_err(sweep::fail)?,
            Some(n) => run_first(&dir, &manifest, n, a.jobs, &runner, stop)?,
        };
        println!("{}", r.line());
        if stop.load(Ordering::SeqCst) {
            return Err(sweep::interrupted(format!(
                "interrupted; run `granbub reproduce {} --scale {} --out {}` again to resume",
                a.figure.name(),
                a.scale.name(),
                dir.display()
            )));
        }
        r
    };
    let written = match a.figure {
        FigureName::Fig5 => draw_fig5(&dir, &manifest, a.scale, compare.as_ref())?,
        FigureName::Fig3a => draw_fig3a(&dir, &manifest, a.scale)?,
        FigureName::Fig2d => draw_fig2d(&dir, &manifest, a.scale)?,
        FigureName::Fig4 => draw_fig4(&dir, &manifest, a.scale, with_fig5.as_deref())?,
    };
    for w in &written {
        println!("wrote {}", w.display());
    }
    if let Some(dest) = &a.export {
        let (root, n) = export(&dir, &manifest, a.figure, a.scale, dest)?;
        println!("exported {n} file(s) to {}", root.display());
    }
    if !report.failed.is_empty() || !report.skipped_failed.is_empty() {
        let mut idx = report.failed.clone();
        idx.extend(&report.skipped_failed);
        return Err(CliError::failure(format!(
            "{} point(s) failed (indices {idx:?}); their errors are in DIR/points/NAME/status.json (--rerun-failed runs them again)",
            idx.len()
        )));
    }
    Ok(())
}

/// Files of a reproduction folder that [`export`] copies (those that exist).
const EXPORTED: [&str; 12] = [
    "case.toml",
    "sweep.toml",
    "manifest.csv",
    "table.md",
    "table.csv",
    "table_fig2d.md",
    "table_fig2d.csv",
    "results.csv",
    "cone_band.csv",
    "fig3a.png",
    "fig2d.png",
    "fig4.png",
];

/// Copies the small results of the reproduction in `dir` to `dest/FIGURE-SCALE/` (files
/// unchanged are not rewritten); returns the folder and the number of files.
fn export(
    dir: &Path,
    m: &Manifest,
    figure: FigureName,
    scale: Scale,
    dest: &Path,
) -> CliResult<(PathBuf, usize)> {
    let root = dest.join(format!("{}-{}", figure.name(), scale.name()));
    std::fs::create_dir_all(&root)
        .map_err(|e| CliError::usage(format!("--export {}: {e}", dest.display())))?;
    let mut n = 0;
    let mut copy = |from: &Path, to: &Path| -> CliResult {
        archive::copy_if_changed(from, to).map_err(|e| CliError::failure(e.0))?;
        n += 1;
        Ok(())
    };
    for f in EXPORTED {
        if dir.join(f).is_file() {
            copy(&dir.join(f), &root.join(f))?;
        }
    }
    if let Ok(rd) = std::fs::read_dir(dir.join("fig5")) {
        let mut pngs: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
        pngs.sort();
        for p in pngs
            .iter()
            .filter(|p| p.extension().is_some_and(|x| x == "png"))
        {
            copy(p, &root.join("fig5").join(p.file_name().expect("a file")))?;
        }
    }
    n += archive::export_points(dir, m, &root).map_err(|e| CliError::failure(e.0))?;
    Ok((root, n))
}

/// Runs (or resumes) the first `n` points, `jobs` at a time (`--points N`).
fn run_first(
    dir: &Path,
    m: &Manifest,
    n: usize,
    jobs: usize,
    runner: &exec::Runner,
    stop: &std::sync::atomic::AtomicBool,
) -> CliResult<exec::PoolReport> {
    use exec::Outcome;
    let n = n.min(m.points.len());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::new());
    let mut error = None;
    std::thread::scope(|sc| {
        let handles: Vec<_> = (0..jobs.min(n).max(1))
            .map(|_| {
                sc.spawn(|| -> Result<(), granbub_sweep::SweepError> {
                    loop {
                        let i = next.fetch_add(1, Ordering::SeqCst);
                        if i >= n || stop.load(Ordering::SeqCst) {
                            return Ok(());
                        }
                        eprintln!("[{}/{n}] {}: started", i + 1, m.points[i].name);
                        let (p, o) = exec::run_one(dir, i, runner, stop)?;
                        eprintln!("[{}/{n}] {}: {o:?}", i + 1, p.name);
                        results.lock().expect("results").push((i, o));
                    }
                })
            })
            .collect();
        for h in handles {
            if let Ok(Err(e)) = h.join() {
                error = Some(e);
            }
        }
    });
    if let Some(e) = error {
        return Err(sweep::fail(e));
    }
    let mut r = exec::PoolReport {
        points: m.points.len(),
        ..Default::default()
    };
    let mut res = results.into_inner().expect("results");
    res.sort_by_key(|x| x.0);
    for (i, o) in res {
        match o {
            Outcome::Done { .. } => r.done.push(i),
            Outcome::AlreadyDone => r.skipped_done.push(i),
            Outcome::Failed(_) => r.failed.push(i),
            Outcome::Interrupted => r.interrupted.push(i),
            Outcome::Invalid(_) => r.invalid.push(i),
            Outcome::Busy(_) => r.busy.push(i),
        }
    }
    eprintln!(
        "--points {n}: {} of the {} points not run",
        m.points.len() - n,
        m.points.len()
    );
    Ok(r)
}

/// Prints the points with their estimated cost.
fn print_plan(dir: &Path, m: &Manifest, scale: Scale) {
    let cache = dir.join(exec::CACHE_DIR);
    let measured = if granbub_sim::rate::recorded(&cache).is_some() {
        rate(&cache)
    } else {
        rate(&granbub_sim::prepare::default_cache_dir())
    };
    let (r, source, scope) = (
        measured.particle_steps_per_second,
        &measured.source,
        rate_scope(&measured),
    );
    let mut total = 0.0;
    eprintln!(
        "{} points at scale {} in {} (cost at {r:.3e} particle-steps/s, {source}):",
        m.points.len(),
        scale.name(),
        dir.display()
    );
    for p in &m.points {
        let state = exec::point_state(dir, p);
        let est = p.particles.zip(p.estimated_wall_seconds).map(|(n, w)| {
            let ps = w * granbub_sim::case::BENCHMARK_PARTICLE_STEPS_PER_SECOND;
            total += ps / r;
            format!("{n} particles, ~{}", human(ps / r))
        });
        eprintln!(
            "  {} {}: {}, {}",
            p.index,
            p.name,
            est.unwrap_or_else(|| "invalid".into()),
            state.name()
        );
    }
    eprintln!("  in all ~{} of runs ({scope})", human(total));
}

/// A point's summary.json, if it finished.
/// The point's summary.json, read through the one typed [`Summary`] (None: absent or unreadable).
fn summary(dir: &Path, p: &PointEntry) -> Option<Summary> {
    let path = Manifest::point_dir(dir, p)
        .join(exec::RUN_DIR)
        .join(exec::SUMMARY_JSON);
    Summary::read(&path).ok().map(|r| r.summary)
}

fn find(m: &Manifest, d: f64, rho: f64) -> Option<&PointEntry> {
    m.points.iter().find(|p| {
        p.d_star.is_some_and(|x| (x - d).abs() < 1e-6)
            && p.drho_star.is_some_and(|x| (x - rho).abs() < 1e-6)
    })
}

/// A summary number as written: NaN and ±inf are written as null, and read back as NaN.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn f3(x: Option<f64>) -> String {
    x.map_or("–".into(), |v| format!("{v:.3}"))
}

fn raw(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| format!("{v}"))
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A table written as Markdown and CSV.
struct Table {
    head: Vec<&'static str>,
    md: Vec<Vec<String>>,
    csv: Vec<Vec<String>>,
}

impl Table {
    fn new(head: Vec<&'static str>) -> Self {
        Table {
            head,
            md: Vec::new(),
            csv: Vec::new(),
        }
    }
    fn markdown(&self) -> String {
        let mut s = format!("| {} |\n", self.head.join(" | "));
        s.push_str(&format!(
            "|{}\n",
            self.head.iter().map(|_| "---|").collect::<String>()
        ));
        for r in &self.md {
            s.push_str(&format!("| {} |\n", r.join(" | ")));
        }
        s
    }
    fn csv(&self) -> String {
        let mut s = self
            .head
            .iter()
            .map(|h| csv_field(h))
            .collect::<Vec<_>>()
            .join(",")
            + "\n";
        for r in &self.csv {
            s.push_str(&r.iter().map(|c| csv_field(c)).collect::<Vec<_>>().join(","));
            s.push('\n');
        }
        s
    }
    fn write(&self, dir: &Path, title: &str, notes: &str) -> CliResult<Vec<PathBuf>> {
        let md = dir.join("table.md");
        write_text(&md, &format!("# {title}\n\n{}\n{notes}", self.markdown()))?;
        let csv = dir.join("table.csv");
        write_text(&csv, &self.csv())?;
        Ok(vec![md, csv])
    }
}

fn state_of(dir: &Path, p: &PointEntry) -> String {
    exec::point_state(dir, p).name().to_string()
}

fn regime_label(name: &str) -> String {
    name.parse::<Regime>()
        .map(|r| r.label().to_string())
        .unwrap_or_else(|_| name.replace('_', " "))
}

fn scale_note(scale: Scale) -> &'static str {
    match scale {
        Scale::Paper => "Scale: paper (W = 200 mm, W_c = 30 mm, H = 250 mm, W* = 0.15).\n",
        Scale::Reduced => {
            "Scale: reduced (cases/reduced.toml: W = 120 mm, W_c = 18 mm, H = 150 mm, W* = 0.15; the paper's times).\n"
        }
        Scale::Tiny => {
            "Scale: tiny (cases/tiny.toml: W = 30 mm, W_c = 10 mm, W* = 0.33, 0.03 s per point): a check of the command, not a reproduction; its regimes mean nothing.\n"
        }
    }
}

/// Fig. 5: the time strips and the table of paper vs granbub.
fn draw_fig5(
    dir: &Path,
    m: &Manifest,
    scale: Scale,
    compare: Option<&(PathBuf, Marker)>,
) -> CliResult<Vec<PathBuf>> {
    let figdir = dir.join("fig5");
    std::fs::create_dir_all(&figdir).map_err(|e| io_err(&figdir, e))?;
    let mut t = Table::new(vec![
        "point (d*, Δρ*)",
        "paper's regime",
        "ours",
        "confidence",
        "agrees",
        "rise speed [W_c/s]",
        "U_c* ours (centre line)",
        "U_c* model",
        "U_c* model at measured ε",
        "ε_c",
        "ε_b",
        "U/U_mf Ergun",
        "U/U_mf drag law",
        "scale",
        "simulated time [s]",
        "stop reason",
        "wall time [s]",
        "why (classifier, where it differs)",
    ]);
    let mut written = Vec::new();
    let mut differ = Vec::new();
    let mut sources = vec![(dir.to_path_buf(), m.clone(), scale, true)];
    if let Some((c, mk)) = compare {
        let cm = Manifest::load(c).map_err(|e| CliError::usage(format!("--compare: {}", e.0)))?;
        let cs = Scale::from_str(&mk.scale, true).map_err(|_| {
            CliError::usage(format!(
                "--compare {}: unknown scale {:?} in {MARKER}",
                c.display(),
                mk.scale
            ))
        })?;
        sources.push((c.clone(), cm, cs, false));
    }
    // (point, source) → (regime, rise speed) of the finished runs, for the scale comparison
    let mut finished: Vec<(String, usize, String, Option<f64>)> = Vec::new();
    for fp in points(FigureName::Fig5, scale) {
        for (k, (sdir, sm, sscale, own)) in sources.iter().enumerate() {
            let (dir, m, scale, own) = (sdir.as_path(), sm, *sscale, *own);
            let Some(p) = find(m, fp.d_star, fp.drho_star) else {
                continue;
            };
            let paper = fp.paper_regime.map_or("", |r| r.name());
            let point = format!("({}, {})", fp.d_star, fp.drho_star);
            let Some(s) = summary(dir, p) else {
                let st = state_of(dir, p);
                let mut md = vec![point.clone(), regime_label(paper), st.clone()];
                md.extend((0..15).map(|_| "–".to_string()));
                md[13] = scale.name().into();
                t.md.push(md);
                let mut csv = vec![point, paper.into(), st];
                csv.extend((0..15).map(|_| String::new()));
                csv[13] = scale.name().into();
                t.csv.push(csv);
                continue;
            };
            let run = Manifest::point_dir(dir, p).join(exec::RUN_DIR);
            let strip = run.join("time_strip.png");
            if own && !strip.exists() {
                granbub_sim::render::render_dir(&run).map_err(|e| io_err(&run, e))?;
            }
            if own && strip.exists() {
                let to = figdir.join(format!("{paper}.png"));
                let bytes = std::fs::read(&strip).map_err(|e| io_err(&strip, e))?;
                if std::fs::read(&to).ok().as_deref() != Some(bytes.as_slice()) {
                    granbub_dem::io::write_atomic_bytes(&to, &bytes).map_err(|e| io_err(&to, e))?;
                }
                written.push(to);
            }
            let ours = s.regime.clone();
            let agrees = ours == paper;
            finished.push((
                point.clone(),
                k,
                ours.clone(),
                s.measured.rise_speed_w_c_per_s,
            ));
            if !agrees {
                differ.push(format!(
                    "- {point}, {} scale: the paper shows a {}, granbub finds {} — {}",
                    scale.name(),
                    regime_label(paper),
                    regime_label(&ours),
                    s.reason
                ));
            }
            let vals = [
                s.measured.rise_speed_w_c_per_s,
                s.measured.u_c_star_line,
                s.u_c_star_model,
                s.measured.u_c_star_model_measured_eps,
                s.measured.eps_cluster,
                s.measured.eps_bulk,
                finite(s.u_over_umf_ergun),
                finite(s.u_over_umf_drag),
            ];
            let conf = s.confidence.clone();
            let stop = serde_json::to_value(s.stop_reason)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default();
            let sim_t = finite(s.simulated_time);
            let wall = finite(s.wall_seconds);
            let reason = s.reason.clone();
            let mut md = vec![
                point.clone(),
                regime_label(paper),
                regime_label(&ours),
                conf.clone(),
                if agrees {
                    "yes".into()
                } else {
                    "**no**".into()
                },
            ];
            md.extend(vals.iter().map(|v| f3(*v)));
            // a run that a longer planned end time continues (its summary is of the shorter run)
            let sim_md = match exec::extend_to(&Manifest::point_dir(dir, p)) {
                Some(te) => format!("{} (continues to {te})", f3(sim_t)),
                None => f3(sim_t),
            };
            md.extend([
                scale.name().to_string(),
                sim_md,
                stop.clone(),
                wall.map_or("–".into(), |w| format!("{w:.0}")),
                if agrees {
                    String::new()
                } else {
                    reason.replace('|', "/")
                },
            ]);
            t.md.push(md);
            let mut csv = vec![point, paper.to_string(), ours, conf, agrees.to_string()];
            csv.extend(vals.iter().map(|v| raw(*v)));
            csv.extend([
                scale.name().to_string(),
                raw(sim_t),
                stop,
                wall.map_or(String::new(), |w| format!("{w:.1}")),
                reason,
            ]);
            t.csv.push(csv);
        }
    }
    let mut notes = String::from(scale_note(scale));
    notes.push_str(
        "U_c* ours: U* on the cluster's cells of the gas-cell row through the cluster centre, averaged over whole vibration periods (the paper's Fig. 2d/3a definition); model: Eqs. 3.1-3.3 at ε = 0.4, and at the measured ε_b, ε_c. Rise speed: least-squares centroid speed over the run.\n",
    );
    if let Some((cdir, cs)) = sources.get(1).map(|x| (x.0.clone(), x.2)) {
        if cs != scale {
            notes.push_str(scale_note(cs));
        }
        notes.push_str(&format!(
            "\nRows in pairs: this folder ({} scale) first, then {} ({} scale). Finished in both:\n",
            scale.name(),
            cdir.display(),
            cs.name()
        ));
        for (pt, _, reg, rise) in finished.iter().filter(|f| f.1 == 0) {
            let Some((_, _, reg2, rise2)) = finished.iter().find(|f| f.0 == *pt && f.1 == 1) else {
                continue;
            };
            notes.push_str(&format!(
                "- {pt}: regime {} / {} ({}), rise speed {} / {} W_c/s\n",
                regime_label(reg),
                regime_label(reg2),
                if reg == reg2 { "same" } else { "**differs**" },
                f3(*rise),
                f3(*rise2)
            ));
        }
    }
    if differ.is_empty() {
        notes.push_str("\nEvery finished point comes out as the paper's regime.\n");
    } else {
        notes.push_str("\nWhere granbub differs from the paper:\n");
        for d in &differ {
            notes.push_str(d);
            notes.push('\n');
        }
    }
    written.extend(t.write(
        dir,
        "Fig. 5: the paper's five examples, paper vs granbub",
        &notes,
    )?);
    Ok(written)
}

fn inputs_of(scale: Scale) -> CliResult<(ModelInputs, f64)> {
    let c = scale.case();
    let i = c.model_inputs().map_err(CliError::from)?;
    Ok((i, c.w_star()))
}

/// Fig. 3a: simulated U_c* on the model's curves.
fn draw_fig3a(dir: &Path, m: &Manifest, scale: Scale) -> CliResult<Vec<PathBuf>> {
    let (inputs, w) = inputs_of(scale)?;
    let mut t = Table::new(vec![
        "d*",
        "Δρ*",
        "U_c* model (this W*)",
        "U_c* model (W* → 0)",
        "U_c* granbub (centre line)",
        "U_c* granbub (cluster cells)",
        "U_c* model at measured ε",
        "ε_c",
        "ε_b",
        "window periods",
        "status",
    ]);
    let mut pts = Vec::new();
    for p in points(FigureName::Fig3a, scale) {
        let d = p.d_star;
        let Some(p) = find(m, d, 1.0) else { continue };
        let model = inputs.gas_shift(d, w).ok().map(|g| g.u_c_star);
        let model0 = inputs.gas_shift(d, 0.0).ok().map(|g| g.u_c_star);
        let s = summary(dir, p);
        let line = s.as_ref().and_then(|s| s.measured.u_c_star_line);
        let vol = s.as_ref().and_then(|s| s.u_c_star_sim);
        if let Some(v) = line {
            pts.push(granbub_plot::Fig3Point {
                d_star: d,
                value: v,
                measure: granbub_plot::Fig3Measure::CentreLine,
            });
        }
        if let Some(v) = vol {
            pts.push(granbub_plot::Fig3Point {
                d_star: d,
                value: v,
                measure: granbub_plot::Fig3Measure::VolumeMean,
            });
        }
        let vals = [
            model,
            model0,
            line,
            vol,
            s.as_ref()
                .and_then(|s| s.measured.u_c_star_model_measured_eps),
            s.as_ref().and_then(|s| s.measured.eps_cluster),
            s.as_ref().and_then(|s| s.measured.eps_bulk),
        ];
        let periods = s
            .as_ref()
            .and_then(|s| finite(s.measured.gas_window_periods));
        let st = state_of(dir, p);
        let mut md = vec![d.to_string(), "1".to_string()];
        md.extend(vals.iter().map(|v| f3(*v)));
        md.push(periods.map_or("–".into(), |v| format!("{v:.0}")));
        md.push(st.clone());
        t.md.push(md);
        let mut csv = vec![d.to_string(), "1".to_string()];
        csv.extend(vals.iter().map(|v| raw(*v)));
        csv.push(raw(periods));
        csv.push(st);
        t.csv.push(csv);
    }
    let fig = dir.join("fig3a.png");
    // W* to 4 decimals in the legend (1/3 as 0.3333)
    let w4 = (w * 1e4).round() / 1e4;
    granbub_plot::gas_shift_figure_with_points(&fig, &inputs, &[0.0, w4], &pts)
        .map_err(CliError::from)?;
    let mut written = vec![fig];
    let notes = format!(
        "{}Model: the gas shift of Eqs. 3.1-3.3 at W* = {w:.3} and W* → 0 (ε = 0.4). Centre line: the paper's definition (U* on the cluster's cells of the gas-cell row through the cluster centre, whole vibration periods); cluster cells: the mean over all the cluster's gas cells.\n",
        scale_note(scale)
    );
    written.extend(t.write(
        dir,
        "Fig. 3a: gas shift U_c*, paper's model vs granbub",
        &notes,
    )?);
    Ok(written)
}

/// (x, u*, cluster share) rows of a run's gas_profile.csv.
fn profile(dir: &Path, p: &PointEntry) -> Option<Vec<[f64; 3]>> {
    let path = Manifest::point_dir(dir, p)
        .join(exec::RUN_DIR)
        .join(granbub_sim::output::PROFILE_CSV);
    let text = std::fs::read_to_string(path).ok()?;
    let rows: Vec<[f64; 3]> = text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<f64> = l.split(',').filter_map(|c| c.parse().ok()).collect();
            (v.len() == 3).then(|| [v[0], v[1], v[2]])
        })
        .collect();
    (!rows.is_empty()).then_some(rows)
}

/// Fig. 2d: two U* profiles with the model's levels.
fn draw_fig2d(dir: &Path, m: &Manifest, scale: Scale) -> CliResult<Vec<PathBuf>> {
    let (inputs, w) = inputs_of(scale)?;
    let width = scale.case().geometry.width;
    let mut t = Table::new(vec![
        "d*",
        "U_c* model",
        "U_b* model",
        "U_c* granbub (centre line)",
        "U* granbub beside the cluster",
        "status",
    ]);
    let mut profiles = Vec::new();
    for &d in &FIG2D_D {
        let Some(p) = find(m, d, 1.0) else { continue };
        let gs = inputs.gas_shift(d, w).ok();
        let (uc, ub) = (gs.map(|g| g.u_c_star), gs.map(|g| g.u_b_star));
        let s = summary(dir, p);
        let rows = if s.is_some() { profile(dir, p) } else { None };
        let line = s.and_then(|s| s.measured.u_c_star_line);
        let beside = rows.as_ref().and_then(|r| {
            let v: Vec<f64> = r.iter().filter(|q| q[2] == 0.0).map(|q| q[1]).collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        });
        if let Some(r) = &rows {
            profiles.push(granbub_plot::Profile {
                label: format!("d* = {d}"),
                points: r.iter().map(|q| (q[0] / width, q[1])).collect(),
                u_c_model: uc,
                u_b_model: ub,
            });
        }
        let st = state_of(dir, p);
        let vals = [uc, ub, line, beside];
        let mut md = vec![d.to_string()];
        md.extend(vals.iter().map(|v| f3(*v)));
        md.push(st.clone());
        t.md.push(md);
        let mut csv = vec![d.to_string()];
        csv.extend(vals.iter().map(|v| raw(*v)));
        csv.push(st);
        t.csv.push(csv);
    }
    let fig = dir.join("fig2d.png");
    granbub_plot::profiles_figure(
        &fig,
        &profiles,
        w,
        &format!("U* through the cluster centre, W* = {w:.2} (Fig. 2d)"),
    )
    .map_err(CliError::from)?;
    let mut written = vec![fig];
    let notes = format!(
        "{}Simulation: gas_profile.csv (U* = |ε u|/U along the gas-cell row through the cluster centre, whole vibration periods); model: U_c*, U_b* of Eqs. 3.1-3.3 (ε = 0.4).\n",
        scale_note(scale)
    );
    // on a shared fig3a folder the fig3a table stays; fig2d's goes beside it
    if dir.join("fig3a.png").exists() || marker(dir)?.is_some_and(|m| m.figure == "fig3a") {
        let md = dir.join("table_fig2d.md");
        write_text(
            &md,
            &format!(
                "# Fig. 2d: U* profiles, paper's model vs granbub\n\n{}\n{notes}",
                t.markdown()
            ),
        )?;
        let csv = dir.join("table_fig2d.csv");
        write_text(&csv, &t.csv())?;
        written.extend([md, csv]);
    } else {
        written.extend(t.write(
            dir,
            "Fig. 2d: U* profiles, paper's model vs granbub",
            &notes,
        )?);
    }
    Ok(written)
}

/// Fig. 4: the sweep's regime map and agreement table (granbub_sweep::collect).
fn draw_fig4(
    dir: &Path,
    m: &Manifest,
    scale: Scale,
    with_fig5: Option<&Path>,
) -> CliResult<Vec<PathBuf>> {
    let others: Vec<PathBuf> = with_fig5.map(Path::to_path_buf).into_iter().collect();
    let c = collect::collect_with(dir, &others).map_err(sweep::fail)?;
    let own = m.points.len();
    let (inputs, w) = inputs_of(scale)?;
    let map = RegimeMap::new(inputs, w, None).map_err(CliError::from)?;
    let mut t = Table::new(vec![
        "point (d*, Δρ*)",
        "where",
        "Δρ*_NB",
        "model regime",
        "ours",
        "confidence",
        "agrees",
        "status",
    ]);
    let pts = points(FigureName::Fig4, scale);
    for r in &c.rows {
        let (Some(d), Some(rho)) = (r.d_star, r.drho_star) else {
            continue;
        };
        // the planned values (the case's Δρ* is recomputed from the density: 0.7999...); rows
        // past the folder's own are --with-fig5's examples
        let from_fig5 = r.index >= own;
        if from_fig5 && r.status != "done" {
            continue;
        }
        let planned = if from_fig5 { &FIG5[..] } else { &pts[..] }
            .iter()
            .find(|p| (p.d_star - d).abs() < 1e-6 && (p.drho_star - rho).abs() < 1e-6);
        let what = match planned {
            Some(p) if from_fig5 => format!(
                "Fig. 5 example (paper: {})",
                p.paper_regime.map_or("–", |g| g.label())
            ),
            Some(p) => p.what.to_string(),
            None => String::new(),
        };
        // where the paper finds cones: a map point in the cone band, or Fig. 5's cone example
        let paper_cone = planned.is_some_and(|p| {
            p.what.contains("cone band") || p.paper_regime == Some(Regime::StagnantCone)
        });
        let (d, rho) = planned.map_or((d, rho), |p| (p.d_star, p.drho_star));
        let nb = map.column(d).ok().map(|c| c.nb);
        let model = r.analytic_regime.clone().unwrap_or_default();
        let ours = r.regime.clone().unwrap_or_default();
        let agrees = if r.status != "done" {
            String::new()
        } else if ours == model {
            "yes".into()
        } else if ours == "stagnant_cone" && paper_cone {
            "cone (no model line)".into()
        } else {
            "no".into()
        };
        let point = format!("({d}, {rho})");
        t.md.push(vec![
            point.clone(),
            what.clone(),
            f3(nb),
            regime_label(&model),
            if ours.is_empty() {
                "–".into()
            } else {
                regime_label(&ours)
            },
            r.confidence.clone().unwrap_or_else(|| "–".into()),
            if agrees == "no" {
                "**no**".into()
            } else {
                agrees.clone()
            },
            r.status.clone(),
        ]);
        t.csv.push(vec![
            point,
            what,
            raw(nb),
            model,
            ours,
            r.confidence.clone().unwrap_or_default(),
            agrees,
            r.status.clone(),
        ]);
    }
    let mut written = Vec::new();
    let fig = dir.join("fig4.png");
    if let Some(src) = c.maps.first() {
        let bytes = std::fs::read(src).map_err(|e| io_err(src, e))?;
        granbub_dem::io::write_atomic_bytes(&fig, &bytes).map_err(|e| io_err(&fig, e))?;
        written.push(fig);
    }
    let mut notes = format!(
        "{}Model regime: the analytic map of section 5 (no cone band: the paper gives none); its Δρ*_NB at W* = {w:.3}.\n\nAgreement (rows: model, columns: granbub, finished runs):\n\n```\n{}```\n",
        scale_note(scale),
        collect::agreement_table(&c.agreement)
    );
    if c.cone_band.is_empty() {
        notes.push_str("\nNo point came out as a stagnant cone: no cone band estimated.\n");
    } else {
        notes.push_str("\nStagnant cone band from the simulations (largest Δρ* classified stagnant cone per d*):\n");
        for (d, up) in &c.cone_band {
            notes.push_str(&format!("- d* = {d}: Δρ*_upper ≥ {up}\n"));
        }
    }
    if let Some(f5) = with_fig5 {
        notes.push_str(&format!(
            "\nRows \"Fig. 5 example\": the points of the fig5 folder {} (same case; their own end times), counted in the map, the agreement and the cone band.\n",
            f5.display()
        ));
    }
    written.extend(t.write(
        dir,
        &format!(
            "Fig. 4: regime map at W* = {w:.2}, model vs granbub ({} points)",
            t.md.len()
        ),
        &notes,
    )?);
    written.push(c.results_csv);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_cases_keep_the_papers_w_star_and_materials() {
        let paper = Scale::Paper.case();
        let reduced = Scale::Reduced.case();
        assert!((paper.w_star() - 0.15).abs() < 1e-12);
        assert!((reduced.w_star() - 0.15).abs() < 1e-12);
        assert_eq!(reduced.bulk, paper.bulk);
        assert_eq!(reduced.gas, paper.gas);
        assert_eq!(reduced.material, paper.material);
        assert_eq!(reduced.vibration, paper.vibration);
        assert_eq!(reduced.geometry.depth, paper.geometry.depth);
        for (r, p) in [
            (reduced.geometry.width, paper.geometry.width),
            (reduced.geometry.fill_height, paper.geometry.fill_height),
            (reduced.geometry.freeboard, paper.geometry.freeboard),
            (reduced.cluster.width, paper.cluster.width),
            (reduced.cluster.bottom_offset, paper.cluster.bottom_offset),
        ] {
            assert!((r / p - 0.6).abs() < 1e-12, "{r} / {p}");
        }
        let n = reduced.derived().particles as f64;
        assert!((1.2e5..1.45e5).contains(&n), "{n}");
        let tiny = Scale::Tiny.case();
        assert!(tiny.derived().particles < 6000);
    }

    #[test]
    fn fig4_points_lie_in_the_regions_they_name() {
        let map = RegimeMap::paper();
        let mut regions = std::collections::BTreeSet::new();
        for p in FIG4 {
            let col = map.column(p.d_star).unwrap();
            let r = col.classify(p.drho_star);
            let ok = match p.what {
                "below Δρ* = 1" => p.drho_star < 1.0 && r == Regime::RisingBubble,
                "between Δρ* = 1 and Δρ*_NB" => r == Regime::DisintegratingBubble,
                "above Δρ*_NB" => p.d_star < 1.0 && r == Regime::SinkingDroplet,
                "below Δρ*_NB" => r == Regime::RisingBubble,
                "between Δρ*_NB and Δρ* = 1" => r == Regime::RisingFinger,
                w if w.contains("cone band") => p.d_star > 1.0 && (1.0..1.3).contains(&p.drho_star),
                "well above Δρ* = 1" => r == Regime::SinkingDroplet && p.drho_star > 1.5,
                other => panic!("unknown region {other}"),
            };
            assert!(ok, "{p:?}: {r:?}, NB = {}", col.nb);
            // a margin to both lines (at d* = 0.75 they are only 0.059 apart)
            assert!((p.drho_star - col.nb).abs() > 0.025, "{p:?} NB {}", col.nb);
            assert!((p.drho_star - 1.0).abs() > 0.025, "{p:?}");
            regions.insert(p.what);
        }
        assert!(FIG4.len() >= 12 && regions.len() == 7);
        for p in FIG5 {
            let r = map.classify(p.d_star, p.drho_star).unwrap();
            if p.paper_regime != Some(Regime::StagnantCone) {
                assert_eq!(Some(r), p.paper_regime, "{p:?}");
            }
        }
    }

    #[test]
    fn gas_shift_runs_hold_two_periods_and_times_scale() {
        for s in [Scale::Paper, Scale::Reduced] {
            // the case a gas-shift point runs: its sweep's [set] over the scale's case
            let sw = granbub_sweep::spec::Sweep::parse(&sweep_text(FigureName::Fig3a, s)).unwrap();
            let sets: Vec<String> = sw
                .file
                .set
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect();
            let c = Case::from_toml_str(&s.case_text(), &sets).unwrap();
            assert_eq!(c.time.end_time, gas_shift_end_time(&c));
            assert_eq!(c.output.gas_window_end, Some(c.time.end_time));
            let (t0, t1) = granbub_sim::output::gas_shift_window(&c);
            assert!(((t1 - t0) * c.vibration.frequency - 2.0).abs() < 1e-9);
            assert!(
                (t1 - c.time.end_time).abs() < 1e-9,
                "the window is the run after t0"
            );
            // without the key the same run would hold less than one period in its first quarter
            let mut auto = c.clone();
            auto.output.gas_window_end = None;
            let (a, b) = granbub_sim::output::gas_shift_window(&auto);
            assert!((b - a) * c.vibration.frequency < 2.0 - 1e-9);
        }
        let rb = FIG5[0];
        assert_eq!(end_time(FigureName::Fig5, Scale::Paper, &rb), 2.0);
        assert_eq!(end_time(FigureName::Fig5, Scale::Reduced, &rb), 2.0);
        assert_eq!(end_time(FigureName::Fig5, Scale::Tiny, &rb), TINY_END);
    }

    #[test]
    fn sweep_files_parse_and_name_the_papers_points() {
        for f in [
            FigureName::Fig5,
            FigureName::Fig3a,
            FigureName::Fig2d,
            FigureName::Fig4,
        ] {
            for s in [Scale::Paper, Scale::Reduced, Scale::Tiny] {
                let text = sweep_text(f, s);
                let sw = granbub_sweep::spec::Sweep::parse(&text)
                    .unwrap_or_else(|e| panic!("{f:?} {s:?}: {e}\n{text}"));
                assert_eq!(sw.points.len(), points(f, s).len());
            }
        }
        // fig2d's points are fig3a's (same keys, values and fixed settings): a shared folder
        for s in [Scale::Paper, Scale::Reduced, Scale::Tiny] {
            let a = granbub_sweep::spec::Sweep::parse(&sweep_text(FigureName::Fig3a, s)).unwrap();
            let d = granbub_sweep::spec::Sweep::parse(&sweep_text(FigureName::Fig2d, s)).unwrap();
            assert_eq!(a.fixed, d.fixed);
            for p in &d.points {
                assert!(a.points.contains(p), "{s:?}");
            }
        }
    }
}
