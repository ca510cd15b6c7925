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

/// GPU version of [`crate::compute::cpu::criteria::criteria_counts`], same contract (shapes checked by the
/// caller): fills `counts` `[query][rep][channel]`.
///
/// Queries go in batches whose buffer fits one binding; for each batch the repetitions are processed in chunks
/// (see [`RowChunks`]) through one reusable set of buffers: upload the chunk, dispatch, read its counts back and
/// scatter them. The block is uploaded once per query batch (one batch unless the queries alone exceed a
/// binding). A database resident on the device across calls is not implemented yet.
pub(crate) fn criteria_counts(
    ctx: &GpuContext,
    block: &[f32],
    queries: &[f32],
    shape: Shape,
    eps: f32,
    counts: &mut [u32],
) -> Result<()> {
    let Shape { n_reps, n_queries, n_channels, len } = shape;
    let rep_len = n_channels * len;
    let query_bytes = rep_len as u64 * 4;
    let limit = ctx.max_chunk_bytes();
    // Queries per batch: they must fit one binding, and so must one repetition's counts for all of them.
    let batch = usize::try_from((limit / query_bytes.max(1)).min(limit / (n_channels as u64 * 4).max(1)))
        .unwrap_or(usize::MAX)
        .clamp(1, n_queries);
    let rep_bytes = rep_len as u64 * 4;
    let out_bytes_per_rep = batch as u64 * n_channels as u64 * 4;
    let chunks = RowChunks::plan("criteria", n_reps, &[("block", rep_bytes), ("out", out_bytes_per_rep)], limit)?;
    let cap = chunks.rows_per_chunk();
    let setup = format!(
        "criteria: set-up for {n_reps} repetitions × {n_channels} channels × {len} samples against {n_queries} \
         queries, {} repetition chunk(s) of at most {cap} and query batches of {batch}",
        chunks.len()
    );
    let (kernel, block_buf, query_buf, out_buf, staging, params, bind_group) = ctx.scoped(&setup, || {
        let kernel = ctx.kernel(&CRITERIA)?;
        let block_buf =
            ctx.buffer("criteria.block", cap as u64 * rep_bytes, BufferUsages::STORAGE | BufferUsages::COPY_DST)?;
        let query_buf =
            ctx.buffer("criteria.queries", batch as u64 * query_bytes, BufferUsages::STORAGE | BufferUsages::COPY_DST)?;
        let out_size = cap as u64 * out_bytes_per_rep;
        let out_buf = ctx.buffer("criteria.out", out_size, BufferUsages::STORAGE | BufferUsages::COPY_SRC)?;
        let staging = ctx.buffer("criteria.staging", out_size, BufferUsages::MAP_READ | BufferUsages::COPY_DST)?;
        let params =
            ctx.buffer("criteria.params", size_of::<Params>() as u64, BufferUsages::UNIFORM | BufferUsages::COPY_DST)?;
        let bind_group = ctx.bind_group(&kernel, &[&block_buf, &query_buf, &out_buf, &params]);
        Ok((kernel, block_buf, query_buf, out_buf, staging, params, bind_group))
    })?;

    for q0 in (0..n_queries).step_by(batch) {
        let nq = batch.min(n_queries - q0);
        ctx.queue().write_buffer(&query_buf, 0, bytemuck::cast_slice(&queries[q0 * rep_len..(q0 + nq) * rep_len]));
        for (index, range) in chunks.iter().enumerate() {
            let reps = range.len();
            let n_rows = reps * n_channels;
            let operation = format!(
                "criteria: queries {q0}..{} of {n_queries}, chunk {}/{} (repetitions {}..{} of {n_reps}, {} bytes)",
                q0 + nq,
                index + 1,
                chunks.len(),
                range.start,
                range.end,
                reps as u64 * rep_bytes
            );
            let got: Vec<u32> = ctx.scoped(&operation, || {
                ctx.queue().write_buffer(
                    &block_buf,
                    0,
                    bytemuck::cast_slice(&block[range.start * rep_len..range.end * rep_len]),
                );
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
                ctx.dispatch(&kernel, &bind_group, ctx.workgroups(n_rows.saturating_mul(n_tiles)), |encoder| {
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
