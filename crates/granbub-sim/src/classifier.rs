//! Regime classifier: maps a cluster's metric history to the five regimes of section 5, or says
//! "ambiguous". Lengths are in units of the initial cluster width W_c; "start" is the first frame,
//! "end" the last. The thresholds (documented in the README too):
//!
//! | quantity | meaning |
//! |---|---|
//! | Δȳ = (ȳ_end − ȳ_start)/W_c | centroid rise (negative: descent) |
//! | Δy_top = (y95_end − y95_start)/W_c | rise of the cluster top |
//! | C_end, C_early | coherence at the end; largest coherence in the first third |
//! | A_end | aspect ratio (y extent / x extent) at the end |
//! | w_end = extent_x,end / extent_x,start | horizontal narrowing |
//! | κ_end = top-quarter width / bottom-quarter width | cone |
//!
//! Rules, in this order:
//! 1. fewer than [`MIN_FRAMES`] frames → ambiguous;
//! 2. **sinking droplet**: Δȳ ≤ −[`MOVE`] and Δy_top < 0 (or the run stopped at the bottom);
//! 3. rising (Δy_top ≥ [`MOVE`] or the run stopped at the surface):
//!    - **disintegrating bubble**: C_early ≥ [`COHERENT`] and (C_end < [`BROKEN`] or ≥ 3 fragments);
//!    - **rising finger**: A_end ≥ [`FINGER_ASPECT`] and w_end ≤ [`FINGER_NARROWING`];
//!    - **rising bubble**: Δȳ ≥ [`MOVE`], C_end ≥ [`COHERENT`], A_end < [`FINGER_ASPECT`];
//!    - else ambiguous;
//! 4. stagnant (|Δȳ| < [`STAGNANT`] and Δy_top < [`MOVE`]): **stagnant cone** if κ_end ≤
//!    [`CONE_RATIO`] and C_end ≥ [`COHERENT`]; else ambiguous ("stagnant, not conical");
//! 5. anything else (moved by between [`STAGNANT`] and [`MOVE`]) → ambiguous.
//!
//! Confidence: "high" if every deciding quantity is past its threshold by ≥ 50 % of the threshold,
//! "medium" if by ≥ 15 %, else "low".

use crate::analysis::FrameMetrics;
use granbub_model::Regime;
use serde::Serialize;

/// Minimum number of frames to classify.
pub const MIN_FRAMES: usize = 5;
/// Displacement (in W_c) that counts as rising or sinking.
pub const MOVE: f64 = 0.5;
/// Largest centroid displacement (in W_c) of a stagnant cluster.
pub const STAGNANT: f64 = 0.25;
/// Coherence of a coherent cluster.
pub const COHERENT: f64 = 0.7;
/// Coherence below which a cluster has disintegrated.
pub const BROKEN: f64 = 0.5;
/// Aspect ratio of a finger.
pub const FINGER_ASPECT: f64 = 2.5;
/// Horizontal extent of a finger relative to the initial cluster.
pub const FINGER_NARROWING: f64 = 0.6;
/// Top/bottom quarter width ratio of a cone.
pub const CONE_RATIO: f64 = 0.6;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    EndTime,
    ReachedSurface,
    ReachedBottom,
}

/// The classifier's verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// The regime, `None` = ambiguous.
    #[serde(serialize_with = "ser_regime")]
    pub regime: Option<Regime>,
    /// "high", "medium", "low" (or "none" when ambiguous).
    pub confidence: &'static str,
    /// The deciding numbers.
    pub reason: String,
}

fn ser_regime<S: serde::Serializer>(r: &Option<Regime>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(r.map_or("ambiguous", |r| r.name()))
}

impl Verdict {
    /// The regime's name or "ambiguous".
    pub fn name(&self) -> &'static str {
        self.regime.map_or("ambiguous", |r| r.name())
    }
}

/// Margin of `v` past threshold `t` relative to |t| (positive: past it in the `above` direction).
fn margin(v: f64, t: f64, above: bool) -> f64 {
    let d = if above { v - t } else { t - v };
    d / t.abs().max(1e-9)
}

fn confidence(margins: &[f64]) -> &'static str {
    let m = margins.iter().cloned().fold(f64::INFINITY, f64::min);
    if m >= 0.5 {
        "high"
    } else if m >= 0.15 {
        "medium"
    } else {
        "low"
    }
}

fn ambiguous(reason: String) -> Verdict {
    Verdict {
        regime: None,
        confidence: "none",
        reason: format!("ambiguous: {reason}"),
    }
}

/// Classifies a history of frames of a cluster of initial width `w_c` \[m\].
pub fn classify(frames: &[FrameMetrics], w_c: f64, stop: StopReason) -> Verdict {
    if frames.len() < MIN_FRAMES {
        return ambiguous(format!("only {} frames (need {MIN_FRAMES})", frames.len()));
    }
    let s = &frames[0];
    let e = &frames[frames.len() - 1];
    let dy = (e.centroid_y - s.centroid_y) / w_c;
    let dtop = (e.y_top - s.y_top) / w_c;
    let third = (frames.len() / 3).max(1);
    let c_early = frames[..third]
        .iter()
        .map(|f| f.coherence)
        .fold(0.0, f64::max);
    let c_end = e.coherence;
    let a_end = e.aspect_ratio;
    let w_end = if s.extent_x > 0.0 {
        e.extent_x / s.extent_x
    } else {
        f64::NAN
    };
    let kappa = if e.bottom_width > 0.0 {
        e.top_width / e.bottom_width
    } else {
        f64::INFINITY
    };
    let nums = format!(
        "Δȳ = {dy:+.2} W_c, Δy_top = {dtop:+.2} W_c, coherence {c_early:.2} early → {c_end:.2} end, {} fragments, aspect {a_end:.2}, width ratio {w_end:.2}, cone ratio {kappa:.2}, stop: {stop:?}",
        e.fragments
    );
    let verdict = |r: Regime, margins: &[f64], why: &str| Verdict {
        regime: Some(r),
        confidence: confidence(margins),
        reason: format!("{why}: {nums}"),
    };
    let at_bottom = stop == StopReason::ReachedBottom;
    let at_surface = stop == StopReason::ReachedSurface;
    if (dy <= -MOVE && dtop < 0.0) || (at_bottom && dy < 0.0) {
        let m = if at_bottom {
            1.0
        } else {
            margin(-dy, MOVE, true)
        };
        return verdict(Regime::SinkingDroplet, &[m], "centroid descended");
    }
    if dtop >= MOVE || at_surface {
        let m_rise = if at_surface {
            1.0
        } else {
            margin(dtop, MOVE, true)
        };
        if c_early >= COHERENT && (c_end < BROKEN || e.fragments >= 3) {
            let m_break = if c_end < BROKEN {
                margin(c_end, BROKEN, false)
            } else {
                margin(e.fragments as f64, 3.0, true) + 0.5
            };
            return verdict(
                Regime::DisintegratingBubble,
                &[m_rise, margin(c_early, COHERENT, true) * 5.0, m_break],
                "rose coherently, then fell apart",
            );
        }
        if a_end >= FINGER_ASPECT && w_end <= FINGER_NARROWING {
            return verdict(
                Regime::RisingFinger,
                &[
                    m_rise,
                    margin(a_end, FINGER_ASPECT, true),
                    margin(w_end, FINGER_NARROWING, false),
                ],
                "rose as a thin, elongated stream",
            );
        }
        if (dy >= MOVE || at_surface) && c_end >= COHERENT && a_end < FINGER_ASPECT {
            let m_dy = if at_surface {
                1.0
            } else {
                margin(dy, MOVE, true)
            };
            return verdict(
                Regime::RisingBubble,
                &[
                    m_rise.min(m_dy),
                    margin(c_end, COHERENT, true) * 5.0,
                    margin(a_end, FINGER_ASPECT, false),
                ],
                "rose as a coherent, roundish cluster",
            );
        }
        return ambiguous(format!("rose but fits no rising regime: {nums}"));
    }
    if dy.abs() < STAGNANT && dtop < MOVE {
        if kappa <= CONE_RATIO && c_end >= COHERENT {
            return verdict(
                Regime::StagnantCone,
                &[
                    margin(dy.abs(), STAGNANT, false),
                    margin(kappa, CONE_RATIO, false),
                    margin(c_end, COHERENT, true) * 5.0,
                ],
                "stayed put and formed a cone",
            );
        }
        return ambiguous(format!("stagnant, not conical: {nums}"));
    }
    ambiguous(format!("moved between {STAGNANT} and {MOVE} W_c: {nums}"))
}
