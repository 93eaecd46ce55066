//! Sweep files (TOML): every combination of samples, damping ratios and drop heights.
//!
//! ```toml
//! name = "quick"
//! prefix = "T"                 # case names: prefix + sample + beta number + height letter
//! damping = "paper"            # damping model of the drops (default: each sample's scenario)
//! betas = [0.002, 0.005]       # numbered 1, 2, ... in this order
//! h0_mm = [100.0, 150.0, 225.0] # lettered a, b, c, ... in this order
//!
//! # seeds = [1, 2, 3]          # optional: replicates, one sample per particles.seed
//! # replicate_h0_mm = [225.0]  # optional: the heights the replicates after the first drop at
//! # frictions = [0.2, 0.3]     # optional: the drop's friction, one value or one per beta
//! # rolling_frictions = [0.05] # optional: the drop's rolling friction, likewise
//!
//! [[samples]]
//! name = "Q"                   # one letter or word, used in the case names
//! scenario = "quick-sample.toml" # a scenario file (relative to this file) or paper:SA / paper:SS
//! # sample_file = "SA.sample"  # optional: a sample prepared already (relative to this file)
//! # seeds = [4, 5]             # optional: this sample's replicates (instead of the global seeds)
//! ```
//!
//! With `seeds`, each sample is prepared once per seed (its scenario's `particles.seed` set to
//! it) and dropped at every beta and height: the first seed's cases keep the names above
//! (`TA3b`), the others get a replicate suffix `.r2`, `.r3`, ... (`TA3b.r2` is the second
//! seed's). Cases are ordered replicate by replicate, so the first seed's cases keep the
//! indices they have without `seeds`. With `replicate_h0_mm` (a subset of `h0_mm`), the
//! replicates after the first drop only from those heights (keeping their letters): the paper's
//! study replicates its three experimental heights, not all eight.
//!
//! With `betas` and `h0_mm` listed in the paper's order (0.0005 … 0.005; 225, 425, 800, 100,
//! 150, 600, 1000, 1200 mm) and samples `A` and `S`, the case names are the paper's test names
//! (`TA3b` is aluminium, beta 0.002, h0 425 mm).

use super::scenario::{locate_key, read_text, toml_error, ScenarioError};
use crate::error::ValidationError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Most betas or heights a sweep may list (the letters a..z name the heights).
pub const MAX_LEVELS: usize = 26;

/// Most betas a sweep may list when it gives `frictions` or `rolling_frictions` one per beta:
/// the design points of a calibration (numbered, so the letters do not limit them).
pub const MAX_POINTS: usize = 999;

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
    /// Sphere friction of the drops: one value for every case, or one per beta (the k-th
    /// beta's cases drop with the k-th friction: design points of `calibrate --params`);
    /// None: each sample's scenario decides.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frictions: Option<Vec<f64>>,
    /// Rolling friction mu_r of the drops, as `frictions` (needs a rolling resistance model in
    /// the samples' scenarios).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling_frictions: Option<Vec<f64>>,
    /// Random seeds of the replicates of every sample (None: one sample each, its scenario's
    /// own seed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
    /// Drop heights, mm, of the replicates after the first (a subset of `h0_mm`; None: every
    /// height).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replicate_h0_mm: Option<Vec<f64>>,
    /// The samples: each is prepared once (per seed) and dropped at every beta and height.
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
    /// Random seeds of this sample's replicates, instead of the sweep's `seeds`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
}

/// Most replicates (seeds) a sample may have.
pub const MAX_SEEDS: usize = 99;

/// One prepared sample of a sweep: a sample at one of its seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepReplicate {
    /// Index into [`SweepFile::samples`].
    pub sample: usize,
    /// Replicate number, 1 for the first seed.
    pub replicate: usize,
    /// The seed (None: the scenario's own).
    pub seed: Option<u64>,
    /// Name: the sample's, with `.rN` from the second replicate on (`Q`, `Q.r2`).
    pub name: String,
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
    /// Index into [`SweepFile::replicates`]: the prepared sample the case drops.
    pub source: usize,
    /// Replicate number, 1 for the first seed.
    pub replicate: usize,
    /// Seed of the sample's placement (None: the scenario's own).
    pub seed: Option<u64>,
    /// Damping ratio.
    pub beta: f64,
    /// Drop height, mm.
    pub h0_mm: f64,
    /// Sphere friction of the drop (None: the scenario's).
    pub friction: Option<f64>,
    /// Rolling friction of the drop (None: the scenario's).
    pub rolling_friction: Option<f64>,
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
        sw.validate().map_err(|e| {
            let ValidationError { field, message, .. } = *e;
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

    /// Checks every field; on failure names the field, the value and the allowed range.
    pub fn validate(&self) -> Result<(), Box<ValidationError>> {
        let bad = |f: &str, v: &dyn std::fmt::Display, m: String| {
            let allowed = m
                .split_once("(allowed: ")
                .map_or(String::new(), |(_, a)| a.trim_end_matches(')').to_string());
            Err(Box::new(ValidationError::new(f, v, &allowed, m)))
        };
        let word = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric());
        if !word(&self.name.replace(['-', '_'], "x")) {
            return bad(
                "name",
                &self.name,
                format!("'{}' must be letters, digits, - or _", self.name),
            );
        }
        if !(self.prefix.is_empty() || word(&self.prefix)) {
            return bad(
                "prefix",
                &self.prefix,
                format!("'{}' must be letters and digits", self.prefix),
            );
        }
        if let Some(d) = &self.damping {
            if let Err(e) = crate::contact::DampingModel::from_name(d, 0.0) {
                return bad("damping", d, e.to_string());
            }
        }
        // With a friction (or rolling friction) per beta, a beta is a design point: the same
        // beta may come back with another friction, and the letters do not limit the count.
        let n_b = self.betas.len();
        let per_beta = |l: &Option<Vec<f64>>| l.as_ref().is_some_and(|l| l.len() > 1);
        let paired = per_beta(&self.frictions) || per_beta(&self.rolling_frictions);
        for (field, list) in [("betas", &self.betas), ("h0_mm", &self.h0_mm)] {
            let most = if paired && field == "betas" {
                MAX_POINTS
            } else {
                MAX_LEVELS
            };
            if list.is_empty() || list.len() > most {
                return bad(
                    field,
                    &list.len(),
                    format!("{} values (allowed: 1 to {most})", list.len()),
                );
            }
            for (k, v) in list.iter().enumerate() {
                for (j, w) in list[..k].iter().enumerate() {
                    if w == v && !(field == "betas" && self.point(k) != self.point(j)) {
                        return bad(field, v, format!("{v} is listed twice"));
                    }
                }
            }
        }
        for (field, list) in [
            ("frictions", &self.frictions),
            ("rolling_frictions", &self.rolling_frictions),
        ] {
            let Some(list) = list else { continue };
            if list.len() != 1 && list.len() != n_b {
                return bad(
                    field,
                    &list.len(),
                    format!(
                        "{} values for {n_b} betas (allowed: 1, for every case, or {n_b}, one per beta)",
                        list.len()
                    ),
                );
            }
            for &f in list {
                if !(f.is_finite() && (0.0..=10.0).contains(&f)) {
                    return bad(
                        field,
                        &f,
                        format!("{f} is out of range (allowed: 0 <= value <= 10)"),
                    );
                }
            }
        }
        for &b in &self.betas {
            if !(b.is_finite() && (0.0..=1.0).contains(&b)) {
                return bad(
                    "betas",
                    &b,
                    format!("{b} is out of range (allowed: 0 <= beta <= 1)"),
                );
            }
        }
        for &h in &self.h0_mm {
            if !(h.is_finite() && h > 0.0 && h <= 1.0e5) {
                return bad(
                    "h0_mm",
                    &h,
                    format!("{h} is out of range (allowed: 0 < h0_mm <= 100000)"),
                );
            }
        }
        if let Some(list) = &self.replicate_h0_mm {
            let field = "replicate_h0_mm";
            if list.is_empty() {
                return bad(field, &0, "no heights (allowed: 1 or more of h0_mm)".into());
            }
            for (k, h) in list.iter().enumerate() {
                if !self.h0_mm.contains(h) {
                    return bad(
                        field,
                        h,
                        format!("{h} is not one of h0_mm (allowed: {:?})", self.h0_mm),
                    );
                }
                if list[..k].contains(h) {
                    return bad(field, h, format!("{h} is listed twice"));
                }
            }
        }
        if self.samples.is_empty() {
            return bad(
                "samples",
                &"none",
                "no [[samples]] given (allowed: at least one)".into(),
            );
        }
        for (k, s) in self.samples.iter().enumerate() {
            if !word(&s.name) {
                return bad(
                    "samples.name",
                    &s.name,
                    format!("'{}' must be letters and digits", s.name),
                );
            }
            if self.samples[..k].iter().any(|o| o.name == s.name) {
                return bad(
                    "samples.name",
                    &s.name,
                    format!("'{}' is used twice", s.name),
                );
            }
            if s.sample_file.is_some() && (s.seeds.is_some() || self.seeds.is_some()) {
                return bad(
                    "samples.sample_file",
                    &s.name,
                    format!(
                        "sample '{}' gives a sample_file, which holds one packing: it cannot have seeds (allowed: sample_file or seeds)",
                        s.name
                    ),
                );
            }
            if s.scenario.is_empty() {
                return bad(
                    "samples.scenario",
                    &"",
                    "empty (allowed: a file or paper:SA, paper:SS)".into(),
                );
            }
        }
        let lists = std::iter::once(("seeds", self.seeds.as_ref())).chain(
            self.samples
                .iter()
                .map(|s| ("samples.seeds", s.seeds.as_ref())),
        );
        for (field, list) in lists {
            let Some(list) = list else { continue };
            if list.is_empty() || list.len() > MAX_SEEDS {
                return bad(
                    field,
                    &list.len(),
                    format!("{} seeds (allowed: 1 to {MAX_SEEDS})", list.len()),
                );
            }
            for (k, v) in list.iter().enumerate() {
                if list[..k].contains(v) {
                    return bad(field, v, format!("seed {v} is listed twice"));
                }
            }
        }
        Ok(())
    }

    /// Whether this sweep is `old` with betas or seeds added at the ends of their lists (so
    /// every case of `old` keeps its name and meaning): a sweep folder accepts it.
    pub fn extends(&self, old: &SweepFile) -> bool {
        let prefix = |a: Option<&[u64]>, b: Option<&[u64]>| match (a, b) {
            (None, _) => true,
            (Some(a), Some(b)) => b.starts_with(a),
            (Some(_), None) => false,
        };
        self.name == old.name
            && self.prefix == old.prefix
            && self.damping == old.damping
            && self.h0_mm == old.h0_mm
            && self.replicate_h0_mm == old.replicate_h0_mm
            && self.betas.starts_with(&old.betas)
            && grows(&old.frictions, &self.frictions, old.betas.len())
            && grows(
                &old.rolling_frictions,
                &self.rolling_frictions,
                old.betas.len(),
            )
            && self.samples.len() == old.samples.len()
            && self
                .samples
                .iter()
                .zip(&old.samples)
                .enumerate()
                .all(|(k, (a, b))| {
                    a.name == b.name
                        && a.scenario == b.scenario
                        && a.sample_file == b.sample_file
                        && prefix(old.seeds_of(k), self.seeds_of(k))
                })
    }

    /// The (friction, rolling friction) of beta number `k` (0-based; None: the scenario's).
    pub fn point(&self, k: usize) -> (Option<f64>, Option<f64>) {
        let at = |l: &Option<Vec<f64>>| {
            l.as_ref()
                .and_then(|l| if l.len() == 1 { l.first() } else { l.get(k) })
                .copied()
        };
        (at(&self.frictions), at(&self.rolling_frictions))
    }

    /// Whether the replicates after the first drop from height `h0_mm`.
    pub fn replicates_at(&self, h0_mm: f64) -> bool {
        self.replicate_h0_mm
            .as_ref()
            .is_none_or(|l| l.contains(&h0_mm))
    }

    /// The seeds of sample `k` (None: the scenario's own, one replicate).
    pub fn seeds_of(&self, k: usize) -> Option<&[u64]> {
        self.samples[k].seeds.as_deref().or(self.seeds.as_deref())
    }

    /// Every prepared sample: replicate by replicate, then sample by sample.
    pub fn replicates(&self) -> Vec<SweepReplicate> {
        let count = |k: usize| self.seeds_of(k).map_or(1, <[u64]>::len);
        let most = (0..self.samples.len()).map(count).max().unwrap_or(1);
        let mut v = Vec::new();
        for r in 1..=most {
            for (k, s) in self.samples.iter().enumerate() {
                if r > count(k) {
                    continue;
                }
                v.push(SweepReplicate {
                    sample: k,
                    replicate: r,
                    seed: self.seeds_of(k).map(|l| l[r - 1]),
                    name: replicate_name(&s.name, r),
                });
            }
        }
        v
    }

    /// Every case: replicate by replicate, sample by sample, then beta by beta, then height by
    /// height.
    pub fn cases(&self) -> Vec<SweepCase> {
        let mut v = Vec::new();
        for (source, rep) in self.replicates().into_iter().enumerate() {
            let s = &self.samples[rep.sample];
            for (bi, &beta) in self.betas.iter().enumerate() {
                for (hi, &h0_mm) in self.h0_mm.iter().enumerate() {
                    if rep.replicate > 1 && !self.replicates_at(h0_mm) {
                        continue;
                    }
                    let base = format!(
                        "{}{}{}{}",
                        self.prefix,
                        s.name,
                        bi + 1,
                        (b'a' + hi as u8) as char
                    );
                    let (friction, rolling_friction) = self.point(bi);
                    v.push(SweepCase {
                        friction,
                        rolling_friction,
                        index: v.len(),
                        name: replicate_name(&base, rep.replicate),
                        sample: rep.sample,
                        source,
                        replicate: rep.replicate,
                        seed: rep.seed,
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

/// Whether the per-beta list `new` keeps what `old` gave the first `n` betas.
fn grows(old: &Option<Vec<f64>>, new: &Option<Vec<f64>>, n: usize) -> bool {
    match (old, new) {
        (None, None) => true,
        (Some(a), Some(b)) if a.len() == 1 && b.len() == 1 => a == b,
        (Some(a), Some(b)) if a.len() == 1 => b[..n.min(b.len())].iter().all(|x| *x == a[0]),
        (Some(a), Some(b)) => b.starts_with(a),
        _ => false,
    }
}

/// `name` with the replicate suffix: `TA3b` for replicate 1, `TA3b.r2` for 2, ...
pub fn replicate_name(name: &str, replicate: usize) -> String {
    if replicate <= 1 {
        name.to_string()
    } else {
        format!("{name}.r{replicate}")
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
    fn replicate_heights_limit_the_replicates_after_the_first() {
        let text = PAPERISH.replace(
            "name = \"paper\"",
            "name = \"paper\"\nseeds = [1, 2, 3]\nreplicate_h0_mm = [225.0, 425.0, 800.0]",
        );
        let sw = SweepFile::from_str_named(&text, "p.toml").unwrap();
        let cases = sw.cases();
        // 80 paper tests, then 2 seeds x 2 samples x 5 betas x 3 heights.
        assert_eq!(cases.len(), 140);
        let first: Vec<String> = cases[..80].iter().map(|c| c.name.clone()).collect();
        assert_eq!(first, crate::io::scenario::paper::all_tests());
        assert!(cases[80..]
            .iter()
            .all(|c| c.replicate > 1 && [225.0, 425.0, 800.0].contains(&c.h0_mm)));
        assert!(cases.iter().enumerate().all(|(k, c)| c.index == k));
        // The letters stay the heights': 425 mm is b, 800 mm is c.
        assert_eq!(sw.case("TS5c.r3").unwrap().h0_mm, 800.0);
        assert!(sw.case("TA3d.r2").is_err());
        for (bad, field) in [
            ("replicate_h0_mm = [300.0]", "replicate_h0_mm"),
            ("replicate_h0_mm = []", "replicate_h0_mm"),
            ("replicate_h0_mm = [225.0, 225.0]", "replicate_h0_mm"),
        ] {
            let text = PAPERISH.replace("name = \"paper\"", &format!("name = \"paper\"\n{bad}"));
            let e = SweepFile::from_str_named(&text, "p.toml").unwrap_err();
            assert_eq!(e.field, field, "{bad}");
            assert_eq!(e.line, Some(3), "{bad}");
        }
    }

    #[test]
    fn seeds_give_replicates_named_after_the_first() {
        let text = PAPERISH.replace("name = \"paper\"", "name = \"paper\"\nseeds = [7, 8, 9]");
        let sw = SweepFile::from_str_named(&text, "p.toml").unwrap();
        let cases = sw.cases();
        assert_eq!(cases.len(), 240);
        // The first seed's cases are the paper's, at the paper's indices.
        let first: Vec<String> = cases[..80].iter().map(|c| c.name.clone()).collect();
        assert_eq!(first, crate::io::scenario::paper::all_tests());
        assert!(cases[..80]
            .iter()
            .all(|c| c.replicate == 1 && c.seed == Some(7)));
        let c = sw.case("TA3b.r3").unwrap();
        assert_eq!(
            (c.replicate, c.seed, c.beta, c.h0_mm),
            (3, Some(9), 0.002, 425.0)
        );
        assert_eq!(sw.replicates()[c.source].name, "A.r3");
        assert_eq!(crate::io::results::replicate_of("TA3b.r3"), 3);
        assert_eq!(crate::io::results::replicate_of("TA3b"), 1);
        // A sample's own seeds replace the global ones; without any, one replicate each.
        let text = PAPERISH.replacen(
            "scenario = \"paper:SS\"",
            "scenario = \"paper:SS\"\nseeds = [1, 2]",
            1,
        );
        let sw = SweepFile::from_str_named(&text, "p.toml").unwrap();
        let reps: Vec<String> = sw.replicates().iter().map(|r| r.name.clone()).collect();
        assert_eq!(reps, ["A", "S", "S.r2"]);
        assert_eq!(sw.cases().len(), 120);
        for (bad, field) in [("seeds = []", "seeds"), ("seeds = [1, 1]", "seeds")] {
            let text = PAPERISH.replace("name = \"paper\"", &format!("name = \"paper\"\n{bad}"));
            let e = SweepFile::from_str_named(&text, "p.toml").unwrap_err();
            assert_eq!((e.field.as_str(), e.line), (field, Some(3)), "{e}");
            assert!(
                e.message.contains("allowed") || e.message.contains("twice"),
                "{e}"
            );
        }
        let text = PAPERISH.replacen(
            "scenario = \"paper:SA\"",
            "scenario = \"paper:SA\"\nsample_file = \"a.sample\"\nseeds = [1, 2]",
            1,
        );
        let e = SweepFile::from_str_named(&text, "p.toml").unwrap_err();
        assert_eq!(e.field, "samples.sample_file", "{e}");
    }

    #[test]
    fn betas_or_seeds_appended_extend_a_sweep_nothing_else_does() {
        let old = SweepFile::from_str_named(PAPERISH, "p.toml").unwrap();
        let mut new = old.clone();
        new.betas.push(0.0075);
        assert!(new.extends(&old) && !old.extends(&new));
        new.seeds = Some(vec![1, 2]);
        assert!(new.extends(&old));
        let mut more = new.clone();
        more.seeds = Some(vec![1, 2, 3]);
        assert!(more.extends(&new) && !new.extends(&more));
        more.seeds = Some(vec![2, 1, 3]);
        assert!(!more.extends(&new));
        let mut other = old.clone();
        other.betas.insert(0, 0.0001);
        assert!(!other.extends(&old));
        let mut other = old.clone();
        other.h0_mm.push(50.0);
        assert!(!other.extends(&old));
    }

    #[test]
    fn frictions_pair_with_betas_or_apply_to_every_case() {
        let one = PAPERISH.replace("name = \"paper\"", "name = \"paper\"\nfrictions = [0.3]");
        let sw = SweepFile::from_str_named(&one, "p.toml").unwrap();
        assert!(sw.cases().iter().all(|c| c.friction == Some(0.3)));
        // One per beta: design points, where a beta may come back with another friction.
        let text = "name = \"d\"\nbetas = [0.002, 0.002, 0.004]\nfrictions = [0.2, 0.3, 0.2]\nh0_mm = [100.0]\n[[samples]]\nname = \"Q\"\nscenario = \"paper:SA\"\n";
        let sw = SweepFile::from_str_named(text, "d.toml").unwrap();
        let c = sw.case("TQ2a").unwrap();
        assert_eq!(
            (c.beta, c.friction, c.rolling_friction),
            (0.002, Some(0.3), None)
        );
        let mut more = sw.clone();
        more.betas.push(0.001);
        more.frictions.as_mut().unwrap().push(0.4);
        assert!(more.extends(&sw) && !sw.extends(&more));
        let mut other = more.clone();
        other.frictions.as_mut().unwrap()[0] = 0.25;
        assert!(!other.extends(&sw));
        for (bad, want) in [
            ("frictions = [0.2, 0.3]", "2 values for 3 betas"),
            ("frictions = [0.2, 0.2, 0.2]", "listed twice"),
            ("frictions = [0.2, -0.3, 0.2]", "out of range"),
        ] {
            let t = text.replace("frictions = [0.2, 0.3, 0.2]", bad);
            let e = SweepFile::from_str_named(&t, "d.toml").unwrap_err();
            assert!(e.message.contains(want), "{bad}: {e}");
        }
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
