//! Regime classifier: maps a cluster's metric history to the five regimes of section 5 of the
//! paper, or says "ambiguous". Each rule is the paper's own description of a regime, turned into
//! measured quantities ([`crate::analysis`]). Lengths are in units of the initial cluster width
//! W_c; "start" is the first frame, "late" the second half of the run, and "end" the last
//! [`END_WINDOW`] of frames: the end state's shape quantities (C_end, T_end, F_end, the
//! fragments, L_end, λ_end, κ_end) are each the median over the frames of the last two whole
//! vibration periods, not the last frame's values. Why a median of each quantity and not a
//! majority of per-frame verdicts: the shares that decide a disintegrating bubble flicker from
//! frame to frame as pieces part and rejoin (the reduced-scale (0.5, 1.1) run's body share moves
//! between 0.26 and 0.83 over its last 2 s), so one frame decides nothing; a median over whole
//! periods averages the vibration's phase out, ignores single outlying frames, and keeps each
//! quantity a measured value, so the rules and the confidence margins read as before. A
//! majority of verdicts would need ties broken and would lose the margins. The displacements
//! (Δȳ, Δy_top, Δy_bottom, Δȳ_body) are read at the last frame: the centroid does not flicker,
//! and a run stopped at the surface must be judged where it stopped.
//!
//! | quantity | meaning |
//! |---|---|
//! | Δȳ = (ȳ_end − ȳ_start)/W_c | centroid rise of all cluster particles (negative: descent) |
//! | Δȳ_body | rise of the body's centroid (the largest connected group) |
//! | Δy_top, Δy_bottom | rise of the 95 % and 5 % height quantiles (tip and base) |
//! | drift_late | centroid drift over the late half (least-squares slope × its duration) |
//! | C_early, C_end | share of the body: largest in the first third; at the end |
//! | T_end, F_end | trail share (small groups left below the body), fragment share |
//! | L_end = extent_y,end / W_c | vertical extent (5-95 %) |
//! | λ_end = lead width / W_c | width of the leading part (top 20 % of the particles) |
//! | κ_end = top-quarter width / bottom-quarter width of the body | cone |
//!
//! Rules, in this order (the first that holds decides):
//! 1. fewer than [`MIN_FRAMES`] frames → ambiguous;
//! 2. **sinking droplet** ("sinks … flattens and performs ultimately a binary split"): Δȳ ≤
//!    −[`MOVE`] and the top sank (Δy_top < 0), or the run stopped at the bottom while sinking; a
//!    split (two or more fragments) is reported, not required;
//! 3. **rising finger** ("the cluster strongly elongates and only a thin stream of particles
//!    rises"): the tip rose (Δy_top ≥ [`MOVE`] or stopped at the surface), L_end ≥
//!    [`FINGER_LENGTH`] and λ_end ≤ [`FINGER_LEAD_WIDTH`], whatever the remnant below does;
//! 4. **stagnant cone** ("the cluster remains stagnant" and develops "a conical shape"; particles
//!    at the top "rearrange to an incipient granular finger" and "rest on top"): the base and the
//!    centroid stay (|Δy_bottom|, |Δȳ| < [`STAGNANT`], |drift_late| < [`STAGNANT_DRIFT`]), the top
//!    narrows (κ_end ≤ [`CONE_RATIO`]) and the body holds C_end ≥ [`COHERENT`]; the tip may rise;
//! 5. rising (Δy_top ≥ [`MOVE`], Δȳ ≥ [`MOVE`] or stopped at the surface):
//!    - **disintegrating bubble** ("rises first as a coherent granular bubble", then "full
//!      disintegration"): C_early ≥ [`COHERENT`], C_end < [`BROKEN`] and the lost particles are
//!      not a trail: 1 − C_end − T_end ≥ [`SCATTERED`];
//!    - **rising bubble** (a coherent body "rises to the top of the bed", possibly leaving "a
//!      trail of particles"): Δȳ_body ≥ [`MOVE`] (or stopped at the surface), C_end ≥ [`BROKEN`]
//!      and C_end + T_end ≥ [`COHERENT`]; the trail share is reported;
//!    - else ambiguous ("rose but fits no rising regime");
//! 6. stagnant but not a cone → ambiguous ("stagnant, not conical"), anything else (moved by
//!    between [`STAGNANT`] and [`MOVE`], or drifting) → ambiguous, each with the numbers.
//!
//! Confidence: "high" if every deciding quantity is past its threshold by ≥ 50 % of the threshold,
//! "medium" if by ≥ 15 %, else "low".

use crate::analysis::FrameMetrics;
use granbub_model::Regime;
use serde::{Deserialize, Serialize};

/// Minimum number of frames to classify.
pub const MIN_FRAMES: usize = 5;
/// The span of frames at the end of a history over which the end state is read \[s\]: two
/// whole periods of the paper's 10 Hz vibration (every case of this project vibrates at 10 Hz).
pub const END_WINDOW: f64 = 0.2;
/// Displacement (in W_c) that counts as rising or sinking.
pub const MOVE: f64 = 0.5;
/// Largest displacement (in W_c) of the centroid and the base of a stagnant cluster.
pub const STAGNANT: f64 = 0.25;
/// Largest centroid drift (in W_c) over the late half of a stagnant cluster's run (tells a
/// stagnant cone from one that sinks slowly).
pub const STAGNANT_DRIFT: f64 = 0.1;
/// Share of the body of a coherent cluster (with its trail, for a rising bubble).
pub const COHERENT: f64 = 0.7;
/// Share of the body below which a cluster has disintegrated.
pub const BROKEN: f64 = 0.5;
/// Share of the cluster, neither body nor trail, of a disintegrated bubble.
pub const SCATTERED: f64 = 0.25;
/// Vertical extent (in W_c) of a finger; the initial square has 0.9.
pub const FINGER_LENGTH: f64 = 2.0;
/// Width (in W_c) of a finger's leading part; a bubble's cap is about as wide as W_c.
pub const FINGER_LEAD_WIDTH: f64 = 0.5;
/// Top/bottom quarter width ratio of a cone (a triangle gives about 0.5, a square 1).
pub const CONE_RATIO: f64 = 0.6;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    #[default]
    /// The run reached `time.end_time`.
    EndTime,
    /// The cluster reached the bed surface (`stop.at_surface`).
    ReachedSurface,
    /// The cluster reached the bottom (`stop.at_bottom`).
    ReachedBottom,
    /// The regime was decided beyond doubt before the end ([`decided`]).
    Decided,
}

impl StopReason {
    /// The code a checkpoint stores (`stopped_early`): 0 end time, 1 surface, 2 bottom,
    /// 3 decided.
    pub fn code(self) -> u64 {
        match self {
            StopReason::EndTime => 0,
            StopReason::ReachedSurface => 1,
            StopReason::ReachedBottom => 2,
            StopReason::Decided => 3,
        }
    }
    /// The reason of a [`code`](Self::code) (an unknown code: the end time).
    pub fn from_code(code: u64) -> Self {
        match code {
            1 => StopReason::ReachedSurface,
            2 => StopReason::ReachedBottom,
            3 => StopReason::Decided,
            _ => StopReason::EndTime,
        }
    }
}

/// One entry of the verdict history: the verdict on the frames up to `time`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Time of the last frame judged \[s\].
    pub time: f64,
    /// The regime (None: ambiguous).
    pub regime: Option<Regime>,
    /// Whether the confidence is high.
    pub high: bool,
}

/// The verdict on the frames up to `frames[k]` (the run going on), for one more frame.
pub fn decision(frames: &[FrameMetrics], w_c: f64) -> Decision {
    let v = classify(frames, w_c, StopReason::EndTime);
    Decision {
        time: frames.last().map_or(0.0, |f| f.time),
        regime: v.regime,
        high: v.confidence == "high",
    }
}

/// The verdicts on every prefix of a history (rebuilds the history of a resumed run).
pub fn decisions(frames: &[FrameMetrics], w_c: f64) -> Vec<Decision> {
    (1..=frames.len())
        .map(|k| decision(&frames[..k], w_c))
        .collect()
}

/// Whether a verdict of regime `r` on a cluster of d* = `d_star`, Δρ* = `drho_star` may still
/// turn into another regime later in the run, however clear it is now (section 5 of the paper):
/// - a stagnant cone must be shown not to sink slowly over the whole run;
/// - a rising bubble of particles smaller than the bulk's and heavier than it (d* < 1, Δρ* > 1:
///   where the paper finds disintegrating bubbles, which "rise first as a coherent granular
///   bubble" until "disturbances during its rise induce its disintegration") may still fall
///   apart before it reaches the surface.
pub fn may_still_change(r: Regime, d_star: f64, drho_star: f64) -> bool {
    match r {
        Regime::StagnantCone => true,
        Regime::RisingBubble => d_star < 1.0 && drho_star > 1.0,
        _ => false,
    }
}

/// Whether a run of a cluster of d* = `d_star`, Δρ* = `drho_star` has shown its regime beyond
/// doubt: from `after` seconds on, the verdict on the frames so far has been the same regime with
/// confidence "high" on every frame of the last `hold` seconds, and that regime cannot turn into
/// another later ([`may_still_change`]: never a stagnant cone, nor a rising bubble with d* < 1
/// and Δρ* > 1). "Ambiguous" is never decided.
pub fn decided(
    history: &[Decision],
    after: f64,
    hold: f64,
    (d_star, drho_star): (f64, f64),
) -> Option<Regime> {
    let last = history.last()?;
    if last.time + 1e-9 < after {
        return None;
    }
    let from = last.time - hold;
    if history.first()?.time > from + 1e-9 {
        return None;
    }
    let window = history.iter().filter(|d| d.time >= from - 1e-9);
    let r = last.regime?;
    if may_still_change(r, d_star, drho_star) {
        return None;
    }
    window
        .clone()
        .all(|d| d.high && d.regime == Some(r))
        .then_some(r)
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

/// Least-squares slope of `y(t)` over the frames, times the frames' time span (the drift a
/// straight line through them gives); 0 for fewer than two frames.
fn drift(frames: &[FrameMetrics], y: impl Fn(&FrameMetrics) -> f64) -> f64 {
    let n = frames.len() as f64;
    if frames.len() < 2 {
        return 0.0;
    }
    let tm = frames.iter().map(|f| f.time).sum::<f64>() / n;
    let ym = frames.iter().map(&y).sum::<f64>() / n;
    let (mut sty, mut stt) = (0.0, 0.0);
    for f in frames {
        sty += (f.time - tm) * (y(f) - ym);
        stt += (f.time - tm) * (f.time - tm);
    }
    let span = frames[frames.len() - 1].time - frames[0].time;
    if stt > 0.0 {
        sty / stt * span
    } else {
        0.0
    }
}

/// The measured quantities the rules use (see the module table).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Observables {
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// Δȳ: centroid rise of all cluster particles, in W_c.
    pub dy: f64,
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// Δȳ_body: rise of the body's centroid, in W_c.
    pub dy_body: f64,
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// Δy_top: rise of the 95 % height quantile, in W_c.
    pub dtop: f64,
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// Δy_bottom: rise of the 5 % height quantile, in W_c.
    pub dbottom: f64,
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// drift_late: centroid drift over the late half, in W_c.
    pub drift_late: f64,
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// C_early: largest body share in the first third.
    pub c_early: f64,
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// C_end: body share at the end.
    pub c_end: f64,
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// T_end: trail share at the end.
    pub trail_end: f64,
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// F_end: fragment share at the end.
    pub fragment_end: f64,
    /// Fragments at the end.
    pub fragments_end: usize,
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// L_end: vertical extent at the end, in W_c.
    pub length_end: f64,
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// λ_end: width of the leading part at the end, in W_c.
    pub lead_end: f64,
    #[serde(deserialize_with = "crate::json::f64_or_nan")]
    /// κ_end: top-quarter width / bottom-quarter width of the body at the end.
    pub cone_ratio_end: f64,
}

impl Observables {
    /// The quantities of a history (at least one frame) of a cluster of initial width `w_c`.
    pub fn of(frames: &[FrameMetrics], w_c: f64) -> Self {
        let s = &frames[0];
        let e = &frames[frames.len() - 1];
        let third = (frames.len() / 3).max(1);
        let t_mid = 0.5 * (s.time + e.time);
        let late_from = frames
            .iter()
            .position(|f| f.time >= t_mid)
            .unwrap_or(frames.len() - 1);
        let body = |f: &FrameMetrics| {
            if f.body_centroid_y.is_finite() {
                f.body_centroid_y
            } else {
                f.centroid_y
            }
        };
        // the end state: the frames of the last END_WINDOW (at least the last frame)
        let end_from = frames
            .iter()
            .position(|f| f.time >= e.time - END_WINDOW - 1e-9)
            .unwrap_or(frames.len() - 1);
        let tail = &frames[end_from..];
        let end = |q: &dyn Fn(&FrameMetrics) -> f64| median(tail.iter().map(q));
        Observables {
            dy: (e.centroid_y - s.centroid_y) / w_c,
            dy_body: (body(e) - body(s)) / w_c,
            dtop: (e.y_top - s.y_top) / w_c,
            dbottom: (e.y_bottom - s.y_bottom) / w_c,
            drift_late: drift(&frames[late_from..], |f| f.centroid_y) / w_c,
            c_early: frames[..third]
                .iter()
                .map(|f| f.coherence)
                .fold(0.0, f64::max),
            c_end: end(&|f| f.coherence),
            trail_end: end(&|f| f.trail_share),
            fragment_end: end(&|f| f.fragment_share),
            fragments_end: end(&|f| f.fragments as f64).floor() as usize,
            length_end: end(&|f| f.extent_y) / w_c,
            lead_end: end(&|f| f.lead_width) / w_c,
            cone_ratio_end: end(&|f| {
                if f.bottom_width > 0.0 {
                    f.top_width / f.bottom_width
                } else {
                    f64::INFINITY
                }
            }),
        }
    }

    /// Takes the end-state quantities (C_end, T_end, F_end, the fragments, L_end, λ_end, κ_end)
    /// of `other`, keeping this one's displacements and early quantities.
    pub fn take_end_state(&mut self, other: &Observables) {
        self.c_end = other.c_end;
        self.trail_end = other.trail_end;
        self.fragment_end = other.fragment_end;
        self.fragments_end = other.fragments_end;
        self.length_end = other.length_end;
        self.lead_end = other.lead_end;
        self.cone_ratio_end = other.cone_ratio_end;
    }

    fn describe(&self, stop: StopReason) -> String {
        format!(
            "Δȳ = {:+.2} W_c (body {:+.2}), Δy_top = {:+.2} W_c, Δy_bottom = {:+.2} W_c, late drift {:+.2} W_c, body share {:.2} early → {:.2} end, trail {:.2}, fragments {:.2} ({} groups), extent {:.2} W_c, lead width {:.2} W_c, cone ratio {:.2}, stop: {stop:?}",
            self.dy,
            self.dy_body,
            self.dtop,
            self.dbottom,
            self.drift_late,
            self.c_early,
            self.c_end,
            self.trail_end,
            self.fragment_end,
            self.fragments_end,
            self.length_end,
            self.lead_end,
            self.cone_ratio_end
        )
    }
}

/// The median of some values (the lower of the two middle ones for an even count; NaN for
/// none; NaNs sort last).
fn median(v: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = v.collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[(v.len() - 1) / 2]
}

/// Classifies a history of frames of a cluster of initial width `w_c` \[m\].
pub fn classify(frames: &[FrameMetrics], w_c: f64, stop: StopReason) -> Verdict {
    if frames.len() < MIN_FRAMES {
        return ambiguous(format!("only {} frames (need {MIN_FRAMES})", frames.len()));
    }
    let o = Observables::of(frames, w_c);
    let nums = o.describe(stop);
    let verdict = |r: Regime, margins: &[f64], why: String| Verdict {
        regime: Some(r),
        confidence: confidence(margins),
        reason: format!("{why}: {nums}"),
    };
    let at_bottom = stop == StopReason::ReachedBottom;
    let at_surface = stop == StopReason::ReachedSurface;

    // 2. sinking droplet
    if (o.dy <= -MOVE && o.dtop < 0.0) || (at_bottom && o.dy < 0.0) {
        let m = if at_bottom {
            1.0
        } else {
            margin(-o.dy, MOVE, true)
        };
        let why = if o.fragments_end >= 2 {
            format!("sank and split into {} parts", o.fragments_end)
        } else {
            "sank".to_string()
        };
        return verdict(Regime::SinkingDroplet, &[m], why);
    }
    let tip_rose = o.dtop >= MOVE || at_surface;
    let m_tip = if at_surface {
        1.0
    } else {
        margin(o.dtop, MOVE, true)
    };

    // 3. rising finger
    if tip_rose && o.length_end >= FINGER_LENGTH && o.lead_end <= FINGER_LEAD_WIDTH {
        return verdict(
            Regime::RisingFinger,
            &[
                m_tip,
                margin(o.length_end, FINGER_LENGTH, true),
                margin(o.lead_end, FINGER_LEAD_WIDTH, false),
            ],
            "elongated, a thin stream rose".to_string(),
        );
    }

    // 4. stagnant cone
    let base_stays = o.dbottom.abs() < STAGNANT
        && o.dy.abs() < STAGNANT
        && o.drift_late.abs() < STAGNANT_DRIFT
        && !at_surface;
    if base_stays && o.cone_ratio_end <= CONE_RATIO && o.c_end >= COHERENT {
        return verdict(
            Regime::StagnantCone,
            &[
                margin(o.dbottom.abs(), STAGNANT, false),
                margin(o.dy.abs(), STAGNANT, false),
                margin(o.drift_late.abs(), STAGNANT_DRIFT, false),
                margin(o.cone_ratio_end, CONE_RATIO, false),
                margin(o.c_end, COHERENT, true) * 5.0,
            ],
            "base and centroid stayed, the top narrowed to a cone".to_string(),
        );
    }

    // 5. rising
    if tip_rose || o.dy >= MOVE {
        let scattered = 1.0 - o.c_end - o.trail_end;
        if o.c_early >= COHERENT && o.c_end < BROKEN && scattered >= SCATTERED {
            return verdict(
                Regime::DisintegratingBubble,
                &[
                    m_tip.max(margin(o.dy, MOVE, true)),
                    margin(o.c_early, COHERENT, true) * 5.0,
                    margin(o.c_end, BROKEN, false),
                    margin(scattered, SCATTERED, true),
                ],
                "rose coherently, then fell apart".to_string(),
            );
        }
        let body_rose = o.dy_body >= MOVE || at_surface;
        if body_rose && o.c_end >= BROKEN && o.c_end + o.trail_end >= COHERENT {
            let m_body = if at_surface {
                1.0
            } else {
                margin(o.dy_body, MOVE, true)
            };
            let why = if o.trail_end >= 0.05 {
                format!(
                    "a coherent body rose, leaving a trail of {:.0} % of the particles",
                    100.0 * o.trail_end
                )
            } else {
                "a coherent body rose".to_string()
            };
            return verdict(
                Regime::RisingBubble,
                &[
                    m_body,
                    margin(o.c_end + o.trail_end, COHERENT, true) * 5.0,
                    margin(o.c_end, BROKEN, true),
                ],
                why,
            );
        }
        return ambiguous(format!("rose but fits no rising regime: {nums}"));
    }
    if base_stays {
        return ambiguous(format!("stagnant, not conical: {nums}"));
    }
    ambiguous(format!(
        "neither stagnant nor moved by {MOVE} W_c (stagnant: |Δȳ|, |Δy_bottom| < {STAGNANT}, late drift < {STAGNANT_DRIFT}): {nums}"
    ))
}
