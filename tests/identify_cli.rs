//! `dynid identify` and `dynid reconstruct` end to end on files, noise-free and with lab-like noise.

mod common;

use common::cli::{dynid, ok, p, tmpdir};
use common::motion::{smooth_trajectory, wrench_of};
use dynid::io::csv::{write_trajectory, write_wrench};
use dynid::model::{self};

#[test]
fn identify_then_reconstruct_another_trial_noise_free() {
    let dir = tmpdir("id-clean");
    let spec = "builtin:human:mass=70,height=1.75";
    let m = model::Model::load(spec, &Default::default()).unwrap();
    let train = smooth_trajectory(&m, 8.0, 100.0, 1, 0.5);
    let test = smooth_trajectory(&m, 4.0, 100.0, 2, 0.5);
    write_trajectory(&dir.join("train.csv"), &m, &train).unwrap();
    write_wrench(&dir.join("train_w.csv"), &wrench_of(&m, &train)).unwrap();
    write_trajectory(&dir.join("test.csv"), &m, &test).unwrap();
    let out = dynid(&[
        "identify",
        "--model",
        spec,
        "--trajectory",
        p(&dir.join("train.csv")),
        "--wrench",
        p(&dir.join("train_w.csv")),
        "--no-filter",
        "--method",
        "ols",
        "--out",
        p(&dir.join("id.json")),
    ]);
    let stdout = ok(&out);
    assert!(stdout.contains("base parameters"), "{stdout}");
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("id.json")).unwrap()).unwrap();
    assert_eq!(json["method"], "ols");
    assert!((json["total_mass"].as_f64().unwrap() - 70.0).abs() < 1e-6, "{}", json["total_mass"]);
    assert!(json["residual"][2]["normalized_rms"].as_f64().unwrap() < 1e-8);
    let out = dynid(&[
        "reconstruct",
        "--model",
        spec,
        "--params",
        p(&dir.join("id.json")),
        "--trajectory",
        p(&dir.join("test.csv")),
        "--out",
        p(&dir.join("pred.csv")),
    ]);
    ok(&out);
    let pred = dynid::io::csv::read_wrench(&dir.join("pred.csv"), &Default::default()).unwrap();
    let truth = wrench_of(&m, &test);
    let scale = truth.values.iter().flat_map(|w| w.iter()).fold(0.0f64, |a, b| a.max(b.abs()));
    for (a, b) in pred.values.iter().zip(&truth.values) {
        for c in 0..6 {
            assert!((a[c] - b[c]).abs() < 1e-8 * scale, "{a:?} vs {b:?}");
        }
    }
    // Another model's parameters are refused.
    let out = dynid(&[
        "reconstruct",
        "--model",
        "builtin:human:mass=60",
        "--params",
        p(&dir.join("id.json")),
        "--trajectory",
        p(&dir.join("test.csv")),
        "--out",
        p(&dir.join("x.csv")),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("fingerprint"));
    // Time columns that disagree.
    let mut shifted = wrench_of(&m, &train);
    shifted.time[5] += 0.003;
    write_wrench(&dir.join("bad_w.csv"), &shifted).unwrap();
    let out = dynid(&[
        "identify",
        "--model",
        spec,
        "--trajectory",
        p(&dir.join("train.csv")),
        "--wrench",
        p(&dir.join("bad_w.csv")),
        "--out",
        p(&dir.join("bad.json")),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("sample 5"), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!dir.join("bad.json").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// The positions of a trajectory CSV only (its derivative columns dropped), as a motion-capture export gives them.
fn positions_only(path: &std::path::Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let derivative = |h: &str| {
        h.starts_with("d_")
            || h.starts_with("dd_")
            || (h.starts_with("base_") && !h.starts_with("base_p") && !h.starts_with("base_q"))
    };
    let keep: Vec<usize> = (0..header.len()).filter(|&i| !derivative(header[i])).collect();
    let mut out = keep.iter().map(|&i| header[i]).collect::<Vec<_>>().join(",") + "\n";
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        out += &(keep.iter().map(|&i| f[i]).collect::<Vec<_>>().join(",") + "\n");
    }
    std::fs::write(path, out).unwrap();
}

#[test]
fn one_trial_is_a_session_of_one_trial_and_the_old_methods_are_refused() {
    let dir = tmpdir("id-one-trial");
    let spec = "builtin:human";
    let m = model::Model::load(spec, &Default::default()).unwrap();
    let train = smooth_trajectory(&m, 30.0, 100.0, 3, 0.3);
    let test = smooth_trajectory(&m, 10.0, 100.0, 4, 0.3);
    write_trajectory(&dir.join("exact.csv"), &m, &train).unwrap();
    write_trajectory(&dir.join("exact_test.csv"), &m, &test).unwrap();
    write_trajectory(&dir.join("train.csv"), &m, &train).unwrap();
    write_trajectory(&dir.join("test.csv"), &m, &test).unwrap();
    write_wrench(&dir.join("train_w.csv"), &wrench_of(&m, &train)).unwrap();
    write_wrench(&dir.join("test_w.csv"), &wrench_of(&m, &test)).unwrap();
    // Positions only, as a motion-capture export gives them: the derivatives are the session's to compute.
    positions_only(&dir.join("train.csv"));
    positions_only(&dir.join("test.csv"));
    std::fs::write(
        dir.join("trials.csv"),
        format!("trajectory,wrench\n{},{}\n", p(&dir.join("train.csv")), p(&dir.join("train_w.csv"))),
    )
    .unwrap();
    let run = |input: &[&str], method: &str, test: &str, out: &str| {
        let mut args = vec!["identify", "--model", spec, "--method", method];
        args.extend_from_slice(input);
        let (t, w, o) = (dir.join(test), dir.join("test_w.csv"), dir.join(out));
        args.extend_from_slice(&["--validate", p(&t), p(&w)]);
        args.extend_from_slice(&["--out", p(&o)]);
        let stdout = ok(&dynid(&args));
        let mut json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&o).unwrap()).unwrap();
        json.as_object_mut().unwrap().remove("seconds");
        (stdout, json)
    };
    let (train_csv, train_w, trials_csv) = (dir.join("train.csv"), dir.join("train_w.csv"), dir.join("trials.csv"));
    let one = ["--trajectory", p(&train_csv), "--wrench", p(&train_w)];
    let rows = ["--trials", p(&trials_csv)];
    for method in ["ols", "bayes"] {
        let (stdout, a) = run(&one, method, "test.csv", &format!("{method}_one.json"));
        let (_, b) = run(&rows, method, "test.csv", &format!("{method}_rows.json"));
        assert_eq!(a, b, "{method}: --trajectory/--wrench and a one-row --trials differ");
        assert!(stdout.contains("validation") && stdout.contains("prior"), "{stdout}");
        let v = &a["validation"][0];
        assert!(v["processing"]["kinematics_cutoff_hz"].as_f64().is_some(), "{v}");
        // The prior's body beside it, on the same samples.
        assert!(a["validation_baseline"].as_str().unwrap().contains("builtin:human"));
        assert_eq!(v["baseline_residual"].as_array().unwrap().len(), 6);
        println!(
            "{method}, positions only: unseen nRMS {:?}",
            (0..6).map(|c| v["residual"][c]["normalized_rms"].as_f64().unwrap()).collect::<Vec<_>>()
        );
    }
    // Exact kinematics with their derivatives: OLS with the defaults predicts the unseen trial exactly (the
    // parallel filter is applied to the prediction and the measurement alike).
    let exact = dir.join("exact.csv");
    let (_, a) = run(&["--trajectory", p(&exact), "--wrench", p(&train_w)], "ols", "exact_test.csv", "exact.json");
    for c in 0..6 {
        let v = &a["validation"][0]["residual"][c];
        assert!(v["normalized_rms"].as_f64().unwrap() < 1e-6, "{v}");
    }
    // OLS on too few rows is refused, not answered.
    let short = smooth_trajectory(&m, 5.0, 100.0, 5, 0.3);
    write_trajectory(&dir.join("short.csv"), &m, &short).unwrap();
    positions_only(&dir.join("short.csv"));
    write_wrench(&dir.join("short_w.csv"), &wrench_of(&m, &short)).unwrap();
    let out = dynid(&[
        "identify",
        "--model",
        spec,
        "--trajectory",
        p(&dir.join("short.csv")),
        "--wrench",
        p(&dir.join("short_w.csv")),
        "--method",
        "ols",
        "--out",
        p(&dir.join("x.json")),
    ]);
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("the data do not determine them"), "{e}");
    for old in ["prior", "consistent", "wls"] {
        let out = dynid(&[
            "identify",
            "--model",
            spec,
            "--trajectory",
            p(&dir.join("train.csv")),
            "--wrench",
            p(&dir.join("train_w.csv")),
            "--method",
            old,
            "--out",
            p(&dir.join("x.json")),
        ]);
        assert!(!out.status.success());
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains("single-trial methods are gone") && e.contains("--method bayes"), "{e}");
    }
    // A URDF model has no prior unless one is given.
    dynid::model::write_urdf(&m, &dir.join("human.urdf")).unwrap();
    let out = dynid(&[
        "identify",
        "--model",
        p(&dir.join("human.urdf")),
        "--trajectory",
        p(&dir.join("train.csv")),
        "--wrench",
        p(&dir.join("train_w.csv")),
        "--method",
        "bayes",
        "--out",
        p(&dir.join("x.json")),
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("no prior was given"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Without a prior the floor is an OLS fit to the unseen data; on too short a trial it cannot be made, and the
    // identification stands without it, saying why.
    let out = dynid(&[
        "identify",
        "--model",
        p(&dir.join("human.urdf")),
        "--trajectory",
        p(&dir.join("train.csv")),
        "--wrench",
        p(&dir.join("train_w.csv")),
        "--validate",
        p(&dir.join("short.csv")),
        p(&dir.join("short_w.csv")),
        "--out",
        p(&dir.join("u.json")),
    ]);
    ok(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("floor on the unseen trials was not estimated"));
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("u.json")).unwrap()).unwrap();
    assert!(j["validation_pooled"]["floor"]["error"].as_str().unwrap().contains("do not determine them"));
    assert!(j["validation_baseline"].is_null(), "no prior, no baseline: {}", j["validation_baseline"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn holdout_and_reconstruct_show_the_processing_and_the_tables() {
    let dir = tmpdir("id-holdout");
    let spec = "builtin:human";
    let m = model::Model::load(spec, &Default::default()).unwrap();
    for (name, seed, secs) in [("a", 6, 24.0), ("b", 7, 24.0), ("test", 8, 10.0)] {
        let t = smooth_trajectory(&m, secs, 100.0, seed, 0.3);
        write_trajectory(&dir.join(format!("{name}.csv")), &m, &t).unwrap();
        positions_only(&dir.join(format!("{name}.csv")));
        write_wrench(&dir.join(format!("{name}_w.csv")), &wrench_of(&m, &t)).unwrap();
    }
    std::fs::write(dir.join("trials.csv"), "trajectory,wrench\na.csv,a_w.csv\nb.csv,b_w.csv\n").unwrap();
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(f)).unwrap()).unwrap()
    };
    // One trial: K contiguous blocks, each predicted by a fit on the rest.
    let stdout = ok(&dynid(&[
        "identify",
        "--model",
        spec,
        "--trajectory",
        p(&dir.join("a.csv")),
        "--wrench",
        p(&dir.join("a_w.csv")),
        "--holdout",
        "3",
        "--out",
        p(&dir.join("h1.json")),
    ]));
    assert!(stdout.contains("holdout (3 contiguous time blocks") && stdout.contains("floor"), "{stdout}");
    let h = &read("h1.json")["holdout"];
    assert_eq!(h["scheme"], "blocks");
    assert_eq!(h["pieces"].as_array().unwrap().len(), 3);
    assert_eq!(h["pooled"]["baseline_residual"].as_array().unwrap().len(), 6);
    assert!(h["floor"]["identified_beyond_floor"].as_array().unwrap().len() == 6);
    let samples: u64 = h["pieces"].as_array().unwrap().iter().map(|x| x["samples"].as_u64().unwrap()).sum();
    assert_eq!(h["pooled"]["samples"].as_u64().unwrap(), samples);
    // Exact data of the tables' own body: what the fit did not see is predicted about as well as the truth does.
    for c in 0..6 {
        let (i, b) = (
            h["pooled"]["residual"][c]["rms"].as_f64().unwrap(),
            h["pooled"]["baseline_residual"][c]["rms"].as_f64().unwrap(),
        );
        assert!(i <= 1.05 * b, "channel {c}: identified {i} against the tables' (the truth's) {b}");
    }
    // A session: folds of whole trials (the default K = 5 is capped at the two trials).
    ok(&dynid(&[
        "identify",
        "--model",
        spec,
        "--trials",
        p(&dir.join("trials.csv")),
        "--holdout",
        "--validate",
        p(&dir.join("test.csv")),
        p(&dir.join("test_w.csv")),
        "--out",
        p(&dir.join("h2.json")),
    ]));
    let j = read("h2.json");
    assert_eq!(j["holdout"]["scheme"], "trials");
    assert_eq!(j["holdout"]["folds"], 2);
    assert_eq!(j["validation_pooled"]["floor"]["residual"].as_array().unwrap().len(), 6);
    let out = dynid(&[
        "identify",
        "--model",
        spec,
        "--trials",
        p(&dir.join("trials.csv")),
        "--holdout",
        "1",
        "--out",
        p(&dir.join("x.json")),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--holdout 1: needs at least 2 folds"));
    // reconstruct with the measured wrench: the same figures as identify --validate, on the same processing.
    let out = dynid(&[
        "reconstruct",
        "--model",
        spec,
        "--params",
        p(&dir.join("h2.json")),
        "--trajectory",
        p(&dir.join("test.csv")),
        "--wrench",
        p(&dir.join("test_w.csv")),
        "--out",
        p(&dir.join("pred.csv")),
        "--json",
    ]);
    let r: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
    let v = &j["validation"][0];
    assert_eq!(r["processing"], v["processing"]);
    for c in 0..6 {
        let (a, b) =
            (r["comparison"]["residual"][c]["rms"].as_f64().unwrap(), v["residual"][c]["rms"].as_f64().unwrap());
        assert!((a - b).abs() <= 1e-9 * b.max(1.0), "channel {c}: reconstruct {a}, identify {b}");
        let (a, b) = (
            r["comparison"]["baseline_residual"][c]["rms"].as_f64().unwrap(),
            v["baseline_residual"][c]["rms"].as_f64().unwrap(),
        );
        assert!((a - b).abs() <= 1e-9 * b.max(1.0), "channel {c}: tables {a} against {b}");
    }
    let pred = dynid::io::csv::read_wrench(&dir.join("pred.csv"), &Default::default()).unwrap();
    assert_eq!(pred.len() as u64, v["samples"].as_u64().unwrap());
    let text = ok(&dynid(&[
        "reconstruct",
        "--model",
        spec,
        "--params",
        p(&dir.join("h2.json")),
        "--trajectory",
        p(&dir.join("test.csv")),
        "--wrench",
        p(&dir.join("test_w.csv")),
        "--no-filter",
        "--out",
        p(&dir.join("raw.csv")),
    ]));
    assert!(text.contains("processing: no kinematics filter") && text.contains("unfiltered"), "{text}");
    assert!(text.contains("prior"), "{text}");
    let out = dynid(&[
        "reconstruct",
        "--model",
        spec,
        "--params",
        p(&dir.join("h2.json")),
        "--trajectory",
        p(&dir.join("test.csv")),
        "--cutoff",
        "auto",
        "--out",
        p(&dir.join("x.csv")),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("give --wrench"), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&dir).ok();
}
