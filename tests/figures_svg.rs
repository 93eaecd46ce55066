//! What a reader of the figures and the report sees, checked on the drawings themselves: a
//! tiny sweep (120 spheres, 2 betas x 2 drop heights, about 15 s) through `sweep`, `figures`,
//! `calibrate` and `report`; then every SVG those commands and the drops wrote is read back and
//! must have numeric tick labels on both axes and a legend that covers no data point, line or
//! box mark; the report must be well-formed HTML whose every inlined image decodes.
//!
//! The plots state their plot area and legend frame in a comment (`src/io/plot.rs`); the test
//! finds that frame among the drawn rectangles, so a comment that does not match the drawing
//! fails too. Data are the markers (`<circle>`), the series lines (`<polyline>` of stroke width
//! 2) and the box marks (black filled `<rect>`) drawn before the legend.

use crate::common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn grainfall(args: &[&str]) -> String {
    let (ok, text) = common::grainfall(args);
    assert!(ok, "grainfall {args:?} failed:\n{text}");
    text
}

/// The tiny sweep's folder, with figures, calibration and report (made once per process).
fn sweep() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        // Under the build's own scratch folder, replaced at each run (the last one stays for a
        // look at the figures).
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("figures-sweep");
        let _ = std::fs::remove_dir_all(&dir);
        let d = dir.to_str().unwrap();
        let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/figures_sweep.toml");
        grainfall(&["sweep", file, "--out", d]);
        // Synthetic measurements from the beta = 0.005 drops, so calibrate has a fit to draw.
        let results = std::fs::read_to_string(dir.join("results.csv")).unwrap();
        let mut meas = String::from("material,h0_mm,h_f_mm,sd_mm\n");
        for l in results.lines().skip(1) {
            let f: Vec<&str> = l.split(',').collect();
            if f[2] == "0.005" {
                meas += &format!("{},{},{},0.3\n", f[1], f[3], f[4]);
            }
        }
        let m = dir.join("measured.csv");
        std::fs::write(&m, meas).unwrap();
        let m = m.to_str().unwrap();
        grainfall(&["figures", d, "--measured", m]);
        grainfall(&[
            "calibrate",
            "--measured",
            m,
            "--results",
            dir.join("results.csv").to_str().unwrap(),
        ]);
        grainfall(&["report", d, "--measured", m]);
        dir
    })
}

/// An element of an SVG: its name, attributes, text content and offset in the file.
#[derive(Debug)]
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    text: String,
    at: usize,
}

impl Element {
    fn get(&self, k: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(a, _)| a == k)
            .map(|(_, v)| v.as_str())
    }
    fn num(&self, k: &str) -> f64 {
        self.get(k)
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{} without a numeric {k}: {:?}", self.name, self.attrs))
    }
}

/// The elements of the flat SVG that plotters writes (no nesting besides text content).
fn elements(svg: &str) -> Vec<Element> {
    let mut out = Vec::new();
    let mut rest = svg;
    let mut offset = 0;
    while let Some(k) = rest.find('<') {
        let tag_start = offset + k;
        let after = &rest[k + 1..];
        let end = after.find('>').expect("every tag ends");
        let tag = &after[..end];
        let consumed = k + 1 + end + 1;
        if !(tag.starts_with('/') || tag.starts_with('!')) {
            let tag = tag.trim_end_matches('/');
            let (name, mut a) = tag.split_once(' ').unwrap_or((tag, ""));
            let mut attrs = Vec::new();
            while let Some(eq) = a.find("=\"") {
                let key = a[..eq].trim().to_string();
                let v = &a[eq + 2..];
                let close = v.find('"').expect("attribute value ends");
                attrs.push((key, v[..close].to_string()));
                a = &v[close + 1..];
            }
            let text = if name == "text" {
                let body = &rest[consumed..];
                body[..body.find("</text>").expect("text ends")]
                    .trim()
                    .to_string()
            } else {
                String::new()
            };
            out.push(Element {
                name: name.to_string(),
                attrs,
                text,
                at: tag_start,
            });
        }
        rest = &rest[consumed..];
        offset += consumed;
    }
    out
}

/// The four numbers of the geometry comment's `key="L T R B"`, or None for `"none"`.
fn geometry(svg: &str, key: &str) -> Option<[f64; 4]> {
    let comment = svg
        .lines()
        .find(|l| l.starts_with("<!-- grainfall-plot"))
        .expect("the plot's geometry comment");
    let v = comment
        .split(&format!("{key}=\""))
        .nth(1)
        .and_then(|r| r.split('"').next())
        .unwrap_or_else(|| panic!("no {key} in {comment}"));
    if v == "none" {
        return None;
    }
    let n: Vec<f64> = v.split(' ').map(|x| x.parse().unwrap()).collect();
    Some([n[0], n[1], n[2], n[3]])
}

/// Whether the segment a-b meets the rectangle [left, top, right, bottom].
fn segment_meets(a: (f64, f64), b: (f64, f64), r: [f64; 4]) -> bool {
    // Sampled at half-pixel steps: plain and independent of the plotting code's clipping.
    let n = ((b.0 - a.0).hypot(b.1 - a.1) * 2.0).ceil().max(1.0) as usize;
    (0..=n).any(|k| {
        let t = k as f64 / n as f64;
        let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
        x >= r[0] && x <= r[2] && y >= r[1] && y <= r[3]
    })
}

/// Checks one SVG; returns a description of each fault.
fn faults(path: &Path) -> Vec<String> {
    let svg = std::fs::read_to_string(path).unwrap();
    let els = elements(&svg);
    let mut bad = Vec::new();
    let [l, t, r, b] = geometry(&svg, "area").expect("a plot area");
    // Tick labels: numbers under the x axis, and right-aligned left of the y axis.
    let texts: Vec<&Element> = els
        .iter()
        .filter(|e| e.name == "text" && e.get("transform").is_none())
        .collect();
    let x_ticks: Vec<(f64, f64)> = texts
        .iter()
        .filter(|e| {
            let (x, y) = (e.num("x"), e.num("y"));
            y > b && y <= b + 30.0 && x >= l - 1.0 && x <= r + 1.0
        })
        .map(|e| (e.num("x"), e.text.parse::<f64>().unwrap_or(f64::NAN)))
        .collect();
    let y_ticks: Vec<(f64, f64)> = texts
        .iter()
        .filter(|e| {
            let (x, y) = (e.num("x"), e.num("y"));
            e.get("text-anchor") == Some("end")
                && x < l
                && x >= l - 40.0
                && y >= t - 2.0
                && y <= b + 2.0
        })
        .map(|e| (e.num("y"), e.text.parse::<f64>().unwrap_or(f64::NAN)))
        .collect();
    for (axis, ticks, increasing) in [("x", &x_ticks, true), ("y", &y_ticks, false)] {
        if ticks.len() < 2 {
            bad.push(format!("{axis} axis: {} tick label(s)", ticks.len()));
        } else if ticks.iter().any(|(_, v)| v.is_nan()) {
            bad.push(format!(
                "{axis} axis: a tick label is not a number: {ticks:?}"
            ));
        } else {
            // Values grow along x (left to right) and up the y axis (pixel y falling).
            let mut sorted = ticks.to_vec();
            sorted.sort_by(|p, q| p.0.total_cmp(&q.0));
            let ok = sorted.windows(2).all(|w| {
                if increasing {
                    w[1].1 > w[0].1
                } else {
                    w[1].1 < w[0].1
                }
            });
            if !ok {
                bad.push(format!("{axis} axis: tick labels out of order: {sorted:?}"));
            }
        }
    }
    // Both axes described (the y description is the rotated text).
    if !els
        .iter()
        .any(|e| e.name == "text" && e.get("transform").is_some_and(|v| v.starts_with("rotate")))
    {
        bad.push("no y-axis description".into());
    }
    if !texts
        .iter()
        .any(|e| e.num("y") > b + 30.0 && !e.text.is_empty())
    {
        bad.push("no x-axis description".into());
    }
    // The legend's frame and what lies under it.
    let Some(lg) = geometry(&svg, "legend") else {
        return bad;
    };
    let frame = els.iter().find(|e| {
        e.name == "rect"
            && e.num("x") == lg[0]
            && e.num("y") == lg[1]
            && e.num("width") == lg[2] - lg[0]
            && e.num("height") == lg[3] - lg[1]
    });
    let Some(frame) = frame else {
        bad.push(format!("no legend frame drawn at {lg:?}"));
        return bad;
    };
    for e in els.iter().filter(|e| e.at < frame.at) {
        let hit = match e.name.as_str() {
            "circle" => {
                let (cx, cy, rr) = (e.num("cx"), e.num("cy"), e.num("r"));
                cx + rr >= lg[0] && cx - rr <= lg[2] && cy + rr >= lg[1] && cy - rr <= lg[3]
            }
            "polyline" if e.get("stroke-width") == Some("2") => {
                let pts: Vec<(f64, f64)> = e
                    .get("points")
                    .unwrap_or("")
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect();
                pts.windows(2).any(|w| segment_meets(w[0], w[1], lg))
                    || (pts.len() == 1 && segment_meets(pts[0], pts[0], lg))
            }
            "rect" if e.get("fill") == Some("#000000") => {
                let (x, y) = (e.num("x"), e.num("y"));
                let (w, h) = (e.num("width"), e.num("height"));
                x <= lg[2] && x + w >= lg[0] && y <= lg[3] && y + h >= lg[1]
            }
            _ => false,
        };
        if hit {
            bad.push(format!(
                "the legend {lg:?} covers data: <{} {:?}>",
                e.name, e.attrs
            ));
            break;
        }
    }
    bad
}

/// Every SVG under `dir`, recursively, in name order.
fn svgs(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "svg") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_figure_has_labelled_axes_and_a_legend_clear_of_data() {
    let dir = sweep();
    let files = svgs(dir);
    let count = |sub: &str| {
        files
            .iter()
            .filter(|p| p.starts_with(dir.join(sub)))
            .count()
    };
    // 4 summary figures + 5 per drop height (2) from `figures`; 3 per drop (4) from the drops;
    // one misfit plot from `calibrate`.
    assert_eq!(count("figures"), 4 + 5 * 2, "{files:?}");
    assert_eq!(count("cases"), 3 * 4, "{files:?}");
    assert_eq!(count("calibration"), 1, "{files:?}");
    let mut report = Vec::new();
    for f in &files {
        for fault in faults(f) {
            report.push(format!("{}: {fault}", f.display()));
        }
    }
    // Any other folder of figures to check the same way, e.g. a quick sweep's:
    // GRAINFALL_CHECK_SVGS=runs/quick cargo test --release --test suite figures_svg::
    if let Some(extra) = std::env::var_os("GRAINFALL_CHECK_SVGS") {
        let extra = svgs(Path::new(&extra));
        println!("also checked {} SVG files", extra.len());
        for f in &extra {
            for fault in faults(f) {
                report.push(format!("{}: {fault}", f.display()));
            }
        }
    }
    assert!(report.is_empty(), "{}", report.join("\n"));

    // The checker itself: a legend moved onto the data and a plot stripped of its tick labels
    // are both caught.
    let f = dir.join("figures/hf_vs_beta_aluminium.svg");
    let svg = std::fs::read_to_string(&f).unwrap();
    let area = geometry(&svg, "area").unwrap();
    let lg = geometry(&svg, "legend").unwrap();
    let els = elements(&svg);
    let marker = els.iter().find(|e| e.name == "circle").expect("markers");
    let (cx, cy) = (marker.num("cx"), marker.num("cy"));
    let moved = svg
        .replace(
            &format!("legend=\"{} {} {} {}\"", lg[0], lg[1], lg[2], lg[3]),
            &format!(
                "legend=\"{} {} {} {}\"",
                cx - 5.0,
                cy - 5.0,
                cx - 5.0 + lg[2] - lg[0],
                cy - 5.0 + lg[3] - lg[1]
            ),
        )
        .replace(
            &format!("<rect x=\"{}\" y=\"{}\"", lg[0], lg[1]),
            &format!("<rect x=\"{}\" y=\"{}\"", cx - 5.0, cy - 5.0),
        );
    let probe = dir.join("probe.svg");
    std::fs::write(&probe, moved).unwrap();
    let found = faults(&probe);
    assert!(found.iter().any(|f| f.contains("covers data")), "{found:?}");
    // Remove every text of the x-tick band.
    let mut blank = svg.clone();
    let band: Vec<usize> = els
        .iter()
        .filter(|e| e.name == "text" && e.get("transform").is_none())
        .filter(|e| e.num("y") > area[3] && e.num("y") <= area[3] + 30.0)
        .map(|e| e.at)
        .collect();
    assert!(band.len() >= 2);
    for at in band.into_iter().rev() {
        let close = at + blank[at..].find("</text>").unwrap() + "</text>".len();
        blank.replace_range(at..close, "");
    }
    std::fs::write(&probe, blank).unwrap();
    let found = faults(&probe);
    assert!(found.iter().any(|f| f.starts_with("x axis")), "{found:?}");
}

/// Tags that have no closing tag in HTML.
const VOID: [&str; 8] = ["meta", "img", "br", "hr", "link", "input", "source", "wbr"];

/// Checks that every tag of `html` is closed in order; returns the open-tag names left or the
/// first mismatch as an error.
fn check_tags(html: &str) -> Result<(), String> {
    let mut stack: Vec<String> = Vec::new();
    let mut rest = html;
    while let Some(k) = rest.find('<') {
        rest = &rest[k + 1..];
        if let Some(after) = rest.strip_prefix("!--") {
            let end = after.find("-->").ok_or("unclosed comment")?;
            rest = &after[end + 3..];
            continue;
        }
        // The tag runs to the first '>' outside quotes.
        let mut quote = None;
        let end = rest
            .char_indices()
            .find(|&(_, c)| match (quote, c) {
                (None, '"' | '\'') => {
                    quote = Some(c);
                    false
                }
                (Some(q), c) if c == q => {
                    quote = None;
                    false
                }
                (None, '>') => true,
                _ => false,
            })
            .map(|(i, _)| i)
            .ok_or("a tag does not end")?;
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if tag.starts_with('!') {
            continue;
        }
        let name: String = tag
            .trim_start_matches('/')
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect::<String>()
            .to_ascii_lowercase();
        if name.is_empty() {
            return Err(format!("a '<' that starts no tag: <{tag}>"));
        }
        if tag.starts_with('/') {
            match stack.pop() {
                Some(open) if open == name => {}
                Some(open) => return Err(format!("</{name}> closes <{open}>")),
                None => return Err(format!("</{name}> closes nothing")),
            }
        } else if !VOID.contains(&name.as_str()) && !tag.ends_with('/') {
            if name == "style" || name == "script" {
                let close = format!("</{name}>");
                let end = rest.find(&close).ok_or(format!("<{name}> not closed"))?;
                rest = &rest[end + close.len()..];
            } else {
                stack.push(name);
            }
        }
    }
    if stack.is_empty() {
        Ok(())
    } else {
        Err(format!("tags left open: {stack:?}"))
    }
}

/// Standard base64 decoding (RFC 4648, with padding).
fn base64_decode(s: &str) -> Result<Vec<u8>, String> {
    let val = |c: u8| -> Result<u32, String> {
        Ok(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return Err(format!("not base64: {:?}", c as char)),
        } as u32)
    };
    let b = s.as_bytes();
    if !b.len().is_multiple_of(4) {
        return Err(format!("length {} is not a multiple of 4", b.len()));
    }
    let mut out = Vec::with_capacity(b.len() / 4 * 3);
    for q in b.chunks(4) {
        let pad = q.iter().rev().take_while(|&&c| c == b'=').count();
        let mut n = 0u32;
        for &c in &q[..4 - pad] {
            n = n << 6 | val(c)?;
        }
        n <<= 6 * pad as u32;
        out.extend_from_slice(&n.to_be_bytes()[1..4 - pad]);
    }
    Ok(out)
}

#[test]
fn the_report_is_valid_html_whose_images_all_decode() {
    let dir = sweep();
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    check_tags(&html).unwrap();
    let images: Vec<&str> = html
        .split("src=\"data:image/png;base64,")
        .skip(1)
        .map(|s| &s[..s.find('"').unwrap()])
        .collect();
    // Every figure of `figures` and the misfit plot, inlined.
    assert_eq!(images.len(), 4 + 5 * 2 + 1);
    for (k, b64) in images.iter().enumerate() {
        let png = base64_decode(b64).unwrap_or_else(|e| panic!("image {k}: {e}"));
        let img = image::load_from_memory_with_format(&png, image::ImageFormat::Png)
            .unwrap_or_else(|e| panic!("image {k} does not decode: {e}"));
        assert_eq!((img.width(), img.height()), (1000, 700), "image {k}");
    }
    // What a reader needs: a contents list, the run parameters, captions naming the paper's
    // figures, the first-contact and equilibrium columns.
    for needed in [
        "Contents",
        "Run parameters",
        "first floor contact",
        "equilibrium",
        "Fig. 13",
        "What to look for",
    ] {
        assert!(html.contains(needed), "the report lacks {needed:?}");
    }
    // A case's log ends with where the case is now, not with its .partial folder.
    let log = std::fs::read_to_string(dir.join("logs/TF1a.log")).unwrap();
    let last = log.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("finished: renamed to") && last.ends_with("cases/TF1a/"),
        "{last}"
    );
    assert_eq!(
        check_tags("<p><b>x</p></b>").unwrap_err(),
        "</p> closes <b>"
    );
    assert!(check_tags("<ul><li>a</ul>").is_err());
    assert_eq!(base64_decode("Zm9vYmE=").unwrap(), b"fooba");
}
