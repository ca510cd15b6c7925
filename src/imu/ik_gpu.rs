//! Batch IMU inverse kinematics on the GPU: what `imu::ik::ik_batch` does with [`crate::compute::Backend::Gpu`].
//! Each input is prepared exactly as the CPU kernel prepares it (`ik::gpu_targets`: bias removal, report mode's
//! Algorithms 4–7) and the chain's geometry is laid out as the compute layer's kernel wants it
//! ([`crate::compute::gpu::ik`], which owns the kernel's types and runs the time loop); the kernel's output is
//! then written as the CPU kernel's [`IkOutput`] (the whole-model trajectory, q̈ by central differences, the
//! rank drops). The kernel's precision and what it does not support are documented there; unsupported
//! configurations are refused here before anything is uploaded.

use super::ik::{
    ACC_MODEL_TIME_CONSTANT_S, Chain, DriftCorrection, GpuTargets, IkInput, IkMode, IkOptions, IkOutput, RankDrop,
    check_options, collect_batch, gpu_targets, use_linear,
};
use crate::compute::gpu::GpuContext;
use crate::compute::gpu::ik::{
    IkGpuTimings, IkKernelJoint, IkKernelOutput, IkKernelSettings, IkKernelTrajectory, MAX_DOF, run_ik_kernel,
};
use crate::linalg::Damping;
use crate::model::{JointKind, Model, Trajectory, Workspace, forward_kinematics, frame_pose};
use crate::signal::{self, EdgeOrder};
use crate::{Error, Result};
use nalgebra::Isometry3;
use std::time::Instant;

fn unsupported(what: String) -> Error {
    Error::Gpu {
        operation: "ik (GPU kernel)".into(),
        message: format!("{what} is not supported by the GPU IK kernel; use the CPU backend"),
    }
}

/// One input ready for the kernel.
struct Prepared {
    targets: GpuTargets,
    base: Isometry3<f64>,
    post: Isometry3<f64>,
    q0: Vec<f64>,
    /// The chain's joints at this input's configuration (only the first input's are used: `pre_c` is constant).
    joints: Vec<IkKernelJoint>,
}

/// The chain's geometry at the workspace's configuration: `pre_c` (c ≥ 1: the frame of joint c before its
/// motion, in body c−1) with each joint's axis and kind; and the pair (base, post) of this configuration.
fn geometry(
    model: &Model,
    chain: &Chain,
    ws: &Workspace,
    sensor: &Isometry3<f64>,
) -> Result<(Vec<IkKernelJoint>, Isometry3<f64>, Isometry3<f64>)> {
    let joints = model.joints();
    let pose = |b: usize| ws.body_poses[b];
    let joint_frame = |b: usize| match joints[b].parent {
        Some(p) => pose(p) * joints[b].placement,
        None => joints[b].placement,
    };
    let mut out = Vec::with_capacity(chain.dof());
    for (c, &b) in chain.joints.iter().enumerate() {
        let pre = if c == 0 { Isometry3::identity() } else { pose(chain.joints[c - 1]).inverse() * joint_frame(b) };
        let (axis, prismatic) = match &joints[b].kind {
            JointKind::Revolute { axis } => (axis.into_inner(), false),
            JointKind::Prismatic { axis } => (axis.into_inner(), true),
            other => {
                return Err(unsupported(format!("joint {:?} of kind {other:?} in the chain", joints[b].name)));
            }
        };
        out.push(IkKernelJoint { pre, axis, prismatic });
    }
    let base = joint_frame(chain.joints[0]);
    let last = *chain.joints.last().expect("a chain has at least one joint");
    let post = pose(last).inverse() * frame_pose(model, ws, chain.to)? * sensor;
    Ok((out, base, post))
}

fn prepare_one(model: &Model, chain: &Chain, input: &IkInput, options: &IkOptions, i: usize) -> Result<Prepared> {
    let mut ws = Workspace::new(model);
    let targets = gpu_targets(model, chain, input, options, &mut ws, &format!(" #{i}"))?;
    forward_kinematics(model, &mut ws, &input.initial_q)?;
    let (joints, base, post) = geometry(model, chain, &ws, &input.sensor)?;
    let q0 = chain.q_index.iter().map(|&qi| input.initial_q[qi]).collect();
    Ok(Prepared { targets, base, post, q0, joints })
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

/// `ik_batch` on the GPU (module docs): one [`IkOutput`] per input, in order.
///
/// Errors: [`Error::Gpu`] for an unsupported configuration, a device failure (with the chunk and sizes) or a
/// trajectory whose f32 integration left the finite range; the CPU kernel's errors for invalid inputs and
/// options, the input's index named.
pub(crate) fn ik_batch(
    ctx: &GpuContext,
    model: &Model,
    chain: &Chain,
    inputs: &[IkInput],
    options: &IkOptions,
) -> Result<Vec<IkOutput>> {
    profile_ik_batch(ctx, model, chain, inputs, options).map(|(out, _)| out)
}

/// `imu::ik::ik_batch` on the GPU with the time of each phase, for benchmarks (`benches/ik.rs`): same results and
/// errors as `ik_batch` with [`crate::compute::Backend::Gpu`]. The readback time includes writing the outputs.
pub fn profile_ik_batch(
    ctx: &GpuContext,
    model: &Model,
    chain: &Chain,
    inputs: &[IkInput],
    options: &IkOptions,
) -> Result<(Vec<IkOutput>, IkGpuTimings)> {
    check_options(options)?;
    check_supported(chain, inputs, options)?;
    if inputs.is_empty() {
        return Ok((Vec::new(), IkGpuTimings::default()));
    }
    let clock = Instant::now();
    let prepared = prepare_all(model, chain, inputs, options)?;
    let prepare_s = clock.elapsed().as_secs_f64();
    let settings = IkKernelSettings {
        report: options.mode == IkMode::Report,
        linear: use_linear(options, chain),
        gravity_correction: options.correction == DriftCorrection::Gravity,
        damping: options.damping,
        velocity_limit: options.velocity_limit,
        position_limit: options.position_limit,
        singular_threshold: options.singular_threshold,
        gain: options.correction_gain,
        leak: options.velocity_leak,
        acc_time_constant_s: ACC_MODEL_TIME_CONSTANT_S,
        gravity: options.gravity,
    };
    let trajectories: Vec<IkKernelTrajectory> = prepared
        .iter()
        .zip(inputs)
        .map(|(p, input)| IkKernelTrajectory {
            base: p.base,
            post: p.post,
            q0: p.q0.clone(),
            angular: &p.targets.angular,
            second: &p.targets.second,
            time: &input.imu.time,
        })
        .collect();
    let (raw, mut timings) = run_ik_kernel(ctx, &prepared[0].joints, &settings, &trajectories)?;
    timings.prepare_s = prepare_s;
    let clock = Instant::now();
    let outputs = raw
        .iter()
        .enumerate()
        .map(|(i, out)| assemble(model, chain, &inputs[i], options, &prepared[i], i, out))
        .collect::<Result<Vec<_>>>()?;
    timings.readback_s += clock.elapsed().as_secs_f64();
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
    collect_batch(results)
}

/// The [`IkOutput`] of input `i` from the kernel's output.
fn assemble(
    model: &Model,
    chain: &Chain,
    input: &IkInput,
    options: &IkOptions,
    prepared: &Prepared,
    i: usize,
    out: &IkKernelOutput,
) -> Result<IkOutput> {
    let imu = &input.imu;
    let n = imu.len();
    let m = chain.dof();
    let (nq, nv) = (model.nq(), model.nv());
    let value = |k: usize, c: usize| if c < m { out.q(k, c) } else { out.qd(k, c - m) };
    if let Some((k, c)) = (0..n).flat_map(|k| (0..2 * m).map(move |c| (k, c))).find(|&(k, c)| !value(k, c).is_finite())
    {
        return Err(Error::Gpu {
            operation: format!("ik: IK input #{i}"),
            message: format!(
                "the f32 integration left the finite range at sample {k} ({} of joint {:?}); the CPU backend \
                 would stop there too",
                if c < m { "q" } else { "q̇" },
                model.joints()[chain.joints[c % m]].name
            ),
        });
    }
    let mut qs = Vec::with_capacity(n * nq);
    for k in 0..n {
        let start = qs.len();
        qs.extend_from_slice(&input.initial_q);
        for (c, &qi) in chain.q_index.iter().enumerate() {
            qs[start + qi] = f64::from(out.q(k, c));
        }
    }
    let dt = imu.sample_period()?;
    let mut v = vec![0.0; n * nv];
    let mut a = vec![0.0; n * nv];
    for (c, &vi) in chain.v_index.iter().enumerate() {
        let col: Vec<f64> = (0..n).map(|k| f64::from(out.qd(k, c))).collect();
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
            let smallest = f64::from(out.smallest_singular_value(k));
            (!(smallest >= threshold)).then(|| RankDrop {
                sample: k,
                time: imu.time[k],
                rank: out.rank(k),
                smallest_singular_value: smallest,
            })
        })
        .collect();
    Ok(IkOutput {
        trajectory: Trajectory { time: imu.time.clone(), nq, nv, q: qs, v, a },
        rank_drops,
        velocity_holds: out.velocity_holds,
        position_holds: out.position_holds,
        cutoff_hz: prepared.targets.cutoff_hz,
    })
}
