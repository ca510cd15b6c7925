//! `dynid identify`: inertial parameters from trajectories and the wrenches measured with them — one trial
//! (`--trajectory --wrench`) or a session (`--trials trials.csv`).
//!
//! With a prior (a builtin's own tables, or `--prior`), the default method is `bayes`: the session estimator
//! of `dynamics::session` (MAP over physically consistent bodies under the anthropometric prior, plate offsets
//! estimated, noise estimated per channel, σ for every base parameter and segment). Without one, `ols`. One trial
//! is a session of one trial: the same estimator, defaults and answers as a one-row `--trials` file. The
//! single-trial methods of earlier versions are gone from the command: `prior` and `consistent` are what bayes
//! does (MAP under the tables' prior over physically consistent bodies), `wls` its per-channel noise weighting.
//!
//! Unseen trials (`--validate`, `--validate-trials`, `--holdout`) are predicted on the processing the session
//! would give them, beside the prior's body ([`dynid::dynamics::prediction`]).

use crate::{ModelOpt, ReadArgs, command_gravity, load_model_opt, read_trial};
use anyhow::{Result, bail};
use clap::Args;
use dynid::dynamics::ParameterLayout;
use dynid::dynamics::identify::Method;
use dynid::dynamics::residuals::{RootResiduals, TrialResiduals, trial_residuals};
use dynid::dynamics::session::{
    Cutoff, DEFAULT_OFFSET_SD, Estimator, Offsets, SessionOptions, SessionResult, SessionTrial,
    identify_session_with_progress,
};
use dynid::io::csv::{TrajectoryFile, WrenchSeries};
use dynid::model::Model;
use serde_json::json;
use std::path::PathBuf;

use dynid::dynamics::prediction::{BodyFigures, PooledFigures, UnseenPrediction, predict_unseen};
use dynid::method::session::{SessionSettings, TrialPaths, parse_cutoff, prior_for, read_trials_manifest};
pub use dynid::method::session::{identified_model, prediction_parameters, session_json, tempering_warning};
use dynid::method::unseen::{
    HoldoutResult, HoldoutScheme, figures_line, floor_json, floor_line, holdout_json, pooled_json, prediction_json,
};

#[derive(Args)]
pub struct IdentifyArgs {
    #[command(flatten)]
    model: ModelOpt,
    /// Trajectory CSV (time, base_*, joints, optional d_* and dd_* columns).
    /// Or an OpenSim coordinates file (.mot/.sto, e.g. inverse kinematics) for an .osim model.
    #[arg(long, required_unless_present = "trials", conflicts_with = "trials")]
    trajectory: Option<PathBuf>,
    /// Wrench CSV (time, fx, fy, fz, mx, my, mz), same time stamps as the trajectory; or an OpenSim
    /// ground-reaction .mot (plates by their column names, or by --external-loads).
    #[arg(long, requires = "trajectory")]
    wrench: Option<PathBuf>,
    /// A session: a CSV with columns `trajectory, wrench[, weight]` (paths relative to the file), one trial a
    /// row, identified together (each trial filtered on its own, its own plate offsets).
    #[arg(long)]
    trials: Option<PathBuf>,
    /// bayes (default with a prior: MAP under the anthropometric prior over physically consistent bodies, noise
    /// weighted per channel) or ols (the report's pseudo-inverse; default without a prior).
    #[arg(long)]
    method: Option<String>,
    /// Prior model (a URDF with the same joints and bodies, e.g. a subject URDF of `sim lab`, or a builtin scaled
    /// to the subject). Default: the model's own tables when MODEL is a builtin; none for a URDF.
    #[arg(long)]
    prior: Option<String>,
    /// Scale of the prior's published inter-individual spreads (1: mass 10 %, centre of mass 3 % of the
    /// segment's extent, second moments 15 %).
    #[arg(long, default_value_t = 1.0)]
    prior_spread: f64,
    /// The subject's weighed mass, kg (default: the `mass=` of a builtin model spec). Held within --mass-sigma.
    #[arg(long, conflicts_with = "static_trial")]
    subject_mass: Option<f64>,
    /// Weigh the subject from a quiet-standing plate recording (a wrench CSV or a ground-reaction .mot): the
    /// mean vertical force over |g|, with its σ (docs/identification.md, "Weighing from a static trial").
    #[arg(long = "static", value_name = "WRENCH")]
    static_trial: Option<PathBuf>,
    /// Standard deviation of the weighed mass, kg.
    #[arg(long, default_value_t = 0.1)]
    mass_sigma: f64,
    /// Plate errors estimated per trial and channel: none, constant or linear (constant + drift). Default:
    /// constant with bayes (their prior keeps the body weight from leaking into them); none with ols, where a
    /// free Fz offset per trial would leave the total mass to the accelerations alone.
    #[arg(long, value_parser = ["none", "constant", "linear"])]
    offsets: Option<String>,
    /// A-priori size of the plate offsets per trial: "FORCE,MOMENT" in N and N·m (default 3,1).
    #[arg(long)]
    offset_sigma: Option<String>,
    /// Model a constant error of every one-degree-of-freedom joint's angle, the same in all trials (an IMU
    /// mounted askew, a marker placed off its landmark), with this a-priori σ in degrees: the errors are estimated
    /// with the parameters and marginalised out of their σ (bayes; docs/identification.md, "Shared joint offsets").
    #[arg(long, value_name = "DEG")]
    joint_offset_sd: Option<f64>,
    #[command(flatten)]
    weight: super::DataWeightArgs,
    /// Temper the data further when the estimate lies further from the prior than its spread allows (bayes): for
    /// kinematics that are not the subject's own (IMU-reconstructed, borrowed), as the method does; off by default
    /// (docs/identification.md, finding 14).
    #[arg(long)]
    prior_conflict: bool,
    /// Cutoff of the parallel filter (regressor columns and wrench), Hz, or `auto` (Winter's residual analysis of
    /// the wrench, at most the kinematics cutoff). Method `prior`/`ols`/`wls`/`consistent` on one trial: the
    /// single low-pass of kinematics and wrench (default 6).
    #[arg(long)]
    cutoff: Option<String>,
    /// Cutoff of the kinematics before differentiation, Hz, or `auto`: with a prior, the cutoff of
    /// {1.5, 2, 3, 4, 6, 8, 12} Hz (not below the wrench's content) at which the tables' body best explains the
    /// wrench; without, the largest per-channel Winter residual-analysis cutoff. Derivatives read from the file
    /// are used unfiltered.
    #[arg(long)]
    kinematics_cutoff: Option<String>,
    /// Use the data as given: no parallel filtering (derivatives missing from the file are still computed).
    #[arg(long, conflicts_with = "cutoff")]
    no_filter: bool,
    /// A trial (trajectory CSV, wrench CSV) to predict with the identified parameters; repeatable.
    #[arg(long, num_args = 2, value_names = ["TRAJECTORY", "WRENCH"], action = clap::ArgAction::Append)]
    validate: Vec<PathBuf>,
    /// Trials to predict, as a CSV like --trials.
    #[arg(long)]
    validate_trials: Option<PathBuf>,
    /// Out-of-sample figures from the data themselves: K folds of whole trials (a session), or K contiguous time
    /// blocks (one trial), each predicted by a fit that did not see it, beside the prior's body (default K = 5).
    #[arg(long, value_name = "K", num_args = 0..=1, default_missing_value = "5")]
    holdout: Option<usize>,
    #[command(flatten)]
    read: ReadArgs,
    /// Output identification JSON (written atomically).
    #[arg(long)]
    out: PathBuf,
    /// Also write the identified subject as a URDF (the model's joints, the identified inertials).
    #[arg(long)]
    out_urdf: Option<PathBuf>,
    /// Also write the identified segments as a table for OpenSim (one row per OpenSim body: mass, mass centre,
    /// inertia about it, OpenSim's axes; docs/formats.md, "OpenSim segments").
    #[arg(long)]
    out_opensim: Option<PathBuf>,
    /// Also write the identified subject as an OpenSim model: MODEL (an .osim) with only each body's mass,
    /// mass_center and inertia changed, every other byte as it was.
    #[arg(long)]
    out_osim: Option<PathBuf>,
    /// Tie every left/right pair of bodies (NAME_l/NAME_r or l_NAME/r_NAME): the right's parameters are the left's
    /// mirrored about the sagittal plane (bayes).
    #[arg(long)]
    symmetric: bool,
    /// Report the floating base's residual generalized forces per trial (OpenSim's inverse-dynamics residuals
    /// for the root coordinates), for the prior's body and the identified one, beside Hicks et al. (2015)'s
    /// thresholds. On by default for an OpenSim model.
    #[arg(long)]
    residuals: bool,
    /// Print the JSON on standard output as well.
    #[arg(long)]
    json: bool,
}

/// Every trial's root residuals (identification trials, then unseen ones), when the model has a floating base
/// and they are asked for (always for an OpenSim model).
fn root_residuals(
    args: &IdentifyArgs,
    model: &Model,
    phi: &[f64],
    prior: Option<&[f64]>,
    loaded: &[Loaded],
    predictions: &[UnseenPrediction],
    options: &SessionOptions,
) -> Result<Vec<(&'static str, TrialResiduals)>> {
    let osim = dynid::model::osim::is_osim_path(std::path::Path::new(&args.model.model));
    if !(args.residuals || osim) || model.floating_base_dofs().is_none() {
        if args.residuals {
            bail!("--residuals: model {} has no floating base (a root joint of six coordinates)", args.model.model);
        }
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for t in loaded {
        let p = predict_trial(model, phi, prior, t, options)?;
        out.push(("identification", trial_residuals(model, &p)?));
    }
    for p in predictions {
        out.push(("unseen", trial_residuals(model, p)?));
    }
    Ok(out)
}

fn residuals_json(residuals: &[(&str, TrialResiduals)]) -> serde_json::Value {
    let body = |r: &TrialResiduals, b: &RootResiduals| {
        json!({
            "rms": b.rms,
            "max": b.max,
            "pass": r.passes(b),
        })
    };
    json!(residuals
        .iter()
        .map(|(set, r)| json!({
            "trial": r.name,
            "set": set,
            "coordinates": r.coordinates,
            "units": r.rotational.map(|x| if x { "N·m" } else { "N" }),
            "thresholds": {
                "source": "Hicks et al. 2015: peak residual force < 5 % of the peak external force; peak residual moment < 1 % of the centre-of-mass height × that force",
                "peak_external_force_N": r.thresholds.peak_force,
                "com_height_m": r.thresholds.com_height,
                "force_N": r.thresholds.force,
                "moment_Nm": r.thresholds.moment,
            },
            "identified": body(r, &r.identified),
            "baseline": r.baseline.as_ref().map(|b| body(r, b)),
        }))
        .collect::<Vec<_>>())
}

fn print_residuals(residuals: &[(&str, TrialResiduals)]) {
    if residuals.is_empty() {
        return;
    }
    println!(
        "root residuals (OpenSim's inverse-dynamics residuals of the floating base, on the processed kinematics; \
         peak |r|, prior → identified; ✓ within Hicks et al. 2015: force < 5 % of the peak ground force, moment < \
         1 % of COM height × that force):"
    );
    for (set, r) in residuals {
        println!("  {} ({set}; thresholds {:.1} N, {:.1} N·m):", r.name, r.thresholds.force, r.thresholds.moment);
        let id_pass = r.passes(&r.identified);
        let base_pass = r.baseline.as_ref().map(|b| r.passes(b));
        for k in 0..6 {
            let unit = if r.rotational[k] { "N·m" } else { "N" };
            let mark = |p: bool| if p { "✓" } else { "✗" };
            match (&r.baseline, base_pass) {
                (Some(b), Some(bp)) => println!(
                    "    {:<18} {:>9.2} {} → {:>9.2} {} {unit} (RMS {:.2} → {:.2})",
                    r.coordinates[k],
                    b.max[k],
                    mark(bp[k]),
                    r.identified.max[k],
                    mark(id_pass[k]),
                    b.rms[k],
                    r.identified.rms[k]
                ),
                _ => println!(
                    "    {:<18} {:>9.2} {} {unit} (RMS {:.2})",
                    r.coordinates[k],
                    r.identified.max[k],
                    mark(id_pass[k]),
                    r.identified.rms[k]
                ),
            }
        }
    }
}

/// The session settings the arguments give (the library's [`SessionSettings`]).
fn settings(args: &IdentifyArgs, method: Method) -> Result<SessionSettings> {
    let offset_sd = match &args.offset_sigma {
        None => DEFAULT_OFFSET_SD,
        Some(s) => {
            let v: Vec<f64> =
                s.split(',').map(|x| x.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| {
                    anyhow::anyhow!("--offset-sigma {s:?}: expected \"FORCE,MOMENT\" (N, N·m), e.g. 5,2")
                })?;
            if v.len() != 2 || v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                bail!("--offset-sigma {s:?}: expected two numbers > 0, \"FORCE,MOMENT\" (N, N·m)");
            }
            [v[0], v[0], v[0], v[1], v[1], v[1]]
        }
    };
    if let Some(m) = args.subject_mass
        && !(m.is_finite() && m > 0.0)
    {
        bail!("--subject-mass {m}: must be a mass > 0 kg");
    }
    if !(args.mass_sigma.is_finite() && args.mass_sigma > 0.0) {
        bail!("--mass-sigma {}: must be > 0 kg", args.mass_sigma);
    }
    let gravity = command_gravity(&args.read, &args.model.model)?;
    let (subject_mass, mass_sigma) = match &args.static_trial {
        Some(path) => {
            let loads = crate::external_loads(&args.read)?;
            let w = dynid::io::read_wrench_file(path, &Default::default(), loads.as_ref())?;
            let (m, sd) = dynid::dynamics::residuals::weigh_static(&w, &gravity)
                .map_err(|e| anyhow::anyhow!("--static {}: {e}", path.display()))?;
            log::info!("--static {}: the subject weighs {m:.2} ± {sd:.2} kg", path.display());
            (Some(m), sd)
        }
        None => (args.subject_mass, args.mass_sigma),
    };
    Ok(SessionSettings {
        method: Some(method),
        prior_spread: args.prior_spread,
        subject_mass,
        mass_sigma,
        offsets: args.offsets.as_deref().map(Offsets::parse).transpose()?,
        offset_sd,
        kinematics_cutoff: if args.no_filter {
            Cutoff::Off
        } else {
            parse_cutoff(args.kinematics_cutoff.as_deref(), "--kinematics-cutoff")?
        },
        regressor_cutoff: if args.no_filter { Cutoff::Off } else { parse_cutoff(args.cutoff.as_deref(), "--cutoff")? },
        gravity,
        joint_offset_sd: super::joint_offset_sd(args.joint_offset_sd)?,
        data_weight: args.weight.resolve(1.0)?,
        prior_conflict: args.prior_conflict,
        symmetric: args.symmetric,
    })
}

pub fn identify_command(args: &IdentifyArgs) -> Result<()> {
    let model = load_model_opt(&args.model)?;
    let layout = ParameterLayout::new(&model)?;
    let (prior, prior_source) = prior_for(&model, &args.model.model, args.prior.as_deref())?;
    let method = match &args.method {
        Some(m) => Method::parse(m)?,
        None if prior.is_some() => Method::Bayes,
        None => Method::Ols,
    };
    if let Method::Wls | Method::Prior | Method::Consistent = method {
        bail!(
            "--method {}: the single-trial methods are gone; one trial is identified as a session of one trial. \
             Use --method bayes (MAP under the prior's tables over physically consistent bodies, noise weighted per \
             channel: what prior, consistent and wls did) or --method ols",
            method.name()
        );
    }
    if let Some(k) = args.holdout
        && k < 2
    {
        bail!("--holdout {k}: needs at least 2 folds");
    }
    session_command(args, &model, &layout, prior, prior_source, method)
}

type Loaded = (String, TrajectoryFile, WrenchSeries, f64);

fn load_trials(args: &IdentifyArgs, model: &Model) -> Result<Vec<Loaded>> {
    let paths = match (&args.trials, &args.trajectory, &args.wrench) {
        (Some(t), _, _) => read_trials_manifest(t)?,
        (None, Some(t), w) => vec![TrialPaths {
            trajectory: t.clone(),
            wrench: crate::wrench_path(w.as_deref(), &args.read)?,
            weight: 1.0,
        }],
        _ => bail!("give --trials FILE, or --trajectory and --wrench"),
    };
    let bar = crate::cli::progress_bar(paths.len(), "reading trials");
    let mut out = Vec::new();
    for (k, p) in paths.iter().enumerate() {
        let (t, w) = read_trial(model, &p.trajectory, &p.wrench, &args.read, 10.0)?;
        out.push((p.trajectory.display().to_string(), t, w, p.weight));
        bar.set_position(k as u64 + 1);
    }
    bar.finish_and_clear();
    Ok(out)
}

fn load_validation(args: &IdentifyArgs, model: &Model) -> Result<Vec<Loaded>> {
    if !args.validate.len().is_multiple_of(2) {
        bail!("--validate takes a trajectory CSV and a wrench CSV");
    }
    let mut paths: Vec<TrialPaths> = args
        .validate
        .chunks(2)
        .map(|p| TrialPaths { trajectory: p[0].clone(), wrench: p[1].clone(), weight: 1.0 })
        .collect();
    if let Some(v) = &args.validate_trials {
        paths.extend(read_trials_manifest(v)?);
    }
    paths
        .iter()
        .map(|p| {
            let (t, w) = read_trial(model, &p.trajectory, &p.wrench, &args.read, 10.0)?;
            Ok((p.trajectory.display().to_string(), t, w, 1.0))
        })
        .collect()
}

/// An unseen trial predicted by `phi` and `baseline` on the processing the session gives it.
pub fn predict_trial(
    model: &Model,
    phi: &[f64],
    baseline: Option<&[f64]>,
    trial: &Loaded,
    options: &SessionOptions,
) -> Result<UnseenPrediction> {
    let (name, file, wrench, _) = trial;
    Ok(predict_unseen(model, phi, baseline, name, file, wrench, options)?)
}

fn session_command(
    args: &IdentifyArgs,
    model: &Model,
    layout: &ParameterLayout,
    prior: Option<Vec<f64>>,
    prior_source: String,
    method: Method,
) -> Result<()> {
    let options = settings(args, method)?.options(model, &args.model.model, prior.as_deref())?;
    if args.out_urdf.is_some() && model.joints().iter().any(|j| matches!(j.kind, dynid::model::JointKind::Function(_)))
    {
        bail!("--out-urdf: model {} has OpenSim joints, which URDF cannot describe; use --out-osim", args.model.model);
    }
    if args.out_osim.is_some() && !dynid::model::osim::is_osim_path(std::path::Path::new(&args.model.model)) {
        bail!("--out-osim: MODEL {} is not an OpenSim model (.osim); use --out-urdf", args.model.model);
    }
    if (args.out_urdf.is_some() || args.out_opensim.is_some() || args.out_osim.is_some())
        && options.estimator == Estimator::Ols
    {
        let flag = if args.out_urdf.is_some() {
            "--out-urdf"
        } else if args.out_osim.is_some() {
            "--out-osim"
        } else {
            "--out-opensim"
        };
        bail!(
            "{flag}: OLS identifies base parameters, not each segment; use --method bayes (with a prior) for a subject URDF or segment table"
        );
    }
    let loaded = load_trials(args, model)?;
    let validation = load_validation(args, model)?;
    let trials: Vec<SessionTrial> = loaded
        .iter()
        .map(|(n, t, w, weight)| SessionTrial { name: n, trajectory: t, wrench: w, weight: *weight })
        .collect();
    let bar = crate::cli::progress_bar(trials.len(), "identifying (trials folded)");
    let started = std::time::Instant::now();
    let result = identify_session_with_progress(model, &trials, &options, &mut |d, _| bar.set_position(d as u64));
    bar.finish_and_clear();
    let result = result?;
    let seconds = started.elapsed().as_secs_f64();
    let id = &result.identification;
    let phi = prediction_parameters(&result);
    let bar = crate::cli::progress_bar(validation.len(), "predicting unseen trials");
    let mut predictions = Vec::with_capacity(validation.len());
    for (k, v) in validation.iter().enumerate() {
        predictions.push(predict_trial(model, &phi, prior.as_deref(), v, &options)?);
        bar.set_position(k as u64 + 1);
    }
    bar.finish_and_clear();
    let holdout = match args.holdout {
        None => None,
        Some(k) => {
            let scheme = HoldoutScheme::for_trials(trials.len(), k);
            let bar = crate::cli::progress_bar(k, "holdout fits");
            let h = dynid::method::unseen::holdout(model, &trials, &options, prior.as_deref(), scheme, &mut |d, _| {
                bar.set_position(d as u64)
            });
            bar.finish_and_clear();
            Some(h?)
        }
    };
    let mut json = id.to_json(model, layout);
    json["prior"] = json!(prior_source);
    json["session"] = session_json(&result, &options);
    json["seconds"] = json!(seconds);
    json["gravity"] = json!([options.gravity.x, options.gravity.y, options.gravity.z]);
    json["validation"] = json!(predictions.iter().map(prediction_json).collect::<Vec<_>>());
    json["validation_baseline"] = json!(prior.as_ref().map(|_| prior_source.clone()));
    let floor = if validation.is_empty() {
        None
    } else {
        let unseen: Vec<SessionTrial> = validation
            .iter()
            .map(|(n, t, w, weight)| SessionTrial { name: n, trajectory: t, wrench: w, weight: *weight })
            .collect();
        let spin = crate::cli::spinner("the measurement's floor on the unseen trials (a fit to them)");
        let floor = dynid::method::unseen::measurement_floor(model, &unseen, &options);
        spin.finish_and_clear();
        // The figures stand without it: say why it is missing instead of failing the identification.
        Some(floor.map_err(|e| e.to_string()))
    };
    if !predictions.is_empty() {
        let pooled = PooledFigures::pool(&predictions)?;
        json["validation_pooled"] = pooled_json(&pooled);
        match &floor {
            Some(Ok(f)) => {
                json["validation_pooled"]["floor"] = floor_json(f, &pooled.identified, pooled.baseline.as_ref())
            }
            Some(Err(e)) => {
                log::warn!("the measurement's floor on the unseen trials was not estimated: {e}");
                json["validation_pooled"]["floor"] = json!({ "error": e });
            }
            None => {}
        }
    }
    if let Some(h) = &holdout {
        json["holdout"] = holdout_json(h);
    }
    let residuals = root_residuals(args, model, &phi, prior.as_deref(), &loaded, &predictions, &options)?;
    if !residuals.is_empty() {
        json["root_residuals"] = residuals_json(&residuals);
    }
    if let Some(path) = &args.out_urdf {
        let subject = identified_model(model, layout, &phi)?;
        let text = dynid::model::to_urdf_string(&subject);
        dynid::io::write_atomic(path, text.as_bytes())?;
        json["urdf"] = json!(path.display().to_string());
    }
    if let Some(path) = &args.out_osim {
        let subject = identified_model(model, layout, &phi)?;
        let osim = dynid::model::osim::read_osim(std::path::Path::new(&args.model.model))?;
        let inertias: Vec<_> = subject.bodies().iter().map(|b| b.inertia).collect();
        let text = dynid::model::osim::osim_with_inertias(&osim, &inertias)?;
        dynid::io::write_atomic(path, text.as_bytes())?;
        json["osim"] = json!(path.display().to_string());
    }
    if let Some(path) = &args.out_opensim {
        let text = dynid::method::session::opensim_segments(model, &result)?;
        dynid::io::write_atomic(path, text.as_bytes())?;
        json["opensim_segments"] = json!(path.display().to_string());
    }
    let text = serde_json::to_string_pretty(&json)?;
    dynid::io::write_atomic(&args.out, text.as_bytes())?;
    if args.json {
        println!("{text}");
        return Ok(());
    }
    if !crate::cli::quiet() {
        print_session(
            &result,
            model,
            &predictions,
            floor.as_ref().and_then(|f| f.as_ref().ok()),
            holdout.as_ref(),
            seconds,
        );
        print_residuals(&residuals);
        println!("wrote {}", args.out.display());
        for p in [&args.out_urdf, &args.out_opensim, &args.out_osim].into_iter().flatten() {
            println!("wrote {}", p.display());
        }
    }
    for w in &id.warnings {
        log::warn!("{w}");
    }
    Ok(())
}

fn print_session(
    result: &SessionResult,
    model: &Model,
    predictions: &[UnseenPrediction],
    floor: Option<&BodyFigures>,
    holdout: Option<&HoldoutResult>,
    seconds: f64,
) {
    let id = &result.identification;
    let rows: usize = result.trials.iter().map(|t| t.rows).sum();
    let samples: usize = result.trials.iter().map(|t| t.samples).sum();
    println!(
        "identified {} ({} trials, {samples} samples, {rows} rows per channel after decimation, method {}, {seconds:.2} s)",
        model.name(),
        result.trials.len(),
        id.method.name()
    );
    if let Some(m) = id.total_mass {
        println!(
            "total mass {m:.3} kg; {:.1} % of {} base parameters with relative σ <= 10 %",
            id.identified_percent,
            id.base_values.len()
        );
    }
    println!(
        "noise σ per channel (estimated{}): {}",
        if result.frame.derived {
            ", session frame: z up, x the root body's mean heading, moments about the floor under the feet"
        } else {
            ""
        },
        result
            .noise_sd
            .iter()
            .zip(dynid::dynamics::identify::CHANNELS)
            .map(|(s, c)| format!("{c} {s:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(w) = tempering_warning(result) {
        println!("{w}");
    }
    if !result.segments.is_empty() {
        println!(
            "{:<12} {:>16} {:>10} {:>32} {:>30}",
            "segment", "mass kg (±σ)", "prior", "CoM mm x, y, z (±σ of z)", "Ixx, Iyy, Izz at CoM kg·m²"
        );
        for s in &result.segments {
            println!(
                "{:<12} {:>8.3} ± {:<5.3} {:>10.3} {:>8.1} {:>7.1} {:>7.1} ± {:<5.1} {:>9.4} {:>9.4} {:>9.4}",
                s.body,
                s.mass,
                s.mass_sd,
                s.prior_mass,
                1e3 * s.com.x,
                1e3 * s.com.y,
                1e3 * s.com.z,
                1e3 * s.com_sd.z,
                s.inertia[0],
                s.inertia[1],
                s.inertia[2]
            );
        }
    }
    println!(
        "fit:        {}",
        id.residual.iter().map(|c| format!("{} nRMS {:.4}", c.name, c.normalized_rms)).collect::<Vec<_>>().join(", ")
    );
    for p in predictions {
        println!("validation {} ({} samples; {}):", p.name, p.samples(), p.processing.describe());
        println!("  RMS {}", figures_line(&p.identified_figures, p.baseline_figures.as_ref(), "prior"));
    }
    if !predictions.is_empty() {
        let pooled = PooledFigures::pool(predictions).expect("predictions");
        if predictions.len() > 1 {
            println!(
                "validation, {} trials pooled: RMS {}",
                pooled.trials,
                figures_line(&pooled.identified, pooled.baseline.as_ref(), "prior")
            );
        }
        if let Some(f) = floor {
            println!(
                "  floor (the best body for these data, fitted to them: what plate errors and kinematic noise leave; each \
                 body's RMS beyond it, raw/offset-free, estimates its own error): {}",
                floor_line(f, &pooled.identified, pooled.baseline.as_ref(), "prior")
            );
        }
    }
    if let Some(h) = holdout {
        println!("holdout ({}; {} samples):", h.scheme.describe(), h.pooled.samples);
        println!("  RMS {}", figures_line(&h.pooled.identified, h.pooled.baseline.as_ref(), "prior"));
        match &h.floor {
            Ok(f) => println!("  floor: {}", floor_line(f, &h.pooled.identified, h.pooled.baseline.as_ref(), "prior")),
            Err(e) => println!("  floor: not estimated ({e})"),
        }
    }
}

/// The report's wrench figure for trial `index` of a session: measured, identified and tables' (the prior's)
/// wrench on one processing, and the caption saying what the data are and what was done to them.
pub struct ReportWrench {
    pub measured: WrenchSeries,
    pub identified: WrenchSeries,
    pub baseline: Option<WrenchSeries>,
    pub caption: String,
}

impl ReportWrench {
    pub fn comparison(&self) -> dynid::report::WrenchComparison<'_> {
        dynid::report::WrenchComparison {
            measured: &self.measured,
            reconstructed: &self.identified,
            baseline: self.baseline.as_ref(),
            caption: Some(&self.caption),
        }
    }
}

/// [`ReportWrench`] of trial `index` of `trials` (the session `result` was identified on): with two trials or
/// more, the trial is **unseen** — the session identified again without it, the trial predicted on the processing
/// the rule gives it; with one, the fit's own data on the cutoffs the fit used, each body's prediction plus the
/// plate offset estimated for the trial (comparable with the raw plate reading), and the caption says so.
pub fn report_wrench(
    model: &Model,
    result: &SessionResult,
    options: &SessionOptions,
    trials: &[SessionTrial],
    index: usize,
) -> Result<ReportWrench> {
    let baseline = dynid::method::unseen::baseline_parameters(options);
    let t = &trials[index];
    let series = |p: &UnseenPrediction, v: &[[f64; 6]]| WrenchSeries { time: p.time.clone(), values: v.to_vec() };
    if trials.len() >= 2 {
        let others: Vec<SessionTrial> =
            trials.iter().enumerate().filter(|(k, _)| *k != index).map(|(_, t)| *t).collect();
        let fit = dynid::dynamics::session::identify_session(model, &others, options)?;
        let p = predict_unseen(
            model,
            &prediction_parameters(&fit),
            baseline.as_deref(),
            t.name,
            t.trajectory,
            t.wrench,
            options,
        )?;
        let caption = format!(
            "{} — unseen: predicted by the session identified without it ({} other recordings); {}; RMS per channel \
             identified {} (tables {})",
            t.name,
            others.len(),
            p.processing.describe(),
            rms_list(&p.identified_figures),
            p.baseline_figures.as_ref().map_or("–".to_string(), rms_list),
        );
        return Ok(ReportWrench {
            measured: series(&p, &p.measured),
            identified: series(&p, &p.identified),
            baseline: p.baseline.as_ref().map(|b| series(&p, b)),
            caption,
        });
    }
    let summary = &result.trials[index];
    let mut o = options.clone();
    o.kinematics_cutoff = summary.kinematics_cutoff_hz.map_or(Cutoff::Off, Cutoff::Hz);
    o.regressor_cutoff = summary.regressor_cutoff_hz.map_or(Cutoff::Off, Cutoff::Hz);
    let p =
        predict_unseen(model, &prediction_parameters(result), baseline.as_deref(), t.name, t.trajectory, t.wrench, &o)?;
    let offset = summary.offset;
    let shift =
        |v: &[[f64; 6]]| -> Vec<[f64; 6]> { v.iter().map(|w| std::array::from_fn(|c| w[c] + offset[c])).collect() };
    let caption = format!(
        "{} — seen: the identification's own data (one recording; no unseen trial to show); {}; both bodies' \
         predictions plus the plate offset estimated for the recording",
        t.name,
        p.processing.describe()
    );
    Ok(ReportWrench {
        measured: series(&p, &p.measured),
        identified: series(&p, &shift(&p.identified)),
        baseline: p.baseline.as_ref().map(|b| series(&p, &shift(b))),
        caption,
    })
}

fn rms_list(f: &BodyFigures) -> String {
    f.raw.iter().map(|c| format!("{:.3}", c.rms)).collect::<Vec<_>>().join(", ")
}

/// The report layer's segment rows from a session result (with the truth's segments when known).
pub fn report_segments(result: &SessionResult, truth: Option<&[f64]>) -> Vec<dynid::report::SegmentRow> {
    result
        .segments
        .iter()
        .enumerate()
        .map(|(b, s)| dynid::report::SegmentRow {
            body: s.body.clone(),
            mass: s.mass,
            mass_sd: s.mass_sd,
            com: s.com.into(),
            com_sd: s.com_sd.into(),
            inertia: s.inertia,
            inertia_sd: s.inertia_sd,
            prior_mass: s.prior_mass,
            prior_mass_sd: s.prior_mass_sd,
            prior_com: s.prior_com.into(),
            prior_com_sd: s.prior_com_sd.into(),
            prior_inertia: s.prior_inertia,
            prior_inertia_sd: s.prior_inertia_sd,
            truth: truth.and_then(|t| dynid::sim::score::segment_quantities(t, b).ok()).map(|q| {
                dynid::report::SegmentTruth {
                    mass: q[0],
                    com: [q[1], q[2], q[3]],
                    inertia: [q[4], q[5], q[6], q[7], q[8], q[9]],
                }
            }),
            physically_consistent: s.physically_consistent,
        })
        .collect()
}
