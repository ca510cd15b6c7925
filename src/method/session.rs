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
use crate::dynamics::prediction::{BodyFigures, PooledFigures, Processing, UnseenPrediction, predict_unseen};
use crate::dynamics::prior::{GaussianPrior, Variability};
use crate::dynamics::session::{
    Cutoff, DEFAULT_OFFSET_SD, DataWeight, Estimator, NoiseModel, Offsets, SessionOptions, SessionResult,
};
use crate::dynamics::{ParameterLayout, StandardParams};
use crate::io::csv::{TrajectoryFile, WrenchSeries};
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
/// `prior_spec` when given (a URDF with the same joints and bodies, or a builtin spec; one without a floating joint
/// gets a free-flyer when `model` has one), else the model's own tables when `model_spec` is a builtin; none for a
/// URDF.
///
/// # Errors
/// The prior unreadable, or its joints or bodies differ from `model`'s.
pub fn prior_for(model: &Model, model_spec: &str, prior_spec: Option<&str>) -> Result<(Option<Vec<f64>>, String)> {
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

/// The baseline every unseen figure is shown beside: the prior's mean (the tables scaled to the subject, or the
/// model given as the prior), `None` without a prior (OLS on a URDF).
pub fn baseline_parameters(options: &SessionOptions) -> Option<Vec<f64>> {
    options.prior.as_ref().map(|p| p.mean.clone())
}

/// `dynid reconstruct` and Python's `Identification.predict`: the wrench `phi` predicts for a trajectory file,
/// processed as identification processes a trial, and with the `measured` wrench compared beside `baseline` on
/// that processing ([`predict_unseen`]).
///
/// `kinematics_cutoff`: [`Cutoff::Auto`] is the session's rule (with a measured wrench and a baseline, the grid
/// cutoff at which the baseline's body best explains it; otherwise Winter's analysis of the positions).
/// `wrench_cutoff`: `None` is the default, the session's rule with a measured wrench and no parallel filter
/// without one (`Cutoff::Auto` without a measurement is refused: the rule reads the measured wrench).
///
/// # Errors
/// `Cutoff::Auto` for the wrench without a measured wrench; those of [`predict_unseen`].
#[allow(clippy::too_many_arguments)]
pub fn predict_recording(
    model: &Model,
    phi: &[f64],
    baseline: Option<&[f64]>,
    name: &str,
    file: &TrajectoryFile,
    measured: Option<&WrenchSeries>,
    kinematics_cutoff: Cutoff,
    wrench_cutoff: Option<Cutoff>,
    gravity: Vector3<f64>,
) -> Result<UnseenPrediction> {
    let regressor_cutoff = match (wrench_cutoff, measured) {
        (None, None) => Cutoff::Off,
        (None, Some(_)) => Cutoff::Auto,
        (Some(Cutoff::Auto), None) => {
            return Err(Error::invalid(
                "wrench cutoff auto",
                "the rule reads the measured wrench's content; give the measured wrench, or a cutoff in Hz",
            ));
        }
        (Some(c), _) => c,
    };
    // The kinematics rule with a prior reads the wrench; without a measurement, only the positions.
    let rule_prior = if measured.is_some() { baseline } else { None };
    let settings = SessionSettings {
        method: Some(if rule_prior.is_some() { Method::Bayes } else { Method::Ols }),
        kinematics_cutoff,
        regressor_cutoff,
        gravity,
        ..SessionSettings::default()
    };
    let options = settings.options(model, model.name(), rule_prior)?;
    let placeholder;
    let wrench = match measured {
        Some(w) => w,
        None => {
            // No rule that reads the wrench is asked for without one.
            placeholder =
                WrenchSeries { time: file.trajectory.time.clone(), values: vec![[0.0; 6]; file.trajectory.len()] };
            &placeholder
        }
    };
    predict_unseen(model, phi, if measured.is_some() { baseline } else { None }, name, file, wrench, &options)
}

/// How `identify --holdout` splits the data it does not let the fit see.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HoldoutScheme {
    /// k folds of whole trials (contiguous in the session's order), each predicted by a fit on the others.
    Trials(usize),
    /// One trial cut into k contiguous blocks of time, each predicted by a fit on the rest of the trial (the
    /// blocks before and after it, each its own piece with its own plate offsets).
    Blocks(usize),
}

impl HoldoutScheme {
    /// k folds over the trials when there are at least two, k blocks of the trial when there is one.
    pub fn for_trials(trials: usize, k: usize) -> Self {
        if trials >= 2 { HoldoutScheme::Trials(k.min(trials)) } else { HoldoutScheme::Blocks(k) }
    }

    pub fn describe(&self) -> String {
        match self {
            HoldoutScheme::Trials(k) => format!("{k} folds of whole trials, each predicted by a fit on the others"),
            HoldoutScheme::Blocks(k) => {
                format!("{k} contiguous time blocks of the trial, each predicted by a fit on the rest of the trial")
            }
        }
    }
}

/// What `identify --holdout` reports: every held-out piece predicted by a fit that did not see it, and the figures
/// pooled over them (the identified body beside the baseline, on one processing).
#[derive(Clone, Debug)]
pub struct HoldoutResult {
    pub scheme: HoldoutScheme,
    /// Per fold, its held-out pieces predicted.
    pub predictions: Vec<UnseenPrediction>,
    pub pooled: PooledFigures,
    /// The measurement's floor on the held-out pieces ([`measurement_floor`]: a fit to all of them); `Err` with
    /// the reason when that fit could not be made (the figures stand without it).
    pub floor: std::result::Result<BodyFigures, String>,
}

/// Rows `lo..hi` of a trial (trajectory and wrench), named `name`.
fn trial_piece(
    file: &TrajectoryFile,
    wrench: &WrenchSeries,
    lo: usize,
    hi: usize,
) -> Result<(TrajectoryFile, WrenchSeries)> {
    let t = &file.trajectory;
    let mut out =
        crate::model::Trajectory { time: Vec::new(), nq: t.nq, nv: t.nv, q: Vec::new(), v: Vec::new(), a: Vec::new() };
    for i in lo..hi {
        let (q, v, a) = t.sample(i);
        out.push(t.time[i], q, v, a)?;
    }
    Ok((
        TrajectoryFile { trajectory: out, velocities: file.velocities, accelerations: file.accelerations },
        WrenchSeries { time: wrench.time[lo..hi].to_vec(), values: wrench.values[lo..hi].to_vec() },
    ))
}

/// Out-of-sample figures without a second session: each fold of `scheme` is left out, the session is identified
/// on the rest with `options`, and the left-out data are predicted by that fit and by `baseline` on the
/// processing [`predict_unseen`] gives them. The fit on all the data is not changed by this; the figure says how
/// well such a fit predicts data it has not seen.
///
/// # Errors
/// k < 2; a trial too short for k blocks (each block needs the samples the kinematics filter spoils at its ends);
/// those of the session estimator and of [`predict_unseen`].
pub fn holdout(
    model: &Model,
    trials: &[crate::dynamics::session::SessionTrial],
    options: &SessionOptions,
    baseline: Option<&[f64]>,
    scheme: HoldoutScheme,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<HoldoutResult> {
    use crate::dynamics::session::{SessionTrial, identify_session};
    let phi_of = |r: &SessionResult| prediction_parameters(r);
    let mut predictions = Vec::new();
    match scheme {
        HoldoutScheme::Trials(k) => {
            let n = trials.len();
            if k < 2 || n < 2 {
                return Err(Error::invalid(
                    format!("holdout over {k} folds of {n} trials"),
                    "needs at least two folds and two trials",
                ));
            }
            for f in 0..k {
                let held: Vec<usize> = (0..n).filter(|i| i * k / n == f).collect();
                let train: Vec<SessionTrial> = (0..n).filter(|i| !held.contains(i)).map(|i| trials[i]).collect();
                let fit = identify_session(model, &train, options)?;
                let phi = phi_of(&fit);
                for &i in &held {
                    let t = &trials[i];
                    predictions.push(predict_unseen(model, &phi, baseline, t.name, t.trajectory, t.wrench, options)?);
                }
                progress(f + 1, k);
            }
        }
        HoldoutScheme::Blocks(k) => {
            if k < 2 || trials.len() != 1 {
                return Err(Error::invalid(
                    format!("holdout over {k} blocks of {} trials", trials.len()),
                    "blocks of time split one trial into at least two",
                ));
            }
            let t = &trials[0];
            let n = t.trajectory.trajectory.len();
            let bounds: Vec<usize> = (0..=k).map(|b| b * n / k).collect();
            let pieces: Vec<(TrajectoryFile, WrenchSeries)> =
                (0..k).map(|b| trial_piece(t.trajectory, t.wrench, bounds[b], bounds[b + 1])).collect::<Result<_>>()?;
            for b in 0..k {
                let mut rest = Vec::new();
                if b > 0 {
                    rest.push((
                        format!("{} [0, {})", t.name, bounds[b]),
                        trial_piece(t.trajectory, t.wrench, 0, bounds[b])?,
                    ));
                }
                if b + 1 < k {
                    rest.push((
                        format!("{} [{}, {n})", t.name, bounds[b + 1]),
                        trial_piece(t.trajectory, t.wrench, bounds[b + 1], n)?,
                    ));
                }
                let train: Vec<SessionTrial> = rest
                    .iter()
                    .map(|(name, (f, w))| SessionTrial { name, trajectory: f, wrench: w, weight: t.weight })
                    .collect();
                let fit = identify_session(model, &train, options).map_err(|e| {
                    Error::invalid(format!("holdout block {} of {k} of {}", b + 1, t.name), e.to_string())
                })?;
                let name = format!("{} block {}/{k} (samples {}..{})", t.name, b + 1, bounds[b], bounds[b + 1]);
                let (f, w) = &pieces[b];
                predictions.push(
                    predict_unseen(model, &phi_of(&fit), baseline, &name, f, w, options)
                        .map_err(|e| Error::invalid(format!("holdout block {} of {k}", b + 1), e.to_string()))?,
                );
                progress(b + 1, k);
            }
        }
    }
    let pooled = PooledFigures::pool(&predictions)?;
    let floor = match scheme {
        HoldoutScheme::Trials(_) => measurement_floor(model, trials, options),
        HoldoutScheme::Blocks(k) => {
            let t = &trials[0];
            let n = t.trajectory.trajectory.len();
            let pieces: Vec<(String, (TrajectoryFile, WrenchSeries))> = (0..k)
                .map(|b| {
                    Ok((predictions[b].name.clone(), trial_piece(t.trajectory, t.wrench, b * n / k, (b + 1) * n / k)?))
                })
                .collect::<Result<_>>()?;
            let all: Vec<crate::dynamics::session::SessionTrial> = pieces
                .iter()
                .map(|(name, (f, w))| crate::dynamics::session::SessionTrial {
                    name,
                    trajectory: f,
                    wrench: w,
                    weight: t.weight,
                })
                .collect();
            measurement_floor(model, &all, options)
        }
    }
    .map_err(|e| e.to_string());
    Ok(HoldoutResult { scheme, predictions, pooled, floor })
}

/// The holdout as JSON: the scheme, the pooled figures and each held-out piece.
pub fn holdout_json(h: &HoldoutResult) -> serde_json::Value {
    json!({
        "scheme": match h.scheme { HoldoutScheme::Trials(_) => "trials", HoldoutScheme::Blocks(_) => "blocks" },
        "folds": match h.scheme { HoldoutScheme::Trials(k) | HoldoutScheme::Blocks(k) => k },
        "description": h.scheme.describe(),
        "pooled": pooled_json(&h.pooled),
        "floor": match &h.floor {
            Ok(f) => floor_json(f, &h.pooled.identified, h.pooled.baseline.as_ref()),
            Err(e) => json!({"error": e}),
        },
        "pieces": h.predictions.iter().map(prediction_json).collect::<Vec<_>>(),
    })
}

/// The measurement's floor on unseen trials: what the best rigid body for **those** data scores on the same
/// processing — the session identified on the unseen trials themselves (`options`, the same prior, no plate
/// offsets: a body predicts without them) and its own in-sample prediction scored like any body. Plate errors, the kinematics' noise that passes the processing and
/// the filters' distortion are in every body's figure alike and no body can explain them; the floor estimates
/// them (from below: the fit also explains a little of them, about γ/N of the floor's square, γ the parameters the
/// data determine, N the rows). A body's own error is then about `√(RMS² − floor²)` ([`beyond_floor`]).
///
/// # Errors
/// Those of the session estimator and of [`predict_unseen`].
pub fn measurement_floor(
    model: &Model,
    trials: &[crate::dynamics::session::SessionTrial],
    options: &SessionOptions,
) -> Result<BodyFigures> {
    // A body predicts without the plates' offsets, so the best body is fitted without them too: what it cannot
    // explain of a trial's mean stays in its figure, as it does in every body's.
    // It is the best fit, not a cautious one: the data are not tempered (their scatter between trials is the
    // floor's own, not a reason to doubt them).
    let mut fit_options = options.clone();
    fit_options.offsets = Offsets::None;
    DataWeight::Fixed(1.0).apply(&mut fit_options);
    fit_options.prior_conflict = false;
    // Without offsets a trial's plate offset is a constant residual, which the lag-1 correction would read as
    // correlated noise and weigh down: the best fit weighs every row alike.
    fit_options.correlation = false;
    let fit = crate::dynamics::session::identify_session(model, trials, &fit_options)?;
    let phi = prediction_parameters(&fit);
    let predictions: Vec<UnseenPrediction> = trials
        .iter()
        .map(|t| predict_unseen(model, &phi, None, t.name, t.trajectory, t.wrench, options))
        .collect::<Result<_>>()?;
    Ok(PooledFigures::pool(&predictions)?.identified)
}

/// Per channel, `√(max(RMS² − floor², 0))`: the part of a body's figure above the measurement's floor, an
/// estimate of the body's own error (raw figures).
pub fn beyond_floor(body: &BodyFigures, floor: &BodyFigures) -> [f64; 6] {
    std::array::from_fn(|c| (body.raw[c].rms.powi(2) - floor.raw[c].rms.powi(2)).max(0.0).sqrt())
}

/// [`beyond_floor`] of the offset-free figures (each trial's mean difference removed from the body's and the
/// floor's alike): the body's error apart from its constant part per trial, which an unseen trial's unknown plate
/// offset hides.
pub fn beyond_floor_offset_free(body: &BodyFigures, floor: &BodyFigures) -> [f64; 6] {
    std::array::from_fn(|c| (body.offset_free[c].rms.powi(2) - floor.offset_free[c].rms.powi(2)).max(0.0).sqrt())
}

/// The floor and each body's figure beyond it, as JSON.
pub fn floor_json(floor: &BodyFigures, identified: &BodyFigures, baseline: Option<&BodyFigures>) -> serde_json::Value {
    json!({
        "note": "the best rigid body for these data (a fit to them) on the same processing: plate errors and kinematic noise no body explains; beyond_floor = sqrt(max(RMS^2 - floor^2, 0)), an estimate of the body's own error",
        "residual": stats_json(&floor.raw),
        "residual_offset_free": stats_json(&floor.offset_free),
        "identified_beyond_floor": beyond_floor(identified, floor),
        "baseline_beyond_floor": baseline.map(|b| beyond_floor(b, floor)),
        "identified_beyond_floor_offset_free": beyond_floor_offset_free(identified, floor),
        "baseline_beyond_floor_offset_free": baseline.map(|b| beyond_floor_offset_free(b, floor)),
    })
}

/// A terminal line: the floor per channel and each body's RMS beyond it (raw, and offset-free after the slash).
pub fn floor_line(
    floor: &BodyFigures,
    identified: &BodyFigures,
    baseline: Option<&BodyFigures>,
    baseline_name: &str,
) -> String {
    let (i, io) = (beyond_floor(identified, floor), beyond_floor_offset_free(identified, floor));
    let b = baseline.map(|b| (beyond_floor(b, floor), beyond_floor_offset_free(b, floor)));
    (0..6)
        .map(|c| match &b {
            Some((b, bo)) => format!(
                "{} {:.3} (beyond: {:.3}/{:.3}, {baseline_name} {:.3}/{:.3})",
                floor.raw[c].name, floor.raw[c].rms, i[c], io[c], b[c], bo[c]
            ),
            None => format!("{} {:.3} (beyond: {:.3}/{:.3})", floor.raw[c].name, floor.raw[c].rms, i[c], io[c]),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The processing as JSON (cutoffs in Hz, `null` when not applied, and the sentence of [`Processing::describe`]).
pub fn processing_json(p: &Processing) -> serde_json::Value {
    json!({
        "rate_hz": p.rate_hz,
        "kinematics_cutoff_hz": p.kinematics_cutoff_hz,
        "derivatives_read": p.derivatives_read,
        "wrench_cutoff_hz": p.wrench_cutoff_hz,
        "filter_order": p.filter_order,
        "trimmed_samples_each_end": p.trimmed,
        "description": p.describe(),
    })
}

fn figures_json(
    identified: &BodyFigures,
    baseline: Option<&BodyFigures>,
    ratio: Option<[f64; 6]>,
) -> serde_json::Value {
    json!({
        "residual": stats_json(&identified.raw),
        "residual_offset_free": stats_json(&identified.offset_free),
        "baseline_residual": baseline.map(|b| stats_json(&b.raw)),
        "baseline_residual_offset_free": baseline.map(|b| stats_json(&b.offset_free)),
        "rms_ratio_to_baseline": ratio.map(|r| r.iter().map(|x| finite(*x)).collect::<Vec<_>>()),
    })
}

/// One unseen trial as JSON: `residual` (the identified body, processed measurement as it is),
/// `residual_offset_free`, the same for the baseline (`baseline_residual…`), the identified RMS over the baseline's
/// per channel, and the processing.
pub fn prediction_json(p: &UnseenPrediction) -> serde_json::Value {
    let mut v = figures_json(&p.identified_figures, p.baseline_figures.as_ref(), p.ratio());
    v["trial"] = json!(p.name);
    v["samples"] = json!(p.samples());
    v["processing"] = processing_json(&p.processing);
    v
}

/// Pooled unseen figures as JSON (as [`prediction_json`], over every trial's compared samples).
pub fn pooled_json(p: &PooledFigures) -> serde_json::Value {
    let mut v = figures_json(&p.identified, p.baseline.as_ref(), p.ratio());
    v["trials"] = json!(p.trials);
    v["samples"] = json!(p.samples);
    v
}

/// One line per channel group for a terminal: the identified body's RMS (and nRMS) beside the baseline's and
/// their ratio, e.g. `fx 5.51 N (nRMS 0.081; tables 7.02, ×0.78)`.
pub fn figures_line(identified: &BodyFigures, baseline: Option<&BodyFigures>, baseline_name: &str) -> String {
    (0..6)
        .map(|c| {
            let i = &identified.raw[c];
            let unit = if c < 3 { "N" } else { "N·m" };
            match baseline {
                Some(b) => format!(
                    "{} {:.3} {unit} (nRMS {:.3}; {baseline_name} {:.3}, ×{:.2})",
                    i.name,
                    i.rms,
                    i.normalized_rms,
                    b.raw[c].rms,
                    i.rms / b.raw[c].rms
                ),
                None => format!("{} {:.3} {unit} (nRMS {:.3})", i.name, i.rms, i.normalized_rms),
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn finite(x: f64) -> serde_json::Value {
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
