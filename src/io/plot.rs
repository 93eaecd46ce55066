//! Plots of x–y data series as PNG (1000 × 700 pixels) and SVG, with [`plotters`].
//!
//! Text uses the embedded DejaVu Sans font (registered once as plotters' `"sans-serif"`
//! family), so no system font is needed. Units are whatever the caller's data are in; put them
//! in the axis labels (e.g. `"time (ms)"`).

use crate::error::{Error, Result};
use crate::io::{temp_path_for, write_atomically};
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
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
    /// Logarithmic y axis. Points with `y <= 0` cannot be shown on it and are skipped.
    pub y_log: bool,
    /// Logarithmic x axis. Points with `x <= 0` cannot be shown on it and are skipped.
    pub x_log: bool,
    /// Box marks drawn over the series (legend entry `boxes_label` when not empty).
    pub boxes: &'a [BoxMark],
    /// Legend text of the box marks.
    pub boxes_label: &'a str,
    /// Error bars and faint single values per series (drawn under the series).
    pub spreads: &'a [Spread],
}

/// Draws `plot` into `stem.png` (1000 × 700 pixels) and `stem.svg` (the extensions are appended
/// to `stem`, so `out/energy` gives `out/energy.png` and `out/energy.svg`).
///
/// Axes carry the labels; each series gets a distinct colour; a legend is drawn when any
/// series has a non-empty label. Empty series, a single point and all-equal values are fine
/// (the axis ranges are padded); non-finite points (and, on a log axis, points with `y <= 0`)
/// are skipped. Each file is written to a temporary file in the same folder and renamed into
/// place.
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
        draw(&root, plot, &data)
    };
    if let Err(e) = drawn.and_then(|()| fs::rename(&tmp, &png).map_err(|e| e.to_string())) {
        let _ = fs::remove_file(&tmp);
        return Err(fail(&png, e));
    }

    // SVG: render into memory, then write atomically.
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (WIDTH, HEIGHT)).into_drawing_area();
        draw(&root, plot, &data).map_err(|e| fail(&svg, e))?;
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
    x: Range<f64>,
    y: Range<f64>,
}

/// Filters the points (finite; `y > 0` on a log axis), splits the series into runs at the
/// skipped points and computes padded axis ranges.
fn prepare(plot: &Plot) -> Prepared {
    let keep = |&(x, y): &(f64, f64)| {
        x.is_finite() && y.is_finite() && (!plot.y_log || y > 0.0) && (!plot.x_log || x > 0.0)
    };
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
    let all = || runs.iter().flatten().flatten();
    let boxes = plot
        .boxes
        .iter()
        .filter(|b| b.x.is_finite() && (!plot.x_log || b.x > 0.0));
    let box_y = boxes
        .clone()
        .flat_map(|b| [b.y_low, b.y_high])
        .filter(|y| y.is_finite() && (!plot.y_log || *y > 0.0));
    let spread_points = plot
        .spreads
        .iter()
        .flat_map(|s| {
            s.bars
                .iter()
                .flat_map(|&(x, lo, hi)| [(x, lo), (x, hi)])
                .chain(s.singles.iter().copied())
        })
        .filter(|p| keep(p));
    let x = bounds(
        all()
            .map(|p| p.0)
            .chain(boxes.map(|b| b.x))
            .chain(spread_points.clone().map(|p| p.0)),
    );
    let y = bounds(
        all()
            .map(|p| p.1)
            .chain(box_y)
            .chain(spread_points.map(|p| p.1)),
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

/// Label of a tick at `v` on a linear axis spanning `range`: fixed-point with as many decimals
/// as the tick spacing (about a tenth of the span) needs, or scientific notation for axes whose
/// values are all below 1e-3 or reach 1e5 in magnitude.
fn linear_tick(v: f64, range: &Range<f64>) -> String {
    let step = ((range.end - range.start) / 10.0).abs();
    let mag = range.start.abs().max(range.end.abs());
    if !(step > 0.0 && step.is_finite() && v.is_finite()) {
        return format!("{v}");
    }
    let s = if (1e-3..1e5).contains(&mag) {
        let decimals = (-step.log10().floor()).clamp(0.0, 12.0) as usize;
        format!("{v:.decimals$}")
    } else if v == 0.0 {
        "0".to_string()
    } else {
        let digits = (v.abs().log10().floor() - step.log10().floor()).clamp(0.0, 12.0) as usize;
        format!("{v:.digits$e}")
    };
    no_negative_zero(s)
}

/// `v` with `sig` significant digits, trailing zeros removed (for log-axis ticks).
fn significant(v: f64, sig: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor();
    if (-3.0..5.0).contains(&e) {
        let decimals = (sig as f64 - 1.0 - e).max(0.0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.*e}", sig.saturating_sub(1));
        match s.split_once('e') {
            Some((m, x)) if m.contains('.') => {
                format!("{}e{x}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}

/// Removes the sign of a label that reads as minus zero (`"-0.0"` → `"0.0"`).
fn no_negative_zero(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) if rest.parse::<f64>() == Ok(0.0) => rest.to_string(),
        _ => s,
    }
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

/// Draws the whole figure on `root` and presents it.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &Plot,
    data: &Prepared,
) -> std::result::Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let (x, y) = (data.x.clone(), data.y.clone());
    match (plot.x_log, plot.y_log) {
        (false, false) => draw_chart(root, plot, data, x, y)?,
        (false, true) => draw_chart(root, plot, data, x, y.log_scale())?,
        (true, false) => draw_chart(root, plot, data, x.log_scale(), y)?,
        (true, true) => draw_chart(root, plot, data, x.log_scale(), y.log_scale())?,
    }
    root.present().map_err(err)
}

/// Draws axes, series and legend with the y coordinate `y` (linear or logarithmic).
fn draw_chart<DB, X, Y>(
    root: &DrawingArea<DB, Shift>,
    plot: &Plot,
    data: &Prepared,
    x: X,
    y: Y,
) -> std::result::Result<(), String>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("{e:?}");
    let mut builder = ChartBuilder::on(root);
    builder
        .margin(20)
        .x_label_area_size(60)
        .y_label_area_size(100);
    if !plot.title.is_empty() {
        builder.caption(plot.title, (FONT, 28));
    }
    let mut chart = builder.build_cartesian_2d(x, y).map_err(err)?;
    // Tick labels readable at any scale (plotters' default prints 1e-6 as "0.0").
    let x_range = data.x.clone();
    let y_range = data.y.clone();
    let y_log = plot.y_log;
    let x_log = plot.x_log;
    let fx = move |v: &f64| {
        if x_log {
            significant(*v, 3)
        } else {
            linear_tick(*v, &x_range)
        }
    };
    let fy = move |v: &f64| {
        if y_log {
            significant(*v, 3)
        } else {
            linear_tick(*v, &y_range)
        }
    };
    chart
        .configure_mesh()
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(plot.x_label)
        .y_desc(plot.y_label)
        .axis_desc_style((FONT, 20))
        .label_style((FONT, 15))
        .draw()
        .map_err(err)?;

    // Spreads under the series: faint single values, then error bars with caps.
    let inside = |&(x, y): &(f64, f64)| {
        x.is_finite() && y.is_finite() && (!plot.y_log || y > 0.0) && (!plot.x_log || x > 0.0)
    };
    for sp in plot.spreads {
        let c = colour(sp.series);
        chart
            .draw_series(
                sp.singles
                    .iter()
                    .filter(|p| inside(p))
                    .map(|&p| Circle::new(p, 3, c.mix(0.3).filled())),
            )
            .map_err(err)?;
        let bars: Vec<(f64, f64, f64)> = sp
            .bars
            .iter()
            .copied()
            .filter(|&(x, lo, hi)| inside(&(x, lo)) && inside(&(x, hi)))
            .collect();
        chart
            .draw_series(
                bars.iter()
                    .map(|&(x, lo, hi)| PathElement::new([(x, lo), (x, hi)], c.stroke_width(2))),
            )
            .map_err(err)?;
        for end in [true, false] {
            chart
                .draw_series(bars.iter().map(|&(x, lo, hi)| {
                    EmptyElement::at((x, if end { lo } else { hi }))
                        + Rectangle::new([(-5, -1), (5, 1)], c.filled())
                }))
                .map_err(err)?;
        }
    }
    let mut any_label = false;
    for (i, (series, runs)) in plot.series.iter().zip(&data.runs).enumerate() {
        let c = colour(i);
        let mut legend_done = series.label.is_empty();
        // An empty series still gets its legend entry (through an empty drawing).
        let empty: [Vec<(f64, f64)>; 1] = [Vec::new()];
        let runs = if runs.is_empty() {
            &empty[..]
        } else {
            &runs[..]
        };
        for run in runs {
            let anno = if plot.style == Style::Points || run.len() == 1 {
                chart
                    .draw_series(run.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(err)?
            } else if plot.style == Style::LinePoints {
                chart
                    .draw_series(run.iter().map(|&p| Circle::new(p, 4, c.filled())))
                    .map_err(err)?;
                chart
                    .draw_series(LineSeries::new(run.iter().copied(), c.stroke_width(2)))
                    .map_err(err)?
            } else {
                chart
                    .draw_series(LineSeries::new(run.iter().copied(), c.stroke_width(2)))
                    .map_err(err)?
            };
            if legend_done {
                continue;
            }
            legend_done = true;
            any_label = true;
            let anno = anno.label(series.label.as_str());
            if plot.style == Style::Points {
                anno.legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
            } else {
                anno.legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2))
                });
            }
        }
    }
    // Box marks: a fixed width in pixels, whatever the x scale.
    let marks: Vec<&BoxMark> = plot
        .boxes
        .iter()
        .filter(|b| {
            [b.x, b.y, b.y_low, b.y_high].iter().all(|v| v.is_finite())
                && (!plot.x_log || b.x > 0.0)
                && (!plot.y_log || b.y_low > 0.0)
        })
        .collect();
    if !marks.is_empty() {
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
        let anno = chart
            .draw_series(marks.iter().map(|b| {
                EmptyElement::at((b.x, b.y)) + Rectangle::new([(-8, -3), (8, 3)], BLACK.filled())
            }))
            .map_err(err)?;
        if !plot.boxes_label.is_empty() {
            any_label = true;
            anno.label(plot.boxes_label)
                .legend(|(x, y)| Rectangle::new([(x + 2, y - 3), (x + 18, y + 3)], BLACK.filled()));
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 16))
            .draw()
            .map_err(err)?;
    }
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
    fn tick_labels() {
        assert_eq!(linear_tick(0.2, &(0.0..1.0)), "0.2");
        assert_eq!(linear_tick(-1e-17, &(-1.0..1.0)), "0.0");
        assert_eq!(linear_tick(250.0, &(0.0..1000.0)), "250");
        assert_eq!(linear_tick(3.2e-6, &(0.0..4e-6)), "3.2e-6");
        assert_eq!(linear_tick(0.0, &(0.0..1e-5)), "0");
        assert_eq!(linear_tick(2.5e6, &(0.0..4e6)), "2.5e6");
        assert_eq!(significant(0.1, 3), "0.1");
        assert_eq!(significant(0.09999999999999999, 3), "0.1");
        assert_eq!(significant(1e-7, 3), "1e-7");
        assert_eq!(significant(2.0e8, 3), "2e8");
        assert_eq!(significant(1000.0, 3), "1000");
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
