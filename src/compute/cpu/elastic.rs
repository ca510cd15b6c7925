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
//! CPU twin of `shaders/elastic.wgsl` (host side `src/compute/gpu/elastic.rs`); the public entry point is
//! [`crate::compute::elastic::elastic_counts`].
//!
//! The count is computed bit-parallel ([`lcss_bits`]: one column of the match matrix per repetition sample, 64
//! rows a word, only the words around the band `|i − j| ≤ δ`); the banded dynamic programme ([`lcss_dp`],
//! `O(len · (2δ + 1))` cells) is kept as its reference. Measured in `benches/criteria.rs` (`elastic/*`).

/// LCSS counts of a batch of queries against one motion's repetitions at every ε of `eps`, in the layouts of
/// [`crate::compute::criteria_counts`]: `block` `[rep][channel][sample]`, `queries` `[query][channel][sample]`,
/// one table `[query][rep][channel]` per ε. `band` is δ in samples. Threaded over repetitions; inputs checked by
/// the caller ([`crate::compute::elastic::elastic_counts`]). The window's differences are computed once for up
/// to four thresholds, and the loops around them are shared.
#[allow(clippy::too_many_arguments)] // the same flat shape as the plain kernel
pub(crate) fn counts(
    block: &[f32],
    n_reps: usize,
    queries: &[f32],
    n_queries: usize,
    n_channels: usize,
    len: usize,
    eps: &[f32],
    band: usize,
) -> Vec<Vec<u32>> {
    let ne = eps.len();
    let per = n_channels * len;
    let mut counts = vec![vec![0u32; n_queries * n_reps * n_channels]; ne];
    if n_queries == 0 || n_reps == 0 {
        return counts;
    }
    let threads = crate::compute::available_threads().min(n_reps);
    let reps_per_thread = n_reps.div_ceil(threads);
    // Each thread owns a range of repetitions and writes `[query][rep][channel][ε]` entries of its range only;
    // the results are gathered afterwards.
    let parts: Vec<(usize, Vec<u32>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..n_reps)
            .step_by(reps_per_thread)
            .map(|r0| {
                let r1 = (r0 + reps_per_thread).min(n_reps);
                scope.spawn(move || {
                    let mut words = LcssScratch::default();
                    let mut out = vec![0u32; n_queries * (r1 - r0) * n_channels * ne];
                    for q in 0..n_queries {
                        for r in r0..r1 {
                            for c in 0..n_channels {
                                let a = &queries[q * per + c * len..q * per + (c + 1) * len];
                                let b = &block[r * per + c * len..r * per + (c + 1) * len];
                                let at = ((q * (r1 - r0) + (r - r0)) * n_channels + c) * ne;
                                lcss_bits_multi(a, b, eps, band, &mut words, &mut out[at..at + ne]);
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
        let width = out.len() / (n_queries * n_channels * ne);
        for q in 0..n_queries {
            for k in 0..width {
                for c in 0..n_channels {
                    let src = ((q * width + k) * n_channels + c) * ne;
                    let dst = (q * n_reps + r0 + k) * n_channels + c;
                    for (e, table) in counts.iter_mut().enumerate() {
                        table[dst] = out[src + e];
                    }
                }
            }
        }
    }
    counts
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
    let mut out = [0u32];
    lcss_bits_multi(a, b, &[eps], band, scratch, &mut out);
    out[0]
}

/// [`lcss_bits`] at every ε of `eps` at once, into `out` (`out.len() == eps.len()`): the differences of the
/// window's samples are computed once for up to four thresholds (more are taken four at a time).
///
/// # Panics
/// When `out` and `eps` differ in length, or `a` and `b` do.
pub fn lcss_bits_multi(a: &[f32], b: &[f32], eps: &[f32], band: usize, scratch: &mut LcssScratch, out: &mut [u32]) {
    assert_eq!(eps.len(), out.len(), "one count per ε");
    assert_eq!(a.len(), b.len(), "LCSS of equal-length series");
    for (e, o) in eps.chunks(4).zip(out.chunks_mut(4)) {
        match e.len() {
            1 => o.copy_from_slice(&dispatch::<1>(a, b, e.try_into().expect("1"), band, scratch)),
            2 => o.copy_from_slice(&dispatch::<2>(a, b, e.try_into().expect("2"), band, scratch)),
            3 => o.copy_from_slice(&dispatch::<3>(a, b, e.try_into().expect("3"), band, scratch)),
            _ => o.copy_from_slice(&dispatch::<4>(a, b, e.try_into().expect("4"), band, scratch)),
        }
    }
}

#[inline(always)]
fn dispatch<const K: usize>(a: &[f32], b: &[f32], eps: &[f32; K], band: usize, scratch: &mut LcssScratch) -> [u32; K] {
    #[cfg(target_arch = "x86_64")]
    {
        // One threshold: a word's 64 differences at once (measured 1.3× the group form); several: the groups,
        // whose word updates the compiler vectorises across thresholds (measured faster there).
        if K == 1 && std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512bw") {
            // SAFETY: the CPU has AVX-512F and BW (checked just above).
            return unsafe { simd::lcss_bits_avx512_words::<K>(a, b, eps, band, scratch) };
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above).
            return unsafe { simd::lcss_bits_avx512::<K>(a, b, eps, band, scratch) };
        }
        simd::lcss_bits_sse2::<K>(a, b, eps, band, scratch)
    }
    #[cfg(not(target_arch = "x86_64"))]
    lcss_bits_with::<8, K>(a, b, eps, band, scratch, match_group_scalar::<8, K>)
}

/// [`lcss_bits`] without SIMD (every architecture): the reference of the SIMD paths, tested equal to them.
pub fn lcss_bits_portable(a: &[f32], b: &[f32], eps: f32, band: usize, scratch: &mut LcssScratch) -> u32 {
    lcss_bits_with::<8, 1>(a, b, &[eps], band, scratch, match_group_scalar::<8, 1>)[0]
}

/// Scratch of [`lcss_bits`]: the column's words and the padded query (allocated once per thread).
#[derive(Default)]
pub struct LcssScratch {
    words: Vec<u64>,
    padded: Vec<f32>,
}

/// Per ε, bit `k` (k < G) set where `|rows[k] − x| < eps`: the plain kernel's f32 expression; NaN matches
/// nothing.
#[inline(always)]
fn match_group_scalar<const G: usize, const K: usize>(rows: &[f32], x: f32, eps: &[f32; K]) -> [u64; K] {
    let mut m = [0u64; K];
    for (k, &r) in rows[..G].iter().enumerate() {
        let d = (r - x).abs();
        for (mk, &e) in m.iter_mut().zip(eps) {
            *mk |= u64::from(d < e) << k;
        }
    }
    m
}

/// The bit-parallel recurrence at `K` thresholds, the match bits of the window's rows computed `G` at a time
/// by `group` (one mask per threshold). The words are laid out `[word][threshold]`.
#[inline(always)]
fn lcss_bits_with<const G: usize, const K: usize>(
    a: &[f32],
    b: &[f32],
    eps: &[f32; K],
    band: usize,
    scratch: &mut LcssScratch,
    group: impl Fn(&[f32], f32, &[f32; K]) -> [u64; K],
) -> [u32; K] {
    let n = a.len();
    debug_assert_eq!(n, b.len());
    if n == 0 {
        return [0; K];
    }
    let nw = n.div_ceil(64);
    let LcssScratch { words, padded } = scratch;
    words.clear();
    words.resize(nw * K, u64::MAX);
    // The query padded to whole words with NaN, which matches nothing, so that groups never run past it.
    padded.clear();
    padded.extend_from_slice(a);
    padded.resize(nw * 64, f32::NAN);
    for (j, &bj) in b.iter().enumerate() {
        let lo = j.saturating_sub(band);
        let hi = (j + band).min(n - 1);
        let (w0, w1) = (lo / 64, hi / 64);
        let mut carry = [0u64; K];
        for w in w0..=w1 {
            let base = w * 64;
            let (r0, r1) = (lo.max(base) - base, hi.min(base + 63) - base);
            let rows: &[f32; 64] = padded[base..base + 64].try_into().expect("whole words");
            let mut m = [0u64; K];
            let mut g = r0 / G * G;
            while g <= r1 {
                let bits = group(&rows[g..g + G], bj, eps);
                for (mk, bk) in m.iter_mut().zip(bits) {
                    *mk |= bk << g;
                }
                g += G;
            }
            // Only the rows inside the window may match.
            let window = (u64::MAX << r0) & (u64::MAX >> (63 - r1));
            let ws: &mut [u64; K] = (&mut words[w * K..w * K + K]).try_into().expect("K words");
            for k in 0..K {
                let mk = m[k] & window;
                let v = ws[k];
                let u = v & mk;
                let (s1, c1) = v.overflowing_add(u);
                let (s2, c2) = s1.overflowing_add(carry[k]);
                carry[k] = u64::from(c1 | c2);
                ws[k] = s2 | (v & !mk);
            }
        }
    }
    let tail = (nw * 64 - n) as u32;
    let mut out = [0u32; K];
    for (k, o) in out.iter_mut().enumerate() {
        let set: u32 = words.iter().skip(k).step_by(K).map(|w| w.count_ones()).sum::<u32>() - tail;
        *o = n as u32 - set;
    }
    out
}

#[cfg(target_arch = "x86_64")]
mod simd {
    use super::{LcssScratch, lcss_bits_with};
    use std::arch::x86_64::*;

    /// Four rows at once (SSE2, every x86-64 CPU).
    pub(super) fn lcss_bits_sse2<const K: usize>(
        a: &[f32],
        b: &[f32],
        eps: &[f32; K],
        band: usize,
        scratch: &mut LcssScratch,
    ) -> [u32; K] {
        let group = |rows: &[f32], x: f32, eps: &[f32; K]| {
            assert!(rows.len() >= 4);
            // SAFETY: SSE2 is part of x86-64; the load reads 4 f32 of `rows` (checked).
            unsafe {
                let v = _mm_loadu_ps(rows.as_ptr());
                let d = _mm_andnot_ps(_mm_set1_ps(-0.0), _mm_sub_ps(v, _mm_set1_ps(x)));
                let mut m = [0u64; K];
                for (mk, &e) in m.iter_mut().zip(eps) {
                    *mk = _mm_movemask_ps(_mm_cmplt_ps(d, _mm_set1_ps(e))) as u64;
                }
                m
            }
        };
        lcss_bits_with::<4, K>(a, b, eps, band, scratch, group)
    }

    /// A whole word of rows at once (AVX-512F/BW): the 64 differences of a word are computed once per column and
    /// compared with each threshold in four 16-lane comparisons, whose masks are joined into the word's 64 bits;
    /// rows outside the window are cleared afterwards. The same recurrence as [`lcss_bits_with`].
    #[target_feature(enable = "avx512f,avx512bw")]
    pub(super) fn lcss_bits_avx512_words<const K: usize>(
        a: &[f32],
        b: &[f32],
        eps: &[f32; K],
        band: usize,
        scratch: &mut LcssScratch,
    ) -> [u32; K] {
        let n = a.len();
        assert_eq!(n, b.len());
        if n == 0 {
            return [0; K];
        }
        let nw = n.div_ceil(64);
        let LcssScratch { words, padded } = scratch;
        words.clear();
        words.resize(nw * K, u64::MAX);
        padded.clear();
        padded.extend_from_slice(a);
        padded.resize(nw * 64, f32::NAN);
        let e: [__m512; K] = std::array::from_fn(|k| _mm512_set1_ps(eps[k]));
        let lt = |d: __m512, e: __m512| _mm512_cmp_ps_mask::<_CMP_LT_OQ>(d, e);
        for (j, &bj) in b.iter().enumerate() {
            let lo = j.saturating_sub(band);
            let hi = (j + band).min(n - 1);
            let (w0, w1) = (lo / 64, hi / 64);
            let x = _mm512_set1_ps(bj);
            let mut carry = [false; K];
            for w in w0..=w1 {
                let base = w * 64;
                let (r0, r1) = (lo.max(base) - base, hi.min(base + 63) - base);
                let window = (u64::MAX << r0) & (u64::MAX >> (63 - r1));
                let rows: &[f32; 64] = padded[base..base + 64].try_into().expect("whole words");
                // SAFETY: AVX-512F/BW are enabled for this function; each load reads 16 f32 of the 64 of `rows`.
                let d = unsafe {
                    let p = rows.as_ptr();
                    [0, 16, 32, 48].map(|o| _mm512_abs_ps(_mm512_sub_ps(_mm512_loadu_ps(p.add(o)), x)))
                };
                let ws: &mut [u64; K] = (&mut words[w * K..w * K + K]).try_into().expect("K words");
                for k in 0..K {
                    let low = _mm512_kunpackw(u32::from(lt(d[1], e[k])), u32::from(lt(d[0], e[k])));
                    let high = _mm512_kunpackw(u32::from(lt(d[3], e[k])), u32::from(lt(d[2], e[k])));
                    let m = _mm512_kunpackd(u64::from(high), u64::from(low));
                    let mk = m & window;
                    let v = ws[k];
                    let (s1, c1) = v.overflowing_add(v & mk);
                    let (s2, c2) = s1.overflowing_add(u64::from(carry[k]));
                    carry[k] = c1 | c2;
                    ws[k] = s2 | (v & !mk);
                }
            }
        }
        let tail = (nw * 64 - n) as u32;
        std::array::from_fn(|k| {
            let set: u32 = words.iter().skip(k).step_by(K).map(|w| w.count_ones()).sum::<u32>() - tail;
            n as u32 - set
        })
    }

    /// Sixteen rows at once (AVX-512F).
    #[target_feature(enable = "avx512f")]
    pub(super) fn lcss_bits_avx512<const K: usize>(
        a: &[f32],
        b: &[f32],
        eps: &[f32; K],
        band: usize,
        scratch: &mut LcssScratch,
    ) -> [u32; K] {
        let group = |rows: &[f32], x: f32, eps: &[f32; K]| {
            assert!(rows.len() >= 16);
            // SAFETY: called only inside this AVX-512F function; the load reads 16 f32 of `rows` (checked).
            unsafe {
                let v = _mm512_loadu_ps(rows.as_ptr());
                let d = _mm512_abs_ps(_mm512_sub_ps(v, _mm512_set1_ps(x)));
                let mut m = [0u64; K];
                for (mk, &e) in m.iter_mut().zip(eps) {
                    *mk = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(d, _mm512_set1_ps(e)) as u64;
                }
                m
            }
        };
        lcss_bits_with::<16, K>(a, b, eps, band, scratch, group)
    }
}

/// The window's envelope of a repetition's channel: `(lower, upper)` with `lower[i] = min b[j]` and
/// `upper[i] = max b[j]` over `|i − j| ≤ band` (a monotone queue, O(len)). With [`lcss_row_bound`] it bounds the
/// LCSS count of any query from above (Vlachos et al.'s bounding envelope, made exact for the f32 test).
pub fn window_envelope(b: &[f32], band: usize) -> (Vec<f32>, Vec<f32>) {
    let running = |better: fn(f32, f32) -> bool| -> Vec<f32> {
        let n = b.len();
        let mut out = Vec::with_capacity(n);
        let mut queue = std::collections::VecDeque::<usize>::new();
        let mut next = 0;
        for i in 0..n {
            // Admit every sample up to i + band, dropping the ones it dominates; expire those before i − band.
            while next < n && next <= i + band {
                while queue.back().is_some_and(|&k| !better(b[k], b[next])) {
                    queue.pop_back();
                }
                queue.push_back(next);
                next += 1;
            }
            while queue.front().is_some_and(|&k| k + band < i) {
                queue.pop_front();
            }
            out.push(b[*queue.front().expect("the window holds sample i")]);
        }
        out
    };
    (running(|kept, new| kept < new), running(|kept, new| kept > new))
}

/// Number of query rows that could match some repetition sample of their window, from the repetition's
/// [`window_envelope`]: an upper bound of [`lcss_bits`] (each match uses its own row). Exact for the f32 test
/// `|a_i − b_j| < ε`: if some `b_j` in `[lower_i, upper_i]` matches `a_i`, then `a_i` lies inside the envelope
/// or, rounding being monotone, within ε of its nearer edge.
pub fn lcss_row_bound(a: &[f32], lower: &[f32], upper: &[f32], eps: f32) -> u32 {
    a.iter()
        .zip(lower.iter().zip(upper))
        .map(|(&x, (&lo, &hi))| u32::from((x >= lo && x <= hi) | ((x - lo).abs() < eps) | ((x - hi).abs() < eps)))
        .sum()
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
                        assert_eq!(
                            simd::lcss_bits_sse2::<1>(&a, &b, &[eps], band, &mut words)[0],
                            want,
                            "sse2: n {n} δ {band}"
                        );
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
                    assert_eq!(simd::lcss_bits_sse2::<1>(&a, &b, &[eps], band, &mut words)[0], want, "sse2");
                }
            }
        }
    }

    /// Several thresholds in one pass (chunked four at a time) give each threshold's own count, on every path,
    /// and the batch kernel gives each threshold's table.
    #[test]
    fn several_thresholds_at_once_equal_one_at_a_time() {
        let mut state = 0x51_7cc1_b727_220au64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let grid = [0.2f32, 0.01, 0.05, 0.1, 0.02, 0.5];
        for n in [1usize, 63, 64, 65, 300, 700] {
            for band in [0usize, 3, 35, 70] {
                let a: Vec<f32> = (0..n).map(|i| (i as f32 * 0.04).sin() + 0.05 * next()).collect();
                let b: Vec<f32> = (0..n).map(|i| ((i as f32 - 4.0) * 0.041).sin() + 0.05 * next()).collect();
                let mut rows = (vec![0; n + 1], vec![0; n + 1]);
                let mut words = LcssScratch::default();
                for k in 1..=grid.len() {
                    let want: Vec<u32> = grid[..k].iter().map(|&e| lcss_dp(&a, &b, e, band, &mut rows)).collect();
                    let mut got = vec![0u32; k];
                    lcss_bits_multi(&a, &b, &grid[..k], band, &mut words, &mut got);
                    assert_eq!(got, want, "n {n} δ {band} {k} thresholds");
                }
                #[cfg(target_arch = "x86_64")]
                {
                    let e3: [f32; 3] = grid[..3].try_into().unwrap();
                    let want: Vec<u32> = e3.iter().map(|&e| lcss_dp(&a, &b, e, band, &mut rows)).collect();
                    assert_eq!(simd::lcss_bits_sse2::<3>(&a, &b, &e3, band, &mut words).to_vec(), want, "sse2 ×3");
                    let p3 = lcss_bits_with::<8, 3>(&a, &b, &e3, band, &mut words, match_group_scalar::<8, 3>);
                    assert_eq!(p3.to_vec(), want, "portable ×3");
                    if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512bw")
                    {
                        // SAFETY: the CPU has AVX-512F and BW (checked just above).
                        let (w3, g1) = unsafe {
                            (
                                simd::lcss_bits_avx512_words::<3>(&a, &b, &e3, band, &mut words),
                                simd::lcss_bits_avx512::<1>(&a, &b, &[e3[1]], band, &mut words),
                            )
                        };
                        assert_eq!(w3.to_vec(), want, "avx-512 words ×3");
                        assert_eq!(g1[0], want[1], "avx-512 groups ×1");
                    }
                }
            }
        }
        let (nr, nq, nch, len) = (5usize, 3usize, 2usize, 150usize);
        let block: Vec<f32> = (0..nr * nch * len).map(|i| (i as f32 * 0.03).sin() + 0.1 * next()).collect();
        let queries: Vec<f32> = (0..nq * nch * len).map(|i| (i as f32 * 0.031).cos() + 0.1 * next()).collect();
        let all = counts(&block, nr, &queries, nq, nch, len, &grid, 8);
        let mut words = LcssScratch::default();
        for (e, table) in grid.iter().zip(&all) {
            assert_eq!(table, &counts(&block, nr, &queries, nq, nch, len, &[*e], 8)[0], "ε {e}");
            for q in 0..nq {
                for r in 0..nr {
                    for c in 0..nch {
                        let a = &queries[(q * nch + c) * len..(q * nch + c + 1) * len];
                        let b = &block[(r * nch + c) * len..(r * nch + c + 1) * len];
                        assert_eq!(table[(q * nr + r) * nch + c], lcss_bits(a, b, *e, 8, &mut words));
                    }
                }
            }
        }
    }

    /// The envelope is the window's minimum and maximum, and the row bound is above the LCSS count and above
    /// the number of rows with a match in their window (which it equals when every gap is narrower than ε).
    #[test]
    fn the_envelope_bound_is_above_the_count() {
        let mut state = 0x2b99_2ddf_a232_49d6u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut words = LcssScratch::default();
        for n in [1usize, 2, 5, 64, 200, 513] {
            for band in [0usize, 1, 4, 30, 600] {
                let a: Vec<f32> = (0..n).map(|i| (i as f32 * 0.07).sin() + 0.3 * next()).collect();
                let b: Vec<f32> = (0..n).map(|i| (i as f32 * 0.071).cos() + 0.3 * next()).collect();
                let (lo, hi) = window_envelope(&b, band);
                for i in 0..n {
                    let w = &b[i.saturating_sub(band)..(i + band + 1).min(n)];
                    assert_eq!(lo[i], w.iter().copied().fold(f32::INFINITY, f32::min), "min n {n} δ {band} i {i}");
                    assert_eq!(hi[i], w.iter().copied().fold(f32::NEG_INFINITY, f32::max), "max");
                }
                for eps in [0.01f32, 0.05, 0.3] {
                    let rows_with_a_match = (0..n)
                        .filter(|&i| {
                            b[i.saturating_sub(band)..(i + band + 1).min(n)].iter().any(|&y| (a[i] - y).abs() < eps)
                        })
                        .count() as u32;
                    let bound = lcss_row_bound(&a, &lo, &hi, eps);
                    assert!(bound >= rows_with_a_match, "n {n} δ {band} ε {eps}");
                    assert!(rows_with_a_match >= lcss_bits(&a, &b, eps, band, &mut words));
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
