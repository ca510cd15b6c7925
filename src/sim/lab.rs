//! Recording sessions of the synthetic laboratory: a subject performs series of motions, each series recorded
//! as one continuous take on two force plates (1 kHz), by motion capture (200 Hz) and by IMUs (60 Hz), then cut
//! into motions by hand with imprecise cut points (±0.5 s, as in the report), and written in the formats the
//! rest of dynid reads, with a manifest and a ground-truth JSON.
//!
//! Layout of the output directory:
//! ```text
//! OUT/manifest.csv                      path, series, motion, subject, repetition, trajectory
//! OUT/truth.json                        subject parameters, true and manual cut points, plates, sensors, which
//!                                       measurement errors were on (`measurement_errors`) and their sizes
//! OUT/<subject>.urdf                    the subject's true model (builtin:human with its deviated inertias)
//! OUT/imu_sensors.csv                   with IMUs: their nominal placements (`imu::body`'s placement CSV; the
//!                                       exact mounting with the `lab` grade, truth.json's `imu_mounting` else)
//! OUT/<subject>/<series>/rep<NN>/M<k>/  one entry per cut motion:
//!     plates.csv    1 kHz, time + plate{1,2}_{fx..mz} (foot on plate, plate frame) + plate{1,2}_cop{x,y,z}
//!     plates.c3d    with `write_c3d`: the same readings as TYPE-2 plates (no points), from the first 100 Hz
//!                   frame at or after the cut's start, on the take's clock (its first frame number says when)
//!     wrench.csv    200 Hz, total ground-on-body wrench from the plates, world frame, about the origin (with
//!                   `--plate-errors none`, exactly the dynamics of truth.csv's motion)
//!     mocap.csv     200 Hz, trajectory CSV positions (joint angles, base pose) with measurement noise and
//!                   soft-tissue artefacts (`--mocap-errors white`: the noise alone; `none`: truth.csv's positions)
//!     truth.csv     200 Hz, the true trajectory (positions, velocities, accelerations; trajectory CSV)
//!     imu_<name>.csv 60 Hz, time, gx, gy, gz (rad/s), ax, ay, az (m/s²)[, mx, my, mz (µT)], sensor frame
//! ```
//!
//! Motion capture's errors (`--mocap-errors`) and the IMUs' grade (`--imu-grade`: chip, unknown mounting, soft
//! tissue, magnetometer) are those of [`super::grade`]. With a grade that has a magnetometer, `imu_<name>.csv`
//! also has `mx, my, mz` (µT).
//!
//! What it does not model: stepping or feet leaving the plates, marker dropouts and relabelling, plate crosstalk
//! and calibration errors, IMU saturation, quantisation, temperature and timing jitter, and clocks that are not
//! synchronised.

use super::SimRng;
use super::grade::{ImuGrade, MocapErrors, SoftTissue, segment_joint_coordinates, with_proportional_errors};
use super::imu::{
    ImuErrors, ImuPlacement, default_earth_field, placement_json, sensor_errors_json, simulate_imu,
    simulate_magnetometer, write_imu_csv_with_mag,
};
use super::motion::{Variation, generate_series, series, stance};
use super::plates::{
    FootSize, PlateNoise, PlateRecording, ground_wrench_from_plate, lab_plates, plates_json, simulate_plates,
    write_plates_csv,
};
use super::subject::{SubjectProfile, make_subject};
use super::suit::{ImuSet, sensor_placement};
use crate::dynamics::{GRAVITY, ParameterLayout};
use crate::io::csv::{WrenchSeries, trajectory_columns, write_wrench};
use crate::model::{JointKind, Model, Trajectory};
use crate::{Error, Result};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One kind of measurement error of the lab switched on or off (`dynid sim lab --plate-errors`, `--mocap-errors`):
/// for ablations that show the truth recovered exactly without errors and what each error source costs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MeasurementErrors {
    /// No error: the plates read the split wrench exactly ([`PlateNoise::none`]); motion capture reads the true
    /// positions (mocap.csv's positions are truth.csv's).
    None,
    /// The laboratory's errors: [`PlateNoise::default`]; 0.2° joint-angle and 0.5 mm base-position white noise.
    #[default]
    Lab,
}

impl MeasurementErrors {
    /// `none` or `lab`.
    pub fn name(self) -> &'static str {
        match self {
            MeasurementErrors::None => "none",
            MeasurementErrors::Lab => "lab",
        }
    }
}

impl std::str::FromStr for MeasurementErrors {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "none" => Ok(MeasurementErrors::None),
            "lab" => Ok(MeasurementErrors::Lab),
            _ => Err(Error::invalid("measurement errors", format!("{s:?} is not one of none, lab"))),
        }
    }
}

/// The laboratory's motion-capture noise on joint angles, rad (0.2°, bit for bit `0.2f64.to_radians()`).
pub const MOCAP_JOINT_NOISE_RAD: f64 = 0.2 * (std::f64::consts::PI / 180.0);
/// The laboratory's motion-capture noise on the base position, m (0.5 mm).
pub const MOCAP_BASE_NOISE_M: f64 = 0.5e-3;

/// What to record.
#[derive(Clone, Debug)]
pub struct LabConfig {
    pub series: Vec<String>,
    pub subject: SubjectProfile,
    pub repetitions: usize,
    pub seed: u64,
    pub plate_rate_hz: f64,
    pub mocap_rate_hz: f64,
    pub imu_rate_hz: f64,
    /// Manual cut points are the true ones moved by U(−jitter, +jitter), s.
    pub cut_jitter_s: f64,
    /// The plates' errors ([`LabConfig::set_plate_errors`] sets the laboratory's or none).
    pub plate_noise: PlateNoise,
    /// Standard deviation of the motion-capture noise on joint angles (rad) and the base position (m)
    /// ([`LabConfig::set_mocap_errors`] sets the laboratory's or none). Zero leaves the random numbers drawn as
    /// they are: a seed gives the same plates, cuts and IMUs whatever the mocap noise.
    pub mocap_joint_noise_rad: f64,
    pub mocap_base_noise_m: f64,
    /// Soft-tissue artefacts on motion capture ([`super::grade::MocapErrors::Lab`]; drawn from their own stream,
    /// so switching them changes nothing else).
    pub mocap_soft_tissue: bool,
    /// The IMUs' chip errors; `None`: no IMUs.
    pub imu_errors: Option<ImuErrors>,
    /// The IMUs' mounting, soft tissue and magnetometer ([`ImuGrade`]; its `chip` is `imu_errors`'s source when
    /// set with [`LabConfig::set_imu_grade`]). Default: `lab` (mounting known exactly, no soft tissue).
    pub imu_grade: ImuGrade,
    /// Also write each motion's plates as `plates.c3d` (TYPE-2 plates, the same readings as `plates.csv`).
    pub write_c3d: bool,
    /// Which sensors are strapped on (with `imu_errors`): the report's four or a full-body suit.
    pub imu_set: ImuSet,
}

impl LabConfig {
    /// The report's set-up for a subject: its repetitions, 1 kHz plates, 200 Hz motion capture (0.2° joint-angle
    /// and 0.5 mm base noise), 60 Hz consumer IMUs, ±0.5 s manual cuts.
    pub fn new(series: Vec<String>, subject: SubjectProfile, seed: u64) -> Self {
        let repetitions = subject.repetitions;
        LabConfig {
            series,
            subject,
            repetitions,
            seed,
            plate_rate_hz: 1000.0,
            mocap_rate_hz: 200.0,
            imu_rate_hz: 60.0,
            cut_jitter_s: 0.5,
            plate_noise: PlateNoise::default(),
            mocap_joint_noise_rad: MOCAP_JOINT_NOISE_RAD,
            mocap_base_noise_m: MOCAP_BASE_NOISE_M,
            mocap_soft_tissue: true,
            imu_errors: Some(ImuErrors::consumer()),
            imu_grade: ImuGrade::preset("lab").expect("a preset"),
            write_c3d: false,
            imu_set: ImuSet::Report,
        }
    }

    /// The plates' errors: [`PlateNoise::default`] or [`PlateNoise::none`] (the same random numbers are drawn
    /// either way, so the rest of the recording does not change).
    pub fn set_plate_errors(&mut self, errors: MeasurementErrors) {
        self.plate_noise = match errors {
            MeasurementErrors::Lab => PlateNoise::default(),
            MeasurementErrors::None => PlateNoise::none(),
        };
    }

    /// The motion-capture errors: 0.2° and 0.5 mm white noise with soft-tissue artefacts (`lab`), without
    /// (`white`), or none (the same random numbers are drawn either way).
    pub fn set_mocap_errors(&mut self, errors: MocapErrors) {
        (self.mocap_joint_noise_rad, self.mocap_base_noise_m) = match errors {
            MocapErrors::Lab | MocapErrors::White => (MOCAP_JOINT_NOISE_RAD, MOCAP_BASE_NOISE_M),
            MocapErrors::None => (0.0, 0.0),
        };
        self.mocap_soft_tissue = errors == MocapErrors::Lab;
    }

    /// The IMUs' grade: its chip errors become [`LabConfig::imu_errors`] (IMUs on).
    pub fn set_imu_grade(&mut self, grade: ImuGrade) {
        self.imu_errors = Some(grade.chip);
        self.imu_grade = grade;
    }

    /// `lab`, `none`, or `custom` when [`LabConfig::plate_noise`] was set to other values.
    pub fn plate_errors_name(&self) -> &'static str {
        if self.plate_noise == PlateNoise::default() {
            MeasurementErrors::Lab.name()
        } else if self.plate_noise == PlateNoise::none() {
            MeasurementErrors::None.name()
        } else {
            "custom"
        }
    }

    /// `lab`, `white`, `none`, or `custom` when the mocap noise was set to other values.
    pub fn mocap_errors_name(&self) -> &'static str {
        let noise = (self.mocap_joint_noise_rad, self.mocap_base_noise_m);
        match (noise == (MOCAP_JOINT_NOISE_RAD, MOCAP_BASE_NOISE_M), noise == (0.0, 0.0), self.mocap_soft_tissue) {
            (true, _, true) => MocapErrors::Lab.name(),
            (true, _, false) => MocapErrors::White.name(),
            (_, true, false) => MocapErrors::None.name(),
            _ => "custom",
        }
    }
}

/// What [`record_lab`] wrote.
#[derive(Clone, Debug)]
pub struct LabOutput {
    pub manifest: PathBuf,
    pub truth: PathBuf,
    /// Number of cut motions (manifest rows).
    pub entries: usize,
}

/// A sensor where it truly sits and its soft-tissue gains `(q index, v index, gain)`.
type Mounted = (ImuPlacement, Vec<(usize, usize, f64)>);

/// How many times a take is performed again when it is not statically plausible.
const MAX_ATTEMPTS: usize = 20;

/// One take's manifest rows and truth entries.
type TakeResult = Result<(String, Vec<serde_json::Value>)>;

fn tag(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// Samples of `traj` with times in [t0, t1).
fn window(traj: &Trajectory, t0: f64, t1: f64) -> Trajectory {
    let mut out =
        Trajectory { time: Vec::new(), nq: traj.nq, nv: traj.nv, q: Vec::new(), v: Vec::new(), a: Vec::new() };
    for i in 0..traj.len() {
        let t = traj.time[i];
        if t >= t0 && t < t1 {
            let (q, v, a) = traj.sample(i);
            out.push(t, q, v, a).expect("same sizes");
        }
    }
    out
}

fn plate_window(rec: &PlateRecording, t0: f64, t1: f64) -> PlateRecording {
    let idx: Vec<usize> = (0..rec.len()).filter(|&i| rec.time[i] >= t0 && rec.time[i] < t1).collect();
    let pick = |v: &Vec<[f64; 6]>| idx.iter().map(|&i| v[i]).collect::<Vec<_>>();
    let pick3 = |v: &Vec<nalgebra::Vector3<f64>>| idx.iter().map(|&i| v[i]).collect::<Vec<_>>();
    PlateRecording {
        time: idx.iter().map(|&i| rec.time[i]).collect(),
        plates: [pick(&rec.plates[0]), pick(&rec.plates[1])],
        truth: pick(&rec.truth),
        cop: [pick3(&rec.cop[0]), pick3(&rec.cop[1])],
        true_cop: [pick3(&rec.true_cop[0]), pick3(&rec.true_cop[1])],
    }
}

/// Motion-capture positions with the subject's soft-tissue artefact (when given) and white noise on every joint
/// angle and the base position, as trajectory-CSV text (positions only: derivatives are for the reader to compute, as from a real mocap export). The normal
/// deviates are drawn whatever the noise (zero noise multiplies them by zero), so that `rng`'s later draws do not
/// depend on it.
fn mocap_csv(
    model: &Model,
    traj: &Trajectory,
    joint_noise: f64,
    base_noise: f64,
    soft_tissue: Option<&SoftTissue>,
    rng: &mut SimRng,
) -> Result<String> {
    let cols = trajectory_columns(model)?;
    let base_q = model.joints().iter().find(|j| matches!(j.kind, JointKind::FreeFlyer)).map(|j| j.q_index);
    let mut s = format!("time,{}\n", cols.positions.join(","));
    for i in 0..traj.len() {
        let (q, _, _) = traj.sample(i);
        let mut q = q.to_vec();
        if let Some(st) = soft_tissue {
            st.apply(&mut q, base_q);
        }
        for j in model.joints() {
            match &j.kind {
                JointKind::FreeFlyer => {
                    for k in 0..3 {
                        q[j.q_index + k] += base_noise * rng.normal();
                    }
                }
                JointKind::Function(f) => {
                    for k in 0..f.coordinates.len() {
                        q[j.q_index + k] += joint_noise * rng.normal();
                    }
                }
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } => q[j.q_index] += joint_noise * rng.normal(),
                JointKind::Fixed => {}
            }
        }
        let _ = write!(s, "{:?}", traj.time[i]);
        for v in q {
            let _ = write!(s, ",{v:?}");
        }
        s.push('\n');
    }
    Ok(s)
}

/// Records `config` into `out` (created if needed), calling `progress(done, total)` after each series take.
pub fn record_lab(
    config: &LabConfig,
    out: &Path,
    progress: &mut (dyn FnMut(usize, usize) + Send),
) -> Result<LabOutput> {
    if config.series.is_empty() {
        return Err(Error::invalid("sim lab", "no series to record"));
    }
    if config.repetitions == 0 {
        return Err(Error::invalid("sim lab", "repetitions must be at least 1"));
    }
    for (what, rate) in [("plate", config.plate_rate_hz), ("mocap", config.mocap_rate_hz), ("imu", config.imu_rate_hz)]
    {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(Error::invalid(format!("sim lab {what} rate"), format!("must be > 0 Hz, found {rate}")));
        }
    }
    let ratio = config.plate_rate_hz / config.mocap_rate_hz;
    if (ratio - ratio.round()).abs() > 1e-9 {
        return Err(Error::invalid("sim lab rates", "the plate rate must be a whole multiple of the mocap rate"));
    }
    let decimation = ratio.round() as usize;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let root = SimRng::new(config.seed);
    let subject = make_subject(&config.subject, &mut root.fork(tag(&config.subject.id)))?;
    let model = &subject.model;
    let st = stance(model)?;
    let plates = lab_plates(&st.left_sole, &st.right_sole);
    let feet = FootSize::for_subject(&config.subject.body)?;
    let placements = if config.imu_errors.is_some() { config.imu_set.placements(model)? } else { Vec::new() };
    // The grade's mounting and soft tissue, per sensor, from their own stream (the `lab` grade draws them at zero:
    // nothing else changes). The lab writes the nominal placements; the sensors sit at the misaligned ones.
    let mut grade_rng = root.fork(tag(&format!("{}/imu-grade", config.subject.id)));
    let grade = &config.imu_grade;
    let mounted: Vec<Mounted> = placements
        .iter()
        .map(|p| -> Result<_> {
            let mis = grade.draw_misalignment(&mut grade_rng);
            let body = model.frames()[model.frame_id(&p.frame)?].body;
            let gains = segment_joint_coordinates(model, body)
                .into_iter()
                .map(|(qi, vi)| (qi, vi, grade.soft_tissue_gain * grade_rng.normal()))
                .filter(|g| g.2 != 0.0)
                .collect();
            Ok((ImuPlacement { frame_from_sensor: p.frame_from_sensor * mis, ..p.clone() }, gains))
        })
        .collect::<Result<_>>()?;
    let soft_tissue = config
        .mocap_soft_tissue
        .then(|| SoftTissue::draw(model, &mut root.fork(tag(&format!("{}/mocap-soft-tissue", config.subject.id)))));
    let earth = default_earth_field(&GRAVITY)?;
    let specs: Vec<Vec<super::motion::MotionSpec>> = config.series.iter().map(|s| series(s)).collect::<Result<_>>()?;
    let takes: Vec<(usize, usize)> =
        (0..config.series.len()).flat_map(|s| (1..=config.repetitions).map(move |r| (s, r))).collect();
    let total = takes.len();
    // One take: generate, simulate, cut and write; returns its manifest rows and truth entries.
    let record_take = |series_index: usize, rep: usize| -> TakeResult {
        let series_name = &config.series[series_index];
        let specs = &specs[series_index];
        let mut manifest = String::new();
        let mut entries_json = Vec::new();
        let mut rng = root.fork(tag(&format!("{}/{series_name}/{rep}", config.subject.id)));
        // A performance whose centre of pressure leaves the feet (the subject would have stepped or fallen) is
        // performed again: new variations from the same stream, so the result stays deterministic.
        let mut attempt = 0;
        let (variations, traj_plates, windows, recording) = loop {
            let variations: Vec<Variation> =
                specs.iter().map(|_| Variation::random(config.subject.experience.variability(), &mut rng)).collect();
            let (traj_plates, windows) = generate_series(model, specs, &variations, config.plate_rate_hz)?;
            match simulate_plates(model, &traj_plates, &plates, &feet, &config.plate_noise, &GRAVITY, &mut rng) {
                Ok(recording) => break (variations, traj_plates, windows, recording),
                Err(e) if attempt + 1 < MAX_ATTEMPTS => {
                    log::debug!("{series_name} repetition {rep}: take performed again ({e})");
                    attempt += 1;
                }
                Err(e) => return Err(e),
            }
        };
        // Motion capture at the plates' clock, every `decimation`-th sample.
        let mocap_idx: Vec<usize> = (0..traj_plates.len()).step_by(decimation).collect();
        let mut mocap = Trajectory::new(model);
        for &i in &mocap_idx {
            let (q, v, a) = traj_plates.sample(i);
            mocap.push(traj_plates.time[i], q, v, a)?;
        }
        let imu_recs = if let Some(errors) = &config.imu_errors {
            let (traj_imu, _) = generate_series(model, specs, &variations, config.imu_rate_hz)?;
            mounted
                .iter()
                .map(|(p, gains)| {
                    if gains.is_empty() {
                        simulate_imu(model, &traj_imu, p, errors, &GRAVITY, &mut rng)
                    } else {
                        simulate_imu(model, &with_proportional_errors(&traj_imu, gains), p, errors, &GRAVITY, &mut rng)
                    }
                })
                .collect::<Result<Vec<_>>>()?
        } else {
            Vec::new()
        };
        // The grade's magnetometers: the earth's field disturbed, at each sensor, by a constant of the grade's
        // size and a drawn direction over the take (the floor, the plates and the furniture are near some
        // sensors and not others).
        let mags = match grade.magnetometer.filter(|_| !imu_recs.is_empty()) {
            Some((errors, disturbance)) => {
                let mut mag_rng = root.fork(tag(&format!("{}/{series_name}/{rep}/magnetometer", config.subject.id)));
                imu_recs
                    .iter()
                    .map(|r| {
                        let d = Vector3::new(mag_rng.normal(), mag_rng.normal(), mag_rng.normal());
                        let field = earth + d.normalize() * disturbance;
                        simulate_magnetometer(r, &errors, &field, &mut mag_rng).map(Some)
                    })
                    .collect::<Result<Vec<_>>>()?
            }
            None => vec![None; imu_recs.len()],
        };
        let end_time = traj_plates.time.last().copied().unwrap_or(0.0);
        for (k, (spec, &(start, end))) in specs.iter().zip(&windows).enumerate() {
            let cut0 = (start + rng.range(-config.cut_jitter_s, config.cut_jitter_s)).max(0.0);
            let cut1 = (end + rng.range(-config.cut_jitter_s, config.cut_jitter_s)).min(end_time).max(cut0 + 0.5);
            let rel = format!("{}/{series_name}/rep{rep:02}/M{}", config.subject.id, spec.index);
            let dir = out.join(&rel);
            std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
            let pw = plate_window(&recording, cut0, cut1);
            write_plates_csv(&dir.join("plates.csv"), &pw)?;
            if config.write_c3d {
                // The C3D starts on a 100 Hz frame of the take's clock (frame f at (f − 1)/100 s), so that its
                // times are the take's, as those of wrench.csv and mocap.csv are.
                let frame0 = (cut0 * 100.0 - 1e-9).ceil().max(0.0);
                let pw = plate_window(&recording, frame0 / 100.0 - 0.5 / config.plate_rate_hz, cut1);
                let c3d = crate::sim::plates::plates_to_c3d(&plates, &pw, config.plate_rate_hz, frame0 as u32 + 1)?;
                crate::io::c3d::write_c3d(dir.join("plates.c3d"), &c3d)?;
            }
            let mw = window(&mocap, cut0, cut1);
            // The wrench seen by the plates at the mocap samples, moved to the world frame (ground on body).
            let wrench = WrenchSeries {
                time: mw.time.clone(),
                values: mw
                    .time
                    .iter()
                    .map(|&t| {
                        let i = ((t * config.plate_rate_hz).round() as usize).min(recording.len() - 1);
                        let a = ground_wrench_from_plate(&plates[0], &recording.plates[0][i]);
                        let b = ground_wrench_from_plate(&plates[1], &recording.plates[1][i]);
                        [0, 1, 2, 3, 4, 5].map(|c| a[c] + b[c])
                    })
                    .collect(),
            };
            write_wrench(&dir.join("wrench.csv"), &wrench)?;
            // The true motion at the mocap samples, with exact velocities and accelerations.
            crate::io::csv::write_trajectory(&dir.join("truth.csv"), model, &mw)?;
            let text = mocap_csv(
                model,
                &mw,
                config.mocap_joint_noise_rad,
                config.mocap_base_noise_m,
                soft_tissue.as_ref(),
                &mut rng,
            )?;
            crate::io::write_atomic(&dir.join("mocap.csv"), text.as_bytes())?;
            for (rec, mag) in imu_recs.iter().zip(&mags) {
                let idx: Vec<usize> =
                    (0..rec.time.len()).filter(|&i| rec.time[i] >= cut0 && rec.time[i] < cut1).collect();
                let pick = |v: &Vec<[f64; 3]>| idx.iter().map(|&i| v[i]).collect::<Vec<_>>();
                let part = super::imu::ImuRecording {
                    name: rec.name.clone(),
                    time: idx.iter().map(|&i| rec.time[i]).collect(),
                    gyro: pick(&rec.gyro),
                    acc: pick(&rec.acc),
                    truth: super::imu::ImuTruth {
                        orientation: idx.iter().map(|&i| rec.truth.orientation[i]).collect(),
                        position: pick(&rec.truth.position),
                        gyro_true: pick(&rec.truth.gyro_true),
                        acc_true: pick(&rec.truth.acc_true),
                        bias_gyro: pick(&rec.truth.bias_gyro),
                        bias_acc: pick(&rec.truth.bias_acc),
                        errors: rec.truth.errors,
                    },
                };
                let mag_part = mag.as_ref().map(|m| super::imu::MagRecording {
                    mag: pick(&m.mag),
                    truth: super::imu::MagTruth {
                        field: m.truth.field,
                        mag_true: pick(&m.truth.mag_true),
                        bias_mag: pick(&m.truth.bias_mag),
                        errors: m.truth.errors,
                    },
                });
                write_imu_csv_with_mag(&dir.join(format!("imu_{}.csv", rec.name)), &part, mag_part.as_ref())?;
            }
            let _ =
                writeln!(manifest, "{rel},{series_name},M{},{},{rep},{rel}/mocap.csv", spec.index, config.subject.id);
            entries_json.push(serde_json::json!({
                "path": rel, "series": series_name, "motion": format!("M{}", spec.index), "name": spec.name,
                "repetition": rep, "true_window_s": [start, end], "cut_window_s": [cut0, cut1],
                "variation": {
                    "tempo": variations[k].tempo, "tempo_drift": variations[k].tempo_drift, "amplitude": variations[k].amplitude,
                    "posture": variations[k].posture, "limb_phase_lag_s": variations[k].limb_phase_lag_s,
                    "hesitations": variations[k].hesitations,
                },
                "imu_errors": imu_recs.iter().map(|r| serde_json::json!({"name": r.name, "errors": sensor_errors_json(&r.truth.errors)})).collect::<Vec<_>>(),
            }));
        }
        Ok((manifest, entries_json))
    };
    let next = std::sync::atomic::AtomicUsize::new(0);
    let finished = std::sync::Mutex::new(0usize);
    let threads = crate::dynamics::regressor::default_threads().min(total).max(1);
    let progress = std::sync::Mutex::new(progress);
    let results: Vec<Vec<(usize, TakeResult)>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        if k >= total {
                            break;
                        }
                        let (si, rep) = takes[k];
                        let r = record_take(si, rep);
                        let failed = r.is_err();
                        mine.push((k, r));
                        let mut f = finished.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                        *f += 1;
                        (progress.lock().unwrap_or_else(std::sync::PoisonError::into_inner))(*f, total);
                        if failed {
                            next.store(total, std::sync::atomic::Ordering::Relaxed);
                        }
                    }
                    mine
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("lab thread panicked")).collect()
    });
    let mut ordered: Vec<(usize, TakeResult)> = results.into_iter().flatten().collect();
    ordered.sort_by_key(|(k, _)| *k);
    let mut manifest = String::from("path,series,motion,subject,repetition,trajectory\n");
    let mut entries_json = Vec::new();
    for (_, r) in ordered {
        let (rows, entries) = r?;
        manifest.push_str(&rows);
        entries_json.extend(entries);
    }
    let layout = ParameterLayout::new(model)?;
    let entries_json_len = entries_json.len();
    let truth = serde_json::json!({
        "format": "dynid-sim-truth",
        "version": 1,
        "seed": config.seed,
        "subject": {
            "id": config.subject.id, "sex": config.subject.body.sex.name(), "mass_kg": config.subject.body.mass,
            "height_m": config.subject.body.height, "experience": config.subject.experience.name(),
            "deviation": config.subject.deviation, "model_fingerprint": crate::model::fingerprint(model),
            "model_spec": format!("builtin:human:mass={},height={},sex={}", config.subject.body.mass, config.subject.body.height, config.subject.body.sex.name()),
            "standard_parameter_names": layout.names(), "standard_parameters": subject.truth,
        },
        "rates_hz": {"plates": config.plate_rate_hz, "mocap": config.mocap_rate_hz, "imu": config.imu_rate_hz},
        "measurement_errors": {"plates": config.plate_errors_name(), "mocap": config.mocap_errors_name()},
        "noise": {
            "mocap_joint_rad": config.mocap_joint_noise_rad, "mocap_base_m": config.mocap_base_noise_m,
            "plates": config.plate_noise.to_json(),
        },
        "plates": plates_json(&plates),
        "imus": placements.iter().map(placement_json).collect::<Vec<_>>(),
        "imu_errors_model": config.imu_errors.map(|e| format!("{e:?}")),
        "imu_grade": config.imu_errors.map(|_| grade.to_json()),
        "imu_mounting": mounted.iter().map(|(p, gains)| serde_json::json!({
            "name": p.name,
            "true_frame_from_sensor_wxyz": [p.frame_from_sensor.w, p.frame_from_sensor.i, p.frame_from_sensor.j, p.frame_from_sensor.k],
            "soft_tissue_gains": gains.iter().map(|g| serde_json::json!({"q_index": g.0, "gain": g.2})).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "mocap_soft_tissue": soft_tissue.as_ref().map(|st| serde_json::json!({
            "joint_gains": st.joints.iter().map(|(i, g)| serde_json::json!({"q_index": i, "gain": g})).collect::<Vec<_>>(),
            "base_m_per_rad": [st.base.x, st.base.y, st.base.z],
        })),
        "entries": entries_json,
    });
    // The subject's true model, for tools that want it (identification with exact kinematics, priors).
    crate::model::write_urdf(model, &out.join(format!("{}.urdf", config.subject.id)))?;
    if !placements.is_empty() {
        let sensors: Vec<_> = placements.iter().map(sensor_placement).collect();
        crate::imu::body::write_sensor_placements(&out.join("imu_sensors.csv"), &sensors)?;
    }
    let manifest_path = out.join("manifest.csv");
    crate::io::write_atomic(&manifest_path, manifest.as_bytes())?;
    let truth_path = out.join("truth.json");
    crate::io::write_atomic(&truth_path, serde_json::to_string_pretty(&truth).expect("JSON").as_bytes())?;
    Ok(LabOutput { manifest: manifest_path, truth: truth_path, entries: entries_json_len })
}
