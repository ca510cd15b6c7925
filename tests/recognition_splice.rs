//! IMU-derived joint trajectories spliced into a database repetition's trajectory (report 3.1.3): the time warp
//! and its derivative scaling, and the left/right mirror checked by forward kinematics.

use dynid::model::{Model, Trajectory, Workspace, forward_kinematics, frame_pose};
use dynid::recognition::identify::{JointSeries, mirror_pairs, splice_joints};

fn human() -> Model {
    Model::load("builtin:human", &Default::default()).unwrap()
}

#[test]
fn mirrored_right_side_angles_give_the_mirror_image_of_the_right_limbs() {
    let model = human();
    let pairs = mirror_pairs(&model).unwrap();
    assert_eq!(pairs.len(), 12, "{pairs:?}");
    let mut q = model.neutral_configuration();
    let mut state = 12345u64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1.2
    };
    for &(l, r, sign) in &pairs {
        let qr = next();
        q[model.joints()[r].q_index] = qr;
        q[model.joints()[l].q_index] = sign * qr;
    }
    let mut ws = Workspace::new(&model);
    forward_kinematics(&model, &mut ws, &q).unwrap();
    for (left, right) in [("l_palm", "r_palm"), ("l_sole", "r_sole"), ("l_wrist_site", "r_wrist_site")] {
        let pl = frame_pose(&model, &ws, model.frame_id(left).unwrap()).unwrap();
        let pr = frame_pose(&model, &ws, model.frame_id(right).unwrap()).unwrap();
        let (a, b) = (pl.translation.vector, pr.translation.vector);
        assert!(
            (a.x - b.x).abs() < 1e-12 && (a.y + b.y).abs() < 1e-12 && (a.z - b.z).abs() < 1e-12,
            "{left}: {a} vs {b}"
        );
    }
}

#[test]
fn a_spliced_series_is_warped_with_its_derivatives_and_mirrored() {
    let model = human();
    let n = 200;
    let mut target = Trajectory::new(&model);
    let q0 = model.neutral_configuration();
    let zeros = vec![0.0; model.nv()];
    for i in 0..n {
        target.push(10.0 + i as f64 * 0.01, &q0, &zeros, &zeros).unwrap();
    }
    // The series on the query clock: r_elbow = sin(ω t), 1 kHz; the repetition window [10, 11.99] maps onto the
    // query window [3, 6.98] (k = 2: the query was performed twice as slowly).
    let w = 1.3;
    let time: Vec<f64> = (0..5000).map(|i| 2.0 + i as f64 * 1e-3).collect();
    let source = JointSeries {
        joints: vec!["r_elbow".into()],
        q: time.iter().map(|t| vec![(w * t).sin()]).collect(),
        v: time.iter().map(|t| vec![w * (w * t).cos()]).collect(),
        a: time.iter().map(|t| vec![-w * w * (w * t).sin()]).collect(),
        time,
    };
    let (ts, te, qa, qb) = (10.0, 11.99, 3.0, 6.98);
    let report = splice_joints(&model, &mut target, &source, (ts, te), (qa, qb), true).unwrap();
    assert_eq!(report.mirrored, ["l_elbow"]);
    let k = (qb - qa) / (te - ts);
    let (re, le) =
        (&model.joints()[model.joint_id("r_elbow").unwrap()], &model.joints()[model.joint_id("l_elbow").unwrap()]);
    let sign = mirror_pairs(&model).unwrap().iter().find(|p| p.0 == model.joint_id("l_elbow").unwrap()).unwrap().2;
    for i in 0..n {
        let tq = qa + (target.time[i] - ts) * k;
        let (q, v, a) = target.sample(i);
        assert!((q[re.q_index] - (w * tq).sin()).abs() < 1e-6);
        assert!((v[re.v_index] - k * w * (w * tq).cos()).abs() < 1e-6);
        assert!((a[re.v_index] + k * k * w * w * (w * tq).sin()).abs() < 1e-6);
        assert_eq!(q[le.q_index], sign * q[re.q_index]);
        // Everything else is untouched.
        assert_eq!(q[model.joints()[model.joint_id("r_knee").unwrap()].q_index], 0.0);
    }
    // A series that does not cover the window, an unknown joint.
    let short = JointSeries {
        time: source.time[..1000].to_vec(),
        q: source.q[..1000].to_vec(),
        v: source.v[..1000].to_vec(),
        a: source.a[..1000].to_vec(),
        ..source.clone()
    };
    assert!(
        splice_joints(&model, &mut target, &short, (ts, te), (qa, qb), false)
            .unwrap_err()
            .to_string()
            .contains("covers")
    );
    let unknown = JointSeries { joints: vec!["r_tail".into()], ..source.clone() };
    assert!(splice_joints(&model, &mut target, &unknown, (ts, te), (qa, qb), false).is_err());
}
