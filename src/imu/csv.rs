//! IMU CSV files in, orientation CSV files out.
//!
//! # IMU CSV
//! One header row of column names, then one row per sample; columns are found by name (any order):
//!
//! | column | when | meaning |
//! |---|---|---|
//! | `time` | always | s, strictly increasing (the filters also need a uniform rate) |
//! | `gx, gy, gz` | always | gyroscope, rad/s, sensor frame |
//! | `ax, ay, az` | always | accelerometer (specific force), m/s², sensor frame |
//! | `mx, my, mz` | optional, all three or none | magnetometer, any unit (µT typical), sensor frame |
//!
//! This is what [`crate::sim::imu::imu_csv`] writes ([`crate::sim::imu::IMU_CSV_COLUMNS`]; with a simulated
//! magnetometer [`crate::sim::imu::imu_csv_with_mag`], µT, [`crate::sim::imu::MAG_CSV_COLUMNS`]). Comma-separated,
//! surrounding spaces ignored, optional RFC 4180 quoting, an optional UTF-8 byte-order mark, `\n` or `\r\n`
//! line ends, empty lines skipped. Every problem is an [`Error::Csv`] naming the file, the 1-based line (the
//! header is line 1 when the file starts with it), the column and what was expected: an empty file, a header
//! without data rows, a missing, duplicated or (unless [`ImuCsvOptions::ignore_extra_columns`]) unknown column,
//! a partial magnetometer, a row with more or fewer fields than the header, a value that is not a finite number,
//! times that do not increase.
//!
//! # Orientation CSV
//! Columns `time, qw, qx, qy, qz`: the sensor-to-earth unit quaternion of each sample
//! ([`super::orientation`]'s conventions), written with Rust's shortest round-trip formatting of `f64`, so that
//! the numbers read back bit for bit.
//!
//! ```
//! use dynid::imu::csv::{orientation_csv, parse_imu_csv};
//!
//! let rec = parse_imu_csv("time,gx,gy,gz,ax,ay,az\n0,0,0,0.1,0,0,9.81\n0.01,0,0,0.1,0,0,9.81\n", "inline",
//!     &Default::default()).unwrap();
//! assert_eq!(rec.len(), 2);
//! assert!(rec.mag.is_none());
//! let err = parse_imu_csv("time,gx,gy,gz,ax,ay\n0,0,0,0,0,0\n", "imu.csv", &Default::default()).unwrap_err();
//! assert_eq!(err.to_string(), "imu.csv:1: az: missing column; an IMU file needs time, gx, gy, gz, ax, ay, az \
//!     (and optionally mx, my, mz)");
//! let text = orientation_csv(&rec.time, &[[1.0, 0.0, 0.0, 0.0]; 2]).unwrap();
//! assert_eq!(text, "time,qw,qx,qy,qz\n0.0,1.0,0.0,0.0,0.0\n0.01,1.0,0.0,0.0,0.0\n");
//! ```

use super::orientation::ImuRecording;
use crate::{Error, Result};
use std::fmt::Write as _;
use std::path::Path;

/// The required columns of an IMU CSV file, in [`ImuRecording`] order.
pub const IMU_COLUMNS: [&str; 7] = ["time", "gx", "gy", "gz", "ax", "ay", "az"];
/// The optional magnetometer columns.
pub const MAG_COLUMNS: [&str; 3] = ["mx", "my", "mz"];
/// The columns of an orientation CSV file.
pub const ORIENTATION_COLUMNS: [&str; 5] = ["time", "qw", "qx", "qy", "qz"];

/// Options of [`read_imu_csv_with`] and [`parse_imu_csv`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuCsvOptions {
    /// Skip columns that the format does not know instead of failing (default false). Skipped columns are not
    /// parsed.
    pub ignore_extra_columns: bool,
}

/// Reads an IMU CSV file (module docs) with the default options.
pub fn read_imu_csv(path: &Path) -> Result<ImuRecording> {
    read_imu_csv_with(path, &ImuCsvOptions::default())
}

/// Reads an IMU CSV file (module docs).
pub fn read_imu_csv_with(path: &Path, options: &ImuCsvOptions) -> Result<ImuRecording> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_imu_csv(&text, &path.display().to_string(), options)
}

fn csv_error(file: &str, line: u64, column: impl Into<String>, message: impl Into<String>) -> Error {
    Error::Csv { file: file.to_string(), line, column: column.into(), message: message.into() }
}

/// 1-based line numbers from byte offsets (the csv crate's own line count is off after `\r\n` line ends).
struct Lines<'a> {
    /// Byte offset at which each line starts.
    starts: Vec<usize>,
    bytes: &'a [u8],
}

impl<'a> Lines<'a> {
    fn new(text: &'a str) -> Self {
        let bytes = text.as_bytes();
        let mut starts = vec![0];
        for (i, &b) in bytes.iter().enumerate() {
            if b == b'\n' || (b == b'\r' && bytes.get(i + 1) != Some(&b'\n')) {
                starts.push(i + 1);
            }
        }
        Lines { starts, bytes }
    }

    /// The line of the record that starts at (or after the line breaks at) `byte`.
    fn of(&self, record: &csv::StringRecord) -> u64 {
        let Some(pos) = record.position() else { return 0 };
        let mut b = pos.byte() as usize;
        while b < self.bytes.len() && matches!(self.bytes[b], b'\r' | b'\n') {
            b += 1;
        }
        self.starts.partition_point(|&s| s <= b) as u64
    }
}

/// [`read_imu_csv`] on text; `source_name` names the file in errors.
pub fn parse_imu_csv(text: &str, source_name: &str, options: &ImuCsvOptions) -> Result<ImuRecording> {
    let file = source_name;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines = Lines::new(text);
    let mut reader =
        csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(text.as_bytes());
    let mut records = reader.records();
    let expected = "an IMU file needs time, gx, gy, gz, ax, ay, az (and optionally mx, my, mz)";
    let header = match records.next() {
        None => return Err(csv_error(file, 1, "", format!("the file is empty; {expected}"))),
        Some(r) => r.map_err(|e| csv_error(file, 0, "", format!("not readable as CSV: {e}")))?,
    };
    let header_line = lines.of(&header);
    let names: Vec<&str> = header.iter().collect();

    // Schema: the 7 required columns then the 3 magnetometer columns.
    let schema: Vec<&str> = IMU_COLUMNS.iter().chain(MAG_COLUMNS.iter()).copied().collect();
    let mut field_of: Vec<Option<usize>> = vec![None; schema.len()];
    let mut unknown = Vec::new();
    for (f, &name) in names.iter().enumerate() {
        match schema.iter().position(|&s| s == name) {
            Some(c) => {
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
            None => unknown.push(if name.is_empty() { "\"\"" } else { name }),
        }
    }
    if !unknown.is_empty() && !options.ignore_extra_columns {
        return Err(csv_error(
            file,
            header_line,
            unknown.join(", "),
            format!("unknown column{}; {expected}", if unknown.len() == 1 { "" } else { "s" }),
        ));
    }
    if let Some(c) = (0..IMU_COLUMNS.len()).find(|&c| field_of[c].is_none()) {
        return Err(csv_error(file, header_line, schema[c], format!("missing column; {expected}")));
    }
    let mag_present: Vec<bool> = (7..10).map(|c| field_of[c].is_some()).collect();
    let has_mag = mag_present.iter().all(|&p| p);
    if !has_mag && mag_present.iter().any(|&p| p) {
        let missing: Vec<&str> = (7..10).filter(|&c| field_of[c].is_none()).map(|c| schema[c]).collect();
        return Err(csv_error(
            file,
            header_line,
            missing.join(", "),
            "missing column(s): the magnetometer columns mx, my, mz come all three or not at all",
        ));
    }
    let wanted: Vec<(usize, usize)> =
        (0..if has_mag { 10 } else { 7 }).map(|c| (c, field_of[c].unwrap_or(0))).collect();

    let mut rec = ImuRecording { mag: has_mag.then(Vec::new), ..Default::default() };
    let mut row = [0.0; 10];
    for record in records {
        let record = record.map_err(|e| csv_error(file, 0, "", format!("not readable as CSV: {e}")))?;
        let line = lines.of(&record);
        if record.len() != names.len() {
            return Err(csv_error(
                file,
                line,
                "",
                format!("the row has {} field(s) but the header has {}", record.len(), names.len()),
            ));
        }
        for &(c, f) in &wanted {
            let field = &record[f];
            row[c] = field
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| csv_error(file, line, schema[c], format!("{field:?} is not a finite number")))?;
        }
        if let Some(&prev) = rec.time.last()
            && !(row[0] > prev)
        {
            return Err(csv_error(
                file,
                line,
                "time",
                format!(
                    "time {} s does not increase (the row before has {prev} s); times must increase strictly",
                    row[0]
                ),
            ));
        }
        rec.time.push(row[0]);
        rec.gyro.push([row[1], row[2], row[3]]);
        rec.acc.push([row[4], row[5], row[6]]);
        if let Some(m) = &mut rec.mag {
            m.push([row[7], row[8], row[9]]);
        }
    }
    if rec.time.is_empty() {
        return Err(csv_error(file, header_line, "", "the file has a header row but no data rows"));
    }
    Ok(rec)
}

/// The text of an orientation CSV file (module docs): `time` (s) and one quaternion per time. Errors: lengths
/// that differ, a value that is not finite.
pub fn orientation_csv(time: &[f64], quaternions: &[[f64; 4]]) -> Result<String> {
    if time.len() != quaternions.len() {
        return Err(Error::shape("orientation CSV: quaternions (one per time)", time.len(), quaternions.len()));
    }
    let mut out = ORIENTATION_COLUMNS.join(",");
    out.push('\n');
    out.reserve(time.len() * 5 * 22);
    for (i, (t, q)) in time.iter().zip(quaternions).enumerate() {
        if !(t.is_finite() && q.iter().all(|x| x.is_finite())) {
            return Err(Error::invalid(
                format!("orientation CSV: sample {i}"),
                format!("time {t} and quaternion {q:?} must be finite"),
            ));
        }
        // `{:?}` is the shortest representation that parses back to the same f64.
        let _ = writeln!(out, "{t:?},{:?},{:?},{:?},{:?}", q[0], q[1], q[2], q[3]);
    }
    Ok(out)
}

/// Writes [`orientation_csv`] to `path` atomically ([`crate::io::write_atomic`]).
pub fn write_orientation_csv(path: &Path, time: &[f64], quaternions: &[[f64; 4]]) -> Result<()> {
    crate::io::write_atomic(path, orientation_csv(time, quaternions)?.as_bytes())
}
