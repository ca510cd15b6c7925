//! `dynid eval identify --session`: the evaluation ladder of identification without motion capture, against
//! the truth of a synthetic-lab subject — tables alone · recognition · recognition + the report's IMUs ·
//! recognition + the suit · own motion capture — every rung scored in the same metrics ([`TruthScore`]).

use anyhow::{Context, Result, bail};
use dynid::compute::Backend;
use dynid::dynamics::session::{SessionTrial, identify_session};
use dynid::dynamics::{ParameterLayout, base_parameters};
use dynid::io::csv::{self, TrajectoryReadOptions};
use dynid::method::{ImuSetup, MethodOptions, Recording, Subject, identify_without_mocap, session_options};
use dynid::model::{Model, Trajectory, UrdfOptions};
use dynid::recognition::build::read_manifest;
use dynid::recognition::database::Database;
use dynid::sim::score::{TruthScore, prior_sds, score_against_truth, segment_sds};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// The report's four sensors (its section 3.1.3), by their names in `dynid sim lab`'s placement files.
pub const REPORT_SENSORS: [&str; 4] = ["r_wrist", "r_palm", "l_foot", "waist"];

pub struct LadderArgs<'a> {
    pub db: &'a Path,
    pub queries: &'a Path,
    pub model: &'a str,
    pub truth: &'a str,
    pub subject: Subject,
    pub unseen: Option<&'a Path>,
    pub imu_sensors: Option<&'a Path>,
    pub recognize: dynid::recognition::recognize::RecognizeOptions,
    pub out: Option<&'a Path>,
    pub json: bool,
}

/// The unseen motions of a trials list (`trajectory[, wrench]`: only the trajectories, the truth's).
fn read_unseen(path: &Path, model: &Model) -> Result<Vec<Trajectory>> {
    let text = std::fs::read_to_string(path).map_err(|e| dynid::Error::io(path, e))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut rdr = ::csv::ReaderBuilder::new().trim(::csv::Trim::All).from_reader(text.as_bytes());
    let header: Vec<String> = rdr.headers()?.iter().map(|h| h.to_string()).collect();
    let Some(ti) = header.iter().position(|h| h == "trajectory") else {
        bail!("{}: line 1: expected a trajectory column, found {header:?}", path.display());
    };
    let mut out = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let rec = rec.with_context(|| format!("{}: line {}: not a CSV record", path.display(), k + 2))?;
        let p = dir.join(rec.get(ti).unwrap_or(""));
        out.push(csv::read_trajectory(&p, model, &TrajectoryReadOptions::default())?.trajectory);
    }
    Ok(out)
}

fn score_json(label: &str, s: &TruthScore, tempering: Option<f64>) -> Value {
    let e = &s.segments;
    let finite = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
    json!({
        "rung": label,
        "segment_mass_mean_percent_body": e.mass_mean_percent_body,
        "segment_mass_max_percent_body": e.mass_max_percent_body,
        "segment_com_mean_mm": e.com_mean_mm,
        "segment_com_max_mm": e.com_max_mm,
        "segment_inertia_mean_percent": e.inertia_mean_percent,
        "total_mass_error_percent": e.total_mass_error_percent,
        "base_within_10_percent_of_scale": s.base_within_10_percent,
        "whole_body_com_unseen_mm": finite(s.whole_body_com_mm),
        "unseen_wrench_nrms": s.unseen_wrench_nrms.iter().map(|x| finite(*x)).collect::<Vec<_>>(),
        "within_2_sigma": s.within_2_sigma,
        "data_tempering": tempering,
    })
}

pub fn ladder(args: &LadderArgs) -> Result<()> {
    let started = std::time::Instant::now();
    let db = Database::open(args.db)?;
    let db_model = super::database_model(&db, args.model, false)?;
    let model = args.subject.model(&db_model)?;
    let layout = ParameterLayout::new(&model)?;
    let gravity = dynid::dynamics::GRAVITY;
    let base = base_parameters(&model, &layout, &gravity, &Default::default())?;
    let tables = layout.model_parameters(&model);
    let truth_model = Model::load(args.truth, &UrdfOptions::default())?;
    let tl = ParameterLayout::new(&truth_model)?;
    if tl.body_names != layout.body_names {
        bail!("--truth {}: its bodies differ from those of {}", args.truth, args.subject.spec());
    }
    let truth = tl.model_parameters(&truth_model);
    let unseen = match args.unseen {
        Some(p) => read_unseen(p, &model)?,
        None => Vec::new(),
    };
    let entries = read_manifest(args.queries, false)?;
    let sensors = match args.imu_sensors {
        Some(p) => Some(dynid::imu::body::read_sensor_placements(p)?),
        None => None,
    };
    let mut recordings = Vec::with_capacity(entries.len());
    for e in &entries {
        let mut r = Recording::read(&e.path)?;
        if let Some(s) = &sensors {
            let dir = if e.path.is_dir() {
                e.path.clone()
            } else {
                e.path.parent().map(Path::to_path_buf).unwrap_or_default()
            };
            r = r.with_imus(&dir, s).with_context(|| format!("the IMU recordings of {}", e.path.display()))?;
        }
        recordings.push(r);
    }
    let score = |phi: &[f64], sds: Option<&[[f64; 10]]>| {
        score_against_truth(&model, &layout, &base, phi, sds, &truth, &tables, &unseen, &gravity)
    };
    let mut rows: Vec<Value> = Vec::new();
    let mut options = MethodOptions {
        recognize: args.recognize.clone(),
        series: None,
        subject: Some(args.subject.clone()),
        imu: None,
        backend: Backend::cpu(),
        place_on_plates: true,
    };
    let bar = super::progress_bar(5, "rungs");
    // Recognition alone (its prior's σ also scores the tables).
    let rec = identify_without_mocap(&db, &db_model, &recordings, &options, &mut |_, _| {})?;
    let phi = rec.session.identification.standard.clone().context("the Bayesian estimator gives segments")?;
    rows.push(score_json("tables alone", &score(&tables, Some(&prior_sds(&rec.session.segments)))?, None));
    rows.push(score_json(
        "recognition",
        &score(&phi, Some(&segment_sds(&rec.session.segments)))?,
        Some(rec.session.data_tempering),
    ));
    bar.inc(2);
    if let Some(all) = &sensors {
        // The report's sensors (those of the placements that are the report's), then every sensor (the suit).
        let subset: Vec<usize> = (0..all.len()).filter(|&i| REPORT_SENSORS.contains(&all[i].name.as_str())).collect();
        let mut rungs: Vec<(&str, Vec<usize>)> = Vec::new();
        if !subset.is_empty() {
            rungs.push(("recognition + report IMUs", subset.clone()));
        }
        if all.len() > subset.len() {
            rungs.push(("recognition + suit", (0..all.len()).collect()));
        }
        for (label, pick) in rungs {
            let setup = ImuSetup::new(pick.iter().map(|&i| all[i].clone()).collect());
            options.imu = Some(setup);
            let recs: Vec<Recording> = recordings
                .iter()
                .map(|r| Recording {
                    imu: r.imu.as_ref().map(|v| pick.iter().map(|&i| v[i].clone()).collect()),
                    ..r.clone()
                })
                .collect();
            let r = identify_without_mocap(&db, &db_model, &recs, &options, &mut |_, _| {})?;
            let phi = r.session.identification.standard.clone().context("segments")?;
            rows.push(score_json(
                label,
                &score(&phi, Some(&segment_sds(&r.session.segments)))?,
                Some(r.session.data_tempering),
            ));
            bar.inc(1);
        }
    }
    // Own motion capture: the manifest's trajectories with the same wrenches, the same estimator and tables.
    let own: Vec<(PathBuf, &Recording)> =
        entries.iter().zip(&recordings).filter_map(|(e, r)| e.trajectory.clone().map(|t| (t, r))).collect();
    if own.len() == recordings.len() {
        let files: Vec<csv::TrajectoryFile> = own
            .iter()
            .map(|(t, _)| csv::read_trajectory(t, &model, &TrajectoryReadOptions::default()))
            .collect::<dynid::Result<_>>()?;
        let trials: Vec<SessionTrial> = own
            .iter()
            .zip(&files)
            .map(|((_, r), f)| SessionTrial { name: &r.name, trajectory: f, wrench: &r.wrench, weight: 1.0 })
            .collect();
        let opts = session_options(&model, Some(&tables), Some(args.subject.mass))?;
        let r = identify_session(&model, &trials, &opts)?;
        let phi = r.identification.standard.clone().context("segments")?;
        rows.push(score_json(
            "own motion capture",
            &score(&phi, Some(&segment_sds(&r.segments)))?,
            Some(r.data_tempering),
        ));
    }
    bar.finish_and_clear();
    let doc = json!({
        "format": "dynid-eval-ladder", "version": 1,
        "database": args.db.display().to_string(), "queries": args.queries.display().to_string(),
        "subject": args.subject.spec(), "truth": args.truth, "recordings": recordings.len(),
        "unseen_motions": unseen.len(), "imu_sensors": args.imu_sensors.map(|p| p.display().to_string()),
        "rungs": rows, "seconds": started.elapsed().as_secs_f64(),
    });
    if let Some(dir) = args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        dynid::io::write_atomic(&dir.join("ladder.json"), serde_json::to_string_pretty(&doc)?.as_bytes())?;
    }
    if args.json {
        return super::print_json(&doc);
    }
    print_ladder(&doc);
    Ok(())
}

/// The ladder as a terminal table, each rung beside the tables' errors.
pub fn print_ladder(doc: &Value) {
    println!(
        "{} recordings of {}, {} unseen motions ({:.1} s)",
        doc["recordings"],
        doc["subject"].as_str().unwrap_or(""),
        doc["unseen_motions"],
        doc["seconds"].as_f64().unwrap_or(0.0)
    );
    println!(
        "{:<27} {:>15} {:>13} {:>8} {:>7} {:>8} {:>6} {:>6}  unseen wrench nRMS fx fy fz mx my mz",
        "rung", "seg. mass %BM", "seg. CoM mm", "inert. %", "base ok", "body CoM", "±2σ", "temper"
    );
    let empty = Vec::new();
    for r in doc["rungs"].as_array().unwrap_or(&empty) {
        let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
        let nrms = r["unseen_wrench_nrms"]
            .as_array()
            .map(|a| a.iter().map(|x| format!("{:.3}", x.as_f64().unwrap_or(f64::NAN))).collect::<Vec<_>>().join(" "))
            .unwrap_or_default();
        let cov = r["within_2_sigma"].as_f64().map(|c| format!("{:.0} %", 100.0 * c)).unwrap_or_else(|| "-".into());
        let temper = r["data_tempering"].as_f64().map(|c| format!("{c:.3}")).unwrap_or_else(|| "-".into());
        println!(
            "{:<27} {:>6.3} ({:>5.2}) {:>5.1} ({:>5.1}) {:>8.1} {:>6.1}% {:>5.1}mm {:>6} {:>6}  {nrms}",
            r["rung"].as_str().unwrap_or(""),
            f("segment_mass_mean_percent_body"),
            f("segment_mass_max_percent_body"),
            f("segment_com_mean_mm"),
            f("segment_com_max_mm"),
            f("segment_inertia_mean_percent"),
            f("base_within_10_percent_of_scale"),
            f("whole_body_com_unseen_mm"),
            cov,
            temper
        );
    }
}
