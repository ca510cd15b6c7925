//! Identification from lab-like noisy kinematics with a prior 30 % off the truth (issue: "Identification from
//! noisy lab kinematics"): 36-DOF human, 0.1° joint-angle noise, 0.3 mm base-position noise, 2 N / 1 N·m plate
//! noise, 100 Hz, 12 s.

mod common;

use common::motion::{smooth_trajectory, wrench_of};
use common::rng::Rng;
use dynid::dynamics::identify::{IdentifyOptions, Method};
use dynid::dynamics::trial::{ParallelFilter, Trial, TrialOptions, identify_trial, prepare};
use dynid::dynamics::{GRAVITY, ParameterLayout, external_wrench, stack_base_regressor};
use dynid::io::csv::{
    DerivativeSource, TrajectoryFile, TrajectoryReadOptions, WrenchSeries, parse_trajectory, trajectory_columns,
};
use dynid::model::{self, Inertia, JointKind, Model, Trajectory};
use nalgebra::DVector;

/// Positions only (as motion capture gives them), with noise, as CSV text.
fn noisy_positions_csv(m: &Model, traj: &Trajectory, rng: &mut Rng) -> String {
    let cols = trajectory_columns(m).unwrap();
    let mut s = format!("time,{}\n", cols.positions.join(","));
    for i in 0..traj.len() {
        let (q, _, _) = traj.sample(i);
        let mut q = q.to_vec();
        for j in m.joints() {
            match &j.kind {
                JointKind::FreeFlyer => {
                    for k in 0..3 {
                        q[j.q_index + k] += 0.3e-3 * rng.normal();
                    }
                }
                JointKind::Function(f) => {
                    for k in 0..f.coordinates.len() {
                        q[j.q_index + k] += 0.1f64.to_radians() * rng.normal();
                    }
                }
                JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                    q[j.q_index] += 0.1f64.to_radians() * rng.normal()
                }
                JointKind::Fixed => {}
            }
        }
        s.push_str(&format!("{:?}", traj.time[i]));
        for v in q {
            s.push_str(&format!(",{v:?}"));
        }
        s.push('\n');
    }
    s
}

fn noisy_wrench(m: &Model, traj: &Trajectory, rng: &mut Rng) -> WrenchSeries {
    WrenchSeries {
        time: traj.time.clone(),
        values: (0..traj.len())
            .map(|i| {
                let (q, v, a) = traj.sample(i);
                let mut w = external_wrench(m, q, v, a, &GRAVITY).unwrap();
                for (c, x) in w.iter_mut().enumerate() {
                    *x += if c < 3 { 2.0 } else { 1.0 } * rng.normal();
                }
                w
            })
            .collect(),
    }
}

/// The truth with every body's mass, centre of mass and inertia 30 % off (random sign per quantity).
fn prior_model(truth: &Model, rng: &mut Rng) -> Model {
    let mut m = truth.clone();
    for b in 0..truth.n_bodies() {
        if let Some(i) = truth.bodies()[b].inertia {
            let mut f = || if rng.uniform() < 0.5 { 0.7 } else { 1.3 };
            let prior = Inertia { mass: i.mass * f(), com: i.com * f(), inertia_com: i.inertia_com * f() };
            m = m.with_inertia(b, Some(prior)).unwrap();
        }
    }
    m
}

struct Data {
    truth: Model,
    prior: Vec<f64>,
    train: (TrajectoryFile, WrenchSeries),
    test: (TrajectoryFile, WrenchSeries),
}

fn data() -> Data {
    let truth = model::builtin("human").unwrap();
    let mut rng = Rng::new(2024);
    let prior_m = prior_model(&truth, &mut rng);
    let layout = ParameterLayout::new(&prior_m).unwrap();
    let prior = layout.model_parameters(&prior_m);
    // Moderate joint amplitudes (0.2 rad), as in everyday movements rather than a designed excitation.
    let train = {
        let clean = smooth_trajectory(&truth, 12.0, 100.0, 10, 0.2);
        let csv = noisy_positions_csv(&truth, &clean, &mut rng);
        let file = parse_trajectory(&csv, "noisy.csv", &truth, &TrajectoryReadOptions::default()).unwrap();
        (file, noisy_wrench(&truth, &clean, &mut rng))
    };
    // The unseen trial is scored with its true kinematics and wrench, so that the score measures the parameters,
    // not the noise of the validation trial itself.
    let test = {
        let clean = smooth_trajectory(&truth, 12.0, 100.0, 11, 0.2);
        let w = wrench_of(&truth, &clean);
        let file = TrajectoryFile {
            trajectory: clean,
            velocities: DerivativeSource::Read,
            accelerations: DerivativeSource::Read,
        };
        (file, w)
    };
    Data { truth, prior, train, test }
}

fn run(d: &Data, method: Method, lambda: Option<f64>) -> dynid::dynamics::trial::TrialResult {
    let options = TrialOptions {
        identify: IdentifyOptions { method, prior: Some(d.prior.clone()), lambda, ..Default::default() },
        filter: Some(ParallelFilter::default()),
        ..Default::default()
    };
    let train = Trial { name: "train", trajectory: &d.train.0, wrench: &d.train.1 };
    let test = Trial { name: "test", trajectory: &d.test.0, wrench: &d.test.1 };
    identify_trial(&d.truth, &train, &[test], &options).unwrap()
}

fn nrms(r: &dynid::dynamics::trial::TrialResult) -> Vec<f64> {
    r.validation[0].residual.iter().map(|c| c.normalized_rms).collect()
}

#[test]
fn prior_regularisation_beats_least_squares_and_the_prior_alone() {
    let d = data();
    let ols = run(&d, Method::Ols, None);
    let prior = run(&d, Method::Prior, None);
    // The prior alone: predict the test trial with Φ₀.
    let layout = ParameterLayout::new(&d.truth).unwrap();
    let test = Trial { name: "test", trajectory: &d.test.0, wrench: &d.test.1 };
    let p = prepare(&d.truth, &test, Some(ParallelFilter::default())).unwrap();
    let y = stack_base_regressor(&d.truth, &layout, &p.trajectory, &GRAVITY, 2).unwrap();
    let predicted = y * DVector::from_column_slice(&d.prior);
    let alone: Vec<f64> =
        dynid::dynamics::identify::channel_stats(&p.wrench, &predicted).iter().map(|c| c.normalized_rms).collect();
    let (n_ols, n_prior) = (nrms(&ols), nrms(&prior));
    eprintln!("normalised RMS on the unseen trial (fx fy fz mx my mz):");
    eprintln!("  ols         {n_ols:.4?}");
    eprintln!(
        "  prior       {n_prior:.4?} (lambda {:.3e} by blocked cross-validation)",
        prior.identification.lambda.unwrap()
    );
    eprintln!("  prior alone {alone:.4?}");
    // The automatic weight is within a factor 10 of the best weight of a sweep.
    let auto = prior.identification.lambda.unwrap();
    let mut best = (f64::INFINITY, 0.0);
    // A fixed grid (quarter decades), independent of the automatic choice.
    for k in 0..=24 {
        let lam = 10f64.powf(k as f64 / 4.0);
        let r = run(&d, Method::Prior, Some(lam));
        let score: f64 = nrms(&r).iter().sum();
        if score < best.0 {
            best = (score, lam);
        }
    }
    for c in 0..6 {
        assert!(n_prior[c] <= 0.05, "channel {c}: prior method nRMS {} > 0.05", n_prior[c]);
        assert!(n_prior[c] < n_ols[c], "channel {c}: prior {} not better than OLS {}", n_prior[c], n_ols[c]);
        assert!(
            n_prior[c] < alone[c],
            "channel {c}: prior {} not better than the prior alone {}",
            n_prior[c],
            alone[c]
        );
    }
    let mass = prior.identification.total_mass.unwrap();
    assert!(
        (mass - d.truth.total_mass()).abs() < 1e-3 * d.truth.total_mass(),
        "total mass {mass} vs {}",
        d.truth.total_mass()
    );
    assert!(prior.dropped_samples > 0);
    eprintln!("  best swept lambda {:.3e}, automatic {auto:.3e}", best.1);
    assert!(best.1 / auto <= 10.0 && auto / best.1 <= 10.0, "automatic lambda {auto:e} vs best {:e}", best.1);
}
