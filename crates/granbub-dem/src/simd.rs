//! Run-time choice of the instruction set of the hot loops: the pair pass and the batched contact
//! kernel are compiled twice, for the build's baseline (x86-64-v3: AVX2 + FMA) and for AVX-512F,
//! and the AVX-512 versions run where the CPU has it. Both do the same correctly rounded
//! operations in the same order (no fused multiply-add), so they give the same bits.

use std::sync::atomic::{AtomicBool, Ordering};

static FORCE_BASELINE: AtomicBool = AtomicBool::new(false);

/// Whether the AVX-512 versions run: the CPU has AVX-512F and [`force_baseline`] is off.
#[inline]
pub fn avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !FORCE_BASELINE.load(Ordering::Relaxed) && std::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Runs the baseline versions even on an AVX-512 CPU (`true`), for the test that both versions
/// give the same bits; process-wide.
pub fn force_baseline(on: bool) {
    FORCE_BASELINE.store(on, Ordering::Relaxed);
}
