//! `grainfall figures` and `grainfall report`: the paper's figures and a one-page HTML report
//! from a sweep folder.

use super::sweep::collect;
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use grainfall::io::plot::{self, BoxMark, Plot, Series, Spread, Style};
use grainfall::io::results::{read_columns, read_measured, Measured, ResultRow, Stats};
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

/// A written figure: file stem (without extension) and caption.
pub struct Figure {
    /// Path without extension (`.png` and `.svg` exist).
    pub stem: PathBuf,
    /// What it shows.
    pub caption: String,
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
    #[allow(clippy::too_many_arguments)]
    fn save(
        &mut self,
        name: &str,
        caption: String,
        x_label: &str,
        y_label: &str,
        series: &[Series],
        style: Style,
        x_log: bool,
        boxes: &[BoxMark],
        spreads: &[Spread],
    ) -> Result<()> {
        let stem = self.out.join(name);
        let p = Plot {
            title: &caption,
            x_label,
            y_label,
            series,
            style,
            x_log,
            boxes,
            boxes_label: if boxes.is_empty() {
                ""
            } else {
                "measured (mean ± SD)"
            },
            spreads,
            ..Default::default()
        };
        plot::save(&p, &stem).map_err(|e| anyhow!("{e}"))?;
        self.list.push(Figure { stem, caption });
        Ok(())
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
        let betas = distinct(rs.iter().map(|r| r.beta));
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
        // One run per (beta, h0) for the figures of single drops: the first replicate.
        let by = |b: f64, h: f64| {
            rs.iter()
                .filter(|r| r.beta == b && r.h0_mm == h)
                .min_by_key(|r| r.replicate)
                .copied()
        };
        // Every replicate of (beta, h0), for the h_f figures.
        let runs = |b: f64, h: f64| -> Vec<f64> {
            rs.iter()
                .filter(|r| r.beta == b && r.h0_mm == h)
                .map(|r| r.h_f_mm)
                .collect()
        };
        let replicated = betas
            .iter()
            .any(|&b| heights.iter().any(|&h| runs(b, h).len() > 1));
        // The h_f figures draw replicate means; with replicates, also mean ± SD bars and each
        // run as a faint point. `pairs` lists (series key, x) for the series in order.
        let hf_mean = |b: f64, h: f64| Stats::of(runs(b, h));
        let spread = |pairs: Vec<Vec<(f64, f64, f64)>>| -> Vec<Spread> {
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
            betas
                .iter()
                .map(|&b| heights.iter().map(|&h| (b, h, h)).collect())
                .collect(),
        );
        let hf_spread_beta = spread(
            heights
                .iter()
                .map(|&h| betas.iter().map(|&b| (b, h, b)).collect())
                .collect(),
        );
        let mean_label = if replicated {
            " (replicate means ± SD)"
        } else {
            ""
        };
        // Figs. 10/12: h_f against h0, one line per beta.
        let hf_per_beta: Vec<Series> = betas
            .iter()
            .map(|&b| Series {
                label: format!("beta = {b}"),
                points: heights
                    .iter()
                    .filter(|&&h| by(b, h).is_some())
                    .map(|&h| (h, hf_mean(b, h).mean))
                    .collect(),
            })
            .collect();
        f.save(
            &format!("hf_vs_h0_{mat}"),
            format!("{mat}: final height against drop height (Figs. 10, 12){mean_label}"),
            "drop height h0 (mm)",
            "final height h_f (mm)",
            &hf_per_beta,
            Style::LinePoints,
            false,
            &meas,
            &hf_spread_h0,
        )?;
        // Fig. 13: h_f against beta, one line per h0.
        let per_h0 = |val: fn(&ResultRow) -> f64| -> Vec<Series> {
            heights
                .iter()
                .map(|&h| Series {
                    label: format!("h0 = {h} mm"),
                    points: betas
                        .iter()
                        .filter_map(|&b| by(b, h).map(|r| (b, val(r))))
                        .collect(),
                })
                .collect()
        };
        let log_beta = betas.iter().all(|&b| b > 0.0) && betas.len() > 1;
        let hf_per_h0: Vec<Series> = heights
            .iter()
            .map(|&h| Series {
                label: format!("h0 = {h} mm"),
                points: betas
                    .iter()
                    .filter(|&&b| by(b, h).is_some())
                    .map(|&b| (b, hf_mean(b, h).mean))
                    .collect(),
            })
            .collect();
        f.save(
            &format!("hf_vs_beta_{mat}"),
            format!("{mat}: final height against beta (Fig. 13){mean_label}"),
            "damping ratio beta",
            "final height h_f (mm)",
            &hf_per_h0,
            Style::LinePoints,
            log_beta,
            &[],
            &hf_spread_beta,
        )?;
        // Figs. 18-19: energies at first floor contact against beta.
        f.save(
            &format!("potential_at_first_contact_{mat}"),
            format!("{mat}: potential energy at first floor contact (Fig. 18)"),
            "damping ratio beta",
            "potential energy (J)",
            &per_h0(|r| r.potential_at_first_contact_j),
            Style::LinePoints,
            log_beta,
            &[],
            &[],
        )?;
        f.save(
            &format!("kinetic_at_first_contact_{mat}"),
            format!("{mat}: kinetic energy at first floor contact (Fig. 19)"),
            "damping ratio beta",
            "kinetic energy (J)",
            &per_h0(|r| r.kinetic_at_first_contact_j),
            Style::LinePoints,
            log_beta,
            &[],
            &[],
        )?;
        // Per drop height: time series per beta (Figs. 14-16, 20-21) and Fig. 17.
        for &h in &heights {
            let cases: Vec<&ResultRow> = betas.iter().filter_map(|&b| by(b, h)).collect();
            let mut energy: [Vec<Series>; 3] = Default::default();
            let mut coord = Vec::new();
            let mut disp = Vec::new();
            for r in &cases {
                let case = dir.join("cases").join(&r.test);
                let label = format!("beta = {}", r.beta);
                let c = read_columns(
                    &case.join("series.csv"),
                    &[
                        "t_real_s",
                        "potential_j",
                        "kinetic_j",
                        "rotational_j",
                        "total_j",
                        "coordination",
                    ],
                )?;
                // Normalised by the energy at release (all potential: the sample is at rest).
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
            let hs = format!("{h}").replace('.', "p");
            let time = "real-equivalent time since release (s)";
            for (k, (what, fig)) in [("potential", 14), ("kinetic", 15), ("total", 16)]
                .iter()
                .enumerate()
            {
                f.save(
                    &format!("energy_{what}_{mat}_h{hs}"),
                    format!("{mat}, h0 = {h} mm: normalised {what} energy (Fig. {fig})"),
                    time,
                    &format!("{what} energy / energy at release"),
                    &energy[k],
                    Style::Line,
                    false,
                    &[],
                    &[],
                )?;
            }
            f.save(
                &format!("coordination_{mat}_h{hs}"),
                format!("{mat}, h0 = {h} mm: coordination number (Figs. 20, 21)"),
                time,
                "sphere-sphere contacts per sphere",
                &coord,
                Style::Line,
                false,
                &[],
                &[],
            )?;
            if !disp.is_empty() {
                f.save(
                    &format!("dispersion_{mat}_h{hs}"),
                    format!("{mat}, h0 = {h} mm: spheres at first floor contact (Fig. 17)"),
                    "x (mm)",
                    "height z of the sphere centre (mm)",
                    &disp,
                    Style::Points,
                    false,
                    &[],
                    &[],
                )?;
            }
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

/// Standard base64 (RFC 4648) of `data`, for images inlined in the report.
fn base64(data: &[u8]) -> String {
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

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// `grainfall report`: one self-contained HTML page (images inlined) with the results table,
/// the calibration (when `calibration.json` is in the folder) and every figure.
pub fn report_cmd(a: ReportArgs) -> Result<()> {
    let measured = load_measured(&a.measured)?;
    let rows = rows_for(&a.dir)?;
    let figs = make_figures(&a.dir, &rows, &a.dir.join("figures"), &measured)?;
    let title = a
        .dir
        .join("sweep.toml")
        .is_file()
        .then(|| SweepFile::from_file(&a.dir.join("sweep.toml")).ok())
        .flatten()
        .map(|s| s.name)
        .unwrap_or_else(|| a.dir.display().to_string());
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>grainfall sweep {t}</title>\n<style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #bbb;padding:2px 6px;text-align:right}}img{{max-width:100%}}figure{{margin:1em 0}}</style></head><body>\n<h1>grainfall sweep: {t}</h1>\n<p>{} finished drops, grainfall {}. Final heights h_f by the top-layer column rule; energies in J; times are real-equivalent seconds.</p>\n",
        rows.len(),
        env!("CARGO_PKG_VERSION"),
        t = esc(&title)
    );
    h += "<h2>Results</h2>\n<table><tr><th>test</th><th>material</th><th>beta</th><th>h0 (mm)</th><th>h_f (mm)</th><th>h_f surface rule (mm)</th><th>packing fraction</th><th>max kinetic (J)</th><th>steps</th><th>wall clock (s)</th></tr>\n";
    for r in &rows {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.2}</td><td>{:.4}</td><td>{:.4e}</td><td>{}</td><td>{:.0}</td></tr>",
            esc(&r.test), esc(&r.material), r.beta, r.h0_mm, r.h_f_mm, r.h_f_surface_mm, r.packing_fraction, r.max_kinetic_j, r.steps, r.wall_clock_s
        );
    }
    h += "</table>\n";
    let cal = a.dir.join("calibration").join("calibration.json");
    let cal = if cal.is_file() {
        Some(cal)
    } else {
        Some(a.dir.join("calibration.json")).filter(|p| p.is_file())
    };
    if let Some(cal) = cal {
        let v: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(&cal)
                .with_context(|| format!("cannot read {}", cal.display()))?,
        )
        .with_context(|| format!("{}: not JSON", cal.display()))?;
        h += "<h2>Calibration of beta</h2>\n<ul>\n";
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
            for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
                let p = e.path();
                if p.extension().is_some_and(|x| x == "png") {
                    let bytes = std::fs::read(&p)
                        .with_context(|| format!("cannot read {}", p.display()))?;
                    let _ = writeln!(
                        h,
                        "<figure><img alt=\"misfit\" src=\"data:image/png;base64,{}\"></figure>",
                        base64(&bytes)
                    );
                }
            }
        }
    }
    h += "<h2>Figures</h2>\n";
    for fg in &figs {
        let png = fg.stem.with_extension("png");
        let png = if png.is_file() {
            png
        } else {
            PathBuf::from(format!("{}.png", fg.stem.display()))
        };
        let bytes =
            std::fs::read(&png).with_context(|| format!("cannot read {}", png.display()))?;
        let _ = writeln!(
            h,
            "<figure><img alt=\"{c}\" src=\"data:image/png;base64,{}\"><figcaption>{c}</figcaption></figure>",
            base64(&bytes),
            c = esc(&fg.caption)
        );
    }
    h += "</body></html>\n";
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
}
