//! `grainfall validate`: Chung & Ooi's (2011) eight impact benchmarks, written as CSV, plots,
//! JSON and one HTML page, with a table on the terminal.

use super::figures::{base64, esc};
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use grainfall::io::plot::{self, Plot, Series, Style};
use grainfall::io::{table, write_atomically};
use grainfall::protocol::validate::{
    run_validation, Row, Summary, TestReport, ValidateOptions, Validation,
};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `grainfall validate`.
#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// Folder for the CSV files, plots, validation.json and validation.html (created).
    #[arg(long, default_value = "validation")]
    out: PathBuf,
    /// Run only test N (1 to 8; repeat the option for several).
    #[arg(long = "test", value_name = "N")]
    tests: Vec<u32>,
    /// A subset fast enough for CI: fewer angles, spins and restitutions per test.
    #[arg(long)]
    quick: bool,
    /// A named set of contact options: paper (the default: simplified Mindlin, no tangential
    /// damping, no rolling resistance) or dem-benchmark (Kratos' Hertz-Mindlin, whose results
    /// are the benchmark's digitised curves: `--tangential mindlin_rescale/force
    /// --tangential-damping tsuji`, a tangential dashpot with the normal dashpot's beta). The
    /// options below change what it sets.
    #[arg(long, default_value = "paper")]
    contact_preset: String,
    #[command(flatten)]
    contact: super::contact::ContactArgs,
}

#[derive(Serialize)]
struct JsonTest<'a> {
    number: u32,
    title: &'a str,
    notes: &'a [String],
    summary: Summary,
    rows: &'a [Row],
}

#[derive(Serialize)]
struct Json<'a> {
    grainfall: &'static str,
    reference: &'static str,
    quick: bool,
    /// The contact options the impacts ran with.
    contact: grainfall::contact::ContactOptions,
    contact_preset: &'a str,
    passed: bool,
    tests: Vec<JsonTest<'a>>,
}

/// A row of `test<N>.csv`: one comparison of a [`Row`] (numbers as `{}` prints them, NaN as
/// an empty field).
#[derive(Serialize, Deserialize)]
struct CsvLine {
    test: u32,
    material: String,
    x_name: String,
    #[serde(with = "table::num")]
    x: f64,
    quantity: String,
    #[serde(with = "table::num")]
    simulated: f64,
    #[serde(with = "table::num")]
    reference: f64,
    source: String,
    #[serde(with = "table::num")]
    error: f64,
    /// `absolute` or `relative`.
    error_kind: String,
    #[serde(with = "table::opt_num")]
    tolerance: Option<f64>,
    /// `pass`, `FAIL`, or empty for a comparison without a tolerance.
    pass: String,
}

fn write_csv(path: &Path, t: &TestReport) -> Result<()> {
    let lines: Vec<CsvLine> = t
        .rows
        .iter()
        .map(|r| CsvLine {
            test: t.number,
            material: r.material.clone(),
            x_name: r.x_name.clone(),
            x: r.x,
            quantity: r.quantity.clone(),
            simulated: r.simulated,
            reference: r.reference,
            source: r.source.clone(),
            error: r.error,
            error_kind: if r.absolute_error {
                "absolute"
            } else {
                "relative"
            }
            .into(),
            tolerance: r.tolerance,
            pass: match r.pass {
                Some(true) => "pass",
                Some(false) => "FAIL",
                None => "",
            }
            .into(),
        })
        .collect();
    write_atomically(path, |w| table::write(w, &lines))?;
    Ok(())
}

/// Draws every figure of `t` into `out`; returns the PNG paths with their titles.
fn draw(out: &Path, t: &TestReport) -> Result<Vec<(PathBuf, String)>> {
    let mut pngs = Vec::new();
    for f in &t.figures {
        // grainfall's series first, so the references are drawn over them.
        let mut ordered: Vec<_> = f.series.iter().collect();
        ordered.sort_by_key(|s| !s.label.contains("grainfall"));
        let series: Vec<Series> = ordered
            .into_iter()
            .map(|s| Series {
                label: s.label.clone(),
                points: s.points.clone(),
            })
            .collect();
        let plot = Plot {
            title: &f.title,
            x_label: &f.x_label,
            y_label: &f.y_label,
            series: &series,
            style: Style::LinePoints,
            ..Default::default()
        };
        let paths = plot::save(&plot, &out.join(&f.stem))?;
        pngs.push((paths[0].clone(), f.title.clone()));
    }
    Ok(pngs)
}

/// The table printed at the end (also in the HTML page and the README).
pub fn table(v: &Validation) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| test | what | checks | failed | worst error vs theory (quantity) | deviation from the paper's curves: all (gross sliding / sticking) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    let pct = |d: Option<f64>| d.map_or("-".to_string(), |d| format!("{:.1}%", 100.0 * d));
    for t in &v.tests {
        let m = t.summary();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.2e} ({}) | {} |",
            m.number,
            m.title,
            m.checks,
            m.failed,
            m.worst_error,
            m.worst_quantity,
            match (m.paper_deviation_sliding, m.paper_deviation_sticking) {
                _ if m.paper_deviation.is_none() => "no digitised curve".to_string(),
                (None, None) => pct(m.paper_deviation),
                (a, b) => format!("{} ({} / {})", pct(m.paper_deviation), pct(a), pct(b)),
            }
        );
    }
    s
}

fn html(v: &Validation, pngs: &[(u32, PathBuf, String)], table_md: &str) -> Result<String> {
    let mut h = String::new();
    h += "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>grainfall validate</title>\n<style>body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse;font-size:90%}td,th{border:1px solid #bbb;padding:2px 6px}td.n{text-align:right}tr.fail{background:#fdd}img{max-width:100%}</style></head><body>\n";
    let _ = writeln!(
        h,
        "<h1>grainfall {}: Chung &amp; Ooi (2011) impact benchmarks</h1>",
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        h,
        "<p>Y. C. Chung, J. Y. Ooi, Benchmark tests for verifying discrete element modelling codes at particle impact level, Granular Matter 13 (2011) 643&ndash;656. Checks against theory pass within their tolerance; the deviation from the paper's digitised curves (Kratos' measure, sum |sim &minus; ref| / sum |ref|) is reported, not judged.{}</p>",
        if v.quick { " <b>Quick subset.</b>" } else { "" }
    );
    h += "<table><tr><th>test</th><th>what</th><th>checks</th><th>failed</th><th>worst error vs theory (quantity)</th><th>deviation from the paper's curves: all (gross sliding / sticking)</th></tr>\n";
    for line in table_md.lines().skip(2) {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        h += "<tr>";
        for c in cells {
            let _ = write!(h, "<td>{}</td>", esc(c));
        }
        h += "</tr>\n";
    }
    h += "</table>\n";
    for t in &v.tests {
        let _ = writeln!(h, "<h2>Test {}: {}</h2>", t.number, esc(&t.title));
        h += "<ul>";
        for n in &t.notes {
            let _ = write!(h, "<li>{}</li>", esc(n));
        }
        h += "</ul>\n";
        for (n, png, title) in pngs {
            if *n == t.number {
                let data =
                    std::fs::read(png).with_context(|| format!("cannot read {}", png.display()))?;
                let _ = writeln!(
                    h,
                    "<figure><img alt=\"{0}\" src=\"data:image/png;base64,{1}\"><figcaption>{0}</figcaption></figure>",
                    esc(title),
                    base64(&data)
                );
            }
        }
        h += "<details><summary>checks against theory and shape bounds</summary><table><tr><th>material</th><th>x</th><th>quantity</th><th>simulated</th><th>reference</th><th>source</th><th>error</th><th>tolerance</th><th></th></tr>\n";
        for r in t.rows.iter().filter(|r| r.pass.is_some()) {
            let _ = writeln!(
                h,
                "<tr{}><td>{}</td><td class=n>{} = {:.4}</td><td>{}</td><td class=n>{:.6e}</td><td class=n>{:.6e}</td><td>{}</td><td class=n>{:.2e} {}</td><td class=n>{}</td><td>{}</td></tr>",
                if r.pass == Some(false) { " class=fail" } else { "" },
                esc(&r.material),
                esc(&r.x_name),
                r.x,
                esc(&r.quantity),
                r.simulated,
                r.reference,
                esc(&r.source),
                r.error,
                if r.absolute_error { "abs" } else { "rel" },
                r.tolerance.map(|x| format!("{x:.0e}")).unwrap_or_default(),
                if r.pass == Some(true) { "pass" } else { "FAIL" }
            );
        }
        h += "</table></details>\n";
    }
    h += "</body></html>\n";
    Ok(h)
}

/// Runs `grainfall validate`.
pub fn validate_cmd(a: ValidateArgs) -> Result<()> {
    let tests = if a.tests.is_empty() {
        (1..=8).collect()
    } else {
        for &n in &a.tests {
            if !(1..=8).contains(&n) {
                bail!("--test {n}: out of range (allowed: 1 to 8)");
            }
        }
        a.tests.clone()
    };
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("--out: cannot create {}", a.out.display()))?;
    let preset = grainfall::contact::ContactOptions::preset(&a.contact_preset)
        .map_err(|e| anyhow!("--{e}"))?;
    let contact = a.contact.options(preset).map_err(|e| anyhow!("--{e}"))?;
    if a.contact.rolling_friction.is_some() {
        bail!("--rolling-friction: not used by validate (Chung & Ooi's tests have no rolling resistance)");
    }
    eprintln!("contact: {}", contact.describe());
    let opts = ValidateOptions {
        tests,
        quick: a.quick,
        contact,
    };
    let start = Instant::now();
    let v =
        run_validation(&opts, &mut |n| eprintln!("test {n} ...")).map_err(|e| anyhow!("{e}"))?;
    let mut pngs = Vec::new();
    for t in &v.tests {
        write_csv(&a.out.join(format!("test{}.csv", t.number)), t)?;
        for (p, title) in draw(&a.out, t)? {
            pngs.push((t.number, p, title));
        }
    }
    let json = Json {
        grainfall: env!("CARGO_PKG_VERSION"),
        reference: "Chung & Ooi (2011), Granular Matter 13: 643-656",
        quick: v.quick,
        contact,
        contact_preset: &a.contact_preset,
        passed: v.passed(),
        tests: v
            .tests
            .iter()
            .map(|t| JsonTest {
                number: t.number,
                title: &t.title,
                notes: &t.notes,
                summary: t.summary(),
                rows: &t.rows,
            })
            .collect(),
    };
    let text = serde_json::to_string_pretty(&json)?;
    write_atomically(&a.out.join("validation.json"), |w| {
        w.write_all(text.as_bytes())
    })?;
    let table_md = table(&v);
    let page = html(&v, &pngs, &table_md)?;
    write_atomically(&a.out.join("validation.html"), |w| {
        w.write_all(page.as_bytes())
    })?;
    print!("{table_md}");
    println!(
        "{} in {:.1} s; CSV, plots, validation.json and validation.html in {}",
        if v.passed() {
            "all checks pass"
        } else {
            "SOME CHECKS FAIL"
        },
        start.elapsed().as_secs_f64(),
        a.out.display()
    );
    if !v.passed() {
        let failed: usize = v.tests.iter().map(|t| t.summary().failed).sum();
        bail!("{failed} validation checks failed (see the FAIL rows of the CSV files)");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `test<N>.csv` as versions before the csv crate wrote it.
    fn old_text(t: &TestReport) -> String {
        let field = |s: &str| {
            if s.contains([',', '"', '\n']) {
                format!("\"{}\"", s.replace('"', "\"\""))
            } else {
                s.to_string()
            }
        };
        let num = |x: f64| {
            if x.is_finite() {
                format!("{x}")
            } else {
                String::new()
            }
        };
        let mut out = String::from("test,material,x_name,x,quantity,simulated,reference,source,error,error_kind,tolerance,pass\n");
        for r in &t.rows {
            out += &format!(
                "{},{},{},{},{},{},{},{},{},{},{},{}\n",
                t.number,
                field(&r.material),
                field(&r.x_name),
                num(r.x),
                field(&r.quantity),
                num(r.simulated),
                num(r.reference),
                field(&r.source),
                num(r.error),
                if r.absolute_error {
                    "absolute"
                } else {
                    "relative"
                },
                r.tolerance.map(num).unwrap_or_default(),
                match r.pass {
                    Some(true) => "pass",
                    Some(false) => "FAIL",
                    None => "",
                }
            );
        }
        out
    }

    #[test]
    fn validation_csv_keeps_its_text() {
        let row = |k: u32, source: &str| Row {
            material: "Al alloy".into(),
            x_name: "overlap (µm)".into(),
            x: k as f64 / 3.0,
            quantity: "normal force, on loading \"kN\"".into(),
            simulated: if k == 1 { f64::NAN } else { 1e-9 * k as f64 },
            reference: 225.0,
            source: source.into(),
            error: 0.1 + 0.2,
            absolute_error: k.is_multiple_of(2),
            tolerance: (k > 0).then_some(0.05),
            pass: [None, Some(true), Some(false)][k as usize % 3],
            regime: String::new(),
        };
        let t = TestReport {
            number: 4,
            title: "t".into(),
            rows: vec![
                row(0, "Chung & Ooi (2011), Fig. 5"),
                row(1, "theory"),
                row(2, "line\nbreak"),
            ],
            figures: Vec::new(),
            notes: Vec::new(),
        };
        let dir = std::env::temp_dir().join(format!("grainfall-vcsv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("test4.csv");
        write_csv(&path, &t).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(text, old_text(&t));
    }
}
