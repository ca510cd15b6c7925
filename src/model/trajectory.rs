//! Sampled motion of a model: configurations, velocities and accelerations over time.

use super::Model;
use crate::{Error, Result};

/// A motion sampled at `time` (s): for each sample, q (nq), v (nv) and a (nv), in the model's conventions
/// (for a free-flyer: position, world-from-base quaternion (w, x, y, z); ṗ and ω in world axes; p̈ and ω̇, the
/// time derivatives of those world-axes vectors). Stored sample-major: `q[i * nq .. (i + 1) * nq]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pub time: Vec<f64>,
    pub nq: usize,
    pub nv: usize,
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
}

impl Trajectory {
    /// An empty trajectory for `model`.
    pub fn new(model: &Model) -> Self {
        Trajectory { time: Vec::new(), nq: model.nq(), nv: model.nv(), q: Vec::new(), v: Vec::new(), a: Vec::new() }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Appends one sample.
    pub fn push(&mut self, t: f64, q: &[f64], v: &[f64], a: &[f64]) -> Result<()> {
        if q.len() != self.nq || v.len() != self.nv || a.len() != self.nv {
            return Err(Error::shape(
                "trajectory sample (q, v, a)",
                format!("({}, {}, {})", self.nq, self.nv, self.nv),
                format!("({}, {}, {})", q.len(), v.len(), a.len()),
            ));
        }
        self.time.push(t);
        self.q.extend_from_slice(q);
        self.v.extend_from_slice(v);
        self.a.extend_from_slice(a);
        Ok(())
    }

    /// Samples `lo..hi` as a trajectory of their own (slices of the flat arrays, no per-sample copy).
    ///
    /// # Panics
    /// `lo > hi` or `hi > self.len()`.
    pub fn samples(&self, lo: usize, hi: usize) -> Trajectory {
        Trajectory {
            time: self.time[lo..hi].to_vec(),
            nq: self.nq,
            nv: self.nv,
            q: self.q[lo * self.nq..hi * self.nq].to_vec(),
            v: self.v[lo * self.nv..hi * self.nv].to_vec(),
            a: self.a[lo * self.nv..hi * self.nv].to_vec(),
        }
    }

    /// Sample `i`: (q, v, a).
    pub fn sample(&self, i: usize) -> (&[f64], &[f64], &[f64]) {
        (
            &self.q[i * self.nq..(i + 1) * self.nq],
            &self.v[i * self.nv..(i + 1) * self.nv],
            &self.a[i * self.nv..(i + 1) * self.nv],
        )
    }

    /// Checks that the trajectory belongs to `model` and that its arrays are consistent and finite.
    pub fn check(&self, model: &Model) -> Result<()> {
        if self.nq != model.nq() || self.nv != model.nv() {
            return Err(Error::shape(
                format!("trajectory for model {}: (nq, nv)", model.name()),
                format!("({}, {})", model.nq(), model.nv()),
                format!("({}, {})", self.nq, self.nv),
            ));
        }
        let n = self.len();
        if self.q.len() != n * self.nq || self.v.len() != n * self.nv || self.a.len() != n * self.nv {
            return Err(Error::shape("trajectory arrays", format!("{n} samples"), "arrays of other lengths"));
        }
        for (name, data, width) in [("q", &self.q, self.nq), ("v", &self.v, self.nv), ("a", &self.a, self.nv)] {
            if let Some(k) = data.iter().position(|x| !x.is_finite()) {
                return Err(Error::invalid(
                    format!("trajectory {name}"),
                    format!(
                        "sample {} (t = {} s), entry {} is not finite",
                        k / width.max(1),
                        self.time[k / width.max(1)],
                        k % width.max(1)
                    ),
                ));
            }
        }
        Ok(())
    }
}
