//! Which IMUs the synthetic lab straps on: the report's four sensors, or a full-body suit of fifteen (one per
//! segment, as commercial inertial motion-capture suits place them), so that every joint of `builtin:human` is
//! determined by a pair of sensors ([`crate::imu::body`]).

use super::imu::{ImuPlacement, default_placements, stature_scale, strapped};
use crate::imu::body::SensorPlacement;
use crate::model::Model;
use crate::{Error, Result};
use nalgebra::{Isometry3, Translation3, Vector3};
use std::fmt;
use std::str::FromStr;

/// A set of IMU placements on `builtin:human`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ImuSet {
    /// The report's sensors ([`default_placements`]): right wrist, right palm, left foot, waist (name `report`).
    #[default]
    Report,
    /// One sensor per segment ([`suit_placements`], name `suit`).
    Suit,
}

impl fmt::Display for ImuSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ImuSet::Report => "report",
            ImuSet::Suit => "suit",
        })
    }
}

impl FromStr for ImuSet {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "report" => Ok(ImuSet::Report),
            "suit" => Ok(ImuSet::Suit),
            _ => Err(Error::invalid("IMU set", format!("unknown set {s:?}; expected report or suit"))),
        }
    }
}

impl ImuSet {
    /// The placements of this set on `model` (a `builtin:human`).
    pub fn placements(self, model: &Model) -> Result<Vec<ImuPlacement>> {
        match self {
            ImuSet::Report => default_placements(model),
            ImuSet::Suit => suit_placements(model),
        }
    }
}

/// The report's four sensors ([`default_placements`]) and eleven more, every one a few degrees misaligned and
/// off its frame's origin as a strap sits (offsets for a 1.75 m subject, scaled with stature; `l_`/`r_` pairs
/// mirrored through the sagittal plane, with different misalignments):
/// - `sternum` on `torso` (the trunk frame, at the lumbar joint): 10 cm forward, 30 cm up; 7°;
/// - `head` on `head` (at the neck joint): a headband, 9 cm forward, 10 cm up; 5°;
/// - `{l,r}_upper_arm` on `{l,r}_upper_arm` (at the shoulder): lateral, 12 cm down the arm; 10°, 9°;
/// - `l_wrist`, `l_palm` (the right ones are the report's), `r_foot` (the left one is the report's);
/// - `{l,r}_thigh` on `{l,r}_thigh` (at the hip): front, 20 cm down; 8°, 11°;
/// - `{l,r}_shank` on `{l,r}_shank` (at the knee): on the shin, 12 cm down; 6°, 9°.
///
/// Errors: a model without these frames (not a `builtin:human`).
pub fn suit_placements(model: &Model) -> Result<Vec<ImuPlacement>> {
    let s = stature_scale(model)?;
    let make = |name: &str, frame: &str, offset: [f64; 3], degrees: f64, axis: [f64; 3]| {
        strapped(model, name, frame, Vector3::from(offset) * s, degrees, axis)
    };
    let report = default_placements(model)?;
    let find = |name: &str| report.iter().find(|p| p.name == name).cloned();
    // The left wrist, palm and right foot: the mirror images of the report's right wrist, palm and left foot
    // (y → −y on offsets), with their own misalignment.
    let mirror = |name: &str, frame: &str, of: &str, degrees: f64, axis: [f64; 3]| -> Result<ImuPlacement> {
        let o = find(of).ok_or_else(|| Error::invalid("IMU suit", format!("no {of} placement to mirror")))?;
        let v = o.offset / s;
        make(name, frame, [v.x, -v.y, v.z], degrees, axis)
    };
    let mut out = report.clone();
    out.extend([
        make("sternum", "torso", [0.10, 0.0, 0.30], 7.0, [0.4, 0.8, -0.45])?,
        make("head", "head", [0.09, 0.0, 0.10], 5.0, [-0.7, 0.1, 0.7])?,
        make("l_upper_arm", "l_upper_arm", [0.0, 0.05, -0.12], 10.0, [0.2, -0.5, 0.84])?,
        make("r_upper_arm", "r_upper_arm", [0.0, -0.05, -0.12], 9.0, [-0.6, 0.6, 0.5])?,
        mirror("l_wrist", "l_wrist_site", "r_wrist", 11.0, [0.5, 0.5, -0.7])?,
        mirror("l_palm", "l_palm", "r_palm", 7.0, [0.1, 0.9, 0.42])?,
        mirror("r_foot", "r_sole", "l_foot", 13.0, [-0.3, 0.7, 0.65])?,
        make("l_thigh", "l_thigh", [0.07, 0.02, -0.20], 8.0, [0.9, 0.3, 0.3])?,
        make("r_thigh", "r_thigh", [0.07, -0.02, -0.20], 11.0, [-0.2, -0.9, 0.4])?,
        make("l_shank", "l_shank", [0.05, 0.0, -0.12], 6.0, [0.5, -0.3, 0.8])?,
        make("r_shank", "r_shank", [0.05, 0.0, -0.12], 9.0, [0.3, 0.3, -0.9])?,
    ]);
    Ok(out)
}

/// The placement as [`crate::imu::body`] reads it (what a sensor-to-segment calibration would give).
pub fn sensor_placement(p: &ImuPlacement) -> SensorPlacement {
    SensorPlacement {
        name: p.name.clone(),
        frame: p.frame.clone(),
        frame_from_sensor: Isometry3::from_parts(Translation3::from(p.offset), p.frame_from_sensor),
    }
}
