//! `dynid demo`: the method end to end on built-in data — the synthetic lab records S1, S2 and S3, S1's
//! recordings become the motion database, S2's and S3's motions are recognised against it and their parameters
//! identified with the recognised repetitions' regressors (beside their own motion capture), and a summary is
//! written.

use anyhow::{Context, Result};
use dynid::compute::Backend;
use dynid::dynamics::ParameterLayout;
use dynid::dynamics::trial::{Trial, TrialOptions, identify_trial};
use dynid::io::csv;
use dynid::recognition::build::{BuildOptions, build_database, read_manifest};
use dynid::recognition::database::Database;
use dynid::recognition::evaluate::{evaluate, labelled_queries, matching_label};
use dynid::recognition::identify::{align_for_identification, score_identification};
use dynid::recognition::recognize::Matching;
use dynid::sim::lab::{LabConfig, record_lab};
use dynid::sim::subject::SubjectProfile;
use serde_json::json;
use std::path::Path;

const SERIES: [&str; 3] = ["taisou1", "taisou2", "warmup"];

fn bar(total: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:<28} [{bar:30}] {pos}/{len}, {elapsed}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

fn record(out: &Path, subject: &str, repetitions: usize, seed: u64) -> Result<std::path::PathBuf> {
    let mut config = LabConfig::new(
        SERIES.iter().map(|s| s.to_string()).collect(),
        SubjectProfile::builtin(subject).with_context(|| format!("subject {subject}"))?,
        seed,
    );
    config.repetitions = repetitions;
    config.imu_errors = None;
    let dir = out.join(format!("lab_{}", subject.to_lowercase()));
    let takes = (repetitions * SERIES.len()) as u64;
    let b = bar(takes, &format!("recording {subject}"));
    let result = record_lab(&config, &dir, &mut |done, _| b.set_position(done as u64));
    b.finish_and_clear();
    result?;
    Ok(dir)
}

/// Runs the demo into `out` (created). `repetitions` of S1 form the database.
pub fn demo(out: &Path, repetitions: usize) -> Result<()> {
    let started = std::time::Instant::now();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    println!("dynid demo: the synthetic lab → a motion database → recognition → identification, in {}", out.display());
    let s1 = record(out, "S1", repetitions, 1)?;
    let s2 = record(out, "S2", 2, 2)?;
    let s3 = record(out, "S3", 1, 3)?;
    println!(
        "  recorded S1 ({repetitions} repetitions of 3 series, 26 motions), S2 (2), S3 (1): {:.1} s",
        started.elapsed().as_secs_f64()
    );

    let db_path = out.join("s1.db");
    let entries = read_manifest(&s1.join("manifest.csv"), true)?;
    let mut builder = build_database(&entries, &db_path, &BuildOptions::default(), &|_, _| {})?;
    let urdf = s1.join("S1.urdf");
    let model = dynid::model::Model::load(urdf.to_str().context("path")?, &Default::default())?;
    builder.model(urdf.display().to_string(), dynid::model::fingerprint(&model));
    builder.write(&db_path)?;
    let db = Database::open(&db_path)?;
    println!(
        "  database: {} motions, {} repetitions, {:.1} MB",
        db.n_motions(),
        db.n_repetitions(),
        db.file_bytes().len() as f64 / 1e6
    );

    let backend = Backend::cpu();
    let matchings = [Matching::Plain, Matching::Elastic { band_fraction: 0.05 }];
    let mut summary = json!({ "database": db_path.display().to_string(), "recognition": [], "identification": [] });
    println!("  recognition (ε = 0.05, per series; plain / elastic 0.05):");
    for (subject, dir) in [("S2", &s2), ("S3", &s3)] {
        let entries = read_manifest(&dir.join("manifest.csv"), true)?;
        let queries = labelled_queries(&db, &entries, "wrench.csv", false)?;
        let (cells, answers) = evaluate(&db, &backend, &queries, &[0.05], &matchings, None)?;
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
        println!("    {subject}: {}", line.join(", "));
        summary["recognition"].as_array_mut().expect("array").extend(cells.iter().map(|c| {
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
        for a in plain {
            b.inc(1);
            let e = &entries[a.index];
            let wrench = csv::read_wrench(&e.path.join("wrench.csv"), &csv::WrenchReadOptions::default())?;
            let best = a.recognition.best().expect("recognised");
            let aligned = align_for_identification(&db, best, &model, &Default::default(), &wrench, wrench.time[0])?;
            let name = e.path_text.clone();
            let result = identify_trial(
                &model,
                &Trial { name: &name, trajectory: &aligned.trajectory, wrench: &aligned.wrench },
                &[],
                &TrialOptions::default(),
            )?;
            let score = score_identification(&result, &truth, true_mass, 1e-4)?;
            n_base = result.identification.base_values.len();
            identified += score.identified_percent;
            within += score.within_10_percent;
            mass_err += score.mass_error_percent.abs();
            n += 1;
        }
        b.finish_and_clear();
        let nf = n.max(1) as f64;
        println!(
            "    {subject}: identified {n} recognised motions with the database's regressors (OLS): {:.1} % of {} base parameters with σ ≤ 10 %, {:.1} % within 10 % of the truth, total mass within {:.2} %",
            identified / nf,
            n_base,
            within / nf,
            mass_err / nf
        );
        summary["identification"].as_array_mut().expect("array").push(json!({
            "subject": subject, "motions": n, "identified_percent": identified / nf,
            "within_10_percent": within / nf, "abs_mass_error_percent": mass_err / nf,
        }));
    }
    println!("  IMU-corrected regressors: not yet (see README, \"IMU inverse kinematics\")");
    let path = out.join("summary.json");
    summary["seconds"] = json!(started.elapsed().as_secs_f64());
    dynid::io::write_atomic(&path, serde_json::to_string_pretty(&summary)?.as_bytes())?;
    println!("  summary: {} ({:.1} s in all)", path.display(), started.elapsed().as_secs_f64());
    Ok(())
}
