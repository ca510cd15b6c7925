//! `dynid batch`: bulk reanalysis of many subjects' recordings against one motion database — recognition, then
//! identification with the recognised repetition's regressor — parallel, resumable and shardable.
//!
//! The subjects manifest is a CSV with `subject` and `path` (a wrench CSV, a C3D file — its plates'
//! ground-on-body wrench — or a synthetic-lab motion directory) or `session` (a session manifest, as
//! `pipeline --session` reads it: its recordings are identified together), optional `series` (compare within that
//! series only), `wrench` (the ground-on-body wrench CSV; default: the recording itself, or the directory's
//! `wrench.csv`) and `mass`, `height`, `sex` (the subject's anthropometry: identification by the session
//! estimator on `builtin:human` scaled to it, under its tables; without, least squares on the database's model).
//! Each row runs [`dynid::method::identify_without_mocap`].
//!
//! Per row (0-based index `<row>`, six digits): `<out>/<subject>/<row>.json` (recognition and identification)
//! and the report directory `<out>/<subject>/<row>/` (`index.html`, the plots of Figures 16–22, results.json,
//! criteria.csv, parameters.csv). Both are written in `<out>/.staging-<row>` first and renamed into place, the
//! JSON last: the JSON is the row's completion mark, so a finished row is skipped when the batch runs again, and
//! a killed run leaves no partial output (at worst a staging directory, or a report without its JSON, both
//! replaced when the row is run again). `--shard I/N` takes the rows whose index is `I − 1` modulo N, so N
//! independent jobs (a Slurm array, Kubernetes indexed jobs) cover the manifest exactly once, into one `<out>`.

use anyhow::{Context, Result, bail};
use clap::Args;
use dynid::compute::Backend;
use dynid::io::csv;
use dynid::method::{MethodOptions, Recording, identify_without_mocap};
use dynid::recognition::build::is_c3d;
use dynid::recognition::database::Database;
use dynid::recognition::recognize::RecognizeOptions;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Args)]
pub struct BatchArgs {
    /// The motion database.
    #[arg(long)]
    db: PathBuf,
    /// The subjects manifest (`subject, path` or `session`, optional `series, wrench, mass, height, sex`).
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
    /// The ε threshold, or `auto`: the database's tuned choice for each row's series (pooled without one), from
    /// `dynid db tune`.
    #[arg(long, default_value = "0.05")]
    eps: super::EpsArg,
    /// auto, cpu or gpu for the criteria kernel (default: $DYNID_BACKEND, else the CPU).
    #[arg(long)]
    backend: Option<String>,
    /// Parallel rows (default: the available cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Do not write the per-row report directories (plots and index.html); the JSON only.
    #[arg(long)]
    no_report: bool,
    /// Machine-readable output: this shard's finished rows and failures.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    weight: super::DataWeightArgs,
}

type Row = dynid::method::batch::BatchRow;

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
    Ok(dynid::method::batch::read_batch_manifest(path)?)
}

/// The ground-on-body wrench of a row: its `wrench` file, a C3D file's plates, or a wrench CSV.
fn read_row_wrench(path: &Path) -> Result<csv::WrenchSeries> {
    Ok(if is_c3d(path) {
        dynid::io::c3d::C3d::read(path)?.ground_wrench(&Default::default())?
    } else {
        csv::read_wrench(path, &csv::WrenchReadOptions { ignore_extra_columns: true, ..Default::default() })?
    })
}

/// Recognises and identifies one row with the method ([`identify_without_mocap`]): its recording, or every
/// recording of its `session` manifest, identified together — Bayesian on the subject's scaled tables when the row
/// gives `mass` and `height`, least squares on the database's model otherwise. With `report`, writes its report
/// directory there.
fn analyse(
    db: &Database,
    backend: &Backend,
    model: &dynid::model::Model,
    row: &Row,
    eps: super::EpsArg,
    data_weight: dynid::dynamics::session::DataWeight,
    report: Option<&Path>,
) -> Result<Value> {
    let (eps, matching, tuned) = super::resolve_eps(db, eps, None, row.series.as_deref())?;
    let recordings: Vec<Recording> = match &row.session {
        Some(m) => dynid::method::read_session_manifest(m)?
            .into_iter()
            .map(|(p, _)| Recording::read(&p))
            .collect::<dynid::Result<_>>()?,
        None => {
            let mut r = Recording::read(&row.path)?;
            if row.wrench_given {
                r.wrench = read_row_wrench(&row.wrench)?;
            }
            vec![r]
        }
    };
    let options = MethodOptions {
        data_weight,
        series: row.series.clone(),
        subject: row.anthropometry.clone(),
        backend: backend.clone(),
        ..MethodOptions::new(RecognizeOptions { eps, matching, ..Default::default() })
    };
    let r = identify_without_mocap(db, model, &recordings, &options, &mut |_, _| {})?;
    let first = &r.recordings[0];
    let best = first.recognition.best().context("no candidate motion")?;
    let rep = &db.motion(best.motion).repetitions[best.best_repetition];
    let id = &r.session.identification;
    if let Some(dir) = report {
        super::pipeline::write_session_report(db, &r, None, dir)?;
    }
    let mut identification = id.to_json(&r.model, &r.session.layout);
    identification["prior"] = json!(r.subject_spec);
    identification["session"] = super::identify::session_json(&r.session, &r.session_options);
    Ok(json!({
        "subject": row.subject,
        "row": row.index,
        "recording": first.recognition.query,
        "recordings": r.recordings.iter().map(|x| {
            let b = x.recognition.best().expect("recognised");
            json!({"query": x.recognition.query, "series": b.series, "motion": b.name, "criterion_percent": b.criterion})
        }).collect::<Vec<_>>(),
        "recognised": {"series": best.series, "motion": best.name, "criterion_percent": best.criterion,
                       "closest_repetition": {"subject": rep.subject, "repetition": rep.repetition, "source": rep.source}},
        "identification": identification,
        "identified_percent": id.identified_percent,
        "total_mass": id.total_mass,
        "eps": eps,
        "matching": dynid::recognition::evaluate::matching_label(matching),
        "tuned": super::tuned_json(&tuned),
    }))
}

/// Runs one row into `out` through its staging directory (see the module docs for the order of the renames).
fn run_row(db: &Database, backend: &Backend, model: &dynid::model::Model, row: &Row, args: &BatchArgs) -> Result<()> {
    let stage = args.out.join(format!(".staging-{:06}", row.index));
    // A staging directory left by a killed run of this row (rows belong to one shard: nobody else's).
    if stage.exists() {
        std::fs::remove_dir_all(&stage).with_context(|| format!("removing {}", stage.display()))?;
    }
    std::fs::create_dir_all(&stage).with_context(|| format!("creating {}", stage.display()))?;
    let result = stage_and_publish(db, backend, model, row, args, &stage);
    if result.is_err() {
        // A failed row leaves nothing behind (best effort: the error that matters is the row's).
        let _ = std::fs::remove_dir_all(&stage);
    }
    result
}

/// The body of [`run_row`]: analyse into `stage`, then rename the report and the JSON into place.
fn stage_and_publish(
    db: &Database,
    backend: &Backend,
    model: &dynid::model::Model,
    row: &Row,
    args: &BatchArgs,
    stage: &Path,
) -> Result<()> {
    let staged_report = stage.join("report");
    let weight = args.weight.resolve(dynid::method::BORROWED_KINEMATICS_MAX_WEIGHT)?;
    let v = analyse(db, backend, model, row, args.eps, weight, (!args.no_report).then_some(staged_report.as_path()))?;
    let staged_json = stage.join("result.json");
    std::fs::write(&staged_json, serde_json::to_string_pretty(&v)?)
        .with_context(|| format!("writing {}", staged_json.display()))?;
    let subject_dir = args.out.join(&row.subject);
    std::fs::create_dir_all(&subject_dir).with_context(|| format!("creating {}", subject_dir.display()))?;
    if !args.no_report {
        let report = report_dir(&args.out, row);
        if report.exists() {
            // A report whose JSON never came (a run killed between the two renames).
            std::fs::remove_dir_all(&report).with_context(|| format!("removing {}", report.display()))?;
        }
        std::fs::rename(&staged_report, &report)
            .with_context(|| format!("moving the report to {}", report.display()))?;
    }
    let out = output(&args.out, row);
    std::fs::rename(&staged_json, &out).with_context(|| format!("moving the result to {}", out.display()))?;
    std::fs::remove_dir_all(stage).with_context(|| format!("removing {}", stage.display()))?;
    Ok(())
}

/// A row's result JSON (its completion mark).
fn output(out: &Path, r: &Row) -> PathBuf {
    out.join(&r.subject).join(format!("{:06}.json", r.index))
}

/// A row's report directory.
fn report_dir(out: &Path, r: &Row) -> PathBuf {
    out.join(&r.subject).join(format!("{:06}", r.index))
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
    let output = |r: &Row| output(&args.out, r);
    let todo: Vec<&Row> = rows.iter().filter(|r| !output(r).exists()).collect();
    if !args.json {
        super::status(format_args!(
            "batch: {} rows in shard {}/{shards}, {} already done, {} to run",
            rows.len(),
            shard + 1,
            rows.len() - todo.len(),
            todo.len()
        ));
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let bar = super::progress_bar(todo.len(), "analysing");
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
                        if let Err(e) = run_row(&db, &backend, &model, row, args) {
                            failed.push(format!("{}:{} ({}): {e:#}", args.manifest.display(), row.line, row.subject));
                        }
                        bar.inc(1);
                    }
                    failed
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_else(|_| vec!["a batch worker stopped on an internal error".into()]))
            .collect()
    });
    bar.finish_and_clear();
    // The summary: every finished row of this shard (this run's and earlier runs').
    let mut finished = Vec::new();
    for r in &rows {
        let Ok(text) = std::fs::read_to_string(output(r)) else { continue };
        let v: Value =
            serde_json::from_str(&text).with_context(|| format!("{} is not valid JSON", output(r).display()))?;
        finished.push((r, v));
    }
    if args.json {
        super::print_json(&json!({
            "shard": [shard + 1, shards],
            "rows": rows.len(),
            "ran": todo.len(),
            "finished": finished.iter().map(|(r, v)| json!({
                "subject": r.subject, "row": r.index, "result": output(r).display().to_string(),
                "report": (!args.no_report).then(|| report_dir(&args.out, r).join("index.html").display().to_string()),
                "recognised": v["recognised"], "identified_percent": v["identified_percent"], "total_mass": v["total_mass"],
            })).collect::<Vec<_>>(),
            "failures": failures,
        }))?;
    }
    if !args.json && !super::quiet() {
        println!(
            "{:<12} {:>6} {:<10} {:<8} {:>10} {:>11} {:>10}",
            "subject", "row", "series", "motion", "criterion", "identified", "mass"
        );
    }
    let done = finished.len();
    for (r, v) in finished.iter().filter(|_| !args.json && !super::quiet()) {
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
    if !args.json {
        super::status(format_args!(
            "{done}/{} rows of shard {}/{shards} finished; results and reports in {}",
            rows.len(),
            shard + 1,
            args.out.display()
        ));
    }
    if !failures.is_empty() {
        for f in &failures {
            eprintln!("failed: {f}");
        }
        bail!("{} of {} rows failed (rerun to retry them; finished rows are kept)", failures.len(), todo.len());
    }
    Ok(())
}
