//! A synthetic OpenSim lab with a known answer: an OpenSim model (the lab's scaled model) stands for the prior, a
//! perturbed copy of it for the subject (the truth). A generated motion's ground reactions are the truth's inverse
//! dynamics (dynid's, which `tests/osim.rs` holds to OpenSim 4.6's within 1e-6) with white plate noise, written as
//! OpenSim writes them: coordinates `.mot` in degrees, ground-reaction `.mot` in OpenSim's Y-up ground, and the
//! truth as `.osim` (only the inertials changed).
//!
//! Written into the output folder: `truth.osim`; `train.mot` + `train_grf.mot` (15 s), `unseen.mot` +
//! `unseen_grf.mot` (4 s, another phase of the motion, no plate noise), `static_grf.mot` (5 s of quiet standing);
//! `truth.json` (the truth's and the prior's segment masses and centres of mass).

use super::rng::SimRng;
use crate::dynamics::external_wrench;
use crate::io::csv::WrenchSeries;
use crate::io::opensim::{UpAxis, coordinates_mot_text, grf_mot_text};
use crate::model::osim::{OsimModel, osim_with_inertias, parse_osim};
use crate::model::{CoordinateUnit, Inertia, JointKind, Model, Trajectory};
use crate::{Error, Result};
use nalgebra::Vector3;
use std::path::{Path, PathBuf};

/// How the synthetic subject and its recordings differ from the model.
#[derive(Clone, Debug)]
pub struct OsimLabConfig {
    pub seed: u64,
    /// Scale of the truth's departure from the model: 1 = segment masses off by up to ±15 %, centres of mass by up
    /// to 1.5 cm, second moments with the masses (±10 % more).
    pub deviation: f64,
    /// White noise of the plates' forces, N (moments 0.3 N·m per N).
    pub plate_noise: f64,
}

impl Default for OsimLabConfig {
    fn default() -> Self {
        OsimLabConfig { seed: 1, deviation: 1.0, plate_noise: 2.0 }
    }
}

/// What [`osim_lab`] wrote.
#[derive(Clone, Debug)]
pub struct OsimLabFiles {
    pub truth: PathBuf,
    pub train: (PathBuf, PathBuf),
    pub unseen: (PathBuf, PathBuf),
    pub static_grf: PathBuf,
    pub truth_json: PathBuf,
    /// The truth's total mass, kg.
    pub truth_mass: f64,
}

/// A smooth motion of every coordinate of `model`'s function joints, sampled at `rate` Hz for `seconds`: the
/// pelvis walking slowly forward and bobbing, knees between about 9° and 60° of flexion, every other rotation
/// ±0.25 rad about its default, translations ±2 cm, each coordinate the sum of two incommensurate sinusoids (0.3–2.7
/// Hz); `phase` shifts every sinusoid (another trial). Velocities and accelerations are exact.
pub fn osim_motion(model: &Model, seconds: f64, rate: f64, phase: f64) -> Result<Trajectory> {
    let mut traj = Trajectory::new(model);
    let n = (seconds * rate).round() as usize;
    let mut coords = Vec::new();
    for j in model.joints() {
        if let JointKind::Function(f) = &j.kind {
            for (k, c) in f.coordinates.iter().enumerate() {
                coords.push((j.q_index + k, c.name.clone(), c.unit, c.default_value));
            }
        }
    }
    let (mut q, mut v, mut a) = (model.neutral_configuration(), vec![0.0; model.nv()], vec![0.0; model.nv()]);
    for i in 0..n {
        let t = i as f64 / rate;
        for (ci, (idx, name, unit, default)) in coords.iter().enumerate() {
            let p = phase + 0.7 * ci as f64;
            let (center, amp, f) = match (name.as_str(), unit) {
                ("pelvis_tx", _) => (0.0, 0.4, 0.3),
                ("pelvis_ty", _) => (0.95, 0.03, 1.7),
                ("pelvis_tz", _) => (0.0, 0.08, 0.5),
                (n, _) if n.starts_with("knee_angle") => (-0.6, 0.45, 0.9 + 0.05 * ci as f64),
                (_, CoordinateUnit::Rotational) => (*default, 0.25, 0.5 + 0.04 * ci as f64),
                (_, CoordinateUnit::Translational) => (*default, 0.02, 0.8),
            };
            // Two incommensurate sinusoids per coordinate, so that no two coordinates move in lockstep.
            let w1 = 2.0 * std::f64::consts::PI * f;
            let w2 = w1 * 1.47;
            let (a1, a2) = (0.75 * amp, 0.25 * amp);
            let (x1, x2) = (w1 * t + p, w2 * t + 1.7 * p);
            q[*idx] = center + a1 * x1.sin() + a2 * x2.sin();
            v[*idx] = a1 * w1 * x1.cos() + a2 * w2 * x2.cos();
            a[*idx] = -a1 * w1 * w1 * x1.sin() - a2 * w2 * w2 * x2.sin();
        }
        traj.push(t, &q, &v, &a)?;
    }
    Ok(traj)
}

/// The truth's inertials: per body a mass factor `1 + 0.15·deviation·u` (u uniform in ±1), the centre of mass
/// moved by up to `1.5 cm · deviation` per axis, the second moments scaled by the mass factor and another
/// `±10 %·deviation`. Massless bodies stay massless.
pub fn perturbed_inertias(model: &Model, deviation: f64, rng: &mut SimRng) -> Vec<Option<Inertia>> {
    model
        .bodies()
        .iter()
        .map(|body| {
            body.inertia.map(|i| {
                let mass_factor = 1.0 + 0.15 * deviation * rng.range(-1.0, 1.0);
                let shift = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                let shape = 1.0 + 0.1 * deviation * rng.range(-1.0, 1.0);
                Inertia {
                    mass: i.mass * mass_factor,
                    com: i.com + shift * 0.015 * deviation,
                    inertia_com: i.inertia_com * (mass_factor * shape),
                }
            })
        })
        .collect()
}

/// The ground-on-body wrench `model` needs for `traj` (world axes, moments about the origin) plus white noise of
/// `noise` N on the forces and `0.3·noise` N·m on the moments.
pub fn plate_wrench(
    model: &Model,
    traj: &Trajectory,
    gravity: &Vector3<f64>,
    noise: f64,
    rng: &mut SimRng,
) -> Result<WrenchSeries> {
    let mut values = Vec::with_capacity(traj.len());
    for i in 0..traj.len() {
        let (q, v, a) = traj.sample(i);
        let mut w = external_wrench(model, q, v, a, gravity)?;
        for (k, x) in w.iter_mut().enumerate() {
            *x += noise * if k < 3 { 1.0 } else { 0.3 } * rng.normal();
        }
        values.push(w);
    }
    Ok(WrenchSeries { time: traj.time.clone(), values })
}

/// Writes the lab (module docs) for the OpenSim model `osim` into `out`.
///
/// # Errors
/// A model without function joints (not read from `.osim`); a write that fails.
pub fn osim_lab(osim: &OsimModel, out: &Path, config: &OsimLabConfig) -> Result<OsimLabFiles> {
    let model = &osim.model;
    if !model.joints().iter().any(|j| matches!(j.kind, JointKind::Function(_))) {
        return Err(Error::invalid("sim osim-lab", "the model is not an OpenSim model (.osim)"));
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let mut rng = SimRng::new(config.seed);
    let truth_inertias = perturbed_inertias(model, config.deviation, &mut rng);
    let truth_text = osim_with_inertias(osim, &truth_inertias)?;
    let truth = parse_osim(truth_text.clone(), "truth.osim")?.model;
    let g = osim.gravity;
    let write = |name: &str, text: &str| -> Result<PathBuf> {
        let p = out.join(name);
        crate::fsutil::write_atomic(&p, text.as_bytes())?;
        Ok(p)
    };
    let truth_path = write("truth.osim", &truth_text)?;
    let phase = (config.seed % 97) as f64 * 0.37;
    let mut trial = |name: &str, seconds: f64, shift: f64, noise: f64| -> Result<(PathBuf, PathBuf)> {
        let traj = osim_motion(model, seconds, 100.0, phase + shift)?;
        let w = plate_wrench(&truth, &traj, &g, noise, &mut rng)?;
        Ok((
            write(&format!("{name}.mot"), &coordinates_mot_text(model, &traj, name, UpAxis::Y)?)?,
            write(&format!("{name}_grf.mot"), &grf_mot_text(&w, &format!("{name}_grf"), UpAxis::Y))?,
        ))
    };
    let train = trial("train", 15.0, 0.0, config.plate_noise)?;
    let unseen = trial("unseen", 4.0, 1.9, 0.0)?;
    // Quiet standing at the motion's first posture.
    let first = osim_motion(model, 0.01, 100.0, phase)?;
    let mut standing = Trajectory::new(model);
    let zeros = vec![0.0; model.nv()];
    for i in 0..500 {
        standing.push(i as f64 / 100.0, first.sample(0).0, &zeros, &zeros)?;
    }
    let w = plate_wrench(&truth, &standing, &g, config.plate_noise, &mut rng)?;
    let static_grf = write("static_grf.mot", &grf_mot_text(&w, "static_grf", UpAxis::Y))?;
    let segments: Vec<serde_json::Value> = model
        .bodies()
        .iter()
        .zip(truth.bodies())
        .filter_map(|(p, t)| {
            let (pi, ti) = (p.inertia?, t.inertia?);
            Some(serde_json::json!({
                "body": p.name,
                "truth": {"mass": ti.mass, "com": [ti.com.x, ti.com.y, ti.com.z]},
                "prior": {"mass": pi.mass, "com": [pi.com.x, pi.com.y, pi.com.z]},
            }))
        })
        .collect();
    let truth_json = write(
        "truth.json",
        &serde_json::to_string_pretty(&serde_json::json!({
            "format": "dynid-osim-lab",
            "model": osim.source_name,
            "seed": config.seed,
            "deviation": config.deviation,
            "plate_noise_N": config.plate_noise,
            "truth_mass": truth.total_mass(),
            "segments": segments,
        }))
        .expect("JSON"),
    )?;
    Ok(OsimLabFiles { truth: truth_path, train, unseen, static_grf, truth_json, truth_mass: truth.total_mass() })
}
