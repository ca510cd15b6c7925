//! `dynid db …`, `dynid recognize` and `dynid eval recognition`.

use super::progress_bar;
use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use dynid::compute::Backend;
use dynid::recognition::build::{BuildOptions, build_database, read_entry, read_manifest, read_recording_file};
use dynid::recognition::database::Database;
use dynid::recognition::evaluate::{evaluate, labelled_queries, matching_label};
use dynid::recognition::preprocess::PreprocessOptions;
use dynid::recognition::recognize::{Matching, Query, Recognition, RecognizeOptions, prepare_queries, score};
use dynid::signal::ChannelSelection;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum DbCommand {
    /// Build a motion database from a manifest of recordings.
    #[command(
        after_help = "The manifest lists `path, series, motion[, subject, repetition, trajectory]`; a path is a \
recording CSV (`time, <channel>...`), a C3D file (`.c3d`: all force plates summed into the ground-on-body wrench \
fx..mz, N and N·m, lab frame, about the lab origin) or a synthetic-lab motion directory (its --lab-file is read: \
wrench.csv, or plates.c3d from `sim lab --c3d`). Recordings at another rate than --rate are resampled (FFT).\n\n\
Examples:\n  \
dynid sim lab --subject S1 --out lab && dynid db build --manifest lab/manifest.csv --out s1.db\n  \
dynid db build --manifest trials.csv --channels fz --recut-channel fz --out fz_only.db\n  \
dynid sim lab --subject S1 --c3d --out lab && dynid db build --manifest lab/manifest.csv --lab-file plates.c3d --rate 200 --out s1_c3d.db"
    )]
    Build(BuildArgs),
    /// Describe a motion database: channels, motions, repetitions, preprocessing, model.
    #[command(after_help = "Examples:\n  dynid db info s1.db\n  dynid db info s1.db --json --no-verify")]
    Info {
        db: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
        /// Skip the checksum verification (opens a large database without reading it whole).
        #[arg(long)]
        no_verify: bool,
    },
    /// Choose ε and the elastic band per series (and the re-cut, with --recut-grid) by leave-one-out recognition
    /// of the database's own repetitions, and store the choice in its metadata (used by `--eps auto`).
    #[command(after_help = "Every repetition of the build manifest is recognised against the rest, within its \
series, at every ε × band of the grid; each series gets its most accurate point (ties: plain before elastic, the \
narrower band, the ε nearest 0.05), and queries of unknown series the best point pooled over the series. The \
database is rewritten atomically with its tensors unchanged. With --recut-grid xcorr,none the database is also \
rebuilt with the other re-cut and tuned again; the re-cut of the better pooled point wins (ties: the database's \
own), and the file then holds its tensors.\n\n\
Examples:\n  dynid db tune s1.db --manifest lab/manifest.csv\n  \
dynid db tune s1.db --manifest lab/manifest.csv --recut-grid xcorr,none\n  \
dynid db tune s1.db --manifest lab/manifest.csv --eps-grid 0.02,0.05,0.1,0.2 --elastic-grid 0,0.02,0.05,0.1 --json")]
    Tune(TuneArgs),
}

#[derive(Args)]
pub struct TuneArgs {
    /// The motion database (rewritten with its tuning).
    db: PathBuf,
    /// The manifest the database was built from (its recordings are the leave-one-out queries).
    #[arg(long)]
    manifest: PathBuf,
    /// ε values of the grid, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.02,0.05,0.1,0.2")]
    eps_grid: Vec<f32>,
    /// Elastic band fractions of the grid, comma-separated (0 = the plain criterion).
    #[arg(long, value_delimiter = ',', default_value = "0,0.05")]
    elastic_grid: Vec<f64>,
    /// Re-cuts to choose from, comma-separated (xcorr, none); default: the database's own. Another re-cut that
    /// recognises better rebuilds the database's tensors with it (the time doubles).
    #[arg(long, value_delimiter = ',')]
    recut_grid: Vec<String>,
    /// The file read in a synthetic-lab directory entry.
    #[arg(long, default_value = "wrench.csv")]
    lab_file: String,
    /// auto, cpu or gpu (default: $DYNID_BACKEND, else auto).
    #[arg(long)]
    backend: Option<String>,
    /// Machine-readable output (the tuning document).
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub struct BuildArgs {
    /// The manifest CSV.
    #[arg(long)]
    manifest: PathBuf,
    /// The database file to write (atomically).
    #[arg(long)]
    out: PathBuf,
    /// Channels to read, comma-separated, in order (default: every column but `time` of the first recording).
    #[arg(long, value_delimiter = ',')]
    channels: Option<Vec<String>>,
    /// The file read in a synthetic-lab directory entry (a recording CSV, or a C3D file such as plates.c3d).
    #[arg(long, default_value = "wrench.csv")]
    lab_file: String,
    /// Resample every recording to this rate first, Hz (default: the first recording's rate; a C3D file's is its
    /// analog rate).
    #[arg(long)]
    rate: Option<f64>,
    /// How repetitions (and later queries) are re-cut: `xcorr` (against the motion's reference repetition by
    /// cross-correlation, report Algorithm 3) or `none` (recordings that are not cut around one repetition, such
    /// as fixed windows of an activity: kept whole, only resampled and normalised).
    #[arg(long, default_value = "xcorr")]
    recut: String,
    /// The channel the re-cut correlates (the report used Fz), or `all`.
    #[arg(long, default_value = "all")]
    recut_channel: String,
    /// Do not divide each channel by its maximum |value|.
    #[arg(long)]
    no_normalize: bool,
    /// The model the repetitions' trajectories are for (recorded with its fingerprint, checked by
    /// `recognize --identify`).
    #[arg(long)]
    model: Option<String>,
    /// Attach the URDF's root link to the world by a free-flyer joint.
    #[arg(long)]
    floating_base: bool,
    /// Machine-readable output (what was written).
    #[arg(long)]
    json: bool,
    /// Then tune ε and the elastic band on the database's own repetitions (`db tune` with its default grid).
    #[arg(long)]
    tune: bool,
}

#[derive(Args)]
pub struct RecognizeArgs {
    /// The motion database.
    #[arg(long)]
    db: PathBuf,
    /// One query: a recording CSV (`time, <channel>...` with the database's channels), a C3D file (its plates'
    /// ground-on-body wrench) or a lab directory.
    #[arg(long, conflicts_with = "queries", required_unless_present = "queries")]
    query: Option<PathBuf>,
    /// A manifest of queries (`path[, series, motion, subject]`); with labels, the accuracy is printed.
    #[arg(long)]
    queries: Option<PathBuf>,
    #[command(flatten)]
    scoring: ScoringArgs,
    /// Compare only with the motions of this series.
    #[arg(long)]
    series: Option<String>,
    /// How many motions to list per query.
    #[arg(long, default_value_t = 5)]
    top: usize,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
    /// Then identify the subject's base parameters with the closest repetition's regressor by the session
    /// estimator's least squares (parallel filter, as `pipeline` without the subject's anthropometry; needs --wrench and
    /// --model, and a database with trajectories).
    #[arg(long, requires_all = ["wrench", "model", "out"])]
    identify: bool,
    /// The query subject's wrench CSV (ground-on-body, world frame, moments about the origin).
    #[arg(long)]
    wrench: Option<PathBuf>,
    /// The model of the database's trajectories (as given to `db build --model`).
    #[arg(long)]
    model: Option<String>,
    /// Attach the URDF's root link to the world by a free-flyer joint.
    #[arg(long)]
    floating_base: bool,
    /// The identification JSON to write.
    #[arg(long)]
    out: Option<PathBuf>,
    /// The file read in a synthetic-lab directory query.
    #[arg(long, default_value = "wrench.csv")]
    lab_file: String,
    /// Write a report directory (results.json, criteria.csv, SVG/PNG plots, index.html) for the one --query;
    /// with --identify it includes the identified parameters.
    #[arg(long, conflicts_with = "queries")]
    report: Option<PathBuf>,
}

#[derive(Args)]
pub struct ScoringArgs {
    /// The ε threshold on normalised samples, or `auto`: the database's tuned ε and matching for --series (the
    /// pooled choice without), stored by `dynid db tune`.
    #[arg(long, default_value = "0.05")]
    eps: super::EpsArg,
    /// Channel weights of the mean criterion, comma-separated (default: equal).
    #[arg(long, value_delimiter = ',')]
    weights: Option<Vec<f64>>,
    /// Elastic matching with a time-warp band of this fraction of the motion's length (e.g. 0.05; 0: plain), or
    /// `auto` for the database's tuned matching.
    #[arg(long)]
    elastic: Option<super::ElasticArg>,
    /// auto, cpu or gpu (default: $DYNID_BACKEND, else auto).
    #[arg(long)]
    backend: Option<String>,
}

#[derive(Subcommand)]
pub enum EvalCommand {
    /// Recognition accuracy per series (the report's Tables 3–5), plain and elastic, over several ε.
    #[command(after_help = "Examples:\n  \
dynid eval recognition --db s1.db --queries lab_s1/manifest.csv --leave-one-out --out eval_s1\n  \
dynid eval recognition --db s1.db --queries lab_s2/manifest.csv --elastic 0,0.05 --out eval_s2")]
    Recognition(EvalArgs),
    /// Identification after recognition against the truth (the report's Figure 21), beside identification with
    /// the subject's own motion capture.
    #[command(after_help = "Example (synthetic lab, S2 against the S1 database):\n  \
dynid eval identify --db s1.db --queries lab_s2/manifest.csv --model lab_s1/S1.urdf --truth lab_s2/S2.urdf --out eval_id_s2")]
    Identify(Box<EvalIdentifyArgs>),
    /// Identified parameters against a known truth (the synthetic lab's subject URDF), beside the
    /// subject-scaled tables: segment masses, centres of mass, inertias, ±2σ coverage, unseen wrench.
    #[command(after_help = "Example (S2 of the synthetic lab, identified from its rep-1 motions):\n  \
dynid eval truth --model builtin:human:mass=58,height=1.63,sex=female --params id.json --truth lab_s2/S2.urdf --unseen rep2_truth.csv")]
    Truth(super::eval_truth::EvalTruthArgs),
}

#[derive(Args)]
pub struct EvalIdentifyArgs {
    #[arg(long)]
    db: PathBuf,
    /// A labelled manifest with each query's own `trajectory` (for the own-mocap comparison).
    #[arg(long)]
    queries: PathBuf,
    /// The model of the database's trajectories.
    #[arg(long)]
    model: String,
    /// The query subject's true model (its URDF from `dynid sim lab`).
    #[arg(long)]
    truth: String,
    #[command(flatten)]
    scoring: ScoringArgs,
    /// `ols` (the report's ΦB = YB1⁺F), `wls`, `prior`, `consistent`.
    #[arg(long, default_value = "ols")]
    method: String,
    /// Output directory for identification.csv and identification.json.
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long, default_value = "wrench.csv")]
    lab_file: String,
    /// The IMU placements (`imu::body` placement CSV, e.g. the sim lab's imu_sensors.csv): each query's
    /// `imu_<name>.csv` files correct the recognised regressor (report 3.1.3), scored as a third regressor.
    #[arg(long)]
    imu_sensors: Option<PathBuf>,
    /// With --imu-sensors: also give each replaced left/right joint's counterpart the mirrored values (the
    /// report's proposal for symmetric motions; joints observed on both sides keep their own).
    #[arg(long)]
    imu_mirror: bool,
    /// With --imu-sensors: frames of the feet that stay on the plates (comma-separated; empty: keep the
    /// repetition's base). The base is moved so that they stay where the repetition had them.
    #[arg(long, value_delimiter = ',', default_value = "l_sole,r_sole")]
    stance_feet: Vec<String>,
    /// Machine-readable output (identification.json's summary).
    #[arg(long)]
    json: bool,
    /// The evaluation ladder of a whole session (`--queries` lists the subject's recordings, with their own
    /// `trajectory` for the own-mocap rung): tables alone · recognition · recognition + the report's IMUs ·
    /// recognition + the suit (every sensor of --imu-sensors) · own motion capture, each identified by the
    /// session estimator on builtin:human scaled to --subject-mass/--subject-height/--subject-sex and scored
    /// against --truth (segments, base parameters, ±2σ, and with --unseen the unseen motions' wrench and
    /// whole-body CoM). Writes OUT/ladder.json.
    #[arg(long, requires_all = ["subject_mass", "subject_height"])]
    session: bool,
    #[arg(long)]
    subject_mass: Option<f64>,
    #[arg(long)]
    subject_height: Option<f64>,
    #[arg(long, default_value = "male")]
    subject_sex: String,
    /// With --session: a trials list (`trajectory[, wrench]`) of motions not identified on, with their true
    /// trajectories (e.g. the lab's rep-2 truth.csv files).
    #[arg(long)]
    unseen: Option<PathBuf>,
    /// With --session, on every rung that identifies:
    /// model a constant error of every one-degree-of-freedom joint's angle, the same in all trials (an IMU
    /// mounted askew, a marker placed off its landmark), with this a-priori σ in degrees: the errors are estimated
    /// with the parameters and marginalised out of their σ (bayes; docs/identification.md, "Shared joint offsets").
    #[arg(long, value_name = "DEG")]
    joint_offset_sd: Option<f64>,
    /// With --session and --imu-sensors: the sensors' grade (`ideal`, `research`, `consumer`, `lab`, or a spec
    /// FILE.json, as `sim lab --imu-grade`): the IMU rungs model what it gets wrong (unknown mounting, soft
    /// tissue, the suit's and the chip's time-varying error) and their data weigh what that leaves
    /// (docs/identification.md, "What the sensors are worth"). Without: the trials' noise and dispersion alone.
    #[arg(long, value_name = "GRADE")]
    imu_grade: Option<String>,
    /// With --session: the own-motion-capture rung models skin markers' soft-tissue artefact (per joint a shared
    /// error proportional to its angle, of the published size of its region; estimated and marginalised).
    #[arg(long)]
    mocap_soft_tissue: bool,
    /// With --session: the data weight of the rungs without motion capture (own motion capture: estimated, no
    /// bound).
    #[command(flatten)]
    weight: super::DataWeightArgs,
}

#[derive(Args)]
pub struct EvalArgs {
    #[arg(long)]
    db: PathBuf,
    /// A labelled manifest (`path, series, motion[, subject]`).
    #[arg(long)]
    queries: PathBuf,
    /// The queries are the database's own repetitions: exclude each from its own candidates.
    #[arg(long)]
    leave_one_out: bool,
    /// ε values, comma-separated; or `auto`: the database's tuned choice for a query of unknown series (ε and
    /// matching, as `recognize --eps auto` uses them; `dynid db tune`).
    #[arg(long, value_delimiter = ',', default_value = "0.001,0.05,0.1,0.2")]
    eps: Vec<super::EpsArg>,
    /// Elastic band fractions to evaluate besides the plain criterion, comma-separated (0 = plain).
    #[arg(long, value_delimiter = ',')]
    elastic: Vec<f64>,
    #[arg(long, value_delimiter = ',')]
    weights: Option<Vec<f64>>,
    #[arg(long)]
    backend: Option<String>,
    /// Output directory for accuracy.csv and results.json (written atomically).
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long, default_value = "wrench.csv")]
    lab_file: String,
    #[arg(long)]
    json: bool,
}

/// The backend of the criteria kernel: `--backend`, else `$DYNID_BACKEND`, else the CPU. `auto` keeps the
/// criteria on the CPU: the GPU kernel re-uploads the database at every call until it is kept resident
/// (issue #8), which costs more than the CPU scan; `--backend gpu` runs it (same counts, bit for bit).
fn backend(name: &Option<String>) -> Result<Backend> {
    let name = name.clone().or_else(|| std::env::var(dynid::compute::BACKEND_ENV).ok());
    Ok(match name.as_deref() {
        None | Some("auto") | Some("") => Backend::cpu(),
        Some(n) => Backend::from_name(n)?,
    })
}

pub fn db_command(cmd: DbCommand) -> Result<()> {
    match cmd {
        DbCommand::Build(args) => db_build(&args),
        DbCommand::Tune(args) => {
            let grid = dynid::recognition::tune::TuneGrid {
                eps: args.eps_grid.clone(),
                band_fractions: args.elastic_grid.clone(),
            };
            let backend = backend(&args.backend)?;
            let tuning = db_tune(&args.db, &args.manifest, &grid, &args.lab_file, &backend, &args.recut_grid)?;
            if args.json {
                super::print_json(&tuning.to_json())?;
            } else {
                print_tuning(&tuning);
            }
            Ok(())
        }
        DbCommand::Info { db, json, no_verify } => {
            let options = dynid::recognition::database::OpenOptions { verify_checksum: !no_verify };
            let db = Database::open_with(&db, options)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&db_summary(&db))?);
            } else {
                print_db(&db);
            }
            Ok(())
        }
    }
}

fn db_build(args: &BuildArgs) -> Result<()> {
    // The model first: a wrong --model fails before the recordings are read.
    let model = match &args.model {
        Some(spec) => {
            let options = dynid::model::UrdfOptions { floating_base: args.floating_base, ..Default::default() };
            let model = dynid::model::Model::load(spec, &options)?;
            Some((spec.clone(), dynid::model::fingerprint(&model)))
        }
        None => None,
    };
    let entries = read_manifest(&args.manifest, true)?;
    let recut_channels = if args.recut_channel == "all" {
        ChannelSelection::All
    } else {
        // Resolved against the channels once the first recording is read.
        let first = read_entry(&entries[0], args.channels.as_deref(), &args.lab_file)?;
        let c = first.channels.iter().position(|c| *c == args.recut_channel).with_context(|| {
            format!("--recut-channel {}: not a channel ({})", args.recut_channel, first.channels.join(", "))
        })?;
        ChannelSelection::One(c)
    };
    let options = BuildOptions {
        channels: args.channels.clone(),
        lab_file: args.lab_file.clone(),
        sample_rate_hz: args.rate,
        preprocess: PreprocessOptions {
            recut: match args.recut.as_str() {
                "xcorr" => true,
                "none" => false,
                other => bail!("--recut {other}: expected xcorr or none"),
            },
            recut_channels,
            normalize: !args.no_normalize,
        },
    };
    let started = std::time::Instant::now();
    let bar = progress_bar(entries.len(), "reading recordings");
    let mut builder = build_database(&entries, &args.out, &options, &|done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    if let Some((spec, fingerprint)) = model {
        builder.model(spec, fingerprint);
    }
    builder.write(&args.out)?;
    let tuning = if args.tune {
        let tuning = db_tune(&args.out, &args.manifest, &Default::default(), &args.lab_file, &Backend::cpu(), &[])?;
        if !args.json {
            print_tuning(&tuning);
        }
        Some(tuning)
    } else {
        None
    };
    let db = Database::open(&args.out)?;
    if args.json {
        super::print_json(&json!({
            "out": args.out.display().to_string(), "n_motions": db.n_motions(), "n_repetitions": db.n_repetitions(),
            "channels": db.channels(), "sample_rate_hz": db.sample_rate_hz(), "bytes": db.file_bytes().len(),
            "seconds": started.elapsed().as_secs_f64(), "tuning": tuning.map(|t| t.to_json()),
        }))?;
    } else {
        super::status(format_args!(
            "wrote {}: {} motions, {} repetitions, {} channels, {:.1} MB, in {:.1} s",
            args.out.display(),
            db.n_motions(),
            db.n_repetitions(),
            db.channels().len(),
            db.file_bytes().len() as f64 / 1e6,
            started.elapsed().as_secs_f64()
        ));
    }
    Ok(())
}

/// Tunes the database at `path` on the recordings of `manifest` (leave-one-out) and stores the tuning in it.
fn db_tune(
    path: &Path,
    manifest: &Path,
    grid: &dynid::recognition::tune::TuneGrid,
    lab_file: &str,
    backend: &Backend,
    recuts: &[String],
) -> Result<dynid::recognition::tune::Tuning> {
    let entries = read_manifest(manifest, true)?;
    let spin = super::spinner(&format!(
        "tuning: {} leave-one-out queries × {} ε × {} bands{}",
        entries.len(),
        grid.eps.len(),
        grid.band_fractions.len(),
        if recuts.len() > 1 { format!(" × {} re-cuts", recuts.len()) } else { String::new() }
    ));
    let started = std::time::Instant::now();
    let tuning = dynid::recognition::tune::tune_database(path, &entries, lab_file, backend, grid, recuts);
    spin.finish_and_clear();
    let tuning = tuning.with_context(|| {
        format!("--manifest {}: tuning needs the database's own build manifest", manifest.display())
    })?;
    log::info!("tuned {} in {:.1} s", path.display(), started.elapsed().as_secs_f64());
    Ok(tuning)
}

fn print_tuning(t: &dynid::recognition::tune::Tuning) {
    println!("tuning (leave-one-out over the database's own repetitions):");
    println!("  {:<15} {:>8} {:<16} {:>14}", "series", "ε", "matching", "accuracy");
    let row = |name: &str, c: &dynid::recognition::tune::TunedChoice| {
        println!(
            "  {:<15} {:>8} {:<16} {:>6}/{:<4} {:>5.1} %",
            name,
            c.eps,
            matching_label(c.matching),
            c.correct,
            c.total,
            c.percent()
        );
    };
    for (s, c) in &t.series {
        row(s, c);
    }
    row("(pooled)", &t.pooled);
    for (r, c) in &t.recut_trials {
        row(&format!("(re-cut {r})"), c);
    }
    if let Some(r) = &t.recut {
        println!("  re-cut chosen: {r} (the database holds its tensors)");
    }
}

fn db_summary(db: &Database) -> Value {
    let subjects = |m: &dynid::recognition::database::MotionView| {
        let mut s: Vec<String> = m.repetitions.iter().map(|r| r.subject.clone()).collect();
        s.sort_unstable();
        s.dedup();
        s
    };
    json!({
        "path": db.path().display().to_string(),
        "bytes": db.file_bytes().len(),
        "channels": db.channels(),
        "sample_rate_hz": db.sample_rate_hz(),
        "n_motions": db.n_motions(),
        "n_repetitions": db.n_repetitions(),
        "model": db.model().map(|m| json!({"name": m.name, "fingerprint": m.fingerprint})),
        "tuning": db.metadata()["tuning"].clone(),
        "preprocessing": db.preprocessing(),
        "motions": db.motions().map(|m| json!({
            "series": m.series, "motion": m.motion, "length": m.length, "n_repetitions": m.n_repetitions,
            "mean_duration_s": m.mean_duration_s, "reference_repetition": m.reference_repetition,
            "has_reference_recording": m.reference.is_some(),
            "subjects": subjects(&m),
        })).collect::<Vec<_>>(),
    })
}

fn print_db(db: &Database) {
    println!("{} ({:.1} MB, checksum verified)", db.path().display(), db.file_bytes().len() as f64 / 1e6);
    println!("channels: {} at {} Hz", db.channels().join(", "), db.sample_rate_hz());
    match db.model() {
        Some(m) => println!("model: {} (fingerprint {})", m.name, m.fingerprint),
        None => println!("model: none recorded"),
    }
    println!("preprocessing: {}", db.preprocessing());
    match dynid::recognition::tune::Tuning::from_database(db) {
        Ok(Some(t)) => print_tuning(&t),
        Ok(None) => println!("tuning: none (`dynid db tune` chooses ε and the band for `--eps auto`)"),
        Err(e) => println!("tuning: unreadable ({e})"),
    }
    println!("{} motions, {} repetitions:", db.n_motions(), db.n_repetitions());
    println!("  {:<12} {:<10} {:>6} {:>8} {:>10}", "series", "motion", "reps", "length", "duration");
    for m in db.motions() {
        println!(
            "  {:<12} {:<10} {:>6} {:>8} {:>9.2}s",
            m.series,
            m.motion,
            m.n_repetitions,
            m.length,
            m.mean_duration_s.unwrap_or(f64::NAN)
        );
    }
}

/// The recognition options of `args` against `db` (ε resolved for `series` when `auto`), and the tuned choice
/// used, if any.
fn options_from(
    args: &ScoringArgs,
    db: &Database,
    series: Option<&str>,
) -> Result<(RecognizeOptions, Option<dynid::recognition::tune::TunedChoice>)> {
    let (eps, matching, tuned) = super::resolve_eps(db, args.eps, args.elastic, series)?;
    Ok((RecognizeOptions { eps, weights: args.weights.clone(), matching }, tuned))
}

fn read_query(db: &Database, path: &Path, lab_file: &str) -> Result<(Query, f64)> {
    let file = if path.is_dir() { path.join(lab_file) } else { path.to_path_buf() };
    let rec = read_recording_file(&file, Some(db.channels()))?;
    let t0 = rec.time[0];
    Ok((
        Query { source: path.display().to_string(), sample_rate_hz: rec.sample_rate()?, data: rec.data, exclude: None },
        t0,
    ))
}

fn recognition_json(r: &Recognition, db: &Database, top: usize) -> Value {
    json!({
        "query": r.query,
        "recognised": r.best().map(|b| json!({"series": b.series, "motion": b.name, "criterion_percent": b.criterion})),
        "closest_repetition": r.best().map(|b| {
            let rep = &db.motion(b.motion).repetitions[b.best_repetition];
            json!({"index": b.best_repetition, "subject": rep.subject, "repetition": rep.repetition, "source": rep.source})
        }),
        "ranking": r.ranking.iter().take(top).map(|s| json!({
            "series": s.series, "motion": s.name, "criterion_percent": s.criterion,
            "best_repetition": s.best_repetition, "query_window_s": [s.query_window_s.0, s.query_window_s.1],
            "per_repetition_percent": s.per_repetition.iter().map(|v| if v.is_nan() { Value::Null } else { json!(v) }).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    })
}

fn print_recognition(r: &Recognition, db: &Database, top: usize) {
    match r.best() {
        None => println!("{}: no candidate motion", r.query),
        Some(b) => {
            let rep = &db.motion(b.motion).repetitions[b.best_repetition];
            println!(
                "{}: recognised {} / {} ({:.1} %), closest repetition: subject {} repetition {} ({})",
                r.query, b.series, b.name, b.criterion, rep.subject, rep.repetition, rep.source
            );
            for s in r.ranking.iter().take(top) {
                println!("    {:<12} {:<10} {:>6.2} %", s.series, s.name, s.criterion);
            }
        }
    }
}

pub fn recognize_command(args: &RecognizeArgs) -> Result<()> {
    let db = Database::open(&args.db)?;
    let backend = backend(&args.scoring.backend)?;
    let (options, tuned) = options_from(&args.scoring, &db, args.series.as_deref())?;
    if let Some(q) = &args.query {
        let (query, t0) = read_query(&db, q, &args.lab_file)?;
        let prepared = prepare_queries(&db, std::slice::from_ref(&query), args.series.as_deref())?;
        let r = score(&db, &backend, &prepared, &options)?.remove(0);
        let mut out = recognition_json(&r, &db, args.top);
        out["eps"] = json!(options.eps);
        out["matching"] = json!(matching_label(options.matching));
        out["tuned"] = super::tuned_json(&tuned);
        let mut wrenches = None;
        if args.identify {
            let (summary, figure) = identify_after(&db, &r, args, t0)?;
            out["identification"] = summary;
            wrenches = Some(figure);
        }
        if let Some(dir) = &args.report {
            let best = r.best().context("no motion was recognised, so there is nothing to report")?;
            let closest = dynid::report::ClosestRepetition::from_prepared(&db, &prepared, 0, best)?;
            let identification = match (args.identify, &args.out) {
                (true, Some(path)) => {
                    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
                    let v: Value =
                        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
                    Some(dynid::report::identification_from_json(&v, &path.display().to_string())?)
                }
                _ => None,
            };
            let input = dynid::report::RecognitionReport {
                closest: Some(&closest),
                identification: identification.as_ref(),
                wrench: wrenches.as_ref().map(|w| w.comparison()),
                ..dynid::report::RecognitionReport::new(&r)
            };
            let files = dynid::report::write_recognition_report(dir, &input)
                .with_context(|| format!("writing the report {}", dir.display()))?;
            out["report"] = json!({ "dir": dir.display().to_string(), "plots": files.plots });
            if !args.json && !super::quiet() {
                eprintln!("report written to {}", dir.join("index.html").display());
            }
        }
        if args.json {
            println!("{}", serde_json::to_string_pretty(&out)?);
        } else {
            super::print_tuned(options.eps, options.matching, &tuned);
            print_recognition(&r, &db, args.top);
            if args.identify {
                let id = &out["identification"];
                println!(
                    "identified {} base parameters ({} % with relative standard deviation < 10 %), written to {}",
                    id["n_base"],
                    id["identified_percent"],
                    args.out.as_ref().map(|p| p.display().to_string()).unwrap_or_default()
                );
            }
        }
        return Ok(());
    }
    if args.identify {
        bail!("--identify works with one --query (a manifest of queries would need one wrench each)");
    }
    let manifest = args.queries.as_ref().expect("clap: query or queries");
    let entries = read_manifest(manifest, false)?;
    let mut queries = Vec::with_capacity(entries.len());
    for e in &entries {
        let rec = read_entry(e, Some(db.channels()), &args.lab_file)?;
        queries.push(Query {
            source: e.path_text.clone(),
            sample_rate_hz: rec.sample_rate()?,
            data: rec.data,
            exclude: None,
        });
    }
    let spin = super::spinner(&format!("recognising {} queries", queries.len()));
    let results = prepare_queries(&db, &queries, args.series.as_deref())
        .and_then(|prepared| score(&db, &backend, &prepared, &options));
    spin.finish_and_clear();
    let results = results?;
    let labelled = entries.iter().all(|e| e.series.is_some() && e.motion.is_some());
    let correct = entries
        .iter()
        .zip(&results)
        .filter(|(e, r)| {
            r.best().is_some_and(|b| Some(&b.series) == e.series.as_ref() && Some(&b.name) == e.motion.as_ref())
        })
        .count();
    if args.json {
        let mut out = json!({
            "eps": options.eps, "matching": matching_label(options.matching), "tuned": super::tuned_json(&tuned),
            "results": results.iter().map(|r| recognition_json(r, &db, args.top)).collect::<Vec<_>>(),
        });
        if labelled {
            out["accuracy"] = json!({ "correct": correct, "total": entries.len() });
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        super::print_tuned(options.eps, options.matching, &tuned);
        for r in &results {
            print_recognition(r, &db, args.top.min(1));
        }
        if labelled {
            println!("accuracy: {correct}/{} ({:.2} %)", entries.len(), 100.0 * correct as f64 / entries.len() as f64);
        }
    }
    Ok(())
}

/// The identification after recognition: its summary, and the measured and reconstructed wrench (Figure 22).
fn identify_after(
    db: &Database,
    r: &Recognition,
    args: &RecognizeArgs,
    query_start_s: f64,
) -> Result<(Value, super::identify::ReportWrench)> {
    use dynid::io::csv;
    let best = r.best().context("no motion was recognised")?;
    let spec = args.model.as_ref().expect("clap requires --model");
    let model = dynid::model::Model::load(
        spec,
        &dynid::model::UrdfOptions { floating_base: args.floating_base, ..Default::default() },
    )?;
    if let Some(info) = db.model()
        && info.fingerprint != dynid::model::fingerprint(&model)
    {
        bail!(
            "--model {spec} is not the model the database was built for ({}, fingerprint {} vs {})",
            info.name,
            info.fingerprint,
            dynid::model::fingerprint(&model)
        );
    }
    let wrench_path = args.wrench.as_ref().expect("clap requires --wrench");
    let wrench = csv::read_wrench(wrench_path, &csv::WrenchReadOptions::default())?;
    let aligned = dynid::recognition::identify::align_for_identification(
        db,
        best,
        &model,
        &csv::TrajectoryReadOptions::default(),
        &wrench,
        query_start_s,
    )?;
    let name = format!(
        "{} on the regressor of {}",
        wrench_path.display(),
        db.motion(best.motion).repetitions[best.best_repetition].source
    );
    // The session estimator on this one trial (least squares on the base parameters: no tables here), as
    // `pipeline` without the subject's anthropometry: the same parallel filter, the same reconstruction.
    let trial = dynid::dynamics::session::SessionTrial {
        name: &name,
        trajectory: &aligned.trajectory,
        wrench: &aligned.wrench,
        weight: 1.0,
    };
    let options = dynid::method::session_options(&model, None, None)?;
    let result = dynid::dynamics::session::identify_session(&model, &[trial], &options)?;
    let wrench_figure = super::identify::report_wrench(&model, &result, &options, &[trial], 0)?;
    let mut json = result.identification.to_json(&model, &result.layout);
    json["session"] = super::identify::session_json(&result, &options);
    json["recognition"] = recognition_json(r, db, 1);
    json["repetition_window_s"] = json!([aligned.repetition_window_s.0, aligned.repetition_window_s.1]);
    json["query_window_s"] = json!([aligned.query_window_s.0, aligned.query_window_s.1]);
    let out = args.out.as_ref().expect("clap requires --out");
    dynid::io::write_atomic(out, serde_json::to_string_pretty(&json)?.as_bytes())?;
    let summary = json!({
        "out": out.display().to_string(),
        "n_base": result.identification.base_values.len(),
        "identified_percent": result.identification.identified_percent,
        "samples": result.identification.samples,
    });
    Ok((summary, wrench_figure))
}

pub fn eval_command(cmd: EvalCommand) -> Result<()> {
    let args = match cmd {
        EvalCommand::Recognition(args) => args,
        EvalCommand::Identify(args) => return eval_identify(&args),
        EvalCommand::Truth(args) => return super::eval_truth::eval_truth(&args),
    };
    let db = Database::open(&args.db)?;
    let backend = backend(&args.backend)?;
    let entries = read_manifest(&args.queries, true)?;
    let started = std::time::Instant::now();
    let queries = labelled_queries(&db, &entries, &args.lab_file, args.leave_one_out)?;
    let mut matchings = vec![Matching::Plain];
    for &f in &args.elastic {
        if !(0.0..=1.0).contains(&f) {
            bail!("--elastic {f}: a band fraction in [0, 1]");
        }
        if f > 0.0 {
            matchings.push(Matching::Elastic { band_fraction: f });
        }
    }
    let auto = args.eps.contains(&super::EpsArg::Auto);
    let (eps_values, tuned): (Vec<f32>, Option<dynid::recognition::tune::TunedChoice>) = if auto {
        if args.eps.len() > 1 || !args.elastic.is_empty() {
            bail!("--eps auto evaluates the database's tuned choice alone: give no other ε and no --elastic");
        }
        let (eps, matching, tuned) = super::resolve_eps(&db, super::EpsArg::Auto, None, None)?;
        matchings = vec![matching];
        (vec![eps], tuned)
    } else {
        (
            args.eps
                .iter()
                .map(|e| match e {
                    super::EpsArg::Value(v) => *v,
                    super::EpsArg::Auto => unreachable!("handled above"),
                })
                .collect(),
            None,
        )
    };
    if !args.json {
        super::print_tuned(eps_values[0], matchings[0], &tuned);
    }
    let spin = super::spinner(&format!("recognising {} queries", queries.len()));
    let evaluated = evaluate(&db, &backend, &queries, &eps_values, &matchings, args.weights.as_deref());
    spin.finish_and_clear();
    let (cells, answers) = evaluated?;
    let elapsed = started.elapsed().as_secs_f64();
    let mut csv_text = String::from("series,matching,eps,correct,total,percent\n");
    for c in &cells {
        csv_text.push_str(&format!(
            "{},{},{},{},{},{:.2}\n",
            c.series,
            matching_label(c.matching),
            c.eps,
            c.correct,
            c.total,
            c.percent()
        ));
    }
    let results = json!({
        "database": args.db.display().to_string(),
        "queries": args.queries.display().to_string(),
        "leave_one_out": args.leave_one_out,
        "tuned": super::tuned_json(&tuned),
        "seconds": elapsed,
        "accuracy": cells.iter().map(|c| json!({
            "series": c.series, "matching": matching_label(c.matching), "eps": c.eps,
            "correct": c.correct, "total": c.total, "percent": c.percent(),
        })).collect::<Vec<_>>(),
        "answers": answers.iter().map(|a| json!({
            "query": queries[a.index].query.source, "series": queries[a.index].series, "motion": queries[a.index].motion,
            "matching": matching_label(a.matching), "eps": a.eps, "correct": a.correct,
            "recognised": a.recognition.best().map(|b| json!({"motion": b.name, "criterion_percent": b.criterion, "best_repetition": b.best_repetition})),
        })).collect::<Vec<_>>(),
    });
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        dynid::io::write_atomic(&dir.join("accuracy.csv"), csv_text.as_bytes())?;
        dynid::io::write_atomic(&dir.join("results.json"), serde_json::to_string_pretty(&results)?.as_bytes())?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&results["accuracy"])?);
        return Ok(());
    }
    // One table: rows = (matching, ε), columns = series.
    let mut series: Vec<&str> = Vec::new();
    for c in &cells {
        if !series.contains(&c.series.as_str()) {
            series.push(&c.series);
        }
    }
    print!("{:<16} {:>7}", "matching", "ε");
    for s in &series {
        print!(" {:>18}", s);
    }
    println!();
    for &m in &matchings {
        for &e in &eps_values {
            print!("{:<16} {:>7}", matching_label(m), e);
            for s in &series {
                if let Some(c) = cells.iter().find(|c| c.series == *s && c.matching == m && c.eps == e) {
                    print!(" {:>8.2} % {:>3}/{:<3}", c.percent(), c.correct, c.total);
                }
            }
            println!();
        }
    }
    println!(
        "{} queries{} in {elapsed:.1} s{}",
        queries.len(),
        if args.leave_one_out { " (leave-one-out)" } else { "" },
        args.out.as_ref().map(|d| format!("; accuracy.csv and results.json in {}", d.display())).unwrap_or_default()
    );
    Ok(())
}

fn eval_identify(args: &EvalIdentifyArgs) -> Result<()> {
    if args.session {
        let subject = dynid::method::Subject {
            mass: args.subject_mass.context("--session needs --subject-mass")?,
            height: args.subject_height.context("--session needs --subject-height")?,
            sex: args.subject_sex.clone(),
        };
        return super::ladder::ladder(&super::ladder::LadderArgs {
            db: &args.db,
            queries: &args.queries,
            model: &args.model,
            truth: &args.truth,
            subject,
            unseen: args.unseen.as_deref(),
            imu_sensors: args.imu_sensors.as_deref(),
            recognize: options_from(&args.scoring, &Database::open(&args.db)?, None)?.0,
            joint_offset_sd: super::joint_offset_sd(args.joint_offset_sd)?,
            imu_grade: args.imu_grade.as_deref().map(dynid::sim::grade::ImuGrade::parse).transpose()?,
            mocap_soft_tissue: args.mocap_soft_tissue,
            data_weight: args.weight.resolve(dynid::method::BORROWED_KINEMATICS_MAX_WEIGHT)?,
            out: args.out.as_deref(),
            json: args.json,
        });
    }
    if args.joint_offset_sd.is_some()
        || args.imu_grade.is_some()
        || args.weight.data_weight.is_some()
        || args.weight.max_data_weight.is_some()
    {
        bail!(
            "--joint-offset-sd, --imu-grade, --data-weight and --max-data-weight apply to the session ladder: add --session"
        );
    }
    use dynid::dynamics::ParameterLayout;
    use dynid::dynamics::identify::{IdentifyOptions, Method};
    use dynid::dynamics::trial::{Trial, TrialOptions, identify_trial};
    use dynid::io::csv;
    use dynid::recognition::identify::{IdentificationScore, align_for_identification, score_identification};
    let db = Database::open(&args.db)?;
    let backend = backend(&args.scoring.backend)?;
    let (options, _) = options_from(&args.scoring, &db, None)?;
    let load = |spec: &str| dynid::model::Model::load(spec, &dynid::model::UrdfOptions::default());
    let model = load(&args.model)?;
    let truth_model = load(&args.truth)?;
    let (layout, truth_layout) = (ParameterLayout::new(&model)?, ParameterLayout::new(&truth_model)?);
    if layout.body_names != truth_layout.body_names {
        bail!("--truth {}: its bodies differ from those of --model {}", args.truth, args.model);
    }
    let truth = truth_layout.model_parameters(&truth_model);
    let true_mass: f64 = (0..truth_layout.len() / 10).map(|b| truth[10 * b]).sum();
    let method = Method::parse(&args.method)?;
    let trial_options = TrialOptions {
        identify: IdentifyOptions {
            method,
            prior: matches!(method, Method::Prior | Method::Consistent).then(|| layout.model_parameters(&model)),
            ..Default::default()
        },
        ..Default::default()
    };
    let negligible = trial_options.identify.negligible;
    let sensors = match &args.imu_sensors {
        Some(p) => Some(dynid::imu::body::read_sensor_placements(p)?),
        None => None,
    };
    let ik_options = dynid::imu::ik::IkOptions {
        velocity_limit: None,
        position_limit: None,
        correction_gain: 1.0,
        ..Default::default()
    };
    let entries = read_manifest(&args.queries, true)?;
    let queries = labelled_queries(&db, &entries, &args.lab_file, false)?;
    let started = std::time::Instant::now();
    let bar = progress_bar(queries.len(), "identifying");
    let mut rows = Vec::new();
    let mut poses: Vec<(f64, f64)> = Vec::new();
    let mut csv_text = String::from(
        "query,series,motion,recognised,correct,crossed_identified_percent,crossed_within_10_percent,crossed_median_relative_error,crossed_mass_error_percent,own_identified_percent,own_within_10_percent,own_median_relative_error,own_mass_error_percent,crossed_pose_error_deg,imu_identified_percent,imu_within_10_percent,imu_median_relative_error,imu_mass_error_percent,imu_pose_error_deg,imu_joints,imu_rest_window\n",
    );
    for (e, q) in entries.iter().zip(&queries) {
        let prepared = prepare_queries(&db, std::slice::from_ref(&q.query), Some(&q.series))?;
        let r = score(&db, &backend, &prepared, &options)?.remove(0);
        let best = r.best().context("no candidate motion")?;
        let correct = best.name == q.motion;
        let wrench_path = if e.path.is_dir() { e.path.join(&args.lab_file) } else { e.path.clone() };
        let wrench = csv::read_wrench(
            &wrench_path,
            &csv::WrenchReadOptions { ignore_extra_columns: true, ..Default::default() },
        )?;
        let aligned = align_for_identification(
            &db,
            best,
            &model,
            &csv::TrajectoryReadOptions::default(),
            &wrench,
            wrench.time[0],
        )?;
        let name = format!("{} (crossed)", q.query.source);
        let crossed = identify_trial(
            &model,
            &Trial { name: &name, trajectory: &aligned.trajectory, wrench: &aligned.wrench },
            &[],
            &trial_options,
        )?;
        let crossed = score_identification(&crossed, &truth, true_mass, negligible)?;
        let dir =
            if e.path.is_dir() { e.path.clone() } else { e.path.parent().map(Path::to_path_buf).unwrap_or_default() };
        let true_motion = {
            let p = dir.join("truth.csv");
            if p.is_file() {
                Some(csv::read_trajectory(&p, &truth_model, &csv::TrajectoryReadOptions::default())?.trajectory)
            } else {
                None
            }
        };
        let pose_error = |t: &dynid::model::Trajectory| -> Result<f64> {
            match &true_motion {
                Some(truth) => Ok(dynid::recognition::identify::pose_error_deg(
                    &truth_model,
                    t,
                    truth,
                    aligned.repetition_window_s,
                    aligned.query_window_s,
                )?),
                None => Ok(f64::NAN),
            }
        };
        let crossed_pose = pose_error(&aligned.trajectory.trajectory)?;
        let mut corrected = None;
        if let Some(sensors) = &sensors {
            let mut recordings = Vec::with_capacity(sensors.len());
            for s in sensors {
                let p = dir.join(format!("imu_{}.csv", s.name));
                recordings.push(dynid::imu::csv::read_imu_csv(&p).with_context(|| {
                    format!("query {}: the IMU recording of sensor {} (from --imu-sensors)", q.query.source, s.name)
                })?);
            }
            let c = dynid::recognition::identify::imu_corrected_trial(
                &model,
                &aligned,
                sensors,
                &recordings,
                &ik_options,
                args.imu_mirror,
                // `model` is the database's: its feet at the repetition's start are the reference.
                &dynid::recognition::identify::StanceFeet {
                    frames: args.stance_feet.iter().filter(|f| !f.trim().is_empty()).cloned().collect(),
                    reference: None,
                },
            )
            .with_context(|| format!("query {}: IMU-corrected regressor", q.query.source))?;
            let name = format!("{} (crossed + IMU)", q.query.source);
            let result = identify_trial(
                &model,
                &Trial { name: &name, trajectory: &c.trajectory, wrench: &aligned.wrench },
                &[],
                &trial_options,
            )?;
            let pose = pose_error(&c.trajectory.trajectory)?;
            corrected = Some((
                score_identification(&result, &truth, true_mass, negligible)?,
                pose,
                c.splice.replaced.len() + c.splice.mirrored.len(),
                c.rest_window_s.is_some(),
            ));
        }
        let own = match &e.trajectory {
            Some(t) => {
                let traj = csv::read_trajectory(t, &truth_model, &csv::TrajectoryReadOptions::default())?;
                let name = format!("{} (own mocap)", q.query.source);
                // The same prior (the database model's parameters) as the crossed identification: a fair race.
                let result = identify_trial(
                    &truth_model,
                    &Trial { name: &name, trajectory: &traj, wrench: &wrench },
                    &[],
                    &trial_options,
                )?;
                Some(score_identification(&result, &truth, true_mass, negligible)?)
            }
            None => None,
        };
        let f = |s: &Option<IdentificationScore>, g: fn(&IdentificationScore) -> f64| s.as_ref().map_or(f64::NAN, g);
        csv_text.push_str(&format!(
            "{},{},{},{},{},{:.2},{:.2},{:.4},{:.3},{:.2},{:.2},{:.4},{:.3}\n",
            q.query.source,
            q.series,
            q.motion,
            best.name,
            correct,
            crossed.identified_percent,
            crossed.within_10_percent,
            crossed.median_relative_error,
            crossed.mass_error_percent,
            f(&own, |s| s.identified_percent),
            f(&own, |s| s.within_10_percent),
            f(&own, |s| s.median_relative_error),
            f(&own, |s| s.mass_error_percent),
        ));
        let imu_score = corrected.as_ref().map(|c| c.0.clone());
        csv_text.truncate(csv_text.len() - 1);
        csv_text.push_str(&format!(
            ",{:.3},{:.2},{:.2},{:.4},{:.3},{:.3},{},{}\n",
            crossed_pose,
            f(&imu_score, |s| s.identified_percent),
            f(&imu_score, |s| s.within_10_percent),
            f(&imu_score, |s| s.median_relative_error),
            f(&imu_score, |s| s.mass_error_percent),
            corrected.as_ref().map_or(f64::NAN, |c| c.1),
            corrected.as_ref().map_or(0, |c| c.2),
            corrected.as_ref().is_some_and(|c| c.3),
        ));
        poses.push((crossed_pose, corrected.as_ref().map_or(f64::NAN, |c| c.1)));
        rows.push((correct, crossed, own, imu_score));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let mean = |xs: Vec<f64>| {
        let xs: Vec<f64> = xs.into_iter().filter(|x| x.is_finite()).collect();
        xs.iter().sum::<f64>() / xs.len().max(1) as f64
    };
    type Row = (bool, IdentificationScore, Option<IdentificationScore>, Option<IdentificationScore>);
    let summary = |pick: &dyn Fn(&Row) -> Option<IdentificationScore>| {
        let s: Vec<IdentificationScore> = rows.iter().filter_map(pick).collect();
        json!({
            "n": s.len(),
            "identified_percent": mean(s.iter().map(|x| x.identified_percent).collect()),
            "within_10_percent": mean(s.iter().map(|x| x.within_10_percent).collect()),
            "median_relative_error": mean(s.iter().map(|x| x.median_relative_error).collect()),
            "abs_mass_error_percent": mean(s.iter().map(|x| x.mass_error_percent.abs()).collect()),
        })
    };
    let report = json!({
        "database": args.db.display().to_string(),
        "queries": args.queries.display().to_string(),
        "method": method.name(),
        "eps": options.eps,
        "matching": dynid::recognition::evaluate::matching_label(options.matching),
        "recognised": rows.iter().filter(|r| r.0).count(),
        "total": rows.len(),
        "crossed_all": summary(&|r| Some(r.1.clone())),
        "crossed_correctly_recognised": summary(&|r| r.0.then(|| r.1.clone())),
        "own_mocap": summary(&|r| r.2.clone()),
        "crossed_imu": summary(&|r| r.3.clone()),
        "crossed_imu_correctly_recognised": summary(&|r| if r.0 { r.3.clone() } else { None }),
        "pose_error_deg": {
            "crossed": mean(poses.iter().map(|p| p.0).collect()),
            "crossed_imu": mean(poses.iter().map(|p| p.1).collect()),
        },
        "imu_sensors": args.imu_sensors.as_ref().map(|p| p.display().to_string()),
        "imu_mirror": args.imu_mirror,
        "seconds": started.elapsed().as_secs_f64(),
    });
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        dynid::io::write_atomic(&dir.join("identification.csv"), csv_text.as_bytes())?;
        dynid::io::write_atomic(&dir.join("identification.json"), serde_json::to_string_pretty(&report)?.as_bytes())?;
    }
    if args.json {
        return super::print_json(&report);
    }
    println!("{} queries, {} recognised correctly ({} s)", rows.len(), report["recognised"], report["seconds"]);
    println!(
        "{:<32} {:>4} {:>12} {:>14} {:>14} {:>12}",
        "regressor", "n", "identified", "within 10 %", "median error", "|mass err|"
    );
    for (label, key) in [
        ("crossed (recognition)", "crossed_all"),
        ("crossed, correctly recognised", "crossed_correctly_recognised"),
        ("own motion capture", "own_mocap"),
        ("crossed + IMU", "crossed_imu"),
        ("crossed + IMU, correctly recog.", "crossed_imu_correctly_recognised"),
    ] {
        if report[key]["n"].as_u64() == Some(0) {
            continue;
        }
        let s = &report[key];
        println!(
            "{:<32} {:>4} {:>10.1} % {:>12.1} % {:>14.3} {:>10.2} %",
            label,
            s["n"],
            s["identified_percent"].as_f64().unwrap_or(f64::NAN),
            s["within_10_percent"].as_f64().unwrap_or(f64::NAN),
            s["median_relative_error"].as_f64().unwrap_or(f64::NAN),
            s["abs_mass_error_percent"].as_f64().unwrap_or(f64::NAN)
        );
    }
    let pe = &report["pose_error_deg"];
    if let Some(c) = pe["crossed"].as_f64().filter(|x| x.is_finite()) {
        print!("pose error vs the true motion (RMS of segment orientations relative to the pelvis): crossed {c:.2}°");
        if let Some(i) = pe["crossed_imu"].as_f64().filter(|x| x.is_finite()) {
            print!(", crossed + IMU {i:.2}°");
        }
        println!();
    }
    Ok(())
}
