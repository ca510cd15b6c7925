//! `dynid reconstruct`: the wrench an identification predicts for a trajectory, processed as the identification
//! processes a trial ([`dynid::dynamics::prediction`]); with the measured `--wrench`, the identified body's
//! per-channel error beside the prior's on the same processing.

use crate::{ModelOpt, ReadArgs, command_gravity, load_model_opt, read_trial};
use anyhow::{Result, bail};
use clap::Args;
use dynid::dynamics::ParameterLayout;
use dynid::dynamics::session::Cutoff;
use dynid::io::csv::{self, WrenchSeries};
use dynid::method::session::{parse_cutoff, prior_for};
use dynid::method::unseen::{figures_line, predict_recording, prediction_json};
use serde_json::json;
use std::path::PathBuf;

#[derive(Args)]
pub struct ReconstructArgs {
    #[command(flatten)]
    model: ModelOpt,
    /// An identification JSON written by `dynid identify` (or Python's `Identification.to_json`).
    #[arg(long)]
    params: PathBuf,
    /// Trajectory CSV (time, base_*, joints, optional d_* and dd_* columns).
    #[arg(long)]
    trajectory: PathBuf,
    /// The wrench measured with the trajectory (wrench CSV, same time stamps): the prediction is compared with it
    /// per channel, beside the prior's body on the same processing.
    #[arg(long)]
    wrench: Option<PathBuf>,
    /// The baseline body shown beside the identified one (a URDF with the same joints and bodies, or a builtin
    /// spec). Default: the model's own tables when MODEL is a builtin; none for a URDF.
    #[arg(long)]
    prior: Option<String>,
    /// Cutoff of the positions before differentiation, Hz, or `auto` (the default): the rule `identify` applies to
    /// each trial (with --wrench and a prior: the grid cutoff at which the prior's body best explains the
    /// wrench; else Winter's residual analysis of the positions). Derivatives read from the file are used as read.
    #[arg(long)]
    kinematics_cutoff: Option<String>,
    /// Cutoff of the parallel filter applied to the predicted (and measured) wrench, Hz, or `auto` (with --wrench,
    /// the default: identify's rule, the wrench's movement content at most the kinematics cutoff). Without
    /// --wrench, default none.
    #[arg(long)]
    cutoff: Option<String>,
    /// Predict from the data as given: no kinematics filter and no parallel filter (derivatives missing from the
    /// file are those computed on reading, 10 Hz low-pass). Not what identification compared.
    #[arg(long, conflicts_with_all = ["cutoff", "kinematics_cutoff"])]
    no_filter: bool,
    #[command(flatten)]
    read: ReadArgs,
    /// Output wrench CSV of the identified body's prediction on the compared samples (written atomically).
    #[arg(long)]
    out: PathBuf,
    /// Machine-readable output (what was written, the processing and, with --wrench, the figures).
    #[arg(long)]
    json: bool,
}

/// The standard parameters an identification JSON predicts with: its base parameters on their representative
/// columns (zeros elsewhere), which predict the same wrench as any standard parameters they regroup.
fn identified_parameters(
    json: &serde_json::Value,
    layout: &ParameterLayout,
    params: &std::path::Path,
) -> Result<Vec<f64>> {
    let bp = json["base_parameters"]
        .as_array()
        .ok_or_else(|| anyhow::anyhow!("{}: field base_parameters missing", params.display()))?;
    let names = layout.names();
    let mut phi = vec![0.0; layout.len()];
    for (i, p) in bp.iter().enumerate() {
        let col = p["column"]
            .as_str()
            .ok_or_else(|| anyhow::anyhow!("{}: base_parameters[{i}].column missing", params.display()))?;
        let value = p["value"]
            .as_f64()
            .ok_or_else(|| anyhow::anyhow!("{}: base_parameters[{i}].value is not a number", params.display()))?;
        let k = names.iter().position(|n| n == col).ok_or_else(|| {
            anyhow::anyhow!("{}: base_parameters[{i}].column {col:?} is not a parameter of the model", params.display())
        })?;
        phi[k] = value;
    }
    Ok(phi)
}

pub fn reconstruct_command(args: &ReconstructArgs) -> Result<()> {
    let model = load_model_opt(&args.model)?;
    let layout = ParameterLayout::new(&model)?;
    let gravity = command_gravity(&args.read, &args.model.model)?;
    let params = &args.params;
    let text = std::fs::read_to_string(params).map_err(|e| dynid::Error::io(params, e))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: not an identification JSON: {e}", params.display()))?;
    if json["format"] != "dynid-identification" {
        bail!("{}: not a dynid identification file (field \"format\")", params.display());
    }
    let fp = dynid::model::fingerprint(&model);
    if json["model"]["fingerprint"].as_str() != Some(fp.as_str()) {
        bail!(
            "{}: identified on model {:?} (fingerprint {}), not on {} (fingerprint {fp})",
            params.display(),
            json["model"]["name"],
            json["model"]["fingerprint"],
            args.model.model
        );
    }
    let phi = identified_parameters(&json, &layout, params)?;
    let (prior, prior_source) = prior_for(&model, &args.model.model, args.prior.as_deref())?;
    let (file, measured) = match &args.wrench {
        Some(w) => {
            let (t, w) = read_trial(&model, &args.trajectory, w, &args.read, 10.0)?;
            (t, Some(w))
        }
        None => {
            let opts = csv::TrajectoryReadOptions {
                ignore_extra_columns: args.read.ignore_extra_columns,
                length_unit: csv::LengthUnit::parse(&args.read.length_unit)?,
                ..Default::default()
            };
            (dynid::io::csv::read_trajectory(&args.trajectory, &model, &opts)?, None)
        }
    };
    let (kinematics_cutoff, wrench_cutoff) = if args.no_filter {
        (Cutoff::Off, Some(Cutoff::Off))
    } else {
        (
            parse_cutoff(args.kinematics_cutoff.as_deref(), "--kinematics-cutoff")?,
            args.cutoff.as_deref().map(|c| parse_cutoff(Some(c), "--cutoff")).transpose()?,
        )
    };
    let name = args.trajectory.display().to_string();
    let prediction = predict_recording(
        &model,
        &phi,
        prior.as_deref(),
        &name,
        &file,
        measured.as_ref(),
        kinematics_cutoff,
        wrench_cutoff,
        gravity,
    )
    .map_err(|e| match e {
        dynid::Error::InvalidInput { ref what, .. } if what.contains("wrench cutoff auto") => {
            anyhow::anyhow!(
                "--cutoff auto: the rule reads the measured wrench's content; give --wrench, or a cutoff in Hz"
            )
        }
        e => e.into(),
    })?;
    let out = WrenchSeries { time: prediction.time.clone(), values: prediction.identified.clone() };
    csv::write_wrench(&args.out, &out)?;
    let processing = prediction.processing.describe();
    if args.json {
        let mut doc = json!({
            "out": args.out.display().to_string(),
            "samples": out.len(),
            "processing": dynid::method::unseen::processing_json(&prediction.processing),
        });
        if measured.is_some() {
            doc["comparison"] = prediction_json(&prediction);
            doc["baseline"] = json!(prior.as_ref().map(|_| prior_source.clone()));
        }
        crate::cli::print_json(&doc)?;
        return Ok(());
    }
    crate::cli::status(format_args!("processing: {processing}"));
    if measured.is_some() {
        println!(
            "against the measured wrench, RMS {}",
            figures_line(&prediction.identified_figures, prediction.baseline_figures.as_ref(), "prior")
        );
        if prediction.baseline_figures.is_none() {
            crate::cli::status(format_args!("(no baseline: {prior_source})"));
        }
    }
    crate::cli::status(format_args!("wrote {} ({} samples)", args.out.display(), out.len()));
    Ok(())
}
