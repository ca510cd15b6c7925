//! Identifying an OpenSim subject with a known answer: the scaled gait2392 subject of `../shared/data/opensim/`
//! (`subject01.osim`) as the lab's model (the prior), a perturbed copy as the truth. A generated motion's ground
//! reactions are the truth's inverse dynamics (dynid's, which `tests/osim.rs` holds to OpenSim 4.6's within 1e-6),
//! with plate noise; both are written as OpenSim writes them (coordinates `.mot` in degrees, a ground-reaction
//! `.mot` in OpenSim's Y-up ground) and identified by the CLI from those files alone. Checked: the segments
//! recovered better than the prior, σ calibrated, the truth's unseen-trial root residuals at numerical zero and the
//! prior's not, `--out-osim` round trip (and OpenSim 4.6 loading it, when `DYNID_OPENSIM_PYTHON` is set).

use dynid::dynamics::external_wrench;
use dynid::dynamics::residuals::root_generalized_forces;
use dynid::io::csv::WrenchSeries;
use dynid::io::opensim::{UpAxis, coordinates_mot_text, grf_mot_text};
use dynid::model::osim::{osim_with_inertias, parse_osim, read_osim};
use dynid::model::{CoordinateUnit, Inertia, JointKind, Model, Trajectory};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn subject() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/opensim/subject01.osim");
    if p.exists() {
        return Some(p);
    }
    assert_ne!(std::env::var("DYNID_REQUIRE_DATA").as_deref(), Ok("1"), "{} is missing", p.display());
    eprintln!("SKIP: {} is missing", p.display());
    None
}

/// A smooth motion of every coordinate about the middle of its range near the default, pelvis walking forward.
fn motion(model: &Model, seconds: f64, rate: f64, seed: f64) -> Trajectory {
    let mut traj = Trajectory::new(model);
    let n = (seconds * rate) as usize;
    let mut coords = Vec::new();
    for j in model.joints() {
        if let JointKind::Function(f) = &j.kind {
            for (k, c) in f.coordinates.iter().enumerate() {
                coords.push((j.q_index + k, c.name.clone(), c.unit, c.default_value));
            }
        }
    }
    for i in 0..n {
        let t = i as f64 / rate;
        let (mut q, mut v, mut a) = (vec![0.0; model.nq()], vec![0.0; model.nv()], vec![0.0; model.nv()]);
        for (ci, (idx, name, unit, default)) in coords.iter().enumerate() {
            let phase = seed + 0.7 * ci as f64;
            let (center, amp, f) = match (name.as_str(), unit) {
                ("pelvis_tx", _) => (0.0, 0.4, 0.3),
                ("pelvis_ty", _) => (0.95, 0.03, 1.7),
                ("pelvis_tz", _) => (0.0, 0.08, 0.5),
                (n, _) if n.starts_with("knee_angle") => (-0.6, 0.45, 0.9 + 0.05 * ci as f64),
                (_, CoordinateUnit::Rotational) => (*default, 0.25, 0.6 + 0.07 * ci as f64),
                (_, CoordinateUnit::Translational) => (*default, 0.02, 0.8),
            };
            let w = 2.0 * std::f64::consts::PI * f;
            q[*idx] = center + amp * (w * t + phase).sin();
            v[*idx] = amp * w * (w * t + phase).cos();
            a[*idx] = -amp * w * w * (w * t + phase).sin();
        }
        traj.push(t, &q, &v, &a).unwrap();
    }
    traj
}

/// The truth: segment masses off by −15…+18 %, centres of mass moved by up to 1.5 cm, second moments scaled.
fn perturbed(model: &Model) -> Vec<Option<Inertia>> {
    model
        .bodies()
        .iter()
        .enumerate()
        .map(|(b, body)| {
            body.inertia.map(|i| {
                let s = ((b as f64) * 2.399).sin();
                let mass_factor = 1.0 + 0.165 * s + 0.015;
                let com = i.com + nalgebra::Vector3::new(0.015 * s, -0.01 * (b as f64 * 1.3).cos(), 0.005 * s);
                Inertia { mass: i.mass * mass_factor, com, inertia_com: i.inertia_com * (mass_factor * (1.0 + 0.1 * s)) }
            })
        })
        .collect()
}

fn wrench_of(model: &Model, traj: &Trajectory, gravity: &nalgebra::Vector3<f64>, noise: f64, seed: u64) -> WrenchSeries {
    let mut state = seed;
    let mut normal = move || {
        // Box–Muller on a 64-bit LCG: the noise need not be good, only reproducible.
        let mut u = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    };
    let values = (0..traj.len())
        .map(|i| {
            let (q, v, a) = traj.sample(i);
            let mut w = external_wrench(model, q, v, a, gravity).unwrap();
            for (k, x) in w.iter_mut().enumerate() {
                *x += noise * if k < 3 { 1.0 } else { 0.3 } * normal();
            }
            w
        })
        .collect();
    WrenchSeries { time: traj.time.clone(), values }
}

fn dynid(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dynid")).args(args).output().unwrap()
}

#[test]
fn opensim_subject_identified_from_opensim_files() {
    let Some(path) = subject() else { return };
    let dir = std::env::temp_dir().join(format!("dynid-osim-identify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let osim = read_osim(&path).unwrap();
    let model = &osim.model;
    let truth_inertias = perturbed(model);
    let truth_text = osim_with_inertias(&osim, &truth_inertias).unwrap();
    let truth = parse_osim(truth_text, "truth.osim").unwrap().model;
    let g = osim.gravity;
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let train = motion(model, 8.0, 100.0, 0.0);
    let unseen = motion(model, 4.0, 100.0, 1.9);
    let train_mot = write("train.mot", coordinates_mot_text(model, &train, "train", UpAxis::Y).unwrap());
    let unseen_mot = write("unseen.mot", coordinates_mot_text(model, &unseen, "unseen", UpAxis::Y).unwrap());
    let train_w = wrench_of(&truth, &train, &g, 2.0, 1);
    let unseen_w = wrench_of(&truth, &unseen, &g, 0.0, 2);
    let train_grf = write("train_grf.mot", grf_mot_text(&train_w, "train_grf", UpAxis::Y));
    let unseen_grf = write("unseen_grf.mot", grf_mot_text(&unseen_w, "unseen_grf", UpAxis::Y));
    let truth_mass: f64 = truth.total_mass();
    // A quiet-standing trial of the truth (5 s, plate noise) weighs the subject.
    let mut standing = Trajectory::new(model);
    let q0 = train.sample(0).0.to_vec();
    for i in 0..500 {
        standing.push(i as f64 / 100.0, &q0, &vec![0.0; model.nv()], &vec![0.0; model.nv()]).unwrap();
    }
    let static_w = wrench_of(&truth, &standing, &g, 2.0, 3);
    let static_grf = write("static_grf.mot", grf_mot_text(&static_w, "static_grf", UpAxis::Y));
    let (weighed, weighed_sd) = dynid::dynamics::residuals::weigh_static(
        &dynid::io::read_wrench_file(Path::new(&static_grf), &Default::default(), None).unwrap(),
        &g,
    )
    .unwrap();
    assert!((weighed - truth_mass).abs() < 2.0 * weighed_sd && weighed_sd < 0.3, "{weighed} ± {weighed_sd} vs {truth_mass}");
    let out = dir.join("id.json");
    let out_osim = dir.join("subject_identified.osim");
    let o = dynid(&[
        "identify",
        "--model",
        path.to_str().unwrap(),
        "--trajectory",
        &train_mot,
        "--wrench",
        &train_grf,
        "--static",
        &static_grf,
        "--validate",
        &unseen_mot,
        &unseen_grf,
        "--out",
        out.to_str().unwrap(),
        "--out-osim",
        out_osim.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("root residuals") && stdout.contains("pelvis_tilt"), "{stdout}");
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();

    // Segments: identified against the truth, beside the prior (the lab's model) against the truth.
    let (mut id_err, mut prior_err, mut within, mut n) = (0.0, 0.0, 0, 0);
    for s in json["session"]["segments"].as_array().unwrap() {
        let b = model.body_id(s["body"].as_str().unwrap()).unwrap();
        let true_mass = truth.bodies()[b].inertia.unwrap().mass;
        let (m, sd, prior) =
            (s["mass"].as_f64().unwrap(), s["mass_sd"].as_f64().unwrap(), s["prior"]["mass"].as_f64().unwrap());
        id_err += (m - true_mass).abs();
        prior_err += (prior - true_mass).abs();
        within += usize::from((m - true_mass).abs() <= 2.0 * sd);
        n += 1;
    }
    eprintln!("segment masses: identified {id_err:.3} kg total |error|, prior {prior_err:.3} kg; {within}/{n} within 2σ");
    assert!(id_err < 0.5 * prior_err, "identified {id_err} kg vs prior {prior_err} kg");
    assert!(within as f64 >= 0.8 * n as f64, "σ: only {within}/{n} segments' truth within 2σ");

    // Root residuals on the unseen trial: the identified body far below the prior's.
    let unseen_r = json["root_residuals"].as_array().unwrap().iter().find(|r| r["set"] == "unseen").unwrap().clone();
    let rms = |b: &str| -> f64 { unseen_r[b]["rms"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).sum() };
    eprintln!("unseen root residual RMS (sum over the six): prior {:.3}, identified {:.3}", rms("baseline"), rms("identified"));
    assert!(rms("identified") < 0.3 * rms("baseline"), "{unseen_r}");

    // The truth's residuals on the unseen files are at numerical zero, the prior's are not (q from the .mot as
    // read back, the motion's exact derivatives).
    let read = dynid::io::read_kinematics(Path::new(&unseen_mot), model, &Default::default()).unwrap();
    let grf = dynid::io::read_wrench_file(Path::new(&unseen_grf), &Default::default(), None).unwrap();
    let (mut truth_max, mut prior_max): (f64, f64) = (0.0, 0.0);
    let mut prior_sq = [0.0; 6];
    for i in 0..unseen.len() {
        let (q_read, _, _) = read.trajectory.sample(i);
        let (q, v, a) = unseen.sample(i);
        assert!(q.iter().zip(q_read).all(|(x, y)| (x - y).abs() < 1e-12), "the .mot round trip");
        for (m, worst) in [(&truth, &mut truth_max), (model, &mut prior_max)] {
            let w = external_wrench(m, q_read, v, a, &g).unwrap();
            let d: [f64; 6] = std::array::from_fn(|k| w[k] - grf.values[i][k]);
            let r = root_generalized_forces(m, q_read, &d).unwrap();
            *worst = worst.max(r.iter().fold(0.0, |x, y| x.max(y.abs())));
            if std::ptr::eq(m, model) {
                for k in 0..6 {
                    prior_sq[k] += r[k] * r[k];
                }
            }
        }
    }
    let prior_rms: Vec<f64> = prior_sq.iter().map(|s| (s / unseen.len() as f64).sqrt()).collect();
    eprintln!("unseen root residuals, peak: truth {truth_max:.2e}, prior {prior_max:.2}");
    assert!(truth_max < 1e-6, "the truth's residuals {truth_max}");
    assert!(prior_max > 1.0, "the prior's residuals {prior_max}");

    // --out-osim: the identification's inertials, every other byte as it was.
    let written = std::fs::read_to_string(&out_osim).unwrap();
    let back = read_osim(&out_osim).unwrap();
    for s in json["session"]["segments"].as_array().unwrap() {
        let b = back.model.body_id(s["body"].as_str().unwrap()).unwrap();
        let i = back.model.bodies()[b].inertia.unwrap();
        assert!((i.mass - s["mass"].as_f64().unwrap()).abs() < 1e-9 * i.mass.max(1.0), "{}", s["body"]);
        for k in 0..3 {
            assert!((i.com[k] - s["com"][k].as_f64().unwrap()).abs() < 1e-9, "{}", s["body"]);
        }
        let want: Vec<f64> = s["inertia_com"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let m = i.inertia_com;
        let got = [m[(0, 0)], m[(1, 1)], m[(2, 2)], m[(1, 2)], m[(0, 2)], m[(0, 1)]];
        for k in 0..6 {
            assert!((got[k] - want[k]).abs() < 1e-9, "{} inertia {got:?} vs {want:?}", s["body"]);
        }
    }
    let original = std::fs::read_to_string(&path).unwrap();
    let (a, b): (Vec<&str>, Vec<&str>) = (original.lines().collect(), written.lines().collect());
    assert_eq!(a.len(), b.len(), "line count");
    for (x, y) in a.iter().zip(&b) {
        if x != y {
            let t = x.trim_start();
            assert!(
                t.starts_with("<mass>") || t.starts_with("<mass_center>") || t.starts_with("<inertia>"),
                "a line other than the inertials changed: {x:?} → {y:?}"
            );
        }
    }
    if let Ok(python) = std::env::var("DYNID_OPENSIM_PYTHON") {
        let script = format!(
            "import opensim as o\nm = o.Model({:?})\nm.initSystem()\nprint(repr(sum(m.getBodySet().get(i).getMass() for i in range(m.getBodySet().getSize()))))",
            out_osim.display().to_string()
        );
        let o = Command::new(&python).args(["-c", &script]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let total: f64 = String::from_utf8_lossy(&o.stdout).trim().lines().last().unwrap().parse().unwrap();
        let want: f64 = json["session"]["segments"].as_array().unwrap().iter().map(|s| s["mass"].as_f64().unwrap()).sum();
        assert!((total - want).abs() < 1e-9 * want, "OpenSim's total mass {total} vs identified {want}");

        // OpenSim's own root residuals on the unseen motion (the plates' wrench applied): the identified model's
        // below the prior's, and the prior's equal to dynid's.
        let names = model.q_names();
        let w_from_g = dynid::model::osim::world_from_ground();
        let samples: Vec<Value> = (0..unseen.len())
            .map(|i| {
                let (q, v, a) = unseen.sample(i);
                let by_name = |x: &[f64]| -> serde_json::Map<String, Value> {
                    names.iter().zip(x).map(|(n, v)| (n.clone(), Value::from(*v))).collect()
                };
                let w = unseen_w.values[i];
                let f = w_from_g.inverse() * nalgebra::Vector3::new(w[0], w[1], w[2]);
                let m = w_from_g.inverse() * nalgebra::Vector3::new(w[3], w[4], w[5]);
                serde_json::json!({"q": by_name(q), "u": by_name(v), "udot": by_name(a), "wrench": [f.x, f.y, f.z, m.x, m.y, m.z]})
            })
            .collect();
        let motion = dir.join("unseen_motion.json");
        std::fs::write(&motion, serde_json::json!({ "samples": samples }).to_string()).unwrap();
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/opensim_oracle.py");
        let opensim_rms = |m: &Path| -> Vec<f64> {
            let o = Command::new(&python).arg(&script).arg("--residuals").arg(m).arg(&motion).output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let v: Value = serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim().lines().last().unwrap()).unwrap();
            model.v_names()[..6].iter().map(|c| v["rms"][c].as_f64().unwrap()).collect()
        };
        let prior_os = opensim_rms(&path);
        let identified_os = opensim_rms(&out_osim);
        eprintln!("OpenSim's unseen root residual RMS: prior {prior_os:.3?}, identified {identified_os:.3?} (dynid's prior {prior_rms:.3?})");
        for k in 0..6 {
            assert!((prior_os[k] - prior_rms[k]).abs() < 1e-6 * prior_rms[k].max(1.0), "OpenSim {prior_os:?} vs dynid {prior_rms:?}");
        }
        assert!(identified_os.iter().sum::<f64>() < 0.2 * prior_os.iter().sum::<f64>(), "{identified_os:?} vs {prior_os:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
