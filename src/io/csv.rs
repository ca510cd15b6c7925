//! Trajectory and wrench CSV files: the exchange format between dynid and the tools around it (motion capture
//! or IMU inverse kinematics upstream, force-plate processing beside it, identification downstream).
//!
//! Both formats are plain CSV (comma-separated, optional RFC 4180 quoting, surrounding spaces ignored, an
//! optional UTF-8 byte-order mark, `\n`, `\r\n` or `\r` line ends, empty lines skipped) with **one header row of
//! column names** and then one row per sample. Columns are found by name, so their order does not matter. SI units.
//!
//! # Trajectory CSV
//!
//! | column | when | meaning |
//! |---|---|---|
//! | `time` | always | s, strictly increasing |
//! | `base_px, base_py, base_pz` | model has a free-flyer | base origin in the world, m |
//! | `base_qw, base_qx, base_qy, base_qz` | model has a free-flyer | world-from-base unit quaternion, w first |
//! | `<joint>` | each 1-DOF joint | the joint's name in the model; rad (revolute) or m (prismatic) |
//! | `base_dx, base_dy, base_dz` | optional | time derivative of the base position, world axes, m/s |
//! | `base_wx, base_wy, base_wz` | optional | angular velocity of the base, world axes, rad/s |
//! | `d_<joint>` | optional | joint velocity, rad/s or m/s |
//! | `base_ddx, base_ddy, base_ddz` | optional | second derivative of the base position, m/s² |
//! | `base_dwx, base_dwy, base_dwz` | optional | time derivative of the world-axes angular velocity, rad/s² |
//! | `dd_<joint>` | optional | joint acceleration, rad/s² or m/s² |
//!
//! The base columns are named `base_*` whatever the free-flyer joint is called in the model (the format allows
//! one free-flyer); fixed joints take no column. The entries land in [`Trajectory`]'s q / v / a in the model's
//! order (the base's at its free-flyer joint's `q_index` / `v_index`), so the conventions are those of
//! [`crate::model`]: v = (ṗ, ω) for the base, both in world axes, and a = (p̈, ω̇).
//!
//! **Velocities come as a complete set or not at all** (every joint's `d_<joint>` and, for a floating base, the
//! six `base_d*`/`base_w*`), and likewise accelerations; a partial set is an error naming the missing columns.
//! A set that is absent is computed by filtered numerical differentiation (see below) and
//! [`TrajectoryFile::velocities`] / [`TrajectoryFile::accelerations`] say which happened.
//!
//! Quaternions must have unit norm to within [`QUATERNION_NORM_TOLERANCE`] (1e-3: loose enough for quaternions
//! printed with four decimals, tight enough to catch a missing, mistyped or misplaced component); within that
//! they are divided by their norm **silently**. A quaternion whose norm is within 1e-12 of 1 is kept bit for
//! bit, so that `read(write(x)) == x` exactly.
//!
//! # Differentiation
//!
//! When velocities (or accelerations) are absent, each position signal is low-pass filtered with a zero-phase
//! Butterworth filter ([`crate::signal::butter`] + [`crate::signal::sosfiltfilt`], scipy's padding), order
//! [`DifferentiationOptions::order`] (default 4) at [`DifferentiationOptions::cutoff_hz`] (default 10 Hz), and
//! differentiated by central differences ([`crate::signal::gradient_uniform`], one-sided at the two end
//! samples); for a 1-DOF joint this is exactly [`crate::signal::lowpass_derivative`] at fs = 1 / mean step.
//! Accelerations come from the velocities (read or computed) the same way: filtered again, then differentiated.
//! The cutoff is 10 Hz because the content of human movement lies mostly below 6–10 Hz (walking, sit-to-stand,
//! reaching), whereas differentiation multiplies measurement noise by 2πf (and by (2πf)² for accelerations): a
//! filter above the movement band and below most of the noise is what makes q̇ and q̈ usable. Positions stay as
//! read; only the derivatives see the filter.
//!
//! The ends of a recording carry the filter's edge transient, which decays with the time constant of the
//! slowest pole, 1/(2π·fc·sin(π/2N)) = 42 ms at 10 Hz and order 4: for a 1.5 Hz sine sampled at 500 Hz the
//! velocity is off by 6 % at the first sample, by less than 1e-4 (relative) after 0.3 s, the acceleration by
//! less than 2e-4 after 0.5 s, and both by less than 1e-8 after 1 s. Record (or keep) half a second to a
//! second beyond the span whose derivatives matter.
//!
//! The base orientation is differentiated as a quaternion:
//! 1. the sequence is made sign-continuous (q and −q are the same rotation; a sample whose dot product with the
//!    previous one is negative is negated), since a sign flip would be a huge jump to the filter;
//! 2. its four components are filtered and each sample is renormalised;
//! 3. q̇ comes from central differences of the components and **ω (world axes) = 2·vec(q̇ ⊗ q̄)**.
//!
//! Why: with world-axes ω the rotation advances by left multiplication, q(t + dt) = exp(ω̂·dt/2) ⊗ q(t) with
//! ω̂ = (0, ω) (as in [`crate::model::integrate`]), so q̇ = ½ ω̂ ⊗ q; multiplying on the right by q̄ = q⁻¹ gives
//! q̇ ⊗ q̄ = ½ ω̂, whose scalar part q̇·q is zero for a unit quaternion. ω̇ is then the filtered derivative of ω.
//!
//! Differentiation needs a uniform sample rate: every step must equal the mean step (t_last − t_first)/(n − 1)
//! to within [`UNIFORM_RATE_TOLERANCE`] (1e-6 relative; write times with full precision, as
//! [`write_trajectory`] does, and subtract the start from times far from zero such as Unix timestamps, whose
//! rounding alone exceeds it), else an error names the first bad row; and a signal must be longer than the
//! filter's padding (16 samples for order 4), else an error names the sample count and the minimum.
//!
//! # Wrench CSV
//!
//! Columns `time, fx, fy, fz, mx, my, mz`: the total external wrench that the ground applies to the body, in
//! world axes, moments about the world origin; s, N, N·m. Read into a [`WrenchSeries`].
//!
//! # Errors
//!
//! Every problem in a file is an [`Error::Csv`] naming the file, the 1-based line (the header is line 1 in a
//! file without leading blank lines), the column and what was found: a value that is not a finite number, a
//! row with more or fewer fields than the header, an unknown column (unless `ignore_extra_columns` is set), a
//! missing column, a duplicated column, an empty file, a header without data rows, times that do not increase,
//! a non-unit quaternion, a non-uniform sample rate or too few samples to differentiate.
//!
//! # Writers
//!
//! [`write_trajectory`] writes every column, velocities and accelerations included, and [`write_wrench`] the
//! seven wrench columns, with Rust's shortest round-trip formatting of `f64` (`{:?}`, e.g. `0.1`, `1e-7`), so
//! reading a written file gives back the same numbers bit for bit. Files are written atomically
//! ([`crate::io::write_atomic`]).
//!
//! ```
//! use dynid::io::csv::{DerivativeSource, TrajectoryReadOptions, parse_trajectory};
//! use dynid::model::builtin;
//! use std::fmt::Write;
//!
//! // A planar 3R moving q1 = 0.3·sin(2π·0.5·t) at 200 Hz; the file gives positions only.
//! let model = builtin("planar3r").unwrap();
//! let mut text = String::from("time,q1,q2,q3\n");
//! let w = 2.0 * std::f64::consts::PI * 0.5;
//! for i in 0..=400 {
//!     let t = i as f64 / 200.0;
//!     writeln!(text, "{t},{},0.1,-0.2", 0.3 * (w * t).sin()).unwrap();
//! }
//! let file = parse_trajectory(&text, "inline", &model, &TrajectoryReadOptions::default()).unwrap();
//! assert_eq!(file.velocities, DerivativeSource::Differentiated);
//! let (q, v, a) = file.trajectory.sample(200); // t = 1 s, away from the filter's edge effects
//! assert_eq!(q, &[0.3 * (w * 1.0).sin(), 0.1, -0.2]);
//! assert!((v[0] - 0.3 * w * (w * 1.0).cos()).abs() < 1e-4);
//! assert!((a[0] + 0.3 * w * w * (w * 1.0).sin()).abs() < 1e-3);
//! ```

use crate::model::{JointKind, Model, Trajectory};
use crate::signal::{BandType, EdgeOrder, Padding, Sos, butter, gradient_uniform, sosfiltfilt};
use crate::{Error, Result};
use nalgebra::{DMatrix, Quaternion};
use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;
use std::path::Path;

/// Largest accepted |‖q‖ − 1| for a base quaternion read from a file; within it the quaternion is normalised.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// Quaternions closer than this to unit norm are kept unchanged (so that written files read back bit for bit).
const QUATERNION_KEEP_TOLERANCE: f64 = 1e-12;

/// Largest accepted relative deviation of a sample step from the mean step when differentiating.
pub const UNIFORM_RATE_TOLERANCE: f64 = 1e-6;

/// Largest accepted difference, in seconds, between the times of two files in [`check_same_times`]: 1 µs, far
/// below any sample period of motion capture, IMUs or force plates (≥ 100 µs at 10 kHz) and above the rounding
/// of times printed with 6 or more decimals.
pub const TIME_MATCH_TOLERANCE_S: f64 = 1e-6;

/// The base columns of the trajectory format, in q order then v order then a order.
const BASE_Q: [&str; 7] = ["base_px", "base_py", "base_pz", "base_qw", "base_qx", "base_qy", "base_qz"];
const BASE_V: [&str; 6] = ["base_dx", "base_dy", "base_dz", "base_wx", "base_wy", "base_wz"];
const BASE_A: [&str; 6] = ["base_ddx", "base_ddy", "base_ddz", "base_dwx", "base_dwy", "base_dwz"];

/// The wrench format's columns, in the order of [`WrenchSeries::values`] after `time`.
pub const WRENCH_COLUMNS: [&str; 7] = ["time", "fx", "fy", "fz", "mx", "my", "mz"];

/// How absent velocities and accelerations are computed from positions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DifferentiationOptions {
    /// Cutoff of the zero-phase Butterworth low-pass, Hz (default 10 Hz; it must be below the Nyquist frequency).
    pub cutoff_hz: f64,
    /// Order of the Butterworth design (default 4; zero-phase filtering doubles its effect).
    pub order: usize,
}

impl Default for DifferentiationOptions {
    fn default() -> Self {
        DifferentiationOptions { cutoff_hz: 10.0, order: 4 }
    }
}

/// The length unit of a file's lengths (positions, prismatic joints, moments' lever arms); dynid works in metres.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LengthUnit {
    #[default]
    Metre,
    Millimetre,
}

impl LengthUnit {
    /// Metres per file unit.
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::Metre => 1.0,
            LengthUnit::Millimetre => 1e-3,
        }
    }

    /// `m` or `mm`.
    ///
    /// # Errors
    /// Any other text.
    pub fn parse(s: &str) -> Result<Self> {
        match s.trim() {
            "m" => Ok(LengthUnit::Metre),
            "mm" => Ok(LengthUnit::Millimetre),
            other => Err(Error::invalid("length unit", format!("{other:?}: expected m or mm"))),
        }
    }
}

/// Options of [`read_trajectory`] and [`parse_trajectory`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrajectoryReadOptions {
    /// Skip columns that the format does not know instead of failing (default false). Skipped columns are not
    /// parsed, may hold text and may repeat.
    pub ignore_extra_columns: bool,
    /// How absent velocities and accelerations are computed.
    pub differentiation: DifferentiationOptions,
    /// The unit of the file's base positions and prismatic joints (and of their derivatives); angles are rad.
    pub length_unit: LengthUnit,
}

/// Where a trajectory's velocities or accelerations came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DerivativeSource {
    /// Read from the file's columns.
    Read,
    /// Computed by filtered numerical differentiation (see the module docs).
    Differentiated,
}

/// A trajectory read from a CSV file, and how its derivatives were obtained.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryFile {
    pub trajectory: Trajectory,
    pub velocities: DerivativeSource,
    pub accelerations: DerivativeSource,
}

/// The trajectory format's column names for a model (without `time`), in the order of q, v and a.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryColumns {
    /// nq names: `base_px … base_qz` at the free-flyer's q entries, joint names elsewhere.
    pub positions: Vec<String>,
    /// nv names: `base_dx … base_wz` and `d_<joint>`.
    pub velocities: Vec<String>,
    /// nv names: `base_ddx … base_dwz` and `dd_<joint>`.
    pub accelerations: Vec<String>,
}

/// The column names of `model`'s trajectory files.
///
/// Errors ([`Error::Model`]): more than one free-flyer joint, or joint names that make two columns share a name
/// (a joint named `time`, `base_px`, or `d_x` beside a joint `x`, …).
pub fn trajectory_columns(model: &Model) -> Result<TrajectoryColumns> {
    let model_err = |message: String| Error::Model { model: model.name().to_string(), message };
    let free: Vec<&str> =
        model.joints().iter().filter(|j| j.kind == JointKind::FreeFlyer).map(|j| j.name.as_str()).collect();
    if free.len() > 1 {
        return Err(model_err(format!(
            "the trajectory CSV format has columns for one free-flyer joint (base_*), the model has {}: {}",
            free.len(),
            free.join(", ")
        )));
    }
    let mut c = TrajectoryColumns {
        positions: Vec::with_capacity(model.nq()),
        velocities: Vec::with_capacity(model.nv()),
        accelerations: Vec::with_capacity(model.nv()),
    };
    for j in model.joints() {
        match &j.kind {
            JointKind::Function(f) => {
                for coordinate in &f.coordinates {
                    c.positions.push(coordinate.name.clone());
                    c.velocities.push(format!("d_{}", coordinate.name));
                    c.accelerations.push(format!("dd_{}", coordinate.name));
                }
            }
            JointKind::FreeFlyer => {
                c.positions.extend(BASE_Q.iter().map(|s| s.to_string()));
                c.velocities.extend(BASE_V.iter().map(|s| s.to_string()));
                c.accelerations.extend(BASE_A.iter().map(|s| s.to_string()));
            }
            JointKind::Fixed => {}
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                c.positions.push(j.name.clone());
                c.velocities.push(format!("d_{}", j.name));
                c.accelerations.push(format!("dd_{}", j.name));
            }
        }
    }
    debug_assert_eq!((c.positions.len(), c.velocities.len()), (model.nq(), model.nv()));
    let mut seen = HashSet::new();
    for name in std::iter::once("time")
        .chain(c.positions.iter().chain(&c.velocities).chain(&c.accelerations).map(String::as_str))
    {
        if !seen.insert(name) {
            return Err(model_err(format!(
                "its joint names give two trajectory CSV columns the name {name:?} (the format names joint \
                 columns <joint>, d_<joint>, dd_<joint> beside time and base_*): rename a joint"
            )));
        }
    }
    Ok(c)
}

// ---------------------------------------------------------------------------------------------------------------
// Reading: a header, then rows of numbers, columns matched by name.
// ---------------------------------------------------------------------------------------------------------------

fn csv_error(file: &str, line: u64, column: impl Into<String>, message: impl Into<String>) -> Error {
    Error::Csv { file: file.to_string(), line, column: column.into(), message: message.into() }
}

/// "a, b, c", with an empty name shown as `""`.
fn name_list<S: AsRef<str>>(names: &[S]) -> String {
    names.iter().map(|n| if n.as_ref().is_empty() { "\"\"" } else { n.as_ref() }).collect::<Vec<_>>().join(", ")
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// The columns of a file, matched against the names a format knows (`schema`).
struct Table {
    /// Values of each schema column, one per data row; empty for a column the file does not have.
    columns: Vec<Vec<f64>>,
    /// 1-based line of each data row.
    lines: Vec<u64>,
}

/// What a format says about a file's header.
trait HeaderRules {
    /// The message for unknown columns (the column names go into the error's `column`).
    fn unknown(&self, names: &[&str]) -> String;
    /// Checks which schema columns are present (missing or partial sets).
    fn check_present(&self, present: &[bool], file: &str, header_line: u64) -> Result<()>;
}

/// 1-based line numbers of records. The csv crate's own `Position::line` is off after `\r\n` line ends and
/// skipped empty lines, so lines are counted here from the records' byte offsets: a record's offset may point
/// at the line breaks before it, which are skipped first. Line breaks are `\n`, `\r\n` or a lone `\r`.
struct LineCounter<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: u64,
}

impl<'a> LineCounter<'a> {
    fn new(text: &'a str) -> Self {
        LineCounter { bytes: text.as_bytes(), pos: 0, line: 1 }
    }

    /// The line on which the record starting at (or after the line breaks at) `byte` begins; `byte` must not
    /// decrease from one call to the next.
    fn line_at(&mut self, byte: u64) -> u64 {
        let mut start = (byte as usize).min(self.bytes.len());
        while start < self.bytes.len() && matches!(self.bytes[start], b'\r' | b'\n') {
            start += 1;
        }
        let b = self.bytes;
        for i in self.pos..start.max(self.pos) {
            if b[i] == b'\n' || (b[i] == b'\r' && b.get(i + 1) != Some(&b'\n')) {
                self.line += 1;
            }
        }
        self.pos = start.max(self.pos);
        self.line
    }

    fn line_of(&mut self, record: &csv::StringRecord) -> u64 {
        record.position().map_or(0, |p| self.line_at(p.byte()))
    }
}

fn from_csv_error(file: &str, e: csv::Error) -> Error {
    let line = e.position().map_or(0, |p| p.line());
    csv_error(file, line, "", format!("not readable as CSV: {e}"))
}

fn read_table(
    text: &str,
    file: &str,
    schema: &[String],
    ignore_extra_columns: bool,
    rules: &dyn HeaderRules,
) -> Result<Table> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut reader =
        csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(text.as_bytes());
    let mut lines = LineCounter::new(text);
    let mut records = reader.records();
    let header = match records.next() {
        None => {
            return Err(csv_error(
                file,
                1,
                "",
                format!(
                    "the file is empty; expected a header row naming the columns ({}, …)",
                    name_list(&schema[..schema.len().min(4)])
                ),
            ));
        }
        Some(r) => r.map_err(|e| from_csv_error(file, e))?,
    };
    let header_line = lines.line_of(&header);
    let names: Vec<&str> = header.iter().collect();
    let index: HashMap<&str, usize> = schema.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
    let mut field_of: Vec<Option<usize>> = vec![None; schema.len()];
    let mut unknown = Vec::new();
    for (f, &name) in names.iter().enumerate() {
        match index.get(name) {
            Some(&c) => {
                if let Some(prev) = field_of[c] {
                    return Err(csv_error(
                        file,
                        header_line,
                        name,
                        format!("the column appears twice in the header (fields {} and {})", prev + 1, f + 1),
                    ));
                }
                field_of[c] = Some(f);
            }
            None => unknown.push(name),
        }
    }
    if !unknown.is_empty() && !ignore_extra_columns {
        return Err(csv_error(file, header_line, name_list(&unknown), rules.unknown(&unknown)));
    }
    let present: Vec<bool> = field_of.iter().map(Option::is_some).collect();
    rules.check_present(&present, file, header_line)?;

    let wanted: Vec<(usize, usize)> = field_of.iter().enumerate().filter_map(|(c, f)| f.map(|f| (f, c))).collect();
    let mut columns = vec![Vec::new(); schema.len()];
    let mut row_lines = Vec::new();
    for record in records {
        let record = record.map_err(|e| from_csv_error(file, e))?;
        let line = lines.line_of(&record);
        if record.len() != names.len() {
            return Err(csv_error(
                file,
                line,
                "",
                format!(
                    "the row has {} field{} but the header has {}",
                    record.len(),
                    plural(record.len()),
                    names.len()
                ),
            ));
        }
        for &(f, c) in &wanted {
            let text = &record[f];
            let value =
                text.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                    csv_error(file, line, schema[c].as_str(), format!("{text:?} is not a finite number"))
                })?;
            columns[c].push(value);
        }
        row_lines.push(line);
    }
    if row_lines.is_empty() {
        return Err(csv_error(file, header_line, "", "the file has a header row but no data rows"));
    }
    Ok(Table { columns, lines: row_lines })
}

/// Errors unless every time is greater than the one before.
fn check_increasing(time: &[f64], lines: &[u64], file: &str) -> Result<()> {
    if let Some(i) = time.windows(2).position(|w| !(w[1] > w[0])) {
        return Err(csv_error(
            file,
            lines[i + 1],
            "time",
            format!(
                "time {} s does not increase (the row before has {} s); times must increase strictly",
                time[i + 1],
                time[i]
            ),
        ));
    }
    Ok(())
}

/// Errors naming the missing members of a set of schema columns (`range`) unless all or none are present.
fn check_all_or_none(
    present: &[bool],
    schema: &[String],
    range: std::ops::Range<usize>,
    what: &str,
    model: &Model,
    file: &str,
    header_line: u64,
) -> Result<()> {
    let missing: Vec<&str> = range.clone().filter(|&i| !present[i]).map(|i| schema[i].as_str()).collect();
    if !missing.is_empty() && missing.len() < range.len() {
        return Err(csv_error(
            file,
            header_line,
            name_list(&missing),
            format!(
                "missing {what} column{}: {what} columns come as a complete set ({} for model {}) or not at all \
                 (then they are computed by differentiation); the file has {} of them",
                plural(missing.len()),
                range.len(),
                model.name(),
                range.len() - missing.len()
            ),
        ));
    }
    Ok(())
}

struct TrajectoryRules<'a> {
    model: &'a Model,
    schema: &'a [String],
    nq: usize,
    nv: usize,
}

impl HeaderRules for TrajectoryRules<'_> {
    fn unknown(&self, names: &[&str]) -> String {
        let m = self.model;
        let mut hints = Vec::new();
        let free = m.joints().iter().find(|j| j.kind == JointKind::FreeFlyer);
        if free.is_none() && names.iter().any(|n| n.starts_with("base_")) {
            hints.push(format!("model {} has no free-flyer joint, so it takes no base_* columns", m.name()));
        }
        if let Some(f) = free.filter(|f| f.name != "base")
            && names.iter().any(|n| n.starts_with(&format!("{}_", f.name)))
        {
            hints.push(format!(
                "the free-flyer's columns are named base_* whatever its joint is called (here {:?})",
                f.name
            ));
        }
        for j in m.joints().iter().filter(|j| j.kind == JointKind::Fixed) {
            if names.iter().any(|n| {
                *n == j.name || n.strip_prefix("d_") == Some(&j.name) || n.strip_prefix("dd_") == Some(&j.name)
            }) {
                hints.push(format!("joint {:?} is fixed and takes no column", j.name));
            }
        }
        let mut message = format!(
            "unknown column{} for model {}, whose columns are {} and optionally their velocities and \
             accelerations ({})",
            plural(names.len()),
            m.name(),
            name_list(&self.schema[..1 + self.nq]),
            if self.nv == 0 {
                "none here".to_string()
            } else {
                format!("{}…, {}…", self.schema[1 + self.nq], self.schema[1 + self.nq + self.nv])
            }
        );
        for h in hints {
            message.push_str("; ");
            message.push_str(&h);
        }
        message.push_str(" (set ignore_extra_columns to skip unknown columns)");
        message
    }

    fn check_present(&self, present: &[bool], file: &str, header_line: u64) -> Result<()> {
        let missing: Vec<&str> = (0..1 + self.nq).filter(|&i| !present[i]).map(|i| self.schema[i].as_str()).collect();
        if !missing.is_empty() {
            return Err(csv_error(
                file,
                header_line,
                name_list(&missing),
                format!(
                    "missing column{} for model {} (it needs time and one position column per 1-DOF joint, plus \
                     base_px … base_qz for a free-flyer)",
                    plural(missing.len()),
                    self.model.name()
                ),
            ));
        }
        let (v0, a0) = (1 + self.nq, 1 + self.nq + self.nv);
        check_all_or_none(present, self.schema, v0..a0, "velocity", self.model, file, header_line)?;
        check_all_or_none(present, self.schema, a0..a0 + self.nv, "acceleration", self.model, file, header_line)
    }
}

/// Reads a trajectory CSV file for `model` (format in the module docs).
pub fn read_trajectory(path: &Path, model: &Model, options: &TrajectoryReadOptions) -> Result<TrajectoryFile> {
    // OpenSim coordinates (`.mot`, `.sto`): joints by their own names, the pelvis coordinates for a free-flyer.
    if super::opensim::is_storage_path(path) {
        return super::opensim::read_coordinates(path, model, None, super::opensim::UpAxis::Y, options);
    }
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_trajectory(&text, &path.display().to_string(), model, options)
}

/// Parses trajectory CSV text; `source_name` names it in errors (a path, or e.g. `"inline"`).
pub fn parse_trajectory(
    text: &str,
    source_name: &str,
    model: &Model,
    options: &TrajectoryReadOptions,
) -> Result<TrajectoryFile> {
    let names = trajectory_columns(model)?;
    let (nq, nv) = (model.nq(), model.nv());
    let schema: Vec<String> = std::iter::once("time".to_string())
        .chain(names.positions)
        .chain(names.velocities)
        .chain(names.accelerations)
        .collect();
    let (q0, v0, a0) = (1, 1 + nq, 1 + nq + nv);
    let rules = TrajectoryRules { model, schema: &schema, nq, nv };
    let Table { mut columns, lines } = read_table(text, source_name, &schema, options.ignore_extra_columns, &rules)?;
    let file = source_name;
    let time = std::mem::take(&mut columns[0]);
    check_increasing(&time, &lines, file)?;
    let n = time.len();

    let free = model.joints().iter().find(|j| j.kind == JointKind::FreeFlyer);
    if let Some(j) = free {
        let c = q0 + j.q_index + 3;
        for k in 0..n {
            let norm = (0..4).map(|i| columns[c + i][k].powi(2)).sum::<f64>().sqrt();
            if !((norm - 1.0).abs() <= QUATERNION_NORM_TOLERANCE) {
                return Err(csv_error(
                    file,
                    lines[k],
                    name_list(&BASE_Q[3..]),
                    format!(
                        "the quaternion ({}, {}, {}, {}) has norm {norm}, which differs from 1 by more than \
                         {QUATERNION_NORM_TOLERANCE}",
                        columns[c][k],
                        columns[c + 1][k],
                        columns[c + 2][k],
                        columns[c + 3][k]
                    ),
                ));
            }
            if (norm - 1.0).abs() > QUATERNION_KEEP_TOLERANCE {
                for i in 0..4 {
                    columns[c + i][k] /= norm;
                }
            }
        }
    }

    // Lengths to metres: the base position and prismatic joints, with their derivatives when read.
    let to_m = options.length_unit.metres();
    if to_m != 1.0 {
        for j in model.joints() {
            let (qs, vs): (Vec<usize>, Vec<usize>) = match j.kind {
                JointKind::FreeFlyer => {
                    ((0..3).map(|i| j.q_index + i).collect(), (0..3).map(|i| j.v_index + i).collect())
                }
                JointKind::Prismatic { .. } => (vec![j.q_index], vec![j.v_index]),
                _ => continue,
            };
            for c in qs.into_iter().map(|i| q0 + i).chain(vs.into_iter().flat_map(|i| [v0 + i, a0 + i])) {
                columns[c].iter_mut().for_each(|x| *x *= to_m);
            }
        }
    }

    // Sets are complete or absent (checked with the header); an empty model set counts as read.
    let has_v = (v0..a0).all(|c| !columns[c].is_empty());
    let has_a = (a0..a0 + nv).all(|c| !columns[c].is_empty());
    let diff =
        if has_v && has_a { None } else { Some(Differentiator::new(&time, &lines, file, &options.differentiation)?) };
    let mut take =
        |range: std::ops::Range<usize>| -> Vec<Vec<f64>> { range.map(|c| std::mem::take(&mut columns[c])).collect() };
    let (read_v, read_a) = (take(v0..a0), take(a0..a0 + nv));
    let velocities = match &diff {
        Some(d) if !has_v => d.velocities(model, &columns[q0..v0])?,
        _ => read_v,
    };
    let accelerations = match &diff {
        Some(d) if !has_a => velocities.iter().map(|v| d.derivative(v)).collect::<Result<_>>()?,
        _ => read_a,
    };

    let mut trajectory = Trajectory::new(model);
    trajectory.q = sample_major(&columns[q0..v0], n);
    trajectory.v = sample_major(&velocities, n);
    trajectory.a = sample_major(&accelerations, n);
    trajectory.time = time;
    let source = |read: bool| if read { DerivativeSource::Read } else { DerivativeSource::Differentiated };
    Ok(TrajectoryFile { trajectory, velocities: source(has_v), accelerations: source(has_a) })
}

/// Interleaves columns (one per channel, `n` values each) into a sample-major array.
fn sample_major(columns: &[Vec<f64>], n: usize) -> Vec<f64> {
    let width = columns.len();
    let mut out = vec![0.0; n * width];
    for (c, col) in columns.iter().enumerate() {
        for (k, v) in col.iter().enumerate() {
            out[k * width + c] = *v;
        }
    }
    out
}

/// Filtered differentiation at a uniform sample rate (module docs, "Differentiation").
struct Differentiator {
    sos: Sos,
    fs: f64,
}

impl Differentiator {
    /// Checks the options, the sample count against the filter's padding and the uniformity of the rate, and
    /// designs the filter.
    fn new(time: &[f64], lines: &[u64], file: &str, options: &DifferentiationOptions) -> Result<Self> {
        let (order, cutoff) = (options.order, options.cutoff_hz);
        if order == 0 || !(cutoff.is_finite() && cutoff > 0.0) {
            return Err(Error::invalid(
                "differentiation options",
                format!("the filter needs an order >= 1 and a cutoff > 0 Hz, found order {order}, cutoff {cutoff} Hz"),
            ));
        }
        // The pad length depends on the order only: design at a normalised rate to find it.
        let pad = Padding::Scipy.length(&butter(order, BandType::Lowpass(0.25), 1.0)?);
        let n = time.len();
        if n <= pad {
            return Err(csv_error(
                file,
                0,
                "",
                format!(
                    "the file has {n} sample{}, too few to compute velocities or accelerations: the zero-phase \
                     filter (order {order}) pads {pad} samples at each end and needs at least {} samples (or give \
                     the velocity and acceleration columns)",
                    plural(n),
                    pad + 1
                ),
            ));
        }
        let step = (time[n - 1] - time[0]) / (n - 1) as f64;
        for i in 1..n {
            let d = time[i] - time[i - 1];
            let deviation = (d - step).abs() / step;
            if !(deviation <= UNIFORM_RATE_TOLERANCE) {
                return Err(csv_error(
                    file,
                    lines[i],
                    "time",
                    format!(
                        "differentiation needs a uniform sample rate: the step from the row before, {d} s, differs \
                         from the mean step {step} s by {deviation:.3e} (relative; at most \
                         {UNIFORM_RATE_TOLERANCE:e} allowed). Write times at full precision, resample, or give the \
                         velocity and acceleration columns"
                    ),
                ));
            }
        }
        let fs = 1.0 / step;
        if !(cutoff < fs / 2.0) {
            return Err(csv_error(
                file,
                0,
                "time",
                format!(
                    "the differentiation cutoff {cutoff} Hz must be below the Nyquist frequency {} Hz of the \
                     file's sample rate {fs} Hz",
                    fs / 2.0
                ),
            ));
        }
        Ok(Differentiator { sos: butter(order, BandType::Lowpass(cutoff), fs)?, fs })
    }

    fn filter(&self, x: &[f64]) -> Result<Vec<f64>> {
        sosfiltfilt(&self.sos, x, Padding::Scipy)
    }

    /// Low-pass, then central differences: [`crate::signal::lowpass_derivative`] with a filter designed once.
    fn derivative(&self, x: &[f64]) -> Result<Vec<f64>> {
        gradient_uniform(&self.filter(x)?, 1.0 / self.fs, EdgeOrder::First)
    }

    /// The nv velocity columns from the nq position columns.
    fn velocities(&self, model: &Model, q: &[Vec<f64>]) -> Result<Vec<Vec<f64>>> {
        let mut v = vec![Vec::new(); model.nv()];
        for j in model.joints() {
            let (iq, iv) = (j.q_index, j.v_index);
            match &j.kind {
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } => v[iv] = self.derivative(&q[iq])?,
                JointKind::Function(f) => {
                    for k in 0..f.coordinates.len() {
                        v[iv + k] = self.derivative(&q[iq + k])?;
                    }
                }
                JointKind::Fixed => {}
                JointKind::FreeFlyer => {
                    for k in 0..3 {
                        v[iv + k] = self.derivative(&q[iq + k])?;
                    }
                    let omega = self.angular_velocity([&q[iq + 3], &q[iq + 4], &q[iq + 5], &q[iq + 6]])?;
                    for (k, w) in omega.into_iter().enumerate() {
                        v[iv + 3 + k] = w;
                    }
                }
            }
        }
        Ok(v)
    }

    /// World-axes angular velocity from world-from-base quaternion components (w, x, y, z): sign continuity,
    /// filtering, renormalisation, then ω = 2·vec(q̇ ⊗ q̄).
    fn angular_velocity(&self, quat: [&[f64]; 4]) -> Result<[Vec<f64>; 3]> {
        let n = quat[0].len();
        let mut c: [Vec<f64>; 4] = std::array::from_fn(|i| quat[i].to_vec());
        for k in 1..n {
            let dot: f64 = (0..4).map(|i| c[i][k] * c[i][k - 1]).sum();
            if dot < 0.0 {
                for comp in c.iter_mut() {
                    comp[k] = -comp[k];
                }
            }
        }
        let mut f: [Vec<f64>; 4] = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
        for i in 0..4 {
            f[i] = self.filter(&c[i])?;
        }
        for k in 0..n {
            let norm = (0..4).map(|i| f[i][k].powi(2)).sum::<f64>().sqrt();
            for comp in f.iter_mut() {
                comp[k] /= norm;
            }
        }
        let mut d: [Vec<f64>; 4] = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
        for i in 0..4 {
            d[i] = gradient_uniform(&f[i], 1.0 / self.fs, EdgeOrder::First)?;
        }
        let mut omega = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        for k in 0..n {
            let q = Quaternion::new(f[0][k], f[1][k], f[2][k], f[3][k]);
            let q_dot = Quaternion::new(d[0][k], d[1][k], d[2][k], d[3][k]);
            let w = (q_dot * q.conjugate()).imag() * 2.0;
            for i in 0..3 {
                omega[i][k] = w[i];
            }
        }
        Ok(omega)
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Wrenches
// ---------------------------------------------------------------------------------------------------------------

/// The total external wrench that the ground applies to the body, sampled at `time` (s): for each sample
/// `[fx, fy, fz, mx, my, mz]`, world axes, moments about the world origin, N and N·m.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WrenchSeries {
    pub time: Vec<f64>,
    pub values: Vec<[f64; 6]>,
}

impl WrenchSeries {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// The values as an N × 6 matrix (one row per sample; columns fx, fy, fz, mx, my, mz).
    pub fn to_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.values.len(), 6, |r, c| self.values[r][c])
    }

    /// Checks equal lengths, finite values and strictly increasing times.
    pub fn check(&self) -> Result<()> {
        if self.time.len() != self.values.len() {
            return Err(Error::shape("wrench series: values per time", self.time.len(), self.values.len()));
        }
        check_times(&self.time, "wrench series time")?;
        if let Some(k) = self.values.iter().position(|w| w.iter().any(|x| !x.is_finite())) {
            return Err(Error::invalid(
                "wrench series",
                format!("sample {k} (t = {} s) has a non-finite value: {:?}", self.time[k], self.values[k]),
            ));
        }
        Ok(())
    }
}

/// Options of [`read_wrench`] and [`parse_wrench`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WrenchReadOptions {
    /// Skip unknown columns instead of failing (default false).
    pub ignore_extra_columns: bool,
    /// The moments' length unit (N·m, or N·mm with [`LengthUnit::Millimetre`]); forces are N.
    pub length_unit: LengthUnit,
}

struct WrenchRules;

impl HeaderRules for WrenchRules {
    fn unknown(&self, names: &[&str]) -> String {
        format!(
            "unknown column{}; a wrench file has the columns {} (set ignore_extra_columns to skip unknown columns)",
            plural(names.len()),
            WRENCH_COLUMNS.join(", ")
        )
    }
    fn check_present(&self, present: &[bool], file: &str, header_line: u64) -> Result<()> {
        let missing: Vec<&str> = (0..7).filter(|&i| !present[i]).map(|i| WRENCH_COLUMNS[i]).collect();
        if !missing.is_empty() {
            return Err(csv_error(
                file,
                header_line,
                name_list(&missing),
                format!(
                    "missing column{}; a wrench file has the columns {}",
                    plural(missing.len()),
                    WRENCH_COLUMNS.join(", ")
                ),
            ));
        }
        Ok(())
    }
}

/// Reads a wrench CSV file (format in the module docs), or an OpenSim ground-reaction file (`.mot`, `.sto`; Y-up,
/// converted as `io::opensim` documents).
pub fn read_wrench(path: &Path, options: &WrenchReadOptions) -> Result<WrenchSeries> {
    // OpenSim's ground-reaction files (`.mot`, `.sto`: Y-up, per-plate force, point and free torque).
    if super::opensim::is_storage_path(path) {
        return super::opensim::read_grf(path, super::opensim::UpAxis::Y);
    }
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_wrench(&text, &path.display().to_string(), options)
}

/// Parses wrench CSV text; `source_name` names it in errors.
pub fn parse_wrench(text: &str, source_name: &str, options: &WrenchReadOptions) -> Result<WrenchSeries> {
    let schema: Vec<String> = WRENCH_COLUMNS.iter().map(|s| s.to_string()).collect();
    let Table { mut columns, lines } =
        read_table(text, source_name, &schema, options.ignore_extra_columns, &WrenchRules)?;
    let time = std::mem::take(&mut columns[0]);
    check_increasing(&time, &lines, source_name)?;
    let to_m = options.length_unit.metres();
    let values =
        (0..time.len()).map(|k| std::array::from_fn(|i| columns[1 + i][k] * if i >= 3 { to_m } else { 1.0 })).collect();
    Ok(WrenchSeries { time, values })
}

// ---------------------------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------------------------

fn check_times(time: &[f64], what: &str) -> Result<()> {
    if let Some(k) = time.iter().position(|t| !t.is_finite()) {
        return Err(Error::invalid(what, format!("sample {k} is {} (times must be finite)", time[k])));
    }
    if let Some(k) = time.windows(2).position(|w| !(w[1] > w[0])) {
        return Err(Error::invalid(
            what,
            format!("must increase strictly; t[{}] = {} s follows t[{k}] = {} s", k + 1, time[k + 1], time[k]),
        ));
    }
    Ok(())
}

/// The header row, quoted where a name needs it.
fn header_line(names: &[&str]) -> Result<String> {
    let mut writer = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(Vec::new());
    let fail = |e: String| Error::invalid("CSV header", e);
    writer.write_record(names).map_err(|e| fail(e.to_string()))?;
    let bytes = writer.into_inner().map_err(|e| fail(e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| fail(e.to_string()))
}

/// Appends one row: `{:?}` is Rust's shortest representation that parses back to the same `f64`.
fn push_row(out: &mut String, values: impl IntoIterator<Item = f64>) {
    for (i, v) in values.into_iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        let _ = write!(out, "{v:?}");
    }
    out.push('\n');
}

/// The CSV text of a trajectory: time, positions, velocities and accelerations (columns in q, v, a order).
///
/// Errors: a trajectory that does not belong to `model` or has non-finite values, times that are not
/// finite and strictly increasing, a base quaternion off unit norm by more than [`QUATERNION_NORM_TOLERANCE`]
/// (the reader would reject it), or the column-name errors of [`trajectory_columns`].
pub fn trajectory_to_csv(model: &Model, trajectory: &Trajectory) -> Result<String> {
    let names = trajectory_columns(model)?;
    trajectory.check(model)?;
    check_times(&trajectory.time, "trajectory time")?;
    if let Some(j) = model.joints().iter().find(|j| j.kind == JointKind::FreeFlyer) {
        for k in 0..trajectory.len() {
            let (q, _, _) = trajectory.sample(k);
            let norm = q[j.q_index + 3..j.q_index + 7].iter().map(|x| x * x).sum::<f64>().sqrt();
            if !((norm - 1.0).abs() <= QUATERNION_NORM_TOLERANCE) {
                return Err(Error::invalid(
                    "trajectory base quaternion",
                    format!("sample {k} (t = {} s) has norm {norm}, not 1", trajectory.time[k]),
                ));
            }
        }
    }
    let header: Vec<&str> = std::iter::once("time")
        .chain(names.positions.iter().chain(&names.velocities).chain(&names.accelerations).map(String::as_str))
        .collect();
    let mut out = header_line(&header)?;
    out.reserve(trajectory.len() * header.len() * 20);
    for k in 0..trajectory.len() {
        let (q, v, a) = trajectory.sample(k);
        push_row(&mut out, std::iter::once(trajectory.time[k]).chain(q.iter().chain(v).chain(a).copied()));
    }
    Ok(out)
}

/// Writes a trajectory CSV file atomically (see [`trajectory_to_csv`]).
pub fn write_trajectory(path: &Path, model: &Model, trajectory: &Trajectory) -> Result<()> {
    super::write_atomic(path, trajectory_to_csv(model, trajectory)?.as_bytes())
}

/// The CSV text of a wrench series (errors: see [`WrenchSeries::check`]).
pub fn wrench_to_csv(wrench: &WrenchSeries) -> Result<String> {
    wrench.check()?;
    let mut out = header_line(&WRENCH_COLUMNS)?;
    out.reserve(wrench.len() * 7 * 20);
    for (t, w) in wrench.time.iter().zip(&wrench.values) {
        push_row(&mut out, std::iter::once(*t).chain(w.iter().copied()));
    }
    Ok(out)
}

/// Writes a wrench CSV file atomically.
pub fn write_wrench(path: &Path, wrench: &WrenchSeries) -> Result<()> {
    super::write_atomic(path, wrench_to_csv(wrench)?.as_bytes())
}

// ---------------------------------------------------------------------------------------------------------------
// Time columns of two files
// ---------------------------------------------------------------------------------------------------------------

/// Checks that two time columns (e.g. of a trajectory file and a wrench file) are the same: equal lengths and
/// every |a_i − b_i| ≤ [`TIME_MATCH_TOLERANCE_S`] (1 µs). `what_a` and `what_b` name them in the error, which
/// gives the first differing sample (and its line in a CSV file with the header on line 1) and both values.
///
/// ```
/// use dynid::io::csv::check_same_times;
/// let t = [0.0, 0.01, 0.02];
/// assert!(check_same_times(&t, &[0.0, 0.0100004, 0.02], "walk.csv", "plates.csv").is_ok());
/// let e = check_same_times(&t, &[0.0, 0.011, 0.02], "walk.csv", "plates.csv").unwrap_err();
/// assert!(e.to_string().contains("sample 1 (line 3)"), "{e}");
/// ```
pub fn check_same_times(a: &[f64], b: &[f64], what_a: &str, what_b: &str) -> Result<()> {
    let what = || format!("time columns of {what_a} and {what_b}");
    if a.len() != b.len() {
        return Err(Error::invalid(
            what(),
            format!("{what_a} has {} samples, {what_b} has {}; they must have the same times", a.len(), b.len()),
        ));
    }
    if let Some(i) = a.iter().zip(b).position(|(x, y)| !((x - y).abs() <= TIME_MATCH_TOLERANCE_S)) {
        return Err(Error::invalid(
            what(),
            format!(
                "sample {i} (line {}): {what_a} has t = {} s, {what_b} has t = {} s; they differ by more than \
                 {TIME_MATCH_TOLERANCE_S:e} s",
                i + 2,
                a[i],
                b[i]
            ),
        ));
    }
    Ok(())
}
