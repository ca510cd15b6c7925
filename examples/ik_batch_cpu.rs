//! Batch IK of the 6-DOF arm on the CPU backend, all cores (default mode, 1,000 steps per trajectory, one IMU on
//! the palm, consumer-grade): `cargo run --release --no-default-features --example ik_batch_cpu -- [BATCH]`
//! (default 10000). Prints the wall time and steps per second of one `ik_batch` call (inputs prepared before).

use dynid::compute::Backend;
use dynid::imu::ik::{IkInput, IkMode, IkOptions, ik, ik_batch};
use dynid::sim::imu_eval::ArmCase;
use std::time::Instant;

const STEPS: usize = 1000;

fn main() -> dynid::Result<()> {
    let batch: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(10_000);
    let case = ArmCase::arm6()?;
    // 16 distinct recordings (sensor errors drawn per seed), repeated to the batch size.
    let distinct: Vec<IkInput> = (0..16u64)
        .map(|seed| dynid::sim::imu_eval::consumer_input(&case, STEPS, seed))
        .collect::<dynid::Result<_>>()?;
    let inputs: Vec<IkInput> = (0..batch).map(|i| distinct[i % distinct.len()].clone()).collect();
    let options = IkOptions {
        mode: IkMode::Default,
        rest_window: Some((0.0, 1.5)),
        gravity: case.gravity,
        ..IkOptions::default()
    };
    let clock = Instant::now();
    ik(&case.model, &case.chain, &inputs[0], &options)?;
    let one = clock.elapsed().as_secs_f64();
    // The same trajectory with every step by the SVD path (the reference the certified Cholesky step replaces).
    let clock = Instant::now();
    dynid::imu::ik::with_reference_solver(|| ik(&case.model, &case.chain, &inputs[0], &options))?;
    let one_svd = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    ik_batch(&Backend::Cpu, &case.model, &case.chain, &inputs, &options)?;
    let all = clock.elapsed().as_secs_f64();
    let threads = dynid::compute::available_threads();
    println!(
        "6-DOF arm, {STEPS} steps: one trajectory {:.1} ms ({:.0} steps/s; SVD path {:.0} steps/s); {batch} trajectories on {threads} threads {all:.1} s ({:.0} steps/s)",
        one * 1e3,
        STEPS as f64 / one,
        STEPS as f64 / one_svd,
        (batch * STEPS) as f64 / all
    );
    Ok(())
}
