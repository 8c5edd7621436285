//! Bed preparation like the paper (section 2): the bulk bed is filled to H and settled
//! (`granbub_dem::bed`); the cuboid W_c × W_c × T is cut out and filled with cluster particles at
//! the packing of the bulk it replaces, relaxed (geometric overlap removal) until no cluster
//! particle overlaps more than the bulk particles at the same depth do (δ/R of the worst cluster
//! contact ≤ that of the worst bulk contact in the cuboid's height band), then the whole bed is
//! settled under gravity so that the cluster carries its weight.
//!
//! Settled bulk beds are cached on disk under a key hashed (FNV-1a) from everything they depend on
//! (geometry, bulk phase, material, gravity, seed, the preparation version), so a sweep over the
//! cluster prepares each bulk bed once. Each cache file carries an FNV-1a checksum; a damaged,
//! truncated or older file is reported with a warning naming it and rebuilt. The preparation
//! looks at the run's stop flag between pieces of work (SIGINT/SIGTERM stop it within a second).

use crate::case::Case;
use crate::contacts::{overlap_ratios, pairs_within};
use granbub_dem::bed::{
    insert_lattice, settle_counted, BedSpec, Fill, SettleOptions, SettleReport,
};
use granbub_dem::checkpoint::fnv1a;
use granbub_dem::container::BoxContainer;
use granbub_dem::io::write_atomic_bytes;
use granbub_dem::material::MaterialTable;
use granbub_dem::particles::Particles;
use granbub_dem::system::{DemConfig, DemSystem};
use granbub_dem::timestep::TimeStep;
use granbub_dem::DemError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Solid fraction the bed builder fills for (random close packing of these spheres: 0.59-0.62).
pub const BED_SOLID_FRACTION: f64 = 0.6;
/// Phase index of the bulk particles.
pub const BULK: u8 = 0;
/// Phase index of the cluster particles.
pub const CLUSTER: u8 = 1;
/// Tolerance of the overlap criterion: worst cluster δ/R ≤ this × worst bulk δ/R at that depth.
pub const OVERLAP_TOLERANCE: f64 = 1.0;
/// Smallest overlap target of the insertion (δ/R), for beds too shallow to overlap by their weight.
pub const MIN_OVERLAP_TARGET: f64 = 0.005;
const CACHE_VERSION: &str = "granbub-sim bulk bed v2 (speed limit)";

/// What the preparation did (fields missing in an older summary.json read as zero/false).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct PrepareReport {
    /// Key of the settled bulk bed in the cache.
    pub cache_key: String,
    /// Whether the settled bulk bed came from the cache.
    pub cache_hit: bool,
    /// Bulk particles after the cuboid was cut out.
    pub bulk_particles: usize,
    /// Cluster particles inserted.
    pub cluster_particles: usize,
    /// Bulk particles removed from the cuboid.
    pub removed_bulk: usize,
    /// Settled height of the bulk bed \[m\].
    pub bed_height: f64,
    /// Solid fraction of the bulk particles removed from the cuboid (the target packing).
    pub cuboid_solid_fraction_bulk: f64,
    /// Solid fraction of the inserted cluster particles.
    pub cuboid_solid_fraction_cluster: f64,
    /// Worst δ/min(R) of the cluster particles as inserted (the criterion is checked here).
    pub max_overlap_cluster_inserted: f64,
    /// Worst δ/min(R) of the cluster particles after the relaxation under gravity (they then
    /// carry their own weight: a denser cluster overlaps more, as the bulk below it does).
    pub max_overlap_cluster: f64,
    /// Worst δ/min(R) of the bulk particles in the cuboid's height band.
    pub max_overlap_bulk_same_depth: f64,
    /// Whether the overlap criterion holds.
    pub overlap_criterion_met: bool,
    /// DEM steps of the relaxation under gravity.
    pub relax_steps: u64,
}

/// The container of a case: open top, \[0, W\] × \[0, H + freeboard\] × \[0, T\], walls material 0.
pub fn container(case: &Case) -> BoxContainer {
    let g = &case.geometry;
    BoxContainer::open_top(g.width, g.fill_height + g.freeboard, g.depth, 0)
}

/// Materials: 0 = bulk (and walls), 1 = cluster.
pub fn materials(case: &Case) -> Result<MaterialTable, DemError> {
    MaterialTable::new(vec![
        case.material(case.bulk.density),
        case.material(case.cluster_density()),
    ])
}

/// DEM settings of a case (fixed dt from the case).
pub fn dem_config(case: &Case, dt: f64, threads: Option<usize>) -> DemConfig {
    DemConfig {
        gravity: [0.0, -case.gas.gravity, 0.0],
        time_step: TimeStep::Fixed(dt),
        threads,
        normal_mode: case.normal_force_mode(),
        ..Default::default()
    }
}

/// The cache key of the settled bulk bed of a case.
pub fn bulk_cache_key(case: &Case) -> String {
    let text = format!(
        "{CACHE_VERSION}|{:?}|{:?}|{:?}|{}|{}",
        case.geometry, case.bulk, case.material, case.gas.gravity, case.seed
    );
    // the contact law settles the bed too; the default adds nothing, so older caches stay valid
    let text = if case.contact == crate::case::ContactSpec::default() {
        text
    } else {
        format!("{text}|{:?}", case.contact)
    };
    // and so does its time step; the default adds nothing either
    let f = case.settle_rayleigh_fraction();
    let text = if f == crate::case::DEFAULT_SETTLE_RAYLEIGH_FRACTION {
        text
    } else {
        format!("{text}|settle_rayleigh_fraction={f:e}")
    };
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// The cache file of the settled bulk bed with key `key` (written atomically once settled).
pub fn bulk_cache_path(cache_dir: &Path, key: &str) -> PathBuf {
    cache_dir.join(format!("bulk-{key}.bin"))
}

/// Default cache folder: `$GRANBUB_CACHE`, else `.granbub-cache` in the working directory.
pub fn default_cache_dir() -> PathBuf {
    // an empty GRANBUB_CACHE is unset (not the working folder itself)
    std::env::var_os("GRANBUB_CACHE")
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(".granbub-cache"))
}

#[derive(Debug)]
struct CachedBed {
    /// The bed's cache key ([`bulk_cache_key`]); `None` in a version-2 file.
    key: Option<String>,
    position: Vec<[f64; 3]>,
    radius: Vec<f64>,
    height: f64,
}

/// Magic of the bulk-bed cache files (version 3: with its own cache key and a checksum).
const BED_MAGIC: &[u8; 8] = b"GBBED003";
/// Magic of version 2 (a checksum, no key), still read.
const BED_MAGIC_V2: &[u8; 8] = b"GBBED002";
/// Bytes of the key in a version-3 file (16 hex digits).
const KEY_BYTES: usize = 16;

/// Bytes of a cached bed: magic, the cache key (16 ASCII hex digits), count (u64), height (f64),
/// per particle x, y, z, r (f64), then the FNV-1a 64 checksum (u64) of everything before it (the
/// checksum of the checkpoints, [`granbub_dem::checkpoint::fnv1a`]).
fn encode_bed(bed: &CachedBed) -> Vec<u8> {
    let mut b = Vec::with_capacity(48 + bed.position.len() * 32);
    b.extend_from_slice(BED_MAGIC);
    let mut key = [b'0'; KEY_BYTES];
    if let Some(k) = &bed.key {
        for (d, s) in key.iter_mut().zip(k.bytes()) {
            *d = s;
        }
    }
    b.extend_from_slice(&key);
    b.extend_from_slice(&(bed.position.len() as u64).to_le_bytes());
    b.extend_from_slice(&bed.height.to_le_bytes());
    for (x, r) in bed.position.iter().zip(&bed.radius) {
        for v in x.iter().chain(std::iter::once(r)) {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    let sum = fnv1a(&b);
    b.extend_from_slice(&sum.to_le_bytes());
    b
}

fn save_bed(path: &Path, bed: &CachedBed) -> std::io::Result<()> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d)?;
    }
    write_atomic_bytes(path, &encode_bed(bed))
}

/// Reads a cached bed: `Ok(None)` if there is none, `Err(why)` if the file is damaged (bad
/// magic, truncated, checksum mismatch, non-finite values).
fn decode_bed(b: &[u8]) -> Result<CachedBed, String> {
    if b.len() < 8 || &b[..7] != b"GBBED00" {
        return Err("not a granbub bulk-bed cache file (bad magic)".into());
    }
    let head = match &b[..8] {
        m if m == BED_MAGIC => 8 + KEY_BYTES,
        m if m == BED_MAGIC_V2 => 8,
        m => {
            return Err(format!(
                "an older cache format ({}), without a checksum",
                String::from_utf8_lossy(m)
            ))
        }
    };
    if b.len() < head + 24 {
        return Err(format!("truncated ({} bytes)", b.len()));
    }
    let key = (head > 8).then(|| String::from_utf8_lossy(&b[8..head]).into_owned());
    let n = u64::from_le_bytes(b[head..head + 8].try_into().unwrap());
    let expected = n
        .checked_mul(32)
        .and_then(|x| x.checked_add(head as u64 + 24))
        .unwrap_or(u64::MAX);
    if b.len() as u64 != expected {
        return Err(format!(
            "truncated or padded ({} bytes, {expected} expected for {n} particles)",
            b.len()
        ));
    }
    let n = n as usize;
    let body = b.len() - 8;
    let sum = u64::from_le_bytes(b[body..].try_into().unwrap());
    if fnv1a(&b[..body]) != sum {
        return Err("damaged (checksum mismatch)".into());
    }
    let f = |o: usize| f64::from_le_bytes(b[o..o + 8].try_into().unwrap());
    let height = f(head + 8);
    let mut position = Vec::with_capacity(n);
    let mut radius = Vec::with_capacity(n);
    for k in 0..n {
        let o = head + 16 + 32 * k;
        let x = [f(o), f(o + 8), f(o + 16)];
        let r = f(o + 24);
        if !(x.iter().all(|v| v.is_finite()) && r.is_finite() && r > 0.0) {
            return Err(format!("particle {k} is not finite"));
        }
        position.push(x);
        radius.push(r);
    }
    if !(height.is_finite() && height > 0.0) {
        return Err(format!("bed height {height:e} is not usable"));
    }
    Ok(CachedBed {
        key,
        position,
        radius,
        height,
    })
}

/// Whether a cached bed is the bed of `case` (key `key`): its own key where the file has one,
/// and its geometry: every particle inside the box, radii within the bulk's size classes, and
/// the settled height within 15 % of `geometry.fill_height`. `Err(why)` names the difference.
fn bed_fits(bed: &CachedBed, case: &Case, key: &str) -> Result<(), String> {
    if let Some(k) = &bed.key {
        if k != key {
            return Err(format!("it holds the bed of key {k}, not {key}"));
        }
    }
    let g = &case.geometry;
    let fill = g.fill_height;
    if (bed.height - fill).abs() > 0.15 * fill {
        return Err(format!(
            "its bed height {:.4} m does not fit geometry.fill_height = {fill} m",
            bed.height
        ));
    }
    let d = case.bulk_distribution();
    let (rmin, rmax) = (0.5 * d.min_diameter(), 0.5 * d.max_diameter());
    let tol = 1e-9;
    for (k, (x, &r)) in bed.position.iter().zip(&bed.radius).enumerate() {
        if r < rmin * (1.0 - tol) || r > rmax * (1.0 + tol) {
            return Err(format!(
                "particle {k} has radius {r:e} m, outside the bulk's {rmin:e}-{rmax:e} m"
            ));
        }
        let inside = x[0] >= -tol
            && x[0] <= g.width + tol
            && x[2] >= -tol
            && x[2] <= g.depth + tol
            && x[1] >= -tol
            && x[1] <= g.fill_height + g.freeboard + tol;
        if !inside {
            return Err(format!(
                "particle {k} at ({:.4}, {:.4}, {:.4}) m lies outside the box {} × {} × {} m",
                x[0],
                x[1],
                x[2],
                g.width,
                g.fill_height + g.freeboard,
                g.depth
            ));
        }
    }
    Ok(())
}

fn load_bed(path: &Path) -> Result<Option<CachedBed>, String> {
    match std::fs::read(path) {
        Ok(b) => decode_bed(&b).map(Some),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e.to_string()),
    }
}

/// Mean particle speed below which a bed counts as settled here \[m/s\]: 5 mm/s (the vibrated,
/// aerated run that follows stirs the bed far more; `granbub_dem::bed`'s default is 1 mm/s, which
/// costs several times more steps on these soft, weakly damped spheres).
pub const SETTLED_SPEED: f64 = 5e-3;

/// Largest particle speed while a bed settles \[m/s\] ([`SettleOptions::speed_limit`]). The
/// inserted lattice is 1.76 times as high as the packed bed, so a particle falls 0.43 of its
/// starting height: from the top of a 60 mm bed (the demo) 45 mm, reaching 0.94 m/s, which the
/// limit leaves alone; from the top of the paper's 250 mm bed 190 mm, reaching 1.9 m/s, where
/// impacts on the bed overlapped by 25 % of a radius (the blow-up guard) before the limit. At
/// 1.2 m/s a head-on Hertz impact of two bulk spheres overlaps by 14 % of a radius.
pub const SETTLE_SPEED_LIMIT: f64 = 1.2;

fn settle_options(p: &Particles) -> SettleOptions {
    let n = p.len().max(1);
    SettleOptions {
        ke_threshold: Some(0.5 * p.total_mass() / n as f64 * SETTLED_SPEED * SETTLED_SPEED),
        max_steps: 400_000.max(50 * n as u64).min(2_000_000),
        speed_limit: Some(SETTLE_SPEED_LIMIT),
        ..Default::default()
    }
}

/// `, N velocities limited to V m/s` where the speed limit acted, else nothing (the tail of a
/// settling line's list).
fn limited_text(limited: u64, limit: Option<f64>) -> String {
    match limit {
        Some(v) if limited > 0 => format!(", {limited} velocities limited to {v} m/s"),
        _ => String::new(),
    }
}

/// Seconds of wall time between two progress lines while a bed settles.
pub const SETTLE_PROGRESS_SECONDS: f64 = 10.0;

/// Settles like [`settle`], in pieces of `check_every` steps (the same steps and checks, so the
/// same bits), looking at `stop` between them (`Ok(None)` when a signal number was stored there)
/// and logging progress every [`SETTLE_PROGRESS_SECONDS`]: steps, simulated time, the mean
/// kinetic energy per particle against the threshold, and an ETA from the energy's recent
/// exponential decay rate.
fn settle_or_stop(
    sys: &mut DemSystem,
    opts: &SettleOptions,
    stop: Option<&AtomicUsize>,
    what: &str,
    log: &mut dyn FnMut(&str),
) -> Result<Option<SettleReport>, DemError> {
    settle_with_progress(sys, opts, stop, what, log, SETTLE_PROGRESS_SECONDS)
}

fn settle_with_progress(
    sys: &mut DemSystem,
    opts: &SettleOptions,
    stop: Option<&AtomicUsize>,
    what: &str,
    log: &mut dyn FnMut(&str),
    every: f64,
) -> Result<Option<SettleReport>, DemError> {
    let piece = SettleOptions {
        max_steps: opts.check_every,
        ..*opts
    };
    let clock = std::time::Instant::now();
    let mut last_line = 0.0;
    // (wall seconds, ln KE) at the previous progress line, for the decay rate
    let mut previous: Option<(f64, f64)> = None;
    let mut steps = 0;
    let mut limited = 0;
    loop {
        if stop.is_some_and(|s| s.load(Ordering::SeqCst) != 0) {
            return Ok(None);
        }
        match settle_counted(sys, &piece, &mut limited) {
            Ok(mut r) => {
                r.steps += steps;
                return Ok(Some(r));
            }
            Err(DemError::NotSettled { ke, threshold, .. }) => {
                steps += opts.check_every;
                if steps >= opts.max_steps {
                    return Err(DemError::NotSettled {
                        steps,
                        ke,
                        threshold,
                    });
                }
                let wall = clock.elapsed().as_secs_f64();
                if wall - last_line >= every {
                    let now = (wall, ke.max(1e-300).ln());
                    let eta = previous
                        .map(|(w0, l0)| (l0 - now.1) / (now.0 - w0))
                        .filter(|rate| *rate > 0.0)
                        .map(|rate| (now.1 - threshold.ln()) / rate);
                    log(&format!(
                        "settling {what}: {steps} steps (t = {:.3} s), kinetic energy per particle {ke:.2e} J, {:.1}x the threshold {threshold:.2e} J{}, {}",
                        sys.time(),
                        ke / threshold,
                        limited_text(limited, opts.speed_limit),
                        match eta {
                            Some(e) => format!("ETA ~{e:.0} s"),
                            None => "ETA unknown (energy not falling yet)".into(),
                        }
                    ));
                    previous = Some(now);
                    last_line = wall;
                }
            }
            Err(e) => return Err(e),
        }
    }
}

/// The settled bulk bed of a case (from the cache, or built, settled and cached).
/// Returns the bulk particles, the settled height and whether the cache was hit.
pub fn settled_bulk_bed(
    case: &Case,
    cache_dir: &Path,
    threads: Option<usize>,
    log: &mut dyn FnMut(&str),
) -> Result<(Particles, f64, bool, String), DemError> {
    settled_bulk_bed_or_stop(case, cache_dir, threads, log, None).map(|r| r.expect("no stop flag"))
}

/// [`settled_bulk_bed`] that stops (`Ok(None)`, nothing cached) when `stop` holds a signal.
/// A damaged cache file (checksum, length, magic) is reported with a warning and rebuilt.
pub fn settled_bulk_bed_or_stop(
    case: &Case,
    cache_dir: &Path,
    threads: Option<usize>,
    log: &mut dyn FnMut(&str),
    stop: Option<&AtomicUsize>,
) -> Result<Option<(Particles, f64, bool, String)>, DemError> {
    let key = bulk_cache_key(case);
    let path = bulk_cache_path(cache_dir, &key);
    let rho = case.bulk.density;
    let loaded = load_bed(&path).and_then(|b| match b {
        Some(bed) => bed_fits(&bed, case, &key)
            .map(|()| Some(bed))
            .map_err(|why| format!("not the bed of this case: {why}")),
        None => Ok(None),
    });
    match loaded {
        Ok(Some(bed)) => {
            let mut p = Particles::new();
            for (x, r) in bed.position.iter().zip(&bed.radius) {
                p.push(*x, *r, rho, 0, BULK);
            }
            log(&format!(
                "bulk bed from cache {} ({} particles)",
                path.display(),
                p.len()
            ));
            return Ok(Some((p, bed.height, true, key)));
        }
        Ok(None) => {}
        Err(why) => log(&format!(
            "warning: bulk-bed cache {}: {why}; not used, rebuilding it",
            path.display()
        )),
    }
    let c = container(case);
    let spec = BedSpec {
        fill: Fill::Height(case.geometry.fill_height),
        distribution: case.bulk_distribution(),
        density: rho,
        material: 0,
        phase: BULK,
        seed: case.seed,
        initial_speed: 0.05,
    };
    let p = insert_lattice(&spec, &c)?;
    log(&format!("settling the bulk bed: {} particles", p.len()));
    let mats = MaterialTable::new(vec![case.material(rho)])?;
    let tr = DemSystem::smallest_rayleigh_time(&p, &mats);
    let dt = case.settle_rayleigh_fraction() * tr;
    let mut sys = DemSystem::new(p, mats, c, dem_config(case, dt, threads))?;
    let opts = settle_options(&sys.particles);
    let Some(rep) = settle_or_stop(&mut sys, &opts, stop, "the bulk bed", log)? else {
        return Ok(None);
    };
    log(&format!(
        "bulk bed settled in {} steps: height {:.4} m, solid fraction {:.3}{}",
        rep.steps,
        rep.packed_height,
        rep.solid_fraction,
        limited_text(rep.speed_limited, opts.speed_limit)
    ));
    let bed = CachedBed {
        key: Some(key.clone()),
        position: sys.particles.position.clone(),
        radius: sys.particles.radius.clone(),
        height: rep.packed_height,
    };
    if let Err(e) = save_bed(&path, &bed) {
        log(&format!(
            "warning: cannot cache the bulk bed at {}: {e}",
            path.display()
        ));
    }
    let mut p = Particles::new();
    for (x, r) in bed.position.iter().zip(&bed.radius) {
        p.push(*x, *r, rho, 0, BULK);
    }
    Ok(Some((p, bed.height, false, key)))
}

/// The cuboid \[x0, x1\] × \[y0, y1\] (full depth) of the cluster.
pub fn cuboid(case: &Case) -> ([f64; 2], [f64; 2]) {
    let w = case.geometry.width;
    let wc = case.cluster.width;
    let y0 = case.cluster.bottom_offset;
    ([0.5 * (w - wc), 0.5 * (w + wc)], [y0, y0 + wc])
}

fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// Cuts the cuboid out of the bulk and fills it with cluster particles at the removed packing:
/// random positions, then geometric overlap removal (Jacobi pushes, bulk fixed, depth walls) until
/// no cluster overlap δ/R exceeds the worst bulk overlap in the cuboid's height band (at least
/// [`MIN_OVERLAP_TARGET`]); if it jams (200 sweeps), the worst 2 % are removed and it continues.
/// Larger cluster particles (d* > 1) then pack looser than the bulk they replace, mostly by the
/// wall effect of the 10 mm depth (φ ≈ 0.50-0.54 for d* = 1.5-1.75 against the bulk's 0.60).
/// Returns (particles, removed bulk, bulk φ in the cuboid, cluster φ).
pub fn insert_cluster(
    bulk_all: Particles,
    case: &Case,
) -> Result<(Particles, usize, f64, f64), DemError> {
    insert_cluster_or_stop(bulk_all, case, None).map(|r| r.expect("no stop flag"))
}

/// [`insert_cluster`] that stops (`Ok(None)`) between overlap-removal sweeps when `stop` holds a
/// signal number.
pub fn insert_cluster_or_stop(
    bulk_all: Particles,
    case: &Case,
    stop: Option<&AtomicUsize>,
) -> Result<Option<(Particles, usize, f64, f64)>, DemError> {
    let ([x0, x1], [y0, y1]) = cuboid(case);
    let t = case.geometry.depth;
    let vc = (x1 - x0) * (y1 - y0) * t;
    let inside = |x: &[f64; 3]| x[0] >= x0 && x[0] < x1 && x[1] >= y0 && x[1] < y1;
    // Target: the worst overlap of the settled bulk in the cuboid's height band.
    let ov_bulk = overlap_ratios(&bulk_all.position, &bulk_all.radius);
    let band_max = (0..bulk_all.len())
        .filter(|&i| {
            let x = &bulk_all.position[i];
            x[1] >= y0 && x[1] < y1 && !inside(x)
        })
        .map(|i| ov_bulk[i])
        .fold(0.0, f64::max);
    let target = band_max.max(MIN_OVERLAP_TARGET);
    let keep: Vec<bool> = bulk_all.position.iter().map(|x| !inside(x)).collect();
    let removed = keep.iter().filter(|k| !**k).count();
    let removed_vol: f64 = (0..bulk_all.len())
        .filter(|&i| !keep[i])
        .map(|i| sphere_volume(bulk_all.radius[i]))
        .sum();
    let phi_b = removed_vol / vc;
    let mut p = bulk_all;
    p.retain(|i| keep[i]);
    let dist = case.cluster_distribution();
    let n_target = (phi_b * vc / dist.mean_volume()).round() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(case.seed ^ 0x005e_edc1_u64);
    let mut diam = dist.sample(n_target, &mut rng);
    // Cluster positions: random in the cuboid (centres at least R from the depth walls).
    let mut pos: Vec<[f64; 3]> = diam
        .iter()
        .map(|d| {
            let r = 0.5 * d;
            [
                rng.gen_range(x0 + 0.5 * r..x1 - 0.5 * r),
                rng.gen_range(y0 + 0.5 * r..y1 - 0.5 * r),
                rng.gen_range(r..t - r),
            ]
        })
        .collect();
    // Fixed bulk neighbours of the cuboid.
    let margin = 2.0 * case.bulk_distribution().max_diameter() + dist.max_diameter();
    let fixed: Vec<usize> = (0..p.len())
        .filter(|&i| {
            let x = p.position[i];
            x[0] > x0 - margin && x[0] < x1 + margin && x[1] > y0 - margin && x[1] < y1 + margin
        })
        .collect();
    let mut removals = 0;
    loop {
        let Some((converged, worst)) =
            push_apart(&mut pos, &diam, &p, &fixed, t, 200, target, stop)
        else {
            return Ok(None);
        };
        if converged || removals >= 40 || pos.is_empty() {
            break;
        }
        // Jammed: drop the worst 2 % and go on.
        let k = (pos.len() / 50).max(1);
        let mut order: Vec<usize> = (0..pos.len()).collect();
        order.sort_by(|&a, &b| worst[b].partial_cmp(&worst[a]).unwrap());
        let mut drop = vec![false; pos.len()];
        for &i in order.iter().take(k) {
            drop[i] = true;
        }
        let mut k2 = 0;
        pos.retain(|_| {
            k2 += 1;
            !drop[k2 - 1]
        });
        let mut k3 = 0;
        diam.retain(|_| {
            k3 += 1;
            !drop[k3 - 1]
        });
        removals += 1;
    }
    let rho_c = case.cluster_density();
    let mut vol = 0.0;
    for (x, d) in pos.iter().zip(&diam) {
        p.push(*x, 0.5 * d, rho_c, 1, CLUSTER);
        vol += sphere_volume(0.5 * d);
    }
    for (k, id) in p.id.iter_mut().enumerate() {
        *id = k as u32;
    }
    Ok(Some((p, removed, phi_b, vol / vc)))
}

/// Jacobi overlap removal of the movable spheres `pos` (diameters `diam`) against each other, the
/// fixed bulk spheres `fixed` and the depth walls z = 0, T, until no overlap exceeds `target` × the
/// smaller radius. Returns (converged, worst δ/R of each movable sphere), or None when `stop`
/// holds a signal number (looked at before every sweep).
#[allow(clippy::too_many_arguments)]
fn push_apart(
    pos: &mut [[f64; 3]],
    diam: &[f64],
    bulk: &Particles,
    fixed: &[usize],
    depth: f64,
    max_iter: usize,
    target: f64,
    stop: Option<&AtomicUsize>,
) -> Option<(bool, Vec<f64>)> {
    let n = pos.len();
    let nf = fixed.len();
    let mut all_r: Vec<f64> = diam.iter().map(|d| 0.5 * d).collect();
    all_r.extend(fixed.iter().map(|&i| bulk.radius[i]));
    let idx: Vec<usize> = (0..n + nf).collect();
    let mut worst = vec![0.0; n];
    for _ in 0..max_iter {
        if stop.is_some_and(|s| s.load(Ordering::SeqCst) != 0) {
            return None;
        }
        let mut all_pos: Vec<[f64; 3]> = pos.to_vec();
        all_pos.extend(fixed.iter().map(|&i| bulk.position[i]));
        let mut disp = vec![[0.0f64; 3]; n];
        worst.iter_mut().for_each(|w| *w = 0.0);
        let mut max_ratio: f64 = 0.0;
        for pr in pairs_within(&all_pos, &all_r, &idx, 0.0) {
            let (i, j) = (pr.i, pr.j);
            if i >= n && j >= n {
                continue;
            }
            let ov = -pr.surface_distance;
            let mut d = [0.0; 3];
            for k in 0..3 {
                d[k] = all_pos[i][k] - all_pos[j][k];
            }
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-12);
            let ratio = ov / all_r[i].min(all_r[j]);
            max_ratio = max_ratio.max(ratio);
            let share = if i < n && j < n { 0.5 } else { 1.0 };
            for k in 0..3 {
                let s = share * ov * d[k] / len;
                if i < n {
                    disp[i][k] += s;
                }
                if j < n {
                    disp[j][k] -= s;
                }
            }
            if i < n {
                worst[i] = f64::max(worst[i], ratio);
            }
            if j < n {
                worst[j] = f64::max(worst[j], ratio);
            }
        }
        for i in 0..n {
            let r = all_r[i];
            for k in 0..3 {
                pos[i][k] += 0.6 * disp[i][k];
            }
            // depth walls
            if pos[i][2] < r {
                max_ratio = max_ratio.max((r - pos[i][2]) / r);
                pos[i][2] = r;
            }
            if pos[i][2] > depth - r {
                max_ratio = max_ratio.max((pos[i][2] - depth + r) / r);
                pos[i][2] = depth - r;
            }
        }
        if max_ratio <= target {
            return Some((true, worst));
        }
    }
    Some((false, worst))
}

/// The prepared bed: bulk + cluster, settled together; the overlap criterion checked.
pub fn prepare(
    case: &Case,
    cache_dir: &Path,
    threads: Option<usize>,
    log: &mut dyn FnMut(&str),
) -> Result<(DemSystem, PrepareReport), DemError> {
    prepare_or_stop(case, cache_dir, threads, log, None).map(|r| r.expect("no stop flag"))
}

/// [`prepare`] that stops promptly (`Ok(None)`; a bulk bed not yet settled is discarded, not
/// cached) when a signal number is stored in `stop` (SIGINT, SIGTERM).
pub fn prepare_or_stop(
    case: &Case,
    cache_dir: &Path,
    threads: Option<usize>,
    log: &mut dyn FnMut(&str),
    stop: Option<&AtomicUsize>,
) -> Result<Option<(DemSystem, PrepareReport)>, DemError> {
    let Some((bulk, height, hit, key)) =
        settled_bulk_bed_or_stop(case, cache_dir, threads, log, stop)?
    else {
        return Ok(None);
    };
    log("inserting the cluster");
    let Some((p, removed, phi_b, phi_c)) = insert_cluster_or_stop(bulk, case, stop)? else {
        return Ok(None);
    };
    let n_c = p.phase.iter().filter(|&&ph| ph == CLUSTER).count();
    log(&format!(
        "cluster: {removed} bulk particles removed (φ = {phi_b:.3}), {n_c} cluster particles inserted (φ = {phi_c:.3})"
    ));
    let (oc_inserted, ob) = overlap_check(&p, case);
    let met = oc_inserted <= OVERLAP_TOLERANCE * ob.max(MIN_OVERLAP_TARGET) + 1e-12;
    log(&format!(
        "inserted: worst cluster overlap δ/R = {oc_inserted:.4}, bulk at the same depth {ob:.4}{}",
        if met { " (ok)" } else { " (NOT met)" }
    ));
    let mats = materials(case)?;
    let mut sys = DemSystem::new(
        p,
        mats,
        container(case),
        dem_config(case, case.dt(), threads),
    )?;
    let opts = settle_options(&sys.particles);
    let Some(rep) = settle_or_stop(&mut sys, &opts, stop, "the bed with the cluster", log)? else {
        return Ok(None);
    };
    let steps = rep.steps;
    let (oc, ob_settled) = overlap_check(&sys.particles, case);
    log(&format!(
        "relaxed under gravity in {steps} steps: worst cluster overlap δ/R = {oc:.4} (bulk at the same depth {ob_settled:.4})"
    ));
    for v in sys.particles.velocity.iter_mut() {
        *v = [0.0; 3];
    }
    for w in sys.particles.omega.iter_mut() {
        *w = [0.0; 3];
    }
    let report = PrepareReport {
        cache_key: key,
        cache_hit: hit,
        bulk_particles: sys.particles.len() - n_c,
        cluster_particles: n_c,
        removed_bulk: removed,
        bed_height: height,
        cuboid_solid_fraction_bulk: phi_b,
        cuboid_solid_fraction_cluster: phi_c,
        max_overlap_cluster_inserted: oc_inserted,
        max_overlap_cluster: oc,
        max_overlap_bulk_same_depth: ob,
        overlap_criterion_met: met,
        relax_steps: steps,
    };
    Ok(Some((sys, report)))
}

/// Worst δ/min(R) of the cluster particles and of the bulk particles in the cuboid's height band.
pub fn overlap_check(p: &Particles, case: &Case) -> (f64, f64) {
    let ov = overlap_ratios(&p.position, &p.radius);
    let (_, [y0, y1]) = cuboid(case);
    let mut oc: f64 = 0.0;
    let mut ob: f64 = 0.0;
    for i in 0..p.len() {
        if p.phase[i] == CLUSTER {
            oc = oc.max(ov[i]);
        } else if p.position[i][1] >= y0 && p.position[i][1] < y1 {
            ob = ob.max(ov[i]);
        }
    }
    (oc, ob)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_damaged_bed_cache_is_refused_with_the_reason() {
        let bed = CachedBed {
            key: Some("0123456789abcdef".into()),
            position: vec![[0.001, 0.002, 0.003], [0.004, 0.005, 0.006]],
            radius: vec![5e-4, 6e-4],
            height: 0.02,
        };
        let b = encode_bed(&bed);
        let back = decode_bed(&b).unwrap();
        assert_eq!(back.position, bed.position);
        assert_eq!(back.radius, bed.radius);
        assert_eq!(back.height, bed.height);
        assert_eq!(back.key, bed.key);
        // one flipped bit anywhere: checksum mismatch
        for i in [16, 34, b.len() / 2, b.len() - 1] {
            let mut d = b.clone();
            d[i] ^= 0x08;
            let e = decode_bed(&d)
                .err()
                .unwrap_or_else(|| panic!("bit at {i} accepted"));
            assert!(e.contains("checksum"), "{i}: {e}");
        }
        // truncated, random bytes of the right length, an older format, another file
        let e = decode_bed(&b[..b.len() - 5]).unwrap_err();
        assert!(e.contains("truncated"), "{e}");
        let mut r = b.clone();
        for (k, x) in r.iter_mut().enumerate().skip(32) {
            *x = (k as u8).wrapping_mul(151).wrapping_add(7);
        }
        assert!(decode_bed(&r).unwrap_err().contains("checksum"));
        let mut old = b[..b.len() - 8].to_vec();
        old[..8].copy_from_slice(b"GBBED001");
        assert!(decode_bed(&old).unwrap_err().contains("older cache format"));
        assert!(decode_bed(b"PK\x03\x04").unwrap_err().contains("bad magic"));
        // a missing file is no error (the bed is built), a damaged one is
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bulk-x.bin");
        assert!(load_bed(&path).unwrap().is_none());
        std::fs::write(&path, &b[..40]).unwrap();
        assert!(load_bed(&path).unwrap_err().contains("truncated"));
    }
}

#[cfg(test)]
mod settle_tests {
    use super::*;
    use granbub_dem::bed::settle;
    use granbub_dem::benchmark::bed_container;
    use granbub_dem::distribution::SizeDistribution;
    use granbub_dem::material::Material;

    #[test]
    fn settling_in_pieces_reports_progress_and_gives_the_same_bits() {
        let c = bed_container(600, None);
        let spec = BedSpec {
            fill: Fill::Count(600),
            distribution: SizeDistribution::paper(1.16e-3),
            density: 6000.0,
            material: 0,
            phase: BULK,
            seed: 2,
            initial_speed: 0.05,
        };
        let p = insert_lattice(&spec, &c).unwrap();
        let mats = MaterialTable::new(vec![Material::paper_bulk()]).unwrap();
        let tr = DemSystem::smallest_rayleigh_time(&p, &mats);
        let config = || DemConfig {
            time_step: TimeStep::Fixed(0.15 * tr),
            threads: Some(1),
            ..Default::default()
        };
        let mut a = DemSystem::new(p.clone(), mats.clone(), c.clone(), config()).unwrap();
        let mut b = DemSystem::new(p, mats, c, config()).unwrap();
        let opts = settle_options(&a.particles);
        let whole = settle(&mut a, &opts).unwrap();
        let mut lines = Vec::new();
        let pieces = settle_with_progress(
            &mut b,
            &opts,
            None,
            "the test bed",
            &mut |l| lines.push(l.to_string()),
            0.0,
        )
        .unwrap()
        .unwrap();
        assert_eq!(whole, pieces);
        assert_eq!(a.state_hash(), b.state_hash());
        assert_eq!(lines.len() as u64, whole.steps / opts.check_every - 1);
        assert!(
            lines[0].starts_with("settling the test bed: 500 steps"),
            "{}",
            lines[0]
        );
        assert!(
            lines.iter().all(|l| l.contains("x the threshold")),
            "{lines:?}"
        );
        assert!(lines.iter().any(|l| l.contains("ETA ~")), "{lines:?}");
    }
}

#[cfg(test)]
mod cache_identity_tests {
    use super::*;

    /// Another bed copied under a cache name is not used: a version-3 file names its own key,
    /// and every file's geometry is held to the case (box, size classes, fill height).
    #[test]
    fn a_bed_of_another_case_is_refused() {
        let case = Case::builtin("demo").unwrap();
        let key = bulk_cache_key(&case);
        let g = &case.geometry;
        let r = 0.5 * case.bulk.diameter;
        let good = CachedBed {
            key: Some(key.clone()),
            position: vec![[0.5 * g.width, 0.5 * g.fill_height, 0.5 * g.depth]],
            radius: vec![r],
            height: g.fill_height,
        };
        assert_eq!(bed_fits(&good, &case, &key), Ok(()));
        let v2 = CachedBed { key: None, ..good };
        assert_eq!(bed_fits(&v2, &case, &key), Ok(()));
        let other_key = CachedBed {
            key: Some("0000000000000000".into()),
            position: v2.position.clone(),
            radius: v2.radius.clone(),
            height: v2.height,
        };
        assert!(bed_fits(&other_key, &case, &key)
            .unwrap_err()
            .contains("key"));
        // the example: a bed 0.0206 m high against fill_height 0.015
        let tall = CachedBed {
            key: None,
            height: 1.37 * g.fill_height,
            ..other_key
        };
        assert!(bed_fits(&tall, &case, &key).unwrap_err().contains("height"));
        let outside = CachedBed {
            key: None,
            position: vec![[2.0 * g.width, 0.01, 0.005]],
            radius: vec![r],
            height: g.fill_height,
        };
        assert!(bed_fits(&outside, &case, &key)
            .unwrap_err()
            .contains("outside"));
        let big = CachedBed {
            key: None,
            position: vec![[0.5 * g.width, 0.01, 0.5 * g.depth]],
            radius: vec![3.0 * r],
            height: g.fill_height,
        };
        assert!(bed_fits(&big, &case, &key).unwrap_err().contains("radius"));
    }
}
