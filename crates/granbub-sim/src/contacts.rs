//! Pairs of spheres closer than a gap (cell-list search), for overlaps and cluster connectivity.

use std::collections::HashMap;

/// A pair (i, j), i < j, with its surface distance s = |x_i − x_j| − R_i − R_j (negative: overlap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    /// Index of the first sphere.
    pub i: usize,
    /// Index of the second sphere (> i).
    pub j: usize,
    /// Surface distance s \[m\] (negative: overlap).
    pub surface_distance: f64,
}

/// All pairs among the particles `subset` (indices into `pos`/`radius`) with surface distance
/// below `gap` (gap = 0: touching or overlapping pairs).
pub fn pairs_within(pos: &[[f64; 3]], radius: &[f64], subset: &[usize], gap: f64) -> Vec<Pair> {
    if subset.is_empty() {
        return Vec::new();
    }
    let rmax = subset.iter().map(|&i| radius[i]).fold(0.0, f64::max);
    let cell = (2.0 * rmax + gap.max(0.0)).max(1e-12);
    let key = |x: [f64; 3]| {
        [
            (x[0] / cell).floor() as i64,
            (x[1] / cell).floor() as i64,
            (x[2] / cell).floor() as i64,
        ]
    };
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for &i in subset {
        grid.entry(key(pos[i])).or_default().push(i);
    }
    let mut out = Vec::new();
    for &i in subset {
        let k = key(pos[i]);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(cands) = grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) else {
                        continue;
                    };
                    for &j in cands {
                        if j <= i {
                            continue;
                        }
                        let d = [
                            pos[i][0] - pos[j][0],
                            pos[i][1] - pos[j][1],
                            pos[i][2] - pos[j][2],
                        ];
                        let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                        let s = dist - radius[i] - radius[j];
                        if s < gap {
                            out.push(Pair {
                                i,
                                j,
                                surface_distance: s,
                            });
                        }
                    }
                }
            }
        }
    }
    out
}

/// Largest overlap of each particle divided by the smaller radius of the pair, δ/min(R_i, R_j)
/// (0 for particles without overlap), over all particles.
pub fn overlap_ratios(pos: &[[f64; 3]], radius: &[f64]) -> Vec<f64> {
    let all: Vec<usize> = (0..pos.len()).collect();
    let mut out = vec![0.0f64; pos.len()];
    for p in pairs_within(pos, radius, &all, 0.0) {
        let r = -p.surface_distance / radius[p.i].min(radius[p.j]);
        out[p.i] = out[p.i].max(r);
        out[p.j] = out[p.j].max(r);
    }
    out
}

/// Union-find connected components of `n` nodes joined by `edges`; returns the component label of
/// each node (labels 0.. in order of first appearance).
pub fn components(n: usize, edges: impl Iterator<Item = (usize, usize)>) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for (a, b) in edges {
        let ra = find(&mut parent, a);
        let rb = find(&mut parent, b);
        if ra != rb {
            parent[ra.max(rb)] = ra.min(rb);
        }
    }
    let mut label = vec![usize::MAX; n];
    let mut next = 0;
    let mut out = vec![0; n];
    for x in 0..n {
        let r = find(&mut parent, x);
        if label[r] == usize::MAX {
            label[r] = next;
            next += 1;
        }
        out[x] = label[r];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_touching_and_gapped_pairs() {
        let pos = [[0.0, 0.0, 0.0], [1.9, 0.0, 0.0], [4.5, 0.0, 0.0]];
        let r = [1.0, 1.0, 1.0];
        let p = pairs_within(&pos, &r, &[0, 1, 2], 0.0);
        assert_eq!(p.len(), 1);
        assert!((p[0].surface_distance + 0.1).abs() < 1e-12);
        assert_eq!(pairs_within(&pos, &r, &[0, 1, 2], 0.7).len(), 2);
        let ov = overlap_ratios(&pos, &r);
        assert!((ov[0] - 0.1).abs() < 1e-12 && ov[2] == 0.0);
        let lab = components(3, p.iter().map(|p| (p.i, p.j)));
        assert_eq!(lab, vec![0, 0, 1]);
    }
}
