//! The report's Table 6 on simulated data with ground truth: the share of samples whose joint-angle error
//! exceeds 1°, 3° and 5°, per joint, for the 3-DOF arm (arm stretched down making circles, sensor on the wrist)
//! and the 6-DOF arm (free movement, sensor on the palm), in report mode and default mode, with an ideal sensor
//! and with consumer-grade errors ([`ImuErrors::consumer`]); then in default mode with a magnetometer
//! ([`MagnetometerErrors`], field [`ArmCase::earth_field`]) whose heading the IK takes from the 9D VQF
//! ([`magnetometer_options`]), and the orientation error of that estimate itself ([`orientation_errors`]).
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

use crate::imu::ik::{Chain, DriftCorrection, IkInput, IkMode, IkOptions, ik};
use crate::imu::orientation::{
    ImuRecording, OrientationMethod, OrientationOptions, OrientationRmse, estimate_orientation, orientation_rmse,
};
use crate::model::{Model, Trajectory, Workspace, builtin, forward_kinematics, frame_pose};
use crate::sim::SimRng;
use crate::sim::imu::{
    ImuErrors, ImuPlacement, MagnetometerErrors, default_earth_field, simulate_imu, simulate_magnetometer,
};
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
    /// The earth's magnetic field in the model world, µT, for the rows with a magnetometer:
    /// [`default_earth_field`] for this gravity (49 µT, 64° dip).
    pub earth_field: Vector3<f64>,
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
        let earth_field = default_earth_field(&gravity)?;
        Ok(ArmCase { label: label.into(), model, chain, sensor, motion, gravity, earth_field })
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
    /// Default mode's drift correction ([`DriftCorrection::Gravity`] in the 6D rows).
    pub correction: DriftCorrection,
    /// `ideal`, `consumer`, `consumer, gyro gains calibrated`, or one of these with `+ magnetometer`.
    pub sensor: String,
    /// Whether the recording had a magnetometer.
    pub magnetometer: bool,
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

/// The drift correction of the rows with a magnetometer: the causal 9D VQF's estimate, heading included
/// ([`DriftCorrection::Estimate`]): the heading is then as the sensor would report it live. (The offline VQF
/// is no better on this motion: docs/imu.md, Table 6.)
pub const MAG_CORRECTION: DriftCorrection = DriftCorrection::Estimate { method: OrientationMethod::Vqf, heading: true };

/// The correction gain of the rows with a magnetometer, 1/s (time constant 2 s; [`IkOptions::correction_gain`]):
/// the 6D rows' default, so that the two differ only by the magnetometer. The model follows the gyroscope above
/// about gain / 2π = 0.08 Hz and the estimate below. A sweep over 0.1–5 1/s on seeds 1–7 (docs/imu.md, Table 6) finds
/// no gain that brings the consumer rows under the target: the estimate itself is off by 1–7° on this motion
/// (its inclination, from an accelerometer that also feels the arm's circles, is amplified about
/// tan 64° ≈ 2 times into heading by the steep field), so pulling harder toward it does not help.
pub const MAG_CORRECTION_GAIN: f64 = 0.5;

/// The IK options of the rows with a magnetometer: [`evaluation_options`] in default mode with
/// [`MAG_CORRECTION`] and [`MAG_CORRECTION_GAIN`].
pub fn magnetometer_options(case: &ArmCase) -> IkOptions {
    IkOptions {
        correction: MAG_CORRECTION,
        correction_gain: MAG_CORRECTION_GAIN,
        ..evaluation_options(case, IkMode::Default)
    }
}

/// One simulated trial of a case: the true trajectory, the IMU's recording (ground truth included) and, when
/// `magnetometer` is given, its magnetometer's in [`ArmCase::earth_field`]. One generator seeded by `seed`: the
/// IMU takes the first draw and the magnetometer the second, so the gyroscope's and accelerometer's readings of
/// a seed are the same with and without a magnetometer (the 6D and 9D rows share them).
pub fn simulate_case(
    case: &ArmCase,
    errors: &ImuErrors,
    magnetometer: Option<&MagnetometerErrors>,
    duration_s: f64,
    seed: u64,
) -> Result<(Trajectory, crate::sim::imu::ImuRecording, Option<crate::sim::imu::MagRecording>)> {
    let truth = case.motion.trajectory(&case.model, duration_s, RATE_HZ)?;
    let mut rng = SimRng::new(seed);
    let rec = simulate_imu(&case.model, &truth, &case.placement(), errors, &case.gravity, &mut rng)?;
    let mag = match magnetometer {
        Some(m) => Some(simulate_magnetometer(&rec, m, &case.earth_field, &mut rng)?),
        None => None,
    };
    Ok((truth, rec, mag))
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
    evaluate_case_with(case, &evaluation_options(case, mode), errors, None, sensor_label, duration_s, seed)
}

/// [`evaluate_case`] with given IK options and, optionally, a magnetometer ([`simulate_case`]).
pub fn evaluate_case_with(
    case: &ArmCase,
    options: &IkOptions,
    errors: &ImuErrors,
    magnetometer: Option<&MagnetometerErrors>,
    sensor_label: &str,
    duration_s: f64,
    seed: u64,
) -> Result<IkEvaluation> {
    let (truth, rec, mag) = simulate_case(case, errors, magnetometer, duration_s, seed)?;
    let input = IkInput {
        imu: ImuRecording::from_sim_with_mag(&rec, mag.as_ref()),
        initial_q: case.motion.q0.clone(),
        sensor: case.sensor,
        report_frames: None,
        parent: None,
    };
    let out = ik(&case.model, &case.chain, &input, options)?;
    let (above_pct, rms_deg, max_deg) = joint_errors(&truth, &out.trajectory, &case.chain)?;
    Ok(IkEvaluation {
        case: case.label.clone(),
        mode: options.mode,
        correction: options.correction,
        sensor: sensor_label.into(),
        magnetometer: mag.is_some(),
        joints: case.chain.joint_names(&case.model).iter().map(|s| s.to_string()).collect(),
        above_pct,
        rms_deg,
        max_deg,
        rank_drops: out.rank_drops.len(),
    })
}

/// The rotation from the model world to the earth frame of 9D orientation estimates (ENU: x magnetic east, y
/// magnetic north, z up) for a world with `gravity` and the magnetic field `field` (any unit): up = −g/|g|,
/// north the horizontal part of the field, east = north × up. Errors: a zero gravity, a vertical field.
pub fn earth_from_world(gravity: &Vector3<f64>, field: &Vector3<f64>) -> Result<UnitQuaternion<f64>> {
    if !(gravity.norm() > 0.0) {
        return Err(Error::invalid("earth_from_world", "gravity is zero"));
    }
    let up = -gravity.normalize();
    let horizontal = field - up * up.dot(field);
    if !(horizontal.norm() > 1e-9 * field.norm().max(f64::MIN_POSITIVE)) {
        return Err(Error::invalid("earth_from_world", "the magnetic field is vertical: no north"));
    }
    let north = horizontal.normalize();
    let east = north.cross(&up);
    let m = nalgebra::Matrix3::from_rows(&[east.transpose(), north.transpose(), up.transpose()]);
    Ok(UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m)))
}

/// The orientation error of a 9D estimate on one simulated trial of `case` (the sensor and seed as in
/// [`simulate_case`], with a magnetometer): `method` with `options` against the true world-from-sensor
/// rotations brought into ENU ([`earth_from_world`]), BROAD's metrics ([`orientation_rmse`]) over every sample
/// from `from_s` seconds on. This is what [`MAG_CORRECTION`] pulls the IK toward.
#[allow(clippy::too_many_arguments)]
pub fn orientation_errors(
    case: &ArmCase,
    errors: &ImuErrors,
    magnetometer: &MagnetometerErrors,
    method: OrientationMethod,
    options: &OrientationOptions,
    duration_s: f64,
    seed: u64,
    from_s: f64,
) -> Result<OrientationRmse> {
    let (_, rec, mag) = simulate_case(case, errors, Some(magnetometer), duration_s, seed)?;
    let imu = ImuRecording::from_sim_with_mag(&rec, mag.as_ref());
    let estimate = estimate_orientation(&imu, method, &OrientationOptions { use_magnetometer: true, ..*options })?;
    let w = earth_from_world(&case.gravity, &case.earth_field)?;
    let reference: Vec<[f64; 4]> = rec
        .truth
        .orientation
        .iter()
        .map(|r| {
            let q = w * r;
            [q.w, q.i, q.j, q.k]
        })
        .collect();
    let mask: Vec<bool> = rec.time.iter().map(|&t| t >= from_s).collect();
    orientation_rmse(&estimate, &reference, Some(&mask))
}

/// Table 6 for both arms: both modes with three sensors without a magnetometer (12 evaluations), then default
/// mode with a magnetometer ([`magnetometer_options`]) for the ideal and the consumer sensor (4 more), each
/// trial `duration_s` seconds. The 6D sensors are ideal, consumer-grade ([`ImuErrors::consumer`]) and
/// consumer-grade with the gyroscope's scale and cross-axis errors calibrated away (which shows what limits the
/// default mode without a magnetometer: heading, the rotation about gravity, is not observable from one IMU's
/// gyroscope and accelerometer, and the gyroscope's 1 % gain errors turn the net rotation of coning motions into
/// heading drift). The 9D rows add an ideal magnetometer to the ideal sensor and a calibrated consumer one
/// ([`MagnetometerErrors::consumer`]) to the consumer sensor, with the same gyroscope and accelerometer draws as
/// the 6D rows of the same seed.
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
        let options = magnetometer_options(&case);
        for (label, errors, mag) in [
            ("ideal + magnetometer", ImuErrors::none(), MagnetometerErrors::none()),
            ("consumer + magnetometer", ImuErrors::consumer(), MagnetometerErrors::consumer()),
        ] {
            out.push(evaluate_case_with(&case, &options, &errors, Some(&mag), label, duration_s, seed)?);
        }
        if case.chain.dof() == 6 {
            for (label, errors) in [("ideal", ImuErrors::none()), ("consumer", ImuErrors::consumer())] {
                out.push(evaluate_arm6_two_sensors(&errors, label, duration_s, seed)?);
            }
        }
        // The magnetometer inside the IK's loop (heading only; inclination from the gravity loop).
        let loop_options = IkOptions {
            correction: DriftCorrection::GravityMagnetometer { magnetometer_gain: MAGNETOMETER_LOOP_GAIN },
            ..evaluation_options(&case, IkMode::Default)
        };
        for (label, errors, mag) in [
            ("ideal + magnetometer", ImuErrors::none(), MagnetometerErrors::none()),
            ("consumer + magnetometer", ImuErrors::consumer(), MagnetometerErrors::consumer()),
        ] {
            out.push(evaluate_case_with(&case, &loop_options, &errors, Some(&mag), label, duration_s, seed)?);
        }
    }
    Ok(out)
}

/// The 6-DOF arm with a second IMU on the upper arm (`upper_arm`, same strap offset and tilt as the palm's): the
/// shoulder's three joints from the upper-arm sensor alone (chain `world:upper_arm`), the elbow, forearm rotation
/// and wrist from the palm sensor relative to it (chain `upper_arm:palm`, [`crate::imu::ik::IkInput::parent`]).
/// Default mode, the case's options; one [`IkEvaluation`] over the six joints.
pub fn evaluate_arm6_two_sensors(
    errors: &ImuErrors,
    sensor_label: &str,
    duration_s: f64,
    seed: u64,
) -> Result<IkEvaluation> {
    use crate::imu::ik::ParentSensor;
    let case = ArmCase::arm6()?;
    let truth = case.motion.trajectory(&case.model, duration_s, RATE_HZ)?;
    let mut rng = SimRng::new(seed);
    let palm = simulate_imu(&case.model, &truth, &case.placement(), errors, &case.gravity, &mut rng)?;
    let upper = ImuPlacement { frame: "upper_arm".into(), name: "upper_arm".into(), ..case.placement() };
    let arm = simulate_imu(&case.model, &truth, &upper, errors, &case.gravity, &mut rng)?;
    let options = evaluation_options(&case, IkMode::Default);
    let shoulder = Chain::new(&case.model, "world", "upper_arm")?;
    let forearm = Chain::new(&case.model, "upper_arm", "palm")?;
    let first = ik(
        &case.model,
        &shoulder,
        &IkInput {
            imu: ImuRecording::from_sim(&arm),
            initial_q: case.motion.q0.clone(),
            sensor: case.sensor,
            report_frames: None,
            parent: None,
        },
        &options,
    )?;
    let second = ik(
        &case.model,
        &forearm,
        &IkInput {
            imu: ImuRecording::from_sim(&palm),
            initial_q: case.motion.q0.clone(),
            sensor: case.sensor,
            report_frames: None,
            parent: Some(ParentSensor { imu: ImuRecording::from_sim(&arm), sensor: case.sensor }),
        },
        &options,
    )?;
    // Both chains' joints in one trajectory.
    let mut estimate = first.trajectory.clone();
    let nq = estimate.nq;
    for k in 0..estimate.len() {
        for &qi in &forearm.q_index {
            estimate.q[k * nq + qi] = second.trajectory.q[k * nq + qi];
        }
    }
    let (above_pct, rms_deg, max_deg) = joint_errors(&truth, &estimate, &case.chain)?;
    Ok(IkEvaluation {
        case: "6-DOF arm, free movement, upper arm + palm".into(),
        mode: IkMode::Default,
        correction: options.correction,
        sensor: sensor_label.into(),
        magnetometer: false,
        joints: case.chain.joint_names(&case.model).iter().map(|s| s.to_string()).collect(),
        above_pct,
        rms_deg,
        max_deg,
        rank_drops: first.rank_drops.len() + second.rank_drops.len(),
    })
}

/// The IK input of `case` for a consumer-grade sensor (errors drawn from `seed`) over `steps` samples at
/// [`RATE_HZ`], starting at the case's `q₀`: what the IK benchmarks and examples solve.
pub fn consumer_input(case: &ArmCase, steps: usize, seed: u64) -> Result<IkInput> {
    let truth = case.motion.trajectory(&case.model, (steps.max(2) - 1) as f64 / RATE_HZ, RATE_HZ)?;
    let rec = simulate_imu(
        &case.model,
        &truth,
        &case.placement(),
        &ImuErrors::consumer(),
        &case.gravity,
        &mut SimRng::new(seed),
    )?;
    Ok(IkInput {
        imu: ImuRecording::from_sim(&rec),
        initial_q: case.motion.q0.clone(),
        sensor: case.sensor,
        report_frames: None,
        parent: None,
    })
}

/// Gain of the magnetometer heading loop in [`table6`]'s `default, gravity + magnetometer` rows, 1/s (a 2 s
/// time constant, as the gravity loop's).
pub const MAGNETOMETER_LOOP_GAIN: f64 = 0.5;

/// The evaluations as a Markdown table: one row per joint.
pub fn format_table6(evaluations: &[IkEvaluation]) -> String {
    let mut s = String::from(
        "| case | sensor | mode | joint | > 1° | > 3° | > 5° | RMS (°) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for e in evaluations {
        let mode = match (e.mode, e.correction) {
            (IkMode::Default, DriftCorrection::Estimate { method, heading }) => {
                format!("default, {method} {}", if heading && e.magnetometer { "9D" } else { "6D" })
            }
            (IkMode::Default, DriftCorrection::GravityMagnetometer { .. }) => "default, gravity + magnetometer".into(),
            (m, _) => m.to_string(),
        };
        for (j, name) in e.joints.iter().enumerate() {
            let p = e.above_pct[j];
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {:.1} % | {:.1} % | {:.1} % | {:.2} |",
                e.case, e.sensor, mode, name, p[0], p[1], p[2], e.rms_deg[j]
            );
        }
    }
    s
}
