//! Mahony's explicit complementary filter (R. Mahony, T. Hamel, J.-M. Pflimlin, "Nonlinear complementary filters
//! on the special orthogonal group", IEEE Trans. Automatic Control 53(5), 2008), 6D and 9D, in `f64`, in the
//! quaternion form of Madgwick's implementation (the one the BROAD benchmark evaluated).
//!
//! Each sample, the measured directions v (accelerometer; magnetometer), normalised, are compared with the
//! directions v̂ that the estimate predicts (gravity; the magnetic reference (|h_xy|, 0, h_z), h = R(q) m, so that
//! the magnetometer corrects only the heading), e = Σ v × v̂; the gyroscope rate is corrected by Kp e plus an
//! integral term b̂ (rate of change Ki e, the negative of a gyroscope-bias estimate; reset to zero when Ki = 0),
//! and the quaternion is advanced with one Euler step of ½ q ⊗ (0, ω) over `ts` and renormalised.
//!
//! Frames as for [`super::madgwick`]: the quaternion maps sensor coordinates to the **ENU** earth frame
//! (x east, y north, z up), (w, x, y, z); the filter works internally in the NWU frame of its magnetic reference.

use super::quat::{self, Quat};
use crate::{Error, Result};

const NWU_TO_ENU: Quat = [std::f64::consts::FRAC_1_SQRT_2, 0.0, 0.0, std::f64::consts::FRAC_1_SQRT_2];

/// The parameters of [`Mahony`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MahonyParams {
    /// Proportional gain Kp, rad/s. Default 0.5 (the reference code's); the BROAD benchmark's best common value
    /// over its 39 trials is 0.74 (with Ki = 0.0012, at 286 Hz).
    pub kp: f64,
    /// Integral gain Ki, rad/s². Default 0 (no bias estimation).
    pub ki: f64,
}

impl Default for MahonyParams {
    fn default() -> Self {
        MahonyParams { kp: 0.5, ki: 0.0 }
    }
}

/// Mahony's filter; feed it one sample at a time with [`Mahony::update`].
#[derive(Clone, Debug, PartialEq)]
pub struct Mahony {
    params: MahonyParams,
    ts: f64,
    /// Sensor-to-earth orientation in the NWU frame.
    q: Quat,
    integral: [f64; 3],
}

impl Mahony {
    /// A filter at sample period `ts` (s) starting at `initial` (sensor-to-ENU, (w, x, y, z), normalised here)
    /// with a zero integral term. Errors: a gain negative or not finite, `ts` not positive and finite, `initial`
    /// not finite or of zero norm.
    pub fn new(params: MahonyParams, ts: f64, initial: [f64; 4]) -> Result<Self> {
        for (name, v) in [("Kp", params.kp), ("Ki", params.ki)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(Error::invalid(
                    format!("Mahony gain {name}"),
                    format!("must be finite and >= 0, found {v}"),
                ));
            }
        }
        if !(ts > 0.0 && ts.is_finite()) {
            return Err(Error::invalid("Mahony sample period", format!("must be positive and finite, found {ts} s")));
        }
        let q = super::orientation::check_unit_quaternion(&initial, "Mahony initial orientation")?;
        Ok(Mahony { params, ts, q: quat::mul(&quat::conj(&NWU_TO_ENU), &q), integral: [0.0; 3] })
    }

    /// The orientation, sensor-to-ENU, (w, x, y, z).
    pub fn quaternion(&self) -> [f64; 4] {
        quat::mul(&NWU_TO_ENU, &self.q)
    }

    /// The gyroscope bias that the integral term has learned, rad/s, sensor frame (−b̂).
    pub fn bias_estimate(&self) -> [f64; 3] {
        self.integral.map(|x| -x)
    }

    /// One sample: gyroscope (rad/s), accelerometer (m/s²) and, for 9D, magnetometer (any unit), sensor frame.
    /// An all-zero accelerometer sample gives a gyroscope-only step; an all-zero magnetometer sample a 6D step.
    pub fn update(&mut self, gyr: &[f64; 3], acc: &[f64; 3], mag: Option<&[f64; 3]>) {
        let q = self.q;
        let mut w = *gyr;
        if !acc.iter().all(|&a| a == 0.0) {
            let a = quat::normalized3(acc);
            let r = quat::matrix(&q);
            // Predicted gravity direction in the sensor frame: Rᵀ (0, 0, 1), the third row of R.
            let v_hat = [r[6], r[7], r[8]];
            let mut e = quat::cross(&a, &v_hat);
            if let Some(m) = mag.filter(|m| !m.iter().all(|&x| x == 0.0)) {
                let m = quat::normalized3(m);
                let h = quat::mat_vec(&r, &m);
                let b = [(h[0] * h[0] + h[1] * h[1]).sqrt(), 0.0, h[2]];
                let w_hat = quat::mat_vec(&quat::transpose(&r), &b);
                let em = quat::cross(&m, &w_hat);
                e = [e[0] + em[0], e[1] + em[1], e[2] + em[2]];
            }
            if self.params.ki > 0.0 {
                for i in 0..3 {
                    self.integral[i] += self.params.ki * e[i] * self.ts;
                    w[i] += self.integral[i];
                }
            } else {
                self.integral = [0.0; 3];
            }
            for i in 0..3 {
                w[i] += self.params.kp * e[i];
            }
        }
        let dq = quat::mul(&q, &[0.0, w[0], w[1], w[2]]);
        let next = [0, 1, 2, 3].map(|i| q[i] + 0.5 * dq[i] * self.ts);
        self.q = quat::normalized4(&next);
    }
}
