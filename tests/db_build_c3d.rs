//! `dynid db build` from C3D entries: the synthetic lab's plates written as C3D (`sim lab --c3d`) give a motion
//! database that recognises like the one built from the lab's `wrench.csv`, and bad C3D entries fail naming the
//! file.

use std::path::{Path, PathBuf};
use std::process::Output;

fn dynid(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_dynid")).args(args).output().expect("run dynid")
}

fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dynid-dbc3d-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn lab(dir: &Path, subject: &str, repetitions: &str, seed: &str) {
    ok(dynid(&[
        "sim",
        "lab",
        "--series",
        "warmup",
        "--subject",
        subject,
        "--repetitions",
        repetitions,
        "--seed",
        seed,
        "--no-imu",
        "--c3d",
        "-q",
        "--out",
        s(dir),
    ]));
}

/// `recognize --queries … --json` → (query, recognised motion, criterion %) per query.
fn recognise(db: &Path, queries: &Path) -> Vec<(String, String, f64)> {
    let o = ok(dynid(&["recognize", "--db", s(db), "--queries", s(queries), "--series", "warmup", "--json"]));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["query"].as_str().unwrap().to_string(),
                r["recognised"]["motion"].as_str().unwrap().to_string(),
                r["recognised"]["criterion_percent"].as_f64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn a_database_from_c3d_entries_recognises_like_one_from_wrench_csv() {
    let root = tmp("same");
    let (s1, s2) = (root.join("lab_s1"), root.join("lab_s2"));
    lab(&s1, "S1", "3", "1");
    lab(&s2, "S2", "2", "2");
    let manifest = s1.join("manifest.csv");

    // Three databases: wrench.csv (200 Hz), the directories' plates.c3d (--lab-file), and a manifest whose paths
    // are the .c3d files themselves. The C3D plates are 1 kHz: --rate 200 resamples them to the CSV's rate.
    let db_csv = root.join("csv.db");
    ok(dynid(&["db", "build", "--manifest", s(&manifest), "--out", s(&db_csv), "-q"]));
    let db_lab = root.join("lab_c3d.db");
    ok(dynid(&[
        "db",
        "build",
        "--manifest",
        s(&manifest),
        "--lab-file",
        "plates.c3d",
        "--rate",
        "200",
        "--out",
        s(&db_lab),
        "-q",
    ]));
    let text = std::fs::read_to_string(&manifest).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let path_col = header.split(',').position(|c| c.trim() == "path").unwrap();
    let mut c3d_manifest = format!("{header}\n");
    for line in lines {
        let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
        cells[path_col] = format!("{}/plates.c3d", cells[path_col]);
        c3d_manifest.push_str(&cells.join(","));
        c3d_manifest.push('\n');
    }
    let c3d_manifest_path = s1.join("manifest_c3d.csv");
    std::fs::write(&c3d_manifest_path, c3d_manifest).unwrap();
    let db_files = root.join("files_c3d.db");
    ok(dynid(&["db", "build", "--manifest", s(&c3d_manifest_path), "--rate", "200", "--out", s(&db_files), "-q"]));

    // Same shape: motions, repetitions, channels, rate.
    let info = |db: &Path| -> serde_json::Value {
        serde_json::from_slice(&ok(dynid(&["db", "info", s(db), "--json"])).stdout).unwrap()
    };
    let (a, b, c) = (info(&db_csv), info(&db_lab), info(&db_files));
    for other in [&b, &c] {
        for key in ["channels", "sample_rate_hz", "n_motions", "n_repetitions"] {
            assert_eq!(a[key], other[key], "{key}");
        }
    }

    // Same answers on S2's queries (wrench.csv) and on S1's own repetitions. The C3D wrench is the 1 kHz plate
    // signal band-limited by the FFT resampling, the CSV's the same signal point-sampled at 200 Hz: they differ
    // by the plate noise above 100 Hz, so criteria agree to a few percent, not bit for bit.
    let mut worst: f64 = 0.0;
    for queries in [s2.join("manifest.csv"), manifest.clone()] {
        let reference = recognise(&db_csv, &queries);
        for db in [&db_lab, &db_files] {
            let got = recognise(db, &queries);
            assert_eq!(got.len(), reference.len());
            for (r, g) in reference.iter().zip(&got) {
                assert_eq!(r.0, g.0);
                assert_eq!(r.1, g.1, "query {}: recognised {} (wrench.csv) vs {} (C3D)", r.0, r.1, g.1);
                worst = worst.max((r.2 - g.2).abs());
            }
        }
    }
    eprintln!("largest criterion difference, C3D vs wrench.csv databases: {worst:.3} percentage points");
    assert!(worst < 3.0, "criteria differ by up to {worst} percentage points");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn bad_c3d_entries_fail_naming_the_file() {
    let root = tmp("bad");
    let garbage = root.join("broken.c3d");
    std::fs::write(&garbage, b"this is not a C3D file").unwrap();
    // A valid C3D file without force plates: no ground wrench.
    let no_plates = root.join("no_plates.c3d");
    let write = dynid::io::c3d::C3dWrite {
        point_rate_hz: 100.0,
        analog_samples_per_frame: 1,
        frames: 10,
        point_labels: Vec::new(),
        points: Vec::new(),
        analog_labels: vec!["emg".into()],
        analog_units: vec!["V".into()],
        analog: (0..10).map(f64::from).collect(),
        plates: Vec::new(),
        processor: dynid::io::c3d::Processor::Intel,
    };
    dynid::io::c3d::write_c3d(&no_plates, &write).unwrap();
    for (file, field) in [(&garbage, "C3D"), (&no_plates, "FORCE_PLATFORM")] {
        let manifest = root.join("manifest.csv");
        std::fs::write(&manifest, format!("path,series,motion\n{},s,M1\n", file.file_name().unwrap().to_str().unwrap()))
            .unwrap();
        let o = dynid(&["db", "build", "--manifest", s(&manifest), "--out", s(&root.join("x.db"))]);
        assert_eq!(o.status.code(), Some(1));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(s(file)), "{err}");
        assert!(err.contains(field), "{err}");
        assert!(!root.join("x.db").exists());
    }
    // A channel a C3D file does not have.
    let o = dynid(&[
        "db",
        "build",
        "--manifest",
        s(&root.join("manifest.csv")),
        "--channels",
        "plate1_fz",
        "--out",
        s(&root.join("x.db")),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let _ = std::fs::remove_dir_all(&root);
}
