//! `dynid pipeline`: the report's method for one new subject — force plates (C3D or CSV) → recognition against
//! a motion database → identification with the closest repetition's regressor → results directory with a
//! report (plots and index.html).

use anyhow::{Context, Result, bail};
use clap::Args;
use dynid::compute::Backend;
use dynid::dynamics::ParameterLayout;
use dynid::dynamics::session::SessionTrial;
use dynid::io::csv::{self, WrenchSeries};
use dynid::recognition::database::Database;
use dynid::recognition::identify::align_for_identification;
use dynid::recognition::recognize::{Matching, Query, RecognizeOptions, prepare_queries, score};
use serde_json::json;
use std::path::PathBuf;

/// The channels of a wrench database (the total ground-on-body wrench, as `dynid sim lab` and C3D give it).
const WRENCH_CHANNELS: [&str; 6] = ["fx", "fy", "fz", "mx", "my", "mz"];

#[derive(Args)]
pub struct PipelineArgs {
    /// The motion database (built with `db build --model`).
    #[arg(long)]
    db: PathBuf,
    /// The new subject's force plates: a C3D file (all plates summed into the ground-on-body wrench about the lab
    /// origin; the lab z axis must point up) or a wrench CSV (`time, fx, fy, fz, mx, my, mz`).
    #[arg(long, required_unless_present = "session", conflicts_with = "session")]
    plates: Option<PathBuf>,
    /// A session of the subject's recordings, identified together: a CSV with a `path` column (paths relative to
    /// it; each a C3D file, a wrench CSV, or a lab motion directory holding `wrench.csv`). Every recording is
    /// recognised; the closest repetitions' trajectories, aligned to each wrench, are one trial each of the
    /// session estimator. Not yet with --imu-sensors.
    #[arg(long, conflicts_with = "imu_sensors")]
    session: Option<PathBuf>,
    /// The model of the database's trajectories (as given to `db build --model`).
    #[arg(long)]
    model: String,
    /// Attach the URDF's root link to the world by a free-flyer joint.
    #[arg(long)]
    floating_base: bool,
    /// The subject's mass, kg: with --subject-height, identification runs on builtin:human scaled to them
    /// (--subject-sex; the subject's own proportions) and is regularised toward its tables (method `prior`);
    /// without, plain least squares on the database's model (the report's ΦB = YB1⁺F).
    #[arg(long, requires = "subject_height")]
    subject_mass: Option<f64>,
    /// The subject's height, m.
    #[arg(long, requires = "subject_mass")]
    subject_height: Option<f64>,
    /// The subject's sex for the segment tables (de Leva 1996): male or female.
    #[arg(long, default_value = "male")]
    subject_sex: String,
    /// Compare only with the motions of this series.
    #[arg(long)]
    series: Option<String>,
    /// The ε threshold.
    #[arg(long, default_value_t = 0.05)]
    eps: f32,
    /// Elastic matching with this band (fraction of a motion's length).
    #[arg(long)]
    elastic: Option<f64>,
    /// The subject's IMUs: their placements (`imu::body` placement CSV: `name, frame, qw, qx, qy, qz, x, y, z`),
    /// each sensor's recording `imu_<name>.csv` in --imu-dir, on the plates' clock. The joints that pairs of
    /// sensors determine replace the closest repetition's, and the subject is identified again (report 3.1.3).
    #[arg(long)]
    imu_sensors: Option<PathBuf>,
    /// Where the `imu_<name>.csv` files are (default: the directory of --plates).
    #[arg(long, requires = "imu_sensors")]
    imu_dir: Option<PathBuf>,
    /// Give each replaced left/right joint's counterpart the mirrored values (symmetric motions).
    #[arg(long, requires = "imu_sensors")]
    imu_mirror: bool,
    /// Frames of the feet on the plates: the base is moved so that they stay where the repetition had them
    /// (comma-separated; `none` keeps the repetition's base).
    #[arg(long, value_delimiter = ',', default_value = "l_sole,r_sole")]
    stance_feet: Vec<String>,
    /// Output directory (recognition.json, identification.json, wrench_measured.csv and wrench_reconstructed.csv —
    /// both on the filtered samples the identification used —, with --imu-sensors identification_imu.json and
    /// imu_joints.csv, and report/ with the plots and index.html).
    #[arg(long)]
    out: PathBuf,
    /// Machine-readable output: a JSON summary on stdout (recognition, identification, files).
    #[arg(long)]
    json: bool,
}

/// The identification model: with the subject's mass and height, builtin:human scaled to them (the subject's own
/// proportions: the trajectories are read into it by joint name, and its tables are the prior); otherwise the
/// database's model (plain least squares).
fn subject_model(args: &PipelineArgs, model: dynid::model::Model) -> Result<(dynid::model::Model, Option<String>)> {
    let subject_spec = match (args.subject_mass, args.subject_height) {
        (Some(mass), Some(height)) => {
            Some(format!("builtin:human:mass={mass},height={height},sex={}", args.subject_sex))
        }
        _ => None,
    };
    let model = match &subject_spec {
        Some(spec) => {
            let p = dynid::model::Model::load(spec, &Default::default())?;
            let joints = |m: &dynid::model::Model| {
                let mut v: Vec<String> = m
                    .joints()
                    .iter()
                    .filter(|j| !matches!(j.kind, dynid::model::JointKind::Fixed))
                    .map(|j| j.name.clone())
                    .collect();
                v.sort();
                v
            };
            if joints(&p) != joints(&model) {
                bail!(
                    "{spec}'s joints differ from those of --model {}: the subject's model cannot replace it",
                    args.model
                );
            }
            p
        }
        None => model,
    };
    Ok((model, subject_spec))
}

pub fn pipeline_command(args: &PipelineArgs) -> Result<()> {
    let db = Database::open(&args.db)?;
    if db.channels() != WRENCH_CHANNELS {
        bail!(
            "{}: the database's channels are {}; the pipeline needs a wrench database ({})",
            args.db.display(),
            db.channels().join(", "),
            WRENCH_CHANNELS.join(", ")
        );
    }
    let model = super::database_model(&db, &args.model, args.floating_base)?;
    if let Some(session) = &args.session {
        return session_pipeline(args, &db, model, session);
    }
    let plates = args.plates.as_ref().expect("clap requires --plates without --session");
    let (wrench, query) = read_recording(plates)?;
    let matching = match args.elastic {
        Some(f) => Matching::Elastic { band_fraction: f },
        None => Matching::Plain,
    };
    let options = RecognizeOptions { eps: args.eps, weights: None, matching };
    let prepared = prepare_queries(&db, std::slice::from_ref(&query), args.series.as_deref())?;
    let r = score(&db, &Backend::cpu(), &prepared, &options)?.remove(0);
    let best = r.best().context("no candidate motion")?;
    let rep = &db.motion(best.motion).repetitions[best.best_repetition];
    if !args.json {
        super::status(format_args!(
            "recognised {} / {} ({:.1} %), closest repetition: subject {} repetition {} ({})",
            best.series, best.name, best.criterion, rep.subject, rep.repetition, rep.source
        ));
    }

    let (model, subject_spec) = subject_model(args, model)?;
    let aligned = align_for_identification(&db, best, &model, &Default::default(), &wrench, wrench.time[0])?;
    let layout = ParameterLayout::new(&model)?;
    // With the subject's tables: the session estimator's MAP under the anthropometric prior (segments with σ,
    // plate offsets estimated, the weighed mass held); without: the report's least squares on the base parameters.
    let tables = subject_spec.as_ref().map(|_| layout.model_parameters(&model));
    let name = plates.display().to_string();
    let one = |name: &str, trajectory: &csv::TrajectoryFile| {
        super::identify::identify_trials(
            &model,
            &[SessionTrial { name, trajectory, wrench: &aligned.wrench, weight: 1.0 }],
            tables.as_deref(),
            args.subject_mass,
        )
    };
    let (result, session_options) = one(&name, &aligned.trajectory)?;
    let method = result.identification.method;
    // The IMU-corrected regressor: the joints the sensors determine replace the repetition's; identify again.
    let corrected = match &args.imu_sensors {
        None => None,
        Some(path) => {
            let sensors = dynid::imu::body::read_sensor_placements(path)?;
            let dir = match &args.imu_dir {
                Some(d) => d.clone(),
                None => plates.parent().map(std::path::Path::to_path_buf).unwrap_or_default(),
            };
            let mut recordings = Vec::with_capacity(sensors.len());
            for s in &sensors {
                let p = dir.join(format!("imu_{}.csv", s.name));
                recordings.push(
                    dynid::imu::csv::read_imu_csv(&p)
                        .with_context(|| format!("the recording of sensor {} (from {})", s.name, path.display()))?,
                );
            }
            let feet: Vec<String> =
                args.stance_feet.iter().filter(|f| !f.trim().is_empty() && f.as_str() != "none").cloned().collect();
            let ik_options = dynid::imu::ik::IkOptions {
                velocity_limit: None,
                position_limit: None,
                correction_gain: 1.0,
                ..Default::default()
            };
            let c = dynid::recognition::identify::imu_corrected_trial(
                &model,
                &aligned,
                &sensors,
                &recordings,
                &ik_options,
                args.imu_mirror,
                &feet,
            )?;
            for ch in &c.body.chains {
                if let dynid::imu::body::ChainStatus::Undetermined { dof } = ch.status {
                    log::warn!(
                        "IMU {}: {dof} joints from {} ({}), more than two sensors' relative orientation determines; \
                         the repetition's are kept",
                        ch.sensor,
                        ch.parent.as_deref().unwrap_or("?"),
                        ch.joints.join(" ")
                    );
                }
            }
            let name = format!("{} (IMU-corrected)", plates.display());
            let (r2, _) = one(&name, &c.trajectory)?;
            Some((c, r2))
        }
    };
    // The final identification: the IMU-corrected one when there is one.
    let (final_result, final_trajectory) = match &corrected {
        Some((c, r2)) => (r2, &c.trajectory),
        None => (&result, &aligned.trajectory),
    };
    let id = &final_result.identification;
    let (measured, predicted) = super::identify::session_wrench_comparison(
        &model,
        final_result,
        &session_options,
        0,
        final_trajectory,
        &aligned.wrench,
    )?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let recognition = json!({
        "query": r.query,
        "recognised": {"series": best.series, "motion": best.name, "criterion_percent": best.criterion},
        "closest_repetition": {"subject": rep.subject, "repetition": rep.repetition, "source": rep.source},
        "query_window_s": [aligned.query_window_s.0, aligned.query_window_s.1],
        "repetition_window_s": [aligned.repetition_window_s.0, aligned.repetition_window_s.1],
        "ranking": r.ranking.iter().map(|s| json!({"series": s.series, "motion": s.name, "criterion_percent": s.criterion, "best_repetition": s.best_repetition})).collect::<Vec<_>>(),
    });
    let mut identification = result.identification.to_json(&model, &result.layout);
    identification["prior"] = json!(subject_spec);
    identification["session"] = super::identify::session_json(&result, &session_options);
    let write = |name: &str, text: String| dynid::io::write_atomic(&args.out.join(name), text.as_bytes());
    write("recognition.json", serde_json::to_string_pretty(&recognition)?)?;
    write("identification.json", serde_json::to_string_pretty(&identification)?)?;
    // The identified subject (segments from the MAP; the IMU-corrected identification when there is one).
    if let Some(phi) = &final_result.identification.standard {
        let subject = super::identify::identified_model(&model, &final_result.layout, phi)?;
        write("subject.urdf", dynid::model::to_urdf_string(&subject))?;
    }
    if let Some((c, r2)) = &corrected {
        let mut j = r2.identification.to_json(&model, &r2.layout);
        j["prior"] = identification["prior"].clone();
        j["session"] = super::identify::session_json(r2, &session_options);
        j["imu"] = json!({
            "sensors": args.imu_sensors.as_ref().map(|p| p.display().to_string()),
            "replaced_joints": c.splice.replaced,
            "mirrored_joints": c.splice.mirrored,
            "rest_window_s": c.rest_window_s.map(|w| [w.0, w.1]),
            "chains": c.body.chains.iter().map(|ch| json!({
                "sensor": ch.sensor, "parent": ch.parent, "joints": ch.joints,
                "status": match ch.status {
                    dynid::imu::body::ChainStatus::Solved => "solved".to_string(),
                    dynid::imu::body::ChainStatus::Root => "root".to_string(),
                    dynid::imu::body::ChainStatus::Undetermined { dof } => format!("undetermined ({dof} joints)"),
                },
                "rank_drops": ch.rank_drops,
            })).collect::<Vec<_>>(),
            "stance_feet": args.stance_feet,
        });
        write("identification_imu.json", serde_json::to_string_pretty(&j)?)?;
        let series = &c.body.series;
        let mut text = String::from("time");
        for n in &series.joints {
            text.push_str(&format!(",{n}"));
        }
        text.push('\n');
        for (k, t) in series.time.iter().enumerate() {
            text.push_str(&format!("{t:?}"));
            for x in &series.q[k] {
                text.push_str(&format!(",{x:?}"));
            }
            text.push('\n');
        }
        write("imu_joints.csv", text)?;
    }
    write("wrench_measured.csv", csv::wrench_to_csv(&measured)?)?;
    write("wrench_reconstructed.csv", csv::wrench_to_csv(&predicted)?)?;
    // The plots and index.html (report Figures 16–22) in OUT/report.
    let closest = dynid::report::ClosestRepetition::from_prepared(&db, &prepared, 0, best)?;
    // The report's figure shows at most 12 joints: the first twelve the IMUs determined.
    let joint_plot: Option<(Vec<String>, Vec<Vec<f64>>)> = corrected.as_ref().map(|(c, _)| {
        let s = &c.body.series;
        let m = s.joints.len().min(12);
        (s.joints[..m].to_vec(), (0..m).map(|j| s.q.iter().map(|row| row[j]).collect()).collect())
    });
    let report = dynid::report::RecognitionReport {
        recognition: &r,
        closest: Some(&closest),
        identification: Some(id),
        wrench: Some(dynid::report::WrenchComparison { measured: &measured, reconstructed: &predicted }),
        joints: joint_plot.as_ref().map(|(names, angles)| dynid::report::JointAngles {
            title: "Joint angles from the IMUs (report Figures 28-29)",
            time: corrected.as_ref().map(|(c, _)| &c.body.series.time[..]).unwrap_or(&[]),
            names,
            angles_rad: angles,
            estimate_label: "IMU inverse kinematics",
            truth_rad: None,
        }),
    };
    let segments = super::identify::report_segments(final_result, None);
    if segments.is_empty() {
        dynid::report::write_recognition_report(&args.out.join("report"), &report)?;
    } else {
        dynid::report::write_recognition_report_with_segments(&args.out.join("report"), &report, &segments)?;
    }
    if args.json {
        return super::print_json(&json!({
            "out": args.out.display().to_string(),
            "recognised": {"series": best.series, "motion": best.name, "criterion_percent": best.criterion},
            "closest_repetition": {"subject": rep.subject, "repetition": rep.repetition, "source": rep.source},
            "method": method.name(),
            "identified_percent": result.identification.identified_percent,
            "total_mass_kg": result.identification.total_mass,
            "imu": corrected.as_ref().map(|(c, r2)| json!({
                "replaced_joints": c.splice.replaced.len(), "mirrored_joints": c.splice.mirrored.len(),
                "identified_percent": r2.identification.identified_percent,
                "total_mass_kg": r2.identification.total_mass,
            })),
        }));
    }
    if let Some((c, r2)) = &corrected {
        let a = &result.identification;
        super::status(format_args!(
            "IMU-corrected regressor: {} joints replaced ({} mirrored); recognition alone {:.1} % identified, \
             with the IMUs {:.1} %",
            c.splice.replaced.len(),
            c.splice.mirrored.len(),
            a.identified_percent,
            r2.identification.identified_percent
        ));
    }
    super::status(format_args!(
        "identified {} base parameters ({}, {} samples): {:.1} % with σ ≤ 10 %, total mass {}; results in {}",
        id.base_values.len(),
        method.name(),
        id.samples,
        id.identified_percent,
        id.total_mass.map_or("not identifiable".to_string(), |m| format!("{m:.2} kg")),
        args.out.display()
    ));
    Ok(())
}

/// A recording's ground wrench (C3D: all plates summed; a directory: its `wrench.csv`; else a wrench CSV) and the
/// recognition query made of it.
fn read_recording(path: &std::path::Path) -> Result<(WrenchSeries, Query)> {
    let is_c3d = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("c3d"));
    let wrench: WrenchSeries = if is_c3d {
        dynid::io::c3d::C3d::read(path)?.ground_wrench(&Default::default())?
    } else if path.is_dir() {
        csv::read_wrench(&path.join("wrench.csv"), &csv::WrenchReadOptions { ignore_extra_columns: true })?
    } else {
        csv::read_wrench(path, &csv::WrenchReadOptions { ignore_extra_columns: true })?
    };
    if wrench.len() < 2 {
        bail!("{}: fewer than two wrench samples", path.display());
    }
    let n = wrench.len();
    let rate = (n - 1) as f64 / (wrench.time[n - 1] - wrench.time[0]);
    let data = nalgebra::DMatrix::from_fn(n, 6, |i, c| wrench.values[i][c]);
    let query = Query { source: path.display().to_string(), data, sample_rate_hz: rate, exclude: None };
    Ok((wrench, query))
}

/// The paths of a session manifest (a `path` column; relative to the manifest).
fn read_session_manifest(path: &std::path::Path) -> Result<Vec<PathBuf>> {
    let text = std::fs::read_to_string(path).map_err(|e| dynid::Error::io(path, e))?;
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    let mut rdr = ::csv::ReaderBuilder::new().trim(::csv::Trim::All).comment(Some(b'#')).from_reader(text.as_bytes());
    let header: Vec<String> =
        rdr.headers().with_context(|| format!("{}: line 1", path.display()))?.iter().map(|h| h.to_string()).collect();
    let Some(pi) = header.iter().position(|h| h == "path") else {
        bail!("{}: line 1: expected a `path` column, found {header:?}", path.display());
    };
    let mut out = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let rec = rec.with_context(|| format!("{}: line {}: not a CSV record", path.display(), k + 2))?;
        let p = rec.get(pi).unwrap_or("");
        if p.is_empty() {
            bail!("{}: line {}: field path is empty", path.display(), k + 2);
        }
        out.push(dir.join(p));
    }
    if out.is_empty() {
        bail!("{}: no recording (a header but no rows)", path.display());
    }
    Ok(out)
}

/// `pipeline --session`: every recording recognised, each closest repetition aligned to its wrench, all
/// identified together by the session estimator.
fn session_pipeline(
    args: &PipelineArgs,
    db: &Database,
    model: dynid::model::Model,
    manifest: &std::path::Path,
) -> Result<()> {
    let paths = read_session_manifest(manifest)?;
    let mut recordings = Vec::with_capacity(paths.len());
    for p in &paths {
        recordings.push(read_recording(p)?);
    }
    let queries: Vec<Query> = recordings.iter().map(|(_, q)| q.clone()).collect();
    let matching = match args.elastic {
        Some(f) => Matching::Elastic { band_fraction: f },
        None => Matching::Plain,
    };
    let options = RecognizeOptions { eps: args.eps, weights: None, matching };
    let prepared = prepare_queries(db, &queries, args.series.as_deref())?;
    let results = score(db, &Backend::cpu(), &prepared, &options)?;
    let (model, subject_spec) = subject_model(args, model)?;
    let layout = ParameterLayout::new(&model)?;
    let mut aligned = Vec::with_capacity(results.len());
    let mut recognition = Vec::with_capacity(results.len());
    for ((r, (wrench, _)), path) in results.iter().zip(&recordings).zip(&paths) {
        let best = r.best().with_context(|| format!("{}: no candidate motion", path.display()))?;
        let rep = &db.motion(best.motion).repetitions[best.best_repetition];
        let a = align_for_identification(db, best, &model, &Default::default(), wrench, wrench.time[0])
            .with_context(|| format!("aligning the closest repetition with {}", path.display()))?;
        recognition.push(json!({
            "query": r.query,
            "recognised": {"series": best.series, "motion": best.name, "criterion_percent": best.criterion},
            "closest_repetition": {"subject": rep.subject, "repetition": rep.repetition, "source": rep.source},
            "query_window_s": [a.query_window_s.0, a.query_window_s.1],
            "repetition_window_s": [a.repetition_window_s.0, a.repetition_window_s.1],
        }));
        aligned.push(a);
    }
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    let trials: Vec<SessionTrial> = aligned
        .iter()
        .zip(&names)
        .map(|(a, n)| SessionTrial { name: n, trajectory: &a.trajectory, wrench: &a.wrench, weight: 1.0 })
        .collect();
    let tables = subject_spec.as_ref().map(|_| layout.model_parameters(&model));
    let (result, session_options) =
        super::identify::identify_trials(&model, &trials, tables.as_deref(), args.subject_mass)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let write = |name: &str, text: String| dynid::io::write_atomic(&args.out.join(name), text.as_bytes());
    let mut identification = result.identification.to_json(&model, &result.layout);
    identification["prior"] = json!(subject_spec);
    identification["session"] = super::identify::session_json(&result, &session_options);
    write("recognition.json", serde_json::to_string_pretty(&json!({"recordings": recognition}))?)?;
    write("identification.json", serde_json::to_string_pretty(&identification)?)?;
    if let Some(phi) = &result.identification.standard {
        let subject = super::identify::identified_model(&model, &result.layout, phi)?;
        write("subject.urdf", dynid::model::to_urdf_string(&subject))?;
    }
    // The report: the first recording's recognition, its wrench, and the session's segments.
    let (measured, predicted) = super::identify::session_wrench_comparison(
        &model,
        &result,
        &session_options,
        0,
        &aligned[0].trajectory,
        &aligned[0].wrench,
    )?;
    let best = results[0].best().context("no candidate motion")?;
    let closest = dynid::report::ClosestRepetition::from_prepared(db, &prepared, 0, best)?;
    let report = dynid::report::RecognitionReport {
        closest: Some(&closest),
        identification: Some(&result.identification),
        wrench: Some(dynid::report::WrenchComparison { measured: &measured, reconstructed: &predicted }),
        ..dynid::report::RecognitionReport::new(&results[0])
    };
    let segments = super::identify::report_segments(&result, None);
    if segments.is_empty() {
        dynid::report::write_recognition_report(&args.out.join("report"), &report)?;
    } else {
        dynid::report::write_recognition_report_with_segments(&args.out.join("report"), &report, &segments)?;
    }
    let id = &result.identification;
    if let Some(w) = super::identify::tempering_warning(&result)
        && !args.json
    {
        super::status(format_args!("{w}"));
    }
    if args.json {
        return super::print_json(&json!({
            "out": args.out.display().to_string(),
            "recordings": recognition.len(),
            "data_tempering": result.data_tempering,
            "method": id.method.name(),
            "identified_percent": id.identified_percent,
            "total_mass_kg": id.total_mass,
        }));
    }
    super::status(format_args!(
        "session of {} recordings identified together ({}, {} samples): {:.1} % of {} base parameters with σ ≤ 10 %, total mass {}; results in {}",
        recognition.len(),
        id.method.name(),
        id.samples,
        id.identified_percent,
        id.base_values.len(),
        id.total_mass.map_or("not identifiable".to_string(), |m| format!("{m:.2} kg")),
        args.out.display()
    ));
    Ok(())
}
