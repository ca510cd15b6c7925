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
    let mut ws = crate::model::Workspace::new(model);
    let mut jac = DMatrix::zeros(6, model.nv());
    forward_kinematics(model, &mut ws, q)?;
    Ok(apply_twists(&root_twists(model, &ws, dofs.start, &mut jac)?, wrench))
}

/// The root joint's six twists (world axes, velocity of the point at the world origin then angular velocity), per
/// unit rate of each root coordinate, after forward kinematics in `ws`; `jac` is 6 × nv scratch.
fn root_twists(
    model: &Model,
    ws: &crate::model::Workspace,
    first: usize,
    jac: &mut DMatrix<f64>,
) -> Result<[[f64; 6]; 6]> {
    let root = model.roots().next().expect("a floating base is a root");
    // The root body's point at the world origin.
    let origin_in_body = ws.body_poses[root].inverse_transform_point(&nalgebra::Point3::origin()).coords;
    point_jacobian(model, ws, root, &origin_in_body, ReferenceFrame::World, jac)?;
    Ok(std::array::from_fn(|k| std::array::from_fn(|i| jac[(i, first + k)])))
}

/// `ŝ_kᵀ W` for each of the six twists.
fn apply_twists(twists: &[[f64; 6]; 6], wrench: &[f64; 6]) -> [f64; 6] {
    twists.map(|s| (0..6).map(|i| s[i] * wrench[i]).sum())
}

/// Hicks et al. (2015)'s thresholds for one trial: residual forces below 5 % of the peak external force, residual
/// moments below 1 % of the centre-of-mass height times that force (applied here to each root coordinate's peak).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HicksThresholds {
    /// Peak magnitude of the measured ground-reaction force, N.
    pub peak_force: f64,
    /// Mean height of the whole-body centre of mass above the ground (world z = 0), m, from the model's inertials.
    pub com_height: f64,
    /// 0.05 · peak force, N.
    pub force: f64,
    /// 0.01 · com height · peak force, N·m.
    pub moment: f64,
}

/// One body's root residuals over a trial: per root coordinate, RMS and peak |·| (N or N·m).
#[derive(Clone, Debug, PartialEq)]
pub struct RootResiduals {
    pub rms: [f64; 6],
    pub max: [f64; 6],
}

/// A trial's root residuals for the identified body and the baseline (the prior, the lab's model), on the same
/// processed samples, beside the thresholds.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialResiduals {
    pub name: String,
    /// The root coordinates, `v` order.
    pub coordinates: Vec<String>,
    /// Per root coordinate: true for a rotation (a moment, N·m), false for a translation (a force, N).
    pub rotational: [bool; 6],
    pub thresholds: HicksThresholds,
    pub identified: RootResiduals,
    pub baseline: Option<RootResiduals>,
}

impl TrialResiduals {
    /// Whether a body's peaks pass the thresholds, per root coordinate.
    pub fn passes(&self, r: &RootResiduals) -> [bool; 6] {
        std::array::from_fn(|k| {
            r.max[k] <= if self.rotational[k] { self.thresholds.moment } else { self.thresholds.force }
        })
    }
}

/// The root coordinates' units: rotational or translational.
fn root_rotational(model: &Model) -> Result<[bool; 6]> {
    use crate::model::{CoordinateUnit, JointKind};
    let root =
        model.roots().next().ok_or_else(|| Error::Model { model: model.name().into(), message: "no root".into() })?;
    Ok(match &model.joints()[root].kind {
        JointKind::FreeFlyer => [false, false, false, true, true, true],
        JointKind::Function(f) if f.coordinates.len() == 6 => {
            std::array::from_fn(|k| f.coordinates[k].unit == CoordinateUnit::Rotational)
        }
        _ => {
            return Err(Error::Model {
                model: model.name().into(),
                message: "no floating base (a root joint of six coordinates): root residuals are not defined".into(),
            });
        }
    })
}

/// Root residuals of a predicted trial ([`super::prediction::predict_unseen`]): per sample
/// `ŝᵀ (W_predicted − W_measured)` for the identified body and the baseline, with Hicks' thresholds from the
/// measured force and the model's centre of mass.
///
/// # Errors
/// No floating base; those of the kinematics.
pub fn trial_residuals(model: &Model, p: &super::prediction::UnseenPrediction) -> Result<TrialResiduals> {
    let rotational = root_rotational(model)?;
    let dofs = model.floating_base_dofs().expect("checked by root_rotational");
    let nq = model.nq();
    let n = p.samples();
    // One kinematic pass per sample: the root's twists (for both bodies' residuals) and the centre of mass.
    let mut ws = crate::model::Workspace::new(model);
    let mut jac = DMatrix::zeros(6, model.nv());
    let mut twists = Vec::with_capacity(n);
    let mut height = 0.0;
    let total = model.total_mass();
    for i in 0..n {
        forward_kinematics(model, &mut ws, &p.configurations[i * nq..(i + 1) * nq])?;
        twists.push(root_twists(model, &ws, dofs.start, &mut jac)?);
        let mut mz = 0.0;
        for (b, body) in model.bodies().iter().enumerate() {
            if let Some(inertia) = body.inertia {
                mz += inertia.mass * (ws.body_poses[b] * nalgebra::Point3::from(inertia.com)).z;
            }
        }
        height += mz / total.max(f64::MIN_POSITIVE);
    }
    let com_height = height / n.max(1) as f64;
    let series = |pred: &[[f64; 6]]| -> RootResiduals {
        let (mut sq, mut max) = ([0.0; 6], [0.0f64; 6]);
        for i in 0..n {
            let w: [f64; 6] = std::array::from_fn(|c| pred[i][c] - p.measured[i][c]);
            let r = apply_twists(&twists[i], &w);
            for k in 0..6 {
                sq[k] += r[k] * r[k];
                max[k] = max[k].max(r[k].abs());
            }
        }
        RootResiduals { rms: sq.map(|s| (s / n.max(1) as f64).sqrt()), max }
    };
    let peak_force = p.measured.iter().map(|w| Vector3::new(w[0], w[1], w[2]).norm()).fold(0.0, f64::max);
    let v_names = model.v_names();
    Ok(TrialResiduals {
        name: p.name.clone(),
        coordinates: v_names[dofs].to_vec(),
        rotational,
        thresholds: HicksThresholds {
            peak_force,
            com_height,
            force: 0.05 * peak_force,
            moment: 0.01 * com_height * peak_force,
        },
        identified: series(&p.identified),
        baseline: p.baseline.as_deref().map(series),
    })
}

/// The subject's mass from a quiet-standing plate recording (ground-on-body wrench, world axes): the mean force
/// along −g over |g|, kg, with its standard deviation. Assumptions: the subject stands still on the plates alone
/// (no other support), sway is the only motion; the σ is the standard error of the mean with one independent
/// value per 0.5 s of recording (postural sway's correlation time) combined with 0.2 % of the mass for the
/// plates' calibration.
///
/// # Errors
/// Fewer than 2 samples; a mean force that is not upward; a recording that is not quiet (the force along −g
/// varies by more than 5 % of its mean, RMS).
pub fn weigh_static(wrench: &crate::io::csv::WrenchSeries, gravity: &Vector3<f64>) -> Result<(f64, f64)> {
    let n = wrench.values.len();
    if n < 2 || gravity.norm() == 0.0 {
        return Err(Error::invalid("static trial", format!("{n} samples: too few to weigh the subject")));
    }
    let up = -gravity.normalize();
    let f: Vec<f64> = wrench.values.iter().map(|w| Vector3::new(w[0], w[1], w[2]).dot(&up)).collect();
    let mean = f.iter().sum::<f64>() / n as f64;
    if !(mean > 0.0) {
        return Err(Error::invalid(
            "static trial",
            format!("the mean vertical force is {mean:.1} N: nobody stands on the plates"),
        ));
    }
    let sd = (f.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    if sd > 0.05 * mean {
        return Err(Error::invalid(
            "static trial",
            format!("the vertical force varies by {:.1} % RMS of its mean: not quiet standing", 100.0 * sd / mean),
        ));
    }
    let duration = wrench.time[n - 1] - wrench.time[0];
    let independent = (duration / 0.5).floor().clamp(1.0, n as f64);
    let g = gravity.norm();
    let mass = mean / g;
    let se = sd / g / independent.sqrt();
    Ok((mass, (se * se + (0.002 * mass).powi(2)).sqrt()))
}
