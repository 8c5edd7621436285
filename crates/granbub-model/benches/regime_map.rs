//! Classify the full 1000 × 1000 (d*, Δρ*) grid of Fig. 4 (d* 0.5–3, Δρ* 0–2).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use granbub_model::{ConeBand, ModelInputs, Regime, RegimeMap};

const N: usize = 1000;

fn classify_grid(map: &RegimeMap) -> [usize; 5] {
    let mut counts = [0usize; 5];
    for i in 0..N {
        let d = 0.5 + 2.5 * i as f64 / (N - 1) as f64;
        // Neutral buoyancy limit once per d* column.
        let col = map.column(d).expect("valid d*");
        for j in 0..N {
            let drho = 2.0 * j as f64 / (N - 1) as f64;
            let r: Regime = col.classify(drho);
            counts[r as usize] += 1;
        }
    }
    counts
}

fn bench(c: &mut Criterion) {
    let plain = RegimeMap::paper();
    let band = ConeBand::new(vec![(1.05, 1.05), (2.0, 1.4), (3.0, 1.6)]).unwrap();
    let cone = RegimeMap::new(ModelInputs::paper(), 0.15, Some(band)).unwrap();
    let mut g = c.benchmark_group("regime_map");
    g.sample_size(30);
    g.bench_function("1000x1000_w0.15", |b| {
        b.iter(|| classify_grid(black_box(&plain)))
    });
    g.bench_function("1000x1000_w0.15_cone", |b| {
        b.iter(|| classify_grid(black_box(&cone)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
