//! The synthetic lab's ablation switches, end to end through `dynid sim lab`: with `--plate-errors none` each
//! motion's wrench.csv is the true dynamics of truth.csv's motion, with `--mocap-errors none` mocap.csv's
//! positions are truth.csv's; with the defaults the errors have their stated sizes; switching one error source off
//! changes nothing else a seed draws; truth.json says which errors were on; an unknown value is a usage error.
//!
//! Each lab is one take (S3, `warmup`, 1 repetition, no IMUs: 6 motions, about a second to record).
#![allow(clippy::needless_range_loop)]

use std::path::{Path, PathBuf};
use std::process::Output;

fn dynid(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_dynid")).args(args).output().expect("run dynid")
}

/// Records the small lab into a fresh temporary directory with `extra` flags.
fn lab(name: &str, extra: &[&str]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dynid-ablation-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().unwrap().to_string();
    let mut args =
        vec!["sim", "lab", "--series", "warmup", "--subject", "S3", "--repetitions", "1", "--no-imu", "--seed", "4"];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", &out, "-q"]);
    let o = dynid(&args);
    assert!(o.status.success(), "dynid {args:?}: {:?}\n{}", o.status.code(), String::from_utf8_lossy(&o.stderr));
    dir
}

/// The motions' directories, from the manifest.
fn motions(dir: &Path) -> Vec<PathBuf> {
    let manifest = std::fs::read_to_string(dir.join("manifest.csv")).unwrap();
    let rows: Vec<PathBuf> = manifest.lines().skip(1).map(|r| dir.join(r.split(',').next().unwrap())).collect();
    assert_eq!(rows.len(), 6);
    rows
}

/// A CSV file's header and rows of numbers.
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect()).collect();
    (header, rows)
}

/// mocap.csv's columns (time, then positions) taken from truth.csv, by name.
fn truth_positions(entry: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let (mocap_header, _) = csv(&entry.join("mocap.csv"));
    let (header, rows) = csv(&entry.join("truth.csv"));
    let idx: Vec<usize> = mocap_header.iter().map(|c| header.iter().position(|h| h == c).unwrap()).collect();
    (mocap_header, rows.iter().map(|r| idx.iter().map(|&i| r[i]).collect()).collect())
}

fn truth_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap()
}

fn std_dev(x: &[f64]) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

fn same_bytes(a: &Path, b: &Path) -> bool {
    std::fs::read(a).unwrap() == std::fs::read(b).unwrap()
}

#[test]
fn without_plate_errors_the_wrench_is_the_true_dynamics_and_the_default_plates_err_by_their_noise() {
    let exact = lab("plates-none", &["--plate-errors", "none"]);
    let noisy = lab("plates-lab", &[]);
    let t = truth_json(&exact);
    assert_eq!(t["measurement_errors"], serde_json::json!({"plates": "none", "mocap": "lab"}));
    assert_eq!(t["noise"]["plates"]["force_std_n"], 0.0);
    let t = truth_json(&noisy);
    assert_eq!(t["measurement_errors"], serde_json::json!({"plates": "lab", "mocap": "lab"}));
    assert_eq!(t["noise"]["plates"]["force_std_n"], 2.0);
    // Only the plates changed: the cuts, the truth and the motion capture are those of the same seed.
    assert_eq!(truth_json(&exact)["entries"], t["entries"]);

    let m = dynid::model::from_urdf_file(&exact.join("S3.urdf"), &Default::default()).unwrap();
    let mut diffs: [Vec<f64>; 3] = Default::default();
    for (entry, noisy_entry) in motions(&exact).iter().zip(motions(&noisy)) {
        for f in ["truth.csv", "mocap.csv"] {
            assert!(same_bytes(&entry.join(f), &noisy_entry.join(f)), "{} differs", noisy_entry.join(f).display());
        }
        assert!(!same_bytes(&entry.join("plates.csv"), &noisy_entry.join("plates.csv")));
        let traj = dynid::io::csv::read_trajectory(&entry.join("truth.csv"), &m, &Default::default()).unwrap();
        let w = dynid::io::csv::read_wrench(&entry.join("wrench.csv"), &Default::default()).unwrap();
        dynid::io::csv::check_same_times(&traj.trajectory.time, &w.time, "truth", "wrench").unwrap();
        assert!(w.len() > 100);
        for i in 0..w.len() {
            let (q, v, a) = traj.trajectory.sample(i);
            let ne = dynid::dynamics::external_wrench(&m, q, v, a, &dynid::dynamics::GRAVITY).unwrap();
            let scale = ne.iter().fold(1.0f64, |s, x| s.max(x.abs()));
            for c in 0..6 {
                assert!(
                    (ne[c] - w.values[i][c]).abs() <= 1e-9 * scale,
                    "{} sample {i} channel {c}: {} vs {}",
                    entry.display(),
                    ne[c],
                    w.values[i][c]
                );
            }
        }
        // The default plates' error on the total force: per world axis the sum of the two plates' 2 N white noise
        // (2·√2 N), plus offsets and drifts, which successive differences remove (the drift moves < 0.01 N in
        // 5 ms), so std(Δerror)/√2 is the white part.
        let wn = dynid::io::csv::read_wrench(&noisy_entry.join("wrench.csv"), &Default::default()).unwrap();
        assert_eq!(wn.time, w.time);
        for c in 0..3 {
            let err: Vec<f64> = (0..w.len()).map(|i| wn.values[i][c] - w.values[i][c]).collect();
            diffs[c].extend(err.windows(2).map(|p| p[1] - p[0]));
        }
    }
    for c in 0..3 {
        let white = std_dev(&diffs[c]) / 2f64.sqrt();
        let stated = 2.0 * 2f64.sqrt();
        assert!((white / stated - 1.0).abs() < 0.2, "force channel {c}: white noise {white} N vs {stated} N");
    }
    for d in [exact, noisy] {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn without_mocap_errors_mocap_reads_the_truth_and_nothing_else_a_seed_draws_changes() {
    let exact = lab("mocap-none", &["--mocap-errors", "none"]);
    // The white noise alone (`lab` adds the soft-tissue artefacts: tests/sim_grade.rs).
    let noisy = lab("mocap-white", &["--mocap-errors", "white", "--plate-errors", "lab"]);
    let t = truth_json(&exact);
    assert_eq!(t["measurement_errors"], serde_json::json!({"plates": "lab", "mocap": "none"}));
    assert_eq!((t["noise"]["mocap_joint_rad"].as_f64(), t["noise"]["mocap_base_m"].as_f64()), (Some(0.0), Some(0.0)));
    let tn = truth_json(&noisy);
    assert_eq!(tn["measurement_errors"], serde_json::json!({"plates": "lab", "mocap": "white"}));
    assert_eq!(tn["noise"]["mocap_joint_rad"].as_f64(), Some(0.2f64.to_radians()));
    assert_eq!(t["entries"], tn["entries"]);

    let (mut joint_err, mut base_err) = (Vec::new(), Vec::new());
    let mut per_angle: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for (entry, noisy_entry) in motions(&exact).iter().zip(motions(&noisy)) {
        // The same plates, wrench and truth with and without mocap errors.
        for f in ["plates.csv", "wrench.csv", "truth.csv"] {
            assert!(same_bytes(&entry.join(f), &noisy_entry.join(f)), "{} differs", entry.join(f).display());
        }
        let (header, truth) = truth_positions(entry);
        let (mocap_header, mocap) = csv(&entry.join("mocap.csv"));
        assert_eq!(header, mocap_header);
        assert_eq!(mocap, truth, "{}: mocap.csv without errors is truth.csv's positions", entry.display());
        let (_, noisy_mocap) = csv(&noisy_entry.join("mocap.csv"));
        assert_eq!(noisy_mocap.len(), truth.len());
        for (k, name) in header.iter().enumerate().skip(1) {
            let err: Vec<f64> = (0..truth.len()).map(|i| noisy_mocap[i][k] - truth[i][k]).collect();
            if name.starts_with("base_q") {
                assert!(err.iter().all(|e| *e == 0.0), "{name}: the base orientation has no noise");
            } else if name.starts_with("base_p") {
                base_err.extend(err);
            } else {
                per_angle.entry(name.clone()).or_default().extend(&err);
                joint_err.extend(err);
            }
        }
    }
    let (joint, base) = (std_dev(&joint_err), std_dev(&base_err));
    let (stated_joint, stated_base) = (0.2f64.to_radians(), 0.5e-3);
    assert!((joint / stated_joint - 1.0).abs() < 0.2, "joint-angle noise {joint} rad vs {stated_joint}");
    assert!((base / stated_base - 1.0).abs() < 0.2, "base noise {base} m vs {stated_base}");
    // Each angle on its own as well (over the six motions).
    assert_eq!(per_angle.len(), 30);
    for (name, err) in per_angle {
        let s = std_dev(&err);
        assert!((s / stated_joint - 1.0).abs() < 0.2, "{name}: {s} rad vs {stated_joint}");
    }
    for d in [exact, noisy] {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn an_unknown_error_setting_is_a_usage_error() {
    for (flag, values) in [("--plate-errors", "none, lab"), ("--mocap-errors", "none, white, lab")] {
        let out = std::env::temp_dir().join(format!("dynid-ablation-refused-{}", std::process::id()));
        let o = dynid(&["sim", "lab", "--series", "warmup", flag, "some", "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{flag} some");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("invalid value 'some'") && err.contains(flag), "{err}");
        assert!(err.contains(&format!("[possible values: {values}]")), "{err}");
        assert!(!out.exists(), "nothing recorded");
    }
}
