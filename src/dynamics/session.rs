//! Identification of a subject from a whole session of trials: the estimator behind `dynid identify --trials`.
//!
//! ## Model and assumptions
//! For every trial t, wrench channel c (fx … mz) and sample i,
//! `F_tc(i) = Y_c(q, q̇, q̈)(i) · Φ + o_tc + d_tc τ_t(i) + e_tc(i)`:
//! - Φ: the standard parameters of every body (10 per body, [`ParameterLayout`] order), the same in all trials;
//! - `o_tc`, `d_tc`: the plates' offset and linear drift in that trial and channel (nuisance parameters,
//!   [`Offsets`]), τ the trial's time rescaled to [−1, 1]; a priori `N(0, σ_o,c²)` ([`SessionOptions::offset_sd`]);
//! - `e_tc`: noise after decimation, `N(0, σ_tc²)` with one unknown variance per trial and channel
//!   ([`NoiseModel::PerTrial`], the default; leaning on the channel's pooled variance with
//!   [`NOISE_POOLING_ROWS`] pseudo-rows) or per channel ([`NoiseModel::PerChannel`]), AR(1)-correlated within a
//!   trial (lag-1 ρ estimated from the residuals; the weights use σ²(1 + ρ)/(1 − ρ)). Errors of the kinematics are
//!   part of it: a trial whose kinematics explain its wrench badly gets a larger σ_tc of its own;
//! - trials are independent clusters: the scatter of the trials' scores `s_t = Y_tᵀ W_t e_t` is compared with
//!   what the noise model gives them (`Σ_t s_tᵀ H⁻¹ s_t` against γ, the number of parameters the data determine),
//!   and the data's precision is divided by that overdispersion when it exceeds 1
//!   ([`SessionResult::data_tempering`]; a quasi-likelihood dispersion, as a cluster-robust sandwich would give
//!   it in one number). Kinematics in error the same way along a trial — a borrowed repetition — make the
//!   scores scatter tens of times more than white noise would, and the estimate moves back toward the prior;
//!   measured own motion capture gives a dispersion of 1;
//! - an error of the kinematics common to **all** trials (every repetition borrowed from one database subject
//!   who moves differently, one set of IMUs on one model) is not seen in their scatter and does not average out
//!   over them. Its variance is assumed [`SHARED_KINEMATIC_ERROR`] (= 1) times the part that varies between
//!   trials: with D the overdispersion and n the trials, the data are tempered by `1 / (D + c n (D − 1)⁺)`
//!   instead of `1 / D` (the design effect of one cluster holding all n trials; `(D − 1)⁺` counts D only beyond
//!   [`DISPERSION_NOISE_Z`] = 2 of its sampling spread `√(2/γ)`). Kinematics that explain the wrench as the
//!   noise model says (own motion capture: D = 1) are not tempered; borrowed ones (D ≈ 30–70 on the synthetic
//!   lab) are tempered about n times more than by their dispersion alone, leaving the tables nearly as they are;
//! - the dispersion can only lower the data's weight: an error the trials share is invisible to it, so it cannot
//!   certify kinematics better than they are. A kinematic source whose accuracy was measured (on a subject with
//!   motion capture, `docs/identification.md`, "The data weight of borrowed kinematics") states the most its
//!   data may weigh, [`SessionOptions::max_data_weight`] (1 by default: no bound); the dispersion's tempering is
//!   held at or below it ([`SessionResult::data_weight_bounded`]);
//! - prior–data conflict: the tables' published spreads are trusted over the kinematics. Under the model the
//!   estimate's distance from the prior mean in the prior's metric, `m² = ‖L₀⁻¹(Φ̂ − Φ₀)‖²`, has expectation
//!   `γ = p − tr(Σ₀⁻¹ Σ_post)` and a standard deviation of at most `√(2γ)`; when it exceeds
//!   `γ (1 + z √(2/γ))` ([`PRIOR_CONFLICT_Z`] = 1) the data are tempered further until it does not
//!   ([`SessionResult::conflict_tempering`]); it is evaluated once the noise variances, their correlation and
//!   the dispersion have settled, with them held (the conflict's pull toward the tables is not the data's misfit).
//!   A subject truly further from the tables than the published spreads (an athlete, an amputee) is therefore
//!   pulled toward them: widen the prior (`--prior-spread`) for such subjects. When the directions that carry the
//!   distance are those the data determine best, tempering hardly shortens it and the data are tempered far
//!   (own motion capture of one synthetic subject: 0.001) — so it is meant for kinematics that are not the
//!   subject's own ([`SessionOptions::prior_conflict`]; `dynid identify` leaves it off by default);
//! - optionally ([`SessionOptions::kinematic_offsets`], none by default), a constant error δ_j of listed joints'
//!   measured angles shared by **every** trial, a priori `N(0, sd_j²)`: the rows gain `G δ` with `G = ∂F/∂q` of
//!   the prior's body at the measured kinematics (first order in δ; velocities and accelerations do not move with
//!   a constant offset), filtered and decimated like Y; δ is estimated with Φ and marginalised (Φ's σ is the
//!   [Φ, δ] posterior's Φ block; the prior–data conflict looks at Φ alone; [`SessionResult::kinematic_offsets`]);
//! - prior: Φ ~ N(Φ₀, Σ₀) from the anthropometric tables and their published spreads ([`super::prior`]); the
//!   weighed body mass, when given, is one more measurement `Σ m_b = M ± σ_M`.
//!
//! The estimate is the maximum a posteriori over **physically consistent** bodies (positive mass, positive
//! definite pseudo-inertia, hence the triangle inequalities), with the noise variances at their evidence
//! maximising values (MacKay's fixed point `σ_c² = ‖e_c‖² / (n_c − γ_c)`, γ_c the number of parameters channel
//! c's data determine). Its σ is the Laplace approximation, the inverse of the posterior precision at the
//! unconstrained optimum; when the consistency constraints are active the reported σ is that of the
//! unconstrained posterior (it does not shrink for the constraint). Without a prior ([`Estimator::Ols`]) the
//! base parameters are fitted by least squares with flat offsets: the report's pseudo-inverse.
//!
//! ## The frame
//! Channels are per-axis quantities and moments are about a point, so the estimator works in the session frame
//! of [`super::session_frame`] (z up, x the root's mean heading, the origin on the floor under the feet): the
//! estimate does not depend on the lab's choice of world frame (`tests/properties.rs`). Per-channel results
//! (noise σ, correlation, residual statistics) are in that frame; offsets and drifts are reported in world axes.
//!
//! ## Exact parallel filtering and decimation (Gautier)
//! Positions measured without their derivatives are low-passed at `fc_kin` (zero-phase Butterworth) and
//! differentiated ([`super::trial::smooth_kinematics`]); derivatives read from the file are used as they are.
//! Then the **regressor's columns, the offset columns and the wrench** pass the same zero-phase low-pass at
//! `fc_reg ≤ fc_kin` and are decimated to about 2·fc_reg samples per second. The filter is linear, so
//! `filt(Y) Φ = filt(F)` holds exactly whenever `Y Φ = F` does: with exact kinematics and derivatives the answer
//! does not depend on the cutoffs. Decimation keeps the samples nearly independent, so that σ is not
//! √(fs / 2 fc) times too small. Cutoffs are chosen per trial from the data ([`Cutoff::Auto`]): the wrench's
//! movement content by Winter's residual analysis (the 99 %-power frequency for a channel without a noise tail),
//! at most [`MAX_MOVEMENT_CONTENT_HZ`]; with a prior, `fc_kin` is the cutoff of a grid, not below that content, at
//! which the prior's body explains the wrench best; without, the largest of Winter's choices on the positions;
//! `fc_reg` the lower of `fc_kin` and the wrench's content.
//!
//! ## Memory and numerics
//! Trials are processed one at a time, in segments of at most [`SessionOptions::segment_samples`] samples (the
//! parallel filter runs per segment: exact, as above); each channel's rows are folded into a (p+1) × (p+1)
//! triangular factor by Householder updates, after each trial's offset columns have been eliminated by
//! Householder reflections (their k rows kept, 2 × (p+1) numbers per trial and channel). Memory is O(p²) plus one
//! segment's regressor, whatever the number of samples; everything is orthogonal, so the conditioning is that of
//! the weighted regressor itself, not its square (no normal equations). The posterior is the QR of the stacked
//! factors (≈ 7p + 2·trials rows) and the prior's square-root rows.

use super::base::{BaseOptions, BaseParameters, base_parameters};
use super::identify::{CHANNELS, ChannelStats, Class, Identification, Method};
use super::params::{ParameterLayout, StandardParams};
use super::prior::GaussianPrior;
use super::regressor::{DynamicsWorkspace, GRAVITY, default_threads, stack_base_regressor};
use super::session_frame::SessionFrame;
use super::trial::{ParallelFilter, smooth_kinematics, uniform_sample_rate};
use crate::io::csv::{DerivativeSource, TrajectoryFile, WrenchSeries, check_same_times};
use crate::model::{JointKind, Model, Trajectory, forward_kinematics};
use crate::signal::{BandType, Padding, butter, sosfiltfilt};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};

/// A trial of a session.
#[derive(Clone, Copy, Debug)]
pub struct SessionTrial<'a> {
    pub name: &'a str,
    pub trajectory: &'a TrajectoryFile,
    pub wrench: &'a WrenchSeries,
    /// Relative weight (its rows are multiplied by √weight); 1 by default.
    pub weight: f64,
}

/// Which plate errors are estimated per trial and channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Offsets {
    None,
    /// A constant.
    Constant,
    /// A constant and a linear drift.
    Linear,
}

impl Offsets {
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "none" => Ok(Offsets::None),
            "constant" => Ok(Offsets::Constant),
            "linear" => Ok(Offsets::Linear),
            _ => Err(Error::invalid("offsets", format!("{s:?}: expected none, constant or linear"))),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Offsets::None => "none",
            Offsets::Constant => "constant",
            Offsets::Linear => "linear",
        }
    }
    fn columns(self) -> usize {
        match self {
            Offsets::None => 0,
            Offsets::Constant => 1,
            Offsets::Linear => 2,
        }
    }
}

/// A low-pass cutoff: chosen from the data, given, or no filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cutoff {
    Auto,
    Hz(f64),
    Off,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Estimator {
    /// MAP over physically consistent bodies under the anthropometric prior (needs a prior).
    Bayes,
    /// Least squares on the base parameters, flat offsets, equal channel weights.
    Ols,
}

/// A left/right pair tied by symmetry: the right body's parameters are the left's mirrored about the sagittal
/// plane ([`symmetric_pairs`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SymmetricPair {
    /// Indices in the [`ParameterLayout`]'s bodies.
    pub left: usize,
    pub right: usize,
    /// Per standard parameter: `φ_right[k] = mirror[k] · φ_left[k]` (±1).
    pub mirror: [f64; 10],
}

#[derive(Clone, Debug)]
pub struct SessionOptions {
    pub estimator: Estimator,
    pub prior: Option<GaussianPrior>,
    /// Left/right pairs whose parameters are tied (Bayes): each tie is a pseudo-measurement of `φ_r − M φ_l = 0`
    /// with σ 10⁻⁴ of the prior's σ for that parameter — as good as exact, and the factorisation stays well
    /// conditioned.
    pub symmetric: Vec<SymmetricPair>,
    /// The weighed body mass and its standard deviation, kg.
    pub measured_mass: Option<(f64, f64)>,
    pub offsets: Offsets,
    /// A-priori standard deviation of each channel's offset (and of its drift over half a trial): N, N·m.
    pub offset_sd: [f64; 6],
    pub kinematics_cutoff: Cutoff,
    pub regressor_cutoff: Cutoff,
    /// Order of the Butterworth design, applied forward and backward.
    pub filter_order: usize,
    /// Enforce physical consistency (Bayes only).
    pub consistent: bool,
    pub gravity: Vector3<f64>,
    pub threads: usize,
    pub base: BaseOptions,
    /// The longest stretch of samples whose regressor is held at once.
    pub segment_samples: usize,
    /// |value| below which a base parameter is classed negligible (kg, kg·m, kg·m²).
    pub negligible: f64,
    /// Correct the weights for the residuals' lag-1 correlation after decimation (default on).
    pub correlation: bool,
    /// Which rows share a noise variance (Bayes).
    pub noise: NoiseModel,
    /// Tempering of the data's precision (Bayes): the rows weigh `data_scale / σ²` (1: the plain posterior).
    pub data_scale: f64,
    /// Estimate the trials' overdispersion and temper the data by it (Bayes with [`NoiseModel::PerTrial`]).
    pub dispersion: bool,
    /// The most the data may weigh against the prior, in (0, 1] (Bayes): the tempering the dispersion estimates
    /// is held at or below it, and without the dispersion (one trial, or [`Self::dispersion`] off) the data weigh
    /// it. The stated accuracy of a kinematic source (module docs); 1 (the default): no bound. The prior–data
    /// conflict may temper further.
    pub max_data_weight: f64,
    /// Temper the data further when the estimate lies further from the prior than the prior's spread allows
    /// (Bayes; module docs): for kinematics that are not the subject's own (borrowed, IMU-reconstructed); on by
    /// default here and in the method, off by default in `dynid identify`.
    pub prior_conflict: bool,
    /// The variance of the kinematic error common to all trials, as a multiple of the part that varies between
    /// them (which the overdispersion measures); 0 treats the trials' kinematic errors as independent (module
    /// docs; default [`SHARED_KINEMATIC_ERROR`]). Applies with [`Self::dispersion`].
    pub shared_kinematic_error: f64,
    /// Errors of the kinematics that every trial shares, modelled explicitly: one constant offset per listed
    /// joint (rad, m), a priori `N(0, sd²)`, estimated with Φ and marginalised out of its posterior (Bayes only;
    /// module docs). Empty (the default): none.
    pub kinematic_offsets: Vec<KinematicOffset>,
    /// Errors of the kinematics that every trial shares and that grow with the motion: per listed joint an
    /// error `c · q_j(t)` of its angle (and `c · q̇_j`, `c · q̈_j` of its rates), `c ~ N(0, sd²)` (rad per rad) —
    /// skin or a strap moving with the tissue the same way in every repetition. Estimated with Φ and marginalised
    /// as [`Self::kinematic_offsets`] are (module docs). Empty (the default): none.
    pub kinematic_gains: Vec<KinematicOffset>,
    /// The kinematic source's time-varying error (errors-in-variables, module docs): propagated through the prior
    /// body's sensitivities into every trial's noise model. `None` (the default): the noise is the residuals'.
    pub kinematic_noise: Option<KinematicNoise>,
    /// The most iterations of the noise variances, correlation and tempering (Bayes; each a full posterior solve);
    /// the result warns when they stop before settling (a relative change below 10⁻³).
    pub max_noise_iterations: usize,
}

/// How much a session's data weigh against the prior: a user's choice that sets [`SessionOptions::dispersion`]
/// and [`SessionOptions::max_data_weight`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DataWeight {
    /// Estimated from the trials' dispersion, at most this (in (0, 1]; 1: no bound).
    AtMost(f64),
    /// Exactly this, the dispersion not estimated (in (0, 1]): to measure what a kinematic source's data are
    /// worth on a subject whose reference is known (docs/identification.md, "The data weight of borrowed
    /// kinematics"). The prior–data conflict may still temper further.
    Fixed(f64),
}

impl DataWeight {
    /// The weight's value, whichever kind.
    pub fn value(&self) -> f64 {
        match *self {
            DataWeight::AtMost(w) | DataWeight::Fixed(w) => w,
        }
    }

    /// A user's choice: `fixed` when given, else `AtMost(at_most)`, else `AtMost(default_max)`; a weight outside
    /// (0, 1] is refused, named as the user gave it (`names`: how the fixed and the bound are called, e.g. the
    /// CLI's flags).
    ///
    /// # Errors
    /// A weight that is not in (0, 1]; both a fixed weight and a bound.
    pub fn choose(fixed: Option<f64>, at_most: Option<f64>, default_max: f64, names: [&str; 2]) -> Result<Self> {
        let check = |name: &str, w: f64| {
            if w.is_finite() && w > 0.0 && w <= 1.0 {
                Ok(w)
            } else {
                Err(Error::invalid(
                    format!("{name} {w}"),
                    "must be in (0, 1] (the data's weight against the prior; 1: the plain posterior)",
                ))
            }
        };
        match (fixed, at_most) {
            (Some(_), Some(_)) => Err(Error::invalid(
                format!("{} and {}", names[0], names[1]),
                "give one: a fixed weight, or a bound on the estimated one",
            )),
            (Some(w), None) => Ok(DataWeight::Fixed(check(names[0], w)?)),
            (None, Some(w)) => Ok(DataWeight::AtMost(check(names[1], w)?)),
            (None, None) => Ok(DataWeight::AtMost(check(names[1], default_max)?)),
        }
    }

    /// Sets `options`' dispersion and bound (checked when the session is identified).
    pub fn apply(&self, options: &mut SessionOptions) {
        options.max_data_weight = self.value();
        options.dispersion = matches!(self, DataWeight::AtMost(_));
    }
}

/// A joint whose measured angle may carry a constant error common to every trial of a session (one IMU's
/// mounting on its segment, one database subject's way of holding a joint), with its a-priori size.
#[derive(Clone, Debug, PartialEq)]
pub struct KinematicOffset {
    /// A one-degree-of-freedom joint of the model.
    pub joint: String,
    /// A-priori standard deviation of the offset: rad (revolute), m (prismatic).
    pub sd: f64,
}

/// The time-varying part of a kinematic source's error (errors-in-variables, module docs): per joint the
/// standard deviations of its angle's, rate's and acceleration's errors after the session's smoothing, and one
/// correlation time for all.
#[derive(Clone, Debug, PartialEq)]
pub struct KinematicNoise {
    pub joints: Vec<JointNoise>,
    /// The error's correlation time τ, s (> 0): decimated rows Δt apart are taken as AR(1)-correlated with
    /// ρ = exp(−Δt/τ) (the weights use the variance times (1 + ρ)/(1 − ρ)).
    pub correlation_s: f64,
}

/// One joint's time-varying kinematic error ([`KinematicNoise`]), the three parts independent.
#[derive(Clone, Debug, PartialEq)]
pub struct JointNoise {
    /// A one-degree-of-freedom joint of the model.
    pub joint: String,
    /// σ of the angle's error (rad; m for prismatic), its rate's (rad/s) and its acceleration's (rad/s²).
    pub sd: [f64; 3],
}

/// The estimate of one [`KinematicOffset`].
#[derive(Clone, Debug, PartialEq)]
pub struct OffsetEstimate {
    pub joint: String,
    /// Posterior mean and σ, rad (revolute) or m (prismatic).
    pub value: f64,
    pub sd: f64,
    pub prior_sd: f64,
}

/// Which rows share one noise variance (and one lag-1 correlation) in the Bayesian estimator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoiseModel {
    /// One per channel, shared by all trials.
    PerChannel,
    /// One per trial and channel, leaning on the channel's pooled value with [`NOISE_POOLING_ROWS`] rows: a trial
    /// whose kinematics explain its wrench badly (a borrowed repetition performed differently, a poor alignment)
    /// weighs what its own residual says, instead of setting the weight of every trial.
    PerTrial,
}

impl Default for SessionOptions {
    fn default() -> Self {
        SessionOptions {
            estimator: Estimator::Bayes,
            prior: None,
            symmetric: Vec::new(),
            measured_mass: None,
            offsets: Offsets::Constant,
            offset_sd: DEFAULT_OFFSET_SD,
            kinematics_cutoff: Cutoff::Auto,
            regressor_cutoff: Cutoff::Auto,
            filter_order: 4,
            consistent: true,
            gravity: GRAVITY,
            threads: default_threads(),
            base: BaseOptions::default(),
            segment_samples: 4096,
            negligible: 1e-4,
            correlation: true,
            noise: NoiseModel::PerTrial,
            data_scale: 1.0,
            dispersion: true,
            max_data_weight: 1.0,
            prior_conflict: true,
            shared_kinematic_error: SHARED_KINEMATIC_ERROR,
            kinematic_offsets: Vec::new(),
            kinematic_gains: Vec::new(),
            kinematic_noise: None,
            max_noise_iterations: MAX_NOISE_ITERATIONS,
        }
    }
}

/// Default a-priori offset size per trial, summed over two plates: 3 N on forces and 1 N·m on moments about the
/// session origin (the floor under the feet, [`super::session_frame`]; session axes). A zeroed plate keeps a residual offset of about 1 N and drifts by up to about 2 N over a minute
/// (the figures documented on `sim::plates::PlateNoise`: amplifier zeroing residues, thermal zero shift); two
/// plates add in quadrature (≈ 2.4 N); the moment about the world origin adds the force offset times the plate's
/// distance from the origin (a few tenths of a metre) to the plates' own 0.25–0.5 N·m. A lab with other plates
/// sets `--offset-sigma`.
pub const DEFAULT_OFFSET_SD: [f64; 6] = [3.0, 3.0, 3.0, 1.0, 1.0, 1.0];

/// What was done to one trial.
#[derive(Clone, Debug)]
pub struct TrialSummary {
    pub name: String,
    pub samples: usize,
    /// Samples dropped at the two ends (filter transient of differentiated kinematics).
    pub dropped: usize,
    /// Rows per channel after decimation.
    pub rows: usize,
    pub rate_hz: f64,
    /// `None`: derivatives read from the file, positions not filtered.
    pub kinematics_cutoff_hz: Option<f64>,
    pub regressor_cutoff_hz: Option<f64>,
    pub decimation: usize,
    /// Estimated offset per channel (N, N·m), and drift coefficient (the change from the trial's middle to its
    /// end) when estimated.
    pub offset: [f64; 6],
    pub drift: Option<[f64; 6]>,
    /// The noise standard deviation of each channel in this trial (N, N·m per decimated row; Bayes): its own
    /// with [`NoiseModel::PerTrial`], the channel's with [`NoiseModel::PerChannel`].
    pub noise_sd: [f64; 6],
    /// The lag-1 correlation of its decimated residuals per channel (Bayes, with the correlation correction).
    pub residual_correlation: [f64; 6],
}

/// One body's identified quantities, their σ and the prior's.
#[derive(Clone, Debug)]
pub struct Segment {
    pub body: String,
    pub mass: f64,
    pub mass_sd: f64,
    /// Centre of mass, body frame, m.
    pub com: Vector3<f64>,
    pub com_sd: Vector3<f64>,
    /// Inertia about the centre of mass, body axes: XX, YY, ZZ, YZ, XZ, XY (kg·m²).
    pub inertia: [f64; 6],
    pub inertia_sd: [f64; 6],
    pub prior_mass: f64,
    pub prior_mass_sd: f64,
    pub prior_com: Vector3<f64>,
    pub prior_com_sd: Vector3<f64>,
    pub prior_inertia: [f64; 6],
    pub prior_inertia_sd: [f64; 6],
    pub physically_consistent: bool,
}

#[derive(Clone, Debug)]
pub struct SessionResult {
    /// Base-parameter view (values, σ, classes, residual), as for one trial.
    pub identification: Identification,
    pub layout: ParameterLayout,
    pub base: BaseParameters,
    /// Posterior covariance of the standard parameters (Bayes), layout order.
    pub standard_cov: Option<DMatrix<f64>>,
    /// Covariance of the base parameters.
    pub base_cov: DMatrix<f64>,
    pub segments: Vec<Segment>,
    /// Estimated noise standard deviation per channel, N and N·m (per decimated sample).
    pub noise_sd: [f64; 6],
    /// Lag-1 correlation of the decimated residuals per channel; the weights use σ²(1 + ρ)/(1 − ρ).
    pub residual_correlation: [f64; 6],
    pub trials: Vec<TrialSummary>,
    pub estimator: Estimator,
    /// Noise-variance iterations run.
    pub iterations: usize,
    /// Whether the consistency constraint changed the unconstrained MAP.
    pub constraint_active: bool,
    /// The factor the data's precision was tempered by: 1 / the overdispersion of the trials' scores (1 when not
    /// estimated, or when the trials scatter no more than their noise model says).
    pub data_tempering: f64,
    /// The part of [`Self::data_tempering`] that the prior–data conflict added (1: none).
    pub conflict_tempering: f64,
    /// The trials' overdispersion D (module docs; 1 when not estimated or not above the noise model's).
    pub overdispersion: f64,
    /// Whether [`SessionOptions::max_data_weight`] held the data's weight below what the dispersion gave (false
    /// when the dispersion was not estimated: a fixed weight, one trial).
    pub data_weight_bounded: bool,
    /// The frame the estimator worked in ([`super::session_frame`]): the per-channel figures — [`Self::noise_sd`],
    /// [`Self::residual_correlation`], the trials' `noise_sd` and `residual_correlation`, the identification's
    /// residual statistics — are in its axes, moments about its origin. The trials' offsets and drifts are
    /// reported back in world axes about the world origin.
    pub frame: SessionFrame,
    /// The shared kinematic offsets' estimates ([`SessionOptions::kinematic_offsets`], same order).
    pub kinematic_offsets: Vec<OffsetEstimate>,
    /// The shared proportional errors' estimates ([`SessionOptions::kinematic_gains`], same order; rad per rad).
    pub kinematic_gains: Vec<OffsetEstimate>,
    /// Per trial and channel, the wrench variance the kinematic source's time-varying error gives a decimated row
    /// ([`SessionOptions::kinematic_noise`], correlation included; N², (N·m)²; zeros without it).
    pub kinematic_variance: Vec<[f64; 6]>,
}

/// Channel data folded so far.
struct ChannelAcc {
    /// (p+1) × (p+1) upper-triangular factor of the rows [Y | F] (after offset elimination).
    r: DMatrix<f64>,
    rows: usize,
    sum: f64,
    sum_sq: f64,
}

/// The offset rows kept for one trial and channel: k × (k + p + 1), columns [N | Y | F].
struct NuisanceRows {
    top: DMatrix<f64>,
}

/// Folds the rows of `w` (m × n) into the upper-triangular `r` (n × n): afterwards `rᵀr` gains `wᵀw`.
/// Householder reflections over [r; w] column by column, using r's triangle (cost ≈ 2 m n²).
fn fold_rows(r: &mut DMatrix<f64>, w: &mut DMatrix<f64>) {
    let n = r.ncols();
    let m = w.nrows();
    if m == 0 {
        return;
    }
    for j in 0..n {
        let rjj = r[(j, j)];
        let wn2 = w.column(j).norm_squared();
        if wn2 == 0.0 {
            continue;
        }
        let alpha = (rjj * rjj + wn2).sqrt();
        let beta = if rjj > 0.0 { -alpha } else { alpha };
        let denom = rjj - beta;
        // v = [1; w_j / denom], τ = (β − r_jj) / β.
        let tau = (beta - rjj) / beta;
        {
            let mut col = w.column_mut(j);
            col /= denom;
        }
        for k in j + 1..n {
            let s = (r[(j, k)] + w.column(j).dot(&w.column(k))) * tau;
            r[(j, k)] -= s;
            let (vj, mut wk) = w.columns_range_pair_mut(j, k);
            wk.axpy(-s, &vj, 1.0);
        }
        r[(j, j)] = beta;
        w.column_mut(j).fill(0.0);
    }
}

/// Householder elimination of the first `k` columns of `b` (m × n): returns the k top rows of the reflected
/// matrix and leaves the other rows (whose first k columns are now zero) in `b`'s rows k.. .
fn eliminate_leading(b: &mut DMatrix<f64>, k: usize) -> DMatrix<f64> {
    let (m, n) = b.shape();
    for j in 0..k.min(m) {
        let x = b.view((j, j), (m - j, 1)).norm();
        if x == 0.0 {
            continue;
        }
        let x0 = b[(j, j)];
        let beta = if x0 > 0.0 { -x } else { x };
        let denom = x0 - beta;
        let tau = (beta - x0) / beta;
        for i in j + 1..m {
            b[(i, j)] /= denom;
        }
        for c in j + 1..n {
            let mut s = b[(j, c)];
            for i in j + 1..m {
                s += b[(i, j)] * b[(i, c)];
            }
            s *= tau;
            b[(j, c)] -= s;
            for i in j + 1..m {
                let vij = b[(i, j)];
                b[(i, c)] -= s * vij;
            }
        }
        b[(j, j)] = beta;
        for i in j + 1..m {
            b[(i, j)] = 0.0;
        }
    }
    b.rows(0, k.min(m)).into_owned()
}

/// Position channels that carry the motion: joint angles and the base position (the quaternion is left out).
fn position_channels(model: &Model, traj: &Trajectory) -> Vec<Vec<f64>> {
    let nq = model.nq();
    let n = traj.len();
    let mut out = Vec::new();
    for j in model.joints() {
        let idx: Vec<usize> = match &j.kind {
            JointKind::FreeFlyer => (0..3).map(|k| j.q_index + k).collect(),
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => vec![j.q_index],
            JointKind::Function(f) => (0..f.coordinates.len()).map(|k| j.q_index + k).collect(),
            JointKind::Fixed => vec![],
        };
        for k in idx {
            out.push((0..n).map(|i| traj.q[i * nq + k]).collect());
        }
    }
    out
}

/// The wrench (world axes, about the world origin) of standard parameters `phi` for one sample: each body's
/// Newton–Euler wrench from its motion, summed — one regressor row times Φ without forming the row.
#[allow(clippy::too_many_arguments)]
fn wrench_of_parameters(
    model: &Model,
    layout: &ParameterLayout,
    ws: &mut DynamicsWorkspace,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    phi: &[f64],
    gravity: &Vector3<f64>,
) -> Result<[f64; 6]> {
    super::regressor::body_motion(model, ws, q, v, a)?;
    let mut f = Vector3::zeros();
    let mut n = Vector3::zeros();
    for (k, &b) in layout.bodies.iter().enumerate() {
        let pose = &ws.kinematics.body_poses[b];
        let r = pose.rotation.to_rotation_matrix();
        let rt = r.transpose();
        let yb = super::regressor::body_regressor(
            &(rt * ws.omega[b]),
            &(rt * ws.domega[b]),
            &(rt * (ws.acceleration[b] - gravity)),
        );
        let w = yb * SMatrix::<f64, 10, 1>::from_column_slice(&phi[10 * k..10 * k + 10]);
        let fw = r * Vector3::new(w[0], w[1], w[2]);
        n += r * Vector3::new(w[3], w[4], w[5]) + pose.translation.vector.cross(&fw);
        f += fw;
    }
    Ok([f.x, f.y, f.z, n.x, n.y, n.z])
}

/// Winter's residual analysis of every non-constant channel (a 0.5 Hz grid: half the default's points, the same
/// rule; the 99 % power frequency for a channel without a noise tail), channels spread over `threads`: (median,
/// largest) of the per-channel cutoffs, as `signal::winter_residual_cutoff_columns` combines them.
fn winter_choices(channels: &[Vec<f64>], fs: f64, threads: usize) -> Result<(f64, f64)> {
    let opts = crate::signal::WinterOptions { step_hz: 0.5, ..Default::default() };
    let varying: Vec<&Vec<f64>> = channels
        .iter()
        .filter(|c| {
            let mean = c.iter().sum::<f64>() / c.len().max(1) as f64;
            let dev = (c.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / c.len().max(1) as f64).sqrt();
            dev > 1e-13 * mean.abs() && dev > 0.0
        })
        .collect();
    if varying.is_empty() {
        return Err(Error::invalid(
            "cutoff choice",
            "every channel is constant: there is no content to choose a cutoff for",
        ));
    }
    let threads = threads.clamp(1, varying.len());
    let results: Vec<Result<f64>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let mine: Vec<&Vec<f64>> = varying.iter().copied().skip(t).step_by(threads).collect();
                let opts = &opts;
                scope.spawn(move || {
                    mine.into_iter()
                        .map(|c| {
                            let r = crate::signal::winter_residual_cutoff(c, fs, opts)?;
                            // A channel without a white-noise tail (a noise-free recording, simulated data) has no
                            // noise level to compare with: its content is the frequency below which 99 % of its
                            // detrended power lies.
                            if r.rule == crate::signal::CutoffRule::NoNoiseTail {
                                crate::signal::spectral_cutoff(c, fs, 0.99)
                            } else {
                                Ok(r.cutoff_hz)
                            }
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("no panic")).collect()
    });
    let mut cutoffs = results.into_iter().collect::<Result<Vec<f64>>>()?;
    cutoffs.sort_by(f64::total_cmp);
    let m = cutoffs.len();
    let median = if m % 2 == 1 { cutoffs[m / 2] } else { 0.5 * (cutoffs[m / 2 - 1] + cutoffs[m / 2]) };
    Ok((median, cutoffs[m - 1]))
}

/// Candidate kinematics cutoffs, Hz, of the prior-consistency rule.
pub const KINEMATICS_GRID_HZ: [f64; 7] = [1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0];

/// The highest movement content the automatic cutoffs accept from the wrench, Hz (the top of
/// [`KINEMATICS_GRID_HZ`]): whole-body movement measured by motion capture carries nothing the kinematics resolve
/// above it, and a wrench whose content rule answers more is reading its noise — measured: a recognised query's
/// wrench, interpolated onto the repetition's warped clock, had its noise coloured by the interpolation, Winter's
/// rule found no white tail and the 99 %-power rule answered 46–83 Hz; the unfiltered borrowed kinematics then
/// predicted a wrench 1 000 N RMS away from the plates and the whole session's estimate with it.
pub const MAX_MOVEMENT_CONTENT_HZ: f64 = 12.0;

/// The cutoffs of one trial (module docs): (kinematics cutoff or None when derivatives are read, regressor
/// cutoff or None for no filter).
fn choose_cutoffs(
    model: &Model,
    file: &TrajectoryFile,
    wrench: &WrenchSeries,
    fs: f64,
    options: &SessionOptions,
    prior_model: Option<&Model>,
) -> Result<(Option<f64>, Option<f64>)> {
    let nyq_cap = 0.45 * fs;
    let derivatives_read = file.velocities == DerivativeSource::Read && file.accelerations == DerivativeSource::Read;
    // The wrench's own content (Winter's rule on its six channels): the parallel filter need not pass more than
    // what the plates measured of the movement.
    let wrench_content = || -> Result<f64> {
        let channels: Vec<Vec<f64>> = (0..6).map(|c| wrench.values.iter().map(|w| w[c]).collect()).collect();
        Ok(winter_choices(&channels, fs, options.threads)?.0.min(nyq_cap).min(MAX_MOVEMENT_CONTENT_HZ))
    };
    let fc_kin = match options.kinematics_cutoff {
        Cutoff::Off => None,
        Cutoff::Hz(f) => Some(f.min(nyq_cap)),
        Cutoff::Auto if derivatives_read => None,
        Cutoff::Auto => match prior_model {
            Some(pm) => Some(prior_consistent_cutoff(model, pm, file, wrench, fs, wrench_content()?, options)?),
            None => {
                // Without a prior: the largest of the per-channel residual-analysis choices (the median follows
                // the many nearly still joints, whose cutoff is far below the moving ones').
                let channels = position_channels(model, &file.trajectory);
                let max = winter_choices(&channels, fs, options.threads)?.1;
                Some(max.min(nyq_cap))
            }
        },
    };
    let fc_reg = match options.regressor_cutoff {
        Cutoff::Off => None,
        Cutoff::Hz(f) => Some(f.min(nyq_cap)),
        Cutoff::Auto => {
            let cap = fc_kin.unwrap_or(nyq_cap);
            Some(wrench_content()?.clamp(0.5f64.min(cap), cap))
        }
    };
    Ok((fc_kin, fc_reg))
}

/// The kinematics cutoff at which the prior's body explains the measured wrench best: for each cutoff of
/// [`KINEMATICS_GRID_HZ`] not below the wrench's content (a lower one would distort the movement) the positions are
/// smoothed and differentiated, the prior body's wrench is computed by Newton–Euler, and the residual (each
/// channel's mean removed, low-passed like the parallel filter, divided by the channel's spread) is scored; the
/// smallest total wins. Too low a cutoff distorts the accelerations, too high a one lets the measurement noise of
/// the positions into the regressor, where its nonlinear terms bring part of it down to the frequencies the
/// parallel filter keeps; the tables' own error is the same for every candidate, so it does not move the choice.
fn prior_consistent_cutoff(
    model: &Model,
    prior_model: &Model,
    file: &TrajectoryFile,
    wrench: &WrenchSeries,
    fs: f64,
    content_hz: f64,
    options: &SessionOptions,
) -> Result<f64> {
    let n = file.trajectory.len();
    let cap = 0.45 * fs;
    let mut candidates: Vec<f64> =
        KINEMATICS_GRID_HZ.iter().copied().filter(|f| *f <= cap && *f >= content_hz.min(cap) * 0.999).collect();
    if candidates.is_empty() {
        candidates.push(content_hz.min(cap));
    }
    let mut best = (candidates[0], f64::INFINITY);
    let std: Vec<f64> = (0..6)
        .map(|c| {
            let m = wrench.values.iter().map(|w| w[c]).sum::<f64>() / n as f64;
            (wrench.values.iter().map(|w| (w[c] - m).powi(2)).sum::<f64>() / n as f64).sqrt().max(1e-9)
        })
        .collect();
    let edge = (fs / candidates[0]).ceil() as usize;
    if n < 2 * edge + 32 {
        return Ok(candidates[candidates.len() - 1]);
    }
    let layout = ParameterLayout::new(prior_model)?;
    let phi0 = layout.model_parameters(prior_model);
    // The score compares candidates, so every one is computed on the same samples: every m-th, m keeping the
    // highest candidate below a quarter of the reduced rate (4× less work; the plates' white noise that folds
    // down adds the same to every score).
    let top = candidates.iter().copied().fold(0.0, f64::max);
    let m = ((fs / (4.0 * top)).floor() as usize).max(1);
    let score_of = |fc: f64| -> Result<f64> {
        let smooth = smooth_kinematics(
            model,
            file,
            ParallelFilter { cutoff_hz: fc, order: crate::signal::WinterOptions::default().order },
        )?;
        let sos = butter(options.filter_order, BandType::Lowpass(content_hz.min(fc)), fs / m as f64)?;
        let mut ws = DynamicsWorkspace::new(model);
        let mut residual: Vec<Vec<f64>> = (0..6).map(|_| Vec::with_capacity((n - 2 * edge) / m + 1)).collect();
        for i in (edge..n - edge).step_by(m) {
            let (q, v, a) = smooth.sample(i);
            let f = wrench_of_parameters(model, &layout, &mut ws, q, v, a, &phi0, &options.gravity)?;
            for c in 0..6 {
                residual[c].push(wrench.values[i][c] - f[c]);
            }
        }
        let mut score = 0.0;
        for c in 0..6 {
            let r = sosfiltfilt(&sos, &residual[c], Padding::Scipy)?;
            let mean = r.iter().sum::<f64>() / r.len() as f64;
            score += r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / r.len() as f64 / (std[c] * std[c]);
        }
        Ok(score)
    };
    let threads = options.threads.clamp(1, candidates.len());
    let scores: Vec<Result<f64>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let cands: Vec<f64> = candidates.iter().copied().skip(t).step_by(threads).collect();
                let score_of = &score_of;
                scope.spawn(move || cands.into_iter().map(|fc| (fc, score_of(fc))).collect::<Vec<_>>())
            })
            .collect();
        let mut all: Vec<(f64, Result<f64>)> = handles.into_iter().flat_map(|h| h.join().expect("no panic")).collect();
        all.sort_by(|x, y| x.0.total_cmp(&y.0));
        all.into_iter().map(|(_, s)| s).collect()
    });
    for (fc, sc) in candidates.iter().zip(scores) {
        let sc = sc?;
        if sc < best.1 {
            best = (*fc, sc);
        }
    }
    Ok(best.0)
}

/// The per-trial pre-processing, shared with prediction: smoothed kinematics (untrimmed), the cutoffs and the
/// number of samples to drop at each end.
/// A trial's kinematics as the session processes them, with the processing chosen for it.
#[derive(Clone, Debug)]
pub struct PreparedKinematics {
    /// Positions smoothed and differentiated at `fc_kin` (or as read), every sample (ends not trimmed).
    pub trajectory: Trajectory,
    /// The trial's sample rate, Hz.
    pub fs: f64,
    /// Cutoff of the positions before differentiation, Hz; `None`: used as read.
    pub fc_kin: Option<f64>,
    /// Cutoff of the parallel filter (regressor columns and wrench), Hz; `None`: no parallel filter.
    pub fc_reg: Option<f64>,
    /// Samples at each end spoilt by the differentiation's transient (left out of every comparison).
    pub edge: usize,
}

fn prepare_kinematics(
    model: &Model,
    file: &TrajectoryFile,
    wrench: &WrenchSeries,
    name: &str,
    options: &SessionOptions,
    prior_model: Option<&Model>,
) -> Result<PreparedKinematics> {
    let traj = &file.trajectory;
    traj.check(model).map_err(|e| Error::invalid(format!("trial {name}"), e.to_string()))?;
    wrench.check()?;
    check_same_times(&traj.time, &wrench.time, &format!("trajectory of {name}"), &format!("wrench of {name}"))?;
    let fs = uniform_sample_rate(&traj.time, &format!("trial {name}"))?;
    let (fc_kin, fc_reg) = choose_cutoffs(model, file, wrench, fs, options, prior_model)?;
    let n = traj.len();
    let (trajectory, edge) = match fc_kin {
        Some(fc) => {
            let smooth = smooth_kinematics(
                model,
                file,
                ParallelFilter { cutoff_hz: fc, order: crate::signal::WinterOptions::default().order },
            )?;
            // Differentiated ends carry the transient for about one period of the cutoff.
            let edge = if file.velocities == DerivativeSource::Read && file.accelerations == DerivativeSource::Read {
                0
            } else {
                (fs / fc).ceil() as usize
            };
            (smooth, edge)
        }
        None => (traj.clone(), 0),
    };
    if n < 2 * edge + 16 {
        return Err(Error::invalid(
            format!("trial {name}"),
            format!("{n} samples at {fs:.1} Hz are too few: the kinematics filter spoils {edge} samples at each end"),
        ));
    }
    Ok(PreparedKinematics { trajectory, fs, fc_kin, fc_reg, edge })
}

/// A [`KinematicOffset`] of a-priori σ `sd` (rad, m) for every one-degree-of-freedom joint of `model`, in the
/// model's joint order.
pub fn every_joint_offset(model: &Model, sd: f64) -> Vec<KinematicOffset> {
    model
        .joints()
        .iter()
        .filter(|j| matches!(j.kind, JointKind::Revolute { .. } | JointKind::Prismatic { .. }))
        .map(|j| KinematicOffset { joint: j.name.clone(), sd })
        .collect()
}

/// The configuration coordinate of each [`SessionOptions::kinematic_offsets`] joint.
fn shared_offset_coordinates(model: &Model, options: &SessionOptions) -> Result<Vec<usize>> {
    joint_coordinates(model, &options.kinematic_offsets, "kinematic offset")
}

/// The (configuration, velocity) coordinates of `list`'s one-degree-of-freedom joints, each listed once with a
/// σ > 0 (`what` names the list in errors).
fn joint_velocity_coordinates(model: &Model, list: &[KinematicOffset], what: &str) -> Result<Vec<(usize, usize)>> {
    let q = joint_coordinates(model, list, what)?;
    Ok(list
        .iter()
        .zip(q)
        .map(|(o, qi)| (qi, model.joints().iter().find(|j| j.name == o.joint).expect("checked").v_index))
        .collect())
}

fn joint_coordinates(model: &Model, list: &[KinematicOffset], what: &str) -> Result<Vec<usize>> {
    let mut out = Vec::with_capacity(list.len());
    for o in list {
        if !(o.sd.is_finite() && o.sd > 0.0) {
            return Err(Error::invalid(
                format!("{what} of joint {}", o.joint),
                format!("its a-priori σ must be > 0, found {}", o.sd),
            ));
        }
        let joint = model.joints().iter().find(|j| j.name == o.joint).ok_or_else(|| {
            Error::invalid(format!("{what} of joint {}", o.joint), "the model has no joint of that name")
        })?;
        match joint.kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {}
            _ => {
                return Err(Error::invalid(
                    format!("{what} of joint {}", o.joint),
                    "only one-degree-of-freedom joints (revolute, prismatic) take an offset",
                ));
            }
        }
        if out.contains(&joint.q_index) {
            return Err(Error::invalid(format!("{what} of joint {}", o.joint), "listed twice"));
        }
        out.push(joint.q_index);
    }
    Ok(out)
}

/// A shared kinematic term's column: a constant offset of a configuration coordinate, or an error proportional to
/// a joint's angle (its rates move with it) — `(q index, v index)`.
#[derive(Clone, Copy, Debug)]
enum SharedTerm {
    Offset(usize),
    Gain(usize, usize),
}

/// A change of one sample's kinematics: `(configuration index, dq)`, `(velocity index, dv)`, `(velocity index, da)`.
type Direction = [(usize, f64); 3];

/// The derivative of the prior body's wrench (`phi0`) along `dir` at `sample`, by central differences (a step of
/// 1e-5 along the direction; exact in q̇ and q̈, where the wrench is quadratic and linear). `scratch`: three
/// buffers of the sample's sizes.
#[allow(clippy::too_many_arguments)]
fn directional_derivative(
    model: &Model,
    layout: &ParameterLayout,
    ws: &mut DynamicsWorkspace,
    sample: (&[f64], &[f64], &[f64]),
    dir: Direction,
    phi0: &[f64],
    gravity: &Vector3<f64>,
    scratch: &mut [Vec<f64>; 3],
) -> Result<[f64; 6]> {
    const STEP: f64 = 1e-5;
    let mut at = |h: f64| {
        for (k, x) in [sample.0, sample.1, sample.2].into_iter().enumerate() {
            scratch[k].copy_from_slice(x);
            scratch[k][dir[k].0] += h * dir[k].1;
        }
        wrench_of_parameters(model, layout, ws, &scratch[0], &scratch[1], &scratch[2], phi0, gravity)
    };
    let (up, down) = (at(STEP)?, at(-STEP)?);
    Ok(std::array::from_fn(|ch| (up[ch] - down[ch]) / (2.0 * STEP)))
}

/// The columns of `terms` for every sample of `seg`: the change of the prior body's wrench per unit offset (q
/// held at its rates: an offset does not move them) or per unit gain (along (q_j, q̇_j, q̈_j)); `out[j][6 i + c]`.
#[allow(clippy::too_many_arguments)]
fn shared_sensitivities(
    model: &Model,
    layout: &ParameterLayout,
    ws: &mut DynamicsWorkspace,
    seg: &Trajectory,
    terms: &[SharedTerm],
    phi0: &[f64],
    gravity: &Vector3<f64>,
) -> Result<Vec<Vec<f64>>> {
    let m = seg.len();
    let mut out = vec![vec![0.0; 6 * m]; terms.len()];
    let mut scratch = [vec![0.0; seg.nq], vec![0.0; seg.nv], vec![0.0; seg.nv]];
    for i in 0..m {
        let sample = seg.sample(i);
        for (j, term) in terms.iter().enumerate() {
            let dir = match *term {
                SharedTerm::Offset(cq) => [(cq, 1.0), (0, 0.0), (0, 0.0)],
                SharedTerm::Gain(cq, cv) => [(cq, sample.0[cq]), (cv, sample.1[cv]), (cv, sample.2[cv])],
            };
            let d = directional_derivative(model, layout, ws, sample, dir, phi0, gravity, &mut scratch)?;
            out[j][6 * i..6 * i + 6].copy_from_slice(&d);
        }
    }
    Ok(out)
}

/// The wrench variance (per channel) that independent errors of the listed coordinates' angles, rates and
/// accelerations (σ per coordinate: `sds[j]`) give at one sample, through the prior body's sensitivities.
#[allow(clippy::too_many_arguments)]
fn kinematic_variance_at(
    model: &Model,
    layout: &ParameterLayout,
    ws: &mut DynamicsWorkspace,
    sample: (&[f64], &[f64], &[f64]),
    coords: &[(usize, usize)],
    sds: &[[f64; 3]],
    phi0: &[f64],
    gravity: &Vector3<f64>,
) -> Result<[f64; 6]> {
    let mut scratch = [vec![0.0; sample.0.len()], vec![0.0; sample.1.len()], vec![0.0; sample.2.len()]];
    let mut u = [0.0; 6];
    for (&(cq, cv), sd) in coords.iter().zip(sds) {
        let dirs: [Direction; 3] =
            [[(cq, 1.0), (0, 0.0), (0, 0.0)], [(0, 0.0), (cv, 1.0), (0, 0.0)], [(0, 0.0), (0, 0.0), (cv, 1.0)]];
        for (dir, &scale) in dirs.into_iter().zip(sd) {
            if scale == 0.0 {
                continue;
            }
            let d = directional_derivative(model, layout, ws, sample, dir, phi0, gravity, &mut scratch)?;
            for ch in 0..6 {
                u[ch] += (d[ch] * scale).powi(2);
            }
        }
    }
    Ok(u)
}

/// Identifies the subject of `trials` (see the module docs).
pub fn identify_session(model: &Model, trials: &[SessionTrial], options: &SessionOptions) -> Result<SessionResult> {
    identify_session_with_progress(model, trials, options, &mut |_, _| {})
}

/// [`identify_session`], calling `progress(done, total)` after each trial.
pub fn identify_session_with_progress(
    model: &Model,
    trials: &[SessionTrial],
    options: &SessionOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SessionResult> {
    if trials.is_empty() {
        return Err(Error::invalid("session", "no trial was given"));
    }
    // Each trial is checked before its frame is derived from it: a bad file's error names the file.
    for t in trials {
        t.trajectory.trajectory.check(model).map_err(|e| Error::invalid(format!("trial {}", t.name), e.to_string()))?;
    }
    let files: Vec<&TrajectoryFile> = trials.iter().map(|t| t.trajectory).collect();
    let frame = SessionFrame::of_session(model, &files, &options.gravity)?;
    let options_in_frame = SessionOptions { gravity: frame.gravity(&options.gravity), ..options.clone() };
    drop(files);
    let mut result = identify_in_frame(model, trials, &frame, &options_in_frame, progress)?;
    for t in &mut result.trials {
        t.offset = frame.to_world(&t.offset);
        t.drift = t.drift.map(|d| frame.to_world(&d));
    }
    result.frame = frame;
    Ok(result)
}

/// [`identify_session_with_progress`] in the session frame `frame`: each trial is carried into it when its turn
/// comes (one trial's copy at a time), `options` already in it.
fn identify_in_frame(
    model: &Model,
    trials: &[SessionTrial],
    frame: &SessionFrame,
    options: &SessionOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<SessionResult> {
    let layout = ParameterLayout::new(model)?;
    let base = base_parameters(model, &layout, &options.gravity, &options.base)?;
    let p = layout.len();
    if options.estimator == Estimator::Bayes && options.prior.is_none() {
        return Err(Error::invalid(
            "session identification",
            "the Bayesian estimator needs a prior (the anthropometric tables of the subject): pass one, or use OLS",
        ));
    }
    if let Some(prior) = &options.prior
        && prior.mean.len() != p
    {
        return Err(Error::shape("prior standard parameters", p, prior.mean.len()));
    }
    if let Some((m, s)) = options.measured_mass
        && !(m > 0.0 && m.is_finite() && s > 0.0 && s.is_finite())
    {
        return Err(Error::invalid("measured mass", format!("needs a mass > 0 kg and a σ > 0 kg, found {m} ± {s}")));
    }
    if !(options.max_data_weight.is_finite() && options.max_data_weight > 0.0 && options.max_data_weight <= 1.0) {
        return Err(Error::invalid(
            "max_data_weight",
            format!(
                "must be in (0, 1] (the most the data may weigh against the prior), found {}",
                options.max_data_weight
            ),
        ));
    }
    if options.max_data_weight < 1.0 && options.estimator != Estimator::Bayes {
        return Err(Error::invalid(
            "max_data_weight",
            "bounds the data's weight against a prior: it needs the Bayesian estimator",
        ));
    }
    if options.offset_sd.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(Error::invalid(
            "offset_sd",
            format!("must be > 0 for every channel, found {:?}", options.offset_sd),
        ));
    }
    let prior_model = prior_body_model(model, &layout, options)?;
    let k = options.offsets.columns();
    let shared = shared_offset_coordinates(model, options)?;
    let gains = joint_velocity_coordinates(model, &options.kinematic_gains, "kinematic gain")?;
    let noise_coords = match &options.kinematic_noise {
        Some(n) => {
            if !(n.correlation_s.is_finite() && n.correlation_s > 0.0) {
                return Err(Error::invalid(
                    "kinematic noise",
                    format!("its correlation time must be > 0 s, found {}", n.correlation_s),
                ));
            }
            for j in &n.joints {
                if !j.sd.iter().all(|s| s.is_finite() && *s >= 0.0) {
                    return Err(Error::invalid(
                        format!("kinematic noise of joint {}", j.joint),
                        format!("its σ must be finite and >= 0, found {:?}", j.sd),
                    ));
                }
            }
            let list: Vec<KinematicOffset> =
                n.joints.iter().map(|j| KinematicOffset { joint: j.joint.clone(), sd: 1.0 }).collect();
            joint_velocity_coordinates(model, &list, "kinematic noise")?
        }
        None => Vec::new(),
    };
    let noise_sds: Vec<[f64; 3]> =
        options.kinematic_noise.as_ref().map_or(Vec::new(), |n| n.joints.iter().map(|j| j.sd).collect());
    if (!shared.is_empty() || !gains.is_empty() || !noise_coords.is_empty()) && options.estimator != Estimator::Bayes {
        return Err(Error::invalid(
            "session identification",
            "a kinematic error model (shared offsets, gains, noise) needs the Bayesian estimator (the prior's body carries it)",
        ));
    }
    // The columns after the offsets: Φ, then the shared kinematic offsets δ and gains c; then the wrench.
    let pe = p + shared.len() + gains.len();
    let terms: Vec<SharedTerm> = shared
        .iter()
        .map(|&c| SharedTerm::Offset(c))
        .chain(gains.iter().map(|&(cq, cv)| SharedTerm::Gain(cq, cv)))
        .collect();
    let mut kin_var: Vec<[f64; 6]> = Vec::with_capacity(trials.len());
    let ncols = k + pe + 1;
    let mut acc: Vec<ChannelAcc> =
        (0..6).map(|_| ChannelAcc { r: DMatrix::zeros(pe + 1, pe + 1), rows: 0, sum: 0.0, sum_sq: 0.0 }).collect();
    let mut dws = DynamicsWorkspace::new(model);
    let mut nuisance: Vec<[Option<NuisanceRows>; 6]> = Vec::new();
    // Seconds spent: kinematics and cutoffs, regressor, parallel filter and decimation, folding.
    let mut timing = [0.0f64; 4];
    // Each trial's decimated rows [N | Y | F] per channel (a few hundred rows: kept for the residuals' correlation).
    let mut raw_rows: Vec<Vec<DMatrix<f64>>> = Vec::new();
    let mut summaries = Vec::new();
    for (ti, trial) in trials.iter().enumerate() {
        if !(trial.weight.is_finite() && trial.weight > 0.0) {
            return Err(Error::invalid(
                format!("trial {}", trial.name),
                format!("weight must be > 0, found {}", trial.weight),
            ));
        }
        let clock = std::time::Instant::now();
        let moved = frame.derived.then(|| (frame.trajectory(model, trial.trajectory), frame.wrench(trial.wrench)));
        let (trajectory, wrench) = moved.as_ref().map_or((trial.trajectory, trial.wrench), |(t, w)| (t, w));
        let prep = prepare_kinematics(model, trajectory, wrench, trial.name, options, prior_model.as_ref())?;
        timing[0] += clock.elapsed().as_secs_f64();
        let n = prep.trajectory.len();
        let (lo, hi) = (prep.edge, n - prep.edge);
        let sos = match prep.fc_reg {
            Some(fc) => Some(butter(options.filter_order, BandType::Lowpass(fc), prep.fs)?),
            None => None,
        };
        let decimation = match prep.fc_reg {
            Some(fc) => ((prep.fs / (2.0 * fc)).floor() as usize).max(1),
            None => 1,
        };
        let t0 = prep.trajectory.time[lo];
        let t1 = prep.trajectory.time[hi - 1];
        let half = (0.5 * (t1 - t0)).max(1e-12);
        let mid = 0.5 * (t0 + t1);
        let sqrt_w = trial.weight.sqrt();
        // Per channel, the trial's decimated rows [N | Y | F], gathered over the segments.
        let mut blocks: Vec<Vec<f64>> = vec![Vec::new(); 6];
        let mut trial_rows = 0;
        let mut kin_sum = [0.0f64; 6];
        let segment = options.segment_samples.max(64);
        let mut s0 = lo;
        while s0 < hi {
            let mut s1 = (s0 + segment).min(hi);
            // A short tail joins the previous segment's length instead of being filtered alone.
            if hi - s1 < 32 {
                s1 = hi;
            }
            let seg = prep.trajectory.samples(s0, s1);
            let m = seg.len();
            let clock = std::time::Instant::now();
            let y = stack_base_regressor(model, &layout, &seg, &options.gravity, options.threads)?;
            let g = match &options.prior {
                Some(prior) if !terms.is_empty() => {
                    shared_sensitivities(model, &layout, &mut dws, &seg, &terms, &prior.mean, &options.gravity)?
                }
                _ => Vec::new(),
            };
            timing[1] += clock.elapsed().as_secs_f64();
            let clock = std::time::Instant::now();
            let keep: Vec<usize> = (0..m).step_by(decimation).collect();
            if let Some(prior) = options.prior.as_ref().filter(|_| !noise_coords.is_empty()) {
                for &i in &keep {
                    let u = kinematic_variance_at(
                        model,
                        &layout,
                        &mut dws,
                        seg.sample(i),
                        &noise_coords,
                        &noise_sds,
                        &prior.mean,
                        &options.gravity,
                    )?;
                    for c in 0..6 {
                        kin_sum[c] += u[c];
                    }
                }
            }
            let filt = |x: &[f64]| -> Result<Vec<f64>> {
                match &sos {
                    Some(sos) if x.len() > 3 * (2 * sos.sections.len() + 1) => sosfiltfilt(sos, x, Padding::Scipy),
                    Some(_) => Err(Error::invalid(
                        format!("trial {}", trial.name),
                        format!("a stretch of {} samples is too short for the parallel filter", x.len()),
                    )),
                    None => Ok(x.to_vec()),
                }
            };
            for c in 0..6 {
                // Column-major block for this segment: (keep) rows × ncols.
                let rows = keep.len();
                let mut blk = vec![0.0; rows * ncols];
                let mut put = |col: usize, series: &[f64]| {
                    for (r, &i) in keep.iter().enumerate() {
                        blk[col * rows + r] = series[i] * sqrt_w;
                    }
                };
                if k >= 1 {
                    put(0, &filt(&vec![1.0; m])?);
                }
                if k >= 2 {
                    let tau: Vec<f64> = (0..m).map(|i| (seg.time[i] - mid) / half).collect();
                    put(1, &filt(&tau)?);
                }
                for j in 0..p {
                    let series: Vec<f64> = (0..m).map(|i| y[(6 * i + c, j)]).collect();
                    if series.iter().all(|x| *x == 0.0) {
                        continue;
                    }
                    put(k + j, &filt(&series)?);
                }
                for (j, gj) in g.iter().enumerate() {
                    let series: Vec<f64> = (0..m).map(|i| gj[6 * i + c]).collect();
                    put(k + p + j, &filt(&series)?);
                }
                let f: Vec<f64> = (s0..s1).map(|i| wrench.values[i][c]).collect();
                put(k + pe, &filt(&f)?);
                blocks[c].extend_from_slice(&blk);
            }
            trial_rows += keep.len();
            timing[2] += clock.elapsed().as_secs_f64();
            s0 = s1;
        }
        let clock = std::time::Instant::now();
        let mut kept: [Option<NuisanceRows>; 6] = Default::default();
        let mut raw: Vec<DMatrix<f64>> = Vec::with_capacity(6);
        for c in 0..6 {
            // Segments were appended column-major one after the other: rebuild one matrix of all rows.
            let mut b = DMatrix::zeros(trial_rows, ncols);
            let mut off = 0;
            let mut r0 = 0;
            let plan = segment_rows(lo, hi, segment, decimation);
            for rows in plan {
                for col in 0..ncols {
                    for r in 0..rows {
                        b[(r0 + r, col)] = blocks[c][off + col * rows + r];
                    }
                }
                off += rows * ncols;
                r0 += rows;
            }
            let fcol = b.column(k + pe);
            acc[c].sum += fcol.sum() / sqrt_w;
            acc[c].sum_sq += fcol.norm_squared() / trial.weight;
            acc[c].rows += trial_rows;
            raw.push(b.clone());
            if k > 0 {
                let top = eliminate_leading(&mut b, k);
                kept[c] = Some(NuisanceRows { top });
            }
            let mut rest = b.view((k, k), (trial_rows - k.min(trial_rows), pe + 1)).into_owned();
            fold_rows(&mut acc[c].r, &mut rest);
        }
        blocks.clear();
        timing[3] += clock.elapsed().as_secs_f64();
        nuisance.push(kept);
        raw_rows.push(raw);
        // The propagated variance of a decimated row, with the error's correlation between rows Δt apart.
        let tau = options.kinematic_noise.as_ref().map_or(1.0, |n| n.correlation_s);
        let rho = (-(decimation as f64) / prep.fs / tau).exp();
        let inflation = (1.0 + rho) / (1.0 - rho).max(1e-12);
        kin_var.push(std::array::from_fn(|c| trial.weight * inflation * kin_sum[c] / trial_rows.max(1) as f64));
        summaries.push(TrialSummary {
            name: trial.name.to_string(),
            samples: n,
            dropped: 2 * prep.edge,
            rows: trial_rows,
            rate_hz: prep.fs,
            kinematics_cutoff_hz: prep.fc_kin,
            regressor_cutoff_hz: prep.fc_reg,
            decimation,
            offset: [0.0; 6],
            drift: None,
            noise_sd: [f64::NAN; 6],
            residual_correlation: [0.0; 6],
        });
        progress(ti + 1, trials.len());
    }
    // Samples used (after the filters' trimmed ends), as `Identification::samples` counts them.
    let total_rows: usize = summaries.iter().map(|t| t.samples - t.dropped).sum();
    log::debug!(
        "session: kinematics and cutoffs {:.2} s, regressor {:.2} s, parallel filter {:.2} s, folding {:.2} s",
        timing[0],
        timing[1],
        timing[2],
        timing[3]
    );
    let clock = std::time::Instant::now();
    let solved = match options.estimator {
        Estimator::Bayes => {
            solve_bayes(model, &layout, &base, &acc, &nuisance, &raw_rows, &kin_var, summaries, options, total_rows)
        }
        Estimator::Ols => solve_ols(&layout, &base, &acc, &nuisance, summaries, options, total_rows, k * trials.len()),
    };
    log::debug!("session: posterior {:.2} s", clock.elapsed().as_secs_f64());
    solved
}

/// Rows per segment after decimation, in processing order (the same plan as the segment loop).
fn segment_rows(lo: usize, hi: usize, segment: usize, decimation: usize) -> Vec<usize> {
    let segment = segment.max(64);
    let mut out = Vec::new();
    let mut s0 = lo;
    while s0 < hi {
        let mut s1 = (s0 + segment).min(hi);
        if hi - s1 < 32 {
            s1 = hi;
        }
        out.push((s1 - s0).div_ceil(decimation));
        s0 = s1;
    }
    out
}

/// The rows that trial t's channel-c offsets leave on Φ once eliminated with their prior, and the data
/// misfit part: given σ_c and the offsets' σ_o. Returns (rows k × (p+1) on [Φ | F], offset gain matrix) — the
/// first for the posterior, the second unused by callers that only need the rows.
fn offset_rows(top: &DMatrix<f64>, k: usize, p: usize, inv_sigma: f64, offset_sd: f64) -> Option<DMatrix<f64>> {
    // Rows [(1/σ) T_N | (1/σ) T_Y | (1/σ) T_F] stacked over [(1/σ_o) I | 0 | 0]: eliminating the k offset
    // columns leaves k rows on [Φ | F].
    let mut m = DMatrix::zeros(2 * k, k + p + 1);
    m.view_mut((0, 0), (k, k + p + 1)).copy_from(&(top * inv_sigma));
    if !(offset_sd.is_finite()) {
        // Flat offsets: they absorb their rows entirely.
        return None;
    }
    for i in 0..k {
        m[(k + i, i)] = 1.0 / offset_sd;
    }
    eliminate_leading(&mut m, k);
    Some(m.view((k, k), (k, p + 1)).into_owned())
}

/// The offsets of a trial and channel at Φ: the MAP of o given Φ.
fn offsets_at(top: &DMatrix<f64>, k: usize, p: usize, phi: &[f64], inv_sigma2: f64, offset_sd: f64) -> Vec<f64> {
    let tn = top.view((0, 0), (k, k)).into_owned();
    let ty = top.view((0, k), (k, p));
    let tf = top.column(k + p);
    let rhs_raw = tf - ty * DVector::from_column_slice(phi);
    let mut a = tn.transpose() * &tn * inv_sigma2;
    if offset_sd.is_finite() {
        for i in 0..k {
            a[(i, i)] += 1.0 / (offset_sd * offset_sd);
        }
    }
    let rhs = tn.transpose() * rhs_raw * inv_sigma2;
    match a.clone().cholesky() {
        Some(ch) => ch.solve(&rhs).as_slice().to_vec(),
        None => a.pseudo_inverse(1e-300).map(|pi| (pi * rhs).as_slice().to_vec()).unwrap_or(vec![0.0; k]),
    }
}

/// The data misfit ‖e_c‖² of channel c at Φ, with the trials' offsets at their conditional MAP.
fn channel_misfit(
    acc: &ChannelAcc,
    tops: &[Option<&DMatrix<f64>>],
    k: usize,
    p: usize,
    phi: &[f64],
    inv_sigma2: f64,
    offset_sd: f64,
) -> f64 {
    let mut x = DVector::zeros(p + 1);
    x.rows_mut(0, p).copy_from_slice(phi);
    x[p] = -1.0;
    let mut e2 = (&acc.r * &x).norm_squared();
    for top in tops.iter().flatten() {
        let o = offsets_at(top, k, p, phi, inv_sigma2, offset_sd);
        let mut xo = DVector::zeros(k + p + 1);
        xo.rows_mut(0, k).copy_from_slice(&o);
        xo.rows_mut(k, p + 1).copy_from(&x);
        e2 += (*top * xo).norm_squared();
    }
    e2
}

/// Upper-triangular factor of the stacked rows (QR without Q): `rᵀr = mᵀm`.
fn triangular_factor(rows: DMatrix<f64>) -> DMatrix<f64> {
    let n = rows.ncols();
    let mut r = DMatrix::zeros(n, n);
    let mut w = rows;
    fold_rows(&mut r, &mut w);
    r
}

/// Solves `r[:n,:n] x = r[:n, n]` and returns (x, r⁻¹ restricted to n × n), pseudo-inverting tiny pivots.
fn solve_triangular(r: &DMatrix<f64>, n: usize) -> Result<(Vec<f64>, DMatrix<f64>)> {
    let rr = r.view((0, 0), (n, n)).into_owned();
    let dmax = (0..n).map(|i| rr[(i, i)].abs()).fold(0.0, f64::max);
    if (0..n).any(|i| rr[(i, i)].abs() <= 1e-13 * dmax) {
        let pinv = crate::linalg::pseudo_inverse(&rr, None)?;
        let x = &pinv.matrix * r.view((0, n), (n, 1));
        return Ok((x.as_slice().to_vec(), pinv.matrix));
    }
    let inv = crate::linalg::solve_upper_triangular(&rr, &DMatrix::identity(n, n))?;
    let x = &inv * r.view((0, n), (n, 1));
    Ok((x.as_slice().to_vec(), inv))
}

/// The rows whose noise shares one variance: a channel of every trial ([`NoiseModel::PerChannel`]) or a channel
/// of one trial ([`NoiseModel::PerTrial`]).
struct NoiseGroup {
    channel: usize,
    /// The rows left on [Φ | F] once the offsets were eliminated (folded into a (p+1) × (p+1) factor when there
    /// are more rows than that).
    rest: DMatrix<f64>,
    /// The offset rows kept per trial: (trial, k × (k + p + 1) on [N | Y | F]).
    tops: Vec<(usize, DMatrix<f64>)>,
    /// Decimated rows of data in the group.
    rows: usize,
    /// The trials whose raw rows make up the group (for the lag-1 correlation).
    trials: Vec<usize>,
}

impl NoiseGroup {
    /// ‖e‖² at Φ with every trial's offsets at their conditional MAP.
    fn misfit(&self, k: usize, p: usize, phi: &[f64], inv_sigma2: f64, offset_sd: f64) -> f64 {
        let mut x = DVector::zeros(p + 1);
        x.rows_mut(0, p).copy_from_slice(phi);
        x[p] = -1.0;
        let mut e2 = (&self.rest * &x).norm_squared();
        for (_, top) in &self.tops {
            let o = offsets_at(top, k, p, phi, inv_sigma2, offset_sd);
            let mut xo = DVector::zeros(k + p + 1);
            xo.rows_mut(0, k).copy_from_slice(&o);
            xo.rows_mut(k, p + 1).copy_from(&x);
            e2 += (top * xo).norm_squared();
        }
        e2
    }
}

/// The noise groups of a session: per channel (the folded factors) or per trial and channel (each trial's raw
/// decimated rows, offsets eliminated).
fn noise_groups(
    acc: &[ChannelAcc],
    nuisance: &[[Option<NuisanceRows>; 6]],
    raw_rows: &[Vec<DMatrix<f64>>],
    k: usize,
    p: usize,
    model: NoiseModel,
) -> Vec<NoiseGroup> {
    match model {
        NoiseModel::PerChannel => (0..6)
            .map(|c| NoiseGroup {
                channel: c,
                rest: acc[c].r.clone(),
                tops: nuisance
                    .iter()
                    .enumerate()
                    .filter_map(|(t, n)| n[c].as_ref().map(|n| (t, n.top.clone())))
                    .collect(),
                rows: acc[c].rows,
                trials: (0..raw_rows.len()).collect(),
            })
            .collect(),
        NoiseModel::PerTrial => {
            let mut out = Vec::with_capacity(6 * raw_rows.len());
            for (t, rows) in raw_rows.iter().enumerate() {
                for (c, b) in rows.iter().enumerate() {
                    let mut b = b.clone();
                    let n = b.nrows();
                    let top = if k > 0 { Some(eliminate_leading(&mut b, k)) } else { None };
                    let mut rest = b.view((k.min(n), k), (n - k.min(n), p + 1)).into_owned();
                    if rest.nrows() > p + 1 {
                        rest = triangular_factor(rest);
                    }
                    out.push(NoiseGroup {
                        channel: c,
                        rest,
                        tops: top.map(|m| vec![(t, m)]).unwrap_or_default(),
                        rows: n,
                        trials: vec![t],
                    });
                }
            }
            out
        }
    }
}

/// The variance of the kinematics' error common to all trials of a session, as a multiple of the part that
/// varies between trials ([`SessionOptions::shared_kinematic_error`]): as large. Kinematics borrowed from one
/// database subject (or measured by one set of IMUs on one model) are wrong partly in the same way in every
/// trial (that subject's style and proportions, the sensors' mounting), and that part cannot be seen in the
/// trials' scatter; 1 states that it is as large as the part that can. Measured on the synthetic lab (S2, S3
/// against S1's database, docs/identification.md): 0.3 lets the suit's data move S3's segment masses to 1.07× the tables'
/// error, 1 keeps every rung within 1.03×, 3 leaves the suit little of its gain.
pub const SHARED_KINEMATIC_ERROR: f64 = 1.0;

/// Standard deviations of the dispersion statistic's own sampling spread (`√(2/γ)` relative) within which an
/// overdispersion is not counted as the kinematics' error shared by all trials: own motion capture, whose trials
/// scatter as the noise model says, is not tempered by chance.
pub const DISPERSION_NOISE_Z: f64 = 2.0;

/// How many standard deviations of the prior–data conflict statistic (`m² / γ`, module docs) count as a conflict.
pub const PRIOR_CONFLICT_Z: f64 = 1.0;

/// Pseudo-observations (decimated rows) with which a trial's noise variance and correlation lean on their
/// channel's pooled values ([`NoiseModel::PerTrial`]): a trial of a few dozen rows cannot claim a variance far
/// below its channel's on its own, yet one whose kinematics do not explain its wrench gets its own, larger one.
pub const NOISE_POOLING_ROWS: f64 = 10.0;

/// A prior–data conflict tempering below which the result warns that the data were all but discarded.
pub const CONFLICT_WARNING: f64 = 1e-2;

/// The default [`SessionOptions::max_noise_iterations`].
pub const MAX_NOISE_ITERATIONS: usize = 80;

#[allow(clippy::too_many_arguments)]
fn solve_bayes(
    model: &Model,
    layout: &ParameterLayout,
    base: &BaseParameters,
    acc: &[ChannelAcc],
    nuisance: &[[Option<NuisanceRows>; 6]],
    raw_rows: &[Vec<DMatrix<f64>>],
    kin_var: &[[f64; 6]],
    mut summaries: Vec<TrialSummary>,
    options: &SessionOptions,
    total_rows: usize,
) -> Result<SessionResult> {
    let _ = model;
    let p = layout.len();
    // The shared kinematic terms after Φ: the offsets, then the gains.
    let shared_terms: Vec<&KinematicOffset> =
        options.kinematic_offsets.iter().chain(&options.kinematic_gains).collect();
    let k = options.offsets.columns();
    // The unknowns θ = [Φ | δ]: the standard parameters and the shared kinematic offsets.
    let nd = shared_terms.len();
    let pe = p + nd;
    let prior = options.prior.as_ref().expect("checked by the caller");
    let mut prior_theta = prior.mean.clone();
    prior_theta.resize(pe, 0.0);
    // Prior square-root rows: Σ_b = L Lᵀ, rows L⁻¹ on body b's columns, right-hand side L⁻¹ Φ₀; δ_j ~ N(0, sd_j²).
    let mut prior_rows = DMatrix::zeros(pe, pe + 1);
    for (j, o) in shared_terms.iter().enumerate() {
        prior_rows[(p + j, p + j)] = 1.0 / o.sd;
    }
    for (b, blk) in prior.blocks.iter().enumerate() {
        let chol = blk.cholesky().ok_or_else(|| {
            Error::invalid(format!("prior of body {}", layout.body_names[b]), "covariance is not positive definite")
        })?;
        let linv = chol.l().try_inverse().ok_or_else(|| Error::invalid("prior", "singular covariance factor"))?;
        let m0 = SMatrix::<f64, 10, 1>::from_column_slice(&prior.mean[10 * b..10 * b + 10]);
        let rhs = linv * m0;
        for r in 0..10 {
            for c in 0..10 {
                prior_rows[(10 * b + r, 10 * b + c)] = linv[(r, c)];
            }
            prior_rows[(10 * b + r, pe)] = rhs[r];
        }
    }
    let mass_row = options.measured_mass.map(|(m, s)| {
        let mut row = DMatrix::zeros(1, pe + 1);
        for b in 0..layout.bodies.len() {
            row[(0, 10 * b)] = 1.0 / s;
        }
        row[(0, pe)] = m / s;
        row
    });
    let symmetry_rows = if options.symmetric.is_empty() {
        None
    } else {
        let prior = options.prior.as_ref().ok_or_else(|| {
            Error::invalid("symmetric identification", "tying left and right needs the Bayesian estimator and a prior")
        })?;
        let sd = prior.std();
        let mut rows = DMatrix::zeros(10 * options.symmetric.len(), pe + 1);
        for (i, pair) in options.symmetric.iter().enumerate() {
            for k in 0..10 {
                let s = 1e-4 * sd[10 * pair.right + k].max(sd[10 * pair.left + k]).max(1e-12);
                rows[(10 * i + k, 10 * pair.right + k)] = 1.0 / s;
                rows[(10 * i + k, 10 * pair.left + k)] = -pair.mirror[k] / s;
            }
        }
        Some(rows)
    };
    let groups = noise_groups(acc, nuisance, raw_rows, k, pe, options.noise);
    let ng = groups.len();
    // Each group's propagated kinematic variance (errors-in-variables): its noise is at least that.
    let kin_floor: Vec<f64> = groups
        .iter()
        .map(|g| {
            g.trials.iter().map(|&t| kin_var.get(t).map_or(0.0, |v| v[g.channel])).sum::<f64>()
                / g.trials.len().max(1) as f64
        })
        .collect();
    let var_f: Vec<f64> = (0..6)
        .map(|c| {
            let n = acc[c].rows.max(1) as f64;
            (acc[c].sum_sq / n - (acc[c].sum / n).powi(2)).max(0.0)
        })
        .collect();
    // No channel is trusted beyond 1e-8 of its own spread: exact data would otherwise weigh the prior ~1e-30
    // against the rows, and the weighted system's conditioning would exceed what f64 holds (seen: a 1e-12 floor
    // gave a total mass 170× off on noise-free lab data).
    let floor: Vec<f64> = (0..6).map(|c| (1e-16 * var_f[c]).max(1e-300)).collect();
    // Start from the misfit at the prior mean: an overestimate of the noise, so the iteration descends.
    let mut sigma2: Vec<f64> = groups
        .iter()
        .map(|g| {
            let e2 = g.misfit(k, pe, &prior_theta, 0.0, f64::INFINITY);
            (e2 / g.rows.max(1) as f64).max(1e-6 * var_f[g.channel]).max(floor[g.channel])
        })
        .collect();
    // Lag-1 correlation of the decimated residuals within trials: what the kinematics and the plates leave that is
    // not white (an AR(1) model: the information of n correlated rows is that of n (1 − ρ) / (1 + ρ) independent
    // ones, so the weights use σ² (1 + ρ) / (1 − ρ)). Per group: (Σ e_i e_{i+1}, Σ e_i², rows).
    let lag1_sums = |g: &NoiseGroup, phi: &[f64], var: f64| -> (f64, f64, f64) {
        let c = g.channel;
        let (mut num, mut den, mut n) = (0.0, 0.0, 0.0);
        for &t in &g.trials {
            let b = &raw_rows[t][c];
            let mut e: DVector<f64> = b.column(k + pe) - b.columns(k, pe) * DVector::from_column_slice(phi);
            if let Some(top) = &nuisance[t][c] {
                let o = offsets_at(&top.top, k, pe, phi, 1.0 / var, options.offset_sd[c]);
                e -= b.columns(0, k) * DVector::from_column_slice(&o);
            }
            for i in 0..e.len() {
                den += e[i] * e[i];
                if i + 1 < e.len() {
                    num += e[i] * e[i + 1];
                }
            }
            n += e.len() as f64;
        }
        (num, den, n)
    };
    let mut kappa = vec![1.0f64; ng];
    let mut rho = vec![0.0f64; ng];
    let build = |var: &[f64]| -> (DMatrix<f64>, Vec<std::ops::Range<usize>>) {
        let mut blocks: Vec<DMatrix<f64>> = Vec::new();
        let mut ranges = Vec::new();
        let mut at = 0;
        for (g, group) in groups.iter().enumerate() {
            let inv = 1.0 / var[g].sqrt();
            let start = at;
            blocks.push(&group.rest * inv);
            at += group.rest.nrows();
            for (_, top) in &group.tops {
                if let Some(rows) = offset_rows(top, k, pe, inv, options.offset_sd[group.channel]) {
                    at += rows.nrows();
                    blocks.push(rows);
                }
            }
            ranges.push(start..at);
        }
        blocks.push(prior_rows.clone());
        if let Some(r) = &mass_row {
            blocks.push(r.clone());
        }
        if let Some(r) = &symmetry_rows {
            blocks.push(r.clone());
        }
        let total: usize = blocks.iter().map(|b| b.nrows()).sum();
        let mut m = DMatrix::zeros(total, pe + 1);
        let mut r0 = 0;
        for b in blocks {
            m.view_mut((r0, 0), (b.nrows(), pe + 1)).copy_from(&b);
            r0 += b.nrows();
        }
        (m, ranges)
    };
    let mut iterations = 0;
    let mut last_change: f64;
    let (mut theta, mut r_inv, mut r_post);
    let mut temper = options.max_data_weight;
    let mut data_weight_bounded = false;
    // The further tempering that keeps the estimate within the tables' published spread (prior–data conflict).
    let mut conflict = 1.0f64;
    let mut overdispersion = 1.0f64;
    let n_trials = raw_rows.len();
    let by_trial = options.dispersion && options.noise == NoiseModel::PerTrial && n_trials >= 2;
    let mut conflict_stage = false;
    loop {
        iterations += 1;
        let scale = temper * conflict;
        let var: Vec<f64> =
            (0..ng).map(|g| (sigma2[g] * kappa[g]).max(kin_floor[g]) / (options.data_scale * scale)).collect();
        let (m, ranges) = build(&var);
        r_post = triangular_factor(m.clone());
        let (x, inv) = solve_triangular(&r_post, pe)?;
        theta = x;
        r_inv = inv;
        let mut change: f64 = 0.0;
        // The noise, its correlation and the dispersion first, at the data's own fit; then, with them held, the
        // prior–data conflict. Iterated together, the conflict's pull toward the tables showed in the trials'
        // scores as a common misfit, the dispersion took it for overdispersion and the weight collapsed (own
        // motion capture of a subject far from the tables: 0.12 → 0.005, the tables' misfit then setting the noise).
        if !conflict_stage {
            // γ_g = tr(Ψ_g Σ Ψ_gᵀ) = ‖Ψ_g R⁻¹‖²_F, plus the offsets' own degrees of freedom.
            let mut e2 = vec![0.0; ng];
            let mut dof = vec![0.0; ng];
            for (g, group) in groups.iter().enumerate() {
                let c = group.channel;
                let psi = m.rows(ranges[g].start, ranges[g].len()).columns(0, pe).into_owned();
                let mut gamma = (psi * &r_inv).norm_squared();
                let inv2 = 1.0 / var[g];
                for (_, top) in &group.tops {
                    let tn = top.view((0, 0), (k, k)).into_owned();
                    let gm = tn.transpose() * &tn * inv2;
                    let mut a = gm.clone();
                    for i in 0..k {
                        a[(i, i)] += 1.0 / options.offset_sd[c].powi(2);
                    }
                    if let Some(ai) = a.try_inverse() {
                        gamma += (gm * ai).trace();
                    }
                }
                e2[g] = group.misfit(k, pe, &theta, inv2, options.offset_sd[c]);
                dof[g] = (group.rows as f64 - gamma).max(1.0);
            }
            // The channel's pooled variance, and each group's leaning on it (a no-op for one group per channel).
            let mut pooled = [(0.0f64, 0.0f64); 6];
            for (g, group) in groups.iter().enumerate() {
                pooled[group.channel].0 += e2[g];
                pooled[group.channel].1 += dof[g];
            }
            for (g, group) in groups.iter().enumerate() {
                let c = group.channel;
                let s2c = pooled[c].0 / pooled[c].1.max(1.0);
                let nu = if options.noise == NoiseModel::PerTrial { NOISE_POOLING_ROWS } else { 0.0 };
                let next = ((e2[g] + nu * s2c) / (dof[g] + nu)).max(floor[c]);
                change = change.max((next / sigma2[g]).ln().abs());
                sigma2[g] = next;
            }
            if options.correlation {
                let sums: Vec<(f64, f64, f64)> =
                    groups.iter().enumerate().map(|(g, gr)| lag1_sums(gr, &theta, var[g])).collect();
                let mut pooled = [(0.0f64, 0.0f64); 6];
                for (g, group) in groups.iter().enumerate() {
                    pooled[group.channel].0 += sums[g].0;
                    pooled[group.channel].1 += sums[g].1;
                }
                for (g, group) in groups.iter().enumerate() {
                    let (num, den, n) = sums[g];
                    let (pn, pd) = pooled[group.channel];
                    let rho_c = if pd > 0.0 { pn / pd } else { 0.0 };
                    let own = if den > 0.0 { num / den } else { rho_c };
                    let nu = if options.noise == NoiseModel::PerTrial { NOISE_POOLING_ROWS } else { 0.0 };
                    let r = ((n * own + nu * rho_c) / (n + nu).max(1e-300)).clamp(0.0, 0.95);
                    let next_kappa = (1.0 + r) / (1.0 - r);
                    change = change.max((next_kappa / kappa[g]).ln().abs());
                    kappa[g] = next_kappa;
                    rho[g] = r;
                }
            }
            if by_trial {
                // Overdispersion between trials: each trial's score s_t = Σ_g Ψ_gᵀ r_g (whitened rows at the
                // estimate) has, under the noise model, covariance H_t, so Σ_t s_tᵀ H_post⁻¹ s_t should be about γ
                // (the parameters the data determine). Kinematics in error the same way along a trial (a borrowed
                // repetition) make it many times larger: the data are then tempered by γ / D (a quasi-likelihood
                // dispersion with the trials as independent clusters).
                let x = DVector::from_column_slice(&theta);
                let mut scores = vec![DVector::<f64>::zeros(pe); n_trials];
                let mut gamma_data = 0.0;
                for (g, group) in groups.iter().enumerate() {
                    let rows = m.rows(ranges[g].start, ranges[g].len());
                    let a = rows.columns(0, pe);
                    let r: DVector<f64> = rows.column(pe) - a * &x;
                    // Undo this pass's tempering (rows scale by √τ): the dispersion is that of the untempered rows.
                    scores[group.trials[0]] += a.transpose() * r / scale;
                    gamma_data += (a * &r_inv).norm_squared() / scale;
                }
                let d: f64 = scores.iter().map(|s| (r_inv.transpose() * s).norm_squared()).sum();
                let dispersion = (d / gamma_data.max(1e-12)).max(1.0);
                log::trace!("session: raw dispersion {:.4}, γ {:.1}", d / gamma_data.max(1e-12), gamma_data);
                overdispersion = dispersion;
                // The kinematic error's part shared by all trials does not average out over them: with a shared
                // variance `shared_kinematic_error` times the part that varies between trials (the excess the
                // dispersion measures, counted only beyond its own sampling spread), the session estimate's error
                // variance is that of one trial's worth of it, n_trials times the dispersion's share (the design
                // effect of one cluster holding every trial).
                let excess = (dispersion - 1.0 - DISPERSION_NOISE_Z * (2.0 / gamma_data.max(1e-12)).sqrt()).max(0.0);
                let shared = options.shared_kinematic_error * n_trials as f64 * excess;
                let unbounded = (1.0 / (dispersion + shared)).clamp(1e-6, 1.0);
                data_weight_bounded = unbounded > options.max_data_weight;
                let next = unbounded.min(options.max_data_weight);
                change = change.max((next / temper).ln().abs());
                temper = next;
            }
        }
        if conflict_stage {
            // Prior–data conflict: under the model, the posterior mean's distance from the prior mean in the
            // prior's metric, m² = ‖L₀⁻¹(Φ̂ − Φ₀)‖², has expectation γ = p − tr(Σ₀⁻¹ Σ_post) (its prior-predictive
            // covariance is Σ₀ − Σ_post). An estimate further from the tables than their published spread allows
            // is taken as the kinematics' error, not the subject's exceptionality: the data are tempered until
            // m² ≤ γ (m² falls about as τ², γ as τ, so the ratio about as τ).
            // Φ's rows and columns only: the tables' spreads say nothing of the kinematic offsets.
            let x = DVector::from_column_slice(&theta[..p]);
            let lp = prior_rows.view((0, 0), (p, p));
            let m2 = (lp * &x - prior_rows.view((0, pe), (p, 1))).norm_squared();
            let gamma_prior = (p as f64 - (lp * r_inv.rows(0, p)).norm_squared()).max(1e-9);
            let ratio = m2 / gamma_prior;
            // m² fluctuates by at most √(2γ) about γ: only a distance beyond PRIOR_CONFLICT_Z of those is a conflict.
            let threshold = 1.0 + PRIOR_CONFLICT_Z * (2.0 / gamma_prior).sqrt();
            log::trace!("session: prior conflict m²/γ {ratio:.4} (threshold {threshold:.4}), γ {gamma_prior:.2}");
            let next = (conflict * threshold / ratio.max(1e-12)).clamp(1e-6, 1.0);
            change = change.max((next / conflict).ln().abs());
            conflict = next;
        }
        last_change = change;
        let out_of_iterations = iterations >= options.max_noise_iterations.max(1);
        if change < 1e-3 && !conflict_stage && options.prior_conflict && !out_of_iterations {
            conflict_stage = true;
            continue;
        }
        if change < 1e-3 || out_of_iterations {
            break;
        }
    }
    log::debug!("session: data tempering {temper:?} × prior conflict {conflict:?} after {iterations} iterations");
    for (j, o) in options.kinematic_offsets.iter().enumerate() {
        log::debug!(
            "session: kinematic offset {} {:.2}° (prior σ {:.2}°)",
            o.joint,
            theta[p + j].to_degrees(),
            o.sd.to_degrees()
        );
    }
    if kin_floor.iter().any(|&f| f > 0.0) {
        let binding = (0..ng).filter(|&g| kin_floor[g] > sigma2[g] * kappa[g]).count();
        let ratio: f64 = (0..ng).map(|g| kin_floor[g] / (sigma2[g] * kappa[g])).sum::<f64>() / ng.max(1) as f64;
        log::debug!(
            "session: the propagated kinematic variance exceeds the residuals' in {binding} of {ng} trial-channels (mean ratio {ratio:.3})"
        );
    }
    let conflict_tempering = conflict;
    let temper = temper * conflict;
    // Final solve at the converged variances.
    let var: Vec<f64> =
        (0..ng).map(|g| (sigma2[g] * kappa[g]).max(kin_floor[g]) / (options.data_scale * temper)).collect();
    let (m, _) = build(&var);
    r_post = triangular_factor(m);
    let (x, inv) = solve_triangular(&r_post, pe)?;
    theta = x;
    r_inv = inv;
    let cov_theta = &r_inv * r_inv.transpose();
    let cov = cov_theta.view((0, 0), (p, p)).into_owned();
    let mut phi = theta[..p].to_vec();
    // Physical consistency: the MAP over consistent bodies minimises ‖R Φ − z‖² (the whole posterior folded in R;
    // with shared offsets, Φ's marginal posterior: the offsets follow Φ at their conditional MAP).
    let mut constraint_active = false;
    if options.consistent && !all_consistent(&phi, layout) {
        let marginal = if nd == 0 { r_post.clone() } else { marginal_factor(&r_post, p, nd) };
        phi = consistent_map(&marginal, p, &phi, &prior.mean)?;
        constraint_active = true;
        if nd > 0 {
            // δ at its conditional MAP given the consistent Φ: R₂₂ δ = z₂ − R₂₁ Φ (R upper triangular on [Φ | δ]).
            let r22 = r_post.view((p, p), (nd, nd)).into_owned();
            let rhs = r_post.view((p, pe), (nd, 1)).into_owned()
                - r_post.view((p, 0), (nd, p)) * DVector::from_column_slice(&phi);
            let d = crate::linalg::solve_upper_triangular(&r22, &DMatrix::from_column_slice(nd, 1, rhs.as_slice()))?;
            theta = phi.iter().copied().chain(d.iter().copied()).collect();
        } else {
            theta = phi.clone();
        }
    }
    // Offsets, noise and correlation per trial at the estimate.
    for (g, group) in groups.iter().enumerate() {
        let c = group.channel;
        for &t in &group.trials {
            summaries[t].noise_sd[c] = sigma2[g].sqrt();
            summaries[t].residual_correlation[c] = rho[g];
        }
        for (t, top) in &group.tops {
            let o = offsets_at(top, k, pe, &theta, 1.0 / var[g], options.offset_sd[c]);
            summaries[*t].offset[c] = o[0];
            if k >= 2 {
                summaries[*t].drift.get_or_insert([0.0; 6])[c] = o[1];
            }
        }
    }
    // Per channel: the rows-weighted mean variance and correlation of its groups.
    let mut noise_sd = [0.0; 6];
    let mut residual_correlation = [0.0; 6];
    let mut channel_misfit = [0.0; 6];
    for c in 0..6 {
        let (mut s, mut r, mut n) = (0.0, 0.0, 0.0);
        for (g, group) in groups.iter().enumerate().filter(|(_, gr)| gr.channel == c) {
            let w = group.rows as f64;
            s += w * sigma2[g];
            r += w * rho[g];
            n += w;
            channel_misfit[c] += group.misfit(k, pe, &theta, 1.0 / var[g], options.offset_sd[c]);
        }
        noise_sd[c] = (s / n.max(1.0)).sqrt();
        residual_correlation[c] = r / n.max(1.0);
    }
    let residual = residual_stats(acc, |c| channel_misfit[c]);
    let kmat = base.regrouping_matrix(p);
    let base_values = base.from_standard(&phi);
    let base_cov = &kmat * &cov * kmat.transpose();
    let segments = segments(layout, &phi, &cov, prior);
    let sv = crate::linalg::svd(&r_post.view((0, 0), (p, p)).into_owned())?.singular_values;
    let condition_number = sv[0] / sv[sv.len() - 1];
    let mut warnings = Vec::new();
    if last_change >= 1e-3 {
        warnings.push(format!(
            "the noise variances and the data tempering did not settle in {iterations} iterations (last relative \
             change {last_change:.2e}): the estimate is that of the last iteration"
        ));
    }
    if conflict_tempering < CONFLICT_WARNING {
        warnings.push(format!(
            "the prior–data conflict weighed the data {conflict_tempering:.1e}: where the data determine the subject \
             best, it lies further from the prior than the prior's spread allows, so the estimate is nearly the \
             prior's. With the subject's own kinematics leave the conflict off; for an exceptional subject widen \
             the prior (--prior-spread)"
        ));
    }
    if constraint_active {
        warnings.push(
            "the unconstrained MAP had a physically impossible body; the estimate is the MAP over consistent bodies"
                .to_string(),
        );
    }
    let identification = base_identification(
        base,
        layout,
        base_values,
        &base_cov,
        Some(phi.clone()),
        residual,
        condition_number,
        total_rows,
        noise_sd.iter().map(|s| s * s).sum::<f64>() / 6.0,
        options.negligible,
        Method::Bayes,
        warnings,
    );
    Ok(SessionResult {
        identification,
        layout: layout.clone(),
        base: base.clone(),
        standard_cov: Some(cov),
        base_cov,
        segments,
        noise_sd,
        residual_correlation,
        trials: summaries,
        estimator: Estimator::Bayes,
        iterations,
        constraint_active,
        data_tempering: temper,
        conflict_tempering,
        overdispersion,
        data_weight_bounded,
        frame: SessionFrame::world(),
        kinematic_offsets: options
            .kinematic_offsets
            .iter()
            .enumerate()
            .map(|(j, o)| OffsetEstimate {
                joint: o.joint.clone(),
                value: theta[p + j],
                sd: cov_theta[(p + j, p + j)].sqrt(),
                prior_sd: o.sd,
            })
            .collect(),
        kinematic_gains: options
            .kinematic_gains
            .iter()
            .enumerate()
            .map(|(j, o)| {
                let j = j + options.kinematic_offsets.len();
                OffsetEstimate {
                    joint: o.joint.clone(),
                    value: theta[p + j],
                    sd: cov_theta[(p + j, p + j)].sqrt(),
                    prior_sd: o.sd,
                }
            })
            .collect(),
        kinematic_variance: kin_var.to_vec(),
    })
}

#[allow(clippy::too_many_arguments)]
fn solve_ols(
    layout: &ParameterLayout,
    base: &BaseParameters,
    acc: &[ChannelAcc],
    nuisance: &[[Option<NuisanceRows>; 6]],
    mut summaries: Vec<TrialSummary>,
    options: &SessionOptions,
    total_rows: usize,
    free_offsets: usize,
) -> Result<SessionResult> {
    let p = layout.len();
    let k = options.offsets.columns();
    let nb = base.len();
    // Without a prior nothing else determines the parameters: fewer rows than unknowns is not an estimate.
    let unknowns = nb + 6 * free_offsets;
    if 6 * acc[0].rows < unknowns {
        return Err(Error::invalid(
            "ols",
            format!(
                "{} rows (6 channels × {} after the parallel filter keeps about 2·cutoff samples per second) for {nb} \
                 base parameters{}: the data do not determine them, and least squares would return a guess that \
                 fits them exactly. Give longer or more trials, or identify under a prior (identify --method bayes; \
                 pipeline and batch: the subject's mass and height)",
                6 * acc[0].rows,
                acc[0].rows,
                if free_offsets > 0 { format!(" and {} plate offsets", 6 * free_offsets) } else { String::new() }
            ),
        ));
    }
    // Flat offsets absorb their rows, so only the folded factors remain; restrict to the base columns.
    let mut cols: Vec<usize> = base.independent.clone();
    cols.push(p);
    let mut stacked = DMatrix::zeros(6 * (p + 1), nb + 1);
    for c in 0..6 {
        stacked.view_mut((c * (p + 1), 0), (p + 1, nb + 1)).copy_from(&acc[c].r.select_columns(&cols));
    }
    let r = triangular_factor(stacked);
    let (xb, rinv) = solve_triangular(&r, nb)?;
    let mut phi = vec![0.0; p];
    for (i, &c) in base.independent.iter().enumerate() {
        phi[c] = xb[i];
    }
    let tops: Vec<Vec<Option<&DMatrix<f64>>>> =
        (0..6).map(|c| nuisance.iter().map(|t| t[c].as_ref().map(|n| &n.top)).collect()).collect();
    let misfit: Vec<f64> = (0..6).map(|c| channel_misfit(&acc[c], &tops[c], k, p, &phi, 1.0, f64::INFINITY)).collect();
    let rows = 6 * acc[0].rows;
    // Each trial's flat offsets take k degrees of freedom per channel.
    let dof = (rows as f64 - nb as f64 - 6.0 * free_offsets as f64).max(1.0);
    let s2 = misfit.iter().sum::<f64>() / dof;
    let base_cov = &rinv * rinv.transpose() * s2;
    for (t, s) in summaries.iter_mut().enumerate() {
        for c in 0..6 {
            if let Some(top) = &nuisance[t][c] {
                let o = offsets_at(&top.top, k, p, &phi, 1.0, f64::INFINITY);
                s.offset[c] = o[0];
            }
        }
    }
    let residual = residual_stats(acc, |c| misfit[c]);
    let sv = crate::linalg::svd(&r.view((0, 0), (nb, nb)).into_owned())?.singular_values;
    let identification = base_identification(
        base,
        layout,
        xb,
        &base_cov,
        None,
        residual,
        sv[0] / sv[sv.len() - 1],
        total_rows,
        s2,
        options.negligible,
        Method::Ols,
        Vec::new(),
    );
    Ok(SessionResult {
        identification,
        layout: layout.clone(),
        base: base.clone(),
        standard_cov: None,
        base_cov,
        segments: Vec::new(),
        noise_sd: [s2.sqrt(); 6],
        residual_correlation: [0.0; 6],
        trials: summaries,
        estimator: Estimator::Ols,
        iterations: 1,
        constraint_active: false,
        data_tempering: 1.0,
        conflict_tempering: 1.0,
        overdispersion: 1.0,
        data_weight_bounded: false,
        frame: SessionFrame::world(),
        kinematic_offsets: Vec::new(),
        kinematic_gains: Vec::new(),
        kinematic_variance: Vec::new(),
    })
}

fn residual_stats(acc: &[ChannelAcc], misfit: impl Fn(usize) -> f64) -> Vec<ChannelStats> {
    (0..6)
        .map(|c| {
            let n = acc[c].rows.max(1) as f64;
            let var = (acc[c].sum_sq / n - (acc[c].sum / n).powi(2)).max(0.0);
            let rms = (misfit(c) / n).sqrt();
            ChannelStats {
                name: CHANNELS[c],
                rms,
                normalized_rms: if var > 0.0 { rms / var.sqrt() } else { f64::NAN },
                measured_std: var.sqrt(),
            }
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn base_identification(
    base: &BaseParameters,
    layout: &ParameterLayout,
    base_values: Vec<f64>,
    base_cov: &DMatrix<f64>,
    standard: Option<Vec<f64>>,
    residual: Vec<ChannelStats>,
    condition_number: f64,
    samples: usize,
    sigma2: f64,
    negligible: f64,
    method: Method,
    warnings: Vec<String>,
) -> Identification {
    let nb = base.len();
    let names = layout.names();
    let relative_std: Vec<f64> =
        (0..nb).map(|i| 100.0 * base_cov[(i, i)].max(0.0).sqrt() / base_values[i].abs()).collect();
    let classes = Class::classify(&base_values, &relative_std, negligible);
    let identified_percent = Class::identified_percent(&classes);
    let total_mass = match &standard {
        Some(phi) => Some((0..layout.bodies.len()).map(|b| phi[10 * b]).sum()),
        None => super::identify::total_mass_of_base(base, layout, &base_values),
    };
    Identification {
        method,
        base_names: base.names.clone(),
        base_columns: base.independent.iter().map(|&k| names[k].clone()).collect(),
        base_values,
        relative_std,
        classes,
        identified_percent,
        condition_number,
        total_mass,
        residual,
        sigma2,
        samples,
        standard,
        standard_names: names,
        lambda: None,
        unconstrained_base_values: None,
        warnings,
    }
}

fn all_consistent(phi: &[f64], layout: &ParameterLayout) -> bool {
    (0..layout.bodies.len())
        .all(|b| StandardParams(phi[10 * b..10 * b + 10].try_into().unwrap()).is_physically_consistent())
}

/// Levenberg–Marquardt on ‖R Φ(θ) − z‖² over the log-Cholesky parameters θ of every body, from the projected
/// unconstrained MAP.
fn consistent_map(r_post: &DMatrix<f64>, p: usize, phi_map: &[f64], prior_mean: &[f64]) -> Result<Vec<f64>> {
    let rr = r_post.view((0, 0), (p, p)).into_owned();
    let z = r_post.view((0, p), (p, 1)).column(0).into_owned();
    let ata = rr.transpose() * &rr;
    let atb = rr.transpose() * &z;
    let start: Vec<f64> = (0..p / 10)
        .flat_map(|b| {
            let body = &phi_map[10 * b..10 * b + 10];
            if StandardParams(body.try_into().unwrap()).is_physically_consistent() {
                body.to_vec()
            } else {
                prior_mean[10 * b..10 * b + 10].to_vec()
            }
        })
        .collect();
    super::identify::consistent_quadratic(&ata, &atb, z.norm_squared(), &start)
}

/// A square-root factor `[R_m | z_m]` (p × (p + 1)) of Φ's marginal posterior from the joint factor `r_post` on
/// `[Φ | δ | z]` (upper triangular, p + nd columns before z): its rows folded again with δ's columns first, so that
/// the trailing block is what is left of Φ once δ is eliminated. `‖R_m Φ − z_m‖²` is the joint misfit minimised
/// over δ, up to a constant: orthogonal throughout, no inverse of the covariance (for [`consistent_map`]).
fn marginal_factor(r_post: &DMatrix<f64>, p: usize, nd: usize) -> DMatrix<f64> {
    let pe = p + nd;
    let n = r_post.nrows();
    let mut m = DMatrix::zeros(n, pe + 1);
    m.view_mut((0, 0), (n, nd)).copy_from(&r_post.view((0, p), (n, nd)));
    m.view_mut((0, nd), (n, p)).copy_from(&r_post.view((0, 0), (n, p)));
    m.view_mut((0, pe), (n, 1)).copy_from(&r_post.view((0, pe), (n, 1)));
    triangular_factor(m).view((nd, nd), (p, p + 1)).into_owned()
}

/// Segment quantities and their σ by the delta method (the Jacobian of (m, c, I_c) with respect to the ten
/// standard parameters, by central differences).
fn segments(layout: &ParameterLayout, phi: &[f64], cov: &DMatrix<f64>, prior: &GaussianPrior) -> Vec<Segment> {
    let quantities = |p: &[f64]| -> [f64; 10] {
        let sp = StandardParams(p.try_into().unwrap());
        let m = sp.mass();
        let c = if m.abs() > 1e-12 { sp.first_moment() / m } else { Vector3::zeros() };
        let ic = sp.inertia_about_origin() - (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        [m, c.x, c.y, c.z, ic[(0, 0)], ic[(1, 1)], ic[(2, 2)], ic[(1, 2)], ic[(0, 2)], ic[(0, 1)]]
    };
    let sd_of = |p: &[f64], block: &SMatrix<f64, 10, 10>| -> [f64; 10] {
        let mut jac = SMatrix::<f64, 10, 10>::zeros();
        let scales = super::prior::body_scales(p);
        for kk in 0..10 {
            let h = 1e-7 * scales[kk];
            let mut a = p.to_vec();
            let mut b = p.to_vec();
            a[kk] += h;
            b[kk] -= h;
            let (qa, qb) = (quantities(&a), quantities(&b));
            for r in 0..10 {
                jac[(r, kk)] = (qa[r] - qb[r]) / (2.0 * h);
            }
        }
        let c = jac * block * jac.transpose();
        std::array::from_fn(|i| c[(i, i)].max(0.0).sqrt())
    };
    (0..layout.bodies.len())
        .map(|b| {
            let body = &phi[10 * b..10 * b + 10];
            let block = SMatrix::<f64, 10, 10>::from_fn(|i, j| cov[(10 * b + i, 10 * b + j)]);
            let q = quantities(body);
            let sd = sd_of(body, &block);
            let pm = &prior.mean[10 * b..10 * b + 10];
            let pq = quantities(pm);
            let psd = sd_of(pm, &prior.blocks[b]);
            Segment {
                body: layout.body_names[b].clone(),
                mass: q[0],
                mass_sd: sd[0],
                com: Vector3::new(q[1], q[2], q[3]),
                com_sd: Vector3::new(sd[1], sd[2], sd[3]),
                inertia: [q[4], q[5], q[6], q[7], q[8], q[9]],
                inertia_sd: [sd[4], sd[5], sd[6], sd[7], sd[8], sd[9]],
                prior_mass: pq[0],
                prior_mass_sd: psd[0],
                prior_com: Vector3::new(pq[1], pq[2], pq[3]),
                prior_com_sd: Vector3::new(psd[1], psd[2], psd[3]),
                prior_inertia: [pq[4], pq[5], pq[6], pq[7], pq[8], pq[9]],
                prior_inertia_sd: [psd[4], psd[5], psd[6], psd[7], psd[8], psd[9]],
                physically_consistent: StandardParams(body.try_into().unwrap()).is_physically_consistent(),
            }
        })
        .collect()
}

/// The wrench that standard parameters `phi` predict for a trajectory (ground on body, world axes, about the
/// world origin), sample by sample, computed in segments so memory stays bounded.
pub fn predict_standard(
    model: &Model,
    trajectory: &Trajectory,
    phi: &[f64],
    gravity: &Vector3<f64>,
    threads: usize,
) -> Result<WrenchSeries> {
    let layout = ParameterLayout::new(model)?;
    if phi.len() != layout.len() {
        return Err(Error::shape("standard parameters", layout.len(), phi.len()));
    }
    let x = DVector::from_column_slice(phi);
    let mut values = Vec::with_capacity(trajectory.len());
    let n = trajectory.len();
    let mut s0 = 0;
    while s0 < n {
        let s1 = (s0 + 4096).min(n);
        let seg = trajectory.samples(s0, s1);
        let y = stack_base_regressor(model, &layout, &seg, gravity, threads)?;
        let f = y * &x;
        for i in 0..seg.len() {
            values.push([0, 1, 2, 3, 4, 5].map(|c| f[6 * i + c]));
        }
        s0 = s1;
    }
    Ok(WrenchSeries { time: trajectory.time.clone(), values })
}

/// The kinematics a session would use for a trial (smoothed as the session options say, ends not trimmed),
/// for predicting unseen trials with the same pre-processing.
pub fn session_kinematics(
    model: &Model,
    file: &TrajectoryFile,
    wrench: &WrenchSeries,
    name: &str,
    options: &SessionOptions,
) -> Result<(Trajectory, usize)> {
    let layout = ParameterLayout::new(model)?;
    let prior_model = prior_body_model(model, &layout, options)?;
    let p = prepare_kinematics(model, file, wrench, name, options, prior_model.as_ref())?;
    Ok((p.trajectory, p.edge))
}

/// [`session_kinematics`] with the processing it chose: the cutoffs by the session's rule for this trial (the
/// kinematics cutoff at which the prior's body best explains the wrench, with a prior), the rate and the edge.
///
/// # Errors
/// Those of the session's per-trial preparation (times that disagree, a non-uniform rate, too few samples).
pub fn prepared_kinematics(
    model: &Model,
    file: &TrajectoryFile,
    wrench: &WrenchSeries,
    name: &str,
    options: &SessionOptions,
) -> Result<PreparedKinematics> {
    let layout = ParameterLayout::new(model)?;
    let prior_model = prior_body_model(model, &layout, options)?;
    prepare_kinematics(model, file, wrench, name, options, prior_model.as_ref())
}

/// The model's left/right body pairs (`<name>_l`/`<name>_r`, OpenSim's naming, or `l_<name>`/`r_<name>`,
/// builtin:human's) with their mirror about the sagittal plane: the body axis that is lateral (along the world's
/// y, dynid's left, at the neutral configuration) flips its first moment and the two products of inertia that
/// involve it.
///
/// # Errors
/// No pair; a pair whose frames are not both aligned with the world's axes at the neutral configuration (within
/// 0.1 of each axis), or whose lateral axes differ.
pub fn symmetric_pairs(model: &Model, layout: &ParameterLayout) -> Result<Vec<SymmetricPair>> {
    let mut ws = crate::model::Workspace::new(model);
    forward_kinematics(model, &mut ws, &model.neutral_configuration())?;
    let lateral = |k: usize| -> Result<usize> {
        let r = ws.body_poses[layout.bodies[k]].rotation.to_rotation_matrix();
        let y = r.matrix().transpose() * nalgebra::Vector3::y();
        let j = (0..3).max_by(|&a, &b| y[a].abs().total_cmp(&y[b].abs())).expect("three axes");
        if y[j].abs() < 0.995 {
            return Err(Error::invalid(
                format!("--symmetric: body {}", layout.body_names[k]),
                "its frame is not aligned with the world's axes at the neutral configuration: its mirror image is not defined",
            ));
        }
        Ok(j)
    };
    let mut pairs = Vec::new();
    for (l, name) in layout.body_names.iter().enumerate() {
        let right = if let Some(stem) = name.strip_suffix("_l") {
            format!("{stem}_r")
        } else if let Some(stem) = name.strip_prefix("l_") {
            format!("r_{stem}")
        } else {
            continue;
        };
        let Some(r) = layout.body_names.iter().position(|n| *n == right) else { continue };
        let (jl, jr) = (lateral(l)?, lateral(r)?);
        if jl != jr {
            return Err(Error::invalid(
                format!("--symmetric: bodies {name} and {right}"),
                "their lateral axes differ: they are not mirror images",
            ));
        }
        // (m, mSx, mSy, mSz, XX, YY, ZZ, YZ, XZ, XY)
        let mut mirror = [1.0; 10];
        mirror[1 + jl] = -1.0;
        let products = match jl {
            0 => [8, 9],
            1 => [7, 9],
            _ => [7, 8],
        };
        for k in products {
            mirror[k] = -1.0;
        }
        pairs.push(SymmetricPair { left: l, right: r, mirror });
    }
    if pairs.is_empty() {
        return Err(Error::invalid(
            "--symmetric",
            format!("model {} has no left/right body pairs (named NAME_l/NAME_r or l_NAME/r_NAME)", model.name()),
        ));
    }
    Ok(pairs)
}

/// The model with the prior mean's inertials, when there is a prior (for the kinematics-cutoff rule).
fn prior_body_model(model: &Model, layout: &ParameterLayout, options: &SessionOptions) -> Result<Option<Model>> {
    let Some(prior) = &options.prior else { return Ok(None) };
    let mut m = model.clone();
    for (k, &b) in layout.bodies.iter().enumerate() {
        let sp = StandardParams(prior.mean[10 * k..10 * k + 10].try_into().expect("10 parameters"));
        m = m.with_inertia(b, Some(sp.to_inertia()?))?;
    }
    Ok(Some(m))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The propagated kinematic variance against Monte Carlo: independent Gaussian errors of the listed angles,
    /// rates and accelerations, pushed through the prior body's exact
    /// wrench (not linearised), give per channel the variance [`kinematic_variance_at`] computes (20 000 draws:
    /// within 5 %, the Monte Carlo spread being 1 %; the errors small enough for first order to hold).
    #[test]
    fn the_propagated_kinematic_variance_is_the_monte_carlo_variance() {
        let model = crate::model::builtin("human:mass=70,height=1.75,sex=male").unwrap();
        let layout = ParameterLayout::new(&model).unwrap();
        let phi = layout.model_parameters(&model);
        let mut ws = DynamicsWorkspace::new(&model);
        let g = GRAVITY;
        // A small normal generator (xorshift64* and Box–Muller): the layers below `sim` have no random numbers.
        struct Normal(u64);
        impl Normal {
            fn uniform(&mut self) -> f64 {
                self.0 ^= self.0 >> 12;
                self.0 ^= self.0 << 25;
                self.0 ^= self.0 >> 27;
                ((self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
            }
            fn normal(&mut self) -> f64 {
                let (u, v) = (self.uniform(), self.uniform());
                (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
            }
        }
        let mut rng = Normal(0x9e37_79b9_7f4a_7c15);
        let mut q = model.neutral_configuration();
        let v: Vec<f64> = (0..model.nv()).map(|_| 0.8 * rng.normal()).collect();
        let a: Vec<f64> = (0..model.nv()).map(|_| 3.0 * rng.normal()).collect();
        let joints: Vec<KinematicOffset> = ["l_knee", "r_hip_y", "lumbar_x", "l_shoulder_z", "r_elbow"]
            .iter()
            .enumerate()
            .map(|(k, j)| KinematicOffset { joint: j.to_string(), sd: (0.5 + 0.4 * k as f64).to_radians() })
            .collect();
        for j in model.joints() {
            if matches!(j.kind, JointKind::Revolute { .. }) {
                q[j.q_index] = 0.4 * rng.normal();
            }
        }
        let coords = joint_velocity_coordinates(&model, &joints, "kinematic noise").unwrap();
        let tau = 0.3;
        let sds: Vec<[f64; 3]> = joints.iter().map(|o| [o.sd, o.sd / tau, 3.0 * o.sd / (tau * tau)]).collect();
        let u = kinematic_variance_at(&model, &layout, &mut ws, (&q, &v, &a), &coords, &sds, &phi, &g).unwrap();
        let f0 = wrench_of_parameters(&model, &layout, &mut ws, &q, &v, &a, &phi, &g).unwrap();
        let n = 20_000;
        let mut var = [0.0; 6];
        let (mut qq, mut vv, mut aa) = (q.clone(), v.clone(), a.clone());
        for _ in 0..n {
            qq.copy_from_slice(&q);
            vv.copy_from_slice(&v);
            aa.copy_from_slice(&a);
            for (&(cq, cv), sd) in coords.iter().zip(&sds) {
                qq[cq] += sd[0] * rng.normal();
                vv[cv] += sd[1] * rng.normal();
                aa[cv] += sd[2] * rng.normal();
            }
            let f = wrench_of_parameters(&model, &layout, &mut ws, &qq, &vv, &aa, &phi, &g).unwrap();
            for c in 0..6 {
                var[c] += (f[c] - f0[c]).powi(2) / n as f64;
            }
        }
        for c in 0..6 {
            assert!(u[c] > 0.0, "channel {c}: no propagated variance");
            assert!(
                (var[c] / u[c] - 1.0).abs() < 0.05,
                "channel {c}: Monte Carlo {} against propagated {}",
                var[c],
                u[c]
            );
        }
    }

    /// The marginal factor gives Φ's marginal posterior: its information is the inverse of the joint covariance's
    /// Φ block, and its solution the joint solution's Φ part (the top-left block, Φ's posterior given δ, is not).
    #[test]
    fn the_marginal_factor_is_the_marginal_posterior() {
        let (p, nd) = (5, 3);
        let pe = p + nd;
        let mut x = 0.37f64;
        let mut next = || {
            x = (x * 9301.0 + 0.4927).fract();
            x - 0.5
        };
        let rows = DMatrix::from_fn(40, pe + 1, |_, _| next());
        let r = triangular_factor(rows);
        let (theta, r_inv) = solve_triangular(&r, pe).unwrap();
        let cov = (&r_inv * r_inv.transpose()).view((0, 0), (p, p)).into_owned();
        let want = cov.try_inverse().unwrap();
        let m = marginal_factor(&r, p, nd);
        let info = m.view((0, 0), (p, p)).transpose() * m.view((0, 0), (p, p));
        assert!((&info - &want).norm() < 1e-9 * want.norm(), "{info} against {want}");
        let conditional = r.view((0, 0), (p, p)).transpose() * r.view((0, 0), (p, p));
        assert!((&conditional - &want).norm() > 1e-3 * want.norm(), "the test cannot tell the two apart");
        let (phi, _) = solve_triangular(&m, p).unwrap();
        for i in 0..p {
            assert!((phi[i] - theta[i]).abs() < 1e-10, "{phi:?} against {theta:?}");
        }
    }
}
