//! `granbub`: the analytic model of granular bubbles and droplets (Metzger et al., JFM 2022)
//! on the command line.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;
mod error;

/// granbub — granular bubbles and droplets in a vibrated, aerated bed (Metzger et al., JFM 2022).
///
/// A cluster of particles (diameter d_c, density ρ_c, width W_c) inside a bed of other particles
/// (d_b, ρ_b, bed width W) rises or sinks depending on d* = d_c/d_b, Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g)
/// and W* = W_c/W. Defaults are the paper's: ε = 0.4, d_b = 1.16 mm, ρ_b = 6000 kg/m³, air
/// (ρ_g = 1.2 kg/m³, ν = 1.5e-5 m²/s), Ar_b = 3.402e5, Re_b = Re_mf,b = 88.75.
#[derive(Debug, Parser)]
#[command(name = "granbub", version, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Gas shift, neutral buoyancy limit and regime of one cluster (or a curve over d*).
    Model(cmd::model::ModelArgs),
    /// Draw the regime map (paper Fig. 4) to a .png or .svg file.
    Map(cmd::map::MapArgs),
    /// Draw the model curves of paper Fig. 3 (gas shift, neutral buoyancy) to a .png or .svg file.
    Plot(cmd::plot::PlotArgs),
    /// Benchmarks: `granbub bench dem` times the DEM engine (particle-steps per second).
    Bench(cmd::bench::BenchArgs),
    /// Verification cases of the gas phase and the CFD-DEM coupling (`all` runs every case).
    Validate(cmd::validate::ValidateArgs),
    /// Parameter sweeps: plan, run locally or as a Slurm job array, collect the regime map.
    Sweep(cmd::sweep::SweepArgs),
    /// Validate a cluster case (file or --case paper|demo) and print its derived numbers.
    Check(cmd::check::CheckArgs),
    /// Prepare the bed and run a cluster case (gas on, box vibrating) into --out DIR.
    Run(cmd::run::RunArgs),
    /// Continue a run folder from its newest valid checkpoint (after Ctrl-C, SIGTERM, a crash).
    Resume(cmd::resume::ResumeArgs),
    /// Classify the cluster of a run folder into a regime (updates summary.json; a run not yet
    /// finished: from its newest checkpoint so far, writing nothing).
    Analyze(cmd::analyze::AnalyzeArgs),
    /// Draw the figures of a run folder.
    Render(cmd::render::RenderArgs),
    /// Runs side by side: regime, rise, U_c*, ε and cost per run folder, and one rise figure.
    Compare(cmd::compare::CompareArgs),
    /// Reproduce a figure of the paper (fig5, fig3a, fig2d, fig4) at --scale paper|reduced|tiny.
    Reproduce(cmd::reproduce::ReproduceArgs),
    /// Run the demo: a reduced bed in which a granular bubble rises (minutes on 2 cores).
    Demo(cmd::demo::DemoArgs),
}

impl Command {
    /// Whether the command only computes and prints (no run, no sweep, no folder it keeps
    /// writing to): such a command may simply end when its reader goes away.
    fn prints_only(&self) -> bool {
        !matches!(
            self,
            Command::Run(_)
                | Command::Resume(_)
                | Command::Demo(_)
                | Command::Sweep(_)
                | Command::Reproduce(_)
        )
    }
}

/// Restores the default action of SIGPIPE (end the process quietly), which the Rust runtime
/// sets to "ignore": `granbub model curve --csv | head` then stops like any Unix filter
/// (shell status 141) instead of panicking on the first write after `head` has gone.
fn quiet_on_closed_pipe() {
    // SAFETY: signal(2) with SIG_DFL, before the command starts any thread; no handler runs.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// The message of a `println!` that could not write standard output (a full disk, a closed
/// descriptor): the Rust runtime panics with it.
const STDOUT_PANIC: &str = "failed printing to stdout";

/// A panic of a failed write to standard output becomes a one-line error and exit 2 (a full
/// disk under `granbub model ... > file`), with the default panic message kept for any other
/// panic (a defect).
fn stdout_errors_exit_2() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if let Some(why) = msg.strip_prefix(STDOUT_PANIC) {
            eprintln!(
                "error: cannot write the output to standard output: {}",
                why.trim_start_matches(':').trim()
            );
            std::process::exit(2);
        }
        default(info);
    }));
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if cli.command.prints_only() {
        quiet_on_closed_pipe();
    }
    stdout_errors_exit_2();
    let result = match cli.command {
        Command::Model(args) => cmd::model::run(args),
        Command::Map(args) => cmd::map::run(args),
        Command::Plot(args) => cmd::plot::run(args),
        Command::Bench(args) => cmd::bench::run(args),
        Command::Validate(args) => cmd::validate::run(args),
        Command::Sweep(args) => cmd::sweep::run(args),
        Command::Check(args) => cmd::check::run(args),
        Command::Run(args) => cmd::run::run(args),
        Command::Resume(args) => cmd::resume::run(args),
        Command::Analyze(args) => cmd::analyze::run(args),
        Command::Render(args) => cmd::render::run(args),
        Command::Compare(args) => cmd::compare::run(args),
        Command::Demo(args) => cmd::demo::run(args),
        Command::Reproduce(args) => cmd::reproduce::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", error::shorten(&e.to_string()));
            e.exit_code()
        }
    }
}
