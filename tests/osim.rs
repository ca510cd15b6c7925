//! The `.osim` reader and function-based joints against OpenSim 4.6 (golden vectors written by
//! `tests/golden/opensim_oracle.py` from the models in `../shared/data/opensim/`): function values and
//! derivatives, body transforms in ground, every coordinate's generalized force and the root residuals.
//! With `DYNID_OPENSIM_PYTHON` set to a Python with `opensim==4.6` (CI's venv), the oracle is also run afresh.

use dynid::dynamics::external_wrench;
use dynid::dynamics::residuals::{generalized_forces, root_generalized_forces};
use dynid::model::function::{ScalarFunction, Spline};
use dynid::model::osim::{OsimOptions, read_osim, read_osim_with, world_from_ground};
use dynid::model::{Workspace, forward_kinematics};
use nalgebra::{Matrix3, Vector3};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn shared_models() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/opensim");
    if dir.join("gait2392_thelen2003muscle.osim").exists() {
        return Some(dir);
    }
    assert_ne!(std::env::var("DYNID_REQUIRE_DATA").as_deref(), Ok("1"), "{} is missing", dir.display());
    eprintln!("SKIP: {} is missing", dir.display());
    None
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/opensim")
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn check_functions(golden: &Path) {
    let doc = read_json(&golden.join("functions.json"));
    let mut checked = 0;
    for case in doc["cases"].as_array().unwrap() {
        let kind = case["type"].as_str().unwrap();
        let f = match kind {
            "SimmSpline" => ScalarFunction::SimmSpline(Spline::new(floats(&case["x"]), floats(&case["y"]), "t").unwrap()),
            "PiecewiseLinearFunction" => ScalarFunction::piecewise_linear(floats(&case["x"]), floats(&case["y"]), "t").unwrap(),
            "MultiplierFunction" => ScalarFunction::Multiplier {
                scale: case["scale"].as_f64().unwrap(),
                function: Box::new(ScalarFunction::SimmSpline(
                    Spline::new(floats(&case["x"]), floats(&case["y"]), "t").unwrap(),
                )),
            },
            "PolynomialFunction" => ScalarFunction::Polynomial(floats(&case["coefficients"])),
            "LinearFunction" => {
                let c = floats(&case["coefficients"]);
                ScalarFunction::Linear { slope: c[0], intercept: c[1] }
            }
            other => panic!("unknown case {other}"),
        };
        let n = case["x"].as_array().map_or(0, |x| x.len());
        for (t, jet) in floats(&case["points"]).iter().zip(case["jets"].as_array().unwrap()) {
            let want = floats(jet);
            let got = f.jet(*t);
            // OpenSim's piecewise-linear second derivative and, at a knot, which side's slope it takes are its own
            // business: the value must agree everywhere, the derivatives away from knots.
            let at_knot = case["x"].as_array().is_some_and(|x| x.iter().any(|k| (k.as_f64().unwrap() - t).abs() < 1e-12));
            let tol = |x: f64| 1e-10 * (1.0 + x.abs());
            assert!((got.value - want[0]).abs() < tol(want[0]), "{kind} (n = {n}) at {t}: value {} vs OpenSim {}", got.value, want[0]);
            if !at_knot || kind != "PiecewiseLinearFunction" {
                assert!((got.d1 - want[1]).abs() < tol(want[1]), "{kind} (n = {n}) at {t}: d1 {} vs OpenSim {}", got.d1, want[1]);
            }
            if kind != "PiecewiseLinearFunction" && !at_knot {
                assert!((got.d2 - want[2]).abs() < tol(want[2]), "{kind} (n = {n}) at {t}: d2 {} vs OpenSim {}", got.d2, want[2]);
            }
            checked += 1;
        }
    }
    assert!(checked > 100, "only {checked} points checked");
}

/// The largest relative disagreement with OpenSim's generalized forces (after the exact checks of transforms and
/// velocities, and of the forces to `tolerance` when given).
fn check_model(models: &Path, golden: &Path, stem: &str, simbody_hdot: bool, tolerance: Option<f64>) -> f64 {
    let doc = read_json(&golden.join(format!("{stem}.json")));
    let osim = read_osim_with(&models.join(format!("{stem}.osim")), &OsimOptions { simbody_hdot }).unwrap();
    let mut worst: f64 = 0.0;
    let model = &osim.model;
    let g_world = world_from_ground() * Vector3::from_vec(floats(&doc["gravity"]));
    assert!((g_world - osim.gravity).norm() < 1e-12, "{stem}: gravity {:?} vs {g_world:?}", osim.gravity);
    let ground_from_world = world_from_ground().inverse();
    let names = model.q_names();
    for (s, sample) in doc["samples"].as_array().unwrap().iter().enumerate() {
        let get = |key: &str| -> Vec<f64> {
            names.iter().map(|n| sample[key][n].as_f64().unwrap_or_else(|| panic!("{stem}: {key} lacks {n}"))).collect()
        };
        let (q, v, a) = (get("q"), get("u"), get("udot"));
        let mut ws = Workspace::new(model);
        forward_kinematics(model, &mut ws, &q).unwrap();
        for (b, body) in model.bodies().iter().enumerate() {
            let want = &sample["bodies"][&body.name];
            let p = Vector3::from_vec(floats(&want["p"]));
            let r = Matrix3::from_row_slice(&floats(&want["R"]));
            let pose = ws.body_poses[b];
            let got_p = ground_from_world * pose.translation.vector;
            let got_r = (ground_from_world * pose.rotation).to_rotation_matrix().into_inner();
            assert!((got_p - p).amax() < 1e-9, "{stem} sample {s}: body {} at {got_p:?}, OpenSim {p:?}", body.name);
            assert!((got_r - r).amax() < 1e-9, "{stem} sample {s}: body {} rotation {got_r:?}, OpenSim {r:?}", body.name);
        }
        let mut dws = dynid::dynamics::DynamicsWorkspace::new(model);
        dynid::dynamics::body_motion(model, &mut dws, &q, &v, &a).unwrap();
        for (b, body) in model.bodies().iter().enumerate() {
            let want = &sample["bodies"][&body.name];
            let w = Vector3::from_vec(floats(&want["omega"]));
            let vel = Vector3::from_vec(floats(&want["v"]));
            let got_w = ground_from_world * dws.omega[b];
            let got_v = ground_from_world * dws.velocity[b];
            assert!((got_w - w).amax() < 1e-9 * (1.0 + w.amax()), "{stem} sample {s}: body {} ω {got_w:?}, OpenSim {w:?}", body.name);
            assert!((got_v - vel).amax() < 1e-9 * (1.0 + vel.amax()), "{stem} sample {s}: body {} v {got_v:?}, OpenSim {vel:?}", body.name);
        }
        // Every coordinate's generalized force (OpenSim splits a coupled coordinate's share off).
        let tau = generalized_forces(model, &q, &v, &a, &osim.gravity).unwrap();
        let gf = &sample["generalized_forces"];
        let scale = gf.as_object().unwrap().values().map(|x| x.as_f64().unwrap().abs()).fold(1.0, f64::max);
        for (k, name) in names.iter().enumerate() {
            let mut want = gf[name].as_f64().unwrap();
            for (dep, c) in sample["coupling"].as_object().unwrap() {
                if c["independent"].as_str() == Some(name) {
                    want += c["slope"].as_f64().unwrap() * gf[dep].as_f64().unwrap();
                }
            }
            worst = worst.max((tau[k] - want).abs() / scale);
            assert!(
                tolerance.is_none_or(|t| (tau[k] - want).abs() < t * scale),
                "{stem} sample {s}: generalized force of {name} {} vs OpenSim {want} (scale {scale})",
                tau[k]
            );
        }
        // Root residuals from the Newton–Euler recursion's total wrench.
        if model.floating_base_dofs().is_some() {
            let w = external_wrench(model, &q, &v, &a, &osim.gravity).unwrap();
            let root = root_generalized_forces(model, &q, &w).unwrap();
            let dofs = model.floating_base_dofs().unwrap();
            let v_names = model.v_names();
            let rr = &sample["root_residuals"];
            let scale = rr.as_object().unwrap().values().map(|x| x.as_f64().unwrap().abs()).fold(1.0, f64::max);
            for (k, got) in root.iter().enumerate() {
                let name = &v_names[dofs.start + k];
                let want = rr[name].as_f64().unwrap();
                worst = worst.max((got - want).abs() / scale);
                assert!(
                    tolerance.is_none_or(|t| (got - want).abs() < t * scale),
                    "{stem} sample {s}: root residual {name} {got} vs OpenSim {want}"
                );
            }
        }
    }
    worst
}

/// Every shared model against one oracle directory: with Simbody's motion-subspace rate, every generalized force
/// and root residual within 1e-6 (relative to the sample's largest); with the exact rate (dynid's default), the
/// same on the models where the two coincide, and on Rajagopal's walker knee a gap of Simbody's making (its
/// accelerations there are not the derivative of its velocities, which agree with dynid's to 1e-15 and whose
/// derivative `body_motion_matches_finite_differences_on_shared_models` checks).
fn check_all(models: &Path, golden: &Path) {
    for stem in MODELS {
        check_model(models, golden, stem, true, Some(1e-6));
        let exact = check_model(models, golden, stem, false, None);
        if stem == "Rajagopal2016" {
            assert!(exact > 1e-6 && exact < 1e-3, "{stem}: exact-rate gap {exact:e}");
        } else {
            assert!(exact < 1e-6, "{stem}: exact-rate gap {exact:e}");
        }
    }
}

const MODELS: [&str; 4] = ["gait2392_thelen2003muscle", "subject01", "Rajagopal2016", "arm26"];

#[test]
fn functions_match_opensim() {
    check_functions(&golden_dir());
}

#[test]
fn shared_models_match_opensim_golden() {
    let Some(models) = shared_models() else { return };
    check_all(&models, &golden_dir());
}

/// Runs OpenSim itself (CI: `DYNID_OPENSIM_PYTHON` is its venv's Python) on new random states.
#[test]
fn shared_models_match_opensim_live() {
    let Ok(python) = std::env::var("DYNID_OPENSIM_PYTHON") else {
        eprintln!("SKIP: DYNID_OPENSIM_PYTHON is not set (a Python with opensim==4.6)");
        return;
    };
    let Some(models) = shared_models() else { return };
    let out = std::env::temp_dir().join(format!("dynid-opensim-oracle-{}", std::process::id()));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/opensim_oracle.py");
    let mut cmd = std::process::Command::new(&python);
    cmd.arg(&script).arg(&out).arg("--seed").arg("9001");
    for stem in MODELS {
        cmd.arg(models.join(format!("{stem}.osim")));
    }
    let status = cmd.status().unwrap();
    assert!(status.success(), "{python} {}: {status}", script.display());
    check_functions(&out);
    check_all(&models, &out);
    let _ = std::fs::remove_dir_all(&out);
}

/// Velocities and accelerations of every body (`body_motion`, with function joints, couplers and the walker knee's
/// coupled rotations) against central differences of forward kinematics along q(t) = q + v t + a t²/2.
#[test]
fn body_motion_matches_finite_differences_on_shared_models() {
    use dynid::dynamics::{DynamicsWorkspace, body_motion};
    use nalgebra::UnitQuaternion;
    let Some(models) = shared_models() else { return };
    for stem in MODELS {
        let osim = read_osim(&models.join(format!("{stem}.osim"))).unwrap();
        let m = &osim.model;
        let traj = dynid::dynamics::base::random_trajectory(m, 3, 11);
        for i in 0..traj.len() {
            let (q, v, a) = traj.sample(i);
            let at = |t: f64| -> (Vec<f64>, Vec<f64>) {
                let qt: Vec<f64> = (0..q.len()).map(|k| q[k] + v[k] * t + 0.5 * a[k] * t * t).collect();
                let vt: Vec<f64> = (0..v.len()).map(|k| v[k] + a[k] * t).collect();
                (qt, vt)
            };
            let mut ws = DynamicsWorkspace::new(m);
            body_motion(m, &mut ws, q, v, a).unwrap();
            let h = 1e-5;
            let mut plus = DynamicsWorkspace::new(m);
            let mut minus = DynamicsWorkspace::new(m);
            let (qp, vp) = at(h);
            let (qm, vm) = at(-h);
            body_motion(m, &mut plus, &qp, &vp, a).unwrap();
            body_motion(m, &mut minus, &qm, &vm, a).unwrap();
            for (b, body) in m.bodies().iter().enumerate() {
                let (pp, p0, pm) = (
                    plus.kinematics.body_poses[b].translation.vector,
                    ws.kinematics.body_poses[b].translation.vector,
                    minus.kinematics.body_poses[b].translation.vector,
                );
                let vel = (pp - pm) / (2.0 * h);
                let acc = (pp - 2.0 * p0 + pm) / (h * h);
                let dr: UnitQuaternion<f64> =
                    plus.kinematics.body_poses[b].rotation * minus.kinematics.body_poses[b].rotation.inverse();
                let omega = dr.scaled_axis() / (2.0 * h);
                let domega = (plus.omega[b] - minus.omega[b]) / (2.0 * h);
                let what = format!("{stem} sample {i} body {}", body.name);
                assert!((vel - ws.velocity[b]).amax() < 1e-6 * (1.0 + vel.amax()), "{what}: v {vel:?} vs {:?}", ws.velocity[b]);
                assert!((omega - ws.omega[b]).amax() < 1e-6 * (1.0 + omega.amax()), "{what}: ω {omega:?} vs {:?}", ws.omega[b]);
                assert!((acc - ws.acceleration[b]).amax() < 1e-3 * (1.0 + acc.amax()), "{what}: a {acc:?} vs {:?}", ws.acceleration[b]);
                assert!((domega - ws.domega[b]).amax() < 1e-5 * (1.0 + domega.amax()), "{what}: ω̇ {domega:?} vs {:?}", ws.domega[b]);
            }
        }
    }
}
