//! Result directories: JSON and CSV results, plots in SVG and PNG, and an `index.html` that shows them with the
//! numbers (issue #9, "Reports").
//!
//! [`write_recognition_report`] writes, into one directory:
//!
//! | file | content |
//! |---|---|
//! | `results.json` | the recognition (every candidate, every repetition's criterion; `null` for excluded ones) and, when given, the identification ([`results_json`]) |
//! | `criteria.csv` | `series,motion,motion_index,repetition,criterion_percent,best,recognised`, one row per finite criterion |
//! | `parameters.csv` | `name,column,value,relative_std_percent,class` (with an identification) |
//! | `criteria.svg/png` | the criterion of every repetition of every candidate motion (report Figures 16–19) |
//! | `closest.svg/png` | the prepared query over the closest repetition, one subplot per channel (Figure 20) |
//! | `segments.csv` | with segments: one row per body, mass, centre of mass and inertia about it, ± σ, beside the tables' values ± σ and the truth ([`segments_csv`]) |
//! | `segments.svg/png` | with segments: each segment's mass and centre-of-mass distance, identified ± 2σ, the tables' ± 2σ, the truth |
//! | `parameters.svg/png` | the base parameters, |value| ± σ and relative σ coloured by class (Figure 21) |
//! | `wrench.svg/png` | the reconstructed against the measured wrench, N and N·m against s (Figure 22) |
//! | `joints.svg/png` | joint angles in degrees against s, optionally over the truth (Figures 28–29) |
//! | `index.html` | the plots (relative links to the SVGs), the ranking and the parameters; no JavaScript |
//!
//! The identified **segments** ([`SegmentRow`], given to [`write_recognition_report_with_segments`]) are the result
//! of an identification: index.html shows them first, as a figure and a table, before the base parameters, which
//! are identifiable linear combinations of the standard parameters of several bodies (they may legitimately be
//! negative) and are labelled as such. A segment whose identified values are not physically consistent (or not
//! finite) is never shown as a result: its identified columns are empty in `segments.csv`, `null` in
//! `results.json`, "not physically consistent — not a result" in the table, and absent from the figure; its
//! tables' values and truth are still shown.
//!
//! Every file is written to a staging folder inside the directory first and renamed into place once all of them
//! exist (`index.html` last), so a failed or killed run leaves the directory as it was, never a half-written file.
//! Each plot can also be drawn alone ([`plot_criteria`], [`plot_closest`], [`plot_parameters`], [`plot_wrench`],
//! [`plot_joints`], [`plot_segments`]), writing `stem.svg` and `stem.png` atomically.
//!
//! Text in the PNGs is drawn with the bundled DejaVu Sans (`assets/fonts`), so no system font is needed.

mod plots;

use crate::dynamics::identify::Identification;
use crate::io::csv::WrenchSeries;
use crate::recognition::database::Database;
use crate::recognition::recognize::{MotionScore, PreparedQueries, Recognition};
use crate::{Error, Result};
use plots::{ClosestFigure, CriteriaFigure, JointsFigure, ParametersFigure, SegmentsFigure, WrenchFigure};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub use plots::FIGURE_SIZE;

/// The prepared query over its closest repetition (Figure 20). Both buffers are `[channel][sample]`,
/// `channels.len() × length` normalised values, as stored in [`PreparedQueries::blocks`] and the database.
#[derive(Clone, Debug)]
pub struct ClosestRepetition<'a> {
    /// Channel names (the database's, e.g. Fx … Mz).
    pub channels: &'a [String],
    /// Samples per channel (the motion's length).
    pub length: usize,
    /// The query prepared against the motion.
    pub query: &'a [f32],
    /// The closest repetition.
    pub repetition: &'a [f32],
    /// What the repetition is, for the title (e.g. `S1/squat, repetition 3 (subject P02)`).
    pub label: String,
    /// Its criterion, percent.
    pub criterion: f64,
}

impl<'a> ClosestRepetition<'a> {
    /// The query `query` of `prepared` and the best repetition of `score` (one motion of its recognition).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when `score`'s motion was not a candidate of `prepared` or `query` is out of range.
    pub fn from_prepared(
        db: &'a Database,
        prepared: &'a PreparedQueries,
        query: usize,
        score: &MotionScore,
    ) -> Result<Self> {
        let i = prepared.motions.iter().position(|&k| k == score.motion).ok_or_else(|| {
            Error::invalid("report: closest repetition", format!("motion {} was not prepared", score.motion))
        })?;
        let nq = prepared.sources.len();
        if query >= nq {
            return Err(Error::invalid("report: closest repetition", format!("query {query} of {nq}")));
        }
        let m = db.motion(score.motion);
        if score.best_repetition >= m.n_repetitions {
            return Err(Error::invalid(
                "report: closest repetition",
                format!("repetition {} of {} ({} repetitions)", score.best_repetition, m.motion, m.n_repetitions),
            ));
        }
        let n = m.n_channels * m.length;
        let meta = &m.repetitions[score.best_repetition];
        Ok(ClosestRepetition {
            channels: db.channels(),
            length: m.length,
            query: &prepared.blocks[i][query * n..(query + 1) * n],
            repetition: m.repetition(score.best_repetition),
            label: format!(
                "{}/{}, repetition {} (subject {}, {})",
                m.series, m.motion, meta.repetition, meta.subject, meta.source
            ),
            criterion: score.criterion,
        })
    }

    fn check(&self) -> Result<()> {
        let n = self.channels.len() * self.length;
        if self.channels.is_empty() || self.length < 2 {
            return Err(Error::invalid(
                "report: closest repetition",
                format!("{} channels of {} samples: nothing to plot", self.channels.len(), self.length),
            ));
        }
        if self.channels.len() > 12 {
            return Err(Error::invalid("report: closest repetition", "at most 12 channels can be plotted"));
        }
        if self.query.len() != n {
            return Err(Error::shape("report: closest repetition: query [channel][sample]", n, self.query.len()));
        }
        if self.repetition.len() != n {
            return Err(Error::shape(
                "report: closest repetition: repetition [channel][sample]",
                n,
                self.repetition.len(),
            ));
        }
        Ok(())
    }
}

/// The measured wrench and the one reconstructed from the identified parameters (Figure 22), same times; with
/// the baseline body's (the tables') on the same processing, and the sentence saying what that processing was
/// (the figure's caption).
#[derive(Clone, Copy, Debug)]
pub struct WrenchComparison<'a> {
    pub measured: &'a WrenchSeries,
    pub reconstructed: &'a WrenchSeries,
    /// The baseline body's prediction (the prior / the tables scaled to the subject), same times.
    pub baseline: Option<&'a WrenchSeries>,
    /// What the data are: whether the identification saw them, and the processing both bodies were given.
    pub caption: Option<&'a str>,
}

impl WrenchComparison<'_> {
    fn check(&self) -> Result<()> {
        let mut all = vec![("measured", self.measured), ("reconstructed", self.reconstructed)];
        if let Some(b) = self.baseline {
            all.push(("baseline", b));
        }
        for &(what, w) in &all {
            if w.is_empty() {
                return Err(Error::invalid(format!("report: {what} wrench"), "is empty"));
            }
            if w.time.len() != w.values.len() {
                return Err(Error::shape(
                    format!("report: {what} wrench: values per time"),
                    w.time.len(),
                    w.values.len(),
                ));
            }
        }
        if all.iter().any(|(_, w)| w.len() != self.measured.len()) {
            return Err(Error::invalid("report: wrench", "the measured and predicted series differ in length"));
        }
        Ok(())
    }
}

/// Joint angles over time (Figures 28–29): `angles_rad[joint][sample]`, radians (plotted in degrees).
#[derive(Clone, Copy, Debug)]
pub struct JointAngles<'a> {
    /// The figure's title.
    pub title: &'a str,
    /// Seconds, one per sample.
    pub time: &'a [f64],
    /// One name per joint (at most 12).
    pub names: &'a [String],
    pub angles_rad: &'a [Vec<f64>],
    /// The legend of `angles_rad` (e.g. "IMU inverse kinematics").
    pub estimate_label: &'a str,
    /// The true angles, same layout, when known (the synthetic laboratory).
    pub truth_rad: Option<&'a [Vec<f64>]>,
}

impl JointAngles<'_> {
    fn check(&self) -> Result<()> {
        let n = self.time.len();
        if n < 2 || self.names.is_empty() {
            return Err(Error::invalid(
                "report: joint angles",
                format!("{} joints of {n} samples: nothing to plot", self.names.len()),
            ));
        }
        if self.names.len() > 12 {
            return Err(Error::invalid(
                "report: joint angles",
                format!("{} joints: at most 12 fit one figure; plot fewer at a time", self.names.len()),
            ));
        }
        let sets = std::iter::once(("angles", self.angles_rad)).chain(self.truth_rad.map(|t| ("truth", t)));
        for (what, set) in sets {
            if set.len() != self.names.len() {
                return Err(Error::shape(format!("report: joint {what}: joints"), self.names.len(), set.len()));
            }
            for (k, s) in set.iter().enumerate() {
                if s.len() != n {
                    return Err(Error::shape(
                        format!("report: joint {what} of {}: samples", self.names[k]),
                        n,
                        s.len(),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The true values of one segment, when known (the synthetic laboratory's subject).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentTruth {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the body frame, m.
    pub com: [f64; 3],
    /// Inertia about the centre of mass, body axes, `XX YY ZZ YZ XZ XY`, kg·m².
    pub inertia: [f64; 6],
}

/// One identified body for a report, in plain numbers (SI units), with the anthropometric tables' values (the
/// prior) and, when known, the truth. σ are standard deviations; a σ that is unknown is NaN (shown as "–").
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentRow {
    /// The body's name in the model.
    pub body: String,
    /// Identified mass, kg, and its σ.
    pub mass: f64,
    pub mass_sd: f64,
    /// Identified centre of mass in the body frame, m, and its σ per axis.
    pub com: [f64; 3],
    pub com_sd: [f64; 3],
    /// Identified inertia about the centre of mass, body axes, `XX YY ZZ YZ XZ XY`, kg·m², and its σ.
    pub inertia: [f64; 6],
    pub inertia_sd: [f64; 6],
    /// The tables' (prior's) mass, kg, and its σ.
    pub prior_mass: f64,
    pub prior_mass_sd: f64,
    /// The tables' centre of mass, body frame, m, and its σ per axis.
    pub prior_com: [f64; 3],
    pub prior_com_sd: [f64; 3],
    /// The tables' inertia about the centre of mass, `XX YY ZZ YZ XZ XY`, kg·m², and its σ.
    pub prior_inertia: [f64; 6],
    pub prior_inertia_sd: [f64; 6],
    /// The truth, when known.
    pub truth: Option<SegmentTruth>,
    /// Whether the identified body is physically consistent (positive mass, positive-definite pseudo-inertia), as
    /// the estimator found it. The report also checks the numbers it is given ([`SegmentRow::rejection`]).
    pub physically_consistent: bool,
}

/// What the report shows instead of the identified values of a segment that is not physically consistent.
pub const NOT_CONSISTENT: &str = "not physically consistent — not a result";
/// What the report shows instead of identified values that are not finite.
pub const NOT_FINITE: &str = "not finite — not a result";

impl SegmentRow {
    /// Why the identified values are not a result, `None` when they are: [`NOT_CONSISTENT`] when the estimator
    /// said so or the numbers themselves are impossible (mass ≤ 0, or an inertia about the centre of mass that is
    /// not positive semi-definite or breaks a triangle inequality: ½ tr(I)·1 − I not positive semi-definite, to
    /// 1e-9 of tr(I)); [`NOT_FINITE`] when a mass, centre-of-mass or inertia value is NaN or infinite. Unknown σ
    /// do not reject a row.
    pub fn rejection(&self) -> Option<&'static str> {
        if !self.physically_consistent {
            return Some(NOT_CONSISTENT);
        }
        if !self.mass.is_finite() || !self.com.iter().chain(&self.inertia).all(|v| v.is_finite()) {
            return Some(NOT_FINITE);
        }
        if self.mass <= 0.0 || !inertia_is_physical(&self.inertia) {
            return Some(NOT_CONSISTENT);
        }
        None
    }

    /// Whether the identified values are shown as a result (no [`SegmentRow::rejection`]).
    pub fn is_result(&self) -> bool {
        self.rejection().is_none()
    }
}

/// Whether `XX YY ZZ YZ XZ XY` (about the centre of mass) can be a body's: ½ tr(I)·1 − I (the centre-of-mass
/// block of the pseudo-inertia, Σ = ∫ r rᵀ dm) positive semi-definite, which also makes I positive semi-definite
/// and its principal moments satisfy the triangle inequalities.
fn inertia_is_physical(i: &[f64; 6]) -> bool {
    let [xx, yy, zz, yz, xz, xy] = *i;
    let tr = xx + yy + zz;
    if !(tr > 0.0) {
        return false;
    }
    let inertia = nalgebra::Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
    let sigma = nalgebra::Matrix3::identity() * (0.5 * tr) - inertia;
    sigma.symmetric_eigenvalues().iter().all(|&l| l >= -1e-9 * tr)
}

fn check_segments(rows: &[SegmentRow]) -> Result<()> {
    if rows.is_empty() {
        return Err(Error::invalid("report: segments", "no segment to report"));
    }
    Ok(())
}

/// What [`write_recognition_report`] writes: the recognition and, when present, the other parts.
#[derive(Clone, Copy, Debug)]
pub struct RecognitionReport<'a> {
    pub recognition: &'a Recognition,
    pub closest: Option<&'a ClosestRepetition<'a>>,
    pub identification: Option<&'a Identification>,
    pub wrench: Option<WrenchComparison<'a>>,
    pub joints: Option<JointAngles<'a>>,
}

impl<'a> RecognitionReport<'a> {
    /// A report of `recognition` alone.
    pub fn new(recognition: &'a Recognition) -> Self {
        RecognitionReport { recognition, closest: None, identification: None, wrench: None, joints: None }
    }
}

/// The files a report wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportFiles {
    pub dir: PathBuf,
    /// Every file written, in the directory, `index.html` last.
    pub files: Vec<PathBuf>,
    /// The plots' stems (`criteria`, `closest`, …), in the order of the index page.
    pub plots: Vec<String>,
}

/// Draws the criteria of every repetition of every candidate (Figures 16–19) to `stem.svg` and `stem.png`.
/// Excluded repetitions (NaN) are skipped.
///
/// # Errors
/// [`Error::InvalidInput`] when no candidate has a finite criterion or drawing fails (naming the file);
/// [`Error::Io`] when a file cannot be written.
pub fn plot_criteria(recognition: &Recognition, stem: &Path) -> Result<[PathBuf; 2]> {
    let f = CriteriaFigure { recognition };
    f.check()?;
    plots::render(&f, stem)
}

/// Draws the prepared query over the closest repetition (Figure 20).
pub fn plot_closest(closest: &ClosestRepetition, stem: &Path) -> Result<[PathBuf; 2]> {
    closest.check()?;
    plots::render(&ClosestFigure { closest }, stem)
}

/// Draws the identified base parameters with their classes (Figure 21).
pub fn plot_parameters(identification: &Identification, stem: &Path) -> Result<[PathBuf; 2]> {
    let f = ParametersFigure { identification };
    f.check()?;
    plots::render(&f, stem)
}

/// Draws the reconstructed against the measured wrench (Figure 22).
pub fn plot_wrench(wrench: &WrenchComparison, stem: &Path) -> Result<[PathBuf; 2]> {
    wrench.check()?;
    plots::render(&WrenchFigure { wrench }, stem)
}

/// Draws joint angles over time (Figures 28–29).
pub fn plot_joints(joints: &JointAngles, stem: &Path) -> Result<[PathBuf; 2]> {
    joints.check()?;
    plots::render(&JointsFigure { joints }, stem)
}

/// Draws the identified segments: above, each segment's mass (kg, log axis) identified ± 2σ, the tables' ± 2σ
/// and the truth; below, the distance of its centre of mass from the body frame's origin (mm), the same three.
/// Segments that are not a result ([`SegmentRow::rejection`]) keep their slot, tables and truth, without an
/// identified value. The distance's σ is the delta method's from the per-axis σ (the rows carry no
/// correlations between axes, which it ignores); at the origin it is √(σx² + σy² + σz²).
///
/// # Errors
/// [`Error::InvalidInput`] for no segment or a drawing failure (naming the file); [`Error::Io`] when a file cannot
/// be written.
pub fn plot_segments(segments: &[SegmentRow], stem: &Path) -> Result<[PathBuf; 2]> {
    check_segments(segments)?;
    plots::render(&SegmentsFigure { rows: segments }, stem)
}

fn finite(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// The `results.json` of a report: format `dynid-report` version 1, the query, the recognised motion, the ranking
/// (every repetition's criterion, `null` where excluded) and, when present, the identification's base parameters
/// and residuals. [`write_recognition_report_with_segments`] adds the `segments` array ([`segments_json`]).
pub fn results_json(input: &RecognitionReport) -> Value {
    let r = input.recognition;
    let score = |m: &MotionScore| {
        json!({
            "motion_index": m.motion,
            "series": m.series,
            "motion": m.name,
            "best_repetition": m.best_repetition,
            "criterion_percent": finite(m.criterion),
            "per_repetition_percent": m.per_repetition.iter().map(|&c| finite(c)).collect::<Vec<_>>(),
            "query_window_s": [m.query_window_s.0, m.query_window_s.1],
        })
    };
    let mut out = json!({
        "format": "dynid-report",
        "version": 1,
        "query": r.query,
        "recognised": r.best().map(score),
        "ranking": r.ranking.iter().map(score).collect::<Vec<_>>(),
    });
    if let Some(c) = input.closest {
        out["closest"] = json!({ "label": c.label, "criterion_percent": finite(c.criterion), "length": c.length });
    }
    if let Some(w) = &input.wrench {
        let rms = |p: &WrenchSeries| -> Vec<Value> {
            (0..6)
                .map(|c| {
                    let n = w.measured.len().max(1) as f64;
                    finite(
                        (w.measured.values.iter().zip(&p.values).map(|(m, x)| (m[c] - x[c]).powi(2)).sum::<f64>() / n)
                            .sqrt(),
                    )
                })
                .collect()
        };
        out["wrench"] = json!({
            "caption": w.caption,
            "channels": ["fx", "fy", "fz", "mx", "my", "mz"],
            "identified_rms": rms(w.reconstructed),
            "baseline_rms": w.baseline.map(rms),
        });
    }
    if let Some(id) = input.identification {
        out["identification"] = json!({
            "method": id.method.name(),
            "samples": id.samples,
            "condition_number": finite(id.condition_number),
            "total_mass": id.total_mass,
            "identified_percent": id.identified_percent,
            "base_parameters": (0..id.base_values.len()).map(|i| json!({
                "name": id.base_names[i],
                "column": id.base_columns.get(i),
                "value": finite(id.base_values[i]),
                "relative_std_percent": finite(id.relative_std[i]),
                "class": id.classes[i].label(),
            })).collect::<Vec<_>>(),
            "residual": id.residual.iter().map(|c| json!({
                "channel": c.name, "rms": finite(c.rms), "normalized_rms": finite(c.normalized_rms),
            })).collect::<Vec<_>>(),
        });
    }
    out
}

/// A number for CSV, JSON-like: empty when not finite.
fn csv_number(x: f64) -> String {
    if x.is_finite() { x.to_string() } else { String::new() }
}

const AXES: [&str; 3] = ["x", "y", "z"];
const INERTIA_ORDER: [&str; 6] = ["XX", "YY", "ZZ", "YZ", "XZ", "XY"];

/// The `segments` array of `results.json`: per body `body`, `status` (`result`, or why not), `result`,
/// `physically_consistent`, the identified `mass` (kg), `com` (m, body frame) and `inertia_com` (kg·m², about the
/// centre of mass, `inertia_com_order` XX YY ZZ YZ XZ XY) with their `_sd` — all `null` when the row is not a result
/// —, `prior` (the tables' values and σ) and `truth` (`null` when unknown). Non-finite numbers are `null`.
pub fn segments_json(segments: &[SegmentRow]) -> Value {
    let arr = |v: &[f64]| v.iter().map(|&x| finite(x)).collect::<Vec<_>>();
    Value::Array(
        segments
            .iter()
            .map(|s| {
                let shown = s.is_result();
                let id = |v: &[f64]| if shown { json!(arr(v)) } else { Value::Null };
                let id1 = |x: f64| if shown { finite(x) } else { Value::Null };
                json!({
                    "body": s.body,
                    "status": s.rejection().unwrap_or("result"),
                    "result": shown,
                    "physically_consistent": s.physically_consistent,
                    "mass": id1(s.mass), "mass_sd": id1(s.mass_sd),
                    "com": id(&s.com), "com_sd": id(&s.com_sd),
                    "inertia_com_order": INERTIA_ORDER,
                    "inertia_com": id(&s.inertia), "inertia_com_sd": id(&s.inertia_sd),
                    "prior": {
                        "mass": finite(s.prior_mass), "mass_sd": finite(s.prior_mass_sd),
                        "com": arr(&s.prior_com), "com_sd": arr(&s.prior_com_sd),
                        "inertia_com": arr(&s.prior_inertia), "inertia_com_sd": arr(&s.prior_inertia_sd),
                    },
                    "truth": s.truth.map(|t| json!({
                        "mass": finite(t.mass), "com": arr(&t.com), "inertia_com": arr(&t.inertia),
                    })),
                })
            })
            .collect(),
    )
}

/// `segments.csv`: one row per body, SI units named in the header (`_kg`, `_m`, `_kg_m2`; inertia about the
/// centre of mass in body axes). `status` is `result`, or why the identified values are not one
/// ([`SegmentRow::rejection`]) — then the identified columns are empty. Unknown values (NaN, no truth) are empty
/// fields.
pub fn segments_csv(segments: &[SegmentRow]) -> String {
    let mut header = vec!["body".to_string(), "status".to_string()];
    let block = |prefix: &str, sd: bool| -> Vec<String> {
        let mut h = vec![format!("{prefix}mass_kg")];
        if sd {
            h.push(format!("{prefix}mass_sd_kg"));
        }
        h.extend(AXES.map(|a| format!("{prefix}com_{a}_m")));
        if sd {
            h.extend(AXES.map(|a| format!("{prefix}com_{a}_sd_m")));
        }
        h.extend(INERTIA_ORDER.map(|c| format!("{prefix}inertia_com_{}_kg_m2", c.to_lowercase())));
        if sd {
            h.extend(INERTIA_ORDER.map(|c| format!("{prefix}inertia_com_{}_sd_kg_m2", c.to_lowercase())));
        }
        h
    };
    header.extend(block("", true));
    header.extend(block("prior_", true));
    header.extend(block("truth_", false));
    let mut s = header.join(",");
    s.push('\n');
    for r in segments {
        let shown = r.is_result();
        let mut f = vec![csv_field(&r.body), csv_field(r.rejection().unwrap_or("result"))];
        let mut push = |values: &[f64], show: bool| {
            f.extend(values.iter().map(|&v| if show { csv_number(v) } else { String::new() }));
        };
        push(&[r.mass, r.mass_sd], shown);
        push(&r.com, shown);
        push(&r.com_sd, shown);
        push(&r.inertia, shown);
        push(&r.inertia_sd, shown);
        push(&[r.prior_mass, r.prior_mass_sd], true);
        push(&r.prior_com, true);
        push(&r.prior_com_sd, true);
        push(&r.prior_inertia, true);
        push(&r.prior_inertia_sd, true);
        let t = r.truth;
        push(&[t.map_or(f64::NAN, |t| t.mass)], true);
        push(&t.map_or([f64::NAN; 3], |t| t.com), true);
        push(&t.map_or([f64::NAN; 6], |t| t.inertia), true);
        s.push_str(&f.join(","));
        s.push('\n');
    }
    s
}

/// Quotes a CSV field when it needs it.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// `criteria.csv`: one row per finite criterion; excluded (NaN) repetitions are left out.
pub fn criteria_csv(recognition: &Recognition) -> String {
    let recognised = recognition.best().map(|b| b.motion);
    let mut s = String::from("series,motion,motion_index,repetition,criterion_percent,best,recognised\n");
    for m in &recognition.ranking {
        for (r, &c) in m.per_repetition.iter().enumerate() {
            if c.is_finite() {
                let _ = writeln!(
                    s,
                    "{},{},{},{r},{c},{},{}",
                    csv_field(&m.series),
                    csv_field(&m.name),
                    m.motion,
                    r == m.best_repetition,
                    Some(m.motion) == recognised
                );
            }
        }
    }
    s
}

/// `parameters.csv`: one row per base parameter (an unknown σ is an empty field).
pub fn parameters_csv(id: &Identification) -> String {
    let mut s = String::from("name,column,value,relative_std_percent,class\n");
    for i in 0..id.base_values.len() {
        let rel = id.relative_std[i];
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            csv_field(&id.base_names[i]),
            csv_field(id.base_columns.get(i).map_or("", |c| c.as_str())),
            id.base_values[i],
            if rel.is_finite() { rel.to_string() } else { String::new() },
            id.classes[i].label()
        );
    }
    s
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

const CAPTIONS: [(&str, &str); 6] = [
    (
        "segments",
        "Identified segments: mass (log axis) and distance of the centre of mass from the body frame's origin, \
         identified ± 2σ, the tables' ± 2σ, the truth when known; segments that are not physically consistent \
         have no identified value",
    ),
    ("criteria", "Criterion of every repetition of every candidate motion (report Figures 16–19)"),
    ("closest", "The prepared query over the closest repetition (report Figure 20)"),
    (
        "parameters",
        "Base parameters (identifiable combinations; not segment quantities) and their classes (report Figure 21)",
    ),
    (
        "wrench",
        "Predicted against measured wrench, the identified body and the tables' on the same processing (report Figure 22)",
    ),
    ("joints", "Joint angles over time (report Figures 28–29)"),
];

/// `value ± σ` with `decimals` decimals after scaling by `scale` ("–" for what is not finite).
fn pm(v: f64, sd: f64, scale: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return "–".to_string();
    }
    let sd = if sd.is_finite() { format!("{:.decimals$}", sd * scale) } else { "–".to_string() };
    format!("{:.decimals$} ± {sd}", v * scale)
}

/// `value ± σ` in scientific notation ("–" for what is not finite).
fn pm_e(v: f64, sd: f64) -> String {
    if !v.is_finite() {
        return "–".to_string();
    }
    let sd = if sd.is_finite() { format!("{sd:.1e}") } else { "–".to_string() };
    format!("{v:.3e} ± {sd}")
}

fn fixed(v: f64, scale: f64, decimals: usize) -> String {
    if v.is_finite() { format!("{:.decimals$}", v * scale) } else { "–".to_string() }
}

/// The "Segments" section: the figure and a table of identified / tables / truth rows per segment.
fn segments_html(h: &mut String, rows: &[SegmentRow], plots: &[String]) {
    let results = rows.iter().filter(|r| r.is_result()).count();
    let total: f64 = rows.iter().filter(|r| r.is_result()).map(|r| r.mass).sum();
    let _ = writeln!(
        h,
        "<h2>Segments</h2>\n<p>The identified segments — the result to use: mass, centre of mass (body frame) and \
         inertia about the centre of mass (body axes), each ± σ, beside the anthropometric tables' values ± their \
         σ (the prior) and the truth when known. {results} of {} segments are physically consistent{}; the \
         identified values of the others are not results and are not shown. Products of inertia (YZ, XZ, XY) are in \
         <a href=\"segments.csv\">segments.csv</a> and results.json.</p>",
        rows.len(),
        if results > 0 { format!(" (identified mass of those: {total:.3} kg)") } else { String::new() }
    );
    if plots.iter().any(|p| p == "segments") {
        figure_html(h, "segments", None);
    }
    h.push_str(
        "<table class=\"segments\">\n<tr><th class=\"l\">segment</th><th class=\"l\"></th><th>mass (kg)</th>\
         <th>CoM x (mm)</th><th>CoM y (mm)</th><th>CoM z (mm)</th><th>XX (kg·m²)</th><th>YY (kg·m²)</th>\
         <th>ZZ (kg·m²)</th></tr>\n",
    );
    for r in rows {
        let span = if r.truth.is_some() { 3 } else { 2 };
        let _ = write!(h, "<tr class=\"seg\"><td class=\"l\" rowspan=\"{span}\">{}</td>", html_escape(&r.body));
        match r.rejection() {
            Some(why) => {
                let _ =
                    writeln!(h, "<td class=\"l\">identified</td><td class=\"rejected\" colspan=\"7\">{why}</td></tr>");
            }
            None => {
                let _ = write!(h, "<td class=\"l\">identified</td><td>{}</td>", pm(r.mass, r.mass_sd, 1.0, 3));
                for k in 0..3 {
                    let _ = write!(h, "<td>{}</td>", pm(r.com[k], r.com_sd[k], 1e3, 1));
                }
                for k in 0..3 {
                    let _ = write!(h, "<td>{}</td>", pm_e(r.inertia[k], r.inertia_sd[k]));
                }
                h.push_str("</tr>\n");
            }
        }
        let _ = write!(h, "<tr><td class=\"l\">tables</td><td>{}</td>", pm(r.prior_mass, r.prior_mass_sd, 1.0, 3));
        for k in 0..3 {
            let _ = write!(h, "<td>{}</td>", pm(r.prior_com[k], r.prior_com_sd[k], 1e3, 1));
        }
        for k in 0..3 {
            let _ = write!(h, "<td>{}</td>", pm_e(r.prior_inertia[k], r.prior_inertia_sd[k]));
        }
        h.push_str("</tr>\n");
        if let Some(t) = r.truth {
            let _ = write!(h, "<tr><td class=\"l\">truth</td><td>{}</td>", fixed(t.mass, 1.0, 3));
            for k in 0..3 {
                let _ = write!(h, "<td>{}</td>", fixed(t.com[k], 1e3, 1));
            }
            for k in 0..3 {
                let _ = write!(
                    h,
                    "<td>{}</td>",
                    if t.inertia[k].is_finite() { format!("{:.3e}", t.inertia[k]) } else { "–".into() }
                );
            }
            h.push_str("</tr>\n");
        }
    }
    h.push_str("</table>\n");
}

fn figure_html(h: &mut String, stem: &str, extra: Option<&str>) {
    let caption = CAPTIONS.iter().find(|(s, _)| *s == stem).map_or(stem, |c| c.1);
    let caption = match extra {
        Some(e) => format!("{caption}. {}", html_escape(e)),
        None => caption.to_string(),
    };
    let _ = writeln!(
        h,
        "<figure id=\"{stem}\"><a href=\"{stem}.svg\"><img src=\"{stem}.svg\" alt=\"{caption}\"></a>\
         <figcaption>{caption} — <a href=\"{stem}.svg\">SVG</a>, <a href=\"{stem}.png\">PNG</a></figcaption></figure>"
    );
}

fn index_html(input: &RecognitionReport, plots: &[String], segments: Option<&[SegmentRow]>) -> String {
    let r = input.recognition;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>dynid report: {q}</title>\n\
         <style>body{{font-family:sans-serif;max-width:1060px;margin:2em auto;padding:0 1em}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:3px 8px;text-align:right}}\
         th{{background:#eee}}td.l,th.l{{text-align:left}}tr.best{{background:#fde2e2}}img{{width:100%;border:1px solid #ddd}}\
         figure{{margin:1.5em 0}}tr.seg td{{border-top:2px solid #888}}td.rejected{{text-align:center;color:#a00}}</style>\n</head>\n<body>\n<h1>dynid report</h1>\n<p>Query: <code>{q}</code></p>\n",
        q = html_escape(&r.query)
    );
    match r.best() {
        Some(b) => {
            let _ = writeln!(
                h,
                "<p>Recognised motion: <strong>{}/{}</strong>, best repetition {} with criterion {:.2} %.</p>",
                html_escape(&b.series),
                html_escape(&b.name),
                b.best_repetition,
                b.criterion
            );
        }
        None => h.push_str("<p>No motion was recognised.</p>\n"),
    }
    h.push_str(
        "<h2>Ranking</h2>\n<table>\n<tr><th>rank</th><th class=\"l\">series</th><th class=\"l\">motion</th>\
         <th>best repetition</th><th>criterion (%)</th><th>repetitions</th></tr>\n",
    );
    for (k, m) in r.ranking.iter().enumerate() {
        let _ = writeln!(
            h,
            "<tr{}><td>{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{:.2}</td><td>{}</td></tr>",
            if k == 0 { " class=\"best\"" } else { "" },
            k + 1,
            html_escape(&m.series),
            html_escape(&m.name),
            m.best_repetition,
            m.criterion,
            m.per_repetition.iter().filter(|c| c.is_finite()).count()
        );
    }
    h.push_str("</table>\n");
    if let Some(rows) = segments {
        segments_html(&mut h, rows, plots);
    }
    if let Some(id) = input.identification {
        let _ = writeln!(
            h,
            "<h2>Base parameters (identifiable combinations; not segment quantities)</h2>\n<p>Each base parameter is \
             a linear combination of standard parameters of one or more bodies, the combinations the wrench \
             determines; it may legitimately be negative and is not a segment's mass, centre of mass or inertia.{}</p>\n\
             <p>Method {}, {} samples, {:.1} % of the base parameters with σ ≤ 10 %, condition number {}{}.</p>",
            if segments.is_some() { " The segment table above is the result to use." } else { "" },
            id.method.name(),
            id.samples,
            id.identified_percent,
            if id.condition_number.is_finite() { format!("{:.3e}", id.condition_number) } else { "–".to_string() },
            id.total_mass.map(|m| format!(", total mass {m:.3} kg")).unwrap_or_default()
        );
        h.push_str(
            "<table>\n<tr><th class=\"l\">#</th><th class=\"l\">parameter</th><th class=\"l\">column</th><th>value (SI)</th><th>relative σ (%)</th><th class=\"l\">class</th></tr>\n",
        );
        for i in 0..id.base_values.len() {
            let rel = id.relative_std[i];
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{i}</td><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{:.6e}</td><td>{}</td>\
                 <td class=\"l\">{}</td></tr>",
                html_escape(&id.base_names[i]),
                html_escape(id.base_columns.get(i).map_or("", |c| c.as_str())),
                id.base_values[i],
                if rel.is_finite() { format!("{rel:.2}") } else { "–".to_string() },
                html_escape(id.classes[i].label())
            );
        }
        h.push_str("</table>\n");
        if !id.residual.is_empty() {
            h.push_str("<table>\n<tr><th class=\"l\">channel</th><th>RMS error</th><th>normalised RMS</th></tr>\n");
            for c in &id.residual {
                let _ = writeln!(
                    h,
                    "<tr><td class=\"l\">{}</td><td>{:.4}</td><td>{:.4}</td></tr>",
                    c.name, c.rms, c.normalized_rms
                );
            }
            h.push_str("</table>\n");
        }
    }
    h.push_str("<h2>Plots</h2>\n");
    // The segments' figure is in its own section above.
    for stem in plots.iter().filter(|s| *s != "segments") {
        figure_html(&mut h, stem, if stem == "wrench" { input.wrench.and_then(|w| w.caption) } else { None });
    }
    h.push_str("<p>Data: <a href=\"results.json\">results.json</a>, <a href=\"criteria.csv\">criteria.csv</a>");
    if segments.is_some() {
        h.push_str(", <a href=\"segments.csv\">segments.csv</a>");
    }
    if input.identification.is_some() {
        h.push_str(", <a href=\"parameters.csv\">parameters.csv</a>");
    }
    h.push_str(".</p>\n</body>\n</html>\n");
    h
}

/// Writes the report directory `dir` (created when missing; files already there with the same names are replaced).
///
/// # Errors
/// [`Error::InvalidInput`] for a recognition without any finite criterion, empty or inconsistent optional parts
/// (naming the part), or a plot that cannot be drawn (naming the file); [`Error::Shape`] for sizes that disagree;
/// [`Error::Io`] for a file that cannot be written. On error nothing in `dir` has been replaced.
pub fn write_recognition_report(dir: &Path, input: &RecognitionReport) -> Result<ReportFiles> {
    write_report(dir, input, None)
}

/// [`write_recognition_report`] with the identified segments: also `segments.csv`, `segments.svg/png`, a
/// `segments` array in `results.json` and, in `index.html`, a "Segments" section (the figure and a table) before
/// the base parameters. The segments' stem comes first in [`ReportFiles::plots`] (the order of the index page).
///
/// # Errors
/// Those of [`write_recognition_report`], and [`Error::InvalidInput`] for an empty `segments`.
pub fn write_recognition_report_with_segments(
    dir: &Path,
    input: &RecognitionReport,
    segments: &[SegmentRow],
) -> Result<ReportFiles> {
    write_report(dir, input, Some(segments))
}

fn write_report(dir: &Path, input: &RecognitionReport, segments: Option<&[SegmentRow]>) -> Result<ReportFiles> {
    // Check everything before writing anything.
    let criteria = CriteriaFigure { recognition: input.recognition };
    criteria.check()?;
    if let Some(rows) = segments {
        check_segments(rows)?;
    }
    if let Some(c) = input.closest {
        c.check()?;
    }
    if let Some(id) = input.identification {
        ParametersFigure { identification: id }.check()?;
    }
    if let Some(w) = &input.wrench {
        w.check()?;
    }
    if let Some(j) = &input.joints {
        j.check()?;
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let staging = dir.join(format!(".staging-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    std::fs::create_dir(&staging).map_err(|e| Error::io(&staging, e))?;
    let staged = (|| -> Result<(Vec<String>, Vec<String>)> {
        let mut names = Vec::new();
        let mut plot_names = Vec::new();
        let mut plot = |stem: &str, result: Result<[PathBuf; 2]>| -> Result<()> {
            result?;
            names.push(format!("{stem}.svg"));
            names.push(format!("{stem}.png"));
            plot_names.push(stem.to_string());
            Ok(())
        };
        if let Some(rows) = segments {
            plot("segments", plots::render(&SegmentsFigure { rows }, &staging.join("segments")))?;
        }
        plot("criteria", plots::render(&criteria, &staging.join("criteria")))?;
        if let Some(closest) = input.closest {
            plot("closest", plots::render(&ClosestFigure { closest }, &staging.join("closest")))?;
        }
        if let Some(identification) = input.identification {
            plot("parameters", plots::render(&ParametersFigure { identification }, &staging.join("parameters")))?;
        }
        if let Some(wrench) = &input.wrench {
            plot("wrench", plots::render(&WrenchFigure { wrench }, &staging.join("wrench")))?;
        }
        if let Some(joints) = &input.joints {
            plot("joints", plots::render(&JointsFigure { joints }, &staging.join("joints")))?;
        }
        let mut results = results_json(input);
        if let Some(rows) = segments {
            results["segments"] = segments_json(rows);
        }
        let json = serde_json::to_string_pretty(&results)
            .map_err(|e| Error::invalid("report: results.json", e.to_string()))?;
        let mut texts = vec![("results.json", json), ("criteria.csv", criteria_csv(input.recognition))];
        if let Some(rows) = segments {
            texts.push(("segments.csv", segments_csv(rows)));
        }
        if let Some(id) = input.identification {
            texts.push(("parameters.csv", parameters_csv(id)));
        }
        texts.push(("index.html", index_html(input, &plot_names, segments)));
        for (name, text) in texts {
            crate::io::write_atomic(&staging.join(name), text.as_bytes())?;
            names.push(name.to_string());
        }
        Ok((names, plot_names))
    })();
    let (names, plot_names) = match staged {
        Ok(v) => v,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e);
        }
    };
    // Every file exists and is complete: move them in, index.html last.
    let mut files = Vec::with_capacity(names.len());
    for name in &names {
        let to = dir.join(name);
        if let Err(e) = std::fs::rename(staging.join(name), &to) {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(Error::io(&to, e));
        }
        files.push(to);
    }
    let _ = std::fs::remove_dir(&staging);
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(ReportFiles { dir: dir.to_path_buf(), files, plots: plot_names })
}

/// Reads back the base parameters of an identification JSON (`dynid-identification`, as written by
/// [`Identification::to_json`]) for a report: names, columns, values, relative σ, classes, residuals and the
/// summary numbers; the standard parameters and warnings are left out.
///
/// # Errors
/// [`Error::InvalidInput`] naming `source` and the field that is missing or malformed.
pub fn identification_from_json(v: &Value, source: &str) -> Result<Identification> {
    use crate::dynamics::identify::{CHANNELS, ChannelStats, Class, Method};
    let bad =
        |field: &str| Error::invalid(format!("identification {source}"), format!("missing or malformed `{field}`"));
    if v["format"] != "dynid-identification" {
        return Err(bad("format"));
    }
    let method = Method::parse(v["method"].as_str().ok_or_else(|| bad("method"))?)?;
    let params = v["base_parameters"].as_array().ok_or_else(|| bad("base_parameters"))?;
    let (mut names, mut columns, mut values, mut rel, mut classes) = (vec![], vec![], vec![], vec![], vec![]);
    for p in params {
        names.push(p["name"].as_str().ok_or_else(|| bad("base_parameters[].name"))?.to_string());
        columns.push(p["column"].as_str().unwrap_or_default().to_string());
        values.push(p["value"].as_f64().ok_or_else(|| bad("base_parameters[].value"))?);
        rel.push(p["relative_std_percent"].as_f64().unwrap_or(f64::NAN));
        classes.push(match p["class"].as_str() {
            Some("<5%") => Class::Below5,
            Some("5-10%") => Class::From5To10,
            Some(">10%") => Class::Above10,
            Some("negligible") => Class::Negligible,
            _ => return Err(bad("base_parameters[].class")),
        });
    }
    let residual = v["residual"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|c| {
                    let name = CHANNELS.iter().find(|&&n| Some(n) == c["channel"].as_str())?;
                    Some(ChannelStats {
                        name,
                        rms: c["rms"].as_f64().unwrap_or(f64::NAN),
                        normalized_rms: c["normalized_rms"].as_f64().unwrap_or(f64::NAN),
                        measured_std: c["measured_std"].as_f64().unwrap_or(f64::NAN),
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    Ok(Identification {
        method,
        base_names: names,
        base_columns: columns,
        base_values: values,
        relative_std: rel,
        classes,
        identified_percent: v["identified_percent"].as_f64().unwrap_or(f64::NAN),
        condition_number: v["condition_number"].as_f64().unwrap_or(f64::NAN),
        total_mass: v["total_mass"].as_f64(),
        residual,
        sigma2: v["sigma2"].as_f64().unwrap_or(f64::NAN),
        samples: v["samples"].as_u64().unwrap_or(0) as usize,
        standard: None,
        standard_names: Vec::new(),
        lambda: v["lambda"].as_f64(),
        unconstrained_base_values: None,
        warnings: Vec::new(),
    })
}
