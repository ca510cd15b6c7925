//! The entry points of the fuzz targets (`fuzz/fuzz_targets/*.rs`, run by `cargo +nightly fuzz run <target>`) and
//! of the corpus replay in the plain test suite (`tests/fuzz_corpus.rs`, which feeds every committed input of
//! `fuzz/corpus/<target>/` through the same function): each reads arbitrary bytes with one of dynid's readers —
//! the bytes as text (UTF-8, invalid sequences replaced) for the text formats — and must return, with the
//! reader's `Ok` or `Err`, never a panic, an overflow or an allocation far beyond the input's size. When the input
//! parses, what a command would do next with it is done too (a model's parameter layout, a wrench's checks, a
//! ground-reaction table's wrench), so that a reader cannot hand on values that break the next stage.
//!
//! The top layer: it reaches every reader.

use crate::io::csv::{TrajectoryReadOptions, WrenchReadOptions, parse_trajectory, parse_wrench};
use crate::model::{Model, UrdfOptions, from_urdf_str};
use std::path::Path;
use std::sync::OnceLock;

/// A fuzz target's entry point: any bytes in, nothing out (a panic is the failure).
pub type Entry = fn(&[u8]);

/// Every target: its name (the fuzz target's and the corpus directory's) and its entry point.
pub const TARGETS: [(&str, Entry); 18] = [
    ("c3d_parse", c3d),
    ("urdf", urdf),
    ("trajectory_csv", trajectory_csv),
    ("wrench_csv", wrench_csv),
    ("recording_csv", recording_csv),
    ("manifest", manifest),
    ("session_manifest", session_manifest),
    ("trials_manifest", trials_manifest),
    ("batch_manifest", batch_manifest),
    ("imu_csv", imu_csv),
    ("sensor_placements", sensor_placements),
    ("opensim_storage", opensim_storage),
    ("coordinate_map", coordinate_map),
    ("database_file", database_file),
    ("urdf_structured", urdf_structured),
    ("csv_structured", csv_structured),
    ("osim", osim),
    ("external_loads", external_loads),
];

mod structured;

/// A URDF document generated from the bytes (`fuzzing::structured`: trees with bad values, cycles, missing parents)
/// through [`urdf`].
pub fn urdf_structured(data: &[u8]) {
    urdf(structured::urdf_document(data).as_bytes());
}

/// A trajectory (builtin:human's columns) or wrench CSV generated from the bytes (`fuzzing::structured`: headers the
/// readers expect, bad values and times) through [`trajectory_csv`] or [`wrench_csv`].
pub fn csv_structured(data: &[u8]) {
    let (trajectory, document) = structured::csv_document(data);
    if trajectory { trajectory_csv(document.as_bytes()) } else { wrench_csv(document.as_bytes()) }
}

/// The generated document of a structured target, for reading what an input means (`None` for a plain target).
pub fn structured_document(target: &str, data: &[u8]) -> Option<String> {
    match target {
        "urdf_structured" => Some(structured::urdf_document(data)),
        "csv_structured" => Some(structured::csv_document(data).1),
        _ => None,
    }
}

fn text(data: &[u8]) -> std::borrow::Cow<'_, str> {
    String::from_utf8_lossy(data)
}

/// A small floating-base model for the trajectory readers (built once).
fn model() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(|| Model::load("builtin:human", &UrdfOptions::default()).expect("builtin:human loads"))
}

/// A C3D file: parsed; then its info, plates and (for files of a sane size) the plates' CSV.
pub fn c3d(data: &[u8]) {
    if let Ok(c) = crate::io::c3d::C3d::parse(data, "fuzz.c3d") {
        let _ = c.info_json();
        let _ = c.force_plates();
        if c.analog().samples() < 100_000 {
            let _ = c.plates_csv();
        }
    }
}

/// A URDF document, fixed and floating base; a model that loads gets its parameter layout and base parameters.
pub fn urdf(data: &[u8]) {
    let t = text(data);
    for floating_base in [false, true] {
        if let Ok(m) = from_urdf_str(&t, "fuzz.urdf", &UrdfOptions { floating_base, ..Default::default() })
            && let Ok(layout) = crate::dynamics::ParameterLayout::new(&m)
        {
            let _ = layout.model_parameters(&m);
            // Base parameters cost O(nv³) per sample (0.45 s at nv = 42, release): not the reader's work. A
            // libFuzzer timeout on a valid 36-joint tree (fuzz/corpus/urdf/slow_tree36_base_parameters.urdf) was
            // that step; above 24 DOF the reader alone is fuzzed.
            if m.nv() <= 24 {
                let _ = crate::dynamics::base_parameters(&m, &layout, &crate::dynamics::GRAVITY, &Default::default());
            }
        }
    }
}

/// A trajectory CSV of builtin:human (derivatives read or differentiated).
pub fn trajectory_csv(data: &[u8]) {
    let _ = parse_trajectory(&text(data), "fuzz.csv", model(), &TrajectoryReadOptions::default());
    let lenient = TrajectoryReadOptions { ignore_extra_columns: true, ..Default::default() };
    let _ = parse_trajectory(&text(data), "fuzz.csv", model(), &lenient);
}

/// A wrench CSV; one that parses is checked as every consumer checks it.
pub fn wrench_csv(data: &[u8]) {
    for ignore_extra_columns in [false, true] {
        if let Ok(w) =
            parse_wrench(&text(data), "fuzz.csv", &WrenchReadOptions { ignore_extra_columns, ..Default::default() })
        {
            let _ = w.check();
        }
    }
}

/// A recording CSV (`time, <channel>…`), all channels and the six wrench channels.
pub fn recording_csv(data: &[u8]) {
    let t = text(data);
    if let Ok(r) = crate::recognition::preprocess::parse_recording(&t, "fuzz.csv", None) {
        let _ = r.sample_rate();
    }
    let six: Vec<String> = crate::method::WRENCH_CHANNELS.iter().map(|s| s.to_string()).collect();
    let _ = crate::recognition::preprocess::parse_recording(&t, "fuzz.csv", Some(&six));
}

/// A database or query manifest, with and without the labels required.
pub fn manifest(data: &[u8]) {
    let t = text(data);
    for labels in [false, true] {
        let _ = crate::recognition::build::parse_manifest(&t, "fuzz.csv", Path::new(""), labels);
    }
}

/// A session manifest (`path[, imu_dir]`).
pub fn session_manifest(data: &[u8]) {
    let _ = crate::method::parse_session_manifest(&text(data), Path::new("fuzz/session.csv"));
}

/// A trials manifest of `dynid identify --trials` and Python's `dynid.identify` (`trajectory, wrench[, weight]`).
pub fn trials_manifest(data: &[u8]) {
    let _ = crate::method::session::parse_trials_manifest(&text(data), Path::new("fuzz/trials.csv"));
}

/// A subjects manifest of `dynid batch`.
pub fn batch_manifest(data: &[u8]) {
    let _ = crate::method::batch::parse_batch_manifest(&text(data), Path::new("fuzz/subjects.csv"));
}

/// An IMU recording CSV.
pub fn imu_csv(data: &[u8]) {
    if let Ok(r) = crate::imu::csv::parse_imu_csv(&text(data), "fuzz.csv", &Default::default()) {
        let _ = r.sample_period();
    }
}

/// A sensor placement CSV (`name, frame, qw…qz, x, y, z`); placements that parse are checked against
/// builtin:human's frames, as the IMU commands do.
pub fn sensor_placements(data: &[u8]) {
    if let Ok(p) = crate::imu::body::parse_sensor_placements(&text(data), "fuzz.csv") {
        for s in &p {
            let _ = model().frame_id(&s.frame);
        }
    }
}

/// An OpenSim storage file: the table, then as ground reactions and as builtin:human's coordinates.
pub fn opensim_storage(data: &[u8]) {
    use crate::io::opensim::{UpAxis, coordinates_to_trajectory, grf_to_wrench, parse_storage};
    if let Ok(t) = parse_storage(&text(data), "fuzz.mot") {
        let _ = grf_to_wrench(&t, "fuzz.mot", UpAxis::Y);
        let _ = coordinates_to_trajectory(&t, "fuzz.mot", model(), None, UpAxis::Y, &Default::default());
    }
}

/// An OpenSim model (`.osim`); one that loads gets its parameter layout, a random motion's regressor and root
/// residuals, and its inertials written back.
pub fn osim(data: &[u8]) {
    use crate::model::osim::{osim_with_inertias, parse_osim};
    let Ok(o) = parse_osim(text(data).into_owned(), "fuzz.osim") else { return };
    let m = &o.model;
    if let Ok(layout) = crate::dynamics::ParameterLayout::new(m)
        && m.nv() <= 48
    {
        let traj = crate::dynamics::base::random_trajectory(m, 2, 1);
        let _ = crate::dynamics::stack_base_regressor(m, &layout, &traj, &o.gravity, 1);
        if m.floating_base_dofs().is_some() {
            let (q, _, _) = traj.sample(0);
            let _ = crate::dynamics::residuals::root_generalized_forces(m, q, &[1.0; 6]);
        }
    }
    let inertias: Vec<_> = m.bodies().iter().map(|b| b.inertia).collect();
    let _ = osim_with_inertias(&o, &inertias);
}

/// An OpenSim ExternalLoads XML.
pub fn external_loads(data: &[u8]) {
    let _ = crate::io::opensim::parse_external_loads(&text(data), "fuzz.xml");
}

/// An OpenSim coordinate map CSV.
pub fn coordinate_map(data: &[u8]) {
    let _ = crate::io::opensim::parse_coordinate_map(&text(data), "fuzz.csv");
}

/// A motion database file (written to a scratch file, since the reader maps a file): opened with and without
/// the checksum, and when it opens, every motion, repetition, reference and tuning read.
pub fn database_file(data: &[u8]) {
    use crate::recognition::database::{Database, OpenOptions};
    static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();
    let dir = DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("dynid-fuzz-db-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&d);
        d
    });
    let path = dir.join(format!("{:?}.db", std::thread::current().id()).replace(['(', ')'], ""));
    if std::fs::write(&path, data).is_err() {
        return;
    }
    for verify_checksum in [true, false] {
        if let Ok(db) = Database::open_with(&path, OpenOptions { verify_checksum }) {
            for m in db.motions() {
                for r in 0..m.n_repetitions {
                    let _ = m.repetition(r).iter().sum::<f32>();
                }
                if let Some(r) = m.reference {
                    let _ = r.to_matrix();
                }
            }
            let _ = crate::recognition::tune::Tuning::from_database(&db);
            let _ = crate::recognition::recognize::database_preprocessing(&db);
        }
    }
    let _ = std::fs::remove_file(&path);
}
