//! Kinematic models: closed forms (eq. 2.2, eq. 2.10 written out by hand), finite differences, Pinocchio golden
//! values, the Penrose conditions, URDF round trips and bad-input errors.

mod common;

use approx::assert_relative_eq;
use common::rng::Rng;
use dynid::Error;
use dynid::model::{
    self, ArmLengths, Damping, JointKind, Model, Planar3rLengths, ReferenceFrame, UrdfOptions, Workspace,
    damped_pseudo_inverse, forward_kinematics, frame_jacobian, frame_pose, integrate, point_jacobian, pseudo_inverse,
    pseudo_inverse_full_row_rank,
};
use nalgebra::{DMatrix, Isometry3, Matrix3, Matrix4, UnitQuaternion, Vector3};
use std::path::PathBuf;

fn data_path(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn tree36(floating: bool) -> Model {
    let options = UrdfOptions { floating_base: floating, ..UrdfOptions::default() };
    model::from_urdf_file(&data_path("tests/data/tree36.urdf"), &options).expect("tree36.urdf loads")
}

/// A random configuration: joints within their limits (or ±1.5 rad), a random base pose.
fn random_q(m: &Model, rng: &mut Rng) -> Vec<f64> {
    let mut q = m.neutral_configuration();
    for j in m.joints() {
        let i = j.q_index;
        match &j.kind {
            JointKind::Function(f) => {
                for k in 0..f.coordinates.len() {
                    q[i + k] = rng.range(-1.0, 1.0);
                }
            }
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => {
                q[i] = match j.limits {
                    Some(l) => rng.range(l.lower.max(-1.5), l.upper.min(1.5)),
                    None => rng.range(-3.0, 3.0),
                }
            }
            JointKind::FreeFlyer => {
                for k in 0..3 {
                    q[i + k] = rng.range(-1.0, 1.0);
                }
                let quat =
                    nalgebra::Quaternion::new(rng.normal(), rng.normal(), rng.normal(), rng.normal()).normalize();
                q[i + 3] = quat.w;
                q[i + 4] = quat.i;
                q[i + 5] = quat.j;
                q[i + 6] = quat.k;
            }
            JointKind::Fixed => {}
        }
    }
    q
}

fn all_models() -> Vec<Model> {
    vec![
        model::builtin("planar3r").unwrap(),
        model::builtin("arm3").unwrap(),
        model::builtin("arm6").unwrap(),
        tree36(false),
        tree36(true),
    ]
}

// ---------------------------------------------------------------------------------------------------------------
// Closed forms

#[test]
fn planar3r_matches_eq_2_2_and_its_derivatives() {
    let l = Planar3rLengths { l1: 0.7, l2: 0.45, l3: 0.2 };
    let m = model::planar3r(l).unwrap();
    let end = m.frame_id("end").unwrap();
    let mut ws = Workspace::new(&m);
    let mut j = DMatrix::zeros(6, 3);
    let mut rng = Rng::new(1);
    for _ in 0..50 {
        let q: Vec<f64> = (0..3).map(|_| rng.range(-3.0, 3.0)).collect();
        forward_kinematics(&m, &mut ws, &q).unwrap();
        let p = frame_pose(&m, &ws, end).unwrap().translation.vector;
        let (q1, q12, q123) = (q[0], q[0] + q[1], q[0] + q[1] + q[2]);
        let x = l.l1 * q1.cos() + l.l2 * q12.cos() + l.l3 * q123.cos();
        let y = l.l1 * q1.sin() + l.l2 * q12.sin() + l.l3 * q123.sin();
        assert_relative_eq!(p.x, x, epsilon = 1e-14);
        assert_relative_eq!(p.y, y, epsilon = 1e-14);
        assert_relative_eq!(p.z, 0.0, epsilon = 1e-14);
        // eq. 2.5 by hand: ∂x/∂q and ∂y/∂q.
        let dx = [
            -l.l1 * q1.sin() - l.l2 * q12.sin() - l.l3 * q123.sin(),
            -l.l2 * q12.sin() - l.l3 * q123.sin(),
            -l.l3 * q123.sin(),
        ];
        let dy = [
            l.l1 * q1.cos() + l.l2 * q12.cos() + l.l3 * q123.cos(),
            l.l2 * q12.cos() + l.l3 * q123.cos(),
            l.l3 * q123.cos(),
        ];
        frame_jacobian(&m, &ws, end, ReferenceFrame::World, &mut j).unwrap();
        for k in 0..3 {
            assert_relative_eq!(j[(0, k)], dx[k], epsilon = 1e-13);
            assert_relative_eq!(j[(1, k)], dy[k], epsilon = 1e-13);
            assert_relative_eq!(j[(5, k)], 1.0, epsilon = 1e-15);
        }
    }
}

/// Eq. 2.10 written out entry by entry.
fn mdh_matrix(alpha: f64, d: f64, theta: f64, r: f64) -> Matrix4<f64> {
    let (ca, sa, ct, st) = (alpha.cos(), alpha.sin(), theta.cos(), theta.sin());
    Matrix4::new(
        ct,
        -st,
        0.0,
        d, //
        ca * st,
        ca * ct,
        -sa,
        -r * sa, //
        sa * st,
        sa * ct,
        ca,
        r * ca, //
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

fn assert_pose_eq(pose: &Isometry3<f64>, t: &Matrix4<f64>, tol: f64, what: &str) {
    let h = pose.to_homogeneous();
    let diff = (h - t).abs().max();
    assert!(diff < tol, "{what}: pose differs from the hand-written transform by {diff:e}\n{h}\n{t}");
}

#[test]
fn mdh_arms_match_hand_written_transforms() {
    use std::f64::consts::FRAC_PI_2 as H;
    let l = ArmLengths { lh: 0.31, lb: 0.25, lp: 0.09 };
    let mut rng = Rng::new(2);
    // Table 1.
    let arm3 = model::arm3(l).unwrap();
    let mut ws = Workspace::new(&arm3);
    for _ in 0..20 {
        let q: Vec<f64> = (0..3).map(|_| rng.range(-3.0, 3.0)).collect();
        forward_kinematics(&arm3, &mut ws, &q).unwrap();
        let t1 = mdh_matrix(0.0, 0.0, q[0], 0.0);
        let t2 = t1 * mdh_matrix(H, 0.0, q[1], 0.0);
        let t3 = t2 * mdh_matrix(-H, 0.0, q[2], 0.0);
        let t4 = t3 * mdh_matrix(H, l.lh, 0.0, 0.0);
        for (name, t) in [("shoulder_link_1", t1), ("shoulder_link_2", t2), ("upper_arm", t3), ("arm_end", t4)] {
            let pose = frame_pose(&arm3, &ws, arm3.frame_id(name).unwrap()).unwrap();
            assert_pose_eq(&pose, &t, 1e-14, name);
        }
    }
    // Table 2.
    let arm6 = model::arm6(l).unwrap();
    let mut ws = Workspace::new(&arm6);
    for _ in 0..20 {
        let q: Vec<f64> = (0..6).map(|_| rng.range(-3.0, 3.0)).collect();
        forward_kinematics(&arm6, &mut ws, &q).unwrap();
        let rows = [
            (0.0, 0.0, q[0]),
            (H, 0.0, q[1]),
            (-H, 0.0, q[2]),
            (H, l.lh, q[3]),
            (H, l.lb / 2.0, q[4]),
            (H, l.lb / 2.0, q[5]),
            (0.0, l.lp, 0.0),
        ];
        let names =
            ["shoulder_link_1", "shoulder_link_2", "upper_arm", "forearm_proximal", "forearm_distal", "hand", "palm"];
        let mut t = Matrix4::identity();
        for ((alpha, d, theta), name) in rows.iter().zip(names) {
            t *= mdh_matrix(*alpha, *d, *theta, 0.0);
            let pose = frame_pose(&arm6, &ws, arm6.frame_id(name).unwrap()).unwrap();
            assert_pose_eq(&pose, &t, 1e-14, name);
        }
    }
}

#[test]
fn mdh_tree_extension_with_gamma_and_b() {
    // Khalil's tree form: Rot_z(γ) Trans_z(b) Rot_x(α) Trans_x(d) Rot_z(θ) Trans_z(r), each factor by hand.
    let rz = |a: f64| {
        Matrix4::new(a.cos(), -a.sin(), 0.0, 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    };
    let tz = |l: f64| Matrix4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, l, 0.0, 0.0, 0.0, 1.0);
    let mut rows = vec![
        model::MdhRow::serial(0, "j1", "b1", model::MdhJoint::Revolute, 0.3, 0.1, 0.2, 0.05),
        model::MdhRow::serial(1, "j2", "b2", model::MdhJoint::Prismatic, -0.4, 0.2, 0.1, 0.3),
    ];
    // A second child of body 1 (a branch): antecedent row 0, with γ and b.
    let mut branch = model::MdhRow::serial(0, "j3", "b3", model::MdhJoint::Revolute, 0.7, 0.15, -0.3, 0.02);
    branch.antecedent = Some(0);
    branch.gamma = 0.9;
    branch.b = -0.12;
    rows.push(branch);
    let m = Model::from_mdh("tree", &rows).unwrap();
    assert_eq!(m.children(m.body_id("b1").unwrap()).len(), 2);
    let mut ws = Workspace::new(&m);
    let q = [0.4, 0.07, -1.1];
    forward_kinematics(&m, &mut ws, &q).unwrap();
    let t1 = mdh_matrix(0.3, 0.1, 0.2 + q[0], 0.05);
    let t2 = t1 * mdh_matrix(-0.4, 0.2, 0.1, 0.3 + q[1]);
    let t3 = t1 * rz(0.9) * tz(-0.12) * mdh_matrix(0.7, 0.15, -0.3 + q[2], 0.02);
    for (name, t) in [("b1", t1), ("b2", t2), ("b3", t3)] {
        assert_pose_eq(&frame_pose(&m, &ws, m.frame_id(name).unwrap()).unwrap(), &t, 1e-14, name);
    }
}

#[test]
fn urdf_rpy_is_fixed_axis_roll_pitch_yaw() {
    let text = r#"<robot name="r"><link name="a"/><link name="b"/>
        <joint name="j" type="fixed"><parent link="a"/><child link="b"/><origin xyz="1 2 3" rpy="0.3 -0.5 1.1"/></joint></robot>"#;
    let m = model::from_urdf_str(text, "inline", &UrdfOptions::default()).unwrap();
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &mut ws, &[]).unwrap();
    let pose = frame_pose(&m, &ws, m.frame_id("b").unwrap()).unwrap();
    let (r, p, y) = (0.3f64, -0.5f64, 1.1f64);
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, r.cos(), -r.sin(), 0.0, r.sin(), r.cos());
    let ry = Matrix3::new(p.cos(), 0.0, p.sin(), 0.0, 1.0, 0.0, -p.sin(), 0.0, p.cos());
    let rz = Matrix3::new(y.cos(), -y.sin(), 0.0, y.sin(), y.cos(), 0.0, 0.0, 0.0, 1.0);
    let expected = rz * ry * rx;
    assert!((pose.rotation.to_rotation_matrix().matrix() - expected).abs().max() < 1e-15);
    assert_eq!(pose.translation.vector, Vector3::new(1.0, 2.0, 3.0));
}

#[test]
fn urdf_inertial_origin_rotates_the_inertia_into_body_axes() {
    let text = r#"<robot name="r"><link name="a">
        <inertial><origin xyz="0.1 0.2 0.3" rpy="0 0 1.5707963267948966"/><mass value="2"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="2" iyz="0" izz="3"/></inertial>
        <visual><geometry><mesh filename="package://x/y.stl"/></geometry></visual></link></robot>"#;
    let m = model::from_urdf_str(text, "inline", &UrdfOptions::default()).unwrap();
    let i = m.bodies()[0].inertia.unwrap();
    assert_eq!(i.mass, 2.0);
    assert_eq!(i.com, Vector3::new(0.1, 0.2, 0.3));
    // A quarter turn about z swaps the x and y principal moments.
    assert_relative_eq!(i.inertia_com, Matrix3::from_diagonal(&Vector3::new(2.0, 1.0, 3.0)), epsilon = 1e-15);
    assert_relative_eq!(m.total_mass(), 2.0);
}

// ---------------------------------------------------------------------------------------------------------------
// Finite differences

/// The rotation vector of a small rotation, from its quaternion (acos-based formulas lose half the digits there).
fn log_rotation(r: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (w, v) = if r.w < 0.0 { (-r.w, -r.imag()) } else { (r.w, r.imag()) };
    let s = v.norm();
    if s == 0.0 { Vector3::zeros() } else { v * (2.0 * s.atan2(w) / s) }
}

/// Central finite differences of the frame pose along each velocity direction.
fn finite_difference_jacobian(
    m: &Model,
    q: &[f64],
    frame: usize,
    point: Option<(usize, Vector3<f64>)>,
) -> DMatrix<f64> {
    let h = 1e-6;
    let mut ws = Workspace::new(m);
    let mut out = DMatrix::zeros(6, m.nv());
    let (mut qp, mut qm) = (vec![0.0; m.nq()], vec![0.0; m.nq()]);
    let pose_at = |ws: &mut Workspace, q: &[f64]| -> Isometry3<f64> {
        forward_kinematics(m, ws, q).unwrap();
        match point {
            None => frame_pose(m, ws, frame).unwrap(),
            Some((body, p)) => {
                let bp = ws.body_poses[body];
                Isometry3::from_parts((bp * nalgebra::Point3::from(p)).coords.into(), bp.rotation)
            }
        }
    };
    for k in 0..m.nv() {
        let mut v = vec![0.0; m.nv()];
        v[k] = 1.0;
        integrate(m, q, &v, h, &mut qp).unwrap();
        integrate(m, q, &v, -h, &mut qm).unwrap();
        let pp = pose_at(&mut ws, &qp);
        let pm = pose_at(&mut ws, &qm);
        let lin = (pp.translation.vector - pm.translation.vector) / (2.0 * h);
        let ang = log_rotation(&(pp.rotation * pm.rotation.inverse())) / (2.0 * h);
        out.fixed_view_mut::<3, 1>(0, k).copy_from(&lin);
        out.fixed_view_mut::<3, 1>(3, k).copy_from(&ang);
    }
    out
}

#[test]
fn jacobians_match_finite_differences_on_every_model() {
    let mut rng = Rng::new(3);
    for m in all_models() {
        let mut ws = Workspace::new(&m);
        let mut jw = DMatrix::zeros(6, m.nv());
        let mut jl = DMatrix::zeros(6, m.nv());
        for _ in 0..4 {
            let q = random_q(&m, &mut rng);
            forward_kinematics(&m, &mut ws, &q).unwrap();
            for f in 0..m.frames().len() {
                frame_jacobian(&m, &ws, f, ReferenceFrame::World, &mut jw).unwrap();
                frame_jacobian(&m, &ws, f, ReferenceFrame::Local, &mut jl).unwrap();
                let fd = finite_difference_jacobian(&m, &q, f, None);
                let err = (&jw - &fd).abs().max();
                assert!(
                    err < 1e-7,
                    "{} frame {}: world Jacobian vs finite differences {err:e}",
                    m.name(),
                    m.frames()[f].name
                );
                // Local = blockdiag(Rᵀ, Rᵀ) · world.
                let rt = frame_pose(&m, &ws, f).unwrap().rotation.inverse().to_rotation_matrix();
                let mut expected = DMatrix::zeros(6, m.nv());
                for c in 0..m.nv() {
                    expected.fixed_view_mut::<3, 1>(0, c).copy_from(&(rt.matrix() * fd.fixed_view::<3, 1>(0, c)));
                    expected.fixed_view_mut::<3, 1>(3, c).copy_from(&(rt.matrix() * fd.fixed_view::<3, 1>(3, c)));
                }
                let err = (&jl - &expected).abs().max();
                assert!(
                    err < 1e-7,
                    "{} frame {}: local Jacobian vs finite differences {err:e}",
                    m.name(),
                    m.frames()[f].name
                );
            }
            // A point on the last body.
            let body = m.n_bodies() - 1;
            let p = Vector3::new(0.03, -0.02, 0.05);
            point_jacobian(&m, &ws, body, &p, ReferenceFrame::World, &mut jw).unwrap();
            let fd = finite_difference_jacobian(&m, &q, 0, Some((body, p)));
            let err = (&jw - &fd).abs().max();
            assert!(err < 1e-7, "{} point Jacobian vs finite differences {err:e}", m.name());
        }
    }
}

#[test]
fn tree36_has_the_expected_structure() {
    let fixed = tree36(false);
    assert_eq!(fixed.nv(), 36);
    assert_eq!(fixed.n_bodies(), 43);
    assert!(fixed.nv() >= 30);
    let floating = tree36(true);
    assert_eq!(floating.nv(), 42);
    assert_eq!(floating.nq(), 43);
    assert!(floating.has_floating_base());
    assert_eq!(
        &floating.q_names()[..7],
        &["base_px", "base_py", "base_pz", "base_qw", "base_qx", "base_qy", "base_qz"]
    );
    // Massless virtual links have no inertia; the unnormalised axis (1.2 0 1.6) is normalised.
    assert!(fixed.bodies()[fixed.body_id("lumbar_link1").unwrap()].inertia.is_none());
    let sub = &fixed.joints()[fixed.joint_id("r_subtalar").unwrap()];
    match &sub.kind {
        JointKind::Revolute { axis } => {
            assert_relative_eq!(axis.into_inner(), Vector3::new(0.6, 0.0, 0.8), epsilon = 1e-15)
        }
        other => panic!("r_subtalar should be revolute, found {other:?}"),
    }
    assert_relative_eq!(fixed.total_mass(), 78.06, epsilon = 0.01);
}

// ---------------------------------------------------------------------------------------------------------------
// Pinocchio golden values (tests/golden/gen_kinematics.py)

#[test]
fn kinematics_match_pinocchio_golden_values() {
    let text = std::fs::read_to_string(data_path("tests/golden/kinematics_pinocchio.json")).unwrap();
    let golden: serde_json::Value = serde_json::from_str(&text).unwrap();
    let f64s =
        |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
    let mut compared = 0;
    for (key, floating) in [("fixed", false), ("floating", true)] {
        let mut m = tree36(floating);
        for site in golden["sites"].as_array().unwrap() {
            let xyz = f64s(&site["xyz"]);
            let rpy = f64s(&site["rpy"]);
            let placement = Isometry3::from_parts(
                nalgebra::Translation3::new(xyz[0], xyz[1], xyz[2]),
                UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
            );
            let body = m.body_id(site["parent_link"].as_str().unwrap()).unwrap();
            m = m.with_site(site["name"].as_str().unwrap(), body, placement).unwrap();
        }
        let gm = &golden["models"][key];
        // Golden columns are named base_vx.. for the base; dynid names them base_dx...
        let v_names: Vec<String> =
            gm["v_names"].as_array().unwrap().iter().map(|n| n.as_str().unwrap().replace("base_v", "base_d")).collect();
        let my_v = m.v_names();
        let col_of: Vec<usize> = v_names
            .iter()
            .map(|n| my_v.iter().position(|x| x == n).unwrap_or_else(|| panic!("no v entry {n}")))
            .collect();
        let mut ws = Workspace::new(&m);
        let mut j = DMatrix::zeros(6, m.nv());
        for case in gm["cases"].as_array().unwrap() {
            let mut q = m.neutral_configuration();
            for (name, value) in case["q"].as_object().unwrap() {
                q[m.joints()[m.joint_id(name).unwrap()].q_index] = value.as_f64().unwrap();
            }
            if floating {
                let p = f64s(&case["base"]["position"]);
                let quat = f64s(&case["base"]["quaternion_wxyz"]);
                q[..3].copy_from_slice(&p);
                q[3..7].copy_from_slice(&quat);
            }
            forward_kinematics(&m, &mut ws, &q).unwrap();
            for (name, pose) in case["frames"].as_object().unwrap() {
                let mine = frame_pose(&m, &ws, m.frame_id(name).unwrap()).unwrap();
                let t = f64s(&pose["translation"]);
                let rows: Vec<Vec<f64>> = pose["rotation"].as_array().unwrap().iter().map(f64s).collect();
                let r = Matrix3::from_fn(|a, b| rows[a][b]);
                assert!(
                    (mine.translation.vector - Vector3::from_column_slice(&t)).abs().max() < 1e-12,
                    "{key} {name} translation"
                );
                assert!((mine.rotation.to_rotation_matrix().matrix() - r).abs().max() < 1e-12, "{key} {name} rotation");
                compared += 1;
            }
            for (jkey, reference) in
                [("jacobian_world", ReferenceFrame::World), ("jacobian_local", ReferenceFrame::Local)]
            {
                for (name, rows) in case[jkey].as_object().unwrap() {
                    frame_jacobian(&m, &ws, m.frame_id(name).unwrap(), reference, &mut j).unwrap();
                    for (r, row) in rows.as_array().unwrap().iter().enumerate() {
                        for (c, value) in f64s(row).iter().enumerate() {
                            let mine = j[(r, col_of[c])];
                            assert!(
                                (mine - value).abs() < 1e-12,
                                "{key} {jkey} {name} ({r}, {}): {mine} vs {value}",
                                v_names[c]
                            );
                        }
                    }
                    compared += 1;
                }
            }
        }
    }
    assert!(compared > 500, "only {compared} comparisons");
}

// ---------------------------------------------------------------------------------------------------------------
// Pseudo-inverse

fn random_matrix(rng: &mut Rng, m: usize, n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(m, n, |_, _| rng.normal())
}

fn assert_penrose(a: &DMatrix<f64>, p: &DMatrix<f64>) {
    // Tolerances scale with the condition number κ = ‖A‖‖A⁺‖ (Frobenius norms), as backward-stable SVD allows.
    let kappa = a.norm() * p.norm();
    let tol = 1e-13 * kappa;
    let ap = a * p;
    let pa = p * a;
    let e1 = (&ap * a - a).abs().max() / a.abs().max();
    let e2 = (&pa * p - p).abs().max() / p.abs().max();
    let e3 = (&ap - ap.transpose()).abs().max();
    let e4 = (&pa - pa.transpose()).abs().max();
    assert!(
        e1 < tol && e2 < tol && e3 < tol && e4 < tol,
        "Penrose conditions: {e1:e} {e2:e} {e3:e} {e4:e} (tolerance {tol:e})"
    );
}

#[test]
fn pseudo_inverse_meets_the_four_penrose_conditions() {
    let mut rng = Rng::new(4);
    for &(m, n, r) in &[(6, 7, 6), (6, 3, 3), (3, 6, 3), (6, 36, 6), (6, 7, 4), (8, 5, 2), (5, 5, 5), (1, 4, 1)] {
        let a = &random_matrix(&mut rng, m, r) * &random_matrix(&mut rng, r, n);
        let p = pseudo_inverse(&a, None).unwrap();
        assert_eq!(p.matrix.shape(), (n, m));
        assert_eq!(p.rank, r, "{m}x{n} of rank {r}");
        assert_penrose(&a, &p.matrix);
        if r < m.min(n) {
            assert!(p.smallest_singular_value < 1e-12 * p.singular_values[0]);
        }
    }
    // The zero matrix: pinv is zero, rank 0.
    let z = DMatrix::zeros(3, 4);
    let p = pseudo_inverse(&z, None).unwrap();
    assert_eq!(p.rank, 0);
    assert_eq!(p.matrix, DMatrix::zeros(4, 3));
}

#[test]
fn eq_2_8_agrees_with_svd_for_full_row_rank_and_refuses_otherwise() {
    let mut rng = Rng::new(5);
    let arm6 = model::builtin("arm6").unwrap();
    let mut ws = Workspace::new(&arm6);
    let mut j = DMatrix::zeros(6, 6);
    for _ in 0..10 {
        let a = random_matrix(&mut rng, 6, 9);
        let p = pseudo_inverse_full_row_rank(&a).unwrap();
        assert_relative_eq!(p, pseudo_inverse(&a, None).unwrap().matrix, epsilon = 1e-11);
        // eq. 2.8 gives a right inverse.
        assert_relative_eq!(&a * &p, DMatrix::identity(6, 6), epsilon = 1e-11);
        let q: Vec<f64> = (0..6).map(|_| rng.range(-1.2, 1.2)).collect();
        forward_kinematics(&arm6, &mut ws, &q).unwrap();
        frame_jacobian(&arm6, &ws, arm6.frame_id("palm").unwrap(), ReferenceFrame::World, &mut j).unwrap();
        let pj = pseudo_inverse_full_row_rank(&j).unwrap();
        assert_relative_eq!(pj, pseudo_inverse(&j, None).unwrap().matrix, epsilon = 1e-8);
    }
    let deficient = &random_matrix(&mut rng, 6, 3) * &random_matrix(&mut rng, 3, 8);
    assert!(matches!(pseudo_inverse_full_row_rank(&deficient), Err(Error::Numerical { .. })));
    assert!(matches!(pseudo_inverse_full_row_rank(&random_matrix(&mut rng, 7, 6)), Err(Error::Numerical { .. })));
}

#[test]
fn damped_least_squares_solves_the_regularised_normal_equations() {
    let mut rng = Rng::new(6);
    let j = &random_matrix(&mut rng, 6, 4) * &random_matrix(&mut rng, 4, 7); // rank 4
    let b = nalgebra::DVector::from_fn(6, |_, _| rng.normal());
    let lambda = 0.3;
    let d = damped_pseudo_inverse(&j, Damping::Constant(lambda)).unwrap();
    assert_eq!(d.rank, 4);
    assert!(d.smallest_singular_value < 1e-10);
    let x = &d.matrix * &b;
    // (Jᵀ J + λ² I) x = Jᵀ b
    let lhs = (j.transpose() * &j + DMatrix::identity(7, 7) * lambda * lambda) * &x;
    assert_relative_eq!(lhs, j.transpose() * &b, epsilon = 1e-11);
    // Adaptive damping: none away from singularities (equals the pseudo-inverse), full at σ_min = 0.
    let full = random_matrix(&mut rng, 6, 7);
    let sigma_min = pseudo_inverse(&full, None).unwrap().smallest_singular_value;
    let a = damped_pseudo_inverse(&full, Damping::Adaptive { threshold: sigma_min * 0.5, lambda_max: 0.2 }).unwrap();
    assert_eq!(a.lambda, 0.0);
    assert_relative_eq!(a.matrix, pseudo_inverse(&full, None).unwrap().matrix, epsilon = 1e-10);
    let a = damped_pseudo_inverse(&j, Damping::Adaptive { threshold: 0.1, lambda_max: 0.2 }).unwrap();
    assert_relative_eq!(a.lambda, 0.2, epsilon = 1e-6);
    // Near a singularity of the arm (stretched elbow) the damped step stays bounded where the plain one explodes.
    let arm = model::builtin("arm6").unwrap();
    let mut ws = Workspace::new(&arm);
    forward_kinematics(&arm, &mut ws, &[0.1, 0.2, 0.3, 1e-9, 0.0, 0.0]).unwrap();
    let mut jac = DMatrix::zeros(6, 6);
    frame_jacobian(&arm, &ws, arm.frame_id("palm").unwrap(), ReferenceFrame::World, &mut jac).unwrap();
    let damped = damped_pseudo_inverse(&jac, Damping::Adaptive { threshold: 0.05, lambda_max: 0.1 }).unwrap();
    assert!(damped.lambda > 0.0);
    assert!(damped.matrix.norm() < 100.0, "damped inverse norm {}", damped.matrix.norm());
    assert!(damped_pseudo_inverse(&jac, Damping::Constant(f64::NAN)).is_err());
}

#[test]
fn pseudo_inverse_rejects_nan() {
    let mut a = DMatrix::zeros(2, 2);
    a[(1, 0)] = f64::NAN;
    let e = pseudo_inverse(&a, None).unwrap_err();
    assert!(e.to_string().contains("(1, 0)"), "{e}");
}

// ---------------------------------------------------------------------------------------------------------------
// URDF round trip and bad input

#[test]
fn urdf_round_trip_preserves_forward_kinematics() {
    let mut rng = Rng::new(7);
    let site = Isometry3::from_parts(
        nalgebra::Translation3::new(0.01, 0.02, 0.03),
        UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
    );
    for m in all_models() {
        let m = m.with_site("extra_site", m.n_bodies() - 1, site).unwrap();
        let text = model::to_urdf_string(&m);
        let options = UrdfOptions::default();
        let back =
            model::from_urdf_str(&text, "exported", &options).unwrap_or_else(|e| panic!("{}: {e}\n{text}", m.name()));
        assert_eq!(back.nv(), m.nv(), "{}", m.name());
        assert_eq!(back.q_names(), m.q_names(), "{}", m.name());
        assert_relative_eq!(back.total_mass(), m.total_mass(), epsilon = 1e-12);
        let (mut w1, mut w2) = (Workspace::new(&m), Workspace::new(&back));
        for _ in 0..5 {
            let q = random_q(&m, &mut rng);
            forward_kinematics(&m, &mut w1, &q).unwrap();
            forward_kinematics(&back, &mut w2, &q).unwrap();
            for (f, frame) in m.frames().iter().enumerate() {
                let a = frame_pose(&m, &w1, f).unwrap();
                let b = frame_pose(&back, &w2, back.frame_id(&frame.name).unwrap()).unwrap();
                assert!((a.to_homogeneous() - b.to_homogeneous()).abs().max() < 1e-12, "{} {}", m.name(), frame.name);
            }
        }
        for (b1, b2) in m.bodies().iter().zip(back.bodies()) {
            if let (Some(i1), Some(i2)) = (b1.inertia, b2.inertia) {
                assert_relative_eq!(i1.inertia_com, i2.inertia_com, epsilon = 1e-15);
                assert_relative_eq!(i1.com, i2.com, epsilon = 1e-15);
            }
        }
    }
}

#[test]
fn urdf_export_writes_atomically_to_a_file() {
    let dir = std::env::temp_dir().join(format!("dynid-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("arm6.urdf");
    let m = model::builtin("arm6").unwrap();
    model::write_urdf(&m, &path).unwrap();
    let back = model::from_urdf_file(&path, &UrdfOptions::default()).unwrap();
    assert_eq!(back.nv(), 6);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
    let missing_dir = dir.join("no/such/dir/x.urdf");
    assert!(matches!(model::write_urdf(&m, &missing_dir), Err(Error::Io { .. })));
    std::fs::remove_dir_all(&dir).unwrap();
}

fn urdf_error(text: &str) -> (u32, String) {
    match model::from_urdf_str(text, "bad.urdf", &UrdfOptions::default()) {
        Err(Error::Urdf { source_name, line, element, message }) => {
            assert_eq!(source_name, "bad.urdf");
            (line, format!("{element}: {message}"))
        }
        Err(other) => panic!("expected a URDF error, got {other}"),
        Ok(_) => panic!("expected an error for:\n{text}"),
    }
}

const TWO_LINKS: &str = "<link name=\"a\"/>\n<link name=\"b\"/>\n";

#[test]
fn bad_urdfs_give_errors_that_name_the_element_and_line() {
    // A joint without a parent element.
    let (line, msg) = urdf_error(&format!(
        "<robot name=\"r\">\n{TWO_LINKS}<joint name=\"j\" type=\"fixed\">\n<child link=\"b\"/></joint></robot>"
    ));
    assert_eq!(line, 4);
    assert!(msg.contains("<joint name=\"j\">") && msg.contains("<parent"), "{msg}");
    // A joint naming a missing link.
    let (line, msg) = urdf_error(&format!(
        "<robot name=\"r\">\n{TWO_LINKS}<joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"nope\"/></joint></robot>"
    ));
    assert_eq!(line, 4);
    assert!(msg.contains("\"nope\"") && msg.contains("not defined"), "{msg}");
    // A cycle: a -> b -> a.
    let (_, msg) = urdf_error(&format!(
        "<robot name=\"r\">\n{TWO_LINKS}<joint name=\"j1\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>\n<joint name=\"j2\" type=\"fixed\"><parent link=\"b\"/><child link=\"a\"/></joint></robot>"
    ));
    assert!(msg.contains("cycle"), "{msg}");
    // A cycle away from the root: r -> a, a -> b, b -> a would give b two parents; use c -> d -> c.
    let (_, msg) = urdf_error(
        "<robot name=\"r\"><link name=\"root\"/><link name=\"c\"/><link name=\"d\"/>\n<joint name=\"j1\" type=\"fixed\"><parent link=\"c\"/><child link=\"d\"/></joint><joint name=\"j2\" type=\"fixed\"><parent link=\"d\"/><child link=\"c\"/></joint></robot>",
    );
    assert!(msg.contains("cycle"), "{msg}");
    // An unknown joint type.
    let (line, msg) = urdf_error(&format!(
        "<robot name=\"r\">\n{TWO_LINKS}<joint name=\"j\" type=\"ball\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>"
    ));
    assert_eq!(line, 4);
    assert!(msg.contains("unknown joint type \"ball\""), "{msg}");
    // A non-numeric attribute.
    let (line, msg) = urdf_error(&format!(
        "<robot name=\"r\">\n{TWO_LINKS}<joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/>\n<origin xyz=\"0 zero 0\"/></joint></robot>"
    ));
    assert_eq!(line, 5);
    assert!(msg.contains("xyz") && msg.contains("\"zero\" is not a number"), "{msg}");
    // Wrong count of numbers.
    let (_, msg) = urdf_error(&format!(
        "<robot name=\"r\">\n{TWO_LINKS}<joint name=\"j\" type=\"continuous\"><parent link=\"a\"/><child link=\"b\"/><axis xyz=\"0 1\"/></joint></robot>"
    ));
    assert!(msg.contains("expected 3 numbers, found 2"), "{msg}");
    // Two roots.
    let (_, msg) = urdf_error(&format!("<robot name=\"r\">\n{TWO_LINKS}</robot>"));
    assert!(msg.contains("several root links") && msg.contains("a, b"), "{msg}");
    // A link with two parents.
    let (_, msg) = urdf_error(
        "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/><link name=\"c\"/><joint name=\"j1\" type=\"fixed\"><parent link=\"a\"/><child link=\"c\"/></joint><joint name=\"j2\" type=\"fixed\"><parent link=\"b\"/><child link=\"c\"/></joint></robot>",
    );
    assert!(msg.contains("already has the parent joint"), "{msg}");
    // Unsupported: planar, mimic, a revolute joint without limits, a floating joint below the root.
    let (_, msg) = urdf_error(&format!(
        "<robot name=\"r\">{TWO_LINKS}<joint name=\"j\" type=\"planar\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>"
    ));
    assert!(msg.contains("planar joints are not supported"), "{msg}");
    let (_, msg) = urdf_error(&format!(
        "<robot name=\"r\">{TWO_LINKS}<joint name=\"j\" type=\"continuous\"><parent link=\"a\"/><child link=\"b\"/><mimic joint=\"x\"/></joint></robot>"
    ));
    assert!(msg.contains("mimic"), "{msg}");
    let (_, msg) = urdf_error(&format!(
        "<robot name=\"r\">{TWO_LINKS}<joint name=\"j\" type=\"revolute\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>"
    ));
    assert!(msg.contains("requires a <limit>"), "{msg}");
    let (_, msg) = urdf_error(&format!(
        "<robot name=\"r\">{TWO_LINKS}<joint name=\"j\" type=\"floating\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>"
    ));
    assert!(msg.contains("floating joint is only supported"), "{msg}");
    // Malformed XML and a wrong root element.
    let (line, msg) = urdf_error("<robot name=\"r\">\n<link name=\"a\">\n</robot>");
    assert_eq!(line, 3);
    assert!(msg.starts_with("XML"), "{msg}");
    let (_, msg) = urdf_error("<sdf/>");
    assert!(msg.contains("<robot>"), "{msg}");
    // Negative mass, duplicate names, a zero axis.
    let (_, msg) = urdf_error(
        "<robot name=\"r\"><link name=\"a\"><inertial><mass value=\"-1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link></robot>",
    );
    assert!(msg.contains("mass must be >= 0"), "{msg}");
    let (_, msg) = urdf_error("<robot name=\"r\"><link name=\"a\"/><link name=\"a\"/></robot>");
    assert!(msg.contains("already defined"), "{msg}");
    let (_, msg) = urdf_error(&format!(
        "<robot name=\"r\">{TWO_LINKS}<joint name=\"j\" type=\"continuous\"><parent link=\"a\"/><child link=\"b\"/><axis xyz=\"0 0 0\"/></joint></robot>"
    ));
    assert!(msg.contains("must not be zero"), "{msg}");
    let (_, msg) = urdf_error(
        "<robot name=\"r\"><link name=\"a\"><inertial><mass value=\"1\"/><inertia ixx=\"nan\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link></robot>",
    );
    assert!(msg.contains("not a finite number"), "{msg}");
}

#[test]
fn urdf_world_link_and_floating_base_options() {
    let text = r#"<robot name="r"><link name="world"/><link name="pelvis"><inertial><mass value="10"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
        <joint name="root" type="floating"><parent link="world"/><child link="pelvis"/></joint></robot>"#;
    let m = model::from_urdf_str(text, "inline", &UrdfOptions::default()).unwrap();
    assert!(m.has_floating_base());
    assert_eq!(m.nq(), 7);
    assert_eq!(m.q_names()[3], "root_qw");
    // --floating-base on a URDF that is already attached to `world` is refused.
    let opts = UrdfOptions { floating_base: true, ..UrdfOptions::default() };
    assert!(model::from_urdf_str(text, "inline", &opts).is_err());
    let missing =
        model::from_urdf_file(std::path::Path::new("/nonexistent/robot.urdf"), &UrdfOptions::default()).unwrap_err();
    assert!(matches!(missing, Error::Io { .. }) && missing.to_string().contains("/nonexistent/robot.urdf"));
}

#[test]
fn forward_kinematics_rejects_bad_configurations() {
    let m = tree36(true);
    let mut ws = Workspace::new(&m);
    let e = forward_kinematics(&m, &mut ws, &[0.0; 3]).unwrap_err();
    assert!(matches!(e, Error::Shape { .. }), "{e}");
    let mut q = m.neutral_configuration();
    q[10] = f64::NAN;
    let e = forward_kinematics(&m, &mut ws, &q).unwrap_err();
    assert!(e.to_string().contains("q[10]"), "{e}");
    let mut q = m.neutral_configuration();
    q[3] = 0.9; // |quaternion| = 0.9
    let e = forward_kinematics(&m, &mut ws, &q).unwrap_err();
    assert!(e.to_string().contains("unit norm"), "{e}");
    // Reading a pose from a workspace whose last FK failed is an error, not stale data.
    assert!(frame_pose(&m, &ws, 0).is_err());
    let mut j = DMatrix::zeros(6, 5);
    forward_kinematics(&m, &mut ws, &m.neutral_configuration()).unwrap();
    assert!(matches!(frame_jacobian(&m, &ws, 0, ReferenceFrame::World, &mut j), Err(Error::Shape { .. })));
}

#[test]
fn builtin_specifications_are_parsed_and_checked() {
    let m = model::builtin("arm6:lh=0.3,lb=0.2,lp=0.1").unwrap();
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &mut ws, &[0.0; 6]).unwrap();
    // At q = 0 the palm is lh + lb + lp from the shoulder.
    let p = frame_pose(&m, &ws, m.frame_id("palm").unwrap()).unwrap().translation.vector;
    assert_relative_eq!(p.norm(), 0.6, epsilon = 1e-14);
    assert!(model::builtin("arm6:lh=-1").is_err());
    assert!(model::builtin("arm3:lb=0.2").unwrap_err().to_string().contains("unknown parameter"));
    assert!(model::builtin("arm6:lh").is_err());
    assert!(model::builtin("robot").unwrap_err().to_string().contains("planar3r, arm3, arm6"));
    assert!(Model::load("builtin:planar3r", &UrdfOptions::default()).is_ok());
    let unknown = model::builtin("arm6").unwrap().frame_id("nose").unwrap_err();
    assert!(unknown.to_string().contains("palm"), "{unknown}");
}

/// Inertia tensors no rigid body has: a negative principal moment, or principal moments breaking the triangle
/// inequality. Closed forms: a box's and a thin rod's (the equality edge) pass; (1, 1, 3) and a negative moment
/// fail. A URDF carrying one loads with a warning by default and is refused, naming the link's line, with
/// `strict_inertia`.
#[test]
fn impossible_inertias_are_named_and_refused_when_strict() {
    use dynid::model::{UrdfOptions, from_urdf_str, inertia_problem};
    use nalgebra::Matrix3;
    let (m, a, b, c) = (2.0, 0.3, 0.2, 0.1);
    let boxed = Matrix3::from_diagonal(&nalgebra::Vector3::new(
        m * (b * b + c * c) / 12.0,
        m * (a * a + c * c) / 12.0,
        m * (a * a + b * b) / 12.0,
    ));
    assert_eq!(inertia_problem(&boxed), None);
    let rod = Matrix3::from_diagonal(&nalgebra::Vector3::new(0.0, 0.5, 0.5));
    assert_eq!(inertia_problem(&rod), None, "the equality edge is a body (a thin rod)");
    let bad = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, 3.0));
    assert!(inertia_problem(&bad).unwrap().contains("triangle inequality"));
    // Rotated, the same tensor fails the same way (the check is on principal moments).
    let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.5, 1.1);
    assert!(inertia_problem(&(r.matrix() * bad * r.matrix().transpose())).unwrap().contains("triangle"));
    let negative = Matrix3::from_diagonal(&nalgebra::Vector3::new(-0.1, 1.0, 1.0));
    assert!(inertia_problem(&negative).unwrap().contains("not positive semi-definite"));
    let urdf = |ixx: f64, iyy: f64, izz: f64| {
        format!(
            r#"<robot name="r">
  <link name="base"/>
  <link name="arm">
    <inertial>
      <mass value="1"/>
      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>
    </inertial>
  </link>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>"#
        )
    };
    let strict = UrdfOptions { strict_inertia: true, ..Default::default() };
    assert!(from_urdf_str(&urdf(1.0, 1.0, 3.0), "r.urdf", &Default::default()).is_ok(), "default: warn, load");
    let e = from_urdf_str(&urdf(1.0, 1.0, 3.0), "r.urdf", &strict).unwrap_err().to_string();
    assert!(e.contains("r.urdf:6") && e.contains("arm") && e.contains("triangle inequality"), "{e}");
    let e = from_urdf_str(&urdf(-1.0, 1.0, 1.0), "r.urdf", &strict).unwrap_err().to_string();
    assert!(e.contains("not positive semi-definite"), "{e}");
    assert!(from_urdf_str(&urdf(0.1, 0.1, 0.1), "r.urdf", &strict).is_ok());
}
