//! Dense linear algebra the algorithms share: a one-sided Jacobi SVD, the Moore–Penrose pseudo-inverse
//! (report eq. 2.8–2.9) and damped least squares, with rank reporting.
//!
//! nalgebra 0.35's `SVD` returns wrong factors for some rank-deficient matrices (reconstruction errors of order 1
//! on random rank-1 matrices such as 7 × 19; see `tests/linalg.rs`), and rank-deficient Jacobians and regressors
//! are exactly what dynid must handle, so the SVD here is Hestenes' one-sided Jacobi method, which is simple,
//! backward stable and accurate for small singular values (Demmel & Veselić 1992).

use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// A thin singular value decomposition `A = U diag(σ) Vᵀ` of an m × n matrix, k = min(m, n).
#[derive(Clone, Debug)]
pub struct Svd {
    /// m × k. When m ≥ n: orthonormal columns for σ > 0 and zero columns for σ = 0.
    pub u: DMatrix<f64>,
    /// k singular values in decreasing order.
    pub singular_values: DVector<f64>,
    /// n × k. When m ≥ n: orthonormal; when m < n the roles of U and V swap (V has zero columns for σ = 0).
    pub v: DMatrix<f64>,
}

/// Maximum number of Jacobi sweeps; convergence is quadratic and takes well under 20 in practice.
const MAX_SWEEPS: usize = 80;

/// One-sided Jacobi SVD. Errors on non-finite input or (never seen) non-convergence.
pub fn svd(a: &DMatrix<f64>) -> Result<Svd> {
    check_finite(a, "svd input")?;
    let (m, n) = a.shape();
    if m < n {
        let t = svd(&a.transpose())?;
        return Ok(Svd { u: t.v, singular_values: t.singular_values, v: t.u });
    }
    // m >= n: orthogonalise the columns of W = A V.
    let mut w = a.clone();
    let mut v = DMatrix::<f64>::identity(n, n);
    let mut converged = n < 2;
    // A pair counts as orthogonal at |w_p·w_q| ≤ √m·ε·‖w_p‖‖w_q‖, LAPACK dgesvj's tolerance: a bare ε cannot
    // always be reached in floating point on ill-conditioned matrices (rounding in the rotations themselves).
    let tol = (m as f64).sqrt() * f64::EPSILON;
    for _ in 0..MAX_SWEEPS {
        if converged {
            break;
        }
        let mut rotated = false;
        for p in 0..n {
            for q in p + 1..n {
                let (alpha, beta, gamma) = {
                    let (cp, cq) = (w.column(p), w.column(q));
                    (cp.norm_squared(), cq.norm_squared(), cp.dot(&cq))
                };
                if gamma == 0.0 || gamma.abs() <= tol * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                rotate_columns(&mut w, p, q, c, s);
                rotate_columns(&mut v, p, q, c, s);
            }
        }
        converged = !rotated;
    }
    if !converged {
        return Err(Error::Numerical {
            operation: "svd".into(),
            message: format!("one-sided Jacobi did not converge in {MAX_SWEEPS} sweeps on a {m} x {n} matrix"),
        });
    }
    let norms: Vec<f64> = (0..n).map(|j| w.column(j).norm()).collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| norms[j].total_cmp(&norms[i]));
    let mut u = DMatrix::zeros(m, n);
    let mut vs = DMatrix::zeros(n, n);
    let mut sv = DVector::zeros(n);
    for (k, &j) in order.iter().enumerate() {
        sv[k] = norms[j];
        if norms[j] > 0.0 {
            u.column_mut(k).copy_from(&(w.column(j) / norms[j]));
        }
        vs.column_mut(k).copy_from(&v.column(j));
    }
    Ok(Svd { u, singular_values: sv, v: vs })
}

fn rotate_columns(m: &mut DMatrix<f64>, p: usize, q: usize, c: f64, s: f64) {
    for r in 0..m.nrows() {
        let (xp, xq) = (m[(r, p)], m[(r, q)]);
        m[(r, p)] = c * xp - s * xq;
        m[(r, q)] = s * xp + c * xq;
    }
}

/// A pseudo-inverse with what a caller needs to judge it.
#[derive(Clone, Debug)]
pub struct PseudoInverse {
    /// n × m for an m × n input.
    pub matrix: DMatrix<f64>,
    /// Number of singular values above `tolerance`.
    pub rank: usize,
    /// All min(m, n) singular values, in decreasing order.
    pub singular_values: DVector<f64>,
    /// The smallest of them (0 for an empty matrix).
    pub smallest_singular_value: f64,
    /// The absolute cut-off used: singular values at or below it are treated as zero.
    pub tolerance: f64,
}

/// How much damping [`damped_pseudo_inverse`] applies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Damping {
    /// A fixed damping factor λ (same units as the singular values).
    Constant(f64),
    /// Damping only near singularities (Maciejewski & Klein; Chiaverini): λ² = (1 − (σ_min/ε)²) λ_max² when
    /// σ_min < ε, else 0.
    Adaptive { threshold: f64, lambda_max: f64 },
}

/// A damped least-squares inverse `V diag(σ / (σ² + λ²)) Uᵀ = Jᵀ (J Jᵀ + λ² I)⁻¹`.
#[derive(Clone, Debug)]
pub struct DampedInverse {
    pub matrix: DMatrix<f64>,
    /// The numerical rank of the undamped matrix (default tolerance of [`pseudo_inverse`]).
    pub rank: usize,
    pub smallest_singular_value: f64,
    /// The λ actually used.
    pub lambda: f64,
}

fn check_finite(a: &DMatrix<f64>, what: &str) -> Result<()> {
    if let Some(i) = a.iter().position(|x| !x.is_finite()) {
        let (r, c) = (i % a.nrows(), i / a.nrows());
        return Err(Error::invalid(what, format!("entry ({r}, {c}) is not a finite number")));
    }
    Ok(())
}

/// MATLAB's default `pinv` tolerance: max(m, n) · σ_max · ε.
pub fn default_tolerance(rows: usize, cols: usize, sigma_max: f64) -> f64 {
    rows.max(cols) as f64 * sigma_max * f64::EPSILON
}

/// The Moore–Penrose pseudo-inverse by SVD. Singular values `σ ≤ rtol · σ_max` are treated as zero; with
/// `rtol = None` the cut-off is MATLAB's default, max(m, n) · σ_max · ε (the report's computations used MATLAB).
/// The tolerance is relative, unlike nalgebra's own `pseudo_inverse(eps)`, whose `eps` is absolute.
pub fn pseudo_inverse(a: &DMatrix<f64>, rtol: Option<f64>) -> Result<PseudoInverse> {
    check_finite(a, "pseudo_inverse input")?;
    let (m, n) = a.shape();
    if m == 0 || n == 0 {
        return Ok(PseudoInverse {
            matrix: DMatrix::zeros(n, m),
            rank: 0,
            singular_values: DVector::zeros(0),
            smallest_singular_value: 0.0,
            tolerance: 0.0,
        });
    }
    if let Some(t) = rtol
        && (!(t >= 0.0) || !t.is_finite())
    {
        return Err(Error::invalid("pseudo_inverse rtol", format!("must be a finite number >= 0, found {t}")));
    }
    let svd = svd(a)?;
    let sv = svd.singular_values.clone();
    let smax = sv[0];
    let tol = match rtol {
        Some(t) => t * smax,
        None => default_tolerance(m, n, smax),
    };
    let mut pinv = DMatrix::zeros(n, m);
    let mut rank = 0;
    for (k, &s) in svd.singular_values.iter().enumerate() {
        if s > tol {
            rank += 1;
            // pinv += v_k u_kᵀ / σ_k
            pinv.ger(1.0 / s, &svd.v.column(k), &svd.u.column(k), 1.0);
        }
    }
    Ok(PseudoInverse {
        matrix: pinv,
        rank,
        smallest_singular_value: sv[sv.len() - 1],
        singular_values: sv,
        tolerance: tol,
    })
}

/// Report eq. 2.8: `J⁺ = Jᵀ (J Jᵀ)⁻¹`, valid only when J (m × n, m ≤ n) has full row rank. Errors when
/// `J Jᵀ` is not numerically positive definite (its reciprocal condition number below m · ε) instead of returning
/// a meaningless inverse; use [`pseudo_inverse`] or [`damped_pseudo_inverse`] there.
pub fn pseudo_inverse_full_row_rank(j: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    check_finite(j, "pseudo_inverse_full_row_rank input")?;
    let (m, n) = j.shape();
    if m > n {
        return Err(Error::Numerical {
            operation: "pseudo_inverse_full_row_rank (eq. 2.8)".into(),
            message: format!("a {m} x {n} matrix cannot have full row rank: it has more rows than columns"),
        });
    }
    let jjt = j * j.transpose();
    let not_full = || Error::Numerical {
        operation: "pseudo_inverse_full_row_rank (eq. 2.8)".into(),
        message: format!("J ({m} x {n}) does not have full row rank: J Jᵀ is singular"),
    };
    let chol = jjt.clone().cholesky().ok_or_else(not_full)?;
    let l = chol.l();
    let diag = l.diagonal();
    let (dmin, dmax) = diag.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &d| (a.min(d), b.max(d)));
    // diag(L)² approximates the eigenvalue spread of J Jᵀ.
    if m > 0 && (dmin / dmax).powi(2) < m as f64 * f64::EPSILON {
        return Err(not_full());
    }
    Ok(j.transpose() * chol.inverse())
}

/// Damped least-squares inverse for near-singular poses, with the rank and smallest singular value of `j`.
pub fn damped_pseudo_inverse(j: &DMatrix<f64>, damping: Damping) -> Result<DampedInverse> {
    check_finite(j, "damped_pseudo_inverse input")?;
    let (m, n) = j.shape();
    if m == 0 || n == 0 {
        return Ok(DampedInverse { matrix: DMatrix::zeros(n, m), rank: 0, smallest_singular_value: 0.0, lambda: 0.0 });
    }
    let svd = svd(j)?;
    let sv = svd.singular_values.clone();
    let smin = sv[sv.len() - 1];
    let tol = default_tolerance(m, n, sv[0]);
    let rank = sv.iter().filter(|&&s| s > tol).count();
    let lambda = match damping {
        Damping::Constant(l) => {
            if !(l >= 0.0) || !l.is_finite() {
                return Err(Error::invalid("damping λ", format!("must be a finite number >= 0, found {l}")));
            }
            l
        }
        Damping::Adaptive { threshold, lambda_max } => {
            if !(threshold > 0.0) || !(lambda_max >= 0.0) || !threshold.is_finite() || !lambda_max.is_finite() {
                return Err(Error::invalid(
                    "adaptive damping",
                    format!("threshold must be > 0 and lambda_max >= 0, found {threshold} and {lambda_max}"),
                ));
            }
            if smin < threshold { lambda_max * (1.0 - (smin / threshold).powi(2)).sqrt() } else { 0.0 }
        }
    };
    let mut inv = DMatrix::zeros(n, m);
    for (k, &s) in svd.singular_values.iter().enumerate() {
        let denom = s * s + lambda * lambda;
        if denom > 0.0 && (lambda > 0.0 || s > tol) {
            inv.ger(s / denom, &svd.v.column(k), &svd.u.column(k), 1.0);
        }
    }
    Ok(DampedInverse { matrix: inv, rank, smallest_singular_value: smin, lambda })
}

/// A Householder QR factorisation `A P = Q R` of an m × n matrix, with optional column pivoting.
#[derive(Clone, Debug)]
pub struct Qr {
    /// R in the upper triangle (k × n, k = min(m, n)); the Householder vectors below the diagonal.
    packed: DMatrix<f64>,
    tau: Vec<f64>,
    /// Column `j` of `A P` is column `perm[j]` of A.
    pub perm: Vec<usize>,
}

/// Householder QR with column pivoting by the largest remaining column norm (Businger & Golub 1965), as LAPACK's
/// `dgeqp3` and so scipy's `qr(pivoting=True)` and MATLAB's `[Q,R,E] = qr(A)` do, with LAPACK's norm downdating
/// and recomputation. With `pivoting = false` the columns keep their order.
///
/// nalgebra's `ColPivQR` pivots on the largest single entry instead, which chooses other columns on
/// rank-deficient matrices; base parameters depend on that choice.
pub fn qr(a: &DMatrix<f64>, pivoting: bool) -> Result<Qr> {
    check_finite(a, "qr input")?;
    let (m, n) = a.shape();
    let k = m.min(n);
    let mut r = a.clone();
    let mut perm: Vec<usize> = (0..n).collect();
    let mut tau = vec![0.0; k];
    let mut norms: Vec<f64> = (0..n).map(|j| r.column(j).norm()).collect();
    let mut norms_ref = norms.clone();
    let tol3z = f64::EPSILON.sqrt();
    for i in 0..k {
        if pivoting {
            let p = (i..n).fold(i, |best, j| if norms[j] > norms[best] { j } else { best });
            if p != i {
                r.swap_columns(i, p);
                perm.swap(i, p);
                norms.swap(i, p);
                norms_ref.swap(i, p);
            }
        }
        // Householder reflector for column i, rows i..m.
        let alpha = r[(i, i)];
        let xnorm = r.view((i + 1, i), (m - i - 1, 1)).norm();
        if xnorm == 0.0 {
            tau[i] = 0.0;
        } else {
            let beta = -alpha.signum() * alpha.hypot(xnorm);
            let beta = if alpha == 0.0 { -alpha.hypot(xnorm) } else { beta };
            tau[i] = (beta - alpha) / beta;
            let scale = 1.0 / (alpha - beta);
            for row in i + 1..m {
                r[(row, i)] *= scale;
            }
            r[(i, i)] = beta;
            // Apply H = I − τ v vᵀ (v = [1; r[i+1.., i]]) to the remaining columns.
            for j in i + 1..n {
                let mut dot = r[(i, j)];
                for row in i + 1..m {
                    dot += r[(row, i)] * r[(row, j)];
                }
                let f = tau[i] * dot;
                r[(i, j)] -= f;
                for row in i + 1..m {
                    r[(row, j)] -= f * r[(row, i)];
                }
            }
        }
        if pivoting {
            for j in i + 1..n {
                if norms[j] != 0.0 {
                    let t = 1.0 - (r[(i, j)].abs() / norms[j]).powi(2);
                    let t = t.max(0.0);
                    let t2 = t * (norms[j] / norms_ref[j]).powi(2);
                    if t2 <= tol3z {
                        norms[j] = if i + 1 < m { r.view((i + 1, j), (m - i - 1, 1)).norm() } else { 0.0 };
                        norms_ref[j] = norms[j];
                    } else {
                        norms[j] *= t.sqrt();
                    }
                }
            }
        }
    }
    Ok(Qr { packed: r, tau, perm })
}

impl Qr {
    /// The k × n upper-triangular factor R.
    pub fn r(&self) -> DMatrix<f64> {
        let (m, n) = self.packed.shape();
        let k = m.min(n);
        DMatrix::from_fn(k, n, |i, j| if j >= i { self.packed[(i, j)] } else { 0.0 })
    }

    /// |R_ii|, which decrease with pivoting.
    pub fn diagonal_abs(&self) -> Vec<f64> {
        (0..self.tau.len()).map(|i| self.packed[(i, i)].abs()).collect()
    }

    /// Numerical rank: the number of |R_ii| > rtol · |R_00| (pivoted factorisations only).
    pub fn rank(&self, rtol: f64) -> usize {
        let d = self.diagonal_abs();
        match d.first() {
            Some(&d0) if d0 > 0.0 => d.iter().take_while(|&&x| x > rtol * d0).count(),
            _ => 0,
        }
    }

    /// Qᵀ b for an m-vector (or the columns of an m × c matrix), in place.
    pub fn apply_qt(&self, b: &mut DMatrix<f64>) {
        let m = self.packed.nrows();
        for i in 0..self.tau.len() {
            if self.tau[i] == 0.0 {
                continue;
            }
            for c in 0..b.ncols() {
                let mut dot = b[(i, c)];
                for row in i + 1..m {
                    dot += self.packed[(row, i)] * b[(row, c)];
                }
                let f = self.tau[i] * dot;
                b[(i, c)] -= f;
                for row in i + 1..m {
                    b[(row, c)] -= f * self.packed[(row, i)];
                }
            }
        }
    }
}

/// Solves the upper-triangular system `R x = b` (R r × r, taken from the top-left of `r`) for every column of b.
pub fn solve_upper_triangular(r: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = b.nrows();
    if r.nrows() < n || r.ncols() < n {
        return Err(Error::shape(
            "solve_upper_triangular",
            format!("R of at least {n} x {n}"),
            format!("{} x {}", r.nrows(), r.ncols()),
        ));
    }
    let mut x = b.clone();
    for c in 0..b.ncols() {
        for i in (0..n).rev() {
            let mut s = x[(i, c)];
            for j in i + 1..n {
                s -= r[(i, j)] * x[(j, c)];
            }
            if r[(i, i)] == 0.0 {
                return Err(Error::Numerical {
                    operation: "solve_upper_triangular".into(),
                    message: format!("R[{i}, {i}] is zero"),
                });
            }
            x[(i, c)] = s / r[(i, i)];
        }
    }
    Ok(x)
}
