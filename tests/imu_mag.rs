//! The simulated magnetometer (`sim::imu`): the earth field's closed form; an ideal magnetometer reads `Rᵀ m`;
//! offset, gain, noise and walk statistics; its streams leave the gyroscope's and accelerometer's draws alone;
//! the CSV round trip through `imu::csv`; VQF 9D against the ENU truth; Table 6's rows with a magnetometer.

use dynid::dynamics::GRAVITY;
use dynid::imu::csv::parse_imu_csv;
use dynid::imu::ik::IkMode;
use dynid::imu::orientation::{self, OrientationMethod, OrientationOptions};
use dynid::model::{Trajectory, builtin};
use dynid::sim::SimRng;
use dynid::sim::imu::{
    EARTH_FIELD_INCLINATION_DEG, EARTH_FIELD_STRENGTH_UT, IMU_CSV_COLUMNS, IMU_TRUTH_COLUMNS, ImuErrors, ImuPlacement,
    ImuRecording, MAG_CSV_COLUMNS, MAG_TRUTH_COLUMNS, MagSensorErrors, MagnetometerErrors, default_earth_field,
    earth_field, imu_csv, imu_csv_with_mag, imu_truth_csv_with_mag, mag_errors_json, simulate_imu,
    simulate_magnetometer, simulate_magnetometer_with_errors, white_noise_std,
};
use dynid::sim::imu_eval::{self as eval, ArmCase};
use nalgebra::{Matrix3, Unit, UnitQuaternion, Vector3};

/// builtin:arm3 held at `q` for `n` samples at `fs`.
fn still_arm(q: &[f64], fs: f64, n: usize) -> (dynid::model::Model, Trajectory) {
    let m = builtin("arm3").unwrap();
    let mut traj = Trajectory::new(&m);
    let zero = vec![0.0; m.nv()];
    for k in 0..n {
        traj.push(k as f64 / fs, q, &zero, &zero).unwrap();
    }
    (m, traj)
}

fn placement() -> ImuPlacement {
    ImuPlacement {
        name: "wrist".into(),
        frame: "arm_end".into(),
        frame_from_sensor: UnitQuaternion::from_axis_angle(
            &Unit::new_normalize(Vector3::new(0.3, -0.8, 0.5)),
            12f64.to_radians(),
        ),
        offset: Vector3::new(0.0, -0.025, 0.02),
    }
}

fn still_recording(n: usize, seed: u64) -> ImuRecording {
    let (m, traj) = still_arm(&[0.3, -0.4, 0.7], 60.0, n);
    simulate_imu(&m, &traj, &placement(), &ImuErrors::none(), &GRAVITY, &mut SimRng::new(seed)).unwrap()
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    (mean, (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt())
}

#[test]
fn earth_field_closed_form() {
    let (b, i) = (EARTH_FIELD_STRENGTH_UT, EARTH_FIELD_INCLINATION_DEG.to_radians());
    // dynid's z-up world: north along x, the field dips below the horizontal.
    let m = default_earth_field(&GRAVITY).unwrap();
    assert!((m - Vector3::new(b * i.cos(), 0.0, -b * i.sin())).norm() < 1e-12);
    assert!((m.norm() - 49.0).abs() < 1e-12);
    assert!((m.x - 21.480).abs() < 1e-3 && (m.z + 44.041).abs() < 1e-3, "{m:?}");
    // Any gravity: the angle between the field and "down" is 90° − inclination, the strength is kept, and the
    // horizontal part lies along the given north's horizontal part.
    let g = Vector3::new(0.3, -0.5, -0.8).normalize() * 9.81;
    let north = Vector3::new(0.2, 1.0, 0.1);
    let m = earth_field(50.0, 60.0, &g, &north).unwrap();
    let down = g.normalize();
    assert!((m.norm() - 50.0).abs() < 1e-12);
    assert!((m.normalize().dot(&down) - 60f64.to_radians().sin()).abs() < 1e-12);
    let h = m - down * down.dot(&m);
    let nh = north - down * down.dot(&north);
    assert!(h.normalize().dot(&nh.normalize()) > 1.0 - 1e-12);
    // A gravity along x: north falls back to y.
    let m = default_earth_field(&Vector3::new(-9.81, 0.0, 0.0)).unwrap();
    assert!(m.z.abs() < 1e-12 && m.y > 0.0 && m.x < 0.0, "{m:?}");
    // Bad inputs.
    assert!(earth_field(-1.0, 60.0, &GRAVITY, &Vector3::x()).is_err());
    assert!(earth_field(50.0, 91.0, &GRAVITY, &Vector3::x()).is_err());
    assert!(earth_field(50.0, f64::NAN, &GRAVITY, &Vector3::x()).is_err());
    assert!(earth_field(50.0, 60.0, &Vector3::zeros(), &Vector3::x()).is_err());
    let err = earth_field(50.0, 60.0, &GRAVITY, &Vector3::z()).unwrap_err();
    assert!(err.to_string().contains("vertical"), "{err}");
}

/// An ideal magnetometer at rest reads the earth field in its own frame, `Rᵀ m`, with R the true
/// world-from-sensor rotation, which for a still arm is also the model's forward kinematics composed with the
/// misalignment.
#[test]
fn ideal_magnetometer_reads_the_field_in_its_frame() {
    let rec = still_recording(30, 1);
    let field = default_earth_field(&GRAVITY).unwrap();
    let mag = simulate_magnetometer(&rec, &MagnetometerErrors::none(), &field, &mut SimRng::new(2)).unwrap();
    mag.check(&rec).unwrap();
    let (m, _) = still_arm(&[0.3, -0.4, 0.7], 60.0, 1);
    let mut ws = dynid::model::Workspace::new(&m);
    dynid::model::forward_kinematics(&m, &mut ws, &[0.3, -0.4, 0.7]).unwrap();
    let r = placement().world_from_sensor(&m, &ws).unwrap().rotation;
    let expected = r.inverse() * field;
    for k in 0..rec.len() {
        assert!((Vector3::from(mag.mag[k]) - expected).norm() < 1e-12, "sample {k}");
        assert_eq!(mag.mag[k], mag.truth.mag_true[k]);
        assert_eq!(mag.truth.bias_mag[k], [0.0; 3]);
        // The accelerometer's up and the field keep the inclination in the sensor frame too.
        let up = Vector3::from(rec.acc[k]).normalize();
        let dip = (-Vector3::from(mag.mag[k]).normalize().dot(&up)).asin().to_degrees();
        assert!((dip - EARTH_FIELD_INCLINATION_DEG).abs() < 1e-9, "{dip}");
    }
    assert_eq!(mag.truth.field, field);
}

/// The error model with given constants: reading = G m_s + b exactly without noise; noise of the configured
/// per-sample std; a walk whose increments have variance σ_w² Δt.
#[test]
fn magnetometer_error_model() {
    let rec = still_recording(12_000, 3);
    let field = default_earth_field(&GRAVITY).unwrap();
    let gain = Matrix3::new(1.01, 0.004, -0.007, 0.006, 0.985, 0.002, -0.003, 0.008, 1.02);
    let bias = Vector3::new(0.7, -0.4, 0.2);
    let exact = MagSensorErrors { bias, gain, ..MagSensorErrors::ideal() };
    let m = simulate_magnetometer_with_errors(&rec, &exact, &field, &mut SimRng::new(4)).unwrap();
    for k in [0, 77, rec.len() - 1] {
        let ideal = rec.truth.orientation[k].inverse() * field;
        assert!((Vector3::from(m.mag[k]) - (gain * ideal + bias)).norm() < 1e-12);
    }

    let consumer = MagnetometerErrors::consumer();
    let sigma = white_noise_std(consumer.noise_density, 1.0 / 60.0);
    assert!((sigma - 0.2).abs() < 1e-12, "0.2 µT per sample at 60 Hz, found {sigma}");
    let noisy = MagSensorErrors { noise_density: consumer.noise_density, ..MagSensorErrors::ideal() };
    let m = simulate_magnetometer_with_errors(&rec, &noisy, &field, &mut SimRng::new(5)).unwrap();
    for axis in 0..3 {
        let e: Vec<f64> = (0..rec.len()).map(|k| m.mag[k][axis] - m.truth.mag_true[k][axis]).collect();
        let (mean, std) = mean_std(&e);
        // 12,000 samples: the std of the sample std is σ/√(2n) = 0.65 %, of the mean σ/√n = 0.0018 µT.
        assert!((std / sigma - 1.0).abs() < 0.03, "axis {axis}: {std}");
        assert!(mean.abs() < 4.0 * sigma / (e.len() as f64).sqrt(), "axis {axis}: {mean}");
    }

    let walk = 0.05;
    let walking = MagSensorErrors { bias_walk: walk, ..MagSensorErrors::ideal() };
    let m = simulate_magnetometer_with_errors(&rec, &walking, &field, &mut SimRng::new(6)).unwrap();
    let dt: f64 = 1.0 / 60.0;
    for axis in 0..3 {
        let inc: Vec<f64> = m.truth.bias_mag.windows(2).map(|w| w[1][axis] - w[0][axis]).collect();
        let (_, std) = mean_std(&inc);
        assert!((std / (walk * dt.sqrt()) - 1.0).abs() < 0.03, "axis {axis}: {std}");
        // The reading carries the walk.
        let k = rec.len() - 1;
        assert!((m.mag[k][axis] - m.truth.mag_true[k][axis] - m.truth.bias_mag[k][axis]).abs() < 1e-12);
    }
}

/// Per-sensor draws: offsets, scales and cross-axis terms have the configured spread, and the density and walk
/// are carried.
#[test]
fn per_magnetometer_draws_have_the_configured_spread() {
    let c = MagnetometerErrors::consumer();
    let mut rng = SimRng::new(11);
    let draws: Vec<MagSensorErrors> = (0..3000).map(|_| c.draw(&mut rng).unwrap()).collect();
    let spread = |f: &dyn Fn(&MagSensorErrors) -> Vec<f64>| {
        let all: Vec<f64> = draws.iter().flat_map(f).collect();
        mean_std(&all)
    };
    // 9,000 (offsets, scales) or 18,000 (cross-axis) draws: the sample std within 3 % of the configured one.
    let (mean, std) = spread(&|e| e.bias.iter().copied().collect());
    assert!((std / c.bias - 1.0).abs() < 0.03 && mean.abs() < 0.02, "{mean} {std}");
    let (mean, std) = spread(&|e| (0..3).map(|i| e.gain[(i, i)] - 1.0).collect());
    assert!((std / c.scale - 1.0).abs() < 0.03 && mean.abs() < 4e-4, "{mean} {std}");
    let (mean, std) =
        spread(&|e| (0..3).flat_map(|i| (0..3).filter(move |&j| j != i).map(move |j| e.gain[(i, j)])).collect());
    assert!((std / c.cross_axis - 1.0).abs() < 0.03 && mean.abs() < 3e-4, "{mean} {std}");
    assert!(draws.iter().all(|e| e.noise_density == c.noise_density && e.bias_walk == c.bias_walk));
    // A zero spread draws nothing but still takes its draws: the next sensor's constants are unchanged.
    let (mut a, mut b) = (SimRng::new(5), SimRng::new(5));
    let zero_bias = MagnetometerErrors { bias: 0.0, ..c };
    let _ = c.draw(&mut a).unwrap();
    let _ = zero_bias.draw(&mut b).unwrap();
    assert_eq!(c.draw(&mut a).unwrap(), c.draw(&mut b).unwrap());
    // Invalid statistics are refused.
    assert!(MagnetometerErrors { scale: -0.1, ..c }.draw(&mut a).is_err());
    assert!(MagnetometerErrors { noise_density: f64::NAN, ..c }.validate().is_err());
}

/// The magnetometer takes its own draw after the IMU's: the gyroscope and accelerometer of a seed read the same
/// bits with and without it, and switching one magnetometer error off leaves its other streams alone.
#[test]
fn magnetometer_streams_are_independent() {
    let case = ArmCase::arm3().unwrap();
    let (_, without, none) = eval::simulate_case(&case, &ImuErrors::consumer(), None, 6.0, 9).unwrap();
    let consumer = MagnetometerErrors::consumer();
    let (_, with, mag) = eval::simulate_case(&case, &ImuErrors::consumer(), Some(&consumer), 6.0, 9).unwrap();
    assert!(none.is_none());
    assert_eq!(imu_csv(&without).unwrap(), imu_csv(&with).unwrap());
    assert_eq!(without, with);
    let mag = mag.unwrap();
    // Same seed, same bits; without walk the offsets are the same constants and the noise the same draws.
    let field = case.earth_field;
    let mut rng = SimRng::new(9);
    let _ = simulate_imu(
        &case.model,
        &case.motion.trajectory(&case.model, 6.0, eval::RATE_HZ).unwrap(),
        &case.placement(),
        &ImuErrors::consumer(),
        &case.gravity,
        &mut rng,
    )
    .unwrap();
    let mut rng_nowalk = rng.clone();
    let again = simulate_magnetometer(&with, &consumer, &field, &mut rng).unwrap();
    assert_eq!(again, mag);
    let no_walk =
        simulate_magnetometer(&with, &MagnetometerErrors { bias_walk: 0.0, ..consumer }, &field, &mut rng_nowalk)
            .unwrap();
    assert_eq!(no_walk.truth.errors.bias, mag.truth.errors.bias);
    assert_eq!(no_walk.truth.errors.gain, mag.truth.errors.gain);
    for k in 0..with.len() {
        for i in 0..3 {
            let noise = mag.mag[k][i]
                - (mag.truth.errors.gain * Vector3::from(mag.truth.mag_true[k]))[i]
                - mag.truth.bias_mag[k][i];
            let noise_nw = no_walk.mag[k][i]
                - (no_walk.truth.errors.gain * Vector3::from(no_walk.truth.mag_true[k]))[i]
                - no_walk.truth.bias_mag[k][i];
            assert!((noise - noise_nw).abs() < 1e-9, "sample {k}");
        }
    }
}

/// `imu_csv_with_mag` writes `mx, my, mz`; `imu::csv` reads them back bit for bit, into what `from_sim_with_mag`
/// gives; the truth file gains its magnetometer columns; mismatched lengths are refused.
#[test]
fn csv_round_trip_with_magnetometer() {
    let case = ArmCase::arm3().unwrap();
    let consumer = MagnetometerErrors::consumer();
    let (_, rec, mag) = eval::simulate_case(&case, &ImuErrors::consumer(), Some(&consumer), 4.0, 3).unwrap();
    let mag = mag.unwrap();
    let text = imu_csv_with_mag(&rec, Some(&mag)).unwrap();
    let header: Vec<&str> = IMU_CSV_COLUMNS.iter().chain(MAG_CSV_COLUMNS.iter()).copied().collect();
    assert_eq!(text.lines().next().unwrap(), header.join(","));
    let parsed = parse_imu_csv(&text, "wrist.csv", &Default::default()).unwrap();
    let expected = orientation::ImuRecording::from_sim_with_mag(&rec, Some(&mag));
    assert_eq!(parsed, expected);
    let read = parsed.mag.as_ref().unwrap();
    for (r, m) in read.iter().zip(&mag.mag) {
        assert_eq!(r.map(f64::to_bits), m.map(f64::to_bits));
    }
    // Without a magnetometer: the 6D file, unchanged.
    assert_eq!(imu_csv_with_mag(&rec, None).unwrap(), imu_csv(&rec).unwrap());
    assert!(parse_imu_csv(&imu_csv(&rec).unwrap(), "x", &Default::default()).unwrap().mag.is_none());
    assert_eq!(orientation::ImuRecording::from_sim(&rec).mag, None);

    let truth = imu_truth_csv_with_mag(&rec, Some(&mag)).unwrap();
    let th: Vec<&str> = IMU_TRUTH_COLUMNS.iter().chain(MAG_TRUTH_COLUMNS.iter()).copied().collect();
    assert_eq!(truth.lines().next().unwrap(), th.join(","));
    let row: Vec<f64> = truth.lines().nth(5).unwrap().split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(row.len(), 26);
    assert_eq!(&row[20..23], &mag.truth.mag_true[4]);
    assert_eq!(&row[23..26], &mag.truth.bias_mag[4]);

    let j = mag_errors_json(&mag.truth.errors);
    assert_eq!(j["mag_bias_ut"][0], mag.truth.errors.bias.x);
    assert_eq!(j["mag_gain"][1][2], mag.truth.errors.gain[(1, 2)]);

    let mut short = mag.clone();
    short.mag.pop();
    assert!(imu_csv_with_mag(&rec, Some(&short)).unwrap_err().to_string().contains("mag"));
    let mut bad = mag.clone();
    bad.mag[2][1] = f64::NAN;
    assert!(imu_csv_with_mag(&rec, Some(&bad)).is_err());
    assert!(simulate_magnetometer(&rec, &consumer, &Vector3::new(f64::NAN, 0.0, 0.0), &mut SimRng::new(1)).is_err());
}

/// VQF 9D on an ideal simulated sensor finds the ENU orientation of the truth: the simulator's field, the
/// filter's earth frame and `eval::earth_from_world` agree (a sign or axis error would be tens of degrees).
#[test]
fn vqf_9d_finds_the_enu_truth_on_ideal_data() {
    let case = ArmCase::arm3().unwrap();
    for method in [OrientationMethod::Vqf, OrientationMethod::VqfOffline] {
        let r = eval::orientation_errors(
            &case,
            &ImuErrors::none(),
            &MagnetometerErrors::none(),
            method,
            &OrientationOptions::default(),
            12.0,
            1,
            0.0,
        )
        .unwrap();
        // What remains is the inclination that the arm's own acceleration lends the accelerometer.
        assert!(r.total_deg < 1.0 && r.heading_deg < 0.5, "{method}: {r:?}");
    }
    // At rest, the first sample is the ENU truth to the filter's precision.
    let (_, rec, mag) =
        eval::simulate_case(&case, &ImuErrors::none(), Some(&MagnetometerErrors::none()), 3.0, 1).unwrap();
    let imu = orientation::ImuRecording::from_sim_with_mag(&rec, mag.as_ref());
    let q = orientation::estimate_orientation(&imu, OrientationMethod::Vqf, &OrientationOptions::default()).unwrap();
    let w = eval::earth_from_world(&case.gravity, &case.earth_field).unwrap();
    let truth = w * rec.truth.orientation[60];
    let est = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[60][0], q[60][1], q[60][2], q[60][3]));
    assert!(est.angle_to(&truth).to_degrees() < 0.01, "{}", est.angle_to(&truth).to_degrees());
}

/// Table 6 with a magnetometer: an ideal 9D sensor meets the target (under 5 % of samples above 1°) on the 3-DOF
/// arm. (The consumer 9D row does not, and is reported as it is: docs/imu.md, Table 6.)
#[test]
fn table6_rows_with_a_magnetometer() {
    let case = ArmCase::arm3().unwrap();
    let options = eval::magnetometer_options(&case);
    let ideal = eval::evaluate_case_with(
        &case,
        &options,
        &ImuErrors::none(),
        Some(&MagnetometerErrors::none()),
        "ideal + magnetometer",
        20.0,
        7,
    )
    .unwrap();
    assert!(ideal.magnetometer);
    assert!(ideal.above_pct.iter().all(|p| p[0] < 5.0), "{:?}", ideal.above_pct);
    assert!(ideal.rms_deg.iter().all(|&r| r < 0.5), "{:?}", ideal.rms_deg);
    let table = eval::format_table6(&[ideal]);
    assert!(table.contains("default, vqf-realtime 9D"), "{table}");
    // The 6D row of the same seed shares the gyroscope and accelerometer draws.
    let six = eval::evaluate_case(&case, IkMode::Default, &ImuErrors::none(), "ideal", 20.0, 7).unwrap();
    assert!(!six.magnetometer);
}

/// The magnetometer inside the IK's loop (heading) with the gravity loop (inclination): exact on ideal data;
/// over a minute of consumer-grade data the heading stays bounded where the 6D loop's drifts; errors without a
/// magnetometer or a rest window.
#[test]
fn gravity_magnetometer_loop() {
    use dynid::imu::ik::{DriftCorrection, IkInput, IkOptions, ik};
    let case = ArmCase::arm3().unwrap();
    let options = IkOptions {
        correction: DriftCorrection::GravityMagnetometer { magnetometer_gain: eval::MAGNETOMETER_LOOP_GAIN },
        ..eval::evaluation_options(&case, IkMode::Default)
    };
    let ideal = eval::evaluate_case_with(
        &case,
        &options,
        &ImuErrors::none(),
        Some(&MagnetometerErrors::none()),
        "ideal + magnetometer",
        20.0,
        7,
    )
    .unwrap();
    assert!(ideal.above_pct.iter().all(|p| p[0] == 0.0), "{:?}", ideal.above_pct);
    assert!(ideal.max_deg < 0.6, "{}", ideal.max_deg);
    // A minute: the 6D loop's heading drifts with the gyroscope's errors, the magnetometer bounds it.
    let six = eval::evaluate_case(&case, IkMode::Default, &ImuErrors::consumer(), "consumer", 60.0, 5).unwrap();
    let nine = eval::evaluate_case_with(
        &case,
        &options,
        &ImuErrors::consumer(),
        Some(&MagnetometerErrors::consumer()),
        "consumer + magnetometer",
        60.0,
        5,
    )
    .unwrap();
    println!(
        "60 s, seed 5: 6D RMS {:.2?}° max {:.2}°; gravity + magnetometer RMS {:.2?}° max {:.2}°",
        six.rms_deg, six.max_deg, nine.rms_deg, nine.max_deg
    );
    assert!(nine.max_deg < six.max_deg, "{} vs {}", nine.max_deg, six.max_deg);
    // Errors: no magnetometer, no rest window.
    let (_, rec, _) = eval::simulate_case(&case, &ImuErrors::none(), None, 4.0, 1).unwrap();
    let input = IkInput {
        imu: orientation::ImuRecording::from_sim(&rec),
        initial_q: case.motion.q0.clone(),
        sensor: case.sensor,
        report_frames: None,
        parent: None,
    };
    let err = ik(&case.model, &case.chain, &input, &options).unwrap_err().to_string();
    assert!(err.contains("no magnetometer"), "{err}");
    let (_, rec, mag) =
        eval::simulate_case(&case, &ImuErrors::none(), Some(&MagnetometerErrors::none()), 4.0, 1).unwrap();
    let input = IkInput { imu: orientation::ImuRecording::from_sim_with_mag(&rec, mag.as_ref()), ..input };
    let err =
        ik(&case.model, &case.chain, &input, &IkOptions { rest_window: None, ..options }).unwrap_err().to_string();
    assert!(err.contains("rest window"), "{err}");
}

/// The investigation behind docs/imu.md's Table 6 paragraph on the magnetometer rows, seeds 1–7 (prints; run with
/// `cargo test --release --no-default-features --test imu_mag -- --ignored --nocapture`): the 9D rows' joint
/// errors against the correction gain and the VQF variant, VQF 9D's own orientation errors against the ENU truth
/// with each sensor ideal in turn and with other VQF parameters, and a compass levelled by the true inclination.
#[test]
#[ignore = "prints the numbers of docs/imu.md's Table 6 investigation (about a minute in release)"]
fn magnetometer_investigation() {
    let case = ArmCase::arm3().unwrap();
    let (e, m) = (ImuErrors::consumer(), MagnetometerErrors::consumer());
    let (d, seeds) = (20.0, 1..=7u64);
    println!("joint errors, % of samples above 1° (α/β/γ), consumer IMU + consumer magnetometer:");
    for method in [OrientationMethod::Vqf, OrientationMethod::VqfOffline] {
        for gain in [0.1, 0.2, 0.5, 1.0, 2.0, 5.0] {
            let mut line = format!("  {method} gain {gain}:");
            for s in seeds.clone() {
                let mut o = eval::magnetometer_options(&case);
                o.correction_gain = gain;
                o.correction = dynid::imu::ik::DriftCorrection::Estimate { method, heading: true };
                let r = eval::evaluate_case_with(&case, &o, &e, Some(&m), "c", d, s).unwrap();
                let p = &r.above_pct;
                line += &format!(" s{s} {:.0}/{:.0}/{:.0}", p[0][0], p[1][0], p[2][0]);
            }
            println!("{line}");
        }
    }
    let mut line = "  6D (gravity correction):".to_string();
    for s in seeds.clone() {
        let p = eval::evaluate_case(&case, IkMode::Default, &e, "c", d, s).unwrap().above_pct;
        line += &format!(" s{s} {:.0}/{:.0}/{:.0}", p[0][0], p[1][0], p[2][0]);
    }
    println!("{line}");

    println!("VQF 9D orientation RMSE against the ENU truth from 3 s on, degrees (total / heading / inclination):");
    let ideal_mag = MagnetometerErrors::none();
    let mut variants: Vec<(String, ImuErrors, MagnetometerErrors, OrientationMethod, OrientationOptions)> = vec![];
    for method in [OrientationMethod::Vqf, OrientationMethod::VqfOffline] {
        let o = OrientationOptions::default();
        variants.push((format!("{method} ideal"), ImuErrors::none(), ideal_mag, method, o));
        variants.push((format!("{method} consumer"), e, m, method, o));
        variants.push((format!("{method} consumer IMU, ideal magnetometer"), e, ideal_mag, method, o));
        variants.push((format!("{method} ideal IMU, consumer magnetometer"), ImuErrors::none(), m, method, o));
    }
    for (label, f) in [
        ("tau_acc 10 s", &(|o: &mut OrientationOptions| o.vqf.tau_acc = 10.0) as &dyn Fn(&mut OrientationOptions)),
        ("tau_mag 3 s", &|o: &mut OrientationOptions| o.vqf.tau_mag = 3.0),
        ("no motion bias estimation", &|o: &mut OrientationOptions| o.vqf.motion_bias_est_enabled = false),
        ("no disturbance rejection", &|o: &mut OrientationOptions| o.vqf.mag_dist_rejection_enabled = false),
    ] {
        let mut o = OrientationOptions::default();
        f(&mut o);
        variants.push((format!("vqf-realtime consumer, {label}"), e, m, OrientationMethod::Vqf, o));
    }
    for (label, ee, mm, method, o) in &variants {
        let mut line = format!("  {label}:");
        for s in seeds.clone() {
            let r = eval::orientation_errors(&case, ee, mm, *method, o, d, s, 3.0).unwrap();
            line += &format!(" s{s} {:.1}/{:.1}/{:.1}", r.total_deg, r.heading_deg, r.inclination_deg);
        }
        println!("{line}");
    }

    println!("compass levelled by the true inclination, minus its rest-window mean: RMS (°), % above 1°:");
    let offsets = MagnetometerErrors { scale: 0.0, cross_axis: 0.0, noise_density: 0.0, bias_walk: 0.0, ..m };
    let noise = MagnetometerErrors { noise_density: m.noise_density, ..MagnetometerErrors::none() };
    for (label, mm) in [("consumer magnetometer", m), ("offsets only", offsets), ("noise only", noise)] {
        let mut line = format!("  {label}:");
        for s in seeds.clone() {
            let (_, rec, mag) = eval::simulate_case(&case, &e, Some(&mm), d, s).unwrap();
            let mag = mag.unwrap();
            let up = -case.gravity.normalize();
            let fh = case.earth_field - up * up.dot(&case.earth_field);
            let h: Vec<f64> = (0..rec.len())
                .map(|k| {
                    let mw = rec.truth.orientation[k] * Vector3::from(mag.mag[k]);
                    let mh = mw - up * up.dot(&mw);
                    up.dot(&fh.cross(&mh)).atan2(fh.dot(&mh)).to_degrees()
                })
                .collect();
            let rest: Vec<f64> = (0..rec.len()).filter(|&k| rec.time[k] <= eval::REST_S - 0.5).map(|k| h[k]).collect();
            let h0 = rest.iter().sum::<f64>() / rest.len() as f64;
            let err: Vec<f64> = h.iter().map(|x| (x - h0).abs()).collect();
            let above = 100.0 * err.iter().filter(|&&x| x > 1.0).count() as f64 / err.len() as f64;
            let rms = (err.iter().map(|x| x * x).sum::<f64>() / err.len() as f64).sqrt();
            line += &format!(" s{s} {rms:.2}° {above:.0}%");
        }
        println!("{line}");
    }
}
