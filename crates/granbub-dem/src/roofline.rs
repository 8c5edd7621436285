//! The machine's limits for a DEM step (a roofline): what one particle-step needs, in
//! floating-point operations and in bytes moved, and what this machine gives of each, measured
//! (`granbub bench machine`; docs/performance.md, "The physical limit").
//!
//! - **Operations of the contact law**: [`pair_contact_ops`] runs [`pair_contact`] of the
//!   system's law over [`Counted`], a number type that counts every operation it does, so the
//!   count is the law's as written (branch-free, so the same for every contact), not an estimate.
//! - **Memory bandwidth**: [`triad_bandwidth`], the STREAM triad a = b + s c over arrays far
//!   larger than the last-level cache, on 1 or more threads.
//! - **Arithmetic throughput**: [`add_mul_throughput`], independent chains of vector multiplies
//!   and adds (the operations the kernels use; they use no fused multiply-add), in the widest
//!   vectors the engine's kernels run with ([`crate::simd::kernel_set`]).

use crate::contact::batch::pair_contact;
use crate::contact::{ContactParams, NormalForceMode};
use crate::material::{Material, PairParams};
use crate::simd::{F64xN, Real};
use std::cell::Cell;

/// Operations counted by [`Counted`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct OpCount {
    /// Additions and subtractions.
    pub add: u64,
    /// Multiplications.
    pub mul: u64,
    /// Divisions.
    pub div: u64,
    /// Square roots.
    pub sqrt: u64,
    /// Comparisons, minima, maxima, absolute values and selections.
    pub compare: u64,
    /// Sign changes (not floating-point arithmetic: a bit flip).
    pub neg: u64,
}

impl OpCount {
    /// Floating-point operations: additions, multiplications, divisions, square roots and
    /// comparisons, one each (a division or a root costs several times an add on any CPU).
    pub fn flops(&self) -> u64 {
        self.add + self.mul + self.div + self.sqrt + self.compare
    }
}

thread_local! {
    static COUNT: Cell<OpCount> = const { Cell::new(OpCount { add: 0, mul: 0, div: 0, sqrt: 0, compare: 0, neg: 0 }) };
}

fn bump_add(c: &mut OpCount) {
    c.add += 1;
}
fn bump_mul(c: &mut OpCount) {
    c.mul += 1;
}
fn bump_div(c: &mut OpCount) {
    c.div += 1;
}

fn count(f: impl FnOnce(&mut OpCount)) {
    COUNT.with(|c| {
        let mut v = c.get();
        f(&mut v);
        c.set(v);
    });
}

/// An `f64` that counts the operations done on it (per thread), for [`pair_contact_ops`].
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct Counted(pub f64);

macro_rules! counted_op {
    ($tr:ident, $f:ident, $bump:ident, $op:tt) => {
        impl std::ops::$tr for Counted {
            type Output = Counted;
            #[inline]
            fn $f(self, o: Counted) -> Counted {
                count($bump);
                Counted(self.0 $op o.0)
            }
        }
    };
}
counted_op!(Add, add, bump_add, +);
counted_op!(Sub, sub, bump_add, -);
counted_op!(Mul, mul, bump_mul, *);
counted_op!(Div, div, bump_div, /);

impl std::ops::Neg for Counted {
    type Output = Counted;
    fn neg(self) -> Counted {
        count(|c| c.neg += 1);
        Counted(-self.0)
    }
}

impl Real for Counted {
    fn splat(x: f64) -> Self {
        Counted(x)
    }
    fn sqrt(self) -> Self {
        count(|c| c.sqrt += 1);
        Counted(self.0.sqrt())
    }
    fn abs(self) -> Self {
        count(|c| c.compare += 1);
        Counted(self.0.abs())
    }
    fn max(self, o: Self) -> Self {
        count(|c| c.compare += 1);
        Counted(self.0.max(o.0))
    }
    fn min(self, o: Self) -> Self {
        count(|c| c.compare += 1);
        Counted(self.0.min(o.0))
    }
    fn if_gt(self, o: Self, then: Self, otherwise: Self) -> Self {
        count(|c| c.compare += 1);
        if self.0 > o.0 {
            then
        } else {
            otherwise
        }
    }
}

/// The operations of one touching particle pair through the system's contact law
/// ([`crate::system::Law`], [`pair_contact`]: the pair's geometry, the law with its tangential
/// history, the torques), counted on a pair of the paper's bulk particles in a sliding contact.
pub fn pair_contact_ops() -> OpCount {
    let m = Material::paper_bulk();
    let pp = PairParams::mix(&m, &m);
    let p: ContactParams<Counted> = ContactParams::splat(&pp);
    let c = |x: f64| Counted(x);
    let v3 = |a: f64, b: f64, d: f64| [c(a), c(b), c(d)];
    let (r, mass) = (
        0.58e-3,
        6000.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.58e-3_f64.powi(3),
    );
    let mut history = v3(1e-6, -2e-6, 0.5e-6);
    COUNT.with(|k| k.set(OpCount::default()));
    let _ = pair_contact::<crate::system::Law, Counted>(
        &p,
        v3(1.1e-3, 0.2e-3, -0.1e-3),
        (c(r), c(r)),
        (c(mass), c(mass)),
        v3(0.01, -0.02, 0.005),
        (v3(1.0, 2.0, -1.0), v3(-0.5, 0.3, 0.2)),
        &mut history,
        c(1.5e-5),
        NormalForceMode::Unclipped,
    );
    COUNT.with(|k| k.get())
}

/// GB/s of the STREAM triad a[i] = b[i] + s c[i] over three arrays of `mib` MiB each on
/// `threads` threads (each thread its own slice), counting 24 bytes per element (two reads and
/// a write; the write's read for ownership not counted, as STREAM does): the best of `repeats`
/// passes after one to place the pages.
pub fn triad_bandwidth(threads: usize, mib: usize, repeats: usize) -> f64 {
    let n = mib * (1 << 20) / 8;
    let threads = threads.max(1);
    let chunk = n.div_ceil(threads);
    let mut a = vec![0.0f64; n];
    let b = vec![1.0f64; n];
    let c = vec![2.0f64; n];
    let s = 3.0;
    let pass = |a: &mut [f64]| {
        std::thread::scope(|sc| {
            for ((ak, bk), ck) in a
                .chunks_mut(chunk)
                .zip(b.chunks(chunk))
                .zip(c.chunks(chunk))
            {
                sc.spawn(move || {
                    for ((x, y), z) in ak.iter_mut().zip(bk).zip(ck) {
                        *x = y + s * z;
                    }
                });
            }
        });
    };
    pass(&mut a);
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let t0 = std::time::Instant::now();
        pass(&mut a);
        best = best.min(t0.elapsed().as_secs_f64());
    }
    std::hint::black_box(&a);
    24.0 * n as f64 / best / 1e9
}

/// Chains of `x = x * m + a` in vectors of W lanes, [`CHAINS`] independent ones (with 12 the
/// compiler kept the chains in memory and the loop ran 9x slower), `iters` rounds: returns the sum of the lanes (so that nothing is optimised away).
/// Independent chains of [`mul_add_chains`].
const CHAINS: usize = 8;

#[inline(always)]
fn mul_add_chains<const W: usize>(iters: u64) -> f64 {
    let m = F64xN::<W>::splat(0.999_999);
    let a = F64xN::<W>::splat(1e-9);
    let mut x = [F64xN::<W>::splat(1.0); CHAINS];
    for _ in 0..iters {
        for v in x.iter_mut() {
            *v = *v * m + a;
        }
    }
    x.iter().map(|v| v.0.iter().sum::<f64>()).sum()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn mul_add_chains_avx512(iters: u64) -> f64 {
    mul_add_chains::<8>(iters)
}

/// GFLOP/s of vector multiplies and adds (one of each per element and round, no fused
/// multiply-add) on `threads` threads, in 8-lane vectors where the kernels run AVX-512 and in
/// 4-lane ones otherwise: the best of `repeats` timings of 2e7 rounds of [`CHAINS`] chains per
/// thread.
pub fn add_mul_throughput(threads: usize, repeats: usize) -> f64 {
    let iters = 20_000_000u64;
    let wide = crate::simd::avx512();
    let lanes = if wide { 8.0 } else { 4.0 };
    let one = move || {
        #[cfg(target_arch = "x86_64")]
        if wide {
            // SAFETY: avx512() checked that the CPU has AVX-512F.
            return unsafe { mul_add_chains_avx512(iters) };
        }
        mul_add_chains::<4>(iters)
    };
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let t0 = std::time::Instant::now();
        std::thread::scope(|s| {
            for _ in 0..threads.max(1) {
                s.spawn(|| std::hint::black_box(one()));
            }
        });
        best = best.min(t0.elapsed().as_secs_f64());
    }
    // per round and chain: one multiply and one add on each lane
    threads.max(1) as f64 * iters as f64 * CHAINS as f64 * 2.0 * lanes / best / 1e9
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The count of the law: the geometry of [`pair_contact`] as written (one root, two
    /// divisions: 1/|d| and 1/((R_i + R_j)(m_i + m_j))) and a law of some hundred operations;
    /// the same count for any contact (branch-free); and the counted type gives the f64 result.
    #[test]
    fn the_pair_law_is_counted_whole_and_branch_free() {
        let a = pair_contact_ops();
        assert!(a.sqrt >= 1 && a.div >= 2, "{a:?}");
        assert!(a.flops() > 80 && a.flops() < 1000, "{a:?}");
        assert_eq!(pair_contact_ops(), a);
        let x = Counted(1.5) * Counted(2.0) + Counted(0.25);
        assert_eq!(x.0, 3.25);
    }

    /// The measurements give finite, positive rates (their values are the machine's).
    #[test]
    fn machine_rates_are_positive() {
        let bw = triad_bandwidth(1, 8, 1);
        assert!(bw.is_finite() && bw > 0.1, "{bw}");
        let f = add_mul_throughput(1, 1);
        assert!(f.is_finite() && f > 0.1, "{f}");
    }
}
