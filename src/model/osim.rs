//! OpenSim models (`.osim`, OpenSim 4.x: `OpenSimDocument Version` 40000–40600) read as a [`Model`].
//!
//! ## What is read
//! - Bodies (`BodySet`): `mass` (kg), `mass_center` (m, body frame), `inertia` = `Ixx Iyy Izz Ixy Ixz Iyz` about the
//!   centre of mass in body axes (kg·m²). dynid's body frame **is** OpenSim's body frame.
//! - Joints (`JointSet`), every one reduced to a [`FunctionJoint`]: `CustomJoint` (its `SpatialTransform`),
//!   `PinJoint` (rotation about z), `SliderJoint` (translation along x), `UniversalJoint` (x then the new y),
//!   `GimbalJoint` and `BallJoint` (body-fixed x–y–z angles), `FreeJoint` (those angles, then translations along the
//!   parent frame's axes), `WeldJoint` (fixed). Parent and child frames are bodies, `ground` or
//!   `PhysicalOffsetFrame`s (`translation`, and `orientation` as a body-fixed x–y–z sequence), chained as deep as
//!   the file has them.
//! - Functions: `Constant`, `LinearFunction`, `SimmSpline`, `PolynomialFunction`, `MultiplierFunction`,
//!   `PiecewiseLinearFunction` ([`super::function`]); an axis of one coordinate at most.
//! - `CoordinateCouplerConstraint` (enforced): the dependent coordinate becomes `scale_factor · f(independent)`,
//!   composed into every axis that follows it (chains of couplers allowed, a cycle refused); it leaves `q`.
//!   Locked coordinates leave `q` too, held at `default_value`.
//! - `gravity` (ground frame).
//!
//! Muscles and other forces, geometry, markers, contact geometry, probes and controllers are ignored, with one info
//! line saying what. An enforced constraint of another type, a prescribed coordinate, an unsupported joint or
//! function, a function of several coordinates, or a file older than OpenSim 4 is refused with an
//! [`Error::Osim`] naming the line and the element.
//!
//! ## Frames
//! OpenSim's ground is Y-up; dynid's world is Z-up. The root joints are placed in the world through the +90° turn
//! about X ([`crate::io::opensim::UpAxis::Y`], the same turn the ground-reaction reader makes): `world = C ·
//! ground`. A root joint with six coordinates (`ground_pelvis`) is the floating base
//! ([`Model::floating_base_dofs`]).

use super::function::{ScalarFunction, Spline};
use super::function_joint::{AxisValue, CoordinateUnit, FunctionJoint, JointCoordinate, TransformAxis};
use super::{Inertia, JointKind, Model, ModelBuilder};
use crate::{Error, Result};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use roxmltree::Node;
use std::collections::{HashMap, HashSet};
use std::ops::Range;
use std::path::Path;

/// The OpenSim versions read (`OpenSimDocument Version`).
pub const OSIM_VERSIONS: Range<u32> = 40000..40700;

/// Byte ranges of a body's inertial values in the source text (the text inside `<mass>`, `<mass_center>`,
/// `<inertia>`), for writing the file back with only these changed.
#[derive(Clone, Debug, PartialEq)]
pub struct OsimBodyText {
    pub name: String,
    pub mass: Range<usize>,
    pub mass_center: Range<usize>,
    pub inertia: Range<usize>,
}

/// An OpenSim model read: the engine's [`Model`], and what writing it back and reading its files need.
#[derive(Clone, Debug)]
pub struct OsimModel {
    pub model: Model,
    /// The file's text, as read.
    pub text: String,
    /// Where the file came from (a path, or a label).
    pub source_name: String,
    /// `OpenSimDocument Version`.
    pub version: u32,
    /// The model's gravity in dynid's world (Z-up), m/s².
    pub gravity: Vector3<f64>,
    /// Per body (engine order), where its inertials are in `text`.
    pub bodies: Vec<OsimBodyText>,
    /// Coordinates that are not in `q`, each with why: `coupled to X by constraint C` or `locked`.
    pub held: Vec<(String, String)>,
    /// What was ignored (muscles, markers, …), for the info line.
    pub ignored: Vec<String>,
}

/// `world_from_ground`: the +90° turn about X (OpenSim's Y-up ground in dynid's Z-up world).
pub fn world_from_ground() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
}

/// Reads an `.osim` file. See the module docs.
pub fn read_osim(path: &Path) -> Result<OsimModel> {
    read_osim_with(path, &OsimOptions::default())
}

/// [`read_osim`] with options.
pub fn read_osim_with(path: &Path, options: &OsimOptions) -> Result<OsimModel> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let osim = parse_osim_with(text, &path.display().to_string(), options)?;
    if !osim.ignored.is_empty() {
        log::info!("{}: ignored (no part of the rigid-body model): {}", path.display(), osim.ignored.join(", "));
    }
    Ok(osim)
}

/// True when the path names an OpenSim model (`.osim`, any case).
pub fn is_osim_path(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("osim"))
}

struct Cx<'a, 'input> {
    doc: &'a roxmltree::Document<'input>,
    source: &'a str,
}

fn describe(node: Node) -> String {
    match node.attribute("name") {
        Some(n) => format!("<{} name=\"{n}\">", node.tag_name().name()),
        None => format!("<{}>", node.tag_name().name()),
    }
}

impl<'a, 'input> Cx<'a, 'input> {
    fn err(&self, node: Node, message: impl Into<String>) -> Error {
        Error::Osim {
            source_name: self.source.to_string(),
            line: self.doc.text_pos_at(node.range().start).row,
            element: describe(node),
            message: message.into(),
        }
    }
    fn child<'n>(&self, node: Node<'n, 'input>, tag: &str) -> Option<Node<'n, 'input>> {
        node.children().find(|n| n.has_tag_name(tag))
    }
    fn required<'n>(&self, node: Node<'n, 'input>, tag: &str) -> Result<Node<'n, 'input>> {
        self.child(node, tag).ok_or_else(|| self.err(node, format!("missing <{tag}>")))
    }
    fn text<'n>(&self, node: Node<'n, 'input>) -> &'n str {
        node.text().unwrap_or("").trim()
    }
    fn numbers(&self, node: Node, expected: Option<usize>) -> Result<Vec<f64>> {
        let text = self.text(node);
        let mut out = Vec::new();
        for token in text.split_whitespace() {
            let v: f64 = token.parse().map_err(|_| self.err(node, format!("{token:?} is not a number")))?;
            if !v.is_finite() {
                return Err(self.err(node, format!("{token:?} is not a finite number")));
            }
            out.push(v);
        }
        if let Some(n) = expected
            && out.len() != n
        {
            return Err(self.err(node, format!("expected {n} numbers, found {} in {text:?}", out.len())));
        }
        Ok(out)
    }
    fn vector(&self, node: Node) -> Result<Vector3<f64>> {
        let v = self.numbers(node, Some(3))?;
        Ok(Vector3::new(v[0], v[1], v[2]))
    }
    fn optional_vector(&self, node: Node, tag: &str) -> Result<Vector3<f64>> {
        match self.child(node, tag) {
            Some(n) => self.vector(n),
            None => Ok(Vector3::zeros()),
        }
    }
    fn number(&self, node: Node) -> Result<f64> {
        Ok(self.numbers(node, Some(1))?[0])
    }
    fn flag(&self, node: Node, tag: &str) -> Result<bool> {
        match self.child(node, tag).map(|n| self.text(n)) {
            None | Some("") => Ok(false),
            Some("true") | Some("1") => Ok(true),
            Some("false") | Some("0") => Ok(false),
            Some(other) => Err(self.err(node, format!("<{tag}> must be true or false, found {other:?}"))),
        }
    }
    fn text_range(&self, node: Node) -> Range<usize> {
        match node.first_child().filter(|c| c.is_text()) {
            Some(t) => t.range(),
            None => {
                // `<mass/>` or `<mass></mass>`: an empty range just before the closing tag (not written back).
                let end = node.range().end;
                end..end
            }
        }
    }

    /// A function element (the child of `parent` that is one), with what it is for.
    fn function(&self, parent: Node) -> Result<Option<ScalarFunction>> {
        let Some(f) = parent.children().find(|n| n.is_element() && is_function_tag(n.tag_name().name())) else {
            if let Some(other) = parent.children().find(|n| {
                n.is_element() && (n.tag_name().name().ends_with("Spline") || n.tag_name().name().ends_with("Function"))
            }) {
                return Err(self.err(
                    other,
                    "unsupported function (supported: Constant, LinearFunction, SimmSpline, PolynomialFunction, \
                     MultiplierFunction, PiecewiseLinearFunction)",
                ));
            }
            return Ok(None);
        };
        self.parse_function(f).map(Some)
    }

    fn parse_function(&self, f: Node) -> Result<ScalarFunction> {
        let what = format!("{}:{}: {}", self.source, self.doc.text_pos_at(f.range().start).row, describe(f));
        Ok(match f.tag_name().name() {
            "Constant" => ScalarFunction::Constant(self.number(self.required(f, "value")?)?),
            "LinearFunction" => {
                let c = self.numbers(self.required(f, "coefficients")?, Some(2))?;
                ScalarFunction::Linear { slope: c[0], intercept: c[1] }
            }
            "PolynomialFunction" => {
                let c = self.numbers(self.required(f, "coefficients")?, None)?;
                if c.is_empty() {
                    return Err(self.err(f, "<coefficients> is empty"));
                }
                ScalarFunction::Polynomial(c)
            }
            "SimmSpline" | "PiecewiseLinearFunction" => {
                let x = self.numbers(self.required(f, "x")?, None)?;
                let y = self.numbers(self.required(f, "y")?, None)?;
                if f.has_tag_name("SimmSpline") {
                    ScalarFunction::SimmSpline(Spline::new(x, y, &what)?)
                } else {
                    ScalarFunction::piecewise_linear(x, y, &what)?
                }
            }
            "MultiplierFunction" => {
                let inner_parent = self.required(f, "function")?;
                let inner = self.function(inner_parent)?.ok_or_else(|| self.err(inner_parent, "holds no function"))?;
                let scale = match self.child(f, "scale") {
                    Some(s) => self.number(s)?,
                    None => 1.0,
                };
                ScalarFunction::Multiplier { scale, function: Box::new(inner) }
            }
            _ => unreachable!("is_function_tag"),
        })
    }
}

fn is_function_tag(tag: &str) -> bool {
    matches!(
        tag,
        "Constant"
            | "LinearFunction"
            | "SimmSpline"
            | "PolynomialFunction"
            | "MultiplierFunction"
            | "PiecewiseLinearFunction"
    )
}

/// OpenSim's frame orientation: a body-fixed x–y–z sequence, rad.
fn body_fixed_xyz(r: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), r.x)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), r.y)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), r.z)
}

/// A frame named by a socket: ground or a body, and the frame's pose in it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Anchor {
    Ground,
    Body(usize),
}

struct Coordinate<'n, 'i> {
    node: Node<'n, 'i>,
    name: String,
    default_value: f64,
    locked: bool,
}

struct JointInfo<'n, 'i> {
    node: Node<'n, 'i>,
    name: String,
    parent: (Anchor, Isometry3<f64>),
    child: (usize, Isometry3<f64>),
    coordinates: Vec<Coordinate<'n, 'i>>,
    /// Per transform axis: direction, coordinate names (0 or 1), function.
    axes: Vec<(Unit<Vector3<f64>>, Option<String>, ScalarFunction)>,
    weld: bool,
}

/// How an `.osim` file is read.
#[derive(Clone, Debug, Default)]
pub struct OsimOptions {
    /// Reproduce Simbody's motion-subspace rate ([`FunctionJoint::simbody_hdot`]) instead of the exact one.
    pub simbody_hdot: bool,
}

/// Parses `.osim` text; `source_name` names it in errors.
pub fn parse_osim(text: String, source_name: &str) -> Result<OsimModel> {
    parse_osim_with(text, source_name, &OsimOptions::default())
}

/// [`parse_osim`] with options.
pub fn parse_osim_with(text: String, source_name: &str, options: &OsimOptions) -> Result<OsimModel> {
    let parsed = parse_inner(&text, source_name, options)?;
    let (model, version, gravity, bodies, held, ignored) = parsed;
    Ok(OsimModel { model, text, source_name: source_name.to_string(), version, gravity, bodies, held, ignored })
}

type Parsed = (Model, u32, Vector3<f64>, Vec<OsimBodyText>, Vec<(String, String)>, Vec<String>);

fn parse_inner(text: &str, source_name: &str, options: &OsimOptions) -> Result<Parsed> {
    let doc = roxmltree::Document::parse(text).map_err(|e| Error::Osim {
        source_name: source_name.to_string(),
        line: e.pos().row,
        element: "XML".into(),
        message: e.to_string(),
    })?;
    let cx = Cx { doc: &doc, source: source_name };
    let root = doc.root_element();
    if !root.has_tag_name("OpenSimDocument") {
        return Err(cx.err(root, "the root element must be <OpenSimDocument> (is this an OpenSim model?)"));
    }
    let version: u32 = root
        .attribute("Version")
        .and_then(|v| v.trim().parse().ok())
        .ok_or_else(|| cx.err(root, "missing or unreadable Version attribute"))?;
    if version < OSIM_VERSIONS.start {
        return Err(cx.err(
            root,
            format!(
                "Version {version} is an OpenSim 3.x file; dynid reads OpenSim 4 models (Version {}–{}): open it \
                 in OpenSim 4 and save it again",
                OSIM_VERSIONS.start,
                OSIM_VERSIONS.end - 1
            ),
        ));
    }
    if version >= 50000 {
        return Err(cx.err(root, format!("Version {version} is newer than OpenSim 4; dynid reads OpenSim 4.x models")));
    }
    if version >= OSIM_VERSIONS.end {
        log::warn!("{source_name}: Version {version} is newer than OpenSim 4.6; read as a 4.6 model");
    }
    let model_node = cx.required(root, "Model")?;
    let model_name = model_node.attribute("name").unwrap_or("osim").to_string();
    let gravity_ground = match cx.child(model_node, "gravity") {
        Some(g) => cx.vector(g)?,
        None => Vector3::new(0.0, -9.80665, 0.0),
    };
    let objects = |set: &str| -> Vec<Node> {
        cx.child(model_node, set)
            .and_then(|s| cx.child(s, "objects"))
            .map(|o| o.children().filter(|n| n.is_element()).collect())
            .unwrap_or_default()
    };
    let mut ignored = Vec::new();
    for (set, what) in [
        ("ForceSet", "forces (muscles and others)"),
        ("MarkerSet", "markers"),
        ("ContactGeometrySet", "contact geometry"),
        ("ProbeSet", "probes"),
        ("ControllerSet", "controllers"),
        ("ComponentSet", "components"),
    ] {
        let n = objects(set).len();
        if n > 0 {
            ignored.push(format!("{n} {what}"));
        }
    }

    // Bodies.
    let mut body_nodes: Vec<Node> = Vec::new();
    let mut body_index: HashMap<String, usize> = HashMap::new();
    for b in objects("BodySet") {
        if !b.has_tag_name("Body") {
            return Err(cx.err(b, "a BodySet holds <Body> elements only"));
        }
        let name = b.attribute("name").ok_or_else(|| cx.err(b, "a body without a name"))?.to_string();
        if name == "ground" || body_index.insert(name.clone(), body_nodes.len()).is_some() {
            return Err(cx.err(b, format!("two bodies are named {name:?}")));
        }
        body_nodes.push(b);
    }
    if body_nodes.is_empty() {
        return Err(cx.err(model_node, "the model has no bodies (no <BodySet> with <Body> elements)"));
    }

    // Joints.
    let mut joints: Vec<JointInfo> = Vec::new();
    for j in objects("JointSet") {
        joints.push(parse_joint(&cx, j, &body_index)?);
    }

    // Constraints: couplers only.
    let mut couplers: HashMap<String, (Node, String, ScalarFunction)> = HashMap::new();
    for c in objects("ConstraintSet") {
        let enforced = match cx.child(c, "isEnforced").map(|n| cx.text(n)) {
            Some("false") | Some("0") => false,
            _ => !cx.flag(c, "isDisabled")?,
        };
        if !enforced {
            continue;
        }
        if !c.has_tag_name("CoordinateCouplerConstraint") {
            return Err(cx.err(
                c,
                "an enforced constraint of this type is not supported (dynid treats the model as a tree with \
                 coordinate couplers only); disable it in the model",
            ));
        }
        let independent = cx.text(cx.required(c, "independent_coordinate_names")?).to_string();
        let names: Vec<&str> = independent.split_whitespace().collect();
        if names.len() != 1 {
            return Err(
                cx.err(c, format!("a coupler of {} independent coordinates is not supported (one only)", names.len()))
            );
        }
        let dependent = cx.text(cx.required(c, "dependent_coordinate_name")?).to_string();
        let fnode = cx.required(c, "coupled_coordinates_function")?;
        let mut f = cx.function(fnode)?.ok_or_else(|| cx.err(fnode, "holds no function"))?;
        let scale = match cx.child(c, "scale_factor") {
            Some(s) => cx.number(s)?,
            None => 1.0,
        };
        if scale != 1.0 {
            f = ScalarFunction::Multiplier { scale, function: Box::new(f) };
        }
        if couplers.insert(dependent.clone(), (c, names[0].to_string(), f)).is_some() {
            return Err(cx.err(c, format!("coordinate {dependent:?} is the dependent of two couplers")));
        }
    }

    // Coordinates: which are in q.
    let mut coordinate_owner: HashMap<String, usize> = HashMap::new();
    for (ji, j) in joints.iter().enumerate() {
        for c in &j.coordinates {
            if coordinate_owner.insert(c.name.clone(), ji).is_some() {
                return Err(cx.err(c.node, format!("two coordinates are named {:?}", c.name)));
            }
        }
    }
    let coordinate = |name: &str| -> Option<&Coordinate> {
        coordinate_owner.get(name).and_then(|&ji| joints[ji].coordinates.iter().find(|c| c.name == name))
    };
    for (dep, (node, ind, _)) in &couplers {
        for n in [dep, ind] {
            if coordinate(n).is_none() {
                return Err(cx.err(*node, format!("names coordinate {n:?}, which no joint has")));
            }
        }
    }
    // A coordinate's value: the independent coordinate it follows (None: constant) and the chain of functions.
    let resolve = |name: &str| -> Result<(Option<String>, Vec<ScalarFunction>, f64)> {
        let mut chain: Vec<ScalarFunction> = Vec::new();
        let mut seen: Vec<String> = Vec::new();
        let mut current = name.to_string();
        loop {
            if seen.contains(&current) {
                let (node, _, _) = &couplers[name];
                return Err(
                    cx.err(*node, format!("coordinate couplers form a cycle: {} → {current}", seen.join(" → ")))
                );
            }
            seen.push(current.clone());
            let c = coordinate(&current).expect("checked above");
            if c.locked {
                // Held at its default: the chain evaluated there.
                let v = super::function::compose(&chain, c.default_value).value;
                return Ok((None, Vec::new(), v));
            }
            match couplers.get(&current) {
                Some((_, ind, f)) => {
                    chain.insert(0, f.clone());
                    current = ind.clone();
                }
                None => return Ok((Some(current), chain, 0.0)),
            }
        }
    };
    let mut held: Vec<(String, String)> = Vec::new();
    for j in &joints {
        for c in &j.coordinates {
            if let Some((node, ind, _)) = couplers.get(&c.name) {
                held.push((c.name.clone(), format!("coupled to {ind} by {}", describe(*node))));
            } else if c.locked {
                held.push((c.name.clone(), "locked".to_string()));
            }
        }
        if let Some(c) = j.coordinates.iter().find(|c| {
            cx.flag(c.node, "prescribed").unwrap_or(false)
                && cx.child(c.node, "prescribed_function").is_some_and(|p| p.has_children())
        }) {
            return Err(cx.err(c.node, "a prescribed coordinate is not supported"));
        }
    }
    let is_held = |name: &str| held.iter().any(|(n, _)| n == name);

    // The tree: from ground, depth first, children in file order.
    let mut parent_of: Vec<Option<usize>> = vec![None; body_nodes.len()];
    for (ji, j) in joints.iter().enumerate() {
        if let Some(other) = parent_of[j.child.0] {
            return Err(cx.err(
                j.node,
                format!(
                    "body {:?} is the child of two joints ({:?} and this one): closed loops are not supported",
                    body_nodes[j.child.0].attribute("name").unwrap_or(""),
                    joints[other].name
                ),
            ));
        }
        parent_of[j.child.0] = Some(ji);
    }
    let mut order: Vec<usize> = Vec::new(); // joint indices
    let mut placed: HashSet<usize> = HashSet::new();
    fn visit(
        anchor: Anchor,
        joints: &[JointInfo],
        order: &mut Vec<usize>,
        placed: &mut HashSet<usize>,
        depth: usize,
    ) -> bool {
        if depth > 10_000 {
            return false;
        }
        for (ji, j) in joints.iter().enumerate() {
            if j.parent.0 == anchor && placed.insert(j.child.0) {
                order.push(ji);
                if !visit(Anchor::Body(j.child.0), joints, order, placed, depth + 1) {
                    return false;
                }
            }
        }
        true
    }
    if !visit(Anchor::Ground, &joints, &mut order, &mut placed, 0) {
        return Err(cx.err(model_node, "the joint tree is too deep"));
    }
    if let Some(b) = (0..body_nodes.len()).find(|b| !placed.contains(b)) {
        return Err(cx.err(
            body_nodes[b],
            match parent_of[b] {
                None => {
                    "no joint attaches this body (every body needs a joint to ground or to another body)".to_string()
                }
                Some(ji) => {
                    format!("joint {:?} does not connect this body to ground (a closed loop?)", joints[ji].name)
                }
            },
        ));
    }

    // Build.
    let mut builder = ModelBuilder::new(model_name);
    let mut engine_of: Vec<Option<usize>> = vec![None; body_nodes.len()];
    let mut texts = Vec::new();
    for &ji in &order {
        let j = &joints[ji];
        let b = j.child.0;
        let bnode = body_nodes[b];
        let bname = bnode.attribute("name").unwrap_or("").to_string();
        let mass_node = cx.required(bnode, "mass")?;
        let com_node = cx.required(bnode, "mass_center")?;
        let inertia_node = cx.required(bnode, "inertia")?;
        let mass = cx.number(mass_node)?;
        let com = cx.vector(com_node)?;
        let i = cx.numbers(inertia_node, Some(6))?;
        let inertia_com = Matrix3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2]);
        let inertia = Inertia { mass, com, inertia_com };
        inertia.validate(&format!("{source_name}: body {bname:?}"))?;
        if let Some(problem) = super::urdf::inertia_problem(&inertia_com)
            && mass > 0.0
        {
            log::warn!("{source_name}: body {bname:?}: {problem}");
        }
        texts.push(OsimBodyText {
            name: bname.clone(),
            mass: cx.text_range(mass_node),
            mass_center: cx.text_range(com_node),
            inertia: cx.text_range(inertia_node),
        });
        let (parent, placement) = match j.parent.0 {
            Anchor::Ground => (None, Isometry3::from_parts(Translation3::identity(), world_from_ground()) * j.parent.1),
            Anchor::Body(p) => (Some(engine_of[p].expect("parents first")), j.parent.1),
        };
        let kind = if j.weld {
            JointKind::Fixed
        } else {
            let own: Vec<JointCoordinate> = j
                .coordinates
                .iter()
                .map(|c| JointCoordinate {
                    name: c.name.clone(),
                    unit: coordinate_unit(j, &c.name),
                    default_value: c.default_value,
                })
                .collect();
            let (free, held_here): (Vec<_>, Vec<_>) = own.into_iter().partition(|c| !is_held(&c.name));
            let mut axes = Vec::with_capacity(6);
            for (axis, coord, f) in &j.axes {
                let value = match coord {
                    None => AxisValue::Constant(f.jet(0.0).value),
                    Some(name) => {
                        let (ind, mut chain, constant) = resolve(name)?;
                        match ind {
                            None => {
                                AxisValue::Constant(super::function::compose(std::slice::from_ref(f), constant).value)
                            }
                            Some(ind) => {
                                chain.push(f.clone());
                                AxisValue::Coordinate { coordinate: ind, chain, index: 0 }
                            }
                        }
                    }
                };
                axes.push(TransformAxis { axis: *axis, value });
            }
            let axes: [TransformAxis; 6] = axes.try_into().expect("six axes");
            JointKind::Function(Box::new(FunctionJoint {
                coordinates: free,
                axes,
                child_offset: j.child.1.inverse(),
                held: held_here,
                simbody_hdot: options.simbody_hdot,
                first_index: 0,
            }))
        };
        let placement = if j.weld { placement * j.child.1.inverse() } else { placement };
        let id = builder.add_body(bname, parent, j.name.clone(), kind, placement, None, Some(inertia));
        engine_of[b] = Some(id);
    }
    let model = builder.build()?;
    let gravity = world_from_ground() * gravity_ground;
    Ok((model, version, gravity, texts, held, ignored))
}

/// Rotational when a rotation axis of the joint follows the coordinate, translational otherwise.
fn coordinate_unit(j: &JointInfo, name: &str) -> CoordinateUnit {
    if j.axes[..3].iter().any(|(_, c, _)| c.as_deref() == Some(name)) {
        CoordinateUnit::Rotational
    } else {
        CoordinateUnit::Translational
    }
}

fn parse_joint<'n, 'i>(cx: &Cx<'_, 'i>, j: Node<'n, 'i>, bodies: &HashMap<String, usize>) -> Result<JointInfo<'n, 'i>> {
    let kind = j.tag_name().name();
    let name = j.attribute("name").ok_or_else(|| cx.err(j, "a joint without a name"))?.to_string();
    let supported = [
        "CustomJoint",
        "PinJoint",
        "SliderJoint",
        "UniversalJoint",
        "GimbalJoint",
        "BallJoint",
        "FreeJoint",
        "WeldJoint",
    ];
    if !supported.contains(&kind) {
        return Err(cx.err(j, format!("unsupported joint type (supported: {})", supported.join(", "))));
    }
    // Frames the joint owns.
    let mut own_frames: HashMap<String, Node> = HashMap::new();
    if let Some(frames) = cx.child(j, "frames") {
        for f in frames.children().filter(|n| n.is_element()) {
            if !f.has_tag_name("PhysicalOffsetFrame") {
                return Err(cx.err(f, "a joint's frames must be PhysicalOffsetFrames"));
            }
            if let Some(n) = f.attribute("name") {
                own_frames.insert(n.to_string(), f);
            }
        }
    }
    let socket = |tag: &str| -> Result<String> {
        let n = cx.required(j, tag)?;
        let t = cx.text(n);
        if t.is_empty() {
            return Err(cx.err(n, "is empty"));
        }
        Ok(t.to_string())
    };
    let resolve = |path: &str, at: Node| -> Result<(Anchor, Isometry3<f64>)> {
        resolve_frame(cx, path, at, &own_frames, bodies, 0)
    };
    let parent_node = cx.required(j, "socket_parent_frame")?;
    let child_node = cx.required(j, "socket_child_frame")?;
    let parent = resolve(&socket("socket_parent_frame")?, parent_node)?;
    let child = match resolve(&socket("socket_child_frame")?, child_node)? {
        (Anchor::Body(b), x) => (b, x),
        (Anchor::Ground, _) => return Err(cx.err(child_node, "the child frame is ground: ground cannot move")),
    };
    if parent.0 == Anchor::Body(child.0) {
        return Err(cx.err(j, "the parent and child frames are on the same body"));
    }
    let mut coordinates = Vec::new();
    if let Some(cs) = cx.child(j, "coordinates") {
        for c in cs.children().filter(|n| n.has_tag_name("Coordinate")) {
            let cname = c.attribute("name").ok_or_else(|| cx.err(c, "a coordinate without a name"))?.to_string();
            let default_value = match cx.child(c, "default_value") {
                Some(d) => cx.number(d)?,
                None => 0.0,
            };
            coordinates.push(Coordinate { node: c, name: cname, default_value, locked: cx.flag(c, "locked")? });
        }
    }
    let names: Vec<String> = coordinates.iter().map(|c| c.name.clone()).collect();
    let need = |n: usize| -> Result<()> {
        if names.len() != n {
            return Err(cx.err(j, format!("a {kind} has {n} coordinate(s), found {}", names.len())));
        }
        Ok(())
    };
    let unit = |v: Vector3<f64>| Unit::new_normalize(v);
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
    let identity = ScalarFunction::Linear { slope: 1.0, intercept: 0.0 };
    let zero = ScalarFunction::Constant(0.0);
    let mut axes: Vec<(Unit<Vector3<f64>>, Option<String>, ScalarFunction)> = Vec::new();
    let mut standard = |rot: &[(Vector3<f64>, usize)], trans: &[(Vector3<f64>, usize)]| {
        // Rotation slots in order, remaining rotation slots zero; the same for translations.
        let defaults = [x, y, z];
        for k in 0..3 {
            match rot.get(k) {
                Some((a, c)) => axes.push((unit(*a), Some(names[*c].clone()), identity.clone())),
                None => axes.push((unit(defaults[k]), None, zero.clone())),
            }
        }
        for k in 0..3 {
            match trans.get(k) {
                Some((a, c)) => axes.push((unit(*a), Some(names[*c].clone()), identity.clone())),
                None => axes.push((unit(defaults[k]), None, zero.clone())),
            }
        }
    };
    let mut weld = false;
    match kind {
        "WeldJoint" => {
            need(0)?;
            weld = true;
        }
        "PinJoint" => {
            need(1)?;
            standard(&[(z, 0)], &[]);
        }
        "SliderJoint" => {
            need(1)?;
            standard(&[], &[(x, 0)]);
        }
        "UniversalJoint" => {
            need(2)?;
            standard(&[(x, 0), (y, 1)], &[]);
        }
        "GimbalJoint" | "BallJoint" => {
            need(3)?;
            standard(&[(x, 0), (y, 1), (z, 2)], &[]);
        }
        "FreeJoint" => {
            need(6)?;
            standard(&[(x, 0), (y, 1), (z, 2)], &[(x, 3), (y, 4), (z, 5)]);
        }
        _ => {
            let st = cx.required(j, "SpatialTransform")?;
            let order = ["rotation1", "rotation2", "rotation3", "translation1", "translation2", "translation3"];
            let found: Vec<Node> = st.children().filter(|n| n.has_tag_name("TransformAxis")).collect();
            for (k, slot) in order.iter().enumerate() {
                let Some(ta) = found.iter().find(|n| n.attribute("name") == Some(slot)).copied() else {
                    // OpenSim fills an absent axis with a zero function.
                    axes.push((unit([x, y, z][k % 3]), None, zero.clone()));
                    continue;
                };
                let axis = match cx.child(ta, "axis") {
                    Some(a) => cx.vector(a)?,
                    None => [x, y, z][k % 3],
                };
                if axis.norm() < 1e-12 {
                    return Err(cx.err(ta, "the axis is zero"));
                }
                let coords: Vec<String> = cx
                    .child(ta, "coordinates")
                    .map(|c| cx.text(c).split_whitespace().map(str::to_string).collect())
                    .unwrap_or_default();
                if coords.len() > 1 {
                    return Err(cx.err(ta, "a transform axis of several coordinates is not supported (one at most)"));
                }
                let coord = coords.into_iter().next();
                if let Some(c) = &coord
                    && !names.contains(c)
                {
                    return Err(cx.err(ta, format!("names coordinate {c:?}, which is not one of the joint's")));
                }
                let f = match (cx.function(ta)?, &coord) {
                    (Some(f), _) => f,
                    (None, Some(_)) => identity.clone(),
                    (None, None) => zero.clone(),
                };
                axes.push((unit(axis), coord, f));
            }
            if let Some(extra) = found.iter().find(|n| !order.contains(&n.attribute("name").unwrap_or(""))) {
                return Err(cx.err(*extra, "a TransformAxis must be named rotation1–3 or translation1–3"));
            }
        }
    }
    Ok(JointInfo { node: j, name, parent, child, coordinates, axes, weld })
}

/// A socket path to (ground or body, pose of the frame in it).
fn resolve_frame(
    cx: &Cx,
    path: &str,
    at: Node,
    own: &HashMap<String, Node>,
    bodies: &HashMap<String, usize>,
    depth: usize,
) -> Result<(Anchor, Isometry3<f64>)> {
    if depth > 64 {
        return Err(cx.err(at, "offset frames nest too deep (a cycle?)"));
    }
    let segments: Vec<&str> = path.split('/').filter(|s| !s.is_empty() && *s != "." && *s != "..").collect();
    let last = segments.last().copied().unwrap_or("");
    let body_or_ground = |name: &str| -> Option<Anchor> {
        if name == "ground" { Some(Anchor::Ground) } else { bodies.get(name).map(|&b| Anchor::Body(b)) }
    };
    // A frame of this joint (`femur_r_offset`, `/jointset/knee_r/femur_r_offset`), else a body or ground.
    let in_jointset = segments.len() >= 2 && segments[segments.len() - 2] != "bodyset";
    if let Some(f) = own.get(last).filter(|_| segments.len() == 1 || in_jointset) {
        let parent_path = cx.text(cx.required(*f, "socket_parent")?).to_string();
        let translation = cx.optional_vector(*f, "translation")?;
        let orientation = cx.optional_vector(*f, "orientation")?;
        let (anchor, base) = resolve_frame(cx, &parent_path, *f, own, bodies, depth + 1)?;
        return Ok((
            anchor,
            base * Isometry3::from_parts(Translation3::from(translation), body_fixed_xyz(&orientation)),
        ));
    }
    match body_or_ground(last) {
        Some(a) => Ok((a, Isometry3::identity())),
        None => Err(cx.err(at, format!("frame {path:?} is neither ground, a body, nor one of the joint's frames"))),
    }
}

/// The model file with each body's `mass`, `mass_center` and `inertia` replaced by `inertias` (engine body
/// order; `None` leaves a body as it was). Every other byte is as read.
pub fn osim_with_inertias(osim: &OsimModel, inertias: &[Option<Inertia>]) -> Result<String> {
    if inertias.len() != osim.bodies.len() {
        return Err(Error::shape("inertias for the .osim bodies", osim.bodies.len(), inertias.len()));
    }
    let mut edits: Vec<(Range<usize>, String)> = Vec::new();
    for (b, inertia) in osim.bodies.iter().zip(inertias) {
        let Some(i) = inertia else { continue };
        i.validate(&format!("body {:?}", b.name))?;
        let m = &i.inertia_com;
        let g = |x: f64| format!("{x:?}");
        for (range, value) in [
            (&b.mass, g(i.mass)),
            (&b.mass_center, format!("{} {} {}", g(i.com.x), g(i.com.y), g(i.com.z))),
            (
                &b.inertia,
                format!(
                    "{} {} {} {} {} {}",
                    g(m[(0, 0)]),
                    g(m[(1, 1)]),
                    g(m[(2, 2)]),
                    g(m[(0, 1)]),
                    g(m[(0, 2)]),
                    g(m[(1, 2)])
                ),
            ),
        ] {
            if range.is_empty() {
                return Err(Error::Model {
                    model: osim.model.name().to_string(),
                    message: format!("body {:?}: an empty inertial element cannot be written back", b.name),
                });
            }
            edits.push((range.clone(), value));
        }
    }
    edits.sort_by_key(|(r, _)| r.start);
    let mut out = String::with_capacity(osim.text.len());
    let mut at = 0;
    for (r, v) in edits {
        out.push_str(&osim.text[at..r.start]);
        out.push_str(&v);
        at = r.end;
    }
    out.push_str(&osim.text[at..]);
    Ok(out)
}
