//! The IMU suit's kinematic floor: each joint's error against the truth (angle; processed rate and
//! acceleration on the session's processing), the error's lag correlation, its shared and per-trial parts.
//! Usage: `cargo run --release --example suit_floor -- LAB_DIR S2|S3 S1_DB S1_URDF`, LAB_DIR recorded by
//! `dynid sim lab --imu-set suit --imu-grade ideal --repetitions 1`. Feeds `method::kinematic_errors::suit_floor`
//! (the RMS over each region's samples, coordinates and sides).
use dynid::method::{ImuSetup, MethodOptions, Recording, Subject, identify_without_mocap};
use dynid::model::Model;
use dynid::recognition::build::read_manifest;
use dynid::recognition::database::Database;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = std::path::Path::new(&args[1]);
    let subject = if args[2] == "S2" {
        Subject { mass: 58.0, height: 1.63, sex: "female".into() }
    } else {
        Subject { mass: 75.0, height: 1.80, sex: "male".into() }
    };
    // The database subject S1: `dynid sim lab --series taisou1,taisou2,warmup --subject S1 --repetitions 3 --seed 1
    // --no-imu --out s1 && dynid db build --manifest s1/manifest.csv --model s1/S1.urdf --out s1.db`.
    let db = Database::open(std::path::Path::new(&args[3])).unwrap();
    let dbm = Model::load(&args[4], &Default::default()).unwrap();
    let model = subject.model(&dbm).unwrap();
    let sensors = dynid::imu::body::read_sensor_placements(&dir.join("imu_sensors.csv")).unwrap();
    let entries = read_manifest(&dir.join("manifest.csv"), true).unwrap();
    let rep1: Vec<_> = entries.iter().filter(|e| e.repetition == Some(1)).collect();
    let recs: Vec<Recording> =
        rep1.iter().map(|e| Recording::read(&e.path).unwrap().with_imus(&e.path, &sensors).unwrap()).collect();
    let mut o = MethodOptions { subject: Some(subject.clone()), ..MethodOptions::new(Default::default()) };
    o.imu = Some(ImuSetup::new(sensors.clone()));
    let r = identify_without_mocap(&db, &dbm, &recs, &o, &mut |_, _| {}).unwrap();
    let nj = model.joints().len();
    let mut sum = vec![0.0; model.nq()];
    let mut sum_c = vec![0.0; model.nq()];
    let mut n = 0.0;
    let mut dva: std::collections::HashMap<String, [f64; 3]> = std::collections::HashMap::new();
    let mut base = [0.0; 3];
    let mut base2 = [0.0; 3];
    let mut means: Vec<Vec<f64>> = Vec::new();
    let mut corr = std::collections::HashMap::new();
    for (rr, e) in r.recordings.iter().zip(&rep1) {
        let truth =
            dynid::io::csv::read_trajectory(&e.path.join("truth.csv"), &model, &Default::default()).unwrap().trajectory;
        let prep = dynid::dynamics::session::prepared_kinematics(
            &model,
            rr.trajectory(),
            &rr.aligned.wrench,
            "x",
            &r.session_options,
        )
        .unwrap();
        let tp = &prep.trajectory;
        let t = &rr.trajectory().trajectory;
        let (ts, te) = rr.aligned.repetition_window_s;
        let (qa, qb) = rr.aligned.query_window_s;
        let mut acc = vec![0.0; model.nq()];
        let mut acc2 = vec![0.0; model.nq()];
        let mut m = 0.0;
        for i in 0..t.len() {
            let tq = qa + (t.time[i] - ts) * (qb - qa) / (te - ts);
            let k = truth.time.iter().position(|&x| x >= tq);
            let Some(k) = k else { continue };
            for j in model.joints() {
                if let dynid::model::JointKind::Revolute { .. } = j.kind {
                    let d = t.q[i * t.nq + j.q_index] - truth.q[k * truth.nq + j.q_index];
                    acc[j.q_index] += d;
                    acc2[j.q_index] += d * d;
                }
            }
            for c in 0..3 {
                let d = t.q[i * t.nq + c] - truth.q[k * truth.nq + c];
                base[c] += d;
                base2[c] += d * d;
            }
            let kk = (qb - qa) / (te - ts);
            if i >= prep.edge && i + prep.edge < tp.len() {
                for j in model.joints() {
                    if let dynid::model::JointKind::Revolute { .. } = j.kind {
                        let dv = tp.v[i * tp.nv + j.v_index] - kk * truth.v[k * truth.nv + j.v_index];
                        let da = tp.a[i * tp.nv + j.v_index] - kk * kk * truth.a[k * truth.nv + j.v_index];
                        let e = dva.entry(j.name.clone()).or_insert([0.0; 3]);
                        e[0] += dv * dv;
                        e[1] += da * da;
                        e[2] += 1.0;
                    }
                }
            }
            m += 1.0;
        }
        let mean: Vec<f64> = acc.iter().map(|x| x / m).collect();
        // lag correlation of the within-trial error at 0.25 s and 1 s
        let dt = t.time[1] - t.time[0];
        let l1 = (0.25 / dt).round() as usize;
        let l2 = (1.0 / dt).round() as usize;
        for j in model.joints() {
            if let dynid::model::JointKind::Revolute { .. } = j.kind {
                let q = j.q_index;
                let e: Vec<f64> = (0..t.len())
                    .filter_map(|i| {
                        let tq = qa + (t.time[i] - ts) * (qb - qa) / (te - ts);
                        truth
                            .time
                            .iter()
                            .position(|&x| x >= tq)
                            .map(|k| t.q[i * t.nq + q] - truth.q[k * truth.nq + q] - mean[q])
                    })
                    .collect();
                let c0: f64 = e.iter().map(|x| x * x).sum();
                let c1: f64 = (0..e.len().saturating_sub(l1)).map(|i| e[i] * e[i + l1]).sum();
                let c2: f64 = (0..e.len().saturating_sub(l2)).map(|i| e[i] * e[i + l2]).sum();
                corr.entry(q).or_insert((0.0, 0.0, 0.0));
                let x = corr.get_mut(&q).unwrap();
                x.0 += c0;
                x.1 += c1;
                x.2 += c2;
            }
        }
        for q in 0..model.nq() {
            sum[q] += acc2[q];
            sum_c[q] += acc2[q] - m * mean[q] * mean[q];
        }
        n += m;
        means.push(mean);
    }
    let _ = nj;
    println!(
        "base position: mean {:?} mm, rms {:?} mm",
        base.map(|x| (1e3 * x / n).round()),
        base2.map(|x| (1e3 * (x / n).sqrt()).round())
    );
    for j in model.joints() {
        if let dynid::model::JointKind::Revolute { .. } = j.kind {
            let q = j.q_index;
            let mm: f64 = means.iter().map(|m| m[q]).sum::<f64>() / means.len() as f64;
            let sd_between: f64 = (means.iter().map(|m| (m[q] - mm).powi(2)).sum::<f64>() / means.len() as f64).sqrt();
            let c = corr[&q];
            let d = dva[&j.name];
            print!("v {:6.3} a {:6.2} | ", (d[0] / d[2]).sqrt(), (d[1] / d[2]).sqrt());
            println!(
                "{:<16} r(0.25s) {:4.2} r(1s) {:4.2} rms {:5.2}° within-trial {:5.2}° shared mean {:6.2}° trial-mean sd {:5.2}°",
                j.name,
                c.1 / c.0,
                c.2 / c.0,
                (sum[q] / n).sqrt().to_degrees(),
                (sum_c[q] / n).sqrt().to_degrees(),
                mm.to_degrees(),
                sd_between.to_degrees()
            );
        }
    }
}
