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
plate-normal force is below --cop-min-force.\n\nExample:\n  dynid c3d plates walk.c3d --out plates.csv"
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
        C3dCommand::Plates { file, out, zero_baseline, cop_min_force } => {
            let c = C3d::read(&file)?;
            let text = c.plates_csv_with(&WrenchOptions { zero_baseline, cop_min_force_n: cop_min_force })?;
            dynid::io::write_atomic(&out, text.as_bytes())?;
            let rows = text.lines().count().saturating_sub(1);
            println!("wrote {} ({rows} samples)", out.display());
        }
    }
    Ok(())
}

fn print_info(file: &std::path::Path, info: &serde_json::Value) {
    let f = |v: &serde_json::Value| v.as_f64().map_or("?".to_string(), |x| format!("{x}"));
    let text = |v: &serde_json::Value| v.as_str().unwrap_or("?").to_string();
    let vec3 = |v: &serde_json::Value| {
        let xs: Vec<String> =
            v.as_array().into_iter().flatten().map(|x| format!("{:.4}", x.as_f64().unwrap_or(f64::NAN))).collect();
        format!("({})", xs.join(", "))
    };
    println!("{}", file.display());
    println!(
        "  processor {}, {} encoding, lengths in {}",
        text(&info["processor"]),
        text(&info["encoding"]),
        text(&info["length_unit"]["label"])
    );
    let p = &info["point"];
    println!(
        "  points: {} at {} Hz, frames {}..{} ({} frames)",
        f(&p["count"]),
        f(&p["rate_hz"]),
        f(&p["first_frame"]),
        f(&p["last_frame"]),
        f(&p["frames"])
    );
    let a = &info["analog"];
    let channels = a["channels"].as_array().map_or(0, Vec::len);
    println!(
        "  analog: {channels} channels at {} Hz, {} samples ({} per frame)",
        f(&a["rate_hz"]),
        f(&a["samples"]),
        f(&a["samples_per_frame"])
    );
    let plates = info["plates"].as_array().cloned().unwrap_or_default();
    println!("  force plates: {}", plates.len());
    for plate in &plates {
        println!(
            "    plate {}: type {}, channels {}, centre {} m, origin {} m (plate frame)",
            plate["index"],
            plate["type"],
            plate["channels"],
            vec3(&plate["centre_m"]),
            vec3(&plate["origin_m"])
        );
    }
    if let Some(e) = info.get("plates_error").filter(|e| !e.is_null()) {
        println!("    plates cannot be read: {e}");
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
