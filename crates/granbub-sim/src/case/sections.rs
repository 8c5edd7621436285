//! The tables of a case file (`[geometry]`, `[bulk]`, `[cluster]`, `[gas]`, ...), each field's
//! default the paper's section 2 setup.

use super::*;

pub(super) fn default_true() -> bool {
    true
}
pub(super) fn default_decided_after() -> f64 {
    0.5
}
pub(super) fn default_decided_hold() -> f64 {
    0.25
}

pub(super) fn default_drag() -> String {
    DRAG_LAWS[0].into()
}
pub(super) fn default_void_fraction() -> String {
    VOID_FRACTION_SCHEMES[0].into()
}
pub(super) fn default_inlet_frame() -> String {
    INLET_FRAMES[0].into()
}

/// Contact-law options of the DEM (docs/physics.md §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactSpec {
    /// Normal force: `liggghts` (F_n = k_n δ − γ_n v_n, attractive values kept, as LIGGGHTS
    /// `hertz tangential history`) or `clip_attractive` (F_n clipped at zero near separation).
    pub normal_force: String,
}

impl Default for ContactSpec {
    fn default() -> Self {
        ContactSpec {
            normal_force: NORMAL_FORCES[0].into(),
        }
    }
}

/// The Verlet neighbour list of a run's DEM (`granbub_dem::neighbour`; docs/performance.md,
/// "The neighbour skin"). The skin sets only the cost: the list holds every pair within
/// R_i + R_j + skin and is rebuilt before any particle has moved skin/2, so no contact is ever
/// missed whatever its value. A smaller skin means fewer candidate pairs per step and more
/// rebuilds. The bed preparation (settling a falling lattice) always uses the default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NeighbourSpec {
    /// Verlet skin \[m\].
    pub skin: f64,
}

impl Default for NeighbourSpec {
    fn default() -> Self {
        NeighbourSpec {
            skin: granbub_dem::neighbour::DEFAULT_SKIN,
        }
    }
}

impl NeighbourSpec {
    pub(super) fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// The box (axes: x = width, y = vertical, z = depth).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// Bed width W \[m\] (paper 0.2).
    pub width: f64,
    /// Bed depth T \[m\] (paper 0.01).
    pub depth: f64,
    /// Fill height H of the bulk bed \[m\] (paper 0.25).
    pub fill_height: f64,
    /// Box height above H (freeboard) \[m\]; H + freeboard must be whole gas cells.
    pub freeboard: f64,
}

/// The bulk phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BulkPhase {
    /// Mean diameter d_b \[m\] (paper 1.16e-3).
    pub diameter: f64,
    /// Density ρ_b \[kg/m³\] (paper 6000).
    pub density: f64,
    /// Size classes \[d/d_mean, mass fraction\] (paper: 60 % d, 20 % 0.9 d, 20 % 1.1 d by mass).
    pub size_classes: Vec<[f64; 2]>,
}

/// Cluster shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ClusterShape {
    /// Square cuboid W_c × W_c × T (paper section 2).
    Square,
}

/// The cluster: a cuboid of other particles inserted into the bulk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cluster {
    /// Shape of the cluster.
    pub shape: ClusterShape,
    /// Width W_c \[m\] (paper 0.03), centred in x.
    pub width: f64,
    /// Height of the cuboid's lower edge above the bottom \[m\] (paper 0.03).
    pub bottom_offset: f64,
    /// d* = d_c/d_b (or give `diameter`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d_star: Option<f64>,
    /// Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g) (or give `density`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drho_star: Option<f64>,
    /// Mean diameter d_c \[m\] (alternative to d_star).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diameter: Option<f64>,
    /// Density ρ_c \[kg/m³\] (alternative to drho_star).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<f64>,
    /// Size classes \[d/d_mean, mass fraction\] (paper: same as the bulk).
    pub size_classes: Vec<[f64; 2]>,
}

/// Contact material of all particles and walls (paper Table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Young's modulus E \[Pa\].
    pub youngs_modulus: f64,
    /// Poisson's ratio ν.
    pub poisson_ratio: f64,
    /// Coefficient of restitution e.
    pub restitution: f64,
    /// Coefficient of sliding friction μ.
    pub friction: f64,
}

/// Gas and gas grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GasSpec {
    /// Couple the gas (false: DEM only, drag zero; marked `"gas": false` in summary.json).
    pub enabled: bool,
    /// Superficial inlet velocity U \[m/s\] (paper 1.13).
    pub inlet_velocity: f64,
    /// ρ_g \[kg/m³\] (1.2).
    pub density: f64,
    /// ν \[m²/s\] (1.5e-5).
    pub viscosity: f64,
    /// g \[m/s²\] (9.81).
    pub gravity: f64,
    /// Gas cell edge \[m\] (5 mm cubes).
    pub cell_size: f64,
    /// Coupling interval: DEM steps per gas step.
    pub dem_steps_per_gas_step: u64,
    /// Gas-particle drag law: `koch_hill` (the paper's, Eq. 2.5's F_d), `di_felice`,
    /// `beetstra`, `gidaspow` or `wen_yu`.
    #[serde(default = "default_drag")]
    pub drag: String,
    /// Void-fraction scheme: `divided` (29 pieces per sphere, cfdemCoupling's default) or
    /// `centre` (each sphere's volume in the cell of its centre).
    #[serde(default = "default_void_fraction")]
    pub void_fraction: String,
    /// Frame of the inlet velocity: `box` (U fixed to the vibrating box) or `lab` (a static
    /// mesh with moving walls, cfdemCoupling's usual set-up: U − ẏ_box(t) in the box frame).
    #[serde(default = "default_inlet_frame")]
    pub inlet_frame: String,
}

/// Vertical vibration of the box y_box = A sin(2π f t).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VibrationSpec {
    /// A \[m\] (1e-3).
    pub amplitude: f64,
    /// f \[Hz\] (10).
    pub frequency: f64,
}

/// Time stepping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// dt as a fraction of the smallest Rayleigh time (or give `dt`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rayleigh_fraction: Option<f64>,
    /// Fixed DEM time step \[s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    /// Simulated time of the cluster run \[s\].
    pub end_time: f64,
    /// dt of the bulk bed's settling under gravity, as a fraction of the bulk's smallest Rayleigh
    /// time (absent: [`DEFAULT_SETTLE_RAYLEIGH_FRACTION`]). Only the packing at rest is kept from
    /// that stage, and the packing does not depend on it (docs/timestep.md, section 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settle_rayleigh_fraction: Option<f64>,
}

/// dt of a cluster run as a fraction of the smallest Rayleigh time, the built-in cases' value of
/// `time.rayleigh_fraction` (since 2026-12-24; 0.15 before). The largest step that keeps the
/// physics of the vibrated, aerated bed by the four-seed rule of docs/timestep.md, section 2: at
/// 0.2 T_R every seed's regime is that at 0.1 T_R and every mean lies within 0.64 seed deviations
/// of the 0.1 T_R mean (0.25 T_R: 1.11 on the droplet's sinking speed). It takes 0.75 of the
/// steps of 0.15 T_R. `crates/granbub-sim/tests/timestep_rule.rs` holds it to the shipped study.
pub const DEFAULT_RUN_RAYLEIGH_FRACTION: f64 = 0.2;

/// dt of the bulk bed's settling when `time.settle_rayleigh_fraction` is absent, as a fraction of
/// the bulk's smallest Rayleigh time.
pub const DEFAULT_SETTLE_RAYLEIGH_FRACTION: f64 = 0.15;

/// Output intervals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Interval of the particle and gas VTK frames \[s\] (0: none).
    pub vtk_interval: f64,
    /// Interval of the cluster metrics (cluster.csv) \[s\].
    pub metrics_interval: f64,
    /// Interval of the time-strip snapshots \[s\].
    pub strip_interval: f64,
    /// Interval of the checkpoints \[s\] of simulated time (0: only on SIGINT/SIGTERM); the
    /// newest two are kept in `checkpoints/`.
    #[serde(default = "default_checkpoint_interval")]
    pub checkpoint_interval: f64,
    /// Start of the gas-shift window \[s\] ([`crate::output::gas_shift_window`]); absent: 0.05 s
    /// ([`crate::output::GAS_WINDOW_START`]). Only a run too short to reach 0.05 s (a test)
    /// needs another.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gas_window_start: Option<f64>,
    /// End of the gas-shift window \[s\] ([`crate::output::gas_shift_window`]); absent: two
    /// vibration periods from its start, the same for every run whatever its end time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gas_window_end: Option<f64>,
}

pub(super) fn default_checkpoint_interval() -> f64 {
    0.1
}

/// Guards that stop a run with exit code 3 (a physical blow-up), keeping the last checkpoint.
/// NaN/inf in any particle or gas quantity and a particle outside the box always stop a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuardSpec {
    /// Largest overlap δ/r of any contact (the bed's own weight gives a few %).
    pub max_overlap: f64,
    /// Largest relative gas mass residual |in − out − d/dt ∫ε dV| / in of a gas step (the solver
    /// keeps it near 1e-12).
    pub max_gas_mass_error: f64,
}

impl Default for GuardSpec {
    fn default() -> Self {
        GuardSpec {
            max_overlap: 0.25,
            max_gas_mass_error: 1e-6,
        }
    }
}

/// When a run stops before `time.end_time`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopSpec {
    /// Stop when the cluster centroid is within `surface_distance` W_c of the bed surface.
    pub at_surface: bool,
    /// Distance to the bed surface that stops the run, in W_c.
    pub surface_distance: f64,
    /// Stop when the cluster's 5 % height quantile is within `bottom_distance` d_c of the bottom.
    pub at_bottom: bool,
    /// Distance to the bottom that stops the run, in d_c.
    pub bottom_distance: f64,
    /// No stop before this time \[s\].
    pub min_time: f64,
    /// Stop when the regime is decided beyond doubt: the classifier's verdict on the frames so
    /// far has been the same regime with high confidence for `decided_hold` seconds, after
    /// `decided_after` seconds (never for a stagnant cone, nor for a rising bubble with d* < 1 and
    /// Δρ* > 1, which may still disintegrate: `classifier::may_still_change`);
    /// `stop_reason = "decided"`.
    #[serde(default = "default_true")]
    pub when_decided: bool,
    /// Earliest time of a decided stop \[s\].
    #[serde(default = "default_decided_after")]
    pub decided_after: f64,
    /// How long the verdict must have held \[s\].
    #[serde(default = "default_decided_hold")]
    pub decided_hold: f64,
}

/// Inputs of the analytic model (kept apart from the simulation's U, docs/physics.md §1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// Re_b of the model (paper's maps: 88.75 = Re_mf,b).
    pub re_b: f64,
    /// Ar_b (3.402e5).
    pub ar_b: f64,
    /// ε (0.4).
    pub eps: f64,
}

pub(super) const PAPER_CLASSES: [[f64; 2]; 3] = paper::SIZE_CLASSES;
