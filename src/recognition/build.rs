//! Building a motion database from a manifest of recordings (`dynid db build`).
//!
//! # Manifest
//!
//! A CSV file with a header; columns (any order, extra columns ignored):
//!
//! | column | required | meaning |
//! |---|---|---|
//! | `path` | yes | a recording CSV (`time, <channel>...`), a C3D file (`.c3d`: its plates' ground-on-body wrench, [`read_c3d_recording`]), or a synthetic-lab motion directory (its `wrench.csv`, or the file [`BuildOptions::lab_file`] names — `plates.c3d` for `dynid sim lab --c3d` — is read) |
//! | `series` | for a database | the series the motion belongs to (`taisou1`, …) |
//! | `motion` | for a database | the motion's name within its series (`M1`, …) |
//! | `subject` | no | subject identifier (default: empty) |
//! | `repetition` | no | repetition number (default: the row's rank within its motion, from 1) |
//! | `trajectory` | no | the repetition's trajectory CSV (mocap-derived), for recomputing its regressor |
//!
//! Relative paths are relative to the manifest's directory. `dynid sim lab` writes such a manifest.
//!
//! Every repetition of a motion is re-cut against the motion's reference repetition (the first listed, as the
//! report chose it: "totally arbitrary"), all are resampled to the motion's mean re-cut length and normalised
//! ([`prepare_motion`]); the reference's raw recording is stored so that queries can be re-cut against it.

use super::database::{DatabaseBuilder, Recut, RepetitionMeta};
use super::preprocess::{PreprocessOptions, Recording, convert_rate, prepare_motion, read_recording};
use crate::{Error, Result};
use nalgebra::DMatrix;
use std::path::{Component, Path, PathBuf};

/// One row of a manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct ManifestEntry {
    /// The manifest's line (1-based; the header is line 1).
    pub line: u64,
    /// The recording, resolved against the manifest's directory.
    pub path: PathBuf,
    /// The path as written in the manifest.
    pub path_text: String,
    pub series: Option<String>,
    pub motion: Option<String>,
    pub subject: String,
    pub repetition: Option<u32>,
    /// The trajectory CSV, resolved against the manifest's directory.
    pub trajectory: Option<PathBuf>,
}

/// Reads a manifest (see the module docs). With `require_labels`, `series` and `motion` must be present and
/// non-empty on every row.
pub fn read_manifest(path: &Path, require_labels: bool) -> Result<Vec<ManifestEntry>> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let base = path.parent().unwrap_or(Path::new(""));
    parse_manifest(&text, &name, base, require_labels)
}

/// [`read_manifest`] on text; `base` resolves relative paths.
pub fn parse_manifest(text: &str, name: &str, base: &Path, require_labels: bool) -> Result<Vec<ManifestEntry>> {
    let err = |line: u64, column: &str, message: String| Error::Csv {
        file: name.to_string(),
        line,
        column: column.to_string(),
        message,
    };
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| err(1, "", e.to_string()))?
        .iter()
        .map(|s| s.trim_start_matches('\u{feff}').to_string())
        .collect();
    let col = |n: &str| header.iter().position(|h| h == n);
    let path_col =
        col("path").ok_or_else(|| err(1, "path", format!("no `path` column; the header is {}", header.join(", "))))?;
    let (series_col, motion_col) = (col("series"), col("motion"));
    if require_labels {
        for (c, n) in [(series_col, "series"), (motion_col, "motion")] {
            if c.is_none() {
                return Err(err(
                    1,
                    n,
                    format!("a database manifest needs a `{n}` column; the header is {}", header.join(", ")),
                ));
            }
        }
    }
    let (subject_col, rep_col, traj_col) = (col("subject"), col("repetition"), col("trajectory"));
    let mut out = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let line = i as u64 + 2;
        let record = record.map_err(|e| err(line, "", e.to_string()))?;
        let get = |c: Option<usize>| c.and_then(|c| record.get(c)).map(str::trim).filter(|s| !s.is_empty());
        let path_text = get(Some(path_col)).ok_or_else(|| err(line, "path", "is empty".into()))?.to_string();
        let series = get(series_col).map(str::to_string);
        let motion = get(motion_col).map(str::to_string);
        if require_labels {
            if series.is_none() {
                return Err(err(line, "series", "is empty; every repetition needs its series".into()));
            }
            if motion.is_none() {
                return Err(err(line, "motion", "is empty; every repetition needs its motion".into()));
            }
        }
        let repetition = match get(rep_col) {
            None => None,
            Some(r) => Some(r.parse::<u32>().map_err(|_| {
                err(line, "repetition", format!("{r:?} is not a non-negative integer repetition number"))
            })?),
        };
        out.push(ManifestEntry {
            line,
            path: base.join(&path_text),
            path_text,
            series,
            motion,
            subject: get(subject_col).unwrap_or("").to_string(),
            repetition,
            trajectory: get(traj_col).map(|t| base.join(t)),
        });
    }
    if out.is_empty() {
        return Err(err(0, "", "the manifest lists no recordings".into()));
    }
    Ok(out)
}

/// How `dynid db build` reads and prepares the recordings.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    /// The channels to read, in order; `None`: every column of the first recording but `time`.
    pub channels: Option<Vec<String>>,
    /// The file read inside a synthetic-lab directory entry (default `wrench.csv`: the total ground-on-body
    /// wrench at 200 Hz; `plates.csv` holds both plates at 1 kHz).
    pub lab_file: String,
    /// The sample rate every recording is brought to before preprocessing (FFT resampling); `None`: the first
    /// recording's rate.
    pub sample_rate_hz: Option<f64>,
    /// Re-cut channels and normalisation.
    pub preprocess: PreprocessOptions,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions {
            channels: None,
            lab_file: "wrench.csv".to_string(),
            sample_rate_hz: None,
            preprocess: PreprocessOptions::default(),
        }
    }
}

/// Reads the recording of a manifest entry: the entry's file, or the `lab_file` of a directory entry; either is
/// read by [`read_recording_file`] (a recording CSV or a C3D file).
pub fn read_entry(entry: &ManifestEntry, channels: Option<&[String]>, lab_file: &str) -> Result<Recording> {
    let file = if entry.path.is_dir() { entry.path.join(lab_file) } else { entry.path.clone() };
    if !file.exists() {
        return Err(Error::invalid(
            format!("manifest line {}", entry.line),
            format!("recording {} does not exist", file.display()),
        ));
    }
    read_recording_file(&file, channels)
}

/// The channels of a C3D recording: the total ground-on-body wrench (N, N·m), as in a wrench CSV.
pub const C3D_CHANNELS: [&str; 6] = ["fx", "fy", "fz", "mx", "my", "mz"];

/// Whether `path` names a C3D file (extension `.c3d`, any case).
pub fn is_c3d(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("c3d"))
}

/// Reads a recording from a file: a C3D file ([`is_c3d`]) through [`read_c3d_recording`], anything else as a
/// recording CSV ([`read_recording`]).
pub fn read_recording_file(path: &Path, channels: Option<&[String]>) -> Result<Recording> {
    if is_c3d(path) { read_c3d_recording(path, channels) } else { read_recording(path, channels) }
}

/// A C3D file's force plates as a recording: [`crate::io::c3d::C3d::ground_wrench`] — the ground-on-body wrench
/// summed over all plates, lab frame (taken as the world frame, z up), moments about the lab origin, N and N·m
/// (the reader converts `POINT:UNITS` lengths to metres) — at the analog rate, with the channels
/// [`C3D_CHANNELS`] (or the subset `channels` names, in that order). Time is the capture clock: frame 1 at 0 s,
/// so the repetition's trajectory, when the manifest gives one, must be on the same clock.
///
/// # Errors
/// [`Error::C3d`] naming the file and field for an unreadable file or a file without force plates;
/// [`Error::InvalidInput`] naming the file for a channel that is not one of [`C3D_CHANNELS`] or fewer than two
/// analog samples.
pub fn read_c3d_recording(path: &Path, channels: Option<&[String]>) -> Result<Recording> {
    let c3d = crate::io::c3d::C3d::read(path)?;
    let wrench = c3d.ground_wrench(&Default::default())?;
    let what = || format!("C3D recording {}", path.display());
    let picked: Vec<usize> = match channels {
        None => (0..C3D_CHANNELS.len()).collect(),
        Some(names) => names
            .iter()
            .map(|n| {
                C3D_CHANNELS.iter().position(|c| c == n).ok_or_else(|| {
                    Error::invalid(
                        what(),
                        format!(
                            "channel {n:?}: a C3D file gives the ground wrench's channels {}",
                            C3D_CHANNELS.join(", ")
                        ),
                    )
                })
            })
            .collect::<Result<_>>()?,
    };
    let n = wrench.len();
    log::debug!(
        "{}: {} force plates summed into the ground wrench, {n} samples at {} Hz",
        path.display(),
        c3d.force_plates().map_or(0, |p| p.len()),
        c3d.analog().rate_hz
    );
    if n < 2 {
        return Err(Error::invalid(what(), format!("{n} analog samples; a recording needs at least two")));
    }
    Ok(Recording {
        source: path.display().to_string(),
        data: DMatrix::from_fn(n, picked.len(), |i, c| wrench.values[i][picked[c]]),
        time: wrench.time,
        channels: picked.iter().map(|&c| C3D_CHANNELS[c].to_string()).collect(),
    })
}

/// A recording as `samples × channels` at `rate` Hz.
fn at_rate(rec: &Recording, rate: f64) -> Result<DMatrix<f64>> {
    convert_rate(&rec.data, rec.sample_rate()?, rate)
}

/// Reads, prepares and collects every repetition of `entries` into a [`DatabaseBuilder`] ready to be written
/// at `db_path` (trajectory paths are stored relative to its directory). `progress(done, total)` is called as
/// recordings are read.
pub fn build_database(
    entries: &[ManifestEntry],
    db_path: &Path,
    options: &BuildOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<DatabaseBuilder> {
    if entries.is_empty() {
        return Err(Error::invalid("db build", "the manifest lists no recordings"));
    }
    let first = read_entry(&entries[0], options.channels.as_deref(), &options.lab_file)?;
    let channels = first.channels.clone();
    let rate = match options.sample_rate_hz {
        Some(r) if r > 0.0 && r.is_finite() => r,
        Some(r) => return Err(Error::invalid("db build: sample rate", format!("{r} Hz must be finite and > 0"))),
        None => first.sample_rate()?,
    };
    // Read every recording (threads over contiguous ranges), keeping manifest order.
    let threads = crate::compute::available_threads().min(entries.len());
    let chunk = entries.len().div_ceil(threads);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let recordings: Vec<Result<(DMatrix<f64>, f64, f64)>> = std::thread::scope(|scope| {
        let handles: Vec<_> = entries
            .chunks(chunk)
            .map(|part| {
                let (channels, done) = (&channels, &done);
                scope.spawn(move || {
                    part.iter()
                        .map(|e| {
                            let r = read_entry(e, Some(channels), &options.lab_file).and_then(|rec| {
                                let duration = rec.time[rec.time.len() - 1] - rec.time[0];
                                log::debug!(
                                    "manifest line {}: {} ({} samples, {duration:.3} s)",
                                    e.line,
                                    rec.source,
                                    rec.time.len()
                                );
                                Ok((at_rate(&rec, rate)?, duration, rec.time[0]))
                            });
                            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, entries.len());
                            r
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("recording reader thread panicked")).collect()
    });
    let recordings: Vec<(DMatrix<f64>, f64, f64)> = recordings.into_iter().collect::<Result<_>>()?;

    // Group by (series, motion) in order of first appearance.
    let mut groups: Vec<((String, String), Vec<usize>)> = Vec::new();
    for (i, e) in entries.iter().enumerate() {
        let key = match (&e.series, &e.motion) {
            (Some(s), Some(m)) => (s.clone(), m.clone()),
            _ => {
                return Err(Error::invalid(
                    format!("manifest line {}", e.line),
                    "a database repetition needs its series and motion",
                ));
            }
        };
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(i),
            None => groups.push((key, vec![i])),
        }
    }

    let mut builder = DatabaseBuilder::new(channels.clone(), rate, options.preprocess.to_json())?;
    builder.conventions(format!(
        "channels {} as read from the recordings (SI units; C3D files: the plates' ground-on-body wrench, lab frame, \
about the lab origin), resampled to {rate} Hz",
        channels.join(", ")
    ));
    let db_dir = absolute(db_path.parent().unwrap_or(Path::new("")));
    for ((series, motion), members) in &groups {
        let reps: Vec<DMatrix<f64>> = members.iter().map(|&i| recordings[i].0.clone()).collect();
        let (length, prepared) = prepare_motion(&reps, 0, &options.preprocess).map_err(|e| match e {
            Error::InvalidInput { what, message } => Error::InvalidInput {
                what: format!("motion {motion} (series {series}), manifest line {}: {what}", entries[members[0]].line),
                message,
            },
            other => other,
        })?;
        let id = builder.add_motion(series.clone(), motion.clone(), length)?;
        builder.reference_recording(id, &reps[0], rate)?;
        for (rank, (&i, p)) in members.iter().zip(&prepared).enumerate() {
            let e = &entries[i];
            let mut meta =
                RepetitionMeta::new(e.subject.clone(), e.repetition.unwrap_or(rank as u32 + 1), e.path_text.clone());
            meta.duration_s = Some(recordings[i].1);
            meta.start_time_s = Some(recordings[i].2);
            meta.recut = Some(Recut { lag: p.recut.lag as i64, start: p.recut.start as u64, end: p.recut.end as u64 });
            meta.scale = Some(p.scale.iter().map(|&s| if s == 0.0 { 1.0 } else { s }).collect());
            meta.trajectory = match &e.trajectory {
                Some(t) => Some(relative_path(&db_dir, &absolute(t)).ok_or_else(|| {
                    Error::invalid(
                        format!("manifest line {}: trajectory", e.line),
                        format!("{} cannot be expressed relative to {}", t.display(), db_dir.display()),
                    )
                })?),
                None => None,
            };
            let nch = channels.len();
            let mut data = vec![0f32; nch * length];
            for c in 0..nch {
                for s in 0..length {
                    data[c * length + s] = p.data[(s, c)] as f32;
                }
            }
            builder.add_repetition(id, meta, &data)?;
        }
    }
    Ok(builder)
}

/// `path` made absolute against the current directory, with `.` and `..` resolved lexically.
fn absolute(path: &Path) -> PathBuf {
    let joined =
        if path.is_absolute() { path.to_path_buf() } else { std::env::current_dir().unwrap_or_default().join(path) };
    let mut out = PathBuf::new();
    for c in joined.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// The `/`-separated relative path from directory `from` to `to` (both absolute and normalised).
fn relative_path(from: &Path, to: &Path) -> Option<String> {
    let a: Vec<Component> = from.components().collect();
    let b: Vec<Component> = to.components().collect();
    if a.first() != b.first() {
        return None; // different roots (Windows drives)
    }
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut parts: Vec<String> = std::iter::repeat_n("..".to_string(), a.len() - common).collect();
    parts.extend(b[common..].iter().map(|c| c.as_os_str().to_string_lossy().into_owned()));
    if parts.is_empty() { None } else { Some(parts.join("/")) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths() {
        let r = |a: &str, b: &str| relative_path(Path::new(a), Path::new(b));
        assert_eq!(r("/data/db", "/data/db/S1/m.csv").as_deref(), Some("S1/m.csv"));
        assert_eq!(r("/data/db", "/data/lab/S1/m.csv").as_deref(), Some("../lab/S1/m.csv"));
        assert_eq!(r("/", "/x.csv").as_deref(), Some("x.csv"));
        assert_eq!(absolute(Path::new("/a/./b/../c")), PathBuf::from("/a/c"));
    }

    #[test]
    fn manifest_errors_name_line_and_column() {
        let e = parse_manifest("path,series\n", "m.csv", Path::new(""), true).unwrap_err().to_string();
        assert!(e.contains("m.csv") && e.contains("motion"), "{e}");
        let e = parse_manifest("path,series,motion\na.csv,s,\n", "m.csv", Path::new(""), true).unwrap_err().to_string();
        assert!(e.contains("m.csv:2") && e.contains("motion"), "{e}");
        let e = parse_manifest("path,series,motion,repetition\na.csv,s,m,x\n", "m.csv", Path::new(""), true)
            .unwrap_err()
            .to_string();
        assert!(e.contains(":2") && e.contains("repetition"), "{e}");
        let ok = parse_manifest("path,series,motion\na.csv,s,m\n", "m.csv", Path::new("/d"), true).unwrap();
        assert_eq!(ok[0].path, PathBuf::from("/d/a.csv"));
        assert!(parse_manifest("path\n", "m.csv", Path::new(""), false).is_err());
    }
}
