//! Host side of `shaders/criteria.wgsl` (CPU twins: `src/compute/cpu/criteria.rs`): the counts (entry point
//! `main`) and the on-device reduction to each query's best repetition (`main` writing per-workgroup partials,
//! `reduce_partials` reducing them per slice, then `best_repetitions`).
//!
//! A database block is uploaded once ([`upload_block`]) in chunks of whole repetitions, each within one storage
//! binding ([`super::GpuContext::max_chunk_bytes`]), and stays resident. Queries go in batches whose buffers fit
//! a binding too. For the reduction, per batch, every chunk runs `main` then `best_repetitions` in one
//! submission, the running best living in a device buffer across chunks; one readback per batch at the end.

use super::chunks::RowChunks;
use super::{GpuContext, Kernel, KernelSource, gpu_error};
use crate::Result;
use crate::compute::BestRepetition;
use crate::compute::BestRepetitions;
use crate::compute::cpu::criteria::Shape;
use bytemuck::{Pod, Zeroable};
use std::ops::Range;
use wgpu::BufferUsages;

/// Queries per workgroup tile (`TILE` in the shader).
const TILE: usize = 8;
/// Repetitions per workgroup of `main` (`REPS` in the shader).
const REPS: usize = 8;
/// `WORKGROUP_SIZE` of both entry points.
const WORKGROUP_SIZE: u32 = 64;
/// "No repetition" in the shader's index fields (`NONE`).
const NONE: u32 = u32::MAX;
/// Partials per workgroup of `reduce_partials` (`SLICE` in the shader).
const SLICE: usize = 1024;

const FLAG_PARTIALS: u32 = 1;
const FLAG_TOTALS: u32 = 2;
const FLAG_FIRST_CHUNK: u32 = 4;

const CRITERIA: KernelSource = KernelSource {
    name: "criteria",
    wgsl: include_str!("../../../shaders/criteria.wgsl"),
    entry_point: "main",
    workgroup_size: WORKGROUP_SIZE,
    // staged: 2048 f32; lane_sums: 512 u32; group_key, group_idx: 64 u32 each.
    workgroup_storage_bytes: (2048 + 512 + 64 + 64) * 4,
};

const CRITERIA_REDUCE: KernelSource = KernelSource {
    name: "criteria.reduce_partials",
    wgsl: include_str!("../../../shaders/criteria.wgsl"),
    entry_point: "reduce_partials",
    workgroup_size: WORKGROUP_SIZE,
    // group_key, group_idx: 64 u32 each.
    workgroup_storage_bytes: (64 + 64) * 4,
};

const CRITERIA_BEST: KernelSource = KernelSource {
    name: "criteria.best_repetitions",
    wgsl: include_str!("../../../shaders/criteria.wgsl"),
    entry_point: "best_repetitions",
    workgroup_size: WORKGROUP_SIZE,
    // group_key, group_idx: 64 u32 each.
    workgroup_storage_bytes: (64 + 64) * 4,
};

/// `Params` of the shader (uniform, 48 bytes).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Params {
    n_reps: u32,
    n_channels: u32,
    len: u32,
    n_queries: u32,
    n_tiles: u32,
    n_groups: u32,
    rep_start: u32,
    n_slices: u32,
    eps: f32,
    flags: u32,
    _pad0: u32,
    _pad1: u32,
}

/// One block `[rep][channel][sample]` uploaded to the device and kept there, in chunks of whole repetitions
/// that each fit one storage binding.
pub(crate) struct ResidentBlock {
    n_reps: usize,
    rep_len: usize,
    chunks: Vec<(Range<usize>, wgpu::Buffer)>,
}

impl ResidentBlock {
    /// Bytes held on the device.
    pub(crate) fn bytes(&self) -> u64 {
        (self.n_reps * self.rep_len * 4) as u64
    }

    /// The chunks: the repetitions each holds and its buffer (`[rep][channel][sample]`).
    pub(super) fn chunks(&self) -> &[(Range<usize>, wgpu::Buffer)] {
        &self.chunks
    }

    /// Repetitions in the largest chunk.
    pub(super) fn max_chunk_reps(&self) -> usize {
        self.chunks.iter().map(|(r, _)| r.len()).max().unwrap_or(1)
    }
}

/// Uploads `block` (`n_reps × rep_len` f32) once.
pub(crate) fn upload_block(ctx: &GpuContext, block: &[f32], n_reps: usize, rep_len: usize) -> Result<ResidentBlock> {
    let rep_bytes = rep_len as u64 * 4;
    if n_reps >= NONE as usize {
        return Err(gpu_error(
            "criteria: upload",
            format!("{n_reps} repetitions in one block; the shader indexes at most {} (u32)", NONE - 1),
        ));
    }
    let chunks = RowChunks::plan("criteria", n_reps, &[("block", rep_bytes)], ctx.max_chunk_bytes())?;
    let operation = format!(
        "criteria: upload of {n_reps} repetitions × {rep_len} f32 ({} bytes) in {} chunk(s)",
        n_reps as u64 * rep_bytes,
        chunks.len()
    );
    ctx.scoped(&operation, || {
        let mut out = Vec::with_capacity(chunks.len());
        for range in chunks.iter() {
            let buffer = ctx.buffer(
                "criteria.block",
                range.len() as u64 * rep_bytes,
                BufferUsages::STORAGE | BufferUsages::COPY_DST,
            )?;
            ctx.queue().write_buffer(
                &buffer,
                0,
                bytemuck::cast_slice(&block[range.start * rep_len..range.end * rep_len]),
            );
            out.push((range, buffer));
        }
        Ok(ResidentBlock { n_reps, rep_len, chunks: out })
    })
}

/// GPU version of [`crate::compute::cpu::criteria::criteria_counts`], same contract (shapes checked by the
/// caller): uploads `block`, then [`counts_resident`].
pub(crate) fn criteria_counts(
    ctx: &GpuContext,
    block: &[f32],
    queries: &[f32],
    shape: Shape,
    eps: f32,
    counts: &mut [u32],
) -> Result<()> {
    let resident = upload_block(ctx, block, shape.n_reps, shape.n_channels * shape.len)?;
    counts_resident(ctx, &resident, queries, shape, eps, counts)
}

/// The largest batch of queries whose every per-query buffer fits one binding: `(buffer name, bytes per
/// query)`. Errors name the buffer and both sizes.
pub(super) fn batch_size(ctx: &GpuContext, n_queries: usize, per_query: &[(&str, u64)]) -> Result<usize> {
    let limit = ctx.max_chunk_bytes();
    let mut batch = n_queries.max(1);
    for &(name, bytes) in per_query {
        if bytes > limit {
            return Err(gpu_error(
                &format!("criteria: {name} buffer"),
                format!("one query takes {bytes} bytes of it, more than the {limit}-byte binding limit"),
            ));
        }
        batch = batch.min(usize::try_from(limit / bytes.max(1)).unwrap_or(usize::MAX));
    }
    Ok(batch.max(1))
}

/// The buffers of one call: queries, counts of one chunk, the reduction's buffers (4-byte placeholders when
/// only counts are wanted) and the parameters.
struct Buffers {
    queries: wgpu::Buffer,
    out: wgpu::Buffer,
    partials: wgpu::Buffer,
    totals: wgpu::Buffer,
    excludes: wgpu::Buffer,
    best: wgpu::Buffer,
    slices: wgpu::Buffer,
    params: wgpu::Buffer,
}

impl Buffers {
    /// Sizes in bytes: `[queries, out, partials, totals, excludes, best, slices]`.
    fn new(ctx: &GpuContext, sizes: [u64; 7]) -> Result<Self> {
        let storage = BufferUsages::STORAGE | BufferUsages::COPY_DST | BufferUsages::COPY_SRC;
        Ok(Buffers {
            queries: ctx.buffer("criteria.queries", sizes[0], BufferUsages::STORAGE | BufferUsages::COPY_DST)?,
            out: ctx.buffer("criteria.out", sizes[1], storage)?,
            partials: ctx.buffer("criteria.partials", sizes[2], storage)?,
            totals: ctx.buffer("criteria.totals", sizes[3], storage)?,
            excludes: ctx.buffer("criteria.excludes", sizes[4], BufferUsages::STORAGE | BufferUsages::COPY_DST)?,
            best: ctx.buffer("criteria.best", sizes[5], storage)?,
            slices: ctx.buffer("criteria.slices", sizes[6], storage)?,
            params: ctx.buffer(
                "criteria.params",
                size_of::<Params>() as u64,
                BufferUsages::UNIFORM | BufferUsages::COPY_DST,
            )?,
        })
    }

    /// Bind groups of `main`, one per chunk (bindings 0–6).
    fn main_groups(&self, ctx: &GpuContext, kernel: &Kernel, resident: &ResidentBlock) -> Vec<wgpu::BindGroup> {
        resident
            .chunks
            .iter()
            .map(|(_, block)| {
                ctx.bind_group(
                    kernel,
                    &[block, &self.queries, &self.out, &self.params, &self.partials, &self.totals, &self.excludes],
                )
            })
            .collect()
    }

    /// The bind group of `reduce_partials` (bindings 3, 4, 8) or `best_repetitions` (2, 3, 7, 8): each entry
    /// point's layout holds only the bindings it uses.
    fn group(&self, ctx: &GpuContext, kernel: &Kernel, bindings: &[u32]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry<'_>> = bindings
            .iter()
            .map(|&binding| {
                let buffer = match binding {
                    2 => &self.out,
                    3 => &self.params,
                    4 => &self.partials,
                    7 => &self.best,
                    8 => &self.slices,
                    _ => unreachable!("criteria.wgsl has no binding {binding} for the reduction"),
                };
                wgpu::BindGroupEntry { binding, resource: buffer.as_entire_binding() }
            })
            .collect();
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(kernel.name),
            layout: &kernel.layout,
            entries: &entries,
        })
    }
}

/// The shader's parameters for queries `0..nq` of a batch against one chunk.
fn params(shape: Shape, chunk: &Range<usize>, nq: usize, eps: f32, flags: u32) -> Params {
    Params {
        n_reps: chunk.len() as u32,
        n_channels: shape.n_channels as u32,
        len: shape.len as u32,
        n_queries: nq as u32,
        n_tiles: nq.div_ceil(TILE) as u32,
        n_groups: chunk.len().div_ceil(REPS) as u32,
        rep_start: chunk.start as u32,
        n_slices: chunk.len().div_ceil(REPS).div_ceil(SLICE) as u32,
        eps,
        flags,
        _pad0: 0,
        _pad1: 0,
    }
}

/// Records one compute pass of `kernel` with `bind_group`, `workgroups` × 1 × 1.
fn pass(encoder: &mut wgpu::CommandEncoder, kernel: &Kernel, bind_group: &wgpu::BindGroup, workgroups: u32) {
    let mut pass =
        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some(kernel.name), timestamp_writes: None });
    pass.set_pipeline(&kernel.pipeline);
    pass.set_bind_group(0, bind_group, &[]);
    pass.dispatch_workgroups(workgroups, 1, 1);
}

/// The counts of `queries` against a resident block: queries go in batches whose buffer, and whose counts for
/// one chunk, fit a binding; per batch and chunk one dispatch, then the chunk's counts are read back and
/// scattered into `counts` (`[query][rep][channel]`).
pub(crate) fn counts_resident(
    ctx: &GpuContext,
    resident: &ResidentBlock,
    queries: &[f32],
    shape: Shape,
    eps: f32,
    counts: &mut [u32],
) -> Result<()> {
    let Shape { n_reps, n_queries, n_channels, len } = shape;
    let rep_len = n_channels * len;
    debug_assert_eq!((resident.n_reps, resident.rep_len), (n_reps, rep_len));
    let query_bytes = rep_len as u64 * 4;
    let out_bytes_per_query = (resident.max_chunk_reps() * n_channels) as u64 * 4;
    let batch = batch_size(ctx, n_queries, &[("queries", query_bytes), ("counts", out_bytes_per_query)])?;
    let setup = format!(
        "criteria: buffers for {n_queries} queries × {n_channels} channels × {len} samples in batches of {batch}"
    );
    let (kernel, buffers, staging) = ctx.scoped(&setup, || {
        let kernel = ctx.kernel(&CRITERIA)?;
        let out_size = batch as u64 * out_bytes_per_query;
        let buffers = Buffers::new(ctx, [batch as u64 * query_bytes, out_size, 4, 4, 4, 4, 4])?;
        let staging = ctx.buffer("criteria.staging", out_size, BufferUsages::MAP_READ | BufferUsages::COPY_DST)?;
        Ok((kernel, buffers, staging))
    })?;
    let bind_groups = buffers.main_groups(ctx, &kernel, resident);

    for q0 in (0..n_queries).step_by(batch) {
        let nq = batch.min(n_queries - q0);
        ctx.queue().write_buffer(
            &buffers.queries,
            0,
            bytemuck::cast_slice(&queries[q0 * rep_len..(q0 + nq) * rep_len]),
        );
        for (index, ((range, _), bind_group)) in resident.chunks.iter().zip(&bind_groups).enumerate() {
            let n_rows = range.len() * n_channels;
            let operation = format!(
                "criteria: counts of queries {q0}..{} of {n_queries}, chunk {}/{} (repetitions {}..{} of {n_reps})",
                q0 + nq,
                index + 1,
                resident.chunks.len(),
                range.start,
                range.end,
            );
            let got: Vec<u32> = ctx.scoped(&operation, || {
                let p = params(shape, range, nq, eps, 0);
                ctx.queue().write_buffer(&buffers.params, 0, bytemuck::bytes_of(&p));
                let n_out = nq * n_rows;
                let items = (p.n_groups as usize).saturating_mul(p.n_tiles as usize);
                ctx.dispatch(&kernel, bind_group, ctx.workgroups(items), |encoder| {
                    encoder.copy_buffer_to_buffer(&buffers.out, 0, &staging, 0, n_out as u64 * 4);
                });
                ctx.read_back(&staging, n_out)
            })?;
            // got: [query of batch][row of chunk]; counts: [query][rep][channel].
            for q in 0..nq {
                let dst = ((q0 + q) * n_reps + range.start) * n_channels;
                counts[dst..dst + n_rows].copy_from_slice(&got[q * n_rows..(q + 1) * n_rows]);
            }
        }
    }
    Ok(())
}

/// GPU version of [`crate::compute::cpu::criteria::best_repetitions`] applied to the counts of `queries` against
/// a resident block (shapes and `excludes` checked by the caller), without reading the counts back: per batch of
/// queries, every chunk runs `main` (counts and per-workgroup partials), `reduce_partials` (per slice of 1,024
/// partials) and `best_repetitions` (merge into the running best) in one submission; then the best — and the
/// totals when `with_totals` — are read back once.
pub(crate) fn best_resident(
    ctx: &GpuContext,
    resident: &ResidentBlock,
    queries: &[f32],
    shape: Shape,
    eps: f32,
    excludes: &[Option<usize>],
    with_totals: bool,
) -> Result<BestRepetitions> {
    let Shape { n_reps, n_queries, n_channels, len } = shape;
    let rep_len = n_channels * len;
    debug_assert_eq!((resident.n_reps, resident.rep_len), (n_reps, rep_len));
    let max_chunk_reps = resident.max_chunk_reps();
    let best_len = 2 + n_channels;
    let mut per_query = vec![
        ("queries", rep_len as u64 * 4),
        ("counts", (max_chunk_reps * n_channels) as u64 * 4),
        ("partials", max_chunk_reps.div_ceil(REPS) as u64 * 8),
        ("slices", max_chunk_reps.div_ceil(REPS).div_ceil(SLICE) as u64 * 8),
        ("best", best_len as u64 * 4),
        ("excludes", 4),
    ];
    if with_totals {
        per_query.push(("totals", max_chunk_reps as u64 * 4));
    }
    let mut batch = batch_size(ctx, n_queries, &per_query)?;
    // The totals of all chunks gather in one readback buffer, `[chunk][query][rep of chunk]` (not a binding, so
    // only max_buffer_size bounds it).
    let totals_bytes_per_query = n_reps as u64 * 4;
    if with_totals {
        let max_buffer = ctx.limits().max_buffer_size;
        if totals_bytes_per_query > max_buffer {
            return Err(gpu_error(
                "criteria: totals readback buffer",
                format!(
                    "one query's totals take {totals_bytes_per_query} bytes, more than max_buffer_size {max_buffer}"
                ),
            ));
        }
        batch = batch.min(usize::try_from(max_buffer / totals_bytes_per_query).unwrap_or(usize::MAX)).max(1);
    }
    let size = |name: &str| per_query.iter().find(|(n, _)| *n == name).map_or(4, |&(_, b)| b * batch as u64);
    let setup = format!(
        "criteria: reduction buffers for {n_queries} queries × {n_channels} channels × {len} samples against {n_reps} \
         repetitions in batches of {batch}{}",
        if with_totals { ", with totals" } else { "" }
    );
    let (kernels, buffers, staging_best, staging_totals) = ctx.scoped(&setup, || {
        let kernels = [ctx.kernel(&CRITERIA)?, ctx.kernel(&CRITERIA_REDUCE)?, ctx.kernel(&CRITERIA_BEST)?];
        let buffers = Buffers::new(
            ctx,
            [
                size("queries"),
                size("counts"),
                size("partials"),
                size("totals"),
                size("excludes"),
                size("best"),
                size("slices"),
            ],
        )?;
        let read = BufferUsages::MAP_READ | BufferUsages::COPY_DST;
        let staging_best = ctx.buffer("criteria.staging_best", size("best"), read)?;
        let staging_totals = ctx.buffer(
            "criteria.staging_totals",
            if with_totals { batch as u64 * totals_bytes_per_query } else { 4 },
            read,
        )?;
        Ok((kernels, buffers, staging_best, staging_totals))
    })?;
    let [kernel, reduce_kernel, best_kernel] = &kernels;
    let main_groups = buffers.main_groups(ctx, kernel, resident);
    let reduce_group = buffers.group(ctx, reduce_kernel, &[3, 4, 8]);
    let best_group = buffers.group(ctx, best_kernel, &[2, 3, 7, 8]);

    let mut best = Vec::with_capacity(n_queries);
    let mut totals = with_totals.then(|| vec![0u32; n_queries * n_reps]);
    for q0 in (0..n_queries).step_by(batch) {
        let nq = batch.min(n_queries - q0);
        let operation = format!(
            "criteria: best repetitions of queries {q0}..{} of {n_queries} over {} chunk(s) of {n_reps} repetitions",
            q0 + nq,
            resident.chunks.len(),
        );
        let (got_best, got_totals) = ctx.scoped(&operation, || {
            let queue = ctx.queue();
            queue.write_buffer(&buffers.queries, 0, bytemuck::cast_slice(&queries[q0 * rep_len..(q0 + nq) * rep_len]));
            let exclude: Vec<u32> = (q0..q0 + nq)
                .map(|q| match excludes.get(q).copied().flatten() {
                    Some(r) if r < n_reps => r as u32,
                    _ => NONE,
                })
                .collect();
            queue.write_buffer(&buffers.excludes, 0, bytemuck::cast_slice(&exclude));
            let n_chunks = resident.chunks.len();
            for (index, ((range, _), main_group)) in resident.chunks.iter().zip(&main_groups).enumerate() {
                let mut flags = FLAG_PARTIALS;
                if with_totals {
                    flags |= FLAG_TOTALS;
                }
                if index == 0 {
                    flags |= FLAG_FIRST_CHUNK;
                }
                let p = params(shape, range, nq, eps, flags);
                // Queue writes are ordered with the submissions: each chunk's submission sees its own params.
                queue.write_buffer(&buffers.params, 0, bytemuck::bytes_of(&p));
                let mut encoder =
                    ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("criteria.best") });
                let items = (p.n_groups as usize).saturating_mul(p.n_tiles as usize);
                pass(&mut encoder, kernel, main_group, ctx.workgroups(items));
                let slices = nq.saturating_mul(p.n_slices as usize);
                pass(&mut encoder, reduce_kernel, &reduce_group, ctx.workgroups(slices));
                pass(&mut encoder, best_kernel, &best_group, ctx.workgroups(nq));
                if with_totals {
                    // This chunk's totals, [query][rep of chunk], before the next chunk overwrites them.
                    let (offset, bytes) = ((nq * range.start) as u64 * 4, (nq * range.len()) as u64 * 4);
                    encoder.copy_buffer_to_buffer(&buffers.totals, 0, &staging_totals, offset, bytes);
                }
                if index + 1 == n_chunks {
                    encoder.copy_buffer_to_buffer(&buffers.best, 0, &staging_best, 0, (nq * best_len) as u64 * 4);
                }
                queue.submit([encoder.finish()]);
            }
            let got_best: Vec<u32> = ctx.read_back(&staging_best, nq * best_len)?;
            let got_totals: Vec<u32> =
                if with_totals { ctx.read_back(&staging_totals, nq * n_reps)? } else { Vec::new() };
            Ok((got_best, got_totals))
        })?;
        for b in got_best.chunks_exact(best_len) {
            best.push((b[1] != NONE).then(|| BestRepetition {
                repetition: b[1] as usize,
                total: u64::from(b[0]),
                counts: b[2..].to_vec(),
            }));
        }
        if let Some(totals) = totals.as_mut() {
            // got_totals: [chunk][query of batch][rep of chunk]; totals: [query][rep].
            for (range, _) in &resident.chunks {
                let chunk = &got_totals[nq * range.start..nq * range.end];
                for (q, row) in chunk.chunks_exact(range.len()).enumerate() {
                    let dst = (q0 + q) * n_reps + range.start;
                    totals[dst..dst + range.len()].copy_from_slice(row);
                }
            }
        }
    }
    Ok(BestRepetitions { best, totals })
}
