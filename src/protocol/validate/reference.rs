//! The paper's curves, digitised (`tests/data/chung_ooi/`, from Kratos' DEMApplication tests)
//! and built into the program: the files, their reading, and the comparison of a simulated
//! series with one of them.

use super::report::{at, Row};
use crate::error::{Error, Result};
use serde::Deserialize;

/// A file of digitised reference data: its name (for errors) and its text.
pub(super) type Reference = (&'static str, &'static str);

/// The [`Reference`] of a file in `tests/data/chung_ooi/`, built into the program.
macro_rules! reference {
    ($file:literal) => {
        (
            concat!("tests/data/chung_ooi/", $file),
            include_str!(concat!("../../../tests/data/chung_ooi/", $file)),
        )
    };
}

/// A digitised curve: (series, points).
pub(super) type Digitised = Vec<(String, Vec<(f64, f64)>)>;

/// A point of a digitised curve: a row of the `tests/data/chung_ooi/` files.
#[derive(Deserialize)]
struct DigitisedPoint {
    series: String,
    #[serde(with = "crate::io::table::required_num")]
    x: f64,
    #[serde(with = "crate::io::table::required_num")]
    y: f64,
}

/// Parses one of the `tests/data/chung_ooi/` files (`series,x,y`, points grouped by series in
/// the order the series first appear); `name` names it in errors.
pub(super) fn digitised((name, text): Reference) -> Result<Digitised> {
    let t = crate::io::table::parse::<DigitisedPoint>(text)
        .map_err(|e| Error::Other(e.colon_style(name)))?;
    let mut out: Digitised = Vec::new();
    for (_, p) in t.rows {
        match out.iter_mut().find(|(s, _)| *s == p.series) {
            Some((_, pts)) => pts.push((p.x, p.y)),
            None => out.push((p.series, vec![(p.x, p.y)])),
        }
    }
    if out.is_empty() {
        return Err(Error::Other(format!("{name}: no digitised points")));
    }
    Ok(out)
}

pub(super) fn series_of<'a>(d: &'a Digitised, name: &str) -> &'a [(f64, f64)] {
    d.iter()
        .find(|(n, _)| n == name)
        .map(|(_, p)| p.as_slice())
        .unwrap_or(&[])
}

/// Linear interpolation of `pts` (sorted by x here) at `x`; None outside their range.
pub fn interp(pts: &[(f64, f64)], x: f64) -> Option<f64> {
    let mut p: Vec<(f64, f64)> = pts.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    if p.is_empty() || x < p[0].0 || x > p[p.len() - 1].0 {
        return None;
    }
    for w in p.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        if x >= x0 && x <= x1 {
            if x1 == x0 {
                return Some(y0);
            }
            return Some(y0 + (y1 - y0) * (x - x0) / (x1 - x0));
        }
    }
    Some(p[p.len() - 1].1)
}

/// Adds a row per simulated point that lies inside the digitised series' range.
pub(super) fn against_paper(
    rows: &mut Vec<Row>,
    material: &str,
    x_name: &str,
    quantity: &str,
    sim: &[(f64, f64)],
    paper: &[(f64, f64)],
    sliding: &dyn Fn(f64) -> bool,
) {
    for &(x, y) in sim {
        if let Some(r) = interp(paper, x) {
            let regime = if sliding(x) {
                "gross sliding"
            } else {
                "sticking"
            };
            at(rows, material, x_name, x).paper(quantity, y, r, regime);
        }
    }
}

/// Test 1's glass force–overlap curve.
pub(super) const T1_FORCE_OVERLAP: Reference = reference!("test1_force_overlap_glass.csv");
/// Test 1's glass force–time curve.
pub(super) const T1_FORCE_TIME: Reference = reference!("test1_force_time_glass.csv");
/// Test 2's Al-alloy force–overlap curve.
pub(super) const T2_FORCE_OVERLAP: Reference = reference!("test2_force_overlap_al_alloy.csv");
/// Test 4's tangential restitution (Al oxide, Al alloy, Kharaz's experiment).
pub(super) const T4_ET: Reference = reference!("test4_tangential_restitution.csv");
/// Test 4's rebound spin.
pub(super) const T4_SPIN: Reference = reference!("test4_rebound_spin.csv");
/// Test 4's rebound angle.
pub(super) const T4_ANGLE: Reference = reference!("test4_rebound_angle.csv");
/// Test 5's rebound spin.
pub(super) const T5_SPIN: Reference = reference!("test5_rebound_spin.csv");
/// Test 6's contact-point velocity ratio.
pub(super) const T6_RATIO: Reference = reference!("test6_contact_velocity_ratio.csv");
/// Tests 6 and 8's recoil tangent.
pub(super) const T8_RECOIL: Reference = reference!("test8_recoil_tangent.csv");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_digitised_point_is_read() {
        for r in [
            T1_FORCE_OVERLAP,
            T1_FORCE_TIME,
            T2_FORCE_OVERLAP,
            T4_ET,
            T4_SPIN,
            T4_ANGLE,
            T5_SPIN,
            T6_RATIO,
            T8_RECOIL,
        ] {
            let d = digitised(r).unwrap();
            let points: usize = d.iter().map(|(_, p)| p.len()).sum();
            let lines = r.1.lines().skip(1).filter(|l| !l.trim().is_empty()).count();
            assert_eq!(points, lines, "{}", r.0);
            assert!(
                d.iter().all(|(s, p)| !s.is_empty() && p.len() >= 2),
                "{}",
                r.0
            );
        }
        let e = digitised(("t.csv", "series,x,y\na,1,2\na,1,zz\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.csv:3: y: 'zz' is not a number"), "{e}");
    }

    #[test]
    fn interpolation_is_linear_and_refuses_extrapolation() {
        let p = [(2.0, 4.0), (0.0, 0.0), (1.0, 1.0)];
        assert_eq!(interp(&p, 0.5), Some(0.5));
        assert_eq!(interp(&p, 1.5), Some(2.5));
        assert_eq!(interp(&p, 2.5), None);
        assert_eq!(interp(&p, -0.1), None);
    }
}
