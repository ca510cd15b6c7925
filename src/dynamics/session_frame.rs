//! The frame the session estimator works in, derived from the session's own data so that the estimate does not
//! depend on where a lab put its world origin or which way its axes point.
//!
//! The Bayesian estimator gives every wrench channel (fx … mz) its own noise variance, offset prior and
//! residual analysis. Those are per-axis quantities, and a moment is a moment about a point: expressed in the
//! lab's world frame, a yaw of the lab mixes fx with fy, and moving the origin adds `t × F` to every moment, so
//! the estimate would move with the lab's choice of frame. [`SessionFrame::of_session`] defines instead:
//! - **z** up, against gravity (the only direction physics singles out);
//! - **x** the mean heading of the floating root body: the mean over the session of the root's x axis projected
//!   onto the horizontal plane — "forward" for a subject whose pelvis x points forward (the root's y or z axis
//!   instead when x stands nearly upright: the first whose mean projection is at least half the largest);
//!   **y** = z × x;
//! - the **origin** at the mean position of the model's lowest point (of each sample's body and frame origins,
//!   the lowest along gravity, averaged over the session): the floor under the feet, for a model with soles —
//!   where a lab puts its origin, near the plates. Moments about a point on the floor keep the plates' offsets
//!   small and little correlated with the forces. Measured on the synthetic lab (`tests/ladder_acceptance.rs`,
//!   own motion capture): the estimate is not indifferent to this point — moments about the floor under the
//!   mean pelvis position instead (2.4 cm ahead of the feet) gave segment masses 0.289 against 0.270 % BM for
//!   S2 and 0.276 against 0.247 for S3.
//!
//! Every one of these is carried along by a rigid change of the world frame (with gravity turned alike), so the
//! estimate in this frame is the same whatever frame the kinematics and the wrench were given in. It applies to
//! models whose roots are all free-flyers attached with an identity placement; a model fixed to the world (an arm
//! on a table) has its world frame as the session frame ([`SessionFrame::derived`] false): that frame is a
//! physical part of the model.

use crate::io::csv::{TrajectoryFile, WrenchSeries};
use crate::model::{JointKind, Model, Workspace, forward_kinematics};
use crate::{Error, Result};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// At most this many samples per trial enter the frame's means (evenly spaced): the means need no more.
const FRAME_SAMPLES_PER_TRIAL: usize = 2000;

/// A root axis is the heading when its mean horizontal projection is at least this share of the largest one's.
const HEADING_AXIS_SHARE: f64 = 0.5;

/// The session frame (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SessionFrame {
    /// `world_from_session`: the session frame's origin (world coordinates, m) and axes (world axes).
    pub world_from_session: Isometry3<f64>,
    /// True when the frame was derived from the data; false when it is the given world frame.
    pub derived: bool,
}

impl SessionFrame {
    /// The given world frame.
    pub fn world() -> Self {
        SessionFrame { world_from_session: Isometry3::identity(), derived: false }
    }

    /// The session frame of `trajectories` (module docs); the world frame for a model that is not floating with
    /// identity-placed free-flyer roots, or for zero gravity (no up).
    pub fn of_session(model: &Model, trajectories: &[&TrajectoryFile], gravity: &Vector3<f64>) -> Result<Self> {
        let roots: Vec<usize> = model.roots().collect();
        let floating = !roots.is_empty()
            && roots.iter().all(|&r| {
                let j = &model.joints()[r];
                j.kind == JointKind::FreeFlyer && j.placement == Isometry3::identity()
            });
        let g = gravity.norm();
        if !(floating && g > 0.0 && g.is_finite()) {
            return Ok(Self::world());
        }
        let up = -gravity / g;
        let root = &model.joints()[roots[0]];
        let mut ws = Workspace::new(model);
        let mut sum_lowest = Vector3::zeros();
        let mut axes = [Vector3::zeros(); 3];
        let mut count = 0usize;
        for file in trajectories {
            let traj = &file.trajectory;
            let n = traj.len();
            let stride = n.div_ceil(FRAME_SAMPLES_PER_TRIAL).max(1);
            for i in (0..n).step_by(stride) {
                let (q, _, _) = traj.sample(i);
                let qi = &q[root.q_index..root.q_index + 7];
                let o = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(qi[3], qi[4], qi[5], qi[6]));
                forward_kinematics(model, &mut ws, q)?;
                let points = ws
                    .body_poses
                    .iter()
                    .map(|pose| pose.translation.vector)
                    .chain(model.frames().iter().map(|f| (ws.body_poses[f.body] * f.placement).translation.vector));
                let lowest = points.min_by(|a, b| up.dot(a).total_cmp(&up.dot(b))).unwrap_or_default();
                sum_lowest += lowest;
                for (k, axis) in axes.iter_mut().enumerate() {
                    let a = o * Vector3::ith(k, 1.0);
                    *axis += a - up * up.dot(&a);
                }
                count += 1;
            }
        }
        if count == 0 {
            return Err(Error::invalid("session frame", "the session has no samples"));
        }
        // The first of the root's axes that lies about as flat as the flattest: a standing pelvis has x and y both
        // horizontal, and a choice by the larger of two near-equal norms would swap the session's x and y between
        // sessions on a whim.
        let largest = axes.iter().map(|a| a.norm()).fold(0.0, f64::max);
        let mut heading = axes.iter().copied().find(|a| a.norm() >= HEADING_AXIS_SHARE * largest).unwrap_or_default();
        if !(heading.norm() > 1e-9 * count as f64) {
            // No mean heading at all (a root turning evenly through every direction): the world's x (or y) laid
            // flat. Not frame-independent, and only reached by such a session.
            let x = Vector3::x();
            heading = x - up * up.dot(&x);
            if heading.norm() < 1e-6 {
                heading = Vector3::y() - up * up.dot(&Vector3::y());
            }
        }
        let x = heading.normalize();
        let y = up.cross(&x);
        let origin = sum_lowest / count as f64;
        let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, up]));
        let frame = SessionFrame {
            world_from_session: Isometry3::from_parts(
                Translation3::from(origin),
                UnitQuaternion::from_rotation_matrix(&rotation),
            ),
            derived: true,
        };
        if !frame.world_from_session.to_homogeneous().iter().all(|v| v.is_finite()) {
            return Err(Error::invalid("session frame", "the root's positions or orientations are not finite"));
        }
        Ok(frame)
    }

    /// Gravity in session axes.
    pub fn gravity(&self, gravity: &Vector3<f64>) -> Vector3<f64> {
        self.world_from_session.rotation.inverse() * gravity
    }

    /// A trajectory of `model` in session coordinates: every free-flyer root's pose, velocity and acceleration
    /// (world axes, module docs of [`crate::model`]) re-expressed; joint coordinates unchanged.
    pub fn trajectory(&self, model: &Model, file: &TrajectoryFile) -> TrajectoryFile {
        let mut out = file.clone();
        if !self.derived {
            return out;
        }
        let inv = self.world_from_session.inverse();
        let tr = &mut out.trajectory;
        let (nq, nv) = (tr.nq, tr.nv);
        for root in model.roots() {
            let j = &model.joints()[root];
            if j.kind != JointKind::FreeFlyer {
                continue;
            }
            for i in 0..tr.len() {
                let q = &mut tr.q[i * nq + j.q_index..i * nq + j.q_index + 7];
                let p = inv * nalgebra::Point3::new(q[0], q[1], q[2]);
                let o =
                    inv.rotation * UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[4], q[5], q[6]));
                q[..3].copy_from_slice(p.coords.as_slice());
                q[3..7].copy_from_slice(&[o.w, o.i, o.j, o.k]);
                for x in [&mut tr.v, &mut tr.a] {
                    let x = &mut x[i * nv + j.v_index..i * nv + j.v_index + 6];
                    for k in [0, 3] {
                        let v = inv.rotation * Vector3::new(x[k], x[k + 1], x[k + 2]);
                        x[k..k + 3].copy_from_slice(v.as_slice());
                    }
                }
            }
        }
        out
    }

    /// A ground-on-body wrench series (world axes, moment about the world origin) in session axes, moment about
    /// the session origin.
    pub fn wrench(&self, series: &WrenchSeries) -> WrenchSeries {
        if !self.derived {
            return series.clone();
        }
        WrenchSeries {
            time: series.time.clone(),
            values: series.values.iter().map(|w| self.world_to_session(w)).collect(),
        }
    }

    fn world_to_session(&self, w: &[f64; 6]) -> [f64; 6] {
        let c = self.world_from_session.translation.vector;
        let r_inv = self.world_from_session.rotation.inverse();
        let f = Vector3::new(w[0], w[1], w[2]);
        let m = Vector3::new(w[3], w[4], w[5]) - c.cross(&f);
        let (f, m) = (r_inv * f, r_inv * m);
        [f.x, f.y, f.z, m.x, m.y, m.z]
    }

    /// A wrench (or a change of wrench: an offset, a drift) in session axes about the session origin, back in
    /// world axes about the world origin.
    pub fn to_world(&self, w: &[f64; 6]) -> [f64; 6] {
        if !self.derived {
            return *w;
        }
        let r = self.world_from_session.rotation;
        let f = r * Vector3::new(w[0], w[1], w[2]);
        let m = r * Vector3::new(w[3], w[4], w[5]) + self.world_from_session.translation.vector.cross(&f);
        [f.x, f.y, f.z, m.x, m.y, m.z]
    }
}
