//! Recognition end to end on the synthetic lab: manifest → database → queries (leave-one-out, crossed, other
//! rates), the elastic variant against the plain one, identification after recognition, the CLI, bad input.

mod common;

use common::gpu::gpu_backend_or_skip;
use dynid::compute::Backend;
use dynid::recognition::build::{BuildOptions, build_database, read_entry, read_manifest};
use dynid::recognition::database::Database;
use dynid::recognition::evaluate::{evaluate, labelled_queries};
use dynid::recognition::preprocess::convert_rate;
use dynid::recognition::recognize::{Matching, Query, RecognizeOptions, prepare_queries, recognize, score};
use dynid::sim::lab::{LabConfig, record_lab};
use dynid::sim::subject::SubjectProfile;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// S1 (3 repetitions) and S3 (1 repetition) of warmup, recorded once for all tests of this file.
fn labs() -> &'static (PathBuf, PathBuf) {
    static LABS: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    LABS.get_or_init(|| {
        let root = std::env::temp_dir().join(format!("dynid-recognition-lab-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let record = |subject: &str, reps: usize, seed: u64| {
            let mut c = LabConfig::new(vec!["warmup".into()], SubjectProfile::builtin(subject).unwrap(), seed);
            c.repetitions = reps;
            c.imu_errors = None;
            let dir = root.join(subject);
            record_lab(&c, &dir, &mut |_, _| {}).unwrap();
            dir
        };
        (record("S1", 3, 11), record("S3", 1, 13))
    })
}

fn build(lab: &Path, name: &str) -> Database {
    let entries = read_manifest(&lab.join("manifest.csv"), true).unwrap();
    let path = lab.join(name);
    let mut builder = build_database(&entries, &path, &BuildOptions::default(), &|_, _| {}).unwrap();
    let urdf = lab.join("S1.urdf");
    let model = dynid::model::Model::load(urdf.to_str().unwrap(), &Default::default()).unwrap();
    builder.model("S1.urdf", dynid::model::fingerprint(&model));
    builder.write(&path).unwrap();
    Database::open(&path).unwrap()
}

fn s1_db() -> &'static Database {
    static DB: OnceLock<Database> = OnceLock::new();
    DB.get_or_init(|| build(&labs().0, "s1.db"))
}

fn dynid(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dynid")).args(args).output().unwrap()
}

#[test]
fn the_database_holds_every_repetition_with_its_reference_and_trajectory() {
    let db = s1_db();
    assert_eq!((db.n_motions(), db.n_repetitions()), (6, 18));
    assert_eq!(db.channels(), ["fx", "fy", "fz", "mx", "my", "mz"]);
    for m in db.motions() {
        assert_eq!(m.series, "warmup");
        let r = m.reference.expect("reference recording stored");
        assert_eq!(r.sample_rate_hz, 200.0);
        // The reference is stored raw: its length is the recording's, not the motion's.
        assert_eq!(r.n_samples as f64, (m.repetitions[0].duration_s.unwrap() * 200.0).round() + 1.0);
        for (k, rep) in m.repetitions.iter().enumerate() {
            let traj = db.trajectory_path(db.motions().position(|x| x.motion == m.motion).unwrap(), k).unwrap();
            assert!(traj.exists(), "{}", traj.display());
            assert!(rep.start_time_s.is_some() && rep.recut.is_some());
        }
        // Normalised: every channel of every repetition peaks at 1.
        for r in 0..m.n_repetitions {
            for c in 0..6 {
                let max = m.channel(r, c).iter().fold(0f32, |a, v| a.max(v.abs()));
                assert!((max - 1.0).abs() < 1e-6, "{} rep {r} channel {c}: {max}", m.motion);
            }
        }
    }
}

#[test]
fn a_repetition_of_the_database_is_recognised_at_100_percent() {
    // A query equal to a stored repetition's recording is prepared exactly as that repetition was (same
    // reference, same cut, same length, same normalisation), so it scores 100 % against it (report, Figure 16).
    let db = s1_db();
    let entries = read_manifest(&labs().0.join("manifest.csv"), true).unwrap();
    let queries: Vec<Query> = entries
        .iter()
        .map(|e| {
            let rec = read_entry(e, Some(db.channels()), "wrench.csv").unwrap();
            Query {
                source: e.path_text.clone(),
                sample_rate_hz: rec.sample_rate().unwrap(),
                data: rec.data,
                exclude: None,
            }
        })
        .collect();
    let results = recognize(db, &Backend::cpu(), &queries, None, &RecognizeOptions::default()).unwrap();
    for (e, r) in entries.iter().zip(&results) {
        let best = r.best().unwrap();
        assert_eq!(&best.name, e.motion.as_ref().unwrap(), "{}", e.path_text);
        assert_eq!(best.criterion, 100.0, "{}", e.path_text);
        assert_eq!(db.motion(best.motion).repetitions[best.best_repetition].source, e.path_text);
        // The ranking is sorted and complete.
        assert_eq!(r.ranking.len(), 6);
        assert!(r.ranking.windows(2).all(|w| w[0].criterion >= w[1].criterion));
    }
}

#[test]
fn leave_one_out_and_crossed_recognition_are_accurate() {
    let db = s1_db();
    let (s1, s3) = labs();
    let loo_entries = read_manifest(&s1.join("manifest.csv"), true).unwrap();
    let loo = labelled_queries(db, &loo_entries, "wrench.csv", true).unwrap();
    assert!(loo.iter().all(|q| q.query.exclude.is_some()));
    let matchings = [Matching::Plain, Matching::Elastic { band_fraction: 0.03 }];
    let (cells, answers) = evaluate(db, &Backend::cpu(), &loo, &[0.05, 0.1], &matchings, None).unwrap();
    for c in &cells {
        println!("LOO {:?} ε {}: {}/{}", c.matching, c.eps, c.correct, c.total);
        assert_eq!(c.total, 18);
        // Chance is 3/18; the report-size figures (27 repetitions) are in docs/recognition.md.
        assert!(c.correct >= 12, "{c:?}");
    }
    // The excluded repetition is never the answer.
    for a in &answers {
        let (k, r) = loo[a.index].query.exclude.unwrap();
        for s in &a.recognition.ranking {
            if s.motion == k {
                assert!(s.per_repetition[r].is_nan());
                assert_ne!(s.best_repetition, r);
            }
        }
    }
    let crossed =
        labelled_queries(db, &read_manifest(&s3.join("manifest.csv"), true).unwrap(), "wrench.csv", false).unwrap();
    let (cells, _) = evaluate(db, &Backend::cpu(), &crossed, &[0.05, 0.1], &matchings, None).unwrap();
    for c in &cells {
        println!("S3 crossed {:?} ε {}: {}/{}", c.matching, c.eps, c.correct, c.total);
        assert!(c.correct >= 3, "{c:?}");
    }
}

/// The tuning's accuracy (elastic answers without the criteria of repetitions that cannot win) is the full
/// evaluation's, cell for cell, and each query's recognised motion is the one the full ranking puts first — on
/// leave-one-out and crossed queries, over ε small enough that few samples match and large enough that most do,
/// and bands from none to wide.
#[test]
fn pruned_elastic_answers_equal_the_full_ranking() {
    use dynid::recognition::evaluate::accuracy;
    use dynid::recognition::recognize::recognised_motions_elastic;
    let db = s1_db();
    let (s1, s3) = labs();
    let eps = [0.01f32, 0.05, 0.2, 0.6, 0.03];
    let matchings = [
        Matching::Plain,
        Matching::Elastic { band_fraction: 0.0 },
        Matching::Elastic { band_fraction: 0.05 },
        Matching::Elastic { band_fraction: 0.2 },
    ];
    for (lab, loo) in [(s1, true), (s3, false)] {
        let queries =
            labelled_queries(db, &read_manifest(&lab.join("manifest.csv"), true).unwrap(), "wrench.csv", loo).unwrap();
        let (full, _) = evaluate(db, &Backend::cpu(), &queries, &eps, &matchings, None).unwrap();
        assert_eq!(accuracy(db, &Backend::cpu(), &queries, &eps, &matchings).unwrap(), full, "loo {loo}");
        let batch: Vec<_> = queries.iter().map(|q| q.query.clone()).collect();
        let prepared = prepare_queries(db, &batch, None).unwrap();
        for band_fraction in [0.0, 0.05, 0.2] {
            let pruned = recognised_motions_elastic(db, &prepared, band_fraction, &eps).unwrap();
            for (e, &eps_e) in eps.iter().enumerate() {
                let options =
                    RecognizeOptions { eps: eps_e, weights: None, matching: Matching::Elastic { band_fraction } };
                let ranked = score(db, &Backend::cpu(), &prepared, &options).unwrap();
                let want: Vec<Option<usize>> = ranked.iter().map(|r| r.best().map(|b| b.motion)).collect();
                let got: Vec<Option<usize>> = pruned[e].iter().map(|p| p.map(|p| prepared.motions[p])).collect();
                assert_eq!(got, want, "loo {loo} band {band_fraction} ε {eps_e}");
            }
        }
    }
}

#[test]
fn elastic_matching_with_a_zero_band_is_the_plain_criterion_and_grows_with_the_band() {
    let db = s1_db();
    let entries = read_manifest(&labs().1.join("manifest.csv"), true).unwrap();
    let queries: Vec<Query> =
        labelled_queries(db, &entries, "wrench.csv", false).unwrap().into_iter().map(|q| q.query).collect();
    let prepared = prepare_queries(db, &queries, Some("warmup")).unwrap();
    let run = |matching| {
        score(db, &Backend::cpu(), &prepared, &RecognizeOptions { eps: 0.05, weights: None, matching }).unwrap()
    };
    let plain = run(Matching::Plain);
    let zero = run(Matching::Elastic { band_fraction: 0.0 });
    let wide = run(Matching::Elastic { band_fraction: 0.05 });
    for ((p, z), w) in plain.iter().zip(&zero).zip(&wide) {
        assert_eq!(p, z);
        for (sp, sw) in p.ranking.iter().zip(&w.ranking) {
            let _ = sw;
            let swm = w.ranking.iter().find(|s| s.motion == sp.motion).unwrap();
            for (a, b) in sp.per_repetition.iter().zip(&swm.per_repetition) {
                assert!(b >= a, "elastic {b} < plain {a}");
            }
        }
    }
}

#[test]
fn a_query_recorded_at_another_rate_is_recognised_the_same() {
    let db = s1_db();
    let entries = read_manifest(&labs().1.join("manifest.csv"), true).unwrap();
    let q = labelled_queries(db, &entries, "wrench.csv", false).unwrap();
    let at_200: Vec<Query> = q.iter().map(|q| q.query.clone()).collect();
    let at_500: Vec<Query> = at_200
        .iter()
        .map(|q| Query { data: convert_rate(&q.data, 200.0, 500.0).unwrap(), sample_rate_hz: 500.0, ..q.clone() })
        .collect();
    let opts = RecognizeOptions::default();
    let a = recognize(db, &Backend::cpu(), &at_200, None, &opts).unwrap();
    let b = recognize(db, &Backend::cpu(), &at_500, None, &opts).unwrap();
    let mut same = 0;
    for (x, y) in a.iter().zip(&b) {
        same += usize::from(x.best().unwrap().motion == y.best().unwrap().motion);
        assert!((x.best().unwrap().criterion - y.best().unwrap().criterion).abs() < 10.0);
    }
    assert!(same >= 5, "{same}/6 recognised alike");
}

#[test]
fn identification_after_recognition_uses_the_closest_repetitions_trajectory() {
    let (s1, s3) = labs();
    let _ = s1_db();
    // The first S3 motion the plain criterion recognises (the crossed accuracy itself is tested above).
    let db = s1_db();
    let q = labelled_queries(db, &read_manifest(&s3.join("manifest.csv"), true).unwrap(), "wrench.csv", false).unwrap();
    let results = recognize(
        db,
        &Backend::cpu(),
        &q.iter().map(|q| q.query.clone()).collect::<Vec<_>>(),
        None,
        &RecognizeOptions::default(),
    )
    .unwrap();
    let hit =
        q.iter().zip(&results).find(|(q, r)| r.best().unwrap().name == q.motion).expect("one S3 motion recognised");
    let motion = hit.0.motion.clone();
    let query = s3.join(format!("S3/warmup/rep01/{motion}"));
    let out = s3.join("id_after.json");
    let (db_path, wrench, report) = (s1.join("s1.db"), query.join("wrench.csv"), s3.join("id_after_report"));
    let identify_with = |model: &str| {
        let mut args = vec!["recognize", "--db", db_path.to_str().unwrap(), "--query", query.to_str().unwrap()];
        args.extend(["--identify", "--wrench", wrench.to_str().unwrap(), "--model", model]);
        args.extend(["--out", out.to_str().unwrap(), "--backend", "cpu", "--json"]);
        args.extend(["--report", report.to_str().unwrap()]);
        dynid(&args)
    };
    let o = identify_with(s1.join("S1.urdf").to_str().unwrap());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["recognised"]["motion"], motion.as_str(), "{v}");
    // The report has every figure, the reconstructed wrench (Figure 22) included.
    for f in ["index.html", "criteria.png", "closest.png", "parameters.png", "wrench.png", "wrench.svg"] {
        assert!(report.join(f).exists(), "report/{f}");
    }
    let id: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let values = id["base_parameters"].as_array().unwrap_or_else(|| panic!("{id}"));
    assert!(values.len() > 50);
    // The identified total mass is that of the query subject (S3), not of the database's (S1), within 5 %.
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s3.join("truth.json")).unwrap()).unwrap();
    let mass = truth["subject"]["mass_kg"].as_f64().unwrap();
    let identified = id["total_mass"].as_f64().unwrap_or_else(|| panic!("{id}"));
    assert!((identified - mass).abs() < 0.05 * mass, "identified {identified} kg, S3 weighs {mass} kg");
    // A model other than the database's is refused.
    let o = identify_with("builtin:human");
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not the model the database was built for"));
}

#[test]
fn the_cli_builds_describes_recognises_and_evaluates() {
    let (s1, s3) = labs();
    let db = s3.join("cli.db");
    let o = dynid(&[
        "db",
        "build",
        "--manifest",
        s1.join("manifest.csv").to_str().unwrap(),
        "--out",
        db.to_str().unwrap(),
        "--model",
        s1.join("S1.urdf").to_str().unwrap(),
        "--recut-channel",
        "fz",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = dynid(&["db", "info", db.to_str().unwrap(), "--json"]);
    assert!(o.status.success());
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(info["n_repetitions"], 18);
    assert_eq!(info["preprocessing"]["recut_channels"]["one"], 2);
    assert_eq!(info["motions"][0]["subjects"][0], "S1");

    let o = dynid(&["recognize", "--db", db.to_str().unwrap(), "--queries", s3.join("manifest.csv").to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("accuracy: "));

    let out = s3.join("eval");
    let o = dynid(&[
        "eval",
        "recognition",
        "--db",
        db.to_str().unwrap(),
        "--queries",
        s1.join("manifest.csv").to_str().unwrap(),
        "--leave-one-out",
        "--eps",
        "0.05",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("accuracy.csv")).unwrap();
    assert!(csv.starts_with("series,matching,eps,correct,total,percent\nwarmup,plain,0.05,"), "{csv}");
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["answers"].as_array().unwrap().len(), 18);

    // Leave-one-out with another subject's manifest is refused: those are not the database's repetitions.
    let o = dynid(&[
        "eval",
        "recognition",
        "--db",
        db.to_str().unwrap(),
        "--queries",
        s3.join("manifest.csv").to_str().unwrap(),
        "--leave-one-out",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("leave-one-out needs the database's own manifest"));
}

#[test]
fn bad_queries_and_databases_are_refused_with_clear_errors() {
    let db = s1_db();
    let good = Query {
        source: "q.csv".into(),
        data: nalgebra::DMatrix::from_fn(400, 6, |i, c| (i as f64 * 0.05 + c as f64).sin()),
        sample_rate_hz: 200.0,
        exclude: None,
    };
    let run = |q: Query| recognize(db, &Backend::cpu(), &[q], None, &RecognizeOptions::default());
    assert!(run(good.clone()).is_ok());
    let e = run(Query { data: nalgebra::DMatrix::zeros(400, 5), ..good.clone() }).unwrap_err().to_string();
    assert!(e.contains("q.csv") && e.contains("expected 6"), "{e}");
    let mut nan = good.data.clone();
    nan[(7, 2)] = f64::NAN;
    let e = run(Query { data: nan, ..good.clone() }).unwrap_err().to_string();
    assert!(e.contains("q.csv") && e.contains("sample 7") && e.contains("fz"), "{e}");
    let e = recognize(db, &Backend::cpu(), std::slice::from_ref(&good), Some("taisou9"), &RecognizeOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("taisou9") && e.contains("warmup"), "{e}");
    assert!(recognize(db, &Backend::cpu(), &[], None, &RecognizeOptions::default()).is_err());
    let bad_eps = RecognizeOptions { eps: 0.0, ..Default::default() };
    assert!(recognize(db, &Backend::cpu(), std::slice::from_ref(&good), None, &bad_eps).is_err());

    // A truncated or altered file.
    let bytes = std::fs::read(db.path()).unwrap();
    let dir = labs().1.join("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let truncated = dir.join("truncated.db");
    std::fs::write(&truncated, &bytes[..bytes.len() - 100]).unwrap();
    let e = Database::open(&truncated).unwrap_err().to_string();
    assert!(e.contains("truncated"), "{e}");
    let mut altered = bytes.clone();
    let n = altered.len();
    altered[n - 3] ^= 0x40; // inside the last tensor (a reference recording)
    let altered_path = dir.join("altered.db");
    std::fs::write(&altered_path, &altered).unwrap();
    let e = Database::open(&altered_path).unwrap_err().to_string();
    assert!(e.contains("checksum mismatch"), "{e}");
    // An empty manifest, a missing recording.
    let m = dir.join("empty.csv");
    std::fs::write(&m, "path,series,motion\n").unwrap();
    assert!(read_manifest(&m, true).unwrap_err().to_string().contains("no recordings"));
    std::fs::write(&m, "path,series,motion\nnowhere.csv,warmup,M1\n").unwrap();
    let entries = read_manifest(&m, true).unwrap();
    let e = build_database(&entries, &dir.join("x.db"), &BuildOptions::default(), &|_, _| {}).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("nowhere.csv"), "{e}");
}

#[test]
fn batch_shards_union_equals_one_full_run_and_reruns_skip_finished_rows() {
    let (s1, s3) = labs();
    let _ = s1_db();
    let dir = s3.join("batch");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let manifest = dir.join("subjects.csv");
    // P01 by the report's least squares (no anthropometry), P02 under its tables: its two short motions give OLS
    // fewer rows than base parameters, which OLS refuses.
    let mut text = String::from("subject,path,series,mass,height,sex\n");
    for (i, m) in ["M1", "M2", "M3", "M4"].iter().enumerate() {
        let (subject, anthropometry) = if i < 2 { ("P01", ",,") } else { ("P02", "75,1.8,male") };
        text.push_str(&format!("{subject},{}/S3/warmup/rep01/{m},warmup,{anthropometry}\n", s3.display()));
    }
    std::fs::write(&manifest, text).unwrap();
    let (db, model) = (s1.join("s1.db"), s1.join("S1.urdf"));
    let run = |out: &Path, shard: Option<&str>| {
        let mut args = vec!["batch", "--db", db.to_str().unwrap(), "--model", model.to_str().unwrap()];
        args.extend(["--manifest", manifest.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "2"]);
        if let Some(s) = shard {
            args.extend(["--shard", s]);
        }
        let o = dynid(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let files = |out: &Path| {
        let mut v: Vec<(String, serde_json::Value)> = Vec::new();
        for subject in std::fs::read_dir(out).unwrap() {
            for f in std::fs::read_dir(subject.unwrap().path()).unwrap() {
                let p = f.unwrap().path();
                // The rows' results; their report directories beside them are checked below.
                if p.extension().is_none_or(|e| e != "json") {
                    assert!(p.join("index.html").exists(), "{}: not a report directory", p.display());
                    continue;
                }
                let rel = p.strip_prefix(out).unwrap().display().to_string();
                v.push((rel, serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()));
            }
        }
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    };
    let (full, sharded) = (dir.join("full"), dir.join("sharded"));
    let out = run(&full, None);
    assert!(out.contains("4 rows in shard 1/1, 0 already done, 4 to run"), "{out}");
    let a = run(&sharded, Some("1/2"));
    assert!(a.contains("2 rows in shard 1/2"), "{a}");
    run(&sharded, Some("2/2"));
    let (f, s) = (files(&full), files(&sharded));
    assert_eq!(f.len(), 4);
    assert_eq!(f, s, "the union of the shards differs from the full run");
    // A rerun skips what is finished.
    let again = run(&full, None);
    assert!(again.contains("4 already done, 0 to run"), "{again}");
    // Bad shards are usage errors.
    let o = dynid(&["batch", "--db", "x", "--model", "y", "--manifest", "z", "--out", "w", "--shard", "3/2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 ≤ I ≤ N"));
}

#[test]
fn the_pipeline_recognises_and_identifies_one_new_subject() {
    let (s1, s3) = labs();
    let _ = s1_db();
    let out = s3.join("pipeline");
    let plates = s3.join("S3/warmup/rep01/M1/wrench.csv");
    let (db, model) = (s1.join("s1.db"), s1.join("S1.urdf"));
    let mut args = vec!["pipeline", "--db", db.to_str().unwrap(), "--model", model.to_str().unwrap()];
    args.extend(["--plates", plates.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let o = dynid(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "recognition.json",
        "identification.json",
        "wrench_measured.csv",
        "wrench_reconstructed.csv",
        "report/index.html",
        "report/wrench.png",
        "report/wrench.svg",
        "report/criteria.svg",
        "report/closest.png",
        "report/parameters.png",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let id: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("identification.json")).unwrap()).unwrap();
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s3.join("truth.json")).unwrap()).unwrap();
    let (mass, identified) = (truth["subject"]["mass_kg"].as_f64().unwrap(), id["total_mass"].as_f64().unwrap());
    assert!((identified - mass).abs() < 0.05 * mass, "{identified} vs {mass}");
    // The measured and reconstructed wrenches share their time axis.
    let times = |f: &str| -> Vec<String> {
        std::fs::read_to_string(out.join(f))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().to_string())
            .collect()
    };
    assert_eq!(times("wrench_measured.csv"), times("wrench_reconstructed.csv"));
    // A plates file without the wrench columns is refused with its name.
    let bad = s3.join("pipeline_bad.csv");
    std::fs::write(&bad, "time,fz\n0,1\n0.01,2\n").unwrap();
    let mut args = vec!["pipeline", "--db", db.to_str().unwrap(), "--model", model.to_str().unwrap()];
    args.extend(["--plates", bad.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let o = dynid(&args);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("pipeline_bad.csv"), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn the_gpu_backend_recognises_exactly_as_the_cpu() {
    // Leave-one-out queries (every query excludes its own repetition), plain and weighted means, plain and elastic
    // matching, the GPU with its own limits and with bindings of one longest repetition (each motion's repetitions
    // span chunks): the same rankings, criteria and per-repetition values, bit for bit.
    let Some(gpu) = gpu_backend_or_skip("the_gpu_backend_recognises_exactly_as_the_cpu") else { return };
    let Backend::Gpu(ctx) = &gpu else { unreachable!() };
    let db = s1_db();
    let rep_bytes = db.motions().map(|m| (db.channels().len() * m.length * 4) as u64).max().unwrap();
    let chunked = Backend::Gpu(std::sync::Arc::new(ctx.as_ref().clone().with_max_chunk_bytes(rep_bytes).unwrap()));
    let entries = read_manifest(&labs().0.join("manifest.csv"), true).unwrap();
    let queries: Vec<Query> =
        labelled_queries(db, &entries, "wrench.csv", true).unwrap().into_iter().map(|q| q.query).collect();
    let prepared = prepare_queries(db, &queries, None).unwrap();
    let weights = [1.0, 0.5, 2.0, 0.0, 1.0, 1.0];
    let matchings = [Matching::Plain, Matching::Elastic { band_fraction: 0.05 }];
    for (weights, matching) in [None, Some(weights[..db.channels().len()].to_vec())]
        .into_iter()
        .flat_map(|w| matchings.map(|m| (w.clone(), m)))
    {
        let options = RecognizeOptions { eps: 0.05, weights, matching };
        let on_cpu = score(db, &Backend::cpu(), &prepared, &options).unwrap();
        for backend in [&gpu, &chunked] {
            let on_gpu = score(db, backend, &prepared, &options).unwrap();
            assert_eq!(on_gpu.len(), on_cpu.len());
            for (g, c) in on_gpu.iter().zip(&on_cpu) {
                assert_eq!(g.ranking.len(), c.ranking.len(), "{}", c.query);
                for (a, b) in g.ranking.iter().zip(&c.ranking) {
                    assert_eq!((a.motion, a.best_repetition, a.criterion), (b.motion, b.best_repetition, b.criterion));
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&a.per_repetition), bits(&b.per_repetition), "{} motion {}", c.query, a.motion);
                }
            }
        }
    }
}

/// `pipeline --session`: every recording of a manifest recognised and aligned, all identified together by the
/// session estimator on the subject-scaled model; the weighed mass is held, every segment is physically
/// consistent, the subject URDF and the report's segments are written. A manifest without a `path` column is
/// refused with its name and line.
#[test]
fn the_pipeline_identifies_a_session_of_recordings_together() {
    let (s1, s3) = labs();
    let _ = s1_db();
    let out = s3.join("pipeline_session");
    let mut list = String::from("path\n");
    for m in ["M1", "M2", "M3"] {
        list.push_str(&format!("S3/warmup/rep01/{m}\n"));
    }
    let manifest = s3.join("session.csv");
    std::fs::write(&manifest, list).unwrap();
    let (db, model) = (s1.join("s1.db"), s1.join("S1.urdf"));
    let pipeline = |manifest: &Path, out: &Path, extra: &[&str]| {
        let mut args = vec!["pipeline", "--db", db.to_str().unwrap(), "--model", model.to_str().unwrap()];
        args.extend(["--session", manifest.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        args.extend(extra);
        dynid(&args)
    };
    let subject = ["--subject-mass", "75", "--subject-height", "1.80"];
    let o = pipeline(&manifest, &out, &subject);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["recognition.json", "identification.json", "subject.urdf", "report/index.html", "report/segments.png"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let id: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("identification.json")).unwrap()).unwrap();
    assert_eq!(id["method"], "bayes");
    assert_eq!(id["session"]["trials"].as_array().unwrap().len(), 3);
    assert!((id["total_mass"].as_f64().unwrap() - 75.0).abs() < 0.5, "{}", id["total_mass"]);
    assert!(id["session"]["segments"].as_array().unwrap().iter().all(|s| s["physically_consistent"] == true));
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("recognition.json")).unwrap()).unwrap();
    assert_eq!(rec["recordings"].as_array().unwrap().len(), 3);
    let shifts = |rec: &serde_json::Value| -> Vec<f64> {
        rec["recordings"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|r| {
                r["placement_shift_m"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>()
            })
            .collect()
    };
    assert!(shifts(&rec).iter().any(|x| x.abs() > 1e-4), "no recording was placed on the plates: {:?}", shifts(&rec));
    assert!(id["session"]["kinematic_offsets"].as_array().unwrap().is_empty());
    // Borrowed kinematics weigh at most the method's bound.
    let weight = &id["session"]["estimator"]["data_weight"];
    assert_eq!(weight["at_most"], dynid::method::BORROWED_KINEMATICS_MAX_WEIGHT, "{weight}");
    assert!(id["session"]["estimator"]["data_tempering"].as_f64().unwrap() <= 0.1 + 1e-12);
    // Kept where the database subject stood, and with every joint's shared offset modelled.
    let kept = s3.join("pipeline_session_kept");
    let o = pipeline(&manifest, &kept, &[&subject[..], &["--no-place-on-plates", "--joint-offset-sd", "3"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(kept.join("recognition.json")).unwrap()).unwrap();
    assert!(shifts(&rec).iter().all(|x| *x == 0.0), "{:?}", shifts(&rec));
    let id: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(kept.join("identification.json")).unwrap()).unwrap();
    assert_eq!(id["session"]["kinematic_offsets"].as_array().unwrap().len(), 30);
    // A data weight needs the subject's tables to weigh against.
    let o = pipeline(&manifest, &kept, &["--data-weight", "0.1"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--subject-mass"), "{}", String::from_utf8_lossy(&o.stderr));
    let bad = s3.join("session_bad.csv");
    std::fs::write(&bad, "file\nS3/warmup/rep01/M1\n").unwrap();
    let o = pipeline(&bad, &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("session_bad.csv") && err.contains("line 1"), "{err}");
}

/// `db tune` (here `db build --tune`) stores, per series, the grid point of the best leave-one-out accuracy,
/// the same accuracy `eval recognition --leave-one-out` measures there independently, and no point of the grid
/// beats it; `--eps auto` then recognises with it and says so; an untuned database is refused by name; the
/// tensors (and the checksum) are untouched.
#[test]
fn tuning_chooses_the_best_leave_one_out_point_and_eps_auto_uses_it() {
    let lab = &labs().0;
    let dir = lab.join("tune");
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("tuned.db");
    let manifest = lab.join("manifest.csv");
    let (m, d) = (manifest.to_str().unwrap(), db.to_str().unwrap());
    let o = dynid(&["db", "build", "--manifest", m, "--out", d, "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let untuned = std::fs::read(&db).unwrap();
    let q = lab.join("S1/warmup/rep01/M2");
    let o = dynid(&["recognize", "--db", d, "--query", q.to_str().unwrap(), "--eps", "auto"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("has not been tuned") && err.contains("db tune"), "{err}");
    let o = dynid(&["recognize", "--db", d, "--query", q.to_str().unwrap(), "--eps", "0.1", "--elastic", "auto"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--elastic auto") && err.contains("has not been tuned"), "{err}");

    let grid = ["--eps-grid", "0.02,0.05,0.2", "--elastic-grid", "0,0.05"];
    let o = dynid(&[&["db", "tune", d, "--manifest", m, "--json"][..], &grid[..]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let choice = &t["series"]["warmup"];
    // The independent measurement: eval recognition, leave-one-out, over the same grid.
    let out = dir.join("eval");
    let o = dynid(&[
        "eval",
        "recognition",
        "--db",
        d,
        "--queries",
        m,
        "--leave-one-out",
        "--eps",
        "0.02,0.05,0.2",
        "--elastic",
        "0.05",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = std::fs::read_to_string(out.join("accuracy.csv")).unwrap();
    let rows: Vec<(String, f64, usize)> = table
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[1].to_string(), f[2].parse().unwrap(), f[3].parse().unwrap())
        })
        .collect();
    assert_eq!(rows.len(), 6);
    let best = rows.iter().map(|r| r.2).max().unwrap();
    assert_eq!(choice["correct"].as_u64().unwrap() as usize, best, "{table}\n{choice}");
    let label = choice["matching"].as_str().unwrap();
    let eps = choice["eps"].as_f64().unwrap();
    assert!(
        rows.iter().any(|r| r.0 == label && (r.1 - eps).abs() < 1e-6 && r.2 == best),
        "the chosen point {label} ε {eps} is not a best row of\n{table}"
    );
    // The tensors are as they were: same data section, checksum still verified on open.
    let tuned = Database::open(&db).unwrap();
    let header = |b: &[u8]| u64::from_le_bytes(b[..8].try_into().unwrap()) as usize + 8;
    assert_eq!(tuned.file_bytes()[header(tuned.file_bytes())..], untuned[header(&untuned)..]);
    assert_eq!(tuned.metadata()["tuning"]["series"]["warmup"], *choice);
    // --eps auto recognises with the tuned point and reports it.
    let o = dynid(&["recognize", "--db", d, "--query", q.to_str().unwrap(), "--eps", "auto", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((r["eps"].as_f64().unwrap() - eps).abs() < 1e-6);
    assert_eq!(r["matching"], label);
    assert_eq!(r["tuned"]["leave_one_out_correct"], choice["correct"]);
    // --elastic auto: the tuned matching with the ε given; an explicit band overrides the tuned one.
    let o =
        dynid(&["recognize", "--db", d, "--query", q.to_str().unwrap(), "--eps", "0.3", "--elastic", "auto", "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((r["eps"].as_f64().unwrap() - 0.3).abs() < 1e-6);
    assert_eq!(r["matching"], label);
    let o =
        dynid(&["recognize", "--db", d, "--query", q.to_str().unwrap(), "--eps", "auto", "--elastic", "0.1", "--json"]);
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((r["matching"].as_str().unwrap(), r["eps"].as_f64().unwrap() as f32), ("elastic(0.1)", eps as f32));
    let o = dynid(&["recognize", "--db", d, "--query", q.to_str().unwrap(), "--elastic", "wide"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("in [0, 1] or `auto`"));
    // eval recognition --eps auto: the tuned point alone, the same leave-one-out count as the tuning's (one series
    // here, so the pooled choice is warmup's).
    let auto_out = dir.join("eval_auto");
    let o = dynid(&[
        "eval",
        "recognition",
        "--db",
        d,
        "--queries",
        m,
        "--leave-one-out",
        "--eps",
        "auto",
        "--out",
        auto_out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let auto_table = std::fs::read_to_string(auto_out.join("accuracy.csv")).unwrap();
    let row: Vec<String> = auto_table.lines().nth(1).unwrap().split(',').map(String::from).collect();
    assert_eq!(auto_table.lines().count(), 2, "{auto_table}");
    assert_eq!((row[1].as_str(), row[3].parse::<u64>().unwrap()), (label, choice["correct"].as_u64().unwrap()));
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(auto_out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["tuned"]["leave_one_out_correct"], choice["correct"]);
    let o = dynid(&["eval", "recognition", "--db", d, "--queries", m, "--eps", "auto,0.05"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("tuned choice alone"));
    let o = dynid(&["recognize", "--db", d, "--query", q.to_str().unwrap(), "--eps", "auto", "--series", "taisou9"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("series taisou9 was not tuned"));
    let o = dynid(&["recognize", "--db", d, "--query", q.to_str().unwrap(), "--eps", "often"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("a number > 0 or `auto`"));
}

/// `db build --recut none` stores the choice in the database's preprocessing, queries follow it (kept whole),
/// and a bad value is refused by name.
#[test]
fn a_database_built_without_the_recut_keeps_recordings_whole() {
    let lab = &labs().0;
    let db = lab.join("whole.db");
    let m = lab.join("manifest.csv");
    let o =
        dynid(&["db", "build", "--manifest", m.to_str().unwrap(), "--out", db.to_str().unwrap(), "--recut", "none"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = Database::open(&db).unwrap();
    assert_eq!(d.preprocessing()["recut"], "none");
    for m in d.motions() {
        assert!(m.repetitions.iter().all(|r| r.recut.is_some_and(|c| c.lag == 0 && c.start == 0)));
    }
    let q = lab.join("S1/warmup/rep02/M4");
    let o = dynid(&["recognize", "--db", db.to_str().unwrap(), "--query", q.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["recognised"]["motion"], "M4");
    let w = r["ranking"][0]["query_window_s"].as_array().unwrap();
    assert_eq!(w[0].as_f64().unwrap(), 0.0, "a query is not cut: {w:?}");
    let o = dynid(&["db", "build", "--manifest", m.to_str().unwrap(), "--out", db.to_str().unwrap(), "--recut", "dtw"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--recut dtw"));
}

/// `db tune --recut-grid xcorr,none` tries both re-cuts: each one's best pooled point is recorded, the file
/// holds the winner's tensors (a rebuild when it is not the database's own, the same bytes as `db build --recut`
/// with it) and tuning, and the winner's count is what `eval recognition --leave-one-out` measures on the result.
/// An unknown re-cut is refused by name and leaves the file as it was.
#[test]
fn the_tuning_chooses_the_recut_too() {
    let lab = &labs().0;
    let dir = lab.join("tune_recut");
    std::fs::create_dir_all(&dir).unwrap();
    let m = lab.join("manifest.csv");
    let m = m.to_str().unwrap();
    // Whichever re-cut wins, one of the two databases is rebuilt.
    let mut switched = false;
    for own in ["none", "xcorr"] {
        let db = dir.join(format!("{own}.db"));
        let d = db.to_str().unwrap();
        let o = dynid(&["db", "build", "--manifest", m, "--out", d, "--recut", own]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let before = std::fs::read(&db).unwrap();
        let o = dynid(&["db", "tune", d, "--manifest", m, "--recut-grid", "xcorr,sometimes"]);
        assert!(String::from_utf8_lossy(&o.stderr).contains("`sometimes`: expected xcorr or none"));
        assert_eq!(std::fs::read(&db).unwrap(), before);
        let grid = ["--eps-grid", "0.02,0.2", "--elastic-grid", "0,0.05", "--recut-grid", "xcorr,none"];
        let o = dynid(&[&["db", "tune", d, "--manifest", m, "--json"][..], &grid[..]].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let t: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let trials = t["recut_trials"].as_array().unwrap();
        assert_eq!(trials.len(), 2, "{t}");
        assert_eq!(trials[0]["recut"], own, "the database's own re-cut is tried first");
        let count = |v: &serde_json::Value| v["pooled"]["correct"].as_u64().unwrap();
        let chosen = t["recut"].as_str().unwrap();
        switched |= chosen != own;
        let winner = trials.iter().find(|x| x["recut"] == chosen).unwrap();
        assert!(trials.iter().all(|x| count(x) <= count(winner)), "{t}");
        if chosen != own {
            assert!(count(winner) > count(&trials[0]), "ties keep the database's own: {t}");
        }
        assert_eq!(t["pooled"], winner["pooled"]);
        let tuned = Database::open(&db).unwrap();
        assert_eq!(tuned.preprocessing()["recut"], chosen);
        // The tensors are a build with the chosen re-cut, byte for byte.
        let reference = dir.join(format!("{own}_as_{chosen}.db"));
        let o = dynid(&["db", "build", "--manifest", m, "--out", reference.to_str().unwrap(), "--recut", chosen]);
        assert!(o.status.success());
        let header = |b: &[u8]| u64::from_le_bytes(b[..8].try_into().unwrap()) as usize + 8;
        let r = std::fs::read(&reference).unwrap();
        assert_eq!(tuned.file_bytes()[header(tuned.file_bytes())..], r[header(&r)..]);
        // The independent count at the chosen point.
        let point = &t["pooled"];
        let out = dir.join(format!("eval_{own}"));
        let mut args = vec![
            "eval".to_string(),
            "recognition".into(),
            "--db".into(),
            d.into(),
            "--queries".into(),
            m.into(),
            "--leave-one-out".into(),
            "--eps".into(),
            point["eps"].as_f64().unwrap().to_string(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ];
        let band = point["band_fraction"].as_f64().unwrap();
        if band > 0.0 {
            args.extend(["--elastic".to_string(), band.to_string()]);
        }
        let o = Command::new(env!("CARGO_BIN_EXE_dynid")).args(&args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let table = std::fs::read_to_string(out.join("accuracy.csv")).unwrap();
        let label = point["matching"].as_str().unwrap();
        let measured: u64 = table
            .lines()
            .skip(1)
            .filter(|l| l.split(',').nth(1) == Some(label))
            .map(|l| l.split(',').nth(3).unwrap().parse::<u64>().unwrap())
            .sum();
        assert_eq!(measured, count(winner), "{table}");
        assert!(!dir.read_dir().unwrap().any(|e| e.unwrap().file_name().to_string_lossy().ends_with(".tmp")));
    }
    assert!(switched);
}
