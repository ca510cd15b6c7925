//! Trajectory and wrench CSV files: exact round trips, column order, filtered differentiation against analytic
//! derivatives (sinusoids, a base spinning about a tilted axis on a parabola, a motion built with
//! `model::integrate`), and every error the readers report, with its file, line and column.

mod common;

use common::rng::Rng;
use dynid::Error;
use dynid::io::csv::{
    DerivativeSource, DifferentiationOptions, TrajectoryReadOptions, WrenchReadOptions, WrenchSeries, check_same_times,
    parse_trajectory, parse_wrench, read_trajectory, read_wrench, trajectory_columns, trajectory_to_csv, wrench_to_csv,
    write_trajectory, write_wrench,
};
use dynid::model::{self, JointKind, Model, Trajectory, UrdfOptions, integrate};
use dynid::signal::lowpass_derivative;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn data_path(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn arm6() -> Model {
    model::builtin("arm6").unwrap()
}

fn tree36(floating: bool) -> Model {
    let options = UrdfOptions { floating_base: floating, ..UrdfOptions::default() };
    model::from_urdf_file(&data_path("tests/data/tree36.urdf"), &options).expect("tree36.urdf loads")
}

/// A fresh, empty directory for this test's files.
fn out_dir(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("io_csv").join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn opts() -> TrajectoryReadOptions {
    TrajectoryReadOptions::default()
}

fn assert_bits_eq(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(x.to_bits(), y.to_bits(), "{what}[{i}]: {x:?} != {y:?}");
    }
}

fn assert_same_trajectory(a: &Trajectory, b: &Trajectory) {
    assert_eq!((a.nq, a.nv), (b.nq, b.nv));
    assert_bits_eq("time", &a.time, &b.time);
    assert_bits_eq("q", &a.q, &b.q);
    assert_bits_eq("v", &a.v, &b.v);
    assert_bits_eq("a", &a.a, &b.a);
}

/// Values that stress shortest round-trip formatting: thirds, tenths, signed zero, subnormals, extremes.
fn awkward(rng: &mut Rng) -> f64 {
    match rng.next_u64() % 8 {
        0 => 1.0 / 3.0,
        1 => -0.0,
        2 => 5e-324,
        3 => -1.7976931348623157e308,
        4 => 0.1 + 0.2,
        5 => rng.normal() * 1e-9,
        6 => rng.normal() * 1e12,
        _ => rng.normal(),
    }
}

/// A random trajectory with non-uniform times (v and a are given, so nothing needs a uniform rate).
fn random_trajectory(m: &Model, n: usize, rng: &mut Rng) -> Trajectory {
    let mut traj = Trajectory::new(m);
    let mut t = rng.range(-5.0, 5.0);
    for _ in 0..n {
        t += rng.range(1e-4, 0.1);
        let mut q: Vec<f64> = (0..m.nq()).map(|_| awkward(rng)).collect();
        for j in m.joints().iter().filter(|j| j.kind == JointKind::FreeFlyer) {
            let r = UnitQuaternion::from_scaled_axis(Vector3::new(rng.normal(), rng.normal(), rng.normal()));
            q[j.q_index + 3..j.q_index + 7].copy_from_slice(&[r.w, r.i, r.j, r.k]);
        }
        let v: Vec<f64> = (0..m.nv()).map(|_| awkward(rng)).collect();
        let a: Vec<f64> = (0..m.nv()).map(|_| awkward(rng)).collect();
        traj.push(t, &q, &v, &a).unwrap();
    }
    traj
}

/// Reorders the columns of simple CSV text (no quoting) by `perm` (new column i = old column perm[i]), keeping
/// only the columns whose names pass `keep`.
fn shuffle_columns(text: &str, perm: &[usize], keep: impl Fn(&str) -> bool) -> String {
    let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
    let cols: Vec<usize> = perm.iter().copied().filter(|&c| keep(rows[0][c])).collect();
    let mut out = String::new();
    for r in &rows {
        out.push_str(&cols.iter().map(|&c| r[c]).collect::<Vec<_>>().join(","));
        out.push('\n');
    }
    out
}

fn permutation(n: usize, rng: &mut Rng) -> Vec<usize> {
    let mut p: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        p.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
    }
    p
}

/// CSV text with `time` and the position columns only, positions from `q_of(t)` at `n` samples of `fs` Hz.
fn positions_csv(m: &Model, fs: f64, n: usize, q_of: impl Fn(f64) -> Vec<f64>) -> String {
    let names = trajectory_columns(m).unwrap();
    let mut text = format!("time,{}\n", names.positions.join(","));
    for i in 0..n {
        let t = i as f64 / fs;
        let q = q_of(t);
        text.push_str(&format!("{t:?}"));
        for x in q {
            text.push_str(&format!(",{x:?}"));
        }
        text.push('\n');
    }
    text
}

fn message(r: Result<impl std::fmt::Debug, Error>) -> String {
    r.expect_err("an error was expected").to_string()
}

// ---------------------------------------------------------------------------------------------------------------
// Round trips
// ---------------------------------------------------------------------------------------------------------------

#[test]
fn fixed_base_trajectory_round_trips_exactly() {
    let m = arm6();
    let mut rng = Rng::new(1);
    let traj = random_trajectory(&m, 40, &mut rng);
    let dir = out_dir("fixed_base_round_trip");
    let path = dir.join("arm6.csv");
    write_trajectory(&path, &m, &traj).unwrap();
    let back = read_trajectory(&path, &m, &opts()).unwrap();
    assert_eq!((back.velocities, back.accelerations), (DerivativeSource::Read, DerivativeSource::Read));
    assert_same_trajectory(&traj, &back.trajectory);
    // The header is the documented one, and the atomic write left no temporary file behind.
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.starts_with(
            "time,shoulder_1,shoulder_2,shoulder_3,elbow,forearm_rotation,wrist,d_shoulder_1,d_shoulder_2,"
        )
    );
    assert!(text.lines().next().unwrap().ends_with(",dd_forearm_rotation,dd_wrist"));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
}

#[test]
fn floating_base_trajectory_round_trips_exactly() {
    let m = tree36(true);
    assert_eq!((m.nq(), m.nv()), (43, 42));
    let mut rng = Rng::new(2);
    let traj = random_trajectory(&m, 25, &mut rng);
    let path = out_dir("floating_base_round_trip").join("tree36.csv");
    write_trajectory(&path, &m, &traj).unwrap();
    let back = read_trajectory(&path, &m, &opts()).unwrap();
    assert_same_trajectory(&traj, &back.trajectory);
    let header = std::fs::read_to_string(&path).unwrap().lines().next().unwrap().to_string();
    assert!(header.starts_with("time,base_px,base_py,base_pz,base_qw,base_qx,base_qy,base_qz,"), "{header}");
    for name in ["base_dx", "base_wz", "base_ddx", "base_dwz", "d_l_knee", "dd_r_shoulder_elev"] {
        assert!(header.split(',').any(|c| c == name), "{name} missing from {header}");
    }
}

#[test]
fn free_flyer_columns_are_named_base_whatever_the_joint_is_called() {
    let options = UrdfOptions { floating_base: true, floating_base_name: "root".into(), ..Default::default() };
    let m = model::from_urdf_file(&data_path("tests/data/tree36.urdf"), &options).unwrap();
    let names = trajectory_columns(&m).unwrap();
    assert_eq!(&names.positions[..7], &["base_px", "base_py", "base_pz", "base_qw", "base_qx", "base_qy", "base_qz"]);
    let mut rng = Rng::new(3);
    let traj = random_trajectory(&m, 5, &mut rng);
    let text = trajectory_to_csv(&m, &traj).unwrap();
    let back = parse_trajectory(&text, "root.csv", &m, &opts()).unwrap();
    assert_same_trajectory(&traj, &back.trajectory);
    // A file that used the joint's name gets a hint.
    let bad = text.replacen("base_px", "root_px", 1);
    let e = message(parse_trajectory(&bad, "root.csv", &m, &opts()));
    assert!(e.starts_with("root.csv:1: root_px: unknown column for model tree36"), "{e}");
    assert!(e.contains("named base_* whatever its joint is called"), "{e}");
}

#[test]
fn column_order_does_not_matter() {
    let mut rng = Rng::new(4);
    for m in [arm6(), tree36(true)] {
        let traj = random_trajectory(&m, 10, &mut rng);
        let text = trajectory_to_csv(&m, &traj).unwrap();
        let ncols = text.lines().next().unwrap().split(',').count();
        assert_eq!(ncols, 1 + m.nq() + 2 * m.nv());
        let shuffled = shuffle_columns(&text, &permutation(ncols, &mut rng), |_| true);
        assert_ne!(shuffled.lines().next(), text.lines().next());
        let back = parse_trajectory(&shuffled, "shuffled.csv", &m, &opts()).unwrap();
        assert_same_trajectory(&traj, &back.trajectory);
    }
}

#[test]
fn wrench_round_trips_exactly_in_any_column_order() {
    let mut rng = Rng::new(5);
    let mut w = WrenchSeries::default();
    for k in 0..30 {
        w.time.push(k as f64 * 0.001 + 0.1);
        w.values.push(std::array::from_fn(|_| awkward(&mut rng)));
    }
    let path = out_dir("wrench_round_trip").join("plates.csv");
    write_wrench(&path, &w).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("time,fx,fy,fz,mx,my,mz\n"));
    let back = read_wrench(&path, &WrenchReadOptions::default()).unwrap();
    assert_eq!(back, w);
    assert_bits_eq("wrench time", &back.time, &w.time);
    assert_bits_eq("wrench values", back.values.as_flattened(), w.values.as_flattened());
    let shuffled = shuffle_columns(&text, &[6, 2, 0, 4, 1, 5, 3], |_| true);
    assert_eq!(shuffled.lines().next(), Some("mz,fy,time,mx,fx,my,fz"));
    let back = parse_wrench(&shuffled, "shuffled.csv", &WrenchReadOptions::default()).unwrap();
    assert_bits_eq("shuffled wrench", back.values.as_flattened(), w.values.as_flattened());
    let m = back.to_matrix();
    assert_eq!((m.nrows(), m.ncols()), (30, 6));
    assert_eq!(m[(7, 3)].to_bits(), w.values[7][3].to_bits());
}

#[test]
fn wrench_file_with_bom_crlf_spaces_and_blank_line() {
    let path = data_path("tests/data/csv/wrench_bom_crlf.csv");
    let w = read_wrench(&path, &WrenchReadOptions::default()).unwrap();
    assert_eq!(w.time, vec![0.0, 0.001]);
    assert_eq!(w.values, vec![[1.0, 2.0, 10.5, 5.0, 4e-3, -3.25], [1.5, 2.5, 11.5, 5.5, 4.5, -3.5]]);
}

// ---------------------------------------------------------------------------------------------------------------
// Differentiation
// ---------------------------------------------------------------------------------------------------------------

/// Sinusoids q_j = A_j sin(2π f_j t + φ_j) with f_j ≤ 1.5 Hz, well below the 10 Hz cutoff.
///
/// Tolerance, 1 s away from the ends: the zero-phase filter's edge transient decays with its slowest pole's time
/// constant, 1/(2π·10 Hz·sin(π/8)) = 42 ms, from a few percent at the first sample to below 1e-9 after 1 s (it
/// is still ~1e-4 at 0.5 s). What remains is the central difference's error: for sin(ωt) sampled every h it
/// returns (sin(ωh)/h)·cos(ωt), a relative error of (ωh)²/6 ≈ 5.9e-5 at 1.5 Hz and 500 Hz, twice that after the
/// second differentiation; the filter's |H|² = 1/(1 + (f/fc)⁸) departs from 1 by 3e-7 at most. The tolerance is
/// 1.5 × the predicted error + 1e-6 (of A·ω for v, of A·ω² for a).
#[test]
fn sinusoids_give_their_analytic_velocities_and_accelerations() {
    let (fs, n) = (500.0, 2501);
    let h = 1.0 / fs;
    for m in [arm6(), tree36(false)] {
        let nq = m.nq();
        let mut rng = Rng::new(6);
        let amp: Vec<f64> = (0..nq).map(|_| rng.range(0.1, 1.0)).collect();
        let freq: Vec<f64> = (0..nq).map(|_| rng.range(0.2, 1.5)).collect();
        let phase: Vec<f64> = (0..nq).map(|_| rng.range(0.0, 2.0 * PI)).collect();
        let w = |j: usize| 2.0 * PI * freq[j];
        let text = positions_csv(&m, fs, n, |t| (0..nq).map(|j| amp[j] * (w(j) * t + phase[j]).sin()).collect());
        let file = parse_trajectory(&text, "sines.csv", &m, &opts()).unwrap();
        assert_eq!(file.velocities, DerivativeSource::Differentiated);
        assert_eq!(file.accelerations, DerivativeSource::Differentiated);
        let traj = &file.trajectory;
        let (mut worst_v, mut worst_a) = (0.0f64, 0.0f64);
        for k in (fs as usize)..(n - fs as usize) {
            let t = traj.time[k];
            let (q, v, a) = traj.sample(k);
            for j in 0..nq {
                let arg = w(j) * t + phase[j];
                assert_eq!(q[j], amp[j] * arg.sin(), "positions are kept as read");
                let cd = (w(j) * h).powi(2) / 6.0;
                let (ev, ea) =
                    ((v[j] - amp[j] * w(j) * arg.cos()).abs(), (a[j] + amp[j] * w(j).powi(2) * arg.sin()).abs());
                let (tv, ta) = (amp[j] * w(j) * (1.5 * cd + 1e-6), amp[j] * w(j).powi(2) * (3.0 * cd + 1e-6));
                assert!(ev <= tv, "{}: joint {j} at t = {t}: velocity error {ev:e} > {tv:e}", m.name());
                assert!(ea <= ta, "{}: joint {j} at t = {t}: acceleration error {ea:e} > {ta:e}", m.name());
                worst_v = worst_v.max(ev / tv);
                worst_a = worst_a.max(ea / ta);
            }
        }
        // The bound is not vacuous: the worst errors use a good part of it.
        assert!(worst_v > 0.3 && worst_a > 0.3, "{}: worst/tolerance {worst_v} {worst_a}", m.name());
    }
}

#[test]
fn joint_velocities_are_exactly_lowpass_derivative() {
    let m = arm6();
    let (fs, n) = (200.0, 300);
    let text =
        positions_csv(&m, fs, n, |t| (0..6).map(|j| (t * (1.0 + j as f64)).sin() + 0.01 * (37.0 * t).cos()).collect());
    let options = TrajectoryReadOptions {
        differentiation: DifferentiationOptions { cutoff_hz: 6.0, order: 2 },
        ..TrajectoryReadOptions::default()
    };
    let traj = parse_trajectory(&text, "x.csv", &m, &options).unwrap().trajectory;
    for j in 0..6 {
        let q: Vec<f64> = (0..n).map(|k| traj.sample(k).0[j]).collect();
        let v: Vec<f64> = (0..n).map(|k| traj.sample(k).1[j]).collect();
        let a: Vec<f64> = (0..n).map(|k| traj.sample(k).2[j]).collect();
        let v_expected = lowpass_derivative(&q, fs, 6.0, 2).unwrap();
        assert_bits_eq("v", &v, &v_expected);
        assert_bits_eq("a", &a, &lowpass_derivative(&v_expected, fs, 6.0, 2).unwrap());
    }
}

/// The world-from-base quaternion of a base spinning at `rate` rad/s about the world axis `axis` from `q0`.
fn spin(axis: Vector3<f64>, rate: f64, q0: UnitQuaternion<f64>, t: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(axis.normalize() * rate * t) * q0
}

/// A base rotating at a constant 1.7 rad/s about the tilted world axis (1, −2, 3)/√14 while its origin moves on a
/// parabola p = p0 + u·t + ½·g·t²; the joints stay still.
///
/// Tolerances, 1 s away from the ends (where the filter's edge transient has decayed, see above): the zero-phase
/// Butterworth passes polynomials of degree < 8 and the 0.14 Hz quaternion unchanged, and central differences
/// are exact for the parabola, so ṗ is exact up to rounding (1e-8 m/s); they scale the quaternion's rate by
/// sin(Ωh/2)/(Ωh/2), a relative error of (Ωh/2)²/6 = 4.8e-7 at 1.7 rad/s and 500 Hz, i.e. 8.2e-7 rad/s
/// (1.5e-6 allowed). p̈ differentiates twice positions of up to 130 m, whose rounding (~1e-14 m, amplified by
/// the filter's sections) is divided by h² = 4e-6 s²: 1e-5 m/s² allowed (2.8e-7 seen); ω̇ likewise from O(1)
/// quaternions: 1e-7 rad/s².
#[test]
fn base_spinning_about_a_tilted_axis_on_a_parabola() {
    let m = tree36(true);
    let (fs, n) = (500.0, 2501);
    let axis = Vector3::new(1.0, -2.0, 3.0);
    let rate = 1.7;
    let omega = axis.normalize() * rate;
    let q0 = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
    let (p0, u, g) = (Vector3::new(0.1, -0.4, 0.9), Vector3::new(0.5, 0.2, 1.5), Vector3::new(0.3, -0.1, -9.81));
    let base = |t: f64| {
        let p = p0 + u * t + g * (t * t / 2.0);
        let r = spin(axis, rate, q0, t);
        [p.x, p.y, p.z, r.w, r.i, r.j, r.k]
    };
    let text = positions_csv(&m, fs, n, |t| {
        let mut q = m.neutral_configuration();
        q[..7].copy_from_slice(&base(t));
        q
    });
    let traj = parse_trajectory(&text, "spin.csv", &m, &opts()).unwrap().trajectory;
    for k in (fs as usize)..(n - fs as usize) {
        let t = traj.time[k];
        let (_, v, a) = traj.sample(k);
        let pd = u + g * t;
        for i in 0..3 {
            assert!((v[i] - pd[i]).abs() < 1e-8, "t = {t}: base_d{i} {} vs {}", v[i], pd[i]);
            assert!((v[3 + i] - omega[i]).abs() < 1.5e-6, "t = {t}: base_w{i} {} vs {}", v[3 + i], omega[i]);
            assert!((a[i] - g[i]).abs() < 1e-5, "t = {t}: base_dd{i} {} vs {}", a[i], g[i]);
            assert!(a[3 + i].abs() < 1e-7, "t = {t}: base_dw{i} {} vs 0", a[3 + i]);
        }
        assert!(v[6..].iter().chain(&a[6..]).all(|x| x.abs() < 1e-9), "still joints move at t = {t}");
    }
}

/// q and −q are the same rotation: a file whose quaternion changes sign from row to row (as some exporters do)
/// must give exactly the derivatives of the sign-continuous file.
#[test]
fn quaternion_sign_flips_do_not_change_the_angular_velocity() {
    let m = tree36(true);
    let (fs, n) = (200.0, 200);
    let axis = Vector3::new(0.2, 0.9, -0.4);
    let q0 = UnitQuaternion::from_euler_angles(-0.5, 0.1, 2.0);
    let make = |flip: bool| {
        positions_csv(&m, fs, n, |t| {
            let mut q = m.neutral_configuration();
            let r = spin(axis, 3.0, q0, t);
            let s = if flip && ((t * fs).round() as usize) % 3 == 1 { -1.0 } else { 1.0 };
            q[3..7].copy_from_slice(&[s * r.w, s * r.i, s * r.j, s * r.k]);
            q
        })
    };
    let smooth = parse_trajectory(&make(false), "smooth.csv", &m, &opts()).unwrap().trajectory;
    let flipped = parse_trajectory(&make(true), "flipped.csv", &m, &opts()).unwrap().trajectory;
    assert_ne!(smooth.q, flipped.q, "the flipped file does flip");
    assert_bits_eq("v", &smooth.v, &flipped.v);
    assert_bits_eq("a", &smooth.a, &flipped.a);
    let w = smooth.sample(n / 2).1;
    assert!((Vector3::new(w[3], w[4], w[5]) - axis.normalize() * 3.0).norm() < 1e-4);
}

/// ω = 2·vec(q̇ ⊗ q̄) agrees with `model::integrate`: build the base orientation by integrating a time-varying
/// world-axes ω(t) with `integrate` (ω at mid-step, 1 kHz), read the positions back, and compare the
/// differentiated ω with ω(t); then step each sample with `integrate` and its differentiated v and land on the
/// next sample. 1 s away from the ends (filter transient, see above), the integrated motion (ω held constant
/// over each step, composed as exponentials) differs from ω(t) by O(h²·(|ω̈| + |ω||ω̇|)) and central differences
/// add O(h²·|ω̈|), about 1e-6 rad/s at h = 1 ms (3.7e-7 seen): 2e-6 allowed. A wrong convention (body-axes ω,
/// q̄ ⊗ q̇, a missing factor 2) gives errors of order |ω| ≈ 1 rad/s. The step with `integrate` uses ω(t_k)
/// where the file used ω(t_k + h/2): the quaternions differ by h²·|ω̇|/4 ≤ 4.5e-7 (2.6e-7 seen): 1e-6 allowed.
#[test]
fn angular_velocity_agrees_with_model_integrate() {
    let m = tree36(true);
    let (fs, n) = (1000.0, 3001);
    let h = 1.0 / fs;
    let omega_of =
        |t: f64| Vector3::new(0.8 * (1.3 * t).sin(), 0.5 * (0.7 * t).cos() - 0.2, 1.1 + 0.3 * (2.0 * t).sin());
    let mut q = m.neutral_configuration();
    q[..7].copy_from_slice(&[0.0, 0.0, 1.0, 0.6, 0.0, 0.8, 0.0]);
    let mut configurations = Vec::with_capacity(n);
    let mut v = vec![0.0; m.nv()];
    for k in 0..n {
        configurations.push(q.clone());
        let w = omega_of((k as f64 + 0.5) * h);
        v[..6].copy_from_slice(&[0.1, 0.0, 0.0, w.x, w.y, w.z]);
        let mut next = q.clone();
        integrate(&m, &q, &v, h, &mut next).unwrap();
        q = next;
    }
    let text = positions_csv(&m, fs, n, |t| configurations[(t * fs).round() as usize].clone());
    let traj = parse_trajectory(&text, "integrated.csv", &m, &opts()).unwrap().trajectory;
    let mut next = vec![0.0; m.nq()];
    for k in 1000..n - 1000 {
        let (qk, vk, _) = traj.sample(k);
        let w = omega_of(k as f64 * h);
        let err = (Vector3::new(vk[3], vk[4], vk[5]) - w).norm();
        assert!(err < 2e-6, "sample {k}: ω error {err:e}");
        assert!((vk[0] - 0.1).abs() < 1e-9 && vk[1] == 0.0, "sample {k}: base_dx {}, base_dy {}", vk[0], vk[1]);
        integrate(&m, qk, vk, h, &mut next).unwrap();
        let (q1, _, _) = traj.sample(k + 1);
        let (a, b) = (Quaternion::new(next[3], next[4], next[5], next[6]), Quaternion::new(q1[3], q1[4], q1[5], q1[6]));
        assert!((a - b).norm() < 1e-6, "sample {k}: integrate(q, v, h) is {:e} from the next sample", (a - b).norm());
    }
}

#[test]
fn read_velocities_are_kept_and_accelerations_differentiated_from_them() {
    let m = arm6();
    let (fs, n) = (100.0, 100);
    let mut traj = Trajectory::new(&m);
    for k in 0..n {
        let t = k as f64 / fs;
        let q: Vec<f64> = (0..6).map(|j| (t + j as f64).sin()).collect();
        let v: Vec<f64> = (0..6).map(|j| (t + j as f64).cos()).collect();
        traj.push(t, &q, &v, &[9.0; 6]).unwrap();
    }
    let text = trajectory_to_csv(&m, &traj).unwrap();
    let ncols = 1 + 6 * 3;
    let no_a = shuffle_columns(&text, &(0..ncols).collect::<Vec<_>>(), |c| !c.starts_with("dd_"));
    let file = parse_trajectory(&no_a, "no_a.csv", &m, &opts()).unwrap();
    assert_eq!((file.velocities, file.accelerations), (DerivativeSource::Read, DerivativeSource::Differentiated));
    assert_bits_eq("v", &file.trajectory.v, &traj.v);
    let v0: Vec<f64> = (0..n).map(|k| traj.sample(k).1[0]).collect();
    let a0: Vec<f64> = (0..n).map(|k| file.trajectory.sample(k).2[0]).collect();
    assert_bits_eq("a", &a0, &lowpass_derivative(&v0, fs, 10.0, 4).unwrap());
    // Velocities absent, accelerations given: the other way round.
    let no_v = shuffle_columns(&text, &(0..ncols).collect::<Vec<_>>(), |c| !c.starts_with("d_"));
    let file = parse_trajectory(&no_v, "no_v.csv", &m, &opts()).unwrap();
    assert_eq!((file.velocities, file.accelerations), (DerivativeSource::Differentiated, DerivativeSource::Read));
    assert!(file.trajectory.a.iter().all(|&a| a == 9.0));
}

#[test]
fn quaternions_within_tolerance_are_normalised() {
    let m = tree36(true);
    let mut rng = Rng::new(7);
    let traj = random_trajectory(&m, 3, &mut rng);
    let mut text = trajectory_to_csv(&m, &traj).unwrap();
    // Scale the second row's quaternion by 1.0005 (norm error 5e-4 < 1e-3).
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut fields: Vec<String> = lines[2].split(',').map(str::to_string).collect();
    for f in &mut fields[4..8] {
        *f = format!("{:?}", f.parse::<f64>().unwrap() * 1.0005);
    }
    lines[2] = fields.join(",");
    text = lines.join("\n");
    let back = parse_trajectory(&text, "scaled.csv", &m, &opts()).unwrap().trajectory;
    let q = back.sample(1).0;
    let norm = q[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() < 1e-15, "norm {norm}");
    for (x, y) in q[3..7].iter().zip(&traj.sample(1).0[3..7]) {
        assert!((x - y).abs() < 1e-15, "{x} vs {y}");
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------------------------

const ARM6_HEADER: &str = "time,shoulder_1,shoulder_2,shoulder_3,elbow,forearm_rotation,wrist";

fn arm6_text(rows: &[&str]) -> String {
    let mut s = format!("{ARM6_HEADER}\n");
    for r in rows {
        s.push_str(r);
        s.push('\n');
    }
    s
}

#[test]
fn values_that_are_not_finite_numbers_name_file_line_and_column() {
    let path = data_path("tests/data/csv/arm6_bad_value.csv");
    let e = read_trajectory(&path, &arm6(), &opts()).unwrap_err();
    match &e {
        Error::Csv { file, line, column, .. } => {
            assert_eq!((file.as_str(), *line, column.as_str()), (path.display().to_string().as_str(), 3, "elbow"));
        }
        other => panic!("expected a CSV error, got {other:?}"),
    }
    assert_eq!(e.to_string(), format!("{}:3: elbow: \"1.2.3\" is not a finite number", path.display()));
    for bad in ["nan", "inf", "-infinity", "", "1e400", "0x10", "1,5"] {
        let row = format!("0.5,0,0,0,0,{bad},0");
        let text = arm6_text(&["0,0,0,0,0,0,0", &row]);
        let e = message(parse_trajectory(&text, "inline.csv", &arm6(), &opts()));
        let expected = if bad == "1,5" {
            "inline.csv:3: the row has 8 fields but the header has 7".to_string()
        } else {
            format!("inline.csv:3: forearm_rotation: {bad:?} is not a finite number")
        };
        assert_eq!(e, expected, "value {bad:?}");
    }
    let e = message(parse_wrench(
        "time,fx,fy,fz,mx,my,mz\n0,1,2,3,4,5,6\n1,1,2,oops,4,5,6\n",
        "w.csv",
        &Default::default(),
    ));
    assert_eq!(e, "w.csv:3: fz: \"oops\" is not a finite number");
}

#[test]
fn ragged_rows_empty_files_and_headers_without_data() {
    let path = data_path("tests/data/csv/arm6_ragged.csv");
    let e = message(read_trajectory(&path, &arm6(), &opts()));
    // Line 4 is blank (skipped): the short row is line 5.
    assert_eq!(e, format!("{}:5: the row has 6 fields but the header has 7", path.display()));

    let path = data_path("tests/data/csv/empty.csv");
    let e = message(read_trajectory(&path, &arm6(), &opts()));
    assert!(e.starts_with(&format!("{}:1: the file is empty; expected a header row", path.display())), "{e}");
    let e = message(read_wrench(&path, &WrenchReadOptions::default()));
    assert!(e.starts_with(&format!("{}:1: the file is empty", path.display())), "{e}");

    let e = message(parse_trajectory(&arm6_text(&[]), "header_only.csv", &arm6(), &opts()));
    assert_eq!(e, "header_only.csv:1: the file has a header row but no data rows");
    let e = message(parse_wrench("time,fx,fy,fz,mx,my,mz\r\n", "w.csv", &Default::default()));
    assert_eq!(e, "w.csv:1: the file has a header row but no data rows");

    // Line numbers count every line break (\n, \r\n, a lone \r), blank lines and leading blank lines included.
    let rows = "0,0,0,0,0,0,0\r\n\r\n\r\n0.01,0,0,0,x,0,0\r\n";
    let e = message(parse_trajectory(&format!("\r\n\r\n{ARM6_HEADER}\r\n{rows}"), "crlf.csv", &arm6(), &opts()));
    assert_eq!(e, "crlf.csv:7: elbow: \"x\" is not a finite number");
    let e = message(parse_trajectory(&format!("{ARM6_HEADER}\r0\r\r0.01,1\r"), "cr.csv", &arm6(), &opts()));
    assert_eq!(e, "cr.csv:2: the row has 1 field but the header has 7");
    let e = message(parse_trajectory(&format!("\n\n{ARM6_HEADER},{ARM6_HEADER}"), "dup.csv", &arm6(), &opts()));
    assert!(e.starts_with("dup.csv:3: time: the column appears twice in the header (fields 1 and 8)"), "{e}");

    let e = message(read_trajectory(Path::new("/nonexistent/dir/walk.csv"), &arm6(), &opts()));
    assert!(e.starts_with("/nonexistent/dir/walk.csv: "), "{e}");
}

#[test]
fn unknown_columns_are_errors_unless_ignored() {
    let m = arm6();
    let text = "time,shoulder_1,shoulder_2,shoulder_3,elbow,forearm_rotation,wrist,label,knee\n0,0,0,0,0,0,0,a,b\n";
    let e = message(parse_trajectory(text, "extra.csv", &m, &opts()));
    assert!(
        e.starts_with("extra.csv:1: label, knee: unknown columns for model arm6, whose columns are time, shoulder_1"),
        "{e}"
    );
    assert!(e.contains("set ignore_extra_columns"), "{e}");
    // Ignored columns are not parsed (they may hold text).
    let traj = rows_needing_no_differentiation(&m, text);
    assert_eq!(traj.len(), 1);

    // Hints: base_* on a fixed-base model, a fixed joint's name.
    let text = format!("{ARM6_HEADER},base_px,palm_fixed\n0,0,0,0,0,0,0,1,2\n");
    let e = message(parse_trajectory(&text, "hints.csv", &m, &opts()));
    assert!(e.starts_with("hints.csv:1: base_px, palm_fixed: unknown columns"), "{e}");
    assert!(e.contains("model arm6 has no free-flyer joint, so it takes no base_* columns"), "{e}");
    assert!(e.contains("joint \"palm_fixed\" is fixed and takes no column"), "{e}");

    let e = message(parse_wrench("time,fx,fy,fz,mx,my,mz,cop_x\n0,1,2,3,4,5,6,7\n", "w.csv", &Default::default()));
    assert!(
        e.starts_with("w.csv:1: cop_x: unknown column; a wrench file has the columns time, fx, fy, fz, mx, my, mz"),
        "{e}"
    );
    let w = parse_wrench(
        "time,fx,fy,fz,mx,my,mz,cop_x\n0,1,2,3,4,5,6,x\n",
        "w.csv",
        &WrenchReadOptions { ignore_extra_columns: true, ..Default::default() },
    )
    .unwrap();
    assert_eq!(w.values, vec![[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]]);
}

/// Reads `text` with `ignore_extra_columns`, giving the velocity and acceleration columns so that one row is
/// enough (differentiation would need 16).
fn rows_needing_no_differentiation(m: &Model, text: &str) -> Trajectory {
    let names = trajectory_columns(m).unwrap();
    let mut lines = text.lines();
    let mut out =
        format!("{},{},{}\n", lines.next().unwrap(), names.velocities.join(","), names.accelerations.join(","));
    for l in lines {
        out.push_str(&format!("{l},{}\n", vec!["0"; 2 * m.nv()].join(",")));
    }
    let options = TrajectoryReadOptions { ignore_extra_columns: true, ..TrajectoryReadOptions::default() };
    parse_trajectory(&out, "extra.csv", m, &options).unwrap().trajectory
}

#[test]
fn missing_and_duplicated_columns() {
    let m = arm6();
    let e = message(parse_trajectory(
        "time,shoulder_1,shoulder_2,shoulder_3,wrist\n0,0,0,0,0\n",
        "missing.csv",
        &m,
        &opts(),
    ));
    assert!(e.starts_with("missing.csv:1: elbow, forearm_rotation: missing columns for model arm6"), "{e}");
    let e = message(parse_trajectory(
        "shoulder_1,shoulder_2,shoulder_3,elbow,forearm_rotation,wrist\n0,0,0,0,0,0\n",
        "no_time.csv",
        &m,
        &opts(),
    ));
    assert!(e.starts_with("no_time.csv:1: time: missing column for model arm6"), "{e}");
    // A floating-base model needs the seven base columns.
    let mf = tree36(true);
    let names = trajectory_columns(&mf).unwrap();
    let header: Vec<&str> = names.positions.iter().map(String::as_str).filter(|c| *c != "base_qy").collect();
    let e = message(parse_trajectory(&format!("time,{}\n", header.join(",")), "nobase.csv", &mf, &opts()));
    assert!(e.starts_with("nobase.csv:1: base_qy: missing column for model tree36"), "{e}");

    let text = "time,shoulder_1,shoulder_2,shoulder_3,elbow,forearm_rotation,wrist,elbow\n0,0,0,0,0,0,0,0\n";
    let e = message(parse_trajectory(text, "dup.csv", &m, &opts()));
    assert_eq!(e, "dup.csv:1: elbow: the column appears twice in the header (fields 5 and 8)");
    let e = message(parse_wrench("time,fx,fy,fz,mx,my,mz,fx\n", "w.csv", &Default::default()));
    assert_eq!(e, "w.csv:1: fx: the column appears twice in the header (fields 2 and 8)");
    let e = message(parse_wrench("time,fx,fy,mx,my\n0,1,2,3,4\n", "w.csv", &Default::default()));
    assert!(e.starts_with("w.csv:1: fz, mz: missing columns; a wrench file has the columns"), "{e}");
}

#[test]
fn velocity_and_acceleration_columns_come_as_complete_sets() {
    let m = arm6();
    let text = format!("{ARM6_HEADER},d_shoulder_1,d_elbow\n0,0,0,0,0,0,0,0,0\n");
    let e = message(parse_trajectory(&text, "partial.csv", &m, &opts()));
    assert!(
        e.starts_with(
            "partial.csv:1: d_shoulder_2, d_shoulder_3, d_forearm_rotation, d_wrist: missing velocity columns: \
             velocity columns come as a complete set (6 for model arm6) or not at all"
        ),
        "{e}"
    );
    assert!(e.contains("the file has 2 of them"), "{e}");
    let mf = tree36(true);
    let names = trajectory_columns(&mf).unwrap();
    let mut header = vec!["time".to_string()];
    header.extend(names.positions.iter().cloned());
    header.extend(names.accelerations.iter().filter(|c| *c != "base_dwy").cloned());
    let e = message(parse_trajectory(&format!("{}\n", header.join(",")), "partial_a.csv", &mf, &opts()));
    assert!(e.starts_with("partial_a.csv:1: base_dwy: missing acceleration column: acceleration columns come"), "{e}");
    assert!(e.contains("(42 for model tree36)") && e.contains("the file has 41 of them"), "{e}");
}

#[test]
fn times_must_increase() {
    let text = arm6_text(&["0,0,0,0,0,0,0", "0.01,0,0,0,0,0,0", "0.01,0,0,0,0,0,0"]);
    let e = message(parse_trajectory(&text, "t.csv", &arm6(), &opts()));
    assert_eq!(
        e,
        "t.csv:4: time: time 0.01 s does not increase (the row before has 0.01 s); times must increase strictly"
    );
    let path = data_path("tests/data/csv/wrench_time_decreases.csv");
    let e = message(read_wrench(&path, &WrenchReadOptions::default()));
    assert!(e.starts_with(&format!("{}:4: time: time 0.001 s does not increase", path.display())), "{e}");
}

#[test]
fn quaternions_off_unit_norm_are_errors() {
    let m = tree36(true);
    let mut rng = Rng::new(8);
    let traj = random_trajectory(&m, 4, &mut rng);
    let text = trajectory_to_csv(&m, &traj).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut fields: Vec<String> = lines[3].split(',').map(str::to_string).collect();
    fields[4..8].clone_from_slice(&["0.5".into(), "0.5".into(), "0.5".into(), "0.4".into()]);
    lines[3] = fields.join(",");
    let e = message(parse_trajectory(&lines.join("\n"), "quat.csv", &m, &opts()));
    let norm = [0.5f64, 0.5, 0.5, 0.4].iter().map(|x| x.powi(2)).sum::<f64>().sqrt();
    assert_eq!(
        e,
        format!(
            "quat.csv:4: base_qw, base_qx, base_qy, base_qz: the quaternion (0.5, 0.5, 0.5, 0.4) has norm {norm}, \
             which differs from 1 by more than 0.001"
        )
    );
    // The writer refuses what the reader would reject.
    let mut bad = traj.clone();
    bad.q[3] = 2.0;
    let e = message(trajectory_to_csv(&m, &bad));
    assert!(e.contains("trajectory base quaternion") && e.contains("sample 0"), "{e}");
}

#[test]
fn differentiation_needs_a_uniform_rate_and_enough_samples() {
    let m = arm6();
    let zeros = |_: usize| vec![0.0; 6];
    // A 10 µs jitter on the 10th data row (line 11) of a 100 Hz file: 1e-3 relative.
    let mut text = positions_csv(&m, 100.0, 50, |_| zeros(0));
    text = text.replacen("\n0.09,", "\n0.09001,", 1);
    let e = message(parse_trajectory(&text, "jitter.csv", &m, &opts()));
    assert!(e.starts_with("jitter.csv:11: time: differentiation needs a uniform sample rate"), "{e}");
    assert!(e.contains("differs from the mean step 0.01 s by 1.000e-3 (relative; at most 1e-6 allowed)"), "{e}");
    // Within 1e-6 relative: accepted.
    let ok = positions_csv(&m, 100.0, 50, |_| zeros(0)).replacen("\n0.09,", "\n0.0900000000005,", 1);
    assert!(parse_trajectory(&ok, "ok.csv", &m, &opts()).is_ok());
    // Non-uniform times are fine when nothing is differentiated.
    let mut rng = Rng::new(9);
    let traj = random_trajectory(&m, 5, &mut rng);
    assert!(parse_trajectory(&trajectory_to_csv(&m, &traj).unwrap(), "r.csv", &m, &opts()).is_ok());

    // Order 4: scipy's padding is 15 samples, so 16 are needed.
    let short = positions_csv(&m, 100.0, 15, |_| zeros(0));
    let e = message(parse_trajectory(&short, "short.csv", &m, &opts()));
    assert!(e.starts_with("short.csv: the file has 15 samples, too few to compute velocities or accelerations"), "{e}");
    assert!(e.contains("pads 15 samples at each end and needs at least 16 samples"), "{e}");
    assert!(parse_trajectory(&positions_csv(&m, 100.0, 16, |_| zeros(0)), "16.csv", &m, &opts()).is_ok());
    let order2 = TrajectoryReadOptions {
        differentiation: DifferentiationOptions { cutoff_hz: 10.0, order: 2 },
        ..TrajectoryReadOptions::default()
    };
    let e = message(parse_trajectory(&positions_csv(&m, 100.0, 5, |_| zeros(0)), "s.csv", &m, &order2));
    assert!(e.contains("5 samples, too few") && e.contains("needs at least 10 samples"), "{e}");

    // A cutoff at or above the Nyquist frequency.
    let e = message(parse_trajectory(&positions_csv(&m, 15.0, 50, |_| zeros(0)), "slow.csv", &m, &opts()));
    assert!(
        e.starts_with("slow.csv: time: the differentiation cutoff 10 Hz must be below the Nyquist frequency 7.5"),
        "{e}"
    );
}

#[test]
fn writers_reject_what_readers_would_reject() {
    let m = arm6();
    let mut traj = Trajectory::new(&m);
    traj.push(0.0, &[0.0; 6], &[0.0; 6], &[0.0; 6]).unwrap();
    traj.push(0.0, &[0.0; 6], &[0.0; 6], &[0.0; 6]).unwrap();
    let path = out_dir("writers_reject").join("t.csv");
    let e = message(write_trajectory(&path, &m, &traj));
    assert!(e.contains("trajectory time") && e.contains("must increase strictly"), "{e}");
    assert!(!path.exists());
    let e = message(write_trajectory(&path, &tree36(false), &traj));
    assert!(e.contains("expected (36, 36), found (6, 6)"), "{e}");
    let w = WrenchSeries { time: vec![0.0, 1.0], values: vec![[0.0; 6]] };
    assert!(message(wrench_to_csv(&w)).contains("expected 2, found 1"));
    let w = WrenchSeries { time: vec![0.0], values: vec![[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0]] };
    assert!(message(wrench_to_csv(&w)).contains("non-finite"));
}

#[test]
fn time_columns_of_two_files_must_agree() {
    let a = [0.0, 0.01, 0.02, 0.03];
    check_same_times(&a, &[0.0, 0.0100009, 0.0199991, 0.03], "walk.csv", "plates.csv").unwrap();
    let e = message(check_same_times(&a, &a[..3], "walk.csv", "plates.csv"));
    assert_eq!(
        e,
        "time columns of walk.csv and plates.csv: walk.csv has 4 samples, plates.csv has 3; they must have the same \
         times"
    );
    let e = message(check_same_times(&a, &[0.0, 0.01, 0.0200011, 0.04], "walk.csv", "plates.csv"));
    assert_eq!(
        e,
        "time columns of walk.csv and plates.csv: sample 2 (line 4): walk.csv has t = 0.02 s, plates.csv has \
         t = 0.0200011 s; they differ by more than 1e-6 s"
    );
    assert!(check_same_times(&[f64::NAN], &[f64::NAN], "a", "b").is_err());
}

#[test]
fn csv_error_display_leaves_out_line_zero_and_empty_column() {
    let e = Error::Csv { file: "f.csv".into(), line: 0, column: String::new(), message: "m".into() };
    assert_eq!(e.to_string(), "f.csv: m");
    let e = Error::Csv { file: "f.csv".into(), line: 7, column: "fx".into(), message: "m".into() };
    assert_eq!(e.to_string(), "f.csv:7: fx: m");
}

#[test]
fn joint_names_that_collide_in_the_format_are_rejected() {
    use dynid::model::ModelBuilder;
    use nalgebra::{Isometry3, Unit};
    let mut b = ModelBuilder::new("clash");
    let axis = JointKind::Revolute { axis: Unit::new_normalize(Vector3::z()) };
    let l1 = b.add_body("l1", None, "x", axis.clone(), Isometry3::identity(), None, None);
    b.add_body("l2", Some(l1), "d_x", axis, Isometry3::identity(), None, None);
    let m = b.build().unwrap();
    let e = message(trajectory_columns(&m));
    assert!(e.starts_with("model clash: its joint names give two trajectory CSV columns the name \"d_x\""), "{e}");
}
