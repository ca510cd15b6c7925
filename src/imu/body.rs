//! Inverse kinematics of a whole body from a set of IMUs (report 3.1.3): which joints a set of sensors
//! determines, and their (q, q̇, q̈) over time.
//!
//! ## Sensors and chains
//! Each sensor is strapped to a frame of the model ([`SensorPlacement`]: `frame_from_sensor`, its misalignment
//! and offset, as a sensor-to-segment calibration gives them). A sensor's **parent** is the nearest sensor on a
//! strict ancestor body; the joints between the two frames form its chain ([`super::ik::Chain`]
//! `PARENT_FRAME:FRAME`), solved by the two-sensor IK of [`super::ik`] (the relative angular velocity through
//! the Jacobian's angular rows, drift corrected toward both sensors' orientation estimates). The relative
//! orientation of two sensors determines at most three joints, so a chain of more is reported as
//! [`ChainStatus::Undetermined`] and left alone; a sensor without a parent (on the floating base, e.g. the
//! waist) is a [`ChainStatus::Root`]: its joints are the base's, which the IK does not solve. On
//! `builtin:human`, a full suit (pelvis, sternum, head, upper arms, forearms, hands, thighs, shanks, feet)
//! determines all 30 joints; the report's set (right wrist, right palm, left foot, waist) only the right wrist
//! joint (the palm's chain from the wrist sensor): the wrist sensor is 8 joints from the waist, the foot 6.
//!
//! ## Placement CSV
//! `name, frame, qw, qx, qy, qz, x, y, z`: one row per sensor; `(qw, qx, qy, qz)` the frame-from-sensor
//! rotation (normalised on reading; a norm off by more than 1e-3 is an error), `(x, y, z)` the sensor origin in
//! the frame, m. Errors name the file, the line and the column.

use super::ik::{Chain, IkInput, IkOptions, ParentSensor, ik};
use super::orientation::ImuRecording;
use crate::model::Model;
use crate::{Error, Result};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use std::fmt::Write as _;
use std::path::Path;

/// Columns of a placement CSV file (module docs).
pub const PLACEMENT_COLUMNS: [&str; 9] = ["name", "frame", "qw", "qx", "qy", "qz", "x", "y", "z"];

/// Where one sensor is strapped.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorPlacement {
    pub name: String,
    /// A frame of the model (body or site).
    pub frame: String,
    /// The sensor frame in `frame`: rotation (sensor to frame coordinates) and origin, m.
    pub frame_from_sensor: Isometry3<f64>,
}

/// Joint trajectories of some joints over time: what IMU-based inverse kinematics gives (report 3.1.3). `q`,
/// `v`, `a` are `[sample][joint]`, rad, rad/s, rad/s² (m for prismatic joints).
#[derive(Clone, Debug, PartialEq)]
pub struct JointSeries {
    /// Joint names of the model, one per column.
    pub joints: Vec<String>,
    /// Seconds, increasing, on the sensors' clock.
    pub time: Vec<f64>,
    pub q: Vec<Vec<f64>>,
    pub v: Vec<Vec<f64>>,
    pub a: Vec<Vec<f64>>,
}

/// What a sensor's chain is.
#[derive(Clone, Debug, PartialEq)]
pub enum ChainStatus {
    /// Solved from the sensor and its parent.
    Solved,
    /// No sensor on an ancestor body: the sensor moves with the base.
    Root,
    /// More joints than the relative orientation determines.
    Undetermined { dof: usize },
}

/// A sensor, its parent and the chain between them.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorChain {
    /// Index of the sensor in the placements.
    pub sensor: usize,
    /// Index of its parent sensor.
    pub parent: Option<usize>,
    /// The joints between the parent's frame and the sensor's (`None` for a root).
    pub chain: Option<Chain>,
    pub status: ChainStatus,
}

/// The chains of a sensor set (module docs), one per sensor, in order.
///
/// Errors: an unknown frame, two sensors with one name.
pub fn sensor_chains(model: &Model, placements: &[SensorPlacement]) -> Result<Vec<SensorChain>> {
    let mut bodies = Vec::with_capacity(placements.len());
    for (i, p) in placements.iter().enumerate() {
        if placements[..i].iter().any(|o| o.name == p.name) {
            return Err(Error::invalid("IMU sensor set", format!("two sensors are named {:?}", p.name)));
        }
        bodies.push(rigid_body(model, model.frames()[model.frame_id(&p.frame)?].body));
    }
    let mut out = Vec::with_capacity(placements.len());
    for (i, p) in placements.iter().enumerate() {
        // The nearest strict ancestor body that carries a sensor (the first such sensor in the list).
        let parent =
            model.ancestors(bodies[i]).skip(1).find_map(|b| (0..placements.len()).find(|&k| k != i && bodies[k] == b));
        // (`bodies` are the moving bodies: an ancestor that is a fixed link carries no sensor of its own.)
        let Some(parent) = parent else {
            out.push(SensorChain { sensor: i, parent: None, chain: None, status: ChainStatus::Root });
            continue;
        };
        let chain = Chain::new(model, &placements[parent].frame, &p.frame)?;
        let status =
            if chain.dof() <= 3 { ChainStatus::Solved } else { ChainStatus::Undetermined { dof: chain.dof() } };
        out.push(SensorChain { sensor: i, parent: Some(parent), chain: Some(chain), status });
    }
    Ok(out)
}

/// The body that moves `body`: `body` itself, or, through fixed joints (a URDF's site links), the first
/// ancestor whose joint moves. Sensors on rigidly joined bodies ride on the same segment.
pub(crate) fn rigid_body(model: &Model, body: usize) -> usize {
    model.ancestors(body).find(|&b| !matches!(model.joints()[b].kind, crate::model::JointKind::Fixed)).unwrap_or(body)
}

/// One chain's outcome in [`body_ik`].
#[derive(Clone, Debug, PartialEq)]
pub struct ChainOutcome {
    pub sensor: String,
    pub parent: Option<String>,
    /// The chain's joints (solved or not).
    pub joints: Vec<String>,
    pub status: ChainStatus,
    pub rank_drops: usize,
    pub velocity_holds: usize,
    pub position_holds: usize,
}

/// The joints a sensor set determined, over the sensors' samples, and what happened to each chain.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyIk {
    pub series: JointSeries,
    pub chains: Vec<ChainOutcome>,
}

/// Solves every determined chain of `placements` ([`sensor_chains`]) from `recordings` (one per placement, in
/// order, sharing their clock) with the two-sensor IK ([`super::ik::ik`] with [`IkInput::parent`]), starting
/// at `initial_q` (nq; the configuration at the first sample: each chain starts from its joints there).
/// `options` apply to every chain (default mode; [`super::ik::DriftCorrection::Gravity`] means both sensors'
/// VQF inclinations).
///
/// Errors: a count of recordings different from the placements, no determined chain, the errors of
/// [`sensor_chains`] and [`ik`] (the chain named).
pub fn body_ik(
    model: &Model,
    placements: &[SensorPlacement],
    recordings: &[ImuRecording],
    initial_q: &[f64],
    options: &IkOptions,
) -> Result<BodyIk> {
    if recordings.len() != placements.len() {
        return Err(Error::shape("IMU recordings (one per sensor)", placements.len(), recordings.len()));
    }
    let chains = sensor_chains(model, placements)?;
    if !chains.iter().any(|c| c.status == ChainStatus::Solved) {
        return Err(Error::invalid(
            "IMU sensor set",
            format!(
                "no chain is determined: {} (a sensor needs another on an ancestor body at most 3 joints away)",
                describe(model, placements, &chains)
            ),
        ));
    }
    let time = recordings[chains.iter().find(|c| c.status == ChainStatus::Solved).map_or(0, |c| c.sensor)].time.clone();
    let n = time.len();
    let mut series = JointSeries {
        joints: Vec::new(),
        time,
        q: vec![Vec::new(); n],
        v: vec![Vec::new(); n],
        a: vec![Vec::new(); n],
    };
    let mut outcomes = Vec::with_capacity(chains.len());
    for c in &chains {
        let p = &placements[c.sensor];
        let joints: Vec<String> = c
            .chain
            .as_ref()
            .map(|ch| ch.joint_names(model).iter().map(|s| s.to_string()).collect())
            .unwrap_or_default();
        let mut outcome = ChainOutcome {
            sensor: p.name.clone(),
            parent: c.parent.map(|k| placements[k].name.clone()),
            joints: joints.clone(),
            status: c.status.clone(),
            rank_drops: 0,
            velocity_holds: 0,
            position_holds: 0,
        };
        if let (ChainStatus::Solved, Some(chain), Some(parent)) = (&c.status, &c.chain, c.parent) {
            let input = IkInput {
                imu: recordings[c.sensor].clone(),
                initial_q: initial_q.to_vec(),
                sensor: p.frame_from_sensor,
                report_frames: None,
                parent: Some(ParentSensor {
                    imu: recordings[parent].clone(),
                    sensor: placements[parent].frame_from_sensor,
                }),
            };
            let out = ik(model, chain, &input, options).map_err(|e| match e {
                Error::InvalidInput { what, message } => {
                    Error::InvalidInput { what: format!("IMU {} (chain {}): {what}", p.name, chain.name), message }
                }
                other => other,
            })?;
            if out.trajectory.len() != n {
                return Err(Error::shape(format!("IMU {} samples", p.name), n, out.trajectory.len()));
            }
            let (nq, nv) = (out.trajectory.nq, out.trajectory.nv);
            for k in 0..n {
                for (&qi, &vi) in chain.q_index.iter().zip(&chain.v_index) {
                    series.q[k].push(out.trajectory.q[k * nq + qi]);
                    series.v[k].push(out.trajectory.v[k * nv + vi]);
                    series.a[k].push(out.trajectory.a[k * nv + vi]);
                }
            }
            series.joints.extend(joints);
            outcome.rank_drops = out.rank_drops.len();
            outcome.velocity_holds = out.velocity_holds;
            outcome.position_holds = out.position_holds;
        }
        outcomes.push(outcome);
    }
    Ok(BodyIk { series, chains: outcomes })
}

/// One line per sensor: `name ← parent: joints (status)`.
pub fn describe(model: &Model, placements: &[SensorPlacement], chains: &[SensorChain]) -> String {
    let mut s = String::new();
    for c in chains {
        let name = &placements[c.sensor].name;
        let joints = c.chain.as_ref().map(|ch| ch.joint_names(model).join(" ")).unwrap_or_default();
        let _ = match (&c.status, c.parent) {
            (ChainStatus::Root, _) | (_, None) => write!(s, "{name}: root (moves with the base); "),
            (ChainStatus::Solved, Some(p)) => write!(s, "{name} <- {}: {joints}; ", placements[p].name),
            (ChainStatus::Undetermined { dof }, Some(p)) => {
                write!(s, "{name} <- {}: {dof} joints, not determined ({joints}); ", placements[p].name)
            }
        };
    }
    s.trim_end_matches("; ").to_string()
}

/// Reads a placement CSV file (module docs).
pub fn read_sensor_placements(path: &Path) -> Result<Vec<SensorPlacement>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_sensor_placements(&text, &path.display().to_string())
}

/// Parses the text of a placement CSV file; `source` names it in errors.
pub fn parse_sensor_placements(text: &str, source: &str) -> Result<Vec<SensorPlacement>> {
    let err = |line: u64, column: &str, message: String| Error::Csv {
        file: source.to_string(),
        line,
        column: column.to_string(),
        message,
    };
    let mut reader =
        ::csv::ReaderBuilder::new().trim(::csv::Trim::All).from_reader(text.trim_start_matches('\u{feff}').as_bytes());
    let header = reader.headers().map_err(|e| err(1, "header", e.to_string()))?.clone();
    let mut index = [0usize; 9];
    for (k, name) in PLACEMENT_COLUMNS.iter().enumerate() {
        index[k] = header.iter().position(|h| h == *name).ok_or_else(|| {
            err(1, name, format!("missing column; a placement file needs {}", PLACEMENT_COLUMNS.join(", ")))
        })?;
    }
    let mut out = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| err(e.position().map_or(0, |p| p.line()), "row", e.to_string()))?;
        let line = record.position().map_or(0, |p| p.line());
        let field = |k: usize| record.get(index[k]).unwrap_or("");
        let number = |k: usize| -> Result<f64> {
            let s = field(k);
            s.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| err(line, PLACEMENT_COLUMNS[k], format!("{s:?} is not a finite number")))
        };
        let name = field(0).to_string();
        let frame = field(1).to_string();
        if name.is_empty() || frame.is_empty() {
            return Err(err(line, if name.is_empty() { "name" } else { "frame" }, "is empty".into()));
        }
        let q = Quaternion::new(number(2)?, number(3)?, number(4)?, number(5)?);
        if (q.norm() - 1.0).abs() > 1e-3 {
            return Err(err(
                line,
                "qw",
                format!("the rotation quaternion has norm {} (a unit quaternion expected)", q.norm()),
            ));
        }
        let offset = Vector3::new(number(6)?, number(7)?, number(8)?);
        // A quaternion written by `sensor_placements_csv` is unit to the last bit: keep it so, bit for bit.
        let rotation = if (q.norm_squared() - 1.0).abs() <= 4.0 * f64::EPSILON {
            UnitQuaternion::new_unchecked(q)
        } else {
            UnitQuaternion::from_quaternion(q)
        };
        out.push(SensorPlacement {
            name,
            frame,
            frame_from_sensor: Isometry3::from_parts(Translation3::from(offset), rotation),
        });
    }
    if out.is_empty() {
        return Err(err(1, "row", "no sensor: the file has a header and no rows".into()));
    }
    Ok(out)
}

/// The text of a placement CSV file (Rust's shortest round-trip formatting).
pub fn sensor_placements_csv(placements: &[SensorPlacement]) -> String {
    let mut s = PLACEMENT_COLUMNS.join(",");
    s.push('\n');
    for p in placements {
        let r = p.frame_from_sensor.rotation;
        let t = p.frame_from_sensor.translation.vector;
        let _ =
            writeln!(s, "{},{},{:?},{:?},{:?},{:?},{:?},{:?},{:?}", p.name, p.frame, r.w, r.i, r.j, r.k, t.x, t.y, t.z);
    }
    s
}

/// Writes a placement CSV file atomically.
pub fn write_sensor_placements(path: &Path, placements: &[SensorPlacement]) -> Result<()> {
    crate::io::write_atomic(path, sensor_placements_csv(placements).as_bytes())
}

/// How far one chain's start was turned by [`align_to_gravity`].
#[derive(Clone, Debug, PartialEq)]
pub struct ChainAlignment {
    pub sensor: String,
    /// The angle between gravity's direction as the child sensor measured it and as the model put it (through
    /// the parent sensor's measurement and the chain's joints), rad, before and after.
    pub before_rad: f64,
    pub after_rad: f64,
}

/// The start configuration after [`align_to_gravity`], and what it did per chain.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseAlignment {
    /// nq: `initial_q` with the solved chains' joints turned.
    pub q: Vec<f64>,
    pub chains: Vec<ChainAlignment>,
}

/// The largest turn of a chain's joints at the start (rad): more means the sensor is not where its placement
/// says, or the gravity directions are wrong.
pub const MAX_ALIGNMENT_RAD: f64 = 1.5;
/// The misfit of a sensor's inclination expected at the start (rad): accelerometer bias and cross-axis errors,
/// the orientation estimate's degree during motion, a placement known to a degree or two.
pub const ALIGNMENT_MISFIT_RAD: f64 = 2.0 * std::f64::consts::PI / 180.0;
/// How far a joint of the start pose may be from the subject's (rad): two people standing at rest.
pub const ALIGNMENT_PRIOR_RAD: f64 = 0.25;

/// Where gravity's direction in each sensor's axes at the first sample comes from, for [`align_to_gravity`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StartGravity {
    /// The subject stood still over this window (s, on the recordings' clock, starting at the first sample:
    /// e.g. [`leading_rest`]): the mean specific force (an accelerometer at rest reads −g).
    Rest((f64, f64)),
    /// The offline VQF estimate's inclination at the first sample (6D; the acausal pass makes it as good there
    /// as anywhere, about a degree during motion: docs/imu.md), for recordings that start in motion.
    Estimate,
}

/// Gravity's "up" direction in each sensor's axes at the first sample (unit vectors, one per recording).
///
/// Errors: a rest window with no samples, or one over which a sensor's mean specific force is not within
/// 0.5–1.5 g ([`crate::dynamics::GRAVITY`]); those of the orientation estimate (each naming the sensor).
pub fn gravity_in_sensors(
    placements: &[SensorPlacement],
    recordings: &[ImuRecording],
    source: StartGravity,
) -> Result<Vec<Vector3<f64>>> {
    if recordings.len() != placements.len() {
        return Err(Error::shape("IMU recordings (one per sensor)", placements.len(), recordings.len()));
    }
    let g = crate::dynamics::GRAVITY.norm();
    let mut up = Vec::with_capacity(placements.len());
    for (p, r) in placements.iter().zip(recordings) {
        match source {
            StartGravity::Rest(window) => {
                let what =
                    || format!("IMU {}: gravity over the rest window [{:.3}, {:.3}] s", p.name, window.0, window.1);
                let (mut sum, mut n) = (Vector3::zeros(), 0usize);
                for (t, a) in r.time.iter().zip(&r.acc) {
                    if *t >= window.0 && *t <= window.1 {
                        sum += Vector3::from(*a);
                        n += 1;
                    }
                }
                if n == 0 {
                    return Err(Error::invalid(what(), "the window holds no sample"));
                }
                let mean = sum / n as f64;
                if !(mean.norm() > 0.5 * g && mean.norm() < 1.5 * g) {
                    return Err(Error::invalid(
                        what(),
                        format!("the mean specific force is {:.2} m/s²; a sensor at rest reads {g:.2}", mean.norm()),
                    ));
                }
                up.push(mean.normalize());
            }
            StartGravity::Estimate => {
                let options = super::OrientationOptions { use_magnetometer: false, ..Default::default() };
                let o = super::estimate_orientation(r, super::OrientationMethod::VqfOffline, &options).map_err(
                    |e| match e {
                        Error::InvalidInput { what, message } => {
                            Error::InvalidInput { what: format!("IMU {}: {what}", p.name), message }
                        }
                        other => other,
                    },
                )?;
                let q0 = o[0];
                let earth_from_sensor = UnitQuaternion::from_quaternion(Quaternion::new(q0[0], q0[1], q0[2], q0[3]));
                up.push(earth_from_sensor.inverse() * Vector3::z());
            }
        }
    }
    Ok(up)
}

/// Turns the start configuration `initial_q` (nq; typically another person's pose, e.g. the closest
/// repetition's) so that every solved chain ([`sensor_chains`]) agrees with gravity's direction in each
/// sensor's axes at the first sample (`up`, one unit vector per placement: [`gravity_in_sensors`]).
///
/// For a chain from parent sensor p to child c, the relative rotation the chain's joints produce, `R_pc(q)`,
/// must map u_c onto u_p. That fixes two of the chain's degrees of freedom — the child's inclination relative
/// to its parent; the third (its heading about the vertical) is not observable from gravity and stays the start
/// configuration's: each chain is solved by Gauss–Newton from `initial_q` with the start pose as a prior (σ
/// [`ALIGNMENT_PRIOR_RAD`] per joint, against a misfit σ [`ALIGNMENT_MISFIT_RAD`]; at most 100 steps), so that
/// a joint that barely changes the inclination (a pronation with the forearm hanging) stays put. A one-joint
/// chain (a hinge) gets its best fit. The two-sensor IK corrects the inclination during the motion too, but
/// from a wrong start it takes seconds, and a start that is wrong by tens of degrees turns the relative angular
/// velocities about the wrong axes meanwhile (measured on the synthetic lab, whose recordings start in motion:
/// upper arms 19–21° off at the start with the closest repetition's pose).
///
/// Errors: `up` not one per placement; a chain that would turn by more than [`MAX_ALIGNMENT_RAD`] (naming the
/// sensor); those of [`sensor_chains`] and of forward kinematics.
pub fn align_to_gravity(
    model: &Model,
    placements: &[SensorPlacement],
    up: &[Vector3<f64>],
    initial_q: &[f64],
) -> Result<PoseAlignment> {
    use crate::model::{JointKind, Workspace, forward_kinematics, frame_pose};
    if up.len() != placements.len() {
        return Err(Error::shape("gravity directions (one per sensor)", placements.len(), up.len()));
    }
    let chains = sensor_chains(model, placements)?;
    let mut q = initial_q.to_vec();
    let mut ws = Workspace::new(model);
    let mut out = Vec::new();
    for c in &chains {
        let (ChainStatus::Solved, Some(chain), Some(parent)) = (&c.status, &c.chain, c.parent) else { continue };
        let (pp, cp) = (&placements[parent], &placements[c.sensor]);
        let (pf, cf) = (model.frame_id(&pp.frame)?, model.frame_id(&cp.frame)?);
        let n = chain.dof();
        let mut first = None;
        let mut last;
        let mut iteration = 0;
        loop {
            forward_kinematics(model, &mut ws, &q)?;
            let r_wp = (frame_pose(model, &ws, pf)? * pp.frame_from_sensor).rotation;
            let r_wc = (frame_pose(model, &ws, cf)? * cp.frame_from_sensor).rotation;
            // The child's measured up in the parent sensor's axes, against the parent's measured up.
            let v = r_wp.inverse() * (r_wc * up[c.sensor]);
            let target = up[parent];
            let axis = v.cross(&target);
            let angle = axis.norm().atan2(v.dot(&target));
            last = angle;
            first.get_or_insert(angle);
            if angle < 1e-12 || iteration == 100 {
                break;
            }
            iteration += 1;
            // Rotating the child by δθ (parent sensor axes) moves v by δθ × v: only δθ ⊥ v counts.
            let e1 = v.cross(&if v.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() }).normalize();
            let e2 = v.cross(&e1);
            let wanted = if axis.norm() > 0.0 { axis.normalize() * angle } else { e1 * angle };
            let mut a = nalgebra::DMatrix::zeros(2, n);
            for (k, &b) in chain.joints.iter().enumerate() {
                if let JointKind::Revolute { axis } = &model.joints()[b].kind {
                    let a_p = r_wp.inverse() * (ws.body_poses[b].rotation * axis.into_inner());
                    a[(0, k)] = e1.dot(&a_p);
                    a[(1, k)] = e2.dot(&a_p);
                }
            }
            let b = nalgebra::DVector::from_column_slice(&[e1.dot(&wanted), e2.dot(&wanted)]);
            // Gauss–Newton on |r|² / σ_m² + |q − q₀|² / σ_p² (the start pose as a prior): a joint whose axis
            // nearly lies along v (a pronation with the forearm hanging) barely changes the inclination, and
            // without the prior a residual of a degree would swing it by radians.
            let mu = (ALIGNMENT_MISFIT_RAD / ALIGNMENT_PRIOR_RAD).powi(2);
            let offset = nalgebra::DVector::from_iterator(n, chain.q_index.iter().map(|&qi| q[qi] - initial_q[qi]));
            let normal = a.transpose() * &a + nalgebra::DMatrix::identity(n, n) * mu;
            let rhs = a.transpose() * b - offset * mu;
            let Some(chol) = normal.cholesky() else { break };
            let mut dq = chol.solve(&rhs);
            let norm = dq.norm();
            if norm > 0.5 {
                dq *= 0.5 / norm;
            }
            for (k, &qi) in chain.q_index.iter().enumerate() {
                q[qi] += dq[k];
            }
            if norm < 1e-12 {
                break; // at the fit's optimum (a hinge cannot reach every inclination)
            }
        }
        let before = first.unwrap_or(0.0);
        let turned: f64 = chain.q_index.iter().map(|&qi| (q[qi] - initial_q[qi]).powi(2)).sum::<f64>().sqrt();
        if !(turned <= MAX_ALIGNMENT_RAD) {
            return Err(Error::invalid(
                format!("IMU {} (chain {}): start pose from gravity", cp.name, chain.name),
                format!(
                    "its joints would turn by {turned:.2} rad (more than {MAX_ALIGNMENT_RAD}): is the sensor where \
                     its placement says, and was the subject at rest?"
                ),
            ));
        }
        out.push(ChainAlignment { sensor: cp.name.clone(), before_rad: before, after_rad: last });
    }
    Ok(PoseAlignment { q, chains: out })
}

/// A sample is quiet when every sensor's gyroscope reads less than this, rad/s (a consumer gyroscope's residual
/// bias is about 0.01 rad/s per axis, its noise 1.4e-3 rad/s per sample at 60 Hz).
pub const REST_GYRO_RAD_S: f64 = 0.03;
/// The shortest quiet start that is taken as a rest window, s.
pub const MIN_REST_S: f64 = 0.25;

/// The window `[t0, t1]` (s) of quiet samples at the start of the recordings (all sensors' |gyroscope| below
/// `max_gyro_rad_s`), when it lasts at least [`MIN_REST_S`]; `None` otherwise. The recordings share their
/// clock (checked by the IK).
pub fn leading_rest(recordings: &[ImuRecording], max_gyro_rad_s: f64) -> Option<(f64, f64)> {
    let first = recordings.first()?;
    let n = recordings.iter().map(|r| r.len()).min()?;
    let quiet = |k: usize| recordings.iter().all(|r| Vector3::from(r.gyro[k]).norm() < max_gyro_rad_s);
    let end = (0..n).take_while(|&k| quiet(k)).last()?;
    let (t0, t1) = (first.time[0], first.time[end]);
    (t1 - t0 >= MIN_REST_S).then_some((t0, t1))
}
