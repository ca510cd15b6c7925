//! The report's figures, each drawn once for any plotters backend and rendered to `stem.svg` and `stem.png`.

use super::{ClosestRepetition, JointAngles, SegmentRow, WrenchComparison};
use crate::dynamics::identify::{Class, Identification};
use crate::recognition::recognize::Recognition;
use crate::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Pixel size of every figure (the SVG's user units are the same pixels).
pub const FIGURE_SIZE: (u32, u32) = (1000, 600);

/// The font family every text uses; [`register_font`] maps it to the bundled DejaVu Sans.
const FONT: &str = "sans-serif";

/// DejaVu Sans (Bitstream Vera licence, `assets/fonts/LICENSE-DejaVu.txt`): PNG text needs no system fonts.
static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the bundled font with plotters (once per process).
fn register_font() -> Result<()> {
    static REGISTERED: std::sync::OnceLock<std::result::Result<(), String>> = std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            for style in [FontStyle::Normal, FontStyle::Bold, FontStyle::Italic, FontStyle::Oblique] {
                plotters::style::register_font(FONT, style, DEJAVU_SANS)
                    .map_err(|_| "the bundled DejaVu Sans font cannot be parsed".to_string())?;
            }
            Ok(())
        })
        .clone()
        .map_err(|m| Error::invalid("report font", m))
}

type DrawResult<DB> = std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// One figure, drawable on any backend.
pub(super) trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

fn plot_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::invalid(format!("report plot {}", path.display()), e.to_string())
}

/// Renders `figure` to `stem.svg` and `stem.png`, each written to a temporary file first and renamed, so
/// neither is ever left half-written. Returns the two paths.
pub(super) fn render(figure: &impl Figure, stem: &Path) -> Result<[PathBuf; 2]> {
    register_font()?;
    let svg_path = stem.with_extension("svg");
    let png_path = stem.with_extension("png");
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, FIGURE_SIZE).into_drawing_area();
        figure.draw(&root).map_err(|e| plot_error(&svg_path, e))?;
        root.present().map_err(|e| plot_error(&svg_path, e))?;
    }
    let name = png_path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    // The bitmap backend picks its encoder from the extension, so the temporary file ends in `.png`.
    let tmp = png_path.with_file_name(format!(".{name}.tmp{}.png", std::process::id()));
    let png = (|| -> Result<()> {
        let root = BitMapBackend::new(&tmp, FIGURE_SIZE).into_drawing_area();
        figure.draw(&root).map_err(|e| plot_error(&png_path, e))?;
        root.present().map_err(|e| plot_error(&png_path, e))?;
        drop(root);
        std::fs::File::open(&tmp).and_then(|f| f.sync_all()).map_err(|e| Error::io(&png_path, e))?;
        std::fs::rename(&tmp, &png_path).map_err(|e| Error::io(&png_path, e))
    })();
    if png.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    png?;
    crate::io::write_atomic(&svg_path, svg.as_bytes())?;
    Ok([svg_path, png_path])
}

/// `[lo, hi]` of the finite values, widened by 5 % (and to a unit interval around a constant); `None` when
/// no value is finite.
fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !(lo <= hi) {
        return None;
    }
    if hi - lo < 1e-12 * hi.abs().max(1.0) {
        return Some((lo - 0.5 * lo.abs().max(1.0), hi + 0.5 * hi.abs().max(1.0)));
    }
    let pad = 0.05 * (hi - lo);
    Some((lo - pad, hi + pad))
}

const QUERY_COLOUR: RGBColor = RGBColor(31, 119, 180);
const OTHER_COLOUR: RGBColor = RGBColor(255, 127, 14);
const BEST_COLOUR: RGBColor = RGBColor(214, 39, 40);
const GREY: RGBColor = RGBColor(110, 110, 110);
const TRUTH_COLOUR: RGBColor = RGBColor(30, 130, 30);
const BASELINE_COLOUR: RGBColor = RGBColor(120, 120, 120);

fn class_colour(class: Class) -> RGBColor {
    match class {
        Class::Below5 => RGBColor(44, 160, 44),
        Class::From5To10 => RGBColor(255, 127, 14),
        Class::Above10 => RGBColor(214, 39, 40),
        Class::Negligible => RGBColor(127, 127, 127),
    }
}

fn class_legend(class: Class) -> &'static str {
    match class {
        Class::Below5 => "σ < 5 %",
        Class::From5To10 => "5 % ≤ σ ≤ 10 %",
        Class::Above10 => "σ > 10 %",
        Class::Negligible => "negligible |value|",
    }
}

/// A legend entry drawn in a strip under a figure's title: a line (solid or dashed) or a dot, and its label.
struct LegendEntry<'a> {
    label: &'a str,
    colour: RGBColor,
    kind: Mark,
}

#[derive(Clone, Copy)]
enum Mark {
    Solid,
    Dashed,
    Dot,
    HollowDot,
    Triangle,
    Band,
    /// A dot on a vertical bar (a value with its error bar).
    BarDot,
    /// A hollow dot on a vertical bar.
    BarHollowDot,
    /// No mark: a note.
    None,
}

/// Draws `entries` left to right, centred, in `strip` (pixel coordinates).
fn draw_legend_strip<DB: DrawingBackend>(strip: &DrawingArea<DB, Shift>, entries: &[LegendEntry]) -> DrawResult<DB> {
    let font = TextStyle::from((FONT, 15).into_font());
    let widths: Vec<i32> = entries
        .iter()
        .map(|e| strip.estimate_text_size(e.label, &font).map(|(w, _)| w as i32 + 60))
        .collect::<std::result::Result<_, _>>()?;
    let (w, h) = strip.dim_in_pixel();
    let mut x = ((w as i32 - widths.iter().sum::<i32>()) / 2).max(5);
    let y = h as i32 / 2;
    for (e, width) in entries.iter().zip(widths) {
        match e.kind {
            Mark::Solid => strip.draw(&PathElement::new(vec![(x, y), (x + 30, y)], e.colour.stroke_width(2)))?,
            Mark::Dashed => {
                for k in 0..3 {
                    strip.draw(&PathElement::new(
                        vec![(x + 12 * k, y), (x + 12 * k + 7, y)],
                        e.colour.stroke_width(3),
                    ))?;
                }
            }
            Mark::Dot => strip.draw(&Circle::new((x + 15, y), 5, e.colour.filled()))?,
            Mark::HollowDot => strip.draw(&Circle::new((x + 15, y), 5, e.colour.stroke_width(2)))?,
            Mark::Triangle => strip.draw(&TriangleMarker::new((x + 15, y), 7, e.colour.filled()))?,
            Mark::Band => {
                strip.draw(&Rectangle::new([(x + 3, y - 7), (x + 27, y + 7)], e.colour.mix(0.25).filled()))?
            }
            Mark::BarDot | Mark::BarHollowDot => {
                strip.draw(&PathElement::new(vec![(x + 15, y - 10), (x + 15, y + 10)], e.colour.stroke_width(2)))?;
                if matches!(e.kind, Mark::BarDot) {
                    strip.draw(&Circle::new((x + 15, y), 5, e.colour.filled()))?
                } else {
                    strip.draw(&Circle::new((x + 15, y), 5, WHITE.filled()))?;
                    strip.draw(&Circle::new((x + 15, y), 5, e.colour.stroke_width(2)))?
                }
            }
            Mark::None => {}
        }
        strip.draw(&Text::new(e.label, (x + 38, y - 8), font.clone()))?;
        x += width;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------------------------
// 1. Criteria of every repetition (report Figures 16–19)
// ---------------------------------------------------------------------------------------------------------------

pub(super) struct CriteriaFigure<'a> {
    pub recognition: &'a Recognition,
}

impl CriteriaFigure<'_> {
    /// The candidates in database order (series stay grouped), with their finite criteria.
    fn motions(&self) -> Vec<(&crate::recognition::recognize::MotionScore, Vec<(usize, f64)>)> {
        let mut v: Vec<_> = self
            .recognition
            .ranking
            .iter()
            .map(|m| {
                let finite: Vec<(usize, f64)> =
                    m.per_repetition.iter().copied().enumerate().filter(|(_, c)| c.is_finite()).collect();
                (m, finite)
            })
            .filter(|(_, f)| !f.is_empty())
            .collect();
        v.sort_by_key(|(m, _)| m.motion);
        v
    }

    pub fn check(&self) -> Result<()> {
        if self.motions().is_empty() {
            return Err(Error::invalid(
                format!("report of query {}", self.recognition.query),
                "no candidate motion with a finite criterion to plot",
            ));
        }
        Ok(())
    }
}

impl Figure for CriteriaFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        root.fill(&WHITE)?;
        let motions = self.motions();
        let n = motions.len();
        let recognised = self.recognition.best().map(|b| b.motion);
        // Tick labels must fit their slot (about 8 px a character at 14 px): series/motion, else the motion's
        // name with the series written above each group, else the motion's database index (criteria.csv's
        // motion_index). Rotated text is not drawn rotated by the PNG backend, so labels stay horizontal.
        let slot = 880.0 / n.max(1) as f64;
        let fits = |ls: &[String]| ls.iter().all(|l| l.chars().count() as f64 * 8.0 + 8.0 <= slot);
        let full: Vec<String> = motions.iter().map(|(m, _)| format!("{}/{}", m.series, m.name)).collect();
        let short: Vec<String> = motions.iter().map(|(m, _)| m.name.clone()).collect();
        let (labels, x_desc, mark_series) = if fits(&full) {
            (full, "candidate motion (series/motion)", false)
        } else if fits(&short) {
            (short, "candidate motion (series above each group)", true)
        } else {
            (
                motions.iter().map(|(m, _)| m.motion.to_string()).collect(),
                "candidate motion (database index, as in criteria.csv; series above each group)",
                true,
            )
        };
        let title = match self.recognition.best() {
            Some(b) => format!(
                "Criterion of every repetition — query {} → {}/{} ({:.1} %)",
                self.recognition.query, b.series, b.name, b.criterion
            ),
            None => format!("Criterion of every repetition — query {}", self.recognition.query),
        };
        let area = root.titled(&title, (FONT, 22))?;
        let (strip, area) = area.split_vertically(26);
        draw_legend_strip(
            &strip,
            &[
                LegendEntry { label: "recognised motion", colour: BEST_COLOUR, kind: Mark::Band },
                LegendEntry { label: "repetition", colour: QUERY_COLOUR, kind: Mark::Dot },
                LegendEntry { label: "best repetition of each motion", colour: BEST_COLOUR, kind: Mark::Triangle },
            ],
        )?;
        let (lo, hi) = finite_range(motions.iter().flat_map(|(_, f)| f.iter().map(|p| p.1))).unwrap_or((0.0, 100.0));
        let (lo, hi) = ((lo - 2.0).max(0.0), (hi + if mark_series { 6.0 } else { 2.0 }).min(100.0).max(lo + 1.0));
        let mut chart = ChartBuilder::on(&area)
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), lo..hi)?;
        let label_of = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n.max(1))
            .x_label_formatter(&label_of)
            .x_desc(x_desc)
            .y_desc("criterion (%)")
            .axis_desc_style((FONT, 18))
            .label_style((FONT, 14))
            .draw()?;
        if mark_series {
            let mut start = 0;
            for i in 1..=n {
                if i == n || motions[i].0.series != motions[start].0.series {
                    chart.draw_series(std::iter::once(Text::new(
                        motions[start].0.series.clone(),
                        (start as f64 - 0.4, hi),
                        (FONT, 14),
                    )))?;
                    if i < n {
                        chart.draw_series(DashedLineSeries::new(
                            vec![(i as f64 - 0.5, lo), (i as f64 - 0.5, hi)],
                            6,
                            4,
                            GREY.stroke_width(1),
                        ))?;
                    }
                    start = i;
                }
            }
        }
        if let Some(i) = motions.iter().position(|(m, _)| Some(m.motion) == recognised) {
            let x = i as f64;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.45, lo), (x + 0.45, hi)],
                BEST_COLOUR.mix(0.12).filled(),
            )))?;
        }
        for (i, (m, finite)) in motions.iter().enumerate() {
            let spread = 0.6 / (m.per_repetition.len().max(2) - 1) as f64;
            let x_of = |r: usize| i as f64 + if m.per_repetition.len() > 1 { -0.3 + spread * r as f64 } else { 0.0 };
            chart.draw_series(
                finite
                    .iter()
                    .filter(|(r, _)| *r != m.best_repetition)
                    .map(|&(r, c)| Circle::new((x_of(r), c), 4, QUERY_COLOUR.mix(0.7).filled())),
            )?;
            if m.criterion.is_finite() {
                chart.draw_series(std::iter::once(TriangleMarker::new(
                    (x_of(m.best_repetition), m.criterion),
                    8,
                    BEST_COLOUR.filled(),
                )))?;
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------------------------
// Shared: a grid of time-series subplots
// ---------------------------------------------------------------------------------------------------------------

/// One line of a subplot.
struct Line<'a> {
    label: &'a str,
    colour: RGBColor,
    dashed: bool,
    points: Vec<(f64, f64)>,
}

/// Draws one subplot per `(title, y label, lines)` on a `cols`-wide grid below a title, with the legend in the
/// first subplot.
fn draw_grid<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    x_desc: &str,
    cols: usize,
    panels: &[(String, String, Vec<Line>)],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let area = root.titled(title, (FONT, 22))?;
    let (strip, area) = area.split_vertically(26);
    if let Some(first) = panels.first() {
        let entries: Vec<LegendEntry> = first
            .2
            .iter()
            .map(|l| LegendEntry {
                label: l.label,
                colour: l.colour,
                kind: if l.dashed && l.points.len() <= 400 { Mark::Dashed } else { Mark::Solid },
            })
            .collect();
        draw_legend_strip(&strip, &entries)?;
    }
    let area = area.margin(0, 0, 0, 18);
    let rows = panels.len().div_ceil(cols);
    let cells = area.split_evenly((rows, cols));
    let (x0, x1) = panels
        .iter()
        .flat_map(|p| p.2.iter().flat_map(|l| l.points.iter().map(|q| q.0)))
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { (x0 - 1.0, x0 + 1.0) };
    let integer_x = panels.iter().all(|p| p.2.iter().all(|l| l.points.iter().all(|q| q.0.fract() == 0.0)));
    for (k, (cell, (name, y_desc, lines))) in cells.iter().zip(panels).enumerate() {
        let (y0, y1) = finite_range(lines.iter().flat_map(|l| l.points.iter().map(|q| q.1))).unwrap_or((-1.0, 1.0));
        let bottom_row = k + cols >= panels.len();
        let mut chart = ChartBuilder::on(cell)
            .caption(name, (FONT, 16))
            .margin(6)
            .x_label_area_size(if bottom_row { 38 } else { 22 })
            .y_label_area_size(62)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let mut mesh = chart.configure_mesh();
        let x_format = |x: &f64| if integer_x { format!("{x:.0}") } else { format!("{x}") };
        mesh.x_labels(6)
            .y_labels(5)
            .x_label_formatter(&x_format)
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .y_desc(y_desc.as_str());
        // The x description only under the bottom row of subplots.
        if bottom_row {
            mesh.x_desc(x_desc);
        }
        mesh.draw()?;
        for line in lines {
            let pts = line.points.iter().copied().filter(|(x, y)| x.is_finite() && y.is_finite());
            // Dashes only show on smooth, short series; long ones are drawn solid (the repetition under the query).
            if line.dashed && line.points.len() <= 400 {
                chart.draw_series(DashedLineSeries::new(pts.collect::<Vec<_>>(), 6, 4, line.colour.stroke_width(2)))?;
            } else {
                chart.draw_series(LineSeries::new(
                    pts,
                    line.colour.mix(if line.dashed { 0.8 } else { 1.0 }).stroke_width(1),
                ))?;
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------------------------
// 2. The query over the closest repetition (report Figure 20)
// ---------------------------------------------------------------------------------------------------------------

pub(super) struct ClosestFigure<'a, 'b> {
    pub closest: &'b ClosestRepetition<'a>,
}

impl Figure for ClosestFigure<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let c = self.closest;
        let len = c.length;
        let panels: Vec<(String, String, Vec<Line>)> = (0..c.channels.len())
            .map(|ch| {
                let series = |data: &[f32]| -> Vec<(f64, f64)> {
                    data[ch * len..(ch + 1) * len].iter().enumerate().map(|(s, &v)| (s as f64, v as f64)).collect()
                };
                (
                    c.channels[ch].clone(),
                    "normalised (−)".to_string(),
                    vec![
                        Line {
                            label: "closest repetition",
                            colour: OTHER_COLOUR,
                            dashed: true,
                            points: series(c.repetition),
                        },
                        Line {
                            label: "query (prepared)",
                            colour: QUERY_COLOUR,
                            dashed: false,
                            points: series(c.query),
                        },
                    ],
                )
            })
            .collect();
        let title = format!("Query over the closest repetition: {} ({:.1} %)", c.label, c.criterion);
        draw_grid(root, &title, "sample (of the motion's length)", 3, &panels)
    }
}

// ---------------------------------------------------------------------------------------------------------------
// 3. Identified base parameters with their classes (report Figure 21)
// ---------------------------------------------------------------------------------------------------------------

pub(super) struct ParametersFigure<'a> {
    pub identification: &'a Identification,
}

impl ParametersFigure<'_> {
    pub fn check(&self) -> Result<()> {
        let id = self.identification;
        let n = id.base_values.len();
        if n == 0 {
            return Err(Error::invalid("report: identification", "has no base parameters to plot"));
        }
        for (what, len) in
            [("names", id.base_names.len()), ("relative std", id.relative_std.len()), ("classes", id.classes.len())]
        {
            if len != n {
                return Err(Error::shape(format!("report: identification base parameter {what}"), n, len));
            }
        }
        Ok(())
    }
}

impl Figure for ParametersFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let id = self.identification;
        let n = id.base_values.len();
        root.fill(&WHITE)?;
        let area = root.titled(
            &format!(
                "Identified base parameters ({}, {} of {} with σ ≤ 10 %)",
                id.method.name(),
                id.classes.iter().filter(|c| !matches!(c, Class::Above10)).count(),
                n
            ),
            (FONT, 22),
        )?;
        let (strip, area) = area.split_vertically(26);
        let mut entries: Vec<LegendEntry> = [Class::Below5, Class::From5To10, Class::Above10, Class::Negligible]
            .into_iter()
            .filter(|c| id.classes.contains(c))
            .map(|c| LegendEntry { label: class_legend(c), colour: class_colour(c), kind: Mark::Dot })
            .collect();
        if id.base_values.iter().any(|v| *v < 0.0) {
            entries.push(LegendEntry { label: "hollow: negative value", colour: GREY, kind: Mark::HollowDot });
        }
        entries.push(LegendEntry { label: "bar: ±σ", colour: GREY, kind: Mark::Solid });
        draw_legend_strip(&strip, &entries)?;
        let (top, bottom) = area.split_vertically((55).percent());
        let floor = 1e-6f64;
        let abs: Vec<f64> = id.base_values.iter().map(|v| v.abs().max(floor)).collect();
        let sigma: Vec<f64> = (0..n)
            .map(|i| if id.relative_std[i].is_finite() { id.relative_std[i] / 100.0 * abs[i] } else { f64::NAN })
            .collect();
        let hi = abs.iter().zip(&sigma).map(|(a, s)| if s.is_finite() { a + s } else { *a }).fold(floor, f64::max);
        let (ylo, yhi) = (floor * 0.5, 10f64.powf(hi.log10().ceil() + 0.2));
        // A base parameter's name is often a long linear combination: the axis shows its representative
        // standard parameter (its regressor column) instead; index.html and parameters.csv give both.
        let names: Vec<String> = (0..n)
            .map(|i| match id.base_columns.get(i) {
                Some(c) if !c.is_empty() && id.base_names[i].chars().count() > 16 => c.clone(),
                _ => id.base_names[i].clone(),
            })
            .collect();
        let label_of = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n { names[i as usize].clone() } else { String::new() }
        };
        let xr = -0.5f64..(n as f64 - 0.5);
        {
            let mut chart = ChartBuilder::on(&top)
                .margin(10)
                .x_label_area_size(10)
                .y_label_area_size(80)
                .build_cartesian_2d(xr.clone(), (ylo..yhi).log_scale())?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .y_desc("|value| (kg, kg·m, kg·m²)")
                .axis_desc_style((FONT, 15))
                .label_style((FONT, 13))
                .y_label_formatter(&|y| format!("{y:.0e}"))
                .draw()?;
            // Error bars ±σ (the lower end clamped to the axis).
            chart.draw_series((0..n).filter(|&i| sigma[i].is_finite()).map(|i| {
                let x = i as f64;
                PathElement::new(
                    vec![(x, (abs[i] - sigma[i]).max(ylo)), (x, abs[i] + sigma[i])],
                    class_colour(id.classes[i]).stroke_width(2),
                )
            }))?;
            chart.draw_series((0..n).map(|i| {
                let colour = class_colour(id.classes[i]);
                let style = if id.base_values[i] < 0.0 { colour.stroke_width(2) } else { colour.filled() };
                Circle::new((i as f64, abs[i]), 5, style)
            }))?;
        }
        let rel: Vec<f64> =
            id.relative_std.iter().map(|r| if r.is_finite() { r.max(1e-3) } else { f64::NAN }).collect();
        let rhi = rel.iter().copied().filter(|r| r.is_finite()).fold(20.0, f64::max);
        let rlo = rel.iter().copied().filter(|r| r.is_finite()).fold(1.0, f64::min);
        let (rlo, rhi) = (10f64.powf(rlo.log10().floor()), 10f64.powf(rhi.log10().ceil()));
        // Names that do not fit their slot (about 7 px a character at 12 px) would overlap: the axis then shows
        // indices (parameters.csv and index.html list the names in the same order). Rotated text is not drawn
        // rotated by the PNG backend, so labels stay horizontal.
        let slot = 900.0 / n as f64;
        let many = names.iter().any(|l| l.chars().count() as f64 * 7.0 + 6.0 > slot);
        let mut chart = ChartBuilder::on(&bottom)
            .margin(10)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(xr, (rlo..rhi).log_scale())?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(if many { n.min(25) } else { n })
            .x_label_formatter(&|x: &f64| if many { format!("{x:.0}") } else { label_of(x) })
            .x_label_style((FONT, 12))
            .x_desc(if many { "base parameter (index, in the order of parameters.csv)" } else { "base parameter" })
            .y_desc("relative σ (%)")
            .axis_desc_style((FONT, 15))
            .label_style((FONT, 13))
            .y_label_formatter(&|y| if *y >= 1.0 { format!("{y:.0}") } else { format!("{y}") })
            .draw()?;
        for (limit, label) in [(5.0, "5 %"), (10.0, "10 %")] {
            if limit > rlo && limit < rhi {
                chart.draw_series(DashedLineSeries::new(
                    vec![(-0.5, limit), (n as f64 - 0.5, limit)],
                    6,
                    4,
                    GREY.stroke_width(1),
                ))?;
                chart.draw_series(std::iter::once(Text::new(label, (-0.45, limit * 1.12), (FONT, 12))))?;
            }
        }
        chart.draw_series(
            (0..n)
                .filter(|&i| rel[i].is_finite())
                .map(|i| Circle::new((i as f64, rel[i]), 5, class_colour(id.classes[i]).filled())),
        )?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------------------------
// 4. Reconstructed against measured wrench (report Figure 22)
// ---------------------------------------------------------------------------------------------------------------

pub(super) struct WrenchFigure<'a, 'b> {
    pub wrench: &'b WrenchComparison<'a>,
}

const WRENCH_NAMES: [&str; 6] = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"];

impl Figure for WrenchFigure<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let (m, r) = (self.wrench.measured, self.wrench.reconstructed);
        let panels: Vec<(String, String, Vec<Line>)> = (0..6)
            .map(|c| {
                let pts = |w: &crate::io::csv::WrenchSeries| -> Vec<(f64, f64)> {
                    w.time.iter().zip(&w.values).map(|(&t, v)| (t, v[c])).collect()
                };
                (WRENCH_NAMES[c].to_string(), if c < 3 { "force (N)" } else { "moment (N·m)" }.to_string(), {
                    let mut lines = vec![
                        Line { label: "measured", colour: QUERY_COLOUR, dashed: false, points: pts(m) },
                        Line { label: "identified (YB1 ΦB)", colour: OTHER_COLOUR, dashed: true, points: pts(r) },
                    ];
                    if let Some(b) = self.wrench.baseline {
                        lines.push(Line { label: "tables", colour: BASELINE_COLOUR, dashed: true, points: pts(b) });
                    }
                    lines
                })
            })
            .collect();
        draw_grid(root, "Predicted against measured wrench (ground on body, world frame)", "time (s)", 3, &panels)
    }
}

// ---------------------------------------------------------------------------------------------------------------
// 5. Joint angles over time (report Figures 28–29)
// ---------------------------------------------------------------------------------------------------------------

pub(super) struct JointsFigure<'a, 'b> {
    pub joints: &'b JointAngles<'a>,
}

impl Figure for JointsFigure<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let j = self.joints;
        let deg = |series: &[f64]| -> Vec<(f64, f64)> {
            j.time.iter().zip(series).map(|(&t, &a)| (t, a.to_degrees())).collect()
        };
        let panels: Vec<(String, String, Vec<Line>)> = (0..j.names.len())
            .map(|k| {
                let mut lines = vec![Line {
                    label: j.estimate_label,
                    colour: QUERY_COLOUR,
                    dashed: false,
                    points: deg(&j.angles_rad[k]),
                }];
                if let Some(truth) = j.truth_rad {
                    lines.push(Line { label: "truth", colour: GREY, dashed: true, points: deg(&truth[k]) });
                }
                (j.names[k].clone(), "angle (deg)".to_string(), lines)
            })
            .collect();
        let cols = if panels.len() <= 2 {
            panels.len()
        } else if panels.len() <= 4 {
            2
        } else {
            3
        };
        draw_grid(root, j.title, "time (s)", cols.max(1), &panels)
    }
}

// ---------------------------------------------------------------------------------------------------------------
// 6. Identified segments: mass and centre-of-mass distance, identified ± 2σ, the tables' ± 2σ, the truth
// ---------------------------------------------------------------------------------------------------------------

pub(super) struct SegmentsFigure<'a> {
    pub rows: &'a [SegmentRow],
}

/// |c| and its σ by the delta method from per-axis σ (correlations unknown, ignored); at the origin
/// √(σx² + σy² + σz²). Same unit as `c`.
fn com_distance(c: &[f64; 3], sd: &[f64; 3]) -> (f64, f64) {
    let d = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let sd = if d > 0.0 {
        (0..3).map(|k| (c[k] * sd[k]).powi(2)).sum::<f64>().sqrt() / d
    } else {
        sd.iter().map(|s| s * s).sum::<f64>().sqrt()
    };
    (d, sd)
}

/// One marker of the segments' figure: its x (the segment's slot and an offset), value and σ (NaN: no bar).
struct SegmentMark {
    x: f64,
    value: f64,
    sd: f64,
}

impl SegmentsFigure<'_> {
    /// For the mass panel (kg) or the centre-of-mass distance panel (mm): the identified marks (results only), the
    /// tables' (`offset` to the left) and the true ones (to the right). Only finite values are kept, on the mass
    /// panel's log axis only positive ones.
    fn marks(&self, mass: bool, offset: f64) -> [Vec<SegmentMark>; 3] {
        let value = |m: f64, ms: f64, c: &[f64; 3], cs: &[f64; 3]| -> (f64, f64) {
            if mass {
                (m, ms)
            } else {
                let (d, ds) = com_distance(c, cs);
                (d * 1e3, ds * 1e3)
            }
        };
        let mut out: [Vec<SegmentMark>; 3] = Default::default();
        for (i, r) in self.rows.iter().enumerate() {
            let x = i as f64;
            if r.is_result() {
                let (v, sd) = value(r.mass, r.mass_sd, &r.com, &r.com_sd);
                out[0].push(SegmentMark { x, value: v, sd });
            }
            let (v, sd) = value(r.prior_mass, r.prior_mass_sd, &r.prior_com, &r.prior_com_sd);
            out[1].push(SegmentMark { x: x - offset, value: v, sd });
            if let Some(t) = r.truth {
                let (v, _) = value(t.mass, 0.0, &t.com, &[0.0; 3]);
                out[2].push(SegmentMark { x: x + offset, value: v, sd: f64::NAN });
            }
        }
        for set in &mut out {
            set.retain(|m| m.value.is_finite() && (!mass || m.value > 0.0));
            for m in set.iter_mut() {
                if !(m.sd.is_finite() && m.sd >= 0.0) {
                    m.sd = f64::NAN;
                }
            }
        }
        out
    }
}

/// Draws `marks` (identified, tables, truth) with ±2σ bars (the lower end clamped to `floor`; caps `cap` wide on
/// either side, x units) on `chart`.
fn draw_segment_marks<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<DB, Cartesian2d<X, Y>>,
    marks: &[Vec<SegmentMark>; 3],
    floor: f64,
    cap: f64,
) -> DrawResult<DB>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    for (k, colour) in [(0usize, QUERY_COLOUR), (1, OTHER_COLOUR)] {
        let set = &marks[k];
        let bars = set.iter().filter(|m| m.sd.is_finite() && m.sd > 0.0);
        chart.draw_series(bars.clone().map(|m| {
            PathElement::new(
                vec![(m.x, (m.value - 2.0 * m.sd).max(floor)), (m.x, m.value + 2.0 * m.sd)],
                colour.stroke_width(2),
            )
        }))?;
        for end in [-2.0, 2.0] {
            chart.draw_series(bars.clone().filter(|m| m.value + end * m.sd > floor).map(|m| {
                let y = m.value + end * m.sd;
                PathElement::new(vec![(m.x - cap, y), (m.x + cap, y)], colour.stroke_width(2))
            }))?;
        }
    }
    chart.draw_series(marks[1].iter().map(|m| Circle::new((m.x, m.value), 5, WHITE.filled())))?;
    chart.draw_series(marks[1].iter().map(|m| Circle::new((m.x, m.value), 5, OTHER_COLOUR.stroke_width(2))))?;
    chart.draw_series(marks[0].iter().map(|m| Circle::new((m.x, m.value), 5, QUERY_COLOUR.filled())))?;
    chart.draw_series(marks[2].iter().map(|m| TriangleMarker::new((m.x, m.value), 7, TRUTH_COLOUR.filled())))?;
    Ok(())
}

impl Figure for SegmentsFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let rows = self.rows;
        let n = rows.len();
        let shown = rows.iter().filter(|r| r.is_result()).count();
        root.fill(&WHITE)?;
        let area = root.titled(&format!("Identified segments ({shown} of {n} physically consistent)"), (FONT, 22))?;
        let (strip, area) = area.split_vertically(26);
        let left_out = format!("{} not physically consistent: no identified value", n - shown);
        let mut entries = vec![
            LegendEntry { label: "identified ± 2σ", colour: QUERY_COLOUR, kind: Mark::BarDot },
            LegendEntry { label: "tables ± 2σ", colour: OTHER_COLOUR, kind: Mark::BarHollowDot },
        ];
        if rows.iter().any(|r| r.truth.is_some()) {
            entries.push(LegendEntry { label: "truth", colour: TRUTH_COLOUR, kind: Mark::Triangle });
        }
        if shown < n {
            entries.push(LegendEntry { label: &left_out, colour: GREY, kind: Mark::None });
        }
        draw_legend_strip(&strip, &entries)?;
        let xr = -0.5f64..(n as f64 - 0.5);

        // Labels: the names in one row, else in two staggered rows, else indices (segments.csv's row order).
        // Rotated text is not drawn rotated by the PNG backend, so labels stay horizontal.
        let slot = 900.0 / n as f64;
        let width = |l: &String| l.chars().count() as f64 * 7.0 + 8.0;
        let one_row = rows.iter().all(|r| width(&r.body) <= slot);
        let staggered = !one_row && rows.iter().all(|r| width(&r.body) <= 2.0 * slot);
        let (top, bottom) = area.split_vertically((47).percent());
        // Marker offsets and error-bar caps of about the same size in pixels whatever the number of segments.
        let (offset, cap) = ((16.0 / slot).min(0.25), (5.0 / slot).min(0.07));

        let mass = self.marks(true, offset);
        let ends = mass.iter().flatten().flat_map(|m| {
            let s = if m.sd.is_finite() { 2.0 * m.sd } else { 0.0 };
            [m.value + s, if m.value - s > 0.0 { m.value - s } else { m.value }]
        });
        let (lo, hi) = ends.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let (ylo, yhi) = if lo.is_finite() && hi > 0.0 { (lo / 1.4, hi * 1.4) } else { (0.1, 100.0) };
        {
            let mut chart = ChartBuilder::on(&top)
                .margin(10)
                .x_label_area_size(10)
                .y_label_area_size(80)
                .build_cartesian_2d(xr.clone(), (ylo..yhi).log_scale())?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .y_desc("mass (kg)")
                .axis_desc_style((FONT, 15))
                .label_style((FONT, 13))
                .light_line_style(WHITE)
                .y_label_formatter(&|y| {
                    // 1, 2 and 5 times a power of ten; the other key points stay unlabelled.
                    let mantissa = y / 10f64.powf(y.log10().floor());
                    if [1.0, 2.0, 5.0].iter().any(|m| (mantissa - m).abs() < 1e-6) {
                        if *y >= 1.0 { format!("{y:.0}") } else { format!("{y}") }
                    } else {
                        String::new()
                    }
                })
                .draw()?;
            draw_segment_marks(&mut chart, &mass, ylo, cap)?;
        }

        let com = self.marks(false, offset);
        let (dlo, dhi) = finite_range(com.iter().flatten().flat_map(|m| {
            let s = if m.sd.is_finite() { 2.0 * m.sd } else { 0.0 };
            [m.value - s, m.value + s]
        }))
        .unwrap_or((0.0, 100.0));
        let dlo = dlo.max(0.0);
        let label_of = |x: &f64| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n {
                rows[i as usize].body.clone()
            } else {
                String::new()
            }
        };
        let mut chart = ChartBuilder::on(&bottom)
            .margin(10)
            .x_label_area_size(if staggered { 62 } else { 45 })
            .y_label_area_size(80)
            .build_cartesian_2d(xr, dlo..dhi.max(dlo + 1.0))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(if one_row {
                n
            } else if staggered {
                0
            } else {
                n.min(25)
            })
            .x_label_formatter(&|x: &f64| if one_row { label_of(x) } else { format!("{x:.0}") })
            .x_label_style((FONT, 12))
            .x_desc(if one_row || staggered { "segment" } else { "segment (index, in the order of segments.csv)" })
            .y_desc("CoM distance from origin (mm)")
            .axis_desc_style((FONT, 15))
            .label_style((FONT, 13))
            .y_label_formatter(&|y| format!("{y:.0}"))
            .draw()?;
        draw_segment_marks(&mut chart, &com, dlo, cap)?;
        if staggered {
            let font = TextStyle::from((FONT, 12).into_font());
            for (i, r) in rows.iter().enumerate() {
                let (px, py) = chart.backend_coord(&(i as f64, dlo));
                let (w, _) = root.estimate_text_size(&r.body, &font)?;
                let y = py + 5 + if i % 2 == 1 { 16 } else { 0 };
                root.draw(&PathElement::new(vec![(px, py), (px, py + 4)], BLACK.stroke_width(1)))?;
                root.draw(&Text::new(r.body.clone(), (px - w as i32 / 2, y), font.clone()))?;
            }
        }
        Ok(())
    }
}
