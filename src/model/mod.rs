//! Kinematic trees: bodies, joints and frames; constructors from Modified Denavit–Hartenberg tables, URDF and
//! built-in models; forward kinematics, geometric Jacobians and pseudo-inverses.
//!
//! The split follows Pinocchio: a [`Model`] is immutable once built and describes the tree; a [`Workspace`] is
//! the mutable scratch that the algorithms ([`forward_kinematics`], [`frame_jacobian`], …) fill. One model can be
//! shared by many threads, each with its own workspace.
//!
//! ## Structure
//! Body `i` is attached to its parent body (or to the world) by joint `i`: bodies and joints share indices, and
//! parents always come before their children. The pose of body `i` is
//! `world_from_body[i] = world_from_body[parent] · placement[i] · motion_i(q)`, where `placement` is the joint
//! frame in the parent body's frame at q = 0 and `motion` is a rotation about (revolute) or a translation along
//! (prismatic) the joint axis, expressed in the joint frame. The body frame *is* the joint frame (as in URDF, where
//! the child link's frame is the joint frame). Every body has a frame of the same name; extra frames ("sites":
//! sensors, markers, end effectors) are attached to a body with a fixed placement.
//!
//! ## Configuration and velocity vectors
//! `q` (length [`Model::nq`]) and `v` (length [`Model::nv`]) concatenate the joints in body order. A revolute or
//! prismatic joint takes one entry in each (rad or m, rad/s or m/s). A free-flyer joint takes 7 entries of `q` —
//! position (px, py, pz) of the body origin in the world, m, then the world-from-body unit quaternion
//! (qw, qx, qy, qz) — and 6 of `v`: the time derivative of that position and the angular velocity, both in world
//! axes. Free-flyers are only allowed at the root (their parent is the world).
//!
//! ```
//! use dynid::model::{self, forward_kinematics, frame_jacobian, frame_pose, ReferenceFrame, UrdfOptions, Workspace};
//! use nalgebra::{DMatrix, Vector3};
//!
//! // A one-link URDF on a free-flyer: q = (px, py, pz, qw, qx, qy, qz), quaternion w first, world-from-body.
//! let urdf = r#"<robot name="r"><link name="pelvis"/></robot>"#;
//! let options = UrdfOptions { floating_base: true, ..UrdfOptions::default() };
//! let m = model::from_urdf_str(urdf, "inline", &options).unwrap();
//! let h = std::f64::consts::FRAC_1_SQRT_2;
//! let q = [1.0, 2.0, 0.0, h, 0.0, 0.0, h]; // a quarter turn about world z
//! let mut ws = Workspace::new(&m);
//! forward_kinematics(&m, &mut ws, &q).unwrap();
//! let pose = frame_pose(&m, &ws, m.frame_id("pelvis").unwrap()).unwrap();
//! // The body's x axis points along world y.
//! assert!((pose.rotation * Vector3::x() - Vector3::y()).norm() < 1e-15);
//! // Jacobian rows: linear velocity (0..3) then angular velocity (3..6); world axes.
//! let mut j = DMatrix::zeros(6, m.nv());
//! frame_jacobian(&m, &ws, 0, ReferenceFrame::World, &mut j).unwrap();
//! assert_eq!(j, DMatrix::identity(6, 6)); // v = (ṗ, ω), both in world axes
//! ```

mod builtin;
pub mod function;
mod function_joint;
mod human;
mod kinematics;
mod mdh;
pub mod osim;
mod trajectory;
mod urdf;

pub use crate::linalg::{
    DampedInverse, Damping, PseudoInverse, damped_pseudo_inverse, pseudo_inverse, pseudo_inverse_full_row_rank,
};
pub use builtin::{ArmLengths, Planar3rLengths, arm3, arm6, builtin, builtin_names, planar3r};
pub use function_joint::{AxisValue, CoordinateUnit, FunctionJoint, JointCoordinate, RelativeMotion, TransformAxis};
pub use human::{
    HumanGeometry, HumanParams, SegmentRow, Sex, human, human_geometry, human_segment_names, segment_table,
};
pub use kinematics::{
    ReferenceFrame, Workspace, forward_kinematics, frame_jacobian, frame_pose, integrate, point_jacobian,
};
pub use mdh::{MdhJoint, MdhRow};
pub use trajectory::Trajectory;
pub use urdf::{UrdfOptions, from_urdf_file, from_urdf_str, inertia_problem, to_urdf_string, write_urdf};

use crate::{Error, Result};
use nalgebra::{Isometry3, Matrix3, Unit, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// Index of a body (and of the joint that attaches it to its parent).
pub type BodyId = usize;
/// Index of a frame in [`Model::frames`].
pub type FrameId = usize;

/// What a joint does. Axes are unit vectors in the joint frame.
#[derive(Clone, Debug, PartialEq)]
pub enum JointKind {
    /// Rotation by `q` (rad) about `axis`.
    Revolute { axis: Unit<Vector3<f64>> },
    /// Translation by `q` (m) along `axis`.
    Prismatic { axis: Unit<Vector3<f64>> },
    /// No motion: the body is rigidly attached to its parent.
    Fixed,
    /// Six degrees of freedom; only at the root. See the module docs for its `q` and `v` layout.
    FreeFlyer,
    /// Rotations and translations as functions of coordinates (OpenSim's joints): one `q` and one `v` entry per own
    /// coordinate, `v` = q̇. Its axes may also follow other joints' coordinates (couplers). See [`FunctionJoint`].
    Function(Box<FunctionJoint>),
}

impl JointKind {
    /// Number of configuration entries.
    pub fn nq(&self) -> usize {
        match self {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => 1,
            JointKind::Fixed => 0,
            JointKind::FreeFlyer => 7,
            JointKind::Function(f) => f.coordinates.len(),
        }
    }
    /// Number of velocity entries.
    pub fn nv(&self) -> usize {
        match self {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => 1,
            JointKind::Fixed => 0,
            JointKind::FreeFlyer => 6,
            JointKind::Function(f) => f.coordinates.len(),
        }
    }
    /// A short lowercase name: "revolute", "prismatic", "fixed", "free-flyer", "function".
    pub fn type_name(&self) -> &'static str {
        match self {
            JointKind::Revolute { .. } => "revolute",
            JointKind::Prismatic { .. } => "prismatic",
            JointKind::Fixed => "fixed",
            JointKind::FreeFlyer => "free-flyer",
            JointKind::Function(_) => "function",
        }
    }
}

/// Position limits (rad or m) and, when known, velocity (rad/s or m/s) and effort (N·m or N) limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    pub velocity: Option<f64>,
    pub effort: Option<f64>,
}

/// A joint: it attaches body `i` to `parent` (a body, or the world when `None`).
#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: Option<BodyId>,
    /// The joint frame in the parent body's frame (or in the world frame for a root joint) at q = 0.
    pub placement: Isometry3<f64>,
    /// `None` for unlimited joints (URDF "continuous", free-flyers, fixed joints).
    pub limits: Option<JointLimits>,
    /// First index of this joint in `q`.
    pub q_index: usize,
    /// First index of this joint in `v`.
    pub v_index: usize,
}

/// Rigid-body inertia in the body frame: mass (kg), centre of mass (m, body frame) and the inertia tensor about
/// the centre of mass in body axes (kg·m²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia_com: Matrix3<f64>,
}

impl Inertia {
    /// Checks finiteness, a non-negative mass and a symmetric inertia tensor (to 1e-12 relative).
    pub fn validate(&self, what: &str) -> Result<()> {
        let finite = self.mass.is_finite()
            && self.com.iter().all(|x| x.is_finite())
            && self.inertia_com.iter().all(|x| x.is_finite());
        if !finite {
            return Err(Error::invalid(what, "inertial values must be finite numbers"));
        }
        if self.mass < 0.0 {
            return Err(Error::invalid(what, format!("mass must be >= 0 kg, found {}", self.mass)));
        }
        let asym = (self.inertia_com - self.inertia_com.transpose()).abs().max();
        if asym > 1e-12 * self.inertia_com.abs().max().max(1e-300) {
            return Err(Error::invalid(what, "inertia tensor is not symmetric"));
        }
        Ok(())
    }
}

/// A body: a link of the tree. Virtual (massless) bodies carry `inertia: None`.
#[derive(Clone, Debug)]
pub struct Body {
    pub name: String,
    pub inertia: Option<Inertia>,
}

/// Whether a frame is a body's own frame or an extra site attached to a body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameKind {
    Body,
    Site,
}

/// A named frame rigidly attached to a body.
#[derive(Clone, Debug)]
pub struct Frame {
    pub name: String,
    pub body: BodyId,
    /// The frame in its body's frame (`body_from_frame`).
    pub placement: Isometry3<f64>,
    pub kind: FrameKind,
}

/// An immutable kinematic tree. Build one with [`ModelBuilder`], [`Model::from_mdh`], [`from_urdf_file`] or
/// [`builtin`].
#[derive(Clone, Debug)]
pub struct Model {
    name: String,
    bodies: Vec<Body>,
    joints: Vec<Joint>,
    frames: Vec<Frame>,
    nq: usize,
    nv: usize,
    children: Vec<Vec<BodyId>>,
    frame_index: HashMap<String, FrameId>,
    joint_index: HashMap<String, BodyId>,
}

impl Model {
    pub fn name(&self) -> &str {
        &self.name
    }
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }
    /// Length of the configuration vector `q`.
    pub fn nq(&self) -> usize {
        self.nq
    }
    /// Length of the velocity vector `v` (the number of degrees of freedom).
    pub fn nv(&self) -> usize {
        self.nv
    }
    pub fn n_bodies(&self) -> usize {
        self.bodies.len()
    }
    /// Children of a body, in the order they were added.
    pub fn children(&self, body: BodyId) -> &[BodyId] {
        &self.children[body]
    }
    /// Bodies attached directly to the world.
    pub fn roots(&self) -> impl Iterator<Item = BodyId> + '_ {
        self.joints.iter().enumerate().filter(|(_, j)| j.parent.is_none()).map(|(i, _)| i)
    }
    /// True when the root joint moves its body with six degrees of freedom ([`Model::floating_base_dofs`]).
    pub fn has_floating_base(&self) -> bool {
        self.floating_base_dofs().is_some()
    }
    /// Sum of the body masses, kg.
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().filter_map(|b| b.inertia.map(|i| i.mass)).fold(0.0, |a, m| a + m)
    }

    /// The frame with this name, or an error listing what exists.
    pub fn frame_id(&self, name: &str) -> Result<FrameId> {
        self.frame_index.get(name).copied().ok_or_else(|| Error::Model {
            model: self.name.clone(),
            message: format!("no frame named {name:?}; frames are: {}", self.frame_names().join(", ")),
        })
    }
    /// The body attached by the joint with this name.
    pub fn joint_id(&self, name: &str) -> Result<BodyId> {
        self.joint_index.get(name).copied().ok_or_else(|| Error::Model {
            model: self.name.clone(),
            message: format!(
                "no joint named {name:?}; joints are: {}",
                self.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>().join(", ")
            ),
        })
    }
    pub fn frame_names(&self) -> Vec<&str> {
        self.frames.iter().map(|f| f.name.as_str()).collect()
    }

    /// Names of the entries of `q`: the joint name for 1-DOF joints; `<joint>_px, _py, _pz, _qw, _qx, _qy, _qz`
    /// for a free-flyer.
    pub fn q_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.nq);
        for j in &self.joints {
            match &j.kind {
                JointKind::FreeFlyer => {
                    for s in ["px", "py", "pz", "qw", "qx", "qy", "qz"] {
                        names.push(format!("{}_{s}", j.name));
                    }
                }
                JointKind::Fixed => {}
                JointKind::Function(f) => names.extend(f.coordinates.iter().map(|c| c.name.clone())),
                _ => names.push(j.name.clone()),
            }
        }
        names
    }
    /// Names of the entries of `v`: the joint name for 1-DOF joints; `<joint>_dx, _dy, _dz, _wx, _wy, _wz` for a
    /// free-flyer (world-axes derivative of the position, world-axes angular velocity).
    pub fn v_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.nv);
        for j in &self.joints {
            match &j.kind {
                JointKind::FreeFlyer => {
                    for s in ["dx", "dy", "dz", "wx", "wy", "wz"] {
                        names.push(format!("{}_{s}", j.name));
                    }
                }
                JointKind::Fixed => {}
                JointKind::Function(f) => names.extend(f.coordinates.iter().map(|c| c.name.clone())),
                _ => names.push(j.name.clone()),
            }
        }
        names
    }

    /// The neutral configuration: zero joint values, identity free-flyer orientation, function joints' coordinates
    /// at their default values.
    pub fn neutral_configuration(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.nq];
        for j in &self.joints {
            match &j.kind {
                JointKind::FreeFlyer => q[j.q_index + 3] = 1.0,
                JointKind::Function(f) => {
                    for (k, c) in f.coordinates.iter().enumerate() {
                        q[j.q_index + k] = c.default_value;
                    }
                }
                _ => {}
            }
        }
        q
    }

    /// The root joint's `v` indices when it moves its body with six degrees of freedom (a free-flyer, or a
    /// function joint with six own coordinates such as OpenSim's `ground_pelvis`): the floating base.
    pub fn floating_base_dofs(&self) -> Option<std::ops::Range<usize>> {
        let j = self.joints.iter().find(|j| j.parent.is_none())?;
        match &j.kind {
            JointKind::FreeFlyer => Some(j.v_index..j.v_index + 6),
            JointKind::Function(f) if f.coordinates.len() == 6 => Some(j.v_index..j.v_index + 6),
            _ => None,
        }
    }

    /// Bodies from the root down to `body`, inclusive, root first, without allocating.
    pub fn ancestors(&self, body: BodyId) -> Ancestors<'_> {
        Ancestors { model: self, next: Some(body) }
    }

    /// A copy of this model with one more site frame attached to `body` (`body_from_frame` = `placement`).
    pub fn with_site(&self, name: &str, body: BodyId, placement: Isometry3<f64>) -> Result<Model> {
        let err = |message: String| Error::Model { model: self.name.clone(), message };
        if body >= self.bodies.len() {
            return Err(err(format!("site {name:?}: body index {body} does not exist")));
        }
        if self.frame_index.contains_key(name) {
            return Err(err(format!("a frame named {name:?} already exists")));
        }
        let mut m = self.clone();
        m.frame_index.insert(name.to_string(), m.frames.len());
        m.frames.push(Frame { name: name.to_string(), body, placement, kind: FrameKind::Site });
        Ok(m)
    }

    /// A copy of this model with `body`'s inertia replaced (`None`: massless).
    pub fn with_inertia(&self, body: BodyId, inertia: Option<Inertia>) -> Result<Model> {
        if body >= self.bodies.len() {
            return Err(Error::Model {
                model: self.name.clone(),
                message: format!("body index {body} does not exist"),
            });
        }
        if let Some(i) = &inertia {
            i.validate(&format!("model {}: body {:?}", self.name, self.bodies[body].name))?;
        }
        let mut m = self.clone();
        m.bodies[body].inertia = inertia;
        Ok(m)
    }

    /// The body with this name.
    pub fn body_id(&self, name: &str) -> Result<BodyId> {
        match self.frame_index.get(name) {
            Some(&f) if self.frames[f].kind == FrameKind::Body => Ok(self.frames[f].body),
            _ => Err(Error::Model {
                model: self.name.clone(),
                message: format!(
                    "no body named {name:?}; bodies are: {}",
                    self.bodies.iter().map(|b| b.name.as_str()).collect::<Vec<_>>().join(", ")
                ),
            }),
        }
    }

    /// Builds a model from a Modified Denavit–Hartenberg table (Khalil–Kleinfinger), see [`MdhRow`].
    pub fn from_mdh(name: &str, rows: &[MdhRow]) -> Result<Model> {
        mdh::build(name, rows)
    }

    /// Reads a model from a model specification: `builtin:NAME[:key=value,...]`, an OpenSim model (`.osim`) or a
    /// URDF path.
    pub fn load(spec: &str, options: &UrdfOptions) -> Result<Model> {
        if let Some(rest) = spec.strip_prefix("builtin:") {
            builtin(rest)
        } else if osim::is_osim_path(Path::new(spec)) {
            Ok(osim::read_osim(Path::new(spec))?.model)
        } else {
            from_urdf_file(Path::new(spec), options)
        }
    }
}

/// A short identity of a model's structure, frames and inertias: the 64-bit FNV-1a hash of its URDF export, in
/// hex. Files computed for one model (identifications, databases) record it so that another model is refused.
pub fn fingerprint(model: &Model) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    // The comment line names dynid's version, which is not part of the model.
    for line in to_urdf_string(model).lines().filter(|l| !l.trim_start().starts_with("<!--")) {
        for byte in line.bytes().chain(std::iter::once(b'\n')) {
            h ^= byte as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// Sets every function joint's axis coordinate index from the coordinate's name (an own coordinate of some
/// function joint of the model).
fn resolve_coordinates(model: &str, joints: &mut [Joint]) -> Result<()> {
    let mut index: HashMap<String, usize> = HashMap::new();
    for j in joints.iter() {
        if let JointKind::Function(f) = &j.kind {
            for (k, c) in f.coordinates.iter().enumerate() {
                if index.insert(c.name.clone(), j.q_index + k).is_some() {
                    return Err(Error::Model {
                        model: model.to_string(),
                        message: format!("two coordinates are named {:?}", c.name),
                    });
                }
            }
        }
    }
    for j in joints.iter_mut() {
        let name = j.name.clone();
        let first = j.q_index;
        if let JointKind::Function(f) = &mut j.kind {
            f.first_index = first;
            for axis in f.axes.iter_mut() {
                if let AxisValue::Coordinate { coordinate, index: slot, .. } = &mut axis.value {
                    *slot = *index.get(coordinate.as_str()).ok_or_else(|| Error::Model {
                        model: model.to_string(),
                        message: format!(
                            "joint {name:?}: a transform axis follows coordinate {coordinate:?}, which is no \
                             independent coordinate of the model"
                        ),
                    })?;
                }
            }
        }
    }
    Ok(())
}

/// Iterator over a body and its ancestors, from the body up to the root.
pub struct Ancestors<'a> {
    model: &'a Model,
    next: Option<BodyId>,
}

impl Iterator for Ancestors<'_> {
    type Item = BodyId;
    fn next(&mut self) -> Option<BodyId> {
        let current = self.next?;
        self.next = self.model.joints[current].parent;
        Some(current)
    }
}

/// Builds a [`Model`] one body at a time. Parents must be added before their children.
#[derive(Clone, Debug)]
pub struct ModelBuilder {
    name: String,
    bodies: Vec<Body>,
    joints: Vec<Joint>,
    sites: Vec<Frame>,
}

impl ModelBuilder {
    pub fn new(name: impl Into<String>) -> Self {
        ModelBuilder { name: name.into(), bodies: Vec::new(), joints: Vec::new(), sites: Vec::new() }
    }

    /// Adds a body attached to `parent` (None: the world) by a joint; returns its index. `q_index` and `v_index`
    /// are assigned by [`ModelBuilder::build`].
    #[allow(clippy::too_many_arguments)] // one argument per field of the body and its joint
    pub fn add_body(
        &mut self,
        body_name: impl Into<String>,
        parent: Option<BodyId>,
        joint_name: impl Into<String>,
        kind: JointKind,
        placement: Isometry3<f64>,
        limits: Option<JointLimits>,
        inertia: Option<Inertia>,
    ) -> BodyId {
        self.bodies.push(Body { name: body_name.into(), inertia });
        self.joints.push(Joint { name: joint_name.into(), kind, parent, placement, limits, q_index: 0, v_index: 0 });
        self.bodies.len() - 1
    }

    /// Attaches an extra frame (a sensor site, a marker, an end effector) to `body`.
    pub fn add_site(&mut self, name: impl Into<String>, body: BodyId, placement: Isometry3<f64>) {
        self.sites.push(Frame { name: name.into(), body, placement, kind: FrameKind::Site });
    }

    /// Number of bodies added so far.
    pub fn n_bodies(&self) -> usize {
        self.bodies.len()
    }

    /// Validates the tree and computes the index tables.
    pub fn build(self) -> Result<Model> {
        let err = |message: String| Error::Model { model: self.name.clone(), message };
        let mut joints = self.joints;
        let (mut nq, mut nv) = (0, 0);
        let mut joint_index = HashMap::new();
        let mut body_names = HashMap::new();
        let mut children = vec![Vec::new(); joints.len()];
        for (i, joint) in joints.iter_mut().enumerate() {
            let body = &self.bodies[i];
            if let Some(p) = joint.parent {
                if p >= i {
                    return Err(err(format!(
                        "body {:?} (index {i}) has parent index {p}: parents must be added before their children",
                        body.name
                    )));
                }
                children[p].push(i);
            }
            if joint.kind == JointKind::FreeFlyer && joint.parent.is_some() {
                return Err(err(format!(
                    "joint {:?}: a free-flyer joint is only supported at the root (its parent must be the world)",
                    joint.name
                )));
            }
            if !joint.placement.translation.vector.iter().all(|x| x.is_finite())
                || !joint.placement.rotation.coords.iter().all(|x| x.is_finite())
            {
                return Err(err(format!("joint {:?}: placement is not finite", joint.name)));
            }
            if let JointKind::Revolute { axis } | JointKind::Prismatic { axis } = &joint.kind
                && !axis.iter().all(|x| x.is_finite())
            {
                return Err(err(format!("joint {:?}: axis is not finite", joint.name)));
            }
            if let Some(l) = joint.limits
                && !(l.lower <= l.upper)
            {
                return Err(err(format!(
                    "joint {:?}: lower limit {} is above upper limit {}",
                    joint.name, l.lower, l.upper
                )));
            }
            if let Some(inertia) = &body.inertia {
                inertia.validate(&format!("model {}: body {:?}", self.name, body.name))?;
            }
            if let JointKind::Function(f) = &joint.kind {
                let finite = f.axes.iter().all(|a| a.axis.iter().all(|x| x.is_finite()))
                    && f.child_offset.translation.vector.iter().all(|x| x.is_finite())
                    && f.child_offset.rotation.coords.iter().all(|x| x.is_finite());
                if !finite {
                    return Err(err(format!("joint {:?}: an axis or the child offset is not finite", joint.name)));
                }
            }
            if joint_index.insert(joint.name.clone(), i).is_some() {
                return Err(err(format!("two joints are named {:?}", joint.name)));
            }
            if body_names.insert(body.name.clone(), i).is_some() {
                return Err(err(format!("two bodies are named {:?}", body.name)));
            }
            joint.q_index = nq;
            joint.v_index = nv;
            nq += joint.kind.nq();
            nv += joint.kind.nv();
        }
        resolve_coordinates(&self.name, &mut joints)?;
        let mut frames: Vec<Frame> = self
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| Frame {
                name: b.name.clone(),
                body: i,
                placement: Isometry3::identity(),
                kind: FrameKind::Body,
            })
            .collect();
        for site in self.sites {
            if site.body >= self.bodies.len() {
                return Err(err(format!(
                    "site {:?} is attached to body index {} which does not exist",
                    site.name, site.body
                )));
            }
            frames.push(site);
        }
        let mut frame_index = HashMap::new();
        for (i, f) in frames.iter().enumerate() {
            if frame_index.insert(f.name.clone(), i).is_some() {
                return Err(err(format!("two frames are named {:?}", f.name)));
            }
        }
        Ok(Model { name: self.name, bodies: self.bodies, joints, frames, nq, nv, children, frame_index, joint_index })
    }
}
