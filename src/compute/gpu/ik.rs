//! Host side of `shaders/ik.wgsl`: batch IMU inverse kinematics (report Algorithm 2) on the GPU, the twin of
//! `ik_with` in `src/imu/ik.rs` (reached through [`crate::imu::ik::ik_batch`] with [`crate::compute::Backend::Gpu`]).
//!
//! ## Split
//! The CPU prepares each input exactly as [`crate::imu::ik::ik`] does (bias removal, report mode's Algorithms
//! 4–7) and the chain's constant geometry: per trajectory the `base` (world from the first chain joint's frame,
//! the held joints above the chain at the input's `initial_q`) and `post` (the last chain body to the sensor:
//! fixed joints, the `to` frame's placement, `to_frame_from_sensor`); once per batch, between consecutive chain
//! joints, the constant placement `pre_c`. The device runs the time loop: forward kinematics, the Jacobian, the
//! drift correction, the damped least-squares solve (one-sided Jacobi SVD, adaptive or constant λ as
//! [`crate::linalg::damped_pseudo_inverse`] defines it), Heun's predictor–corrector (default mode) or the
//! one-sample lag (report mode), the continuity and joint limits and the trapezoid. The host then writes the
//! whole-model trajectory, q̈ by central differences (as the CPU), and the rank drops from the per-sample
//! σ_min and rank.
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
//! A parent sensor ([`crate::imu::ik::IkInput::parent`], two-sensor relative chains), the default mode's
//! [`crate::imu::ik::DriftCorrection::Estimate`] (the estimates' quaternion logarithm is not in the kernel), and
//! chains of more than `MAX_DOF` (8) joints.
//!
//! ## Chunking
//! Trajectories are processed in chunks so that every binding (targets `[sample][2][trajectory]` vec4,
//! outputs `[sample][2m + 2][trajectory]` f32, headers) stays within [`GpuContext::max_chunk_bytes`]; one
//! dispatch per chunk, grid-stride over its trajectories within `max_compute_workgroups_per_dimension`.

use super::chunks::RowChunks;
use super::{GpuContext, KernelSource, gpu_error};
use crate::imu::ik::{
    ACC_MODEL_TIME_CONSTANT_S, Chain, DriftCorrection, GpuTargets, IkInput, IkMode, IkOptions, IkOutput, RankDrop,
    check_options, gpu_targets, use_linear,
};
use crate::linalg::Damping;
use crate::model::{JointKind, Model, Trajectory, Workspace, forward_kinematics, frame_pose};
use crate::signal::{self, EdgeOrder};
use crate::{Error, Result};
use bytemuck::{Pod, Zeroable};
use nalgebra::Isometry3;
use std::time::Instant;
use wgpu::BufferUsages;

/// Most joints in a chain (`MAX_DOF` in the shader).
pub(crate) const MAX_DOF: usize = 8;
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

/// The chain buffer, `base` and `post` (see [`geometry`]).
type Geometry = (Vec<[f32; 4]>, Isometry3<f64>, Isometry3<f64>);

/// The chain's geometry at the workspace's configuration: `pre_c` (c ≥ 1: the frame of joint c before its
/// motion, in body c−1) with each joint's axis and kind, as the chain buffer lays them out; and the pair
/// (base, post) of this configuration.
fn geometry(model: &Model, chain: &Chain, ws: &Workspace, sensor: &Isometry3<f64>) -> Result<Geometry> {
    let joints = model.joints();
    let pose = |b: usize| ws.body_poses[b];
    let joint_frame = |b: usize| match joints[b].parent {
        Some(p) => pose(p) * joints[b].placement,
        None => joints[b].placement,
    };
    let mut buf = Vec::with_capacity(chain.dof() * JOINT);
    for (c, &b) in chain.joints.iter().enumerate() {
        let pre = if c == 0 { Isometry3::identity() } else { pose(chain.joints[c - 1]).inverse() * joint_frame(b) };
        push_isometry(&mut buf, &pre);
        let (axis, kind) = match &joints[b].kind {
            JointKind::Revolute { axis } => (axis.into_inner(), 0.0),
            JointKind::Prismatic { axis } => (axis.into_inner(), 1.0),
            other => {
                return Err(unsupported(format!("joint {:?} of kind {other:?} in the chain", joints[b].name)));
            }
        };
        buf.push([axis[0] as f32, axis[1] as f32, axis[2] as f32, kind]);
    }
    let base = joint_frame(chain.joints[0]);
    let last = *chain.joints.last().expect("a chain has at least one joint");
    let post = pose(last).inverse() * frame_pose(model, ws, chain.to)? * sensor;
    Ok((buf, base, post))
}

/// One input ready for upload.
struct Prepared {
    targets: GpuTargets,
    /// HEADER vec4.
    header: Vec<[f32; 4]>,
    /// The chain buffer at this input's configuration (only the first input's is uploaded; pre_c is constant).
    chain: Vec<[f32; 4]>,
}

fn prepare_one(model: &Model, chain: &Chain, input: &IkInput, options: &IkOptions, i: usize) -> Result<Prepared> {
    let mut ws = Workspace::new(model);
    let targets = gpu_targets(model, chain, input, options, &mut ws, &format!(" #{i}"))?;
    forward_kinematics(model, &mut ws, &input.initial_q)?;
    let (chain_buf, base, post) = geometry(model, chain, &ws, &input.sensor)?;
    let mut header = Vec::with_capacity(HEADER);
    push_isometry(&mut header, &base);
    push_isometry(&mut header, &post);
    let mut q0 = [0f32; MAX_DOF];
    for (c, &qi) in chain.q_index.iter().enumerate() {
        q0[c] = input.initial_q[qi] as f32;
    }
    header.push([q0[0], q0[1], q0[2], q0[3]]);
    header.push([q0[4], q0[5], q0[6], q0[7]]);
    // The sample count travels as an f32, exact below 2^24.
    let n = input.imu.len();
    if n >= 1 << 24 {
        return Err(unsupported(format!("IK input #{i}: {n} samples (at most 2^24 − 1 per trajectory)")));
    }
    header.push([n as f32, 0.0, 0.0, 0.0]);
    Ok(Prepared { targets, header, chain: chain_buf })
}

/// What the kernel does not do, and the damping check `damped_pseudo_inverse` would make at the first step.
fn check_supported(chain: &Chain, inputs: &[IkInput], options: &IkOptions) -> Result<()> {
    if chain.dof() > MAX_DOF {
        return Err(unsupported(format!("chain {} with {} joints (at most {MAX_DOF})", chain.name, chain.dof())));
    }
    if options.mode == IkMode::Default
        && let DriftCorrection::Estimate { method, .. } = options.correction
    {
        return Err(unsupported(format!("drift correction Estimate ({method:?} orientation estimates)")));
    }
    if options.mode == IkMode::Default
        && let DriftCorrection::GravityMagnetometer { .. } = options.correction
    {
        return Err(unsupported("drift correction GravityMagnetometer (the magnetometer heading loop)".to_string()));
    }
    if let Some(i) = inputs.iter().position(|input| input.parent.is_some()) {
        return Err(unsupported(format!("IK input #{i}: a parent sensor (two-sensor relative chain {})", chain.name)));
    }
    match options.damping {
        Damping::Constant(l) if !(l >= 0.0) || !l.is_finite() => {
            Err(Error::invalid("damping λ", format!("must be a finite number >= 0, found {l}")))
        }
        Damping::Adaptive { threshold, lambda_max }
            if !(threshold > 0.0) || !(lambda_max >= 0.0) || !threshold.is_finite() || !lambda_max.is_finite() =>
        {
            Err(Error::invalid(
                "adaptive damping",
                format!("threshold must be > 0 and lambda_max >= 0, found {threshold} and {lambda_max}"),
            ))
        }
        _ => Ok(()),
    }
}

/// [`crate::imu::ik::ik_batch`] on the GPU (module docs): one [`IkOutput`] per input, in order.
///
/// Errors: [`Error::Gpu`] for an unsupported configuration (module docs), a device failure (with the chunk and
/// sizes) or a trajectory whose f32 integration left the finite range; the CPU kernel's errors for invalid
/// inputs and options, the input's index named.
pub(crate) fn ik_batch(
    ctx: &GpuContext,
    model: &Model,
    chain: &Chain,
    inputs: &[IkInput],
    options: &IkOptions,
) -> Result<Vec<IkOutput>> {
    profile_ik_batch(ctx, model, chain, inputs, options).map(|(out, _)| out)
}

/// Where the time of one [`profile_ik_batch`] went, s (wall clock on the host; the device phases wait for the
/// queue, so each includes its own submission).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IkGpuTimings {
    /// Target preparation on the CPU (bias removal, report processing, geometry), all cores.
    pub prepare_s: f64,
    /// Layout of the chunks' buffers on the host and their upload, until the queue has them.
    pub upload_s: f64,
    /// The kernel, from submission until the queue is idle.
    pub kernel_s: f64,
    /// Copy to the staging buffers, mapping, and assembly of the outputs (q̈ by central differences).
    pub readback_s: f64,
    /// Chunks dispatched.
    pub chunks: usize,
}

/// [`crate::imu::ik::ik_batch`] on the GPU with the time of each phase, for benchmarks (`benches/ik.rs`):
/// same results and errors as `ik_batch` with [`crate::compute::Backend::Gpu`].
pub fn profile_ik_batch(
    ctx: &GpuContext,
    model: &Model,
    chain: &Chain,
    inputs: &[IkInput],
    options: &IkOptions,
) -> Result<(Vec<IkOutput>, IkGpuTimings)> {
    let mut timings = IkGpuTimings::default();
    check_options(options)?;
    check_supported(chain, inputs, options)?;
    if inputs.is_empty() {
        return Ok((Vec::new(), timings));
    }
    let clock = Instant::now();
    let prepared = prepare_all(model, chain, inputs, options)?;
    timings.prepare_s = clock.elapsed().as_secs_f64();
    let m = chain.dof();
    let n_max = inputs.iter().map(|i| i.imu.len()).max().unwrap_or(0);
    let width = 2 * m + 2;
    let target_bytes = (n_max * 2 * 16) as u64;
    let out_bytes = (n_max * width * 4) as u64;
    let plan = RowChunks::plan(
        "ik",
        inputs.len(),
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
    let linear = use_linear(options, chain);
    let (damping_kind, lambda, damp_threshold) = match options.damping {
        Damping::Constant(l) => (0, l, 1.0),
        Damping::Adaptive { threshold, lambda_max } => (1, lambda_max, threshold),
    };
    let g = options.gravity;
    let params_template = Params {
        n_traj: 0,
        n_max: n_max as u32,
        m: m as u32,
        rows: if linear { 6 } else { 3 },
        report: u32::from(options.mode == IkMode::Report),
        linear: u32::from(linear),
        correction: u32::from(options.correction == DriftCorrection::Gravity),
        damping_kind,
        has_vlim: u32::from(options.velocity_limit.is_some()),
        has_plim: u32::from(options.position_limit.is_some()),
        k_start: 0,
        k_end: 0,
        vlim: options.velocity_limit.unwrap_or(0.0) as f32,
        plim: options.position_limit.unwrap_or(0.0) as f32,
        lambda: lambda as f32,
        damp_threshold: damp_threshold as f32,
        singular_threshold: options.singular_threshold as f32,
        gain: options.correction_gain as f32,
        leak: options.velocity_leak as f32,
        tau: ACC_MODEL_TIME_CONSTANT_S as f32,
        gravity: [g[0] as f32, g[1] as f32, g[2] as f32, 0.0],
    };
    let setup = format!(
        "ik: buffers for {} trajectories × {n_max} samples × {m} joints in chunks of {per} ({} chunk(s), {} + {} \
         bytes per trajectory)",
        inputs.len(),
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
            ctx.queue().write_buffer(&chain_buf, 0, bytemuck::cast_slice(&prepared[0].chain));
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

    let mut outputs = Vec::with_capacity(inputs.len());
    for (index, range) in plan.iter().enumerate() {
        let nt = range.len();
        let operation = format!(
            "ik: chunk {}/{} (trajectories {}..{} of {}, {n_max} samples, {m} joints)",
            index + 1,
            plan.len(),
            range.start,
            range.end,
            inputs.len()
        );
        let chunk = &prepared[range.clone()];
        let clock = Instant::now();
        let mut after_kernel = None;
        let (got, got_holds): (Vec<f32>, Vec<u32>) = ctx.scoped(&operation, || {
            let header_data: Vec<[f32; 4]> = chunk.iter().flat_map(|p| p.header.iter().copied()).collect();
            // [sample][2][trajectory], zero past each trajectory's end.
            let mut target_data = vec![[0f32; 4]; n_max * 2 * nt];
            for (t, p) in chunk.iter().enumerate() {
                let time = &inputs[range.start + t].imu.time;
                for k in 0..p.targets.angular.len() {
                    let w = p.targets.angular[k];
                    let s = p.targets.second[k];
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
        for (t, p) in chunk.iter().enumerate() {
            let i = range.start + t;
            let value = |k: usize, comp: usize| got[(k * width + comp) * nt + t];
            outputs.push(assemble(
                model,
                chain,
                &inputs[i],
                options,
                p,
                i,
                value,
                [got_holds[2 * t], got_holds[2 * t + 1]],
            )?);
        }
        // Readback: from the end of the kernel (the copy and mapping) through the assembly.
        timings.readback_s += after_kernel.map_or(0.0, |t| t.elapsed().as_secs_f64());
    }
    timings.chunks = plan.len();
    Ok((outputs, timings))
}

/// Prepares every input on all cores (contiguous blocks, as the CPU batch does); the first error wins.
fn prepare_all(model: &Model, chain: &Chain, inputs: &[IkInput], options: &IkOptions) -> Result<Vec<Prepared>> {
    let threads = crate::compute::available_threads().clamp(1, inputs.len().max(1));
    let block = inputs.len().div_ceil(threads).max(1);
    let mut results: Vec<Option<Result<Prepared>>> = (0..inputs.len()).map(|_| None).collect();
    std::thread::scope(|s| {
        for (b, (ins, outs)) in inputs.chunks(block).zip(results.chunks_mut(block)).enumerate() {
            s.spawn(move || {
                for (j, (input, out)) in ins.iter().zip(outs.iter_mut()).enumerate() {
                    *out = Some(prepare_one(model, chain, input, options, b * block + j));
                }
            });
        }
    });
    crate::imu::ik::collect_batch(results)
}

/// The [`IkOutput`] of input `i` from the kernel's values (`value(k, component)` of the output layout).
#[allow(clippy::too_many_arguments)] // the pieces of one result
fn assemble(
    model: &Model,
    chain: &Chain,
    input: &IkInput,
    options: &IkOptions,
    prepared: &Prepared,
    i: usize,
    value: impl Fn(usize, usize) -> f32,
    holds: [u32; 2],
) -> Result<IkOutput> {
    let imu = &input.imu;
    let n = imu.len();
    let m = chain.dof();
    let (nq, nv) = (model.nq(), model.nv());
    if holds[0] & TRUNCATED != 0 {
        return Err(gpu_error(
            &format!("ik: IK input #{i}"),
            "the adapter ended the kernel's time loop early (llvmpipe stops a shader's loops after 65,535 \
             iterations); its samples are incomplete"
                .to_string(),
        ));
    }
    if let Some((k, c)) = (0..n).flat_map(|k| (0..2 * m).map(move |c| (k, c))).find(|&(k, c)| !value(k, c).is_finite())
    {
        return Err(gpu_error(
            &format!("ik: IK input #{i}"),
            format!(
                "the f32 integration left the finite range at sample {k} ({} of joint {:?}); the CPU backend \
                 would stop there too",
                if c < m { "q" } else { "q̇" },
                model.joints()[chain.joints[c % m]].name
            ),
        ));
    }
    let mut qs = Vec::with_capacity(n * nq);
    for k in 0..n {
        let start = qs.len();
        qs.extend_from_slice(&input.initial_q);
        for (c, &qi) in chain.q_index.iter().enumerate() {
            qs[start + qi] = f64::from(value(k, c));
        }
    }
    let dt = imu.sample_period()?;
    let mut v = vec![0.0; n * nv];
    let mut a = vec![0.0; n * nv];
    for (c, &vi) in chain.v_index.iter().enumerate() {
        let col: Vec<f64> = (0..n).map(|k| f64::from(value(k, m + c))).collect();
        let acc = signal::gradient_uniform(&col, dt, EdgeOrder::First)?;
        for k in 0..n {
            v[k * nv + vi] = col[k];
            a[k * nv + vi] = acc[k];
        }
    }
    // Default mode notes every sample (q̇(0) and each corrector); report mode samples 0..n−1 (the lag).
    let noted = if options.mode == IkMode::Report { n - 1 } else { n };
    let threshold = options.singular_threshold;
    let rank_drops = (0..noted)
        .filter_map(|k| {
            let smallest = f64::from(value(k, 2 * m));
            (!(smallest >= threshold)).then(|| RankDrop {
                sample: k,
                time: imu.time[k],
                rank: value(k, 2 * m + 1) as usize,
                smallest_singular_value: smallest,
            })
        })
        .collect();
    Ok(IkOutput {
        trajectory: Trajectory { time: imu.time.clone(), nq, nv, q: qs, v, a },
        rank_drops,
        velocity_holds: holds[0] as usize,
        position_holds: holds[1] as usize,
        cutoff_hz: prepared.targets.cutoff_hz,
    })
}

/// Waits until the queue is idle.
fn wait(ctx: &GpuContext) -> Result<()> {
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map(|_| ())
        .map_err(|e| gpu_error("ik: wait for the queue", e.to_string()))
}
