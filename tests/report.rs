//! Report directories (src/report): every file written, PNGs decode at the figure size, SVGs carry their titles
//! and axis labels, index.html links every plot, results.json round-trips, excluded repetitions are skipped,
//! empty inputs are errors. Set `DYNID_KEEP_REPORT=1` to keep the written directories (their paths are printed)
//! and look at the plots.

use dynid::dynamics::identify::{ChannelStats, Class, Identification, Method};
use dynid::io::csv::WrenchSeries;
use dynid::recognition::recognize::{MotionScore, Recognition};
use dynid::report::{
    ClosestRepetition, FIGURE_SIZE, JointAngles, NOT_CONSISTENT, NOT_FINITE, RecognitionReport, SegmentRow,
    SegmentTruth, WrenchComparison, criteria_csv, plot_criteria, plot_joints, plot_segments, write_recognition_report,
    write_recognition_report_with_segments,
};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// A fresh directory under the system temporary directory, removed on drop unless `DYNID_KEEP_REPORT` is set.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("dynid-report-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::env::var_os("DYNID_KEEP_REPORT").is_some() {
            eprintln!("kept {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn score(motion: usize, series: &str, name: &str, per_repetition: Vec<f64>) -> MotionScore {
    let (best_repetition, criterion) = per_repetition
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, c)| !c.is_nan())
        .fold((0, f64::NEG_INFINITY), |b, (r, c)| if c > b.1 { (r, c) } else { b });
    MotionScore {
        motion,
        series: series.into(),
        name: name.into(),
        best_repetition,
        criterion,
        per_repetition,
        query_window_s: (0.25, 2.5),
    }
}

/// Four candidates in two series; motion 1's repetition 2 is excluded (NaN).
fn recognition() -> Recognition {
    let mut ranking = vec![
        score(0, "S1", "squat", vec![61.0, 58.5, 63.2, 60.1, 59.7]),
        score(1, "S1", "lunge", vec![82.4, 79.9, f64::NAN, 85.1, 80.3]),
        score(2, "S2", "jump", vec![40.2, 44.8, 38.0, 42.9]),
        score(3, "S2", "gait", vec![70.3, 71.9, 69.4, 72.2, 68.8, 70.0]),
    ];
    ranking.sort_by(|a, b| b.criterion.total_cmp(&a.criterion));
    Recognition { query: "S2/lunge_rep1.csv".into(), ranking }
}

fn channels() -> Vec<String> {
    ["Fx", "Fy", "Fz", "Mx", "My", "Mz"].map(String::from).to_vec()
}

/// `[channel][sample]` normalised curves, and a slightly shifted copy.
fn closest_data(len: usize) -> (Vec<f32>, Vec<f32>) {
    let curve = |c: usize, s: usize, shift: f32| {
        let t = s as f32 / len as f32;
        ((2.0 * std::f32::consts::PI * (t + shift) * (1.0 + c as f32 * 0.5)).sin() * (0.5 + 0.1 * c as f32))
            .clamp(-1.0, 1.0)
    };
    let q = (0..6).flat_map(|c| (0..len).map(move |s| curve(c, s, 0.0))).collect();
    let r = (0..6).flat_map(|c| (0..len).map(move |s| curve(c, s, 0.02) * 0.95)).collect();
    (q, r)
}

fn identification() -> Identification {
    let names: Vec<String> = ["m", "mSx", "mSy", "mSz", "XXR1", "YYR1", "ZZ1", "XY1", "XZ1", "YZ1", "mSx2R", "ZZ2R"]
        .map(String::from)
        .to_vec();
    let values = vec![72.4, 3.1, -0.42, 61.8, 9.2, 8.7, 0.53, -0.011, 0.004, 0.00005, 1.9, 0.12];
    let rel = vec![0.3, 2.1, 7.5, 0.4, 3.3, 4.1, 8.9, 35.0, 120.0, f64::NAN, 6.0, 15.0];
    let classes = vec![
        Class::Below5,
        Class::Below5,
        Class::From5To10,
        Class::Below5,
        Class::Below5,
        Class::Below5,
        Class::From5To10,
        Class::Above10,
        Class::Above10,
        Class::Negligible,
        Class::From5To10,
        Class::Above10,
    ];
    Identification {
        method: Method::Ols,
        base_columns: names.clone(),
        base_names: names,
        base_values: values,
        relative_std: rel,
        classes,
        identified_percent: 75.0,
        condition_number: 1234.5,
        total_mass: Some(72.4),
        residual: dynid::dynamics::identify::CHANNELS
            .iter()
            .map(|&name| ChannelStats { name, rms: 3.2, normalized_rms: 0.05, measured_std: 64.0 })
            .collect(),
        sigma2: 10.2,
        samples: 600,
        standard: None,
        standard_names: Vec::new(),
        lambda: None,
        unconstrained_base_values: None,
        warnings: Vec::new(),
    }
}

fn wrenches(n: usize) -> (WrenchSeries, WrenchSeries) {
    let time: Vec<f64> = (0..n).map(|i| i as f64 / 100.0).collect();
    let w = |t: f64, k: f64| {
        let s = (2.0 * std::f64::consts::PI * 0.8 * t).sin();
        [20.0 * s + k, -15.0 * s, 710.0 + 250.0 * s + 3.0 * k, 30.0 * s, 45.0 + 12.0 * s * k, 4.0 * s]
    };
    let measured = WrenchSeries { time: time.clone(), values: time.iter().map(|&t| w(t, (7.0 * t).sin())).collect() };
    let reconstructed = WrenchSeries { time: time.clone(), values: time.iter().map(|&t| w(t, 0.0)).collect() };
    (measured, reconstructed)
}

/// Times, joint names, estimated and true angles `[joint][sample]` (rad).
type Joints = (Vec<f64>, Vec<String>, Vec<Vec<f64>>, Vec<Vec<f64>>);

fn joints(n: usize) -> Joints {
    let time: Vec<f64> = (0..n).map(|i| i as f64 / 100.0).collect();
    let names = ["hip flexion", "knee flexion", "ankle flexion", "elbow flexion"].map(String::from).to_vec();
    let truth: Vec<Vec<f64>> =
        (0..4).map(|k| time.iter().map(|t| (0.3 + 0.2 * k as f64) * (2.0 * t + k as f64).sin()).collect()).collect();
    let estimate =
        truth.iter().map(|s| s.iter().enumerate().map(|(i, a)| a + 0.02 * (i as f64 * 0.05).sin()).collect()).collect();
    (time, names, estimate, truth)
}

/// Checks the PNG signature and the IHDR size, then decodes the whole image.
fn check_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert_eq!(&bytes[12..16], b"IHDR", "{}", path.display());
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!((w, h), FIGURE_SIZE, "{}", path.display());
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).unwrap();
    assert_eq!((img.width(), img.height()), FIGURE_SIZE);
    // Not a blank canvas: text and lines leave dark pixels.
    let rgb = img.to_rgb8();
    let dark = rgb.pixels().filter(|p| p.0.iter().all(|&v| v < 100)).count();
    assert!(dark > 500, "{}: only {dark} dark pixels", path.display());
}

fn check_svg(path: &Path, texts: &[&str]) {
    let svg = std::fs::read_to_string(path).unwrap();
    assert!(svg.starts_with("<svg") || svg.contains("<svg"), "{}", path.display());
    for t in texts {
        assert!(svg.contains(t), "{} lacks {t:?}", path.display());
    }
}

#[test]
fn full_report_writes_every_file() {
    let dir = TempDir::new("full");
    let out = dir.0.join("report");
    let rec = recognition();
    let chans = channels();
    let (q, r) = closest_data(240);
    let closest = ClosestRepetition {
        channels: &chans,
        length: 240,
        query: &q,
        repetition: &r,
        label: "S1/lunge, repetition 4 (subject P01)".into(),
        criterion: 85.1,
    };
    let id = identification();
    let (measured, reconstructed) = wrenches(400);
    let (time, names, estimate, truth) = joints(300);
    let input = RecognitionReport {
        recognition: &rec,
        closest: Some(&closest),
        identification: Some(&id),
        wrench: Some(WrenchComparison {
            measured: &measured,
            reconstructed: &reconstructed,
            baseline: Some(&measured),
            caption: Some("seen: test data; no filter"),
        }),
        joints: Some(JointAngles {
            title: "Joint angles from the IMUs (S2/lunge_rep1)",
            time: &time,
            names: &names,
            angles_rad: &estimate,
            estimate_label: "IMU inverse kinematics",
            truth_rad: Some(&truth),
        }),
    };
    let files = write_recognition_report(&out, &input).unwrap();
    assert_eq!(files.plots, ["criteria", "closest", "parameters", "wrench", "joints"]);
    let mut expected: Vec<String> = files.plots.iter().flat_map(|p| [format!("{p}.svg"), format!("{p}.png")]).collect();
    expected.extend(["results.json", "criteria.csv", "parameters.csv", "index.html"].map(String::from));
    let mut listed: Vec<String> = files.files.iter().map(|p| p.file_name().unwrap().to_string_lossy().into()).collect();
    assert_eq!(listed.last().map(String::as_str), Some("index.html"));
    let mut on_disk: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    listed.sort();
    on_disk.sort();
    expected.sort();
    assert_eq!(listed, expected);
    assert_eq!(on_disk, expected, "no staging folder or temporary file is left behind");

    for p in &files.plots {
        check_png(&out.join(format!("{p}.png")));
    }
    // The wrench figure's caption says what the data are and their processing.
    let index = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(index.contains("seen: test data; no filter"), "{index}");
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(results["wrench"]["caption"], "seen: test data; no filter");
    assert!(results["wrench"]["baseline_rms"].as_array().unwrap().iter().all(|x| x.as_f64() == Some(0.0)));
    check_svg(
        &out.join("criteria.svg"),
        &["Criterion of every repetition", "criterion (%)", "candidate motion", "S1/lunge"],
    );
    check_svg(
        &out.join("closest.svg"),
        &["closest repetition", "normalised", "sample", "Fz", "Mz", "query (prepared)"],
    );
    check_svg(&out.join("parameters.svg"), &["Identified base parameters", "relative σ (%)", "kg·m²", "σ &lt; 5 %"]);
    check_svg(
        &out.join("wrench.svg"),
        &["Predicted against measured wrench", "tables", "force (N)", "moment (N·m)", "time (s)"],
    );
    check_svg(&out.join("joints.svg"), &["Joint angles", "angle (deg)", "time (s)", "knee flexion", "truth"]);

    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    for p in &files.plots {
        assert!(html.contains(&format!("src=\"{p}.svg\"")), "index.html does not show {p}.svg");
        assert!(html.contains(&format!("href=\"{p}.png\"")), "index.html does not link {p}.png");
    }
    assert!(html.contains("Recognised motion: <strong>S1/lunge</strong>"));
    assert!(html.contains("<td class=\"l\">mSx2R</td>"));
    assert!(!html.contains("<script"));

    let json: Value = serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(json["format"], "dynid-report");
    assert_eq!(json["query"], rec.query);
    assert_eq!(json["recognised"]["motion"], "lunge");
    let ranking = json["ranking"].as_array().unwrap();
    assert_eq!(ranking.len(), rec.ranking.len());
    for (j, m) in ranking.iter().zip(&rec.ranking) {
        assert_eq!(j["motion_index"], m.motion);
        assert_eq!(j["best_repetition"], m.best_repetition);
        assert_eq!(j["criterion_percent"].as_f64().unwrap(), m.criterion);
        let per: Vec<Option<f64>> = j["per_repetition_percent"].as_array().unwrap().iter().map(Value::as_f64).collect();
        let expected: Vec<Option<f64>> = m.per_repetition.iter().map(|&c| (!c.is_nan()).then_some(c)).collect();
        assert_eq!(per, expected);
    }
    let params = json["identification"]["base_parameters"].as_array().unwrap();
    assert_eq!(params.len(), id.base_values.len());
    for (i, p) in params.iter().enumerate() {
        assert_eq!(p["name"], id.base_names[i]);
        assert_eq!(p["value"].as_f64().unwrap(), id.base_values[i]);
        assert_eq!(p["class"], id.classes[i].label());
    }
    assert!(params[9]["relative_std_percent"].is_null());

    let csv = std::fs::read_to_string(out.join("parameters.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + id.base_values.len());
    assert!(csv.contains("YZ1,YZ1,0.00005,,negligible"));

    // A second report into the same directory replaces the files.
    let files2 = write_recognition_report(&out, &RecognitionReport::new(&rec)).unwrap();
    assert_eq!(files2.plots, ["criteria"]);
}

#[test]
fn excluded_repetitions_are_skipped() {
    let rec = recognition();
    let csv = criteria_csv(&rec);
    let total: usize = rec.ranking.iter().map(|m| m.per_repetition.len()).sum();
    assert_eq!(csv.lines().count(), 1 + total - 1, "one header, every finite criterion, no NaN row");
    assert!(!csv.to_lowercase().contains("nan"));
    assert!(csv.contains("S1,lunge,1,3,85.1,true,true"));
    assert!(!csv.contains("S1,lunge,1,2,"));
    let dir = TempDir::new("nan");
    let [svg, png] = plot_criteria(&rec, &dir.0.join("criteria")).unwrap();
    check_png(&png);
    assert!(!std::fs::read_to_string(svg).unwrap().contains("NaN"));
}

#[test]
fn empty_inputs_are_errors() {
    let dir = TempDir::new("empty");
    let out = dir.0.join("report");
    let empty = Recognition { query: "q.csv".into(), ranking: Vec::new() };
    let e = write_recognition_report(&out, &RecognitionReport::new(&empty)).unwrap_err();
    assert!(matches!(e, dynid::Error::InvalidInput { .. }), "{e}");
    assert!(e.to_string().contains("q.csv"), "{e}");
    assert!(!out.exists(), "nothing is written for an invalid input");

    let all_nan = Recognition { query: "q.csv".into(), ranking: vec![score(0, "S1", "squat", vec![f64::NAN; 3])] };
    assert!(write_recognition_report(&out, &RecognitionReport::new(&all_nan)).is_err());

    let rec = recognition();
    let empty_wrench = WrenchSeries::default();
    let (measured, _) = wrenches(10);
    let input = RecognitionReport {
        wrench: Some(WrenchComparison {
            measured: &measured,
            reconstructed: &empty_wrench,
            baseline: None,
            caption: None,
        }),
        ..RecognitionReport::new(&rec)
    };
    let e = write_recognition_report(&out, &input).unwrap_err();
    assert!(e.to_string().contains("reconstructed wrench"), "{e}");
    assert!(!out.exists());

    let chans = channels();
    let (q, _) = closest_data(50);
    let short = vec![0f32; 10];
    let closest = ClosestRepetition {
        channels: &chans,
        length: 50,
        query: &q,
        repetition: &short,
        label: "x".into(),
        criterion: 1.0,
    };
    let e =
        write_recognition_report(&out, &RecognitionReport { closest: Some(&closest), ..RecognitionReport::new(&rec) })
            .unwrap_err();
    assert!(matches!(e, dynid::Error::Shape { .. }), "{e}");

    let mut id = identification();
    id.classes.pop();
    let e = write_recognition_report(
        &out,
        &RecognitionReport { identification: Some(&id), ..RecognitionReport::new(&rec) },
    )
    .unwrap_err();
    assert!(matches!(e, dynid::Error::Shape { .. }), "{e}");

    let (time, names, estimate, _) = joints(20);
    let e = plot_joints(
        &JointAngles {
            title: "t",
            time: &time[..0],
            names: &names,
            angles_rad: &estimate,
            estimate_label: "e",
            truth_rad: None,
        },
        &dir.0.join("joints"),
    )
    .unwrap_err();
    assert!(e.to_string().contains("nothing to plot"), "{e}");
    assert!(!out.exists());
}

#[test]
fn an_unwritable_directory_is_an_io_error() {
    let dir = TempDir::new("unwritable");
    let file = dir.0.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let rec = recognition();
    let e = write_recognition_report(&file.join("report"), &RecognitionReport::new(&rec)).unwrap_err();
    assert!(matches!(e, dynid::Error::Io { .. }), "{e}");
}

/// Many candidates and long base-parameter names: rotated labels, representative columns on the axis.
#[test]
fn many_candidates_and_long_names_still_plot() {
    let dir = TempDir::new("many");
    let ranking: Vec<MotionScore> = (0..14)
        .map(|k| {
            let per = (0..6).map(|r| 30.0 + ((k * 7 + r * 3) % 40) as f64).collect();
            score(k, if k < 7 { "taisou1" } else { "taisou2" }, &format!("M{}", k % 7 + 1), per)
        })
        .collect();
    let mut ranking = ranking;
    ranking.sort_by(|a, b| b.criterion.total_cmp(&a.criterion));
    let rec = Recognition { query: "S2/taisou1/rep01/M3".into(), ranking };
    let mut id = identification();
    for _ in 0..1 {
        let k = id.base_names.len();
        for i in 0..k {
            let (n, c, v, r, cl) = (
                id.base_names[i].clone(),
                id.base_columns[i].clone(),
                id.base_values[i],
                id.relative_std[i],
                id.classes[i],
            );
            id.base_names.push(format!("{n}_l_forearm + 0.0123 m_l_hand"));
            id.base_columns.push(format!("{c}_l_forearm"));
            id.base_values.push(v * 0.5);
            id.relative_std.push(r * 1.5);
            id.classes.push(cl);
        }
    }
    let out = dir.0.join("report");
    let files = write_recognition_report(
        &out,
        &RecognitionReport { identification: Some(&id), ..RecognitionReport::new(&rec) },
    )
    .unwrap();
    for p in &files.plots {
        check_png(&out.join(format!("{p}.png")));
    }
    check_svg(&out.join("parameters.svg"), &["index, in the order of parameters.csv"]);
    check_svg(&out.join("criteria.svg"), &["series above each group", "taisou2", "M7"]);
}

/// A body's identified row with its tables' values, `k` varying the numbers.
fn segment(body: &str, mass: f64, k: f64, truth: bool) -> SegmentRow {
    let inertia = [0.11 * k, 0.12 * k, 0.03 * k, 0.001 * k, -0.002 * k, 0.0005 * k];
    SegmentRow {
        body: body.into(),
        mass,
        mass_sd: 0.031 * mass,
        com: [0.004 * k, -0.002, -0.18 * k],
        com_sd: [0.0021, 0.0017, 0.0052],
        inertia,
        inertia_sd: inertia.map(|v| 0.1 * v.abs()),
        prior_mass: 1.04 * mass,
        prior_mass_sd: 0.1 * mass,
        prior_com: [0.0, 0.0, -0.19 * k],
        prior_com_sd: [0.003, 0.003, 0.0057],
        prior_inertia: inertia.map(|v| 1.1 * v),
        prior_inertia_sd: inertia.map(|v| 0.15 * v.abs()),
        truth: truth.then(|| SegmentTruth { mass: 0.98 * mass, com: [0.003 * k, 0.0, -0.185 * k], inertia }),
        physically_consistent: true,
    }
}

/// Two consistent segments (with the truth) and one the estimator found inconsistent, whose identified numbers
/// (mass 0.6543 kg, CoM z −987.6 mm) must appear nowhere as a result.
fn segments() -> Vec<SegmentRow> {
    let mut bad = segment("r_hand", 0.6543, 0.2, true);
    bad.com[2] = -0.9876;
    bad.inertia[2] = -0.0042;
    bad.physically_consistent = false;
    vec![segment("l_thigh", 8.25, 1.0, true), segment("torso", 26.5, 2.5, true), bad]
}

/// `segments.csv` as maps from the header's names to the fields, one per row.
fn csv_rows(csv: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut lines = csv.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), header.len(), "{l}");
            header.iter().cloned().zip(f.into_iter().map(String::from)).collect()
        })
        .collect()
}

#[test]
fn segments_come_first_and_inconsistent_ones_are_not_results() {
    let dir = TempDir::new("segments");
    let out = dir.0.join("report");
    let rec = recognition();
    let id = identification();
    let rows = segments();
    assert!(rows[0].is_result() && rows[1].is_result());
    assert_eq!(rows[2].rejection(), Some(NOT_CONSISTENT));
    let input = RecognitionReport { identification: Some(&id), ..RecognitionReport::new(&rec) };
    let files = write_recognition_report_with_segments(&out, &input, &rows).unwrap();
    assert_eq!(files.plots, ["segments", "criteria", "parameters"]);
    for name in ["segments.csv", "segments.svg", "segments.png", "parameters.csv", "results.json", "index.html"] {
        assert!(files.files.contains(&out.join(name)), "{name} missing");
    }
    for p in &files.plots {
        check_png(&out.join(format!("{p}.png")));
    }

    // segments.csv: SI units in the header, the identified numbers of results, none of the inconsistent row.
    let csv = std::fs::read_to_string(out.join("segments.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in ["body", "status", "mass_kg", "mass_sd_kg", "com_z_m", "inertia_com_xx_kg_m2", "prior_mass_sd_kg"] {
        assert!(header.split(',').any(|c| c == col), "{col} not in {header}");
    }
    let table = csv_rows(&csv);
    assert_eq!(table.len(), 3);
    let num = |r: &std::collections::HashMap<String, String>, c: &str| r[c].parse::<f64>().unwrap();
    for (r, s) in table.iter().zip(&rows).take(2) {
        assert_eq!(r["body"], s.body);
        assert_eq!(r["status"], "result");
        assert_eq!(num(r, "mass_kg"), s.mass);
        assert_eq!(num(r, "mass_sd_kg"), s.mass_sd);
        assert_eq!(num(r, "com_x_m"), s.com[0]);
        assert_eq!(num(r, "com_z_sd_m"), s.com_sd[2]);
        assert_eq!(num(r, "inertia_com_yy_kg_m2"), s.inertia[1]);
        assert_eq!(num(r, "inertia_com_xy_kg_m2"), s.inertia[5]);
        assert_eq!(num(r, "inertia_com_zz_sd_kg_m2"), s.inertia_sd[2]);
        assert_eq!(num(r, "prior_mass_kg"), s.prior_mass);
        assert_eq!(num(r, "prior_com_z_m"), s.prior_com[2]);
        assert_eq!(num(r, "prior_inertia_com_xx_sd_kg_m2"), s.prior_inertia_sd[0]);
        assert_eq!(num(r, "truth_mass_kg"), s.truth.unwrap().mass);
    }
    let bad = &table[2];
    assert_eq!(bad["status"], NOT_CONSISTENT);
    for c in ["mass_kg", "mass_sd_kg", "com_z_m", "inertia_com_zz_kg_m2", "inertia_com_zz_sd_kg_m2"] {
        assert_eq!(bad[c], "", "{c} of an inconsistent segment");
    }
    assert_eq!(num(bad, "prior_mass_kg"), rows[2].prior_mass, "the tables' values are still given");
    assert!(!csv.contains("0.6543") && !csv.contains("-0.9876") && !csv.contains("-0.0042"));

    // index.html: the Segments section, with its figure, before the base parameters, which are labelled as such.
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let seg = html.find("<h2>Segments</h2>").expect("a Segments section");
    let base = html.find("<h2>Base parameters (identifiable combinations; not segment quantities)</h2>").unwrap();
    let ranking = html.find("<h2>Ranking</h2>").unwrap();
    assert!(ranking < seg && seg < base);
    let fig = html.find("src=\"segments.svg\"").unwrap();
    assert!(seg < fig && fig < base, "the segments' figure is in the Segments section");
    assert_eq!(html.matches("src=\"segments.svg\"").count(), 1);
    assert!(html[base..].contains("The segment table above is the result to use"));
    let section = &html[seg..base];
    assert!(section.contains("<td class=\"l\" rowspan=\"3\">l_thigh</td>"));
    assert!(section.contains("<td>8.250 ± 0.256</td>"), "mass ± σ");
    assert!(section.contains("<td>8.580 ± 0.825</td>"), "the tables' mass ± σ");
    assert!(section.contains("<td>8.085</td>"), "the true mass");
    assert!(section.contains("<td>-180.0 ± 5.2</td>"), "CoM z in mm ± σ");
    assert!(section.contains("<td>1.100e-1 ± 1.1e-2</td>"), "XX ± σ");
    assert!(section.contains(&format!("colspan=\"7\">{NOT_CONSISTENT}</td>")));
    assert_eq!(section.matches("not a result</td>").count(), 1);
    assert!(!section.contains("0.654") && !section.contains("-987.6") && !section.contains("-4.200e-3"));
    assert!(section.contains("2 of 3 segments are physically consistent"));
    assert!(html.contains("href=\"segments.csv\""));
    assert!(!html.contains("<script") && !html.contains("NaN"));

    // results.json: a segments array, the inconsistent row without identified numbers.
    let json: Value = serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let js = json["segments"].as_array().unwrap();
    assert_eq!(js.len(), 3);
    assert_eq!(js[0]["body"], "l_thigh");
    assert_eq!(js[0]["result"], true);
    assert_eq!(js[0]["mass"].as_f64().unwrap(), 8.25);
    assert_eq!(js[1]["inertia_com"][2].as_f64().unwrap(), rows[1].inertia[2]);
    assert_eq!(js[1]["prior"]["com_sd"][2].as_f64().unwrap(), rows[1].prior_com_sd[2]);
    assert_eq!(js[1]["truth"]["mass"].as_f64().unwrap(), rows[1].truth.unwrap().mass);
    assert_eq!(js[2]["result"], false);
    assert_eq!(js[2]["status"], NOT_CONSISTENT);
    for k in ["mass", "mass_sd", "com", "com_sd", "inertia_com", "inertia_com_sd"] {
        assert!(js[2][k].is_null(), "{k}");
    }
    assert_eq!(js[2]["prior"]["mass"].as_f64().unwrap(), rows[2].prior_mass);
    assert!(json["identification"]["base_parameters"].is_array(), "the base parameters are still there");

    // The figure: two identified segments on each panel (and the legend's dot), none for the inconsistent one.
    check_svg(
        &out.join("segments.svg"),
        &["Identified segments (2 of 3 physically consistent)", "mass (kg)", "CoM distance", "truth", "l_thigh"],
    );
    let svg = std::fs::read_to_string(out.join("segments.svg")).unwrap();
    let blue_dots = svg.split("<circle").skip(1).filter(|c| c.split("/>").next().unwrap().contains("#1F77B4")).count();
    assert_eq!(blue_dots, 2 * 2 + 1, "two identified dots per panel and the legend's");
    assert!(!svg.contains("NaN"));

    // Without segments the report is as before, with the base parameters labelled.
    let files = write_recognition_report(&out, &input).unwrap();
    assert_eq!(files.plots, ["criteria", "parameters"]);
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(!html.contains("<h2>Segments</h2>") && !html.contains("result to use"));
    assert!(html.contains("<h2>Base parameters (identifiable combinations; not segment quantities)</h2>"));
}

#[test]
fn impossible_or_unknown_segment_values_are_not_shown_as_results() {
    // Flagged consistent, but the numbers are not: a negative mass, a broken triangle inequality, a NaN.
    let mut negative = segment("a", 2.0, 1.0, false);
    negative.mass = -0.5;
    let mut triangle = segment("b", 2.0, 1.0, false);
    triangle.inertia = [0.01, 0.01, 0.03, 0.0, 0.0, 0.0];
    let mut nan = segment("c", 2.0, 1.0, false);
    nan.com[1] = f64::NAN;
    let mut inf = segment("d", 2.0, 1.0, false);
    inf.inertia[4] = f64::INFINITY;
    assert_eq!(negative.rejection(), Some(NOT_CONSISTENT));
    assert_eq!(triangle.rejection(), Some(NOT_CONSISTENT));
    assert_eq!(nan.rejection(), Some(NOT_FINITE));
    assert_eq!(inf.rejection(), Some(NOT_FINITE));
    // A thin rod (one principal moment zero, the others equal) is the boundary: still physical.
    let mut rod = segment("rod", 2.0, 1.0, false);
    rod.inertia = [0.02, 0.02, 0.0, 0.0, 0.0, 0.0];
    assert!(rod.is_result());
    // Unknown σ and unknown tables' values are shown as "–", not as NaN, and do not reject the row.
    let mut no_sd = segment("e", 3.0, 1.0, false);
    no_sd.mass_sd = f64::NAN;
    no_sd.com_sd = [f64::INFINITY; 3];
    no_sd.prior_mass = f64::NAN;
    assert!(no_sd.is_result());
    let rows = vec![negative, triangle, nan, inf, rod, no_sd];

    let dir = TempDir::new("segments-bad");
    let out = dir.0.join("report");
    let rec = recognition();
    let files = write_recognition_report_with_segments(&out, &RecognitionReport::new(&rec), &rows).unwrap();
    check_png(&out.join("segments.png"));
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert_eq!(html.matches(&format!(">{NOT_CONSISTENT}</td>")).count(), 2);
    assert_eq!(html.matches(&format!(">{NOT_FINITE}</td>")).count(), 2);
    assert!(html.contains("<td>3.000 ± –</td>") && html.contains("<td>–</td>"));
    assert!(!html.contains("-0.500") && !html.contains("NaN") && !html.contains("inf"));
    assert!(!html.contains("base parameters"), "no identification: no base-parameter section");
    let csv = std::fs::read_to_string(out.join("segments.csv")).unwrap();
    assert!(!csv.to_lowercase().contains("nan") && !csv.contains("inf") && !csv.contains("-0.5,"));
    let table = csv_rows(&csv);
    assert_eq!(table.iter().filter(|r| r["status"] == "result").count(), 2);
    assert_eq!(table[5]["mass_sd_kg"], "");
    assert_eq!(table[5]["prior_mass_kg"], "");
    assert_eq!(table[5]["truth_mass_kg"], "", "no truth: empty");
    let svg = std::fs::read_to_string(out.join("segments.svg")).unwrap();
    assert!(svg.contains("(2 of 6 physically consistent)") && !svg.contains("NaN"));
    let json: Value = serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert!(json["segments"][5]["mass_sd"].is_null() && json["segments"][5]["truth"].is_null());
    assert_eq!(files.plots, ["segments", "criteria"]);

    // No segment at all is an error, and nothing is written.
    let empty_out = dir.0.join("empty");
    let e = write_recognition_report_with_segments(&empty_out, &RecognitionReport::new(&rec), &[]).unwrap_err();
    assert!(matches!(e, dynid::Error::InvalidInput { .. }) && e.to_string().contains("segment"), "{e}");
    assert!(!empty_out.exists());
    assert!(plot_segments(&[], &dir.0.join("none")).is_err());
}

/// The builtin human's 15 bodies: names too long for one row are staggered; 40 bodies fall back to indices.
#[test]
fn many_segments_still_plot() {
    let dir = TempDir::new("segments-many");
    let names = ["pelvis", "torso", "head"].into_iter().map(String::from).chain(
        ["l", "r"]
            .into_iter()
            .flat_map(|s| ["upper_arm", "forearm", "hand", "thigh", "shank", "foot"].map(move |b| format!("{s}_{b}"))),
    );
    let rows: Vec<SegmentRow> =
        names.enumerate().map(|(i, n)| segment(&n, 0.5 + i as f64, 0.2 + 0.1 * i as f64, i % 2 == 0)).collect();
    assert_eq!(rows.len(), 15);
    let [svg, png] = plot_segments(&rows, &dir.0.join("segments")).unwrap();
    check_png(&png);
    check_svg(&svg, &["l_upper_arm", "r_foot", "segment"]);
    let many: Vec<SegmentRow> = (0..40).map(|i| segment(&format!("body_{i}"), 1.0 + i as f64, 1.0, false)).collect();
    let [svg, png] = plot_segments(&many, &dir.0.join("many")).unwrap();
    check_png(&png);
    check_svg(&svg, &["index, in the order of segments.csv"]);
}
