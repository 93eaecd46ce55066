//! Plots of x–y data series as PNG (1000 × 700 pixels) and SVG, with [`plotters`].
//!
//! Text uses the embedded DejaVu Sans font (registered once as plotters' `"sans-serif"`
//! family), so no system font is needed. Units are whatever the caller's data are in; put them
//! in the axis labels (e.g. `"time (ms)"`).
//!
//! What every plot gets, whatever its data:
//! - labelled ticks on both axes at "nice" values: 1, 2 or 5 times a power of ten on a linear
//!   axis, with one number format per axis (the same decimals on every tick, or one common
//!   exponent); on a log axis the decades, or, when they give fewer than four ticks, the
//!   values 1-2-5, 1-2-3-5, 1-1.5-2-3-4-5-6-8 … times a power of ten (so a beta axis from
//!   0.002 to 0.005 reads 0.002, 0.003, 0.004, 0.005);
//! - a legend where it covers no data: the first of eight places inside the plot area (the
//!   corners first) where no point, line, box mark or spread (error bar or single value of a
//!   [`Spread`]) lies under it, otherwise outside the plot area, to its right;
//! - optional dashed reference lines ([`RefLine`], e.g. the first floor contact) and a footnote
//!   under the axes ([`Plot::note`]), which never covers data.
//!
//! Each SVG carries its geometry in a comment right after the opening tag, for checks of the
//! drawing: `<!-- grainfall-plot area="L T R B" legend="L T R B" -->` (pixels: the plot area
//! inside the axes, and the legend's frame, or `legend="none"`). The legend is drawn last, its
//! frame (a `<rect>` at exactly those coordinates) first.

use crate::error::{Error, Result};
use crate::io::{temp_path_for, write_atomically};
use plotters::coord::ranged1d::{
    KeyPointHint, KeyPointWeight, NoDefaultFormatting, Ranged, ValueFormatter,
};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::ffi::OsString;
use std::fs;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Width of the PNG (and SVG) image, pixels.
const WIDTH: u32 = 1000;
/// Height of the PNG (and SVG) image, pixels.
const HEIGHT: u32 = 700;
/// Font family name under which DejaVu Sans is registered.
const FONT: &str = "sans-serif";
/// Font size of tick labels, legend entries and the footnote, pixels.
const SMALL: f64 = 15.0;
/// Height of one legend entry, pixels.
const LEGEND_ROW: i32 = 22;
/// Clearance kept between the legend frame and any data, pixels (a marker's radius and more).
const CLEARANCE: f64 = 6.0;

/// Colours of the series, in order (the Tableau 10 palette); more series reuse plotters'
/// 99-colour palette.
const COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Colours of the reference lines, in order (dark, so they read apart from the series).
const LINE_COLOURS: [RGBColor; 4] = [
    RGBColor(0, 0, 0),
    RGBColor(110, 110, 110),
    RGBColor(140, 60, 20),
    RGBColor(70, 30, 120),
];

/// One data series of a plot: a legend label and its `(x, y)` points, in the units of the
/// plot's axes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Legend text; an empty label leaves the series out of the legend.
    pub label: String,
    /// The `(x, y)` points, drawn in order. Non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
}

/// How the series of a plot are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Style {
    /// Each series as a polyline through its points, in order (a series of a single point is
    /// drawn as a marker).
    #[default]
    Line,
    /// Each point as a filled circle marker.
    Points,
    /// A polyline with a marker at each point.
    LinePoints,
}

/// A measured value with its spread, drawn as a box mark: an open rectangle from `y_low` to
/// `y_high` at `x`, with a bar at `y`, in black (for measurements next to simulated series).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BoxMark {
    /// Position on the x axis.
    pub x: f64,
    /// Central value (e.g. the mean).
    pub y: f64,
    /// Bottom of the box (e.g. mean - SD).
    pub y_low: f64,
    /// Top of the box (e.g. mean + SD).
    pub y_high: f64,
}

/// A dashed reference line across the whole plot area: vertical at x = `at` (e.g. the time of
/// the first floor contact) or horizontal at y = `at` (e.g. a final height), in the units of
/// its axis. The axis range is widened to show it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RefLine {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// Vertical (at an x value) rather than horizontal (at a y value).
    pub vertical: bool,
    /// Where it crosses its axis.
    pub at: f64,
}

/// The scatter of one series' points over replicates: error bars and the single values,
/// drawn in the series' colour (the single values faintly), without a legend entry.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Spread {
    /// Index into [`Plot::series`] of the series whose colour is used.
    pub series: usize,
    /// Error bars `(x, low, high)`, e.g. mean ± SD.
    pub bars: Vec<(f64, f64, f64)>,
    /// Single values `(x, y)`, e.g. every replicate run.
    pub singles: Vec<(f64, f64)>,
}

/// A plot to draw: title, axis labels, series, style and y scale.
#[derive(Clone, Copy, Debug, Default)]
pub struct Plot<'a> {
    /// Title above the plot (empty: none).
    pub title: &'a str,
    /// Label of the x axis, with its unit.
    pub x_label: &'a str,
    /// Label of the y axis, with its unit.
    pub y_label: &'a str,
    /// The series, each in its own colour.
    pub series: &'a [Series],
    /// Lines or points.
    pub style: Style,
    /// Per-series styles overriding `style` (series `i` takes `styles[i]` when there is one),
    /// e.g. a dense interpolated curve as a line beside its sample points as markers.
    pub styles: &'a [Style],
    /// Logarithmic y axis. Points with `y <= 0` cannot be shown on it and are skipped.
    pub y_log: bool,
    /// Logarithmic x axis. Points with `x <= 0` cannot be shown on it and are skipped.
    pub x_log: bool,
    /// Box marks drawn over the series (legend entry `boxes_label` when not empty).
    pub boxes: &'a [BoxMark],
    /// Legend text of the box marks.
    pub boxes_label: &'a str,
    /// Dashed reference lines, each in its own dark colour.
    pub lines: &'a [RefLine],
    /// A footnote under the axes, e.g. what a feature of the curves means (empty: none);
    /// `\n` starts a new line, and long lines are wrapped.
    pub note: &'a str,
    /// Error bars and faint single values per series (drawn under the series).
    pub spreads: &'a [Spread],
}

/// Draws `plot` into `stem.png` (1000 × 700 pixels) and `stem.svg` (the extensions are appended
/// to `stem`, so `out/energy` gives `out/energy.png` and `out/energy.svg`).
///
/// Axes carry the labels and ticks; each series gets a distinct colour; a legend is drawn when
/// any series, the box marks or a reference line has a non-empty label, where it covers no
/// data (see the module documentation). Empty series, a single point and all-equal values are
/// fine (the axis ranges are padded); non-finite points (and, on a log axis, points with
/// values <= 0) are skipped. Each file is written to a temporary file in the same folder and
/// renamed into place.
///
/// Returns the paths written: `[stem.png, stem.svg]`.
///
/// # Errors
/// An error naming the file and the cause when it cannot be drawn or written (e.g. the folder
/// does not exist); no panic.
pub fn save(plot: &Plot, stem: &Path) -> Result<Vec<PathBuf>> {
    ensure_font()?;
    let png = with_suffix(stem, ".png");
    let svg = with_suffix(stem, ".svg");
    let data = prepare(plot);

    // PNG: the bitmap backend writes the file itself (choosing the format by extension), so
    // point it at a temporary `.png` next to the target and rename on success.
    let fail = |path: &Path, what: String| {
        Error::Other(format!("cannot write plot {}: {what}", path.display()))
    };
    let folder = png.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(folder) = folder {
        if !folder.is_dir() {
            return Err(fail(
                &png,
                format!("folder {} does not exist", folder.display()),
            ));
        }
    }
    let tmp = temp_path_for(&png).ok_or_else(|| fail(&png, "not a file path".into()))?;
    let drawn = {
        let root = BitMapBackend::new(&tmp, (WIDTH, HEIGHT)).into_drawing_area();
        draw(&root, plot, &data).map(|_| ())
    };
    if let Err(e) = drawn.and_then(|()| fs::rename(&tmp, &png).map_err(|e| e.to_string())) {
        let _ = fs::remove_file(&tmp);
        return Err(fail(&png, e));
    }

    // SVG: render into memory, add the geometry comment, then write atomically.
    let mut text = String::new();
    let geometry = {
        let root = SVGBackend::with_string(&mut text, (WIDTH, HEIGHT)).into_drawing_area();
        draw(&root, plot, &data).map_err(|e| fail(&svg, e))?
    };
    if let Some(end) = text.find('>') {
        text.insert_str(end + 1, &format!("\n{}", geometry.comment()));
    }
    write_atomically(&svg, |w| w.write_all(text.as_bytes()))?;

    Ok(vec![png, svg])
}

/// Registers DejaVu Sans as plotters' `"sans-serif"` font, once per process.
fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(Error::Other(
            "cannot draw plots: the embedded DejaVu Sans font could not be loaded".into(),
        ))
    }
}

/// `stem` with `suffix` appended (not replacing an existing extension).
fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut s: OsString = stem.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// The drawable runs of points of each series and the axis ranges.
struct Prepared {
    /// Per series, its maximal runs of drawable points (a skipped point breaks a line).
    runs: Vec<Vec<Vec<(f64, f64)>>>,
    /// The box marks that can be drawn.
    boxes: Vec<BoxMark>,
    /// The reference lines that can be drawn.
    lines: Vec<RefLine>,
    /// The spreads, reduced to their drawable bars and single values.
    spreads: Vec<Spread>,
    x: Range<f64>,
    y: Range<f64>,
}

/// Filters the points (finite; `> 0` on a log axis), splits the series into runs at the
/// skipped points and computes padded axis ranges.
fn prepare(plot: &Plot) -> Prepared {
    let ok_x = |x: f64| x.is_finite() && (!plot.x_log || x > 0.0);
    let ok_y = |y: f64| y.is_finite() && (!plot.y_log || y > 0.0);
    let keep = |&(x, y): &(f64, f64)| ok_x(x) && ok_y(y);
    let runs: Vec<Vec<Vec<(f64, f64)>>> = plot
        .series
        .iter()
        .map(|s| {
            s.points
                .split(|p| !keep(p))
                .filter(|run| !run.is_empty())
                .map(<[(f64, f64)]>::to_vec)
                .collect()
        })
        .collect();
    let boxes: Vec<BoxMark> = plot
        .boxes
        .iter()
        .filter(|b| ok_x(b.x) && ok_y(b.y) && ok_y(b.y_low) && ok_y(b.y_high))
        .cloned()
        .collect();
    let lines: Vec<RefLine> = plot
        .lines
        .iter()
        .filter(|l| if l.vertical { ok_x(l.at) } else { ok_y(l.at) })
        .cloned()
        .collect();
    let spreads: Vec<Spread> = plot
        .spreads
        .iter()
        .map(|sp| Spread {
            series: sp.series,
            bars: sp
                .bars
                .iter()
                .copied()
                .filter(|&(x, lo, hi)| ok_x(x) && ok_y(lo) && ok_y(hi))
                .collect(),
            singles: sp.singles.iter().copied().filter(|p| keep(p)).collect(),
        })
        .collect();
    let spread_points = || {
        spreads.iter().flat_map(|s| {
            s.bars
                .iter()
                .flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)])
                .chain(s.singles.iter().copied())
        })
    };
    let all = || runs.iter().flatten().flatten();
    let x = bounds(
        all()
            .map(|p| p.0)
            .chain(boxes.iter().map(|b| b.x))
            .chain(lines.iter().filter(|l| l.vertical).map(|l| l.at))
            .chain(spread_points().map(|p| p.0)),
    );
    let y = bounds(
        all()
            .map(|p| p.1)
            .chain(boxes.iter().flat_map(|b| [b.y_low, b.y_high]))
            .chain(lines.iter().filter(|l| !l.vertical).map(|l| l.at))
            .chain(spread_points().map(|p| p.1)),
    );
    Prepared {
        x: if plot.x_log {
            pad_log(x)
        } else {
            pad_linear(x)
        },
        y: if plot.y_log {
            pad_log(y)
        } else {
            pad_linear(y)
        },
        runs,
        boxes,
        lines,
        spreads,
    }
}

/// Minimum and maximum of the values, `None` if there are none.
fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// A linear axis range around `[lo, hi]` with 5 % margins; `0..1` when empty, a unit-scaled
/// window when all values are equal.
fn pad_linear(b: Option<(f64, f64)>) -> Range<f64> {
    let Some((lo, hi)) = b else {
        return 0.0..1.0;
    };
    let span = hi - lo;
    if span > 0.0 && span.is_finite() {
        let m = 0.05 * span;
        let (a, b) = (lo - m, hi + m);
        if a.is_finite() && b.is_finite() {
            return a..b;
        }
        return lo..hi;
    }
    if span > 0.0 {
        // The span overflows: no margins.
        return lo..hi;
    }
    let m = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
    (lo - m)..(hi + m)
}

/// A log axis range around `[lo, hi]` (both > 0) with margins; `1..10` when empty, a decade
/// either side when all values are equal.
fn pad_log(b: Option<(f64, f64)>) -> Range<f64> {
    let Some((lo, hi)) = b else {
        return 1.0..10.0;
    };
    if hi > lo {
        let f = (hi / lo).powf(0.05).max(1.0 + 1e-12);
        let (a, b) = (lo / f, hi * f);
        if a > 0.0 && b.is_finite() {
            return a..b;
        }
        return lo..hi;
    }
    let (a, b) = (lo / 10.0, hi * 10.0);
    if a > 0.0 && b.is_finite() {
        a..b
    } else {
        lo..hi
    }
}

/// `floor(log10(v))` for `v > 0`, robust to the rounding of exact powers of ten.
fn exponent(v: f64) -> i32 {
    (v.log10() + 1e-9).floor() as i32
}

/// Ticks of a linear axis over `[lo, hi]`: multiples of a step of 1, 2 or 5 times a power of
/// ten giving 4 to 12 ticks, with their labels in one format (see [`linear_labels`]).
fn linear_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<String>) {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite() && lo.is_finite()) {
        let t: Vec<f64> = [lo, hi].into_iter().filter(|v| v.is_finite()).collect();
        let l = t.iter().map(|v| significant(*v, 4)).collect();
        return (t, l);
    }
    let raw = span / 6.0;
    let p = 10f64.powi(exponent(raw));
    let m = raw / p;
    let step = p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    let (k0, k1) = ((lo / step - 1e-9).ceil(), (hi / step + 1e-9).floor());
    if !(k0.is_finite() && k1.is_finite() && k1 >= k0 && k1 - k0 < 100.0) {
        let t = vec![lo, hi];
        let l = t.iter().map(|v| significant(*v, 4)).collect();
        return (t, l);
    }
    let ticks: Vec<f64> = (0..=(k1 - k0) as i64)
        .map(|k| (k0 + k as f64) * step)
        .collect();
    let labels = linear_labels(&ticks, step);
    (ticks, labels)
}

/// Labels of linear-axis ticks `step` apart, in one format for the whole axis: fixed-point with
/// the decimals the step needs while the largest value lies in [1e-3, 1e5), otherwise the
/// mantissa over one common exponent (`0.5e-6`, `1.0e-6`, …); zero reads `0` there.
fn linear_labels(ticks: &[f64], step: f64) -> Vec<String> {
    let big = ticks.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let s = exponent(step);
    if big == 0.0 || (1e-3..1e5).contains(&big) {
        let d = (-s).max(0) as usize;
        ticks
            .iter()
            .map(|v| no_negative_zero(format!("{v:.d$}")))
            .collect()
    } else {
        let e = exponent(big);
        let d = (e - s).clamp(0, 12) as usize;
        let scale = 10f64.powi(e);
        ticks
            .iter()
            .map(|v| {
                if v.abs() < 1e-6 * step {
                    "0".to_string()
                } else {
                    no_negative_zero(format!("{:.d$}e{e}", v / scale))
                }
            })
            .collect()
    }
}

/// Mantissas of the tick sets tried on a log axis, coarsest first.
const LOG_SETS: [&[f64]; 5] = [
    &[1.0],
    &[1.0, 2.0, 5.0],
    &[1.0, 2.0, 3.0, 5.0],
    &[1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0],
    &[1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
];

/// Ticks of a log axis over `[lo, hi]` (both > 0): the coarsest set of [`LOG_SETS`] that gives
/// at least four ticks (decades alone count with three over more than four decades; every n-th
/// decade when there are more than twelve), else linear ticks; labels as plain numbers when every tick lies in [1e-4, 1e5),
/// otherwise as `2e-6`.
fn log_ticks(lo: f64, hi: f64) -> (Vec<f64>, Vec<String>) {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return linear_ticks(lo, hi);
    }
    let (e0, e1) = (exponent(lo) - 1, exponent(hi) + 1);
    let inside = |v: &f64| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9);
    let mut ticks: Vec<f64> = Vec::new();
    for (k, set) in LOG_SETS.iter().enumerate() {
        ticks = (e0..=e1)
            .flat_map(|e| set.iter().map(move |m| m * 10f64.powi(e)))
            .filter(inside)
            .collect();
        if ticks.len() >= 4 || (k == 0 && ticks.len() >= 3 && hi / lo > 1e4) {
            break;
        }
    }
    if ticks.len() < 2 {
        let (t, _) = linear_ticks(lo, hi);
        let t: Vec<f64> = t.into_iter().filter(|v| *v > 0.0).collect();
        if t.len() >= 2 {
            let labels = t.iter().map(|v| significant(*v, 4)).collect();
            return (t, labels);
        }
    }
    if ticks.len() > 12 {
        let n = ticks.len().div_ceil(10);
        ticks = ticks.into_iter().step_by(n).collect();
    }
    let plain = ticks.iter().all(|v| (1e-4..1e5).contains(v));
    let labels = ticks
        .iter()
        .map(|&v| {
            if plain {
                significant(v, 3)
            } else {
                scientific(v, 3)
            }
        })
        .collect();
    (ticks, labels)
}

/// `v` with `sig` significant digits, trailing zeros removed (for log-axis ticks).
fn significant(v: f64, sig: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor();
    if (-4.0..5.0).contains(&e) {
        let decimals = (sig as f64 - 1.0 - e).max(0.0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        scientific(v, sig)
    }
}

/// `v` as `m e x` with at most `sig` significant digits, trailing zeros removed (`2e-6`).
fn scientific(v: f64, sig: usize) -> String {
    let s = format!("{v:.*e}", sig.saturating_sub(1));
    match s.split_once('e') {
        Some((m, x)) if m.contains('.') => {
            format!("{}e{x}", m.trim_end_matches('0').trim_end_matches('.'))
        }
        _ => s,
    }
}

/// Removes the sign of a label that reads as minus zero (`"-0.0"` → `"0.0"`, `"-0.0e-6"` →
/// `"0.0e-6"`).
fn no_negative_zero(s: String) -> String {
    let zero = |rest: &str| {
        let mantissa = rest.split('e').next().unwrap_or(rest);
        mantissa.parse::<f64>() == Ok(0.0)
    };
    match s.strip_prefix('-') {
        Some(rest) if zero(rest) => rest.to_string(),
        _ => s,
    }
}

/// One axis: its range, scale and ticks. Plotters draws the ticks it returns as key points,
/// with their labels, and no minor grid.
#[derive(Clone, Debug)]
struct Axis {
    range: Range<f64>,
    log: bool,
    ticks: Vec<f64>,
    labels: Vec<String>,
}

impl Axis {
    fn new(range: Range<f64>, log: bool) -> Axis {
        let (ticks, labels) = if log {
            log_ticks(range.start, range.end)
        } else {
            linear_ticks(range.start, range.end)
        };
        Axis {
            range,
            log,
            ticks,
            labels,
        }
    }

    /// Where `v` lies along the axis, 0 at its start and 1 at its end.
    fn fraction(&self, v: f64) -> f64 {
        let (a, b, v) = if self.log {
            (self.range.start.ln(), self.range.end.ln(), v.ln())
        } else {
            (self.range.start, self.range.end, v)
        };
        (v - a) / (b - a)
    }
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        // Far-off values are clamped a few axis lengths out, where they are clipped anyway.
        let f = self.fraction(*v);
        let f = if f.is_nan() { 0.0 } else { f.clamp(-4.0, 5.0) };
        limit.0 + ((limit.1 - limit.0) as f64 * f).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        match hint.weight() {
            KeyPointWeight::Bold => self.ticks.clone(),
            KeyPointWeight::Any => Vec::new(),
        }
    }

    fn range(&self) -> Range<f64> {
        self.range.clone()
    }
}

impl ValueFormatter<f64> for Axis {
    fn format_ext(&self, v: &f64) -> String {
        // The label of the tick at v (key points are the ticks themselves).
        let k = self
            .ticks
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - v).abs().total_cmp(&(b.1 - v).abs()))
            .map(|(k, _)| k);
        match k {
            Some(k) => self.labels[k].clone(),
            None => significant(*v, 3),
        }
    }
}

/// How series `i` of `plot` is drawn.
fn style_of(plot: &Plot, i: usize) -> Style {
    plot.styles.get(i).copied().unwrap_or(plot.style)
}

/// Colour of series `i`.
fn colour(i: usize) -> RGBColor {
    match COLOURS.get(i) {
        Some(&c) => c,
        None => {
            let c = Palette99::pick(i).to_rgba();
            RGBColor(c.0, c.1, c.2)
        }
    }
}

/// The sample drawn beside a legend entry.
#[derive(Clone, Copy)]
enum Swatch {
    Line(RGBColor),
    Marker(RGBColor),
    LineMarker(RGBColor),
    Box,
    Dashed(RGBColor),
}

/// A pixel rectangle `[left, top, right, bottom]`.
type PixelRect = [i32; 4];

/// Where the plot area and the legend went (pixels), for the SVG's geometry comment.
struct Geometry {
    area: PixelRect,
    legend: Option<PixelRect>,
}

impl Geometry {
    fn comment(&self) -> String {
        let r = |r: &PixelRect| format!("{} {} {} {}", r[0], r[1], r[2], r[3]);
        format!(
            "<!-- grainfall-plot area=\"{}\" legend=\"{}\" -->",
            r(&self.area),
            self.legend.as_ref().map_or("none".to_string(), r)
        )
    }
}

/// What the legend must not cover, in pixels: points (markers included through the
/// clearance), line segments, box marks and spreads; reference lines only count when nothing else is
/// free.
#[derive(Default)]
struct Obstacles {
    points: Vec<(f64, f64)>,
    segments: Vec<((f64, f64), (f64, f64))>,
    rects: Vec<[f64; 4]>,
    soft: Vec<((f64, f64), (f64, f64))>,
}

impl Obstacles {
    /// (hard hits, soft hits) of the rectangle `r` grown by the clearance.
    fn hits(&self, r: PixelRect) -> (usize, usize) {
        let c = CLEARANCE;
        let g = [
            r[0] as f64 - c,
            r[1] as f64 - c,
            r[2] as f64 + c,
            r[3] as f64 + c,
        ];
        let inside = |p: &(f64, f64)| p.0 >= g[0] && p.0 <= g[2] && p.1 >= g[1] && p.1 <= g[3];
        let hard = self.points.iter().filter(|p| inside(p)).count()
            + self
                .segments
                .iter()
                .filter(|s| segment_meets_rect(s.0, s.1, g))
                .count()
            + self
                .rects
                .iter()
                .filter(|b| b[0] <= g[2] && b[2] >= g[0] && b[1] <= g[3] && b[3] >= g[1])
                .count();
        let soft = self
            .soft
            .iter()
            .filter(|s| segment_meets_rect(s.0, s.1, g))
            .count();
        (hard, soft)
    }
}

/// Whether the segment from `a` to `b` meets the rectangle `r` = [left, top, right, bottom]
/// (Liang–Barsky clipping).
fn segment_meets_rect(a: (f64, f64), b: (f64, f64), r: [f64; 4]) -> bool {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - r[0]),
        (dx, r[2] - a.0),
        (-dy, a.1 - r[1]),
        (dy, r[3] - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                if t > t1 {
                    return false;
                }
                t0 = t0.max(t);
            } else {
                if t < t0 {
                    return false;
                }
                t1 = t1.min(t);
            }
        }
    }
    true
}

/// Splits `text` into lines (at `\n`, then between words) no wider than `width` pixels in
/// `style`.
fn wrap<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    style: &TextStyle,
    width: u32,
) -> Vec<String> {
    let fits = |s: &str| {
        area.estimate_text_size(s, style)
            .map_or(true, |(w, _)| w <= width)
    };
    let mut out = Vec::new();
    for para in text.lines() {
        let mut line = String::new();
        for word in para.split_whitespace() {
            let candidate = if line.is_empty() {
                word.to_string()
            } else {
                format!("{line} {word}")
            };
            if fits(&candidate) || line.is_empty() {
                line = candidate;
            } else {
                out.push(std::mem::replace(&mut line, word.to_string()));
            }
        }
        out.push(line);
    }
    out
}

/// Draws the whole figure on `root` and presents it; returns where the plot area and the
/// legend went.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &Plot,
    data: &Prepared,
) -> std::result::Result<Geometry, String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let (w, h) = root.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);

    // Title: centred on top, its font shrunk until it fits the width.
    let mut top = 10;
    if !plot.title.is_empty() {
        let mut size = 24.0;
        let mut style = TextStyle::from((FONT, size).into_font());
        while size > 13.0
            && root
                .estimate_text_size(plot.title, &style)
                .is_ok_and(|(tw, _)| tw as i32 > w - 40)
        {
            size -= 1.0;
            style = TextStyle::from((FONT, size).into_font());
        }
        let style = style.pos(Pos::new(HPos::Center, VPos::Top));
        root.draw_text(plot.title, &style, (w / 2, 12))
            .map_err(err)?;
        top = 12 + size as i32 + 10;
    }

    // Footnote: under everything, wrapped to the width.
    let note_style = TextStyle::from((FONT, SMALL).into_font()).color(&RGBColor(60, 60, 60));
    let note = if plot.note.trim().is_empty() {
        Vec::new()
    } else {
        wrap(root, plot.note, &note_style, (w - 40) as u32)
    };
    let line_h = SMALL as i32 + 4;
    let bottom = if note.is_empty() {
        0
    } else {
        note.len() as i32 * line_h + 12
    };
    for (k, line) in note.iter().enumerate() {
        root.draw_text(line, &note_style, (20, h - bottom + 4 + k as i32 * line_h))
            .map_err(err)?;
    }
    let body = root.clone().shrink((0, top), (w, h - top - bottom));

    // Legend entries and the legend's size.
    let mut entries: Vec<(String, Swatch)> = Vec::new();
    for (i, s) in plot.series.iter().enumerate() {
        if s.label.is_empty() {
            continue;
        }
        let c = colour(i);
        let single = data.runs[i].iter().all(|r| r.len() == 1) && !data.runs[i].is_empty();
        let sw = match style_of(plot, i) {
            Style::Points => Swatch::Marker(c),
            Style::LinePoints => Swatch::LineMarker(c),
            Style::Line if single => Swatch::Marker(c),
            Style::Line => Swatch::Line(c),
        };
        entries.push((s.label.clone(), sw));
    }
    if !plot.boxes_label.is_empty() && !data.boxes.is_empty() {
        entries.push((plot.boxes_label.to_string(), Swatch::Box));
    }
    for (k, l) in data.lines.iter().enumerate() {
        if !l.label.is_empty() {
            entries.push((
                l.label.clone(),
                Swatch::Dashed(LINE_COLOURS[k % LINE_COLOURS.len()]),
            ));
        }
    }
    let legend_style = TextStyle::from((FONT, SMALL).into_font());
    let text_w = entries
        .iter()
        .map(|(l, _)| root.estimate_text_size(l, &legend_style).map_or(0, |s| s.0))
        .max()
        .unwrap_or(0) as i32;
    let legend_size = (
        10 + 28 + 8 + text_w + 12,
        8 + LEGEND_ROW * entries.len() as i32 + 4,
    );

    let x_axis = Axis::new(data.x.clone(), plot.x_log);
    let y_axis = Axis::new(data.y.clone(), plot.y_log);
    let build = |area: &DrawingArea<DB, Shift>| {
        ChartBuilder::on(area)
            .margin(15)
            .margin_right(30)
            .x_label_area_size(60)
            .y_label_area_size(100)
            .build_cartesian_2d(x_axis.clone(), y_axis.clone())
            .map_err(err)
    };

    // First try the legend inside the full-width plot area; building a chart draws nothing.
    let mut chart = build(&body)?;
    let mut legend_at: Option<PixelRect> = None;
    if !entries.is_empty() {
        let obstacles = obstacles(&chart, plot, data);
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let (lw, lh) = legend_size;
        let (l, t, r, b) = (
            xr.start + 10,
            yr.start + 10,
            xr.end - 10 - lw,
            yr.end - 10 - lh,
        );
        let (cx, cy) = ((xr.start + xr.end - lw) / 2, (yr.start + yr.end - lh) / 2);
        if r >= l && b >= t {
            let places = [
                (r, t),
                (l, t),
                (r, b),
                (l, b),
                (cx, t),
                (cx, b),
                (r, cy),
                (l, cy),
            ];
            let best = places
                .iter()
                .map(|&(x, y)| [x, y, x + lw, y + lh])
                .map(|rect| (obstacles.hits(rect), rect))
                .filter(|((hard, _), _)| *hard == 0)
                .min_by_key(|((_, soft), _)| *soft);
            legend_at = best.map(|(_, rect)| rect);
        }
        if legend_at.is_none() {
            // Nowhere free inside: a column to the right of a narrower plot area.
            let (lw, lh) = legend_size;
            let (left, _) = body.split_horizontally(w - lw - 20);
            chart = build(&left)?;
            let (xr, yr) = chart.plotting_area().get_pixel_range();
            let x0 = xr.end + 30 - 15 + 5;
            legend_at = Some([x0, yr.start, x0 + lw, yr.start + lh]);
        }
    }
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let area = [xr.start, yr.start, xr.end, yr.end];

    chart
        .configure_mesh()
        .x_desc(plot.x_label)
        .y_desc(plot.y_label)
        .axis_desc_style((FONT, 19))
        .label_style((FONT, SMALL))
        .bold_line_style(RGBColor(225, 225, 225))
        .draw()
        .map_err(err)?;

    // Spreads under the series: faint single values, then error bars with caps.
    for sp in &data.spreads {
        let c = colour(sp.series);
        chart
            .draw_series(
                sp.singles
                    .iter()
                    .map(|&p| Circle::new(p, 3, c.mix(0.3).filled())),
            )
            .map_err(err)?;
        chart
            .draw_series(
                sp.bars
                    .iter()
                    .map(|&(x, lo, hi)| PathElement::new([(x, lo), (x, hi)], c.stroke_width(2))),
            )
            .map_err(err)?;
        for end in [true, false] {
            chart
                .draw_series(sp.bars.iter().map(|&(x, lo, hi)| {
                    EmptyElement::at((x, if end { lo } else { hi }))
                        + Rectangle::new([(-5, -1), (5, 1)], c.filled())
                }))
                .map_err(err)?;
        }
    }
    for (i, runs) in data.runs.iter().enumerate() {
        let c = colour(i);
        let style = style_of(plot, i);
        for run in runs {
            if style == Style::Points || run.len() == 1 {
                chart
                    .draw_series(run.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(err)?;
            } else {
                if style == Style::LinePoints {
                    chart
                        .draw_series(run.iter().map(|&p| Circle::new(p, 4, c.filled())))
                        .map_err(err)?;
                }
                chart
                    .draw_series(LineSeries::new(run.iter().copied(), c.stroke_width(2)))
                    .map_err(err)?;
            }
        }
    }
    // Box marks: a fixed width in pixels, whatever the x scale.
    if !data.boxes.is_empty() {
        let marks = &data.boxes;
        for cap in [true, false] {
            chart
                .draw_series(marks.iter().map(|b| {
                    EmptyElement::at((b.x, if cap { b.y_low } else { b.y_high }))
                        + Rectangle::new([(-7, -1), (7, 1)], BLACK.filled())
                }))
                .map_err(err)?;
        }
        chart
            .draw_series(marks.iter().map(|b| {
                PathElement::new([(b.x, b.y_low), (b.x, b.y_high)], BLACK.stroke_width(1))
            }))
            .map_err(err)?;
        chart
            .draw_series(marks.iter().map(|b| {
                EmptyElement::at((b.x, b.y)) + Rectangle::new([(-8, -3), (8, 3)], BLACK.filled())
            }))
            .map_err(err)?;
    }
    // Reference lines, dashed, across the axis range.
    for (k, l) in data.lines.iter().enumerate() {
        let c = LINE_COLOURS[k % LINE_COLOURS.len()];
        let ends = if l.vertical {
            [(l.at, data.y.start), (l.at, data.y.end)]
        } else {
            [(data.x.start, l.at), (data.x.end, l.at)]
        };
        chart
            .draw_series(DashedLineSeries::new(ends, 8, 5, c.stroke_width(1)))
            .map_err(err)?;
    }

    if let Some([l, t, r, b]) = legend_at {
        root.draw(&Rectangle::new([(l, t), (r, b)], WHITE.filled()))
            .map_err(err)?;
        root.draw(&Rectangle::new([(l, t), (r, b)], BLACK.stroke_width(1)))
            .map_err(err)?;
        for (k, (label, sw)) in entries.iter().enumerate() {
            let y = t + 8 + LEGEND_ROW * k as i32 + LEGEND_ROW / 2;
            let (x0, x1) = (l + 10, l + 38);
            match *sw {
                Swatch::Line(c) => root
                    .draw(&PathElement::new([(x0, y), (x1, y)], c.stroke_width(2)))
                    .map_err(err)?,
                Swatch::Marker(c) => root
                    .draw(&Circle::new(((x0 + x1) / 2, y), 4, c.filled()))
                    .map_err(err)?,
                Swatch::LineMarker(c) => {
                    root.draw(&PathElement::new([(x0, y), (x1, y)], c.stroke_width(2)))
                        .map_err(err)?;
                    root.draw(&Circle::new(((x0 + x1) / 2, y), 4, c.filled()))
                        .map_err(err)?;
                }
                Swatch::Box => root
                    .draw(&Rectangle::new(
                        [(x0 + 6, y - 3), (x1 - 6, y + 3)],
                        BLACK.filled(),
                    ))
                    .map_err(err)?,
                Swatch::Dashed(c) => {
                    for (a, b) in [(x0, x0 + 8), (x0 + 12, x0 + 20), (x0 + 24, x1)] {
                        root.draw(&PathElement::new([(a, y), (b, y)], c.stroke_width(1)))
                            .map_err(err)?;
                    }
                }
            }
            root.draw_text(
                label,
                &legend_style.pos(Pos::new(HPos::Left, VPos::Center)),
                (x1 + 8, y),
            )
            .map_err(err)?;
        }
    }
    root.present().map_err(err)?;
    Ok(Geometry {
        area,
        legend: legend_at,
    })
}

/// The pixels the legend must keep clear of in `chart`.
fn obstacles<DB: DrawingBackend>(
    chart: &ChartContext<DB, Cartesian2d<Axis, Axis>>,
    plot: &Plot,
    data: &Prepared,
) -> Obstacles {
    let px = |p: &(f64, f64)| {
        let (x, y) = chart.backend_coord(p);
        (x as f64, y as f64)
    };
    let mut o = Obstacles::default();
    for (i, runs) in data.runs.iter().enumerate() {
        for run in runs {
            o.points.extend(run.iter().map(px));
            if style_of(plot, i) != Style::Points {
                o.segments
                    .extend(run.windows(2).map(|s| (px(&s[0]), px(&s[1]))));
            }
        }
    }
    for b in &data.boxes {
        let (lo, hi) = (px(&(b.x, b.y_low)), px(&(b.x, b.y_high)));
        o.rects.push([
            lo.0 - 8.0,
            hi.1.min(lo.1) - 3.0,
            lo.0 + 8.0,
            hi.1.max(lo.1) + 3.0,
        ]);
    }
    // Spreads: the single values as points, each error bar as its line and its caps.
    for sp in &data.spreads {
        o.points.extend(sp.singles.iter().map(px));
        for &(x, lo, hi) in &sp.bars {
            let (a, b) = (px(&(x, lo)), px(&(x, hi)));
            o.segments.push((a, b));
            o.rects
                .push([a.0 - 5.0, b.1.min(a.1) - 1.0, a.0 + 5.0, b.1.max(a.1) + 1.0]);
        }
    }
    for l in &data.lines {
        let (a, b) = if l.vertical {
            ((l.at, data.y.start), (l.at, data.y.end))
        } else {
            ((data.x.start, l.at), (data.x.end, l.at))
        };
        o.soft.push((px(&a), px(&b)));
    }
    o
}

/// Draws the corner plot of a posterior into `stem.png` and `stem.svg`: for every pair of
/// parameters, below the diagonal, the 2-D marginal as its 68% (dark) and 95% (light)
/// highest-density regions with the simulated design points as dots; on the diagonal each
/// parameter's 1-D marginal density; above it the pair's correlation in words. Axes are in
/// the prior box's coordinates (log for a log prior), labelled with the parameter's values.
///
/// # Errors
/// An error naming the file when it cannot be drawn or written.
pub fn save_corner(
    post: &crate::analysis::posterior::Posterior,
    stem: &Path,
) -> Result<Vec<PathBuf>> {
    ensure_font()?;
    let png = with_suffix(stem, ".png");
    let svg = with_suffix(stem, ".svg");
    let fail = |path: &Path, what: String| {
        Error::Other(format!("cannot write plot {}: {what}", path.display()))
    };
    let tmp = temp_path_for(&png).ok_or_else(|| fail(&png, "not a file path".into()))?;
    let size = (300 * post.priors.len().max(2) as u32 + 60).min(1000);
    let drawn = {
        let root = BitMapBackend::new(&tmp, (size, size)).into_drawing_area();
        draw_corner(&root, post)
    };
    if let Err(e) = drawn.and_then(|()| fs::rename(&tmp, &png).map_err(|e| e.to_string())) {
        let _ = fs::remove_file(&tmp);
        return Err(fail(&png, e));
    }
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (size, size)).into_drawing_area();
        draw_corner(&root, post).map_err(|e| fail(&svg, e))?;
    }
    write_atomically(&svg, |w| w.write_all(text.as_bytes()))?;
    Ok(vec![png, svg])
}

fn draw_corner<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    post: &crate::analysis::posterior::Posterior,
) -> std::result::Result<(), String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let d = post.priors.len();
    let g = post.cells;
    // Drawn at most 60 cells a side (a finer grid only makes the SVG large).
    let f = g.div_ceil(60);
    let gc = g.div_ceil(f);
    let panels = root.split_evenly((d, d));
    let value = |i: usize, u: f64| significant(post.priors[i].from_unit(u), 3);
    let font = (FONT, SMALL * 0.85);
    for (k, area) in panels.iter().enumerate() {
        let (row, col) = (k / d, k % d);
        if col > row {
            if row == 0 && col == 1 || d > 2 {
                let r = post.correlation[row][col];
                area.draw(&Text::new(
                    format!(
                        "corr({}, {}) = {r:.2}",
                        post.priors[row].name, post.priors[col].name
                    ),
                    (10, 40 + 20 * row as i32),
                    font.into_font(),
                ))
                .map_err(|x| e(&x))?;
            }
            continue;
        }
        let mut cb = ChartBuilder::on(area);
        cb.margin(8)
            .x_label_area_size(if row == d - 1 { 40 } else { 12 })
            .y_label_area_size(if col == 0 && row > 0 { 55 } else { 12 });
        if col == row {
            let hist = post.marginal_hist(col);
            let top = hist.iter().copied().fold(0.0, f64::max) * g as f64 * 1.1;
            let mut chart = cb
                .build_cartesian_2d(0.0..1.0, 0.0..top.max(1e-12))
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_labels(if row == d - 1 { 4 } else { 0 })
                .y_labels(0)
                .x_label_formatter(&|u| value(col, *u))
                .x_desc(if row == d - 1 {
                    post.priors[col].name.as_str()
                } else {
                    ""
                })
                .label_style(font)
                .draw()
                .map_err(|x| e(&x))?;
            chart
                .draw_series(LineSeries::new(
                    hist.iter()
                        .enumerate()
                        .map(|(c, h)| ((c as f64 + 0.5) / g as f64, h * g as f64)),
                    COLOURS[0].stroke_width(2),
                ))
                .map_err(|x| e(&x))?;
            let m = &post.marginals[col];
            for (x, s) in [(m.ci68[0], 1), (m.ci68[1], 1)] {
                let u = post.priors[col].to_unit(x);
                chart
                    .draw_series(LineSeries::new(
                        [(u, 0.0), (u, top)],
                        BLACK.mix(0.6).stroke_width(s),
                    ))
                    .map_err(|x| e(&x))?;
            }
            continue;
        }
        // Below the diagonal: x is parameter `col`, y parameter `row`.
        let pair = post.pair(col, row);
        let mut coarse = vec![0.0; gc * gc];
        for a in 0..g {
            for b in 0..g {
                coarse[(a / f) * gc + b / f] += pair[a * g + b];
            }
        }
        let mut sorted = coarse.clone();
        sorted.sort_by(|a, b| b.total_cmp(a));
        let (mut acc, mut t68, mut t95) = (0.0, f64::INFINITY, f64::INFINITY);
        for &m in &sorted {
            acc += m;
            if acc <= 0.6827 || t68.is_infinite() {
                t68 = m;
            }
            if acc <= 0.95 || t95.is_infinite() {
                t95 = m;
            }
        }
        let mut chart = cb
            .build_cartesian_2d(0.0..1.0, 0.0..1.0)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(if row == d - 1 { 4 } else { 0 })
            .y_labels(if col == 0 { 4 } else { 0 })
            .x_label_formatter(&|u| value(col, *u))
            .y_label_formatter(&|u| value(row, *u))
            .x_desc(if row == d - 1 {
                post.priors[col].name.as_str()
            } else {
                ""
            })
            .y_desc(if col == 0 {
                post.priors[row].name.as_str()
            } else {
                ""
            })
            .label_style(font)
            .draw()
            .map_err(|x| e(&x))?;
        let w = f as f64 / g as f64;
        chart
            .draw_series(coarse.iter().enumerate().filter_map(|(k, &m)| {
                let colour = if m >= t68 {
                    COLOURS[0].mix(0.85)
                } else if m >= t95 {
                    COLOURS[0].mix(0.35)
                } else {
                    return None;
                };
                let (a, b) = ((k / gc) as f64 * w, (k % gc) as f64 * w);
                Some(Rectangle::new([(a, b), (a + w, b + w)], colour.filled()))
            }))
            .map_err(|x| e(&x))?;
        chart
            .draw_series(post.samples.iter().map(|(v, _)| {
                let x = post.priors[col].to_unit(v[col]);
                let y = post.priors[row].to_unit(v[row]);
                Circle::new((x, y), 2, BLACK.filled())
            }))
            .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU64, Ordering};

    fn temp_dir(tag: &str) -> PathBuf {
        static K: AtomicU64 = AtomicU64::new(0);
        let d = std::env::temp_dir().join(format!(
            "grainfall-plot-{tag}-{}-{}",
            std::process::id(),
            K.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn check_files(paths: &[PathBuf], labels: &[&str]) {
        assert_eq!(paths.len(), 2);
        let png = fs::read(&paths[0]).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        assert!(png.len() > 5000, "PNG only {} bytes", png.len());
        let svg = fs::read_to_string(&paths[1]).unwrap();
        assert!(svg.contains("<svg"));
        for l in labels {
            assert!(svg.contains(l), "SVG lacks {l}");
        }
    }

    #[test]
    fn line_and_points_plots() {
        let dir = temp_dir("basic");
        let a = Series {
            label: "kinetic".into(),
            points: (0..200)
                .map(|i| (i as f64 * 1e-3, (i as f64 * 0.05).sin()))
                .collect(),
        };
        let b = Series {
            label: "potential".into(),
            points: (0..200)
                .map(|i| (i as f64 * 1e-3, (i as f64 * 0.05).cos()))
                .chain([(f64::NAN, 1.0), (0.1, f64::INFINITY)])
                .collect(),
        };
        let series = [a, b];
        let mut plot = Plot {
            title: "Energies",
            x_label: "time (s)",
            y_label: "energy (J)",
            series: &series,
            style: Style::Line,
            y_log: false,
            ..Default::default()
        };
        let paths = save(&plot, &dir.join("energy")).unwrap();
        assert_eq!(paths, [dir.join("energy.png"), dir.join("energy.svg")]);
        check_files(
            &paths,
            &["time (s)", "energy (J)", "kinetic", "potential", "Energies"],
        );

        plot.style = Style::Points;
        plot.x_label = "overlap (mm)";
        let paths = save(&plot, &dir.join("points.v1")).unwrap();
        assert_eq!(paths[0], dir.join("points.v1.png"));
        check_files(&paths, &["overlap (mm)", "energy (J)"]);

        // Log scale (non-positive values skipped).
        plot.y_log = true;
        plot.style = Style::Line;
        let paths = save(&plot, &dir.join("log")).unwrap();
        check_files(&paths, &["overlap (mm)", "kinetic"]);

        // DEM scales: microseconds and micrometres.
        let tiny = [Series {
            label: "overlap".into(),
            points: (0..50)
                .map(|i| (i as f64 * 2e-7, 1e-6 * (i as f64 * 0.1).sin()))
                .collect(),
        }];
        let plot = Plot {
            title: "Impact",
            x_label: "time (s)",
            y_label: "overlap (m)",
            series: &tiny,
            style: Style::Line,
            y_log: false,
            ..Default::default()
        };
        let paths = save(&plot, &dir.join("tiny")).unwrap();
        check_files(&paths, &["time (s)", "overlap (m)", "e-6"]);

        // Only the output files are left behind.
        let mut names: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(
            names,
            [
                "energy.png",
                "energy.svg",
                "log.png",
                "log.svg",
                "points.v1.png",
                "points.v1.svg",
                "tiny.png",
                "tiny.svg",
            ]
        );
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn degenerate_data() {
        let dir = temp_dir("degenerate");
        let cases: Vec<Vec<Series>> = vec![
            vec![],
            vec![Series::default()],
            vec![Series {
                label: "one".into(),
                points: vec![(1.0, 2.0)],
            }],
            vec![Series {
                label: "".into(),
                points: vec![(0.0, 0.0), (0.0, 0.0)],
            }],
            vec![Series {
                label: "flat".into(),
                points: vec![(0.0, 5.0), (1.0, 5.0)],
            }],
            vec![Series {
                label: "nan".into(),
                points: vec![(f64::NAN, f64::NAN)],
            }],
            vec![Series {
                label: "neg".into(),
                points: vec![(0.0, -1.0), (1.0, 0.0)],
            }],
        ];
        for (k, series) in cases.iter().enumerate() {
            for y_log in [false, true] {
                for style in [Style::Line, Style::Points] {
                    let plot = Plot {
                        title: "",
                        x_label: "x (m)",
                        y_label: "y (N)",
                        series,
                        style,
                        y_log,
                        ..Default::default()
                    };
                    let stem = dir.join(format!("case{k}-{y_log}-{style:?}"));
                    let paths = save(&plot, &stem).unwrap_or_else(|e| panic!("case {k}: {e}"));
                    check_files(&paths, &["x (m)", "y (N)"]);
                }
            }
        }
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn linear_ticks_are_nice_and_share_one_format() {
        let (t, l) = linear_ticks(0.0, 1.0);
        assert_eq!(l, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        assert_eq!(t.len(), 6);
        let (_, l) = linear_ticks(-1.0, 1.0);
        assert!(l.contains(&"0.0".to_string()), "{l:?}");
        assert!(!l.iter().any(|s| s == "-0.0"), "{l:?}");
        let (_, l) = linear_ticks(0.0, 1000.0);
        assert_eq!(l, ["0", "200", "400", "600", "800", "1000"]);
        let (_, l) = linear_ticks(0.0, 4e-6);
        assert_eq!(
            l,
            ["0", "0.5e-6", "1.0e-6", "1.5e-6", "2.0e-6", "2.5e-6", "3.0e-6", "3.5e-6", "4.0e-6"]
        );
        let (_, l) = linear_ticks(0.0, 4e6);
        assert_eq!(l[1], "0.5e6");
        // A narrow window far from zero: enough decimals to tell the ticks apart.
        let (_, l) = linear_ticks(39.28, 39.33);
        assert_eq!(l, ["39.28", "39.29", "39.30", "39.31", "39.32", "39.33"]);
        // Every label distinct, in every case above and for odd spans.
        for (lo, hi) in [
            (0.0, 1.0),
            (-3.7, 12.1),
            (1e5, 1e5 + 1.0),
            (0.00191, 0.00524),
            (-2e-9, 7e-9),
        ] {
            let (t, l) = linear_ticks(lo, hi);
            assert!(t.len() >= 4 && t.len() <= 12, "{lo}..{hi}: {t:?}");
            assert!(t.iter().all(|v| *v >= lo && *v <= hi), "{lo}..{hi}: {t:?}");
            for i in 1..l.len() {
                assert_ne!(l[i - 1], l[i], "{lo}..{hi}: {l:?}");
            }
        }
    }

    #[test]
    fn log_ticks_label_axes_of_less_than_a_decade() {
        // The quick sweep's beta axis (0.002 … 0.005, padded) had no labels at all before.
        let (t, l) = log_ticks(0.0019, 0.0053);
        assert_eq!(l, ["0.002", "0.003", "0.004", "0.005"]);
        assert_eq!(t.len(), 4);
        // The paper's betas, 0.0005 … 0.005.
        let (_, l) = log_ticks(0.00045, 0.0056);
        assert_eq!(l, ["0.0005", "0.001", "0.002", "0.005"]);
        // Many decades: decades only, at most ten labels.
        let (_, l) = log_ticks(1e-12, 1e3);
        assert!(l.len() >= 3 && l.len() <= 10, "{l:?}");
        assert!(l.iter().all(|s| s.starts_with('1')), "{l:?}");
        let (_, l) = log_ticks(0.9, 1200.0);
        assert_eq!(l, ["1", "10", "100", "1000"]);
        // Two decades: 1-2-5 steps rather than three lonely decades.
        let (_, l) = log_ticks(0.00045, 0.11);
        assert_eq!(
            l,
            ["0.0005", "0.001", "0.002", "0.005", "0.01", "0.02", "0.05", "0.1"]
        );
        // A sliver of a decade still gets labelled ticks.
        let (t, l) = log_ticks(1.001, 1.009);
        assert!(t.len() >= 2, "{t:?} {l:?}");
        assert_eq!(significant(0.09999999999999999, 3), "0.1");
        assert_eq!(significant(1e-7, 3), "1e-7");
        assert_eq!(significant(2.0e8, 3), "2e8");
        assert_eq!(significant(1000.0, 3), "1000");
    }

    #[test]
    fn per_series_styles_and_reference_lines() {
        let dir = temp_dir("styles");
        let curve = Series {
            label: "curve".into(),
            points: (0..100).map(|i| (i as f64, (i as f64).sqrt())).collect(),
        };
        let samples = Series {
            label: "samples".into(),
            points: vec![(0.0, 0.0), (49.0, 7.0), (99.0, 9.9)],
        };
        let lines = [RefLine {
            label: "mark".into(),
            vertical: true,
            at: 120.0,
        }];
        let plot = Plot {
            title: "styles",
            x_label: "x (m)",
            y_label: "y (m)",
            series: &[curve, samples],
            style: Style::LinePoints,
            styles: &[Style::Line, Style::Points],
            lines: &lines,
            note: "a note",
            ..Default::default()
        };
        let paths = save(&plot, &dir.join("s")).unwrap();
        let svg = fs::read_to_string(&paths[1]).unwrap();
        // The curve has no markers: only the 3 samples and the legend's marker are circles.
        assert_eq!(svg.matches("<circle").count(), 3 + 1, "{svg}");
        // The reference line widens the x axis to show it.
        assert!(svg.contains("a note") && svg.contains("mark"));
        assert!(
            svg.contains(">\n120\n<") || svg.contains(">120<"),
            "no tick at 120"
        );
        let _ = fs::remove_dir_all(&dir);
    }

    /// The numbers of attribute `key` in the SVG tag `tag` (e.g. `cx="12"`).
    fn attr(tag: &str, key: &str) -> Option<f64> {
        let k = format!(" {key}=\"");
        let i = tag.find(&k)? + k.len();
        tag[i..].split('"').next()?.parse().ok()
    }

    /// The legend frame `[l, t, r, b]` of an SVG's geometry comment.
    fn legend_of(svg: &str) -> [f64; 4] {
        let i = svg.find("legend=\"").unwrap() + 8;
        let v: Vec<f64> = svg[i..]
            .split('"')
            .next()
            .unwrap()
            .split(' ')
            .map(|x| x.parse().unwrap())
            .collect();
        [v[0], v[1], v[2], v[3]]
    }

    #[test]
    fn the_legend_keeps_clear_of_spreads() {
        let dir = temp_dir("spreads");
        // A line along the bottom and an unlabelled point at the top centre leave the top-right
        // corner free, where the legend goes first.
        let series = [
            Series {
                label: "mean".into(),
                points: vec![(0.0, 0.0), (10.0, 0.0)],
            },
            Series {
                label: String::new(),
                points: vec![(5.0, 10.0)],
            },
        ];
        let bare = Plot {
            x_label: "x (m)",
            y_label: "y (m)",
            series: &series,
            ..Default::default()
        };
        let paths = save(&bare, &dir.join("bare")).unwrap();
        let free = legend_of(&fs::read_to_string(&paths[1]).unwrap());
        // Now single values fill that corner and an SD bar crosses it.
        let spreads = [Spread {
            series: 0,
            bars: vec![(9.0, 5.0, 10.0)],
            singles: (0..=16)
                .flat_map(|i| (0..=16).map(move |j| (6.0 + 0.25 * i as f64, 6.0 + 0.25 * j as f64)))
                .collect(),
        }];
        let plot = Plot {
            spreads: &spreads,
            ..bare
        };
        let paths = save(&plot, &dir.join("spread")).unwrap();
        let svg = fs::read_to_string(&paths[1]).unwrap();
        let lg = legend_of(&svg);
        assert_ne!(lg, free, "the legend stayed on the spread");
        // No marker and no SD bar (stroke width 2) lies under the legend's frame.
        let frame = svg
            .find(&format!("x=\"{}\" y=\"{}\"", lg[0], lg[1]))
            .unwrap();
        let mut singles = 0;
        for tag in svg[..frame].split('<').skip(1) {
            if tag.starts_with("circle") {
                let (cx, cy, r) = (
                    attr(tag, "cx").unwrap(),
                    attr(tag, "cy").unwrap(),
                    attr(tag, "r").unwrap(),
                );
                singles += 1;
                assert!(
                    cx + r < lg[0] || cx - r > lg[2] || cy + r < lg[1] || cy - r > lg[3],
                    "the legend {lg:?} covers the marker at ({cx}, {cy})"
                );
            }
            if tag.starts_with("polyline") && tag.contains("stroke-width=\"2\"") {
                let i = tag.find("points=\"").unwrap() + 8;
                let pts: Vec<(f64, f64)> = tag[i..]
                    .split('"')
                    .next()
                    .unwrap()
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect();
                for w in pts.windows(2) {
                    assert!(
                        !segment_meets_rect(w[0], w[1], lg),
                        "the legend {lg:?} covers the line {w:?}"
                    );
                }
            }
        }
        // The 289 single values and the unlabelled point were all drawn before the legend.
        assert_eq!(singles, 17 * 17 + 1);
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn segments_and_rectangles() {
        let r = [0.0, 0.0, 10.0, 10.0];
        assert!(segment_meets_rect((-5.0, 5.0), (15.0, 5.0), r));
        assert!(segment_meets_rect((5.0, 5.0), (6.0, 6.0), r));
        assert!(!segment_meets_rect((-5.0, -5.0), (-1.0, 20.0), r));
        assert!(!segment_meets_rect((11.0, 0.0), (20.0, 10.0), r));
        assert!(segment_meets_rect((-5.0, 15.0), (15.0, -5.0), r));
    }

    #[test]
    fn many_series_get_distinct_colours() {
        let cols: Vec<RGBColor> = (0..30).map(colour).collect();
        for i in 0..cols.len() {
            for j in 0..i {
                assert_ne!(cols[i], cols[j], "series {i} and {j}");
            }
        }
    }

    #[test]
    fn missing_folder_is_an_error_naming_the_file() {
        let dir = temp_dir("missing");
        let series = [Series {
            label: "a".into(),
            points: vec![(0.0, 1.0), (1.0, 2.0)],
        }];
        let plot = Plot {
            title: "t",
            x_label: "x",
            y_label: "y",
            series: &series,
            style: Style::Line,
            y_log: false,
            ..Default::default()
        };
        let e = save(&plot, &dir.join("nope").join("fig"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("fig.png") && e.contains("nope"), "{e}");
        let _ = fs::remove_dir_all(&dir);
    }
}
