//! What a kinematic source without motion capture gets wrong, stated as the session estimator's error model
//! (errors-in-variables, [`crate::dynamics::session`]): the IMU suit's grade ([`ImuGrade`]) turned into, per joint
//! the suit determines,
//! - a **constant** error shared by every trial (the sensors' unknown mounting): a priori σ = √2 × the grade's
//!   misalignment (two sensors per joint), estimated with Φ and marginalised
//!   ([`SessionOptions::kinematic_offsets`]);
//! - an error **proportional to the joint's angle**, shared by every trial (soft tissue under the straps): σ =
//!   √2 × the grade's soft-tissue gain ([`SessionOptions::kinematic_gains`]);
//! - a **time-varying** error ([`SessionOptions::kinematic_noise`]): the suit method's own floor (what it gets
//!   wrong with ideal sensors, [`suit_floor`]) and the chip's drift-corrected orientation noise, combined in
//!   quadrature, correlation time [`SUIT_ERROR_CORRELATION_S`]; propagated through the prior body's sensitivities
//!   into every trial's noise (its variance is at least what they give).
//!
//! Assumptions: joints' errors independent of each other; the chip's orientation error that of a gravity-corrected
//! integration at the IK's correction gain k (1/s): per sensor `σ² = (b/k)² + n_g²/(2k) + (n_a/g)² k/2` (b the
//! residual gyroscope bias, n_g and n_a the noise densities); the floor measured once on subjects outside any
//! evaluation (`docs/identification.md`, "What the sensors are worth").

use crate::dynamics::session::{JointNoise, KinematicNoise, KinematicOffset, SessionOptions};
use crate::imu::body::SensorPlacement;
use crate::model::{JointKind, Model};
use crate::sim::grade::ImuGrade;
use crate::{Error, Result};

/// The correlation time of the suit's time-varying joint-angle error, s: measured with ideal sensors, the error's
/// autocorrelation falls to 0.3–0.8 over 0.25 s and to about 0 over 1 s (`examples/suit_floor.rs`).
pub const SUIT_ERROR_CORRELATION_S: f64 = 0.3;

/// The suit method's own error with ideal sensors, by joint region of `builtin:human`: the RMS, over every
/// sample, coordinate and side of the region, of the processed kinematics' error in angle (rad), rate (rad/s)
/// and acceleration (rad/s²) — after the session's smoothing and differentiation, against the true motion.
/// Measured on the synthetic lab's S2 with lab seed 12 and S3 with seed 13, one repetition each, `--imu-grade
/// ideal` (subjects outside the ten the acceptance evaluates): `cargo run --release --example suit_floor -- DIR
/// S2|S3` (docs/identification.md, "What the sensors are worth"). The shoulders' figure holds one branch jump of
/// their three-angle chain (32° on one subject's left shoulder, 2.5° elsewhere). A joint of no listed region:
/// the largest.
pub fn suit_floor(joint: &str) -> [f64; 3] {
    let regions: [(&str, [f64; 3]); 9] = [
        ("lumbar", [0.85, 0.031, 0.11]),
        ("neck", [0.29, 0.011, 0.04]),
        ("shoulder", [14.54, 0.434, 12.03]),
        ("elbow", [2.51, 0.213, 1.27]),
        ("pronation", [2.02, 0.291, 2.65]),
        ("wrist", [0.51, 0.064, 0.54]),
        ("hip", [0.88, 0.170, 4.45]),
        ("knee", [0.76, 0.072, 0.61]),
        ("ankle", [0.27, 0.022, 0.20]),
    ];
    let [q, v, a] = regions.iter().find(|(r, _)| joint.contains(r)).map_or([14.54, 0.434, 12.03], |(_, d)| *d);
    [q.to_radians(), v, a]
}

/// A kinematic source's error model, as the session estimator takes it.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct KinematicErrorModel {
    pub offsets: Vec<KinematicOffset>,
    pub gains: Vec<KinematicOffset>,
    pub noise: Option<KinematicNoise>,
}

impl KinematicErrorModel {
    /// The model of a suit of `grade` (module docs) on the joints `sensors` determine: those between a sensor's
    /// segment and its parent segment, when the parent segment carries a sensor too. `correction_gain`: the IK's
    /// drift-correction gain k, 1/s (> 0).
    ///
    /// # Errors
    /// A sensor on a frame the model does not have; a gain that is not > 0.
    pub fn suit(model: &Model, sensors: &[SensorPlacement], grade: &ImuGrade, correction_gain: f64) -> Result<Self> {
        if !(correction_gain.is_finite() && correction_gain > 0.0) {
            return Err(Error::invalid(
                "IMU error model",
                format!("the correction gain must be > 0, found {correction_gain}"),
            ));
        }
        let segment = |frame: &str| -> Result<usize> {
            Ok(crate::imu::body::rigid_body(model, model.frames()[model.frame_id(frame)?].body))
        };
        let sensored: Vec<usize> = sensors.iter().map(|s| segment(&s.frame)).collect::<Result<_>>()?;
        let chip = {
            let c = &grade.chip;
            let k = correction_gain;
            let g = crate::dynamics::GRAVITY.norm();
            ((c.gyro_bias / k).powi(2)
                + c.gyro_noise_density.powi(2) / (2.0 * k)
                + (c.acc_noise_density / g).powi(2) * k / 2.0)
                .sqrt()
        };
        let mut out = KinematicErrorModel::default();
        let mut noise = Vec::new();
        let mut seen = std::collections::HashSet::new();
        for &body in &sensored {
            if !seen.insert(body) {
                continue;
            }
            // The joints up to the parent segment (through massless virtual bodies).
            let mut joints = Vec::new();
            let mut b = body;
            let parent_segment = loop {
                let j = &model.joints()[b];
                if matches!(j.kind, JointKind::Revolute { .. } | JointKind::Prismatic { .. }) {
                    joints.push(j.name.clone());
                } else if !matches!(j.kind, JointKind::Fixed) {
                    break None;
                }
                match j.parent {
                    Some(p) if model.bodies()[p].inertia.is_none() => b = p,
                    Some(p) => break Some(crate::imu::body::rigid_body(model, p)),
                    None => break None,
                }
            };
            if !parent_segment.is_some_and(|p| sensored.contains(&p)) {
                continue;
            }
            for name in joints {
                let sqrt2 = std::f64::consts::SQRT_2;
                if grade.misalignment_rad > 0.0 {
                    out.offsets.push(KinematicOffset { joint: name.clone(), sd: sqrt2 * grade.misalignment_rad });
                }
                if grade.soft_tissue_gain > 0.0 {
                    out.gains.push(KinematicOffset { joint: name.clone(), sd: sqrt2 * grade.soft_tissue_gain });
                }
                let [q, v, a] = suit_floor(&name);
                noise.push(JointNoise { joint: name, sd: [(q * q + 2.0 * chip * chip).sqrt(), v, a] });
            }
        }
        out.noise =
            (!noise.is_empty()).then_some(KinematicNoise { joints: noise, correlation_s: SUIT_ERROR_CORRELATION_S });
        Ok(out)
    }

    /// The model of skin-marker motion capture on `model` (`builtin:human` joint names): per one-degree-of-freedom
    /// joint a shared error proportional to its angle of the published soft-tissue size of its region
    /// ([`crate::sim::grade::soft_tissue_region_gain`], σ = the gain's spread), estimated and marginalised. Joints of
    /// no listed region get none.
    pub fn skin_markers(model: &Model) -> Self {
        let gains = model
            .joints()
            .iter()
            .filter(|j| matches!(j.kind, JointKind::Revolute { .. }))
            .filter_map(|j| {
                let g = crate::sim::grade::soft_tissue_region_gain(&j.name);
                (g > 0.0).then(|| KinematicOffset { joint: j.name.clone(), sd: g })
            })
            .collect();
        KinematicErrorModel { offsets: Vec::new(), gains, noise: None }
    }

    /// Sets the estimator's error model: the offsets join those already listed (a joint listed twice keeps the
    /// larger σ), the gains and the noise replace theirs.
    pub fn apply(&self, options: &mut SessionOptions) {
        for o in &self.offsets {
            match options.kinematic_offsets.iter_mut().find(|x| x.joint == o.joint) {
                Some(x) => x.sd = x.sd.max(o.sd),
                None => options.kinematic_offsets.push(o.clone()),
            }
        }
        options.kinematic_gains = self.gains.clone();
        options.kinematic_noise = self.noise.clone();
    }

    /// The model as the identification JSON records it (degrees; gains rad per rad).
    pub fn to_json(&self) -> serde_json::Value {
        let list = |v: &[KinematicOffset], deg: bool| {
            v.iter()
                .map(|o| serde_json::json!({"joint": o.joint, "sd": if deg { o.sd.to_degrees() } else { o.sd }}))
                .collect::<Vec<_>>()
        };
        serde_json::json!({
            "offsets_deg": list(&self.offsets, true),
            "gains": list(&self.gains, false),
            "noise": self.noise.as_ref().map(|n| n.joints.iter().map(|j| serde_json::json!({
                "joint": j.joint, "angle_deg": j.sd[0].to_degrees(), "rate_rad_s": j.sd[1], "acceleration_rad_s2": j.sd[2],
            })).collect::<Vec<_>>()),
            "noise_correlation_s": self.noise.as_ref().map(|n| n.correlation_s),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The suit's fifteen sensors determine all thirty joints of `builtin:human`; the consumer grade's model has
    /// √2 × its misalignment and soft-tissue gain on each, and its time-varying angle error is the floor and the
    /// chip's drift-corrected error in quadrature (√2 of one sensor's: `(b/k)² + n²/(2k) + (n_a/g)² k/2`); the
    /// `lab` grade has neither offsets nor gains, and the ideal grade's noise is the floor.
    #[test]
    fn the_suit_model_follows_the_grade() {
        let model = crate::model::builtin("human:mass=70,height=1.75,sex=male").unwrap();
        let sensors: Vec<SensorPlacement> = crate::sim::suit::ImuSet::Suit
            .placements(&model)
            .unwrap()
            .iter()
            .map(crate::sim::suit::sensor_placement)
            .collect();
        let consumer = ImuGrade::preset("consumer").unwrap();
        let m = KinematicErrorModel::suit(&model, &sensors, &consumer, 1.0).unwrap();
        assert_eq!(m.offsets.len(), 30);
        assert_eq!(m.gains.len(), 30);
        let noise = m.noise.as_ref().unwrap();
        assert_eq!(noise.joints.len(), 30);
        let c = &consumer.chip;
        let g = crate::dynamics::GRAVITY.norm();
        let chip =
            (c.gyro_bias.powi(2) + c.gyro_noise_density.powi(2) / 2.0 + (c.acc_noise_density / g).powi(2) / 2.0).sqrt();
        for (o, n) in m.offsets.iter().zip(&noise.joints) {
            assert!((o.sd - 2f64.sqrt() * 8f64.to_radians()).abs() < 1e-12, "{o:?}");
            let floor = suit_floor(&n.joint);
            assert!((n.sd[0] - (floor[0].powi(2) + 2.0 * chip * chip).sqrt()).abs() < 1e-12, "{n:?}");
            assert_eq!(&n.sd[1..], &floor[1..]);
        }
        assert!(m.gains.iter().all(|o| (o.sd - 2f64.sqrt() * 0.06).abs() < 1e-12));
        let lab = KinematicErrorModel::suit(&model, &sensors, &ImuGrade::preset("lab").unwrap(), 1.0).unwrap();
        assert!(lab.offsets.is_empty() && lab.gains.is_empty());
        let ideal = KinematicErrorModel::suit(&model, &sensors, &ImuGrade::preset("ideal").unwrap(), 1.0).unwrap();
        for n in &ideal.noise.unwrap().joints {
            assert_eq!(n.sd, suit_floor(&n.joint), "{}", n.joint);
        }
        // The report's four sensors determine only the right wrist's joints (palm on wrist).
        let four: Vec<SensorPlacement> = sensors
            .iter()
            .filter(|s| super::super::ladder::REPORT_SENSORS.contains(&s.name.as_str()))
            .cloned()
            .collect();
        let m = KinematicErrorModel::suit(&model, &four, &consumer, 1.0).unwrap();
        assert!(m.offsets.len() < 5, "{:?}", m.offsets);
        // Applied, the offsets join those listed (the larger σ kept) and the gains and noise are set.
        let mut options = SessionOptions {
            kinematic_offsets: vec![KinematicOffset { joint: "l_knee".into(), sd: 1.0 }],
            ..Default::default()
        };
        KinematicErrorModel::suit(&model, &sensors, &consumer, 1.0).unwrap().apply(&mut options);
        assert_eq!(options.kinematic_offsets.len(), 30);
        assert_eq!(options.kinematic_offsets.iter().find(|o| o.joint == "l_knee").unwrap().sd, 1.0);
        assert_eq!(options.kinematic_gains.len(), 30);
        assert!(options.kinematic_noise.is_some());
        assert!(KinematicErrorModel::suit(&model, &sensors, &consumer, 0.0).is_err());
    }
}
