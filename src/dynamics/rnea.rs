//! Recursive Newton–Euler in spatial (Plücker) coordinates, written independently of the regressor: it is the
//! oracle that `YB1 · Φ` is tested against, and it computes the total external wrench from a model's own
//! inertias.
//!
//! Body quantities are 6-vectors in body coordinates, angular part first: motion `(ω, v_o)`, force `(n_o, f)`.
//! Gravity enters as a fictitious upward acceleration of the world (Featherstone).

use crate::model::{JointKind, Model, Workspace, forward_kinematics};
use crate::{Error, Result};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

fn ang(v: &Vector6<f64>) -> Vector3<f64> {
    v.fixed_rows::<3>(0).into_owned()
}
fn lin(v: &Vector6<f64>) -> Vector3<f64> {
    v.fixed_rows::<3>(3).into_owned()
}
fn join(a: Vector3<f64>, b: Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// Spatial motion cross product `v × m`.
fn cross_motion(v: &Vector6<f64>, m: &Vector6<f64>) -> Vector6<f64> {
    let (w, vo) = (ang(v), lin(v));
    join(w.cross(&ang(m)), w.cross(&lin(m)) + vo.cross(&ang(m)))
}
/// Spatial force cross product `v ×* f`.
fn cross_force(v: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let (w, vo) = (ang(v), lin(v));
    join(w.cross(&ang(f)) + vo.cross(&lin(f)), w.cross(&lin(f)))
}

/// The spatial inertia about the body origin from mass, centre of mass and inertia about the centre of mass.
fn spatial_inertia(mass: f64, com: &Vector3<f64>, inertia_com: &Matrix3<f64>) -> Matrix6<f64> {
    let cx = skew(com);
    let mut i = Matrix6::zeros();
    i.fixed_view_mut::<3, 3>(0, 0).copy_from(&(inertia_com + cx * cx.transpose() * mass));
    i.fixed_view_mut::<3, 3>(0, 3).copy_from(&(cx * mass));
    i.fixed_view_mut::<3, 3>(3, 0).copy_from(&(cx.transpose() * mass));
    i.fixed_view_mut::<3, 3>(3, 3).copy_from(&(Matrix3::identity() * mass));
    i
}

/// Transforms a motion vector from the parent's coordinates to the child's, given the child frame's rotation
/// `e` (child axes in parent coordinates) and origin `r` in the parent.
fn motion_to_child(e: &Matrix3<f64>, r: &Vector3<f64>, m: &Vector6<f64>) -> Vector6<f64> {
    let w = ang(m);
    join(e.transpose() * w, e.transpose() * (lin(m) + w.cross(r)))
}
/// Transforms a force vector from the child's coordinates to the parent's.
fn force_to_parent(e: &Matrix3<f64>, r: &Vector3<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let fp = e * lin(f);
    join(e * ang(f) + r.cross(&fp), fp)
}

/// The total external wrench (world axes, moments about the world origin, `(fx, fy, fz, mx, my, mz)`) needed for
/// the motion (q, v, a) under `gravity`, from the model's own inertias. Bodies without inertia are massless.
pub fn external_wrench(model: &Model, q: &[f64], v: &[f64], a: &[f64], gravity: &Vector3<f64>) -> Result<[f64; 6]> {
    if v.len() != model.nv() || a.len() != model.nv() {
        return Err(Error::shape("velocity and acceleration (v, a)", model.nv(), v.len().max(a.len())));
    }
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, q)?;
    let n = model.n_bodies();
    let mut vel = vec![Vector6::zeros(); n];
    let mut acc = vec![Vector6::zeros(); n];
    let mut force = vec![Vector6::zeros(); n];
    // Relative placements parent → child from the absolute poses.
    let relative = |i: usize| -> (Matrix3<f64>, Vector3<f64>) {
        let child = ws.body_poses[i];
        let parent = match model.joints()[i].parent {
            Some(p) => ws.body_poses[p],
            None => nalgebra::Isometry3::identity(),
        };
        let rel = parent.inverse() * child;
        (rel.rotation.to_rotation_matrix().into_inner(), rel.translation.vector)
    };
    let world_accel = join(Vector3::zeros(), -gravity);
    for (i, joint) in model.joints().iter().enumerate() {
        let (e, r) = relative(i);
        let (vp, ap) = match joint.parent {
            Some(p) => (vel[p], acc[p]),
            None => (Vector6::zeros(), world_accel),
        };
        let iv = joint.v_index;
        let (vi, ai) = match &joint.kind {
            JointKind::Revolute { axis } | JointKind::Prismatic { axis } => {
                let s = match joint.kind {
                    JointKind::Revolute { .. } => join(axis.into_inner(), Vector3::zeros()),
                    _ => join(Vector3::zeros(), axis.into_inner()),
                };
                let vi = motion_to_child(&e, &r, &vp) + s * v[iv];
                let ai = motion_to_child(&e, &r, &ap) + s * a[iv] + cross_motion(&vi, &(s * v[iv]));
                (vi, ai)
            }
            JointKind::Fixed => (motion_to_child(&e, &r, &vp), motion_to_child(&e, &r, &ap)),
            JointKind::Function(f) => {
                // The joint's velocity v_J in body coordinates and its body-coordinate rate d/dt(v_J) (the
                // relative spatial acceleration with the parent held still); then Featherstone's
                // a_i = X a_p + d/dt(v_J) + v_i × v_J.
                let rel = f.relative_motion(q, v, a);
                let rpf = joint.placement.rotation.to_rotation_matrix().into_inner();
                let (w, vo) = (rpf * rel.omega, rpf * rel.velocity);
                let (dw, ao) = (rpf * rel.domega, rpf * rel.acceleration);
                let vj = join(e.transpose() * w, e.transpose() * vo);
                let aj = join(e.transpose() * dw, e.transpose() * (ao - w.cross(&vo)));
                let vi = motion_to_child(&e, &r, &vp) + vj;
                let ai = motion_to_child(&e, &r, &ap) + aj + cross_motion(&vi, &vj);
                (vi, ai)
            }
            JointKind::FreeFlyer => {
                // World-axes (ṗ, ω, p̈, ω̇) to body-coordinate spatial velocity and acceleration.
                let rot = e; // parent is the world
                let pdot = Vector3::new(v[iv], v[iv + 1], v[iv + 2]);
                let w = Vector3::new(v[iv + 3], v[iv + 4], v[iv + 5]);
                let pddot = Vector3::new(a[iv], a[iv + 1], a[iv + 2]);
                let dw = Vector3::new(a[iv + 3], a[iv + 4], a[iv + 5]);
                let vi = join(rot.transpose() * w, rot.transpose() * pdot);
                let ai = join(rot.transpose() * dw, rot.transpose() * (pddot - w.cross(&pdot)))
                    + motion_to_child(&e, &r, &world_accel);
                (vi, ai)
            }
        };
        vel[i] = vi;
        acc[i] = ai;
        force[i] = match &model.bodies()[i].inertia {
            Some(inertia) => {
                let si = spatial_inertia(inertia.mass, &inertia.com, &inertia.inertia_com);
                si * ai + cross_force(&vi, &(si * vi))
            }
            None => Vector6::zeros(),
        };
    }
    // Backward pass: accumulate into parents, and at the roots into the world.
    let mut total = Vector6::zeros();
    for i in (0..n).rev() {
        let (e, r) = relative(i);
        let fp = force_to_parent(&e, &r, &force[i]);
        match model.joints()[i].parent {
            Some(p) => force[p] += fp,
            None => total += fp,
        }
    }
    let (n_o, f) = (ang(&total), lin(&total));
    Ok([f.x, f.y, f.z, n_o.x, n_o.y, n_o.z])
}
