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

/// Maps blocks `0..n_blocks` through `f` in two rounds, even blocks (in parallel), then odd ones,
/// and returns the results in block order. Blocks of one round may then write to their own and
/// the next block's items: no two blocks running at once write the same items, and each item
/// receives the writes of its block's predecessor and its own in an order fixed by the blocks
/// alone (not by the thread count).
pub fn map_blocks_alternating<T, F>(n_blocks: usize, f: F) -> Vec<T>
where
    T: Send,
    F: Fn(usize) -> T + Sync + Send,
{
    use rayon::prelude::*;
    let round = |first: usize| -> Vec<T> {
        let count = n_blocks.saturating_sub(first).div_ceil(2);
        if count <= 1 {
            (0..count).map(|k| f(first + 2 * k)).collect()
        } else {
            (0..count)
                .into_par_iter()
                .map(|k| f(first + 2 * k))
                .collect()
        }
    };
    let even = round(0);
    let odd = round(1);
    let mut out = Vec::with_capacity(n_blocks);
    let (mut e, mut o) = (even.into_iter(), odd.into_iter());
    for b in 0..n_blocks {
        out.extend(if b % 2 == 0 { e.next() } else { o.next() });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn alternating_blocks_run_even_then_odd_and_return_in_block_order() {
        for n_blocks in [0, 1, 2, 5, 8] {
            let order = Mutex::new(Vec::new());
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(3)
                .build()
                .unwrap();
            let out = pool.install(|| {
                map_blocks_alternating(n_blocks, |b| {
                    order.lock().unwrap().push(b);
                    10 * b
                })
            });
            assert_eq!(out, (0..n_blocks).map(|b| 10 * b).collect::<Vec<_>>());
            let order = order.into_inner().unwrap();
            let evens = n_blocks.div_ceil(2);
            assert_eq!(order.len(), n_blocks);
            assert!(order[..evens].iter().all(|b| b % 2 == 0), "{order:?}");
            assert!(order[evens..].iter().all(|b| b % 2 == 1), "{order:?}");
        }
    }
}
