//! Floating-base dynamics for identification: standard inertial parameters, the body regressor, the base-link
//! regressor YB1 and its stacking over a trajectory, an independent Newton–Euler oracle, base parameters, and
//! identification from force-plate wrenches (report 2.1.5–2.1.6, 3.1.1, 4.1.3; Ayusawa, Venture & Nakamura 2014).
//!
//! ## Conventions
//! - The wrench is the total external wrench that the environment (the ground, through the force plates)
//!   applies to the body: world axes, moments about the world origin, `(fx, fy, fz, mx, my, mz)`, N and N·m.
//!   Force plates measure the opposite (the force of the body on the plate); the conversion happens once, where
//!   plate data is read.
//! - Gravity is [`GRAVITY`] = (0, 0, −9.81) m/s² unless a caller passes another vector.
//! - Parameters: see [`params`]; virtual (massless) bodies carry no parameters.

pub mod base;
pub mod identify;
pub mod params;
pub mod prediction;
pub mod prior;
pub mod regressor;
pub mod residuals;
pub mod rnea;
pub mod session;
pub mod session_frame;
pub mod trial;

pub use base::{BaseOptions, BaseParameters, base_parameters};
pub use params::{PARAM_NAMES, ParameterLayout, StandardParams};
pub use regressor::{DynamicsWorkspace, GRAVITY, base_regressor, body_motion, body_regressor, stack_base_regressor};
pub use rnea::external_wrench;
