//! Recording CSVs and the report's preprocessing (re-cut, resample to the mean length, normalise).

use dynid::recognition::preprocess::{PreprocessOptions, parse_recording, prepare_motion, prepare_query};
use dynid::signal::ChannelSelection;
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// A 2-channel "motion" of `n` samples (the pattern spans samples 0..n of the pattern's own time), preceded by
/// `lead` samples of its quiet start and followed by `trail` samples of quiet end.
fn motion(n: usize, lead: usize, trail: usize, gain: f64) -> DMatrix<f64> {
    let total = lead + n + trail;
    DMatrix::from_fn(total, 2, |i, c| {
        let s = i as f64 - lead as f64;
        if s < 0.0 || s >= n as f64 {
            return if c == 0 { 700.0 } else { 0.0 };
        }
        let u = s / n as f64;
        let w = (PI * u).sin().powi(2);
        if c == 0 {
            700.0 + gain * 80.0 * w * (2.0 * PI * 3.0 * u).sin()
        } else {
            gain * 20.0 * w * (2.0 * PI * 2.0 * u + 0.4).cos()
        }
    })
}

#[test]
fn repetitions_are_recut_resampled_to_the_mean_length_and_normalised() {
    let reps = vec![motion(400, 30, 30, 1.0), motion(400, 80, 10, 1.02), motion(400, 5, 60, 0.98)];
    let (length, prepared) = prepare_motion(&reps, 0, &PreprocessOptions::default()).unwrap();
    // Repetition 1 starts 50 samples later than the reference: lag +50, its first 50 samples dropped;
    // repetition 2 starts 25 earlier: lag −25, its last 25 dropped (Algorithm 3).
    assert_eq!(prepared[0].recut.lag, 0);
    assert_eq!(prepared[1].recut.lag, 50);
    assert_eq!((prepared[1].recut.start, prepared[1].recut.end), (50, 490));
    assert_eq!(prepared[2].recut.lag, -25);
    assert_eq!((prepared[2].recut.start, prepared[2].recut.end), (0, 440));
    assert_eq!(length, ((460.0f64 + 440.0 + 440.0) / 3.0).round() as usize); // 446.67 → 447
    for p in &prepared {
        assert_eq!(p.data.shape(), (length, 2));
        for c in 0..2 {
            let m = p.data.column(c).iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!((m - 1.0).abs() < 1e-12, "channel {c} peaks at {m}");
        }
    }
    // Re-cutting brings the repetitions closer than resampling the raw cuts would.
    let raw = |r: &DMatrix<f64>| {
        let mut x = dynid::signal::resample_columns(r, length).unwrap();
        dynid::signal::normalize_columns(&mut x).unwrap();
        x
    };
    let d = (prepared[0].data.column(0) - prepared[1].data.column(0)).abs().max();
    let d_raw = (raw(&reps[0]).column(0) - raw(&reps[1]).column(0)).abs().max();
    assert!(d < 0.06 && d < 0.5 * d_raw, "max difference {d} after re-cutting, {d_raw} without");
}

#[test]
fn a_query_is_prepared_against_the_motion_reference() {
    let reference = motion(300, 20, 20, 1.0);
    let query = motion(300, 70, 0, 1.0);
    let options = PreprocessOptions { recut_channels: ChannelSelection::One(0), ..Default::default() };
    let q = prepare_query(&query, &reference, 256, &options).unwrap();
    assert_eq!(q.recut.lag, 50);
    assert_eq!(q.data.nrows(), 256);
    let wrong = DMatrix::zeros(100, 3);
    assert!(prepare_query(&wrong, &reference, 256, &options).is_err());
    assert!(prepare_motion(&[], 0, &options).is_err());
    assert!(prepare_motion(std::slice::from_ref(&reference), 1, &options).is_err());
}

#[test]
fn recording_csv_errors_name_line_and_column() {
    let ok = "time,fx,fz\n0,1,2\n0.01,3,4\n0.02,5,6\n";
    let r = parse_recording(ok, "r.csv", None).unwrap();
    assert_eq!(r.channels, vec!["fx", "fz"]);
    assert_eq!(r.data[(2, 1)], 6.0);
    assert!((r.sample_rate().unwrap() - 100.0).abs() < 1e-9);
    let only = parse_recording(ok, "r.csv", Some(&["fz".to_string()])).unwrap();
    assert_eq!(only.data.ncols(), 1);
    let e = parse_recording(ok, "r.csv", Some(&["mz".to_string()])).unwrap_err().to_string();
    assert!(e.contains("r.csv") && e.contains("mz"), "{e}");
    let e = parse_recording("time,fx\n0,1\n0.01,nan\n", "r.csv", None).unwrap_err().to_string();
    assert!(e.contains(":3") && e.contains("fx"), "{e}");
    let e = parse_recording("time,fx\n0,1\n0,2\n", "r.csv", None).unwrap_err().to_string();
    assert!(e.contains("does not increase"), "{e}");
    let e = parse_recording("fx\n1\n", "r.csv", None).unwrap_err().to_string();
    assert!(e.contains("time"), "{e}");
    let e = parse_recording("time,fx\n", "r.csv", None).unwrap_err().to_string();
    assert!(e.contains("no data rows"), "{e}");
    let uneven = parse_recording("time,fx\n0,1\n0.01,1\n0.03,1\n", "u.csv", None).unwrap();
    assert!(uneven.sample_rate().is_err());
}

/// `recut: false` (`db build --recut none`): every repetition and query is kept whole — no lag, no sample
/// removed — resampled to the mean raw length and normalised; the choice round-trips through the database's
/// `preprocessing` JSON, and an unknown re-cut method is refused by name.
#[test]
fn without_the_recut_recordings_are_kept_whole() {
    let reps = vec![motion(400, 30, 30, 1.0), motion(400, 80, 10, 1.02), motion(400, 5, 60, 0.98)];
    let options = PreprocessOptions { recut: false, ..Default::default() };
    let (length, prepared) = prepare_motion(&reps, 0, &options).unwrap();
    assert_eq!(length, ((460.0f64 + 490.0 + 465.0) / 3.0).round() as usize);
    for (p, r) in prepared.iter().zip(&reps) {
        assert_eq!((p.recut.lag, p.recut.start, p.recut.end), (0, 0, r.nrows()));
        // Exactly the raw recording resampled and normalised.
        let mut x = dynid::signal::resample_columns(r, length).unwrap();
        dynid::signal::normalize_columns(&mut x).unwrap();
        assert!((&p.data - x).abs().max() < 1e-12);
    }
    let q = prepare_query(&motion(300, 70, 0, 1.0), &reps[0], 256, &options).unwrap();
    assert_eq!((q.recut.lag, q.recut.start, q.recut.end), (0, 0, 370));
    let json = options.to_json();
    assert_eq!(json["recut"], "none");
    assert_eq!(PreprocessOptions::from_json(&json, "db").unwrap(), options);
    let mut bad = json.clone();
    bad["recut"] = serde_json::json!("dtw");
    let e = PreprocessOptions::from_json(&bad, "db").unwrap_err().to_string();
    assert!(e.contains("recut") && e.contains("none"), "{e}");
}
