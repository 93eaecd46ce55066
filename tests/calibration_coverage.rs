//! The posterior of `calibrate --params beta,friction` on drops made by grainfall itself.
//!
//! - **Coverage**: committed real drops (tests/data/coverage/: 150 spheres) stand in for the
//!   sweeps, so CI runs the posterior machinery on real h_f without dropping anything. 30
//!   packings, each dropped at one point of a 5 × 5 grid of beta and friction from three
//!   heights (truths.csv; scripts/coverage_truths.sh), are the measured samples: each data
//!   set's measured values are its sample's drops plus a known noise. Each data set's design
//!   is a 3 × 3 grid dropped on two packings of its own (fresh/; scripts/coverage_fresh.sh),
//!   so the 30 are independent; the 68% and 95% regions must cover the truth at their rates
//!   (binomial bounds).
//! - **Narrowing**: on a 5 × 5 table on three packings (results.csv; scripts/coverage_table.sh),
//!   each data set holding its grid point out, the posterior must narrow as heights and the
//!   packing fraction are added.
//! - **Surrogate**: on the demo's 52 drops (docs/calibration/demo/), the surface chosen by
//!   held-back error misses the held-back drops less than the full quadratic did.
//! - **Plain grids**: how many drops a plain beta × friction × packings grid needs for the
//!   sequential design's accuracy at the demo's size, in a forward model made from the demo's
//!   drops.

use crate::common;

use grainfall::analysis::posterior::{
    posterior, runs_from_sweep, Observable, Posterior, Prior, Run, Scale, Target,
};
use grainfall::io::results::read_results;
use grainfall::io::sweep::SweepFile;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::Path;

const DIR: &str = "tests/data/coverage";
const FRESH: &str = "tests/data/coverage/fresh";
/// The table's grid: beta (factors of 2) and friction.
const BETAS: [f64; 5] = [0.0005, 0.001, 0.002, 0.004, 0.008];
const FRICTIONS: [f64; 5] = [0.1, 0.2, 0.3, 0.4, 0.5];
/// The table's drop heights, mm.
const HEIGHTS: [f64; 3] = [15.0, 40.0, 80.0];
/// The known measurement noise: SD of h_f, mm, and of the packing fraction.
const NOISE_MM: f64 = 0.2;
const NOISE_PF: f64 = 0.002;
/// The table's packings (seeds 1, 2, 3 are replicates 1, 2, 3).
const REPLICATES: usize = 3;

/// The prior box: the table's grid (beta 0.0005 … 0.008 by factors of 2, friction 0.1 … 0.5
/// by 0.1) sits at the centres of a 5 × 5 division of it, so its points are an even sample of
/// the prior, the setting in which a credible region's coverage is its credibility.
fn priors() -> Vec<Prior> {
    vec![
        Prior {
            name: "beta".into(),
            lo: 0.0005 / 2f64.sqrt(),
            hi: 0.008 * 2f64.sqrt(),
            scale: Scale::Log,
        },
        Prior {
            name: "friction".into(),
            lo: 0.05,
            hi: 0.55,
            scale: Scale::Linear,
        },
    ]
}

/// Every drop of the table with its replicate number.
fn table() -> Vec<(usize, Run)> {
    let sweep = SweepFile::from_file(&Path::new(DIR).join("sweep.toml")).unwrap();
    let rows = read_results(&Path::new(DIR).join("results.csv")).unwrap();
    assert_eq!(
        rows.len(),
        25 * HEIGHTS.len() * REPLICATES,
        "the table is incomplete"
    );
    let runs = runs_from_sweep(&priors(), &sweep, &rows).unwrap();
    assert_eq!(runs.len(), rows.len());
    rows.iter().map(|r| r.replicate).zip(runs).collect()
}

fn gauss(rng: &mut Xoshiro256PlusPlus) -> f64 {
    // Box-Muller.
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn same_point(a: &[f64], b: &[f64]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() <= 1e-12 * x.abs())
}

/// SD between packings of `obs` at `h0` over the design points, pooled (n − 1 weights).
fn pooled_sd(design: &[Run], obs: Observable, h0: f64) -> f64 {
    let mut points: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
    for r in design.iter().filter(|r| r.h0_mm == h0) {
        let v = match obs {
            Observable::PackingFraction => r.packing_fraction,
            _ => r.h_f_mm,
        };
        match points.iter_mut().find(|p| same_point(&p.0, &r.params)) {
            Some(p) => p.1.push(v),
            None => points.push((r.params.clone(), vec![v])),
        }
    }
    let (mut ss, mut dof) = (0.0, 0usize);
    for (_, v) in &points {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        ss += v.iter().map(|x| (x - m).powi(2)).sum::<f64>();
        dof += v.len() - 1;
    }
    (ss / dof as f64).sqrt()
}

/// One measured sample's drops: (h0_mm, h_f_mm, packing fraction) per height.
type Drops = Vec<(f64, f64, f64)>;

/// The measured samples: packing k (0 … 29, seed 4 + k) dropped at grid point 7 k mod 25
/// (0-based) from each height (tests/data/coverage/truths.csv), as (point, h0_mm, h_f_mm,
/// packing fraction) per packing.
fn truths() -> Vec<(usize, Drops)> {
    let rows = read_results(&Path::new(DIR).join("truths.csv")).unwrap();
    assert_eq!(rows.len(), 30 * HEIGHTS.len(), "the truths are incomplete");
    (0..30)
        .map(|k| {
            let point = 7 * k % 25;
            let drops: Drops = rows
                .iter()
                .filter(|r| r.test.starts_with(&format!("R{k}P")))
                .map(|r| {
                    assert_eq!(r.beta, BETAS[point / 5], "{}", r.test);
                    (r.h0_mm, r.h_f_mm, r.packing_fraction)
                })
                .collect();
            assert_eq!(drops.len(), HEIGHTS.len());
            (point, drops)
        })
        .collect()
}

/// One synthetic data set.
struct DataSet {
    truth: Vec<f64>,
    /// The other grid points' drops on the table's three packings.
    design: Vec<Run>,
    /// Measured h_f at each of [`HEIGHTS`], then the packing fraction at 40 mm.
    targets: Vec<Target>,
}

/// Every data set: the k-th measured sample (a packing of its own) at its grid point plus
/// noise from its own seed, against the design `design_of(k, truth)`. The measured sample is
/// one packing, as a user's is: its SD is the noise and the scatter between packings
/// (estimated from the design's replicates) combined, as docs/calibration/demo/measured.csv's
/// is.
fn data_sets_with(design_of: impl Fn(usize, &[f64]) -> Vec<Run>) -> Vec<DataSet> {
    truths()
        .into_iter()
        .enumerate()
        .map(|(k, (point, drops))| {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(2900 + k as u64);
            let truth = vec![BETAS[point / 5], FRICTIONS[point % 5]];
            let design = design_of(k, &truth);
            let at = |h0: f64| *drops.iter().find(|d| d.0 == h0).unwrap();
            let mut targets: Vec<Target> = HEIGHTS
                .iter()
                .map(|&h0| Target {
                    observable: Observable::HF,
                    material: "aluminium".into(),
                    h0_mm: h0,
                    value: at(h0).1 + NOISE_MM * gauss(&mut rng),
                    sd: NOISE_MM.hypot(pooled_sd(&design, Observable::HF, h0)),
                })
                .collect();
            targets.push(Target {
                observable: Observable::PackingFraction,
                material: "aluminium".into(),
                h0_mm: 40.0,
                value: at(40.0).2 + NOISE_PF * gauss(&mut rng),
                sd: NOISE_PF.hypot(pooled_sd(&design, Observable::PackingFraction, 40.0)),
            });
            DataSet {
                truth,
                design,
                targets,
            }
        })
        .collect()
}

/// The data sets on the table: each holds its grid point out and takes the other 24 points'
/// drops on the table's three packings, so all 30 share those packings.
fn data_sets() -> Vec<DataSet> {
    let table = table();
    data_sets_with(|_, truth| {
        table
            .iter()
            .filter(|(_, r)| !same_point(&r.params, truth))
            .map(|(_, r)| r.clone())
            .collect()
    })
}

/// The fresh designs (tests/data/coverage/fresh/: a 3 × 3 grid, beta 0.0005, 0.002, 0.008 by
/// friction 0.1, 0.3, 0.5, from the three heights on 60 packings; scripts/coverage_fresh.sh):
/// data set k takes the drops of replicates 2k + 1 and 2k + 2, two packings no other data set
/// uses, so the 30 data sets are independent draws.
fn fresh_data_sets() -> Vec<DataSet> {
    let sweep = SweepFile::from_file(&Path::new(FRESH).join("sweep.toml")).unwrap();
    let rows = read_results(&Path::new(FRESH).join("results.csv")).unwrap();
    assert_eq!(
        rows.len(),
        9 * HEIGHTS.len() * 60,
        "the fresh designs are incomplete"
    );
    let runs = runs_from_sweep(&priors(), &sweep, &rows).unwrap();
    assert_eq!(runs.len(), rows.len());
    data_sets_with(|k, _| {
        runs.iter()
            .filter(|r| r.packing == 2 * k + 1 || r.packing == 2 * k + 2)
            .cloned()
            .collect()
    })
}

fn solve(set: &DataSet, targets: &[Target]) -> Posterior {
    posterior(&priors(), targets, &set.design).unwrap()
}

/// The 68% and 95% regions over 30 independent data sets, each measured on a packing of its
/// own and calibrated on a design of two packings of its own (the fresh designs), hold the
/// truth at their rates: within two-sided 99% binomial bounds. On the table's design, which all
/// 30 share, the count is conditional on its three packings and missed the 68% bound (12 of
/// 30; docs/validation.md, "Coverage on real drops").
#[test]
fn on_real_drops_with_designs_of_their_own_the_credible_regions_cover_the_truth_at_their_rates() {
    let sets = fresh_data_sets();
    let n = sets.len();
    let (mut hits68, mut hits95) = (0, 0);
    let mut sd_unit = [0.0; 2];
    let mut z2 = Vec::new();
    let mut marginal68 = [0usize; 2];
    let mut ellipse68 = 0usize;
    for set in &sets {
        let post = solve(set, &set.targets);
        hits68 += post.region_contains(&set.truth, 0.6827) as usize;
        hits95 += post.region_contains(&set.truth, 0.95) as usize;
        for (h, (m, t)) in marginal68
            .iter_mut()
            .zip(post.marginals.iter().zip(&set.truth))
        {
            *h += (m.ci68[0] <= *t && *t <= m.ci68[1]) as usize;
        }
        // The ellipse of the posterior's mean and covariance (in the box's units) of the same
        // credibility: where the region and the ellipse disagree, the posterior's shape (bent
        // or with two modes), not its spread, is what misses.
        let z: Vec<f64> = priors()
            .iter()
            .zip(&set.truth)
            .zip(&post.unit_mean_sd)
            .map(|((p, &x), &(m, sd))| (p.to_unit(x) - m) / sd)
            .collect();
        let r = post.correlation[0][1];
        let d2 = (z[0] * z[0] - 2.0 * r * z[0] * z[1] + z[1] * z[1]) / (1.0 - r * r);
        // chi² with two degrees of freedom: -2 ln(1 - level).
        ellipse68 += (d2 <= -2.0 * (1.0f64 - 0.6827).ln()) as usize;
        for (s, m) in sd_unit.iter_mut().zip(&post.unit_mean_sd) {
            *s += m.1 / n as f64;
        }
        // The truth's distance from the posterior mean in posterior SDs, per parameter, for the
        // log: a calibrated posterior gives a mean square near 1.
        z2.push(
            post.marginals
                .iter()
                .zip(&set.truth)
                .map(|(m, t)| ((t - m.mean) / m.sd).powi(2))
                .collect::<Vec<f64>>(),
        );
    }
    let ms = [0, 1].map(|p| z2.iter().map(|z| z[p]).sum::<f64>() / n as f64);
    let (lo68, hi68) = common::bounds99(n, 0.6827);
    let (lo95, hi95) = common::bounds99(n, 0.95);
    eprintln!(
        "{n} data sets: 68% region {hits68} (bounds {lo68}..={hi68}), 95% region {hits95} (bounds {lo95}..={hi95}); each parameter's 68% interval: beta {}, friction {}; the 68% ellipse of the posterior's mean and covariance: {ellipse68}; mean posterior SD in the box's units: beta {:.3}, friction {:.3}; mean square of (truth - mean) / SD: beta {:.2}, friction {:.2}",
        marginal68[0], marginal68[1], sd_unit[0], sd_unit[1], ms[0], ms[1]
    );
    assert!(
        (lo68..=hi68).contains(&hits68),
        "the 68% region held the truth in {hits68} of {n} (allowed {lo68}..={hi68})"
    );
    assert!(
        (lo95..=hi95).contains(&hits95),
        "the 95% region held the truth in {hits95} of {n} (allowed {lo95}..={hi95})"
    );
}

#[test]
fn on_real_drops_the_posterior_narrows_as_measurements_are_added() {
    let sets = data_sets();
    let n = sets.len() as f64;
    // One height (40 mm), then 80 mm, then 15 mm, then the packing fraction at 40 mm.
    let picks: [&[usize]; 4] = [&[1], &[1, 2], &[0, 1, 2], &[0, 1, 2, 3]];
    let mut sds = Vec::new();
    let mut areas = Vec::new();
    for pick in picks {
        let mut sd = [0.0; 2];
        let mut area = 0.0;
        for set in &sets {
            let t: Vec<Target> = pick.iter().map(|&i| set.targets[i].clone()).collect();
            let post = solve(set, &t);
            for (s, m) in sd.iter_mut().zip(&post.unit_mean_sd) {
                *s += m.1 / n;
            }
            area += post.region_fraction(0.6827) / n;
        }
        sds.push(sd);
        areas.push(area);
    }
    eprintln!(
        "mean posterior SD (box units) [beta, friction]: {sds:.3?}; mean 68% area: {areas:.3?}"
    );
    // The joint 68% region shrinks with every measurement added; each parameter's SD falls
    // from one height to all four measurements (an added height may leave one parameter's SD
    // where it was: 15 mm tells little about beta, which barely moves h_f from that low).
    for k in 1..picks.len() {
        assert!(areas[k] < areas[k - 1], "68% areas {areas:?}");
    }
    for p in 0..2 {
        assert!(sds[3][p] < sds[0][p], "SDs {sds:?}");
        for k in 1..picks.len() {
            assert!(sds[k][p] <= sds[k - 1][p] * 1.01, "SDs {sds:?}");
        }
    }
}

/// A calibration's priors, targets and drops from its folder's `calibration-state.json` and
/// the results of its sweep (`results`; case `<prefix><k><letter>[.rN]` is the k-th design
/// point, 1-based, as the sweep numbers betas), as `calibrate --params` reads them.
fn calibration(dir: &Path, results: &str) -> (Vec<Prior>, Vec<Target>, Vec<Run>) {
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("calibration-state.json")).unwrap())
            .unwrap();
    let priors: Vec<Prior> = serde_json::from_value(state["priors"].clone()).unwrap();
    let targets: Vec<Target> = serde_json::from_value(state["targets"].clone()).unwrap();
    let points: Vec<Vec<f64>> = serde_json::from_value(state["design"]["points"].clone()).unwrap();
    let rows = read_results(&dir.join(results)).unwrap();
    let runs: Vec<Run> = rows
        .iter()
        .map(|r| {
            let name = r.test.split_once(".r").map_or(r.test.as_str(), |(n, _)| n);
            let k: usize = name[2..]
                .trim_end_matches(char::is_alphabetic)
                .parse()
                .unwrap();
            assert_eq!(points[k - 1][0], r.beta, "{}", r.test);
            Run::from_row(points[k - 1].clone(), r)
        })
        .collect();
    (priors, targets, runs)
}

/// The demo's calibration drops (docs/calibration/demo/: 1500 spheres, 13 design points × 100
/// and 225 mm × 2 packings) with its targets.
fn demo() -> (Vec<Prior>, Vec<Target>, Vec<Run>) {
    let d = calibration(Path::new("docs/calibration/demo"), "design-results.csv");
    assert_eq!(d.2.len(), 52);
    d
}

#[test]
fn on_the_demo_drops_the_surrogate_misses_held_back_drops_less_than_the_quadratic_did() {
    let (priors, targets, runs) = demo();
    let post = posterior(&priors, &targets, &runs).unwrap();
    for c in &post.surrogates {
        eprintln!(
            "{} at {} mm: {} terms, leave-one-out RMS {:.4}, model SD {:.4}, scatter {:.4}",
            c.observable.name(),
            c.h0_mm,
            c.terms,
            c.loo_rms,
            c.model_sd,
            c.sim_sd.unwrap_or(f64::NAN)
        );
    }
    for (p, m) in priors.iter().zip(&post.marginals) {
        eprintln!(
            "{}: {:.5} ± {:.5} (68% {:.5} … {:.5}, 95% {:.5} … {:.5})",
            p.name, m.mean, m.sd, m.ci68[0], m.ci68[1], m.ci95[0], m.ci95[1]
        );
    }
    eprintln!(
        "correlation {:.3?}; notes {:?}",
        post.correlation, post.notes
    );
    // The full quadratic (6 terms) missed the held-back h_f at 225 mm by 1.15 mm RMS (its
    // leave-one-out residuals, calibration-state.json); the plane misses them by 0.62 mm, of
    // which the scatter between packings (0.50 mm, SD/sqrt(2) per point) explains most. A
    // surrogate chosen by held-back error must be the better of the two: below the midpoint.
    let c = post
        .surrogates
        .iter()
        .find(|c| c.observable == Observable::HF && c.h0_mm == 225.0)
        .unwrap();
    assert!(
        c.loo_rms < 0.9,
        "leave-one-out RMS {} mm at 225 mm",
        c.loo_rms
    );
    // It must not lose elsewhere: at 100 mm the quadratic is the better (0.69 mm against 0.96).
    let c = post
        .surrogates
        .iter()
        .find(|c| c.observable == Observable::HF && c.h0_mm == 100.0)
        .unwrap();
    assert!(
        c.loo_rms < 0.7,
        "leave-one-out RMS {} mm at 100 mm",
        c.loo_rms
    );
    // The truth (beta 0.003, friction 0.25) stays inside the joint 95% region.
    assert!(post.region_contains(&[0.003, 0.25], 0.95));
}

/// A response surface fitted to design-point means by least squares weighted by their runs:
/// the plane (3 terms) or the full quadratic (6) in the unit box, centred at 0.5, as the
/// posterior's surrogate.
struct Fitted {
    coef: Vec<f64>,
}

fn basis(u: &[f64], terms: usize) -> Vec<f64> {
    let (x, y) = (u[0] - 0.5, u[1] - 0.5);
    let mut f = vec![1.0, x, y];
    if terms == 6 {
        f.extend([x * x, x * y, y * y]);
    }
    f
}

impl Fitted {
    fn fit(points: &[(Vec<f64>, f64, f64)], terms: usize) -> Fitted {
        // Normal equations, solved by Gaussian elimination with partial pivoting.
        let n = terms;
        let mut a = vec![vec![0.0; n + 1]; n];
        for (u, y, w) in points {
            let f = basis(u, n);
            for i in 0..n {
                for j in 0..n {
                    a[i][j] += w * f[i] * f[j];
                }
                a[i][n] += w * f[i] * y;
            }
        }
        for c in 0..n {
            let p = (c..n)
                .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
                .unwrap();
            a.swap(c, p);
            let pivot = a[c].clone();
            for (r, row) in a.iter_mut().enumerate() {
                if r != c {
                    let k = row[c] / pivot[c];
                    for (x, p) in row[c..].iter_mut().zip(&pivot[c..]) {
                        *x -= k * p;
                    }
                }
            }
        }
        Fitted {
            coef: (0..n).map(|i| a[i][n] / a[i][i]).collect(),
        }
    }

    fn at(&self, u: &[f64]) -> f64 {
        basis(u, self.coef.len())
            .iter()
            .zip(&self.coef)
            .map(|(a, b)| a * b)
            .sum()
    }
}

/// The demo's drops turned into a forward model: per target the surrogate the posterior
/// fits to them, plus the scatter between packings it measured there, half of its variance an
/// offset per packing shared by every design point (one prepared sample is dropped at every
/// point) and half each drop's own. `runs(points, world)` drops every point from two packings
/// at both heights, as the demo's sweep does.
struct DemoWorld {
    priors: Vec<Prior>,
    targets: Vec<Target>,
    surfaces: Vec<Fitted>,
    scatter: Vec<f64>,
}

impl DemoWorld {
    fn new() -> DemoWorld {
        let (priors, targets, runs) = demo();
        let post = posterior(&priors, &targets, &runs).unwrap();
        let mut surfaces = Vec::new();
        let mut scatter = Vec::new();
        for (t, c) in targets.iter().zip(&post.surrogates) {
            let mut means: Vec<(Vec<f64>, f64, f64)> = Vec::new();
            for r in runs.iter().filter(|r| r.h0_mm == t.h0_mm) {
                let v = match t.observable {
                    Observable::PackingFraction => r.packing_fraction,
                    _ => r.h_f_mm,
                };
                let u: Vec<f64> = priors
                    .iter()
                    .zip(&r.params)
                    .map(|(p, &x)| p.to_unit(x))
                    .collect();
                match means.iter_mut().find(|m| same_point(&m.0, &u)) {
                    Some(m) => {
                        m.1 = (m.1 * m.2 + v) / (m.2 + 1.0);
                        m.2 += 1.0;
                    }
                    None => means.push((u, v, 1.0)),
                }
            }
            surfaces.push(Fitted::fit(&means, c.terms));
            scatter.push(c.sim_sd.unwrap());
        }
        DemoWorld {
            priors,
            targets,
            surfaces,
            scatter,
        }
    }

    fn runs(
        &self,
        points: &[Vec<f64>],
        rng: &mut Xoshiro256PlusPlus,
        shared: &[[f64; 2]],
    ) -> Vec<Run> {
        let mut out = Vec::new();
        for p in points {
            let u: Vec<f64> = self
                .priors
                .iter()
                .zip(p)
                .map(|(pr, &x)| pr.to_unit(x))
                .collect();
            for packing in [0, 1] {
                for h0 in [100.0, 225.0] {
                    let mut run = Run {
                        params: p.clone(),
                        material: "aluminium".into(),
                        h0_mm: h0,
                        h_f_mm: f64::NAN,
                        h_f_surface_mm: f64::NAN,
                        packing_fraction: f64::NAN,
                        packing: packing + 1,
                    };
                    for (j, t) in self
                        .targets
                        .iter()
                        .enumerate()
                        .filter(|(_, t)| t.h0_mm == h0)
                    {
                        let v = self.surfaces[j].at(&u)
                            + shared[j][packing]
                            + self.scatter[j] / 2f64.sqrt() * gauss(rng);
                        match t.observable {
                            Observable::PackingFraction => run.packing_fraction = v,
                            _ => run.h_f_mm = v,
                        }
                    }
                    out.push(run);
                }
            }
        }
        out
    }
}

/// How a design did over the emulated worlds: mean posterior SD and RMS error of the
/// posterior mean against the truth per parameter (beta, friction), how often the 68% region
/// held the truth, and the drops.
#[derive(Default, Clone)]
struct Score {
    sd: [f64; 2],
    err2: [f64; 2],
    hits: usize,
    drops: usize,
    n: usize,
}

impl Score {
    fn add(&mut self, mean: [f64; 2], sd: [f64; 2], hit: bool, drops: usize, truth: [f64; 2]) {
        for p in 0..2 {
            self.sd[p] += sd[p];
            self.err2[p] += (mean[p] - truth[p]).powi(2);
        }
        self.hits += hit as usize;
        self.drops = drops;
        self.n += 1;
    }

    fn sd(&self) -> [f64; 2] {
        self.sd.map(|s| s / self.n as f64)
    }

    fn rms(&self) -> [f64; 2] {
        self.err2.map(|e| (e / self.n as f64).sqrt())
    }

    fn show(&self) -> String {
        let (sd, rms) = (self.sd(), self.rms());
        format!(
            "{} drops: SD beta {:.5}, friction {:.4}; RMS error beta {:.5}, friction {:.4}; 68% region held the truth {}/{}",
            self.drops, sd[0], sd[1], rms[0], rms[1], self.hits, self.n
        )
    }
}

#[test]
fn at_the_demos_size_a_plain_grid_of_the_same_accuracy() {
    use grainfall::analysis::posterior::{sequential, SeqState, SequentialOptions};
    let world = DemoWorld::new();
    let truth = [0.003, 0.25];
    let u_truth: Vec<f64> = world
        .priors
        .iter()
        .zip(truth)
        .map(|(p, x)| p.to_unit(x))
        .collect();
    let worlds = 12;
    let ks = [2usize, 3, 4, 6, 8];
    let mut seq = Score::default();
    // Per plain grid kb × kf: analysed by the posterior (its surrogate), and by the grid's own
    // points alone (each point weighted by the likelihood of its simulated means, no surface
    // between them: the plain grid of the paper's fit by eye).
    let mut grids: Vec<(usize, usize, Score, Score)> = Vec::new();
    for &kb in &ks {
        for &kf in &ks {
            grids.push((kb, kf, Score::default(), Score::default()));
        }
    }
    for w in 0..worlds {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5200 + w);
        // Three packings: two for every design's drops, the third the measured sample's.
        let shared: Vec<[f64; 3]> = world
            .scatter
            .iter()
            .map(|s| [0; 3].map(|_| s / 2f64.sqrt() * gauss(&mut rng)))
            .collect();
        let two: Vec<[f64; 2]> = shared.iter().map(|s| [s[0], s[1]]).collect();
        // The measured values: the truth's drop on the third packing plus the measurement's
        // own noise (its SD minus the scatter it was given for, as the demo's measured.csv).
        let targets: Vec<Target> = world
            .targets
            .iter()
            .enumerate()
            .map(|(j, t)| {
                let noise = (t.sd.powi(2) - world.scatter[j].powi(2) / 2.0)
                    .max(0.0)
                    .sqrt();
                Target {
                    value: world.surfaces[j].at(&u_truth)
                        + shared[j][2]
                        + world.scatter[j] / 2f64.sqrt() * gauss(&mut rng)
                        + noise * gauss(&mut rng),
                    ..t.clone()
                }
            })
            .collect();
        let score = |s: &mut Score, post: &Posterior| {
            let mean = [post.marginals[0].mean, post.marginals[1].mean];
            let sd = [post.marginals[0].sd, post.marginals[1].sd];
            s.add(
                mean,
                sd,
                post.region_contains(&truth, 0.6827),
                post.drops,
                truth,
            );
        };
        let mut done: Vec<Run> = Vec::new();
        let mut state = SeqState::default();
        let opts = SequentialOptions::for_parameters(2, 52, 4);
        let (post, _) = sequential(
            &world.priors,
            &targets,
            opts,
            &mut state,
            &mut |points| {
                let have = done.len() / 4;
                let new = world.runs(&points[have..], &mut rng, &two);
                done.extend(new);
                Ok(done.clone())
            },
            &mut |_| Ok(()),
        )
        .unwrap();
        score(&mut seq, &post);
        for (kb, kf, surf, nodes) in grids.iter_mut() {
            let points: Vec<Vec<f64>> = (0..*kb)
                .flat_map(|i| (0..*kf).map(move |j| (i, j)))
                .map(|(i, j)| {
                    vec![
                        world.priors[0].from_unit((i as f64 + 0.5) / *kb as f64),
                        world.priors[1].from_unit((j as f64 + 0.5) / *kf as f64),
                    ]
                })
                .collect();
            let runs = world.runs(&points, &mut rng, &two);
            let post = posterior(&world.priors, &targets, &runs).unwrap();
            score(surf, &post);
            // The points' own weights (posterior.json's samples).
            let (mut m, mut m2) = ([0.0; 2], [0.0; 2]);
            for (v, wt) in &post.samples {
                for p in 0..2 {
                    m[p] += wt * v[p];
                    m2[p] += wt * v[p] * v[p];
                }
            }
            let sd = [0, 1].map(|p| (m2[p] - m[p] * m[p]).max(0.0).sqrt());
            nodes.add(m, sd, false, post.drops, truth);
        }
    }
    eprintln!("sequential (budget 52): {}", seq.show());
    let (sd_seq, rms_seq) = (seq.sd(), seq.rms());
    let mut narrow: Option<(usize, String)> = None;
    let mut accurate: Option<(usize, String)> = None;
    let mut accurate_nodes: Option<(usize, String)> = None;
    let keep = |best: &mut Option<(usize, String)>, ok: bool, drops: usize, name: String| {
        if ok && best.as_ref().is_none_or(|b| drops < b.0) {
            *best = Some((drops, name));
        }
    };
    for (kb, kf, surf, nodes) in &grids {
        eprintln!("plain {kb} × {kf}, surrogate: {}", surf.show());
        let (sd, rms) = (nodes.sd(), nodes.rms());
        eprintln!(
            "plain {kb} × {kf}, points alone: {} drops: SD beta {:.5}, friction {:.4}; RMS error beta {:.5}, friction {:.4}",
            nodes.drops, sd[0], sd[1], rms[0], rms[1]
        );
        let (sd, rms) = (surf.sd(), surf.rms());
        let name = format!("{kb} × {kf}");
        keep(
            &mut narrow,
            sd[0] <= sd_seq[0] && sd[1] <= sd_seq[1],
            surf.drops,
            name.clone(),
        );
        keep(
            &mut accurate,
            rms[0] <= rms_seq[0] && rms[1] <= rms_seq[1],
            surf.drops,
            name.clone(),
        );
        let rms = nodes.rms();
        keep(
            &mut accurate_nodes,
            rms[0] <= rms_seq[0] && rms[1] <= rms_seq[1],
            nodes.drops,
            name,
        );
    }
    // The emulation stands for the demo only if its sequential design ends about as wide as
    // the real one did (beta 0.00098, friction 0.079 from the same drops): within 25%, room
    // for what it guesses (the split of the scatter into shared and own parts) and for what
    // it leaves out (the real responses are not exactly the fitted surfaces).
    let (priors, targets, runs) = demo();
    let real = posterior(&priors, &targets, &runs).unwrap();
    for p in 0..2 {
        let ratio = sd_seq[p] / real.marginals[p].sd;
        assert!(
            (ratio - 1.0).abs() < 0.25,
            "{}: emulated SD {} against the real {}",
            priors[p].name,
            sd_seq[p],
            real.marginals[p].sd
        );
    }
    eprintln!("smallest plain grid with the sequential design's SD (same posterior): {narrow:?}");
    eprintln!("smallest plain grid with its RMS error (same posterior): {accurate:?}");
    eprintln!("smallest plain grid with its RMS error (points alone): {accurate_nodes:?}");
}
