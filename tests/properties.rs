//! Property tests of the numerical core (proptest): the base-link regressor times the parameters is the
//! Newton–Euler wrench on random trees and motions; identification does not depend on the order of the trials,
//! on the order in which the model lists its bodies, or — for least squares — on the world frame the kinematics
//! and the wrench are expressed in (a rigid change of frame with gravity turned alike).

mod common;

use common::motion::{smooth_trajectory, wrench_of};
use dynid::dynamics::session::{Cutoff, Estimator, Offsets, SessionOptions, SessionTrial, identify_session};
use dynid::dynamics::{GRAVITY, ParameterLayout, StandardParams, external_wrench, stack_base_regressor};
use dynid::io::csv::{DerivativeSource, TrajectoryFile, WrenchSeries};
use dynid::model::{Inertia, JointKind, Model, ModelBuilder, Trajectory};
use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};
use proptest::prelude::*;

/// A physically consistent body from 10 numbers in [0, 1): mass 0.2–5 kg, CoM within 0.3 m, principal
/// moments from positive "half-axes" (so they satisfy the triangle inequality), a random principal frame.
fn body(u: &[f64]) -> Inertia {
    let mass = 0.2 + 4.8 * u[0];
    let com = Vector3::new(u[1] - 0.5, u[2] - 0.5, u[3] - 0.5) * 0.6;
    let (a, b, c) = (0.02 + 0.2 * u[4], 0.02 + 0.2 * u[5], 0.02 + 0.2 * u[6]);
    let d = Matrix3::from_diagonal(&Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b)) * (mass / 5.0);
    let r = UnitQuaternion::from_euler_angles(6.3 * u[7], 6.3 * u[8], 6.3 * u[9]).to_rotation_matrix().into_inner();
    Inertia { mass, com, inertia_com: r * d * r.transpose() }
}

/// A random tree: a free-flyer root, then `parents.len()` bodies each hung from an earlier one by a revolute
/// (random axis) or prismatic joint at a random placement.
fn random_tree(parents: &[usize], kinds: &[bool], u: &[f64]) -> Model {
    let mut b = ModelBuilder::new("random_tree");
    let mut ids =
        vec![b.add_body("b0", None, "base", JointKind::FreeFlyer, Isometry3::identity(), None, Some(body(&u[0..10])))];
    for (k, (&p, &revolute)) in parents.iter().zip(kinds).enumerate() {
        let w = &u[10 * (k + 1)..10 * (k + 2)];
        let axis = Unit::new_normalize(Vector3::new(w[0] - 0.5, w[1] - 0.5, w[2] - 0.45));
        let kind = if revolute { JointKind::Revolute { axis } } else { JointKind::Prismatic { axis } };
        let placement = Isometry3::from_parts(
            Translation3::new(w[3] - 0.5, w[4] - 0.5, w[5] - 0.5),
            UnitQuaternion::from_euler_angles(w[6] * 3.0, w[7] * 3.0, w[8] * 3.0),
        );
        let inertia = body(&[w[9], w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7], w[8]]);
        ids.push(b.add_body(
            format!("b{}", k + 1),
            Some(ids[p % ids.len()]),
            format!("j{}", k + 1),
            kind,
            placement,
            None,
            Some(inertia),
        ));
    }
    b.build().unwrap()
}

fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn regressor_times_parameters_is_newton_euler_on_random_trees(
        parents in prop::collection::vec(0usize..8, 1..7),
        kinds in prop::collection::vec(any::<bool>(), 7),
        u in prop::collection::vec(0.0f64..1.0, 80),
        seed in any::<u64>(),
    ) {
        let m = random_tree(&parents, &kinds, &u);
        let layout = ParameterLayout::new(&m).unwrap();
        let phi = nalgebra::DVector::from_vec(layout.model_parameters(&m));
        let traj = dynid::dynamics::base::random_trajectory(&m, 4, seed);
        let w = stack_base_regressor(&m, &layout, &traj, &GRAVITY, 1).unwrap() * &phi;
        for i in 0..traj.len() {
            let (q, v, a) = traj.sample(i);
            let ne = external_wrench(&m, q, v, a, &GRAVITY).unwrap();
            let err = rel_err(&w.as_slice()[6 * i..6 * i + 6], &ne);
            prop_assert!(err < 1e-9, "sample {i}: YB1·Φ vs Newton–Euler {err:e}");
        }
    }
}

fn exact(traj: Trajectory) -> TrajectoryFile {
    TrajectoryFile { trajectory: traj, velocities: DerivativeSource::Read, accelerations: DerivativeSource::Read }
}

/// A subject (builtin:human's tables with every segment's parameters perturbed by up to ±`spread`), three short
/// trials of it, and their wrenches with plate noise of `noise` N (N·m / 10 for moments).
fn lab(seed: u64, noise: f64) -> (Model, Vec<TrajectoryFile>, Vec<WrenchSeries>) {
    let tables = dynid::model::builtin("human:mass=70,height=1.75,sex=male").unwrap();
    let layout = ParameterLayout::new(&tables).unwrap();
    let mut rng = common::rng::Rng::new(seed);
    let mut truth = tables.clone();
    let t = layout.model_parameters(&tables);
    for (k, &b) in layout.bodies.iter().enumerate() {
        let mut p = StandardParams(t[10 * k..10 * k + 10].try_into().unwrap()).to_inertia().unwrap();
        p.mass *= rng.range(0.9, 1.1);
        p.com += Vector3::new(rng.range(-0.01, 0.01), rng.range(-0.01, 0.01), rng.range(-0.01, 0.01));
        p.inertia_com *= rng.range(0.9, 1.1);
        truth = truth.with_inertia(b, Some(p)).unwrap();
    }
    let mut files = Vec::new();
    let mut wrenches = Vec::new();
    for k in 0..3 {
        let traj = smooth_trajectory(&truth, 2.5, 100.0, seed * 10 + k, 0.5);
        let mut w = wrench_of(&truth, &traj);
        for x in &mut w.values {
            for (c, v) in x.iter_mut().enumerate() {
                *v += noise * if c < 3 { 1.0 } else { 0.1 } * rng.normal();
            }
        }
        files.push(exact(traj));
        wrenches.push(w);
    }
    (tables, files, wrenches)
}

fn identify(
    model: &Model,
    files: &[TrajectoryFile],
    wrenches: &[WrenchSeries],
    options: &SessionOptions,
) -> dynid::dynamics::session::SessionResult {
    let names = ["t0", "t1", "t2"];
    let trials: Vec<SessionTrial> = (0..files.len())
        .map(|k| SessionTrial { name: names[k], trajectory: &files[k], wrench: &wrenches[k], weight: 1.0 })
        .collect();
    identify_session(model, &trials, options).unwrap()
}

fn bayes(tables: &Model) -> SessionOptions {
    let layout = ParameterLayout::new(tables).unwrap();
    let prior = dynid::dynamics::prior::GaussianPrior::anthropometric(
        &layout.model_parameters(tables),
        &layout,
        &dynid::dynamics::prior::Variability::published(),
    )
    .unwrap();
    SessionOptions { prior: Some(prior), measured_mass: Some((70.0, 0.1)), ..Default::default() }
}

fn ols() -> SessionOptions {
    SessionOptions {
        estimator: Estimator::Ols,
        offsets: Offsets::None,
        regressor_cutoff: Cutoff::Off,
        kinematics_cutoff: Cutoff::Off,
        ..Default::default()
    }
}

/// The trajectory and wrench seen from another world frame, `x' = R x + t`: the base pose and its (world-axes)
/// velocities and accelerations turned, joints unchanged; forces turned, moments turned and carried to the new
/// origin (`M' = R M + t × R F`).
fn moved(
    files: &[TrajectoryFile],
    wrenches: &[WrenchSeries],
    r: &UnitQuaternion<f64>,
    t: &Vector3<f64>,
) -> (Vec<TrajectoryFile>, Vec<WrenchSeries>) {
    let files = files
        .iter()
        .map(|f| {
            let mut tr = f.trajectory.clone();
            let (nq, nv) = (tr.nq, tr.nv);
            for i in 0..tr.len() {
                let q = &mut tr.q[i * nq..(i + 1) * nq];
                let p = r * Vector3::new(q[0], q[1], q[2]) + t;
                let o = r * UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[4], q[5], q[6]));
                q[..3].copy_from_slice(p.as_slice());
                q[3..7].copy_from_slice(&[o.w, o.i, o.j, o.k]);
                for x in [&mut tr.v[i * nv..(i + 1) * nv], &mut tr.a[i * nv..(i + 1) * nv]] {
                    for k in [0, 3] {
                        let v = r * Vector3::new(x[k], x[k + 1], x[k + 2]);
                        x[k..k + 3].copy_from_slice(v.as_slice());
                    }
                }
            }
            TrajectoryFile { trajectory: tr, ..f.clone() }
        })
        .collect();
    let wrenches = wrenches
        .iter()
        .map(|w| WrenchSeries {
            time: w.time.clone(),
            values: w
                .values
                .iter()
                .map(|x| {
                    let f = r * Vector3::new(x[0], x[1], x[2]);
                    let m = r * Vector3::new(x[3], x[4], x[5]) + t.cross(&f);
                    [f.x, f.y, f.z, m.x, m.y, m.z]
                })
                .collect(),
        })
        .collect();
    (files, wrenches)
}

proptest! {
    // Each case identifies a whole-body session three times over: a few cases, each a fresh subject.
    #![proptest_config(ProptestConfig { cases: 3, ..ProptestConfig::default() })]

    #[test]
    fn identification_does_not_depend_on_the_order_of_the_trials(seed in 1u64..1000, rotate in 1usize..3) {
        let (tables, files, wrenches) = lab(seed, 2.0);
        let options = bayes(&tables);
        let a = identify(&tables, &files, &wrenches, &options);
        let (mut f2, mut w2) = (files.clone(), wrenches.clone());
        f2.rotate_left(rotate);
        w2.rotate_left(rotate);
        let b = identify(&tables, &f2, &w2, &options);
        let (pa, pb) = (a.identification.standard.unwrap(), b.identification.standard.unwrap());
        prop_assert!(rel_err(&pb, &pa) < 1e-8, "{:e}", rel_err(&pb, &pa));
    }

    #[test]
    fn identification_does_not_depend_on_the_world_frame(
        seed in 1u64..1000,
        angles in prop::array::uniform3(-3.0f64..3.0),
        t in prop::array::uniform3(-2.0f64..2.0),
    ) {
        let r = UnitQuaternion::from_euler_angles(angles[0], angles[1], angles[2]);
        let t = Vector3::from(t);
        let (tables, files, wrenches) = lab(seed, 2.0);
        // Least squares with equal channel weights and no filter: a rotation keeps every residual's norm, so the
        // estimate on noisy data is the same; a translation too with exact data (moments then mix with forces).
        let options = ols();
        let base = identify(&tables, &files, &wrenches, &options);
        let (f2, w2) = moved(&files, &wrenches, &r, &Vector3::zeros());
        let turned = identify(&tables, &f2, &w2, &SessionOptions { gravity: r * GRAVITY, ..ols() });
        // Compared by what they identify (the base parameters' representative columns may differ): the wrench both
        // predict for a motion in the original frame.
        let probe = smooth_trajectory(&tables, 2.0, 50.0, 77, 0.5);
        let predicted = |r: &dynid::dynamics::session::SessionResult| -> Vec<f64> {
            let phi = dynid::method::session::prediction_parameters(r);
            let w = dynid::dynamics::session::predict_standard(&tables, &probe, &phi, &GRAVITY, 1).unwrap();
            w.values.iter().flatten().copied().collect()
        };
        let (a, b) = (predicted(&base), predicted(&turned));
        prop_assert!(rel_err(&b, &a) < 1e-7, "rotation: {:e}", rel_err(&b, &a));
        let (tables, files, wrenches) = lab(seed, 0.0);
        let exact_base = identify(&tables, &files, &wrenches, &options);
        let (f3, w3) = moved(&files, &wrenches, &r, &t);
        let moved_r = identify(&tables, &f3, &w3, &SessionOptions { gravity: r * GRAVITY, ..ols() });
        let (a, b) = (predicted(&exact_base), predicted(&moved_r));
        prop_assert!(rel_err(&b, &a) < 1e-7, "rotation + translation: {:e}", rel_err(&b, &a));
    }

    #[test]
    fn the_bayesian_session_estimate_does_not_depend_on_the_world_frame(
        seed in 1u64..1000,
        angles in prop::array::uniform3(-3.0f64..3.0),
        t in prop::array::uniform3(-5.0f64..5.0),
        differentiated in any::<bool>(),
    ) {
        // Per-channel noise, offsets, residual analyses and the prior's cutoff choice all work in the session frame
        // (gravity up, the root's mean heading, the floor under it), which a rigid change of the world carries
        // along: the estimate and its σ are the same. Noisy plates; with `differentiated` the kinematics are
        // positions only, smoothed and differentiated by the estimator (the prior-consistent cutoff choice).
        let r = UnitQuaternion::from_euler_angles(angles[0], angles[1], angles[2]);
        let t = Vector3::from(t);
        let (tables, mut files, wrenches) = lab(seed, 2.0);
        if differentiated {
            for f in &mut files {
                f.velocities = DerivativeSource::Differentiated;
                f.accelerations = DerivativeSource::Differentiated;
            }
        }
        let options = bayes(&tables);
        let a = identify(&tables, &files, &wrenches, &options);
        let (f2, w2) = moved(&files, &wrenches, &r, &t);
        let b = identify(&tables, &f2, &w2, &SessionOptions { gravity: r * GRAVITY, ..bayes(&tables) });
        let (pa, pb) = (a.identification.standard.clone().unwrap(), b.identification.standard.clone().unwrap());
        prop_assert!(rel_err(&pb, &pa) < 1e-7, "standard parameters: {:e}", rel_err(&pb, &pa));
        for (sa, sb) in a.segments.iter().zip(&b.segments) {
            prop_assert!((sa.mass_sd - sb.mass_sd).abs() <= 1e-6 * sa.mass_sd, "{}: σ {} vs {}", sa.body, sa.mass_sd, sb.mass_sd);
        }
        prop_assert!((a.data_tempering - b.data_tempering).abs() <= 1e-7 * a.data_tempering);
        // The frame itself moved with the world, and the offsets are reported in each one's world frame.
        let moved_frame = nalgebra::Isometry3::from_parts(nalgebra::Translation3::from(t), r) * a.frame.world_from_session;
        prop_assert!((moved_frame.to_homogeneous() - b.frame.world_from_session.to_homogeneous()).abs().max() < 1e-9);
        for (ta, tb) in a.trials.iter().zip(&b.trials) {
            let f = r * Vector3::new(ta.offset[0], ta.offset[1], ta.offset[2]);
            let m = r * Vector3::new(ta.offset[3], ta.offset[4], ta.offset[5]) + t.cross(&f);
            let expect = [f.x, f.y, f.z, m.x, m.y, m.z];
            prop_assert!(rel_err(&tb.offset, &expect) < 1e-6, "offsets {:?} vs {:?}", tb.offset, expect);
        }
    }
}

/// The body order of a model is how its URDF lists the joints; the identified segments are the same whatever it is.
#[test]
fn identification_does_not_depend_on_the_order_of_the_bodies() {
    let (tables, files, wrenches) = lab(5, 2.0);
    let urdf = dynid::model::to_urdf_string(&tables);
    // The same tree with the legs' joints listed before everything else: a different body order.
    let mut legs = Vec::new();
    let mut rest = Vec::new();
    let mut in_joint = false;
    let mut current = String::new();
    let mut head = String::new();
    let mut tail = String::new();
    for line in urdf.lines() {
        let l = line.trim_start();
        if l.starts_with("<joint") {
            in_joint = true;
            current.clear();
        }
        if in_joint {
            current.push_str(line);
            current.push('\n');
            if l.starts_with("</joint>") || (l.starts_with("<joint") && l.ends_with("/>")) {
                in_joint = false;
                if current.contains("_hip_") || current.contains("_knee") || current.contains("_ankle") {
                    legs.push(current.clone());
                } else {
                    rest.push(current.clone());
                }
            }
        } else if rest.is_empty() && legs.is_empty() {
            head.push_str(line);
            head.push('\n');
        } else {
            tail.push_str(line);
            tail.push('\n');
        }
    }
    assert!(legs.len() >= 10, "the legs' joints were found ({})", legs.len());
    let reordered_text = format!("{head}{}{}{tail}", legs.concat(), rest.concat());
    let reordered = dynid::model::from_urdf_str(&reordered_text, "reordered.urdf", &Default::default()).unwrap();
    let original = dynid::model::from_urdf_str(&urdf, "original.urdf", &Default::default()).unwrap();
    let (lo, lr) = (ParameterLayout::new(&original).unwrap(), ParameterLayout::new(&reordered).unwrap());
    assert_ne!(lo.body_names, lr.body_names, "the body order changed");
    // Each model reads the same trajectory files by column name.
    let as_model = |m: &Model| -> Vec<TrajectoryFile> {
        files
            .iter()
            .map(|f| {
                let text = dynid::io::csv::trajectory_to_csv(&tables, &f.trajectory).unwrap();
                dynid::io::csv::parse_trajectory(&text, "t.csv", m, &Default::default()).unwrap()
            })
            .collect()
    };
    let a = identify(&original, &as_model(&original), &wrenches, &bayes(&original));
    let b = identify(&reordered, &as_model(&reordered), &wrenches, &bayes(&reordered));
    for s in &a.segments {
        let t = b.segments.iter().find(|x| x.body == s.body).unwrap();
        assert!((s.mass - t.mass).abs() < 1e-8 * s.mass, "{}: {} vs {}", s.body, s.mass, t.mass);
        assert!((s.com - t.com).norm() < 1e-8, "{}", s.body);
        assert!((s.mass_sd - t.mass_sd).abs() < 1e-7 * s.mass_sd, "{}", s.body);
    }
}
