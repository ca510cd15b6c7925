// criteria — the ε-criterion counts of report Algorithm 1 for a batch of queries against a chunk of repetitions,
// and the reduction of those counts to each query's best repetition, on the device.
// CPU twins: src/compute/cpu/criteria.rs (`criteria_counts`, `best_repetitions`; same layouts, same results bit
// for bit).
//
// Bindings (group 0; the entry points share them, each uses a subset):
//   0 block    : [rep][channel][sample] f32 (read): the repetitions of this chunk
//   1 queries  : [query][channel][sample] f32 (read): this batch's queries
//   2 out      : [query][rep][channel] u32: counts of this chunk's repetitions (rows = rep · n_channels + channel)
//   3 params   : Params (uniform)
//   4 partials : [query][group][2] u32: per workgroup of repetitions, the best (total, global repetition index)
//   5 totals   : [query][rep] u32: Σ_c counts of this chunk's repetitions (written when FLAG_TOTALS is set)
//   6 excludes : [query] u32: a global repetition index that must not win, or NONE
//   7 best     : [query][2 + n_channels] u32: running best over the chunks so far (total, index, counts…)
//   8 slices   : [query][slice][2] u32: the partials reduced per slice of SLICE workgroups (`reduce_partials`)
//
// Exactness. WGSL's f32 subtraction is correctly rounded, abs and < are exact, and nothing is fused or
// reordered, so each comparison is the same IEEE-754 operation as on the CPU; counts and totals are integer sums
// (associative), so the reduction order does not matter. The host requires eps to be a normal number: a GPU that
// flushes subnormal differences to zero still compares them below eps, as the CPU does. The best repetition is
// the one with the highest total (the unweighted criterion, exactly); ties go to the lowest global index, in
// every reduction step (within a workgroup, across workgroups, across chunks), as on the CPU.
//
// `main` — work split. One workgroup per (group of REPS repetitions, tile of TILE queries), grid-stride. The
// tile's queries are staged in workgroup memory, SEG samples of one channel at a time, and every repetition of
// the group is compared with all of them: the database is read from memory once per query tile, the queries
// once per group. Within a repetition, LANES adjacent threads read adjacent samples (coalesced 32-byte sectors);
// their counts are summed in workgroup memory once per channel.
//
// `reduce_partials` — one workgroup per (query, slice of SLICE partials), grid-stride: a large chunk's partials
// (1,000,000 repetitions are 125,000 of them per query) are reduced in parallel, not by one workgroup per query.
//
// `best_repetitions` — one workgroup per query: reduces the chunk's slices to the chunk's best repetition and
// merges it into the running best of the earlier chunks (strictly greater wins: earlier chunks hold lower
// indices, so ties keep them), copying the winner's per-channel counts from `out`.

// Keep in step with src/compute/gpu/criteria.rs.
const WORKGROUP_SIZE: u32 = 64u;
const LANES: u32 = 8u; // threads per repetition
const REPS: u32 = 8u; // repetitions per workgroup: WORKGROUP_SIZE / LANES
const TILE: u32 = 8u; // queries per workgroup
const SEG: u32 = 256u; // samples of one channel staged per query
const NONE: u32 = 0xffffffffu;
const SLICE: u32 = 1024u; // partials per workgroup of `reduce_partials`: 16 per thread

const FLAG_PARTIALS: u32 = 1u; // `main` writes partials (the reduction runs after it)
const FLAG_TOTALS: u32 = 2u; // `main` writes totals
const FLAG_FIRST_CHUNK: u32 = 4u; // `best_repetitions` starts the running best afresh

struct Params {
    // Repetitions of this chunk.
    n_reps: u32,
    n_channels: u32,
    // Samples per channel.
    len: u32,
    // Queries of this batch.
    n_queries: u32,
    // ceil(n_queries / TILE).
    n_tiles: u32,
    // ceil(n_reps / REPS): workgroups of repetitions in this chunk (the partials' second dimension).
    n_groups: u32,
    // Global index of the chunk's first repetition.
    rep_start: u32,
    // ceil(n_groups / SLICE): the slices' second dimension.
    n_slices: u32,
    eps: f32,
    flags: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<storage, read> block: array<f32>;
@group(0) @binding(1) var<storage, read> queries: array<f32>;
@group(0) @binding(2) var<storage, read_write> out: array<u32>;
@group(0) @binding(3) var<uniform> params: Params;
@group(0) @binding(4) var<storage, read_write> partials: array<u32>;
@group(0) @binding(5) var<storage, read_write> totals: array<u32>;
@group(0) @binding(6) var<storage, read> excludes: array<u32>;
@group(0) @binding(7) var<storage, read_write> best: array<u32>;
@group(0) @binding(8) var<storage, read_write> slices: array<u32>;

var<workgroup> staged: array<f32, 2048>; // TILE × SEG: the tile's queries, one channel, SEG samples
var<workgroup> lane_sums: array<u32, 512>; // TILE × WORKGROUP_SIZE
var<workgroup> group_key: array<u32, 64>; // TILE × REPS (main) or WORKGROUP_SIZE (best_repetitions)
var<workgroup> group_idx: array<u32, 64>;

// Whether candidate (key_a, idx_a) beats the current (key_b, idx_b): a higher total, or an equal total at a
// lower index; NONE never wins and always loses.
fn beats(key_a: u32, idx_a: u32, key_b: u32, idx_b: u32) -> bool {
    if (idx_a == NONE) {
        return false;
    }
    if (idx_b == NONE) {
        return true;
    }
    return key_a > key_b || (key_a == key_b && idx_a < idx_b);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let lane = lid % LANES;
    let slot = lid / LANES;
    let n_rows = params.n_reps * params.n_channels;
    let items = params.n_groups * params.n_tiles;
    for (var item = wid.x; item < items; item += groups.x) {
        let grp = item % params.n_groups;
        let q0 = (item / params.n_groups) * TILE;
        let tile_n = min(TILE, params.n_queries - q0);
        let rep = grp * REPS + slot;
        let valid = rep < params.n_reps;
        var total: array<u32, TILE>;
        for (var t = 0u; t < TILE; t++) {
            total[t] = 0u;
        }
        for (var c = 0u; c < params.n_channels; c++) {
            var counts: array<u32, TILE>;
            for (var t = 0u; t < TILE; t++) {
                counts[t] = 0u;
            }
            let row_base = (rep * params.n_channels + c) * params.len;
            for (var s0 = 0u; s0 < params.len; s0 += SEG) {
                let seg_n = min(SEG, params.len - s0);
                for (var i = lid; i < tile_n * SEG; i += WORKGROUP_SIZE) {
                    let t = i / SEG;
                    let s = i % SEG;
                    if (s < seg_n) {
                        staged[i] = queries[((q0 + t) * params.n_channels + c) * params.len + s0 + s];
                    }
                }
                workgroupBarrier();
                if (valid) {
                    // Four independent loads per step keep more bytes in flight per thread (the kernel is bound by
                    // memory bandwidth); the counts are integer sums, so the order changes nothing.
                    var s = lane;
                    for (; s + 3u * LANES < seg_n; s += 4u * LANES) {
                        let base = row_base + s0 + s;
                        let r0 = block[base];
                        let r1 = block[base + LANES];
                        let r2 = block[base + 2u * LANES];
                        let r3 = block[base + 3u * LANES];
                        for (var t = 0u; t < TILE; t++) {
                            if (t < tile_n) {
                                let q = t * SEG + s;
                                counts[t] += select(0u, 1u, abs(staged[q] - r0) < params.eps)
                                    + select(0u, 1u, abs(staged[q + LANES] - r1) < params.eps)
                                    + select(0u, 1u, abs(staged[q + 2u * LANES] - r2) < params.eps)
                                    + select(0u, 1u, abs(staged[q + 3u * LANES] - r3) < params.eps);
                            }
                        }
                    }
                    for (; s < seg_n; s += LANES) {
                        let r = block[row_base + s0 + s];
                        for (var t = 0u; t < TILE; t++) {
                            if (t < tile_n) {
                                counts[t] += select(0u, 1u, abs(staged[t * SEG + s] - r) < params.eps);
                            }
                        }
                    }
                }
                // The next segment overwrites the staged queries: wait until every thread has used them.
                workgroupBarrier();
            }
            // Sum the LANES partial counts of each repetition (serially by its lane 0: one barrier instead of a
            // tree's three; barriers are what a software adapter such as llvmpipe pays most for).
            for (var t = 0u; t < TILE; t++) {
                lane_sums[t * WORKGROUP_SIZE + lid] = counts[t];
            }
            workgroupBarrier();
            if (lane == 0u && valid) {
                for (var t = 0u; t < TILE; t++) {
                    if (t < tile_n) {
                        var n = 0u;
                        for (var l = 0u; l < LANES; l++) {
                            n += lane_sums[t * WORKGROUP_SIZE + lid + l];
                        }
                        out[(q0 + t) * n_rows + rep * params.n_channels + c] = n;
                        total[t] += n;
                    }
                }
            }
            // The next channel overwrites the sums.
            workgroupBarrier();
        }
        if ((params.flags & (FLAG_PARTIALS | FLAG_TOTALS)) != 0u) {
            if (lane == 0u) {
                let global_rep = params.rep_start + rep;
                for (var t = 0u; t < TILE; t++) {
                    if (t < tile_n) {
                        var idx = NONE;
                        if (valid && global_rep != excludes[q0 + t]) {
                            idx = global_rep;
                        }
                        group_key[t * REPS + slot] = total[t];
                        group_idx[t * REPS + slot] = idx;
                        if (valid && (params.flags & FLAG_TOTALS) != 0u) {
                            totals[(q0 + t) * params.n_reps + rep] = total[t];
                        }
                    }
                }
            }
            workgroupBarrier();
            if (lid < tile_n && (params.flags & FLAG_PARTIALS) != 0u) {
                // Slots in ascending order, strictly greater wins: ties keep the lower index.
                var key = 0u;
                var idx = NONE;
                for (var k = 0u; k < REPS; k++) {
                    if (beats(group_key[lid * REPS + k], group_idx[lid * REPS + k], key, idx)) {
                        key = group_key[lid * REPS + k];
                        idx = group_idx[lid * REPS + k];
                    }
                }
                let p = ((q0 + lid) * params.n_groups + grp) * 2u;
                partials[p] = key;
                partials[p + 1u] = idx;
            }
            // The next item overwrites the group's candidates.
            workgroupBarrier();
        }
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn reduce_partials(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let items = params.n_queries * params.n_slices;
    for (var item = wid.x; item < items; item += groups.x) {
        let q = item / params.n_slices;
        let slice = item % params.n_slices;
        let end = min(params.n_groups, (slice + 1u) * SLICE);
        var key = 0u;
        var idx = NONE;
        for (var g = slice * SLICE + lid; g < end; g += WORKGROUP_SIZE) {
            let p = (q * params.n_groups + g) * 2u;
            if (beats(partials[p], partials[p + 1u], key, idx)) {
                key = partials[p];
                idx = partials[p + 1u];
            }
        }
        group_key[lid] = key;
        group_idx[lid] = idx;
        workgroupBarrier();
        for (var stride = WORKGROUP_SIZE / 2u; stride > 0u; stride >>= 1u) {
            if (lid < stride && beats(group_key[lid + stride], group_idx[lid + stride], group_key[lid], group_idx[lid])) {
                group_key[lid] = group_key[lid + stride];
                group_idx[lid] = group_idx[lid + stride];
            }
            workgroupBarrier();
        }
        if (lid == 0u) {
            let o = (q * params.n_slices + slice) * 2u;
            slices[o] = group_key[0];
            slices[o + 1u] = group_idx[0];
        }
        // The next item overwrites the candidates.
        workgroupBarrier();
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn best_repetitions(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let n_rows = params.n_reps * params.n_channels;
    let stride_best = 2u + params.n_channels;
    for (var q = wid.x; q < params.n_queries; q += groups.x) {
        var key = 0u;
        var idx = NONE;
        for (var g = lid; g < params.n_slices; g += WORKGROUP_SIZE) {
            let p = (q * params.n_slices + g) * 2u;
            if (beats(slices[p], slices[p + 1u], key, idx)) {
                key = slices[p];
                idx = slices[p + 1u];
            }
        }
        group_key[lid] = key;
        group_idx[lid] = idx;
        workgroupBarrier();
        for (var stride = WORKGROUP_SIZE / 2u; stride > 0u; stride >>= 1u) {
            if (lid < stride && beats(group_key[lid + stride], group_idx[lid + stride], group_key[lid], group_idx[lid])) {
                group_key[lid] = group_key[lid + stride];
                group_idx[lid] = group_idx[lid + stride];
            }
            workgroupBarrier();
        }
        if (lid == 0u) {
            let base = q * stride_best;
            var cur_key = 0u;
            var cur_idx = NONE;
            if ((params.flags & FLAG_FIRST_CHUNK) == 0u) {
                cur_key = best[base];
                cur_idx = best[base + 1u];
            }
            if (beats(group_key[0], group_idx[0], cur_key, cur_idx)) {
                best[base] = group_key[0];
                best[base + 1u] = group_idx[0];
                let local_rep = group_idx[0] - params.rep_start;
                for (var c = 0u; c < params.n_channels; c++) {
                    best[base + 2u + c] = out[q * n_rows + local_rep * params.n_channels + c];
                }
            } else if ((params.flags & FLAG_FIRST_CHUNK) != 0u) {
                best[base] = 0u;
                best[base + 1u] = NONE;
                for (var c = 0u; c < params.n_channels; c++) {
                    best[base + 2u + c] = 0u;
                }
            }
        }
        // The next query overwrites the candidates.
        workgroupBarrier();
    }
}
