//! Body-worn IMUs as a real sensor measures them: a gyroscope and an accelerometer strapped, slightly
//! misaligned and a few centimetres off, to a frame of the model (report 4.2.1: a "Pocket-IMU" at 60 Hz on the
//! wrist or the palm; later on the feet and the waist), with biases, scale errors, cross-axis sensitivity, white
//! noise and bias random walks, and the ground truth of all of them; optionally the package's magnetometer in
//! the earth's field ("Magnetometer" below).
//!
//! ## Sensor frame
//! An [`ImuPlacement`] names a model frame (a body frame or a site) and gives the sensor frame in it:
//! `frame_from_sensor = (offset, frame_from_sensor rotation)`, so
//! `world_from_sensor = world_from_frame · frame_from_sensor`. The rotation is the sensor's misalignment with
//! respect to the frame it is strapped to (its axes would be the frame's axes if it were perfectly aligned); the
//! offset (m) is the sensor origin in the frame's coordinates. Quaternions map sensor coordinates to frame (or
//! world) coordinates and are written (w, x, y, z), as everywhere in dynid.
//!
//! ## What is measured (ideal sensor)
//! With R = world_from_sensor rotation, ω and ω̇ the body's angular velocity and acceleration in world axes,
//! a_o the classical acceleration of the body origin and r the vector from the body origin to the sensor origin
//! (world axes), all from [`crate::dynamics::body_motion`]:
//! - gyroscope: ω_s = Rᵀ ω, the angular velocity of the sensor in the **sensor frame**, rad/s;
//! - accelerometer: the **specific force** f_s = Rᵀ (a_p − g), m/s², where a_p = a_o + ω̇ × r + ω × (ω × r) is
//!   the classical acceleration of the sensor origin and g the gravity vector (world; (0, 0, −9.81) in dynid).
//!   A sensor at rest therefore reads +9.81 m/s² along the *up* direction expressed in its frame,
//!   Rᵀ (0, 0, 9.81); a sensor in free fall reads zero.
//!
//! ## Error model
//! Per axis, for the gyroscope (rad/s) and the accelerometer (m/s²) alike:
//!
//! `y_k = G · x_k + b_k + σ · n_k`, with `b_k = b₀ + w_k`, `w_0 = 0`, `w_k = w_{k−1} + σ_w √(t_k − t_{k−1}) · m_k`
//!
//! where x_k is the ideal reading, n_k and m_k independent standard normal draws, and, drawn once per sensor
//! ([`ImuErrors::draw`], kept in [`SensorErrors`]):
//! - `b₀`: the constant (turn-on) bias, each axis N(0, `*_bias`²);
//! - `G = I + diag(s) + C`: the gain matrix, with the scale errors s (each axis N(0, `*_scale`²), dimensionless,
//!   0.01 = 1 %) and the cross-axis sensitivity C (the six off-diagonal entries, each N(0, `*_cross_axis`²),
//!   dimensionless; for small values, the non-orthogonality of the sensing axes in rad).
//!
//! The white noise is specified by its **noise density** (rad/s/√Hz, m/s²/√Hz), not by a per-sample standard
//! deviation, so that one [`ImuErrors`] fits every output rate: the standard deviation of one sample at the
//! sample interval Δt is σ = density / √Δt = density · √fs ([`white_noise_std`]; the discrete-time convention of
//! Allan-variance and Kalibr IMU noise parameters). At 60 Hz a density of 1.75e-4 rad/s/√Hz gives
//! 1.35e-3 rad/s per sample. The bias random walk σ_w is in rad/s/√s and m/s²/√s (the bias's standard deviation
//! grows as σ_w √t).
//!
//! ## Magnetometer
//! [`simulate_magnetometer`] adds, beside an [`ImuRecording`], the readings of a magnetometer in the same package
//! (same sensor frame and samples): ideal reading `m_s = Rᵀ m`, µT, where m is the earth's field in the model
//! world, constant (no disturbances near ferromagnetic objects are modelled). [`default_earth_field`] is a
//! mid-latitude field, 49 µT dipping 64° below the horizontal (the World Magnetic Model's values for central
//! Europe), magnetic north along the model world's x axis; [`earth_field`] builds any other. Its errors
//! ([`MagnetometerErrors`], µT) follow the error model above, the bias being the hard-iron offset and the gain
//! matrix the soft iron; [`MagnetometerErrors::consumer`] is a calibrated consumer chip. [`imu_csv_with_mag`]
//! writes the `mx, my, mz` columns that [`crate::imu::csv`] reads, and
//! [`crate::imu::orientation::ImuRecording::from_sim_with_mag`] carries them to the orientation filters (9D,
//! earth frame ENU).
//!
//! ## Random streams
//! [`simulate_imu`] takes one `u64` from the caller's [`SimRng`] (so two sensors simulated with the same
//! generator get independent errors) and derives from it independent streams for the per-sensor draws, the
//! gyroscope noise, the accelerometer noise and the two bias walks: switching one error off does not change the
//! others' draws. [`simulate_magnetometer`] takes one more `u64` and derives its own streams (constants, noise,
//! walk) likewise: called after [`simulate_imu`] on the same generator it leaves the gyroscope's and
//! accelerometer's readings of every seed as they were without it. The same seed gives the same recording, bit
//! for bit, on every machine.
//!
//! ```
//! use dynid::dynamics::GRAVITY;
//! use dynid::model::{Trajectory, builtin};
//! use dynid::sim::SimRng;
//! use dynid::sim::imu::{ImuErrors, ImuPlacement, simulate_imu};
//! use nalgebra::{UnitQuaternion, Vector3};
//!
//! // builtin:arm3 held still at q = 0 for 0.1 s at 60 Hz.
//! let m = builtin("arm3").unwrap();
//! let mut traj = Trajectory::new(&m);
//! let (q, zero) = (vec![0.0; m.nq()], vec![0.0; m.nv()]);
//! for k in 0..6 {
//!     traj.push(k as f64 / 60.0, &q, &zero, &zero).unwrap();
//! }
//! // A sensor at arm_end, tilted 10° about its frame's x axis, 2 cm off.
//! let placement = ImuPlacement {
//!     name: "arm".into(),
//!     frame: "arm_end".into(),
//!     frame_from_sensor: UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 10f64.to_radians()),
//!     offset: Vector3::new(0.0, 0.02, 0.0),
//! };
//! let rec = simulate_imu(&m, &traj, &placement, &ImuErrors::none(), &GRAVITY, &mut SimRng::new(1)).unwrap();
//! // At rest: no rotation, and +9.81 m/s² along world up expressed in the sensor frame.
//! let world_from_sensor = rec.truth.orientation[0];
//! let up = world_from_sensor.inverse() * Vector3::new(0.0, 0.0, 9.81);
//! assert_eq!(rec.gyro[0], [0.0; 3]);
//! assert!((Vector3::from(rec.acc[0]) - up).norm() < 1e-12);
//! // The CSV file: time then gyroscope (rad/s) and accelerometer (m/s²), sensor frame.
//! let csv = dynid::sim::imu::imu_csv(&rec).unwrap();
//! assert!(csv.starts_with("time,gx,gy,gz,ax,ay,az\n"));
//! ```

use super::SimRng;
use crate::dynamics::regressor::sample_error;
use crate::dynamics::{DynamicsWorkspace, body_motion};
use crate::io::csv::UNIFORM_RATE_TOLERANCE;
use crate::model::{Model, Trajectory, Workspace, forward_kinematics, frame_pose};
use crate::{Error, Result};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use serde_json::json;
use std::fmt::Write;
use std::path::Path;

/// Columns of an IMU CSV file ([`imu_csv`]): time (s), gyroscope (rad/s) and accelerometer (m/s²), sensor frame.
pub const IMU_CSV_COLUMNS: [&str; 7] = ["time", "gx", "gy", "gz", "ax", "ay", "az"];

/// Columns of an IMU ground-truth CSV file ([`imu_truth_csv`]): time (s); world_from_sensor quaternion
/// (w, x, y, z); sensor origin in the world (m); ideal gyroscope (rad/s) and accelerometer (m/s²) readings and the
/// biases at each sample (constant part plus walk), sensor frame.
pub const IMU_TRUTH_COLUMNS: [&str; 20] = [
    "time", "qw", "qx", "qy", "qz", "px", "py", "pz", "gx_true", "gy_true", "gz_true", "ax_true", "ay_true", "az_true",
    "bgx", "bgy", "bgz", "bax", "bay", "baz",
];

/// The magnetometer's columns of an IMU CSV file ([`imu_csv_with_mag`]), after [`IMU_CSV_COLUMNS`]: µT, sensor
/// frame.
pub const MAG_CSV_COLUMNS: [&str; 3] = ["mx", "my", "mz"];

/// The magnetometer's columns of a ground-truth file ([`imu_truth_csv_with_mag`]), after [`IMU_TRUTH_COLUMNS`]:
/// the ideal readings and the offsets at each sample (constant part plus walk), µT, sensor frame.
pub const MAG_TRUTH_COLUMNS: [&str; 6] = ["mx_true", "my_true", "mz_true", "bmx", "bmy", "bmz"];

/// Where an IMU is strapped: a frame of the model and the sensor frame in it (module docs, "Sensor frame").
#[derive(Clone, Debug, PartialEq)]
pub struct ImuPlacement {
    /// The sensor's name (the recording's and the files' name).
    pub name: String,
    /// A frame of the model: a body frame or a site.
    pub frame: String,
    /// The sensor's misalignment with respect to `frame`: maps sensor coordinates to frame coordinates.
    pub frame_from_sensor: UnitQuaternion<f64>,
    /// The sensor origin in `frame`'s coordinates, m.
    pub offset: Vector3<f64>,
}

impl ImuPlacement {
    /// A sensor aligned with `frame`, at its origin.
    pub fn aligned(name: impl Into<String>, frame: impl Into<String>) -> Self {
        ImuPlacement {
            name: name.into(),
            frame: frame.into(),
            frame_from_sensor: UnitQuaternion::identity(),
            offset: Vector3::zeros(),
        }
    }

    /// The sensor frame in the placement frame, as a pose (`frame_from_sensor`: offset and rotation).
    pub fn frame_from_sensor_pose(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.offset), self.frame_from_sensor)
    }

    /// `world_from_sensor`, after [`forward_kinematics`] on `ws`.
    pub fn world_from_sensor(&self, model: &Model, ws: &Workspace) -> Result<Isometry3<f64>> {
        Ok(frame_pose(model, ws, model.frame_id(&self.frame)?)? * self.frame_from_sensor_pose())
    }

    /// Checks that the offset and the quaternion are finite and the quaternion of unit norm (to 1e-9).
    pub fn validate(&self) -> Result<()> {
        let what = || format!("IMU placement {:?}", self.name);
        if !self.offset.iter().all(|x| x.is_finite()) {
            return Err(Error::invalid(what(), format!("offset {:?} m is not finite", self.offset.as_slice())));
        }
        let norm = self.frame_from_sensor.coords.norm();
        if !((norm - 1.0).abs() <= 1e-9) {
            return Err(Error::invalid(
                what(),
                format!("frame_from_sensor quaternion must have unit norm, found norm {norm}"),
            ));
        }
        Ok(())
    }
}

/// The statistics of an IMU's errors (module docs, "Error model"); every field is ≥ 0, 0 turns the error off.
/// The constant parts (biases, scales, cross-axis) are standard deviations of per-sensor draws
/// ([`ImuErrors::draw`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuErrors {
    /// Gyroscope white-noise density, rad/s/√Hz (per-sample std: [`white_noise_std`]).
    pub gyro_noise_density: f64,
    /// Standard deviation of the gyroscope's constant bias, each axis, rad/s.
    pub gyro_bias: f64,
    /// Gyroscope bias random walk, rad/s/√s.
    pub gyro_bias_walk: f64,
    /// Standard deviation of the gyroscope's scale error, each axis, dimensionless (0.01 = 1 %).
    pub gyro_scale: f64,
    /// Standard deviation of each off-diagonal entry of the gyroscope's gain matrix, dimensionless.
    pub gyro_cross_axis: f64,
    /// Accelerometer white-noise density, m/s²/√Hz.
    pub acc_noise_density: f64,
    /// Standard deviation of the accelerometer's constant bias, each axis, m/s².
    pub acc_bias: f64,
    /// Accelerometer bias random walk, m/s²/√s.
    pub acc_bias_walk: f64,
    /// Standard deviation of the accelerometer's scale error, each axis, dimensionless.
    pub acc_scale: f64,
    /// Standard deviation of each off-diagonal entry of the accelerometer's gain matrix, dimensionless.
    pub acc_cross_axis: f64,
}

impl ImuErrors {
    /// An ideal sensor.
    pub fn none() -> Self {
        ImuErrors {
            gyro_noise_density: 0.0,
            gyro_bias: 0.0,
            gyro_bias_walk: 0.0,
            gyro_scale: 0.0,
            gyro_cross_axis: 0.0,
            acc_noise_density: 0.0,
            acc_bias: 0.0,
            acc_bias_walk: 0.0,
            acc_scale: 0.0,
            acc_cross_axis: 0.0,
        }
    }

    /// A consumer MEMS IMU of the InvenSense MPU-6050 / MPU-9250 and Bosch BMI160 class, after the usual at-rest
    /// bias calibration (raw turn-on offsets are far larger).
    ///
    /// | error | value | per sample at 60 Hz | datasheet class (typical values) |
    /// |---|---|---|---|
    /// | gyro noise density | 1.75e-4 rad/s/√Hz (0.01 °/s/√Hz) | 1.35e-3 rad/s | MPU-6050 0.005, BMI160 0.007, MPU-9250 0.01 °/s/√Hz |
    /// | gyro bias | 0.01 rad/s (0.57 °/s) | | residual after calibration; raw zero-rate offsets ±3 °/s (BMI160) to ±20 °/s (MPU-6050) |
    /// | gyro bias walk | 1e-4 rad/s/√s | | about 0.05 °/s of drift over a minute |
    /// | gyro scale | 1 % | | sensitivity tolerance ±1 % (BMI160) to ±3 % (MPU-6050) |
    /// | gyro cross-axis | 1 % | | cross-axis sensitivity ±1–2 % |
    /// | acc noise density | 3.9e-3 m/s²/√Hz (400 µg/√Hz) | 0.030 m/s² | MPU-6050 400, MPU-9250 300, BMI160 180 µg/√Hz |
    /// | acc bias | 0.08 m/s² (8 mg) | | residual after calibration; raw zero-g offsets ±40 mg (BMI160) to ±80 mg (MPU-6050) |
    /// | acc bias walk | 1e-3 m/s²/√s | | about 0.008 m/s² (0.8 mg) of drift over a minute |
    /// | acc scale | 1 % | | sensitivity tolerance ±1–3 % |
    /// | acc cross-axis | 1 % | | cross-axis sensitivity ±1–2 % |
    ///
    /// Not modelled: strap vibration and soft-tissue motion, which make a body-worn sensor noisier than its chip.
    /// For a pessimistic sensor raise the densities, e.g. 0.005 rad/s per sample at 60 Hz is a density of
    /// [`white_noise_density`]`(0.005, 1.0 / 60.0)` = 6.5e-4 rad/s/√Hz.
    pub fn consumer() -> Self {
        ImuErrors {
            gyro_noise_density: 0.01_f64.to_radians(),
            gyro_bias: 0.01,
            gyro_bias_walk: 1e-4,
            gyro_scale: 0.01,
            gyro_cross_axis: 0.01,
            acc_noise_density: 400e-6 * 9.80665,
            acc_bias: 0.08,
            acc_bias_walk: 1e-3,
            acc_scale: 0.01,
            acc_cross_axis: 0.01,
        }
    }

    /// Checks that every field is finite and ≥ 0.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in self.fields() {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(
                    format!("IMU errors: {name}"),
                    format!("must be finite and >= 0, found {v}"),
                ));
            }
        }
        Ok(())
    }

    fn fields(&self) -> [(&'static str, f64); 10] {
        [
            ("gyro_noise_density", self.gyro_noise_density),
            ("gyro_bias", self.gyro_bias),
            ("gyro_bias_walk", self.gyro_bias_walk),
            ("gyro_scale", self.gyro_scale),
            ("gyro_cross_axis", self.gyro_cross_axis),
            ("acc_noise_density", self.acc_noise_density),
            ("acc_bias", self.acc_bias),
            ("acc_bias_walk", self.acc_bias_walk),
            ("acc_scale", self.acc_scale),
            ("acc_cross_axis", self.acc_cross_axis),
        ]
    }

    /// Draws one sensor's constant errors. Always takes the same number of draws from `rng` (3 biases, 3 scales,
    /// 6 cross-axis terms, gyroscope then accelerometer), whatever the values, so a zero field changes nothing
    /// else. Errors: an invalid field ([`ImuErrors::validate`]).
    pub fn draw(&self, rng: &mut SimRng) -> Result<SensorErrors> {
        self.validate()?;
        let (gyro_bias, gyro_gain) = draw_bias_and_gain(rng, self.gyro_bias, self.gyro_scale, self.gyro_cross_axis);
        let (acc_bias, acc_gain) = draw_bias_and_gain(rng, self.acc_bias, self.acc_scale, self.acc_cross_axis);
        Ok(SensorErrors {
            gyro_bias,
            gyro_gain,
            gyro_noise_density: self.gyro_noise_density,
            gyro_bias_walk: self.gyro_bias_walk,
            acc_bias,
            acc_gain,
            acc_noise_density: self.acc_noise_density,
            acc_bias_walk: self.acc_bias_walk,
        })
    }
}

/// One sensor's constant bias (each axis N(0, `bias`²)) and gain matrix `I + diag(s) + C` (module docs, "Error
/// model"): 3 + 3 + 6 normal draws from `rng`, in this order, whatever the values.
fn draw_bias_and_gain(rng: &mut SimRng, bias: f64, scale: f64, cross: f64) -> (Vector3<f64>, Matrix3<f64>) {
    let b = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * bias;
    let mut g = Matrix3::identity();
    for i in 0..3 {
        g[(i, i)] += scale * rng.normal();
    }
    for i in 0..3 {
        for j in 0..3 {
            if i != j {
                g[(i, j)] = cross * rng.normal();
            }
        }
    }
    (b, g)
}

/// One sensor's errors: the constant parts drawn from [`ImuErrors`] and the noise and walk parameters (units as
/// in [`ImuErrors`]). Give one directly to [`simulate_imu_with_errors`] to set exact biases or gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorErrors {
    /// Constant gyroscope bias b₀, sensor frame, rad/s.
    pub gyro_bias: Vector3<f64>,
    /// Gyroscope gain matrix G = I + diag(scale errors) + cross-axis terms.
    pub gyro_gain: Matrix3<f64>,
    pub gyro_noise_density: f64,
    pub gyro_bias_walk: f64,
    /// Constant accelerometer bias b₀, sensor frame, m/s².
    pub acc_bias: Vector3<f64>,
    /// Accelerometer gain matrix.
    pub acc_gain: Matrix3<f64>,
    pub acc_noise_density: f64,
    pub acc_bias_walk: f64,
}

impl SensorErrors {
    /// An ideal sensor: no bias, identity gains, no noise, no walk.
    pub fn ideal() -> Self {
        SensorErrors {
            gyro_bias: Vector3::zeros(),
            gyro_gain: Matrix3::identity(),
            gyro_noise_density: 0.0,
            gyro_bias_walk: 0.0,
            acc_bias: Vector3::zeros(),
            acc_gain: Matrix3::identity(),
            acc_noise_density: 0.0,
            acc_bias_walk: 0.0,
        }
    }

    /// Checks finiteness, and that densities and walks are ≥ 0.
    pub fn validate(&self) -> Result<()> {
        let finite = self
            .gyro_bias
            .iter()
            .chain(self.gyro_gain.iter())
            .chain(self.acc_bias.iter())
            .chain(self.acc_gain.iter())
            .all(|x| x.is_finite());
        if !finite {
            return Err(Error::invalid("IMU sensor errors", "biases and gain matrices must be finite"));
        }
        for (name, v) in [
            ("gyro_noise_density", self.gyro_noise_density),
            ("gyro_bias_walk", self.gyro_bias_walk),
            ("acc_noise_density", self.acc_noise_density),
            ("acc_bias_walk", self.acc_bias_walk),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(
                    format!("IMU sensor errors: {name}"),
                    format!("must be finite and >= 0, found {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// The standard deviation of one sample of white noise of density `density` (unit/√Hz) sampled every
/// `sample_interval` seconds: `density / √sample_interval`.
pub fn white_noise_std(density: f64, sample_interval: f64) -> f64 {
    density / sample_interval.sqrt()
}

/// The noise density (unit/√Hz) whose samples every `sample_interval` seconds have standard deviation `std`: the
/// inverse of [`white_noise_std`].
pub fn white_noise_density(std: f64, sample_interval: f64) -> f64 {
    std * sample_interval.sqrt()
}

/// The ground truth of a recording: for every sample, sensor frame unless stated.
#[derive(Clone, Debug, PartialEq)]
pub struct ImuTruth {
    /// `world_from_sensor`, one per sample; consecutive quaternions are kept in the same hemisphere (q·q' ≥ 0).
    pub orientation: Vec<UnitQuaternion<f64>>,
    /// Sensor origin in the world, m.
    pub position: Vec<[f64; 3]>,
    /// Ideal gyroscope reading ω_s, rad/s.
    pub gyro_true: Vec<[f64; 3]>,
    /// Ideal accelerometer reading (specific force) f_s, m/s².
    pub acc_true: Vec<[f64; 3]>,
    /// Gyroscope bias at each sample (constant part plus walk), rad/s.
    pub bias_gyro: Vec<[f64; 3]>,
    /// Accelerometer bias at each sample, m/s².
    pub bias_acc: Vec<[f64; 3]>,
    /// The sensor's errors (drawn constants and noise parameters).
    pub errors: SensorErrors,
}

/// What an IMU recorded, with its ground truth. Every vector has one entry per sample.
#[derive(Clone, Debug, PartialEq)]
pub struct ImuRecording {
    pub name: String,
    /// Sample times, s (the trajectory's).
    pub time: Vec<f64>,
    /// Gyroscope readings, rad/s, sensor frame.
    pub gyro: Vec<[f64; 3]>,
    /// Accelerometer readings (specific force), m/s², sensor frame.
    pub acc: Vec<[f64; 3]>,
    pub truth: ImuTruth,
}

impl ImuRecording {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Checks that every per-sample vector has one entry per time.
    pub fn check(&self) -> Result<()> {
        let n = self.time.len();
        let t = &self.truth;
        for (what, len) in [
            ("gyro", self.gyro.len()),
            ("acc", self.acc.len()),
            ("truth.orientation", t.orientation.len()),
            ("truth.position", t.position.len()),
            ("truth.gyro_true", t.gyro_true.len()),
            ("truth.acc_true", t.acc_true.len()),
            ("truth.bias_gyro", t.bias_gyro.len()),
            ("truth.bias_acc", t.bias_acc.len()),
        ] {
            if len != n {
                return Err(Error::shape(format!("IMU recording {:?}: {what}", self.name), n, len));
            }
        }
        Ok(())
    }
}

/// The sample interval of `time`: it must have at least two samples, finite and strictly increasing, every step
/// within [`UNIFORM_RATE_TOLERANCE`] (relative) of the mean step.
fn uniform_step(time: &[f64], what: &str) -> Result<f64> {
    let n = time.len();
    if n < 2 {
        return Err(Error::invalid(
            what,
            format!("the trajectory has {n} sample(s); an IMU recording needs at least 2 to know its rate"),
        ));
    }
    if let Some(i) = time.iter().position(|t| !t.is_finite()) {
        return Err(Error::invalid(what, format!("time of sample {i} is not finite")));
    }
    let step = (time[n - 1] - time[0]) / (n - 1) as f64;
    if !(step > 0.0) {
        return Err(Error::invalid(what, "times must increase"));
    }
    for i in 1..n {
        let d = time[i] - time[i - 1];
        let deviation = (d - step).abs() / step;
        if !(deviation <= UNIFORM_RATE_TOLERANCE) {
            return Err(Error::invalid(
                what,
                format!(
                    "an IMU samples at a uniform rate: the step from sample {} to {i}, {d} s, differs from the mean \
                     step {step} s by {deviation:.3e} (relative; at most {UNIFORM_RATE_TOLERANCE:e} allowed)",
                    i - 1
                ),
            ));
        }
    }
    Ok(step)
}

fn normal3(rng: &mut SimRng) -> Vector3<f64> {
    Vector3::new(rng.normal(), rng.normal(), rng.normal())
}

/// Simulates one IMU along `trajectory` (sampled at the IMU's output rate, which is read from the times; they
/// must be uniform): draws the sensor's constant errors from `errors` and calls [`simulate_imu_with_errors`].
/// `gravity` is the world gravity vector, m/s² ([`crate::dynamics::GRAVITY`]). Takes one `u64` from `rng`.
///
/// Errors: those of [`simulate_imu_with_errors`] and an invalid `errors`.
pub fn simulate_imu(
    model: &Model,
    trajectory: &Trajectory,
    placement: &ImuPlacement,
    errors: &ImuErrors,
    gravity: &Vector3<f64>,
    rng: &mut SimRng,
) -> Result<ImuRecording> {
    let base = SimRng::new(rng.next_u64());
    let sensor = errors.draw(&mut base.fork(1))?;
    simulate_imu_with_errors(model, trajectory, placement, &sensor, gravity, &mut base.fork(2))
}

/// Simulates one IMU with given constant errors (module docs for what is measured and the error model). Takes
/// one `u64` from `rng`, from which the noise and walk streams are derived.
///
/// Errors: a trajectory that does not belong to `model` or is not finite, fewer than two samples, times that are
/// not finite, increasing and uniform (within [`UNIFORM_RATE_TOLERANCE`]), an unknown frame, an invalid
/// placement or sensor errors, a non-finite gravity.
pub fn simulate_imu_with_errors(
    model: &Model,
    trajectory: &Trajectory,
    placement: &ImuPlacement,
    errors: &SensorErrors,
    gravity: &Vector3<f64>,
    rng: &mut SimRng,
) -> Result<ImuRecording> {
    trajectory.check(model)?;
    placement.validate()?;
    errors.validate()?;
    if !gravity.iter().all(|x| x.is_finite()) {
        return Err(Error::invalid("gravity", format!("{:?} m/s² is not finite", gravity.as_slice())));
    }
    let frame = model.frame_id(&placement.frame)?;
    let dt = uniform_step(&trajectory.time, &format!("IMU {:?}: trajectory time", placement.name))?;
    let body = model.frames()[frame].body;
    let frame_from_sensor = placement.frame_from_sensor_pose();

    let streams = SimRng::new(rng.next_u64());
    let (mut gyro_noise, mut acc_noise) = (streams.fork(1), streams.fork(2));
    let (mut gyro_walk_rng, mut acc_walk_rng) = (streams.fork(3), streams.fork(4));
    let sigma_gyro = white_noise_std(errors.gyro_noise_density, dt);
    let sigma_acc = white_noise_std(errors.acc_noise_density, dt);
    let (mut gyro_walk, mut acc_walk) = (Vector3::zeros(), Vector3::zeros());

    let n = trajectory.len();
    let mut truth = ImuTruth {
        orientation: Vec::with_capacity(n),
        position: Vec::with_capacity(n),
        gyro_true: Vec::with_capacity(n),
        acc_true: Vec::with_capacity(n),
        bias_gyro: Vec::with_capacity(n),
        bias_acc: Vec::with_capacity(n),
        errors: *errors,
    };
    let (mut gyro, mut acc) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut ws = DynamicsWorkspace::new(model);
    for k in 0..n {
        let (q, v, a) = trajectory.sample(k);
        let t = trajectory.time[k];
        body_motion(model, &mut ws, q, v, a).map_err(|e| sample_error(e, k, t))?;
        let pose = frame_pose(model, &ws.kinematics, frame)? * frame_from_sensor;
        let r = pose.translation.vector - ws.kinematics.body_poses[body].translation.vector;
        let (w, dw) = (ws.omega[body], ws.domega[body]);
        let accel_point = ws.acceleration[body] + dw.cross(&r) + w.cross(&w.cross(&r));
        let sensor_from_world = pose.rotation.inverse();
        let gyro_true = sensor_from_world * w;
        let acc_true = sensor_from_world * (accel_point - gravity);

        if k > 0 {
            let step = (t - trajectory.time[k - 1]).sqrt();
            gyro_walk += normal3(&mut gyro_walk_rng) * (errors.gyro_bias_walk * step);
            acc_walk += normal3(&mut acc_walk_rng) * (errors.acc_bias_walk * step);
        }
        let bias_gyro = errors.gyro_bias + gyro_walk;
        let bias_acc = errors.acc_bias + acc_walk;
        gyro.push((errors.gyro_gain * gyro_true + bias_gyro + normal3(&mut gyro_noise) * sigma_gyro).into());
        acc.push((errors.acc_gain * acc_true + bias_acc + normal3(&mut acc_noise) * sigma_acc).into());

        let mut orientation = pose.rotation;
        if let Some(prev) = truth.orientation.last()
            && prev.coords.dot(&orientation.coords) < 0.0
        {
            orientation = UnitQuaternion::new_unchecked(-orientation.into_inner());
        }
        truth.orientation.push(orientation);
        truth.position.push(pose.translation.vector.into());
        truth.gyro_true.push(gyro_true.into());
        truth.acc_true.push(acc_true.into());
        truth.bias_gyro.push(bias_gyro.into());
        truth.bias_acc.push(bias_acc.into());
    }
    Ok(ImuRecording { name: placement.name.clone(), time: trajectory.time.clone(), gyro, acc, truth })
}

// ---------------------------------------------------------------------------------------------------------------
// Magnetometer
// ---------------------------------------------------------------------------------------------------------------

/// Total intensity of the default earth field ([`default_earth_field`]), µT.
///
/// The World Magnetic Model (WMM2025, NOAA/BGS) gives 47–50 µT over central Europe (about 45–52° N; e.g. roughly
/// 48.5 µT at Munich, 48° N 11.6° E), dominated by the dipole and changing by well under 0.1 µT per year.
pub const EARTH_FIELD_STRENGTH_UT: f64 = 49.0;

/// Inclination (dip) of the default earth field below the horizontal, degrees: WMM2025 gives 62–67° over the
/// same region (about 64° at Munich). Its vertical part (44 µT) is twice its horizontal part (21.5 µT), so only
/// 44 % of the field carries heading.
pub const EARTH_FIELD_INCLINATION_DEG: f64 = 64.0;

/// The earth's magnetic field in the model world, µT: `strength_ut` long, pointing `inclination_deg` below the
/// horizontal (positive in the northern hemisphere) toward magnetic north, where *down* is along `gravity` and
/// magnetic north is the horizontal part of `north` (both model world axes):
/// `m = B (cos I · n̂ − sin I · û)`, with `û = −g/|g|` and `n̂` the normalised `north − (north · û) û`.
///
/// ```
/// use dynid::sim::imu::earth_field;
/// use nalgebra::Vector3;
///
/// // z-up world, north along y, 50 µT at 60° dip: (0, 25, −43.3) µT.
/// let m = earth_field(50.0, 60.0, &Vector3::new(0.0, 0.0, -9.81), &Vector3::y()).unwrap();
/// assert!((m - Vector3::new(0.0, 25.0, -50.0 * 60f64.to_radians().sin())).norm() < 1e-12);
/// ```
///
/// Errors ([`Error::InvalidInput`]): a non-finite input, a negative strength, |inclination| > 90°, a zero
/// gravity, a `north` within 1e-6 rad of the vertical.
pub fn earth_field(
    strength_ut: f64,
    inclination_deg: f64,
    gravity: &Vector3<f64>,
    north: &Vector3<f64>,
) -> Result<Vector3<f64>> {
    let what = "earth magnetic field";
    if !(strength_ut.is_finite() && strength_ut >= 0.0) {
        return Err(Error::invalid(what, format!("strength must be finite and >= 0 µT, found {strength_ut}")));
    }
    if !(inclination_deg.abs() <= 90.0) {
        return Err(Error::invalid(what, format!("inclination must be within ±90°, found {inclination_deg}°")));
    }
    if !(gravity.iter().chain(north.iter()).all(|x| x.is_finite()) && gravity.norm() > 0.0) {
        return Err(Error::invalid(
            what,
            format!(
                "gravity {:?} must be finite and non-zero, north {:?} finite",
                gravity.as_slice(),
                north.as_slice()
            ),
        ));
    }
    let up = -gravity.normalize();
    let horizontal = north - up * up.dot(north);
    if !(horizontal.norm() > 1e-6 * north.norm()) {
        return Err(Error::invalid(
            what,
            format!("north {:?} is vertical (along gravity): it has no horizontal direction", north.as_slice()),
        ));
    }
    let i = inclination_deg.to_radians();
    Ok(strength_ut * (i.cos() * horizontal.normalize() - i.sin() * up))
}

/// The default earth field for a model world with `gravity`: [`EARTH_FIELD_STRENGTH_UT`] at
/// [`EARTH_FIELD_INCLINATION_DEG`], magnetic north along the horizontal part of the model world's x axis (its y
/// axis if x is vertical). With dynid's gravity (0, 0, −9.81): (21.48, 0, −44.04) µT.
///
/// Errors: a zero or non-finite gravity.
pub fn default_earth_field(gravity: &Vector3<f64>) -> Result<Vector3<f64>> {
    let up = if gravity.norm() > 0.0 { -gravity.normalize() } else { Vector3::z() };
    let north = if up.cross(&Vector3::x()).norm() > 1e-6 { Vector3::x() } else { Vector3::y() };
    earth_field(EARTH_FIELD_STRENGTH_UT, EARTH_FIELD_INCLINATION_DEG, gravity, &north)
}

/// The statistics of a magnetometer's errors, µT, sensor frame: the error model of the gyroscope and the
/// accelerometer (module docs, "Error model"), where the constant bias is the **hard-iron** offset (the sensor's
/// own offset plus the fields of magnetised parts that move with it) and the gain matrix the **soft-iron**
/// distortion plus scale and non-orthogonality. Every field is ≥ 0, 0 turns the error off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagnetometerErrors {
    /// White-noise density, µT/√Hz (per-sample std: [`white_noise_std`]).
    pub noise_density: f64,
    /// Standard deviation of the constant (hard-iron) offset, each axis, µT.
    pub bias: f64,
    /// Offset random walk, µT/√s.
    pub bias_walk: f64,
    /// Standard deviation of each axis's scale error, dimensionless (0.01 = 1 %).
    pub scale: f64,
    /// Standard deviation of each off-diagonal entry of the gain matrix (soft iron, axis misalignment),
    /// dimensionless.
    pub cross_axis: f64,
}

impl MagnetometerErrors {
    /// An ideal magnetometer.
    pub fn none() -> Self {
        MagnetometerErrors { noise_density: 0.0, bias: 0.0, bias_walk: 0.0, scale: 0.0, cross_axis: 0.0 }
    }

    /// A consumer MEMS magnetometer of the Bosch BMM150 / ST LIS3MDL / AKM AK8963 (MPU-9250) and AK09916
    /// (ICM-20948) class, body-worn, after the usual hard- and soft-iron (ellipsoid) calibration: what remains
    /// are the calibration's residuals, which are what limits heading.
    ///
    /// | error | value | datasheet class (typical values) |
    /// |---|---|---|
    /// | noise | 0.2 µT per sample at 60 Hz (density 0.026 µT/√Hz) | RMS noise 0.3–0.6 µT (BMM150, high-accuracy to regular preset), 0.32 µT (LIS3MDL ±4 G, ultra-high-performance mode); resolution 0.15 µT/LSB (AK8963 16 bit, AK09916); lower after on-chip averaging |
    /// | offset (hard iron) | 0.5 µT per axis | residual after calibration, 0.5–1 µT in magnitude; raw offsets are tens of µT (the chip's zero-field offset plus the board's, battery's and strap's iron) |
    /// | offset walk | 0.01 µT/√s | about 0.08 µT over a minute: the offsets' temperature drift as the sensor warms on the skin |
    /// | scale | 1 % | residual of the ellipsoid fit; raw axis sensitivities differ by several % |
    /// | cross-axis | 1 % | residual soft iron and axis non-orthogonality; raw cross-axis sensitivity ±1–2 % |
    ///
    /// Not modelled: disturbances near ferromagnetic objects and currents (the room's own field, furniture,
    /// force plates), which a lab's magnetometer meets and [`crate::imu::vqf`] detects and rejects.
    pub fn consumer() -> Self {
        MagnetometerErrors {
            noise_density: white_noise_density(0.2, 1.0 / 60.0),
            bias: 0.5,
            bias_walk: 0.01,
            scale: 0.01,
            cross_axis: 0.01,
        }
    }

    /// Checks that every field is finite and ≥ 0.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("noise_density", self.noise_density),
            ("bias", self.bias),
            ("bias_walk", self.bias_walk),
            ("scale", self.scale),
            ("cross_axis", self.cross_axis),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(
                    format!("magnetometer errors: {name}"),
                    format!("must be finite and >= 0, found {v}"),
                ));
            }
        }
        Ok(())
    }

    /// Draws one magnetometer's constant errors: always 3 offsets, 3 scales and 6 cross-axis terms from `rng`,
    /// as [`ImuErrors::draw`] does. Errors: an invalid field.
    pub fn draw(&self, rng: &mut SimRng) -> Result<MagSensorErrors> {
        self.validate()?;
        let (bias, gain) = draw_bias_and_gain(rng, self.bias, self.scale, self.cross_axis);
        Ok(MagSensorErrors { bias, gain, noise_density: self.noise_density, bias_walk: self.bias_walk })
    }
}

/// One magnetometer's errors: the constant parts drawn from [`MagnetometerErrors`] and its noise and walk
/// parameters (units as there). Give one to [`simulate_magnetometer_with_errors`] to set exact values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MagSensorErrors {
    /// Constant (hard-iron) offset b₀, sensor frame, µT.
    pub bias: Vector3<f64>,
    /// Gain matrix (soft iron, scale, cross-axis), dimensionless.
    pub gain: Matrix3<f64>,
    /// White-noise density, µT/√Hz.
    pub noise_density: f64,
    /// Offset random walk, µT/√s.
    pub bias_walk: f64,
}

impl MagSensorErrors {
    /// An ideal magnetometer: no offset, identity gain, no noise, no walk.
    pub fn ideal() -> Self {
        MagSensorErrors { bias: Vector3::zeros(), gain: Matrix3::identity(), noise_density: 0.0, bias_walk: 0.0 }
    }

    /// Checks finiteness, and that the density and walk are ≥ 0.
    pub fn validate(&self) -> Result<()> {
        if !self.bias.iter().chain(self.gain.iter()).all(|x| x.is_finite()) {
            return Err(Error::invalid("magnetometer sensor errors", "offset and gain matrix must be finite"));
        }
        for (name, v) in [("noise_density", self.noise_density), ("bias_walk", self.bias_walk)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(
                    format!("magnetometer sensor errors: {name}"),
                    format!("must be finite and >= 0, found {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// What a magnetometer in the same package as an IMU recorded, at the [`ImuRecording`]'s samples, with its
/// ground truth. Kept beside the recording (not inside it) so that recordings without a magnetometer, and the
/// code that builds them, stay as they are.
#[derive(Clone, Debug, PartialEq)]
pub struct MagRecording {
    /// Readings, µT, sensor frame, one per sample of the IMU recording.
    pub mag: Vec<[f64; 3]>,
    pub truth: MagTruth,
}

/// A magnetometer's ground truth, sensor frame unless stated.
#[derive(Clone, Debug, PartialEq)]
pub struct MagTruth {
    /// The earth field in the model world, µT (constant).
    pub field: Vector3<f64>,
    /// Ideal readings `Rᵀ m`, µT.
    pub mag_true: Vec<[f64; 3]>,
    /// Offset at each sample (constant part plus walk), µT.
    pub bias_mag: Vec<[f64; 3]>,
    pub errors: MagSensorErrors,
}

impl MagRecording {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.mag.len()
    }
    pub fn is_empty(&self) -> bool {
        self.mag.is_empty()
    }

    /// Checks that every per-sample vector has one entry per sample of `imu` (the recording it belongs to).
    pub fn check(&self, imu: &ImuRecording) -> Result<()> {
        let n = imu.len();
        for (what, len) in [
            ("mag", self.mag.len()),
            ("truth.mag_true", self.truth.mag_true.len()),
            ("truth.bias_mag", self.truth.bias_mag.len()),
        ] {
            if len != n {
                return Err(Error::shape(format!("magnetometer of IMU {:?}: {what}", imu.name), n, len));
            }
        }
        Ok(())
    }
}

/// Simulates the magnetometer of the IMU that recorded `imu`, in the constant earth field `field` (model world,
/// µT; [`default_earth_field`]): draws its constant errors from `errors` and calls
/// [`simulate_magnetometer_with_errors`]. Takes one `u64` from `rng`; call it after [`simulate_imu`] with the
/// same generator and the gyroscope's and accelerometer's draws are those of the same seed without a
/// magnetometer (module docs, "Random streams").
///
/// Errors: those of [`simulate_magnetometer_with_errors`] and an invalid `errors`.
pub fn simulate_magnetometer(
    imu: &ImuRecording,
    errors: &MagnetometerErrors,
    field: &Vector3<f64>,
    rng: &mut SimRng,
) -> Result<MagRecording> {
    let base = SimRng::new(rng.next_u64());
    let sensor = errors.draw(&mut base.fork(1))?;
    simulate_magnetometer_with_errors(imu, &sensor, field, &mut base.fork(2))
}

/// Simulates a magnetometer with given constant errors along the true orientations of `imu`
/// (`imu.truth.orientation`, world-from-sensor): ideal reading `m_s = Rᵀ m` (sensor frame, µT), measured
/// `G m_s + b₀ + w_k + σ n_k` (module docs, "Error model"). Takes one `u64` from `rng`, from which the noise and
/// walk streams are derived.
///
/// Errors: an `imu` whose vectors differ in length ([`ImuRecording::check`]), fewer than two samples, times
/// that are not finite, increasing and uniform, invalid sensor errors, a non-finite field.
pub fn simulate_magnetometer_with_errors(
    imu: &ImuRecording,
    errors: &MagSensorErrors,
    field: &Vector3<f64>,
    rng: &mut SimRng,
) -> Result<MagRecording> {
    imu.check()?;
    errors.validate()?;
    if !field.iter().all(|x| x.is_finite()) {
        return Err(Error::invalid("earth magnetic field", format!("{:?} µT is not finite", field.as_slice())));
    }
    let dt = uniform_step(&imu.time, &format!("magnetometer of IMU {:?}: time", imu.name))?;
    let streams = SimRng::new(rng.next_u64());
    let (mut noise, mut walk_rng) = (streams.fork(1), streams.fork(2));
    let sigma = white_noise_std(errors.noise_density, dt);
    let n = imu.len();
    let (mut mag, mut mag_true, mut bias_mag) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
    let mut walk = Vector3::zeros();
    for k in 0..n {
        let ideal = imu.truth.orientation[k].inverse() * field;
        if k > 0 {
            walk += normal3(&mut walk_rng) * (errors.bias_walk * (imu.time[k] - imu.time[k - 1]).sqrt());
        }
        let bias = errors.bias + walk;
        mag.push((errors.gain * ideal + bias + normal3(&mut noise) * sigma).into());
        mag_true.push(ideal.into());
        bias_mag.push(bias.into());
    }
    Ok(MagRecording { mag, truth: MagTruth { field: *field, mag_true, bias_mag, errors: *errors } })
}

/// Appends one row with `{:?}`, Rust's shortest representation that parses back to the same `f64`.
fn push_row(out: &mut String, values: impl IntoIterator<Item = f64>) {
    for (i, v) in values.into_iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        let _ = write!(out, "{v:?}");
    }
    out.push('\n');
}

fn check_finite_rows(rec: &ImuRecording, what: &str, rows: &[&[[f64; 3]]]) -> Result<()> {
    if let Some(k) = rec.time.iter().position(|t| !t.is_finite()) {
        return Err(Error::invalid(format!("IMU recording {:?}: time", rec.name), format!("sample {k} is not finite")));
    }
    for r in rows {
        if let Some(k) = r.iter().position(|v| !v.iter().all(|x| x.is_finite())) {
            return Err(Error::invalid(
                format!("IMU recording {:?}: {what}", rec.name),
                format!("sample {k} (t = {} s) is not finite", rec.time[k]),
            ));
        }
    }
    Ok(())
}

/// The CSV text of a recording: header [`IMU_CSV_COLUMNS`] (`time,gx,gy,gz,ax,ay,az`), then one row per sample:
/// time (s), gyroscope (rad/s) and accelerometer (m/s²) readings in the sensor frame, full `f64` precision
/// (`{:?}`: reading the file gives back the same numbers bit for bit). [`imu_csv_with_mag`] without a
/// magnetometer.
///
/// Errors: vectors of different lengths ([`ImuRecording::check`]) or non-finite values.
pub fn imu_csv(rec: &ImuRecording) -> Result<String> {
    imu_csv_with_mag(rec, None)
}

/// [`imu_csv`] with the magnetometer's readings when there is one: header [`IMU_CSV_COLUMNS`] then
/// [`MAG_CSV_COLUMNS`] (`mx,my,mz`, µT, sensor frame), the format [`crate::imu::csv::read_imu_csv`] reads.
///
/// Errors: those of [`imu_csv`], and a magnetometer whose length is not the recording's
/// ([`MagRecording::check`]) or whose readings are not finite.
pub fn imu_csv_with_mag(rec: &ImuRecording, mag: Option<&MagRecording>) -> Result<String> {
    rec.check()?;
    check_finite_rows(rec, "readings", &[&rec.gyro, &rec.acc])?;
    let mut header: Vec<&str> = IMU_CSV_COLUMNS.to_vec();
    if let Some(m) = mag {
        m.check(rec)?;
        check_finite_rows(rec, "magnetometer readings", &[&m.mag])?;
        header.extend(MAG_CSV_COLUMNS);
    }
    let mut out = header.join(",");
    out.push('\n');
    out.reserve(rec.len() * header.len() * 22);
    for k in 0..rec.len() {
        let row = std::iter::once(rec.time[k]).chain(rec.gyro[k]).chain(rec.acc[k]);
        match mag {
            Some(m) => push_row(&mut out, row.chain(m.mag[k])),
            None => push_row(&mut out, row),
        }
    }
    Ok(out)
}

/// Writes [`imu_csv`] to `path` atomically ([`crate::io::write_atomic`]).
pub fn write_imu_csv(path: &Path, rec: &ImuRecording) -> Result<()> {
    crate::io::write_atomic(path, imu_csv(rec)?.as_bytes())
}

/// Writes [`imu_csv_with_mag`] to `path` atomically.
pub fn write_imu_csv_with_mag(path: &Path, rec: &ImuRecording, mag: Option<&MagRecording>) -> Result<()> {
    crate::io::write_atomic(path, imu_csv_with_mag(rec, mag)?.as_bytes())
}

/// The CSV text of a recording's ground truth: header [`IMU_TRUTH_COLUMNS`], full `f64` precision.
/// [`imu_truth_csv_with_mag`] without a magnetometer.
pub fn imu_truth_csv(rec: &ImuRecording) -> Result<String> {
    imu_truth_csv_with_mag(rec, None)
}

/// [`imu_truth_csv`] extended, when there is a magnetometer, by [`MAG_TRUTH_COLUMNS`]: its ideal readings and
/// its offsets at each sample (µT, sensor frame).
pub fn imu_truth_csv_with_mag(rec: &ImuRecording, mag: Option<&MagRecording>) -> Result<String> {
    rec.check()?;
    let t = &rec.truth;
    check_finite_rows(rec, "truth", &[&t.position, &t.gyro_true, &t.acc_true, &t.bias_gyro, &t.bias_acc])?;
    let mut header: Vec<&str> = IMU_TRUTH_COLUMNS.to_vec();
    if let Some(m) = mag {
        m.check(rec)?;
        check_finite_rows(rec, "magnetometer truth", &[&m.truth.mag_true, &m.truth.bias_mag])?;
        header.extend(MAG_TRUTH_COLUMNS);
    }
    let mut out = header.join(",");
    out.push('\n');
    out.reserve(rec.len() * header.len() * 22);
    for k in 0..rec.len() {
        let q = t.orientation[k];
        let row = [rec.time[k], q.w, q.i, q.j, q.k]
            .into_iter()
            .chain(t.position[k])
            .chain(t.gyro_true[k])
            .chain(t.acc_true[k])
            .chain(t.bias_gyro[k])
            .chain(t.bias_acc[k]);
        match mag {
            Some(m) => push_row(&mut out, row.chain(m.truth.mag_true[k]).chain(m.truth.bias_mag[k])),
            None => push_row(&mut out, row),
        }
    }
    Ok(out)
}

/// Writes [`imu_truth_csv`] to `path` atomically.
pub fn write_imu_truth_csv(path: &Path, rec: &ImuRecording) -> Result<()> {
    crate::io::write_atomic(path, imu_truth_csv(rec)?.as_bytes())
}

/// Writes [`imu_truth_csv_with_mag`] to `path` atomically.
pub fn write_imu_truth_csv_with_mag(path: &Path, rec: &ImuRecording, mag: Option<&MagRecording>) -> Result<()> {
    crate::io::write_atomic(path, imu_truth_csv_with_mag(rec, mag)?.as_bytes())
}

/// A placement for the ground-truth file:
/// `{"name", "frame", "offset_m": [x, y, z], "frame_from_sensor": {"w", "x", "y", "z"}}`.
pub fn placement_json(p: &ImuPlacement) -> serde_json::Value {
    let q = p.frame_from_sensor;
    json!({
        "name": p.name,
        "frame": p.frame,
        "offset_m": [p.offset.x, p.offset.y, p.offset.z],
        "frame_from_sensor": { "w": q.w, "x": q.i, "y": q.j, "z": q.k },
    })
}

/// One sensor's errors for the ground-truth file: biases (sensor frame), gain matrices (row-major, 3 rows of 3),
/// noise densities and walks, with their units in the key names.
pub fn sensor_errors_json(e: &SensorErrors) -> serde_json::Value {
    let rows = |m: &Matrix3<f64>| -> Vec<[f64; 3]> { (0..3).map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]]).collect() };
    json!({
        "gyro_bias_rad_s": [e.gyro_bias.x, e.gyro_bias.y, e.gyro_bias.z],
        "gyro_gain": rows(&e.gyro_gain),
        "gyro_noise_density_rad_s_sqrt_hz": e.gyro_noise_density,
        "gyro_bias_walk_rad_s_sqrt_s": e.gyro_bias_walk,
        "acc_bias_m_s2": [e.acc_bias.x, e.acc_bias.y, e.acc_bias.z],
        "acc_gain": rows(&e.acc_gain),
        "acc_noise_density_m_s2_sqrt_hz": e.acc_noise_density,
        "acc_bias_walk_m_s2_sqrt_s": e.acc_bias_walk,
    })
}

/// A magnetometer's errors for the ground-truth file: offset (sensor frame), gain matrix (row-major), noise
/// density and walk, with their units in the key names.
pub fn mag_errors_json(e: &MagSensorErrors) -> serde_json::Value {
    let rows: Vec<[f64; 3]> = (0..3).map(|i| [e.gain[(i, 0)], e.gain[(i, 1)], e.gain[(i, 2)]]).collect();
    json!({
        "mag_bias_ut": [e.bias.x, e.bias.y, e.bias.z],
        "mag_gain": rows,
        "mag_noise_density_ut_sqrt_hz": e.noise_density,
        "mag_bias_walk_ut_sqrt_s": e.bias_walk,
    })
}

/// Stature of the reference male of builtin:human (de Leva 1996), m: the default offsets are given for it.
const REFERENCE_STATURE: f64 = 1.741;

/// The default IMUs of builtin:human, offsets scaled with the subject's stature (head_top above l_sole at the
/// neutral configuration, relative to 1.741 m), each misaligned by a fixed 6–15° about a fixed, oblique axis, as
/// a strap never sits exactly square:
/// - `r_wrist` on `r_wrist_site`: a watch on the back of the right wrist, 2.5 cm lateral (−y, the back of the
///   hand when the palms face the thighs) and 2 cm up the forearm; 12° misaligned;
/// - `r_palm` on `r_palm`: on the back of the right hand (a glove), 2 cm lateral; 8°;
/// - `l_foot` on `l_sole`: on the instep, 5 cm forward of and 6.5 cm above the sole point under the ankle; 15°;
/// - `waist` on `waist`: a belt clip 1.5 cm left of and 2 cm below the nominal site, 1 cm further out; 6°.
///
/// Errors: a model without the frames `r_wrist_site`, `r_palm`, `l_sole`, `waist` and `head_top`.
pub fn default_placements(model: &Model) -> Result<Vec<ImuPlacement>> {
    let s = stature_scale(model)?;
    let make = |name: &str, frame: &str, offset: [f64; 3], degrees: f64, axis: [f64; 3]| {
        strapped(model, name, frame, Vector3::from(offset) * s, degrees, axis)
    };
    Ok(vec![
        make("r_wrist", "r_wrist_site", [0.0, -0.025, 0.02], 12.0, [0.31, -0.78, 0.54])?,
        make("r_palm", "r_palm", [0.0, -0.02, 0.0], 8.0, [-0.62, 0.21, 0.76])?,
        make("l_foot", "l_sole", [0.05, 0.0, 0.065], 15.0, [0.69, 0.58, -0.43])?,
        make("waist", "waist", [-0.01, 0.015, -0.02], 6.0, [-0.22, 0.91, 0.35])?,
    ])
}

/// The subject's stature over the reference 1.75 m (`head_top` above `l_sole` at q = 0): the scale of the
/// placements' offsets. Errors: a model without those frames, or with `head_top` not above `l_sole`.
pub(crate) fn stature_scale(model: &Model) -> Result<f64> {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, &model.neutral_configuration())?;
    let z = |name: &str| -> Result<f64> { Ok(frame_pose(model, &ws, model.frame_id(name)?)?.translation.z) };
    let stature = z("head_top")? - z("l_sole")?;
    if !(stature > 0.0) {
        return Err(Error::Model {
            model: model.name().to_string(),
            message: format!("head_top is not above l_sole at q = 0 ({stature} m): not a builtin:human model"),
        });
    }
    Ok(stature / REFERENCE_STATURE)
}

/// A sensor on `frame` (checked to exist), `offset` (m) from its origin, misaligned by `degrees` about `axis`.
pub(crate) fn strapped(
    model: &Model,
    name: &str,
    frame: &str,
    offset: Vector3<f64>,
    degrees: f64,
    axis: [f64; 3],
) -> Result<ImuPlacement> {
    model.frame_id(frame)?;
    Ok(ImuPlacement {
        name: name.to_string(),
        frame: frame.to_string(),
        frame_from_sensor: UnitQuaternion::from_axis_angle(
            &Unit::new_normalize(Vector3::from(axis)),
            degrees.to_radians(),
        ),
        offset,
    })
}

impl crate::imu::ImuRecording {
    /// The readings of a simulated IMU ([`simulate_imu`]), without its ground truth and without a magnetometer.
    pub fn from_sim(rec: &ImuRecording) -> Self {
        Self::from_sim_with_mag(rec, None)
    }

    /// The readings of a simulated IMU and, when given, of its magnetometer ([`simulate_magnetometer`], µT),
    /// without their ground truth. A magnetometer whose length differs from the IMU's is caught by
    /// [`crate::imu::ImuRecording::sample_period`], as for any recording.
    pub fn from_sim_with_mag(rec: &ImuRecording, mag: Option<&MagRecording>) -> Self {
        crate::imu::ImuRecording {
            time: rec.time.clone(),
            gyro: rec.gyro.clone(),
            acc: rec.acc.clone(),
            mag: mag.map(|m| m.mag.clone()),
        }
    }
}
