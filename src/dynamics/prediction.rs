//! Prediction of a trial the identification did not see: **the one path** behind `identify --validate`,
//! `identify --holdout`, `reconstruct --wrench`, the reports, `eval` and Python's `Identification.predict_trial`.
//!
//! ## What is compared, and why this way
//! An identified body is judged by the wrench it predicts for a trial against the plates' measurement. Positions
//! measured without their derivatives must be smoothed before they are differentiated twice; whatever noise the
//! smoothing lets through is amplified by ω² in the accelerations and reaches the predicted wrench, and above the
//! movement's content the plates carry their own noise. Neither is the body's error. So the unseen trial goes
//! through **the processing its identification would have given it** ([`super::session::prepared_kinematics`]):
//! - the kinematics cutoff chosen by the session's rule for that trial (with a prior: the cutoff of a grid at
//!   which the prior's body — not the identified one, so that every body is judged on the same kinematics — best
//!   explains the wrench; without: Winter's residual analysis of the positions), or the one stated;
//! - the predicted and the measured wrench through the same zero-phase parallel filter (the session's
//!   `fc_reg`, ≤ the kinematics cutoff): `filt(YΦ) − filt(F) = filt(YΦ − F)`, so a body that explains the wrench
//!   exactly is scored 0 whatever the cutoffs;
//! - the ends spoilt by the differentiation's transient left out.
//!
//! Every body given (the identified one and the baseline: the prior, the tables scaled to the subject, a lab's own
//! model) is scored on the same samples of the same processed kinematics and measured wrench, so their ratio is
//! the identification's gain. With [`Cutoff::Off`](super::session::Cutoff::Off) for both cutoffs the data are
//! compared as given (derivatives missing from the file are those computed when it was read).
//!
//! ## Assumptions
//! The measured wrench is the ground-on-body wrench (N, N·m, world axes, about the world origin) on the trajectory's
//! time stamps; the plates' offset in an unseen trial is unknown (the raw figure keeps it; the offset-free figure
//! removes each channel's mean difference, which also removes a body's constant error there, e.g. a total-mass
//! error on fz).

use super::identify::{CHANNELS, ChannelStats, channel_stats};
use super::session::{SessionOptions, predict_standard, prepared_kinematics};
use crate::io::csv::{DerivativeSource, TrajectoryFile, WrenchSeries};
use crate::model::Model;
use crate::signal::{BandType, Padding, butter, sosfiltfilt};
use crate::{Error, Result};
use nalgebra::DVector;

/// The processing an unseen trial was given (the same for every body scored on it).
#[derive(Clone, Debug, PartialEq)]
pub struct Processing {
    /// The trial's sample rate, Hz.
    pub rate_hz: f64,
    /// Cutoff of the positions before differentiation, Hz; `None`: the kinematics used as read.
    pub kinematics_cutoff_hz: Option<f64>,
    /// Whether the file held the velocities and accelerations (then positions are not smoothed by the rule).
    pub derivatives_read: bool,
    /// Cutoff of the parallel filter applied to the predicted and the measured wrench, Hz; `None`: unfiltered.
    pub wrench_cutoff_hz: Option<f64>,
    /// Order of the Butterworth design, applied forward and backward (zero phase; twice the order in effect).
    pub filter_order: usize,
    /// Samples left out at each end (the differentiation's transient).
    pub trimmed: usize,
}

impl Processing {
    /// One sentence saying what was done, for captions and terminal output.
    pub fn describe(&self) -> String {
        let kin = match (self.kinematics_cutoff_hz, self.derivatives_read) {
            (Some(f), _) => format!(
                "positions low-passed at {f:.2} Hz (zero-phase Butterworth, order {}) and differentiated",
                self.filter_order
            ),
            (None, true) => "positions, velocities and accelerations as read from the file".to_string(),
            (None, false) => {
                "no kinematics filter: derivatives as computed when the file was read (--no-filter)".to_string()
            }
        };
        let wrench = match self.wrench_cutoff_hz {
            Some(f) => format!("predicted and measured wrench through the same zero-phase low-pass at {f:.2} Hz"),
            None => "predicted and measured wrench unfiltered".to_string(),
        };
        format!("{kin}; {wrench}; {} samples left out at each end ({:.0} Hz)", self.trimmed, self.rate_hz)
    }
}

/// One body's figures on an unseen trial.
#[derive(Clone, Debug)]
pub struct BodyFigures {
    /// Per channel against the processed measurement as it is (the unknown plate offset included).
    pub raw: Vec<ChannelStats>,
    /// Per channel with each channel's mean difference removed.
    pub offset_free: Vec<ChannelStats>,
}

/// An unseen trial predicted by the identified body and, when given, the baseline body, on one processing.
#[derive(Clone, Debug)]
pub struct UnseenPrediction {
    pub name: String,
    pub processing: Processing,
    /// Times of the compared samples, s.
    pub time: Vec<f64>,
    /// Processed measured wrench, N and N·m (world axes, about the origin).
    pub measured: Vec<[f64; 6]>,
    /// Processed wrench the identified body predicts.
    pub identified: Vec<[f64; 6]>,
    /// Processed wrench the baseline body predicts.
    pub baseline: Option<Vec<[f64; 6]>>,
    /// The processed configuration of each kept sample, `nq` per sample (row-major).
    pub configurations: Vec<f64>,
    pub identified_figures: BodyFigures,
    pub baseline_figures: Option<BodyFigures>,
}

impl UnseenPrediction {
    /// Samples compared.
    pub fn samples(&self) -> usize {
        self.time.len()
    }

    /// Per channel, the identified body's raw RMS over the baseline's (< 1: identification helped).
    pub fn ratio(&self) -> Option<[f64; 6]> {
        let b = self.baseline_figures.as_ref()?;
        Some(std::array::from_fn(|c| self.identified_figures.raw[c].rms / b.raw[c].rms))
    }
}

/// Per-channel figures pooled over several unseen trials (every compared sample weighs the same).
#[derive(Clone, Debug)]
pub struct PooledFigures {
    pub trials: usize,
    pub samples: usize,
    pub identified: BodyFigures,
    pub baseline: Option<BodyFigures>,
}

impl PooledFigures {
    /// Pools `predictions` (at least one); the baseline is pooled when every trial has one.
    ///
    /// # Errors
    /// No prediction.
    pub fn pool(predictions: &[UnseenPrediction]) -> Result<Self> {
        if predictions.is_empty() {
            return Err(Error::invalid("unseen predictions", "nothing to pool"));
        }
        let measured: Vec<[f64; 6]> = predictions.iter().flat_map(|p| p.measured.iter().copied()).collect();
        let identified: Vec<[f64; 6]> = predictions.iter().flat_map(|p| p.identified.iter().copied()).collect();
        let baseline: Option<Vec<[f64; 6]>> = predictions
            .iter()
            .map(|p| p.baseline.as_ref())
            .collect::<Option<Vec<_>>>()
            .map(|v| v.into_iter().flatten().copied().collect());
        // The offset-free figure removes each trial's own mean difference (each trial has its plate offset).
        let offset_free = |body: &dyn Fn(&UnseenPrediction) -> &Vec<[f64; 6]>| -> Vec<[f64; 6]> {
            predictions.iter().flat_map(|p| shifted(&p.measured, body(p))).collect()
        };
        let m = to_vector(&measured);
        let identified_figures = BodyFigures {
            raw: channel_stats(&m, &to_vector(&identified)),
            offset_free: channel_stats(&m, &to_vector(&offset_free(&|p| &p.identified))),
        };
        let baseline_figures = baseline.map(|b| BodyFigures {
            raw: channel_stats(&m, &to_vector(&b)),
            offset_free: channel_stats(&m, &to_vector(&offset_free(&|p| p.baseline.as_ref().expect("checked")))),
        });
        Ok(PooledFigures {
            trials: predictions.len(),
            samples: measured.len(),
            identified: identified_figures,
            baseline: baseline_figures,
        })
    }

    /// Per channel, the identified body's raw RMS over the baseline's.
    pub fn ratio(&self) -> Option<[f64; 6]> {
        let b = self.baseline.as_ref()?;
        Some(std::array::from_fn(|c| self.identified.raw[c].rms / b.raw[c].rms))
    }
}

fn to_vector(v: &[[f64; 6]]) -> DVector<f64> {
    DVector::from_iterator(6 * v.len(), v.iter().flat_map(|w| w.iter().copied()))
}

/// `predicted` with each channel shifted by its mean difference from `measured`.
fn shifted(measured: &[[f64; 6]], predicted: &[[f64; 6]]) -> Vec<[f64; 6]> {
    let n = measured.len().max(1) as f64;
    let mean: [f64; 6] =
        std::array::from_fn(|c| measured.iter().zip(predicted).map(|(m, p)| m[c] - p[c]).sum::<f64>() / n);
    predicted.iter().map(|p| std::array::from_fn(|c| p[c] + mean[c])).collect()
}

fn figures(measured: &[[f64; 6]], predicted: &[[f64; 6]]) -> BodyFigures {
    let m = to_vector(measured);
    BodyFigures {
        raw: channel_stats(&m, &to_vector(predicted)),
        offset_free: channel_stats(&m, &to_vector(&shifted(measured, predicted))),
    }
}

/// Predicts the unseen trial (`name`, its trajectory file and measured wrench) with the standard parameters
/// `phi` (the identified body, [`super::ParameterLayout`] order) and, when given, `baseline` (the prior or the
/// tables), on the processing `options` give it (module docs): the kinematics cutoff and the parallel filter by
/// the session's rule for this trial, or as stated there.
///
/// # Errors
/// Parameter vectors of the wrong length; those of [`prepared_kinematics`] (times that disagree, a non-uniform
/// rate, too few samples) and of the filter design.
pub fn predict_unseen(
    model: &Model,
    phi: &[f64],
    baseline: Option<&[f64]>,
    name: &str,
    file: &TrajectoryFile,
    wrench: &WrenchSeries,
    options: &SessionOptions,
) -> Result<UnseenPrediction> {
    let prepared = prepared_kinematics(model, file, wrench, name, options)?;
    let n = prepared.trajectory.len();
    let mut measured = wrench.values.clone();
    let mut identified = predict_standard(model, &prepared.trajectory, phi, &options.gravity, options.threads)?.values;
    let mut base = match baseline {
        Some(b) => Some(predict_standard(model, &prepared.trajectory, b, &options.gravity, options.threads)?.values),
        None => None,
    };
    if let Some(fc) = prepared.fc_reg {
        let sos = butter(options.filter_order, BandType::Lowpass(fc), prepared.fs)?;
        let mut series: Vec<&mut Vec<[f64; 6]>> = vec![&mut measured, &mut identified];
        if let Some(b) = base.as_mut() {
            series.push(b);
        }
        for s in series {
            for c in 0..6 {
                let x: Vec<f64> = s.iter().map(|v| v[c]).collect();
                let y = sosfiltfilt(&sos, &x, Padding::Scipy)
                    .map_err(|e| Error::invalid(format!("trial {name}, channel {}", CHANNELS[c]), e.to_string()))?;
                for (v, yi) in s.iter_mut().zip(y) {
                    v[c] = yi;
                }
            }
        }
    }
    let keep = prepared.edge..n - prepared.edge;
    let measured = measured[keep.clone()].to_vec();
    let identified = identified[keep.clone()].to_vec();
    let base = base.map(|b| b[keep.clone()].to_vec());
    let identified_figures = figures(&measured, &identified);
    let baseline_figures = base.as_ref().map(|b| figures(&measured, b));
    Ok(UnseenPrediction {
        name: name.to_string(),
        processing: Processing {
            rate_hz: prepared.fs,
            kinematics_cutoff_hz: prepared.fc_kin,
            derivatives_read: file.velocities == DerivativeSource::Read && file.accelerations == DerivativeSource::Read,
            wrench_cutoff_hz: prepared.fc_reg,
            filter_order: options.filter_order,
            trimmed: prepared.edge,
        },
        time: prepared.trajectory.time[keep.clone()].to_vec(),
        configurations: prepared.trajectory.q[keep.start * model.nq()..keep.end * model.nq()].to_vec(),
        measured,
        identified,
        baseline: base,
        identified_figures,
        baseline_figures,
    })
}
