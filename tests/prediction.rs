//! The one prediction path for unseen trials (`dynid::dynamics::prediction`) against known answers: exact data
//! are predicted exactly whatever the cutoffs; with white position noise of known σ the measurement's floor that
//! dynid estimates (a fit to the unseen data, no truth used) matches the truth body's figure by Monte Carlo, and a
//! body's figure beyond the floor matches its own error on the true kinematics.

mod common;

use common::motion::{smooth_trajectory, wrench_of};
use common::rng::Rng;
use dynid::dynamics::ParameterLayout;
use dynid::dynamics::prediction::{PooledFigures, predict_unseen};
use dynid::dynamics::session::{Cutoff, SessionOptions, SessionTrial};
use dynid::io::csv::{DerivativeSource, TrajectoryFile, WrenchSeries};
use dynid::method::session::{SessionSettings, prior_for};
use dynid::method::unseen::{beyond_floor, measurement_floor};
use dynid::model::{JointKind, Model, Trajectory};

const SPEC: &str = "builtin:human:mass=70,height=1.75";

fn setup() -> (Model, Vec<f64>, SessionOptions) {
    let model = Model::load(SPEC, &Default::default()).unwrap();
    let (tables, _) = prior_for(&model, SPEC, None).unwrap();
    let tables = tables.unwrap();
    let options = SessionSettings::default().options(&model, SPEC, Some(&tables)).unwrap();
    (model, tables, options)
}

/// The trajectory's positions with white noise of σ (rad) on every one-degree-of-freedom joint, derivatives to
/// be computed (a motion-capture export).
fn noisy(model: &Model, t: &Trajectory, sigma: f64, rng: &mut Rng) -> TrajectoryFile {
    let mut t = t.clone();
    let coords: Vec<usize> =
        model.joints().iter().filter(|j| matches!(j.kind, JointKind::Revolute { .. })).map(|j| j.q_index).collect();
    for i in 0..t.len() {
        for &c in &coords {
            t.q[i * t.nq + c] += sigma * rng.normal();
        }
    }
    TrajectoryFile {
        trajectory: t,
        velocities: DerivativeSource::Differentiated,
        accelerations: DerivativeSource::Differentiated,
    }
}

#[test]
fn exact_kinematics_and_wrench_are_predicted_exactly_whatever_the_cutoffs() {
    let (model, tables, options) = setup();
    let t = smooth_trajectory(&model, 8.0, 100.0, 11, 0.4);
    let w = wrench_of(&model, &t);
    let file =
        TrajectoryFile { trajectory: t, velocities: DerivativeSource::Read, accelerations: DerivativeSource::Read };
    // A body that is not the truth, scored beside it on the same samples.
    let mut other = tables.clone();
    other[0] *= 1.2;
    for fc in [Cutoff::Auto, Cutoff::Hz(0.5), Cutoff::Hz(2.0), Cutoff::Hz(8.0), Cutoff::Off] {
        let mut o = options.clone();
        o.regressor_cutoff = fc;
        let p = predict_unseen(&model, &tables, Some(&other), "exact", &file, &w, &o).unwrap();
        assert_eq!(p.processing.kinematics_cutoff_hz, None, "derivatives read are used as read");
        for c in 0..6 {
            let s = &p.identified_figures.raw[c];
            assert!(s.rms < 1e-9 * s.measured_std.max(1.0), "{fc:?} {}: {} (std {})", s.name, s.rms, s.measured_std);
        }
        let b = p.baseline_figures.as_ref().unwrap();
        assert!(b.raw[2].rms > 1.0, "the other body is scored on the same data: {}", b.raw[2].rms);
        assert_eq!(p.samples(), p.measured.len());
        assert!(p.processing.describe().contains("as read from the file"), "{}", p.processing.describe());
    }
}

#[test]
fn the_floor_matches_monte_carlo_and_a_body_beyond_it_its_own_error() {
    let (model, tables, options) = setup();
    let layout = ParameterLayout::new(&model).unwrap();
    let truth = tables.clone();
    // A body in error of the order of the floor: the trunk 0.6 kg heavier with its centre of mass 1 cm higher, the
    // thighs 0.3 kg lighter.
    let mut wrong = tables.clone();
    let body = |name: &str| layout.body_names.iter().position(|b| b == name).unwrap();
    let trunk = body("torso");
    let (m0, mz0) = (wrong[10 * trunk], wrong[10 * trunk + 3]);
    wrong[10 * trunk] = m0 + 0.6;
    wrong[10 * trunk + 3] = (mz0 / m0 + 0.01) * (m0 + 0.6);
    for thigh in ["l_thigh", "r_thigh"] {
        let k = body(thigh);
        let scale = (wrong[10 * k] - 0.3) / wrong[10 * k];
        for x in &mut wrong[10 * k..10 * k + 10] {
            *x *= scale;
        }
    }
    let motions: Vec<Trajectory> = (0..4).map(|s| smooth_trajectory(&model, 15.0, 100.0, 20 + s, 0.5)).collect();
    let wrenches: Vec<WrenchSeries> = motions.iter().map(|t| wrench_of(&model, t)).collect();
    let sigma = 0.5f64.to_radians();
    let draw = |seed: u64| -> Vec<TrajectoryFile> {
        let mut rng = Rng::new(seed);
        motions.iter().map(|t| noisy(&model, t, sigma, &mut rng)).collect()
    };
    let figures = |files: &[TrajectoryFile], phi: &[f64]| -> PooledFigures {
        let p: Vec<_> = files
            .iter()
            .zip(&wrenches)
            .map(|(f, w)| predict_unseen(&model, phi, None, "unseen", f, w, &options).unwrap())
            .collect();
        PooledFigures::pool(&p).unwrap()
    };
    // Monte Carlo: the truth's own figure on the processing, over draws of the noise.
    let draws = 8;
    let mut truth_ms = [0.0; 6];
    for d in 0..draws {
        let f = figures(&draw(100 + d), &truth);
        for (ms, c) in truth_ms.iter_mut().zip(&f.identified.raw) {
            *ms += c.rms.powi(2) / draws as f64;
        }
    }
    let mc_floor: Vec<f64> = truth_ms.iter().map(|x| x.sqrt()).collect();
    // dynid's floor from one draw, no truth used; the wrong body's figure beyond it against its true error.
    let files = draw(7);
    let trials: Vec<SessionTrial> = files
        .iter()
        .zip(&wrenches)
        .map(|(f, w)| SessionTrial { name: "unseen", trajectory: f, wrench: w, weight: 1.0 })
        .collect();
    let floor = measurement_floor(&model, &trials, &options).unwrap();
    let wrong_figures = figures(&files, &wrong);
    let beyond = beyond_floor(&wrong_figures.identified, &floor);
    let true_error =
        dynid::sim::score::unseen_wrench_rms(&model, &wrong, &truth, &motions, &dynid::dynamics::GRAVITY).unwrap();
    for c in 0..6 {
        let name = floor.raw[c].name;
        println!(
            "{name}: floor {:.3} (Monte Carlo {:.3}); wrong body {:.3}, beyond the floor {:.3}, its error on the true kinematics {:.3}",
            floor.raw[c].rms, mc_floor[c], wrong_figures.identified.raw[c].rms, beyond[c], true_error[c]
        );
        assert!(
            (floor.raw[c].rms / mc_floor[c] - 1.0).abs() < 0.10,
            "{name}: floor {} vs {}",
            floor.raw[c].rms,
            mc_floor[c]
        );
        if true_error[c] > 0.5 * floor.raw[c].rms {
            assert!((beyond[c] / true_error[c] - 1.0).abs() < 0.20, "{name}: {} vs {}", beyond[c], true_error[c]);
        }
    }
}
