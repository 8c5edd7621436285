//! # granbub-py
//!
//! The Rust layer of the Python package `granbub` (`crates/granbub-py/python/granbub`): the
//! analytic model of `granbub-model` evaluated element-wise over flat arrays (the Python side
//! broadcasts them like numpy), with the CLI's validation errors renamed to the Python argument
//! names, and the case helpers of `granbub-sim`. The PyO3 bindings (`py`, feature `python`,
//! switched on by maturin) are thin wrappers over this module, so everything here is tested
//! by `cargo test` without a Python interpreter.

#![warn(missing_docs)]

use granbub_model::{fluidization, BedProperties, ModelError, ModelInputs, Param, RegimeMap};
use granbub_sim::case::Case;
use std::fmt;

#[cfg(feature = "python")]
mod py;

/// A validation error of one Python argument (`ValueError` on the Python side).
#[derive(Debug, Clone, PartialEq)]
pub struct ArgError {
    /// The Python argument name (`d_star`, `w_star`, `drho_star`, `eps`, `re_b`, ...).
    pub arg: &'static str,
    /// The element of the broadcast inputs, when the inputs have more than one.
    pub index: Option<usize>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for ArgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.index {
            Some(i) => write!(
                f,
                "{}: {} (element {i} of the broadcast inputs)",
                self.arg, self.message
            ),
            None => write!(f, "{}: {}", self.arg, self.message),
        }
    }
}

impl std::error::Error for ArgError {}

/// The Python argument name of a model parameter.
pub fn arg_name(p: Param) -> &'static str {
    match p {
        Param::DStar => "d_star",
        Param::WStar => "w_star",
        Param::DeltaRho => "drho_star",
        Param::Eps => "eps",
        Param::ReB => "re_b",
        Param::ArB => "ar_b",
        Param::U => "u",
        Param::DB => "d_b",
        Param::RhoB => "rho_b",
        Param::RhoG => "rho_g",
        Param::Nu => "nu",
        Param::G => "g",
        Param::ConeBand => "cone_band",
        Param::UcStar => "u_c_star",
        Param::EpsB => "eps_b",
        Param::EpsC => "eps_c",
        Param::BedAspect => "bed_aspect",
        Param::ClusterAspect => "cluster_aspect",
        Param::ClusterBottom => "cluster_bottom",
        Param::Cells => "cells_across",
    }
}

fn arg_err(e: ModelError, index: Option<usize>) -> ArgError {
    ArgError {
        arg: arg_name(e.param()),
        index,
        message: e.to_string(),
    }
}

/// The model inputs (Re_b, Ar_b, ε) as the CLI resolves them: Ar_b defaults to the paper's
/// bulk (3.402e5, Eq. 4.2), Re_b to Re_mf,b(Ar_b) (the inlet at minimum fluidization, Eq. 4.2).
pub fn model_inputs(
    eps: f64,
    re_b: Option<f64>,
    ar_b: Option<f64>,
) -> Result<ModelInputs, ModelError> {
    granbub_model::error::check_eps(eps)?;
    let ar_b = ar_b.unwrap_or_else(|| BedProperties::PAPER.archimedes());
    match re_b {
        Some(re) => {
            // Name Ar_b first when it is the bad one (Re_b was given and may be fine).
            ModelInputs::at_minimum_fluidization(ar_b, eps)?;
            ModelInputs::new(re, ar_b, eps)
        }
        None => ModelInputs::at_minimum_fluidization(ar_b, eps),
    }
}

/// Flat, equally long inputs of the model functions (broadcast on the Python side); `re_b` and
/// `ar_b` absent mean the defaults of [`model_inputs`].
#[derive(Debug, Clone, Copy)]
pub struct Physics<'a> {
    /// Void fraction ε of cluster and bulk (the model's one ε, section 3).
    pub eps: &'a [f64],
    /// Particle Reynolds number Re_b = U d_b/ν of the bulk (default Re_mf,b, Eq. 4.2).
    pub re_b: Option<&'a [f64]>,
    /// Archimedes number Ar_b = g d_b³ (ρ_b − ρ_g)/(ρ_g ν²) (default 3.402e5, the paper's bed).
    pub ar_b: Option<&'a [f64]>,
}

impl Physics<'_> {
    fn at(&self, i: usize) -> Result<ModelInputs, ModelError> {
        model_inputs(
            self.eps[i],
            self.re_b.map(|v| v[i]),
            self.ar_b.map(|v| v[i]),
        )
    }

    fn check_len(&self, n: usize) -> Result<(), ArgError> {
        let lens = [
            ("eps", Some(self.eps.len())),
            ("re_b", self.re_b.map(|v| v.len())),
            ("ar_b", self.ar_b.map(|v| v.len())),
        ];
        for (arg, len) in lens {
            if let Some(l) = len {
                same_len(arg, l, n)?;
            }
        }
        Ok(())
    }
}

fn same_len(arg: &'static str, len: usize, n: usize) -> Result<(), ArgError> {
    if len == n {
        Ok(())
    } else {
        Err(ArgError {
            arg,
            index: None,
            message: format!("has {len} values, the other inputs {n} (broadcast them first)"),
        })
    }
}

fn idx(n: usize, i: usize) -> Option<usize> {
    (n > 1).then_some(i)
}

/// A result that is not a finite number, or not a solution: the inputs are outside the model's
/// numeric range.
fn not_finite(what: &str, index: Option<usize>, inputs: &ModelInputs) -> ArgError {
    ArgError {
        arg: "re_b",
        index,
        message: format!(
            "the model gives no finite {what} at Re_b = {:e}, Ar_b = {:e}, ε = {}: choose inputs \
             of a physical bed (Re_b and Ar_b of order 1 to 1e7)",
            inputs.re_b(),
            inputs.ar_b(),
            inputs.eps()
        ),
    }
}

/// The gas shift at one validated point, refused when it does not satisfy its own equations
/// (Eqs. 3.1 and 3.3 to 1e-8, relative): Re_b or Ar_b so extreme that the closed form
/// (App. A) loses its digits, e.g. Re_b = 1e308 gives U_c* = U_b* = 0.
fn solved(
    inputs: &ModelInputs,
    d_star: f64,
    w_star: f64,
    index: Option<usize>,
) -> Result<granbub_model::GasShift, ArgError> {
    let g = inputs
        .gas_shift(d_star, w_star)
        .map_err(|e| arg_err(e, index))?;
    let r = g.residuals(d_star, w_star, inputs.re_b(), inputs.eps());
    let tol = 1e-8;
    if g.u_c_star.is_finite()
        && g.u_b_star.is_finite()
        && r.continuity.abs() <= tol
        && r.pressure.abs() <= tol
    {
        Ok(g)
    } else {
        Err(not_finite("U_c*", index, inputs))
    }
}

/// Gas shift (U_c*, U_b*) at each element (Eqs. 3.1, 3.3 and App. A of the paper).
pub fn gas_shift(
    d_star: &[f64],
    w_star: &[f64],
    ph: Physics,
) -> Result<(Vec<f64>, Vec<f64>), ArgError> {
    let n = d_star.len();
    same_len("w_star", w_star.len(), n)?;
    ph.check_len(n)?;
    let mut uc = Vec::with_capacity(n);
    let mut ub = Vec::with_capacity(n);
    for i in 0..n {
        let ix = idx(n, i);
        granbub_model::error::check_d_star(d_star[i]).map_err(|e| arg_err(e, ix))?;
        granbub_model::error::check_w_star(w_star[i]).map_err(|e| arg_err(e, ix))?;
        let inputs = ph.at(i).map_err(|e| arg_err(e, ix))?;
        let g = solved(&inputs, d_star[i], w_star[i], ix)?;
        uc.push(g.u_c_star);
        ub.push(g.u_b_star);
    }
    Ok((uc, ub))
}

/// A Δρ*_NB, or the error naming the inputs where the model gives no finite one.
fn finite_nb(nb: f64, ix: Option<usize>, inputs: &ModelInputs) -> Result<f64, ArgError> {
    if nb.is_finite() {
        Ok(nb)
    } else {
        Err(not_finite("Δρ*_NB", ix, inputs))
    }
}

/// Neutral buoyancy limit Δρ*_NB at each element (section 4, Eq. 4.2, App. B).
pub fn neutral_buoyancy(d_star: &[f64], w_star: &[f64], ph: Physics) -> Result<Vec<f64>, ArgError> {
    let n = d_star.len();
    same_len("w_star", w_star.len(), n)?;
    ph.check_len(n)?;
    (0..n)
        .map(|i| {
            let ix = idx(n, i);
            granbub_model::error::check_d_star(d_star[i]).map_err(|e| arg_err(e, ix))?;
            granbub_model::error::check_w_star(w_star[i]).map_err(|e| arg_err(e, ix))?;
            let inputs = ph.at(i).map_err(|e| arg_err(e, ix))?;
            solved(&inputs, d_star[i], w_star[i], ix)?;
            let nb = inputs
                .delta_rho_nb(d_star[i], w_star[i])
                .map_err(|e| arg_err(e, ix))?;
            finite_nb(nb, ix, &inputs)
        })
        .collect()
}

/// Δρ*_NB at a given gas shift U_c* instead of the model's (App. B, Eq. 4.2 with
/// Re_mf,c = d* Re_b U_c*): the paper's criterion applied to a measured U_c*, such as a run's
/// `u_c_star_line`.
pub fn neutral_buoyancy_at(
    d_star: &[f64],
    u_c_star: &[f64],
    ph: Physics,
) -> Result<Vec<f64>, ArgError> {
    let n = d_star.len();
    same_len("u_c_star", u_c_star.len(), n)?;
    ph.check_len(n)?;
    (0..n)
        .map(|i| {
            let ix = idx(n, i);
            let inputs = ph.at(i).map_err(|e| arg_err(e, ix))?;
            let nb = inputs
                .delta_rho_nb_at_u_c(d_star[i], u_c_star[i])
                .map_err(|e| arg_err(e, ix))?;
            finite_nb(nb, ix, &inputs)
        })
        .collect()
}

/// The geometry and void fractions of the 2-D finite-cluster model, flat and equally long
/// (broadcast on the Python side); `eps_b`/`eps_c` absent: the model's ε.
#[derive(Debug, Clone, Copy)]
pub struct FiniteGeometry<'a> {
    /// ε_b, the bulk's void fraction.
    pub eps_b: Option<&'a [f64]>,
    /// ε_c, the cluster's void fraction.
    pub eps_c: Option<&'a [f64]>,
    /// H/W.
    pub bed_aspect: &'a [f64],
    /// H_c/W_c.
    pub cluster_aspect: &'a [f64],
    /// y_0/W.
    pub cluster_bottom: &'a [f64],
}

/// (U_c*, U_b*, Δρ*_NB) per element of [`gas_shift_2d`].
pub type Shift2d = (Vec<f64>, Vec<f64>, Vec<f64>);

/// The 2-D finite-cluster gas shift (`granbub_model::finite_cluster`, the CLI's
/// `model --finite-cluster`) at each element: (U_c* on the centre line, U_b*, Δρ*_NB at that
/// shift). `drag` is `ergun` or `koch-hill`.
pub fn gas_shift_2d(
    d_star: &[f64],
    w_star: &[f64],
    geo: FiniteGeometry,
    drag: &str,
    ph: Physics,
) -> Result<Shift2d, ArgError> {
    use granbub_model::finite_cluster::{FiniteCluster, FiniteClusterError, Resistance};
    let n = d_star.len();
    same_len("w_star", w_star.len(), n)?;
    ph.check_len(n)?;
    for (arg, v) in [
        ("eps_b", geo.eps_b),
        ("eps_c", geo.eps_c),
        ("bed_aspect", Some(geo.bed_aspect)),
        ("cluster_aspect", Some(geo.cluster_aspect)),
        ("cluster_bottom", Some(geo.cluster_bottom)),
    ] {
        if let Some(v) = v {
            same_len(arg, v.len(), n)?;
        }
    }
    let law = Resistance::parse(drag).ok_or_else(|| ArgError {
        arg: "drag",
        index: None,
        message: format!("'{drag}' is not a drag law of the 2-D model: use 'ergun' or 'koch-hill'"),
    })?;
    let (mut uc, mut ub, mut nb) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for i in 0..n {
        let ix = idx(n, i);
        let inputs = ph.at(i).map_err(|e| arg_err(e, ix))?;
        let fc = FiniteCluster {
            eps_b: geo.eps_b.map_or(inputs.eps(), |v| v[i]),
            eps_c: geo.eps_c.map_or(inputs.eps(), |v| v[i]),
            drag: law,
            bed_aspect: geo.bed_aspect[i],
            cluster_aspect: geo.cluster_aspect[i],
            cluster_bottom: geo.cluster_bottom[i],
            ..FiniteCluster::new(d_star[i], w_star[i], inputs.re_b(), inputs.eps())
        };
        let s = fc.solve().map_err(|e| match e {
            FiniteClusterError::Input(m) => arg_err(m, ix),
            e @ FiniteClusterError::ClusterAboveBed { .. } => ArgError {
                arg: "cluster_bottom",
                index: ix,
                message: e.to_string(),
            },
            e @ FiniteClusterError::NotConverged { .. } => ArgError {
                arg: "d_star",
                index: ix,
                message: e.to_string(),
            },
        })?;
        let limit = fc.delta_rho_nb(s.u_c_star, inputs.ar_b());
        uc.push(s.u_c_star);
        ub.push(s.u_b_star);
        nb.push(finite_nb(limit, ix, &inputs)?);
    }
    Ok((uc, ub, nb))
}

/// The regime (snake_case name) of each (d*, Δρ*, W*) (section 5, Fig. 4; no cone band).
pub fn regime(
    d_star: &[f64],
    drho_star: &[f64],
    w_star: &[f64],
    ph: Physics,
) -> Result<Vec<&'static str>, ArgError> {
    let n = d_star.len();
    same_len("drho_star", drho_star.len(), n)?;
    same_len("w_star", w_star.len(), n)?;
    ph.check_len(n)?;
    let mut last: Option<RegimeMap> = None;
    (0..n)
        .map(|i| {
            let ix = idx(n, i);
            granbub_model::error::check_d_star(d_star[i]).map_err(|e| arg_err(e, ix))?;
            granbub_model::error::check_w_star(w_star[i]).map_err(|e| arg_err(e, ix))?;
            granbub_model::error::check_delta_rho(drho_star[i]).map_err(|e| arg_err(e, ix))?;
            let inputs = ph.at(i).map_err(|e| arg_err(e, ix))?;
            let map = match last.take() {
                Some(m) if *m.inputs() == inputs && m.w_star() == w_star[i] => m,
                _ => RegimeMap::new(inputs, w_star[i], None).map_err(|e| arg_err(e, ix))?,
            };
            solved(&inputs, d_star[i], w_star[i], ix)?;
            let col = map.column(d_star[i]).map_err(|e| arg_err(e, ix))?;
            if !col.nb.is_finite() {
                return Err(not_finite("Δρ*_NB", ix, &inputs));
            }
            let r = col.classify(drho_star[i]).name();
            last = Some(map);
            Ok(r)
        })
        .collect()
}

/// Dimensional bed and gas properties, flat and equally long.
#[derive(Debug, Clone, Copy)]
pub struct Bed<'a> {
    /// Bulk particle diameter d_b \[m\].
    pub d_b: &'a [f64],
    /// Bulk particle density ρ_b \[kg/m³\].
    pub rho_b: &'a [f64],
    /// Gas density ρ_g \[kg/m³\].
    pub rho_g: &'a [f64],
    /// Gas kinematic viscosity ν \[m²/s\].
    pub nu: &'a [f64],
    /// Gravitational acceleration g \[m/s²\].
    pub g: &'a [f64],
}

impl Bed<'_> {
    fn len(&self) -> Result<usize, ArgError> {
        let n = self.d_b.len();
        same_len("rho_b", self.rho_b.len(), n)?;
        same_len("rho_g", self.rho_g.len(), n)?;
        same_len("nu", self.nu.len(), n)?;
        same_len("g", self.g.len(), n)?;
        Ok(n)
    }

    fn at(&self, i: usize, n: usize) -> Result<BedProperties, ArgError> {
        let b = BedProperties {
            d_b: self.d_b[i],
            rho_b: self.rho_b[i],
            rho_g: self.rho_g[i],
            nu: self.nu[i],
            g: self.g[i],
        };
        b.validate().map_err(|e| arg_err(e, idx(n, i)))?;
        Ok(b)
    }
}

/// Archimedes number Ar = d³(ρ − ρ_g) g/(ρ_g ν²) at each element (Eq. 4.2).
pub fn archimedes(bed: Bed) -> Result<Vec<f64>, ArgError> {
    let n = bed.len()?;
    (0..n).map(|i| Ok(bed.at(i, n)?.archimedes())).collect()
}

/// Minimum fluidization velocity U_mf = Re_mf(Ar, ε) ν/d in m/s at each element (Eq. 4.2).
pub fn u_mf(bed: Bed, eps: &[f64]) -> Result<Vec<f64>, ArgError> {
    let n = bed.len()?;
    same_len("eps", eps.len(), n)?;
    (0..n)
        .map(|i| {
            let b = bed.at(i, n)?;
            granbub_model::error::check_eps(eps[i]).map_err(|e| arg_err(e, idx(n, i)))?;
            Ok(b.u_mf(eps[i]))
        })
        .collect()
}

/// Re_mf(Ar, ε) at each element (Eq. 4.2).
pub fn re_mf(ar: &[f64], eps: &[f64]) -> Result<Vec<f64>, ArgError> {
    let n = ar.len();
    same_len("eps", eps.len(), n)?;
    (0..n)
        .map(|i| {
            // The same checks as ModelInputs (Ar_b > 0, 0 < ε < 1).
            ModelInputs::at_minimum_fluidization(ar[i], eps[i])
                .map_err(|e| arg_err(e, idx(n, i)))
                .map(|m| m.re_b())
        })
        .collect()
}

/// Re_mf without validation, for tests comparing with `granbub_model` directly.
pub fn re_mf_unchecked(ar: f64, eps: f64) -> f64 {
    fluidization::re_mf(ar, eps)
}

/// A case as the CLI loads it: a built-in name or case-file text, with `key=value` overrides;
/// returns the fully resolved case as TOML.
pub fn resolve_case(
    builtin: Option<&str>,
    text: Option<&str>,
    sets: &[String],
) -> Result<String, String> {
    let case = match (builtin, text) {
        (Some(name), None) => Case::builtin_with(name, sets),
        (None, Some(t)) => Case::from_toml_str(t, sets),
        _ => return Err("give a built-in case name or case-file text, not both".into()),
    }
    .map_err(|e| e.to_string())?;
    Ok(case.to_toml())
}

/// Parses a resolved case (TOML of [`resolve_case`]).
pub fn parse_case(toml: &str) -> Result<Case, String> {
    Case::from_toml_str(toml, &[]).map_err(|e| e.to_string())
}

/// The case as JSON (every field).
pub fn case_json(toml: &str) -> Result<String, String> {
    let c = parse_case(toml)?;
    serde_json::to_string(&c).map_err(|e| e.to_string())
}

/// The derived numbers of `granbub check --json` as JSON: particles, time step, U/U_mf,b,
/// Re_b, Ar_b, W*, gas cells, cost, the model's U_c* and regime, plus `case` and `gas`.
pub fn check_json(toml: &str) -> Result<String, String> {
    let c = parse_case(toml)?;
    let mut v = serde_json::to_value(c.derived_with_gas_grid()).map_err(|e| e.to_string())?;
    v["case"] = c.name.clone().into();
    v["gas"] = c.gas.enabled.into();
    Ok(v.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper(n: usize) -> (Vec<f64>, Physics<'static>) {
        (
            vec![0.4; n],
            Physics {
                eps: &[],
                re_b: None,
                ar_b: None,
            },
        )
    }

    fn ph(eps: &[f64]) -> Physics<'_> {
        Physics {
            eps,
            re_b: None,
            ar_b: None,
        }
    }

    #[test]
    fn equals_the_model_crate_on_the_papers_points() {
        // Fig. 2d (d* = 1.5, W* = 0.15), Fig. 5's examples, and a d* sweep.
        let d = [0.5, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0];
        let w = [0.15; 8];
        let (eps, _) = paper(8);
        let (uc, ub) = gas_shift(&d, &w, ph(&eps)).unwrap();
        let nb = neutral_buoyancy(&d, &w, ph(&eps)).unwrap();
        let m = ModelInputs::paper();
        for i in 0..d.len() {
            let g = m.gas_shift(d[i], w[i]).unwrap();
            assert_eq!(uc[i], g.u_c_star);
            assert_eq!(ub[i], g.u_b_star);
            assert_eq!(nb[i], m.delta_rho_nb(d[i], w[i]).unwrap());
        }
        assert!((uc[3] - 1.2935).abs() < 1e-4, "Fig. 2d: {}", uc[3]);
        let r = regime(
            &[1.75, 2.0, 0.5, 1.25],
            &[0.5, 0.9, 1.1, 1.75],
            &[0.15; 4],
            ph(&[0.4; 4]),
        )
        .unwrap();
        assert_eq!(
            r,
            [
                "rising_bubble",
                "rising_finger",
                "disintegrating_bubble",
                "sinking_droplet"
            ]
        );
        let bed = BedProperties::PAPER;
        let one = |x: f64| vec![x];
        let (db, rb, rg, nu, g) = (
            one(bed.d_b),
            one(bed.rho_b),
            one(bed.rho_g),
            one(bed.nu),
            one(bed.g),
        );
        let b = Bed {
            d_b: &db,
            rho_b: &rb,
            rho_g: &rg,
            nu: &nu,
            g: &g,
        };
        assert_eq!(u_mf(b, &[0.4]).unwrap(), [bed.u_mf(0.4)]);
        assert!((u_mf(b, &[0.4]).unwrap()[0] - 1.148).abs() < 1e-3);
        assert_eq!(archimedes(b).unwrap(), [bed.archimedes()]);
        assert_eq!(
            re_mf(&[3.402e5], &[0.4]).unwrap(),
            [re_mf_unchecked(3.402e5, 0.4)]
        );
    }

    #[test]
    fn given_re_b_and_ar_b_are_used() {
        let (uc, _) = gas_shift(
            &[1.5],
            &[0.15],
            Physics {
                eps: &[0.45],
                re_b: Some(&[87.4]),
                ar_b: Some(&[3.0e5]),
            },
        )
        .unwrap();
        let m = ModelInputs::new(87.4, 3.0e5, 0.45).unwrap();
        assert_eq!(uc[0], m.gas_shift(1.5, 0.15).unwrap().u_c_star);
        let nb = neutral_buoyancy(
            &[1.5],
            &[0.15],
            Physics {
                eps: &[0.45],
                re_b: None,
                ar_b: Some(&[3.0e5]),
            },
        )
        .unwrap();
        let m = ModelInputs::at_minimum_fluidization(3.0e5, 0.45).unwrap();
        assert_eq!(nb[0], m.delta_rho_nb(1.5, 0.15).unwrap());
    }

    #[test]
    fn errors_name_the_python_argument() {
        let e = gas_shift(&[-1.0], &[0.15], ph(&[0.4])).unwrap_err();
        assert_eq!(e.arg, "d_star");
        assert!(e.to_string().starts_with("d_star: d* = -1"), "{e}");
        let e = gas_shift(&[1.0, 1.0], &[0.1, 1.0], ph(&[0.4, 0.4])).unwrap_err();
        assert_eq!((e.arg, e.index), ("w_star", Some(1)));
        assert!(e.to_string().contains("element 1"), "{e}");
        let e = neutral_buoyancy(&[1.0], &[0.1], ph(&[1.5])).unwrap_err();
        assert_eq!(e.arg, "eps");
        let e = regime(&[1.0], &[-0.1], &[0.1], ph(&[0.4])).unwrap_err();
        assert_eq!(e.arg, "drho_star");
        let e = neutral_buoyancy_at(&[1.0, 1.0], &[1.0, -0.5], ph(&[0.4, 0.4])).unwrap_err();
        assert_eq!((e.arg, e.index), ("u_c_star", Some(1)));
        let e = neutral_buoyancy_at(&[1.0], &[1.0, 1.0], ph(&[0.4])).unwrap_err();
        assert_eq!(e.arg, "u_c_star");
        let e = gas_shift(
            &[1.0],
            &[0.1],
            Physics {
                eps: &[0.4],
                re_b: Some(&[0.0]),
                ar_b: None,
            },
        )
        .unwrap_err();
        assert_eq!(e.arg, "re_b");
        let e = gas_shift(
            &[1.0],
            &[0.1],
            Physics {
                eps: &[0.4],
                re_b: Some(&[80.0]),
                ar_b: Some(&[-1.0]),
            },
        )
        .unwrap_err();
        assert_eq!(e.arg, "ar_b");
        let e = gas_shift(
            &[1.5],
            &[0.1],
            Physics {
                eps: &[0.4],
                re_b: Some(&[1e308]),
                ar_b: None,
            },
        )
        .unwrap_err();
        assert_eq!(e.arg, "re_b");
        assert!(e.message.contains("no finite"), "{e}");
        let e = neutral_buoyancy(
            &[1.5],
            &[0.1],
            Physics {
                eps: &[0.4],
                re_b: Some(&[1e308]),
                ar_b: None,
            },
        )
        .unwrap_err();
        assert_eq!(e.arg, "re_b");
        let z = [1.0];
        let b = Bed {
            d_b: &z,
            rho_b: &[1.0],
            rho_g: &[1.2],
            nu: &z,
            g: &z,
        };
        assert_eq!(u_mf(b, &[0.4]).unwrap_err().arg, "rho_b");
        let e = gas_shift(&[1.0, 2.0], &[0.1], ph(&[0.4, 0.4])).unwrap_err();
        assert_eq!(e.arg, "w_star");
    }

    #[test]
    fn cases_resolve_like_the_cli() {
        let sets = vec!["cluster.d_star=2".to_string()];
        let t = resolve_case(Some("demo"), None, &sets).unwrap();
        let cli = Case::builtin_with("demo", &sets).unwrap();
        assert_eq!(parse_case(&t).unwrap(), cli);
        let again = resolve_case(None, Some(&t), &["time.end_time=0.5".to_string()]).unwrap();
        assert_eq!(parse_case(&again).unwrap().time.end_time, 0.5);
        assert_eq!(parse_case(&again).unwrap().cluster.d_star, Some(2.0));
        let j: serde_json::Value = serde_json::from_str(&check_json(&t).unwrap()).unwrap();
        assert_eq!(j["case"], "demo");
        assert_eq!(j["d_star"], 2.0);
        assert_eq!(j["particles"], cli.derived().particles);
        let e = resolve_case(Some("demo"), None, &["cluster.d_sta=2".to_string()]).unwrap_err();
        assert!(e.contains("cluster.d_sta") && e.contains("d_star"), "{e}");
        let j: serde_json::Value = serde_json::from_str(&case_json(&t).unwrap()).unwrap();
        assert_eq!(j["cluster"]["d_star"], 2.0);
    }
}
