//! Body-worn IMUs: reading their files and estimating their orientation (issue #7), the first stage of the IMU
//! branch of the pipeline (report Alg. 4–7: frames, filters, orientation, then inverse kinematics over time).
//!
//! - [`orientation`]: the entry point [`orientation::estimate_orientation`] over an [`orientation::ImuRecording`],
//!   the choice of filter ([`orientation::OrientationMethod`]), and the BROAD benchmark's error metrics.
//! - [`vqf`]: VQF (Laidig & Seel 2023), real-time and offline, with bias estimation, rest detection and magnetic
//!   disturbance rejection.
//! - [`madgwick`], [`mahony`]: the two classic complementary filters, 6D and 9D.
//! - [`csv`]: the IMU CSV reader (`time, gx, gy, gz, ax, ay, az[, mx, my, mz]`) and the orientation CSV writer
//!   (`time, qw, qx, qy, qz`).
//! - [`report`]: the report's processing (Algorithms 4–7: change of frame, gravity, cutoff, offsets, integration).
//! - [`ik`]: inverse kinematics over time (Algorithm 2), report mode and the default sensor-frame mode, batch;
//!   its per-step damped least squares on the stack in `ik_step`.
//! - [`body`]: a whole body from a set of sensors: which joints each pair of sensors determines, and their IK.
//! - `sim::imu_eval` (a higher layer): the report's Table 6 on simulated arms with ground truth.
//!
//! Conventions for the whole module: sensor frame readings (gyroscope rad/s, accelerometer m/s² specific force,
//! magnetometer any unit), quaternions (w, x, y, z) mapping sensor coordinates to earth coordinates, earth frame
//! z-up and ENU (x east, y north, z up; magnetic) when a magnetometer gives the heading.

pub mod body;
pub mod csv;
pub mod ik;
#[cfg(feature = "gpu")]
pub mod ik_gpu;
mod ik_step;
pub mod madgwick;
pub mod mahony;
pub mod orientation;
mod quat;
pub mod report;
pub mod vqf;

pub use orientation::{ImuRecording, OrientationMethod, OrientationOptions, estimate_orientation};
