//! `dynid eval identify --session`: the evaluation ladder of identification without motion capture, against
//! the truth of a synthetic-lab subject — tables alone · recognition · recognition + the report's IMUs ·
//! recognition + the suit · own motion capture — every rung scored in the same metrics ([`TruthScore`]).

use anyhow::{Context, Result, bail};
use dynid::dynamics::ParameterLayout;
use dynid::io::csv::{self, TrajectoryReadOptions};
use dynid::method::ladder::{LadderInput, Rung, run_ladder};
use dynid::method::{Recording, Subject};
use dynid::model::{Model, Trajectory, UrdfOptions};
use dynid::recognition::build::read_manifest;
use dynid::recognition::database::Database;
use dynid::sim::score::TruthScore;
use serde_json::{Value, json};
use std::path::Path;

pub struct LadderArgs<'a> {
    pub db: &'a Path,
    pub queries: &'a Path,
    pub model: &'a str,
    pub truth: &'a str,
    pub subject: Subject,
    pub unseen: Option<&'a Path>,
    pub imu_sensors: Option<&'a Path>,
    pub recognize: dynid::recognition::recognize::RecognizeOptions,
    /// rad.
    pub joint_offset_sd: Option<f64>,
    pub imu_grade: Option<dynid::sim::grade::ImuGrade>,
    pub mocap_soft_tissue: bool,
    pub data_weight: dynid::dynamics::session::DataWeight,
    pub out: Option<&'a Path>,
    pub json: bool,
}

/// The unseen motions of a trials list (`trajectory[, wrench]`: only the trajectories, the truth's).
pub fn read_unseen(path: &Path, model: &Model) -> Result<Vec<Trajectory>> {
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
        "per_body": e.per_body.iter().map(|b| json!({
            "body": b.body, "mass_error_kg": b.mass_kg, "com_error_mm": b.com_mm,
            "inertia_error_percent": b.inertia_percent,
        })).collect::<Vec<_>>(),
    })
}

/// The ladder's rows as JSON.
pub fn rungs_json(rungs: &[Rung]) -> Vec<Value> {
    rungs
        .iter()
        .map(|r| {
            let mut v = score_json(r.label, &r.score, r.data_tempering);
            if let Some(s) = r.session_result() {
                v["overdispersion"] = json!(s.overdispersion);
                v["conflict_tempering"] = json!(s.conflict_tempering);
                v["data_weight_bounded"] = json!(s.data_weight_bounded);
                // How far the data narrowed each segment's spread: 1 = the prior's, 0 = known exactly.
                if let Some(rows) = v["per_body"].as_array_mut() {
                    for row in rows {
                        let Some(seg) = s.segments.iter().find(|g| row["body"].as_str() == Some(g.body.as_str()))
                        else {
                            continue;
                        };
                        let ratio = |a: f64, b: f64| if b > 0.0 { json!(a / b) } else { Value::Null };
                        row["mass_sd_over_prior"] = ratio(seg.mass_sd, seg.prior_mass_sd);
                        let (num, den) =
                            (0..3).fold((0.0, 0.0), |(n, d), k| (n + seg.inertia_sd[k], d + seg.prior_inertia_sd[k]));
                        row["inertia_sd_over_prior"] = ratio(num, den);
                    }
                }
            }
            v
        })
        .collect()
}

pub fn ladder(args: &LadderArgs) -> Result<()> {
    let started = std::time::Instant::now();
    let db = Database::open(args.db)?;
    let db_model = super::database_model(&db, args.model, false)?;
    let model = args.subject.model(&db_model)?;
    let layout = ParameterLayout::new(&model)?;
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
    let own: Option<Vec<csv::TrajectoryFile>> = if entries.iter().all(|e| e.trajectory.is_some()) {
        Some(
            entries
                .iter()
                .map(|e| {
                    csv::read_trajectory(
                        e.trajectory.as_ref().expect("checked"),
                        &model,
                        &TrajectoryReadOptions::default(),
                    )
                })
                .collect::<dynid::Result<_>>()?,
        )
    } else {
        None
    };
    let input = LadderInput {
        db: &db,
        database_model: &db_model,
        recordings: &recordings,
        subject: args.subject.clone(),
        truth: &truth,
        imu_sensors: sensors.as_deref(),
        own_mocap: own.as_deref(),
        unseen: &unseen,
        recognize: args.recognize.clone(),
        joint_offset_sd: args.joint_offset_sd,
        imu_grade: args.imu_grade.clone(),
        own_mocap_errors: args
            .mocap_soft_tissue
            .then(|| dynid::method::kinematic_errors::KinematicErrorModel::skin_markers(&model)),
        data_weight: args.data_weight,
    };
    let spin = super::spinner("evaluation ladder");
    let rungs = run_ladder(&input, &mut |label| spin.set_message(format!("evaluation ladder: {label}")));
    spin.finish_and_clear();
    let rungs = rungs?;
    let mut rung_docs = rungs_json(&rungs);
    let measured = match args.unseen {
        Some(p) if has_wrench_column(p)? => {
            let spin = super::spinner("the unseen motions on the prediction path");
            let m = measured_unseen(p, &model, &rungs, &mut rung_docs);
            spin.finish_and_clear();
            Some(m?)
        }
        _ => None,
    };
    let doc = json!({
        "format": "dynid-eval-ladder", "version": 1,
        "database": args.db.display().to_string(), "queries": args.queries.display().to_string(),
        "subject": args.subject.spec(), "truth": args.truth, "recordings": recordings.len(),
        "unseen_motions": unseen.len(), "imu_sensors": args.imu_sensors.map(|p| p.display().to_string()),
        "rungs": rung_docs, "unseen_measured": measured, "seconds": started.elapsed().as_secs_f64(),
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

fn has_wrench_column(path: &Path) -> Result<bool> {
    let text = std::fs::read_to_string(path).map_err(|e| dynid::Error::io(path, e))?;
    let header = text.lines().find(|l| !l.trim_start().starts_with('#')).unwrap_or("");
    Ok(header.split(',').any(|h| h.trim().eq_ignore_ascii_case("wrench")))
}

/// Every rung's prediction of the unseen motions' measured wrench on dynid's prediction path (the session's
/// processing with the tables as the cutoff rule's prior), beside the measurement's floor: per rung
/// `unseen_measured` (`rms`, `beyond_floor`, and their offset-free twins, N and N·m); returns the floor.
fn measured_unseen(path: &Path, model: &Model, rungs: &[Rung], docs: &mut [Value]) -> Result<Value> {
    use dynid::dynamics::prediction::{PooledFigures, predict_unseen};
    use dynid::dynamics::session::SessionTrial;
    use dynid::method::session::prediction_parameters;
    use dynid::method::unseen::{beyond_floor, beyond_floor_offset_free, measurement_floor};
    let layout = ParameterLayout::new(model)?;
    let tables = layout.model_parameters(model);
    let trials: Vec<(String, csv::TrajectoryFile, csv::WrenchSeries)> =
        dynid::method::session::read_trials_manifest(path)?
            .iter()
            .map(|p| {
                let f = csv::read_trajectory(&p.trajectory, model, &TrajectoryReadOptions::default())?;
                let w = csv::read_wrench(&p.wrench, &Default::default())?;
                Ok((p.trajectory.display().to_string(), f, w))
            })
            .collect::<dynid::Result<_>>()?;
    let options = dynid::method::session::SessionSettings::default().options(model, model.name(), Some(&tables))?;
    let session: Vec<SessionTrial> =
        trials.iter().map(|(n, f, w)| SessionTrial { name: n, trajectory: f, wrench: w, weight: 1.0 }).collect();
    let floor = measurement_floor(model, &session, &options)
        .map_err(|e| log::warn!("the measurement's floor was not estimated: {e}"))
        .ok();
    let mut processing = None;
    for (rung, doc) in rungs.iter().zip(docs.iter_mut()) {
        let phi = match rung.session_result() {
            Some(r) => prediction_parameters(r),
            None => tables.clone(),
        };
        let predictions: Vec<_> = session
            .iter()
            .map(|t| predict_unseen(model, &phi, None, t.name, t.trajectory, t.wrench, &options))
            .collect::<dynid::Result<_>>()?;
        processing.get_or_insert_with(|| predictions[0].processing.describe());
        let pooled = PooledFigures::pool(&predictions)?;
        doc["unseen_measured"] = json!({
            "rms": pooled.identified.raw.iter().map(|c| c.rms).collect::<Vec<_>>(),
            "rms_offset_free": pooled.identified.offset_free.iter().map(|c| c.rms).collect::<Vec<_>>(),
            "beyond_floor": floor.as_ref().map(|f| beyond_floor(&pooled.identified, f)),
            "beyond_floor_offset_free": floor.as_ref().map(|f| beyond_floor_offset_free(&pooled.identified, f)),
        });
    }
    Ok(json!({
        "trials": trials.len(),
        "floor_rms": floor.as_ref().map(|f| f.raw.iter().map(|c| c.rms).collect::<Vec<_>>()),
        "floor_rms_offset_free": floor.as_ref().map(|f| f.offset_free.iter().map(|c| c.rms).collect::<Vec<_>>()),
        "processing_of_the_first": processing,
        "note": "each rung's prediction of the measured unseen wrench on dynid's prediction path (identify --validate's figure), and its RMS beyond the floor (the best body for these data, fitted to them): the estimate of the rung's own error without the truth",
    }))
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
        let bounded = if r["data_weight_bounded"] == true { "*" } else { "" };
        let temper = r["data_tempering"].as_f64().map(|c| format!("{c:.3}{bounded}")).unwrap_or_else(|| "-".into());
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
    if doc["rungs"].as_array().unwrap_or(&empty).iter().any(|r| r["data_weight_bounded"] == true) {
        println!("* the data's weight held at its bound (--max-data-weight; the dispersion alone gave more)");
    }
    let m = &doc["unseen_measured"];
    if !m.is_null() {
        let v = super::numbers;
        println!(
            "unseen motions' measured wrench on the prediction path ({}): RMS fx fy fz mx my mz (N, N·m), floor {}",
            m["processing_of_the_first"].as_str().unwrap_or(""),
            v(&m["floor_rms"])
        );
        println!("{:<27} {:<44} beyond the floor (offset-free)", "rung", "RMS");
        for r in doc["rungs"].as_array().unwrap_or(&empty) {
            println!(
                "{:<27} {:<44} {} ({})",
                r["rung"].as_str().unwrap_or(""),
                v(&r["unseen_measured"]["rms"]),
                v(&r["unseen_measured"]["beyond_floor"]),
                v(&r["unseen_measured"]["beyond_floor_offset_free"])
            );
        }
    }
}
