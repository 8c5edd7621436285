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
//!
//! The case's layout: [`Case`] and its accessors here; its tables (`[geometry]`, `[bulk]`, ...) in
//! `sections`; range checks in `validate`; what `granbub check` derives in `derived`; the TOML
//! machinery (schema, merging over the base, `--set`, key suggestions) in `schema`.

mod derived;
mod schema;
mod sections;
mod validate;

pub use derived::{Derived, BENCHMARK_PARTICLE_STEPS_PER_SECOND};
use schema::*;
pub use schema::{apply_set, check_key, suggest};
pub use sections::*;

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

fn distribution(d: f64, classes: &[[f64; 2]]) -> SizeDistribution {
    SizeDistribution {
        classes: classes.iter().map(|c| (c[0] * d, c[1])).collect(),
    }
}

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
                rayleigh_fraction: Some(DEFAULT_RUN_RAYLEIGH_FRACTION),
                dt: None,
                end_time: 8.0,
                settle_rayleigh_fraction: None,
            },
            output: OutputSpec {
                vtk_interval: 0.1,
                metrics_interval: 0.01,
                strip_interval: 0.5,
                checkpoint_interval: 0.25,
                gas_window_start: None,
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

    /// The drag law of `gas.drag` as the resistance of the 2-D finite-cluster model
    /// ([`granbub_model::finite_cluster`]): Koch-Hill, the paper's law; `None` for a law the
    /// model does not have.
    pub fn finite_cluster_resistance(&self) -> Option<granbub_model::finite_cluster::Resistance> {
        use granbub_model::finite_cluster::Resistance;
        (self.drag_model() == granbub_cfd::drag::DragModel::KochHill)
            .then_some(Resistance::KochHill)
    }

    /// The 2-D finite-cluster model of this case: its d*, W*, the bed's aspect H/W (fill height
    /// over width), a square cluster at bottom_offset/W, the run's Re_b = U d_b/ν (the inlet
    /// velocity, not `model.re_b`), the given void fractions and resistance.
    pub fn finite_cluster(
        &self,
        eps_b: f64,
        eps_c: f64,
        drag: granbub_model::finite_cluster::Resistance,
    ) -> granbub_model::finite_cluster::FiniteCluster {
        let w = self.geometry.width;
        granbub_model::finite_cluster::FiniteCluster {
            d_star: self.d_star(),
            w_star: self.w_star(),
            re_b: self.bed_properties().reynolds(self.gas.inlet_velocity),
            eps_b,
            eps_c,
            drag,
            bed_aspect: self.geometry.fill_height / w,
            cluster_aspect: 1.0,
            cluster_bottom: self.cluster.bottom_offset / w,
        }
    }

    /// The gas grid's cells over the bed's width and fill height (the 2-D model on the run's
    /// grid), rounded to whole cells.
    pub fn gas_cells_over_bed(&self) -> (usize, usize) {
        let h = self.gas.cell_size;
        (
            ((self.geometry.width / h).round() as usize).max(1),
            ((self.geometry.fill_height / h).round() as usize).max(1),
        )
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
        self.u_mf_drag_of(self.bulk.diameter, self.bulk.density, eps)
    }

    /// Homogeneous U_mf of the cluster's particles (mean diameter d_c, density ρ_c) at void
    /// fraction `eps` under the case's drag law \[m/s\]: the paper's U_mf,c (section 4) in the
    /// simulation's own drag law instead of Ergun's.
    pub fn u_mf_cluster_drag(&self, eps: f64) -> f64 {
        self.u_mf_drag_of(self.cluster_diameter(), self.cluster_density(), eps)
    }

    fn u_mf_drag_of(&self, d: f64, rho_p: f64, eps: f64) -> f64 {
        granbub_cfd::drag::homogeneous_u_mf(
            self.drag_model().law(),
            d,
            eps,
            rho_p,
            granbub_cfd::Gas {
                density: self.gas.density,
                viscosity: self.gas.viscosity,
            },
            self.gas.gravity,
        )
    }
}
