//! The C3D reader against two independent readers (ezc3d, the pure-Python `c3d` package) on the sample files of
//! `../shared/data/c3d/`, the writer round trip (Intel, DEC, MIPS; read back here and by both Python readers), and
//! robustness: absurd headers, corrupt and truncated files give `Err` — never a panic or a huge allocation.
//!
//! The reference numbers come from `tests/golden/gen_c3d.py` (`tests/golden/c3d_reference.json`).

use dynid::Error;
use dynid::io::c3d::{C3d, C3dWrite, Encoding, EventSource, Processor, WrenchOptions, WritePlate, to_c3d_bytes};
use nalgebra::{Matrix3, Vector3};
use serde_json::Value;
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::PathBuf;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Tracks the largest single allocation request made by the test binary, to prove that absurd sizes read from
/// a file never reach the allocator.
struct Tracking;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        LARGEST.fetch_max(l.size(), Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        LARGEST.fetch_max(n, Ordering::Relaxed);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Tracking = Tracking;

/// No test here needs more than this in one allocation (the largest sample file is 1.4 MB).
const ALLOCATION_CAP: usize = 64 << 20;

const FILES: [&str; 9] = [
    "Eb015pi.c3d",
    "Eb015pr.c3d",
    "PiG_Motion-FlatFoot-Full.c3d",
    "others_Gait.c3d",
    "sample02_pc_real.c3d",
    "sample10_TYPE-2.C3D",
    "sample10_TYPE-4.C3D",
    "sample15_FP1.C3D",
    "sample28_type1.C3D",
];

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/c3d")
}

/// Whether the shared C3D samples are present. Without them a test prints `SKIP` and passes, unless
/// `DYNID_REQUIRE_DATA=1` (CI sets it whenever `../shared/data` exists), which makes their absence a failure.
fn have_data(test: &str) -> bool {
    if data_dir().is_dir() {
        return true;
    }
    if std::env::var("DYNID_REQUIRE_DATA").as_deref() == Ok("1") {
        panic!("{test}: DYNID_REQUIRE_DATA=1 but {} does not exist", data_dir().display());
    }
    println!("SKIP {test}: {} does not exist", data_dir().display());
    false
}

fn reference() -> &'static Value {
    static REF: OnceLock<Value> = OnceLock::new();
    REF.get_or_init(|| {
        let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden/c3d_reference.json");
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    })
}

fn read(name: &str) -> C3d {
    C3d::read(data_dir().join(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn fs(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(f).collect()
}

/// `|a − b| <= abs + rel·|b|`, NaN equal to NaN (the reference stores NaN as null).
#[track_caller]
fn close(what: &str, a: f64, b: f64, abs: f64, rel: f64) {
    if a.is_nan() && b.is_nan() {
        return;
    }
    assert!((a - b).abs() <= abs + rel * b.abs(), "{what}: dynid {a} vs reference {b} (tol {abs} + {rel}·|ref|)");
}

// ---------------------------------------------------------------------------------------------------------------
// Points, analog channels, events against ezc3d and `c3d`.

#[test]
fn points_match_ezc3d() {
    if !have_data("points_match_ezc3d") {
        return;
    }
    for name in FILES {
        let c = read(name);
        // ezc3d reads sample28's frames 472 bytes apart as 448 (it drops the analog values): from frame 2 on its
        // points are misaligned, so sample28's points are checked against the `c3d` package.
        let src = if name.starts_with("sample28") { "c3d" } else { "ezc3d" };
        let e = &reference()["files"][name][src];
        let u = c.length_unit().metres;
        let p = c.points();
        assert_eq!(p.frames() as u64, e["frames"].as_u64().unwrap(), "{name} frames");
        assert_eq!(p.count() as u64, e["points"].as_u64().unwrap(), "{name} points");
        close(&format!("{name} point rate"), p.rate_hz, f(&e["point_rate"]), 1e-9, 1e-7);
        let e = &reference()["files"][name]["ezc3d"];
        assert_eq!(c.first_frame(), e["first_frame"].as_u64().unwrap(), "{name} first frame");
        let e = &reference()["files"][name][src];
        let labels: Vec<String> = reference()["files"][name]["ezc3d"]["point_labels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().into())
            .collect();
        assert_eq!(&p.labels[..labels.len().min(p.count())], &labels[..labels.len().min(p.count())], "{name} labels");
        for i in 0..p.count() {
            let valid = (0..p.frames()).filter(|&fr| p.get(fr, i)[0].is_finite()).count();
            assert_eq!(valid as u64, e["point_valid"][i].as_u64().unwrap(), "{name} point {i} valid frames");
            for a in 0..3 {
                let sum: f64 = (0..p.frames()).map(|fr| p.get(fr, i)[a]).filter(|x| x.is_finite()).sum::<f64>() / u;
                close(&format!("{name} point {i} axis {a} sum"), sum, f(&e["point_sum"][i][a]), 1e-5, 1e-7);
            }
            // Residual (low byte of word 4) and camera mask (high byte) as the specification and the `c3d`
            // package have them.
            let py = &reference()["files"][name]["c3d"];
            if py["error"].is_null() {
                let rsum: f64 = (0..p.frames()).map(|fr| p.get(fr, i)[3]).filter(|x| *x >= 0.0).sum::<f64>() / u;
                close(&format!("{name} point {i} residual sum"), rsum, f(&py["residual_sum"][i]), 1e-4, 1e-6);
                let csum: u64 =
                    (0..p.frames()).filter(|&fr| p.get(fr, i)[3] >= 0.0).map(|fr| p.cameras(fr, i) as u64).sum();
                assert_eq!(csum, py["camera_sum"][i].as_u64().unwrap(), "{name} point {i} camera masks");
            }
        }
        let scale = c.parameters().real("POINT:SCALE").unwrap().abs();
        for (k, fr) in e["point_frames"].as_array().unwrap().iter().enumerate() {
            let fr = fr.as_u64().unwrap() as usize;
            for i in 0..p.count() {
                let got = p.get(fr, i);
                let want = fs(&e["point_samples"][k][i]);
                for a in 0..3 {
                    close(&format!("{name} frame {fr} point {i} axis {a}"), got[a] / u, want[a], 1e-6, 1e-7);
                }
                // ezc3d 1.7.2 swaps the bytes: its "residual" is the camera byte × |POINT:SCALE|.
                let r = if got[3] < 0.0 {
                    -1.0
                } else if src == "c3d" {
                    got[3] / u
                } else {
                    p.cameras(fr, i) as f64 * scale
                };
                close(&format!("{name} frame {fr} point {i} ezc3d residual"), r, want[3], 1e-6, 1e-6);
            }
        }
    }
}

#[test]
fn analog_channels_match_ezc3d_and_c3d() {
    if !have_data("analog_channels_match_ezc3d_and_c3d") {
        return;
    }
    for name in FILES {
        let c = read(name);
        let a = c.analog();
        let e = &reference()["files"][name]["ezc3d"];
        let py = &reference()["files"][name]["c3d"];
        // Both Python readers on the frame count; the `c3d` package on the channels (ezc3d drops sample28's).
        if name.starts_with("sample15") {
            // The parameter header declares 3 blocks but the records run on into block 5 (ANALOG:USED, RATE,
            // FORCE_PLATFORM): the `c3d` package stops at the declared blocks, takes header word 3 (120 values)
            // for the channel count and fails; ezc3d and dynid follow the record chain (and dynid says so).
            assert!(py["error"].as_str().unwrap().contains("(12,) into shape (120,)"));
            assert!(c.warnings().iter().any(|w| w.contains("3 blocks")), "{:?}", c.warnings());
        } else {
            assert_eq!(c.points().frames() as u64, py["frames"].as_u64().unwrap(), "{name} frames (c3d)");
        }
        if py["error"].is_null() {
            assert_eq!(a.channels.len() as u64, py["channels"].as_u64().unwrap(), "{name} channels (c3d)");
            close(&format!("{name} analog rate (c3d)"), a.rate_hz, f(&py["analog_rate"]), 1e-9, 1e-7);
            for (ch, s) in py["analog_sum"].as_array().unwrap().iter().enumerate() {
                let sum: f64 = a.channel(ch).iter().sum();
                close(&format!("{name} channel {ch} sum (c3d)"), sum, f(s), 1e-3, 1e-6);
            }
        }
        if name.starts_with("sample28") {
            assert_eq!(e["channels"].as_u64(), Some(0), "ezc3d 1.7.2 reads no analog channel in sample28");
            for (k, i) in reference()["files"][name]["c3d_analog_indices"].as_array().unwrap().iter().enumerate() {
                let want = fs(&reference()["files"][name]["c3d_analog_samples"][k]);
                let got = a.sample(i.as_u64().unwrap() as usize);
                for ch in 0..want.len() {
                    close(&format!("{name} sample {i} channel {ch}"), got[ch], want[ch], 1e-6, 1e-7);
                }
            }
            continue;
        }
        assert_eq!(a.channels.len() as u64, e["channels"].as_u64().unwrap(), "{name} channels");
        close(&format!("{name} analog rate"), a.rate_hz, f(&e["analog_rate"]), 1e-9, 1e-7);
        for ch in 0..a.channels.len() {
            let v = a.channel(ch);
            let sum: f64 = v.iter().sum();
            let min = v.iter().copied().fold(f64::INFINITY, f64::min);
            let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            close(&format!("{name} channel {ch} sum"), sum, f(&e["analog_sum"][ch]), 1e-4, 1e-7);
            close(&format!("{name} channel {ch} min"), min, f(&e["analog_min"][ch]), 1e-6, 1e-7);
            close(&format!("{name} channel {ch} max"), max, f(&e["analog_max"][ch]), 1e-6, 1e-7);
            assert_eq!(a.channels[ch].label, e["analog_labels"][ch].as_str().unwrap(), "{name} channel {ch} label");
        }
        for (k, i) in e["analog_indices"].as_array().unwrap().iter().enumerate() {
            let got = a.sample(i.as_u64().unwrap() as usize);
            let want = fs(&e["analog_samples"][k]);
            for ch in 0..want.len() {
                close(&format!("{name} sample {i} channel {ch}"), got[ch], want[ch], 1e-6, 1e-7);
            }
        }
    }
}

#[test]
fn integer_and_float_files_hold_the_same_data() {
    if !have_data("integer_and_float_files_hold_the_same_data") {
        return;
    }
    let (i, r) = (read("Eb015pi.c3d"), read("Eb015pr.c3d"));
    assert_eq!((i.encoding(), r.encoding()), (Encoding::Integer, Encoding::Float));
    let scale = i.parameters().real("POINT:SCALE").unwrap() * i.length_unit().metres;
    for (a, b) in i.points().as_slice().iter().zip(r.points().as_slice()) {
        for k in 0..3 {
            close("Eb015 point", a[k], b[k], scale, 0.0);
        }
    }
    for (a, b) in i.analog().as_slice().iter().zip(r.analog().as_slice()) {
        close("Eb015 analog", *a, *b, 1e-3, 1e-5);
    }
}

#[test]
fn events_match_ezc3d() {
    if !have_data("events_match_ezc3d") {
        return;
    }
    for name in FILES {
        let c = read(name);
        let e = &reference()["files"][name]["ezc3d"];
        let header: Vec<_> =
            c.events().iter().filter(|e| e.source == EventSource::Header && !e.label.is_empty()).collect();
        let want = e["header_events"].as_array().unwrap();
        assert_eq!(header.len(), want.len(), "{name} header events");
        for (g, w) in header.iter().zip(want) {
            assert_eq!(g.label, w[0].as_str().unwrap().trim());
            close(&format!("{name} event {}", g.label), g.time_s, f(&w[1]), 1e-6, 0.0);
        }
        let params: Vec<_> = c.events().iter().filter(|e| e.source == EventSource::Parameter).collect();
        let want = e["param_events"].as_array().unwrap();
        assert_eq!(params.len(), want.len(), "{name} EVENT group events");
        for (g, w) in params.iter().zip(want) {
            assert_eq!((g.context.as_str(), g.label.as_str()), (w[0].as_str().unwrap(), w[1].as_str().unwrap()));
            close(&format!("{name} event {}", g.label), g.time_s, f(&w[2]), 1e-6, 0.0);
        }
    }
    // Plug-in-Gait: 12 gait events; the first is a left foot strike at 3.05 s.
    let pig = read("PiG_Motion-FlatFoot-Full.c3d");
    let ev: Vec<_> = pig.events().iter().filter(|e| e.source == EventSource::Parameter).collect();
    assert_eq!(ev.len(), 12);
    assert_eq!((ev[0].context.as_str(), ev[0].label.as_str()), ("Left", "Foot Strike"));
}

// ---------------------------------------------------------------------------------------------------------------
// Force plates.

fn check_plate(name: &str, c: &C3d, k: usize, want: &Value) {
    let w = &c.plate_wrenches().unwrap()[k];
    let u = c.length_unit().metres;
    let plates = c.force_plates().unwrap();
    let fp = &plates[k];
    assert_eq!(fp.plate_type, want["type"].as_i64().unwrap(), "{name} plate {k} type");
    for (i, corner) in want["corners"].as_array().unwrap().iter().enumerate() {
        for a in 0..3 {
            close(&format!("{name} plate {k} corner {i}"), fp.corners[i][a] / u, f(&corner[a]), 1e-4, 1e-7);
        }
    }
    if want["type"] != 1 {
        for a in 0..3 {
            close(&format!("{name} plate {k} origin"), fp.origin[a] / u, f(&want["origin"][a]), 1e-5, 1e-7);
        }
    }
    // Moments: ezc3d's are N·(length unit); dynid's N·m.
    let n = w.force.len();
    for a in 0..3 {
        let fsum: f64 = w.force.iter().map(|x| x[a]).sum();
        let msum: f64 = w.moment.iter().map(|x| x[a]).sum::<f64>() / u;
        close(&format!("{name} plate {k} force sum {a}"), fsum, f(&want["force_sum"][a]), 1e-3, 1e-7);
        close(&format!("{name} plate {k} moment sum {a}"), msum, f(&want["moment_sum"][a]), 1e-1, 1e-7);
    }
    let peak = w.force.iter().map(|x| x[2].abs()).fold(0.0, f64::max);
    close(&format!("{name} plate {k} peak |Fz|"), peak, f(&want["peak_abs_fz"]), 1e-6, 1e-8);
    let loaded: Vec<usize> = (0..n).filter(|&i| w.cop[i][0].is_finite()).collect();
    assert_eq!(loaded.len() as u64, want["loaded"].as_u64().unwrap(), "{name} plate {k} loaded samples");
    for a in 0..3 {
        let s: f64 = loaded.iter().map(|&i| w.cop[i][a]).sum::<f64>() / u;
        close(&format!("{name} plate {k} COP sum {a}"), s, f(&want["cop_sum_loaded"][a]), 1e-2, 1e-7);
    }
    for (j, i) in want["indices"].as_array().unwrap().iter().enumerate() {
        let i = i.as_u64().unwrap() as usize;
        for a in 0..3 {
            let what = format!("{name} plate {k} sample {i} axis {a}");
            close(&format!("{what} force"), w.force[i][a], f(&want["force"][j][a]), 1e-6, 1e-7);
            close(&format!("{what} moment"), w.moment[i][a] / u, f(&want["moment"][j][a]), 1e-4, 1e-7);
            if want["cop"][j].is_null() {
                assert!(w.cop[i][a].is_nan(), "{what}: COP below 10 N must be NaN");
            } else {
                close(&format!("{what} COP"), w.cop[i][a] / u, f(&want["cop"][j][a]), 1e-5, 1e-7);
            }
        }
    }
}

#[test]
fn plate_wrenches_match_ezc3d() {
    if !have_data("plate_wrenches_match_ezc3d") {
        return;
    }
    for name in FILES {
        if name.starts_with("sample28") {
            continue;
        }
        let c = read(name);
        let want = reference()["files"][name]["ezc3d"]["plates"].as_array().unwrap();
        assert_eq!(c.force_plates().unwrap().len(), want.len(), "{name} plates");
        for (k, p) in want.iter().enumerate() {
            check_plate(name, &c, k, p);
        }
    }
}

/// sample28 is the TYPE-1 file ezc3d reads without analog data: its reference is the numpy TYPE-1 computation
/// on the `c3d` package's channels.
#[test]
fn type1_plate_matches_numpy_on_c3d_channels() {
    if !have_data("type1_plate_matches_numpy_on_c3d_channels") {
        return;
    }
    let name = "sample28_type1.C3D";
    let c = read(name);
    check_plate(name, &c, 0, &reference()["files"][name]["type1_plate"]);
    // The lab is y-up here (the plate lies in the x–z plane): the vertical force is lab y.
    let w = &c.plate_wrenches().unwrap()[0];
    let fy = w.force.iter().map(|x| x[1].abs()).fold(0.0, f64::max);
    assert!(fy > 700.0, "peak vertical force {fy}");
}

#[test]
fn sample10_type2_and_type4_differ_by_the_cross_talk() {
    if !have_data("sample10_type2_and_type4_differ_by_the_cross_talk") {
        return;
    }
    let peak = |name: &str| {
        let w = read(name).plate_wrenches().unwrap().remove(0);
        w.force.iter().map(|x| x[2].abs()).fold(0.0, f64::max)
    };
    close("TYPE-2 peak Fz", peak("sample10_TYPE-2.C3D"), 397.851, 1e-3, 0.0);
    close("TYPE-4 peak Fz", peak("sample10_TYPE-4.C3D"), 390.484, 1e-3, 0.0);
    let t4 = read("sample10_TYPE-4.C3D").force_plates().unwrap().remove(0);
    let cal = t4.cal_matrix.unwrap();
    close("CAL_MATRIX[0][0]", cal[0][0], 1.527, 1e-6, 1e-6);
    // Stored column-major: the second stored value is row 2, column 1 (ezc3d and BTK read it so).
    close("CAL_MATRIX[1][0]", cal[1][0], 0.014, 1e-6, 1e-6);
    close("CAL_MATRIX[0][1]", cal[0][1], -0.005, 1e-6, 1e-6);
}

#[test]
fn origin_sign_is_corrected_like_ezc3d() {
    if !have_data("origin_sign_is_corrected_like_ezc3d") {
        return;
    }
    let s02 = read("sample02_pc_real.c3d").force_plates().unwrap();
    assert!(s02.iter().all(|p| p.origin_sign_corrected && p.origin[2] < 0.0));
    let eb = read("Eb015pi.c3d").force_plates().unwrap();
    assert!(eb.iter().all(|p| !p.origin_sign_corrected));
    // Same lab, same plates: sample02's corrected origin is sample01's.
    for a in 0..3 {
        close("sample02 vs sample01 origin", s02[0].origin[a], eb[0].origin[a], 1e-6, 0.0);
    }
}

#[test]
fn zero_baseline_is_opt_in() {
    if !have_data("zero_baseline_is_opt_in") {
        return;
    }
    let c = read("Eb015pi.c3d");
    let on = WrenchOptions { zero_baseline: true, ..WrenchOptions::default() };
    let (w0, w1) = (c.plate_wrenches().unwrap(), c.plate_wrenches_with(&on).unwrap());
    let spf = c.analog().samples_per_frame;
    let n = c.analog().samples();
    let mean = |w: &dynid::io::c3d::PlateWrench, r: std::ops::Range<usize>| {
        let k = r.len() as f64;
        r.map(|i| w.force[i][2]).sum::<f64>() / k
    };
    for ((a, b), offset) in w0.iter().zip(&w1).zip([21.204, 30.562]) {
        // This file's unloaded plates read 21 N and 31 N (as ezc3d reports them: it does not apply ZERO) …
        close("recorded baseline", mean(a, 0..10 * spf), offset, 1e-3, 0.0);
        // … over the ZERO range (frames 1..=10) the baseline-subtracted force averages to zero, and the plate,
        // unloaded again in the last 10 frames, reads about 1 N there instead of 22–32 N.
        close("zeroed mean Fz", mean(b, 0..10 * spf), 0.0, 1e-9, 0.0);
        assert!(mean(b, n - 10 * spf..n).abs() < 1.5, "{}", mean(b, n - 10 * spf..n));
    }
}

#[test]
fn plate_channel_errors_name_the_plate() {
    if !have_data("plate_channel_errors_name_the_plate") {
        return;
    }
    let bytes = std::fs::read(data_dir().join("Eb015pi.c3d")).unwrap();
    // CHANNEL of plate 2, first entry, set to 99 (the file has 16 channels).
    let mut bad = bytes.clone();
    let at = param_data(&bad, "CHANNEL") + 2 * 6;
    bad[at..at + 2].copy_from_slice(&99i16.to_le_bytes());
    let e = C3d::parse(&bad, "bad.c3d").unwrap().plate_wrenches().unwrap_err().to_string();
    assert!(e.contains("bad.c3d") && e.contains("FORCE_PLATFORM:CHANNEL") && e.contains("plate 2"), "{e}");
    // CHANNEL renamed away.
    let mut bad = bytes.clone();
    let at = find_param(&bad, "CHANNEL");
    bad[at + 2 + 6] = b'X';
    let c = C3d::parse(&bad, "bad.c3d").unwrap();
    let e = c.force_plates().unwrap_err().to_string();
    assert!(e.contains("FORCE_PLATFORM:CHANNEL") && e.contains("plate 1") && e.contains("missing"), "{e}");
    assert!(c.info_json()["plates_error"].as_str().unwrap().contains("CHANNEL"));
}

// ---------------------------------------------------------------------------------------------------------------
// info JSON and plates CSV.

#[test]
fn info_json_describes_the_file() {
    if !have_data("info_json_describes_the_file") {
        return;
    }
    let c = read("Eb015pi.c3d");
    let j = c.info_json();
    assert_eq!(j["point"]["frames"], 450);
    assert_eq!(j["point"]["rate_hz"], 50.0);
    assert_eq!(j["analog"]["rate_hz"], 200.0);
    assert_eq!(j["analog"]["channels"].as_array().unwrap().len(), 16);
    assert_eq!(j["processor"], "intel");
    assert_eq!(j["plates"][1]["type"], 2);
    assert_eq!(j["plates"][0]["channels"], serde_json::json!([1, 2, 3, 4, 5, 6]));
    close("corner", f(&j["plates"][0]["corners_m"][0][0]), 0.52004510498, 1e-7, 0.0);
    close("origin z", f(&j["plates"][0]["origin_m"][2]), -0.0216, 1e-7, 0.0);
    assert_eq!(j["events"].as_array().unwrap().len(), 3);
    let s28 = read("sample28_type1.C3D").info_json();
    assert_eq!(s28["analog"]["channels"].as_array().unwrap().len(), 6);
    assert!(s28["warnings"][0].as_str().unwrap().contains("ANALOG:RATE"));
}

#[test]
fn plates_csv_has_one_row_per_analog_sample() {
    if !have_data("plates_csv_has_one_row_per_analog_sample") {
        return;
    }
    let c = read("PiG_Motion-FlatFoot-Full.c3d");
    let csv = c.plates_csv().unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(head.len(), 1 + 2 * 9);
    assert_eq!(&head[..4], &["time", "plate1_fx", "plate1_fy", "plate1_fz"]);
    assert_eq!(&head[16..], &["plate2_copx", "plate2_copy", "plate2_copz"]);
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), c.analog().samples());
    // Frame 148 of a 100 Hz capture starts at 1.47 s; 1000 Hz analog.
    close("first time", rows[0][0], 1.47, 1e-12, 0.0);
    close("second time", rows[1][0], 1.471, 1e-12, 0.0);
    let w = c.plate_wrenches().unwrap();
    close("fz", rows[1000][3], w[0].force[1000][2], 1e-9, 1e-12);
}

// ---------------------------------------------------------------------------------------------------------------
// Writer.

/// Lab force, lab moment about the surface centre, lab COP (NaN when unloaded) at one sample.
type Sample = ([f64; 3], [f64; 3], [f64; 3]);

struct Expected {
    /// Per plate, per sample.
    plates: Vec<Vec<Sample>>,
}

fn plate_axes(corners: &[[f64; 3]; 4]) -> Matrix3<f64> {
    let c = |i: usize| Vector3::from(corners[i]);
    let x = (c(0) - c(1)).normalize();
    let z = x.cross(&(c(0) - c(3))).normalize();
    Matrix3::from_columns(&[x, z.cross(&x), z])
}

/// A deterministic recording: 3 markers (one with a gap), 2 extra analog channels, 2 TYPE-2 plates (the second
/// turned 90° and unloaded for the first fifth of the trial), built from chosen centres of pressure and free
/// moments so that the expected wrench does not depend on the reader's formulas.
fn synthetic(processor: Processor) -> (C3dWrite, Expected) {
    let (frames, spf, rate) = (60usize, 5u16, 100.0);
    let n = frames * spf as usize;
    let mut spec = C3dWrite { point_rate_hz: rate, analog_samples_per_frame: spf, processor, ..C3dWrite::new(frames) };
    spec.point_labels = vec!["LASI".into(), "RASI".into(), "LHEE".into()];
    for fr in 0..frames {
        let t = fr as f64 / rate;
        for k in 0..3 {
            let gap = k == 1 && (10..14).contains(&fr);
            let p = [0.5 + 0.1 * (t + k as f64).sin(), 0.3 + 0.2 * k as f64, 1.0 + 0.05 * (2.0 * t).cos()];
            spec.points.push(if gap { [f64::NAN; 3] } else { p });
        }
    }
    spec.analog_labels = vec!["EMG1".into(), "Trigger".into()];
    spec.analog_units = vec!["V".into(), "V".into()];
    for s in 0..n {
        let t = s as f64 / (rate * spf as f64);
        spec.analog.extend([0.01 * (40.0 * t).sin(), if s > n / 2 { 5.0 } else { 0.0 }]);
    }
    let (a, b) = (0.25, 0.2);
    let z_down =
        |cx: f64, cy: f64| [[cx + a, cy - b, 0.0], [cx - a, cy - b, 0.0], [cx - a, cy + b, 0.0], [cx + a, cy + b, 0.0]];
    let turned =
        |cx: f64, cy: f64| [[cx + b, cy + a, 0.0], [cx + b, cy - a, 0.0], [cx - b, cy - a, 0.0], [cx - b, cy + a, 0.0]];
    let plates = [(z_down(0.3, 0.25), [0.001, -0.002, -0.04]), (turned(0.9, 0.3), [0.0, 0.0, -0.035])];
    let mut expected = Expected { plates: Vec::new() };
    for (k, (corners, origin)) in plates.into_iter().enumerate() {
        let r = plate_axes(&corners);
        let centre = corners.iter().fold(Vector3::zeros(), |s, c| s + Vector3::from(*c)) / 4.0;
        let o = Vector3::from(origin);
        let mut wrench = Vec::with_capacity(n);
        let mut exp = Vec::with_capacity(n);
        for s in 0..n {
            let t = s as f64 / (rate * spf as f64);
            let load = if k == 1 && s < n / 5 { 0.0 } else { 1.0 };
            // Plate axes (z down): a standing person reads a negative Fz, as AMTI plates report it.
            let f = load * Vector3::new(20.0 * t.sin(), -15.0 * t.cos(), -(700.0 + 150.0 * (8.0 * t).sin()));
            let cop = Vector3::new(0.1 * (3.0 * t).sin(), -0.05 * (2.0 * t).cos(), 0.0);
            let mc = cop.cross(&f) + Vector3::new(0.0, 0.0, load * 2.0 * t.sin());
            let mo = mc - f.cross(&o);
            wrench.push([f.x, f.y, f.z, mo.x, mo.y, mo.z]);
            let (fl, ml) = (r * f, r * mc);
            let pl = if load > 0.0 { centre + r * cop } else { Vector3::repeat(f64::NAN) };
            exp.push(([fl.x, fl.y, fl.z], [ml.x, ml.y, ml.z], [pl.x, pl.y, pl.z]));
        }
        spec.plates.push(WritePlate { corners, origin, wrench });
        expected.plates.push(exp);
    }
    (spec, expected)
}

fn check_synthetic(c: &C3d, spec: &C3dWrite, exp: &Expected) {
    assert_eq!(c.points().frames(), spec.frames);
    assert_eq!(c.points().labels, spec.point_labels);
    assert_eq!(c.analog().rate_hz, 500.0);
    for (got, want) in c.points().as_slice().iter().zip(&spec.points) {
        for a in 0..3 {
            close("synthetic point", got[a], want[a], 1e-6, 0.0);
        }
    }
    for s in 0..c.analog().samples() {
        for ch in 0..2 {
            close("synthetic analog", c.analog().sample(s)[ch], spec.analog[2 * s + ch], 1e-6, 1e-6);
        }
    }
    let w = c.plate_wrenches().unwrap();
    assert_eq!(w.len(), 2);
    for (k, (pw, e)) in w.iter().zip(&exp.plates).enumerate() {
        for (i, (fe, me, pe)) in e.iter().enumerate() {
            for a in 0..3 {
                close(&format!("plate {k} sample {i} force"), pw.force[i][a], fe[a], 1e-3, 0.0);
                close(&format!("plate {k} sample {i} moment"), pw.moment[i][a], me[a], 1e-3, 0.0);
                close(&format!("plate {k} sample {i} COP"), pw.cop[i][a], pe[a], 1e-5, 0.0);
            }
        }
    }
}

#[test]
fn writer_round_trip_on_every_processor() {
    for pr in [Processor::Intel, Processor::Dec, Processor::Mips] {
        let (spec, exp) = synthetic(pr);
        let c = C3d::parse(&to_c3d_bytes(&spec).unwrap(), "synthetic").unwrap();
        assert_eq!(c.processor(), pr);
        assert!(c.warnings().is_empty(), "{:?}", c.warnings());
        check_synthetic(&c, &spec, &exp);
    }
}

/// What ezc3d and the `c3d` package read in dynid's files (recorded by gen_c3d.py) is what dynid wrote.
#[test]
fn other_readers_read_what_the_writer_writes() {
    if !have_data("other_readers_read_what_the_writer_writes") {
        return;
    }
    let syn = &reference()["synthetic"];
    for (file, pr) in [
        ("synthetic_intel.c3d", Processor::Intel),
        ("synthetic_dec.c3d", Processor::Dec),
        ("synthetic_mips.c3d", Processor::Mips),
    ] {
        let (spec, exp) = synthetic(pr);
        let r = &syn[file];
        assert!(r["c3d_error"].is_null(), "{file}: {r}");
        assert_eq!(r["c3d"]["channels"], 14);
        assert_eq!(r["c3d"]["frames"], spec.frames);
        let c = C3d::parse(&to_c3d_bytes(&spec).unwrap(), file).unwrap();
        for (ch, s) in r["c3d"]["analog_sum"].as_array().unwrap().iter().enumerate() {
            close(&format!("{file} channel {ch} sum (c3d)"), c.analog().channel(ch).iter().sum(), f(s), 1e-3, 1e-6);
        }
        if pr == Processor::Mips {
            // ezc3d 1.7.2 reads no big-endian file.
            assert!(r["ezc3d_error"].as_str().unwrap().contains("MIPS"), "{r}");
            continue;
        }
        let e = &r["ezc3d"];
        assert_eq!(e["frames"], spec.frames);
        assert_eq!(e["channels"], 14);
        close("ezc3d analog rate", f(&e["analog_rate"]), 500.0, 0.0, 0.0);
        let valid: Vec<u64> = e["point_valid"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        assert_eq!(valid, vec![60, 56, 60]);
        for (k, p) in e["plates"].as_array().unwrap().iter().enumerate() {
            for (j, i) in p["indices"].as_array().unwrap().iter().enumerate() {
                let (fe, me, pe) = exp.plates[k][i.as_u64().unwrap() as usize];
                for a in 0..3 {
                    close("ezc3d force", f(&p["force"][j][a]), fe[a], 1e-3, 0.0);
                    close("ezc3d moment (N·mm)", f(&p["moment"][j][a]) / 1e3, me[a], 1e-3, 0.0);
                    if !p["cop"][j].is_null() {
                        close("ezc3d COP (mm)", f(&p["cop"][j][a]) / 1e3, pe[a], 1e-5, 0.0);
                    }
                }
            }
        }
    }
    // More than 65535 frames: the TRIAL fields carry the count.
    // ezc3d 1.7.2 ignores them and reads frames up to the end of the file, 16 frames of block padding included.
    let long = &syn["synthetic_long_intel.c3d"];
    assert_eq!(long["c3d"]["frames"], 70_000, "{long}");
    assert_eq!(long["ezc3d"]["frames"], 70_016, "{long}");
}

#[test]
fn more_than_65535_frames_use_the_trial_fields() {
    let spec = long_capture();
    let bytes = to_c3d_bytes(&spec).unwrap();
    let c = C3d::parse(&bytes, "long").unwrap();
    assert_eq!(c.header().last_frame, 65535);
    assert_eq!(c.points().frames(), 70_000);
    close("last frame x", c.points().get(69_999, 0)[0], 69_999.0 * 1e-5, 1e-6, 0.0);
}

fn long_capture() -> C3dWrite {
    let frames = 70_000;
    let mut spec = C3dWrite { point_rate_hz: 1000.0, ..C3dWrite::new(frames) };
    spec.point_labels = vec!["M".into()];
    spec.points = (0..frames).map(|i| [i as f64 * 1e-5, 0.0, 0.0]).collect();
    spec
}

/// Writes dynid's synthetic files for gen_c3d.py (run with `--ignored` and `DYNID_C3D_EXPORT_DIR`).
#[test]
#[ignore = "run by tests/golden/gen_c3d.py"]
fn export_synthetic() {
    let dir = PathBuf::from(std::env::var("DYNID_C3D_EXPORT_DIR").expect("DYNID_C3D_EXPORT_DIR"));
    for (name, pr) in [("intel", Processor::Intel), ("dec", Processor::Dec), ("mips", Processor::Mips)] {
        dynid::io::c3d::write_c3d(dir.join(format!("synthetic_{name}.c3d")), &synthetic(pr).0).unwrap();
    }
    dynid::io::c3d::write_c3d(dir.join("synthetic_long_intel.c3d"), &long_capture()).unwrap();
}

#[test]
fn writer_checks_sizes() {
    let (mut spec, _) = synthetic(Processor::Intel);
    spec.points.pop();
    let e = to_c3d_bytes(&spec).unwrap_err().to_string();
    assert!(e.contains("points") && e.contains("expected 180"), "{e}");
}

// ---------------------------------------------------------------------------------------------------------------
// Robustness.

/// The byte offset of a parameter record named `name` (its name-length byte).
fn find_param(bytes: &[u8], name: &str) -> usize {
    let n = name.as_bytes();
    (2..bytes.len() - n.len())
        .find(|&i| {
            &bytes[i..i + n.len()] == n
                && (bytes[i - 2] as i8).unsigned_abs() as usize == n.len()
                && (bytes[i - 1] as i8) > 0
        })
        .map(|i| i - 2)
        .unwrap_or_else(|| panic!("no parameter {name}"))
}

/// The byte offset of the data of parameter `name`.
fn param_data(bytes: &[u8], name: &str) -> usize {
    let at = find_param(bytes, name);
    let nd = bytes[at + 2 + name.len() + 3] as usize;
    at + 2 + name.len() + 4 + nd
}

#[track_caller]
fn c3d_err(bytes: &[u8], section: &str) -> String {
    match C3d::parse(bytes, "x.c3d") {
        Err(e @ Error::C3d { .. }) => {
            let Error::C3d { ref file, section: ref s, .. } = e else { unreachable!() };
            assert_eq!((file.as_str(), s.as_str()), ("x.c3d", section), "{e}");
            e.to_string()
        }
        Err(e) => panic!("not a C3D error: {e}"),
        Ok(_) => panic!("parsed"),
    }
}

#[test]
fn absurd_headers_and_truncations_are_errors() {
    if !have_data("absurd_headers_and_truncations_are_errors") {
        return;
    }
    LARGEST.store(0, Ordering::Relaxed);
    let good = std::fs::read(data_dir().join("Eb015pi.c3d")).unwrap();
    // 65535 frames in the header: the data section would need 65535 × 336 bytes.
    let mut b = good.clone();
    b[8..10].copy_from_slice(&u16::MAX.to_le_bytes());
    let e = c3d_err(&b, "data");
    assert!(e.contains("65535 frames") && e.contains("byte 5120"), "{e}");
    // Truncated in the data, in the parameters, in the header.
    assert!(c3d_err(&good[..good.len() - 1000], "data").contains("need"));
    c3d_err(&good[..600], "parameter");
    assert!(c3d_err(&good[..100], "header").contains("512-byte"));
    // A parameter with 7 dimensions of 255 (2.6e16 bytes).
    let mut b = good.clone();
    let at = find_param(&b, "LABELS");
    let nd = at + 2 + 6 + 3;
    b[nd] = 7;
    for k in 1..=7 {
        b[nd + k] = 255;
    }
    assert!(c3d_err(&b, "parameter").contains("LABELS"));
    // Not a C3D file; unknown processor.
    c3d_err(&[0u8; 1024], "header");
    let mut b = good.clone();
    b[512 + 3] = 99;
    assert!(c3d_err(&b, "parameter").contains("processor type 99"));
    // Billions of frames of nothing: zero bytes per frame is legal and allocates nothing.
    let mut spec = C3dWrite::new(70_000);
    spec.point_rate_hz = 100.0;
    let mut b = to_c3d_bytes(&spec).unwrap();
    let at = param_data(&b, "ACTUAL_END_FIELD");
    b[at + 2..at + 4].copy_from_slice(&[0xff, 0xff]);
    let c = C3d::parse(&b, "empty").unwrap();
    assert!(c.points().frames() > 4_000_000_000);
    // … even when the data section would start past the end of the file (found by cargo-fuzz).
    let mut far = b.clone();
    far[16..18].copy_from_slice(&1000u16.to_le_bytes());
    assert!(C3d::parse(&far, "far").unwrap().points().frames() > 4_000_000_000);
    assert!(c.plates_csv().unwrap().lines().count() == 1);
    assert!(LARGEST.load(Ordering::Relaxed) < ALLOCATION_CAP);
}

struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// Flips, overwrites and truncates bytes of every sample file (most mutations in the header and parameter
/// section, where sizes live): each result parses to `Ok` or `Err`, never panics, and never asks the allocator
/// for more than `ALLOCATION_CAP` at once.
#[test]
fn mutated_files_never_panic_or_allocate_hugely() {
    if !have_data("mutated_files_never_panic_or_allocate_hugely") {
        return;
    }
    let mut rng = SplitMix(0xC3D);
    let mut outcomes = [0usize; 2];
    for name in FILES {
        let good = std::fs::read(data_dir().join(name)).unwrap();
        let data_start = (u16::from_le_bytes([good[16], good[17]]) as usize - 1) * 512;
        let mut cases: Vec<Vec<u8>> = Vec::new();
        for cut in [0, 1, 2, 511, 512, 513, 515, 516, 600, data_start - 1, data_start, data_start + 7, good.len() - 1] {
            cases.push(good[..cut.min(good.len())].to_vec());
        }
        for _ in 0..10 {
            cases.push(good[..rng.below(good.len())].to_vec());
        }
        for k in 0..160 {
            let mut b = good.clone();
            let hits = 1 + rng.below(4);
            for _ in 0..hits {
                let at = if k % 8 == 7 { rng.below(b.len()) } else { rng.below(data_start.min(b.len())) };
                b[at] = match rng.below(4) {
                    0 => b[at] ^ (1 << rng.below(8)),
                    1 => 0xff,
                    2 => 0x7f,
                    _ => rng.next() as u8,
                };
            }
            cases.push(b);
        }
        for b in cases {
            match C3d::parse(&b, name) {
                Ok(c) => {
                    outcomes[0] += 1;
                    let _ = c.plate_wrenches();
                    let _ = c.info_json();
                }
                Err(e) => {
                    outcomes[1] += 1;
                    assert!(e.to_string().contains(name), "{e}");
                }
            }
        }
    }
    assert!(LARGEST.load(Ordering::Relaxed) < ALLOCATION_CAP, "largest allocation {}", LARGEST.load(Ordering::Relaxed));
    assert!(outcomes[0] > 100 && outcomes[1] > 100, "ok/err {outcomes:?}");
}

/// Writes the small seed files of `fuzz/corpus/c3d_parse/` (run with `--ignored` and `DYNID_C3D_SEED_DIR`).
#[test]
#[ignore = "regenerates the fuzz corpus seeds"]
fn export_fuzz_seeds() {
    let dir = PathBuf::from(std::env::var("DYNID_C3D_SEED_DIR").expect("DYNID_C3D_SEED_DIR"));
    for (name, pr) in [("intel", Processor::Intel), ("dec", Processor::Dec), ("mips", Processor::Mips)] {
        let (mut spec, _) = synthetic(pr);
        spec.frames = 2;
        spec.points.truncate(2 * 3);
        spec.analog.truncate(2 * 5 * 2);
        for p in &mut spec.plates {
            p.wrench.truncate(2 * 5);
        }
        dynid::io::c3d::write_c3d(dir.join(format!("writer_{name}.c3d")), &spec).unwrap();
    }
    dynid::io::c3d::write_c3d(dir.join("writer_70000_empty_frames.c3d"), &C3dWrite::new(70_000)).unwrap();
}

/// A libFuzzer timeout (fuzz/corpus/c3d_parse/regression_zero_byte_frames_timeout.c3d): no points, no analog
/// channels, and `TRIAL:ACTUAL_END_FIELD` claiming 4,294,967,152 frames. Frames of zero bytes are not decoded one
/// by one any more (4 s per parse before): the file reads as what it is, empty.
#[test]
fn a_file_of_billions_of_empty_frames_reads_as_empty() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/fuzz/corpus/c3d_parse/regression_zero_byte_frames_timeout.c3d");
    let c = C3d::parse(&std::fs::read(path).unwrap(), "regression.c3d").unwrap();
    assert_eq!(c.points().frames(), 4_294_967_152);
    assert_eq!(c.points().count(), 0);
    assert_eq!(c.analog().samples(), 0);
    assert!(c.force_plates().unwrap().is_empty());
}

/// Analog channel counts and rates that do not fit together: header word 3 (analog values per frame) that is no
/// whole number of channels at word 10's samples per frame, and no samples per frame at all, are errors naming
/// the header words; an `ANALOG:RATE` that disagrees with point rate × samples per frame is a warning (the header
/// wins, as the module docs say), and the samples are timed by the header.
#[test]
fn analog_channel_counts_and_rates_that_disagree() {
    let mut spec = C3dWrite::new(50);
    spec.point_rate_hz = 100.0;
    spec.analog_samples_per_frame = 10;
    spec.analog_labels = vec!["EMG1".into(), "EMG2".into()];
    spec.analog_units = vec!["V".into(), "V".into()];
    spec.analog = (0..50 * 10 * 2).map(|i| i as f64 * 1e-3).collect();
    let good = to_c3d_bytes(&spec).unwrap();
    let c = C3d::parse(&good, "x.c3d").unwrap();
    assert!(c.warnings().is_empty(), "{:?}", c.warnings());
    // Word 3: 21 values per frame at 10 samples per frame is 2.1 channels.
    assert_eq!(u16::from_le_bytes([good[4], good[5]]), 20);
    let mut b = good.clone();
    b[4..6].copy_from_slice(&21u16.to_le_bytes());
    let e = c3d_err(&b, "header");
    assert!(e.contains("words 3 and 10") && e.contains("21 analog values per frame is not a multiple of 10"), "{e}");
    // Word 10 = 0 and no ANALOG:RATE to derive it from.
    let mut b = good.clone();
    b[18..20].copy_from_slice(&0u16.to_le_bytes());
    let mut no_rate = b.clone();
    // Both POINT:RATE and ANALOG:RATE are named RATE: zero every float 1000.0 (the analog one).
    let thousand = 1000f32.to_le_bytes();
    let spots: Vec<usize> = (0..no_rate.len() - 4).filter(|&i| no_rate[i..i + 4] == thousand).collect();
    assert!(!spots.is_empty());
    for i in spots {
        no_rate[i..i + 4].copy_from_slice(&0f32.to_le_bytes());
    }
    let e = c3d_err(&no_rate, "header");
    assert!(e.contains("word 10") && e.contains("0 analog samples per frame"), "{e}");
    // Word 10 = 0 with ANALOG:RATE present: derived from the rate, the same reading.
    let derived = C3d::parse(&b, "x.c3d").unwrap();
    assert_eq!(derived.analog().samples(), c.analog().samples());
    // ANALOG:RATE 1200 Hz against 100 Hz × 10: a warning, and the header's 1000 Hz times the samples.
    let mut b = good.clone();
    let spots: Vec<usize> = (0..b.len() - 4).filter(|&i| b[i..i + 4] == thousand).collect();
    for i in spots {
        b[i..i + 4].copy_from_slice(&1200f32.to_le_bytes());
    }
    let w = C3d::parse(&b, "x.c3d").unwrap();
    assert!(
        w.warnings().iter().any(|m| m.contains("ANALOG:RATE is 1200 Hz") && m.contains("1000 Hz")),
        "{:?}",
        w.warnings()
    );
    assert_eq!(w.analog().rate_hz, 1000.0);
}
