//! The `.osim` reader and function-based joints against OpenSim 4.6 (golden vectors written by
//! `tests/golden/opensim_oracle.py` from the models in `../shared/data/opensim/`): function values and
//! derivatives, body transforms in ground, every coordinate's generalized force and the root residuals.
//! With `DYNID_OPENSIM_PYTHON` set to a Python with `opensim==4.6` (CI's venv), the oracle is also run afresh.

use dynid::dynamics::external_wrench;
use dynid::dynamics::residuals::{generalized_forces, root_generalized_forces};
use dynid::io::opensim::UpAxis;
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
            "SimmSpline" => {
                ScalarFunction::SimmSpline(Spline::new(floats(&case["x"]), floats(&case["y"]), "t").unwrap())
            }
            "PiecewiseLinearFunction" => {
                ScalarFunction::piecewise_linear(floats(&case["x"]), floats(&case["y"]), "t").unwrap()
            }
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
            let at_knot =
                case["x"].as_array().is_some_and(|x| x.iter().any(|k| (k.as_f64().unwrap() - t).abs() < 1e-12));
            let tol = |x: f64| 1e-10 * (1.0 + x.abs());
            assert!(
                (got.value - want[0]).abs() < tol(want[0]),
                "{kind} (n = {n}) at {t}: value {} vs OpenSim {}",
                got.value,
                want[0]
            );
            if !at_knot || kind != "PiecewiseLinearFunction" {
                assert!(
                    (got.d1 - want[1]).abs() < tol(want[1]),
                    "{kind} (n = {n}) at {t}: d1 {} vs OpenSim {}",
                    got.d1,
                    want[1]
                );
            }
            if kind != "PiecewiseLinearFunction" && !at_knot {
                assert!(
                    (got.d2 - want[2]).abs() < tol(want[2]),
                    "{kind} (n = {n}) at {t}: d2 {} vs OpenSim {}",
                    got.d2,
                    want[2]
                );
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
            assert!(
                (got_r - r).amax() < 1e-9,
                "{stem} sample {s}: body {} rotation {got_r:?}, OpenSim {r:?}",
                body.name
            );
        }
        let mut dws = dynid::dynamics::DynamicsWorkspace::new(model);
        dynid::dynamics::body_motion(model, &mut dws, &q, &v, &a).unwrap();
        for (b, body) in model.bodies().iter().enumerate() {
            let want = &sample["bodies"][&body.name];
            let w = Vector3::from_vec(floats(&want["omega"]));
            let vel = Vector3::from_vec(floats(&want["v"]));
            let got_w = ground_from_world * dws.omega[b];
            let got_v = ground_from_world * dws.velocity[b];
            assert!(
                (got_w - w).amax() < 1e-9 * (1.0 + w.amax()),
                "{stem} sample {s}: body {} ω {got_w:?}, OpenSim {w:?}",
                body.name
            );
            assert!(
                (got_v - vel).amax() < 1e-9 * (1.0 + vel.amax()),
                "{stem} sample {s}: body {} v {got_v:?}, OpenSim {vel:?}",
                body.name
            );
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
                assert!(
                    (vel - ws.velocity[b]).amax() < 1e-6 * (1.0 + vel.amax()),
                    "{what}: v {vel:?} vs {:?}",
                    ws.velocity[b]
                );
                assert!(
                    (omega - ws.omega[b]).amax() < 1e-6 * (1.0 + omega.amax()),
                    "{what}: ω {omega:?} vs {:?}",
                    ws.omega[b]
                );
                assert!(
                    (acc - ws.acceleration[b]).amax() < 1e-3 * (1.0 + acc.amax()),
                    "{what}: a {acc:?} vs {:?}",
                    ws.acceleration[b]
                );
                assert!(
                    (domega - ws.domega[b]).amax() < 1e-5 * (1.0 + domega.amax()),
                    "{what}: ω̇ {domega:?} vs {:?}",
                    ws.domega[b]
                );
            }
        }
    }
}

/// A small OpenSim 4 model: a pelvis on a six-coordinate `ground_pelvis`, a thigh on a CustomJoint whose
/// translation is a spline of the hip angle, a shank on a PinJoint and a patella coupled to the hip.
fn small_model(extra_joint: &str, constraints: &str, version: &str) -> String {
    let body = |name: &str, mass: f64| {
        format!(
            "<Body name=\"{name}\"><mass>{mass}</mass><mass_center>0 -0.1 0</mass_center>\
             <inertia>0.1 0.05 0.1 0 0 0</inertia></Body>"
        )
    };
    let axis = |name: &str, coord: &str, axis: &str, f: &str| {
        format!(
            "<TransformAxis name=\"{name}\"><coordinates>{coord}</coordinates><axis>{axis}</axis>{f}</TransformAxis>"
        )
    };
    let lin = "<LinearFunction name=\"function\"><coefficients> 1 0</coefficients></LinearFunction>";
    let zero = "<Constant name=\"function\"><value>0</value></Constant>";
    let coordinate = |n: &str| {
        format!("<Coordinate name=\"{n}\"><default_value>0</default_value><locked>false</locked></Coordinate>")
    };
    format!(
        r#"<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="{version}">
<Model name="small">
<ground name="ground"/>
<gravity>0 -9.80665 0</gravity>
<BodySet name="bodyset"><objects>{}{}{}{}</objects></BodySet>
<JointSet name="jointset"><objects>
<CustomJoint name="ground_pelvis"><socket_parent_frame>/ground</socket_parent_frame><socket_child_frame>/bodyset/pelvis</socket_child_frame>
<coordinates>{}{}{}{}{}{}</coordinates>
<SpatialTransform>{}{}{}{}{}{}</SpatialTransform></CustomJoint>
<CustomJoint name="hip"><socket_parent_frame>pelvis_offset</socket_parent_frame><socket_child_frame>/bodyset/thigh</socket_child_frame>
<coordinates>{}</coordinates>
<frames><PhysicalOffsetFrame name="pelvis_offset"><socket_parent>/bodyset/pelvis</socket_parent><translation>0.05 -0.08 0.1</translation><orientation>0.1 0.2 -0.3</orientation></PhysicalOffsetFrame></frames>
<SpatialTransform>{}{}{}{}{}{}</SpatialTransform></CustomJoint>
<PinJoint name="knee"><socket_parent_frame>/bodyset/thigh</socket_parent_frame><socket_child_frame>/bodyset/shank</socket_child_frame><coordinates>{}</coordinates></PinJoint>
<CustomJoint name="patellar"><socket_parent_frame>/bodyset/thigh</socket_parent_frame><socket_child_frame>/bodyset/patella</socket_child_frame>
<coordinates>{}</coordinates><SpatialTransform>{}{}{}{}{}{}</SpatialTransform></CustomJoint>
{extra_joint}
</objects></JointSet>
<ConstraintSet name="constraintset"><objects>
<CoordinateCouplerConstraint name="patella_con"><isEnforced>true</isEnforced><coupled_coordinates_function><LinearFunction><coefficients> 0.5 0.1</coefficients></LinearFunction></coupled_coordinates_function>
<independent_coordinate_names>hip_flexion</independent_coordinate_names><dependent_coordinate_name>beta</dependent_coordinate_name><scale_factor>1</scale_factor></CoordinateCouplerConstraint>
{constraints}
</objects></ConstraintSet>
<ForceSet name="forceset"><objects><Thelen2003Muscle name="m1"/></objects></ForceSet>
</Model>
</OpenSimDocument>
"#,
        body("pelvis", 10.0),
        body("thigh", 7.0),
        body("shank", 3.0),
        body("patella", 0.1),
        coordinate("pelvis_tilt"),
        coordinate("pelvis_list"),
        coordinate("pelvis_rotation"),
        coordinate("pelvis_tx"),
        coordinate("pelvis_ty"),
        coordinate("pelvis_tz"),
        axis("rotation1", "pelvis_tilt", "0 0 1", lin),
        axis("rotation2", "pelvis_list", "1 0 0", lin),
        axis("rotation3", "pelvis_rotation", "0 1 0", lin),
        axis("translation1", "pelvis_tx", "1 0 0", lin),
        axis("translation2", "pelvis_ty", "0 1 0", lin),
        axis("translation3", "pelvis_tz", "0 0 1", lin),
        coordinate("hip_flexion"),
        axis("rotation1", "hip_flexion", "0 0 1", lin),
        axis("rotation2", "", "1 0 0", zero),
        axis("rotation3", "", "0 1 0", zero),
        axis(
            "translation1",
            "hip_flexion",
            "1 0 0",
            "<SimmSpline name=\"function\"><x> -2 -1 0 1 2</x><y> 0.01 0.004 0 0.003 0.012</y></SimmSpline>"
        ),
        axis("translation2", "", "0 1 0", zero),
        axis("translation3", "", "0 0 1", zero),
        coordinate("knee_angle"),
        coordinate("beta"),
        axis("rotation1", "beta", "0 0 1", lin),
        axis("rotation2", "", "1 0 0", zero),
        axis("rotation3", "", "0 1 0", zero),
        axis(
            "translation1",
            "beta",
            "0 1 0",
            "<PolynomialFunction name=\"function\"><coefficients> 0.01 -0.02 0.05</coefficients></PolynomialFunction>"
        ),
        axis("translation2", "", "0 1 0", zero),
        axis("translation3", "", "0 0 1", zero),
    )
}

/// The small model reads as a floating base with the coupled patella out of `q`, its finite differences hold,
/// the ignored parts are listed, and the regressor reproduces the Newton–Euler wrench.
#[test]
fn small_model_reads_and_moves_consistently() {
    use dynid::dynamics::{DynamicsWorkspace, ParameterLayout, body_motion, stack_base_regressor};
    use dynid::model::osim::parse_osim;
    let osim = parse_osim(small_model("", "", "40600"), "small.osim").unwrap();
    let m = &osim.model;
    assert_eq!(
        m.q_names(),
        [
            "pelvis_tilt",
            "pelvis_list",
            "pelvis_rotation",
            "pelvis_tx",
            "pelvis_ty",
            "pelvis_tz",
            "hip_flexion",
            "knee_angle"
        ]
    );
    assert_eq!(m.floating_base_dofs(), Some(0..6));
    assert_eq!(
        osim.held,
        [(
            "beta".to_string(),
            "coupled to hip_flexion by <CoordinateCouplerConstraint name=\"patella_con\">".to_string()
        )]
    );
    assert_eq!(osim.ignored, ["1 forces (muscles and others)"]);
    let traj = dynid::dynamics::base::random_trajectory(m, 5, 3);
    let layout = ParameterLayout::new(m).unwrap();
    let phi = layout.model_parameters(m);
    let y = stack_base_regressor(m, &layout, &traj, &osim.gravity, 1).unwrap();
    for i in 0..traj.len() {
        let (q, v, a) = traj.sample(i);
        let w = external_wrench(m, q, v, a, &osim.gravity).unwrap();
        let yw = y.rows(6 * i, 6) * nalgebra::DVector::from_column_slice(&phi);
        for k in 0..6 {
            assert!((yw[k] - w[k]).abs() < 1e-9 * (1.0 + w[k].abs()), "sample {i}: YB1·Φ {yw} vs RNEA {w:?}");
        }
        // The Jacobian-transpose generalized forces agree with the recursion's root wrench.
        let tau = generalized_forces(m, q, v, a, &osim.gravity).unwrap();
        let root = root_generalized_forces(m, q, &w).unwrap();
        for k in 0..6 {
            assert!((tau[k] - root[k]).abs() < 1e-9 * (1.0 + root[k].abs()), "sample {i}: τ {tau:?} vs root {root:?}");
        }
        let mut ws = DynamicsWorkspace::new(m);
        body_motion(m, &mut ws, q, v, a).unwrap();
    }
}

/// Each unsupported or malformed element is refused with the file, its line and the element named.
#[test]
fn bad_models_are_refused_naming_the_element() {
    use dynid::model::osim::parse_osim;
    let refuse = |text: String| parse_osim(text, "bad.osim").unwrap_err().to_string();
    let m = refuse(small_model("", "", "30000"));
    assert!(
        m.starts_with("bad.osim:2: <OpenSimDocument>") && m.contains("OpenSim 4") && m.contains("save it again"),
        "{m}"
    );
    let m = refuse(small_model("<EllipsoidJoint name=\"e\"/>", "", "40000"));
    assert!(m.contains("<EllipsoidJoint name=\"e\">") && m.contains("unsupported joint type"), "{m}");
    let m = refuse(
        small_model("", "", "40000")
            .replace("<SimmSpline name=\"function\">", "<GCVSpline name=\"function\">")
            .replace("</SimmSpline>", "</GCVSpline>"),
    );
    assert!(m.contains("<GCVSpline name=\"function\">") && m.contains("unsupported function"), "{m}");
    let cycle = "<CoordinateCouplerConstraint name=\"back\"><isEnforced>true</isEnforced><coupled_coordinates_function><LinearFunction><coefficients> 1 0</coefficients></LinearFunction></coupled_coordinates_function>\
                 <independent_coordinate_names>beta</independent_coordinate_names><dependent_coordinate_name>hip_flexion</dependent_coordinate_name></CoordinateCouplerConstraint>";
    let m = refuse(small_model("", cycle, "40000"));
    assert!(m.contains("cycle") && m.contains("CoordinateCouplerConstraint"), "{m}");
    let m =
        refuse(small_model("", "<WeldConstraint name=\"w\"><isEnforced>true</isEnforced></WeldConstraint>", "40000"));
    assert!(m.contains("<WeldConstraint name=\"w\">") && m.contains("not supported"), "{m}");
    let m = refuse(small_model("", "", "40000").replace(
        "<SimmSpline name=\"function\"><x> -2 -1 0 1 2</x>",
        "<SimmSpline name=\"function\"><x> -2 -1 0 0 2</x>",
    ));
    assert!(m.contains("SimmSpline") && m.contains("increase strictly"), "{m}");
    let m = refuse(
        small_model("", "", "40000")
            .replace("<socket_child_frame>/bodyset/shank", "<socket_child_frame>/bodyset/nothing"),
    );
    assert!(m.contains("nothing") && m.contains("neither ground, a body"), "{m}");
    let m = refuse(small_model("", "", "40000").replace("<mass>3</mass>", "<mass>heavy</mass>"));
    assert!(m.contains("<mass>") && m.contains("not a number"), "{m}");
    let m = refuse("<OpenSimDocument Version=\"40000\"><Model".into());
    assert!(m.contains("XML"), "{m}");
}

/// A coordinates `.mot` by name: degrees converted for angles only, the coupled coordinate's column not needed
/// (and not read when present), a column the model lacks refused.
#[test]
fn coordinates_mot_by_name() {
    use dynid::io::opensim::{coordinates_to_trajectory, parse_storage};
    use dynid::model::osim::parse_osim;
    let osim = parse_osim(small_model("", "", "40000"), "small.osim").unwrap();
    let m = &osim.model;
    let header = "Coordinates\nversion=1\ninDegrees=yes\nendheader\n";
    let labels = "time\tpelvis_tilt\tpelvis_list\tpelvis_rotation\tpelvis_tx\tpelvis_ty\tpelvis_tz\thip_flexion\tknee_angle\tbeta\n";
    let mut text = format!("{header}{labels}");
    for i in 0..20 {
        let k = i as f64;
        text.push_str(&format!(
            "{}\t{}\t0\t0\t{}\t0.9\t0\t{}\t-20\t999\n",
            0.01 * k,
            10.0 + k,
            0.5 + 0.01 * k,
            30.0 + k
        ));
    }
    let t = coordinates_to_trajectory(
        &parse_storage(&text, "ik.mot").unwrap(),
        "ik.mot",
        m,
        None,
        UpAxis::Y,
        &Default::default(),
    )
    .unwrap();
    let (q, _, _) = t.trajectory.sample(0);
    assert!(
        (q[0] - 10f64.to_radians()).abs() < 1e-12
            && (q[3] - 0.5).abs() < 1e-12
            && (q[6] - 30f64.to_radians()).abs() < 1e-12
    );
    let extra = text.replace("\tbeta\n", "\tfoo\n");
    let m2 = coordinates_to_trajectory(
        &parse_storage(&extra, "ik.mot").unwrap(),
        "ik.mot",
        m,
        None,
        UpAxis::Y,
        &Default::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(m2.contains("ik.mot") && m2.contains("foo") && m2.contains("no coordinate"), "{m2}");
    let missing: String = text
        .lines()
        .map(|l| {
            let mut cells: Vec<&str> = l.split('\t').collect();
            if cells.len() == 10 {
                cells.remove(8);
            }
            cells.join("\t") + "\n"
        })
        .collect();
    let m3 = coordinates_to_trajectory(
        &parse_storage(&missing, "ik.mot").unwrap(),
        "ik.mot",
        m,
        None,
        UpAxis::Y,
        &Default::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(m3.contains("ik.mot") && m3.contains("knee_angle") && m3.contains("no such column"), "{m3}");
}

/// Weighing from a quiet-standing trial: a closed form, and a recording that is not quiet refused.
#[test]
fn static_trial_weighs_the_subject() {
    use dynid::dynamics::residuals::weigh_static;
    use dynid::io::csv::WrenchSeries;
    let g = Vector3::new(0.0, 0.0, -9.80665);
    let time: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
    // 700 N ± a 1 Hz sway of 5 N: the mean is exact over whole periods.
    let values: Vec<[f64; 6]> =
        time.iter().map(|t| [1.0, -2.0, 700.0 + 5.0 * (2.0 * std::f64::consts::PI * t).sin(), 0.0, 0.0, 0.0]).collect();
    let (m, sd) = weigh_static(&WrenchSeries { time: time.clone(), values: values.clone() }, &g).unwrap();
    assert!((m - 700.0 / 9.80665).abs() < 1e-9, "{m}");
    // σ: 0.2 % of the mass with the sway's standard error (9.99 s: 19 independent half-seconds; the sample
    // standard deviation of the sine, n − 1 in the denominator).
    let se = 5.0 / 2f64.sqrt() * (1000.0f64 / 999.0).sqrt() / 9.80665 / 19f64.sqrt();
    assert!((sd - (se * se + (0.002 * m).powi(2)).sqrt()).abs() < 1e-3 * sd, "{sd}");
    let walking: Vec<[f64; 6]> = values
        .iter()
        .enumerate()
        .map(|(i, v)| [v[0], v[1], if i % 100 < 50 { 1200.0 } else { 200.0 }, 0.0, 0.0, 0.0])
        .collect();
    let e = weigh_static(&WrenchSeries { time, values: walking }, &g).unwrap_err().to_string();
    assert!(e.contains("not quiet standing"), "{e}");
}

/// A prior inertia that breaks the triangle inequality is repaired to the nearest one that does not (closed
/// form), and `prior_for` repairs an OpenSim prior's body with a warning while leaving consistent ones exactly.
#[test]
fn inconsistent_prior_inertias_are_repaired() {
    use dynid::method::session::{prior_for, repair_inertia};
    let bad = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0));
    let fixed = repair_inertia(&bad);
    // t = ((1 + δ)·3 − 1 − 1)/(3 + δ): the Frobenius-nearest point of I1 + I2 ≥ (1 + δ) I3, δ = 1e-4.
    let t: f64 = (3.0003 - 2.0) / 3.0001;
    let want = Matrix3::from_diagonal(&Vector3::new(1.0 + t, 1.0 + t, 3.0 - t));
    assert!((want[(0, 0)] + want[(1, 1)] - 1.0001 * want[(2, 2)]).abs() < 1e-12);
    assert!((fixed - want).amax() < 1e-12, "{fixed}");
    assert!(dynid::model::inertia_problem(&fixed).is_none());
    // Rotated, the same repair in the rotated axes.
    let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
    assert!((repair_inertia(&(r * bad * r.transpose())) - r * want * r.transpose()).amax() < 1e-12);
    let good = Matrix3::new(2.0, 0.1, 0.0, 0.1, 1.5, 0.05, 0.0, 0.05, 1.8);
    assert!((repair_inertia(&good) - good).amax() < 1e-12);

    let text = small_model("", "", "40000").replacen(
        "<inertia>0.1 0.05 0.1 0 0 0</inertia>",
        "<inertia>0.01 0.01 0.2 0 0 0</inertia>",
        1,
    );
    let dir = std::env::temp_dir().join(format!("dynid-repair-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad_prior.osim");
    std::fs::write(&path, text).unwrap();
    let model = read_osim(&path).unwrap().model;
    let spec = path.to_str().unwrap();
    let (phi, source) = prior_for(&model, spec, None).unwrap();
    let phi = phi.unwrap();
    assert!(source.contains("OpenSim model's own inertials"), "{source}");
    let layout = dynid::dynamics::ParameterLayout::new(&model).unwrap();
    let raw = layout.model_parameters(&model);
    // The pelvis (the first body) repaired; every other body exactly as in the file.
    assert!(phi[..10].iter().zip(&raw[..10]).any(|(a, b)| (a - b).abs() > 1e-6));
    assert_eq!(&phi[10..], &raw[10..]);
    let p = dynid::dynamics::StandardParams(phi[..10].try_into().unwrap());
    assert!(p.is_physically_consistent());
    let _ = std::fs::remove_dir_all(&dir);
}
