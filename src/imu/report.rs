//! Report mode: the IMU processing of the report's section 4.2.2 as written (Algorithms 4, 5, 6 and 7), with its
//! plain typos fixed. [`report_process`] turns one sensor's raw readings into the inputs of the report's inverse
//! kinematics (Algorithm 2, [`super::ik`] in [`super::ik::IkMode::Report`]): angular velocities and translational
//! velocities of the sensor **in the model's (world) frame**, by a constant change of frame.
//!
//! ## The steps, in the report's order
//! 1. **Algorithm 4, change of frame, gravity removal and scale.** Each gyroscope sample is mapped by the constant
//!    `R_gyro` and each accelerometer sample by `R_acc` ([`ReportFrames`]: model-from-sensor rotations, given as
//!    inputs; the report's two matrices were those of its one sensor, so they are not hard-coded here). The
//!    gravity reading `grav` is the mean accelerometer reading (model frame) over the rest window; it is removed
//!    and the accelerations are scaled by `9.81 / ‖grav‖`. *Fixed:* the report's line 9 scales each axis by
//!    `9.8 / |grav_axis|`, which divides by a near-zero number on every horizontal axis; the scale is meant to
//!    correct the accelerometer's gain, whose measure is the norm of the gravity reading.
//! 2. **Algorithm 5, cutoff choice.** The cutoff is the frequency of the largest FFT peak of the first angular
//!    velocity component ([`crate::signal::spectral_peak`], zero-padded to a power of two, bins below an
//!    exclusion band skipped: the report's "from bin 20"), then a Butterworth low-pass ([`crate::signal::butter`])
//!    applied forward and backward ([`crate::signal::sosfiltfilt`]) to all six channels. As written the cutoff
//!    *is* the dominant motion frequency, so the zero-phase filter halves the motion's amplitude there (−6 dB);
//!    [`Cutoff::Fixed`] is the escape hatch, [`Cutoff::FftPeak`] the report.
//! 3. **Algorithm 6, offset removal.** The mean of every channel over the rest window is subtracted
//!    ([`crate::signal::remove_offset_columns`]; the report's window was 40–110 s of its trial).
//! 4. **Algorithm 7, integration with drift correction.** Accelerations are integrated by the trapezoidal rule
//!    ([`crate::signal::cumulative_trapezoid`]) into velocities, then high-pass filtered
//!    ([`crate::signal::remove_drift`]); the angular velocities likewise into the "angles around the three
//!    directions of the space" that the report compared its IK with (Table 6). *Fixed:* the report's trapezoid
//!    lacks the factor ½, which doubles every integral. The report gives no high-pass cutoff ("created in the
//!    same way as the low-pass filter"); [`ReportOptions::highpass_hz`] is a parameter.
//!
//! The constant change of frame is the report's approximation: the gyroscope measures the sensor's angular
//! velocity in the sensor's *moving* axes, so mapping it by one matrix is right only near the pose where that
//! matrix was measured. The default mode of [`super::ik`] avoids it.

use super::orientation::ImuRecording;
use crate::signal::{self, BandType, Padding};
use crate::{Error, Result};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// Standard gravity used by the report's scale (it wrote 9.8), m/s².
pub const REPORT_GRAVITY: f64 = 9.81;

/// The constant sensor-to-model rotations of Algorithm 4: `model_from_sensor` for the gyroscope and for the
/// accelerometer (they are different chips in the report's sensor). A vector in sensor axes `x_s` is `R x_s` in
/// model axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReportFrames {
    pub gyro: Matrix3<f64>,
    pub acc: Matrix3<f64>,
}

impl ReportFrames {
    /// Both chips share one frame, `model_from_sensor`.
    pub fn same(model_from_sensor: Matrix3<f64>) -> Self {
        ReportFrames { gyro: model_from_sensor, acc: model_from_sensor }
    }

    /// The report's own matrices (Algorithm 4, lines 1–2), for data from its Pocket-IMU.
    pub fn pocket_imu() -> Self {
        let a = Matrix3::new(0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let b = Matrix3::new(-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0);
        ReportFrames { gyro: a * b, acc: Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0) }
    }

    fn validate(&self) -> Result<()> {
        for (what, r) in [("gyro", &self.gyro), ("acc", &self.acc)] {
            if !r.iter().all(|x| x.is_finite()) {
                return Err(Error::invalid(format!("report frames: R_{what}"), "has a non-finite entry"));
            }
            let err = (r.transpose() * r - Matrix3::identity()).abs().max();
            if !(err <= 1e-6) {
                return Err(Error::invalid(
                    format!("report frames: R_{what}"),
                    format!("must be a rotation matrix (RᵀR = I within 1e-6), found a deviation of {err:.3e}"),
                ));
            }
        }
        Ok(())
    }
}

/// How Algorithm 5 picks the low-pass cutoff.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cutoff {
    /// The report: the largest FFT peak of the first angular-velocity component above `exclude_below_hz`.
    FftPeak { exclude_below_hz: f64 },
    /// A given cutoff, Hz.
    Fixed(f64),
    /// No low-pass filter.
    None,
}

/// Settings of [`report_process`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReportOptions {
    /// The rest window `[t0, t1]` (s, inclusive) where the sensor does not move: gravity reading (Algorithm 4)
    /// and offsets (Algorithm 6). `None`: the first second of the recording.
    pub rest_window: Option<(f64, f64)>,
    /// Algorithm 5's cutoff. Default: the FFT peak above 0.1 Hz.
    pub cutoff: Cutoff,
    /// Butterworth order of the low-pass (the report does not say; default 2, applied twice by filtfilt).
    pub lowpass_order: usize,
    /// High-pass cutoff of the drift correction after integration (Algorithm 7), Hz; `None` for none.
    /// Default 0.1 Hz.
    pub highpass_hz: Option<f64>,
    /// Butterworth order of the high-pass. Default 2.
    pub highpass_order: usize,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            rest_window: None,
            cutoff: Cutoff::FftPeak { exclude_below_hz: 0.1 },
            lowpass_order: 2,
            highpass_hz: Some(0.1),
            highpass_order: 2,
        }
    }
}

/// What [`report_process`] returns: one entry per sample, model (world) axes.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportSignals {
    /// Sample times, s.
    pub time: Vec<f64>,
    /// Angular velocity (α̇, β̇, γ̇), rad/s: changed frame, low-passed, offset removed.
    pub angular_velocity: Vec<[f64; 3]>,
    /// Translational acceleration (ẍ, ÿ, z̈), m/s²: changed frame, gravity removed, scaled, low-passed, offset
    /// removed.
    pub acceleration: Vec<[f64; 3]>,
    /// Translational velocity (ẋ, ẏ, ż), m/s: the integral of `acceleration`, high-passed.
    pub velocity: Vec<[f64; 3]>,
    /// Angles (α, β, γ), rad: the integral of `angular_velocity`, high-passed (what the report compared with).
    pub angles: Vec<[f64; 3]>,
    /// The low-pass cutoff used, Hz (`None` without a low-pass).
    pub cutoff_hz: Option<f64>,
    /// The gravity reading removed, model axes, m/s² (before scaling).
    pub gravity_reading: [f64; 3],
    /// The accelerometer scale applied, 9.81 / ‖gravity_reading‖.
    pub scale: f64,
}

/// The report's processing of one sensor (module docs): Algorithms 4, 5, 6 and 7.
///
/// Errors: an invalid recording ([`ImuRecording::sample_period`]), frames that are not rotations, a rest window
/// without samples or with a zero gravity reading, a cutoff outside (0, fs/2), a recording shorter than the
/// filters' padding.
pub fn report_process(imu: &ImuRecording, frames: &ReportFrames, options: &ReportOptions) -> Result<ReportSignals> {
    let dt = imu.sample_period()?;
    frames.validate()?;
    let fs = 1.0 / dt;
    let n = imu.len();
    let t = &imu.time;
    let (t0, t1) = options.rest_window.unwrap_or((t[0], t[0] + 1.0));
    // Algorithm 4: change of frame.
    let mut x = DMatrix::zeros(n, 6);
    for i in 0..n {
        let w = frames.gyro * Vector3::from(imu.gyro[i]);
        let a = frames.acc * Vector3::from(imu.acc[i]);
        for c in 0..3 {
            x[(i, c)] = w[c];
            x[(i, 3 + c)] = a[c];
        }
    }
    let rest: Vec<usize> = (0..n).filter(|&i| t[i] >= t0 && t[i] <= t1).collect();
    if rest.is_empty() {
        return Err(Error::invalid(
            "report mode: rest window",
            format!("[{t0}, {t1}] s contains no sample (the recording spans {} to {} s)", t[0], t[n - 1]),
        ));
    }
    let mut grav = [0.0; 3];
    for c in 0..3 {
        grav[c] = rest.iter().map(|&i| x[(i, 3 + c)]).sum::<f64>() / rest.len() as f64;
    }
    let gnorm = Vector3::from(grav).norm();
    if !(gnorm > 1e-3) {
        return Err(Error::invalid(
            "report mode: gravity reading",
            format!(
                "the mean accelerometer reading over the rest window [{t0}, {t1}] s is {gnorm} m/s²; the sensor must \
                 read gravity at rest"
            ),
        ));
    }
    let scale = REPORT_GRAVITY / gnorm;
    for i in 0..n {
        for c in 0..3 {
            x[(i, 3 + c)] = scale * (x[(i, 3 + c)] - grav[c]);
        }
    }
    // Algorithm 5: cutoff by FFT peak, Butterworth low-pass, filtfilt.
    let cutoff_hz = match options.cutoff {
        Cutoff::FftPeak { exclude_below_hz } => {
            Some(signal::spectral_peak(x.column(0).as_slice(), fs, exclude_below_hz)?.frequency_hz)
        }
        Cutoff::Fixed(f) => Some(f),
        Cutoff::None => None,
    };
    if let Some(fc) = cutoff_hz {
        let sos = signal::butter(options.lowpass_order, BandType::Lowpass(fc), fs)?;
        x = signal::filtfilt_columns(&sos, &x, Padding::Scipy)?;
    }
    // Algorithm 6: offsets over the rest window.
    signal::remove_offset_columns(t, &mut x, t0, t1)?;
    // Algorithm 7: trapezoidal integration (with its ½) and high-pass drift correction.
    let mut integral = DMatrix::zeros(n, 6);
    for c in 0..6 {
        let mut y = signal::cumulative_trapezoid(t, x.column(c).as_slice())?;
        if let Some(fh) = options.highpass_hz {
            y = signal::remove_drift(&y, fs, fh, options.highpass_order)?;
        }
        integral.column_mut(c).copy_from_slice(&y);
    }
    let rows = |m: &DMatrix<f64>, first: usize| -> Vec<[f64; 3]> {
        (0..n).map(|i| [m[(i, first)], m[(i, first + 1)], m[(i, first + 2)]]).collect()
    };
    Ok(ReportSignals {
        time: t.clone(),
        angular_velocity: rows(&x, 0),
        acceleration: rows(&x, 3),
        velocity: rows(&integral, 3),
        angles: rows(&integral, 0),
        cutoff_hz,
        gravity_reading: grav,
        scale,
    })
}
