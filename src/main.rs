//! The `dynid` command line: a thin layer that parses, validates and calls the library.

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use dynid::io::csv;
use dynid::model::{self, Model, ReferenceFrame, UrdfOptions, Workspace};
use std::path::PathBuf;
use std::process::ExitCode;

mod cli;

#[derive(Parser)]
#[command(
    name = "dynid",
    version,
    about = "Identify the inertial parameters of a human body from force plates and IMUs",
    after_help = "Every command: -q prints only results (no progress, no status lines), -v shows the library's log \
records on stderr; commands that print results take --json. Exit status: 0 success, 1 failure (the error names the \
file and field), 2 usage error.\n\nExamples:\n  dynid demo\n  dynid model info builtin:human --json\n  \
dynid c3d info walk.c3d\n  dynid db build --manifest lab/manifest.csv --model lab/S1.urdf --out s1.db\n  \
dynid pipeline --db s1.db --model lab/S1.urdf --plates trial.c3d --out subject1\n  dynid <command> --help"
)]
struct Cli {
    /// Quiet: no progress bars, status lines or summaries; only results (and --json) on stdout, errors on stderr.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Verbose: -v logs the library's info records to stderr, -vv its debug records too.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Inspect and convert kinematic models.
    #[command(
        subcommand,
        after_help = "Examples:\n  dynid model info builtin:arm6\n  dynid model export builtin:human:mass=72,height=1.78 --out subject.urdf"
    )]
    Model(ModelCommand),
    /// The method end to end on built-in data: the synthetic lab records S1, S2 and S3; S1 becomes the motion
    /// database; S2's and S3's motions are recognised and their parameters identified.
    #[command(
        after_help = "Examples:\n  dynid demo\n  dynid demo --out /tmp/demo --repetitions 5\n  dynid demo --kinematics   # the report's kinematic models (Tables 1-2, eq. 2.10)"
    )]
    Demo {
        /// Output directory (synthetic labs, database, summary.json).
        #[arg(long, default_value = "dynid-demo")]
        out: PathBuf,
        /// Repetitions of each series of S1 in the database (the report had 27).
        #[arg(long, default_value_t = 3)]
        repetitions: usize,
        /// Print the report's kinematic models instead.
        #[arg(long)]
        kinematics: bool,
        /// Print summary.json on stdout instead of the text summary.
        #[arg(long, conflicts_with = "kinematics")]
        json: bool,
    },
    /// Identify inertial parameters from trajectories and the wrenches measured with them: one trial or a
    /// session; with a prior, segments with σ (MAP under the anthropometric tables), else base parameters.
    #[command(
        after_help = "The wrench is the ground-on-body wrench in world axes, moments about the world origin (see docs/formats.md, \"Interchange formats\").\n\nExamples:\n  dynid identify --model builtin:human:mass=72,height=1.78 --trials trials.csv --out id.json --out-urdf subject.urdf\n  dynid identify --model builtin:human:mass=72,height=1.78 --trajectory walk.csv --wrench walk_wrench.csv --out id.json\n  dynid identify --model subject.urdf --floating-base --trajectory t.csv --wrench w.csv --prior builtin:human --validate t2.csv w2.csv --out id.json\n  dynid identify --model builtin:human:mass=72,height=1.78 --trials trials.csv --holdout 5 --out id.json"
    )]
    Identify(Box<cli::identify::IdentifyArgs>),
    /// Predict the wrench of a trajectory from identified parameters, processed as identification processes a
    /// trial; with --wrench, compared with the measurement beside the prior's body.
    #[command(
        after_help = "Examples:\n  dynid reconstruct --model builtin:human --params id.json --trajectory other.csv --out predicted.csv\n  \
dynid reconstruct --model builtin:human:mass=72,height=1.78 --params id.json --trajectory t.csv --wrench w.csv --out p.csv\n  \
dynid reconstruct --model subject.urdf --floating-base --params id.json --trajectory t.csv --wrench w.csv --prior lab.urdf --kinematics-cutoff 4 --cutoff 3 --out p.csv --json"
    )]
    Reconstruct(cli::reconstruct::ReconstructArgs),
    /// The synthetic laboratory: subjects, motion series, force plates, motion capture and IMUs with ground truth.
    #[command(
        subcommand,
        after_help = "Example:\n  dynid sim lab --series taisou1,warmup --subject S2 --c3d --out lab_s2"
    )]
    Sim(SimCommand),
    /// Motion databases: build one from a manifest of recordings, describe one.
    #[command(
        subcommand,
        after_help = "Examples:\n  dynid db build --manifest lab/manifest.csv --model lab/S1.urdf --out s1.db\n  dynid db info s1.db"
    )]
    Db(cli::recognition::DbCommand),
    /// Recognise the motion of force-plate recordings against a database (and identify the subject).
    #[command(
        after_help = "Examples:\n  dynid recognize --db s1.db --query new_trial.csv --eps 0.05 --top 5\n  dynid recognize --db s1.db --queries lab_s2/manifest.csv --json\n  dynid recognize --db s1.db --query lab_s2/S2/taisou1/rep01/M3 --identify --wrench lab_s2/S2/taisou1/rep01/M3/wrench.csv --model lab_s1/S1.urdf --floating-base --out id.json"
    )]
    Recognize(cli::recognition::RecognizeArgs),
    /// Read C3D files: describe them, export force-plate wrenches.
    #[command(
        subcommand,
        after_help = "Examples:\n  dynid c3d info walk.c3d\n  dynid c3d plates walk.c3d --out plates.csv"
    )]
    C3d(cli::c3d::C3dCommand),
    /// Convert between formats, by extension: ground reactions (C3D force plates `.c3d`, wrench CSV `.csv`,
    /// OpenSim `.mot`/`.sto`); with --model, OpenSim coordinates (`.mot`/`.sto`) and trajectory CSV both ways.
    #[command(
        after_help = "Reads a .c3d (every plate summed into the ground-on-body wrench, lab frame, moments about the lab \
origin), a wrench .csv, or an OpenSim .mot/.sto ground-reaction file (per plate `ground_force_v*`, `ground_force_p*`, \
`ground_torque_*`, any prefix; Y-up unless --up z); writes a wrench .csv or a .mot/.sto (one plate at the origin \
carrying the total wrench, the moment as its free torque; Y-up unless --up z). With --model: an OpenSim coordinates \
file into the model's trajectory CSV, or a trajectory CSV into coordinates (degrees; the free-flyer as the pelvis \
coordinates).\n\n\
Examples:\n  dynid convert walk.c3d walk_wrench.csv\n  dynid convert subject01_walk1_grf.mot wrench.csv\n  \
dynid convert wrench.csv grf.mot\n  dynid convert ik.mot trajectory.csv --model builtin:human\n  \
dynid convert trajectory.csv ik.mot --model builtin:human"
    )]
    Convert(cli::c3d::ConvertArgs),
    /// Bulk reanalysis: recognition and identification of many subjects' recordings, parallel, resumable,
    /// shardable.
    #[command(
        after_help = "The manifest lists `subject, path[, series, wrench]`. Finished rows are skipped on a rerun; --shard I/N runs every N-th row (see docs/commands.md for a Slurm job array).\n\nExamples:\n  dynid batch --db s1.db --model lab_s1/S1.urdf --manifest subjects.csv --out results\n  dynid batch --db s1.db --model lab_s1/S1.urdf --manifest subjects.csv --out results --shard 2/8"
    )]
    Batch(cli::batch::BatchArgs),
    /// The report's method for one new subject: force plates (C3D or CSV) → recognition → identification
    /// [→ IMU-corrected regressor → identification again].
    #[command(
        after_help = "Examples:\n  dynid pipeline --db s1.db --model lab_s1/S1.urdf --plates trial.c3d --subject-mass 68 --subject-height 1.72 --out subject1\n  dynid pipeline --db s1.db --model lab_s1/S1.urdf --plates lab_s2/S2/taisou1/rep01/M3/wrench.csv --series taisou1 --out s2_m3\n  dynid pipeline --db s1.db --model builtin:human --plates lab_s2/S2/taisou1/rep01/M3/wrench.csv --subject-mass 62 --subject-height 1.65 --imu-sensors lab_s2/imu_sensors.csv --out s2_m3_imu"
    )]
    Pipeline(cli::pipeline::PipelineArgs),
    /// Evaluations that reproduce the report's tables.
    #[command(
        subcommand,
        after_help = "Examples:\n  dynid eval recognition --db s1.db --queries lab_s2/manifest.csv --out eval_s2\n  \
dynid eval identify --db s1.db --queries lab_s2/manifest.csv --model lab_s1/S1.urdf --truth lab_s2/S2.urdf"
    )]
    Eval(cli::recognition::EvalCommand),
    /// IMUs: orientation, inverse kinematics over time, the report's Table 6.
    #[command(
        subcommand,
        after_help = "Examples:\n  dynid imu orientation --imu imu.csv --method vqf --out quat.csv\n  dynid imu table6"
    )]
    Imu(cli::imu::ImuCommand),
    /// Show which compute backend dynid would use, and optionally check it against the CPU.
    #[command(after_help = "Examples:\n  dynid backend\n  DYNID_BACKEND=gpu dynid backend --check")]
    Backend {
        /// Run the test kernel on the chosen backend and compare it with the CPU.
        #[arg(long)]
        check: bool,
        /// auto (GPU when an adapter exists, else CPU), cpu or gpu. Default: $DYNID_BACKEND, else auto.
        #[arg(long)]
        backend: Option<String>,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Args)]
struct ModelArg {
    /// A URDF path or `builtin:NAME[:key=value,...]` (builtin:planar3r, builtin:arm3, builtin:arm6).
    model: String,
    /// Attach a URDF's root link to the world by a free-flyer joint.
    #[arg(long)]
    floating_base: bool,
}

// Parsed once per run: the size of the largest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum SimCommand {
    /// Record series of motions of a subject (deterministic for a seed) into a directory with a manifest.
    #[command(
        after_help = "Examples:\n  dynid sim lab --series taisou1 --subject S1 --repetitions 27 --seed 1 --out lab\n  dynid sim lab --series taisou1,taisou2,warmup --subject custom --mass 64 --height 1.70 --sex female --experience beginner --repetitions 3 --out lab2\n  dynid sim lab --series taisou1,taisou2,warmup --subject S2 --repetitions 2 --seed 2 --imu-set suit --imu-grade research --out s2r"
    )]
    Lab {
        /// Comma-separated series: taisou1 (9 motions), taisou2 (11), warmup (6).
        #[arg(long, default_value = "taisou1")]
        series: String,
        /// S1 (experienced), S2 (intermediate), S3 (beginner), or custom (with --mass, --height, --sex, --experience).
        #[arg(long, default_value = "S1")]
        subject: String,
        #[arg(long)]
        mass: Option<f64>,
        #[arg(long)]
        height: Option<f64>,
        #[arg(long)]
        sex: Option<String>,
        #[arg(long)]
        experience: Option<String>,
        /// Repetitions of each series (default: the subject's: 27, 4, 2).
        #[arg(long)]
        repetitions: Option<usize>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Without IMUs.
        #[arg(long)]
        no_imu: bool,
        /// Which IMUs: `report` (right wrist, right palm, left foot, waist) or `suit` (one per segment, 15).
        #[arg(long, default_value = "report")]
        imu_set: String,
        /// Also write each motion's plates as plates.c3d (TYPE-2 plates, the readings of plates.csv).
        #[arg(long)]
        c3d: bool,
        /// Force-plate errors: `lab` (white noise, offset and slow drift per channel) or `none` (exact readings).
        #[arg(long, default_value = "lab", value_parser = ["none", "lab"])]
        plate_errors: String,
        /// Motion-capture errors: `lab` (0.2° joint-angle and 0.5 mm base white noise plus soft-tissue
        /// artefacts: motion-correlated, per joint, of published magnitudes), `white` (the white noise alone) or
        /// `none` (the true positions).
        #[arg(long, default_value = "lab", value_parser = ["none", "white", "lab"])]
        mocap_errors: String,
        /// The IMUs' grade: `ideal`, `research`, `consumer` (chip, unknown mounting, soft tissue, magnetometer),
        /// `lab` (consumer chips mounted as imu_sensors.csv says), or a spec file FILE.json (docs/commands.md, "Sensor and capture grades").
        #[arg(long, default_value = "lab", value_name = "GRADE")]
        imu_grade: String,
        /// How far the subject's segments are from the tables, as a factor of the published inter-individual
        /// spreads (mass 10 %, centre of mass 3 % of the segment's extent, second moments 15 %): 1 = as far as
        /// real people are, 0 = the tables themselves.
        #[arg(long, default_value_t = 1.0)]
        deviation: f64,
        #[arg(long)]
        out: PathBuf,
        /// Machine-readable output (what was written).
        #[arg(long)]
        json: bool,
    },
    /// A synthetic OpenSim lab with a known answer: MODEL (an .osim) as the prior, a perturbed copy as the
    /// subject, its motions and ground reactions written as OpenSim writes them (docs/commands.md).
    #[command(
        name = "osim-lab",
        after_help = "Examples:\n  dynid sim osim-lab --model subject01.osim --out osimlab\n  dynid sim osim-lab --model Rajagopal2016.osim --seed 3 --deviation 0.5 --out lab3"
    )]
    OsimLab {
        /// The OpenSim model (.osim): the lab's scaled model.
        #[arg(long)]
        model: PathBuf,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// How far the subject is from the model: 1 = segment masses up to ±15 %, centres of mass up to 1.5 cm.
        #[arg(long, default_value_t = 1.0)]
        deviation: f64,
        /// White noise of the plates' forces, N (moments 0.3 N·m per N).
        #[arg(long, default_value_t = 2.0)]
        plate_noise: f64,
        #[arg(long)]
        out: PathBuf,
        /// Machine-readable output (what was written).
        #[arg(long)]
        json: bool,
    },
}

#[derive(Args)]
struct ModelOpt {
    /// A URDF path or `builtin:NAME[:key=value,...]` (e.g. builtin:human:mass=70,height=1.75,sex=female).
    #[arg(long)]
    model: String,
    /// Attach a URDF's root link to the world by a free-flyer joint.
    #[arg(long)]
    floating_base: bool,
}

#[derive(Args)]
struct ReadArgs {
    /// Skip unknown columns of the input CSV files instead of failing.
    #[arg(long)]
    ignore_extra_columns: bool,
    /// Gravity in world axes, m/s², as "gx,gy,gz" (default 0,0,-9.81; an OpenSim model's own gravity, turned
    /// into dynid's Z-up world).
    #[arg(long, allow_hyphen_values = true)]
    gravity: Option<String>,
    /// An OpenSim ExternalLoads XML naming the columns of the ground-reaction .mot files (each force's
    /// force, point and torque identifiers, in ground); its `datafile` is the wrench when --wrench is not given.
    #[arg(long)]
    external_loads: Option<std::path::PathBuf>,
    /// The length unit of the input files: m, or mm (base positions and prismatic joints in mm, with their
    /// derivatives; moments in N·mm). Converted to metres on reading.
    #[arg(long, default_value = "m", value_parser = ["m", "mm"])]
    length_unit: String,
}

#[derive(Subcommand)]
enum ModelCommand {
    /// Print the tree, degrees of freedom, total mass and frames.
    #[command(
        after_help = "Examples:\n  dynid model info builtin:arm6\n  dynid model info robot.urdf --floating-base\n  dynid model info builtin:human:mass=72,height=1.78 --json"
    )]
    Info {
        #[command(flatten)]
        model: ModelArg,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Write any model as URDF.
    #[command(
        after_help = "Examples:\n  dynid model export builtin:arm6:lh=0.3 --out arm6.urdf\n  dynid model export builtin:human:mass=72,height=1.78,sex=male --out subject.urdf"
    )]
    Export {
        #[command(flatten)]
        model: ModelArg,
        /// Output URDF path (written atomically).
        #[arg(long)]
        out: PathBuf,
        /// Machine-readable output (what was written).
        #[arg(long)]
        json: bool,
    },
}

struct StderrLogger {
    level: log::LevelFilter,
}

impl log::Log for StderrLogger {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= self.level
            && (metadata.target().starts_with("dynid") || metadata.level() <= log::Level::Warn)
    }
    fn log(&self, record: &log::Record) {
        if self.enabled(record.metadata()) {
            eprintln!("{}: {}", record.level().as_str().to_ascii_lowercase(), record.args());
        }
    }
    fn flush(&self) {}
}

fn init_logging(quiet: bool, verbose: u8) {
    let level = match (quiet, verbose) {
        (true, _) => log::LevelFilter::Error,
        (false, 0) => log::LevelFilter::Warn,
        (false, 1) => log::LevelFilter::Debug,
        _ => log::LevelFilter::Trace,
    };
    let logger = Box::leak(Box::new(StderrLogger { level }));
    if log::set_logger(logger).is_ok() {
        log::set_max_level(level);
    }
}

fn load_model(arg: &ModelArg) -> Result<Model> {
    let options = UrdfOptions { floating_base: arg.floating_base, ..UrdfOptions::default() };
    Ok(Model::load(&arg.model, &options)?)
}

fn load_model_opt(arg: &ModelOpt) -> Result<Model> {
    let options = UrdfOptions { floating_base: arg.floating_base, ..UrdfOptions::default() };
    Ok(Model::load(&arg.model, &options)?)
}

fn parse_gravity(text: &str) -> Result<nalgebra::Vector3<f64>> {
    let parts: Vec<f64> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("--gravity {text:?}: expected three numbers \"gx,gy,gz\""))?;
    if parts.len() != 3 || parts.iter().any(|x| !x.is_finite()) {
        anyhow::bail!("--gravity {text:?}: expected three finite numbers \"gx,gy,gz\"");
    }
    Ok(nalgebra::Vector3::new(parts[0], parts[1], parts[2]))
}

/// Gravity for a command: `--gravity` when given, else an OpenSim model's own (in dynid's world), else
/// [`dynid::dynamics::GRAVITY`].
fn command_gravity(read: &ReadArgs, model_spec: &str) -> Result<nalgebra::Vector3<f64>> {
    match &read.gravity {
        Some(g) => parse_gravity(g),
        None if model::osim::is_osim_path(std::path::Path::new(model_spec)) => {
            Ok(model::osim::read_osim(std::path::Path::new(model_spec))?.gravity)
        }
        None => Ok(dynid::dynamics::GRAVITY),
    }
}

/// The ExternalLoads file of `--external-loads`, read.
fn external_loads(read: &ReadArgs) -> Result<Option<dynid::io::opensim::ExternalLoads>> {
    Ok(read.external_loads.as_deref().map(dynid::io::opensim::read_external_loads).transpose()?)
}

/// The wrench file of a trial: `--wrench`, else the `datafile` of `--external-loads`.
fn wrench_path(wrench: Option<&std::path::Path>, read: &ReadArgs) -> Result<std::path::PathBuf> {
    if let Some(w) = wrench {
        return Ok(w.to_path_buf());
    }
    match external_loads(read)?.and_then(|l| l.datafile) {
        Some(d) => Ok(d),
        None => anyhow::bail!("give --wrench, or --external-loads with a <datafile>"),
    }
}

fn read_trial(
    model: &Model,
    traj: &std::path::Path,
    wrench: &std::path::Path,
    read: &ReadArgs,
    cutoff: f64,
) -> Result<(csv::TrajectoryFile, csv::WrenchSeries)> {
    let length_unit = csv::LengthUnit::parse(&read.length_unit)?;
    let opts = csv::TrajectoryReadOptions {
        ignore_extra_columns: read.ignore_extra_columns,
        differentiation: csv::DifferentiationOptions { cutoff_hz: cutoff, ..Default::default() },
        length_unit,
    };
    let t = dynid::io::csv::read_trajectory(traj, model, &opts)?;
    let loads = external_loads(read)?;
    let w = dynid::io::read_wrench_file(
        wrench,
        &csv::WrenchReadOptions { ignore_extra_columns: read.ignore_extra_columns, length_unit },
        loads.as_ref(),
    )?;
    Ok((t, w))
}

/// `dynid model info --json`: the tree as data (masses kg, lengths m).
fn model_info_json(m: &Model) -> serde_json::Value {
    serde_json::json!({
        "name": m.name(),
        "fingerprint": dynid::model::fingerprint(m),
        "n_bodies": m.n_bodies(),
        "nq": m.nq(),
        "nv": m.nv(),
        "total_mass_kg": m.total_mass(),
        "q_names": m.q_names(),
        "bodies": (0..m.n_bodies()).map(|b| serde_json::json!({
            "name": m.bodies()[b].name,
            "joint": m.joints()[b].name,
            "joint_type": m.joints()[b].kind.type_name(),
            "mass_kg": m.bodies()[b].inertia.map(|i| i.mass),
        })).collect::<Vec<_>>(),
        "frames": m.frames().iter().map(|f| f.name.clone()).collect::<Vec<_>>(),
    })
}

fn print_model_info(m: &Model) {
    println!(
        "model {}: {} bodies, nq = {}, nv = {} degrees of freedom, total mass {:.3} kg",
        m.name(),
        m.n_bodies(),
        m.nq(),
        m.nv(),
        m.total_mass()
    );
    println!("tree (body <- joint type):");
    fn walk(m: &Model, b: usize, depth: usize) {
        let j = &m.joints()[b];
        let mass = m.bodies()[b].inertia.map(|i| format!(", {:.3} kg", i.mass)).unwrap_or_else(|| ", massless".into());
        println!("  {}{} <- {} ({}{})", "  ".repeat(depth), m.bodies()[b].name, j.name, j.kind.type_name(), mass);
        for &c in m.children(b) {
            walk(m, c, depth + 1);
        }
    }
    for r in m.roots() {
        walk(m, r, 0);
    }
    let sites: Vec<&str> =
        m.frames().iter().filter(|f| f.kind == model::FrameKind::Site).map(|f| f.name.as_str()).collect();
    println!(
        "frames: {} (one per body{})",
        m.frames().len(),
        if sites.is_empty() { String::new() } else { format!(", sites: {}", sites.join(", ")) }
    );
}

fn demo() -> Result<()> {
    println!("dynid demo — the report's kinematic models (sections 2.1.1–2.1.4, Tables 1 and 2)\n");
    for spec in ["planar3r", "arm3", "arm6"] {
        let m = model::builtin(spec)?;
        print_model_info(&m);
        let mut ws = Workspace::new(&m);
        let q: Vec<f64> = (0..m.nq()).map(|i| 0.3 + 0.2 * i as f64).collect();
        model::forward_kinematics(&m, &mut ws, &q)?;
        let end = m.frames().len() - 1;
        let pose = model::frame_pose(&m, &ws, end)?;
        let mut j = nalgebra::DMatrix::zeros(6, m.nv());
        model::frame_jacobian(&m, &ws, end, ReferenceFrame::World, &mut j)?;
        let pinv = model::pseudo_inverse(&j, None)?;
        let t = pose.translation.vector;
        println!(
            "  at q = {:?} rad: frame {:?} at ({:.4}, {:.4}, {:.4}) m; Jacobian 6x{} of rank {}, smallest singular value {:.3e}\n",
            q.iter().map(|x| (x * 100.0).round() / 100.0).collect::<Vec<_>>(),
            m.frames()[end].name,
            t.x,
            t.y,
            t.z,
            m.nv(),
            pinv.rank,
            pinv.smallest_singular_value
        );
    }
    println!(
        "Next: `dynid model export builtin:arm6 --out arm6.urdf`; later releases grow this demo into the whole method."
    );
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Model(ModelCommand::Info { model, json }) => {
            let m = load_model(&model)?;
            if json { cli::print_json(&model_info_json(&m))? } else { print_model_info(&m) }
        }
        Command::Model(ModelCommand::Export { model, out, json }) => {
            let m = load_model(&model)?;
            model::write_urdf(&m, &out)?;
            if json {
                cli::print_json(&serde_json::json!({
                    "out": out.display().to_string(), "bodies": m.n_bodies(), "nv": m.nv(),
                    "fingerprint": dynid::model::fingerprint(&m),
                }))?;
            } else {
                cli::status(format_args!("wrote {} ({} bodies, {} dof)", out.display(), m.n_bodies(), m.nv()));
            }
        }
        Command::Demo { kinematics: true, .. } => demo()?,
        Command::Demo { out, repetitions, json, .. } => cli::demo::demo(&out, repetitions, json)?,
        Command::Sim(SimCommand::OsimLab { model, seed, deviation, plate_noise, out, json }) => {
            if !(deviation.is_finite() && deviation >= 0.0 && plate_noise.is_finite() && plate_noise >= 0.0) {
                anyhow::bail!("--deviation and --plate-noise must be finite and >= 0");
            }
            let osim = model::osim::read_osim(&model)?;
            let config = dynid::sim::osim_lab::OsimLabConfig { seed, deviation, plate_noise };
            let f = dynid::sim::osim_lab::osim_lab(&osim, &out, &config)?;
            let files = serde_json::json!({
                "truth": f.truth, "train": [f.train.0, f.train.1], "unseen": [f.unseen.0, f.unseen.1],
                "static": f.static_grf, "truth_json": f.truth_json, "truth_mass": f.truth_mass,
            });
            if json {
                println!("{}", serde_json::to_string_pretty(&files)?);
            } else {
                cli::status(format_args!(
                    "wrote {}: truth.osim ({:.2} kg), train.mot + train_grf.mot, unseen.mot + unseen_grf.mot, static_grf.mot, truth.json",
                    out.display(),
                    f.truth_mass
                ));
            }
        }
        Command::Sim(SimCommand::Lab {
            series,
            subject,
            mass,
            height,
            sex,
            experience,
            repetitions,
            seed,
            no_imu,
            c3d,
            imu_set,
            plate_errors,
            mocap_errors,
            imu_grade,
            deviation,
            out,
            json,
        }) => {
            use dynid::sim::subject::{Experience, SubjectProfile};
            let mut profile = if subject == "custom" {
                let sex: dynid::model::Sex = sex.as_deref().unwrap_or("male").parse()?;
                let reference = dynid::model::HumanParams::reference(sex);
                SubjectProfile {
                    id: "custom".into(),
                    body: dynid::model::HumanParams {
                        mass: mass.unwrap_or(reference.mass),
                        height: height.unwrap_or(reference.height),
                        sex,
                    },
                    experience: Experience::parse(experience.as_deref().unwrap_or("intermediate"))?,
                    repetitions: 4,
                    deviation: 1.0,
                }
            } else {
                if mass.is_some() || height.is_some() || sex.is_some() || experience.is_some() {
                    anyhow::bail!("--mass, --height, --sex and --experience go with --subject custom");
                }
                SubjectProfile::builtin(&subject)?
            };
            if let Some(r) = repetitions {
                profile.repetitions = r;
            }
            profile.deviation = deviation;
            let series: Vec<String> =
                series.split(',').map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect();
            let mut config = dynid::sim::lab::LabConfig::new(series, profile, seed);
            config.set_imu_grade(dynid::sim::grade::ImuGrade::parse(&imu_grade)?);
            if no_imu {
                config.imu_errors = None;
            }
            config.write_c3d = c3d;
            config.imu_set = imu_set.parse()?;
            config.set_plate_errors(plate_errors.parse()?);
            config.set_mocap_errors(mocap_errors.parse()?);
            let total = config.series.len() * config.repetitions;
            let bar = cli::progress_bar(total, "recording takes");
            let started = std::time::Instant::now();
            let result = dynid::sim::lab::record_lab(&config, &out, &mut |done, _| bar.set_position(done as u64));
            bar.finish_and_clear();
            let result = result?;
            if json {
                cli::print_json(&serde_json::json!({
                    "out": out.display().to_string(), "motions": result.entries, "takes": total,
                    "manifest": result.manifest.display().to_string(), "truth": result.truth.display().to_string(),
                    "seconds": started.elapsed().as_secs_f64(),
                }))?;
            } else {
                cli::status(format_args!(
                    "recorded {} motions ({} takes) in {:.1} s: {} and {}",
                    result.entries,
                    total,
                    started.elapsed().as_secs_f64(),
                    result.manifest.display(),
                    result.truth.display()
                ));
            }
        }
        Command::Identify(args) => cli::identify::identify_command(&args)?,
        Command::Db(cmd) => cli::recognition::db_command(cmd)?,
        Command::Recognize(args) => cli::recognition::recognize_command(&args)?,
        Command::Eval(cmd) => cli::recognition::eval_command(cmd)?,
        Command::C3d(cmd) => cli::c3d::c3d_command(cmd)?,
        Command::Convert(args) => cli::c3d::convert_command(&args)?,
        Command::Batch(args) => cli::batch::batch_command(&args)?,
        Command::Pipeline(args) => cli::pipeline::pipeline_command(&args)?,
        Command::Imu(cmd) => cli::imu::imu_command(cmd)?,
        Command::Reconstruct(args) => cli::reconstruct::reconstruct_command(&args)?,
        Command::Backend { check, backend, json } => {
            let b = match backend {
                Some(name) => dynid::compute::Backend::from_name(&name)?,
                None => dynid::compute::Backend::auto()?,
            };
            let r = if check { Some(dynid::compute::self_check(&b)?) } else { None };
            if json {
                cli::print_json(&serde_json::json!({
                    "backend": b.name(),
                    "description": b.describe(),
                    "check": r.as_ref().map(|r| serde_json::json!({
                        "matches": r.matches, "rows": r.rows, "cols": r.cols,
                        "backend_seconds": r.backend_elapsed.as_secs_f64(), "cpu_seconds": r.cpu_elapsed.as_secs_f64(),
                    })),
                }))?;
            } else {
                println!("backend: {}", b.describe());
                if let Some(r) = &r {
                    println!("{r}");
                }
            }
            if r.is_some_and(|r| !r.matches) {
                anyhow::bail!("the {} backend's row_reduce results differ from the CPU's", b.name());
            }
        }
    }
    Ok(())
}

/// Exit codes: 0 success, 1 failure (any error, named with its file and field where it has one), 2 usage (clap's
/// parse errors), 141 when the output's reader closed the pipe (as SIGPIPE's default would). A panic is a bug, never an answer to bad input; it is reported as such and exits 1 too, so that
/// scripts see one failure code.
fn main() -> ExitCode {
    std::panic::set_hook(Box::new(|info| {
        // `dynid … | head`: the reader left. Not a bug; end quietly, as a program killed by SIGPIPE would (141).
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.starts_with("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(141);
        }
        eprintln!("error: internal error, a bug in dynid (please report it with the command line): {info}");
        std::process::exit(1);
    }));
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(2) } else { ExitCode::SUCCESS };
        }
    };
    init_logging(cli.quiet, cli.verbose);
    cli::set_quiet(cli.quiet);
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
