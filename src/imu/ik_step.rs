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

    fn transpose(&self) -> Small {
        let mut t = Small::zeros(self.cols, self.rows);
        for c in 0..self.cols {
            for r in 0..self.rows {
                t.a[r][c] = self.a[c][r];
            }
        }
        t
    }
}

/// Σ x_i y_i over the first `n` entries, summed left to right from 0 as nalgebra's `dot` (and `norm_squared`)
/// sums a column of fewer than 8 rows: the Jacobi SVD below must reproduce `linalg::svd` bit for bit.
#[inline(always)]
fn dot<const N: usize>(x: &[f64; MAX], y: &[f64; MAX]) -> f64 {
    let mut s = 0.0;
    for i in 0..N {
        s += x[i] * y[i];
    }
    s
}

/// Cholesky factorisations of two N × N symmetric matrices (lower factors in place), side by side: each is a
/// chain of dependent square roots and divisions, and two independent chains interleaved take about the time of
/// one (each entry's operations are those of the one-matrix loop). `false` when either is not positive
/// definite.
#[inline(always)]
fn cholesky_pair<const N: usize>(a: &mut [[f64; MAX]; MAX], b: &mut [[f64; MAX]; MAX]) -> bool {
    for c in 0..N {
        let (mut da, mut db) = (a[c][c], b[c][c]);
        for k in 0..c {
            da -= a[c][k] * a[c][k];
            db -= b[c][k] * b[c][k];
        }
        if !(da > 0.0) || !(db > 0.0) {
            return false;
        }
        let (da, db) = (da.sqrt(), db.sqrt());
        a[c][c] = da;
        b[c][c] = db;
        for r in c + 1..N {
            let (mut xa, mut xb) = (a[r][c], b[r][c]);
            for k in 0..c {
                xa -= a[r][k] * a[c][k];
                xb -= b[r][k] * b[c][k];
            }
            a[r][c] = xa / da;
            b[r][c] = xb / db;
        }
    }
    true
}

/// Solves `L Lᵀ y = b` in place with a factor of [`cholesky_pair`].
#[inline(always)]
fn cholesky_solve<const N: usize>(l: &[[f64; MAX]; MAX], b: &mut [f64; MAX]) {
    for r in 0..N {
        let mut x = b[r];
        for k in 0..r {
            x -= l[r][k] * b[k];
        }
        b[r] = x / l[r][r];
    }
    for r in (0..N).rev() {
        let mut x = b[r];
        for k in r + 1..N {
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

/// Calls `$f::<R, C>($args)` for the matrix's `R × C` shape, so that every loop of the kernels has a constant
/// trip count (unrolled, no bounds checks); `None` for a shape outside 1..=MAX.
macro_rules! by_shape {
    ($rows:expr, $cols:expr, $f:ident ( $($arg:expr),* )) => {
        match ($rows, $cols) {
            (1, 1) => $f::<1, 1>($($arg),*), (1, 2) => $f::<1, 2>($($arg),*), (1, 3) => $f::<1, 3>($($arg),*),
            (1, 4) => $f::<1, 4>($($arg),*), (1, 5) => $f::<1, 5>($($arg),*), (1, 6) => $f::<1, 6>($($arg),*),
            (2, 1) => $f::<2, 1>($($arg),*), (2, 2) => $f::<2, 2>($($arg),*), (2, 3) => $f::<2, 3>($($arg),*),
            (2, 4) => $f::<2, 4>($($arg),*), (2, 5) => $f::<2, 5>($($arg),*), (2, 6) => $f::<2, 6>($($arg),*),
            (3, 1) => $f::<3, 1>($($arg),*), (3, 2) => $f::<3, 2>($($arg),*), (3, 3) => $f::<3, 3>($($arg),*),
            (3, 4) => $f::<3, 4>($($arg),*), (3, 5) => $f::<3, 5>($($arg),*), (3, 6) => $f::<3, 6>($($arg),*),
            (4, 1) => $f::<4, 1>($($arg),*), (4, 2) => $f::<4, 2>($($arg),*), (4, 3) => $f::<4, 3>($($arg),*),
            (4, 4) => $f::<4, 4>($($arg),*), (4, 5) => $f::<4, 5>($($arg),*), (4, 6) => $f::<4, 6>($($arg),*),
            (5, 1) => $f::<5, 1>($($arg),*), (5, 2) => $f::<5, 2>($($arg),*), (5, 3) => $f::<5, 3>($($arg),*),
            (5, 4) => $f::<5, 4>($($arg),*), (5, 5) => $f::<5, 5>($($arg),*), (5, 6) => $f::<5, 6>($($arg),*),
            (6, 1) => $f::<6, 1>($($arg),*), (6, 2) => $f::<6, 2>($($arg),*), (6, 3) => $f::<6, 3>($($arg),*),
            (6, 4) => $f::<6, 4>($($arg),*), (6, 5) => $f::<6, 5>($($arg),*), (6, 6) => $f::<6, 6>($($arg),*),
            _ => None,
        }
    };
}

/// `J⁺ ξ` by damped least squares (`ξ`: the first `j.rows` entries of `xi`): [`certified_solve`], else
/// [`svd_damped_solve`]; `None` where the reference path must decide (module docs).
pub(crate) fn damped_solve(j: &Small, xi: &[f64; MAX], damping: Damping, singular_threshold: f64) -> Option<Step> {
    by_shape!(j.rows, j.cols, damped_solve_fixed(j, xi, damping, singular_threshold))
}

fn damped_solve_fixed<const R: usize, const C: usize>(
    j: &Small,
    xi: &[f64; MAX],
    damping: Damping,
    singular_threshold: f64,
) -> Option<Step> {
    certified_fixed::<R, C>(j, xi, damping, singular_threshold)
        .or_else(|| svd_damped_solve_fixed::<R, C>(j, xi, damping, singular_threshold))
}

/// The damped step without an SVD where that is exactly the SVD path's answer: when `A − s² I` is positive
/// definite (A = J Jᵀ, or Jᵀ J for tall J; s the larger of the adaptive threshold and the rank-report threshold),
/// every singular value of J exceeds s, so the adaptive damping is 0, the rank is full and no rank drop is
/// reported; the step is then the Moore–Penrose solution `Jᵀ A⁻¹ ξ` (or `A⁻¹ Jᵀ ξ`) by a Cholesky factorisation
/// of A. A constant λ > 0 is `Jᵀ (J Jᵀ + λ² I)⁻¹ ξ` by Cholesky whatever the singular values (with the same
/// certificate for the rank report). `None`: the SVD path decides (near-singular J, an empty J, λ = 0 constant
/// damping, non-finite entries). The smallest singular value is then not computed: the certified lower bound s
/// is returned in its place (the caller only compares it with the rank-report threshold).
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) fn certified_solve(j: &Small, xi: &[f64; MAX], damping: Damping, singular_threshold: f64) -> Option<Step> {
    by_shape!(j.rows, j.cols, certified_fixed(j, xi, damping, singular_threshold))
}

/// [`certified_solve`] of an `R × C` matrix.
#[inline(always)]
fn certified_fixed<const R: usize, const C: usize>(
    j: &Small,
    xi: &[f64; MAX],
    damping: Damping,
    singular_threshold: f64,
) -> Option<Step> {
    if R <= C {
        certified_kernel::<R, C, R>(j, xi, damping, singular_threshold)
    } else {
        certified_kernel::<R, C, C>(j, xi, damping, singular_threshold)
    }
}

/// [`certified_solve`] of an `R × C` matrix, `N = min(R, C)` (the order of the normal matrix).
#[inline(always)]
fn certified_kernel<const R: usize, const C: usize, const N: usize>(
    j: &Small,
    xi: &[f64; MAX],
    damping: Damping,
    singular_threshold: f64,
) -> Option<Step> {
    debug_assert!(j.rows == R && j.cols == C && N == R.min(C));
    let (lambda, s) = match damping {
        Damping::Adaptive { threshold, lambda_max } if threshold > 0.0 && lambda_max >= 0.0 => {
            (0.0, threshold.max(singular_threshold))
        }
        Damping::Constant(l) if l > 0.0 && l.is_finite() => (l, singular_threshold),
        _ => return None,
    };
    if !(s > 0.0) || !finite::<R, C>(j) || !xi[..R].iter().all(|x| x.is_finite()) {
        return None;
    }
    let wide = R <= C;
    let mut a = [[0.0; MAX]; MAX];
    for r in 0..N {
        for c in 0..=r {
            let mut x = 0.0;
            if wide {
                for k in 0..C {
                    x += j.a[k][r] * j.a[k][c];
                }
            } else {
                for k in 0..R {
                    x += j.a[r][k] * j.a[c][k];
                }
            }
            a[r][c] = x;
            a[c][r] = x;
        }
    }
    let mut certificate = a;
    for (d, row) in certificate.iter_mut().enumerate().take(N) {
        row[d] -= s * s;
    }
    for (d, row) in a.iter_mut().enumerate().take(N) {
        row[d] += lambda * lambda;
    }
    if !cholesky_pair::<N>(&mut certificate, &mut a) {
        return None;
    }
    let mut y = [0.0; MAX];
    let mut qdot = [0.0; MAX];
    if wide {
        y[..R].copy_from_slice(&xi[..R]);
        cholesky_solve::<N>(&a, &mut y);
        for (c, q) in qdot.iter_mut().enumerate().take(C) {
            // Iterator::sum, as the heap version summed (it starts from −0.0).
            *q = (0..R).map(|r| j.a[c][r] * y[r]).sum();
        }
    } else {
        for (c, v) in y.iter_mut().enumerate().take(C) {
            *v = (0..R).map(|r| j.a[c][r] * xi[r]).sum();
        }
        cholesky_solve::<N>(&a, &mut y);
        qdot[..C].copy_from_slice(&y[..C]);
    }
    Some(Step { qdot, rank: N, smallest: s })
}

#[inline(always)]
fn finite<const R: usize, const C: usize>(j: &Small) -> bool {
    let mut ok = true;
    for c in 0..C {
        for r in 0..R {
            ok &= j.a[c][r].is_finite();
        }
    }
    ok
}

/// `linalg`'s sweep limit (convergence takes well under 20 sweeps).
const MAX_SWEEPS: usize = 80;

/// A thin SVD `A = U diag(σ) Vᵀ` of an m × n matrix, k = min(m, n): `u` m × k, `v` n × k, σ decreasing.
struct Svd {
    u: Small,
    singular_values: [f64; MAX],
    v: Small,
}

/// `linalg::svd` of an `R × C` matrix on the stack, operation for operation (`None` where it errs:
/// non-convergence; the caller has checked finiteness).
#[inline(always)]
fn svd<const R: usize, const C: usize>(a: &Small) -> Option<Svd> {
    if R < C {
        let t = svd_tall::<C, R>(&a.transpose())?;
        Some(Svd { u: t.v, singular_values: t.singular_values, v: t.u })
    } else {
        svd_tall::<R, C>(a)
    }
}

/// [`svd`] of an `M × N` matrix, M ≥ N: Hestenes' one-sided Jacobi on the columns.
#[inline(never)]
fn svd_tall<const M: usize, const N: usize>(a: &Small) -> Option<Svd> {
    debug_assert!(a.rows == M && a.cols == N && M >= N);
    let mut w = *a;
    let mut v = Small::zeros(N, N);
    for (d, col) in v.a.iter_mut().enumerate().take(N) {
        col[d] = 1.0;
    }
    let mut converged = N < 2;
    let tol = (M as f64).sqrt() * f64::EPSILON;
    // |w_c|², recomputed only after a rotation changes column c: the same inputs give the same bits, and a sweep
    // near convergence rotates little.
    let mut norm2 = [0.0; MAX];
    for c in 0..N {
        norm2[c] = dot::<M>(&w.a[c], &w.a[c]);
    }
    for _ in 0..MAX_SWEEPS {
        if converged {
            break;
        }
        let mut rotated = false;
        for p in 0..N {
            for q in p + 1..N {
                let (alpha, beta) = (norm2[p], norm2[q]);
                let gamma = dot::<M>(&w.a[p], &w.a[q]);
                if gamma == 0.0 || gamma.abs() <= tol * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                // The rotation `linalg::svd` computes, t = sgn ζ / (|ζ| + √(1 + ζ²)) and c = 1 / √(1 + t²), with
                // two square roots and a division skipped where their result is known exactly (most rotations
                // of the last sweeps are tiny, and these sit on the sweep's serial dependency chain): where
                // 1 + ζ² rounds to ζ², its root is |ζ| (√(fl(x²)) = |x| in binary floating point), and where
                // 1 + t² rounds to 1, c is 1.
                let zz = zeta * zeta;
                let d = 1.0 + zz;
                let root = if d == zz && zz.is_finite() { zeta.abs() } else { d.sqrt() };
                let t = zeta.signum() / (zeta.abs() + root);
                let e = 1.0 + t * t;
                let c = if e == 1.0 { 1.0 } else { 1.0 / e.sqrt() };
                let s = c * t;
                rotate_columns::<M>(&mut w, p, q, c, s);
                rotate_columns::<N>(&mut v, p, q, c, s);
                norm2[p] = dot::<M>(&w.a[p], &w.a[p]);
                norm2[q] = dot::<M>(&w.a[q], &w.a[q]);
            }
        }
        converged = !rotated;
    }
    if !converged {
        return None;
    }
    let mut norms = [0.0; MAX];
    for j in 0..N {
        norms[j] = norm2[j].sqrt();
    }
    // `linalg::svd` sorts with the (stable) slice sort, so ties keep their column order; so does this insertion.
    let mut order = [0, 1, 2, 3, 4, 5];
    for i in 1..N {
        let mut p = i;
        while p > 0 && norms[order[p]].total_cmp(&norms[order[p - 1]]).is_gt() {
            order.swap(p, p - 1);
            p -= 1;
        }
    }
    let mut u = Small::zeros(M, N);
    let mut vs = Small::zeros(N, N);
    let mut sv = [0.0; MAX];
    for (k, &j) in order.iter().enumerate().take(N) {
        sv[k] = norms[j];
        if norms[j] > 0.0 {
            for r in 0..M {
                u.a[k][r] = w.a[j][r] / norms[j];
            }
        }
        vs.a[k] = v.a[j];
    }
    Some(Svd { u, singular_values: sv, v: vs })
}

#[inline(always)]
fn rotate_columns<const ROWS: usize>(x: &mut Small, p: usize, q: usize, c: f64, s: f64) {
    for r in 0..ROWS {
        let (xp, xq) = (x.a[p][r], x.a[q][r]);
        x.a[p][r] = c * xp - s * xq;
        x.a[q][r] = s * xp + c * xq;
    }
}

/// `linalg::damped_pseudo_inverse` of `j` (`R × C`) from its SVD: the `C × R` inverse, the rank at MATLAB's
/// default tolerance and σ_min. `None` for damping that function rejects.
#[inline(always)]
fn damped_inverse<const R: usize, const C: usize>(svd: &Svd, damping: Damping) -> Option<(Small, usize, f64)> {
    let k = R.min(C);
    let sv = &svd.singular_values[..k];
    let smin = sv[k - 1];
    let tol = crate::linalg::default_tolerance(R, C, sv[0]);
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
    let mut inv = Small::zeros(C, R);
    for (kk, &s) in sv.iter().enumerate() {
        let denom = s * s + lambda * lambda;
        if denom > 0.0 && (lambda > 0.0 || s > tol) {
            let alpha = s / denom;
            for c in 0..R {
                let a = alpha * svd.u.a[kk][c];
                for r in 0..C {
                    inv.a[c][r] += a * svd.v.a[kk][r];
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
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) fn svd_damped_solve(j: &Small, xi: &[f64; MAX], damping: Damping, singular_threshold: f64) -> Option<Step> {
    by_shape!(j.rows, j.cols, svd_damped_solve_fixed(j, xi, damping, singular_threshold))
}

#[inline(never)]
fn svd_damped_solve_fixed<const R: usize, const C: usize>(
    j: &Small,
    xi: &[f64; MAX],
    damping: Damping,
    singular_threshold: f64,
) -> Option<Step> {
    if !finite::<R, C>(j) {
        return None;
    }
    let (inv, singular_values, transposed, rank, smin) = match svd::<R, C>(j) {
        Some(d) => {
            let (inv, rank, smin) = damped_inverse::<R, C>(&d, damping)?;
            (inv, d.singular_values, false, rank, smin)
        }
        None => {
            let d = svd::<C, R>(&j.transpose())?;
            let (inv, rank, smin) = damped_inverse::<C, R>(&d, damping)?;
            (inv, d.singular_values, true, rank, smin)
        }
    };
    // nalgebra's matrix–vector product: y = col_0 x_0, then y = col_r x_r + y, column by column.
    let mut qdot = [0.0; MAX];
    for r in 0..R {
        for (c, q) in qdot.iter_mut().enumerate().take(C) {
            // Not transposed: inv is C × R, column r. Transposed: inv is R × C, and its transpose's column r is
            // its row r.
            let e = if transposed { inv.a[c][r] } else { inv.a[r][c] };
            let p = e * xi[r];
            *q = if r == 0 { p } else { p + *q };
        }
    }
    let mut rank = rank.min(C);
    if smin < singular_threshold {
        // The reference recomputes this SVD (`pseudo_inverse(J, 0)`, or of Jᵀ where J's failed): same values.
        rank = singular_values[..R.min(C)].iter().filter(|&&s| s > singular_threshold).count();
    }
    Some(Step { qdot, rank, smallest: smin })
}
