//! The granular contact law, composed of small sub-models like LAMMPS's `granular_model` with its
//! `gran_sub_mod_*`: a [`normal`] elastic model (Hertz), a [`damping`] model (viscoelastic, from the
//! restitution coefficient), a [`tangential`] model (Mindlin-type history with Coulomb cap).
//!
//! Each sub-model is one generic function over [`Real`], the number type: `f64` for one contact
//! (particle-wall) and [`crate::simd::F64x8`] for eight particle-particle contacts at once
//! ([`batch`]). A [`ContactLaw`] composes them; [`HertzMindlin`] is LIGGGHTS's
//! `gran model hertz tangential history` (docs/physics.md §3), and the scalar [`hertz_mindlin()`]
//! and the batched [`contact_batch`] both run its one definition, like LAMMPS's one stateless
//! kernel shared by its CPU and Kokkos paths.

pub mod batch;
pub mod damping;
pub mod hertz_mindlin;
pub mod normal;
pub mod tangential;

pub use batch::{contact_batch, ContactBatch, LaneParams, ParamLanes};
pub use hertz_mindlin::{hertz_mindlin, HertzMindlin};

use crate::material::PairParams;
use crate::simd::{F64x8, F64xN, Real, LANES};

/// A 3-vector of a [`Real`] type (three lanes' worth of x, y, z for [`F64x8`]).
pub type Vec3T<T> = [T; 3];

/// a · b = a_x b_x + a_y b_y + a_z b_z (summed left to right).
#[inline(always)]
pub(crate) fn dot<T: Real>(a: Vec3T<T>, b: Vec3T<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// a × b.
#[inline(always)]
pub(crate) fn cross<T: Real>(a: Vec3T<T>, b: Vec3T<T>) -> Vec3T<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// How the normal force enters the contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NormalForceMode {
    /// LIGGGHTS default: F_n = k_n δ − γ_n v_n, attractive values kept (and |F_n| caps friction).
    #[default]
    Unclipped,
    /// F_n clipped at zero (no attraction near separation); an option, not the default.
    ClipAttractive,
}

/// Geometry of one contact (of each lane's contact for [`F64x8`]).
#[derive(Debug, Clone, Copy)]
pub struct ContactGeometry<T = f64> {
    /// Unit normal pointing from j (or the wall) to i.
    pub en: Vec3T<T>,
    /// Overlap δ > 0 \[m\].
    pub delta: T,
    /// R* = R_i R_j/(R_i + R_j) (wall: R_i).
    pub r_star: T,
    /// m* = m_i m_j/(m_i + m_j) (wall: m_i).
    pub m_star: T,
}

/// Result of one contact: the force on i (j gets −force) and n × F_t for the torques
/// T_i = −(R_i − δ/2) (n × F_t), T_j = −(R_j − δ/2) (n × F_t).
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactForce<T = f64> {
    /// Force on i, F = F_n n + F_t \[N\].
    pub force: Vec3T<T>,
    /// n × F_t \[N\].
    pub n_cross_ft: Vec3T<T>,
    /// Normal force F_n (signed, positive repulsive) \[N\].
    pub f_n: T,
}

/// The constants of a material pair ([`PairParams`]) as a [`Real`] type: the same in every lane
/// ([`ContactParams::splat`]) or one pair per lane ([`ParamLanes`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactParams<T = f64> {
    /// E* \[Pa\].
    pub e_star: T,
    /// G* \[Pa\].
    pub g_star: T,
    /// −2 sqrt(5/6) β.
    pub damping_factor: T,
    /// sqrt(S_t/S_n) = sqrt(8 G*/(2 E*)), so that γ_t = γ_n · ratio.
    pub tangential_damping_ratio: T,
    /// Coulomb friction coefficient μ.
    pub friction: T,
}

impl<T: Real> ContactParams<T> {
    /// The constants `p` in every lane.
    #[inline(always)]
    pub fn splat(p: &PairParams) -> Self {
        ContactParams {
            e_star: T::splat(p.e_star),
            g_star: T::splat(p.g_star),
            damping_factor: T::splat(p.damping_factor),
            tangential_damping_ratio: T::splat(p.tangential_damping_ratio),
            friction: T::splat(p.friction),
        }
    }
}

impl ContactParams<F64x8> {
    /// Lanes `start .. start + W` of the constants.
    #[inline(always)]
    pub fn part<const W: usize>(&self, start: usize) -> ContactParams<F64xN<W>> {
        ContactParams {
            e_star: F64xN::load(&self.e_star.0, start),
            g_star: F64xN::load(&self.g_star.0, start),
            damping_factor: F64xN::load(&self.damping_factor.0, start),
            tangential_damping_ratio: F64xN::load(&self.tangential_damping_ratio.0, start),
            friction: F64xN::load(&self.friction.0, start),
        }
    }

    /// Fills lane `l` with the pair constants `p`.
    #[inline(always)]
    pub fn set(&mut self, l: usize, p: &PairParams) {
        debug_assert!(l < LANES);
        self.e_star.0[l] = p.e_star;
        self.g_star.0[l] = p.g_star;
        self.damping_factor.0[l] = p.damping_factor;
        self.tangential_damping_ratio.0[l] = p.tangential_damping_ratio;
        self.friction.0[l] = p.friction;
    }
}

/// A contact law: the force and torque of one contact from its geometry, relative motion and
/// tangential history, written once over [`Real`] so that the particle-wall path (`f64`) and the
/// batched particle-particle kernel ([`contact_batch`], [`F64x8`]) run the same definition.
/// The system fixes its law at compile time ([`crate::system::Law`]); another law (e.g. Hooke)
/// is another implementation.
pub trait ContactLaw {
    /// The force on i and n × F_t for a contact with overlap > 0, advancing the tangential
    /// history `history` by `dt`.
    ///
    /// `v_rel` = v_i − v_j; `w_rel` = (R_i − δ/2) ω_i + (R_j − δ/2) ω_j (wall: only i's term).
    #[allow(clippy::too_many_arguments)]
    fn contact<T: Real>(
        p: &ContactParams<T>,
        g: &ContactGeometry<T>,
        v_rel: Vec3T<T>,
        w_rel: Vec3T<T>,
        history: &mut Vec3T<T>,
        dt: T,
        mode: NormalForceMode,
    ) -> ContactForce<T>;
}
