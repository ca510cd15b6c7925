//! The motion database file (report 4.1.2): the preprocessed force-plate recordings of every repetition of every
//! known motion, written once by [`DatabaseBuilder`] and memory-mapped by [`Database::open`].
//!
//! The preprocessing itself (re-cut, resampling, normalisation) happens elsewhere; this module stores its results
//! together with what is needed to recompute the regressor later (trajectory CSV path and recut information).
//!
//! # File layout
//!
//! One [safetensors](https://huggingface.co/docs/safetensors) file per database, little-endian:
//!
//! - one tensor per motion, named `motion/<k>` (`k` = 0, 1, …, the motion's index in the metadata), dtype `F32`,
//!   shape `[n_repetitions_k, n_channels, length_k]`, laid out `[repetition][channel][sample]`: all repetitions of
//!   a motion have that motion's common (resampled) length, and the recognition kernel streams one contiguous
//!   block per motion. The channel count is fixed for the whole database (6 for one plate, 12 for two, 1 for a
//!   vertical-force-only plate, IMU channels, …).
//! - optionally, per motion, the raw recording of its reference repetition (before re-cutting, resampling and
//!   normalisation, at its own sample rate), named `reference/<k>`, dtype `F32`, shape `[n_channels, n_samples]`:
//!   queries are re-cut against it exactly as the repetitions were.
//! - the safetensors `__metadata__` (string → string) holds exactly one key, `dynid`, whose value is a JSON
//!   document:
//!
//! ```json
//! {
//!   "format": "dynid-motion-database",
//!   "version": 1,
//!   "channels": ["Fx", "Fy", "Fz", "Mx", "My", "Mz"],
//!   "sample_rate_hz": 100.0,
//!   "model": { "name": "human-15", "fingerprint": "…" },          // optional (absent or null)
//!   "conventions": "plate channels as measured, foot on plate, plate frame",
//!   "preprocessing": { … },                                       // any JSON object, given by the caller
//!   "layout": "motion/<k>: f32 little-endian [repetition][channel][sample]",
//!   "checksum": { "algorithm": "xxh64", "seed": 0, "value": "0123456789abcdef" },
//!   "motions": [
//!     { "series": "S1", "motion": "squat", "tensor": "motion/0", "length": 250, "n_repetitions": 3,
//!       "mean_duration_s": 2.48,                                  // optional: mean original duration
//!       "reference_repetition": 0,
//!       "reference": { "tensor": "reference/0", "n_samples": 262, "sample_rate_hz": 100.0 },  // optional
//!       "repetitions": [
//!         { "subject": "P01", "repetition": 1, "source": "P01/squat_1.csv",
//!           "duration_s": 2.5,                                    // optional: original duration, seconds
//!           "start_time_s": 12.3,                                 // optional: time of the first sample, s
//!           "trajectory": "traj/P01_squat_1.csv",                 // optional, relative to the database file
//!           "recut": { "lag": -12, "start": 40, "end": 290 },     // optional, samples of the original recording
//!           "scale": [1.0, 1.0, 700.0, 1.0, 1.0, 1.0] }           // optional, per-channel divisors
//!       ] }
//!   ]
//! }
//! ```
//!
//! `sample_rate_hz` is the rate of the stored (resampled) data; each motion has its own `length` (samples) and
//! the mean original duration of its repetitions (`mean_duration_s`, the mean of the repetitions'
//! `duration_s` when every repetition gives one). `recut.lag` is the cross-correlation lag and `start`/`end`
//! (end exclusive) the cut, all in samples of the original recording.
//!
//! # Checksum
//!
//! `checksum.value` is the XXH64 hash (seed 0, written as 16 lower-case hex digits) of the bytes of every
//! motion's tensors concatenated in motion order — `motion/0`, then `reference/0` when present, `motion/1`,
//! `reference/1`, … — whatever their order in the file.
//! XXH64 is a published, stable algorithm (unlike `std`'s `DefaultHasher`), runs at memory speed, and is
//! available in Python as `xxhash.xxh64`. It guards the tensor data only; the metadata is guarded by its JSON
//! parse and the shape checks. [`Database::open`] verifies it; [`Database::open_with`] with
//! [`OpenOptions::verify_checksum`] `= false` skips it (and the full read of the file it costs).
//!
//! # Alignment and zero-copy
//!
//! safetensors 0.8 pads its JSON header to a multiple of 8 bytes, so the data section starts 8-byte aligned
//! within the file (and therefore within the page-aligned mapping); tensors are packed back to back, and since
//! every tensor here is `f32`, each starts 4-byte aligned. [`Database::open`] still checks: a block written by
//! another tool at a misaligned offset (or any block on a big-endian host) is copied once into memory, and
//! [`MotionView::zero_copy`] says so. The database as a whole is never copied on open.
//!
//! # Reading from Python
//!
//! ```python
//! from safetensors.numpy import load_file; motions = load_file("db.safetensors")  # {"motion/0": (reps, channels, length) float32, ...}
//! ```
//!
//! and the metadata:
//!
//! ```python
//! import json; from safetensors import safe_open; meta = json.loads(safe_open("db.safetensors", "np").metadata()["dynid"])
//! ```
//!
//! # Example
//!
//! ```
//! use dynid::recognition::database::{Database, DatabaseBuilder, RepetitionMeta};
//! let dir = std::env::temp_dir().join(format!("dynid-doc-db-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("db.safetensors");
//!
//! let mut b = DatabaseBuilder::new(vec!["Fz".into()], 100.0, serde_json::json!({ "normalise": "body weight" }))?;
//! let squat = b.add_motion("S1", "squat", 4)?;
//! b.add_repetition(squat, RepetitionMeta::new("P01", 1, "P01/squat_1.csv"), &[1.0, 2.0, 3.0, 4.0])?;
//! b.write(&path)?;
//!
//! let db = Database::open(&path)?;
//! let m = db.motion(0);
//! assert_eq!((m.motion, m.n_repetitions, m.length), ("squat", 1, 4));
//! assert_eq!(m.data, &[1.0, 2.0, 3.0, 4.0]);
//! # std::fs::remove_dir_all(&dir).unwrap();
//! # Ok::<(), dynid::Error>(())
//! ```

use crate::{Error, Result};
use safetensors::tensor::{Dtype, SafeTensorError, SafeTensors, View};
use serde_json::{Map, Value, json};
use std::borrow::Cow;
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The `format` string of a dynid motion database.
pub const FORMAT: &str = "dynid-motion-database";
/// The newest format version this build reads and the one it writes.
pub const VERSION: u64 = 1;
/// The safetensors `__metadata__` key holding the JSON document.
pub const METADATA_KEY: &str = "dynid";

// ---------------------------------------------------------------------------------------------------------------
// Metadata types
// ---------------------------------------------------------------------------------------------------------------

/// How a repetition was cut out of its original recording, in samples of that recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Recut {
    /// Cross-correlation lag against the reference repetition, samples (may be negative).
    pub lag: i64,
    /// First sample kept.
    pub start: u64,
    /// One past the last sample kept (`end > start`).
    pub end: u64,
}

/// What the database records about one repetition besides its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct RepetitionMeta {
    /// Subject identifier.
    pub subject: String,
    /// Repetition number, as the source numbers it.
    pub repetition: u32,
    /// Where the recording came from (a file name, a simulation seed, …); free text.
    pub source: String,
    /// Original duration of the repetition, seconds (before resampling).
    pub duration_s: Option<f64>,
    /// Time of the recording's first sample, seconds, on the clock of its trajectory (the recut's sample indices
    /// count from it).
    pub start_time_s: Option<f64>,
    /// The repetition's trajectory CSV, relative to the database file, `/`-separated.
    pub trajectory: Option<String>,
    /// How the repetition was re-cut.
    pub recut: Option<Recut>,
    /// Per-channel normalisation divisors (one per channel).
    pub scale: Option<Vec<f64>>,
}

impl RepetitionMeta {
    /// A repetition with only its identity; set the optional fields directly.
    pub fn new(subject: impl Into<String>, repetition: u32, source: impl Into<String>) -> Self {
        RepetitionMeta {
            subject: subject.into(),
            repetition,
            source: source.into(),
            duration_s: None,
            start_time_s: None,
            trajectory: None,
            recut: None,
            scale: None,
        }
    }

    fn label(&self) -> String {
        format!("subject {} repetition {}", self.subject, self.repetition)
    }

    fn to_json(&self) -> Value {
        let mut o = Map::new();
        o.insert("subject".into(), json!(self.subject));
        o.insert("repetition".into(), json!(self.repetition));
        o.insert("source".into(), json!(self.source));
        if let Some(d) = self.duration_s {
            o.insert("duration_s".into(), json!(d));
        }
        if let Some(t) = self.start_time_s {
            o.insert("start_time_s".into(), json!(t));
        }
        if let Some(t) = &self.trajectory {
            o.insert("trajectory".into(), json!(t));
        }
        if let Some(r) = &self.recut {
            o.insert("recut".into(), json!({ "lag": r.lag, "start": r.start, "end": r.end }));
        }
        if let Some(s) = &self.scale {
            o.insert("scale".into(), json!(s));
        }
        Value::Object(o)
    }
}

/// The model a database was built for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelInfo {
    /// The model's name.
    pub name: String,
    /// A fingerprint of the model (its parameters), so that a stale database can be detected.
    pub fingerprint: String,
}

/// Identifies a motion inside a [`DatabaseBuilder`]; its [`index`](MotionId::index) is the motion's index in the
/// written file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct MotionId(usize);

impl MotionId {
    /// The motion's index (`k` in `motion/<k>`).
    pub fn index(self) -> usize {
        self.0
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Builder
// ---------------------------------------------------------------------------------------------------------------

#[derive(Debug)]
struct BuilderMotion {
    series: String,
    motion: String,
    length: usize,
    reference_repetition: usize,
    repetitions: Vec<RepetitionMeta>,
    /// `[repetition][channel][sample]`.
    data: Vec<f32>,
    reference: Option<ReferenceRecording>,
}

/// The raw (not re-cut, not resampled, not normalised) recording of a motion's reference repetition, which
/// queries are re-cut against. `data` is `[channel][sample]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceRecording {
    /// Sample rate of the recording, Hz.
    pub sample_rate_hz: f64,
    /// Samples per channel.
    pub n_samples: usize,
    /// `[channel][sample]`, `n_channels × n_samples` values.
    pub data: Vec<f32>,
}

impl ReferenceRecording {
    /// The recording as `samples × channels` f64 (the layout of [`crate::recognition::preprocess`]).
    pub fn to_matrix(&self) -> nalgebra::DMatrix<f64> {
        let nch = self.data.len() / self.n_samples.max(1);
        nalgebra::DMatrix::from_fn(self.n_samples, nch, |s, c| f64::from(self.data[c * self.n_samples + s]))
    }
}

/// Collects motions and their repetitions, then writes the database file atomically.
#[derive(Debug)]
pub struct DatabaseBuilder {
    channels: Vec<String>,
    sample_rate_hz: f64,
    preprocessing: Value,
    model: Option<ModelInfo>,
    conventions: String,
    motions: Vec<BuilderMotion>,
}

impl DatabaseBuilder {
    /// Starts a database with the given channel names (fixed for every repetition), the sample rate of the stored
    /// (preprocessed, resampled) data, and a JSON object describing the preprocessing.
    pub fn new(channels: Vec<String>, sample_rate_hz: f64, preprocessing: Value) -> Result<Self> {
        if channels.is_empty() {
            return Err(Error::invalid("database channels", "at least one channel is required"));
        }
        for (i, c) in channels.iter().enumerate() {
            if c.is_empty() {
                return Err(Error::invalid("database channels", format!("channel {i} has an empty name")));
            }
            if channels[..i].contains(c) {
                return Err(Error::invalid("database channels", format!("channel name `{c}` appears twice")));
            }
        }
        if !(sample_rate_hz > 0.0) || !sample_rate_hz.is_finite() {
            return Err(Error::invalid(
                "database sample_rate_hz",
                format!("must be finite and > 0, got {sample_rate_hz}"),
            ));
        }
        if !preprocessing.is_object() {
            return Err(Error::invalid("database preprocessing", "must be a JSON object"));
        }
        Ok(DatabaseBuilder {
            channels,
            sample_rate_hz,
            preprocessing,
            model: None,
            conventions: String::new(),
            motions: Vec::new(),
        })
    }

    /// Records the model the database was built for.
    pub fn model(&mut self, name: impl Into<String>, fingerprint: impl Into<String>) -> &mut Self {
        self.model = Some(ModelInfo { name: name.into(), fingerprint: fingerprint.into() });
        self
    }

    /// Records the conventions of the stored channels (free text, e.g. "plate channels as measured, plate frame").
    pub fn conventions(&mut self, text: impl Into<String>) -> &mut Self {
        self.conventions = text.into();
        self
    }

    /// Adds a motion whose repetitions all have `length` samples per channel.
    pub fn add_motion(
        &mut self,
        series: impl Into<String>,
        motion: impl Into<String>,
        length: usize,
    ) -> Result<MotionId> {
        let (series, motion) = (series.into(), motion.into());
        if length == 0 {
            return Err(Error::invalid(format!("motion {motion} (series {series})"), "length must be > 0"));
        }
        self.motions.push(BuilderMotion {
            series,
            motion,
            length,
            reference_repetition: 0,
            repetitions: Vec::new(),
            data: Vec::new(),
            reference: None,
        });
        Ok(MotionId(self.motions.len() - 1))
    }

    /// Chooses which repetition (index within the motion, in insertion order) is the motion's reference; 0 unless
    /// set. Checked when the database is written.
    pub fn reference_repetition(&mut self, motion: MotionId, index: usize) -> Result<()> {
        self.motion_mut(motion)?.reference_repetition = index;
        Ok(())
    }

    /// Stores the raw recording of `motion`'s reference repetition (`samples × channels`, at `sample_rate_hz`), so
    /// that queries can be re-cut against it (report 4.1.2). Written as tensor `reference/<k>`, f32
    /// `[channel][sample]`.
    pub fn reference_recording(
        &mut self,
        motion: MotionId,
        recording: &nalgebra::DMatrix<f64>,
        sample_rate_hz: f64,
    ) -> Result<()> {
        let nch = self.channels.len();
        let m = self.motion_mut(motion)?;
        let what = format!("motion {} (series {}): reference recording", m.motion, m.series);
        if recording.ncols() != nch {
            return Err(Error::shape(format!("{what}: channels"), nch, recording.ncols()));
        }
        if recording.nrows() < 2 {
            return Err(Error::invalid(what, format!("has {} samples, at least 2 are needed", recording.nrows())));
        }
        if !(sample_rate_hz > 0.0 && sample_rate_hz.is_finite()) {
            return Err(Error::invalid(what, format!("sample rate {sample_rate_hz} Hz must be finite and > 0")));
        }
        if let Some(i) = recording.iter().position(|v| !(v.is_finite() && v.abs() <= f64::from(f32::MAX))) {
            return Err(Error::invalid(what, format!("value {} at flat index {i} is not a finite f32", recording[i])));
        }
        let n = recording.nrows();
        let data = (0..nch).flat_map(|c| (0..n).map(move |s| recording[(s, c)] as f32)).collect();
        m.reference = Some(ReferenceRecording { sample_rate_hz, n_samples: n, data });
        Ok(())
    }

    /// Adds one repetition to `motion`. `data` is laid out `[channel][sample]` and holds `channels × length`
    /// finite values.
    pub fn add_repetition(&mut self, motion: MotionId, meta: RepetitionMeta, data: &[f32]) -> Result<()> {
        let channels = self.channels.clone();
        let m = self.motion_mut(motion)?;
        let what = format!("motion {} (series {}), {}", m.motion, m.series, meta.label());
        let expected = channels.len() * m.length;
        if data.len() != expected {
            return Err(Error::shape(
                format!("{what}: data [channel][sample]"),
                format!("{} values ({} channels × {} samples)", expected, channels.len(), m.length),
                format!("{} values", data.len()),
            ));
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                what,
                format!(
                    "value {} at index {i} (channel {}, sample {}) is not finite",
                    data[i],
                    channels[i / m.length],
                    i % m.length
                ),
            ));
        }
        if let Some(s) = &meta.scale {
            if s.len() != channels.len() {
                return Err(Error::shape(format!("{what}: scale"), channels.len(), s.len()));
            }
            if let Some(i) = s.iter().position(|v| !v.is_finite() || *v == 0.0) {
                return Err(Error::invalid(what, format!("scale[{i}] = {} must be finite and non-zero", s[i])));
            }
        }
        if let Some(d) = meta.duration_s
            && (!(d > 0.0) || !d.is_finite())
        {
            return Err(Error::invalid(what, format!("duration_s must be finite and > 0, got {d}")));
        }
        if let Some(r) = &meta.recut
            && r.end <= r.start
        {
            return Err(Error::invalid(what, format!("recut end {} must exceed start {}", r.end, r.start)));
        }
        if let Some(t) = &meta.trajectory
            && (t.is_empty() || Path::new(t).is_absolute() || t.starts_with('/') || t.starts_with('\\'))
        {
            return Err(Error::invalid(what, format!("trajectory path `{t}` must be relative to the database file")));
        }
        m.data.extend_from_slice(data);
        m.repetitions.push(meta);
        Ok(())
    }

    fn motion_mut(&mut self, id: MotionId) -> Result<&mut BuilderMotion> {
        let n = self.motions.len();
        self.motions
            .get_mut(id.0)
            .ok_or_else(|| Error::invalid("motion id", format!("{} does not exist ({n} motions)", id.0)))
    }

    /// Writes the database to `path` atomically (temporary file in the same directory, fsync, rename): on failure
    /// neither `path` nor a temporary file is left behind. Refuses an empty database, a motion without
    /// repetitions and a reference repetition out of range.
    ///
    /// The file is assembled in memory before it is written (about the size of the data once more).
    pub fn write(&self, path: &Path) -> Result<()> {
        let bytes = self.to_bytes()?;
        crate::io::write_atomic(path, &bytes)
    }

    /// The complete file, as [`write`](Self::write) would write it.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        if self.motions.is_empty() {
            return Err(Error::invalid("motion database", "has no motions: refusing to write an empty database"));
        }
        let nch = self.channels.len();
        let mut hasher = Xxh64::new(0);
        let mut tensors = Vec::with_capacity(self.motions.len());
        let mut motions_json = Vec::with_capacity(self.motions.len());
        for (k, m) in self.motions.iter().enumerate() {
            let what = format!("motion {} (series {}, index {k})", m.motion, m.series);
            if m.repetitions.is_empty() {
                return Err(Error::invalid(what, "has no repetitions: refusing to write it"));
            }
            if m.reference_repetition >= m.repetitions.len() {
                return Err(Error::invalid(
                    what,
                    format!(
                        "reference repetition {} does not exist ({} repetitions)",
                        m.reference_repetition,
                        m.repetitions.len()
                    ),
                ));
            }
            let bytes = f32_to_le_bytes(&m.data);
            hasher.update(&bytes);
            let name = tensor_name(k);
            let durations: Option<Vec<f64>> = m.repetitions.iter().map(|r| r.duration_s).collect();
            let mut mo = Map::new();
            mo.insert("series".into(), json!(m.series));
            mo.insert("motion".into(), json!(m.motion));
            mo.insert("tensor".into(), json!(name));
            mo.insert("length".into(), json!(m.length));
            mo.insert("n_repetitions".into(), json!(m.repetitions.len()));
            if let Some(d) = durations {
                mo.insert("mean_duration_s".into(), json!(d.iter().sum::<f64>() / d.len() as f64));
            }
            mo.insert("reference_repetition".into(), json!(m.reference_repetition));
            mo.insert("repetitions".into(), Value::Array(m.repetitions.iter().map(RepetitionMeta::to_json).collect()));
            tensors.push((name, F32Block { shape: vec![m.repetitions.len(), nch, m.length], bytes }));
            if let Some(r) = &m.reference {
                let bytes = f32_to_le_bytes(&r.data);
                hasher.update(&bytes);
                let name = reference_tensor_name(k);
                mo.insert(
                    "reference".into(),
                    json!({ "tensor": name, "n_samples": r.n_samples, "sample_rate_hz": r.sample_rate_hz }),
                );
                tensors.push((name, F32Block { shape: vec![nch, r.n_samples], bytes }));
            }
            motions_json.push(Value::Object(mo));
        }
        let doc = json!({
            "format": FORMAT,
            "version": VERSION,
            "channels": self.channels,
            "sample_rate_hz": self.sample_rate_hz,
            "model": self.model.as_ref().map(|m| json!({ "name": m.name, "fingerprint": m.fingerprint })),
            "conventions": self.conventions,
            "preprocessing": self.preprocessing,
            "layout": "motion/<k>: f32 little-endian [repetition][channel][sample]",
            "checksum": { "algorithm": "xxh64", "seed": 0, "value": format!("{:016x}", hasher.digest()) },
            "motions": motions_json,
        });
        let meta = HashMap::from([(METADATA_KEY.to_string(), doc.to_string())]);
        safetensors::tensor::serialize(tensors, Some(meta))
            .map_err(|e| Error::invalid("motion database", format!("safetensors serialisation failed: {e}")))
    }
}

fn tensor_name(k: usize) -> String {
    format!("motion/{k}")
}

fn reference_tensor_name(k: usize) -> String {
    format!("reference/{k}")
}

fn f32_to_le_bytes(data: &[f32]) -> Cow<'_, [u8]> {
    if cfg!(target_endian = "little") {
        Cow::Borrowed(bytemuck::cast_slice(data))
    } else {
        Cow::Owned(data.iter().flat_map(|v| v.to_le_bytes()).collect())
    }
}

struct F32Block<'a> {
    shape: Vec<usize>,
    bytes: Cow<'a, [u8]>,
}

impl View for F32Block<'_> {
    fn dtype(&self) -> Dtype {
        Dtype::F32
    }
    fn shape(&self) -> &[usize] {
        &self.shape
    }
    fn data(&self) -> Cow<'_, [u8]> {
        Cow::Borrowed(&self.bytes)
    }
    fn data_len(&self) -> usize {
        self.bytes.len()
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Reader
// ---------------------------------------------------------------------------------------------------------------

/// Options of [`Database::open_with`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OpenOptions {
    /// Verify the XXH64 checksum of the tensor data (reads the whole file once). Default `true`; `false` opens a
    /// large database in constant time, trusting its data.
    pub verify_checksum: bool,
}

impl Default for OpenOptions {
    fn default() -> Self {
        OpenOptions { verify_checksum: true }
    }
}

#[derive(Debug)]
enum Block {
    /// Byte range inside the mapping; 4-byte aligned, little-endian host.
    Mapped(Range<usize>),
    /// Copied once at open (misaligned or big-endian host).
    Owned(Vec<f32>),
}

#[derive(Debug)]
struct StoredMotion {
    series: String,
    motion: String,
    length: usize,
    mean_duration_s: Option<f64>,
    reference_repetition: usize,
    repetitions: Vec<RepetitionMeta>,
    block: Block,
    /// The raw reference recording, copied at open (small: one repetition).
    reference: Option<ReferenceRecording>,
}

/// One motion of an open [`Database`].
#[derive(Debug, Clone, Copy)]
pub struct MotionView<'a> {
    /// Series the motion belongs to.
    pub series: &'a str,
    /// The motion's name.
    pub motion: &'a str,
    /// Samples per channel of every repetition.
    pub length: usize,
    /// Number of repetitions.
    pub n_repetitions: usize,
    /// Number of channels (the database's).
    pub n_channels: usize,
    /// Mean original duration of the repetitions, seconds, when recorded.
    pub mean_duration_s: Option<f64>,
    /// Index of the reference repetition.
    pub reference_repetition: usize,
    /// The block `[repetition][channel][sample]`, `n_repetitions × n_channels × length` values.
    pub data: &'a [f32],
    /// The repetitions' metadata, in block order.
    pub repetitions: &'a [RepetitionMeta],
    /// `true` when `data` points into the file mapping (no copy was made).
    pub zero_copy: bool,
    /// The raw recording of the reference repetition, when the database stores it (queries are re-cut against
    /// it).
    pub reference: Option<&'a ReferenceRecording>,
}

impl<'a> MotionView<'a> {
    /// The samples of repetition `r`, `[channel][sample]`.
    pub fn repetition(&self, r: usize) -> &'a [f32] {
        let n = self.n_channels * self.length;
        &self.data[r * n..(r + 1) * n]
    }

    /// The samples of channel `c` of repetition `r`.
    pub fn channel(&self, r: usize, c: usize) -> &'a [f32] {
        &self.repetition(r)[c * self.length..(c + 1) * self.length]
    }
}

/// A motion database opened from its file. The file is memory-mapped: it must not be modified while the
/// `Database` is alive (write a new file and rename it over, as [`DatabaseBuilder::write`] does).
#[derive(Debug)]
pub struct Database {
    path: PathBuf,
    map: memmap2::Mmap,
    metadata: Value,
    channels: Vec<String>,
    sample_rate_hz: f64,
    model: Option<ModelInfo>,
    motions: Vec<StoredMotion>,
}

impl Database {
    /// Opens and validates a database file, verifying its checksum.
    pub fn open(path: impl AsRef<Path>) -> Result<Database> {
        Self::open_with(path, OpenOptions::default())
    }

    /// Opens and validates a database file. Every failure names the file and what is wrong with it.
    pub fn open_with(path: impl AsRef<Path>, options: OpenOptions) -> Result<Database> {
        let path = path.as_ref();
        let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
        let bad = |message: String| Error::invalid(format!("motion database {}", path.display()), message);
        if len == 0 {
            return Err(bad("the file is empty (0 bytes): not a safetensors motion database".into()));
        }
        if len < 8 {
            return Err(bad(format!(
                "the file is {len} bytes, too short for a safetensors header: not a motion database"
            )));
        }
        // SAFETY: the mapping is read-only; the documented contract is that the file is not modified while the
        // database is open (dynid itself only ever replaces database files by rename).
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| Error::io(path, e))?;

        let (header_len, st_meta) = match SafeTensors::read_metadata(&map) {
            Ok(x) => x,
            Err(SafeTensorError::MetadataIncompleteBuffer) => {
                let expected = expected_file_size(&map);
                let message = match expected {
                    Some(e) if e > len => {
                        format!("the file is truncated: {len} bytes, but its safetensors header describes {e} bytes")
                    }
                    Some(e) => format!("the file has {} trailing bytes beyond the {e} its header describes", len - e),
                    None => format!("the file size ({len} bytes) does not match its safetensors header"),
                };
                return Err(bad(message));
            }
            Err(SafeTensorError::InvalidHeaderLength | SafeTensorError::HeaderTooLarge) => {
                let n = u64::from_le_bytes(map[..8].try_into().expect("8 bytes"));
                return Err(bad(format!(
                    "not a safetensors file, or truncated: its header length field says {n} bytes but the file is \
                     {len} bytes"
                )));
            }
            Err(e) => return Err(bad(format!("not a valid safetensors file: {e}"))),
        };
        let data_start = 8 + header_len;

        let doc_str = st_meta.metadata().as_ref().and_then(|m| m.get(METADATA_KEY)).ok_or_else(|| {
            bad(format!("the safetensors metadata has no `{METADATA_KEY}` entry: not a dynid motion database"))
        })?;
        let metadata: Value = serde_json::from_str(doc_str)
            .map_err(|e| bad(format!("the `{METADATA_KEY}` metadata is not valid JSON: {e}")))?;
        let doc = Doc { bad: &bad };

        match metadata.get("format").and_then(Value::as_str) {
            Some(FORMAT) => {}
            Some(other) => return Err(bad(format!("format is `{other}`, expected `{FORMAT}`"))),
            None => return Err(bad(format!("the metadata has no `format` string (expected `{FORMAT}`)"))),
        }
        let version = doc.u64_at(&metadata, "version", "")?;
        if version > VERSION {
            return Err(bad(format!(
                "format version {version} was written by a newer dynid; this build reads versions up to {VERSION}"
            )));
        }
        if version == 0 {
            return Err(bad("format version 0 is not a valid version".into()));
        }

        let channels: Vec<String> = doc
            .array_at(&metadata, "channels", "")?
            .iter()
            .enumerate()
            .map(|(i, c)| c.as_str().map(str::to_owned).ok_or_else(|| bad(format!("channels[{i}] is not a string"))))
            .collect::<Result<_>>()?;
        if channels.is_empty() {
            return Err(bad("the metadata lists no channels".into()));
        }
        let nch = channels.len();
        let sample_rate_hz = doc.f64_at(&metadata, "sample_rate_hz", "")?;
        if !(sample_rate_hz > 0.0) {
            return Err(bad(format!("sample_rate_hz is {sample_rate_hz}, must be > 0")));
        }
        let model = match metadata.get("model") {
            None | Some(Value::Null) => None,
            Some(m) => Some(ModelInfo {
                name: doc.str_at(m, "name", "model.")?.to_owned(),
                fingerprint: doc.str_at(m, "fingerprint", "model.")?.to_owned(),
            }),
        };
        let checksum = metadata.get("checksum").ok_or_else(|| bad("the metadata has no `checksum`".into()))?;
        let algorithm = doc.str_at(checksum, "algorithm", "checksum.")?;
        if algorithm != "xxh64" {
            return Err(bad(format!("checksum algorithm `{algorithm}` is not supported (expected `xxh64`)")));
        }
        let seed = doc.u64_at(checksum, "seed", "checksum.")?;
        let value_hex = doc.str_at(checksum, "value", "checksum.")?;
        let expected_hash = u64::from_str_radix(value_hex, 16)
            .map_err(|_| bad(format!("checksum.value `{value_hex}` is not a hexadecimal 64-bit number")))?;

        let motions_json = doc.array_at(&metadata, "motions", "")?;
        if motions_json.is_empty() {
            return Err(bad("the metadata lists no motions".into()));
        }
        let mut described = std::collections::HashSet::new();
        let mut hasher = Xxh64::new(seed);
        let mut motions = Vec::with_capacity(motions_json.len());
        for (k, mj) in motions_json.iter().enumerate() {
            let ctx = format!("motions[{k}].");
            let series = doc.str_at(mj, "series", &ctx)?.to_owned();
            let motion = doc.str_at(mj, "motion", &ctx)?.to_owned();
            let length = doc.usize_at(mj, "length", &ctx)?;
            let tensor = match mj.get("tensor") {
                None => tensor_name(k),
                Some(_) => doc.str_at(mj, "tensor", &ctx)?.to_owned(),
            };
            let reps_json = doc.array_at(mj, "repetitions", &ctx)?;
            let repetitions = reps_json
                .iter()
                .enumerate()
                .map(|(r, rj)| doc.repetition(rj, &format!("{ctx}repetitions[{r}].")))
                .collect::<Result<Vec<_>>>()?;
            let n_reps = repetitions.len();
            let what = format!("motion {k} ({motion}, series {series})");
            if n_reps == 0 {
                return Err(bad(format!("{what} has no repetitions")));
            }
            if let Some(n) = mj.get("n_repetitions")
                && n.as_u64() != Some(n_reps as u64)
            {
                return Err(bad(format!("{what}: n_repetitions is {n} but {n_reps} repetitions are listed")));
            }
            if let Some((r, s)) = repetitions
                .iter()
                .enumerate()
                .find_map(|(r, rep)| rep.scale.as_ref().filter(|s| s.len() != nch).map(|s| (r, s.len())))
            {
                return Err(bad(format!("{what}: repetition {r} has {s} scale divisors for {nch} channels")));
            }
            let reference_repetition = match mj.get("reference_repetition") {
                None => 0,
                Some(_) => doc.usize_at(mj, "reference_repetition", &ctx)?,
            };
            if reference_repetition >= n_reps {
                return Err(bad(format!(
                    "{what}: reference_repetition {reference_repetition} does not exist ({n_reps} repetitions)"
                )));
            }
            let mean_duration_s = match mj.get("mean_duration_s") {
                None | Some(Value::Null) => None,
                Some(_) => Some(doc.f64_at(mj, "mean_duration_s", &ctx)?),
            };

            let info = st_meta
                .info(&tensor)
                .ok_or_else(|| bad(format!("{what}: tensor `{tensor}` is missing from the file")))?;
            if !described.insert(tensor.clone()) {
                return Err(bad(format!("{what}: tensor `{tensor}` is described twice")));
            }
            if info.dtype != Dtype::F32 {
                return Err(bad(format!("{what}: tensor `{tensor}` has dtype {:?}, expected F32", info.dtype)));
            }
            let shape = [n_reps, nch, length];
            if info.shape != shape {
                return Err(bad(format!(
                    "{what}: tensor `{tensor}` has shape {:?}, the metadata says {shape:?} \
                     ([repetitions, channels, length])",
                    info.shape
                )));
            }
            let range = data_start + info.data_offsets.0..data_start + info.data_offsets.1;
            let bytes = &map[range.clone()];
            if options.verify_checksum {
                hasher.update(bytes);
            }
            let block = if cfg!(target_endian = "little") && bytemuck::try_cast_slice::<u8, f32>(bytes).is_ok() {
                Block::Mapped(range)
            } else {
                Block::Owned(
                    bytes.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect(),
                )
            };
            let reference = match mj.get("reference").filter(|v| !v.is_null()) {
                None => None,
                Some(rj) => {
                    let c = format!("{ctx}reference.");
                    let tensor = doc.str_at(rj, "tensor", &c)?.to_owned();
                    let n_samples = doc.usize_at(rj, "n_samples", &c)?;
                    let sample_rate_hz = doc.f64_at(rj, "sample_rate_hz", &c)?;
                    if !(sample_rate_hz > 0.0) || n_samples < 2 {
                        return Err(bad(format!(
                            "{what}: reference has {n_samples} samples at {sample_rate_hz} Hz (at least 2 samples \
                             at a positive rate are required)"
                        )));
                    }
                    let info = st_meta
                        .info(&tensor)
                        .ok_or_else(|| bad(format!("{what}: reference tensor `{tensor}` is missing from the file")))?;
                    if !described.insert(tensor.clone()) {
                        return Err(bad(format!("{what}: tensor `{tensor}` is described twice")));
                    }
                    if info.dtype != Dtype::F32 || info.shape != [nch, n_samples] {
                        return Err(bad(format!(
                            "{what}: reference tensor `{tensor}` is {:?} {:?}, the metadata says F32 {:?} \
                             ([channels, samples])",
                            info.dtype,
                            info.shape,
                            [nch, n_samples]
                        )));
                    }
                    let bytes = &map[data_start + info.data_offsets.0..data_start + info.data_offsets.1];
                    if options.verify_checksum {
                        hasher.update(bytes);
                    }
                    let data: Vec<f32> =
                        bytes.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes"))).collect();
                    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
                        return Err(bad(format!("{what}: reference value {i} is {} (must be finite)", data[i])));
                    }
                    Some(ReferenceRecording { sample_rate_hz, n_samples, data })
                }
            };
            motions.push(StoredMotion {
                series,
                motion,
                length,
                mean_duration_s,
                reference_repetition,
                repetitions,
                block,
                reference,
            });
        }
        if let Some(extra) = st_meta.offset_keys().into_iter().find(|n| !described.contains(n)) {
            return Err(bad(format!("tensor `{extra}` is not described by the metadata")));
        }
        if options.verify_checksum {
            let found = hasher.digest();
            if found != expected_hash {
                return Err(bad(format!(
                    "checksum mismatch: the tensor data hashes to {found:016x} (xxh64), the metadata says \
                     {expected_hash:016x}: the file is corrupted or was altered"
                )));
            }
        }
        Ok(Database { path: path.to_owned(), map, metadata, channels, sample_rate_hz, model, motions })
    }

    /// The file this database was opened from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Channel names, in storage order.
    pub fn channels(&self) -> &[String] {
        &self.channels
    }

    /// Sample rate of the stored (resampled) data, Hz.
    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }

    /// Number of motions.
    pub fn n_motions(&self) -> usize {
        self.motions.len()
    }

    /// Total number of repetitions over all motions.
    pub fn n_repetitions(&self) -> usize {
        self.motions.iter().map(|m| m.repetitions.len()).sum()
    }

    /// The model the database was built for, when recorded.
    pub fn model(&self) -> Option<&ModelInfo> {
        self.model.as_ref()
    }

    /// The whole JSON metadata document (see the module docs), including `preprocessing` and `conventions`.
    pub fn metadata(&self) -> &Value {
        &self.metadata
    }

    /// The caller's preprocessing description.
    pub fn preprocessing(&self) -> &Value {
        &self.metadata["preprocessing"]
    }

    /// Writes this database to `path` (atomically; it may be this database's own file: the new bytes are built
    /// before anything is written) with its metadata's `key` set to `value` — every tensor byte for byte as it
    /// is, so the checksum stands. Used by `dynid db tune` to store the tuning (`tuning`). The open database
    /// keeps its mapping of the old file; open the new one to read it.
    ///
    /// # Errors
    /// A key that the format owns (`format`, `version`, `channels`, `sample_rate_hz`, `checksum`, `motions`,
    /// `layout`); a file that is no longer a safetensors file; the write's.
    pub fn write_with_metadata(&self, key: &str, value: Value, path: &Path) -> Result<()> {
        const OWNED: [&str; 7] = ["format", "version", "channels", "sample_rate_hz", "checksum", "motions", "layout"];
        if OWNED.contains(&key) {
            return Err(Error::invalid("motion database metadata", format!("{key} belongs to the format")));
        }
        let st = SafeTensors::deserialize(&self.map)
            .map_err(|e| Error::invalid(self.path.display().to_string(), format!("not a safetensors file: {e}")))?;
        let mut doc = self.metadata.clone();
        doc[key] = value;
        let meta = HashMap::from([(METADATA_KEY.to_string(), doc.to_string())]);
        let tensors: Vec<(String, safetensors::tensor::TensorView<'_>)> = st.tensors();
        let bytes = safetensors::tensor::serialize(tensors, Some(meta))
            .map_err(|e| Error::invalid("motion database", format!("safetensors serialisation failed: {e}")))?;
        crate::fsutil::write_atomic(path, &bytes)
    }

    /// The bytes of the mapped file (for checking that motion data is zero-copy).
    pub fn file_bytes(&self) -> &[u8] {
        &self.map
    }

    /// Motion `k`. Panics when `k >= n_motions()`.
    pub fn motion(&self, k: usize) -> MotionView<'_> {
        let m = &self.motions[k];
        let (data, zero_copy): (&[f32], bool) = match &m.block {
            Block::Mapped(r) => (bytemuck::cast_slice(&self.map[r.clone()]), true),
            Block::Owned(v) => (v, false),
        };
        MotionView {
            series: &m.series,
            motion: &m.motion,
            length: m.length,
            n_repetitions: m.repetitions.len(),
            n_channels: self.channels.len(),
            mean_duration_s: m.mean_duration_s,
            reference_repetition: m.reference_repetition,
            data,
            repetitions: &m.repetitions,
            zero_copy,
            reference: m.reference.as_ref(),
        }
    }

    /// All motions, in index order.
    pub fn motions(&self) -> impl Iterator<Item = MotionView<'_>> + '_ {
        (0..self.n_motions()).map(|k| self.motion(k))
    }

    /// The trajectory CSV of repetition `r` of motion `k`, resolved against the database file's directory.
    pub fn trajectory_path(&self, k: usize, r: usize) -> Option<PathBuf> {
        let t = self.motions[k].repetitions[r].trajectory.as_ref()?;
        let dir = self.path.parent().unwrap_or(Path::new(""));
        Some(dir.join(t))
    }
}

/// The file size a safetensors header describes, when the header itself is readable.
fn expected_file_size(map: &[u8]) -> Option<u64> {
    let n = u64::from_le_bytes(map.get(..8)?.try_into().ok()?);
    let header = map.get(8..8usize.checked_add(usize::try_from(n).ok()?)?)?;
    let v: Value = serde_json::from_slice(header).ok()?;
    let end = v
        .as_object()?
        .iter()
        .filter(|(k, _)| *k != "__metadata__")
        .filter_map(|(_, t)| t.get("data_offsets")?.get(1)?.as_u64())
        .max()
        .unwrap_or(0);
    Some(8 + n + end)
}

/// Typed access to the JSON document with errors that name the file and the field.
struct Doc<'a, F: Fn(String) -> Error> {
    bad: &'a F,
}

impl<F: Fn(String) -> Error> Doc<'_, F> {
    fn field<'v>(&self, o: &'v Value, key: &str, ctx: &str) -> Result<&'v Value> {
        o.get(key).ok_or_else(|| (self.bad)(format!("the metadata has no `{ctx}{key}`")))
    }
    fn str_at<'v>(&self, o: &'v Value, key: &str, ctx: &str) -> Result<&'v str> {
        self.field(o, key, ctx)?.as_str().ok_or_else(|| (self.bad)(format!("`{ctx}{key}` is not a string")))
    }
    fn u64_at(&self, o: &Value, key: &str, ctx: &str) -> Result<u64> {
        self.field(o, key, ctx)?
            .as_u64()
            .ok_or_else(|| (self.bad)(format!("`{ctx}{key}` is not a non-negative integer")))
    }
    fn usize_at(&self, o: &Value, key: &str, ctx: &str) -> Result<usize> {
        usize::try_from(self.u64_at(o, key, ctx)?).map_err(|_| (self.bad)(format!("`{ctx}{key}` is too large")))
    }
    fn f64_at(&self, o: &Value, key: &str, ctx: &str) -> Result<f64> {
        self.field(o, key, ctx)?.as_f64().ok_or_else(|| (self.bad)(format!("`{ctx}{key}` is not a number")))
    }
    fn array_at<'v>(&self, o: &'v Value, key: &str, ctx: &str) -> Result<&'v Vec<Value>> {
        self.field(o, key, ctx)?.as_array().ok_or_else(|| (self.bad)(format!("`{ctx}{key}` is not an array")))
    }
    fn opt<'v>(o: &'v Value, key: &str) -> Option<&'v Value> {
        o.get(key).filter(|v| !v.is_null())
    }

    fn repetition(&self, rj: &Value, ctx: &str) -> Result<RepetitionMeta> {
        let repetition = u32::try_from(self.u64_at(rj, "repetition", ctx)?)
            .map_err(|_| (self.bad)(format!("`{ctx}repetition` does not fit in 32 bits")))?;
        let duration_s = match Self::opt(rj, "duration_s") {
            None => None,
            Some(_) => Some(self.f64_at(rj, "duration_s", ctx)?),
        };
        let start_time_s = match Self::opt(rj, "start_time_s") {
            None => None,
            Some(_) => Some(self.f64_at(rj, "start_time_s", ctx)?),
        };
        let trajectory = match Self::opt(rj, "trajectory") {
            None => None,
            Some(_) => Some(self.str_at(rj, "trajectory", ctx)?.to_owned()),
        };
        let recut = match Self::opt(rj, "recut") {
            None => None,
            Some(r) => {
                let c = format!("{ctx}recut.");
                let lag = self
                    .field(r, "lag", &c)?
                    .as_i64()
                    .ok_or_else(|| (self.bad)(format!("`{c}lag` is not an integer")))?;
                Some(Recut { lag, start: self.u64_at(r, "start", &c)?, end: self.u64_at(r, "end", &c)? })
            }
        };
        let scale = match Self::opt(rj, "scale") {
            None => None,
            Some(s) => Some(
                s.as_array()
                    .ok_or_else(|| (self.bad)(format!("`{ctx}scale` is not an array")))?
                    .iter()
                    .enumerate()
                    .map(|(i, x)| x.as_f64().ok_or_else(|| (self.bad)(format!("`{ctx}scale[{i}]` is not a number"))))
                    .collect::<Result<Vec<_>>>()?,
            ),
        };
        Ok(RepetitionMeta {
            subject: self.str_at(rj, "subject", ctx)?.to_owned(),
            repetition,
            source: self.str_at(rj, "source", ctx)?.to_owned(),
            duration_s,
            start_time_s,
            trajectory,
            recut,
            scale,
        })
    }
}

// ---------------------------------------------------------------------------------------------------------------
// XXH64 (https://github.com/Cyan4973/xxHash/blob/dev/doc/xxhash_spec.md), streaming
// ---------------------------------------------------------------------------------------------------------------

const P1: u64 = 0x9E37_79B1_85EB_CA87;
const P2: u64 = 0xC2B2_AE3D_27D4_EB4F;
const P3: u64 = 0x1656_67B1_9E37_79F9;
const P4: u64 = 0x85EB_CA77_C2B2_AE63;
const P5: u64 = 0x27D4_EB2F_1656_67C5;

/// Streaming XXH64: `update` any number of times, then `digest`. Equal to one-shot XXH64 of the concatenation.
#[derive(Debug, Clone)]
pub struct Xxh64 {
    seed: u64,
    acc: [u64; 4],
    buf: [u8; 32],
    buf_len: usize,
    total: u64,
}

fn xxh_round(acc: u64, lane: u64) -> u64 {
    acc.wrapping_add(lane.wrapping_mul(P2)).rotate_left(31).wrapping_mul(P1)
}

fn xxh_merge(h: u64, acc: u64) -> u64 {
    (h ^ xxh_round(0, acc)).wrapping_mul(P1).wrapping_add(P4)
}

fn read_u64(b: &[u8]) -> u64 {
    u64::from_le_bytes(b[..8].try_into().expect("8 bytes"))
}

impl Xxh64 {
    /// A hasher with the given seed (dynid databases use 0).
    pub fn new(seed: u64) -> Self {
        Xxh64 {
            seed,
            acc: [seed.wrapping_add(P1).wrapping_add(P2), seed.wrapping_add(P2), seed, seed.wrapping_sub(P1)],
            buf: [0; 32],
            buf_len: 0,
            total: 0,
        }
    }

    fn stripe(acc: &mut [u64; 4], s: &[u8]) {
        for (i, a) in acc.iter_mut().enumerate() {
            *a = xxh_round(*a, read_u64(&s[8 * i..]));
        }
    }

    /// Feeds bytes.
    pub fn update(&mut self, mut data: &[u8]) {
        self.total += data.len() as u64;
        if self.buf_len > 0 {
            let take = (32 - self.buf_len).min(data.len());
            self.buf[self.buf_len..self.buf_len + take].copy_from_slice(&data[..take]);
            self.buf_len += take;
            data = &data[take..];
            if self.buf_len < 32 {
                return;
            }
            let buf = self.buf;
            Self::stripe(&mut self.acc, &buf);
            self.buf_len = 0;
        }
        let mut chunks = data.chunks_exact(32);
        for s in &mut chunks {
            Self::stripe(&mut self.acc, s);
        }
        let rest = chunks.remainder();
        self.buf[..rest.len()].copy_from_slice(rest);
        self.buf_len = rest.len();
    }

    /// The hash of everything fed so far.
    pub fn digest(&self) -> u64 {
        let [a1, a2, a3, a4] = self.acc;
        let mut h = if self.total >= 32 {
            let mut h = a1.rotate_left(1).wrapping_add(a2.rotate_left(7)).wrapping_add(a3.rotate_left(12));
            h = h.wrapping_add(a4.rotate_left(18));
            for a in self.acc {
                h = xxh_merge(h, a);
            }
            h
        } else {
            self.seed.wrapping_add(P5)
        };
        h = h.wrapping_add(self.total);
        let mut rest = &self.buf[..self.buf_len];
        while rest.len() >= 8 {
            h ^= xxh_round(0, read_u64(rest));
            h = h.rotate_left(27).wrapping_mul(P1).wrapping_add(P4);
            rest = &rest[8..];
        }
        if rest.len() >= 4 {
            let k = u32::from_le_bytes(rest[..4].try_into().expect("4 bytes")) as u64;
            h ^= k.wrapping_mul(P1);
            h = h.rotate_left(23).wrapping_mul(P2).wrapping_add(P3);
            rest = &rest[4..];
        }
        for &b in rest {
            h ^= (b as u64).wrapping_mul(P5);
            h = h.rotate_left(11).wrapping_mul(P1);
        }
        h ^= h >> 33;
        h = h.wrapping_mul(P2);
        h ^= h >> 29;
        h = h.wrapping_mul(P3);
        h ^ (h >> 32)
    }

    /// One-shot XXH64.
    pub fn hash(seed: u64, data: &[u8]) -> u64 {
        let mut h = Xxh64::new(seed);
        h.update(data);
        h.digest()
    }
}

#[cfg(test)]
mod tests {
    use super::Xxh64;

    #[test]
    fn xxh64_reference_vectors() {
        // From the xxHash reference implementation (and Python's `xxhash.xxh64(...).intdigest()`).
        assert_eq!(Xxh64::hash(0, b""), 0xEF46_DB37_51D8_E999);
        assert_eq!(Xxh64::hash(0, b"a"), 0xD24E_C4F1_A98C_6E5B);
        assert_eq!(Xxh64::hash(0, b"abc"), 0x44BC_2CF5_AD77_0999);
    }

    #[test]
    fn xxh64_streaming_equals_one_shot() {
        let data: Vec<u8> = (0..1000u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
        for len in [0, 1, 3, 4, 7, 8, 31, 32, 33, 63, 64, 100, 1000] {
            let one = Xxh64::hash(7, &data[..len]);
            for split in [1, 5, 13, 32, 40] {
                let mut h = Xxh64::new(7);
                for c in data[..len].chunks(split) {
                    h.update(c);
                }
                assert_eq!(h.digest(), one, "len {len} split {split}");
            }
        }
    }
}
