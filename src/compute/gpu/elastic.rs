//! Host side of `shaders/elastic.wgsl` (CPU twin: `src/compute/cpu/elastic.rs`): the elastic counts of a batch
//! of queries against a block made resident by [`super::criteria::upload_block`] (the plain kernel's chunks of
//! whole repetitions), one invocation per query × repetition × channel, one dispatch per ε, batch and chunk.

use super::criteria::{ResidentBlock, batch_size};
use super::{GpuContext, KernelSource};
use crate::Result;
use crate::compute::cpu::criteria::Shape;
use crate::compute::elastic::{GPU_MAX_BAND, SOFTWARE_LOOP_BUDGET};
use bytemuck::{Pod, Zeroable};
use wgpu::BufferUsages;

/// `WORKGROUP_SIZE` of the shader.
const WORKGROUP_SIZE: u32 = 64;

const ELASTIC: KernelSource = KernelSource {
    name: "elastic",
    wgsl: include_str!("../../../shaders/elastic.wgsl"),
    entry_point: "main",
    workgroup_size: WORKGROUP_SIZE,
    workgroup_storage_bytes: 0,
};

/// `Params` of the shader (uniform, 32 bytes).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Params {
    n_reps: u32,
    n_channels: u32,
    len: u32,
    n_queries: u32,
    band: u32,
    eps: f32,
    _pad0: u32,
    _pad1: u32,
}

/// The loop iterations of one invocation: the column loop, the window's words per column, the ring's entries
/// and exits.
pub(crate) fn loop_iterations(len: usize, band: usize) -> usize {
    let window = 2 * band.min(len) + 1;
    len * (window.div_ceil(32) + 2) + 2 * len.div_ceil(32) + 2
}

/// Whether the kernel runs this shape on `ctx` (see [`crate::compute::elastic::elastic_counts`]).
pub(crate) fn runs(ctx: &GpuContext, len: usize, band: usize) -> bool {
    band.min(len) <= GPU_MAX_BAND && (!ctx.is_software() || loop_iterations(len, band) <= SOFTWARE_LOOP_BUDGET)
}

/// The counts of `queries` against a resident block at every ε of `eps` (shapes checked by the caller), one
/// table `[query][rep][channel]` per ε. Queries go in batches whose buffer and whose counts for one chunk fit a
/// binding, and whose invocations fit one dispatch.
pub(crate) fn counts_resident(
    ctx: &GpuContext,
    resident: &ResidentBlock,
    queries: &[f32],
    shape: Shape,
    eps: &[f32],
    band: usize,
) -> Result<Vec<Vec<u32>>> {
    let Shape { n_reps, n_queries, n_channels, len } = shape;
    let rep_len = n_channels * len;
    let query_bytes = rep_len as u64 * 4;
    let max_chunk = resident.max_chunk_reps();
    let out_bytes_per_query = (max_chunk * n_channels) as u64 * 4;
    let max_invocations = ctx.limits().max_compute_workgroups_per_dimension as usize * WORKGROUP_SIZE as usize;
    let batch = batch_size(ctx, n_queries, &[("queries", query_bytes), ("counts", out_bytes_per_query)])?
        .min((max_invocations / (max_chunk * n_channels).max(1)).max(1));
    let setup = format!(
        "elastic: buffers for {n_queries} queries × {n_channels} channels × {len} samples in batches of {batch}"
    );
    let (kernel, query_buffer, out, params_buffer, staging) = ctx.scoped(&setup, || {
        let kernel = ctx.kernel(&ELASTIC)?;
        let out_size = batch as u64 * out_bytes_per_query;
        let storage = BufferUsages::STORAGE | BufferUsages::COPY_DST | BufferUsages::COPY_SRC;
        Ok((
            kernel,
            ctx.buffer("elastic.queries", batch as u64 * query_bytes, BufferUsages::STORAGE | BufferUsages::COPY_DST)?,
            ctx.buffer("elastic.out", out_size, storage)?,
            ctx.buffer("elastic.params", size_of::<Params>() as u64, BufferUsages::UNIFORM | BufferUsages::COPY_DST)?,
            ctx.buffer("elastic.staging", out_size, BufferUsages::MAP_READ | BufferUsages::COPY_DST)?,
        ))
    })?;
    let bind_groups: Vec<wgpu::BindGroup> = resident
        .chunks()
        .iter()
        .map(|(_, block)| ctx.bind_group(&kernel, &[block, &query_buffer, &out, &params_buffer]))
        .collect();
    let mut tables = vec![vec![0u32; n_queries * n_reps * n_channels]; eps.len()];
    for q0 in (0..n_queries).step_by(batch) {
        let nq = batch.min(n_queries - q0);
        ctx.queue().write_buffer(&query_buffer, 0, bytemuck::cast_slice(&queries[q0 * rep_len..(q0 + nq) * rep_len]));
        for (index, ((range, _), bind_group)) in resident.chunks().iter().zip(&bind_groups).enumerate() {
            let n_rows = range.len() * n_channels;
            for (table, &e) in tables.iter_mut().zip(eps) {
                let operation = format!(
                    "elastic: counts of queries {q0}..{} of {n_queries}, chunk {}/{} (repetitions {}..{} of \
                     {n_reps}), ε {e}, δ {band}",
                    q0 + nq,
                    index + 1,
                    resident.chunks().len(),
                    range.start,
                    range.end,
                );
                let got: Vec<u32> = ctx.scoped(&operation, || {
                    let p = Params {
                        n_reps: range.len() as u32,
                        n_channels: n_channels as u32,
                        len: len as u32,
                        n_queries: nq as u32,
                        band: band.min(len) as u32,
                        eps: e,
                        _pad0: 0,
                        _pad1: 0,
                    };
                    ctx.queue().write_buffer(&params_buffer, 0, bytemuck::bytes_of(&p));
                    let n_out = nq * n_rows;
                    let workgroups = n_out.div_ceil(WORKGROUP_SIZE as usize) as u32;
                    ctx.dispatch(&kernel, bind_group, workgroups, |encoder| {
                        encoder.copy_buffer_to_buffer(&out, 0, &staging, 0, n_out as u64 * 4);
                    });
                    ctx.read_back(&staging, n_out)
                })?;
                // got: [query of batch][row of chunk]; the table: [query][rep][channel].
                for q in 0..nq {
                    let dst = ((q0 + q) * n_reps + range.start) * n_channels;
                    table[dst..dst + n_rows].copy_from_slice(&got[q * n_rows..(q + 1) * n_rows]);
                }
            }
        }
    }
    Ok(tables)
}
