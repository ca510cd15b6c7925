//! `dynid demo`: the method end to end on built-in data — the synthetic lab records S1, S2 and S3, S1's
//! recordings become the motion database, S2's and S3's motions are recognised against it and their parameters
//! identified with the recognised repetitions' regressors and, for S2's and S3's 15-IMU suit, with IMU-corrected
//! regressors (report 3.1.3), and a summary is written, with a report directory
//! (plots of Figures 16–22 and `index.html`) for the first correctly recognised query of each series of S2 and
//! S3, under `OUT/reports/`, and an `OUT/reports/index.html` that links them.

use anyhow::{Context, Result};
use dynid::compute::Backend;
use dynid::dynamics::ParameterLayout;
use dynid::io::csv;
use dynid::method::ladder::{LadderInput, run_ladder};
use dynid::method::{Recording, Subject};
use dynid::recognition::build::{BuildOptions, build_database, read_manifest};
use dynid::recognition::database::Database;
use dynid::recognition::evaluate::{evaluate, labelled_queries, matching_label};
use dynid::recognition::recognize::{Matching, RecognizeOptions};
use dynid::sim::lab::{LabConfig, record_lab};
use dynid::sim::subject::SubjectProfile;
use serde_json::json;
use std::path::Path;

const SERIES: [&str; 3] = ["taisou1", "taisou2", "warmup"];

fn bar(total: u64, what: &str) -> indicatif::ProgressBar {
    super::progress_bar(total as usize, what)
}

/// Records `subject`; with `suit`, wearing the 15-sensor IMU suit (consumer-grade sensors).
fn record(out: &Path, subject: &str, repetitions: usize, seed: u64, suit: bool) -> Result<std::path::PathBuf> {
    let mut config = LabConfig::new(
        SERIES.iter().map(|s| s.to_string()).collect(),
        SubjectProfile::builtin(subject).with_context(|| format!("subject {subject}"))?,
        seed,
    );
    config.repetitions = repetitions;
    if suit {
        config.imu_set = dynid::sim::suit::ImuSet::Suit;
    } else {
        config.imu_errors = None;
    }
    let dir = out.join(format!("lab_{}", subject.to_lowercase()));
    let takes = (repetitions * SERIES.len()) as u64;
    let b = bar(takes, &format!("recording {subject}"));
    let result = record_lab(&config, &dir, &mut |done, _| b.set_position(done as u64));
    b.finish_and_clear();
    result?;
    Ok(dir)
}

/// Runs the demo into `out` (created). `repetitions` of S1 form the database. With `json`, the summary is printed
/// as JSON (summary.json's content) instead of text.
pub fn demo(out: &Path, repetitions: usize, json_output: bool) -> Result<()> {
    if repetitions < 1 {
        anyhow::bail!("--repetitions 0: the database needs at least one repetition of each motion");
    }
    let started = std::time::Instant::now();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    // Text lines: not with --json (stdout is the JSON) nor with -q.
    let say = |line: std::fmt::Arguments| {
        if !json_output {
            super::status(line);
        }
    };
    say(format_args!(
        "dynid demo: the synthetic lab → a motion database → recognition → identification, in {}",
        out.display()
    ));
    let s1 = record(out, "S1", repetitions, 1, false)?;
    let s2 = record(out, "S2", 2, 2, true)?;
    let s3 = record(out, "S3", 2, 3, true)?;
    say(format_args!(
        "  recorded S1 ({repetitions} repetitions of 3 series, 26 motions), S2 and S3 (2 each) with a 15-IMU suit: {:.1} s",
        started.elapsed().as_secs_f64()
    ));

    let db_path = out.join("s1.db");
    let entries = read_manifest(&s1.join("manifest.csv"), true)?;
    let b = bar(entries.len() as u64, "building the database");
    let built = build_database(&entries, &db_path, &BuildOptions::default(), &|done, _| b.set_position(done as u64));
    b.finish_and_clear();
    let mut builder = built?;
    let urdf = s1.join("S1.urdf");
    let model = dynid::model::Model::load(urdf.to_str().context("path")?, &Default::default())?;
    builder.model(urdf.display().to_string(), dynid::model::fingerprint(&model));
    builder.write(&db_path)?;
    let db = Database::open(&db_path)?;
    say(format_args!(
        "  database: {} motions, {} repetitions, {:.1} MB",
        db.n_motions(),
        db.n_repetitions(),
        db.file_bytes().len() as f64 / 1e6
    ));

    let mut summary = json!({
        "database": db_path.display().to_string(), "recognition": [], "identification": [], "reports": [],
    });
    let mut reports: Vec<(String, String, std::path::PathBuf)> = Vec::new();
    let mut report_seconds = 0.0;
    say(format_args!("  recognition (ε = 0.05, per series; plain / elastic 0.05):"));
    // The two subjects side by side (2 cores: most of a session's identification is one thread).
    let parts: Vec<Result<SubjectPart>> = {
        let spin = super::spinner("recognising and identifying S2 and S3");
        let parts = std::thread::scope(|scope| {
            let handles: Vec<_> = [("S2", &s2), ("S3", &s3)]
                .into_iter()
                .map(|(subject, dir)| {
                    let (db, model) = (&db, &model);
                    scope.spawn(move || subject_part(db, model, out, subject, dir))
                })
                .collect();
            handles.into_iter().map(|h| h.join().expect("no panic")).collect()
        });
        spin.finish_and_clear();
        parts
    };
    for part in parts {
        let part = part?;
        for line in &part.lines {
            say(format_args!("{line}"));
        }
        summary["recognition"].as_array_mut().context("summary.recognition")?.extend(part.recognition);
        summary["identification"].as_array_mut().context("summary.identification")?.push(part.identification);
        if let Some(r) = part.report {
            reports.push(r);
        }
        report_seconds += part.report_seconds;
    }
    let index = out.join("reports").join("index.html");
    dynid::io::write_atomic(&index, reports_index(out, &reports).as_bytes())?;
    summary["reports"] = json!(reports
        .iter()
        .map(|(subject, query, dir)| json!({"subject": subject, "query": query, "index": dir.join("index.html").display().to_string()}))
        .collect::<Vec<_>>());
    summary["reports_index"] = json!(index.display().to_string());
    summary["report_seconds"] = json!(report_seconds);
    say(format_args!("  reports: {} ({} query reports, {report_seconds:.1} s)", index.display(), reports.len()));
    let path = out.join("summary.json");
    summary["seconds"] = json!(started.elapsed().as_secs_f64());
    dynid::io::write_atomic(&path, serde_json::to_string_pretty(&summary)?.as_bytes())?;
    say(format_args!("  summary: {} ({:.1} s in all)", path.display(), started.elapsed().as_secs_f64()));
    if json_output {
        super::print_json(&summary)?;
    }
    Ok(())
}

/// What the demo found for one subject: its lines of text, its summary entries and its report.
struct SubjectPart {
    lines: Vec<String>,
    recognition: Vec<serde_json::Value>,
    identification: serde_json::Value,
    report: Option<(String, String, std::path::PathBuf)>,
    report_seconds: f64,
}

/// Recognition per series and the evaluation ladder of one subject (runs beside the other subject's).
fn subject_part(
    db: &Database,
    model: &dynid::model::Model,
    out: &Path,
    subject: &str,
    dir: &Path,
) -> Result<SubjectPart> {
    let backend = &Backend::cpu();
    let matchings = [Matching::Plain, Matching::Elastic { band_fraction: 0.05 }];
    let mut lines = Vec::new();
    let entries = read_manifest(&dir.join("manifest.csv"), true)?;
    let queries = labelled_queries(db, &entries, "wrench.csv", false)?;
    let evaluated = evaluate(db, backend, &queries, &[0.05], &matchings, None);
    let (cells, _) = evaluated?;
    let line: Vec<String> = SERIES
        .iter()
        .map(|s| {
            let pick = |m: Matching| {
                cells
                    .iter()
                    .find(|c| c.series == *s && c.matching == m)
                    .map_or("-".into(), |c| format!("{}/{}", c.correct, c.total))
            };
            format!("{s} {} / {}", pick(matchings[0]), pick(matchings[1]))
        })
        .collect();
    lines.push(format!("    {subject}: {}", line.join(", ")));
    let recognition: Vec<serde_json::Value> = cells.iter().map(|c| {
            json!({"subject": subject, "series": c.series, "matching": matching_label(c.matching), "eps": c.eps, "correct": c.correct, "total": c.total})
        }).collect();

    // The ladder: rep 1 of every motion identified as a session (tables · recognition · + report IMUs ·
    // + suit · own mocap), rep 2 unseen; every rung scored against the truth in the same metrics.
    let truth_urdf = dir.join(format!("{subject}.urdf"));
    let truth_model = dynid::model::Model::load(truth_urdf.to_str().context("path")?, &Default::default())?;
    let truth = ParameterLayout::new(&truth_model)?.model_parameters(&truth_model);
    let profile = SubjectProfile::builtin(subject).with_context(|| format!("subject {subject}"))?;
    let b = &profile.body;
    let sex = match b.sex {
        dynid::model::Sex::Male => "male",
        dynid::model::Sex::Female => "female",
    };
    let person = Subject { mass: b.mass, height: b.height, sex: sex.into() };
    let subject_model = person.model(model)?;
    let sensors = dynid::imu::body::read_sensor_placements(&dir.join("imu_sensors.csv"))?;
    let (mut recordings, mut own, mut unseen) = (Vec::new(), Vec::new(), Vec::new());
    for e in &entries {
        match e.repetition {
            Some(1) => {
                recordings.push(Recording::read(&e.path)?.with_imus(&e.path, &sensors)?);
                let t = e.trajectory.as_ref().context("the lab's manifest names each motion's mocap")?;
                own.push(csv::read_trajectory(t, &subject_model, &Default::default())?);
            }
            Some(2) => unseen
                .push(csv::read_trajectory(&e.path.join("truth.csv"), &subject_model, &Default::default())?.trajectory),
            _ => {}
        }
    }
    let input = LadderInput {
        db,
        database_model: model,
        recordings: &recordings,
        subject: person,
        truth: &truth,
        imu_sensors: Some(&sensors),
        own_mocap: Some(&own),
        unseen: &unseen,
        recognize: RecognizeOptions { eps: 0.05, ..Default::default() },
        joint_offset_sd: None,
        // The demo's suits are the lab's default grade.
        imu_grade: Some(dynid::sim::grade::ImuGrade::preset("lab")?),
        own_mocap_errors: None,
        data_weight: dynid::dynamics::session::DataWeight::AtMost(dynid::method::BORROWED_KINEMATICS_MAX_WEIGHT),
    };
    let t = std::time::Instant::now();
    let rungs = run_ladder(&input, &mut |_| {})?;
    let seconds = t.elapsed().as_secs_f64();
    lines.push(format!(
        "  {subject}: identification of a whole session ({} motions of rep 1; rep 2 unseen), {seconds:.1} s:",
        recordings.len()
    ));
    let tables = &rungs[0].score;
    for r in &rungs {
        let e = &r.score.segments;
        let nrms = &r.score.unseen_wrench_nrms;
        let worse = (0..6).filter(|&c| nrms[c] > 1.1 * tables.unseen_wrench_nrms[c]).count();
        lines.push(format!(
                "    {:<27} segment masses {:.3} % BM ({:.2}× the tables), CoM {:.1} mm ({:.2}×), within ±2σ {}, unseen wrench over 1.1× the tables' on {worse} of 6 channels",
                r.label,
                e.mass_mean_percent_body,
                e.mass_mean_percent_body / tables.segments.mass_mean_percent_body,
                e.com_mean_mm,
                e.com_mean_mm / tables.segments.com_mean_mm,
                r.score.within_2_sigma.map_or("-".into(), |c| format!("{:.0} %", 100.0 * c)),
            ));
    }
    // The report of the best rung without motion capture (the suit's), first recording, segments first.
    let mut report = None;
    let mut report_seconds = 0.0;
    if let Some(best) = rungs.iter().rev().find_map(|r| r.method.as_ref()) {
        let t = std::time::Instant::now();
        let dir = out.join("reports").join(subject);
        super::pipeline::write_session_report(db, best, Some(&truth), &dir)?;
        report_seconds = t.elapsed().as_secs_f64();
        report = Some((subject.to_string(), format!("session of {} motions, the suit's rung", recordings.len()), dir));
    }
    let identification = json!({
        "subject": subject, "motions": recordings.len(), "unseen_motions": unseen.len(), "seconds": seconds,
        "rungs": super::ladder::rungs_json(&rungs),
    });
    Ok(SubjectPart { lines, recognition, identification, report, report_seconds })
}

/// `OUT/reports/index.html`: one link per query report (no JavaScript).
fn reports_index(out: &Path, reports: &[(String, String, std::path::PathBuf)]) -> String {
    let escape = |s: &str| s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;");
    let mut h = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head><meta charset=\"utf-8\"><title>dynid demo reports</title></head>\n<body>\n\
         <h1>dynid demo: query reports</h1>\n<ul>\n",
    );
    for (subject, query, dir) in reports {
        let rel = dir.strip_prefix(out.join("reports")).unwrap_or(dir).join("index.html");
        let rel = rel.to_string_lossy().replace('\\', "/");
        h.push_str(&format!("<li>{}: <a href=\"{}\">{}</a></li>\n", escape(subject), escape(&rel), escape(query)));
    }
    h.push_str("</ul>\n</body>\n</html>\n");
    h
}
