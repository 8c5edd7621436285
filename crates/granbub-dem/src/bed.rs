//! Bed builder: insert N particles (or enough for a fill height) on a jittered lattice without
//! overlap, then settle them under gravity until the mean kinetic energy per particle falls below a
//! threshold; report the packed height and the solid fraction.

use crate::container::BoxContainer;
use crate::distribution::SizeDistribution;
use crate::error::DemError;
use crate::particles::{sphere_volume, Particles};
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
    /// Largest particle speed while settling \[m/s\] (`None`: no limit), enforced every
    /// [`SPEED_LIMIT_EVERY`] steps by scaling a faster particle's velocity down to it, like
    /// LIGGGHTS's `fix nve/limit`: the collapsing lattice's top layers would otherwise hit the
    /// bed at √(2 g Δh), 2 m/s from the 190 mm a 250 mm bed's top falls, where a soft Hertz
    /// contact (E = 5 MPa) overlaps by a quarter of a radius. Only the packing at rest is kept.
    pub speed_limit: Option<f64>,
}

/// Steps between two enforcements of [`SettleOptions::speed_limit`] (gravity adds g · 50 dt,
/// under 1 cm/s at the paper's dt, in between).
pub const SPEED_LIMIT_EVERY: u64 = 50;

impl Default for SettleOptions {
    fn default() -> Self {
        SettleOptions {
            ke_threshold: None,
            check_every: 500,
            max_steps: 400_000,
            speed_limit: None,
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
    /// Velocities scaled down to [`SettleOptions::speed_limit`] (particle × enforcement).
    pub speed_limited: u64,
    /// Solid fraction of the packed bed.
    pub solid_fraction: f64,
}

/// Runs the system (vibration switched off) until the mean translational kinetic energy per particle
/// is below the threshold.
pub fn settle(sys: &mut DemSystem, opts: &SettleOptions) -> Result<SettleReport, DemError> {
    settle_counted(sys, opts, &mut 0)
}

/// [`settle`] that adds the velocities it scaled down ([`SettleOptions::speed_limit`]) to
/// `limited` and reports the sum (for a settling done in pieces).
pub fn settle_counted(
    sys: &mut DemSystem,
    opts: &SettleOptions,
    limited: &mut u64,
) -> Result<SettleReport, DemError> {
    let vib = sys.container.vibration.take();
    let n = sys.particles.len().max(1);
    let threshold = opts
        .ke_threshold
        .unwrap_or_else(|| 0.5 * sys.particles.total_mass() / n as f64 * 1e-6);
    let mut steps = 0;
    let result = loop {
        if let Err(e) = run_limited(sys, opts.check_every, opts.speed_limit, limited) {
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
                speed_limited: *limited,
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

/// Runs `n` steps; with a speed limit, in pieces of [`SPEED_LIMIT_EVERY`] steps, after each of
/// which every particle faster than the limit has its velocity scaled down to it (counted in
/// `limited`). Where no particle exceeds the limit the pieces give the bits of one `run(n)`.
fn run_limited(
    sys: &mut DemSystem,
    n: u64,
    speed_limit: Option<f64>,
    limited: &mut u64,
) -> Result<(), DemError> {
    let Some(v_max) = speed_limit else {
        return sys.run(n);
    };
    let mut done = 0;
    while done < n {
        let k = SPEED_LIMIT_EVERY.min(n - done);
        sys.run(k)?;
        done += k;
        for v in sys.particles.velocity.iter_mut() {
            let s2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            if s2 > v_max * v_max {
                let f = v_max / s2.sqrt();
                *v = [v[0] * f, v[1] * f, v[2] * f];
                *limited += 1;
            }
        }
    }
    Ok(())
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
    let vol: f64 = p.radius.iter().map(|&r| sphere_volume(r)).sum();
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
        let v: f64 = p.radius.iter().map(|&r| sphere_volume(r)).sum();
        let phi = v / (0.02 * 0.01 * 0.02);
        assert!(
            (phi - 0.6).abs() < 0.01,
            "solid fraction of the requested height: {phi}"
        );
        assert!(insert_lattice(&spec(Fill::Height(-1.0)), &c).is_err());
    }

    fn system(p: Particles, c: BoxContainer) -> DemSystem {
        use crate::material::{Material, MaterialTable};
        use crate::system::DemConfig;
        use crate::timestep::TimeStep;
        let mats = MaterialTable::new(vec![Material::paper_bulk()]).unwrap();
        let tr = DemSystem::smallest_rayleigh_time(&p, &mats);
        let config = DemConfig {
            time_step: TimeStep::Fixed(0.15 * tr),
            threads: Some(1),
            ..Default::default()
        };
        DemSystem::new(p, mats, c, config).unwrap()
    }

    #[test]
    fn a_speed_limit_that_never_acts_changes_no_bit() {
        let c = BoxContainer::open_top(0.015, 0.05, 0.01, 0);
        let p = insert_lattice(&spec(Fill::Count(600)), &c).unwrap();
        let mut a = system(p.clone(), c.clone());
        let mut b = system(p, c);
        let ra = settle(&mut a, &SettleOptions::default()).unwrap();
        let opts = SettleOptions {
            speed_limit: Some(10.0),
            ..Default::default()
        };
        let rb = settle(&mut b, &opts).unwrap();
        assert_eq!(rb.speed_limited, 0);
        assert_eq!(ra, rb);
        assert_eq!(a.state_hash(), b.state_hash());
    }

    #[test]
    fn the_speed_limit_caps_a_falling_sphere_and_counts_it() {
        // a sphere falling freely from 0.3 m would reach 2.4 m/s
        let c = BoxContainer::open_top(0.01, 0.4, 0.01, 0);
        let mut p = Particles::new();
        p.push([0.005, 0.3, 0.005], 0.58e-3, 6000.0, 0, 0);
        let mut sys = system(p, c);
        let dt = sys.dt;
        let (v_max, mut limited) = (0.5, 0);
        let mut fastest = 0.0f64;
        for _ in 0..200 {
            run_limited(&mut sys, 500, Some(v_max), &mut limited).unwrap();
            let v = sys.particles.velocity[0];
            fastest = fastest.max((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
        }
        assert!(fastest <= v_max + 1e-12, "{fastest}");
        assert!(limited > 10, "{limited}");
        // between two enforcements gravity adds at most g · 50 dt: the fall took at least the
        // time of a fall at the limit (0.3 m at 0.5 m/s)
        let y = sys.particles.position[0][1];
        let fallen = 0.3 - y;
        let t = sys.time();
        assert!(fallen <= (v_max + 9.81 * SPEED_LIMIT_EVERY as f64 * dt) * t + 1e-9);
        assert!(fallen > 0.0);
    }
}
