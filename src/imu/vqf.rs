//! VQF, the versatile quaternion-based filter of Laidig & Seel (2023, "VQF: Highly accurate IMU orientation
//! estimation with bias estimation and magnetic disturbance rejection", Information Fusion 91, 187–204), in
//! `f64`: the full filter with gyroscope bias estimation (at rest and in motion), rest detection and magnetic
//! disturbance rejection, as a real-time filter ([`Vqf`], [`vqf_batch`]) and as the acausal offline variant
//! ([`offline_vqf`]). The parameters and their defaults are those of the authors' reference implementation
//! ([`VqfParams::default`]); the numbers it gives match the `vqf` Python package (2.1.2) to about 1e-12
//! (`tests/imu_orientation.rs`).
//!
//! ## How it works
//! The orientation is the product of three parts, each updated by its own sensor:
//! - **gyroscope strapdown integration** `q_gyr` (the "3D" quaternion): the bias-corrected angular rate is
//!   integrated exactly over each sample period, starting from the identity;
//! - **inclination correction** `q_acc`: the accelerometer reading is brought into the (drifting) frame of
//!   `q_gyr`, low-pass filtered there with a second-order Butterworth filter of time constant `tau_acc` (in that
//!   almost-inertial frame the motion accelerations average out and gravity remains), and `q_acc` is corrected by
//!   the smallest rotation that makes the filtered vector vertical. `q_acc ⊗ q_gyr` is the "6D" orientation;
//! - **heading correction** δ: the magnetometer reading is brought into the 6D earth frame; its horizontal
//!   direction gives the heading disagreement, which a first-order filter of time constant `tau_mag` removes, δ
//!   being a rotation about the vertical. `rot_z(δ) ⊗ q_acc ⊗ q_gyr` is the "9D" orientation.
//!
//! The gyroscope bias is the state of a Kalman filter fed, during motion, by the inclination correction it would
//! explain and, at rest (gyroscope and accelerometer steady for `rest_min_t`), by the low-passed gyroscope. The
//! magnetic field's norm and dip angle are compared with a learned reference to detect disturbances, during which
//! the heading correction is paused (for at most `mag_max_rejection_time`).
//!
//! ## Frames, units, shapes
//! The quaternions map **sensor-frame coordinates to earth-frame coordinates**, ordered (w, x, y, z). The earth
//! frame is z-up; in 9D it is **ENU** (x east, y north, z up; the heading is magnetic: x points to magnetic
//! east); in 6D its heading is arbitrary (the gyroscope integration starts from the identity, so the earth
//! frame's x axis is the sensor's initial x axis projected into the horizontal plane, to first order). Gyroscope
//! rad/s, accelerometer m/s² (only its direction matters), magnetometer in any unit (only the direction and
//! relative changes of the norm matter), sample period `ts` in seconds. Batch inputs are one `[x, y, z]` per
//! sample, all the same length. An all-zero accelerometer or magnetometer sample is skipped (the reference
//! implementation's convention for a missing sample).
//!
//! ## Real-time against offline
//! The offline variant runs the real-time filter forward and, on the time-reversed recording (negated gyroscope),
//! backward; it fuses the two bias estimates by their covariances, marks a sample at rest if either pass says so
//! and magnetically disturbed only if both do; it then integrates the gyroscope with that bias, filters the
//! accelerometer in the integrated frame forward and backward (zero phase) and filters the heading correction
//! forward and backward. It therefore sees the future: its estimates are better (on the BROAD trial
//! `24_disturbed_tapping_A`, 1.16° total RMSE against 1.55° for the real-time filter), and it differs from the
//! real-time filter most at the start, where the real-time filter is still converging.
//!
//! ```
//! use dynid::imu::vqf::{Vqf, VqfParams};
//!
//! // A sensor lying still, level, gyroscope with a bias of 0.01 rad/s about z, 100 Hz for 10 s.
//! let mut f = Vqf::new(VqfParams::default(), 0.01).unwrap();
//! for _ in 0..1000 {
//!     f.update(&[0.0, 0.0, 0.01], &[0.0, 0.0, 9.81], None);
//! }
//! assert!(f.rest_detected());
//! let (bias, _sigma) = f.bias_estimate();
//! assert!((bias[2] - 0.01).abs() < 1e-3);
//! let q = f.quat_6d();
//! assert!(q[1].abs() < 1e-9 && q[2].abs() < 1e-9); // level: no inclination
//! ```

use super::quat::{self, Mat3, Quat, Vec3};
use crate::{Error, Result};
use std::f64::consts::{PI, SQRT_2};

const DEG: f64 = PI / 180.0;

/// The parameters of VQF, with the defaults of the reference implementation. Times in seconds, angular rates in
/// °/s (as in the reference), angles in degrees, norms relative.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VqfParams {
    /// Time constant of the accelerometer low-pass filter (inclination correction), s. Default 3.
    pub tau_acc: f64,
    /// Time constant of the heading (magnetometer) correction, s. Default 9.
    pub tau_mag: f64,
    /// Estimate the gyroscope bias during motion. Default true.
    pub motion_bias_est_enabled: bool,
    /// Estimate the gyroscope bias at rest (and detect rest). Default true.
    pub rest_bias_est_enabled: bool,
    /// Detect and reject magnetic disturbances. Default true.
    pub mag_dist_rejection_enabled: bool,
    /// Standard deviation of the initial bias estimate, °/s. Default 0.5.
    pub bias_sigma_init: f64,
    /// Time in which the bias uncertainty grows from 0 to 0.1 °/s, s. Default 100.
    pub bias_forgetting_time: f64,
    /// Largest bias that can be estimated (and largest disagreement used in an update), °/s. Default 2.
    pub bias_clip: f64,
    /// Standard deviation of the converged bias estimate during motion, °/s. Default 0.1.
    pub bias_sigma_motion: f64,
    /// Factor by which the bias uncertainty about the vertical axis is forgotten more slowly in motion. Default
    /// 1e-4.
    pub bias_vertical_forgetting_factor: f64,
    /// Standard deviation of the converged bias estimate at rest, °/s. Default 0.03.
    pub bias_sigma_rest: f64,
    /// Time the sensor must be steady before rest is detected, s. Default 1.5.
    pub rest_min_t: f64,
    /// Time constant of the low-pass filters of rest detection, s. Default 0.5.
    pub rest_filter_tau: f64,
    /// Rest threshold on the gyroscope's deviation from its low-passed value, °/s. Default 2.
    pub rest_th_gyr: f64,
    /// Rest threshold on the accelerometer's deviation from its low-passed value, m/s². Default 0.5.
    pub rest_th_acc: f64,
    /// Time constant of the low-pass of the magnetic norm and dip (disturbance detection), s; 0 disables it.
    /// Default 0.05.
    pub mag_current_tau: f64,
    /// Time constant of the learned magnetic reference norm and dip, s. Default 20.
    pub mag_ref_tau: f64,
    /// Relative norm threshold of disturbance detection. Default 0.1.
    pub mag_norm_th: f64,
    /// Dip-angle threshold of disturbance detection, degrees. Default 10.
    pub mag_dip_th: f64,
    /// Time a new, steady field must be seen (during motion) before it is accepted as the reference, s. Default 20.
    pub mag_new_time: f64,
    /// The same for the first reference, s. Default 5.
    pub mag_new_first_time: f64,
    /// Angular rate above which the time of `mag_new_time` counts, °/s. Default 20.
    pub mag_new_min_gyr: f64,
    /// Time the field must agree with the reference before the disturbance is over, s. Default 0.5.
    pub mag_min_undisturbed_time: f64,
    /// Longest time the heading correction is paused in a disturbance, s. Default 60.
    pub mag_max_rejection_time: f64,
    /// Factor by which the heading gain is reduced after `mag_max_rejection_time`, and by which rejection time is
    /// regained when undisturbed. Default 2.
    pub mag_rejection_factor: f64,
}

impl Default for VqfParams {
    fn default() -> Self {
        VqfParams {
            tau_acc: 3.0,
            tau_mag: 9.0,
            motion_bias_est_enabled: true,
            rest_bias_est_enabled: true,
            mag_dist_rejection_enabled: true,
            bias_sigma_init: 0.5,
            bias_forgetting_time: 100.0,
            bias_clip: 2.0,
            bias_sigma_motion: 0.1,
            bias_vertical_forgetting_factor: 0.0001,
            bias_sigma_rest: 0.03,
            rest_min_t: 1.5,
            rest_filter_tau: 0.5,
            rest_th_gyr: 2.0,
            rest_th_acc: 0.5,
            mag_current_tau: 0.05,
            mag_ref_tau: 20.0,
            mag_norm_th: 0.1,
            mag_dip_th: 10.0,
            mag_new_time: 20.0,
            mag_new_first_time: 5.0,
            mag_new_min_gyr: 20.0,
            mag_min_undisturbed_time: 0.5,
            mag_max_rejection_time: 60.0,
            mag_rejection_factor: 2.0,
        }
    }
}

impl VqfParams {
    /// Checks that every parameter is finite, the filter time constants (`tau_acc`, `rest_filter_tau`) and the
    /// bias standard deviations and forgetting time positive, and the others non-negative (`tau_mag` may be
    /// negative: no heading correction; 0: no filtering).
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("tau_acc", self.tau_acc),
            ("rest_filter_tau", self.rest_filter_tau),
            ("bias_sigma_init", self.bias_sigma_init),
            ("bias_forgetting_time", self.bias_forgetting_time),
            ("bias_sigma_motion", self.bias_sigma_motion),
            ("bias_sigma_rest", self.bias_sigma_rest),
            ("mag_rejection_factor", self.mag_rejection_factor),
        ];
        for (name, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::invalid(format!("VQF parameter {name}"), format!("must be positive, found {v}")));
            }
        }
        let non_negative = [
            ("bias_clip", self.bias_clip),
            ("bias_vertical_forgetting_factor", self.bias_vertical_forgetting_factor),
            ("rest_min_t", self.rest_min_t),
            ("rest_th_gyr", self.rest_th_gyr),
            ("rest_th_acc", self.rest_th_acc),
            ("mag_current_tau", self.mag_current_tau),
            ("mag_ref_tau", self.mag_ref_tau),
            ("mag_norm_th", self.mag_norm_th),
            ("mag_dip_th", self.mag_dip_th),
            ("mag_new_time", self.mag_new_time),
            ("mag_new_first_time", self.mag_new_first_time),
            ("mag_new_min_gyr", self.mag_new_min_gyr),
            ("mag_min_undisturbed_time", self.mag_min_undisturbed_time),
            ("mag_max_rejection_time", self.mag_max_rejection_time),
        ];
        for (name, v) in non_negative {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(Error::invalid(
                    format!("VQF parameter {name}"),
                    format!("must be finite and non-negative, found {v}"),
                ));
            }
        }
        if !self.tau_mag.is_finite() {
            return Err(Error::invalid("VQF parameter tau_mag", format!("must be finite, found {}", self.tau_mag)));
        }
        Ok(())
    }
}

/// First-order gain of a time constant: 1 − exp(−ts/τ); 1 for τ = 0 (no filtering), 0 for τ < 0 (no update).
fn gain_from_tau(tau: f64, ts: f64) -> f64 {
    if tau < 0.0 {
        0.0
    } else if tau == 0.0 {
        1.0
    } else {
        1.0 - (-ts / tau).exp()
    }
}

/// Second-order Butterworth low-pass as a transposed direct-form II filter (a0 = 1), with the cutoff chosen so
/// that the non-oscillating part of the step response has time constant τ: fc = √2 / (2π τ).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Butter2 {
    b: [f64; 3],
    a: [f64; 2],
}

impl Butter2 {
    fn new(tau: f64, ts: f64) -> Self {
        let fc = SQRT_2 / (2.0 * PI) / tau;
        let c = (PI * fc * ts).tan();
        let d = c * c + SQRT_2 * c + 1.0;
        let b0 = c * c / d;
        Butter2 { b: [b0, 2.0 * b0, b0], a: [2.0 * (c * c - 1.0) / d, (1.0 - SQRT_2 * c + c * c) / d] }
    }

    /// The state of a filter that has seen the constant input x0 forever (as scipy's `lfilter_zi`).
    fn steady_state(&self, x0: f64) -> [f64; 2] {
        [x0 * (1.0 - self.b[0]), x0 * (self.b[2] - self.a[1])]
    }

    fn step(&self, x: f64, s: &mut [f64; 2]) -> f64 {
        let y = self.b[0] * x + s[0];
        s[0] = self.b[1] * x - self.a[0] * y + s[1];
        s[1] = self.b[2] * x - self.a[1] * y;
        y
    }
}

/// A vector low-pass: for the first τ of samples it outputs the running mean of its input, then starts the
/// Butterworth filter in the steady state of that mean (so that no single first sample dominates).
#[derive(Clone, Copy, Debug, PartialEq)]
enum LowPass<const N: usize> {
    Averaging { count: f64, sum: [f64; N] },
    Running([[f64; 2]; N]),
}

impl<const N: usize> LowPass<N> {
    const FRESH: Self = LowPass::Averaging { count: 0.0, sum: [0.0; N] };

    fn filter(&mut self, x: &[f64; N], tau: f64, ts: f64, f: &Butter2) -> [f64; N] {
        let mut out = [0.0; N];
        match self {
            LowPass::Averaging { count, sum } => {
                *count += 1.0;
                for i in 0..N {
                    sum[i] += x[i];
                    out[i] = sum[i] / *count;
                }
                if *count * ts >= tau {
                    *self = LowPass::Running(out.map(|o| f.steady_state(o)));
                }
            }
            LowPass::Running(states) => {
                for i in 0..N {
                    out[i] = f.step(x[i], &mut states[i]);
                }
            }
        }
        out
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Coefficients {
    ts: f64,
    acc_lp: Butter2,
    k_mag: f64,
    bias_p0: f64,
    bias_v: f64,
    bias_motion_w: f64,
    bias_vertical_w: f64,
    bias_rest_w: f64,
    rest_lp: Butter2,
    k_mag_ref: f64,
    mag_norm_dip_lp: Option<Butter2>,
}

impl Coefficients {
    fn new(p: &VqfParams, ts: f64) -> Self {
        // The bias covariance is kept in (0.01 °/s)², as in the reference implementation.
        let bias_v = (0.1 * 100.0f64).powi(2) * ts / p.bias_forgetting_time;
        let p_motion = (p.bias_sigma_motion * 100.0).powi(2);
        let bias_motion_w = p_motion * p_motion / bias_v + p_motion;
        let p_rest = (p.bias_sigma_rest * 100.0).powi(2);
        Coefficients {
            ts,
            acc_lp: Butter2::new(p.tau_acc, ts),
            k_mag: gain_from_tau(p.tau_mag, ts),
            bias_p0: (p.bias_sigma_init * 100.0).powi(2),
            bias_v,
            bias_motion_w,
            bias_vertical_w: bias_motion_w / p.bias_vertical_forgetting_factor.max(1e-10),
            bias_rest_w: p_rest * p_rest / bias_v + p_rest,
            rest_lp: Butter2::new(p.rest_filter_tau, ts),
            k_mag_ref: gain_from_tau(p.mag_ref_tau, ts),
            mag_norm_dip_lp: (p.mag_current_tau > 0.0).then(|| Butter2::new(p.mag_current_tau, ts)),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct State {
    gyr_quat: Quat,
    acc_quat: Quat,
    delta: f64,
    rest_detected: bool,
    mag_dist_detected: bool,
    acc_lp: LowPass<3>,
    k_mag_init: f64,
    bias: Vec3,
    /// Bias covariance, (0.01 °/s)², row-major.
    bias_p: Mat3,
    motion_bias_r_lp: LowPass<9>,
    motion_bias_bias_lp: LowPass<2>,
    rest_t: f64,
    rest_last_gyr_lp: Vec3,
    rest_gyr_lp: LowPass<3>,
    rest_acc_lp: LowPass<3>,
    mag_ref_norm: f64,
    mag_ref_dip: f64,
    mag_undisturbed_t: f64,
    mag_reject_t: f64,
    mag_candidate_norm: f64,
    mag_candidate_dip: f64,
    mag_candidate_t: f64,
    mag_norm_dip_lp: LowPass<2>,
}

impl State {
    fn new(p: &VqfParams, c: &Coefficients) -> Self {
        State {
            gyr_quat: quat::IDENTITY,
            acc_quat: quat::IDENTITY,
            delta: 0.0,
            rest_detected: false,
            mag_dist_detected: true,
            acc_lp: LowPass::FRESH,
            k_mag_init: 1.0,
            bias: [0.0; 3],
            bias_p: quat::scaled_identity(c.bias_p0),
            motion_bias_r_lp: LowPass::FRESH,
            motion_bias_bias_lp: LowPass::FRESH,
            rest_t: 0.0,
            rest_last_gyr_lp: [0.0; 3],
            rest_gyr_lp: LowPass::FRESH,
            rest_acc_lp: LowPass::FRESH,
            mag_ref_norm: 0.0,
            mag_ref_dip: 0.0,
            mag_undisturbed_t: 0.0,
            mag_reject_t: p.mag_max_rejection_time,
            mag_candidate_norm: -1.0,
            mag_candidate_dip: 0.0,
            mag_candidate_t: 0.0,
            mag_norm_dip_lp: LowPass::FRESH,
        }
    }
}

/// The real-time VQF: feed it one sample at a time with [`Vqf::update`] and read the orientation after each.
/// Gyroscope, accelerometer and magnetometer share one sample period (the case of every dynid recording).
#[derive(Clone, Debug, PartialEq)]
pub struct Vqf {
    params: VqfParams,
    coeffs: Coefficients,
    state: State,
}

impl Vqf {
    /// A filter at sample period `ts` (s, positive and finite), in its initial state (identity orientation, zero
    /// bias of standard deviation `bias_sigma_init`).
    pub fn new(params: VqfParams, ts: f64) -> Result<Self> {
        params.validate()?;
        if !(ts > 0.0 && ts.is_finite()) {
            return Err(Error::invalid("VQF sample period", format!("must be positive and finite, found {ts} s")));
        }
        let coeffs = Coefficients::new(&params, ts);
        let state = State::new(&params, &coeffs);
        Ok(Vqf { params, coeffs, state })
    }

    /// The parameters.
    pub fn params(&self) -> &VqfParams {
        &self.params
    }

    /// Back to the initial state (the parameters stay).
    pub fn reset(&mut self) {
        self.state = State::new(&self.params, &self.coeffs);
    }

    /// One sample: gyroscope (rad/s), accelerometer (m/s²) and, for 9D, magnetometer (any unit), sensor frame.
    pub fn update(&mut self, gyr: &[f64; 3], acc: &[f64; 3], mag: Option<&[f64; 3]>) {
        self.update_gyr(gyr);
        self.update_acc(acc);
        if let Some(m) = mag {
            self.update_mag(m);
        }
    }

    /// The gyroscope step: rest detection on the gyroscope and strapdown integration of the bias-corrected rate.
    pub fn update_gyr(&mut self, gyr: &[f64; 3]) {
        let (p, c, s) = (&self.params, &self.coeffs, &mut self.state);
        if p.rest_bias_est_enabled || p.mag_dist_rejection_enabled {
            s.rest_last_gyr_lp = s.rest_gyr_lp.filter(gyr, p.rest_filter_tau, c.ts, &c.rest_lp);
            let dev = sq(gyr[0] - s.rest_last_gyr_lp[0])
                + sq(gyr[1] - s.rest_last_gyr_lp[1])
                + sq(gyr[2] - s.rest_last_gyr_lp[2]);
            let clip = p.bias_clip * DEG;
            if dev >= sq(p.rest_th_gyr * DEG) || s.rest_last_gyr_lp.iter().any(|g| g.abs() > clip) {
                s.rest_t = 0.0;
                s.rest_detected = false;
            }
        }
        let w = [gyr[0] - s.bias[0], gyr[1] - s.bias[1], gyr[2] - s.bias[2]];
        let rate = quat::norm3(&w);
        if rate > f64::EPSILON {
            s.gyr_quat = quat::normalized4(&quat::mul(&s.gyr_quat, &rotation_step(&w, rate, c.ts)));
        }
    }

    /// The accelerometer step: rest detection on the accelerometer, inclination correction and bias estimation.
    /// An all-zero sample is skipped.
    pub fn update_acc(&mut self, acc: &[f64; 3]) {
        if acc.iter().all(|&a| a == 0.0) {
            return;
        }
        let (p, c, s) = (&self.params, &self.coeffs, &mut self.state);
        if p.rest_bias_est_enabled {
            let lp = s.rest_acc_lp.filter(acc, p.rest_filter_tau, c.ts, &c.rest_lp);
            let dev = sq(acc[0] - lp[0]) + sq(acc[1] - lp[1]) + sq(acc[2] - lp[2]);
            if dev >= sq(p.rest_th_acc) {
                s.rest_t = 0.0;
                s.rest_detected = false;
            } else {
                s.rest_t += c.ts;
                if s.rest_t >= p.rest_min_t {
                    s.rest_detected = true;
                }
            }
        }

        // Low-pass in the gyroscope-integrated frame, then into the 6D earth frame.
        let acc_i = quat::rotate(&s.gyr_quat, acc);
        let acc_lp = s.acc_lp.filter(&acc_i, p.tau_acc, c.ts, &c.acc_lp);
        let acc_earth = quat::normalized3(&quat::rotate(&s.acc_quat, &acc_lp));
        s.acc_quat = quat::normalized4(&quat::mul(&inclination_correction(&acc_earth), &s.acc_quat));

        if !(p.motion_bias_est_enabled || p.rest_bias_est_enabled) {
            return;
        }
        let clip = p.bias_clip * DEG;
        let r = quat::matrix(&quat::mul(&s.acc_quat, &s.gyr_quat));
        let rb = quat::mat_vec(&r, &s.bias);
        let r_lp = s.motion_bias_r_lp.filter(&r, p.tau_acc, c.ts, &c.acc_lp);
        let rb_lp = s.motion_bias_bias_lp.filter(&[rb[0], rb[1]], p.tau_acc, c.ts, &c.acc_lp);

        // Measurement model y = H b + noise: at rest the low-passed gyroscope (H = I); in motion the rate that
        // the inclination correction implies, in earth x and y (H = low-passed R), and no information about the
        // vertical component.
        let update = if s.rest_detected && p.rest_bias_est_enabled {
            let e = [
                s.rest_last_gyr_lp[0] - s.bias[0],
                s.rest_last_gyr_lp[1] - s.bias[1],
                s.rest_last_gyr_lp[2] - s.bias[2],
            ];
            Some((e, quat::scaled_identity(1.0), [c.bias_rest_w; 3]))
        } else if p.motion_bias_est_enabled {
            let hb = quat::mat_vec(&r_lp, &s.bias);
            let e = [-acc_earth[1] / c.ts + rb_lp[0] - hb[0], acc_earth[0] / c.ts + rb_lp[1] - hb[1], -hb[2]];
            Some((e, r_lp, [c.bias_motion_w, c.bias_motion_w, c.bias_vertical_w]))
        } else {
            None
        };

        // Kalman filter: the prediction (P += V) happens on every sample, with or without a measurement.
        for i in [0, 4, 8] {
            if s.bias_p[i] < c.bias_p0 {
                s.bias_p[i] += c.bias_v;
            }
        }
        if let Some((e, h, w)) = update {
            let e = e.map(|x| x.clamp(-clip, clip));
            let ph_t = quat::mat_mul(&s.bias_p, &quat::transpose(&h));
            let mut sm = quat::mat_mul(&h, &ph_t);
            sm[0] += w[0];
            sm[4] += w[1];
            sm[8] += w[2];
            let sm_inv = quat::mat_inv(&sm).unwrap_or([0.0; 9]);
            let k = quat::mat_mul(&ph_t, &sm_inv);
            let ke = quat::mat_vec(&k, &e);
            for i in 0..3 {
                s.bias[i] += ke[i];
            }
            let khp = quat::mat_mul(&quat::mat_mul(&k, &h), &s.bias_p);
            for i in 0..9 {
                s.bias_p[i] -= khp[i];
            }
            s.bias = s.bias.map(|b| b.clamp(-clip, clip));
        }
    }

    /// The magnetometer step: disturbance detection and heading correction. An all-zero sample is skipped.
    pub fn update_mag(&mut self, mag: &[f64; 3]) {
        if mag.iter().all(|&m| m == 0.0) {
            return;
        }
        let (p, c, s) = (&self.params, &self.coeffs, &mut self.state);
        let mag_earth = quat::rotate(&quat::mul(&s.acc_quat, &s.gyr_quat), mag);

        if p.mag_dist_rejection_enabled {
            let norm = quat::norm3(&mag_earth);
            let mut norm_dip = [norm, -(mag_earth[2] / norm).asin()];
            if let Some(lp) = &c.mag_norm_dip_lp {
                norm_dip = s.mag_norm_dip_lp.filter(&norm_dip, p.mag_current_tau, c.ts, lp);
            }
            let dip_th = p.mag_dip_th * DEG;
            if (norm_dip[0] - s.mag_ref_norm).abs() < p.mag_norm_th * s.mag_ref_norm
                && (norm_dip[1] - s.mag_ref_dip).abs() < dip_th
            {
                s.mag_undisturbed_t += c.ts;
                if s.mag_undisturbed_t >= p.mag_min_undisturbed_time {
                    s.mag_dist_detected = false;
                    s.mag_ref_norm += c.k_mag_ref * (norm_dip[0] - s.mag_ref_norm);
                    s.mag_ref_dip += c.k_mag_ref * (norm_dip[1] - s.mag_ref_dip);
                }
            } else {
                s.mag_undisturbed_t = 0.0;
                s.mag_dist_detected = true;
            }

            // A new field that stays steady (while the sensor moves) becomes the reference.
            if (norm_dip[0] - s.mag_candidate_norm).abs() < p.mag_norm_th * s.mag_candidate_norm
                && (norm_dip[1] - s.mag_candidate_dip).abs() < dip_th
            {
                if quat::norm3(&s.rest_last_gyr_lp) >= p.mag_new_min_gyr * DEG {
                    s.mag_candidate_t += c.ts;
                }
                s.mag_candidate_norm += c.k_mag_ref * (norm_dip[0] - s.mag_candidate_norm);
                s.mag_candidate_dip += c.k_mag_ref * (norm_dip[1] - s.mag_candidate_dip);
                if s.mag_dist_detected
                    && (s.mag_candidate_t >= p.mag_new_time
                        || (s.mag_ref_norm == 0.0 && s.mag_candidate_t >= p.mag_new_first_time))
                {
                    s.mag_ref_norm = s.mag_candidate_norm;
                    s.mag_ref_dip = s.mag_candidate_dip;
                    s.mag_dist_detected = false;
                    s.mag_undisturbed_t = p.mag_min_undisturbed_time;
                }
            } else {
                s.mag_candidate_t = 0.0;
                s.mag_candidate_norm = norm_dip[0];
                s.mag_candidate_dip = norm_dip[1];
            }
        }

        let disagreement = quat::wrap_once(mag_earth[0].atan2(mag_earth[1]) - s.delta);
        let mut k = c.k_mag;
        if p.mag_dist_rejection_enabled {
            if s.mag_dist_detected {
                if s.mag_reject_t <= p.mag_max_rejection_time {
                    s.mag_reject_t += c.ts;
                    k = 0.0;
                } else {
                    k /= p.mag_rejection_factor;
                }
            } else {
                s.mag_reject_t = (s.mag_reject_t - p.mag_rejection_factor * c.ts).max(0.0);
            }
        }
        k = initial_heading_gain(k, &mut s.k_mag_init, p.tau_mag, c.ts);
        s.delta = quat::wrap_once(s.delta + k * disagreement);
    }

    /// The gyroscope-only orientation `q_gyr` (from the identity; it drifts).
    pub fn quat_3d(&self) -> [f64; 4] {
        self.state.gyr_quat
    }

    /// The 6D orientation (gyroscope + accelerometer): z-up earth frame of arbitrary heading.
    pub fn quat_6d(&self) -> [f64; 4] {
        quat::mul(&self.state.acc_quat, &self.state.gyr_quat)
    }

    /// The 9D orientation (with the heading correction): ENU earth frame once the magnetometer has been used.
    pub fn quat_9d(&self) -> [f64; 4] {
        quat::apply_heading(&self.quat_6d(), self.state.delta)
    }

    /// The heading correction δ, rad in [−π, π]: `quat_9d = rot_z(δ) ⊗ quat_6d`.
    pub fn delta(&self) -> f64 {
        self.state.delta
    }

    /// The gyroscope bias estimate (rad/s, sensor frame) and an upper bound of its standard deviation (rad/s; the
    /// square root of the bias covariance's largest absolute row sum, at most `bias_sigma_init`).
    pub fn bias_estimate(&self) -> ([f64; 3], f64) {
        (self.state.bias, bias_sigma(&self.state.bias_p, self.coeffs.bias_p0))
    }

    /// Whether the sensor is at rest (gyroscope and accelerometer steady for `rest_min_t`).
    pub fn rest_detected(&self) -> bool {
        self.state.rest_detected
    }

    /// Whether the magnetic field is disturbed (true until a reference field has been learned).
    pub fn mag_dist_detected(&self) -> bool {
        self.state.mag_dist_detected
    }
}

#[inline]
fn sq(x: f64) -> f64 {
    x * x
}

/// The rotation of rate `w` (rad/s, |w| = `rate` > 0) over `ts` seconds.
#[inline]
fn rotation_step(w: &Vec3, rate: f64, ts: f64) -> Quat {
    let (sin, cos) = (rate * ts / 2.0).sin_cos();
    let s = sin / rate;
    [cos, s * w[0], s * w[1], s * w[2]]
}

/// The smallest rotation that takes the unit vector `a` (earth frame) to the vertical (0, 0, 1); a half turn
/// about x when `a` points (within 1e-4°) straight down.
#[inline]
fn inclination_correction(a: &Vec3) -> Quat {
    let w = ((a[2] + 1.0) / 2.0).sqrt();
    if w > 1e-6 { [w, 0.5 * a[1] / w, -0.5 * a[0] / w, 0.0] } else { [0.0, 1.0, 0.0, 0.0] }
}

/// The heading gain k, raised to 1/n for the n-th magnetometer sample while 1/n > ts/τ, so that the first
/// samples converge fast (a running mean) instead of waiting for τ.
#[inline]
fn initial_heading_gain(k: f64, k_init: &mut f64, tau_mag: f64, ts: f64) -> f64 {
    if *k_init == 0.0 {
        return k;
    }
    let k = k.max(*k_init);
    *k_init /= *k_init + 1.0;
    if *k_init * tau_mag < ts {
        *k_init = 0.0;
    }
    k
}

/// √(largest absolute row sum of P, at most p0), converted from 0.01 °/s to rad/s (Gershgorin: an upper bound of
/// the largest eigenvalue's square root).
fn bias_sigma(p: &Mat3, p0: f64) -> f64 {
    let rows = [0, 3, 6].map(|i| p[i].abs() + p[i + 1].abs() + p[i + 2].abs());
    rows[0].max(rows[1]).max(rows[2]).min(p0).sqrt() * (DEG / 100.0)
}

/// What VQF estimated at every sample.
#[derive(Clone, Debug, PartialEq)]
pub struct VqfOutput {
    /// 6D orientation (z-up earth frame, arbitrary heading), sensor-to-earth, (w, x, y, z).
    pub quat_6d: Vec<[f64; 4]>,
    /// 9D orientation (ENU earth frame), when a magnetometer was given.
    pub quat_9d: Option<Vec<[f64; 4]>>,
    /// Heading correction δ, rad (zero without a magnetometer).
    pub delta: Vec<f64>,
    /// Gyroscope bias estimate, rad/s, sensor frame.
    pub bias: Vec<[f64; 3]>,
    /// Upper bound of the bias estimate's standard deviation, rad/s.
    pub bias_sigma: Vec<f64>,
    /// Rest detected.
    pub rest: Vec<bool>,
    /// Magnetic disturbance detected (true throughout without a magnetometer).
    pub mag_dist: Vec<bool>,
}

/// Checks shapes and finiteness of batch inputs; returns the sample count.
fn check_batch(gyr: &[[f64; 3]], acc: &[[f64; 3]], mag: Option<&[[f64; 3]]>, ts: f64) -> Result<usize> {
    let n = gyr.len();
    if n == 0 {
        return Err(Error::invalid("VQF input", "no samples"));
    }
    if acc.len() != n {
        return Err(Error::shape("VQF accelerometer samples (one per gyroscope sample)", n, acc.len()));
    }
    if let Some(m) = mag
        && m.len() != n
    {
        return Err(Error::shape("VQF magnetometer samples (one per gyroscope sample)", n, m.len()));
    }
    for (what, data) in [("gyroscope", Some(gyr)), ("accelerometer", Some(acc)), ("magnetometer", mag)] {
        if let Some(d) = data
            && let Some(i) = d.iter().position(|v| !v.iter().all(|x| x.is_finite()))
        {
            return Err(Error::invalid(format!("VQF {what} sample {i}"), format!("{:?} is not finite", d[i])));
        }
    }
    if !(ts > 0.0 && ts.is_finite()) {
        return Err(Error::invalid("VQF sample period", format!("must be positive and finite, found {ts} s")));
    }
    Ok(n)
}

/// Runs the real-time [`Vqf`] over a recording (one `[x, y, z]` per sample, sensor frame; module docs for units)
/// and returns its estimates after each sample. Errors: no samples, lengths that differ, non-finite values, an
/// invalid sample period or parameter.
pub fn vqf_batch(
    gyr: &[[f64; 3]],
    acc: &[[f64; 3]],
    mag: Option<&[[f64; 3]]>,
    ts: f64,
    params: &VqfParams,
) -> Result<VqfOutput> {
    let n = check_batch(gyr, acc, mag, ts)?;
    let mut f = Vqf::new(*params, ts)?;
    let mut out = VqfOutput {
        quat_6d: Vec::with_capacity(n),
        quat_9d: mag.map(|_| Vec::with_capacity(n)),
        delta: Vec::with_capacity(n),
        bias: Vec::with_capacity(n),
        bias_sigma: Vec::with_capacity(n),
        rest: Vec::with_capacity(n),
        mag_dist: Vec::with_capacity(n),
    };
    for i in 0..n {
        f.update(&gyr[i], &acc[i], mag.map(|m| &m[i]));
        out.quat_6d.push(f.quat_6d());
        if let Some(q9) = &mut out.quat_9d {
            q9.push(f.quat_9d());
        }
        out.delta.push(f.delta());
        let (b, sigma) = f.bias_estimate();
        out.bias.push(b);
        out.bias_sigma.push(sigma);
        out.rest.push(f.rest_detected());
        out.mag_dist.push(f.mag_dist_detected());
    }
    Ok(out)
}

/// The offline (acausal) VQF over a whole recording (module docs, "Real-time against offline"); inputs and errors
/// as [`vqf_batch`].
pub fn offline_vqf(
    gyr: &[[f64; 3]],
    acc: &[[f64; 3]],
    mag: Option<&[[f64; 3]]>,
    ts: f64,
    params: &VqfParams,
) -> Result<VqfOutput> {
    let n = check_batch(gyr, acc, mag, ts)?;
    let mut f = Vqf::new(*params, ts)?;
    let p0 = f.coeffs.bias_p0;

    // Forward pass: rest, disturbance, bias and its information matrix P⁻¹.
    let mut rest = Vec::with_capacity(n);
    let mut mag_dist = Vec::with_capacity(n);
    let mut bias = Vec::with_capacity(n);
    let mut info = Vec::with_capacity(n);
    for i in 0..n {
        f.update(&gyr[i], &acc[i], mag.map(|m| &m[i]));
        rest.push(f.rest_detected());
        mag_dist.push(f.mag_dist_detected());
        bias.push(f.state.bias);
        info.push(quat::mat_inv(&f.state.bias_p).unwrap_or([0.0; 9]));
    }

    // Backward pass on the time-reversed recording, whose gyroscope (and so bias) has the opposite sign; the two
    // estimates are fused as b = (P₁⁻¹ + P₂⁻¹)⁻¹ (P₁⁻¹ b₁ − P₂⁻¹ b₂).
    f.reset();
    let mut bias_sigma = vec![0.0; n];
    for i in (0..n).rev() {
        let g = gyr[i].map(|x| -x);
        f.update(&g, &acc[i], mag.map(|m| &m[i]));
        rest[i] = rest[i] || f.rest_detected();
        mag_dist[i] = mag_dist[i] && f.mag_dist_detected();
        let info2 = quat::mat_inv(&f.state.bias_p).unwrap_or([0.0; 9]);
        let a = quat::mat_vec(&info[i], &bias[i]);
        let b = quat::mat_vec(&info2, &f.state.bias);
        let mut sum = info[i];
        for j in 0..9 {
            sum[j] += info2[j];
        }
        let cov = quat::mat_inv(&sum).unwrap_or([0.0; 9]);
        bias[i] = quat::mat_vec(&cov, &[a[0] - b[0], a[1] - b[1], a[2] - b[2]]);
        bias_sigma[i] = self::bias_sigma(&cov, p0);
    }

    // Strapdown integration with the fused bias.
    let mut quat_3d = Vec::with_capacity(n);
    let mut q = quat::IDENTITY;
    for i in 0..n {
        let w = [gyr[i][0] - bias[i][0], gyr[i][1] - bias[i][1], gyr[i][2] - bias[i][2]];
        let rate = quat::norm3(&w);
        if rate > f64::EPSILON {
            q = quat::normalized4(&quat::mul(&q, &rotation_step(&w, rate, ts)));
        }
        quat_3d.push(q);
    }

    // Accelerometer in the integrated frame, low-passed forward (with the averaging start) and backward.
    let lp = Butter2::new(params.tau_acc, ts);
    let mut acc_i: Vec<Vec3> = (0..n).map(|i| quat::rotate(&quat_3d[i], &acc[i])).collect();
    let mut fwd = LowPass::<3>::FRESH;
    for a in acc_i.iter_mut() {
        *a = fwd.filter(a, params.tau_acc, ts, &lp);
    }
    let mut bwd = LowPass::Running(acc_i[n - 1].map(|x| lp.steady_state(x)));
    for a in acc_i.iter_mut().rev() {
        *a = bwd.filter(a, params.tau_acc, ts, &lp);
    }

    // Inclination correction.
    let mut acc_quat = quat::IDENTITY;
    let mut quat_6d = Vec::with_capacity(n);
    for i in 0..n {
        let a = quat::normalized3(&quat::rotate(&acc_quat, &acc_i[i]));
        acc_quat = quat::normalized4(&quat::mul(&inclination_correction(&a), &acc_quat));
        quat_6d.push(quat::mul(&acc_quat, &quat_3d[i]));
    }

    // Heading correction, filtered forward then backward.
    let (delta, quat_9d) = match mag {
        None => (vec![0.0; n], None),
        Some(m) => {
            let mut delta: Vec<f64> = (0..n)
                .map(|i| {
                    let e = quat::rotate(&quat_6d[i], &m[i]);
                    e[0].atan2(e[1])
                })
                .collect();
            filter_delta(&mut delta, &mag_dist, ts, params, false);
            filter_delta(&mut delta, &mag_dist, ts, params, true);
            let q9 = (0..n).map(|i| quat::apply_heading(&quat_6d[i], delta[i])).collect();
            (delta, Some(q9))
        }
    };
    Ok(VqfOutput { quat_6d, quat_9d, delta, bias, bias_sigma, rest, mag_dist })
}

/// The offline heading filter: the first-order filter of the real-time filter's heading correction over the
/// measured headings `delta` (in place), in one direction, with the same rejection and fast start.
fn filter_delta(delta: &mut [f64], mag_dist: &[bool], ts: f64, p: &VqfParams, backward: bool) {
    let n = delta.len();
    let mut d = if backward { delta[n - 1] } else { delta[0] };
    let k_mag = gain_from_tau(p.tau_mag, ts);
    let mut k_init = 1.0;
    let mut reject_t = 0.0;
    for i in 0..n {
        let j = if backward { n - 1 - i } else { i };
        let disagreement = quat::wrap_once(delta[j] - d);
        let mut k = k_mag;
        if p.mag_dist_rejection_enabled {
            if mag_dist[j] {
                if reject_t <= p.mag_max_rejection_time {
                    reject_t += ts;
                    k = 0.0;
                } else {
                    k /= p.mag_rejection_factor;
                }
            } else {
                reject_t = (reject_t - p.mag_rejection_factor * ts).max(0.0);
            }
        }
        k = initial_heading_gain(k, &mut k_init, p.tau_mag, ts);
        d = quat::wrap_once(d + k * disagreement);
        delta[j] = d;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn butterworth_has_unit_dc_gain_and_matches_the_reference_coefficients() {
        // The reference implementation's coefficients for tau = 3 s at 100 Hz (vqf 2.1.2, `VQF(0.01).coeffs`).
        let f = Butter2::new(3.0, 0.01);
        assert!((f.b[0] - 5.537088374607681e-06).abs() < 1e-18);
        assert!((f.a[0] + 1.9933333579016177).abs() < 1e-15);
        assert!((f.a[1] - 0.9933555062551163).abs() < 1e-15);
        let dc = (f.b[0] + f.b[1] + f.b[2]) / (1.0 + f.a[0] + f.a[1]);
        assert!((dc - 1.0).abs() < 1e-9);
        let mut s = f.steady_state(2.5);
        assert!((f.step(2.5, &mut s) - 2.5).abs() < 1e-12);
    }

    #[test]
    fn coefficients_match_the_reference() {
        let c = Coefficients::new(&VqfParams::default(), 0.01);
        assert_eq!(c.bias_p0, 2500.0);
        assert!((c.bias_v - 0.01).abs() < 1e-15);
        assert!((c.bias_motion_w - 1000100.0).abs() < 1e-6);
        assert!((c.bias_vertical_w - 10001000000.0).abs() < 1e-2);
        assert!((c.bias_rest_w - 8109.0).abs() < 1e-9);
        assert!((c.k_mag - 0.0011104940557207232).abs() < 1e-15);
        assert!((c.k_mag_ref - 0.000499875020830709).abs() < 1e-15);
    }

    #[test]
    fn invalid_inputs_are_errors() {
        assert!(Vqf::new(VqfParams::default(), 0.0).is_err());
        assert!(Vqf::new(VqfParams { tau_acc: f64::NAN, ..Default::default() }, 0.01).is_err());
        let g = [[0.0; 3]; 3];
        assert!(vqf_batch(&g, &g[..2], None, 0.01, &VqfParams::default()).is_err());
        let bad = [[0.0, f64::NAN, 0.0]; 3];
        assert!(offline_vqf(&g, &bad, None, 0.01, &VqfParams::default()).is_err());
        assert!(offline_vqf(&[], &[], None, 0.01, &VqfParams::default()).is_err());
    }
}
