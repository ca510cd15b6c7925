//! Host side of `shaders/criteria.wgsl` (CPU twin: `src/compute/cpu/criteria.rs`).

use super::chunks::RowChunks;
use super::{GpuContext, KernelSource};
use crate::Result;
use crate::compute::cpu::criteria::Shape;
use bytemuck::{Pod, Zeroable};
use wgpu::BufferUsages;

/// Queries per workgroup tile (`TILE` in the shader).
const TILE: usize = 8;

const CRITERIA: KernelSource = KernelSource {
    name: "criteria",
    wgsl: include_str!("../../../shaders/criteria.wgsl"),
    entry_point: "main",
    workgroup_size: 64,
    // partial: TILE × 64 u32.
    workgroup_storage_bytes: (TILE * 64 * 4) as u32,
};

/// `Params` of the shader (uniform, 32 bytes).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Params {
    n_rows: u32,
    n_channels: u32,
    len: u32,
    n_queries: u32,
    n_tiles: u32,
    eps: f32,
    _pad0: u32,
    _pad1: u32,
}

/// One block `[rep][channel][sample]` uploaded to the device and kept there, in chunks of whole repetitions
/// that each fit one storage binding.
pub(crate) struct ResidentBlock {
    n_reps: usize,
    rep_len: usize,
    chunks: Vec<(std::ops::Range<usize>, wgpu::Buffer)>,
}

impl ResidentBlock {
    /// Bytes held on the device.
    pub(crate) fn bytes(&self) -> u64 {
        (self.n_reps * self.rep_len * 4) as u64
    }
}

/// Uploads `block` (`n_reps × rep_len` f32) once.
pub(crate) fn upload_block(ctx: &GpuContext, block: &[f32], n_reps: usize, rep_len: usize) -> Result<ResidentBlock> {
    let rep_bytes = rep_len as u64 * 4;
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
    let limit = ctx.max_chunk_bytes();
    let max_chunk_reps = resident.chunks.iter().map(|(r, _)| r.len()).max().unwrap_or(1) as u64;
    let out_bytes_per_query = max_chunk_reps * n_channels as u64 * 4;
    if out_bytes_per_query > limit {
        return Err(super::gpu_error(
            "criteria: counts buffer",
            format!(
                "one query's counts for a chunk take {out_bytes_per_query} bytes, more than the {limit}-byte binding limit"
            ),
        ));
    }
    let batch = usize::try_from((limit / query_bytes.max(1)).min(limit / out_bytes_per_query.max(1)))
        .unwrap_or(usize::MAX)
        .clamp(1, n_queries);
    let setup = format!(
        "criteria: buffers for {n_queries} queries × {n_channels} channels × {len} samples in batches of {batch}"
    );
    let (kernel, query_buf, out_buf, staging, params) = ctx.scoped(&setup, || {
        let kernel = ctx.kernel(&CRITERIA)?;
        let query_buf =
            ctx.buffer("criteria.queries", batch as u64 * query_bytes, BufferUsages::STORAGE | BufferUsages::COPY_DST)?;
        let out_size = batch as u64 * out_bytes_per_query;
        let out_buf = ctx.buffer("criteria.out", out_size, BufferUsages::STORAGE | BufferUsages::COPY_SRC)?;
        let staging = ctx.buffer("criteria.staging", out_size, BufferUsages::MAP_READ | BufferUsages::COPY_DST)?;
        let params =
            ctx.buffer("criteria.params", size_of::<Params>() as u64, BufferUsages::UNIFORM | BufferUsages::COPY_DST)?;
        Ok((kernel, query_buf, out_buf, staging, params))
    })?;
    let bind_groups: Vec<wgpu::BindGroup> = resident
        .chunks
        .iter()
        .map(|(_, block_buf)| ctx.bind_group(&kernel, &[block_buf, &query_buf, &out_buf, &params]))
        .collect();

    for q0 in (0..n_queries).step_by(batch) {
        let nq = batch.min(n_queries - q0);
        ctx.queue().write_buffer(&query_buf, 0, bytemuck::cast_slice(&queries[q0 * rep_len..(q0 + nq) * rep_len]));
        for (index, ((range, _), bind_group)) in resident.chunks.iter().zip(&bind_groups).enumerate() {
            let reps = range.len();
            let n_rows = reps * n_channels;
            let operation = format!(
                "criteria: queries {q0}..{} of {n_queries}, chunk {}/{} (repetitions {}..{} of {n_reps})",
                q0 + nq,
                index + 1,
                resident.chunks.len(),
                range.start,
                range.end,
            );
            let got: Vec<u32> = ctx.scoped(&operation, || {
                let n_tiles = nq.div_ceil(TILE);
                let p = Params {
                    n_rows: n_rows as u32,
                    n_channels: n_channels as u32,
                    len: len as u32,
                    n_queries: nq as u32,
                    n_tiles: n_tiles as u32,
                    eps,
                    _pad0: 0,
                    _pad1: 0,
                };
                ctx.queue().write_buffer(&params, 0, bytemuck::bytes_of(&p));
                let n_out = nq * n_rows;
                ctx.dispatch(&kernel, bind_group, ctx.workgroups(n_rows.saturating_mul(n_tiles)), |encoder| {
                    encoder.copy_buffer_to_buffer(&out_buf, 0, &staging, 0, n_out as u64 * 4);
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
