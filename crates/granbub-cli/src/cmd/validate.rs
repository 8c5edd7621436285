//! `granbub validate NAME [--json]`: the built-in verification cases of the gas phase and the
//! CFD-DEM coupling (`granbub_cfd::validate`), each printing measured value, expected value,
//! tolerance and pass/fail. `granbub validate all` runs every case; the exit status is 1 if any
//! check fails.

use crate::error::{CliError, CliResult};
use clap::{Args, ValueEnum};
use granbub_cfd::validate::{run_case, CaseReport, Size, CASES};
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Case: packed-bed, fluidization, gas-shift, mass-conservation, or all.
    name: String,
    /// Print JSON: the case's object for a single report, else {"pass", "cases": [...]}.
    #[arg(long)]
    json: bool,
    /// Size: `full` (minutes on 2 cores) or `test` (seconds, what the test suite runs).
    #[arg(long, value_enum, default_value_t = SizeArg::Full)]
    size: SizeArg,
    /// Folder for the CSV outputs (gas-shift U* profiles).
    #[arg(long, default_value = ".")]
    out: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SizeArg {
    Test,
    Full,
}

pub fn run(a: ValidateArgs) -> CliResult {
    let names: Vec<&str> = if a.name == "all" {
        CASES.to_vec()
    } else if CASES.contains(&a.name.as_str()) {
        vec![a.name.as_str()]
    } else {
        return Err(CliError::usage(format!(
            "unknown case `{}`: one of {}, all",
            a.name,
            CASES.join(", ")
        )));
    };
    let size = match a.size {
        SizeArg::Test => Size::Test,
        SizeArg::Full => Size::Full,
    };
    let mut reports: Vec<CaseReport> = Vec::new();
    for name in names {
        eprintln!("running {name} ...");
        let r = run_case(name, size).map_err(|e| CliError::failure(format!("{name}: {e}")))?;
        for rep in &r {
            if let Some((file, content)) = &rep.csv {
                std::fs::create_dir_all(&a.out)
                    .map_err(|e| CliError::failure(format!("--out {}: {e}", a.out.display())))?;
                let path = a.out.join(file);
                granbub_dem::io::write_atomic_bytes(&path, content.as_bytes())
                    .map_err(|e| CliError::failure(format!("{}: {e}", path.display())))?;
                eprintln!("wrote {}", path.display());
            }
            if !a.json {
                print_report(rep);
            }
        }
        reports.extend(r);
    }
    let pass = reports.iter().all(|r| r.passed());
    if a.json {
        let v = if reports.len() == 1 {
            reports[0].to_json()
        } else {
            serde_json::json!({
                "pass": pass,
                "cases": reports.iter().map(|r| r.to_json()).collect::<Vec<_>>(),
            })
        };
        println!("{v}");
    }
    if pass {
        Ok(())
    } else {
        let failed: Vec<String> = reports
            .iter()
            .filter(|r| !r.passed())
            .map(|r| r.name.clone())
            .collect();
        Err(CliError::failure(format!(
            "validation failed: {}",
            failed.join(", ")
        )))
    }
}

fn print_report(r: &CaseReport) {
    println!("{}: {}", r.name, if r.passed() { "PASS" } else { "FAIL" });
    for c in &r.checks {
        let tol = if c.absolute {
            if c.expected == 0.0 {
                format!("<= {:.3e}", c.tolerance)
            } else {
                format!(">= {:.3e}", c.expected)
            }
        } else {
            format!("± {:.1} %", 100.0 * c.tolerance)
        };
        println!(
            "  [{}] {}: measured {:.6e}, expected {:.6e}, tolerance {}",
            if c.pass { "pass" } else { "FAIL" },
            c.what,
            c.measured,
            c.expected,
            tol
        );
    }
}
