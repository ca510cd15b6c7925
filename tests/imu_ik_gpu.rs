//! The GPU IK kernel (`shaders/ik.wgsl`, f32) against the CPU kernel (f64) on the same inputs: the 3-DOF arm's
//! circles and the 6-DOF arm (default and report modes), a held-base leg of the human model, chunking forced
//! small, a batch larger than one workgroup, rank drops and limit holds, and the configurations the kernel
//! refuses. Without an adapter every test prints `SKIP` (unless `DYNID_REQUIRE_GPU=1`).

mod common;

use common::gpu::gpu_backend_or_skip;
use dynid::Error;
use dynid::compute::Backend;
use dynid::imu::ik::{
    Chain, DriftCorrection, IkInput, IkMode, IkOptions, IkOutput, IkRows, ParentSensor, ik_batch, sensor_jacobian,
};
use dynid::imu::orientation::{ImuRecording, OrientationMethod};
use dynid::model::{Model, builtin};
use dynid::sim::SimRng;
use dynid::sim::imu::{ImuErrors, simulate_imu};
use dynid::sim::imu_eval::{self as eval, ArmCase};
use nalgebra::{Isometry3, Vector3};
use std::sync::Arc;

/// Tolerance on q, rad, for chains the IK determines (3-DOF arm 20 s, a hip): one f32 step rounds at ~1e-7
/// relative, and 1,200 steps accumulating it linearly would give ~1.4e-4 rad; measured on llvmpipe it stays
/// ≤ 1.5e-6 rad (printed), so 1e-4 rad (0.006°) leaves a margin of ~60 and is still 170 times below the report's
/// smallest error threshold of 1°.
const Q_TOL: f64 = 1e-4;
/// Tolerance on q̇, rad/s (measured ≤ 2.4e-6).
const QD_TOL: f64 = 1e-4;
/// The 6-DOF arm (default mode, linear rows from the twice-integrated accelerometer): rounding is amplified
/// (measured 1.1e-4 rad after 4 s); 2e-3 rad over its first 4 s. Later the CPU run itself diverges from the
/// truth and the two precisions part (printed by `arm6_divergence_is_printed`).
const ARM6_Q_TOL: f64 = 2e-3;
const ARM6_QD_TOL: f64 = 1e-2;

fn inputs(case: &ArmCase, duration_s: f64, errors: &ImuErrors, seeds: std::ops::Range<u64>) -> Vec<IkInput> {
    let truth = case.motion.trajectory(&case.model, duration_s, eval::RATE_HZ).unwrap();
    seeds
        .map(|seed| {
            let rec =
                simulate_imu(&case.model, &truth, &case.placement(), errors, &case.gravity, &mut SimRng::new(seed))
                    .unwrap();
            IkInput {
                imu: ImuRecording::from_sim(&rec),
                initial_q: case.motion.q0.clone(),
                sensor: case.sensor,
                report_frames: None,
                parent: None,
            }
        })
        .collect()
}

/// Max |Δq| and |Δq̇| of the chain's joints over all samples and outputs; panics on any structural difference
/// (lengths, times, joints outside the chain, holds, rank-drop samples).
fn compare(label: &str, chain: &Chain, cpu: &[IkOutput], gpu: &[IkOutput]) -> (f64, f64) {
    assert_eq!(cpu.len(), gpu.len(), "{label}");
    let (mut dq, mut dqd) = (0.0f64, 0.0f64);
    for (i, (c, g)) in cpu.iter().zip(gpu).enumerate() {
        let (tc, tg) = (&c.trajectory, &g.trajectory);
        assert_eq!((tc.len(), tc.nq, tc.nv), (tg.len(), tg.nq, tg.nv), "{label} #{i}");
        assert_eq!(tc.time, tg.time, "{label} #{i}");
        for k in 0..tc.len() {
            for j in 0..tc.nq {
                let d = (tc.q[k * tc.nq + j] - tg.q[k * tg.nq + j]).abs();
                if chain.q_index.contains(&j) {
                    dq = dq.max(d);
                } else {
                    assert_eq!(d, 0.0, "{label} #{i}: held joint {j} moved at sample {k}");
                }
            }
            for j in 0..tc.nv {
                let d = (tc.v[k * tc.nv + j] - tg.v[k * tg.nv + j]).abs();
                dqd = dqd.max(d);
            }
        }
        assert_eq!(c.velocity_holds, g.velocity_holds, "{label} #{i}: velocity holds");
        assert_eq!(c.position_holds, g.position_holds, "{label} #{i}: position holds");
        let samples = |o: &IkOutput| o.rank_drops.iter().map(|d| (d.sample, d.rank)).collect::<Vec<_>>();
        assert_eq!(samples(c), samples(g), "{label} #{i}: rank drops (sample, rank)");
        assert_eq!(c.cutoff_hz, g.cutoff_hz, "{label} #{i}");
    }
    println!("{label}: max |Δq| = {dq:.3e} rad, max |Δq̇| = {dqd:.3e} rad/s over {} trajectories", cpu.len());
    (dq, dqd)
}

fn both(
    gpu: &Backend,
    model: &Model,
    chain: &Chain,
    inputs: &[IkInput],
    options: &IkOptions,
) -> (Vec<IkOutput>, Vec<IkOutput>) {
    let cpu = ik_batch(&Backend::Cpu, model, chain, inputs, options).unwrap();
    let g = ik_batch(gpu, model, chain, inputs, options).unwrap();
    (cpu, g)
}

#[test]
fn arm3_circles_match_the_cpu_in_both_modes() {
    let Some(gpu) = gpu_backend_or_skip("arm3_circles_match_the_cpu_in_both_modes") else { return };
    let case = ArmCase::arm3().unwrap();
    let ins = inputs(&case, 20.0, &ImuErrors::consumer(), 0..3);
    let options = eval::evaluation_options(&case, IkMode::Default);
    let (cpu, g) = both(&gpu, &case.model, &case.chain, &ins, &options);
    let (dq, dqd) = compare("arm3 default 20 s consumer", &case.chain, &cpu, &g);
    assert!(dq < Q_TOL && dqd < QD_TOL, "{dq} {dqd}");
    // Without drift correction nothing damps the rounding; ideal data.
    let ideal = inputs(&case, 20.0, &ImuErrors::none(), 0..1);
    let options = IkOptions { correction: DriftCorrection::None, ..options };
    let (cpu, g) = both(&gpu, &case.model, &case.chain, &ideal, &options);
    let (dq, dqd) = compare("arm3 default 20 s ideal, no correction", &case.chain, &cpu, &g);
    assert!(dq < Q_TOL && dqd < QD_TOL, "{dq} {dqd}");
    // Report mode: the world-axes Jacobian with the linear rows (6 × 3), the one-sample lag.
    let options = eval::evaluation_options(&case, IkMode::Report);
    let (cpu, g) = both(&gpu, &case.model, &case.chain, &ins, &options);
    let (dq, dqd) = compare("arm3 report 20 s consumer", &case.chain, &cpu, &g);
    assert!(dq < Q_TOL && dqd < QD_TOL, "{dq} {dqd}");
    assert!(cpu[0].cutoff_hz.is_some());
}

#[test]
fn arm6_matches_the_cpu_while_the_chain_is_determined() {
    let Some(gpu) = gpu_backend_or_skip("arm6_matches_the_cpu_while_the_chain_is_determined") else { return };
    let case = ArmCase::arm6().unwrap();
    // Default mode: 6 × 6 with the linear rows integrated from the accelerometer (leaking), which diverges from
    // the truth over tens of seconds even with ideal data; the comparison is over the first 4 s (2 s at rest,
    // then the motion), where it has not.
    let ins = inputs(&case, 4.0, &ImuErrors::none(), 0..2);
    let options = eval::evaluation_options(&case, IkMode::Default);
    let (cpu, g) = both(&gpu, &case.model, &case.chain, &ins, &options);
    let (dq, dqd) = compare("arm6 default 4 s ideal", &case.chain, &cpu, &g);
    assert!(dq < ARM6_Q_TOL && dqd < ARM6_QD_TOL, "{dq} {dqd}");
    // Report mode (6 × 6 world axes; the velocity from Algorithm 7), 3 s: within 1 s of motion it already
    // hits the continuity limit hundreds of times (the chain is not determined), so later the hold decisions of
    // the two precisions differ.
    let ins = inputs(&case, 3.0, &ImuErrors::consumer(), 0..2);
    let options = eval::evaluation_options(&case, IkMode::Report);
    let (cpu, g) = both(&gpu, &case.model, &case.chain, &ins, &options);
    let (dq, dqd) = compare("arm6 report 3 s consumer", &case.chain, &cpu, &g);
    assert!(dq < ARM6_Q_TOL && dqd < ARM6_QD_TOL, "{dq} {dqd}");
    // The angular rows alone: 3 × 6, fewer rows than joints (the kernel's SVD runs on Jᵀ), minimum-norm q̇;
    // and constant damping.
    let ins = inputs(&case, 6.0, &ImuErrors::none(), 0..1);
    for damping in
        [dynid::linalg::Damping::Adaptive { threshold: 0.02, lambda_max: 0.05 }, dynid::linalg::Damping::Constant(0.01)]
    {
        let options = IkOptions { rows: IkRows::Angular, damping, ..eval::evaluation_options(&case, IkMode::Default) };
        let (cpu, g) = both(&gpu, &case.model, &case.chain, &ins, &options);
        let (dq, dqd) = compare(&format!("arm6 angular rows 6 s ideal, {damping:?}"), &case.chain, &cpu, &g);
        assert!(dq < Q_TOL && dqd < QD_TOL, "{dq} {dqd}");
    }
}

#[test]
fn arm6_divergence_is_printed() {
    // Documentation, not a bound: how far the f32 kernel and the f64 kernel part on the 6-DOF arm over 10 and
    // 20 s (docs/imu.md, "IK on the GPU"), and how far each is from the truth. Both runs must complete.
    let Some(gpu) = gpu_backend_or_skip("arm6_divergence_is_printed") else { return };
    let case = ArmCase::arm6().unwrap();
    for (mode, duration) in [(IkMode::Default, 10.0), (IkMode::Default, 20.0), (IkMode::Report, 10.0)] {
        let truth = case.motion.trajectory(&case.model, duration, eval::RATE_HZ).unwrap();
        let ins = inputs(&case, duration, &ImuErrors::none(), 0..1);
        let options = eval::evaluation_options(&case, mode);
        let (cpu, g) = both(&gpu, &case.model, &case.chain, &ins, &options);
        let (dq, _) = max_deviation(&cpu, &g);
        let err = |o: &IkOutput| eval::joint_errors(&truth, &o.trajectory, &case.chain).unwrap().2;
        println!(
            "arm6 {mode} {duration} s ideal: max |Δq| GPU vs CPU {dq:.3e} rad; max error vs truth CPU {:.1}°, GPU \
             {:.1}°; velocity holds CPU {} GPU {}",
            err(&cpu[0]),
            err(&g[0]),
            cpu[0].velocity_holds,
            g[0].velocity_holds
        );
        assert_eq!(cpu[0].trajectory.len(), g[0].trajectory.len());
    }
}

fn max_deviation(cpu: &[IkOutput], gpu: &[IkOutput]) -> (f64, f64) {
    let mut dq = 0.0f64;
    let mut dqd = 0.0f64;
    for (c, g) in cpu.iter().zip(gpu) {
        dq = c.trajectory.q.iter().zip(&g.trajectory.q).fold(dq, |m, (a, b)| m.max((a - b).abs()));
        dqd = c.trajectory.v.iter().zip(&g.trajectory.v).fold(dqd, |m, (a, b)| m.max((a - b).abs()));
    }
    (dq, dqd)
}

#[test]
fn a_leg_with_a_held_pelvis_matches_the_cpu() {
    let Some(gpu) = gpu_backend_or_skip("a_leg_with_a_held_pelvis_matches_the_cpu") else { return };
    // pelvis:l_thigh (3 hip joints) below a free-flyer held at a non-trivial pose: the base pose comes from the
    // held joints of each input, the sensor off the frame origin and misaligned.
    let model = builtin("human").unwrap();
    let chain = Chain::parse(&model, "pelvis:l_thigh").unwrap();
    let mut q0 = model.neutral_configuration();
    q0[0..3].copy_from_slice(&[0.3, -0.2, 0.95]);
    for (c, &qi) in chain.q_index.iter().enumerate() {
        q0[qi] = 0.2 - 0.15 * c as f64;
    }
    let sensor = Isometry3::new(Vector3::new(0.02, 0.05, -0.1), Vector3::new(0.1, -0.2, 0.3));
    let n = 600;
    let dt = 1.0 / 60.0;
    let mut imu = ImuRecording { time: vec![], gyro: vec![], acc: vec![], mag: None };
    for k in 0..n {
        let t = k as f64 * dt;
        let s = if t < 1.0 { 0.0 } else { 1.0 };
        imu.time.push(t);
        imu.gyro.push([s * 0.6 * (1.3 * t).sin(), s * 0.4 * (0.9 * t).cos(), s * 0.3 * (0.7 * t).sin()]);
        imu.acc.push([0.1 * (0.5 * t).sin(), 9.81, 0.2]);
    }
    let input = IkInput { imu, initial_q: q0.clone(), sensor, report_frames: None, parent: None };
    let mut second = input.clone();
    second.initial_q[3..7].copy_from_slice(&[0.0, 0.0, 0.2f64.sin(), 0.2f64.cos()]);
    let options = IkOptions { rest_window: Some((0.0, 0.8)), ..IkOptions::default() };
    let (cpu, g) = both(&gpu, &model, &chain, &[input, second], &options);
    let (dq, dqd) = compare("human pelvis:l_thigh default 10 s", &chain, &cpu, &g);
    assert!(dq < Q_TOL && dqd < QD_TOL, "{dq} {dqd}");
}

#[test]
fn chunks_and_batches_beyond_a_workgroup_give_the_same_results() {
    let Some(gpu) = gpu_backend_or_skip("chunks_and_batches_beyond_a_workgroup_give_the_same_results") else {
        return;
    };
    let case = ArmCase::arm3().unwrap();
    // 70 trajectories (more than the 64 invocations of one workgroup), 3 s each, different seeds and lengths.
    let mut ins = inputs(&case, 3.0, &ImuErrors::consumer(), 0..70);
    for (i, input) in ins.iter_mut().enumerate().filter(|(i, _)| i % 7 == 3) {
        let keep = input.imu.len() - 10 - i;
        input.imu.time.truncate(keep);
        input.imu.gyro.truncate(keep);
        input.imu.acc.truncate(keep);
    }
    let options = eval::evaluation_options(&case, IkMode::Default);
    let (cpu, whole) = both(&gpu, &case.model, &case.chain, &ins, &options);
    compare("arm3 70 × 3 s, one chunk", &case.chain, &cpu, &whole);
    let Backend::Gpu(ctx) = &gpu else { unreachable!() };
    // One trajectory's outputs are 181 samples × 8 f32: force chunks of 1 and of 3 trajectories.
    for bytes in [181 * 8 * 4, 3 * 181 * 8 * 4 + 12] {
        let small = Backend::Gpu(Arc::new(ctx.as_ref().clone().with_max_chunk_bytes(bytes).unwrap()));
        let chunked = ik_batch(&small, &case.model, &case.chain, &ins, &options).unwrap();
        // The same kernel on the same data: bit for bit.
        assert_eq!(chunked, whole, "chunk limit {bytes} B");
    }
    // A limit below one trajectory's outputs is an error naming both sizes.
    let tiny = Backend::Gpu(Arc::new(ctx.as_ref().clone().with_max_chunk_bytes(1024).unwrap()));
    let err = ik_batch(&tiny, &case.model, &case.chain, &ins, &options).unwrap_err();
    let Error::Gpu { message, .. } = &err else { panic!("{err:?}") };
    assert!(message.contains("1024") && message.contains(&(181 * 8 * 4).to_string()), "{message}");
}

#[test]
fn rank_drops_and_limit_holds_are_reported_the_same() {
    let Some(gpu) = gpu_backend_or_skip("rank_drops_and_limit_holds_are_reported_the_same") else { return };
    // The arm6's aligned shoulder (q2 = 0): rank 5 at every step, σ_min ≈ 0 (tests/imu_ik.rs).
    let model = builtin("arm6").unwrap();
    let chain = Chain::parse(&model, "world:palm").unwrap();
    let q0 = vec![0.3, 0.0, -0.2, 0.9, 0.4, 0.5];
    let r = sensor_jacobian(&model, &chain, &Isometry3::identity(), &q0, true).unwrap().world_from_sensor.rotation;
    let n = 120;
    let imu = ImuRecording {
        time: (0..n).map(|i| i as f64 / 60.0).collect(),
        gyro: vec![[0.0; 3]; n],
        acc: vec![(r.inverse() * Vector3::new(0.0, 0.0, 9.81)).into(); n],
        mag: None,
    };
    let input =
        IkInput { imu, initial_q: q0.clone(), sensor: Isometry3::identity(), report_frames: None, parent: None };
    let options = IkOptions { rows: IkRows::Full, rest_window: Some((0.0, 0.5)), ..IkOptions::default() };
    let (cpu, g) = both(&gpu, &model, &chain, std::slice::from_ref(&input), &options);
    compare("arm6 aligned shoulder", &chain, &cpu, &g);
    assert_eq!(g[0].rank_drops.len(), n);
    assert!(g[0].rank_drops.iter().all(|d| d.rank == 5 && d.smallest_singular_value < 1e-3), "{:?}", g[0].rank_drops);
    // Report mode notes samples 0..n−1 (the one-sample lag).
    let report = IkOptions { mode: IkMode::Report, ..options.clone() };
    let (cpu, g) = both(&gpu, &model, &chain, std::slice::from_ref(&input), &report);
    compare("arm6 aligned shoulder, report mode", &chain, &cpu, &g);
    assert_eq!(g[0].rank_drops.len(), n - 1);

    // Limits tight enough to hold: the 3-DOF arm's circles reach ~1.4 rad/s and ±0.35 rad about q₀ = (0.2,
    // 0.8, −0.3), so 60°/s and 0.9 rad clip both; ideal data so that q̇ is far from the limits between crossings.
    let case = ArmCase::arm3().unwrap();
    let ins = inputs(&case, 8.0, &ImuErrors::none(), 0..1);
    let options = IkOptions {
        velocity_limit: Some(60f64.to_radians()),
        position_limit: Some(0.9),
        correction: DriftCorrection::None,
        ..eval::evaluation_options(&case, IkMode::Default)
    };
    let (cpu, g) = both(&gpu, &case.model, &case.chain, &ins, &options);
    compare("arm3 with tight limits", &case.chain, &cpu, &g);
    assert!(
        cpu[0].velocity_holds > 0 && cpu[0].position_holds > 0,
        "{} {}",
        cpu[0].velocity_holds,
        cpu[0].position_holds
    );
}

#[test]
fn unsupported_configurations_are_refused_by_name() {
    let Some(gpu) = gpu_backend_or_skip("unsupported_configurations_are_refused_by_name") else { return };
    let case = ArmCase::arm3().unwrap();
    let mut ins = inputs(&case, 3.0, &ImuErrors::none(), 0..2);
    let options = eval::evaluation_options(&case, IkMode::Default);
    let estimate = IkOptions {
        correction: DriftCorrection::Estimate { method: OrientationMethod::Vqf, heading: false },
        ..options.clone()
    };
    let err = ik_batch(&gpu, &case.model, &case.chain, &ins, &estimate).unwrap_err();
    assert!(matches!(err, Error::Gpu { .. }) && err.to_string().contains("Estimate"), "{err}");
    // Report mode ignores the correction: accepted.
    let report = IkOptions { mode: IkMode::Report, ..estimate };
    ik_batch(&gpu, &case.model, &case.chain, &ins, &report).unwrap();
    // A parent sensor (two-sensor relative chain), named with its input.
    ins[1].parent = Some(ParentSensor { imu: ins[1].imu.clone(), sensor: Isometry3::identity() });
    let err = ik_batch(&gpu, &case.model, &case.chain, &ins, &options).unwrap_err();
    assert!(
        matches!(err, Error::Gpu { .. }) && err.to_string().contains("#1") && err.to_string().contains("parent"),
        "{err}"
    );
    ins[1].parent = None;
    // Invalid inputs fail as on the CPU, named by index.
    ins[1].initial_q.pop();
    let err = ik_batch(&gpu, &case.model, &case.chain, &ins, &options).unwrap_err().to_string();
    assert!(err.contains("#1") && err.contains("initial_q"), "{err}");
    ins[1].initial_q = case.motion.q0.clone();
    // Invalid damping is refused before any dispatch, as damped_pseudo_inverse would at the first step.
    let bad = IkOptions { damping: dynid::linalg::Damping::Adaptive { threshold: 0.0, lambda_max: 0.1 }, ..options };
    let err = ik_batch(&gpu, &case.model, &case.chain, &ins, &bad).unwrap_err();
    assert!(matches!(err, Error::InvalidInput { .. }), "{err}");
    assert!(ik_batch(&Backend::Cpu, &case.model, &case.chain, &ins, &bad).is_err());
}

#[test]
fn cli_backend_flag_runs_both_backends() {
    let Some(_gpu) = gpu_backend_or_skip("cli_backend_flag_runs_both_backends") else { return };
    let dir = std::env::temp_dir().join(format!("dynid_imu_ik_gpu_cli_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let case = ArmCase::arm3().unwrap();
    let truth = case.motion.trajectory(&case.model, 6.0, eval::RATE_HZ).unwrap();
    let rec =
        simulate_imu(&case.model, &truth, &case.placement(), &ImuErrors::none(), &case.gravity, &mut SimRng::new(1))
            .unwrap();
    let imu = dir.join("wrist.csv");
    dynid::sim::imu::write_imu_csv(&imu, &rec).unwrap();
    let q0 = case.motion.q0.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(",");
    let run = |backend: &str| {
        let out = dir.join(format!("{backend}.csv"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_dynid"))
            .args(["imu", "ik", "--model", "builtin:arm3", "--chain", "world:arm_end", "--rest", "0:1.5"])
            .arg("--imu")
            .arg(&imu)
            .arg("--out")
            .arg(&out)
            .arg(format!("--initial-q={q0}"))
            .args(["--backend", backend])
            .output()
            .unwrap();
        (o, out)
    };
    let read = |path: &std::path::Path| {
        dynid::io::csv::read_trajectory(path, &case.model, &dynid::io::csv::TrajectoryReadOptions::default())
            .unwrap()
            .trajectory
    };
    let (o, cpu_path) = run("cpu");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (o, gpu_path) = run("gpu");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (c, g) = (read(&cpu_path), read(&gpu_path));
    assert_eq!(c.len(), g.len());
    let dq = c.q.iter().zip(&g.q).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(dq < Q_TOL, "CLI cpu vs gpu: {dq}");
    let (o, _) = run("tpu");
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("tpu"));
    std::fs::remove_dir_all(&dir).ok();
}
