//! ε and the elastic band chosen by the database itself (`dynid db tune`, `db build --tune`, `--eps auto`).
//!
//! ## What is chosen, and how
//! Every repetition of the database is recognised as a query against the rest (leave-one-out: the report's
//! Table 3 protocol — the query's own repetition is excluded from its candidates; queries are the raw
//! recordings of the build manifest, re-cut, resampled and normalised exactly as new recordings are), per
//! series, for every point of a grid of ε × matching ([`TuneGrid`]: ε ∈ {0.02, 0.05, 0.1, 0.2} × plain and
//! elastic band 0.05 by default). Each series gets the grid point of the highest leave-one-out accuracy; ties go
//! to the plain criterion before an elastic one (cheaper), then the narrower band, then the ε nearest the
//! report's 0.05. The choice for a query whose series is not given is the grid point of the highest accuracy
//! pooled over the series (each query still recognised within its own series: the pooled figure is the share
//! of correct answers over the whole database at one setting).
//!
//! ## The re-cut
//! The re-cut by cross-correlation (Algorithm 3) is a property of the whole database: its repetitions are
//! stored cut, and queries are prepared the same way. [`tune_database`] can try the re-cut too
//! (`db tune --recut-grid xcorr,none`): the database is rebuilt from its manifest with the other setting (the
//! same channels, rate and normalisation), tuned over the same grid, and the re-cut whose best pooled
//! leave-one-out accuracy is higher wins (ties: the database's own, which needs no rebuild); the file is then
//! rewritten with that re-cut's tensors and its tuning, and every re-cut tried is recorded (`recut_trials`). A
//! re-cut per series would need preprocessing per motion, which the format does not hold.
//!
//! ## Assumptions
//! The database's own repetitions stand for the recordings it will be asked about: a database of one subject
//! tunes for that subject's way of moving, and cross-subject accuracy is usually lower (docs/recognition.md: S2/S3 against
//! S1). The choice is stored in the database's metadata (`tuning`, [`Tuning::to_json`]) and reported with every
//! answer that uses it.

use super::build::{BuildOptions, ManifestEntry, build_database};
use super::database::Database;
use super::evaluate::{AccuracyCell, LabelledQuery, accuracy, labelled_queries, matching_label};
use super::preprocess::PreprocessOptions;
use super::recognize::{Matching, database_preprocessing};
use crate::compute::Backend;
use crate::{Error, Result};
use serde_json::{Value, json};
use std::path::Path;

/// The grid searched: every ε with every band fraction (0 = the plain criterion).
#[derive(Clone, Debug, PartialEq)]
pub struct TuneGrid {
    pub eps: Vec<f32>,
    pub band_fractions: Vec<f64>,
}

impl Default for TuneGrid {
    fn default() -> Self {
        TuneGrid { eps: vec![0.02, 0.05, 0.1, 0.2], band_fractions: vec![0.0, 0.05] }
    }
}

/// One grid point's leave-one-out result.
#[derive(Clone, Debug, PartialEq)]
pub struct TunedChoice {
    pub eps: f32,
    pub matching: Matching,
    pub correct: usize,
    pub total: usize,
}

impl TunedChoice {
    pub fn percent(&self) -> f64 {
        100.0 * self.correct as f64 / self.total.max(1) as f64
    }

    fn to_json(&self) -> Value {
        json!({
            "eps": self.eps,
            "matching": matching_label(self.matching),
            "band_fraction": band(self.matching),
            "correct": self.correct,
            "total": self.total,
            "percent": self.percent(),
        })
    }

    fn from_json(v: &Value, what: &str) -> Result<Self> {
        let bad = |m: &str| Error::invalid(format!("database metadata: tuning {what}"), m.to_string());
        let eps = v["eps"].as_f64().ok_or_else(|| bad("no eps"))? as f32;
        let b = v["band_fraction"].as_f64().ok_or_else(|| bad("no band_fraction"))?;
        if !(eps > 0.0 && eps.is_finite() && (0.0..1.0).contains(&b)) {
            return Err(bad(&format!("eps {eps} or band fraction {b} out of range")));
        }
        Ok(TunedChoice {
            eps,
            matching: if b == 0.0 { Matching::Plain } else { Matching::Elastic { band_fraction: b } },
            correct: v["correct"].as_u64().unwrap_or(0) as usize,
            total: v["total"].as_u64().unwrap_or(0) as usize,
        })
    }
}

fn band(m: Matching) -> f64 {
    match m {
        Matching::Plain => 0.0,
        Matching::Elastic { band_fraction } => band_fraction,
    }
}

/// The database's tuning: the choice per series and pooled, and every grid point's accuracy.
#[derive(Clone, Debug, PartialEq)]
pub struct Tuning {
    pub grid: TuneGrid,
    /// (series, choice), in the database's series order.
    pub series: Vec<(String, TunedChoice)>,
    /// The choice for a query of unknown series.
    pub pooled: TunedChoice,
    /// Every cell of the search, per series.
    pub cells: Vec<AccuracyCell>,
    /// The re-cuts tried by [`tune_database`] with their best pooled point, when more than one was (empty
    /// otherwise); the database holds the winner's.
    pub recut_trials: Vec<(String, TunedChoice)>,
    /// The re-cut chosen among `recut_trials` (the one the database now holds); `None` when only one was tried.
    pub recut: Option<String>,
}

impl Tuning {
    /// The choice for `series` (the pooled one for `None`).
    ///
    /// # Errors
    /// A series the tuning does not know.
    pub fn choice(&self, series: Option<&str>) -> Result<&TunedChoice> {
        match series {
            None => Ok(&self.pooled),
            Some(s) => self.series.iter().find(|(n, _)| n == s).map(|(_, c)| c).ok_or_else(|| {
                Error::invalid(
                    "--eps auto",
                    format!(
                        "series {s} was not tuned (tuned: {})",
                        self.series.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>().join(", ")
                    ),
                )
            }),
        }
    }

    /// The metadata document stored under `tuning`.
    pub fn to_json(&self) -> Value {
        json!({
            "protocol": "leave-one-out over the database's own repetitions (raw recordings of the build manifest)",
            "grid": { "eps": self.grid.eps, "band_fractions": self.grid.band_fractions },
            "series": self.series.iter().map(|(s, c)| (s.clone(), c.to_json())).collect::<serde_json::Map<_, _>>(),
            "pooled": self.pooled.to_json(),
            "cells": self.cells.iter().map(|c| json!({
                "series": c.series, "eps": c.eps, "band_fraction": band(c.matching),
                "correct": c.correct, "total": c.total,
            })).collect::<Vec<_>>(),
            "recut": self.recut,
            "recut_trials": self.recut_trials.iter().map(|(r, c)| json!({ "recut": r, "pooled": c.to_json() }))
                .collect::<Vec<_>>(),
        })
    }

    /// The tuning stored in a database's metadata, if any.
    ///
    /// # Errors
    /// A `tuning` document without its choices, or with values out of range.
    pub fn from_database(db: &Database) -> Result<Option<Tuning>> {
        let t = &db.metadata()["tuning"];
        if t.is_null() {
            return Ok(None);
        }
        let list = |v: &Value| v.as_array().map(|a| a.iter().filter_map(Value::as_f64).collect::<Vec<_>>());
        let grid = TuneGrid {
            eps: list(&t["grid"]["eps"]).unwrap_or_default().into_iter().map(|e| e as f32).collect(),
            band_fractions: list(&t["grid"]["band_fractions"]).unwrap_or_default(),
        };
        let series = t["series"]
            .as_object()
            .ok_or_else(|| Error::invalid("database metadata: tuning", "no per-series choices"))?
            .iter()
            .map(|(s, v)| Ok((s.clone(), TunedChoice::from_json(v, &format!("series {s}"))?)))
            .collect::<Result<Vec<_>>>()?;
        let pooled = TunedChoice::from_json(&t["pooled"], "pooled")?;
        let cells = t["cells"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|c| {
                        let b = c["band_fraction"].as_f64()?;
                        Some(AccuracyCell {
                            series: c["series"].as_str()?.to_string(),
                            matching: if b == 0.0 { Matching::Plain } else { Matching::Elastic { band_fraction: b } },
                            eps: c["eps"].as_f64()? as f32,
                            correct: c["correct"].as_u64()? as usize,
                            total: c["total"].as_u64()? as usize,
                        })
                    })
                    .collect()
            })
            .unwrap_or_default();
        let recut_trials = match t["recut_trials"].as_array() {
            None => Vec::new(),
            Some(a) => a
                .iter()
                .map(|v| {
                    let r = v["recut"].as_str().ok_or_else(|| {
                        Error::invalid("database metadata: tuning recut_trials", "an entry without its `recut`")
                    })?;
                    Ok((r.to_string(), TunedChoice::from_json(&v["pooled"], &format!("recut trial {r}"))?))
                })
                .collect::<Result<Vec<_>>>()?,
        };
        let recut = t["recut"].as_str().map(str::to_string);
        Ok(Some(Tuning { grid, series, pooled, cells, recut_trials, recut }))
    }
}

/// The better of two grid points at equal accuracy (module docs): plain first, then the narrower band, then
/// the ε nearest 0.05.
fn preferred(a: &TunedChoice, b: &TunedChoice) -> bool {
    let key = |c: &TunedChoice| (band(c.matching), (f64::from(c.eps) - 0.05).abs());
    let (ka, kb) = (key(a), key(b));
    ka.0 < kb.0 || (ka.0 == kb.0 && ka.1 < kb.1)
}

fn best(choices: impl Iterator<Item = TunedChoice>) -> Option<TunedChoice> {
    let mut out: Option<TunedChoice> = None;
    for c in choices {
        out = match out {
            None => Some(c),
            Some(o) => {
                // Compare accuracies exactly (integer cross-multiplication).
                let (x, y) = (c.correct * o.total.max(1), o.correct * c.total.max(1));
                if x > y || (x == y && preferred(&c, &o)) { Some(c) } else { Some(o) }
            }
        };
    }
    out
}

/// Leave-one-out search of `grid` over `queries` (the database's own repetitions, each excluding itself: see
/// [`super::evaluate::labelled_queries`] with `leave_one_out`).
///
/// # Errors
/// An empty grid, a non-positive ε or a band outside [0, 1); queries that do not exclude themselves (not
/// leave-one-out); those of [`super::evaluate::evaluate`].
pub fn tune(db: &Database, backend: &Backend, queries: &[LabelledQuery], grid: &TuneGrid) -> Result<Tuning> {
    if grid.eps.is_empty() || grid.band_fractions.is_empty() {
        return Err(Error::invalid("tuning grid", "needs at least one ε and one band fraction"));
    }
    if let Some(e) = grid.eps.iter().find(|e| !(**e > 0.0 && e.is_finite())) {
        return Err(Error::invalid("tuning grid", format!("ε must be > 0, found {e}")));
    }
    if let Some(b) = grid.band_fractions.iter().find(|b| !(0.0..1.0).contains(*b)) {
        return Err(Error::invalid("tuning grid", format!("band fractions must be in [0, 1), found {b}")));
    }
    if let Some(q) = queries.iter().find(|q| q.query.exclude.is_none()) {
        return Err(Error::invalid(
            "tuning",
            format!("query {} does not exclude its own repetition: tuning needs leave-one-out queries", q.query.source),
        ));
    }
    let matchings: Vec<Matching> = grid
        .band_fractions
        .iter()
        .map(|&b| if b == 0.0 { Matching::Plain } else { Matching::Elastic { band_fraction: b } })
        .collect();
    let cells = accuracy(db, backend, queries, &grid.eps, &matchings)?;
    let mut names: Vec<String> = Vec::new();
    for m in db.motions() {
        if !names.contains(&m.series.to_string()) && cells.iter().any(|c| c.series == m.series) {
            names.push(m.series.to_string());
        }
    }
    let point = |c: &AccuracyCell| TunedChoice { eps: c.eps, matching: c.matching, correct: c.correct, total: c.total };
    let series = names
        .iter()
        .map(|s| {
            let choice = best(cells.iter().filter(|c| &c.series == s).map(point)).expect("the series has cells");
            (s.clone(), choice)
        })
        .collect();
    let pooled = best(grid.eps.iter().flat_map(|&e| {
        let cells = &cells;
        matchings.iter().map(move |&m| {
            let at: Vec<&AccuracyCell> = cells.iter().filter(|c| c.eps == e && c.matching == m).collect();
            TunedChoice {
                eps: e,
                matching: m,
                correct: at.iter().map(|c| c.correct).sum(),
                total: at.iter().map(|c| c.total).sum(),
            }
        })
    }))
    .expect("the grid is not empty");
    Ok(Tuning { grid: grid.clone(), series, pooled, cells, recut_trials: Vec::new(), recut: None })
}

/// Tunes the database at `path` on the recordings of its build manifest `entries` (leave-one-out, [`tune`])
/// and stores the tuning in its metadata, rewriting the file atomically. `recuts` lists the re-cuts to try
/// (`"xcorr"`, `"none"`; empty: the database's own only — tensors untouched); when another re-cut wins (see the
/// module docs) the file is rewritten with the tensors of a rebuild with that re-cut. `lab_file` is the file read
/// in a synthetic-lab directory entry.
///
/// # Errors
/// An unknown re-cut name; those of [`tune`], of reading the manifest's recordings and of the rebuild; the
/// write's.
pub fn tune_database(
    path: &Path,
    entries: &[ManifestEntry],
    lab_file: &str,
    backend: &Backend,
    grid: &TuneGrid,
    recuts: &[String],
) -> Result<Tuning> {
    let db = Database::open(path)?;
    let own_options = database_preprocessing(&db)?;
    let name = |recut: bool| if recut { "xcorr" } else { "none" }.to_string();
    let own = name(own_options.recut);
    let mut tried: Vec<String> = Vec::new();
    for r in recuts {
        if r != "xcorr" && r != "none" {
            return Err(Error::invalid("tuning: re-cut", format!("`{r}`: expected xcorr or none")));
        }
        if !tried.contains(r) {
            tried.push(r.clone());
        }
    }
    if tried.is_empty() {
        tried.push(own.clone());
    }
    // The database's own re-cut first, so that ties keep it.
    tried.sort_by_key(|r| *r != own);
    let tune_one = |db: &Database| -> Result<Tuning> {
        let queries = labelled_queries(db, entries, lab_file, true)?;
        tune(db, backend, &queries, grid)
    };
    // A rebuilt database lives beside the file until it is chosen or dropped.
    struct Scratch(std::path::PathBuf);
    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }
    let mut best: Option<(String, Tuning, Option<Database>, Scratch)> = None;
    let mut trials = Vec::new();
    for r in &tried {
        let (tuning, rebuilt, scratch) = if *r == own {
            (tune_one(&db)?, None, Scratch(std::path::PathBuf::new()))
        } else {
            let options = BuildOptions {
                channels: Some(db.channels().to_vec()),
                lab_file: lab_file.to_string(),
                sample_rate_hz: Some(db.sample_rate_hz()),
                preprocess: PreprocessOptions { recut: r == "xcorr", ..own_options.clone() },
            };
            let mut builder = build_database(entries, path, &options, &|_, _| {})?;
            if let Some(m) = db.model() {
                builder.model(m.name.clone(), m.fingerprint.clone());
            }
            let mut scratch_name = path.as_os_str().to_owned();
            scratch_name.push(format!(".recut-{r}.tmp"));
            let scratch = Scratch(scratch_name.into());
            builder.write(&scratch.0)?;
            let rebuilt = Database::open(&scratch.0)?;
            (tune_one(&rebuilt)?, Some(rebuilt), scratch)
        };
        trials.push((r.clone(), tuning.pooled.clone()));
        let better = best.as_ref().is_none_or(|(_, b, _, _)| {
            tuning.pooled.correct * b.pooled.total.max(1) > b.pooled.correct * tuning.pooled.total.max(1)
        });
        if better {
            best = Some((r.clone(), tuning, rebuilt, scratch));
        }
    }
    let (chosen, mut tuning, rebuilt, _scratch) = best.expect("at least one re-cut was tried");
    if trials.len() > 1 {
        tuning.recut_trials = trials;
        tuning.recut = Some(chosen);
    }
    rebuilt.as_ref().unwrap_or(&db).write_with_metadata("tuning", tuning.to_json(), path)?;
    Ok(tuning)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(eps: f32, b: f64, correct: usize, total: usize) -> TunedChoice {
        let matching = if b == 0.0 { Matching::Plain } else { Matching::Elastic { band_fraction: b } };
        TunedChoice { eps, matching, correct, total }
    }

    #[test]
    fn the_best_point_wins_and_ties_go_to_plain_then_the_reports_eps() {
        let got = best([c(0.2, 0.0, 8, 10), c(0.1, 0.05, 9, 10), c(0.05, 0.0, 7, 10)].into_iter()).unwrap();
        assert_eq!((got.eps, got.matching), (0.1, Matching::Elastic { band_fraction: 0.05 }));
        let got = best([c(0.1, 0.05, 9, 10), c(0.2, 0.0, 9, 10), c(0.02, 0.0, 9, 10)].into_iter()).unwrap();
        assert_eq!((got.eps, got.matching), (0.02, Matching::Plain), "plain first, then ε nearest 0.05");
        let got = best([c(0.1, 0.0, 9, 10), c(0.05, 0.0, 9, 10)].into_iter()).unwrap();
        assert_eq!(got.eps, 0.05);
    }

    #[test]
    fn choices_round_trip_through_json() {
        let x = c(0.1, 0.05, 9, 10);
        assert_eq!(TunedChoice::from_json(&x.to_json(), "t").unwrap(), x);
        let bad = json!({ "eps": -1.0, "band_fraction": 0.0 });
        assert!(TunedChoice::from_json(&bad, "t").unwrap_err().to_string().contains("out of range"));
    }
}
