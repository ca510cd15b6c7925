// elastic — the elastic ε-criterion (LCSS within a window δ) of a batch of queries against a chunk of
// repetitions: one invocation per (query, repetition, channel).
// CPU twin: src/compute/cpu/elastic.rs (`counts`, `lcss_bits`: the same recurrence over 64-bit words; here over
// 32-bit words with the carry passed between them, which is the same addition). Host: src/compute/gpu/elastic.rs.
//
// Bindings (group 0):
//   0 block   : [rep][channel][sample] f32 (read): the repetitions of this chunk
//   1 queries : [query][channel][sample] f32 (read): this batch's queries
//   2 out     : [query][rep][channel] u32: the counts of this chunk's repetitions
//   3 params  : Params (uniform)
//
// The recurrence (Allison & Dix; Hyyrö). A column of the LCS table over the query's rows is a bit vector V
// (a clear bit where the row raises the count); repetition sample j updates it by V ← (V + (V & M)) | (V & ¬M),
// M the rows i with |i − j| ≤ δ and |q_i − r_j| < ε; the count is the number of clear bits at the end. Rows
// below the window never change again, rows above it are still all set: only the window's words are live, in a
// ring of RING words per invocation; words that leave it add their clear bits to the count.
//
// Exactness. The f32 subtraction is correctly rounded, abs and < are exact: each match bit is the CPU's. The
// bit-vector arithmetic is integer.
//
// Loops. The column loop runs `len` times, the word loop at most ⌈(2δ + 1)/32⌉ + 1 times per column; the 32 rows
// of a word are written out, not looped, because software adapters (llvmpipe) stop an invocation's loops after
// about 65,000 iterations in all. The host sends larger shapes to the CPU twin on such adapters.

// Keep in step with src/compute/gpu/elastic.rs.
const WORKGROUP_SIZE: u32 = 64u;
const RING: u32 = 32u;

struct Params {
    // Repetitions of this chunk.
    n_reps: u32,
    n_channels: u32,
    // Samples per channel.
    len: u32,
    // Queries of this batch.
    n_queries: u32,
    // δ, samples.
    band: u32,
    eps: f32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<storage, read> block: array<f32>;
@group(0) @binding(1) var<storage, read> queries: array<f32>;
@group(0) @binding(2) var<storage, read_write> out: array<u32>;
@group(0) @binding(3) var<uniform> params: Params;

// 1 when query row `row` (clamped to the channel: rows past it are masked by the caller) matches `x`.
fn hit(a0: u32, row: u32, last: u32, x: f32, eps: f32) -> u32 {
    return select(0u, 1u, abs(queries[a0 + min(row, last)] - x) < eps);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let n_items = params.n_queries * params.n_reps * params.n_channels;
    let item = gid.x;
    if (item >= n_items) {
        return;
    }
    let c = item % params.n_channels;
    let qr = item / params.n_channels;
    let r = qr % params.n_reps;
    let q = qr / params.n_reps;
    let len = params.len;
    let last = len - 1u;
    let band = params.band;
    let eps = params.eps;
    let a0 = (q * params.n_channels + c) * len;
    let b0 = (r * params.n_channels + c) * len;
    var ring: array<u32, RING>;
    var first_live = 0u; // the lowest word still in the ring
    var next_word = 0u; // the next word to enter it (all set until then)
    var clear = 0u; // clear bits of the words that left
    for (var j = 0u; j < len; j++) {
        let lo = select(0u, j - band, j >= band);
        let hi = min(j + band, last);
        let w0 = lo / 32u;
        let w1 = hi / 32u;
        while (first_live < w0) {
            clear += 32u - countOneBits(ring[first_live % RING]);
            first_live++;
        }
        while (next_word <= w1) {
            ring[next_word % RING] = 0xffffffffu;
            next_word++;
        }
        let x = block[b0 + j];
        var carry = 0u;
        for (var w = w0; w <= w1; w++) {
            let base = w * 32u;
            var m = 0u;
        m |= hit(a0, base + 0u, last, x, eps) << 0u;
        m |= hit(a0, base + 1u, last, x, eps) << 1u;
        m |= hit(a0, base + 2u, last, x, eps) << 2u;
        m |= hit(a0, base + 3u, last, x, eps) << 3u;
        m |= hit(a0, base + 4u, last, x, eps) << 4u;
        m |= hit(a0, base + 5u, last, x, eps) << 5u;
        m |= hit(a0, base + 6u, last, x, eps) << 6u;
        m |= hit(a0, base + 7u, last, x, eps) << 7u;
        m |= hit(a0, base + 8u, last, x, eps) << 8u;
        m |= hit(a0, base + 9u, last, x, eps) << 9u;
        m |= hit(a0, base + 10u, last, x, eps) << 10u;
        m |= hit(a0, base + 11u, last, x, eps) << 11u;
        m |= hit(a0, base + 12u, last, x, eps) << 12u;
        m |= hit(a0, base + 13u, last, x, eps) << 13u;
        m |= hit(a0, base + 14u, last, x, eps) << 14u;
        m |= hit(a0, base + 15u, last, x, eps) << 15u;
        m |= hit(a0, base + 16u, last, x, eps) << 16u;
        m |= hit(a0, base + 17u, last, x, eps) << 17u;
        m |= hit(a0, base + 18u, last, x, eps) << 18u;
        m |= hit(a0, base + 19u, last, x, eps) << 19u;
        m |= hit(a0, base + 20u, last, x, eps) << 20u;
        m |= hit(a0, base + 21u, last, x, eps) << 21u;
        m |= hit(a0, base + 22u, last, x, eps) << 22u;
        m |= hit(a0, base + 23u, last, x, eps) << 23u;
        m |= hit(a0, base + 24u, last, x, eps) << 24u;
        m |= hit(a0, base + 25u, last, x, eps) << 25u;
        m |= hit(a0, base + 26u, last, x, eps) << 26u;
        m |= hit(a0, base + 27u, last, x, eps) << 27u;
        m |= hit(a0, base + 28u, last, x, eps) << 28u;
        m |= hit(a0, base + 29u, last, x, eps) << 29u;
        m |= hit(a0, base + 30u, last, x, eps) << 30u;
        m |= hit(a0, base + 31u, last, x, eps) << 31u;
            let r0 = max(lo, base) - base;
            let r1 = min(hi, base + 31u) - base;
            m &= (0xffffffffu << r0) & (0xffffffffu >> (31u - r1));
            let slot = w % RING;
            let v = ring[slot];
            let s1 = v + (v & m);
            let c1 = select(0u, 1u, s1 < v);
            let s2 = s1 + carry;
            let c2 = select(0u, 1u, s2 < s1);
            carry = c1 | c2;
            ring[slot] = s2 | (v & ~m);
        }
    }
    while (first_live < next_word) {
        clear += 32u - countOneBits(ring[first_live % RING]);
        first_live++;
    }
    // Rows past the channel's end were set from the start and never matched: they are not counted as clear.
    out[item] = clear;
}
