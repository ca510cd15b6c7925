//! Cross-correlation by FFT with MATLAB's `xcorr` semantics, and the re-cutting of a repetition against a
//! reference (report Algorithm 3).
//!
//! ## Lag convention
//! `xcorr(x, y)[k]` is R(m) = Σₙ x(n + m) · y(n) at lag m = k − (N − 1), for m = −(N−1) … N−1, where
//! N = max(len x, len y) and the shorter input is zero-padded at its end (as MATLAB does). If y is x delayed by
//! d samples, y(n) = x(n − d), R peaks at m = −d. [`recut`] reports the delay of the repetition relative to
//! the reference, `lag = d`, i.e. the argmax of `xcorr(repetition, reference)`.

use super::{check_columns, check_signal};
use crate::{Error, Result};
use nalgebra::DMatrix;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex64 as C;

/// MATLAB's `scaleopt`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum XcorrScale {
    /// Raw sums.
    None,
    /// Divided by N.
    Biased,
    /// Divided by N − |m|.
    Unbiased,
    /// Divided by √(Σx² · Σy²), so that the autocorrelation is 1 at lag 0. Inputs must have equal lengths
    /// (MATLAB's rule) and non-zero energy.
    Coeff,
}

/// The lag of output index `k` for inputs of (padded) length `n`.
pub fn xcorr_lag(k: usize, n: usize) -> isize {
    k as isize - (n as isize - 1)
}

/// The smallest 5-smooth length (2^a·3^b·5^c) ≥ n, which rustfft transforms quickly.
pub(crate) fn fast_len(n: usize) -> usize {
    let mut best = n.next_power_of_two();
    let mut p5 = 1;
    while p5 < best {
        let mut p35 = p5;
        while p35 < best {
            let mut v = p35;
            while v < n {
                v *= 2;
            }
            best = best.min(v);
            p35 *= 3;
        }
        p5 *= 5;
    }
    best
}

/// Raw correlation sums over all lags. Both real signals go through one complex FFT (x + i·y), separated by
/// Hermitian symmetry, which halves the transform work.
fn raw_xcorr(planner: &mut FftPlanner<f64>, x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len().max(y.len());
    let len = fast_len(2 * n - 1);
    let mut z = vec![C::new(0.0, 0.0); len];
    for (i, v) in x.iter().enumerate() {
        z[i].re = *v;
    }
    for (i, v) in y.iter().enumerate() {
        z[i].im = *v;
    }
    planner.plan_fft_forward(len).process(&mut z);
    // X_k = (Z_k + conj Z_{−k}) / 2, Y_k = (Z_k − conj Z_{−k}) / 2i, and the product X_k · conj(Y_k).
    let mut prod = vec![C::new(0.0, 0.0); len];
    for k in 0..len {
        let zk = z[k];
        let zm = z[(len - k) % len].conj();
        let xk = (zk + zm) * 0.5;
        let yk = (zk - zm) * C::new(0.0, -0.5);
        prod[k] = xk * yk.conj();
    }
    planner.plan_fft_inverse(len).process(&mut prod);
    let inv = 1.0 / len as f64;
    // Circular index of lag m is m (m ≥ 0) or len + m (m < 0).
    (0..2 * n - 1)
        .map(|k| {
            let m = xcorr_lag(k, n);
            let idx = if m >= 0 { m as usize } else { (len as isize + m) as usize };
            prod[idx].re * inv
        })
        .collect()
}

/// The cross-correlation of `x` and `y` over all 2N − 1 lags (see the module docs for the lag convention).
pub fn xcorr(x: &[f64], y: &[f64], scale: XcorrScale) -> Result<Vec<f64>> {
    check_signal(x, "xcorr x")?;
    check_signal(y, "xcorr y")?;
    let n = x.len().max(y.len());
    let mut r = super::with_planner(|p| raw_xcorr(p, x, y));
    match scale {
        XcorrScale::None => {}
        XcorrScale::Biased => r.iter_mut().for_each(|v| *v /= n as f64),
        XcorrScale::Unbiased => {
            for (k, v) in r.iter_mut().enumerate() {
                *v /= (n as isize - xcorr_lag(k, n).abs()) as f64;
            }
        }
        XcorrScale::Coeff => {
            if x.len() != y.len() {
                return Err(Error::shape("xcorr 'coeff' inputs (lengths must be equal)", x.len(), y.len()));
            }
            let energy = (x.iter().map(|v| v * v).sum::<f64>() * y.iter().map(|v| v * v).sum::<f64>()).sqrt();
            if energy == 0.0 {
                return Err(Error::invalid(
                    "xcorr 'coeff'",
                    "an input is zero everywhere; the coefficient is undefined",
                ));
            }
            r.iter_mut().for_each(|v| *v /= energy);
        }
    }
    Ok(r)
}

/// Which channels of a multichannel recording the re-cutting correlates.
#[derive(Clone, Debug, PartialEq)]
pub enum ChannelSelection {
    /// One channel (the report used Fz).
    One(usize),
    /// Every channel, equally weighted.
    All,
    /// One weight ≥ 0 per channel.
    Weights(Vec<f64>),
}

/// The result of [`recut`]: keep samples `start..end` of the repetition.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Recut {
    /// Delay of the repetition relative to the reference, in samples: repetition(n) ≈ reference(n − lag).
    pub lag: isize,
    pub start: usize,
    pub end: usize,
}

/// Report Algorithm 3: the lag of maximum correlation between a repetition and a reference
/// (samples × channels, any lengths, same channel count) and the trimmed range.
///
/// Each selected channel is centred (its mean removed: the cross-covariance, MATLAB's `xcov`) and its correlation
/// normalised by √(Σref² · Σrep²) of the centred signals, so that channels of different units
/// (N, N·m) weigh alike; the weighted sum's maximum gives the lag (ties: the most negative lag, as MATLAB's
/// `max`). A positive lag means the repetition starts `lag` samples early: its first `lag` samples are dropped.
/// A negative lag means it starts late; as in the report, its last |lag| samples are dropped instead.
/// Channels that are zero everywhere in either signal contribute nothing.
///
/// Errors: different channel counts, a channel index out of range, negative or non-finite weights, no usable
/// channel, or a lag that would remove the whole repetition.
pub fn recut(reference: &DMatrix<f64>, repetition: &DMatrix<f64>, channels: &ChannelSelection) -> Result<Recut> {
    let lag = recut_lag(reference, repetition, channels)?;
    let len = repetition.nrows();
    if lag.unsigned_abs() >= len {
        return Err(Error::invalid(
            "recut",
            format!("the correlation peak is at lag {lag}, which would remove all {len} samples of the repetition"),
        ));
    }
    Ok(trim(lag, len))
}

/// The cut of a repetition of `len` samples for a lag `lag` with `|lag| < len` (see [`recut`]).
pub fn trim(lag: isize, len: usize) -> Recut {
    if lag >= 0 {
        Recut { lag, start: lag as usize, end: len }
    } else {
        Recut { lag, start: 0, end: len - lag.unsigned_abs() }
    }
}

/// The lag of [`recut`], without the trimming and its check.
pub fn recut_lag(reference: &DMatrix<f64>, repetition: &DMatrix<f64>, channels: &ChannelSelection) -> Result<isize> {
    check_columns(reference, "recut reference")?;
    check_columns(repetition, "recut repetition")?;
    if reference.ncols() != repetition.ncols() {
        return Err(Error::shape("recut: channels of the repetition", reference.ncols(), repetition.ncols()));
    }
    let nc = reference.ncols();
    let weights: Vec<f64> = match channels {
        ChannelSelection::One(c) if *c < nc => (0..nc).map(|i| if i == *c { 1.0 } else { 0.0 }).collect(),
        ChannelSelection::One(c) => {
            return Err(Error::invalid("recut channel", format!("channel {c} does not exist (there are {nc})")));
        }
        ChannelSelection::All => vec![1.0; nc],
        ChannelSelection::Weights(w) => {
            if w.len() != nc {
                return Err(Error::shape("recut channel weights", nc, w.len()));
            }
            if let Some(i) = w.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(Error::invalid(
                    "recut channel weights",
                    format!("weight {i} is {}; weights must be >= 0", w[i]),
                ));
            }
            w.clone()
        }
    };
    let n = reference.nrows().max(repetition.nrows());
    let mut total = vec![0.0; 2 * n - 1];
    let mut used = 0;
    for c in 0..nc {
        if weights[c] == 0.0 {
            continue;
        }
        // Cross-covariance: each channel's mean removed first. A force plate's Fz carries the body weight, and
        // correlating that constant would pull the peak toward the lag of largest overlap (zero).
        let centred = |col: nalgebra::DVectorView<f64>| -> Vec<f64> {
            let mean = col.mean();
            col.iter().map(|v| v - mean).collect()
        };
        let (rep, refc) = (centred(repetition.column(c)), centred(reference.column(c)));
        let energy = (rep.iter().map(|v| v * v).sum::<f64>() * refc.iter().map(|v| v * v).sum::<f64>()).sqrt();
        if energy == 0.0 {
            continue;
        }
        used += 1;
        let r = super::with_planner(|p| raw_xcorr(p, &rep, &refc));
        for (t, v) in total.iter_mut().zip(&r) {
            *t += weights[c] * v / energy;
        }
    }
    if used == 0 {
        return Err(Error::invalid("recut", "no selected channel has non-zero energy in both signals"));
    }
    let mut best = 0;
    for k in 1..total.len() {
        if total[k] > total[best] {
            best = k;
        }
    }
    Ok(xcorr_lag(best, n))
}

#[cfg(test)]
mod tests {
    #[test]
    fn fast_len_is_the_smallest_5_smooth_length() {
        let smooth = |mut n: usize| {
            for p in [2, 3, 5] {
                while n.is_multiple_of(p) {
                    n /= p;
                }
            }
            n == 1
        };
        for n in 1..3000 {
            let f = super::fast_len(n);
            assert!(f >= n && smooth(f), "{n} -> {f}");
            assert!((n..f).all(|m| !smooth(m)), "{n} -> {f} is not the smallest");
        }
        assert_eq!(super::fast_len(19_999), 20_000);
    }
}
