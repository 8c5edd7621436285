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

/// The instruction set the hot loops run with now: `"avx512"` or `"avx2"` (the build's
/// x86-64-v3 baseline, also on an AVX-512 CPU under [`force_baseline`]); `"portable"` on other
/// architectures.
pub fn kernel_set() -> &'static str {
    if avx512() {
        "avx512"
    } else if cfg!(target_arch = "x86_64") {
        "avx2"
    } else {
        "portable"
    }
}

/// Runs the baseline versions even on an AVX-512 CPU (`true`): for the test that both versions
/// give the same bits, and for timing the baseline as on a CPU without AVX-512
/// (`granbub bench dem --kernels avx2`); process-wide.
pub fn force_baseline(on: bool) {
    FORCE_BASELINE.store(on, Ordering::Relaxed);
}

/// Asks the cache for element `k` of `s`: the lines of its first and its last byte (the whole
/// element for one of at most 65 bytes); nothing past the end. A hint only: no effect on any value.
#[inline(always)]
pub(crate) fn prefetch<T>(s: &[T], k: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(e) = s.get(k) {
        let p = e as *const T as *const i8;
        // SAFETY: a prefetch only hints the cache and cannot fault; both addresses lie in
        // element k.
        unsafe {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            _mm_prefetch::<_MM_HINT_T0>(p);
            if std::mem::size_of::<T>() > 1 {
                _mm_prefetch::<_MM_HINT_T0>(p.add(std::mem::size_of::<T>() - 1));
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (s, k);
}

/// Lanes of a contact batch and of the SIMD type [`F64x8`]: 8 f64, two AVX2 vectors or one
/// AVX-512 vector.
pub const LANES: usize = 8;

/// A number type the contact sub-models are written over: `f64` for one contact (the walls), and
/// [`F64xN`] for N contacts at once (the particle pairs). Every operation is the correctly rounded
/// IEEE operation lane by lane (no fused multiply-add), so a contact gives the same bits whichever
/// type computes it.
pub trait Real:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
{
    /// The value `x` in every lane.
    fn splat(x: f64) -> Self;
    /// Square root (IEEE, correctly rounded).
    fn sqrt(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// The larger of two values, lane by lane ([`f64::max`]: a NaN lane gives the other value).
    fn max(self, other: Self) -> Self;
    /// The smaller of two values, lane by lane ([`f64::min`]).
    fn min(self, other: Self) -> Self;
    /// `then` where `self > other`, else `otherwise`, lane by lane (`otherwise` where either is
    /// NaN). The comparison and the choice in one operation, so that a vector version keeps its
    /// mask in a register.
    fn if_gt(self, other: Self, then: Self, otherwise: Self) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        f64::min(self, other)
    }
    #[inline(always)]
    fn if_gt(self, other: Self, then: Self, otherwise: Self) -> Self {
        if self > other {
            then
        } else {
            otherwise
        }
    }
}

/// N f64 lanes operated on together: plain arrays whose lane-wise loops the compiler turns into
/// vector instructions, with the IEEE result of each lane. [`F64x8`] is one AVX-512 vector;
/// [`F64x4`] one AVX2 vector (the batch kernel runs its eight lanes as two of them on AVX2, which
/// keeps the kernel's values in the 16 vector registers instead of spilling them).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
pub struct F64xN<const N: usize>(pub [f64; N]);

/// Eight lanes: a whole contact batch.
pub type F64x8 = F64xN<LANES>;

/// Four lanes: half a contact batch, one AVX2 vector.
pub type F64x4 = F64xN<4>;

impl<const N: usize> Default for F64xN<N> {
    fn default() -> Self {
        F64xN([0.0; N])
    }
}

impl<const N: usize> F64xN<N> {
    /// Applies `f` lane by lane.
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        F64xN(std::array::from_fn(|l| f(self.0[l])))
    }

    /// Combines two vectors lane by lane with `f`.
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        F64xN(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    /// Lanes `start .. start + N` of `a`: one bounds check and one vector load (a lane-by-lane
    /// copy left a bounds check per lane and, inside a closure, kept the AVX-512 kernel from
    /// inlining its loads: docs/performance.md, 2026-12-22).
    #[inline(always)]
    pub fn load(a: &[f64], start: usize) -> Self {
        let lanes: &[f64; N] = a[start..start + N]
            .try_into()
            .expect("a slice of N lanes is an array of N lanes");
        F64xN(*lanes)
    }

    /// Writes the lanes to `a[start .. start + N]`.
    #[inline(always)]
    pub fn store(self, a: &mut [f64], start: usize) {
        a[start..start + N].copy_from_slice(&self.0);
    }
}

macro_rules! lane_op {
    ($tr:ident, $m:ident, $op:tt) => {
        impl<const N: usize> std::ops::$tr for F64xN<N> {
            type Output = F64xN<N>;
            #[inline(always)]
            fn $m(self, o: F64xN<N>) -> F64xN<N> {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const N: usize> std::ops::Neg for F64xN<N> {
    type Output = F64xN<N>;
    #[inline(always)]
    fn neg(self) -> F64xN<N> {
        self.map(|a| -a)
    }
}

impl<const N: usize> Real for F64xN<N> {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F64xN([x; N])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        self.zip(other, f64::max)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        self.zip(other, f64::min)
    }
    #[inline(always)]
    fn if_gt(self, other: Self, then: Self, otherwise: Self) -> Self {
        F64xN(std::array::from_fn(|l| {
            if self.0[l] > other.0[l] {
                then.0[l]
            } else {
                otherwise.0[l]
            }
        }))
    }
}
