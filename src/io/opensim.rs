//! OpenSim's storage files (`.mot`, `.sto`): the table format, and ground-reaction files read as dynid's
//! ground-on-body wrench (and written back).
//!
//! ## The table
//! A header of lines up to a line `endheader`; then one line of column labels, the first being `time`; then one
//! row of numbers per sample. Header lines are `key=value` (`version`, `nRows`, `nColumns`, `inDegrees`,
//! `DataType`, `OpenSimVersion`, …) or, in the older version-1 files that OpenSim's GUI and its examples still
//! write, a first line holding the table's name. Columns are separated by tabs (the format's rule) or, in files
//! written by other tools, by runs of spaces: a labels line containing a tab makes the file tab-separated (labels
//! may then hold spaces), otherwise whitespace separates. `nRows` and `nColumns`, when present, must match the
//! data. Every value must be a finite number; times must increase strictly. Errors name the file, the line and
//! the column ([`crate::Error::Csv`]).
//!
//! ## Ground reactions
//! OpenSim's external-loads files hold, per force plate, the force the ground applies to the body
//! (`<prefix>ground_force_vx, _vy, _vz`, N), its point of application (`<prefix>ground_force_px, _py, _pz`, m) and
//! the free torque about that point (`<prefix>ground_torque_x, _y, _z`, N·m), all in the ground frame; the prefix
//! names the plate or the foot (`""`, `1_`, `2_`, `l_`, `r_`, `calcn_l_`, …). dynid's wrench is the total
//! ground-on-body wrench with moments about the lab origin ([`crate::io::csv::WrenchSeries`]): for each plate
//! `f` and `p × f + τ`, summed over plates. OpenSim's ground is **Y-up** and dynid's world **Z-up**: vectors are
//! turned by +90° about X, `(x, y, z) → (x, −z, y)` ([`UpAxis::Y`], the default), unless the file is already
//! Z-up ([`UpAxis::Z`]). Writing ([`grf_mot_text`]) puts the total wrench on one plate `ground_force_*` applied at
//! the origin, its moment as the free torque — the same wrench, read back exactly.

use super::csv::WrenchSeries;
use crate::{Error, Result};
use nalgebra::Vector3;
use std::path::Path;

/// The up axis of a file's ground frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum UpAxis {
    /// OpenSim's convention: turned by +90° about X into dynid's Z-up world.
    #[default]
    Y,
    /// Already Z-up: read as it is.
    Z,
}

impl UpAxis {
    /// A vector of the file's ground frame in dynid's world.
    pub fn to_world(self, v: Vector3<f64>) -> Vector3<f64> {
        match self {
            UpAxis::Y => Vector3::new(v.x, -v.z, v.y),
            UpAxis::Z => v,
        }
    }

    /// A vector of dynid's world in the file's ground frame (the inverse of [`Self::to_world`]).
    pub fn from_world(self, v: Vector3<f64>) -> Vector3<f64> {
        match self {
            UpAxis::Y => Vector3::new(v.x, v.z, -v.y),
            UpAxis::Z => v,
        }
    }
}

/// A parsed storage table.
#[derive(Clone, Debug, PartialEq)]
pub struct StorageTable {
    /// The name line of a version-1 header, if any.
    pub name: Option<String>,
    /// The header's `key=value` lines, in order.
    pub header: Vec<(String, String)>,
    /// Column labels, `time` first.
    pub labels: Vec<String>,
    /// Per column (labels order), its values.
    pub columns: Vec<Vec<f64>>,
    /// The file line of each row (1-based), for messages.
    pub lines: Vec<usize>,
}

impl StorageTable {
    /// A header value by key (case-sensitive, as OpenSim writes them).
    pub fn header_value(&self, key: &str) -> Option<&str> {
        self.header.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    /// `inDegrees` (`yes`/`no`); `None` when the header does not say.
    pub fn in_degrees(&self) -> Option<bool> {
        self.header_value("inDegrees").map(|v| v.eq_ignore_ascii_case("yes"))
    }

    /// The column called `label`.
    pub fn column(&self, label: &str) -> Option<&[f64]> {
        self.labels.iter().position(|l| l == label).map(|i| self.columns[i].as_slice())
    }

    pub fn time(&self) -> &[f64] {
        &self.columns[0]
    }
}

fn csv_error(file: &str, line: usize, column: &str, message: impl Into<String>) -> Error {
    Error::Csv { file: file.to_string(), line: line as u64, column: column.to_string(), message: message.into() }
}

/// Parses a storage file's text (module docs); `file` names it in errors.
///
/// # Errors
/// No `endheader` line; no labels line or a first label other than `time`; a duplicated label; a row with
/// another number of values than labels; a value that is not a finite number; `nRows` / `nColumns` that do not
/// match; times that do not increase strictly; no rows.
pub fn parse_storage(text: &str, file: &str) -> Result<StorageTable> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
    let mut name = None;
    let mut header = Vec::new();
    let mut ended = false;
    for (n, line) in lines.by_ref() {
        let t = line.trim();
        if t.eq_ignore_ascii_case("endheader") {
            ended = true;
            break;
        }
        if t.is_empty() {
            continue;
        }
        match t.split_once('=') {
            Some((k, v)) => header.push((k.trim().to_string(), v.trim().to_string())),
            None if n == 1 => name = Some(t.to_string()),
            // Free text in a header (a description) is allowed and kept out of the key list.
            None => {}
        }
    }
    if !ended {
        return Err(csv_error(file, 0, "", "no `endheader` line: not an OpenSim storage file (.mot/.sto)"));
    }
    let (label_line, labels_text) = lines
        .by_ref()
        .find(|(_, l)| !l.trim().is_empty())
        .ok_or_else(|| csv_error(file, 0, "", "no column labels after `endheader`"))?;
    let tabbed = labels_text.contains('\t');
    let split = |l: &str| -> Vec<String> {
        if tabbed {
            l.split('\t').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect()
        } else {
            l.split_whitespace().map(str::to_string).collect()
        }
    };
    let labels = split(labels_text);
    if labels.first().map(String::as_str) != Some("time") {
        return Err(csv_error(
            file,
            label_line,
            labels.first().map_or("", String::as_str),
            "the first column must be `time`",
        ));
    }
    for (i, l) in labels.iter().enumerate() {
        if labels[..i].contains(l) {
            return Err(csv_error(file, label_line, l, "this column label appears twice"));
        }
    }
    let mut columns = vec![Vec::new(); labels.len()];
    let mut rows = Vec::new();
    for (n, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let fields = split(line);
        if fields.len() != labels.len() {
            return Err(csv_error(
                file,
                n,
                "",
                format!("{} values, the labels line has {} columns", fields.len(), labels.len()),
            ));
        }
        for (c, f) in fields.iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| csv_error(file, n, &labels[c], format!("`{f}` is not a number")))?;
            if !v.is_finite() {
                return Err(csv_error(file, n, &labels[c], format!("{v} is not a finite number")));
            }
            columns[c].push(v);
        }
        rows.push(n);
    }
    if rows.is_empty() {
        return Err(csv_error(file, label_line, "", "no data rows after the labels"));
    }
    let table = StorageTable { name, header, labels, columns, lines: rows };
    for (key, found) in [("nRows", table.lines.len()), ("nColumns", table.labels.len())] {
        if let Some(v) = table.header_value(key) {
            let declared: usize =
                v.parse().map_err(|_| csv_error(file, 0, key, format!("header `{key}={v}` is not a count")))?;
            if declared != found {
                return Err(csv_error(file, 0, key, format!("the header declares {declared}, the data have {found}")));
            }
        }
    }
    let time = table.time();
    if let Some(k) = time.windows(2).position(|w| !(w[1] > w[0])) {
        return Err(csv_error(
            file,
            table.lines[k + 1],
            "time",
            format!("{} does not increase after {}", time[k + 1], time[k]),
        ));
    }
    Ok(table)
}

/// Reads a storage file (module docs).
///
/// # Errors
/// Unreadable; those of [`parse_storage`].
pub fn read_storage(path: &Path) -> Result<StorageTable> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_storage(&text, &path.display().to_string())
}

/// Whether `path` names an OpenSim storage file by its extension (`.mot`, `.sto`).
pub fn is_storage_path(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("mot") || e.eq_ignore_ascii_case("sto"))
}

/// One plate's nine columns in OpenSim's ground-reaction files, after the plate's prefix.
pub const GRF_COLUMNS: [&str; 9] = [
    "ground_force_vx",
    "ground_force_vy",
    "ground_force_vz",
    "ground_force_px",
    "ground_force_py",
    "ground_force_pz",
    "ground_torque_x",
    "ground_torque_y",
    "ground_torque_z",
];

/// The plates of a ground-reaction table: each prefix whose `ground_force_vx` column exists, in column order.
pub fn grf_prefixes(table: &StorageTable) -> Vec<String> {
    table.labels.iter().filter_map(|l| l.strip_suffix("ground_force_vx").map(str::to_string)).collect()
}

/// One applied force's columns: force (N), point of application (m) and torque (N·m), each `x, y, z`, all in
/// ground axes.
#[derive(Clone, Debug, PartialEq)]
pub struct PlateColumns {
    /// What names the plate in messages (the ExternalForce's name, or the column stem).
    pub name: String,
    pub force: [String; 3],
    pub point: [String; 3],
    pub torque: [String; 3],
}

/// The plates of a ground-reaction table under every naming found in the wild: a force column
/// `<pre>ground_force_<id>vx` (`<pre>` and `<id>` empty or ending in `_`: `ground_force_vx`, `1_ground_force_vx`,
/// `r_ground_force_vx`, `calcn_r_ground_force_vx`, `ground_force_r_vx`, `ground_force_1_vx`, …) with
/// `<pre>ground_force_<id>p{x,y,z}` for the point and, for the torque, the first of
/// `<pre>ground_torque_<id>{x,y,z}`, `<pre>ground_force_<id>m{x,y,z}` and `<pre>ground_moment_<id>{x,y,z}` present.
///
/// # Errors
/// No force column; a plate without its point or torque columns (named).
pub fn grf_plates(table: &StorageTable, file: &str) -> Result<Vec<PlateColumns>> {
    let has = |l: &str| table.labels.iter().any(|x| x == l);
    let mut plates = Vec::new();
    for label in &table.labels {
        let Some(stem) = label.strip_suffix("vx") else { continue };
        let Some(at) = stem.find("ground_force_") else { continue };
        let (pre, id) = (&stem[..at], &stem[at + "ground_force_".len()..]);
        if !(pre.is_empty() || pre.ends_with('_')) || !(id.is_empty() || id.ends_with('_')) {
            continue;
        }
        let xyz = |f: &dyn Fn(&str) -> String| -> [String; 3] { ["x", "y", "z"].map(f) };
        let force = xyz(&|c| format!("{pre}ground_force_{id}v{c}"));
        let point = xyz(&|c| format!("{pre}ground_force_{id}p{c}"));
        let torque_options = [
            xyz(&|c| format!("{pre}ground_torque_{id}{c}")),
            xyz(&|c| format!("{pre}ground_force_{id}m{c}")),
            xyz(&|c| format!("{pre}ground_moment_{id}{c}")),
        ];
        let name = format!("{pre}ground_force_{id}");
        let missing = |cols: &[String; 3]| cols.iter().find(|c| !has(c)).cloned();
        if let Some(m) = missing(&force).or_else(|| missing(&point)) {
            return Err(csv_error(
                file,
                0,
                &m,
                format!("missing: plate `{name}` needs {name}v{{x,y,z}} and {name}p{{x,y,z}}"),
            ));
        }
        let Some(torque) = torque_options.iter().find(|t| missing(t).is_none()).cloned() else {
            return Err(csv_error(
                file,
                0,
                &torque_options[0][0],
                format!(
                    "missing: plate `{name}` needs its torque, {}{{x,y,z}}, {}{{x,y,z}} or {}{{x,y,z}}",
                    &torque_options[0][0][..torque_options[0][0].len() - 1],
                    &torque_options[1][0][..torque_options[1][0].len() - 1],
                    &torque_options[2][0][..torque_options[2][0].len() - 1]
                ),
            ));
        };
        plates.push(PlateColumns { name, force, point, torque });
    }
    if plates.is_empty() {
        return Err(csv_error(
            file,
            0,
            "",
            "no ground-reaction columns (`ground_force_vx`, or with a plate prefix or infix such as \
             `1_ground_force_vx`, `ground_force_r_vx`)",
        ));
    }
    Ok(plates)
}

/// An OpenSim `ExternalLoads` file: its data file (relative paths resolved against the XML's folder) and the
/// columns of each `ExternalForce`.
#[derive(Clone, Debug, PartialEq)]
pub struct ExternalLoads {
    pub datafile: Option<std::path::PathBuf>,
    pub forces: Vec<PlateColumns>,
    /// The body each force is applied to (its `applied_to_body`), in `forces` order.
    pub bodies: Vec<String>,
}

/// Reads an `ExternalLoads` XML. Each `ExternalForce` must give its force and point in `ground` (dynid sums
/// the loads into one wrench about the world origin, which needs no body's motion only then) and name its force,
/// point and torque identifiers (a column prefix followed by `x`, `y`, `z`); a missing torque identifier is zero.
///
/// # Errors
/// Unreadable; not XML or not an `ExternalLoads` document; a force or point expressed in a body; a missing force
/// or point identifier — each naming the line and the `ExternalForce`.
pub fn read_external_loads(path: &Path) -> Result<ExternalLoads> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut loads = parse_external_loads(&text, &path.display().to_string())?;
    if let Some(d) = &loads.datafile
        && d.is_relative()
    {
        loads.datafile = Some(path.parent().unwrap_or(Path::new(".")).join(d));
    }
    Ok(loads)
}

/// [`read_external_loads`] of text already read; `file` names it in errors (the data file stays as written).
pub fn parse_external_loads(text: &str, file: &str) -> Result<ExternalLoads> {
    let doc = roxmltree::Document::parse(text).map_err(|e| Error::Osim {
        source_name: file.to_string(),
        line: e.pos().row,
        element: "XML".into(),
        message: e.to_string(),
    })?;
    let err = |node: roxmltree::Node, message: String| Error::Osim {
        source_name: file.to_string(),
        line: doc.text_pos_at(node.range().start).row,
        element: match node.attribute("name") {
            Some(n) => format!("<{} name=\"{n}\">", node.tag_name().name()),
            None => format!("<{}>", node.tag_name().name()),
        },
        message,
    };
    let root = doc.root_element();
    let loads = if root.has_tag_name("ExternalLoads") {
        root
    } else {
        root.children()
            .find(|n| n.has_tag_name("ExternalLoads"))
            .ok_or_else(|| err(root, "no <ExternalLoads> element (is this an OpenSim ExternalLoads file?)".into()))?
    };
    let child_text = |n: roxmltree::Node, tag: &str| -> Option<String> {
        n.children().find(|c| c.has_tag_name(tag)).map(|c| c.text().unwrap_or("").trim().to_string())
    };
    let datafile = child_text(loads, "datafile").filter(|d| !d.is_empty()).map(std::path::PathBuf::from);
    let objects = loads.children().find(|n| n.has_tag_name("objects"));
    let mut forces = Vec::new();
    let mut bodies = Vec::new();
    for f in objects.iter().flat_map(|o| o.children()).filter(|n| n.is_element()) {
        if !f.has_tag_name("ExternalForce") {
            return Err(err(f, "an ExternalLoads file holds <ExternalForce> elements only".into()));
        }
        let name = f.attribute("name").unwrap_or("").to_string();
        for (tag, what) in [("force_expressed_in_body", "force"), ("point_expressed_in_body", "point")] {
            let frame = child_text(f, tag).unwrap_or_else(|| "ground".into());
            if frame != "ground" {
                return Err(err(
                    f,
                    format!(
                        "<{tag}> is {frame:?}: dynid reads a {what} expressed in ground only (export the loads in \
                         ground, as force plates give them)"
                    ),
                ));
            }
        }
        let id = |tag: &str, required: bool| -> Result<Option<String>> {
            match child_text(f, tag).filter(|t| !t.is_empty()) {
                Some(t) => Ok(Some(t)),
                None if required => Err(err(
                    f,
                    format!(
                        "<{tag}> is missing or empty (a force without its point acts at a body's origin, which needs that body's motion: not supported)"
                    ),
                )),
                None => Ok(None),
            }
        };
        let force = id("force_identifier", true)?.expect("required");
        let point = id("point_identifier", true)?.expect("required");
        let torque = id("torque_identifier", false)?;
        let xyz = |p: &str| ["x", "y", "z"].map(|c| format!("{p}{c}"));
        forces.push(PlateColumns {
            name: if name.is_empty() { force.clone() } else { name },
            force: xyz(&force),
            point: xyz(&point),
            torque: torque.as_deref().map_or_else(|| [String::new(), String::new(), String::new()], xyz),
        });
        bodies.push(child_text(f, "applied_to_body").unwrap_or_default());
    }
    if forces.is_empty() {
        return Err(err(loads, "no <ExternalForce> in <objects>".into()));
    }
    Ok(ExternalLoads { datafile, forces, bodies })
}

/// The total ground-on-body wrench of a ground-reaction table from the given plates' columns (an empty torque
/// column name: zero torque), in dynid's world.
///
/// # Errors
/// A named column the table lacks.
pub fn grf_columns_to_wrench(
    table: &StorageTable,
    file: &str,
    up: UpAxis,
    plates: &[PlateColumns],
) -> Result<WrenchSeries> {
    let n = table.time().len();
    let zeros = vec![0.0; n];
    let mut values = vec![[0.0; 6]; n];
    for p in plates {
        let col = |label: &str| -> Result<&[f64]> {
            if label.is_empty() {
                return Ok(&zeros);
            }
            table.column(label).ok_or_else(|| csv_error(file, 0, label, format!("missing (needed for {})", p.name)))
        };
        let v = [col(&p.force[0])?, col(&p.force[1])?, col(&p.force[2])?];
        let q = [col(&p.point[0])?, col(&p.point[1])?, col(&p.point[2])?];
        let t = [col(&p.torque[0])?, col(&p.torque[1])?, col(&p.torque[2])?];
        for (i, out) in values.iter_mut().enumerate() {
            let f = up.to_world(Vector3::new(v[0][i], v[1][i], v[2][i]));
            let at = up.to_world(Vector3::new(q[0][i], q[1][i], q[2][i]));
            let tau = up.to_world(Vector3::new(t[0][i], t[1][i], t[2][i]));
            let m = at.cross(&f) + tau;
            for k in 0..3 {
                out[k] += f[k];
                out[3 + k] += m[k];
            }
        }
    }
    Ok(WrenchSeries { time: table.time().to_vec(), values })
}

/// The total ground-on-body wrench of a ground-reaction table (module docs), in dynid's world, its plates found by
/// [`grf_plates`].
///
/// # Errors
/// Those of [`grf_plates`].
pub fn grf_to_wrench(table: &StorageTable, file: &str, up: UpAxis) -> Result<WrenchSeries> {
    let plates = grf_plates(table, file)?;
    grf_columns_to_wrench(table, file, up, &plates)
}

/// Reads an OpenSim ground-reaction file as dynid's wrench (module docs).
///
/// # Errors
/// Those of [`read_storage`] and [`grf_to_wrench`].
pub fn read_grf(path: &Path, up: UpAxis) -> Result<WrenchSeries> {
    let table = read_storage(path)?;
    grf_to_wrench(&table, &path.display().to_string(), up)
}

/// A ground-reaction `.mot` (version 1 header, tab-separated) holding `wrench`: one plate (`ground_force_*`)
/// applied at the origin with the wrench's moment as its free torque, in the file's frame `up`.
pub fn grf_mot_text(wrench: &WrenchSeries, name: &str, up: UpAxis) -> String {
    use std::fmt::Write;
    let labels: Vec<&str> = std::iter::once("time").chain(GRF_COLUMNS).collect();
    let mut s = String::new();
    let _ = writeln!(s, "{name}");
    let _ = writeln!(s, "version=1");
    let _ = writeln!(s, "nRows={}", wrench.len());
    let _ = writeln!(s, "nColumns={}", labels.len());
    let _ = writeln!(s, "inDegrees=no");
    let _ = writeln!(s, "endheader");
    let _ = writeln!(s, "{}", labels.join("\t"));
    for (t, v) in wrench.time.iter().zip(&wrench.values) {
        let f = up.from_world(Vector3::new(v[0], v[1], v[2]));
        let m = up.from_world(Vector3::new(v[3], v[4], v[5]));
        // `{:?}` writes the shortest text that reads back to the same f64.
        let _ = write!(s, "{t:?}\t{:?}\t{:?}\t{:?}\t0.0\t0.0\t0.0\t{:?}\t{:?}\t{:?}", f.x, f.y, f.z, m.x, m.y, m.z);
        s.push('\n');
    }
    s
}

/// Writes [`grf_mot_text`] atomically.
///
/// # Errors
/// An empty or invalid wrench (non-finite values, times not increasing); the write's.
pub fn write_grf(path: &Path, wrench: &WrenchSeries, up: UpAxis) -> Result<()> {
    wrench.check().map_err(|e| Error::invalid(path.display().to_string(), e.to_string()))?;
    let name = path.file_stem().map_or("ground reactions".to_string(), |s| s.to_string_lossy().into_owned());
    crate::fsutil::write_atomic(path, grf_mot_text(wrench, &name, up).as_bytes())
}

// ---------------------------------------------------------------------------------------------------------------
// Coordinates (joint angles) as a trajectory
// ---------------------------------------------------------------------------------------------------------------

/// OpenSim's pelvis coordinates (the `ground_pelvis` joint of its gait models), in their order.
pub const PELVIS_COORDINATES: [&str; 6] =
    ["pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_tilt", "pelvis_list", "pelvis_rotation"];

/// One row of a coordinate map: the model's `joint` takes `scale · coordinate + offset` (after degrees are
/// converted to radians for a revolute joint; `offset` in rad or m), or the constant `offset` when `coordinate`
/// is `None`.
#[derive(Clone, Debug, PartialEq)]
pub struct CoordinateMapping {
    pub coordinate: Option<String>,
    pub joint: String,
    pub scale: f64,
    pub offset: f64,
}

/// Reads a coordinate map CSV: `coordinate, joint[, scale[, offset]]` (header row; an empty coordinate makes the
/// joint the constant offset; `#` starts a comment).
///
/// # Errors
/// Unreadable; no `coordinate` or `joint` column; an empty joint, a scale or offset that is not a finite number;
/// a joint mapped twice (each naming the line).
pub fn read_coordinate_map(path: &Path) -> Result<Vec<CoordinateMapping>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_coordinate_map(&text, &path.display().to_string())
}

/// [`read_coordinate_map`] of text already read; `file` names it in errors.
///
/// # Errors
/// As [`read_coordinate_map`], but for reading.
pub fn parse_coordinate_map(text: &str, file: &str) -> Result<Vec<CoordinateMapping>> {
    let file = file.to_string();
    let mut rdr = ::csv::ReaderBuilder::new()
        .trim(::csv::Trim::All)
        .comment(Some(b'#'))
        .flexible(true)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| csv_error(&file, 1, "", format!("not a CSV header: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    let at = |name: &str| header.iter().position(|h| h == name);
    let (Some(ci), Some(ji)) = (at("coordinate"), at("joint")) else {
        return Err(csv_error(
            &file,
            1,
            "",
            format!("expected the columns coordinate, joint[, scale, offset], found {header:?}"),
        ));
    };
    let (si, oi) = (at("scale"), at("offset"));
    let mut out: Vec<CoordinateMapping> = Vec::new();
    for rec in rdr.records() {
        let rec =
            rec.map_err(|e| csv_error(&file, e.position().map_or(0, |p| p.line() as usize), "", e.to_string()))?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        let field = |i: Option<usize>| i.and_then(|i| rec.get(i)).unwrap_or("");
        let joint = field(Some(ji)).to_string();
        if joint.is_empty() {
            return Err(csv_error(&file, line, "joint", "is empty"));
        }
        let number = |i: Option<usize>, name: &str, default: f64| -> Result<f64> {
            let s = field(i);
            if s.is_empty() {
                return Ok(default);
            }
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| csv_error(&file, line, name, format!("`{s}` is not a finite number")))
        };
        let coordinate = Some(field(Some(ci)).to_string()).filter(|c| !c.is_empty());
        let m = CoordinateMapping {
            coordinate,
            joint,
            scale: number(si, "scale", 1.0)?,
            offset: number(oi, "offset", 0.0)?,
        };
        if out.iter().any(|o| o.joint == m.joint) {
            return Err(csv_error(&file, line, "joint", format!("{} is mapped twice", m.joint)));
        }
        out.push(m);
    }
    Ok(out)
}

/// The pelvis's world-from-body rotation in dynid's axes from OpenSim's `pelvis_tilt`, `pelvis_list`,
/// `pelvis_rotation` (rad): OpenSim's `ground_pelvis` CustomJoint turns body-fixed about Z (tilt), then the new X
/// (list), then the new Y (rotation), `R = Rz(tilt) Rx(list) Ry(rotation)`, in OpenSim's Y-up axes for both the
/// ground and the pelvis; dynid's axes are `C R Cᵀ` with `C` the +90° turn about X ([`UpAxis::to_world`]).
pub fn pelvis_rotation(tilt: f64, list: f64, rotation: f64, up: UpAxis) -> nalgebra::UnitQuaternion<f64> {
    use nalgebra::{UnitQuaternion, Vector3};
    let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), tilt)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), list)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), rotation);
    match up {
        UpAxis::Y => {
            let c = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
            c * r * c.inverse()
        }
        UpAxis::Z => r,
    }
}

/// A coordinates table (`.mot` of joint angles) as a trajectory of `model`: each joint takes the coordinate of
/// its own name, or what `map` says; a free-flyer root takes [`PELVIS_COORDINATES`] (translations in m, the
/// rotation by [`pelvis_rotation`], positions turned by `up`); degrees (`inDegrees=yes`) become radians for the
/// revolute joints and the pelvis's rotations. Velocities and accelerations are differentiated as for a
/// trajectory CSV without them (`options`). Coordinates no joint uses are ignored.
///
/// # Errors
/// A header that does not say `inDegrees`; a joint (or the free-flyer's pelvis coordinates) with no column; a
/// map naming a joint the model lacks or a coordinate the file lacks; those of the trajectory parser.
pub fn coordinates_to_trajectory(
    table: &StorageTable,
    file: &str,
    model: &crate::model::Model,
    map: Option<&[CoordinateMapping]>,
    up: UpAxis,
    options: &super::csv::TrajectoryReadOptions,
) -> Result<super::csv::TrajectoryFile> {
    use crate::model::JointKind;
    use std::fmt::Write;
    let degrees = table.in_degrees().ok_or_else(|| {
        csv_error(file, 0, "inDegrees", "the header does not say whether angles are in degrees (inDegrees=yes|no)")
    })?;
    let to_rad = if degrees { std::f64::consts::PI / 180.0 } else { 1.0 };
    let column = |name: &str, what: &str| -> Result<&[f64]> {
        table.column(name).ok_or_else(|| csv_error(file, 0, name, format!("no such column (needed for {what})")))
    };
    if let Some(map) = map {
        for m in map {
            if model.joints().iter().all(|j| j.name != m.joint) {
                return Err(csv_error(
                    file,
                    0,
                    &m.joint,
                    format!("the coordinate map names a joint {} does not have", model.name()),
                ));
            }
            if let Some(c) = &m.coordinate {
                column(c, &format!("joint {}", m.joint))?;
            }
        }
    }
    let n = table.time().len();
    let names = super::csv::trajectory_columns(model)?.positions;
    let mut q = vec![vec![0.0; n]; names.len()];
    if model.joints().iter().any(|j| matches!(j.kind, JointKind::Function(_))) {
        // A model read from .osim: every column must be one of its coordinates.
        let known: std::collections::HashSet<&str> = model
            .joints()
            .iter()
            .filter_map(|j| match &j.kind {
                JointKind::Function(f) => Some(f.coordinates.iter().chain(&f.held).map(|c| c.name.as_str())),
                _ => None,
            })
            .flatten()
            .collect();
        if let Some(extra) = table.labels.iter().skip(1).find(|l| !known.contains(l.as_str())) {
            return Err(csv_error(
                file,
                0,
                extra,
                format!("no coordinate of model {} has this name (a coordinates file of another model?)", model.name()),
            ));
        }
    }
    for joint in model.joints() {
        match &joint.kind {
            JointKind::Fixed => {}
            JointKind::Function(f) => {
                for (k, c) in f.coordinates.iter().enumerate() {
                    let unit = match c.unit {
                        crate::model::CoordinateUnit::Rotational => to_rad,
                        crate::model::CoordinateUnit::Translational => 1.0,
                    };
                    let values = column(&c.name, &format!("coordinate {} of joint {}", c.name, joint.name))?;
                    for i in 0..n {
                        q[joint.q_index + k][i] = values[i] * unit;
                    }
                }
            }
            JointKind::FreeFlyer => {
                let c: Vec<&[f64]> = PELVIS_COORDINATES
                    .iter()
                    .map(|p| column(p, &format!("the floating base {}", joint.name)))
                    .collect::<Result<_>>()?;
                for k in 0..n {
                    let p = up.to_world(Vector3::new(c[0][k], c[1][k], c[2][k]));
                    let r = pelvis_rotation(c[3][k] * to_rad, c[4][k] * to_rad, c[5][k] * to_rad, up);
                    let qi = joint.q_index;
                    for i in 0..3 {
                        q[qi + i][k] = p[i];
                    }
                    let w = r.quaternion();
                    for (i, v) in [w.w, w.i, w.j, w.k].into_iter().enumerate() {
                        q[qi + 3 + i][k] = v;
                    }
                }
            }
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                let unit = if matches!(joint.kind, JointKind::Revolute { .. }) { to_rad } else { 1.0 };
                let mapping = map.and_then(|m| m.iter().find(|m| m.joint == joint.name));
                let (source, scale, offset) = match mapping {
                    Some(m) => (m.coordinate.as_deref(), m.scale, m.offset),
                    None => (Some(joint.name.as_str()), 1.0, 0.0),
                };
                let values: Option<&[f64]> = match source {
                    Some(c) => {
                        Some(column(c, &format!("joint {}; map other names with a coordinate map", joint.name))?)
                    }
                    None => None,
                };
                for k in 0..n {
                    q[joint.q_index][k] = values.map_or(0.0, |v| scale * v[k] * unit) + offset;
                }
            }
        }
    }
    let mut text = String::from("time");
    for name in &names {
        let _ = write!(text, ",{name}");
    }
    text.push('\n');
    for k in 0..n {
        let _ = write!(text, "{:?}", table.time()[k]);
        for col in &q {
            let _ = write!(text, ",{:?}", col[k]);
        }
        text.push('\n');
    }
    super::csv::parse_trajectory(&text, file, model, options)
}

/// Reads an OpenSim coordinates file as a trajectory of `model` ([`coordinates_to_trajectory`]).
///
/// # Errors
/// Those of [`read_storage`] and [`coordinates_to_trajectory`].
pub fn read_coordinates(
    path: &Path,
    model: &crate::model::Model,
    map: Option<&[CoordinateMapping]>,
    up: UpAxis,
    options: &super::csv::TrajectoryReadOptions,
) -> Result<super::csv::TrajectoryFile> {
    let table = read_storage(path)?;
    coordinates_to_trajectory(&table, &path.display().to_string(), model, map, up, options)
}

/// How a dynid body becomes a body of an OpenSim model in [`segments_table`]: the dynid bodies (their inertias
/// combined exactly when there are several) written as one row named `opensim`.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyMapping {
    pub opensim: String,
    /// The dynid bodies; the first is the one whose frame the row is expressed in.
    pub bodies: Vec<String>,
}

/// builtin:human's segments as the bodies of OpenSim's full-body gait models (Rajagopal et al. 2016, and
/// gait2392 / gait2354 for the legs and torso): `torso` holds dynid's torso and head (OpenSim's torso carries the
/// head and neck); `ulna_*` holds the whole forearm (OpenSim splits it into ulna and radius: give the radius
/// the mass it should carry and subtract it, or set it to a negligible value); `calcn_*` holds the whole foot
/// (OpenSim's talus, calcaneus and toes).
pub fn builtin_human_opensim_bodies() -> Vec<BodyMapping> {
    let m = |o: &str, b: &[&str]| BodyMapping { opensim: o.into(), bodies: b.iter().map(|s| s.to_string()).collect() };
    vec![
        m("pelvis", &["pelvis"]),
        m("torso", &["torso", "head"]),
        m("humerus_l", &["l_upper_arm"]),
        m("ulna_l", &["l_forearm"]),
        m("hand_l", &["l_hand"]),
        m("humerus_r", &["r_upper_arm"]),
        m("ulna_r", &["r_forearm"]),
        m("hand_r", &["r_hand"]),
        m("femur_l", &["l_thigh"]),
        m("tibia_l", &["l_shank"]),
        m("calcn_l", &["l_foot"]),
        m("femur_r", &["r_thigh"]),
        m("tibia_r", &["r_shank"]),
        m("calcn_r", &["r_foot"]),
    ]
}

/// The rotation from dynid's world axes (x forward, y left, z up) to OpenSim's (x forward, y up, z right):
/// `(x, y, z) → (x, z, −y)`, the inverse of [`UpAxis::Y`]'s reading turn.
pub fn dynid_to_opensim_axes() -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0)
}

/// The columns of [`segments_table`].
pub const SEGMENT_COLUMNS: [&str; 13] = [
    "opensim_body",
    "dynid_bodies",
    "mass",
    "mass_sd",
    "mass_center_x",
    "mass_center_y",
    "mass_center_z",
    "Ixx",
    "Iyy",
    "Izz",
    "Ixy",
    "Ixz",
    "Iyz",
];

/// A table of identified segments an OpenSim user applies to a model, one row per body of `mapping`: mass
/// (kg, with its standard deviation from `mass_sd` by dynid body name, combined in quadrature; NaN when not
/// given), mass centre (m) and inertia about the mass centre (kg·m², OpenSim's order `Ixx Iyy Izz Ixy Ixz Iyz`,
/// products as the tensor's off-diagonal entries, which is what `Body::set_inertia` takes).
///
/// Frames: each row is in the frame of its first dynid body at `model`'s neutral configuration, with axes turned
/// to OpenSim's convention by [`dynid_to_opensim_axes`]; for builtin:human that is the segment's proximal joint
/// centre, the axes of a subject standing upright (x forward, y up, z to the right), as OpenSim's gait models
/// place their limb bodies. OpenSim's pelvis origin is not dynid's (the mid-point of the hip centres): add the
/// hip centre's offset in the OpenSim model's pelvis frame to the pelvis row's mass centre. Bodies combined
/// (torso + head) are summed exactly: masses added, the combined mass centre, the parallel-axis theorem.
/// Comment lines (`#`) first say all this; the rest is CSV.
///
/// # Errors
/// A dynid body of `mapping` missing from `model` or without an inertia.
pub fn segments_table(
    model: &crate::model::Model,
    mapping: &[BodyMapping],
    mass_sd: &[(String, f64)],
) -> Result<String> {
    use crate::model::{Workspace, forward_kinematics};
    use nalgebra::Matrix3;
    use std::fmt::Write;
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, &model.neutral_configuration())?;
    let r = dynid_to_opensim_axes();
    let mut text = String::new();
    let _ = writeln!(text, "# dynid identified segments for OpenSim, model {}", model.name());
    let _ = writeln!(
        text,
        "# units: kg, m, kg*m^2; each row in the frame of the first of dynid_bodies at the neutral pose, axes x forward, y up, z right (OpenSim's)"
    );
    let _ = writeln!(
        text,
        "# inertia about the mass centre; pelvis: dynid's origin is the mid-point of the hip centres, add the hip offset of your model"
    );
    text.push_str(&SEGMENT_COLUMNS.join(","));
    text.push('\n');
    let skew = |v: &Vector3<f64>| Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0);
    for row in mapping {
        let Some(first) = row.bodies.first() else {
            return Err(Error::invalid(format!("OpenSim body {}", row.opensim), "maps no dynid body"));
        };
        let frame = ws.body_poses[model.body_id(first)?];
        // (mass, CoM in the row's frame, inertia about the body's own CoM in the row's axes) per dynid body.
        let mut parts = Vec::new();
        let mut variance = 0.0;
        let mut have_sd = true;
        for name in &row.bodies {
            let id = model.body_id(name)?;
            let Some(inertia) = model.bodies()[id].inertia else {
                return Err(Error::invalid(
                    format!("OpenSim body {}", row.opensim),
                    format!("dynid body {name} has no inertia"),
                ));
            };
            let rel = frame.inverse() * ws.body_poses[id];
            let rot = rel.rotation.to_rotation_matrix().into_inner();
            parts.push((
                inertia.mass,
                rel * nalgebra::Point3::from(inertia.com),
                rot * inertia.inertia_com * rot.transpose(),
            ));
            match mass_sd.iter().find(|(b, _)| b == name) {
                Some((_, sd)) => variance += sd * sd,
                None => have_sd = false,
            }
        }
        let mass: f64 = parts.iter().map(|p| p.0).sum();
        if !(mass > 0.0) {
            return Err(Error::invalid(format!("OpenSim body {}", row.opensim), format!("mass {mass} kg is not > 0")));
        }
        let com = parts.iter().fold(Vector3::zeros(), |acc, p| acc + p.0 * p.1.coords) / mass;
        let mut inertia = Matrix3::zeros();
        for (m, c, i) in &parts {
            let d = skew(&(c.coords - com));
            inertia += i - *m * d * d;
        }
        let com_o: Vector3<f64> = r * com;
        let i_o = r * inertia * r.transpose();
        let sd = if have_sd { variance.sqrt() } else { f64::NAN };
        let _ = writeln!(
            text,
            "{},{},{mass:?},{sd:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            row.opensim,
            row.bodies.join("+"),
            com_o.x,
            com_o.y,
            com_o.z,
            i_o[(0, 0)],
            i_o[(1, 1)],
            i_o[(2, 2)],
            i_o[(0, 1)],
            i_o[(0, 2)],
            i_o[(1, 2)]
        );
    }
    Ok(text)
}

/// The mapping [`segments_table`] uses for `model`: [`builtin_human_opensim_bodies`] when the model has
/// builtin:human's segments (a scaled builtin or its URDF export), else one row per body with an inertia, under
/// its own name.
pub fn opensim_bodies_for(model: &crate::model::Model) -> Vec<BodyMapping> {
    let has = |n: &str| model.bodies().iter().any(|b| b.name == n && b.inertia.is_some());
    if crate::model::human_segment_names().iter().all(|n| has(n)) {
        return builtin_human_opensim_bodies();
    }
    model
        .bodies()
        .iter()
        .filter(|b| b.inertia.is_some_and(|i| i.mass > 0.0))
        .map(|b| BodyMapping { opensim: b.name.clone(), bodies: vec![b.name.clone()] })
        .collect()
}

/// OpenSim's pelvis angles `(tilt, list, rotation)` (rad) of the pelvis's world-from-body rotation `r` in
/// dynid's axes: the inverse of [`pelvis_rotation`] (`R = Rz(tilt) Rx(list) Ry(rotation)` in OpenSim's axes),
/// with `list` in [−90°, 90°]; at `list = ±90°` (gimbal lock) tilt and rotation share one angle and `rotation` is
/// set to 0.
pub fn pelvis_angles(r: &nalgebra::UnitQuaternion<f64>, up: UpAxis) -> (f64, f64, f64) {
    use nalgebra::{UnitQuaternion, Vector3};
    let ro = match up {
        UpAxis::Y => {
            let c = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
            c.inverse() * r * c
        }
        UpAxis::Z => *r,
    };
    let m = ro.to_rotation_matrix().into_inner();
    let list = m[(2, 1)].clamp(-1.0, 1.0).asin();
    if m[(2, 1)].abs() > 1.0 - 1e-12 {
        // cos(list) = 0: Rz(tilt) Rx(±90°) Ry(rotation) depends on tilt ± rotation only.
        return (m[(1, 0)].atan2(m[(0, 0)]), list, 0.0);
    }
    (-m[(0, 1)].atan2(m[(1, 1)]), list, (-m[(2, 0)]).atan2(m[(2, 2)]))
}

/// A coordinates `.mot` (OpenSim's version-1 header, `inDegrees=yes`, tab-separated) of `trajectory` on `model`:
/// `time`, then for a free-flyer root [`PELVIS_COORDINATES`] (translations in m turned to the file's frame `up`,
/// angles by [`pelvis_angles`], unwrapped over time so that they do not jump by 360°), then every revolute
/// (degrees) and prismatic (m) joint under its own name. [`read_coordinates`] reads it back to the same
/// configurations.
///
/// # Errors
/// A trajectory of another model (sizes); a model with a free-flyer that is not the root's.
pub fn coordinates_mot_text(
    model: &crate::model::Model,
    trajectory: &crate::model::Trajectory,
    name: &str,
    up: UpAxis,
) -> Result<String> {
    use crate::model::JointKind;
    use std::fmt::Write;
    if trajectory.nq != model.nq() || trajectory.q.len() != trajectory.time.len() * model.nq() {
        return Err(Error::shape(
            format!("trajectory of {}", model.name()),
            format!("{} positions per sample", model.nq()),
            format!("{} values for {} samples", trajectory.q.len(), trajectory.time.len()),
        ));
    }
    let n = trajectory.time.len();
    let nq = model.nq();
    let deg = 180.0 / std::f64::consts::PI;
    let mut labels = vec!["time".to_string()];
    let mut columns: Vec<Vec<f64>> = Vec::new();
    for (b, joint) in model.joints().iter().enumerate() {
        match &joint.kind {
            JointKind::Fixed => {}
            JointKind::Function(f) => {
                for (k, c) in f.coordinates.iter().enumerate() {
                    let unit = match c.unit {
                        crate::model::CoordinateUnit::Rotational => deg,
                        crate::model::CoordinateUnit::Translational => 1.0,
                    };
                    labels.push(c.name.clone());
                    columns.push((0..n).map(|i| trajectory.q[i * nq + joint.q_index + k] * unit).collect());
                }
            }
            JointKind::FreeFlyer => {
                if !model.roots().any(|r| r == b) {
                    return Err(Error::Model {
                        model: model.name().to_string(),
                        message: format!(
                            "free-flyer {} is not the root's: OpenSim's pelvis coordinates cannot hold it",
                            joint.name
                        ),
                    });
                }
                let qi = joint.q_index;
                let mut c: Vec<Vec<f64>> = (0..6).map(|_| Vec::with_capacity(n)).collect();
                for k in 0..n {
                    let q = &trajectory.q[k * nq..(k + 1) * nq];
                    let p = up.from_world(Vector3::new(q[qi], q[qi + 1], q[qi + 2]));
                    let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                        q[qi + 3],
                        q[qi + 4],
                        q[qi + 5],
                        q[qi + 6],
                    ));
                    let (tilt, list, rot) = pelvis_angles(&r, up);
                    for (i, v) in [p.x, p.y, p.z, tilt * deg, list * deg, rot * deg].into_iter().enumerate() {
                        c[i].push(v);
                    }
                }
                for col in &mut c[3..] {
                    unwrap_degrees(col);
                }
                labels.extend(PELVIS_COORDINATES.iter().map(|s| s.to_string()));
                columns.extend(c);
            }
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                let unit = if matches!(joint.kind, JointKind::Revolute { .. }) { deg } else { 1.0 };
                labels.push(joint.name.clone());
                columns.push((0..n).map(|k| trajectory.q[k * nq + joint.q_index] * unit).collect());
            }
        }
    }
    let mut s = String::new();
    let _ = writeln!(s, "{name}");
    let _ = writeln!(s, "version=1");
    let _ = writeln!(s, "nRows={n}");
    let _ = writeln!(s, "nColumns={}", labels.len());
    let _ = writeln!(s, "inDegrees=yes");
    let _ = writeln!(s, "endheader");
    let _ = writeln!(s, "{}", labels.join("\t"));
    for k in 0..n {
        let _ = write!(s, "{:?}", trajectory.time[k]);
        for c in &columns {
            let _ = write!(s, "\t{:?}", c[k]);
        }
        s.push('\n');
    }
    Ok(s)
}

/// Removes 360° jumps between consecutive samples of an angle in degrees.
fn unwrap_degrees(x: &mut [f64]) {
    for k in 1..x.len() {
        let d = x[k] - x[k - 1];
        x[k] -= 360.0 * (d / 360.0).round();
    }
}

/// Writes [`coordinates_mot_text`] atomically.
///
/// # Errors
/// Those of [`coordinates_mot_text`]; the write's.
pub fn write_coordinates(
    path: &Path,
    model: &crate::model::Model,
    trajectory: &crate::model::Trajectory,
    up: UpAxis,
) -> Result<()> {
    let name = path.file_stem().map_or("coordinates".to_string(), |s| s.to_string_lossy().into_owned());
    crate::fsutil::write_atomic(path, coordinates_mot_text(model, trajectory, &name, up)?.as_bytes())
}
