//! Structured fuzzing: the input bytes drive a generator of documents that are well formed where random bytes
//! rarely are — URDF trees of links and joints, CSV files whose headers are the columns a reader expects — and
//! the values inside are where the bytes go wild (NaN, infinities, negative masses, inertias breaking the
//! triangle inequality, cycles, missing parents, unsorted or repeated times, missing or doubled columns). The
//! document then goes through the plain target's entry point, so everything past the reader runs as well.
//!
//! The bytes are read as a sequence of choices, as `arbitrary::Unstructured` reads them; the reader is written here
//! (a few lines) so that `cargo test` replays the committed corpora without the fuzz crate's dependencies. An
//! exhausted input answers 0 to every further choice, so any prefix is a valid, smaller document (libFuzzer's
//! minimisation works on it).

use super::model;
use crate::io::csv::{WRENCH_COLUMNS, trajectory_columns};
use std::fmt::Write;

/// The input bytes as a sequence of choices.
struct Choices<'a> {
    data: &'a [u8],
    /// How often a number is one of the bad values: never, 1 in 64, 1 in 16, 1 in 4 (the document's first choice,
    /// so that clean documents with one bad value are as reachable as wild ones).
    wild: usize,
}

impl<'a> Choices<'a> {
    fn new(data: &'a [u8]) -> Self {
        let mut c = Choices { data, wild: 0 };
        c.wild = c.below(4);
        c
    }
}

impl Choices<'_> {
    fn byte(&mut self) -> u8 {
        match self.data.split_first() {
            Some((b, rest)) => {
                self.data = rest;
                *b
            }
            None => 0,
        }
    }

    /// A choice among `n` (0 when `n` is 0 or the input is spent).
    fn below(&mut self, n: usize) -> usize {
        if n <= 1 {
            return 0;
        }
        let v = if n <= 256 { self.byte() as usize } else { (self.byte() as usize) << 8 | self.byte() as usize };
        v % n
    }

    /// True about once in `n`.
    fn one_in(&mut self, n: usize) -> bool {
        self.below(n) == n - 1
    }

    /// A number as a file would hold it: mostly ordinary — of magnitude about |typical|, positive when `typical` > 0
    /// (a mass), of either sign when `typical` < 0 —, sometimes ([`Self::wild`]) a value that breaks arithmetic or
    /// readers.
    fn number(&mut self, typical: f64) -> String {
        let bad = match self.wild {
            0 => false,
            1 => self.one_in(64),
            2 => self.one_in(16),
            _ => self.one_in(4),
        };
        if !bad {
            // typical × [−2, 2), or × (0, 2] for a positive typical value's magnitude (masses, moments of
            // inertia): `typical` < 0 asks for a signed number.
            let v = i16::from_le_bytes([self.byte(), self.byte()]) as f64 / 16384.0;
            return if typical > 0.0 {
                format!("{}", typical * (v.abs() + 1.0 / 16384.0))
            } else {
                format!("{}", -typical * v)
            };
        }
        match self.below(12) {
            0 => "nan".into(),
            1 => "inf".into(),
            2 => "-inf".into(),
            3 => "1e999".into(),
            4 => "-0".into(),
            5 => "1e-320".into(),
            6 => format!("{}", -typical.abs()),
            7 => "0".into(),
            8 => "".into(),
            9 => "1,5".into(),
            10 => "1e308".into(),
            _ => format!("{}", typical.abs() * 1e6),
        }
    }
}

const LINK_NAMES: [&str; 10] = ["base", "pelvis", "torso", "head", "l_arm", "r_arm", "l_leg", "r_leg", "foot", "tool"];
const JOINT_TYPES: [&str; 8] = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "ball", ""];

/// An `<origin>` element: a position of about `reach` m and an orientation of about 1 rad per angle, signed.
fn origin(c: &mut Choices, reach: f64) -> String {
    let (x, y, z) = (c.number(-reach), c.number(-reach), c.number(-reach));
    let (r, p, w) = (c.number(-1.0), c.number(-1.0), c.number(-1.0));
    format!("<origin xyz=\"{x} {y} {z}\" rpy=\"{r} {p} {w}\"/>")
}

/// A URDF document from `data` (module docs).
pub fn urdf_document(data: &[u8]) -> String {
    let mut c = Choices::new(data);
    let n_links = 1 + c.below(LINK_NAMES.len());
    let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"fuzz\">\n");
    for &name in &LINK_NAMES[..n_links] {
        // A link named twice now and then.
        let name = if c.one_in(16) { LINK_NAMES[0] } else { name };
        let _ = writeln!(s, "  <link name=\"{name}\">");
        if !c.one_in(6) {
            let _ = writeln!(s, "    <inertial>");
            if !c.one_in(8) {
                let _ = writeln!(s, "      {}", origin(&mut c, 0.1));
            }
            if !c.one_in(10) {
                let _ = writeln!(s, "      <mass value=\"{}\"/>", c.number(5.0));
            }
            if !c.one_in(10) {
                // Principal moments from three numbers (a sum of two smaller than the third breaks the triangle
                // inequality) and products from three more.
                let d: Vec<String> = (0..3).map(|_| c.number(0.05)).collect();
                let o: Vec<String> = (0..3).map(|_| if c.one_in(2) { "0".into() } else { c.number(-0.01) }).collect();
                let _ = writeln!(
                    s,
                    "      <inertia ixx=\"{}\" iyy=\"{}\" izz=\"{}\" ixy=\"{}\" ixz=\"{}\" iyz=\"{}\"/>",
                    d[0], d[1], d[2], o[0], o[1], o[2]
                );
            }
            let _ = writeln!(s, "    </inertial>");
        }
        let _ = writeln!(s, "  </link>");
    }
    // Joints: mostly a tree (each link below an earlier one), sometimes a cycle, a self-loop, a missing parent, a
    // child with two parents.
    for k in 1..n_links {
        let parent = match c.below(12) {
            0 => "nowhere".to_string(),
            1 => LINK_NAMES[k].to_string(),
            2 => LINK_NAMES[c.below(n_links)].to_string(),
            _ => LINK_NAMES[c.below(k)].to_string(),
        };
        let child = if c.one_in(16) { LINK_NAMES[c.below(n_links)] } else { LINK_NAMES[k] };
        let kind = JOINT_TYPES[if c.one_in(4) { c.below(JOINT_TYPES.len()) } else { c.below(4) }];
        let _ = writeln!(s, "  <joint name=\"j{k}\" type=\"{kind}\">");
        let _ = writeln!(s, "    <parent link=\"{parent}\"/>\n    <child link=\"{child}\"/>");
        if !c.one_in(6) {
            let _ = writeln!(s, "    {}", origin(&mut c, 0.3));
        }
        if !c.one_in(5) {
            let axis = match c.below(6) {
                0 => format!("{} {} {}", c.number(-1.0), c.number(-1.0), c.number(-1.0)),
                1 => "0 0 0".into(),
                2 => "1 0".into(),
                3 => "1 0 0".into(),
                4 => "0 1 0".into(),
                _ => "0 0 1".into(),
            };
            let _ = writeln!(s, "    <axis xyz=\"{axis}\"/>");
        }
        if c.one_in(2) {
            let _ = writeln!(
                s,
                "    <limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>",
                c.number(-1.5),
                c.number(-1.5),
                c.number(100.0),
                c.number(5.0)
            );
        }
        if c.one_in(8) {
            let _ = writeln!(s, "    <mimic joint=\"j{}\" multiplier=\"{}\"/>", c.below(n_links), c.number(-1.0));
        }
        let _ = writeln!(s, "  </joint>");
    }
    if c.one_in(8) {
        // An unclosed or stray element.
        s.push_str(if c.one_in(2) { "  <link name=\"x\">\n" } else { "  </joint>\n" });
    }
    s.push_str("</robot>\n");
    s
}

/// The header of a CSV file: the expected columns, now and then one dropped, doubled, renamed or moved, and an
/// unknown one added.
fn header(c: &mut Choices, expected: &[String]) -> Vec<String> {
    let mut cols: Vec<String> = expected.to_vec();
    let changes = if c.one_in(3) { 1 + c.below(3) } else { 0 };
    for _ in 0..changes {
        if cols.is_empty() {
            break;
        }
        let i = c.below(cols.len());
        match c.below(5) {
            0 => {
                cols.remove(i);
            }
            1 => {
                let d = cols[i].clone();
                cols.insert(c.below(cols.len() + 1), d);
            }
            2 => cols[i] = format!("{} ", cols[i]),
            3 => {
                let d = cols.remove(i);
                cols.insert(c.below(cols.len() + 1), d);
            }
            _ => cols.insert(i, "unknown_column".into()),
        }
    }
    cols
}

/// Data rows under `header`: `time` mostly rising at a steady rate — sometimes repeated, going back, jumping, or
/// NaN — and the other cells `number`s of their scale; rows sometimes short or long.
/// `exact` gives a column's value that most rows should hold exactly (a unit quaternion's), if any.
fn rows(
    c: &mut Choices,
    header: &[String],
    scale: impl Fn(&str) -> f64,
    exact: impl Fn(&str) -> Option<&'static str>,
    s: &mut String,
) {
    let n = c.below(64);
    let dt = [0.01, 0.005, 0.001, 0.01, 0.005, 0.001, 1e-9, 0.0][c.below(8)];
    let mut t = 0.0;
    for _ in 0..n {
        // The rare cases at the top of the range: a spent input (all zeros) continues a clean file.
        match c.below(256) {
            255 => {}
            254 => t -= dt,
            253 => t += 1000.0 * dt,
            _ => t += dt,
        }
        let mut cells: Vec<String> = header
            .iter()
            .map(|h| {
                if h == "time" && !c.one_in(256) {
                    format!("{t}")
                } else if let Some(v) = exact(h)
                    && !(c.wild > 0 && c.one_in(16))
                {
                    v.to_string()
                } else {
                    c.number(-scale(h))
                }
            })
            .collect();
        match c.below(256) {
            255 => {
                cells.pop();
            }
            254 => cells.push("1".into()),
            _ => {}
        }
        s.push_str(&cells.join(","));
        s.push('\n');
    }
}

/// A CSV document from `data`: a trajectory of builtin:human or a wrench (module docs). The first choice picks.
pub fn csv_document(data: &[u8]) -> (bool, String) {
    let mut c = Choices::new(data);
    let trajectory = c.below(2) == 0;
    let expected: Vec<String> = if trajectory {
        let cols = trajectory_columns(model()).expect("builtin:human has trajectory columns");
        let mut e = vec!["time".to_string()];
        e.extend(cols.positions);
        // Derivative columns are optional: all, none, or the velocities only.
        match c.below(3) {
            0 => {
                e.extend(cols.velocities);
                e.extend(cols.accelerations);
            }
            1 => e.extend(cols.velocities),
            _ => {}
        }
        e
    } else {
        WRENCH_COLUMNS.iter().map(|s| s.to_string()).collect()
    };
    let header = header(&mut c, &expected);
    let mut s = header.join(",");
    s.push('\n');
    let scale = |h: &str| -> f64 {
        match h {
            "base_qw" => 1.0,
            "fz" => 700.0,
            h if h.starts_with('f') => 50.0,
            h if h.starts_with('m') => 20.0,
            h if h.starts_with("base_p") => 1.0,
            _ => 0.5,
        }
    };
    let exact = |h: &str| match h {
        "base_qw" => Some("1"),
        "base_qx" | "base_qy" | "base_qz" => Some("0"),
        _ => None,
    };
    rows(&mut c, &header, scale, exact, &mut s);
    (trajectory, s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::csv::{TrajectoryReadOptions, WrenchReadOptions, parse_trajectory, parse_wrench};
    use crate::model::{UrdfOptions, from_urdf_str};

    fn inputs(n: usize, len: usize) -> Vec<Vec<u8>> {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        (0..n)
            .map(|_| {
                (0..len)
                    .map(|_| {
                        x ^= x << 13;
                        x ^= x >> 7;
                        x ^= x << 17;
                        x as u8
                    })
                    .collect()
            })
            .collect()
    }

    /// The point of the generators: random bytes get past the first line. A share of the documents loads, and the
    /// rest is refused for a reason inside the document (a value, a time, a link), not its shape.
    #[test]
    fn random_bytes_make_documents_the_readers_accept_and_refuse_for_their_values() {
        let mut loaded = 0;
        let mut refusals = std::collections::BTreeSet::new();
        for data in inputs(400, 200) {
            match from_urdf_str(&urdf_document(&data), "fuzz.urdf", &UrdfOptions::default()) {
                Ok(_) => loaded += 1,
                Err(e) => {
                    refusals.insert(e.to_string().chars().take(40).collect::<String>());
                }
            }
        }
        assert!(loaded >= 20, "{loaded} of 400 URDF documents loaded: {refusals:#?}");
        assert!(refusals.len() >= 10, "URDF refusals of only {} kinds: {refusals:?}", refusals.len());
        let (mut trajectories, mut wrenches) = (0, 0);
        for data in inputs(400, 4000) {
            let (trajectory, doc) = csv_document(&data);
            let ok = if trajectory {
                parse_trajectory(&doc, "fuzz.csv", model(), &TrajectoryReadOptions::default()).map(|_| ())
            } else {
                parse_wrench(&doc, "fuzz.csv", &WrenchReadOptions::default()).map(|_| ())
            };
            if let Err(e) = &ok {
                refusals.insert(e.to_string().chars().take(60).collect::<String>());
            }
            let ok = ok.is_ok();
            match (trajectory, ok) {
                (true, true) => trajectories += 1,
                (false, true) => wrenches += 1,
                _ => {}
            }
        }
        assert!(
            trajectories >= 5 && wrenches >= 5,
            "parsed: {trajectories} trajectories, {wrenches} wrenches of 400: {refusals:#?}"
        );
    }
}
