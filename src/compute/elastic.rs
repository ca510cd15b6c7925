//! The elastic ε-criterion (LCSS within a window δ, Vlachos, Kollios & Gunopulos 2002) on either backend.
//!
//! Sample `i` of a query may match sample `j` of a repetition when `|i − j| ≤ δ` and `|q_i − r_j| < ε` (the
//! plain kernel's f32 expression), each sample used at most once and the matches keeping their order; the count
//! is the length of the longest such matching, per channel. With δ = 0 it is the plain count of
//! [`super::criteria_counts`] (tested). [`elastic_counts`] is the entry point; the CPU twin
//! (`src/compute/cpu/elastic.rs`, bit-parallel over 64-bit words, SIMD where the CPU has it) and the GPU kernel
//! (`shaders/elastic.wgsl`, the same recurrence over 32-bit words, one invocation per query × repetition ×
//! channel) give the same counts, bit for bit (`tests/criteria.rs`). The pieces of the CPU kernel are public for
//! benchmarks and for the leave-one-out tuning, which skips repetitions that cannot win
//! (`recognition::recognize::recognised_motions_elastic`, CPU only).

use super::Backend;
use crate::{Error, Result};

pub use super::cpu::elastic::{
    LcssScratch, lcss_bits, lcss_bits_multi, lcss_bits_portable, lcss_dp, lcss_row_bound, window_envelope,
};

/// LCSS counts of a batch of queries against one motion's repetitions at every ε of `eps` (one table per ε,
/// in its order), in the layouts of [`super::criteria_counts`]: `block` `[rep][channel][sample]`, `queries`
/// `[query][channel][sample]`, each table `[query][rep][channel]`. `band` is δ in samples.
///
/// On [`Backend::Gpu`] the kernel runs on the device unless the window is wider than it holds
/// ([`GPU_MAX_BAND`] samples) or, on a software adapter (llvmpipe, which stops a shader invocation's loops after
/// about 65,000 iterations in all), one pair's loops would exceed [`SOFTWARE_LOOP_BUDGET`]; those shapes are
/// counted by the CPU twin, with the same result.
///
/// # Errors
/// As [`super::criteria_counts`] for shapes, every ε and non-finite queries; an empty `eps`; [`Error::Gpu`]
/// when a GPU operation fails.
#[allow(clippy::too_many_arguments)] // the same flat shape as the plain kernel
pub fn elastic_counts(
    backend: &Backend,
    block: &[f32],
    n_reps: usize,
    queries: &[f32],
    n_queries: usize,
    n_channels: usize,
    len: usize,
    eps: &[f32],
    band: usize,
) -> Result<Vec<Vec<u32>>> {
    let shape = check(block, n_reps, queries, n_queries, n_channels, len, eps)?;
    #[cfg(not(feature = "gpu"))]
    let _ = shape;
    match backend {
        #[cfg(feature = "gpu")]
        Backend::Gpu(ctx) if n_queries > 0 && super::gpu::elastic::runs(ctx, len, band) => {
            let resident = super::gpu::criteria::upload_block(ctx, block, n_reps, n_channels * len)?;
            super::gpu::elastic::counts_resident(ctx, &resident, queries, shape, eps, band)
        }
        _ => Ok(super::cpu::elastic::counts(block, n_reps, queries, n_queries, n_channels, len, eps, band)),
    }
}

/// The widest window δ the GPU kernel holds (its ring of 32 words of 32 rows holds `2δ + 1` rows at any
/// alignment).
pub const GPU_MAX_BAND: usize = 480;

/// Loop iterations one invocation may run on a software adapter (half of llvmpipe's limit, for margin).
pub const SOFTWARE_LOOP_BUDGET: usize = 32_768;

/// Checks of [`elastic_counts`]: those of the plain kernel for every ε, and at least one ε.
#[allow(clippy::too_many_arguments)]
pub(crate) fn check(
    block: &[f32],
    n_reps: usize,
    queries: &[f32],
    n_queries: usize,
    n_channels: usize,
    len: usize,
    eps: &[f32],
) -> Result<super::cpu::criteria::Shape> {
    let Some(&first) = eps.first() else {
        return Err(Error::invalid("elastic criteria", "needs at least one ε"));
    };
    let shape = super::check_criteria_inputs(block, n_reps, queries, n_queries, n_channels, len, first)?;
    for &e in &eps[1..] {
        if !(e.is_normal() && e > 0.0) {
            return Err(Error::invalid(
                "criteria: eps",
                format!("must be a finite, normal number > 0 (at least {:e}), found {e:e}", f32::MIN_POSITIVE),
            ));
        }
    }
    Ok(shape)
}
