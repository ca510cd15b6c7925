//! What dynid reports about unseen trials, on the synthetic lab (issue "What dynid says about an unseen trial must
//! be the model's error"): S2 (seed 2) and S3 (seed 3), their own motion capture (positions only, the lab's mocap
//! and plate errors), rep 1 of the 26 motions identified as one session, rep 2 predicted on dynid's prediction
//! path (`dynid identify --validate-trials`) beside the tables. Against the truth, known here:
//! - the tables' figure beyond the measurement's floor (estimated from the unseen data, no truth used) is their
//!   own error — the RMS of `Y(q_true)(Φ − Φ_true)` on the true kinematics — within 20 % of it or of the floor,
//!   whichever is larger, on every channel;
//! - with each trial's mean removed on both sides (the offset-free figures), both bodies' figures beyond the floor
//!   are their errors within 20 % (of the floor, for the identified body, whose error is far below it);
//! - the raw figure of the identified body cannot resolve a constant error of its own smaller than the unseen
//!   trials' mean plate offset (the lab's: 1 N per trial and channel, and a drift of 2 N): on S3's fz the
//!   identified mass is 0.06 kg off (0.63 N) and the figure beyond the floor 0 (printed, not asserted);
//! - the identified body's figure is no worse than the tables' on any channel;
//! - the earlier path (kinematics smoothed, the wrench unfiltered) reports at least 1.25× more on every channel:
//!   the plates' noise, which the parallel filter takes out.

use dynid::dynamics::ParameterLayout;
use dynid::dynamics::prediction::{PooledFigures, predict_unseen};
use dynid::dynamics::session::{Cutoff, SessionTrial, identify_session};
use dynid::io::csv::{self, TrajectoryFile, WrenchSeries};
use dynid::method::session::{SessionSettings, prediction_parameters, prior_for};
use dynid::method::unseen::{beyond_floor, measurement_floor};
use dynid::model::Model;
use dynid::sim::lab::{LabConfig, record_lab};
use dynid::sim::subject::SubjectProfile;
use std::path::Path;

const SERIES: [&str; 3] = ["taisou1", "taisou2", "warmup"];

type Trial = (String, TrajectoryFile, WrenchSeries, TrajectoryFile);

fn read(dir: &Path, rep: u32, model: &Model) -> Vec<Trial> {
    let entries = dynid::recognition::build::read_manifest(&dir.join("manifest.csv"), true).unwrap();
    entries
        .iter()
        .filter(|e| e.repetition == Some(rep))
        .map(|e| {
            let f = csv::read_trajectory(&e.path.join("mocap.csv"), model, &Default::default()).unwrap();
            let w = csv::read_wrench(&e.path.join("wrench.csv"), &Default::default()).unwrap();
            let t = csv::read_trajectory(&e.path.join("truth.csv"), model, &Default::default()).unwrap();
            (e.path.display().to_string(), f, w, t)
        })
        .collect()
}

fn check(subject: &str, seed: u64, spec: &str) {
    let root = std::env::temp_dir().join(format!("dynid-unseen-{subject}-{}", std::process::id()));
    let mut c =
        LabConfig::new(SERIES.iter().map(|s| s.to_string()).collect(), SubjectProfile::builtin(subject).unwrap(), seed);
    c.repetitions = 2;
    c.imu_errors = None;
    // White-noise motion capture, as these figures were measured (with soft tissue the identified body's error
    // is the artefact's, which the floor, fitted to the same kinematics, does not see: docs/identification.md,
    // "What the sensors are worth").
    c.set_mocap_errors(dynid::sim::grade::MocapErrors::White);
    record_lab(&c, &root, &mut |_, _| {}).unwrap();
    let model = Model::load(spec, &Default::default()).unwrap();
    let truth_model = Model::load(root.join(format!("{subject}.urdf")).to_str().unwrap(), &Default::default()).unwrap();
    let truth = ParameterLayout::new(&truth_model).unwrap().model_parameters(&truth_model);
    let (tables, _) = prior_for(&model, spec, None).unwrap();
    let tables = tables.unwrap();
    let options = SessionSettings::default().options(&model, spec, Some(&tables)).unwrap();
    let (rep1, rep2) = (read(&root, 1, &model), read(&root, 2, &model));
    let session = |trials: &[Trial]| -> Vec<(String, TrajectoryFile, WrenchSeries)> {
        trials.iter().map(|(n, f, w, _)| (n.clone(), f.clone(), w.clone())).collect()
    };
    let fit_data = session(&rep1);
    let fit_trials: Vec<SessionTrial> =
        fit_data.iter().map(|(n, f, w)| SessionTrial { name: n, trajectory: f, wrench: w, weight: 1.0 }).collect();
    let result = identify_session(&model, &fit_trials, &options).unwrap();
    let phi = prediction_parameters(&result);
    let unseen_data = session(&rep2);
    let unseen: Vec<SessionTrial> =
        unseen_data.iter().map(|(n, f, w)| SessionTrial { name: n, trajectory: f, wrench: w, weight: 1.0 }).collect();
    let pooled = |o: &dynid::dynamics::session::SessionOptions| {
        let p: Vec<_> = unseen
            .iter()
            .map(|t| predict_unseen(&model, &phi, Some(&tables), t.name, t.trajectory, t.wrench, o).unwrap())
            .collect();
        PooledFigures::pool(&p).unwrap()
    };
    let figures = pooled(&options);
    let floor = measurement_floor(&model, &unseen, &options).unwrap();
    let mut earlier = options.clone();
    earlier.regressor_cutoff = Cutoff::Off;
    let earlier = pooled(&earlier);
    let truth_kinematics: Vec<_> = rep2.iter().map(|(_, _, _, t)| t.trajectory.clone()).collect();
    let g = dynid::dynamics::GRAVITY;
    let true_identified = dynid::sim::score::unseen_wrench_rms(&model, &phi, &truth, &truth_kinematics, &g).unwrap();
    let true_tables = dynid::sim::score::unseen_wrench_rms(&model, &tables, &truth, &truth_kinematics, &g).unwrap();
    let of_identified =
        dynid::sim::score::unseen_wrench_rms_offset_free(&model, &phi, &truth, &truth_kinematics, &g).unwrap();
    let of_tables =
        dynid::sim::score::unseen_wrench_rms_offset_free(&model, &tables, &truth, &truth_kinematics, &g).unwrap();
    let baseline = figures.baseline.as_ref().unwrap();
    let of_beyond = dynid::method::unseen::beyond_floor_offset_free(&figures.identified, &floor);
    let of_beyond_tables = dynid::method::unseen::beyond_floor_offset_free(baseline, &floor);
    let (beyond_identified, beyond_tables) =
        (beyond_floor(&figures.identified, &floor), beyond_floor(baseline, &floor));
    for c in 0..6 {
        let name = floor.raw[c].name;
        println!(
            "{subject} {name}: identified RMS {:.3} (beyond the floor {:.3}; true {:.3}), tables {:.3} ({:.3}; true {:.3}), \
             floor {:.3}; the earlier path {:.3} / tables {:.3}; offset-free: identified beyond {:.3} (true {:.3}), tables {:.3} ({:.3}), floor {:.3}",
            figures.identified.raw[c].rms,
            beyond_identified[c],
            true_identified[c],
            baseline.raw[c].rms,
            beyond_tables[c],
            true_tables[c],
            floor.raw[c].rms,
            earlier.identified.raw[c].rms,
            earlier.baseline.as_ref().unwrap().raw[c].rms,
            of_beyond[c],
            of_identified[c],
            of_beyond_tables[c],
            of_tables[c],
            floor.offset_free[c].rms,
        );
        let (f, fo) = (floor.raw[c].rms, floor.offset_free[c].rms);
        // The tables' error is of the floor's order: their figure beyond it is that error.
        assert!(
            (beyond_tables[c] - true_tables[c]).abs() <= 0.2 * true_tables[c].max(f),
            "{subject} {name}: tables {} against {}",
            beyond_tables[c],
            true_tables[c]
        );
        // Each trial's mean removed from both sides (what an unseen trial's plate offset hides): both bodies.
        assert!(
            (of_beyond_tables[c] - of_tables[c]).abs() <= 0.2 * of_tables[c].max(0.2 * fo),
            "{subject} {name}: tables offset-free {} against {}",
            of_beyond_tables[c],
            of_tables[c]
        );
        assert!(
            (of_beyond[c] - of_identified[c]).abs() <= 0.2 * of_identified[c].max(fo),
            "{subject} {name}: identified offset-free {} against {}",
            of_beyond[c],
            of_identified[c]
        );
        // The parallel filter takes out what the earlier path reported: the plates' noise above the movement.
        assert!(
            figures.identified.raw[c].rms < 0.8 * earlier.identified.raw[c].rms,
            "{subject} {name}: {} on the prediction path against {} without the parallel filter",
            figures.identified.raw[c].rms,
            earlier.identified.raw[c].rms
        );
        assert!(
            figures.identified.raw[c].rms <= 1.02 * baseline.raw[c].rms,
            "{subject} {name}: identified {} against the tables' {}",
            figures.identified.raw[c].rms,
            baseline.raw[c].rms
        );
    }
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn s2_unseen_figures_are_the_parameters_error() {
    check("S2", 2, "builtin:human:mass=58,height=1.63,sex=female");
}

#[test]
fn s3_unseen_figures_are_the_parameters_error() {
    check("S3", 3, "builtin:human:mass=75,height=1.8,sex=male");
}
