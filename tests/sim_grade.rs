//! The lab's sensor and capture grades (`sim::grade`): the `lab` grade leaves the recordings as they were, a
//! graded suit is mounted as truth.json says and drawn at the grade's size, magnetometers read the disturbed
//! field, motion capture's soft-tissue artefact is the gain truth.json states, and spec files are read or refused
//! naming the field.

use dynid::model::Model;
use dynid::sim::grade::{ImuGrade, MocapErrors};
use dynid::sim::lab::{LabConfig, record_lab};
use dynid::sim::subject::SubjectProfile;
use dynid::sim::suit::ImuSet;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dynid-grade-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn suit(grade: &str) -> LabConfig {
    let mut c = LabConfig::new(vec!["warmup".into()], SubjectProfile::builtin("S2").unwrap(), 5);
    c.repetitions = 1;
    c.imu_set = ImuSet::Suit;
    c.set_imu_grade(ImuGrade::preset(grade).unwrap());
    c
}

fn motions(dir: &Path) -> Vec<PathBuf> {
    let m = std::fs::read_to_string(dir.join("manifest.csv")).unwrap();
    m.lines().skip(1).map(|l| dir.join(l.split(',').next().unwrap())).collect()
}

fn truth(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap()
}

/// A spec file of the `lab` grade's values (no mounting error, no soft tissue, no magnetometer) records the same
/// IMU files as the preset, and switching motion capture's soft tissue off changes mocap.csv only: each error
/// draws from its own stream.
#[test]
fn each_error_draws_from_its_own_stream() {
    let (a, b) = (tmp("lab"), tmp("spec"));
    record_lab(&suit("lab"), &a, &mut |_, _| {}).unwrap();
    let mut c = suit("lab");
    let spec = ImuGrade::from_json(r#"{"base": "lab", "name": "lab-copy"}"#, "spec.json").unwrap();
    assert_eq!(spec.chip, ImuGrade::preset("lab").unwrap().chip);
    c.set_imu_grade(spec);
    c.set_mocap_errors(MocapErrors::White);
    record_lab(&c, &b, &mut |_, _| {}).unwrap();
    let (ma, mb) = (motions(&a), motions(&b));
    assert_eq!(ma.len(), 6);
    let mut mocap_differs = false;
    for (x, y) in ma.iter().zip(&mb) {
        for e in std::fs::read_dir(x).unwrap() {
            let name = e.unwrap().file_name().into_string().unwrap();
            let (fx, fy) = (std::fs::read(x.join(&name)).unwrap(), std::fs::read(y.join(&name)).unwrap());
            if name == "mocap.csv" {
                mocap_differs |= fx != fy;
            } else {
                assert_eq!(fx, fy, "{name} of {} differs", x.display());
            }
        }
    }
    assert!(mocap_differs, "the soft tissue changed nothing: the test is not testing");
    assert_eq!(truth(&a)["measurement_errors"]["mocap"], "lab");
    assert_eq!(truth(&b)["measurement_errors"]["mocap"], "white");
    for d in [a, b] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The consumer grade's sensors sit where truth.json says, away from imu_sensors.csv's nominal placements by
/// rotations of the grade's size (8° per axis: the angle's RMS over the 15 sensors is √3 · 8° = 13.9°, within
/// the sampling spread of 15 draws), with soft-tissue gains of the grade's size; their magnetometers read the
/// earth's 50 µT disturbed by 15 µT (the readings' norm moves by up to 15 µT, not more); the ideal grade's read
/// 50 µT exactly and its sensors sit at the nominal placement.
#[test]
fn graded_sensors_are_mounted_and_read_as_drawn() {
    use nalgebra::{Quaternion, UnitQuaternion};
    for (grade, sigma) in [("consumer", 8f64), ("ideal", 0.0)] {
        let dir = tmp(grade);
        record_lab(&suit(grade), &dir, &mut |_, _| {}).unwrap();
        let t = truth(&dir);
        let sensors = dynid::imu::body::read_sensor_placements(&dir.join("imu_sensors.csv")).unwrap();
        let mounting = t["imu_mounting"].as_array().unwrap();
        assert_eq!(mounting.len(), 15);
        let mut sq = 0.0;
        let mut gains = Vec::new();
        for (s, m) in sensors.iter().zip(mounting) {
            assert_eq!(m["name"], s.name.as_str());
            let w: Vec<f64> =
                m["true_frame_from_sensor_wxyz"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            let actual = UnitQuaternion::from_quaternion(Quaternion::new(w[0], w[1], w[2], w[3]));
            sq += actual.angle_to(&s.frame_from_sensor.rotation).to_degrees().powi(2);
            gains.extend(m["soft_tissue_gains"].as_array().unwrap().iter().map(|g| g["gain"].as_f64().unwrap()));
        }
        let rms = (sq / 15.0).sqrt();
        eprintln!("{grade}: misalignment RMS {rms:.2}°, {} soft-tissue gains", gains.len());
        if sigma == 0.0 {
            assert!(rms < 1e-9 && gains.is_empty(), "{grade}: {rms}° {gains:?}");
        } else {
            assert!((rms / (3f64.sqrt() * sigma) - 1.0).abs() < 0.4, "{grade}: misalignment RMS {rms}°");
            let g_rms = (gains.iter().map(|g| g * g).sum::<f64>() / gains.len() as f64).sqrt();
            assert!(
                gains.len() > 20 && (g_rms / 0.06 - 1.0).abs() < 0.4,
                "{grade}: gains {g_rms} over {}",
                gains.len()
            );
        }
        let earth = dynid::sim::imu::default_earth_field(&dynid::dynamics::GRAVITY).unwrap().norm();
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for m in motions(&dir) {
            for s in &sensors {
                let rec = dynid::imu::csv::read_imu_csv(&m.join(format!("imu_{}.csv", s.name))).unwrap();
                for b in rec.mag.expect("the grade records a magnetometer") {
                    let n = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
                    lo = lo.min(n);
                    hi = hi.max(n);
                }
            }
        }
        eprintln!("{grade}: |m| {lo:.2}–{hi:.2} µT (earth {earth:.2})");
        if sigma == 0.0 {
            assert!((lo - earth).abs() < 1e-9 && (hi - earth).abs() < 1e-9, "{lo} {hi}");
        } else {
            assert!(hi - lo > 5.0 && lo > earth - 15.0 - 2.0 && hi < earth + 15.0 + 2.0, "{lo} {hi}");
        }
        let _ = std::fs::remove_dir_all(dir);
    }
    // The lab grade records no magnetometer.
    let dir = tmp("nomag");
    record_lab(&suit("lab"), &dir, &mut |_, _| {}).unwrap();
    let m = &motions(&dir)[0];
    let rec = dynid::imu::csv::read_imu_csv(&m.join("imu_waist.csv")).unwrap();
    assert!(rec.mag.is_none());
    let _ = std::fs::remove_dir_all(dir);
}

/// Motion capture's soft-tissue artefact is, per joint, the gain truth.json states times the true angle: the
/// least-squares slope of (mocap − truth) on the true angle over every sample of the session recovers each gain
/// (within 4 standard errors, the 0.2° white noise the only scatter; a joint the motions never move has none);
/// with `white` every slope is zero within them.
#[test]
fn the_mocap_soft_tissue_artefact_is_the_stated_gain_times_the_angle() {
    for errors in [MocapErrors::Lab, MocapErrors::White] {
        let dir = tmp(errors.name());
        let mut c = suit("lab");
        c.imu_errors = None;
        c.set_mocap_errors(errors);
        record_lab(&c, &dir, &mut |_, _| {}).unwrap();
        let model = Model::load(dir.join("S2.urdf").to_str().unwrap(), &Default::default()).unwrap();
        let t = truth(&dir);
        let stated: Vec<(usize, f64)> = match errors {
            MocapErrors::Lab => t["mocap_soft_tissue"]["joint_gains"]
                .as_array()
                .unwrap()
                .iter()
                .map(|g| (g["q_index"].as_u64().unwrap() as usize, g["gain"].as_f64().unwrap()))
                .collect(),
            _ => {
                assert!(t["mocap_soft_tissue"].is_null());
                model
                    .joints()
                    .iter()
                    .filter(|j| matches!(j.kind, dynid::model::JointKind::Revolute { .. }))
                    .map(|j| (j.q_index, 0.0))
                    .collect()
            }
        };
        assert_eq!(stated.len(), 30);
        let mut sums = vec![(0.0f64, 0.0f64, 0.0f64); stated.len()];
        for m in motions(&dir) {
            let read =
                |f: &str| dynid::io::csv::read_trajectory(&m.join(f), &model, &Default::default()).unwrap().trajectory;
            let (mocap, truth) = (read("mocap.csv"), read("truth.csv"));
            for i in 0..truth.len() {
                for (k, &(qi, _)) in stated.iter().enumerate() {
                    let x = truth.q[i * truth.nq + qi];
                    let e = mocap.q[i * mocap.nq + qi] - x;
                    sums[k].0 += x * e;
                    sums[k].1 += x * x;
                    sums[k].2 += e * e;
                }
            }
        }
        let noise = dynid::sim::lab::MOCAP_JOINT_NOISE_RAD;
        let mut moved = 0;
        for (k, &(qi, gain)) in stated.iter().enumerate() {
            let (xe, xx, _) = sums[k];
            if xx < 1e-12 {
                continue; // a joint the motions never move: its artefact is zero
            }
            let slope = xe / xx;
            let se = noise / xx.sqrt();
            assert!(
                (slope - gain).abs() < 4.0 * se + 1e-3 * gain.abs(),
                "{}: q{qi} slope {slope} against {gain} ± {se}",
                errors.name()
            );
            if gain.abs() > 10.0 * se {
                moved += 1;
            }
        }
        if errors == MocapErrors::Lab {
            assert!(moved > 15, "only {moved} joints carry a visible artefact");
        }
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// Spec files: a base grade and any field in datasheet units; unknown fields, negative or non-numeric values, an
/// unknown base and text that is not JSON are refused naming the file and the field.
#[test]
fn grade_spec_files_are_read_and_bad_ones_refused() {
    let g = ImuGrade::from_json(
        r#"{"base": "research", "name": "our suit", "misalignment_deg": 5, "gyro_noise_deg_s_rthz": 0.02, "mag_disturbance_ut": 30}"#,
        "suit.json",
    )
    .unwrap();
    assert_eq!(g.name, "our suit");
    assert!((g.misalignment_rad - 5f64.to_radians()).abs() < 1e-15);
    assert!((g.chip.gyro_noise_density - 0.02f64.to_radians()).abs() < 1e-15);
    assert_eq!(g.soft_tissue_gain, ImuGrade::preset("research").unwrap().soft_tissue_gain);
    assert_eq!(g.magnetometer.unwrap().1, 30.0);
    let ideal = ImuGrade::from_json("{}", "empty.json").unwrap();
    assert_eq!(ideal.chip, ImuGrade::preset("ideal").unwrap().chip);
    for (text, words) in [
        (r#"{"misalignment": 3}"#, vec!["bad.json", "misalignment", "unknown field"]),
        (r#"{"misalignment_deg": -3}"#, vec!["bad.json", "misalignment_deg", ">= 0"]),
        (r#"{"soft_tissue_gain": "high"}"#, vec!["bad.json", "soft_tissue_gain", "number"]),
        (r#"{"base": "premium"}"#, vec!["bad.json", "base", "premium"]),
        ("[1, 2]", vec!["bad.json", "object"]),
        ("{\n  \"name\": \"x\",\n", vec!["bad.json", "line 3", "not JSON"]),
    ] {
        let e = ImuGrade::from_json(text, "bad.json").unwrap_err().to_string();
        for w in words {
            assert!(e.contains(w), "{text}: {e} lacks {w}");
        }
    }
    let e = ImuGrade::parse("gold").unwrap_err().to_string();
    assert!(e.contains("gold") && e.contains("ideal, research, consumer, lab"), "{e}");
    let e = ImuGrade::parse("/nonexistent/suit.json").unwrap_err().to_string();
    assert!(e.contains("/nonexistent/suit.json"), "{e}");
}
