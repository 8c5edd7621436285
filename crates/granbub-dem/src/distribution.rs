//! Particle size distributions by **mass fraction** (paper Table 1: ΔQ₃ = 60 % at d, 20 % at 0.9 d,
//! 20 % at 1.1 d).

use crate::error::DemError;
use rand::seq::SliceRandom;
use rand::Rng;

/// Discrete size classes with mass fractions ΔQ₃.
#[derive(Debug, Clone, PartialEq)]
pub struct SizeDistribution {
    /// (diameter \[m\], mass fraction) pairs; fractions sum to 1.
    pub classes: Vec<(f64, f64)>,
}

impl SizeDistribution {
    /// A single size.
    pub fn monodisperse(d: f64) -> Self {
        SizeDistribution {
            classes: vec![(d, 1.0)],
        }
    }

    /// The paper's distribution around the mean diameter `d`: 60 % d, 20 % 0.9 d, 20 % 1.1 d by mass.
    pub fn paper(d: f64) -> Self {
        SizeDistribution {
            classes: granbub_model::paper::SIZE_CLASSES
                .iter()
                .map(|c| (c[0] * d, c[1]))
                .collect(),
        }
    }

    /// A distribution of classes (diameter \[m\], mass fraction), the fractions summing to 1.
    pub fn new(classes: Vec<(f64, f64)>) -> Result<Self, DemError> {
        if classes.is_empty() {
            return Err(DemError::invalid(
                "size_distribution",
                "[]",
                "needs at least one class",
            ));
        }
        let mut sum = 0.0;
        for (k, &(d, w)) in classes.iter().enumerate() {
            if !(d.is_finite() && d > 0.0) {
                return Err(DemError::invalid(
                    &format!("size_distribution[{k}].diameter"),
                    d,
                    "must be > 0 m",
                ));
            }
            if !(w.is_finite() && w > 0.0) {
                return Err(DemError::invalid(
                    &format!("size_distribution[{k}].mass_fraction"),
                    w,
                    "must be > 0",
                ));
            }
            sum += w;
        }
        if (sum - 1.0).abs() > 1e-6 {
            return Err(DemError::invalid(
                "size_distribution",
                sum,
                "mass fractions must sum to 1",
            ));
        }
        Ok(SizeDistribution { classes })
    }

    /// Number fractions: n_k ∝ ΔQ₃,k / d_k³ (the paper's 60/20/20 % by mass gives 0.5856, 0.2677, 0.1467).
    pub fn number_fractions(&self) -> Vec<f64> {
        let raw: Vec<f64> = self.classes.iter().map(|&(d, w)| w / (d * d * d)).collect();
        let s: f64 = raw.iter().sum();
        raw.iter().map(|r| r / s).collect()
    }

    /// Mean particle volume \[m³\] of the number distribution.
    pub fn mean_volume(&self) -> f64 {
        self.number_fractions()
            .iter()
            .zip(&self.classes)
            .map(|(n, &(d, _))| n * std::f64::consts::PI / 6.0 * (d * d * d))
            .sum()
    }

    /// The smallest class diameter \[m\].
    pub fn min_diameter(&self) -> f64 {
        self.classes
            .iter()
            .map(|c| c.0)
            .fold(f64::INFINITY, f64::min)
    }

    /// The largest class diameter \[m\].
    pub fn max_diameter(&self) -> f64 {
        self.classes.iter().map(|c| c.0).fold(0.0, f64::max)
    }

    /// Draws `n` diameters whose counts per class follow the number fractions as closely as integers
    /// allow (largest-remainder rounding), in a seeded random order. The mass fractions of the sample
    /// are then exact to within one particle per class.
    pub fn sample<R: Rng>(&self, n: usize, rng: &mut R) -> Vec<f64> {
        let nf = self.number_fractions();
        let mut counts: Vec<usize> = nf.iter().map(|f| (f * n as f64).floor() as usize).collect();
        let mut rest = n - counts.iter().sum::<usize>();
        let mut rema: Vec<(usize, f64)> = nf
            .iter()
            .enumerate()
            .map(|(k, f)| (k, f * n as f64 - counts[k] as f64))
            .collect();
        rema.sort_by(|a, b| b.1.partial_cmp(&a.1).unwrap().then(a.0.cmp(&b.0)));
        for (k, _) in rema {
            if rest == 0 {
                break;
            }
            counts[k] += 1;
            rest -= 1;
        }
        let mut out = Vec::with_capacity(n);
        for (k, &c) in counts.iter().enumerate() {
            out.extend(std::iter::repeat_n(self.classes[k].0, c));
        }
        out.shuffle(rng);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn paper_number_fractions() {
        let nf = SizeDistribution::paper(1.16e-3).number_fractions();
        assert!((nf[0] - 0.5856).abs() < 1e-4, "{nf:?}");
        assert!((nf[1] - 0.2677).abs() < 1e-4, "{nf:?}");
        assert!((nf[2] - 0.1467).abs() < 1e-4, "{nf:?}");
    }

    #[test]
    fn sampled_mass_fractions_within_one_percent() {
        let dist = SizeDistribution::paper(1.16e-3);
        for &n in &[10_000usize, 12_345, 50_000] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(n as u64);
            let ds = dist.sample(n, &mut rng);
            assert_eq!(ds.len(), n);
            let total: f64 = ds.iter().map(|d| d * d * d).sum();
            for &(d, w) in &dist.classes {
                let m: f64 = ds.iter().filter(|&&x| x == d).map(|x| x * x * x).sum();
                let frac = m / total;
                assert!(
                    (frac - w).abs() / w < 0.01,
                    "n={n} d={d}: mass fraction {frac} vs {w}"
                );
            }
        }
    }

    #[test]
    fn rejects_bad_fractions() {
        assert!(SizeDistribution::new(vec![(1e-3, 0.5), (2e-3, 0.4)]).is_err());
        assert!(SizeDistribution::new(vec![(-1e-3, 1.0)]).is_err());
    }
}
