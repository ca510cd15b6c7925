//! Madgwick's gradient-descent orientation filter (S. O. H. Madgwick, A. J. L. Harrison, R. Vaidyanathan,
//! "Estimation of IMU and MARG orientation using a gradient descent algorithm", IEEE ICORR 2011; and Madgwick's
//! 2010 report), 6D (gyroscope + accelerometer) and 9D (+ magnetometer), in `f64`.
//!
//! Each sample, the quaternion rate of the gyroscope, ½ q ⊗ (0, ω), is corrected by −β ∇f/|∇f|, one normalised
//! gradient step on the misfit f(q) between the measured directions (accelerometer; magnetometer) and the
//! earth-frame references (gravity; the magnetic field) seen from the sensor, and integrated with one Euler step
//! of period `ts`, then renormalised (a gradient of norm below 1e-12, an estimate that agrees with the
//! measurements to rounding, gives no correction). Because the step is normalised, the estimate never settles
//! exactly: at rest it chatters about the measured inclination by about β·ts rad. The magnetic reference is the measured field brought into the earth frame
//! with its horizontal part turned to magnetic north, (|h_xy|, 0, h_z) with h = R(q) m, so the magnetometer only
//! corrects the heading and the dip angle need not be known.
//!
//! ## Frames
//! The paper's earth frame has x along magnetic north and z up (NWU); this implementation keeps that frame
//! inside and converts at the boundary, so that [`Madgwick::quaternion`] and [`Madgwick::new`]'s initial
//! orientation are in the **ENU** frame (x east, y north, z up) of the rest of dynid's IMU code and of VQF:
//! q_ENU = rot_z(90°) ⊗ q_NWU. Without a magnetometer the heading is not observed and stays where the initial
//! orientation put it. The quaternion maps sensor coordinates to earth coordinates, (w, x, y, z).
//!
//! ## The published C implementation
//! Madgwick's widely copied C code (used, for example, by the BROAD benchmark's case study) computes the
//! magnetic reference at half its size (`_2bx = sqrt(hx² + hy²)` where the equations give b_x = that), which
//! changes the relative weight of magnetometer and accelerometer in the gradient. [`MadgwickParams::
//! halved_magnetic_reference`] reproduces it, to compare with figures obtained with that code; the default
//! follows the paper.

use super::quat::{self, Quat, Vec3};
use crate::{Error, Result};

/// Gradients below this norm give no correction: the estimate then agrees with the measurements to rounding, and
/// normalising the gradient would turn rounding noise into a full step of β·ts in a random direction (what
/// happens at the first sample when the initial orientation is taken from that sample).
const GRADIENT_FLOOR: f64 = 1e-12;

/// rot_z(90°): the NWU earth frame (inside the filter) to ENU.
const NWU_TO_ENU: Quat = [std::f64::consts::FRAC_1_SQRT_2, 0.0, 0.0, std::f64::consts::FRAC_1_SQRT_2];

/// The parameters of [`Madgwick`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MadgwickParams {
    /// The gain β, rad/s: the rate at which the gradient step turns the estimate (the paper relates it to the
    /// gyroscope's measurement error, β = √(3/4) ω̃). Default 0.1, the reference code's; the BROAD benchmark's
    /// best common value over its 39 trials is 0.12 (at 286 Hz).
    pub beta: f64,
    /// Use the magnetic reference at half its size, as Madgwick's C code does (module docs). Default false.
    pub halved_magnetic_reference: bool,
}

impl Default for MadgwickParams {
    fn default() -> Self {
        MadgwickParams { beta: 0.1, halved_magnetic_reference: false }
    }
}

/// Madgwick's filter; feed it one sample at a time with [`Madgwick::update`].
#[derive(Clone, Debug, PartialEq)]
pub struct Madgwick {
    params: MadgwickParams,
    ts: f64,
    /// Sensor-to-earth orientation in the NWU frame.
    q: Quat,
}

impl Madgwick {
    /// A filter at sample period `ts` (s) starting at `initial` (sensor-to-ENU, (w, x, y, z), normalised here).
    /// Errors: β negative or not finite, `ts` not positive and finite, `initial` not finite or of zero norm.
    pub fn new(params: MadgwickParams, ts: f64, initial: [f64; 4]) -> Result<Self> {
        if !(params.beta >= 0.0 && params.beta.is_finite()) {
            return Err(Error::invalid(
                "Madgwick gain beta",
                format!("must be finite and >= 0, found {}", params.beta),
            ));
        }
        if !(ts > 0.0 && ts.is_finite()) {
            return Err(Error::invalid("Madgwick sample period", format!("must be positive and finite, found {ts} s")));
        }
        let q = super::orientation::check_unit_quaternion(&initial, "Madgwick initial orientation")?;
        Ok(Madgwick { params, ts, q: quat::mul(&quat::conj(&NWU_TO_ENU), &q) })
    }

    /// The orientation, sensor-to-ENU, (w, x, y, z).
    pub fn quaternion(&self) -> [f64; 4] {
        quat::mul(&NWU_TO_ENU, &self.q)
    }

    /// One sample: gyroscope (rad/s), accelerometer (m/s²) and, for 9D, magnetometer (any unit), sensor frame.
    /// An all-zero accelerometer sample gives a gyroscope-only step; an all-zero magnetometer sample a 6D step.
    pub fn update(&mut self, gyr: &[f64; 3], acc: &[f64; 3], mag: Option<&[f64; 3]>) {
        let q = self.q;
        let w = quat::mul(&q, &[0.0, gyr[0], gyr[1], gyr[2]]);
        let mut q_dot = w.map(|x| 0.5 * x);
        if !acc.iter().all(|&a| a == 0.0) {
            let a = quat::normalized3(acc);
            let m = mag.filter(|m| !m.iter().all(|&x| x == 0.0)).map(quat::normalized3);
            let s = self.gradient(&q, &a, m.as_ref());
            let n = quat::norm4(&s);
            if n > GRADIENT_FLOOR {
                for i in 0..4 {
                    q_dot[i] -= self.params.beta * s[i] / n;
                }
            }
        }
        let next = [0, 1, 2, 3].map(|i| q[i] + q_dot[i] * self.ts);
        self.q = quat::normalized4(&next);
    }

    /// ∇f = Jᵀ f for the gravity misfit and, with `m`, the magnetic misfit (unit vectors, sensor frame).
    fn gradient(&self, q: &Quat, a: &Vec3, m: Option<&Vec3>) -> Quat {
        let [q0, q1, q2, q3] = *q;
        // Gravity (0, 0, 1) seen from the sensor, minus the measurement, and its Jacobian.
        let f_g = [
            2.0 * (q1 * q3 - q0 * q2) - a[0],
            2.0 * (q0 * q1 + q2 * q3) - a[1],
            1.0 - 2.0 * (q1 * q1 + q2 * q2) - a[2],
        ];
        let j_g = [
            [-2.0 * q2, 2.0 * q3, -2.0 * q0, 2.0 * q1],
            [2.0 * q1, 2.0 * q0, 2.0 * q3, 2.0 * q2],
            [0.0, -4.0 * q1, -4.0 * q2, 0.0],
        ];
        let mut s = [0.0; 4];
        for r in 0..3 {
            for c in 0..4 {
                s[c] += j_g[r][c] * f_g[r];
            }
        }
        if let Some(m) = m {
            let h = quat::rotate(q, m);
            let (mut bx, mut bz) = ((h[0] * h[0] + h[1] * h[1]).sqrt(), h[2]);
            if self.params.halved_magnetic_reference {
                bx *= 0.5;
                bz *= 0.5;
            }
            let f_b = [
                2.0 * bx * (0.5 - q2 * q2 - q3 * q3) + 2.0 * bz * (q1 * q3 - q0 * q2) - m[0],
                2.0 * bx * (q1 * q2 - q0 * q3) + 2.0 * bz * (q0 * q1 + q2 * q3) - m[1],
                2.0 * bx * (q0 * q2 + q1 * q3) + 2.0 * bz * (0.5 - q1 * q1 - q2 * q2) - m[2],
            ];
            let j_b = [
                [-2.0 * bz * q2, 2.0 * bz * q3, -4.0 * bx * q2 - 2.0 * bz * q0, -4.0 * bx * q3 + 2.0 * bz * q1],
                [
                    -2.0 * bx * q3 + 2.0 * bz * q1,
                    2.0 * bx * q2 + 2.0 * bz * q0,
                    2.0 * bx * q1 + 2.0 * bz * q3,
                    -2.0 * bx * q0 + 2.0 * bz * q2,
                ],
                [2.0 * bx * q2, 2.0 * bx * q3 - 4.0 * bz * q1, 2.0 * bx * q0 - 4.0 * bz * q2, 2.0 * bx * q1],
            ];
            for r in 0..3 {
                for c in 0..4 {
                    s[c] += j_b[r][c] * f_b[r];
                }
            }
        }
        s
    }
}
