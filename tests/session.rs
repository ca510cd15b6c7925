//! The session estimator (`dynamics::session`): exactness with exact data, offsets recovered, agreement with
//! the prior when the data say nothing new, and honest σ by Monte Carlo over subjects drawn from the prior.

mod common;

use common::motion::{smooth_trajectory, wrench_of};
use common::rng::Rng;
use dynid::dynamics::ParameterLayout;
use dynid::dynamics::prior::{GaussianPrior, Variability, draw_body};
use dynid::dynamics::session::{
    Cutoff, Estimator, NoiseModel, Offsets, SessionOptions, SessionTrial, identify_session, predict_standard,
};
use dynid::io::csv::{DerivativeSource, TrajectoryFile, WrenchSeries};
use dynid::model::{Model, Trajectory};

fn tables() -> Model {
    dynid::model::builtin("human:mass=70,height=1.75,sex=male").unwrap()
}

/// A subject drawn from the prior's generative model, masses renormalised to the weighed mass.
fn subject(tables: &Model, rng: &mut Rng) -> Model {
    let layout = ParameterLayout::new(tables).unwrap();
    let t = layout.model_parameters(tables);
    let mut bodies: Vec<[f64; 10]> = (0..layout.bodies.len())
        .map(|b| draw_body(&t[10 * b..10 * b + 10], &Variability::published(), &mut || rng.normal()).unwrap())
        .collect();
    let total: f64 = bodies.iter().map(|b| b[0]).sum();
    let scale = 70.0 / total;
    let mut m = tables.clone();
    for (k, b) in bodies.iter_mut().enumerate() {
        for x in b.iter_mut() {
            *x *= scale;
        }
        let i = dynid::dynamics::StandardParams(*b).to_inertia().unwrap();
        m = m.with_inertia(layout.bodies[k], Some(i)).unwrap();
    }
    m
}

fn exact_file(traj: Trajectory) -> TrajectoryFile {
    TrajectoryFile { trajectory: traj, velocities: DerivativeSource::Read, accelerations: DerivativeSource::Read }
}

fn options(tables: &Model) -> SessionOptions {
    let layout = ParameterLayout::new(tables).unwrap();
    let prior =
        GaussianPrior::anthropometric(&layout.model_parameters(tables), &layout, &Variability::published()).unwrap();
    SessionOptions { prior: Some(prior), measured_mass: Some((70.0, 0.1)), ..Default::default() }
}

/// `w` with white plate noise: 2 N on the forces, 0.5 N·m on the moments.
fn with_plate_noise(mut w: WrenchSeries, rng: &mut Rng) -> WrenchSeries {
    for x in &mut w.values {
        for (c, v) in x.iter_mut().enumerate() {
            *v += if c < 3 { 2.0 } else { 0.5 } * rng.normal();
        }
    }
    w
}

fn rel_rms(a: &WrenchSeries, b: &WrenchSeries) -> f64 {
    let mut num = 0.0;
    let mut den = 0.0;
    for (x, y) in a.values.iter().zip(&b.values) {
        for c in 0..6 {
            num += (x[c] - y[c]).powi(2);
            den += y[c].powi(2);
        }
    }
    (num / den).sqrt()
}

/// Every revolute joint of `model` as a kinematic term of a-priori σ `sd`.
fn every_revolute(model: &Model, sd: f64) -> Vec<dynid::dynamics::session::KinematicOffset> {
    model
        .joints()
        .iter()
        .filter(|j| matches!(j.kind, dynid::model::JointKind::Revolute { .. }))
        .map(|j| dynid::dynamics::session::KinematicOffset { joint: j.name.clone(), sd })
        .collect()
}

/// The mean absolute segment-mass error (kg) of `r` against the true standard parameters `truth`.
fn mass_error(r: &dynid::dynamics::session::SessionResult, truth: &[f64]) -> f64 {
    let phi = r.identification.standard.as_ref().unwrap();
    let n = phi.len() / 10;
    (0..n).map(|b| (phi[10 * b] - truth[10 * b]).abs()).sum::<f64>() / n as f64
}

/// Four trials (named 1–4) of `files` with `wrenches`, identified as one session.
fn four_trials(
    model: &Model,
    files: &[TrajectoryFile],
    wrenches: &[WrenchSeries],
    opts: &SessionOptions,
) -> dynid::Result<dynid::dynamics::session::SessionResult> {
    let names = ["1", "2", "3", "4"];
    let trials: Vec<SessionTrial> = (0..4)
        .map(|k| SessionTrial { name: names[k], trajectory: &files[k], wrench: &wrenches[k], weight: 1.0 })
        .collect();
    identify_session(model, &trials, opts)
}

#[test]
fn exact_data_give_exact_predictions_and_offsets() {
    let tables = tables();
    let mut rng = Rng::new(7);
    let truth = subject(&tables, &mut rng);
    let offsets = [[3.0, -2.0, 4.0, 0.5, -0.7, 0.2], [-1.0, 1.5, -3.0, -0.4, 0.3, 0.9]];
    let mut files = Vec::new();
    let mut wrenches = Vec::new();
    for (k, o) in offsets.iter().enumerate() {
        let traj = smooth_trajectory(&truth, 5.0, 100.0, 100 + k as u64, 0.5);
        let mut w = wrench_of(&truth, &traj);
        for x in &mut w.values {
            for c in 0..6 {
                x[c] += o[c];
            }
        }
        files.push(exact_file(traj));
        wrenches.push(w);
    }
    let names = ["a", "b"];
    let trials: Vec<SessionTrial> = (0..2)
        .map(|k| SessionTrial { name: names[k], trajectory: &files[k], wrench: &wrenches[k], weight: 1.0 })
        .collect();
    let opts = options(&tables);
    let r = identify_session(&tables, &trials, &opts).unwrap();
    let phi = r.identification.standard.clone().unwrap();
    // Default settings: derivatives read, so no kinematic filter; the parallel filter is exact.
    assert!(r.trials.iter().all(|t| t.kinematics_cutoff_hz.is_none() && t.regressor_cutoff_hz.is_some()));
    let unseen = smooth_trajectory(&truth, 4.0, 100.0, 999, 0.5);
    let predicted = predict_standard(&tables, &unseen, &phi, &dynid::dynamics::GRAVITY, 1).unwrap();
    let err = rel_rms(&predicted, &wrench_of(&truth, &unseen));
    assert!(err < 1e-9, "relative RMS error on an unseen trajectory {err:e}");
    for (k, o) in offsets.iter().enumerate() {
        for (c, expected) in o.iter().enumerate() {
            assert!((r.trials[k].offset[c] - expected).abs() < 1e-6, "trial {k} channel {c}: {:?}", r.trials[k].offset);
        }
    }
    assert!((r.identification.total_mass.unwrap() - 70.0).abs() < 1e-6);
    assert!(r.segments.iter().all(|s| s.physically_consistent));
}

#[test]
fn data_that_agree_with_the_prior_leave_it_unchanged() {
    let tables = tables();
    let traj = smooth_trajectory(&tables, 4.0, 100.0, 5, 0.5);
    let w = wrench_of(&tables, &traj);
    let file = exact_file(traj);
    let trials = [SessionTrial { name: "t", trajectory: &file, wrench: &w, weight: 1.0 }];
    let opts = SessionOptions { offsets: Offsets::None, ..options(&tables) };
    let r = identify_session(&tables, &trials, &opts).unwrap();
    let layout = ParameterLayout::new(&tables).unwrap();
    let phi0 = layout.model_parameters(&tables);
    let phi = r.identification.standard.unwrap();
    let scales: Vec<f64> = (0..layout.bodies.len())
        .flat_map(|b| dynid::dynamics::prior::body_scales(&phi0[10 * b..10 * b + 10]))
        .collect();
    for j in 0..phi.len() {
        assert!((phi[j] - phi0[j]).abs() < 1e-8 * scales[j], "{}: {} vs {}", j, phi[j], phi0[j]);
    }
}

#[test]
fn ols_needs_no_prior_and_fits_exact_data() {
    let tables = tables();
    let traj = smooth_trajectory(&tables, 6.0, 100.0, 11, 0.5);
    let w = wrench_of(&tables, &traj);
    let file = exact_file(traj);
    let trials = [SessionTrial { name: "t", trajectory: &file, wrench: &w, weight: 1.0 }];
    let opts = SessionOptions {
        estimator: Estimator::Ols,
        offsets: Offsets::None,
        regressor_cutoff: Cutoff::Off,
        ..Default::default()
    };
    let r = identify_session(&tables, &trials, &opts).unwrap();
    assert!(r.segments.is_empty(), "OLS identifies base parameters, not segments");
    let layout = ParameterLayout::new(&tables).unwrap();
    let truth = r.base.from_standard(&layout.model_parameters(&tables));
    for (i, (a, b)) in r.identification.base_values.iter().zip(&truth).enumerate() {
        assert!((a - b).abs() < 1e-6 * (1.0 + b.abs()), "base {i}: {a} vs {b}");
    }
}

/// Monte Carlo over subjects drawn from the prior, exact kinematics, white noise and offsets on the plates:
/// the truth lies within ±2σ for about 95 % of the segment quantities, and the estimate is closer to the truth
/// than the tables for segment masses and centres of mass.
#[test]
fn sigma_is_honest_and_the_estimate_beats_the_tables() {
    let tables = tables();
    let layout = ParameterLayout::new(&tables).unwrap();
    let mut rng = Rng::new(2024);
    let (mut inside, mut count) = (0usize, 0usize);
    let (mut err_mass, mut err_mass_prior, mut err_com, mut err_com_prior) = (0.0, 0.0, 0.0, 0.0);
    let subjects = 6;
    for s in 0..subjects {
        let truth = subject(&tables, &mut rng);
        let tl = layout.model_parameters(&truth);
        let mut files = Vec::new();
        let mut wrenches = Vec::new();
        for k in 0..3 {
            let traj = smooth_trajectory(&truth, 5.0, 100.0, 1000 * s + k, 0.6);
            let mut w = wrench_of(&truth, &traj);
            let o: Vec<f64> = (0..6).map(|c| if c < 3 { 2.0 } else { 0.5 } * rng.normal()).collect();
            for x in &mut w.values {
                for c in 0..6 {
                    x[c] += o[c] + if c < 3 { 2.0 } else { 0.5 } * rng.normal();
                }
            }
            files.push(exact_file(traj));
            wrenches.push(w);
        }
        let names = ["1", "2", "3"];
        let trials: Vec<SessionTrial> = (0..3)
            .map(|k| SessionTrial { name: names[k], trajectory: &files[k], wrench: &wrenches[k], weight: 1.0 })
            .collect();
        let r = identify_session(&tables, &trials, &options(&tables)).unwrap();
        for (b, seg) in r.segments.iter().enumerate() {
            let t = dynid::dynamics::StandardParams(tl[10 * b..10 * b + 10].try_into().unwrap()).to_inertia().unwrap();
            let tic = t.inertia_com;
            let truth_q = [
                t.mass,
                t.com.x,
                t.com.y,
                t.com.z,
                tic[(0, 0)],
                tic[(1, 1)],
                tic[(2, 2)],
                tic[(1, 2)],
                tic[(0, 2)],
                tic[(0, 1)],
            ];
            let est = [
                seg.mass,
                seg.com.x,
                seg.com.y,
                seg.com.z,
                seg.inertia[0],
                seg.inertia[1],
                seg.inertia[2],
                seg.inertia[3],
                seg.inertia[4],
                seg.inertia[5],
            ];
            let sd = [
                seg.mass_sd,
                seg.com_sd.x,
                seg.com_sd.y,
                seg.com_sd.z,
                seg.inertia_sd[0],
                seg.inertia_sd[1],
                seg.inertia_sd[2],
                seg.inertia_sd[3],
                seg.inertia_sd[4],
                seg.inertia_sd[5],
            ];
            for q in 0..10 {
                count += 1;
                if (est[q] - truth_q[q]).abs() <= 2.0 * sd[q] {
                    inside += 1;
                }
            }
            err_mass += (seg.mass - t.mass).abs();
            err_mass_prior += (seg.prior_mass - t.mass).abs();
            err_com += (seg.com - t.com).norm();
            err_com_prior += (seg.prior_com - t.com).norm();
        }
    }
    let coverage = inside as f64 / count as f64;
    eprintln!(
        "coverage {coverage:.3}; mass error {:.4} vs tables {:.4} kg; CoM error {:.4} vs {:.4} m",
        err_mass / (subjects * 15) as f64,
        err_mass_prior / (subjects * 15) as f64,
        err_com / (subjects * 15) as f64,
        err_com_prior / (subjects * 15) as f64
    );
    assert!((0.88..=0.99).contains(&coverage), "share of truths within ±2σ: {coverage}");
    assert!(err_mass < 0.8 * err_mass_prior, "segment masses: {err_mass} vs tables {err_mass_prior}");
    assert!(err_com < 0.9 * err_com_prior, "centres of mass: {err_com} vs tables {err_com_prior}");
}

/// Data that say nothing: a wrench drowned in noise 1,000 times its dynamic spread. The estimated noise is that
/// large, and the answer is the prior — every segment quantity within a few hundredths of its prior σ, with the
/// prior's σ.
#[test]
fn uninformative_data_return_the_prior() {
    let tables = tables();
    let mut rng = Rng::new(99);
    let truth = subject(&tables, &mut rng);
    let traj = smooth_trajectory(&truth, 4.0, 100.0, 8, 0.5);
    let mut w = wrench_of(&truth, &traj);
    for x in &mut w.values {
        for v in x.iter_mut() {
            *v += 1e4 * rng.normal();
        }
    }
    let file = exact_file(traj);
    let trials = [SessionTrial { name: "noise", trajectory: &file, wrench: &w, weight: 1.0 }];
    // Without the weighed mass, which would (rightly) tighten the segments' masses through their sum.
    let opts = SessionOptions { measured_mass: None, ..options(&tables) };
    let r = identify_session(&tables, &trials, &opts).unwrap();
    assert!(r.noise_sd.iter().all(|s| *s > 1e3), "noise {:?}", r.noise_sd);
    for s in &r.segments {
        assert!(
            (s.mass - s.prior_mass).abs() < 0.05 * s.prior_mass_sd,
            "{}: mass {} vs {}",
            s.body,
            s.mass,
            s.prior_mass
        );
        for k in 0..3 {
            assert!((s.com[k] - s.prior_com[k]).abs() < 0.05 * s.prior_com_sd[k].max(1e-6), "{}: com {k}", s.body);
        }
        assert!(
            (s.mass_sd / s.prior_mass_sd - 1.0).abs() < 0.05,
            "{}: σ {} vs prior {}",
            s.body,
            s.mass_sd,
            s.prior_mass_sd
        );
    }
}

/// Kinematics that are not the ones the plates measured (every trial's regressor computed on another motion, as a
/// borrowed repetition that was performed differently): the trials' scores scatter far more than the noise model
/// allows, the data are tempered, and the segments stay no further from the truth than the tables (the previous
/// estimator, one noise variance per channel and no tempering, is printed beside: with the 1e-4 iteration tolerance
/// of its time it gave 0.466 kg against the tables' 0.436). Exact kinematics are tempered neither way.
#[test]
fn kinematics_that_do_not_explain_the_wrench_are_tempered_toward_the_tables() {
    let tables = tables();
    let layout = ParameterLayout::new(&tables).unwrap();
    let mut rng = Rng::new(4242);
    let truth = subject(&tables, &mut rng);
    let tl = layout.model_parameters(&truth);
    let t0 = layout.model_parameters(&tables);
    let (mut measured, mut wrong, mut wrenches) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..4u64 {
        let traj = smooth_trajectory(&truth, 5.0, 100.0, 300 + k, 0.5);
        let w = with_plate_noise(wrench_of(&truth, &traj), &mut rng);
        wrenches.push(w);
        measured.push(exact_file(traj));
        // The same kind of movement, not the same one: a small difference from the measured motion.
        let other = smooth_trajectory(&truth, 5.0, 100.0, 900 + k, 0.5);
        let mut borrowed = measured[k as usize].trajectory.clone();
        for i in 0..borrowed.len() {
            // Joint coordinates past the base (7 position coordinates, 6 velocity ones).
            for j in 7..borrowed.nq {
                borrowed.q[i * borrowed.nq + j] +=
                    0.15 * (other.q[i * other.nq + j] - measured[k as usize].trajectory.q[i * borrowed.nq + j]);
            }
            for j in 6..borrowed.nv {
                borrowed.v[i * borrowed.nv + j] +=
                    0.15 * (other.v[i * other.nv + j] - measured[k as usize].trajectory.v[i * borrowed.nv + j]);
                borrowed.a[i * borrowed.nv + j] +=
                    0.15 * (other.a[i * other.nv + j] - measured[k as usize].trajectory.a[i * borrowed.nv + j]);
            }
        }
        wrong.push(exact_file(borrowed));
    }
    let names = ["1", "2", "3", "4"];
    let session = |files: &[TrajectoryFile], opts: &SessionOptions| {
        let trials: Vec<SessionTrial> = (0..4)
            .map(|k| SessionTrial { name: names[k], trajectory: &files[k], wrench: &wrenches[k], weight: 1.0 })
            .collect();
        identify_session(&tables, &trials, opts).unwrap()
    };
    let mass_error = |phi: &[f64]| (0..15).map(|b| (phi[10 * b] - tl[10 * b]).abs()).sum::<f64>() / 15.0;
    let tables_error = mass_error(&t0);
    let opts = options(&tables);
    let good = session(&measured, &opts);
    let bad = session(&wrong, &opts);
    let old = session(&wrong, &SessionOptions { noise: NoiseModel::PerChannel, dispersion: false, ..options(&tables) });
    let e = |r: &dynid::dynamics::session::SessionResult| mass_error(r.identification.standard.as_ref().unwrap());
    eprintln!(
        "tempering: measured {:.3}, borrowed {:.4}; mass error kg: tables {tables_error:.4}, measured {:.4}, borrowed {:.4}, untempered {:.4}",
        good.data_tempering,
        bad.data_tempering,
        e(&good),
        e(&bad),
        e(&old)
    );
    assert!(good.data_tempering > 0.5, "exact kinematics tempered: {}", good.data_tempering);
    assert_eq!(good.conflict_tempering, 1.0, "exact kinematics in conflict with the tables");
    assert!(bad.data_tempering < 0.5, "borrowed kinematics not tempered: {}", bad.data_tempering);
    assert!(e(&good) < 0.8 * tables_error);
    assert!(e(&bad) < 1.05 * tables_error, "borrowed: {} vs tables {tables_error}", e(&bad));
}

/// A wrench whose noise is coloured (a recognised query's wrench read at the repetition's warped times by linear
/// interpolation; plate noise large beside the movement's forces, as fx, fy are) has no white tail for Winter's rule; the automatic cutoffs still stay within the movement's
/// content (≤ `MAX_MOVEMENT_CONTENT_HZ`), so that differentiated positions are not left unfiltered.
#[test]
fn coloured_plate_noise_does_not_open_the_kinematics_filter() {
    let tables = tables();
    let mut rng = Rng::new(5);
    let truth = subject(&tables, &mut rng);
    let fs = 200.0;
    let traj = smooth_trajectory(&truth, 6.0, fs, 41, 0.5);
    let exact = wrench_of(&truth, &traj);
    let n = exact.len();
    // White noise read at positions 0.6 i (linear interpolation between neighbours): low-passed, coloured.
    let white: Vec<[f64; 6]> =
        (0..n).map(|_| std::array::from_fn(|c| if c < 3 { 40.0 } else { 10.0 } * rng.normal())).collect();
    let mut w = exact.clone();
    for i in 0..n {
        let x = 0.59 * i as f64;
        let (j, u) = (x.floor() as usize, x - x.floor());
        for (c, v) in w.values[i].iter_mut().enumerate() {
            *v += white[j][c] * (1.0 - u) + white[(j + 1).min(n - 1)][c] * u;
        }
    }
    let file = TrajectoryFile {
        trajectory: traj,
        velocities: DerivativeSource::Differentiated,
        accelerations: DerivativeSource::Differentiated,
    };
    let trials = [SessionTrial { name: "coloured", trajectory: &file, wrench: &w, weight: 1.0 }];
    let r = identify_session(&tables, &trials, &options(&tables)).unwrap();
    let t = &r.trials[0];
    eprintln!("cutoffs: kinematics {:?} Hz, regressor {:?} Hz", t.kinematics_cutoff_hz, t.regressor_cutoff_hz);
    // Measured without the limit: 14.25 Hz for both (Winter finds no white tail on any channel).
    let max = 12.0;
    assert_eq!(dynid::dynamics::session::MAX_MOVEMENT_CONTENT_HZ, max);
    assert!(t.kinematics_cutoff_hz.unwrap() <= max + 1e-9);
    assert!(t.regressor_cutoff_hz.unwrap() <= max + 1e-9);
}

/// Keeps the samples `keep` of a trajectory and its wrench (the same times).
fn subsample(traj: &Trajectory, w: &WrenchSeries, keep: &[usize]) -> (Trajectory, WrenchSeries) {
    let (nq, nv) = (traj.nq, traj.nv);
    let mut t = Trajectory { time: vec![], nq, nv, q: vec![], v: vec![], a: vec![] };
    let mut ww = WrenchSeries { time: vec![], values: vec![] };
    for &i in keep {
        t.push(
            traj.time[i],
            &traj.q[i * nq..(i + 1) * nq],
            &traj.v[i * nv..(i + 1) * nv],
            &traj.a[i * nv..(i + 1) * nv],
        )
        .unwrap();
        ww.time.push(w.time[i]);
        ww.values.push(w.values[i]);
    }
    (t, ww)
}

/// A trial whose rate changes partway (100 Hz, then every other sample: 50 Hz) or that drops frames cannot be
/// filtered at one rate: refused, naming the trial and the sample; so is a wrench at other times than the
/// trajectory; jitter of a fraction of a percent passes.
#[test]
fn mixed_rates_and_dropped_frames_are_refused_naming_the_sample() {
    let tables = tables();
    let traj = smooth_trajectory(&tables, 4.0, 100.0, 5, 0.5);
    let w = wrench_of(&tables, &traj);
    let n = traj.len();
    let opts = SessionOptions { offsets: Offsets::None, ..options(&tables) };
    let run = |keep: &[usize], name: &str| {
        let (t, ww) = subsample(&traj, &w, keep);
        let file = exact_file(t);
        identify_session(&tables, &[SessionTrial { name, trajectory: &file, wrench: &ww, weight: 1.0 }], &opts)
    };
    let mixed: Vec<usize> = (0..n / 2).chain((n / 2..n).step_by(2)).collect();
    let e = run(&mixed, "mixed.csv").unwrap_err().to_string();
    assert!(
        e.contains("mixed.csv") && e.contains("not uniform") && e.contains(&format!("sample {}", n / 2 + 1)),
        "{e}"
    );
    let dropped: Vec<usize> = (0..n).filter(|&i| i != 150).collect();
    let e = run(&dropped, "dropped.csv").unwrap_err().to_string();
    assert!(e.contains("dropped.csv") && e.contains("not uniform") && e.contains("sample 150"), "{e}");
    // A wrench at other times than the trajectory (half a step late; one sample short) is refused, named.
    let file = exact_file(traj.clone());
    let refused = |name: &str, wrench: &WrenchSeries| {
        let trial = SessionTrial { name, trajectory: &file, wrench, weight: 1.0 };
        identify_session(&tables, &[trial], &opts).unwrap_err().to_string()
    };
    let mut late = w.clone();
    late.time.iter_mut().for_each(|t| *t += 0.005);
    let e = refused("late", &late);
    assert!(e.contains("wrench of late") && e.contains("sample 0") && e.contains("differ by more"), "{e}");
    let mut short = w.clone();
    short.time.pop();
    short.values.pop();
    let e = refused("short", &short);
    assert!(e.contains("wrench of short") && e.contains("must have the same times"), "{e}");
    // Times written with a few decimals: the steps jitter by ±0.5 % and the trial is accepted.
    let (mut t, mut ww) = subsample(&traj, &w, &(0..n).collect::<Vec<_>>());
    for i in 1..n - 1 {
        let jitter = if i % 2 == 0 { 0.005 } else { -0.005 } * 0.01;
        t.time[i] += jitter;
        ww.time[i] += jitter;
    }
    let file = exact_file(t);
    identify_session(&tables, &[SessionTrial { name: "jitter", trajectory: &file, wrench: &ww, weight: 1.0 }], &opts)
        .unwrap();
}

/// A plate recording (wrench CSV) that changes rate partway is refused when read for recognition: the query's
/// resampling and filters assume one rate.
#[test]
fn a_wrench_recording_with_mixed_rates_is_refused() {
    let dir = std::env::temp_dir().join(format!("dynid-mixed-rates-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("plates_mixed.csv");
    let mut text = String::from("time,fx,fy,fz,mx,my,mz\n");
    let mut t = 0.0;
    for i in 0..300 {
        text += &format!("{t},0,0,700,0,0,0\n");
        t += if i < 200 { 0.001 } else { 0.002 };
    }
    std::fs::write(&path, &text).unwrap();
    let e = dynid::method::Recording::read(&path).unwrap_err().to_string();
    assert!(e.contains("plates_mixed.csv") && e.contains("not uniform") && e.contains("sample 201"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Kinematics with a constant error in two joints, the same in every trial (an IMU mounted askew on its segment):
/// with every joint's offset modelled (`SessionOptions::kinematic_offsets`, 5° a priori, the estimator not told
/// which joints are wrong), the two errors are recovered within 2σ (and the 3 % of first order), the others stay within 2σ of zero, and the
/// segment masses come back near those of the exact kinematics; without the offsets they do not. An unknown
/// joint, a multi-degree-of-freedom one and the OLS estimator are refused.
#[test]
fn constant_joint_errors_shared_by_all_trials_are_estimated_and_marginalised() {
    use dynid::dynamics::session::KinematicOffset;
    let tables = tables();
    let layout = ParameterLayout::new(&tables).unwrap();
    let mut rng = Rng::new(77);
    let truth = subject(&tables, &mut rng);
    let tl = layout.model_parameters(&truth);
    // Measured angle = true angle + bias; the estimator's offset is the correction (true = measured + δ).
    let bias = [("l_knee", 5f64.to_radians()), ("r_hip_y", -4f64.to_radians())];
    let index = |name: &str| tables.joints().iter().find(|j| j.name == name).unwrap().q_index;
    let (mut exact, mut biased, mut wrenches) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..4u64 {
        let traj = smooth_trajectory(&truth, 5.0, 100.0, 500 + k, 0.5);
        let w = with_plate_noise(wrench_of(&truth, &traj), &mut rng);
        wrenches.push(w);
        let mut b = traj.clone();
        for i in 0..b.len() {
            for (name, d) in bias {
                b.q[i * b.nq + index(name)] += d;
            }
        }
        exact.push(exact_file(traj));
        biased.push(exact_file(b));
    }
    let session = |files: &[TrajectoryFile], opts: &SessionOptions| four_trials(&tables, files, &wrenches, opts);
    let every_joint = every_revolute(&tables, 5f64.to_radians());
    let with = SessionOptions { kinematic_offsets: every_joint.clone(), ..options(&tables) };
    let mass_error = |r: &dynid::dynamics::session::SessionResult| mass_error(r, &tl);
    let reference = session(&exact, &options(&tables)).unwrap();
    let plain = session(&biased, &options(&tables)).unwrap();
    let modelled = session(&biased, &with).unwrap();
    let exact_with = session(&exact, &with).unwrap();
    let t0 = layout.model_parameters(&tables);
    let tables_error = (0..15).map(|b| (t0[10 * b] - tl[10 * b]).abs()).sum::<f64>() / 15.0;
    eprintln!(
        "mass error kg: tables {tables_error:.4}, exact {:.4}, biased {:.4}, biased with offsets {:.4}, exact with offsets {:.4}",
        mass_error(&reference),
        mass_error(&plain),
        mass_error(&modelled),
        mass_error(&exact_with)
    );
    for (name, d) in bias {
        let o = modelled.kinematic_offsets.iter().find(|o| o.joint == name).unwrap();
        eprintln!("{name}: {:.2}° ± {:.2}° (bias {:.2}°)", o.value.to_degrees(), o.sd.to_degrees(), d.to_degrees());
        // The offsets enter to first order (∂F/∂q at the measured angles): a few per cent of δ is linearisation.
        assert!((o.value + d).abs() < 2.0 * o.sd + 0.03 * d.abs(), "{name}: {o:?} against the correction {}", -d);
        assert!(o.sd < 0.5 * o.prior_sd, "{name}: the data did not determine its offset: {o:?}");
    }
    let outside = |r: &dynid::dynamics::session::SessionResult, skip: &[&str]| {
        r.kinematic_offsets.iter().filter(|o| !skip.contains(&o.joint.as_str()) && o.value.abs() > 2.0 * o.sd).count()
    };
    assert!(outside(&modelled, &["l_knee", "r_hip_y"]) <= 2, "{:?}", modelled.kinematic_offsets);
    assert!(outside(&exact_with, &[]) <= 2, "{:?}", exact_with.kinematic_offsets);
    assert!(mass_error(&plain) > 1.4 * mass_error(&reference), "the bias did no harm: the test is not testing");
    assert!(mass_error(&modelled) < 1.25 * mass_error(&reference));
    assert!(mass_error(&exact_with) < 1.25 * mass_error(&reference));
    assert_eq!(modelled.kinematic_offsets.len(), every_joint.len());

    let refused = |offsets: Vec<KinematicOffset>, estimator: Estimator| {
        let o = SessionOptions { kinematic_offsets: offsets, estimator, ..options(&tables) };
        session(&biased, &o).unwrap_err().to_string()
    };
    let one = |joint: &str, sd: f64| vec![KinematicOffset { joint: joint.into(), sd }];
    let e = refused(one("l_kneee", 0.05), Estimator::Bayes);
    assert!(e.contains("l_kneee") && e.contains("no joint"), "{e}");
    let e = refused(one("base", 0.05), Estimator::Bayes);
    assert!(e.contains("base") && e.contains("one-degree-of-freedom"), "{e}");
    let e = refused(one("l_knee", 0.0), Estimator::Bayes);
    assert!(e.contains("l_knee") && e.contains("> 0"), "{e}");
    let e = refused(one("l_knee", 0.05), Estimator::Ols);
    assert!(e.contains("Bayesian"), "{e}");
}

/// Kinematics with an error proportional to two joints' angles, the same in every trial (skin moving with the
/// tissue, a strap turning as the muscle under it contracts): measured = true + c·true (rates and accelerations
/// too). With every joint's gain modelled (`SessionOptions::kinematic_gains`, σ 0.1 a priori, the estimator not told
/// which joints are wrong) the two gains are recovered within 2σ and the segment masses come back near those of the
/// exact kinematics; without, they do not. A gain of an unknown joint and one with OLS are refused.
#[test]
fn proportional_joint_errors_shared_by_all_trials_are_estimated_and_marginalised() {
    use dynid::dynamics::session::KinematicOffset;
    let tables = tables();
    let layout = ParameterLayout::new(&tables).unwrap();
    let mut rng = Rng::new(78);
    let truth = subject(&tables, &mut rng);
    let tl = layout.model_parameters(&truth);
    let gains = [("l_knee", 0.06), ("r_hip_y", -0.05)];
    let joint = |name: &str| tables.joints().iter().find(|j| j.name == name).unwrap().clone();
    let coords: Vec<(usize, usize, f64)> = gains
        .iter()
        .map(|&(n, c)| {
            let j = joint(n);
            (j.q_index, j.v_index, c)
        })
        .collect();
    let (mut exact, mut biased, mut wrenches) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..4u64 {
        let traj = smooth_trajectory(&truth, 5.0, 100.0, 600 + k, 0.5);
        wrenches.push(with_plate_noise(wrench_of(&truth, &traj), &mut rng));
        biased.push(exact_file(dynid::sim::grade::with_proportional_errors(&traj, &coords)));
        exact.push(exact_file(traj));
    }
    let session = |files: &[TrajectoryFile], opts: &SessionOptions| four_trials(&tables, files, &wrenches, opts);
    let every_joint = every_revolute(&tables, 0.1);
    let with = SessionOptions { kinematic_gains: every_joint.clone(), ..options(&tables) };
    let mass_error = |r: &dynid::dynamics::session::SessionResult| mass_error(r, &tl);
    let reference = session(&exact, &options(&tables)).unwrap();
    let plain = session(&biased, &options(&tables)).unwrap();
    let modelled = session(&biased, &with).unwrap();
    eprintln!(
        "mass error kg: exact {:.4}, biased {:.4}, biased with gains {:.4}",
        mass_error(&reference),
        mass_error(&plain),
        mass_error(&modelled)
    );
    assert_eq!(modelled.kinematic_gains.len(), every_joint.len());
    for (name, c) in gains {
        let o = modelled.kinematic_gains.iter().find(|o| o.joint == name).unwrap();
        eprintln!("{name}: {:.4} ± {:.4} (error {c})", o.value, o.sd);
        // The estimator's gain corrects the measurement (true = measured + g·measured): g = −c/(1 + c).
        let expected = -c / (1.0 + c);
        assert!((o.value - expected).abs() < 2.0 * o.sd + 0.05 * c.abs(), "{name}: {o:?} against {expected}");
        assert!(o.sd < 0.5 * o.prior_sd, "{name}: the data did not determine its gain: {o:?}");
    }
    assert!(mass_error(&plain) > 1.2 * mass_error(&reference), "the error did no harm: the test is not testing");
    assert!(mass_error(&modelled) < 1.25 * mass_error(&reference));
    let refused = |gains: Vec<KinematicOffset>, estimator: Estimator| {
        let o = SessionOptions { kinematic_gains: gains, estimator, ..options(&tables) };
        session(&biased, &o).unwrap_err().to_string()
    };
    let one = |joint: &str| vec![KinematicOffset { joint: joint.into(), sd: 0.1 }];
    let e = refused(one("l_kneee"), Estimator::Bayes);
    assert!(e.contains("kinematic gain of joint l_kneee") && e.contains("no joint"), "{e}");
    let e = refused(one("l_knee"), Estimator::Ols);
    assert!(e.contains("Bayesian"), "{e}");
}

/// The noise and tempering iteration stopped before it settled says so in the result's warnings; settled, it does
/// not.
#[test]
fn an_iteration_stopped_before_it_settles_is_reported() {
    let tables = tables();
    let mut rng = Rng::new(11);
    let truth = subject(&tables, &mut rng);
    let traj = smooth_trajectory(&truth, 5.0, 100.0, 31, 0.5);
    let w = with_plate_noise(wrench_of(&truth, &traj), &mut rng);
    let file = exact_file(traj);
    let trials = [SessionTrial { name: "a", trajectory: &file, wrench: &w, weight: 1.0 }];
    let settled = identify_session(&tables, &trials, &options(&tables)).unwrap();
    assert!(settled.iterations > 1);
    assert!(
        !settled.identification.warnings.iter().any(|w| w.contains("did not settle")),
        "{:?}",
        settled.identification.warnings
    );
    let stopped =
        identify_session(&tables, &trials, &SessionOptions { max_noise_iterations: 1, ..options(&tables) }).unwrap();
    assert_eq!(stopped.iterations, 1);
    assert!(
        stopped.identification.warnings.iter().any(|w| w.contains("did not settle in 1 iterations")),
        "{:?}",
        stopped.identification.warnings
    );
}

/// [`SessionOptions::max_data_weight`]: a bound above the weight the dispersion gives changes nothing; a bound
/// below it is a fixed weight (the same estimate as `DataWeight::Fixed` of that value); a smaller weight keeps
/// the estimate nearer the tables and widens its σ; a weight outside (0, 1], or one with least squares, is refused.
#[test]
fn a_bound_on_the_data_weight_holds_the_weight_below_it() {
    use dynid::dynamics::session::DataWeight;
    let tables = tables();
    let layout = ParameterLayout::new(&tables).unwrap();
    let mut rng = Rng::new(77);
    let truth = subject(&tables, &mut rng);
    let t0 = layout.model_parameters(&tables);
    let (mut files, mut wrenches) = (Vec::new(), Vec::new());
    for k in 0..3u64 {
        let traj = smooth_trajectory(&truth, 4.0, 100.0, 500 + k, 0.5);
        wrenches.push(with_plate_noise(wrench_of(&truth, &traj), &mut rng));
        files.push(exact_file(traj));
    }
    let names = ["a", "b", "c"];
    let trials: Vec<SessionTrial> = (0..3)
        .map(|k| SessionTrial { name: names[k], trajectory: &files[k], wrench: &wrenches[k], weight: 1.0 })
        .collect();
    let run = |w: DataWeight| {
        let mut o = options(&tables);
        w.apply(&mut o);
        identify_session(&tables, &trials, &o).unwrap()
    };
    let phi = |r: &dynid::dynamics::session::SessionResult| r.identification.standard.clone().unwrap();
    let free = run(DataWeight::AtMost(1.0));
    assert!(free.data_tempering > 0.5, "exact kinematics tempered: {}", free.data_tempering);
    assert!(!free.data_weight_bounded);
    // A bound the dispersion does not reach.
    let loose = run(DataWeight::AtMost((free.data_tempering * 1.5).min(1.0)));
    assert!(!loose.data_weight_bounded || free.data_tempering * 1.5 >= 1.0);
    for (a, b) in phi(&loose).iter().zip(phi(&free)) {
        assert!((a - b).abs() <= 1e-6 * (1.0 + b.abs()), "a loose bound moved the estimate: {a} vs {b}");
    }
    // A bound the dispersion exceeds is a fixed weight.
    let bounded = run(DataWeight::AtMost(0.05));
    let fixed = run(DataWeight::Fixed(0.05));
    assert!(bounded.data_weight_bounded, "exact kinematics weigh more than 0.05");
    assert!((bounded.data_tempering - 0.05 * bounded.conflict_tempering).abs() < 1e-12);
    assert!((fixed.data_tempering - 0.05 * fixed.conflict_tempering).abs() < 1e-12);
    assert_eq!(fixed.overdispersion, 1.0, "a fixed weight estimates no dispersion");
    assert!(!fixed.data_weight_bounded, "a fixed weight is not a bound the dispersion met");
    for (a, b) in phi(&bounded).iter().zip(phi(&fixed)) {
        assert!((a - b).abs() <= 1e-6 * (1.0 + b.abs()), "bounded {a} vs fixed {b}");
    }
    // Less weight: nearer the tables (in the prior's metric), wider σ.
    let l0 = options(&tables).prior.unwrap().covariance().cholesky().expect("a positive-definite prior").l();
    let distance = |r: &dynid::dynamics::session::SessionResult| {
        let d = nalgebra::DVector::from_iterator(t0.len(), phi(r).iter().zip(&t0).map(|(a, b)| a - b));
        l0.solve_lower_triangular(&d).unwrap().norm()
    };
    let (d_small, d_mid, d_full) =
        (distance(&run(DataWeight::Fixed(0.01))), distance(&fixed), distance(&run(DataWeight::Fixed(1.0))));
    eprintln!("distance from the tables (prior σ): weight 0.01 {d_small:.3}, 0.05 {d_mid:.3}, 1 {d_full:.3}");
    assert!(d_small < d_mid && d_mid < d_full, "{d_small} {d_mid} {d_full}");
    let small = run(DataWeight::Fixed(0.01));
    let full = run(DataWeight::Fixed(1.0));
    let mut ratios: Vec<f64> =
        (0..small.base_cov.nrows()).map(|i| (small.base_cov[(i, i)] / full.base_cov[(i, i)]).sqrt()).collect();
    ratios.sort_by(|a, b| a.total_cmp(b));
    let median = ratios[ratios.len() / 2];
    eprintln!("base σ at weight 0.01 over weight 1: median {median:.2}");
    assert!(ratios[0] >= 1.0 - 1e-6, "a σ shrank with less weight: {}", ratios[0]);
    assert!(median > 1.2 && median <= 10.0 + 1e-6, "median σ ratio {median} (at most √100 = 10)");
    // Refusals.
    for bad in [0.0, 1.5, f64::NAN] {
        let e = identify_session(&tables, &trials, &SessionOptions { max_data_weight: bad, ..options(&tables) })
            .unwrap_err()
            .to_string();
        assert!(e.contains("max_data_weight") && e.contains("(0, 1]"), "{e}");
    }
    let ols = SessionOptions { estimator: Estimator::Ols, prior: None, max_data_weight: 0.5, ..options(&tables) };
    let e = identify_session(&tables, &trials, &ols).unwrap_err().to_string();
    assert!(e.contains("Bayesian"), "{e}");
    assert_eq!(DataWeight::choose(None, None, 0.1, ["f", "m"]).unwrap(), DataWeight::AtMost(0.1));
    assert_eq!(DataWeight::choose(Some(0.3), None, 0.1, ["f", "m"]).unwrap(), DataWeight::Fixed(0.3));
    assert!(DataWeight::choose(Some(0.3), Some(0.5), 0.1, ["f", "m"]).is_err());
    assert!(DataWeight::choose(None, Some(2.0), 0.1, ["f", "m"]).unwrap_err().to_string().contains("m 2"));
}

/// The prior–data conflict is evaluated after the noise variances and the dispersion have settled, with them
/// held: switching it on leaves the noise and the dispersion as they were and only tempers the data further
/// (data tempering = the dispersion's × the conflict's). On a subject drawn twice as far from the tables as their
/// spreads, with exact kinematics, it pulls the estimate toward the tables and away from the truth — why
/// `dynid identify`, whose kinematics are the subject's own, leaves it off.
#[test]
fn the_prior_conflict_acts_after_the_noise_and_the_dispersion_have_settled() {
    let tables = tables();
    let layout = ParameterLayout::new(&tables).unwrap();
    let mut rng = Rng::new(2024);
    let t = layout.model_parameters(&tables);
    let mut bodies: Vec<[f64; 10]> = (0..layout.bodies.len())
        .map(|b| {
            draw_body(&t[10 * b..10 * b + 10], &Variability::published().scaled(2.0), &mut || rng.normal()).unwrap()
        })
        .collect();
    let total: f64 = bodies.iter().map(|b| b[0]).sum();
    let mut truth = tables.clone();
    for (k, b) in bodies.iter_mut().enumerate() {
        for x in b.iter_mut() {
            *x *= 70.0 / total;
        }
        truth = truth
            .with_inertia(layout.bodies[k], Some(dynid::dynamics::StandardParams(*b).to_inertia().unwrap()))
            .unwrap();
    }
    let tl = layout.model_parameters(&truth);
    let (mut files, mut wrenches) = (Vec::new(), Vec::new());
    for k in 0..4u64 {
        let traj = smooth_trajectory(&truth, 4.0, 100.0, 700 + k, 0.5);
        wrenches.push(with_plate_noise(wrench_of(&truth, &traj), &mut rng));
        files.push(exact_file(traj));
    }
    let names = ["a", "b", "c", "d"];
    let trials: Vec<SessionTrial> = (0..4)
        .map(|k| SessionTrial { name: names[k], trajectory: &files[k], wrench: &wrenches[k], weight: 1.0 })
        .collect();
    let on = identify_session(&tables, &trials, &SessionOptions { prior_conflict: true, ..options(&tables) }).unwrap();
    let off =
        identify_session(&tables, &trials, &SessionOptions { prior_conflict: false, ..options(&tables) }).unwrap();
    eprintln!(
        "conflict on: tempering {:.4} (conflict {:.4}); off: {:.4}; dispersion {:.3} / {:.3}",
        on.data_tempering, on.conflict_tempering, off.data_tempering, on.overdispersion, off.overdispersion
    );
    assert!(on.conflict_tempering < 1.0, "a subject twice as far as the spreads drew no conflict");
    assert_eq!(off.conflict_tempering, 1.0);
    assert_eq!(on.noise_sd, off.noise_sd, "the conflict moved the noise");
    assert_eq!(on.overdispersion, off.overdispersion, "the conflict moved the dispersion");
    assert!((on.data_tempering - off.data_tempering * on.conflict_tempering).abs() < 1e-12);
    let mass_error = |r: &dynid::dynamics::session::SessionResult| {
        let p = r.identification.standard.as_ref().unwrap();
        (0..15).map(|b| (p[10 * b] - tl[10 * b]).abs()).sum::<f64>() / 15.0
    };
    let tables_error = (0..15).map(|b| (t[10 * b] - tl[10 * b]).abs()).sum::<f64>() / 15.0;
    eprintln!(
        "segment mass error kg: tables {tables_error:.3}, conflict on {:.3}, off {:.3}",
        mass_error(&on),
        mass_error(&off)
    );
    assert!(mass_error(&off) < mass_error(&on), "exact kinematics: the conflict helped");
    // The result says the data were all but discarded, and why.
    let warned = |r: &dynid::dynamics::session::SessionResult| {
        r.identification.warnings.iter().any(|w| w.contains("prior–data conflict weighed the data"))
    };
    assert!(warned(&on), "{:?}", on.identification.warnings);
    assert!(!warned(&off), "{:?}", off.identification.warnings);
}
