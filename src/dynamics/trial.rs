//! Identification of one recorded trial (a trajectory and the wrench measured with it), with parallel filtering
//! and validation on other trials: what `dynid identify` runs.
//!
//! ## Parallel filtering
//! Measured kinematics are noisy and their derivatives more so, which makes YB1 noisy. The standard remedy in
//! identification is to low-pass both sides of `YB1 · Φ = F` with the same filter: the positions are filtered
//! with a zero-phase Butterworth filter and differentiated (central differences of the filtered signal, so
//! q̇ and q̈ are exact derivatives of the filtered q), and the wrench is filtered with the same filter. Velocity
//! or acceleration columns given in the file are filtered likewise. The filter's edge transient spoils the ends,
//! so `3·fs/fc` samples are dropped at each end (with order 4 the transient is below 1e-4 of the signal after
//! 3/fc seconds) and counted in [`TrialResult::dropped_samples`].

use super::base::{BaseOptions, BaseParameters, base_parameters};
use super::identify::{ChannelStats, Identification, IdentifyOptions, channel_stats, identify};
use super::params::ParameterLayout;
use super::regressor::{default_threads, stack_base_regressor};
use crate::io::csv::{DerivativeSource, TrajectoryFile, WrenchSeries, check_same_times};
use crate::model::{JointKind, Model, Trajectory};
use crate::signal::{BandType, Padding, butter, derivative_fourth_order, sosfiltfilt};
use crate::{Error, Result};
use nalgebra::{DVector, Quaternion, Vector3};

/// The zero-phase low-pass applied to both the kinematics and the wrench.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParallelFilter {
    pub cutoff_hz: f64,
    pub order: usize,
}

impl Default for ParallelFilter {
    /// 6 Hz, order 4 (zero-phase): above the content of the slow whole-body movements dynid identifies from
    /// (calisthenics, gait: mostly below 3–5 Hz) and the cutoff most used for marker trajectories in
    /// biomechanics (Winter's residual analysis typically lands at 4–8 Hz).
    fn default() -> Self {
        ParallelFilter { cutoff_hz: 6.0, order: 4 }
    }
}

/// A trial: a trajectory file (with how its derivatives were obtained) and its wrench.
#[derive(Clone, Copy, Debug)]
pub struct Trial<'a> {
    pub name: &'a str,
    pub trajectory: &'a TrajectoryFile,
    pub wrench: &'a WrenchSeries,
}

#[derive(Clone, Debug)]
pub struct TrialOptions {
    pub gravity: Vector3<f64>,
    pub identify: IdentifyOptions,
    /// `None`: use the data as given.
    pub filter: Option<ParallelFilter>,
    pub threads: usize,
    pub base: BaseOptions,
}

impl Default for TrialOptions {
    fn default() -> Self {
        TrialOptions {
            gravity: super::regressor::GRAVITY,
            identify: IdentifyOptions::default(),
            filter: Some(ParallelFilter::default()),
            threads: default_threads(),
            base: BaseOptions::default(),
        }
    }
}

/// Prediction quality on a trial that was not used for identification.
#[derive(Clone, Debug)]
pub struct Validation {
    pub name: String,
    pub samples: usize,
    pub residual: Vec<ChannelStats>,
}

#[derive(Clone, Debug)]
pub struct TrialResult {
    pub identification: Identification,
    pub layout: ParameterLayout,
    pub base: BaseParameters,
    /// Samples dropped at the two ends because of the filter's transient (both ends together).
    pub dropped_samples: usize,
    pub filter: Option<ParallelFilter>,
    pub validation: Vec<Validation>,
}

/// A trial after filtering and trimming: the trajectory and the stacked wrench (6 per sample).
pub struct Prepared {
    pub trajectory: Trajectory,
    pub wrench: DVector<f64>,
    pub dropped: usize,
}

/// Largest relative deviation of a sample step from the median step that the zero-phase filters accept (they
/// are designed at the trial's one rate). Rounding jitter of the time column passes (times at 0.01 ms of a
/// 100 Hz trial: 0.2 %); a file that changes rate (100 → 120 Hz is 20 %) or drops a frame (100 %) does not.
pub const FILTER_RATE_TOLERANCE: f64 = 0.05;

/// The sample rate (Hz) of uniformly sampled times, for filtering: `what` names the series in errors.
///
/// # Errors
/// Fewer than two samples, times that do not increase, or a step that differs from the median step by more than
/// [`FILTER_RATE_TOLERANCE`] (mixed rates, dropped frames): the first such sample and its time are named.
pub fn uniform_sample_rate(time: &[f64], what: &str) -> Result<f64> {
    let n = time.len();
    if n < 2 || !(time[n - 1] > time[0]) {
        return Err(Error::invalid(what, "needs at least two samples with increasing time"));
    }
    // Against the median step, so that the sample named is where the rate changes.
    let mut steps: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
    let (_, &mut step, _) = steps.select_nth_unstable_by((n - 1) / 2, f64::total_cmp);
    if let Some(i) = (1..n).find(|&i| !((time[i] - time[i - 1] - step).abs() <= FILTER_RATE_TOLERANCE * step)) {
        return Err(Error::invalid(
            what,
            format!(
                "the sample rate is not uniform: the step from sample {} to sample {i} (t = {} s) is {} s, the median \
                 step {step} s ({:.1} Hz); mixed rates or dropped frames cannot be filtered: resample the trial to one \
                 rate first",
                i - 1,
                time[i],
                time[i] - time[i - 1],
                1.0 / step
            ),
        ));
    }
    Ok((n - 1) as f64 / (time[n - 1] - time[0]))
}

/// Filters and trims one trial (see the module docs); without a filter, stacks it as it is.
pub fn prepare(model: &Model, trial: &Trial, filter: Option<ParallelFilter>) -> Result<Prepared> {
    let traj = &trial.trajectory.trajectory;
    traj.check(model)?;
    trial.wrench.check()?;
    check_same_times(
        &traj.time,
        &trial.wrench.time,
        &format!("trajectory of {}", trial.name),
        &format!("wrench of {}", trial.name),
    )?;
    let n = traj.len();
    let Some(f) = filter else {
        let wrench = DVector::from_iterator(6 * n, trial.wrench.values.iter().flat_map(|w| w.iter().copied()));
        return Ok(Prepared { trajectory: traj.clone(), wrench, dropped: 0 });
    };
    let fs = uniform_sample_rate(&traj.time, &format!("trial {}", trial.name))?;
    let sos = butter(f.order, BandType::Lowpass(f.cutoff_hz), fs)?;
    let edge = ((3.0 * fs / f.cutoff_hz).ceil() as usize).min(n);
    if n <= 2 * edge + 1 {
        return Err(Error::invalid(
            format!("trial {}", trial.name),
            format!(
                "{n} samples at {fs:.1} Hz are too few for a {} Hz filter, which spoils {edge} samples at each end",
                f.cutoff_hz
            ),
        ));
    }
    let smooth = smooth_kinematics(model, trial.trajectory, f)?;
    let filt = |x: &[f64]| sosfiltfilt(&sos, x, Padding::Scipy);
    let (nq, nv) = (model.nq(), model.nv());
    let (q, v, a) = (&smooth.q, &smooth.v, &smooth.a);
    let mut wrench = DVector::zeros(6 * (n - 2 * edge));
    for c in 0..6 {
        let w = filt(&trial.wrench.values.iter().map(|x| x[c]).collect::<Vec<_>>())?;
        for i in edge..n - edge {
            wrench[6 * (i - edge) + c] = w[i];
        }
    }
    let mut out = Trajectory::new(model);
    for i in edge..n - edge {
        out.push(traj.time[i], &q[i * nq..(i + 1) * nq], &v[i * nv..(i + 1) * nv], &a[i * nv..(i + 1) * nv])?;
    }
    Ok(Prepared { trajectory: out, wrench, dropped: 2 * edge })
}

/// The trajectory of `file` low-passed by `filter` (zero-phase) and differentiated: positions filtered, then
/// q̇ and q̈ as fourth-order central differences of the filtered signal ([`derivative_fourth_order`]), or, for
/// derivative columns read from the file, those columns filtered likewise. The quaternion of a free-flyer is made
/// sign-continuous, filtered component-wise and renormalised; ω = 2 vec(q̇ ⊗ q̄) in world axes. No sample is
/// dropped: the ends carry the filter's transient (callers trim them).
pub fn smooth_kinematics(model: &Model, file: &TrajectoryFile, filter: ParallelFilter) -> Result<Trajectory> {
    let traj = &file.trajectory;
    traj.check(model)?;
    let n = traj.len();
    let fs = uniform_sample_rate(&traj.time, "trajectory")?;
    let sos = butter(filter.order, BandType::Lowpass(filter.cutoff_hz), fs)?;
    let filt = |x: &[f64]| sosfiltfilt(&sos, x, Padding::Scipy);
    let column = |data: &[f64], width: usize, k: usize| -> Vec<f64> { (0..n).map(|i| data[i * width + k]).collect() };
    let (nq, nv) = (model.nq(), model.nv());
    let dt = 1.0 / fs;
    let mut q = traj.q.clone();
    let mut v = vec![0.0; n * nv];
    let mut a = vec![0.0; n * nv];
    for joint in model.joints() {
        let (iq, iv) = (joint.q_index, joint.v_index);
        let scalars = match &joint.kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => 1,
            JointKind::Function(f) => f.coordinates.len(),
            JointKind::Fixed | JointKind::FreeFlyer => 0,
        };
        // Scalar coordinates (v = q̇): each filtered and differentiated on its own.
        for k in 0..scalars {
            let (iq, iv) = (iq + k, iv + k);
            let qf = filt(&column(&traj.q, nq, iq))?;
            let vf = match file.velocities {
                DerivativeSource::Read => filt(&column(&traj.v, nv, iv))?,
                DerivativeSource::Differentiated => derivative_fourth_order(&qf, dt)?,
            };
            let af = match file.accelerations {
                DerivativeSource::Read => filt(&column(&traj.a, nv, iv))?,
                DerivativeSource::Differentiated => derivative_fourth_order(&vf, dt)?,
            };
            for i in 0..n {
                q[i * nq + iq] = qf[i];
                v[i * nv + iv] = vf[i];
                a[i * nv + iv] = af[i];
            }
        }
        match joint.kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } | JointKind::Function(_) => {}
            JointKind::FreeFlyer => {
                let mut pos = Vec::new();
                for k in 0..3 {
                    pos.push(filt(&column(&traj.q, nq, iq + k))?);
                }
                // Sign-continuous quaternion, filtered component-wise and renormalised.
                let mut quat: Vec<[f64; 4]> =
                    (0..n).map(|i| [0, 1, 2, 3].map(|k| traj.q[i * nq + iq + 3 + k])).collect();
                for i in 1..n {
                    let dot: f64 = (0..4).map(|k| quat[i][k] * quat[i - 1][k]).sum();
                    if dot < 0.0 {
                        quat[i] = quat[i].map(|x| -x);
                    }
                }
                let mut comps = Vec::new();
                for k in 0..4 {
                    comps.push(filt(&quat.iter().map(|c| c[k]).collect::<Vec<_>>())?);
                }
                let unit: Vec<Quaternion<f64>> = (0..n)
                    .map(|i| Quaternion::new(comps[0][i], comps[1][i], comps[2][i], comps[3][i]).normalize())
                    .collect();
                let dq: Vec<Vec<f64>> = (0..4)
                    .map(|k| {
                        derivative_fourth_order(&unit.iter().map(|u| u.coords[[3, 0, 1, 2][k]]).collect::<Vec<_>>(), dt)
                    })
                    .collect::<Result<_>>()?;
                let mut lin_v = Vec::new();
                for k in 0..3 {
                    lin_v.push(match file.velocities {
                        DerivativeSource::Read => filt(&column(&traj.v, nv, iv + k))?,
                        DerivativeSource::Differentiated => derivative_fourth_order(&pos[k], dt)?,
                    });
                }
                // ω (world) = 2 vec(q̇ ⊗ q̄).
                let mut omega = vec![vec![0.0; n]; 3];
                for i in 0..n {
                    let qdot = Quaternion::new(dq[0][i], dq[1][i], dq[2][i], dq[3][i]);
                    let w = (qdot * unit[i].conjugate()).imag() * 2.0;
                    for k in 0..3 {
                        omega[k][i] = w[k];
                    }
                }
                if file.velocities == DerivativeSource::Read {
                    for k in 0..3 {
                        omega[k] = filt(&column(&traj.v, nv, iv + 3 + k))?;
                    }
                }
                for i in 0..n {
                    for k in 0..3 {
                        q[i * nq + iq + k] = pos[k][i];
                        v[i * nv + iv + k] = lin_v[k][i];
                        v[i * nv + iv + 3 + k] = omega[k][i];
                    }
                    let u = unit[i];
                    q[i * nq + iq + 3..i * nq + iq + 7].copy_from_slice(&[u.w, u.i, u.j, u.k]);
                }
                for k in 0..6 {
                    let src = if k < 3 { &lin_v[k] } else { &omega[k - 3] };
                    let acc = match file.accelerations {
                        DerivativeSource::Read => filt(&column(&traj.a, nv, iv + k))?,
                        DerivativeSource::Differentiated => derivative_fourth_order(src, dt)?,
                    };
                    for i in 0..n {
                        a[i * nv + iv + k] = acc[i];
                    }
                }
            }
            JointKind::Fixed => {}
        }
    }
    let mut out = Trajectory::new(model);
    for i in 0..n {
        out.push(traj.time[i], &q[i * nq..(i + 1) * nq], &v[i * nv..(i + 1) * nv], &a[i * nv..(i + 1) * nv])?;
    }
    Ok(out)
}

/// Identifies `model`'s parameters from `trial` and predicts each of `validation`.
pub fn identify_trial(
    model: &Model,
    trial: &Trial,
    validation: &[Trial],
    options: &TrialOptions,
) -> Result<TrialResult> {
    let layout = ParameterLayout::new(model)?;
    let base = base_parameters(model, &layout, &options.gravity, &options.base)?;
    let prepared = prepare(model, trial, options.filter)?;
    let y = stack_base_regressor(model, &layout, &prepared.trajectory, &options.gravity, options.threads)?;
    let identification = identify(&y, &prepared.wrench, &layout, &base, &options.identify)?;
    let mut validations = Vec::new();
    for v in validation {
        let p = prepare(model, v, options.filter)?;
        let yv = base.select_columns(&stack_base_regressor(
            model,
            &layout,
            &p.trajectory,
            &options.gravity,
            options.threads,
        )?);
        let predicted = yv * DVector::from_column_slice(&identification.base_values);
        validations.push(Validation {
            name: v.name.to_string(),
            samples: p.trajectory.len(),
            residual: channel_stats(&p.wrench, &predicted),
        });
    }
    Ok(TrialResult {
        identification,
        layout,
        base,
        dropped_samples: prepared.dropped,
        filter: options.filter,
        validation: validations,
    })
}

/// The wrench predicted for `trajectory` by base-parameter values identified on the same model, given the
/// standard parameters that represent each base parameter (their names, as in the identification JSON).
pub fn predict_wrench(
    model: &Model,
    trajectory: &Trajectory,
    base_columns: &[String],
    values: &[f64],
    gravity: &Vector3<f64>,
) -> Result<WrenchSeries> {
    if base_columns.len() != values.len() {
        return Err(Error::shape("base parameter columns and values", base_columns.len(), values.len()));
    }
    let layout = ParameterLayout::new(model)?;
    let names = layout.names();
    let cols: Vec<usize> = base_columns
        .iter()
        .map(|c| {
            names.iter().position(|n| n == c).ok_or_else(|| Error::Model {
                model: model.name().to_string(),
                message: format!("the parameters name {c:?}, which is not a parameter of this model"),
            })
        })
        .collect::<Result<_>>()?;
    let y = stack_base_regressor(model, &layout, trajectory, gravity, default_threads())?.select_columns(&cols);
    let f = y * DVector::from_column_slice(values);
    Ok(WrenchSeries {
        time: trajectory.time.clone(),
        values: (0..trajectory.len()).map(|i| [0, 1, 2, 3, 4, 5].map(|c| f[6 * i + c])).collect(),
    })
}
