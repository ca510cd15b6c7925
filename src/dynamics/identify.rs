//! Identification of inertial parameters from a stacked regressor and measured wrenches.
//!
//! Methods:
//! - [`Method::Ols`]: ordinary least squares on the base parameters through the pseudo-inverse, `ΦB = YB1⁺ F`
//!   (report 3.1.1), computed as QR of YB1 then the SVD pseudo-inverse of R.
//! - [`Method::Wls`]: weighted least squares, each channel weighted by the inverse standard deviation of its OLS
//!   residual (two passes).
//! - [`Method::Prior`]: least squares on all standard parameters regularised toward a prior Φ₀,
//!   `min ‖Y Φ − F‖² + λ ‖D (Φ − Φ₀)‖²`, D scaling masses, first moments and inertias of each body by its prior
//!   mass m₀ and size ℓ (1/m₀, 1/(m₀ℓ), 1/(m₀ℓ²)); λ by blocked cross-validation unless given
//!   ([`cross_validated_lambda`]).
//! - [`Method::Bayes`]: not here — the session estimator of [`super::session`] (several trials, plate offsets,
//!   the anthropometric prior with its published spreads, noise estimated per channel); `dynid identify` routes
//!   it there and makes it the default whenever a prior exists.
//! - [`Method::Consistent`]: the same objective over physically consistent bodies only — every pseudo-inertia
//!   positive definite through the log-Cholesky parametrisation (Rucker & Wensing 2022) — solved by
//!   Levenberg–Marquardt from the (projected) prior.
//!
//! Statistics (report Figure 21): σ² = ‖F − YΦ‖² / (rows − columns), cov = σ² (YᵀY)⁻¹ on the base parameters,
//! relative standard deviations 100·σᵢ/|Φᵢ| and their classes, the condition number of YB1, and the wrench
//! reconstruction F̂ = YB1 Φ̂ with per-channel RMS and normalised RMS (eqs. 4.1–4.2).

use super::base::BaseParameters;
use super::params::{ParameterLayout, StandardParams};
use crate::linalg::{qr, svd};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector, Matrix4};

/// The wrench channels, in row order.
pub const CHANNELS: [&str; 6] = ["fx", "fy", "fz", "mx", "my", "mz"];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    Ols,
    Wls,
    Prior,
    Consistent,
    /// The session estimator's MAP under the anthropometric prior ([`super::session`]).
    Bayes,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Ols => "ols",
            Method::Wls => "wls",
            Method::Prior => "prior",
            Method::Consistent => "consistent",
            Method::Bayes => "bayes",
        }
    }
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "ols" => Ok(Method::Ols),
            "wls" => Ok(Method::Wls),
            "prior" => Ok(Method::Prior),
            "consistent" => Ok(Method::Consistent),
            "bayes" => Ok(Method::Bayes),
            _ => Err(Error::invalid(
                "identification method",
                format!("unknown method {s:?}; expected bayes, ols, wls, prior or consistent"),
            )),
        }
    }
}

/// The report's classes of relative standard deviation (Figure 21).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    Below5,
    From5To10,
    Above10,
    /// |value| below [`IdentifyOptions::negligible`]: too small for a relative error to mean anything.
    Negligible,
}

impl Class {
    /// The class of each base parameter from its value and relative standard deviation (percent).
    pub fn classify(values: &[f64], relative_std: &[f64], negligible: f64) -> Vec<Class> {
        values
            .iter()
            .zip(relative_std)
            .map(|(v, r)| {
                if v.abs() < negligible {
                    Class::Negligible
                } else if *r < 5.0 {
                    Class::Below5
                } else if *r <= 10.0 {
                    Class::From5To10
                } else {
                    Class::Above10
                }
            })
            .collect()
    }
    /// Share of parameters not in the > 10 % class, percent.
    pub fn identified_percent(classes: &[Class]) -> f64 {
        100.0 * classes.iter().filter(|c| **c != Class::Above10).count() as f64 / classes.len().max(1) as f64
    }
    pub fn label(self) -> &'static str {
        match self {
            Class::Below5 => "<5%",
            Class::From5To10 => "5-10%",
            Class::Above10 => ">10%",
            Class::Negligible => "negligible",
        }
    }
}

/// Options for [`identify`].
#[derive(Clone, Debug)]
pub struct IdentifyOptions {
    pub method: Method,
    /// Prior standard parameters Φ₀ (layout order), required by `Prior` and `Consistent`.
    pub prior: Option<Vec<f64>>,
    /// Regularisation weight λ; `None`: chosen by blocked cross-validation (see [`cross_validated_lambda`]).
    pub lambda: Option<f64>,
    /// |value| below which a base parameter is classed negligible, SI units (kg, kg·m, kg·m²). Default 1e-4.
    pub negligible: f64,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        IdentifyOptions { method: Method::Ols, prior: None, lambda: None, negligible: 1e-4 }
    }
}

/// Residual statistics of one wrench channel.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelStats {
    pub name: &'static str,
    /// RMS of measured − reconstructed, N or N·m.
    pub rms: f64,
    /// RMS error divided by the standard deviation of the measured channel.
    pub normalized_rms: f64,
    pub measured_std: f64,
}

/// The result of an identification.
#[derive(Clone, Debug)]
pub struct Identification {
    pub method: Method,
    pub base_names: Vec<String>,
    /// Representative standard parameter of each base parameter (its regressor column).
    pub base_columns: Vec<String>,
    pub base_values: Vec<f64>,
    /// 100·σᵢ/|ΦBᵢ|, percent.
    pub relative_std: Vec<f64>,
    pub classes: Vec<Class>,
    /// Share of base parameters not in the > 10 % class, percent.
    pub identified_percent: f64,
    pub condition_number: f64,
    /// Total mass, kg, when it is identifiable from the base parameters (always for a floating base).
    pub total_mass: Option<f64>,
    pub residual: Vec<ChannelStats>,
    pub sigma2: f64,
    pub samples: usize,
    /// Full standard parameters (layout order) for `Prior` and `Consistent`.
    pub standard: Option<Vec<f64>>,
    pub standard_names: Vec<String>,
    pub lambda: Option<f64>,
    /// The unconstrained (OLS) base parameters, reported beside a consistent result.
    pub unconstrained_base_values: Option<Vec<f64>>,
    pub warnings: Vec<String>,
}

fn check_system(y: &DMatrix<f64>, f: &DVector<f64>, what: &str) -> Result<()> {
    if y.nrows() != f.len() {
        return Err(Error::shape(format!("{what}: wrench rows"), y.nrows(), f.len()));
    }
    if !y.nrows().is_multiple_of(6) {
        return Err(Error::invalid(what, format!("{} rows is not a whole number of 6-row samples", y.nrows())));
    }
    if let Some(i) = f.iter().position(|x| !x.is_finite()) {
        return Err(Error::invalid(
            format!("{what}: wrench"),
            format!("sample {}, channel {} is not finite", i / 6, CHANNELS[i % 6]),
        ));
    }
    Ok(())
}

/// Least squares through QR and the SVD pseudo-inverse of R: returns (x, singular values of A, numerical rank,
/// the pseudo-inverse of R for the covariance).
struct LeastSquares {
    x: DVector<f64>,
    singular_values: DVector<f64>,
    rank: usize,
    /// (AᵀA)⁺ = R⁺ R⁺ᵀ.
    ata_pinv: DMatrix<f64>,
}

fn least_squares(a: &DMatrix<f64>, b: &DVector<f64>) -> Result<LeastSquares> {
    let n = a.ncols();
    let f = qr(a, false)?;
    let r = f.r().rows(0, n).into_owned();
    let mut qtb = DMatrix::from_column_slice(b.len(), 1, b.as_slice());
    f.apply_qt(&mut qtb);
    let rhs = qtb.rows(0, n).into_owned();
    let pinv = crate::linalg::pseudo_inverse(&r, None)?;
    let x = &pinv.matrix * rhs;
    let ata_pinv = &pinv.matrix * pinv.matrix.transpose();
    Ok(LeastSquares { x: x.column(0).into_owned(), singular_values: pinv.singular_values, rank: pinv.rank, ata_pinv })
}

/// Identifies from a full stacked regressor `y` (6N × layout.len(), from
/// [`super::regressor::stack_base_regressor`]) and stacked wrenches `f` (6N: fx..mz per sample).
pub fn identify(
    y: &DMatrix<f64>,
    f: &DVector<f64>,
    layout: &ParameterLayout,
    base: &BaseParameters,
    options: &IdentifyOptions,
) -> Result<Identification> {
    check_system(y, f, "identify")?;
    if y.ncols() != layout.len() {
        return Err(Error::shape("identify: regressor columns", layout.len(), y.ncols()));
    }
    let yb = base.select_columns(y);
    let (rows, nb) = yb.shape();
    let samples = rows / 6;
    if rows <= nb {
        return Err(Error::invalid(
            "identify",
            format!(
                "{samples} samples give {rows} equations for {nb} base parameters; at least {} samples are needed",
                nb / 6 + 1
            ),
        ));
    }
    let standard_names = layout.names();
    let base_columns: Vec<String> = base.independent.iter().map(|&k| standard_names[k].clone()).collect();
    let mut warnings = Vec::new();

    // Unconstrained least squares (always: it gives the conditioning, the excitation check and σ²).
    let ols = least_squares(&yb, f)?;
    let sv = &ols.singular_values;
    let condition_number = sv[0] / sv[sv.len() - 1];
    if ols.rank < nb {
        let unexcited = unexcited_parameters(&yb, &base.names)?;
        warnings.push(format!(
            "the trajectory does not excite {} of {nb} base parameters (rank {} of YB1); the least-squares values of these are minimum-norm, not identified: {}",
            nb - ols.rank,
            ols.rank,
            unexcited.join("; ")
        ));
    }

    let (base_values, cov_diag, sigma2, standard, lambda, unconstrained) = match options.method {
        Method::Ols => {
            let (s2, cov) = ols_stats(&yb, f, &ols.x, &ols.ata_pinv, ols.rank);
            (ols.x.as_slice().to_vec(), cov, s2, None, None, None)
        }
        Method::Wls => {
            let mut x = ols.x.clone();
            let mut weights = [1.0; 6];
            let mut last = None;
            for _ in 0..2 {
                let e = f - &yb * &x;
                for c in 0..6 {
                    let ss: f64 = (0..samples).map(|i| e[6 * i + c].powi(2)).sum();
                    let var = ss / (samples as f64 - nb as f64 / 6.0).max(1.0);
                    weights[c] = if var > 0.0 { 1.0 / var.sqrt() } else { 1.0 };
                }
                let mut yw = yb.clone();
                let mut fw = f.clone();
                for i in 0..rows {
                    let w = weights[i % 6];
                    yw.row_mut(i).scale_mut(w);
                    fw[i] *= w;
                }
                let ls = least_squares(&yw, &fw)?;
                x = ls.x.clone();
                last = Some((yw, fw, ls));
            }
            let (yw, fw, ls) = last.expect("two passes ran");
            let (s2, cov) = ols_stats(&yw, &fw, &ls.x, &ls.ata_pinv, ls.rank);
            (x.as_slice().to_vec(), cov, s2, None, None, None)
        }
        Method::Bayes => {
            return Err(Error::invalid(
                "method bayes",
                "is the session estimator: call dynamics::session::identify_session (dynid identify routes it there)",
            ));
        }
        Method::Prior | Method::Consistent => {
            let prior = options.prior.as_ref().ok_or_else(|| {
                Error::invalid(
                    format!("method {}", options.method.name()),
                    "needs a prior model (its inertials are the prior Φ₀): pass one (for the CLI, --prior MODEL)",
                )
            })?;
            if prior.len() != layout.len() {
                return Err(Error::shape("prior standard parameters", layout.len(), prior.len()));
            }
            let scale = parameter_scales(prior, layout)?;
            let lambda = match options.lambda {
                Some(l) => l,
                None => cross_validated_lambda(y, f, prior, &scale, CV_FOLDS)?,
            };
            let reg = regularized(y, f, prior, &scale, lambda)?;
            let (phi, lambda) = if options.method == Method::Prior {
                (reg.phi.clone(), reg.lambda)
            } else {
                (consistent(y, f, prior, &scale, reg.lambda)?, reg.lambda)
            };
            let base_vals = base.from_standard(&phi);
            let e = f - y * DVector::from_column_slice(&phi);
            let dof = (rows as f64 - reg.effective_parameters).max(1.0);
            let s2 = e.norm_squared() / dof;
            // Covariance of the regularised estimate (sandwich form), mapped to the base parameters.
            let k = base.regrouping_matrix(layout.len());
            let ks = &k * DMatrix::from_diagonal(&DVector::from_column_slice(&scale));
            let cov_base = &ks * &reg.cov_z_unit * ks.transpose() * s2;
            let cov = (0..nb).map(|i| cov_base[(i, i)].max(0.0)).collect();
            let unconstrained = (options.method == Method::Consistent).then(|| ols.x.as_slice().to_vec());
            (base_vals, cov, s2, Some(phi), Some(lambda), unconstrained)
        }
    };

    let relative_std: Vec<f64> =
        base_values.iter().zip(&cov_diag).map(|(v, c): (&f64, &f64)| 100.0 * c.sqrt() / v.abs()).collect();
    let classes = Class::classify(&base_values, &relative_std, options.negligible);
    let identified_percent = Class::identified_percent(&classes);
    let fitted = &yb * DVector::from_column_slice(&base_values);
    let residual = channel_stats(f, &fitted);
    let total_mass = match &standard {
        Some(phi) => Some((0..layout.bodies.len()).map(|b| phi[10 * b]).sum()),
        None => total_mass_of_base(base, layout, &base_values),
    };
    if let Some(m) = total_mass
        && !(m > 0.0)
    {
        warnings.push(format!("the identified total mass {m:.3} kg is not positive"));
    }
    Ok(Identification {
        method: options.method,
        base_names: base.names.clone(),
        base_columns,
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
        standard_names,
        lambda,
        unconstrained_base_values: unconstrained,
        warnings,
    })
}

fn ols_stats(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    x: &DVector<f64>,
    ata_pinv: &DMatrix<f64>,
    rank: usize,
) -> (f64, Vec<f64>) {
    let e = b - a * x;
    let dof = (a.nrows() as f64 - rank as f64).max(1.0);
    let s2 = e.norm_squared() / dof;
    (s2, (0..x.len()).map(|i| s2 * ata_pinv[(i, i)]).collect())
}

/// Per-channel RMS and normalised RMS of measured − reconstructed.
pub fn channel_stats(measured: &DVector<f64>, reconstructed: &DVector<f64>) -> Vec<ChannelStats> {
    let n = measured.len() / 6;
    (0..6)
        .map(|c| {
            let mean = (0..n).map(|i| measured[6 * i + c]).sum::<f64>() / n as f64;
            let var = (0..n).map(|i| (measured[6 * i + c] - mean).powi(2)).sum::<f64>() / n as f64;
            let mse = (0..n).map(|i| (measured[6 * i + c] - reconstructed[6 * i + c]).powi(2)).sum::<f64>() / n as f64;
            let std = var.sqrt();
            ChannelStats {
                name: CHANNELS[c],
                rms: mse.sqrt(),
                normalized_rms: if std > 0.0 { mse.sqrt() / std } else { f64::NAN },
                measured_std: std,
            }
        })
        .collect()
}

/// Names of the base parameters that a rank-deficient YB1 does not determine (the columns a pivoted QR puts last).
fn unexcited_parameters(yb: &DMatrix<f64>, names: &[String]) -> Result<Vec<String>> {
    let f = qr(yb, true)?;
    let rank = f.rank(1e-9);
    Ok(f.perm[rank..].iter().map(|&k| names[k].clone()).collect())
}

/// The total mass as a combination of base parameters, when the mass-sum vector lies in the row space of the
/// regrouping matrix.
pub(crate) fn total_mass_of_base(base: &BaseParameters, layout: &ParameterLayout, values: &[f64]) -> Option<f64> {
    let p = layout.len();
    let k = base.regrouping_matrix(p);
    let mut c = DVector::zeros(p);
    for b in 0..layout.bodies.len() {
        c[10 * b] = 1.0;
    }
    // Solve Kᵀ a = c in the least-squares sense and accept only an exact solution.
    let kt = k.transpose();
    let pinv = crate::linalg::pseudo_inverse(&kt, None).ok()?;
    let a = &pinv.matrix * &c;
    if (&kt * &a - &c).norm() > 1e-8 * c.norm() {
        return None;
    }
    Some(a.iter().zip(values).map(|(x, v)| x * v).sum())
}

/// Scale of each standard parameter from the prior: m₀, m₀ℓ, m₀ℓ² per body, ℓ its radius of gyration about the
/// body origin (at least 1 cm), and m₀ at least 0.1 % of the total prior mass.
pub fn parameter_scales(prior: &[f64], layout: &ParameterLayout) -> Result<Vec<f64>> {
    let total: f64 = (0..layout.bodies.len()).map(|b| prior[10 * b].max(0.0)).sum();
    if !(total > 0.0) {
        return Err(Error::invalid("prior", "the prior's total mass is not positive"));
    }
    let mut s = vec![0.0; layout.len()];
    for b in 0..layout.bodies.len() {
        let p = StandardParams(prior[10 * b..10 * b + 10].try_into().expect("10 parameters"));
        let m = p.mass().max(1e-3 * total);
        let j = p.inertia_about_origin();
        let ell = (j.trace().max(0.0) / (2.0 * m)).sqrt().max(0.01);
        s[10 * b] = m;
        for k in 1..4 {
            s[10 * b + k] = m * ell;
        }
        for k in 4..10 {
            s[10 * b + k] = m * ell * ell;
        }
    }
    Ok(s)
}

/// Folds of the blocked cross-validation.
pub const CV_FOLDS: usize = 5;

/// The regularisation weight by blocked K-fold cross-validation: the trial is cut into K contiguous blocks of
/// samples; for each λ of a log grid the problem is solved without one block and scored on it, and the λ with
/// the smallest total prediction error wins (then refined by golden-section search in log λ).
///
/// Why not generalised cross-validation: GCV assumes independent residuals, and after parallel filtering (or
/// with any band-limited noise) neighbouring samples are strongly correlated, which makes GCV choose far too
/// small a λ (by about 60× on the 36-DOF human test of `tests/identify_noisy.rs`); contiguous blocks keep the
/// held-out samples nearly independent of the training ones, which is the standard remedy for time series
/// (Burman, Chow & Nolan 1994; Bergmeir & Benítez 2012). Each fold costs one QR and one SVD; each λ then costs
/// only products with the held-out rows.
pub fn cross_validated_lambda(
    y: &DMatrix<f64>,
    f: &DVector<f64>,
    prior: &[f64],
    scale: &[f64],
    folds: usize,
) -> Result<f64> {
    let samples = y.nrows() / 6;
    let p = y.ncols();
    let folds = folds.clamp(2, samples.max(2));
    let phi0 = DVector::from_column_slice(prior);
    let r = f - y * &phi0;
    let mut ys = y.clone();
    for (j, s) in scale.iter().enumerate() {
        ys.column_mut(j).scale_mut(*s);
    }
    struct Fold {
        v: DMatrix<f64>,
        sigma: Vec<f64>,
        ub: Vec<f64>,
        held_y: DMatrix<f64>,
        held_r: DVector<f64>,
    }
    let mut data = Vec::with_capacity(folds);
    let mut smax: f64 = 0.0;
    for k in 0..folds {
        let (lo, hi) = (k * samples / folds, (k + 1) * samples / folds);
        let train: Vec<usize> = (0..samples).filter(|i| *i < lo || *i >= hi).flat_map(|i| 6 * i..6 * i + 6).collect();
        let held: Vec<usize> = (lo..hi).flat_map(|i| 6 * i..6 * i + 6).collect();
        if train.len() < p.min(6) || held.is_empty() {
            continue;
        }
        let yt = ys.select_rows(&train);
        let fq = qr(&yt, false)?;
        let kdim = p.min(yt.nrows());
        let rmat = fq.r().rows(0, kdim).into_owned();
        let mut qtr = DMatrix::from_iterator(train.len(), 1, train.iter().map(|&i| r[i]));
        fq.apply_qt(&mut qtr);
        let b = qtr.rows(0, kdim).column(0).into_owned();
        let s = svd(&rmat)?;
        let ub = (s.u.transpose() * &b).as_slice().to_vec();
        smax = smax.max(s.singular_values[0]);
        data.push(Fold {
            v: s.v,
            sigma: s.singular_values.as_slice().to_vec(),
            ub,
            held_y: ys.select_rows(&held),
            held_r: DVector::from_iterator(held.len(), held.iter().map(|&i| r[i])),
        });
    }
    if data.is_empty() || smax == 0.0 {
        return Err(Error::invalid("cross-validation", "too few samples to choose the regularisation weight"));
    }
    let score = |lam: f64| -> f64 {
        data.iter()
            .map(|fd| {
                let gains = DVector::from_iterator(
                    fd.sigma.len(),
                    fd.sigma
                        .iter()
                        .zip(&fd.ub)
                        .map(|(s, u)| if s * s + lam > 0.0 { s / (s * s + lam) * u } else { 0.0 }),
                );
                let z = &fd.v * gains;
                (&fd.held_r - &fd.held_y * z).norm_squared()
            })
            .sum()
    };
    let (lo, hi) = ((smax * smax * 1e-12).ln(), (smax * smax * 1e2).ln());
    let steps = 70;
    let mut best = (lo, f64::INFINITY);
    for k in 0..=steps {
        let l = lo + (hi - lo) * k as f64 / steps as f64;
        let sc = score(l.exp());
        if sc < best.1 {
            best = (l, sc);
        }
    }
    let h = (hi - lo) / steps as f64;
    let (mut a, mut c) = (best.0 - h, best.0 + h);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..40 {
        let x1 = c - g * (c - a);
        let x2 = a + g * (c - a);
        if score(x1.exp()) < score(x2.exp()) {
            c = x2;
        } else {
            a = x1;
        }
    }
    Ok((0.5 * (a + c)).exp())
}

struct Regularized {
    phi: Vec<f64>,
    lambda: f64,
    /// tr(H): the effective number of parameters.
    effective_parameters: f64,
    /// Covariance of z = D(Φ − Φ₀) per unit noise variance.
    cov_z_unit: DMatrix<f64>,
}

/// `min ‖Y Φ − F‖² + λ ‖D(Φ − Φ₀)‖²` with D = diag(1/scale), solved through QR and the SVD of R.
fn regularized(y: &DMatrix<f64>, f: &DVector<f64>, prior: &[f64], scale: &[f64], lam: f64) -> Result<Regularized> {
    if !(lam.is_finite() && lam >= 0.0) {
        return Err(Error::invalid("lambda", format!("must be a finite number >= 0, found {lam}")));
    }
    let n = y.nrows();
    let p = y.ncols();
    let phi0 = DVector::from_column_slice(prior);
    let r = f - y * &phi0;
    let mut ys = y.clone();
    for (j, s) in scale.iter().enumerate() {
        ys.column_mut(j).scale_mut(*s);
    }
    let fq = qr(&ys, false)?;
    let rmat = fq.r().rows(0, p.min(n)).into_owned();
    let mut qtr = DMatrix::from_column_slice(n, 1, r.as_slice());
    fq.apply_qt(&mut qtr);
    let b = qtr.rows(0, p.min(n)).column(0).into_owned();
    let s = svd(&rmat)?;
    let ub = s.u.transpose() * &b;
    let sig2: Vec<f64> = s.singular_values.iter().map(|x| x * x).collect();
    let trace: f64 = sig2.iter().map(|&s2| if s2 > 0.0 { s2 / (s2 + lam) } else { 0.0 }).sum();
    let mut z = DVector::zeros(p);
    let mut cov = DMatrix::zeros(p, p);
    for i in 0..sig2.len() {
        let si = s.singular_values[i];
        if sig2[i] + lam <= 0.0 || (lam == 0.0 && si <= 1e-12 * s.singular_values[0]) {
            continue;
        }
        let gain = si / (sig2[i] + lam);
        let vi = s.v.column(i);
        z += vi * (gain * ub[i]);
        cov.ger(gain * gain, &vi, &vi, 1.0);
    }
    let phi: Vec<f64> = (0..p).map(|j| prior[j] + scale[j] * z[j]).collect();
    Ok(Regularized { phi, lambda: lam, effective_parameters: trace, cov_z_unit: cov })
}

/// The log-Cholesky map θ (10) → standard parameters of a physically consistent body: U = e^α [[e^{d1}, s12,
/// s13, t1], [0, e^{d2}, s23, t2], [0, 0, e^{d3}, t3], [0, 0, 0, 1]], pseudo-inertia P = U Uᵀ.
fn theta_to_params(t: &[f64]) -> [f64; 10] {
    let e = t[0].exp();
    let u = Matrix4::new(
        t[1].exp(),
        t[4],
        t[6],
        t[7], //
        0.0,
        t[2].exp(),
        t[5],
        t[8], //
        0.0,
        0.0,
        t[3].exp(),
        t[9], //
        0.0,
        0.0,
        0.0,
        1.0,
    ) * e;
    StandardParams::from_pseudo_inertia(&(u * u.transpose())).0
}

/// The inverse map, after projecting the pseudo-inertia onto the positive-definite cone when needed.
fn params_to_theta(p: &[f64]) -> [f64; 10] {
    let mut pi = StandardParams(p.try_into().expect("10 parameters")).pseudo_inertia();
    let eig = pi.symmetric_eigen();
    let floor = 1e-8 * eig.eigenvalues.abs().max().max(1e-12);
    if eig.eigenvalues.min() <= floor {
        let clamped = eig.eigenvalues.map(|x| x.max(floor));
        pi = eig.eigenvectors * Matrix4::from_diagonal(&clamped) * eig.eigenvectors.transpose();
    }
    // P = U Uᵀ with U upper triangular: Cholesky of the reversed matrix.
    let rev = Matrix4::from_fn(|i, j| pi[(3 - i, 3 - j)]);
    let l = rev.cholesky().expect("projected pseudo-inertia is positive definite").l();
    let u = Matrix4::from_fn(|i, j| l[(3 - i, 3 - j)]);
    let e = u[(3, 3)];
    let un = u / e;
    [
        e.ln(),
        un[(0, 0)].ln(),
        un[(1, 1)].ln(),
        un[(2, 2)].ln(),
        un[(0, 1)],
        un[(1, 2)],
        un[(0, 2)],
        un[(0, 3)],
        un[(1, 3)],
        un[(2, 3)],
    ]
}

/// Levenberg–Marquardt on ‖YΦ(θ) − F‖² + λ‖D(Φ(θ) − Φ₀)‖² over log-Cholesky parameters.
fn consistent(y: &DMatrix<f64>, f: &DVector<f64>, prior: &[f64], scale: &[f64], lambda: f64) -> Result<Vec<f64>> {
    let p = y.ncols();
    let mut ata = y.transpose() * y;
    let mut atb = y.transpose() * f;
    let mut constant = f.norm_squared();
    for j in 0..p {
        let d2 = lambda / (scale[j] * scale[j]);
        ata[(j, j)] += d2;
        atb[j] += d2 * prior[j];
        constant += d2 * prior[j] * prior[j];
    }
    consistent_quadratic(&ata, &atb, constant, prior)
}

/// Minimises the quadratic `Φᵀ A Φ − 2 bᵀΦ + c` over physically consistent bodies (every pseudo-inertia positive
/// definite, through the log-Cholesky parametrisation of Rucker & Wensing 2022) by Levenberg–Marquardt from
/// `start` (projected onto the consistent set where it is not in it).
pub(crate) fn consistent_quadratic(
    ata: &DMatrix<f64>,
    atb: &DVector<f64>,
    constant: f64,
    start: &[f64],
) -> Result<Vec<f64>> {
    let p = ata.ncols();
    let nb = p / 10;
    let objective = |phi: &DVector<f64>| -> f64 { phi.dot(&(ata * phi)) - 2.0 * phi.dot(atb) + constant };
    let phi_of = |theta: &[f64]| -> DVector<f64> {
        let mut phi = DVector::zeros(p);
        for b in 0..nb {
            phi.rows_mut(10 * b, 10).copy_from_slice(&theta_to_params(&theta[10 * b..10 * b + 10]));
        }
        phi
    };
    let mut theta: Vec<f64> = (0..nb).flat_map(|b| params_to_theta(&start[10 * b..10 * b + 10])).collect();
    let mut phi = phi_of(&theta);
    // A log-det barrier, −μ Σ log det P_b = −μ Σ (8α + 2(d₁ + d₂ + d₃)), keeps every pseudo-inertia strictly
    // positive definite instead of on the cone's boundary (a body flattened to a plane); μ is 1e-8 of the
    // starting objective, so it moves the fit by about that much.
    let mu_barrier = 1e-8 * objective(&phi).abs().max(1e-300) / nb as f64;
    let barrier_grad = |k: usize| -> f64 {
        match k % 10 {
            0 => -8.0 * mu_barrier,
            1..=3 => -2.0 * mu_barrier,
            _ => 0.0,
        }
    };
    let barrier = |theta: &[f64]| -> f64 { (0..theta.len()).map(|k| barrier_grad(k) * theta[k]).sum() };
    let total = |phi: &DVector<f64>, theta: &[f64]| objective(phi) + barrier(theta);
    let mut value = total(&phi, &theta);
    let mut mu = 1e-3;
    for _ in 0..300 {
        // Jacobian dΦ/dθ, block diagonal, by central differences.
        let mut jac = DMatrix::zeros(p, p);
        for b in 0..nb {
            for k in 0..10 {
                let h = 1e-6;
                let mut tp = theta[10 * b..10 * b + 10].to_vec();
                let mut tm = tp.clone();
                tp[k] += h;
                tm[k] -= h;
                let (fp, fm) = (theta_to_params(&tp), theta_to_params(&tm));
                for r in 0..10 {
                    jac[(10 * b + r, 10 * b + k)] = (fp[r] - fm[r]) / (2.0 * h);
                }
            }
        }
        let grad_phi = ata * &phi - atb;
        let mut g = jac.transpose() * &grad_phi;
        for k in 0..p {
            g[k] += 0.5 * barrier_grad(k);
        }
        let h = jac.transpose() * ata * &jac;
        if g.norm() < 1e-14 * (1.0 + value.abs()) {
            break;
        }
        let mut improved = false;
        for _ in 0..30 {
            let mut lhs = h.clone();
            for j in 0..p {
                lhs[(j, j)] += mu * h[(j, j)].max(1e-12);
            }
            let Some(chol) = lhs.cholesky() else {
                mu *= 4.0;
                continue;
            };
            let step = chol.solve(&(-&g));
            let trial: Vec<f64> = theta.iter().zip(step.iter()).map(|(t, s)| t + s).collect();
            let trial_phi = phi_of(&trial);
            let trial_value = total(&trial_phi, &trial);
            if trial_value.is_finite() && trial_value < value {
                let rel = (value - trial_value) / value.abs().max(1e-300);
                theta = trial;
                phi = trial_phi;
                value = trial_value;
                mu = (mu / 3.0).max(1e-12);
                improved = rel > 1e-13;
                break;
            }
            mu *= 4.0;
        }
        if !improved {
            break;
        }
    }
    Ok(phi.as_slice().to_vec())
}

impl Identification {
    /// The identification JSON (docs/formats.md, "Interchange formats").
    pub fn to_json(&self, model: &crate::model::Model, layout: &ParameterLayout) -> serde_json::Value {
        use serde_json::json;
        let finite = |x: f64| if x.is_finite() { json!(x) } else { serde_json::Value::Null };
        json!({
            "format": "dynid-identification",
            "version": 1,
            "model": {
                "name": model.name(),
                "fingerprint": crate::model::fingerprint(model),
                "nq": model.nq(),
                "nv": model.nv(),
                "bodies": layout.body_names,
            },
            "method": self.method.name(),
            "samples": self.samples,
            "lambda": self.lambda,
            "condition_number": finite(self.condition_number),
            "total_mass": self.total_mass,
            "identified_percent": self.identified_percent,
            "sigma2": self.sigma2,
            "base_parameters": (0..self.base_values.len()).map(|i| json!({
                "name": self.base_names[i],
                "column": self.base_columns[i],
                "value": self.base_values[i],
                "relative_std_percent": finite(self.relative_std[i]),
                "class": self.classes[i].label(),
                "unconstrained_value": self.unconstrained_base_values.as_ref().map(|u| u[i]),
            })).collect::<Vec<_>>(),
            "residual": self.residual.iter().map(|c| json!({
                "channel": c.name, "rms": c.rms, "normalized_rms": finite(c.normalized_rms), "measured_std": c.measured_std,
            })).collect::<Vec<_>>(),
            "standard_parameters": self.standard.as_ref().map(|phi| layout.body_names.iter().enumerate().map(|(b, name)| {
                let p = StandardParams(phi[10 * b..10 * b + 10].try_into().expect("10 parameters"));
                json!({
                    "body": name,
                    "order": super::params::PARAM_NAMES,
                    "values": p.0,
                    "physically_consistent": p.is_physically_consistent(),
                })
            }).collect::<Vec<_>>()),
            "warnings": self.warnings,
        })
    }
}
