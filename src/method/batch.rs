//! The subjects manifest of `dynid batch`: one row per subject, each a recording (`path`) or a session
//! (`session`, a session manifest), with optional anthropometry (`mass`, `height`, `sex`), series and wrench.

use super::Subject;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// One row of a subjects manifest; paths are resolved against the manifest's directory.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchRow {
    /// 0-based row index (the shard a row belongs to is `index % N`).
    pub index: usize,
    /// 1-based line in the file (the header is line 1).
    pub line: u64,
    /// A plain name: it names the row's output directory.
    pub subject: String,
    pub path: PathBuf,
    pub series: Option<String>,
    pub wrench: PathBuf,
    /// Whether the `wrench` column named the wrench (else it is the recording's own).
    pub wrench_given: bool,
    /// A session manifest (`session` column): its recordings are identified together.
    pub session: Option<PathBuf>,
    /// `mass`, `height` (and `sex`, default male): identification on the subject's scaled tables.
    pub anthropometry: Option<Subject>,
}

/// Reads a subjects manifest ([`parse_batch_manifest`]).
///
/// # Errors
/// The file unreadable; those of [`parse_batch_manifest`].
pub fn read_batch_manifest(path: &Path) -> Result<Vec<BatchRow>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_batch_manifest(&text, path)
}

/// Parses a subjects manifest: the columns `subject` and `path` or `session`, optionally `series`, `wrench`,
/// `mass`, `height`, `sex`.
///
/// # Errors
/// A missing column; an empty subject or path; a subject that is not a plain name; a mass or height that is not a
/// positive number, or only one of them; no rows — each naming the file and line.
pub fn parse_batch_manifest(text: &str, path: &Path) -> Result<Vec<BatchRow>> {
    let file = path.display().to_string();
    let err = |line: u64, column: &str, message: String| Error::Csv {
        file: file.clone(),
        line,
        column: column.to_string(),
        message,
    };
    let base = path.parent().unwrap_or(Path::new(""));
    let mut reader = ::csv::ReaderBuilder::new().trim(::csv::Trim::All).from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| err(1, "", format!("cannot read the header: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    let col = |n: &str| header.iter().position(|h| h == n);
    let (Some(sc), pc, session_c) = (col("subject"), col("path"), col("session")) else {
        return Err(err(
            1,
            "",
            format!("the subjects manifest needs a `subject` column; the header is {}", header.join(", ")),
        ));
    };
    if pc.is_none() && session_c.is_none() {
        return Err(err(
            1,
            "",
            format!("the subjects manifest needs a `path` or a `session` column; the header is {}", header.join(", ")),
        ));
    }
    let (series_c, wrench_c) = (col("series"), col("wrench"));
    let (mass_c, height_c, sex_c) = (col("mass"), col("height"), col("sex"));
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let line = i as u64 + 2;
        let record = record.map_err(|e| err(line, "", format!("not a CSV record: {e}")))?;
        let get = |c: Option<usize>| c.and_then(|c| record.get(c)).map(str::trim).filter(|s| !s.is_empty());
        let subject = get(Some(sc)).ok_or_else(|| err(line, "subject", "is empty".into()))?;
        if subject.contains(['/', '\\']) || subject == "." || subject == ".." {
            return Err(err(
                line,
                "subject",
                format!("{subject:?} must be a plain name (it names the output directory)"),
            ));
        }
        let session = get(session_c).map(|s| base.join(s));
        let p = match (get(pc), &session) {
            (Some(p), _) => base.join(p),
            (None, Some(s)) => s.clone(),
            (None, None) => return Err(err(line, "path", "path (or session) is empty".into())),
        };
        let number = |c: Option<usize>, what: &str| -> Result<Option<f64>> {
            get(c)
                .map(|v| {
                    v.parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite() && *x > 0.0)
                        .ok_or_else(|| err(line, what, format!("{v:?} is not a positive number")))
                })
                .transpose()
        };
        let anthropometry = match (number(mass_c, "mass")?, number(height_c, "height")?) {
            (Some(mass), Some(height)) => Some(Subject { mass, height, sex: get(sex_c).unwrap_or("male").to_string() }),
            (None, None) => None,
            _ => return Err(err(line, "mass", "give both mass and height (or neither)".into())),
        };
        let wrench = match get(wrench_c) {
            Some(w) => base.join(w),
            None if p.is_dir() => p.join("wrench.csv"),
            None => p.clone(),
        };
        rows.push(BatchRow {
            index: i,
            line,
            subject: subject.to_string(),
            path: p,
            series: get(series_c).map(str::to_string),
            wrench_given: get(wrench_c).is_some(),
            wrench,
            session,
            anthropometry,
        });
    }
    if rows.is_empty() {
        return Err(err(0, "", "the subjects manifest lists no rows".into()));
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_and_refusals() {
        let p = Path::new("/lab/subjects.csv");
        let rows = parse_batch_manifest("subject,path,mass,height,sex\nS2,s2/a.c3d,58,1.63,female\nS3,s3.csv,,,\n", p)
            .unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].path, Path::new("/lab/s2/a.c3d"));
        assert_eq!(rows[0].anthropometry.as_ref().unwrap().sex, "female");
        assert!(rows[1].anthropometry.is_none() && rows[1].wrench == Path::new("/lab/s3.csv"));
        let e = |t: &str| parse_batch_manifest(t, p).unwrap_err().to_string();
        assert!(e("path\na\n").contains("subjects.csv:1: the subjects manifest needs a `subject` column"));
        assert!(e("subject,path\n../x,a\n").contains(":2: subject: \"../x\" must be a plain name"));
        assert!(e("subject,path,mass\nS,a,70\n").contains(":2: mass: give both"));
        assert!(e("subject,path,mass,height\nS,a,-1,1.7\n").contains(":2: mass: \"-1\" is not a positive number"));
        assert!(e("subject,path\n").contains("lists no rows"));
    }
}
