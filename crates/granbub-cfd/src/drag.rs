//! Gas-particle drag laws behind one trait. Each returns the particle drag coefficient C_d \[kg/s\]
//! with F_d = C_d (u_f − v_p), u_f the interstitial gas velocity (model A: the pressure-gradient
//! force −V_p ∇p is applied separately). Conventions: φ = 1 − ε, slip w = |u_f − v_p|,
//! V_p = π d³/6, μ = ρ_g ν.

use crate::Gas;

/// What a drag law needs for one particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DragInput {
    /// Particle diameter d \[m\].
    pub diameter: f64,
    /// Void fraction ε at the particle.
    pub eps: f64,
    /// Slip speed |u_f − v_p| \[m/s\] (interstitial).
    pub slip: f64,
    /// The gas (ρ_g, ν; μ = ρ_g ν).
    pub gas: Gas,
}

impl DragInput {
    fn volume(&self) -> f64 {
        std::f64::consts::PI / 6.0 * (self.diameter * self.diameter * self.diameter)
    }
}

/// A drag law: the coefficient C_d of F_d = C_d (u_f − v_p).
pub trait DragLaw: Send + Sync {
    /// The law's name (`koch-hill`, `di-felice`, `beetstra`, `gidaspow`, `wen-yu`), which
    /// [`DragModel::parse`] reads back.
    fn name(&self) -> &'static str;
    /// C_d \[kg/s\] of F_d = C_d (u_f − v_p) for one particle.
    fn coefficient(&self, q: &DragInput) -> f64;
}

/// Koch-Hill (Koch & Hill 2001, Annu. Rev. Fluid Mech. 33; Hill, Koch & Ladd 2001, JFM 448) as
/// coded in cfdemCoupling `KochHillDrag` (docs/physics.md §4): Re_p = d ε w/ν,
/// F0 = (1 + 3√(φ/2) + 135/64 φ ln φ + 16.14 φ)/(1 + 0.681 φ − 8.48 φ² + 8.16 φ³) for φ < 0.4,
/// 10 φ/ε³ otherwise; F3 = 0.0673 + 0.212 φ + 0.0232/ε⁵;
/// β = 18 μ ε² (F0 + F3 Re_p/2)/d²; C_d = V_p β.
#[derive(Debug, Clone, Copy, Default)]
pub struct KochHill;

impl KochHill {
    /// F0(φ) of cfdemCoupling ([`granbub_model::koch_hill::f0`], the one definition).
    pub fn f0(phi: f64) -> f64 {
        granbub_model::koch_hill::f0(phi)
    }
    /// F3(φ) of cfdemCoupling ([`granbub_model::koch_hill::f3`], the one definition).
    pub fn f3(phi: f64) -> f64 {
        granbub_model::koch_hill::f3(phi)
    }
    /// β = 18 μ ε² (F0 + F3 Re_p/2)/d² \[kg/(m³ s)\].
    pub fn beta(q: &DragInput) -> f64 {
        let phi = 1.0 - q.eps;
        let re = q.diameter * q.eps * q.slip / q.gas.viscosity;
        18.0 * q.gas.mu() * q.eps * q.eps * (Self::f0(phi) + 0.5 * Self::f3(phi) * re)
            / (q.diameter * q.diameter)
    }
}

impl DragLaw for KochHill {
    fn name(&self) -> &'static str {
        "koch-hill"
    }
    fn coefficient(&self, q: &DragInput) -> f64 {
        q.volume() * Self::beta(q)
    }
}

/// Di Felice (1994, Int. J. Multiphase Flow 20, 153): F_d = ½ ρ_g C_D (π d²/4) ε^{2−χ} w (u_f − v),
/// C_D = (0.63 + 4.8/√Re)², Re = ε ρ_g d w/μ, χ = 3.7 − 0.65 exp(−(1.5 − log₁₀ Re)²/2).
#[derive(Debug, Clone, Copy, Default)]
pub struct DiFelice;

impl DragLaw for DiFelice {
    fn name(&self) -> &'static str {
        "di-felice"
    }
    fn coefficient(&self, q: &DragInput) -> f64 {
        let re = (q.eps * q.diameter * q.slip / q.gas.viscosity).max(1e-12);
        let chi = 3.7 - 0.65 * (-(1.5 - re.log10()).powi(2) / 2.0).exp();
        // C_D w = (0.63 √w + 4.8 √(ν/(ε d)))², finite at w = 0
        let cdw =
            (0.63 * q.slip.sqrt() + 4.8 * (q.gas.viscosity / (q.eps * q.diameter)).sqrt()).powi(2);
        0.5 * q.gas.density * cdw * std::f64::consts::PI / 4.0
            * q.diameter
            * q.diameter
            * q.eps.powf(2.0 - chi)
    }
}

/// Beetstra, van der Hoef & Kuipers (2007, AIChE J. 53, 489), monodisperse form:
/// F = 10φ/ε² + ε²(1 + 1.5√φ) + 0.413 Re/(24 ε²) (1/ε + 3εφ + 8.4 Re^{−0.343})
/// / (1 + 10^{3φ} Re^{−(1+4φ)/2}), Re = ε ρ_g d w/μ; total fluid force 3πμ d ε w F normalised by
/// the superficial slip, of which the drag (model A, without the pressure-gradient part) is the
/// fraction ε: C_d = 3π μ d ε F.
#[derive(Debug, Clone, Copy, Default)]
pub struct Beetstra;

impl DragLaw for Beetstra {
    fn name(&self) -> &'static str {
        "beetstra"
    }
    fn coefficient(&self, q: &DragInput) -> f64 {
        let e = q.eps;
        let phi = 1.0 - e;
        let re = (e * q.diameter * q.slip / q.gas.viscosity).max(1e-12);
        let f = 10.0 * phi / (e * e)
            + e * e * (1.0 + 1.5 * phi.sqrt())
            + 0.413 * re / (24.0 * e * e) * (1.0 / e + 3.0 * e * phi + 8.4 * re.powf(-0.343))
                / (1.0 + 10f64.powf(3.0 * phi) * re.powf(-0.5 * (1.0 + 4.0 * phi)));
        3.0 * std::f64::consts::PI * q.gas.mu() * q.diameter * e * f
    }
}

/// Wen & Yu (1966, Chem. Eng. Prog. Symp. Ser. 62, 100): β = ¾ C_D ε φ ρ_g w ε^{−2.65}/d,
/// C_D = 24/Re (1 + 0.15 Re^0.687) for Re < 1000, 0.44 above, Re = ε ρ_g d w/μ; C_d = β V_p/φ.
#[derive(Debug, Clone, Copy, Default)]
pub struct WenYu;

impl WenYu {
    fn beta_over_phi(q: &DragInput) -> f64 {
        let e = q.eps;
        let re = e * q.diameter * q.slip / q.gas.viscosity;
        // C_D Re (finite at Re = 0)
        let cd_re = if re < 1000.0 {
            24.0 * (1.0 + 0.15 * re.powf(0.687))
        } else {
            0.44 * re
        };
        // ¾ C_D ε ρ w ε^-2.65 / d with w = Re μ/(ε ρ d)
        0.75 * cd_re * q.gas.mu() / (q.diameter * q.diameter) * e.powf(-2.65)
    }
}

impl DragLaw for WenYu {
    fn name(&self) -> &'static str {
        "wen-yu"
    }
    fn coefficient(&self, q: &DragInput) -> f64 {
        q.volume() * Self::beta_over_phi(q)
    }
}

/// Gidaspow (1994, *Multiphase Flow and Fluidization*): Ergun for ε < 0.8,
/// β = 150 φ² μ/(ε d²) + 1.75 φ ρ_g w/d, Wen-Yu above; C_d = β V_p/φ.
#[derive(Debug, Clone, Copy, Default)]
pub struct Gidaspow;

impl DragLaw for Gidaspow {
    fn name(&self) -> &'static str {
        "gidaspow"
    }
    fn coefficient(&self, q: &DragInput) -> f64 {
        if q.eps < 0.8 {
            let phi = 1.0 - q.eps;
            let d = q.diameter;
            let beta_over_phi =
                150.0 * phi * q.gas.mu() / (q.eps * d * d) + 1.75 * q.gas.density * q.slip / d;
            q.volume() * beta_over_phi
        } else {
            WenYu.coefficient(q)
        }
    }
}

/// The drag law of a run (default Koch-Hill, as the paper).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DragModel {
    /// [`KochHill`], the paper's law (default).
    #[default]
    KochHill,
    /// [`DiFelice`].
    DiFelice,
    /// [`Beetstra`] (van der Hoef and Kuipers).
    Beetstra,
    /// [`Gidaspow`] (Ergun below ε = 0.8, Wen-Yu above).
    Gidaspow,
    /// [`WenYu`].
    WenYu,
}

impl DragModel {
    /// Every law, the default first.
    pub const ALL: [DragModel; 5] = [
        DragModel::KochHill,
        DragModel::DiFelice,
        DragModel::Beetstra,
        DragModel::Gidaspow,
        DragModel::WenYu,
    ];
    /// The law itself.
    pub fn law(&self) -> &'static dyn DragLaw {
        match self {
            DragModel::KochHill => &KochHill,
            DragModel::DiFelice => &DiFelice,
            DragModel::Beetstra => &Beetstra,
            DragModel::Gidaspow => &Gidaspow,
            DragModel::WenYu => &WenYu,
        }
    }
    /// The model of a [`DragLaw::name`]; `None` for an unknown name.
    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.law().name() == s)
    }
}

/// Homogeneous dynamic pressure gradient −dp/dy − ρ_g g of a uniform fixed bed of spheres of
/// diameter d at void fraction ε and superficial velocity U: K U/ε² with K = φ C_d/V_p evaluated
/// at the interstitial slip U/ε (from the gas equation at steady state, model A).
pub fn homogeneous_pressure_gradient(law: &dyn DragLaw, d: f64, eps: f64, u: f64, gas: Gas) -> f64 {
    let q = DragInput {
        diameter: d,
        eps,
        slip: u / eps,
        gas,
    };
    let vp = std::f64::consts::PI / 6.0 * (d * d * d);
    (1.0 - eps) * law.coefficient(&q) / vp * u / (eps * eps)
}

/// Homogeneous minimum fluidisation velocity of the law: the U at which the dynamic pressure
/// gradient equals the bed weight per volume (1 − ε)(ρ_p − ρ_g) g (bisection).
pub fn homogeneous_u_mf(law: &dyn DragLaw, d: f64, eps: f64, rho_p: f64, gas: Gas, g: f64) -> f64 {
    let target = (1.0 - eps) * (rho_p - gas.density) * g;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while homogeneous_pressure_gradient(law, d, eps, hi, gas) < target {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if homogeneous_pressure_gradient(law, d, eps, mid, gas) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
