//! Orientation of a body-worn IMU from its gyroscope and accelerometer (and magnetometer): one entry point,
//! [`estimate_orientation`], over the filters of [`super::vqf`], [`super::madgwick`] and [`super::mahony`], and the
//! error metrics of the BROAD benchmark ([`orientation_rmse`]) to evaluate them against a reference.
//!
//! ## Conventions
//! - Input: an [`ImuRecording`], sensor frame; times s (uniform rate), gyroscope rad/s, accelerometer m/s²
//!   (specific force: +9.81 m/s² along *up* at rest), magnetometer optional, any unit (µT typical).
//! - Output: one unit quaternion (w, x, y, z) per sample mapping **sensor coordinates to earth coordinates**
//!   (earth-from-sensor, as `world_from_body` everywhere in dynid). The earth frame is z-up. With a magnetometer
//!   it is **ENU** (x magnetic east, y magnetic north, z up) for every method. Without one (or with
//!   [`OrientationOptions::use_magnetometer`] false) the heading is not observable and the earth frame's heading
//!   is arbitrary: for VQF that of the sensor's first sample (its gyroscope integration starts at the identity),
//!   for Madgwick and Mahony that of their initial orientation.
//! - Timing: entry k is the estimate after sample k has been processed, the gyroscope's reading k being
//!   integrated over one sample period (as in the filters' reference implementations, which the BROAD benchmark
//!   compares sample by sample with its reference).
//!
//! ## For the command line
//! `dynid imu orientation --imu imu.csv [--method vqf|vqf-realtime|madgwick|mahony] --out quat.csv` is:
//! ```no_run
//! use dynid::imu::csv::{read_imu_csv, write_orientation_csv};
//! use dynid::imu::orientation::{OrientationMethod, OrientationOptions, estimate_orientation};
//! use std::path::Path;
//!
//! let rec = read_imu_csv(Path::new("imu.csv"))?;
//! let method: OrientationMethod = "vqf".parse()?; // errors list the names
//! let q = estimate_orientation(&rec, method, &OrientationOptions::default())?;
//! write_orientation_csv(Path::new("quat.csv"), &rec.time, &q)?;
//! # Ok::<(), dynid::Error>(())
//! ```
//!
//! ```
//! use dynid::imu::orientation::{ImuRecording, OrientationMethod, OrientationOptions, estimate_orientation};
//!
//! // A sensor turning at 0.5 rad/s about its z axis, upright, 100 Hz for 2 s.
//! let n = 200;
//! let rec = ImuRecording {
//!     time: (0..n).map(|i| i as f64 * 0.01).collect(),
//!     gyro: vec![[0.0, 0.0, 0.5]; n],
//!     acc: vec![[0.0, 0.0, 9.81]; n],
//!     mag: None,
//! };
//! for method in OrientationMethod::ALL {
//!     let q = estimate_orientation(&rec, method, &OrientationOptions::default()).unwrap();
//!     // After 200 samples of 0.01 s: 1 rad about the vertical, q = (cos ½, 0, 0, sin ½).
//!     let expected = [0.5f64.cos(), 0.0, 0.0, 0.5f64.sin()];
//!     let dot: f64 = (0..4).map(|i| q[n - 1][i] * expected[i]).sum();
//!     assert!(dot.abs() > 1.0 - 1e-9, "{method}");
//! }
//! ```

use super::madgwick::{Madgwick, MadgwickParams};
use super::mahony::{Mahony, MahonyParams};
use super::quat;
use super::vqf::{VqfParams, offline_vqf, vqf_batch};
use crate::{Error, Result};
use std::fmt;
use std::str::FromStr;

/// Largest accepted relative deviation of a sample step from the mean step. The filters integrate with one fixed
/// period, so a step off by ε rotates the estimate by ε of that step's rotation: 1e-3 keeps that far below sensor
/// noise and accepts times printed with 6 decimals up to 1 kHz (rounding 5e-7 s against a 1e-3 s step), as IMU
/// logs often are, where the trajectory files' 1e-6 ([`crate::io::csv::UNIFORM_RATE_TOLERANCE`]) would not.
pub const SAMPLE_STEP_TOLERANCE: f64 = 1e-3;

/// An IMU recording: one entry per sample in every vector, sensor frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImuRecording {
    /// Sample times, s, strictly increasing at a uniform rate (within [`SAMPLE_STEP_TOLERANCE`]).
    pub time: Vec<f64>,
    /// Gyroscope, rad/s.
    pub gyro: Vec<[f64; 3]>,
    /// Accelerometer (specific force), m/s².
    pub acc: Vec<[f64; 3]>,
    /// Magnetometer, any unit (µT typical), if the sensor has one.
    pub mag: Option<Vec<[f64; 3]>>,
}

impl ImuRecording {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Checks the shapes (one entry per time in every vector, at least 2 samples) and that every value is
    /// finite and the times strictly increasing; returns the sample period (s), which must be uniform within
    /// [`SAMPLE_STEP_TOLERANCE`]. Errors name the vector and the sample.
    pub fn sample_period(&self) -> Result<f64> {
        let n = self.time.len();
        if n < 2 {
            return Err(Error::invalid(
                "IMU recording",
                format!("has {n} sample(s); orientation estimation needs at least 2 to know the sample rate"),
            ));
        }
        let mut vectors = vec![("gyro", &self.gyro), ("acc", &self.acc)];
        if let Some(m) = &self.mag {
            vectors.push(("mag", m));
        }
        for (what, v) in &vectors {
            if v.len() != n {
                return Err(Error::shape(format!("IMU recording: {what} samples (one per time)"), n, v.len()));
            }
            if let Some(i) = v.iter().position(|x| !x.iter().all(|c| c.is_finite())) {
                return Err(Error::invalid(
                    format!("IMU recording: {what} sample {i}"),
                    format!("{:?} is not finite", v[i]),
                ));
            }
        }
        if let Some(i) = self.time.iter().position(|t| !t.is_finite()) {
            return Err(Error::invalid(format!("IMU recording: time of sample {i}"), "is not finite"));
        }
        if let Some(i) = self.time.windows(2).position(|w| !(w[1] > w[0])) {
            return Err(Error::invalid(
                format!("IMU recording: time of sample {}", i + 1),
                format!("{} s does not increase (sample {i} has {} s)", self.time[i + 1], self.time[i]),
            ));
        }
        let step = (self.time[n - 1] - self.time[0]) / (n - 1) as f64;
        for i in 1..n {
            let d = self.time[i] - self.time[i - 1];
            let deviation = (d - step).abs() / step;
            if !(deviation <= SAMPLE_STEP_TOLERANCE) {
                return Err(Error::invalid(
                    "IMU recording",
                    format!(
                        "the sample rate is not uniform: the step from sample {} to {i} is {d} s against a mean step \
                         of {step} s (relative deviation {deviation:.3e}, at most {SAMPLE_STEP_TOLERANCE:e} allowed)",
                        i - 1
                    ),
                ));
            }
        }
        Ok(step)
    }
}

/// The orientation filters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum OrientationMethod {
    /// The offline (acausal, forward–backward) VQF over the whole recording: the most accurate, the default.
    /// Name `vqf`.
    #[default]
    VqfOffline,
    /// The real-time (causal) VQF, as it would run on the sensor. Name `vqf-realtime`.
    Vqf,
    /// Madgwick's gradient-descent filter. Name `madgwick`.
    Madgwick,
    /// Mahony's complementary filter. Name `mahony`.
    Mahony,
}

impl OrientationMethod {
    /// Every method, in the order of [`OrientationMethod::NAMES`].
    pub const ALL: [OrientationMethod; 4] =
        [OrientationMethod::VqfOffline, OrientationMethod::Vqf, OrientationMethod::Madgwick, OrientationMethod::Mahony];
    /// The names that [`FromStr`] accepts and [`fmt::Display`] writes.
    pub const NAMES: [&'static str; 4] = ["vqf", "vqf-realtime", "madgwick", "mahony"];

    /// The method's name (as parsed).
    pub fn name(self) -> &'static str {
        match self {
            OrientationMethod::VqfOffline => "vqf",
            OrientationMethod::Vqf => "vqf-realtime",
            OrientationMethod::Madgwick => "madgwick",
            OrientationMethod::Mahony => "mahony",
        }
    }
}

impl fmt::Display for OrientationMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for OrientationMethod {
    type Err = Error;

    /// One of [`OrientationMethod::NAMES`] (ASCII case ignored).
    fn from_str(s: &str) -> Result<Self> {
        OrientationMethod::ALL.into_iter().find(|m| m.name().eq_ignore_ascii_case(s.trim())).ok_or_else(|| {
            Error::invalid(
                "orientation method",
                format!("unknown method {s:?}; expected one of {}", OrientationMethod::NAMES.join(", ")),
            )
        })
    }
}

/// The settings of [`estimate_orientation`]; `Default` gives each filter's reference defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientationOptions {
    /// Use the magnetometer when the recording has one (9D, ENU heading). Default true.
    pub use_magnetometer: bool,
    /// Parameters of both VQF variants.
    pub vqf: VqfParams,
    /// Parameters of Madgwick's filter.
    pub madgwick: MadgwickParams,
    /// Parameters of Mahony's filter.
    pub mahony: MahonyParams,
    /// Initial orientation of Madgwick's and Mahony's filters (sensor-to-ENU, (w, x, y, z)). Default `None`: the
    /// orientation of the first sample from its accelerometer and, in 9D, magnetometer ([`initial_orientation`]).
    /// VQF needs none.
    pub initial_orientation: Option<[f64; 4]>,
}

impl Default for OrientationOptions {
    fn default() -> Self {
        OrientationOptions {
            use_magnetometer: true,
            vqf: VqfParams::default(),
            madgwick: MadgwickParams::default(),
            mahony: MahonyParams::default(),
            initial_orientation: None,
        }
    }
}

/// Estimates the orientation of the sensor at every sample of `rec`.
///
/// Returns `rec.len()` unit quaternions (w, x, y, z), sensor-to-earth; earth frame ENU with a magnetometer, z-up
/// of arbitrary heading without (module docs). Errors ([`Error::Shape`], [`Error::InvalidInput`]): vectors
/// whose lengths differ from `time`'s, fewer than 2 samples, a value that is not finite, times that do not
/// increase or a non-uniform rate ([`ImuRecording::sample_period`]), invalid parameters, an initial orientation
/// that is not finite or of zero norm.
pub fn estimate_orientation(
    rec: &ImuRecording,
    method: OrientationMethod,
    options: &OrientationOptions,
) -> Result<Vec<[f64; 4]>> {
    let ts = rec.sample_period()?;
    let mag = if options.use_magnetometer { rec.mag.as_deref() } else { None };
    let n = rec.len();
    match method {
        OrientationMethod::VqfOffline | OrientationMethod::Vqf => {
            let out = if method == OrientationMethod::Vqf {
                vqf_batch(&rec.gyro, &rec.acc, mag, ts, &options.vqf)?
            } else {
                offline_vqf(&rec.gyro, &rec.acc, mag, ts, &options.vqf)?
            };
            Ok(out.quat_9d.unwrap_or(out.quat_6d))
        }
        OrientationMethod::Madgwick | OrientationMethod::Mahony => {
            let initial = match options.initial_orientation {
                Some(q) => q,
                None => initial_orientation(&rec.acc[0], mag.map(|m| &m[0])),
            };
            let mut out = Vec::with_capacity(n);
            if method == OrientationMethod::Madgwick {
                let mut f = Madgwick::new(options.madgwick, ts, initial)?;
                for i in 0..n {
                    f.update(&rec.gyro[i], &rec.acc[i], mag.map(|m| &m[i]));
                    out.push(f.quaternion());
                }
            } else {
                let mut f = Mahony::new(options.mahony, ts, initial)?;
                for i in 0..n {
                    f.update(&rec.gyro[i], &rec.acc[i], mag.map(|m| &m[i]));
                    out.push(f.quaternion());
                }
            }
            Ok(out)
        }
    }
}

/// The orientation (sensor-to-ENU, (w, x, y, z), w ≥ 0) of a sensor at rest reading `acc` (m/s², sensor frame)
/// and `mag`: z (up) along the accelerometer, x (east) along mag × acc, y (north) completing the frame. Without
/// a magnetometer (or when it is parallel to the accelerometer) the heading is the smallest rotation that makes
/// the accelerometer vertical. An all-zero accelerometer gives the identity.
pub fn initial_orientation(acc: &[f64; 3], mag: Option<&[f64; 3]>) -> [f64; 4] {
    let n = quat::norm3(acc);
    if !(n > 0.0) {
        return quat::IDENTITY;
    }
    let up = acc.map(|a| a / n);
    if let Some(m) = mag {
        let east = quat::cross(m, &up);
        let ne = quat::norm3(&east);
        if ne > 1e-9 * quat::norm3(m) {
            let east = east.map(|e| e / ne);
            let north = quat::cross(&up, &east);
            // Rows: the earth axes in sensor coordinates, so R maps sensor to earth coordinates.
            let r = [east[0], east[1], east[2], north[0], north[1], north[2], up[0], up[1], up[2]];
            return quat::from_matrix(&r);
        }
    }
    let w = ((up[2] + 1.0) / 2.0).sqrt();
    if w > 1e-6 { [w, 0.5 * up[1] / w, -0.5 * up[0] / w, 0.0] } else { [0.0, 1.0, 0.0, 0.0] }
}

/// Validates and normalises a quaternion given by a caller.
pub(crate) fn check_unit_quaternion(q: &[f64; 4], what: &str) -> Result<[f64; 4]> {
    let n = quat::norm4(q);
    if !(n > 1e-12 && n.is_finite()) {
        return Err(Error::invalid(what, format!("{q:?} is not a finite quaternion of non-zero norm")));
    }
    Ok(q.map(|x| x / n))
}

/// Root-mean-square orientation errors, degrees, over the samples evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientationRmse {
    /// The total error: the angle of the error rotation.
    pub total_deg: f64,
    /// The heading error: the angle of the error rotation's vertical (earth z) part.
    pub heading_deg: f64,
    /// The inclination error: the angle of its horizontal part.
    pub inclination_deg: f64,
    /// Number of samples evaluated (masked in and with a finite reference).
    pub samples: usize,
}

/// The error metrics of the BROAD benchmark (Laidig, Caruso, Cereatti, Seel, "BROAD—A Benchmark for Robust
/// Inertial Orientation Estimation", Data 6(7), 2021), as its `broad_utils.calculateRMSE` computes them.
///
/// The error quaternion in the earth frame is e = q_est ⊗ q_ref⁻¹ (both normalised; sensor-to-earth, (w, x, y,
/// z), the same earth frame: ENU for 9D estimates; no heading alignment is made, so a 6D estimate must first be
/// brought into the reference's heading by the caller). Total error 2·acos|e_w|, heading error
/// 2·atan|e_z / e_w|, inclination error 2·acos √(e_w² + e_z²). Samples where `mask` is false, or where the
/// reference is not finite (optical gaps), are left out, as the benchmark does with its `movement` mask and
/// `nanmean`.
///
/// Errors: lengths that differ, a non-finite estimate, or no sample left to evaluate.
pub fn orientation_rmse(
    estimate: &[[f64; 4]],
    reference: &[[f64; 4]],
    mask: Option<&[bool]>,
) -> Result<OrientationRmse> {
    let n = estimate.len();
    if reference.len() != n {
        return Err(Error::shape("orientation_rmse: reference quaternions (one per estimate)", n, reference.len()));
    }
    if let Some(m) = mask
        && m.len() != n
    {
        return Err(Error::shape("orientation_rmse: mask (one per estimate)", n, m.len()));
    }
    let (mut total, mut heading, mut incl, mut count) = (0.0, 0.0, 0.0, 0usize);
    for i in 0..n {
        if mask.is_some_and(|m| !m[i]) {
            continue;
        }
        let r = &reference[i];
        if !r.iter().all(|x| x.is_finite()) {
            continue;
        }
        let q = check_unit_quaternion(&estimate[i], &format!("orientation_rmse: estimate {i}"))?;
        let r = check_unit_quaternion(r, &format!("orientation_rmse: reference {i}"))?;
        let e = quat::normalized4(&quat::mul(&q, &quat::conj(&r)));
        let t = 2.0 * e[0].abs().clamp(0.0, 1.0).acos();
        let h = 2.0 * (e[3] / e[0]).abs().atan();
        let c = 2.0 * (e[0] * e[0] + e[3] * e[3]).sqrt().clamp(0.0, 1.0).acos();
        total += t * t;
        heading += h * h;
        incl += c * c;
        count += 1;
    }
    if count == 0 {
        return Err(Error::invalid("orientation_rmse", "no sample to evaluate (all masked out or without reference)"));
    }
    let rms = |s: f64| (s / count as f64).sqrt().to_degrees();
    Ok(OrientationRmse { total_deg: rms(total), heading_deg: rms(heading), inclination_deg: rms(incl), samples: count })
}
