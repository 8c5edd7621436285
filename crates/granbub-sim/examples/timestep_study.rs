//! The time-step study's tables and rule (docs/timestep.md, section 2) from its runs: every run
//! folder under DIR/points/ (a sweep folder: DIR/points/NAME/run/; an export:
//! DIR/points/NAME/), grouped by the cluster (d*, Δρ*), one row per run and the rule of
//! `granbub_sim::compare::time_step_rule` for each time step against 0.1 T_R.
//!
//! `cargo run --release -p granbub-sim --example timestep_study -- docs/data/dt-study-seeds`
use granbub_sim::compare::{time_step_rule, RULE_QUANTITIES};
use std::path::Path;

fn main() {
    let dir = std::env::args().nth(1).unwrap_or_else(|| {
        eprintln!("error: usage: timestep_study DIR (a sweep folder or its export)");
        std::process::exit(2)
    });
    let runs = granbub_sim::compare::study_runs(Path::new(&dir)).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    });
    let mut clusters: Vec<(f64, f64)> = runs.iter().map(|r| (r.2.d_star, r.2.drho_star)).collect();
    clusters.sort_by(|a, b| a.partial_cmp(b).unwrap());
    clusters.dedup();
    for (d, rho) in clusters {
        let mut these: Vec<_> = runs
            .iter()
            .filter(|r| r.2.d_star == d && r.2.drho_star == rho)
            .cloned()
            .collect();
        these.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        println!("\n(d*, Δρ*) = ({d}, {rho:.2})\n");
        println!(
            "| f | seed | regime | confidence | steps | rise speed [W_c/s] | U_c* | ε_b | ε_c |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        let o = |x: Option<f64>, p: usize| x.map_or("–".into(), |v| format!("{v:.p$}"));
        for (f, s, r) in &these {
            println!(
                "| {f} | {s} | {} | {} | {} | {} | {} | {} | {} |",
                r.regime,
                r.confidence,
                r.steps,
                o(r.rise_speed_w_c_per_s, 3),
                o(r.u_c_star_line, 4),
                o(r.eps_bulk, 4),
                o(r.eps_cluster, 4)
            );
        }
        let rule = time_step_rule(&these, 0.1).unwrap_or_else(|e| {
            eprintln!("error: ({d}, {rho}): {e}");
            std::process::exit(2)
        });
        println!(
            "\n| f | seeds | regimes as at 0.1 | {} | holds |",
            RULE_QUANTITIES
                .iter()
                .map(|q| format!("{q}: mean (|Δ| / s at 0.1)"))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        println!("|---|---|---|---|---|---|---|---|");
        for r in &rule {
            println!(
                "| {} | {} | {} | {} | {} |",
                r.fraction,
                r.seeds.len(),
                if r.regimes_agree { "yes" } else { "**no**" },
                (0..4)
                    .map(|q| {
                        let m = format!("{:.4} ({:.2})", r.mean[q], r.ratio[q]);
                        if r.ratio[q] > 1.0 {
                            format!("**{m}**")
                        } else {
                            m
                        }
                    })
                    .collect::<Vec<_>>()
                    .join(" | "),
                if r.holds() { "yes" } else { "**no**" }
            );
        }
    }
}
