//! `dynid pipeline`: the report's method for one new subject — force plates (C3D or CSV) → recognition against
//! a motion database → identification with the closest repetition's regressor → results directory with a
//! report (plots and index.html).

use anyhow::{Context, Result, bail};
use clap::Args;
use dynid::compute::Backend;
use dynid::imu::body::SensorPlacement;
use dynid::io::csv;
use dynid::method::{
    ImuSetup, MethodOptions, MethodResult, Recording, RecordingResult, Subject, identify_without_mocap,
};
use dynid::recognition::database::Database;
use dynid::recognition::recognize::RecognizeOptions;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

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
    /// it; each a C3D file, a wrench CSV, or a lab motion directory holding `wrench.csv`) and, with
    /// --imu-sensors, an optional `imu_dir` column (default: the recording's directory). Every recording is
    /// recognised; the closest repetitions' trajectories, aligned to each wrench (IMU joints spliced in), are one
    /// trial each of the session estimator.
    #[arg(long)]
    session: Option<PathBuf>,
    /// The model of the database's trajectories (as given to `db build --model`).
    #[arg(long)]
    model: String,
    /// Attach the URDF's root link to the world by a free-flyer joint.
    #[arg(long)]
    floating_base: bool,
    /// The subject's mass, kg: with --subject-height, identification runs on builtin:human scaled to them
    /// (--subject-sex; the subject's own proportions) under its tables as the prior (the session estimator, bayes);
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
    /// The ε threshold, or `auto`: the database's tuned ε and matching for --series (pooled without), from
    /// `dynid db tune`.
    #[arg(long, default_value = "0.05")]
    eps: super::EpsArg,
    /// Elastic matching with this band (fraction of a motion's length; 0: plain), or `auto` for the database's
    /// tuned matching.
    #[arg(long)]
    elastic: Option<super::ElasticArg>,
    /// The subject's IMUs: their placements (`imu::body` placement CSV: `name, frame, qw, qx, qy, qz, x, y, z`),
    /// each sensor's recording `imu_<name>.csv` in --imu-dir, on the plates' clock. The joints that pairs of
    /// sensors determine replace the closest repetition's, and the subject is identified again (report 3.1.3).
    #[arg(long)]
    imu_sensors: Option<PathBuf>,
    /// Where the `imu_<name>.csv` files are (default: the recording's directory, or the session row's `imu_dir`).
    #[arg(long, requires = "imu_sensors")]
    imu_dir: Option<PathBuf>,
    /// Give each replaced left/right joint's counterpart the mirrored values (symmetric motions).
    #[arg(long, requires = "imu_sensors")]
    imu_mirror: bool,
    /// The sensors' grade (`ideal`, `research`, `consumer`, `lab`, or a spec FILE.json; docs/commands.md, "Sensor and capture grades"): the
    /// IMU identification models what it gets wrong (unknown mounting, soft tissue, the suit's and the chip's
    /// time-varying error; docs/identification.md, "What the sensors are worth").
    #[arg(long, requires = "imu_sensors", value_name = "GRADE")]
    imu_grade: Option<String>,
    /// Frames of the feet on the plates: the base is moved so that they stay where the repetition had them
    /// (comma-separated; `none` keeps the repetition's base).
    #[arg(long, value_delimiter = ',', default_value = "l_sole,r_sole")]
    stance_feet: Vec<String>,
    /// Keep each borrowed movement where the database subject stood, instead of moving it horizontally to where
    /// the measured moments put this subject (`method::place_on_plates`).
    #[arg(long)]
    no_place_on_plates: bool,
    /// Model a constant error of every one-degree-of-freedom joint's angle, the same in all trials (an IMU
    /// mounted askew, a marker placed off its landmark), with this a-priori σ in degrees: the errors are estimated
    /// with the parameters and marginalised out of their σ (bayes; docs/identification.md, "Shared joint offsets").
    #[arg(long, value_name = "DEG")]
    joint_offset_sd: Option<f64>,
    #[command(flatten)]
    weight: super::DataWeightArgs,
    /// Output directory (recognition.json, identification.json, wrench_measured.csv and wrench_reconstructed.csv —
    /// both on the filtered samples the identification used —, with --imu-sensors identification_imu.json and
    /// imu_joints.csv, and report/ with the plots and index.html).
    #[arg(long)]
    out: PathBuf,
    /// Machine-readable output: a JSON summary on stdout (recognition, identification, files).
    #[arg(long)]
    json: bool,
}

/// The recordings of the run: `--plates` (one) or `--session` (the manifest's rows), each with its IMUs when
/// `--imu-sensors` is given (from the row's `imu_dir`, else `--imu-dir`, else the recording's directory).
fn read_recordings(args: &PipelineArgs, sensors: Option<&[SensorPlacement]>) -> Result<Vec<Recording>> {
    let rows: Vec<(PathBuf, Option<PathBuf>)> = match (&args.session, &args.plates) {
        (Some(m), _) => dynid::method::read_session_manifest(m)?,
        (None, Some(p)) => vec![(p.clone(), None)],
        (None, None) => bail!("give --plates or --session"),
    };
    let mut out = Vec::with_capacity(rows.len());
    for (path, imu_dir) in rows {
        let mut rec = Recording::read(&path)?;
        if let Some(sensors) = sensors {
            let dir = imu_dir.or_else(|| args.imu_dir.clone()).unwrap_or_else(|| {
                if path.is_dir() { path.clone() } else { path.parent().map(Path::to_path_buf).unwrap_or_default() }
            });
            rec = rec
                .with_imus(&dir, sensors)
                .with_context(|| format!("the IMU recordings of {} (from --imu-sensors)", path.display()))?;
        }
        out.push(rec);
    }
    Ok(out)
}

pub fn pipeline_command(args: &PipelineArgs) -> Result<()> {
    let db = Database::open(&args.db)?;
    let model = super::database_model(&db, &args.model, args.floating_base)?;
    let sensors = match &args.imu_sensors {
        Some(p) => Some(dynid::imu::body::read_sensor_placements(p)?),
        None => None,
    };
    let recordings = read_recordings(args, sensors.as_deref())?;
    let (eps, matching, tuned) = super::resolve_eps(&db, args.eps, args.elastic, args.series.as_deref())?;
    super::print_tuned(eps, matching, &tuned);
    let subject = match (args.subject_mass, args.subject_height) {
        (Some(mass), Some(height)) => Some(Subject { mass, height, sex: args.subject_sex.clone() }),
        _ => None,
    };
    if subject.is_none() && (args.weight.data_weight.is_some() || args.weight.max_data_weight.is_some()) {
        anyhow::bail!(
            "--data-weight and --max-data-weight weigh the data against the subject's tables: give --subject-mass and \
             --subject-height (without them the session is least squares on the database's model)"
        );
    }
    let mut options = MethodOptions {
        recognize: RecognizeOptions { eps, weights: None, matching },
        series: args.series.clone(),
        subject,
        imu: None,
        backend: Backend::cpu(),
        place_on_plates: !args.no_place_on_plates,
        joint_offset_sd: super::joint_offset_sd(args.joint_offset_sd)?,
        data_weight: args.weight.resolve(dynid::method::BORROWED_KINEMATICS_MAX_WEIGHT)?,
        stance_feet: args
            .stance_feet
            .iter()
            .filter(|f| !f.trim().is_empty() && f.as_str() != "none")
            .cloned()
            .collect(),
    };
    let bar = super::progress_bar(recordings.len(), "identifying");
    // Recognition alone, then (with IMUs) again with the IMU joints spliced in: both are reported.
    let plain = identify_without_mocap(&db, &model, &recordings, &options, &mut |d, _| bar.set_position(d as u64))?;
    bar.finish_and_clear();
    let corrected = match &sensors {
        None => None,
        Some(s) => {
            let mut setup = ImuSetup::new(s.clone());
            setup.mirror = args.imu_mirror;
            setup.grade = args.imu_grade.as_deref().map(dynid::sim::grade::ImuGrade::parse).transpose()?;
            options.imu = Some(setup);
            let bar = super::progress_bar(recordings.len(), "identifying with the IMUs");
            let r = identify_without_mocap(&db, &model, &recordings, &options, &mut |d, _| bar.set_position(d as u64))?;
            bar.finish_and_clear();
            for rec in &r.recordings {
                for ch in &rec.imu.as_ref().expect("IMUs were given").body.chains {
                    if let dynid::imu::body::ChainStatus::Undetermined { dof } = ch.status {
                        log::warn!(
                            "IMU {}: {dof} joints from {} ({}), more than two sensors' relative orientation \
                             determines; the repetition's are kept",
                            ch.sensor,
                            ch.parent.as_deref().unwrap_or("?"),
                            ch.joints.join(" ")
                        );
                    }
                }
            }
            Some(r)
        }
    };
    let choice = json!({
        "eps": eps,
        "matching": dynid::recognition::evaluate::matching_label(matching),
        "tuned": super::tuned_json(&tuned),
    });
    write_outputs(args, &db, &plain, corrected.as_ref(), choice)
}

fn recognition_json(db: &Database, r: &RecordingResult, with_ranking: bool) -> Value {
    let mut j = r.summary_json(db);
    if with_ranking {
        j["ranking"] = json!(r.recognition.ranking.iter().map(|s| json!({"series": s.series, "motion": s.name, "criterion_percent": s.criterion, "best_repetition": s.best_repetition})).collect::<Vec<_>>());
    }
    j
}

fn imu_json(args: &PipelineArgs, r: &MethodResult) -> Value {
    let mut j = imu_json_all(args, r);
    // One recording (`--plates`): its fields also at the top, as before sessions existed.
    if r.recordings.len() == 1
        && let Some(first) = j["recordings"][0].as_object().cloned()
    {
        for (k, v) in first {
            j[k] = v;
        }
    }
    j
}

fn imu_json_all(args: &PipelineArgs, r: &MethodResult) -> Value {
    json!({
        "sensors": args.imu_sensors.as_ref().map(|p| p.display().to_string()),
        "stance_feet": args.stance_feet,
        "recordings": r.recordings.iter().map(|rec| {
            let c = rec.imu.as_ref().expect("IMUs were given");
            json!({
                "query": rec.recognition.query,
                "replaced_joints": c.splice.replaced,
                "mirrored_joints": c.splice.mirrored,
                "rest_window_s": c.rest_window_s.map(|w| [w.0, w.1]),
                "start_inclinations_from": match c.start_gravity {
                    dynid::imu::body::StartGravity::Rest(_) => "the accelerometers over the rest window",
                    dynid::imu::body::StartGravity::Estimate => "the offline VQF estimate at the first sample",
                },
                "base_orientation_from_sensor": c.base_sensor,
                "feet_held_largest_change_deg": c.feet_held_rad.map(f64::to_degrees),
                "chains": c.body.chains.iter().map(|ch| json!({
                    "sensor": ch.sensor, "parent": ch.parent, "joints": ch.joints,
                    "status": match ch.status {
                        dynid::imu::body::ChainStatus::Solved => "solved".to_string(),
                        dynid::imu::body::ChainStatus::Root => "root".to_string(),
                        dynid::imu::body::ChainStatus::Undetermined { dof } => format!("undetermined ({dof} joints)"),
                    },
                    "rank_drops": ch.rank_drops,
                    // The start pose (the repetition's) against the sensors' inclinations, before and after
                    // imu::body::align_to_gravity.
                    "start_inclination_misfit_deg": c.start_alignment.chains.iter().find(|a| a.sensor == ch.sensor)
                        .map(|a| [a.before_rad.to_degrees(), a.after_rad.to_degrees()]),
                })).collect::<Vec<_>>(),
            })
        }).collect::<Vec<_>>(),
    })
}

fn identification_json(r: &MethodResult) -> Value {
    r.identification_json()
}

/// Writes OUT: recognition.json, identification.json (recognition alone), with IMUs identification_imu.json and
/// imu_joints.csv (the first recording's), subject.urdf and segments_opensim.csv (the final identification), the first recording's
/// measured and reconstructed wrench, and report/.
fn write_outputs(
    args: &PipelineArgs,
    db: &Database,
    plain: &MethodResult,
    corrected: Option<&MethodResult>,
    choice: Value,
) -> Result<()> {
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let write = |name: &str, text: String| dynid::io::write_atomic(&args.out.join(name), text.as_bytes());
    let single = args.session.is_none();
    let recognition = if single {
        recognition_json(db, &plain.recordings[0], true)
    } else {
        json!({"recordings": plain.recordings.iter().map(|r| recognition_json(db, r, false)).collect::<Vec<_>>()})
    };
    let mut recognition = recognition;
    for (k, v) in choice.as_object().expect("an object") {
        recognition[k] = v.clone();
    }
    write("recognition.json", serde_json::to_string_pretty(&recognition)?)?;
    write("identification.json", serde_json::to_string_pretty(&identification_json(plain))?)?;
    let last = corrected.unwrap_or(plain);
    if let Some(c) = corrected {
        let mut j = identification_json(c);
        j["imu"] = imu_json(args, c);
        write("identification_imu.json", serde_json::to_string_pretty(&j)?)?;
        let series = &c.recordings[0].imu.as_ref().expect("IMUs were given").body.series;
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
    // The identified subject (the final identification's segments).
    if let Some(phi) = &last.session.identification.standard {
        let subject = super::identify::identified_model(&last.model, &last.session.layout, phi)?;
        write("subject.urdf", dynid::model::to_urdf_string(&subject))?;
        write("segments_opensim.csv", dynid::method::session::opensim_segments(&last.model, &last.session)?)?;
    }
    let first = &last.recordings[0];
    let figure = report_wrench_of(last)?;
    write("wrench_measured.csv", csv::wrench_to_csv(&figure.measured)?)?;
    write("wrench_reconstructed.csv", csv::wrench_to_csv(&figure.identified)?)?;
    if let Some(b) = &figure.baseline {
        write("wrench_tables.csv", csv::wrench_to_csv(b)?)?;
    }
    let best = first.recognition.best().expect("recognised");
    let closest = dynid::report::ClosestRepetition::from_prepared(db, &last.prepared, 0, best)?;
    // The report's figure shows at most 12 joints: the first twelve the IMUs determined.
    type JointPlot<'a> = (&'a [f64], Vec<String>, Vec<Vec<f64>>);
    let joint_plot: Option<JointPlot> = first.imu.as_ref().map(|c| {
        let s = &c.body.series;
        let m = s.joints.len().min(12);
        (&s.time[..], s.joints[..m].to_vec(), (0..m).map(|j| s.q.iter().map(|row| row[j]).collect()).collect())
    });
    let id = &last.session.identification;
    let report = dynid::report::RecognitionReport {
        recognition: &first.recognition,
        closest: Some(&closest),
        identification: Some(id),
        wrench: Some(figure.comparison()),
        joints: joint_plot.as_ref().map(|(time, names, angles)| dynid::report::JointAngles {
            title: "Joint angles from the IMUs (report Figures 28-29)",
            time,
            names,
            angles_rad: angles,
            estimate_label: "IMU inverse kinematics",
            truth_rad: None,
        }),
    };
    let segments = super::identify::report_segments(&last.session, None);
    if segments.is_empty() {
        dynid::report::write_recognition_report(&args.out.join("report"), &report)?;
    } else {
        dynid::report::write_recognition_report_with_segments(&args.out.join("report"), &report, &segments)?;
    }
    let summary = |r: &MethodResult| {
        let id = &r.session.identification;
        let mut j = json!({
            "method": id.method.name(),
            "identified_percent": id.identified_percent,
            "total_mass_kg": id.total_mass,
            "data_tempering": r.session.data_tempering,
        });
        if let Some(c) = &r.recordings[0].imu {
            // The first recording's splice (the only one with --plates).
            j["replaced_joints"] = json!(c.splice.replaced.len());
            j["mirrored_joints"] = json!(c.splice.mirrored.len());
        }
        j
    };
    if args.json {
        let mut j = json!({
            "out": args.out.display().to_string(),
            "recordings": plain.recordings.len(),
            "identification": summary(plain),
            "imu": corrected.map(summary),
        });
        if single {
            let rep = &db.motion(best.motion).repetitions[best.best_repetition];
            j["recognised"] = json!({"series": best.series, "motion": best.name, "criterion_percent": best.criterion});
            j["closest_repetition"] =
                json!({"subject": rep.subject, "repetition": rep.repetition, "source": rep.source});
        }
        return super::print_json(&j);
    }
    if single {
        let rep = &db.motion(best.motion).repetitions[best.best_repetition];
        super::status(format_args!(
            "recognised {} / {} ({:.1} %), closest repetition: subject {} repetition {} ({})",
            best.series, best.name, best.criterion, rep.subject, rep.repetition, rep.source
        ));
    }
    for (label, r) in [("recognition alone", Some(plain)), ("with the IMUs", corrected)] {
        let Some(r) = r else { continue };
        let id = &r.session.identification;
        super::status(format_args!(
            "{label}: {} recordings identified together ({}, {} samples): {:.1} % of {} base parameters with σ ≤ 10 %, total mass {}",
            r.recordings.len(),
            id.method.name(),
            id.samples,
            id.identified_percent,
            id.base_values.len(),
            id.total_mass.map_or("not identifiable".to_string(), |m| format!("{m:.2} kg")),
        ));
        if let Some(w) = super::identify::tempering_warning(&r.session) {
            super::status(format_args!("{w}"));
        }
    }
    super::status(format_args!("results in {}", args.out.display()));
    Ok(())
}

/// The report's wrench figure of a method result: its first recording, unseen when the session has others (the
/// session identified again without it), on the processing the rule gives it, the tables' body beside.
fn report_wrench_of(r: &MethodResult) -> Result<super::identify::ReportWrench> {
    let names: Vec<String> = r.session.trials.iter().map(|t| t.name.clone()).collect();
    let trials: Vec<dynid::dynamics::session::SessionTrial> = r
        .recordings
        .iter()
        .zip(&names)
        .map(|(x, n)| dynid::dynamics::session::SessionTrial {
            name: n,
            trajectory: x.trajectory(),
            wrench: &x.aligned.wrench,
            weight: 1.0,
        })
        .collect();
    super::identify::report_wrench(&r.model, &r.session, &r.session_options, &trials, 0)
}

/// A method result's report directory: the first recording's recognition, closest repetition and wrench (both
/// through its parallel filter), and the session's segments first (beside the tables, and the truth when given).
/// Used by `batch` and `demo`.
pub fn write_session_report(db: &Database, r: &MethodResult, truth: Option<&[f64]>, dir: &Path) -> Result<()> {
    let first = &r.recordings[0];
    let figure = report_wrench_of(r)?;
    let best = first.recognition.best().context("no candidate motion")?;
    let closest = dynid::report::ClosestRepetition::from_prepared(db, &r.prepared, 0, best)?;
    let input = dynid::report::RecognitionReport {
        closest: Some(&closest),
        identification: Some(&r.session.identification),
        wrench: Some(figure.comparison()),
        ..dynid::report::RecognitionReport::new(&first.recognition)
    };
    let segments = super::identify::report_segments(&r.session, truth);
    if segments.is_empty() {
        dynid::report::write_recognition_report(dir, &input)
    } else {
        dynid::report::write_recognition_report_with_segments(dir, &input, &segments)
    }
    .with_context(|| format!("writing the report {}", dir.display()))?;
    Ok(())
}
