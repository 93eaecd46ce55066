//! `grainfall figures` and `grainfall report`: the paper's figures and a one-page HTML report
//! from a sweep folder.

use super::sweep::collect;
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use grainfall::io::plot::{self, BoxMark, Plot, RefLine, Series, Spread, Style};
use grainfall::io::results::{read_columns, read_measured, same_level, Measured, ResultRow, Stats};
use grainfall::io::sweep::SweepFile;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// `grainfall figures`.
#[derive(Args, Debug)]
pub struct FiguresArgs {
    /// Sweep folder (from `grainfall sweep`).
    dir: PathBuf,
    /// Measured final heights (material,h0_mm,h_f_mm,sd_mm) to draw as box marks.
    #[arg(long)]
    measured: Option<PathBuf>,
    /// Folder for the figures (default: DIR/figures).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `grainfall report`.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Sweep folder (from `grainfall sweep`); figures are made first if missing.
    dir: PathBuf,
    /// Measured final heights, as for `figures`.
    #[arg(long)]
    measured: Option<PathBuf>,
}

/// A written figure: file stem (without extension), title and the words of its caption.
pub struct Figure {
    /// Path without extension (`.png` and `.svg` exist).
    pub stem: PathBuf,
    /// Its title (also drawn on the figure).
    pub caption: String,
    /// What it shows: axes, series, marks.
    pub shows: String,
    /// What to look for in it (the paper's conclusion it bears on).
    pub look_for: String,
    /// The paper's figure(s) it corresponds to, e.g. "Fig. 13".
    pub paper: String,
}

/// The words of a figure's caption: what it shows, what to look for, the paper's figure.
struct Words {
    shows: String,
    look_for: String,
    paper: &'static str,
}

fn distinct(v: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for x in v {
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out.sort_by(f64::total_cmp);
    out
}

/// A design point of a sweep: a beta with the friction and rolling friction it was dropped at
/// (NaN: not recorded). A sweep with `frictions` drops one beta at several points.
#[derive(Clone, Copy, Debug)]
struct Point {
    beta: f64,
    friction: f64,
    rolling: f64,
}

impl Point {
    fn of(r: &ResultRow) -> Point {
        Point {
            beta: r.beta,
            friction: r.friction,
            rolling: r.rolling_friction,
        }
    }

    /// Whether run `r` was dropped at this point.
    fn holds(&self, r: &ResultRow) -> bool {
        self.same(&Point::of(r))
    }

    fn same(&self, o: &Point) -> bool {
        same_level(self.beta, o.beta)
            && same_level(self.friction, o.friction)
            && same_level(self.rolling, o.rolling)
    }

    /// The same friction and rolling friction (a line of the figures against beta).
    fn same_others(&self, o: &Point) -> bool {
        same_level(self.friction, o.friction) && same_level(self.rolling, o.rolling)
    }
}

/// The distinct points of `rows`, by beta, then friction, then rolling friction.
fn distinct_points(rows: &[&ResultRow]) -> Vec<Point> {
    let mut out: Vec<Point> = Vec::new();
    for r in rows {
        let p = Point::of(r);
        if !out.iter().any(|q| q.same(&p)) {
            out.push(p);
        }
    }
    out.sort_by(|a, b| {
        a.beta
            .total_cmp(&b.beta)
            .then(a.friction.total_cmp(&b.friction))
            .then(a.rolling.total_cmp(&b.rolling))
    });
    out
}

/// How the figures name points: by beta alone, or with the friction and the rolling friction
/// where those differ between the points.
#[derive(Clone, Copy)]
struct Naming {
    friction: bool,
    rolling: bool,
}

impl Naming {
    fn of(points: &[Point]) -> Naming {
        let varies = |f: fn(&Point) -> f64| points.iter().any(|p| !same_level(f(p), f(&points[0])));
        Naming {
            friction: varies(|p| p.friction),
            rolling: varies(|p| p.rolling),
        }
    }

    /// ", friction = 0.3" and the like for what varies.
    fn others(&self, p: &Point) -> String {
        let mut s = String::new();
        if self.friction {
            let _ = write!(s, ", friction = {}", p.friction);
        }
        if self.rolling {
            let _ = write!(s, ", rolling friction = {}", p.rolling);
        }
        s
    }

    fn label(&self, p: &Point) -> String {
        format!("beta = {}{}", p.beta, self.others(p))
    }

    /// What varies besides beta: "friction", "rolling friction" or both ("" for neither).
    fn varied(&self) -> &'static str {
        match (self.friction, self.rolling) {
            (false, false) => "",
            (true, false) => "friction",
            (false, true) => "rolling friction",
            (true, true) => "friction and rolling friction",
        }
    }

    /// What one line of the figures is: "beta", or "beta and friction" and the like; with
    /// `first` ("drop height") for the figures against beta.
    fn line_words(&self, first: &str) -> String {
        match (self.varied(), self.friction && self.rolling) {
            ("", _) => first.to_string(),
            (v, true) => format!("{first}, {v}"),
            (v, false) => format!("{first} and {v}"),
        }
    }
}

fn materials(rows: &[ResultRow]) -> Vec<String> {
    let mut m: Vec<String> = Vec::new();
    for r in rows {
        if !m.contains(&r.material) {
            m.push(r.material.clone());
        }
    }
    m
}

fn rows_for(dir: &Path) -> Result<Vec<ResultRow>> {
    if !dir.is_dir() {
        bail!("{}: no such sweep folder", dir.display());
    }
    let record = dir.join("sweep.toml");
    let sw = if record.is_file() {
        Some(SweepFile::from_file(&record)?)
    } else {
        None
    };
    let rows = collect(dir, sw.as_ref())?;
    if rows.is_empty() {
        bail!(
            "{}: no finished cases (run `grainfall sweep` into it first)",
            dir.display()
        );
    }
    Ok(rows)
}

struct Figs<'a> {
    out: &'a Path,
    list: Vec<Figure>,
}

impl Figs<'_> {
    /// Draws `plot` (its title is the caption) to `out/name` and records it with `words`.
    fn save(&mut self, name: &str, plot: Plot, words: Words) -> Result<()> {
        let stem = self.out.join(name);
        plot::save(&plot, &stem).map_err(|e| anyhow!("{e}"))?;
        self.list.push(Figure {
            stem,
            caption: plot.title.to_string(),
            shows: words.shows,
            look_for: words.look_for,
            paper: words.paper.to_string(),
        });
        Ok(())
    }
}

/// Label of the damping-ratio axis.
const BETA_AXIS: &str = "damping ratio beta (dimensionless)";
/// Label of the time axis of the histories.
const TIME_AXIS: &str = "real-equivalent time since release (s)";

/// The dashed marks of the first floor contact of `cases`: one line when they agree within a
/// millisecond, else the earliest and the latest.
fn contact_lines(cases: &[&ResultRow]) -> Vec<RefLine> {
    let t: Vec<f64> = cases
        .iter()
        .map(|r| r.first_floor_contact_real_s)
        .filter(|t| t.is_finite())
        .collect();
    let (Some(lo), Some(hi)) = (
        t.iter().copied().reduce(f64::min),
        t.iter().copied().reduce(f64::max),
    ) else {
        return Vec::new();
    };
    let line = |label: String, at: f64| RefLine {
        label,
        vertical: true,
        at,
    };
    if hi - lo < 1e-3 {
        vec![line(format!("first floor contact, t = {lo:.4} s"), lo)]
    } else {
        vec![
            line(format!("first floor contact, earliest (t = {lo:.4} s)"), lo),
            line(format!("first floor contact, latest (t = {hi:.4} s)"), hi),
        ]
    }
}

/// Draws every figure of the sweep folder `dir` into `out`; returns them in order.
/// `rows` are the folder's results (from [`rows_for`]).
pub fn make_figures(
    dir: &Path,
    rows: &[ResultRow],
    out: &Path,
    measured: &[Measured],
) -> Result<Vec<Figure>> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut f = Figs {
        out,
        list: Vec::new(),
    };
    for mat in materials(rows) {
        let rs: Vec<&ResultRow> = rows.iter().filter(|r| r.material == mat).collect();
        let points = distinct_points(&rs);
        let naming = Naming::of(&points);
        let betas = distinct(rs.iter().map(|r| r.beta));
        // The lines of the figures against beta: one per drop height and (where they vary)
        // friction and rolling friction, each through its points by beta.
        let mut others: Vec<Point> = Vec::new();
        for p in &points {
            if !others.iter().any(|o| o.same_others(p)) {
                others.push(*p);
            }
        }
        let heights = distinct(rs.iter().map(|r| r.h0_mm));
        let meas: Vec<BoxMark> = measured
            .iter()
            .filter(|m| m.material == mat)
            .map(|m| BoxMark {
                x: m.h0_mm,
                y: m.h_f_mm,
                y_low: m.h_f_mm - m.sd_mm,
                y_high: m.h_f_mm + m.sd_mm,
            })
            .collect();
        // One run per (point, h0) for the figures of single drops: the first replicate.
        let by = |b: Point, h: f64| {
            rs.iter()
                .filter(|r| b.holds(r) && r.h0_mm == h)
                .min_by_key(|r| r.replicate)
                .copied()
        };
        // Every replicate of (point, h0), for the h_f figures.
        let runs = |b: Point, h: f64| -> Vec<f64> {
            rs.iter()
                .filter(|r| b.holds(r) && r.h0_mm == h)
                .map(|r| r.h_f_mm)
                .collect()
        };
        let replicated = points
            .iter()
            .any(|&b| heights.iter().any(|&h| runs(b, h).len() > 1));
        // The h_f figures draw replicate means; with replicates, also mean ± SD bars and each
        // run as a faint point. `pairs` lists (series key, x) for the series in order.
        let hf_mean = |b: Point, h: f64| Stats::of(runs(b, h));
        let spread = |pairs: Vec<Vec<(Point, f64, f64)>>| -> Vec<Spread> {
            if !replicated {
                return Vec::new();
            }
            pairs
                .into_iter()
                .enumerate()
                .map(|(k, pts)| Spread {
                    series: k,
                    bars: pts
                        .iter()
                        .filter_map(|&(b, h, x)| {
                            let st = hf_mean(b, h);
                            st.sd.map(|sd| (x, st.mean - sd, st.mean + sd))
                        })
                        .collect(),
                    singles: pts
                        .iter()
                        .flat_map(|&(b, h, x)| runs(b, h).into_iter().map(move |y| (x, y)))
                        .collect(),
                })
                .collect()
        };
        let hf_spread_h0 = spread(
            points
                .iter()
                .map(|&b| heights.iter().map(|&h| (b, h, h)).collect())
                .collect(),
        );
        // (h0, the point whose friction and rolling friction the line has) per line against beta.
        // A design whose points each have a friction of their own (a calibration's) has no
        // line through several betas at one friction: there the figures against beta show
        // each drop height's points unjoined.
        let scattered = others.len() > 4;
        let lines: Vec<(f64, Option<Point>)> = if scattered {
            heights.iter().map(|&h| (h, None)).collect()
        } else {
            heights
                .iter()
                .flat_map(|&h| others.iter().map(move |&o| (h, Some(o))))
                .collect()
        };
        let on_line = |o: Option<Point>| {
            points
                .iter()
                .filter(move |p| o.is_none_or(|o| p.same_others(&o)))
                .copied()
        };
        let line_label = |h: f64, o: &Option<Point>| match o {
            Some(o) => format!("h0 = {h} mm{}", naming.others(o)),
            None => format!("h0 = {h} mm (each point at its own {})", naming.varied()),
        };
        let beta_style = if scattered {
            Style::Points
        } else {
            Style::LinePoints
        };
        let per_point = naming.line_words("beta");
        let per_line = if scattered {
            "drop height (points unjoined: each has a friction of its own)".to_string()
        } else {
            naming.line_words("drop height")
        };
        let hf_spread_beta = spread(
            lines
                .iter()
                .map(|&(h, o)| on_line(o).map(|b| (b, h, b.beta)).collect())
                .collect(),
        );
        let mean_label = if replicated {
            " (replicate means ± SD)"
        } else {
            ""
        };
        let boxes_words = if meas.is_empty() {
            String::new()
        } else {
            "; black boxes: the measured mean ± SD at each drop height".to_string()
        };
        // Figures of single drops show the first seed's run of each case.
        let first_words = if replicated {
            " (where there are replicates: the first seed's run)"
        } else {
            ""
        };
        // With replicates, the words say what the bars and faint points are.
        let spread_words = if replicated {
            "; each point is the mean over the replicate seeds (packings), its bar ± one SD between them, and the faint points the single runs"
        } else {
            ""
        };
        // Figs. 10/12: h_f against h0, one line per beta.
        let hf_per_beta: Vec<Series> = points
            .iter()
            .map(|&b| Series {
                label: naming.label(&b),
                points: heights
                    .iter()
                    .filter(|&&h| by(b, h).is_some())
                    .map(|&h| (h, hf_mean(b, h).mean))
                    .collect(),
            })
            .collect();
        f.save(
            &format!("hf_vs_h0_{mat}"),
            Plot {
                title: &format!("{mat}: final height against drop height (Figs. 10, 12){mean_label}"),
                x_label: "drop height h0 (mm)",
                y_label: "final height h_f, column rule (mm)",
                series: &hf_per_beta,
                style: Style::LinePoints,
                boxes: &meas,
                boxes_label: if meas.is_empty() {
                    ""
                } else {
                    "measured (mean ± SD)"
                },
                spreads: &hf_spread_h0,
                ..Default::default()
            },
            Words {
                shows: format!(
                    "Final height h_f of the {mat} sample after each drop (top-layer column rule: the mean top of the highest sphere of each one-diameter column), against the drop height h0, one line per {per_point}{spread_words}{boxes_words}."
                ),
                look_for: "h_f rising with beta at the low drop heights (the paper's conclusion 2), the lines of the betas closing up at the greatest heights (conclusion 3), and h_f first rising with h0, then falling slightly (conclusion 4). With measurements: the betas whose line passes through every box.".into(),
                paper: "Figs. 10 and 12",
            },
        )?;
        // Fig. 13: h_f against beta, one line per h0.
        let per_h0 = |val: fn(&ResultRow) -> f64| -> Vec<Series> {
            lines
                .iter()
                .map(|&(h, o)| Series {
                    label: line_label(h, &o),
                    points: on_line(o)
                        .filter_map(|b| by(b, h).map(|r| (b.beta, val(r))))
                        .collect(),
                })
                .collect()
        };
        let log_beta = betas.iter().all(|&b| b > 0.0) && betas.len() > 1;
        let beta_scale = if log_beta { "log" } else { "linear" };
        let hf_per_h0: Vec<Series> = lines
            .iter()
            .map(|&(h, o)| Series {
                label: line_label(h, &o),
                points: on_line(o)
                    .filter(|&b| by(b, h).is_some())
                    .map(|b| (b.beta, hf_mean(b, h).mean))
                    .collect(),
            })
            .collect();
        f.save(
            &format!("hf_vs_beta_{mat}"),
            Plot {
                title: &format!("{mat}: final height against beta (Fig. 13){mean_label}"),
                x_label: BETA_AXIS,
                y_label: "final height h_f, column rule (mm)",
                series: &hf_per_h0,
                style: beta_style,
                x_log: log_beta,
                spreads: &hf_spread_beta,
                ..Default::default()
            },
            Words {
                shows: format!(
                    "Final height h_f of the {mat} sample against beta ({beta_scale} axis), one line per {per_line}{spread_words}."
                ),
                look_for: "Steep lines at the low drop heights (h_f grows with beta: the more damped sample packs more loosely) against flat ones at the greatest heights (conclusions 2 and 3).".into(),
                paper: "Fig. 13",
            },
        )?;
        // Figs. 18-19: energies at first floor contact against beta.
        f.save(
            &format!("potential_at_first_contact_{mat}"),
            Plot {
                title: &format!("{mat}: potential energy at first floor contact (Fig. 18)"),
                x_label: BETA_AXIS,
                y_label: "potential energy at first floor contact (J)",
                series: &per_h0(|r| r.potential_at_first_contact_j),
                style: beta_style,
                x_log: log_beta,
                ..Default::default()
            },
            Words {
                shows: format!(
                    "Gravitational potential energy (above the floor) of the {mat} spheres at the moment the first one touches the floor, against beta, one line per {per_line}{first_words}."
                ),
                look_for: "It grows with beta: the paper's damping slows the spheres still in contact during the fall, so the sample arrives spread out, its upper spheres still high (conclusion 5).".into(),
                paper: "Fig. 18",
            },
        )?;
        f.save(
            &format!("kinetic_at_first_contact_{mat}"),
            Plot {
                title: &format!("{mat}: kinetic energy at first floor contact (Fig. 19)"),
                x_label: BETA_AXIS,
                y_label: "kinetic energy at first floor contact (J)",
                series: &per_h0(|r| r.kinetic_at_first_contact_j),
                style: beta_style,
                x_log: log_beta,
                ..Default::default()
            },
            Words {
                shows: format!(
                    "Kinetic energy (translation + rotation) of the {mat} spheres at the first floor contact, against beta, one line per {per_line}{first_words}."
                ),
                look_for: "It falls as beta rises (conclusion 5): the energy the paper's damping takes from the falling spheres before any impact.".into(),
                paper: "Fig. 19",
            },
        )?;
        // Per drop height: time series per beta (Figs. 14-16, 20-21) and Fig. 17, from the
        // cases that kept their series (a sweep published with its summaries alone has none).
        let mut without_series = Vec::new();
        for &h in &heights {
            let cases: Vec<&ResultRow> = points.iter().filter_map(|&b| by(b, h)).collect();
            let contact = contact_lines(&cases);
            let mut energy: [Vec<Series>; 3] = Default::default();
            let mut coord = Vec::new();
            let mut disp = Vec::new();
            let mut missing = Vec::new();
            for r in &cases {
                let case = dir.join("cases").join(&r.test);
                let series = case.join("series.csv");
                if !series.is_file() {
                    missing.push(r.test.clone());
                    continue;
                }
                let label = naming.label(&Point::of(r));
                let c = read_columns(
                    &series,
                    &[
                        "t_real_s",
                        "potential_j",
                        "kinetic_j",
                        "rotational_j",
                        "total_j",
                        "coordination",
                    ],
                )?;
                // Normalised by the energy at release (all potential: the sample is at rest;
                // the first row is the release itself).
                let e0 = c[4].first().copied().filter(|e| *e > 0.0).unwrap_or(1.0);
                let col = |k: usize, add: Option<usize>| Series {
                    label: label.clone(),
                    points: c[0]
                        .iter()
                        .enumerate()
                        .map(|(i, &t)| (t, (c[k][i] + add.map_or(0.0, |a| c[a][i])) / e0))
                        .collect(),
                };
                energy[0].push(col(1, None));
                energy[1].push(col(2, Some(3)));
                energy[2].push(col(4, None));
                coord.push(Series {
                    label: label.clone(),
                    points: c[0].iter().copied().zip(c[5].iter().copied()).collect(),
                });
                let fc = case.join("first_contact.csv");
                if fc.is_file() {
                    let p = read_columns(&fc, &["x_m", "z_m"])?;
                    disp.push(Series {
                        label,
                        points: p[0]
                            .iter()
                            .zip(&p[1])
                            .map(|(x, z)| (x * 1e3, z * 1e3))
                            .collect(),
                    });
                }
            }
            // A figure that lacks some of its drops says which, on the image and in its words
            // (scripts/paper_study_publish.sh reads "Not drawn: A, B (" from the SVGs).
            let not_drawn = if missing.is_empty() {
                String::new()
            } else {
                format!(
                    "Not drawn: {} (no series.csv in this run folder).",
                    missing.join(", ")
                )
            };
            without_series.append(&mut missing);
            if coord.is_empty() {
                continue;
            }
            let with_not_drawn = |note: &str| {
                [note, not_drawn.as_str()]
                    .iter()
                    .filter(|s| !s.is_empty())
                    .copied()
                    .collect::<Vec<_>>()
                    .join("\n")
            };
            let with_not_drawn_words = |words: String| {
                if not_drawn.is_empty() {
                    words
                } else {
                    format!("{words} {not_drawn}")
                }
            };
            let hs = format!("{h}").replace('.', "p");
            let energy_words = [
                (
                    "potential",
                    "Fig. 14",
                    "Gravitational potential energy",
                    "A free-fall parabola until the first floor contact (dashed), then a quick drop to the settled sample's; the lines of the betas differ little.",
                ),
                (
                    "kinetic",
                    "Fig. 15",
                    "Kinetic energy (translation + rotation)",
                    "The peak at the first floor contact, lower for higher beta (conclusion 5), then the decay while the spheres settle.",
                ),
                (
                    "total",
                    "Fig. 16",
                    "Total energy (potential + kinetic)",
                    "The slope before the first floor contact: the paper's damping acts on the absolute velocity of every sphere that touches another, so it drains energy in free fall, the more the higher beta; then the fall at impact.",
                ),
            ];
            for (k, (what, fig, title, look)) in energy_words.iter().enumerate() {
                let note = with_not_drawn(if *what == "total" && !contact.is_empty() {
                    "Before the first floor contact no sphere has hit anything: the fall of the total energy there is the paper's damping acting on spheres that still touch one another."
                } else {
                    ""
                });
                f.save(
                    &format!("energy_{what}_{mat}_h{hs}"),
                    Plot {
                        title: &format!(
                            "{mat}, h0 = {h} mm: normalised {what} energy ({fig})"
                        ),
                        x_label: TIME_AXIS,
                        y_label: &format!("{what} energy / energy at release (dimensionless)"),
                        series: &energy[k],
                        style: Style::Line,
                        lines: &contact,
                        note: &note,
                        ..Default::default()
                    },
                    Words {
                        shows: with_not_drawn_words(format!(
                            "{title} of the {mat} sample dropped from {h} mm, over its energy at the release, against the time since the release, one line per {per_point}{first_words}; dashed: the first floor contact."
                        )),
                        look_for: look.to_string(),
                        paper: fig,
                    },
                )?;
            }
            f.save(
                &format!("coordination_{mat}_h{hs}"),
                Plot {
                    title: &format!("{mat}, h0 = {h} mm: coordination number (Figs. 20, 21)"),
                    x_label: TIME_AXIS,
                    y_label: "sphere-sphere contacts per sphere",
                    series: &coord,
                    style: Style::Line,
                    lines: &contact,
                    note: &with_not_drawn("t = 0 is the prepared sample at its release."),
                    ..Default::default()
                },
                Words {
                    shows: with_not_drawn_words(format!(
                        "Sphere-sphere contacts per sphere of the {mat} sample dropped from {h} mm, against the time since the release (t = 0: the prepared sample), one line per {per_point}{first_words}; dashed: the first floor contact."
                    )),
                    look_for: "A fast fall right after the release (the released contacts push the spheres apart), a fast rise on impact, then a slow creep up while the sample settles (conclusion 6).".into(),
                    paper: "Figs. 20 and 21",
                },
            )?;
            if !disp.is_empty() {
                f.save(
                    &format!("dispersion_{mat}_h{hs}"),
                    Plot {
                        title: &format!(
                            "{mat}, h0 = {h} mm: spheres at first floor contact (Fig. 17)"
                        ),
                        x_label: "x (mm)",
                        y_label: "height z of the sphere centre above the floor (mm)",
                        series: &disp,
                        style: Style::Points,
                        note: &with_not_drawn(""),
                        ..Default::default()
                    },
                    Words {
                        shows: with_not_drawn_words(format!(
                            "Every sphere of the {mat} sample dropped from {h} mm at the moment the first one touches the floor: centre height against x (all depths y), one colour per {per_point}{first_words}."
                        )),
                        look_for: "The height span of the falling sample grows with beta (conclusion 5): damped spheres in contact fall slower than free ones.".into(),
                        paper: "Fig. 17",
                    },
                )?;
            }
        }
        if !without_series.is_empty() {
            eprintln!(
                "{mat}: the time-series figures (Figs. 14-17, 20, 21) leave out {} case(s) without a series.csv: {}",
                without_series.len(),
                without_series.join(", ")
            );
        }
    }
    Ok(f.list)
}

fn load_measured(m: &Option<PathBuf>) -> Result<Vec<Measured>> {
    match m {
        Some(p) => Ok(read_measured(p)?),
        None => Ok(Vec::new()),
    }
}

/// `grainfall figures`.
pub fn figures_cmd(a: FiguresArgs) -> Result<()> {
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("figures"));
    let measured = load_measured(&a.measured)?;
    let rows = rows_for(&a.dir)?;
    let figs = make_figures(&a.dir, &rows, &out, &measured)?;
    for fg in &figs {
        println!("{}.png/.svg  {}", fg.stem.display(), fg.caption);
    }
    eprintln!(
        "wrote {} figures (PNG and SVG) to {}",
        figs.len(),
        out.display()
    );
    Ok(())
}

/// The report's section on a posterior of several parameters: its table, what it cannot tell
/// apart in words, the corner plot and the fits (`dir` holds posterior.json and the figures of
/// `calibrate --params`).
fn posterior_html(dir: &Path) -> Result<String> {
    let path = dir.join("posterior.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let p: grainfall::analysis::posterior::PosteriorFile = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a posterior", path.display()))?;
    let mut h = String::from("<h2 id=\"posterior\">Calibration of several parameters</h2>\n");
    let _ = writeln!(
        h,
        "<p>The posterior of <code>grainfall calibrate --params</code> after {} drops ({}): uniform or log-uniform priors over the boxes given, a Student-t likelihood over the measured values together, with the measured SD, the scatter between packings (correlated between the values of one material as the replicates are) and the surrogate's model error; credible intervals are central (equal tails) of each marginal.</p>",
        p.drops,
        if p.converged { "converged: the posterior stopped moving" } else { "not converged: the budget ended it" }
    );
    h += "<table class=\"kv\">\n<tr><th>parameter</th><th>mean</th><th>SD</th><th>68% interval</th><th>95% interval</th></tr>\n";
    for (name, m) in &p.parameters {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{:.5}</td><td>{:.5}</td><td>{:.5} … {:.5}</td><td>{:.5} … {:.5}</td></tr>",
            esc(name), m.mean, m.sd, m.ci68[0], m.ci68[1], m.ci95[0], m.ci95[1]
        );
    }
    h += "</table>\n";
    let state = dir.join("calibration-state.json");
    if let Some(v) = std::fs::read_to_string(&state)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    {
        let notes: Vec<&str> = v["notes"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|n| n.as_str())
            .collect();
        if notes.is_empty() {
            h += "<p>The data tell every parameter apart: no ridge, no parameter left unconstrained.</p>\n";
        } else {
            h += "<ul>\n";
            for n in notes {
                let _ = writeln!(h, "<li>{}</li>", esc(n));
            }
            h += "</ul>\n";
        }
    }
    let mut figs: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot list {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| x == "png")
                && p.file_stem()
                    .and_then(|s| s.to_str())
                    .is_some_and(|s| s == "corner" || s.starts_with("fit_"))
        })
        .collect();
    figs.sort();
    for f in figs {
        let bytes = std::fs::read(&f).with_context(|| format!("cannot read {}", f.display()))?;
        let stem = f.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
        let caption = if stem == "corner" {
            "<b>Corner plot.</b> Below the diagonal, each pair's joint posterior: its 68% (dark) and 95% (light) highest-density regions, with the simulated design points as dots; on the diagonal each parameter's marginal density with its 68% interval. <i>What to look for:</i> a compact region (the data fix both) or a long diagonal band (a ridge: only a combination is fixed).".to_string()
        } else {
            format!("<b>Fit of {}.</b> The measured means ± SD (boxes) against the surrogate at the posterior mean with its ± 1 SD band (the scatter between packings and the model error), and the design points' simulated means. <i>What to look for:</i> the fitted line inside the boxes.", esc(stem.trim_start_matches("fit_")))
        };
        let _ = writeln!(
            h,
            "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{caption}</figcaption></figure>",
            esc(stem),
            base64(&bytes)
        );
    }
    Ok(h)
}

/// Standard base64 (RFC 4648) of `data`, for images inlined in the report.
pub(super) fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// `s` escaped for HTML text and attribute values.
pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Fewest decimals (at most 8) that write every value of a column exactly, e.g. 4 for
/// 0.0005 and 0.002.
fn exact_decimals(values: &[f64]) -> usize {
    values
        .iter()
        .filter(|v| v.is_finite())
        .map(|&v| {
            (0..=8)
                .find(|&d| {
                    let p = 10f64.powi(d as i32);
                    ((v * p).round() / p - v).abs() <= 1e-9 * v.abs().max(1e-300)
                })
                .unwrap_or(8)
        })
        .max()
        .unwrap_or(0)
}

/// Decimals that give the smallest non-zero value of a column `sig` significant digits (at
/// most 8), so one format serves the whole column.
fn significant_decimals(values: &[f64], sig: i32) -> usize {
    let smallest = values
        .iter()
        .filter(|v| v.is_finite() && **v != 0.0)
        .map(|v| v.abs())
        .reduce(f64::min);
    match smallest {
        Some(m) => (sig - 1 - m.log10().floor() as i32).clamp(0, 8) as usize,
        None => 0,
    }
}

/// `v` with at most `d` decimals, trailing zeros dropped (`1`, `3.84`, `68.27`).
fn trimmed(v: f64, d: usize) -> String {
    let s = format!("{v:.d$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// `v` with `d` decimals, or a dash when it is missing (NaN).
fn fixed(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "–".to_string()
    }
}

/// Anchor name of a figure in the report.
fn anchor(fg: &Figure) -> String {
    let name = fg
        .stem
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    format!(
        "fig-{}",
        name.replace(|c: char| !c.is_ascii_alphanumeric(), "-")
    )
}

/// An HTML table of (name, value) rows; the values are HTML already.
fn key_values(rows: &[(&str, String)]) -> String {
    let mut h = String::from("<table class=\"kv\">\n");
    for (k, v) in rows {
        let _ = writeln!(h, "<tr><th>{}</th><td>{v}</td></tr>", esc(k));
    }
    h + "</table>\n"
}

/// The run parameters of the sweep `sw` recorded in `dir`: the sweep's levels and names, and per
/// sample its scenario, preparation and the drops' time step.
fn parameters_html(dir: &Path, sw: Option<&SweepFile>, rows: &[ResultRow]) -> String {
    let mut h = String::new();
    let Some(sw) = sw else {
        return "<p>No sweep.toml in this folder: the parameters of the drops are in each case's summary.json.</p>\n".into();
    };
    // With `frictions` (or `rolling_frictions`) a case number is a design point, not a beta.
    let points = sw.frictions.is_some() || sw.rolling_frictions.is_some();
    let numbers = sw
        .betas
        .iter()
        .enumerate()
        .map(|(k, b)| {
            let (f, r) = sw.point(k);
            let mut s = format!("{} = ", k + 1);
            if points {
                s += "beta ";
            }
            let _ = write!(s, "{b}");
            if let Some(f) = f {
                let _ = write!(s, ", friction {f}");
            }
            if let Some(r) = r {
                let _ = write!(s, ", rolling friction {r}");
            }
            s
        })
        .collect::<Vec<_>>()
        .join(if points { "; " } else { ", " });
    let letters = sw
        .h0_mm
        .iter()
        .enumerate()
        .map(|(k, z)| format!("{} = {z} mm", (b'a' + k as u8) as char))
        .collect::<Vec<_>>()
        .join(", ");
    h += "<h3>Sweep</h3>\n";
    h += &key_values(&[
        ("name", esc(&sw.name)),
        (
            "damping model of the drops",
            esc(sw.damping.as_deref().unwrap_or("each sample's scenario")),
        ),
        (
            if points {
                "design points (case number)"
            } else {
                "betas (case number)"
            },
            esc(&numbers),
        ),
        ("drop heights h0 (case letter)", esc(&letters)),
        (
            "case names",
            esc(&format!(
                "{} + sample + {} number + height letter, numbered and lettered in the sweep file's order (the paper's names, e.g. TA3b, only when the sweep lists the paper's betas and heights in the paper's order, as scenarios/sweeps/paper.toml does)",
                if sw.prefix.is_empty() { "(no prefix)" } else { &sw.prefix },
                if points { "design point" } else { "beta" }
            )),
        ),
        ("cases", format!("{} of {} finished", rows.len(), sw.cases().len())),
    ]);
    for (si, smp) in sw.samples.iter().enumerate() {
        let _ = writeln!(h, "<h3>Sample {}</h3>", esc(&smp.name));
        let names: Vec<String> = sw
            .cases()
            .into_iter()
            .filter(|c| c.sample == si)
            .map(|c| c.name)
            .collect();
        let first = names
            .iter()
            .map(|n| dir.join("cases").join(n).join("summary.json"))
            .find(|p| p.is_file())
            .and_then(|p| std::fs::read_to_string(p).ok())
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
        let file = dir.join("samples").join(format!("{}.sample", smp.name));
        let sample = grainfall::io::sample::Sample::load(&file).ok();
        let mut kv: Vec<(&str, String)> = vec![("scenario", esc(&smp.scenario))];
        if let Some(s) = &sample {
            let sc = &s.scenario;
            let m = sc.material().ok();
            kv.push(("spheres", format!("{}", sc.particles.count)));
            kv.push((
                "material",
                esc(&match &m {
                    Some(m) => format!(
                        "{}: G = {:.3e} Pa, nu = {}, density {:.4e} kg/m³ as simulated (mass scaling {}: the real density times that; times are reported as real-equivalent), friction {} (preparation {})",
                        m.name, m.shear_modulus, m.poisson, m.density, sc.physics.mass_scaling, m.friction, sc.material.friction_preparation
                    ),
                    None => sc.material.base.clone(),
                }),
            ));
            kv.push((
                "sphere radius",
                esc(&format!(
                    "{} mm (spread {}; placed at {} mm, then grown)",
                    sc.particles.radius_mm,
                    sc.particles.radius_spread,
                    sc.particles.initial_radius_mm
                )),
            ));
            kv.push((
                "prism",
                esc(&format!(
                    "{} x {} x {} mm, walls {}",
                    sc.container.width_mm,
                    sc.container.depth_mm,
                    sc.container.height_mm,
                    if sc.container.wall == "rigid" {
                        "rigid"
                    } else {
                        "of the spheres' material"
                    }
                )),
            ));
            kv.push((
                "preparation",
                esc(&format!(
                    "damping {} at beta {}; growth over {} steps; top wall {}; equilibrium at an unbalanced force ratio <= {}",
                    sc.physics.damping_preparation.as_deref().unwrap_or(&sc.physics.damping),
                    sc.physics.beta_preparation,
                    sc.preparation.growth_steps,
                    match sc.preparation.top_stress_kpa {
                        Some(t) => format!("pressed to {t} kPa"),
                        None => "fixed at the prism height".into(),
                    },
                    sc.preparation.ratio_target
                )),
            ));
            let p = &s.preparation;
            kv.push((
                "prepared sample",
                esc(&format!(
                    "height {:.2} mm, packing fraction {:.4}, floor stress {:.3} kPa against a weight of {:.3} kPa; top-wall stress {:.3} kPa after phase 1, {:.3} kPa after phase 2; {:.0} s",
                    p.height_mm, p.packing_fraction, p.floor_stress_kpa, p.weight_stress_kpa,
                    p.top_stress_phase1_kpa, p.top_stress_phase2_kpa, p.wall_clock_s
                )),
            ));
            kv.push((
                "end of a drop",
                esc(&format!(
                    "unbalanced force ratio < {} after the first floor contact, kinetic energy < {} of its peak; at most {} s (real)",
                    sc.drop.ratio_target, sc.drop.kinetic_fraction, sc.drop.max_real_time_s
                )),
            ));
        } else {
            kv.push((
                "sample file",
                esc(&format!("{} is not in this folder: the scenario's details are in the sweep file's sample", file.display())),
            ));
        }
        if let Some(v) = &first {
            let num = |k: &str| v.get(k).and_then(|x| x.as_f64());
            if let (Some(dt), Some(f)) = (num("dt_s"), num("dt_over_rayleigh")) {
                let adaptive = v.get("adaptive_dt").and_then(|x| x.as_bool()) == Some(true);
                kv.push((
                    "time step of the drops",
                    esc(&format!(
                        "{dt:.3e} s = {f:.3} Rayleigh times{}",
                        if adaptive {
                            " at the start (adaptive)"
                        } else {
                            " (fixed)"
                        }
                    )),
                ));
            }
        }
        kv.push(("cases", esc(&names.join(", "))));
        h += &key_values(&kv);
    }
    h
}

/// `grainfall report`: one self-contained HTML page (images inlined) with a contents list, the
/// run parameters, the results table, the calibration (when `calibration.json` is in the
/// folder) and every figure with its caption.
pub fn report_cmd(a: ReportArgs) -> Result<()> {
    let measured = load_measured(&a.measured)?;
    let rows = rows_for(&a.dir)?;
    let figs = make_figures(&a.dir, &rows, &a.dir.join("figures"), &measured)?;
    let record = a.dir.join("sweep.toml");
    let sw = record
        .is_file()
        .then(|| SweepFile::from_file(&record).ok())
        .flatten();
    let title = sw
        .as_ref()
        .map(|s| s.name.clone())
        .unwrap_or_else(|| a.dir.display().to_string());
    let cal = [
        a.dir.join("calibration").join("calibration.json"),
        a.dir.join("calibration.json"),
    ]
    .into_iter()
    .find(|p| p.is_file());
    // A `calibrate --params` folder holds its rounds' sweep in sweep/: its report shows the
    // posterior (DIR/posterior.json) too.
    let post_dir = [a.dir.clone(), a.dir.join("..")]
        .into_iter()
        .find(|d| d.join("posterior.json").is_file());

    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>grainfall sweep {t}</title>\n<style>\nbody{{font-family:sans-serif;max-width:1100px;margin:auto;padding:0 1em;line-height:1.4}}\ntable{{border-collapse:collapse;margin:0.5em 0}}\ntd,th{{border:1px solid #bbb;padding:2px 6px}}\ntable.results td{{text-align:right}}\ntable.results td:nth-child(-n+3),table.results td:nth-child(15){{text-align:left}}\ndiv.wide{{overflow-x:auto}}\ntable.kv th{{text-align:left;background:#f3f3f3;font-weight:normal}}\nimg{{max-width:100%;border:1px solid #ddd}}\nfigure{{margin:1.5em 0}}\nfigcaption{{max-width:60em}}\n</style>\n</head>\n<body>\n<h1>grainfall sweep: {t}</h1>\n<p>{} finished drops, made with grainfall {}. Final heights h_f by the top-layer column rule (the mean top of the highest sphere of each one-diameter column) and by the experiments' surface rule ((highest + lowest top) / 2); energies in J; times in real-equivalent seconds since the release (simulated time over the square root of the mass scaling).</p>\n",
        rows.len(),
        env!("CARGO_PKG_VERSION"),
        t = esc(&title)
    );

    // Contents.
    h += "<nav>\n<h2>Contents</h2>\n<ol>\n<li><a href=\"#parameters\">Run parameters</a></li>\n<li><a href=\"#results\">Results</a></li>\n";
    if cal.is_some() {
        h += "<li><a href=\"#calibration\">Calibration of beta</a></li>\n";
    }
    if post_dir.is_some() {
        h += "<li><a href=\"#posterior\">Calibration of several parameters</a></li>\n";
    }
    h += "<li><a href=\"#figures\">Figures</a>\n<ol>\n";
    for fg in &figs {
        let _ = writeln!(
            h,
            "<li><a href=\"#{}\">{}</a></li>",
            anchor(fg),
            esc(&fg.caption)
        );
    }
    h += "</ol>\n</li>\n</ol>\n</nav>\n";

    h += "<h2 id=\"parameters\">Run parameters</h2>\n";
    h += &parameters_html(&a.dir, sw.as_ref(), &rows);

    // Results: one number format per column.
    let col = |f: fn(&ResultRow) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    let d_beta = exact_decimals(&col(|r| r.beta));
    let d_h0 = exact_decimals(&col(|r| r.h0_mm));
    let d_friction = exact_decimals(&col(|r| r.friction));
    let energy_cols = [
        col(|r| r.max_kinetic_j),
        col(|r| r.kinetic_at_first_contact_j),
        col(|r| r.potential_at_first_contact_j),
    ];
    let d_e: Vec<usize> = energy_cols
        .iter()
        .map(|c| significant_decimals(c, 3))
        .collect();
    h += "<h2 id=\"results\">Results</h2>\n<div class=\"wide\"><table class=\"results\">\n<tr><th>test</th><th>material</th><th>damping</th><th>spheres</th><th>beta</th><th>friction</th><th>h0 (mm)</th><th>h_f, column rule (mm)</th><th>h_f, surface rule (mm)</th><th>packing fraction</th><th>first floor contact (s)</th><th>kinetic at first contact (J)</th><th>potential at first contact (J)</th><th>peak kinetic (J)</th><th>reached equilibrium</th><th>steps</th><th>wall clock (s)</th></tr>\n";
    for r in &rows {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&r.test),
            esc(&r.material),
            esc(&r.damping),
            r.particles,
            fixed(r.beta, d_beta),
            fixed(r.friction, d_friction),
            fixed(r.h0_mm, d_h0),
            fixed(r.h_f_mm, 2),
            fixed(r.h_f_surface_mm, 2),
            fixed(r.packing_fraction, 4),
            fixed(r.first_floor_contact_real_s, 4),
            fixed(r.kinetic_at_first_contact_j, d_e[1]),
            fixed(r.potential_at_first_contact_j, d_e[2]),
            fixed(r.max_kinetic_j, d_e[0]),
            if r.reached_target { "yes" } else { "no: stopped at the time limit" },
            r.steps,
            fixed(r.wall_clock_s, 0)
        );
    }
    h += "</table></div>\n<p>Reached equilibrium: the unbalanced force ratio fell below the target after the first floor contact with the kinetic energy below its fraction of the peak; “no” marks a drop stopped at its time limit, whose h_f is that of a sample not yet at rest.</p>\n";

    if let Some(cal) = cal {
        let v: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(&cal)
                .with_context(|| format!("cannot read {}", cal.display()))?,
        )
        .with_context(|| format!("{}: not JSON", cal.display()))?;
        h += "<h2 id=\"calibration\">Calibration of beta</h2>\n<ul>\n";
        for m in v
            .get("materials")
            .and_then(|m| m.as_array())
            .into_iter()
            .flatten()
        {
            let _ = writeln!(
                h,
                "<li>{}</li>",
                esc(m.get("message").and_then(|s| s.as_str()).unwrap_or(""))
            );
        }
        h += "</ul>\n";
        // The path of a refinement (`calibrate --refine`): one row per round.
        if let Some(rounds) = v.get("refinement").and_then(|r| r.as_array()) {
            h += "<h3>Refinement</h3>\n<table><tr><th>round</th><th>drops</th><th>betas</th><th>replicates</th><th>intervals</th><th>next</th></tr>\n";
            for (k, r) in rounds.iter().enumerate() {
                let intervals: Vec<String> = r["materials"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|m| {
                        format!(
                            "{}: {:.5} … {:.5} ({})",
                            m["material"].as_str().unwrap_or(""),
                            m["beta_low"].as_f64().unwrap_or(f64::NAN),
                            m["beta_high"].as_f64().unwrap_or(f64::NAN),
                            m["verdict"].as_str().unwrap_or("")
                        )
                    })
                    .collect();
                let next = match r["stopped"].as_str() {
                    Some(why) => format!("stopped: {why}"),
                    None => format!(
                        "betas {} added{}",
                        r["added_betas"],
                        if r["added_replicates"].as_u64().unwrap_or(0) > 0 {
                            ", one more replicate"
                        } else {
                            ""
                        }
                    ),
                };
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                    k + 1,
                    r["drops"],
                    esc(&r["plan"]["betas"].to_string()),
                    r["plan"]["replicates"],
                    esc(&intervals.join("; ")),
                    esc(&next)
                );
            }
            h += "</table>\n";
        }
        if let Some(dir) = cal.parent() {
            let mut pngs: Vec<PathBuf> = std::fs::read_dir(dir)
                .into_iter()
                .flatten()
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "png"))
                .collect();
            pngs.sort();
            for p in pngs {
                let bytes =
                    std::fs::read(&p).with_context(|| format!("cannot read {}", p.display()))?;
                let material = p
                    .file_stem()
                    .map(|s| {
                        s.to_string_lossy()
                            .trim_start_matches("misfit_")
                            .to_string()
                    })
                    .unwrap_or_default();
                // The interval's chi² rise and the scatter between packings, from the
                // calibration of that material.
                let entry = v
                    .get("materials")
                    .and_then(|m| m.as_array())
                    .into_iter()
                    .flatten()
                    .find(|e| e["material"].as_str() == Some(material.as_str()));
                let delta = entry.and_then(|e| e["delta_chi2"].as_f64()).unwrap_or(1.0);
                let confidence = entry
                    .and_then(|e| e["confidence"].as_f64())
                    .unwrap_or(0.6827);
                let sds: Vec<String> = entry
                    .and_then(|e| e["sim_sd_mm"].as_array())
                    .into_iter()
                    .flatten()
                    .filter_map(|x| x.as_f64())
                    .map(|x| format!("{x:.3}"))
                    .collect();
                let scatter = if sds.is_empty() {
                    "unknown with a single seed, so taken as 0".to_string()
                } else {
                    format!("{} mm at the measured drop heights", sds.join(", "))
                };
                let _ = writeln!(
                    h,
                    "<figure><img alt=\"misfit against beta, {m}\" src=\"data:image/png;base64,{}\"><figcaption><b>Misfit against beta, {m}.</b> chi² = sum over the measured drop heights of (simulated h_f − measured mean)² / (SD_measured² + SD_sim² / n), with h_f the mean of the n replicates and SD_sim the scatter between packings ({}), at the simulated betas (points) and interpolated linearly in log beta between them (line). <i>What to look for:</i> the minimum (best estimate) and the betas where chi² stays within {} of it (the {}% interval); a minimum at the first or last simulated beta means the best beta may lie outside the simulated range. Not in the paper, which compares h_f with the measured mean ± SD only (Figs. 10 and 12).</figcaption></figure>",
                    base64(&bytes),
                    esc(&scatter),
                    trimmed(delta, 2),
                    trimmed(100.0 * confidence, 2),
                    m = esc(&material)
                );
            }
        }
    }

    if let Some(dir) = &post_dir {
        h += &posterior_html(dir)?;
    }

    h += "<h2 id=\"figures\">Figures</h2>\n";
    for fg in &figs {
        let png = PathBuf::from(format!("{}.png", fg.stem.display()));
        let bytes =
            std::fs::read(&png).with_context(|| format!("cannot read {}", png.display()))?;
        let _ = writeln!(
            h,
            "<figure id=\"{id}\"><img alt=\"{c}\" src=\"data:image/png;base64,{}\"><figcaption><b>{c}.</b> {} <i>What to look for:</i> {} <i>Paper:</i> {}.</figcaption></figure>",
            base64(&bytes),
            esc(&fg.shows),
            esc(&fg.look_for),
            esc(&fg.paper),
            id = anchor(fg),
            c = esc(&fg.caption)
        );
    }
    h += "</body>\n</html>\n";
    let path = a.dir.join("report.html");
    grainfall::io::write_atomically(&path, |w| w.write_all(h.as_bytes()))?;
    eprintln!(
        "wrote {} ({} figures, {:.1} MB, self-contained)",
        path.display(),
        figs.len(),
        h.len() as f64 / 1e6
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_matches_rfc4648() {
        assert_eq!(super::base64(b""), "");
        assert_eq!(super::base64(b"f"), "Zg==");
        assert_eq!(super::base64(b"fo"), "Zm8=");
        assert_eq!(super::base64(b"foo"), "Zm9v");
        assert_eq!(super::base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn one_number_format_per_column() {
        assert_eq!(super::exact_decimals(&[0.0005, 0.002, 0.005]), 4);
        assert_eq!(super::exact_decimals(&[100.0, 225.0]), 0);
        assert_eq!(super::exact_decimals(&[f64::NAN, 0.1]), 1);
        assert_eq!(
            super::significant_decimals(&[0.1811, 0.0039, f64::NAN], 3),
            5
        );
        assert_eq!(super::significant_decimals(&[38.6, 8.6], 3), 2);
        assert_eq!(super::fixed(f64::NAN, 2), "–");
        assert_eq!(super::fixed(0.5, 2), "0.50");
    }
}
