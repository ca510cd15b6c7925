//! `dynid batch`: bulk reanalysis of many subjects' recordings against one motion database — recognition, then
//! identification with the recognised repetition's regressor — parallel, resumable and shardable.
//!
//! The subjects manifest is a CSV with `subject` and `path` (a recording CSV with the database's channels, or a
//! synthetic-lab motion directory), optional `series` (compare within that series only) and `wrench` (the
//! ground-on-body wrench CSV; default: the recording itself, or the directory's `wrench.csv`). One output file
//! per row, `<out>/<subject>/<row>.json`, written atomically: a finished row is skipped when the batch runs again,
//! and a killed run leaves no partial file. `--shard I/N` takes the rows whose index (0-based) is `I − 1`
//! modulo N, so N independent jobs (a Slurm array, Kubernetes indexed jobs) cover the manifest exactly once.

use anyhow::{Context, Result, bail};
use clap::Args;
use dynid::compute::Backend;
use dynid::dynamics::trial::{Trial, TrialOptions, identify_trial};
use dynid::io::csv;
use dynid::recognition::database::Database;
use dynid::recognition::identify::align_for_identification;
use dynid::recognition::preprocess::read_recording;
use dynid::recognition::recognize::{Query, RecognizeOptions, recognize};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Args)]
pub struct BatchArgs {
    /// The motion database.
    #[arg(long)]
    db: PathBuf,
    /// The subjects manifest (`subject, path[, series, wrench]`).
    #[arg(long)]
    manifest: PathBuf,
    /// The model of the database's trajectories (as given to `db build --model`).
    #[arg(long)]
    model: String,
    /// Attach the URDF's root link to the world by a free-flyer joint.
    #[arg(long)]
    floating_base: bool,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Run only shard I of N (1-based), e.g. `--shard 3/8`.
    #[arg(long)]
    shard: Option<String>,
    /// The ε threshold.
    #[arg(long, default_value_t = 0.05)]
    eps: f32,
    /// auto, cpu or gpu for the criteria kernel (default: $DYNID_BACKEND, else the CPU).
    #[arg(long)]
    backend: Option<String>,
    /// Parallel rows (default: the available cores).
    #[arg(long)]
    jobs: Option<usize>,
}

/// One manifest row.
struct Row {
    index: usize,
    line: u64,
    subject: String,
    path: PathBuf,
    series: Option<String>,
    wrench: PathBuf,
}

/// `I/N` → (I − 1, N).
pub fn parse_shard(text: &str) -> Result<(usize, usize)> {
    let (i, n) = text.split_once('/').with_context(|| format!("--shard {text:?}: expected I/N, e.g. 2/8"))?;
    let (i, n): (usize, usize) = (
        i.trim().parse().with_context(|| format!("--shard {text:?}: I is not a number"))?,
        n.trim().parse().with_context(|| format!("--shard {text:?}: N is not a number"))?,
    );
    if n == 0 || i == 0 || i > n {
        bail!("--shard {text:?}: needs 1 ≤ I ≤ N");
    }
    Ok((i - 1, n))
}

fn read_rows(path: &Path) -> Result<Vec<Row>> {
    let base = path.parent().unwrap_or(Path::new(""));
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut reader = ::csv::ReaderBuilder::new().trim(::csv::Trim::All).from_reader(text.as_bytes());
    let header: Vec<String> =
        reader.headers().with_context(|| format!("{}: header", path.display()))?.iter().map(str::to_string).collect();
    let col = |n: &str| header.iter().position(|h| h == n);
    let (Some(sc), Some(pc)) = (col("subject"), col("path")) else {
        bail!(
            "{}:1: the subjects manifest needs `subject` and `path` columns; the header is {}",
            path.display(),
            header.join(", ")
        );
    };
    let (series_c, wrench_c) = (col("series"), col("wrench"));
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let line = i as u64 + 2;
        let record = record.with_context(|| format!("{}:{line}", path.display()))?;
        let get = |c: Option<usize>| c.and_then(|c| record.get(c)).map(str::trim).filter(|s| !s.is_empty());
        let subject = get(Some(sc)).with_context(|| format!("{}:{line}: subject is empty", path.display()))?;
        if subject.contains(['/', '\\']) || subject == "." || subject == ".." {
            bail!(
                "{}:{line}: subject {subject:?} must be a plain name (it names the output directory)",
                path.display()
            );
        }
        let p = base.join(get(Some(pc)).with_context(|| format!("{}:{line}: path is empty", path.display()))?);
        let wrench = match get(wrench_c) {
            Some(w) => base.join(w),
            None if p.is_dir() => p.join("wrench.csv"),
            None => p.clone(),
        };
        rows.push(Row {
            index: i,
            line,
            subject: subject.to_string(),
            path: p,
            series: get(series_c).map(str::to_string),
            wrench,
        });
    }
    if rows.is_empty() {
        bail!("{}: the subjects manifest lists no rows", path.display());
    }
    Ok(rows)
}

fn analyse(db: &Database, backend: &Backend, model: &dynid::model::Model, row: &Row, eps: f32) -> Result<Value> {
    let file = if row.path.is_dir() { row.path.join("wrench.csv") } else { row.path.clone() };
    let rec = read_recording(&file, Some(db.channels()))?;
    let t0 = rec.time[0];
    let query =
        Query { source: file.display().to_string(), sample_rate_hz: rec.sample_rate()?, data: rec.data, exclude: None };
    let options = RecognizeOptions { eps, ..Default::default() };
    let r = recognize(db, backend, &[query], row.series.as_deref(), &options)?.remove(0);
    let best = r.best().context("no candidate motion")?;
    let wrench = csv::read_wrench(&row.wrench, &csv::WrenchReadOptions { ignore_extra_columns: true })?;
    let aligned = align_for_identification(db, best, model, &Default::default(), &wrench, t0)?;
    let name = format!("{} ({})", row.subject, file.display());
    let options = TrialOptions { threads: 1, ..Default::default() };
    let result = identify_trial(
        model,
        &Trial { name: &name, trajectory: &aligned.trajectory, wrench: &aligned.wrench },
        &[],
        &options,
    )?;
    let rep = &db.motion(best.motion).repetitions[best.best_repetition];
    let id = &result.identification;
    Ok(json!({
        "subject": row.subject,
        "row": row.index,
        "recording": file.display().to_string(),
        "recognised": {"series": best.series, "motion": best.name, "criterion_percent": best.criterion,
                       "closest_repetition": {"subject": rep.subject, "repetition": rep.repetition, "source": rep.source}},
        "identification": id.to_json(model, &result.layout),
        "identified_percent": id.identified_percent,
        "total_mass": id.total_mass,
    }))
}

pub fn batch_command(args: &BatchArgs) -> Result<()> {
    let (shard, shards) = match &args.shard {
        Some(s) => parse_shard(s)?,
        None => (0, 1),
    };
    let db = Database::open(&args.db)?;
    let model = super::database_model(&db, &args.model, args.floating_base)?;
    let backend = match args.backend.clone().or_else(|| std::env::var(dynid::compute::BACKEND_ENV).ok()).as_deref() {
        None | Some("auto") | Some("") => Backend::cpu(),
        Some(n) => Backend::from_name(n)?,
    };
    let rows: Vec<Row> = read_rows(&args.manifest)?.into_iter().filter(|r| r.index % shards == shard).collect();
    let output = |r: &Row| args.out.join(&r.subject).join(format!("{:06}.json", r.index));
    let todo: Vec<&Row> = rows.iter().filter(|r| !output(r).exists()).collect();
    println!(
        "batch: {} rows in shard {}/{shards}, {} already done, {} to run",
        rows.len(),
        shard + 1,
        rows.len() - todo.len(),
        todo.len()
    );
    let bar = indicatif::ProgressBar::new(todo.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len}, {elapsed}, eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message("analysing");
    let jobs = args.jobs.unwrap_or_else(dynid::compute::available_threads).max(1);
    let next = AtomicUsize::new(0);
    let failures: Vec<String> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..jobs.min(todo.len().max(1)))
            .map(|_| {
                scope.spawn(|| {
                    let mut failed = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(row) = todo.get(i) else { break };
                        let result = analyse(&db, &backend, &model, row, args.eps).and_then(|v| {
                            let path = output(row);
                            std::fs::create_dir_all(path.parent().expect("subject directory"))?;
                            dynid::io::write_atomic(&path, serde_json::to_string_pretty(&v)?.as_bytes())?;
                            Ok(())
                        });
                        if let Err(e) = result {
                            failed.push(format!("{}:{} ({}): {e:#}", args.manifest.display(), row.line, row.subject));
                        }
                        bar.inc(1);
                    }
                    failed
                })
            })
            .collect();
        workers.into_iter().flat_map(|w| w.join().expect("batch worker panicked")).collect()
    });
    bar.finish_and_clear();
    // The summary: every finished row of this shard (this run's and earlier runs').
    println!(
        "{:<12} {:>6} {:<10} {:<8} {:>10} {:>11} {:>10}",
        "subject", "row", "series", "motion", "criterion", "identified", "mass"
    );
    let mut done = 0;
    for r in &rows {
        let Ok(text) = std::fs::read_to_string(output(r)) else { continue };
        let v: Value =
            serde_json::from_str(&text).with_context(|| format!("{} is not valid JSON", output(r).display()))?;
        done += 1;
        println!(
            "{:<12} {:>6} {:<10} {:<8} {:>9.1}% {:>10.1}% {:>8.2}kg",
            r.subject,
            r.index,
            v["recognised"]["series"].as_str().unwrap_or("?"),
            v["recognised"]["motion"].as_str().unwrap_or("?"),
            v["recognised"]["criterion_percent"].as_f64().unwrap_or(f64::NAN),
            v["identified_percent"].as_f64().unwrap_or(f64::NAN),
            v["total_mass"].as_f64().unwrap_or(f64::NAN)
        );
    }
    println!("{done}/{} rows of shard {}/{shards} finished; results in {}", rows.len(), shard + 1, args.out.display());
    if !failures.is_empty() {
        for f in &failures {
            eprintln!("failed: {f}");
        }
        bail!("{} of {} rows failed (rerun to retry them; finished rows are kept)", failures.len(), todo.len());
    }
    Ok(())
}
