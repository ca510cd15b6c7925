//! Inverse kinematics over time (report Algorithm 2, `dynid::imu::ik`) for the 6-DOF arm of Table 2 with the
//! sensor on the palm, default mode (two damped solves per step, Heun): IK steps per second for one trajectory
//! and for a batch on all cores (`ik_batch` on the CPU backend).
//! Run: `cargo bench --no-default-features --bench ik` (`DYNID_IK_BENCH_BATCH=1000` sets the batch size).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dynid::compute::Backend;
use dynid::imu::eval::{ArmCase, RATE_HZ};
use dynid::imu::ik::{DriftCorrection, IkInput, IkMode, IkOptions, ik, ik_batch};
use dynid::imu::orientation::ImuRecording;
use dynid::sim::SimRng;
use dynid::sim::imu::{ImuErrors, simulate_imu};
use std::hint::black_box;

/// Samples per trajectory: 1,000 steps at 60 Hz (16.7 s, 2 s of rest first).
const STEPS: usize = 1000;

fn input(case: &ArmCase, seed: u64) -> IkInput {
    let truth = case.motion.trajectory(&case.model, (STEPS - 1) as f64 / RATE_HZ, RATE_HZ).unwrap();
    let rec = simulate_imu(
        &case.model,
        &truth,
        &case.placement(),
        &ImuErrors::consumer(),
        &case.gravity,
        &mut SimRng::new(seed),
    )
    .unwrap();
    IkInput {
        imu: ImuRecording::from_sim(&rec),
        initial_q: case.motion.q0.clone(),
        sensor: case.sensor,
        report_frames: None,
        parent: None,
    }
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

criterion_group!(benches, bench_ik);
criterion_main!(benches);
