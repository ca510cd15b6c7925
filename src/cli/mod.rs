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

use std::sync::atomic::{AtomicBool, Ordering};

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
