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
//! | `parameters.svg/png` | the base parameters, |value| ± σ and relative σ coloured by class (Figure 21) |
//! | `wrench.svg/png` | the reconstructed against the measured wrench, N and N·m against s (Figure 22) |
//! | `joints.svg/png` | joint angles in degrees against s, optionally over the truth (Figures 28–29) |
//! | `index.html` | the plots (relative links to the SVGs), the ranking and the parameters; no JavaScript |
//!
//! Every file is written to a staging folder inside the directory first and renamed into place once all of them
//! exist (`index.html` last), so a failed or killed run leaves the directory as it was, never a half-written file.
//! Each plot can also be drawn alone ([`plot_criteria`], [`plot_closest`], [`plot_parameters`], [`plot_wrench`],
//! [`plot_joints`]), writing `stem.svg` and `stem.png` atomically.
//!
//! Text in the PNGs is drawn with the bundled DejaVu Sans (`assets/fonts`), so no system font is needed.

mod plots;

use crate::dynamics::identify::Identification;
use crate::io::csv::WrenchSeries;
use crate::recognition::database::Database;
use crate::recognition::recognize::{MotionScore, PreparedQueries, Recognition};
use crate::{Error, Result};
use plots::{ClosestFigure, CriteriaFigure, JointsFigure, ParametersFigure, WrenchFigure};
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

/// The measured wrench and the one reconstructed from the identified parameters (Figure 22), same times.
#[derive(Clone, Copy, Debug)]
pub struct WrenchComparison<'a> {
    pub measured: &'a WrenchSeries,
    pub reconstructed: &'a WrenchSeries,
}

impl WrenchComparison<'_> {
    fn check(&self) -> Result<()> {
        for (what, w) in [("measured", self.measured), ("reconstructed", self.reconstructed)] {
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

fn finite(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// The `results.json` of a report: format `dynid-report` version 1, the query, the recognised motion, the ranking
/// (every repetition's criterion, `null` where excluded) and, when present, the identification's base parameters
/// and residuals.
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

const CAPTIONS: [(&str, &str); 5] = [
    ("criteria", "Criterion of every repetition of every candidate motion (report Figures 16–19)"),
    ("closest", "The prepared query over the closest repetition (report Figure 20)"),
    ("parameters", "Identified base parameters and their classes (report Figure 21)"),
    ("wrench", "Reconstructed against measured wrench (report Figure 22)"),
    ("joints", "Joint angles over time (report Figures 28–29)"),
];

fn index_html(input: &RecognitionReport, plots: &[String]) -> String {
    let r = input.recognition;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>dynid report: {q}</title>\n\
         <style>body{{font-family:sans-serif;max-width:1060px;margin:2em auto;padding:0 1em}}\
         table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:3px 8px;text-align:right}}\
         th{{background:#eee}}td.l,th.l{{text-align:left}}tr.best{{background:#fde2e2}}img{{width:100%;border:1px solid #ddd}}\
         figure{{margin:1.5em 0}}</style>\n</head>\n<body>\n<h1>dynid report</h1>\n<p>Query: <code>{q}</code></p>\n",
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
    if let Some(id) = input.identification {
        let _ = writeln!(
            h,
            "<h2>Identified base parameters</h2>\n<p>Method {}, {} samples, {:.1} % of the base parameters with σ ≤ 10 %, \
             condition number {}{}.</p>",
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
    for stem in plots {
        let caption = CAPTIONS.iter().find(|(s, _)| s == stem).map_or(stem.as_str(), |c| c.1);
        let _ = writeln!(
            h,
            "<figure id=\"{stem}\"><a href=\"{stem}.svg\"><img src=\"{stem}.svg\" alt=\"{caption}\"></a>\
             <figcaption>{caption} — <a href=\"{stem}.svg\">SVG</a>, <a href=\"{stem}.png\">PNG</a></figcaption></figure>"
        );
    }
    h.push_str("<p>Data: <a href=\"results.json\">results.json</a>, <a href=\"criteria.csv\">criteria.csv</a>");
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
    // Check everything before writing anything.
    let criteria = CriteriaFigure { recognition: input.recognition };
    criteria.check()?;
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
        let json = serde_json::to_string_pretty(&results_json(input))
            .map_err(|e| Error::invalid("report: results.json", e.to_string()))?;
        let mut texts = vec![("results.json", json), ("criteria.csv", criteria_csv(input.recognition))];
        if let Some(id) = input.identification {
            texts.push(("parameters.csv", parameters_csv(id)));
        }
        texts.push(("index.html", index_html(input, &plot_names)));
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
