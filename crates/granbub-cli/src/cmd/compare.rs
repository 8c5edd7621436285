//! `granbub compare DIR...`: runs side by side (a convergence study, a seed spread, two scales).

use crate::error::{CliError, CliResult};
use clap::Args;
use granbub_sim::compare::{csv, read_run, rise_figure, table};
use std::path::PathBuf;

/// Prints one row per run folder (regime, centroid rise, rise speed, U_c* on the centre line,
/// ε_c, ε_b, dt, steps, wall time) and draws the centroid rise of all of them in one figure.
///
/// Example, the time-step study:
///   granbub compare dt-study/points/*rayleigh_fraction* --label time.rayleigh_fraction,seed --out dt.png
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Run folders (each with case.toml and cluster.csv; summary.json once finished).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Label each run by the values of these case keys, comma-separated (e.g.
    /// time.rayleigh_fraction,seed or gas.cell_size); default: the folder's name.
    #[arg(long)]
    label: Option<String>,
    /// Draw the centroid rise of every run to this PNG file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write the table as CSV to this file.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Title of the figure.
    #[arg(long, default_value = "Centroid rise")]
    title: String,
}

pub fn run(a: CompareArgs) -> CliResult {
    if let (Some(o), Some(c)) = (&a.out, &a.csv) {
        let same = o == c
            || std::fs::canonicalize(o)
                .ok()
                .zip(std::fs::canonicalize(c).ok())
                .is_some_and(|(x, y)| x == y);
        if same {
            return Err(CliError::usage(format!(
                "--out and --csv are the same file {}: give each its own (the figure would overwrite the table)",
                o.display()
            )));
        }
    }
    let mut runs = Vec::new();
    for d in &a.dirs {
        runs.push(read_run(d, a.label.as_deref()).map_err(CliError::usage)?);
    }
    print!("{}", table(&runs));
    if let Some(p) = &a.csv {
        granbub_dem::io::write_atomic_bytes(p, csv(&runs).as_bytes())
            .map_err(|e| CliError::usage(format!("--csv {}: {e}", p.display())))?;
        println!("{}", p.display());
    }
    if let Some(p) = &a.out {
        rise_figure(p, &runs, &a.title)
            .map_err(|e| CliError::usage(format!("--out {}: {e}", p.display())))?;
        println!("{}", p.display());
    }
    Ok(())
}
