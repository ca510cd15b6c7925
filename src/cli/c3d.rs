//! `dynid c3d info` and `dynid c3d plates`.

use anyhow::Result;
use clap::Subcommand;
use dynid::io::c3d::{C3d, WrenchOptions};
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum C3dCommand {
    /// Describe a C3D file: rates, frames, points, analog channels, force plates (type, corners, origin), events.
    #[command(after_help = "Examples:\n  dynid c3d info walk.c3d\n  dynid c3d info walk.c3d --json")]
    Info {
        file: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Export each force plate's wrench and centre of pressure per analog sample as CSV.
    #[command(
        after_help = "Columns: time (s, frame 1 at t = 0), then per plate k: plate{k}_fx, _fy, _fz (N), _mx, _my, _mz \
(N·m), _copx, _copy, _copz (m). Force and moment are what the plate measures (the subject-on-plate wrench), in the \
lab frame, the moment about the plate's origin (the centre of its surface), as ezc3d and BTK report them; the \
ground-on-subject wrench that identification uses is its opposite. The centre of pressure is empty (NaN) when the \
plate-normal force is below --cop-min-force.\n\nExamples:\n  dynid c3d plates walk.c3d --out plates.csv\n  \
dynid c3d plates walk.c3d --out plates.csv --cop-min-force 20 --zero-baseline"
    )]
    Plates {
        file: PathBuf,
        /// Output CSV (written atomically).
        #[arg(long)]
        out: PathBuf,
        /// Subtract each channel's mean over FORCE_PLATFORM:ZERO's frame range (off by default: a range in which
        /// someone stands on the plate would corrupt every sample).
        #[arg(long)]
        zero_baseline: bool,
        /// Minimum plate-normal force for a centre of pressure, N.
        #[arg(long, default_value_t = 10.0)]
        cop_min_force: f64,
        /// Machine-readable output (what was written).
        #[arg(long)]
        json: bool,
    },
}

pub fn c3d_command(cmd: C3dCommand) -> Result<()> {
    match cmd {
        C3dCommand::Info { file, json } => {
            let c = C3d::read(&file)?;
            let info = c.info_json();
            if json {
                println!("{}", serde_json::to_string_pretty(&info)?);
            } else {
                print_info(&file, &info);
            }
            for w in c.warnings() {
                log::info!("{}: {w}", file.display());
            }
        }
        C3dCommand::Plates { file, out, zero_baseline, cop_min_force, json } => {
            let c = C3d::read(&file)?;
            let text = c.plates_csv_with(&WrenchOptions { zero_baseline, cop_min_force_n: cop_min_force })?;
            dynid::io::write_atomic(&out, text.as_bytes())?;
            let rows = text.lines().count().saturating_sub(1);
            let plates = c.force_plates().map_or(0, |p| p.len());
            if json {
                super::print_json(&serde_json::json!({
                    "file": file.display().to_string(), "out": out.display().to_string(),
                    "samples": rows, "plates": plates, "rate_hz": c.analog().rate_hz,
                }))?;
            } else {
                super::status(format_args!("wrote {} ({rows} samples, {plates} plates)", out.display()));
            }
            for w in c.warnings() {
                log::info!("{}: {w}", file.display());
            }
        }
    }
    Ok(())
}

/// The human-readable summary of `dynid c3d info` (the same facts as `--json`, fewer digits; lengths in metres).
fn print_info(file: &std::path::Path, info: &serde_json::Value) {
    let num = |v: &serde_json::Value| match v.as_f64() {
        Some(x) if x.fract() == 0.0 && x.abs() < 1e15 => format!("{x:.0}"),
        Some(x) => format!("{x}"),
        None => "?".to_string(),
    };
    let text = |v: &serde_json::Value| v.as_str().unwrap_or("?").to_string();
    let vec3 = |v: &serde_json::Value| {
        let xs: Vec<String> =
            v.as_array().into_iter().flatten().map(|x| x.as_f64().map_or("?".into(), |x| format!("{x:.4}"))).collect();
        format!("({})", xs.join(", "))
    };
    // Labels, at most `max` of them, then how many more.
    let list = |labels: Vec<String>, max: usize| {
        let more = labels.len().saturating_sub(max);
        let mut s = labels.into_iter().take(max).collect::<Vec<_>>().join(", ");
        if more > 0 {
            s.push_str(&format!(", … {more} more"));
        }
        s
    };
    println!("{}", file.display());
    println!(
        "  processor {}, {} encoding, lengths in {} (reported in metres)",
        text(&info["processor"]),
        text(&info["encoding"]),
        text(&info["length_unit"]["label"])
    );
    let p = &info["point"];
    let frames = p["frames"].as_f64().unwrap_or(0.0);
    let rate = p["rate_hz"].as_f64().unwrap_or(0.0);
    let duration = if rate > 0.0 { format!(", {:.3} s", frames / rate) } else { String::new() };
    println!(
        "  frames: {} at {} Hz{duration}, numbers {}..{}, first at {} s",
        num(&p["frames"]),
        num(&p["rate_hz"]),
        num(&p["first_frame"]),
        num(&p["last_frame"]),
        num(&p["start_time_s"])
    );
    let labels: Vec<String> =
        p["labels"].as_array().into_iter().flatten().map(|l| l.as_str().unwrap_or("?").to_string()).collect();
    if labels.is_empty() {
        println!("  points: {}", num(&p["count"]));
    } else {
        println!("  points: {}: {}", num(&p["count"]), list(labels, 12));
    }
    let a = &info["analog"];
    let channels: Vec<String> = a["channels"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|c| {
            let unit = c["unit"].as_str().unwrap_or("");
            if unit.is_empty() { text(&c["label"]) } else { format!("{} ({unit})", text(&c["label"])) }
        })
        .collect();
    println!(
        "  analog: {} channels at {} Hz ({} per frame, {} samples, {})",
        channels.len(),
        num(&a["rate_hz"]),
        num(&a["samples_per_frame"]),
        num(&a["samples"]),
        text(&a["format"])
    );
    if !channels.is_empty() {
        println!("    {}", list(channels, 12));
    }
    let plates = info["plates"].as_array().cloned().unwrap_or_default();
    println!("  force plates: {}", plates.len());
    for plate in &plates {
        let chans: Vec<String> = plate["channels"].as_array().into_iter().flatten().map(num).collect();
        println!(
            "    plate {}: type {}, analog channels {}, centre {} m",
            num(&plate["index"]),
            num(&plate["type"]),
            chans.join(", "),
            vec3(&plate["centre_m"])
        );
        let corners: Vec<String> = plate["corners_m"].as_array().into_iter().flatten().map(vec3).collect();
        println!("      corners (lab frame, m): {}", corners.join(" "));
        println!(
            "      origin (plate frame, m): {}{}",
            vec3(&plate["origin_m"]),
            if plate["origin_sign_corrected"].as_bool() == Some(true) {
                format!(" (stored {}, sign corrected)", vec3(&plate["origin_stored_m"]))
            } else {
                String::new()
            }
        );
        if plate["cal_matrix"].is_array() {
            println!("      calibration matrix: present");
        }
    }
    if let Some(e) = info.get("plates_error").filter(|e| !e.is_null()) {
        println!("    plates cannot be read: {}", e.as_str().unwrap_or("?"));
    }
    let events = info["events"].as_array().cloned().unwrap_or_default();
    println!("  events: {}", events.len());
    for e in events.iter().take(20) {
        println!(
            "    {:>8.3} s  {} {}",
            e["time_s"].as_f64().unwrap_or(f64::NAN),
            e["context"].as_str().unwrap_or(""),
            e["label"].as_str().unwrap_or("")
        );
    }
    if events.len() > 20 {
        println!("    … {} more (--json lists all)", events.len() - 20);
    }
    let warnings = info["warnings"].as_array().map_or(0, Vec::len);
    if warnings > 0 {
        println!("  {warnings} warning(s) about the file (shown with -v or in --json)");
    }
}

#[derive(clap::Args)]
pub struct ConvertArgs {
    /// The input: .c3d, .csv (a wrench), .mot or .sto (OpenSim ground reactions).
    input: std::path::PathBuf,
    /// The output: .csv (a wrench), .mot or .sto (written atomically).
    output: std::path::PathBuf,
    /// The up axis of the OpenSim files read or written: y (OpenSim's ground, turned +90° about X into dynid's
    /// Z-up world) or z (already Z-up).
    #[arg(long, default_value = "y")]
    up: String,
    /// With an OpenSim coordinates file (joint angles, no ground-reaction columns): the model whose trajectory
    /// CSV to write (joints by name, or --coordinate-map; a free-flyer root from the pelvis coordinates); with a
    /// trajectory CSV and a .mot/.sto output: the model whose coordinates to write (degrees, joints by name, the
    /// free-flyer as pelvis_tx … pelvis_rotation).
    #[arg(long)]
    model: Option<String>,
    /// `coordinate, joint[, scale[, offset]]`: which OpenSim coordinate drives which joint of --model.
    #[arg(long, requires = "model")]
    coordinate_map: Option<std::path::PathBuf>,
    /// Machine-readable output (what was written).
    #[arg(long)]
    json: bool,
}

pub fn convert_command(args: &ConvertArgs) -> Result<()> {
    use dynid::io::opensim::{self, UpAxis};
    let up = match args.up.as_str() {
        "y" | "Y" => UpAxis::Y,
        "z" | "Z" => UpAxis::Z,
        other => anyhow::bail!("--up {other}: expected y or z"),
    };
    let ext = |p: &std::path::Path| p.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    // What was written, one way for every direction: `samples` of `what` (with the model, when one was used).
    let report = |samples: usize, what: &str| -> Result<()> {
        if args.json {
            let mut doc = serde_json::json!({
                "input": args.input.display().to_string(), "output": args.output.display().to_string(),
                "samples": samples, "up": args.up,
            });
            if let Some(spec) = &args.model {
                doc["model"] = serde_json::json!(spec);
            }
            super::print_json(&doc)
        } else {
            super::status(format_args!("wrote {} ({samples} samples of {what})", args.output.display()));
            Ok(())
        }
    };
    if let Some(spec) = &args.model {
        let model = dynid::model::Model::load(spec, &Default::default())?;
        if ext(&args.input).as_deref() == Some("csv") && opensim::is_storage_path(&args.output) {
            // A trajectory CSV of the model → OpenSim coordinates.
            if args.coordinate_map.is_some() {
                anyhow::bail!(
                    "--coordinate-map maps a coordinates file's names when reading it; writing uses the joints' names"
                );
            }
            let t = dynid::io::csv::read_trajectory(&args.input, &model, &Default::default())?;
            opensim::write_coordinates(&args.output, &model, &t.trajectory, up)?;
            return report(t.trajectory.len(), &format!("{spec}'s coordinates, degrees"));
        }
        // Coordinates → a trajectory CSV of the model.
        if !opensim::is_storage_path(&args.input) || ext(&args.output).as_deref() != Some("csv") {
            anyhow::bail!(
                "--model converts an OpenSim coordinates file (.mot/.sto) into a trajectory .csv, or a trajectory .csv into coordinates (.mot/.sto)"
            );
        }
        let map = match &args.coordinate_map {
            Some(p) => Some(opensim::read_coordinate_map(p)?),
            None => None,
        };
        let t = opensim::read_coordinates(&args.input, &model, map.as_deref(), up, &Default::default())?;
        dynid::io::csv::write_trajectory(&args.output, &model, &t.trajectory)?;
        return report(t.trajectory.len(), &format!("{spec}'s trajectory"));
    }
    let wrench = match ext(&args.input).as_deref() {
        Some("c3d") => C3d::read(&args.input)?.ground_wrench(&WrenchOptions::default())?,
        Some("mot" | "sto") => opensim::read_grf(&args.input, up)?,
        Some("csv") => dynid::io::csv::read_wrench(&args.input, &Default::default())?,
        _ => anyhow::bail!("{}: unknown input format (expected .c3d, .csv, .mot or .sto)", args.input.display()),
    };
    match ext(&args.output).as_deref() {
        Some("mot" | "sto") => opensim::write_grf(&args.output, &wrench, up)?,
        Some("csv") => dynid::io::csv::write_wrench(&args.output, &wrench)?,
        _ => anyhow::bail!("{}: unknown output format (expected .csv, .mot or .sto)", args.output.display()),
    }
    report(wrench.len(), "the ground-on-body wrench")
}
