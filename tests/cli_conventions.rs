//! The command line's conventions, across every subcommand (found by walking `--help`, so a new subcommand is
//! checked without editing this file): `--help` with examples, exit codes (0 ok, 1 failure, 2 usage), `--json`
//! that parses, `-q` that leaves only results on stdout and nothing on stderr, `-v` that shows the library's log
//! records, and errors that name the file — never a panic on bad input.

use std::path::{Path, PathBuf};
use std::process::Output;
use std::sync::OnceLock;

fn dynid(args: &[&str]) -> Output {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_dynid"));
    // Mesa's Vulkan loader prints "XDG_RUNTIME_DIR is invalid or not set" on stderr when probing adapters in an
    // environment without it (a bare container): the driver's line, not dynid's, which would fail the checks
    // below that stderr holds only what dynid writes. Give the children one, as a desktop session would.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join(format!("dynid-cli-xdg-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        c.env("XDG_RUNTIME_DIR", dir);
    }
    c.args(args).output().expect("run dynid")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn ok(args: &[&str]) -> Output {
    let o = dynid(args);
    assert!(
        o.status.success(),
        "dynid {args:?}: exit {:?}\nstdout: {}\nstderr: {}",
        o.status.code(),
        text(&o.stdout),
        text(&o.stderr)
    );
    o
}

/// The subcommand names listed under "Commands:" in a help text (clap's layout), without `help`.
fn commands_in(help: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut inside = false;
    for line in help.lines() {
        if line.trim_end() == "Commands:" {
            inside = true;
            continue;
        }
        if inside {
            if !line.starts_with("  ") {
                break;
            }
            let name = line.split_whitespace().next().unwrap_or("").to_string();
            if !name.is_empty() && name != "help" {
                out.push(name);
            }
        }
    }
    out
}

/// Every subcommand path (groups and leaves), depth first, with its `--help` text.
fn all_subcommands() -> &'static Vec<(Vec<String>, String, bool)> {
    static ALL: OnceLock<Vec<(Vec<String>, String, bool)>> = OnceLock::new();
    ALL.get_or_init(|| {
        let mut out = Vec::new();
        let mut stack: Vec<Vec<String>> =
            commands_in(&text(&ok(&["--help"]).stdout)).into_iter().map(|c| vec![c]).collect();
        while let Some(path) = stack.pop() {
            let mut args: Vec<&str> = path.iter().map(String::as_str).collect();
            args.push("--help");
            let help = text(&ok(&args).stdout);
            let children = commands_in(&help);
            let leaf = children.is_empty();
            for c in children {
                let mut p = path.clone();
                p.push(c);
                stack.push(p);
            }
            out.push((path, help, leaf));
        }
        assert!(out.len() > 20, "found only {} subcommands", out.len());
        out
    })
}

/// Subcommands without `--json` (none): any subcommand without it fails this test.
const WITHOUT_JSON: [&str; 0] = [];

#[test]
fn every_subcommand_has_help_with_examples() {
    let top = text(&ok(&["--help"]).stdout);
    assert!(top.contains("Examples:"), "{top}");
    let mut missing = Vec::new();
    for (path, help, _) in all_subcommands() {
        if !help.contains("Example") {
            missing.push(path.join(" "));
        }
        // Each example is a dynid command line.
        if let Some(i) = help.find("Example") {
            assert!(help[i..].contains("dynid "), "{}: examples without a dynid command", path.join(" "));
        }
    }
    assert!(missing.is_empty(), "no examples in --help of: {missing:?}");
}

#[test]
fn every_leaf_subcommand_that_prints_results_has_json() {
    let mut missing = Vec::new();
    for (path, help, leaf) in all_subcommands() {
        let name = path.join(" ");
        if *leaf && !help.contains("--json") && !WITHOUT_JSON.contains(&name.as_str()) {
            missing.push(name);
        }
    }
    assert!(missing.is_empty(), "no --json: {missing:?}");
}

#[test]
fn usage_errors_exit_2_and_help_and_version_exit_0() {
    for args in [
        &[][..],
        &["no-such-command"],
        &["model", "info"],
        &["model", "info", "builtin:arm3", "--no-such-flag"],
        &["db", "build", "--manifest"],
        &["recognize", "--db", "x.db", "--query", "q.csv", "--eps", "not-a-number"],
        &["batch", "--db", "x"],
        &["c3d"],
        &["-q", "-v", "backend"],
    ] {
        let o = dynid(args);
        assert_eq!(o.status.code(), Some(2), "dynid {args:?}: {}", text(&o.stderr));
        assert!(o.stdout.is_empty(), "dynid {args:?} printed on stdout: {}", text(&o.stdout));
        assert!(!o.stderr.is_empty());
    }
    for (path, _, _) in all_subcommands() {
        let mut args: Vec<&str> = path.iter().map(String::as_str).collect();
        args.push("-h");
        assert_eq!(dynid(&args).status.code(), Some(0), "{args:?}");
    }
    assert_eq!(dynid(&["--version"]).status.code(), Some(0));
}

/// A small synthetic lab (S3, warmup, one repetition, plates also as C3D), its database and model, shared by the
/// tests below.
struct Lab {
    dir: PathBuf,
    db: PathBuf,
    model: PathBuf,
    motion: PathBuf,
}

fn lab() -> &'static Lab {
    static LAB: OnceLock<Lab> = OnceLock::new();
    LAB.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("dynid-cli-conventions-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let lab = dir.join("lab");
        let s = lab.to_str().unwrap();
        let args = ["sim", "lab", "--series", "warmup", "--subject", "S3", "--repetitions", "1", "--no-imu"];
        ok(&[&args[..], &["--c3d", "--seed", "5", "--out", s, "-q"]].concat());
        let db = dir.join("s3.db");
        let model = lab.join("S3.urdf");
        let manifest = lab.join("manifest.csv");
        ok(&[
            "db",
            "build",
            "--manifest",
            manifest.to_str().unwrap(),
            "--model",
            model.to_str().unwrap(),
            "--out",
            db.to_str().unwrap(),
            "-q",
        ]);
        Lab { motion: lab.join("S3/warmup/rep01/M2"), dir, db, model }
    })
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Commands that print results, each with `--json` (and the same without for the -q check).
fn json_commands(l: &Lab) -> Vec<Vec<String>> {
    let d = |name: &str| l.dir.join(name).display().to_string();
    let own = |x: &str| x.to_string();
    let c3d = l.motion.join("plates.c3d").display().to_string();
    let wrench = l.motion.join("wrench.csv").display().to_string();
    let truth = l.motion.join("truth.csv").display().to_string();
    let manifest = l.dir.join("lab/manifest.csv").display().to_string();
    let (db, model) = (p(&l.db).to_string(), p(&l.model).to_string());
    let subjects = d("subjects.csv");
    std::fs::write(&subjects, format!("subject,path,series\nP1,{},warmup\n", l.motion.display())).unwrap();
    let v = |xs: &[&str]| xs.iter().map(|x| own(x)).collect::<Vec<String>>();
    vec![
        v(&["model", "info", "builtin:arm3"]),
        v(&["model", "export", "builtin:arm3", "--out", &d("arm3.urdf")]),
        v(&["backend"]),
        v(&["c3d", "info", &c3d]),
        v(&["c3d", "plates", &c3d, "--out", &d("plates.csv")]),
        v(&["db", "info", &db]),
        v(&[
            "db",
            "build",
            "--manifest",
            &manifest,
            "--lab-file",
            "plates.c3d",
            "--rate",
            "200",
            "--out",
            &d("c3d.db"),
        ]),
        v(&["recognize", "--db", &db, "--query", &c3d]),
        v(&["recognize", "--db", &db, "--queries", &manifest]),
        v(&["eval", "recognition", "--db", &db, "--queries", &manifest, "--eps", "0.05"]),
        v(&[
            "identify",
            "--model",
            &model,
            "--floating-base",
            "--trajectory",
            &truth,
            "--wrench",
            &wrench,
            "--out",
            &d("id.json"),
        ]),
        v(&["batch", "--db", &db, "--model", &model, "--manifest", &subjects, "--out", &d("batch"), "--no-report"]),
        v(&[
            "sim",
            "lab",
            "--series",
            "warmup",
            "--subject",
            "S3",
            "--repetitions",
            "1",
            "--no-imu",
            "--out",
            &d("lab2"),
        ]),
    ]
}

#[test]
fn json_output_parses_for_every_command_and_quiet_leaves_only_results() {
    let l = lab();
    // Identification needs --floating-base only for a URDF whose root is not already free: sim lab's is.
    let floating = {
        let o = dynid(&["model", "info", p(&l.model), "--json"]);
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["q_names"].as_array().unwrap().iter().any(|q| q == "base_qw")
    };
    for mut args in json_commands(l) {
        if floating {
            args.retain(|a| a != "--floating-base");
        }
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = ok(&[&a[..], &["--json"]].concat());
        let v: Result<serde_json::Value, _> = serde_json::from_slice(&o.stdout);
        assert!(v.is_ok(), "dynid {a:?} --json: not JSON: {}", text(&o.stdout));
        // stderr is a pipe here: progress bars and spinners draw nothing (no carriage returns, no escapes).
        let err = text(&o.stderr);
        assert!(!err.contains('\r') && !err.contains('\u{1b}'), "dynid {a:?}: progress on a pipe: {err:?}");
        // -q: nothing on stderr (no progress, no status); stdout holds results only — nothing at all for the
        // commands whose result is a file.
        let o = ok(&[&a[..], &["-q"]].concat());
        assert!(o.stderr.is_empty(), "dynid {a:?} -q wrote on stderr: {}", text(&o.stderr));
        let writes_files = a.contains(&"--out") && !a.contains(&"eval");
        if writes_files {
            assert!(o.stdout.is_empty(), "dynid {a:?} -q printed: {}", text(&o.stdout));
        } else {
            assert!(!o.stdout.is_empty(), "dynid {a:?} -q printed no result");
        }
    }
}

#[test]
fn verbose_shows_log_records_on_stderr() {
    // Backend::auto logs its choice at info level: hidden by default, shown with -v.
    let quiet = ok(&["backend"]);
    let verbose = ok(&["-v", "backend"]);
    assert!(!text(&quiet.stderr).contains("info:"), "{}", text(&quiet.stderr));
    assert!(text(&verbose.stderr).contains("info:"), "{}", text(&verbose.stderr));
    assert_eq!(quiet.stdout, verbose.stdout);
}

#[test]
fn failures_exit_1_and_name_the_file() {
    let l = lab();
    let dir = l.dir.join("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("missing.csv");
    let garbage = dir.join("garbage.c3d");
    std::fs::write(&garbage, [0x01u8, 0x50, 0xff, 0xff].repeat(200)).unwrap();
    let bad_csv = dir.join("bad.csv");
    std::fs::write(&bad_csv, "time,fx,fy,fz,mx,my,mz\n0,1,2,3,4,5,6\n0.005,1,2,x,4,5,6\n").unwrap();
    let header_only = dir.join("header_only.csv");
    std::fs::write(&header_only, "time,fx,fy,fz,mx,my,mz\n").unwrap();
    let bad_manifest = dir.join("manifest.csv");
    std::fs::write(&bad_manifest, "path,series\nx.csv,s\n").unwrap();
    let empty_db = dir.join("empty.db");
    std::fs::write(&empty_db, b"").unwrap();
    let (db, model) = (p(&l.db), p(&l.model));
    let cases: Vec<(Vec<&str>, &Path)> = vec![
        (vec!["model", "info", p(&missing)], &missing),
        (vec!["c3d", "info", p(&missing)], &missing),
        (vec!["c3d", "info", p(&garbage)], &garbage),
        (vec!["c3d", "plates", p(&garbage), "--out", "/dev/null"], &garbage),
        (vec!["db", "info", p(&empty_db)], &empty_db),
        (vec!["db", "build", "--manifest", p(&bad_manifest), "--out", "/tmp/never.db"], &bad_manifest),
        (vec!["recognize", "--db", db, "--query", p(&bad_csv)], &bad_csv),
        (vec!["recognize", "--db", db, "--query", p(&header_only)], &header_only),
        (vec!["recognize", "--db", db, "--query", p(&garbage)], &garbage),
        (vec!["recognize", "--db", p(&missing), "--query", p(&bad_csv)], &missing),
        (
            vec![
                "identify",
                "--model",
                "builtin:human",
                "--trajectory",
                p(&missing),
                "--wrench",
                p(&bad_csv),
                "--out",
                "x",
            ],
            &missing,
        ),
        (vec!["batch", "--db", db, "--model", model, "--manifest", p(&missing), "--out", p(&dir)], &missing),
        (vec!["eval", "recognition", "--db", db, "--queries", p(&bad_manifest)], &bad_manifest),
        (vec!["pipeline", "--db", db, "--model", model, "--plates", p(&garbage), "--out", p(&dir)], &garbage),
    ];
    for (args, file) in cases {
        let o = dynid(&args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "dynid {args:?}: {err}");
        assert!(err.starts_with("error: "), "dynid {args:?}: {err}");
        assert!(err.contains(p(file)), "dynid {args:?}: the error does not name {}: {err}", file.display());
        assert!(!err.contains("internal error") && !err.contains("panicked"), "dynid {args:?}: {err}");
    }
}

#[test]
fn odd_values_are_errors_not_panics() {
    let l = lab();
    let (db, model) = (p(&l.db), p(&l.model));
    let c3d = l.motion.join("plates.c3d");
    let out = l.dir.join("odd");
    let o = p(&out);
    for args in [
        vec!["recognize", "--db", db, "--query", p(&c3d), "--eps=-1"],
        vec!["recognize", "--db", db, "--query", p(&c3d), "--eps", "NaN"],
        vec!["recognize", "--db", db, "--query", p(&c3d), "--top", "0"],
        vec!["recognize", "--db", db, "--query", p(&c3d), "--weights", "1,2"],
        vec!["recognize", "--db", db, "--query", p(&c3d), "--weights", "0,0,0,0,0,0"],
        vec!["recognize", "--db", db, "--query", p(&c3d), "--weights=-1,1,1,1,1,1"],
        vec!["recognize", "--db", db, "--query", p(&c3d), "--elastic", "2"],
        vec!["recognize", "--db", db, "--query", p(&c3d), "--series", "no-such-series"],
        vec!["eval", "recognition", "--db", db, "--queries", p(&l.dir.join("lab/manifest.csv")), "--eps=-1"],
        vec!["sim", "lab", "--series", "no-such-series", "--out", o],
        vec!["sim", "lab", "--series", "warmup", "--repetitions", "0", "--no-imu", "--out", o],
        vec![
            "sim",
            "lab",
            "--subject",
            "custom",
            "--mass",
            "-5",
            "--series",
            "warmup",
            "--repetitions",
            "1",
            "--no-imu",
            "--out",
            o,
        ],
        vec!["model", "info", "builtin:human:mass=-1"],
        vec!["model", "info", "builtin:nosuch"],
        vec!["db", "build", "--manifest", p(&l.dir.join("lab/manifest.csv")), "--rate", "0", "--out", o],
        vec!["db", "build", "--manifest", p(&l.dir.join("lab/manifest.csv")), "--recut-channel", "q", "--out", o],
        vec![
            "batch",
            "--db",
            db,
            "--model",
            model,
            "--manifest",
            p(&l.dir.join("subjects.csv")),
            "--out",
            o,
            "--shard",
            "0/0",
        ],
        vec![
            "identify",
            "--model",
            "builtin:arm3",
            "--trajectory",
            "a",
            "--wrench",
            "b",
            "--out",
            o,
            "--gravity",
            "1,2",
        ],
        vec!["demo", "--repetitions", "0", "--out", o],
    ] {
        let r = dynid(&args);
        let err = text(&r.stderr);
        assert!(matches!(r.status.code(), Some(0..=2)), "dynid {args:?}: exit {:?}: {err}", r.status.code());
        assert!(!err.contains("internal error") && !err.contains("panicked"), "dynid {args:?}: {err}");
    }
}

#[test]
fn batch_writes_each_rows_report_and_recovers_from_a_killed_run() {
    let l = lab();
    let dir = l.dir.join("batch_report");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let manifest = dir.join("subjects.csv");
    let c3d = l.motion.join("plates.c3d");
    // A C3D row (its own plates give the wrench) and a lab-directory row.
    std::fs::write(
        &manifest,
        format!("subject,path,series\nP1,{},warmup\nP2,{},warmup\n", c3d.display(), l.motion.display()),
    )
    .unwrap();
    let out = dir.join("out");
    // What a run killed mid-way leaves: a staging directory, and a report whose JSON never came.
    std::fs::create_dir_all(out.join(".staging-000000/report")).unwrap();
    std::fs::write(out.join(".staging-000000/report/index.html"), "partial").unwrap();
    std::fs::create_dir_all(out.join("P2/000001")).unwrap();
    std::fs::write(out.join("P2/000001/stale.txt"), "stale").unwrap();
    let run = || {
        let o = ok(&[
            "batch",
            "--db",
            p(&l.db),
            "--model",
            p(&l.model),
            "--manifest",
            p(&manifest),
            "--out",
            p(&out),
            "--json",
        ]);
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let v = run();
    assert_eq!(v["ran"], 2, "{v}");
    assert_eq!(v["finished"].as_array().unwrap().len(), 2, "{v}");
    for (subject, row) in [("P1", "000000"), ("P2", "000001")] {
        let result: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(subject).join(format!("{row}.json"))).unwrap())
                .unwrap();
        assert_eq!(result["recognised"]["series"], "warmup");
        let report = out.join(subject).join(row);
        for f in ["index.html", "results.json", "criteria.svg", "closest.png", "parameters.svg", "wrench.png"] {
            assert!(report.join(f).exists(), "{}", report.join(f).display());
        }
        assert!(!report.join("stale.txt").exists(), "the stale report was not replaced");
    }
    let left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".staging"))
        .collect();
    assert!(left.is_empty(), "staging left behind: {left:?}");
    // Both rows recognise the same motion from the same plates (C3D at 1 kHz, wrench.csv at 200 Hz).
    let motions: Vec<&serde_json::Value> =
        v["finished"].as_array().unwrap().iter().map(|r| &r["recognised"]["motion"]).collect();
    assert_eq!(motions[0], motions[1]);
    // A rerun runs nothing.
    assert_eq!(run()["ran"], 0);
    // A failing row: exit 1, the row and file named, nothing of it left behind, the other rows kept.
    let missing = dir.join("missing.csv");
    std::fs::write(
        &manifest,
        format!("subject,path,series\nP1,{},warmup\nP3,{},warmup\n", c3d.display(), missing.display()),
    )
    .unwrap();
    let o = dynid(&["batch", "--db", p(&l.db), "--model", p(&l.model), "--manifest", p(&manifest), "--out", p(&out)]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(err.contains("subjects.csv:3") && err.contains(p(&missing)), "{err}");
    assert!(!out.join(".staging-000001").exists() && !out.join("P3").exists());
    assert!(out.join("P1/000000.json").exists());
}
