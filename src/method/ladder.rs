//! The evaluation ladder of identification without motion capture, on a subject whose truth is known (the
//! synthetic lab): *tables alone* · *recognition* · *recognition + the report's IMUs* · *recognition + the suit* ·
//! *own motion capture*, every rung identified by the same session estimator on the same tables and scored in the
//! same metrics ([`TruthScore`]).

use super::{
    ImuSetup, MethodOptions, MethodResult, Recording, Subject, identify_without_mocap, kinematics_session_options,
};
use crate::dynamics::session::{DataWeight, SessionResult, SessionTrial, identify_session};
use crate::dynamics::{ParameterLayout, base_parameters};
use crate::io::csv::TrajectoryFile;
use crate::model::{Model, Trajectory};
use crate::recognition::database::Database;
use crate::sim::score::{TruthScore, prior_sds, score_against_truth, segment_sds};
use crate::{Error, Result};

/// The report's four sensors (its section 3.1.3), by their names in `dynid sim lab`'s placement files.
pub const REPORT_SENSORS: [&str; 4] = ["r_wrist", "r_palm", "l_foot", "waist"];

/// What the ladder is run on.
pub struct LadderInput<'a> {
    pub db: &'a Database,
    pub database_model: &'a Model,
    /// The subject's recordings (with their IMUs for the IMU rungs: one recording per placement of
    /// `imu_sensors`, same order).
    pub recordings: &'a [Recording],
    pub subject: Subject,
    /// The standard parameters of the truth, in the subject model's layout.
    pub truth: &'a [f64],
    /// Every sensor the subject wore (the suit); the report's rung uses those named in [`REPORT_SENSORS`].
    pub imu_sensors: Option<&'a [crate::imu::body::SensorPlacement]>,
    /// The subject's own motion capture of each recording (same order), for the last rung.
    pub own_mocap: Option<&'a [TrajectoryFile]>,
    /// True trajectories of motions not identified on (unseen wrench, whole-body CoM), on the subject's model.
    pub unseen: &'a [Trajectory],
    pub recognize: crate::recognition::recognize::RecognizeOptions,
    /// [`MethodOptions::joint_offset_sd`] for every rung that identifies (own motion capture included).
    pub joint_offset_sd: Option<f64>,
    /// The IMUs' grade ([`ImuSetup::grade`]) for the IMU rungs.
    pub imu_grade: Option<crate::sim::grade::ImuGrade>,
    /// The own motion capture's error model (e.g. [`super::kinematic_errors::KinematicErrorModel::skin_markers`]);
    /// `None`: none (the trials' noise alone, as `dynid identify`).
    pub own_mocap_errors: Option<super::kinematic_errors::KinematicErrorModel>,
    /// [`MethodOptions::data_weight`] for the rungs without motion capture (own motion capture: estimated, no bound).
    pub data_weight: DataWeight,
}

/// One rung: its label, its scores, and what identification said of its data.
#[derive(Debug)]
pub struct Rung {
    pub label: &'static str,
    pub score: TruthScore,
    /// The session's data tempering (`None` for the tables).
    pub data_tempering: Option<f64>,
    /// The method's result (recognition rungs).
    pub method: Option<MethodResult>,
    /// The session result (own motion capture).
    pub session: Option<SessionResult>,
}

impl Rung {
    /// The session estimator's result behind the rung (`None` for the tables).
    pub fn session_result(&self) -> Option<&SessionResult> {
        self.session.as_ref().or(self.method.as_ref().map(|m| &m.session))
    }
}

/// Runs every rung the input allows. `progress(rung label)` is called before each.
///
/// # Errors
/// A truth of another length than the subject model's parameters; those of [`identify_without_mocap`] and
/// the session estimator.
pub fn run_ladder(input: &LadderInput, progress: &mut dyn FnMut(&str)) -> Result<Vec<Rung>> {
    let model = input.subject.model(input.database_model)?;
    let layout = ParameterLayout::new(&model)?;
    if input.truth.len() != layout.len() {
        return Err(Error::shape("true standard parameters", layout.len(), input.truth.len()));
    }
    let gravity = crate::dynamics::GRAVITY;
    let base = base_parameters(&model, &layout, &gravity, &Default::default())?;
    let tables = layout.model_parameters(&model);
    let score = |phi: &[f64], sds: Option<&[[f64; 10]]>| {
        let t = std::time::Instant::now();
        let s = score_against_truth(&model, &layout, &base, phi, sds, input.truth, &tables, input.unseen, &gravity);
        log::debug!("ladder: scoring {:.2} s", t.elapsed().as_secs_f64());
        s
    };
    let standard = |r: &SessionResult| -> Result<Vec<f64>> {
        r.identification
            .standard
            .clone()
            .ok_or_else(|| Error::invalid("evaluation ladder", "the estimator gave no standard parameters"))
    };
    let mut options = MethodOptions {
        subject: Some(input.subject.clone()),
        joint_offset_sd: input.joint_offset_sd,
        data_weight: input.data_weight,
        ..MethodOptions::new(input.recognize.clone())
    };
    let mut rungs = Vec::new();
    let clock = std::time::Instant::now();
    let mut progress = |label: &str| {
        log::debug!("ladder: {label} from {:.2} s", clock.elapsed().as_secs_f64());
        progress(label)
    };
    progress("recognition");
    let without_imu: Vec<Recording> = input.recordings.iter().map(|r| Recording { imu: None, ..r.clone() }).collect();
    let rec = identify_without_mocap(input.db, input.database_model, &without_imu, &options, &mut |_, _| {})?;
    let phi = standard(&rec.session)?;
    rungs.push(Rung {
        label: "tables alone",
        score: score(&tables, Some(&prior_sds(&rec.session.segments)))?,
        data_tempering: None,
        method: None,
        session: None,
    });
    rungs.push(Rung {
        label: "recognition",
        score: score(&phi, Some(&segment_sds(&rec.session.segments)))?,
        data_tempering: Some(rec.session.data_tempering),
        method: Some(rec),
        session: None,
    });
    if let Some(all) = input.imu_sensors {
        let report: Vec<usize> = (0..all.len()).filter(|&i| REPORT_SENSORS.contains(&all[i].name.as_str())).collect();
        let mut sets: Vec<(&'static str, Vec<usize>)> = Vec::new();
        if !report.is_empty() {
            sets.push(("recognition + report IMUs", report.clone()));
        }
        if all.len() > report.len() {
            sets.push(("recognition + suit", (0..all.len()).collect()));
        }
        for (label, pick) in sets {
            progress(label);
            options.imu = Some(ImuSetup {
                grade: input.imu_grade.clone(),
                ..ImuSetup::new(pick.iter().map(|&i| all[i].clone()).collect())
            });
            let recs: Vec<Recording> = input
                .recordings
                .iter()
                .map(|r| {
                    let imu = r.imu.as_ref().ok_or_else(|| {
                        Error::invalid(r.name.clone(), "no IMU recordings, while the ladder has IMU placements")
                    })?;
                    Ok(Recording { imu: Some(pick.iter().map(|&i| imu[i].clone()).collect()), ..r.clone() })
                })
                .collect::<Result<_>>()?;
            let r = identify_without_mocap(input.db, input.database_model, &recs, &options, &mut |_, _| {})?;
            let phi = standard(&r.session)?;
            rungs.push(Rung {
                label,
                score: score(&phi, Some(&segment_sds(&r.session.segments)))?,
                data_tempering: Some(r.session.data_tempering),
                method: Some(r),
                session: None,
            });
        }
    }
    if let Some(files) = input.own_mocap {
        if files.len() != input.recordings.len() {
            return Err(Error::shape("own motion capture (one per recording)", input.recordings.len(), files.len()));
        }
        progress("own motion capture");
        let trials: Vec<SessionTrial> = input
            .recordings
            .iter()
            .zip(files)
            .map(|(r, f)| SessionTrial { name: &r.name, trajectory: f, wrench: &r.wrench, weight: 1.0 })
            .collect();
        // The subject's own kinematics: no bound on their data's weight and no prior-conflict tempering, as
        // `dynid identify --trials` (docs/identification.md, finding 14).
        let mut opts =
            kinematics_session_options(&model, Some(&tables), Some(input.subject.mass), options.joint_offset_sd, None)?;
        opts.prior_conflict = false;
        if let Some(m) = &input.own_mocap_errors {
            m.apply(&mut opts);
        }
        let r = identify_session(&model, &trials, &opts)?;
        let phi = standard(&r)?;
        rungs.push(Rung {
            label: "own motion capture",
            score: score(&phi, Some(&segment_sds(&r.segments)))?,
            data_tempering: Some(r.data_tempering),
            method: None,
            session: Some(r),
        });
    }
    log::debug!("ladder: done at {:.2} s", clock.elapsed().as_secs_f64());
    Ok(rungs)
}
