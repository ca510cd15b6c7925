//! CPU twins of `shaders/criteria.wgsl`: [`criteria_counts`] (entry point `main`): for every query of a batch
//! and every repetition of one motion, per channel, the number of samples with `|q − r| < ε` (strict), computed
//! in f32 as `(q - r).abs() < eps`, exactly as the shader does; and [`best_repetitions`] (entry point
//! `best_repetitions`): each query's best repetition from those counts.
//!
//! Buffer layout (shared with the shader): `block` is `[rep][channel][sample]`, `queries` is
//! `[query][channel][sample]`, the counts are `[query][rep][channel]` `u32`.
//!
//! # Loop order and tiling
//! The database block is the big operand (up to gigabytes); the query batch is small. So the repetitions are the
//! outer loop and are read from memory once per *query tile*:
//!
//! ```text
//! for each thread: a contiguous range of repetitions
//!   for each query tile (≤ QUERY_TILE_BYTES of queries, so the tile stays in L2)
//!     for each repetition of the range            ← read from DRAM once per tile
//!       for each query of the tile                ← the repetition (n_channels × len × 4 B) stays in L1/L2
//!         for each channel: count over the samples (the vectorised inner loop)
//! ```
//!
//! A repetition of the report's size (6 × 512 × 4 B = 12 KiB) fits in L1 and is reused by every query of the
//! tile; the tile (≤ 512 KiB) fits in a 1 MiB L2 next to it, so each comparison costs one L1 and one L2 read and
//! the database costs `ceil(batch bytes / QUERY_TILE_BYTES)` DRAM passes per call (one for up to 42 queries
//! of 6 × 512 samples).
//!
//! # Vectorisation
//! The inner loop is a plain zip over two f32 slices summing `u32::from((q - r).abs() < eps)`; LLVM vectorises it
//! (sub, and-mask, compare, subtract-the-mask). On x86-64 the same code is also compiled with AVX2 enabled
//! ([`Kernel::Avx2`]) and with AVX-512F/BW ([`Kernel::Avx512`]), the best the CPU has chosen at run time;
//! [`Kernel::Portable`] is the reference, and a test checks that every kernel the CPU runs gives its counts. No intrinsics are used, so the results are those of IEEE-754 f32
//! arithmetic on every target.

use super::rows_per_block;
use crate::compute::BestRepetition;

/// Bytes of queries kept hot (in L2) while the repetitions stream past: half of a typical 1 MiB L2.
pub(crate) const QUERY_TILE_BYTES: usize = 512 * 1024;

/// Which compilation of the same counting loop to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kernel {
    /// The target's baseline instruction set (SSE2 on x86-64): the reference.
    Portable,
    /// The same code compiled with AVX2 (x86-64 only; the caller must have checked the CPU supports it).
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// The same code compiled with AVX-512F and BW (x86-64 only; the caller must have checked the CPU supports
    /// them): 16 comparisons an instruction, the compare writing a mask register.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Kernel {
    /// The fastest kernel this CPU runs.
    pub(crate) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512bw") {
            return Kernel::Avx512;
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Kernel::Avx2;
        }
        Kernel::Portable
    }

    /// Every kernel this CPU runs, the portable reference first.
    #[cfg(test)]
    pub(crate) fn available() -> Vec<Self> {
        #[allow(unused_mut)]
        let mut v = vec![Kernel::Portable];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                v.push(Kernel::Avx2);
            }
            if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512bw") {
                v.push(Kernel::Avx512);
            }
        }
        v
    }
}

/// Shapes of one call (checked by the caller).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Shape {
    pub n_reps: usize,
    pub n_queries: usize,
    pub n_channels: usize,
    pub len: usize,
}

/// Fills `counts` (`[query][rep][channel]`, `n_queries × n_reps × n_channels`) with
/// `#{s : |queries[q][c][s] − block[r][c][s]| < eps}`.
///
/// Shapes (checked by the caller): `block.len() = n_reps × n_channels × len`, `queries.len() = n_queries ×
/// n_channels × len`, every dimension ≥ 1, `len ≤ u32::MAX`. Uses at most `threads` scoped threads, each owning a
/// contiguous range of repetitions and writing only its own slices of `counts`; allocates one small vector of
/// output slices per thread and nothing per comparison.
pub(crate) fn criteria_counts(
    block: &[f32],
    queries: &[f32],
    shape: Shape,
    eps: f32,
    threads: usize,
    kernel: Kernel,
    counts: &mut [u32],
) {
    let Shape { n_reps, n_queries, n_channels, len } = shape;
    let rep_len = n_channels * len;
    debug_assert!(n_reps > 0 && n_queries > 0 && rep_len > 0);
    debug_assert!(block.len() == n_reps * rep_len && queries.len() == n_queries * rep_len);
    debug_assert!(counts.len() == n_queries * n_reps * n_channels);

    let tile = query_tile(n_queries, rep_len);
    let reps_per_block = rows_per_block(n_reps, n_queries * rep_len, threads);
    let n_blocks = n_reps.div_ceil(reps_per_block);

    // out[b][q] = counts[q][reps of block b][..]: the disjoint part of every query's row that block b writes.
    let mut out: Vec<Vec<&mut [u32]>> = (0..n_blocks).map(|_| Vec::with_capacity(n_queries)).collect();
    for row in counts.chunks_mut(n_reps * n_channels) {
        for (dst, piece) in out.iter_mut().zip(row.chunks_mut(reps_per_block * n_channels)) {
            dst.push(piece);
        }
    }

    let run = move |reps: &[f32], out: &mut [&mut [u32]]| match kernel {
        Kernel::Portable => count_block(reps, queries, out, n_channels, len, eps, tile),
        // SAFETY: `Kernel::Avx2` is only constructed after `is_x86_feature_detected!("avx2")` (see
        // `Kernel::detect` and the tests), so the CPU supports every instruction the function may use.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe { count_block_avx2(reps, queries, out, n_channels, len, eps, tile) },
        // SAFETY: `Kernel::Avx512` is only constructed after detecting AVX-512F and BW (as above).
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => unsafe { count_block_avx512(reps, queries, out, n_channels, len, eps, tile) },
    };

    if n_blocks == 1 {
        run(block, &mut out[0]);
        return;
    }
    std::thread::scope(|scope| {
        for (reps, out) in block.chunks(reps_per_block * rep_len).zip(out.iter_mut()) {
            scope.spawn(move || run(reps, out));
        }
    });
}

/// Queries per tile: as many as fit in [`QUERY_TILE_BYTES`] (at least one), balanced so the tiles have equal
/// sizes (64 queries of 12 KiB give two tiles of 32, not one of 42 and one of 22).
fn query_tile(n_queries: usize, rep_len: usize) -> usize {
    let fit = (QUERY_TILE_BYTES / (rep_len * size_of::<f32>()).max(1)).max(1);
    let n_tiles = n_queries.div_ceil(fit);
    n_queries.div_ceil(n_tiles)
}

/// [`count_block`] compiled with AVX2.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn count_block_avx2(
    reps: &[f32],
    queries: &[f32],
    out: &mut [&mut [u32]],
    n_channels: usize,
    len: usize,
    eps: f32,
    tile: usize,
) {
    count_block(reps, queries, out, n_channels, len, eps, tile);
}

/// [`count_block`] compiled with AVX-512F and BW.
///
/// # Safety
/// The CPU must support AVX-512F and AVX-512BW.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw")]
unsafe fn count_block_avx512(
    reps: &[f32],
    queries: &[f32],
    out: &mut [&mut [u32]],
    n_channels: usize,
    len: usize,
    eps: f32,
    tile: usize,
) {
    count_block(reps, queries, out, n_channels, len, eps, tile);
}

/// The sequential kernel over a contiguous range of repetitions (`reps` is `[rep][channel][sample]`); `out[q]` is
/// `[rep of the range][channel]` for query `q`. Inlined into each caller so that each compilation (baseline,
/// AVX2) vectorises the inner loop for its own instruction set.
#[inline(always)]
fn count_block(
    reps: &[f32],
    queries: &[f32],
    out: &mut [&mut [u32]],
    n_channels: usize,
    len: usize,
    eps: f32,
    tile: usize,
) {
    let rep_len = n_channels * len;
    let n_queries = out.len();
    let mut tile_start = 0;
    while tile_start < n_queries {
        let tile_end = (tile_start + tile).min(n_queries);
        let tile_queries = &queries[tile_start * rep_len..tile_end * rep_len];
        let tile_out = &mut out[tile_start..tile_end];
        for (r, rep) in reps.chunks_exact(rep_len).enumerate() {
            for (query, dst) in tile_queries.chunks_exact(rep_len).zip(tile_out.iter_mut()) {
                let dst = &mut dst[r * n_channels..(r + 1) * n_channels];
                for ((q, r), count) in query.chunks_exact(len).zip(rep.chunks_exact(len)).zip(dst) {
                    *count = count_channel(q, r, eps);
                }
            }
        }
        tile_start = tile_end;
    }
}

/// `#{s : |q[s] − r[s]| < eps}` in f32 (strict). `q.len() = r.len() ≤ u32::MAX`, so the sum cannot overflow.
#[inline(always)]
fn count_channel(q: &[f32], r: &[f32], eps: f32) -> u32 {
    q.iter().zip(r).map(|(&q, &r)| u32::from((q - r).abs() < eps)).sum()
}

/// Each query's best repetition from `counts` (`[query][rep][channel]`, `n_queries × n_reps × n_channels`): the
/// repetition with the highest total `Σ_c counts[q][r][c]`, ties to the lowest index, skipping `excludes[q]`
/// (`excludes` is empty or has `n_queries` entries; an index `≥ n_reps` excludes nothing). `None` for a query
/// whose every repetition is excluded. When `totals` is given it receives every total, `[query][rep]`
/// (`n_queries × n_reps`). Same rule, in the same integer arithmetic, as the shader's `best_repetitions`.
pub(crate) fn best_repetitions(
    counts: &[u32],
    n_queries: usize,
    n_reps: usize,
    n_channels: usize,
    excludes: &[Option<usize>],
    mut totals: Option<&mut [u32]>,
) -> Vec<Option<BestRepetition>> {
    debug_assert_eq!(counts.len(), n_queries * n_reps * n_channels);
    debug_assert!(excludes.is_empty() || excludes.len() == n_queries);
    debug_assert!(totals.as_ref().is_none_or(|t| t.len() == n_queries * n_reps));
    let mut best = Vec::with_capacity(n_queries);
    for (q, row) in counts.chunks_exact(n_reps * n_channels).enumerate() {
        let exclude = excludes.get(q).copied().flatten();
        let mut winner: Option<(usize, u64)> = None;
        for (r, rep) in row.chunks_exact(n_channels).enumerate() {
            let total: u64 = rep.iter().map(|&n| u64::from(n)).sum();
            if let Some(totals) = totals.as_deref_mut() {
                // The shader's totals are u32; a repetition's total never exceeds n_channels × len, which the GPU
                // path bounds by one binding (< 2^30 samples).
                totals[q * n_reps + r] = u32::try_from(total).unwrap_or(u32::MAX);
            }
            // Repetitions in ascending order, strictly greater wins: ties keep the lower index.
            if exclude != Some(r) && winner.is_none_or(|(_, key)| total > key) {
                winner = Some((r, total));
            }
        }
        best.push(winner.map(|(repetition, total)| BestRepetition {
            repetition,
            total,
            counts: row[repetition * n_channels..(repetition + 1) * n_channels].to_vec(),
        }));
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pseudo_random(n: usize, seed: u32) -> Vec<f32> {
        let mut state = seed.max(1);
        (0..n)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 17;
                state ^= state << 5;
                (state >> 8) as f32 / (1u32 << 23) as f32 * 2.0 - 1.0
            })
            .collect()
    }

    fn run(block: &[f32], queries: &[f32], shape: Shape, eps: f32, threads: usize, kernel: Kernel) -> Vec<u32> {
        let mut counts = vec![u32::MAX; shape.n_queries * shape.n_reps * shape.n_channels];
        criteria_counts(block, queries, shape, eps, threads, kernel, &mut counts);
        counts
    }

    fn naive(block: &[f32], queries: &[f32], shape: Shape, eps: f32) -> Vec<u32> {
        let Shape { n_reps, n_queries, n_channels, len } = shape;
        let mut counts = Vec::new();
        for q in 0..n_queries {
            for r in 0..n_reps {
                for c in 0..n_channels {
                    let mut n = 0;
                    for s in 0..len {
                        let a = queries[(q * n_channels + c) * len + s];
                        let b = block[(r * n_channels + c) * len + s];
                        if (a - b).abs() < eps {
                            n += 1;
                        }
                    }
                    counts.push(n);
                }
            }
        }
        counts
    }

    #[test]
    fn thread_counts_and_tiles_do_not_change_the_counts() {
        // 40 reps × 3 channels × 1100 samples × 5 queries: enough work per rep that several threads are used.
        let shape = Shape { n_reps: 40, n_queries: 5, n_channels: 3, len: 1100 };
        let block = pseudo_random(shape.n_reps * shape.n_channels * shape.len, 7);
        let queries = pseudo_random(shape.n_queries * shape.n_channels * shape.len, 11);
        let expected = naive(&block, &queries, shape, 0.3);
        assert!(rows_per_block(shape.n_reps, shape.n_queries * 3 * 1100, 8) < shape.n_reps, "must split");
        for threads in [1, 2, 3, 7, 64] {
            assert_eq!(run(&block, &queries, shape, 0.3, threads, Kernel::Portable), expected, "{threads} threads");
        }
    }

    #[test]
    fn query_tiles_cover_the_batch_in_equal_parts() {
        assert_eq!(query_tile(64, 6 * 512), 32);
        assert_eq!(query_tile(1, 6 * 512), 1);
        assert_eq!(query_tile(42, 6 * 512), 42);
        assert_eq!(query_tile(3, 1 << 20), 1); // one query larger than the tile budget: one per tile
        // Many tiles: 200 queries of 12 KiB.
        let shape = Shape { n_reps: 3, n_queries: 200, n_channels: 6, len: 512 };
        let block = pseudo_random(shape.n_reps * 6 * 512, 3);
        let queries = pseudo_random(shape.n_queries * 6 * 512, 5);
        assert_eq!(run(&block, &queries, shape, 0.5, 2, Kernel::Portable), naive(&block, &queries, shape, 0.5));
    }

    #[test]
    fn simd_kernels_match_the_portable_reference() {
        let kernels = Kernel::available();
        if kernels.len() == 1 {
            println!("SKIP simd_kernels_match_the_portable_reference: the CPU has neither AVX2 nor AVX-512");
            return;
        }
        for detected in kernels.into_iter().skip(1) {
            for len in [1, 3, 7, 8, 9, 15, 16, 17, 31, 33, 63, 64, 65, 1000, 1031] {
                let shape = Shape { n_reps: 4, n_queries: 3, n_channels: 2, len };
                let block = pseudo_random(shape.n_reps * 2 * len, len as u32);
                let mut queries = pseudo_random(shape.n_queries * 2 * len, len as u32 + 99);
                // Differences exactly at ±eps: must not count on either kernel.
                let mut block = block;
                block[0] = 0.5;
                queries[0] = 0.75;
                block[1] = -0.5;
                queries[1] = -0.75;
                let portable = run(&block, &queries, shape, 0.25, 1, Kernel::Portable);
                assert_eq!(run(&block, &queries, shape, 0.25, 1, detected), portable, "{detected:?}, len {len}");
                assert_eq!(portable, naive(&block, &queries, shape, 0.25), "len {len}");
            }
        }
    }
}
