//! The ε-criterion of the report's Algorithm 1: how many samples of a query lie within ε of a repetition.
//!
//! For a query `Q` and a repetition `R` (both `n_channels × len`, preprocessed to the same length), channel `c`
//! scores `count_c = #{s : |Q[c][s] − R[c][s]| < ε}` (strictly), and the repetition's criterion is the
//! (optionally weighted) mean over channels of `100 · count_c / len`, in percent. The best repetition of a motion
//! is the one with the highest criterion; the recognised motion is the one whose best repetition is highest.
//!
//! [`criteria_counts`] is the kernel (exact integer counts); [`motion_criteria`] turns them into percentages and
//! picks the best repetition. [`CriteriaBlocks`] keeps a database resident on the backend and offers both the
//! counts and [`CriteriaBlocks::best_repetitions`], the reduction to each query's best repetition, which on the
//! GPU runs on the device so that only `n_queries × (2 + n_channels)` numbers come back per block.

use super::{Backend, cpu};
use crate::{Error, Result};

/// Per-channel ε-counts of a batch of queries against one motion's repetitions.
///
/// Layouts (row-major, contiguous):
/// - `block`: `[rep][channel][sample]`, `n_reps × n_channels × len`;
/// - `queries`: `[query][channel][sample]`, `n_queries × n_channels × len`;
/// - the result: `[query][rep][channel]`, `n_queries × n_reps × n_channels`, where
///   `counts[(q * n_reps + r) * n_channels + c] = #{s : (queries[q][c][s] - block[r][c][s]).abs() < eps}`.
///
/// The difference, its absolute value and the strict comparison are single f32 IEEE-754 operations, so the
/// counts are exact and reproducible: independent of the thread count, the query batching and the instruction
/// set (a GPU twin computing the same f32 expression matches bit for bit; `eps` is required to be a normal
/// number so that a GPU flushing subnormals to zero still compares against the same ε). Non-finite entries of
/// `block` are not rejected (the database is validated when it is built, and scanning it here would double the
/// memory traffic): a NaN never counts, and neither does an infinity against a finite query.
///
/// On the CPU the repetitions are split into contiguous ranges over all available threads; the block is read
/// from memory once per tile of up to 512 KiB of queries (see `src/compute/cpu/criteria.rs` for the loop order),
/// so batching queries is much cheaper than calling once per query.
///
/// # Errors
/// - [`Error::Shape`] when `block.len() != n_reps × n_channels × len` or `queries.len() != n_queries × n_channels
///   × len` (naming both sizes).
/// - [`Error::InvalidInput`] when `n_reps`, `n_channels` or `len` is 0 (the criterion is undefined), when `len`
///   exceeds `u32::MAX`, when `eps` is not a finite normal number > 0, or when a query holds a NaN or an infinity
///   (naming the query, channel and sample). A batch of zero queries is valid and gives an empty result.
/// - [`Error::Gpu`] on [`Backend::Gpu`] when a GPU operation fails (out of memory, device lost, one repetition
///   larger than a storage binding), with the sizes involved. The GPU twin is `shaders/criteria.wgsl`: same
///   counts, bit for bit; repetitions are chunked to the adapter's binding limit, queries batched likewise.
///
/// # Example
/// ```
/// use dynid::compute::{Backend, criteria_counts};
/// // One repetition, two channels of four samples; one query.
/// let block = [0.0, 1.0, 2.0, 3.0, /* channel 1 */ 0.0, 0.0, 0.0, 0.0];
/// let query = [0.0, 1.5, 2.1, 3.0, /* channel 1 */ 0.5, -0.5, 0.25, 9.0];
/// let counts = criteria_counts(&Backend::cpu(), &block, 1, &query, 1, 2, 4, 0.5)?;
/// assert_eq!(counts, [3, 1]); // |1.5 − 1.0| = 0.5 and |±0.5 − 0| = 0.5 are not < 0.5
/// # Ok::<(), dynid::Error>(())
/// ```
#[allow(clippy::too_many_arguments)] // the shape of the three buffers; kept flat to mirror the shader's bindings
pub fn criteria_counts(
    backend: &Backend,
    block: &[f32],
    n_reps: usize,
    queries: &[f32],
    n_queries: usize,
    n_channels: usize,
    len: usize,
    eps: f32,
) -> Result<Vec<u32>> {
    let shape = check_inputs(block, n_reps, queries, n_queries, n_channels, len, eps)?;
    if n_queries == 0 {
        return Ok(Vec::new());
    }
    match backend {
        Backend::Cpu => {
            let mut counts = vec![0u32; n_queries * n_reps * n_channels];
            cpu::criteria::criteria_counts(
                block,
                queries,
                shape,
                eps,
                cpu::available_threads(),
                cpu::criteria::Kernel::detect(),
                &mut counts,
            );
            Ok(counts)
        }
        #[cfg(feature = "gpu")]
        Backend::Gpu(ctx) => {
            let mut counts = vec![0u32; n_queries * n_reps * n_channels];
            super::gpu::criteria::criteria_counts(ctx, block, queries, shape, eps, &mut counts)?;
            Ok(counts)
        }
        #[cfg(not(feature = "gpu"))]
        Backend::Gpu(ctx) => ctx.unreachable(),
    }
}

/// The criteria of a batch of queries against one motion, from [`motion_criteria`].
#[derive(Clone, Debug, PartialEq)]
pub struct MotionCriteria {
    /// `[query][rep]`, `n_queries × n_reps`: the (weighted) mean over channels of `100 · count_c / len`, in
    /// percent (0 to 100).
    pub per_repetition: Vec<f64>,
    /// Per query: the index of the best repetition and its criterion in percent. Ties go to the lowest index.
    pub best: Vec<(usize, f64)>,
}

/// The ε-criterion of every query against every repetition of one motion, and each query's best repetition.
///
/// Same inputs as [`criteria_counts`], plus optional per-channel `weights` (`n_channels` entries, finite, ≥ 0,
/// with a positive sum): the criterion is `Σ_c w_c · 100 · count_c / len / Σ_c w_c`; without weights every
/// channel weighs 1 (the plain mean). Sums run in channel order in f64, so the percentages are reproducible.
///
/// # Errors
/// Those of [`criteria_counts`]; [`Error::Shape`] when `weights` does not have `n_channels` entries;
/// [`Error::InvalidInput`] when a weight is negative or not finite, or when the weights sum to 0.
///
/// # Example
/// ```
/// use dynid::compute::{Backend, motion_criteria};
/// // Two repetitions of one channel of four samples; the query equals the second one.
/// let block = [5.0, 5.0, 5.0, 5.0, /* rep 1 */ 0.0, 1.0, 2.0, 3.0];
/// let query = [0.0, 1.0, 2.0, 3.5];
/// let m = motion_criteria(&Backend::cpu(), &block, 2, &query, 1, 1, 4, 0.25, None)?;
/// assert_eq!(m.per_repetition, [0.0, 75.0]);
/// assert_eq!(m.best, [(1, 75.0)]);
/// # Ok::<(), dynid::Error>(())
/// ```
#[allow(clippy::too_many_arguments)] // as criteria_counts, plus the weights
pub fn motion_criteria(
    backend: &Backend,
    block: &[f32],
    n_reps: usize,
    queries: &[f32],
    n_queries: usize,
    n_channels: usize,
    len: usize,
    eps: f32,
    weights: Option<&[f64]>,
) -> Result<MotionCriteria> {
    if let Some(weights) = weights {
        check_weights(weights, n_channels)?;
    }
    let counts = criteria_counts(backend, block, n_reps, queries, n_queries, n_channels, len, eps)?;
    let per_repetition = criteria_from_counts(&counts, n_channels, len, weights)?;
    let best = per_repetition
        .chunks_exact(n_reps)
        .map(|row| {
            row.iter().enumerate().fold((0, row[0]), |best, (r, &value)| if value > best.1 { (r, value) } else { best })
        })
        .collect();
    Ok(MotionCriteria { per_repetition, best })
}

/// One query's best repetition of one block, from [`CriteriaBlocks::best_repetitions`] or [`best_repetitions`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BestRepetition {
    /// Index of the repetition in its block.
    pub repetition: usize,
    /// `Σ_c count_c` of that repetition: the unweighted criterion is `100 · total / (n_channels · len)` percent.
    pub total: u64,
    /// Its per-channel counts, `n_channels` entries.
    pub counts: Vec<u32>,
}

/// The result of [`CriteriaBlocks::best_repetitions`] / [`best_repetitions`] for a batch of queries.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BestRepetitions {
    /// Per query: its best repetition, or `None` when every repetition was excluded.
    pub best: Vec<Option<BestRepetition>>,
    /// When asked for: every repetition's total `Σ_c count_c`, `[query][rep]`, `n_queries × n_reps`.
    pub totals: Option<Vec<u32>>,
}

/// Each query's best repetition from per-channel counts (`[query][rep][channel]`, as [`criteria_counts`] returns
/// them, or any kernel with that layout such as the elastic criterion): the CPU twin of the GPU reduction behind
/// [`CriteriaBlocks::best_repetitions`], with the same rule.
///
/// The best repetition is the one with the highest total count over channels, `Σ_c count_c` — exactly the
/// highest unweighted criterion, compared in integer arithmetic, so no rounding can reorder two repetitions —
/// and ties go to the lowest index (as [`motion_criteria`] and the recognition rank them). `excludes` is empty
/// (nothing excluded) or has one entry per query: a repetition that must not win for that query (leave-one-out);
/// an index `≥ n_reps` excludes nothing. With `with_totals`, every repetition's total comes back too.
///
/// # Errors
/// [`Error::InvalidInput`] for `n_reps` or `n_channels` of 0; [`Error::Shape`] when `counts.len() != n_queries ×
/// n_reps × n_channels` or `excludes` has neither 0 nor `n_queries` entries.
pub fn best_repetitions(
    counts: &[u32],
    n_queries: usize,
    n_reps: usize,
    n_channels: usize,
    excludes: &[Option<usize>],
    with_totals: bool,
) -> Result<BestRepetitions> {
    for (name, value) in [("n_reps", n_reps), ("n_channels", n_channels)] {
        if value == 0 {
            return Err(Error::invalid(format!("best repetitions: {name}"), "must be at least 1"));
        }
    }
    let expected = n_queries.checked_mul(n_reps).and_then(|n| n.checked_mul(n_channels));
    if expected != Some(counts.len()) {
        return Err(Error::shape(
            "best repetitions: counts length",
            format!("n_queries × n_reps × n_channels = {n_queries} × {n_reps} × {n_channels}"),
            counts.len(),
        ));
    }
    check_excludes(excludes, n_queries)?;
    let mut totals = with_totals.then(|| vec![0u32; n_queries * n_reps]);
    let best = cpu::criteria::best_repetitions(counts, n_queries, n_reps, n_channels, excludes, totals.as_deref_mut());
    Ok(BestRepetitions { best, totals })
}

fn check_excludes(excludes: &[Option<usize>], n_queries: usize) -> Result<()> {
    if !excludes.is_empty() && excludes.len() != n_queries {
        return Err(Error::shape(
            "best repetitions: excludes",
            format!("0 or n_queries = {n_queries}"),
            excludes.len(),
        ));
    }
    Ok(())
}

/// The criteria in percent from per-channel counts laid out `[…][channel]` (as [`criteria_counts`] returns
/// them, or any kernel with the same layout): `Σ_c w_c · 100 · count_c / len / Σ_c w_c`, summed in channel order
/// in f64; without weights the plain mean.
///
/// # Errors
/// [`Error::Shape`] when `counts.len()` is not a multiple of `n_channels` or `weights` does not have
/// `n_channels` entries; [`Error::InvalidInput`] for `n_channels` or `len` of 0 and for negative, non-finite or
/// all-zero weights.
pub fn criteria_from_counts(
    counts: &[u32],
    n_channels: usize,
    len: usize,
    weights: Option<&[f64]>,
) -> Result<Vec<f64>> {
    if n_channels == 0 || len == 0 {
        return Err(Error::invalid("criteria: shape", "n_channels and len must be at least 1"));
    }
    if !counts.len().is_multiple_of(n_channels) {
        return Err(Error::shape("criteria: counts length", format!("a multiple of {n_channels}"), counts.len()));
    }
    if let Some(weights) = weights {
        check_weights(weights, n_channels)?;
    }
    let weight_sum = weights.map_or(n_channels as f64, |w| w.iter().sum());
    Ok(counts
        .chunks_exact(n_channels)
        .map(|counts| {
            let weighted: f64 = match weights {
                Some(weights) => {
                    counts.iter().zip(weights).map(|(&n, &w)| w * (100.0 * f64::from(n) / len as f64)).sum()
                }
                None => counts.iter().map(|&n| 100.0 * f64::from(n) / len as f64).sum(),
            };
            weighted / weight_sum
        })
        .collect())
}

/// Shapes, ε and the queries' values; returns the shape for the CPU twin. Shared by every kernel with this layout
/// (the elastic variant in `compute::elastic` too).
pub(crate) fn check_inputs(
    block: &[f32],
    n_reps: usize,
    queries: &[f32],
    n_queries: usize,
    n_channels: usize,
    len: usize,
    eps: f32,
) -> Result<cpu::criteria::Shape> {
    for (name, value) in [("n_reps", n_reps), ("n_channels", n_channels), ("len", len)] {
        if value == 0 {
            return Err(Error::invalid(format!("criteria: {name}"), "must be at least 1 (the criterion is undefined)"));
        }
    }
    if u32::try_from(len).is_err() {
        return Err(Error::invalid("criteria: len", format!("{len} samples exceed the u32 range of the counts")));
    }
    check_len("criteria: block length", "n_reps", block.len(), n_reps, n_channels, len)?;
    check_len("criteria: queries length", "n_queries", queries.len(), n_queries, n_channels, len)?;
    if !(eps.is_finite() && eps.is_normal() && eps > 0.0) {
        return Err(Error::invalid(
            "criteria: eps",
            format!("must be a finite, normal number > 0 (at least {:e}), found {eps:e}", f32::MIN_POSITIVE),
        ));
    }
    if let Some(i) = queries.iter().position(|x| !x.is_finite()) {
        let rep_len = n_channels * len;
        let (query, channel, sample) = (i / rep_len, i % rep_len / len, i % len);
        return Err(Error::invalid(
            "criteria: queries",
            format!("query {query}, channel {channel}, sample {sample} is {}; every entry must be finite", queries[i]),
        ));
    }
    Ok(cpu::criteria::Shape { n_reps, n_queries, n_channels, len })
}

/// `found == count × n_channels × len`, or an [`Error::Shape`] naming both sizes.
fn check_len(what: &str, count_name: &str, found: usize, count: usize, n_channels: usize, len: usize) -> Result<()> {
    let expected = count.checked_mul(n_channels).and_then(|n| n.checked_mul(len));
    if expected == Some(found) {
        return Ok(());
    }
    let expected = expected.map_or_else(|| "more than usize::MAX".to_string(), |n| n.to_string());
    Err(Error::shape(
        what,
        format!("{count_name} × n_channels × len = {count} × {n_channels} × {len} = {expected}"),
        found,
    ))
}

fn check_weights(weights: &[f64], n_channels: usize) -> Result<()> {
    if weights.len() != n_channels {
        return Err(Error::shape("criteria: weights length", format!("n_channels = {n_channels}"), weights.len()));
    }
    if let Some((c, w)) = weights.iter().enumerate().find(|(_, w)| !(w.is_finite() && **w >= 0.0)) {
        return Err(Error::invalid(
            "criteria: weights",
            format!("weight of channel {c} is {w}; weights must be finite and ≥ 0"),
        ));
    }
    if weights.iter().sum::<f64>() <= 0.0 {
        return Err(Error::invalid("criteria: weights", "the weights sum to 0; at least one must be positive"));
    }
    Ok(())
}

/// Motion blocks made ready once for many [`criteria_counts`]-style calls: on [`Backend::Gpu`] each block is
/// uploaded when this is built and stays resident on the device (chunked to the adapter's binding limit), so
/// later calls only move queries and counts; on [`Backend::Cpu`] the blocks are borrowed. Counts equal
/// [`criteria_counts`]'s, bit for bit, on both backends.
pub struct CriteriaBlocks<'a> {
    backend: Backend,
    n_channels: usize,
    blocks: Vec<(&'a [f32], usize, usize)>,
    #[cfg(feature = "gpu")]
    resident: Vec<super::gpu::criteria::ResidentBlock>,
}

impl<'a> CriteriaBlocks<'a> {
    /// `blocks[k] = (data, n_reps, len)` with `data` laid out `[rep][channel][sample]`.
    ///
    /// # Errors
    /// [`Error::Shape`]/[`Error::InvalidInput`] as [`criteria_counts`] for each block; [`Error::Gpu`] when an
    /// upload fails (out of memory, one repetition larger than a binding), with the sizes.
    pub fn new(backend: &Backend, n_channels: usize, blocks: Vec<(&'a [f32], usize, usize)>) -> Result<Self> {
        for (k, &(data, n_reps, len)) in blocks.iter().enumerate() {
            for (name, value) in [("n_reps", n_reps), ("n_channels", n_channels), ("len", len)] {
                if value == 0 {
                    return Err(Error::invalid(format!("criteria block {k}: {name}"), "must be at least 1"));
                }
            }
            check_len(&format!("criteria block {k} length"), "n_reps", data.len(), n_reps, n_channels, len)?;
        }
        #[cfg(feature = "gpu")]
        let resident = match backend {
            Backend::Gpu(ctx) => blocks
                .iter()
                .map(|&(data, n_reps, len)| super::gpu::criteria::upload_block(ctx, data, n_reps, n_channels * len))
                .collect::<Result<Vec<_>>>()?,
            Backend::Cpu => Vec::new(),
        };
        Ok(CriteriaBlocks {
            backend: backend.clone(),
            n_channels,
            blocks,
            #[cfg(feature = "gpu")]
            resident,
        })
    }

    /// Number of blocks.
    pub fn len(&self) -> usize {
        self.blocks.len()
    }

    /// Whether there are no blocks.
    pub fn is_empty(&self) -> bool {
        self.blocks.is_empty()
    }

    /// Bytes uploaded to the device (0 on the CPU).
    pub fn device_bytes(&self) -> u64 {
        #[cfg(feature = "gpu")]
        return self.resident.iter().map(|r| r.bytes()).sum();
        #[cfg(not(feature = "gpu"))]
        0
    }

    /// [`criteria_counts`] of `queries` (`[query][channel][sample]`, `n_queries × n_channels × len_k`) against
    /// block `k`. Panics when `k >= len()`.
    pub fn counts(&self, k: usize, queries: &[f32], n_queries: usize, eps: f32) -> Result<Vec<u32>> {
        let (data, n_reps, len) = self.blocks[k];
        let shape = check_inputs(data, n_reps, queries, n_queries, self.n_channels, len, eps)?;
        if n_queries == 0 {
            return Ok(Vec::new());
        }
        match &self.backend {
            Backend::Cpu => criteria_counts(&Backend::Cpu, data, n_reps, queries, n_queries, self.n_channels, len, eps),
            #[cfg(feature = "gpu")]
            Backend::Gpu(ctx) => {
                let mut counts = vec![0u32; n_queries * n_reps * self.n_channels];
                super::gpu::criteria::counts_resident(ctx, &self.resident[k], queries, shape, eps, &mut counts)?;
                Ok(counts)
            }
            #[cfg(not(feature = "gpu"))]
            Backend::Gpu(ctx) => {
                let _ = shape;
                ctx.unreachable()
            }
        }
    }

    /// The elastic counts of `queries` against block `k` at every ε of `eps` ([`super::elastic::elastic_counts`],
    /// one table per ε), on the resident block when the backend is a GPU (and the kernel runs the shape there).
    /// Panics when `k >= len()`.
    ///
    /// # Errors
    /// Those of [`super::elastic::elastic_counts`].
    pub fn elastic_counts(
        &self,
        k: usize,
        queries: &[f32],
        n_queries: usize,
        eps: &[f32],
        band: usize,
    ) -> Result<Vec<Vec<u32>>> {
        let (data, n_reps, len) = self.blocks[k];
        match &self.backend {
            #[cfg(feature = "gpu")]
            Backend::Gpu(ctx) if n_queries > 0 && super::gpu::elastic::runs(ctx, len, band) => {
                let shape = super::elastic::check(data, n_reps, queries, n_queries, self.n_channels, len, eps)?;
                super::gpu::elastic::counts_resident(ctx, &self.resident[k], queries, shape, eps, band)
            }
            _ => super::elastic::elastic_counts(
                &Backend::Cpu,
                data,
                n_reps,
                queries,
                n_queries,
                self.n_channels,
                len,
                eps,
                band,
            ),
        }
    }

    /// Each query's best repetition of block `k` (see [`best_repetitions`] for the rule: highest total count,
    /// ties to the lowest index, `excludes` skipped), for `queries` laid out as for [`CriteriaBlocks::counts`].
    ///
    /// On [`Backend::Gpu`] the counts stay on the device and the reduction runs there (within each chunk of the
    /// resident block, then across chunks in repetition order, so a motion split over chunks gets the same
    /// answer); only `n_queries × (2 + n_channels)` u32 are read back, plus `n_queries × n_reps` totals when
    /// `with_totals`. On [`Backend::Cpu`] the CPU kernel's counts go through [`best_repetitions`]. Equal on both
    /// backends, bit for bit. Panics when `k >= len()`.
    ///
    /// # Errors
    /// Those of [`CriteriaBlocks::counts`] and [`best_repetitions`]; [`Error::Gpu`] when `with_totals` and one
    /// query's totals (`4 · n_reps` bytes) exceed a binding, or a GPU operation fails, with the sizes.
    pub fn best_repetitions(
        &self,
        k: usize,
        queries: &[f32],
        n_queries: usize,
        eps: f32,
        excludes: &[Option<usize>],
        with_totals: bool,
    ) -> Result<BestRepetitions> {
        let (data, n_reps, len) = self.blocks[k];
        let shape = check_inputs(data, n_reps, queries, n_queries, self.n_channels, len, eps)?;
        check_excludes(excludes, n_queries)?;
        if n_queries == 0 {
            return Ok(BestRepetitions { best: Vec::new(), totals: with_totals.then(Vec::new) });
        }
        match &self.backend {
            Backend::Cpu => {
                let counts = self.counts(k, queries, n_queries, eps)?;
                best_repetitions(&counts, n_queries, n_reps, self.n_channels, excludes, with_totals)
            }
            #[cfg(feature = "gpu")]
            Backend::Gpu(ctx) => {
                super::gpu::criteria::best_resident(ctx, &self.resident[k], queries, shape, eps, excludes, with_totals)
            }
            #[cfg(not(feature = "gpu"))]
            Backend::Gpu(ctx) => {
                let _ = shape;
                ctx.unreachable()
            }
        }
    }
}
