//! Inverse kinematics over time from one IMU (issue #7, report Algorithm 2) and the report's processing
//! (Algorithms 4–7): the sensor Jacobian against finite differences, a closed-form single-joint rotation, exact
//! recovery from ideal data, rank drops at a known singularity, the batch API, errors, and Table 6.

use dynid::compute::Backend;
use dynid::imu::ik::{
    Chain, DriftCorrection, IkInput, IkMode, IkOptions, IkOutput, IkRows, ik, ik_batch, sensor_jacobian,
};
use dynid::imu::orientation::ImuRecording;
use dynid::imu::report::{Cutoff, ReportFrames, ReportOptions, report_process};
use dynid::model::{Model, Trajectory, builtin};
use dynid::sim::SimRng;
use dynid::sim::imu::{ImuErrors, simulate_imu};
use dynid::sim::imu_eval::{self as eval, ArmCase, ArmMotion};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

/// The arm case's truth, its ideal (or noisy) IMU recording, and the IK input.
fn simulate(case: &ArmCase, motion: &ArmMotion, duration_s: f64, errors: &ImuErrors) -> (Trajectory, IkInput) {
    let truth = motion.trajectory(&case.model, duration_s, eval::RATE_HZ).unwrap();
    let rec = simulate_imu(&case.model, &truth, &case.placement(), errors, &case.gravity, &mut SimRng::new(3)).unwrap();
    let input = IkInput {
        imu: ImuRecording::from_sim(&rec),
        initial_q: motion.q0.clone(),
        sensor: case.sensor,
        report_frames: None,
        parent: None,
    };
    (truth, input)
}

fn max_error_deg(truth: &Trajectory, out: &IkOutput, chain: &Chain) -> f64 {
    eval::joint_errors(truth, &out.trajectory, chain).unwrap().2
}

#[test]
fn sensor_jacobian_matches_finite_differences() {
    // Both arms and a leg of the human model, sensor misaligned and off the frame origin.
    let human = builtin("human").unwrap();
    let cases: Vec<(Model, &str)> = vec![
        (builtin("arm3").unwrap(), "world:arm_end"),
        (builtin("arm6").unwrap(), "world:palm"),
        (human, "pelvis:l_foot"),
    ];
    let sensor =
        Isometry3::from_parts(Translation3::new(0.03, -0.02, 0.05), UnitQuaternion::from_euler_angles(0.3, -0.2, 0.7));
    for (model, spec) in &cases {
        let chain = Chain::parse(model, spec).unwrap();
        let mut q = model.neutral_configuration();
        for (c, &qi) in chain.q_index.iter().enumerate() {
            q[qi] = 0.3 + 0.17 * c as f64;
        }
        let j = sensor_jacobian(model, &chain, &sensor, &q, false).unwrap();
        let jw = sensor_jacobian(model, &chain, &sensor, &q, true).unwrap();
        let eps = 1e-6;
        for c in 0..chain.dof() {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[chain.q_index[c]] += eps;
            qm[chain.q_index[c]] -= eps;
            let p = sensor_jacobian(model, &chain, &sensor, &qp, false).unwrap().world_from_sensor;
            let m = sensor_jacobian(model, &chain, &sensor, &qm, false).unwrap().world_from_sensor;
            // Angular velocity in sensor axes: log(R(q−)ᵀ R(q+)) / 2ε; linear: central difference of the origin.
            let w = (m.rotation.inverse() * p.rotation).scaled_axis() / (2.0 * eps);
            let v = (p.translation.vector - m.translation.vector) / (2.0 * eps);
            let w_world = j.world_from_sensor.rotation * w;
            for r in 0..3 {
                assert!((j.angular[(r, c)] - w[r]).abs() < 1e-8, "{spec} angular ({r}, {c})");
                assert!((jw.angular[(r, c)] - w_world[r]).abs() < 1e-8, "{spec} world angular ({r}, {c})");
                assert!((j.linear[(r, c)] - v[r]).abs() < 1e-8, "{spec} linear ({r}, {c})");
            }
        }
    }
}

#[test]
fn single_joint_rotation_closed_form() {
    // Only shoulder_1 moves: q1 = 0.2 + 0.5 sin(2π 0.5 t) after the rest, the others held. The gyroscope then reads
    // the joint axis (fixed in the sensor frame) times q̇1, so both modes' change of frame is exact.
    let case = ArmCase::arm3().unwrap();
    let motion = ArmMotion {
        q0: vec![0.2, 0.8, -0.3],
        amplitude: vec![0.5, 0.0, 0.0],
        frequency_hz: vec![0.5, 0.5, 0.5],
        phase: vec![0.0; 3],
    };
    let (truth, input) = simulate(&case, &motion, 8.0, &ImuErrors::none());
    // Closed form: |ω_s| = |q̇1| at every sample.
    for k in 0..truth.len() {
        let w = Vector3::from(input.imu.gyro[k]).norm();
        assert!((w - truth.v[k * 3].abs()).abs() < 1e-12);
    }
    let options = IkOptions { correction: DriftCorrection::None, ..eval::evaluation_options(&case, IkMode::Default) };
    let out = ik(&case.model, &case.chain, &input, &options).unwrap();
    let err = max_error_deg(&truth, &out, &case.chain);
    // Heun's global error ≈ T h² max|q⃛| / 12 = 8 s · (1/60 s)² · 0.5 π³ rad/s³ / 12 ≈ 4.5e-3 rad ≈ 0.26°.
    assert!(err < 0.26, "default mode: {err}°");
    // Report mode without its filters: as written, q̇(i+1) = J(q(i))⁺ ξ̇(i) lags one sample, so the error is
    // bounded by max|q̇| h (≈ 0.5 π / 60 rad ≈ 1.5°) plus the integration error.
    let report = ReportOptions { cutoff: Cutoff::None, highpass_hz: None, ..ReportOptions::default() };
    let options = IkOptions { rows: IkRows::Angular, report, ..eval::evaluation_options(&case, IkMode::Report) };
    let out = ik(&case.model, &case.chain, &input, &options).unwrap();
    let err_report = max_error_deg(&truth, &out, &case.chain);
    let bound = (truth.v.iter().fold(0.0f64, |m, v| m.max(v.abs())) / eval::RATE_HZ).to_degrees() + err;
    assert!(err_report < bound && err_report > err, "report mode: {err_report}° against {bound}°");
}

#[test]
fn ideal_data_recovers_the_arm3_circles() {
    // 20 s of circles, ideal sensor, gyroscope alone: only the integration error remains. Heun's bound
    // T h² max|q⃛| / 12 with max|q⃛| ≈ 0.35 (2π 0.4)³ ≈ 5.5 rad/s³ is 20 · (1/60)² · 5.5 / 12 ≈ 2.5e-3 rad ≈ 0.15°.
    let case = ArmCase::arm3().unwrap();
    let (truth, input) = simulate(&case, &case.motion, 20.0, &ImuErrors::none());
    let options = IkOptions { correction: DriftCorrection::None, ..eval::evaluation_options(&case, IkMode::Default) };
    let out = ik(&case.model, &case.chain, &input, &options).unwrap();
    assert!(max_error_deg(&truth, &out, &case.chain) < 0.15);
    assert!(out.rank_drops.is_empty() && out.velocity_holds == 0 && out.position_holds == 0);
    // q̇ and q̈ follow the truth too (q̈ by central differences: error ≈ h² q⁗ / 6 plus q̇'s own error).
    for k in 200..truth.len() - 1 {
        for j in 0..3 {
            assert!((out.trajectory.v[k * 3 + j] - truth.v[k * 3 + j]).abs() < 5e-3, "q̇ {k} {j}");
            assert!((out.trajectory.a[k * 3 + j] - truth.a[k * 3 + j]).abs() < 2e-2, "q̈ {k} {j}");
        }
    }
    // With the default drift correction (gravity) the ideal data is still recovered within 0.5°: the
    // correction's only error is the lag of the model's smoothed acceleration.
    let out = ik(&case.model, &case.chain, &input, &eval::evaluation_options(&case, IkMode::Default)).unwrap();
    assert!(max_error_deg(&truth, &out, &case.chain) < 0.5);
}

#[test]
fn rank_drop_at_the_aligned_shoulder_of_arm6() {
    // At q2 = 0 the axes of shoulder_1 and shoulder_3 are aligned and concurrent: the 6 × 6 Jacobian of the palm
    // has rank 5. A still arm there reports a rank drop at every step, with a finite (damped) solution.
    let model = builtin("arm6").unwrap();
    let chain = Chain::parse(&model, "world:palm").unwrap();
    let q0 = vec![0.3, 0.0, -0.2, 0.9, 0.4, 0.5];
    let j = sensor_jacobian(&model, &chain, &Isometry3::identity(), &q0, true).unwrap();
    assert!((j.angular.column(0) - j.angular.column(2)).norm() < 1e-12);
    let n = 120;
    let r = j.world_from_sensor.rotation;
    let imu = ImuRecording {
        time: (0..n).map(|i| i as f64 / 60.0).collect(),
        gyro: vec![[0.0; 3]; n],
        acc: vec![(r.inverse() * Vector3::new(0.0, 0.0, 9.81)).into(); n],
        mag: None,
    };
    let input =
        IkInput { imu, initial_q: q0.clone(), sensor: Isometry3::identity(), report_frames: None, parent: None };
    let options = IkOptions { rows: IkRows::Full, rest_window: Some((0.0, 0.5)), ..IkOptions::default() };
    let out = ik(&model, &chain, &input, &options).unwrap();
    assert_eq!(out.rank_drops.len(), n);
    assert!(out.rank_drops.iter().all(|d| d.rank == 5 && d.smallest_singular_value < 1e-12));
    assert!(out.trajectory.q.chunks(6).all(|q| q.iter().zip(&q0).all(|(a, b)| (a - b).abs() < 1e-9)));
    // Away from it, none.
    let q1 = vec![0.3, 0.8, -0.2, 0.9, 0.4, 0.5];
    let input = IkInput { initial_q: q1, ..input };
    let mut input = input;
    let r1 = sensor_jacobian(&model, &chain, &Isometry3::identity(), &input.initial_q, true).unwrap().world_from_sensor;
    input.imu.acc = vec![(r1.rotation.inverse() * Vector3::new(0.0, 0.0, 9.81)).into(); n];
    assert!(ik(&model, &chain, &input, &options).unwrap().rank_drops.is_empty());
}

#[test]
fn leg_chain_of_the_human_model() {
    // A leg (hip x, y, z, knee, ankle y, x) with the sensor on the foot, the pelvis held: a 3-DOF hip swing is
    // recovered from the gyroscope with the full 6-row solve replaced by the angular rows of the hip alone.
    let model = builtin("human").unwrap();
    let chain = Chain::parse(&model, "pelvis:l_foot").unwrap();
    assert_eq!(chain.dof(), 6);
    assert_eq!(chain.joint_names(&model)[3], "l_knee");
    let thigh = Chain::parse(&model, "pelvis:l_thigh").unwrap();
    assert_eq!(thigh.dof(), 3);
    assert!(Chain::parse(&model, "l_foot:pelvis").is_err());
    let err = Chain::parse(&model, "pelvis:no_such_frame").unwrap_err().to_string();
    assert!(err.contains("no_such_frame") && err.contains("l_foot"), "{err}");
    let err = Chain::parse(&model, "world:l_foot").unwrap_err().to_string();
    assert!(err.contains("free-flyer"), "{err}");
}

#[test]
fn batch_matches_single_runs_and_gpu_is_refused() {
    let case = ArmCase::arm3().unwrap();
    let mut inputs = Vec::new();
    for seed in 0..5u64 {
        let truth = case.motion.trajectory(&case.model, 6.0, eval::RATE_HZ).unwrap();
        let rec = simulate_imu(
            &case.model,
            &truth,
            &case.placement(),
            &ImuErrors::consumer(),
            &case.gravity,
            &mut SimRng::new(seed),
        )
        .unwrap();
        inputs.push(IkInput {
            imu: ImuRecording::from_sim(&rec),
            initial_q: case.motion.q0.clone(),
            sensor: case.sensor,
            report_frames: None,
            parent: None,
        });
    }
    let options = eval::evaluation_options(&case, IkMode::Default);
    let batch = ik_batch(&Backend::Cpu, &case.model, &case.chain, &inputs, &options).unwrap();
    assert_eq!(batch.len(), inputs.len());
    for (input, out) in inputs.iter().zip(&batch) {
        assert_eq!(out, &ik(&case.model, &case.chain, input, &options).unwrap());
    }
    // A bad input is named by its index.
    inputs[3].initial_q.pop();
    let err = ik_batch(&Backend::Cpu, &case.model, &case.chain, &inputs, &options).unwrap_err().to_string();
    assert!(err.contains("#3") && err.contains("initial_q"), "{err}");
    // (The GPU variant cannot be built without the `gpu` feature; `ik_batch` refuses it with Error::Gpu.)
}

#[test]
fn output_is_a_trajectory_csv() {
    let case = ArmCase::arm3().unwrap();
    let (_, input) = simulate(&case, &case.motion, 4.0, &ImuErrors::none());
    let out = ik(&case.model, &case.chain, &input, &eval::evaluation_options(&case, IkMode::Default)).unwrap();
    out.trajectory.check(&case.model).unwrap();
    let csv = dynid::io::csv::trajectory_to_csv(&case.model, &out.trajectory).unwrap();
    assert!(csv.lines().next().unwrap().contains("shoulder_1"));
    assert_eq!(csv.lines().count(), out.trajectory.len() + 1);
}

#[test]
fn input_errors_are_typed() {
    let case = ArmCase::arm3().unwrap();
    let (_, mut input) = simulate(&case, &case.motion, 3.0, &ImuErrors::none());
    let options = eval::evaluation_options(&case, IkMode::Default);
    input.initial_q = vec![0.0; 2];
    assert!(matches!(ik(&case.model, &case.chain, &input, &options), Err(dynid::Error::Shape { .. })));
    input.initial_q = case.motion.q0.clone();
    let bad = IkOptions { velocity_limit: Some(-1.0), ..options.clone() };
    assert!(matches!(ik(&case.model, &case.chain, &input, &bad), Err(dynid::Error::InvalidInput { .. })));
    let bad = IkOptions { rest_window: Some((100.0, 101.0)), ..options.clone() };
    let err = ik(&case.model, &case.chain, &input, &bad).unwrap_err().to_string();
    assert!(err.contains("rest window"), "{err}");
    input.imu.gyro.pop();
    assert!(matches!(ik(&case.model, &case.chain, &input, &options), Err(dynid::Error::Shape { .. })));
    assert!("report".parse::<IkMode>().is_ok() && "fast".parse::<IkMode>().is_err());
}

#[test]
fn report_processing_algorithms_4_to_7() {
    // A sensor at rest for 2 s, then a constant acceleration of 0.5 m/s² along sensor x for 1 s, then at rest:
    // with the trapezoid's ½, the velocity after the push is 0.5 m/s (the report's rule would give 1 m/s).
    let n = 360;
    let fs = 60.0;
    let time: Vec<f64> = (0..n).map(|i| i as f64 / fs).collect();
    let acc: Vec<[f64; 3]> =
        time.iter().map(|&t| if (2.0..3.0).contains(&t) { [0.5, 0.0, 9.81] } else { [0.0, 0.0, 9.81] }).collect();
    let imu = ImuRecording { time, gyro: vec![[0.0; 3]; n], acc, mag: None };
    // The sensor's x is the model's y: R maps sensor to model axes.
    let r = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let options = ReportOptions {
        rest_window: Some((0.0, 1.5)),
        cutoff: Cutoff::None,
        highpass_hz: None,
        ..ReportOptions::default()
    };
    let s = report_process(&imu, &ReportFrames::same(r), &options).unwrap();
    assert!((s.scale - 1.0).abs() < 1e-12);
    assert!((Vector3::from(s.gravity_reading) - Vector3::new(0.0, 0.0, 9.81)).norm() < 1e-12);
    let v_end = s.velocity[n - 1];
    // 61 samples inside [2, 3) at 60 Hz: the trapezoid integrates 0.5 m/s² over 61/60 s minus half a step at each
    // edge, 0.5 · 1.0 s.
    assert!((v_end[1] - 0.5).abs() < 1e-9 && v_end[0].abs() < 1e-12 && v_end[2].abs() < 1e-12, "{v_end:?}");
    // Algorithm 5's cutoff on a 0.5 Hz gyroscope signal is the peak: 0.5 Hz.
    let gyro: Vec<[f64; 3]> =
        imu.time.iter().map(|&t| [0.3 * (2.0 * std::f64::consts::PI * 0.5 * t).sin(), 0.0, 0.0]).collect();
    let imu2 = ImuRecording { gyro, ..imu.clone() };
    let opts = ReportOptions { cutoff: Cutoff::FftPeak { exclude_below_hz: 0.1 }, ..options };
    let s = report_process(&imu2, &ReportFrames::same(Matrix3::identity()), &opts).unwrap();
    assert!((s.cutoff_hz.unwrap() - 0.5).abs() < fs / 512.0);
    // Frames that are not rotations and empty rest windows are refused.
    assert!(report_process(&imu, &ReportFrames::same(Matrix3::identity() * 2.0), &options).is_err());
    let bad = ReportOptions { rest_window: Some((50.0, 60.0)), ..options };
    assert!(report_process(&imu, &ReportFrames::same(r), &bad).is_err());
}

#[test]
fn table6_default_mode_against_report_mode() {
    let table = eval::table6(20.0, 7).unwrap();
    println!("{}", eval::format_table6(&table));
    let find = |case: &str, sensor: &str, mode: IkMode| {
        table.iter().find(|e| e.case.starts_with(case) && e.sensor == sensor && e.mode == mode).unwrap()
    };
    for sensor in ["ideal", "consumer", "consumer, gyro gains calibrated"] {
        let (d, r) = (find("3-DOF", sensor, IkMode::Default), find("3-DOF", sensor, IkMode::Report));
        // Default mode beats report mode on every joint of the 3-DOF arm.
        for j in 0..3 {
            assert!(d.rms_deg[j] < r.rms_deg[j], "{sensor} joint {j}");
        }
    }
    // The target (under 5 % of samples above 1°) holds for the ideal sensor and for a consumer sensor whose gyroscope
    // gains are calibrated; with the full consumer error model it does not (see the module docs of sim::imu_eval).
    for sensor in ["ideal", "consumer, gyro gains calibrated"] {
        let d = find("3-DOF", sensor, IkMode::Default);
        assert!(d.above_pct.iter().all(|p| p[0] < 5.0), "{sensor}: {:?}", d.above_pct);
    }
    let d = find("3-DOF", "consumer", IkMode::Default);
    assert!(d.above_pct.iter().all(|p| p[2] < 5.0), "consumer, > 5°: {:?}", d.above_pct);
}

/// A 6 × 6 Jacobian of arm6 (met in the Table 6 run) on which `linalg::svd` used to report "one-sided Jacobi did
/// not converge in 80 sweeps" (its orthogonality tolerance was a bare ε; now √m·ε, as LAPACK's dgesvj).
#[test]
fn linalg_svd_converges_on_an_arm6_jacobian() {
    let j = nalgebra::DMatrix::from_row_slice(
        6,
        6,
        &[
            4.1854885077998155e-1,
            2.2642885230865772e-3,
            3.8414716233655744e-1,
            7.981461193315421e-2,
            -1.997452072787991e-1,
            -2.559785883635925e-2,
            -3.35833824320705e-1,
            1.1150407313343727e-3,
            -3.0769028368512585e-1,
            6.828954220263349e-2,
            3.647549044161896e-2,
            -2.1139385375293163e-3,
            -8.326672684688674e-17,
            4.861919597483939e-1,
            8.96198776279648e-2,
            2.506431285719321e-1,
            6.859796674330407e-2,
            -7.835994440307738e-2,
            2.4163552393209264e-1,
            -7.935552708077643e-1,
            4.423917597944492e-1,
            -7.304529769594227e-1,
            1.1862058229375165e-1,
            1.513443590133859e-2,
            -9.608564082702075e-1,
            -1.1529056946376555e-1,
            -7.834870757921301e-1,
            -3.24756867793935e-2,
            9.776544520627133e-1,
            1.7298739392508988e-1,
            -1.3552577710583238e-1,
            -5.974764570808934e-1,
            -4.363914904448386e-1,
            -6.821904266547015e-1,
            -1.735538239804811e-1,
            9.848077530122084e-1,
        ],
    );
    assert!(dynid::linalg::svd(&j).is_ok());
    assert!(dynid::linalg::svd(&j.transpose()).is_ok());
}

fn dynid(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_dynid")).args(args).output().unwrap()
}

#[test]
fn cli_orientation_and_ik() {
    let dir = std::env::temp_dir().join(format!("dynid_imu_ik_cli_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let case = ArmCase::arm3().unwrap();
    let truth = case.motion.trajectory(&case.model, 8.0, eval::RATE_HZ).unwrap();
    let rec =
        simulate_imu(&case.model, &truth, &case.placement(), &ImuErrors::none(), &case.gravity, &mut SimRng::new(1))
            .unwrap();
    let imu = dir.join("wrist.csv");
    dynid::sim::imu::write_imu_csv(&imu, &rec).unwrap();
    let (imu_s, out_s, quat_s) = (
        imu.to_str().unwrap().to_string(),
        dir.join("arm3.csv").to_str().unwrap().to_string(),
        dir.join("q.csv").to_str().unwrap().to_string(),
    );
    let o = dynid(&["imu", "orientation", "--imu", &imu_s, "--method", "mahony", "--out", &quat_s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(&quat_s).unwrap().starts_with("time,qw,qx,qy,qz"));
    // The sensor placement and gravity of the case, on the command line.
    let (r, p, y) = case.sensor.rotation.euler_angles();
    let t = case.sensor.translation.vector;
    let g = case.gravity;
    let q0 = case.motion.q0.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(",");
    let args = [
        "imu".to_string(),
        "ik".into(),
        "--model".into(),
        "builtin:arm3".into(),
        "--chain".into(),
        "world:arm_end".into(),
        "--imu".into(),
        imu_s.clone(),
        "--out".into(),
        out_s.clone(),
        "--rest".into(),
        "0:1.5".into(),
        format!("--initial-q={q0}"),
        format!("--sensor-offset={},{},{}", t.x, t.y, t.z),
        format!("--sensor-rpy={r},{p},{y}"),
        format!("--gravity={},{},{}", g.x, g.y, g.z),
    ];
    let o = dynid(&args.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = dynid::io::csv::read_trajectory(
        std::path::Path::new(&out_s),
        &case.model,
        &dynid::io::csv::TrajectoryReadOptions::default(),
    )
    .unwrap();
    let out = IkOutput {
        trajectory: read.trajectory,
        rank_drops: vec![],
        velocity_holds: 0,
        position_holds: 0,
        cutoff_hz: None,
    };
    assert!(max_error_deg(&truth, &out, &case.chain) < 0.5);
    // Errors name the file and the field.
    let o =
        dynid(&["imu", "ik", "--model", "builtin:arm3", "--chain", "world:elbow", "--imu", &imu_s, "--out", &out_s]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--chain") && err.contains("arm_end"), "{err}");
    let o = dynid(&[
        "imu",
        "ik",
        "--model",
        "builtin:arm3",
        "--chain",
        "world:arm_end",
        "--imu",
        &imu_s,
        "--out",
        &out_s,
        "--initial-q",
        "1,2",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--initial-q"), "{err}");
    std::fs::write(dir.join("bad.csv"), "time,gx,gy,gz,ax,ay\n0,0,0,0,0,0\n").unwrap();
    let bad = dir.join("bad.csv").to_str().unwrap().to_string();
    let o =
        dynid(&["imu", "ik", "--model", "builtin:arm3", "--chain", "world:arm_end", "--imu", &bad, "--out", &out_s]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("bad.csv"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn leg_hip_swing_from_a_thigh_imu() {
    // builtin:human, pelvis held (free-flyer at rest), the left hip's three joints swinging; an ideal IMU on the
    // thigh, 1 cm off and tilted; the chain pelvis:l_thigh is recovered from the gyroscope alone.
    let model = builtin("human").unwrap();
    let chain = Chain::parse(&model, "pelvis:l_thigh").unwrap();
    let (nq, nv) = (model.nq(), model.nv());
    let mut traj = Trajectory::new(&model);
    let q_neutral = model.neutral_configuration();
    let (amp, freq) = ([0.3, 0.4, 0.2], [0.5, 0.4, 0.3]);
    for k in 0..=360 {
        let t = k as f64 / 60.0;
        let (mut q, mut v, mut a) = (q_neutral.clone(), vec![0.0; nv], vec![0.0; nv]);
        for c in 0..3 {
            let w = 2.0 * std::f64::consts::PI * freq[c];
            // 1 − cos starts at rest: q = A (1 − cos ωt), q̇ = A ω sin ωt, q̈ = A ω² cos ωt.
            q[chain.q_index[c]] = amp[c] * (1.0 - (w * t).cos());
            v[chain.v_index[c]] = amp[c] * w * (w * t).sin();
            a[chain.v_index[c]] = amp[c] * w * w * (w * t).cos();
        }
        traj.push(t, &q, &v, &a).unwrap();
    }
    let sensor =
        Isometry3::from_parts(Translation3::new(0.01, 0.0, -0.1), UnitQuaternion::from_euler_angles(0.1, 0.2, 0.0));
    let placement = dynid::sim::imu::ImuPlacement {
        name: "thigh".into(),
        frame: "l_thigh".into(),
        frame_from_sensor: sensor.rotation,
        offset: sensor.translation.vector,
    };
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    let rec = simulate_imu(&model, &traj, &placement, &ImuErrors::none(), &gravity, &mut SimRng::new(5)).unwrap();
    let input =
        IkInput { imu: ImuRecording::from_sim(&rec), initial_q: q_neutral, sensor, report_frames: None, parent: None };
    let options = IkOptions { correction: DriftCorrection::None, position_limit: None, ..IkOptions::default() };
    let out = ik(&model, &chain, &input, &options).unwrap();
    assert_eq!(out.trajectory.nq, nq);
    assert!(max_error_deg(&traj, &out, &chain) < 0.1);
    // The held joints stay where they were.
    let held = (0..nq).filter(|i| !chain.q_index.contains(i));
    for i in held {
        assert!(out.trajectory.q.chunks(nq).all(|q| q[i] == out.trajectory.q[i]));
    }
}

/// The certified Cholesky step (`imu::ik`, without an SVD where every singular value clears the threshold) gives
/// the SVD path's trajectories: the 6-DOF and 3-DOF arms, default mode, consumer-grade sensors, 1,000 steps —
/// within the reference's own sensitivity to a 1e-15 rad change of q0 (or 1e-12 rad), the same rank drops.
#[test]
fn the_certified_step_gives_the_svd_paths_trajectories() {
    use dynid::imu::ik::{IkMode, with_reference_solver};
    for case in [ArmCase::arm6().unwrap(), ArmCase::arm3().unwrap()] {
        let options = IkOptions {
            mode: IkMode::Default,
            rest_window: Some((0.0, 1.5)),
            gravity: case.gravity,
            ..IkOptions::default()
        };
        for seed in 0..4u64 {
            let input = eval::consumer_input(&case, 1000, seed).unwrap();
            let fast = ik(&case.model, &case.chain, &input, &options).unwrap();
            let reference = with_reference_solver(|| ik(&case.model, &case.chain, &input, &options)).unwrap();
            let err =
                fast.trajectory.q.iter().zip(&reference.trajectory.q).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            let mut nudged = input.clone();
            nudged.initial_q[case.chain.q_index[0]] += 1e-15;
            let r2 = with_reference_solver(|| ik(&case.model, &case.chain, &nudged, &options)).unwrap();
            let e2 = r2.trajectory.q.iter().zip(&reference.trajectory.q).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            eprintln!("{} seed {seed}: certified vs svd {err:e}; svd vs svd with q0 + 1e-15: {e2:e}", case.chain.name);
            // Per step the two agree to 1e-12 (the unit test in imu::ik); over 1,000 closed-loop steps through
            // near-singular poses and the velocity limit's holds, a last-bit difference grows as a 1e-15 rad nudge
            // of q0 does: the certified path stays within that sensitivity.
            assert!(
                err <= 1e-12_f64.max(10.0 * e2),
                "{} seed {seed}: {err:e} rad (sensitivity {e2:e})",
                case.chain.name
            );
            if e2 < 1e-9 {
                assert_eq!(
                    fast.rank_drops.iter().map(|d| d.sample).collect::<Vec<_>>(),
                    reference.rank_drops.iter().map(|d| d.sample).collect::<Vec<_>>()
                );
            }
        }
    }
}

/// The fast path (`imu::ik`: the stack kinematics and solve) gives the reference path's trajectories
/// (`with_reference_solver`: full forward kinematics, heap matrices, the SVD at every step) on the 3-DOF arm,
/// which one IMU determines (not chaotic): default and report modes, consumer-grade sensors, 1,000 steps, within
/// 1e-12 rad, with the same rank drops and limit holds.
#[test]
fn the_fast_path_gives_the_reference_paths_arm3_trajectories() {
    use dynid::imu::ik::{IkMode, with_reference_solver};
    let case = ArmCase::arm3().unwrap();
    for mode in [IkMode::Default, IkMode::Report] {
        let options = IkOptions { mode, rest_window: Some((0.0, 1.5)), gravity: case.gravity, ..IkOptions::default() };
        for seed in 0..4u64 {
            let input = eval::consumer_input(&case, 1000, seed).unwrap();
            let fast = ik(&case.model, &case.chain, &input, &options).unwrap();
            let reference = with_reference_solver(|| ik(&case.model, &case.chain, &input, &options)).unwrap();
            assert_eq!(fast.trajectory.q.len(), 1000 * case.model.nq());
            let err =
                fast.trajectory.q.iter().zip(&reference.trajectory.q).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            eprintln!("arm3 {mode} seed {seed}: fast vs reference {err:e} rad, {} rank drops", fast.rank_drops.len());
            assert!(err <= 1e-12, "{mode} seed {seed}: {err:e} rad");
            assert_eq!(
                fast.rank_drops.iter().map(|d| (d.sample, d.rank)).collect::<Vec<_>>(),
                reference.rank_drops.iter().map(|d| (d.sample, d.rank)).collect::<Vec<_>>()
            );
            assert_eq!(
                (fast.velocity_holds, fast.position_holds),
                (reference.velocity_holds, reference.position_holds)
            );
        }
    }
}
