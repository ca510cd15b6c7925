//! Offset removal over a stationary window (report Algorithm 6), trapezoidal integration (Algorithm 7) and
//! numerical differentiation (`numpy.gradient`).

use super::{check_columns, check_signal};
use crate::{Error, Result};
use nalgebra::DMatrix;

fn check_time(t: &[f64], n: usize, what: &str) -> Result<()> {
    if t.len() != n {
        return Err(Error::shape(format!("{what}: time vector length"), n, t.len()));
    }
    check_signal(t, &format!("{what}: time"))?;
    if let Some(i) = t.windows(2).position(|w| !(w[1] > w[0])) {
        return Err(Error::invalid(
            format!("{what}: time"),
            format!("must increase strictly; t[{}] = {} follows t[{i}] = {}", i + 1, t[i + 1], t[i]),
        ));
    }
    Ok(())
}

/// The cumulative integral of `y` over the times `t` by the trapezoidal rule, starting at 0
/// (`scipy.integrate.cumulative_trapezoid(y, t, initial=0)`): `I[i+1] = I[i] + (y[i] + y[i+1]) · (t[i+1] − t[i]) / 2`.
/// The report's Algorithm 7 omits the factor ½, which doubles every integral; dynid uses the correct rule.
pub fn cumulative_trapezoid(t: &[f64], y: &[f64]) -> Result<Vec<f64>> {
    check_signal(y, "cumulative_trapezoid input")?;
    check_time(t, y.len(), "cumulative_trapezoid")?;
    let mut out = Vec::with_capacity(y.len());
    let mut acc = 0.0;
    out.push(acc);
    for i in 1..y.len() {
        acc += (t[i] - t[i - 1]) * (y[i] + y[i - 1]) / 2.0;
        out.push(acc);
    }
    Ok(out)
}

/// [`cumulative_trapezoid`] for a uniform step `dt` seconds.
pub fn cumulative_trapezoid_uniform(y: &[f64], dt: f64) -> Result<Vec<f64>> {
    check_signal(y, "cumulative_trapezoid input")?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::invalid("cumulative_trapezoid step", format!("must be > 0 s, found {dt}")));
    }
    let mut out = Vec::with_capacity(y.len());
    let mut acc = 0.0;
    out.push(acc);
    for i in 1..y.len() {
        acc += dt * (y[i] + y[i - 1]) / 2.0;
        out.push(acc);
    }
    Ok(out)
}

/// The accuracy of [`gradient`] at the two end samples (numpy's `edge_order`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeOrder {
    /// One-sided first differences.
    First,
    /// One-sided second-order differences (needs 3 samples).
    Second,
}

/// The derivative of `y` sampled at times `t` as `numpy.gradient(y, t, edge_order)`: second-order central
/// differences inside (the non-uniform formula unless every step is bitwise equal, as numpy), one-sided at the
/// ends.
pub fn gradient(t: &[f64], y: &[f64], edge: EdgeOrder) -> Result<Vec<f64>> {
    check_signal(y, "gradient input")?;
    check_time(t, y.len(), "gradient")?;
    let dx: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if dx.iter().all(|&d| d == dx.first().copied().unwrap_or(0.0)) && !dx.is_empty() {
        return gradient_uniform(y, dx[0], edge);
    }
    let n = y.len();
    let need = if edge == EdgeOrder::First { 2 } else { 3 };
    if n < need {
        return Err(Error::invalid("gradient input", format!("needs at least {need} samples, found {n}")));
    }
    let mut out = vec![0.0; n];
    for i in 1..n - 1 {
        let (d1, d2) = (dx[i - 1], dx[i]);
        let a = -d2 / (d1 * (d1 + d2));
        let b = (d2 - d1) / (d1 * d2);
        let c = d1 / (d2 * (d1 + d2));
        out[i] = a * y[i - 1] + b * y[i] + c * y[i + 1];
    }
    match edge {
        EdgeOrder::First => {
            out[0] = (y[1] - y[0]) / dx[0];
            out[n - 1] = (y[n - 1] - y[n - 2]) / dx[n - 2];
        }
        EdgeOrder::Second => {
            let (d1, d2) = (dx[0], dx[1]);
            let a = -(2.0 * d1 + d2) / (d1 * (d1 + d2));
            let b = (d1 + d2) / (d1 * d2);
            let c = -d1 / (d2 * (d1 + d2));
            out[0] = a * y[0] + b * y[1] + c * y[2];
            let (d1, d2) = (dx[n - 3], dx[n - 2]);
            let a = d2 / (d1 * (d1 + d2));
            let b = -(d2 + d1) / (d1 * d2);
            let c = (2.0 * d2 + d1) / (d2 * (d1 + d2));
            out[n - 1] = a * y[n - 3] + b * y[n - 2] + c * y[n - 1];
        }
    }
    Ok(out)
}

/// [`gradient`] for a uniform step `dt` seconds (numpy's scalar-spacing formulas).
pub fn gradient_uniform(y: &[f64], dt: f64, edge: EdgeOrder) -> Result<Vec<f64>> {
    check_signal(y, "gradient input")?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::invalid("gradient step", format!("must be > 0 s, found {dt}")));
    }
    let n = y.len();
    let need = if edge == EdgeOrder::First { 2 } else { 3 };
    if n < need {
        return Err(Error::invalid("gradient input", format!("needs at least {need} samples, found {n}")));
    }
    let mut out = vec![0.0; n];
    for i in 1..n - 1 {
        out[i] = (y[i + 1] - y[i - 1]) / (2.0 * dt);
    }
    match edge {
        EdgeOrder::First => {
            out[0] = (y[1] - y[0]) / dt;
            out[n - 1] = (y[n - 1] - y[n - 2]) / dt;
        }
        EdgeOrder::Second => {
            out[0] = -1.5 / dt * y[0] + 2.0 / dt * y[1] - 0.5 / dt * y[2];
            out[n - 1] = 0.5 / dt * y[n - 3] - 2.0 / dt * y[n - 2] + 1.5 / dt * y[n - 1];
        }
    }
    Ok(out)
}

/// The derivative of a uniformly sampled signal by the fourth-order central difference
/// `(y[i−2] − 8 y[i−1] + 8 y[i+1] − y[i+2]) / (12 dt)` inside, the second-order one [`gradient_uniform`] uses one
/// sample from each end, and one-sided first-order differences at the ends. Its error on a sinusoid of angular
/// frequency ω is (ω dt)⁴/30 instead of the central difference's (ω dt)²/6: 0.06 % against 4 % for 2 Hz sampled
/// at 25 Hz, which is what slow motion capture (25–60 Hz) needs before a second derivative.
pub fn derivative_fourth_order(y: &[f64], dt: f64) -> Result<Vec<f64>> {
    let mut out = gradient_uniform(y, dt, EdgeOrder::First)?;
    let n = y.len();
    for i in 2..n.saturating_sub(2) {
        out[i] = (y[i - 2] - 8.0 * y[i - 1] + 8.0 * y[i + 1] - y[i + 2]) / (12.0 * dt);
    }
    Ok(out)
}

/// Report Algorithm 6: subtracts from each column its mean over the stationary window `t0 ≤ t ≤ t1` seconds
/// (inclusive), in place, and returns the offsets. The report's window was 40–110 s of its trial.
///
/// Errors: a window that contains no sample, a time vector of the wrong length or not increasing.
pub fn remove_offset_columns(t: &[f64], x: &mut DMatrix<f64>, t0: f64, t1: f64) -> Result<Vec<f64>> {
    check_columns(x, "remove_offset input")?;
    check_time(t, x.nrows(), "remove_offset")?;
    if !(t0.is_finite() && t1.is_finite() && t0 <= t1) {
        return Err(Error::invalid("remove_offset window", format!("needs finite t0 <= t1, found [{t0}, {t1}] s")));
    }
    let rows: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= t0 && t[i] <= t1).collect();
    if rows.is_empty() {
        return Err(Error::invalid(
            "remove_offset window",
            format!("[{t0}, {t1}] s contains no sample (the signal spans {} to {} s)", t[0], t[t.len() - 1]),
        ));
    }
    let mut offsets = Vec::with_capacity(x.ncols());
    for c in 0..x.ncols() {
        let mean = rows.iter().map(|&i| x[(i, c)]).sum::<f64>() / rows.len() as f64;
        x.column_mut(c).add_scalar_mut(-mean);
        offsets.push(mean);
    }
    Ok(offsets)
}

/// [`remove_offset_columns`] for one channel.
pub fn remove_offset(t: &[f64], x: &mut [f64], t0: f64, t1: f64) -> Result<f64> {
    let mut m = DMatrix::from_column_slice(x.len(), 1, x);
    let offset = remove_offset_columns(t, &mut m, t0, t1)?[0];
    x.copy_from_slice(m.as_slice());
    Ok(offset)
}
