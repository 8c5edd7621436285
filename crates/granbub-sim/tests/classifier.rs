//! The regime classifier on constructed particle histories (synthetic clouds) of each of the five
//! regimes of section 5, and on ambiguous histories, through the same metrics as real runs.

use granbub_model::Regime;
use granbub_sim::analysis::{cluster_metrics, from_csv, to_csv, FrameMetrics};
use granbub_sim::classifier::{classify, decided, decision, StopReason, Verdict};

const D: f64 = 1e-3; // cluster particle diameter
const WC: f64 = 0.02; // initial cluster width
const FRAMES: usize = 20;

/// Cluster particles on a touching lattice (3 layers deep) filling `inside(x, y)` within a box.
fn cloud(x0: f64, x1: f64, y0: f64, y1: f64, inside: impl Fn(f64, f64) -> bool) -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    let nx = ((x1 - x0) / D).round() as i64;
    let ny = ((y1 - y0) / D).round() as i64;
    for i in 0..nx {
        for j in 0..ny {
            let x = x0 + (i as f64 + 0.5) * D;
            let y = y0 + (j as f64 + 0.5) * D;
            if inside(x, y) {
                for k in 0..3 {
                    v.push([x, y, (k as f64 + 0.5) * D]);
                }
            }
        }
    }
    v
}

/// A W_c-wide rectangle of height `h`, centred at x = 0.1, lower edge at `y0`.
fn rect(w: f64, h: f64, y0: f64) -> Vec<[f64; 3]> {
    cloud(0.1 - 0.5 * w, 0.1 + 0.5 * w, y0, y0 + h, |_, _| true)
}

/// A triangle (cone) of base `b` and height `h` on `y0`.
fn cone(b: f64, h: f64, y0: f64) -> Vec<[f64; 3]> {
    cloud(0.1 - 0.5 * b, 0.1 + 0.5 * b, y0, y0 + h, |x, y| {
        (x - 0.1).abs() <= 0.5 * b * (1.0 - (y - y0) / h)
    })
}

/// Particles scattered far apart (no two within the coherence gap) around (0.1, yc).
fn scattered(n: usize, yc: f64) -> Vec<[f64; 3]> {
    let side = (n as f64).sqrt().ceil() as usize;
    (0..n)
        .map(|k| {
            let (i, j) = (k % side, k / side);
            [
                0.1 + (i as f64 - 0.5 * side as f64) * 3.0 * D,
                yc + (j as f64 - 0.5 * side as f64) * 3.0 * D,
                0.5 * D,
            ]
        })
        .collect()
}

fn metrics(t: f64, pos: &[[f64; 3]]) -> FrameMetrics {
    let r = vec![0.5 * D; pos.len()];
    let ph = vec![1u8; pos.len()];
    cluster_metrics(t, pos, &r, &ph, None)
}

fn history(shape: impl Fn(f64) -> Vec<[f64; 3]>) -> Vec<FrameMetrics> {
    (0..FRAMES)
        .map(|k| {
            let f = k as f64 / (FRAMES - 1) as f64;
            metrics(f, &shape(f))
        })
        .collect()
}

fn check(v: &Verdict, want: Option<Regime>) {
    assert_eq!(v.regime, want, "{v:?}");
    if want.is_none() {
        assert_eq!(v.name(), "ambiguous");
        assert!(v.reason.starts_with("ambiguous:"), "{v:?}");
        assert_eq!(v.confidence, "none");
    } else {
        assert_ne!(v.confidence, "none");
    }
}

/// Isolated particles (gaps of one diameter, four times the coherence gap) on a lattice of
/// spacing 2 D, 10 across x around x = 0.1 and 2 deep, filling rows upwards from `y0`: a trail
/// left behind.
fn trail(n: usize, y0: f64) -> Vec<[f64; 3]> {
    (0..n)
        .map(|k| {
            let (i, z, row) = (k % 10, (k / 10) % 2, k / 20);
            [
                0.1 + (i as f64 - 4.5) * 2.0 * D,
                y0 + 2.0 * D * row as f64,
                (0.5 + 2.0 * z as f64) * D,
            ]
        })
        .collect()
}

#[test]
fn rising_bubble() {
    let h = history(|f| rect(WC, WC, 0.03 + 3.0 * WC * f));
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, Some(Regime::RisingBubble));
    assert_eq!(v.confidence, "high", "{v:?}");
    // Same history cut short by reaching the surface.
    check(
        &classify(&h[..8], WC, StopReason::ReachedSurface),
        Some(Regime::RisingBubble),
    );
}

#[test]
fn rising_bubble_with_a_trail_is_not_disintegrating() {
    // The body rises 3 W_c and sheds a quarter of its particles as a trail of single particles
    // along its path (section 5: "leave behind a trail of particles in the bulk phase").
    let n = rect(WC, WC, 0.03).len();
    let n_trail = n / 4;
    let h = history(|f| {
        let y = 0.03 + 3.0 * WC * f;
        let shed = (n_trail as f64 * f).round() as usize;
        let mut p = rect(WC, WC, y);
        p.truncate(n - shed);
        p.extend(trail(shed, 0.03));
        p
    });
    let e = h.last().unwrap();
    assert!(e.coherence < 0.8 && e.coherence > 0.7, "{e:?}");
    assert!((e.trail_share - 0.25).abs() < 0.02, "{e:?}");
    assert_eq!(e.fragment_share, 0.0, "{e:?}");
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, Some(Regime::RisingBubble));
    // the end state is the median over the last two vibration periods (0.2 s of the 1 s
    // history): the trail still grows there, 22 % at the middle of that span, 25 % at its end
    assert!(v.reason.contains("trail of 22 %"), "{v:?}");
}

#[test]
fn rising_finger() {
    // Narrows to a fifth of its width while its top rises (area kept).
    let h = history(|f| {
        let w = WC * (1.0 - 0.8 * f);
        rect(w, WC * WC / w, 0.03)
    });
    check(
        &classify(&h, WC, StopReason::EndTime),
        Some(Regime::RisingFinger),
    );
}

#[test]
fn rising_finger_out_of_a_wide_remnant() {
    // A wide remnant stays at the base (W_c wide, 0.7 W_c high) while a 0.2 W_c thin stream
    // rises out of it to 3 W_c above the start: the all-particle width stays W_c, only the
    // leading part is thin.
    let h = history(|f| {
        let mut p = rect(WC, 0.7 * WC, 0.03);
        let len = 0.3 * WC / 0.2 * (0.2 + 0.8 * f) * 1.5;
        p.extend(rect(0.2 * WC, len, 0.03 + 0.7 * WC));
        p
    });
    let e = h.last().unwrap();
    assert!(e.extent_x > 0.8 * WC, "whole width stays: {e:?}");
    assert!(e.lead_width < 0.3 * WC, "{e:?}");
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, Some(Regime::RisingFinger));
}

#[test]
fn disintegrating_bubble() {
    let h = rise_then_break_up();
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, Some(Regime::DisintegratingBubble));
    assert!(h.last().unwrap().coherence < 0.05, "{:?}", h.last());
}

#[test]
fn bubble_breaking_into_fragments_beside_each_other_disintegrates() {
    // Rises coherent, then breaks into four side-by-side chunks with gaps (gas pockets).
    let h = history(|f| {
        let y = 0.03 + 3.0 * WC * f;
        if f < 0.6 {
            rect(WC, WC, y)
        } else {
            let mut p = Vec::new();
            for k in 0..4 {
                let x0 = 0.1 - 0.9 * WC + k as f64 * 0.45 * WC;
                p.extend(cloud(x0, x0 + 0.3 * WC, y, y + 0.8 * WC, |_, _| true));
            }
            p
        }
    });
    let e = h.last().unwrap();
    assert_eq!(e.fragments, 4, "{e:?}");
    assert!(e.fragment_share > 0.7, "{e:?}");
    check(
        &classify(&h, WC, StopReason::EndTime),
        Some(Regime::DisintegratingBubble),
    );
}

#[test]
fn sinking_droplet() {
    let h = history(|f| rect(WC, WC, 0.05 - 1.5 * WC * f));
    check(
        &classify(&h, WC, StopReason::EndTime),
        Some(Regime::SinkingDroplet),
    );
    // Flattening while it sinks to the bottom, stopped there.
    let h = history(|f| rect(WC * (1.0 + f), WC / (1.0 + f), 0.03 - 0.025 * f));
    check(
        &classify(&h, WC, StopReason::ReachedBottom),
        Some(Regime::SinkingDroplet),
    );
}

#[test]
fn sinking_droplet_that_splits() {
    // Sinks 1.5 W_c, flattens, and performs a binary split: two halves drifting apart.
    let h = history(|f| {
        let y = 0.06 - 1.5 * WC * f;
        if f < 0.5 {
            rect(WC, WC, y)
        } else {
            let gap = 0.6 * WC * (f - 0.5);
            let mut p = cloud(
                0.1 - 0.75 * WC - gap,
                0.1 - gap,
                y,
                y + 0.65 * WC,
                |_, _| true,
            );
            p.extend(cloud(
                0.1 + gap,
                0.1 + 0.75 * WC + gap,
                y,
                y + 0.65 * WC,
                |_, _| true,
            ));
            p
        }
    });
    assert_eq!(h.last().unwrap().fragments, 2);
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, Some(Regime::SinkingDroplet));
    assert!(v.reason.contains("split into 2 parts"), "{v:?}");
}

#[test]
fn stagnant_cone() {
    // The square turns into a cone of the same area on the same base line.
    let h = history(|f| {
        if f < 0.3 {
            rect(WC, WC, 0.03)
        } else {
            cone(1.4 * WC, WC / 0.7, 0.03)
        }
    });
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, Some(Regime::StagnantCone));
    let e = h.last().unwrap();
    assert!(e.top_width < 0.5 * e.bottom_width, "{e:?}");
}

#[test]
fn stagnant_cone_with_a_rising_tip() {
    // Same base W_c, same area: the cone is twice as high, so its top (95 % height) rises by
    // more than MOVE while the base stays (section 5: particles at the top "rearrange to an
    // incipient granular finger" and "rest on top of the granular cluster").
    let h = history(|f| {
        if f < 0.3 {
            rect(WC, WC, 0.03)
        } else {
            cone(WC, 2.0 * WC, 0.03)
        }
    });
    let (s, e) = (&h[0], h.last().unwrap());
    assert!((e.y_top - s.y_top) / WC > 0.5, "tip rose: {s:?} {e:?}");
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, Some(Regime::StagnantCone));
}

#[test]
fn slowly_sinking_cone_is_not_stagnant() {
    // A cone that sinks steadily by 0.24 W_c: centroid and base moved less than STAGNANT, but
    // the late half still drifts (0.11 W_c), so it is not stagnant.
    let h = history(|f| cone(1.4 * WC, WC / 0.7, 0.05 - 0.24 * WC * f));
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, None);
    assert!(v.reason.contains("late drift -0.11"), "{v:?}");
    assert!(v.reason.contains("Δy_bottom = -0.24"), "{v:?}");
    // Sinking faster (0.4 W_c): neither stagnant nor sunk by MOVE.
    let h = history(|f| cone(1.4 * WC, WC / 0.7, 0.05 - 0.4 * WC * f));
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, None);
    assert!(v.reason.contains("neither stagnant"), "{v:?}");
    // The same cone at rest is a stagnant cone.
    let h = history(|_| cone(1.4 * WC, WC / 0.7, 0.05));
    check(
        &classify(&h, WC, StopReason::EndTime),
        Some(Regime::StagnantCone),
    );
}

#[test]
fn ambiguous_histories_say_so() {
    // Stagnant but square: no cone.
    let h = history(|_| rect(WC, WC, 0.03));
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, None);
    assert!(v.reason.contains("not conical"), "{v:?}");
    // Moved up by 0.35 W_c only: neither stagnant nor rising.
    let h = history(|f| rect(WC, WC, 0.03 + 0.35 * WC * f));
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, None);
    assert!(v.reason.contains("neither stagnant"), "{v:?}");
    // Rose, but scattered from the start: never coherent, so not a disintegrating *bubble*.
    let n = rect(WC, WC, 0.03).len() / 3;
    let h = history(|f| scattered(n, 0.04 + 2.0 * WC * f));
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, None);
    assert!(v.reason.contains("rose but fits no rising regime"), "{v:?}");
    // Too short a history.
    let h = history(|f| rect(WC, WC, 0.03 + 3.0 * WC * f));
    check(&classify(&h[..3], WC, StopReason::EndTime), None);
}

#[test]
fn metrics_of_a_square() {
    let m = metrics(0.0, &rect(WC, WC, 0.03));
    assert!((m.coherence - 1.0).abs() < 1e-12);
    assert_eq!(m.fragments, 1);
    assert!((m.centroid_y - 0.04).abs() < 1e-9, "{m:?}");
    assert!((m.body_centroid_y - 0.04).abs() < 1e-9, "{m:?}");
    assert!((m.aspect_ratio - 1.0).abs() < 0.05, "{m:?}");
    assert!((m.extent_x - 0.9 * WC).abs() < 1.5 * D, "{m:?}");
    assert!((m.lead_width - 0.9 * WC).abs() < 1.5 * D, "{m:?}");
    assert_eq!(m.trail_share, 0.0);
    assert_eq!(m.fragment_share, 0.0);
    // Two far-apart parts, 40 % below 60 %: two fragments, coherence 0.6; the lower part is a
    // fragment (a group of fragment size), not a trail.
    let mut two = rect(WC, 0.4 * WC, 0.03);
    two.extend(rect(WC, 0.6 * WC, 0.08));
    let m = metrics(0.0, &two);
    assert!((m.coherence - 0.6).abs() < 1e-12, "{m:?}");
    assert_eq!(m.fragments, 2);
    assert_eq!(m.trail_share, 0.0, "{m:?}");
    assert!((m.fragment_share - 0.4).abs() < 1e-12, "{m:?}");
    // Single particles below the body are a trail.
    let mut t = rect(WC, WC, 0.05);
    let n = t.len();
    t.extend(trail(n / 9, 0.01));
    let m = metrics(0.0, &t);
    assert!(
        (m.trail_share - (n / 9) as f64 / (n + n / 9) as f64).abs() < 1e-12,
        "{m:?}"
    );
}

#[test]
fn cluster_csv_round_trips_and_reads_older_files() {
    let h = history(|f| rect(WC, WC, 0.03 + WC * f));
    let back = from_csv(&to_csv(&h)).unwrap();
    assert_eq!(back.len(), h.len());
    for (a, b) in h.iter().zip(&back) {
        for (x, y) in a.values().iter().zip(b.values()) {
            assert!(x == &y || (x.is_nan() && y.is_nan()) || ((x - y) / x).abs() < 1e-6);
        }
    }
    // A file of an older granbub (16 columns) reads with the newer metrics NaN.
    let old = "time,centroid_x,centroid_y,velocity_y,extent_x,extent_y,aspect_ratio,y_top,y_bottom,coherence,fragments,top_width,bottom_width,trail_share,bed_surface,u_c_star\n\
               0.1,0.1,0.04,0,0.018,0.018,1,0.049,0.031,1,1,0.018,0.018,0,0.06,1.2\n";
    let f = from_csv(old).unwrap();
    assert_eq!(f[0].fragments, 1);
    assert!(f[0].lead_width.is_nan() && f[0].eps_cluster.is_nan());
    assert_eq!(f[0].u_c_star, 1.2);
    assert!(from_csv("time,nonsense\n0,1\n")
        .unwrap_err()
        .contains("unknown column `nonsense`"));
}

/// A cluster of d* > 1 and Δρ* < 1, whose verdicts are final once clear.
const BIG_LIGHT: (f64, f64) = (1.75, 0.5);

/// The decided stop on a history of a cluster of (d*, Δρ*) = `cluster`: the first frame at which
/// `decided` fires (None: never).
fn first_decided(
    h: &[FrameMetrics],
    after: f64,
    hold: f64,
    cluster: (f64, f64),
) -> Option<(f64, Regime)> {
    let mut verdicts = Vec::new();
    for k in 1..=h.len() {
        verdicts.push(decision(&h[..k], WC));
        if let Some(r) = decided(&verdicts, after, hold, cluster) {
            return Some((h[k - 1].time, r));
        }
    }
    None
}

#[test]
fn decided_stop_fires_once_a_high_verdict_has_held() {
    // A bubble rising 3 W_c over the run: rising_bubble with high confidence from Δȳ ≥ 0.75 W_c
    // (a quarter of the run) on; held for 0.2 of the run, after 0.1 of it.
    let h = history(|f| rect(WC, WC, 0.03 + 3.0 * WC * f));
    let (t, r) = first_decided(&h, 0.1, 0.2, BIG_LIGHT).expect("decided");
    assert_eq!(r, Regime::RisingBubble);
    assert!(t > 0.3 && t < 0.6, "{t}");
    assert_eq!(
        classify(&h, WC, StopReason::EndTime).regime,
        Some(Regime::RisingBubble),
        "the full run gives the same regime"
    );
    // Not before `after`, and not before the verdict held for `hold`.
    assert!(first_decided(&h, 0.9, 0.2, BIG_LIGHT).unwrap().0 >= 0.9);
    let late = first_decided(&h, 0.0, 0.5, BIG_LIGHT).unwrap().0;
    assert!(late >= t + 0.25, "{late} vs {t}");
    // A sinking droplet too.
    let h = history(|f| rect(WC, WC, 0.08 - 2.5 * WC * f));
    assert_eq!(
        first_decided(&h, 0.1, 0.2, BIG_LIGHT).map(|d| d.1),
        Some(Regime::SinkingDroplet)
    );
    // A stagnant cone never stops early (it must be shown not to sink slowly), nor does an
    // ambiguous history.
    let h = history(|_| cone(1.4 * WC, WC / 0.7, 0.05));
    assert_eq!(
        classify(&h, WC, StopReason::EndTime).regime,
        Some(Regime::StagnantCone)
    );
    assert_eq!(first_decided(&h, 0.0, 0.0, BIG_LIGHT), None);
    let h = history(|f| rect(WC, WC, 0.03 + 0.35 * WC * f));
    assert_eq!(first_decided(&h, 0.0, 0.0, BIG_LIGHT), None);
}

/// The history of [`disintegrating_bubble`]: a coherent bubble rises 1.5 W_c in the first half
/// of the run (a rising bubble of high confidence from Δȳ = 0.75 W_c on), then falls apart.
fn rise_then_break_up() -> Vec<FrameMetrics> {
    let n = rect(WC, WC, 0.03).len() / 3;
    history(|f| {
        if f < 0.5 {
            rect(WC, WC, 0.03 + 3.0 * WC * f)
        } else {
            scattered(n, 0.03 + 1.5 * WC + 0.5 * WC + WC * (f - 0.5))
        }
    })
}

#[test]
fn a_bubble_that_may_still_disintegrate_is_not_decided_early() {
    let h = rise_then_break_up();
    assert_eq!(
        classify(&h, WC, StopReason::EndTime).regime,
        Some(Regime::DisintegratingBubble)
    );
    // Elsewhere the coherent rise stops the run as a rising bubble before the break-up...
    for cluster in [BIG_LIGHT, (0.5, 0.9), (1.5, 1.1), (1.0, 1.1)] {
        let (t, r) = first_decided(&h, 0.1, 0.1, cluster).expect("decided");
        assert_eq!(r, Regime::RisingBubble, "{cluster:?}");
        assert!(t < 0.5, "{cluster:?}: {t}");
    }
    // ...but not where the paper finds disintegrating bubbles (d* < 1, Δρ* > 1): there the run
    // goes on through the break-up, and stops once the disintegration is clear, with the regime
    // of the whole run.
    for cluster in [(0.5, 1.1), (0.75, 1.03), (0.99, 1.01)] {
        let (t, r) = first_decided(&h, 0.1, 0.1, cluster).expect("decided");
        assert_eq!(r, Regime::DisintegratingBubble, "{cluster:?}");
        assert!(t > 0.5, "{cluster:?}: {t}");
    }
    // Before the break-up it is not decided at all.
    assert_eq!(first_decided(&h[..h.len() / 2], 0.1, 0.1, (0.5, 1.1)), None);
    // A sinking droplet of small, heavy particles is decided early as before.
    let h = history(|f| rect(WC, WC, 0.08 - 2.5 * WC * f));
    assert_eq!(
        first_decided(&h, 0.1, 0.2, (0.5, 1.1)).map(|d| d.1),
        Some(Regime::SinkingDroplet)
    );
}

#[test]
fn which_verdicts_may_still_change() {
    use granbub_sim::classifier::may_still_change;
    for (d, r) in [(0.5, 1.1), (1.75, 1.2), (2.0, 0.9), (1.75, 0.5)] {
        assert!(may_still_change(Regime::StagnantCone, d, r));
        assert!(!may_still_change(Regime::SinkingDroplet, d, r));
        assert!(!may_still_change(Regime::RisingFinger, d, r));
        assert!(!may_still_change(Regime::DisintegratingBubble, d, r));
    }
    assert!(may_still_change(Regime::RisingBubble, 0.5, 1.1));
    assert!(!may_still_change(Regime::RisingBubble, 0.5, 1.0));
    assert!(!may_still_change(Regime::RisingBubble, 1.0, 1.1));
    assert!(!may_still_change(Regime::RisingBubble, 1.75, 0.5));
}

/// The end state does not hang on one frame: a history whose body share flickers frame to frame
/// over its end (pieces parting and rejoining) gets the same verdict whichever way its last
/// frame falls, and a verdict that a single last frame would flip stays.
#[test]
fn a_flickering_end_is_read_over_the_last_periods() {
    // 201 frames over 8 s (0.04 s apart, as a run's metrics): a coherent rise, then, from 6 s,
    // a body share that alternates between a broken and a whole cluster, mostly broken
    let base: Vec<FrameMetrics> = (0..201)
        .map(|k| {
            let t = 0.04 * k as f64;
            let y = 0.03 + 0.3 * WC * t;
            let mut m = metrics(t, &rect(WC, WC, y));
            if t >= 6.0 {
                let broken = k % 3 != 0;
                m.coherence = if broken { 0.30 } else { 0.85 };
                m.fragment_share = if broken { 0.6 } else { 0.1 };
                m.fragments = if broken { 3 } else { 1 };
            }
            m
        })
        .collect();
    let with_last = |c: f64| {
        let mut h = base.clone();
        let e = h.last_mut().unwrap();
        e.coherence = c;
        e.fragment_share = if c < 0.5 { 0.6 } else { 0.1 };
        e.fragments = if c < 0.5 { 3 } else { 1 };
        h
    };
    let broken_last = classify(&with_last(0.30), WC, StopReason::EndTime);
    let whole_last = classify(&with_last(0.85), WC, StopReason::EndTime);
    assert_eq!(
        broken_last.regime,
        Some(Regime::DisintegratingBubble),
        "{broken_last:?}"
    );
    assert_eq!(whole_last.regime, broken_last.regime, "{whole_last:?}");
    // the other way round: whole over the end, one broken last frame
    let mostly_whole: Vec<FrameMetrics> = base
        .iter()
        .map(|m| {
            let mut m = *m;
            if m.time >= 6.0 {
                m.coherence = 0.85;
                m.fragment_share = 0.1;
                m.fragments = 1;
            }
            m
        })
        .collect();
    let mut flick = mostly_whole.clone();
    let e = flick.last_mut().unwrap();
    e.coherence = 0.30;
    e.fragment_share = 0.6;
    e.fragments = 3;
    let a = classify(&mostly_whole, WC, StopReason::EndTime);
    let b = classify(&flick, WC, StopReason::EndTime);
    assert_ne!(a.regime, Some(Regime::DisintegratingBubble), "{a:?}");
    assert_eq!(
        b.regime, a.regime,
        "one broken last frame flips nothing: {b:?}"
    );
}
