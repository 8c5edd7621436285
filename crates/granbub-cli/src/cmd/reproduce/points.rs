//! The figures' points: which (d*, Δρ*) each figure runs at each scale, for how long, and the
//! sweep file that plans them.

use super::*;

/// The reduced scale's case file (W* = 0.15, lengths of the paper × 0.6).
pub const REDUCED_TOML: &str = include_str!("../../../../../cases/reduced.toml");
/// The tiny scale's case file (a test of the command, seconds per point).
pub const TINY_TOML: &str = include_str!("../../../../../cases/tiny.toml");

/// dt of every reproduction's runs as a fraction of the smallest Rayleigh time, at every scale.
/// Every shipped point (docs/reproduction) ran at 0.15 T_R, and `--seed-from` takes over only
/// points whose case is the planned one; so the figures' plans keep 0.15 T_R while a user's case
/// runs at the built-in 0.2 ([`granbub_sim::case::DEFAULT_RUN_RAYLEIGH_FRACTION`];
/// docs/timestep.md, section 2: both hold the physics by the four-seed rule). cases/reduced.toml
/// and cases/tiny.toml set it; a test holds every scale's case to it.
pub const REPRODUCTION_RAYLEIGH_FRACTION: f64 = 0.15;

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
    pub(super) fn name(self) -> &'static str {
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
    /// The paper's bed (built-in `paper` case, at the reproductions' dt = 0.15 T_R): W = 200 mm,
    /// W_c = 30 mm, H = 250 mm.
    Paper,
    /// cases/reduced.toml: W* = 0.15 kept, lengths × 0.6 (W = 120 mm, W_c = 18 mm, H = 150 mm).
    Reduced,
    /// cases/tiny.toml: a check of the command in seconds per point (not a reproduction).
    Tiny,
}

impl Scale {
    pub(super) fn name(self) -> &'static str {
        match self {
            Scale::Paper => "paper",
            Scale::Reduced => "reduced",
            Scale::Tiny => "tiny",
        }
    }

    /// Lengths relative to the paper's.
    pub(super) fn length_ratio(self) -> f64 {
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
    pub(super) fn time_ratio(self) -> f64 {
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
                {
                    let mut paper = Case::paper();
                    paper.time.rayleigh_fraction = Some(REPRODUCTION_RAYLEIGH_FRACTION);
                    paper.to_toml()
                }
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
pub(super) const TINY_END: f64 = 0.03;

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

pub(super) const fn pt(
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
    let t0 = granbub_sim::output::GAS_WINDOW_START;
    let t = if case.vibration.amplitude > 0.0 {
        t0 + 2.0 / f
    } else {
        t0 + 0.2
    };
    (t * 100.0 - 1e-6).ceil() / 100.0
}

/// Whether a figure's points measure the gas shift only (Figs. 3a, 2d).
pub(super) fn gas_shift_figure(figure: FigureName) -> bool {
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
pub(super) fn strip_interval(figure: FigureName, scale: Scale) -> f64 {
    match (figure, scale) {
        (_, Scale::Tiny) => 0.01,
        (FigureName::Fig3a | FigureName::Fig2d, _) => 0.25,
        (_, s) => (0.25 * s.length_ratio() * 100.0).round() / 100.0,
    }
}

pub(super) fn fnum(x: f64) -> String {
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
    fn every_scale_runs_at_the_reproductions_time_step_as_its_shipped_points_did() {
        for s in [Scale::Paper, Scale::Reduced, Scale::Tiny] {
            let c = s.case();
            assert_eq!(
                c.time.rayleigh_fraction,
                Some(REPRODUCTION_RAYLEIGH_FRACTION),
                "{}",
                s.name()
            );
            assert_eq!(c.time.dt, None, "{}", s.name());
        }
        // the built-in case runs at its own step: without the pin a plan would change
        assert_ne!(
            Case::paper().time.rayleigh_fraction,
            Some(REPRODUCTION_RAYLEIGH_FRACTION)
        );
        // each shipped export's case file is its scale's case, and so is every shipped point's
        let docs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/reproduction");
        let mut points = 0;
        for s in [Scale::Paper, Scale::Reduced] {
            for f in [FigureName::Fig3a, FigureName::Fig4, FigureName::Fig5] {
                let root = docs.join(format!("{}-{}", f.name(), s.name()));
                let Ok(text) = std::fs::read_to_string(root.join("case.toml")) else {
                    continue;
                };
                assert_eq!(
                    Case::from_toml_str(&text, &[]).unwrap(),
                    s.case(),
                    "{}",
                    root.display()
                );
                for p in std::fs::read_dir(root.join("points")).unwrap() {
                    let case = p.unwrap().path().join("case.toml");
                    // fig3a-reduced's points were exported before points carried their case
                    let Ok(text) = std::fs::read_to_string(&case) else {
                        continue;
                    };
                    let c = Case::from_toml_str(&text, &[]).unwrap();
                    assert_eq!(
                        c.time.rayleigh_fraction,
                        Some(REPRODUCTION_RAYLEIGH_FRACTION),
                        "{}",
                        case.display()
                    );
                    points += 1;
                }
            }
        }
        assert!(points >= 21, "{points} shipped points with their case");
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
            // without the key the window is the same: every run's window is two periods
            let mut auto = c.clone();
            auto.output.gas_window_end = None;
            assert_eq!(granbub_sim::output::gas_shift_window(&auto), (t0, t1));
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
