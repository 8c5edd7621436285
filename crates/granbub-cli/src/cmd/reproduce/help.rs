//! `granbub reproduce --help`: the figures, their points and what they cost on this machine.

use super::*;

/// The rate for cost estimates: the last run's on this machine, else the benchmark's.
pub(super) fn rate(cache: &Path) -> granbub_sim::rate::Measured {
    granbub_sim::rate::recorded(cache).unwrap_or_else(|| granbub_sim::rate::Measured {
        particle_steps_per_second: granbub_sim::case::BENCHMARK_PARTICLE_STEPS_PER_SECOND,
        source: "the DEM benchmark's rate; no run recorded on this machine".into(),
        coupled: false,
    })
}

/// What an estimate at rate `m` leaves out: a coupled run's rate includes the gas, the DEM's
/// does not.
pub(super) fn rate_scope(m: &granbub_sim::rate::Measured) -> &'static str {
    if m.coupled {
        "the gas included"
    } else {
        "DEM only; the gas adds to it"
    }
}

/// (particles of the largest point, particle-steps in all) of a figure at a scale.
pub(super) fn cost(figure: FigureName, scale: Scale) -> (usize, f64) {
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

pub(super) fn point_list(figure: FigureName, scale: Scale) -> String {
    points(figure, scale)
        .iter()
        .map(|p| format!("({}, {})", p.d_star, p.drho_star))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The long help: figures, points, scales, cost, resuming, Slurm. Built only when the command
/// line names `reproduce` (it resolves every point's case for the cost).
pub(super) fn help_text() -> String {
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
        "         rise speed, U_c* ours vs model, Δρ*_NB at our U_c*, ε_c, ε_b, U/U_mf, u_c/U_mf,c,"
    );
    let _ = writeln!(s, "         simulated and wall time, stop reason).");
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
        "         them), the agreement table with the paper's criterion at each run's own gas shift"
    );
    let _ = writeln!(
        s,
        "         (Δρ*_NB at our U_c*, u_c/U_mf,c) beside how its cluster moved, results.csv."
    );
    let _ = writeln!(s, "         (Tiny scale: 2 of the fig3a and fig4 points.)");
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
