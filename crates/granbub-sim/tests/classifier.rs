//! The regime classifier on constructed particle histories (synthetic clouds) of each of the five
//! regimes of section 5, and on ambiguous histories, through the same metrics as real runs.

use granbub_model::Regime;
use granbub_sim::analysis::{cluster_metrics, FrameMetrics};
use granbub_sim::classifier::{classify, StopReason, Verdict};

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
fn disintegrating_bubble() {
    let n = rect(WC, WC, 0.03).len() / 3;
    let h = history(|f| {
        if f < 0.5 {
            rect(WC, WC, 0.03 + 3.0 * WC * f)
        } else {
            scattered(n, 0.03 + 1.5 * WC + 0.5 * WC + WC * (f - 0.5))
        }
    });
    let v = classify(&h, WC, StopReason::EndTime);
    check(&v, Some(Regime::DisintegratingBubble));
    assert!(h.last().unwrap().coherence < 0.05, "{:?}", h.last());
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
    assert!(v.reason.contains("moved between"), "{v:?}");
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
    assert!((m.aspect_ratio - 1.0).abs() < 0.05, "{m:?}");
    assert!((m.extent_x - 0.9 * WC).abs() < 1.5 * D, "{m:?}");
    assert_eq!(m.trail_share, 0.0);
    // Two far-apart parts, 40 % below 60 %: two fragments, coherence 0.6, the lower part a trail.
    let mut two = rect(WC, 0.4 * WC, 0.03);
    two.extend(rect(WC, 0.6 * WC, 0.08));
    let m = metrics(0.0, &two);
    assert!((m.coherence - 0.6).abs() < 1e-12, "{m:?}");
    assert_eq!(m.fragments, 2);
    assert!((m.trail_share - 0.4).abs() < 1e-12, "{m:?}");
}
