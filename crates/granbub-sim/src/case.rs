//! Case files (TOML): everything a cluster run depends on, with the paper's section 2 setup as
//! the default of every field.
//!
//! A case file is merged over its `base` case (`paper` unless it says `base = "demo"`), so a
//! file may give only what it changes. Unknown keys are rejected with the nearest valid name,
//! values are type-checked against the schema and range-checked with the key path:
//! `cluster.d_star = -1: must be > 0`. `--set key=value` overrides any field the same way.
//!
//! Alternatives (giving one removes the other): `cluster.d_star` ↔ `cluster.diameter`,
//! `cluster.drho_star` ↔ `cluster.density`, `time.rayleigh_fraction` ↔ `time.dt`.

use granbub_dem::distribution::SizeDistribution;
use granbub_dem::material::Material;
use granbub_dem::timestep::{rayleigh_time, MAX_RAYLEIGH_FRACTION};
use granbub_model::{paper, BedProperties, ModelInputs, RegimeMap};
use serde::{Deserialize, Serialize};
use std::fmt;

/// A case error: names the key path (or the file) and says what is allowed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CaseError(pub String);

impl fmt::Display for CaseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for CaseError {}

fn bad(key: &str, value: impl fmt::Display, rule: &str) -> CaseError {
    CaseError(format!("{key} = {}: {rule}", echo(&value.to_string())))
}

/// A value as echoed in an error: a number with more than 17 digits (1e308 written out) in
/// exponent form, a long text cut to its first 80 characters.
fn echo(v: &str) -> String {
    match v.parse::<f64>() {
        Ok(x) if v.len() > 17 => return format!("{x:e}"),
        _ => {}
    }
    let n = v.chars().count();
    if n > 100 {
        let head: String = v.chars().take(80).collect();
        format!("{head}... ({n} characters)")
    } else {
        v.to_string()
    }
}

/// "line L, column C: " of a byte offset into `text`.
fn at_line(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    let Some(r) = span else {
        return String::new();
    };
    let before = &text[..r.start.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("line {line}, column {col}: ")
}

/// The deserialisation error of a merged case table, if any.
fn deserialize_error(table: &toml::Table) -> Option<String> {
    toml::Value::Table(table.clone())
        .try_into::<Case>()
        .err()
        .map(|e| one_line(&e))
}

/// Finds the value that a deserialisation error (`invalid value: integer -1, expected u64`,
/// `unknown variant`) is about: the first one whose replacement by the schema's value changes
/// the error. Returns `key = value: error`.
fn locate_error(table: &toml::Table, msg: &str) -> String {
    let sch = schema();
    let mut leaves: Vec<(Vec<String>, toml::Value)> = Vec::new();
    for (k, v) in table {
        match v {
            toml::Value::Table(t) => {
                for (k2, v2) in t {
                    leaves.push((vec![k.clone(), k2.clone()], v2.clone()));
                }
            }
            v => leaves.push((vec![k.clone()], v.clone())),
        }
    }
    for (path, v) in leaves {
        let def = match path.as_slice() {
            [a] => sch.get(a),
            [a, b] => sch.get(a).and_then(|t| t.get(b)),
            _ => None,
        };
        let Some(def) = def else { continue };
        let mut trial = table.clone();
        match path.as_slice() {
            [a] => {
                trial.insert(a.clone(), def.clone());
            }
            [a, b] => {
                if let Some(toml::Value::Table(t)) = trial.get_mut(a) {
                    t.insert(b.clone(), def.clone());
                }
            }
            _ => {}
        }
        if deserialize_error(&trial).as_deref() != Some(msg) {
            return format!("{} = {}: {msg}", path.join("."), echo(&v.to_string()));
        }
    }
    msg.to_string()
}

/// The built-in cases.
pub const BUILTIN: [&str; 2] = ["paper", "demo"];

/// A complete case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Case name (used in outputs).
    pub name: String,
    /// The built-in case this one was merged over (`paper` or `demo`).
    pub base: String,
    /// Seed of the bed lattice, the sizes and the cluster insertion.
    pub seed: u64,
    /// Box size and fill height (`[geometry]`).
    pub geometry: Geometry,
    /// The bulk particles (`[bulk]`).
    pub bulk: BulkPhase,
    /// The cluster (`[cluster]`).
    pub cluster: Cluster,
    /// Contact material of all particles and walls (`[material]`).
    pub material: MaterialSpec,
    /// The gas and its coupling (`[gas]`).
    pub gas: GasSpec,
    /// Vibration of the box (`[vibration]`).
    pub vibration: VibrationSpec,
    /// Time step and end time (`[time]`).
    pub time: TimeSpec,
    /// Output intervals (`[output]`).
    pub output: OutputSpec,
    /// Stop rules (`[stop]`).
    pub stop: StopSpec,
    /// Inputs of the analytic model (`[model]`).
    pub model: ModelSpec,
    /// Blow-up guards of a run (absent in older case files: the defaults).
    #[serde(default)]
    pub guard: GuardSpec,
    /// Contact-law options (absent in older case files: the defaults).
    #[serde(default)]
    pub contact: ContactSpec,
    /// Neighbour-list settings of the run (absent in older case files, and not written while
    /// they are the defaults: the defaults).
    #[serde(default, skip_serializing_if = "NeighbourSpec::is_default")]
    pub neighbour: NeighbourSpec,
}

/// Allowed values of `gas.drag` (cfdemCoupling's drag models; the paper uses Koch-Hill).
pub const DRAG_LAWS: [&str; 5] = ["koch_hill", "di_felice", "beetstra", "gidaspow", "wen_yu"];
/// Allowed values of `gas.void_fraction`.
pub const VOID_FRACTION_SCHEMES: [&str; 2] = ["divided", "centre"];
/// Allowed values of `gas.inlet_frame`.
pub const INLET_FRAMES: [&str; 2] = ["box", "lab"];
/// Allowed values of `contact.normal_force`.
pub const NORMAL_FORCES: [&str; 2] = ["liggghts", "clip_attractive"];

fn default_true() -> bool {
    true
}
fn default_decided_after() -> f64 {
    0.5
}
fn default_decided_hold() -> f64 {
    0.25
}

fn default_drag() -> String {
    DRAG_LAWS[0].into()
}
fn default_void_fraction() -> String {
    VOID_FRACTION_SCHEMES[0].into()
}
fn default_inlet_frame() -> String {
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
    fn is_default(&self) -> bool {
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
    /// End of the gas-shift window \[s\] ([`crate::output::gas_shift_window`]); absent: the
    /// first quarter of the run (at least 0.1 s). A gas-shift run (Figs. 2d, 3a) sets it to its
    /// end time, so it need not run four times longer than its window.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gas_window_end: Option<f64>,
}

fn default_checkpoint_interval() -> f64 {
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

const PAPER_CLASSES: [[f64; 2]; 3] = paper::SIZE_CLASSES;

impl Case {
    /// The paper's section 2 setup; cluster of Fig. 1b (d_c = 1.45 mm, ρ_c = 3000 kg/m³).
    pub fn paper() -> Self {
        let inputs = ModelInputs::paper();
        Case {
            name: "paper".into(),
            base: "paper".into(),
            seed: 1,
            geometry: Geometry {
                width: paper::WIDTH,
                depth: paper::DEPTH,
                fill_height: paper::FILL_HEIGHT,
                freeboard: 0.05,
            },
            bulk: BulkPhase {
                diameter: paper::D_B,
                density: paper::RHO_B,
                size_classes: PAPER_CLASSES.to_vec(),
            },
            cluster: Cluster {
                shape: ClusterShape::Square,
                width: paper::CLUSTER_WIDTH,
                bottom_offset: paper::CLUSTER_BOTTOM,
                d_star: None,
                drho_star: None,
                diameter: Some(1.45e-3),
                density: Some(3000.0),
                size_classes: PAPER_CLASSES.to_vec(),
            },
            material: MaterialSpec {
                youngs_modulus: paper::YOUNGS_MODULUS,
                poisson_ratio: paper::POISSON_RATIO,
                restitution: paper::RESTITUTION,
                friction: paper::FRICTION,
            },
            gas: GasSpec {
                enabled: true,
                inlet_velocity: paper::INLET_VELOCITY,
                density: paper::RHO_G,
                viscosity: paper::NU,
                gravity: paper::G,
                cell_size: paper::CELL_SIZE,
                dem_steps_per_gas_step: 30,
                drag: default_drag(),
                void_fraction: default_void_fraction(),
                inlet_frame: default_inlet_frame(),
            },
            vibration: VibrationSpec {
                amplitude: paper::AMPLITUDE,
                frequency: paper::FREQUENCY,
            },
            time: TimeSpec {
                rayleigh_fraction: Some(0.15),
                dt: None,
                end_time: 8.0,
                settle_rayleigh_fraction: None,
            },
            output: OutputSpec {
                vtk_interval: 0.1,
                metrics_interval: 0.01,
                strip_interval: 0.5,
                checkpoint_interval: 0.25,
                gas_window_end: None,
            },
            stop: StopSpec {
                at_surface: true,
                surface_distance: 0.5,
                at_bottom: true,
                bottom_distance: 2.0,
                min_time: 0.2,
                when_decided: true,
                decided_after: default_decided_after(),
                decided_hold: default_decided_hold(),
            },
            model: ModelSpec {
                re_b: inputs.re_b(),
                ar_b: inputs.ar_b(),
                eps: inputs.eps(),
            },
            guard: GuardSpec::default(),
            contact: ContactSpec::default(),
            neighbour: NeighbourSpec::default(),
        }
    }

    /// The demo: a reduced bed (W = 60 mm, H = 60 mm, T = 10 mm as the paper, freeboard 15 mm;
    /// W_c = 20 mm so W* = 0.33, lower edge 10 mm above the bottom) with the Fig. 5a rising
    /// bubble (d* = 1.75, Δρ* = 0.5); about 2.6e4 particles, a rise of ~30 mm.
    pub fn demo() -> Self {
        let mut c = Case::paper();
        c.name = "demo".into();
        c.base = "demo".into();
        c.geometry.width = 0.06;
        c.geometry.fill_height = 0.06;
        c.geometry.freeboard = 0.015;
        c.cluster.width = 0.02;
        c.cluster.bottom_offset = 0.01;
        c.cluster.diameter = None;
        c.cluster.density = None;
        c.cluster.d_star = Some(1.75);
        c.cluster.drho_star = Some(0.5);
        c.time.end_time = 1.5;
        c.output.vtk_interval = 0.1;
        c.output.strip_interval = 0.1;
        c.output.checkpoint_interval = 0.1;
        c.stop.min_time = 0.1;
        c
    }

    /// A built-in case by name.
    pub fn builtin(name: &str) -> Result<Self, CaseError> {
        match name {
            "paper" => Ok(Self::paper()),
            "demo" => Ok(Self::demo()),
            other => Err(CaseError(format!(
                "unknown case `{other}`{}: built-in cases are {}",
                suggest(other, &BUILTIN),
                BUILTIN.join(", ")
            ))),
        }
    }

    /// Parses a case file (merged over its base), applies `--set` overrides, validates.
    pub fn from_toml_str(text: &str, sets: &[String]) -> Result<Self, CaseError> {
        let user: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            CaseError(format!(
                "case file: {}{}",
                at_line(text, e.span()),
                one_line(&e)
            ))
        })?;
        check_keys(&user, &schema(), "")?;
        let base = match user.get("base") {
            Some(toml::Value::String(b)) => b.clone(),
            _ => "paper".into(),
        };
        let mut table =
            to_table(&Self::builtin(&base).map_err(|e| CaseError(format!("base: {e}")))?);
        merge(&mut table, user, "");
        Self::from_table(table, sets)
    }

    /// The case in the file at `path` (a run folder's or a sweep point's `case.toml`), if it
    /// reads, parses and validates.
    pub fn read_file(path: &std::path::Path) -> Option<Self> {
        let text = std::fs::read_to_string(path).ok()?;
        Self::from_toml_str(&text, &[]).ok()
    }

    /// A built-in case with `--set` overrides, validated.
    pub fn builtin_with(name: &str, sets: &[String]) -> Result<Self, CaseError> {
        Self::from_table(to_table(&Self::builtin(name)?), sets)
    }

    fn from_table(mut table: toml::Table, sets: &[String]) -> Result<Self, CaseError> {
        for s in sets {
            apply_set(&mut table, s)?;
        }
        let case: Case = match toml::Value::Table(table.clone()).try_into() {
            Ok(c) => c,
            Err(e) => return Err(CaseError(locate_error(&table, &one_line(&e)))),
        };
        case.validate()?;
        Ok(case)
    }

    /// The fully resolved case as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a case always serialises")
    }

    /// Checks every value's range; errors name the key path, the value and the allowed range.
    pub fn validate(&self) -> Result<(), CaseError> {
        let pos = |k: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(k, v, "must be > 0"))
            }
        };
        let g = &self.geometry;
        pos("geometry.width", g.width)?;
        pos("geometry.depth", g.depth)?;
        pos("geometry.fill_height", g.fill_height)?;
        pos("geometry.freeboard", g.freeboard)?;
        pos("bulk.diameter", self.bulk.diameter)?;
        pos("bulk.density", self.bulk.density)?;
        classes("bulk.size_classes", &self.bulk.size_classes)?;
        classes("cluster.size_classes", &self.cluster.size_classes)?;
        let c = &self.cluster;
        pos("cluster.width", c.width)?;
        if !(c.bottom_offset.is_finite() && c.bottom_offset >= 0.0) {
            return Err(bad(
                "cluster.bottom_offset",
                c.bottom_offset,
                "must be >= 0",
            ));
        }
        match (c.d_star, c.diameter) {
            (Some(d), None) => pos("cluster.d_star", d)?,
            (None, Some(d)) => pos("cluster.diameter", d)?,
            (Some(_), Some(_)) => {
                return Err(CaseError(
                    "cluster.d_star and cluster.diameter: give one, not both".into(),
                ))
            }
            (None, None) => {
                return Err(CaseError(
                    "cluster.d_star (or cluster.diameter): missing".into(),
                ))
            }
        }
        match (c.drho_star, c.density) {
            (Some(d), None) => pos("cluster.drho_star", d)?,
            (None, Some(d)) => {
                if !(d.is_finite() && d > self.gas.density) {
                    return Err(bad("cluster.density", d, "must be > gas.density"));
                }
            }
            (Some(_), Some(_)) => {
                return Err(CaseError(
                    "cluster.drho_star and cluster.density: give one, not both".into(),
                ))
            }
            (None, None) => {
                return Err(CaseError(
                    "cluster.drho_star (or cluster.density): missing".into(),
                ))
            }
        }
        if c.width >= g.width {
            return Err(bad("cluster.width", c.width, "must be < geometry.width"));
        }
        if c.bottom_offset + c.width >= g.fill_height {
            return Err(bad(
                "cluster.bottom_offset",
                c.bottom_offset,
                "cluster.bottom_offset + cluster.width must be < geometry.fill_height",
            ));
        }
        let m = &self.material;
        pos("material.youngs_modulus", m.youngs_modulus)?;
        if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
            return Err(bad(
                "material.poisson_ratio",
                m.poisson_ratio,
                "must be in (-1, 0.5)",
            ));
        }
        if !(m.restitution > 0.0 && m.restitution <= 1.0) {
            return Err(bad(
                "material.restitution",
                m.restitution,
                "must be in (0, 1]",
            ));
        }
        if !(m.friction.is_finite() && m.friction >= 0.0) {
            return Err(bad("material.friction", m.friction, "must be >= 0"));
        }
        let gs = &self.gas;
        if !(gs.inlet_velocity.is_finite() && gs.inlet_velocity >= 0.0) {
            return Err(bad(
                "gas.inlet_velocity",
                gs.inlet_velocity,
                "must be >= 0 m/s",
            ));
        }
        one_of("gas.drag", &gs.drag, &DRAG_LAWS)?;
        one_of(
            "gas.void_fraction",
            &gs.void_fraction,
            &VOID_FRACTION_SCHEMES,
        )?;
        one_of("gas.inlet_frame", &gs.inlet_frame, &INLET_FRAMES)?;
        one_of(
            "contact.normal_force",
            &self.contact.normal_force,
            &NORMAL_FORCES,
        )?;
        pos("gas.density", gs.density)?;
        pos("gas.viscosity", gs.viscosity)?;
        pos("gas.gravity", gs.gravity)?;
        pos("gas.cell_size", gs.cell_size)?;
        if gs.dem_steps_per_gas_step == 0 {
            return Err(bad("gas.dem_steps_per_gas_step", 0, "must be >= 1"));
        }
        if gs.density >= self.bulk.density {
            return Err(bad("gas.density", gs.density, "must be < bulk.density"));
        }
        if gs.enabled {
            let h = gs.cell_size;
            for (k, ext) in [
                ("geometry.width", g.width),
                ("geometry.depth", g.depth),
                (
                    "geometry.fill_height + geometry.freeboard",
                    g.fill_height + g.freeboard,
                ),
            ] {
                let r = ext / h;
                if (r - r.round()).abs() > 1e-6 || r.round() < 2.0 {
                    return Err(bad(
                        k,
                        ext,
                        &format!("must be a whole number >= 2 of gas cells (gas.cell_size = {h})"),
                    ));
                }
            }
        }
        let v = &self.vibration;
        if !(v.amplitude.is_finite() && v.amplitude >= 0.0) {
            return Err(bad("vibration.amplitude", v.amplitude, "must be >= 0 m"));
        }
        if !(v.frequency.is_finite() && v.frequency >= 0.0) {
            return Err(bad("vibration.frequency", v.frequency, "must be >= 0 Hz"));
        }
        let t = &self.time;
        match (t.rayleigh_fraction, t.dt) {
            (Some(f), None) => {
                if !(f > 0.0 && f <= MAX_RAYLEIGH_FRACTION) {
                    return Err(bad(
                        "time.rayleigh_fraction",
                        f,
                        &format!("must be in (0, {MAX_RAYLEIGH_FRACTION}] (default 0.15)"),
                    ));
                }
            }
            (None, Some(dt)) => {
                pos("time.dt", dt)?;
                let tr = self.smallest_rayleigh_time();
                if dt > MAX_RAYLEIGH_FRACTION * tr {
                    return Err(bad(
                        "time.dt",
                        dt,
                        &format!(
                            "must be <= 0.3 T_R = {:.4e} s (smallest Rayleigh time {tr:.4e} s)",
                            MAX_RAYLEIGH_FRACTION * tr
                        ),
                    ));
                }
            }
            (Some(_), Some(_)) => {
                return Err(CaseError(
                    "time.rayleigh_fraction and time.dt: give one, not both".into(),
                ))
            }
            (None, None) => {
                return Err(CaseError(
                    "time.rayleigh_fraction (or time.dt): missing".into(),
                ))
            }
        }
        pos("time.end_time", t.end_time)?;
        if let Some(f) = t.settle_rayleigh_fraction {
            if !(f > 0.0 && f <= MAX_RAYLEIGH_FRACTION) {
                return Err(bad(
                    "time.settle_rayleigh_fraction",
                    f,
                    &format!(
                        "must be in (0, {MAX_RAYLEIGH_FRACTION}] (default {DEFAULT_SETTLE_RAYLEIGH_FRACTION})"
                    ),
                ));
            }
        }
        let o = &self.output;
        if !(o.vtk_interval.is_finite() && o.vtk_interval >= 0.0) {
            return Err(bad(
                "output.vtk_interval",
                o.vtk_interval,
                "must be >= 0 s (0: no VTK)",
            ));
        }
        pos("output.metrics_interval", o.metrics_interval)?;
        pos("output.strip_interval", o.strip_interval)?;
        if !(o.checkpoint_interval.is_finite() && o.checkpoint_interval >= 0.0) {
            return Err(bad(
                "output.checkpoint_interval",
                o.checkpoint_interval,
                "must be >= 0 s (0: checkpoints only on SIGINT/SIGTERM)",
            ));
        }
        if let Some(e) = o.gas_window_end {
            let (t0, _) = crate::output::first_part(t.end_time);
            if !(e.is_finite() && e > t0) {
                return Err(bad(
                    "output.gas_window_end",
                    e,
                    &format!("must be > the window's start, {t0} s (remove the key for the first quarter of the run)"),
                ));
            }
        }
        let gu = &self.guard;
        if !(gu.max_overlap > 0.0 && gu.max_overlap <= 1.0) {
            return Err(bad(
                "guard.max_overlap",
                gu.max_overlap,
                "must be in (0, 1] (a fraction of the radius; default 0.25)",
            ));
        }
        if !(gu.max_gas_mass_error.is_finite() && gu.max_gas_mass_error > 0.0) {
            return Err(bad(
                "guard.max_gas_mass_error",
                gu.max_gas_mass_error,
                "must be > 0 (default 1e-6)",
            ));
        }
        let skin = self.neighbour.skin;
        if !(skin.is_finite() && skin > 0.0 && skin <= self.bulk.diameter) {
            return Err(bad(
                "neighbour.skin",
                skin,
                &format!(
                    "must be in (0, bulk.diameter = {} m] (default {} m)",
                    self.bulk.diameter,
                    granbub_dem::neighbour::DEFAULT_SKIN
                ),
            ));
        }
        let s = &self.stop;
        pos("stop.surface_distance", s.surface_distance)?;
        pos("stop.bottom_distance", s.bottom_distance)?;
        if !(s.min_time.is_finite() && s.min_time >= 0.0) {
            return Err(bad("stop.min_time", s.min_time, "must be >= 0 s"));
        }
        if !(s.decided_after.is_finite() && s.decided_after >= 0.0) {
            return Err(bad("stop.decided_after", s.decided_after, "must be >= 0 s"));
        }
        if !(s.decided_hold.is_finite() && s.decided_hold >= 0.0) {
            return Err(bad(
                "stop.decided_hold",
                s.decided_hold,
                "must be >= 0 s (how long the verdict must have held)",
            ));
        }
        pos("model.re_b", self.model.re_b)?;
        pos("model.ar_b", self.model.ar_b)?;
        if !(self.model.eps > 0.0 && self.model.eps < 1.0) {
            return Err(bad("model.eps", self.model.eps, "must be in (0, 1)"));
        }
        self.model_inputs()
            .map_err(|e| CaseError(format!("model: {e}")))?;
        self.validate_size()?;
        self.validate_physics()?;
        Ok(())
    }

    /// Bounds that a run would otherwise meet only as a blow-up after the whole preparation:
    /// the vibration resolved by the time step (a period of at least 20 dt, and the box moving at
    /// most 10 % of the smaller mean particle radius per step at its peak speed A·2πf), and the
    /// gas within the Courant limit of its explicit convection (U/ε · N dt / h ≤ 1, the
    /// solver's `cfl_max`; `granbub_cfd::solver`).
    fn validate_physics(&self) -> Result<(), CaseError> {
        let dt = self.dt();
        let v = &self.vibration;
        if v.amplitude > 0.0 && v.frequency > 0.0 {
            let f_max = 1.0 / (20.0 * dt);
            if v.frequency > f_max {
                return Err(bad(
                    "vibration.frequency",
                    v.frequency,
                    &format!("a period is fewer than 20 time steps of dt = {dt:.4e} s: at most {f_max:.4e} Hz"),
                ));
            }
            let r = 0.5 * self.bulk.diameter.min(self.cluster_diameter());
            let speed = v.amplitude * 2.0 * std::f64::consts::PI * v.frequency;
            if speed * dt > 0.1 * r {
                return Err(bad(
                    "vibration.frequency",
                    v.frequency,
                    &format!(
                        "with vibration.amplitude = {} m the box moves at up to A·2πf = {speed:.4e} m/s, more than 10 % of the particle radius {r:.3e} m per time step of {dt:.4e} s: lower the frequency or the amplitude (Γ = Aω²/g = {:.4e})",
                        v.amplitude,
                        speed * 2.0 * std::f64::consts::PI * v.frequency / self.gas.gravity
                    ),
                ));
            }
        }
        let gs = &self.gas;
        if gs.enabled && gs.inlet_velocity > 0.0 {
            let dt_gas = dt * gs.dem_steps_per_gas_step as f64;
            let eps = self.model.eps;
            let courant = gs.inlet_velocity / eps * dt_gas / gs.cell_size;
            if courant.is_nan() || courant > 1.0 {
                return Err(bad(
                    "gas.inlet_velocity",
                    gs.inlet_velocity,
                    &format!(
                        "the gas in the bed (U/ε, ε = {eps}) crosses {courant:.3} cells of gas.cell_size = {} m per gas step of {dt_gas:.4e} s (gas.dem_steps_per_gas_step × dt): the Courant number must be <= 1, so U <= {:.4} m/s here (or lower gas.dem_steps_per_gas_step)",
                        gs.cell_size,
                        eps * gs.cell_size / dt_gas
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Upper bounds that keep every derived count representable (found by the mutated-input test:
    /// e.g. `cluster.drho_star = 1e308` made the cluster density infinite).
    fn validate_size(&self) -> Result<(), CaseError> {
        let c = &self.cluster;
        if let Some(d) = c.d_star {
            if d > 100.0 {
                return Err(bad("cluster.d_star", d, "must be in (0, 100]"));
            }
        }
        if let Some(d) = c.drho_star {
            if d > 100.0 {
                return Err(bad("cluster.drho_star", d, "must be in (0, 100]"));
            }
        }
        let (dc, rc) = (self.cluster_diameter(), self.cluster_density());
        if !(dc.is_finite() && dc > 0.0 && rc.is_finite() && rc > 0.0) {
            return Err(CaseError(format!(
                "cluster: diameter {dc} m and density {rc} kg/m3 must be finite and > 0"
            )));
        }
        let g = &self.geometry;
        let vb = self.bulk_distribution().mean_volume();
        let vc = self.cluster_distribution().mean_volume();
        let n = crate::prepare::BED_SOLID_FRACTION
            * (g.width * g.depth * g.fill_height / vb
                + c.width * c.width * g.depth / vc.max(f64::MIN_POSITIVE));
        if !(n.is_finite() && n <= 1e8) {
            return Err(CaseError(format!(
                "geometry: the bed would hold {n:.3e} particles (at most 1e8): reduce geometry.width, geometry.depth or geometry.fill_height, or raise bulk.diameter"
            )));
        }
        let h = self.gas.cell_size;
        let cells = g.width / h * (g.fill_height + g.freeboard) / h * g.depth / h;
        if !(cells.is_finite() && cells <= 1e9) {
            return Err(bad(
                "gas.cell_size",
                h,
                "gives more than 1e9 gas cells: raise it",
            ));
        }
        let dt = self.dt();
        let tr = self.smallest_rayleigh_time();
        if let (Some(f), false) = (self.time.rayleigh_fraction, dt.is_finite() && dt > 0.0) {
            if tr.is_finite() && tr > 0.0 {
                return Err(bad(
                    "time.rayleigh_fraction",
                    f,
                    &format!("gives the time step dt = {dt:e} s (this fraction of the smallest Rayleigh time {tr:.4e} s), which is not usable: raise it (default 0.15)"),
                ));
            }
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(CaseError(format!(
                "time step dt = {dt:e} s is not usable: it follows from the smallest Rayleigh time, so check material.youngs_modulus, bulk.density and bulk.diameter"
            )));
        }
        for (what, v) in [("d* = d_c/d_b", self.d_star()), ("Δρ*", self.drho_star())] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CaseError(format!(
                    "cluster: {what} = {v:e} is not usable: check cluster.diameter/cluster.density against bulk.diameter/bulk.density"
                )));
            }
        }
        let steps = self.time.end_time / dt;
        if !(steps.is_finite() && steps <= 1e12) {
            return Err(bad(
                "time.end_time",
                self.time.end_time,
                "needs more than 1e12 time steps: shorten it",
            ));
        }
        Ok(())
    }

    /// d_c \[m\].
    pub fn cluster_diameter(&self) -> f64 {
        self.cluster
            .diameter
            .unwrap_or_else(|| self.cluster.d_star.unwrap_or(1.0) * self.bulk.diameter)
    }
    /// ρ_c \[kg/m³\] = ρ_g + Δρ* (ρ_b − ρ_g).
    pub fn cluster_density(&self) -> f64 {
        let rg = self.gas.density;
        self.cluster.density.unwrap_or_else(|| {
            rg + self.cluster.drho_star.unwrap_or(1.0) * (self.bulk.density - rg)
        })
    }
    /// d* = d_c / d_b.
    pub fn d_star(&self) -> f64 {
        self.cluster_diameter() / self.bulk.diameter
    }
    /// Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g).
    pub fn drho_star(&self) -> f64 {
        let rg = self.gas.density;
        (self.cluster_density() - rg) / (self.bulk.density - rg)
    }
    /// W* = W_c / W.
    pub fn w_star(&self) -> f64 {
        self.cluster.width / self.geometry.width
    }
    /// Bulk size distribution (absolute diameters).
    pub fn bulk_distribution(&self) -> SizeDistribution {
        distribution(self.bulk.diameter, &self.bulk.size_classes)
    }
    /// Cluster size distribution (absolute diameters).
    pub fn cluster_distribution(&self) -> SizeDistribution {
        distribution(self.cluster_diameter(), &self.cluster.size_classes)
    }
    /// Contact material with density ρ.
    pub fn material(&self, density: f64) -> Material {
        Material {
            youngs_modulus: self.material.youngs_modulus,
            poisson_ratio: self.material.poisson_ratio,
            restitution: self.material.restitution,
            friction: self.material.friction,
            density,
        }
    }
    /// Smallest Rayleigh time over both phases' smallest particles (docs/physics.md §3).
    pub fn smallest_rayleigh_time(&self) -> f64 {
        let tb = rayleigh_time(
            0.5 * self.bulk_distribution().min_diameter(),
            &self.material(self.bulk.density),
        );
        let tc = rayleigh_time(
            0.5 * self.cluster_distribution().min_diameter(),
            &self.material(self.cluster_density()),
        );
        tb.min(tc)
    }
    /// dt of the bulk bed's settling as a fraction of the bulk's smallest Rayleigh time.
    pub fn settle_rayleigh_fraction(&self) -> f64 {
        self.time
            .settle_rayleigh_fraction
            .unwrap_or(DEFAULT_SETTLE_RAYLEIGH_FRACTION)
    }
    /// The value at the dotted key `path` (`time.rayleigh_fraction`, `seed`) of this case, as
    /// TOML writes it (a string without its quotes); the error, as for `--set`, names the first
    /// unknown part with the nearest valid name, or says the path ends at a table.
    pub fn value_text(&self, path: &str) -> Result<String, CaseError> {
        let table = to_table(self);
        let v = walk_schema(&table, path).map_err(|e| case_key_error(path, e))?;
        Ok(match v {
            toml::Value::String(s) => s.clone(),
            other => other.to_string(),
        })
    }
    /// The DEM time step \[s\].
    pub fn dt(&self) -> f64 {
        match (self.time.dt, self.time.rayleigh_fraction) {
            (Some(dt), _) => dt,
            (None, Some(f)) => f * self.smallest_rayleigh_time(),
            (None, None) => 0.15 * self.smallest_rayleigh_time(),
        }
    }
    /// The analytic model's inputs.
    pub fn model_inputs(&self) -> Result<ModelInputs, granbub_model::ModelError> {
        ModelInputs::new(self.model.re_b, self.model.ar_b, self.model.eps)
    }
    /// The bulk as the model's dimensional bed.
    pub fn bed_properties(&self) -> BedProperties {
        BedProperties {
            d_b: self.bulk.diameter,
            rho_b: self.bulk.density,
            rho_g: self.gas.density,
            nu: self.gas.viscosity,
            g: self.gas.gravity,
        }
    }
    /// The drag law of `gas.drag` (validated).
    pub fn drag_model(&self) -> granbub_cfd::drag::DragModel {
        use granbub_cfd::drag::DragModel as D;
        match self.gas.drag.as_str() {
            "di_felice" => D::DiFelice,
            "beetstra" => D::Beetstra,
            "gidaspow" => D::Gidaspow,
            "wen_yu" => D::WenYu,
            _ => D::KochHill,
        }
    }

    /// The void-fraction scheme of `gas.void_fraction` (validated).
    pub fn void_fraction_scheme(&self) -> granbub_cfd::void_fraction::VoidFractionScheme {
        use granbub_cfd::void_fraction::VoidFractionScheme as V;
        match self.gas.void_fraction.as_str() {
            "centre" => V::Centre,
            _ => V::Divided,
        }
    }

    /// Whether the inlet is fixed in the lab (`gas.inlet_frame = "lab"`).
    pub fn inlet_in_lab_frame(&self) -> bool {
        self.gas.inlet_frame == "lab"
    }

    /// The normal-force mode of `contact.normal_force` (validated).
    pub fn normal_force_mode(&self) -> granbub_dem::contact::NormalForceMode {
        use granbub_dem::contact::NormalForceMode as N;
        match self.contact.normal_force.as_str() {
            "clip_attractive" => N::ClipAttractive,
            _ => N::Unclipped,
        }
    }

    /// Homogeneous U_mf of the bulk (mean diameter d_b, density ρ_b) at void fraction `eps`
    /// under the case's drag law ([`granbub_cfd::drag::homogeneous_u_mf`]) \[m/s\].
    pub fn u_mf_drag(&self, eps: f64) -> f64 {
        granbub_cfd::drag::homogeneous_u_mf(
            self.drag_model().law(),
            self.bulk.diameter,
            eps,
            self.bulk.density,
            granbub_cfd::Gas {
                density: self.gas.density,
                viscosity: self.gas.viscosity,
            },
            self.gas.gravity,
        )
    }

    /// Derived numbers shown by `granbub check`.
    pub fn derived(&self) -> Derived {
        let g = &self.geometry;
        let bd = self.bulk_distribution();
        let cd = self.cluster_distribution();
        let phi = crate::prepare::BED_SOLID_FRACTION;
        let vc = self.cluster.width * self.cluster.width * g.depth;
        let bulk_total = (phi * g.width * g.depth * g.fill_height / bd.mean_volume()).round();
        let removed = (phi * vc / bd.mean_volume()).round();
        let cluster = (phi * vc / cd.mean_volume()).round() as usize;
        let bulk = (bulk_total - removed).max(0.0) as usize;
        let particles = bulk + cluster;
        let tr = self.smallest_rayleigh_time();
        let dt = self.dt();
        let bed = self.bed_properties();
        let u_mf = bed.u_mf(self.model.eps);
        let u_mf_drag = self.u_mf_drag(self.model.eps);
        let h = self.gas.cell_size;
        let cells = [g.width / h, (g.fill_height + g.freeboard) / h, g.depth / h]
            .map(|r| r.round() as usize);
        let steps = (self.time.end_time / dt).ceil();
        let particle_steps = particles as f64 * steps;
        let inputs = self.model_inputs().unwrap_or_default();
        let model = RegimeMap::new(inputs, self.w_star().min(0.999), None)
            .ok()
            .and_then(|m| m.classify(self.d_star(), self.drho_star()).ok())
            .map(|r| r.name().to_string());
        let u_c_model = inputs
            .gas_shift(self.d_star(), self.w_star())
            .ok()
            .map(|g| g.u_c_star);
        Derived {
            particles,
            particles_bulk: bulk,
            particles_cluster: cluster,
            rayleigh_time: tr,
            dt,
            dt_over_rayleigh: dt / tr,
            u_mf_b: u_mf,
            u_over_umf: self.gas.inlet_velocity / u_mf,
            u_mf_b_drag: u_mf_drag,
            u_over_umf_drag: self.gas.inlet_velocity / u_mf_drag,
            drag: self.gas.drag.clone(),
            re_b_sim: bed.reynolds(self.gas.inlet_velocity),
            re_b_model: self.model.re_b,
            ar_b_sim: bed.archimedes(),
            ar_b_model: self.model.ar_b,
            w_star: self.w_star(),
            d_star: self.d_star(),
            drho_star: self.drho_star(),
            d_c: self.cluster_diameter(),
            rho_c: self.cluster_density(),
            d_c_over_w_c: self.cluster_diameter() / self.cluster.width,
            gamma: self.vibration.amplitude
                * (2.0 * std::f64::consts::PI * self.vibration.frequency).powi(2)
                / self.gas.gravity,
            cells: cells[0] * cells[1] * cells[2],
            cells_xyz: cells,
            steps: steps as u64,
            particle_steps,
            estimated_wall_seconds: particle_steps / BENCHMARK_PARTICLE_STEPS_PER_SECOND,
            u_c_star_model: u_c_model,
            analytic_regime: model,
            validity_warning: granbub_model::validity_warning(self.d_star()).map(|w| w.to_string()),
        }
    }
}

/// Measured DEM throughput on 2 cores (`granbub bench dem`), used for wall-time estimates.
pub const BENCHMARK_PARTICLE_STEPS_PER_SECOND: f64 = 1.0e7;

/// Numbers derived from a case without running it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Derived {
    /// Particles of the run (bulk and cluster).
    pub particles: usize,
    /// Bulk particles (after the cuboid is cut out).
    pub particles_bulk: usize,
    /// Cluster particles.
    pub particles_cluster: usize,
    /// Smallest Rayleigh time T_R \[s\].
    pub rayleigh_time: f64,
    /// DEM time step \[s\].
    pub dt: f64,
    /// dt / T_R.
    pub dt_over_rayleigh: f64,
    /// Ergun U_mf,b at the model's ε \[m/s\].
    pub u_mf_b: f64,
    /// U / (Ergun U_mf,b).
    pub u_over_umf: f64,
    /// Homogeneous U_mf,b under the case's drag law at the model's ε \[m/s\].
    pub u_mf_b_drag: f64,
    /// U / (U_mf,b under the case's drag law).
    pub u_over_umf_drag: f64,
    /// The case's drag law (`gas.drag`).
    pub drag: String,
    /// Re_b = U d_b/ν of the simulation's U.
    pub re_b_sim: f64,
    /// Re_b of the model inputs.
    pub re_b_model: f64,
    /// Archimedes number Ar_b = g d_b³ (ρ_b − ρ_g)/(ρ_g ν²) of the simulation's bulk and gas.
    pub ar_b_sim: f64,
    /// Ar_b of the model inputs.
    pub ar_b_model: f64,
    /// W* = W_c / W.
    pub w_star: f64,
    /// d* = d_c / d_b.
    pub d_star: f64,
    /// Δρ* = (ρ_c − ρ_g)/(ρ_b − ρ_g).
    pub drho_star: f64,
    /// Cluster particle diameter d_c \[m\].
    pub d_c: f64,
    /// Cluster particle density ρ_c \[kg/m³\].
    pub rho_c: f64,
    /// d_c / W_c.
    pub d_c_over_w_c: f64,
    /// Γ = A (2π f)²/g.
    pub gamma: f64,
    /// Gas cells.
    pub cells: usize,
    /// Gas cells along x, y, z.
    pub cells_xyz: [usize; 3],
    /// DEM steps to `time.end_time`.
    pub steps: u64,
    /// Particle-steps to `time.end_time` (particles × steps).
    pub particle_steps: f64,
    /// At [`BENCHMARK_PARTICLE_STEPS_PER_SECOND`] (DEM alone; the gas adds to it).
    pub estimated_wall_seconds: f64,
    /// The model's U_c* (gas shift, Eq. 3.3; None where the model gives none).
    pub u_c_star_model: Option<f64>,
    /// The model's regime at (d*, Δρ*, W*) (Fig. 4; None where the model gives none).
    pub analytic_regime: Option<String>,
    /// A warning when the case lies outside the model's range of validity.
    pub validity_warning: Option<String>,
}

/// `key = "value"` must be one of `allowed`.
fn one_of(key: &str, value: &str, allowed: &[&str]) -> Result<(), CaseError> {
    if allowed.contains(&value) {
        Ok(())
    } else {
        Err(bad(
            key,
            format!("{value:?}"),
            &format!(
                "must be one of {}{}",
                allowed.join(", "),
                suggest(value, allowed)
            ),
        ))
    }
}

fn distribution(d: f64, classes: &[[f64; 2]]) -> SizeDistribution {
    SizeDistribution {
        classes: classes.iter().map(|c| (c[0] * d, c[1])).collect(),
    }
}

fn classes(key: &str, c: &[[f64; 2]]) -> Result<(), CaseError> {
    if c.is_empty() {
        return Err(bad(
            key,
            "[]",
            "needs at least one [d/d_mean, mass fraction] class",
        ));
    }
    let mut sum = 0.0;
    for (k, cl) in c.iter().enumerate() {
        if !(cl[0].is_finite() && cl[0] > 0.0) {
            return Err(bad(
                &format!("{key}[{k}][0]"),
                cl[0],
                "relative diameter must be > 0",
            ));
        }
        if !(cl[1].is_finite() && cl[1] > 0.0) {
            return Err(bad(
                &format!("{key}[{k}][1]"),
                cl[1],
                "mass fraction must be > 0",
            ));
        }
        sum += cl[1];
    }
    if (sum - 1.0).abs() > 1e-6 {
        return Err(bad(
            key,
            format!("{c:?}"),
            &format!("mass fractions sum to {sum}, must sum to 1"),
        ));
    }
    Ok(())
}

fn one_line(e: &toml::de::Error) -> String {
    e.message().replace('\n', " ")
}

fn to_table(c: &Case) -> toml::Table {
    toml::Table::try_from(c).expect("a case always serialises")
}

/// The schema: the paper case with every optional field present.
fn schema() -> toml::Table {
    let mut c = Case::paper();
    c.cluster.d_star = Some(1.0);
    c.cluster.drho_star = Some(1.0);
    c.time.dt = Some(1e-5);
    c.output.gas_window_end = Some(0.25);
    c.time.settle_rayleigh_fraction = Some(DEFAULT_SETTLE_RAYLEIGH_FRACTION);
    let mut t = to_table(&c);
    // written only when not the default
    t.insert(
        "neighbour".into(),
        toml::Value::try_from(NeighbourSpec::default()).expect("serialises"),
    );
    t
}

/// Alternative keys: setting one removes the other.
const ALTERNATIVES: [(&str, &str); 3] = [
    ("cluster.d_star", "cluster.diameter"),
    ("cluster.drho_star", "cluster.density"),
    ("time.rayleigh_fraction", "time.dt"),
];

fn alternative_of(path: &str) -> Option<&'static str> {
    ALTERNATIVES.iter().find_map(|&(a, b)| {
        if a == path {
            Some(b)
        } else if b == path {
            Some(a)
        } else {
            None
        }
    })
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// Checks that every key of `user` exists in `schema` (nearest name suggested) with the right type.
fn check_keys(user: &toml::Table, schema: &toml::Table, prefix: &str) -> Result<(), CaseError> {
    for (k, v) in user {
        let path = join(prefix, k);
        let Some(s) = schema.get(k) else {
            let names: Vec<&str> = schema.keys().map(|s| s.as_str()).collect();
            return Err(CaseError(format!(
                "{path}: unknown key{}; valid keys here: {}",
                suggest(k, &names),
                names.join(", ")
            )));
        };
        match (s, v) {
            (toml::Value::Table(st), toml::Value::Table(ut)) => check_keys(ut, st, &path)?,
            _ => check_type(&path, s, v)?,
        }
    }
    Ok(())
}

fn type_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "true or false",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

fn check_type(path: &str, schema: &toml::Value, v: &toml::Value) -> Result<(), CaseError> {
    use toml::Value as V;
    let ok = matches!(
        (schema, v),
        (V::String(_), V::String(_))
            | (V::Integer(_), V::Integer(_))
            | (V::Float(_), V::Float(_) | V::Integer(_))
            | (V::Boolean(_), V::Boolean(_))
            | (V::Array(_), V::Array(_))
    );
    if ok {
        Ok(())
    } else {
        Err(CaseError(format!(
            "{path} = {v}: expected {}, got {}",
            type_name(schema),
            type_name(v)
        )))
    }
}

/// Deep merge of `user` into `base`; an alternative key removes its partner.
fn merge(base: &mut toml::Table, user: toml::Table, prefix: &str) {
    for (k, v) in user {
        let path = join(prefix, &k);
        if let Some(alt) = alternative_of(&path) {
            let alt_key = alt.rsplit('.').next().unwrap_or(alt);
            base.remove(alt_key);
        }
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(bt)), toml::Value::Table(ut)) => merge(bt, ut, &path),
            (_, v) => {
                base.insert(k, coerce(v, &path));
            }
        }
    }
}

/// Integers where the schema wants a float become floats.
fn coerce(v: toml::Value, path: &str) -> toml::Value {
    let sch = schema();
    let mut cur: Option<&toml::Value> = None;
    let mut t = &sch;
    for part in path.split('.') {
        cur = t.get(part);
        if let Some(toml::Value::Table(tt)) = cur {
            t = tt;
        }
    }
    match (cur, v) {
        (Some(toml::Value::Float(_)), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
        (_, v) => v,
    }
}

/// Why a dotted key path does not name a value of the case schema ([`walk_schema`]).
enum KeyPathError {
    /// No key `at` (the path up to the unknown part) in the table `here` (empty: the top);
    /// `hint` is the nearest valid name ([`suggest`]), `names` the valid keys there.
    Unknown {
        at: String,
        hint: String,
        here: String,
        names: String,
    },
    /// The whole path names a table, whose first key is `first`.
    Table { first: String },
    /// The part `at` (the path up to it) is a value, yet more parts follow.
    NotTable { at: String },
}

impl KeyPathError {
    /// "unknown ... key `at` (did you mean ...); valid keys in here: names", `what` naming
    /// the key ("key", "case key").
    fn unknown_text(what: &str, at: &str, hint: &str, here: &str, names: &str) -> String {
        format!(
            "unknown {what} `{at}`{hint}; valid keys{}: {names}",
            if here.is_empty() {
                String::new()
            } else {
                format!(" in {here}")
            }
        )
    }

    /// The message after the key path: [`Self::unknown_text`] with `what`, "`at` is a value, not
    /// a table", or `table(first key of the table)` for a path that ends at a table.
    fn text(self, what: &str, table: impl FnOnce(&str) -> String) -> String {
        match self {
            KeyPathError::Unknown {
                at,
                hint,
                here,
                names,
            } => Self::unknown_text(what, &at, &hint, &here, &names),
            KeyPathError::Table { first } => table(&first),
            KeyPathError::NotTable { at } => format!("`{at}` is a value, not a table"),
        }
    }
}

/// Walks the dotted key path `path` (`cluster.d_star`) down the case schema; returns the
/// schema's value (its default) at the end of the path.
fn walk_schema<'s>(sch: &'s toml::Table, path: &str) -> Result<&'s toml::Value, KeyPathError> {
    let parts: Vec<&str> = path.split('.').collect();
    let mut s = sch;
    for (i, part) in parts.iter().enumerate() {
        let here = parts[..i].join(".");
        let Some(v) = s.get(*part) else {
            let names: Vec<&str> = s.keys().map(|s| s.as_str()).collect();
            return Err(KeyPathError::Unknown {
                at: join(&here, part),
                hint: suggest(part, &names),
                here,
                names: names.join(", "),
            });
        };
        match v {
            toml::Value::Table(t) if i + 1 < parts.len() => s = t,
            toml::Value::Table(t) => {
                return Err(KeyPathError::Table {
                    first: t.keys().next().map_or("key", |s| s.as_str()).to_string(),
                })
            }
            _ if i + 1 < parts.len() => {
                return Err(KeyPathError::NotTable {
                    at: join(&here, part),
                })
            }
            _ => return Ok(v),
        }
    }
    unreachable!("a split yields at least one part")
}

/// Applies one `--set key.path=value` override.
pub fn apply_set(table: &mut toml::Table, set: &str) -> Result<(), CaseError> {
    let (path, raw) = set.split_once('=').ok_or_else(|| {
        CaseError(format!(
            "--set {set}: expected key=value, e.g. --set cluster.d_star=2"
        ))
    })?;
    let path = path.trim();
    let raw = raw.trim();
    let sch = schema();
    let leaf = walk_schema(&sch, path).map_err(|e| {
        CaseError(format!(
            "--set {path}: {}",
            e.text("key", |first| format!(
                "`{path}` is a table; set one of its keys, e.g. {path}.{first}"
            ))
        ))
    })?;
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.into()),
    };
    check_type(path, leaf, &value).map_err(|e| CaseError(format!("--set {}: {}", set, e.0)))?;
    // Build a nested table and merge it.
    let parts: Vec<&str> = path.split('.').collect();
    let last = parts[parts.len() - 1];
    let mut nested = toml::Table::new();
    nested.insert(last.to_string(), value);
    for part in parts[..parts.len() - 1].iter().rev() {
        let mut t = toml::Table::new();
        t.insert(part.to_string(), toml::Value::Table(nested));
        nested = t;
    }
    merge(table, nested, "");
    Ok(())
}

/// Checks that `path` (`cluster.d_star`) names a value of the case schema; the error names the
/// first unknown part with the nearest valid name (sweep files use it for their keys).
pub fn check_key(path: &str) -> Result<(), CaseError> {
    walk_schema(&schema(), path)
        .map(|_| ())
        .map_err(|e| case_key_error(path, e))
}

/// "PATH: unknown case key ...", "PATH: is a table of the case; ..." ([`KeyPathError::text`]).
fn case_key_error(path: &str, e: KeyPathError) -> CaseError {
    CaseError(format!(
        "{path}: {}",
        e.text("case key", |_| {
            "is a table of the case; give one of its keys".into()
        })
    ))
}

/// " (did you mean `x`?)" for the nearest name: a name that starts with the word (or the word
/// with it), else the nearest within edit distance max(3, len/3); "" if none.
pub fn suggest(word: &str, names: &[&str]) -> String {
    let prefix = names
        .iter()
        .filter(|n| n.len() > 1 && (n.starts_with(word) || word.starts_with(**n)))
        .min_by_key(|n| n.len().abs_diff(word.len()));
    let near = || {
        names
            .iter()
            .map(|n| (levenshtein(word, n), *n))
            .filter(|(d, n)| *d <= 3.max(n.len() / 3))
            .min()
            .map(|(_, n)| n)
    };
    match (word.len() >= 2)
        .then_some(prefix)
        .flatten()
        .copied()
        .or_else(near)
    {
        Some(n) => format!(" (did you mean `{n}`?)"),
        None => String::new(),
    }
}

fn levenshtein(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for i in 1..=a.len() {
        let mut cur = vec![i; b.len() + 1];
        for j in 1..=b.len() {
            let sub = prev[j - 1] + usize::from(a[i - 1] != b[j - 1]);
            cur[j] = sub.min(prev[j] + 1).min(cur[j - 1] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}
