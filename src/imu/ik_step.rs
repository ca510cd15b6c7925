//! The damped least-squares step of [`super::ik`] on the stack: a Jacobian of at most 6 rows and 6 columns, no
//! allocation.
//!
//! Three solvers, tried in order by [`damped_solve`]:
//! - [`certified_solve`]: a Cholesky factorisation certifies that every singular value clears the threshold, so
//!   the step is the Moore–Penrose (or constant-λ) solution by a second Cholesky; near singularities it declines.
//! - [`near_singular_kernel`] (adaptive damping, where the certificate declined): σ_min by inverse iteration on
//!   the normal matrix, the damped step by Cholesky — the SVD path's value within 1e-11 relative, not its bits
//!   (the rank report counts the one singular value below the threshold by a second certificate). Since
//!   2026-12-21; [`with_svd_near_singularities`] restores the SVD there (tests).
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
    match certified_fixed::<R, C>(j, xi, damping, singular_threshold) {
        Ok(step) => Some(step),
        Err(Declined(normal)) => normal
            .filter(|_| EIGEN_PATH.with(|f| f.get()))
            .and_then(|a| {
                if R <= C {
                    near_singular_kernel::<R, C, R>(j, xi, &a, damping, singular_threshold)
                } else {
                    near_singular_kernel::<R, C, C>(j, xi, &a, damping, singular_threshold)
                }
            })
            .or_else(|| svd_damped_solve_fixed::<R, C>(j, xi, damping, singular_threshold)),
    }
}

thread_local! {
    /// Whether [`damped_solve`] tries [`near_singular_kernel`] before the SVD (tests switch it off to compare
    /// with the SVD path step for step).
    static EIGEN_PATH: std::cell::Cell<bool> = const { std::cell::Cell::new(true) };
}

/// Runs `f` with the near-singular steps by the SVD path alone (as before 2026-12-21).
#[cfg_attr(not(test), allow(dead_code))]
pub(crate) fn with_svd_near_singularities<T>(f: impl FnOnce() -> T) -> T {
    let before = EIGEN_PATH.with(|c| c.replace(false));
    let out = f();
    EIGEN_PATH.with(|c| c.set(before));
    out
}

/// Cholesky factorisation of one N × N symmetric matrix (lower factor in place); `false` when it is not
/// positive definite.
#[inline(always)]
fn cholesky<const N: usize>(a: &mut [[f64; MAX]; MAX]) -> bool {
    for c in 0..N {
        let mut d = a[c][c];
        for k in 0..c {
            d -= a[c][k] * a[c][k];
        }
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        a[c][c] = d;
        for r in c + 1..N {
            let mut x = a[r][c];
            for k in 0..c {
                x -= a[r][k] * a[c][k];
            }
            a[r][c] = x / d;
        }
    }
    true
}

/// The adaptive damped step where [`certified_solve`] declined (σ_min below the threshold) without an SVD, from
/// the normal matrix `a` (A = J Jᵀ, or Jᵀ J for tall J) the certificate formed: σ_min² is A's smallest
/// eigenvalue, found by inverse iteration on A's Cholesky factor from the LINPACK condition estimator's start
/// vector (3 iterations on average on the 6-DOF arm), the Rayleigh quotient converged to 4ε of A's largest
/// diagonal (its rounding); then λ as [`crate::linalg::damped_pseudo_inverse`] computes it, and the step
/// `Jᵀ (A + λ² I)⁻¹ ξ` (or `(A + λ² I)⁻¹ Jᵀ ξ`) by Cholesky — the SVD path's `V diag(σ/(σ²+λ²)) Uᵀ ξ` in exact
/// arithmetic; in floating point within 1e-11 relative of it (near the threshold λ → 0 and A + λ² I has a
/// condition number of thousands; tests), σ_min within 1e-9 relative (or 1e-11 absolute). The rank report
/// needs how many singular values lie below `singular_threshold`: exactly one when A with its smallest
/// eigenvalue lifted, `A + tr(A) x xᵀ − s² I`, is positive definite. It replaced the one-sided Jacobi SVD on
/// these steps (37 % of the batch IK's time for 15–20 % of its steps).
///
/// `None` (the SVD path decides) for anything else: constant damping, λ_max = 0, σ_min² under 1e-10 of A's
/// largest diagonal (inverse iteration would lose digits), two singular values below the rank threshold, no
/// convergence in 60 iterations, σ_min not below the threshold after all.
#[inline(always)]
fn near_singular_kernel<const R: usize, const C: usize, const N: usize>(
    j: &Small,
    xi: &[f64; MAX],
    a: &[[f64; MAX]; MAX],
    damping: Damping,
    singular_threshold: f64,
) -> Option<Step> {
    let Damping::Adaptive { threshold, lambda_max } = damping else { return None };
    if !(threshold > 0.0 && threshold.is_finite() && lambda_max > 0.0 && lambda_max.is_finite()) {
        return None;
    }
    if !finite::<R, C>(j) || !xi[..R].iter().all(|x| x.is_finite()) {
        return None;
    }
    let a = *a;
    let mut l = a;
    if !cholesky::<N>(&mut l) {
        return None;
    }
    let mut top: f64 = 0.0;
    let mut trace = 0.0;
    for d in 0..N {
        top = top.max(a[d][d]);
        trace += a[d][d];
    }
    // Start: Lᵀ x = e_k at the smallest pivot of L (the direction A shrinks most).
    let mut k0 = 0;
    for d in 1..N {
        if l[d][d] < l[k0][k0] {
            k0 = d;
        }
    }
    let mut x = [0.0; MAX];
    x[k0] = 1.0;
    for r in (0..N).rev() {
        let mut v = x[r];
        for k in r + 1..N {
            v -= l[k][r] * x[k];
        }
        x[r] = v / l[r][r];
    }
    let normalise = |x: &mut [f64; MAX]| {
        let n = dot::<N>(x, x).sqrt();
        for v in x.iter_mut().take(N) {
            *v /= n;
        }
    };
    normalise(&mut x);
    let rayleigh = |x: &[f64; MAX]| {
        let mut q = 0.0;
        for r in 0..N {
            let mut ax = 0.0;
            for c in 0..N {
                ax += a[r][c] * x[c];
            }
            q += x[r] * ax;
        }
        q
    };
    let mut mu = rayleigh(&x);
    let mut converged = false;
    for _ in 0..60 {
        cholesky_solve::<N>(&l, &mut x);
        normalise(&mut x);
        let next = rayleigh(&x);
        let change = (mu - next).abs();
        mu = next;
        // The quotient carries rounding of about ε‖A‖, not ε μ: converged when it stops moving at that level.
        if change <= 4.0 * f64::EPSILON * top {
            converged = true;
            break;
        }
    }
    if !converged || !(mu > 1e-10 * top) {
        return None;
    }
    let smin = mu.sqrt();
    if !(smin < threshold) {
        return None;
    }
    let lambda = lambda_max * (1.0 - (smin / threshold).powi(2)).sqrt();
    let mut damped = a;
    for (d, row) in damped.iter_mut().enumerate().take(N) {
        row[d] += lambda * lambda;
    }
    let mut rank = N;
    if smin < singular_threshold {
        // Only σ_min below the rank threshold: the rest of A, σ_min's direction lifted by tr(A), clears s².
        let mut lifted = a;
        for r in 0..N {
            for c in 0..N {
                lifted[r][c] += trace * x[r] * x[c];
            }
            lifted[r][r] -= singular_threshold * singular_threshold;
        }
        if !cholesky_pair::<N>(&mut lifted, &mut damped) {
            return None;
        }
        rank = N - 1;
    } else if !cholesky::<N>(&mut damped) {
        return None;
    }
    Some(Step { qdot: normal_step::<R, C, N>(j, xi, &damped), rank, smallest: smin })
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
    by_shape!(j.rows, j.cols, certified_step(j, xi, damping, singular_threshold))
}

#[inline(always)]
fn certified_step<const R: usize, const C: usize>(
    j: &Small,
    xi: &[f64; MAX],
    damping: Damping,
    singular_threshold: f64,
) -> Option<Step> {
    certified_fixed::<R, C>(j, xi, damping, singular_threshold).ok()
}

/// [`certified_solve`] of an `R × C` matrix.
#[inline(always)]
#[allow(clippy::result_large_err)] // see certified_kernel
fn certified_fixed<const R: usize, const C: usize>(
    j: &Small,
    xi: &[f64; MAX],
    damping: Damping,
    singular_threshold: f64,
) -> Result<Step, Declined> {
    if R <= C {
        certified_kernel::<R, C, R>(j, xi, damping, singular_threshold)
    } else {
        certified_kernel::<R, C, C>(j, xi, damping, singular_threshold)
    }
}

/// [`certified_solve`] of an `R × C` matrix, `N = min(R, C)` (the order of the normal matrix).
#[inline(always)]
#[allow(clippy::result_large_err)] // on the stack in the time loop: a Box would allocate per declined step
fn certified_kernel<const R: usize, const C: usize, const N: usize>(
    j: &Small,
    xi: &[f64; MAX],
    damping: Damping,
    singular_threshold: f64,
) -> Result<Step, Declined> {
    debug_assert!(j.rows == R && j.cols == C && N == R.min(C));
    let (lambda, s) = match damping {
        Damping::Adaptive { threshold, lambda_max } if threshold > 0.0 && lambda_max >= 0.0 => {
            (0.0, threshold.max(singular_threshold))
        }
        Damping::Constant(l) if l > 0.0 && l.is_finite() => (l, singular_threshold),
        _ => return Err(Declined(None)),
    };
    if !(s > 0.0) || !finite::<R, C>(j) || !xi[..R].iter().all(|x| x.is_finite()) {
        return Err(Declined(None));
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
    let normal = a;
    let mut certificate = a;
    for (d, row) in certificate.iter_mut().enumerate().take(N) {
        row[d] -= s * s;
    }
    for (d, row) in a.iter_mut().enumerate().take(N) {
        row[d] += lambda * lambda;
    }
    if !cholesky_pair::<N>(&mut certificate, &mut a) {
        // The normal matrix, for the near-singular step (adaptive damping only: λ = 0 here).
        return Err(Declined((lambda == 0.0).then_some(normal)));
    }
    Ok(Step { qdot: normal_step::<R, C, N>(j, xi, &a), rank: N, smallest: s })
}

/// The step through the normal equations with `l`, the Cholesky factor of `J Jᵀ + λ² I` (wide J: `Jᵀ (L Lᵀ)⁻¹
/// ξ`) or of `Jᵀ J + λ² I` (tall J: `(L Lᵀ)⁻¹ Jᵀ ξ`).
#[inline(always)]
fn normal_step<const R: usize, const C: usize, const N: usize>(
    j: &Small,
    xi: &[f64; MAX],
    l: &[[f64; MAX]; MAX],
) -> [f64; MAX] {
    let mut y = [0.0; MAX];
    let mut qdot = [0.0; MAX];
    if R <= C {
        y[..R].copy_from_slice(&xi[..R]);
        cholesky_solve::<N>(l, &mut y);
        for (c, q) in qdot.iter_mut().enumerate().take(C) {
            // Iterator::sum, as the heap version summed (it starts from −0.0).
            *q = (0..R).map(|r| j.a[c][r] * y[r]).sum();
        }
    } else {
        for (c, v) in y.iter_mut().enumerate().take(C) {
            *v = (0..R).map(|r| j.a[c][r] * xi[r]).sum();
        }
        cholesky_solve::<N>(l, &mut y);
        qdot[..C].copy_from_slice(&y[..C]);
    }
    qdot
}

/// Why [`certified_kernel`] declined: with the normal matrix (J Jᵀ or Jᵀ J) when σ_min fell below the
/// threshold under adaptive damping, for [`near_singular_kernel`].
struct Declined(Option<[[f64; MAX]; MAX]>);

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
