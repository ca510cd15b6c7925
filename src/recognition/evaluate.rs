//! Recognition accuracy over labelled queries (the report's Tables 3–5).
//!
//! - **Leave-one-out** (Table 3): the database's own repetitions are the queries; each query's own repetition is
//!   removed from the candidates ([`Query::exclude`]), as the report did ("when we remove of the database the
//!   tested motion"). The removed repetition still took part in its motion's preprocessing (the mean length and,
//!   for the reference itself, the re-cut), a bias the report's protocol shares.
//! - **Crossed** (Tables 4–5): another subject's recordings against the database.
//!
//! As in the report, a query is compared with the motions of its own series only. A query is correct when the
//! recognised motion has the query's series and motion name.

use super::build::{ManifestEntry, read_entry};
use super::database::Database;
use super::recognize::{
    Matching, PreparedQueries, Query, Recognition, RecognizeOptions, database_blocks, prepare_queries,
    recognised_motions_elastic, score_elastic_grid, score_with,
};
use crate::compute::Backend;
use crate::{Error, Result};

/// A labelled query.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelledQuery {
    pub query: Query,
    pub series: String,
    pub motion: String,
    pub subject: String,
}

/// Reads the queries of a labelled manifest, in the database's channels. With `leave_one_out`, each entry must
/// be a repetition of the database (same series, motion and source path) and is excluded from its own
/// candidates.
pub fn labelled_queries(
    db: &Database,
    entries: &[ManifestEntry],
    lab_file: &str,
    leave_one_out: bool,
) -> Result<Vec<LabelledQuery>> {
    let threads = crate::compute::available_threads().min(entries.len().max(1));
    let chunk = entries.len().div_ceil(threads).max(1);
    let read: Vec<Result<LabelledQuery>> = std::thread::scope(|scope| {
        let handles: Vec<_> = entries
            .chunks(chunk)
            .map(|part| {
                scope.spawn(move || {
                    part.iter().map(|e| labelled_query(db, e, lab_file, leave_one_out)).collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("query reader thread panicked")).collect()
    });
    read.into_iter().collect()
}

fn labelled_query(db: &Database, e: &ManifestEntry, lab_file: &str, leave_one_out: bool) -> Result<LabelledQuery> {
    let (Some(series), Some(motion)) = (&e.series, &e.motion) else {
        return Err(Error::invalid(format!("manifest line {}", e.line), "a labelled query needs series and motion"));
    };
    let rec = read_entry(e, Some(db.channels()), lab_file)?;
    let exclude = if leave_one_out {
        let k = (0..db.n_motions())
            .find(|&k| db.motion(k).series == series && db.motion(k).motion == motion)
            .ok_or_else(|| {
                Error::invalid(
                    format!("manifest line {}", e.line),
                    format!("motion {motion} of series {series} is not in the database"),
                )
            })?;
        let r = db.motion(k).repetitions.iter().position(|r| r.source == e.path_text).ok_or_else(|| {
            Error::invalid(
                format!("manifest line {}", e.line),
                format!("{} is not a repetition of {motion} ({series}) in the database: leave-one-out needs the database's own manifest", e.path_text),
            )
        })?;
        Some((k, r))
    } else {
        None
    };
    Ok(LabelledQuery {
        query: Query { source: e.path_text.clone(), sample_rate_hz: rec.sample_rate()?, data: rec.data, exclude },
        series: series.clone(),
        motion: motion.clone(),
        subject: e.subject.clone(),
    })
}

/// One cell of an accuracy table.
#[derive(Clone, Debug, PartialEq)]
pub struct AccuracyCell {
    pub series: String,
    pub matching: Matching,
    pub eps: f32,
    pub correct: usize,
    pub total: usize,
}

impl AccuracyCell {
    /// Correct share, percent.
    pub fn percent(&self) -> f64 {
        100.0 * self.correct as f64 / self.total.max(1) as f64
    }
}

/// The answers for one (matching, ε) configuration.
#[derive(Clone, Debug)]
pub struct EvaluatedQuery {
    pub matching: Matching,
    pub eps: f32,
    pub index: usize,
    pub recognition: Recognition,
    pub correct: bool,
}

/// The queries grouped by series, in first-seen order, each group prepared against its series' motions when the
/// iteration reaches it (one series' prepared blocks in memory at a time): (series, indices into `queries`, the
/// prepared group). Shared by [`evaluate`] and [`accuracy`], with their input checks.
fn by_series<'q>(
    db: &'q Database,
    queries: &'q [LabelledQuery],
    eps: &[f32],
) -> Result<impl Iterator<Item = Result<(&'q str, Vec<usize>, PreparedQueries)>> + 'q> {
    if queries.is_empty() {
        return Err(Error::invalid("recognition evaluation", "no queries"));
    }
    if eps.is_empty() {
        return Err(Error::invalid("recognition evaluation", "no ε"));
    }
    let mut series: Vec<&str> = Vec::new();
    for q in queries {
        if !series.contains(&q.series.as_str()) {
            series.push(&q.series);
        }
    }
    Ok(series.into_iter().map(move |s| {
        let idx: Vec<usize> = (0..queries.len()).filter(|&i| queries[i].series == s).collect();
        let batch: Vec<Query> = idx.iter().map(|&i| queries[i].query.clone()).collect();
        let prepared = prepare_queries(db, &batch, Some(s))?;
        Ok((s, idx, prepared))
    }))
}

/// Accuracy per series for every ε and matching; queries are prepared once per series.
pub fn evaluate(
    db: &Database,
    backend: &Backend,
    queries: &[LabelledQuery],
    eps: &[f32],
    matchings: &[Matching],
    weights: Option<&[f64]>,
) -> Result<(Vec<AccuracyCell>, Vec<EvaluatedQuery>)> {
    // Uploaded once (GPU) for every series, ε and matching.
    let blocks = database_blocks(db, backend)?;
    let mut cells = Vec::new();
    let mut answers = Vec::new();
    for group in by_series(db, queries, eps)? {
        let (s, idx, prepared) = group?;
        for &matching in matchings {
            let options = RecognizeOptions { eps: eps[0], weights: weights.map(<[f64]>::to_vec), matching };
            // Elastic: every ε of the grid in one pass per motion (the same answers as one ε at a time).
            let per_eps: Vec<Vec<Recognition>> = match matching {
                Matching::Elastic { .. } => score_elastic_grid(db, &blocks, &prepared, &options, eps)?,
                Matching::Plain => eps
                    .iter()
                    .map(|&e| score_with(db, &blocks, &prepared, &RecognizeOptions { eps: e, ..options.clone() }))
                    .collect::<Result<_>>()?,
            };
            for (&e, recognitions) in eps.iter().zip(per_eps) {
                let mut correct = 0;
                for (&i, recognition) in idx.iter().zip(recognitions) {
                    let ok = recognition
                        .best()
                        .is_some_and(|b| b.series == queries[i].series && b.name == queries[i].motion);
                    correct += usize::from(ok);
                    answers.push(EvaluatedQuery { matching, eps: e, index: i, recognition, correct: ok });
                }
                cells.push(AccuracyCell { series: s.to_string(), matching, eps: e, correct, total: idx.len() });
            }
        }
    }
    Ok((cells, answers))
}

/// The accuracy cells of [`evaluate`] (the same cells in the same order, tested) without the answers: the
/// elastic matchings go through [`recognised_motions_elastic`], which skips the repetitions that cannot win.
/// What the leave-one-out tuning needs.
///
/// # Errors
/// As [`evaluate`].
pub fn accuracy(
    db: &Database,
    backend: &Backend,
    queries: &[LabelledQuery],
    eps: &[f32],
    matchings: &[Matching],
) -> Result<Vec<AccuracyCell>> {
    let blocks = database_blocks(db, backend)?;
    let mut cells = Vec::new();
    for group in by_series(db, queries, eps)? {
        let (s, idx, prepared) = group?;
        let is_right = |i: usize, motion: Option<usize>| {
            motion.is_some_and(|k| db.motion(k).series == queries[i].series && db.motion(k).motion == queries[i].motion)
        };
        for &matching in matchings {
            // Per ε: the recognised motion (database index) of every query of the series.
            let answers: Vec<Vec<Option<usize>>> = match matching {
                Matching::Elastic { band_fraction } => recognised_motions_elastic(db, &prepared, band_fraction, eps)?
                    .into_iter()
                    .map(|w| w.into_iter().map(|p| p.map(|p| prepared.motions[p])).collect())
                    .collect(),
                Matching::Plain => eps
                    .iter()
                    .map(|&e| {
                        let options = RecognizeOptions { eps: e, weights: None, matching };
                        Ok(score_with(db, &blocks, &prepared, &options)?
                            .iter()
                            .map(|r| r.best().map(|b| b.motion))
                            .collect())
                    })
                    .collect::<Result<_>>()?,
            };
            for (&e, motions) in eps.iter().zip(answers) {
                let correct = idx.iter().zip(motions).filter(|&(&i, m)| is_right(i, m)).count();
                cells.push(AccuracyCell { series: s.to_string(), matching, eps: e, correct, total: idx.len() });
            }
        }
    }
    Ok(cells)
}

/// A short label of a matching: `plain` or `elastic(0.05)`.
pub fn matching_label(m: Matching) -> String {
    match m {
        Matching::Plain => "plain".to_string(),
        Matching::Elastic { band_fraction } => format!("elastic({band_fraction})"),
    }
}
