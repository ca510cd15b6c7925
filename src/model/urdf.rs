//! URDF import and export.
//!
//! Supported: `<link>` with `<inertial>` (origin xyz/rpy, mass, inertia), `<joint>` of type revolute, continuous,
//! prismatic, fixed and floating (a floating joint only from a root link named `world`), with `<origin>`,
//! `<parent>`, `<child>`, `<axis>` (normalised; default 1 0 0) and `<limit>`. Visual and collision elements,
//! meshes (`package://` or not), materials, transmissions, Gazebo extensions, `<dynamics>`, `<calibration>` and
//! `<safety_controller>` are ignored. Unsupported content — planar joints, mimic joints, a floating joint below
//! the root — and malformed content give an [`Error::Urdf`] naming the source, the line and the element.
//!
//! Joint order (and so the order of `q`) is depth-first from the root, children in file order, as in Pinocchio
//! and KDL. `rpy` is URDF's fixed-axis roll–pitch–yaw: R = Rz(yaw) · Ry(pitch) · Rx(roll).
//!
//! A root link named `world` without an inertial stands for the world frame: its child joints attach bodies to
//! the world. Otherwise the root link becomes the root body, fixed to the world by a joint named
//! `<root>_fixed`, or moved by a free-flyer when [`UrdfOptions::floating_base`] is set.

use super::{Inertia, JointKind, JointLimits, Model, ModelBuilder};
use crate::{Error, Result};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// Options for URDF import.
#[derive(Clone, Debug)]
pub struct UrdfOptions {
    /// Attach the root link to the world by a free-flyer joint instead of fixing it.
    pub floating_base: bool,
    /// Name of that free-flyer joint (default `base`; its q entries are `base_px`, …, `base_qz`).
    pub floating_base_name: String,
    /// Refuse an inertia tensor that no rigid body has ([`inertia_problem`]: not positive semi-definite, or
    /// principal moments breaking the triangle inequality) instead of loading it with a warning naming the link
    /// (default: warn, as URDFs from CAD exports often carry such tensors on negligible links).
    pub strict_inertia: bool,
}

impl Default for UrdfOptions {
    fn default() -> Self {
        UrdfOptions { floating_base: false, floating_base_name: "base".into(), strict_inertia: false }
    }
}

/// What is physically impossible about an inertia tensor about the centre of mass, if anything: a negative
/// principal moment (not positive semi-definite), or principal moments `I1 ≤ I2 ≤ I3` with `I1 + I2 < I3` (the
/// triangle inequality every rigid body satisfies, since `I3 = ∫(x² + y²) ≤ ∫(x² + z²) + ∫(y² + z²)`); both
/// with a tolerance of 1e-9 of the largest moment.
pub fn inertia_problem(inertia_com: &Matrix3<f64>) -> Option<String> {
    let sym = (inertia_com + inertia_com.transpose()) * 0.5;
    let mut e: Vec<f64> = sym.symmetric_eigenvalues().iter().copied().collect();
    e.sort_by(f64::total_cmp);
    let tol = 1e-9 * e[2].abs().max(e[0].abs());
    if e[0] < -tol {
        return Some(format!(
            "the inertia tensor is not positive semi-definite (principal moments {:.3e}, {:.3e}, {:.3e} kg·m²)",
            e[0], e[1], e[2]
        ));
    }
    if e[0] + e[1] < e[2] - tol {
        return Some(format!(
            "the principal moments {:.3e}, {:.3e}, {:.3e} kg·m² break the triangle inequality ({:.3e} + {:.3e} < {:.3e}): \
             no rigid body has them",
            e[0], e[1], e[2], e[0], e[1], e[2]
        ));
    }
    None
}

/// Reads a URDF file.
pub fn from_urdf_file(path: &Path, options: &UrdfOptions) -> Result<Model> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    from_urdf_str(&text, &path.display().to_string(), options)
}

struct Ctx<'a> {
    doc: &'a roxmltree::Document<'a>,
    source: &'a str,
}

impl Ctx<'_> {
    fn line(&self, node: roxmltree::Node) -> u32 {
        self.doc.text_pos_at(node.range().start).row
    }
    fn err(&self, node: roxmltree::Node, element: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Urdf {
            source_name: self.source.to_string(),
            line: self.line(node),
            element: element.into(),
            message: message.into(),
        }
    }
    fn required_attr<'n>(&self, node: roxmltree::Node<'n, 'n>, attr: &str, element: &str) -> Result<&'n str> {
        node.attribute(attr).ok_or_else(|| self.err(node, element, format!("missing required attribute `{attr}`")))
    }
    fn numbers<const N: usize>(
        &self,
        node: roxmltree::Node,
        attr: &str,
        element: &str,
        default: [f64; N],
    ) -> Result<[f64; N]> {
        let Some(text) = node.attribute(attr) else {
            return Ok(default);
        };
        let mut out = [0.0; N];
        let mut count = 0;
        for token in text.split_whitespace() {
            let v: f64 = token.parse().map_err(|_| {
                self.err(
                    node,
                    element,
                    format!("attribute `{attr}`: {token:?} is not a number (expected {N} numbers, found {text:?})"),
                )
            })?;
            if !v.is_finite() {
                return Err(self.err(node, element, format!("attribute `{attr}`: {token:?} is not a finite number")));
            }
            if count < N {
                out[count] = v;
            }
            count += 1;
        }
        if count != N {
            return Err(self.err(
                node,
                element,
                format!("attribute `{attr}`: expected {N} numbers, found {count} in {text:?}"),
            ));
        }
        Ok(out)
    }
    fn number(&self, node: roxmltree::Node, attr: &str, element: &str) -> Result<Option<f64>> {
        if node.attribute(attr).is_none() {
            return Ok(None);
        }
        Ok(Some(self.numbers::<1>(node, attr, element, [0.0])?[0]))
    }
    fn origin(&self, parent: roxmltree::Node, element: &str) -> Result<Isometry3<f64>> {
        let mut pose = Isometry3::identity();
        let mut seen = false;
        for origin in parent.children().filter(|n| n.has_tag_name("origin")) {
            if seen {
                return Err(self.err(origin, format!("{element} <origin>"), "more than one <origin>"));
            }
            seen = true;
            let xyz = self.numbers::<3>(origin, "xyz", &format!("{element} <origin>"), [0.0; 3])?;
            let rpy = self.numbers::<3>(origin, "rpy", &format!("{element} <origin>"), [0.0; 3])?;
            pose = pose_from_xyz_rpy(xyz, rpy);
        }
        Ok(pose)
    }
}

/// `Isometry3` from URDF's xyz (m) and fixed-axis rpy (rad).
pub(crate) fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

struct LinkInfo<'a> {
    node: roxmltree::Node<'a, 'a>,
    inertia: Option<Inertia>,
}

struct JointInfo<'a> {
    node: roxmltree::Node<'a, 'a>,
    name: String,
    kind: JointKind,
    is_floating: bool,
    parent: String,
    child: String,
    placement: Isometry3<f64>,
    limits: Option<JointLimits>,
}

/// Parses URDF text; `source_name` names it in errors (a path, or a label for in-memory text).
pub fn from_urdf_str(text: &str, source_name: &str, options: &UrdfOptions) -> Result<Model> {
    let doc = roxmltree::Document::parse(text).map_err(|e| Error::Urdf {
        source_name: source_name.to_string(),
        line: e.pos().row,
        element: "XML".into(),
        message: e.to_string(),
    })?;
    let cx = Ctx { doc: &doc, source: source_name };
    let robot = doc.root_element();
    if !robot.has_tag_name("robot") {
        return Err(cx.err(robot, format!("<{}>", robot.tag_name().name()), "the root element must be <robot>"));
    }
    let robot_name = robot.attribute("name").unwrap_or("robot").to_string();

    let mut links: Vec<(String, LinkInfo)> = Vec::new();
    let mut link_index: HashMap<String, usize> = HashMap::new();
    let mut joints: Vec<JointInfo> = Vec::new();
    let mut joint_names: HashMap<String, u32> = HashMap::new();
    for node in robot.children().filter(|n| n.is_element()) {
        match node.tag_name().name() {
            "link" => {
                let name = cx.required_attr(node, "name", "<link>")?.to_string();
                let element = format!("<link name=\"{name}\">");
                let inertia = parse_inertial(&cx, node, &element, options.strict_inertia)?;
                if let Some(&prev) = link_index.get(&name) {
                    return Err(cx.err(
                        node,
                        element,
                        format!("a link of this name is already defined on line {}", cx.line(links[prev].1.node)),
                    ));
                }
                link_index.insert(name.clone(), links.len());
                links.push((name, LinkInfo { node, inertia }));
            }
            "joint" => {
                let j = parse_joint(&cx, node)?;
                if let Some(prev) = joint_names.insert(j.name.clone(), cx.line(node)) {
                    return Err(cx.err(
                        node,
                        format!("<joint name=\"{}\">", j.name),
                        format!("a joint of this name is already defined on line {prev}"),
                    ));
                }
                joints.push(j);
            }
            _ => {} // materials, transmissions, gazebo extensions
        }
    }
    if links.is_empty() {
        return Err(cx.err(robot, "<robot>", "no <link> elements"));
    }

    // Tree structure: every link has at most one parent joint; exactly one root.
    let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
    let mut child_joints: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
    for (ji, j) in joints.iter().enumerate() {
        let element = format!("<joint name=\"{}\">", j.name);
        let p = *link_index
            .get(&j.parent)
            .ok_or_else(|| cx.err(j.node, &element, format!("parent link {:?} is not defined", j.parent)))?;
        let c = *link_index
            .get(&j.child)
            .ok_or_else(|| cx.err(j.node, &element, format!("child link {:?} is not defined", j.child)))?;
        if p == c {
            return Err(cx.err(j.node, &element, format!("link {:?} is its own parent", j.parent)));
        }
        if let Some(prev) = parent_joint[c] {
            return Err(cx.err(
                j.node,
                &element,
                format!(
                    "link {:?} already has the parent joint {:?} (line {}): a URDF must be a tree",
                    j.child,
                    joints[prev].name,
                    cx.line(joints[prev].node)
                ),
            ));
        }
        parent_joint[c] = Some(ji);
        child_joints[p].push(ji);
    }
    let roots: Vec<usize> = (0..links.len()).filter(|&l| parent_joint[l].is_none()).collect();
    if roots.is_empty() {
        return Err(cx.err(robot, "<robot>", "no root link: the joints form a cycle"));
    }
    if roots.len() > 1 {
        let names: Vec<&str> = roots.iter().map(|&r| links[r].0.as_str()).collect();
        return Err(cx.err(
            robot,
            "<robot>",
            format!(
                "several root links (links without a parent joint): {}; a URDF must be a single tree",
                names.join(", ")
            ),
        ));
    }
    let root = roots[0];

    // Depth-first order from the root, children in file order.
    let mut order: Vec<usize> = Vec::with_capacity(joints.len());
    let mut stack: Vec<usize> = child_joints[root].iter().rev().copied().collect();
    let mut reached = vec![false; links.len()];
    reached[root] = true;
    while let Some(ji) = stack.pop() {
        let c = link_index[&joints[ji].child];
        reached[c] = true;
        order.push(ji);
        stack.extend(child_joints[c].iter().rev().copied());
    }
    if let Some(l) = (0..links.len()).find(|&l| !reached[l]) {
        return Err(cx.err(
            links[l].1.node,
            format!("<link name=\"{}\">", links[l].0),
            "this link is not connected to the root: its joints form a cycle",
        ));
    }

    let root_is_world = links[root].0 == "world" && links[root].1.inertia.is_none();
    let mut builder = ModelBuilder::new(robot_name);
    let mut body_of_link: Vec<Option<usize>> = vec![None; links.len()];
    if root_is_world {
        if options.floating_base {
            return Err(cx.err(links[root].1.node, "<link name=\"world\">", "a floating base was requested, but this URDF attaches its bodies to a `world` link; remove that link or do not request a floating base"));
        }
    } else {
        let (kind, name) = if options.floating_base {
            (JointKind::FreeFlyer, options.floating_base_name.clone())
        } else {
            (JointKind::Fixed, format!("{}_fixed", links[root].0))
        };
        if joint_names.contains_key(&name) {
            return Err(cx.err(
                robot,
                "<robot>",
                format!("the root joint name {name:?} is already used by a joint of the file"),
            ));
        }
        body_of_link[root] = Some(builder.add_body(
            links[root].0.clone(),
            None,
            name,
            kind,
            Isometry3::identity(),
            None,
            links[root].1.inertia,
        ));
    }
    for ji in order {
        let j = &joints[ji];
        let p = link_index[&j.parent];
        let c = link_index[&j.child];
        let parent_body = body_of_link[p];
        if j.is_floating && parent_body.is_some() {
            return Err(cx.err(
                j.node,
                format!("<joint name=\"{}\">", j.name),
                "a floating joint is only supported from the root link `world`",
            ));
        }
        if j.is_floating && j.placement != Isometry3::identity() {
            return Err(cx.err(
                j.node,
                format!("<joint name=\"{}\">", j.name),
                "a floating joint must have an identity <origin> (its configuration is the pose in the world)",
            ));
        }
        body_of_link[c] = Some(builder.add_body(
            links[c].0.clone(),
            parent_body,
            j.name.clone(),
            j.kind.clone(),
            j.placement,
            j.limits,
            links[c].1.inertia,
        ));
    }
    builder.build()
}

fn parse_inertial(cx: &Ctx, link: roxmltree::Node, link_element: &str, strict: bool) -> Result<Option<Inertia>> {
    let mut result = None;
    for inertial in link.children().filter(|n| n.has_tag_name("inertial")) {
        let element = format!("{link_element} <inertial>");
        if result.is_some() {
            return Err(cx.err(inertial, element, "more than one <inertial>"));
        }
        let pose = cx.origin(inertial, &element)?;
        let mass_node = inertial
            .children()
            .find(|n| n.has_tag_name("mass"))
            .ok_or_else(|| cx.err(inertial, &element, "missing <mass>"))?;
        let mass = cx
            .number(mass_node, "value", &format!("{element} <mass>"))?
            .ok_or_else(|| cx.err(mass_node, format!("{element} <mass>"), "missing required attribute `value`"))?;
        if mass < 0.0 {
            return Err(cx.err(mass_node, format!("{element} <mass>"), format!("mass must be >= 0 kg, found {mass}")));
        }
        let inertia_node = inertial
            .children()
            .find(|n| n.has_tag_name("inertia"))
            .ok_or_else(|| cx.err(inertial, &element, "missing <inertia>"))?;
        let ie = format!("{element} <inertia>");
        let get = |a: &str| -> Result<f64> {
            cx.number(inertia_node, a, &ie)?
                .ok_or_else(|| cx.err(inertia_node, &ie, format!("missing required attribute `{a}`")))
        };
        let (ixx, ixy, ixz, iyy, iyz, izz) =
            (get("ixx")?, get("ixy")?, get("ixz")?, get("iyy")?, get("iyz")?, get("izz")?);
        let i_inertial = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
        let r = pose.rotation.to_rotation_matrix();
        let mut inertia_com = r.matrix() * i_inertial * r.matrix().transpose();
        inertia_com = (inertia_com + inertia_com.transpose()) * 0.5;
        if let Some(problem) = inertia_problem(&inertia_com) {
            if strict {
                return Err(cx.err(inertia_node, &ie, problem));
            }
            log::warn!("{}:{}: {ie}: {problem}; loaded as it is", cx.source, cx.line(inertia_node));
        }
        result = Some(Inertia { mass, com: pose.translation.vector, inertia_com });
    }
    Ok(result)
}

fn parse_joint<'a>(cx: &Ctx, node: roxmltree::Node<'a, 'a>) -> Result<JointInfo<'a>> {
    let name = cx.required_attr(node, "name", "<joint>")?.to_string();
    let element = format!("<joint name=\"{name}\">");
    let type_name = cx.required_attr(node, "type", &element)?;
    let link_of = |tag: &str| -> Result<String> {
        let mut found = node.children().filter(|n| n.has_tag_name(tag));
        let n = found.next().ok_or_else(|| cx.err(node, &element, format!("missing <{tag} link=\"...\"/>")))?;
        if found.next().is_some() {
            return Err(cx.err(node, &element, format!("more than one <{tag}>")));
        }
        Ok(cx.required_attr(n, "link", &format!("{element} <{tag}>"))?.to_string())
    };
    let parent = link_of("parent")?;
    let child = link_of("child")?;
    let placement = cx.origin(node, &element)?;
    if let Some(m) = node.children().find(|n| n.has_tag_name("mimic")) {
        return Err(cx.err(
            m,
            format!("{element} <mimic>"),
            "mimic joints are not supported (dynid treats every joint as independent)",
        ));
    }
    let axis_node = node.children().find(|n| n.has_tag_name("axis"));
    let axis_xyz = match axis_node {
        Some(a) => cx.numbers::<3>(a, "xyz", &format!("{element} <axis>"), [1.0, 0.0, 0.0])?,
        None => [1.0, 0.0, 0.0],
    };
    let axis_vec = Vector3::from(axis_xyz);
    let limit_node = node.children().find(|n| n.has_tag_name("limit"));
    let parse_limits = |required: bool| -> Result<Option<JointLimits>> {
        let Some(l) = limit_node else {
            return if required {
                Err(cx.err(node, &element, format!("a {type_name} joint requires a <limit> element")))
            } else {
                Ok(None)
            };
        };
        let le = format!("{element} <limit>");
        let lower = cx.number(l, "lower", &le)?.unwrap_or(0.0);
        let upper = cx.number(l, "upper", &le)?.unwrap_or(0.0);
        if lower > upper {
            return Err(cx.err(l, le, format!("lower limit {lower} is above upper limit {upper}")));
        }
        Ok(Some(JointLimits {
            lower,
            upper,
            velocity: cx.number(l, "velocity", &le)?,
            effort: cx.number(l, "effort", &le)?,
        }))
    };
    let axis = || -> Result<Unit<Vector3<f64>>> {
        Unit::try_new(axis_vec, 1e-12)
            .ok_or_else(|| cx.err(axis_node.unwrap_or(node), format!("{element} <axis>"), "the axis must not be zero"))
    };
    let (kind, limits, is_floating) = match type_name {
        "revolute" => (JointKind::Revolute { axis: axis()? }, parse_limits(true)?, false),
        // A continuous joint's positional limits are ignored by the URDF specification.
        "continuous" => (JointKind::Revolute { axis: axis()? }, None, false),
        "prismatic" => (JointKind::Prismatic { axis: axis()? }, parse_limits(true)?, false),
        "fixed" => (JointKind::Fixed, None, false),
        "floating" => (JointKind::FreeFlyer, None, true),
        "planar" => return Err(cx.err(node, element, "planar joints are not supported")),
        other => {
            return Err(cx.err(
                node,
                element,
                format!("unknown joint type {other:?}; expected revolute, continuous, prismatic, fixed or floating"),
            ));
        }
    };
    Ok(JointInfo { node, name, kind, is_floating, parent, child, placement, limits })
}

fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}

fn origin_element(pose: &Isometry3<f64>) -> String {
    let t = pose.translation.vector;
    let (r, p, y) = pose.rotation.euler_angles();
    format!("<origin xyz=\"{:?} {:?} {:?}\" rpy=\"{:?} {:?} {:?}\"/>", t.x, t.y, t.z, r, p, y)
}

/// Writes any model as URDF text. A root body fixed at the identity becomes the URDF root link; other root joints
/// (free-flyers, moving or offset roots) hang from an added `world` link. Revolute joints without limits are
/// written as `continuous`; a prismatic joint without limits gets ±1e9 m, since URDF requires limits there.
/// Inertias are written about the centre of mass in body axes (rpy 0). Sites are not URDF elements and are
/// written as massless links on fixed joints.
pub fn to_urdf_string(model: &Model) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(s, "<!-- written by dynid {} -->", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(s, "<robot name=\"{}\">", escape(model.name()));
    let implicit_root = |i: usize| {
        let j = &model.joints()[i];
        j.parent.is_none()
            && j.kind == JointKind::Fixed
            && j.placement == Isometry3::identity()
            && j.name == format!("{}_fixed", model.bodies()[i].name)
    };
    let roots: Vec<usize> = model.roots().collect();
    let needs_world = roots.len() > 1 || roots.iter().any(|&r| !implicit_root(r));
    if needs_world {
        let _ = writeln!(s, "  <link name=\"world\"/>");
    }
    for body in model.bodies() {
        match &body.inertia {
            None => {
                let _ = writeln!(s, "  <link name=\"{}\"/>", escape(&body.name));
            }
            Some(inertia) => {
                let c = inertia.com;
                let m = inertia.inertia_com;
                let _ = writeln!(s, "  <link name=\"{}\">", escape(&body.name));
                let _ = writeln!(s, "    <inertial>");
                let _ = writeln!(s, "      <origin xyz=\"{:?} {:?} {:?}\" rpy=\"0 0 0\"/>", c.x, c.y, c.z);
                let _ = writeln!(s, "      <mass value=\"{:?}\"/>", inertia.mass);
                let _ = writeln!(
                    s,
                    "      <inertia ixx=\"{:?}\" ixy=\"{:?}\" ixz=\"{:?}\" iyy=\"{:?}\" iyz=\"{:?}\" izz=\"{:?}\"/>",
                    m[(0, 0)],
                    m[(0, 1)],
                    m[(0, 2)],
                    m[(1, 1)],
                    m[(1, 2)],
                    m[(2, 2)]
                );
                let _ = writeln!(s, "    </inertial>");
                let _ = writeln!(s, "  </link>");
            }
        }
    }
    for (i, joint) in model.joints().iter().enumerate() {
        if !needs_world && implicit_root(i) {
            continue;
        }
        let parent = match joint.parent {
            Some(p) => model.bodies()[p].name.as_str(),
            None => "world",
        };
        let (type_name, axis) = match &joint.kind {
            JointKind::Revolute { axis } if joint.limits.is_some() => ("revolute", Some(axis)),
            JointKind::Revolute { axis } => ("continuous", Some(axis)),
            JointKind::Prismatic { axis } => ("prismatic", Some(axis)),
            JointKind::Fixed => ("fixed", None),
            JointKind::FreeFlyer => ("floating", None),
            // Not URDF: written so that the export (and the model's fingerprint) covers the whole model;
            // `write_urdf` refuses such a model.
            JointKind::Function(_) => ("dynid-function", None),
        };
        let _ = writeln!(s, "  <joint name=\"{}\" type=\"{type_name}\">", escape(&joint.name));
        let _ = writeln!(s, "    <parent link=\"{}\"/>", escape(parent));
        let _ = writeln!(s, "    <child link=\"{}\"/>", escape(&model.bodies()[i].name));
        let _ = writeln!(s, "    {}", origin_element(&joint.placement));
        if let Some(a) = axis {
            let _ = writeln!(s, "    <axis xyz=\"{:?} {:?} {:?}\"/>", a.x, a.y, a.z);
        }
        if let JointKind::Function(f) = &joint.kind {
            let _ = writeln!(s, "    <dynid-function>{}</dynid-function>", escape(&format!("{f:?}")));
        }
        let limits = match (&joint.kind, joint.limits) {
            (_, Some(l)) => Some(l),
            (JointKind::Prismatic { .. }, None) => {
                Some(JointLimits { lower: -1e9, upper: 1e9, velocity: None, effort: None })
            }
            _ => None,
        };
        if let Some(l) = limits {
            let _ = writeln!(
                s,
                "    <limit lower=\"{:?}\" upper=\"{:?}\" effort=\"{:?}\" velocity=\"{:?}\"/>",
                l.lower,
                l.upper,
                l.effort.unwrap_or(0.0),
                l.velocity.unwrap_or(0.0)
            );
        }
        let _ = writeln!(s, "  </joint>");
    }
    for frame in model.frames().iter().filter(|f| f.kind == super::FrameKind::Site) {
        let _ = writeln!(s, "  <link name=\"{}\"/>", escape(&frame.name));
        let _ = writeln!(s, "  <joint name=\"{}_site\" type=\"fixed\">", escape(&frame.name));
        let _ = writeln!(s, "    <parent link=\"{}\"/>", escape(&model.bodies()[frame.body].name));
        let _ = writeln!(s, "    <child link=\"{}\"/>", escape(&frame.name));
        let _ = writeln!(s, "    {}", origin_element(&frame.placement));
        let _ = writeln!(s, "  </joint>");
    }
    let _ = writeln!(s, "</robot>");
    s
}

/// Writes a model to a URDF file atomically (a temporary file in the same directory, then a rename).
pub fn write_urdf(model: &Model, path: &Path) -> Result<()> {
    if let Some(j) = model.joints().iter().find(|j| matches!(j.kind, JointKind::Function(_))) {
        return Err(Error::Model {
            model: model.name().to_string(),
            message: format!(
                "{}: joint {:?} is a function joint (an OpenSim model's), which URDF cannot describe; write the \
                 model as .osim instead",
                path.display(),
                j.name
            ),
        });
    }
    crate::fsutil::write_atomic(path, to_urdf_string(model).as_bytes())
}
