//! Normal elastic sub-model: Hertz (docs/physics.md §3).

/// Hertz stiffnesses at overlap δ: S_n = 2 E* sqrt(R* δ), k_n = (4/3) E* sqrt(R* δ),
/// so that the elastic force k_n δ = (4/3) E* sqrt(R*) δ^{3/2}.
#[derive(Debug, Clone, Copy)]
pub struct HertzStiffness {
    /// sqrt(R* δ) \[m\].
    pub sqrt_rd: f64,
    /// Contact stiffness S_n = 2 E* sqrt(R* δ) \[N/m\].
    pub s_n: f64,
    /// Secant stiffness k_n = (4/3) E* sqrt(R* δ) \[N/m\].
    pub k_n: f64,
}

/// Hertz normal stiffness for effective modulus `e_star`, effective radius `r_star`, overlap `delta`.
#[inline(always)]
pub fn hertz(e_star: f64, r_star: f64, delta: f64) -> HertzStiffness {
    let sqrt_rd = (r_star * delta).sqrt();
    HertzStiffness {
        sqrt_rd,
        s_n: 2.0 * e_star * sqrt_rd,
        k_n: (4.0 / 3.0) * e_star * sqrt_rd,
    }
}
