//! C3D files: a reader for the whole format (header, parameters, 3D points, analog channels, events, force plates
//! of TYPE 1–4) and a small writer (float points and analog data with TYPE-2 plates), written from the C3D.org
//! "C3D File Format User Guide".
//!
//! ## Units and frames of the outputs
//! - **Lengths are metres.** `POINT:UNITS` (`mm`, `cm`, `m`, also the truncated `mete` some exporters write;
//!   `mm` when absent) gives the factor; points, residuals, plate corners, plate origins and centres of pressure
//!   are converted with it. Moments are **N·m**: force-plate moment channels are taken to be in N·(`POINT:UNITS`),
//!   as the format requires and as ezc3d and BTK assume.
//! - **Points** are `[frame][point]` of `[x, y, z, residual]` in the lab frame, metres. A point whose residual
//!   word is negative (not seen by the cameras) reads `[NaN, NaN, NaN, -1.0]`.
//! - **Analog** data are `[sample][channel]`, scaled to physical units:
//!   `(raw − ANALOG:OFFSET[c]) × ANALOG:SCALE[c] × ANALOG:GEN_SCALE` (raw read unsigned when `ANALOG:FORMAT` is
//!   `UNSIGNED`), `ANALOG:RATE` samples per second, `samples_per_frame` samples per point frame.
//! - **Time** 0 is the first frame of the capture (frame number 1): the first stored frame `first_frame` is at
//!   `(first_frame − 1) / point_rate` seconds, and analog sample `i` is at that time plus `i / analog_rate`. Event
//!   times use the same clock.
//! - **Force plates**: see [`ForcePlate`] and [`PlateWrench`] (the force and moment the plate measures, in its
//!   channels' sign convention, rotated into the lab frame; moments about the centre of the plate's working
//!   surface; centre of pressure in the lab frame). For the AMTI-style plates of the sample files a person
//!   standing on the plate reads a positive lab Fz (the plate reports the ground reaction); the Kistler plate of
//!   sample15 reads negative. Turning this into the ground-on-body wrench is the caller's single conversion.
//!
//! ## Choices where readers differ
//! - **Frame count.** Header words 4–5 give the first and last frame. When the capture has more than 65535
//!   frames the header saturates at 65535 and `TRIAL:ACTUAL_START_FIELD` / `TRIAL:ACTUAL_END_FIELD` (two 16-bit
//!   words each, low word first) hold the true numbers; they are used then. `POINT:FRAMES` (read unsigned) is
//!   only checked, a mismatch becomes a warning. Whatever the count, the data it implies must fit in the file.
//! - **Layout comes from the header**: header word 2 (points) and word 3 (analog values per frame) fix the bytes
//!   per frame; `POINT:USED` and `ANALOG:USED` are checked against them.
//! - **Missing `ANALOG:RATE`** (sample28 of the C3D.org samples, a BTS file): the analog rate is then the point
//!   rate times header word 10 (analog samples per frame). ezc3d 1.7.2 instead treats a missing `ANALOG:RATE` as
//!   0 and reports no analog channels at all, although header word 3 declares 6 analog values per frame,
//!   `ANALOG:USED` is 6 and the file's length matches only with those values present: 296 frames × (28 points ×
//!   16 bytes + 6 × 4 bytes) from block 8 end at byte 143 296 of the 143 360-byte file (without them the data
//!   would end 7 104 bytes earlier, 14 blocks of unexplained padding). The pure-Python `c3d` reader's reading
//!   (6 channels at 100 Hz) is the right one; so is dynid's.
//!   ezc3d's points for sample28 are wrong too: it steps through the data 448 bytes per frame instead of 472,
//!   so from the second frame on it reads analog values as coordinates.
//! - **Residual and camera bytes.** Word 4 of a point holds the camera mask in its high byte and the residual
//!   (÷ |`POINT:SCALE`|) in its low byte; the specification's own example is sample01's word `0x3E10` (cameras
//!   2–6, residual 16 × 0.08333 = 1.333 mm). dynid and the `c3d` package read it so; ezc3d 1.7.2 swaps the two
//!   bytes (it reports 62 × 0.08333 = 5.17 mm there). For float files the word is the float's integer value.
//! - **Parameter blocks.** The parameter header's block count is not trusted: the records are followed by their
//!   offsets up to the last one (as ezc3d does). sample15 declares 3 blocks but its `ANALOG:USED`, `ANALOG:RATE`
//!   and `FORCE_PLATFORM` records lie in blocks 4–5; the `c3d` package stops at the declared blocks and fails.
//! - **More than 65535 frames**: ezc3d 1.7.2 ignores the TRIAL fields and reads frames to the end of the file
//!   (block padding included); dynid and the `c3d` package use them.
//! - **Invalid `FORCE_PLATFORM:ORIGIN` sign**: the vector must point from the sensor origin to the centre of the
//!   working surface in plate axes, so its z is negative. Some files (sample02, whose readme calls it an erratum;
//!   Vicon Nexus files) store it with z positive; like ezc3d and Visual3D, dynid then negates all three
//!   components (TYPE 1–2 and 4) or only z (TYPE 3, whose x and y are sensor half-spacings, not a vector).
//!   [`ForcePlate::origin_sign_corrected`] says when this happened.

mod bytes;
mod params;
mod plates;
mod write;

pub use bytes::Processor;
pub use params::{Group, ParamValue, Parameter, Parameters};
pub use plates::{ForcePlate, PlateWrench, WrenchOptions};
pub use write::{C3dWrite, WritePlate, to_c3d_bytes, write_c3d};

use crate::Result;
use bytes::{Bytes, err};
use std::path::Path;

/// The 512-byte header block, as stored (word numbers are 1-based as in the specification).
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// Word 1, byte 1: the 512-byte block where the parameter section starts (1-based).
    pub parameter_block: u8,
    /// Word 2: number of 3D points per frame.
    pub point_count: u16,
    /// Word 3: analog values per point frame (channels × samples per frame).
    pub analog_values_per_frame: u16,
    /// Word 4: number of the first frame (1-based).
    pub first_frame: u16,
    /// Word 5: number of the last frame (saturated at 65535 for longer captures).
    pub last_frame: u16,
    /// Word 6: maximum interpolation gap, in frames.
    pub max_interpolation_gap: u16,
    /// Words 7–8: the point scale factor; negative means float data.
    pub scale: f32,
    /// Word 9: the 512-byte block where the data section starts (1-based).
    pub data_start_block: u16,
    /// Word 10: analog samples per point frame.
    pub analog_samples_per_frame: u16,
    /// Words 11–12: point frame rate, Hz.
    pub frame_rate: f32,
    /// Word 150 is 12345: event labels are 4 characters long (else 2).
    pub long_event_labels: bool,
    /// Words 151–234: the header's events (at most 18).
    pub events: Vec<HeaderEvent>,
}

/// One of the (at most 18) events stored in the header.
#[derive(Clone, Debug, PartialEq)]
pub struct HeaderEvent {
    /// Seconds from the start of the capture.
    pub time_s: f64,
    /// The display flag (0 = show).
    pub display: bool,
    /// The 4-character label, trimmed.
    pub label: String,
}

/// Where an [`Event`] was read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventSource {
    /// The header's event block.
    Header,
    /// The `EVENT` parameter group.
    Parameter,
}

/// An event (gait event, marker) from the header or the `EVENT` group.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Where it was read.
    pub source: EventSource,
    /// `EVENT:LABELS` (or the header label), e.g. `Foot Strike`.
    pub label: String,
    /// `EVENT:CONTEXTS`, e.g. `Left`; empty for header events.
    pub context: String,
    /// `EVENT:DESCRIPTIONS`; empty for header events.
    pub description: String,
    /// Seconds from the start of the capture (`EVENT:TIMES` is minutes and seconds; both are summed).
    pub time_s: f64,
}

/// The unit of every length in the file (`POINT:UNITS`).
#[derive(Clone, Debug, PartialEq)]
pub struct LengthUnit {
    /// The label as stored (`mm` when the parameter is absent).
    pub label: String,
    /// Metres per unit.
    pub metres: f64,
}

/// Whether point and analog values are stored as scaled 16-bit integers or floats (the sign of `POINT:SCALE`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Scaled 16-bit integers (`POINT:SCALE` > 0).
    Integer,
    /// 32-bit floats (`POINT:SCALE` < 0).
    Float,
}

/// 3D point trajectories, `[frame][point][x, y, z, residual]`, lab frame, metres.
#[derive(Clone, Debug, PartialEq)]
pub struct Points {
    /// `POINT:LABELS` (and `LABELS2`, …), one per point (empty strings where the file has fewer).
    pub labels: Vec<String>,
    /// `POINT:DESCRIPTIONS`, one per point.
    pub descriptions: Vec<String>,
    /// Frames per second (header words 11–12, else `POINT:RATE`).
    pub rate_hz: f64,
    frames: usize,
    count: usize,
    data: Vec<[f64; 4]>,
    cameras: Vec<u8>,
}

impl Points {
    /// The number of frames.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The number of points per frame.
    pub fn count(&self) -> usize {
        self.count
    }

    /// One frame: `count()` entries of `[x, y, z, residual]`. Panics when `frame >= frames()`.
    pub fn frame(&self, frame: usize) -> &[[f64; 4]] {
        &self.data[frame * self.count..(frame + 1) * self.count]
    }

    /// One point in one frame, `[x, y, z, residual]` in metres (`[NaN, NaN, NaN, -1]` when invalid).
    pub fn get(&self, frame: usize, point: usize) -> [f64; 4] {
        self.data[frame * self.count + point]
    }

    /// The camera mask of one point in one frame (bit `k` set: camera `k + 1` saw it).
    pub fn cameras(&self, frame: usize, point: usize) -> u8 {
        self.cameras[frame * self.count + point]
    }

    /// The index of the point labelled `label` (trimmed, case-sensitive).
    pub fn index(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }

    /// All frames flattened, `[frame][point]`.
    pub fn as_slice(&self) -> &[[f64; 4]] {
        &self.data
    }
}

/// One analog channel's description and scaling.
#[derive(Clone, Debug, PartialEq)]
pub struct AnalogChannel {
    /// `ANALOG:LABELS`.
    pub label: String,
    /// `ANALOG:DESCRIPTIONS`.
    pub description: String,
    /// `ANALOG:UNITS` (e.g. `N`, `Nmm`, `V`).
    pub unit: String,
    /// `ANALOG:SCALE` for this channel.
    pub scale: f64,
    /// `ANALOG:OFFSET` for this channel (read unsigned for an unsigned format).
    pub offset: f64,
    /// `ANALOG:GAIN` code for this channel (informational: the scale already includes it), when present.
    pub gain: Option<i64>,
}

/// Analog channels, `[sample][channel]`, scaled to physical units.
#[derive(Clone, Debug, PartialEq)]
pub struct Analog {
    /// One entry per channel.
    pub channels: Vec<AnalogChannel>,
    /// Samples per second.
    pub rate_hz: f64,
    /// Analog samples per point frame.
    pub samples_per_frame: usize,
    /// `ANALOG:GEN_SCALE`.
    pub gen_scale: f64,
    /// Whether raw values were read unsigned (`ANALOG:FORMAT` = `UNSIGNED`).
    pub unsigned: bool,
    samples: usize,
    data: Vec<f64>,
}

impl Analog {
    /// The number of samples (frames × samples per frame; 0 when there is no channel).
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// One sample: one value per channel. Panics when `i >= samples()`.
    pub fn sample(&self, i: usize) -> &[f64] {
        let n = self.channels.len();
        &self.data[i * n..(i + 1) * n]
    }

    /// One channel over time (0-based index). Panics when `c` is out of range.
    pub fn channel(&self, c: usize) -> Vec<f64> {
        assert!(c < self.channels.len(), "analog channel {c} of {}", self.channels.len());
        self.data.iter().skip(c).step_by(self.channels.len()).copied().collect()
    }

    /// The index of the channel labelled `label`.
    pub fn index(&self, label: &str) -> Option<usize> {
        self.channels.iter().position(|c| c.label == label)
    }

    /// All samples flattened, `[sample][channel]`.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }
}

/// A C3D file read into memory. Build it with [`C3d::read`] or [`C3d::parse`].
///
/// ```
/// use dynid::io::c3d::{C3d, C3dWrite, WritePlate};
/// // A one-plate file written by dynid's writer and read back.
/// let plate = WritePlate {
///     corners: [[0.5, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.3, 0.0], [0.5, 0.3, 0.0]],
///     origin: [0.0, 0.0, -0.04],
///     wrench: vec![[0.0, 0.0, -700.0, 0.0, 0.0, 0.0]; 4],
/// };
/// let spec = C3dWrite { point_rate_hz: 100.0, analog_samples_per_frame: 2, plates: vec![plate], ..C3dWrite::new(2) };
/// let c3d = C3d::parse(&dynid::io::c3d::to_c3d_bytes(&spec).unwrap(), "doc.c3d").unwrap();
/// assert_eq!(c3d.analog().rate_hz, 200.0);
/// let w = &c3d.plate_wrenches().unwrap()[0];
/// // The plate's z axis points down (corners numbered clockwise seen from above): -700 N along plate z, what
/// // an AMTI-style plate outputs under a 700 N standing load, is +700 N along lab z.
/// assert!((w.force[0][2] - 700.0).abs() < 1e-3);
/// ```
#[derive(Clone, Debug)]
pub struct C3d {
    name: String,
    processor: Processor,
    header: Header,
    parameters: Parameters,
    encoding: Encoding,
    first_frame: u64,
    unit: LengthUnit,
    points: Points,
    analog: Analog,
    events: Vec<Event>,
    warnings: Vec<String>,
}

const H: &str = "header";
const P: &str = "parameter";
const D: &str = "data";

impl C3d {
    /// Reads and parses a file (see [`C3d::parse`]).
    pub fn read(path: impl AsRef<Path>) -> Result<C3d> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| crate::Error::io(path, e))?;
        C3d::parse(&bytes, &path.display().to_string())
    }

    /// Parses a whole file held in memory; `name` is used in error messages. Corrupt or truncated input gives an
    /// [`crate::Error::C3d`] (never a panic), and every size read from the file is checked against the file's
    /// length before anything is allocated, so memory use stays within a small multiple of the input size.
    pub fn parse(data: &[u8], name: &str) -> Result<C3d> {
        let mut warnings = Vec::new();
        if data.len() < 512 {
            return Err(err(
                name,
                H,
                "",
                format!("a C3D file is at least one 512-byte block, found {} bytes", data.len()),
            ));
        }
        if data[1] != 0x50 {
            return Err(err(name, H, "byte 2", format!("expected the C3D key 0x50, found {:#04x}", data[1])));
        }
        let pblock = data[0];
        if pblock == 0 {
            return Err(err(name, H, "word 1", "parameter section block is 0 (blocks are numbered from 1)"));
        }
        let pstart = (pblock as usize - 1) * 512;
        let mut b = Bytes { data, file: name, processor: Processor::Intel };
        let code = b.u8(P, "processor type", pstart + 3)?;
        let processor = Processor::from_code(code).ok_or_else(|| {
            err(name, P, format!("byte {}", pstart + 3), format!("processor type {code}: expected 84, 85 or 86"))
        })?;
        b.processor = processor;
        let header = parse_header(&b, pblock, &mut warnings)?;
        let parameters = params::parse(&b, pstart, &mut warnings)?;

        // Encoding and units.
        let scale = parameters.real("POINT:SCALE").unwrap_or(header.scale as f64);
        let encoding = if scale < 0.0 { Encoding::Float } else { Encoding::Integer };
        let unit = length_unit(&parameters, name)?;

        // Frames.
        let (first_frame, frames) = frame_range(&header, &parameters, &mut warnings);

        // Layout from the header.
        let npts = header.point_count as usize;
        if let Some(used) = parameters.ints("POINT:USED").and_then(|v| v.first().copied())
            && used as u16 as usize != npts
        {
            warnings.push(format!("POINT:USED is {used} but header word 2 says {npts} points; the header is used"));
        }
        let point_rate = if header.frame_rate > 0.0 && header.frame_rate.is_finite() {
            header.frame_rate as f64
        } else {
            parameters.real("POINT:RATE").filter(|r| *r > 0.0).unwrap_or(0.0)
        };
        let values = header.analog_values_per_frame as usize;
        let analog_rate_param = parameters.real("ANALOG:RATE").filter(|r| r.is_finite() && *r > 0.0);
        let mut spf = header.analog_samples_per_frame as usize;
        if spf == 0 && values > 0 {
            if let Some(ar) = analog_rate_param.filter(|_| point_rate > 0.0) {
                spf = (ar / point_rate).round() as usize;
            }
            if spf == 0 {
                return Err(err(
                    name,
                    H,
                    "word 10",
                    format!("0 analog samples per frame with {values} analog values per frame (word 3)"),
                ));
            }
        }
        if values > 0 && !values.is_multiple_of(spf) {
            return Err(err(
                name,
                H,
                "words 3 and 10",
                format!("{values} analog values per frame is not a multiple of {spf} samples per frame"),
            ));
        }
        let nchan = values.checked_div(spf).unwrap_or(0);
        if let Some(used) = parameters.ints("ANALOG:USED").and_then(|v| v.first().copied())
            && used as u16 as usize != nchan
        {
            warnings.push(format!(
                    "ANALOG:USED is {used} but the header declares {nchan} channels ({values} values / {spf} samples per frame); the header is used"
                ));
        }
        let analog_rate =
            if point_rate > 0.0 && spf > 0 { point_rate * spf as f64 } else { analog_rate_param.unwrap_or(0.0) };
        if let Some(ar) = analog_rate_param {
            if nchan > 0 && (ar - analog_rate).abs() > 1e-3 * ar {
                warnings.push(format!("ANALOG:RATE is {ar} Hz but point rate × samples per frame is {analog_rate} Hz"));
            }
        } else if nchan > 0 {
            warnings.push(format!("ANALOG:RATE is missing; {analog_rate} Hz from the point rate and header word 10"));
        }

        // Data section bounds, checked before allocating.
        let dblock = if header.data_start_block > 0 {
            header.data_start_block as usize
        } else {
            parameters.ints("POINT:DATA_START").and_then(|v| v.first().copied()).unwrap_or(0) as u16 as usize
        };
        if dblock == 0 {
            return Err(err(name, H, "word 9", "data section block is 0 and POINT:DATA_START is absent"));
        }
        let doff = (dblock - 1) * 512;
        let w: usize = if encoding == Encoding::Float { 4 } else { 2 };
        let per_frame = (npts * 4 + values) * w;
        let need = (frames as u128) * (per_frame as u128);
        let have = data.len().saturating_sub(doff) as u128;
        if need > have {
            return Err(err(
                name,
                D,
                format!("byte {doff}"),
                format!(
                    "{frames} frames of {per_frame} bytes ({npts} points, {values} analog values, {} encoding) need {need} bytes, the file has {have} after the data start",
                    if w == 4 { "float" } else { "integer" }
                ),
            ));
        }
        let frames = frames as usize;

        // Analog scaling.
        let unsigned = parameters.string("ANALOG:FORMAT").is_some_and(|f| f.trim().eq_ignore_ascii_case("UNSIGNED"));
        let channels = analog_channels(&parameters, nchan, unsigned, name, &mut warnings)?;
        let gen_scale = parameters.real("ANALOG:GEN_SCALE").unwrap_or(1.0);

        // Decode.
        let mut pts = Vec::with_capacity(frames * npts);
        let mut cams = Vec::with_capacity(frames * npts);
        let nsamples = if nchan == 0 { 0 } else { frames * spf };
        let mut an = Vec::with_capacity(nsamples * nchan);
        let abs_scale = scale.abs();
        let m = unit.metres;
        // Empty when there is nothing to read (zero bytes per frame), even if the data start lies past the end.
        let body = data.get(doff..doff + frames * per_frame).unwrap_or(&[]);
        let rd_f = |o: usize| processor.f32([body[o], body[o + 1], body[o + 2], body[o + 3]]);
        let rd_i = |o: usize| processor.i16([body[o], body[o + 1]]);
        // Frames of zero bytes (no points, no analog) have nothing to decode, however many the header claims: a
        // 4,294,967,152-frame file of that kind took 4 s per parse in this loop (a libFuzzer timeout).
        for f in (0..frames).take_while(|_| per_frame > 0) {
            let base = f * per_frame;
            for p in 0..npts {
                let o = base + p * 4 * w;
                let (xyz, word) = if w == 4 {
                    let xyz = [rd_f(o) as f64, rd_f(o + 4) as f64, rd_f(o + 8) as f64];
                    let r = rd_f(o + 12);
                    (xyz, if r < 0.0 || r.is_nan() { -1 } else { (r as i64).min(0xffff) })
                } else {
                    let xyz = [rd_i(o) as f64 * scale, rd_i(o + 2) as f64 * scale, rd_i(o + 4) as f64 * scale];
                    (xyz, rd_i(o + 6) as i64)
                };
                if word < 0 {
                    pts.push([f64::NAN, f64::NAN, f64::NAN, -1.0]);
                    cams.push(0);
                } else {
                    let res = (word & 0xff) as f64 * abs_scale * m;
                    pts.push([xyz[0] * m, xyz[1] * m, xyz[2] * m, res]);
                    cams.push(((word >> 8) & 0xff) as u8);
                }
            }
            if nchan > 0 {
                let ab = base + npts * 4 * w;
                for k in 0..values {
                    let o = ab + k * w;
                    let raw = if w == 4 {
                        rd_f(o) as f64
                    } else if unsigned {
                        rd_i(o) as u16 as f64
                    } else {
                        rd_i(o) as f64
                    };
                    let ch = &channels[k % nchan];
                    an.push((raw - ch.offset) * ch.scale * gen_scale);
                }
            }
        }

        let points = Points {
            labels: padded(parameters.concat_strings("POINT:LABELS"), npts),
            descriptions: padded(parameters.concat_strings("POINT:DESCRIPTIONS"), npts),
            rate_hz: point_rate,
            frames,
            count: npts,
            data: pts,
            cameras: cams,
        };
        let analog = Analog {
            channels,
            rate_hz: analog_rate,
            samples_per_frame: spf,
            gen_scale,
            unsigned,
            samples: nsamples,
            data: an,
        };
        let events = collect_events(&header, &parameters);
        Ok(C3d {
            name: name.to_string(),
            processor,
            header,
            parameters,
            encoding,
            first_frame,
            unit,
            points,
            analog,
            events,
            warnings,
        })
    }

    /// The name given to [`C3d::parse`] (the path for [`C3d::read`]).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The processor type the file declares.
    pub fn processor(&self) -> Processor {
        self.processor
    }

    /// The header block as stored.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// Every group and parameter; typed lookup by `GROUP:NAME`, e.g. `c3d.parameters().reals("POINT:RATE")`.
    pub fn parameters(&self) -> &Parameters {
        &self.parameters
    }

    /// Integer or float storage.
    pub fn encoding(&self) -> Encoding {
        self.encoding
    }

    /// The number of the first stored frame (1-based; from `TRIAL:ACTUAL_START_FIELD` for long captures).
    pub fn first_frame(&self) -> u64 {
        self.first_frame
    }

    /// `POINT:UNITS` and its factor to metres.
    pub fn length_unit(&self) -> &LengthUnit {
        &self.unit
    }

    /// Point trajectories, metres.
    pub fn points(&self) -> &Points {
        &self.points
    }

    /// Analog channels, physical units.
    pub fn analog(&self) -> &Analog {
        &self.analog
    }

    /// Header events and `EVENT` group events, in that order.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Inconsistencies that were tolerated while reading (each says which value was used).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Seconds from the start of the capture to the first stored frame: `(first_frame − 1) / point rate`.
    pub fn start_time_s(&self) -> f64 {
        if self.points.rate_hz > 0.0 { (self.first_frame.max(1) - 1) as f64 / self.points.rate_hz } else { 0.0 }
    }

    /// The time of every analog sample, seconds on the capture clock (see the module docs).
    pub fn analog_times(&self) -> Vec<f64> {
        let t0 = self.start_time_s();
        let r = self.analog.rate_hz;
        (0..self.analog.samples).map(|i| if r > 0.0 { t0 + i as f64 / r } else { t0 }).collect()
    }

    /// The force plates described by the `FORCE_PLATFORM` group (empty when there is none). An inconsistent
    /// description (a missing or short `CHANNEL`, `CORNERS` or `ORIGIN`, a channel index outside
    /// 1 ..= analog channels, a TYPE-4 plate without `CAL_MATRIX`) is an error naming the plate.
    pub fn force_plates(&self) -> Result<Vec<ForcePlate>> {
        plates::extract(self)
    }

    /// Each plate's wrench at every analog sample with the default [`WrenchOptions`] (no ZERO baseline
    /// subtraction, centre of pressure NaN below 10 N).
    pub fn plate_wrenches(&self) -> Result<Vec<PlateWrench>> {
        self.plate_wrenches_with(&WrenchOptions::default())
    }

    /// Each plate's wrench at every analog sample, one [`PlateWrench`] per plate.
    pub fn plate_wrenches_with(&self, options: &WrenchOptions) -> Result<Vec<PlateWrench>> {
        let plates = self.force_plates()?;
        plates.iter().map(|p| plates::wrench(self, p, options)).collect()
    }

    /// The summary `dynid c3d info FILE --json` prints: file, processor, encoding, rates, frames, points
    /// (labels), analog channels (label, unit, scale, offset), plates (type, channels, corners and origin in
    /// metres), events and warnings. A plate description that cannot be read is reported under `plates_error`.
    pub fn info_json(&self) -> serde_json::Value {
        use serde_json::json;
        let (plates, plates_error) = match self.force_plates() {
            Ok(p) => (p.iter().map(ForcePlate::to_json).collect::<Vec<_>>(), None),
            Err(e) => (Vec::new(), Some(e.to_string())),
        };
        let mut v = json!({
            "file": self.name,
            "processor": self.processor.name(),
            "encoding": if self.encoding == Encoding::Float { "float" } else { "integer" },
            "length_unit": { "label": self.unit.label, "metres": self.unit.metres },
            "point": {
                "rate_hz": self.points.rate_hz,
                "frames": self.points.frames,
                "first_frame": self.first_frame,
                "last_frame": self.first_frame + (self.points.frames as u64).saturating_sub(1),
                "start_time_s": self.start_time_s(),
                "count": self.points.count,
                "labels": self.points.labels,
            },
            "analog": {
                "rate_hz": self.analog.rate_hz,
                "samples_per_frame": self.analog.samples_per_frame,
                "samples": self.analog.samples,
                "gen_scale": self.analog.gen_scale,
                "format": if self.analog.unsigned { "unsigned" } else { "signed" },
                "channels": self.analog.channels.iter().map(|c| json!({
                    "label": c.label, "description": c.description, "unit": c.unit,
                    "scale": c.scale, "offset": c.offset, "gain": c.gain,
                })).collect::<Vec<_>>(),
            },
            "plates": plates,
            "events": self.events.iter().map(|e| json!({
                "source": if e.source == EventSource::Header { "header" } else { "parameter" },
                "label": e.label, "context": e.context, "description": e.description, "time_s": e.time_s,
            })).collect::<Vec<_>>(),
            "warnings": self.warnings,
        });
        if let Some(e) = plates_error {
            v["plates_error"] = json!(e);
        }
        v
    }

    /// The text of `dynid c3d plates FILE --out plates.csv`: a header row `time`, then for each plate
    /// k = 1, 2, …: `plate{k}_fx, plate{k}_fy, plate{k}_fz` (N), `plate{k}_mx, plate{k}_my, plate{k}_mz` (N·m,
    /// about the centre of the plate's working surface), `plate{k}_copx, plate{k}_copy, plate{k}_copz` (m);
    /// one row per analog sample; lab frame; the force and moment the plate measures (its own sign convention,
    /// see the module docs); time in seconds on the capture clock; a centre of pressure below the force threshold is `NaN`.
    pub fn plates_csv(&self) -> Result<String> {
        self.plates_csv_with(&WrenchOptions::default())
    }

    /// [`C3d::plates_csv`] with explicit options.
    pub fn plates_csv_with(&self, options: &WrenchOptions) -> Result<String> {
        use std::fmt::Write;
        let w = self.plate_wrenches_with(options)?;
        let mut s = String::from("time");
        for k in 1..=w.len() {
            for c in ["fx", "fy", "fz", "mx", "my", "mz", "copx", "copy", "copz"] {
                let _ = write!(s, ",plate{k}_{c}");
            }
        }
        s.push('\n');
        for (i, t) in self.analog_times().iter().enumerate() {
            let _ = write!(s, "{t}");
            for p in &w {
                for v in p.force[i].iter().chain(&p.moment[i]).chain(&p.cop[i]) {
                    let _ = write!(s, ",{v}");
                }
            }
            s.push('\n');
        }
        Ok(s)
    }
}

fn padded(v: Option<Vec<String>>, n: usize) -> Vec<String> {
    let mut v = v.unwrap_or_default();
    v.resize(n, String::new());
    v
}

fn parse_header(b: &Bytes, pblock: u8, warnings: &mut Vec<String>) -> Result<Header> {
    let w = |word: usize| b.u16(H, &format!("word {word}"), (word - 1) * 2);
    let f = |word: usize| b.f32(H, &format!("words {word}-{}", word + 1), (word - 1) * 2);
    let long_event_labels = w(150)? == 12345;
    let mut nev = w(151)? as usize;
    if nev > 18 {
        warnings.push(format!("header word 151 declares {nev} events, at most 18 fit; 18 are read"));
        nev = 18;
    }
    let mut events = Vec::with_capacity(nev);
    for i in 0..nev {
        let time_s = b.f32(H, "event time", 304 + 4 * i)? as f64;
        let display = b.u8(H, "event display flag", 376 + i)? == 0;
        let lw = if long_event_labels { 4 } else { 2 };
        let label = b.slice(H, "event label", 396 + 4 * i, lw)?;
        events.push(HeaderEvent { time_s, display, label: params_trim(label) });
    }
    Ok(Header {
        parameter_block: pblock,
        point_count: w(2)?,
        analog_values_per_frame: w(3)?,
        first_frame: w(4)?,
        last_frame: w(5)?,
        max_interpolation_gap: w(6)?,
        scale: f(7)?,
        data_start_block: w(9)?,
        analog_samples_per_frame: w(10)?,
        frame_rate: f(11)?,
        long_event_labels,
        events,
    })
}

fn params_trim(b: &[u8]) -> String {
    String::from_utf8_lossy(b).trim_end_matches([' ', '\0']).trim_start().to_string()
}

fn length_unit(p: &Parameters, file: &str) -> Result<LengthUnit> {
    let label = p.string("POINT:UNITS").map(|s| s.trim().to_string()).filter(|s| !s.is_empty());
    let Some(label) = label else { return Ok(LengthUnit { label: "mm".into(), metres: 1e-3 }) };
    let metres = match label.to_ascii_lowercase().as_str() {
        "mm" | "millimeter" | "millimeters" | "millimetre" | "millimetres" => 1e-3,
        "cm" | "centimeter" | "centimeters" | "centimetre" | "centimetres" => 1e-2,
        "m" | "me" | "met" | "mete" | "meter" | "meters" | "metre" | "metres" => 1.0,
        "in" | "inch" | "inches" => 0.0254,
        _ => {
            return Err(err(file, P, "POINT:UNITS", format!("unit {label:?}: expected mm, cm, m or in")));
        }
    };
    Ok(LengthUnit { label, metres })
}

/// `(first frame number, frame count)`: the header's words 4–5, or the TRIAL fields for long captures.
fn frame_range(h: &Header, p: &Parameters, warnings: &mut Vec<String>) -> (u64, u64) {
    let header_frames = (h.last_frame as u64 + 1).saturating_sub(h.first_frame as u64);
    let field = |k: &str| {
        p.get(k).and_then(|v| {
            let u = v.uints();
            (u.len() >= 2).then(|| (u[0] & 0xffff) | ((u[1] & 0xffff) << 16))
        })
    };
    let mut out = (h.first_frame as u64, header_frames);
    if let (Some(s), Some(e)) = (field("TRIAL:ACTUAL_START_FIELD"), field("TRIAL:ACTUAL_END_FIELD"))
        && e >= s
        && s > 0
    {
        let n = e - s + 1;
        if h.last_frame == u16::MAX || n > u16::MAX as u64 {
            out = (s, n);
        } else if n != header_frames {
            warnings.push(format!(
                "TRIAL:ACTUAL_START_FIELD..END_FIELD give {n} frames, the header {header_frames}; the header is used"
            ));
        }
    }
    if let Some(pf) = p.get("POINT:FRAMES").and_then(|v| v.uints().first().copied())
        && pf != out.1
        && !(out.1 > u16::MAX as u64 && pf == u16::MAX as u64)
    {
        warnings.push(format!("POINT:FRAMES is {pf} but {} frames are read", out.1));
    }
    out
}

fn analog_channels(
    p: &Parameters,
    n: usize,
    unsigned: bool,
    file: &str,
    warnings: &mut Vec<String>,
) -> Result<Vec<AnalogChannel>> {
    if n == 0 {
        return Ok(Vec::new());
    }
    let list = |key: &str, v: Option<Vec<f64>>, default: f64, warnings: &mut Vec<String>| -> Result<Vec<f64>> {
        match v {
            None => {
                warnings.push(format!("{key} is missing; {default} is used for every channel"));
                Ok(vec![default; n])
            }
            Some(v) if v.len() < n => Err(err(file, P, key, format!("{} values for {n} analog channels", v.len()))),
            Some(v) => Ok(v),
        }
    };
    let scales = list("ANALOG:SCALE", p.concat_reals("ANALOG:SCALE"), 1.0, warnings)?;
    let offsets = list(
        "ANALOG:OFFSET",
        p.concat_ints("ANALOG:OFFSET", unsigned).map(|v| v.into_iter().map(|x| x as f64).collect()),
        0.0,
        warnings,
    )?;
    let labels = padded(p.concat_strings("ANALOG:LABELS"), n);
    let descriptions = padded(p.concat_strings("ANALOG:DESCRIPTIONS"), n);
    let units = padded(p.concat_strings("ANALOG:UNITS"), n);
    let gains = p.concat_ints("ANALOG:GAIN", false).unwrap_or_default();
    Ok((0..n)
        .map(|c| AnalogChannel {
            label: labels[c].clone(),
            description: descriptions[c].clone(),
            unit: units[c].clone(),
            scale: scales[c],
            offset: offsets[c],
            gain: gains.get(c).copied(),
        })
        .collect())
}

fn collect_events(h: &Header, p: &Parameters) -> Vec<Event> {
    let mut out: Vec<Event> = h
        .events
        .iter()
        .map(|e| Event {
            source: EventSource::Header,
            label: e.label.clone(),
            context: String::new(),
            description: String::new(),
            time_s: e.time_s,
        })
        .collect();
    let times = p.reals("EVENT:TIMES").unwrap_or_default();
    let mut n = times.len() / 2;
    if let Some(used) = p.ints("EVENT:USED").and_then(|v| v.first().copied()) {
        n = n.min(used.max(0) as usize);
    }
    let labels = padded(p.strings("EVENT:LABELS"), n);
    let contexts = padded(p.strings("EVENT:CONTEXTS"), n);
    let descriptions = padded(p.strings("EVENT:DESCRIPTIONS"), n);
    for i in 0..n {
        out.push(Event {
            source: EventSource::Parameter,
            label: labels[i].clone(),
            context: contexts[i].clone(),
            description: descriptions[i].clone(),
            time_s: times[2 * i] * 60.0 + times[2 * i + 1],
        });
    }
    out
}

impl C3d {
    /// The total ground-on-body wrench of all plates at every analog sample, lab frame, moments about the lab
    /// origin — the convention of dynid's wrench CSV and of identification (docs/formats.md, "Interchange formats"):
    /// `F = −Σ_k F_k`, `M = −Σ_k (M_k + c_k × F_k)`, with `F_k`, `M_k` what plate k measures (the subject on
    /// the plate) about its reference point `c_k`. Times are [`C3d::analog_times`]. The lab frame is taken as
    /// dynid's world frame: check that the file's lab z axis points up.
    ///
    /// # Errors
    /// Those of [`C3d::plate_wrenches_with`]; [`crate::Error::C3d`] when the file has no force plate.
    pub fn ground_wrench(&self, options: &WrenchOptions) -> Result<crate::io::csv::WrenchSeries> {
        let plates = self.plate_wrenches_with(options)?;
        if plates.is_empty() {
            return Err(crate::Error::C3d {
                file: self.name.clone(),
                section: "parameters".into(),
                field: "FORCE_PLATFORM:USED".into(),
                message: "the file describes no force plate, so it holds no ground wrench".into(),
            });
        }
        let time = self.analog_times();
        let values = (0..time.len())
            .map(|i| {
                let mut w = [0.0; 6];
                for p in &plates {
                    let (f, m, c) = (p.force[i], p.moment[i], p.reference_point);
                    let cxf = [c[1] * f[2] - c[2] * f[1], c[2] * f[0] - c[0] * f[2], c[0] * f[1] - c[1] * f[0]];
                    for j in 0..3 {
                        w[j] -= f[j];
                        w[3 + j] -= m[j] + cxf[j];
                    }
                }
                w
            })
            .collect();
        Ok(crate::io::csv::WrenchSeries { time, values })
    }
}
