//! The ε-criterion kernel (`criteria_counts`) on the CPU, at the report's database size and at 100,000
//! repetitions, for one query and for a batch of 64, with a memory-read bandwidth baseline from the same run.
//!
//! - `report_26x27`: 26 motions × 27 repetitions × 6 channels × 512 samples (8.6 MB of f32), one call per motion
//!   (the recognition loop), so the whole database fits in L3.
//! - `large_100000`: one block of 100,000 repetitions × 6 × 512 (1.23 GB, allocated once), read from DRAM.
//! - `bandwidth`: summing the same 1.23 GB buffer on all threads: what streaming it costs at best.
//!
//! Criterion reports comparisons per second (`Throughput::Elements` = queries × repetitions × channels ×
//! samples); effective GB/s of database read = comparisons/s × 4 B / queries. A summary line per case with both
//! figures is printed to stderr. Run with `cargo bench --bench criteria`; record the machine with the numbers
//! (numpy's peer: `benches/numpy_criteria.py`).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dynid::compute::{Backend, criteria_counts};
use std::hint::black_box;
use std::time::{Duration, Instant};

const CHANNELS: usize = 6;
const LEN: usize = 512;
const REP_LEN: usize = CHANNELS * LEN;
const MOTIONS: usize = 26;
const REPS_PER_MOTION: usize = 27;
const LARGE_REPS: usize = 100_000;
const BATCH: usize = 64;
const EPS: f32 = 0.1;

fn random(n: usize, seed: u32) -> Vec<f32> {
    let mut state = seed.max(1);
    (0..n)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            (state >> 8) as f32 / (1u32 << 23) as f32 - 1.0
        })
        .collect()
}

fn threads() -> usize {
    std::thread::available_parallelism().map_or(1, usize::from)
}

/// The sum of `data` on all threads (four accumulators per thread, so the adds are not the bottleneck).
fn parallel_sum(data: &[f32]) -> f32 {
    let chunk = data.len().div_ceil(threads());
    std::thread::scope(|scope| {
        let parts: Vec<_> = data
            .chunks(chunk)
            .map(|part| {
                scope.spawn(move || {
                    let mut acc = [0.0f32; 16];
                    let mut blocks = part.chunks_exact(16);
                    for b in &mut blocks {
                        for (a, x) in acc.iter_mut().zip(b) {
                            *a += x;
                        }
                    }
                    acc.iter().sum::<f32>() + blocks.remainder().iter().sum::<f32>()
                })
            })
            .collect();
        parts.into_iter().map(|p| p.join().expect("sum thread")).sum()
    })
}

/// Median seconds of `runs` calls of `f`, for the summary line.
fn median_seconds(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[runs / 2]
}

fn summary(name: &str, seconds: f64, n_queries: usize, n_reps: usize) {
    let comparisons = (n_queries * n_reps * REP_LEN) as f64;
    let db_bytes = (n_reps * REP_LEN * size_of::<f32>()) as f64;
    eprintln!(
        "SUMMARY {name}: {:.3} ms, {:.2} G comparisons/s, {:.2} GB/s of database read",
        seconds * 1e3,
        comparisons / seconds / 1e9,
        db_bytes / seconds / 1e9
    );
}

fn bench_criteria(c: &mut Criterion) {
    let backend = Backend::cpu();
    eprintln!("{}", backend.describe());
    let queries = random(BATCH * REP_LEN, 17);

    // The report's database: one block per motion.
    let report: Vec<Vec<f32>> = (0..MOTIONS).map(|m| random(REPS_PER_MOTION * REP_LEN, 100 + m as u32)).collect();
    let recognise = |n_queries: usize| {
        for block in &report {
            let counts = criteria_counts(
                &backend,
                black_box(block),
                REPS_PER_MOTION,
                &queries[..n_queries * REP_LEN],
                n_queries,
                CHANNELS,
                LEN,
                EPS,
            )
            .expect("criteria_counts");
            black_box(counts);
        }
    };
    let report_reps = MOTIONS * REPS_PER_MOTION;
    let mut group = c.benchmark_group(format!("criteria_report_{MOTIONS}x{REPS_PER_MOTION}x{CHANNELS}x{LEN}"));
    group.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    for n_queries in [1, BATCH] {
        group.throughput(Throughput::Elements((n_queries * report_reps * REP_LEN) as u64));
        group.bench_function(format!("queries_{n_queries}"), |b| b.iter(|| recognise(n_queries)));
        summary(
            &format!("report, {n_queries} queries"),
            median_seconds(9, || recognise(n_queries)),
            n_queries,
            report_reps,
        );
    }
    group.finish();
    drop(report);

    // 100,000 repetitions in one block (1.23 GB), allocated once.
    let large = random(LARGE_REPS * REP_LEN, 5);
    let mut group = c.benchmark_group(format!("criteria_large_{LARGE_REPS}x{CHANNELS}x{LEN}"));
    group.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(5));
    group.throughput(Throughput::Bytes(std::mem::size_of_val(large.as_slice()) as u64));
    group.bench_function("bandwidth_sum", |b| b.iter(|| parallel_sum(black_box(&large))));
    let sum_seconds = median_seconds(5, || {
        black_box(parallel_sum(black_box(&large)));
    });
    eprintln!(
        "SUMMARY bandwidth baseline (sum of 1.23 GB on {} threads): {:.2} GB/s",
        threads(),
        std::mem::size_of_val(large.as_slice()) as f64 / sum_seconds / 1e9
    );
    for n_queries in [1, BATCH] {
        let run = || {
            let counts = criteria_counts(
                &backend,
                black_box(&large),
                LARGE_REPS,
                &queries[..n_queries * REP_LEN],
                n_queries,
                CHANNELS,
                LEN,
                EPS,
            )
            .expect("criteria_counts");
            black_box(counts);
        };
        group.throughput(Throughput::Elements((n_queries * LARGE_REPS * REP_LEN) as u64));
        group.bench_function(format!("queries_{n_queries}"), |b| b.iter(run));
        summary(&format!("100k reps, {n_queries} queries"), median_seconds(3, run), n_queries, LARGE_REPS);
    }
    group.finish();
}

/// The GPU twin through resident blocks (`CriteriaBlocks`: the database uploaded once, upload timed apart), at
/// the report's size and at 100,000 repetitions, beside the CPU in the same run. Runs only with
/// `DYNID_BENCH_GPU=1` and an adapter: on llvmpipe (CI's software Vulkan) the figures measure the CPU again and
/// say nothing about a GPU. Every timed call waits for the queue (the counts are read back).
fn bench_criteria_gpu(c: &mut Criterion) {
    if std::env::var("DYNID_BENCH_GPU").as_deref() != Ok("1") {
        eprintln!("criteria_gpu: skipped (set DYNID_BENCH_GPU=1 to run it)");
        return;
    }
    let gpu = match Backend::gpu() {
        Ok(b) => b,
        Err(e) => {
            eprintln!("criteria_gpu: skipped: {e}");
            return;
        }
    };
    eprintln!("{}", gpu.describe());
    let queries = random(BATCH * REP_LEN, 17);
    for (name, n_reps) in [("report_702", MOTIONS * REPS_PER_MOTION), ("large_100000", LARGE_REPS)] {
        let block = random(n_reps * REP_LEN, 5);
        for backend in [Backend::cpu(), gpu.clone()] {
            let started = Instant::now();
            let blocks =
                dynid::compute::CriteriaBlocks::new(&backend, CHANNELS, vec![(&block, n_reps, LEN)]).expect("upload");
            let upload = started.elapsed().as_secs_f64();
            let mut group = c.benchmark_group(format!("criteria_{}_{name}", backend.name()));
            group.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3));
            for n_queries in [1, BATCH] {
                let run = || {
                    black_box(blocks.counts(0, &queries[..n_queries * REP_LEN], n_queries, EPS).expect("counts"));
                };
                group.throughput(Throughput::Elements((n_queries * n_reps * REP_LEN) as u64));
                group.bench_function(format!("queries_{n_queries}"), |b| b.iter(run));
                summary(
                    &format!("{} {name}, {n_queries} queries", backend.name()),
                    median_seconds(3, run),
                    n_queries,
                    n_reps,
                );
            }
            group.finish();
            eprintln!(
                "SUMMARY {} {name}: upload {:.3} s ({} bytes on the device)",
                backend.name(),
                upload,
                blocks.device_bytes()
            );
        }
    }
}

criterion_group!(benches, bench_criteria, bench_criteria_gpu);
criterion_main!(benches);
