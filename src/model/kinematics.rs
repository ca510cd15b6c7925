//! Forward kinematics, frame poses and geometric Jacobians (report eq. 2.10–2.11), and configuration integration.

use super::{BodyId, FrameId, JointKind, Model};
use crate::{Error, Result};
use nalgebra::{DMatrix, Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};

/// The axes a Jacobian is expressed in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceFrame {
    /// World axes: rows 0–2 are the velocity of the frame origin (or point) in the world frame, rows 3–5 the angular
    /// velocity in the world frame. This is the report's eq. 2.11 and Pinocchio's `LOCAL_WORLD_ALIGNED`.
    World,
    /// The frame's own axes: the same two vectors, expressed in the frame (Pinocchio's `LOCAL`).
    Local,
}

/// Mutable scratch for the kinematic algorithms; one per thread. [`forward_kinematics`] fills `body_poses`.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// `world_from_body` for every body, after [`forward_kinematics`].
    pub body_poses: Vec<Isometry3<f64>>,
    /// The configuration of the last [`forward_kinematics`] (function joints' subspaces depend on it).
    pub(crate) q_cache: Vec<f64>,
    fk_done: bool,
}

impl Workspace {
    pub fn new(model: &Model) -> Self {
        Workspace { body_poses: vec![Isometry3::identity(); model.n_bodies()], q_cache: Vec::new(), fk_done: false }
    }
}

/// Tolerance on |‖quaternion‖ − 1| for free-flyer configurations. Inputs within it are normalised silently.
pub const UNIT_QUATERNION_TOLERANCE: f64 = 1e-6;

fn free_flyer_pose(q: &[f64], joint_name: &str) -> Result<Isometry3<f64>> {
    let quat = Quaternion::new(q[3], q[4], q[5], q[6]);
    let norm = quat.norm();
    if (norm - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
        return Err(Error::invalid(
            format!("free-flyer {joint_name:?} quaternion (qw, qx, qy, qz)"),
            format!("must have unit norm (within {UNIT_QUATERNION_TOLERANCE:e}), found norm {norm}"),
        ));
    }
    Ok(Isometry3::from_parts(Translation3::new(q[0], q[1], q[2]), UnitQuaternion::new_unchecked(quat / norm)))
}

/// Computes `world_from_body` of every body for configuration `q` (length `nq`) into `ws.body_poses`.
///
/// Errors: wrong length, non-finite entries, a free-flyer quaternion whose norm is not 1 within
/// `UNIT_QUATERNION_TOLERANCE`.
pub fn forward_kinematics(model: &Model, ws: &mut Workspace, q: &[f64]) -> Result<()> {
    ws.fk_done = false;
    if q.len() != model.nq() {
        return Err(Error::shape(format!("configuration q of model {}", model.name()), model.nq(), q.len()));
    }
    if let Some(i) = q.iter().position(|x| !x.is_finite()) {
        return Err(Error::invalid(format!("configuration q[{i}] of model {}", model.name()), "not a finite number"));
    }
    if ws.body_poses.len() != model.n_bodies() {
        ws.body_poses.resize(model.n_bodies(), Isometry3::identity());
    }
    for (i, joint) in model.joints().iter().enumerate() {
        let qi = &q[joint.q_index..joint.q_index + joint.kind.nq()];
        let motion = match &joint.kind {
            JointKind::Revolute { axis } => {
                Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(axis, qi[0]))
            }
            JointKind::Prismatic { axis } => {
                Isometry3::from_parts(Translation3::from(axis.into_inner() * qi[0]), UnitQuaternion::identity())
            }
            JointKind::Fixed => Isometry3::identity(),
            JointKind::FreeFlyer => free_flyer_pose(qi, &joint.name)?,
            JointKind::Function(f) => f.pose(q),
        };
        let parent_pose = match joint.parent {
            Some(p) => ws.body_poses[p],
            None => Isometry3::identity(),
        };
        ws.body_poses[i] = parent_pose * joint.placement * motion;
    }
    ws.q_cache.clear();
    ws.q_cache.extend_from_slice(q);
    ws.fk_done = true;
    Ok(())
}

/// `world_from_frame` of a frame, after [`forward_kinematics`].
pub fn frame_pose(model: &Model, ws: &Workspace, frame: FrameId) -> Result<Isometry3<f64>> {
    check_fk(model, ws)?;
    let f = model.frames().get(frame).ok_or_else(|| no_frame(model, frame))?;
    Ok(ws.body_poses[f.body] * f.placement)
}

fn check_fk(model: &Model, ws: &Workspace) -> Result<()> {
    if !ws.fk_done || ws.body_poses.len() != model.n_bodies() {
        return Err(Error::Model {
            model: model.name().to_string(),
            message: "forward_kinematics must succeed on this workspace before poses or Jacobians are read".into(),
        });
    }
    Ok(())
}

fn no_frame(model: &Model, frame: FrameId) -> Error {
    Error::Model {
        model: model.name().to_string(),
        message: format!("frame index {frame} out of range (the model has {} frames)", model.frames().len()),
    }
}

/// The 6 × nv geometric Jacobian of a frame (linear rows 0–2 for the frame origin, angular rows 3–5), written into
/// `out`, which must be 6 × nv. Columns of joints that do not move the frame are zero. Call
/// [`forward_kinematics`] first.
pub fn frame_jacobian(
    model: &Model,
    ws: &Workspace,
    frame: FrameId,
    reference: ReferenceFrame,
    out: &mut DMatrix<f64>,
) -> Result<()> {
    let pose = frame_pose(model, ws, frame)?;
    let body = model.frames()[frame].body;
    jacobian_at(model, ws, body, &pose, reference, out)
}

/// The 6 × nv Jacobian of a point fixed on `body` (given in body coordinates, m): rows 0–2 the point's velocity,
/// rows 3–5 the body's angular velocity. With [`ReferenceFrame::Local`] both are expressed in the body's axes.
pub fn point_jacobian(
    model: &Model,
    ws: &Workspace,
    body: BodyId,
    point_in_body: &Vector3<f64>,
    reference: ReferenceFrame,
    out: &mut DMatrix<f64>,
) -> Result<()> {
    check_fk(model, ws)?;
    if body >= model.n_bodies() {
        return Err(Error::Model {
            model: model.name().to_string(),
            message: format!("body index {body} out of range (the model has {} bodies)", model.n_bodies()),
        });
    }
    let body_pose = ws.body_poses[body];
    let pose = Isometry3::from_parts(
        Translation3::from((body_pose * Point3::from(*point_in_body)).coords),
        body_pose.rotation,
    );
    jacobian_at(model, ws, body, &pose, reference, out)
}

fn jacobian_at(
    model: &Model,
    ws: &Workspace,
    body: BodyId,
    pose: &Isometry3<f64>,
    reference: ReferenceFrame,
    out: &mut DMatrix<f64>,
) -> Result<()> {
    if out.nrows() != 6 || out.ncols() != model.nv() {
        return Err(Error::shape(
            "Jacobian output matrix",
            format!("6 x {}", model.nv()),
            format!("{} x {}", out.nrows(), out.ncols()),
        ));
    }
    out.fill(0.0);
    let p = pose.translation.vector;
    for b in model.ancestors(body) {
        let joint = &model.joints()[b];
        let joint_pose = &ws.body_poses[b];
        let origin = joint_pose.translation.vector;
        let c = joint.v_index;
        match &joint.kind {
            JointKind::Function(f) => {
                // The subspace is in the joint's parent frame F; F's orientation in the world.
                let parent = joint.parent.map_or(Isometry3::identity(), |p| ws.body_poses[p]);
                let rf = (parent * joint.placement).rotation;
                for (col, w, v) in f.subspace(ws.q_cache.as_slice()) {
                    let w = rf * w;
                    let lin = rf * v + w.cross(&(p - origin));
                    for k in 0..3 {
                        out[(k, col)] += lin[k];
                        out[(3 + k, col)] += w[k];
                    }
                }
            }
            JointKind::Revolute { axis } => {
                let a = joint_pose.rotation * axis.into_inner();
                let lin = a.cross(&(p - origin));
                out.fixed_view_mut::<3, 1>(0, c).copy_from(&lin);
                out.fixed_view_mut::<3, 1>(3, c).copy_from(&a);
            }
            JointKind::Prismatic { axis } => {
                let a = joint_pose.rotation * axis.into_inner();
                out.fixed_view_mut::<3, 1>(0, c).copy_from(&a);
            }
            JointKind::Fixed => {}
            JointKind::FreeFlyer => {
                let r = p - origin;
                for k in 0..3 {
                    let mut e = Vector3::zeros();
                    e[k] = 1.0;
                    out[(k, c + k)] = 1.0;
                    out.fixed_view_mut::<3, 1>(0, c + 3 + k).copy_from(&e.cross(&r));
                    out[(3 + k, c + 3 + k)] = 1.0;
                }
            }
        }
    }
    if reference == ReferenceFrame::Local {
        let rt = pose.rotation.inverse().to_rotation_matrix();
        let rt = rt.matrix();
        for c in 0..out.ncols() {
            let lin = rt * out.fixed_view::<3, 1>(0, c);
            let ang = rt * out.fixed_view::<3, 1>(3, c);
            out.fixed_view_mut::<3, 1>(0, c).copy_from(&lin);
            out.fixed_view_mut::<3, 1>(3, c).copy_from(&ang);
        }
    }
    Ok(())
}

/// Integrates a constant velocity `v` (length nv) over `dt` seconds from `q` (length nq), writing `q_out`.
///
/// 1-DOF joints add `v·dt`; a free-flyer adds `ṗ·dt` to its position and left-multiplies its orientation by
/// `exp(ω·dt)` (ω in world axes), so that finite differences of [`forward_kinematics`] along `v` match the
/// Jacobians' columns.
pub fn integrate(model: &Model, q: &[f64], v: &[f64], dt: f64, q_out: &mut [f64]) -> Result<()> {
    if q.len() != model.nq() || q_out.len() != model.nq() {
        return Err(Error::shape("configuration q (input and output)", model.nq(), q.len().max(q_out.len())));
    }
    if v.len() != model.nv() {
        return Err(Error::shape("velocity v", model.nv(), v.len()));
    }
    for joint in model.joints() {
        let (iq, iv) = (joint.q_index, joint.v_index);
        match joint.kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => q_out[iq] = q[iq] + v[iv] * dt,
            JointKind::Function(ref f) => {
                for k in 0..f.coordinates.len() {
                    q_out[iq + k] = q[iq + k] + v[iv + k] * dt;
                }
            }
            JointKind::Fixed => {}
            JointKind::FreeFlyer => {
                for k in 0..3 {
                    q_out[iq + k] = q[iq + k] + v[iv + k] * dt;
                }
                let rot = UnitQuaternion::from_quaternion(Quaternion::new(q[iq + 3], q[iq + 4], q[iq + 5], q[iq + 6]));
                let omega = Vector3::new(v[iv + 3], v[iv + 4], v[iv + 5]) * dt;
                let next = UnitQuaternion::from_scaled_axis(omega) * rot;
                q_out[iq + 3] = next.w;
                q_out[iq + 4] = next.i;
                q_out[iq + 5] = next.j;
                q_out[iq + 6] = next.k;
            }
        }
    }
    Ok(())
}
