//! Tables of a sweep: `results.csv` (one row per drop) and measured final heights.
//!
//! Both are plain comma-separated files with a header line; text fields hold no commas (test
//! and material names are words), so no quoting is needed or accepted.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One finished drop of a sweep: a row of `results.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// Test (case) name.
    pub test: String,
    /// Material name.
    pub material: String,
    /// Damping ratio of the drop.
    pub beta: f64,
    /// Drop height, mm.
    pub h0_mm: f64,
    /// Final height by the top-layer column rule, mm.
    pub h_f_mm: f64,
    /// Final height by the (highest + lowest)/2 rule, mm.
    pub h_f_surface_mm: f64,
    /// Solid fraction over A h_f.
    pub packing_fraction: f64,
    /// Largest kinetic energy of the drop, J.
    pub max_kinetic_j: f64,
    /// Potential energy at first floor contact, J (NaN: no contact).
    pub potential_at_first_contact_j: f64,
    /// Kinetic energy at first floor contact, J (NaN: no contact).
    pub kinetic_at_first_contact_j: f64,
    /// Steps of the drop.
    pub steps: u64,
    /// Wall-clock time of the drop, s.
    pub wall_clock_s: f64,
    /// Damping model keyword.
    pub damping: String,
    /// Number of spheres.
    pub particles: usize,
    /// Real-equivalent time of the first floor contact, s (NaN: no contact).
    pub first_floor_contact_real_s: f64,
    /// Whether the drop reached its equilibrium criterion (false: stopped at the time limit).
    pub reached_target: bool,
    /// Random seed of the sample's placement (`particles.seed`; None: not recorded).
    pub seed: Option<u64>,
    /// Replicate number of the sample in a sweep with several seeds: 1 for the first seed
    /// (case `TA3b`), 2 for the second (`TA3b.r2`), ...
    pub replicate: usize,
}

/// The replicate number a case name carries: `TA3b.r2` is 2, `TA3b` is 1.
pub fn replicate_of(test: &str) -> usize {
    test.rsplit_once(".r")
        .and_then(|(_, r)| r.parse::<usize>().ok())
        .filter(|&r| r >= 2)
        .unwrap_or(1)
}

/// The header of `results.csv`.
pub const RESULTS_HEADER: &str = "test,material,beta,h0_mm,h_f_mm,h_f_surface_mm,packing_fraction,max_kinetic_j,potential_at_first_contact_j,kinetic_at_first_contact_j,steps,wall_clock_s,damping,particles,first_floor_contact_real_s,reached_target,seed,replicate";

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
            test: s.test,
        })
    }

    /// The row as a CSV line (no newline). Missing values (NaN) are written as empty fields.
    pub fn csv(&self) -> String {
        let f = |x: f64| {
            if x.is_finite() {
                format!("{x}")
            } else {
                String::new()
            }
        };
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.test,
            self.material,
            f(self.beta),
            f(self.h0_mm),
            f(self.h_f_mm),
            f(self.h_f_surface_mm),
            f(self.packing_fraction),
            f(self.max_kinetic_j),
            f(self.potential_at_first_contact_j),
            f(self.kinetic_at_first_contact_j),
            self.steps,
            f(self.wall_clock_s),
            self.damping,
            self.particles,
            f(self.first_floor_contact_real_s),
            self.reached_target,
            self.seed.map(|s| s.to_string()).unwrap_or_default(),
            self.replicate
        )
    }
}

/// Writes `results.csv` atomically.
pub fn write_results(path: &Path, rows: &[ResultRow]) -> Result<()> {
    super::write_atomically(path, |w| {
        writeln!(w, "{RESULTS_HEADER}")?;
        for r in rows {
            writeln!(w, "{}", r.csv())?;
        }
        Ok(())
    })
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

    fn csv(&self) -> String {
        let f = |x: f64| {
            if x.is_finite() {
                format!("{x}")
            } else {
                String::new()
            }
        };
        format!(
            "{},{},{},{}",
            f(self.mean),
            self.sd.map(f).unwrap_or_default(),
            f(self.min),
            f(self.max)
        )
    }
}

/// The replicates of one (material, beta, h0): a row of `summary.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SummaryRow {
    /// Material name.
    pub material: String,
    /// Damping ratio.
    pub beta: f64,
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

/// The header of `summary.csv`.
pub const SUMMARY_HEADER: &str = "material,beta,h0_mm,n,h_f_mean_mm,h_f_sd_mm,h_f_min_mm,h_f_max_mm,h_f_surface_mean_mm,h_f_surface_sd_mm,h_f_surface_min_mm,h_f_surface_max_mm,packing_fraction_mean,packing_fraction_sd,packing_fraction_min,packing_fraction_max";

/// One row per (material, beta, h0) of `rows`, in the order they first appear.
pub fn summarize(rows: &[ResultRow]) -> Vec<SummaryRow> {
    let mut keys: Vec<(String, f64, f64)> = Vec::new();
    for r in rows {
        if !keys
            .iter()
            .any(|k| k.0 == r.material && k.1 == r.beta && k.2 == r.h0_mm)
        {
            keys.push((r.material.clone(), r.beta, r.h0_mm));
        }
    }
    keys.into_iter()
        .map(|(material, beta, h0_mm)| {
            let g: Vec<&ResultRow> = rows
                .iter()
                .filter(|r| r.material == material && r.beta == beta && r.h0_mm == h0_mm)
                .collect();
            SummaryRow {
                n: g.len(),
                h_f_mm: Stats::of(g.iter().map(|r| r.h_f_mm)),
                h_f_surface_mm: Stats::of(g.iter().map(|r| r.h_f_surface_mm)),
                packing_fraction: Stats::of(g.iter().map(|r| r.packing_fraction)),
                material,
                beta,
                h0_mm,
            }
        })
        .collect()
}

/// Writes `summary.csv` atomically.
pub fn write_summary(path: &Path, rows: &[SummaryRow]) -> Result<()> {
    super::write_atomically(path, |w| {
        writeln!(w, "{SUMMARY_HEADER}")?;
        for r in rows {
            writeln!(
                w,
                "{},{},{},{},{},{},{}",
                r.material,
                r.beta,
                r.h0_mm,
                r.n,
                r.h_f_mm.csv(),
                r.h_f_surface_mm.csv(),
                r.packing_fraction.csv()
            )?;
        }
        Ok(())
    })
}

/// A CSV table: its header names and rows of fields, with the file named in errors.
struct Table {
    source: String,
    header: Vec<String>,
    rows: Vec<(usize, Vec<String>)>,
}

impl Table {
    fn read(path: &Path) -> Result<Table> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Other(format!("{source}: cannot read: {e}")))?;
        Table::parse(&text, &source)
    }

    fn parse(text: &str, source: &str) -> Result<Table> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(k, l)| (k + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
        let (_, head) = lines.next().ok_or_else(|| {
            Error::Other(format!("{source}: empty file (a header line is needed)"))
        })?;
        let header: Vec<String> = head.split(',').map(|s| s.trim().to_string()).collect();
        let mut rows = Vec::new();
        for (n, l) in lines {
            let fields: Vec<String> = l.split(',').map(|s| s.trim().to_string()).collect();
            if fields.len() != header.len() {
                return Err(Error::Other(format!(
                    "{source}:{n}: {} fields, but the header has {}",
                    fields.len(),
                    header.len()
                )));
            }
            rows.push((n, fields));
        }
        Ok(Table {
            source: source.into(),
            header,
            rows,
        })
    }

    fn column(&self, name: &str) -> Result<usize> {
        self.header.iter().position(|h| h == name).ok_or_else(|| {
            Error::Other(format!(
                "{}: no column '{name}' in the header ({})",
                self.source,
                self.header.join(",")
            ))
        })
    }

    /// Field `col` of row `row` as a number; empty gives None.
    fn number(&self, row: usize, col: usize) -> Result<Option<f64>> {
        let (n, f) = &self.rows[row];
        let s = &f[col];
        if s.is_empty() {
            return Ok(None);
        }
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .map(Some)
            .ok_or_else(|| {
                Error::Other(format!(
                    "{}:{n}: {}: '{s}' is not a number",
                    self.source, self.header[col]
                ))
            })
    }
}

/// Reads a `results.csv` written by [`write_results`] (extra columns are ignored).
pub fn read_results(path: &Path) -> Result<Vec<ResultRow>> {
    let t = Table::read(path)?;
    let c = |n: &str| t.column(n);
    let (ct, cm, cb, ch, chf, chs, cpf, ckm, cpc, ckc, cst, cwc) = (
        c("test")?,
        c("material")?,
        c("beta")?,
        c("h0_mm")?,
        c("h_f_mm")?,
        c("h_f_surface_mm")?,
        c("packing_fraction")?,
        c("max_kinetic_j")?,
        c("potential_at_first_contact_j")?,
        c("kinetic_at_first_contact_j")?,
        c("steps")?,
        c("wall_clock_s")?,
    );
    let opt = |n: &str| t.header.iter().position(|h| h == n);
    let (cd, cp, cf, cr, cs, crep) = (
        opt("damping"),
        opt("particles"),
        opt("first_floor_contact_real_s"),
        opt("reached_target"),
        opt("seed"),
        opt("replicate"),
    );
    let mut out = Vec::new();
    for k in 0..t.rows.len() {
        let (n, f) = &t.rows[k];
        let need = |col: usize| -> Result<f64> {
            t.number(k, col)?
                .ok_or_else(|| Error::Other(format!("{}:{n}: {}: empty", t.source, t.header[col])))
        };
        let nan = |col: usize| -> Result<f64> { Ok(t.number(k, col)?.unwrap_or(f64::NAN)) };
        out.push(ResultRow {
            test: f[ct].clone(),
            material: f[cm].clone(),
            beta: need(cb)?,
            h0_mm: need(ch)?,
            h_f_mm: need(chf)?,
            h_f_surface_mm: nan(chs)?,
            packing_fraction: nan(cpf)?,
            max_kinetic_j: nan(ckm)?,
            potential_at_first_contact_j: nan(cpc)?,
            kinetic_at_first_contact_j: nan(ckc)?,
            steps: nan(cst)?.max(0.0) as u64,
            wall_clock_s: nan(cwc)?,
            damping: cd.map(|c| f[c].clone()).unwrap_or_default(),
            particles: match cp {
                Some(c) => nan(c)?.max(0.0) as usize,
                None => 0,
            },
            first_floor_contact_real_s: match cf {
                Some(c) => nan(c)?,
                None => f64::NAN,
            },
            reached_target: cr.map(|c| f[c] == "true").unwrap_or(true),
            seed: match cs {
                Some(c) if !f[c].is_empty() => Some(f[c].parse::<u64>().map_err(|_| {
                    Error::Other(format!(
                        "{}:{n}: seed: '{}' is not a whole number >= 0",
                        t.source, f[c]
                    ))
                })?),
                _ => None,
            },
            replicate: match crep {
                Some(c) => f[c]
                    .parse::<usize>()
                    .ok()
                    .filter(|&r| r >= 1)
                    .ok_or_else(|| {
                        Error::Other(format!(
                            "{}:{n}: replicate: '{}' is not a whole number >= 1",
                            t.source, f[c]
                        ))
                    })?,
                None => replicate_of(&f[ct]),
            },
        });
    }
    Ok(out)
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
    let t = Table::read(path)?;
    parse_measured(&t)
}

/// [`read_measured`] from text; `source` names it in errors.
pub fn parse_measured_str(text: &str, source: &str) -> Result<Vec<Measured>> {
    parse_measured(&Table::parse(text, source)?)
}

fn parse_measured(t: &Table) -> Result<Vec<Measured>> {
    let (cm, ch, chf, csd) = (
        t.column("material")?,
        t.column("h0_mm")?,
        t.column("h_f_mm")?,
        t.column("sd_mm")?,
    );
    let mut out: Vec<Measured> = Vec::new();
    let mut repeats: Vec<(String, f64, Vec<f64>, usize)> = Vec::new();
    for k in 0..t.rows.len() {
        let (n, f) = &t.rows[k];
        let here =
            |field: &str, what: String| Error::Other(format!("{}:{n}: {field}: {what}", t.source));
        let material = match f[cm].as_str() {
            "aluminum" => "aluminium".to_string(),
            m if !m.is_empty() => m.to_string(),
            _ => return Err(here("material", "empty".into())),
        };
        let h0 = t
            .number(k, ch)?
            .ok_or_else(|| here("h0_mm", "empty".into()))?;
        let hf = t
            .number(k, chf)?
            .ok_or_else(|| here("h_f_mm", "empty".into()))?;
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
        match t.number(k, csd)? {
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
                    None => repeats.push((material, h0, vec![hf], *n)),
                }
            }
        }
    }
    for (material, h0, v, line) in repeats {
        if v.len() < 2 {
            return Err(Error::Other(format!(
                "{}:{line}: sd_mm: empty, and {material} at {h0} mm has a single repeat (give sd_mm, or at least two repeats)",
                t.source
            )));
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        if var <= 0.0 {
            return Err(Error::Other(format!(
                "{}:{line}: h_f_mm: the {} repeats of {material} at {h0} mm are identical, so their SD is zero (give sd_mm)",
                t.source,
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
        return Err(Error::Other(format!("{}: no measurements", t.source)));
    }
    Ok(out)
}

/// Reads the named numeric columns of a CSV file with a header (e.g. a run's `series.csv` or
/// `first_contact.csv`); empty or non-numeric fields read as NaN. Returns one vector per name.
pub fn read_columns(path: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>> {
    let t = Table::read(path)?;
    let cols: Vec<usize> = names.iter().map(|n| t.column(n)).collect::<Result<_>>()?;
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
