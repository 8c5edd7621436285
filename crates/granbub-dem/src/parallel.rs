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

/// A raw pointer to a slice that several threads write through at **disjoint** indices: the one
/// way the engine shares mutable arrays between threads. Two kinds of work use it:
/// [`map_chunks`] over disjoint [`chunk_range`]s, and the force pass over the blocks of
/// [`DataflowBlocks`], whose doc gives the aliasing argument.
#[derive(Clone, Copy)]
pub struct SharedMut<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: a SharedMut only hands out sub-slices under the contract of `slice` (no two live ones
// overlap), so sending or sharing it between threads is sharing `&mut [T]` pieces of disjoint items.
unsafe impl<T: Send> Send for SharedMut<T> {}
unsafe impl<T: Send> Sync for SharedMut<T> {}

impl<T> SharedMut<T> {
    /// Shares `s` (borrowed for as long as the sub-slices are used: the caller keeps it alive and
    /// does not touch it otherwise meanwhile).
    pub fn new(s: &mut [T]) -> Self {
        SharedMut {
            ptr: s.as_mut_ptr(),
            len: s.len(),
        }
    }

    /// A mutable sub-slice (bounds-checked against the whole slice).
    ///
    /// # Safety
    /// No two live sub-slices obtained from the same `SharedMut` may overlap, and the source slice
    /// must outlive them and not be accessed otherwise meanwhile.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn slice(&self, r: std::ops::Range<usize>) -> &mut [T] {
        assert!(r.start <= r.end && r.end <= self.len);
        // SAFETY: in bounds (asserted); not aliased (the caller's contract).
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start) }
    }

    /// Writes element `i`.
    ///
    /// # Safety
    /// No other thread may read or write element `i` meanwhile (each index written by one owner).
    #[inline(always)]
    pub unsafe fn write(&self, i: usize, v: T) {
        debug_assert!(i < self.len);
        // SAFETY: the caller's contract.
        unsafe { self.ptr.add(i).write(v) }
    }
}

/// The blocks of rows that the force pass runs through [`map_blocks_dataflow`], and what the task
/// of each block may touch: the one statement of why the pass may write the particle and pair
/// arrays through [`SharedMut`] from several threads at once.
///
/// # The aliasing argument
/// The N particles (rows of the half neighbour list) are cut into blocks of `block` rows,
/// `block` at least the largest j − i of any pair (`NeighbourList::block`, checked on restore by
/// `NeighbourList::rows_are_valid`): the partners j of the rows of block b lie in blocks b and
/// b + 1. The task of block b touches
/// 1. the pair entries (partner flags, tangential history) of the rows of block b
///    ([`DataflowBlocks::rows`]): disjoint from those of every other block;
/// 2. the particles of blocks b and b + 1 ([`DataflowBlocks::span`]): it reads their positions,
///    velocities and spins and adds to their contact sums;
/// 3. the per-particle work of the blocks whose contact sums it completes
///    ([`DataflowBlocks::completed_by`]: blocks o and o + 1 after odd block o, and block 0 after
///    block 1): block c is in the spans of tasks c − 1 and c only, and both are the task itself
///    or one it waited for (o − 1, o + 1), so nothing else touches block c meanwhile.
///
/// [`map_blocks_dataflow`] never runs two adjacent blocks at once, so the spans of two tasks
/// running together (blocks b, b′ with |b − b′| ≥ 2) are disjoint and, with 3., no two live
/// sub-slices overlap. It runs odd block o only after even blocks o − 1 and o + 1 have ended (release/acquire
/// on their done flags), so each particle receives its writes in one fixed order, and the
/// per-particle work of blocks o and o + 1 runs after the last task that adds to their sums.
#[derive(Debug, Clone, Copy)]
pub struct DataflowBlocks {
    /// Rows per block.
    pub block: usize,
    /// Rows (particles).
    pub n: usize,
    /// Blocks: ⌈n / block⌉.
    pub n_blocks: usize,
}

impl DataflowBlocks {
    /// `n` rows in blocks of `block` (> 0) rows.
    pub fn new(n: usize, block: usize) -> Self {
        DataflowBlocks {
            block,
            n,
            n_blocks: n.div_ceil(block),
        }
    }

    /// The rows (particles) of block `b`.
    #[inline]
    pub fn rows(&self, b: usize) -> std::ops::Range<usize> {
        (b * self.block).min(self.n)..((b + 1) * self.block).min(self.n)
    }

    /// The particles that the task of block `b` reads and adds to: blocks b and b + 1.
    #[inline]
    pub fn span(&self, b: usize) -> std::ops::Range<usize> {
        let b0 = (b * self.block).min(self.n);
        b0..(b0 + 2 * self.block).min(self.n)
    }

    /// The blocks whose contact sums are complete after the task of block `b`: all (the only
    /// block) for one block, blocks b and b + 1 after odd b (and block 0 after block 1), none after
    /// even b.
    #[inline]
    pub fn completed_by(&self, b: usize) -> std::ops::Range<usize> {
        if self.n_blocks == 1 {
            0..1
        } else if b % 2 == 1 {
            (if b == 1 { 0 } else { b })..(b + 2).min(self.n_blocks)
        } else {
            0..0
        }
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

/// The block that task `k` of [`map_blocks_dataflow`] runs: 0, then pairs (even 2m, odd
/// 2m − 1) for m = 1, 2, ... An even block past the end is skipped (`None`).
#[inline]
fn dataflow_block(k: usize, n_blocks: usize) -> Option<usize> {
    let b = if k == 0 {
        0
    } else if k % 2 == 1 {
        k + 1
    } else {
        k - 1
    };
    (b < n_blocks).then_some(b)
}

/// The task numbers of [`map_blocks_dataflow`] for `n_blocks` blocks (through [`dataflow_block`]:
/// block 0, then ⌊n/2⌋ pairs, of which an even block past the end is skipped).
#[inline]
fn dataflow_tasks(n_blocks: usize) -> std::ops::Range<usize> {
    0..n_blocks + 1
}

/// Maps blocks `0..n_blocks` through `f`, in parallel, for blocks that write to their own and the
/// next block's items, and returns the results in block order.
///
/// Even blocks need nothing; odd block o starts once even blocks o − 1 and o + 1 are done (no
/// barrier between the even and the odd ones). So two blocks running at once are never adjacent
/// and write disjoint items, and every item receives the writes of its even block before those of
/// its odd one: an order fixed by the blocks alone, not by the thread count or by timing. Tasks
/// are taken in the order 0, 2, 1, 4, 3, 6, 5, ...; a task waits only for tasks taken before it,
/// which are running or done, so the workers cannot deadlock. A panic in `f` stops the other
/// workers and is passed on.
pub fn map_blocks_dataflow<T, F>(n_blocks: usize, f: F) -> Vec<T>
where
    T: Send,
    F: Fn(usize) -> T + Sync + Send,
{
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::sync::Mutex;
    let workers = rayon::current_num_threads().min(n_blocks.div_ceil(2));
    if workers <= 1 {
        let mut out: Vec<Option<T>> = (0..n_blocks).map(|_| None).collect();
        for k in dataflow_tasks(n_blocks) {
            if let Some(b) = dataflow_block(k, n_blocks) {
                out[b] = Some(f(b));
            }
        }
        return out
            .into_iter()
            .map(|t| t.expect("every block ran"))
            .collect();
    }
    let next = AtomicUsize::new(0);
    let done: Vec<AtomicBool> = (0..n_blocks).map(|_| AtomicBool::new(false)).collect();
    let failed = AtomicBool::new(false);
    let slots: Vec<Mutex<Option<T>>> = (0..n_blocks).map(|_| Mutex::new(None)).collect();
    // marks the run failed if `f` panics, so that no worker waits for a block that never ends
    struct PanicFlag<'a>(&'a AtomicBool);
    impl Drop for PanicFlag<'_> {
        fn drop(&mut self) {
            if std::thread::panicking() {
                self.0.store(true, Ordering::Release);
            }
        }
    }
    let work = || {
        let _flag = PanicFlag(&failed);
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            if !dataflow_tasks(n_blocks).contains(&k) {
                return;
            }
            let Some(b) = dataflow_block(k, n_blocks) else {
                continue;
            };
            if b % 2 == 1 {
                for dep in [b - 1, b + 1] {
                    let mut spins = 0u32;
                    while dep < n_blocks && !done[dep].load(Ordering::Acquire) {
                        if failed.load(Ordering::Acquire) {
                            return;
                        }
                        spins += 1;
                        if spins < 1 << 12 {
                            std::hint::spin_loop();
                        } else {
                            std::thread::yield_now();
                        }
                    }
                }
            }
            let r = f(b);
            *slots[b].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
            done[b].store(true, Ordering::Release);
        }
    };
    rayon::in_place_scope(|s| {
        for _ in 1..workers {
            s.spawn(|_| work());
        }
        work();
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every block ran")
        })
        .collect()
}

/// The wall time of [`map_blocks_dataflow`] on `workers` threads for blocks whose run times are
/// `work` (any unit), by the same schedule: the tasks are taken in the order 0, 2, 1, 4, 3, ...
/// by whichever worker is free first, and an odd block starts only when it and its two even
/// neighbours may (a worker waits for them). The model of the force pass's thread scaling
/// (`bench threads`): `work[0..].sum() / dataflow_makespan(work, t)` is the speed-up on t
/// threads with every block costing the same on any thread (no shared memory bandwidth).
pub fn dataflow_makespan(work: &[f64], workers: usize) -> f64 {
    let n = work.len();
    let workers = workers.max(1).min(n.div_ceil(2).max(1));
    let mut free = vec![0.0_f64; workers];
    let mut finish = vec![0.0_f64; n];
    for k in dataflow_tasks(n) {
        let Some(b) = dataflow_block(k, n) else {
            continue;
        };
        // the worker free first takes the task (ties: the lowest, as any would)
        let (w, &at) = free
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .expect("at least one worker");
        let mut start = at;
        if b % 2 == 1 {
            for dep in [b - 1, b + 1] {
                if dep < n {
                    start = start.max(finish[dep]);
                }
            }
        }
        finish[b] = start + work[b];
        free[w] = finish[b];
    }
    finish.iter().cloned().fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    /// The schedule model: one worker runs the blocks one after the other; equal blocks on two
    /// workers: the even blocks in pairs, then each odd block once its neighbours are done, so
    /// 10 blocks take 5 units as traced below; many workers: at most ⌈n/2⌉ = 5 run (as in the
    /// pass), taking the tasks in order, so the odd block 5 waits for the even block 6 taken
    /// after it: 3 units, not the critical path of 2; a long block dominates.
    #[test]
    fn dataflow_makespan_follows_the_schedule() {
        let w = vec![1.0; 10];
        assert_eq!(dataflow_makespan(&w, 1), 10.0);
        assert_eq!(dataflow_makespan(&w, 64), 3.0);
        // 2 workers, tasks 0, 2, 1, 4, 3, 6, 5, 8, 7, (10 skipped), 9:
        // t=0: 0, 2 → done 1; t=1: 1 (deps 0, 2 done at 1), 4 → done 2; t=2: 3, 6 → 3;
        // t=3: 5, 8 → 4; t=4: 7, 9 (9 waits for 8 only, done at 4) → 5
        assert_eq!(dataflow_makespan(&w, 2), 5.0);
        let mut w = vec![1.0; 6];
        w[3] = 20.0;
        assert!(dataflow_makespan(&w, 3) >= 21.0);
        // the model never beats the work over the workers nor the longest block
        let w: Vec<f64> = (0..37).map(|i| 1.0 + (i % 5) as f64).collect();
        for t in 1..10 {
            let m = dataflow_makespan(&w, t);
            assert!(m >= w.iter().sum::<f64>() / t as f64 - 1e-12, "{t}: {m}");
            assert!(m <= w.iter().sum::<f64>() + 1e-12, "{t}: {m}");
        }
    }

    /// Every block is completed once, by a task that runs after every other task touching the
    /// block (the tasks b − 1 and b, whose spans hold block b): itself or one it waits for.
    #[test]
    fn each_block_is_completed_once_after_every_task_touching_it() {
        for block in [1, 3, 512] {
            for n in [1, block, block + 1, 5 * block, 8 * block - 1] {
                let blocks = DataflowBlocks::new(n, block);
                let nb = blocks.n_blocks;
                let waits_for =
                    |b: usize, w: usize| w == b || (b % 2 == 1 && (w + 1 == b || w == b + 1));
                let mut completed = vec![0; nb];
                for b in 0..nb {
                    for c in blocks.completed_by(b) {
                        completed[c] += 1;
                        let rows = blocks.rows(c);
                        for t in 0..nb {
                            let span = blocks.span(t);
                            let touches = span.start < rows.end && rows.start < span.end;
                            assert!(
                                !touches || waits_for(b, t),
                                "n {n}: block {c} after {b}, {t}"
                            );
                        }
                    }
                }
                assert!(completed.iter().all(|&k| k == 1), "n {n}: {completed:?}");
                let covered: usize = (0..nb).map(|b| blocks.rows(b).len()).sum();
                assert_eq!(covered, n);
            }
        }
    }

    #[test]
    fn task_order_covers_every_block_once_with_dependencies_first() {
        for n_blocks in 1..12 {
            let order: Vec<usize> = dataflow_tasks(n_blocks)
                .filter_map(|k| dataflow_block(k, n_blocks))
                .collect();
            let mut sorted = order.clone();
            sorted.sort();
            assert_eq!(sorted, (0..n_blocks).collect::<Vec<_>>(), "{order:?}");
            let pos = |b: usize| order.iter().position(|&x| x == b).unwrap();
            for o in (1..n_blocks).step_by(2) {
                assert!(pos(o - 1) < pos(o), "{order:?}");
                if o + 1 < n_blocks {
                    assert!(pos(o + 1) < pos(o), "{order:?}");
                }
            }
        }
    }

    /// Odd blocks start only after both even neighbours have ended, adjacent blocks never overlap
    /// in time, and results come back in block order, for 1-4 threads.
    #[test]
    fn dataflow_blocks_respect_their_dependencies_and_return_in_block_order() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        for threads in 1..=4 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for n_blocks in [0, 1, 2, 3, 5, 8, 13] {
                let clock = AtomicUsize::new(0);
                let times = Mutex::new(vec![(0usize, 0usize); n_blocks]);
                let out = pool.install(|| {
                    map_blocks_dataflow(n_blocks, |b| {
                        let start = clock.fetch_add(1, Ordering::SeqCst);
                        // even blocks take longer, so that the odd ones would start early
                        if b % 2 == 0 {
                            std::thread::sleep(std::time::Duration::from_millis(2));
                        }
                        let end = clock.fetch_add(1, Ordering::SeqCst);
                        times.lock().unwrap()[b] = (start, end);
                        10 * b
                    })
                });
                assert_eq!(out, (0..n_blocks).map(|b| 10 * b).collect::<Vec<_>>());
                let t = times.into_inner().unwrap();
                for b in 1..n_blocks {
                    let (a, c) = (t[b - 1], t[b]);
                    assert!(
                        a.1 < c.0 || c.1 < a.0,
                        "blocks {} and {b} overlap: {t:?}",
                        b - 1
                    );
                }
                for o in (1..n_blocks).step_by(2) {
                    assert!(t[o - 1].1 < t[o].0, "{t:?}");
                    if o + 1 < n_blocks {
                        assert!(t[o + 1].1 < t[o].0, "{t:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_panicking_block_is_passed_on_without_hanging() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            pool.install(|| {
                map_blocks_dataflow(9, |b| {
                    if b == 2 {
                        panic!("block 2 fails");
                    }
                    b
                })
            })
        }));
        assert!(r.is_err());
    }
}
