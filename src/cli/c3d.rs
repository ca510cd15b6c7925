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
                log::warn!("{}: {w}", file.display());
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
    println!("{}", file.display());
    for (k, v) in info.as_object().into_iter().flatten() {
        match v {
            serde_json::Value::Array(a) if a.len() > 12 => println!("  {k}: {} entries", a.len()),
            serde_json::Value::Array(a) => {
                println!("  {k}:");
                for x in a {
                    println!("    {x}");
                }
            }
            other => println!("  {k}: {other}"),
        }
    }
}
