// criteria — the ε-criterion counts of report Algorithm 1 for a batch of queries against a block of repetitions.
// CPU twin: src/compute/cpu/criteria.rs (same layouts, same counts bit for bit).
//
// Bindings (group 0):
//   0 block   : [rep][channel][sample] f32 (storage, read-only): the repetitions of this chunk
//   1 queries : [query][channel][sample] f32 (storage, read-only): this dispatch's queries
//   2 out     : [query][rep][channel] u32 (storage, read-write): counts of this chunk's repetitions
//   3 params  : Params (uniform)
//
// A "row" is one (repetition, channel) pair of the chunk: row = rep · n_channels + channel, `len` samples long.
// Then out[q · n_rows + row] = #{s : abs(queries[q][channel][s] − block[row][s]) < eps}, which is the layout
// [query][rep][channel] of the host.
//
// Exactness. WGSL's f32 subtraction is correctly rounded, abs and < are exact, and nothing is fused or
// reordered, so each comparison is the same IEEE-754 operation as on the CPU; counts are integer sums
// (associative), so the tree reduction's order does not matter. The host requires eps to be a normal number:
// a GPU that flushes subnormal differences to zero still compares them below eps, as the CPU does.
//
// Work split: one workgroup per (row, tile of TILE queries), visited with a grid-stride loop; its 64 threads
// stride over the samples (coalesced reads of the row) and keep TILE counters each, then reduce in workgroup
// memory. A row is read once per tile of queries.

// Keep in step with CRITERIA.workgroup_size and TILE in src/compute/gpu/criteria.rs.
const WORKGROUP_SIZE: u32 = 64u;
const TILE: u32 = 8u;

struct Params {
    // Rows of this chunk: repetitions × channels.
    n_rows: u32,
    n_channels: u32,
    // Samples per row.
    len: u32,
    // Queries of this dispatch.
    n_queries: u32,
    // ceil(n_queries / TILE).
    n_tiles: u32,
    eps: f32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<storage, read> block: array<f32>;
@group(0) @binding(1) var<storage, read> queries: array<f32>;
@group(0) @binding(2) var<storage, read_write> out: array<u32>;
@group(0) @binding(3) var<uniform> params: Params;

var<workgroup> partial: array<u32, 512>; // TILE × WORKGROUP_SIZE

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let items = params.n_rows * params.n_tiles;
    for (var item = wid.x; item < items; item += groups.x) {
        let row = item % params.n_rows;
        let tile = item / params.n_rows;
        let channel = row % params.n_channels;
        let q0 = tile * TILE;
        var counts: array<u32, TILE>;
        for (var t = 0u; t < TILE; t++) {
            counts[t] = 0u;
        }
        let row_base = row * params.len;
        for (var s = lid; s < params.len; s += WORKGROUP_SIZE) {
            let r = block[row_base + s];
            for (var t = 0u; t < TILE; t++) {
                let q = q0 + t;
                if (q < params.n_queries) {
                    let d = abs(queries[(q * params.n_channels + channel) * params.len + s] - r);
                    counts[t] += select(0u, 1u, d < params.eps);
                }
            }
        }
        for (var t = 0u; t < TILE; t++) {
            partial[t * WORKGROUP_SIZE + lid] = counts[t];
        }
        workgroupBarrier();
        for (var stride = WORKGROUP_SIZE / 2u; stride > 0u; stride >>= 1u) {
            if (lid < stride) {
                for (var t = 0u; t < TILE; t++) {
                    partial[t * WORKGROUP_SIZE + lid] += partial[t * WORKGROUP_SIZE + lid + stride];
                }
            }
            workgroupBarrier();
        }
        if (lid < TILE) {
            let q = q0 + lid;
            if (q < params.n_queries) {
                out[q * params.n_rows + row] = partial[lid * WORKGROUP_SIZE];
            }
        }
        // The next item overwrites the partials: wait until they have been read.
        workgroupBarrier();
    }
}
