//! Automatic choice of a low-pass cutoff frequency: Winter's residual analysis and a spectral power fraction.
//!
//! Both assume what biomechanical signals usually are: a **low-frequency** movement (joint angles, marker
//! coordinates, forces) plus **broadband, roughly white** measurement noise. Every frequency is in Hz; every
//! function takes the sample rate `fs` in Hz.
//!
//! # Residual analysis (Winter 2009, §3.4.4.3)
//!
//! For each cutoff fc of a grid the signal is filtered with the crate's zero-phase Butterworth low-pass
//! ([`butter`](super::butter) of order 2 applied forward and backward by [`sosfiltfilt`](super::sosfiltfilt):
//! Winter's 4th-order zero-lag filter) and the residual R(fc) = RMS(x − x̂) is formed. Above the signal's
//! content R(fc) is the noise the filter removes; for white noise of RMS σ its square falls almost linearly,
//! E[R²(fc)] = σ²·ρ(fc) with ρ(fc) = (1/π)∫₀^π (1 − G(ω))² dω ≈ 1 − 1.39·fc/f_N (G = |H|² the two-pass
//! gain, f_N = fs/2). A straight line fitted to that tail, extrapolated to fc = 0, has the intercept
//! a ≈ σ — the RMS of all the noise (a 0 Hz filter would remove all of it). The chosen cutoff is the lowest
//! fc where R(fc) ≤ a: there the signal distortion the filter adds (R rising above the line) equals the noise
//! it lets through. The returned cutoff is the **design cutoff of each pass** (use it with `butter(order, …)`
//! and `sosfiltfilt`); at that frequency the zero-phase pair attenuates by 6 dB (Winter's correction factor
//! 0.802 would give the single-pass −3 dB point; dynid does not apply it).
//!
//! How the tail is chosen, and what happens when there is no noise tail, is documented on
//! [`WinterOptions`] and [`CutoffRule`].
//!
//! # Spectral power fraction
//!
//! [`spectral_cutoff`] is the frequency below which a given fraction (e.g. 0.99) of the power of the linearly
//! detrended signal lies, from a Hann-windowed periodogram. It measures content, noise included: on noisy data
//! it grows with the noise, so it suits clean signals (force plates, simulated data) or a check of the residual
//! analysis.

use super::{Padding, check_columns, check_rate, check_signal};
use crate::{Error, Result};
use nalgebra::DMatrix;
use rustfft::num_complex::Complex64 as C;
use std::f64::consts::PI;

/// The fewest samples [`winter_residual_cutoff`] accepts.
pub const WINTER_MIN_SAMPLES: usize = 32;
/// The fewest cutoffs the residual-analysis grid may have.
pub const WINTER_MIN_GRID: usize = 8;
/// The fewest grid points a noise tail may have.
pub const WINTER_MIN_TAIL: usize = 4;
/// The fewest samples [`spectral_cutoff`] accepts.
pub const SPECTRAL_MIN_SAMPLES: usize = 16;

/// The options of [`winter_residual_cutoff`]. `Default` is the documented grid.
#[derive(Clone, Debug, PartialEq)]
pub struct WinterOptions {
    /// The lowest cutoff of the grid, Hz (default 0.5).
    pub min_hz: f64,
    /// The highest cutoff of the grid, Hz; `None` (default): min(0.4·fs, 25 Hz). Must be below fs/2.
    pub max_hz: Option<f64>,
    /// The grid step, Hz (default 0.25). The grid is min_hz, min_hz + step, … up to max_hz (included when it
    /// falls on the grid).
    pub step_hz: f64,
    /// The Butterworth order of each pass (default 2: with the backward pass a 4th-order zero-phase filter).
    pub order: usize,
    /// The noise tail as (low, high) Hz: the grid points in that band are fitted and nothing is adapted.
    /// `None` (default): automatic. The automatic tail starts as the **upper half of the grid**
    /// [max_hz/2, max_hz]; when the chosen cutoff fc lies above tail_start/1.5 (signal content reaching into
    /// the tail, so the line was partly fitted to signal distortion), the tail start is raised to 1.5·fc and
    /// the fit repeated (at most 8 times, keeping at least the top quarter of the grid and
    /// [`WINTER_MIN_TAIL`] points). At 1.5·fc the distortion residual is (1/1.5)⁴ ≈ 20 % of its value at fc,
    /// where it is about a third of the noise, so it changes R by well under 1 %.
    pub tail_hz: Option<(f64, f64)>,
    /// For [`CutoffRule::NoNoiseTail`]: the cutoff returned is the lowest grid fc with
    /// R(fc) ≤ `content_tolerance`·RMS(x − mean) (default 1e-4: the filter changes the signal by at most
    /// 0.01 % RMS), or the grid maximum when no grid cutoff gets there.
    pub content_tolerance: f64,
}

impl Default for WinterOptions {
    fn default() -> Self {
        WinterOptions { min_hz: 0.5, max_hz: None, step_hz: 0.25, order: 2, tail_hz: None, content_tolerance: 1e-4 }
    }
}

/// Which rule produced a [`CutoffChoice`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CutoffRule {
    /// Winter's rule: the lowest fc with R(fc) ≤ a, linearly interpolated between that grid point and the one
    /// below it.
    Intercept,
    /// R(fc) ≤ a already at the lowest grid cutoff: the signal has no content above it that the noise does
    /// not hide (pure noise gives this). The cutoff is the grid minimum.
    BelowGrid,
    /// The tail does not behave like white noise, so there is no noise level to compare with: the fitted
    /// slope is ≥ 0, the intercept is ≤ 0 or below 1e-9·RMS(x − mean) (a noise-free signal), or R falls across
    /// the tail by more than twice (in log) what white noise allows, R(hi)/R(lo) < ρ(hi)/ρ(lo) (signal
    /// distortion still dominates at the grid maximum, or the noise is not white). The cutoff is the content
    /// bound of [`WinterOptions::content_tolerance`].
    NoNoiseTail,
}

/// The result of [`winter_residual_cutoff`], with the curve for reports.
#[derive(Clone, Debug, PartialEq)]
pub struct CutoffChoice {
    /// The chosen cutoff, Hz (the design cutoff of each pass of the zero-phase filter).
    pub cutoff_hz: f64,
    /// The tail line's intercept a at 0 Hz: the estimated RMS of the (white) noise, in the signal's unit. Not a
    /// noise estimate when `rule` is [`CutoffRule::NoNoiseTail`].
    pub noise_rms: f64,
    /// The tail line's slope, signal unit per Hz.
    pub slope_per_hz: f64,
    /// The band whose grid points were fitted, (low, high) Hz.
    pub tail_hz: (f64, f64),
    /// RMS(x − mean), the signal's unit.
    pub signal_rms: f64,
    /// The rule that chose the cutoff.
    pub rule: CutoffRule,
    /// The grid of cutoffs, Hz.
    pub grid_hz: Vec<f64>,
    /// R(fc) = RMS(x − x̂) for each grid cutoff, the signal's unit.
    pub residuals: Vec<f64>,
}

/// The result of [`winter_residual_cutoff_columns`].
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnsCutoffChoice {
    /// The median of the channels' cutoffs (the mean of the two middle ones for an even count), Hz.
    pub cutoff_hz: f64,
    /// The per-channel analyses; `None` for a constant channel, which is left out of the median.
    pub channels: Vec<Option<CutoffChoice>>,
}

/// The residual-analysis grid for `fs`: cutoffs in Hz.
fn winter_grid(fs: f64, opts: &WinterOptions) -> Result<Vec<f64>> {
    let nyquist = fs / 2.0;
    let max = opts.max_hz.unwrap_or((0.4 * fs).min(25.0));
    if !(opts.min_hz.is_finite() && opts.min_hz > 0.0) {
        return Err(Error::invalid("residual analysis grid", format!("min_hz must be > 0 Hz, found {}", opts.min_hz)));
    }
    if !(opts.step_hz.is_finite() && opts.step_hz > 0.0) {
        return Err(Error::invalid(
            "residual analysis grid",
            format!("step_hz must be > 0 Hz, found {}", opts.step_hz),
        ));
    }
    if !(max.is_finite() && max < nyquist) {
        return Err(Error::invalid(
            "residual analysis grid",
            format!("max_hz must be below the Nyquist frequency {nyquist} Hz (fs = {fs} Hz), found {max} Hz"),
        ));
    }
    let count = if max >= opts.min_hz { ((max - opts.min_hz) / opts.step_hz + 1e-9).floor() as usize + 1 } else { 0 };
    if count < WINTER_MIN_GRID {
        return Err(Error::invalid(
            "residual analysis grid",
            format!(
                "{} Hz to {max} Hz in steps of {} Hz gives {count} cutoffs; at least {WINTER_MIN_GRID} are needed \
                 (fs = {fs} Hz: lower min_hz or step_hz)",
                opts.min_hz, opts.step_hz
            ),
        ));
    }
    Ok((0..count).map(|k| opts.min_hz + k as f64 * opts.step_hz).collect())
}

/// The expected residual power fraction of white noise, ρ(fc) = (1/π)∫₀^π (1 − G(ω))² dω with
/// G = 1/(1 + (tan(ω/2)/tan(π·fc/fs))^(2·order)), the two-pass gain of the digital Butterworth (midpoint rule).
fn white_residual_fraction(fc: f64, fs: f64, order: usize) -> f64 {
    const M: usize = 2048;
    let tc = (PI * fc / fs).tan();
    let sum: f64 = (0..M)
        .map(|k| {
            let w = (k as f64 + 0.5) * PI / M as f64;
            let u = ((w / 2.0).tan() / tc).powi(2 * order as i32);
            let removed = if u.is_finite() { u / (1.0 + u) } else { 1.0 };
            removed * removed
        })
        .sum();
    sum / M as f64
}

/// Ordinary least-squares line y = a + b·x; returns (a, b).
fn fit_line(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - mx) * (v - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(u, v)| (u - mx) * (v - my)).sum();
    let b = sxy / sxx;
    (my - b * mx, b)
}

/// Winter's rule on the curve: the lowest fc with R ≤ a (interpolated), or None.
fn intercept_crossing(grid: &[f64], r: &[f64], a: f64) -> Option<(f64, bool)> {
    let i = r.iter().position(|&v| v <= a)?;
    if i == 0 {
        return Some((grid[0], true));
    }
    let (r0, r1) = (r[i - 1], r[i]);
    let t = if r0 > r1 { ((r0 - a) / (r0 - r1)).clamp(0.0, 1.0) } else { 1.0 };
    Some((grid[i - 1] + t * (grid[i] - grid[i - 1]), false))
}

/// Winter's residual analysis for one channel `x` sampled at `fs` Hz: the cutoff (Hz) at which the residual
/// of the zero-phase Butterworth low-pass equals the extrapolated noise RMS. See the module `signal::cutoff` for the
/// method, [`WinterOptions`] for the grid and the tail, [`CutoffRule`] for the special cases.
///
/// Assumes a low-frequency signal plus white noise; the grid maximum must lie above the signal's content for
/// the tail to contain noise only.
///
/// Errors: a bad sample rate or grid; fewer than [`WINTER_MIN_SAMPLES`] samples (or not more than the
/// filter's pad length); a non-finite sample; a constant signal (nothing to filter: RMS(x − mean) = 0);
/// a `tail_hz` band holding fewer than [`WINTER_MIN_TAIL`] grid points.
pub fn winter_residual_cutoff(x: &[f64], fs: f64, opts: &WinterOptions) -> Result<CutoffChoice> {
    const WHAT: &str = "residual analysis input";
    check_rate(fs, "winter_residual_cutoff")?;
    check_signal(x, WHAT)?;
    let grid = winter_grid(fs, opts)?;
    if opts.order == 0 {
        return Err(Error::invalid("residual analysis filter order", "must be at least 1"));
    }
    if !(opts.content_tolerance.is_finite() && opts.content_tolerance > 0.0) {
        return Err(Error::invalid(
            "residual analysis content tolerance",
            format!("must be > 0, found {}", opts.content_tolerance),
        ));
    }
    let n = x.len();
    let pad = Padding::Scipy.length(&super::butter(opts.order, super::BandType::Lowpass(grid[0]), fs)?);
    let needed = WINTER_MIN_SAMPLES.max(pad + 1);
    if n < needed {
        return Err(Error::invalid(
            WHAT,
            format!("the signal has {n} samples; residual analysis needs at least {needed} (order {})", opts.order),
        ));
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let centred: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let signal_rms = rms(&centred);
    if signal_rms == 0.0 || signal_rms <= 1e-13 * mean.abs() {
        return Err(Error::invalid(
            WHAT,
            format!("the signal is constant ({mean}): it has no content to choose a cutoff for"),
        ));
    }
    let mut residuals = Vec::with_capacity(grid.len());
    for &fc in &grid {
        let sos = super::butter(opts.order, super::BandType::Lowpass(fc), fs)?;
        let y = super::sosfiltfilt(&sos, &centred, Padding::Scipy)?;
        let d: Vec<f64> = centred.iter().zip(&y).map(|(u, v)| u - v).collect();
        residuals.push(rms(&d));
    }

    let last = grid.len() - 1;
    let (mut lo, hi, adapt) = match opts.tail_hz {
        Some((a, b)) => {
            let idx: Vec<usize> = (0..grid.len()).filter(|&i| grid[i] >= a - 1e-9 && grid[i] <= b + 1e-9).collect();
            if idx.len() < WINTER_MIN_TAIL {
                return Err(Error::invalid(
                    "residual analysis tail",
                    format!(
                        "{a} Hz to {b} Hz holds {} grid cutoffs of {} Hz to {} Hz; at least {WINTER_MIN_TAIL} are needed",
                        idx.len(),
                        grid[0],
                        grid[last]
                    ),
                ));
            }
            (idx[0], idx[idx.len() - 1], false)
        }
        None => (grid.iter().position(|&f| f >= grid[last] / 2.0 - 1e-9).unwrap_or(0), last, true),
    };
    // The highest start the automatic tail may move to: the top quarter of the grid, WINTER_MIN_TAIL points.
    let highest_start = last + 1 - (grid.len() / 4).max(WINTER_MIN_TAIL);
    let mut line = fit_line(&grid[lo..=hi], &residuals[lo..=hi]);
    let mut crossing = intercept_crossing(&grid, &residuals, line.0);
    if adapt {
        for _ in 0..8 {
            let Some((fc, _)) = crossing else { break };
            if 1.5 * fc <= grid[lo] || lo >= highest_start {
                break;
            }
            let next = grid.iter().position(|&f| f >= 1.5 * fc - 1e-9).unwrap_or(last).min(highest_start);
            if next <= lo {
                break;
            }
            lo = next;
            line = fit_line(&grid[lo..=hi], &residuals[lo..=hi]);
            crossing = intercept_crossing(&grid, &residuals, line.0);
        }
    }
    let (a, b) = line;
    let white_decay =
        white_residual_fraction(grid[hi], fs, opts.order) / white_residual_fraction(grid[lo], fs, opts.order);
    let noise_like =
        b < 0.0 && a > 1e-9 * signal_rms && residuals[hi] >= residuals[lo] * white_decay && crossing.is_some();
    let (cutoff_hz, rule) = if noise_like {
        let (fc, below) = crossing.expect("checked above");
        (fc, if below { CutoffRule::BelowGrid } else { CutoffRule::Intercept })
    } else {
        let bound = opts.content_tolerance * signal_rms;
        let fc = residuals.iter().position(|&r| r <= bound).map_or(grid[last], |i| grid[i]);
        (fc, CutoffRule::NoNoiseTail)
    };
    Ok(CutoffChoice {
        cutoff_hz,
        noise_rms: a,
        slope_per_hz: b,
        tail_hz: (grid[lo], grid[hi]),
        signal_rms,
        rule,
        grid_hz: grid,
        residuals,
    })
}

/// [`winter_residual_cutoff`] for every column (channel) of a samples × channels matrix — e.g. all joint angles
/// of a trial — combined into one cutoff: the **median** of the per-channel cutoffs, constant channels left
/// out. The median is used because one channel must not decide the cutoff of all: a channel with a glitch or
/// coloured noise (which gives the grid maximum) or a nearly still joint (the grid minimum) moves the median
/// by at most one rank, whereas the maximum follows the noisiest channel; and weighting by signal power would
/// make the result depend on the channels' units (metres against radians). A channel whose own choice lies
/// above the median is filtered more than it would choose; where that matters, take the per-channel results
/// from [`ColumnsCutoffChoice::channels`] (their maximum is the conservative alternative).
///
/// Errors: those of [`winter_residual_cutoff`] for any channel (naming it), except a constant channel; an
/// empty matrix; all channels constant.
pub fn winter_residual_cutoff_columns(x: &DMatrix<f64>, fs: f64, opts: &WinterOptions) -> Result<ColumnsCutoffChoice> {
    check_columns(x, "residual analysis input")?;
    let mut channels = Vec::with_capacity(x.ncols());
    for c in 0..x.ncols() {
        let col = x.column(c);
        let s = col.as_slice();
        let mean = s.iter().sum::<f64>() / s.len() as f64;
        let dev = (s.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / s.len() as f64).sqrt();
        if dev == 0.0 || dev <= 1e-13 * mean.abs() {
            channels.push(None);
            continue;
        }
        let choice = winter_residual_cutoff(s, fs, opts).map_err(|e| match e {
            Error::InvalidInput { what, message } => Error::invalid(format!("{what}, channel {c}"), message),
            other => other,
        })?;
        channels.push(Some(choice));
    }
    let mut cutoffs: Vec<f64> = channels.iter().flatten().map(|c| c.cutoff_hz).collect();
    if cutoffs.is_empty() {
        return Err(Error::invalid(
            "residual analysis input",
            format!("all {} channels are constant: there is no content to choose a cutoff for", x.ncols()),
        ));
    }
    cutoffs.sort_by(f64::total_cmp);
    let m = cutoffs.len();
    let cutoff_hz = if m % 2 == 1 { cutoffs[m / 2] } else { 0.5 * (cutoffs[m / 2 - 1] + cutoffs[m / 2]) };
    Ok(ColumnsCutoffChoice { cutoff_hz, channels })
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// The one-sided periodogram of the linearly detrended, Hann-windowed (periodic Hann, no zero padding) signal:
/// power at bins k·fs/n, k = 0..=n/2. Errors for a short or non-finite signal.
fn detrended_periodogram(x: &[f64], what: &str) -> Result<Vec<f64>> {
    check_signal(x, what)?;
    let n = x.len();
    if n < SPECTRAL_MIN_SAMPLES {
        return Err(Error::invalid(
            what,
            format!("the signal has {n} samples; the spectral cutoff needs at least {SPECTRAL_MIN_SAMPLES}"),
        ));
    }
    // Least-squares line through (i, x_i), removed.
    let nf = n as f64;
    let mt = (nf - 1.0) / 2.0;
    let mx = x.iter().sum::<f64>() / nf;
    let (mut stt, mut stx) = (0.0, 0.0);
    for (i, &v) in x.iter().enumerate() {
        let t = i as f64 - mt;
        stt += t * t;
        stx += t * (v - mx);
    }
    let slope = stx / stt;
    let mut buf: Vec<C> = x
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let d = v - mx - slope * (i as f64 - mt);
            let w = 0.5 - 0.5 * (2.0 * PI * i as f64 / nf).cos();
            C::new(d * w, 0.0)
        })
        .collect();
    super::with_planner(|p| p.plan_fft_forward(n).process(&mut buf));
    Ok((0..=n / 2)
        .map(|k| {
            let p = buf[k].norm_sqr();
            // Both halves of the spectrum, except the DC and (even n) Nyquist bins, which have no mirror.
            if k == 0 || (n.is_multiple_of(2) && k == n / 2) { p } else { 2.0 * p }
        })
        .collect())
}

/// The lowest bin frequency k·fs/n whose cumulative power (bins 0..=k) reaches `fraction` of the total.
fn fraction_frequency(power: &[f64], n: usize, fs: f64, fraction: f64) -> f64 {
    let total: f64 = power.iter().sum();
    let mut cum = 0.0;
    for (k, p) in power.iter().enumerate() {
        cum += p;
        if cum >= fraction * total {
            return k as f64 * fs / n as f64;
        }
    }
    (power.len() - 1) as f64 * fs / n as f64
}

fn check_fraction(fraction: f64) -> Result<()> {
    if !(fraction.is_finite() && fraction > 0.0 && fraction <= 1.0) {
        return Err(Error::invalid("spectral cutoff power fraction", format!("must be in (0, 1], found {fraction}")));
    }
    Ok(())
}

/// The frequency (Hz) below which `power_fraction` (in (0, 1], e.g. 0.99) of the power of `x` lies: the signal
/// (sampled at `fs` Hz) is linearly detrended (so an offset or a drift does not count as low-frequency power),
/// Hann-windowed and transformed without zero padding; the result is the lowest bin frequency k·fs/n whose
/// cumulative one-sided power reaches the fraction.
///
/// Resolution: bins are fs/n apart, and the Hann window spreads a pure tone over its main lobe of ±2 bins, so a
/// tone at f gives a value in [f, f + 2·fs/n] (f + fs/n for a whole number of periods). Noise counts as
/// content: white noise of a tenth of the signal's RMS already carries 1 % of the power.
///
/// Errors: a bad rate; fewer than [`SPECTRAL_MIN_SAMPLES`] samples; a non-finite sample; a fraction outside
/// (0, 1]; a signal with no power after detrending (a constant or a straight line).
pub fn spectral_cutoff(x: &[f64], fs: f64, power_fraction: f64) -> Result<f64> {
    const WHAT: &str = "spectral cutoff input";
    check_rate(fs, "spectral_cutoff")?;
    check_fraction(power_fraction)?;
    let power = detrended_periodogram(x, WHAT)?;
    let total: f64 = power.iter().sum();
    let scale: f64 = x.iter().map(|v| v * v).sum::<f64>().max(f64::MIN_POSITIVE) * x.len() as f64;
    if total <= 1e-26 * scale {
        return Err(Error::invalid(
            WHAT,
            "the signal has no power after linear detrending (a constant or a straight line)",
        ));
    }
    Ok(fraction_frequency(&power, x.len(), fs, power_fraction))
}

/// [`spectral_cutoff`] over every column (channel) of a samples × channels matrix: each channel's periodogram
/// is divided by its total power, the normalised periodograms are summed, and the result is the frequency below
/// which `power_fraction` of that sum lies. Each channel thus counts equally whatever its unit or amplitude (a
/// joint in radians against a marker in millimetres), and the cutoff keeps `power_fraction` of the channels'
/// average normalised power: a channel whose content lies higher pulls it up by its share. Channels with no
/// power after detrending are left out.
///
/// Errors: those of [`spectral_cutoff`] for any channel; an empty matrix; no channel with power.
pub fn spectral_cutoff_columns(x: &DMatrix<f64>, fs: f64, power_fraction: f64) -> Result<f64> {
    check_rate(fs, "spectral_cutoff_columns")?;
    check_fraction(power_fraction)?;
    check_columns(x, "spectral cutoff input")?;
    let n = x.nrows();
    let mut sum = vec![0.0; n / 2 + 1];
    let mut used = 0;
    for c in 0..x.ncols() {
        let s = x.column(c);
        let s = s.as_slice();
        let power = detrended_periodogram(s, &format!("spectral cutoff input, channel {c}"))?;
        let total: f64 = power.iter().sum();
        let scale: f64 = s.iter().map(|v| v * v).sum::<f64>().max(f64::MIN_POSITIVE) * n as f64;
        if total <= 1e-26 * scale {
            continue;
        }
        used += 1;
        for (acc, p) in sum.iter_mut().zip(&power) {
            *acc += p / total;
        }
    }
    if used == 0 {
        return Err(Error::invalid(
            "spectral cutoff input",
            format!("none of the {} channels has power after linear detrending", x.ncols()),
        ));
    }
    Ok(fraction_frequency(&sum, n, fs, power_fraction))
}
