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
//! - trail share: cluster particles outside the largest group and below its 5 % height quantile.

use crate::contacts::{components, pairs_within};
use crate::prepare::CLUSTER;
use serde::{Deserialize, Serialize};

/// Connection gap of the coherence metric, as a fraction of the mean cluster diameter.
pub const GAP_FRACTION: f64 = 0.25;

/// Metrics of one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct FrameMetrics {
    pub time: f64,
    pub centroid_x: f64,
    pub centroid_y: f64,
    pub velocity_y: f64,
    pub extent_x: f64,
    pub extent_y: f64,
    pub aspect_ratio: f64,
    pub y_top: f64,
    pub y_bottom: f64,
    pub coherence: f64,
    pub fragments: usize,
    pub top_width: f64,
    pub bottom_width: f64,
    pub trail_share: f64,
    /// Bed surface height \[m\] (mean column top of the bulk), NaN if unknown.
    pub bed_surface: f64,
    /// Mean U* = |ε u|/U over the gas cells inside the cluster, NaN without gas.
    pub u_c_star: f64,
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
    let min_frag = 3usize.max(n.div_ceil(100));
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
    m.trail_share = (0..n).filter(|&k| labels[k] != main && ys[k] < y05).count() as f64 / n as f64;
    m
}

impl FrameMetrics {
    /// The metrics in the order of [`CSV_COLUMNS`] (fragments as a number).
    pub fn values(&self) -> [f64; 16] {
        [
            self.time,
            self.centroid_x,
            self.centroid_y,
            self.velocity_y,
            self.extent_x,
            self.extent_y,
            self.aspect_ratio,
            self.y_top,
            self.y_bottom,
            self.coherence,
            self.fragments as f64,
            self.top_width,
            self.bottom_width,
            self.trail_share,
            self.bed_surface,
            self.u_c_star,
        ]
    }

    /// The inverse of [`FrameMetrics::values`]; `v` has at least 16 values.
    pub fn from_values(v: &[f64]) -> Self {
        FrameMetrics {
            time: v[0],
            centroid_x: v[1],
            centroid_y: v[2],
            velocity_y: v[3],
            extent_x: v[4],
            extent_y: v[5],
            aspect_ratio: v[6],
            y_top: v[7],
            y_bottom: v[8],
            coherence: v[9],
            fragments: v[10] as usize,
            top_width: v[11],
            bottom_width: v[12],
            trail_share: v[13],
            bed_surface: v[14],
            u_c_star: v[15],
        }
    }
}

/// Column names of `cluster.csv` (in order).
pub const CSV_COLUMNS: [&str; 16] = [
    "time",
    "centroid_x",
    "centroid_y",
    "velocity_y",
    "extent_x",
    "extent_y",
    "aspect_ratio",
    "y_top",
    "y_bottom",
    "coherence",
    "fragments",
    "top_width",
    "bottom_width",
    "trail_share",
    "bed_surface",
    "u_c_star",
];

/// `cluster.csv`: one header line, one row per frame.
pub fn to_csv(frames: &[FrameMetrics]) -> String {
    let mut s = CSV_COLUMNS.join(",");
    s.push('\n');
    for f in frames {
        let row = f.values();
        let cells: Vec<String> = row.iter().map(|v| format!("{v:.6e}")).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

/// Parses `cluster.csv` (as written by [`to_csv`]).
pub fn from_csv(text: &str) -> Result<Vec<FrameMetrics>, String> {
    let mut lines = text.lines();
    let header = lines.next().ok_or("cluster.csv is empty")?;
    if header.split(',').collect::<Vec<_>>() != CSV_COLUMNS {
        return Err(format!("cluster.csv: unexpected header `{header}`"));
    }
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Result<Vec<f64>, _> = line.split(',').map(|c| c.trim().parse::<f64>()).collect();
        let v = v.map_err(|e| format!("cluster.csv line {}: {e}", k + 2))?;
        if v.len() != CSV_COLUMNS.len() {
            return Err(format!(
                "cluster.csv line {}: {} columns, expected {}",
                k + 2,
                v.len(),
                CSV_COLUMNS.len()
            ));
        }
        out.push(FrameMetrics::from_values(&v));
    }
    Ok(out)
}
