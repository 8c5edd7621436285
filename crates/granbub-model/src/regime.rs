//! The regime map of section 5 (Fig. 4): which motion a cluster (d*, Δρ*) of width W* shows.
//!
//! With Δρ*_NB the neutral buoyancy limit for width W* ([`crate::neutral_buoyancy`]) and
//! Δρ* = 1 the limit for W* → 0:
//!
//! | regime                  | d*     | Δρ*                                   |
//! |-------------------------|--------|---------------------------------------|
//! | rising bubble           | d* ≥ 1 | Δρ* < Δρ*_NB                          |
//! | rising bubble           | d* < 1 | Δρ* < 1                               |
//! | rising finger           | d* ≥ 1 | Δρ*_NB ≤ Δρ* < 1                      |
//! | disintegrating bubble   | d* < 1 | 1 ≤ Δρ* < Δρ*_NB                      |
//! | stagnant cone           | d* > 1 | 1 ≤ Δρ* ≤ upper(d*) (only with a band)|
//! | sinking droplet         | any    | everything above                      |
//!
//! **Boundary convention:** every line belongs to the region *above* it (intervals are closed
//! below, open above): a point exactly on the neutral buoyancy line is not rising as a whole, so it
//! goes to the finger (d* > 1) or sinking droplet (d* < 1) side; a point exactly on Δρ* = 1 goes to
//! the disintegrating bubble (d* < 1), stagnant cone (d* > 1, inside a band) or sinking droplet
//! side. The single exception is the cone's upper bound, which is inclusive (Δρ* = upper(d*) is a
//! stagnant cone). At d* = 1 exactly, Δρ*_NB = 1 (no gas shift): below is a rising bubble, on or
//! above a sinking droplet (the cone needs d* > 1).
//!
//! The stagnant cone has no formula in the paper (its upper limit "is increasing with d*", from
//! simulations), so it is only classified when a [`ConeBand`] is supplied.

use std::fmt;
use std::str::FromStr;

use crate::error::{check_delta_rho, ModelError};
use crate::ModelInputs;

/// The five regimes of granular bubble/droplet motion (section 5, Fig. 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Regime {
    /// Roundish cluster rising to the top of the bed (◁, yellow).
    RisingBubble,
    /// Thin self-stabilising stream of cluster particles rising (▷, red).
    RisingFinger,
    /// Rises as a bubble first, then falls apart (◇, green).
    DisintegratingBubble,
    /// Sinks, flattens and splits (△, blue).
    SinkingDroplet,
    /// Stays put and forms a cone (▽, purple).
    StagnantCone,
}

impl Regime {
    /// All regimes in the paper's order of introduction.
    pub const ALL: [Regime; 5] = [
        Regime::RisingBubble,
        Regime::RisingFinger,
        Regime::DisintegratingBubble,
        Regime::SinkingDroplet,
        Regime::StagnantCone,
    ];

    /// The snake_case name (`rising_bubble`, ...), as used in CSV and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Regime::RisingBubble => "rising_bubble",
            Regime::RisingFinger => "rising_finger",
            Regime::DisintegratingBubble => "disintegrating_bubble",
            Regime::SinkingDroplet => "sinking_droplet",
            Regime::StagnantCone => "stagnant_cone",
        }
    }

    /// Human-readable label ("rising bubble").
    pub fn label(self) -> &'static str {
        match self {
            Regime::RisingBubble => "rising bubble",
            Regime::RisingFinger => "rising finger",
            Regime::DisintegratingBubble => "disintegrating bubble",
            Regime::SinkingDroplet => "sinking droplet",
            Regime::StagnantCone => "stagnant cone",
        }
    }
}

impl fmt::Display for Regime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Error of [`Regime::from_str`]: the name is none of the five snake_case names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseRegimeError(pub String);

impl fmt::Display for ParseRegimeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown regime '{}': expected one of rising_bubble, rising_finger, \
             disintegrating_bubble, sinking_droplet, stagnant_cone",
            self.0
        )
    }
}

impl std::error::Error for ParseRegimeError {}

impl FromStr for Regime {
    type Err = ParseRegimeError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Regime::ALL
            .into_iter()
            .find(|r| r.name() == s.trim())
            .ok_or_else(|| ParseRegimeError(s.to_string()))
    }
}

/// Upper limit Δρ*_upper(d*) of the stagnant cone regime, a piecewise-linear curve through
/// measured points (the paper gives no formula, section 5). Outside the table's d* range there is
/// no cone.
#[derive(Debug, Clone, PartialEq)]
pub struct ConeBand {
    points: Vec<(f64, f64)>,
}

impl ConeBand {
    /// From (d*, Δρ*_upper) points with strictly increasing d* > 0 and finite Δρ*_upper ≥ 1
    /// (the band starts at Δρ* = 1). At least two points.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Self, ModelError> {
        if points.len() < 2 {
            return Err(ModelError::InvalidConeBand(format!(
                "need at least 2 (d*, Δρ*_upper) points, got {}",
                points.len()
            )));
        }
        for (i, &(d, up)) in points.iter().enumerate() {
            if !(d.is_finite() && up.is_finite()) || d <= 0.0 || up < 1.0 {
                return Err(ModelError::InvalidConeBand(format!(
                    "point {} = ({d}, {up}): need finite d* > 0 and Δρ*_upper >= 1",
                    i + 1
                )));
            }
            if i > 0 && d <= points[i - 1].0 {
                return Err(ModelError::InvalidConeBand(format!(
                    "point {}: d* = {d} must be larger than the previous d* = {}",
                    i + 1,
                    points[i - 1].0
                )));
            }
        }
        Ok(Self { points })
    }

    /// The table's points.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }

    /// Δρ*_upper at d*, linearly interpolated; `None` outside [first d*, last d*].
    pub fn upper(&self, d_star: f64) -> Option<f64> {
        let pts = &self.points;
        let (first, last) = (pts[0], pts[pts.len() - 1]);
        if !(d_star >= first.0 && d_star <= last.0) {
            return None;
        }
        let i = pts.partition_point(|p| p.0 <= d_star);
        if i >= pts.len() {
            return Some(last.1);
        }
        let (a, b) = (pts[i - 1], pts[i]);
        let t = (d_star - a.0) / (b.0 - a.0);
        Some(a.1 + t * (b.1 - a.1))
    }
}

/// Classifies (d*, Δρ*) given the neutral buoyancy limit `nb` = Δρ*_NB(d*) for the cluster width
/// and the cone's upper bound at this d* (if any), with the boundary convention of the
/// [module docs](self). This is the fast inner loop of a regime map.
pub fn classify_with_limit(
    d_star: f64,
    delta_rho: f64,
    nb: f64,
    cone_upper: Option<f64>,
) -> Regime {
    if d_star >= 1.0 {
        if delta_rho < nb {
            Regime::RisingBubble
        } else if delta_rho < 1.0 {
            Regime::RisingFinger
        } else if d_star > 1.0 && cone_upper.is_some_and(|up| delta_rho <= up) {
            Regime::StagnantCone
        } else {
            Regime::SinkingDroplet
        }
    } else if delta_rho < 1.0 {
        Regime::RisingBubble
    } else if delta_rho < nb {
        Regime::DisintegratingBubble
    } else {
        Regime::SinkingDroplet
    }
}

/// A regime map for one cluster width W* (section 5, Fig. 4).
#[derive(Debug, Clone, PartialEq)]
pub struct RegimeMap {
    inputs: ModelInputs,
    w_star: f64,
    cone: Option<ConeBand>,
}

/// One d* column of a [`RegimeMap`]: the limits are computed once, classification is then cheap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Column {
    /// d* of this column.
    pub d_star: f64,
    /// Δρ*_NB(d*) for the map's W*.
    pub nb: f64,
    /// Upper bound of the stagnant cone at this d*, if a band covers it.
    pub cone_upper: Option<f64>,
}

impl Column {
    /// The regime of (self.d_star, Δρ*).
    pub fn classify(&self, delta_rho: f64) -> Regime {
        classify_with_limit(self.d_star, delta_rho, self.nb, self.cone_upper)
    }
}

impl RegimeMap {
    /// A map for width W* (validated: 0 ≤ W* < 1), optionally with a stagnant cone band.
    pub fn new(
        inputs: ModelInputs,
        w_star: f64,
        cone: Option<ConeBand>,
    ) -> Result<Self, ModelError> {
        crate::error::check_w_star(w_star)?;
        Ok(Self {
            inputs,
            w_star,
            cone,
        })
    }

    /// The paper's Fig. 4 map (default inputs, W* = 0.15, no cone band).
    pub fn paper() -> Self {
        Self {
            inputs: ModelInputs::paper(),
            w_star: 0.15,
            cone: None,
        }
    }

    /// The model inputs.
    pub fn inputs(&self) -> &ModelInputs {
        &self.inputs
    }
    /// The cluster width W*.
    pub fn w_star(&self) -> f64 {
        self.w_star
    }
    /// The stagnant cone band, if any.
    pub fn cone(&self) -> Option<&ConeBand> {
        self.cone.as_ref()
    }

    /// Limits at one d* (validated d* > 0).
    pub fn column(&self, d_star: f64) -> Result<Column, ModelError> {
        let nb = self.inputs.delta_rho_nb(d_star, self.w_star)?;
        Ok(Column {
            d_star,
            nb,
            cone_upper: self.cone.as_ref().and_then(|c| c.upper(d_star)),
        })
    }

    /// The regime of a cluster (d*, Δρ*) (validated: d* > 0, Δρ* ≥ 0).
    pub fn classify(&self, d_star: f64, delta_rho: f64) -> Result<Regime, ModelError> {
        check_delta_rho(delta_rho)?;
        Ok(self.column(d_star)?.classify(delta_rho))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn band() -> ConeBand {
        ConeBand::new(vec![(1.05, 1.05), (2.0, 1.4), (3.0, 1.6)]).unwrap()
    }

    #[test]
    fn fig5_examples() {
        let map = RegimeMap::paper();
        let c = |d, r| map.classify(d, r).unwrap();
        assert_eq!(c(1.75, 0.5), Regime::RisingBubble);
        assert_eq!(c(2.0, 0.9), Regime::RisingFinger);
        assert_eq!(c(0.5, 1.1), Regime::DisintegratingBubble);
        assert_eq!(c(1.25, 1.75), Regime::SinkingDroplet);
        // Without a band the cone example sinks (the model alone predicts sinking).
        assert_eq!(c(1.75, 1.2), Regime::SinkingDroplet);
        let with = RegimeMap::new(ModelInputs::paper(), 0.15, Some(band())).unwrap();
        assert_eq!(with.classify(1.75, 1.2).unwrap(), Regime::StagnantCone);
        assert_eq!(with.classify(1.25, 1.75).unwrap(), Regime::SinkingDroplet);
        assert_eq!(with.classify(1.75, 0.5).unwrap(), Regime::RisingBubble);
    }

    #[test]
    fn boundaries_belong_to_the_region_above() {
        let map = RegimeMap::paper();
        let col = map.column(2.0).unwrap();
        assert_eq!(col.classify(col.nb), Regime::RisingFinger);
        assert_eq!(col.classify(col.nb * (1.0 - 1e-12)), Regime::RisingBubble);
        assert_eq!(col.classify(1.0), Regime::SinkingDroplet);
        let small = map.column(0.5).unwrap();
        assert_eq!(small.classify(1.0), Regime::DisintegratingBubble);
        assert_eq!(small.classify(small.nb), Regime::SinkingDroplet);
        let one = map.column(1.0).unwrap();
        assert_eq!(one.nb, 1.0);
        assert_eq!(one.classify(0.999), Regime::RisingBubble);
        assert_eq!(one.classify(1.0), Regime::SinkingDroplet);
        // Cone: upper bound inclusive, not defined at d* = 1.
        let b = band();
        let up = b.upper(2.0).unwrap();
        assert_eq!(
            classify_with_limit(2.0, up, 0.9, Some(up)),
            Regime::StagnantCone
        );
        assert_eq!(
            classify_with_limit(2.0, up + 1e-9, 0.9, Some(up)),
            Regime::SinkingDroplet
        );
        assert_eq!(
            classify_with_limit(1.0, 1.0, 1.0, Some(2.0)),
            Regime::SinkingDroplet
        );
    }

    #[test]
    fn cone_band_interpolates_and_validates() {
        let b = band();
        assert_eq!(b.upper(1.0), None);
        assert_eq!(b.upper(3.5), None);
        assert_eq!(b.upper(3.0), Some(1.6));
        assert!((b.upper(2.5).unwrap() - 1.5).abs() < 1e-12);
        assert!((b.upper(1.05).unwrap() - 1.05).abs() < 1e-12);
        assert!(ConeBand::new(vec![(1.0, 1.2)]).is_err());
        assert!(ConeBand::new(vec![(2.0, 1.2), (1.5, 1.3)]).is_err());
        assert!(ConeBand::new(vec![(1.5, 0.5), (2.0, 1.3)]).is_err());
        assert!(ConeBand::new(vec![(1.5, f64::NAN), (2.0, 1.3)]).is_err());
    }

    #[test]
    fn names_round_trip() {
        for r in Regime::ALL {
            assert_eq!(r.to_string().parse::<Regime>().unwrap(), r);
        }
        assert_eq!(
            "stagnant_cone".parse::<Regime>().unwrap(),
            Regime::StagnantCone
        );
        assert!("rising bubble".parse::<Regime>().is_err());
        assert!(RegimeMap::paper().classify(1.0, -0.1).is_err());
    }
}
