//! Sensor and capture grades of the synthetic lab (`dynid sim lab --imu-grade`, `--mocap-errors`): what a lab's
//! kinematic source gets wrong, beyond its chip's noise, and how large.
//!
//! ## IMU grades ([`ImuGrade`])
//! A body-worn IMU is wrong in four ways: its chip ([`ImuErrors`]: gyroscope noise and bias instability,
//! accelerometer noise, scale and cross-axis), its **mounting** (a constant rotation between the sensor and the
//! segment that the lab's sensor-to-segment calibration did not find; the lab writes the nominal placement to
//! `imu_sensors.csv` and simulates the sensor at the misaligned one), the **soft tissue** under it (the sensor turns
//! relative to the bone as the muscles under the strap move: here a rotation about the axes of the joints between
//! the segment and its parent, proportional to those joints' angles with a coefficient drawn once per sensor, so
//! the same in every trial of the subject), and the **magnetic field** it reads (a disturbance of the earth's
//! field of the grade's size, constant over a take, of a direction drawn per sensor; dynid's suit kinematics are 6D — gyroscope and
//! accelerometer — so the magnetometer's columns are recorded for other tools and do not reach identification).
//!
//! | grade | chip (gyro noise / bias instability / acc noise) | misalignment σ per axis | soft tissue | magnetometer disturbance | class |
//! |---|---|---|---|---|---|
//! | `ideal` | none | 0 | 0 | 0 | the kinematic floor of the method itself |
//! | `research` | 0.007 °/s/√Hz / 10 °/h / 100 µg/√Hz | 3° | 0.03 rad/rad | 5 µT | Xsens MTw Awinda, APDM Opal, Noraxon: factory-calibrated, functional sensor-to-segment calibration, tight straps |
//! | `consumer` | 0.01 °/s/√Hz / 0.05 °/s/√s walk / 400 µg/√Hz ([`ImuErrors::consumer`]) | 8° | 0.06 rad/rad | 15 µT | MPU-6050/9250, BMI160 boards strapped by hand, no functional calibration |
//! | `lab` (default) | as `consumer` | 0 (exact) | 0 | no magnetometer | today's lab: consumer chips whose mounting is known exactly |
//!
//! Sources: datasheets (Xsens MTi-3/MTw: gyroscope noise 0.007–0.01 °/s/√Hz, in-run bias stability 10 °/h,
//! accelerometer noise 60–200 µg/√Hz); sensor-to-segment calibration residuals of 2–5° after functional
//! calibration and 5–10° for sensors placed by eye (Palermo et al. 2014, J Biomech 47:3106; Bouvier et al. 2015,
//! Sensors 15:18813); skin-mounted against bone-pinned sensors, a few degrees of relative rotation on the thigh
//! and shank during gait and squats (Forner-Cordero et al. 2008, J Biomech 41:2553; Cereatti et al. 2017, Gait
//! Posture 55:17); indoor field disturbances of 5–30 µT near floors and furniture (de Vries et al. 2009, Gait
//! Posture 29:535). A spec file (`--imu-grade FILE.json`) sets any of the fields ([`ImuGrade::from_json`]).
//!
//! ## Motion capture ([`MocapErrors`])
//! `white`: 0.2° white noise on every joint angle and 0.5 mm on the base position (the lab until 2026-12-25).
//! `lab` (the default): `white` plus **soft-tissue artefacts** — per joint, an error proportional to the angles
//! of the joint's own coordinates (a gain drawn once per subject and coordinate, N(0, a²) for the joint's region,
//! the same in every trial: skin markers move with the tissue in a way that repeats with the motion), and a base
//! position error proportional to the mean hip flexion. Regions and their gains a (rad of error per rad of
//! motion; m per rad for the base): hips 0.05, knees 0.035, ankles 0.035, lumbar 0.03, neck 0.02, shoulders
//! 0.08, elbows 0.04, forearm pronation 0.05, wrists 0.03; base 0.010 m/rad. At the lab's motions (joint
//! excursions of 0.5–1.5 rad) these are the published magnitudes at one σ: hip and knee errors of 2–5°
//! (Leardini et al. 2005, Gait Posture 21:212; Benoit et al. 2006, Gait Posture 24:152), humeral axial rotation
//! up to 10° (Cutti et al. 2005, Med Biol Eng Comput 43:554), pelvis markers 10–20 mm in deep hip flexion (Hara
//! et al. 2016, Sci Rep 6:21920).

use super::SimRng;
use super::imu::{ImuErrors, MagnetometerErrors};
use crate::model::{JointKind, Model, Trajectory};
use crate::{Error, Result};
use nalgebra::{UnitQuaternion, Vector3};
use serde_json::Value;
use std::path::Path;

/// What a body-worn IMU gets wrong (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct ImuGrade {
    /// `ideal`, `research`, `consumer`, `lab`, or the spec file's `name`.
    pub name: String,
    pub chip: ImuErrors,
    /// Standard deviation of each axis of the constant sensor-to-segment rotation the lab does not know, rad.
    pub misalignment_rad: f64,
    /// Standard deviation of the soft tissue's gain: the sensor turns by `c · q` about each axis of the joints
    /// between its segment and the parent segment, `c ~ N(0, gain²)` per sensor and coordinate, rad per rad.
    pub soft_tissue_gain: f64,
    /// A magnetometer's errors and the field's disturbance (µT, constant over a take, direction drawn per
    /// sensor); `None`: no magnetometer recorded.
    pub magnetometer: Option<(MagnetometerErrors, f64)>,
}

/// The names [`ImuGrade::preset`] knows.
pub const IMU_GRADES: [&str; 4] = ["ideal", "research", "consumer", "lab"];

impl ImuGrade {
    /// One of [`IMU_GRADES`] (module docs' table).
    ///
    /// # Errors
    /// An unknown name.
    pub fn preset(name: &str) -> Result<Self> {
        let deg = 1f64.to_radians();
        Ok(match name {
            "ideal" => ImuGrade {
                name: name.into(),
                chip: ImuErrors::none(),
                misalignment_rad: 0.0,
                soft_tissue_gain: 0.0,
                magnetometer: Some((MagnetometerErrors::none(), 0.0)),
            },
            "research" => ImuGrade {
                name: name.into(),
                chip: ImuErrors {
                    gyro_noise_density: 0.007 * deg,
                    gyro_bias: 0.02 * deg,
                    // Bias instability 10 °/h, reached as a random walk over 100 s.
                    gyro_bias_walk: (10.0 / 3600.0) * deg / 10.0,
                    gyro_scale: 0.001,
                    gyro_cross_axis: 0.001,
                    acc_noise_density: 100e-6 * 9.80665,
                    acc_bias: 0.01,
                    acc_bias_walk: 1e-4,
                    acc_scale: 0.001,
                    acc_cross_axis: 0.001,
                },
                misalignment_rad: 3.0 * deg,
                soft_tissue_gain: 0.03,
                magnetometer: Some((
                    MagnetometerErrors {
                        noise_density: 0.01,
                        bias: 0.2,
                        bias_walk: 0.005,
                        scale: 0.005,
                        cross_axis: 0.005,
                    },
                    5.0,
                )),
            },
            "consumer" => ImuGrade {
                name: name.into(),
                chip: ImuErrors::consumer(),
                misalignment_rad: 8.0 * deg,
                soft_tissue_gain: 0.06,
                magnetometer: Some((MagnetometerErrors::consumer(), 15.0)),
            },
            "lab" => ImuGrade {
                name: name.into(),
                chip: ImuErrors::consumer(),
                misalignment_rad: 0.0,
                soft_tissue_gain: 0.0,
                magnetometer: None,
            },
            _ => {
                return Err(Error::invalid(
                    "IMU grade",
                    format!("unknown grade {name:?}; expected one of {} or a spec file (.json)", IMU_GRADES.join(", ")),
                ));
            }
        })
    }

    /// A preset name, or a JSON spec file (`.json`, [`ImuGrade::from_json`]).
    ///
    /// # Errors
    /// An unknown name; an unreadable or invalid spec file (naming it and the field).
    pub fn parse(arg: &str) -> Result<Self> {
        if arg.ends_with(".json") {
            let text = std::fs::read_to_string(arg).map_err(|e| Error::io(Path::new(arg), e))?;
            Self::from_json(&text, arg)
        } else {
            Self::preset(arg)
        }
    }

    /// A grade from a JSON object: `base` (a preset, default `ideal`) and any of the fields, in datasheet units:
    /// `gyro_noise_deg_s_rthz`, `gyro_bias_deg_s`, `gyro_bias_instability_deg_h` (reached as a random walk over
    /// 100 s), `gyro_scale`, `gyro_cross_axis`, `acc_noise_ug_rthz`, `acc_bias_m_s2`, `acc_bias_walk_m_s2_rts`,
    /// `acc_scale`, `acc_cross_axis`, `misalignment_deg`, `soft_tissue_gain`, `mag_noise_ut_rthz`,
    /// `mag_disturbance_ut` (a magnetometer is recorded when either is given or the base has one), and `name`.
    /// `source` names the file in errors.
    ///
    /// # Errors
    /// Not a JSON object; an unknown field; a value that is not a finite number ≥ 0.
    pub fn from_json(text: &str, source: &str) -> Result<Self> {
        let v: Value = serde_json::from_str(text)
            .map_err(|e| Error::invalid(source, format!("line {}: not JSON: {e}", e.line())))?;
        let obj = v.as_object().ok_or_else(|| Error::invalid(source, "expected a JSON object of grade fields"))?;
        let base = match obj.get("base") {
            None => "ideal",
            Some(Value::String(s)) => s.as_str(),
            Some(other) => {
                return Err(Error::invalid(format!("{source}: base"), format!("expected a grade name, found {other}")));
            }
        };
        let mut g = Self::preset(base).map_err(|e| Error::invalid(format!("{source}: base"), e.to_string()))?;
        g.name = match obj.get("name") {
            None => format!("{base}+custom"),
            Some(Value::String(s)) => s.clone(),
            Some(other) => {
                return Err(Error::invalid(format!("{source}: name"), format!("expected a string, found {other}")));
            }
        };
        let deg = 1f64.to_radians();
        let mut mag = g.magnetometer.unwrap_or((MagnetometerErrors::none(), 0.0));
        let mut has_mag = g.magnetometer.is_some();
        for (key, value) in obj {
            if key == "base" || key == "name" {
                continue;
            }
            let x = value.as_f64().filter(|x| x.is_finite() && *x >= 0.0).ok_or_else(|| {
                Error::invalid(format!("{source}: {key}"), format!("expected a finite number >= 0, found {value}"))
            })?;
            match key.as_str() {
                "gyro_noise_deg_s_rthz" => g.chip.gyro_noise_density = x * deg,
                "gyro_bias_deg_s" => g.chip.gyro_bias = x * deg,
                "gyro_bias_instability_deg_h" => g.chip.gyro_bias_walk = x / 3600.0 * deg / 10.0,
                "gyro_scale" => g.chip.gyro_scale = x,
                "gyro_cross_axis" => g.chip.gyro_cross_axis = x,
                "acc_noise_ug_rthz" => g.chip.acc_noise_density = x * 1e-6 * 9.80665,
                "acc_bias_m_s2" => g.chip.acc_bias = x,
                "acc_bias_walk_m_s2_rts" => g.chip.acc_bias_walk = x,
                "acc_scale" => g.chip.acc_scale = x,
                "acc_cross_axis" => g.chip.acc_cross_axis = x,
                "misalignment_deg" => g.misalignment_rad = x * deg,
                "soft_tissue_gain" => g.soft_tissue_gain = x,
                "mag_noise_ut_rthz" => {
                    mag.0.noise_density = x;
                    has_mag = true;
                }
                "mag_disturbance_ut" => {
                    mag.1 = x;
                    has_mag = true;
                }
                _ => {
                    return Err(Error::invalid(
                        format!("{source}: {key}"),
                        "unknown field (see `dynid sim lab --help` and docs/commands.md, \"Sensor and capture grades\")",
                    ));
                }
            }
        }
        g.magnetometer = has_mag.then_some(mag);
        g.chip.validate()?;
        Ok(g)
    }

    /// The grade as truth.json records it.
    pub fn to_json(&self) -> Value {
        serde_json::json!({
            "name": self.name,
            "chip": format!("{:?}", self.chip),
            "misalignment_deg": self.misalignment_rad.to_degrees(),
            "soft_tissue_gain": self.soft_tissue_gain,
            "magnetometer": self.magnetometer.map(|(m, d)| serde_json::json!({"errors": format!("{m:?}"), "disturbance_ut": d})),
        })
    }

    /// A constant misalignment for one sensor: a rotation vector of N(0, σ²) axes (three draws, whatever σ).
    pub fn draw_misalignment(&self, rng: &mut SimRng) -> UnitQuaternion<f64> {
        let v = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * self.misalignment_rad;
        UnitQuaternion::from_scaled_axis(v)
    }
}

/// The one-degree-of-freedom coordinates (configuration index = velocity index − 1 for `builtin:human`, given
/// both) between `body`'s segment and its parent segment: the joints up the tree through massless virtual bodies.
pub fn segment_joint_coordinates(model: &Model, body: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut b = body;
    loop {
        let j = &model.joints()[b];
        match j.kind {
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => out.push((j.q_index, j.v_index)),
            JointKind::Fixed => {}
            _ => break,
        }
        match j.parent {
            Some(p) if model.bodies()[p].inertia.is_none() => b = p,
            _ => break,
        }
    }
    out
}

/// `traj` with each `(q, v)` coordinate of `gains` moved by `c · q` (and its rates by `c · v`, `c · a`): a
/// soft-tissue rotation about that joint's axis, proportional to its angle, exact in its derivatives.
pub fn with_proportional_errors(traj: &Trajectory, gains: &[(usize, usize, f64)]) -> Trajectory {
    let mut out = traj.clone();
    for i in 0..traj.len() {
        for &(qi, vi, c) in gains {
            let q = traj.q[i * traj.nq + qi];
            out.q[i * traj.nq + qi] = q + c * q;
            out.v[i * traj.nv + vi] += c * traj.v[i * traj.nv + vi];
            out.a[i * traj.nv + vi] += c * traj.a[i * traj.nv + vi];
        }
    }
    out
}

/// Motion-capture errors of the lab (`--mocap-errors`, module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MocapErrors {
    /// The true positions.
    None,
    /// 0.2° joint-angle and 0.5 mm base-position white noise.
    White,
    /// `White` plus soft-tissue artefacts.
    #[default]
    Lab,
}

impl MocapErrors {
    pub fn name(self) -> &'static str {
        match self {
            MocapErrors::None => "none",
            MocapErrors::White => "white",
            MocapErrors::Lab => "lab",
        }
    }
}

impl std::str::FromStr for MocapErrors {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "none" => Ok(MocapErrors::None),
            "white" => Ok(MocapErrors::White),
            "lab" => Ok(MocapErrors::Lab),
            _ => Err(Error::invalid("motion-capture errors", format!("{s:?} is not one of none, white, lab"))),
        }
    }
}

/// The soft-tissue gain of a `builtin:human` joint coordinate by its region (module docs), rad per rad; 0 for a
/// joint of no listed region.
pub fn soft_tissue_region_gain(joint: &str) -> f64 {
    let regions: [(&str, f64); 9] = [
        ("hip", 0.05),
        ("knee", 0.035),
        ("ankle", 0.035),
        ("lumbar", 0.03),
        ("neck", 0.02),
        ("shoulder", 0.08),
        ("elbow", 0.04),
        ("pronation", 0.05),
        ("wrist", 0.03),
    ];
    regions.iter().find(|(r, _)| joint.contains(r)).map_or(0.0, |(_, g)| *g)
}

/// The soft-tissue base-position gain, m per rad of mean hip flexion (module docs).
pub const SOFT_TISSUE_BASE_M_PER_RAD: f64 = 0.010;

/// A subject's motion-capture soft-tissue artefact: per one-DoF coordinate a gain (drawn once), and the base's
/// position gain vector along the mean hip flexion.
#[derive(Clone, Debug, PartialEq)]
pub struct SoftTissue {
    /// `(configuration index, gain)`, rad per rad.
    pub joints: Vec<(usize, f64)>,
    /// Configuration indices of the hip flexion coordinates (`*_hip_y`) whose mean drives the base error.
    pub hips: Vec<usize>,
    /// Base position error per rad of mean hip flexion, m (world axes).
    pub base: Vector3<f64>,
}

impl SoftTissue {
    /// Draws a subject's artefact on `model` (one normal per one-DoF joint in tree order, then three for the base).
    pub fn draw(model: &Model, rng: &mut SimRng) -> Self {
        let mut joints = Vec::new();
        let mut hips = Vec::new();
        for j in model.joints() {
            if let JointKind::Revolute { .. } = j.kind {
                let g = soft_tissue_region_gain(&j.name) * rng.normal();
                joints.push((j.q_index, g));
                if j.name.ends_with("hip_y") {
                    hips.push(j.q_index);
                }
            }
        }
        let base = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * (SOFT_TISSUE_BASE_M_PER_RAD / 3f64.sqrt());
        SoftTissue { joints, hips, base }
    }

    /// Moves configuration `q` (one sample) by the artefact: each joint by its gain times its angle; the
    /// free-flyer's position (its first three coordinates at `base_q`) by `base` times the mean hip angle.
    pub fn apply(&self, q: &mut [f64], base_q: Option<usize>) {
        let hip = if self.hips.is_empty() {
            0.0
        } else {
            self.hips.iter().map(|&i| q[i]).sum::<f64>() / self.hips.len() as f64
        };
        for &(i, g) in &self.joints {
            q[i] += g * q[i];
        }
        if let Some(b) = base_q {
            for k in 0..3 {
                q[b + k] += self.base[k] * hip;
            }
        }
    }
}
