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

/// Lanes of the SIMD type [`F64x8`]: 8 f64, two AVX2 vectors or one AVX-512 vector.
pub const LANES: usize = 8;

/// A number type the contact sub-models are written over: `f64` for one contact (the walls), and
/// [`F64x8`] for eight contacts at once (the particle pairs). Every operation is the correctly
/// rounded IEEE operation lane by lane (no fused multiply-add), so a contact gives the same bits
/// whichever type computes it.
pub trait Real:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
{
    /// A comparison result, one truth value per lane.
    type Mask: Copy;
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
    /// `self > other`, lane by lane (false where either is NaN).
    fn gt(self, other: Self) -> Self::Mask;
    /// `a` where `m` holds, else `b`, lane by lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

impl Real for f64 {
    type Mask = bool;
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
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
}

/// Eight f64 lanes operated on together: plain arrays whose lane-wise loops the compiler turns
/// into vector instructions (AVX2 or AVX-512, [`avx512`]), with the IEEE result of each lane.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(transparent)]
pub struct F64x8(pub [f64; LANES]);

impl F64x8 {
    /// Applies `f` lane by lane.
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        F64x8(std::array::from_fn(|l| f(self.0[l])))
    }

    /// Combines two vectors lane by lane with `f`.
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        F64x8(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }
}

macro_rules! lane_op {
    ($tr:ident, $m:ident, $op:tt) => {
        impl std::ops::$tr for F64x8 {
            type Output = F64x8;
            #[inline(always)]
            fn $m(self, o: F64x8) -> F64x8 {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl std::ops::Neg for F64x8 {
    type Output = F64x8;
    #[inline(always)]
    fn neg(self) -> F64x8 {
        self.map(|a| -a)
    }
}

impl Real for F64x8 {
    type Mask = [bool; LANES];
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F64x8([x; LANES])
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
    fn gt(self, other: Self) -> [bool; LANES] {
        std::array::from_fn(|l| self.0[l] > other.0[l])
    }
    #[inline(always)]
    fn select(m: [bool; LANES], a: Self, b: Self) -> Self {
        F64x8(std::array::from_fn(|l| if m[l] { a.0[l] } else { b.0[l] }))
    }
}
