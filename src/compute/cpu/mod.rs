//! CPU twins of the WGSL kernels in `shaders/`: same name, same buffer layout, same results.
//!
//! Parallelism is explicit: each twin takes a thread count and splits its rows into contiguous blocks, one per
//! scoped thread (`std::thread::scope`), each writing its own disjoint slice of the outputs.

pub(crate) mod criteria;
pub(crate) mod elastic;
pub(crate) mod row_reduce;

/// Below this many elements per thread, spawning costs more than it saves.
pub(crate) const MIN_ELEMENTS_PER_THREAD: usize = 1 << 16;

/// Threads the CPU backend uses: `std::thread::available_parallelism`, or 1 when unknown. Read once per process:
/// on Linux each query of `available_parallelism` reads the cgroup quota files, which cost ~40 µs — as much as a
/// whole report-sized criteria call.
pub(crate) fn available_threads() -> usize {
    static THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *THREADS.get_or_init(|| std::thread::available_parallelism().map_or(1, usize::from))
}

/// Rows per block when `rows` rows of `cols` elements are shared by at most `threads` threads, keeping at least
/// [`MIN_ELEMENTS_PER_THREAD`] elements per thread. Always ≥ 1.
pub(crate) fn rows_per_block(rows: usize, cols: usize, threads: usize) -> usize {
    let by_work = (rows.saturating_mul(cols) / MIN_ELEMENTS_PER_THREAD).max(1);
    let threads = threads.clamp(1, by_work);
    rows.div_ceil(threads).max(1)
}
