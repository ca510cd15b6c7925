//! `dynid c3d info` and `dynid c3d plates` on a shared sample file, and a bad file.
#![allow(clippy::needless_range_loop)]

use std::path::PathBuf;
use std::process::Command;

fn sample(name: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/c3d").join(name);
    if p.exists() {
        return Some(p);
    }
    assert_ne!(std::env::var("DYNID_REQUIRE_DATA").as_deref(), Ok("1"), "{} is missing", p.display());
    println!("SKIP: {} does not exist", p.display());
    None
}

fn dynid(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dynid")).args(args).output().unwrap()
}

#[test]
fn info_and_plates_of_a_type4_file() {
    let Some(file) = sample("sample10_TYPE-4.C3D") else { return };
    let o = dynid(&["c3d", "info", file.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(info["plates"][0]["type"], 4);
    assert_eq!(info["analog"]["rate_hz"], 1200.0);
    let o = dynid(&["c3d", "info", file.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("plate 1: type 4"));

    let out = std::env::temp_dir().join(format!("dynid-c3d-cli-{}.csv", std::process::id()));
    let o = dynid(&["c3d", "plates", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time,plate1_fx,plate1_fy,plate1_fz,plate1_mx,plate1_my,plate1_mz,plate1_copx,plate1_copy,plate1_copz"
    );
    assert_eq!(lines.count(), 3980);
    // The peak |Fz| the plate measured: 390.5 N for this TYPE-4 description, as ezc3d reads it.
    let peak =
        text.lines().skip(1).map(|l| l.split(',').nth(3).unwrap().parse::<f64>().unwrap().abs()).fold(0.0, f64::max);
    assert!((peak - 390.48).abs() < 0.1, "peak |Fz| {peak}");
    let _ = std::fs::remove_file(&out);
}

#[test]
fn a_file_that_is_not_c3d_is_an_error_naming_it() {
    let bad = std::env::temp_dir().join(format!("dynid-not-c3d-{}.c3d", std::process::id()));
    std::fs::write(&bad, b"this is not a c3d file at all, just text").unwrap();
    let o = dynid(&["c3d", "info", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains(bad.file_name().unwrap().to_str().unwrap()), "{e}");
    let _ = std::fs::remove_file(&bad);
}

#[test]
fn ground_wrench_of_written_plates_is_minus_the_sum_about_the_lab_origin() {
    use dynid::io::c3d::{C3d, C3dWrite, Processor, WrenchOptions, WritePlate, to_c3d_bytes};
    // Two plates with their axes along the lab's (corner 1 in +x +y, then around), sensors 40 mm below the
    // surface centres.
    let plate = |cx: f64, cy: f64, seed: f64| {
        let (a, b) = (0.25, 0.3);
        WritePlate {
            corners: [[cx + a, cy + b, 0.0], [cx - a, cy + b, 0.0], [cx - a, cy - b, 0.0], [cx + a, cy - b, 0.0]],
            origin: [0.0, 0.0, -0.04],
            wrench: (0..50)
                .map(|i| {
                    let t = i as f64 * 0.1 + seed;
                    [10.0 * t.sin(), 5.0 * t.cos(), 400.0 + 50.0 * t.sin(), 3.0 * t.cos(), -4.0 * t.sin(), 0.5 * t]
                })
                .collect(),
        }
    };
    let plates = vec![plate(0.3, 0.1, 0.0), plate(-0.3, 0.2, 1.0)];
    let w = C3dWrite {
        point_rate_hz: 100.0,
        analog_samples_per_frame: 5,
        frames: 10,
        first_frame: 1,
        point_labels: vec![],
        points: vec![],
        analog_labels: vec![],
        analog_units: vec![],
        analog: vec![],
        plates: plates.clone(),
        processor: Processor::Intel,
    };
    let c = C3d::parse(&to_c3d_bytes(&w).unwrap(), "written.c3d").unwrap();
    let g = c.ground_wrench(&WrenchOptions::default()).unwrap();
    assert_eq!(g.len(), 50);
    for i in 0..50 {
        let mut expected = [0.0; 6];
        for p in &plates {
            let centre = [(p.corners[0][0] + p.corners[2][0]) / 2.0, (p.corners[0][1] + p.corners[2][1]) / 2.0, 0.0];
            let s = [centre[0] - p.origin[0], centre[1] - p.origin[1], centre[2] - p.origin[2]];
            let f = [p.wrench[i][0], p.wrench[i][1], p.wrench[i][2]];
            let m = [p.wrench[i][3], p.wrench[i][4], p.wrench[i][5]];
            let sxf = [s[1] * f[2] - s[2] * f[1], s[2] * f[0] - s[0] * f[2], s[0] * f[1] - s[1] * f[0]];
            for j in 0..3 {
                expected[j] -= f[j];
                expected[3 + j] -= m[j] + sxf[j];
            }
        }
        for j in 0..6 {
            // The writer stores plate channels as f32 (moments in N·mm).
            assert!(
                (g.values[i][j] - expected[j]).abs() < 1e-3 * (1.0 + expected[j].abs()),
                "sample {i} channel {j}: {} vs {}",
                g.values[i][j],
                expected[j]
            );
        }
    }
    assert!((g.time[1] - g.time[0] - 1.0 / 500.0).abs() < 1e-12);
}

#[test]
fn synthetic_plates_exported_to_c3d_give_back_the_labs_ground_wrench() {
    use dynid::io::c3d::{C3d, WrenchOptions};
    let dir = std::env::temp_dir().join(format!("dynid-c3d-lab-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = dynid(&[
        "sim",
        "lab",
        "--series",
        "warmup",
        "--subject",
        "S3",
        "--repetitions",
        "1",
        "--no-imu",
        "--c3d",
        "--seed",
        "4",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let motion = dir.join("S3/warmup/rep01/M2");
    let c = C3d::read(motion.join("plates.c3d")).unwrap();
    let g = c.ground_wrench(&WrenchOptions::default()).unwrap();
    let plates_start: f64 = std::fs::read_to_string(motion.join("plates.csv"))
        .unwrap()
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // The C3D is on the take's clock, as wrench.csv: it starts at the first 100 Hz frame of the cut.
    let first = (plates_start * 100.0 - 1e-9).ceil() / 100.0;
    assert!((g.time[0] - first).abs() < 1e-9, "C3D starts at {} s, expected {first} s", g.time[0]);
    let wrench = dynid::io::csv::read_wrench(&motion.join("wrench.csv"), &Default::default()).unwrap();
    let mut compared = 0;
    for (t, w) in wrench.time.iter().zip(&wrench.values) {
        let j = (t - g.time[0]) * 1000.0;
        if j < -1e-6 || j.round() as usize >= g.len() {
            continue;
        }
        let j = j.round() as usize;
        for k in 0..6 {
            assert!(
                (g.values[j][k] - w[k]).abs() < 2e-3 * (1.0 + w[k].abs()),
                "t {t} channel {k}: C3D {} vs lab {}",
                g.values[j][k],
                w[k]
            );
        }
        compared += 1;
    }
    assert!(compared > 500, "{compared}");
    let _ = std::fs::remove_dir_all(&dir);
}
