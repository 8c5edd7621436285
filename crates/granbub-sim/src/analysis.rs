//! Cluster metrics per frame (the observables of section 5 and Figs. 1, 5), and `cluster.csv`.
//!
//! For the cluster particles (phase 1) of one frame:
//! - centroid (x̄, ȳ) and mean vertical velocity v̄_y;
//! - extents: x and y 5-95 % quantile ranges; aspect ratio = y extent / x extent;
//!   `y_top`/`y_bottom` = 95 %/5 % height quantiles;
//! - coherence: share of cluster particles in the largest connected group, two particles being
//!   connected when their surfaces are closer than [`GAP_FRACTION`] × mean d_c;
//! - fragments: connected groups holding at least max(3, 1 %) of the cluster particles;
//! - cone: x 5-95 % widths of the top and bottom quarters (by height) of the largest group;
//! - body: the largest group (the "coherent body" of section 5); its centroid height;
//! - trail share: cluster particles outside the body, in groups smaller than a fragment, below
//!   the body's 5 % height quantile (the "trail of particles" a rising bubble leaves behind);
//! - fragment share: cluster particles in other groups of fragment size (a broken-up cluster);
//! - lead width: x 5-95 % width of the leading part, the top [`LEAD_FRACTION`] of all cluster
//!   particles by height (a rising finger's "thin stream");
//! - with gas (set by the run loop, NaN otherwise): the void fractions ε_c of the cluster cells
//!   and ε_b of the bulk cells beside the cluster, U* = |ε u|/U averaged over the cluster cells
//!   (volume mean) and along the horizontal line through the cluster centre (Fig. 2d's line);
//!   the centroid's rise speed over the last vibration period.

use crate::contacts::{components, pairs_within};
use crate::prepare::CLUSTER;
use serde::{Deserialize, Serialize};

/// Connection gap of the coherence metric, as a fraction of the mean cluster diameter.
pub const GAP_FRACTION: f64 = 0.25;

/// Share of the cluster particles (the highest ones) that form the leading part whose width
/// tells a thin rising finger from a wide bubble cap.
pub const LEAD_FRACTION: f64 = 0.2;

/// Smallest group that counts as a fragment: max(3, 1 % of the cluster particles).
pub fn fragment_size(n_cluster: usize) -> usize {
    3usize.max(n_cluster.div_ceil(100))
}

/// Metrics of one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct FrameMetrics {
    /// Simulated time \[s\].
    pub time: f64,
    /// Centroid x̄ of the cluster particles \[m\].
    pub centroid_x: f64,
    /// Centroid height ȳ of the cluster particles \[m\].
    pub centroid_y: f64,
    /// Mean vertical velocity v̄_y of the cluster particles \[m/s\].
    pub velocity_y: f64,
    /// x extent: 5-95 % quantile range \[m\].
    pub extent_x: f64,
    /// y extent: 5-95 % quantile range \[m\].
    pub extent_y: f64,
    /// Aspect ratio: y extent / x extent.
    pub aspect_ratio: f64,
    /// 95 % height quantile y_top \[m\] (the tip).
    pub y_top: f64,
    /// 5 % height quantile y_bottom \[m\] (the base).
    pub y_bottom: f64,
    /// Share of the cluster particles in the largest connected group ([`GAP_FRACTION`]).
    pub coherence: f64,
    /// Connected groups of at least [`fragment_size`] particles.
    pub fragments: usize,
    /// x 5-95 % width of the top quarter (by height) of the largest group \[m\].
    pub top_width: f64,
    /// x 5-95 % width of the bottom quarter (by height) of the largest group \[m\].
    pub bottom_width: f64,
    /// Share of the cluster particles in the trail below the body (see the module docs).
    pub trail_share: f64,
    /// Bed surface height \[m\] (mean column top of the bulk), NaN if unknown.
    pub bed_surface: f64,
    /// Mean U* = |ε u|/U over the gas cells inside the cluster, NaN without gas.
    pub u_c_star: f64,
    /// Centroid height of the body (the largest connected group) \[m\].
    pub body_centroid_y: f64,
    /// x 5-95 % width of the top [`LEAD_FRACTION`] of the cluster particles by height \[m\].
    pub lead_width: f64,
    /// Share of the cluster particles in groups of fragment size other than the body.
    pub fragment_share: f64,
    /// Void fraction of the gas cells inside the cluster (ε_c), NaN without gas.
    pub eps_cluster: f64,
    /// Void fraction of the bulk cells beside the cluster (ε_b), NaN without gas.
    pub eps_bulk: f64,
    /// U* = |ε u|/U on the cluster's cells of the horizontal line (gas-cell row) through the
    /// cluster centroid, averaged over depth (Fig. 2d, 3a); NaN without gas.
    pub u_c_star_line: f64,
    /// Centroid rise speed dȳ/dt over the last vibration period (or since the first frame)
    /// \[m/s\]; NaN on the first frame.
    pub rise_speed: f64,
}

/// The gas in two parts of the bed at one frame of a coupled run (`gas_parts.csv`): in the
/// cells of the cluster's leading part (those holding the centre of one of its highest
/// [`LEAD_FRACTION`] of particles) and in the bulk cells beneath the cluster (one W_c below its
/// base, within its 5-95 % x-extent). The paper's section 5 explains a rising finger by the gas
/// that fluidizes its leading part and a stagnant cone by the bulk beneath it that its load keeps
/// from fluidizing; these are the two measurements, frame by frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartsFrame {
    /// Simulated time \[s\].
    pub time: f64,
    /// Mean U* = |ε u|/U over the cluster cells of the leading part.
    pub u_lead_star: f64,
    /// Mean ε of those cells.
    pub eps_lead: f64,
    /// Mean U* over the bulk cells beneath the cluster.
    pub u_below_star: f64,
    /// Mean ε of those cells.
    pub eps_below: f64,
}

impl PartsFrame {
    /// Numbers per frame in a checkpoint's table.
    pub const WIDTH: usize = 5;

    /// The numbers in table order.
    pub fn values(&self) -> [f64; Self::WIDTH] {
        [
            self.time,
            self.u_lead_star,
            self.eps_lead,
            self.u_below_star,
            self.eps_below,
        ]
    }

    /// From [`Self::values`] (`v` holds [`Self::WIDTH`] numbers).
    pub fn from_values(v: &[f64]) -> Self {
        PartsFrame {
            time: v[0],
            u_lead_star: v[1],
            eps_lead: v[2],
            u_below_star: v[3],
            eps_below: v[4],
        }
    }
}

/// q-quantile (0..1) of `v` by linear interpolation (sorts a copy).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let x = q * (s.len() - 1) as f64;
    let i = x.floor() as usize;
    let f = x - i as f64;
    if i + 1 < s.len() {
        s[i] * (1.0 - f) + s[i + 1] * f
    } else {
        s[i]
    }
}

fn width(xs: &[f64]) -> f64 {
    if xs.len() < 2 {
        0.0
    } else {
        quantile(xs, 0.95) - quantile(xs, 0.05)
    }
}

/// Metrics of the cluster particles (phase [`CLUSTER`]) of one frame.
pub fn cluster_metrics(
    time: f64,
    position: &[[f64; 3]],
    radius: &[f64],
    phase: &[u8],
    velocity: Option<&[[f64; 3]]>,
) -> FrameMetrics {
    let idx: Vec<usize> = (0..position.len())
        .filter(|&i| phase[i] == CLUSTER)
        .collect();
    let n = idx.len();
    let mut m = FrameMetrics {
        time,
        bed_surface: f64::NAN,
        u_c_star: f64::NAN,
        body_centroid_y: f64::NAN,
        lead_width: f64::NAN,
        eps_cluster: f64::NAN,
        eps_bulk: f64::NAN,
        u_c_star_line: f64::NAN,
        rise_speed: f64::NAN,
        ..Default::default()
    };
    if n == 0 {
        return m;
    }
    let xs: Vec<f64> = idx.iter().map(|&i| position[i][0]).collect();
    let ys: Vec<f64> = idx.iter().map(|&i| position[i][1]).collect();
    m.centroid_x = xs.iter().sum::<f64>() / n as f64;
    m.centroid_y = ys.iter().sum::<f64>() / n as f64;
    if let Some(v) = velocity {
        m.velocity_y = idx.iter().map(|&i| v[i][1]).sum::<f64>() / n as f64;
    }
    m.extent_x = width(&xs);
    m.extent_y = width(&ys);
    m.aspect_ratio = if m.extent_x > 0.0 {
        m.extent_y / m.extent_x
    } else {
        f64::INFINITY
    };
    m.y_top = quantile(&ys, 0.95);
    m.y_bottom = quantile(&ys, 0.05);
    let d_mean = 2.0 * idx.iter().map(|&i| radius[i]).sum::<f64>() / n as f64;
    let pairs = pairs_within(position, radius, &idx, GAP_FRACTION * d_mean);
    let mut local = vec![usize::MAX; position.len()];
    for (k, &i) in idx.iter().enumerate() {
        local[i] = k;
    }
    let labels = components(n, pairs.iter().map(|p| (local[p.i], local[p.j])));
    let n_groups = labels.iter().max().map_or(0, |m| m + 1);
    let mut sizes = vec![0usize; n_groups];
    for &l in &labels {
        sizes[l] += 1;
    }
    let (main, &main_size) = sizes
        .iter()
        .enumerate()
        .max_by_key(|(k, s)| (**s, usize::MAX - k))
        .expect("n > 0");
    m.coherence = main_size as f64 / n as f64;
    let min_frag = fragment_size(n);
    m.fragments = sizes.iter().filter(|&&s| s >= min_frag).count();
    let main_ys: Vec<f64> = (0..n)
        .filter(|&k| labels[k] == main)
        .map(|k| ys[k])
        .collect();
    let y25 = quantile(&main_ys, 0.25);
    let y75 = quantile(&main_ys, 0.75);
    let y05 = quantile(&main_ys, 0.05);
    let top: Vec<f64> = (0..n)
        .filter(|&k| labels[k] == main && ys[k] >= y75)
        .map(|k| xs[k])
        .collect();
    let bottom: Vec<f64> = (0..n)
        .filter(|&k| labels[k] == main && ys[k] <= y25)
        .map(|k| xs[k])
        .collect();
    m.top_width = width(&top);
    m.bottom_width = width(&bottom);
    m.body_centroid_y = main_ys.iter().sum::<f64>() / main_ys.len() as f64;
    let small = |k: usize| labels[k] != main && sizes[labels[k]] < min_frag;
    m.trail_share = (0..n).filter(|&k| small(k) && ys[k] < y05).count() as f64 / n as f64;
    m.fragment_share = (0..n)
        .filter(|&k| labels[k] != main && sizes[labels[k]] >= min_frag)
        .count() as f64
        / n as f64;
    let y_lead = quantile(&ys, 1.0 - LEAD_FRACTION);
    let lead: Vec<f64> = (0..n).filter(|&k| ys[k] >= y_lead).map(|k| xs[k]).collect();
    m.lead_width = width(&lead);
    m
}

/// The columns of `cluster.csv` and of the checkpoint's frame table: (name, getter, setter).
type Column = (
    &'static str,
    fn(&FrameMetrics) -> f64,
    fn(&mut FrameMetrics, f64),
);

macro_rules! columns {
    ($($name:ident),* $(,)?) => {
        &[$((
            stringify!($name),
            |m: &FrameMetrics| m.$name as f64,
            |m: &mut FrameMetrics, v: f64| m.$name = v as _,
        )),*]
    };
}

/// Every metric, in the column order of `cluster.csv`.
pub const COLUMNS: &[Column] = columns!(
    time,
    centroid_x,
    centroid_y,
    velocity_y,
    extent_x,
    extent_y,
    aspect_ratio,
    y_top,
    y_bottom,
    coherence,
    fragments,
    top_width,
    bottom_width,
    trail_share,
    bed_surface,
    u_c_star,
    body_centroid_y,
    lead_width,
    fragment_share,
    eps_cluster,
    eps_bulk,
    u_c_star_line,
    rise_speed,
);

/// Number of metrics per frame.
pub const N_COLUMNS: usize = 23;
const _: () = assert!(COLUMNS.len() == N_COLUMNS);

impl FrameMetrics {
    /// The metrics in the order of [`COLUMNS`] (fragments as a number).
    pub fn values(&self) -> [f64; N_COLUMNS] {
        let mut v = [0.0; N_COLUMNS];
        for (k, c) in COLUMNS.iter().enumerate() {
            v[k] = (c.1)(self);
        }
        v
    }

    /// The inverse of [`FrameMetrics::values`]; `v` has at least [`N_COLUMNS`] values.
    pub fn from_values(v: &[f64]) -> Self {
        let mut m = FrameMetrics::default();
        for (k, c) in COLUMNS.iter().enumerate() {
            (c.2)(&mut m, v[k]);
        }
        m
    }
}

/// `cluster.csv`: one header line, one row per frame.
pub fn to_csv(frames: &[FrameMetrics]) -> String {
    let names: Vec<&str> = COLUMNS.iter().map(|c| c.0).collect();
    let mut s = names.join(",");
    s.push('\n');
    for f in frames {
        let row = f.values();
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.6e}")).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

/// Parses `cluster.csv` by its header: columns are found by name, so files with fewer columns
/// (written by an older granbub) read with the missing metrics NaN; an unknown column is an error.
pub fn from_csv(text: &str) -> Result<Vec<FrameMetrics>, String> {
    let mut lines = text.lines();
    let header = lines.next().ok_or("cluster.csv is empty")?;
    let mut index = Vec::new();
    for name in header.split(',').map(str::trim) {
        let k = COLUMNS
            .iter()
            .position(|c| c.0 == name)
            .ok_or_else(|| format!("cluster.csv: unknown column `{name}` in the header"))?;
        index.push(k);
    }
    if !index.contains(&0) {
        return Err("cluster.csv: no `time` column in the header".into());
    }
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Result<Vec<f64>, _> = line.split(',').map(|c| c.trim().parse::<f64>()).collect();
        let v = v.map_err(|e| format!("cluster.csv line {}: {e}", k + 2))?;
        if v.len() != index.len() {
            return Err(format!(
                "cluster.csv line {}: {} columns, expected {}",
                k + 2,
                v.len(),
                index.len()
            ));
        }
        let mut row = [f64::NAN; N_COLUMNS];
        row[10] = 0.0; // fragments
        for (c, &x) in index.iter().zip(&v) {
            row[*c] = x;
        }
        out.push(FrameMetrics::from_values(&row));
    }
    Ok(out)
}
