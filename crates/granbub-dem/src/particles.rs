//! Structure-of-arrays particle store (f64). One array per quantity; index = storage slot, which
//! changes when particles are re-sorted for locality; `id` is the stable particle identity.

use crate::vec3::Vec3;

/// All particles of a simulation, one array per quantity.
#[derive(Debug, Clone, Default)]
pub struct Particles {
    /// Centre position x \[m\].
    pub position: Vec<Vec3>,
    /// Velocity v \[m/s\].
    pub velocity: Vec<Vec3>,
    /// Angular velocity ω \[rad/s\].
    pub omega: Vec<Vec3>,
    /// Total force of the last force evaluation \[N\].
    pub force: Vec<Vec3>,
    /// Total torque of the last force evaluation \[N m\].
    pub torque: Vec<Vec3>,
    /// External force added to every force evaluation (e.g. gas drag), \[N\].
    pub external_force: Vec<Vec3>,
    /// Gas drag coefficient C_d \[kg/s\] set by the coupling: the drag F_d = C_d (u_f − v) is
    /// evaluated at every DEM step with the current particle velocity (docs/physics.md §4).
    pub drag_coefficient: Vec<f64>,
    /// Interstitial gas velocity u_f at the particle \[m/s\] (set by the coupling).
    pub fluid_velocity: Vec<Vec3>,
    /// Drag impulse Σ F_d dt accumulated since the coupling last reset it \[N s\]: the gas receives
    /// exactly its negative (Newton's third law across the coupling).
    pub drag_impulse: Vec<Vec3>,
    /// Radius R \[m\].
    pub radius: Vec<f64>,
    /// Mass m \[kg\].
    pub mass: Vec<f64>,
    /// 1/m.
    pub inv_mass: Vec<f64>,
    /// 1/I with I = m d²/10 = (2/5) m R² (paper Eq. 2.2).
    pub inv_inertia: Vec<f64>,
    /// Material index into the material table.
    pub material: Vec<u8>,
    /// Phase (0 = bulk, 1 = cluster, ...).
    pub phase: Vec<u8>,
    /// Stable particle id.
    pub id: Vec<u32>,
}

/// Volume of a sphere of radius r \[m³\]: V = 4/3 π r³, with r³ as r·r·r (the rounding the
/// measurements of packing and void fraction have always used).
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * (r * r * r)
}

impl Particles {
    /// No particles.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Adds a particle of radius `r` and density `rho` at rest; returns its storage index.
    pub fn push(
        &mut self,
        position: Vec3,
        radius: f64,
        density: f64,
        material: u8,
        phase: u8,
    ) -> usize {
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * (radius * radius * radius);
        let inertia = 0.4 * mass * radius * radius;
        let id = self.position.len() as u32;
        self.position.push(position);
        self.velocity.push([0.0; 3]);
        self.omega.push([0.0; 3]);
        self.force.push([0.0; 3]);
        self.torque.push([0.0; 3]);
        self.external_force.push([0.0; 3]);
        self.drag_coefficient.push(0.0);
        self.fluid_velocity.push([0.0; 3]);
        self.drag_impulse.push([0.0; 3]);
        self.radius.push(radius);
        self.mass.push(mass);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia.push(1.0 / inertia);
        self.material.push(material);
        self.phase.push(phase);
        self.id.push(id);
        self.len() - 1
    }

    /// Removes the particles for which `remove` is true, keeping the order of the rest.
    pub fn retain(&mut self, mut keep: impl FnMut(usize) -> bool) {
        let mask: Vec<bool> = (0..self.len()).map(&mut keep).collect();
        fn filter<T: Copy>(v: &mut Vec<T>, mask: &[bool]) {
            let mut k = 0;
            v.retain(|_| {
                let r = mask[k];
                k += 1;
                r
            });
        }
        filter(&mut self.position, &mask);
        filter(&mut self.velocity, &mask);
        filter(&mut self.omega, &mask);
        filter(&mut self.force, &mask);
        filter(&mut self.torque, &mask);
        filter(&mut self.external_force, &mask);
        filter(&mut self.drag_coefficient, &mask);
        filter(&mut self.fluid_velocity, &mask);
        filter(&mut self.drag_impulse, &mask);
        filter(&mut self.radius, &mask);
        filter(&mut self.mass, &mask);
        filter(&mut self.inv_mass, &mask);
        filter(&mut self.inv_inertia, &mask);
        filter(&mut self.material, &mask);
        filter(&mut self.phase, &mask);
        filter(&mut self.id, &mask);
    }

    /// Reorders every array so that new slot `k` holds old slot `order[k]`.
    pub fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            let out: Vec<T> = order.iter().map(|&o| v[o as usize]).collect();
            *v = out;
        }
        apply(&mut self.position, order);
        apply(&mut self.velocity, order);
        apply(&mut self.omega, order);
        apply(&mut self.force, order);
        apply(&mut self.torque, order);
        apply(&mut self.external_force, order);
        apply(&mut self.drag_coefficient, order);
        apply(&mut self.fluid_velocity, order);
        apply(&mut self.drag_impulse, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.inv_inertia, order);
        apply(&mut self.material, order);
        apply(&mut self.phase, order);
        apply(&mut self.id, order);
    }

    /// Bytes held per particle by this store.
    pub fn bytes_per_particle() -> usize {
        9 * std::mem::size_of::<Vec3>() + 5 * 8 + 2 + 4
    }

    /// Total kinetic energy, translational + rotational \[J\] (fixed-order sum).
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            let v = self.velocity[i];
            let w = self.omega[i];
            e += 0.5 * self.mass[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            e += 0.5 / self.inv_inertia[i] * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        }
        e
    }

    /// Translational kinetic energy Σ m v²/2 \[J\] (fixed-order sum).
    pub fn translational_kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            let v = self.velocity[i];
            e += 0.5 * self.mass[i] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        }
        e
    }

    /// Total linear momentum (fixed-order sum).
    pub fn momentum(&self) -> Vec3 {
        let mut p = [0.0; 3];
        for i in 0..self.len() {
            for (k, pk) in p.iter_mut().enumerate() {
                *pk += self.mass[i] * self.velocity[i][k];
            }
        }
        p
    }

    /// Total mass \[kg\].
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Smallest radius.
    pub fn min_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(f64::INFINITY, f64::min)
    }

    /// Largest radius.
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }
}
