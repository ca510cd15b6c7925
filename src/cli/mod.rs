//! The subcommands' implementations, one module per group; `main.rs` parses and dispatches.

pub mod batch;
pub mod c3d;
pub mod demo;
pub mod eval_truth;
pub mod identify;
pub mod imu;
pub mod ladder;
pub mod pipeline;
pub mod recognition;
pub mod reconstruct;

use std::sync::atomic::{AtomicBool, Ordering};

/// A JSON array of numbers as one terminal field, three decimals each, space-separated ("-" when absent).
pub fn numbers(x: &serde_json::Value) -> String {
    x.as_array()
        .map(|a| a.iter().map(|y| format!("{:.3}", y.as_f64().unwrap_or(f64::NAN))).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|| "-".into())
}

/// `-q`: no progress bars and no status lines, only results (and errors on stderr). Set once by `main`.
static QUIET: AtomicBool = AtomicBool::new(false);

pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// Prints a status line on stdout — what was written, how long it took, a summary — unless `-q`. Results (what a
/// command exists to print: `info`, recognitions, tables, `--json`) go through `println!` instead.
pub fn status(line: std::fmt::Arguments) {
    if !quiet() {
        println!("{line}");
    }
}

/// A progress bar on stderr for work longer than about a second: hidden with `-q`, and (indicatif's own rule)
/// whenever stderr is not a terminal, so that logs and pipes receive no escape sequences.
pub fn progress_bar(total: usize, what: &str) -> indicatif::ProgressBar {
    let bar = if quiet() { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::new(total as u64) };
    bar.set_length(total as u64);
    // A constant template: it is valid, so the error branch is unreachable; fall back to the default style anyway.
    if let Ok(style) = indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len}, {elapsed}, eta {eta}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    bar
}

/// A spinner with the elapsed time on stderr, for a long library call that reports no progress (evaluation,
/// identification); hidden like [`progress_bar`]. Call `finish_and_clear` when the work is done.
pub fn spinner(what: &str) -> indicatif::ProgressBar {
    if quiet() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new_spinner();
    if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} {msg}, {elapsed}") {
        bar.set_style(style);
    }
    bar.set_message(what.to_string());
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    bar
}

/// Prints `value` as pretty JSON on stdout (the `--json` output of every command).
pub fn print_json(value: &serde_json::Value) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

/// Loads `spec` (a URDF path or `builtin:…`) and checks it is the model `db` was built for (when the database
/// records one): a regressor recomputed on another model would be silently wrong.
pub fn database_model(
    db: &dynid::recognition::database::Database,
    spec: &str,
    floating_base: bool,
) -> anyhow::Result<dynid::model::Model> {
    let model = dynid::model::Model::load(spec, &dynid::model::UrdfOptions { floating_base, ..Default::default() })?;
    if let Some(info) = db.model()
        && info.fingerprint != dynid::model::fingerprint(&model)
    {
        anyhow::bail!(
            "--model {spec} is not the model the database was built for ({}, fingerprint {} vs {})",
            info.name,
            info.fingerprint,
            dynid::model::fingerprint(&model)
        );
    }
    Ok(model)
}

/// `--eps`: a threshold, or `auto` for the database's tuned choice (`dynid db tune`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EpsArg {
    Value(f32),
    Auto,
}

impl std::str::FromStr for EpsArg {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s.eq_ignore_ascii_case("auto") {
            return Ok(EpsArg::Auto);
        }
        match s.parse::<f32>() {
            Ok(v) if v > 0.0 && v.is_finite() => Ok(EpsArg::Value(v)),
            _ => Err(format!("expected a number > 0 or `auto`, found {s:?}")),
        }
    }
}

impl std::fmt::Display for EpsArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EpsArg::Value(v) => write!(f, "{v}"),
            EpsArg::Auto => f.write_str("auto"),
        }
    }
}

/// `--elastic`: a band (a fraction of the motion's length, 0 = plain), or `auto` for the database's tuned matching.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ElasticArg {
    Band(f64),
    Auto,
}

impl std::str::FromStr for ElasticArg {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s.eq_ignore_ascii_case("auto") {
            return Ok(ElasticArg::Auto);
        }
        match s.parse::<f64>() {
            Ok(v) if (0.0..=1.0).contains(&v) => Ok(ElasticArg::Band(v)),
            _ => Err(format!("expected a fraction of the motion's length in [0, 1] or `auto`, found {s:?}")),
        }
    }
}

/// ε and the matching for a recognition against `db`: the given ε and `elastic` band (plain without), or, for
/// whichever of the two is `auto`, the database's tuned choice for `series` (the pooled one without a series).
/// An explicit band overrides the tuned matching of `--eps auto`; `--elastic auto` with an explicit ε takes the
/// tuned matching only. Returns the tuned choice too, to report it.
pub fn resolve_eps(
    db: &dynid::recognition::database::Database,
    eps: EpsArg,
    elastic: Option<ElasticArg>,
    series: Option<&str>,
) -> anyhow::Result<(f32, dynid::recognition::recognize::Matching, Option<dynid::recognition::tune::TunedChoice>)> {
    use dynid::recognition::recognize::Matching;
    let band = |f: f64| if f == 0.0 { Matching::Plain } else { Matching::Elastic { band_fraction: f } };
    let tuned = || -> anyhow::Result<dynid::recognition::tune::TunedChoice> {
        let Some(t) = dynid::recognition::tune::Tuning::from_database(db)? else {
            anyhow::bail!(
                "--{} auto: the database {} has not been tuned; run `dynid db tune {} --manifest <its build \
                 manifest>` (or build it with --tune)",
                if eps == EpsArg::Auto { "eps" } else { "elastic" },
                db.path().display(),
                db.path().display()
            );
        };
        Ok(t.choice(series)?.clone())
    };
    match (eps, elastic) {
        (EpsArg::Value(v), None) => Ok((v, Matching::Plain, None)),
        (EpsArg::Value(v), Some(ElasticArg::Band(f))) => Ok((v, band(f), None)),
        (EpsArg::Value(v), Some(ElasticArg::Auto)) => {
            let c = tuned()?;
            Ok((v, c.matching, Some(c)))
        }
        (EpsArg::Auto, Some(ElasticArg::Band(f))) => {
            let c = tuned()?;
            Ok((c.eps, band(f), Some(c)))
        }
        (EpsArg::Auto, None | Some(ElasticArg::Auto)) => {
            let c = tuned()?;
            Ok((c.eps, c.matching, Some(c)))
        }
    }
}

/// The JSON of a tuned choice used by an answer (`null` when ε was given).
pub fn tuned_json(c: &Option<dynid::recognition::tune::TunedChoice>) -> serde_json::Value {
    match c {
        None => serde_json::Value::Null,
        Some(c) => serde_json::json!({
            "eps": c.eps,
            "matching": dynid::recognition::evaluate::matching_label(c.matching),
            "leave_one_out_correct": c.correct,
            "leave_one_out_total": c.total,
            "leave_one_out_percent": c.percent(),
        }),
    }
}

/// With `--eps auto`: the tuned ε and matching used and their leave-one-out accuracy (a status line).
pub fn print_tuned(
    eps: f32,
    matching: dynid::recognition::recognize::Matching,
    tuned: &Option<dynid::recognition::tune::TunedChoice>,
) {
    if let Some(c) = tuned {
        status(format_args!(
            "ε = {eps} ({}) from the database's tuning: leave-one-out {}/{} ({:.1} %)",
            dynid::recognition::evaluate::matching_label(matching),
            c.correct,
            c.total,
            c.percent()
        ));
    }
}

/// `--joint-offset-sd DEG` in radians, refusing a σ that is not > 0.
pub fn joint_offset_sd(deg: Option<f64>) -> anyhow::Result<Option<f64>> {
    match deg {
        Some(d) if !(d.is_finite() && d > 0.0) => {
            anyhow::bail!("--joint-offset-sd {d}: must be an angle > 0 degrees (the a-priori σ of each joint's offset)")
        }
        d => Ok(d.map(f64::to_radians)),
    }
}

/// How much a session's data weigh against the subject's tables (`DataWeight`): shared by the commands that
/// identify a session.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct DataWeightArgs {
    /// The most the session's data may weigh against the subject's tables, in (0, 1]: the weight the trials'
    /// dispersion gives is held at or below it. Default 0.1 for kinematics without motion capture (pipeline,
    /// batch, eval identify --session: the weight measured for the synthetic lab's IMU suit), 1 (no bound) for
    /// `identify` (docs/identification.md, finding 13, "The data weight of borrowed kinematics"). Bayes only.
    #[arg(long, value_name = "W")]
    pub max_data_weight: Option<f64>,
    /// Weigh the data exactly W in (0, 1], the dispersion not estimated: to measure what a kinematic source's data
    /// are worth on a subject whose reference is known (a sweep of W; the same docs).
    #[arg(long, value_name = "W", conflicts_with = "max_data_weight")]
    pub data_weight: Option<f64>,
}

impl DataWeightArgs {
    /// The weight asked for, `AtMost(default_max)` when neither flag is given; a W outside (0, 1] is refused.
    pub fn resolve(&self, default_max: f64) -> anyhow::Result<dynid::dynamics::session::DataWeight> {
        Ok(dynid::dynamics::session::DataWeight::choose(
            self.data_weight,
            self.max_data_weight,
            default_max,
            ["--data-weight", "--max-data-weight"],
        )?)
    }
}
