//! Scoring identified parameters against a known truth, in the metrics a biomechanics lab cares about, always
//! beside the same metrics for a baseline (the subject-scaled tables): segment masses, centres of mass and
//! inertias, the share of truths within ±2σ, and the wrench that the parameters predict for unseen motions
//! against that motion's noise-free wrench.

use crate::dynamics::{ParameterLayout, StandardParams};
use crate::model::{Model, Trajectory};
use crate::{Error, Result};
use nalgebra::Vector3;

/// Per-segment errors of one parameter set against the truth.
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentErrors {
    /// Mean and largest absolute segment-mass error, kg.
    pub mass_mean_kg: f64,
    pub mass_max_kg: f64,
    /// The same as a percentage of the true body mass.
    pub mass_mean_percent_body: f64,
    pub mass_max_percent_body: f64,
    /// Mean and largest distance between the centres of mass, mm.
    pub com_mean_mm: f64,
    pub com_max_mm: f64,
    /// Mean over segments of ‖I − I_true‖_F / ‖I_true‖_F (inertia about the centre of mass), percent.
    pub inertia_mean_percent: f64,
    /// (total mass − true total mass) / true total mass, percent.
    pub total_mass_error_percent: f64,
    /// Each body's errors, layout order.
    pub per_body: Vec<BodyError>,
}

/// One body's errors against the truth.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyError {
    pub body: String,
    /// Estimated − true mass, kg.
    pub mass_kg: f64,
    /// Distance between the centres of mass, mm.
    pub com_mm: f64,
    /// ‖I − I_true‖_F / ‖I_true‖_F (inertia about the centre of mass), percent.
    pub inertia_percent: f64,
}

fn body(phi: &[f64], b: usize) -> Result<crate::model::Inertia> {
    StandardParams(phi[10 * b..10 * b + 10].try_into().expect("10 parameters")).to_inertia()
}

/// [`SegmentErrors`] of `phi` against `truth` (standard parameters in `layout` order).
pub fn segment_errors(layout: &ParameterLayout, phi: &[f64], truth: &[f64]) -> Result<SegmentErrors> {
    if phi.len() != layout.len() || truth.len() != layout.len() {
        return Err(Error::shape("standard parameters to score", layout.len(), phi.len().min(truth.len())));
    }
    let nb = layout.bodies.len();
    let total_true: f64 = (0..nb).map(|b| truth[10 * b]).sum();
    let total: f64 = (0..nb).map(|b| phi[10 * b]).sum();
    let (mut mm, mut mx, mut cm, mut cx, mut im) = (0.0, 0.0f64, 0.0, 0.0f64, 0.0);
    let mut per_body = Vec::with_capacity(nb);
    for b in 0..nb {
        let (e, t) = (body(phi, b)?, body(truth, b)?);
        let dm = (e.mass - t.mass).abs();
        mm += dm;
        mx = mx.max(dm);
        let dc = 1e3 * (e.com - t.com).norm();
        cm += dc;
        cx = cx.max(dc);
        let di = 100.0 * (e.inertia_com - t.inertia_com).norm() / t.inertia_com.norm();
        im += di;
        per_body.push(BodyError {
            body: layout.body_names[b].clone(),
            mass_kg: e.mass - t.mass,
            com_mm: dc,
            inertia_percent: di,
        });
    }
    let n = nb as f64;
    Ok(SegmentErrors {
        mass_mean_kg: mm / n,
        mass_max_kg: mx,
        mass_mean_percent_body: 100.0 * mm / n / total_true,
        mass_max_percent_body: 100.0 * mx / total_true,
        com_mean_mm: cm / n,
        com_max_mm: cx,
        inertia_mean_percent: im / n,
        total_mass_error_percent: 100.0 * (total - total_true) / total_true,
        per_body,
    })
}

/// The ten segment quantities (mass, CoM x y z, inertia about the CoM XX YY ZZ YZ XZ XY) of body `b`.
pub fn segment_quantities(phi: &[f64], b: usize) -> Result<[f64; 10]> {
    let i = body(phi, b)?;
    let c = i.inertia_com;
    Ok([i.mass, i.com.x, i.com.y, i.com.z, c[(0, 0)], c[(1, 1)], c[(2, 2)], c[(1, 2)], c[(0, 2)], c[(0, 1)]])
}

/// Share of segment quantities whose truth lies within ±2σ of the estimate: `estimates[b]` and `sds[b]` are the
/// ten quantities of [`segment_quantities`] and their σ.
pub fn coverage(estimates: &[[f64; 10]], sds: &[[f64; 10]], truth: &[f64]) -> Result<f64> {
    let mut inside = 0usize;
    let mut count = 0usize;
    for (b, (e, s)) in estimates.iter().zip(sds).enumerate() {
        let t = segment_quantities(truth, b)?;
        for q in 0..10 {
            count += 1;
            if (e[q] - t[q]).abs() <= 2.0 * s[q] {
                inside += 1;
            }
        }
    }
    Ok(inside as f64 / count.max(1) as f64)
}

/// Per-channel normalised RMS of the wrench `phi` predicts for `trajectories` against the noise-free wrench of
/// the truth on the same kinematics: `RMS(Y Φ − Y Φ_true) / std(Y Φ_true)` over all samples of all trajectories.
pub fn unseen_wrench_nrms(
    model: &Model,
    phi: &[f64],
    truth: &[f64],
    trajectories: &[Trajectory],
    gravity: &Vector3<f64>,
) -> Result<[f64; 6]> {
    let (rms, sd) = unseen_wrench_error(model, phi, truth, trajectories, gravity)?;
    Ok(std::array::from_fn(|c| rms[c] / sd[c]))
}

/// Per-channel RMS of `Y Φ − Y Φ_true` over all samples of `trajectories` (N, N·m): the parameters' own error on
/// the true kinematics, which a prediction of measured data estimates (`dynid::dynamics::prediction`).
pub fn unseen_wrench_rms(
    model: &Model,
    phi: &[f64],
    truth: &[f64],
    trajectories: &[Trajectory],
    gravity: &Vector3<f64>,
) -> Result<[f64; 6]> {
    Ok(unseen_wrench_error(model, phi, truth, trajectories, gravity)?.0)
}

/// [`unseen_wrench_rms`] with each trajectory's mean error removed per channel: the parameters' error apart from
/// its constant part per trial (what an unseen trial's unknown plate offset cannot be told from).
pub fn unseen_wrench_rms_offset_free(
    model: &Model,
    phi: &[f64],
    truth: &[f64],
    trajectories: &[Trajectory],
    gravity: &Vector3<f64>,
) -> Result<[f64; 6]> {
    let mut err = [0.0; 6];
    let mut n = 0usize;
    for t in trajectories {
        let (p, f) = both_predictions(model, phi, truth, t, gravity)?;
        let m = p.len().max(1) as f64;
        let mean: [f64; 6] = std::array::from_fn(|c| p.iter().zip(&f).map(|(a, b)| a[c] - b[c]).sum::<f64>() / m);
        for (a, b) in p.iter().zip(&f) {
            for c in 0..6 {
                err[c] += (a[c] - b[c] - mean[c]).powi(2);
            }
            n += 1;
        }
    }
    Ok(std::array::from_fn(|c| (err[c] / n.max(1) as f64).sqrt()))
}

/// Per sample, the six wrench channels.
type WrenchRows = Vec<[f64; 6]>;

/// The wrench `phi` and `truth` predict on one trajectory.
fn both_predictions(
    model: &Model,
    phi: &[f64],
    truth: &[f64],
    t: &Trajectory,
    gravity: &Vector3<f64>,
) -> Result<(WrenchRows, WrenchRows)> {
    let threads = crate::dynamics::regressor::default_threads();
    let p = crate::dynamics::session::predict_standard(model, t, phi, gravity, threads)?;
    let f = crate::dynamics::session::predict_standard(model, t, truth, gravity, threads)?;
    Ok((p.values, f.values))
}

/// (RMS of the error, standard deviation of the truth's wrench) per channel.
fn unseen_wrench_error(
    model: &Model,
    phi: &[f64],
    truth: &[f64],
    trajectories: &[Trajectory],
    gravity: &Vector3<f64>,
) -> Result<([f64; 6], [f64; 6])> {
    let mut err = [0.0; 6];
    let mut sum = [0.0; 6];
    let mut sum_sq = [0.0; 6];
    let mut n = 0usize;
    for t in trajectories {
        let (p, f) = both_predictions(model, phi, truth, t, gravity)?;
        for (a, b) in p.iter().zip(&f) {
            for c in 0..6 {
                err[c] += (a[c] - b[c]).powi(2);
                sum[c] += b[c];
                sum_sq[c] += b[c] * b[c];
            }
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    Ok((
        std::array::from_fn(|c| (err[c] / n).sqrt()),
        std::array::from_fn(|c| (sum_sq[c] / n - (sum[c] / n).powi(2)).max(0.0).sqrt()),
    ))
}

/// Mean distance (mm) between the whole-body centre of mass of `phi` and of the truth over the samples of
/// `trajectories` (world frame).
pub fn whole_body_com_error_mm(
    model: &Model,
    layout: &ParameterLayout,
    phi: &[f64],
    truth: &[f64],
    trajectories: &[Trajectory],
) -> Result<f64> {
    let mut ws = crate::model::Workspace::new(model);
    let com = |phi: &[f64], ws: &crate::model::Workspace| -> Vector3<f64> {
        let mut m = 0.0;
        let mut s = Vector3::zeros();
        for (k, &b) in layout.bodies.iter().enumerate() {
            let pose = ws.body_poses[b];
            let mass = phi[10 * k];
            let h = Vector3::new(phi[10 * k + 1], phi[10 * k + 2], phi[10 * k + 3]);
            m += mass;
            s += pose.rotation * h + pose.translation.vector * mass;
        }
        s / m
    };
    let mut total = 0.0;
    let mut n = 0usize;
    for t in trajectories {
        for i in 0..t.len() {
            let (q, _, _) = t.sample(i);
            crate::model::forward_kinematics(model, &mut ws, q)?;
            total += 1e3 * (com(phi, &ws) - com(truth, &ws)).norm();
            n += 1;
        }
    }
    Ok(total / n.max(1) as f64)
}

/// Share of base parameters within 10 % of their true value on a scale-normalised error: `|β − β_true| / s_i`,
/// `s_i` the natural unit (m₀, m₀ℓ or m₀ℓ², [`crate::dynamics::prior::body_scales`] of the tables' body) of the
/// standard parameter that base parameter `i` stands for. A relative error of a parameter whose true value is near
/// zero says nothing; this one measures every parameter against what it is made of.
pub fn base_within_10_percent(
    base: &crate::dynamics::BaseParameters,
    phi: &[f64],
    truth: &[f64],
    tables: &[f64],
) -> Result<f64> {
    if phi.len() != truth.len() || tables.len() != truth.len() {
        return Err(Error::shape("standard parameters", truth.len(), phi.len().min(tables.len())));
    }
    let est = base.from_standard(phi);
    let tru = base.from_standard(truth);
    let within = base
        .independent
        .iter()
        .enumerate()
        .filter(|&(i, &col)| {
            let b = col / 10;
            let scale = crate::dynamics::prior::body_scales(&tables[10 * b..10 * b + 10])[col % 10];
            (est[i] - tru[i]).abs() < 0.1 * scale
        })
        .count();
    Ok(100.0 * within as f64 / base.independent.len().max(1) as f64)
}

/// Every score of one parameter set against the truth (the evaluation ladder's row).
#[derive(Clone, Debug, PartialEq)]
pub struct TruthScore {
    pub segments: SegmentErrors,
    /// [`base_within_10_percent`], percent.
    pub base_within_10_percent: f64,
    /// [`whole_body_com_error_mm`] over the unseen motions (`NaN` without them).
    pub whole_body_com_mm: f64,
    /// [`unseen_wrench_nrms`] per channel (`NaN` without unseen motions).
    pub unseen_wrench_nrms: [f64; 6],
    /// [`coverage`] of the segment quantities (`None` without σ).
    pub within_2_sigma: Option<f64>,
}

/// Scores `phi` (with its segment σ, when it has them) against `truth`, beside nothing: call it for the tables too.
#[allow(clippy::too_many_arguments)]
pub fn score_against_truth(
    model: &Model,
    layout: &ParameterLayout,
    base: &crate::dynamics::BaseParameters,
    phi: &[f64],
    sds: Option<&[[f64; 10]]>,
    truth: &[f64],
    tables: &[f64],
    unseen: &[Trajectory],
    gravity: &Vector3<f64>,
) -> Result<TruthScore> {
    let segments = segment_errors(layout, phi, truth)?;
    let within_2_sigma = match sds {
        Some(s) => {
            let est: Vec<[f64; 10]> =
                (0..layout.bodies.len()).map(|b| segment_quantities(phi, b)).collect::<Result<_>>()?;
            Some(coverage(&est, s, truth)?)
        }
        None => None,
    };
    let (whole_body_com_mm, unseen_wrench_nrms) = if unseen.is_empty() {
        (f64::NAN, [f64::NAN; 6])
    } else {
        (
            whole_body_com_error_mm(model, layout, phi, truth, unseen)?,
            unseen_wrench_nrms(model, phi, truth, unseen, gravity)?,
        )
    };
    Ok(TruthScore {
        segments,
        base_within_10_percent: base_within_10_percent(base, phi, truth, tables)?,
        whole_body_com_mm,
        unseen_wrench_nrms,
        within_2_sigma,
    })
}

/// Ten σ in [`segment_quantities`] order from a mass σ, a CoM σ and six inertia σ.
fn pack_sds(mass: f64, com: &Vector3<f64>, inertia: &[f64; 6]) -> [f64; 10] {
    let mut out = [0.0; 10];
    out[0] = mass;
    out[1..4].copy_from_slice(com.as_slice());
    out[4..].copy_from_slice(inertia);
    out
}

/// The σ of the ten segment quantities of every segment of a session result, [`segment_quantities`] order.
pub fn segment_sds(segments: &[crate::dynamics::session::Segment]) -> Vec<[f64; 10]> {
    segments.iter().map(|s| pack_sds(s.mass_sd, &s.com_sd, &s.inertia_sd)).collect()
}

/// The σ the tables carry (their prior's), for scoring the tables themselves.
pub fn prior_sds(segments: &[crate::dynamics::session::Segment]) -> Vec<[f64; 10]> {
    segments.iter().map(|s| pack_sds(s.prior_mass_sd, &s.prior_com_sd, &s.prior_inertia_sd)).collect()
}
