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
//! The count is computed bit-parallel ([`lcss_bits`]: one column of the match matrix per repetition sample, 64
//! rows a word, only the words around the band `|i − j| ≤ δ`); the banded dynamic programme ([`lcss_dp`],
//! `O(len · (2δ + 1))` cells) is kept as its reference. Measured in `benches/criteria.rs` (`elastic/*`).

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
                    let mut words = LcssScratch::default();
                    let mut out = vec![0u32; n_queries * (r1 - r0) * n_channels];
                    for q in 0..n_queries {
                        for r in r0..r1 {
                            for c in 0..n_channels {
                                let a = &queries[q * per + c * len..q * per + (c + 1) * len];
                                let b = &block[r * per + c * len..r * per + (c + 1) * len];
                                out[(q * (r1 - r0) + (r - r0)) * n_channels + c] =
                                    lcss_bits(a, b, eps, band, &mut words);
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

/// LCSS length of two equal-length series within the window `band`, bit-parallel (Allison & Dix 1986, in
/// Hyyrö's form, "Bit-parallel LCS-length computation revisited", 2004): the LCS recurrence over any 0/1 match
/// matrix keeps neighbouring cells of a column within 1 of each other, so a column is a bit vector `V` (bit `i`
/// clear where row `i` raises the count) and one column of repetition sample `j` is
/// `V ← (V + (V & M_j)) | (V & !M_j)`, `M_j` the rows that match `b_j`; the length is the number of clear bits
/// at the end. Only rows within the window can match: rows past it (`i > j + δ`) have never matched and are
/// all set, so the addition's carry out of the window's words leaves them as they are, and rows before it are
/// untouched; each column therefore costs the `⌈(2δ + 1) / 64⌉ + 1` words around the window and its `2δ + 1`
/// comparisons (the same f32 expression as the plain kernel; a word's 64 at once).
///
/// The same counts as [`lcss_dp`] (the banded dynamic programme), tested against the definition.
pub fn lcss_bits(a: &[f32], b: &[f32], eps: f32, band: usize, scratch: &mut LcssScratch) -> u32 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above).
            return unsafe { simd::lcss_bits_avx512(a, b, eps, band, scratch) };
        }
        simd::lcss_bits_sse2(a, b, eps, band, scratch)
    }
    #[cfg(not(target_arch = "x86_64"))]
    lcss_bits_with::<8>(a, b, eps, band, scratch, match_group_scalar::<8>)
}

/// [`lcss_bits`] without SIMD (every architecture): the reference of the SIMD paths, tested equal to them.
pub fn lcss_bits_portable(a: &[f32], b: &[f32], eps: f32, band: usize, scratch: &mut LcssScratch) -> u32 {
    lcss_bits_with::<8>(a, b, eps, band, scratch, match_group_scalar::<8>)
}

/// Scratch of [`lcss_bits`]: the column's words and the padded query (allocated once per thread).
#[derive(Default)]
pub struct LcssScratch {
    words: Vec<u64>,
    padded: Vec<f32>,
}

/// Bit `k` (k < G) set where `|rows[k] − x| < eps`: the plain kernel's f32 expression; NaN matches nothing.
#[inline(always)]
fn match_group_scalar<const G: usize>(rows: &[f32], x: f32, eps: f32) -> u64 {
    let mut m = 0u64;
    for (k, &r) in rows[..G].iter().enumerate() {
        m |= u64::from((r - x).abs() < eps) << k;
    }
    m
}

/// The bit-parallel recurrence, the match bits of the window's rows computed `G` at a time by `group`.
#[inline(always)]
fn lcss_bits_with<const G: usize>(
    a: &[f32],
    b: &[f32],
    eps: f32,
    band: usize,
    scratch: &mut LcssScratch,
    group: impl Fn(&[f32], f32, f32) -> u64,
) -> u32 {
    let n = a.len();
    debug_assert_eq!(n, b.len());
    if n == 0 {
        return 0;
    }
    let nw = n.div_ceil(64);
    let LcssScratch { words, padded } = scratch;
    words.clear();
    words.resize(nw, u64::MAX);
    // The query padded to whole words with NaN, which matches nothing, so that groups never run past it.
    padded.clear();
    padded.extend_from_slice(a);
    padded.resize(nw * 64, f32::NAN);
    for (j, &bj) in b.iter().enumerate() {
        let lo = j.saturating_sub(band);
        let hi = (j + band).min(n - 1);
        let (w0, w1) = (lo / 64, hi / 64);
        let mut carry = 0u64;
        for w in w0..=w1 {
            let base = w * 64;
            let (r0, r1) = (lo.max(base) - base, hi.min(base + 63) - base);
            let mut m = 0u64;
            let mut g = r0 / G * G;
            while g <= r1 {
                m |= group(&padded[base + g..base + g + G], bj, eps) << g;
                g += G;
            }
            // Only the rows inside the window may match.
            m &= (u64::MAX << r0) & (u64::MAX >> (63 - r1));
            let v = words[w];
            let u = v & m;
            let (s1, c1) = v.overflowing_add(u);
            let (s2, c2) = s1.overflowing_add(carry);
            carry = u64::from(c1 | c2);
            words[w] = s2 | (v & !m);
        }
    }
    let tail = nw * 64 - n;
    let set: u32 = words.iter().map(|w| w.count_ones()).sum::<u32>() - tail as u32;
    n as u32 - set
}

#[cfg(target_arch = "x86_64")]
mod simd {
    use super::{LcssScratch, lcss_bits_with};
    use std::arch::x86_64::*;

    /// Four rows at once (SSE2, every x86-64 CPU).
    pub(super) fn lcss_bits_sse2(a: &[f32], b: &[f32], eps: f32, band: usize, scratch: &mut LcssScratch) -> u32 {
        lcss_bits_with::<4>(a, b, eps, band, scratch, |rows, x, eps| {
            assert!(rows.len() >= 4);
            // SAFETY: SSE2 is part of x86-64; the load reads 4 f32 of `rows` (checked).
            unsafe {
                let v = _mm_loadu_ps(rows.as_ptr());
                let d = _mm_andnot_ps(_mm_set1_ps(-0.0), _mm_sub_ps(v, _mm_set1_ps(x)));
                _mm_movemask_ps(_mm_cmplt_ps(d, _mm_set1_ps(eps))) as u64
            }
        })
    }

    /// Sixteen rows at once (AVX-512F).
    #[target_feature(enable = "avx512f")]
    pub(super) fn lcss_bits_avx512(a: &[f32], b: &[f32], eps: f32, band: usize, scratch: &mut LcssScratch) -> u32 {
        lcss_bits_with::<16>(a, b, eps, band, scratch, |rows, x, eps| {
            assert!(rows.len() >= 16);
            // SAFETY: called only inside this AVX-512F function; the load reads 16 f32 of `rows` (checked).
            unsafe {
                let v = _mm512_loadu_ps(rows.as_ptr());
                let d = _mm512_abs_ps(_mm512_sub_ps(v, _mm512_set1_ps(x)));
                _mm512_cmp_ps_mask::<_CMP_LT_OQ>(d, _mm512_set1_ps(eps)) as u64
            }
        })
    }
}

/// LCSS length of two equal-length series within the window `band`, by the banded dynamic programme (the
/// reference for [`lcss_bits`], and the kernel before it). `rows` are scratch rows of `len + 1`.
///
/// `L[i][j]` (1-based in the rows: index `j + 1` holds column `j`) is computed for `|i − j| ≤ band` only. A cell
/// left of the band in row `i` equals the cell above it (no match is possible there, and `L` is monotone), which
/// is what `cur[lo]` is seeded with; the cell right of the band in row `i − 1` equals that row's last band cell,
/// which is written one past the band after each row.
pub fn lcss_dp(a: &[f32], b: &[f32], eps: f32, band: usize, rows: &mut (Vec<u32>, Vec<u32>)) -> u32 {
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
        for n in [1usize, 2, 3, 7, 31, 63, 64, 65, 130, 200] {
            for band in [0usize, 1, 2, 5, 40, 63, 64, 70, 250] {
                for _ in 0..20 {
                    let a: Vec<f32> = (0..n).map(|_| next()).collect();
                    let b: Vec<f32> = (0..n).map(|_| next()).collect();
                    let mut rows = (vec![0; n + 1], vec![0; n + 1]);
                    let mut words = LcssScratch::default();
                    for eps in [0.05f32, 0.2, 0.5] {
                        let want = lcss_reference(&a, &b, eps, band);
                        assert_eq!(lcss_dp(&a, &b, eps, band, &mut rows), want, "n {n} δ {band}");
                        assert_eq!(lcss_bits(&a, &b, eps, band, &mut words), want, "bits: n {n} δ {band}");
                        assert_eq!(lcss_bits_portable(&a, &b, eps, band, &mut words), want, "portable: n {n} δ {band}");
                        #[cfg(target_arch = "x86_64")]
                        assert_eq!(simd::lcss_bits_sse2(&a, &b, eps, band, &mut words), want, "sse2: n {n} δ {band}");
                    }
                }
            }
        }
    }

    /// Long series (several words per window, carries across words) against the banded programme, with the
    /// near-ties of real recordings (many samples within ε of each other).
    #[test]
    fn bit_parallel_equals_the_banded_programme_on_long_series() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for n in [256usize, 511, 512, 1000] {
            for band in [0usize, 12, 25, 51, 100, 200] {
                let a: Vec<f32> = (0..n).map(|i| (i as f32 * 0.05).sin() + 0.1 * next()).collect();
                let b: Vec<f32> = (0..n).map(|i| ((i as f32 - 7.0) * 0.052).sin() + 0.1 * next()).collect();
                let mut rows = (vec![0; n + 1], vec![0; n + 1]);
                let mut words = LcssScratch::default();
                for eps in [0.01f32, 0.05, 0.2, 2.5] {
                    let want = lcss_dp(&a, &b, eps, band, &mut rows);
                    assert_eq!(lcss_bits(&a, &b, eps, band, &mut words), want, "n {n} δ {band} ε {eps}");
                    assert_eq!(lcss_bits_portable(&a, &b, eps, band, &mut words), want, "portable");
                    #[cfg(target_arch = "x86_64")]
                    assert_eq!(simd::lcss_bits_sse2(&a, &b, eps, band, &mut words), want, "sse2");
                }
            }
        }
    }

    #[test]
    fn a_shifted_copy_matches_fully_inside_the_window() {
        let a: Vec<f32> = (0..100).map(|i| (i as f32 * 0.3).sin()).collect();
        let b: Vec<f32> = (0..100).map(|i| ((i as f32 - 3.0) * 0.3).sin()).collect();
        let mut rows = (vec![0; 101], vec![0; 101]);
        assert_eq!(lcss_dp(&a, &b, 1e-4, 3, &mut rows), 97);
        assert!(lcss_dp(&a, &b, 1e-4, 2, &mut rows) < 20);
    }
}
