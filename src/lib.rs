//! # dynid
//!
//! Identification of the dynamic (inertial) parameters of a human body — segment masses, centres of
//! mass, inertia tensors — from force plates and body-worn IMUs, without motion capture.
//!
//! ## Conventions (stated once, proved by tests)
//! - SI units everywhere: metres, seconds, radians, kilograms, newtons.
//! - The world frame has z up; gravity is (0, 0, −9.81) m/s² unless a caller says otherwise.
//! - Quaternions are ordered (w, x, y, z) and map body coordinates to world coordinates (world-from-body).
//! - A pose `Isometry3` named `world_from_body` maps a point given in body coordinates to world coordinates.
//! - Geometric Jacobians are 6 × nv: rows 0–2 the linear velocity of the frame origin (or point), rows 3–5 the
//!   angular velocity (report eq. 2.11), either expressed in world axes ([`model::ReferenceFrame::World`]) or in
//!   the frame's own axes ([`model::ReferenceFrame::Local`]).
//! - A free-flyer joint has configuration (px, py, pz, qw, qx, qy, qz) and velocity
//!   (ṗx, ṗy, ṗz, ωx, ωy, ωz): the time derivative of the base origin and the angular velocity, both in world axes.
//!
//! ## Modules
//! - [`model`]: kinematic trees (MDH tables, URDF, built-ins), forward kinematics, Jacobians, pseudo-inverses.
//! - [`linalg`]: SVD (one-sided Jacobi), pseudo-inverse, damped least squares.
//! - [`compute`]: the CPU / GPU [`compute::Backend`] and the data-parallel kernels with their CPU twins.
//! - [`report`]: result directories with JSON, CSV, SVG and PNG plots and an `index.html`.

// `!(x > 0.0)` is how inputs are checked throughout: it is also true for NaN, which must be rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Numerical kernels index several arrays with one loop variable; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

pub mod compute;
pub mod dynamics;
pub mod error;
pub mod fsutil;
pub mod fuzzing;
pub mod imu;
pub mod io;
pub mod linalg;
pub mod method;
pub mod model;
pub mod recognition;
pub mod report;
pub mod signal;
pub mod sim;

pub use error::{Error, Result};
