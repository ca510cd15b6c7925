//! `dynid c3d info` and `dynid c3d plates` on a shared sample file, and a bad file.

use std::path::PathBuf;
use std::process::Command;

fn sample(name: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/c3d").join(name);
    if p.exists() {
        return Some(p);
    }
    assert_ne!(std::env::var("DYNID_REQUIRE_DATA").as_deref(), Ok("1"), "{} is missing", p.display());
    println!("SKIP: {} does not exist", p.display());
    None
}

fn dynid(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dynid")).args(args).output().unwrap()
}

#[test]
fn info_and_plates_of_a_type4_file() {
    let Some(file) = sample("sample10_TYPE-4.C3D") else { return };
    let o = dynid(&["c3d", "info", file.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(info["plates"][0]["type"], 4);
    assert_eq!(info["analog"]["rate_hz"], 1200.0);
    let o = dynid(&["c3d", "info", file.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("plate 1: type 4"));

    let out = std::env::temp_dir().join(format!("dynid-c3d-cli-{}.csv", std::process::id()));
    let o = dynid(&["c3d", "plates", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time,plate1_fx,plate1_fy,plate1_fz,plate1_mx,plate1_my,plate1_mz,plate1_copx,plate1_copy,plate1_copz"
    );
    assert_eq!(lines.count(), 3980);
    // The peak |Fz| the plate measured: 390.5 N for this TYPE-4 description, as ezc3d reads it.
    let peak =
        text.lines().skip(1).map(|l| l.split(',').nth(3).unwrap().parse::<f64>().unwrap().abs()).fold(0.0, f64::max);
    assert!((peak - 390.48).abs() < 0.1, "peak |Fz| {peak}");
    let _ = std::fs::remove_file(&out);
}

#[test]
fn a_file_that_is_not_c3d_is_an_error_naming_it() {
    let bad = std::env::temp_dir().join(format!("dynid-not-c3d-{}.c3d", std::process::id()));
    std::fs::write(&bad, b"this is not a c3d file at all, just text").unwrap();
    let o = dynid(&["c3d", "info", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains(bad.file_name().unwrap().to_str().unwrap()), "{e}");
    let _ = std::fs::remove_file(&bad);
}
