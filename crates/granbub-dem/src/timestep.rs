//! Time scales of the soft-sphere contact and the time-step guard (docs/physics.md §3).

use crate::error::DemError;
use crate::material::Material;

/// Rayleigh time T_R = π R sqrt(ρ/G) / (0.1631 ν + 0.8766), G = E/(2(1+ν)).
pub fn rayleigh_time(radius: f64, m: &Material) -> f64 {
    std::f64::consts::PI * radius * (m.density / m.shear_modulus()).sqrt()
        / (0.1631 * m.poisson_ratio + 0.8766)
}

/// Hertz contact duration of an elastic impact at speed v: 2.87 (m*²/(R* E*² v))^(1/5).
pub fn hertz_contact_time(m_star: f64, r_star: f64, e_star: f64, v: f64) -> f64 {
    2.87 * (m_star * m_star / (r_star * e_star * e_star * v)).powf(0.2)
}

/// Default fraction of the smallest Rayleigh time used as time step.
pub const DEFAULT_RAYLEIGH_FRACTION: f64 = 0.15;
/// Largest accepted fraction of the Rayleigh time.
pub const MAX_RAYLEIGH_FRACTION: f64 = 0.3;

/// How the time step is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeStep {
    /// dt = fraction · T_R of the smallest particle.
    RayleighFraction(f64),
    /// A fixed dt \[s\], checked against 0.3 T_R.
    Fixed(f64),
}

impl Default for TimeStep {
    fn default() -> Self {
        TimeStep::RayleighFraction(DEFAULT_RAYLEIGH_FRACTION)
    }
}

/// Resolves the time step for the smallest Rayleigh time `t_r`; refuses dt > 0.3 T_R.
pub fn resolve(ts: TimeStep, t_r: f64) -> Result<f64, DemError> {
    let dt = match ts {
        TimeStep::RayleighFraction(f) => {
            if !(f.is_finite() && f > 0.0) {
                return Err(DemError::invalid(
                    "rayleigh_fraction",
                    f,
                    "must be > 0 (default 0.15)",
                ));
            }
            f * t_r
        }
        TimeStep::Fixed(dt) => {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(DemError::invalid("dt", dt, "must be > 0 s"));
            }
            dt
        }
    };
    if dt > MAX_RAYLEIGH_FRACTION * t_r * (1.0 + 1e-12) {
        return Err(DemError::TimeStepTooLarge {
            dt,
            rayleigh: t_r,
            fraction: dt / t_r,
            max_dt: MAX_RAYLEIGH_FRACTION * t_r,
        });
    }
    Ok(dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_rayleigh_time() {
        // docs/physics.md §3: T_R ≈ 1.13e-4 s for d_b = 1.16 mm; the benchmark's dt = 0.1/6500 s
        // is 15.1 % of the smallest (0.9 d_b) particle's T_R.
        let m = Material::paper_bulk();
        let tr = rayleigh_time(0.58e-3, &m);
        assert!((tr - 1.13e-4).abs() / 1.13e-4 < 0.01, "{tr}");
        let tr_small = rayleigh_time(0.9 * 0.58e-3, &m);
        let frac = (0.1 / 6500.0) / tr_small;
        assert!((frac - 0.151).abs() < 0.001, "{frac}");
    }

    #[test]
    fn refuses_large_dt_and_names_limit() {
        let err = resolve(TimeStep::Fixed(1e-4), 1e-4)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("largest allowed is 0.3 T_R = 3.0000e-5 s"),
            "{err}"
        );
        assert!(resolve(TimeStep::Fixed(2.9e-5), 1e-4).is_ok());
        assert!(resolve(TimeStep::RayleighFraction(0.31), 1e-4).is_err());
    }
}
