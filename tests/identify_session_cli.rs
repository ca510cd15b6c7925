//! `dynid identify --trials` (the session estimator) end to end: segments in the JSON, the subject URDF, a prior
//! URDF that carries its own floating joint, and the errors for bad trial lists.

mod common;

use common::cli::{dynid, ok, p, tmpdir};
use common::motion::{smooth_trajectory, wrench_of};
use dynid::dynamics::{ParameterLayout, StandardParams};
use dynid::io::csv::{write_trajectory, write_wrench};
use dynid::model::Model;
use std::path::Path;

const SPEC: &str = "builtin:human:mass=70,height=1.75";

/// Two exact trials of the tables' own body (derivatives in the files) and a trials CSV naming them.
fn session(dir: &Path) -> Model {
    let m = Model::load(SPEC, &Default::default()).unwrap();
    let mut list = String::from("trajectory,wrench,weight\n");
    for k in 0..2 {
        let t = smooth_trajectory(&m, 4.0, 100.0, 40 + k, 0.5);
        write_trajectory(&dir.join(format!("t{k}.csv")), &m, &t).unwrap();
        write_wrench(&dir.join(format!("w{k}.csv")), &wrench_of(&m, &t)).unwrap();
        list.push_str(&format!("t{k}.csv,w{k}.csv,1\n"));
    }
    std::fs::write(dir.join("trials.csv"), list).unwrap();
    m
}

#[test]
fn session_writes_segments_and_a_subject_urdf() {
    let dir = tmpdir("session-cli");
    let m = session(&dir);
    let out = dynid(&[
        "identify",
        "--model",
        SPEC,
        "--trials",
        p(&dir.join("trials.csv")),
        "--out",
        p(&dir.join("id.json")),
        "--out-urdf",
        p(&dir.join("subject.urdf")),
        "--out-opensim",
        p(&dir.join("segments_opensim.csv")),
    ]);
    let stdout = ok(&out);
    assert!(stdout.contains("segment") && stdout.contains("l_thigh"), "{stdout}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("id.json")).unwrap()).unwrap();
    assert_eq!(json["method"], "bayes");
    let segments = json["session"]["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 15);
    for s in segments {
        assert_eq!(s["physically_consistent"], true);
        assert!(s["mass"].as_f64().unwrap() > 0.0 && s["mass_sd"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(json["session"]["trials"].as_array().unwrap().len(), 2);
    // The weighed mass of the spec is held.
    assert!((json["total_mass"].as_f64().unwrap() - 70.0).abs() < 0.05, "{}", json["total_mass"]);
    // The OpenSim table: 14 bodies (torso + head one), every identified kilogram once, each mass σ the
    // segment's (torso's the two in quadrature).
    let table = std::fs::read_to_string(dir.join("segments_opensim.csv")).unwrap();
    let rows: Vec<Vec<String>> = table
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 14);
    let mass: f64 = rows.iter().map(|r| r[2].parse::<f64>().unwrap()).sum();
    assert!((mass - json["total_mass"].as_f64().unwrap()).abs() < 1e-9, "{mass}");
    let seg = |b: &str| segments.iter().find(|s| s["body"] == b).unwrap();
    let femur = rows.iter().find(|r| r[0] == "femur_l").unwrap();
    assert!((femur[2].parse::<f64>().unwrap() - seg("l_thigh")["mass"].as_f64().unwrap()).abs() < 1e-12);
    assert!((femur[3].parse::<f64>().unwrap() - seg("l_thigh")["mass_sd"].as_f64().unwrap()).abs() < 1e-12);
    let torso = rows.iter().find(|r| r[0] == "torso").unwrap();
    let sd = |b: &str| seg(b)["mass_sd"].as_f64().unwrap();
    assert!((torso[3].parse::<f64>().unwrap() - sd("torso").hypot(sd("head"))).abs() < 1e-12);
    // The URDF has the model's joints and the identified inertials.
    let subject = Model::load(p(&dir.join("subject.urdf")), &Default::default()).unwrap();
    assert_eq!(subject.q_names(), m.q_names());
    let layout = ParameterLayout::new(&subject).unwrap();
    let phi = layout.model_parameters(&subject);
    let sp = json["standard_parameters"].as_array().unwrap();
    for (b, name) in layout.body_names.iter().enumerate() {
        let e = sp.iter().find(|e| e["body"] == name.as_str()).unwrap();
        for k in 0..10 {
            let v = e["values"][k].as_f64().unwrap();
            assert!((phi[10 * b + k] - v).abs() < 1e-9 * (1.0 + v.abs()), "{name} {k}: {} vs {v}", phi[10 * b + k]);
        }
        assert!(StandardParams(phi[10 * b..10 * b + 10].try_into().unwrap()).is_physically_consistent());
    }
}

#[test]
fn a_subject_urdf_with_its_own_floating_joint_is_a_prior() {
    let dir = tmpdir("session-prior-urdf");
    session(&dir);
    let m = Model::load(SPEC, &Default::default()).unwrap();
    // The URDF export of a floating-base model hangs it from a `world` link by a floating joint, as `sim lab`'s
    // subject URDFs do.
    std::fs::write(dir.join("prior.urdf"), dynid::model::to_urdf_string(&m)).unwrap();
    let out = dynid(&[
        "identify",
        "--model",
        "builtin:human",
        "--prior",
        p(&dir.join("prior.urdf")),
        "--subject-mass",
        "70",
        "--trials",
        p(&dir.join("trials.csv")),
        "--out",
        p(&dir.join("id.json")),
        "-q",
    ]);
    ok(&out);
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("id.json")).unwrap()).unwrap();
    assert_eq!(json["session"]["estimator"]["measured_mass"]["mass"], 70.0);
}

#[test]
fn bad_trial_lists_are_refused_with_file_and_line() {
    let dir = tmpdir("session-bad");
    session(&dir);
    let run = |list: &str| {
        std::fs::write(dir.join("bad.csv"), list).unwrap();
        dynid(&["identify", "--model", SPEC, "--trials", p(&dir.join("bad.csv")), "--out", p(&dir.join("x.json"))])
    };
    let out = run("trajectory,forces\nt0.csv,w0.csv\n");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.csv:1:") && err.contains("wrench"), "{err}");
    let out = run("trajectory,wrench,weight\nt0.csv,w0.csv,-2\n");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.csv:2: weight: must be > 0"), "{err}");
    let out = run("trajectory,wrench\nt0.csv,missing.csv\n");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(err.contains("missing.csv"), "{err}");
    let out = run("trajectory,wrench\n");
    assert!(String::from_utf8_lossy(&out.stderr).contains("no trial"));
    // OLS identifies base parameters only: no subject URDF.
    let out = dynid(&[
        "identify",
        "--model",
        SPEC,
        "--trials",
        p(&dir.join("trials.csv")),
        "--method",
        "ols",
        "--out",
        p(&dir.join("x.json")),
        "--out-urdf",
        p(&dir.join("x.urdf")),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--out-urdf"));
    assert!(!dir.join("x.urdf").exists());
}

/// The same session in millimetres (base positions and their derivatives, moments in N·mm), read with
/// `--length-unit mm`, identifies the same subject as in metres.
#[test]
fn millimetre_files_with_the_unit_flag_identify_the_same_subject() {
    use dynid::io::csv::{read_trajectory, read_wrench};
    let dir = tmpdir("session-mm");
    let m = session(&dir);
    let mut list = String::from("trajectory,wrench,weight\n");
    for k in 0..2 {
        let mut t = read_trajectory(&dir.join(format!("t{k}.csv")), &m, &Default::default()).unwrap().trajectory;
        let (nq, nv) = (t.nq, t.nv);
        for i in 0..t.len() {
            t.q[i * nq..i * nq + 3].iter_mut().for_each(|x| *x *= 1e3);
            t.v[i * nv..i * nv + 3].iter_mut().for_each(|x| *x *= 1e3);
            t.a[i * nv..i * nv + 3].iter_mut().for_each(|x| *x *= 1e3);
        }
        write_trajectory(&dir.join(format!("t{k}_mm.csv")), &m, &t).unwrap();
        let mut w = read_wrench(&dir.join(format!("w{k}.csv")), &Default::default()).unwrap();
        w.values.iter_mut().for_each(|v| v[3..].iter_mut().for_each(|x| *x *= 1e3));
        write_wrench(&dir.join(format!("w{k}_mm.csv")), &w).unwrap();
        list.push_str(&format!("t{k}_mm.csv,w{k}_mm.csv,1\n"));
    }
    std::fs::write(dir.join("trials_mm.csv"), list).unwrap();
    let run = |trials: &str, out: &str, extra: &[&str]| {
        // Least squares: the data alone decide (with exact data from the tables' own model, bayes would return the
        // tables whatever the files said).
        let mut args = vec!["identify", "--model", SPEC, "--method", "ols", "--trials", trials, "--out", out, "-q"];
        args.extend_from_slice(extra);
        ok(&dynid(&args));
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
        v["base_parameters"].as_array().unwrap().iter().map(|p| p["value"].as_f64().unwrap()).collect::<Vec<f64>>()
    };
    let (a, b, c) = (dir.join("m.json"), dir.join("mm.json"), dir.join("mm_as_m.json"));
    let metres = run(p(&dir.join("trials.csv")), p(&a), &[]);
    let millimetres = run(p(&dir.join("trials_mm.csv")), p(&b), &["--length-unit", "mm"]);
    for (x, y) in metres.iter().zip(&millimetres) {
        assert!((x - y).abs() < 1e-9 * (1.0 + x.abs()), "{x} vs {y}");
    }
    // Read as metres, the millimetre files describe a giant (and a different fit): the flag matters.
    let wrong = run(p(&dir.join("trials_mm.csv")), p(&c), &[]);
    assert!(metres.iter().zip(&wrong).any(|(x, y)| (x - y).abs() > 1e-3 * (1.0 + x.abs())));
}

/// `--joint-offset-sd DEG`: one offset per one-degree-of-freedom joint in the JSON (rad, σ below the prior's for
/// the joints the data see); exact kinematics give offsets within 2σ of zero. A σ that is not > 0 is refused.
#[test]
fn joint_offsets_are_reported_per_joint_and_a_bad_sigma_is_refused() {
    let dir = tmpdir("session-cli-joint-offsets");
    let m = session(&dir);
    let run = |sd: &str| {
        dynid(&[
            "identify",
            "--model",
            SPEC,
            "--trials",
            p(&dir.join("trials.csv")),
            "--joint-offset-sd",
            sd,
            "--out",
            p(&dir.join("id.json")),
        ])
    };
    ok(&run("3"));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("id.json")).unwrap()).unwrap();
    let offsets = json["session"]["kinematic_offsets"].as_array().unwrap();
    let one_dof = m.joints().iter().filter(|j| matches!(j.kind, dynid::model::JointKind::Revolute { .. })).count();
    assert_eq!(offsets.len(), one_dof);
    let prior = 3f64.to_radians();
    let mut seen = 0;
    for o in offsets {
        let (v, sd) = (o["value"].as_f64().unwrap(), o["sd"].as_f64().unwrap());
        assert!((o["prior_sd"].as_f64().unwrap() - prior).abs() < 1e-12, "{o}");
        assert!(sd > 0.0 && sd <= prior * (1.0 + 1e-9), "{o}");
        assert!(v.abs() <= 2.0 * sd + 1e-9, "exact kinematics, an offset beyond 2σ: {o}");
        seen += usize::from(sd < 0.5 * prior);
    }
    assert!(seen >= 5, "the data determine hardly any offset: {offsets:?}");
    for bad in ["0", "nan"] {
        let out = run(bad);
        assert!(!out.status.success());
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains("--joint-offset-sd") && e.contains("> 0"), "{e}");
    }
}

/// `--data-weight W` weighs the session's data exactly W (the JSON says so, the tempering is at most W);
/// `--max-data-weight W` bounds the estimated weight; `--prior-conflict` is off unless given; a W outside (0, 1], both flags at once, or either flag on
/// a method that weighs no data against a prior, are refused naming the flag.
#[test]
fn the_data_weight_is_fixed_or_bounded_as_asked_and_a_bad_weight_is_refused() {
    let dir = tmpdir("session-cli-data-weight");
    session(&dir);
    let (trials, out) = (dir.join("trials.csv"), dir.join("id.json"));
    let run = |extra: &[&str]| {
        let mut args = vec!["identify", "--model", SPEC, "--trials", p(&trials)];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", p(&out)]);
        dynid(&args)
    };
    let read = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("id.json")).unwrap()).unwrap()
    };
    ok(&run(&[]));
    let free = read();
    let free_weight = &free["session"]["estimator"]["data_weight"];
    assert_eq!(free_weight["estimated"], true, "{free_weight}");
    assert_eq!(free_weight["at_most"], 1.0, "identify's own kinematics are not bounded: {free_weight}");
    assert!(free["session"]["estimator"]["data_tempering"].as_f64().unwrap() > 0.2);
    // Nor tempered by the prior–data conflict unless asked (kinematics that are not the subject's own).
    assert_eq!(free["session"]["estimator"]["prior_conflict"], false);
    ok(&run(&["--prior-conflict"]));
    assert_eq!(read()["session"]["estimator"]["prior_conflict"], true);

    ok(&run(&["--data-weight", "0.2"]));
    let fixed = read();
    let e = &fixed["session"]["estimator"];
    assert_eq!(e["data_weight"]["estimated"], false, "{e}");
    assert_eq!(e["data_weight"]["fixed"], 0.2, "{e}");
    let t = e["data_tempering"].as_f64().unwrap();
    assert!(t <= 0.2 + 1e-12 && t > 0.0, "tempering {t} with the data weighed 0.2");
    assert_eq!(e["overdispersion"], 1.0, "a fixed weight estimates no dispersion: {e}");

    ok(&run(&["--max-data-weight", "0.05"]));
    let bounded = read();
    let e = &bounded["session"]["estimator"];
    assert_eq!(e["data_weight"]["at_most"], 0.05, "{e}");
    assert_eq!(e["data_weight"]["bounded"], true, "exact kinematics weigh more than 0.05: {e}");
    assert!(e["data_tempering"].as_f64().unwrap() <= 0.05 + 1e-12, "{e}");

    for (flag, bad) in [("--data-weight", "0"), ("--data-weight", "1.5"), ("--max-data-weight", "nan")] {
        let out = run(&[flag, bad]);
        assert!(!out.status.success(), "{flag} {bad} accepted");
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains(flag) && e.contains("(0, 1]"), "{e}");
    }
    let out = run(&["--data-weight", "0.2", "--max-data-weight", "0.5"]);
    assert!(!out.status.success(), "both flags accepted");
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot be used with"));
    let out = run(&["--method", "ols", "--data-weight", "0.2"]);
    assert!(!out.status.success(), "a data weight with least squares accepted");
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("max_data_weight") && e.contains("Bayesian"), "{e}");
}
