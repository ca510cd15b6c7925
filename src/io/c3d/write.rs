//! A minimal C3D writer: float points and analog channels, TYPE-2 force plates, one processor type per file
//! (Intel by default). Used to export synthetic recordings; the reader and ezc3d both read what it writes.

use super::Processor;
use super::bytes::err;
use crate::Result;
use std::path::Path;

const S: &str = "write";

/// One TYPE-2 plate to write.
#[derive(Clone, Debug, PartialEq)]
pub struct WritePlate {
    /// Corners, lab frame, m (corner 1 in the plate's +x +y quadrant, then around the plate; see
    /// [`super::ForcePlate`]).
    pub corners: [[f64; 3]; 4],
    /// Vector from the sensor origin to the surface centre, plate axes, m (z negative for a sensor below the
    /// surface).
    pub origin: [f64; 3],
    /// `[Fx, Fy, Fz, Mx, My, Mz]` per analog sample: force (N) and moment about the sensor origin (N·m) the plate
    /// measures, plate axes — the TYPE-2 channel values.
    pub wrench: Vec<[f64; 6]>,
}

/// What [`write_c3d`] writes. Points are stored in millimetres (`POINT:UNITS` = `mm`), plate moments in N·mm.
#[derive(Clone, Debug, PartialEq)]
pub struct C3dWrite {
    /// Point frames per second.
    pub point_rate_hz: f64,
    /// Analog samples per point frame (the analog rate is `point_rate_hz × analog_samples_per_frame`).
    pub analog_samples_per_frame: u16,
    /// Number of point frames.
    pub frames: usize,
    /// The frame number of the first stored frame (1 = the start of the capture; the reader puts frame `f` at
    /// `(f − 1) / point_rate_hz` seconds). Default 1.
    pub first_frame: u32,
    /// One label per point.
    pub point_labels: Vec<String>,
    /// `[frame][point]` positions, lab frame, m; a NaN coordinate marks the point invalid in that frame.
    pub points: Vec<[f64; 3]>,
    /// One label per extra analog channel (plate channels are added after these, labelled `Fx1` … `Mz1`, …).
    pub analog_labels: Vec<String>,
    /// One unit per extra analog channel.
    pub analog_units: Vec<String>,
    /// `[sample][channel]` values of the extra analog channels, physical units (written with scale 1, offset 0).
    pub analog: Vec<f64>,
    /// TYPE-2 plates; their `wrench` has one entry per analog sample.
    pub plates: Vec<WritePlate>,
    /// Byte order and float format (Intel unless a test needs another).
    pub processor: Processor,
}

impl C3dWrite {
    /// An empty recording of `frames` frames at 100 Hz, one analog sample per frame, Intel.
    pub fn new(frames: usize) -> C3dWrite {
        C3dWrite {
            point_rate_hz: 100.0,
            analog_samples_per_frame: 1,
            frames,
            first_frame: 1,
            point_labels: Vec::new(),
            points: Vec::new(),
            analog_labels: Vec::new(),
            analog_units: Vec::new(),
            analog: Vec::new(),
            plates: Vec::new(),
            processor: Processor::Intel,
        }
    }
}

/// Writes `spec` to `path` atomically (see [`to_c3d_bytes`]).
pub fn write_c3d(path: impl AsRef<Path>, spec: &C3dWrite) -> Result<()> {
    let bytes = to_c3d_bytes(spec)?;
    crate::io::write_atomic(path.as_ref(), &bytes)
}

/// Encodes `spec` as a C3D file: header, parameters (`POINT`, `ANALOG`, `FORCE_PLATFORM`, and `TRIAL` for more
/// than 65535 frames) and float data. Sizes are checked first: every per-frame array must match `frames`.
pub fn to_c3d_bytes(spec: &C3dWrite) -> Result<Vec<u8>> {
    let file = "<c3d writer>";
    let npts = spec.point_labels.len();
    let spf = spec.analog_samples_per_frame as usize;
    let nextra = spec.analog_labels.len();
    let nchan = nextra + 6 * spec.plates.len();
    let nsamples = spec.frames * spf;
    let check = |what: &str, expected: usize, found: usize| {
        if expected == found {
            Ok(())
        } else {
            Err(err(file, S, what, format!("expected {expected} values, found {found}")))
        }
    };
    if !(spec.point_rate_hz > 0.0 && spec.point_rate_hz.is_finite()) {
        return Err(err(file, S, "point_rate_hz", format!("must be positive, found {}", spec.point_rate_hz)));
    }
    check("points", spec.frames * npts, spec.points.len())?;
    check("analog_units", nextra, spec.analog_units.len())?;
    check("analog", nsamples * nextra, spec.analog.len())?;
    for (k, p) in spec.plates.iter().enumerate() {
        check(&format!("plates[{k}].wrench"), nsamples, p.wrench.len())?;
    }
    if nchan > 0 && spf == 0 {
        return Err(err(file, S, "analog_samples_per_frame", "must be at least 1 when there are analog channels"));
    }
    if npts > 255 || nchan > 255 || nchan * spf > u16::MAX as usize || spec.plates.len() > 42 {
        return Err(err(
            file,
            S,
            "",
            format!("{npts} points, {nchan} channels × {spf} samples: at most 255 points, 255 channels, 65535 values"),
        ));
    }
    if spec.frames as u64 > u32::MAX as u64 {
        return Err(err(file, S, "frames", format!("{} frames, at most {}", spec.frames, u32::MAX)));
    }
    let last_frame = spec.first_frame as u64 + (spec.frames as u64).saturating_sub(1);
    if spec.first_frame == 0 || last_frame > u32::MAX as u64 {
        return Err(err(
            file,
            S,
            "first_frame",
            format!("frames {}..={last_frame}: frame numbers run from 1 to {}", spec.first_frame, u32::MAX),
        ));
    }
    // The header holds 16-bit frame numbers; beyond them the TRIAL fields carry the range.
    let long = last_frame > u16::MAX as u64;
    let pr = spec.processor;
    let analog_rate = spec.point_rate_hz * spf as f64;

    let mut labels: Vec<String> = spec.analog_labels.clone();
    let mut units: Vec<String> = spec.analog_units.clone();
    for k in 1..=spec.plates.len() {
        for (l, u) in [("Fx", "N"), ("Fy", "N"), ("Fz", "N"), ("Mx", "Nmm"), ("My", "Nmm"), ("Mz", "Nmm")] {
            labels.push(format!("{l}{k}"));
            units.push(u.into());
        }
    }

    let build = |data_start: u16| -> Result<Vec<u8>> {
        let mut w = ParamWriter { out: Vec::new(), pr, last_offset: None };
        w.group(1, "POINT", "3D point data")?;
        w.int(1, "USED", &[], &[npts as i16])?;
        w.float(1, "SCALE", &[], &[-1.0])?;
        w.float(1, "RATE", &[], &[spec.point_rate_hz as f32])?;
        w.int(1, "DATA_START", &[], &[data_start as i16])?;
        w.int(1, "FRAMES", &[], &[spec.frames.min(u16::MAX as usize) as u16 as i16])?;
        w.strings(1, "LABELS", &spec.point_labels)?;
        w.strings(1, "DESCRIPTIONS", &vec![String::new(); npts])?;
        w.strings(1, "UNITS", &["mm".to_string()])?;
        w.group(2, "ANALOG", "analog data")?;
        w.int(2, "USED", &[], &[nchan as i16])?;
        w.strings(2, "LABELS", &labels)?;
        w.strings(2, "DESCRIPTIONS", &vec![String::new(); nchan])?;
        w.float(2, "SCALE", &[nchan], &vec![1.0; nchan])?;
        w.int(2, "OFFSET", &[nchan], &vec![0; nchan])?;
        w.float(2, "GEN_SCALE", &[], &[1.0])?;
        w.strings(2, "UNITS", &units)?;
        w.float(2, "RATE", &[], &[analog_rate as f32])?;
        w.strings(2, "FORMAT", &["SIGNED".to_string()])?;
        let np = spec.plates.len();
        w.group(3, "FORCE_PLATFORM", "force plates")?;
        w.int(3, "USED", &[], &[np as i16])?;
        w.int(3, "TYPE", &[np], &vec![2; np])?;
        w.int(3, "ZERO", &[2], &[0, 0])?;
        let ch: Vec<i16> = (0..np * 6).map(|i| (nextra + i + 1) as i16).collect();
        w.int(3, "CHANNEL", &[6, np], &ch)?;
        let corners: Vec<f32> =
            spec.plates.iter().flat_map(|p| p.corners.iter().flatten().map(|x| (x * 1e3) as f32)).collect();
        w.float(3, "CORNERS", &[3, 4, np], &corners)?;
        let origins: Vec<f32> = spec.plates.iter().flat_map(|p| p.origin.iter().map(|x| (x * 1e3) as f32)).collect();
        w.float(3, "ORIGIN", &[3, np], &origins)?;
        if long {
            let (first, last) = (spec.first_frame, last_frame as u32);
            w.group(4, "TRIAL", "trial information")?;
            w.int(4, "ACTUAL_START_FIELD", &[2], &[(first & 0xffff) as u16 as i16, (first >> 16) as u16 as i16])?;
            w.int(4, "ACTUAL_END_FIELD", &[2], &[(last & 0xffff) as u16 as i16, (last >> 16) as u16 as i16])?;
        }
        w.finish();
        Ok(w.out)
    };
    let nblocks = |len: usize| (4 + len).div_ceil(512);
    let first = build(0)?;
    let pblocks = nblocks(first.len());
    if pblocks > 255 {
        return Err(err(file, S, "", "the parameter section needs more than 255 blocks"));
    }
    let data_start = 2 + pblocks;
    if data_start > i16::MAX as usize {
        return Err(err(file, S, "", "data start block out of range"));
    }
    let params = build(data_start as u16)?;

    let mut out = Vec::new();
    // Header block.
    let mut h = Vec::with_capacity(512);
    h.extend_from_slice(&[2, 0x50]);
    let (h_first, h_last) = if long {
        (spec.first_frame.min(u16::MAX as u32) as u16, u16::MAX)
    } else {
        (spec.first_frame as u16, last_frame as u16)
    };
    for v in [npts as u16, (nchan * spf) as u16, h_first, h_last, 0] {
        pr.put_i16(&mut h, v as i16);
    }
    pr.put_f32(&mut h, -1.0);
    pr.put_i16(&mut h, data_start as i16);
    pr.put_i16(&mut h, spf as i16);
    pr.put_f32(&mut h, spec.point_rate_hz as f32);
    h.resize(298, 0);
    pr.put_i16(&mut h, 12345); // word 150: 4-character event labels
    pr.put_i16(&mut h, 0); // word 151: no header events
    h.resize(512, 0);
    out.extend_from_slice(&h);
    // Parameter section.
    out.extend_from_slice(&[1, 0x50, pblocks as u8, pr.code()]);
    out.extend_from_slice(&params);
    out.resize((data_start - 1) * 512, 0);
    // Data.
    for f in 0..spec.frames {
        for p in &spec.points[f * npts..(f + 1) * npts] {
            if p.iter().all(|x| x.is_finite()) {
                for x in p {
                    pr.put_f32(&mut out, (x * 1e3) as f32);
                }
                pr.put_f32(&mut out, 0.0);
            } else {
                for _ in 0..3 {
                    pr.put_f32(&mut out, 0.0);
                }
                pr.put_f32(&mut out, -1.0);
            }
        }
        for s in f * spf..(f + 1) * spf {
            for v in &spec.analog[s * nextra..(s + 1) * nextra] {
                pr.put_f32(&mut out, *v as f32);
            }
            for p in &spec.plates {
                let w = p.wrench[s];
                for (j, v) in w.iter().enumerate() {
                    pr.put_f32(&mut out, (if j < 3 { *v } else { v * 1e3 }) as f32);
                }
            }
        }
    }
    let padded = out.len().div_ceil(512) * 512;
    out.resize(padded, 0);
    Ok(out)
}

struct ParamWriter {
    out: Vec<u8>,
    pr: Processor,
    /// Where the previous record's offset field is, to be zeroed by `finish` (the last record's offset is 0).
    last_offset: Option<usize>,
}

impl ParamWriter {
    fn record(&mut self, id: i8, name: &str, body: &[u8]) -> Result<()> {
        let start = self.out.len();
        self.out.push(name.len() as u8);
        self.out.push(id as u8);
        self.out.extend_from_slice(name.as_bytes());
        let off = 2 + body.len();
        if off > i16::MAX as usize {
            return Err(err("<c3d writer>", S, name, format!("parameter of {} bytes is too large", body.len())));
        }
        self.pr.put_i16(&mut self.out, off as i16);
        self.last_offset = Some(start + 2 + name.len());
        self.out.extend_from_slice(body);
        Ok(())
    }

    fn group(&mut self, id: i8, name: &str, desc: &str) -> Result<()> {
        let mut body = vec![desc.len() as u8];
        body.extend_from_slice(desc.as_bytes());
        self.record(-id, name, &body)
    }

    fn param(&mut self, gid: i8, name: &str, ty: i8, dims: &[usize], data: &[u8]) -> Result<()> {
        if dims.len() > 7 || dims.iter().any(|&d| d > 255) {
            return Err(err("<c3d writer>", S, name, format!("dimensions {dims:?}: at most 7 of at most 255")));
        }
        let mut body = vec![ty as u8, dims.len() as u8];
        body.extend(dims.iter().map(|&d| d as u8));
        body.extend_from_slice(data);
        body.push(0); // empty description
        self.record(gid, name, &body)
    }

    fn int(&mut self, gid: i8, name: &str, dims: &[usize], v: &[i16]) -> Result<()> {
        let mut d = Vec::new();
        for &x in v {
            self.pr.put_i16(&mut d, x);
        }
        self.param(gid, name, 2, dims, &d)
    }

    fn float(&mut self, gid: i8, name: &str, dims: &[usize], v: &[f32]) -> Result<()> {
        let mut d = Vec::new();
        for &x in v {
            self.pr.put_f32(&mut d, x);
        }
        self.param(gid, name, 4, dims, &d)
    }

    fn strings(&mut self, gid: i8, name: &str, v: &[String]) -> Result<()> {
        let len = v.iter().map(|s| s.len()).max().unwrap_or(0).max(1);
        let mut d = Vec::new();
        for s in v {
            d.extend_from_slice(s.as_bytes());
            d.resize(d.len() + len - s.len(), b' ');
        }
        self.param(gid, name, -1, &[len, v.len()], &d)
    }

    fn finish(&mut self) {
        if let Some(at) = self.last_offset {
            self.out[at] = 0;
            self.out[at + 1] = 0;
        }
    }
}
