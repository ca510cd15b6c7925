//! Identification of a session whose kinematics are known (motion capture, or any trajectory file): what
//! `dynid identify --trials` and the Python package's `dynid.identify` both do, so that the two give the same
//! numbers on the same inputs.
//!
//! ## Assumptions
//! Those of [`crate::dynamics::session`]: the wrench is the ground-on-body wrench (N, N·m, world axes, about the
//! world origin) on the trajectory's time stamps; the prior is the model's anthropometric tables (a builtin
//! `builtin:human…` spec) or a model given as the prior, with the published inter-individual spreads
//! ([`Variability::published`]) scaled by [`SessionSettings::prior_spread`]; the weighed mass, when known, is a
//! measurement with standard deviation [`SessionSettings::mass_sigma`].

use crate::dynamics::identify::{ChannelStats, Method};
use crate::dynamics::prior::{GaussianPrior, Variability};
use crate::dynamics::session::{
    Cutoff, DEFAULT_OFFSET_SD, DataWeight, Estimator, NoiseModel, Offsets, SessionOptions, SessionResult,
};
use crate::dynamics::{ParameterLayout, StandardParams};
use crate::model::{Model, UrdfOptions};
use crate::{Error, Result};
use nalgebra::Vector3;
use serde_json::json;
use std::path::{Path, PathBuf};

/// One row of a trials manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialPaths {
    pub trajectory: PathBuf,
    pub wrench: PathBuf,
    /// The trial's weight in the session (> 0; 1 when the column is absent or empty).
    pub weight: f64,
}

/// Reads a trials manifest: a CSV with the columns `trajectory, wrench[, weight]` (paths relative to the file;
/// `#` starts a comment).
///
/// # Errors
/// The file unreadable; missing or unknown columns, an empty field or a weight that is not a number > 0 (file
/// and line named); no rows.
pub fn read_trials_manifest(path: &Path) -> Result<Vec<TrialPaths>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_trials_manifest(&text, path)
}

/// [`read_trials_manifest`] on text already read (`path` names it and resolves the relative paths).
pub fn parse_trials_manifest(text: &str, path: &Path) -> Result<Vec<TrialPaths>> {
    let file = path.display().to_string();
    let csv_error = |line: u64, column: &str, message: String| Error::Csv {
        file: file.clone(),
        line,
        column: column.to_string(),
        message,
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut rdr = csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| csv_error(1, "", format!("cannot read the header: {e}")))?
        .iter()
        .map(|h| h.to_ascii_lowercase())
        .collect();
    let col = |name: &str| header.iter().position(|h| h == name);
    let (Some(ti), Some(wi)) = (col("trajectory"), col("wrench")) else {
        return Err(csv_error(1, "", format!("expected the columns trajectory, wrench[, weight]; found {header:?}")));
    };
    let weight_col = col("weight");
    if let Some(extra) = header.iter().find(|h| !["trajectory", "wrench", "weight"].contains(&h.as_str())) {
        return Err(csv_error(1, extra, "unknown column (expected trajectory, wrench[, weight])".into()));
    }
    let mut out = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let line = rec.as_ref().ok().and_then(|r| r.position()).map(|p| p.line()).unwrap_or(k as u64 + 2);
        let rec = rec.map_err(|e| csv_error(line, "", format!("not a CSV record: {e}")))?;
        let field = |i: usize, name: &str| -> Result<String> {
            let v = rec.get(i).unwrap_or("").to_string();
            if v.is_empty() {
                return Err(csv_error(line, name, "the field is empty".into()));
            }
            Ok(v)
        };
        let weight = match weight_col.and_then(|i| rec.get(i)).filter(|s| !s.is_empty()) {
            None => 1.0,
            Some(s) => {
                let w: f64 = s.parse().map_err(|_| csv_error(line, "weight", format!("{s:?} is not a number")))?;
                if !(w.is_finite() && w > 0.0) {
                    return Err(csv_error(line, "weight", format!("must be > 0, found {s}")));
                }
                w
            }
        };
        out.push(TrialPaths {
            trajectory: dir.join(field(ti, "trajectory")?),
            wrench: dir.join(field(wi, "wrench")?),
            weight,
        });
    }
    if out.is_empty() {
        return Err(csv_error(0, "", "no trial (the file has a header but no rows)".into()));
    }
    Ok(out)
}

/// Parses a cutoff: a frequency in Hz, or `auto` (also when absent).
///
/// # Errors
/// Not a number, or not > 0; `what` names the option in the message.
pub fn parse_cutoff(text: Option<&str>, what: &str) -> Result<Cutoff> {
    match text {
        None | Some("auto") => Ok(Cutoff::Auto),
        Some(s) => {
            let f: f64 =
                s.parse().map_err(|_| Error::invalid(format!("{what} {s:?}"), "expected a frequency in Hz or auto"))?;
            if !(f.is_finite() && f > 0.0) {
                return Err(Error::invalid(format!("{what} {s:?}"), "must be > 0 Hz"));
            }
            Ok(Cutoff::Hz(f))
        }
    }
}

/// The `mass=` of a builtin spec such as `builtin:human:mass=58,height=1.63`.
pub fn spec_mass(spec: &str) -> Option<f64> {
    let params = spec.strip_prefix("builtin:")?.split_once(':')?.1;
    params.split(',').find_map(|kv| kv.trim().strip_prefix("mass=")?.trim().parse().ok())
}

/// The prior's standard parameters (in `model`'s [`ParameterLayout`]) and a sentence saying where they came from:
/// `prior_spec` when given (a URDF or an OpenSim model with the same joints and bodies, or a builtin spec; one
/// without a floating joint gets a free-flyer when `model` has one), else the model's own inertials when
/// `model_spec` is a builtin (its tables) or an OpenSim model (the lab's scaled model); none for a URDF. A prior
/// body whose inertia no rigid body has ([`crate::model::inertia_problem`]; some published models carry one) is
/// repaired to the nearest that one does ([`repair_inertia`]), with a warning naming it.
///
/// # Errors
/// The prior unreadable, or its joints or bodies differ from `model`'s.
pub fn prior_for(model: &Model, model_spec: &str, prior_spec: Option<&str>) -> Result<(Option<Vec<f64>>, String)> {
    let (phi, source) = prior_unrepaired(model, model_spec, prior_spec)?;
    let Some(mut phi) = phi else { return Ok((None, source)) };
    let layout = ParameterLayout::new(model)?;
    for (k, name) in layout.body_names.iter().enumerate() {
        let p = &mut phi[10 * k..10 * k + 10];
        if p[0] <= 0.0 {
            continue;
        }
        let com = nalgebra::Vector3::new(p[1], p[2], p[3]) / p[0];
        // Φ holds the inertia about the body origin: XX YY ZZ YZ XZ XY; about the centre of mass by Steiner.
        let about_origin = nalgebra::Matrix3::new(p[4], p[9], p[8], p[9], p[5], p[7], p[8], p[7], p[6]);
        let shift = (nalgebra::Matrix3::identity() * com.norm_squared() - com * com.transpose()) * p[0];
        let at_com = about_origin - shift;
        if let Some(problem) = crate::model::inertia_problem(&at_com) {
            let fixed = repair_inertia(&at_com) + shift;
            log::warn!("prior ({source}): body {name:?}: {problem}; repaired to the nearest consistent inertia");
            p[4] = fixed[(0, 0)];
            p[5] = fixed[(1, 1)];
            p[6] = fixed[(2, 2)];
            p[7] = fixed[(1, 2)];
            p[8] = fixed[(0, 2)];
            p[9] = fixed[(0, 1)];
        }
    }
    Ok((Some(phi), source))
}

/// The nearest (Frobenius) inertia about the centre of mass that a rigid body has, strictly: principal moments
/// clipped at zero, then, when `I1 + I2 < (1 + δ) I3` (δ = 10⁻⁴, so that the body is strictly inside the
/// consistent set, as the estimator's Cholesky test needs), moved along the constraint's normal onto
/// `I1 + I2 = (1 + δ) I3` (`t = ((1 + δ) I3 − I1 − I2)/(3 + δ)` added to I1 and I2 and taken from I3); the
/// principal axes kept.
pub fn repair_inertia(inertia_com: &nalgebra::Matrix3<f64>) -> nalgebra::Matrix3<f64> {
    let sym = (inertia_com + inertia_com.transpose()) * 0.5;
    let eig = sym.symmetric_eigen();
    let mut order: Vec<usize> = (0..3).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let mut e: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i].max(0.0)).collect();
    const DELTA: f64 = 1e-4;
    let d = ((1.0 + DELTA) * e[2] - e[0] - e[1]) / (3.0 + DELTA);
    if d > 0.0 {
        e[0] += d;
        e[1] += d;
        e[2] -= d;
    }
    let mut out = nalgebra::Matrix3::zeros();
    for (k, &i) in order.iter().enumerate() {
        let v = eig.eigenvectors.column(i);
        out += v * v.transpose() * e[k];
    }
    out
}

fn prior_unrepaired(model: &Model, model_spec: &str, prior_spec: Option<&str>) -> Result<(Option<Vec<f64>>, String)> {
    let layout = ParameterLayout::new(model)?;
    match prior_spec {
        Some(spec) => {
            let mut p = Model::load(spec, &UrdfOptions::default())?;
            if model.has_floating_base() && !p.has_floating_base() {
                p = Model::load(spec, &UrdfOptions { floating_base: true, ..UrdfOptions::default() })?;
            }
            let pl = ParameterLayout::new(&p)?;
            if pl.body_names != layout.body_names || p.q_names() != model.q_names() {
                return Err(Error::invalid(
                    format!("prior {spec}"),
                    format!(
                        "its joints and bodies differ from those of {model_spec} (bodies {:?} vs {:?})",
                        pl.body_names, layout.body_names
                    ),
                ));
            }
            Ok((Some(pl.model_parameters(&p)), spec.to_string()))
        }
        None if model_spec.starts_with("builtin:") => {
            Ok((Some(layout.model_parameters(model)), format!("{model_spec} (its anthropometric tables)")))
        }
        None if crate::model::osim::is_osim_path(std::path::Path::new(model_spec)) => {
            Ok((Some(layout.model_parameters(model)), format!("{model_spec} (the OpenSim model's own inertials)")))
        }
        None => Ok((None, "none: no prior was given (pass --prior MODEL)".to_string())),
    }
}

/// What a user chooses about a session's identification; [`SessionSettings::options`] turns it into the
/// estimator's [`SessionOptions`]. Defaults: those of `dynid identify`.
#[derive(Clone, Debug)]
pub struct SessionSettings {
    /// `None`: bayes with a prior, ols without.
    pub method: Option<Method>,
    /// Scale of the prior's published inter-individual spreads.
    pub prior_spread: f64,
    /// The subject's weighed mass, kg (default: the `mass=` of a builtin spec).
    pub subject_mass: Option<f64>,
    /// Standard deviation of the weighed mass, kg.
    pub mass_sigma: f64,
    /// Plate errors per trial and channel (`None`: constant with bayes, none with ols).
    pub offsets: Option<Offsets>,
    /// A-priori size of the plate offsets, N and N·m per channel.
    pub offset_sd: [f64; 6],
    pub kinematics_cutoff: Cutoff,
    pub regressor_cutoff: Cutoff,
    /// Gravity in world axes, m/s².
    pub gravity: Vector3<f64>,
    /// A-priori σ of a constant offset of every one-degree-of-freedom joint shared by all trials, rad
    /// ([`crate::dynamics::session::every_joint_offset`]); `None`: not modelled.
    pub joint_offset_sd: Option<f64>,
    /// How much the data weigh against the prior (bayes); default estimated with no bound
    /// (`DataWeight::AtMost(1.0)`): the kinematics are the subject's own.
    pub data_weight: DataWeight,
    /// Temper the data further when the estimate lies further from the tables than their spread allows
    /// ([`SessionOptions::prior_conflict`]); default off: the kinematics are the subject's own.
    pub prior_conflict: bool,
    /// Tie every left/right pair of bodies (mirror images: [`crate::dynamics::session::symmetric_pairs`]); bayes.
    pub symmetric: bool,
}

impl Default for SessionSettings {
    fn default() -> Self {
        SessionSettings {
            method: None,
            prior_spread: 1.0,
            subject_mass: None,
            mass_sigma: 0.1,
            offsets: None,
            offset_sd: DEFAULT_OFFSET_SD,
            kinematics_cutoff: Cutoff::Auto,
            regressor_cutoff: Cutoff::Auto,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            joint_offset_sd: None,
            data_weight: DataWeight::AtMost(1.0),
            prior_conflict: false,
            symmetric: false,
        }
    }
}

impl SessionSettings {
    /// The method these settings give with or without a prior.
    pub fn method(&self, has_prior: bool) -> Method {
        match self.method {
            Some(m) => m,
            None if has_prior => Method::Bayes,
            None => Method::Ols,
        }
    }

    /// The session estimator's options for `model` (named `model_spec` in messages) under `prior` (standard
    /// parameters in the model's layout, from [`prior_for`]).
    ///
    /// # Errors
    /// A single-trial method; bayes without a prior; a mass or σ that is not > 0.
    pub fn options(&self, model: &Model, model_spec: &str, prior: Option<&[f64]>) -> Result<SessionOptions> {
        let method = self.method(prior.is_some());
        let estimator = match method {
            Method::Bayes => Estimator::Bayes,
            Method::Ols => Estimator::Ols,
            m => {
                return Err(Error::invalid(
                    format!("method {}", m.name()),
                    format!(
                        "a session is identified by bayes or ols; {} works on one trial (dynid identify --trajectory --wrench)",
                        m.name()
                    ),
                ));
            }
        };
        let layout = ParameterLayout::new(model)?;
        let gaussian = match (prior, estimator) {
            (Some(p), Estimator::Bayes) => {
                Some(GaussianPrior::anthropometric(p, &layout, &Variability::published().scaled(self.prior_spread))?)
            }
            (None, Estimator::Bayes) => {
                return Err(Error::invalid(
                    "method bayes",
                    format!(
                        "no prior was given for the URDF model {model_spec}; pass a prior (a URDF with the same joints, or a builtin such as builtin:human:mass=..,height=..)"
                    ),
                ));
            }
            _ => None,
        };
        let mass = self.subject_mass.or_else(|| spec_mass(model_spec));
        if let Some(m) = mass
            && !(m.is_finite() && m > 0.0)
        {
            return Err(Error::invalid(format!("subject mass {m}"), "must be a mass > 0 kg"));
        }
        if !(self.mass_sigma.is_finite() && self.mass_sigma > 0.0) {
            return Err(Error::invalid(format!("mass sigma {}", self.mass_sigma), "must be > 0 kg"));
        }
        if !(self.prior_spread.is_finite() && self.prior_spread > 0.0) {
            return Err(Error::invalid(format!("prior spread {}", self.prior_spread), "must be > 0"));
        }
        if self.offset_sd.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
            return Err(Error::invalid("offset sigma", format!("{:?}: expected values > 0", self.offset_sd)));
        }
        let mut options = SessionOptions {
            estimator,
            prior: gaussian,
            measured_mass: if estimator == Estimator::Bayes { mass.map(|m| (m, self.mass_sigma)) } else { None },
            offsets: match (self.offsets, estimator) {
                (Some(o), _) => o,
                (None, Estimator::Bayes) => Offsets::Constant,
                (None, Estimator::Ols) => Offsets::None,
            },
            offset_sd: self.offset_sd,
            kinematics_cutoff: self.kinematics_cutoff,
            regressor_cutoff: self.regressor_cutoff,
            gravity: self.gravity,
            kinematic_offsets: self
                .joint_offset_sd
                .map(|sd| crate::dynamics::session::every_joint_offset(model, sd))
                .unwrap_or_default(),
            ..Default::default()
        };
        self.data_weight.apply(&mut options);
        if self.symmetric {
            if estimator != Estimator::Bayes {
                return Err(Error::invalid(
                    "--symmetric",
                    "ties left and right through the prior: it needs method bayes",
                ));
            }
            options.symmetric =
                crate::dynamics::session::symmetric_pairs(model, &crate::dynamics::ParameterLayout::new(model)?)?;
        }
        options.prior_conflict = self.prior_conflict;
        Ok(options)
    }
}

/// The standard parameters a session result predicts with (OLS: the base parameters on their representative
/// columns, zeros elsewhere, which predicts the same wrench).
pub fn prediction_parameters(result: &SessionResult) -> Vec<f64> {
    match &result.identification.standard {
        Some(p) => p.clone(),
        None => {
            let mut p = vec![0.0; result.layout.len()];
            for (i, &c) in result.base.independent.iter().enumerate() {
                p[c] = result.identification.base_values[i];
            }
            p
        }
    }
}

/// The identified subject: the model with each body's inertial parameters replaced by `phi` (standard parameters
/// in `layout`).
///
/// # Errors
/// A body whose parameters are not physically consistent (no rigid body has them: nothing is written from them).
pub fn identified_model(model: &Model, layout: &ParameterLayout, phi: &[f64]) -> Result<Model> {
    if phi.len() != layout.len() {
        return Err(Error::shape("identified parameters", layout.len(), phi.len()));
    }
    let mut m = model.clone();
    for (k, &b) in layout.bodies.iter().enumerate() {
        let p = StandardParams(phi[10 * k..10 * k + 10].try_into().expect("10 parameters"));
        if !p.is_physically_consistent() {
            return Err(Error::invalid(
                format!("body {}", layout.body_names[k]),
                "the identified parameters are not physically consistent; no URDF is written",
            ));
        }
        m = m.with_inertia(b, Some(p.to_inertia()?))?;
    }
    Ok(m)
}

/// The identified segments as a table an OpenSim user applies to a model ([`crate::io::opensim::segments_table`]:
/// builtin:human's segments under the gait models' body names, or one row per body), with each segment's mass σ.
///
/// # Errors
/// No standard parameters (OLS identifies base parameters only); those of [`identified_model`].
pub fn opensim_segments(model: &Model, result: &SessionResult) -> Result<String> {
    let Some(phi) = &result.identification.standard else {
        return Err(Error::invalid(
            "OpenSim segments",
            "OLS identifies base parameters, not each segment; use the bayes method (with a prior)",
        ));
    };
    let subject = identified_model(model, &result.layout, phi)?;
    let sd: Vec<(String, f64)> = result.segments.iter().map(|s| (s.body.clone(), s.mass_sd)).collect();
    crate::io::opensim::segments_table(&subject, &crate::io::opensim::opensim_bodies_for(&subject), &sd)
}

pub(crate) fn finite(x: f64) -> serde_json::Value {
    if x.is_finite() { json!(x) } else { serde_json::Value::Null }
}

/// Per-channel statistics as JSON (`channel`, `rms`, `normalized_rms`).
pub fn stats_json(s: &[ChannelStats]) -> serde_json::Value {
    json!(
        s.iter()
            .map(|c| json!({"channel": c.name, "rms": c.rms, "normalized_rms": finite(c.normalized_rms)}))
            .collect::<Vec<_>>()
    )
}

/// The session result's JSON additions: segments, noise, trials (cutoffs, offsets), estimator assumptions.
pub fn session_json(result: &SessionResult, options: &SessionOptions) -> serde_json::Value {
    let v3 = |v: &Vector3<f64>| json!([v.x, v.y, v.z]);
    let frame_quaternion = {
        let q = result.frame.world_from_session.rotation;
        [q.w, q.i, q.j, q.k]
    };
    json!({
        "estimator": {
            "name": match result.estimator { Estimator::Bayes => "bayes", Estimator::Ols => "ols" },
            "assumptions": match result.estimator {
                Estimator::Bayes => "MAP over physically consistent bodies; prior: anthropometric tables with published inter-individual spreads (Gaussian, bodies independent), the weighed mass as a measurement; noise: Gaussian per trial and channel after decimation (AR(1) correlation), variance by evidence maximisation leaning on the channel's pooled value; the data tempered by the trials' overdispersion (trials as independent clusters; at most data_weight's bound) and, with prior_conflict, beyond one σ of the statistic by the prior–data conflict (the estimate kept within the tables' published spread); plate offsets per trial and channel with a zero-mean Gaussian prior; σ: Laplace (inverse posterior precision)",
                Estimator::Ols => "least squares on the base parameters, equal channel weights, flat plate offsets per trial and channel; σ from the residual variance",
            },
            "offsets": options.offsets.name(),
            "offset_sd": options.offset_sd,
            "measured_mass": options.measured_mass.map(|(m, s)| json!({"mass": m, "sd": s})),
            "noise_iterations": result.iterations,
            "noise_model": match options.noise { NoiseModel::PerTrial => "per trial and channel", NoiseModel::PerChannel => "per channel" },
            "data_tempering": result.data_tempering,
            "prior_conflict": options.prior_conflict,
            "prior_conflict_tempering": result.conflict_tempering,
            "overdispersion": result.overdispersion,
            "data_weight": if options.dispersion {
                json!({"estimated": true, "at_most": options.max_data_weight, "bounded": result.data_weight_bounded})
            } else {
                json!({"estimated": false, "fixed": options.max_data_weight})
            },
            "shared_kinematic_error": options.shared_kinematic_error,
            "consistency_constraint_active": result.constraint_active,
        },
        "session_frame": {
            "derived": result.frame.derived,
            "origin_m": v3(&result.frame.world_from_session.translation.vector),
            "quaternion_wxyz": frame_quaternion,
            "note": "world_from_session; noise_sd, residual_lag1_correlation and the residual statistics are per \
                     session-frame channel (z up, x the root's mean heading, moments about the origin); offsets \
                     and drifts are in world axes about the world origin",
        },
        "noise_sd": result.noise_sd,
        "residual_lag1_correlation": result.residual_correlation,
        // The correction to add to each measured joint coordinate (rad for a revolute joint, m for a prismatic
        // one), its posterior σ and its prior σ (`--joint-offset-sd`); empty when not modelled.
        "kinematic_offsets": result.kinematic_offsets.iter().map(|o| json!({
            "joint": o.joint, "value": o.value, "sd": o.sd, "prior_sd": o.prior_sd,
        })).collect::<Vec<_>>(),
        // The shared errors proportional to each joint's angle (rad per rad; the IMU grade's soft tissue), and
        // the time-varying error propagated into the noise (errors-in-variables): the error model's inputs and,
        // per trial and channel, the variance it gave a decimated row.
        "kinematic_gains": result.kinematic_gains.iter().map(|o| json!({
            "joint": o.joint, "value": o.value, "sd": o.sd, "prior_sd": o.prior_sd,
        })).collect::<Vec<_>>(),
        "kinematic_noise": options.kinematic_noise.as_ref().map(|n| json!({
            "correlation_s": n.correlation_s,
            "joints": n.joints.iter().map(|j| json!({
                "joint": j.joint, "angle_sd_rad": j.sd[0], "rate_sd_rad_s": j.sd[1], "acceleration_sd_rad_s2": j.sd[2],
            })).collect::<Vec<_>>(),
            "propagated_variance": result.kinematic_variance,
        })),
        "segments": result.segments.iter().map(|s| json!({
            "body": s.body,
            "mass": s.mass, "mass_sd": s.mass_sd,
            "com": v3(&s.com), "com_sd": v3(&s.com_sd),
            "inertia_com_order": ["XX", "YY", "ZZ", "YZ", "XZ", "XY"],
            "inertia_com": s.inertia, "inertia_com_sd": s.inertia_sd,
            "prior": {"mass": s.prior_mass, "mass_sd": s.prior_mass_sd, "com": v3(&s.prior_com), "com_sd": v3(&s.prior_com_sd),
                      "inertia_com": s.prior_inertia, "inertia_com_sd": s.prior_inertia_sd},
            "physically_consistent": s.physically_consistent,
        })).collect::<Vec<_>>(),
        "trials": result.trials.iter().map(|t| json!({
            "trial": t.name, "samples": t.samples, "dropped_samples": t.dropped, "rows": t.rows, "rate_hz": t.rate_hz,
            "kinematics_cutoff_hz": t.kinematics_cutoff_hz, "regressor_cutoff_hz": t.regressor_cutoff_hz,
            "decimation": t.decimation, "offset": t.offset, "drift": t.drift,
            "noise_sd": t.noise_sd.map(|x| if x.is_finite() { json!(x) } else { serde_json::Value::Null }),
            "residual_lag1_correlation": t.residual_correlation,
        })).collect::<Vec<_>>(),
    })
}

/// What to tell a user whose trials scattered more than their noise model says (the data were tempered).
pub fn tempering_warning(result: &SessionResult) -> Option<String> {
    let t = result.data_tempering;
    (t < 0.5).then(|| {
        format!(
            "note: the trials' scores scatter {:.0}× more than their noise model allows: the kinematics explain the \
             wrench poorly (borrowed repetitions, a poor alignment, marker errors), so the data were weighed {t:.3}× \
             and the estimate leans on the tables",
            1.0 / t
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manifest_rows_weights_and_errors() {
        let p = Path::new("/lab/s1/trials.csv");
        let rows = parse_trials_manifest("trajectory, wrench, weight\n# a comment\na.csv, b.csv,\nc.csv,d.csv,2\n", p)
            .unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].trajectory, Path::new("/lab/s1/a.csv"));
        assert_eq!(rows[0].weight, 1.0);
        assert_eq!(rows[1].weight, 2.0);
        let e = parse_trials_manifest("trajectory,wrench\na.csv,\n", p).unwrap_err().to_string();
        assert!(e.contains("trials.csv:2: wrench: the field is empty"), "{e}");
        let e = parse_trials_manifest("trajectory,wrench,w\n", p).unwrap_err().to_string();
        assert!(e.contains(":1: w: unknown column"), "{e}");
        let e = parse_trials_manifest("trajectory,wrench,weight\na,b,-1\n", p).unwrap_err().to_string();
        assert!(e.contains(":2: weight: must be > 0"), "{e}");
        assert!(parse_trials_manifest("trajectory,wrench\n", p).unwrap_err().to_string().contains("no trial"));
    }

    #[test]
    fn spec_mass_and_cutoffs() {
        assert_eq!(spec_mass("builtin:human:mass=58,height=1.63"), Some(58.0));
        assert_eq!(spec_mass("builtin:human"), None);
        assert_eq!(spec_mass("s.urdf"), None);
        assert!(matches!(parse_cutoff(Some("4"), "--cutoff").unwrap(), Cutoff::Hz(f) if f == 4.0));
        assert!(matches!(parse_cutoff(None, "--cutoff").unwrap(), Cutoff::Auto));
        assert!(parse_cutoff(Some("-1"), "--cutoff").unwrap_err().to_string().contains("must be > 0 Hz"));
    }

    #[test]
    fn settings_refuse_what_a_session_cannot_do() {
        let model = Model::load("builtin:human:mass=60,height=1.7", &UrdfOptions::default()).unwrap();
        let (prior, _) = prior_for(&model, "builtin:human:mass=60,height=1.7", None).unwrap();
        let s = SessionSettings::default();
        let o = s.options(&model, "builtin:human:mass=60,height=1.7", prior.as_deref()).unwrap();
        assert_eq!(o.estimator, Estimator::Bayes);
        assert_eq!(o.measured_mass, Some((60.0, 0.1)));
        let e = SessionSettings { method: Some(Method::Bayes), ..SessionSettings::default() }
            .options(&model, "x.urdf", None)
            .unwrap_err();
        assert!(e.to_string().contains("no prior"), "{e}");
        let e = SessionSettings { method: Some(Method::Wls), ..SessionSettings::default() }
            .options(&model, "x.urdf", None)
            .unwrap_err();
        assert!(e.to_string().contains("works on one trial"), "{e}");
    }
}
