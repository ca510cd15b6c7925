//! Motion recognition (report 3.1.1, Algorithm 1, as intended): a query's force-plate recording is compared with
//! every repetition of every motion of a [`Database`], and the motion whose best repetition scores highest is
//! the recognised one.
//!
//! # The algorithm
//!
//! The report's pseudo-code nests the "maximum over repetitions" and "maximum over motions" steps inside the
//! loop over repetitions, where they would run before all criteria exist. What it means, and what is
//! implemented:
//!
//! 1. for every motion `i` of the database: prepare the query as the repetitions were prepared (re-cut by
//!    cross-correlation against the motion's raw reference repetition, resampled by FFT to the motion's length,
//!    each channel divided by its maximum |value|; [`prepare_query`]); a query recorded at another rate is first
//!    resampled to the reference's rate;
//! 2. for every repetition `j` of motion `i` and every channel `c`: `c_ij,c = 100 · #{s : |Q_c(s) − R_ij,c(s)| <
//!    ε} / length_i` (the [`compute::criteria_counts`] kernel, on the chosen [`Backend`]);
//! 3. `c_ij` = the mean of `c_ij,c` over channels (or a weighted mean: the report found Fz dominant);
//! 4. `m_i = max_j c_ij` (the best repetition of motion `i`); the recognised motion is `argmax_i m_i`. Ties go to
//!    the lower index, for repetitions and for motions. With the plain mean, `c_ij = 100 · Σ_c n_ij,c / (channels
//!    · length_i)` and the best repetition is the highest integer total `Σ_c n_ij,c`, found by
//!    [`compute::CriteriaBlocks::best_repetitions`] (on a GPU backend, on the device); weighted means are reduced
//!    on the host from all counts.
//!
//! [`Matching::Elastic`] replaces step 2 by its time-warped version (see [`super::elastic`]).
//!
//! Queries are prepared once ([`prepare_queries`]) and can then be scored at several ε ([`score`]); all queries
//! of a batch are scored against one motion's block in a single kernel call, so the database is streamed once
//! per batch.

use super::database::Database;
use super::preprocess::{Prepared, PreprocessOptions, convert_rate, prepare_query};
use crate::compute::{self, Backend};
use crate::{Error, Result};
use nalgebra::DMatrix;

/// One recording to recognise.
#[derive(Clone, Debug, PartialEq)]
pub struct Query {
    /// Where it came from (a file name); used in errors and reports.
    pub source: String,
    /// `samples × channels`, in the database's channel order.
    pub data: DMatrix<f64>,
    /// Samples per second.
    pub sample_rate_hz: f64,
    /// A repetition of the database that must not be a candidate for this query, `(motion, repetition)`:
    /// leave-one-out evaluation of a database's own recordings.
    pub exclude: Option<(usize, usize)>,
}

/// How a prepared query is compared with a repetition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Matching {
    /// The report's criterion: sample `s` of the query against sample `s` of the repetition.
    Plain,
    /// The same ε-matching with time warping inside a band of `±band_fraction · length` samples (the
    /// longest common subsequence of Vlachos et al. 2002); `band_fraction = 0` is [`Matching::Plain`]. Runs on
    /// the backend ([`compute::elastic::elastic_counts`]: on a GPU, `shaders/elastic.wgsl`).
    Elastic { band_fraction: f64 },
}

/// Options of [`score`] and [`recognize`].
#[derive(Clone, Debug, PartialEq)]
pub struct RecognizeOptions {
    /// The threshold on |query − repetition| of normalised samples (the report's ε; 0.05 by default).
    pub eps: f32,
    /// Channel weights of the mean (step 3); `None` is the plain mean.
    pub weights: Option<Vec<f64>>,
    /// Plain or elastic matching.
    pub matching: Matching,
}

impl Default for RecognizeOptions {
    fn default() -> Self {
        RecognizeOptions { eps: 0.05, weights: None, matching: Matching::Plain }
    }
}

/// The queries of a batch prepared against the candidate motions (re-cut, resampled, normalised).
#[derive(Clone, Debug)]
pub struct PreparedQueries {
    /// Database indices of the candidate motions.
    pub motions: Vec<usize>,
    /// Per candidate motion: `[query][channel][sample]` f32, `n_queries × n_channels × length`.
    pub blocks: Vec<Vec<f32>>,
    /// Per candidate motion, per query: where the query was cut, seconds from its first sample (start, end).
    pub windows_s: Vec<Vec<(f64, f64)>>,
    /// Per query: the excluded repetition.
    pub excludes: Vec<Option<(usize, usize)>>,
    /// Per query: its source.
    pub sources: Vec<String>,
}

/// The score of one motion for one query.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionScore {
    /// Database index of the motion.
    pub motion: usize,
    /// Its series and name.
    pub series: String,
    pub name: String,
    /// Index (in the database block) of its best repetition.
    pub best_repetition: usize,
    /// That repetition's criterion, percent.
    pub criterion: f64,
    /// Every repetition's criterion, percent; `NaN` for an excluded repetition.
    pub per_repetition: Vec<f64>,
    /// The part of the query compared with this motion, seconds from the query's first sample.
    pub query_window_s: (f64, f64),
}

/// The answer for one query: every candidate motion, best first.
#[derive(Clone, Debug, PartialEq)]
pub struct Recognition {
    /// The query's source.
    pub query: String,
    /// Candidate motions sorted by decreasing criterion (ties: lower motion index first). Motions with no
    /// candidate repetition left (a one-repetition motion whose repetition is excluded) are omitted.
    pub ranking: Vec<MotionScore>,
}

impl Recognition {
    /// The recognised motion (the first of the ranking), or `None` when no motion had a candidate.
    pub fn best(&self) -> Option<&MotionScore> {
        self.ranking.first()
    }
}

/// The preprocessing options a database was built with.
pub fn database_preprocessing(db: &Database) -> Result<PreprocessOptions> {
    PreprocessOptions::from_json(db.preprocessing(), &format!("motion database {}", db.path().display()))
}

/// Prepares `queries` against the motions of `db` (all of them, or those of `series`).
///
/// # Errors
/// [`Error::InvalidInput`] for an empty batch, an unknown series, a database without reference recordings, a
/// query with non-finite values or too few samples; [`Error::Shape`] for a query whose channel count differs
/// from the database's. Every message names the query's source.
pub fn prepare_queries(db: &Database, queries: &[Query], series: Option<&str>) -> Result<PreparedQueries> {
    if queries.is_empty() {
        return Err(Error::invalid("recognition", "no queries"));
    }
    let nch = db.channels().len();
    for q in queries {
        if q.data.ncols() != nch {
            return Err(Error::shape(
                format!("query {}: channels (the database has {})", q.source, db.channels().join(", ")),
                nch,
                q.data.ncols(),
            ));
        }
        if q.data.nrows() < 2 {
            return Err(Error::invalid(format!("query {}", q.source), "needs at least two samples"));
        }
        if let Some(i) = q.data.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                format!("query {}", q.source),
                format!("sample {} of channel {} is not finite", i % q.data.nrows(), db.channels()[i / q.data.nrows()]),
            ));
        }
        if !(q.sample_rate_hz > 0.0 && q.sample_rate_hz.is_finite()) {
            return Err(Error::invalid(format!("query {}", q.source), "the sample rate must be finite and > 0"));
        }
    }
    let options = database_preprocessing(db)?;
    let motions: Vec<usize> =
        (0..db.n_motions()).filter(|&k| series.is_none_or(|s| db.motion(k).series == s)).collect();
    if motions.is_empty() {
        let mut known: Vec<&str> = db.motions().map(|m| m.series).collect();
        known.dedup();
        return Err(Error::invalid(
            "recognition: series",
            format!("`{}` is not in the database (series: {})", series.unwrap_or(""), known.join(", ")),
        ));
    }
    let threads = crate::compute::available_threads();
    let mut blocks = Vec::with_capacity(motions.len());
    let mut windows_s = Vec::with_capacity(motions.len());
    for &k in &motions {
        let m = db.motion(k);
        let reference = m.reference.ok_or_else(|| {
            Error::invalid(
                format!("motion database {}", db.path().display()),
                format!(
                    "motion {} ({}) stores no reference recording, so queries cannot be re-cut; rebuild the database \
                     with `dynid db build`",
                    m.motion, m.series
                ),
            )
        })?;
        let ref_matrix = reference.to_matrix();
        let (len, fs) = (m.length, reference.sample_rate_hz);
        let prepare_one = |q: &Query| -> Result<(Prepared, f64)> {
            let data = convert_rate(&q.data, q.sample_rate_hz, fs)?;
            let p = prepare_query(&data, &ref_matrix, len, &options).map_err(|e| match e {
                Error::InvalidInput { what, message } => Error::InvalidInput {
                    what: format!("query {} against motion {}: {what}", q.source, m.motion),
                    message,
                },
                other => other,
            })?;
            Ok((p, fs))
        };
        let chunk = queries.len().div_ceil(threads);
        let prepared: Vec<Result<(Prepared, f64)>> = std::thread::scope(|scope| {
            let handles: Vec<_> = queries
                .chunks(chunk)
                .map(|c| scope.spawn(move || c.iter().map(prepare_one).collect::<Vec<_>>()))
                .collect();
            handles.into_iter().flat_map(|h| h.join().expect("query preparation thread panicked")).collect()
        });
        let mut block = vec![0f32; queries.len() * nch * len];
        let mut windows = Vec::with_capacity(queries.len());
        for (qi, p) in prepared.into_iter().enumerate() {
            let (p, fs) = p?;
            let dst = &mut block[qi * nch * len..(qi + 1) * nch * len];
            for c in 0..nch {
                for s in 0..len {
                    dst[c * len + s] = p.data[(s, c)] as f32;
                }
            }
            windows.push((p.recut.start as f64 / fs, p.recut.end as f64 / fs));
        }
        blocks.push(block);
        windows_s.push(windows);
    }
    Ok(PreparedQueries {
        motions,
        blocks,
        windows_s,
        excludes: queries.iter().map(|q| q.exclude).collect(),
        sources: queries.iter().map(|q| q.source.clone()).collect(),
    })
}

/// Every motion block of `db` made ready for the criteria kernel on `backend` (on the GPU: uploaded once and
/// kept resident while the value lives; see [`compute::CriteriaBlocks`]).
pub fn database_blocks<'a>(db: &'a Database, backend: &Backend) -> Result<compute::CriteriaBlocks<'a>> {
    compute::CriteriaBlocks::new(
        backend,
        db.channels().len(),
        db.motions().map(|m| (m.data, m.n_repetitions, m.length)).collect(),
    )
}

/// Scores prepared queries against their candidate motions: one [`Recognition`] per query, in order. Uploads
/// the database to a GPU backend for this call; [`score_with`] reuses [`database_blocks`] across calls.
///
/// # Errors
/// Those of [`compute::motion_criteria`] (ε, weights, the backend).
pub fn score(
    db: &Database,
    backend: &Backend,
    prepared: &PreparedQueries,
    options: &RecognizeOptions,
) -> Result<Vec<Recognition>> {
    let blocks = database_blocks(db, backend)?;
    score_with(db, &blocks, prepared, options)
}

/// [`score`] with the database's blocks already prepared by [`database_blocks`] (both matchings run on their
/// backend).
pub fn score_with(
    db: &Database,
    blocks: &compute::CriteriaBlocks,
    prepared: &PreparedQueries,
    options: &RecognizeOptions,
) -> Result<Vec<Recognition>> {
    score_counted(db, blocks, prepared, options, None)
}

/// The band δ in samples of an elastic matching on a motion of `length` samples.
fn elastic_band(band_fraction: f64, length: usize) -> Result<usize> {
    if !(0.0..=1.0).contains(&band_fraction) {
        return Err(Error::invalid(
            "recognition: elastic band",
            format!("{band_fraction} must lie in [0, 1] (a fraction of the motion's length)"),
        ));
    }
    Ok((band_fraction * length as f64).round() as usize)
}

/// [`score_with`] for an elastic matching at every ε of `eps` (one answer list per ε, in its order), each equal
/// to [`score_with`] at that ε: the counts of all thresholds are computed in one pass per motion
/// ([`compute::elastic::elastic_counts`]), which is what makes a grid search over ε affordable.
///
/// # Errors
/// As [`score_with`]; `options.matching` must be elastic.
pub fn score_elastic_grid(
    db: &Database,
    blocks: &compute::CriteriaBlocks,
    prepared: &PreparedQueries,
    options: &RecognizeOptions,
    eps: &[f32],
) -> Result<Vec<Vec<Recognition>>> {
    let Matching::Elastic { band_fraction } = options.matching else {
        return Err(Error::invalid("recognition: elastic grid", "needs an elastic matching"));
    };
    if blocks.len() != db.n_motions() {
        return Err(Error::shape("recognition: prepared blocks", db.n_motions(), blocks.len()));
    }
    let nq = prepared.sources.len();
    // [motion][ε] → counts `[query][rep][channel]`.
    let mut per_motion: Vec<Vec<Vec<u32>>> = Vec::with_capacity(prepared.motions.len());
    for (i, &k) in prepared.motions.iter().enumerate() {
        let m = db.motion(k);
        let band = elastic_band(band_fraction, m.length)?;
        per_motion.push(blocks.elastic_counts(k, &prepared.blocks[i], nq, eps, band)?);
    }
    let mut out = Vec::with_capacity(eps.len());
    for (e, &eps_e) in eps.iter().enumerate() {
        let counts: Vec<&[u32]> = per_motion.iter().map(|tables| tables[e].as_slice()).collect();
        let at = RecognizeOptions { eps: eps_e, ..options.clone() };
        out.push(score_counted(db, blocks, prepared, &at, Some(&counts))?);
    }
    Ok(out)
}

/// The motion each query is recognised as under an elastic matching, at every ε of `eps`, without computing
/// the criteria of repetitions that cannot win: `[ε][query]` → the position in `prepared.motions` of the motion
/// that [`score_with`] ranks first at that ε (ties: the lower position), `None` when no candidate is left.
/// Exactly [`score_with`]'s answer (tested against it); what the leave-one-out tuning ([`super::tune`]) needs.
///
/// A repetition's elastic total lies between its plain total (the diagonal is one of the matchings inside the
/// band) and the sum over channels of [`compute::elastic::lcss_row_bound`]. The best plain total starts the bar;
/// repetitions are visited by decreasing plain total, channel by channel, and one is dropped at a threshold as
/// soon as what it has counted plus the bounds of its remaining channels falls below the best criterion found
/// (then it can neither win nor tie). On the 702-repetition lab database this skips about half of the channel
/// pairs (docs/recognition.md).
///
/// # Errors
/// As [`score_with`] for ε, the band and the prepared queries.
pub fn recognised_motions_elastic(
    db: &Database,
    prepared: &PreparedQueries,
    band_fraction: f64,
    eps: &[f32],
) -> Result<Vec<Vec<Option<usize>>>> {
    use crate::compute::elastic::{LcssScratch, lcss_bits_multi, lcss_row_bound, window_envelope};
    if eps.is_empty() {
        return Err(Error::invalid("recognition: elastic", "needs at least one ε"));
    }
    let nch = db.channels().len();
    let nq = prepared.sources.len();
    let ne = eps.len();
    // Per candidate motion: its band and the envelopes of every repetition's channels, `[rep · nch + c]`.
    struct Candidate<'a> {
        position: usize,
        len: usize,
        band: usize,
        reps: usize,
        data: &'a [f32],
        queries: &'a [f32],
        envelopes: Vec<(Vec<f32>, Vec<f32>)>,
        motion: usize,
    }
    let mut candidates = Vec::with_capacity(prepared.motions.len());
    for (i, &k) in prepared.motions.iter().enumerate() {
        let m = db.motion(k);
        let band = elastic_band(band_fraction, m.length)?;
        for &e in eps {
            compute::check_criteria_inputs(m.data, m.n_repetitions, &prepared.blocks[i], nq, nch, m.length, e)?;
        }
        let envelopes = (0..m.n_repetitions * nch)
            .map(|rc| window_envelope(&m.data[rc * m.length..(rc + 1) * m.length], band))
            .collect();
        candidates.push(Candidate {
            position: i,
            len: m.length,
            band,
            reps: m.n_repetitions,
            data: m.data,
            queries: &prepared.blocks[i],
            envelopes,
            motion: k,
        });
    }
    let answer = |q: usize, scratch: &mut LcssScratch| -> Vec<Option<usize>> {
        // Every candidate repetition: (candidate, rep, plain totals per ε, bounds `[c · ne + e]`).
        let mut reps: Vec<(usize, usize, Vec<u32>, Vec<u32>)> = Vec::new();
        for (ci, cand) in candidates.iter().enumerate() {
            let exclude = prepared.excludes[q].and_then(|(ek, er)| (ek == cand.motion).then_some(er));
            for r in (0..cand.reps).filter(|&r| Some(r) != exclude) {
                let mut plain = vec![0u32; ne];
                let mut bounds = vec![0u32; nch * ne];
                for c in 0..nch {
                    let a = &cand.queries[(q * nch + c) * cand.len..(q * nch + c + 1) * cand.len];
                    let b = &cand.data[(r * nch + c) * cand.len..(r * nch + c + 1) * cand.len];
                    let (lo, hi) = &cand.envelopes[r * nch + c];
                    for (e, &eps_e) in eps.iter().enumerate() {
                        plain[e] += a.iter().zip(b).filter(|(x, y)| (*x - *y).abs() < eps_e).count() as u32;
                        bounds[c * ne + e] = lcss_row_bound(a, lo, hi, eps_e);
                    }
                }
                reps.push((ci, r, plain, bounds));
            }
        }
        let percent = |total: u32, len: usize| 100.0 * f64::from(total) / (nch * len) as f64;
        // The bar: the best plain criterion (never above the winner's elastic one).
        let mut bar: Vec<f64> = (0..ne)
            .map(|e| {
                reps.iter().map(|(ci, _, p, _)| percent(p[e], candidates[*ci].len)).fold(f64::NEG_INFINITY, f64::max)
            })
            .collect();
        let mut winner: Vec<Option<usize>> = vec![None; ne];
        let order_key = |p: &[u32], len: usize| p.iter().map(|&t| percent(t, len)).sum::<f64>();
        reps.sort_by(|x, y| order_key(&y.2, candidates[y.0].len).total_cmp(&order_key(&x.2, candidates[x.0].len)));
        let mut totals = vec![0u32; ne];
        let mut alive: Vec<usize> = Vec::with_capacity(ne);
        let mut alive_eps: Vec<f32> = Vec::with_capacity(ne);
        let mut counts = vec![0u32; ne];
        for (ci, r, _, bounds) in &reps {
            let cand = &candidates[*ci];
            totals.fill(0);
            alive.clear();
            alive.extend(0..ne);
            for c in 0..nch {
                // What each threshold could still reach: its count so far and its remaining channels' bounds.
                alive.retain(|&e| {
                    let reach: u32 = totals[e] + (c..nch).map(|cc| bounds[cc * ne + e]).sum::<u32>();
                    percent(reach, cand.len) >= bar[e]
                });
                if alive.is_empty() {
                    break;
                }
                alive_eps.clear();
                alive_eps.extend(alive.iter().map(|&e| eps[e]));
                let a = &cand.queries[(q * nch + c) * cand.len..(q * nch + c + 1) * cand.len];
                let b = &cand.data[(r * nch + c) * cand.len..(r * nch + c + 1) * cand.len];
                lcss_bits_multi(a, b, &alive_eps, cand.band, scratch, &mut counts[..alive.len()]);
                for (&e, &n) in alive.iter().zip(&counts) {
                    totals[e] += n;
                }
            }
            for &e in &alive {
                let p = percent(totals[e], cand.len);
                if p > bar[e] || (p == bar[e] && winner[e].is_none_or(|w| cand.position < w)) {
                    bar[e] = p;
                    winner[e] = Some(cand.position);
                }
            }
        }
        winner
    };
    let threads = compute::available_threads().min(nq.max(1));
    let chunk = nq.div_ceil(threads).max(1);
    let per_query: Vec<Vec<Option<usize>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..nq)
            .step_by(chunk)
            .map(|q0| {
                let answer = &answer;
                scope.spawn(move || {
                    let mut scratch = LcssScratch::default();
                    (q0..(q0 + chunk).min(nq)).map(|q| answer(q, &mut scratch)).collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("elastic recognition thread panicked")).collect()
    });
    Ok((0..ne).map(|e| per_query.iter().map(|w| w[e]).collect()).collect())
}

/// [`score_with`], the elastic counts of each candidate motion given (`elastic[i]` for `prepared.motions[i]` at
/// `options.eps`) or computed here.
fn score_counted(
    db: &Database,
    blocks: &compute::CriteriaBlocks,
    prepared: &PreparedQueries,
    options: &RecognizeOptions,
    elastic_given: Option<&[&[u32]]>,
) -> Result<Vec<Recognition>> {
    let nch = db.channels().len();
    let nq = prepared.sources.len();
    let mut rankings: Vec<Vec<MotionScore>> = vec![Vec::with_capacity(prepared.motions.len()); nq];
    for (i, &k) in prepared.motions.iter().enumerate() {
        let m = db.motion(k);
        // The repetition excluded for each query from this motion's block (leave-one-out).
        let excludes: Vec<Option<usize>> =
            prepared.excludes.iter().map(|e| e.and_then(|(ek, er)| (ek == k).then_some(er))).collect();
        let queries = &prepared.blocks[i];
        if blocks.len() != db.n_motions() {
            return Err(Error::shape("recognition: prepared blocks", db.n_motions(), blocks.len()));
        }
        let elastic = |band_fraction: f64| -> Result<Vec<u32>> {
            if let Some(given) = elastic_given {
                return Ok(given[i].to_vec());
            }
            let band = elastic_band(band_fraction, m.length)?;
            Ok(blocks.elastic_counts(k, queries, nq, &[options.eps], band)?.swap_remove(0))
        };
        // Per query: (best repetition and its criterion, every repetition's criterion), or None when every
        // repetition is excluded.
        type Scored = Option<((usize, f64), Vec<f64>)>;
        let scored: Vec<Scored> = match options.weights.as_deref() {
            None => {
                // The unweighted criterion is 100 · Σ_c count_c / (n_channels · len): the best repetition is the
                // highest total, found by the reduction (on the device with a GPU backend; only the totals and
                // the winners come back), exactly and with ties to the lowest index on both backends.
                let reduced = match options.matching {
                    Matching::Plain => blocks.best_repetitions(k, queries, nq, options.eps, &excludes, true)?,
                    Matching::Elastic { band_fraction } => {
                        let counts = elastic(band_fraction)?;
                        compute::best_repetitions(&counts, nq, m.n_repetitions, nch, &excludes, true)?
                    }
                };
                let totals = reduced.totals.expect("totals were asked for");
                let percent = |total: f64| 100.0 * total / (nch * m.length) as f64;
                reduced
                    .best
                    .iter()
                    .enumerate()
                    .map(|(q, best)| {
                        best.as_ref().map(|b| {
                            let mut row: Vec<f64> = totals[q * m.n_repetitions..(q + 1) * m.n_repetitions]
                                .iter()
                                .map(|&t| percent(f64::from(t)))
                                .collect();
                            if let Some(er) = excludes[q].filter(|&er| er < row.len()) {
                                row[er] = f64::NAN;
                            }
                            ((b.repetition, percent(b.total as f64)), row)
                        })
                    })
                    .collect()
            }
            Some(weights) => {
                // Weighted means need f64 per channel (WGSL has none): every count comes back and the host reduces.
                let counts = match options.matching {
                    Matching::Plain => blocks.counts(k, queries, nq, options.eps)?,
                    Matching::Elastic { band_fraction } => elastic(band_fraction)?,
                };
                let per_repetition = compute::criteria_from_counts(&counts, nch, m.length, Some(weights))?;
                (0..nq)
                    .map(|q| {
                        let mut row = per_repetition[q * m.n_repetitions..(q + 1) * m.n_repetitions].to_vec();
                        if let Some(er) = excludes[q].filter(|&er| er < row.len()) {
                            row[er] = f64::NAN;
                        }
                        // Ties keep the lower index.
                        let best = row.iter().enumerate().filter(|(_, v)| !v.is_nan()).fold(
                            None,
                            |best: Option<(usize, f64)>, (r, &v)| match best {
                                Some((_, b)) if b >= v => best,
                                _ => Some((r, v)),
                            },
                        );
                        best.map(|best| (best, row))
                    })
                    .collect()
            }
        };
        for (q, scored) in scored.into_iter().enumerate() {
            if let Some(((best_repetition, criterion), per_repetition)) = scored {
                rankings[q].push(MotionScore {
                    motion: k,
                    series: m.series.to_string(),
                    name: m.motion.to_string(),
                    best_repetition,
                    criterion,
                    per_repetition,
                    query_window_s: prepared.windows_s[i][q],
                });
            }
        }
    }
    Ok(rankings
        .into_iter()
        .zip(&prepared.sources)
        .map(|(mut ranking, source)| {
            // Stable sort: equal criteria keep the lower motion index first.
            ranking.sort_by(|a, b| b.criterion.total_cmp(&a.criterion));
            Recognition { query: source.clone(), ranking }
        })
        .collect())
}

/// [`prepare_queries`] then [`score`].
pub fn recognize(
    db: &Database,
    backend: &Backend,
    queries: &[Query],
    series: Option<&str>,
    options: &RecognizeOptions,
) -> Result<Vec<Recognition>> {
    let prepared = prepare_queries(db, queries, series)?;
    score(db, backend, &prepared, options)
}
