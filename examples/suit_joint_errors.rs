//! Where the IMU suit's kinematics go wrong (issue #16's diagnosis): recognises and IMU-corrects every rep-1
//! recording of a synthetic-lab subject recorded with `--imu-set suit` (`dynid::method::identify_without_mocap`),
//! then compares with the lab's truth (`truth.csv`): per joint the IMUs determine, RMS error, error at the first
//! sample and RMS once that start offset is removed, and the error's parts — its mean over the session (what a
//! session-wide joint offset can model), the recordings' means about it, what varies within a recording — (Euler
//! angles: a shoulder near its gimbal lock reads tens of
//! degrees on massless links while the arm is right); per segment, the world orientation error with the true base,
//! split into heading and inclination, over the motion and at the start; with TRUTH_URDF, the suit rung's segment
//! masses, CoMs and inertias against the tables' and the truth; and what identification sees (the spliced,
//! re-rooted trajectory on the repetition's clock, base included): per recording, the base's mean heading error;
//! per body, orientation, horizontal and vertical offsets.
//!
//! `cargo run --release --example suit_joint_errors -- DB DB_MODEL LAB_DIR MASS HEIGHT SEX [TRUTH_URDF]`
//! (LAB_DIR: the `dynid sim lab` output with `manifest.csv` and `imu_sensors.csv`; docs/identification.md).

use dynid::imu::body::read_sensor_placements;
use dynid::io::csv::{TrajectoryReadOptions, read_trajectory};
use dynid::method::{ImuSetup, MethodOptions, Recording, Subject, identify_without_mocap};
use dynid::model::Model;
use dynid::recognition::database::Database;
use std::collections::BTreeMap;
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(a.len() >= 6, "usage: DB DB_MODEL LAB_DIR MASS HEIGHT SEX [TRUTH_URDF]");
    let db = Database::open(&a[0])?;
    let db_model = Model::load(&a[1], &Default::default())?;
    let lab = PathBuf::from(&a[2]);
    let subject = Subject { mass: a[3].parse()?, height: a[4].parse()?, sex: a[5].clone() };
    let sensors = read_sensor_placements(&lab.join("imu_sensors.csv"))?;
    let manifest = std::fs::read_to_string(lab.join("manifest.csv"))?;
    let mut dirs = Vec::new();
    for line in manifest.lines().skip(1) {
        let path = line.split(',').next().unwrap_or("");
        if path.contains("rep01") {
            dirs.push(lab.join(path));
        }
    }
    let recordings: Vec<Recording> =
        dirs.iter().map(|d| Recording::read(d)?.with_imus(d, &sensors)).collect::<dynid::Result<_>>()?;
    let mut options = MethodOptions { subject: Some(subject.clone()), ..MethodOptions::new(Default::default()) };
    options.imu = Some(ImuSetup::new(sensors));
    let result = identify_without_mocap(&db, &db_model, &recordings, &options, &mut |_, _| {})?;
    let model = &result.model;
    // body -> (sum sq of orientation error relative to the truth, n): the segments' poses, which the dynamics see.
    let mut seg: BTreeMap<String, [f64; 8]> = BTreeMap::new();
    let (mut ws_true, mut ws_est) = (dynid::model::Workspace::new(model), dynid::model::Workspace::new(model));
    // joint -> (sum sq error, n, sum sq of initial errors, motions, sum sq of offset-removed error)
    let mut acc: BTreeMap<String, [f64; 5]> = BTreeMap::new();
    // joint -> per recording (mean error, samples, sum of squares about that mean): the error's parts.
    let mut parts: BTreeMap<String, Vec<(f64, f64, f64)>> = BTreeMap::new();
    for (dir, r) in dirs.iter().zip(&result.recordings) {
        let Some(imu) = &r.imu else { continue };
        let truth = read_trajectory(&dir.join("truth.csv"), model, &TrajectoryReadOptions::default())?.trajectory;
        let s = &imu.body.series;
        let columns: Vec<usize> =
            s.joints.iter().map(|n| Ok(model.joints()[model.joint_id(n)?].q_index)).collect::<dynid::Result<_>>()?;
        for (k, &t) in s.time.iter().enumerate() {
            let p = truth.time.partition_point(|&x| x <= t).clamp(1, truth.len() - 1);
            if (truth.time[p] - t).abs() > 1e-9 && (truth.time[p - 1] - t).abs() > 1e-9 {
                continue; // compare at the truth's own samples only
            }
            let i = if (truth.time[p] - t).abs() <= 1e-9 { p } else { p - 1 };
            let q_true = &truth.q[i * truth.nq..(i + 1) * truth.nq];
            let mut q_est = q_true.to_vec();
            for (c, &qi) in columns.iter().enumerate() {
                q_est[qi] = s.q[k][c];
            }
            dynid::model::forward_kinematics(model, &mut ws_true, q_true)?;
            dynid::model::forward_kinematics(model, &mut ws_est, &q_est)?;
            for (b, body) in model.bodies().iter().enumerate() {
                let (rt, re) = (ws_true.body_poses[b].rotation, ws_est.body_poses[b].rotation);
                let e = rt.angle_to(&re);
                // The error in world axes: its vertical part is heading, the rest inclination.
                let v = (re * rt.inverse()).scaled_axis();
                let a = seg.entry(body.name.clone()).or_default();
                a[0] += e * e;
                a[1] += 1.0;
                a[2] += v.z * v.z;
                a[3] += v.x * v.x + v.y * v.y;
                if k == 0 {
                    a[4] += e * e;
                    a[5] += 1.0;
                    a[6] += v.z * v.z;
                    a[7] += v.x * v.x + v.y * v.y;
                }
            }
        }
        for (c, name) in s.joints.iter().enumerate() {
            let qi = model.joints()[model.joint_id(name)?].q_index;
            let at = |t: f64| {
                let p = truth.time.partition_point(|&x| x <= t).clamp(1, truth.len() - 1);
                let u = ((t - truth.time[p - 1]) / (truth.time[p] - truth.time[p - 1])).clamp(0.0, 1.0);
                truth.q[(p - 1) * truth.nq + qi] * (1.0 - u) + truth.q[p * truth.nq + qi] * u
            };
            let e0 = s.q[0][c] - at(s.time[0]);
            let errs: Vec<f64> = s.time.iter().enumerate().map(|(k, &t)| s.q[k][c] - at(t)).collect();
            let mean = errs.iter().sum::<f64>() / errs.len().max(1) as f64;
            let within = errs.iter().map(|x| (x - mean).powi(2)).sum::<f64>();
            parts.entry(name.clone()).or_default().push((mean, errs.len() as f64, within));
            let e = acc.entry(name.clone()).or_default();
            e[2] += e0 * e0;
            e[3] += 1.0;
            for (k, &t) in s.time.iter().enumerate() {
                let err = s.q[k][c] - at(t);
                e[0] += err * err;
                e[1] += 1.0;
                e[4] += (err - e0) * (err - e0);
            }
        }
    }
    println!("{:<20} {:>8} {:>10} {:>12}", "joint", "RMS °", "start RMS °", "RMS − start °");
    let deg = 180.0 / std::f64::consts::PI;
    let mut all = [0.0; 3];
    for (name, e) in &acc {
        let (rms, start, rest) = ((e[0] / e[1]).sqrt(), (e[2] / e[3]).sqrt(), (e[4] / e[1]).sqrt());
        println!("{name:<20} {:>8.2} {:>10.2} {:>12.2}", rms * deg, start * deg, rest * deg);
        all[0] += e[0] / e[1];
        all[1] += e[2] / e[3];
        all[2] += e[4] / e[1];
    }
    let n = acc.len() as f64;
    println!(
        "{:<20} {:>8.2} {:>10.2} {:>12.2}",
        "all (RMS over joints)",
        (all[0] / n).sqrt() * deg,
        (all[1] / n).sqrt() * deg,
        (all[2] / n).sqrt() * deg
    );
    // What a constant offset per joint can model: the mean error over the session (shared by every recording),
    // the recordings' means about it, and what varies within a recording.
    println!("\n{:<20} {:>14} {:>16} {:>16}", "joint", "session mean °", "per recording °", "within rec. °");
    for (name, rs) in &parts {
        let n: f64 = rs.iter().map(|r| r.1).sum();
        let shared = rs.iter().map(|r| r.0 * r.1).sum::<f64>() / n.max(1.0);
        let between = (rs.iter().map(|r| (r.0 - shared).powi(2) * r.1).sum::<f64>() / n.max(1.0)).sqrt();
        let within = (rs.iter().map(|r| r.2).sum::<f64>() / n.max(1.0)).sqrt();
        println!("{name:<20} {:>14.2} {:>16.2} {:>16.2}", shared * deg, between * deg, within * deg);
    }
    println!(
        "\n{:<20} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "body", "orient.°", "heading°", "inclin.°", "start°", "st.head°", "st.incl°"
    );
    for (name, e) in &seg {
        let r = |x: f64, n: f64| (x / n).sqrt() * deg;
        println!(
            "{name:<20} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2}",
            r(e[0], e[1]),
            r(e[2], e[1]),
            r(e[3], e[1]),
            r(e[4], e[5].max(1.0)),
            r(e[6], e[5].max(1.0)),
            r(e[7], e[5].max(1.0))
        );
    }
    // What identification sees: the spliced, re-rooted trajectory on the repetition's clock, against the truth at
    // the query's corresponding time (nearest sample).
    let mut whole: BTreeMap<String, [f64; 4]> = BTreeMap::new();
    for (dir, r) in dirs.iter().zip(&result.recordings) {
        let truth = read_trajectory(&dir.join("truth.csv"), model, &TrajectoryReadOptions::default())?.trajectory;
        let traj = &r.trajectory().trajectory;
        let (ts, te) = r.aligned.repetition_window_s;
        let (qa, qb) = r.aligned.query_window_s;
        let k = (qb - qa) / (te - ts);
        // The base's heading error (truth − estimate, about the vertical), mean over the recording.
        let (mut hc, mut hs) = (0.0, 0.0);
        for i in 0..traj.len() {
            let tq = qa + (traj.time[i] - ts) * k;
            let p = truth.time.partition_point(|&x| x <= tq).min(truth.len() - 1);
            let j = if p > 0 && (truth.time[p - 1] - tq).abs() < (truth.time[p] - tq).abs() { p - 1 } else { p };
            dynid::model::forward_kinematics(model, &mut ws_true, &truth.q[j * truth.nq..(j + 1) * truth.nq])?;
            dynid::model::forward_kinematics(model, &mut ws_est, &traj.q[i * traj.nq..(i + 1) * traj.nq])?;
            let dq = ws_true.body_poses[0].rotation * ws_est.body_poses[0].rotation.inverse();
            let x = dq * nalgebra::Vector3::x();
            let yaw = x.y.atan2(x.x);
            (hc, hs) = (hc + yaw.cos(), hs + yaw.sin());
            for (b, body) in model.bodies().iter().enumerate() {
                let (pt, pe) = (&ws_true.body_poses[b], &ws_est.body_poses[b]);
                let a = whole.entry(body.name.clone()).or_default();
                a[0] += pt.rotation.angle_to(&pe.rotation).powi(2);
                let d = pe.translation.vector - pt.translation.vector;
                a[1] += d.x * d.x + d.y * d.y;
                a[2] += 1.0;
                a[3] += d.z;
            }
        }
        println!(
            "{}: base heading error {:+.2}° (after the placement's shift {:+.1}, {:+.1} mm)",
            dir.file_name().unwrap_or_default().to_string_lossy(),
            hs.atan2(hc) * deg,
            r.placement_shift_m[0] * 1e3,
            r.placement_shift_m[1] * 1e3
        );
    }
    if let Some(truth_path) = a.get(6) {
        let truth_model = Model::load(truth_path, &Default::default())?;
        let layout = dynid::dynamics::ParameterLayout::new(model)?;
        let truth = dynid::dynamics::ParameterLayout::new(&truth_model)?.model_parameters(&truth_model);
        let tables = layout.model_parameters(model);
        let est = result.session.identification.standard.clone().unwrap_or_default();
        println!(
            "\n{:<16} {:>8} {:>8} {:>8} {:>10} {:>10} {:>9} {:>9}",
            "segment", "true kg", "tables", "suit", "tab. CoM mm", "suit CoM mm", "tab. I %", "suit I %"
        );
        let inertia = |p: &[f64], i: usize| {
            dynid::dynamics::StandardParams(p[10 * i..10 * i + 10].try_into().unwrap())
                .to_inertia()
                .map(|x| x.inertia_com)
        };
        for (i, &b) in layout.bodies.iter().enumerate() {
            let m = |p: &[f64]| p[10 * i];
            let c = |p: &[f64]| nalgebra::Vector3::new(p[10 * i + 1], p[10 * i + 2], p[10 * i + 3]) / p[10 * i];
            let it = inertia(&truth, i)?;
            let ie = |p: &[f64]| -> dynid::Result<f64> { Ok(100.0 * (inertia(p, i)? - it).norm() / it.norm()) };
            println!(
                "{:<16} {:>8.3} {:>+8.3} {:>+8.3} {:>10.1} {:>10.1} {:>9.1} {:>9.1}",
                model.bodies()[b].name,
                m(&truth),
                m(&tables) - m(&truth),
                m(&est) - m(&truth),
                (c(&tables) - c(&truth)).norm() * 1e3,
                (c(&est) - c(&truth)).norm() * 1e3,
                ie(&tables)?,
                ie(&est)?
            );
        }
    }
    println!(
        "\nwhat identification sees (base included):\n{:<20} {:>10} {:>12} {:>12}",
        "body", "orient. °", "horiz. mm", "mean dz mm"
    );
    for (name, e) in &whole {
        println!(
            "{name:<20} {:>10.2} {:>12.1} {:>12.1}",
            (e[0] / e[2]).sqrt() * deg,
            (e[1] / e[2]).sqrt() * 1e3,
            e[3] / e[2] * 1e3
        );
    }
    Ok(())
}
