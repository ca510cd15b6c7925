//! The function-based joint: OpenSim's `CustomJoint` (Simbody's `MobilizedBody::FunctionBased`), to which every
//! OpenSim joint type is reduced.
//!
//! ## Motion
//! Six transform axes: three rotations, then three translations. Each axis carries a value `h_k(q)`: a constant, or
//! a chain of scalar functions of **one** independent coordinate of the model (the joint's own, or — through a
//! coordinate coupler — another joint's). The joint's child frame `M` in its parent frame `F` is
//! `R_FM = R(a₀, h₀) · R(a₁, h₁) · R(a₂, h₂)` — rotations about body-fixed axes, each axis given in the frame the
//! previous rotations produced — and `p_FM = Σ h_{3+j} a_{3+j}`, translation axes in `F`. The body frame `B` is
//! fixed in `M` (`child_offset` = `M_from_B`), so the joint's motion is `F_from_B = X_FM(q) · child_offset`.
//!
//! ## Velocity and acceleration
//! With `u₀ = a₀`, `u₁ = R(a₀,h₀) a₁`, `u₂ = R(a₀,h₀) R(a₁,h₁) a₂` (all in `F`), the angular velocity of `M` in `F` is
//! `ω = Σ ḣ_i u_i` and the velocity of `M`'s origin `Σ ḣ_{3+j} a_{3+j}`; `ḣ = h'·q̇_c`, `ḧ = h''·q̇_c² + h'·q̈_c`
//! (chain rule through the functions' first and second derivatives). The motion subspace column of coordinate `c` is
//! `∂(ω, v_B)/∂q̇_c`; its rate follows from `u̇₁ = (ḣ₀u₀) × u₁`, `u̇₂ = (ḣ₀u₀ + ḣ₁u₁) × u₂`.

use super::function::{Jet, ScalarFunction, compose};
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

/// Whether a coordinate is an angle (rad) or a length (m): what `inDegrees` applies to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CoordinateUnit {
    Rotational,
    Translational,
}

/// One of a joint's own independent coordinates (an entry of `q` and `v`).
#[derive(Clone, Debug, PartialEq)]
pub struct JointCoordinate {
    pub name: String,
    pub unit: CoordinateUnit,
    /// OpenSim's `default_value` (rad or m).
    pub default_value: f64,
}

/// What drives one transform axis.
#[derive(Clone, Debug, PartialEq)]
pub enum AxisValue {
    /// A fixed value (rad or m): an axis without a coordinate, or one whose coordinate is locked.
    Constant(f64),
    /// `chain` applied to the independent coordinate `coordinate` (innermost function first: a coupler's function,
    /// then the axis's own). `index` is the coordinate's index in `q` and `v`, set by the model builder.
    Coordinate { coordinate: String, chain: Vec<ScalarFunction>, index: usize },
}

/// One axis of the spatial transform: a unit direction and its value.
#[derive(Clone, Debug, PartialEq)]
pub struct TransformAxis {
    pub axis: Unit<Vector3<f64>>,
    pub value: AxisValue,
}

/// A function-based joint. See the module docs.
#[derive(Clone, Debug, PartialEq)]
pub struct FunctionJoint {
    /// The joint's own independent coordinates, in `q` order.
    pub coordinates: Vec<JointCoordinate>,
    /// Rotations 0–2 (body-fixed sequence), translations 3–5 (along parent-frame axes).
    pub axes: [TransformAxis; 6],
    /// The body frame in the joint's child frame (`M_from_B`).
    pub child_offset: Isometry3<f64>,
    /// The joint's coordinates that are not in `q`: dependent ones (a coupler computes them) and locked ones (held
    /// at their default value). Files may name them; their values there are not read.
    pub held: Vec<JointCoordinate>,
    /// Reproduce Simbody's rate of the motion subspace instead of the exact one (OpenSim compatibility; off by
    /// default). Simbody (`MobilizedBody::FunctionBased`) turns the second and third rotation axes with the angular
    /// velocity of the joint's *first* (respectively first two) coordinates rather than with that of the *rotations*
    /// before them. The two agree when rotation `i` follows coordinate `i` (`ground_pelvis`, hips, single-rotation
    /// knees) and differ when several rotations follow one coordinate (Rajagopal's walker knee: OpenSim's
    /// accelerations there are not the derivative of its own velocities; `tests/osim.rs` shows both).
    pub simbody_hdot: bool,
    /// Index in `q` of the joint's first own coordinate (set by the model builder).
    pub first_index: usize,
}

/// The motion of a function joint at one sample, all in the joint's parent frame `F`, for the body frame `B`.
#[derive(Clone, Copy, Debug)]
pub struct RelativeMotion {
    /// `F_from_B`.
    pub pose: Isometry3<f64>,
    /// Angular velocity of `B` relative to `F`, rad/s.
    pub omega: Vector3<f64>,
    /// Velocity of `B`'s origin relative to `F`, m/s.
    pub velocity: Vector3<f64>,
    /// Angular acceleration relative to `F`, rad/s².
    pub domega: Vector3<f64>,
    /// Classical acceleration of `B`'s origin relative to `F`, m/s².
    pub acceleration: Vector3<f64>,
}

impl FunctionJoint {
    /// Each axis's value and derivatives with respect to its coordinate, and that coordinate's index (None:
    /// constant).
    fn jets(&self, q: &[f64]) -> [(Jet, Option<usize>); 6] {
        std::array::from_fn(|k| match &self.axes[k].value {
            AxisValue::Constant(c) => (Jet::constant(*c), None),
            AxisValue::Coordinate { chain, index, .. } => (compose(chain, q[*index]), Some(*index)),
        })
    }

    /// Indices of `q`/`v` that move this joint (its own coordinates and coupled ones), without repeats.
    pub fn dependencies(&self) -> Vec<usize> {
        let mut out: Vec<usize> = Vec::new();
        for a in &self.axes {
            if let AxisValue::Coordinate { index, .. } = a.value
                && !out.contains(&index)
            {
                out.push(index);
            }
        }
        out
    }

    /// Rotations and the rotated axes `u_i` (in F), and the position of M in F.
    fn geometry(
        &self,
        jets: &[(Jet, Option<usize>); 6],
    ) -> ([UnitQuaternion<f64>; 3], [Vector3<f64>; 3], Vector3<f64>) {
        let rot: [UnitQuaternion<f64>; 3] =
            std::array::from_fn(|i| UnitQuaternion::from_axis_angle(&self.axes[i].axis, jets[i].0.value));
        let u0 = self.axes[0].axis.into_inner();
        let u1 = rot[0] * self.axes[1].axis.into_inner();
        let u2 = rot[0] * rot[1] * self.axes[2].axis.into_inner();
        let p = (3..6).map(|k| self.axes[k].axis.into_inner() * jets[k].0.value).sum();
        (rot, [u0, u1, u2], p)
    }

    /// `F_from_B` at configuration `q` (the model's whole `q`).
    pub fn pose(&self, q: &[f64]) -> Isometry3<f64> {
        let jets = self.jets(q);
        let (rot, _, p) = self.geometry(&jets);
        Isometry3::from_parts(Translation3::from(p), rot[0] * rot[1] * rot[2]) * self.child_offset
    }

    /// Pose, velocity and acceleration of the body relative to the parent frame, from the model's whole `q`, `v`
    /// (= q̇) and `a` (= q̈).
    pub fn relative_motion(&self, q: &[f64], v: &[f64], a: &[f64]) -> RelativeMotion {
        let jets = self.jets(q);
        let (rot, u, p) = self.geometry(&jets);
        let rate = |k: usize| match jets[k].1 {
            Some(c) => (jets[k].0.d1 * v[c], jets[k].0.d2 * v[c] * v[c] + jets[k].0.d1 * a[c]),
            None => (0.0, 0.0),
        };
        let r: [(f64, f64); 6] = std::array::from_fn(rate);
        let omega = u[0] * r[0].0 + u[1] * r[1].0 + u[2] * r[2].0;
        let (w0, w01) = if self.simbody_hdot {
            // The angular velocity of the joint's first own coordinate (all of them when it has one), and of its
            // first two (all of them unless it has more than two).
            let n = self.coordinates.len();
            let upto = |m: usize| -> Vector3<f64> {
                (0..3).filter(|&k| jets[k].1.is_some_and(|c| c < self.first_index + m)).map(|k| u[k] * r[k].0).sum()
            };
            (upto(if n > 1 { 1 } else { n }), upto(if n > 2 { 2 } else { n }))
        } else {
            let w0 = u[0] * r[0].0;
            (w0, w0 + u[1] * r[1].0)
        };
        let du1 = w0.cross(&u[1]);
        let du2 = w01.cross(&u[2]);
        let domega = u[0] * r[0].1 + u[1] * r[1].1 + u[2] * r[2].1 + du1 * r[1].0 + du2 * r[2].0;
        let pm_dot: Vector3<f64> = (3..6).map(|k| self.axes[k].axis.into_inner() * r[k].0).sum();
        let pm_ddot: Vector3<f64> = (3..6).map(|k| self.axes[k].axis.into_inner() * r[k].1).sum();
        let x_fm = Isometry3::from_parts(Translation3::from(p), rot[0] * rot[1] * rot[2]);
        let pose = x_fm * self.child_offset;
        // B's origin is fixed in M at d (F axes) from M's origin.
        let d = pose.translation.vector - p;
        RelativeMotion {
            pose,
            omega,
            velocity: pm_dot + omega.cross(&d),
            domega,
            acceleration: pm_ddot + domega.cross(&d) + omega.cross(&omega.cross(&d)),
        }
    }

    /// The motion-subspace columns at `q`: for each coordinate index this joint depends on, the angular velocity
    /// (F axes) and the velocity of the body origin (F axes) per unit rate of that coordinate.
    pub fn subspace(&self, q: &[f64]) -> Vec<(usize, Vector3<f64>, Vector3<f64>)> {
        let jets = self.jets(q);
        let (_, u, p) = self.geometry(&jets);
        let pose = self.pose(q);
        let d = pose.translation.vector - p;
        let mut out: Vec<(usize, Vector3<f64>, Vector3<f64>)> = Vec::new();
        for (k, (jet, c)) in jets.iter().enumerate() {
            let Some(c) = *c else { continue };
            let (w, v) = if k < 3 {
                let w = u[k] * jet.d1;
                (w, w.cross(&d))
            } else {
                (Vector3::zeros(), self.axes[k].axis.into_inner() * jet.d1)
            };
            match out.iter_mut().find(|e| e.0 == c) {
                Some(e) => {
                    e.1 += w;
                    e.2 += v;
                }
                None => out.push((c, w, v)),
            }
        }
        out
    }
}
