//! Force plates: the `FORCE_PLATFORM` group and the wrench each plate measures, for TYPE 1, 2, 3 and 4.
//!
//! ## Geometry
//! The plate axes come from `FORCE_PLATFORM:CORNERS` (lab frame; corner 1 in the plate's +x +y quadrant, then
//! 2, 3, 4 around the plate): x along corner 1 − corner 2, z = x × (corner 1 − corner 4), y = z × x, each unit
//! length — the construction ezc3d and BTK use. With the usual numbering (clockwise seen from above) the plate's
//! z axis points down into the floor. `FORCE_PLATFORM:ORIGIN` is the vector from the sensor origin (where a force
//! produces no moment) to the centre of the working surface, in plate axes; the surface centre is the mean of the
//! four corners.
//!
//! ## What each type's channels are
//! - TYPE 1: Fx, Fy, Fz (N), the centre of pressure x, y (length units, plate axes, relative to the surface centre)
//!   and the free moment Tz (N·length unit) about the plate z axis through the centre of pressure.
//! - TYPE 2: Fx, Fy, Fz, Mx, My, Mz about the sensor origin, plate axes.
//! - TYPE 3 (Kistler, 8 channels): fx12, fx34, fy14, fy23, fz1, fz2, fz3, fz4; `ORIGIN` holds the sensor offsets
//!   a, b and az0: Fx = fx12 + fx34, Fy = fy14 + fy23, Fz = Σ fzᵢ, Mx = b (fz1 + fz2 − fz3 − fz4),
//!   My = a (fz2 + fz3 − fz1 − fz4), Mz = b (fx34 − fx12) + a (fy14 − fy23) about the sensor plane centre.
//! - TYPE 4: as TYPE 2 after the 6 × 6 `CAL_MATRIX` (stored column-major, `(6, 6, USED)`) multiplies the channel
//!   vector: `[F; M] = CAL · channels`, as ezc3d and BTK apply it. This is why sample10 reads a peak Fz of 390 N as
//!   TYPE 4 and 398 N as TYPE 2: TYPE 2 keeps only the diagonal sensitivities (folded into `ANALOG:SCALE`), TYPE 4
//!   also removes the cross-talk between channels.
//!
//! ## The wrench reported
//! Force and moment are what the plate measures, in the sign convention of its channels (AMTI-style TYPE 2/4
//! plates report the ground reaction: a standing person gives a negative plate-axis Fz, a positive lab Fz),
//! rotated to the lab frame, with the moment transported from the sensor origin to the surface centre: `M_c = M_o + F × ORIGIN`
//! (ezc3d's `force`, `moment` and `center_of_pressure`, in N, N·m and m). The centre of pressure lies on the
//! surface: in plate axes `(−M_c,y / F_z, M_c,x / F_z, 0)` from the surface centre; it is NaN when
//! `|F_z| < WrenchOptions::cop_min_force_n` (10 N by default: below that the ratio is dominated by noise).
//!
//! ## `FORCE_PLATFORM:ZERO`
//! The frame range (1-based, of the stored frames) over which the plate was unloaded. dynid subtracts the mean of
//! each plate channel over that range only when asked ([`WrenchOptions::zero_baseline`]): neither ezc3d nor
//! BTK's wrench filter applies it, acquisition systems (Vicon, Motion Analysis) already zero the stored
//! signals and write a default range such as `[1, 10]` whatever the trial, and a range during which someone stands
//! on the plate would corrupt every sample. The CoP channels of a TYPE-1 plate are never zeroed.

use super::bytes::err;
use super::{C3d, Parameters};
use crate::Result;
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

const S: &str = "force plate";

/// How plate wrenches are computed.
#[derive(Clone, Debug, PartialEq)]
pub struct WrenchOptions {
    /// Subtract each plate channel's mean over the `FORCE_PLATFORM:ZERO` frame range (default false, see the
    /// module docs).
    pub zero_baseline: bool,
    /// The centre of pressure is NaN when the plate-normal force is below this, N (default 10).
    pub cop_min_force_n: f64,
}

impl Default for WrenchOptions {
    fn default() -> Self {
        WrenchOptions { zero_baseline: false, cop_min_force_n: 10.0 }
    }
}

/// One force plate's description, lengths in metres.
#[derive(Clone, Debug, PartialEq)]
pub struct ForcePlate {
    /// 1-based plate number.
    pub index: usize,
    /// `FORCE_PLATFORM:TYPE` (1, 2, 3 or 4).
    pub plate_type: i64,
    /// `FORCE_PLATFORM:CHANNEL`: 1-based analog channel numbers, 6 (TYPE 1, 2, 4) or 8 (TYPE 3).
    pub channels: Vec<usize>,
    /// `FORCE_PLATFORM:CORNERS`, lab frame, m.
    pub corners: [[f64; 3]; 4],
    /// `FORCE_PLATFORM:ORIGIN` after the sign correction, plate axes, m (see the module docs of `c3d`).
    pub origin: [f64; 3],
    /// `FORCE_PLATFORM:ORIGIN` as stored, m.
    pub origin_stored: [f64; 3],
    /// Whether the stored origin had z > 0 and was negated.
    pub origin_sign_corrected: bool,
    /// `FORCE_PLATFORM:CAL_MATRIX` for this plate, row-major (`out[i] = Σ_j cal[i][j] · channel[j]`), when stored
    /// with 6 × 6 entries; applied only for TYPE 4 (an empty `CAL_MATRIX` on a TYPE-4 plate means identity).
    pub cal_matrix: Option<[[f64; 6]; 6]>,
    /// `FORCE_PLATFORM:ZERO` when it is a valid range `1 <= first <= last`.
    pub zero: Option<[u64; 2]>,
}

impl ForcePlate {
    /// The centre of the working surface (mean of the corners), lab frame, m. Moments are reported about it.
    pub fn centre(&self) -> [f64; 3] {
        let mut c = [0.0; 3];
        for k in &self.corners {
            for j in 0..3 {
                c[j] += k[j] / 4.0;
            }
        }
        c
    }

    /// The rotation from plate axes to lab axes (its columns are the plate's x, y, z in the lab frame).
    pub fn rotation(&self) -> Matrix3<f64> {
        let c = |i: usize| Vector3::from(self.corners[i]);
        let x = c(0) - c(1);
        let z = x.cross(&(c(0) - c(3)));
        let y = z.cross(&x);
        Matrix3::from_columns(&[x.normalize(), y.normalize(), z.normalize()])
    }

    /// The sensor origin in the lab frame, m: the surface centre minus the rotated `ORIGIN`.
    pub fn sensor_origin(&self) -> [f64; 3] {
        let o = Vector3::from(self.centre()) - self.rotation() * Vector3::from(self.origin);
        [o.x, o.y, o.z]
    }

    pub(crate) fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "index": self.index,
            "type": self.plate_type,
            "channels": self.channels,
            "corners_m": self.corners,
            "centre_m": self.centre(),
            "origin_m": self.origin,
            "origin_stored_m": self.origin_stored,
            "origin_sign_corrected": self.origin_sign_corrected,
            "cal_matrix": self.cal_matrix,
            "zero": self.zero,
        })
    }
}

/// One plate's wrench at every analog sample (all vectors lab frame).
#[derive(Clone, Debug, PartialEq)]
pub struct PlateWrench {
    /// 1-based plate number.
    pub plate: usize,
    /// The point moments are taken about: the centre of the working surface, m.
    pub reference_point: [f64; 3],
    /// Force the plate measures, N, `[sample]`.
    pub force: Vec<[f64; 3]>,
    /// Moment about `reference_point`, N·m, `[sample]`.
    pub moment: Vec<[f64; 3]>,
    /// Centre of pressure, m, `[sample]`; NaN below the force threshold.
    pub cop: Vec<[f64; 3]>,
    /// The free moment (about the plate normal through the centre of pressure), N·m, `[sample]`; NaN when the
    /// centre of pressure is.
    pub free_moment: Vec<[f64; 3]>,
}

fn channel_count(t: i64) -> Option<usize> {
    match t {
        1 | 2 | 4 => Some(6),
        3 => Some(8),
        _ => None,
    }
}

pub(crate) fn extract(c3d: &C3d) -> Result<Vec<ForcePlate>> {
    let p: &Parameters = c3d.parameters();
    let file = c3d.name();
    let Some(used) = p.ints("FORCE_PLATFORM:USED").and_then(|v| v.first().copied()) else { return Ok(Vec::new()) };
    if used <= 0 {
        return Ok(Vec::new());
    }
    let used = used as usize;
    let m = c3d.length_unit().metres;
    let nan = c3d.analog().channels.len();
    let types = p.ints("FORCE_PLATFORM:TYPE").unwrap_or_default();
    let chan = p.get("FORCE_PLATFORM:CHANNEL");
    let corners = p.reals("FORCE_PLATFORM:CORNERS").unwrap_or_default();
    let origins = p.reals("FORCE_PLATFORM:ORIGIN");
    let cal = p.get("FORCE_PLATFORM:CAL_MATRIX");
    let zero = p.ints("FORCE_PLATFORM:ZERO").unwrap_or_default();
    let mut out = Vec::with_capacity(used.min(types.len()));
    for k in 0..used {
        let plate = k + 1;
        let field = |name: &str| format!("FORCE_PLATFORM:{name}");
        let t = *types.get(k).ok_or_else(|| {
            err(file, S, field("TYPE"), format!("plate {plate}: USED is {used} but TYPE has {} values", types.len()))
        })?;
        let nch = channel_count(t).ok_or_else(|| {
            err(file, S, field("TYPE"), format!("plate {plate}: TYPE {t} is not supported (1, 2, 3 and 4 are)"))
        })?;
        let chan =
            chan.ok_or_else(|| err(file, S, field("CHANNEL"), format!("plate {plate}: the parameter is missing")))?;
        let idx = chan.ints();
        let stride = if chan.dims.len() >= 2 {
            chan.dims[0]
        } else if used == 1 {
            idx.len()
        } else {
            nch
        };
        if stride < nch || idx.len() < k * stride + nch {
            return Err(err(
                file,
                S,
                field("CHANNEL"),
                format!("plate {plate} (TYPE {t}) needs {nch} channel numbers, CHANNEL has dimensions {:?}", chan.dims),
            ));
        }
        let mut channels = Vec::with_capacity(nch);
        for (j, &c) in idx[k * stride..k * stride + nch].iter().enumerate() {
            if c < 1 || c as usize > nan {
                return Err(err(
                    file,
                    S,
                    field("CHANNEL"),
                    format!("plate {plate} channel {}: analog channel {c}, the file has channels 1..={nan}", j + 1),
                ));
            }
            channels.push(c as usize);
        }
        if corners.len() < 12 * (k + 1) {
            return Err(err(
                file,
                S,
                field("CORNERS"),
                format!("plate {plate} needs {} values, CORNERS has {}", 12 * (k + 1), corners.len()),
            ));
        }
        let mut cs = [[0.0; 3]; 4];
        for (i, c) in cs.iter_mut().enumerate() {
            for (j, v) in c.iter_mut().enumerate() {
                *v = corners[12 * k + 3 * i + j] * m;
            }
        }
        let origin_stored = match &origins {
            Some(o) if o.len() >= 3 * (k + 1) => [o[3 * k] * m, o[3 * k + 1] * m, o[3 * k + 2] * m],
            _ if t == 1 => [0.0; 3],
            Some(o) => {
                return Err(err(
                    file,
                    S,
                    field("ORIGIN"),
                    format!("plate {plate} needs {} values, ORIGIN has {}", 3 * (k + 1), o.len()),
                ));
            }
            None => return Err(err(file, S, field("ORIGIN"), format!("plate {plate}: the parameter is missing"))),
        };
        let flip = origin_stored[2] > 0.0;
        let origin = match (flip, t) {
            (false, _) => origin_stored,
            (true, 3) => [origin_stored[0], origin_stored[1], -origin_stored[2]],
            (true, _) => origin_stored.map(|x| -x),
        };
        let cal_matrix = match cal {
            Some(c) if c.dims.len() >= 2 && c.dims[0] == 6 && c.dims[1] == 6 && c.len() >= 36 * (k + 1) => {
                let v = c.reals();
                let mut mtx = [[0.0; 6]; 6];
                for (i, row) in mtx.iter_mut().enumerate() {
                    for (j, x) in row.iter_mut().enumerate() {
                        *x = v[36 * k + 6 * j + i];
                    }
                }
                Some(mtx)
            }
            Some(c) if t == 4 && c.is_empty() => {
                let mut mtx = [[0.0; 6]; 6];
                for (i, row) in mtx.iter_mut().enumerate() {
                    row[i] = 1.0;
                }
                Some(mtx)
            }
            _ if t == 4 => {
                return Err(err(
                    file,
                    S,
                    field("CAL_MATRIX"),
                    format!(
                        "plate {plate} is TYPE 4 and needs a (6, 6, {used}) CAL_MATRIX, found dimensions {:?}",
                        cal.map(|c| c.dims.clone())
                    ),
                ));
            }
            _ => None,
        };
        let zero = (zero.len() >= 2 && zero[0] >= 1 && zero[1] >= zero[0]).then(|| [zero[0] as u64, zero[1] as u64]);
        let fp = ForcePlate {
            index: plate,
            plate_type: t,
            channels,
            corners: cs,
            origin,
            origin_stored,
            origin_sign_corrected: flip,
            cal_matrix,
            zero,
        };
        let r = fp.rotation();
        if !r.iter().all(|x| x.is_finite()) {
            return Err(err(file, S, field("CORNERS"), format!("plate {plate}: the corners do not span a plane")));
        }
        out.push(fp);
    }
    Ok(out)
}

pub(crate) fn wrench(c3d: &C3d, plate: &ForcePlate, opt: &WrenchOptions) -> Result<PlateWrench> {
    let a = c3d.analog();
    let n = a.samples();
    let m = c3d.length_unit().metres;
    let nch = plate.channels.len();
    let cols: Vec<usize> = plate.channels.iter().map(|c| c - 1).collect();
    // Baseline per plate channel.
    let mut base = vec![0.0; nch];
    if opt.zero_baseline
        && let Some([z0, z1]) = plate.zero
    {
        let spf = a.samples_per_frame as u64;
        let (s0, s1) = ((z0 - 1) * spf, z1 * spf);
        if s1 <= n as u64 && s1 > s0 {
            for (j, &c) in cols.iter().enumerate() {
                if plate.plate_type == 1 && (j == 3 || j == 4) {
                    continue;
                }
                let sum: f64 = (s0..s1).map(|i| a.sample(i as usize)[c]).sum();
                base[j] = sum / (s1 - s0) as f64;
            }
        } else {
            return Err(err(
                c3d.name(),
                S,
                "FORCE_PLATFORM:ZERO",
                format!(
                    "plate {}: frames {z0}..={z1} are outside the {} stored frames",
                    plate.index,
                    c3d.points().frames()
                ),
            ));
        }
    }
    let r = plate.rotation();
    let centre = Vector3::from(plate.centre());
    let origin = Vector3::from(plate.origin);
    let cal = plate.cal_matrix.filter(|_| plate.plate_type == 4).map(|c| Matrix6::from_fn(|i, j| c[i][j]));
    let mut w = PlateWrench {
        plate: plate.index,
        reference_point: plate.centre(),
        force: Vec::with_capacity(n),
        moment: Vec::with_capacity(n),
        cop: Vec::with_capacity(n),
        free_moment: Vec::with_capacity(n),
    };
    let mut ch = [0.0f64; 8];
    for i in 0..n {
        let s = a.sample(i);
        for j in 0..nch {
            ch[j] = s[cols[j]] - base[j];
        }
        // Force and moment about the surface centre, plate axes, N and N·m.
        let (f, mc) = match plate.plate_type {
            1 => {
                let f = Vector3::new(ch[0], ch[1], ch[2]);
                let r_cop = Vector3::new(ch[3] * m, ch[4] * m, 0.0);
                (f, r_cop.cross(&f) + Vector3::new(0.0, 0.0, ch[5] * m))
            }
            3 => {
                let (fa, fb, az0) = (origin.x, origin.y, origin.z);
                let f = Vector3::new(ch[0] + ch[1], ch[2] + ch[3], ch[4] + ch[5] + ch[6] + ch[7]);
                let mo = Vector3::new(
                    fb * (ch[4] + ch[5] - ch[6] - ch[7]),
                    fa * (ch[5] + ch[6] - ch[4] - ch[7]),
                    fb * (ch[1] - ch[0]) + fa * (ch[2] - ch[3]),
                );
                (f, mo + f.cross(&Vector3::new(0.0, 0.0, az0)))
            }
            _ => {
                let mut v = Vector6::new(ch[0], ch[1], ch[2], ch[3], ch[4], ch[5]);
                if let Some(c) = &cal {
                    v = c * v;
                }
                let f = Vector3::new(v[0], v[1], v[2]);
                let mo = Vector3::new(v[3], v[4], v[5]) * m;
                (f, mo + f.cross(&origin))
            }
        };
        let (cop, tz) = if f.z.abs() >= opt.cop_min_force_n && f.z.is_finite() {
            let p = Vector3::new(-mc.y / f.z, mc.x / f.z, 0.0);
            let free = mc - p.cross(&f);
            (centre + r * p, r * Vector3::new(0.0, 0.0, free.z))
        } else {
            (Vector3::repeat(f64::NAN), Vector3::repeat(f64::NAN))
        };
        let fl = r * f;
        let ml = r * mc;
        w.force.push([fl.x, fl.y, fl.z]);
        w.moment.push([ml.x, ml.y, ml.z]);
        w.cop.push([cop.x, cop.y, cop.z]);
        w.free_moment.push([tz.x, tz.y, tz.z]);
    }
    Ok(w)
}
