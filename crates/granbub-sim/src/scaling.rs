//! Thread scaling of a run's step (`granbub bench threads`): the newest checkpoint of a run
//! continued on each thread count in turns, in one process (so that every count sees the same
//! machine speed), the wall time of each part of the step per count, and what more threads would
//! give.
//!
//! The estimate for T threads takes each part of the step apart:
//! - the force pass (pair pass with the per-particle work, most of a step) by the schedule of its
//!   blocks ([`granbub_dem::parallel::dataflow_makespan`] over the blocks' work of the current
//!   list, [`granbub_dem::system::DemSystem::block_work`]): t(T) = t(1) M(T) / M(1), checked
//!   against the measured t(2);
//! - every other part by Amdahl's law with the parallel share f measured from 1 to 2 threads,
//!   t(2) = t(1) (1 − f + f/2), so t(T) = t(1) (1 − f + f/T) (f clamped to 0..1).
//!
//! Both assume that a thread runs as fast beside T − 1 others as alone: memory bandwidth shared
//! by the threads, a smaller share of cache per thread and a clock that drops with the cores in
//! use are not in the model, so it is an upper bound on the speed-up.

use crate::case::Case;
use crate::engine::Engine;
use crate::error::SimError;
use crate::output::StepProfile;
use crate::restart;
use crate::run::engine_from_checkpoint;
use granbub_dem::parallel::dataflow_makespan;
use std::path::Path;
use std::time::Instant;

/// What `bench threads` measured and estimates.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ScalingReport {
    /// The run folder.
    pub run: String,
    /// Simulated time of the checkpoint continued \[s\].
    pub from_time: f64,
    /// Particles.
    pub particles: usize,
    /// DEM steps per turn.
    pub steps_per_turn: u64,
    /// Turns per thread count.
    pub rounds: usize,
    /// Per thread count measured: the parts summed over its turns.
    pub measured: Vec<StepProfile>,
    /// Particle-steps per second per thread count (total over its turns).
    pub particle_steps_per_second: Vec<(usize, f64)>,
    /// Pairs of the half list per particle (each pair once: the candidates a row tests).
    pub candidates_per_particle: f64,
    /// Touching pairs per particle (each once: the contacts a row computes).
    pub contacts_per_particle: f64,
    /// Bytes of the DEM's state per particle (particle arrays, lists with history, sums).
    pub bytes_per_particle: f64,
    /// Blocks of the force pass.
    pub blocks: usize,
    /// Rows per block.
    pub block_rows: usize,
    /// The blocks' work (rows + candidates + contacts): smallest, mean and largest.
    pub block_work_min_mean_max: [f64; 3],
    /// The parallel share f of each part other than the force pass, from 1 to 2 threads.
    pub parallel_share: Vec<(String, f64)>,
    /// The force pass's speed-up from 1 to 2 threads: measured, and by the block schedule.
    pub force_pass_speedup_2_measured: f64,
    /// See `force_pass_speedup_2_measured`.
    pub force_pass_speedup_2_model: f64,
    /// Estimated speed-up of the whole step over 1 thread, and of the force pass alone, for
    /// T = 1, 2, 4, 8, 16, 32, 64.
    pub estimate: Vec<ThreadEstimate>,
}

/// The estimate for one thread count.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ThreadEstimate {
    /// Threads.
    pub threads: usize,
    /// Force pass speed-up over 1 thread (block schedule).
    pub force_pass: f64,
    /// Whole step speed-up over 1 thread.
    pub step: f64,
    /// Share of the step's time in parts other than the force pass at this thread count.
    pub other_share: f64,
}

/// The thread counts of the estimate.
pub const ESTIMATE_THREADS: [usize; 7] = [1, 2, 4, 8, 16, 32, 64];

/// Continues the newest checkpoint of the run folder `dir` for `intervals` coupling intervals per
/// turn on 1 and on 2 threads, `rounds` turns each (1, 2, 2, 1, 1, 2, ...), after one warm-up
/// interval each, and estimates more threads from it (module doc). Nothing is written to `dir`.
pub fn measure(
    dir: &Path,
    intervals: u64,
    rounds: usize,
    log: &mut dyn FnMut(&str),
) -> Result<ScalingReport, SimError> {
    if intervals == 0 || rounds == 0 {
        return Err(SimError::Input(
            "--intervals and --rounds must be at least 1".into(),
        ));
    }
    let case = crate::run::read_run_case(dir)?;
    let (r, _) = restart::load_of_case(dir, &case);
    let r = r.map_err(|e| {
        SimError::Input(format!(
            "{e}: `bench threads` continues a run's checkpoint (run it for one checkpoint interval first)"
        ))
    })?;
    let threads = [1usize, 2];
    let mut engines = Vec::new();
    for &t in &threads {
        let mut e = engine_from_checkpoint(&case, &r, Some(t))?;
        e.advance()?;
        engines.push(e);
    }
    let from_time = engines[0].dem().time();
    log(&format!(
        "{}: {} particles from t = {:.4} s, {rounds} turns of {intervals} intervals on 1 and 2 threads",
        dir.display(),
        engines[0].dem().particles.len(),
        from_time
    ));
    let mut measured = vec![StepProfile::default(); threads.len()];
    for round in 0..rounds {
        for k in 0..threads.len() {
            let k = if round % 2 == 0 {
                k
            } else {
                threads.len() - 1 - k
            };
            let e = &mut engines[k];
            let p = turn(e, &case, intervals)?;
            measured[k].add(&p);
        }
        log(&format!(
            "round {}: {}",
            round + 1,
            threads
                .iter()
                .zip(&measured)
                .map(|(t, m)| format!(
                    "{t} thread(s) {:.3e} particle-steps/s",
                    rate(m, engines[0].dem().particles.len())
                ))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let n = engines[0].dem().particles.len();
    let work = engines[0].dem().block_work();
    let (one, two) = (&measured[0], &measured[1]);
    let m1 = dataflow_makespan(&work, 1);
    let fp_model = |t: usize| m1 / dataflow_makespan(&work, t).max(1e-300);
    let share = |a: f64, b: f64| {
        if a > 0.0 {
            (2.0 * (1.0 - b / a)).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    let others: Vec<(String, f64, f64)> = one
        .parts()
        .iter()
        .zip(two.parts().iter())
        .filter(|(a, _)| a.0 != "force pass")
        .map(|(a, b)| (a.0.to_string(), a.1, share(a.1, b.1)))
        .collect();
    let estimate = ESTIMATE_THREADS
        .iter()
        .map(|&t| {
            let fp = one.force_pass / fp_model(t);
            let rest: f64 = others
                .iter()
                .map(|(_, t1, f)| t1 * (1.0 - f + f / t as f64))
                .sum();
            ThreadEstimate {
                threads: t,
                force_pass: fp_model(t),
                step: one.time_loop / (fp + rest),
                other_share: rest / (fp + rest),
            }
        })
        .collect();
    let mean = work.iter().sum::<f64>() / work.len().max(1) as f64;
    Ok(ScalingReport {
        run: dir.display().to_string(),
        from_time,
        particles: n,
        steps_per_turn: one.steps / rounds as u64,
        rounds,
        particle_steps_per_second: threads
            .iter()
            .zip(&measured)
            .map(|(&t, m)| (t, rate(m, n)))
            .collect(),
        candidates_per_particle: engines[0].dem().neighbours.n_pairs() as f64 / n.max(1) as f64,
        contacts_per_particle: engines[0].dem().stats.contacts as f64 / n.max(1) as f64,
        bytes_per_particle: engines[0].dem().bytes_per_particle(),
        blocks: work.len(),
        block_rows: engines[0].dem().neighbours.block,
        block_work_min_mean_max: [
            work.iter().cloned().fold(f64::INFINITY, f64::min),
            mean,
            work.iter().cloned().fold(0.0, f64::max),
        ],
        parallel_share: others.iter().map(|(n, _, f)| (n.clone(), *f)).collect(),
        force_pass_speedup_2_measured: one.force_pass / two.force_pass,
        force_pass_speedup_2_model: fp_model(2),
        estimate,
        measured,
    })
}

/// Particle-steps per second of a profile.
fn rate(p: &StepProfile, n: usize) -> f64 {
    p.steps as f64 * n as f64 / p.time_loop.max(1e-12)
}

/// One turn: `intervals` coupling intervals with the guards, profiled.
fn turn(e: &mut Engine, case: &Case, intervals: u64) -> Result<StepProfile, SimError> {
    e.reset_profile();
    let t0 = Instant::now();
    let mut steps = 0;
    let mut checks = 0.0;
    for _ in 0..intervals {
        steps += e.advance()?;
        let c = Instant::now();
        e.check(case)?;
        checks += c.elapsed().as_secs_f64();
    }
    let time_loop = t0.elapsed().as_secs_f64();
    Ok(e.profile(time_loop, checks, 0.0, steps))
}
