//! Inverse kinematics over time (report Algorithm 2, `dynid::imu::ik`) for the 6-DOF arm of Table 2 with the
//! sensor on the palm, default mode (two damped solves per step, Heun): IK steps per second for one trajectory
//! and for a batch on all cores (`ik_batch` on the CPU backend).
//! Run: `cargo bench --no-default-features --bench ik` (`DYNID_IK_BENCH_BATCH=1000` sets the batch size).
//!
//! With `DYNID_BENCH_GPU=1` (and the `gpu` feature) the group `ik_arm6_gpu` times `ik_batch` on the GPU
//! backend end to end for `DYNID_IK_BENCH_GPU_BATCH` trajectories (default 1000) and prints, from
//! `imu::ik_gpu::profile_ik_batch`, the kernel alone (submission until the queue is idle, upload and
//! readback apart) in IK steps per second, beside the CPU batch on the same inputs.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dynid::compute::Backend;
use dynid::imu::ik::{DriftCorrection, IkInput, IkMode, IkOptions, ik, ik_batch};
use dynid::sim::imu_eval::ArmCase;
use std::hint::black_box;

/// Samples per trajectory: 1,000 steps at 60 Hz (16.7 s, 2 s of rest first).
const STEPS: usize = 1000;

fn input(case: &ArmCase, seed: u64) -> IkInput {
    dynid::sim::imu_eval::consumer_input(case, STEPS, seed).unwrap()
}

fn bench_ik(c: &mut Criterion) {
    let case = ArmCase::arm6().unwrap();
    // Plain Algorithm 2 with the limits off, so that every step does the same work.
    let options = IkOptions {
        mode: IkMode::Default,
        correction: DriftCorrection::Gravity,
        velocity_limit: None,
        position_limit: None,
        rest_window: Some((0.0, 1.5)),
        gravity: case.gravity,
        ..IkOptions::default()
    };
    let one = input(&case, 1);
    assert_eq!(one.imu.len(), STEPS);
    let mut group = c.benchmark_group("ik_arm6");
    group.throughput(Throughput::Elements(STEPS as u64));
    group.bench_function("one_trajectory_1000_steps", |b| {
        b.iter(|| ik(&case.model, &case.chain, black_box(&one), &options).unwrap())
    });
    let batch: usize = std::env::var("DYNID_IK_BENCH_BATCH").ok().and_then(|v| v.parse().ok()).unwrap_or(1000);
    let inputs: Vec<IkInput> = (0..batch as u64).map(|s| input(&case, s)).collect();
    group.throughput(Throughput::Elements((batch * STEPS) as u64));
    group.sample_size(10);
    group.bench_function(format!("batch_{batch}x{STEPS}_all_cores"), |b| {
        b.iter(|| ik_batch(&Backend::Cpu, &case.model, &case.chain, black_box(&inputs), &options).unwrap())
    });
    group.finish();
}

/// The GPU group (`DYNID_BENCH_GPU=1`): end-to-end `ik_batch` on the GPU under criterion, then one profiled run
/// per phase, printed with the CPU batch's steps/s on the same inputs.
#[cfg(feature = "gpu")]
fn bench_ik_gpu(c: &mut Criterion) {
    use dynid::imu::ik_gpu::profile_ik_batch;
    use std::time::Instant;
    if std::env::var("DYNID_BENCH_GPU").as_deref() != Ok("1") {
        return;
    }
    let backend = Backend::gpu().expect("DYNID_BENCH_GPU=1 needs a GPU adapter");
    let Backend::Gpu(ctx) = &backend else { unreachable!() };
    println!("GPU: {}", ctx.describe());
    let case = ArmCase::arm6().unwrap();
    let options = IkOptions {
        mode: IkMode::Default,
        correction: DriftCorrection::Gravity,
        velocity_limit: None,
        position_limit: None,
        rest_window: Some((0.0, 1.5)),
        gravity: case.gravity,
        ..IkOptions::default()
    };
    let batch: usize = std::env::var("DYNID_IK_BENCH_GPU_BATCH").ok().and_then(|v| v.parse().ok()).unwrap_or(1000);
    // The simulation is the slow part of setting up: simulate 16 recordings and repeat them.
    let distinct: Vec<IkInput> = (0..16u64.min(batch as u64)).map(|s| input(&case, s)).collect();
    let inputs: Vec<IkInput> = (0..batch).map(|i| distinct[i % distinct.len()].clone()).collect();
    let steps = (batch * STEPS) as f64;
    let clock = Instant::now();
    let cpu = ik_batch(&Backend::Cpu, &case.model, &case.chain, &inputs, &options).unwrap();
    let cpu_s = clock.elapsed().as_secs_f64();
    // Warm-up (pipeline compilation), then the profiled run.
    profile_ik_batch(ctx, &case.model, &case.chain, &inputs[..1], &options).unwrap();
    let clock = Instant::now();
    let (gpu, t) = profile_ik_batch(ctx, &case.model, &case.chain, &inputs, &options).unwrap();
    let total_s = clock.elapsed().as_secs_f64();
    let dq = cpu
        .iter()
        .zip(&gpu)
        .flat_map(|(a, b)| a.trajectory.q.iter().zip(&b.trajectory.q).take(6 * 240).map(|(x, y)| (x - y).abs()))
        .fold(0.0f64, f64::max);
    println!(
        "ik_arm6 batch {batch} x {STEPS} steps: CPU ({} threads) {cpu_s:.3} s = {:.3e} steps/s; GPU total {total_s:.3} \
         s = {:.3e} steps/s (prepare {:.3} s, upload {:.3} s, kernel {:.3} s = {:.3e} steps/s, readback {:.3} s, {} \
         chunk(s)); kernel vs CPU x{:.1}, total vs CPU x{:.1}; max |dq| over the first 4 s {dq:.2e} rad",
        dynid::compute::available_threads(),
        steps / cpu_s,
        steps / total_s,
        t.prepare_s,
        t.upload_s,
        t.kernel_s,
        steps / t.kernel_s,
        t.readback_s,
        t.chunks,
        cpu_s / t.kernel_s,
        cpu_s / total_s,
    );
    let mut group = c.benchmark_group("ik_arm6_gpu");
    group.throughput(Throughput::Elements(steps as u64));
    group.sample_size(10);
    group.bench_function(format!("batch_{batch}x{STEPS}_gpu_end_to_end"), |b| {
        b.iter(|| ik_batch(&backend, &case.model, &case.chain, black_box(&inputs), &options).unwrap())
    });
    group.finish();
}

#[cfg(not(feature = "gpu"))]
fn bench_ik_gpu(_: &mut Criterion) {}

criterion_group!(benches, bench_ik, bench_ik_gpu);
criterion_main!(benches);
