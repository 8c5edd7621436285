//! Guards of the time loop: overlap, finiteness, particles inside the box.

use super::DemSystem;
use crate::error::DemError;

impl DemSystem {
    pub(super) fn check_overlap(&self) -> Result<(), DemError> {
        let r = self.stats.max_overlap_ratio;
        if r.is_nan() || r > self.config.max_overlap_ratio {
            return Err(DemError::BlowUp {
                step: self.step,
                time: self.time(),
                what: format!(
                    "overlap {:.1} % of a radius exceeds the guard {:.1} %{} (time step too large, particles inserted overlapping, or a force blow-up)",
                    100.0 * self.stats.max_overlap_ratio,
                    100.0 * self.config.max_overlap_ratio,
                    self.worst_overlap()
                        .map_or(String::new(), |w| format!(" at {w}"))
                ),
            });
        }
        Ok(())
    }

    /// The pair (or particle and wall) with the largest overlap ratio δ/min(r): a text naming the
    /// particle ids, for the overlap guard's message.
    fn worst_overlap(&self) -> Option<String> {
        let p = &self.particles;
        let nl = &self.neighbours;
        let mut best: Option<(f64, String)> = None;
        let mut offer = |ratio: f64, what: &dyn Fn() -> String| {
            if best.as_ref().is_none_or(|(b, _)| ratio > *b) {
                best = Some((ratio, what()));
            }
        };
        if nl.row_start.len() == p.len() + 1 {
            for i in 0..p.len() {
                for q in nl.row(i) {
                    let j = nl.j(q);
                    let d = crate::vec3::sub(p.position[i], p.position[j]);
                    let dist = crate::vec3::dot(d, d).sqrt();
                    let delta = p.radius[i] + p.radius[j] - dist;
                    if delta > 0.0 {
                        let ratio = delta / p.radius[i].min(p.radius[j]);
                        offer(ratio, &|| {
                            format!("particles id {} and id {}", p.id[i], p.id[j])
                        });
                    }
                }
            }
        }
        let c = &self.container;
        let off = c.wall_offset(self.time());
        for i in 0..p.len() {
            let x = p.position[i];
            let r = p.radius[i];
            let lo = [c.lo[0], c.lo[1] + off, c.lo[2]];
            let hi = [c.hi[0], c.hi[1] + off, c.hi[2]];
            for k in 0..3 {
                let walls = [(2 * k, x[k] - lo[k]), (2 * k + 1, hi[k] - x[k])];
                for (w, gap) in walls {
                    let name = crate::container::WALL_NAMES[w];
                    if w == 3 && !c.lid {
                        continue;
                    }
                    let delta = r - gap;
                    if delta > 0.0 {
                        offer(delta / r, &|| {
                            format!("particle id {} and wall {name}", p.id[i])
                        });
                    }
                }
            }
        }
        best.map(|(_, w)| w)
    }

    /// Guard: every particle's position, velocity, angular velocity and force finite. Names the
    /// first particle and quantity that is not.
    pub fn check_finite(&self) -> Result<(), DemError> {
        let p = &self.particles;
        for i in 0..p.len() {
            for (name, v) in [
                ("position", p.position[i]),
                ("velocity", p.velocity[i]),
                ("angular velocity", p.omega[i]),
                ("force", p.force[i]),
                ("torque", p.torque[i]),
            ] {
                if !v.iter().all(|x| x.is_finite()) {
                    return Err(DemError::BlowUp {
                        step: self.step,
                        time: self.time(),
                        what: format!(
                            "non-finite {name} ({:e}, {:e}, {:e}) of particle id {}",
                            v[0], v[1], v[2], p.id[i]
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// Guard: every particle inside the box (its centre not beyond a wall plane, nor above the top
    /// of an open box, by more than its radius). Names the first particle outside.
    pub fn check_inside(&self) -> Result<(), DemError> {
        let p = &self.particles;
        let c = &self.container;
        let off = c.wall_offset(self.time());
        let lo = [c.lo[0], c.lo[1] + off, c.lo[2]];
        let hi = [c.hi[0], c.hi[1] + off, c.hi[2]];
        for i in 0..p.len() {
            let x = p.position[i];
            let r = p.radius[i];
            let out = (0..3).find(|&k| !(x[k] >= lo[k] - r && x[k] <= hi[k] + r));
            if let Some(k) = out {
                let side = if x[k] > hi[k] + r {
                    ["x_high", "the top", "z_high"][k]
                } else {
                    ["x_low", "the bottom", "z_low"][k]
                };
                return Err(DemError::BlowUp {
                    step: self.step,
                    time: self.time(),
                    what: format!(
                        "particle id {} at ({:.3}, {:.3}, {:.3}) mm is outside the box ({} of [{:.3}, {:.3}] mm along {}, past {side}){}",
                        p.id[i],
                        1e3 * x[0],
                        1e3 * x[1],
                        1e3 * x[2],
                        1e3 * x[k],
                        1e3 * lo[k],
                        1e3 * hi[k],
                        ["x", "y", "z"][k],
                        if k == 1 && x[k] > hi[k] {
                            ": thrown out of the open top (vibration or gas too strong, or too little freeboard)"
                        } else {
                            ": through a wall (time step too large or a force blow-up)"
                        }
                    ),
                });
            }
        }
        Ok(())
    }

    /// The blow-up error of a step whose displacement came out non-finite: the first particle
    /// and quantity that is not finite ([`DemSystem::check_finite`]).
    pub(super) fn nonfinite_error(&self) -> DemError {
        self.check_finite()
            .err()
            .unwrap_or_else(|| DemError::BlowUp {
                step: self.step,
                time: self.time(),
                what: "non-finite particle displacement".into(),
            })
    }
}
