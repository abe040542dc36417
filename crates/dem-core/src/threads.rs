//! Where a stepping loop runs: on a rayon worker, so that the parallel regions of every step
//! are started from inside the pool.

/// Runs `work` on a worker thread of the current rayon pool (the global one unless called
/// inside [`rayon::ThreadPool::install`]) and returns its result; runs it in place when the
/// calling thread already is a worker.
///
/// Why: a step of a coupled or walled sample has 10–20 parallel regions (pair kernel,
/// per-particle sums, integration, membrane elements and nodes, grain–membrane contacts).
/// Started from a thread outside the pool (a program's `main`), each one is handed to the
/// pool and the caller sleeps until it is done: two thread wake-ups per region, a cost that
/// shows in the step time of small samples (measured: docs/performance.md, "Stepping loops
/// on a rayon worker"). Started from a worker, the region runs in place and
/// only the idle workers are woken. The results are the same bits either way (the work is
/// split in the same fixed chunks); only the cost changes. [`crate::World::run`] and the
/// loops of the `boundary-conditions` and `triaxial` crates use it; a loop of your own that
/// calls [`crate::World::step`] many times can do the same.
///
/// ```
/// let sum: u64 = dem_core::on_worker(|| (1..=10u64).sum());
/// assert_eq!(sum, 55);
/// ```
pub fn on_worker<R: Send>(work: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        work()
    } else {
        rayon::scope(|_| work())
    }
}
