//! Identification after recognition (report 3.1.1, eq. 2.18): the closest repetition's trajectory gives the
//! regressor `YB1`, the new subject's measured wrench gives `F`, and `ΦB = YB1⁺ F`.
//!
//! The two recordings are put on one time axis through the re-cut: the repetition was cut to `[s, e)` of its
//! recording and the query to `[a, b)` of its own, both against the same reference, so the repetition's time
//! `t ∈ [t_s, t_e]` corresponds to the query's time `a + (t − t_s) (b − a) / (t_e − t_s)` (a linear time warp
//! that also absorbs a different speed of execution). The trajectory's samples inside the repetition's window are
//! kept, and the query's wrench is interpolated linearly at the warped times.

use super::database::Database;
use super::recognize::MotionScore;
use crate::io::csv::{TrajectoryFile, TrajectoryReadOptions, WrenchSeries, read_trajectory};
use crate::model::{Model, Trajectory};
use crate::{Error, Result};

/// The closest repetition's trajectory inside its re-cut window, and the query's wrench warped onto its
/// samples.
#[derive(Clone, Debug, PartialEq)]
pub struct AlignedTrial {
    pub trajectory: TrajectoryFile,
    pub wrench: WrenchSeries,
    /// The repetition's window on its trajectory's clock, seconds.
    pub repetition_window_s: (f64, f64),
    /// The query's window on its wrench's clock, seconds.
    pub query_window_s: (f64, f64),
}

/// Aligns `score`'s best repetition with the query's wrench. `query_start_s` is the time of the query
/// recording's first sample on the wrench's clock (the query windows count from it).
///
/// # Errors
/// [`Error::InvalidInput`] when the repetition has no trajectory, start time or recut in the database, when the
/// window holds fewer than 2 trajectory samples, or when the wrench does not cover the query's window; the
/// errors of [`read_trajectory`].
pub fn align_for_identification(
    db: &Database,
    score: &MotionScore,
    model: &Model,
    read_options: &TrajectoryReadOptions,
    wrench: &WrenchSeries,
    query_start_s: f64,
) -> Result<AlignedTrial> {
    let m = db.motion(score.motion);
    let rep = &m.repetitions[score.best_repetition];
    let what = format!("motion {} ({}), repetition {} of subject {}", m.motion, m.series, rep.repetition, rep.subject);
    let missing = |field: &str| {
        Error::invalid(
            what.clone(),
            format!("the database stores no {field} for it, so its regressor cannot be recomputed"),
        )
    };
    let path = db.trajectory_path(score.motion, score.best_repetition).ok_or_else(|| missing("trajectory"))?;
    let t0 = rep.start_time_s.ok_or_else(|| missing("start time"))?;
    let cut = rep.recut.ok_or_else(|| missing("recut"))?;
    let fs = db.sample_rate_hz();
    let (ts, te) = (t0 + cut.start as f64 / fs, t0 + (cut.end - 1) as f64 / fs);
    let (qa, qb) = (query_start_s + score.query_window_s.0, query_start_s + score.query_window_s.1 - 1.0 / fs);
    let file = read_trajectory(&path, model, read_options)?;
    let full = &file.trajectory;
    let keep: Vec<usize> =
        (0..full.len()).filter(|&i| full.time[i] >= ts - 1e-9 && full.time[i] <= te + 1e-9).collect();
    if keep.len() < 2 {
        return Err(Error::invalid(
            what,
            format!(
                "its trajectory {} has {} samples inside the re-cut window [{ts:.3}, {te:.3}] s (at least 2 needed)",
                path.display(),
                keep.len()
            ),
        ));
    }
    let (w0, w1) = (wrench.time[0], wrench.time[wrench.len() - 1]);
    if qa < w0 - 1e-6 || qb > w1 + 1e-6 {
        return Err(Error::invalid(
            "query wrench",
            format!("covers [{w0:.3}, {w1:.3}] s but the recognised window is [{qa:.3}, {qb:.3}] s"),
        ));
    }
    let mut trajectory = Trajectory::new(model);
    let mut values = Vec::with_capacity(keep.len());
    for &i in &keep {
        let (q, v, a) = full.sample(i);
        trajectory.push(full.time[i], q, v, a)?;
        let tq = qa + (full.time[i] - ts) * (qb - qa) / (te - ts);
        values.push(interpolate(wrench, tq.clamp(w0, w1)));
    }
    Ok(AlignedTrial {
        wrench: WrenchSeries { time: trajectory.time.clone(), values },
        trajectory: TrajectoryFile { trajectory, velocities: file.velocities, accelerations: file.accelerations },
        repetition_window_s: (ts, te),
        query_window_s: (qa, qb),
    })
}

/// Linear interpolation of a wrench series (increasing times) at `t` inside its range.
fn interpolate(w: &WrenchSeries, t: f64) -> [f64; 6] {
    let i = w.time.partition_point(|&x| x <= t).clamp(1, w.len() - 1);
    let (t0, t1) = (w.time[i - 1], w.time[i]);
    let u = if t1 > t0 { ((t - t0) / (t1 - t0)).clamp(0.0, 1.0) } else { 0.0 };
    std::array::from_fn(|c| w.values[i - 1][c] * (1.0 - u) + w.values[i][c] * u)
}

/// How close an identification is to the truth (synthetic lab), beside its own statistics.
#[derive(Clone, Debug, PartialEq)]
pub struct IdentificationScore {
    /// Share of base parameters with a relative standard deviation ≤ 10 % (the report's "identified"), percent.
    pub identified_percent: f64,
    /// Share of the non-negligible base parameters within 10 % of their true value, percent.
    pub within_10_percent: f64,
    /// Median relative error of the non-negligible base parameters.
    pub median_relative_error: f64,
    /// The identified total mass's error, percent of the true mass (`NaN` when the mass is not a base
    /// parameter).
    pub mass_error_percent: f64,
    /// Base parameters whose true |value| is at least `negligible`: the ones scored.
    pub scored: usize,
}

/// Scores an identification of `model`'s base parameters against the true standard parameters `truth` (in
/// `result.layout` order). True base values are `result.base.from_standard(truth)`; parameters whose true
/// |value| is below `negligible` are left out of the relative errors (a relative error of a near-zero value means
/// nothing; the report draws them apart too).
pub fn score_identification(
    result: &crate::dynamics::trial::TrialResult,
    truth: &[f64],
    true_mass: f64,
    negligible: f64,
) -> Result<IdentificationScore> {
    if truth.len() != result.layout.len() {
        return Err(Error::shape("true standard parameters", result.layout.len(), truth.len()));
    }
    let beta = result.base.from_standard(truth);
    let est = &result.identification.base_values;
    let mut errors: Vec<f64> =
        beta.iter().zip(est).filter(|(b, _)| b.abs() >= negligible).map(|(b, e)| ((e - b) / b).abs()).collect();
    errors.sort_by(f64::total_cmp);
    let scored = errors.len();
    let within = errors.iter().filter(|&&e| e < 0.1).count();
    Ok(IdentificationScore {
        identified_percent: result.identification.identified_percent,
        within_10_percent: 100.0 * within as f64 / scored.max(1) as f64,
        median_relative_error: if scored == 0 { f64::NAN } else { errors[scored / 2] },
        mass_error_percent: result.identification.total_mass.map_or(f64::NAN, |m| 100.0 * (m - true_mass) / true_mass),
        scored,
    })
}

/// Joint trajectories of some joints over time (IMU-based inverse kinematics, report 3.1.3), on the query's
/// clock here.
pub use crate::imu::body::JointSeries;

/// The left/right counterpart of each single-DOF joint of `model` (names `l_…` ↔ `r_…`) and the sign that maps
/// one's angle to the other's under the mirror through the sagittal plane (world y → −y at the neutral
/// configuration). Angular velocity is a pseudo-vector, so a rotation about `a` mirrors to a rotation about
/// `−M a` (M = diag(1, −1, 1)): the sign is that of `a_other · (−M a)`. A pair whose mirrored axes are not
/// parallel (to 1e-6) is left out.
pub fn mirror_pairs(model: &Model) -> Result<Vec<(usize, usize, f64)>> {
    use crate::model::{JointKind, Workspace, forward_kinematics};
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, &model.neutral_configuration())?;
    let axis_world = |j: usize| -> Option<nalgebra::Vector3<f64>> {
        let joint = &model.joints()[j];
        let axis = match &joint.kind {
            JointKind::Revolute { axis } | JointKind::Prismatic { axis } => axis.into_inner(),
            _ => return None,
        };
        let parent = joint.parent.map_or(nalgebra::Isometry3::identity(), |p| ws.body_poses[p]);
        Some((parent * joint.placement).rotation * axis)
    };
    let mut out = Vec::new();
    for (j, joint) in model.joints().iter().enumerate() {
        let Some(rest) = joint.name.strip_prefix("l_") else { continue };
        let Ok(k) = model.joint_id(&format!("r_{rest}")) else { continue };
        let (Some(al), Some(ar)) = (axis_world(j), axis_world(k)) else { continue };
        let prismatic = matches!(joint.kind, JointKind::Prismatic { .. });
        // A translation is a vector (mirrors to M a); a rotation a pseudo-vector (−M a).
        let m = nalgebra::Vector3::new(ar.x, -ar.y, ar.z);
        let mirrored = if prismatic { m } else { -m };
        let dot = al.dot(&mirrored);
        if (dot.abs() - 1.0).abs() < 1e-6 {
            out.push((j, k, dot.signum()));
        }
    }
    Ok(out)
}

/// What [`splice_joints`] replaced.
#[derive(Clone, Debug, PartialEq)]
pub struct SpliceReport {
    /// Joints replaced from the series.
    pub replaced: Vec<String>,
    /// Joints replaced by the mirror of their counterpart.
    pub mirrored: Vec<String>,
}

/// Replaces, in `target` (the closest repetition's trajectory inside its window, see [`AlignedTrial`]), the
/// joints of `source` by its values, warped from the query's clock to the repetition's through the two
/// re-cuts: the repetition's time `t` reads the series at `qa + (t − ts)·k`, `k = (qb − qa)/(te − ts)`, so
/// velocities scale by `k` and accelerations by `k²`. With `mirror`, each replaced `r_…`/`l_…` joint's
/// counterpart gets the mirrored values ([`mirror_pairs`]), as the report proposes for symmetric motions.
///
/// # Errors
/// An unknown joint, a joint that is not single-DOF, a series with inconsistent shapes or non-finite values, or
/// one that does not cover the query window (by more than one sample period).
pub fn splice_joints(
    model: &Model,
    target: &mut Trajectory,
    source: &JointSeries,
    repetition_window_s: (f64, f64),
    query_window_s: (f64, f64),
    mirror: bool,
) -> Result<SpliceReport> {
    let n = source.time.len();
    let nj = source.joints.len();
    if n < 2 {
        return Err(Error::invalid("joint series", "needs at least two samples"));
    }
    for (name, m) in [("q", &source.q), ("v", &source.v), ("a", &source.a)] {
        if m.len() != n || m.iter().any(|row| row.len() != nj) {
            return Err(Error::shape(format!("joint series {name}"), format!("{n} samples × {nj} joints"), m.len()));
        }
        if m.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Error::invalid(format!("joint series {name}"), "holds a non-finite value"));
        }
    }
    if source.time.windows(2).any(|w| !(w[1] > w[0])) {
        return Err(Error::invalid("joint series time", "must increase"));
    }
    let columns: Vec<(usize, usize)> = source
        .joints
        .iter()
        .map(|name| {
            let j = model.joint_id(name)?;
            let joint = &model.joints()[j];
            if joint.kind.nq() != 1 || joint.kind.nv() != 1 {
                return Err(Error::Model {
                    model: model.name().to_string(),
                    message: format!(
                        "joint {name} is a {} joint; only single-DOF joints can be replaced",
                        joint.kind.type_name()
                    ),
                });
            }
            Ok((joint.q_index, joint.v_index))
        })
        .collect::<Result<_>>()?;
    let (ts, te) = repetition_window_s;
    let (qa, qb) = query_window_s;
    let k = (qb - qa) / (te - ts);
    let dt = (source.time[n - 1] - source.time[0]) / (n - 1) as f64;
    if qa < source.time[0] - dt - 1e-9 || qb > source.time[n - 1] + dt + 1e-9 {
        return Err(Error::invalid(
            "joint series",
            format!(
                "covers [{:.3}, {:.3}] s but the query window is [{qa:.3}, {qb:.3}] s",
                source.time[0],
                source.time[n - 1]
            ),
        ));
    }
    let pairs = if mirror { mirror_pairs(model)? } else { Vec::new() };
    let mut mirrored = Vec::new();
    let mut mirror_columns = Vec::new();
    for (c, name) in source.joints.iter().enumerate() {
        let j = model.joint_id(name)?;
        for &(l, r, sign) in &pairs {
            let other = if j == l {
                r
            } else if j == r {
                l
            } else {
                continue;
            };
            if source.joints.iter().any(|s| model.joint_id(s).ok() == Some(other)) {
                continue; // observed directly: keep the measurement
            }
            let o = &model.joints()[other];
            mirror_columns.push((c, o.q_index, o.v_index, sign));
            mirrored.push(o.name.clone());
        }
    }
    let (nq, nv) = (target.nq, target.nv);
    for i in 0..target.len() {
        let tq = (qa + (target.time[i] - ts) * k).clamp(source.time[0], source.time[n - 1]);
        let p = source.time.partition_point(|&x| x <= tq).clamp(1, n - 1);
        let u = ((tq - source.time[p - 1]) / (source.time[p] - source.time[p - 1])).clamp(0.0, 1.0);
        let lerp = |m: &Vec<Vec<f64>>, c: usize| m[p - 1][c] * (1.0 - u) + m[p][c] * u;
        for (c, &(qi, vi)) in columns.iter().enumerate() {
            target.q[i * nq + qi] = lerp(&source.q, c);
            target.v[i * nv + vi] = lerp(&source.v, c) * k;
            target.a[i * nv + vi] = lerp(&source.a, c) * k * k;
        }
        for &(c, qi, vi, sign) in &mirror_columns {
            target.q[i * nq + qi] = sign * lerp(&source.q, c);
            target.v[i * nv + vi] = sign * lerp(&source.v, c) * k;
            target.a[i * nv + vi] = sign * lerp(&source.a, c) * k * k;
        }
    }
    Ok(SpliceReport { replaced: source.joints.clone(), mirrored })
}

/// The IMU-corrected regressor's trajectory (report 3.1.3 and 4.3): the closest repetition's trajectory
/// (`aligned`) with the joints the query's IMUs determine replaced by theirs.
#[derive(Clone, Debug, PartialEq)]
pub struct ImuCorrection {
    /// The aligned trajectory with the IMU joints spliced in (and mirrored, when asked).
    pub trajectory: TrajectoryFile,
    pub splice: SpliceReport,
    /// The IK of every chain of the sensor set.
    pub body: crate::imu::body::BodyIk,
    /// The rest window the gyroscope biases were taken over (query clock), if one was found.
    pub rest_window_s: Option<(f64, f64)>,
    /// How the IK's start (the repetition's pose) was turned to the sensors' inclinations at the first sample
    /// ([`crate::imu::body::align_to_gravity`]), and where those came from.
    pub start_alignment: crate::imu::body::PoseAlignment,
    pub start_gravity: crate::imu::body::StartGravity,
    /// With the legs from the IMUs and the feet on the plates: the largest change of a leg joint that held the
    /// feet's orientation ([`pin_planted_feet`]), rad.
    pub feet_held_rad: Option<f64>,
    /// The sensor on the root body whose orientation the base took ([`root_orientations_from_sensor`]), if any.
    pub base_sensor: Option<String>,
}

/// The feet a standing subject keeps on the plates, for [`imu_corrected_trial`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StanceFeet {
    /// Frames of the feet (e.g. `l_sole`, `r_sole`); empty: the repetition's base is kept.
    pub frames: Vec<String>,
    /// Their world poses to keep, one per frame ([`database_frame_poses_at`]); `None`: those of the subject's
    /// model at the repetition's first configuration (right when the model is the database's own).
    pub reference: Option<Vec<nalgebra::Isometry3<f64>>>,
}

/// Runs the body IK of the query's sensors (`recordings`, one per placement, on the query's clock) and splices
/// its joints into the closest repetition's aligned trajectory ([`splice_joints`]). The IK starts at the
/// recordings' first sample from the repetition's pose at the corresponding time (the nearest sample of its
/// window), its chains turned to the sensors' inclinations at the first sample
/// ([`crate::imu::body::align_to_gravity`]): the accelerometers' mean over the quiet samples at the start of the
/// recordings ([`crate::imu::body::leading_rest`]) when there are at least [`crate::imu::body::MIN_REST_S`] of
/// them — the gyroscope biases are then taken over the same samples — else the offline VQF estimate there.
///
/// With `stance` frames (the feet on the plates, e.g. `l_sole`, `r_sole`), the base is then moved so that the
/// feet stay where the repetition had them at its first sample ([`reroot_on_feet`]; at [`StanceFeet::reference`]
/// — [`database_frame_poses_at`], the database subject's feet — or, without it, the feet of `model` at the
/// repetition's first configuration): the
/// repetition's base with the query's leg angles would otherwise put the feet of a standing subject in the
/// air or through the plates, and the leg segments' accelerations with them (measured: replacing only the
/// leg joints by the **true** ones, the repetition's base kept, made one-motion OLS worse, median relative error
/// 9.95 → 227, while the pose error did not change).
///
/// # Errors
/// Those of [`crate::imu::body::body_ik`] and [`splice_joints`].
pub fn imu_corrected_trial(
    model: &Model,
    aligned: &AlignedTrial,
    placements: &[crate::imu::body::SensorPlacement],
    recordings: &[crate::imu::ImuRecording],
    options: &crate::imu::ik::IkOptions,
    mirror: bool,
    stance: &StanceFeet,
) -> Result<ImuCorrection> {
    use crate::imu::body::{StartGravity, align_to_gravity, body_ik, gravity_in_sensors, leading_rest};
    let first = recordings.first().ok_or_else(|| Error::invalid("IMU-corrected regressor", "no IMU recording"))?;
    let t_imu0 = *first.time.first().ok_or_else(|| Error::invalid("IMU-corrected regressor", "empty IMU recording"))?;
    let (ts, te) = aligned.repetition_window_s;
    let (qa, qb) = aligned.query_window_s;
    let t_rep = ts + (t_imu0 - qa) * (te - ts) / (qb - qa);
    let traj = &aligned.trajectory.trajectory;
    let nearest = (0..traj.len())
        .min_by(|&a, &b| (traj.time[a] - t_rep).abs().total_cmp(&(traj.time[b] - t_rep).abs()))
        .ok_or_else(|| Error::invalid("IMU-corrected regressor", "the aligned trajectory is empty"))?;
    let repetition_q = traj.q[nearest * traj.nq..(nearest + 1) * traj.nq].to_vec();
    let rest_window_s = leading_rest(recordings, crate::imu::body::REST_GYRO_RAD_S);
    // The repetition's pose is another person's: at rest the accelerometers tell each segment's inclination.
    let source = rest_window_s.map_or(StartGravity::Estimate, StartGravity::Rest);
    let up = gravity_in_sensors(placements, recordings, source)?;
    let alignment = align_to_gravity(model, placements, &up, &repetition_q)?;
    let initial_q = alignment.q.clone();
    let options = crate::imu::ik::IkOptions { rest_window: rest_window_s.or(options.rest_window), ..options.clone() };
    let body = body_ik(model, placements, recordings, &initial_q, &options)?;
    let mut trajectory = aligned.trajectory.clone();
    let splice = splice_joints(model, &mut trajectory.trajectory, &body.series, (ts, te), (qa, qb), mirror)?;
    let mut base_sensor = None;
    let mut feet_held_rad = None;
    if !stance.frames.is_empty() {
        let feet: Vec<&str> = stance.frames.iter().map(String::as_str).collect();
        let reference = match &stance.reference {
            Some(r) => r.clone(),
            None => frame_poses_at(model, &aligned.trajectory.trajectory, 0, &feet)?,
        };
        reroot_on_feet(model, &mut trajectory.trajectory, &feet, &reference)?;
        // A sensor on the root body (the waist) gives the base's orientation itself; the feet then only its position.
        // Only when the IMUs also give every joint between the base and the feet: a measured pelvis on the
        // repetition's legs would put the feet where neither had them (measured with the report's four sensors,
        // whose legs stay the repetition's: segment masses 0.495 → 0.549 % BM on S2, against 0.495 → 0.418 with
        // the suit's measured legs).
        let root = placements.iter().position(|p| model.frame_id(&p.frame).is_ok_and(|f| model.frames()[f].body == 0));
        let legs_measured = feet.iter().all(|f| {
            model.frame_id(f).is_ok_and(|id| {
                let mut b = model.frames()[id].body;
                let mut ok = true;
                while b != 0 {
                    let j = &model.joints()[b];
                    if !matches!(j.kind, crate::model::JointKind::Fixed) && !splice.replaced.contains(&j.name) {
                        ok = false;
                    }
                    b = j.parent.unwrap_or(0);
                }
                ok
            })
        });
        if let Some(i) = root.filter(|_| legs_measured) {
            let r = root_orientations_from_sensor(
                model,
                &trajectory.trajectory,
                &placements[i],
                &recordings[i],
                (ts, te),
                (qa, qb),
            )?;
            reroot(model, &mut trajectory.trajectory, &feet, &reference, Some(&r))?;
            // The legs' IMU joints drift (the relative heading is the gyroscopes' alone) while the feet stand
            // still: hold each foot's orientation, then put the feet back where they were.
            // A foot whose own sensor says it turned (a heel raise, a pivot) is not held.
            let still: Vec<&str> = feet
                .iter()
                .copied()
                .filter(|f| {
                    let Ok(id) = model.frame_id(f) else { return true };
                    let body = crate::imu::body::rigid_body(model, model.frames()[id].body);
                    let turned = placements.iter().zip(recordings).find(|(p, _)| {
                        model
                            .frame_id(&p.frame)
                            .is_ok_and(|pf| crate::imu::body::rigid_body(model, model.frames()[pf].body) == body)
                    });
                    match turned {
                        Some((p, rec)) if foot_turned(rec) => {
                            log::warn!(
                                "IMU {}: the foot turns during the recording: its orientation is not held",
                                p.name
                            );
                            false
                        }
                        _ => true,
                    }
                })
                .collect();
            if !still.is_empty() {
                feet_held_rad = Some(pin_planted_feet(model, &mut trajectory.trajectory, &still)?);
            }
            reroot(model, &mut trajectory.trajectory, &feet, &reference, Some(&r))?;
            base_sensor = Some(placements[i].name.clone());
        }
    }
    Ok(ImuCorrection {
        trajectory,
        splice,
        body,
        rest_window_s,
        start_alignment: alignment,
        start_gravity: source,
        feet_held_rad,
        base_sensor,
    })
}

/// The world orientation of the root body at each sample of `trajectory` (on the repetition's clock) from a sensor
/// strapped to it (`placement`, its recording on the query's clock): the sensor's orientation by offline VQF (6D:
/// inclination from gravity, heading drifting), read at the warped times, carried to the body through the
/// placement, its heading turned once so that its mean heading over the trial is the trajectory's base's (the
/// lab's heading is unknown to a sensor without magnetometer).
///
/// # Errors
/// A placement on a frame that is not on the root body; those of [`crate::imu::vqf::offline_vqf`].
pub fn root_orientations_from_sensor(
    model: &Model,
    trajectory: &Trajectory,
    placement: &crate::imu::body::SensorPlacement,
    recording: &crate::imu::ImuRecording,
    repetition_window_s: (f64, f64),
    query_window_s: (f64, f64),
) -> Result<Vec<nalgebra::UnitQuaternion<f64>>> {
    use crate::model::{Workspace, forward_kinematics};
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};
    let frame = &model.frames()[model.frame_id(&placement.frame)?];
    if frame.body != 0 {
        return Err(Error::invalid(
            format!("sensor {}", placement.name),
            format!("its frame {} is not on the root body: it cannot give the base's orientation", placement.frame),
        ));
    }
    let n = recording.time.len();
    if n < 2 {
        return Err(Error::invalid(format!("sensor {}", placement.name), "fewer than two samples"));
    }
    let ts = (recording.time[n - 1] - recording.time[0]) / (n - 1) as f64;
    let out = crate::imu::vqf::offline_vqf(&recording.gyro, &recording.acc, None, ts, &Default::default())?;
    let q_es: Vec<UnitQuaternion<f64>> =
        out.quat_6d.iter().map(|q| UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))).collect();
    // body ← sensor: the frame's placement on the body and the sensor's on the frame.
    let body_from_sensor = frame.placement.rotation * placement.frame_from_sensor.rotation;
    let (ts_rep, te_rep) = repetition_window_s;
    let (qa, qb) = query_window_s;
    let k = (qb - qa) / (te_rep - ts_rep);
    let mut ws = Workspace::new(model);
    let (mut c, mut s_) = (0.0, 0.0);
    let mut raw = Vec::with_capacity(trajectory.len());
    let mut current = Vec::with_capacity(trajectory.len());
    for i in 0..trajectory.len() {
        let tq = (qa + (trajectory.time[i] - ts_rep) * k).clamp(recording.time[0], recording.time[n - 1]);
        let j = (((tq - recording.time[0]) / ts).round() as usize).min(n - 1);
        let r = q_es[j] * body_from_sensor.inverse();
        forward_kinematics(model, &mut ws, &trajectory.q[i * trajectory.nq..(i + 1) * trajectory.nq])?;
        let cur = ws.body_poses[0].rotation;
        // The heading difference about the vertical (z) between the trajectory's base and the sensor's.
        let d = cur * r.inverse();
        let x = d * Vector3::x();
        let yaw = x.y.atan2(x.x);
        c += yaw.cos();
        s_ += yaw.sin();
        raw.push(r);
        current.push(cur);
    }
    let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), s_.atan2(c));
    Ok(raw.into_iter().map(|r| yaw * r).collect())
}

/// How far a trajectory on the repetition's clock (`trajectory`, e.g. an [`AlignedTrial`]'s) is from the
/// query's true motion (`truth`, on the query's clock): the RMS over samples and massive bodies of the angle
/// between each body's orientation **relative to the base** in the two (degrees), the truth interpolated at the
/// warped times (nearest sample). Relative to the base, because neither the recognition nor the IMUs replace
/// the base's motion; angles of bodies, not joints, because a spherical joint through its gimbal lock may take
/// an equivalent branch of Euler angles that is the same pose.
pub fn pose_error_deg(
    model: &Model,
    trajectory: &Trajectory,
    truth: &Trajectory,
    repetition_window_s: (f64, f64),
    query_window_s: (f64, f64),
) -> Result<f64> {
    use crate::model::{Workspace, forward_kinematics};
    if truth.is_empty() || trajectory.is_empty() {
        return Err(Error::invalid("pose error", "empty trajectory"));
    }
    let (ts, te) = repetition_window_s;
    let (qa, qb) = query_window_s;
    let k = (qb - qa) / (te - ts);
    let massive: Vec<usize> = (1..model.bodies().len()).filter(|&b| model.bodies()[b].inertia.is_some()).collect();
    let (mut wa, mut wb) = (Workspace::new(model), Workspace::new(model));
    let (mut sq, mut count) = (0.0, 0usize);
    for i in 0..trajectory.len() {
        let tq = qa + (trajectory.time[i] - ts) * k;
        let j = truth.time.partition_point(|&x| x < tq).min(truth.len() - 1);
        let j = if j > 0 && (truth.time[j - 1] - tq).abs() < (truth.time[j] - tq).abs() { j - 1 } else { j };
        forward_kinematics(model, &mut wa, &trajectory.q[i * trajectory.nq..(i + 1) * trajectory.nq])?;
        forward_kinematics(model, &mut wb, &truth.q[j * truth.nq..(j + 1) * truth.nq])?;
        let (ba, bb) = (wa.body_poses[0].rotation, wb.body_poses[0].rotation);
        for &b in &massive {
            let ra = ba.inverse() * wa.body_poses[b].rotation;
            let rb = bb.inverse() * wb.body_poses[b].rotation;
            let e = ra.angle_to(&rb).to_degrees();
            sq += e * e;
            count += 1;
        }
    }
    Ok((sq / count.max(1) as f64).sqrt())
}

/// World poses of frames `names` at sample `k` of `trajectory`.
pub fn frame_poses_at(
    model: &Model,
    trajectory: &Trajectory,
    k: usize,
    names: &[&str],
) -> Result<Vec<nalgebra::Isometry3<f64>>> {
    poses_at(model, configuration_at(trajectory, k)?, names)
}

/// Sample `k`'s configuration (nq) of `trajectory`.
fn configuration_at(trajectory: &Trajectory, k: usize) -> Result<&[f64]> {
    if k >= trajectory.len() {
        return Err(Error::invalid("frame poses", format!("sample {k} of a {}-sample trajectory", trajectory.len())));
    }
    Ok(&trajectory.q[k * trajectory.nq..(k + 1) * trajectory.nq])
}

/// World poses of frames `names` at the configuration `q` of `model`.
fn poses_at(model: &Model, q: &[f64], names: &[&str]) -> Result<Vec<nalgebra::Isometry3<f64>>> {
    use crate::model::{Workspace, forward_kinematics, frame_pose};
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, q)?;
    names.iter().map(|n| frame_pose(model, &ws, model.frame_id(n)?)).collect()
}

/// The world poses of the frames `names` at sample `k` of `trajectory` (a configuration of `model`) on
/// `database_model`, the model of the subject who performed it: where that subject's feet were. The joints are
/// matched by name (the two models have the same joints: [`crate::method::Subject::model`] checks it), the
/// root free-flyer by being the root.
///
/// The borrowed motion's feet are on the plates with the database subject's legs; read into a subject of
/// another height at the same base pose they are not (measured on the synthetic lab, S3, 1.80 m, on S1's
/// 1.72 m repetitions: every segment 39–40 mm too low on average, the feet through the floor), so the
/// re-rooting ([`reroot_on_feet`]) takes its reference here.
///
/// # Errors
/// A joint of `database_model` that `model` lacks (or of another type), unknown frames, `k` out of range.
pub fn database_frame_poses_at(
    database_model: &Model,
    model: &Model,
    trajectory: &Trajectory,
    k: usize,
    names: &[&str],
) -> Result<Vec<nalgebra::Isometry3<f64>>> {
    use crate::model::JointKind;
    let q = configuration_at(trajectory, k)?;
    let mut qd = database_model.neutral_configuration();
    for j in database_model.joints() {
        let n = j.kind.nq();
        if n == 0 {
            continue;
        }
        let source = if j.parent.is_none() && j.kind == JointKind::FreeFlyer {
            model.joints().iter().find(|o| o.parent.is_none() && o.kind == JointKind::FreeFlyer)
        } else {
            model.joint_id(&j.name).ok().map(|b| &model.joints()[b]).filter(|o| o.kind.nq() == n)
        };
        let Some(o) = source else {
            return Err(Error::Model {
                model: model.name().to_string(),
                message: format!(
                    "has no {}-coordinate joint {} of the database's model {}",
                    n,
                    j.name,
                    database_model.name()
                ),
            });
        };
        qd[j.q_index..j.q_index + n].copy_from_slice(&q[o.q_index..o.q_index + n]);
    }
    poses_at(database_model, &qd, names)
}

/// A foot sensor's angular rate, rad/s, above which (at the 95th percentile of |ω| over the recording) the foot
/// is taken to turn — a heel raise or a pivot reads about 1 rad/s; a foot flat on the plates reads the
/// gyroscope's noise and residual bias, 0.01–0.03.
pub const FOOT_TURNING_RAD_S: f64 = 0.3;

/// Whether a sensor on a foot says the foot turns during the recording ([`FOOT_TURNING_RAD_S`]).
pub fn foot_turned(recording: &crate::imu::ImuRecording) -> bool {
    let mut rates: Vec<f64> = recording.gyro.iter().map(|g| nalgebra::Vector3::from(*g).norm()).collect();
    if rates.is_empty() {
        return false;
    }
    let k = ((rates.len() - 1) as f64 * 0.95).round() as usize;
    let (_, p95, _) = rates.select_nth_unstable_by(k, f64::total_cmp);
    *p95 > FOOT_TURNING_RAD_S
}

/// Holds the world orientation of each frame of `feet` at its first sample's by turning the single-DOF joints
/// between the root body and the foot (its leg), sample by sample: the least-norm change (three Gauss–Newton
/// steps of `Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`, λ = 1e-3, J the foot's angular Jacobian in world axes over the leg's
/// joints, e the foot's rotation error). The changes' time derivatives (central differences, first order at the
/// ends) are added to the joints' velocities and accelerations. The base is left alone.
///
/// For a subject whose feet stay flat on the plates — the assumption of [`reroot_on_feet`]; [`imu_corrected_trial`]
/// leaves out a foot whose own sensor turns ([`foot_turned`]) — while the leg
/// joints come from IMUs, whose relative heading drifts with the gyroscopes' residual biases (measured on the
/// synthetic lab's suit, recordings cut in motion so no rest to take the biases over: the thighs' heading 1.7–4°
/// RMS from the truth, a foot's orientation drifting with them).
///
/// Returns the largest change of any joint, rad.
///
/// # Errors
/// A model whose root joint is not a free-flyer; unknown frames; a foot on the root body (no leg to turn);
/// a trajectory with fewer than 2 samples or a non-uniform rate.
pub fn pin_planted_feet(model: &Model, trajectory: &mut Trajectory, feet: &[&str]) -> Result<f64> {
    use crate::model::{JointKind, Workspace, forward_kinematics, frame_pose};
    let root = &model.joints()[0];
    if !matches!(root.kind, JointKind::FreeFlyer) || root.parent.is_some() {
        return Err(Error::Model {
            model: model.name().to_string(),
            message: "holding the feet needs a floating base (a free-flyer root joint)".into(),
        });
    }
    let n = trajectory.len();
    if n < 2 {
        return Err(Error::invalid("holding the feet", "needs at least two samples"));
    }
    let dt = (trajectory.time[n - 1] - trajectory.time[0]) / (n - 1) as f64;
    if trajectory.time.windows(2).any(|w| ((w[1] - w[0]) - dt).abs() > 1e-3 * dt) {
        return Err(Error::invalid("holding the feet", "the trajectory's rate is not uniform"));
    }
    let (nq, nv) = (trajectory.nq, trajectory.nv);
    // Each foot's leg: the single-DOF joints from the foot's body up to (excluding) the root.
    let mut legs = Vec::with_capacity(feet.len());
    for f in feet {
        let frame = model.frame_id(f)?;
        let joints: Vec<usize> = model
            .ancestors(model.frames()[frame].body)
            .filter(|&b| b != 0 && matches!(model.joints()[b].kind, JointKind::Revolute { .. }))
            .collect();
        if joints.is_empty() {
            return Err(Error::invalid(format!("holding the feet: {f}"), "is on the root body: no leg to turn"));
        }
        legs.push((frame, joints));
    }
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, &trajectory.q[..nq])?;
    let reference: Vec<_> =
        legs.iter().map(|(f, _)| frame_pose(model, &ws, *f).map(|p| p.rotation)).collect::<Result<_>>()?;
    let mut change = vec![vec![0.0; nv]; n];
    let mut largest = 0.0f64;
    for k in 1..n {
        let mut q = trajectory.q[k * nq..(k + 1) * nq].to_vec();
        for _ in 0..3 {
            forward_kinematics(model, &mut ws, &q)?;
            for ((frame, joints), r_ref) in legs.iter().zip(&reference) {
                let e = (r_ref * frame_pose(model, &ws, *frame)?.rotation.inverse()).scaled_axis();
                let m = joints.len();
                let mut jac = nalgebra::DMatrix::zeros(3, m);
                for (c, &b) in joints.iter().enumerate() {
                    if let JointKind::Revolute { axis } = &model.joints()[b].kind {
                        let a = ws.body_poses[b].rotation * axis.into_inner();
                        jac.set_column(c, &a);
                    }
                }
                let gram = &jac * jac.transpose() + nalgebra::DMatrix::identity(3, 3) * 1e-6;
                let Some(inv) = gram.try_inverse() else { continue };
                let dq = jac.transpose() * (inv * nalgebra::DVector::from_column_slice(e.as_slice()));
                for (c, &b) in joints.iter().enumerate() {
                    q[model.joints()[b].q_index] += dq[c];
                }
            }
        }
        for (_, joints) in &legs {
            for &b in joints {
                let j = &model.joints()[b];
                let d = q[j.q_index] - trajectory.q[k * nq + j.q_index];
                change[k][j.v_index] = d;
                largest = largest.max(d.abs());
                trajectory.q[k * nq + j.q_index] = q[j.q_index];
            }
        }
    }
    for (_, joints) in &legs {
        for &b in joints {
            let vi = model.joints()[b].v_index;
            let col: Vec<f64> = change.iter().map(|c| c[vi]).collect();
            let rate = crate::signal::gradient_uniform(&col, dt, crate::signal::EdgeOrder::First)?;
            let rate2 = crate::signal::gradient_uniform(&rate, dt, crate::signal::EdgeOrder::First)?;
            for k in 0..n {
                trajectory.v[k * nv + vi] += rate[k];
                trajectory.a[k * nv + vi] += rate2[k];
            }
        }
    }
    Ok(largest)
}

/// Moves the floating base of every sample so that the frames `feet` stay at the world poses `reference` (a
/// subject standing on the plates): from each foot, the root pose that puts it at its reference,
/// `T_root = T_ref · T_footᵀ … ` (= `reference · foot⁻¹ · root` at the sample's joints); with several feet,
/// the mean position and the normalised mean rotation (quaternions sign-aligned). The base's velocity and
/// acceleration (world-frame classical derivatives: ṗ, ω; their rates) are recomputed by central differences
/// (`signal::gradient_uniform`, first order at the ends; ω from the rotation's increments).
///
/// # Errors
/// A model whose root joint is not a free-flyer, unknown frames, `reference` not one pose per foot, a
/// trajectory with fewer than 2 samples or a non-uniform rate.
pub fn reroot_on_feet(
    model: &Model,
    trajectory: &mut Trajectory,
    feet: &[&str],
    reference: &[nalgebra::Isometry3<f64>],
) -> Result<()> {
    reroot(model, trajectory, feet, reference, None)
}

/// [`reroot_on_feet`] with the root body's world orientation given per sample (`rotations`): only the base's
/// position is solved from the feet (their mean position kept at the reference's).
fn reroot(
    model: &Model,
    trajectory: &mut Trajectory,
    feet: &[&str],
    reference: &[nalgebra::Isometry3<f64>],
    given: Option<&[nalgebra::UnitQuaternion<f64>]>,
) -> Result<()> {
    use crate::model::{JointKind, Workspace, forward_kinematics, frame_pose};
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};
    let root = &model.joints()[0];
    if !matches!(root.kind, JointKind::FreeFlyer) || root.parent.is_some() {
        return Err(Error::Model {
            model: model.name().to_string(),
            message: "re-rooting on the feet needs a floating base (a free-flyer root joint)".into(),
        });
    }
    if feet.is_empty() || reference.len() != feet.len() {
        return Err(Error::shape("reference foot poses", feet.len(), reference.len()));
    }
    if let Some(r) = given
        && r.len() != trajectory.len()
    {
        return Err(Error::shape("base orientations (one per sample)", trajectory.len(), r.len()));
    }
    let n = trajectory.len();
    if n < 2 {
        return Err(Error::invalid("re-rooting on the feet", "needs at least two samples"));
    }
    let dt = (trajectory.time[n - 1] - trajectory.time[0]) / (n - 1) as f64;
    if trajectory.time.windows(2).any(|w| ((w[1] - w[0]) - dt).abs() > 1e-3 * dt) {
        return Err(Error::invalid("re-rooting on the feet", "the trajectory's rate is not uniform"));
    }
    let frames: Vec<_> = feet.iter().map(|f| model.frame_id(f)).collect::<Result<_>>()?;
    let (iq, iv, nq, nv) = (root.q_index, root.v_index, trajectory.nq, trajectory.nv);
    let mut ws = Workspace::new(model);
    let mut rotations = Vec::with_capacity(n);
    let mut positions = Vec::with_capacity(n);
    for k in 0..n {
        forward_kinematics(model, &mut ws, &trajectory.q[k * nq..(k + 1) * nq])?;
        let body = ws.body_poses[0];
        let (mut p, mut q) = (Vector3::zeros(), Quaternion::new(0.0, 0.0, 0.0, 0.0));
        let mut first: Option<UnitQuaternion<f64>> = None;
        for (f, r) in frames.iter().zip(reference) {
            let t = r * frame_pose(model, &ws, *f)?.inverse() * body;
            p += t.translation.vector;
            let c = t.rotation.into_inner();
            let aligned = match first {
                Some(f0) if f0.coords.dot(&c.coords) < 0.0 => -c,
                _ => c,
            };
            first.get_or_insert(t.rotation);
            q += aligned;
        }
        let body_new = match given {
            Some(r) => {
                // The body's orientation is given: its position puts the feet's mean where the reference has it.
                let mut p = Vector3::zeros();
                for (f, rf) in frames.iter().zip(reference) {
                    let offset = (body.inverse() * frame_pose(model, &ws, *f)?).translation.vector;
                    p += rf.translation.vector - r[k] * offset;
                }
                nalgebra::Isometry3::from_parts(nalgebra::Translation3::from(p / feet.len() as f64), r[k])
            }
            None => nalgebra::Isometry3::from_parts(
                nalgebra::Translation3::from(p / feet.len() as f64),
                UnitQuaternion::from_quaternion(q),
            ),
        };
        // The root body's pose is placement · motion(q).
        let motion = root.placement.inverse() * body_new;
        let m = motion.rotation;
        let qs = &mut trajectory.q[k * nq + iq..k * nq + iq + 7];
        qs[..3].copy_from_slice(motion.translation.vector.as_slice());
        qs[3..].copy_from_slice(&[m.w, m.i, m.j, m.k]);
        positions.push(motion.translation.vector);
        rotations.push(m);
    }
    // ṗ and ω (world axes) by central differences, then their rates.
    let mut vel = vec![[0.0; 6]; n];
    for k in 0..n {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        let h = (b - a) as f64 * dt;
        let v = (positions[b] - positions[a]) / h;
        let w = (rotations[b] * rotations[a].inverse()).scaled_axis() / h;
        vel[k] = [v.x, v.y, v.z, w.x, w.y, w.z];
    }
    for c in 0..6 {
        let col: Vec<f64> = vel.iter().map(|v| v[c]).collect();
        let acc = crate::signal::gradient_uniform(&col, dt, crate::signal::EdgeOrder::First)?;
        for k in 0..n {
            trajectory.v[k * nv + iv + c] = col[k];
            trajectory.a[k * nv + iv + c] = acc[k];
        }
    }
    Ok(())
}
