//! Identifying an OpenSim subject with a known answer (`dynid::sim::osim_lab`): the scaled gait2392 subject of
//! `../shared/data/opensim/` (`subject01.osim`) as the lab's model (the prior), a perturbed copy as the truth, the
//! truth's ground reactions for generated motions (dynid's inverse dynamics, held to OpenSim 4.6's within 1e-6 by
//! `tests/osim.rs`) with plate noise, all written as OpenSim writes them and identified by the CLI from those files
//! alone. Checked: the segments
//! recovered better than the prior, σ calibrated, the truth's unseen-trial root residuals at numerical zero and the
//! prior's not, `--out-osim` round trip (and OpenSim 4.6 loading it, when `DYNID_OPENSIM_PYTHON` is set).

use dynid::dynamics::external_wrench;
use dynid::dynamics::residuals::root_generalized_forces;
use dynid::model::osim::read_osim;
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
    let lab = dynid::sim::osim_lab::osim_lab(&osim, &dir, &Default::default()).unwrap();
    let truth = read_osim(&lab.truth).unwrap().model;
    let g = osim.gravity;
    let truth_mass = lab.truth_mass;
    let (train_mot, train_grf) = (lab.train.0.display().to_string(), lab.train.1.display().to_string());
    let (unseen_mot, unseen_grf) = (lab.unseen.0.display().to_string(), lab.unseen.1.display().to_string());
    let static_grf = lab.static_grf.display().to_string();
    let (weighed, weighed_sd) = dynid::dynamics::residuals::weigh_static(
        &dynid::io::read_wrench_file(&lab.static_grf, &Default::default(), None).unwrap(),
        &g,
    )
    .unwrap();
    assert!(
        (weighed - truth_mass).abs() < 2.0 * weighed_sd && weighed_sd < 0.3,
        "{weighed} ± {weighed_sd} vs {truth_mass}"
    );
    // The unseen motion with its exact derivatives, and its plates (no noise).
    let unseen = dynid::sim::osim_lab::osim_motion(model, 4.0, 100.0, 0.37 + 1.9).unwrap();
    let unseen_w = dynid::io::read_wrench_file(&lab.unseen.1, &Default::default(), None).unwrap();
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
    eprintln!(
        "segment masses: identified {id_err:.3} kg total |error|, prior {prior_err:.3} kg; {within}/{n} within 2σ"
    );
    assert!(id_err < 0.7 * prior_err, "identified {id_err} kg vs prior {prior_err} kg");
    assert!(within as f64 >= 0.8 * n as f64, "σ: only {within}/{n} segments' truth within 2σ");

    // Root residuals on the unseen trial: the identified body far below the prior's.
    let unseen_r = json["root_residuals"].as_array().unwrap().iter().find(|r| r["set"] == "unseen").unwrap().clone();
    let rms = |b: &str| -> f64 { unseen_r[b]["rms"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).sum() };
    eprintln!(
        "unseen root residual RMS (sum over the six): prior {:.3}, identified {:.3}",
        rms("baseline"),
        rms("identified")
    );
    assert!(rms("identified") < 0.5 * rms("baseline"), "{unseen_r}");

    // The truth's residuals on the unseen files are at numerical zero, the prior's are not (q from the .mot as
    // read back, the motion's exact derivatives).
    let read = dynid::io::csv::read_trajectory(Path::new(&unseen_mot), model, &Default::default()).unwrap();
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
        let want: f64 =
            json["session"]["segments"].as_array().unwrap().iter().map(|s| s["mass"].as_f64().unwrap()).sum();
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
            let v: Value =
                serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim().lines().last().unwrap()).unwrap();
            model.v_names()[..6].iter().map(|c| v["rms"][c].as_f64().unwrap()).collect()
        };
        let prior_os = opensim_rms(&path);
        let identified_os = opensim_rms(&out_osim);
        eprintln!(
            "OpenSim's unseen root residual RMS: prior {prior_os:.3?}, identified {identified_os:.3?} (dynid's prior {prior_rms:.3?})"
        );
        for k in 0..6 {
            assert!(
                (prior_os[k] - prior_rms[k]).abs() < 1e-6 * prior_rms[k].max(1.0),
                "OpenSim {prior_os:?} vs dynid {prior_rms:?}"
            );
        }
        assert!(
            identified_os.iter().sum::<f64>() < 0.5 * prior_os.iter().sum::<f64>(),
            "{identified_os:?} vs {prior_os:?}"
        );
    }

    // --symmetric: the model's own left/right bodies are mirror images under the pairs' mirror (the convention's
    // check), and the tied identification gives every right body its left's values mirrored.
    let layout = dynid::dynamics::ParameterLayout::new(model).unwrap();
    let pairs = dynid::dynamics::session::symmetric_pairs(model, &layout).unwrap();
    assert_eq!(pairs.len(), 5, "femur, tibia, talus, calcn, toes");
    let phi = layout.model_parameters(model);
    for p in &pairs {
        for k in 0..10 {
            let (l, r) = (phi[10 * p.left + k], phi[10 * p.right + k]);
            assert!(
                (r - p.mirror[k] * l).abs() < 1e-9 * (1.0 + l.abs()),
                "{} param {k}: {r} vs {l}",
                layout.body_names[p.right]
            );
        }
    }
    let sym = dir.join("id_sym.json");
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
        "--symmetric",
        "--out",
        sym.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sym: Value = serde_json::from_str(&std::fs::read_to_string(&sym).unwrap()).unwrap();
    let seg =
        |name: &str| sym["session"]["segments"].as_array().unwrap().iter().find(|s| s["body"] == name).unwrap().clone();
    for stem in ["femur", "tibia", "talus", "calcn", "toes"] {
        let (l, r) = (seg(&format!("{stem}_l")), seg(&format!("{stem}_r")));
        let (ml, mr) = (l["mass"].as_f64().unwrap(), r["mass"].as_f64().unwrap());
        assert!((ml - mr).abs() < 1e-3 * ml, "{stem}: {ml} vs {mr}");
        let (zl, zr) = (l["com"][2].as_f64().unwrap(), r["com"][2].as_f64().unwrap());
        assert!((zl + zr).abs() < 1e-4, "{stem}: lateral CoM {zl} vs {zr}");
    }
    let arm = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/opensim/arm26.osim");
    let arm = read_osim(&arm).unwrap().model;
    let e = dynid::dynamics::session::symmetric_pairs(&arm, &dynid::dynamics::ParameterLayout::new(&arm).unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("no left/right body pairs"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
