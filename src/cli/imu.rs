//! `dynid imu orientation`, `dynid imu ik` and `dynid imu table6`.

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use dynid::imu::csv::{read_imu_csv, write_orientation_csv};
use dynid::imu::ik::{Chain, IkInput, IkMode, IkOptions, ik_batch};
use dynid::imu::orientation::{OrientationMethod, OrientationOptions, estimate_orientation};
use dynid::model::{Model, UrdfOptions};
use dynid::sim::imu_eval as eval;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::path::PathBuf;

#[derive(Subcommand)]
#[allow(clippy::large_enum_variant)] // parsed once per run
pub enum ImuCommand {
    /// Estimate the orientation of an IMU (sensor-to-earth quaternions) from its CSV file.
    #[command(after_help = "The IMU CSV has columns `time, gx, gy, gz, ax, ay, az[, mx, my, mz]`: s, rad/s, m/s², \
any magnetometer unit, sensor axes, uniform rate. The output has `time, qw, qx, qy, qz` (sensor-to-earth; earth z up, \
ENU with a magnetometer, else the heading of the first sample).\n\nExamples:\n  \
dynid imu orientation --imu wrist.csv --out wrist_quat.csv\n  \
dynid imu orientation --imu wrist.csv --method madgwick --no-magnetometer --out q.csv")]
    Orientation {
        /// The IMU CSV file.
        #[arg(long)]
        imu: PathBuf,
        /// vqf (offline, default), vqf-realtime, madgwick or mahony.
        #[arg(long, default_value = "vqf")]
        method: String,
        /// Ignore the magnetometer columns (6D: no absolute heading).
        #[arg(long)]
        no_magnetometer: bool,
        /// The orientation CSV to write.
        #[arg(long)]
        out: PathBuf,
        /// Machine-readable output (a JSON summary on stdout).
        #[arg(long)]
        json: bool,
    },
    /// Inverse kinematics over time (report Algorithm 2) of a chain of a model from one IMU on its last frame.
    #[command(after_help = "The joints between FROM_FRAME and TO_FRAME are solved (FROM_FRAME may be `world`); the \
others stay at --initial-q with zero velocity. The sensor is on TO_FRAME, placed by --sensor-offset and --sensor-rpy. \
The output is a trajectory CSV in the interchange format (time, q, then velocities and accelerations).\n\n\
Default mode: the gyroscope through the sensor-frame Jacobian, bias removed over --rest, drift of the inclination \
corrected with the accelerometer. Report mode: the report's Algorithms 4-7 and 2 as written (constant change of frame \
at --initial-q, FFT-peak low-pass, offsets, integration with a high-pass, 90°/s and 90° limits).\n\nExamples:\n  \
dynid imu ik --model builtin:arm3 --chain world:arm_end --imu wrist.csv --rest 0:1.5 \
--initial-q 0.2,0.8,-0.3 --out arm3.csv\n  \
dynid imu ik --model builtin:arm6 --chain world:palm --imu palm.csv --mode report --out arm6_report.csv\n  \
dynid imu ik --model builtin:human --chain pelvis:l_foot --imu foot.csv --rest 0:2 --out leg.csv\n  dynid imu table6")]
    Ik {
        /// A URDF path or `builtin:NAME[:key=value,...]`.
        #[arg(long)]
        model: String,
        /// Attach a URDF's root link to the world by a free-flyer joint.
        #[arg(long)]
        floating_base: bool,
        /// FROM_FRAME:TO_FRAME (FROM_FRAME may be `world`).
        #[arg(long)]
        chain: String,
        /// The IMU CSV file (`time, gx, gy, gz, ax, ay, az`, sensor axes).
        #[arg(long)]
        imu: PathBuf,
        /// The trajectory CSV to write.
        #[arg(long)]
        out: PathBuf,
        /// Machine-readable output (a JSON summary on stdout).
        #[arg(long)]
        json: bool,
        /// default or report.
        #[arg(long, default_value = "default")]
        mode: String,
        /// Initial joint values, rad, comma-separated: one per chain joint (the others neutral) or one per entry of q.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        initial_q: Option<Vec<f64>>,
        /// The sensor origin in TO_FRAME, m: x,y,z.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        sensor_offset: Option<Vec<f64>>,
        /// The sensor's misalignment in TO_FRAME, roll,pitch,yaw in rad (R = Rz(yaw) Ry(pitch) Rx(roll)).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        sensor_rpy: Option<Vec<f64>>,
        /// The rest window T0:T1, s (gyroscope bias; report mode: gravity and offsets).
        #[arg(long)]
        rest: Option<String>,
        /// Continuity limit on joint velocities, deg/s, or `none`.
        #[arg(long, default_value = "90")]
        velocity_limit: String,
        /// Joint limit on |q|, deg, or `none`.
        #[arg(long, default_value = "90")]
        position_limit: String,
        /// The model world's gravity, m/s²: x,y,z.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        gravity: Option<Vec<f64>>,
        /// auto, cpu or gpu (default: $DYNID_BACKEND, else auto). `auto` runs one trajectory on the CPU (the
        /// GPU kernel runs one trajectory per invocation: it pays off on batches); `gpu` runs the f32 kernel.
        #[arg(long)]
        backend: Option<String>,
    },
    /// Print the report's Table 6 on simulated arms (ground truth known): % of samples above 1°, 3°, 5°.
    #[command(
        after_help = "Rows: report and default mode for an ideal sensor, a consumer sensor and one with calibrated \
gyroscope gains (6D: gyroscope and accelerometer); then default mode with a magnetometer (ideal, and calibrated \
consumer-grade) pulled toward the real-time VQF 9D estimate (mode `default, vqf-realtime 9D`). The same seed gives \
the 6D and 9D rows the same gyroscope and accelerometer readings.\n\nExample:\n  dynid imu table6 --duration 20 --seed 7"
    )]
    Table6 {
        /// Length of each simulated trial, s (2 s of rest included).
        #[arg(long, default_value_t = 20.0)]
        duration: f64,
        /// Seed of the simulated sensors' errors.
        #[arg(long, default_value_t = 7)]
        seed: u64,
        /// Machine-readable output (every row with its per-joint figures).
        #[arg(long)]
        json: bool,
    },
}

fn three(v: &Option<Vec<f64>>, what: &str) -> Result<Option<Vector3<f64>>> {
    match v {
        None => Ok(None),
        Some(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => Ok(Some(Vector3::new(v[0], v[1], v[2]))),
        Some(v) => bail!("--{what}: expected 3 finite numbers, found {v:?}"),
    }
}

fn limit(value: &str, what: &str, unit_to_si: f64) -> Result<Option<f64>> {
    if value.trim().eq_ignore_ascii_case("none") {
        return Ok(None);
    }
    let v: f64 = value.trim().parse().with_context(|| format!("--{what}: {value:?} is not a number or `none`"))?;
    if v.is_nan() || v <= 0.0 || v.is_infinite() {
        bail!("--{what}: must be > 0, found {v}");
    }
    Ok(Some(v * unit_to_si))
}

pub fn imu_command(cmd: ImuCommand) -> Result<()> {
    match cmd {
        ImuCommand::Orientation { imu, method, no_magnetometer, out, json } => {
            let rec = read_imu_csv(&imu)?;
            let method: OrientationMethod = method.parse()?;
            let options = OrientationOptions { use_magnetometer: !no_magnetometer, ..OrientationOptions::default() };
            let q = estimate_orientation(&rec, method, &options)
                .with_context(|| format!("{}: orientation ({method})", imu.display()))?;
            write_orientation_csv(&out, &rec.time, &q)?;
            if json {
                super::print_json(&serde_json::json!({
                    "out": out.display().to_string(), "samples": q.len(), "method": method.to_string(),
                }))?;
            } else {
                super::status(format_args!("wrote {} ({} samples, {method})", out.display(), q.len()));
            }
        }
        ImuCommand::Ik {
            model,
            floating_base,
            chain,
            imu,
            out,
            mode,
            initial_q,
            sensor_offset,
            sensor_rpy,
            rest,
            velocity_limit,
            position_limit,
            gravity,
            backend,
            json,
        } => {
            let m = Model::load(&model, &UrdfOptions { floating_base, ..UrdfOptions::default() })?;
            let chain = Chain::parse(&m, &chain).with_context(|| format!("--chain {chain}"))?;
            let rec = read_imu_csv(&imu)?;
            let mut q0 = m.neutral_configuration();
            if let Some(v) = &initial_q {
                if v.len() == chain.dof() {
                    for (c, &qi) in chain.q_index.iter().enumerate() {
                        q0[qi] = v[c];
                    }
                } else if v.len() == m.nq() {
                    q0.clone_from(v);
                } else {
                    bail!(
                        "--initial-q: expected {} values (the chain's joints {}) or {} (all of q), found {}",
                        chain.dof(),
                        chain.joint_names(&m).join(", "),
                        m.nq(),
                        v.len()
                    );
                }
            }
            let offset = three(&sensor_offset, "sensor-offset")?.unwrap_or_else(Vector3::zeros);
            let rpy = three(&sensor_rpy, "sensor-rpy")?.unwrap_or_else(Vector3::zeros);
            let sensor = Isometry3::from_parts(
                Translation3::from(offset),
                UnitQuaternion::from_euler_angles(rpy.x, rpy.y, rpy.z),
            );
            let rest_window = match &rest {
                None => None,
                Some(s) => {
                    let (a, b) = s.split_once(':').with_context(|| format!("--rest: {s:?} is not T0:T1 (s)"))?;
                    let parse =
                        |x: &str| x.trim().parse::<f64>().with_context(|| format!("--rest: {x:?} is not a number"));
                    Some((parse(a)?, parse(b)?))
                }
            };
            let mode: IkMode = mode.parse()?;
            let options = IkOptions {
                mode,
                rest_window,
                velocity_limit: limit(&velocity_limit, "velocity-limit", 1f64.to_radians())?,
                position_limit: limit(&position_limit, "position-limit", 1f64.to_radians())?,
                gravity: three(&gravity, "gravity")?.unwrap_or_else(|| Vector3::new(0.0, 0.0, -9.81)),
                ..IkOptions::default()
            };
            let input = IkInput { imu: rec, initial_q: q0, sensor, report_frames: None, parent: None };
            let backend = match backend.or_else(|| std::env::var(dynid::compute::BACKEND_ENV).ok()).as_deref() {
                None | Some("auto") | Some("") => dynid::compute::Backend::cpu(),
                Some(name) => dynid::compute::Backend::from_name(name)?,
            };
            let result = ik_batch(&backend, &m, &chain, std::slice::from_ref(&input), &options)
                .map(|mut r| r.remove(0))
                .with_context(|| format!("{}: IK of chain {} of model {}", imu.display(), chain.name, m.name()))?;
            dynid::io::csv::write_trajectory(&out, &m, &result.trajectory)?;
            if json {
                super::print_json(&serde_json::json!({
                    "out": out.display().to_string(), "samples": result.trajectory.len(), "chain": chain.name,
                    "joints": chain.joint_names(&m), "mode": mode.to_string(), "backend": backend.name(),
                    "rank_drops": result.rank_drops.len(), "velocity_holds": result.velocity_holds,
                    "position_holds": result.position_holds,
                }))?;
            } else {
                super::status(format_args!(
                    "wrote {} ({} samples, {} joints, {mode} mode; {} near-singular steps, {} velocity and {} joint-limit holds)",
                    out.display(),
                    result.trajectory.len(),
                    chain.dof(),
                    result.rank_drops.len(),
                    result.velocity_holds,
                    result.position_holds
                ));
            }
            if let Some(d) = result.rank_drops.first() {
                log::warn!(
                    "the Jacobian was near-singular at {} steps, first at t = {} s (rank {}, σ_min {:.2e})",
                    result.rank_drops.len(),
                    d.time,
                    d.rank,
                    d.smallest_singular_value
                );
            }
        }
        ImuCommand::Table6 { duration, seed, json } => {
            if duration.is_nan() || duration <= eval::REST_S + 1.0 {
                bail!("--duration: must be longer than {} s (the rest and the ramp)", eval::REST_S + 1.0);
            }
            let table = eval::table6(duration, seed)?;
            if json {
                let rows: Vec<serde_json::Value> = table
                    .iter()
                    .map(|e| {
                        serde_json::json!({
                            "case": e.case, "mode": e.mode.to_string(), "correction": format!("{:?}", e.correction),
                            "sensor": e.sensor, "magnetometer": e.magnetometer, "joints": e.joints,
                            "above_percent_1_3_5_deg": e.above_pct, "rms_deg": e.rms_deg, "max_deg": e.max_deg,
                            "rank_drops": e.rank_drops,
                        })
                    })
                    .collect();
                super::print_json(&serde_json::json!({ "duration_s": duration, "seed": seed, "rows": rows }))?;
            } else {
                println!("{}", eval::format_table6(&table));
            }
        }
    }
    Ok(())
}
