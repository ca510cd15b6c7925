//! What dynid says about trials an identification did not see, above the prediction path of
//! [`crate::dynamics::prediction`]: the baseline body, `reconstruct`'s prediction of a recording, `identify
//! --holdout`'s folds, the measurement's floor and a body's figure beyond it, and their JSON and terminal forms.
//!
//! ## Assumptions
//! Those of [`crate::dynamics::prediction`]; the baseline is the prior's mean (the tables scaled to the subject,
//! or the model given as the prior). The floor is the best rigid body for the unseen data themselves (a fit to
//! them: untempered, rows weighed alike, no plate offsets), an estimate from below of what no body can explain.

use super::session::{SessionSettings, finite, prediction_parameters, stats_json};
use crate::dynamics::identify::Method;
use crate::dynamics::prediction::{BodyFigures, PooledFigures, Processing, UnseenPrediction, predict_unseen};
use crate::dynamics::session::{Cutoff, DataWeight, Offsets, SessionOptions};
use crate::io::csv::{TrajectoryFile, WrenchSeries};
use crate::model::Model;
use crate::{Error, Result};
use nalgebra::Vector3;
use serde_json::json;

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

/// Samples `lo..hi` of a trial (trajectory and wrench).
fn trial_piece(file: &TrajectoryFile, wrench: &WrenchSeries, lo: usize, hi: usize) -> (TrajectoryFile, WrenchSeries) {
    (
        TrajectoryFile {
            trajectory: file.trajectory.samples(lo, hi),
            velocities: file.velocities,
            accelerations: file.accelerations,
        },
        WrenchSeries { time: wrench.time[lo..hi].to_vec(), values: wrench.values[lo..hi].to_vec() },
    )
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
    let mut predictions = Vec::new();
    let floor = match scheme {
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
                let phi = prediction_parameters(&identify_session(model, &train, options)?);
                for &i in &held {
                    let t = &trials[i];
                    predictions.push(predict_unseen(model, &phi, baseline, t.name, t.trajectory, t.wrench, options)?);
                }
                progress(f + 1, k);
            }
            measurement_floor(model, trials, options)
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
            let names: Vec<String> = (0..k)
                .map(|b| format!("{} block {}/{k} (samples {}..{})", t.name, b + 1, bounds[b], bounds[b + 1]))
                .collect();
            let pieces: Vec<(TrajectoryFile, WrenchSeries)> =
                (0..k).map(|b| trial_piece(t.trajectory, t.wrench, bounds[b], bounds[b + 1])).collect();
            for b in 0..k {
                // The rest of the trial: the samples before the block and those after it, one piece each.
                let rest: Vec<(String, (TrajectoryFile, WrenchSeries))> = [(0, bounds[b]), (bounds[b + 1], n)]
                    .into_iter()
                    .filter(|(lo, hi)| hi > lo)
                    .map(|(lo, hi)| (format!("{} [{lo}, {hi})", t.name), trial_piece(t.trajectory, t.wrench, lo, hi)))
                    .collect();
                let train: Vec<SessionTrial> = rest
                    .iter()
                    .map(|(name, (f, w))| SessionTrial { name, trajectory: f, wrench: w, weight: t.weight })
                    .collect();
                let within =
                    |e: Error| Error::invalid(format!("holdout block {} of {k} of {}", b + 1, t.name), e.to_string());
                let phi = prediction_parameters(&identify_session(model, &train, options).map_err(within)?);
                let (f, w) = &pieces[b];
                predictions.push(predict_unseen(model, &phi, baseline, &names[b], f, w, options).map_err(within)?);
                progress(b + 1, k);
            }
            let all: Vec<SessionTrial> = pieces
                .iter()
                .zip(&names)
                .map(|((f, w), name)| SessionTrial { name, trajectory: f, wrench: w, weight: t.weight })
                .collect();
            measurement_floor(model, &all, options)
        }
    }
    .map_err(|e| e.to_string());
    let pooled = PooledFigures::pool(&predictions)?;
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
/// offsets: a body predicts without them) and its own in-sample prediction scored like any body. Plate errors, the
/// kinematics' noise that passes the processing and the filters' distortion are in every body's figure alike and
/// no body can explain them; the floor estimates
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
