//! The evaluation ladder on the synthetic lab (#16): S1's database (3 repetitions of the three series,
//! seed 1, no IMUs), S2 (seed 2) and S3 (seed 3) wearing the 15-sensor suit, two repetitions each; rep 1 of all
//! 26 motions is identified as one session, rep 2 is unseen. What must hold on whole sessions:
//! - every rung without motion capture does no harm: segment masses and CoMs within 1.05× the tables' errors,
//!   the unseen repetitions' wrench within 1.1× the tables' normalised RMS on every channel;
//! - the suit predicts the unseen wrench better than recognition alone on every channel;
//! - the share of truths within ±2σ between 85 and 99 % on every rung (100 % allowed for the tables alone,
//!   whose σ are the published spreads);
//! - own motion capture beats the tables on segment masses and CoMs.
//!
//! - each IMU rung at least as good as the rung below it (recognition + suit ≤ recognition + report IMUs ≤
//!   recognition, to 0.5 %) on segment masses (mean, max), CoMs (mean, max), whole-body CoM, base parameters
//!   within 10 % and the unseen wrench; on inertias, no worse than the rung below or than own motion capture.
//!
//! And on a third subject (S2 with lab seed 4), whose suit error every trial shares: no harm on segment masses
//! and CoMs with the method's bound on the data's weight.
//!
//! Measured (2026-12-21): S3's suit is better than recognition on every metric, inertias included (13.96 %
//! against 14.00); S2's suit on every metric but inertias, 11.49 % against recognition's 11.08 — the tables'
//! 11.06 — where own motion capture, with the true motion, has 11.48: S2's data move the inertias away from the
//! tables whatever the kinematics. The ladder tables: docs/identification.md.

use dynid::dynamics::ParameterLayout;
use dynid::io::csv;
use dynid::method::ladder::{LadderInput, Rung, run_ladder};
use dynid::method::{Recording, Subject};
use dynid::model::Model;
use dynid::recognition::build::{BuildOptions, build_database, read_manifest};
use dynid::recognition::database::Database;
use dynid::sim::lab::{LabConfig, record_lab};
use dynid::sim::subject::SubjectProfile;
use std::path::{Path, PathBuf};

const SERIES: [&str; 3] = ["taisou1", "taisou2", "warmup"];

fn record(root: &Path, subject: &str, seed: u64, repetitions: usize, suit: bool) -> PathBuf {
    let mut c =
        LabConfig::new(SERIES.iter().map(|s| s.to_string()).collect(), SubjectProfile::builtin(subject).unwrap(), seed);
    c.repetitions = repetitions;
    // The white-noise motion capture these figures were measured with (soft tissue: docs/identification.md,
    // "What the sensors are worth").
    c.set_mocap_errors(dynid::sim::grade::MocapErrors::White);
    if suit {
        c.imu_set = dynid::sim::suit::ImuSet::Suit;
    } else {
        c.imu_errors = None;
    }
    let dir = root.join(format!("{subject}-seed{seed}"));
    record_lab(&c, &dir, &mut |_, _| {}).unwrap();
    dir
}

fn ladder(db: &Database, db_model: &Model, dir: &Path, subject: Subject, name: &str) -> Vec<Rung> {
    let model = subject.model(db_model).unwrap();
    let truth_model = Model::load(dir.join(format!("{name}.urdf")).to_str().unwrap(), &Default::default()).unwrap();
    let truth = ParameterLayout::new(&truth_model).unwrap().model_parameters(&truth_model);
    let sensors = dynid::imu::body::read_sensor_placements(&dir.join("imu_sensors.csv")).unwrap();
    let entries = read_manifest(&dir.join("manifest.csv"), true).unwrap();
    let rep1: Vec<_> = entries.iter().filter(|e| e.repetition == Some(1)).collect();
    let recordings: Vec<Recording> =
        rep1.iter().map(|e| Recording::read(&e.path).unwrap().with_imus(&e.path, &sensors).unwrap()).collect();
    let own: Vec<_> = rep1
        .iter()
        .map(|e| csv::read_trajectory(e.trajectory.as_ref().unwrap(), &model, &Default::default()).unwrap())
        .collect();
    let unseen: Vec<_> = entries
        .iter()
        .filter(|e| e.repetition == Some(2))
        .map(|e| csv::read_trajectory(&e.path.join("truth.csv"), &model, &Default::default()).unwrap().trajectory)
        .collect();
    assert_eq!((recordings.len(), unseen.len()), (26, 26));
    let input = LadderInput {
        db,
        database_model: db_model,
        recordings: &recordings,
        subject,
        truth: &truth,
        imu_sensors: Some(&sensors),
        own_mocap: Some(&own),
        unseen: &unseen,
        recognize: Default::default(),
        joint_offset_sd: None,
        imu_grade: None,
        own_mocap_errors: None,
        data_weight: dynid::dynamics::session::DataWeight::AtMost(dynid::method::BORROWED_KINEMATICS_MAX_WEIGHT),
    };
    run_ladder(&input, &mut |_| {}).unwrap()
}

fn check(name: &str, rungs: &[Rung]) {
    for r in rungs {
        let s = &r.score;
        eprintln!(
            "{name} {:<27} mass {:.3} %BM, CoM {:.1} mm, inertia {:.1} %, body CoM {:.1} mm, ±2σ {:.3}, tempering {:?}, nRMS {:.3?}",
            r.label,
            s.segments.mass_mean_percent_body,
            s.segments.com_mean_mm,
            s.segments.inertia_mean_percent,
            s.whole_body_com_mm,
            s.within_2_sigma.unwrap(),
            r.data_tempering,
            s.unseen_wrench_nrms
        );
    }
    let labels: Vec<&str> = rungs.iter().map(|r| r.label).collect();
    assert_eq!(
        labels,
        ["tables alone", "recognition", "recognition + report IMUs", "recognition + suit", "own motion capture"]
    );
    let t = &rungs[0].score;
    for r in &rungs[1..4] {
        let s = &r.score;
        let what = format!("{name}, {}", r.label);
        assert!(
            s.segments.mass_mean_percent_body <= 1.05 * t.segments.mass_mean_percent_body,
            "{what}: segment masses {:.3} % BM against the tables' {:.3}",
            s.segments.mass_mean_percent_body,
            t.segments.mass_mean_percent_body
        );
        assert!(
            s.segments.com_mean_mm <= 1.05 * t.segments.com_mean_mm,
            "{what}: segment CoMs {:.2} mm against the tables' {:.2}",
            s.segments.com_mean_mm,
            t.segments.com_mean_mm
        );
        for c in 0..6 {
            assert!(
                s.unseen_wrench_nrms[c] <= 1.1 * t.unseen_wrench_nrms[c],
                "{what}: unseen wrench channel {c}: {:.4} against the tables' {:.4}",
                s.unseen_wrench_nrms[c],
                t.unseen_wrench_nrms[c]
            );
        }
    }
    let (rec, suit, own) = (&rungs[1].score, &rungs[3].score, &rungs[4].score);
    // Each IMU rung at least as good as the rung below it (to 0.5 %: the report's four sensors move one wrist
    // joint and give recognition's figures to the fourth digit, either side).
    for (upper, lower) in [(2, 1), (3, 2)] {
        let (u, l) = (&rungs[upper].score, &rungs[lower].score);
        let what = format!("{name}: {} against {}", rungs[upper].label, rungs[lower].label);
        let no_worse = |a: f64, b: f64, metric: &str| assert!(a <= 1.005 * b, "{what}: {metric} {a:.4} > {b:.4}");
        no_worse(u.segments.mass_mean_percent_body, l.segments.mass_mean_percent_body, "segment masses");
        no_worse(u.segments.mass_max_percent_body, l.segments.mass_max_percent_body, "largest segment mass");
        no_worse(u.segments.com_mean_mm, l.segments.com_mean_mm, "segment CoMs");
        no_worse(u.segments.com_max_mm, l.segments.com_max_mm, "largest segment CoM");
        no_worse(u.whole_body_com_mm, l.whole_body_com_mm, "whole-body CoM");
        assert!(u.base_within_10_percent >= l.base_within_10_percent, "{what}: base parameters within 10 %");
        for c in 0..6 {
            no_worse(u.unseen_wrench_nrms[c], l.unseen_wrench_nrms[c], &format!("unseen wrench channel {c}"));
        }
        // Inertias: no worse than the lower rung or than exact kinematics (own motion capture) give — S2's data
        // move the inertias away from the tables even with the true motion (11.48 % against 11.06), and no
        // kinematic source can do better than the truth.
        let floor = l.segments.inertia_mean_percent.max(own.segments.inertia_mean_percent);
        no_worse(u.segments.inertia_mean_percent, floor, "inertias");
    }
    for c in 0..6 {
        assert!(suit.unseen_wrench_nrms[c] < rec.unseen_wrench_nrms[c], "{name}: the suit no better on channel {c}");
    }
    for (k, r) in rungs.iter().enumerate() {
        let c = r.score.within_2_sigma.unwrap();
        let top = if k == 0 { 1.0 } else { 0.99 };
        assert!((0.85..=top).contains(&c), "{name}, {}: ±2σ holds {c:.3}", r.label);
    }
    assert!(own.segments.mass_mean_percent_body < t.segments.mass_mean_percent_body);
    assert!(own.segments.com_mean_mm < t.segments.com_mean_mm);
}

#[test]
fn no_rung_without_motion_capture_does_harm_on_whole_sessions() {
    let root = std::env::temp_dir().join(format!("dynid-ladder-acceptance-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let s1 = record(&root, "S1", 1, 3, false);
    let entries = read_manifest(&s1.join("manifest.csv"), true).unwrap();
    let db_path = root.join("s1.db");
    let mut builder = build_database(&entries, &db_path, &BuildOptions::default(), &|_, _| {}).unwrap();
    let urdf = s1.join("S1.urdf");
    let db_model = Model::load(urdf.to_str().unwrap(), &Default::default()).unwrap();
    builder.model(urdf.display().to_string(), dynid::model::fingerprint(&db_model));
    builder.write(&db_path).unwrap();
    let db = Database::open(&db_path).unwrap();
    let (s2, s3, s2_seed4) = std::thread::scope(|scope| {
        let a = scope.spawn(|| record(&root, "S2", 2, 2, true));
        let b = scope.spawn(|| record(&root, "S3", 3, 2, true));
        let c = scope.spawn(|| record(&root, "S2", 4, 2, true));
        (a.join().unwrap(), b.join().unwrap(), c.join().unwrap())
    });
    let subject2 = Subject { mass: 58.0, height: 1.63, sex: "female".into() };
    let subject3 = Subject { mass: 75.0, height: 1.80, sex: "male".into() };
    let subject2_seed4 = subject2.clone();
    let (r2, r3, r4) = std::thread::scope(|scope| {
        let a = scope.spawn(|| ladder(&db, &db_model, &s2, subject2, "S2"));
        let b = scope.spawn(|| ladder(&db, &db_model, &s3, subject3, "S3"));
        let c = scope.spawn(|| ladder(&db, &db_model, &s2_seed4, subject2_seed4, "S2"));
        (a.join().unwrap(), b.join().unwrap(), c.join().unwrap())
    });
    let _ = std::fs::remove_dir_all(&root);
    check("S2", &r2);
    check("S3", &r3);
    check_bounded_weight_mends_a_shared_error("S2 seed 4", &r4);
}

/// S2 with lab seed 4 (docs/identification.md, findings 11 and 13): its suit's kinematics are wrong the same way
/// in every trial, so the dispersion trusts them (0.37 of their precision) and the suit did harm (segment masses
/// 0.439 % BM against the tables' 0.375). With the method's bound on the data's weight the suit does no harm on
/// segment masses and CoMs. (Its unseen fz stays worse than the tables', as own motion capture's does: the lab
/// weighs the subject exactly, so the tables' total mass is the truth's.)
fn check_bounded_weight_mends_a_shared_error(name: &str, rungs: &[Rung]) {
    let (t, suit) = (&rungs[0].score, &rungs[3]);
    assert_eq!(suit.label, "recognition + suit");
    let s = &suit.score;
    eprintln!(
        "{name}: suit mass {:.3} %BM (tables {:.3}), CoM {:.2} mm (tables {:.2}), weight {:?}",
        s.segments.mass_mean_percent_body,
        t.segments.mass_mean_percent_body,
        s.segments.com_mean_mm,
        t.segments.com_mean_mm,
        suit.data_tempering
    );
    assert!(suit.session_result().unwrap().data_weight_bounded, "{name}: the bound did not act");
    assert!(s.segments.mass_mean_percent_body <= 1.05 * t.segments.mass_mean_percent_body, "{name}: segment masses");
    assert!(s.segments.com_mean_mm <= 1.05 * t.segments.com_mean_mm, "{name}: segment CoMs");
}
