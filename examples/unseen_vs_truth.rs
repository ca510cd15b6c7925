//! The unseen-trial figures dynid reports, beside the parameters' error they estimate and beside the earlier path
//! (kinematics smoothed, the wrench unfiltered), on a subject whose truth is known (the synthetic lab).
//!
//! `cargo run --release --example unseen_vs_truth -- MODEL BODY TRUTH UNSEEN_TRUTH.csv [UNSEEN_MEASURED.csv]`
//! - MODEL: the identification's model spec (its own inertials are the tables; e.g.
//!   `builtin:human:mass=58,height=1.63,sex=female`); BODY, TRUTH: URDFs (an `--out-urdf`, the lab's subject);
//! - UNSEEN_TRUTH.csv: a trials list whose `trajectory` column names the unseen motions' true kinematics
//!   (`truth.csv`): the per-channel RMS of `Y(q_true)(Φ − Φ_true)` for BODY and for the tables;
//! - UNSEEN_MEASURED.csv (`trajectory, wrench`: `mocap.csv`, `wrench.csv`): the same motions as measured, on the
//!   prediction path (RMS, floor, beyond the floor) and on the earlier path.

use dynid::dynamics::ParameterLayout;
use dynid::dynamics::prediction::{BodyFigures, PooledFigures, predict_unseen};
use dynid::dynamics::session::{Cutoff, SessionOptions, SessionTrial};
use dynid::io::csv::{TrajectoryReadOptions, read_trajectory, read_wrench};
use dynid::method::session::{SessionSettings, prior_for, read_trials_manifest};
use dynid::method::unseen::{beyond_floor, measurement_floor};
use dynid::model::{Model, UrdfOptions};
use std::path::Path;

fn list(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join(" ")
}

fn rms(f: &BodyFigures) -> Vec<f64> {
    f.raw.iter().map(|c| c.rms).collect()
}

fn main() -> dynid::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 5 {
        eprintln!("usage: unseen_vs_truth MODEL BODY.urdf TRUTH.urdf UNSEEN_TRUTH.csv [UNSEEN_MEASURED.csv]");
        std::process::exit(2);
    }
    let model = Model::load(&args[1], &UrdfOptions::default())?;
    let params = |spec: &str| -> dynid::Result<Vec<f64>> {
        let m = Model::load(spec, &UrdfOptions::default())?;
        Ok(ParameterLayout::new(&m)?.model_parameters(&m))
    };
    let (phi, truth) = (params(&args[2])?, params(&args[3])?);
    let Some(tables) = prior_for(&model, &args[1], None)?.0 else {
        eprintln!("MODEL must be a builtin spec: its own inertials are the tables");
        std::process::exit(2);
    };
    let truth_list = read_trials_manifest(Path::new(&args[4]))?;
    let truth_kinematics: Vec<_> = truth_list
        .iter()
        .map(|p| Ok(read_trajectory(&p.trajectory, &model, &TrajectoryReadOptions::default())?.trajectory))
        .collect::<dynid::Result<_>>()?;
    let g = dynid::dynamics::GRAVITY;
    let score = |body: &[f64]| dynid::sim::score::unseen_wrench_rms(&model, body, &truth, &truth_kinematics, &g);
    println!(
        "true error RMS fx fy fz mx my mz (N, N·m): body {}, tables {}",
        list(&score(&phi)?),
        list(&score(&tables)?)
    );
    let Some(measured) = args.get(5) else { return Ok(()) };
    let options = SessionSettings::default().options(&model, &args[1], Some(&tables))?;
    let trials: Vec<_> = read_trials_manifest(Path::new(measured))?
        .iter()
        .map(|p| {
            let f = read_trajectory(&p.trajectory, &model, &TrajectoryReadOptions::default())?;
            let w = read_wrench(&p.wrench, &Default::default())?;
            Ok((p.trajectory.display().to_string(), f, w))
        })
        .collect::<dynid::Result<_>>()?;
    let session: Vec<SessionTrial> =
        trials.iter().map(|(n, f, w)| SessionTrial { name: n, trajectory: f, wrench: w, weight: 1.0 }).collect();
    let pooled = |o: &SessionOptions| -> dynid::Result<PooledFigures> {
        let p: Vec<_> = session
            .iter()
            .map(|t| predict_unseen(&model, &phi, Some(&tables), t.name, t.trajectory, t.wrench, o))
            .collect::<dynid::Result<_>>()?;
        PooledFigures::pool(&p)
    };
    let now = pooled(&options)?;
    let floor = measurement_floor(&model, &session, &options)?;
    let base = now.baseline.as_ref().expect("a baseline was given");
    println!(
        "prediction path: body {}, tables {}, floor {}",
        list(&rms(&now.identified)),
        list(&rms(base)),
        list(&rms(&floor))
    );
    println!(
        "beyond the floor: body {}, tables {}",
        list(&beyond_floor(&now.identified, &floor)),
        list(&beyond_floor(base, &floor))
    );
    let mut earlier = options.clone();
    earlier.regressor_cutoff = Cutoff::Off;
    let then = pooled(&earlier)?;
    println!(
        "earlier path (kinematics smoothed, wrench unfiltered): body {}, tables {}",
        list(&rms(&then.identified)),
        list(&rms(then.baseline.as_ref().expect("a baseline was given")))
    );
    Ok(())
}
