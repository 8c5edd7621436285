//! The paper's set-up, one definition of each number (Metzger et al., JFM 2022, section 2,
//! Tables 1 and 2, Fig. 1a). The other crates take their defaults from here: the analytic model's
//! bed ([`crate::BedProperties::PAPER`]), the DEM material and benchmark bed, the gas coupling's
//! inlet and the `paper` case.

/// Mean bulk particle diameter d_b \[m\].
pub const D_B: f64 = 1.16e-3;
/// Bulk particle density ρ_b \[kg/m³\].
pub const RHO_B: f64 = 6000.0;
/// Size distribution of both phases by mass (Table 1): (d/d_mean, mass fraction).
pub const SIZE_CLASSES: [[f64; 2]; 3] = [[1.0, 0.6], [0.9, 0.2], [1.1, 0.2]];
/// Young's modulus E \[Pa\] (Table 1, both phases and the walls).
pub const YOUNGS_MODULUS: f64 = 5.0e6;
/// Poisson ratio ν (Table 1).
pub const POISSON_RATIO: f64 = 0.45;
/// Coefficient of restitution e (Table 1).
pub const RESTITUTION: f64 = 0.3;
/// Coefficient of friction μ (Table 1).
pub const FRICTION: f64 = 0.15;
/// Superficial inlet velocity U of the simulations \[m/s\] (section 2; the model's figures use
/// Re_b = 88.75, i.e. U = U_mf,b = 1.148 m/s: kept apart on purpose, docs/physics.md §1).
pub const INLET_VELOCITY: f64 = 1.13;
/// Gas density ρ_g \[kg/m³\].
pub const RHO_G: f64 = 1.2;
/// Gas kinematic viscosity ν \[m²/s\].
pub const NU: f64 = 1.5e-5;
/// Gravity g \[m/s²\].
pub const G: f64 = 9.81;
/// Vibration amplitude A \[m\].
pub const AMPLITUDE: f64 = 1e-3;
/// Vibration frequency f \[Hz\].
pub const FREQUENCY: f64 = 10.0;
/// Box width W \[m\].
pub const WIDTH: f64 = 0.2;
/// Box depth T \[m\].
pub const DEPTH: f64 = 0.01;
/// Bed fill height H \[m\].
pub const FILL_HEIGHT: f64 = 0.25;
/// Cluster width W_c \[m\] (W* = W_c/W = 0.15).
pub const CLUSTER_WIDTH: f64 = 0.03;
/// Height of the cluster's lower edge above the bottom \[m\].
pub const CLUSTER_BOTTOM: f64 = 0.03;
/// Gas cell edge \[m\] (cubes of 5 mm).
pub const CELL_SIZE: f64 = 0.005;
