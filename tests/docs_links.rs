//! The documentation holds together: every relative link and image in README.md and docs/**.md
//! points at a file that exists (and an anchor into a markdown page at one of its headings),
//! and docs/guide.md documents every section and key a scenario file accepts, with the default
//! the code has.
//!
//! The keys come from the code itself (the default scenario serialized: every field of every
//! section, `None` options as nulls), so a key added to `src/io/scenario.rs` fails this test
//! until its row is in the guide's table for its section.

use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Pages linked before they land: written on another branch at the same time (the render
/// command's page). A link to one is accepted while the file is absent and checked like any
/// other once it exists; drop the entry when it has landed.
const LANDING_ELSEWHERE: &[&str] = &[];

/// README.md and every `.md` file under docs/, sorted.
fn pages() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        for e in rd {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "md") {
                out.push(p);
            }
        }
    }
    let root = Path::new(ROOT);
    let mut v = vec![root.join("README.md")];
    walk(&root.join("docs"), &mut v);
    v.sort();
    v
}

/// The text of a page with fenced code blocks and inline code spans blanked out (a link
/// inside code is an example, not a link), line numbers kept.
fn prose(text: &str) -> Vec<String> {
    let mut fenced = false;
    text.lines()
        .map(|line| {
            if line.trim_start().starts_with("```") {
                fenced = !fenced;
                return String::new();
            }
            if fenced {
                return String::new();
            }
            let mut out = String::with_capacity(line.len());
            let mut in_code = false;
            for c in line.chars() {
                if c == '`' {
                    in_code = !in_code;
                    out.push(' ');
                } else {
                    out.push(if in_code { ' ' } else { c });
                }
            }
            out
        })
        .collect()
}

/// The targets of the inline links and images (`[text](target)`, `![alt](target "title")`)
/// and of the reference definitions (`[name]: target`) of one line.
fn link_targets(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = line;
    while let Some(k) = rest.find("](") {
        let after = &rest[k + 2..];
        // up to the matching ')' (a target may hold balanced parentheses)
        let mut depth = 0usize;
        let mut end = None;
        for (i, c) in after.char_indices() {
            match c {
                '(' => depth += 1,
                ')' if depth == 0 => {
                    end = Some(i);
                    break;
                }
                ')' => depth -= 1,
                _ => {}
            }
        }
        let Some(end) = end else { break };
        let target = after[..end].trim();
        let target = target.split_whitespace().next().unwrap_or("");
        let target = target.trim_start_matches('<').trim_end_matches('>');
        out.push(target.to_string());
        rest = &after[end..];
    }
    let t = line.trim_start();
    if t.starts_with('[') {
        if let Some(k) = t.find("]:") {
            if let Some(target) = t[k + 2..].split_whitespace().next() {
                out.push(target.to_string());
            }
        }
    }
    out
}

/// `path` with its `.` and `..` components resolved by name (the file need not exist).
fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            std::path::Component::ParentDir => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

/// Whether a link leaves the repository or stays on its page (the test still checks an anchor
/// on its page against the page's headings).
fn is_external_or_anchor(target: &str) -> bool {
    target.is_empty()
        || target.starts_with('#')
        || target.starts_with("http://")
        || target.starts_with("https://")
        || target.starts_with("mailto:")
}

/// The anchors GitHub gives the headings of a markdown page: the heading's text lowercased,
/// everything but letters, digits, `-`, `_` and spaces dropped, spaces made `-`; a repeated
/// anchor gets `-1`, `-2`, ... (fenced code is not a heading).
fn anchors(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut seen: Vec<String> = Vec::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        }
        if fenced || !line.starts_with('#') {
            continue;
        }
        let title = line.trim_start_matches('#');
        if !title.starts_with(' ') {
            continue;
        }
        let slug: String = title
            .trim()
            .to_lowercase()
            .chars()
            .filter(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | ' '))
            .map(|c| if c == ' ' { '-' } else { c })
            .collect();
        let n = seen.iter().filter(|a| *a == &slug).count();
        out.push(if n == 0 {
            slug.clone()
        } else {
            format!("{slug}-{n}")
        });
        seen.push(slug);
    }
    out
}

#[test]
fn anchors_are_made_as_github_makes_them() {
    let page = "# A title\n## Chung & Ooi (2011): `grainfall validate`\n```\n# not a heading\n```\n## Where the curves part, and why\n## A title\n## A title extra\n#nope";
    assert_eq!(
        anchors(page),
        [
            "a-title",
            "chung--ooi-2011-grainfall-validate",
            "where-the-curves-part-and-why",
            "a-title-1",
            "a-title-extra"
        ]
    );
}

#[test]
fn relative_links_and_images_point_at_files_that_exist() {
    let root = Path::new(ROOT);
    let mut broken = Vec::new();
    let mut checked = 0;
    let pages = pages();
    assert!(pages.len() >= 6, "README.md and docs/*.md: {pages:?}");
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        let dir = page.parent().unwrap();
        for (n, line) in prose(&text).iter().enumerate() {
            for target in link_targets(line) {
                if is_external_or_anchor(&target) && !target.starts_with('#') {
                    continue;
                }
                let (file, anchor) = target.split_once('#').unwrap_or((&target, ""));
                let file = file.split('?').next().unwrap();
                checked += 1;
                let path = if file.is_empty() {
                    page.clone()
                } else {
                    dir.join(file)
                };
                // An anchor into a markdown page must be one of its headings.
                if !anchor.is_empty() && path.extension().is_some_and(|x| x == "md") {
                    if let Ok(target_text) = std::fs::read_to_string(&path) {
                        if !anchors(&target_text).iter().any(|a| a == anchor) {
                            broken.push(format!(
                                "{}:{}: {target} (no heading with that anchor)",
                                page.strip_prefix(root).unwrap().display(),
                                n + 1
                            ));
                        }
                    }
                }
                let landing = LANDING_ELSEWHERE
                    .iter()
                    .any(|p| normalize(&path) == normalize(&root.join(p)));
                if !path.exists() && !landing {
                    broken.push(format!(
                        "{}:{}: {target}",
                        page.strip_prefix(root).unwrap().display(),
                        n + 1
                    ));
                }
            }
        }
    }
    assert!(
        checked > 20,
        "only {checked} links found: is the parser blind?"
    );
    assert!(
        broken.is_empty(),
        "broken relative links (file:line: target):\n  {}",
        broken.join("\n  ")
    );
}

#[test]
fn the_link_parser_finds_what_it_must_and_nothing_else() {
    let l = "see [the guide](docs/guide.md#scenario-files), ![a plot](p.png \"title\") and [x](https://e.org)";
    assert_eq!(
        link_targets(l),
        ["docs/guide.md#scenario-files", "p.png", "https://e.org"]
    );
    assert_eq!(link_targets("[ref]: ../a(b).md"), ["../a(b).md"]);
    assert_eq!(link_targets("[a](f(1).md) text"), ["f(1).md"]);
    let p = prose("a `[no](x.md)` b\n```\n[no](y.md)\n```\n[yes](z.md)");
    let found: Vec<String> = p.iter().flat_map(|l| link_targets(l)).collect();
    assert_eq!(found, ["z.md"]);
    assert!(is_external_or_anchor("#top") && !is_external_or_anchor("guide.md#top"));
}

/// The rows of the markdown tables under the heading that contains `heading`, up to the next
/// heading of the same or a higher level: first cell (without backticks) -> the row's cells.
fn table_rows(guide: &str, heading: &str) -> Option<Vec<(String, Vec<String>)>> {
    let lines: Vec<&str> = guide.lines().collect();
    let start = lines
        .iter()
        .position(|l| l.starts_with('#') && l.contains(heading))?;
    let level = lines[start].chars().take_while(|&c| c == '#').count();
    let mut rows = Vec::new();
    for l in &lines[start + 1..] {
        if l.starts_with('#') && l.chars().take_while(|&c| c == '#').count() <= level {
            break;
        }
        let t = l.trim();
        if t.starts_with('|') && !t.starts_with("|---") {
            // `\|` is a pipe inside a cell, not a cell's end
            let cells: Vec<String> = t
                .replace("\\|", "\u{1}")
                .trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect();
            let key = cells[0].trim_matches('`').to_string();
            rows.push((key, cells));
        }
    }
    Some(rows)
}

/// Whether the guide's default cell says the code's default: the same number (the cell's
/// first word, so `0.302 kPa` or `9.81e-3` match), the same word or string, for an option the
/// code leaves unset (`null`) anything but a bare number, and for an empty list `[]` or `none`.
fn default_matches(cell: &str, value: &serde_json::Value) -> bool {
    let word = cell
        .split_whitespace()
        .next()
        .unwrap_or("")
        .trim_matches(|c| c == '`' || c == '"' || c == ',' || c == ';');
    match value {
        serde_json::Value::Number(n) => word.parse::<f64>().ok() == n.as_f64(),
        serde_json::Value::String(s) => word == s,
        serde_json::Value::Bool(b) => word == b.to_string(),
        serde_json::Value::Null => !cell.is_empty() && word.parse::<f64>().is_err(),
        // a list: `[]` or `none` when empty, else the list as the code writes it
        serde_json::Value::Array(a) if a.is_empty() => word == "[]" || word == "none",
        serde_json::Value::Array(_) => cell.replace(' ', "").contains(&value.to_string()),
        _ => false,
    }
}

#[test]
fn the_guide_documents_every_scenario_section_and_key_with_its_default() {
    let guide = std::fs::read_to_string(Path::new(ROOT).join("docs/guide.md")).unwrap();
    let defaults = serde_json::to_value(grainfall::io::scenario::Scenario::default()).unwrap();
    let serde_json::Value::Object(top) = defaults else {
        panic!("a scenario serializes as a table")
    };
    let mut missing = Vec::new();
    let mut keys = 0;
    let mut check = |heading: &str, section: &str, key: &str, value: &serde_json::Value| {
        keys += 1;
        let Some(rows) = table_rows(&guide, heading) else {
            missing.push(format!("no heading with {heading} (for {section}{key})"));
            return;
        };
        match rows.iter().find(|(k, _)| k == key) {
            None => missing.push(format!(
                "{section}{key}: no row under the heading {heading}"
            )),
            Some((_, cells)) => {
                // | key | unit | default | range | meaning |
                let cell = cells.get(2).map(String::as_str).unwrap_or("");
                if !default_matches(cell, value) {
                    missing.push(format!(
                        "{section}{key}: the guide's default is '{cell}', the code's {value}"
                    ));
                }
            }
        }
    };
    for (name, value) in &top {
        match value {
            serde_json::Value::Object(section) => {
                let heading = format!("`[{name}]`");
                for (key, v) in section {
                    check(&heading, &format!("{name}."), key, v);
                }
            }
            v => check("Top-level keys", "", name, v),
        }
    }
    assert!(
        keys > 40,
        "only {keys} keys: did the scenario change shape?"
    );
    assert!(
        missing.is_empty(),
        "docs/guide.md does not document these scenario keys as the code has them \
         (each section a heading with `[section]`, each key a row | `key` | unit | default | \
         range | meaning |):\n  {}",
        missing.join("\n  ")
    );
}

/// The paper study's page shows the committed drops as they are: its table of finished drops
/// and its conclusions table are what `scripts/paper_study_page.py` makes of
/// docs/paper-study/run (a sync committed without the page, or a page edited by hand, fails).
#[test]
fn the_paper_study_page_tables_are_those_of_its_committed_drops() {
    let out = std::process::Command::new("python3")
        .arg(Path::new(ROOT).join("scripts/paper_study_page.py"))
        .arg("--check")
        .output()
        .expect("python3 runs (the Python package's tests need it too)");
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
