//! Per-call cost of the criteria kernel on small blocks (the report-sized database: 27 repetitions × 6 × 512 per
//! motion): `cargo run --release --example criteria_small`.
use dynid::compute::{Backend, criteria_counts};
use std::time::Instant;

fn main() {
    let (reps, nch, len) = (27usize, 6usize, 512usize);
    let mut state = 1u32;
    let mut rnd = || {
        state = state.wrapping_mul(1664525).wrapping_add(1013904223);
        (state >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
    };
    let blocks: Vec<Vec<f32>> = (0..26).map(|_| (0..reps * nch * len).map(|_| rnd()).collect()).collect();
    let query: Vec<f32> = (0..nch * len).map(|_| rnd()).collect();
    let backend = Backend::cpu();
    for round in 0..4 {
        // Rounds 0-1 cycle through the 26 motions (8.6 MB, the recognition loop); rounds 2-3 repeat one motion
        // (332 KB, cache-resident).
        let cycle = if round < 2 { 26 } else { 1 };
        let started = Instant::now();
        let n = 2000;
        for i in 0..n {
            let b = &blocks[i % cycle];
            std::hint::black_box(criteria_counts(&backend, b, reps, &query, 1, nch, len, 0.1).unwrap());
        }
        let per_call = started.elapsed().as_secs_f64() / n as f64;
        println!(
            "round {round} ({cycle} block(s)): {:.1} µs per motion call ({:.2} G comparisons/s)",
            per_call * 1e6,
            (reps * nch * len) as f64 / per_call / 1e9
        );
    }
}
