//! Particle size distributions: what a sample's sphere diameters are drawn from.
//!
//! A sample is one or more [`Component`]s, each a material, a diameter law and its share of the
//! sample's **mass** (labs report gradings by mass: a sieve table's fractions are the mass
//! retained between two sieves). The continuous laws ([`SizeLaw::Normal`],
//! [`SizeLaw::LogNormal`]) describe the diameters **by number** (what each draw follows), with
//! their median d50 and spread, truncated at given limits; a sieve class is
//! [`SizeLaw::Uniform`] by number between its two sieve sizes. A component's share of the
//! spheres' count is its mass fraction over its mean d³, so that the drawn masses split as
//! requested.
//!
//! Draws are by inverse transform from a seeded generator, so a seed gives the same sample on
//! any machine. Diameters are in metres here.

use crate::error::{Error, Result};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// The law of one component's diameters (by number), m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum SizeLaw {
    /// Every sphere of diameter `d`.
    Single {
        /// Diameter, m.
        d: f64,
    },
    /// Uniform in [lo, hi].
    Uniform {
        /// Smallest diameter, m.
        lo: f64,
        /// Largest diameter, m.
        hi: f64,
    },
    /// Normal with median (= mean) `d50` and standard deviation `sd`, truncated to [lo, hi].
    Normal {
        /// Median diameter, m.
        d50: f64,
        /// Standard deviation, m.
        sd: f64,
        /// Lower truncation limit, m.
        lo: f64,
        /// Upper truncation limit, m.
        hi: f64,
    },
    /// Log-normal: ln d normal with median ln `d50` and standard deviation `sigma`, truncated
    /// to [lo, hi].
    LogNormal {
        /// Median diameter, m.
        d50: f64,
        /// Standard deviation of ln d (dimensionless).
        sigma: f64,
        /// Lower truncation limit, m.
        lo: f64,
        /// Upper truncation limit, m.
        hi: f64,
    },
}

/// The standard normal distribution function Phi(x).
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * (1.0 + crate::analysis::calibrate::erf(x / std::f64::consts::SQRT_2))
}

/// The x with Phi(x) = p (0 < p < 1), by bisection to the last bit.
pub fn normal_quantile(p: f64) -> f64 {
    let (mut lo, mut hi) = (-40.0f64, 40.0f64);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if normal_cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

impl SizeLaw {
    /// The smallest and largest diameter the law gives, m.
    pub fn limits(&self) -> (f64, f64) {
        match *self {
            SizeLaw::Single { d } => (d, d),
            SizeLaw::Uniform { lo, hi }
            | SizeLaw::Normal { lo, hi, .. }
            | SizeLaw::LogNormal { lo, hi, .. } => (lo, hi),
        }
    }

    /// The untruncated law's distribution function at `d` (m), before the truncation's
    /// rescaling: Phi of the standardised diameter, or the uniform's fraction.
    fn raw_cdf(&self, d: f64) -> f64 {
        match *self {
            SizeLaw::Single { d: d0 } => {
                if d >= d0 {
                    1.0
                } else {
                    0.0
                }
            }
            SizeLaw::Uniform { lo, hi } => ((d - lo) / (hi - lo)).clamp(0.0, 1.0),
            SizeLaw::Normal { d50, sd, .. } => normal_cdf((d - d50) / sd),
            SizeLaw::LogNormal { d50, sigma, .. } => {
                if d <= 0.0 {
                    0.0
                } else {
                    normal_cdf((d / d50).ln() / sigma)
                }
            }
        }
    }

    /// The truncated law's distribution function (by number) at `d` (m): the fraction of
    /// draws at most `d`.
    pub fn cdf(&self, d: f64) -> f64 {
        let (lo, hi) = self.limits();
        if let SizeLaw::Single { .. } | SizeLaw::Uniform { .. } = self {
            return self.raw_cdf(d);
        }
        if d <= lo {
            return 0.0;
        }
        if d >= hi {
            return 1.0;
        }
        let (a, b) = (self.raw_cdf(lo), self.raw_cdf(hi));
        (self.raw_cdf(d) - a) / (b - a)
    }

    /// One diameter (m) for the uniform variate `u` in [0, 1), by inverse transform.
    pub fn quantile(&self, u: f64) -> f64 {
        let (lo, hi) = self.limits();
        let d = match *self {
            SizeLaw::Single { d } => d,
            SizeLaw::Uniform { lo, hi } => lo + u * (hi - lo),
            SizeLaw::Normal { d50, sd, .. } => {
                let (a, b) = (self.raw_cdf(lo), self.raw_cdf(hi));
                d50 + sd * normal_quantile(a + u * (b - a))
            }
            SizeLaw::LogNormal { d50, sigma, .. } => {
                let (a, b) = (self.raw_cdf(lo), self.raw_cdf(hi));
                d50 * (sigma * normal_quantile(a + u * (b - a))).exp()
            }
        };
        d.clamp(lo, hi)
    }

    /// Mean of d³ over the law, m³ (midpoint rule on 4000 quantiles for the continuous laws:
    /// relative error below 1e-6 for the spreads a scenario allows).
    pub fn mean_d3(&self) -> f64 {
        match *self {
            SizeLaw::Single { d } => d * d * d,
            SizeLaw::Uniform { lo, hi } => {
                if hi > lo {
                    (hi.powi(4) - lo.powi(4)) / (4.0 * (hi - lo))
                } else {
                    lo * lo * lo
                }
            }
            _ => {
                let n = 4000;
                (0..n)
                    .map(|k| self.quantile((k as f64 + 0.5) / n as f64).powi(3))
                    .sum::<f64>()
                    / n as f64
            }
        }
    }
}

/// One part of a sample: a material (an index of the simulation's material table), a diameter
/// law, and the part's fraction of the sample's mass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Component {
    /// Index of the material in the simulation's table.
    pub material: u16,
    /// The diameters' law (by number).
    pub law: SizeLaw,
    /// Fraction of the sample's mass (the components' fractions sum to 1).
    pub mass_fraction: f64,
}

/// Numbers of spheres of each component for `count` spheres in all: each component's share is
/// its mass fraction over its mean d³ (largest remainders round them to integers summing to
/// `count`).
pub fn counts(components: &[Component], count: usize) -> Vec<usize> {
    let w: Vec<f64> = components
        .iter()
        .map(|c| c.mass_fraction / c.law.mean_d3())
        .collect();
    let total: f64 = w.iter().sum();
    let exact: Vec<f64> = w.iter().map(|x| x / total * count as f64).collect();
    let mut n: Vec<usize> = exact.iter().map(|x| x.floor() as usize).collect();
    let mut order: Vec<usize> = (0..n.len()).collect();
    order.sort_by(|&a, &b| {
        (exact[b] - exact[b].floor())
            .total_cmp(&(exact[a] - exact[a].floor()))
            .then(a.cmp(&b))
    });
    let short = count.saturating_sub(n.iter().sum());
    for &k in order.iter().cycle().take(short) {
        n[k] += 1;
    }
    n
}

/// The sample's diameters (m) and material indices: `count` spheres split over `components`
/// by [`counts`], each component's drawn from its law, then shuffled so that materials and
/// sizes are placed in random order. The same seed gives the same list.
pub fn draw(components: &[Component], count: usize, seed: u64) -> Vec<(f64, u16)> {
    // A stream of its own, so that the placement's stream (seeded with `seed`) is the one
    // monodisperse samples have always had.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x005e_ed0f_d1a3_e7e5);
    let mut out = Vec::with_capacity(count);
    for (c, n) in components.iter().zip(counts(components, count)) {
        for _ in 0..n {
            let u: f64 = rng.random_range(0.0..1.0);
            out.push((c.law.quantile(u), c.material));
        }
    }
    for i in (1..out.len()).rev() {
        let j = rng.random_range(0..=i);
        out.swap(i, j);
    }
    out
}

/// The diameter below which `p` (0..1) of the sample's mass lies, m: from a sample's
/// diameters, the mass-weighted percentile (linear in the cumulative mass between spheres).
pub fn mass_percentile(diameters: &[f64], p: f64) -> f64 {
    let mut d: Vec<f64> = diameters.to_vec();
    d.sort_by(f64::total_cmp);
    let total: f64 = d.iter().map(|x| x * x * x).sum();
    let mut acc = 0.0;
    for &x in &d {
        let m = x * x * x;
        if acc + m >= p * total {
            return x;
        }
        acc += m;
    }
    d.last().copied().unwrap_or(f64::NAN)
}

/// Each component's mass fraction, diameters at 4000 quantiles of its law (m), and their summed
/// cubes: the requested grading, integrated once for every diameter asked about.
struct MassGrid(Vec<(f64, Vec<f64>, f64)>);

impl MassGrid {
    fn new(components: &[Component]) -> MassGrid {
        let n = 4000;
        MassGrid(
            components
                .iter()
                .map(|c| {
                    let x: Vec<f64> = (0..n)
                        .map(|k| c.law.quantile((k as f64 + 0.5) / n as f64))
                        .collect();
                    let all: f64 = x.iter().map(|x| x * x * x).sum();
                    (c.mass_fraction, x, all)
                })
                .collect(),
        )
    }

    /// The fraction of the mass in spheres of diameter at most `d` (m).
    fn passing(&self, d: f64) -> f64 {
        self.0
            .iter()
            .map(|(f, x, all)| {
                f * x
                    .iter()
                    .filter(|&&x| x <= d)
                    .map(|x| x * x * x)
                    .sum::<f64>()
                    / all
            })
            .sum()
    }
}

/// The requested grading curve: the fraction of the mass of `components` in spheres of
/// diameter at most `d` (m), for each `d` of `at`; each component's mass integrated over 4000
/// quantiles of its law.
pub fn requested_mass_passing(components: &[Component], at: &[f64]) -> Vec<f64> {
    let grid = MassGrid::new(components);
    at.iter().map(|&d| grid.passing(d)).collect()
}

/// The requested diameter below which `p` of the mass lies, m, for `components`: bisection on
/// [`requested_mass_passing`].
pub fn requested_mass_percentile(components: &[Component], p: f64) -> f64 {
    let grid = MassGrid::new(components);
    let mass_below = |d: f64| grid.passing(d);
    let lo0 = components
        .iter()
        .map(|c| c.law.limits().0)
        .fold(f64::INFINITY, f64::min);
    let hi0 = components
        .iter()
        .map(|c| c.law.limits().1)
        .fold(0.0, f64::max);
    let (mut lo, mut hi) = (lo0, hi0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if mass_below(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// One size class (or material) of a grading report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GradingClass {
    /// The material's name.
    pub material: String,
    /// Smallest and largest diameter of the class, mm.
    pub d_min_mm: f64,
    /// Largest diameter of the class, mm.
    pub d_max_mm: f64,
    /// Requested fraction of the sample's mass.
    pub mass_fraction_requested: f64,
    /// Drawn fraction of the sample's mass.
    pub mass_fraction_drawn: f64,
    /// Number of spheres drawn in the class.
    pub count: usize,
}

/// A sample's drawn size distribution against the requested one (in a preparation's summary).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GradingReport {
    /// How the fractions are meant: "mass".
    pub fractions_by: String,
    /// Requested d10, d50, d90 by mass, mm.
    pub requested_d10_d50_d90_mm: [f64; 3],
    /// Drawn d10, d50, d90 by mass, mm.
    pub drawn_d10_d50_d90_mm: [f64; 3],
    /// The components (sieve classes), requested against drawn.
    pub classes: Vec<GradingClass>,
}

impl GradingReport {
    /// The report of `drawn` (diameters in m, material indices) against `components`, with
    /// `names` the materials' names by index.
    pub fn of(components: &[Component], drawn: &[(f64, u16)], names: &[String]) -> GradingReport {
        let d: Vec<f64> = drawn.iter().map(|x| x.0).collect();
        let total: f64 = d.iter().map(|x| x * x * x).sum();
        let pcts = |f: &dyn Fn(f64) -> f64| [f(0.1) * 1e3, f(0.5) * 1e3, f(0.9) * 1e3];
        let mut classes = Vec::new();
        // A sphere belongs to the first component whose material and limits hold it (sieve
        // classes share their limits: a boundary diameter counts in the lower class).
        let mut owner = vec![usize::MAX; drawn.len()];
        for (k, c) in components.iter().enumerate() {
            let (lo, hi) = c.law.limits();
            for (i, &(x, m)) in drawn.iter().enumerate() {
                if owner[i] == usize::MAX && m == c.material && x >= lo && x <= hi {
                    owner[i] = k;
                }
            }
        }
        for (k, c) in components.iter().enumerate() {
            let (lo, hi) = c.law.limits();
            let (mut mass, mut n) = (0.0, 0);
            for (i, &(x, _)) in drawn.iter().enumerate() {
                if owner[i] == k {
                    mass += x * x * x;
                    n += 1;
                }
            }
            classes.push(GradingClass {
                material: names.get(c.material as usize).cloned().unwrap_or_default(),
                d_min_mm: lo * 1e3,
                d_max_mm: hi * 1e3,
                mass_fraction_requested: c.mass_fraction,
                mass_fraction_drawn: mass / total,
                count: n,
            });
        }
        GradingReport {
            fractions_by: "mass".into(),
            requested_d10_d50_d90_mm: pcts(&|p| requested_mass_percentile(components, p)),
            drawn_d10_d50_d90_mm: pcts(&|p| mass_percentile(&d, p)),
            classes,
        }
    }
}

/// Checks a law's numbers: finite, positive diameters, lo <= d50 <= hi, spread > 0.
pub fn check_law(law: &SizeLaw) -> Result<()> {
    let bad = |what: &str, v: f64, allowed: &str| Err(Error::param(what, v, allowed));
    let (lo, hi) = law.limits();
    if !(lo.is_finite() && lo > 0.0) {
        return bad("d_min_mm", lo * 1e3, "> 0 mm");
    }
    if !(hi.is_finite() && hi >= lo) {
        return bad("d_max_mm", hi * 1e3, ">= d_min_mm");
    }
    match *law {
        SizeLaw::Normal { d50, sd, .. } => {
            if !(d50 > lo && d50 < hi) {
                return bad("d50_mm", d50 * 1e3, "between d_min_mm and d_max_mm");
            }
            if !(sd.is_finite() && sd > 0.0) {
                return bad("spread", sd / d50, "> 0");
            }
        }
        SizeLaw::LogNormal { d50, sigma, .. } => {
            if !(d50 > lo && d50 < hi) {
                return bad("d50_mm", d50 * 1e3, "between d_min_mm and d_max_mm");
            }
            if !(sigma.is_finite() && sigma > 0.0) {
                return bad("spread", sigma, "> 0");
            }
        }
        _ => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_inverts_the_distribution_function() {
        let law = SizeLaw::LogNormal {
            d50: 2.5e-3,
            sigma: 0.2,
            lo: 2e-3,
            hi: 3e-3,
        };
        for u in [0.01, 0.3, 0.5, 0.77, 0.99] {
            assert!((law.cdf(law.quantile(u)) - u).abs() < 1e-9, "{u}");
        }
        assert!((normal_quantile(0.975) - 1.959964).abs() < 1e-6);
    }

    #[test]
    fn counts_follow_the_mass_fractions() {
        let c = |lo: f64, hi: f64, f: f64| Component {
            material: 0,
            law: SizeLaw::Uniform { lo, hi },
            mass_fraction: f,
        };
        let comps = [c(1.0, 1.0, 0.5), c(2.0, 2.0, 0.5)];
        // Equal masses of diameters 1 and 2: 8 small spheres per large one.
        assert_eq!(counts(&comps, 900), vec![800, 100]);
    }
}
