//! Sweep files (TOML): every combination of samples, damping ratios and drop heights.
//!
//! ```toml
//! name = "quick"
//! prefix = "T"                 # case names: prefix + sample + beta number + height letter
//! damping = "paper"            # damping model of the drops (default: each sample's scenario)
//! betas = [0.002, 0.005]       # numbered 1, 2, ... in this order
//! h0_mm = [100.0, 150.0, 225.0] # lettered a, b, c, ... in this order
//!
//! [[samples]]
//! name = "Q"                   # one letter or word, used in the case names
//! scenario = "quick-sample.toml" # a scenario file (relative to this file) or paper:SA / paper:SS
//! # sample_file = "SA.sample"  # optional: a sample prepared already (relative to this file)
//! ```
//!
//! With `betas` and `h0_mm` listed in the paper's order (0.0005 … 0.005; 225, 425, 800, 100,
//! 150, 600, 1000, 1200 mm) and samples `A` and `S`, the case names are the paper's test names
//! (`TA3b` is aluminium, beta 0.002, h0 425 mm).

use super::scenario::{locate_key, read_text, toml_error, ScenarioError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Most betas or heights a sweep may list (the letters a..z name the heights).
pub const MAX_LEVELS: usize = 26;

/// A parsed and checked sweep file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Name of the sweep (for reports).
    pub name: String,
    /// Prefix of every case name.
    #[serde(default = "default_prefix")]
    pub prefix: String,
    /// Damping model keyword of the drops; None: each sample's scenario decides.
    #[serde(default)]
    pub damping: Option<String>,
    /// Damping ratios of the drops, in case-number order.
    pub betas: Vec<f64>,
    /// Drop heights, mm, in case-letter order.
    pub h0_mm: Vec<f64>,
    /// The samples: each is prepared once and dropped at every beta and height.
    pub samples: Vec<SweepSample>,
}

/// One sample of a sweep.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepSample {
    /// Short name used in case names (letters and digits).
    pub name: String,
    /// Scenario of the sample: a file relative to the sweep file, or `paper:SA` / `paper:SS`.
    pub scenario: String,
    /// A sample file prepared already, relative to the sweep file; None: the sweep prepares it.
    #[serde(default)]
    pub sample_file: Option<String>,
}

fn default_prefix() -> String {
    "T".into()
}

/// One drop of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepCase {
    /// Position in the sweep's case order (0-based).
    pub index: usize,
    /// Case name, e.g. `TA3b`.
    pub name: String,
    /// Index into [`SweepFile::samples`].
    pub sample: usize,
    /// Damping ratio.
    pub beta: f64,
    /// Drop height, mm.
    pub h0_mm: f64,
}

impl SweepFile {
    /// Reads and checks a sweep file.
    pub fn from_file(path: &Path) -> Result<SweepFile, ScenarioError> {
        let text = read_text(path)?;
        SweepFile::from_str_named(&text, &path.display().to_string())
    }

    /// Parses and checks sweep text; `file` names it in errors.
    pub fn from_str_named(text: &str, file: &str) -> Result<SweepFile, ScenarioError> {
        let sw: SweepFile = toml::from_str(text).map_err(|e| toml_error(text, file, &e))?;
        sw.validate().map_err(|(field, message)| {
            // Keys of [[samples]] are looked up from the first such table on.
            let from = match field.strip_prefix("samples.") {
                Some(_) => text
                    .lines()
                    .position(|l| l.trim() == "[[samples]]")
                    .map_or(1, |k| k + 1),
                None => 1,
            };
            ScenarioError {
                file: file.into(),
                line: locate_key(text, field.rsplit('.').next().unwrap_or(&field), from),
                field,
                message,
            }
        })?;
        Ok(sw)
    }

    /// Checks every field; on failure gives (field, message with the allowed range).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let bad = |f: &str, m: String| Err((f.to_string(), m));
        let word = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric());
        if !word(&self.name.replace(['-', '_'], "x")) {
            return bad(
                "name",
                format!("'{}' must be letters, digits, - or _", self.name),
            );
        }
        if !(self.prefix.is_empty() || word(&self.prefix)) {
            return bad(
                "prefix",
                format!("'{}' must be letters and digits", self.prefix),
            );
        }
        if let Some(d) = &self.damping {
            if let Err(e) = crate::contact::DampingModel::from_name(d, 0.0) {
                return bad("damping", e.to_string());
            }
        }
        for (field, list) in [("betas", &self.betas), ("h0_mm", &self.h0_mm)] {
            if list.is_empty() || list.len() > MAX_LEVELS {
                return bad(
                    field,
                    format!("{} values (allowed: 1 to {MAX_LEVELS})", list.len()),
                );
            }
            for (k, v) in list.iter().enumerate() {
                for w in &list[..k] {
                    if w == v {
                        return bad(field, format!("{v} is listed twice"));
                    }
                }
            }
        }
        for &b in &self.betas {
            if !(b.is_finite() && (0.0..=1.0).contains(&b)) {
                return bad(
                    "betas",
                    format!("{b} is out of range (allowed: 0 <= beta <= 1)"),
                );
            }
        }
        for &h in &self.h0_mm {
            if !(h.is_finite() && h > 0.0 && h <= 1.0e5) {
                return bad(
                    "h0_mm",
                    format!("{h} is out of range (allowed: 0 < h0_mm <= 100000)"),
                );
            }
        }
        if self.samples.is_empty() {
            return bad(
                "samples",
                "no [[samples]] given (allowed: at least one)".into(),
            );
        }
        for (k, s) in self.samples.iter().enumerate() {
            if !word(&s.name) {
                return bad(
                    "samples.name",
                    format!("'{}' must be letters and digits", s.name),
                );
            }
            if self.samples[..k].iter().any(|o| o.name == s.name) {
                return bad("samples.name", format!("'{}' is used twice", s.name));
            }
            if s.scenario.is_empty() {
                return bad(
                    "samples.scenario",
                    "empty (allowed: a file or paper:SA, paper:SS)".into(),
                );
            }
        }
        Ok(())
    }

    /// Every case, sample by sample, then beta by beta, then height by height.
    pub fn cases(&self) -> Vec<SweepCase> {
        let mut v = Vec::new();
        for (si, s) in self.samples.iter().enumerate() {
            for (bi, &beta) in self.betas.iter().enumerate() {
                for (hi, &h0_mm) in self.h0_mm.iter().enumerate() {
                    v.push(SweepCase {
                        index: v.len(),
                        name: format!(
                            "{}{}{}{}",
                            self.prefix,
                            s.name,
                            bi + 1,
                            (b'a' + hi as u8) as char
                        ),
                        sample: si,
                        beta,
                        h0_mm,
                    });
                }
            }
        }
        v
    }

    /// The case with this name or 0-based index, or an error listing how to name one.
    pub fn case(&self, key: &str) -> Result<SweepCase, String> {
        let cases = self.cases();
        if let Ok(k) = key.parse::<usize>() {
            return cases.get(k).cloned().ok_or_else(|| {
                format!(
                    "case index {k} is out of range (allowed: 0 to {})",
                    cases.len() - 1
                )
            });
        }
        cases
            .iter()
            .find(|c| c.name == key)
            .cloned()
            .ok_or_else(|| {
                format!(
                    "no case named '{key}' (allowed: an index 0 to {} or a name such as {})",
                    cases.len() - 1,
                    cases[0].name
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPERISH: &str = r#"
name = "paper"
betas = [0.0005, 0.001, 0.002, 0.003, 0.005]
h0_mm = [225.0, 425.0, 800.0, 100.0, 150.0, 600.0, 1000.0, 1200.0]
[[samples]]
name = "A"
scenario = "paper:SA"
[[samples]]
name = "S"
scenario = "paper:SS"
"#;

    #[test]
    fn paper_order_gives_the_paper_test_names() {
        let sw = SweepFile::from_str_named(PAPERISH, "p.toml").unwrap();
        let cases = sw.cases();
        assert_eq!(cases.len(), 80);
        let names: Vec<String> = cases.iter().map(|c| c.name.clone()).collect();
        assert_eq!(names, crate::io::scenario::paper::all_tests());
        let c = sw.case("TA3b").unwrap();
        assert_eq!((c.beta, c.h0_mm, c.sample), (0.002, 425.0, 0));
        assert_eq!(sw.case("41").unwrap().name, "TS1b");
        assert!(sw.case("80").unwrap_err().contains("0 to 79"));
        assert!(sw.case("TX1a").unwrap_err().contains("TA1a"));
    }

    #[test]
    fn errors_name_the_field_and_line() {
        let text = PAPERISH.replace("0.003", "-0.003");
        let e = SweepFile::from_str_named(&text, "p.toml").unwrap_err();
        assert_eq!(e.field, "betas");
        assert_eq!(e.line, Some(3));
        assert!(e.message.contains("allowed"), "{e}");
        let e = SweepFile::from_str_named(
            "name = \"x\"\nbetas = [0.1]\nh0_mm = [1.0]\nsamples = []\n",
            "q.toml",
        )
        .unwrap_err();
        assert_eq!(e.field, "samples");
        let e = SweepFile::from_str_named(
            &PAPERISH.replace("name = \"paper\"", "name = \"paper\"\nbogus = 1"),
            "p.toml",
        )
        .unwrap_err();
        assert_eq!((e.field.as_str(), e.line), ("bogus", Some(3)), "{e}");
    }
}
