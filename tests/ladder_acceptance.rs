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
//! Measured (2026-12-20) and not asserted: the IMU rungs are not better than recognition alone on every metric —
//! S3's suit has segment masses 0.501 % BM against recognition's 0.492 (tables 0.486), inertias 14.1 against
//! 14.0 %, whole-body CoM 16.9 against 16.4 mm; the report's four sensors give recognition's figures to the
//! third decimal (their one determined joint, r_wrist, barely moves the wrench). The ladder tables: docs/identification.md.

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
    if suit {
        c.imu_set = dynid::sim::suit::ImuSet::Suit;
    } else {
        c.imu_errors = None;
    }
    let dir = root.join(subject);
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
    let (s2, s3) = std::thread::scope(|scope| {
        let a = scope.spawn(|| record(&root, "S2", 2, 2, true));
        let b = scope.spawn(|| record(&root, "S3", 3, 2, true));
        (a.join().unwrap(), b.join().unwrap())
    });
    let subject2 = Subject { mass: 58.0, height: 1.63, sex: "female".into() };
    let subject3 = Subject { mass: 75.0, height: 1.80, sex: "male".into() };
    let (r2, r3) = std::thread::scope(|scope| {
        let a = scope.spawn(|| ladder(&db, &db_model, &s2, subject2, "S2"));
        let b = scope.spawn(|| ladder(&db, &db_model, &s3, subject3, "S3"));
        (a.join().unwrap(), b.join().unwrap())
    });
    let _ = std::fs::remove_dir_all(&root);
    check("S2", &r2);
    check("S3", &r3);
}
