//! Bed builder: insert N particles (or enough for a fill height) on a jittered lattice without
//! overlap, then settle them under gravity until the mean kinetic energy per particle falls below a
//! threshold; report the packed height and the solid fraction.

use crate::container::BoxContainer;
use crate::distribution::SizeDistribution;
use crate::error::DemError;
use crate::particles::Particles;
use crate::system::DemSystem;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How many particles to insert.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fill {
    /// Exactly this many particles.
    Count(usize),
    /// Enough particles for this packed height \[m\] at solid fraction 0.6 (a random close packing of
    /// the paper's spheres packs at 0.59-0.62; the settled height is reported).
    Height(f64),
}

/// What to insert.
#[derive(Debug, Clone, PartialEq)]
pub struct BedSpec {
    /// How many particles, or up to which height.
    pub fill: Fill,
    /// Size distribution by mass fraction.
    pub distribution: SizeDistribution,
    /// Particle density \[kg/m³\].
    pub density: f64,
    /// Material index (into the system's [`crate::material::MaterialTable`]).
    pub material: u8,
    /// Phase tag of the inserted particles (for output).
    pub phase: u8,
    /// Seed of the size shuffle, the lattice jitter and the initial velocities.
    pub seed: u64,
    /// Random initial speed per component, uniform in ±this \[m/s\] (breaks the lattice order).
    pub initial_speed: f64,
}

/// Lattice insertion: a simple cubic lattice of spacing a = 1.05 d_max inside the box, filled
/// bottom-up, each site jittered by up to (a − d_max)/2 per axis, so that no two spheres overlap.
pub fn insert_lattice(spec: &BedSpec, container: &BoxContainer) -> Result<Particles, DemError> {
    let dmax = spec.distribution.max_diameter();
    let a = 1.05 * dmax;
    let jitter = 0.5 * (a - dmax) * 0.999;
    let w = container.hi[0] - container.lo[0];
    let t = container.hi[2] - container.lo[2];
    let nx = ((w - 2.0 * jitter) / a).floor() as usize;
    let nz = ((t - 2.0 * jitter) / a).floor() as usize;
    if nx == 0 || nz == 0 {
        return Err(DemError::Insertion(format!(
            "box {w:.4} m x {t:.4} m is too narrow for particles of diameter {dmax:.3e} m"
        )));
    }
    let n = match spec.fill {
        Fill::Count(n) => n,
        Fill::Height(h) => {
            if !(h.is_finite() && h > 0.0) {
                return Err(DemError::invalid("fill_height", h, "must be > 0 m"));
            }
            (0.6 * w * t * h / spec.distribution.mean_volume()).round() as usize
        }
    };
    let layers = n.div_ceil(nx * nz);
    let top = container.lo[1] + layers as f64 * a + jitter;
    let room = container.hi[1] - container.lo[1];
    if !container.lid {
        // open top: fine, the lattice may stand above the side walls before settling
    } else if top > container.hi[1] {
        return Err(DemError::Insertion(format!(
            "{n} particles need a lattice {:.4} m high, the box is {room:.4} m (raise the lid)",
            top - container.lo[1]
        )));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let diameters = spec.distribution.sample(n, &mut rng);
    let x0 = container.lo[0] + 0.5 * (w - (nx as f64 - 1.0) * a);
    let z0 = container.lo[2] + 0.5 * (t - (nz as f64 - 1.0) * a);
    let mut p = Particles::new();
    for (k, &d) in diameters.iter().enumerate() {
        let layer = k / (nx * nz);
        let rem = k % (nx * nz);
        let (ix, iz) = (rem % nx, rem / nx);
        let mut j = || rng.gen_range(-jitter..=jitter);
        let pos = [
            x0 + ix as f64 * a + j(),
            container.lo[1] + 0.5 * a + layer as f64 * a + j(),
            z0 + iz as f64 * a + j(),
        ];
        let i = p.push(pos, 0.5 * d, spec.density, spec.material, spec.phase);
        let s = spec.initial_speed;
        if s > 0.0 {
            p.velocity[i] = [
                rng.gen_range(-s..=s),
                rng.gen_range(-s..=s),
                rng.gen_range(-s..=s),
            ];
        }
    }
    Ok(p)
}

/// When a bed counts as settled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettleOptions {
    /// Mean translational kinetic energy per particle below which the bed is settled \[J\]; `None`:
    /// the energy of a particle of mean mass moving at 1 mm/s (the LAMMPS benchmark's criterion).
    /// Rotation is left out: a caged particle without contacts (a rattler) keeps its spin forever
    /// in this contact model (no rolling resistance), as in LAMMPS's `ke`.
    pub ke_threshold: Option<f64>,
    /// Check every this many steps.
    pub check_every: u64,
    /// Give up after this many steps.
    pub max_steps: u64,
}

impl Default for SettleOptions {
    fn default() -> Self {
        SettleOptions {
            ke_threshold: None,
            check_every: 500,
            max_steps: 400_000,
        }
    }
}

/// Result of settling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettleReport {
    /// Steps run.
    pub steps: u64,
    /// Mean kinetic energy per particle at the end \[J\].
    pub mean_kinetic_energy: f64,
    /// Packed height above the box bottom \[m\].
    pub packed_height: f64,
    /// Solid fraction of the packed bed.
    pub solid_fraction: f64,
}

/// Runs the system (vibration switched off) until the mean translational kinetic energy per particle
/// is below the threshold.
pub fn settle(sys: &mut DemSystem, opts: &SettleOptions) -> Result<SettleReport, DemError> {
    let vib = sys.container.vibration.take();
    let n = sys.particles.len().max(1);
    let threshold = opts
        .ke_threshold
        .unwrap_or_else(|| 0.5 * sys.particles.total_mass() / n as f64 * 1e-6);
    let mut steps = 0;
    let result = loop {
        if let Err(e) = sys.run(opts.check_every) {
            break Err(e);
        }
        steps += opts.check_every;
        let ke = sys.particles.translational_kinetic_energy() / n as f64;
        if ke < threshold {
            let (h, phi) = packed_height(&sys.particles, &sys.container);
            break Ok(SettleReport {
                steps,
                mean_kinetic_energy: ke,
                packed_height: h,
                solid_fraction: phi,
            });
        }
        if steps >= opts.max_steps {
            break Err(DemError::NotSettled {
                steps,
                ke,
                threshold,
            });
        }
    };
    sys.container.vibration = vib;
    result
}

/// Packed height and solid fraction: the bed surface is the mean, over columns of one mean diameter
/// square in x-z, of the highest particle top (y + R) in each column; the solid fraction is the
/// particle volume over W × T × height. Heights are relative to the box bottom at rest.
pub fn packed_height(p: &Particles, c: &BoxContainer) -> (f64, f64) {
    if p.is_empty() {
        return (0.0, 0.0);
    }
    let dmean = 2.0 * p.radius.iter().sum::<f64>() / p.len() as f64;
    let w = c.hi[0] - c.lo[0];
    let t = c.hi[2] - c.lo[2];
    let nx = ((w / dmean).floor() as usize).max(1);
    let nz = ((t / dmean).floor() as usize).max(1);
    let mut top = vec![f64::NEG_INFINITY; nx * nz];
    let y0 = c.lo[1];
    for i in 0..p.len() {
        let x = p.position[i];
        let ix = (((x[0] - c.lo[0]) / w * nx as f64) as isize).clamp(0, nx as isize - 1) as usize;
        let iz = (((x[2] - c.lo[2]) / t * nz as f64) as isize).clamp(0, nz as isize - 1) as usize;
        let k = iz * nx + ix;
        top[k] = top[k].max(x[1] + p.radius[i] - y0);
    }
    let filled: Vec<f64> = top.into_iter().filter(|v| v.is_finite()).collect();
    let h = filled.iter().sum::<f64>() / filled.len() as f64;
    let vol: f64 = p
        .radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    (h, vol / (w * t * h))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(fill: Fill) -> BedSpec {
        BedSpec {
            fill,
            distribution: SizeDistribution::paper(1.16e-3),
            density: 6000.0,
            material: 0,
            phase: 0,
            seed: 9,
            initial_speed: 0.05,
        }
    }

    #[test]
    fn lattice_insertion_has_no_overlap_and_stays_in_the_box() {
        let c = BoxContainer::open_top(0.02, 0.1, 0.01, 0);
        let p = insert_lattice(&spec(Fill::Count(2000)), &c).unwrap();
        assert_eq!(p.len(), 2000);
        for i in 0..p.len() {
            for k in [0, 2] {
                assert!(
                    p.position[i][k] - p.radius[i] >= c.lo[k]
                        && p.position[i][k] + p.radius[i] <= c.hi[k]
                );
            }
            assert!(p.position[i][1] - p.radius[i] >= c.lo[1]);
            for j in 0..i {
                let d = crate::vec3::norm(crate::vec3::sub(p.position[i], p.position[j]));
                assert!(
                    d >= p.radius[i] + p.radius[j],
                    "particles {i} and {j} overlap"
                );
            }
        }
    }

    #[test]
    fn fill_height_gives_the_expected_count() {
        let c = BoxContainer::open_top(0.02, 0.1, 0.01, 0);
        let p = insert_lattice(&spec(Fill::Height(0.02)), &c).unwrap();
        let v: f64 = p
            .radius
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
            .sum();
        let phi = v / (0.02 * 0.01 * 0.02);
        assert!(
            (phi - 0.6).abs() < 0.01,
            "solid fraction of the requested height: {phi}"
        );
        assert!(insert_lattice(&spec(Fill::Height(-1.0)), &c).is_err());
    }
}
