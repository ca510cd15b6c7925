//! `dynid demo`: the method end to end on built-in data — the synthetic lab records S1, S2 and S3, S1's
//! recordings become the motion database, S2's and S3's motions are recognised against it and their parameters
//! identified with the recognised repetitions' regressors and, for S2's and S3's 15-IMU suit, with IMU-corrected
//! regressors (report 3.1.3), and a summary is written, with a report directory
//! (plots of Figures 16–22 and `index.html`) for the first correctly recognised query of each series of S2 and
//! S3, under `OUT/reports/`, and an `OUT/reports/index.html` that links them.

use anyhow::{Context, Result};
use dynid::compute::Backend;
use dynid::dynamics::ParameterLayout;
use dynid::dynamics::trial::{Trial, TrialOptions, identify_trial};
use dynid::io::csv;
use dynid::recognition::build::{BuildOptions, build_database, read_manifest};
use dynid::recognition::database::Database;
use dynid::recognition::evaluate::{evaluate, labelled_queries, matching_label};
use dynid::recognition::identify::{align_for_identification, score_identification};
use dynid::recognition::recognize::{Matching, RecognizeOptions, prepare_queries, score};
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
    let s3 = record(out, "S3", 1, 3, true)?;
    say(format_args!(
        "  recorded S1 ({repetitions} repetitions of 3 series, 26 motions), S2 (2) and S3 (1) with a 15-IMU suit: {:.1} s",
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

    let backend = Backend::cpu();
    let matchings = [Matching::Plain, Matching::Elastic { band_fraction: 0.05 }];
    let mut summary = json!({
        "database": db_path.display().to_string(), "recognition": [], "identification": [], "reports": [],
    });
    let mut reports: Vec<(String, String, std::path::PathBuf)> = Vec::new();
    let mut report_seconds = 0.0;
    say(format_args!("  recognition (ε = 0.05, per series; plain / elastic 0.05):"));
    for (subject, dir) in [("S2", &s2), ("S3", &s3)] {
        let entries = read_manifest(&dir.join("manifest.csv"), true)?;
        let queries = labelled_queries(&db, &entries, "wrench.csv", false)?;
        let spin = super::spinner(&format!("recognising {subject}'s {} motions", queries.len()));
        let evaluated = evaluate(&db, &backend, &queries, &[0.05], &matchings, None);
        spin.finish_and_clear();
        let (cells, answers) = evaluated?;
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
        say(format_args!("    {subject}: {}", line.join(", ")));
        summary["recognition"].as_array_mut().context("summary.recognition")?.extend(cells.iter().map(|c| {
            json!({"subject": subject, "series": c.series, "matching": matching_label(c.matching), "eps": c.eps, "correct": c.correct, "total": c.total})
        }));

        // Identification of every correctly recognised motion (plain criterion) with its repetition's regressor.
        let truth_urdf = dir.join(format!("{subject}.urdf"));
        let truth_model = dynid::model::Model::load(truth_urdf.to_str().context("path")?, &Default::default())?;
        let truth = ParameterLayout::new(&truth_model)?.model_parameters(&truth_model);
        let true_mass = truth_model.total_mass();
        let plain: Vec<_> = answers.iter().filter(|a| a.matching == Matching::Plain && a.correct).collect();
        let b = bar(plain.len() as u64, &format!("identifying {subject}"));
        let (mut identified, mut within, mut mass_err, mut n, mut n_base) = (0.0, 0.0, 0.0, 0usize, 0usize);
        let sensors = dynid::imu::body::read_sensor_placements(&dir.join("imu_sensors.csv"))?;
        let ik_options = dynid::imu::ik::IkOptions {
            velocity_limit: None,
            position_limit: None,
            correction_gain: 1.0,
            ..Default::default()
        };
        let feet = ["l_sole".to_string(), "r_sole".to_string()];
        // (pose error of the recognised repetition, of the IMU-corrected one) per query, degrees; the
        // identification with the IMU-corrected regressor for the reported queries (one per series).
        let mut poses: Vec<(f64, f64)> = Vec::new();
        let mut imu_ids: Vec<(f64, f64, f64, f64)> = Vec::new();
        let mut reported_series: Vec<String> = Vec::new();
        for a in plain {
            b.inc(1);
            let e = &entries[a.index];
            let wrench = csv::read_wrench(&e.path.join("wrench.csv"), &csv::WrenchReadOptions::default())?;
            let best = a.recognition.best().context("a correct answer has a recognised motion")?;
            let aligned = align_for_identification(&db, best, &model, &Default::default(), &wrench, wrench.time[0])?;
            let name = e.path_text.clone();
            let trial = Trial { name: &name, trajectory: &aligned.trajectory, wrench: &aligned.wrench };
            let options = TrialOptions::default();
            let result = identify_trial(&model, &trial, &[], &options)?;
            let q = &queries[a.index];
            // The IMU-corrected regressor: the suit's joints replace the repetition's, the feet stay on the plates.
            let recordings = sensors
                .iter()
                .map(|s| dynid::imu::csv::read_imu_csv(&e.path.join(format!("imu_{}.csv", s.name))))
                .collect::<dynid::Result<Vec<_>>>()?;
            let corrected = dynid::recognition::identify::imu_corrected_trial(
                &model,
                &aligned,
                &sensors,
                &recordings,
                &ik_options,
                false,
                &feet,
            )?;
            let true_motion = csv::read_trajectory(&e.path.join("truth.csv"), &truth_model, &Default::default())?;
            let pose = |t: &dynid::model::Trajectory| {
                dynid::recognition::identify::pose_error_deg(
                    &truth_model,
                    t,
                    &true_motion.trajectory,
                    aligned.repetition_window_s,
                    aligned.query_window_s,
                )
            };
            poses.push((pose(&aligned.trajectory.trajectory)?, pose(&corrected.trajectory.trajectory)?));
            // One report per series and subject (the first correctly recognised query): each costs about as
            // much as an identification (six plots in SVG and PNG), so one per query would double the demo.
            if !reported_series.contains(&q.series) {
                reported_series.push(q.series.clone());
                let dir = out.join("reports").join(subject).join(format!("{}_{}", q.series, q.motion));
                let t = std::time::Instant::now();
                write_report(&db, &backend, q, &model, &trial, &options, &result.identification, &dir)?;
                report_seconds += t.elapsed().as_secs_f64();
                reports.push((subject.to_string(), format!("{} {} ({})", q.series, q.motion, e.path_text), dir));
                // Identified again with the IMU-corrected regressor (for these queries only: an identification
                // per query more would take the demo past a minute).
                let name = format!("{} (IMU-corrected)", e.path_text);
                let trial2 = Trial { name: &name, trajectory: &corrected.trajectory, wrench: &aligned.wrench };
                let r2 = identify_trial(&model, &trial2, &[], &options)?;
                let s1 = score_identification(&result, &truth, true_mass, 1e-4)?;
                let s2 = score_identification(&r2, &truth, true_mass, 1e-4)?;
                imu_ids.push((
                    s1.identified_percent,
                    s2.identified_percent,
                    s1.median_relative_error,
                    s2.median_relative_error,
                ));
            }
            let score = score_identification(&result, &truth, true_mass, 1e-4)?;
            n_base = result.identification.base_values.len();
            identified += score.identified_percent;
            within += score.within_10_percent;
            mass_err += score.mass_error_percent.abs();
            n += 1;
        }
        b.finish_and_clear();
        let nf = n.max(1) as f64;
        say(format_args!(
            "    {subject}: identified {n} recognised motions with the database's regressors (OLS): {:.1} % of {} base parameters with σ ≤ 10 %, {:.1} % within 10 % of the truth, total mass within {:.2} %",
            identified / nf,
            n_base,
            within / nf,
            mass_err / nf
        ));
        let np = poses.len().max(1) as f64;
        let (pose_rep, pose_imu) =
            (poses.iter().map(|p| p.0).sum::<f64>() / np, poses.iter().map(|p| p.1).sum::<f64>() / np);
        let ni = imu_ids.len().max(1) as f64;
        let mean = |f: fn(&(f64, f64, f64, f64)) -> f64| imu_ids.iter().map(f).sum::<f64>() / ni;
        say(format_args!(
            "    {subject}: IMU-corrected regressors: pose error vs the true motion {pose_rep:.1}° → {pose_imu:.1}° ({} motions); on the {} reported motions {:.1} % → {:.1} % identified, median relative error {:.2} → {:.2}",
            poses.len(),
            imu_ids.len(),
            mean(|x| x.0),
            mean(|x| x.1),
            mean(|x| x.2),
            mean(|x| x.3)
        ));
        summary["identification"].as_array_mut().context("summary.identification")?.push(json!({
            "subject": subject, "motions": n, "identified_percent": identified / nf,
            "within_10_percent": within / nf, "abs_mass_error_percent": mass_err / nf,
            "imu": {
                "pose_error_deg": {"recognition": pose_rep, "recognition_imu": pose_imu, "motions": poses.len()},
                "reported_motions": imu_ids.len(),
                "identified_percent": {"recognition": mean(|x| x.0), "recognition_imu": mean(|x| x.1)},
                "median_relative_error": {"recognition": mean(|x| x.2), "recognition_imu": mean(|x| x.3)},
            },
        }));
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

/// One query's report directory: its recognition (re-scored with the candidates of its series, the same
/// criterion as the evaluation's plain cell), the closest repetition, the identification and its wrench.
#[allow(clippy::too_many_arguments)]
fn write_report(
    db: &Database,
    backend: &Backend,
    q: &dynid::recognition::evaluate::LabelledQuery,
    model: &dynid::model::Model,
    trial: &Trial,
    options: &TrialOptions,
    id: &dynid::dynamics::identify::Identification,
    dir: &Path,
) -> Result<()> {
    let prepared = prepare_queries(db, std::slice::from_ref(&q.query), Some(&q.series))?;
    let r = score(db, backend, &prepared, &RecognizeOptions { eps: 0.05, ..Default::default() })?.remove(0);
    let best = r.best().context("no candidate motion")?;
    let closest = dynid::report::ClosestRepetition::from_prepared(db, &prepared, 0, best)?;
    let (measured, reconstructed) = super::wrench_comparison(model, trial, options, id)?;
    let input = dynid::report::RecognitionReport {
        closest: Some(&closest),
        identification: Some(id),
        wrench: Some(dynid::report::WrenchComparison { measured: &measured, reconstructed: &reconstructed }),
        ..dynid::report::RecognitionReport::new(&r)
    };
    dynid::report::write_recognition_report(dir, &input)
        .with_context(|| format!("writing the report {}", dir.display()))?;
    Ok(())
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
