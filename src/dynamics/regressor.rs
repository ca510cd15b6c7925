//! The body regressor and the base-link regressor YB1 (Ayusawa, Venture & Nakamura 2014; report eq. 2.18).
//!
//! For one sample (q, v, a), `YB1 · Φ` is the total external wrench that the environment applies to the body
//! (for a human on force plates: the ground reaction), in **world axes with moments about the world origin**,
//! rows `(fx, fy, fz, mx, my, mz)`, Φ the standard parameters in [`ParameterLayout`] order. It is the sum over
//! bodies of each body's Newton–Euler wrench `d/dt(momentum) − m g`, so it holds for any kinematic tree
//! (floating or fixed base) whatever the internal joint torques are.

use super::params::ParameterLayout;
use crate::model::{JointKind, Model, Trajectory, Workspace, forward_kinematics};
use crate::{Error, Result};
use nalgebra::{DMatrix, Matrix3, SMatrix, Vector3};

/// Standard gravity, world z up, m/s².
pub const GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `L(w)` such that `J w = L(w) · (XX, YY, ZZ, YZ, XZ, XY)`.
fn inertia_operator(w: &Vector3<f64>) -> SMatrix<f64, 3, 6> {
    SMatrix::<f64, 3, 6>::from_row_slice(&[
        w.x, 0.0, 0.0, 0.0, w.z, w.y, //
        0.0, w.y, 0.0, w.z, 0.0, w.x, //
        0.0, 0.0, w.z, w.y, w.x, 0.0,
    ])
}

/// The 6 × 10 body regressor in body coordinates: rows (force, moment about the body origin) of the
/// Newton–Euler wrench `[f; n] = Y · φ` of one body, from its angular velocity ω and acceleration ω̇ and the
/// acceleration of its origin minus gravity, `a_o − g`, all in body axes.
///
/// `f = m (a_o − g) + (ω̇× + ω×ω×) (m c)`, `n = J ω̇ + ω × J ω + (m c) × (a_o − g)`.
pub fn body_regressor(
    omega: &Vector3<f64>,
    domega: &Vector3<f64>,
    accel_minus_gravity: &Vector3<f64>,
) -> SMatrix<f64, 6, 10> {
    let mut y = SMatrix::<f64, 6, 10>::zeros();
    let k = skew(domega) + skew(omega) * skew(omega);
    y.fixed_view_mut::<3, 1>(0, 0).copy_from(accel_minus_gravity);
    y.fixed_view_mut::<3, 3>(0, 1).copy_from(&k);
    y.fixed_view_mut::<3, 3>(3, 1).copy_from(&(-skew(accel_minus_gravity)));
    let l = inertia_operator(domega) + skew(omega) * inertia_operator(omega);
    y.fixed_view_mut::<3, 6>(3, 4).copy_from(&l);
    y
}

/// Scratch for the dynamics algorithms: kinematics plus world-frame velocities and accelerations of every body.
#[derive(Clone, Debug)]
pub struct DynamicsWorkspace {
    pub kinematics: Workspace,
    /// Angular velocity of each body, world axes.
    pub omega: Vec<Vector3<f64>>,
    /// Angular acceleration, world axes.
    pub domega: Vec<Vector3<f64>>,
    /// Velocity of each body origin, world axes.
    pub velocity: Vec<Vector3<f64>>,
    /// Classical acceleration of each body origin, world axes.
    pub acceleration: Vec<Vector3<f64>>,
}

impl DynamicsWorkspace {
    pub fn new(model: &Model) -> Self {
        let n = model.n_bodies();
        DynamicsWorkspace {
            kinematics: Workspace::new(model),
            omega: vec![Vector3::zeros(); n],
            domega: vec![Vector3::zeros(); n],
            velocity: vec![Vector3::zeros(); n],
            acceleration: vec![Vector3::zeros(); n],
        }
    }
}

fn check_sample(model: &Model, q: &[f64], v: &[f64], a: &[f64]) -> Result<()> {
    if v.len() != model.nv() || a.len() != model.nv() {
        return Err(Error::shape(
            "velocity and acceleration (v, a)",
            format!("({0}, {0})", model.nv()),
            format!("({}, {})", v.len(), a.len()),
        ));
    }
    if let Some(i) = v.iter().chain(a).position(|x| !x.is_finite()) {
        let (name, idx) = if i < v.len() { ("v", i) } else { ("a", i - v.len()) };
        return Err(Error::invalid(format!("{name}[{idx}]"), "not a finite number"));
    }
    let _ = q;
    Ok(())
}

/// Forward kinematics plus the classical velocity and acceleration recursion, filling every field of `ws`.
pub fn body_motion(model: &Model, ws: &mut DynamicsWorkspace, q: &[f64], v: &[f64], a: &[f64]) -> Result<()> {
    forward_kinematics(model, &mut ws.kinematics, q)?;
    check_sample(model, q, v, a)?;
    for (i, joint) in model.joints().iter().enumerate() {
        let pose = ws.kinematics.body_poses[i];
        let o = pose.translation.vector;
        let (w_p, dw_p, v_p, a_p, o_p) = match joint.parent {
            Some(p) => (
                ws.omega[p],
                ws.domega[p],
                ws.velocity[p],
                ws.acceleration[p],
                ws.kinematics.body_poses[p].translation.vector,
            ),
            None => (Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), Vector3::zeros(), Vector3::zeros()),
        };
        let r = o - o_p;
        // The point of the parent coinciding with this origin.
        let mut w = w_p;
        let mut dw = dw_p;
        let mut vel = v_p + w_p.cross(&r);
        let mut acc = a_p + dw_p.cross(&r) + w_p.cross(&w_p.cross(&r));
        let iv = joint.v_index;
        match &joint.kind {
            JointKind::Revolute { axis } => {
                let s = pose.rotation * axis.into_inner();
                w += s * v[iv];
                dw += s * a[iv] + w_p.cross(&s) * v[iv];
            }
            JointKind::Prismatic { axis } => {
                let s = pose.rotation * axis.into_inner();
                vel += s * v[iv];
                acc += w_p.cross(&s) * (2.0 * v[iv]) + s * a[iv];
            }
            JointKind::Fixed => {}
            JointKind::Function(f) => {
                // Relative motion in the joint's parent frame F, turned into the world and composed with the
                // parent's (the Coriolis term 2 ω_p × v_rel and the parent's ω_p × ω_rel).
                let parent_pose = joint.parent.map_or(nalgebra::Isometry3::identity(), |p| ws.kinematics.body_poses[p]);
                let rf = (parent_pose * joint.placement).rotation;
                let rel = f.relative_motion(q, v, a);
                let (w_rel, v_rel) = (rf * rel.omega, rf * rel.velocity);
                w += w_rel;
                dw += rf * rel.domega + w_p.cross(&w_rel);
                vel += v_rel;
                acc += rf * rel.acceleration + w_p.cross(&v_rel) * 2.0;
            }
            JointKind::FreeFlyer => {
                vel = Vector3::new(v[iv], v[iv + 1], v[iv + 2]);
                w = Vector3::new(v[iv + 3], v[iv + 4], v[iv + 5]);
                acc = Vector3::new(a[iv], a[iv + 1], a[iv + 2]);
                dw = Vector3::new(a[iv + 3], a[iv + 4], a[iv + 5]);
            }
        }
        ws.omega[i] = w;
        ws.domega[i] = dw;
        ws.velocity[i] = vel;
        ws.acceleration[i] = acc;
    }
    Ok(())
}

/// YB1 for one sample, written into `out` (6 × layout.len(); every entry is overwritten).
/// See the module docs for rows, frames and signs.
#[allow(clippy::too_many_arguments)]
pub fn base_regressor(
    model: &Model,
    layout: &ParameterLayout,
    ws: &mut DynamicsWorkspace,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    gravity: &Vector3<f64>,
    out: &mut nalgebra::DMatrixViewMut<f64>,
) -> Result<()> {
    if out.nrows() != 6 || out.ncols() != layout.len() {
        return Err(Error::shape(
            "YB1 output block",
            format!("6 x {}", layout.len()),
            format!("{} x {}", out.nrows(), out.ncols()),
        ));
    }
    base_regressor_into(model, layout, ws, q, v, a, gravity, out)
}

#[allow(clippy::too_many_arguments)]
fn base_regressor_into(
    model: &Model,
    layout: &ParameterLayout,
    ws: &mut DynamicsWorkspace,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    gravity: &Vector3<f64>,
    out: &mut nalgebra::DMatrixViewMut<f64>,
) -> Result<()> {
    body_motion(model, ws, q, v, a)?;
    for (k, &b) in layout.bodies.iter().enumerate() {
        let pose = &ws.kinematics.body_poses[b];
        let r = pose.rotation.to_rotation_matrix();
        let rt = r.transpose();
        let yb = body_regressor(&(rt * ws.omega[b]), &(rt * ws.domega[b]), &(rt * (ws.acceleration[b] - gravity)));
        let top = r.matrix() * yb.fixed_rows::<3>(0);
        let bottom = r.matrix() * yb.fixed_rows::<3>(3) + skew(&pose.translation.vector) * top;
        out.view_mut((0, 10 * k), (3, 10)).copy_from(&top);
        out.view_mut((3, 10 * k), (3, 10)).copy_from(&bottom);
    }
    Ok(())
}

/// YB1 stacked over a trajectory: 6·N × layout.len(), sample i in rows 6i..6i+6. Runs on `threads` threads
/// (1 for sequential), one workspace each; nothing is allocated per sample.
///
/// Threads split the bodies, not the samples: each owns a contiguous slab of columns of the column-major result
/// (so they write disjoint memory without a final copy) and repeats the cheap kinematic recursion.
pub fn stack_base_regressor(
    model: &Model,
    layout: &ParameterLayout,
    trajectory: &Trajectory,
    gravity: &Vector3<f64>,
    threads: usize,
) -> Result<DMatrix<f64>> {
    trajectory.check(model)?;
    let n = trajectory.len();
    let nb = layout.bodies.len();
    let threads = threads.max(1).min(nb);
    let mut out = DMatrix::zeros(6 * n, layout.len());
    if n == 0 {
        return Ok(out);
    }
    let per = nb.div_ceil(threads);
    let fill = |bodies: &[usize], slab: &mut [f64]| -> Result<()> {
        let mut ws = DynamicsWorkspace::new(model);
        let sub = ParameterLayout { bodies: bodies.to_vec(), body_names: Vec::new() };
        let mut view = nalgebra::DMatrixViewMut::from_slice(slab, 6 * n, 10 * bodies.len());
        for i in 0..n {
            let (q, v, a) = trajectory.sample(i);
            let mut rows = view.rows_mut(6 * i, 6);
            base_regressor_into(model, &sub, &mut ws, q, v, a, gravity, &mut rows)
                .map_err(|e| sample_error(e, i, trajectory.time[i]))?;
        }
        Ok(())
    };
    let slabs: Vec<(&[usize], &mut [f64])> =
        layout.bodies.chunks(per).zip(out.as_mut_slice().chunks_mut(6 * n * 10 * per)).collect();
    if slabs.len() == 1 {
        let (bodies, slab) = slabs.into_iter().next().expect("one slab");
        fill(bodies, slab)?;
        return Ok(out);
    }
    let results: Vec<Result<()>> = std::thread::scope(|s| {
        let handles: Vec<_> = slabs
            .into_iter()
            .map(|(bodies, slab)| {
                let fill = &fill;
                s.spawn(move || fill(bodies, slab))
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("regressor thread panicked")).collect()
    });
    results.into_iter().collect::<Result<Vec<()>>>()?;
    Ok(out)
}

pub(crate) fn sample_error(e: Error, i: usize, t: f64) -> Error {
    match e {
        Error::InvalidInput { what, message } => {
            Error::InvalidInput { what: format!("sample {i} (t = {t} s): {what}"), message }
        }
        other => other,
    }
}

/// Number of threads to use by default: the available parallelism.
pub fn default_threads() -> usize {
    crate::compute::available_threads()
}
