//! Orientation estimation (src/imu): golden vectors from independent references (`vqf` 2.1.2 from PyPI, numpy
//! implementations of Madgwick and Mahony; tests/golden/gen_orientation.py), physical identities (closed-form
//! rotation, static inclination, bias at rest), the file formats' errors, and the BROAD benchmark trial
//! 24_disturbed_tapping_A against the figures its authors published.

use dynid::Error;
use dynid::imu::csv::{ImuCsvOptions, orientation_csv, parse_imu_csv, write_orientation_csv};
use dynid::imu::madgwick::MadgwickParams;
use dynid::imu::mahony::MahonyParams;
use dynid::imu::orientation::{
    ImuRecording, OrientationMethod, OrientationOptions, estimate_orientation, initial_orientation, orientation_rmse,
};
use dynid::imu::vqf::{Vqf, VqfParams, offline_vqf, vqf_batch};
use serde_json::Value;
use std::io::Read;
use std::path::Path;

type V3 = [f64; 3];
type Q = [f64; 4];

fn golden(name: &str) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden").join(name);
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn rows<const N: usize>(v: &Value) -> Vec<[f64; N]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let r = r.as_array().unwrap();
            std::array::from_fn(|i| r[i].as_f64().unwrap())
        })
        .collect()
}

fn bools(v: &Value) -> Vec<bool> {
    v.as_array().unwrap().iter().map(|b| b.as_bool().unwrap()).collect()
}

/// Largest component difference after choosing the sign of `b` closest to `a` (q and −q are one rotation).
fn quat_diff(a: &Q, b: &Q) -> f64 {
    let dot: f64 = (0..4).map(|i| a[i] * b[i]).sum();
    let s = if dot < 0.0 { -1.0 } else { 1.0 };
    (0..4).map(|i| (a[i] - s * b[i]).abs()).fold(0.0, f64::max)
}

fn max_quat_diff(ours: &[Q], idx: &[usize], reference: &[Q]) -> f64 {
    idx.iter().zip(reference).map(|(&i, r)| quat_diff(&ours[i], r)).fold(0.0, f64::max)
}

/// Compares every filter with the golden file's references; returns the largest deviation seen per family.
fn check_golden(name: &str) {
    let g = golden(name);
    let ts = g["ts"].as_f64().unwrap();
    let (gyr, acc, mag) = (rows::<3>(&g["gyr"]), rows::<3>(&g["acc"]), rows::<3>(&g["mag"]));
    let idx: Vec<usize> = g["indices"].as_array().unwrap().iter().map(|i| i.as_u64().unwrap() as usize).collect();
    let n = gyr.len();
    let p = VqfParams::default();

    let rt = vqf_batch(&gyr, &acc, Some(&mag), ts, &p).unwrap();
    let off = offline_vqf(&gyr, &acc, Some(&mag), ts, &p).unwrap();
    let mut worst_vqf: f64 = 0.0;
    for (label, ours, key) in [
        ("vqf 6D", &rt.quat_6d, "vqf_6d"),
        ("vqf 9D", rt.quat_9d.as_ref().unwrap(), "vqf_9d"),
        ("offline vqf 6D", &off.quat_6d, "vqf_offline_6d"),
        ("offline vqf 9D", off.quat_9d.as_ref().unwrap(), "vqf_offline_9d"),
    ] {
        let d = max_quat_diff(ours, &idx, &rows::<4>(&g[key]));
        assert!(d < 1e-12, "{name}: {label} differs from vqf 2.1.2 by {d:e}");
        worst_vqf = worst_vqf.max(d);
    }
    for (label, ours, key) in [("vqf", &rt.bias, "vqf_bias"), ("offline vqf", &off.bias, "vqf_offline_bias")] {
        let reference = rows::<3>(&g[key]);
        for (&i, r) in idx.iter().zip(&reference) {
            let d = (0..3).map(|k| (ours[i][k] - r[k]).abs()).fold(0.0, f64::max);
            assert!(d < 1e-10, "{name}: {label} bias at sample {i} differs by {d:e} rad/s");
        }
    }
    for (label, ours, key) in [
        ("vqf rest", &rt.rest, "vqf_rest"),
        ("vqf mag_dist", &rt.mag_dist, "vqf_mag_dist"),
        ("offline vqf rest", &off.rest, "vqf_offline_rest"),
        ("offline vqf mag_dist", &off.mag_dist, "vqf_offline_mag_dist"),
    ] {
        let reference = bools(&g[key]);
        let ours: Vec<bool> = idx.iter().map(|&i| ours[i]).collect();
        assert_eq!(ours, reference, "{name}: {label}");
    }

    // Madgwick and Mahony from the numpy peers, started where the peers started.
    let init6: Q = rows::<4>(&Value::Array(vec![g["initial_6d"].clone()]))[0];
    let init9: Q = rows::<4>(&Value::Array(vec![g["initial_9d"].clone()]))[0];
    assert!(quat_diff(&initial_orientation(&acc[0], None), &init6) < 1e-12);
    assert!(quat_diff(&initial_orientation(&acc[0], Some(&mag[0])), &init9) < 1e-12);
    let time: Vec<f64> = (0..n).map(|i| i as f64 * ts).collect();
    let rec = ImuRecording { time, gyro: gyr.clone(), acc: acc.clone(), mag: Some(mag.clone()) };
    let beta = g["madgwick_beta"].as_f64().unwrap();
    let (kp, ki) = (g["mahony_kp"].as_f64().unwrap(), g["mahony_ki"].as_f64().unwrap());
    let mut worst_cf: f64 = 0.0;
    for (method, use_mag, halved, key) in [
        (OrientationMethod::Madgwick, false, false, "madgwick_6d"),
        (OrientationMethod::Madgwick, true, false, "madgwick_9d"),
        (OrientationMethod::Madgwick, true, true, "madgwick_9d_halved"),
        (OrientationMethod::Mahony, false, false, "mahony_6d"),
        (OrientationMethod::Mahony, true, false, "mahony_9d"),
    ] {
        let options = OrientationOptions {
            use_magnetometer: use_mag,
            madgwick: MadgwickParams { beta, halved_magnetic_reference: halved },
            mahony: MahonyParams { kp, ki },
            ..Default::default()
        };
        let q = estimate_orientation(&rec, method, &options).unwrap();
        let d = max_quat_diff(&q, &idx, &rows::<4>(&g[key]));
        assert!(d < 1e-12, "{name}: {key} differs from the numpy peer by {d:e}");
        worst_cf = worst_cf.max(d);
    }
    println!(
        "{name}: largest quaternion difference, VQF vs vqf 2.1.2 {worst_vqf:.1e}, Madgwick/Mahony vs numpy {worst_cf:.1e}"
    );
}

#[test]
fn synthetic_motion_matches_the_references() {
    check_golden("orientation_synthetic.json");
}

#[test]
fn broad_stretch_matches_the_references() {
    check_golden("orientation_broad_stretch.json");
}

#[test]
fn synthetic_motion_is_estimated_close_to_the_truth() {
    let g = golden("orientation_synthetic.json");
    let ts = g["ts"].as_f64().unwrap();
    let (gyr, acc, mag) = (rows::<3>(&g["gyr"]), rows::<3>(&g["acc"]), rows::<3>(&g["mag"]));
    let idx: Vec<usize> = g["indices"].as_array().unwrap().iter().map(|i| i.as_u64().unwrap() as usize).collect();
    let truth = rows::<4>(&g["truth"]);
    let off = offline_vqf(&gyr, &acc, Some(&mag), ts, &VqfParams::default()).unwrap();
    let est: Vec<Q> = idx.iter().map(|&i| off.quat_9d.as_ref().unwrap()[i]).collect();
    let e = orientation_rmse(&est, &truth, None).unwrap();
    println!("synthetic, offline VQF 9D against the truth: {e:?}");
    assert!(e.total_deg < 1.5, "{e:?}");
    // The bias the offline filter ends with is the one simulated (rest at the end).
    let true_bias = rows::<3>(&Value::Array(vec![g["true_bias"].clone()]))[0];
    let b = off.bias[gyr.len() - 1];
    for k in 0..3 {
        assert!((b[k] - true_bias[k]).abs() < 1e-3, "bias {b:?} against {true_bias:?}");
    }
}

/// A recording at `fs` Hz of `n` samples with constant readings.
fn constant(n: usize, fs: f64, gyr: V3, acc: V3, mag: Option<V3>) -> ImuRecording {
    ImuRecording {
        time: (0..n).map(|i| i as f64 / fs).collect(),
        gyro: vec![gyr; n],
        acc: vec![acc; n],
        mag: mag.map(|m| vec![m; n]),
    }
}

#[test]
fn rotation_about_a_fixed_axis_gives_the_closed_form_quaternion() {
    // Gyroscope integration alone (VQF's 3D quaternion) about a skew axis: exp(½ ω t u) exactly.
    let (w, fs, n) = (0.7, 100.0, 1000);
    let u = [1.0 / 14f64.sqrt(), 2.0 / 14f64.sqrt(), 3.0 / 14f64.sqrt()];
    // (No bias estimation: the accelerometer reading is not that of this motion.)
    let p = VqfParams { motion_bias_est_enabled: false, rest_bias_est_enabled: false, ..Default::default() };
    let mut f = Vqf::new(p, 1.0 / fs).unwrap();
    for k in 1..=n {
        f.update(&u.map(|x| w * x), &[0.0, 0.0, 9.81], None);
        let angle = w * k as f64 / fs;
        let (s, c) = (angle / 2.0).sin_cos();
        let expected = [c, s * u[0], s * u[1], s * u[2]];
        assert!(quat_diff(&f.quat_3d(), &expected) < 1e-12, "sample {k}");
    }
    // Every method, turning about the vertical while upright: rot_z(θ (k+1)) at entry k, where θ is the angle of
    // one step: ω ts for VQF's exact integration, 2·atan(ω ts / 2) for the Euler step + renormalisation of
    // Madgwick and Mahony (whose corrections are zero here: the accelerometer agrees).
    let rec = constant(n, fs, [0.0, 0.0, w], [0.0, 0.0, 9.81], None);
    for method in OrientationMethod::ALL {
        let q = estimate_orientation(&rec, method, &OrientationOptions::default()).unwrap();
        let step = match method {
            OrientationMethod::Madgwick | OrientationMethod::Mahony => 2.0 * (w / fs / 2.0).atan(),
            _ => w / fs,
        };
        for (k, qk) in q.iter().enumerate() {
            let angle = step * (k + 1) as f64;
            let expected = [(angle / 2.0).cos(), 0.0, 0.0, (angle / 2.0).sin()];
            assert!(quat_diff(qk, &expected) < 1e-12, "{method} sample {k}: {qk:?} against {expected:?}");
        }
    }
}

#[test]
fn a_static_sensor_converges_to_its_inclination() {
    // Tilted 30° about x and 20° about y, at rest; the filters start level (identity).
    let (a, b) = (30f64.to_radians(), 20f64.to_radians());
    let qx = [(a / 2.0).cos(), (a / 2.0).sin(), 0.0, 0.0];
    let qy = [(b / 2.0).cos(), 0.0, (b / 2.0).sin(), 0.0];
    let truth = mul(&qx, &qy);
    let up = rotate(&conj(&truth), &[0.0, 0.0, 9.81]);
    let rec = constant(3000, 100.0, [0.0; 3], up, None);
    let options = OrientationOptions { initial_orientation: Some([1.0, 0.0, 0.0, 0.0]), ..Default::default() };
    for method in OrientationMethod::ALL {
        let q = estimate_orientation(&rec, method, &options).unwrap();
        let last = &q[q.len() - 100..];
        let e = orientation_rmse(last, &vec![truth; 100], None).unwrap();
        println!("static 30°/20° tilt, {method}: inclination error after 29 s {:.2e}°", e.inclination_deg);
        // Madgwick's normalised gradient step chatters about the minimum by about β·ts (0.1 · 0.01 rad).
        let tol = if method == OrientationMethod::Madgwick { (0.1f64 * 0.01).to_degrees() } else { 1e-3 };
        assert!(e.inclination_deg < tol, "{method}: {e:?}");
    }
}

#[test]
fn vqf_estimates_the_gyroscope_bias_at_rest() {
    let bias = [0.01, -0.02, 0.005];
    let (fs, n) = (100.0, 1500);
    let mut state = 12345u64;
    let mut noise = || {
        // SplitMix64 → uniform in (−1, 1) × 1e-3 rad/s
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * 1e-3
    };
    let gyr: Vec<V3> = (0..n).map(|_| [bias[0] + noise(), bias[1] + noise(), bias[2] + noise()]).collect();
    let acc = vec![[0.3, -0.2, 9.8]; n];
    let out = vqf_batch(&gyr, &acc, None, 1.0 / fs, &VqfParams::default()).unwrap();
    assert!(!out.rest[100] && out.rest[n - 1], "rest is detected after rest_min_t = 1.5 s");
    let b = out.bias[n - 1];
    for k in 0..3 {
        assert!((b[k] - bias[k]).abs() < 2e-4, "bias {b:?} against {bias:?}");
    }
    assert!(out.bias_sigma[n - 1] < out.bias_sigma[0]);
    println!("VQF rest bias after 15 s: {b:?} (true {bias:?}), sigma {:.2e} rad/s", out.bias_sigma[n - 1]);
}

#[test]
fn inputs_are_validated() {
    let good = constant(10, 100.0, [0.0; 3], [0.0, 0.0, 9.81], Some([0.0, 20.0, -40.0]));
    let o = OrientationOptions::default();
    let m = OrientationMethod::default();
    assert!(estimate_orientation(&good, m, &o).is_ok());

    let mut r = good.clone();
    r.acc.pop();
    assert!(matches!(estimate_orientation(&r, m, &o), Err(Error::Shape { .. })));
    let mut r = good.clone();
    r.gyro[3][1] = f64::NAN;
    let e = estimate_orientation(&r, m, &o).unwrap_err().to_string();
    assert!(e.contains("gyro sample 3") && e.contains("not finite"), "{e}");
    let mut r = good.clone();
    r.time[5] += 0.002;
    let e = estimate_orientation(&r, m, &o).unwrap_err().to_string();
    assert!(e.contains("not uniform"), "{e}");
    let mut r = good.clone();
    r.time[5] = r.time[4];
    let e = estimate_orientation(&r, m, &o).unwrap_err().to_string();
    assert!(e.contains("does not increase"), "{e}");
    let r = constant(1, 100.0, [0.0; 3], [0.0, 0.0, 9.81], None);
    assert!(estimate_orientation(&r, m, &o).is_err());
    let bad = OrientationOptions { madgwick: MadgwickParams { beta: -1.0, ..Default::default() }, ..o };
    assert!(estimate_orientation(&good, OrientationMethod::Madgwick, &bad).is_err());
    let bad = OrientationOptions { initial_orientation: Some([0.0; 4]), ..o };
    assert!(estimate_orientation(&good, OrientationMethod::Mahony, &bad).is_err());

    assert_eq!("VQF".parse::<OrientationMethod>().unwrap(), OrientationMethod::VqfOffline);
    for (name, m) in OrientationMethod::NAMES.iter().zip(OrientationMethod::ALL) {
        assert_eq!(name.parse::<OrientationMethod>().unwrap(), m);
        assert_eq!(m.to_string(), *name);
    }
    let e = "kalman".parse::<OrientationMethod>().unwrap_err().to_string();
    assert!(e.contains("vqf, vqf-realtime, madgwick, mahony"), "{e}");
}

fn csv_err(text: &str) -> (u64, String, String) {
    match parse_imu_csv(text, "imu.csv", &ImuCsvOptions::default()) {
        Err(Error::Csv { file, line, column, message }) => {
            assert_eq!(file, "imu.csv");
            (line, column, message)
        }
        other => panic!("expected a CSV error, got {other:?}"),
    }
}

#[test]
fn imu_csv_errors_name_the_line_and_column() {
    let h = "time,gx,gy,gz,ax,ay,az\n";
    let (line, _, msg) = csv_err("");
    assert_eq!(line, 1);
    assert!(msg.contains("empty"), "{msg}");
    let (line, _, msg) = csv_err(h);
    assert_eq!(line, 1);
    assert!(msg.contains("no data rows"), "{msg}");
    let (line, col, _) = csv_err("time,gx,gy,gz,ax,az\n0,0,0,0,0,9.8\n");
    assert_eq!((line, col.as_str()), (1, "ay"));
    let (_, col, msg) = csv_err("time,gx,gy,gz,ax,ay,az,temp\n0,0,0,0,0,0,9.8,20\n");
    assert_eq!(col, "temp");
    assert!(msg.contains("unknown column"), "{msg}");
    let ok = parse_imu_csv(
        "time,gx,gy,gz,ax,ay,az,temp\n0,0,0,0,0,0,9.8,warm\n",
        "imu.csv",
        &ImuCsvOptions { ignore_extra_columns: true },
    )
    .unwrap();
    assert_eq!(ok.len(), 1);
    let (_, col, msg) = csv_err("time,gx,gy,gz,ax,ay,az,mx,mz\n0,0,0,0,0,0,9.8,1,2\n");
    assert_eq!(col, "my");
    assert!(msg.contains("all three"), "{msg}");
    let (_, col, _) = csv_err("time,gx,gx,gy,gz,ax,ay,az\n");
    assert_eq!(col, "gx");
    // Lines count from 1 at the header, through CRLF line ends and blank lines.
    let (line, col, msg) = csv_err("time,gx,gy,gz,ax,ay,az\r\n0,0,0,0,0,0,9.8\r\n\r\n0.01,0,nan,0,0,0,9.8\r\n");
    assert_eq!((line, col.as_str()), (4, "gy"));
    assert!(msg.contains("\"nan\" is not a finite number"), "{msg}");
    let (line, col, msg) = csv_err(&format!("{h}0,0,0,0,0,0,9.8\n0,0,0,0,0,0,9.8\n"));
    assert_eq!((line, col.as_str()), (3, "time"));
    assert!(msg.contains("does not increase"), "{msg}");
    let (line, col, msg) = csv_err(&format!("{h}0,0,0,0,0,9.8\n"));
    assert_eq!((line, col.as_str()), (2, ""));
    assert!(msg.contains("6 field(s) but the header has 7"), "{msg}");
    let e = parse_imu_csv(&format!("{h}0,0,0,0,0,0,x\n"), "imu.csv", &Default::default()).unwrap_err();
    assert_eq!(e.to_string(), "imu.csv:2: az: \"x\" is not a finite number");
}

#[test]
fn simulated_imu_files_read_back_and_orientation_files_round_trip() {
    use dynid::dynamics::GRAVITY;
    use dynid::model::{Trajectory, builtin};
    use dynid::sim::SimRng;
    use dynid::sim::imu::{ImuErrors, ImuPlacement, imu_csv, simulate_imu};

    // builtin:arm3 held still for 1 s at 60 Hz, a sensor tilted 10° about its frame's x axis.
    let m = builtin("arm3").unwrap();
    let mut traj = Trajectory::new(&m);
    let (q, zero) = (vec![0.0; m.nq()], vec![0.0; m.nv()]);
    for k in 0..60 {
        traj.push(k as f64 / 60.0, &q, &zero, &zero).unwrap();
    }
    let placement = ImuPlacement {
        name: "arm".into(),
        frame: "arm_end".into(),
        frame_from_sensor: nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::x_axis(), 0.17),
        offset: nalgebra::Vector3::zeros(),
    };
    let sim = simulate_imu(&m, &traj, &placement, &ImuErrors::none(), &GRAVITY, &mut SimRng::new(1)).unwrap();
    let rec = parse_imu_csv(&imu_csv(&sim).unwrap(), "sim.csv", &Default::default()).unwrap();
    assert_eq!(rec, ImuRecording::from_sim(&sim));
    // At rest the orientation's inclination is the truth's.
    let q = estimate_orientation(&rec, OrientationMethod::VqfOffline, &OrientationOptions::default()).unwrap();
    let truth: Vec<Q> = sim.truth.orientation.iter().map(|u| [u.w, u.i, u.j, u.k]).collect();
    // (Not exact: the first inclination correction is a full 10° step that the motion bias estimator partly
    // explains as bias, clipped to 2 °/s; the bias drifts the estimate by a few 1e-5° over this second.)
    let e = orientation_rmse(&q, &truth, None).unwrap();
    assert!(e.inclination_deg < 1e-3, "{e:?}");

    let text = orientation_csv(&rec.time, &q).unwrap();
    assert!(text.starts_with("time,qw,qx,qy,qz\n"));
    let back: Vec<Vec<f64>> =
        text.lines().skip(1).map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect()).collect();
    for (k, row) in back.iter().enumerate() {
        assert_eq!(row[0], rec.time[k]);
        assert_eq!(&row[1..], &q[k][..]);
    }
    let dir = std::env::temp_dir().join(format!("dynid-imu-orientation-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("quat.csv");
    write_orientation_csv(&path, &rec.time, &q).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(orientation_csv(&rec.time[1..], &q).is_err());
}

/// The BROAD trial: time, gyr, acc, mag, reference quaternion (NaN in optical gaps), movement mask.
struct Broad {
    rec: ImuRecording,
    reference: Vec<Q>,
    movement: Vec<bool>,
}

fn load_broad() -> Option<Broad> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu/24_disturbed_tapping_A.csv.gz");
    let file = std::fs::File::open(path).ok()?;
    let mut text = String::new();
    flate2::read::GzDecoder::new(file).read_to_string(&mut text).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let c: Vec<usize> = [
        "t_s", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z", "mag_x", "mag_y", "mag_z", "opt_qw", "opt_qx",
        "opt_qy", "opt_qz", "movement",
    ]
    .iter()
    .map(|n| col(n))
    .collect();
    let mut b = Broad {
        rec: ImuRecording { mag: Some(Vec::new()), ..Default::default() },
        reference: Vec::new(),
        movement: Vec::new(),
    };
    for line in lines {
        let f: Vec<f64> = line.split(',').map(|x| x.parse::<f64>().unwrap()).collect();
        let v: Vec<f64> = c.iter().map(|&i| f[i]).collect();
        b.rec.time.push(v[0]);
        b.rec.gyro.push([v[1], v[2], v[3]]);
        b.rec.acc.push([v[4], v[5], v[6]]);
        b.rec.mag.as_mut().unwrap().push([v[7], v[8], v[9]]);
        b.reference.push([v[10], v[11], v[12], v[13]]);
        b.movement.push(v[14] != 0.0);
    }
    Some(b)
}

#[test]
fn broad_trial_errors_match_the_published_figures() {
    let Some(b) = load_broad() else {
        // CI sets DYNID_REQUIRE_DATA=1 whenever ../shared/data exists: a missing trial is then a failure.
        assert_ne!(
            std::env::var("DYNID_REQUIRE_DATA").as_deref(),
            Ok("1"),
            "DYNID_REQUIRE_DATA=1 but the BROAD trial cannot be read from ../shared/data/imu"
        );
        println!("SKIP broad_trial_errors_match_the_published_figures: the BROAD trial is not in ../shared/data/imu");
        return;
    };
    let peers = golden("orientation_broad_rmse.json");
    let published_madgwick = peers["published"]["madgwick_total_deg"].as_f64().unwrap();
    let published_mahony = peers["published"]["mahony_total_deg"].as_f64().unwrap();
    // The gains of the BROAD case study's best common parameters (TAGP) over its 39 trials.
    let options = OrientationOptions {
        madgwick: MadgwickParams { beta: 0.12, halved_magnetic_reference: false },
        mahony: MahonyParams { kp: 0.74, ki: 0.0012 },
        ..Default::default()
    };
    let halved =
        OrientationOptions { madgwick: MadgwickParams { beta: 0.12, halved_magnetic_reference: true }, ..options };
    println!("BROAD 24_disturbed_tapping_A, 9D, total / heading / inclination RMSE (deg) over the movement phases:");
    for (label, method, opts, peer, published) in [
        ("vqf (offline)", OrientationMethod::VqfOffline, &options, "vqf_offline", None),
        ("vqf-realtime", OrientationMethod::Vqf, &options, "vqf", None),
        ("madgwick β 0.12", OrientationMethod::Madgwick, &options, "madgwick", Some(published_madgwick)),
        ("madgwick β 0.12, C code", OrientationMethod::Madgwick, &halved, "madgwick_halved", Some(published_madgwick)),
        ("mahony Kp 0.74 Ki 0.0012", OrientationMethod::Mahony, &options, "mahony", Some(published_mahony)),
    ] {
        let q = estimate_orientation(&b.rec, method, opts).unwrap();
        let e = orientation_rmse(&q, &b.reference, Some(&b.movement)).unwrap();
        let peer_total = peers[peer]["total_deg"].as_f64().unwrap();
        println!(
            "  {label:28} {:.4} / {:.4} / {:.4}   peer {peer_total:.4}   published {}",
            e.total_deg,
            e.heading_deg,
            e.inclination_deg,
            published.map_or("-".to_string(), |p| format!("{p:.4}"))
        );
        // Same algorithm, same data, same metric as the Python peers (vqf 2.1.2, numpy).
        assert!((e.total_deg - peer_total).abs() < 1e-6, "{label}: {} against the peer's {peer_total}", e.total_deg);
        for (ours, key) in [(e.heading_deg, "heading_deg"), (e.inclination_deg, "inclination_deg")] {
            assert!((ours - peers[peer][key].as_f64().unwrap()).abs() < 1e-6, "{label} {key}");
        }
        match published {
            None => assert!(e.total_deg <= 2.0, "{label}: {}", e.total_deg),
            Some(p) => assert!((e.total_deg - p).abs() <= 0.5, "{label}: {} against the published {p}", e.total_deg),
        }
        if peer == "madgwick_halved" {
            // The published figure came from the C code in float32: reproduced to 1e-5°.
            assert!((e.total_deg - published_madgwick).abs() < 1e-4, "{}", e.total_deg);
        }
    }
}

fn mul(a: &Q, b: &Q) -> Q {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

fn conj(q: &Q) -> Q {
    [q[0], -q[1], -q[2], -q[3]]
}

fn rotate(q: &Q, v: &V3) -> V3 {
    let r = mul(&mul(q, &[0.0, v[0], v[1], v[2]]), &conj(q));
    [r[1], r[2], r[3]]
}
