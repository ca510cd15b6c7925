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
//!
//! The GPU group (`DYNID_BENCH_GPU=1`, see [`bench_criteria_gpu`]) compares the backends through resident
//! blocks over database sizes up to `DYNID_BENCH_REPS`; `benches/gpu_device_all.sh` runs it on a real GPU.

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

/// Median seconds of `runs` calls of `f`, for the summary line; 3 calls only when the first takes over half a
/// second (large databases on a CPU or llvmpipe).
fn median_seconds(runs: usize, mut f: impl FnMut()) -> f64 {
    let start = Instant::now();
    f();
    let first = start.elapsed().as_secs_f64();
    let runs = if first > 0.5 { runs.min(3) } else { runs };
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
    if env_flag("DYNID_BENCH_ONLY_GPU") {
        eprintln!("criteria (CPU group): skipped (DYNID_BENCH_ONLY_GPU=1)");
        return;
    }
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

/// `DYNID_BENCH_REPS`: comma-separated database sizes (repetitions of 6 × 512 samples) of the GPU group; by
/// default 702 (the report's database), 10,000 and 100,000.
fn gpu_sizes() -> Vec<usize> {
    match std::env::var("DYNID_BENCH_REPS") {
        Ok(list) => list
            .split(',')
            .map(|n| n.trim().replace('_', "").parse().unwrap_or_else(|e| panic!("DYNID_BENCH_REPS: {n:?}: {e}")))
            .collect(),
        Err(_) => vec![MOTIONS * REPS_PER_MOTION, 10_000, LARGE_REPS],
    }
}

fn env_flag(name: &str) -> bool {
    std::env::var(name).as_deref() == Ok("1")
}

/// `random(n, seed)` generated on all threads (a 1,000,000-repetition database is 3 G floats).
fn random_parallel(n: usize, seed: u32) -> Vec<f32> {
    let part = n.div_ceil(threads()).max(1);
    let mut out = vec![0f32; n];
    std::thread::scope(|scope| {
        for (i, dst) in out.chunks_mut(part).enumerate() {
            scope.spawn(move || dst.copy_from_slice(&random(dst.len(), seed.wrapping_add(i as u32 * 7919))));
        }
    });
    out
}

/// The GPU twin through resident blocks (`CriteriaBlocks`: the database uploaded once, upload timed apart),
/// beside the CPU in the same run, over database sizes from the report's 702 repetitions up (`DYNID_BENCH_REPS`),
/// for one query and a batch of 64, both for the counts (every count read back) and for the best repetitions
/// (reduced on the device, `n_queries × 8` u32 read back: the recognition path). Every timed call waits for the
/// queue (its results are read back inside the timed region).
///
/// Runs only with `DYNID_BENCH_GPU=1` and an adapter. On llvmpipe (CI's software Vulkan) the "GPU" figures
/// measure the CPU again, through Mesa's shader compiler, and say nothing about a GPU. `DYNID_BENCH_SUMMARY_ONLY=1`
/// skips criterion's sampling and prints only the SUMMARY lines (medians of a few calls; what
/// `benches/gpu_device_all.sh` uses); `DYNID_BENCH_BACKENDS` (default `cpu,gpu`) picks the backends of this group and
/// `DYNID_BENCH_ONLY_GPU=1` skips the CPU-only group.
fn bench_criteria_gpu(c: &mut Criterion) {
    if !env_flag("DYNID_BENCH_GPU") {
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
    let summary_only = env_flag("DYNID_BENCH_SUMMARY_ONLY");
    let names = std::env::var("DYNID_BENCH_BACKENDS").unwrap_or_else(|_| "cpu,gpu".to_string());
    let backends: Vec<Backend> = names
        .split(',')
        .map(|name| match name.trim() {
            "cpu" => Backend::cpu(),
            "gpu" => gpu.clone(),
            other => panic!("DYNID_BENCH_BACKENDS: unknown backend {other:?} (cpu, gpu)"),
        })
        .collect();
    let queries = random(BATCH * REP_LEN, 17);
    for n_reps in gpu_sizes() {
        let name = format!("reps_{n_reps}");
        let started = Instant::now();
        let block = random_parallel(n_reps * REP_LEN, 5);
        eprintln!("criteria_gpu: {n_reps} repetitions generated in {:.1} s", started.elapsed().as_secs_f64());
        for backend in &backends {
            let started = Instant::now();
            let blocks =
                dynid::compute::CriteriaBlocks::new(backend, CHANNELS, vec![(&block, n_reps, LEN)]).expect("upload");
            // The first call compiles the pipelines and waits for the upload: outside the timings.
            blocks.best_repetitions(0, &queries[..REP_LEN], 1, EPS, &[], false).expect("warm-up");
            let upload = started.elapsed().as_secs_f64();
            eprintln!(
                "SUMMARY {} {name}: upload {upload:.3} s ({} bytes on the device, first call included)",
                backend.name(),
                blocks.device_bytes()
            );
            let mut group = c.benchmark_group(format!("criteria_{}_{name}", backend.name()));
            group.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3));
            let runs = 7;
            for n_queries in [1, BATCH] {
                let batch = &queries[..n_queries * REP_LEN];
                let counts = || {
                    black_box(blocks.counts(0, batch, n_queries, EPS).expect("counts"));
                };
                let best = || {
                    black_box(blocks.best_repetitions(0, batch, n_queries, EPS, &[], false).expect("best"));
                };
                group.throughput(Throughput::Elements((n_queries * n_reps * REP_LEN) as u64));
                if !summary_only {
                    group.bench_function(format!("counts_queries_{n_queries}"), |b| b.iter(counts));
                    group.bench_function(format!("best_queries_{n_queries}"), |b| b.iter(best));
                }
                for (op, seconds) in [("counts", median_seconds(runs, counts)), ("best", median_seconds(runs, best))] {
                    summary(
                        &format!("{} {name} {op}, {n_queries} queries", backend.name()),
                        seconds,
                        n_queries,
                        n_reps,
                    );
                    eprintln!(
                        "SUMMARY {} {name} {op}, {n_queries} queries: {:.1} queries/s",
                        backend.name(),
                        n_queries as f64 / seconds
                    );
                }
            }
            group.finish();
        }
    }
}

/// The elastic criterion (LCSS within a window δ) on one pair of 512-sample channels: the banded dynamic
/// programme (`lcss_dp`, the kernel before) against the bit-parallel one (`lcss_bits`, the kernel now), for the
/// windows of `--elastic 0.05` and `0.1`; throughput in window cells (512 × (2δ + 1)). Then the whole elastic
/// kernel (`elastic_counts`) for 52 queries against one motion's 27 repetitions on all threads. `bits_4eps_*`: the
/// tuning's four ε at once (`lcss_bits_multi`), four counts per iteration.
fn bench_elastic(c: &mut Criterion) {
    use dynid::compute::elastic::{
        LcssScratch, elastic_counts, lcss_bits, lcss_bits_multi, lcss_bits_portable, lcss_dp,
    };
    let a: Vec<f32> = (0..LEN).map(|i| (i as f32 * 0.05).sin()).collect();
    let b: Vec<f32> = (0..LEN).map(|i| ((i as f32 - 5.0) * 0.051).sin()).collect();
    let mut group = c.benchmark_group(format!("elastic_pair_{LEN}"));
    for band in [26usize, 51] {
        group.throughput(Throughput::Elements((LEN * (2 * band + 1)) as u64));
        let mut rows = (vec![0u32; LEN + 1], vec![0u32; LEN + 1]);
        group.bench_function(format!("dp_band_{band}"), |x| {
            x.iter(|| lcss_dp(black_box(&a), black_box(&b), EPS, band, &mut rows))
        });
        let mut words = LcssScratch::default();
        group.bench_function(format!("bits_band_{band}"), |x| {
            x.iter(|| lcss_bits(black_box(&a), black_box(&b), EPS, band, &mut words))
        });
        group.bench_function(format!("bits_portable_band_{band}"), |x| {
            x.iter(|| lcss_bits_portable(black_box(&a), black_box(&b), EPS, band, &mut words))
        });
        // The tuning's default ε grid in one pass (four counts per iteration).
        let grid = [0.02f32, 0.05, 0.1, 0.2];
        let mut out = [0u32; 4];
        group.bench_function(format!("bits_4eps_band_{band}"), |x| {
            x.iter(|| lcss_bits_multi(black_box(&a), black_box(&b), &grid, band, &mut words, &mut out))
        });
    }
    group.finish();
    // The batch kernel on the CPU, and with DYNID_BENCH_ELASTIC_GPU=1 on the GPU too (the block uploaded at every call, as
    // `elastic_counts` does): one motion's 27 repetitions against 52 queries, and a leave-one-out-sized call of
    // 64 queries against 702 repetitions.
    let gpu = env_flag("DYNID_BENCH_ELASTIC_GPU")
        .then(Backend::gpu)
        .and_then(|g| g.map_err(|e| eprintln!("elastic gpu: {e}")).ok());
    for (nq, nr) in [(52usize, REPS_PER_MOTION), (64, 702)] {
        let block = random(nr * REP_LEN, 7);
        let queries = random(nq * REP_LEN, 11);
        let mut group = c.benchmark_group(format!("elastic_counts_{nq}x{nr}x{CHANNELS}x{LEN}"));
        group.sample_size(10);
        for band in [26usize, 51] {
            group.throughput(Throughput::Elements((nq * nr * CHANNELS * LEN * (2 * band + 1)) as u64));
            let backends = std::iter::once(("band", Backend::Cpu)).chain(gpu.clone().map(|g| ("gpu_band", g)));
            for (label, backend) in backends {
                group.bench_function(format!("{label}_{band}"), |x| {
                    x.iter(|| elastic_counts(&backend, &block, nr, &queries, nq, CHANNELS, LEN, &[EPS], band).unwrap())
                });
            }
        }
        group.finish();
    }
}

criterion_group!(benches, bench_criteria, bench_criteria_gpu, bench_elastic);
criterion_main!(benches);
