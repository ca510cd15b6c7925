//! Batch IK of the 6-DOF arm (default mode, 1,000 steps per trajectory) on the CPU and on the GPU backend,
//! with the GPU's phases (`imu::ik_gpu::profile_ik_batch`): `cargo run --release --example ik_gpu -- [BATCH]`
//! (default 64). On llvmpipe the GPU figures measure the CPU running Vulkan, not a GPU.

#[cfg(feature = "gpu")]
mod run {
    use dynid::compute::Backend;
    use dynid::imu::ik::{IkInput, IkMode, IkOptions, ik_batch};
    use dynid::imu::ik_gpu::profile_ik_batch;
    use dynid::sim::imu_eval::ArmCase;
    use std::time::Instant;

    const STEPS: usize = 1000;

    pub fn main() -> dynid::Result<()> {
        let batch: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(64);
        let backend = Backend::gpu()?;
        let Backend::Gpu(ctx) = &backend else { unreachable!() };
        println!("{}", ctx.describe());
        let case = ArmCase::arm6()?;
        let distinct: Vec<IkInput> = (0..16u64)
            .map(|seed| dynid::sim::imu_eval::consumer_input(&case, STEPS, seed))
            .collect::<dynid::Result<_>>()?;
        let inputs: Vec<IkInput> = (0..batch).map(|i| distinct[i % distinct.len()].clone()).collect();
        let options = IkOptions {
            mode: IkMode::Default,
            velocity_limit: None,
            position_limit: None,
            rest_window: Some((0.0, 1.5)),
            gravity: case.gravity,
            ..IkOptions::default()
        };
        let steps = (batch * STEPS) as f64;
        let clock = Instant::now();
        ik_batch(&Backend::Cpu, &case.model, &case.chain, &inputs, &options)?;
        let cpu_s = clock.elapsed().as_secs_f64();
        profile_ik_batch(ctx, &case.model, &case.chain, &inputs[..1], &options)?;
        let clock = Instant::now();
        let (_, t) = profile_ik_batch(ctx, &case.model, &case.chain, &inputs, &options)?;
        let total_s = clock.elapsed().as_secs_f64();
        println!(
            "{batch} x {STEPS} steps: CPU ({} threads) {cpu_s:.3} s = {:.3e} steps/s; GPU end to end {total_s:.3} s = \
         {:.3e} steps/s (prepare {:.3} s, upload {:.3} s, kernel {:.3} s = {:.3e} steps/s, readback {:.3} s)",
            dynid::compute::available_threads(),
            steps / cpu_s,
            steps / total_s,
            t.prepare_s,
            t.upload_s,
            t.kernel_s,
            steps / t.kernel_s,
            t.readback_s
        );
        Ok(())
    }
}

#[cfg(feature = "gpu")]
fn main() -> dynid::Result<()> {
    run::main()
}

#[cfg(not(feature = "gpu"))]
fn main() {
    eprintln!("ik_gpu needs the `gpu` feature");
}
