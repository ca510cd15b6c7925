//! The library's layers import only downward (DESIGN: "lower layers never import higher ones; no import
//! circles"): every `crate::<module>` path in a module's source (comments and doc comments excepted) names a
//! module of its own layer or below. The order, lowest first:
//!
//! `error`, `fsutil`, `linalg` · `signal` · `model` · `io` · `compute` · `dynamics` · `imu` · `recognition` ·
//! `sim` · `report` · `method` · `fuzzing` (the CLI, `src/cli`, is the binary's and may use everything).

use std::path::Path;

const LAYERS: [&[&str]; 12] = [
    &["error", "fsutil", "linalg"],
    &["signal"],
    &["model"],
    &["io"],
    &["compute"],
    &["dynamics"],
    &["imu"],
    &["recognition"],
    &["sim"],
    &["report"],
    &["method"],
    &["fuzzing"],
];

fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// Every module the code names by `crate::name` or inside `crate::{a::…, b, …}` (a group may span lines), with
/// the line it is on; comments are stripped first.
fn crate_paths(text: &str) -> Vec<(usize, String)> {
    let code: Vec<&str> = text.lines().map(|l| l.split("//").next().unwrap_or("")).collect();
    let code = code.join("\n");
    let line_of = |at: usize| code[..at].matches('\n').count() + 1;
    let ident = |s: &str| -> String { s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect() };
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(found) = code[from..].find("crate::") {
        let at = from + found;
        let rest = &code[at + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                let name = ident(item.trim());
                if !name.is_empty() {
                    out.push((line_of(at), name));
                }
            }
        } else {
            out.push((line_of(at), ident(rest)));
        }
        from = at + "crate::".len();
    }
    out
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn every_module_imports_only_its_layer_or_below() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut violations = Vec::new();
    let mut checked = 0;
    for group in LAYERS {
        for module in group {
            let mut files = Vec::new();
            let dir = src.join(module);
            if dir.is_dir() {
                sources(&dir, &mut files);
            }
            let file = src.join(format!("{module}.rs"));
            if file.is_file() {
                files.push(file);
            }
            assert!(!files.is_empty(), "no source for module {module}");
            let own = layer(module).unwrap();
            for f in files {
                checked += 1;
                let text = std::fs::read_to_string(&f).unwrap();
                for (line, name) in crate_paths(&text) {
                    let at = format!("{}:{line}", f.strip_prefix(&src).unwrap().display());
                    match layer(&name) {
                        Some(l) if l > own => {
                            violations.push(format!("{at}: {module} imports {name} (a higher layer)"))
                        }
                        None if !["Error", "Result"].contains(&name.as_str()) => {
                            violations.push(format!("{at}: crate::{name} is in no layer of this test"))
                        }
                        _ => {}
                    }
                }
            }
        }
    }
    assert!(checked > 50, "only {checked} files checked");
    assert!(violations.is_empty(), "{}", violations.join("\n"));
}

#[test]
fn the_path_scanner_reads_groups_and_skips_comments() {
    let names = |t: &str| crate_paths(t).into_iter().map(|(l, n)| format!("{l}:{n}")).collect::<Vec<_>>();
    assert_eq!(names("use crate::{imu::ik, Error, sim};"), ["1:imu", "1:Error", "1:sim"]);
    assert_eq!(names("let x = crate::model::f(); // crate::method"), ["1:model"]);
    assert!(names("// crate::method").is_empty());
    assert_eq!(names("use crate::{\n    method::x, // crate::report\n    io,\n};"), ["1:method", "1:io"]);
}
