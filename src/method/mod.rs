//! The report's method as one function: a subject's force-plate recordings (and IMUs) → recognition against a
//! motion database → the closest repetitions' trajectories aligned to each wrench (IMU joints spliced in) → all
//! identified together by the session estimator ([`crate::dynamics::session`]).
//!
//! This is the top layer of the library: `dynid pipeline`, `batch`, `eval identify --session` and the Python
//! package call [`identify_without_mocap`]; the CLI only parses arguments and prints.
//!
//! ## Assumptions
//! - The database's recordings and the subject's are ground-on-body wrenches `fx … mz` (N, N·m, lab axes, about
//!   the lab origin, z up) on one clock per recording; the database stores each repetition's trajectory.
//! - With the subject's mass and height ([`Subject`]), identification runs on `builtin:human` scaled to them and
//!   the estimator is Bayesian under those tables (the weighed mass ± 0.1 kg, plate offsets per trial); without,
//!   the report's least squares on the database's model.
//! - IMU recordings are on the plates' clock (`imu_<name>.csv`, one per placement).

use crate::compute::Backend;
use crate::dynamics::ParameterLayout;
use crate::dynamics::prior::{GaussianPrior, Variability};
use crate::dynamics::session::{
    DataWeight, Estimator, Offsets, SessionOptions, SessionResult, SessionTrial, identify_session_with_progress,
};
use crate::imu::ImuRecording;
use crate::imu::body::SensorPlacement;
use crate::imu::ik::IkOptions;
use crate::io::csv::{self, WrenchSeries};
use crate::model::{JointKind, Model};
use crate::recognition::database::Database;
use crate::recognition::identify::{
    AlignedTrial, ImuCorrection, StanceFeet, align_for_identification, database_frame_poses_at, imu_corrected_trial,
    reroot_on_feet,
};
use crate::recognition::recognize::{PreparedQueries, Query, Recognition, RecognizeOptions, prepare_queries, score};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

pub mod batch;
pub mod kinematic_errors;
pub mod ladder;
pub mod session;
pub mod unseen;

/// The channels of a wrench database (the total ground-on-body wrench, as `dynid sim lab` and C3D give it).
pub const WRENCH_CHANNELS: [&str; 6] = ["fx", "fy", "fz", "mx", "my", "mz"];

/// One of the subject's recordings: its plates' wrench, and its IMUs when it has them.
#[derive(Clone, Debug)]
pub struct Recording {
    /// Where it came from (used in errors and reports).
    pub name: String,
    pub wrench: WrenchSeries,
    /// One recording per placement of [`ImuSetup::sensors`], same order, on the wrench's clock.
    pub imu: Option<Vec<ImuRecording>>,
}

impl Recording {
    /// Reads a recording: a C3D file (all plates summed into the ground-on-body wrench about the lab origin), a
    /// synthetic-lab motion directory (its `wrench.csv`) or a wrench CSV (`time, fx, fy, fz, mx, my, mz`).
    ///
    /// # Errors
    /// The readers' errors (file and field named); fewer than two samples; a non-uniform rate (mixed rates,
    /// dropped frames: [`crate::dynamics::trial::uniform_sample_rate`]).
    pub fn read(path: &Path) -> Result<Self> {
        let is_c3d = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("c3d"));
        let options = csv::WrenchReadOptions { ignore_extra_columns: true, ..Default::default() };
        let wrench = if is_c3d {
            crate::io::c3d::C3d::read(path)?.ground_wrench(&Default::default())?
        } else if path.is_dir() {
            csv::read_wrench(&path.join("wrench.csv"), &options)?
        } else {
            csv::read_wrench(path, &options)?
        };
        if wrench.len() < 2 {
            return Err(Error::invalid(path.display().to_string(), "fewer than two wrench samples"));
        }
        // Recognition resamples and filters the wrench at one rate.
        crate::dynamics::trial::uniform_sample_rate(&wrench.time, &format!("{}: time", path.display()))?;
        Ok(Recording { name: path.display().to_string(), wrench, imu: None })
    }

    /// Reads the IMU recordings `imu_<name>.csv` of `sensors` from `dir`.
    ///
    /// # Errors
    /// A missing or malformed recording (its path named).
    pub fn with_imus(mut self, dir: &Path, sensors: &[SensorPlacement]) -> Result<Self> {
        let mut recs = Vec::with_capacity(sensors.len());
        for s in sensors {
            let p = dir.join(format!("imu_{}.csv", s.name));
            recs.push(crate::imu::csv::read_imu_csv(&p)?);
        }
        self.imu = Some(recs);
        Ok(self)
    }

    /// The recognition query made of the wrench.
    pub fn query(&self) -> Query {
        let w = &self.wrench;
        let n = w.len();
        let rate = (n - 1) as f64 / (w.time[n - 1] - w.time[0]);
        let data = nalgebra::DMatrix::from_fn(n, 6, |i, c| w.values[i][c]);
        Query { source: self.name.clone(), data, sample_rate_hz: rate, exclude: None }
    }
}

/// The subject's anthropometry: identification runs on `builtin:human` scaled to it, under its tables.
#[derive(Clone, Debug, PartialEq)]
pub struct Subject {
    /// Weighed mass, kg.
    pub mass: f64,
    /// Stature, m.
    pub height: f64,
    /// `male` or `female` (de Leva 1996's tables).
    pub sex: String,
}

impl Subject {
    /// The model specification (`builtin:human:mass=…,height=…,sex=…`).
    pub fn spec(&self) -> String {
        format!("builtin:human:mass={},height={},sex={}", self.mass, self.height, self.sex)
    }

    /// The subject's model, checked to have the database model's joints (the trajectories are read into it by
    /// joint name).
    ///
    /// # Errors
    /// An invalid anthropometry; joints that differ from `database_model`'s.
    pub fn model(&self, database_model: &Model) -> Result<Model> {
        let m = Model::load(&self.spec(), &Default::default())?;
        let joints = |m: &Model| {
            let mut v: Vec<String> =
                m.joints().iter().filter(|j| !matches!(j.kind, JointKind::Fixed)).map(|j| j.name.clone()).collect();
            v.sort();
            v
        };
        if joints(&m) != joints(database_model) {
            return Err(Error::Model {
                model: self.spec(),
                message: format!(
                    "its joints differ from those of the database's model {}: the subject's model cannot replace it",
                    database_model.name()
                ),
            });
        }
        Ok(m)
    }
}

/// The subject's IMUs and how their joints replace the repetition's.
#[derive(Clone, Debug)]
pub struct ImuSetup {
    pub sensors: Vec<SensorPlacement>,
    /// Give each replaced left/right joint's counterpart the mirrored values (symmetric motions).
    pub mirror: bool,
    pub ik: IkOptions,
    /// The sensors' grade: identification models what it gets wrong ([`kinematic_errors::KinematicErrorModel::suit`]).
    /// `None`: no error model (the trials' noise and dispersion alone).
    pub grade: Option<crate::sim::grade::ImuGrade>,
}

impl ImuSetup {
    /// The setup the report's section 3.1.3 describes: no joint limits, the drift correction at gain 1, no
    /// mirroring.
    pub fn new(sensors: Vec<SensorPlacement>) -> Self {
        ImuSetup {
            sensors,
            mirror: false,
            ik: IkOptions { velocity_limit: None, position_limit: None, correction_gain: 1.0, ..Default::default() },
            grade: None,
        }
    }
}

#[derive(Clone, Debug)]
pub struct MethodOptions {
    pub recognize: RecognizeOptions,
    /// Compare only with the motions of this series.
    pub series: Option<String>,
    pub subject: Option<Subject>,
    /// With IMUs: every recording must carry its [`Recording::imu`].
    pub imu: Option<ImuSetup>,
    pub backend: Backend,
    /// Move each borrowed movement to where the measured moments put the subject ([`place_on_plates`]; with the
    /// subject's tables only).
    pub place_on_plates: bool,
    /// Frames of the feet on the plates ([`DEFAULT_STANCE_FEET`]; empty: keep the repetition's base): the base of
    /// each borrowed (or IMU-corrected) movement is moved so that they stay where they were at its first sample,
    /// so that the pelvis's height and sway follow from the subject's own legs, not the database subject's.
    /// Not done for a recording whose vertical force falls below 10 % of its mean (the subject left the plates).
    pub stance_feet: Vec<String>,
    /// Model a constant error of every one-degree-of-freedom joint's angle, the same in all recordings, a priori
    /// `N(0, sd²)` (rad): estimated with the parameters and marginalised
    /// ([`crate::dynamics::session::SessionOptions::kinematic_offsets`]). `None` (the default): not modelled.
    pub joint_offset_sd: Option<f64>,
    /// How much the borrowed (and IMU-corrected) kinematics' data may weigh against the subject's tables
    /// ([`DataWeight`]; with the subject's tables only). Default: estimated, at most
    /// [`BORROWED_KINEMATICS_MAX_WEIGHT`].
    pub data_weight: DataWeight,
}

/// The most the data of borrowed kinematics weigh against the subject's tables by default: the trials' dispersion
/// can lower the weight but cannot see an error every trial shares, so it cannot tell kinematics as good as they
/// seem from kinematics wrong the same way throughout. Measured, not fitted to a truth: on the synthetic lab's S2
/// (seed 2), a fixed-weight sweep of recognition + the 15-sensor suit scored against S2's own motion-capture
/// estimate put the best weight at 0.1 (docs/identification.md, "The data weight of borrowed kinematics"). A
/// lab's own kinematic source is measured the same way (`dynid eval identify --session --data-weight W`).
pub const BORROWED_KINEMATICS_MAX_WEIGHT: f64 = 0.1;

/// `builtin:human`'s sole frames.
pub const DEFAULT_STANCE_FEET: [&str; 2] = ["l_sole", "r_sole"];

impl MethodOptions {
    /// Recognition with `recognize`, the whole database, no subject tables, no IMUs, the CPU backend, placement on
    /// the plates and the feet [`DEFAULT_STANCE_FEET`].
    pub fn new(recognize: RecognizeOptions) -> Self {
        MethodOptions {
            recognize,
            series: None,
            subject: None,
            imu: None,
            backend: Backend::cpu(),
            place_on_plates: true,
            stance_feet: DEFAULT_STANCE_FEET.iter().map(|s| s.to_string()).collect(),
            joint_offset_sd: None,
            data_weight: DataWeight::AtMost(BORROWED_KINEMATICS_MAX_WEIGHT),
        }
    }
}

/// Whether the vertical force (Fz) falls below 10 % of its mean anywhere: the subject was not on the plates.
fn left_the_plates(wrench: &WrenchSeries) -> bool {
    let n = wrench.values.len().max(1) as f64;
    let mean = wrench.values.iter().map(|v| v[2]).sum::<f64>() / n;
    wrench.values.iter().any(|v| v[2] < 0.1 * mean)
}

/// What the method did with one recording.
#[derive(Clone, Debug)]
pub struct RecordingResult {
    pub recognition: Recognition,
    /// The closest repetition's trajectory and the wrench aligned to it.
    pub aligned: AlignedTrial,
    /// The IMU-corrected trajectory, when the recording has IMUs.
    pub imu: Option<ImuCorrection>,
    /// Whether the base was re-rooted on [`MethodOptions::stance_feet`].
    pub rerooted: bool,
    /// The horizontal shift (x, y, m, lab axes) that put the borrowed movement where the plates say the
    /// subject stood ([`place_on_plates`]; zero without the subject's tables).
    pub placement_shift_m: [f64; 2],
}

impl RecordingResult {
    /// The trajectory identification used (the IMU-corrected one when there is one).
    pub fn trajectory(&self) -> &csv::TrajectoryFile {
        self.imu.as_ref().map_or(&self.aligned.trajectory, |c| &c.trajectory)
    }

    /// What was recognised and borrowed, as `dynid pipeline`'s recognition.json rows (and Python's
    /// `Identification.recognitions`): the query, the recognised motion, the closest repetition of `db`, the
    /// aligned windows, the base re-rooting and the placement shift.
    pub fn summary_json(&self, db: &Database) -> serde_json::Value {
        let best = self.recognition.best().expect("recognised");
        let rep = &db.motion(best.motion).repetitions[best.best_repetition];
        serde_json::json!({
            "query": self.recognition.query,
            "recognised": {"series": best.series, "motion": best.name, "criterion_percent": best.criterion},
            "closest_repetition": {"subject": rep.subject, "repetition": rep.repetition, "source": rep.source},
            "query_window_s": [self.aligned.query_window_s.0, self.aligned.query_window_s.1],
            "repetition_window_s": [self.aligned.repetition_window_s.0, self.aligned.repetition_window_s.1],
            "base_rerooted_on_feet": self.rerooted,
            "placement_shift_m": self.placement_shift_m,
        })
    }
}

impl MethodResult {
    /// The identification JSON (`dynid identify`'s format, with the subject's model spec as the prior and the
    /// session estimator's additions), as `dynid pipeline` writes identification.json.
    pub fn identification_json(&self) -> serde_json::Value {
        let mut j = self.session.identification.to_json(&self.model, &self.session.layout);
        j["prior"] = serde_json::json!(self.subject_spec);
        j["session"] = session::session_json(&self.session, &self.session_options);
        j
    }
}

/// The method's result: what every report needs.
#[derive(Debug)]
pub struct MethodResult {
    /// The model identification ran on (the subject's scaled `builtin:human`, or the database's model).
    pub model: Model,
    /// The subject model's specification, when there is one.
    pub subject_spec: Option<String>,
    pub prepared: PreparedQueries,
    pub recordings: Vec<RecordingResult>,
    pub session: SessionResult,
    pub session_options: SessionOptions,
}

/// The session options of the method: with the subject's tables, Bayes under their published spreads and the
/// weighed mass ± 0.1 kg, plate offsets per trial; without, least squares with no offsets.
///
/// # Errors
/// A prior that cannot be built from `tables`.
pub fn session_options(model: &Model, tables: Option<&[f64]>, measured_mass: Option<f64>) -> Result<SessionOptions> {
    let layout = ParameterLayout::new(model)?;
    Ok(match tables {
        Some(t) => SessionOptions {
            estimator: Estimator::Bayes,
            prior: Some(GaussianPrior::anthropometric(t, &layout, &Variability::published())?),
            measured_mass: measured_mass.map(|m| (m, 0.1)),
            ..Default::default()
        },
        None => SessionOptions { estimator: Estimator::Ols, offsets: Offsets::None, ..Default::default() },
    })
}

/// [`session_options`] for kinematics on `model`, with every joint's shared offset modelled (a priori σ
/// `joint_offset_sd`, rad) and the data's `weight` (with tables only: without, the estimator is least squares).
pub(crate) fn kinematics_session_options(
    model: &Model,
    tables: Option<&[f64]>,
    measured_mass: Option<f64>,
    joint_offset_sd: Option<f64>,
    weight: Option<DataWeight>,
) -> Result<SessionOptions> {
    let mut options = session_options(model, tables, measured_mass)?;
    if let Some(sd) = joint_offset_sd {
        options.kinematic_offsets = crate::dynamics::session::every_joint_offset(model, sd);
    }
    if let (Some(w), Some(_)) = (weight, tables) {
        w.apply(&mut options);
    }
    Ok(options)
}

/// Recognises every recording against `db`, aligns the closest repetition's trajectory (read into the subject's
/// model) to its wrench, splices the IMU joints in when the recordings have IMUs, and identifies the subject from
/// all of them together. `progress(done, total)` follows the identification's trials.
///
/// # Errors
/// A database that is not a wrench database; no recording; a recording that lacks its IMUs while
/// `options.imu` is set; those of recognition, alignment, IMU inverse kinematics and the session estimator (each
/// naming the recording).
pub fn identify_without_mocap(
    db: &Database,
    database_model: &Model,
    recordings: &[Recording],
    options: &MethodOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<MethodResult> {
    if db.channels() != WRENCH_CHANNELS {
        return Err(Error::invalid(
            "motion database",
            format!(
                "its channels are {}; the method needs a wrench database ({})",
                db.channels().join(", "),
                WRENCH_CHANNELS.join(", ")
            ),
        ));
    }
    if recordings.is_empty() {
        return Err(Error::invalid("session", "no recording was given"));
    }
    let queries: Vec<Query> = recordings.iter().map(Recording::query).collect();
    let prepared = prepare_queries(db, &queries, options.series.as_deref())?;
    let recognitions = score(db, &options.backend, &prepared, &options.recognize)?;
    let model = match &options.subject {
        Some(s) => s.model(database_model)?,
        None => database_model.clone(),
    };
    let mut results = Vec::with_capacity(recordings.len());
    for (rec, recognition) in recordings.iter().zip(recognitions) {
        let best = recognition
            .best()
            .ok_or_else(|| Error::invalid(rec.name.clone(), "no candidate motion in the database"))?;
        let w = &rec.wrench;
        let aligned = align_for_identification(db, best, &model, &Default::default(), w, w.time[0])
            .map_err(within(format!("aligning the closest repetition with {}", rec.name)))?;
        let mut aligned = aligned;
        // Off the plates (a jump, a step off) the feet do not stay put: keep the repetition's base then.
        let feet: Vec<String> = if left_the_plates(&aligned.wrench) {
            if !options.stance_feet.is_empty() {
                log::warn!(
                    "{}: the vertical force falls below 10 % of its mean: the base is not re-rooted on the feet",
                    rec.name
                );
            }
            Vec::new()
        } else {
            options.stance_feet.clone()
        };
        // Where the database subject's feet were at the repetition's first sample.
        let reference = if feet.is_empty() {
            None
        } else {
            let names: Vec<&str> = feet.iter().map(String::as_str).collect();
            Some(
                database_frame_poses_at(database_model, &model, &aligned.trajectory.trajectory, 0, &names)
                    .map_err(within(format!("{}: the database subject's feet", rec.name)))?,
            )
        };
        let imu = match &options.imu {
            None => {
                if let Some(r) = &reference {
                    let names: Vec<&str> = feet.iter().map(String::as_str).collect();
                    let t = &mut aligned.trajectory.trajectory;
                    reroot_on_feet(&model, t, &names, r)
                        .map_err(within(format!("{}: re-rooting the repetition on the feet", rec.name)))?;
                }
                None
            }
            Some(setup) => {
                let recs = rec.imu.as_ref().ok_or_else(|| {
                    Error::invalid(rec.name.clone(), "no IMU recordings, while the session has IMU placements")
                })?;
                if recs.len() != setup.sensors.len() {
                    return Err(Error::shape(format!("{}: IMU recordings", rec.name), setup.sensors.len(), recs.len()));
                }
                Some(
                    imu_corrected_trial(
                        &model,
                        &aligned,
                        &setup.sensors,
                        recs,
                        &setup.ik,
                        setup.mirror,
                        &StanceFeet { frames: feet.clone(), reference: reference.clone() },
                    )
                    .map_err(within(format!("{}: IMU-corrected regressor", rec.name)))?,
                )
            }
        };
        let rerooted = !feet.is_empty();
        results.push(RecordingResult { recognition, aligned, imu, rerooted, placement_shift_m: [0.0; 2] });
    }
    let layout = ParameterLayout::new(&model)?;
    let tables = options.subject.as_ref().map(|_| layout.model_parameters(&model));
    let mut session_options = kinematics_session_options(
        &model,
        tables.as_deref(),
        options.subject.as_ref().map(|s| s.mass),
        options.joint_offset_sd,
        Some(options.data_weight),
    )?;
    if let (Some(setup), Some(grade), Some(_)) =
        (&options.imu, options.imu.as_ref().and_then(|s| s.grade.as_ref()), tables.as_ref())
    {
        kinematic_errors::KinematicErrorModel::suit(&model, &setup.sensors, grade, setup.ik.correction_gain)?
            .apply(&mut session_options);
    }
    // The database subject stood elsewhere on the plates than this one: move each borrowed movement to where the
    // measured moments put it (with the tables' body; without tables there is no body to place).
    if let Some(t) = tables.as_ref().filter(|_| options.place_on_plates) {
        for (r, rec) in results.iter_mut().zip(recordings) {
            let wrench = r.aligned.wrench.clone();
            let file = match &mut r.imu {
                Some(c) => &mut c.trajectory,
                None => &mut r.aligned.trajectory,
            };
            r.placement_shift_m = place_on_plates(&model, file, &wrench, t, &session_options)
                .map_err(within(format!("{}: placing the movement on the plates", rec.name)))?;
        }
    }
    let names: Vec<&str> = recordings.iter().map(|r| r.name.as_str()).collect();
    let trials: Vec<SessionTrial> = results
        .iter()
        .zip(&names)
        .map(|(r, n)| SessionTrial { name: n, trajectory: r.trajectory(), wrench: &r.aligned.wrench, weight: 1.0 })
        .collect();
    let session = identify_session_with_progress(&model, &trials, &session_options, progress)?;
    Ok(MethodResult {
        subject_spec: options.subject.as_ref().map(Subject::spec),
        model,
        prepared,
        recordings: results,
        session,
        session_options,
    })
}

/// Moves a trajectory horizontally (its floating base, every sample) so that the body `phi` predicts the measured
/// moments about the lab origin best: a body moved by `d` adds `d × f` to them, so `(dx, dy)` is the least-squares
/// solution of `m_meas − m_pred = d × f_pred` over the trial (mx: `dy f_z`, my: `−dx f_z`, mz: `dx f_y − dy f_x`),
/// the kinematics smoothed as the session would. Returns the shift, m.
///
/// Why: a borrowed repetition (or IMU kinematics rooted on its feet) puts the subject where the database's subject
/// stood; a few centimetres of difference is `m g × 0.03 ≈ 20 N·m` on the moments, ten times their plate noise,
/// which identification would otherwise explain by moving the segments' centres of mass.
///
/// # Errors
/// A model without a free-flyer root; those of [`crate::dynamics::session::session_kinematics`] and
/// [`crate::dynamics::session::predict_standard`].
pub fn place_on_plates(
    model: &Model,
    file: &mut csv::TrajectoryFile,
    wrench: &WrenchSeries,
    phi: &[f64],
    options: &SessionOptions,
) -> Result<[f64; 2]> {
    use crate::dynamics::session::{predict_standard, session_kinematics};
    let root = &model.joints()[0];
    if !matches!(root.kind, JointKind::FreeFlyer) || root.parent.is_some() {
        return Err(Error::Model {
            model: model.name().to_string(),
            message: "placing a movement on the plates needs a floating base (a free-flyer root joint)".into(),
        });
    }
    let (traj, edge) = session_kinematics(model, file, wrench, "placement", options)?;
    let pred = predict_standard(model, &traj, phi, &options.gravity, options.threads)?;
    let n = traj.len();
    let (mut a, mut b) = (nalgebra::Matrix2::<f64>::zeros(), nalgebra::Vector2::<f64>::zeros());
    for i in edge..n - edge {
        let (f, mp, mm) = (&pred.values[i], &pred.values[i], &wrench.values[i]);
        let rows = [([0.0, f[2]], mm[3] - mp[3]), ([-f[2], 0.0], mm[4] - mp[4]), ([f[1], -f[0]], mm[5] - mp[5])];
        for (row, r) in rows {
            let v = nalgebra::Vector2::new(row[0], row[1]);
            a += v * v.transpose();
            b += v * r;
        }
    }
    let d = a.try_inverse().map(|ai| ai * b).unwrap_or_else(nalgebra::Vector2::zeros);
    if !(d.x.is_finite() && d.y.is_finite()) {
        return Ok([0.0; 2]);
    }
    // The free-flyer's translation is in its placement's frame.
    let shift = root.placement.rotation.inverse() * nalgebra::Vector3::new(d.x, d.y, 0.0);
    let t = &mut file.trajectory;
    for i in 0..t.len() {
        for k in 0..3 {
            t.q[i * t.nq + root.q_index + k] += shift[k];
        }
    }
    Ok([d.x, d.y])
}

/// An error in the context of `what` (kept as invalid input naming both).
fn within(what: String) -> impl FnOnce(Error) -> Error {
    move |e| Error::invalid(what, e.to_string())
}

/// A session manifest: a CSV with a `path` column and an optional `imu_dir` column (paths relative to the
/// manifest; `#` starts a comment line). Returns (recording path, IMU directory) per row.
///
/// # Errors
/// An unreadable file; no `path` column (line 1); an empty path (its line); no rows.
pub fn read_session_manifest(path: &Path) -> Result<Vec<(PathBuf, Option<PathBuf>)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_session_manifest(&text, path)
}

/// [`read_session_manifest`] of text already read; `path` names it and its directory resolves the paths.
///
/// # Errors
/// As [`read_session_manifest`], but for reading.
pub fn parse_session_manifest(text: &str, path: &Path) -> Result<Vec<(PathBuf, Option<PathBuf>)>> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let what = |line: usize| format!("{}: line {line}", path.display());
    let mut rdr = ::csv::ReaderBuilder::new().trim(::csv::Trim::All).comment(Some(b'#')).from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| Error::invalid(what(1), format!("not a CSV header: {e}")))?
        .iter()
        .map(|h| h.to_string())
        .collect();
    let pi = header
        .iter()
        .position(|h| h == "path")
        .ok_or_else(|| Error::invalid(what(1), format!("expected a `path` column, found {header:?}")))?;
    let ii = header.iter().position(|h| h == "imu_dir");
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line() as usize);
            Error::invalid(what(line), format!("not a CSV record: {e}"))
        })?;
        let line = rec.position().map_or(out.len() + 2, |p| p.line() as usize);
        let p = rec.get(pi).unwrap_or("");
        if p.is_empty() {
            return Err(Error::invalid(what(line), "field path is empty"));
        }
        let imu = ii.and_then(|i| rec.get(i)).filter(|s| !s.is_empty()).map(|s| dir.join(s));
        out.push((dir.join(p), imu));
    }
    if out.is_empty() {
        return Err(Error::invalid(path.display().to_string(), "no recording (a header but no rows)"));
    }
    Ok(out)
}
