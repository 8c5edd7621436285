//! Deterministic data parallelism helpers.
//!
//! Work is split into chunks of a **fixed** size ([`CHUNK`]) that does not depend on the number of
//! threads; every reduction combines per-chunk results in chunk order. Together with "each contact
//! computed once, stored, then summed per particle in list order" this makes results bitwise
//! identical for any thread count.

/// Particles (or rows) per work chunk.
pub const CHUNK: usize = 512;

/// Number of chunks covering `n` items.
#[inline]
pub fn n_chunks(n: usize) -> usize {
    n.div_ceil(CHUNK)
}

/// Range of chunk `c` for `n` items.
#[inline]
pub fn chunk_range(c: usize, n: usize) -> std::ops::Range<usize> {
    let a = c * CHUNK;
    a..((a + CHUNK).min(n))
}

/// A raw pointer to a slice that several threads write through at **disjoint** indices.
#[derive(Clone, Copy)]
pub struct SharedMut<T> {
    ptr: *mut T,
    len: usize,
}

unsafe impl<T: Send> Send for SharedMut<T> {}
unsafe impl<T: Send> Sync for SharedMut<T> {}

impl<T> SharedMut<T> {
    pub fn new(s: &mut [T]) -> Self {
        SharedMut {
            ptr: s.as_mut_ptr(),
            len: s.len(),
        }
    }

    /// A mutable sub-slice.
    ///
    /// # Safety
    /// No two live sub-slices obtained from the same `SharedMut` may overlap, and the source slice
    /// must outlive them and not be accessed otherwise meanwhile.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn slice(&self, r: std::ops::Range<usize>) -> &mut [T] {
        assert!(r.start <= r.end && r.end <= self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start)
    }

    /// Writes element `i`.
    ///
    /// # Safety
    /// No other thread may read or write element `i` meanwhile (each index written by one owner).
    #[inline(always)]
    pub unsafe fn write(&self, i: usize, v: T) {
        debug_assert!(i < self.len);
        self.ptr.add(i).write(v)
    }
}

/// Maps every chunk of `n` items through `f`, in parallel when there is more than one chunk, and
/// returns the results in chunk order. A single chunk runs inline on the caller's thread (small
/// systems then pay no thread hand-off per step).
pub fn map_chunks<T, F>(n: usize, f: F) -> Vec<T>
where
    T: Send,
    F: Fn(usize) -> T + Sync + Send,
{
    use rayon::prelude::*;
    let nc = n_chunks(n);
    if nc <= 1 {
        (0..nc).map(f).collect()
    } else {
        (0..nc).into_par_iter().map(f).collect()
    }
}
