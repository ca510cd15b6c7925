//! Generalized forces the OpenSim way: every coordinate's inverse-dynamics generalized force, and the residual
//! generalized forces of the floating base's coordinates (what OpenSim's InverseDynamicsTool reports for
//! `pelvis_tx … pelvis_rotation`), judged against Hicks et al. (2015).
//!
//! ## Definitions
//! - Generalized forces `τ = Σ_b J_bᵀ w_b`: each body's Newton–Euler wrench `w_b = (m (a_c − g), I_c ω̇ + ω × I_c ω)`
//!   at its centre of mass (world axes), mapped through the body's centre-of-mass Jacobian (rows: point velocity,
//!   angular velocity). Coupled coordinates are not in `q`, so an independent coordinate's force includes its
//!   coupled bodies' share (OpenSim, which ignores constraints, reports it split: `τ_c + Σ_d (∂q_d/∂q_c) τ_d`).
//!   This is written from the Jacobians, independently of the Newton–Euler recursion ([`super::rnea`]).
//! - Root residuals: for each root coordinate `k`, `ŝ_kᵀ (W_required − W_applied)`, `ŝ_k` the root joint's twist
//!   per unit rate of `k` (at the world origin, world axes), `W` total wrenches about the world origin: the force
//!   (N, translational coordinates) or moment (N·m, rotational) the model would need from nowhere to move as
//!   measured.

use super::regressor::{DynamicsWorkspace, body_motion};
use crate::model::{Model, ReferenceFrame, forward_kinematics, point_jacobian};
use crate::{Error, Result};
use nalgebra::{DMatrix, Vector3};

/// Every entry of `v`'s generalized force (N or N·m) for the motion (q, v, a) under `gravity`, from the model's
/// own inertias, with no external load. See the module docs.
pub fn generalized_forces(model: &Model, q: &[f64], v: &[f64], a: &[f64], gravity: &Vector3<f64>) -> Result<Vec<f64>> {
    let mut ws = DynamicsWorkspace::new(model);
    body_motion(model, &mut ws, q, v, a)?;
    let mut tau = vec![0.0; model.nv()];
    let mut jac = DMatrix::zeros(6, model.nv());
    for (b, body) in model.bodies().iter().enumerate() {
        let Some(inertia) = body.inertia else { continue };
        if inertia.mass == 0.0 && inertia.inertia_com.abs().max() == 0.0 {
            continue;
        }
        let pose = ws.kinematics.body_poses[b];
        let r = pose.rotation.to_rotation_matrix();
        let c = pose.rotation * inertia.com;
        let (w, dw) = (ws.omega[b], ws.domega[b]);
        let acc_c = ws.acceleration[b] + dw.cross(&c) + w.cross(&w.cross(&c));
        let i_world = r.matrix() * inertia.inertia_com * r.matrix().transpose();
        let f = (acc_c - gravity) * inertia.mass;
        let n = i_world * dw + w.cross(&(i_world * w));
        point_jacobian(model, &ws.kinematics, b, &inertia.com, ReferenceFrame::World, &mut jac)?;
        for (k, t) in tau.iter_mut().enumerate() {
            let col = jac.column(k);
            *t += col[0] * f.x + col[1] * f.y + col[2] * f.z + col[3] * n.x + col[4] * n.y + col[5] * n.z;
        }
    }
    Ok(tau)
}

/// The floating base's six coordinates' generalized forces for a total wrench `wrench` (world axes, moments about
/// the world origin, `(fx, fy, fz, mx, my, mz)`) at configuration `q`: `ŝ_kᵀ W`, in `v` order of the root joint.
///
/// # Errors
/// A model without a floating base ([`Model::floating_base_dofs`]); those of forward kinematics.
pub fn root_generalized_forces(model: &Model, q: &[f64], wrench: &[f64; 6]) -> Result<[f64; 6]> {
    let dofs = model.floating_base_dofs().ok_or_else(|| Error::Model {
        model: model.name().to_string(),
        message: "no floating base (a root joint of six coordinates): root residuals are not defined".into(),
    })?;
    let root = model.roots().next().expect("a floating base is a root");
    let mut ws = crate::model::Workspace::new(model);
    forward_kinematics(model, &mut ws, q)?;
    // The root body's point at the world origin.
    let origin_in_body = ws.body_poses[root].inverse_transform_point(&nalgebra::Point3::origin()).coords;
    let mut jac = DMatrix::zeros(6, model.nv());
    point_jacobian(model, &ws, root, &origin_in_body, ReferenceFrame::World, &mut jac)?;
    let mut out = [0.0; 6];
    for (k, o) in out.iter_mut().enumerate() {
        let col = jac.column(dofs.start + k);
        *o = (0..3).map(|i| col[i] * wrench[i] + col[3 + i] * wrench[3 + i]).sum();
    }
    Ok(out)
}
