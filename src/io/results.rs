//! Tables of a sweep: `results.csv` (one row per drop), `summary.csv` (one row per material,
//! beta and height) and measured final heights, read and written through [`super::table`]
//! (the csv crate and serde): each file's columns are the fields of its row type.

use super::table::{self, TableError};
use crate::error::{Error, Result};
use serde::{Deserialize, Deserializer, Serialize};
use std::path::Path;

/// One finished drop of a sweep: a row of `results.csv`.
///
/// Its serde form is that row: the columns are these fields, in this order; numbers are
/// written as `{}` prints them and NaN (no value) as an empty field. Reading, `test` to
/// `wall_clock_s` are required columns (`beta`, `h0_mm` and `h_f_mm` must not be empty), the
/// later ones may be missing (files of older versions): `damping` is then empty, `particles`
/// 0, `first_floor_contact_real_s` NaN, `reached_target` true, `seed` None and `replicate`
/// the one the test name carries ([`replicate_of`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// Test (case) name.
    pub test: String,
    /// Material name.
    pub material: String,
    /// Damping ratio of the drop.
    #[serde(with = "table::required_num")]
    pub beta: f64,
    /// Drop height, mm.
    #[serde(with = "table::required_num")]
    pub h0_mm: f64,
    /// Final height by the top-layer column rule, mm.
    #[serde(with = "table::required_num")]
    pub h_f_mm: f64,
    /// Final height by the (highest + lowest)/2 rule, mm.
    #[serde(with = "table::num")]
    pub h_f_surface_mm: f64,
    /// Solid fraction over A h_f.
    #[serde(with = "table::num")]
    pub packing_fraction: f64,
    /// Largest kinetic energy of the drop, J.
    #[serde(with = "table::num")]
    pub max_kinetic_j: f64,
    /// Potential energy at first floor contact, J (NaN: no contact).
    #[serde(with = "table::num")]
    pub potential_at_first_contact_j: f64,
    /// Kinetic energy at first floor contact, J (NaN: no contact).
    #[serde(with = "table::num")]
    pub kinetic_at_first_contact_j: f64,
    /// Steps of the drop.
    #[serde(deserialize_with = "count")]
    pub steps: u64,
    /// Wall-clock time of the drop, s.
    #[serde(with = "table::num")]
    pub wall_clock_s: f64,
    /// Damping model keyword.
    #[serde(default)]
    pub damping: String,
    /// Number of spheres.
    #[serde(default, deserialize_with = "count_usize")]
    pub particles: usize,
    /// Real-equivalent time of the first floor contact, s (NaN: no contact).
    #[serde(default = "nan", with = "table::num")]
    pub first_floor_contact_real_s: f64,
    /// Whether the drop reached its equilibrium criterion (false: stopped at the time limit).
    #[serde(default = "yes", deserialize_with = "is_true")]
    pub reached_target: bool,
    /// Random seed of the sample's placement (`particles.seed`; None: not recorded).
    #[serde(default, deserialize_with = "seed")]
    pub seed: Option<u64>,
    /// Replicate number of the sample in a sweep with several seeds: 1 for the first seed
    /// (case `TA3b`), 2 for the second (`TA3b.r2`), ...
    #[serde(default, deserialize_with = "replicate")]
    pub replicate: usize,
    /// Sphere friction coefficient of the drop (NaN: not recorded, as in files of earlier
    /// versions).
    #[serde(default = "nan", with = "table::num")]
    pub friction: f64,
    /// Rolling friction coefficient of the drop (NaN: not recorded).
    #[serde(default = "nan", with = "table::num")]
    pub rolling_friction: f64,
}

// Readers of the results.csv fields that are not plain numbers; each error names the text.

fn nan() -> f64 {
    f64::NAN
}

fn yes() -> bool {
    true
}

/// A count written as a number (empty: 0; a fraction or negative number is cut to a count, as
/// versions before the csv crate read it).
fn count<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<u64, D::Error> {
    let s = String::deserialize(d)?;
    if let Ok(n) = s.parse::<u64>() {
        return Ok(n);
    }
    match s.parse::<f64>() {
        _ if s.is_empty() => Ok(0),
        Ok(v) if v.is_finite() => Ok(v.max(0.0) as u64),
        _ => Err(serde::de::Error::custom(format!("'{s}' is not a number"))),
    }
}

fn count_usize<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<usize, D::Error> {
    Ok(count(d)? as usize)
}

/// `true` is true; anything else (`false`, empty) is false.
fn is_true<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<bool, D::Error> {
    Ok(String::deserialize(d)? == "true")
}

fn seed<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<Option<u64>, D::Error> {
    let s = String::deserialize(d)?;
    if s.is_empty() {
        return Ok(None);
    }
    s.parse::<u64>()
        .map(Some)
        .map_err(|_| serde::de::Error::custom(format!("'{s}' is not a whole number >= 0")))
}

/// A replicate number (>= 1; 0 stands for a missing column until [`parse_results`] fills it
/// in from the test name).
fn replicate<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<usize, D::Error> {
    let s = String::deserialize(d)?;
    s.parse::<usize>()
        .ok()
        .filter(|&r| r >= 1)
        .ok_or_else(|| serde::de::Error::custom(format!("'{s}' is not a whole number >= 1")))
}

/// The replicate number a case name carries: `TA3b.r2` is 2, `TA3b` is 1.
pub fn replicate_of(test: &str) -> usize {
    test.rsplit_once(".r")
        .and_then(|(_, r)| r.parse::<usize>().ok())
        .filter(|&r| r >= 2)
        .unwrap_or(1)
}

impl ResultRow {
    /// The row of a drop's `summary.json` (as written by `grainfall drop`); `source` names the
    /// file in errors.
    pub fn from_summary(v: &serde_json::Value, source: &str) -> Result<ResultRow> {
        let s = crate::io::monitors::summary::DropSummary::from_value(v, source)?;
        let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
        Ok(ResultRow {
            replicate: replicate_of(&s.test),
            seed: s.seed,
            material: s.material,
            beta: s.beta,
            h0_mm: s.h0_mm,
            h_f_mm: s.h_f_mm,
            h_f_surface_mm: s.h_f_surface_mm,
            packing_fraction: s.packing_fraction,
            max_kinetic_j: s.max_kinetic_j,
            potential_at_first_contact_j: nan(s.potential_at_first_contact_j),
            kinetic_at_first_contact_j: nan(s.kinetic_at_first_contact_j),
            steps: s.steps,
            wall_clock_s: s.wall_clock_s,
            damping: s.damping,
            particles: s.particles,
            first_floor_contact_real_s: nan(s.first_floor_contact_real_s),
            reached_target: s.reached_target,
            friction: nan(s.friction),
            rolling_friction: nan(s.rolling_friction),
            test: s.test,
        })
    }
}

/// Writes `results.csv` atomically (a header line, then a line per row).
pub fn write_results(path: &Path, rows: &[ResultRow]) -> Result<()> {
    super::write_atomically(path, |w| table::write(w, rows))
}

/// Mean, sample SD (None for a single value), smallest and largest of the finite values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Stats {
    /// Number of finite values.
    pub n: usize,
    /// Their mean.
    pub mean: f64,
    /// Their sample standard deviation (n - 1 in the denominator); None below two values.
    pub sd: Option<f64>,
    /// The smallest.
    pub min: f64,
    /// The largest.
    pub max: f64,
}

impl Stats {
    /// The statistics of `values` (NaNs left out).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Stats {
        let v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd = (n > 1)
            .then(|| (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
        Stats {
            n,
            mean: if n > 0 { mean } else { f64::NAN },
            sd,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// The replicates of one (material, beta, friction, rolling friction, h0): a row of
/// `summary.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SummaryRow {
    /// Material name.
    pub material: String,
    /// Damping ratio.
    pub beta: f64,
    /// Sphere friction coefficient (NaN: not recorded).
    pub friction: f64,
    /// Rolling friction coefficient (NaN: not recorded).
    pub rolling_friction: f64,
    /// Drop height, mm.
    pub h0_mm: f64,
    /// Runs (replicates) summarised.
    pub n: usize,
    /// Final height by the top-layer column rule, mm.
    pub h_f_mm: Stats,
    /// Final height by the surface rule, mm.
    pub h_f_surface_mm: Stats,
    /// Packing fraction.
    pub packing_fraction: Stats,
}

/// Equal, or both not recorded (NaN): the same level of a sweep's parameter.
pub fn same_level(a: f64, b: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan())
}

impl ResultRow {
    /// Whether `other` is a replicate of this run: the same material, beta, friction, rolling
    /// friction and drop height (a sweep with `frictions` drops one beta at several frictions,
    /// which are not replicates).
    pub fn same_point(&self, other: &ResultRow) -> bool {
        self.material == other.material
            && same_level(self.beta, other.beta)
            && same_level(self.friction, other.friction)
            && same_level(self.rolling_friction, other.rolling_friction)
            && same_level(self.h0_mm, other.h0_mm)
    }
}

/// One row per (material, beta, friction, rolling friction, h0) of `rows`, in the order they
/// first appear.
pub fn summarize(rows: &[ResultRow]) -> Vec<SummaryRow> {
    let mut keys: Vec<&ResultRow> = Vec::new();
    for r in rows {
        if !keys.iter().any(|k| k.same_point(r)) {
            keys.push(r);
        }
    }
    keys.into_iter()
        .map(|k| {
            let g: Vec<&ResultRow> = rows.iter().filter(|r| k.same_point(r)).collect();
            SummaryRow {
                n: g.len(),
                h_f_mm: Stats::of(g.iter().map(|r| r.h_f_mm)),
                h_f_surface_mm: Stats::of(g.iter().map(|r| r.h_f_surface_mm)),
                packing_fraction: Stats::of(g.iter().map(|r| r.packing_fraction)),
                material: k.material.clone(),
                beta: k.beta,
                friction: k.friction,
                rolling_friction: k.rolling_friction,
                h0_mm: k.h0_mm,
            }
        })
        .collect()
}

/// A row of `summary.csv`: a [`SummaryRow`] with its statistics spread over columns (the
/// csv crate writes flat rows). SD is empty below two values; mean, smallest and largest are
/// empty without any.
#[derive(Serialize, Deserialize)]
struct SummaryLine {
    material: String,
    #[serde(with = "table::num")]
    beta: f64,
    #[serde(with = "table::num")]
    h0_mm: f64,
    n: usize,
    #[serde(with = "table::num")]
    h_f_mean_mm: f64,
    #[serde(with = "table::opt_num")]
    h_f_sd_mm: Option<f64>,
    #[serde(with = "table::num")]
    h_f_min_mm: f64,
    #[serde(with = "table::num")]
    h_f_max_mm: f64,
    #[serde(with = "table::num")]
    h_f_surface_mean_mm: f64,
    #[serde(with = "table::opt_num")]
    h_f_surface_sd_mm: Option<f64>,
    #[serde(with = "table::num")]
    h_f_surface_min_mm: f64,
    #[serde(with = "table::num")]
    h_f_surface_max_mm: f64,
    #[serde(with = "table::num")]
    packing_fraction_mean: f64,
    #[serde(with = "table::opt_num")]
    packing_fraction_sd: Option<f64>,
    #[serde(with = "table::num")]
    packing_fraction_min: f64,
    #[serde(with = "table::num")]
    packing_fraction_max: f64,
    #[serde(default = "nan", with = "table::num")]
    friction: f64,
    #[serde(default = "nan", with = "table::num")]
    rolling_friction: f64,
}

impl From<&SummaryRow> for SummaryLine {
    fn from(r: &SummaryRow) -> SummaryLine {
        let (h, s, p) = (&r.h_f_mm, &r.h_f_surface_mm, &r.packing_fraction);
        SummaryLine {
            material: r.material.clone(),
            beta: r.beta,
            h0_mm: r.h0_mm,
            n: r.n,
            h_f_mean_mm: h.mean,
            h_f_sd_mm: h.sd,
            h_f_min_mm: h.min,
            h_f_max_mm: h.max,
            h_f_surface_mean_mm: s.mean,
            h_f_surface_sd_mm: s.sd,
            h_f_surface_min_mm: s.min,
            h_f_surface_max_mm: s.max,
            packing_fraction_mean: p.mean,
            packing_fraction_sd: p.sd,
            packing_fraction_min: p.min,
            packing_fraction_max: p.max,
            friction: r.friction,
            rolling_friction: r.rolling_friction,
        }
    }
}

/// Writes `summary.csv` atomically.
pub fn write_summary(path: &Path, rows: &[SummaryRow]) -> Result<()> {
    let lines: Vec<SummaryLine> = rows.iter().map(SummaryLine::from).collect();
    super::write_atomically(path, |w| table::write(w, &lines))
}

/// The text of `path`, and its name for errors.
fn read_text(path: &Path) -> Result<(String, String)> {
    let source = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Other(format!("{source}: cannot read: {e}")))?;
    Ok((text, source))
}

fn in_file(source: &str) -> impl Fn(TableError) -> Error + '_ {
    move |e| Error::Other(e.colon_style(source))
}

/// Reads a `results.csv` written by [`write_results`] (extra columns are ignored; see
/// [`ResultRow`] for the columns that may be missing).
pub fn read_results(path: &Path) -> Result<Vec<ResultRow>> {
    let (text, source) = read_text(path)?;
    parse_results(&text, &source)
}

/// [`read_results`] from text; `source` names it in errors.
pub fn parse_results(text: &str, source: &str) -> Result<Vec<ResultRow>> {
    let t = table::parse::<ResultRow>(text).map_err(in_file(source))?;
    Ok(t.rows
        .into_iter()
        .map(|(_, mut r)| {
            if r.replicate == 0 {
                r.replicate = replicate_of(&r.test);
            }
            r
        })
        .collect())
}

/// One measured final height: a row of the user's `material,h0_mm,h_f_mm,sd_mm` file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Measured {
    /// Material name (as in `results.csv`).
    pub material: String,
    /// Drop height, mm.
    pub h0_mm: f64,
    /// Mean measured final height, mm.
    pub h_f_mm: f64,
    /// Standard deviation of the measurement, mm (> 0).
    pub sd_mm: f64,
    /// Number of repeats averaged (1 when the file gave a mean and SD).
    pub repeats: usize,
}

/// Reads measured final heights. Rows with an `sd_mm` give a mean and SD; rows with `sd_mm`
/// empty are single repeats, averaged per material and height (at least two are needed for a
/// sample SD). Materials `aluminum`/`aluminium` are the same.
pub fn read_measured(path: &Path) -> Result<Vec<Measured>> {
    let (text, source) = read_text(path)?;
    parse_measured_str(&text, &source)
}

/// A row of a measured-heights file as written (the four columns must be there; empty
/// numbers are None).
#[derive(Deserialize)]
struct MeasuredLine {
    material: String,
    #[serde(deserialize_with = "table::opt_num::deserialize")]
    h0_mm: Option<f64>,
    #[serde(deserialize_with = "table::opt_num::deserialize")]
    h_f_mm: Option<f64>,
    #[serde(deserialize_with = "table::opt_num::deserialize")]
    sd_mm: Option<f64>,
}

/// [`read_measured`] from text; `source` names it in errors.
pub fn parse_measured_str(text: &str, source: &str) -> Result<Vec<Measured>> {
    let t = table::parse::<MeasuredLine>(text).map_err(in_file(source))?;
    let mut out: Vec<Measured> = Vec::new();
    let mut repeats: Vec<(String, f64, Vec<f64>, usize)> = Vec::new();
    for (n, f) in t.rows {
        let here =
            |field: &str, what: String| Error::Other(format!("{source}:{n}: {field}: {what}"));
        let material = match f.material.as_str() {
            "aluminum" => "aluminium".to_string(),
            m if !m.is_empty() => m.to_string(),
            _ => return Err(here("material", "empty".into())),
        };
        let h0 = f.h0_mm.ok_or_else(|| here("h0_mm", "empty".into()))?;
        let hf = f.h_f_mm.ok_or_else(|| here("h_f_mm", "empty".into()))?;
        if h0 <= 0.0 {
            return Err(here(
                "h0_mm",
                format!("{h0} is out of range (allowed: > 0)"),
            ));
        }
        if hf <= 0.0 {
            return Err(here(
                "h_f_mm",
                format!("{hf} is out of range (allowed: > 0)"),
            ));
        }
        match f.sd_mm {
            Some(sd) if sd > 0.0 => {
                if repeats.iter().any(|r| r.0 == material && r.1 == h0)
                    || out.iter().any(|m| m.material == material && m.h0_mm == h0)
                {
                    return Err(here(
                        "h0_mm",
                        format!("{material} at {h0} mm is given twice (give a mean and SD once, or repeats with sd_mm empty)"),
                    ));
                }
                out.push(Measured {
                    material,
                    h0_mm: h0,
                    h_f_mm: hf,
                    sd_mm: sd,
                    repeats: 1,
                });
            }
            Some(sd) => {
                return Err(here(
                    "sd_mm",
                    format!("{sd} is out of range (allowed: > 0, or empty for a repeat)"),
                ))
            }
            None => {
                if out.iter().any(|m| m.material == material && m.h0_mm == h0) {
                    return Err(here(
                        "h0_mm",
                        format!("{material} at {h0} mm already has a mean and SD"),
                    ));
                }
                match repeats.iter_mut().find(|r| r.0 == material && r.1 == h0) {
                    Some(r) => r.2.push(hf),
                    None => repeats.push((material, h0, vec![hf], n)),
                }
            }
        }
    }
    for (material, h0, v, line) in repeats {
        if v.len() < 2 {
            return Err(Error::Other(format!(
                "{source}:{line}: sd_mm: empty, and {material} at {h0} mm has a single repeat (give sd_mm, or at least two repeats)"
            )));
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        if var <= 0.0 {
            return Err(Error::Other(format!(
                "{source}:{line}: h_f_mm: the {} repeats of {material} at {h0} mm are identical, so their SD is zero (give sd_mm)",
                v.len()
            )));
        }
        out.push(Measured {
            material,
            h0_mm: h0,
            h_f_mm: mean,
            sd_mm: var.sqrt(),
            repeats: v.len(),
        });
    }
    if out.is_empty() {
        return Err(Error::Other(format!("{source}: no measurements")));
    }
    Ok(out)
}

/// Reads the named numeric columns of a CSV file with a header (e.g. a run's `series.csv` or
/// `first_contact.csv`); empty or non-numeric fields read as NaN. Returns one vector per name.
pub fn read_columns(path: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>> {
    let (text, source) = read_text(path)?;
    let t = table::records(&text).map_err(in_file(&source))?;
    let cols: Vec<usize> = names
        .iter()
        .map(|n| {
            t.header.iter().position(|h| h == n).ok_or_else(|| {
                in_file(&source)(TableError::MissingColumn {
                    name: n.to_string(),
                    header: t.header.join(","),
                })
            })
        })
        .collect::<Result<_>>()?;
    Ok(cols
        .iter()
        .map(|&c| {
            t.rows
                .iter()
                .map(|(_, f)| f[c].parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeats_are_averaged_and_means_kept() {
        let m = parse_measured_str(
            "material,h0_mm,h_f_mm,sd_mm\naluminum,225,160,\naluminium,225,162,\nsteel,225,158,0.5\n",
            "m.csv",
        )
        .unwrap();
        assert_eq!(m.len(), 2);
        assert_eq!(m[0].material, "steel");
        let al = &m[1];
        assert_eq!(
            (al.material.as_str(), al.h_f_mm, al.repeats),
            ("aluminium", 161.0, 2)
        );
        assert!((al.sd_mm - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn summaries_give_mean_sd_and_range_per_beta_and_height() {
        let row = |beta: f64, h_f_mm: f64| ResultRow {
            test: "T".into(),
            material: "aluminium".into(),
            beta,
            h0_mm: 225.0,
            h_f_mm,
            h_f_surface_mm: f64::NAN,
            packing_fraction: 0.6,
            max_kinetic_j: 0.0,
            potential_at_first_contact_j: 0.0,
            kinetic_at_first_contact_j: 0.0,
            steps: 1,
            wall_clock_s: 0.0,
            damping: "paper".into(),
            particles: 1,
            first_floor_contact_real_s: 0.0,
            reached_target: true,
            seed: None,
            replicate: 1,
            friction: f64::NAN,
            rolling_friction: f64::NAN,
        };
        // The three seeds at beta 0.002 quoted in issue 14: SD 0.47 mm.
        let rows = [
            row(0.002, 164.57),
            row(0.005, 169.18),
            row(0.002, 164.85),
            row(0.002, 165.49),
        ];
        let s = summarize(&rows);
        assert_eq!(s.len(), 2);
        assert_eq!((s[0].beta, s[0].n, s[1].n), (0.002, 3, 1));
        let h = s[0].h_f_mm;
        assert!((h.mean - 164.97).abs() < 1e-9, "{h:?}");
        assert!((h.sd.unwrap() - 0.4715).abs() < 1e-4, "{h:?}");
        assert_eq!((h.min, h.max), (164.57, 165.49));
        assert_eq!(s[1].h_f_mm.sd, None);
        assert_eq!(s[0].h_f_surface_mm.n, 0);
        assert_eq!(s[0].packing_fraction.sd, Some(0.0));
    }

    /// A row with awkward values: NaN, None, tiny and huge numbers, digits that need all 17.
    fn awkward(k: u64) -> ResultRow {
        let x = (k as f64 + 1.0) / 7.0;
        ResultRow {
            test: format!("TA{k}b.r2"),
            material: "aluminium".into(),
            beta: 0.1 + 0.2 * x,
            h0_mm: 225.0,
            h_f_mm: 164.57 + x,
            h_f_surface_mm: if k.is_multiple_of(2) {
                f64::NAN
            } else {
                1e-7 / x
            },
            packing_fraction: 0.6 + 1e-17,
            max_kinetic_j: 6.02214076e23 * x,
            potential_at_first_contact_j: -2.2250738585072014e-308,
            kinetic_at_first_contact_j: -0.0,
            steps: u64::MAX - k,
            wall_clock_s: 1.0 / 3.0,
            damping: "paper".into(),
            particles: 1500,
            first_floor_contact_real_s: f64::NAN,
            reached_target: !k.is_multiple_of(3),
            seed: (k % 2 == 1).then_some(k),
            replicate: 2,
            friction: if k.is_multiple_of(2) {
                f64::NAN
            } else {
                0.1 * x
            },
            rolling_friction: f64::NAN,
        }
    }

    /// The results.csv line as versions before the csv crate wrote it (`ResultRow::csv`).
    fn old_line(r: &ResultRow) -> String {
        let f = |x: f64| {
            if x.is_finite() {
                format!("{x}")
            } else {
                String::new()
            }
        };
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.test,
            r.material,
            f(r.beta),
            f(r.h0_mm),
            f(r.h_f_mm),
            f(r.h_f_surface_mm),
            f(r.packing_fraction),
            f(r.max_kinetic_j),
            f(r.potential_at_first_contact_j),
            f(r.kinetic_at_first_contact_j),
            r.steps,
            f(r.wall_clock_s),
            r.damping,
            r.particles,
            f(r.first_floor_contact_real_s),
            r.reached_target,
            r.seed.map(|s| s.to_string()).unwrap_or_default(),
            r.replicate,
            f(r.friction),
            f(r.rolling_friction)
        )
    }

    fn same_bits(a: &ResultRow, b: &ResultRow) -> bool {
        let n = |r: &ResultRow| {
            [
                r.beta,
                r.h0_mm,
                r.h_f_mm,
                r.h_f_surface_mm,
                r.packing_fraction,
                r.max_kinetic_j,
                r.potential_at_first_contact_j,
                r.kinetic_at_first_contact_j,
                r.wall_clock_s,
                r.first_floor_contact_real_s,
                r.friction,
                r.rolling_friction,
            ]
            .map(f64::to_bits)
        };
        let rest = |r: &ResultRow| {
            (
                r.test.clone(),
                r.material.clone(),
                r.steps,
                r.damping.clone(),
                r.particles,
                r.reached_target,
                r.seed,
                r.replicate,
            )
        };
        n(a) == n(b) && rest(a) == rest(b)
    }

    #[test]
    fn results_rows_round_trip_exactly_in_the_old_text() {
        let rows: Vec<ResultRow> = (0..6).map(awkward).collect();
        let dir = std::env::temp_dir().join(format!("grainfall-results-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("results.csv");
        write_results(&path, &rows).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        // The header of the versions before with the friction columns appended, and each
        // line as they wrote it.
        let old_header = "test,material,beta,h0_mm,h_f_mm,h_f_surface_mm,packing_fraction,max_kinetic_j,potential_at_first_contact_j,kinetic_at_first_contact_j,steps,wall_clock_s,damping,particles,first_floor_contact_real_s,reached_target,seed,replicate,friction,rolling_friction";
        let want: String = std::iter::once(old_header.to_string())
            .chain(rows.iter().map(old_line))
            .map(|l| l + "\n")
            .collect();
        assert_eq!(text, want);
        let back = read_results(&path).unwrap();
        assert_eq!(back.len(), rows.len());
        for (a, b) in rows.iter().zip(&back) {
            // -0 is written "-0" and reads back as -0: every bit survives, NaNs included.
            assert!(same_bits(a, b), "{a:?}\n{b:?}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn old_results_files_load_with_defaults() {
        // Before damping, particles, ...: the columns up to wall_clock_s, in another order,
        // with a comment and a blank line.
        let text = "# a sweep of version 0.0\nmaterial,test,beta,h0_mm,h_f_mm,h_f_surface_mm,packing_fraction,max_kinetic_j,potential_at_first_contact_j,kinetic_at_first_contact_j,steps,wall_clock_s\n\nsteel,TS1a.r3,0.002,225,160.5,,0.61,0.3,0.2,0.1,1200,4.5\n";
        let r = &parse_results(text, "old.csv").unwrap()[0];
        assert_eq!((r.test.as_str(), r.material.as_str()), ("TS1a.r3", "steel"));
        assert_eq!((r.replicate, r.seed, r.reached_target), (3, None, true));
        assert_eq!((r.steps, r.particles, r.damping.as_str()), (1200, 0, ""));
        assert!(r.h_f_surface_mm.is_nan() && r.first_floor_contact_real_s.is_nan());
        assert!(r.friction.is_nan() && r.rolling_friction.is_nan());
    }

    #[test]
    fn a_beta_at_several_frictions_is_several_points_not_replicates() {
        let mut rows: Vec<ResultRow> = (0..4).map(awkward).collect();
        for (k, r) in rows.iter_mut().enumerate() {
            r.beta = 0.002;
            r.friction = [0.1, 0.3, 0.1, f64::NAN][k];
        }
        let s = summarize(&rows);
        let n: Vec<(f64, usize)> = s.iter().map(|r| (r.friction, r.n)).collect();
        assert_eq!(n.len(), 3, "{n:?}");
        assert_eq!((n[0], n[1]), ((0.1, 2), (0.3, 1)));
        assert!(n[2].0.is_nan() && n[2].1 == 1, "{n:?}");
    }

    #[test]
    fn bad_results_name_file_line_and_column() {
        let head = "test,material,beta,h0_mm,h_f_mm,h_f_surface_mm,packing_fraction,max_kinetic_j,potential_at_first_contact_j,kinetic_at_first_contact_j,steps,wall_clock_s,seed,replicate\n";
        let good = "T1,steel,0.002,225,160,,,,,,10,1,,1\n";
        for (row, want) in [
            (
                "T2,steel,0.002,225,16x0,,,,,,10,1,,1",
                "r.csv:3: h_f_mm: '16x0' is not a number",
            ),
            ("T2,steel,,225,160,,,,,,10,1,,1", "r.csv:3: beta: empty"),
            (
                "T2,steel,0.002,225,160,,,,,,1O,1,,1",
                "r.csv:3: steps: '1O' is not a number",
            ),
            (
                "T2,steel,0.002,225,160,,,,,,10,1,-1,1",
                "r.csv:3: seed: '-1' is not a whole number >= 0",
            ),
            (
                "T2,steel,0.002,225,160,,,,,,10,1,,0",
                "r.csv:3: replicate: '0' is not a whole number >= 1",
            ),
            (
                "T2,steel,0.002,225,160",
                "r.csv:3: 5 fields, but the header has 14",
            ),
        ] {
            let e = parse_results(&format!("{head}{good}{row}\n"), "r.csv")
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{e} lacks {want}");
        }
        let e = parse_results("test,material,beta\nT,steel,1\n", "r.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("r.csv: no column 'h0_mm' in the header (test,material,beta)"),
            "{e}"
        );
    }

    #[test]
    fn summary_csv_keeps_its_columns_and_text() {
        let mut rows: Vec<ResultRow> = (0..4).map(awkward).collect();
        rows[3].beta = rows[0].beta;
        rows[3].friction = rows[0].friction;
        let s = summarize(&rows);
        let dir = std::env::temp_dir().join(format!("grainfall-summary-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.csv");
        write_summary(&path, &s).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        // As versions before the csv crate wrote it.
        let f = |x: f64| {
            if x.is_finite() {
                format!("{x}")
            } else {
                String::new()
            }
        };
        let st = |s: &Stats| {
            format!(
                "{},{},{},{}",
                f(s.mean),
                s.sd.map(f).unwrap_or_default(),
                f(s.min),
                f(s.max)
            )
        };
        let mut want = String::from("material,beta,h0_mm,n,h_f_mean_mm,h_f_sd_mm,h_f_min_mm,h_f_max_mm,h_f_surface_mean_mm,h_f_surface_sd_mm,h_f_surface_min_mm,h_f_surface_max_mm,packing_fraction_mean,packing_fraction_sd,packing_fraction_min,packing_fraction_max,friction,rolling_friction\n");
        for r in &s {
            want += &format!(
                "{},{},{},{},{},{},{},{},{}\n",
                r.material,
                r.beta,
                r.h0_mm,
                r.n,
                st(&r.h_f_mm),
                st(&r.h_f_surface_mm),
                st(&r.packing_fraction),
                f(r.friction),
                f(r.rolling_friction)
            );
        }
        assert_eq!(s.len(), 3);
        assert_eq!(text, want);
    }

    #[test]
    fn bad_measurements_name_line_and_field() {
        for (text, want) in [
            (
                "material,h0_mm,h_f_mm,sd_mm\nsteel,225,abc,1\n",
                "m.csv:2: h_f_mm",
            ),
            (
                "material,h0_mm,h_f_mm,sd_mm\nsteel,225,150,\n",
                "single repeat",
            ),
            ("material,h0_mm,h_f_mm,sd_mm\nsteel,225,150,-1\n", "sd_mm"),
            ("material,h0_mm,h_f\nsteel,225,150\n", "no column 'h_f_mm'"),
            ("material,h0_mm,h_f_mm,sd_mm\nsteel,225,150\n", "3 fields"),
            ("material,h0_mm,h_f_mm,sd_mm\n", "no measurements"),
        ] {
            let e = parse_measured_str(text, "m.csv").unwrap_err().to_string();
            assert!(e.contains(want), "{e} lacks {want}");
        }
    }
}
