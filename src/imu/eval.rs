//! The report's Table 6 on simulated data with ground truth: the share of samples whose joint-angle error
//! exceeds 1°, 3° and 5°, per joint, for the 3-DOF arm (arm stretched down making circles, sensor on the wrist)
//! and the 6-DOF arm (free movement, sensor on the palm), in report mode and default mode, with an ideal sensor
//! and with consumer-grade errors ([`ImuErrors::consumer`]).
//!
//! The report's own figures were errors against the sensor's built-in angles, not against a ground truth; here
//! the truth is the simulated trajectory ([`crate::sim::imu::simulate_imu`]).
//!
//! ## The motions (60 Hz, the report's rate)
//! Both start with [`REST_S`] seconds at rest (the rest window of the bias, gravity and offsets), then the
//! joints follow `q₀ + E(t) a sin(2π f t + φ)` with a quintic ramp `E` from 0 to 1 over one second, so q, q̇
//! and q̈ are analytic. Peak joint speeds stay below the report's 90°/s continuity limit and joint values within
//! its ±90°, so neither limit cuts the truth. The model world's gravity points along the arm at `q₀` (the arm
//! hangs), away from the shoulder's singularity (joints 1 and 3 aligned at q₂ = 0).

use super::ik::{Chain, IkInput, IkMode, IkOptions, ik};
use super::orientation::ImuRecording;
use crate::model::{Model, Trajectory, Workspace, builtin, forward_kinematics, frame_pose};
use crate::sim::SimRng;
use crate::sim::imu::{ImuErrors, ImuPlacement, simulate_imu};
use crate::{Error, Result};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::PI;
use std::fmt::Write;

/// Rest at the start of the evaluation motions, s.
pub const REST_S: f64 = 2.0;
/// Sample rate of the evaluation, Hz (the report's Pocket-IMU).
pub const RATE_HZ: f64 = 60.0;
/// The error thresholds of Table 6, degrees.
pub const THRESHOLDS_DEG: [f64; 3] = [1.0, 3.0, 5.0];

/// A motion of an arm: nominal pose, amplitudes (rad), frequencies (Hz) and phases (rad), one per joint.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmMotion {
    pub q0: Vec<f64>,
    pub amplitude: Vec<f64>,
    pub frequency_hz: Vec<f64>,
    pub phase: Vec<f64>,
}

impl ArmMotion {
    /// The 3-DOF arm stretched down making circles: the two swings a quarter period apart, a slow twist.
    pub fn arm3_circles() -> Self {
        ArmMotion {
            q0: vec![0.2, 0.8, -0.3],
            amplitude: vec![0.35, 0.35, 0.2],
            frequency_hz: vec![0.4, 0.4, 0.4],
            phase: vec![0.0, PI / 2.0, PI / 4.0],
        }
    }

    /// The 6-DOF arm in free movement: every joint at its own frequency.
    pub fn arm6_free() -> Self {
        ArmMotion {
            q0: vec![0.2, 0.8, -0.3, 0.9, 0.4, 0.5],
            amplitude: vec![0.3, 0.3, 0.25, 0.35, 0.3, 0.3],
            frequency_hz: vec![0.35, 0.45, 0.3, 0.5, 0.6, 0.55],
            phase: vec![0.0, 1.0, 2.0, 0.5, 1.5, 2.5],
        }
    }

    /// The trajectory, `duration_s` long at `rate_hz`, exact q, q̇, q̈ (module docs).
    pub fn trajectory(&self, model: &Model, duration_s: f64, rate_hz: f64) -> Result<Trajectory> {
        let n = self.q0.len();
        if model.nq() != n || model.nv() != n {
            return Err(Error::shape(format!("arm motion for model {}", model.name()), model.nq(), n));
        }
        let samples = (duration_s * rate_hz).round() as usize + 1;
        let mut traj = Trajectory::new(model);
        let (mut q, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for k in 0..samples {
            let t = k as f64 / rate_hz;
            // Quintic ramp E(s), s = t − REST_S in [0, 1].
            let s = (t - REST_S).clamp(0.0, 1.0);
            let inside = t > REST_S && t < REST_S + 1.0;
            let e = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
            let de = if inside { 30.0 * s * s * (1.0 - s) * (1.0 - s) } else { 0.0 };
            let dde = if inside { 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) } else { 0.0 };
            for j in 0..n {
                let w = 2.0 * PI * self.frequency_hz[j];
                let x = w * t + self.phase[j];
                let (f, df, ddf) = (
                    self.amplitude[j] * x.sin(),
                    self.amplitude[j] * w * x.cos(),
                    -self.amplitude[j] * w * w * x.sin(),
                );
                q[j] = self.q0[j] + e * f;
                v[j] = de * f + e * df;
                a[j] = dde * f + 2.0 * de * df + e * ddf;
            }
            traj.push(t, &q, &v, &a)?;
        }
        Ok(traj)
    }
}

/// One evaluation case: a model, its chain, where the sensor is and the motion.
#[derive(Clone, Debug)]
pub struct ArmCase {
    pub label: String,
    pub model: Model,
    pub chain: Chain,
    /// `to_frame_from_sensor`.
    pub sensor: Isometry3<f64>,
    pub motion: ArmMotion,
    /// The model world's gravity, m/s²: along the arm at `q₀`.
    pub gravity: Vector3<f64>,
}

impl ArmCase {
    /// The 3-DOF arm of Table 1, sensor on the wrist (`arm_end`, 2 cm off, tilted 10°).
    pub fn arm3() -> Result<Self> {
        let model = builtin("arm3")?;
        let chain = Chain::new(&model, "world", "arm_end")?;
        Self::new("3-DOF arm, circles, wrist", model, chain, ArmMotion::arm3_circles())
    }

    /// The 6-DOF arm of Table 2, sensor on the palm (`palm`, 1.5 cm off, tilted 15°).
    pub fn arm6() -> Result<Self> {
        let model = builtin("arm6")?;
        let chain = Chain::new(&model, "world", "palm")?;
        Self::new("6-DOF arm, free movement, palm", model, chain, ArmMotion::arm6_free())
    }

    fn new(label: &str, model: Model, chain: Chain, motion: ArmMotion) -> Result<Self> {
        let sensor = Isometry3::from_parts(
            Translation3::new(0.0, 0.02, 0.015),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 10f64.to_radians())
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 5f64.to_radians()),
        );
        let mut ws = Workspace::new(&model);
        forward_kinematics(&model, &mut ws, &motion.q0)?;
        let end = frame_pose(&model, &ws, chain.to)?.translation.vector;
        let gravity = end.normalize() * 9.81;
        Ok(ArmCase { label: label.into(), model, chain, sensor, motion, gravity })
    }

    /// The sensor placement for [`simulate_imu`].
    pub fn placement(&self) -> ImuPlacement {
        ImuPlacement {
            name: "imu".into(),
            frame: self.model.frames()[self.chain.to].name.clone(),
            frame_from_sensor: self.sensor.rotation,
            offset: self.sensor.translation.vector,
        }
    }
}

/// Table 6 for one case, mode and sensor.
#[derive(Clone, Debug, PartialEq)]
pub struct IkEvaluation {
    pub case: String,
    pub mode: IkMode,
    /// `ideal`, `consumer` or `consumer, gyro gains calibrated`.
    pub sensor: String,
    pub joints: Vec<String>,
    /// Per joint, % of samples with |error| above 1°, 3°, 5°.
    pub above_pct: Vec<[f64; 3]>,
    /// Per joint, RMS error, degrees.
    pub rms_deg: Vec<f64>,
    /// Largest |error| over joints and samples, degrees.
    pub max_deg: f64,
    /// Steps reported near-singular.
    pub rank_drops: usize,
}

/// Per joint of `chain`, the % of samples whose |q_est − q_true| exceeds each of [`THRESHOLDS_DEG`], the RMS
/// error (deg), and the largest error (deg). Both trajectories must have the same length and layout.
pub fn joint_errors(
    truth: &Trajectory,
    estimate: &Trajectory,
    chain: &Chain,
) -> Result<(Vec<[f64; 3]>, Vec<f64>, f64)> {
    if truth.len() != estimate.len() || truth.nq != estimate.nq {
        return Err(Error::shape(
            "joint_errors: estimate (samples, nq)",
            format!("({}, {})", truth.len(), truth.nq),
            format!("({}, {})", estimate.len(), estimate.nq),
        ));
    }
    let n = truth.len().max(1) as f64;
    let mut pct = Vec::new();
    let mut rms = Vec::new();
    let mut max: f64 = 0.0;
    for &qi in &chain.q_index {
        let mut counts = [0usize; 3];
        let mut sq = 0.0;
        for k in 0..truth.len() {
            let e = (estimate.q[k * truth.nq + qi] - truth.q[k * truth.nq + qi]).abs().to_degrees();
            for (c, th) in counts.iter_mut().zip(THRESHOLDS_DEG) {
                if e > th {
                    *c += 1;
                }
            }
            sq += e * e;
            max = max.max(e);
        }
        pct.push(counts.map(|c| 100.0 * c as f64 / n));
        rms.push((sq / n).sqrt());
    }
    Ok((pct, rms, max))
}

/// The IK options of the evaluation for a case and mode: the defaults, the rest window and the case's gravity.
pub fn evaluation_options(case: &ArmCase, mode: IkMode) -> IkOptions {
    IkOptions { mode, rest_window: Some((0.0, REST_S - 0.5)), gravity: case.gravity, ..IkOptions::default() }
}

/// Runs one case: simulates the sensor (`errors`, seeded by `seed`), solves the IK, compares with the truth.
pub fn evaluate_case(
    case: &ArmCase,
    mode: IkMode,
    errors: &ImuErrors,
    sensor_label: &str,
    duration_s: f64,
    seed: u64,
) -> Result<IkEvaluation> {
    let truth = case.motion.trajectory(&case.model, duration_s, RATE_HZ)?;
    let rec = simulate_imu(&case.model, &truth, &case.placement(), errors, &case.gravity, &mut SimRng::new(seed))?;
    let input = IkInput {
        imu: ImuRecording::from_sim(&rec),
        initial_q: case.motion.q0.clone(),
        sensor: case.sensor,
        report_frames: None,
        parent: None,
    };
    let out = ik(&case.model, &case.chain, &input, &evaluation_options(case, mode))?;
    let (above_pct, rms_deg, max_deg) = joint_errors(&truth, &out.trajectory, &case.chain)?;
    Ok(IkEvaluation {
        case: case.label.clone(),
        mode,
        sensor: sensor_label.into(),
        joints: case.chain.joint_names(&case.model).iter().map(|s| s.to_string()).collect(),
        above_pct,
        rms_deg,
        max_deg,
        rank_drops: out.rank_drops.len(),
    })
}

/// Table 6 for both arms, both modes, three sensors: 12 evaluations of `duration_s` seconds. The sensors are
/// ideal, consumer-grade ([`ImuErrors::consumer`]) and consumer-grade with the gyroscope's scale and
/// cross-axis errors calibrated away (which shows what limits the default mode: heading, the rotation about
/// gravity, is not observable from one IMU without a magnetometer, and the gyroscope's 1 % gain errors turn
/// the net rotation of coning motions into heading drift).
pub fn table6(duration_s: f64, seed: u64) -> Result<Vec<IkEvaluation>> {
    let mut out = Vec::new();
    for case in [ArmCase::arm3()?, ArmCase::arm6()?] {
        let calibrated = ImuErrors { gyro_scale: 0.0, gyro_cross_axis: 0.0, ..ImuErrors::consumer() };
        for (label, errors) in [
            ("ideal", ImuErrors::none()),
            ("consumer", ImuErrors::consumer()),
            ("consumer, gyro gains calibrated", calibrated),
        ] {
            for mode in [IkMode::Report, IkMode::Default] {
                out.push(evaluate_case(&case, mode, &errors, label, duration_s, seed)?);
            }
        }
    }
    Ok(out)
}

/// The evaluations as a Markdown table: one row per joint.
pub fn format_table6(evaluations: &[IkEvaluation]) -> String {
    let mut s = String::from(
        "| case | sensor | mode | joint | > 1° | > 3° | > 5° | RMS (°) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for e in evaluations {
        for (j, name) in e.joints.iter().enumerate() {
            let p = e.above_pct[j];
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:.1} % | {:.1} % | {:.1} % | {:.2} |",
                e.case, e.sensor, e.mode, name, p[0], p[1], p[2], e.rms_deg[j]
            );
        }
    }
    s
}
