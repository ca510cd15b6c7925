//! The damped least-squares step of [`super::ik`] on the stack: a Jacobian of at most 6 rows and 6 columns, no
//! allocation.
//!
//! Two solvers, tried in order by [`damped_solve`]:
//! - [`certified_solve`]: a Cholesky factorisation certifies that every singular value clears the threshold, so
//!   the step is the Moore–Penrose (or constant-λ) solution by a second Cholesky; near singularities it declines.
//! - [`svd_damped_solve`]: the same operations, in the same order, as [`crate::linalg::damped_pseudo_inverse`]
//!   applied the way the reference path (`ik::damped_solve_svd`) applies it — Hestenes' one-sided Jacobi SVD,
//!   `V diag(σ/(σ²+λ²)) Uᵀ`, the product with ξ — so that it returns the reference's bits, not just its value
//!   to a tolerance: the rank report compares σ with thresholds, and near them a last-bit difference would flip
//!   it. The rank below the threshold is counted on the same singular values (the reference computes the same
//!   SVD a second time for it).
//!
//! Anything outside their domain (a non-finite Jacobian, invalid damping, a Jacobi sweep that does not converge)
//! returns `None`, and the caller runs the reference path, which reports the error or takes its own fallback.

use crate::linalg::Damping;

/// Largest row and column count solved here (a 6 × 6 arm Jacobian); wider chains take the reference path.
pub(crate) const MAX: usize = 6;

/// A `rows × cols` matrix (rows, cols ≤ [`MAX`]) on the stack, column-major: `a[c][r]` is row r of column c.
/// Entries outside `rows × cols` are zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Small {
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    pub(crate) a: [[f64; MAX]; MAX],
}

impl Small {
    pub(crate) fn zeros(rows: usize, cols: usize) -> Small {
        debug_assert!(rows <= MAX && cols <= MAX);
        Small { rows, cols, a: [[0.0; MAX]; MAX] }
    }

    fn identity(n: usize) -> Small {
        let mut m = Small::zeros(n, n);
        for (d, col) in m.a.iter_mut().enumerate().take(n) {
            col[d] = 1.0;
        }
        m
    }

    fn transpose(&self) -> Small {
        let mut t = Small::zeros(self.cols, self.rows);
        for c in 0..self.cols {
            for r in 0..self.rows {
                t.a[r][c] = self.a[c][r];
            }
        }
        t
    }

    fn all_finite(&self) -> bool {
        (0..self.cols).all(|c| self.a[c][..self.rows].iter().all(|x| x.is_finite()))
    }
}

/// Σ x_i y_i over the first `n` entries, summed left to right from 0 as nalgebra's `dot` (and `norm_squared`)
/// sums a column of fewer than 8 rows: the Jacobi SVD below must reproduce `linalg::svd` bit for bit.
#[inline(always)]
fn dot(x: &[f64; MAX], y: &[f64; MAX], n: usize) -> f64 {
    let mut s = 0.0;
    for i in 0..n {
        s += x[i] * y[i];
    }
    s
}

/// Cholesky of the n × n symmetric `a` (lower factor in place); `false` when `a` is not positive definite.
fn cholesky_in_place(a: &mut [[f64; MAX]; MAX], n: usize) -> bool {
    for c in 0..n {
        let mut d = a[c][c];
        for k in 0..c {
            d -= a[c][k] * a[c][k];
        }
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        a[c][c] = d;
        for r in c + 1..n {
            let mut x = a[r][c];
            for k in 0..c {
                x -= a[r][k] * a[c][k];
            }
            a[r][c] = x / d;
        }
    }
    true
}

/// Solves `L Lᵀ y = b` in place with the factor of [`cholesky_in_place`].
fn cholesky_solve(l: &[[f64; MAX]; MAX], n: usize, b: &mut [f64; MAX]) {
    for r in 0..n {
        let mut x = b[r];
        for k in 0..r {
            x -= l[r][k] * b[k];
        }
        b[r] = x / l[r][r];
    }
    for r in (0..n).rev() {
        let mut x = b[r];
        for k in r + 1..n {
            x -= l[k][r] * b[k];
        }
        b[r] = x / l[r][r];
    }
}

/// The solution of one step: q̇ (its first `cols` entries), the rank report and σ_min (or its certified lower
/// bound, see [`certified_solve`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Step {
    pub(crate) qdot: [f64; MAX],
    pub(crate) rank: usize,
    pub(crate) smallest: f64,
}

/// `J⁺ ξ` by damped least squares (`ξ`: the first `j.rows` entries of `xi`): [`certified_solve`], else
/// [`svd_damped_solve`]; `None` where the reference path must decide (module docs).
pub(crate) fn damped_solve(j: &Small, xi: &[f64; MAX], damping: Damping, singular_threshold: f64) -> Option<Step> {
    certified_solve(j, xi, damping, singular_threshold).or_else(|| svd_damped_solve(j, xi, damping, singular_threshold))
}

/// The damped step without an SVD where that is exactly the SVD path's answer: when `A − s² I` is positive
/// definite (A = J Jᵀ, or Jᵀ J for tall J; s the larger of the adaptive threshold and the rank-report threshold),
/// every singular value of J exceeds s, so the adaptive damping is 0, the rank is full and no rank drop is
/// reported; the step is then the Moore–Penrose solution `Jᵀ A⁻¹ ξ` (or `A⁻¹ Jᵀ ξ`) by a Cholesky factorisation
/// of A. A constant λ > 0 is `Jᵀ (J Jᵀ + λ² I)⁻¹ ξ` by Cholesky whatever the singular values (with the same
/// certificate for the rank report). `None`: the SVD path decides (near-singular J, an empty J, λ = 0 constant
/// damping, non-finite entries). The smallest singular value is then not computed: the certified lower bound s
/// is returned in its place (the caller only compares it with the rank-report threshold).
pub(crate) fn certified_solve(j: &Small, xi: &[f64; MAX], damping: Damping, singular_threshold: f64) -> Option<Step> {
    let (rows, m) = (j.rows, j.cols);
    if rows == 0 || m == 0 || rows > MAX || m > MAX {
        return None;
    }
    let (lambda, s) = match damping {
        Damping::Adaptive { threshold, lambda_max } if threshold > 0.0 && lambda_max >= 0.0 => {
            (0.0, threshold.max(singular_threshold))
        }
        Damping::Constant(l) if l > 0.0 && l.is_finite() => (l, singular_threshold),
        _ => return None,
    };
    if !(s > 0.0) || !j.all_finite() || !xi[..rows].iter().all(|x| x.is_finite()) {
        return None;
    }
    let wide = rows <= m;
    let n = rows.min(m);
    let mut a = [[0.0; MAX]; MAX];
    for r in 0..n {
        for c in 0..=r {
            let mut x = 0.0;
            if wide {
                for k in 0..m {
                    x += j.a[k][r] * j.a[k][c];
                }
            } else {
                for k in 0..rows {
                    x += j.a[r][k] * j.a[c][k];
                }
            }
            a[r][c] = x;
            a[c][r] = x;
        }
    }
    let mut certificate = a;
    for (d, row) in certificate.iter_mut().enumerate().take(n) {
        row[d] -= s * s;
    }
    if !cholesky_in_place(&mut certificate, n) {
        return None;
    }
    for (d, row) in a.iter_mut().enumerate().take(n) {
        row[d] += lambda * lambda;
    }
    if !cholesky_in_place(&mut a, n) {
        return None;
    }
    let mut y = [0.0; MAX];
    let mut qdot = [0.0; MAX];
    if wide {
        y[..rows].copy_from_slice(&xi[..rows]);
        cholesky_solve(&a, n, &mut y);
        for (c, q) in qdot.iter_mut().enumerate().take(m) {
            *q = (0..rows).map(|r| j.a[c][r] * y[r]).sum();
        }
    } else {
        for (c, v) in y.iter_mut().enumerate().take(m) {
            *v = (0..rows).map(|r| j.a[c][r] * xi[r]).sum();
        }
        cholesky_solve(&a, n, &mut y);
        qdot[..m].copy_from_slice(&y[..m]);
    }
    Some(Step { qdot, rank: n, smallest: s })
}

/// `linalg`'s sweep limit (convergence takes well under 20 sweeps).
const MAX_SWEEPS: usize = 80;

/// A thin SVD `A = U diag(σ) Vᵀ` of an m × n matrix, k = min(m, n): `u` m × k, `v` n × k, σ decreasing.
struct Svd {
    u: Small,
    singular_values: [f64; MAX],
    v: Small,
    k: usize,
}

/// `linalg::svd` on the stack, operation for operation (`None` where it errs: non-convergence; the caller has
/// checked finiteness).
fn svd(a: &Small) -> Option<Svd> {
    if a.rows < a.cols {
        let t = svd(&a.transpose())?;
        return Some(Svd { u: t.v, singular_values: t.singular_values, v: t.u, k: t.k });
    }
    let (m, n) = (a.rows, a.cols);
    let mut w = *a;
    let mut v = Small::identity(n);
    let mut converged = n < 2;
    let tol = (m as f64).sqrt() * f64::EPSILON;
    for _ in 0..MAX_SWEEPS {
        if converged {
            break;
        }
        let mut rotated = false;
        for p in 0..n {
            for q in p + 1..n {
                let alpha = dot(&w.a[p], &w.a[p], m);
                let beta = dot(&w.a[q], &w.a[q], m);
                let gamma = dot(&w.a[p], &w.a[q], m);
                if gamma == 0.0 || gamma.abs() <= tol * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                rotate_columns(&mut w, m, p, q, c, s);
                rotate_columns(&mut v, n, p, q, c, s);
            }
        }
        converged = !rotated;
    }
    if !converged {
        return None;
    }
    let mut norms = [0.0; MAX];
    for (j, norm) in norms.iter_mut().enumerate().take(n) {
        *norm = dot(&w.a[j], &w.a[j], m).sqrt();
    }
    // `linalg::svd` sorts with the (stable) slice sort, so ties keep their column order; so does this insertion.
    let mut order = [0usize; MAX];
    for (i, o) in order.iter_mut().enumerate() {
        *o = i;
    }
    for i in 1..n {
        let mut p = i;
        while p > 0 && norms[order[p]].total_cmp(&norms[order[p - 1]]).is_gt() {
            order.swap(p, p - 1);
            p -= 1;
        }
    }
    let mut u = Small::zeros(m, n);
    let mut vs = Small::zeros(n, n);
    let mut sv = [0.0; MAX];
    for (k, &j) in order.iter().enumerate().take(n) {
        sv[k] = norms[j];
        if norms[j] > 0.0 {
            for r in 0..m {
                u.a[k][r] = w.a[j][r] / norms[j];
            }
        }
        vs.a[k] = v.a[j];
    }
    Some(Svd { u, singular_values: sv, v: vs, k: n })
}

fn rotate_columns(x: &mut Small, rows: usize, p: usize, q: usize, c: f64, s: f64) {
    for r in 0..rows {
        let (xp, xq) = (x.a[p][r], x.a[q][r]);
        x.a[p][r] = c * xp - s * xq;
        x.a[q][r] = s * xp + c * xq;
    }
}

/// `linalg::damped_pseudo_inverse` of `j` (m × n) from its SVD: the n × m inverse, the rank at MATLAB's default
/// tolerance and σ_min. `None` for damping that function rejects.
fn damped_inverse(j: &Small, svd: &Svd, damping: Damping) -> Option<(Small, usize, f64)> {
    let (m, n) = (j.rows, j.cols);
    let sv = &svd.singular_values[..svd.k];
    let smin = sv[sv.len() - 1];
    let tol = crate::linalg::default_tolerance(m, n, sv[0]);
    let rank = sv.iter().filter(|&&s| s > tol).count();
    let lambda = match damping {
        Damping::Constant(l) => {
            if !(l >= 0.0) || !l.is_finite() {
                return None;
            }
            l
        }
        Damping::Adaptive { threshold, lambda_max } => {
            if !(threshold > 0.0) || !(lambda_max >= 0.0) || !threshold.is_finite() || !lambda_max.is_finite() {
                return None;
            }
            if smin < threshold { lambda_max * (1.0 - (smin / threshold).powi(2)).sqrt() } else { 0.0 }
        }
    };
    // nalgebra's `ger` (inv += α v_k u_kᵀ) adds (α u_k[c]) v_k[r] to entry (r, c), column by column.
    let mut inv = Small::zeros(n, m);
    for (k, &s) in sv.iter().enumerate() {
        let denom = s * s + lambda * lambda;
        if denom > 0.0 && (lambda > 0.0 || s > tol) {
            let alpha = s / denom;
            for c in 0..m {
                let a = alpha * svd.u.a[k][c];
                for r in 0..n {
                    inv.a[c][r] += a * svd.v.a[k][r];
                }
            }
        }
    }
    Some((inv, rank, smin))
}

/// The reference path's step (`ik::damped_solve_svd`) with its SVDs on the stack and the same arithmetic: the
/// damped inverse of J (or, should the Jacobi SVD of J not converge, the transpose of Jᵀ's), applied to ξ; the
/// rank at MATLAB's tolerance, recounted against `singular_threshold` when σ_min is below it. `None`: the
/// reference path decides (module docs).
pub(crate) fn svd_damped_solve(j: &Small, xi: &[f64; MAX], damping: Damping, singular_threshold: f64) -> Option<Step> {
    let (rows, m) = (j.rows, j.cols);
    if rows == 0 || m == 0 || !j.all_finite() {
        return None;
    }
    let (inv, singular_values, k, transposed, rank, smin) = match svd(j) {
        Some(d) => {
            let (inv, rank, smin) = damped_inverse(j, &d, damping)?;
            (inv, d.singular_values, d.k, false, rank, smin)
        }
        None => {
            let jt = j.transpose();
            let d = svd(&jt)?;
            let (inv, rank, smin) = damped_inverse(&jt, &d, damping)?;
            (inv, d.singular_values, d.k, true, rank, smin)
        }
    };
    // nalgebra's matrix–vector product: y = col_0 x_0, then y = col_c x_c + y, column by column.
    let mut qdot = [0.0; MAX];
    if transposed {
        // inv is rows × m; its transpose's column r is inv's row r.
        for r in 0..rows {
            for (c, q) in qdot.iter_mut().enumerate().take(m) {
                let p = inv.a[c][r] * xi[r];
                *q = if r == 0 { p } else { p + *q };
            }
        }
    } else {
        for r in 0..rows {
            for (c, q) in qdot.iter_mut().enumerate().take(m) {
                let p = inv.a[r][c] * xi[r];
                *q = if r == 0 { p } else { p + *q };
            }
        }
    }
    let mut rank = rank.min(m);
    if smin < singular_threshold {
        // The reference recomputes this SVD (`pseudo_inverse(J, 0)`, or of Jᵀ where J's failed): same values.
        rank = singular_values[..k].iter().filter(|&&s| s > singular_threshold).count();
    }
    Some(Step { qdot, rank, smallest: smin })
}
