//! A whole body from a set of IMUs (report 3.1.3): which joints a sensor set determines, the two-sensor IK
//! against the synthetic lab's truth (a moving base, every chain between two sensors), placement files.

use dynid::imu::body::{
    ChainStatus, SensorPlacement, body_ik, parse_sensor_placements, sensor_chains, sensor_placements_csv,
};
use dynid::imu::ik::{Chain, IkInput, IkOptions, ParentSensor, ik};
use dynid::imu::orientation::ImuRecording;
use dynid::model::{Model, Trajectory, builtin};
use dynid::sim::SimRng;
use dynid::sim::imu::{ImuErrors, ImuPlacement, simulate_imu};
use dynid::sim::motion::{Variation, generate_series, series};
use dynid::sim::suit::{ImuSet, sensor_placement};

const RATE_HZ: f64 = 60.0;

/// The first motions of a series at 60 Hz and the suit's recordings of it.
fn record(
    model: &Model,
    motions: usize,
    errors: &ImuErrors,
    seed: u64,
) -> (Trajectory, Vec<ImuPlacement>, Vec<ImuRecording>) {
    let specs: Vec<_> = series("taisou1").unwrap().into_iter().take(motions).collect();
    let variations = vec![Variation::nominal(); specs.len()];
    let (truth, _) = generate_series(model, &specs, &variations, RATE_HZ).unwrap();
    let placements = ImuSet::Suit.placements(model).unwrap();
    let mut rng = SimRng::new(seed);
    let recordings = placements
        .iter()
        .map(|p| {
            let rec = simulate_imu(model, &truth, p, errors, &dynid::dynamics::GRAVITY, &mut rng).unwrap();
            ImuRecording::from_sim(&rec)
        })
        .collect();
    (truth, placements, recordings)
}

fn options() -> IkOptions {
    // Human joints move faster than the report's arm (90°/s) and beyond ±90° (the shoulders): no limits.
    IkOptions { velocity_limit: None, position_limit: None, correction_gain: 1.0, ..IkOptions::default() }
}

/// Per joint of the series: RMS and max |error| in degrees against the truth.
fn errors_deg(model: &Model, truth: &Trajectory, series: &dynid::imu::body::JointSeries) -> Vec<(String, f64, f64)> {
    series
        .joints
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let qi = model.joints()[model.joint_id(name).unwrap()].q_index;
            let (mut sq, mut max) = (0.0f64, 0.0f64);
            for k in 0..series.time.len() {
                let e = (series.q[k][c] - truth.q[k * truth.nq + qi]).to_degrees();
                sq += e * e;
                max = max.max(e.abs());
            }
            (name.clone(), (sq / series.time.len() as f64).sqrt(), max)
        })
        .collect()
}

#[test]
fn which_joints_a_sensor_set_determines() {
    let model = builtin("human").unwrap();
    let suit: Vec<SensorPlacement> = ImuSet::Suit.placements(&model).unwrap().iter().map(sensor_placement).collect();
    let chains = sensor_chains(&model, &suit).unwrap();
    let solved: usize =
        chains.iter().filter(|c| c.status == ChainStatus::Solved).map(|c| c.chain.as_ref().unwrap().dof()).sum();
    // Every joint but the base's: 30 one-DOF joints.
    assert_eq!(solved, 30);
    let roots: Vec<&str> =
        chains.iter().filter(|c| c.status == ChainStatus::Root).map(|c| suit[c.sensor].name.as_str()).collect();
    assert_eq!(roots, ["waist"]);
    let knee = chains.iter().find(|c| suit[c.sensor].name == "l_shank").unwrap();
    assert_eq!(suit[knee.parent.unwrap()].name, "l_thigh");
    assert_eq!(knee.chain.as_ref().unwrap().joint_names(&model), ["l_knee"]);

    // The same body as a URDF (sites become fixed links): sensors on a site ride on the body it is fixed to.
    let path = std::env::temp_dir().join(format!("dynid-imu-body-{}.urdf", std::process::id()));
    dynid::model::write_urdf(&model, &path).unwrap();
    let urdf = Model::load(path.to_str().unwrap(), &Default::default()).unwrap();
    std::fs::remove_file(&path).ok();
    let chains = sensor_chains(&urdf, &suit).unwrap();
    let solved: usize =
        chains.iter().filter(|c| c.status == ChainStatus::Solved).map(|c| c.chain.as_ref().unwrap().dof()).sum();
    assert_eq!(solved, 30);
    let thigh = chains.iter().find(|c| suit[c.sensor].name == "l_thigh").unwrap();
    assert_eq!(suit[thigh.parent.unwrap()].name, "waist");

    // The report's set: the palm's chain from the wrist sensor (the wrist joint) is the only one determined.
    let report: Vec<SensorPlacement> =
        ImuSet::Report.placements(&model).unwrap().iter().map(sensor_placement).collect();
    let chains = sensor_chains(&model, &report).unwrap();
    let status = |name: &str| chains.iter().find(|c| report[c.sensor].name == name).unwrap().status.clone();
    assert_eq!(status("r_palm"), ChainStatus::Solved);
    assert_eq!(status("r_wrist"), ChainStatus::Undetermined { dof: 8 });
    assert_eq!(status("l_foot"), ChainStatus::Undetermined { dof: 6 });
    assert_eq!(status("waist"), ChainStatus::Root);
}

#[test]
fn two_sensor_ik_tracks_a_moving_body_from_ideal_data() {
    let model = builtin("human").unwrap();
    let (truth, placements, recordings) = record(&model, 2, &ImuErrors::none(), 1);
    let sensors: Vec<SensorPlacement> = placements.iter().map(sensor_placement).collect();
    let q0 = truth.q[..truth.nq].to_vec();
    let out = body_ik(&model, &sensors, &recordings, &q0, &options()).unwrap();
    assert_eq!(out.series.joints.len(), 30);
    let errors = errors_deg(&model, &truth, &out.series);
    let worst = errors.iter().max_by(|a, b| a.2.total_cmp(&b.2)).unwrap();
    let rms = (errors.iter().map(|e| e.1 * e.1).sum::<f64>() / errors.len() as f64).sqrt();
    println!(
        "ideal suit, {} s: joint RMS {rms:.3}°, worst max {:.3}° ({})",
        truth.time[truth.len() - 1],
        worst.2,
        worst.0
    );
    assert!(worst.2 < 1.0, "{errors:?}");
}

/// Per massive body: RMS and max of the angle (degrees) between its world orientation with the IK's joints (the
/// base and the unsolved joints true) and the truth. Euler-angle errors would count the equivalent branch a
/// spherical joint may take through its gimbal lock (shoulder y = ±90°) as an error of 180°; the body's pose,
/// which is what the regressor sees, is the same.
fn body_errors_deg(
    model: &Model,
    truth: &Trajectory,
    series: &dynid::imu::body::JointSeries,
) -> Vec<(String, f64, f64)> {
    use dynid::model::{Workspace, forward_kinematics};
    let columns: Vec<usize> =
        series.joints.iter().map(|n| model.joints()[model.joint_id(n).unwrap()].q_index).collect();
    let (mut wt, mut wi) = (Workspace::new(model), Workspace::new(model));
    let massive: Vec<usize> = (0..model.bodies().len()).filter(|&b| model.bodies()[b].inertia.is_some()).collect();
    let mut acc = vec![(0.0f64, 0.0f64); massive.len()];
    for k in 0..truth.len() {
        let qt = &truth.q[k * truth.nq..(k + 1) * truth.nq];
        let mut qi = qt.to_vec();
        for (c, &i) in columns.iter().enumerate() {
            qi[i] = series.q[k][c];
        }
        forward_kinematics(model, &mut wt, qt).unwrap();
        forward_kinematics(model, &mut wi, &qi).unwrap();
        for (m, &b) in massive.iter().enumerate() {
            let e = wt.body_poses[b].rotation.angle_to(&wi.body_poses[b].rotation).to_degrees();
            acc[m].0 += e * e;
            acc[m].1 = acc[m].1.max(e);
        }
    }
    massive
        .iter()
        .zip(acc)
        .map(|(&b, (sq, max))| (model.bodies()[b].name.clone(), (sq / truth.len() as f64).sqrt(), max))
        .collect()
}

#[test]
fn two_sensor_ik_with_consumer_sensors() {
    // Consumer gyroscopes and accelerometers (no magnetometer): the inclination of every segment is the
    // accelerometers', the rotations about the vertical drift with the gyroscopes' residual biases.
    let model = builtin("human").unwrap();
    let (truth, placements, recordings) = record(&model, 2, &ImuErrors::consumer(), 2);
    let sensors: Vec<SensorPlacement> = placements.iter().map(sensor_placement).collect();
    let q0 = truth.q[..truth.nq].to_vec();
    let mut results = Vec::new();
    // Without and with the gyroscopes' biases taken over the quiet stance before the first motion.
    for rest in [None, Some((0.0, 0.9))] {
        let options = IkOptions { rest_window: rest, ..options() };
        let out = body_ik(&model, &sensors, &recordings, &q0, &options).unwrap();
        let errors = body_errors_deg(&model, &truth, &out.series);
        let rms = (errors.iter().map(|e| e.1 * e.1).sum::<f64>() / errors.len() as f64).sqrt();
        let worst = errors.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap().clone();
        println!(
            "consumer suit, {} s, rest window {rest:?}: segment orientation RMS {rms:.2}°, worst {:.2}° ({}); {errors:.2?}",
            truth.time[truth.len() - 1],
            worst.1,
            worst.0
        );
        results.push(rms);
    }
    assert!(results[0] < 10.0 && results[1] < 3.0, "{results:?}");
}

#[test]
fn relative_chain_without_a_parent_frame_or_with_other_clocks_is_refused() {
    let model = builtin("human").unwrap();
    let (truth, placements, recordings) = record(&model, 1, &ImuErrors::none(), 3);
    let q0 = truth.q[..truth.nq].to_vec();
    let thigh = placements.iter().position(|p| p.name == "l_thigh").unwrap();
    let waist = placements.iter().position(|p| p.name == "waist").unwrap();
    let s = |k: usize| sensor_placement(&placements[k]).frame_from_sensor;
    let mut input = IkInput {
        imu: recordings[thigh].clone(),
        initial_q: q0,
        sensor: s(thigh),
        report_frames: None,
        parent: Some(ParentSensor { imu: recordings[waist].clone(), sensor: s(waist) }),
    };
    let chain = Chain::parse(&model, "waist:l_thigh").unwrap();
    ik(&model, &chain, &input, &options()).unwrap();
    // Another clock.
    let mut shifted = recordings[waist].clone();
    for t in &mut shifted.time {
        *t += 0.5;
    }
    input.parent.as_mut().unwrap().imu = shifted;
    let err = ik(&model, &chain, &input, &options()).unwrap_err().to_string();
    assert!(err.contains("share their clock"), "{err}");
    // A chain of more than three joints between the sensors.
    input.parent.as_mut().unwrap().imu = recordings[waist].clone();
    let long = Chain::parse(&model, "waist:l_shank").unwrap();
    let err = ik(&model, &long, &input, &options()).unwrap_err().to_string();
    assert!(err.contains("at most 3"), "{err}");
}

#[test]
fn placement_files_round_trip_and_errors_name_the_line() {
    let model = builtin("human").unwrap();
    let suit: Vec<SensorPlacement> = ImuSet::Suit.placements(&model).unwrap().iter().map(sensor_placement).collect();
    let text = sensor_placements_csv(&suit);
    let back = parse_sensor_placements(&text, "suit.csv").unwrap();
    assert_eq!(back, suit);
    let bad = "name,frame,qw,qx,qy,qz,x,y,z\nwaist,waist,1,0,0,0,0,0,0\nthigh,l_thigh,2,0,0,0,0,0,0\n";
    let err = parse_sensor_placements(bad, "s.csv").unwrap_err().to_string();
    assert!(err.starts_with("s.csv:3: qw:") && err.contains("norm 2"), "{err}");
    let err = parse_sensor_placements("name,frame,qw,qx,qy,qz,x,y\n", "s.csv").unwrap_err().to_string();
    assert!(err.contains("z: missing column"), "{err}");
    let err = parse_sensor_placements("name,frame,qw,qx,qy,qz,x,y,z\na,b,1,0,0,0,0,0,nan\n", "s.csv")
        .unwrap_err()
        .to_string();
    assert!(err.contains("s.csv:2: z:"), "{err}");
    // An unknown frame is named when the chains are derived.
    let mut wrong = suit.clone();
    wrong[0].frame = "no_such_frame".into();
    let err = sensor_chains(&model, &wrong).unwrap_err().to_string();
    assert!(err.contains("no_such_frame"), "{err}");
}

#[test]
fn rerooting_on_the_feet_restores_a_standing_subjects_base() {
    use dynid::recognition::identify::{frame_poses_at, reroot_on_feet};
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    // The true motion keeps both soles on the plates; a base moved away by a constant pose is put back by the
    // feet alone, and its derivatives are the truth's to finite-difference accuracy.
    let model = builtin("human").unwrap();
    let specs: Vec<_> = series("taisou1").unwrap().into_iter().take(1).collect();
    let (truth, _) = generate_series(&model, &specs, &[Variation::nominal()], 200.0).unwrap();
    let feet = ["l_sole", "r_sole"];
    let reference = frame_poses_at(&model, &truth, 0, &feet).unwrap();
    let mut moved = truth.clone();
    let shift = nalgebra::Isometry3::from_parts(
        Translation3::new(0.05, -0.02, 0.03),
        UnitQuaternion::from_euler_angles(0.05, -0.03, 0.2),
    );
    for k in 0..moved.len() {
        let q = &mut moved.q[k * moved.nq..k * moved.nq + 7];
        let pose = nalgebra::Isometry3::from_parts(
            Translation3::new(q[0], q[1], q[2]),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[4], q[5], q[6])),
        );
        let p = shift * pose;
        q[..3].copy_from_slice(p.translation.vector.as_slice());
        q[3..].copy_from_slice(&[p.rotation.w, p.rotation.i, p.rotation.j, p.rotation.k]);
    }
    reroot_on_feet(&model, &mut moved, &feet, &reference).unwrap();
    let (mut worst_p, mut worst_r, mut worst_v) = (0.0f64, 0.0f64, 0.0f64);
    let vmax = (0..truth.len())
        .map(|k| Vector3::from_column_slice(&truth.v[k * truth.nv..k * truth.nv + 3]).norm())
        .fold(0.0, f64::max);
    for k in 0..truth.len() {
        let (a, b) = (&truth.q[k * truth.nq..k * truth.nq + 7], &moved.q[k * moved.nq..k * moved.nq + 7]);
        worst_p = worst_p.max((Vector3::from_column_slice(&a[..3]) - Vector3::from_column_slice(&b[..3])).norm());
        let ra = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(a[3], a[4], a[5], a[6]));
        let rb = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(b[3], b[4], b[5], b[6]));
        worst_r = worst_r.max(ra.angle_to(&rb));
        for c in 0..6 {
            worst_v = worst_v.max((truth.v[k * truth.nv + c] - moved.v[k * moved.nv + c]).abs());
        }
    }
    println!(
        "rerooted: position {worst_p:.2e} m, rotation {worst_r:.2e} rad, velocity {worst_v:.2e} (max |v| {vmax:.3} m/s)"
    );
    assert!(worst_p < 1e-9 && worst_r < 1e-9, "{worst_p} {worst_r}");
    assert!(worst_v < 2e-3, "{worst_v}");
    // Bad input: a model with a fixed base, reference poses that do not match the feet.
    let err = reroot_on_feet(&model, &mut moved, &feet, &reference[..1]).unwrap_err().to_string();
    assert!(err.contains("reference foot poses"), "{err}");
    let arm = builtin("arm3").unwrap();
    let mut t = dynid::model::Trajectory::new(&arm);
    let z = vec![0.0; arm.nq()];
    t.push(0.0, &z, &z, &z).unwrap();
    t.push(0.01, &z, &z, &z).unwrap();
    let err = reroot_on_feet(&arm, &mut t, &["arm_end"], &[nalgebra::Isometry3::identity()]).unwrap_err().to_string();
    assert!(err.contains("floating base"), "{err}");
}

fn dynid(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_dynid")).args(args).output().unwrap()
}

#[test]
fn eval_identify_with_the_imu_corrected_regressor() {
    // S1 (two repetitions of warmup, no IMU) is the database; S3 wears the suit. The IMU-corrected regressor's
    // motion is closer to S3's true motion than the recognised repetition's, and the CLI reports both.
    let dir = std::env::temp_dir().join(format!("dynid-imu-body-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (s1, s3) = (dir.join("s1"), dir.join("s3"));
    let lab = |subject: &str, seed: &str, out: &std::path::Path, extra: &[&str]| {
        let mut args = vec!["sim", "lab", "--series", "warmup", "--subject", subject, "--repetitions"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--seed", seed, "--out", out.to_str().unwrap()]);
        let o = dynid(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    lab("S1", "1", &s1, &["2", "--no-imu"]);
    lab("S3", "3", &s3, &["1", "--imu-set", "suit"]);
    let db = dir.join("s1.db");
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let o =
        dynid(&["db", "build", "--manifest", &s(&s1.join("manifest.csv")), "--out", &s(&db), "--recut-channel", "fz"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = dynid(&[
        "eval",
        "identify",
        "--db",
        &s(&db),
        "--queries",
        &s(&s3.join("manifest.csv")),
        "--model",
        "builtin:human",
        "--truth",
        &s(&s3.join("S3.urdf")),
        "--method",
        "prior",
        "--imu-sensors",
        &s(&s3.join("imu_sensors.csv")),
        "--out",
        &s(&dir.join("id")),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let pose = &report["pose_error_deg"];
    let (crossed, imu) = (pose["crossed"].as_f64().unwrap(), pose["crossed_imu"].as_f64().unwrap());
    println!("pose error: crossed {crossed:.2}°, crossed + IMU {imu:.2}°; {}", report["crossed_imu"]);
    assert!(imu < crossed, "{crossed} {imu}");
    assert_eq!(report["crossed_imu"]["n"], report["total"]);
    let csv = std::fs::read_to_string(dir.join("id/identification.csv")).unwrap();
    assert!(csv.lines().next().unwrap().contains("imu_pose_error_deg"));
    // The pipeline for one new recording: recognition, identification, the IMU-corrected regressor, again.
    let motion = s3.join("S3/warmup/rep01/M2");
    let out = dir.join("pipeline");
    let o = dynid(&[
        "pipeline",
        "--db",
        &s(&db),
        "--model",
        "builtin:human",
        "--plates",
        &s(&motion.join("wrench.csv")),
        "--subject-mass",
        "60",
        "--subject-height",
        "1.65",
        "--imu-sensors",
        &s(&s3.join("imu_sensors.csv")),
        "--out",
        &s(&out),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["imu"]["replaced_joints"], 30, "{summary}");
    let id: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("identification_imu.json")).unwrap()).unwrap();
    assert_eq!(id["imu"]["replaced_joints"].as_array().unwrap().len(), 30);
    let joints = std::fs::read_to_string(out.join("imu_joints.csv")).unwrap();
    assert!(joints.starts_with("time,"), "{}", &joints[..80.min(joints.len())]);
    assert!(out.join("report/index.html").is_file());
    // A sensor without its recording in a query's directory is an error naming the file.
    let wrong = dir.join("wrong.csv");
    std::fs::write(&wrong, "name,frame,qw,qx,qy,qz,x,y,z\nnobody,waist,1,0,0,0,0,0,0\n").unwrap();
    let o = dynid(&[
        "eval",
        "identify",
        "--db",
        &s(&db),
        "--queries",
        &s(&s3.join("manifest.csv")),
        "--model",
        "builtin:human",
        "--truth",
        &s(&s3.join("S3.urdf")),
        "--imu-sensors",
        &s(&wrong),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("imu_nobody.csv"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_second_sensor_on_the_upper_arm_solves_the_6dof_arm() {
    // One palm IMU does not determine the 6-DOF arm (docs/imu.md, Table 6); the upper arm's sensor determines the
    // shoulder, and the palm relative to it the elbow, forearm rotation and wrist.
    let e = dynid::sim::imu_eval::evaluate_arm6_two_sensors(&ImuErrors::none(), "ideal", 20.0, 7).unwrap();
    println!("arm6, upper arm + palm, ideal: RMS {:.3?}°, max {:.2}°", e.rms_deg, e.max_deg);
    assert_eq!(e.joints.len(), 6);
    assert!(e.rms_deg.iter().all(|&r| r < 0.5) && e.max_deg < 2.0, "{:?} {}", e.rms_deg, e.max_deg);
}

/// Per massive body at sample `k`: the world orientation error (rad) of `q` against the truth's, split into its
/// vertical part (heading, unobservable from gravity) and its horizontal part (inclination).
fn start_errors(model: &Model, truth: &Trajectory, k: usize, q: &[f64]) -> Vec<(String, f64, f64)> {
    use dynid::model::{Workspace, forward_kinematics};
    let (mut wt, mut wq) = (Workspace::new(model), Workspace::new(model));
    forward_kinematics(model, &mut wt, &truth.q[k * truth.nq..(k + 1) * truth.nq]).unwrap();
    forward_kinematics(model, &mut wq, q).unwrap();
    (0..model.bodies().len())
        .filter(|&b| model.bodies()[b].inertia.is_some())
        .map(|b| {
            let v = (wq.body_poses[b].rotation * wt.body_poses[b].rotation.inverse()).scaled_axis();
            (model.bodies()[b].name.clone(), v.z.abs(), (v.x * v.x + v.y * v.y).sqrt())
        })
        .collect()
}

/// Another person's start pose: arms, legs and trunk inclined differently (and one thigh turned about the
/// vertical, which gravity cannot see).
fn other_start(model: &Model, q: &[f64]) -> Vec<f64> {
    let mut q = q.to_vec();
    for (joint, delta) in [
        ("l_shoulder_y", 0.35),
        ("r_shoulder_x", -0.3),
        ("l_elbow", 0.4),
        ("r_elbow", 0.25),
        ("l_hip_y", -0.2),
        ("r_knee", 0.15),
        ("lumbar_y", 0.1),
        ("neck_x", 0.2),
        ("l_hip_z", 0.15),
    ] {
        q[model.joints()[model.joint_id(joint).unwrap()].q_index] += delta;
    }
    q
}

#[test]
fn the_start_pose_is_turned_to_the_inclinations_the_sensors_measure() {
    use dynid::imu::body::{StartGravity, align_to_gravity, gravity_in_sensors};
    let model = builtin("human").unwrap();
    let (truth, placements, recordings) = record(&model, 2, &ImuErrors::consumer(), 3);
    let sensors: Vec<SensorPlacement> = placements.iter().map(sensor_placement).collect();
    let deg = |x: f64| x.to_degrees();
    // At rest (the 0.9 s of stance before the first motion) and in motion (the recordings cut 4 s later, the
    // arms swinging): the accelerometers' mean, and the offline orientation estimate at the first sample. Each
    // chain is turned to its parent sensor's measured inclination, so a segment's error is its sensor's less the
    // waist's: consumer accelerometers (8 mg bias, 1 % scale and cross-axis) are about a degree each.
    let k0 = (4.0 * RATE_HZ) as usize;
    let cut = |r: &ImuRecording| ImuRecording {
        time: r.time[k0..].to_vec(),
        gyro: r.gyro[k0..].to_vec(),
        acc: r.acc[k0..].to_vec(),
        mag: None,
    };
    let moving: Vec<ImuRecording> = recordings.iter().map(cut).collect();
    for (label, k, recs, source, tolerance_deg) in [
        ("at rest", 0, &recordings, StartGravity::Rest((0.0, 0.9)), 3.0),
        ("in motion", k0, &moving, StartGravity::Estimate, 4.0),
    ] {
        let q_true = &truth.q[k * truth.nq..(k + 1) * truth.nq];
        let start = other_start(&model, q_true);
        let up = gravity_in_sensors(&sensors, recs, source).unwrap();
        let aligned = align_to_gravity(&model, &sensors, &up, &start).unwrap();
        let before = start_errors(&model, &truth, k, &start);
        let after = start_errors(&model, &truth, k, &aligned.q);
        let worst =
            |e: &[(String, f64, f64)], i: usize| e.iter().map(|x| if i == 1 { x.1 } else { x.2 }).fold(0.0, f64::max);
        println!(
            "{label}: inclination worst {:.2}° → {:.2}°, heading worst {:.2}° → {:.2}°; {:?}",
            deg(worst(&before, 2)),
            deg(worst(&after, 2)),
            deg(worst(&before, 1)),
            deg(worst(&after, 1)),
            after.iter().map(|e| format!("{} {:.2}/{:.2}", e.0, deg(e.1), deg(e.2))).collect::<Vec<_>>()
        );
        assert!(deg(worst(&before, 2)) > 15.0);
        assert!(deg(worst(&after, 2)) < tolerance_deg, "{label}: {after:?}");
        // Gravity says nothing of the heading: the least-norm turn leaves it about where it was (the thigh's 8.6°).
        assert!(deg(worst(&after, 1)) < deg(worst(&before, 1)) + 1.0, "{label}: {before:?} {after:?}");
        assert!(aligned.chains.iter().all(|c| c.after_rad <= c.before_rad + 1e-12));
    }
    // The IK from the aligned start against the IK from the other start, over the whole recording.
    let start = other_start(&model, &truth.q[..truth.nq]);
    let options = IkOptions { rest_window: Some((0.0, 0.9)), ..options() };
    let up = gravity_in_sensors(&sensors, &recordings, StartGravity::Rest((0.0, 0.9))).unwrap();
    let aligned = align_to_gravity(&model, &sensors, &up, &start).unwrap();
    let rms = |q0: &[f64]| {
        let out = body_ik(&model, &sensors, &recordings, q0, &options).unwrap();
        let e = body_errors_deg(&model, &truth, &out.series);
        (e.iter().map(|e| e.1 * e.1).sum::<f64>() / e.len() as f64).sqrt()
    };
    let (from_other, from_aligned) = (rms(&start), rms(&aligned.q));
    println!(
        "segment orientation RMS over the motion: from the other start {from_other:.2}°, aligned {from_aligned:.2}°"
    );
    assert!(from_aligned < 0.7 * from_other, "{from_other} {from_aligned}");
    // Bad input: a window without samples, a sensor that is not at rest, gravity directions that do not match.
    let err = gravity_in_sensors(&sensors, &recordings, StartGravity::Rest((50.0, 51.0))).unwrap_err().to_string();
    assert!(err.contains("holds no sample") && err.contains(&sensors[0].name), "{err}");
    let mut shaken = recordings.clone();
    for a in shaken[3].acc.iter_mut().take(60) {
        *a = [0.0, 0.0, 30.0];
    }
    let err = gravity_in_sensors(&sensors, &shaken, StartGravity::Rest((0.0, 0.9))).unwrap_err().to_string();
    assert!(err.contains(&sensors[3].name) && err.contains("at rest reads"), "{err}");
    let err = align_to_gravity(&model, &sensors, &up[..3], &start).unwrap_err().to_string();
    assert!(err.contains("gravity directions"), "{err}");
}

#[test]
fn the_borrowed_feet_are_where_the_database_subject_had_them() {
    use dynid::recognition::identify::{database_frame_poses_at, frame_poses_at, reroot_on_feet};
    // S1's motion (1.72 m) read into a taller subject (1.80 m) at S1's base: the subject's feet are through the
    // floor; the database model's are on it, and re-rooting on them puts the subject's there.
    let database = Model::load("builtin:human:mass=70,height=1.72,sex=male", &Default::default()).unwrap();
    let subject = Model::load("builtin:human:mass=75,height=1.80,sex=male", &Default::default()).unwrap();
    let specs: Vec<_> = series("taisou1").unwrap().into_iter().take(1).collect();
    let (motion, _) = generate_series(&database, &specs, &[Variation::nominal()], 100.0).unwrap();
    let feet = ["l_sole", "r_sole"];
    let on_floor = frame_poses_at(&database, &motion, 0, &feet).unwrap();
    let borrowed = frame_poses_at(&subject, &motion, 0, &feet).unwrap();
    let reference = database_frame_poses_at(&database, &subject, &motion, 0, &feet).unwrap();
    for f in 0..2 {
        assert!((reference[f].translation.vector - on_floor[f].translation.vector).norm() < 1e-12);
        assert!(reference[f].rotation.angle_to(&on_floor[f].rotation) < 1e-12);
        let sunk = on_floor[f].translation.z - borrowed[f].translation.z;
        assert!(sunk > 0.02, "the taller subject's feet should be through the floor: {sunk}");
    }
    let mut t = motion.clone();
    reroot_on_feet(&subject, &mut t, &feet, &reference).unwrap();
    let after = frame_poses_at(&subject, &t, 0, &feet).unwrap();
    for f in 0..2 {
        assert!((after[f].translation.z - on_floor[f].translation.z).abs() < 1e-3, "{after:?} {on_floor:?}");
    }
    // A database model with a joint the subject's model lacks.
    let arm = builtin("arm3").unwrap();
    let err = database_frame_poses_at(&arm, &subject, &motion, 0, &feet).unwrap_err().to_string();
    assert!(err.contains("database's model"), "{err}");
}

#[test]
fn planted_feet_hold_a_drifting_legs_orientation() {
    use dynid::model::{Workspace, forward_kinematics, frame_pose};
    use dynid::recognition::identify::pin_planted_feet;
    // The true motion keeps both soles flat on the plates. Leg joints that drift as IMU joints do (the hip's
    // rotation and the ankle's, by 0.5 and 0.3 °/s) turn the feet; holding the feet takes the drift out of the
    // legs, and the velocities and accelerations follow the new angles.
    let model = builtin("human").unwrap();
    let specs: Vec<_> = series("taisou1").unwrap().into_iter().take(1).collect();
    let (truth, _) = generate_series(&model, &specs, &[Variation::nominal()], 100.0).unwrap();
    let feet = ["l_sole", "r_sole"];
    let mut drifted = truth.clone();
    let (nq, nv) = (truth.nq, truth.nv);
    for (joint, rate) in [("l_hip_z", 0.5f64), ("r_ankle_x", -0.3), ("r_hip_x", 0.2)] {
        let j = &model.joints()[model.joint_id(joint).unwrap()];
        for k in 0..truth.len() {
            let t = truth.time[k] - truth.time[0];
            drifted.q[k * nq + j.q_index] += rate.to_radians() * t;
            drifted.v[k * nv + j.v_index] += rate.to_radians();
        }
    }
    let foot_error = |t: &Trajectory| {
        let (mut wt, mut wd) = (Workspace::new(&model), Workspace::new(&model));
        let mut worst = 0.0f64;
        for k in 0..t.len() {
            forward_kinematics(&model, &mut wt, &truth.q[k * nq..(k + 1) * nq]).unwrap();
            forward_kinematics(&model, &mut wd, &t.q[k * nq..(k + 1) * nq]).unwrap();
            for f in feet {
                let id = model.frame_id(f).unwrap();
                let (a, b) = (frame_pose(&model, &wt, id).unwrap(), frame_pose(&model, &wd, id).unwrap());
                worst = worst.max(a.rotation.angle_to(&b.rotation));
            }
        }
        worst.to_degrees()
    };
    let before = foot_error(&drifted);
    let mut pinned = drifted.clone();
    let largest = pin_planted_feet(&model, &mut pinned, &feet).unwrap();
    let after = foot_error(&pinned);
    // The legs' joints against the truth, and the velocities against differences of the new angles.
    let leg_error = |t: &Trajectory| {
        let mut worst = 0.0f64;
        for j in model.joints().iter().filter(|j| j.name.contains("hip") || j.name.contains("ankle")) {
            for k in 0..t.len() {
                worst = worst.max((t.q[k * nq + j.q_index] - truth.q[k * nq + j.q_index]).abs());
            }
        }
        worst.to_degrees()
    };
    let dt = truth.time[1] - truth.time[0];
    let mut rate_misfit = 0.0f64;
    let hip = model.joints()[model.joint_id("l_hip_z").unwrap()].clone();
    for k in 1..truth.len() - 1 {
        let fd = (pinned.q[(k + 1) * nq + hip.q_index] - pinned.q[(k - 1) * nq + hip.q_index]) / (2.0 * dt);
        let truth_fd = (truth.q[(k + 1) * nq + hip.q_index] - truth.q[(k - 1) * nq + hip.q_index]) / (2.0 * dt);
        // The change's rate is added to the drifted velocity: compare what was added with the angles' change.
        rate_misfit =
            rate_misfit.max(((pinned.v[k * nv + hip.v_index] - truth.v[k * nv + hip.v_index]) - (fd - truth_fd)).abs());
    }
    println!(
        "feet held: foot orientation worst {before:.2}° → {after:.2e}°, leg joints worst {:.2}° → {:.2}° (largest change \
         {:.2}°), velocity vs the angles' differences {rate_misfit:.1e} rad/s",
        leg_error(&drifted),
        leg_error(&pinned),
        largest.to_degrees()
    );
    assert!(before > 3.0, "{before}");
    assert!(after < 1e-6, "{after}");
    // Three constraints on a leg's six joints: the least-norm change splits the correction between the joints
    // that turn the foot the same way (measured: the worst joint error halves, 5.0° → 2.5°).
    assert!(leg_error(&pinned) < 0.6 * leg_error(&drifted), "{} {}", leg_error(&drifted), leg_error(&pinned));
    assert!(rate_misfit < 1e-6, "{rate_misfit}");
    // Bad input: a fixed-base model; a foot on the root body.
    let arm = builtin("arm3").unwrap();
    let mut t = Trajectory::new(&arm);
    let z = vec![0.0; arm.nq()];
    t.push(0.0, &z, &z, &z).unwrap();
    t.push(0.01, &z, &z, &z).unwrap();
    let err = pin_planted_feet(&arm, &mut t, &["arm_end"]).unwrap_err().to_string();
    assert!(err.contains("floating base"), "{err}");
    let err = pin_planted_feet(&model, &mut pinned.clone(), &["pelvis"]).unwrap_err().to_string();
    assert!(err.contains("root body"), "{err}");
}

#[test]
fn a_foot_that_turns_is_told_from_one_that_stands() {
    use dynid::recognition::identify::{FOOT_TURNING_RAD_S, foot_turned};
    // A consumer gyroscope on a foot flat on the plates (0.01 rad/s bias, 1.4e-3 noise), then the same with a heel
    // raise (1 rad/s) over 20 % of the recording, then with one 2 % spike (a knock on the plate).
    let mut rng = SimRng::new(4);
    let n = 600;
    let still = ImuRecording {
        time: (0..n).map(|k| k as f64 / 60.0).collect(),
        gyro: (0..n)
            .map(|_| [0.01 + 1.4e-3 * rng.normal(), -0.008 + 1.4e-3 * rng.normal(), 1.4e-3 * rng.normal()])
            .collect(),
        acc: vec![[0.0, 0.0, 9.81]; n],
        mag: None,
    };
    assert!(!foot_turned(&still));
    let mut raise = still.clone();
    for g in &mut raise.gyro[200..320] {
        g[1] += 1.0;
    }
    assert!(foot_turned(&raise));
    let mut knock = still.clone();
    for g in &mut knock.gyro[300..312] {
        g[0] += 5.0 * FOOT_TURNING_RAD_S;
    }
    assert!(!foot_turned(&knock));
}
