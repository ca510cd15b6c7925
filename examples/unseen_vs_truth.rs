//! The unseen-trial figure `dynid identify --validate-trials` reports, beside the parameters' error it should
//! estimate: per channel, the RMS of `Y(q_true)(Φ̂ − Φ_true)` over the unseen motions' true kinematics.
//!
//! `cargo run --release --example unseen_vs_truth -- MODEL ID.json|IDENTIFIED.urdf TRUTH.urdf UNSEEN_TRUTH.csv`
//! (UNSEEN_TRUTH.csv: a trials list whose `trajectory` column names the truth's trajectories, `truth.csv`).

use dynid::dynamics::ParameterLayout;
use dynid::dynamics::session::predict_standard;
use dynid::io::csv::{TrajectoryReadOptions, read_trajectory};
use dynid::model::{Model, UrdfOptions};
use std::path::Path;

fn main() -> dynid::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let model = Model::load(&args[1], &UrdfOptions::default())?;
    let layout = ParameterLayout::new(&model)?;
    let params = |spec: &str| -> dynid::Result<Vec<f64>> {
        let m = Model::load(spec, &UrdfOptions::default())?;
        Ok(ParameterLayout::new(&m)?.model_parameters(&m))
    };
    let (phi, truth) = (params(&args[2])?, params(&args[3])?);
    let list = Path::new(&args[4]);
    let text = std::fs::read_to_string(list).map_err(|e| dynid::Error::io(list, e))?;
    let mut err = [0.0f64; 6];
    let mut n = 0usize;
    let g = nalgebra::Vector3::new(0.0, 0.0, -9.81);
    for line in text.lines().skip(1) {
        let path = list.parent().unwrap().join(line.split(',').next().unwrap());
        let t = read_trajectory(&path, &model, &TrajectoryReadOptions::default())?.trajectory;
        let a = predict_standard(&model, &t, &phi, &g, 2)?;
        let b = predict_standard(&model, &t, &truth, &g, 2)?;
        for (x, y) in a.values.iter().zip(&b.values) {
            for c in 0..6 {
                err[c] += (x[c] - y[c]).powi(2);
            }
            n += 1;
        }
    }
    let _ = layout;
    if let Some(measured) = args.get(5) {
        use dynid::method::session::{SessionSettings, prior_for, read_trials_manifest};
        let (prior, _) = prior_for(&model, &args[1], None)?;
        let options = SessionSettings::default().options(&model, &args[1], prior.as_deref())?;
        let mut preds = Vec::new();
        for p in read_trials_manifest(Path::new(measured))? {
            let f = read_trajectory(&p.trajectory, &model, &TrajectoryReadOptions::default())?;
            let w = dynid::io::csv::read_wrench(&p.wrench, &Default::default())?;
            preds.push(dynid::dynamics::prediction::predict_unseen(&model, &truth, Some(&phi), "t", &f, &w, &options)?);
        }
        let pooled = dynid::dynamics::prediction::PooledFigures::pool(&preds)?;
        let line = |f: &dynid::dynamics::prediction::BodyFigures| {
            (0..6).map(|c| format!("{:.3}/{:.3}", f.raw[c].rms, f.offset_free[c].rms)).collect::<Vec<_>>().join(", ")
        };
        println!("truth on the processing (raw/offset-free): {}", line(&pooled.identified));
        println!("given body on the processing (raw/offset-free): {}", line(pooled.baseline.as_ref().unwrap()));
    }
    println!(
        "parameters' error RMS over {n} samples: {}",
        (0..6).map(|c| format!("{:.3}", (err[c] / n as f64).sqrt())).collect::<Vec<_>>().join(", ")
    );
    Ok(())
}

/// With `FLOOR=1`: the truth's own figure on the processing (what no body can go below), per trial list row
/// `trajectory,wrench` of measured trials given as a fifth argument.
#[allow(dead_code)]
fn unused() {}
