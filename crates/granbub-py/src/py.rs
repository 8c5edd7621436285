//! The extension module `granbub._granbub`: thin PyO3 wrappers over the crate root. Arrays
//! cross as little-endian float64 `bytes` (abi3 has no buffer protocol before 3.11); the Python
//! package broadcasts, reshapes and documents them.

use crate::{ArgError, Bed, Physics};
use granbub_dem::system::DemSystem;
use granbub_sim::run::{resume_case, run_case, Progress, RunOptions, SimError, SIGINT};
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

fn f64s(b: &Bound<'_, PyBytes>) -> Vec<f64> {
    b.as_bytes()
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect()
}

fn opt_f64s(b: &Option<Bound<'_, PyBytes>>) -> Option<Vec<f64>> {
    b.as_ref().map(f64s)
}

fn to_bytes<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyBytes> {
    let mut out = Vec::with_capacity(8 * v.len());
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
    PyBytes::new(py, &out)
}

fn value_err(e: ArgError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn str_err(e: String) -> PyErr {
    PyValueError::new_err(e)
}

/// The gas-side arrays of the model functions (ε, and Re_b, Ar_b where given), owned.
struct PhysicsArrays {
    eps: Vec<f64>,
    re_b: Option<Vec<f64>>,
    ar_b: Option<Vec<f64>>,
}

impl PhysicsArrays {
    fn new(
        eps: &Bound<'_, PyBytes>,
        re_b: &Option<Bound<'_, PyBytes>>,
        ar_b: &Option<Bound<'_, PyBytes>>,
    ) -> Self {
        PhysicsArrays {
            eps: f64s(eps),
            re_b: opt_f64s(re_b),
            ar_b: opt_f64s(ar_b),
        }
    }

    fn view(&self) -> Physics<'_> {
        Physics {
            eps: &self.eps,
            re_b: self.re_b.as_deref(),
            ar_b: self.ar_b.as_deref(),
        }
    }
}

/// The bed's arrays d_b, ρ_b, ρ_g, ν, g, owned.
struct BedArrays([Vec<f64>; 5]);

impl BedArrays {
    fn new(v: [&Bound<'_, PyBytes>; 5]) -> Self {
        BedArrays(v.map(f64s))
    }

    fn view(&self) -> Bed<'_> {
        let [d_b, rho_b, rho_g, nu, g] = &self.0;
        Bed {
            d_b,
            rho_b,
            rho_g,
            nu,
            g,
        }
    }
}

#[pyfunction]
#[pyo3(signature = (d_star, w_star, eps, re_b=None, ar_b=None))]
fn gas_shift<'py>(
    py: Python<'py>,
    d_star: Bound<'py, PyBytes>,
    w_star: Bound<'py, PyBytes>,
    eps: Bound<'py, PyBytes>,
    re_b: Option<Bound<'py, PyBytes>>,
    ar_b: Option<Bound<'py, PyBytes>>,
) -> PyResult<(Bound<'py, PyBytes>, Bound<'py, PyBytes>)> {
    let (d, w) = (f64s(&d_star), f64s(&w_star));
    let ph = PhysicsArrays::new(&eps, &re_b, &ar_b);
    let (uc, ub) = py
        .detach(|| crate::gas_shift(&d, &w, ph.view()))
        .map_err(value_err)?;
    Ok((to_bytes(py, &uc), to_bytes(py, &ub)))
}

#[pyfunction]
#[pyo3(signature = (d_star, w_star, eps, bed_aspect, cluster_aspect, cluster_bottom, drag, eps_b=None, eps_c=None, re_b=None, ar_b=None))]
#[allow(clippy::too_many_arguments)]
fn gas_shift_2d<'py>(
    py: Python<'py>,
    d_star: Bound<'py, PyBytes>,
    w_star: Bound<'py, PyBytes>,
    eps: Bound<'py, PyBytes>,
    bed_aspect: Bound<'py, PyBytes>,
    cluster_aspect: Bound<'py, PyBytes>,
    cluster_bottom: Bound<'py, PyBytes>,
    drag: String,
    eps_b: Option<Bound<'py, PyBytes>>,
    eps_c: Option<Bound<'py, PyBytes>>,
    re_b: Option<Bound<'py, PyBytes>>,
    ar_b: Option<Bound<'py, PyBytes>>,
) -> PyResult<(
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
)> {
    let (d, w) = (f64s(&d_star), f64s(&w_star));
    let (ba, ca, cb) = (
        f64s(&bed_aspect),
        f64s(&cluster_aspect),
        f64s(&cluster_bottom),
    );
    let (eb, ec) = (opt_f64s(&eps_b), opt_f64s(&eps_c));
    let ph = PhysicsArrays::new(&eps, &re_b, &ar_b);
    let (uc, ub, nb) = py
        .detach(|| {
            let geo = crate::FiniteGeometry {
                eps_b: eb.as_deref(),
                eps_c: ec.as_deref(),
                bed_aspect: &ba,
                cluster_aspect: &ca,
                cluster_bottom: &cb,
            };
            crate::gas_shift_2d(&d, &w, geo, &drag, ph.view())
        })
        .map_err(value_err)?;
    Ok((to_bytes(py, &uc), to_bytes(py, &ub), to_bytes(py, &nb)))
}

#[pyfunction]
#[pyo3(signature = (d_star, u_c_star, eps, re_b=None, ar_b=None))]
fn neutral_buoyancy_at<'py>(
    py: Python<'py>,
    d_star: Bound<'py, PyBytes>,
    u_c_star: Bound<'py, PyBytes>,
    eps: Bound<'py, PyBytes>,
    re_b: Option<Bound<'py, PyBytes>>,
    ar_b: Option<Bound<'py, PyBytes>>,
) -> PyResult<Bound<'py, PyBytes>> {
    let (d, u) = (f64s(&d_star), f64s(&u_c_star));
    let ph = PhysicsArrays::new(&eps, &re_b, &ar_b);
    let nb = py
        .detach(|| crate::neutral_buoyancy_at(&d, &u, ph.view()))
        .map_err(value_err)?;
    Ok(to_bytes(py, &nb))
}

#[pyfunction]
#[pyo3(signature = (d_star, w_star, eps, re_b=None, ar_b=None))]
fn neutral_buoyancy<'py>(
    py: Python<'py>,
    d_star: Bound<'py, PyBytes>,
    w_star: Bound<'py, PyBytes>,
    eps: Bound<'py, PyBytes>,
    re_b: Option<Bound<'py, PyBytes>>,
    ar_b: Option<Bound<'py, PyBytes>>,
) -> PyResult<Bound<'py, PyBytes>> {
    let (d, w) = (f64s(&d_star), f64s(&w_star));
    let ph = PhysicsArrays::new(&eps, &re_b, &ar_b);
    let nb = py
        .detach(|| crate::neutral_buoyancy(&d, &w, ph.view()))
        .map_err(value_err)?;
    Ok(to_bytes(py, &nb))
}

#[pyfunction]
#[pyo3(signature = (d_star, drho_star, w_star, eps, re_b=None, ar_b=None))]
fn regime<'py>(
    py: Python<'py>,
    d_star: Bound<'py, PyBytes>,
    drho_star: Bound<'py, PyBytes>,
    w_star: Bound<'py, PyBytes>,
    eps: Bound<'py, PyBytes>,
    re_b: Option<Bound<'py, PyBytes>>,
    ar_b: Option<Bound<'py, PyBytes>>,
) -> PyResult<Vec<&'static str>> {
    let (d, r, w) = (f64s(&d_star), f64s(&drho_star), f64s(&w_star));
    let ph = PhysicsArrays::new(&eps, &re_b, &ar_b);
    py.detach(|| crate::regime(&d, &r, &w, ph.view()))
        .map_err(value_err)
}

#[pyfunction]
fn archimedes<'py>(
    py: Python<'py>,
    d_b: Bound<'py, PyBytes>,
    rho_b: Bound<'py, PyBytes>,
    rho_g: Bound<'py, PyBytes>,
    nu: Bound<'py, PyBytes>,
    g: Bound<'py, PyBytes>,
) -> PyResult<Bound<'py, PyBytes>> {
    let bed = BedArrays::new([&d_b, &rho_b, &rho_g, &nu, &g]);
    let ar = crate::archimedes(bed.view()).map_err(value_err)?;
    Ok(to_bytes(py, &ar))
}

#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn u_mf<'py>(
    py: Python<'py>,
    d_b: Bound<'py, PyBytes>,
    rho_b: Bound<'py, PyBytes>,
    rho_g: Bound<'py, PyBytes>,
    nu: Bound<'py, PyBytes>,
    g: Bound<'py, PyBytes>,
    eps: Bound<'py, PyBytes>,
) -> PyResult<Bound<'py, PyBytes>> {
    let bed = BedArrays::new([&d_b, &rho_b, &rho_g, &nu, &g]);
    let u = crate::u_mf(bed.view(), &f64s(&eps)).map_err(value_err)?;
    Ok(to_bytes(py, &u))
}

#[pyfunction]
fn re_mf<'py>(
    py: Python<'py>,
    ar: Bound<'py, PyBytes>,
    eps: Bound<'py, PyBytes>,
) -> PyResult<Bound<'py, PyBytes>> {
    let r = crate::re_mf(&f64s(&ar), &f64s(&eps)).map_err(value_err)?;
    Ok(to_bytes(py, &r))
}

#[pyfunction]
#[pyo3(signature = (builtin=None, text=None, sets=Vec::new()))]
fn resolve_case(builtin: Option<&str>, text: Option<&str>, sets: Vec<String>) -> PyResult<String> {
    crate::resolve_case(builtin, text, &sets).map_err(str_err)
}

#[pyfunction]
fn case_json(toml: &str) -> PyResult<String> {
    crate::case_json(toml).map_err(str_err)
}

#[pyfunction]
fn check_json(toml: &str) -> PyResult<String> {
    crate::check_json(toml).map_err(str_err)
}

#[pyfunction]
fn collect_sweep(dir: PathBuf) -> PyResult<String> {
    granbub_sweep::collect::collect(&dir)
        .map(|c| c.results_csv.display().to_string())
        .map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A strip snapshot (`strip/strip_NNN.bin`): (time, x, y, r as float64 bytes, phase bytes).
type StripArrays<'py> = (
    f64,
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
    Bound<'py, PyBytes>,
);

#[pyfunction]
fn read_strip(py: Python<'_>, path: PathBuf) -> PyResult<StripArrays<'_>> {
    let s = granbub_sim::output::read_snapshot(&path).map_err(str_err)?;
    let col = |k: usize| -> Vec<f64> {
        s.particles
            .iter()
            .map(|p| {
                f64::from(match k {
                    0 => p.0,
                    1 => p.1,
                    _ => p.2,
                })
            })
            .collect()
    };
    let phase: Vec<u8> = s.particles.iter().map(|p| p.3).collect();
    Ok((
        s.time,
        to_bytes(py, &col(0)),
        to_bytes(py, &col(1)),
        to_bytes(py, &col(2)),
        PyBytes::new(py, &phase),
    ))
}

/// The outcome of a run for the Python side: ("ok" | "input" | "blowup" | "interrupted" |
/// "stopped" | "failure", message, JSON details).
type Outcome = (&'static str, String, String);

/// Runs a case (`case_toml`) or resumes the run folder `out` (`case_toml = None`). The GIL is
/// released while the simulation runs; the log and progress callbacks take it back, and so
/// does a poll of Python's signal handlers after coupling intervals (at most every 50 ms): a
/// Ctrl-C (KeyboardInterrupt) or an exception of a callback asks the run to write a checkpoint
/// and stop, as SIGINT does in the CLI. An exception other than KeyboardInterrupt is raised
/// after that checkpoint.
#[pyfunction]
#[pyo3(signature = (out, case_toml, cache, end_time=None, threads=None, force=false, figures=true, log=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    out: PathBuf,
    case_toml: Option<String>,
    cache: PathBuf,
    end_time: Option<f64>,
    threads: Option<usize>,
    force: bool,
    figures: bool,
    log: Option<Py<PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Outcome> {
    let case = match &case_toml {
        Some(t) => Some(crate::parse_case(t).map_err(str_err)?),
        None => None,
    };
    let stop = Arc::new(AtomicUsize::new(0));
    // SIGINT also sets the stop flag directly (as in the CLI), so that a run stops promptly in
    // parts that call back rarely (the bed preparation); Python's own handler still runs after
    // it (signal-hook chains to it) and raises the KeyboardInterrupt at the next poll.
    let hook = signal_hook::flag::register_usize(
        signal_hook::consts::SIGINT,
        stop.clone(),
        SIGINT as usize,
    )
    .ok();
    let pending: Mutex<Option<PyErr>> = Mutex::new(None);
    let fail = |e: PyErr| {
        let mut p = pending.lock().unwrap_or_else(|p| p.into_inner());
        if p.is_none() {
            *p = Some(e);
        }
        stop.store(SIGINT as usize, Ordering::SeqCst);
    };
    let r = py.detach(|| {
        let mut last_poll = Instant::now();
        let mut after = |_: &mut DemSystem| {
            if last_poll.elapsed() >= Duration::from_millis(50) {
                last_poll = Instant::now();
                Python::attach(|py| {
                    if let Err(e) = py.check_signals() {
                        fail(e);
                    }
                });
            }
        };
        let mut log_fn = |m: &str| {
            Python::attach(|py| {
                if let Some(cb) = &log {
                    if let Err(e) = cb.call1(py, (m,)) {
                        fail(e);
                    }
                }
                if let Err(e) = py.check_signals() {
                    fail(e);
                }
            })
        };
        let mut progress_fn = |p: &Progress| {
            Python::attach(|py| {
                if let Some(cb) = &progress {
                    let call = || -> PyResult<()> {
                        let d = PyDict::new(py);
                        d.set_item("time", p.time)?;
                        d.set_item("end_time", p.end_time)?;
                        d.set_item("particle_steps_per_second", p.particle_steps_per_second)?;
                        d.set_item("eta_seconds", p.eta_seconds)?;
                        d.set_item("centroid_y", p.centroid_y)?;
                        d.set_item("coherence", p.coherence)?;
                        cb.call1(py, (d,))?;
                        Ok(())
                    };
                    if let Err(e) = call() {
                        fail(e);
                    }
                }
                if let Err(e) = py.check_signals() {
                    fail(e);
                }
            })
        };
        let mut opts = RunOptions {
            out: out.clone(),
            cache_dir: cache,
            threads,
            force,
            log: &mut log_fn,
            progress: &mut progress_fn,
            stop: Some(&*stop),
            after_interval: Some(&mut after),
        };
        let r = match &case {
            Some(c) => run_case(c, &mut opts),
            None => resume_case(end_time, &mut opts),
        };
        let figs = match (&r, figures) {
            (Ok(_), true) => Some(granbub_sim::render::render_dir(&out)),
            _ => None,
        };
        (r, figs)
    });
    if let Some(id) = hook {
        signal_hook::low_level::unregister(id);
    }
    // A SIGINT that arrived in the last moments is raised now (or at the next bytecode).
    let late = py.check_signals().err();
    let pending = pending
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .or(late);
    let (r, figs) = r;
    if let Some(e) = pending {
        // A Ctrl-C that stopped the run becomes RunInterrupted on the Python side; any other
        // exception (or a Ctrl-C that came too late to stop it) is raised as it is.
        let stopped = matches!(
            r,
            Err(SimError::Interrupted { .. } | SimError::InterruptedPreparing { .. })
        );
        if !(stopped && e.is_instance_of::<PyKeyboardInterrupt>(py)) {
            return Err(e);
        }
    }
    Ok(match r {
        Ok(s) => match figs {
            Some(Err(e)) => ("failure", format!("figures: {e}"), String::new()),
            _ => (
                "ok",
                String::new(),
                serde_json::to_string(&s).unwrap_or_default(),
            ),
        },
        Err(e) => {
            let msg = e.to_string();
            match e {
                SimError::Input(_) => ("input", msg, String::new()),
                SimError::BlowUp { checkpoint, .. } => (
                    "blowup",
                    msg,
                    serde_json::json!({ "checkpoint": checkpoint.map(|p| p.display().to_string()) })
                        .to_string(),
                ),
                SimError::Interrupted { signal, time, step, checkpoint, dir } => (
                    "interrupted",
                    msg,
                    serde_json::json!({
                        "signal": signal,
                        "time": time,
                        "step": step,
                        "checkpoint": checkpoint.display().to_string(),
                        "dir": dir.display().to_string(),
                    })
                    .to_string(),
                ),
                // Stopped in the bed preparation: nothing to resume, the folder left empty.
                SimError::InterruptedPreparing { .. } => ("stopped", msg, String::new()),
                _ => ("failure", msg, String::new()),
            }
        }
    })
}

/// The extension module.
#[pymodule]
fn _granbub(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(gas_shift, m)?)?;
    m.add_function(wrap_pyfunction!(neutral_buoyancy, m)?)?;
    m.add_function(wrap_pyfunction!(neutral_buoyancy_at, m)?)?;
    m.add_function(wrap_pyfunction!(gas_shift_2d, m)?)?;
    m.add_function(wrap_pyfunction!(regime, m)?)?;
    m.add_function(wrap_pyfunction!(archimedes, m)?)?;
    m.add_function(wrap_pyfunction!(u_mf, m)?)?;
    m.add_function(wrap_pyfunction!(re_mf, m)?)?;
    m.add_function(wrap_pyfunction!(resolve_case, m)?)?;
    m.add_function(wrap_pyfunction!(case_json, m)?)?;
    m.add_function(wrap_pyfunction!(check_json, m)?)?;
    m.add_function(wrap_pyfunction!(collect_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(read_strip, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
