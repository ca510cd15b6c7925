//! Inverse kinematics over time from one IMU (report section 3.1.2, Algorithm 2): at every sample the joint
//! velocities of a chain are `q̇ = J⁺ ξ̇` at the current configuration, limited, integrated by the trapezoidal
//! rule, and differentiated into `q̈`.
//!
//! ## Chain and sensor
//! A [`Chain`] `FROM_FRAME:TO_FRAME` solves the 1-DOF joints between two frames of a model (the joints that move
//! `TO_FRAME` relative to `FROM_FRAME`; `world:TO_FRAME` for every joint above it); every other joint is held at
//! its initial value with zero velocity, so `FROM_FRAME` is assumed not to move. The sensor is strapped to
//! `TO_FRAME`: [`IkInput::sensor`] is `to_frame_from_sensor` (its misalignment and offset, m). Examples:
//! `world:arm_end` (`builtin:arm3`, sensor on the wrist), `world:palm` (`builtin:arm6`), `pelvis:l_foot`
//! (`builtin:human`, a leg: hip, knee and ankle, the pelvis held).
//!
//! ## Modes ([`IkMode`])
//! - [`IkMode::Report`], Algorithm 2 as written over the report's processing ([`super::report`]): ξ̇ =
//!   (ẋ, ẏ, ż, α̇, β̇, γ̇) in the model's world axes after one constant change of frame, the 6 × n world-axes
//!   Jacobian of the sensor point, `q̇(i+1) = J(q(i))⁺ ξ̇(i)` (the report's one-sample lag kept), the trapezoid.
//!   *Fixed typos:* the trapezoid's ½ (line 16), the integration indexes joint k for every joint (line 16 reads
//!   `q_all(i, nddl)` for all of them), the missing `>` of the two limit tests (lines 11 and 21), which are
//!   applied to every joint of the chain (the report's loops stop at 3). The report's loop runs over
//!   `length/100` samples (a decimation of its own data); here it runs over every sample.
//! - [`IkMode::Default`], more accurate: the gyroscope's reading is the sensor's angular velocity **in the
//!   sensor's axes**, so it is mapped through the angular rows of the Jacobian of the sensor frame expressed in
//!   the sensor frame ([`ReferenceFrame::Local`] of `TO_FRAME`, rotated by the sensor's misalignment;
//!   [`sensor_jacobian`]): no constant change of frame, valid in every pose. The gyroscope bias is the mean
//!   reading over the rest window ([`IkOptions::rest_window`]), the accelerometer bias the mean reading there
//!   minus the model's prediction `−R_m(q₀)ᵀ g`. Drift is corrected in closed loop ([`DriftCorrection`], default
//!   [`DriftCorrection::Gravity`]): the accelerometer's up direction, after removing the model's own
//!   acceleration of the sensor point, is compared with the model's `−R_m(q)ᵀ g` and the target angular
//!   velocity turns the model toward it (gain [`IkOptions::correction_gain`], 1/s). That fixes the inclination;
//!   the heading (rotation about gravity) is not observable from one IMU without a magnetometer and stays the
//!   gyroscope's. [`DriftCorrection::Estimate`] instead pulls toward [`super::estimate_orientation`]'s estimate
//!   (VQF, Madgwick, Mahony). When the angular rows do not determine the chain (more than 3 joints), the linear
//!   rows are added: the velocity of the sensor point in the model's world axes, integrated by the trapezoid
//!   from the model's own velocity at the previous sample with the acceleration `R_m(q) f + g` (gravity removed
//!   with the model's orientation), leaking toward zero at [`IkOptions::velocity_leak`] (Algorithm 7's drift
//!   correction, causal). The time step is Heun's (predictor–corrector), so q̇ and ξ̇ refer to the same sample.
//!   **Limitation:** with one IMU on a 6-joint chain, three of the six joint directions rest on the
//!   accelerometer integrated twice; on the simulated 6-DOF arm this diverges even with ideal data (see
//!   `sim::imu_eval`): such chains need a second sensor or constraints.
//!
//! ## Two sensors
//! With [`IkInput::parent`], a second IMU is strapped to `FROM_FRAME`, which may then move (a limb segment, the
//! trunk): the chain is solved for the motion of `TO_FRAME` **relative to** `FROM_FRAME` (default mode, angular
//! rows: at most 3 joints between the two sensors). The target is the relative angular velocity in the chain
//! sensor's axes, `ω_c − R_cᵀ R_p ω_p` (both gyroscopes, biases removed over the rest window; `R_c`, `R_p` the
//! model's world-from-sensor rotations at the current q, whose product depends only on the chain's joints).
//! Drift is corrected toward both sensors' orientation estimates ([`estimate_orientation`], each aligned with
//! the model at the first sample by a rotation about the vertical only): the model's child orientation is
//! taken as the parent's estimate times the model's relative rotation, and the error against the child's
//! estimate turns the chain ([`DriftCorrection::Estimate`]; [`DriftCorrection::Gravity`] means VQF there, as
//! one sensor's accelerometer cannot tell its own inclination from its parent's motion). Without a
//! magnetometer (or with `heading: false`) the error's vertical component is dropped: rotations about the
//! vertical rest on the two gyroscopes. [`super::body`] derives the chains of a whole sensor set.
//!
//! In both modes the report's continuity limit (a joint velocity above [`IkOptions::velocity_limit`], 90°/s,
//! is replaced by the previous one) and joint limit (a joint value beyond ±[`IkOptions::position_limit`], 90°,
//! is replaced by the previous one) are parameters, `None` to disable. The inverse is damped least squares
//! ([`crate::linalg::damped_pseudo_inverse`], [`IkOptions::damping`]); every step whose smallest singular value
//! falls below [`IkOptions::singular_threshold`] is reported in [`IkOutput::rank_drops`] with its numerical rank
//! (singular values above the threshold). q̈ is the central difference of q̇ ([`crate::signal::gradient_uniform`]).
//!
//! ```
//! use dynid::sim::imu_eval::{ArmCase, RATE_HZ};
//! use dynid::imu::ik::{IkInput, IkMode, IkOptions, ik};
//! use dynid::imu::orientation::ImuRecording;
//! use dynid::sim::{SimRng, imu::{ImuErrors, simulate_imu}};
//!
//! // The 3-DOF arm making circles, an ideal sensor on the wrist, 6 s at 60 Hz.
//! let case = ArmCase::arm3().unwrap();
//! let truth = case.motion.trajectory(&case.model, 6.0, RATE_HZ).unwrap();
//! let rec = simulate_imu(&case.model, &truth, &case.placement(), &ImuErrors::none(), &case.gravity,
//!     &mut SimRng::new(1)).unwrap();
//! let input = IkInput { imu: ImuRecording::from_sim(&rec), initial_q: case.motion.q0.clone(),
//!     sensor: case.sensor, report_frames: None, parent: None };
//! let options = IkOptions { mode: IkMode::Default, rest_window: Some((0.0, 1.5)), gravity: case.gravity,
//!     ..IkOptions::default() };
//! let out = ik(&case.model, &case.chain, &input, &options).unwrap();
//! let last = truth.len() - 1;
//! for j in 0..3 {
//!     assert!((out.trajectory.q[last * 3 + j] - truth.q[last * 3 + j]).abs() < 0.5f64.to_radians());
//! }
//! ```
//!
//! ## Batch
//! [`ik_batch`] runs many trajectories (subjects × trials) on a [`Backend`]: on the CPU in parallel over all
//! cores (`std::thread::scope`, one [`Workspace`] per thread, contiguous blocks of inputs), the time loop
//! sequential inside each trajectory; a step of a chain of up to 6 joints allocates nothing (kinematics of the
//! moving bodies and the damped least squares on the stack, `imu::ik_step`, bit for bit the heap reference path
//! where the SVD decides). On [`Backend::Gpu`] the targets are prepared on the CPU and the time loop
//! runs in `shaders/ik.wgsl`, f32, one invocation per trajectory (`src/compute/gpu/ik.rs`: tolerance, what is
//! supported).

use super::ik_step;
use super::orientation::{
    ImuRecording, OrientationMethod, OrientationOptions, SAMPLE_STEP_TOLERANCE, estimate_orientation,
};
use super::report::{ReportFrames, ReportOptions, report_process};
use crate::compute::Backend;
use crate::linalg::{Damping, damped_pseudo_inverse, pseudo_inverse};
use crate::model::{
    FrameId, JointKind, Model, ReferenceFrame, Trajectory, Workspace, forward_kinematics, frame_jacobian, frame_pose,
};
use crate::signal::{self, EdgeOrder};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Quaternion, Translation3, UnitQuaternion, Vector3};
use std::fmt;
use std::str::FromStr;

/// The joints of a model solved by the IK: those on the path from `from` down to `to`.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    /// The frame the chain starts at (assumed fixed); `None` for the world.
    pub from: Option<FrameId>,
    /// The frame the sensor is strapped to.
    pub to: FrameId,
    /// Bodies (= joints) of the chain's 1-DOF joints, root first.
    pub joints: Vec<usize>,
    /// Their indices in v (columns of the Jacobian).
    pub v_index: Vec<usize>,
    /// Their indices in q.
    pub q_index: Vec<usize>,
    /// `FROM:TO`, for messages.
    pub name: String,
}

impl Chain {
    /// The chain from frame `from` (or `world`) to frame `to`: the joints that move `to` relative to `from`,
    /// i.e. the joints of `to`'s body and of its ancestors up to, and excluding, `from`'s body (with `world`:
    /// every ancestor). Fixed joints are skipped.
    ///
    /// Errors ([`Error::Model`]): unknown frames (the message lists the frames), `from` not an ancestor of `to`,
    /// a free-flyer inside the chain, no joint to solve.
    pub fn new(model: &Model, from: &str, to: &str) -> Result<Chain> {
        let name = format!("{from}:{to}");
        let err = |message: String| Error::Model { model: model.name().to_string(), message };
        let f = if from == "world" { None } else { Some(model.frame_id(from)?) };
        let t = model.frame_id(to)?;
        // A frame on a fixed link (a URDF's site) moves with the body the link is fixed to.
        let from_body = f.map(|f| super::body::rigid_body(model, model.frames()[f].body));
        let to_body = model.frames()[t].body;
        let mut bodies = Vec::new();
        let mut found = from_body.is_none();
        for b in model.ancestors(to_body) {
            if Some(b) == from_body {
                found = true;
                break;
            }
            bodies.push(b);
        }
        if !found {
            return Err(err(format!(
                "chain {name}: frame {from:?} (body {:?}) is not an ancestor of frame {to:?} (body {:?})",
                model.bodies()[from_body.unwrap_or(0)].name,
                model.bodies()[to_body].name
            )));
        }
        bodies.reverse();
        let mut chain = Chain { from: f, to: t, joints: Vec::new(), v_index: Vec::new(), q_index: Vec::new(), name };
        for b in bodies {
            let j = &model.joints()[b];
            match j.kind {
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                    chain.joints.push(b);
                    chain.v_index.push(j.v_index);
                    chain.q_index.push(j.q_index);
                }
                JointKind::Fixed => {}
                JointKind::Function(_) => {
                    return Err(err(format!(
                        "chain {}: joint {:?} is a function joint (an OpenSim model's); IMU chains solve 1-DOF \
                         revolute and prismatic joints only",
                        chain.name, j.name
                    )));
                }
                JointKind::FreeFlyer => {
                    return Err(err(format!(
                        "chain {}: joint {:?} is a free-flyer; an IMU chain solves 1-DOF joints only (start the \
                         chain at {:?})",
                        chain.name,
                        j.name,
                        model.bodies()[b].name
                    )));
                }
            }
        }
        if chain.joints.is_empty() {
            return Err(err(format!("chain {}: no joint moves {to:?} relative to {from:?}", chain.name)));
        }
        Ok(chain)
    }

    /// A chain written `FROM_FRAME:TO_FRAME` (`FROM_FRAME` may be `world`), or `TO_FRAME` alone for
    /// `world:TO_FRAME`.
    pub fn parse(model: &Model, spec: &str) -> Result<Chain> {
        match spec.split_once(':') {
            Some((from, to)) => Chain::new(model, from.trim(), to.trim()),
            None => Chain::new(model, "world", spec.trim()),
        }
    }

    /// Number of solved joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The names of the solved joints.
    pub fn joint_names<'a>(&self, model: &'a Model) -> Vec<&'a str> {
        self.joints.iter().map(|&b| model.joints()[b].name.as_str()).collect()
    }
}

/// Which inverse kinematics ([`super::ik`] module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IkMode {
    /// Sensor-frame Jacobian, orientation-corrected (name `default`).
    #[default]
    Default,
    /// The report's Algorithms 4–7 and 2 as written, typos fixed (name `report`).
    Report,
}

impl fmt::Display for IkMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            IkMode::Default => "default",
            IkMode::Report => "report",
        })
    }
}

impl FromStr for IkMode {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "default" => Ok(IkMode::Default),
            "report" => Ok(IkMode::Report),
            _ => Err(Error::invalid("IK mode", format!("unknown mode {s:?}; expected default or report"))),
        }
    }
}

/// Which rows of the Jacobian the IK inverts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IkRows {
    /// Report mode: all six (as written). Default mode: the three angular rows when the chain has at most
    /// 3 joints, all six otherwise.
    #[default]
    Auto,
    /// The angular rows only (gyroscope).
    Angular,
    /// Linear and angular rows.
    Full,
}

/// How the default mode corrects the drift of the integrated gyroscope.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum DriftCorrection {
    /// None: the gyroscope (bias removed over the rest window) is integrated alone.
    None,
    /// The accelerometer's gravity direction, in closed loop with the model: the measured specific force minus
    /// the model's own acceleration of the sensor point (differentiated from its velocity) is the up direction
    /// in sensor axes, `u = f − R_mᵀ a`; the model predicts `û = −R_m(q)ᵀ g`; the target angular velocity gets
    /// `k (u × û) / |g|²`, which turns the model toward the measured inclination (as Mahony's filter does).
    /// Heading (rotation about gravity) is not observable this way and is left to the gyroscope.
    #[default]
    Gravity,
    /// [`DriftCorrection::Gravity`] for the inclination and the magnetometer for the heading, inside the loop:
    /// the reference field is the mean reading over the rest window rotated into the model world by the initial
    /// configuration (so the sensor's residual offsets at that pose are absorbed); at each step the measured
    /// field, rotated into the model world by the model's orientation, and the reference are projected on the
    /// horizontal plane, and the target gets `k_m θ · up` (world axes, then the sensor's), θ the signed angle
    /// about up from the measured to the reference horizontal field. Needs a magnetometer and a rest window;
    /// `magnetometer_gain` is `k_m`, 1/s. Unlike [`DriftCorrection::Estimate`] with `heading`, the inclination
    /// comes from the model's gravity loop, not from a filter's estimate that the arm's own acceleration and
    /// the steep field's dip (64° in Europe: an inclination error becomes about twice that in heading) corrupt.
    GravityMagnetometer { magnetometer_gain: f64 },
    /// Pull toward an orientation estimate ([`estimate_orientation`], no magnetometer): the target gets
    /// `k log(R_mᵀ Wᵀ R_e)`, `W` the earth-from-model-world rotation at the first sample. With
    /// `heading: false` the vertical component of the error (the estimate's heading, which drifts) is dropped.
    Estimate { method: OrientationMethod, heading: bool },
}

/// Settings of [`ik`] and [`ik_batch`].
#[derive(Clone, Debug, PartialEq)]
pub struct IkOptions {
    pub mode: IkMode,
    pub rows: IkRows,
    /// Continuity limit on |q̇| of each joint, rad/s (report: 90°/s). `None`: no limit.
    pub velocity_limit: Option<f64>,
    /// Joint limit on |q| of each joint, rad (report: 90°). `None`: no limit.
    pub position_limit: Option<f64>,
    /// Damped least squares. Default: adaptive, λ_max = 0.05 below σ_min = [`IkOptions::singular_threshold`].
    pub damping: Damping,
    /// A step whose smallest singular value (angular rows: dimensionless; linear rows: m) is below this is
    /// reported in [`IkOutput::rank_drops`]. Default 0.02.
    pub singular_threshold: f64,
    /// The rest window `[t0, t1]`, s: gyroscope bias (default mode), gravity and offsets (report mode). `None`:
    /// no bias removal in default mode; the first second in report mode.
    pub rest_window: Option<(f64, f64)>,
    /// Default mode: how the gyroscope's drift is corrected. Default [`DriftCorrection::Gravity`].
    pub correction: DriftCorrection,
    /// Default mode: gain of the drift correction, 1/s (its time constant is 1/gain). Default 0.5.
    pub correction_gain: f64,
    /// Default mode, linear rows: the integrated velocity leaks toward zero at this rate, 1/s (a causal
    /// high-pass, Algorithm 7's drift correction in closed loop). Default 0.05.
    pub velocity_leak: f64,
    /// The model world's gravity, m/s² (default (0, 0, −9.81)): default mode, linear rows.
    pub gravity: Vector3<f64>,
    /// Report mode's processing (Algorithms 4–7).
    pub report: ReportOptions,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            mode: IkMode::Default,
            rows: IkRows::Auto,
            velocity_limit: Some(90f64.to_radians()),
            position_limit: Some(90f64.to_radians()),
            damping: Damping::Adaptive { threshold: 0.02, lambda_max: 0.05 },
            singular_threshold: 0.02,
            rest_window: None,
            correction: DriftCorrection::Gravity,
            correction_gain: 0.5,
            velocity_leak: 0.05,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            report: ReportOptions::default(),
        }
    }
}

/// One trajectory to solve.
#[derive(Clone, Debug, PartialEq)]
pub struct IkInput {
    /// The sensor's readings (sensor axes; rad/s and m/s²), uniform rate.
    pub imu: ImuRecording,
    /// The model configuration at the first sample (length nq): the chain starts there, the other joints stay
    /// there.
    pub initial_q: Vec<f64>,
    /// `to_frame_from_sensor`: the sensor frame in the chain's `to` frame (misalignment and offset, m).
    pub sensor: Isometry3<f64>,
    /// Report mode: the constant sensor-to-model rotations of Algorithm 4. `None`: the model's
    /// world-from-sensor rotation at `initial_q` (the change of frame the report measured by hand).
    pub report_frames: Option<ReportFrames>,
    /// A second IMU strapped to the chain's `from` frame, which then may move: the chain is solved for the
    /// motion of `to` relative to `from` (module docs, "Two sensors"). `None`: `from` is fixed.
    pub parent: Option<ParentSensor>,
}

/// The IMU on the chain's `from` frame ([`IkInput::parent`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ParentSensor {
    /// Its readings (its own sensor axes), at the same times as the chain's sensor (within
    /// [`super::orientation::SAMPLE_STEP_TOLERANCE`] of a sample period).
    pub imu: ImuRecording,
    /// `from_frame_from_sensor`: the sensor frame in the chain's `from` frame (misalignment and offset, m).
    pub sensor: Isometry3<f64>,
}

/// A step where the Jacobian was near-singular.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RankDrop {
    /// Sample index and time, s.
    pub sample: usize,
    pub time: f64,
    /// Singular values above [`IkOptions::singular_threshold`].
    pub rank: usize,
    /// The smallest singular value.
    pub smallest_singular_value: f64,
}

/// The result of one trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct IkOutput {
    /// (q, q̇, q̈) of the whole model at the IMU's times; joints outside the chain held.
    pub trajectory: Trajectory,
    /// Steps with a near-singular Jacobian (each at most once, at the corrector's solve).
    pub rank_drops: Vec<RankDrop>,
    /// Joint velocities replaced by the continuity limit.
    pub velocity_holds: usize,
    /// Joint values replaced by the joint limit.
    pub position_holds: usize,
    /// Report mode: the low-pass cutoff of Algorithm 5, Hz.
    pub cutoff_hz: Option<f64>,
}

/// The per-sample inputs of the time loop.
struct Targets {
    /// Angular velocity: sensor axes, bias removed (default) or world axes (report), rad/s.
    angular: Vec<Vector3<f64>>,
    /// Report mode, linear rows: the sensor's velocity, world axes, m/s.
    linear: Option<Vec<Vector3<f64>>>,
    /// Default mode: the specific force, sensor axes, bias removed, m/s².
    acc: Vec<Vector3<f64>>,
    /// Default mode, [`DriftCorrection::Estimate`]: estimated earth-from-sensor orientations.
    orientation: Option<Vec<UnitQuaternion<f64>>>,
    /// Earth-from-model-world rotation (with `orientation`).
    earth_from_world: UnitQuaternion<f64>,
    /// With a parent sensor: its angular velocity (its axes, bias removed), its orientation estimates and their
    /// earth-from-model-world rotation.
    parent: Option<ParentTargets>,
    /// [`DriftCorrection::GravityMagnetometer`]: the magnetometer's readings (sensor axes) and the reference
    /// field in the model world.
    magnetometer: Option<(Vec<Vector3<f64>>, Vector3<f64>)>,
    /// The drift correction in effect (with a parent sensor, [`DriftCorrection::Gravity`] becomes an
    /// estimate's inclination: module docs, "Two sensors").
    correction: DriftCorrection,
    /// Whether the linear rows are solved.
    use_linear: bool,
    /// Report mode: Algorithm 5's cutoff, Hz.
    cutoff_hz: Option<f64>,
}

/// The parent sensor's per-sample inputs.
struct ParentTargets {
    angular: Vec<Vector3<f64>>,
    orientation: Vec<UnitQuaternion<f64>>,
    earth_from_world: UnitQuaternion<f64>,
}

/// Per-thread scratch of the IK.
struct IkScratch {
    ws: Workspace,
    /// 6 × nv, the frame Jacobian (reference path).
    jac: DMatrix<f64>,
    /// 3 × dof, angular rows (sensor or world axes; reference path).
    angular: DMatrix<f64>,
    /// 3 × dof, linear rows (world axes; reference path).
    linear: DMatrix<f64>,
    /// The bodies whose poses the chain's joints move, parents first: the ancestors of the `to` frame's body from
    /// the chain's first joint down. Every other body keeps the pose [`prepare`]'s forward kinematics at the
    /// initial configuration gave it, which is what a full forward kinematics would recompute, as the joints
    /// outside the chain are held there. `None` when one of them is a free-flyer (not expected: [`Chain::new`]
    /// refuses them), and the full forward kinematics runs.
    moving: Option<Vec<usize>>,
}

impl IkScratch {
    fn new(model: &Model, chain: &Chain) -> Self {
        let mut path: Vec<usize> = model.ancestors(model.frames()[chain.to].body).collect();
        path.reverse();
        let first = path.iter().position(|&b| b == chain.joints[0]).unwrap_or(0);
        let moving = path.split_off(first);
        let moving = (!moving.iter().any(|&b| model.joints()[b].kind == JointKind::FreeFlyer)).then_some(moving);
        IkScratch {
            ws: Workspace::new(model),
            jac: DMatrix::zeros(6, model.nv()),
            angular: DMatrix::zeros(3, chain.dof()),
            linear: DMatrix::zeros(3, chain.dof()),
            moving,
        }
    }
}

/// The Jacobian of the IMU in the chain's joints, at the configuration of the last [`forward_kinematics`] on
/// `ws`: `angular` (3 × dof) maps q̇ to the sensor's angular velocity in the **sensor's own axes** (the frame
/// Jacobian of the chain's `to` frame in [`ReferenceFrame::Local`], rotated by the sensor's misalignment:
/// what a gyroscope measures), or in world axes with `world_axes`; `linear` (3 × dof) maps q̇ to the velocity
/// of the sensor's origin in world axes, m/s per joint unit.
pub struct SensorJacobian {
    pub angular: DMatrix<f64>,
    pub linear: DMatrix<f64>,
    pub world_from_sensor: Isometry3<f64>,
}

/// [`SensorJacobian`] of the chain's sensor (`to_frame_from_sensor` = `sensor`) at configuration `q` (nq).
///
/// Errors: those of [`forward_kinematics`].
pub fn sensor_jacobian(
    model: &Model,
    chain: &Chain,
    sensor: &Isometry3<f64>,
    q: &[f64],
    world_axes: bool,
) -> Result<SensorJacobian> {
    let mut scratch = IkScratch::new(model, chain);
    forward_kinematics(model, &mut scratch.ws, q)?;
    sensor_jacobian_into(model, &mut scratch, chain, sensor, world_axes)?;
    let world_from_sensor = frame_pose(model, &scratch.ws, chain.to)? * sensor;
    Ok(SensorJacobian { angular: scratch.angular, linear: scratch.linear, world_from_sensor })
}

fn sensor_jacobian_into(
    model: &Model,
    scratch: &mut IkScratch,
    chain: &Chain,
    sensor: &Isometry3<f64>,
    world_axes: bool,
) -> Result<UnitQuaternion<f64>> {
    let world_from_frame = frame_pose(model, &scratch.ws, chain.to)?;
    frame_jacobian(model, &scratch.ws, chain.to, ReferenceFrame::Local, &mut scratch.jac)?;
    let r_fs_t = sensor.rotation.inverse().to_rotation_matrix();
    let r_wf = world_from_frame.rotation.to_rotation_matrix();
    let offset = sensor.translation.vector;
    for (c, &vi) in chain.v_index.iter().enumerate() {
        let v_local = Vector3::new(scratch.jac[(0, vi)], scratch.jac[(1, vi)], scratch.jac[(2, vi)]);
        let w_local = Vector3::new(scratch.jac[(3, vi)], scratch.jac[(4, vi)], scratch.jac[(5, vi)]);
        let ang = if world_axes { r_wf * w_local } else { r_fs_t * w_local };
        // The sensor point's velocity, world axes: R_wf (v_o + ω × offset), both in the frame's axes.
        let lin = r_wf * (v_local + w_local.cross(&offset));
        for r in 0..3 {
            scratch.angular[(r, c)] = ang[r];
            scratch.linear[(r, c)] = lin[r];
        }
    }
    Ok(world_from_frame.rotation * sensor.rotation)
}

pub(crate) fn check_options(options: &IkOptions) -> Result<()> {
    for (what, v) in [("velocity_limit", options.velocity_limit), ("position_limit", options.position_limit)] {
        if let Some(v) = v
            && !(v > 0.0 && v.is_finite())
        {
            return Err(Error::invalid(format!("IK options: {what}"), format!("must be > 0, found {v}")));
        }
    }
    if !(options.singular_threshold >= 0.0 && options.singular_threshold.is_finite()) {
        return Err(Error::invalid("IK options: singular_threshold", "must be finite and >= 0"));
    }
    for (what, v) in [("correction_gain", options.correction_gain), ("velocity_leak", options.velocity_leak)] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(Error::invalid(
                format!("IK options: {what}"),
                format!("must be finite and >= 0 (1/s), found {v}"),
            ));
        }
    }
    if !options.gravity.iter().all(|g| g.is_finite()) {
        return Err(Error::invalid("IK options: gravity", "must be finite"));
    }
    Ok(())
}

pub(crate) fn use_linear(options: &IkOptions, chain: &Chain) -> bool {
    match options.rows {
        IkRows::Angular => false,
        IkRows::Full => true,
        IkRows::Auto => options.mode == IkMode::Report || chain.dof() > 3,
    }
}

/// world_from_sensor at the configuration of the workspace.
fn sensor_pose(model: &Model, ws: &Workspace, chain: &Chain, sensor: &Isometry3<f64>) -> Result<Isometry3<f64>> {
    Ok(frame_pose(model, ws, chain.to)? * sensor)
}

fn mean_over(t: &[f64], x: &[[f64; 3]], window: (f64, f64), what: &str) -> Result<Vector3<f64>> {
    let rows: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= window.0 && t[i] <= window.1).collect();
    if rows.is_empty() {
        return Err(Error::invalid(
            format!("IK rest window ({what})"),
            format!("[{}, {}] s contains no sample", window.0, window.1),
        ));
    }
    Ok(rows.iter().map(|&i| Vector3::from(x[i])).sum::<Vector3<f64>>() / rows.len() as f64)
}

fn prepare(model: &Model, chain: &Chain, input: &IkInput, options: &IkOptions, ws: &mut Workspace) -> Result<Targets> {
    let imu = &input.imu;
    imu.sample_period()?;
    forward_kinematics(model, ws, &input.initial_q)?;
    let r0 = sensor_pose(model, ws, chain, &input.sensor)?.rotation;
    let use_linear = use_linear(options, chain);
    if let Some(p) = &input.parent {
        check_parent(chain, imu, p, options, use_linear)?;
    }
    match options.mode {
        IkMode::Report => {
            let frames = input.report_frames.unwrap_or_else(|| ReportFrames::same(*r0.to_rotation_matrix().matrix()));
            let mut ro = options.report;
            if ro.rest_window.is_none() {
                ro.rest_window = options.rest_window;
            }
            let s = report_process(imu, &frames, &ro)?;
            Ok(Targets {
                angular: s.angular_velocity.iter().map(|w| Vector3::from(*w)).collect(),
                linear: use_linear.then(|| s.velocity.iter().map(|v| Vector3::from(*v)).collect()),
                acc: Vec::new(),
                orientation: None,
                earth_from_world: UnitQuaternion::identity(),
                parent: None,
                magnetometer: None,
                correction: options.correction,
                use_linear,
                cutoff_hz: s.cutoff_hz,
            })
        }
        IkMode::Default => {
            let (angular, acc) = remove_biases(imu, r0, options)?;
            let correction = match (options.correction, &input.parent) {
                (DriftCorrection::Gravity, Some(_)) => {
                    DriftCorrection::Estimate { method: OrientationMethod::VqfOffline, heading: false }
                }
                (c, _) => c,
            };
            let (orientation, earth_from_world) = match correction {
                DriftCorrection::Estimate { method, heading } => {
                    let q = orientation_estimates(imu, method, heading)?;
                    let w = heading_alignment(&q[0], &r0, &options.gravity);
                    (Some(q), w)
                }
                _ => (None, UnitQuaternion::identity()),
            };
            let parent = match &input.parent {
                None => None,
                Some(p) => {
                    let from = chain.from.ok_or_else(|| {
                        Error::invalid(
                            format!("IK of chain {}", chain.name),
                            "a parent sensor needs a chain that starts at a frame of the model, not at world",
                        )
                    })?;
                    let rp0 = (frame_pose(model, ws, from)? * p.sensor).rotation;
                    let (angular, _) = remove_biases(&p.imu, rp0, options)?;
                    let DriftCorrection::Estimate { method, heading } = correction else {
                        return Err(Error::invalid(
                            format!("IK of chain {}", chain.name),
                            "with a parent sensor the drift correction must be gravity or estimate, not none \
                             (the relative heading would be the two gyroscopes' difference alone)",
                        ));
                    };
                    let orientation = orientation_estimates(&p.imu, method, heading)?;
                    let earth_from_world = heading_alignment(&orientation[0], &rp0, &options.gravity);
                    Some(ParentTargets { angular, orientation, earth_from_world })
                }
            };
            let magnetometer = match correction {
                DriftCorrection::GravityMagnetometer { magnetometer_gain } => {
                    if !(magnetometer_gain >= 0.0 && magnetometer_gain.is_finite()) {
                        return Err(Error::invalid(
                            "IK options: magnetometer_gain",
                            format!("must be finite and >= 0 (1/s), found {magnetometer_gain}"),
                        ));
                    }
                    let what = || format!("IK of chain {} with the gravity-magnetometer correction", chain.name);
                    let mag = imu
                        .mag
                        .as_ref()
                        .ok_or_else(|| Error::invalid(what(), "the recording has no magnetometer (mx, my, mz)"))?;
                    let window = options.rest_window.ok_or_else(|| {
                        Error::invalid(what(), "needs a rest window (the reference field is measured there)")
                    })?;
                    let reference = r0 * mean_over(&imu.time, mag, window, "magnetometer reference")?;
                    Some((mag.iter().map(|m| Vector3::from(*m)).collect(), reference))
                }
                _ => None,
            };
            Ok(Targets {
                angular,
                linear: None,
                acc,
                orientation,
                earth_from_world,
                parent,
                magnetometer,
                correction,
                use_linear,
                cutoff_hz: None,
            })
        }
    }
}

/// A parent sensor is solved in default mode on the angular rows, at the chain sensor's sample times.
fn check_parent(
    chain: &Chain,
    imu: &ImuRecording,
    parent: &ParentSensor,
    options: &IkOptions,
    use_linear: bool,
) -> Result<()> {
    let what = || format!("IK of chain {} with a parent sensor", chain.name);
    if options.mode == IkMode::Report {
        return Err(Error::invalid(what(), "report mode has one sensor; use the default mode"));
    }
    if use_linear {
        return Err(Error::invalid(
            what(),
            format!(
                "the chain has {} joints between the two sensors; the relative orientation determines at most 3 \
                 (angular rows): place a sensor in between",
                chain.dof()
            ),
        ));
    }
    let dt = imu.sample_period()?;
    parent.imu.sample_period()?;
    if parent.imu.len() != imu.len() {
        return Err(Error::shape(format!("{}: parent sensor samples", what()), imu.len(), parent.imu.len()));
    }
    if let Some(k) = (0..imu.len()).find(|&k| (parent.imu.time[k] - imu.time[k]).abs() > SAMPLE_STEP_TOLERANCE * dt) {
        return Err(Error::invalid(
            what(),
            format!(
                "sample {k}: the parent sensor's time {} s differs from the chain sensor's {} s (the two recordings \
                 must share their clock and samples)",
                parent.imu.time[k], imu.time[k]
            ),
        ));
    }
    if !parent.sensor.translation.vector.iter().all(|x| x.is_finite())
        || !parent.sensor.rotation.coords.iter().all(|x| x.is_finite())
    {
        return Err(Error::invalid(what(), "the parent sensor's placement is not finite"));
    }
    Ok(())
}

/// Per-sample 3-vectors (sensor axes).
type Readings = Vec<Vector3<f64>>;

/// The gyroscope's and accelerometer's readings with their biases over the rest window removed: the gyroscope
/// reads zero there, the accelerometer `−R(q₀)ᵀ g` (`r0`: world-from-sensor at the initial configuration).
fn remove_biases(imu: &ImuRecording, r0: UnitQuaternion<f64>, options: &IkOptions) -> Result<(Readings, Readings)> {
    let (gyro_bias, acc_bias) = match options.rest_window {
        Some(w) => (
            mean_over(&imu.time, &imu.gyro, w, "gyroscope bias")?,
            mean_over(&imu.time, &imu.acc, w, "accelerometer bias")? + r0.inverse() * options.gravity,
        ),
        None => (Vector3::zeros(), Vector3::zeros()),
    };
    let angular = imu.gyro.iter().map(|g| Vector3::from(*g) - gyro_bias).collect();
    let acc = imu.acc.iter().map(|a| Vector3::from(*a) - acc_bias).collect();
    Ok((angular, acc))
}

/// Earth-from-sensor estimates of `method`; the magnetometer is used when the recording has one and `heading`
/// is asked for (the heading is then magnetic, not the gyroscope's).
fn orientation_estimates(
    imu: &ImuRecording,
    method: OrientationMethod,
    heading: bool,
) -> Result<Vec<UnitQuaternion<f64>>> {
    let o = OrientationOptions { use_magnetometer: heading, ..OrientationOptions::default() };
    Ok(estimate_orientation(imu, method, &o)?
        .iter()
        .map(|q| UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])))
        .collect())
}

/// The earth-from-model-world rotation that maps the model world's up (−`gravity`) to the earth's z and best
/// matches the estimate `earth_from_sensor` with the model's `world_from_sensor` at the first sample: only a
/// rotation about the vertical is taken from the first sample (the twist of the residual), so an error of the
/// initial configuration's inclination is corrected by the estimate instead of being frozen into the frame.
fn heading_alignment(
    earth_from_sensor: &UnitQuaternion<f64>,
    world_from_sensor: &UnitQuaternion<f64>,
    gravity: &Vector3<f64>,
) -> UnitQuaternion<f64> {
    let up = if gravity.norm() > 0.0 { -gravity.normalize() } else { Vector3::z() };
    let level = UnitQuaternion::rotation_between(&up, &Vector3::z())
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
    let residual = earth_from_sensor * world_from_sensor.inverse() * level.inverse();
    let (w, z) = (residual.w, residual.k);
    let twist = if w.hypot(z) > 1e-9 {
        UnitQuaternion::from_quaternion(Quaternion::new(w, 0.0, 0.0, z))
    } else {
        UnitQuaternion::identity()
    };
    twist * level
}

/// Time constant of the smoothing of the model's sensor acceleration in [`DriftCorrection::Gravity`], s.
pub const ACC_MODEL_TIME_CONSTANT_S: f64 = 0.1;

/// What the loop carries from one step to the next (default mode), world axes.
#[derive(Clone, Copy, Debug, Default)]
struct Carry {
    /// The sensor point's velocity at the previous sample (model: J_lin q̇), m/s.
    velocity: Vector3<f64>,
    /// Its acceleration from the accelerometer at the previous sample (R_m f + g), m/s².
    acc_measured: Vector3<f64>,
    /// Its acceleration from the model (difference of velocities), m/s².
    acc_model: Vector3<f64>,
}

struct Solve {
    rank: usize,
    smallest: f64,
    /// The sensor point's velocity J_lin q̇ (world axes, m/s) and the measured acceleration R_m f + g at this q.
    velocity: Vector3<f64>,
    acc_measured: Vector3<f64>,
}

/// Solves q̇ of the chain at configuration `q` for sample `k` into `qdot` (length dof); `h` is the step from the
/// previous sample.
///
/// Chains of at most [`ik_step::MAX`] joints take the fast path: forward kinematics of the moving bodies only,
/// the sensor Jacobian's columns and the damped least squares on the stack ([`ik_step`]), no allocation. Its
/// kinematics are the reference's operations in the same order (so the same bits); its solve is the certified
/// Cholesky step where that applies and otherwise the reference's SVD arithmetic on the stack. Longer chains,
/// and every step under [`with_reference_solver`], take the reference path ([`solve_reference`]).
#[allow(clippy::too_many_arguments)] // the fixed inputs of one step
fn solve(
    model: &Model,
    chain: &Chain,
    input: &IkInput,
    options: &IkOptions,
    targets: &Targets,
    scratch: &mut IkScratch,
    q: &[f64],
    k: usize,
    h: f64,
    carry: &Carry,
    qdot: &mut [f64],
) -> Result<Solve> {
    let m = chain.dof();
    if m > ik_step::MAX || REFERENCE_SOLVER.with(|f| f.get()) {
        return solve_reference(model, chain, input, options, targets, scratch, q, k, h, carry, qdot);
    }
    chain_kinematics(model, scratch, q)?;
    let report = options.mode == IkMode::Report;
    let mut angular = [Vector3::zeros(); ik_step::MAX];
    let mut lin = [Vector3::zeros(); ik_step::MAX];
    let world_from_sensor =
        sensor_columns(model, &scratch.ws, chain, &input.sensor, report, &mut angular[..m], &mut lin[..m]);
    let linear = targets.use_linear;
    let (rows, base) = if linear { (6, 3) } else { (3, 0) };
    let mut j = ik_step::Small::zeros(rows, m);
    for c in 0..m {
        for r in 0..3 {
            j.a[c][base + r] = angular[c][r];
            if linear {
                j.a[c][r] = lin[c][r];
            }
        }
    }
    let (w_target, acc_measured) =
        angular_target(model, chain, input, options, targets, &scratch.ws, &world_from_sensor, k, carry)?;
    let mut xi = [0.0; ik_step::MAX];
    xi[base..base + 3].copy_from_slice(w_target.as_slice());
    if linear {
        xi[..3].copy_from_slice(linear_target(options, targets, k, h, carry, &acc_measured).as_slice());
    }
    let (rank, smallest) = match ik_step::damped_solve(&j, &xi, options.damping, options.singular_threshold) {
        Some(step) => {
            qdot.copy_from_slice(&step.qdot[..m]);
            (step.rank, step.smallest)
        }
        None => {
            // Outside the stack solver's domain (non-finite J, invalid damping, no convergence): the reference
            // reports the error or takes its fallback.
            let jd = DMatrix::from_fn(rows, m, |r, c| j.a[c][r]);
            let xd = DVector::from_column_slice(&xi[..rows]);
            let (q, rank, smallest) = damped_solve_svd(&jd, &xd, options)?;
            qdot.copy_from_slice(q.as_slice());
            (rank, smallest)
        }
    };
    // nalgebra's 3 × dof by dof product (the reference path's `linear * qdot`): column by column, in this order.
    let mut velocity = lin[0] * qdot[0];
    for c in 1..m {
        velocity = lin[c] * qdot[c] + velocity;
    }
    Ok(Solve { rank, smallest, velocity, acc_measured })
}

/// [`forward_kinematics`] of the bodies the chain moves ([`IkScratch::moving`]), with the same operations, so
/// that `scratch.ws` then holds what a full forward kinematics at `q` would (the other joints being held at the
/// configuration of [`prepare`]'s forward kinematics on the same workspace).
fn chain_kinematics(model: &Model, scratch: &mut IkScratch, q: &[f64]) -> Result<()> {
    let Some(moving) = &scratch.moving else {
        return forward_kinematics(model, &mut scratch.ws, q);
    };
    if q.len() != model.nq() || q.iter().any(|x| !x.is_finite()) {
        // Its error, word for word.
        return forward_kinematics(model, &mut scratch.ws, q);
    }
    let poses = &mut scratch.ws.body_poses;
    for &b in moving {
        let joint = &model.joints()[b];
        let motion = match &joint.kind {
            JointKind::Revolute { axis } => {
                Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(axis, q[joint.q_index]))
            }
            JointKind::Prismatic { axis } => Isometry3::from_parts(
                Translation3::from(axis.into_inner() * q[joint.q_index]),
                UnitQuaternion::identity(),
            ),
            JointKind::Function(f) => f.pose(q),
            // Free-flyers are not in `moving` (IkScratch::new).
            JointKind::Fixed | JointKind::FreeFlyer => Isometry3::identity(),
        };
        let parent_pose = match joint.parent {
            Some(p) => poses[p],
            None => Isometry3::identity(),
        };
        poses[b] = parent_pose * joint.placement * motion;
    }
    Ok(())
}

/// [`sensor_jacobian_into`]'s columns (`angular`, `linear`: one per chain joint) from the poses in `ws`, with
/// `frame_jacobian`'s and its operations in the same order, for the chain's columns only and without the 6 × nv
/// matrix. Returns the model's world-from-sensor rotation.
fn sensor_columns(
    model: &Model,
    ws: &Workspace,
    chain: &Chain,
    sensor: &Isometry3<f64>,
    world_axes: bool,
    angular: &mut [Vector3<f64>],
    linear: &mut [Vector3<f64>],
) -> UnitQuaternion<f64> {
    let frame = &model.frames()[chain.to];
    let world_from_frame = ws.body_poses[frame.body] * frame.placement;
    let p = world_from_frame.translation.vector;
    let rt = world_from_frame.rotation.inverse().to_rotation_matrix();
    let rt = rt.matrix();
    let r_fs_t = sensor.rotation.inverse().to_rotation_matrix();
    let r_wf = world_from_frame.rotation.to_rotation_matrix();
    let offset = sensor.translation.vector;
    for (c, &b) in chain.joints.iter().enumerate() {
        let joint_pose = &ws.body_poses[b];
        // The frame Jacobian's column in world axes, then in the frame's (ReferenceFrame::Local).
        let (v_world, w_world) = match &model.joints()[b].kind {
            JointKind::Revolute { axis } => {
                let a = joint_pose.rotation * axis.into_inner();
                (a.cross(&(p - joint_pose.translation.vector)), a)
            }
            JointKind::Prismatic { axis } => (joint_pose.rotation * axis.into_inner(), Vector3::zeros()),
            // A chain has 1-DOF joints only (Chain::new).
            JointKind::Fixed | JointKind::FreeFlyer | JointKind::Function(_) => (Vector3::zeros(), Vector3::zeros()),
        };
        let v_local = rt * v_world;
        let w_local = rt * w_world;
        angular[c] = if world_axes { r_wf * w_local } else { r_fs_t * w_local };
        linear[c] = r_wf * (v_local + w_local.cross(&offset));
    }
    world_from_frame.rotation * sensor.rotation
}

/// [`solve`] by the reference path: full [`forward_kinematics`], the 6 × nv frame Jacobian, heap matrices and
/// the SVD ([`damped_solve_svd`]) at every step.
#[allow(clippy::too_many_arguments)] // the fixed inputs of one step
fn solve_reference(
    model: &Model,
    chain: &Chain,
    input: &IkInput,
    options: &IkOptions,
    targets: &Targets,
    scratch: &mut IkScratch,
    q: &[f64],
    k: usize,
    h: f64,
    carry: &Carry,
    qdot: &mut [f64],
) -> Result<Solve> {
    forward_kinematics(model, &mut scratch.ws, q)?;
    let report = options.mode == IkMode::Report;
    let world_from_sensor = sensor_jacobian_into(model, scratch, chain, &input.sensor, report)?;
    let m = chain.dof();
    let linear = targets.use_linear;
    let rows = if linear { 6 } else { 3 };
    let base = if linear { 3 } else { 0 };
    let mut j = DMatrix::zeros(rows, m);
    let mut xi = DVector::zeros(rows);
    for c in 0..m {
        for r in 0..3 {
            j[(base + r, c)] = scratch.angular[(r, c)];
            if linear {
                j[(r, c)] = scratch.linear[(r, c)];
            }
        }
    }
    let (w_target, acc_measured) =
        angular_target(model, chain, input, options, targets, &scratch.ws, &world_from_sensor, k, carry)?;
    for r in 0..3 {
        xi[base + r] = w_target[r];
    }
    if linear {
        let v = linear_target(options, targets, k, h, carry, &acc_measured);
        for r in 0..3 {
            xi[r] = v[r];
        }
    }
    let (q, rank, smallest) = damped_solve_svd(&j, &xi, options)?;
    let velocity = &scratch.linear * &q;
    qdot.copy_from_slice(q.as_slice());
    Ok(Solve { velocity: Vector3::new(velocity[0], velocity[1], velocity[2]), rank, smallest, acc_measured })
}

/// The target angular velocity of sample `k` (the angular rows of ξ: sensor axes, or world axes in report mode)
/// with the drift correction, and the measured acceleration of the sensor point `R_m f + g` (world axes, m/s²;
/// zero in report mode), from the model's `world_from_sensor` and the poses in `ws`.
#[allow(clippy::too_many_arguments)] // the fixed inputs of one step
fn angular_target(
    model: &Model,
    chain: &Chain,
    input: &IkInput,
    options: &IkOptions,
    targets: &Targets,
    ws: &Workspace,
    world_from_sensor: &UnitQuaternion<f64>,
    k: usize,
    carry: &Carry,
) -> Result<(Vector3<f64>, Vector3<f64>)> {
    let world_from_sensor = *world_from_sensor;
    let report = options.mode == IkMode::Report;
    let mut w_target = targets.angular[k];
    // With a parent sensor: the model's parent sensor, and the child's angular velocity relative to it.
    let world_from_parent = match (&input.parent, &targets.parent, chain.from) {
        (Some(p), Some(pt), Some(from)) => {
            let r = (frame_pose(model, ws, from)? * p.sensor).rotation;
            w_target -= world_from_sensor.inverse() * r * pt.angular[k];
            Some(r)
        }
        _ => None,
    };
    let mut acc_measured = Vector3::zeros();
    if !report {
        acc_measured = world_from_sensor * targets.acc[k] + options.gravity;
        let gain = options.correction_gain;
        match targets.correction {
            DriftCorrection::None => {}
            DriftCorrection::Gravity | DriftCorrection::GravityMagnetometer { .. } => {
                let g2 = options.gravity.norm_squared();
                if gain > 0.0 && g2 > 0.0 {
                    let up_measured = targets.acc[k] - world_from_sensor.inverse() * carry.acc_model;
                    let up_model = -(world_from_sensor.inverse() * options.gravity);
                    w_target += gain * up_measured.cross(&up_model) / g2;
                }
                if let (DriftCorrection::GravityMagnetometer { magnetometer_gain }, Some((mag, reference))) =
                    (targets.correction, &targets.magnetometer)
                    && g2 > 0.0
                {
                    let up = -options.gravity / g2.sqrt();
                    let horizontal = |v: Vector3<f64>| v - up * up.dot(&v);
                    let (h_meas, h_ref) = (horizontal(world_from_sensor * mag[k]), horizontal(*reference));
                    let angle = up.dot(&h_meas.cross(&h_ref)).atan2(h_meas.dot(&h_ref));
                    if angle.is_finite() {
                        w_target += magnetometer_gain * angle * (world_from_sensor.inverse() * up);
                    }
                }
            }
            DriftCorrection::Estimate { heading, .. } => {
                if let Some(o) = &targets.orientation
                    && gain > 0.0
                {
                    // The model's world-from-sensor (relative to the parent's estimate when there is one) against
                    // the estimate, both in the model world; the error in sensor axes.
                    let model = match (world_from_parent, &targets.parent) {
                        (Some(r), Some(pt)) => {
                            pt.earth_from_world.inverse() * pt.orientation[k] * r.inverse() * world_from_sensor
                        }
                        _ => world_from_sensor,
                    };
                    let estimate = targets.earth_from_world.inverse() * o[k];
                    let mut err = (model.inverse() * estimate).scaled_axis();
                    if !heading && options.gravity.norm() > 0.0 {
                        let up = -options.gravity.normalize();
                        let mut e_world = model * err;
                        e_world -= up * up.dot(&e_world);
                        err = model.inverse() * e_world;
                    }
                    w_target += gain * err;
                }
            }
        }
    }
    Ok((w_target, acc_measured))
}

/// The linear rows of ξ at sample `k` (world axes, m/s): report mode's processed velocity, or the trapezoid
/// from the model's own velocity at the previous sample, leaking toward zero.
fn linear_target(
    options: &IkOptions,
    targets: &Targets,
    k: usize,
    h: f64,
    carry: &Carry,
    acc_measured: &Vector3<f64>,
) -> Vector3<f64> {
    match &targets.linear {
        Some(l) => l[k],
        None if k == 0 => Vector3::zeros(),
        None => carry.velocity * (1.0 - options.velocity_leak * h) + 0.5 * h * (carry.acc_measured + acc_measured),
    }
}

thread_local! {
    static REFERENCE_SOLVER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` with every IK step on this thread solved by the reference path (full forward kinematics, heap
/// matrices, the SVD at every step: what the fast path is tested against, `tests/imu_ik.rs`); not for production
/// use.
#[doc(hidden)]
pub fn with_reference_solver<T>(f: impl FnOnce() -> T) -> T {
    REFERENCE_SOLVER.with(|c| c.set(true));
    let out = f();
    REFERENCE_SOLVER.with(|c| c.set(false));
    out
}

/// `J⁺ ξ` by damped least squares, the rank (singular values above the threshold) and σ_min: the reference path
/// (heap matrices, the SVD at every step), which `ik_step` reproduces on the stack.
///
/// Should `linalg::svd` (one-sided Jacobi) fail to converge (it did, on a 6 × 6 arm Jacobian, before its
/// tolerance became dgesvj's √m·ε; the case is a test), the SVD of Jᵀ is tried next (the damped inverse of Jᵀ
/// is the transpose of J's), then the damped normal equations by Cholesky, whose rank is then unknown
/// (reported as 0, σ_min as NaN).
fn damped_solve_svd(j: &DMatrix<f64>, xi: &DVector<f64>, options: &IkOptions) -> Result<(DVector<f64>, usize, f64)> {
    let m = j.ncols();
    let (inv, transposed) = match damped_pseudo_inverse(j, options.damping) {
        Ok(inv) => (inv, false),
        Err(Error::Numerical { .. }) => match damped_pseudo_inverse(&j.transpose(), options.damping) {
            Ok(inv) => (inv, true),
            Err(Error::Numerical { operation, message }) => {
                let lambda = match options.damping {
                    Damping::Constant(l) => l,
                    Damping::Adaptive { lambda_max, .. } => lambda_max,
                }
                .max(1e-9);
                let jt = j.transpose();
                let normal = &jt * j + DMatrix::identity(m, m) * lambda * lambda;
                let chol = normal.cholesky().ok_or(Error::Numerical { operation, message })?;
                return Ok((chol.solve(&(jt * xi)), 0, f64::NAN));
            }
            Err(e) => return Err(e),
        },
        Err(e) => return Err(e),
    };
    let qdot = if transposed { inv.matrix.transpose() * xi } else { &inv.matrix * xi };
    let mut rank = inv.rank.min(m);
    if inv.smallest_singular_value < options.singular_threshold {
        rank = match pseudo_inverse(j, Some(0.0)).or_else(|_| pseudo_inverse(&j.transpose(), Some(0.0))) {
            Ok(p) => p.singular_values.iter().filter(|&&s| s > options.singular_threshold).count(),
            Err(_) => 0,
        };
    }
    Ok((qdot, rank, inv.smallest_singular_value))
}

fn check_input(model: &Model, input: &IkInput, index: &str) -> Result<()> {
    if input.initial_q.len() != model.nq() {
        return Err(Error::shape(format!("IK input{index}: initial_q"), model.nq(), input.initial_q.len()));
    }
    if !input.sensor.translation.vector.iter().all(|x| x.is_finite())
        || !input.sensor.rotation.coords.iter().all(|x| x.is_finite())
    {
        return Err(Error::invalid(format!("IK input{index}: sensor placement"), "is not finite"));
    }
    Ok(())
}

/// Inverse kinematics over time of one IMU recording (module docs). Returns the trajectory at the IMU's times.
///
/// Errors: an initial q of the wrong length or not finite, an invalid recording or options, the processing
/// errors of report mode, a recording too short for the filters.
pub fn ik(model: &Model, chain: &Chain, input: &IkInput, options: &IkOptions) -> Result<IkOutput> {
    let mut scratch = IkScratch::new(model, chain);
    check_options(options)?;
    ik_with(model, chain, input, options, &mut scratch, "")
}

fn ik_with(
    model: &Model,
    chain: &Chain,
    input: &IkInput,
    options: &IkOptions,
    scratch: &mut IkScratch,
    index: &str,
) -> Result<IkOutput> {
    check_input(model, input, index)?;
    let targets = prepare(model, chain, input, options, &mut scratch.ws)?;
    let imu = &input.imu;
    let n = imu.len();
    let t = &imu.time;
    let m = chain.dof();
    let (nq, nv) = (model.nq(), model.nv());
    let mut qs = vec![0.0; n * nq];
    let mut qd = vec![0.0; n * m];
    qs[..nq].copy_from_slice(&input.initial_q);
    let mut rank_drops = Vec::new();
    let (mut velocity_holds, mut position_holds) = (0, 0);
    let vlim = options.velocity_limit.unwrap_or(f64::INFINITY);
    let plim = options.position_limit.unwrap_or(f64::INFINITY);
    let mut note = |s: &Solve, k: usize| {
        if !(s.smallest >= options.singular_threshold) {
            rank_drops.push(RankDrop { sample: k, time: t[k], rank: s.rank, smallest_singular_value: s.smallest });
        }
    };
    let report = options.mode == IkMode::Report;
    let mut q = input.initial_q.clone();
    let mut q_pred = q.clone();
    let mut carry = Carry::default();
    // Report: q̇(0) = 0 (Algorithm 2 line 2). Default: q̇(0) solved at q₀ (the linear rows start at rest).
    if !report {
        let s = solve(model, chain, input, options, &targets, scratch, &q, 0, 0.0, &carry, &mut qd[..m])?;
        note(&s, 0);
        carry = Carry { velocity: s.velocity, acc_measured: s.acc_measured, acc_model: Vector3::zeros() };
    }
    let mut next = vec![0.0; m];
    for k in 0..n - 1 {
        let h = t[k + 1] - t[k];
        if report {
            // q̇(i+1) = J(q(i))⁺ ξ̇(i), as written.
            let s = solve(model, chain, input, options, &targets, scratch, &q, k, h, &carry, &mut next)?;
            note(&s, k);
        } else {
            // Heun: predict with q̇(k), solve at the prediction for sample k+1, average, solve again.
            q_pred.copy_from_slice(&q);
            for c in 0..m {
                q_pred[chain.q_index[c]] = q[chain.q_index[c]] + h * qd[k * m + c];
            }
            solve(model, chain, input, options, &targets, scratch, &q_pred, k + 1, h, &carry, &mut next)?;
            for c in 0..m {
                // The continuity limit applies to the predictor's velocity too.
                let v = if next[c].abs() > vlim { qd[k * m + c] } else { next[c] };
                q_pred[chain.q_index[c]] = q[chain.q_index[c]] + 0.5 * h * (qd[k * m + c] + v);
            }
            let s = solve(model, chain, input, options, &targets, scratch, &q_pred, k + 1, h, &carry, &mut next)?;
            note(&s, k + 1);
            // The model's acceleration, smoothed over ACC_MODEL_TIME_CONSTANT_S: differentiating inside the
            // correction loop would otherwise feed the correction's own steps back into it.
            let alpha = h / (ACC_MODEL_TIME_CONSTANT_S + h);
            carry = Carry {
                acc_model: carry.acc_model + alpha * ((s.velocity - carry.velocity) / h - carry.acc_model),
                velocity: s.velocity,
                acc_measured: s.acc_measured,
            };
        }
        // Continuity limit (line 11, with its `>`), every joint.
        for c in 0..m {
            if next[c].abs() > vlim {
                next[c] = qd[k * m + c];
                velocity_holds += 1;
            }
        }
        // Trapezoid with its ½, joint c for joint c (line 16), then the joint limit (line 21).
        for c in 0..m {
            let qi = chain.q_index[c];
            let value = q[qi] + 0.5 * h * (qd[k * m + c] + next[c]);
            if value.abs() > plim {
                position_holds += 1;
            } else {
                q[qi] = value;
            }
        }
        qs[(k + 1) * nq..(k + 2) * nq].copy_from_slice(&q);
        qd[(k + 1) * m..(k + 2) * m].copy_from_slice(&next);
    }
    // q̈ by central differences of q̇.
    let dt = imu.sample_period()?;
    let mut v = vec![0.0; n * nv];
    let mut a = vec![0.0; n * nv];
    for c in 0..m {
        let col: Vec<f64> = (0..n).map(|k| qd[k * m + c]).collect();
        let acc = signal::gradient_uniform(&col, dt, EdgeOrder::First)?;
        let vi = chain.v_index[c];
        for k in 0..n {
            v[k * nv + vi] = col[k];
            a[k * nv + vi] = acc[k];
        }
    }
    let cutoff_hz = targets.cutoff_hz;
    Ok(IkOutput {
        trajectory: Trajectory { time: t.clone(), nq, nv, q: qs, v, a },
        rank_drops,
        velocity_holds,
        position_holds,
        cutoff_hz,
    })
}

/// Inverse kinematics of many trajectories at once (module docs, "Batch"): one [`IkOutput`] per input, in
/// order. On [`Backend::Cpu`] the inputs are split in contiguous blocks over all cores; on [`Backend::Gpu`]
/// the time loop runs on the device (module docs, "Batch").
///
/// Errors: the first failing input's error, its index named (`IK input #i`); on [`Backend::Gpu`],
/// [`Error::Gpu`] for what the kernel does not support (a parent sensor, [`DriftCorrection::Estimate`], more
/// than 8 joints) and for device failures.
pub fn ik_batch(
    backend: &Backend,
    model: &Model,
    chain: &Chain,
    inputs: &[IkInput],
    options: &IkOptions,
) -> Result<Vec<IkOutput>> {
    if let Backend::Gpu(ctx) = backend {
        #[cfg(feature = "gpu")]
        return super::ik_gpu::ik_batch(ctx, model, chain, inputs, options);
        #[cfg(not(feature = "gpu"))]
        ctx.unreachable();
    }
    check_options(options)?;
    let threads = crate::compute::available_threads().clamp(1, inputs.len().max(1));
    let block = inputs.len().div_ceil(threads).max(1);
    let mut results: Vec<Option<Result<IkOutput>>> = (0..inputs.len()).map(|_| None).collect();
    std::thread::scope(|s| {
        for (b, (ins, outs)) in inputs.chunks(block).zip(results.chunks_mut(block)).enumerate() {
            s.spawn(move || {
                let mut scratch = IkScratch::new(model, chain);
                for (i, (input, out)) in ins.iter().zip(outs.iter_mut()).enumerate() {
                    let index = format!(" #{}", b * block + i);
                    *out = Some(ik_with(model, chain, input, options, &mut scratch, &index));
                }
            });
        }
    });
    collect_batch(results)
}

/// The per-input results of a batch, in order, or the first error with its input's index in the message
/// (`IK input #i: …`); an input no worker reached is an error too. Shared by both backends' batches.
pub(crate) fn collect_batch<T>(results: Vec<Option<Result<T>>>) -> Result<Vec<T>> {
    results
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            r.unwrap_or_else(|| Err(Error::invalid(format!("IK input #{i}"), "was not processed"))).map_err(|e| match e
            {
                Error::InvalidInput { what, message } if !what.contains('#') => {
                    Error::InvalidInput { what: format!("IK input #{i}: {what}"), message }
                }
                other => other,
            })
        })
        .collect()
}

/// The model's world-from-sensor rotation matrix at `q` (for [`ReportFrames`]).
pub fn world_from_sensor(model: &Model, chain: &Chain, sensor: &Isometry3<f64>, q: &[f64]) -> Result<Matrix3<f64>> {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, q)?;
    Ok(*sensor_pose(model, &ws, chain, sensor)?.rotation.to_rotation_matrix().matrix())
}

/// One input's per-sample targets as [`ik`] prepares them on the CPU (bias removal, report mode's Algorithms
/// 4–7), for the GPU kernel (`imu::ik_gpu`, `compute::gpu::ik`), which runs the time loop only.
#[cfg_attr(not(feature = "gpu"), allow(dead_code))]
pub(crate) struct GpuTargets {
    /// The target angular velocity: sensor axes, bias removed (default) or world axes (report), rad/s.
    pub(crate) angular: Vec<Vector3<f64>>,
    /// Default mode: the specific force, sensor axes, bias removed, m/s². Report mode with linear rows: the
    /// sensor's velocity, world axes, m/s. Otherwise zeros.
    pub(crate) second: Vec<Vector3<f64>>,
    /// Report mode: Algorithm 5's cutoff, Hz.
    pub(crate) cutoff_hz: Option<f64>,
}

/// [`check_input`] and [`prepare`] of one input, for the GPU kernel (`index` as in [`ik_batch`]'s messages).
#[cfg_attr(not(feature = "gpu"), allow(dead_code))]
pub(crate) fn gpu_targets(
    model: &Model,
    chain: &Chain,
    input: &IkInput,
    options: &IkOptions,
    ws: &mut Workspace,
    index: &str,
) -> Result<GpuTargets> {
    check_input(model, input, index)?;
    let t = prepare(model, chain, input, options, ws)?;
    let n = t.angular.len();
    let second = match (options.mode, t.linear) {
        (IkMode::Default, _) => t.acc,
        (IkMode::Report, Some(v)) => v,
        (IkMode::Report, None) => vec![Vector3::zeros(); n],
    };
    Ok(GpuTargets { angular: t.angular, second, cutoff_hz: t.cutoff_hz })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ik_step::Small;

    fn lcg(seed: u64) -> impl FnMut() -> f64 {
        let mut seed = seed;
        move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    fn small(j: &DMatrix<f64>) -> Small {
        let mut s = Small::zeros(j.nrows(), j.ncols());
        for c in 0..j.ncols() {
            for r in 0..j.nrows() {
                s.a[c][r] = j[(r, c)];
            }
        }
        s
    }

    fn stack_xi(xi: &DVector<f64>) -> [f64; ik_step::MAX] {
        let mut x = [0.0; ik_step::MAX];
        x[..xi.len()].copy_from_slice(xi.as_slice());
        x
    }

    /// The certified path gives the SVD path's step wherever it applies (1e-12 relative), declines near
    /// singularities, and both agree on the rank report; the stack SVD path gives the reference's bits.
    #[test]
    fn certified_solve_equals_the_svd_path_and_declines_near_singularities() {
        let mut u = lcg(11);
        let (mut taken, mut declined) = (0, 0);
        for case in 0..3000 {
            let rows = [3, 6][case % 2];
            let m = 1 + case % 6;
            let mut j = DMatrix::from_fn(rows, m, |_, _| u());
            if case % 5 == 0 {
                // Nearly dependent columns: σ_min near or below the threshold.
                let scale = 10f64.powf(-1.0 - 3.0 * (u() + 0.5));
                let c0 = j.column(0).clone_owned();
                if m > 1 {
                    let noise = DVector::from_fn(rows, |_, _| u() * scale);
                    j.set_column(m - 1, &(c0 + noise));
                }
            }
            if case % 37 == 0 && m > 1 {
                // Exactly dependent, and a zero column: rank-deficient in exact arithmetic.
                let c0 = j.column(0).clone_owned();
                j.set_column(m - 1, &c0);
                j.column_mut(0).fill(0.0);
            }
            let xi = DVector::from_fn(rows, |_, _| u());
            for damping in [
                Damping::Adaptive { threshold: 0.02, lambda_max: 0.05 },
                Damping::Constant(0.03),
                Damping::Constant(0.0),
            ] {
                let options = IkOptions { damping, ..IkOptions::default() };
                let reference = damped_solve_svd(&j, &xi, &options).unwrap();
                let svd = ik_step::svd_damped_solve(&small(&j), &stack_xi(&xi), damping, options.singular_threshold)
                    .expect("the stack SVD path takes every finite J with valid damping");
                for c in 0..m {
                    assert_eq!(svd.qdot[c].to_bits(), reference.0[c].to_bits(), "case {case}, {damping:?}");
                }
                assert_eq!(svd.rank, reference.1, "case {case}");
                assert_eq!(svd.smallest.to_bits(), reference.2.to_bits(), "case {case}");
                match ik_step::certified_solve(&small(&j), &stack_xi(&xi), damping, options.singular_threshold) {
                    Some(step) => {
                        taken += 1;
                        let scale = reference.0.amax().max(1e-300);
                        let err = (0..m).map(|c| (step.qdot[c] - reference.0[c]).abs()).fold(0.0, f64::max) / scale;
                        assert!(err < 1e-12, "case {case}: {err:e}");
                        assert_eq!(step.rank, reference.1, "case {case}");
                        assert!(
                            reference.2 >= step.smallest * (1.0 - 1e-12),
                            "case {case}: σ_min {} below the bound {}",
                            reference.2,
                            step.smallest
                        );
                    }
                    None => {
                        declined += 1;
                        if damping != Damping::Constant(0.0) {
                            assert!(
                                reference.2 < 0.02 * (1.0 + 1e-9),
                                "case {case}: declined at σ_min {}",
                                reference.2
                            );
                        }
                    }
                }
            }
        }
        assert!(taken > 4000 && declined > 3200, "taken {taken}, declined {declined}");
    }

    /// `ik_step::damped_solve` (the certificate, then the near-singular eigenvalue step, then the SVD) against
    /// the reference's SVD step on random, nearly dependent and rank-deficient matrices (3 or 6 rows, 1–6
    /// columns): q̇ within 1e-10 relative (measured 9.6e-13), the same rank, σ_min within 1e-9 relative or
    /// 1e-11 absolute.
    #[test]
    fn the_near_singular_step_equals_the_svd_paths() {
        let mut u = lcg(13);
        let (mut near, mut worst) = (0, 0.0f64);
        for case in 0..3000 {
            let rows = [3, 6][case % 2];
            let m = 1 + case % 6;
            let mut j = DMatrix::from_fn(rows, m, |_, _| u());
            if case % 2 == 0 && m > 1 {
                let scale = 10f64.powf(-1.0 - 3.0 * (u() + 0.5));
                let c0 = j.column(0).clone_owned();
                let noise = DVector::from_fn(rows, |_, _| u() * scale);
                j.set_column(m - 1, &(c0 + noise));
            }
            if case % 37 == 0 && m > 1 {
                let c0 = j.column(0).clone_owned();
                j.set_column(m - 1, &c0);
            }
            let xi = DVector::from_fn(rows, |_, _| u());
            let damping = Damping::Adaptive { threshold: 0.02, lambda_max: 0.05 };
            let options = IkOptions { damping, ..IkOptions::default() };
            let reference = damped_solve_svd(&j, &xi, &options).unwrap();
            let step = ik_step::damped_solve(&small(&j), &stack_xi(&xi), damping, options.singular_threshold).unwrap();
            if reference.2 < 0.02 {
                near += 1;
            }
            let scale = reference.0.amax().max(1e-300);
            let err = (0..m).map(|c| (step.qdot[c] - reference.0[c]).abs()).fold(0.0, f64::max) / scale;
            worst = worst.max(err);
            assert!(err < 1e-10, "case {case}: q̇ {err:e}");
            assert_eq!(step.rank, reference.1, "case {case}");
            if reference.2 < 0.02 {
                assert!((step.smallest - reference.2).abs() <= 1e-9 * reference.2 + 1e-11, "case {case}");
            }
        }
        eprintln!("near-singular {near} of 3000; q̇ within {worst:.1e}");
        assert!(near > 500, "{near}");
    }

    /// One step of the fast path ([`solve`]) against the reference path ([`solve_reference`]) at random
    /// configurations and loop states of the 6-DOF arm (default mode, the gravity correction, the linear rows):
    /// the kinematics bit for bit, q̇ within 1e-12 relative (bit for bit where the SVD decides), the same rank
    /// report, the same carried velocity.
    /// The 6-DOF arm with its palm sensor as `sim::imu_eval::ArmCase::arm6` places it (written here: `imu` may not
    /// import `sim`), and `samples` readings at 60 Hz: at rest for the first 1.5 s (the specific force of gravity,
    /// no rotation), then random rates and forces — the step comparison needs varied targets, not a real motion.
    fn arm6_case(samples: usize, seed: u64) -> (Model, Chain, IkInput, Vector3<f64>) {
        let model = crate::model::builtin("arm6").unwrap();
        let chain = Chain::new(&model, "world", "palm").unwrap();
        let q0 = vec![0.2, 0.8, -0.3, 0.9, 0.4, 0.5];
        let sensor = Isometry3::from_parts(
            Translation3::new(0.0, 0.02, 0.015),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 10f64.to_radians())
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 5f64.to_radians()),
        );
        let mut ws = Workspace::new(&model);
        forward_kinematics(&model, &mut ws, &q0).unwrap();
        let palm = crate::model::frame_pose(&model, &ws, chain.to).unwrap();
        let gravity = palm.translation.vector.normalize() * 9.81;
        let at_rest = (palm * sensor).rotation.inverse() * (-gravity);
        let mut u = lcg(seed);
        let (mut time, mut gyro, mut acc) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..samples {
            let t = k as f64 / 60.0;
            time.push(t);
            if t < 1.5 {
                gyro.push([0.0; 3]);
                acc.push([at_rest.x, at_rest.y, at_rest.z]);
            } else {
                gyro.push([2.0 * u(), 2.0 * u(), 2.0 * u()]);
                acc.push([at_rest.x + 4.0 * u(), at_rest.y + 4.0 * u(), at_rest.z + 4.0 * u()]);
            }
        }
        let input = IkInput {
            imu: ImuRecording { time, gyro, acc, mag: None },
            initial_q: q0,
            sensor,
            report_frames: None,
            parent: None,
        };
        (model, chain, input, gravity)
    }

    /// The fast step against the reference step on random arm6 states; `eigen`: near-singular steps by the
    /// eigenvalue path (else by the stack SVD, the reference's arithmetic). Returns (certified, by the SVD, by
    /// the eigenvalue path, the eigenvalue path's largest relative q̇ difference).
    fn fast_against_reference(eigen: bool) -> (usize, usize, usize, f64) {
        let (model, chain, input, gravity) = arm6_case(200, 3);
        let (model, chain) = (&model, &chain);
        let mut u = lcg(5);
        let (mut certified, mut by_svd, mut by_eigen) = (0, 0, 0);
        let mut eigen_err = 0.0f64;
        for options in [
            IkOptions { rest_window: Some((0.0, 1.5)), gravity, ..IkOptions::default() },
            IkOptions {
                mode: IkMode::Report,
                rest_window: Some((0.0, 1.5)),
                gravity,
                damping: Damping::Constant(0.03),
                ..IkOptions::default()
            },
        ] {
            let mut scratch = IkScratch::new(model, chain);
            let mut reference_scratch = IkScratch::new(model, chain);
            let targets = prepare(model, chain, &input, &options, &mut scratch.ws).unwrap();
            prepare(model, chain, &input, &options, &mut reference_scratch.ws).unwrap();
            for trial in 0..3000 {
                let mut q = input.initial_q.clone();
                for &qi in &chain.q_index {
                    q[qi] += 3.0 * u();
                }
                if trial % 4 == 0 {
                    // Near the aligned-shoulder singularity (joints 1 and 3 about the same axis at q2 = 0).
                    q[chain.q_index[1]] = 1e-3 * u();
                }
                let k = 1 + trial % 190;
                let carry = Carry {
                    velocity: Vector3::new(u(), u(), u()),
                    acc_measured: Vector3::new(u(), u(), u()) * 10.0,
                    acc_model: Vector3::new(u(), u(), u()) * 10.0,
                };
                let h = 1.0 / 60.0;
                let mut fast = vec![0.0; chain.dof()];
                let mut slow = vec![0.0; chain.dof()];
                let mut step =
                    || solve(model, chain, &input, &options, &targets, &mut scratch, &q, k, h, &carry, &mut fast);
                let a = if eigen { step() } else { ik_step::with_svd_near_singularities(step) }.unwrap();
                let b = solve_reference(
                    model,
                    chain,
                    &input,
                    &options,
                    &targets,
                    &mut reference_scratch,
                    &q,
                    k,
                    h,
                    &carry,
                    &mut slow,
                )
                .unwrap();
                // The kinematics: the moving bodies' poses and the sensor Jacobian's columns.
                assert_eq!(scratch.ws.body_poses, reference_scratch.ws.body_poses, "trial {trial}");
                let mut ang = [Vector3::zeros(); 6];
                let mut lin = [Vector3::zeros(); 6];
                let report = options.mode == IkMode::Report;
                sensor_columns(model, &scratch.ws, chain, &input.sensor, report, &mut ang, &mut lin);
                for c in 0..chain.dof() {
                    for r in 0..3 {
                        assert_eq!(ang[c][r].to_bits(), reference_scratch.angular[(r, c)].to_bits());
                        assert_eq!(lin[c][r].to_bits(), reference_scratch.linear[(r, c)].to_bits());
                    }
                }
                assert_eq!(a.acc_measured, b.acc_measured);
                let scale = slow.iter().fold(1e-300f64, |m, x| m.max(x.abs()));
                let err = fast.iter().zip(&slow).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale;
                let bound = match options.damping {
                    Damping::Adaptive { threshold, .. } => threshold.max(options.singular_threshold),
                    _ => options.singular_threshold,
                };
                if !eigen && a.smallest == b.smallest {
                    // The SVD decided: the reference's arithmetic.
                    by_svd += 1;
                    assert_eq!(fast, slow, "trial {trial}");
                    assert_eq!(a.velocity, b.velocity, "trial {trial}");
                } else if a.smallest != bound {
                    // The eigenvalue path (or, where it declined, the SVD): σ_min and the step to rounding.
                    by_eigen += 1;
                    assert!(eigen, "trial {trial}");
                    // σ_min² carries the rounding of A (about ε‖A‖): σ_min to 1e-9 relative, or 1e-11 absolute when tiny.
                    assert!(
                        (a.smallest - b.smallest).abs() <= 1e-9 * b.smallest + 1e-11,
                        "trial {trial}: σ_min {:e} against {:e}",
                        a.smallest,
                        b.smallest
                    );
                    eigen_err = eigen_err.max(err);
                } else {
                    certified += 1;
                    assert!(a.smallest <= b.smallest, "trial {trial}: the bound exceeds σ_min");
                    let verr = (a.velocity - b.velocity).amax() / b.velocity.amax().max(1e-300);
                    assert!(verr < 1e-11, "trial {trial}: velocity {verr:e}");
                }
                // The eigenvalue path's Cholesky of A + λ² I and the SVD's V diag(σ/(σ²+λ²)) Uᵀ round differently:
                // near the threshold λ → 0 and A + λ² I has a condition number of a few thousand.
                let tolerance = if eigen { 1e-11 } else { 1e-12 };
                assert!(err < tolerance, "trial {trial}: q̇ {err:e}");
                assert_eq!(a.rank, b.rank, "trial {trial}");
                assert_eq!(a.smallest >= options.singular_threshold, b.smallest >= options.singular_threshold);
            }
        }
        (certified, by_svd, by_eigen, eigen_err)
    }

    #[test]
    fn the_fast_step_gives_the_reference_step_on_random_arm6_states() {
        let (certified, by_svd, by_eigen, _) = fast_against_reference(false);
        eprintln!("certified {certified}, by the SVD {by_svd}");
        assert!(certified > 1000 && by_svd > 500 && by_eigen == 0, "certified {certified}, by the SVD {by_svd}");
        let (certified, by_svd, by_eigen, err) = fast_against_reference(true);
        eprintln!("certified {certified}, by the SVD {by_svd}, by the eigenvalue path {by_eigen} (q̇ within {err:.1e})");
        assert!(certified > 1000 && by_eigen > 300, "certified {certified}, by the SVD {by_svd}, eigen {by_eigen}");
        assert!(err < 1e-11, "{err:e}");
    }
}
