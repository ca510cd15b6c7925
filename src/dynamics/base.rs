//! Base (identifiable) parameters by Gautier's numerical method: QR with column pivoting by column norm on the
//! base-link regressor of random samples. Independent columns give the base parameters, the others regroup
//! into them: `ΦB = Φ₁ + β Φ₂` and `YB1 Φ = YB1[:, independent] · ΦB` for every motion.

use super::params::ParameterLayout;
use super::regressor::stack_base_regressor;
use crate::linalg::{qr, solve_upper_triangular};
use crate::model::{JointKind, Model, Trajectory};
use crate::{Error, Result};
use nalgebra::{DMatrix, Vector3};

/// The base parameters of a model.
#[derive(Clone, Debug)]
pub struct BaseParameters {
    /// Standard-parameter indices (into the layout) of the base parameters, increasing.
    pub independent: Vec<usize>,
    /// The other standard-parameter indices, increasing (unidentifiable or regrouped).
    pub dependent: Vec<usize>,
    /// `β`, independent.len() × dependent.len(): `ΦB = Φ[independent] + β · Φ[dependent]`.
    pub beta: DMatrix<f64>,
    /// Readable names, e.g. `"XX_torso + 0.0816 m_head"`.
    pub names: Vec<String>,
    /// Standard parameters that appear in no base parameter (their regressor columns are zero).
    pub unidentifiable: Vec<usize>,
}

/// Options for [`base_parameters`].
#[derive(Clone, Copy, Debug)]
pub struct BaseOptions {
    /// Random samples used for the QR (6 rows each). Default: enough for 4× as many rows as parameters.
    pub samples: Option<usize>,
    /// Seed of the random samples.
    pub seed: u64,
    /// Relative tolerance on |R_ii| for the rank, and on |β| below which a coefficient is dropped.
    pub rtol: f64,
}

impl Default for BaseOptions {
    fn default() -> Self {
        BaseOptions { samples: None, seed: 0x5EED, rtol: 1e-9 }
    }
}

struct SplitMix(u64);
impl SplitMix {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Random states: joints within their limits (or ±π), velocities ±2 rad/s, accelerations ±10 rad/s²,
/// a random base pose and twist for a free-flyer.
pub fn random_trajectory(model: &Model, samples: usize, seed: u64) -> Trajectory {
    let mut rng = SplitMix(seed);
    let mut traj = Trajectory::new(model);
    let mut q = model.neutral_configuration();
    let mut v = vec![0.0; model.nv()];
    let mut a = vec![0.0; model.nv()];
    for s in 0..samples {
        for j in model.joints() {
            let (iq, iv) = (j.q_index, j.v_index);
            match &j.kind {
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                    q[iq] = match j.limits {
                        Some(l) if l.upper > l.lower => rng.uniform(l.lower, l.upper),
                        _ => rng.uniform(-std::f64::consts::PI, std::f64::consts::PI),
                    };
                    v[iv] = rng.uniform(-2.0, 2.0);
                    a[iv] = rng.uniform(-10.0, 10.0);
                }
                JointKind::Function(f) => {
                    // Within ±1 of the default (rad or m): the spline-driven joints' fitted range.
                    for (k, c) in f.coordinates.iter().enumerate() {
                        q[iq + k] = c.default_value + rng.uniform(-1.0, 1.0);
                        v[iv + k] = rng.uniform(-2.0, 2.0);
                        a[iv + k] = rng.uniform(-10.0, 10.0);
                    }
                }
                JointKind::FreeFlyer => {
                    let quat = nalgebra::UnitQuaternion::from_euler_angles(
                        rng.uniform(-3.0, 3.0),
                        rng.uniform(-1.5, 1.5),
                        rng.uniform(-3.0, 3.0),
                    );
                    let p = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(0.0, 1.5)];
                    q[iq..iq + 3].copy_from_slice(&p);
                    q[iq + 3..iq + 7].copy_from_slice(&[quat.w, quat.i, quat.j, quat.k]);
                    for k in 0..6 {
                        v[iv + k] = rng.uniform(-2.0, 2.0);
                        a[iv + k] = rng.uniform(-10.0, 10.0);
                    }
                }
                JointKind::Fixed => {}
            }
        }
        traj.push(s as f64, &q, &v, &a).expect("sizes match the model");
    }
    traj
}

/// Computes the base parameters of `model` (with `layout`) from the regressor of random samples.
pub fn base_parameters(
    model: &Model,
    layout: &ParameterLayout,
    gravity: &Vector3<f64>,
    options: &BaseOptions,
) -> Result<BaseParameters> {
    let p = layout.len();
    let samples = options.samples.unwrap_or((4 * p).div_ceil(6) + 10);
    let traj = random_trajectory(model, samples, options.seed);
    let w = stack_base_regressor(model, layout, &traj, gravity, super::regressor::default_threads())?;
    base_parameters_from_regressor(&w, &layout.names(), options.rtol)
}

/// Base parameters from a (rich enough) stacked regressor `w` with named columns.
pub fn base_parameters_from_regressor(w: &DMatrix<f64>, names: &[String], rtol: f64) -> Result<BaseParameters> {
    let p = w.ncols();
    if names.len() != p {
        return Err(Error::shape("base parameter names", p, names.len()));
    }
    if w.nrows() < p {
        return Err(Error::invalid(
            "base parameters",
            format!(
                "the regressor has {} rows for {p} parameters; it needs at least as many rows as parameters",
                w.nrows()
            ),
        ));
    }
    let f = qr(w, true)?;
    let rank = f.rank(rtol);
    if rank == 0 {
        return Err(Error::invalid("base parameters", "the regressor is zero: no parameter is identifiable"));
    }
    let r = f.r();
    let r11 = r.view((0, 0), (rank, rank)).into_owned();
    let r12 = r.view((0, rank), (rank, p - rank)).into_owned();
    let beta_pivoted = solve_upper_triangular(&r11, &r12)?;
    // Reorder both sets by parameter index for readability.
    let mut ind: Vec<(usize, usize)> = (0..rank).map(|i| (f.perm[i], i)).collect();
    ind.sort();
    let mut dep: Vec<(usize, usize)> = (rank..p).map(|j| (f.perm[j], j - rank)).collect();
    dep.sort();
    let independent: Vec<usize> = ind.iter().map(|x| x.0).collect();
    let dependent: Vec<usize> = dep.iter().map(|x| x.0).collect();
    // A coefficient is rounding noise when its contribution |β|·‖column‖ is negligible against the regressor's
    // largest column; unidentifiable (zero) columns then get no coefficients at all.
    let col_norms: Vec<f64> = (0..p).map(|j| w.column(j).norm()).collect();
    let max_norm = col_norms.iter().fold(0.0f64, |a, &b| a.max(b));
    let mut beta = DMatrix::zeros(rank, p - rank);
    for (i, &(ci, pi)) in ind.iter().enumerate() {
        for (j, &(_, pj)) in dep.iter().enumerate() {
            let b = beta_pivoted[(pi, pj)];
            beta[(i, j)] = if b.abs() * col_norms[ci] <= rtol * 1e-1 * max_norm { 0.0 } else { b };
        }
    }
    let unidentifiable: Vec<usize> =
        (0..dependent.len()).filter(|&j| beta.column(j).iter().all(|&b| b == 0.0)).map(|j| dependent[j]).collect();
    let names = independent
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            let mut s = names[k].clone();
            for (j, &d) in dependent.iter().enumerate() {
                let b = beta[(i, j)];
                if b != 0.0 {
                    let sign = if b < 0.0 { '-' } else { '+' };
                    if (b.abs() - 1.0).abs() < 1e-9 {
                        s.push_str(&format!(" {sign} {}", names[d]));
                    } else {
                        s.push_str(&format!(" {sign} {:.6} {}", b.abs(), names[d]));
                    }
                }
            }
            s
        })
        .collect();
    Ok(BaseParameters { independent, dependent, beta, names, unidentifiable })
}

impl BaseParameters {
    pub fn len(&self) -> usize {
        self.independent.len()
    }
    pub fn is_empty(&self) -> bool {
        self.independent.is_empty()
    }
    /// ΦB from full standard parameters.
    pub fn from_standard(&self, phi: &[f64]) -> Vec<f64> {
        (0..self.len())
            .map(|i| {
                phi[self.independent[i]]
                    + (0..self.dependent.len()).map(|j| self.beta[(i, j)] * phi[self.dependent[j]]).sum::<f64>()
            })
            .collect()
    }
    /// The regrouping matrix K (base × standard): ΦB = K Φ.
    pub fn regrouping_matrix(&self, n_standard: usize) -> DMatrix<f64> {
        let mut k = DMatrix::zeros(self.len(), n_standard);
        for (i, &c) in self.independent.iter().enumerate() {
            k[(i, c)] = 1.0;
            for (j, &d) in self.dependent.iter().enumerate() {
                k[(i, d)] = self.beta[(i, j)];
            }
        }
        k
    }
    /// The base regressor: the independent columns of a full regressor.
    pub fn select_columns(&self, y: &DMatrix<f64>) -> DMatrix<f64> {
        y.select_columns(&self.independent)
    }
    /// Null-space directions of the full regressor, one per dependent parameter: e_d − Σ β e_i.
    pub fn null_space(&self, n_standard: usize) -> DMatrix<f64> {
        let mut n = DMatrix::zeros(n_standard, self.dependent.len());
        for (j, &d) in self.dependent.iter().enumerate() {
            n[(d, j)] = 1.0;
            for (i, &c) in self.independent.iter().enumerate() {
                n[(c, j)] = -self.beta[(i, j)];
            }
        }
        n
    }
}
