//! Recordings and the report's preprocessing (4.1.2), shared by the database and the queries: each repetition
//! is re-cut against its motion's reference by cross-correlation (Algorithm 3), resampled by FFT to the motion's
//! mean length, and each channel is normalised by its maximum |value|.

use crate::signal::{ChannelSelection, Recut, normalize_columns, recut, recut_lag, resample_columns, trim};
use crate::{Error, Result};
use nalgebra::DMatrix;
use std::path::Path;

/// A multichannel time series: one row per sample, one column per channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    pub source: String,
    pub time: Vec<f64>,
    pub channels: Vec<String>,
    /// samples × channels.
    pub data: DMatrix<f64>,
}

impl Recording {
    /// Samples per second, from the time column (which must be uniform to 1e-6 relative).
    pub fn sample_rate(&self) -> Result<f64> {
        let n = self.time.len();
        if n < 2 {
            return Err(Error::invalid(format!("recording {}", self.source), "needs at least two samples"));
        }
        let dt = (self.time[n - 1] - self.time[0]) / (n - 1) as f64;
        if let Some(i) =
            (1..n).find(|&i| ((self.time[i] - self.time[i - 1]) - dt).abs() > 1e-6 * dt.abs().max(1e-300) + 1e-9)
        {
            return Err(Error::invalid(
                format!("recording {}", self.source),
                format!(
                    "the sample rate is not uniform: step {} s at sample {i} against a mean step of {dt} s",
                    self.time[i] - self.time[i - 1]
                ),
            ));
        }
        Ok(1.0 / dt)
    }
}

/// Reads a recording CSV (`time, <channel>...`). With `channels`, only those columns are read (in that order;
/// a missing one is an error naming it and the columns present); without, every column but `time`.
pub fn read_recording(path: &Path, channels: Option<&[String]>) -> Result<Recording> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_recording(&text, &name, channels)
}

/// [`read_recording`] on text.
pub fn parse_recording(text: &str, name: &str, channels: Option<&[String]>) -> Result<Recording> {
    let csv_err = |line: u64, column: &str, message: String| Error::Csv {
        file: name.to_string(),
        line,
        column: column.to_string(),
        message,
    };
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).flexible(false).from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| csv_err(1, "", e.to_string()))?
        .iter()
        .map(|s| s.trim_start_matches('\u{feff}').to_string())
        .collect();
    let time_col = header
        .iter()
        .position(|h| h == "time")
        .ok_or_else(|| csv_err(1, "time", format!("no `time` column; the header is {}", header.join(", "))))?;
    let wanted: Vec<String> = match channels {
        Some(c) => c.to_vec(),
        None => header.iter().filter(|h| *h != "time").cloned().collect(),
    };
    if wanted.is_empty() {
        return Err(csv_err(1, "", "no channel columns besides `time`".into()));
    }
    let cols: Vec<usize> = wanted
        .iter()
        .map(|w| {
            header
                .iter()
                .position(|h| h == w)
                .ok_or_else(|| csv_err(1, w, format!("missing channel column; the file has {}", header.join(", "))))
        })
        .collect::<Result<_>>()?;
    let mut time = Vec::new();
    let mut values: Vec<f64> = Vec::new();
    for (row, record) in reader.records().enumerate() {
        let line = row as u64 + 2;
        let record = record.map_err(|e| csv_err(line, "", e.to_string()))?;
        let parse = |c: usize| -> Result<f64> {
            let field = record.get(c).unwrap_or("");
            match field.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(csv_err(line, &header[c], format!("{field:?} is not a finite number"))),
            }
        };
        let t = parse(time_col)?;
        if let Some(&prev) = time.last()
            && !(t > prev)
        {
            return Err(csv_err(line, "time", format!("time {t} s does not increase (the row before has {prev} s)")));
        }
        time.push(t);
        for &c in &cols {
            values.push(parse(c)?);
        }
    }
    if time.is_empty() {
        return Err(csv_err(1, "", "the file has a header but no data rows".into()));
    }
    let n = time.len();
    let data = DMatrix::from_row_slice(n, cols.len(), &values);
    Ok(Recording { source: name.to_string(), time, channels: wanted, data })
}

/// How repetitions and queries are prepared.
#[derive(Clone, Debug, PartialEq)]
pub struct PreprocessOptions {
    /// Re-cut each repetition (and query) against the motion's reference by cross-correlation (report Algorithm
    /// 3). Off for recordings that are not cut around one repetition (fixed windows of an activity): the whole
    /// recording is kept, and only resampled and normalised.
    pub recut: bool,
    /// Channels the re-cutting correlates (the report used Fz, or all six).
    pub recut_channels: ChannelSelection,
    /// Divide each channel by its maximum |value| (report 4.1.2).
    pub normalize: bool,
}

impl Default for PreprocessOptions {
    fn default() -> Self {
        PreprocessOptions { recut: true, recut_channels: ChannelSelection::All, normalize: true }
    }
}

/// One preprocessed repetition or query: `length × channels`.
#[derive(Clone, Debug, PartialEq)]
pub struct Prepared {
    pub data: DMatrix<f64>,
    /// How it was re-cut against the reference (lag in samples of the original rate).
    pub recut: Recut,
    /// The normalisation divisors (1 where not normalised); all-zero channels keep 0 and are listed.
    pub scale: Vec<f64>,
    pub zero_channels: Vec<usize>,
}

fn finish(data: DMatrix<f64>, cut: Recut, length: usize, normalize: bool) -> Result<Prepared> {
    let part = data.rows(cut.start, cut.end - cut.start).into_owned();
    let mut resampled = resample_columns(&part, length)?;
    let (scale, zero_channels) = if normalize {
        let n = normalize_columns(&mut resampled)?;
        (n.scale, n.zero_columns)
    } else {
        (vec![1.0; resampled.ncols()], Vec::new())
    };
    Ok(Prepared { data: resampled, recut: cut, scale, zero_channels })
}

/// Prepares the repetitions of one motion: each is re-cut against `repetitions[reference]`, the motion's
/// length is the mean of the re-cut lengths (rounded), and each is resampled to it and normalised. Returns the
/// length and the prepared repetitions, in order.
pub fn prepare_motion(
    repetitions: &[DMatrix<f64>],
    reference: usize,
    options: &PreprocessOptions,
) -> Result<(usize, Vec<Prepared>)> {
    if repetitions.is_empty() {
        return Err(Error::invalid("motion", "has no repetitions"));
    }
    if reference >= repetitions.len() {
        return Err(Error::invalid(
            "reference repetition",
            format!("index {reference} but the motion has {} repetitions", repetitions.len()),
        ));
    }
    let channels = repetitions[0].ncols();
    if let Some(i) = repetitions.iter().position(|r| r.ncols() != channels) {
        return Err(Error::shape(format!("channels of repetition {i}"), channels, repetitions[i].ncols()));
    }
    let cuts: Vec<Recut> = repetitions
        .iter()
        .enumerate()
        .map(|(i, r)| {
            if i == reference || !options.recut {
                Ok(Recut { lag: 0, start: 0, end: r.nrows() })
            } else {
                recut(&repetitions[reference], r, &options.recut_channels)
            }
        })
        .collect::<Result<_>>()?;
    let mean = cuts.iter().map(|c| (c.end - c.start) as f64).sum::<f64>() / cuts.len() as f64;
    let length = (mean.round() as usize).max(2);
    let prepared = repetitions
        .iter()
        .zip(&cuts)
        .map(|(r, c)| finish(r.clone(), *c, length, options.normalize))
        .collect::<Result<_>>()?;
    Ok((length, prepared))
}

/// Prepares a query for comparison with one motion: re-cut against that motion's (raw) reference repetition,
/// resampled to the motion's length, normalised. A query of another length than the motion is thus compared
/// after resampling to it.
///
/// Unlike a database repetition, a query is compared with every motion, most of which it does not resemble;
/// when the correlation peak would remove half of the query or more, the query is compared uncut (lag
/// recorded, nothing removed) instead of failing.
pub fn prepare_query(
    query: &DMatrix<f64>,
    reference: &DMatrix<f64>,
    length: usize,
    options: &PreprocessOptions,
) -> Result<Prepared> {
    if query.ncols() != reference.ncols() {
        return Err(Error::shape("query channels", reference.ncols(), query.ncols()));
    }
    let n = query.nrows();
    if !options.recut {
        return finish(query.clone(), Recut { lag: 0, start: 0, end: n }, length, options.normalize);
    }
    let lag = recut_lag(reference, query, &options.recut_channels)?;
    let cut = if 2 * lag.unsigned_abs() >= n { Recut { lag, start: 0, end: n } } else { trim(lag, n) };
    finish(query.clone(), cut, length, options.normalize)
}

impl PreprocessOptions {
    /// The options as the JSON object stored in a database's `preprocessing` field:
    /// `{"recut": "xcorr" | "none", "recut_channels": "all" | {"one": c} | {"weights": [..]}, "resample": "fft",
    /// "normalize": true}`.
    pub fn to_json(&self) -> serde_json::Value {
        let channels = match &self.recut_channels {
            ChannelSelection::All => serde_json::json!("all"),
            ChannelSelection::One(c) => serde_json::json!({ "one": c }),
            ChannelSelection::Weights(w) => serde_json::json!({ "weights": w }),
        };
        serde_json::json!({
            "recut": if self.recut { "xcorr" } else { "none" },
            "recut_channels": channels,
            "resample": "fft",
            "normalize": self.normalize,
        })
    }

    /// Reads [`to_json`](Self::to_json)'s object back; `what` names the source in errors. Unknown `recut` or
    /// `resample` methods are errors (a database prepared in a way dynid does not know cannot be queried).
    pub fn from_json(value: &serde_json::Value, what: &str) -> Result<Self> {
        let bad = |m: String| Error::invalid(format!("{what}: preprocessing"), m);
        let recut = match value.get("recut").and_then(|v| v.as_str()) {
            Some("xcorr") => true,
            Some("none") => false,
            other => return Err(bad(format!("`recut` is {other:?}; this build knows \"xcorr\" and \"none\""))),
        };
        match value.get("resample").and_then(|v| v.as_str()) {
            Some("fft") => {}
            other => return Err(bad(format!("`resample` is {other:?}; this build only knows \"fft\""))),
        }
        let normalize =
            value.get("normalize").and_then(|v| v.as_bool()).ok_or_else(|| bad("`normalize` is not a bool".into()))?;
        let ch = value.get("recut_channels").ok_or_else(|| bad("no `recut_channels`".into()))?;
        let recut_channels = if ch.as_str() == Some("all") {
            ChannelSelection::All
        } else if let Some(c) = ch.get("one").and_then(|v| v.as_u64()) {
            ChannelSelection::One(c as usize)
        } else if let Some(w) = ch.get("weights").and_then(|v| v.as_array()) {
            ChannelSelection::Weights(
                w.iter()
                    .map(|x| x.as_f64().ok_or_else(|| bad("`recut_channels.weights` holds a non-number".into())))
                    .collect::<Result<_>>()?,
            )
        } else {
            return Err(bad(format!(
                "`recut_channels` is {ch}; expected \"all\", {{\"one\": c}} or {{\"weights\": [..]}}"
            )));
        };
        Ok(PreprocessOptions { recut, recut_channels, normalize })
    }
}

/// Resamples a `samples × channels` recording from `from_hz` to `to_hz` by the Fourier method (the length
/// becomes `round(n · to_hz / from_hz)`); returns it unchanged when the rates agree to 1e-9 relative.
pub fn convert_rate(data: &DMatrix<f64>, from_hz: f64, to_hz: f64) -> Result<DMatrix<f64>> {
    if !(from_hz > 0.0 && to_hz > 0.0 && from_hz.is_finite() && to_hz.is_finite()) {
        return Err(Error::invalid("sample rate conversion", format!("rates {from_hz} Hz → {to_hz} Hz must be > 0")));
    }
    if ((from_hz - to_hz) / to_hz).abs() < 1e-9 {
        return Ok(data.clone());
    }
    let n = ((data.nrows() as f64) * to_hz / from_hz).round() as usize;
    if n < 2 {
        return Err(Error::invalid(
            "sample rate conversion",
            format!("{} samples at {from_hz} Hz become {n} at {to_hz} Hz; at least 2 are needed", data.nrows()),
        ));
    }
    resample_columns(data, n)
}
