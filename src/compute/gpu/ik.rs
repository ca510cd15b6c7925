//! Host side of `shaders/ik.wgsl`: the time loop of batch IMU inverse kinematics (report Algorithm 2) on the GPU.
//! This layer owns the kernel's input and output types ([`IkKernelJoint`], [`IkKernelSettings`],
//! [`IkKernelTrajectory`], [`IkKernelOutput`]); the IMU layer (`imu::ik_gpu`, reached through
//! `imu::ik::ik_batch` with [`crate::compute::Backend::Gpu`]) fills them and turns the output into its results,
//! so that `imu` depends on `compute` and never the reverse.
//!
//! ## Split
//! The caller prepares each input exactly as the CPU kernel (`imu::ik::ik`) does (bias removal, report mode's
//! Algorithms 4–7) and the chain's constant geometry: per trajectory the `base` (world from the first chain
//! joint's frame, the held joints above the chain at the input's initial configuration) and `post` (the last
//! chain body to the sensor: fixed joints, the sensor frame's placement, the sensor's mounting); once per batch,
//! between consecutive chain joints, the constant placement `pre_c`. The device runs the time loop: forward kinematics, the Jacobian, the
//! drift correction, the damped least-squares solve (one-sided Jacobi SVD, adaptive or constant λ as
//! [`crate::linalg::damped_pseudo_inverse`] defines it), Heun's predictor–corrector (default mode) or the
//! one-sample lag (report mode), the continuity and joint limits and the trapezoid. The caller then writes the
//! whole-model trajectory, q̈ by central differences (as the CPU), and the rank drops from the per-sample
//! σ_min and rank ([`IkKernelOutput`]).
//!
//! ## Precision and tolerance
//! The kernel computes in f32 (no f64 variant yet: `SHADER_F64` is optional in wgpu and the device is opened
//! without optional features). One step rounds at ~1e-7 relative; the time loop integrates that, and the
//! closed-loop drift correction damps what the chain does not amplify. Measured against the f64 CPU kernel on
//! llvmpipe (`tests/imu_ik_gpu.rs` prints every figure): the 3-DOF arm's circles over 20 s stay within
//! 1.5e-6 rad in q and 2.4e-6 rad/s in q̇ (default mode with and without drift correction, report mode); a hip
//! chain below a held free-flyer 2.5e-7 rad. The tests assert 1e-4 rad / 1e-4 rad/s there. The 6-DOF arm with
//! one sensor, which the IK does not determine (the accelerometer integrated twice; it diverges from the truth
//! even with ideal data, see `src/imu/ik.rs`), amplifies rounding like any perturbation: 1.1e-4 rad after 4 s
//! (asserted: 2e-3 rad), but after 10–20 s the f32 and f64 runs are radians apart — both being > 130° from the
//! truth by then. Decisions at a threshold — a rank drop at σ_min ≈ singular_threshold, a limit hold at
//! |q̇| ≈ limit — can flip between the precisions when a value lies within rounding of it.
//!
//! ## llvmpipe
//! Mesa's software Vulkan (what CI runs) ends every loop of a shader invocation once 65,535 loop iterations
//! have run in it in total (LP_MAX_TGSI_LOOP_ITERATIONS), silently: a whole trajectory's solves exceed that, and
//! its later samples were simply never written. On a software adapter the time loop is therefore split over
//! dispatches of `SOFTWARE_STEPS_PER_DISPATCH` (4) steps, the per-trajectory state kept in a buffer between them;
//! on hardware one dispatch runs every step.
//!
//! ## Not supported (an [`Error::Gpu`] naming it, never other numbers)
//! A parent sensor (two-sensor relative chains), the drift correction from orientation estimates (the estimates'
//! quaternion logarithm is not in the kernel) or from the magnetometer, and chains of more than [`MAX_DOF`] (8)
//! joints; the IMU layer refuses them before calling, and [`run_ik_kernel`] refuses a chain it cannot lay out.
//!
//! ## Chunking
//! Trajectories are processed in chunks so that every binding (targets `[sample][2][trajectory]` vec4,
//! outputs `[sample][2m + 2][trajectory]` f32, headers) stays within [`GpuContext::max_chunk_bytes`]; one
//! dispatch per chunk, grid-stride over its trajectories within `max_compute_workgroups_per_dimension`.

use super::chunks::RowChunks;
use super::{GpuContext, KernelSource, gpu_error};
use crate::linalg::Damping;
use crate::{Error, Result};
use bytemuck::{Pod, Zeroable};
use nalgebra::{Isometry3, Vector3};
use std::time::Instant;
use wgpu::BufferUsages;

/// Most joints in a chain (`MAX_DOF` in the shader).
pub const MAX_DOF: usize = 8;
/// vec4 per trajectory header (`HEADER` in the shader).
const HEADER: usize = 11;
/// vec4 per chain joint in the chain buffer.
const JOINT: usize = 5;
/// vec4 of per-trajectory state between dispatches (`STATE` in the shader).
const STATE: usize = 7;
/// The kernel's flag in the holds count: a loop was cut short.
const TRUNCATED: u32 = 1 << 31;
/// `WG` in the shader.
const WORKGROUP: usize = 64;
/// Time steps per dispatch on a software adapter. llvmpipe ends every loop of an invocation after 65,535 loop
/// iterations in total (Mesa's LP_MAX_TGSI_LOOP_ITERATIONS): one 6 × 6 solve takes up to ~1,200 iterations
/// (Jacobi sweeps over column pairs, ~6 sweeps; 30 at most), two per step, so 4 steps stay inside. A loop
/// cut short anyway is flagged by the kernel and refused ([`Error::Gpu`]). Hardware runs every step in one
/// dispatch.
const SOFTWARE_STEPS_PER_DISPATCH: usize = 4;

const IK: KernelSource = KernelSource {
    name: "ik",
    wgsl: include_str!("../../../shaders/ik.wgsl"),
    entry_point: "main",
    workgroup_size: WORKGROUP as u32,
    workgroup_storage_bytes: 0,
};

/// `Params` of the shader (uniform, 96 bytes).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Params {
    n_traj: u32,
    n_max: u32,
    m: u32,
    rows: u32,
    report: u32,
    linear: u32,
    correction: u32,
    damping_kind: u32,
    has_vlim: u32,
    has_plim: u32,
    k_start: u32,
    k_end: u32,
    vlim: f32,
    plim: f32,
    lambda: f32,
    damp_threshold: f32,
    singular_threshold: f32,
    gain: f32,
    leak: f32,
    tau: f32,
    gravity: [f32; 4],
}

/// One joint of the chain, in order from the base: `pre` is its frame before its motion in the previous chain
/// body (identity for the first, whose frame is the trajectory's `base`), `axis` its unit axis in that frame.
#[derive(Clone, Debug, PartialEq)]
pub struct IkKernelJoint {
    pub pre: Isometry3<f64>,
    pub axis: Vector3<f64>,
    /// Prismatic (m) instead of revolute (rad).
    pub prismatic: bool,
}

/// What the time loop does, the same for every trajectory of a batch (the CPU kernel's options, resolved).
#[derive(Clone, Debug, PartialEq)]
pub struct IkKernelSettings {
    /// The report's mode (Algorithm 2 as printed: world-axes targets, a one-sample lag) instead of the default
    /// (Heun's predictor–corrector on sensor-axes targets).
    pub report: bool,
    /// Six rows (angular and linear) instead of the three angular ones.
    pub linear: bool,
    /// The default mode's drift correction toward the accelerometer's gravity.
    pub gravity_correction: bool,
    pub damping: Damping,
    /// |q̇| limit, rad/s (m/s for prismatic joints).
    pub velocity_limit: Option<f64>,
    /// |q| limit, rad (m).
    pub position_limit: Option<f64>,
    /// σ below which a solve counts as rank-deficient.
    pub singular_threshold: f64,
    /// The drift correction's gain, 1/s.
    pub gain: f64,
    /// Velocity leak of the default mode's linear rows, 1/s.
    pub leak: f64,
    /// Time constant of the accelerometer's motion model, s.
    pub acc_time_constant_s: f64,
    /// World gravity, m/s².
    pub gravity: Vector3<f64>,
}

/// One trajectory's inputs to the time loop (module docs, "Split").
#[derive(Clone, Debug)]
pub struct IkKernelTrajectory<'a> {
    /// World from the first chain joint's frame (before its motion).
    pub base: Isometry3<f64>,
    /// The last chain body to the sensor.
    pub post: Isometry3<f64>,
    /// The chain's initial coordinates (one per joint).
    pub q0: Vec<f64>,
    /// Per sample: the target angular velocity (sensor axes, or world axes in report mode), rad/s.
    pub angular: &'a [Vector3<f64>],
    /// Per sample: the second target (specific force, sensor axes, m/s²; or the sensor's velocity, world axes,
    /// m/s, in report mode with linear rows; zeros otherwise). Same length as `angular`.
    pub second: &'a [Vector3<f64>],
    /// Sample times, s (same length).
    pub time: &'a [f64],
}

/// One trajectory's result: per sample `k`, the chain's q and q̇, the smallest singular value of the solve and
/// its rank; and the velocity and position holds counted by the limits.
#[derive(Clone, Debug)]
pub struct IkKernelOutput {
    m: usize,
    /// `[sample][2m + 2]`: q (m), q̇ (m), σ_min, rank.
    values: Vec<f32>,
    pub velocity_holds: usize,
    pub position_holds: usize,
}

impl IkKernelOutput {
    /// Samples.
    pub fn len(&self) -> usize {
        self.values.len() / (2 * self.m + 2)
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Joint `c`'s coordinate at sample `k`.
    pub fn q(&self, k: usize, c: usize) -> f32 {
        self.values[k * (2 * self.m + 2) + c]
    }

    /// Joint `c`'s velocity at sample `k`.
    pub fn qd(&self, k: usize, c: usize) -> f32 {
        self.values[k * (2 * self.m + 2) + self.m + c]
    }

    /// The smallest singular value of the solve at sample `k`.
    pub fn smallest_singular_value(&self, k: usize) -> f32 {
        self.values[k * (2 * self.m + 2) + 2 * self.m]
    }

    /// The rank of the solve at sample `k`.
    pub fn rank(&self, k: usize) -> usize {
        self.values[k * (2 * self.m + 2) + 2 * self.m + 1] as usize
    }
}

fn unsupported(what: String) -> Error {
    gpu_error("ik (GPU kernel)", format!("{what} is not supported by the GPU IK kernel; use the CPU backend"))
}

/// Rotation columns and translation of `iso`, 4 vec4 (w = 0).
fn push_isometry(out: &mut Vec<[f32; 4]>, iso: &Isometry3<f64>) {
    let r = iso.rotation.to_rotation_matrix();
    for c in 0..3 {
        let col = r.matrix().column(c);
        out.push([col[0] as f32, col[1] as f32, col[2] as f32, 0.0]);
    }
    let t = iso.translation.vector;
    out.push([t[0] as f32, t[1] as f32, t[2] as f32, 0.0]);
}

/// Where the time of one [`run_ik_kernel`] (and of the caller's preparation) went, s (wall clock on the host;
/// the device phases wait for the queue, so each includes its own submission).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IkGpuTimings {
    /// Target preparation on the CPU (bias removal, report processing, geometry), all cores: the caller's.
    pub prepare_s: f64,
    /// Layout of the chunks' buffers on the host and their upload, until the queue has them.
    pub upload_s: f64,
    /// The kernel, from submission until the queue is idle.
    pub kernel_s: f64,
    /// Copy to the staging buffers, mapping, and the split into outputs.
    pub readback_s: f64,
    /// Chunks dispatched.
    pub chunks: usize,
}

/// The time loop of every trajectory on the device (module docs): one [`IkKernelOutput`] per trajectory, in
/// order.
///
/// # Errors
/// [`Error::Gpu`] for a chain of no or more than [`MAX_DOF`] joints, a trajectory of 2²⁴ samples or more or whose
/// targets differ in length, a device failure (with the chunk and sizes), or a time loop the adapter cut short.
pub fn run_ik_kernel(
    ctx: &GpuContext,
    joints: &[IkKernelJoint],
    settings: &IkKernelSettings,
    trajectories: &[IkKernelTrajectory],
) -> Result<(Vec<IkKernelOutput>, IkGpuTimings)> {
    let mut timings = IkGpuTimings::default();
    let m = joints.len();
    if m == 0 || m > MAX_DOF {
        return Err(unsupported(format!("a chain of {m} joints (1 to {MAX_DOF})")));
    }
    if trajectories.is_empty() {
        return Ok((Vec::new(), timings));
    }
    let mut chain_data = Vec::with_capacity(m * JOINT);
    for j in joints {
        push_isometry(&mut chain_data, &j.pre);
        chain_data.push([j.axis[0] as f32, j.axis[1] as f32, j.axis[2] as f32, if j.prismatic { 1.0 } else { 0.0 }]);
    }
    let mut headers = Vec::with_capacity(trajectories.len());
    for (i, t) in trajectories.iter().enumerate() {
        let n = t.angular.len();
        if t.second.len() != n || t.time.len() != n || t.q0.len() != m {
            return Err(gpu_error(
                &format!("ik: trajectory #{i}"),
                format!(
                    "{n} angular targets, {} second targets, {} times and {} initial coordinates for {m} joints",
                    t.second.len(),
                    t.time.len(),
                    t.q0.len()
                ),
            ));
        }
        // The sample count travels as an f32, exact below 2^24.
        if n >= 1 << 24 {
            return Err(unsupported(format!("IK input #{i}: {n} samples (at most 2^24 − 1 per trajectory)")));
        }
        let mut header = Vec::with_capacity(HEADER);
        push_isometry(&mut header, &t.base);
        push_isometry(&mut header, &t.post);
        let mut q0 = [0f32; MAX_DOF];
        for (c, &q) in t.q0.iter().enumerate() {
            q0[c] = q as f32;
        }
        header.push([q0[0], q0[1], q0[2], q0[3]]);
        header.push([q0[4], q0[5], q0[6], q0[7]]);
        header.push([n as f32, 0.0, 0.0, 0.0]);
        headers.push(header);
    }
    let n_max = trajectories.iter().map(|t| t.angular.len()).max().unwrap_or(0);
    let width = 2 * m + 2;
    let target_bytes = (n_max * 2 * 16) as u64;
    let out_bytes = (n_max * width * 4) as u64;
    let plan = RowChunks::plan(
        "ik",
        trajectories.len(),
        &[
            ("targets", target_bytes),
            ("out", out_bytes),
            ("header", (HEADER * 16) as u64),
            ("state", (STATE * 16) as u64),
            ("holds", 8),
        ],
        ctx.max_chunk_bytes(),
    )?;
    let per = plan.rows_per_chunk();
    let (damping_kind, lambda, damp_threshold) = match settings.damping {
        Damping::Constant(l) => (0, l, 1.0),
        Damping::Adaptive { threshold, lambda_max } => (1, lambda_max, threshold),
    };
    let g = settings.gravity;
    let params_template = Params {
        n_traj: 0,
        n_max: n_max as u32,
        m: m as u32,
        rows: if settings.linear { 6 } else { 3 },
        report: u32::from(settings.report),
        linear: u32::from(settings.linear),
        correction: u32::from(settings.gravity_correction),
        damping_kind,
        has_vlim: u32::from(settings.velocity_limit.is_some()),
        has_plim: u32::from(settings.position_limit.is_some()),
        k_start: 0,
        k_end: 0,
        vlim: settings.velocity_limit.unwrap_or(0.0) as f32,
        plim: settings.position_limit.unwrap_or(0.0) as f32,
        lambda: lambda as f32,
        damp_threshold: damp_threshold as f32,
        singular_threshold: settings.singular_threshold as f32,
        gain: settings.gain as f32,
        leak: settings.leak as f32,
        tau: settings.acc_time_constant_s as f32,
        gravity: [g[0] as f32, g[1] as f32, g[2] as f32, 0.0],
    };
    let setup = format!(
        "ik: buffers for {} trajectories × {n_max} samples × {m} joints in chunks of {per} ({} chunk(s), {} + {} \
         bytes per trajectory)",
        trajectories.len(),
        plan.len(),
        target_bytes,
        out_bytes
    );
    let storage_in = BufferUsages::STORAGE | BufferUsages::COPY_DST;
    let storage_out = BufferUsages::STORAGE | BufferUsages::COPY_SRC;
    let staging_usage = BufferUsages::MAP_READ | BufferUsages::COPY_DST;
    let (kernel, params, chain_buf, header, targets, out, holds, state, out_staging, holds_staging) =
        ctx.scoped(&setup, || {
            let kernel = ctx.kernel(&IK)?;
            let params =
                ctx.buffer("ik.params", size_of::<Params>() as u64, BufferUsages::UNIFORM | BufferUsages::COPY_DST)?;
            let chain_buf = ctx.buffer("ik.chain", (m * JOINT * 16) as u64, storage_in)?;
            ctx.queue().write_buffer(&chain_buf, 0, bytemuck::cast_slice(&chain_data));
            let header = ctx.buffer("ik.header", (per * HEADER * 16) as u64, storage_in)?;
            let targets = ctx.buffer("ik.targets", per as u64 * target_bytes, storage_in)?;
            let out = ctx.buffer("ik.out", per as u64 * out_bytes, storage_out)?;
            let holds = ctx.buffer("ik.holds", per as u64 * 8, storage_out)?;
            let state = ctx.buffer("ik.state", (per * STATE * 16) as u64, BufferUsages::STORAGE)?;
            let out_staging = ctx.buffer("ik.out_staging", per as u64 * out_bytes, staging_usage)?;
            let holds_staging = ctx.buffer("ik.holds_staging", per as u64 * 8, staging_usage)?;
            Ok((kernel, params, chain_buf, header, targets, out, holds, state, out_staging, holds_staging))
        })?;
    let bind_group = ctx.bind_group(&kernel, &[&params, &chain_buf, &header, &targets, &out, &holds, &state]);
    let steps_per_dispatch = if ctx.is_software() { SOFTWARE_STEPS_PER_DISPATCH } else { n_max.max(1) };

    let mut outputs = Vec::with_capacity(trajectories.len());
    for (index, range) in plan.iter().enumerate() {
        let nt = range.len();
        let operation = format!(
            "ik: chunk {}/{} (trajectories {}..{} of {}, {n_max} samples, {m} joints)",
            index + 1,
            plan.len(),
            range.start,
            range.end,
            trajectories.len()
        );
        let chunk = &trajectories[range.clone()];
        let clock = Instant::now();
        let mut after_kernel = None;
        let (got, got_holds): (Vec<f32>, Vec<u32>) = ctx.scoped(&operation, || {
            let header_data: Vec<[f32; 4]> = headers[range.clone()].iter().flatten().copied().collect();
            // [sample][2][trajectory], zero past each trajectory's end.
            let mut target_data = vec![[0f32; 4]; n_max * 2 * nt];
            for (t, traj) in chunk.iter().enumerate() {
                let time = traj.time;
                for k in 0..traj.angular.len() {
                    let w = traj.angular[k];
                    let s = traj.second[k];
                    let h = if k + 1 < time.len() { time[k + 1] - time[k] } else { 0.0 };
                    target_data[(k * 2) * nt + t] = [w[0] as f32, w[1] as f32, w[2] as f32, h as f32];
                    target_data[(k * 2 + 1) * nt + t] = [s[0] as f32, s[1] as f32, s[2] as f32, 0.0];
                }
            }
            ctx.queue().write_buffer(&header, 0, bytemuck::cast_slice(&header_data));
            ctx.queue().write_buffer(&targets, 0, bytemuck::cast_slice(&target_data));
            // Waits between the phases so that each is timed alone (the kernel runs for much longer than a
            // submission takes, so the separation costs little).
            ctx.queue().submit([]);
            wait(ctx)?;
            timings.upload_s += clock.elapsed().as_secs_f64();
            let kernel_clock = Instant::now();
            // Steps k → k+1 for k in k_start..k_end per dispatch (k_start = 0 also sets up sample 0); each
            // parameter write lands before the next submission.
            for k_start in (0..n_max.max(1)).step_by(steps_per_dispatch) {
                let p = Params {
                    n_traj: nt as u32,
                    k_start: k_start as u32,
                    k_end: (k_start + steps_per_dispatch) as u32,
                    ..params_template
                };
                ctx.queue().write_buffer(&params, 0, bytemuck::bytes_of(&p));
                ctx.dispatch(&kernel, &bind_group, ctx.workgroups(nt.div_ceil(WORKGROUP)), |_| {});
            }
            wait(ctx)?;
            timings.kernel_s += kernel_clock.elapsed().as_secs_f64();
            after_kernel = Some(Instant::now());
            let n_out = n_max * width * nt;
            let mut encoder =
                ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("ik.readback") });
            encoder.copy_buffer_to_buffer(&out, 0, &out_staging, 0, n_out as u64 * 4);
            encoder.copy_buffer_to_buffer(&holds, 0, &holds_staging, 0, nt as u64 * 8);
            ctx.queue().submit([encoder.finish()]);
            Ok((ctx.read_back(&out_staging, n_out)?, ctx.read_back(&holds_staging, nt * 2)?))
        })?;
        for (t, traj) in chunk.iter().enumerate() {
            let i = range.start + t;
            let holds = [got_holds[2 * t], got_holds[2 * t + 1]];
            if holds[0] & TRUNCATED != 0 {
                return Err(gpu_error(
                    &format!("ik: IK input #{i}"),
                    "the adapter ended the kernel's time loop early (llvmpipe stops a shader's loops after 65,535 \
                     iterations); its samples are incomplete"
                        .to_string(),
                ));
            }
            let n = traj.angular.len();
            let mut values = Vec::with_capacity(n * width);
            for k in 0..n {
                values.extend((0..width).map(|comp| got[(k * width + comp) * nt + t]));
            }
            outputs.push(IkKernelOutput {
                m,
                values,
                velocity_holds: holds[0] as usize,
                position_holds: holds[1] as usize,
            });
        }
        // Readback: from the end of the kernel (the copy and mapping) through the split.
        timings.readback_s += after_kernel.map_or(0.0, |t| t.elapsed().as_secs_f64());
    }
    timings.chunks = plan.len();
    Ok((outputs, timings))
}

/// Waits until the queue is idle.
fn wait(ctx: &GpuContext) -> Result<()> {
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map(|_| ())
        .map_err(|e| gpu_error("ik: wait for the queue", e.to_string()))
}
