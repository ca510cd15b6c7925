//! The elastic version of the ε-criterion: the longest common subsequence of two series under a matching
//! threshold ε and a time window δ (LCSS; Vlachos, Kollios & Gunopulos, "Discovering similar multidimensional
//! trajectories", ICDE 2002).
//!
//! Sample `i` of the query may match sample `j` of the repetition when `|i − j| ≤ δ` and `|q_i − r_j| < ε`
//! (the same f32 expression as the plain kernel), each sample being used at most once and the matches keeping
//! their order. The count is the length of the longest such matching, per channel; with δ = 0 it is exactly the
//! plain count of [`crate::compute::criteria_counts`] (tested), and it grows with δ. Cross-subject recordings
//! differ by small, non-uniform time warps that resampling to a common length does not remove; the window
//! absorbs them without letting a motion match an unrelated one by large shifts.
//!
//! The dynamic programme runs on the band `|i − j| ≤ δ` only: `O(len · (2δ + 1))` per channel pair, two rows of
//! `len + 1` counters per thread.

use crate::Result;

/// LCSS counts of a batch of queries against one motion's repetitions, in the layouts of
/// [`crate::compute::criteria_counts`]: `block` `[rep][channel][sample]`, `queries` `[query][channel][sample]`,
/// result `[query][rep][channel]`. `band` is δ in samples. CPU only, threaded over repetitions.
///
/// # Errors
/// As [`crate::compute::criteria_counts`] for shapes, ε and non-finite queries.
#[allow(clippy::too_many_arguments)] // the same flat shape as the plain kernel
pub fn elastic_counts(
    block: &[f32],
    n_reps: usize,
    queries: &[f32],
    n_queries: usize,
    n_channels: usize,
    len: usize,
    eps: f32,
    band: usize,
) -> Result<Vec<u32>> {
    crate::compute::check_criteria_inputs(block, n_reps, queries, n_queries, n_channels, len, eps)?;
    let per = n_channels * len;
    let mut counts = vec![0u32; n_queries * n_reps * n_channels];
    if n_queries == 0 {
        return Ok(counts);
    }
    let threads = crate::compute::available_threads().min(n_reps);
    let reps_per_thread = n_reps.div_ceil(threads);
    // Each thread owns a range of repetitions and writes `[query][rep][channel]` entries of its range only; the
    // results are gathered afterwards.
    let parts: Vec<(usize, Vec<u32>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..n_reps)
            .step_by(reps_per_thread)
            .map(|r0| {
                let r1 = (r0 + reps_per_thread).min(n_reps);
                scope.spawn(move || {
                    let mut rows = (vec![0u32; len + 1], vec![0u32; len + 1]);
                    let mut out = vec![0u32; n_queries * (r1 - r0) * n_channels];
                    for q in 0..n_queries {
                        for r in r0..r1 {
                            for c in 0..n_channels {
                                let a = &queries[q * per + c * len..q * per + (c + 1) * len];
                                let b = &block[r * per + c * len..r * per + (c + 1) * len];
                                out[(q * (r1 - r0) + (r - r0)) * n_channels + c] = lcss(a, b, eps, band, &mut rows);
                            }
                        }
                    }
                    (r0, out)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("elastic criteria thread panicked")).collect()
    });
    for (r0, out) in parts {
        let width = out.len() / (n_queries * n_channels);
        for q in 0..n_queries {
            for k in 0..width {
                let src = &out[(q * width + k) * n_channels..(q * width + k + 1) * n_channels];
                let dst = (q * n_reps + r0 + k) * n_channels;
                counts[dst..dst + n_channels].copy_from_slice(src);
            }
        }
    }
    Ok(counts)
}

/// LCSS length of two equal-length series within the window `band`. `rows` are scratch rows of `len + 1`.
///
/// `L[i][j]` (1-based in the rows: index `j + 1` holds column `j`) is computed for `|i − j| ≤ band` only. A cell
/// left of the band in row `i` equals the cell above it (no match is possible there, and `L` is monotone), which
/// is what `cur[lo]` is seeded with; the cell right of the band in row `i − 1` equals that row's last band cell,
/// which is written one past the band after each row.
pub(crate) fn lcss(a: &[f32], b: &[f32], eps: f32, band: usize, rows: &mut (Vec<u32>, Vec<u32>)) -> u32 {
    let n = a.len();
    debug_assert_eq!(n, b.len());
    let (prev, cur) = (&mut rows.0, &mut rows.1);
    prev[..=n].fill(0);
    cur[..=n].fill(0);
    for i in 0..n {
        let lo = i.saturating_sub(band);
        let hi = (i + band).min(n - 1);
        cur[lo] = if lo == 0 { 0 } else { prev[lo] };
        let ai = a[i];
        // Neighbouring LCSS cells differ by at most 1, so `prev[j] + 1` (a match) is never below the other two
        // candidates and the recurrence is `max(prev[j + 1], prev[j] + match, cur[j])`: a branch-free,
        // vectorisable pass, then a running maximum along the row.
        for j in lo..=hi {
            cur[j + 1] = prev[j + 1].max(prev[j] + u32::from((ai - b[j]).abs() < eps));
        }
        let mut run = cur[lo];
        for v in &mut cur[lo + 1..=hi + 1] {
            run = run.max(*v);
            *v = run;
        }
        if hi + 2 <= n {
            cur[hi + 2] = cur[hi + 1];
        }
        std::mem::swap(prev, cur);
    }
    prev[n]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The full (unbanded) LCSS with the window as a match condition, O(n²): the definition.
    fn lcss_reference(a: &[f32], b: &[f32], eps: f32, band: usize) -> u32 {
        let n = a.len();
        let mut l = vec![vec![0u32; n + 1]; n + 1];
        for i in 1..=n {
            for j in 1..=n {
                l[i][j] = if i.abs_diff(j) <= band && (a[i - 1] - b[j - 1]).abs() < eps {
                    l[i - 1][j - 1] + 1
                } else {
                    l[i - 1][j].max(l[i][j - 1])
                };
            }
        }
        l[n][n]
    }

    #[test]
    fn banded_dp_equals_the_definition() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for n in [1usize, 2, 3, 7, 31, 64] {
            for band in [0usize, 1, 2, 5, 40] {
                for _ in 0..20 {
                    let a: Vec<f32> = (0..n).map(|_| next()).collect();
                    let b: Vec<f32> = (0..n).map(|_| next()).collect();
                    let mut rows = (vec![0; n + 1], vec![0; n + 1]);
                    for eps in [0.05f32, 0.2, 0.5] {
                        assert_eq!(
                            lcss(&a, &b, eps, band, &mut rows),
                            lcss_reference(&a, &b, eps, band),
                            "n {n} δ {band}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn a_shifted_copy_matches_fully_inside_the_window() {
        let a: Vec<f32> = (0..100).map(|i| (i as f32 * 0.3).sin()).collect();
        let b: Vec<f32> = (0..100).map(|i| ((i as f32 - 3.0) * 0.3).sin()).collect();
        let mut rows = (vec![0; 101], vec![0; 101]);
        assert_eq!(lcss(&a, &b, 1e-4, 3, &mut rows), 97);
        assert!(lcss(&a, &b, 1e-4, 2, &mut rows) < 20);
    }
}
