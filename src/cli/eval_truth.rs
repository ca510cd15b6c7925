//! `dynid eval truth`: identified parameters against a known truth (the synthetic lab's subject URDF), beside
//! the subject-scaled tables in the same metrics.

use anyhow::{Context, Result, bail};
use clap::Args;
use dynid::dynamics::ParameterLayout;
use dynid::model::{Model, UrdfOptions};
use dynid::sim::score::{coverage, segment_errors, segment_quantities, unseen_wrench_nrms, whole_body_com_error_mm};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct EvalTruthArgs {
    /// The model the parameters were identified on (e.g. builtin:human:mass=58,height=1.63,sex=female); its own
    /// inertials are the tables baseline unless --tables is given.
    #[arg(long)]
    model: String,
    /// Identification JSON files with standard parameters (method bayes), as LABEL=PATH or PATH; repeatable.
    #[arg(long, required = true)]
    params: Vec<String>,
    /// The truth: a URDF with the same bodies (e.g. lab_s2/S2.urdf of `dynid sim lab`).
    #[arg(long)]
    truth: String,
    /// The baseline tables (default: MODEL's own inertials).
    #[arg(long)]
    tables: Option<String>,
    /// Unseen motions whose wrench is predicted: a CSV with a `trajectory` column (paths relative to it; the
    /// true kinematics, e.g. each motion's truth.csv), as `identify --trials` takes.
    #[arg(long)]
    unseen: Option<PathBuf>,
    /// The unseen motions as the lab measured them (a trials CSV `trajectory, wrench`: e.g. each motion's
    /// mocap.csv and wrench.csv): each row's wrench predicted on dynid's prediction path (the session's processing,
    /// the tables' body as the cutoff rule's prior), with the measurement's floor, beside the truth-based RMS of
    /// --unseen (what the measured figure estimates).
    #[arg(long)]
    unseen_measured: Option<PathBuf>,
    /// Write the table as JSON.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the JSON on standard output instead of the table.
    #[arg(long)]
    json: bool,
}

fn load_like(spec: &str, model: &Model) -> Result<Vec<f64>> {
    let mut m = Model::load(spec, &UrdfOptions::default())?;
    if model.has_floating_base() && !m.has_floating_base() {
        m = Model::load(spec, &UrdfOptions { floating_base: true, ..UrdfOptions::default() })?;
    }
    let layout = ParameterLayout::new(model)?;
    let l = ParameterLayout::new(&m)?;
    if l.body_names != layout.body_names {
        bail!("{spec}: its bodies {:?} differ from the model's {:?}", l.body_names, layout.body_names);
    }
    Ok(l.model_parameters(&m))
}

/// Standard parameters and the segment σ of an identification JSON.
/// Each body's ten segment quantities' σ (mass, CoM x y z, inertia about the CoM XX YY ZZ YZ XZ XY).
type SegmentSds = Vec<[f64; 10]>;

fn read_params(path: &Path, layout: &ParameterLayout) -> Result<(Vec<f64>, Option<SegmentSds>)> {
    let text = std::fs::read_to_string(path).map_err(|e| dynid::Error::io(path, e))?;
    let j: Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not an identification JSON", path.display()))?;
    let Some(sp) = j["standard_parameters"].as_array() else {
        bail!("{}: no standard_parameters (identify with --method bayes to score segments)", path.display());
    };
    let mut phi = vec![0.0; layout.len()];
    for (b, name) in layout.body_names.iter().enumerate() {
        let entry = sp
            .iter()
            .find(|e| e["body"].as_str() == Some(name))
            .ok_or_else(|| anyhow::anyhow!("{}: standard_parameters has no body {name:?}", path.display()))?;
        let vals = entry["values"]
            .as_array()
            .filter(|v| v.len() == 10)
            .ok_or_else(|| anyhow::anyhow!("{}: standard_parameters of {name}: expected 10 values", path.display()))?;
        for k in 0..10 {
            phi[10 * b + k] = vals[k].as_f64().ok_or_else(|| {
                anyhow::anyhow!("{}: standard_parameters of {name}: value {k} is not a number", path.display())
            })?;
        }
    }
    let sds = j["session"]["segments"].as_array().map(|segs| {
        layout
            .body_names
            .iter()
            .map(|name| {
                let s = segs.iter().find(|s| s["body"].as_str() == Some(name));
                let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
                match s {
                    Some(s) => {
                        let mut out = [f64::NAN; 10];
                        out[0] = f(&s["mass_sd"]);
                        for k in 0..3 {
                            out[1 + k] = f(&s["com_sd"][k]);
                        }
                        for k in 0..6 {
                            out[4 + k] = f(&s["inertia_com_sd"][k]);
                        }
                        out
                    }
                    None => [f64::NAN; 10],
                }
            })
            .collect()
    });
    Ok((phi, sds))
}

pub fn eval_truth(args: &EvalTruthArgs) -> Result<()> {
    let model = Model::load(&args.model, &UrdfOptions::default())?;
    let layout = ParameterLayout::new(&model)?;
    let truth = load_like(&args.truth, &model)?;
    let tables = match &args.tables {
        Some(t) => load_like(t, &model)?,
        None => layout.model_parameters(&model),
    };
    let unseen = match &args.unseen {
        Some(u) => super::ladder::read_unseen(u, &model)?,
        None => Vec::new(),
    };
    let gravity = dynid::dynamics::GRAVITY;
    let measured = match &args.unseen_measured {
        None => None,
        Some(list) => {
            let paths = dynid::method::session::read_trials_manifest(list)?;
            let trials: Vec<(String, dynid::io::csv::TrajectoryFile, dynid::io::csv::WrenchSeries)> = paths
                .iter()
                .map(|p| {
                    let f = dynid::io::csv::read_trajectory(&p.trajectory, &model, &Default::default())?;
                    let w = dynid::io::csv::read_wrench(&p.wrench, &Default::default())?;
                    Ok((p.trajectory.display().to_string(), f, w))
                })
                .collect::<dynid::Result<_>>()?;
            let settings = dynid::method::session::SessionSettings::default();
            let options = settings.options(&model, &args.model, Some(&tables))?;
            let session: Vec<dynid::dynamics::session::SessionTrial> = trials
                .iter()
                .map(|(n, f, w)| dynid::dynamics::session::SessionTrial {
                    name: n,
                    trajectory: f,
                    wrench: w,
                    weight: 1.0,
                })
                .collect();
            let spin = super::spinner("the measurement's floor on the measured unseen motions");
            let floor = dynid::method::unseen::measurement_floor(&model, &session, &options);
            spin.finish_and_clear();
            let floor = floor.map_err(|e| log::warn!("the measurement's floor was not estimated: {e}")).ok();
            Some((trials, options, floor))
        }
    };
    let mut rows: Vec<(String, Vec<f64>, Option<SegmentSds>)> = vec![("tables".into(), tables, None)];
    for p in &args.params {
        let (label, path) = match p.split_once('=') {
            Some((l, p)) => (l.to_string(), PathBuf::from(p)),
            None => (p.clone(), PathBuf::from(p)),
        };
        let (phi, sds) = read_params(&path, &layout)?;
        if rows.len() == 1
            && let Some(s) = &sds
        {
            // The tables' σ: the prior's spreads recorded in the first identification.
            let text = std::fs::read_to_string(&path).map_err(|e| dynid::Error::io(&path, e))?;
            let j: Value = serde_json::from_str(&text)?;
            let prior_sd: Option<SegmentSds> = j["session"]["segments"].as_array().map(|segs| {
                segs.iter()
                    .map(|s| {
                        let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
                        let mut out = [f64::NAN; 10];
                        out[0] = f(&s["prior"]["mass_sd"]);
                        for k in 0..3 {
                            out[1 + k] = f(&s["prior"]["com_sd"][k]);
                        }
                        for k in 0..6 {
                            out[4 + k] = f(&s["prior"]["inertia_com_sd"][k]);
                        }
                        out
                    })
                    .collect()
            });
            if prior_sd.as_ref().map(|p| p.len()) == Some(s.len()) {
                rows[0].2 = prior_sd;
            }
        }
        rows.push((label, phi, sds));
    }
    let mut table = Vec::new();
    for (label, phi, sds) in &rows {
        let e = segment_errors(&layout, phi, &truth)?;
        let cov = match sds {
            Some(s) => {
                let est: Vec<[f64; 10]> =
                    (0..layout.bodies.len()).map(|b| segment_quantities(phi, b)).collect::<dynid::Result<_>>()?;
                Some(coverage(&est, s, &truth)?)
            }
            None => None,
        };
        let nrms =
            if unseen.is_empty() { None } else { Some(unseen_wrench_nrms(&model, phi, &truth, &unseen, &gravity)?) };
        let com = if unseen.is_empty() {
            None
        } else {
            Some(whole_body_com_error_mm(&model, &layout, phi, &truth, &unseen)?)
        };
        let rms = if unseen.is_empty() {
            None
        } else {
            Some(dynid::sim::score::unseen_wrench_rms(&model, phi, &truth, &unseen, &gravity)?)
        };
        let on_measured = match &measured {
            None => None,
            Some((trials, options, floor)) => {
                let predictions: Vec<_> = trials
                    .iter()
                    .map(|(n, f, w)| dynid::dynamics::prediction::predict_unseen(&model, phi, None, n, f, w, options))
                    .collect::<dynid::Result<_>>()?;
                let pooled = dynid::dynamics::prediction::PooledFigures::pool(&predictions)?;
                Some(json!({
                    "rms": pooled.identified.raw.iter().map(|c| c.rms).collect::<Vec<_>>(),
                    "rms_offset_free": pooled.identified.offset_free.iter().map(|c| c.rms).collect::<Vec<_>>(),
                    "beyond_floor": floor.as_ref().map(|f| dynid::method::unseen::beyond_floor(&pooled.identified, f)),
                }))
            }
        };
        table.push(json!({
            "label": label,
            "unseen_wrench_rms": rms,
            "unseen_measured": on_measured,
            "segment_mass_mean_percent_body": e.mass_mean_percent_body,
            "segment_mass_max_percent_body": e.mass_max_percent_body,
            "segment_mass_mean_kg": e.mass_mean_kg,
            "segment_com_mean_mm": e.com_mean_mm,
            "segment_com_max_mm": e.com_max_mm,
            "segment_inertia_mean_percent": e.inertia_mean_percent,
            "total_mass_error_percent": e.total_mass_error_percent,
            "whole_body_com_mean_mm": com,
            "unseen_wrench_nrms": nrms,
            "within_2_sigma": cov,
        }));
    }
    let mut doc = json!({"format": "dynid-eval-truth", "version": 1, "model": args.model, "truth": args.truth,
        "unseen_motions": unseen.len(), "rows": table});
    if let Some((trials, _, floor)) = &measured {
        doc["unseen_measured"] = json!({
            "trials": trials.len(),
            "floor_rms": floor.as_ref().map(|f| f.raw.iter().map(|c| c.rms).collect::<Vec<_>>()),
            "note": "rms: the prediction path's figure on the measured data (identify --validate's); beyond_floor: sqrt(rms^2 - floor^2), the estimate of the parameters' own error, which unseen_wrench_rms gives from the truth",
        });
    }
    if let Some(out) = &args.out {
        dynid::io::write_atomic(out, serde_json::to_string_pretty(&doc)?.as_bytes())?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!(
        "{:<14} {:>16} {:>14} {:>10} {:>8} {:>9} {:>7}  unseen wrench nRMS fx fy fz mx my mz",
        "parameters", "seg. mass %BM", "seg. CoM mm", "inertia %", "mass %", "body CoM", "±2σ"
    );
    for r in &table {
        let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
        let nrms = r["unseen_wrench_nrms"]
            .as_array()
            .map(|a| a.iter().map(|x| format!("{:.3}", x.as_f64().unwrap_or(f64::NAN))).collect::<Vec<_>>().join(" "))
            .unwrap_or_else(|| "-".into());
        let cov = r["within_2_sigma"].as_f64().map(|c| format!("{:.0} %", 100.0 * c)).unwrap_or_else(|| "-".into());
        let com = r["whole_body_com_mean_mm"].as_f64().map(|c| format!("{c:.1} mm")).unwrap_or_else(|| "-".into());
        println!(
            "{:<14} {:>7.3} (max {:>5.2}) {:>5.1} (max {:>4.1}) {:>10.1} {:>8.3} {:>9} {:>7}  {nrms}",
            r["label"].as_str().unwrap_or(""),
            f("segment_mass_mean_percent_body"),
            f("segment_mass_max_percent_body"),
            f("segment_com_mean_mm"),
            f("segment_com_max_mm"),
            f("segment_inertia_mean_percent"),
            f("total_mass_error_percent"),
            com,
            cov
        );
    }
    if let Some(m) = doc.get("unseen_measured") {
        let v = super::numbers;
        println!(
            "unseen wrench on the measured data ({} motions; RMS fx fy fz mx my mz, N and N·m; floor {}):",
            m["trials"],
            v(&m["floor_rms"])
        );
        println!("{:<14} {:<44} {:<44} truth-based RMS", "parameters", "measured RMS", "beyond the floor");
        for r in &table {
            println!(
                "{:<14} {:<44} {:<44} {}",
                r["label"].as_str().unwrap_or(""),
                v(&r["unseen_measured"]["rms"]),
                v(&r["unseen_measured"]["beyond_floor"]),
                v(&r["unseen_wrench_rms"])
            );
        }
    }
    Ok(())
}
