//! The ε-criterion kernel (`criteria_counts`, `motion_criteria`) against a naive triple loop and planted answers.

mod common;

use common::gpu::gpu_backend_or_skip;
use common::rng::Rng;
use dynid::Error;
use dynid::compute::{Backend, criteria_counts, motion_criteria};

fn random(rng: &mut Rng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.range(-1.0, 1.0) as f32).collect()
}

/// The definition, written as plainly as possible: counts `[query][rep][channel]`.
fn naive(block: &[f32], n_reps: usize, queries: &[f32], n_queries: usize, nc: usize, len: usize, eps: f32) -> Vec<u32> {
    let mut counts = vec![0u32; n_queries * n_reps * nc];
    for q in 0..n_queries {
        for r in 0..n_reps {
            for c in 0..nc {
                for s in 0..len {
                    let d = queries[(q * nc + c) * len + s] - block[(r * nc + c) * len + s];
                    if d.abs() < eps {
                        counts[(q * n_reps + r) * nc + c] += 1;
                    }
                }
            }
        }
    }
    counts
}

fn cpu() -> Backend {
    Backend::cpu()
}

#[test]
fn counts_match_the_naive_loop_on_random_data_of_odd_lengths() {
    let mut rng = Rng::new(1);
    for (n_reps, n_queries, nc, len) in [(1, 1, 1, 1), (3, 2, 2, 3), (5, 3, 6, 17), (4, 2, 3, 1000), (2, 5, 1, 1031)] {
        let block = random(&mut rng, n_reps * nc * len);
        let queries = random(&mut rng, n_queries * nc * len);
        for eps in [0.05f32, 0.5, 3.0] {
            let counts = criteria_counts(&cpu(), &block, n_reps, &queries, n_queries, nc, len, eps).unwrap();
            let expected = naive(&block, n_reps, &queries, n_queries, nc, len, eps);
            assert_eq!(counts, expected, "n_reps {n_reps}, n_queries {n_queries}, nc {nc}, len {len}, eps {eps}");
            if eps == 0.5 && len > 3 {
                // The data are not degenerate: some samples count and some do not.
                assert!(counts.iter().any(|&n| n > 0) && counts.iter().any(|&n| (n as usize) < len));
            }
        }
    }
}

#[test]
fn differences_exactly_at_eps_do_not_count() {
    // Binary fractions, so every difference is exact: |d| = 0.25 = eps must not count, just below must.
    let eps = 0.25f32;
    let below = 0.25f32.next_down();
    let block = [1.0, 1.0, -2.0, 0.0, 0.5, 0.0, 7.0];
    let query = [1.25, 0.75, -1.75, below, 0.5, -below, 7.0 + 0.25];
    let counts = criteria_counts(&cpu(), &block, 1, &query, 1, 1, block.len(), eps).unwrap();
    assert_eq!(counts, [3]); // d = 0.25, −0.25, 0.25 no; `below`, 0, −`below` yes; 0.25 no
    assert_eq!(counts, naive(&block, 1, &query, 1, 1, block.len(), eps));
}

#[test]
fn multi_threaded_calls_equal_one_repetition_at_a_time() {
    // 64 reps × 4 × 1500 samples × 3 queries = 1.15 M comparisons: split over every available thread, while a
    // call on one repetition runs on one thread.
    let mut rng = Rng::new(2);
    let (n_reps, n_queries, nc, len) = (64, 3, 4, 1500);
    let block = random(&mut rng, n_reps * nc * len);
    let queries = random(&mut rng, n_queries * nc * len);
    let all = criteria_counts(&cpu(), &block, n_reps, &queries, n_queries, nc, len, 0.2).unwrap();
    let rep_len = nc * len;
    for r in 0..n_reps {
        let one = criteria_counts(&cpu(), &block[r * rep_len..(r + 1) * rep_len], 1, &queries, n_queries, nc, len, 0.2)
            .unwrap();
        for q in 0..n_queries {
            assert_eq!(&all[(q * n_reps + r) * nc..][..nc], &one[q * nc..][..nc], "rep {r}, query {q}");
        }
    }
    assert_eq!(all, naive(&block, n_reps, &queries, n_queries, nc, len, 0.2));
}

#[test]
fn a_query_batch_equals_the_queries_run_one_by_one() {
    // 70 queries of 6 × 512 samples (840 KiB) span two query tiles.
    let mut rng = Rng::new(3);
    let (n_reps, n_queries, nc, len) = (5, 70, 6, 512);
    let block = random(&mut rng, n_reps * nc * len);
    let queries = random(&mut rng, n_queries * nc * len);
    let batch = criteria_counts(&cpu(), &block, n_reps, &queries, n_queries, nc, len, 0.3).unwrap();
    let per_query = n_reps * nc;
    for (q, query) in queries.chunks_exact(nc * len).enumerate() {
        let one = criteria_counts(&cpu(), &block, n_reps, query, 1, nc, len, 0.3).unwrap();
        assert_eq!(&batch[q * per_query..(q + 1) * per_query], &one[..], "query {q}");
    }
}

#[test]
fn the_planted_repetition_is_best_at_100_percent() {
    let mut rng = Rng::new(4);
    let (n_reps, n_queries, nc, len) = (27, 3, 6, 257);
    let mut block = random(&mut rng, n_reps * nc * len);
    let queries = random(&mut rng, n_queries * nc * len);
    let rep_len = nc * len;
    // Query q is planted as repetition planted[q]; nothing else is near it at this ε.
    let planted = [20, 3, 26];
    for (q, &r) in planted.iter().enumerate() {
        block[r * rep_len..(r + 1) * rep_len].copy_from_slice(&queries[q * rep_len..(q + 1) * rep_len]);
    }
    let m = motion_criteria(&cpu(), &block, n_reps, &queries, n_queries, nc, len, 0.01, None).unwrap();
    assert_eq!(m.per_repetition.len(), n_queries * n_reps);
    for (q, &r) in planted.iter().enumerate() {
        assert_eq!(m.best[q], (r, 100.0), "query {q}");
        assert_eq!(m.per_repetition[q * n_reps + r], 100.0);
        let others = m.per_repetition[q * n_reps..(q + 1) * n_reps].iter().enumerate().filter(|&(i, _)| i != r);
        for (i, &value) in others {
            assert!(value < 5.0, "query {q}, rep {i}: {value} %");
        }
    }
}

#[test]
fn ties_go_to_the_lowest_repetition() {
    let block = [0.0f32; 4 * 3]; // four identical repetitions of one channel, three samples
    let m = motion_criteria(&cpu(), &block, 4, &[0.0, 1.0, 0.0], 1, 1, 3, 0.5, None).unwrap();
    assert_eq!(m.best, [(0, 200.0 / 3.0)]);
}

#[test]
fn percentages_are_the_weighted_means_of_the_counts() {
    let mut rng = Rng::new(5);
    let (n_reps, n_queries, nc, len) = (4, 2, 3, 101);
    let block = random(&mut rng, n_reps * nc * len);
    let queries = random(&mut rng, n_queries * nc * len);
    let eps = 0.4;
    let counts = criteria_counts(&cpu(), &block, n_reps, &queries, n_queries, nc, len, eps).unwrap();
    let weights = [2.0, 0.0, 1.0];
    let plain = motion_criteria(&cpu(), &block, n_reps, &queries, n_queries, nc, len, eps, None).unwrap();
    let weighted = motion_criteria(&cpu(), &block, n_reps, &queries, n_queries, nc, len, eps, Some(&weights)).unwrap();
    let ones = motion_criteria(&cpu(), &block, n_reps, &queries, n_queries, nc, len, eps, Some(&[1.0; 3])).unwrap();
    assert_eq!(ones, plain);
    for (i, c) in counts.chunks_exact(nc).enumerate() {
        let pct = |n: u32| 100.0 * n as f64 / len as f64;
        let mean = (pct(c[0]) + pct(c[1]) + pct(c[2])) / 3.0;
        let wmean = (2.0 * pct(c[0]) + pct(c[2])) / 3.0;
        assert!((plain.per_repetition[i] - mean).abs() < 1e-12, "{i}: {} vs {mean}", plain.per_repetition[i]);
        assert!((weighted.per_repetition[i] - wmean).abs() < 1e-12, "{i}: {} vs {wmean}", weighted.per_repetition[i]);
    }
    // A channel of weight 0 does not matter: change it completely and the weighted criteria stay.
    let mut other = queries.clone();
    for q in 0..n_queries {
        other[(q * nc + 1) * len..(q * nc + 2) * len].fill(100.0);
    }
    let again = motion_criteria(&cpu(), &block, n_reps, &other, n_queries, nc, len, eps, Some(&weights)).unwrap();
    assert_eq!(again, weighted);
    for (q, best) in weighted.best.iter().enumerate() {
        let row = &weighted.per_repetition[q * n_reps..(q + 1) * n_reps];
        assert_eq!(best.1, row.iter().cloned().fold(f64::MIN, f64::max));
        assert_eq!(row[best.0], best.1);
    }
}

fn message(error: Error) -> String {
    error.to_string()
}

#[test]
fn bad_inputs_are_rejected_with_the_sizes_and_places() {
    let block = vec![0.0f32; 2 * 3 * 4];
    let query = vec![0.0f32; 3 * 4];
    let call = |block: &[f32], n_reps, query: &[f32], n_queries, nc, len, eps| {
        criteria_counts(&cpu(), block, n_reps, query, n_queries, nc, len, eps).map(|_| ())
    };
    let e = call(&block[1..], 2, &query, 1, 3, 4, 0.1).unwrap_err();
    assert!(matches!(e, Error::Shape { .. }) && message(e).contains("2 × 3 × 4 = 24, found 23"));
    let e = call(&block, 2, &query, 2, 3, 4, 0.1).unwrap_err();
    assert!(matches!(e, Error::Shape { .. }) && message(e).contains("2 × 3 × 4 = 24, found 12"), "queries");
    for eps in [0.0, -0.1, f32::NAN, f32::INFINITY, f32::MIN_POSITIVE / 2.0] {
        let e = call(&block, 2, &query, 1, 3, 4, eps).unwrap_err();
        assert!(matches!(e, Error::InvalidInput { .. }) && message(e).contains("eps"), "eps {eps}");
    }
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut q = query.clone();
        q[2 * 4 + 1] = bad; // channel 2, sample 1
        let e = message(call(&block, 2, &q, 1, 3, 4, 0.1).unwrap_err());
        assert!(e.contains("query 0, channel 2, sample 1"), "{e}");
        let batch = [query.clone(), q].concat();
        let e = message(call(&block, 2, &batch, 2, 3, 4, 0.1).unwrap_err());
        assert!(e.contains("query 1, channel 2, sample 1"), "{e}");
    }
    for (n_reps, nc, len, name) in [(0, 3, 4, "n_reps"), (2, 0, 4, "n_channels"), (2, 3, 0, "len")] {
        let e = message(call(&[], n_reps, &[], 1, nc, len, 0.1).unwrap_err());
        assert!(e.contains(name) && e.contains("at least 1"), "{e}");
    }
    // Zero queries: a valid, empty batch.
    assert_eq!(criteria_counts(&cpu(), &block, 2, &[], 0, 3, 4, 0.1).unwrap(), Vec::<u32>::new());
    let m = motion_criteria(&cpu(), &block, 2, &[], 0, 3, 4, 0.1, None).unwrap();
    assert!(m.per_repetition.is_empty() && m.best.is_empty());

    let weights_err =
        |w: &[f64]| message(motion_criteria(&cpu(), &block, 2, &query, 1, 3, 4, 0.1, Some(w)).unwrap_err());
    assert!(weights_err(&[1.0, 1.0]).contains("expected n_channels = 3, found 2"));
    assert!(weights_err(&[1.0, -1.0, 1.0]).contains("channel 1"));
    assert!(weights_err(&[1.0, f64::NAN, 1.0]).contains("channel 1"));
    assert!(weights_err(&[0.0, 0.0, 0.0]).contains("sum to 0"));
}

/// The GPU backend with bindings capped at `bytes`, sharing the test binary's device.
fn gpu_with_chunk(test: &str, bytes: u64) -> Option<Backend> {
    let Backend::Gpu(ctx) = gpu_backend_or_skip(test)? else { unreachable!("gpu_backend_or_skip returns the GPU") };
    Some(Backend::Gpu(std::sync::Arc::new(ctx.as_ref().clone().with_max_chunk_bytes(bytes).unwrap())))
}

#[test]
fn gpu_counts_equal_the_cpu_counts_bit_for_bit() {
    let Some(gpu) = gpu_backend_or_skip("gpu_counts_equal_the_cpu_counts_bit_for_bit") else { return };
    let mut rng = Rng::new(7);
    // Partial query tiles (1, 9, 17 queries against tiles of 8), lengths below, at and above the workgroup size.
    for (n_reps, n_queries, nc, len) in [(1, 1, 1, 1), (3, 9, 2, 63), (5, 17, 6, 65), (40, 3, 6, 512), (7, 64, 1, 1031)]
    {
        let mut block = random(&mut rng, n_reps * nc * len);
        let mut queries = random(&mut rng, n_queries * nc * len);
        // Exact ties at ε, NaN and infinities in the block, equal values.
        block[0] = f32::NAN;
        if block.len() > 3 {
            block[1] = f32::INFINITY;
            block[2] = f32::NEG_INFINITY;
            queries[3] = block[3] + 0.25;
        }
        for eps in [0.25f32, 1e-3, 2.0, f32::MIN_POSITIVE] {
            let expected = naive(&block, n_reps, &queries, n_queries, nc, len, eps);
            let on_cpu = criteria_counts(&cpu(), &block, n_reps, &queries, n_queries, nc, len, eps).unwrap();
            let on_gpu = criteria_counts(&gpu, &block, n_reps, &queries, n_queries, nc, len, eps).unwrap();
            assert_eq!(on_cpu, expected, "cpu {n_reps}×{n_queries}×{nc}×{len} ε {eps}");
            assert_eq!(on_gpu, expected, "gpu {n_reps}×{n_queries}×{nc}×{len} ε {eps}");
        }
        let m_cpu = motion_criteria(&cpu(), &block, n_reps, &queries, n_queries, nc, len, 0.1, None).unwrap();
        let m_gpu = motion_criteria(&gpu, &block, n_reps, &queries, n_queries, nc, len, 0.1, None).unwrap();
        assert_eq!(m_cpu, m_gpu);
    }
}

#[test]
fn gpu_chunking_of_repetitions_and_query_batches_changes_nothing() {
    // 4 KiB bindings: 30 repetitions of 3 × 100 f32 (1,200 bytes each) go in chunks of 3; 12 queries in batches
    // of 3; the counts of one repetition for a batch (3 × 3 × 4 bytes) fit.
    let Some(gpu) = gpu_with_chunk("gpu_chunking_of_repetitions_and_query_batches_changes_nothing", 4096) else {
        return;
    };
    let mut rng = Rng::new(8);
    let (n_reps, n_queries, nc, len) = (30, 12, 3, 100);
    let block = random(&mut rng, n_reps * nc * len);
    let queries = random(&mut rng, n_queries * nc * len);
    let expected = naive(&block, n_reps, &queries, n_queries, nc, len, 0.3);
    assert_eq!(criteria_counts(&gpu, &block, n_reps, &queries, n_queries, nc, len, 0.3).unwrap(), expected);
    // A single repetition larger than a binding is refused with the sizes.
    let Some(tiny) = gpu_with_chunk("gpu_chunking (tiny)", 1024) else { return };
    match criteria_counts(&tiny, &block, n_reps, &queries, n_queries, nc, len, 0.3) {
        Err(Error::Gpu { operation, message }) => {
            assert!(operation.contains("criteria") && message.contains("1200 bytes"), "{operation}: {message}")
        }
        other => panic!("expected a GPU limit error, got {other:?}"),
    }
    // Inputs are still checked first.
    assert!(matches!(criteria_counts(&gpu, &block, 3, &queries, 1, 3, 4, 0.1), Err(Error::Shape { .. })));
}

#[test]
fn resident_blocks_give_the_same_counts_call_after_call_on_both_backends() {
    let mut rng = Rng::new(9);
    let (nc, shapes) = (3, [(30usize, 100usize), (1, 7), (12, 257)]);
    let data: Vec<Vec<f32>> = shapes.iter().map(|&(n, len)| random(&mut rng, n * nc * len)).collect();
    let blocks = |backend: &Backend| {
        dynid::compute::CriteriaBlocks::new(
            backend,
            nc,
            data.iter().zip(&shapes).map(|(d, &(n, len))| (d.as_slice(), n, len)).collect(),
        )
        .unwrap()
    };
    let mut backends = vec![cpu()];
    // Small bindings: the 30 × 3 × 100 block is uploaded in chunks of 3 repetitions.
    backends.extend(gpu_with_chunk("resident_blocks_give_the_same_counts_call_after_call_on_both_backends", 4096));
    for backend in &backends {
        let b = blocks(backend);
        assert_eq!(b.len(), 3);
        if matches!(backend, Backend::Gpu(_)) {
            assert_eq!(b.device_bytes(), 4 * (30 * 300 + 7 * 3 + 12 * 3 * 257) as u64);
        }
        for round in 0..3 {
            for (k, &(n, len)) in shapes.iter().enumerate() {
                let nq = 1 + round * 5;
                let queries = random(&mut rng, nq * nc * len);
                let expected = naive(&data[k], n, &queries, nq, nc, len, 0.2);
                assert_eq!(b.counts(k, &queries, nq, 0.2).unwrap(), expected, "{backend:?} block {k} round {round}");
            }
        }
        // Shapes are still checked.
        assert!(matches!(b.counts(0, &[0.0; 5], 1, 0.2), Err(Error::Shape { .. })));
    }
    assert!(dynid::compute::CriteriaBlocks::new(&cpu(), nc, vec![(&data[0][..10], 30, 100)]).is_err());
}

/// Per query: (best repetition, its total, its counts), or `None`.
type Winners = Vec<Option<(usize, u64, Vec<u32>)>>;

/// The reduction's definition, written plainly from the naive counts: per query the highest `Σ_c count`, ties
/// to the lowest index, `exclude` skipped; and every total.
fn naive_best(
    counts: &[u32],
    n_queries: usize,
    n_reps: usize,
    nc: usize,
    excludes: &[Option<usize>],
) -> (Winners, Vec<u32>) {
    let mut totals = Vec::new();
    let mut best = Vec::new();
    for q in 0..n_queries {
        let mut b: Option<(usize, u64, Vec<u32>)> = None;
        for r in 0..n_reps {
            let c = &counts[(q * n_reps + r) * nc..(q * n_reps + r + 1) * nc];
            let total: u64 = c.iter().map(|&n| n as u64).sum();
            totals.push(total as u32);
            if excludes.get(q).copied().flatten() == Some(r) {
                continue;
            }
            if b.as_ref().is_none_or(|(_, t, _)| total > *t) {
                b = Some((r, total, c.to_vec()));
            }
        }
        best.push(b);
    }
    (best, totals)
}

fn as_tuples(b: &dynid::compute::BestRepetitions) -> Winners {
    b.best.iter().map(|b| b.as_ref().map(|b| (b.repetition, b.total, b.counts.clone()))).collect()
}

/// Backends for the reduction tests: the CPU, the GPU with its own limits, and the GPU with bindings so small
/// that the block spans many chunks (`chunk_bytes` each).
fn reduction_backends(test: &str, chunk_bytes: &[u64]) -> Vec<(String, Backend)> {
    let mut backends = vec![("cpu".to_string(), cpu())];
    if let Some(gpu) = gpu_backend_or_skip(test) {
        backends.push(("gpu".to_string(), gpu));
        for &bytes in chunk_bytes {
            backends.extend(gpu_with_chunk(test, bytes).map(|b| (format!("gpu, {bytes}-byte chunks"), b)));
        }
    }
    backends
}

#[test]
fn best_repetitions_equal_the_naive_reduction_on_both_backends() {
    let mut rng = Rng::new(10);
    // Partial query tiles (1, 9, 17 against tiles of 8), partial groups of repetitions (groups of 8), more than
    // 64 groups (600 reps: the reduction's threads loop), lengths off the staging segment (128).
    for (n_reps, n_queries, nc, len) in [(1, 1, 1, 1), (13, 9, 2, 63), (600, 3, 3, 130), (70, 17, 6, 257)] {
        let rep_bytes = (nc * len * 4) as u64;
        // Chunks of one repetition, of 3, and of 7 (not a multiple of the workgroup's 8).
        // (At least 64 bytes: the reduction's per-query buffers must fit a binding too.)
        let backends = reduction_backends(
            "best_repetitions_equal_the_naive_reduction_on_both_backends",
            &[rep_bytes.max(64), 3 * rep_bytes, 7 * rep_bytes + 4],
        );
        let mut block = random(&mut rng, n_reps * nc * len);
        let queries = random(&mut rng, n_queries * nc * len);
        block[0] = f32::NAN;
        if block.len() > 2 {
            block[1] = f32::INFINITY;
            block[2] = f32::NEG_INFINITY;
        }
        let counts = naive(&block, n_reps, &queries, n_queries, nc, len, 0.3);
        // Exclude the winner of every other query, and an out-of-range index for one.
        let (plain_best, _) = naive_best(&counts, n_queries, n_reps, nc, &[]);
        let mut excludes: Vec<Option<usize>> =
            (0..n_queries).map(|q| if q % 2 == 0 { plain_best[q].as_ref().map(|b| b.0) } else { None }).collect();
        if n_queries > 1 {
            excludes[1] = Some(n_reps + 5);
        }
        for excl in [&[][..], &excludes[..]] {
            let (expected, expected_totals) = naive_best(&counts, n_queries, n_reps, nc, excl);
            let twin = dynid::compute::best_repetitions(&counts, n_queries, n_reps, nc, excl, true).unwrap();
            assert_eq!(as_tuples(&twin), expected);
            assert_eq!(twin.totals.as_deref(), Some(&expected_totals[..]));
            for (name, backend) in &backends {
                let blocks = dynid::compute::CriteriaBlocks::new(backend, nc, vec![(&block, n_reps, len)]).unwrap();
                for with_totals in [false, true] {
                    let got = blocks.best_repetitions(0, &queries, n_queries, 0.3, excl, with_totals).unwrap();
                    let what = format!("{name}: {n_reps}×{n_queries}×{nc}×{len}, excludes {excl:?}, {with_totals}");
                    assert_eq!(as_tuples(&got), expected, "{what}");
                    assert_eq!(got.totals.as_deref(), with_totals.then_some(&expected_totals[..]), "{what}");
                }
            }
        }
        if n_reps == 1 {
            // The only repetition excluded: no best.
            let blocks = dynid::compute::CriteriaBlocks::new(&cpu(), nc, vec![(&block, n_reps, len)]).unwrap();
            assert_eq!(blocks.best_repetitions(0, &queries, 1, 0.3, &[Some(0)], false).unwrap().best, [None]);
            for (name, backend) in &backends {
                let blocks = dynid::compute::CriteriaBlocks::new(backend, nc, vec![(&block, n_reps, len)]).unwrap();
                let got = blocks.best_repetitions(0, &queries, 1, 0.3, &[Some(0)], true).unwrap();
                assert_eq!(got.best, [None], "{name}");
                assert_eq!(got.totals.map(|t| t.len()), Some(1), "{name}");
            }
        }
    }
}

#[test]
fn best_repetition_ties_go_to_the_lowest_index_across_groups_and_chunks() {
    // Two channels of four samples; query 0 is all zeros. A repetition's channel counts are set by how many of its
    // samples are 0 (counted at ε = 0.5) rather than 1. Total 5 is reached by repetitions 6 (3 + 2), 9 (2 + 3),
    // 17 (4 + 1) and 40 (1 + 4): the winner must be 6 whatever the chunking (chunks of 1, 2, 5, 8, 16 reps) and
    // however the workgroups of 8 repetitions split them; with 6 excluded, 9; with the 4-sample total of query 1,
    // and so on.
    let (nc, len, n_reps) = (2, 4, 48);
    let design = |n: usize| -> Vec<f32> { (0..len).map(|s| if s < n { 0.0 } else { 1.0 }).collect() };
    let mut counts_of = vec![(1usize, 1usize); n_reps];
    for (r, c) in [(6, (3, 2)), (9, (2, 3)), (17, (4, 1)), (40, (1, 4)), (3, (2, 2)), (47, (0, 4))] {
        counts_of[r] = c;
    }
    let block: Vec<f32> = counts_of.iter().flat_map(|&(a, b)| [design(a), design(b)].concat()).collect();
    // Query 1 is 1.0 everywhere: a sample counts where the design put a 1, so its totals are 8 minus query 0's:
    // 6 for every (1, 1) repetition, a tie among most of the block that the lowest index, 0, must win.
    let queries: Vec<f32> = [vec![0.0f32; nc * len], vec![1.0f32; nc * len]].concat();
    let rep_bytes = (nc * len * 4) as u64;
    let backends = reduction_backends(
        "best_repetition_ties_go_to_the_lowest_index_across_groups_and_chunks",
        &[rep_bytes, 2 * rep_bytes, 5 * rep_bytes, 8 * rep_bytes, 16 * rep_bytes],
    );
    let cases: [(&[Option<usize>], [usize; 2]); 4] =
        [(&[], [6, 0]), (&[Some(6), Some(0)], [9, 1]), (&[Some(9), None], [6, 0]), (&[Some(6), Some(2)], [9, 0])];
    for (name, backend) in &backends {
        let blocks = dynid::compute::CriteriaBlocks::new(backend, nc, vec![(&block, n_reps, len)]).unwrap();
        for (excludes, expected) in cases {
            let got = blocks.best_repetitions(0, &queries, 2, 0.5, excludes, true).unwrap();
            let reps: Vec<usize> = got.best.iter().map(|b| b.as_ref().unwrap().repetition).collect();
            assert_eq!(reps, expected, "{name}, excludes {excludes:?}");
            assert_eq!(got.best[0].as_ref().unwrap().total, 5, "{name}");
            assert_eq!(got.best[1].as_ref().unwrap().total, 6, "{name}");
            let winner = got.best[0].as_ref().unwrap();
            assert_eq!(winner.counts, [counts_of[winner.repetition].0 as u32, counts_of[winner.repetition].1 as u32]);
            let totals = got.totals.unwrap();
            assert_eq!(totals[6], 5);
            assert_eq!(totals[n_reps + 47], 4);
        }
        // The counts agree with the winners.
        let counts = blocks.counts(0, &queries, 2, 0.5).unwrap();
        assert_eq!(&counts[6 * nc..7 * nc], &[3, 2]);
    }
}

#[test]
fn best_repetitions_reject_bad_inputs_with_the_sizes() {
    let block = vec![0.0f32; 7 * 2 * 3];
    let blocks = dynid::compute::CriteriaBlocks::new(&cpu(), 2, vec![(&block, 7, 3)]).unwrap();
    let query = vec![0.0f32; 2 * 3];
    let e = blocks.best_repetitions(0, &query, 1, 0.1, &[None, None], false).unwrap_err();
    assert!(matches!(e, Error::Shape { .. }) && message(e).contains("found 2"));
    assert!(matches!(blocks.best_repetitions(0, &query[1..], 1, 0.1, &[], false), Err(Error::Shape { .. })));
    assert!(matches!(blocks.best_repetitions(0, &query, 1, 0.0, &[], false), Err(Error::InvalidInput { .. })));
    let empty = blocks.best_repetitions(0, &[], 0, 0.1, &[], true).unwrap();
    assert!(empty.best.is_empty() && empty.totals == Some(Vec::new()));
    let e = dynid::compute::best_repetitions(&[0; 7], 1, 2, 3, &[], false).unwrap_err();
    assert!(matches!(e, Error::Shape { .. }) && e.to_string().contains("found 7"), "{e:?}");
    assert!(dynid::compute::best_repetitions(&[], 1, 0, 3, &[], false).is_err());
    // On the GPU with bindings of 24 bytes (one repetition per chunk), totals of 7 × 4 bytes still come back:
    // they are gathered chunk by chunk outside any binding.
    let Some(gpu) = gpu_with_chunk("best_repetitions_reject_bad_inputs_with_the_sizes", 24) else { return };
    let blocks = dynid::compute::CriteriaBlocks::new(&gpu, 2, vec![(&block, 7, 3)]).unwrap();
    let best = blocks.best_repetitions(0, &query, 1, 0.1, &[Some(0)], true).unwrap();
    assert_eq!(best.best[0].as_ref().unwrap().repetition, 1); // every repetition ties at 100 %; 0 is excluded
    assert_eq!(best.best[0].as_ref().unwrap().total, 6);
    assert_eq!(best.totals, Some(vec![6; 7]));
    // One query's reduction buffers larger than a binding: refused with the sizes (best: (2 + 2) × 4 = 16 bytes).
    let Some(tiny) = gpu_with_chunk("best_repetitions_reject_bad_inputs_with_the_sizes (tiny)", 12) else { return };
    let small = vec![0.0f32; 2 * 2]; // 2 repetitions × 2 channels × 1 sample
    let blocks = dynid::compute::CriteriaBlocks::new(&tiny, 2, vec![(&small, 2, 1)]).unwrap();
    match blocks.best_repetitions(0, &[0.0, 0.0], 1, 0.1, &[], false) {
        Err(Error::Gpu { operation, message }) => {
            assert!(operation.contains("best") && message.contains("16 bytes") && message.contains("12"), "{message}")
        }
        other => panic!("expected a GPU limit error, got {other:?}"),
    }
}

#[test]
fn best_repetitions_of_a_large_block_reduce_over_many_slices() {
    // 20,000 repetitions are 2,500 workgroups of 8, over the reduction's slices of 1,024 (three slices in one
    // chunk; with 12,000-repetition chunks, two chunks of two slices each). The query's planted copies at 9,000,
    // 17,000 and 19,999 tie at 100 %: 9,000 must win; excluded, 17,000 (another chunk and slice).
    let (n_reps, nc, len) = (20_000, 1, 5);
    let mut rng = Rng::new(11);
    let mut block = random(&mut rng, n_reps * nc * len);
    let queries = random(&mut rng, 3 * nc * len);
    for r in [9_000, 17_000, 19_999] {
        block[r * len..(r + 1) * len].copy_from_slice(&queries[..len]);
    }
    let counts = naive(&block, n_reps, &queries, 3, nc, len, 0.05);
    let excludes = [Some(9_000), None, Some(3)];
    let (expected, totals) = naive_best(&counts, 3, n_reps, nc, &excludes);
    assert_eq!(expected[0].as_ref().unwrap().0, 17_000);
    let (plain, _) = naive_best(&counts, 3, n_reps, nc, &[]);
    assert_eq!(plain[0].as_ref().unwrap().0, 9_000);
    let backends =
        reduction_backends("best_repetitions_of_a_large_block_reduce_over_many_slices", &[12_000 * (len * 4) as u64]);
    for (name, backend) in &backends {
        let blocks = dynid::compute::CriteriaBlocks::new(backend, nc, vec![(&block, n_reps, len)]).unwrap();
        let got = blocks.best_repetitions(0, &queries, 3, 0.05, &excludes, true).unwrap();
        assert_eq!(as_tuples(&got), expected, "{name}");
        assert_eq!(got.totals.as_deref(), Some(&totals[..]), "{name}");
        let got = blocks.best_repetitions(0, &queries, 3, 0.05, &[], false).unwrap();
        assert_eq!(as_tuples(&got), plain, "{name}");
    }
}

/// The elastic criterion (LCSS within a window) on the GPU equals the CPU twin bit for bit: shapes across the
/// ring's word boundaries and the workgroup size, windows from none to wider than the series, NaN and infinities
/// in the block, exact ties at ε; chunked bindings; shapes the GPU kernel leaves to the CPU (a window wider than
/// it holds; on a software adapter, loops beyond its budget) give the same counts; with no window the counts
/// are the plain criterion's.
#[test]
fn gpu_elastic_counts_equal_the_cpu_twin_bit_for_bit() {
    use dynid::compute::elastic::{GPU_MAX_BAND, elastic_counts};
    let Some(gpu) = gpu_backend_or_skip("gpu_elastic_counts_equal_the_cpu_twin_bit_for_bit") else { return };
    let chunked = gpu_with_chunk("gpu_elastic (chunked)", 4096).expect("the GPU was found just above");
    let mut rng = Rng::new(17);
    let eps = [0.25f32, 1e-3, 2.0, f32::MIN_POSITIVE, 0.05];
    let shapes = [
        (1, 1, 1, 1, 0),
        (3, 9, 2, 63, 5),
        (5, 17, 6, 65, 40),
        (40, 3, 6, 300, 15),
        (4, 2, 2, 300, 100),
        (2, 3, 1, 1031, 12),
        (3, 2, 2, 33, 1000),
        (2, 2, 1, 3000, 300),
        (1, 2, 1, 4000, 50),
        (2, 1, 1, 1200, GPU_MAX_BAND + 1),
    ];
    for (n_reps, n_queries, nc, len, band) in shapes {
        // Smooth series with noise, so that the window's matches are many and not only on the diagonal.
        let series = |rng: &mut Rng, n: usize, phase: f32| -> Vec<f32> {
            (0..n).map(|i| ((i % len) as f32 * 0.05 + phase).sin() + 0.2 * rng.range(-1.0, 1.0) as f32).collect()
        };
        let mut block = series(&mut rng, n_reps * nc * len, 0.0);
        let mut queries = series(&mut rng, n_queries * nc * len, 0.3);
        block[0] = f32::NAN;
        if block.len() > 3 {
            block[1] = f32::INFINITY;
            block[2] = f32::NEG_INFINITY;
            queries[3] = block[3] + 0.25;
        }
        let on_cpu = elastic_counts(&cpu(), &block, n_reps, &queries, n_queries, nc, len, &eps, band).unwrap();
        let on_gpu = elastic_counts(&gpu, &block, n_reps, &queries, n_queries, nc, len, &eps, band).unwrap();
        assert_eq!(on_gpu, on_cpu, "{n_reps}×{n_queries}×{nc}×{len} δ {band}");
        if n_reps * nc * len * 4 <= 4096 || len <= 100 {
            let on_chunks = elastic_counts(&chunked, &block, n_reps, &queries, n_queries, nc, len, &eps, band);
            assert_eq!(on_chunks.unwrap(), on_cpu, "chunked {n_reps}×{n_queries}×{nc}×{len} δ {band}");
        }
        if band == 0 {
            for (table, &e) in on_gpu.iter().zip(&eps) {
                assert_eq!(*table, naive(&block, n_reps, &queries, n_queries, nc, len, e), "δ 0 is the plain count");
            }
        }
        // More matches with a wider window, never fewer.
        let wider = elastic_counts(&gpu, &block, n_reps, &queries, n_queries, nc, len, &eps, band + 3).unwrap();
        assert!(wider.iter().flatten().zip(on_gpu.iter().flatten()).all(|(w, n)| w >= n));
    }
    // Inputs are checked first, every ε included.
    let (block, queries) = (random(&mut rng, 2 * 10), random(&mut rng, 10));
    assert!(matches!(
        elastic_counts(&gpu, &block, 2, &queries, 1, 1, 10, &[0.1, -1.0], 2),
        Err(Error::InvalidInput { .. })
    ));
    assert!(matches!(elastic_counts(&gpu, &block, 2, &queries, 1, 1, 10, &[], 2), Err(Error::InvalidInput { .. })));
    assert!(matches!(elastic_counts(&gpu, &block, 3, &queries, 1, 1, 10, &[0.1], 2), Err(Error::Shape { .. })));
}
