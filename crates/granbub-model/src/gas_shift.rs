//! The gas shift model: how much of the inlet gas a cluster draws in or pushes away
//! (paper section 3, Eqs. 3.1 and 3.3; appendix A).
//!
//! Unknowns: U_c* = u_c/U (cluster) and U_b* = u_b/U (bulk). With r = Re_b/k, δ = 1 − W*:
//!
//! * continuity (Eq. 3.1): 1 = (1 − W*) U_b* + W* U_c*
//! * equal Ergun pressure drop (Eq. 3.3): 0 = (U_b* − U_c*/d*²) + r (U_b*² − U_c*²/d*)
//!
//! Substituting U_b* = (1 − W* U_c*)/δ and multiplying by δ² gives A U_c*² − B U_c* + C = 0 with
//!
//! * A = r (W*² − δ²/d*)
//! * B = W* δ + δ²/d*² + 2 r W*  (> 0)
//! * C = δ + r  (> 0)
//!
//! and discriminant B² − 4AC = δ² [ (W* + δ/d*²)² + (4r/d*)(W*/d* + δ + r) ], a sum of positive
//! terms (no cancellation). The quadratic is positive at U_c* = 0 and negative at U_c* = 1/W*
//! (where U_b* = 0), so exactly one root lies in the physical interval 0 < U_c* < 1/W*; it is the
//! smaller root, U_c* = 2C / (B + δ sqrt(Q)), which is evaluated without cancellation for all
//! d* > 0, 0 ≤ W* < 1, Re_b > 0, 0 < ε < 1 (and gives U_c* = 1 at W* = 1).
//!
//! W* = 0 (App. B, Eq. B.1): U_b* = 1 and (r/d*) U_c*² + U_c*/d*² − (1 + r) = 0, which is the
//! same formula with δ = 1 (App. B's printed closed form, Eq. B.2, has typos; we do not use it).

use crate::ergun;
use crate::error::{check_d_star, check_eps, check_w_star, positive, ModelError, Param};

/// Solution of the gas shift model (Eqs. 3.1 and 3.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GasShift {
    /// U_c* = u_c/U, gas velocity through the cluster relative to the inlet velocity.
    pub u_c_star: f64,
    /// U_b* = u_b/U, gas velocity through the bulk beside the cluster relative to the inlet.
    pub u_b_star: f64,
}

/// Scale-free residuals of the two model equations at a [`GasShift`] solution.
///
/// Each is the equation's left-minus-right side divided by the sum of the absolute values of its
/// terms, so 1e-15 means "satisfied to rounding".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Residuals {
    /// Relative residual of continuity, Eq. 3.1.
    pub continuity: f64,
    /// Relative residual of the pressure balance, Eq. 3.3.
    pub pressure: f64,
}

/// Solves Eqs. 3.1 and 3.3 for (U_c*, U_b*) in closed form; inputs are *not* validated
/// (see [`try_solve`]). `eps` enters through k = 150(1 − ε)/1.75.
pub fn solve(d_star: f64, w_star: f64, re_b: f64, eps: f64) -> GasShift {
    solve_with_r(d_star, w_star, re_b / ergun::k(eps))
}

/// Like [`solve`], with r = Re_b/k given directly (Eq. 3.3).
pub fn solve_with_r(d_star: f64, w_star: f64, r: f64) -> GasShift {
    if d_star == 1.0 {
        // Same particles: no gas shift (Eq. 3.3 is satisfied by U_c* = U_b* = 1).
        return GasShift {
            u_c_star: 1.0,
            u_b_star: 1.0,
        };
    }
    let w = w_star;
    let delta = 1.0 - w;
    let inv_d = 1.0 / d_star;
    let inv_d2 = inv_d * inv_d;
    let c = delta + r;
    let b = w * delta + delta * delta * inv_d2 + 2.0 * r * w;
    let p = w + delta * inv_d2;
    let q = p * p + 4.0 * r * inv_d * (w * inv_d + delta + r);
    let u_c = 2.0 * c / (b + delta * q.sqrt());
    let u_b = if w == 0.0 {
        1.0 // Eq. 3.1 with W* = 0, exactly.
    } else {
        // U_b* from Eq. 3.3 as a quadratic in U_b*: r U_b*² + U_b* − S = 0 (S ≥ 0), stable root.
        let s = u_c * inv_d2 + r * u_c * u_c * inv_d;
        2.0 * s / (1.0 + (1.0 + 4.0 * r * s).sqrt())
    };
    GasShift {
        u_c_star: u_c,
        u_b_star: u_b,
    }
}

/// Validating version of [`solve`]: d* > 0, 0 ≤ W* < 1, Re_b > 0, 0 < ε < 1, all finite.
pub fn try_solve(d_star: f64, w_star: f64, re_b: f64, eps: f64) -> Result<GasShift, ModelError> {
    check_d_star(d_star)?;
    check_w_star(w_star)?;
    positive(Param::ReB, re_b)?;
    check_eps(eps)?;
    Ok(solve(d_star, w_star, re_b, eps))
}

/// The gas shift with different void fractions in the bulk (ε_b) and the cluster (ε_c): Eq. 3.3
/// before appendix A sets ε_b = ε_c. Equal Ergun pressure gradients (Eq. 3.2) for both regions,
/// divided by the bulk's viscous term 150 μ (1 − ε_b)² u_b/(ε_b³ d_b²), read
///
/// U_b* + r_b U_b*² = a U_c* + b U_c*², r_b = Re_b/k(ε_b),
/// a = [(1 − ε_c)²/ε_c³] / [(1 − ε_b)²/ε_b³] / d*², b = r_b [(1 − ε_c)/ε_c³] / [(1 − ε_b)/ε_b³] / d*,
///
/// with continuity (Eq. 3.1). The left side falls and the right side rises with U_c* on the
/// physical interval 0 ≤ U_c* ≤ 1/W* (U_b* ≥ 0), so the root is unique; it is found by bisection
/// to the last bit. With ε_b = ε_c it is [`solve`]'s U_c*.
pub fn solve_contrast(d_star: f64, w_star: f64, re_b: f64, eps_b: f64, eps_c: f64) -> GasShift {
    let r = re_b / ergun::k(eps_b);
    let fv = |e: f64| (1.0 - e) * (1.0 - e) / (e * e * e);
    let fi = |e: f64| (1.0 - e) / (e * e * e);
    let a = fv(eps_c) / fv(eps_b) / (d_star * d_star);
    let b = r * fi(eps_c) / fi(eps_b) / d_star;
    solve_balance(r, a, b, w_star)
}

/// The two columns' balance with given resistances (the bulk's viscous one 1):
/// U_b* + r_b U_b*² = a U_c* + b U_c*², with continuity (Eq. 3.1), U_b* = (1 − W* U_c*)/(1 − W*).
/// The left side falls and the right side rises with U_c* on 0 ≤ U_c* ≤ 1/W*, so the root is
/// unique; bisection to the last bit. [`solve_contrast`] (Ergun) and the finite-cluster model's
/// columns (`finite_cluster::columns`, either drag law) are this balance.
pub fn solve_balance(r_b: f64, a: f64, b: f64, w_star: f64) -> GasShift {
    let u_b_of = |u_c: f64| {
        if w_star == 0.0 {
            1.0
        } else {
            ((1.0 - w_star * u_c) / (1.0 - w_star)).max(0.0)
        }
    };
    let f = |u_c: f64| {
        let u_b = u_b_of(u_c);
        (u_b + r_b * u_b * u_b) - (a * u_c + b * u_c * u_c)
    };
    let mut hi = if w_star > 0.0 { 1.0 / w_star } else { 1.0 };
    while w_star == 0.0 && f(hi) > 0.0 {
        hi *= 2.0;
    }
    let mut lo = 0.0f64;
    for _ in 0..2000 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let u_c = 0.5 * (lo + hi);
    GasShift {
        u_c_star: u_c,
        u_b_star: u_b_of(u_c),
    }
}

/// Validating version of [`solve_contrast`]: d* > 0, 0 ≤ W* < 1, Re_b > 0, 0 < ε_b, ε_c < 1.
pub fn try_solve_contrast(
    d_star: f64,
    w_star: f64,
    re_b: f64,
    eps_b: f64,
    eps_c: f64,
) -> Result<GasShift, ModelError> {
    check_d_star(d_star)?;
    check_w_star(w_star)?;
    positive(Param::ReB, re_b)?;
    check_eps(eps_b)?;
    check_eps(eps_c)?;
    Ok(solve_contrast(d_star, w_star, re_b, eps_b, eps_c))
}

impl GasShift {
    /// Residuals of Eq. 3.1 (continuity) and Eq. 3.3 (equal Ergun pressure drop) at this solution.
    pub fn residuals(&self, d_star: f64, w_star: f64, re_b: f64, eps: f64) -> Residuals {
        let (uc, ub) = (self.u_c_star, self.u_b_star);
        let r = re_b / ergun::k(eps);
        // Eq. 3.1: 1 = (1 − W*) U_b* + W* U_c*
        let t1 = (1.0 - w_star) * ub;
        let t2 = w_star * uc;
        let continuity = (t1 + t2 - 1.0) / (t1.abs() + t2.abs() + 1.0);
        // Eq. 3.3: 0 = (U_b* − U_c*/d*²) + (Re_b/k)(U_b*² − U_c*²/d*)
        let terms = [
            ub,
            -uc / (d_star * d_star),
            r * ub * ub,
            -r * uc * uc / d_star,
        ];
        let sum: f64 = terms.iter().sum();
        let scale: f64 = terms.iter().map(|t| t.abs()).sum();
        let pressure = if scale > 0.0 { sum / scale } else { sum };
        Residuals {
            continuity,
            pressure,
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn contrast_with_equal_void_fractions_is_the_model() {
        for &d in &[0.4, 0.5, 0.75, 1.25, 1.5, 2.0, 2.5] {
            for &w in &[0.0, 0.1, 0.15, 0.33, 0.6] {
                let a = solve(d, w, 88.75, 0.4);
                let b = solve_contrast(d, w, 88.75, 0.4, 0.4);
                assert!(
                    (a.u_c_star - b.u_c_star).abs() < 1e-12 * a.u_c_star,
                    "{d} {w}"
                );
                assert!((a.u_b_star - b.u_b_star).abs() < 1e-12, "{d} {w}");
            }
        }
    }

    #[test]
    fn a_looser_cluster_draws_more_gas() {
        // Same particles, cluster looser than the bulk: the gas prefers the cluster.
        let g = solve_contrast(1.0, 0.15, 88.75, 0.394, 0.453);
        assert!(g.u_c_star > 1.3, "{g:?}");
        let tighter = solve_contrast(1.75, 0.15, 88.75, 0.40, 0.38);
        let equal = solve(1.75, 0.15, 88.75, 0.40);
        assert!(tighter.u_c_star < equal.u_c_star);
        // continuity holds
        for g in [g, tighter] {
            assert!((0.85 * g.u_b_star + 0.15 * g.u_c_star - 1.0).abs() < 1e-12);
        }
    }

    use super::*;
    use crate::fluidization;

    fn paper_re_b() -> f64 {
        fluidization::re_mf(3.402e5, 0.4)
    }

    #[test]
    fn paper_gas_shift_numbers() {
        // Section 3 / docs/physics.md §5: W* = 0.15, Re_b = 88.75.
        let small = solve(0.5, 0.15, 88.75, 0.4);
        let large = solve(1.5, 0.15, 88.75, 0.4);
        assert!((small.u_c_star - 0.5320).abs() < 1e-4, "{small:?}");
        assert!((large.u_c_star - 1.2935).abs() < 1e-4, "{large:?}");
        // Gas pushed out of the fine cluster goes through the bulk and vice versa.
        assert!(small.u_b_star > 1.0 && large.u_b_star < 1.0);
        let re = paper_re_b();
        assert!((solve(0.5, 0.15, re, 0.4).u_c_star - 0.5320).abs() < 1e-4);
    }

    #[test]
    fn w_star_zero_is_exact_bulk_flow() {
        let gs = solve(0.7, 0.0, 88.75, 0.4);
        assert_eq!(gs.u_b_star, 1.0);
        // (r/d*) U_c*² + U_c*/d*² − (1 + r) = 0
        let r = 88.75 / ergun::k(0.4);
        let f = r / 0.7 * gs.u_c_star.powi(2) + gs.u_c_star / 0.49 - (1.0 + r);
        assert!(f.abs() < 1e-13, "{f}");
    }

    #[test]
    fn same_particles_no_shift() {
        for w in [0.0, 0.15, 0.9] {
            let gs = solve(1.0, w, 88.75, 0.4);
            assert_eq!((gs.u_c_star, gs.u_b_star), (1.0, 1.0));
            let near = solve(1.0 + 1e-9, w, 88.75, 0.4);
            assert!((near.u_c_star - 1.0).abs() < 1e-8 && near.u_c_star > 1.0);
        }
    }

    #[test]
    fn extreme_inputs_stay_physical() {
        for &d in &[1e-4, 0.01, 0.4, 2.5, 100.0, 1e4] {
            for &w in &[0.0, 1e-12, 0.5, 1.0 - 1e-12] {
                for &re in &[1e-6, 1.0, 88.75, 1e6] {
                    let gs = solve(d, w, re, 0.4);
                    assert!(gs.u_c_star > 0.0 && gs.u_c_star.is_finite(), "{d} {w} {re}");
                    assert!(
                        gs.u_b_star >= 0.0 && gs.u_b_star.is_finite(),
                        "{d} {w} {re}"
                    );
                    assert!(w * gs.u_c_star <= 1.0 + 1e-12);
                    let res = gs.residuals(d, w, re, 0.4);
                    assert!(res.continuity.abs() < 1e-12, "{d} {w} {re} {res:?}");
                    assert!(res.pressure.abs() < 1e-12, "{d} {w} {re} {res:?}");
                }
            }
        }
    }

    #[test]
    fn try_solve_rejects_bad_inputs() {
        assert_eq!(
            try_solve(0.0, 0.1, 88.75, 0.4).unwrap_err().param(),
            Param::DStar
        );
        assert_eq!(
            try_solve(1.0, 1.0, 88.75, 0.4).unwrap_err().param(),
            Param::WStar
        );
        assert_eq!(
            try_solve(1.0, -0.1, 88.75, 0.4).unwrap_err().param(),
            Param::WStar
        );
        assert_eq!(
            try_solve(1.0, 0.1, 0.0, 0.4).unwrap_err().param(),
            Param::ReB
        );
        assert_eq!(
            try_solve(1.0, 0.1, 88.75, 1.0).unwrap_err().param(),
            Param::Eps
        );
        assert_eq!(
            try_solve(f64::NAN, 0.1, 88.75, 0.4).unwrap_err().param(),
            Param::DStar
        );
        assert!(try_solve(1.5, 0.15, 88.75, 0.4).is_ok());
    }
}
