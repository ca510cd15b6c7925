//! An experiment (docs/identification.md, finding 11): would leave-one-series-out prediction of the measured wrench
//! choose the data's tempering? For each fixed τ (dispersion and prior-conflict tempering off) it prints the
//! held-out series' squared residuals (offsets removed) over the tables', per channel, and the full session's
//! segment errors against the truth. Set NO_IMU=1 for the recognition rung.
//! `cargo run --release --example cv_tempering -- DB DB_MODEL LAB_DIR MASS HEIGHT SEX TRUTH_URDF`
use dynid::dynamics::ParameterLayout;
use dynid::dynamics::session::{SessionOptions, SessionTrial, identify_session, predict_standard, session_kinematics};
use dynid::imu::body::read_sensor_placements;
use dynid::method::{ImuSetup, MethodOptions, Recording, Subject, identify_without_mocap};
use dynid::model::Model;
use dynid::recognition::database::Database;
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let db = Database::open(&a[0])?;
    let db_model = Model::load(&a[1], &Default::default())?;
    let lab = PathBuf::from(&a[2]);
    let subject = Subject { mass: a[3].parse()?, height: a[4].parse()?, sex: a[5].clone() };
    let sensors = read_sensor_placements(&lab.join("imu_sensors.csv"))?;
    let manifest = std::fs::read_to_string(lab.join("manifest.csv"))?;
    let mut dirs = Vec::new();
    let mut series = Vec::new();
    for line in manifest.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f[0].contains("rep01") {
            dirs.push(lab.join(f[0]));
            series.push(f[1].to_string());
        }
    }
    let use_imu = std::env::var("NO_IMU").is_err();
    let recordings: Vec<Recording> = dirs
        .iter()
        .map(|d| if use_imu { Recording::read(d)?.with_imus(d, &sensors) } else { Recording::read(d) })
        .collect::<dynid::Result<_>>()?;
    let mut options = MethodOptions { subject: Some(subject), ..MethodOptions::new(Default::default()) };
    if use_imu {
        options.imu = Some(ImuSetup::new(sensors));
    }
    let result = identify_without_mocap(&db, &db_model, &recordings, &options, &mut |_, _| {})?;
    let model = &result.model;
    let layout = ParameterLayout::new(model)?;
    let tables = layout.model_parameters(model);
    let truth_model = Model::load(&a[6], &Default::default())?;
    let truth = ParameterLayout::new(&truth_model)?.model_parameters(&truth_model);
    let names: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
    let trials: Vec<SessionTrial> = result
        .recordings
        .iter()
        .zip(&names)
        .map(|(r, n)| SessionTrial { name: n, trajectory: r.trajectory(), wrench: &r.aligned.wrench, weight: 1.0 })
        .collect();
    let base = result.session_options.clone();
    let kin: Vec<_> = trials
        .iter()
        .map(|t| session_kinematics(model, t.trajectory, t.wrench, t.name, &base))
        .collect::<dynid::Result<_>>()?;
    // Sum of squared offset-free residuals per channel of trial i under phi.
    let ssr = |i: usize, phi: &[f64]| -> dynid::Result<[f64; 6]> {
        let (traj, edge) = &kin[i];
        let pred = predict_standard(model, traj, phi, &base.gravity, base.threads)?;
        let w = &trials[i].wrench.values;
        let n = traj.len();
        let mut out = [0.0; 6];
        for c in 0..6 {
            let r: Vec<f64> = (*edge..n - edge).map(|k| w[k][c] - pred.values[k][c]).collect();
            let mean = r.iter().sum::<f64>() / r.len() as f64;
            out[c] = r.iter().map(|x| (x - mean).powi(2)).sum();
        }
        Ok(out)
    };
    let table_ssr: Vec<[f64; 6]> = (0..trials.len()).map(|i| ssr(i, &tables)).collect::<dynid::Result<_>>()?;
    let groups: Vec<String> = {
        let mut g = series.clone();
        g.sort();
        g.dedup();
        g
    };
    let score = |phi: &[f64]| -> dynid::Result<String> {
        let s = dynid::sim::score::segment_errors(&layout, phi, &truth)?;
        Ok(format!(
            "mass {:.3} %BM  CoM {:.1} mm  I {:.2} %",
            s.mass_mean_percent_body, s.com_mean_mm, s.inertia_mean_percent
        ))
    };
    println!("tables: {}", score(&tables)?);
    let auto = result.session.identification.standard.clone().unwrap();
    println!("auto (tempering {:.3}): {}", result.session.data_tempering, score(&auto)?);
    for tau in [1.0, 0.3, 0.1, 0.03, 0.01, 0.003, 0.001, 0.0003] {
        let opts = SessionOptions { dispersion: false, prior_conflict: false, data_scale: tau, ..base.clone() };
        let full = identify_session(model, &trials, &opts)?.identification.standard.unwrap();
        let mut ratio = [0.0; 6];
        let mut den = [0.0; 6];
        for g in &groups {
            let train: Vec<SessionTrial> =
                trials.iter().zip(&series).filter(|(_, s)| *s != g).map(|(t, _)| *t).collect();
            let phi = identify_session(model, &train, &opts)?.identification.standard.unwrap();
            for i in (0..trials.len()).filter(|&i| &series[i] == g) {
                let e = ssr(i, &phi)?;
                for c in 0..6 {
                    ratio[c] += e[c];
                    den[c] += table_ssr[i][c];
                }
            }
        }
        let rel: Vec<String> = (0..6).map(|c| format!("{:.3}", ratio[c] / den[c])).collect();
        let mean = (0..6).map(|c| ratio[c] / den[c]).sum::<f64>() / 6.0;
        println!("tau {tau:<7} CV ssr/tables {} mean {mean:.3} | {}", rel.join(" "), score(&full)?);
    }
    Ok(())
}
