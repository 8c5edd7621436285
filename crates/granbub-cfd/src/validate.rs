//! Verification cases (`granbub validate NAME`): each reports measured value, expected value,
//! tolerance and pass/fail. The tests run them at [`Size::Test`]; the CLI at [`Size::Full`].
//!
//! - `packed-bed`: fixed beds; dynamic pressure gradient −dp/dy − ρ_g g against the drag law's
//!   homogeneous value K U/ε² (a lattice aligned with the cells at uniform ε, within 2 %; a random
//!   settled packing against its mean ε, within 10 %);
//! - `fluidization`: a free bed of the paper's bulk particles, U ramped 0.2 → 1.6 U_mf: the
//!   particles' vertical momentum balance (gas force + wall support − dP_y/dt = bed weight, 1 %)
//!   at every step of the ramp, the gas carrying at least 85 % of the bed's weight at and above
//!   1.2 U_mf (the side walls of the narrow bed carry the rest), the measured U_mf (from the
//!   pressure-drop curve) against the law's homogeneous U_mf (10 %); reported beside them: the
//!   pressure-drop plateau over the bed weight, the walls' share, and the pressure drop over the
//!   gas force on the particles (see `docs/physics.md` §4 on the bottom cell row);
//! - `gas-shift`: the paper's full-width bed (W = 200 mm, W* = 0.15, height cut) with a cluster of
//!   d* = 1.5 and 0.5 held fixed: mean U_c* in the cluster against the analytic model (paper
//!   Eqs. 3.1, 3.3: 1.293 and 0.532) within 10 %, and the sensitivity to halving the gas step (2 %);
//!   beside it the same strip of cluster through the whole bed height (the parallel columns the
//!   model assumes): the square's shift |U_c* − 1| is a fraction (0, 1) of the column's, since gas
//!   passes around a finite cluster;
//! - `mass-conservation`: outflow = inflow − d/dt ∫ε dV to 1e-9 at every gas step with the
//!   particles moving (bubbling, vibrated bed), and the drag momentum ledger to 1e-12.

use crate::coupling::{CfdDem, CouplingConfig};
use crate::drag::{homogeneous_pressure_gradient, DragLaw, DragModel};
use crate::error::CfdError;
use crate::Gas;
use granbub_dem::bed::{insert_lattice, settle, BedSpec, Fill, SettleOptions};
use granbub_dem::container::{BoxContainer, Vibration, VibrationFrame};
use granbub_dem::distribution::SizeDistribution;
use granbub_dem::material::{Material, MaterialTable};
use granbub_dem::particles::Particles;
use granbub_dem::system::{DemConfig, DemSystem};
use serde_json::{json, Value};

/// The cases, in the order `validate all` runs them.
pub const CASES: [&str; 4] = [
    "packed-bed",
    "fluidization",
    "gas-shift",
    "mass-conservation",
];

/// Paper bulk: d_b = 1.16 mm, ρ_b = 6000 kg/m³.
pub const D_B: f64 = granbub_model::paper::D_B;
/// Paper bulk density ρ_b \[kg/m³\].
pub const RHO_B: f64 = granbub_model::paper::RHO_B;
const G: f64 = 9.81;

/// How big a case is run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Size {
    /// Seconds: what the tests run.
    Test,
    /// Minutes on 2 cores: what the CLI runs.
    Full,
}

/// One checked quantity.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// What is checked (e.g. `plateau / bed weight`).
    pub what: String,
    /// The value the case measured.
    pub measured: f64,
    /// The value it should have (the law, or the bound of [`Check::at_least`]).
    pub expected: f64,
    /// Relative tolerance |measured − expected| ≤ tolerance · |expected|; with `absolute` a bound:
    /// measured ≤ tolerance (at_most) or measured ≥ expected (at_least).
    pub tolerance: f64,
    /// A bound rather than a relative tolerance.
    pub absolute: bool,
    /// Whether the check passed.
    pub pass: bool,
}

impl Check {
    /// Passes when |measured − expected| ≤ tolerance · |expected|.
    pub fn relative(what: &str, measured: f64, expected: f64, tolerance: f64) -> Self {
        let pass = (measured - expected).abs() <= tolerance * expected.abs();
        Check {
            what: what.into(),
            measured,
            expected,
            tolerance,
            absolute: false,
            pass,
        }
    }
    /// Passes when measured ≥ bound.
    pub fn at_least(what: &str, measured: f64, bound: f64) -> Self {
        Check {
            what: what.into(),
            measured,
            expected: bound,
            tolerance: 0.0,
            absolute: true,
            pass: measured >= bound,
        }
    }
    /// Passes when measured ≤ bound.
    pub fn at_most(what: &str, measured: f64, bound: f64) -> Self {
        Check {
            what: what.into(),
            measured,
            expected: 0.0,
            tolerance: bound,
            absolute: true,
            pass: measured <= bound,
        }
    }
}

/// Result of one case.
#[derive(Debug, Clone)]
pub struct CaseReport {
    /// Case name (`packed-bed`, `fluidization`, `gas-shift`, `mass-conservation`).
    pub name: String,
    /// Its checks.
    pub checks: Vec<Check>,
    /// Case-specific values (JSON object).
    pub values: Value,
    /// Optional CSV output: (file name, content).
    pub csv: Option<(String, String)>,
}

impl CaseReport {
    /// Whether every check passed.
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.pass)
    }
    /// The report as one JSON object: `case`, `pass`, `checks` and the case-specific values.
    pub fn to_json(&self) -> Value {
        let checks: Vec<Value> = self
            .checks
            .iter()
            .map(|c| {
                json!({"what": c.what, "measured": c.measured, "expected": c.expected,
                       "tolerance": c.tolerance, "absolute": c.absolute, "pass": c.pass})
            })
            .collect();
        let mut v = json!({"case": self.name, "pass": self.passed(), "checks": checks});
        if let (Some(o), Some(extra)) = (v.as_object_mut(), self.values.as_object()) {
            for (k, x) in extra {
                o.insert(k.clone(), x.clone());
            }
        }
        v
    }
}

/// Runs one case by name.
pub fn run_case(name: &str, size: Size) -> Result<Vec<CaseReport>, CfdError> {
    match name {
        "packed-bed" => packed_bed(size).map(|r| vec![r]),
        "fluidization" => fluidization(size).map(|r| vec![r]),
        "gas-shift" => gas_shift(size),
        "mass-conservation" => mass_conservation(size).map(|r| vec![r]),
        _ => Err(CfdError::invalid(
            "validation case",
            name,
            &format!("known cases: {}, all", CASES.join(", ")),
        )),
    }
}

fn materials() -> MaterialTable {
    MaterialTable::new(vec![Material::paper_bulk()]).expect("paper material")
}

/// The paper's size distribution of the bulk, as (diameter, volume fraction).
pub fn bulk_classes() -> Vec<(f64, f64)> {
    vec![(D_B, 0.6), (0.9 * D_B, 0.2), (1.1 * D_B, 0.2)]
}

/// Homogeneous dynamic pressure gradient of a mixture of sizes (volume fractions x_i) at one ε:
/// Σ x_i K_i U/ε², exactly what the coupling sums for a uniform mixture.
pub fn mixture_pressure_gradient(
    law: &dyn DragLaw,
    classes: &[(f64, f64)],
    eps: f64,
    u: f64,
    gas: Gas,
) -> f64 {
    classes
        .iter()
        .map(|&(d, x)| x * homogeneous_pressure_gradient(law, d, eps, u, gas))
        .sum()
}

/// U_mf of the mixture law: dynamic gradient = (1 − ε)(ρ_p − ρ_g) g.
pub fn mixture_u_mf(
    law: &dyn DragLaw,
    classes: &[(f64, f64)],
    eps: f64,
    rho_p: f64,
    gas: Gas,
) -> f64 {
    let target = (1.0 - eps) * (rho_p - gas.density) * G;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while mixture_pressure_gradient(law, classes, eps, hi, gas) < target {
        hi *= 2.0;
    }
    for _ in 0..100 {
        let m = 0.5 * (lo + hi);
        if mixture_pressure_gradient(law, classes, eps, m, gas) < target {
            lo = m;
        } else {
            hi = m;
        }
    }
    0.5 * (lo + hi)
}

/// A settled random bed of the paper's bulk in a box W × H × 10 mm filled to `fill`.
pub fn settled_bed(width: f64, height: f64, fill: f64, seed: u64) -> Result<DemSystem, CfdError> {
    let c = BoxContainer::open_top(width, height, 0.010, 0);
    let spec = BedSpec {
        fill: Fill::Height(fill),
        distribution: SizeDistribution::paper(D_B),
        density: RHO_B,
        material: 0,
        phase: 0,
        seed,
        initial_speed: 0.05,
    };
    let p = insert_lattice(&spec, &c)?;
    let mut sys = DemSystem::new(p, materials(), c, DemConfig::default())?;
    settle(&mut sys, &SettleOptions::default())?;
    Ok(sys)
}

/// Adds a lattice of `per` = (mx, my, mz) spheres per cell of diameter d to the cells
/// i0..i1 × j0..j1 × all k of a grid of cell size h.
#[allow(clippy::too_many_arguments)]
fn add_lattice(
    p: &mut Particles,
    h: f64,
    nz: usize,
    cells_x: std::ops::Range<usize>,
    cells_y: std::ops::Range<usize>,
    per: [usize; 3],
    d: f64,
    phase: u8,
    skip: impl Fn(usize, usize) -> bool,
) {
    for k in 0..nz {
        for j in cells_y.clone() {
            for i in cells_x.clone() {
                if skip(i, j) {
                    continue;
                }
                for c in 0..per[2] {
                    for b in 0..per[1] {
                        for a in 0..per[0] {
                            let x = [
                                (i as f64 + (a as f64 + 0.5) / per[0] as f64) * h,
                                (j as f64 + (b as f64 + 0.5) / per[1] as f64) * h,
                                (k as f64 + (c as f64 + 0.5) / per[2] as f64) * h,
                            ];
                            p.push(x, 0.5 * d, RHO_B, 0, phase);
                        }
                    }
                }
            }
        }
    }
}

/// Dynamic pressure gradient −dp/dy − ρ_g |g| between the centres of rows j1 < j2 (mean over
/// the row), and the mean ε of rows j1..=j2.
fn row_gradient(s: &CfdDem, j1: usize, j2: usize) -> (f64, f64) {
    let g = &s.grid;
    let row = |j: usize| -> (f64, f64) {
        let mut p = 0.0;
        let mut e = 0.0;
        for k in 0..g.n[2] {
            for i in 0..g.n[0] {
                let c = g.cell(i, j, k);
                p += s.fields.p[c];
                e += s.fields.eps[c];
            }
        }
        let m = (g.n[0] * g.n[2]) as f64;
        (p / m, e / m)
    };
    let (p1, _) = row(j1);
    let (p2, _) = row(j2);
    let eps: f64 = (j1..=j2).map(|j| row(j).1).sum::<f64>() / (j2 - j1 + 1) as f64;
    let grad = -(p2 - p1) / ((j2 - j1) as f64 * g.h) - s.config.gas.density * G;
    (grad, eps)
}

fn fixed_run(s: &mut CfdDem, steps: usize) -> Result<(), CfdError> {
    for _ in 0..steps {
        s.step_fixed()?;
    }
    Ok(())
}

fn packed_bed(size: Size) -> Result<CaseReport, CfdError> {
    let gas = Gas::paper();
    let law = DragModel::KochHill.law();
    let h = 5e-3;
    let mut checks = Vec::new();
    let mut values = serde_json::Map::new();
    // (a) lattice aligned with the cells: 4 × 4 × 4 spheres of d_b per cell, uniform ε
    let (nx, rows, ny) = match size {
        Size::Test => (4, 6, 8),
        Size::Full => (8, 16, 20),
    };
    let mut p = Particles::new();
    add_lattice(&mut p, h, 2, 0..nx, 0..rows, [4, 4, 4], D_B, 0, |_, _| {
        false
    });
    let c = BoxContainer::open_top(nx as f64 * h, ny as f64 * h, 2.0 * h, 0);
    let dem = DemSystem::new(p, materials(), c, DemConfig::default())?;
    let eps_lat = 1.0 - 64.0 * std::f64::consts::PI / 6.0 * (D_B * D_B * D_B) / (h * h * h);
    let umf_lat = mixture_u_mf(law, &[(D_B, 1.0)], eps_lat, RHO_B, gas);
    let mut s = CfdDem::new(dem, CouplingConfig::default())?;
    let mut lattice = Vec::new();
    for frac in [0.25, 0.5, 0.75] {
        let u = frac * umf_lat;
        s.solver.bc.inlet_velocity = u;
        fixed_run(&mut s, 40)?;
        let (grad, eps) = row_gradient(&s, 1, rows - 2);
        let want = homogeneous_pressure_gradient(law, D_B, eps, u, gas);
        checks.push(Check::relative(
            &format!("lattice bed ε = {eps:.4}, U = {u:.3} m/s: −dp/dy − ρ_g g [Pa/m]"),
            grad,
            want,
            0.02,
        ));
        lattice.push(json!({"u": u, "eps": eps, "measured": grad, "law": want}));
    }
    values.insert("lattice".into(), Value::Array(lattice));
    values.insert("u_mf_law_lattice".into(), json!(umf_lat));
    // (b) random settled packing, against its mean ε
    let (w, hgt, fill) = match size {
        Size::Test => (0.015, 0.030, 0.020),
        Size::Full => (0.040, 0.060, 0.045),
    };
    let mut dem = settled_bed(w, hgt, fill, 11)?;
    dem.particles
        .velocity
        .iter_mut()
        .for_each(|v| *v = [0.0; 3]);
    let top_row = (crate::validate::bed_height(&dem) / h).floor() as usize;
    let mut s = CfdDem::new(dem, CouplingConfig::default())?;
    let (j1, j2) = (1, top_row.saturating_sub(2).max(2));
    let classes = bulk_classes();
    let (_, eps0) = row_gradient(&s, j1, j2);
    let umf = mixture_u_mf(law, &classes, eps0, RHO_B, gas);
    let mut random = Vec::new();
    for frac in [0.25, 0.5, 0.75] {
        let u = frac * umf;
        s.solver.bc.inlet_velocity = u;
        fixed_run(&mut s, 40)?;
        let (grad, eps) = row_gradient(&s, j1, j2);
        let want = mixture_pressure_gradient(law, &classes, eps, u, gas);
        checks.push(Check::relative(
            &format!("random bed mean ε = {eps:.4}, U = {u:.3} m/s: −dp/dy − ρ_g g [Pa/m]"),
            grad,
            want,
            0.10,
        ));
        random.push(json!({"u": u, "eps": eps, "measured": grad, "law": want}));
    }
    values.insert("random".into(), Value::Array(random));
    // the paper's plateau at ε = 0.4
    let plateau = (1.0 - 0.4) * (RHO_B - gas.density) * G;
    values.insert("plateau_eps_0_4".into(), json!(plateau));
    Ok(CaseReport {
        name: "packed-bed".into(),
        checks,
        values: Value::Object(values),
        csv: None,
    })
}

/// Packed height: mean over the particles of the highest 5 % tops (robust, no columns needed).
pub fn bed_height(dem: &DemSystem) -> f64 {
    let (h, _) = granbub_dem::bed::packed_height(&dem.particles, &dem.container);
    h
}

/// Mean pressure of row `j` of gas cells \[Pa\].
pub fn row_pressure(s: &CfdDem, j: usize) -> f64 {
    let g = &s.grid;
    let mut p = 0.0;
    for k in 0..g.n[2] {
        for i in 0..g.n[0] {
            p += s.fields.p[g.cell(i, j, k)];
        }
    }
    p / (g.n[0] * g.n[2]) as f64
}

/// Pressure at the inlet, linearly extrapolated from the first two rows (mean over the row)
/// \[Pa\].
pub fn inlet_pressure(s: &CfdDem) -> f64 {
    let (p0, p1) = (row_pressure(s, 0), row_pressure(s, 1));
    p0 + 0.5 * (p0 - p1)
}

/// Dynamic pressure drop from the inlet to the outlet: p_in − p_out − ρ_g g H.
/// Σ m v_y of the particles \[kg m/s\].
fn vertical_momentum(s: &CfdDem) -> f64 {
    let p = &s.dem.particles;
    p.mass.iter().zip(&p.velocity).map(|(m, v)| m * v[1]).sum()
}

/// Vertical force of the walls on the particles at the last force evaluation \[N\]: the share of
/// the bed's weight the bottom and the side walls carry (by contact and friction).
fn wall_support(s: &CfdDem) -> f64 {
    -s.dem.wall_load.iter().map(|l| l[1]).sum::<f64>()
}

/// Vertical force of the gas on the particles over the last coupling interval \[N\]: drag
/// (the interval's drag impulses over its length) plus the pressure-gradient and correction
/// forces.
fn gas_force_on_particles(s: &CfdDem) -> f64 {
    let p = &s.dem.particles;
    let drag: f64 = p.drag_impulse.iter().map(|i| i[1]).sum::<f64>() / s.gas_dt();
    let other: f64 = p.external_force.iter().map(|f| f[1]).sum();
    drag + other
}

fn bed_pressure_drop(s: &CfdDem) -> f64 {
    inlet_pressure(s) - s.solver.bc.outlet_pressure - s.config.gas.density * G * s.grid.height()
}

/// One step of the fluidization ramp, per unit of the bed's cross-section \[Pa\], averaged over
/// the second half of the step's hold.
struct RampPoint {
    /// Superficial inlet velocity \[m/s\].
    u: f64,
    /// Bed pressure drop (inlet, extrapolated, to outlet) less the heave term.
    dp: f64,
    /// The particles' change of vertical momentum over the window, ΔP_y/(T A).
    heave: f64,
    /// Vertical force of the walls (bottom and sides) on the particles.
    wall_support: f64,
    /// Vertical force of the gas on the particles (drag and pressure gradient).
    gas_force: f64,
}

/// Seed of the bed that `validate fluidization` settles.
pub const FLUIDIZATION_SEED: u64 = 5;

fn fluidization(size: Size) -> Result<CaseReport, CfdError> {
    fluidization_of_bed(size, FLUIDIZATION_SEED)
}

/// The fluidization case on the bed settled with `seed` (the validation uses
/// [`FLUIDIZATION_SEED`]; other seeds show the spread of its estimates over beds).
pub fn fluidization_of_bed(size: Size, seed: u64) -> Result<CaseReport, CfdError> {
    let gas = Gas::paper();
    let law = DragModel::KochHill.law();
    let h = 5e-3;
    // hold times [s] below and above U_mf: a packed bed settles at once, a fluidized one needs
    // long averages of a fluctuating pressure drop
    let (w, hgt, fill, hold_lo, hold_hi) = match size {
        Size::Test => (0.015, 0.040, 0.020, 0.04, 0.15),
        Size::Full => (0.030, 0.070, 0.030, 0.08, 0.40),
    };
    let mut dem = settled_bed(w, hgt, fill, seed)?;
    dem.particles
        .velocity
        .iter_mut()
        .for_each(|v| *v = [0.0; 3]);
    let top_row = (bed_height(&dem) / h).floor() as usize;
    let weight_per_area: f64 = dem
        .particles
        .mass
        .iter()
        .map(|m| m * (1.0 - gas.density / RHO_B) * G)
        .sum::<f64>()
        / (w * 0.010);
    let mut s = CfdDem::new(dem, CouplingConfig::default())?;
    let (_, eps_bed) = row_gradient(&s, 1, top_row.saturating_sub(2).max(2));
    let classes = bulk_classes();
    let u_mf_law = mixture_u_mf(law, &classes, eps_bed, RHO_B, gas);
    let fracs = [0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6];
    let area = w * 0.010;
    let mut ramp: Vec<RampPoint> = Vec::new();
    for &fr in &fracs {
        let u = fr * u_mf_law;
        let hold = if fr < 1.0 { hold_lo } else { hold_hi };
        let steps = (hold / s.gas_dt()).round() as usize;
        s.solver.bc.inlet_velocity = u;
        let (mut dp, mut support, mut gas_force) = (0.0, 0.0, 0.0);
        let mut m = 0;
        let (mut p0, mut t0) = (0.0, 0.0);
        for k in 0..steps {
            if k == steps / 2 {
                (p0, t0) = (vertical_momentum(&s), s.dem.time());
            }
            s.step()?;
            if k >= steps / 2 {
                dp += bed_pressure_drop(&s);
                support += wall_support(&s);
                gas_force += gas_force_on_particles(&s);
                m += 1;
            }
        }
        // the particles' momentum balance over the window: ⟨F_gas⟩ + ⟨F_walls⟩ = W' + ΔP_y/T;
        // a fluidized bed heaves, and over a window of a few heaves ΔP_y/T is several % of W'
        let heave = (vertical_momentum(&s) - p0) / ((s.dem.time() - t0) * area);
        let m = m as f64;
        ramp.push(RampPoint {
            u,
            dp: dp / m - heave,
            heave,
            wall_support: support / m / area,
            gas_force: gas_force / m / area,
        });
    }
    // plateau: the points at and above 1.2 U_mf,law; the law's slope from the points clearly below
    let above: Vec<&RampPoint> = ramp
        .iter()
        .filter(|r| r.u >= 1.2 * u_mf_law - 1e-12)
        .collect();
    let mean = |f: &dyn Fn(&RampPoint) -> f64| {
        above.iter().map(|r| f(r)).sum::<f64>() / above.len() as f64
    };
    let plateau = mean(&|r| r.dp);
    // the share of the bed's weight the gas carries (the walls carry the rest)
    let gas_share = mean(&|r| (r.gas_force - r.heave) / weight_per_area);
    let wall_share = mean(&|r| r.wall_support / weight_per_area);
    // the worst closure of the balance over the whole ramp
    let closure = ramp
        .iter()
        .map(|r| (r.gas_force + r.wall_support - r.heave) / weight_per_area)
        .fold(1.0, |worst: f64, c| {
            if (c - 1.0).abs() > (worst - 1.0).abs() {
                c
            } else {
                worst
            }
        });
    let dp_over_gas_force = ramp
        .iter()
        .map(|r| (r.dp + r.heave) / r.gas_force)
        .sum::<f64>()
        / ramp.len() as f64;
    let below: Vec<(f64, f64)> = ramp
        .iter()
        .map(|r| (r.u, r.dp))
        .filter(|(_, dp)| *dp < 0.85 * plateau)
        .collect();
    // least squares Δp = a U + b U²
    let (mut s11, mut s12, mut s22, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &(u, dp) in &below {
        s11 += u * u;
        s12 += u * u * u;
        s22 += u * u * u * u;
        r1 += u * dp;
        r2 += u * u * dp;
    }
    let det = s11 * s22 - s12 * s12;
    let a = (r1 * s22 - r2 * s12) / det;
    let b = (s11 * r2 - s12 * r1) / det;
    let u_mf_measured = if b.abs() > 1e-12 {
        (-a + (a * a + 4.0 * b * plateau).sqrt()) / (2.0 * b)
    } else {
        plateau / a
    };
    // the law's drop over the bed: L = W/A / ((1 − ε)(ρ_p − ρ_g) g), at half U_mf
    let l_bed = weight_per_area / ((1.0 - eps_bed) * (RHO_B - gas.density) * G);
    let u_half = 0.5 * u_mf_law;
    let dp_law_half = l_bed * mixture_pressure_gradient(law, &classes, eps_bed, u_half, gas);
    let dp_fit_half = a * u_half + b * u_half * u_half;
    let checks = vec![
        Check::relative(
            "particle momentum balance: (gas force + wall support − dP_y/dt) / bed weight, worst ramp point",
            closure,
            1.0,
            0.01,
        ),
        Check::at_least(
            "share of the bed weight the gas carries at U ≥ 1.2 U_mf (fluidized; the walls carry the rest)",
            gas_share,
            0.85,
        ),
        Check::relative(
            "measured U_mf [m/s] vs the law's homogeneous U_mf",
            u_mf_measured,
            u_mf_law,
            0.10,
        ),
        Check::relative(
            "Δp at U_mf/2 [Pa] (fit) vs the law",
            dp_fit_half,
            dp_law_half,
            0.10,
        ),
    ];
    let values = json!({
        "u_mf_measured": u_mf_measured,
        "u_mf_law": u_mf_law,
        "plateau_ratio": plateau / weight_per_area,
        "gas_share": gas_share,
        "wall_share": wall_share,
        "balance_closure": closure,
        "dp_over_gas_force": dp_over_gas_force,
        "eps_bed": eps_bed,
        "weight_per_area": weight_per_area,
        "particles": s.dem.particles.len(),
        "ramp": ramp.iter().map(|r| json!({
            "u": r.u,
            "dp": r.dp,
            "heave": r.heave,
            "wall_support": r.wall_support,
            "gas_force": r.gas_force,
        })).collect::<Vec<_>>(),
    });
    Ok(CaseReport {
        name: "fluidization".into(),
        checks,
        values,
        csv: None,
    })
}

/// Bulk lattice per cell: 7 × 13 × 1 = 91 spheres of d_b (ε = 0.405); cluster lattices: d* = 1.5:
/// 3³ = 27 (ε = 0.4045), d* = 0.5: 9³ = 729 (ε = 0.404): one ε in both phases, as the model
/// assumes. Overlapping spheres are allowed: the bed is held fixed and only its void fraction and
/// drag matter (the drag law is isotropic, so the lattice's anisotropy does not).
fn cluster_lattice(d_star: f64) -> [usize; 3] {
    let d = d_star * D_B;
    let n = (0.6 / (std::f64::consts::PI / 6.0 * (d * d * d) / 125e-9))
        .cbrt()
        .round() as usize;
    [n, n, n]
}

/// (U_c* on the centre line, profile (x, U*), ε in the cluster, U_c* cluster-volume mean).
type ShiftRun = (f64, Vec<(f64, f64)>, f64, f64);

/// The cluster of a gas-shift bed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ClusterGeometry {
    /// The paper's square W_c × W_c (30 mm × 30 mm) in the middle of the bed.
    Square,
    /// A strip W_c wide through the whole bed height: the parallel columns that Eqs. 3.1 and
    /// 3.3 assume, where no gas can pass around the cluster's ends.
    Column,
}

/// One gas-shift bed, held fixed, at steady state.
fn gas_shift_run(
    d_star: f64,
    size: Size,
    n_dem: u64,
    geometry: ClusterGeometry,
) -> Result<ShiftRun, CfdError> {
    let h = 5e-3;
    let (rows_bed, rows_free) = match size {
        Size::Test => (12, 2),
        Size::Full => (24, 2),
    };
    let (nx, nz) = (40, 2);
    let (c0, c1) = (17, 23); // x cells of the cluster: 85..115 mm, W_c = 30 mm, W* = 0.15
    let r0 = (rows_bed - 6) / 2;
    let (cr0, cr1) = match geometry {
        ClusterGeometry::Square => (r0, r0 + 6),
        ClusterGeometry::Column => (0, rows_bed),
    };
    let mut p = Particles::new();
    let in_cluster = |i: usize, j: usize| (c0..c1).contains(&i) && (cr0..cr1).contains(&j);
    add_lattice(
        &mut p,
        h,
        nz,
        0..nx,
        0..rows_bed,
        [7, 13, 1],
        D_B,
        0,
        in_cluster,
    );
    add_lattice(
        &mut p,
        h,
        nz,
        c0..c1,
        cr0..cr1,
        cluster_lattice(d_star),
        d_star * D_B,
        1,
        |_, _| false,
    );
    let c = BoxContainer::open_top(
        nx as f64 * h,
        (rows_bed + rows_free) as f64 * h,
        nz as f64 * h,
        0,
    );
    let dem = DemSystem::new(p, materials(), c, DemConfig::default())?;
    let cfg = CouplingConfig {
        dem_steps_per_gas_step: n_dem,
        ..Default::default()
    };
    let mut s = CfdDem::new(dem, cfg)?;
    let steps = (0.03 / s.gas_dt()).round() as usize;
    fixed_run(&mut s, steps)?;
    let u = s.solver.bc.inlet_velocity;
    let g = s.grid.clone();
    // mean over the whole cluster volume
    let mut uc_vol = 0.0;
    let mut m = 0;
    for k in 0..nz {
        for j in cr0..cr1 {
            for i in c0..c1 {
                uc_vol += s.fields.superficial_centre(&g, g.cell(i, j, k))[1] / u;
                m += 1;
            }
        }
    }
    uc_vol /= m as f64;
    // profile through the cluster centre (between rows r0+2 and r0+3): mean of the two rows;
    // U_c* as the paper: the mean of this line inside the cluster (Fig. 2d)
    let mut prof = Vec::new();
    for i in 0..nx {
        let mut v = 0.0;
        for k in 0..nz {
            for j in [r0 + 2, r0 + 3] {
                v += s.fields.superficial_centre(&g, g.cell(i, j, k))[1] / u;
            }
        }
        prof.push(((i as f64 + 0.5) * h, v / (2 * nz) as f64));
    }
    let uc = prof[c0..c1].iter().map(|p| p.1).sum::<f64>() / (c1 - c0) as f64;
    let eps_c = s.fields.eps[g.cell(c0 + 2, r0 + 2, 0)];
    Ok((uc, prof, eps_c, uc_vol))
}

fn gas_shift(size: Size) -> Result<Vec<CaseReport>, CfdError> {
    let re_b = granbub_model::inputs::ModelInputs::paper().re_b();
    let mut out = Vec::new();
    for d_star in [1.5, 0.5] {
        let model = granbub_model::gas_shift::solve(d_star, 0.15, re_b, 0.4);
        let (uc, prof, eps_c, uc_vol) = gas_shift_run(d_star, size, 30, ClusterGeometry::Square)?;
        let (uc_half, _, _, _) = gas_shift_run(d_star, size, 15, ClusterGeometry::Square)?;
        let (uc_column, _, _, _) = gas_shift_run(d_star, size, 30, ClusterGeometry::Column)?;
        // a finite cluster draws less of the gas shift than the model's parallel columns: gas
        // passes around its ends
        let bypass = (uc - 1.0) / (uc_column - 1.0);
        let sens = (uc_half - uc).abs() / uc;
        let mut csv = String::from("x_mm,u_star_sim,u_star_model\n");
        for (x, v) in &prof {
            let inside = (*x - 0.1).abs() < 0.015;
            let lvl = if inside {
                model.u_c_star
            } else {
                model.u_b_star
            };
            csv.push_str(&format!("{:.2},{:.6},{:.6}\n", 1e3 * x, v, lvl));
        }
        out.push(CaseReport {
            name: format!("gas-shift d*={d_star}"),
            checks: vec![
                Check::relative(
                    "U_c*: mean U* inside the cluster on the line through its centre, vs the model",
                    uc,
                    model.u_c_star,
                    0.10,
                ),
                Check::at_most(
                    "relative change of U_c* when the gas step is halved",
                    sens,
                    0.02,
                ),
                Check::at_least(
                    "(U_c* − 1) of the square cluster over that of a cluster column through the bed height (the model's geometry): the same sign",
                    bypass,
                    0.0,
                ),
                Check::at_most(
                    "(U_c* − 1) of the square cluster over that of a cluster column through the bed height: smaller (gas passes around a finite cluster)",
                    bypass,
                    1.0,
                ),
            ],
            values: json!({
                "d_star": d_star,
                "u_c_star_sim": uc,
                "u_c_star_model": model.u_c_star,
                "u_b_star_model": model.u_b_star,
                "u_c_star_half_step": uc_half,
                "eps_cluster": eps_c,
                "u_c_star_cluster_volume_mean": uc_vol,
                "u_c_star_column": uc_column,
                "shift_fraction_square_over_column": bypass,
                "re_b": re_b,
            }),
            csv: Some((format!("gas_shift_d{d_star}.csv"), csv)),
        });
    }
    Ok(out)
}

fn mass_conservation(size: Size) -> Result<CaseReport, CfdError> {
    let (w, hgt, fill, steps) = match size {
        Size::Test => (0.015, 0.040, 0.020, 40),
        Size::Full => (0.040, 0.080, 0.040, 400),
    };
    let mut dem = settled_bed(w, hgt, fill, 3)?;
    dem.container.vibration = Some(Vibration::paper());
    dem.container.frame = VibrationFrame::Box;
    let law = DragModel::KochHill.law();
    let gas = Gas::paper();
    let u = 1.3 * mixture_u_mf(law, &bulk_classes(), 0.42, RHO_B, gas);
    let cfg = CouplingConfig {
        inlet_velocity: u,
        ..Default::default()
    };
    let mut s = CfdDem::new(dem, cfg)?;
    let mut worst: f64 = 0.0;
    let mut worst_cv: f64 = 0.0;
    let mut max_rate: f64 = 0.0;
    let j_cv = (bed_height(&s.dem) / s.grid.h).round().max(1.0) as usize;
    for _ in 0..steps {
        let r = s.step()?;
        worst = worst.max(r.gas.mass_error);
        let (err, rate) = lower_volume_balance(&s, j_cv);
        worst_cv = worst_cv.max(err);
        max_rate = max_rate.max(rate);
    }
    let imbalance = s.ledger.relative_imbalance();
    Ok(CaseReport {
        name: "mass-conservation".into(),
        checks: vec![
            Check::at_most("max over gas steps |in − out − d/dt ∫ε dV| / in (whole column)", worst, 1e-9),
            Check::at_most(
                "max over gas steps, rows below the bed surface: |in − flux through the surface plane − d/dt ∫ε dV| / in",
                worst_cv,
                1e-9,
            ),
            Check::at_least("the bed moves: max |d/dt ∫ε dV| / in below the surface plane", max_rate, 1e-4),
            Check::at_most("drag momentum ledger |particles + gas + pending| / |particles|", imbalance, 1e-12),
        ],
        values: json!({
            "mass_error_max": worst,
            "mass_error_max_lower_volume": worst_cv,
            "max_volume_rate_over_inflow": max_rate,
            "momentum_imbalance": imbalance,
            "gas_steps": steps,
            "inlet_velocity": u,
            "particles": s.dem.particles.len(),
        }),
        csv: None,
    })
}

/// Gas volume balance of rows 0..j (the region below the plane y = j h) over the last gas step:
/// (|inflow − flux through the plane − d/dt ∫ε dV| / inflow, |d/dt ∫ε dV| / inflow).
fn lower_volume_balance(s: &CfdDem, j: usize) -> (f64, f64) {
    let g = &s.grid;
    let f = &s.fields;
    let dt = s.gas_dt();
    let inflow = s.solver.bc.inlet_velocity * g.inlet_area();
    let mut through = 0.0;
    let mut rate = 0.0;
    for k in 0..g.n[2] {
        for i in 0..g.n[0] {
            let ijk = [i, j, k];
            through += f.eps_face(g, 1, ijk, &f.eps) * f.u[1][g.face(1, ijk)] * g.face_area();
            for jj in 0..j {
                let c = g.cell(i, jj, k);
                rate += g.cell_volume() * (f.eps[c] - f.eps_old[c]) / dt;
            }
        }
    }
    (
        (inflow - through - rate).abs() / inflow,
        rate.abs() / inflow,
    )
}
