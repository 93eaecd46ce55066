//! The posterior of a calibration of several parameters (`calibrate --params`), checked against
//! a known, cheap forward model in place of the drops: the coverage of its credible region over
//! many synthetic data sets, its narrowing as measurements are added, the one-parameter case
//! against the one-beta calibration, and bad input. The drops themselves are checked end to
//! end in tests/calibration_posterior_cli.rs.

use crate::common;

use grainfall::analysis::calibrate::calibrate;
use grainfall::analysis::posterior::{
    posterior, sequential, Observable, Prior, Run, Scale, SeqState, SequentialOptions, Target,
};
use grainfall::io::results::Measured;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A made-up h_f(beta, friction, h0) (mm) with the trends of the drops: rising with log beta
/// (less so for high drops, and curved), falling with friction (more so for high drops), so
/// that several heights tell the two apart; and a packing fraction that falls with friction.
fn model(beta: f64, mu: f64, h0: f64, obs: Observable) -> f64 {
    let x = (beta / 0.002).ln();
    match obs {
        Observable::PackingFraction => 0.60 - 0.05 * (mu - 0.3) + 0.002 * x,
        _ => 40.0 + (1.2 - h0 / 500.0) * x - 0.1 * x * x - (2.0 + h0 / 100.0) * (mu - 0.3),
    }
}

fn priors() -> Vec<Prior> {
    vec![
        Prior {
            name: "beta".into(),
            lo: 0.0005,
            hi: 0.01,
            scale: Scale::Log,
        },
        Prior {
            name: "friction".into(),
            lo: 0.1,
            hi: 0.5,
            scale: Scale::Linear,
        },
    ]
}

const HEIGHTS: [f64; 3] = [100.0, 225.0, 600.0];
/// Measurement SD of h_f, mm, and of the packing fraction.
const SD_MM: f64 = 0.3;
const SD_PF: f64 = 0.003;
/// Scatter between packings: an offset per packing and height shared by every design point
/// (the same prepared sample is dropped at every point), and a part of its own per drop.
const SHARED_MM: f64 = 0.15;
const OWN_MM: f64 = 0.1;
const REPLICATES: usize = 2;

fn gauss(rng: &mut Xoshiro256PlusPlus) -> f64 {
    // Box-Muller.
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Synthetic measurements at `truth` for `heights` (and the packing fraction at 225 mm when
/// `packing`), with noise of the stated SDs drawn from `rng`.
fn measure(
    truth: [f64; 2],
    heights: &[f64],
    packing: bool,
    rng: &mut Xoshiro256PlusPlus,
) -> Vec<Target> {
    let mut t: Vec<Target> = heights
        .iter()
        .map(|&h| Target {
            observable: Observable::HF,
            material: "aluminium".into(),
            h0_mm: h,
            value: model(truth[0], truth[1], h, Observable::HF) + SD_MM * gauss(rng),
            sd: SD_MM,
        })
        .collect();
    if packing {
        t.push(Target {
            observable: Observable::PackingFraction,
            material: "aluminium".into(),
            h0_mm: 225.0,
            value: model(truth[0], truth[1], 225.0, Observable::PackingFraction)
                + SD_PF * gauss(rng),
            sd: SD_PF,
        });
    }
    t
}

/// The forward model standing in for the sweep: every design point dropped at every height
/// from each of the replicate packings.
struct Forward {
    shared: Vec<Vec<f64>>,
    rng: Xoshiro256PlusPlus,
    cache: Vec<Run>,
}

impl Forward {
    fn new(seed: u64) -> Forward {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let shared = (0..REPLICATES)
            .map(|_| {
                HEIGHTS
                    .iter()
                    .map(|_| SHARED_MM * gauss(&mut rng))
                    .collect()
            })
            .collect();
        Forward {
            shared,
            rng,
            cache: Vec::new(),
        }
    }

    fn runs(&mut self, points: &[Vec<f64>]) -> Vec<Run> {
        let done = self.cache.len() / (REPLICATES * HEIGHTS.len());
        for p in &points[done..] {
            for r in 0..REPLICATES {
                for (k, &h) in HEIGHTS.iter().enumerate() {
                    let noise = self.shared[r][k] + OWN_MM * gauss(&mut self.rng);
                    self.cache.push(Run {
                        params: p.clone(),
                        material: "aluminium".into(),
                        h0_mm: h,
                        h_f_mm: model(p[0], p[1], h, Observable::HF) + noise,
                        h_f_surface_mm: f64::NAN,
                        packing_fraction: model(p[0], p[1], h, Observable::PackingFraction)
                            + 0.5 * SD_PF * gauss(&mut self.rng),
                        packing: r + 1,
                    });
                }
            }
        }
        self.cache.clone()
    }
}

#[test]
fn the_68_percent_region_covers_the_truth_at_the_rate_it_claims() {
    let sets = 100;
    let mut hits = 0;
    let mut hits95 = 0;
    let mut drops = Vec::new();
    for s in 0..sets {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1000 + s as u64);
        // A truth drawn from the prior (log-uniform beta, uniform friction): the setting in
        // which a credible region's coverage is its credibility.
        let pr = priors();
        let truth = [
            pr[0].from_unit(rng.random::<f64>()),
            pr[1].from_unit(rng.random::<f64>()),
        ];
        let targets = measure(truth, &HEIGHTS, true, &mut rng);
        let mut fwd = Forward::new(5000 + s as u64);
        let opts = SequentialOptions::for_parameters(2, 40 * 6, REPLICATES * HEIGHTS.len());
        let mut state = SeqState::default();
        let (post, _) = sequential(
            &pr,
            &targets,
            opts,
            &mut state,
            &mut |p| Ok(fwd.runs(p)),
            &mut |_| Ok(()),
        )
        .unwrap();
        hits += post.region_contains(&truth, 0.6827) as usize;
        hits95 += post.region_contains(&truth, 0.95) as usize;
        drops.push(post.drops);
    }
    // Two-sided 99% binomial bounds on the count for a true rate of 68.27% (and 95%): a
    // correct posterior fails this by chance once in a hundred sets of seeds (the seeds are
    // fixed, so the test is deterministic).
    let bounds = |p: f64| common::bounds99(sets, p);
    let (lo, hi) = bounds(0.6827);
    eprintln!(
        "68% region: {hits}/{sets} (bounds {lo}..={hi}); 95%: {hits95}/{sets} {:?}; drops {:?}",
        bounds(0.95),
        drops
    );
    assert!(
        (lo..=hi).contains(&hits),
        "68% region covered the truth in {hits}/{sets} (allowed {lo}..={hi})"
    );
    let (lo, hi) = bounds(0.95);
    assert!(
        (lo..=hi).contains(&hits95),
        "95% region covered the truth in {hits95}/{sets} (allowed {lo}..={hi})"
    );
}

/// Area of the 68% region, as a fraction of the prior box.
fn area68(post: &grainfall::analysis::posterior::Posterior) -> f64 {
    post.region_fraction(0.6827)
}

#[test]
fn the_posterior_narrows_as_measurements_are_added_and_names_a_ridge() {
    let truth = [0.003, 0.25];
    let mut fwd = Forward::new(7);
    // One design of 30 points over the box, the same for every set of measurements.
    let points: Vec<Vec<f64>> = (0..30)
        .map(|k| {
            let u = grainfall::analysis::posterior::halton_point(k, 2);
            priors()
                .iter()
                .zip(u)
                .map(|(p, u)| p.from_unit(u))
                .collect()
        })
        .collect();
    let runs = fwd.runs(&points);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let all = measure(truth, &HEIGHTS, true, &mut rng);
    let sets: [&[usize]; 4] = [&[1], &[1, 2], &[0, 1, 2], &[0, 1, 2, 3]];
    let mut areas = Vec::new();
    for (k, pick) in sets.iter().enumerate() {
        let t: Vec<Target> = pick.iter().map(|&i| all[i].clone()).collect();
        let post = posterior(&priors(), &t, &runs).unwrap();
        areas.push(area68(&post));
        assert!(
            post.region_contains(&truth, 0.95),
            "set {k}: {:?}",
            post.marginals
        );
    }
    eprintln!("68% areas: {areas:?}");
    // One height measured precisely: h_f rises with beta and falls with friction, so the
    // single number fixes only a combination of the two: the posterior is a ridge, and the
    // notes say so; with three heights they are told apart.
    let mut one = all[1].clone();
    one.sd = 0.05;
    one.value = model(truth[0], truth[1], one.h0_mm, Observable::HF);
    let ridge = |t: &[Target]| {
        let post = posterior(&priors(), t, &runs).unwrap();
        eprintln!("{:?} {:?}", post.correlation, post.notes);
        post.notes
            .iter()
            .any(|n| n.contains("cannot tell beta and friction apart"))
    };
    assert!(ridge(&[one]));
    assert!(!ridge(&all));
    for w in areas.windows(2) {
        assert!(w[1] < w[0], "{areas:?}");
    }
}

/// The smooth h_f(beta, h0) of tests/calibration.rs.
fn h_f1(beta: f64, h0: f64) -> f64 {
    let x = (beta / 0.0005).ln();
    160.0 + (3.0 - h0 / 500.0) * x - 0.2 * x * x + 0.002 * h0
}

#[test]
fn one_parameter_reproduces_the_one_beta_interval() {
    let betas = [0.0005, 0.001, 0.002, 0.003, 0.005];
    let heights = [100.0, 225.0, 1000.0];
    let mut rows = Vec::new();
    let mut runs = Vec::new();
    for &b in &betas {
        for &h in &heights {
            rows.push(common::synthetic_row("aluminium", b, h, h_f1(b, h)));
            runs.push(Run {
                params: vec![b],
                material: "aluminium".into(),
                h0_mm: h,
                h_f_mm: h_f1(b, h),
                h_f_surface_mm: f64::NAN,
                packing_fraction: 0.6,
                packing: 1,
            });
        }
    }
    let prior = [Prior {
        name: "beta".into(),
        lo: 0.0005,
        hi: 0.005,
        scale: Scale::Log,
    }];
    for true_beta in [0.0012, 0.002, 0.0028] {
        let measured: Vec<Measured> = heights
            .iter()
            .map(|&h| Measured {
                material: "aluminium".into(),
                h0_mm: h,
                h_f_mm: h_f1(true_beta, h) + 0.1,
                sd_mm: 0.3,
                repeats: 1,
            })
            .collect();
        let c = &calibrate(&rows, &measured).unwrap()[0];
        let targets: Vec<Target> = measured
            .iter()
            .map(|m| Target {
                observable: Observable::HF,
                material: m.material.clone(),
                h0_mm: m.h0_mm,
                value: m.h_f_mm,
                sd: m.sd_mm,
            })
            .collect();
        let post = posterior(&prior, &targets, &runs).unwrap();
        let ci = post.marginals[0].ci68;
        // The one-beta interval is chi² <= chi²_min + 1 on a grid of 2001 log-spaced betas
        // between simulated ones linearly interpolated; the posterior's is the central 68.27%
        // of a log-uniform prior times the same Gaussian likelihood on 2001 cells. For a
        // likelihood Gaussian in log beta the two are the same interval; here h_f is curved
        // in log beta (its quadratic term moves h_f by < 0.05 mm across the interval, a
        // tenth of the SD), so they agree to a few per cent: 3% is allowed, against an
        // interval that spans a factor 1.3 to 2. (Near a prior edge they differ by more, and
        // rightly: the prior cuts the posterior's tail, not the profile's; the truths here
        // keep the intervals a factor 1.3 inside the box.)
        eprintln!(
            "truth {true_beta}: posterior 68% {:.6} … {:.6}, one-beta {:.6} … {:.6}",
            ci[0], ci[1], c.beta_low, c.beta_high
        );
        for (a, b) in [(ci[0], c.beta_low), (ci[1], c.beta_high)] {
            assert!(
                (a / b - 1.0).abs() < 0.03,
                "truth {true_beta}: posterior 68% {ci:?}, one-beta interval {} … {}",
                c.beta_low,
                c.beta_high
            );
        }
    }
}

#[test]
fn a_prior_box_that_excludes_every_point_is_an_error() {
    let mut fwd = Forward::new(1);
    let runs = fwd.runs(&[vec![0.02, 0.3], vec![0.03, 0.3]]);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let t = measure([0.002, 0.3], &HEIGHTS, false, &mut rng);
    let e = posterior(&priors(), &t, &runs).unwrap_err().to_string();
    assert!(e.contains("excludes every simulated point"), "{e}");
    for (spec, want) in [
        ("stiffness=0:1", "unknown parameter 'stiffness'"),
        ("beta=log:0:0.01", "log prior needs lo > 0"),
        ("friction=0.5:0.1", "allowed: 0 <= lo < hi"),
        ("friction=0.1", "expected"),
    ] {
        let e = Prior::parse(spec).unwrap_err().to_string();
        assert!(e.contains(want), "{spec}: {e}");
    }
}
