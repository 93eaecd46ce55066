//! Calibration of beta against measured final heights, on synthetic data with a known answer.

use crate::common;
use grainfall::analysis::calibrate::{calibrate, Verdict};
use grainfall::io::results::{Measured, ResultRow};

/// A smooth, made-up h_f(beta, h0) (mm) with the paper's trends: rising with beta, more so for
/// low drops, curved in beta.
fn h_f(beta: f64, h0: f64) -> f64 {
    let x = (beta / 0.0005).ln();
    160.0 + (3.0 - h0 / 500.0) * x - 0.2 * x * x + 0.002 * h0
}

fn rows(material: &str, betas: &[f64], heights: &[f64]) -> Vec<ResultRow> {
    let mut v = Vec::new();
    for &b in betas {
        for &h in heights {
            v.push(common::synthetic_row(material, b, h, h_f(b, h)));
        }
    }
    v
}

fn measured(material: &str, beta: f64, heights: &[f64], sd: f64, shift: f64) -> Vec<Measured> {
    heights
        .iter()
        .map(|&h| Measured {
            material: material.into(),
            h0_mm: h,
            h_f_mm: h_f(beta, h) + shift,
            sd_mm: sd,
            repeats: 1,
        })
        .collect()
}

const BETAS: [f64; 5] = [0.0005, 0.001, 0.002, 0.003, 0.005];
const HEIGHTS: [f64; 3] = [100.0, 225.0, 1000.0];

#[test]
fn a_known_beta_is_recovered_within_the_interval() {
    let res = rows("aluminium", &BETAS, &HEIGHTS);
    for true_beta in [0.0007, 0.0015, 0.0025, 0.004] {
        let m = measured("aluminium", true_beta, &HEIGHTS, 0.3, 0.0);
        let c = &calibrate(&res, &m).unwrap()[0];
        assert!(
            c.beta_low <= true_beta && true_beta <= c.beta_high,
            "true {true_beta} outside [{}, {}] (best {})",
            c.beta_low,
            c.beta_high,
            c.beta_best
        );
        // The interval is informative: within a factor 1.5 of the truth on either side.
        assert!(c.beta_high / c.beta_low < 2.25, "{c:?}");
        assert!(c.verdict != Verdict::NoFit, "{}", c.message);
    }
    // At a simulated beta the paper's test finds exactly it.
    let m = measured("aluminium", 0.002, &HEIGHTS, 0.3, 0.0);
    let c = &calibrate(&res, &m).unwrap()[0];
    assert_eq!(c.consistent_betas, vec![0.002]);
    assert_eq!(c.verdict, Verdict::Fits);
    assert!((c.beta_best - 0.002).abs() < 2e-5, "{}", c.beta_best);
}

#[test]
fn between_coarse_betas_the_tool_says_so() {
    // A tight SD and a truth between simulated betas: no simulated beta passes the paper's test.
    let res = rows("steel", &BETAS, &HEIGHTS);
    let m = measured("steel", 0.0025, &HEIGHTS, 0.2, 0.0);
    let c = &calibrate(&res, &m).unwrap()[0];
    assert!(c.consistent_betas.is_empty());
    assert_eq!(c.verdict, Verdict::TooCoarse, "{}", c.message);
    assert!(c.message.contains("too coarse"), "{}", c.message);
    let [a, b] = c.matching_range.unwrap();
    assert!(a <= 0.0025 && 0.0025 <= b);
}

#[test]
fn measurements_no_beta_can_match_are_reported() {
    let res = rows("aluminium", &BETAS, &HEIGHTS);
    // 10 mm above anything simulated, SD 1 mm.
    let m = measured("aluminium", 0.002, &HEIGHTS, 1.0, 10.0);
    let c = &calibrate(&res, &m).unwrap()[0];
    assert_eq!(c.verdict, Verdict::NoFit);
    assert!(c.consistent_betas.is_empty());
    assert!(c.message.contains("NO beta"), "{}", c.message);
    // Opposite trends at two heights: each height alone could fit, together none.
    let mut m = measured("aluminium", 0.0005, &HEIGHTS[..1], 0.2, 0.0);
    m.extend(measured("aluminium", 0.005, &HEIGHTS[1..2], 0.2, 0.0));
    let c = &calibrate(&res, &m).unwrap()[0];
    assert_eq!(c.verdict, Verdict::NoFit, "{}", c.message);
}

#[test]
fn missing_material_or_heights_are_errors() {
    let res = rows("aluminium", &BETAS, &HEIGHTS);
    let e = calibrate(&res, &measured("steel", 0.002, &HEIGHTS, 1.0, 0.0)).unwrap_err();
    assert!(
        e.to_string()
            .contains("no simulated results for material 'steel'"),
        "{e}"
    );
    let e = calibrate(&res, &measured("aluminium", 0.002, &[425.0], 1.0, 0.0)).unwrap_err();
    assert!(e.to_string().contains("425"), "{e}");
}

/// A linear-in-log-beta h_f (mm): the calibration interpolates exactly this way, so the
/// coverage below measures the statistics, not an interpolation error.
fn h_lin(beta: f64, h0: f64) -> f64 {
    150.0 + 0.004 * h0 + (1.5 - h0 / 1000.0) * (beta / 0.001).ln()
}

/// A Gaussian sample (Box-Muller) from a seeded generator.
fn gauss(rng: &mut rand_xoshiro::Xoshiro256PlusPlus) -> f64 {
    use rand::RngExt;
    let u: f64 = rng.random::<f64>().max(1e-300);
    let v: f64 = rng.random::<f64>();
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}

/// Replicate runs of h_lin with Gaussian scatter `sd_sim` between packings.
fn noisy_rows(
    betas: &[f64],
    heights: &[f64],
    n: usize,
    sd_sim: f64,
    rng: &mut rand_xoshiro::Xoshiro256PlusPlus,
) -> Vec<ResultRow> {
    let mut v = Vec::new();
    for r in 1..=n {
        for mut row in rows("aluminium", betas, heights) {
            row.h_f_mm = h_lin(row.beta, row.h0_mm) + sd_sim * gauss(rng);
            row.replicate = r;
            row.seed = Some(r as u64);
            v.push(row);
        }
    }
    v
}

/// Measured means drawn around the truth with the SD they state.
fn noisy_measured(
    beta: f64,
    heights: &[f64],
    sd: f64,
    rng: &mut rand_xoshiro::Xoshiro256PlusPlus,
) -> Vec<Measured> {
    heights
        .iter()
        .map(|&h| Measured {
            material: "aluminium".into(),
            h0_mm: h,
            h_f_mm: h_lin(beta, h) + sd * gauss(rng),
            sd_mm: sd,
            repeats: 5,
        })
        .collect()
}

/// Fraction of 200 seeded trials whose interval covers the true beta.
fn coverage(confidence: f64, replicates_counted: bool) -> f64 {
    use grainfall::analysis::calibrate::{calibrate_with, Options};
    use rand::SeedableRng;
    let truth = 0.0015;
    let mut hits = 0;
    for trial in 0..200u64 {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(trial);
        let mut res = noisy_rows(&BETAS, &HEIGHTS, 3, 0.5, &mut rng);
        if !replicates_counted {
            // The deterministic view: only the first replicate, as a one-seed sweep gives.
            res.retain(|r| r.replicate == 1);
        }
        let m = noisy_measured(truth, &HEIGHTS, 0.3, &mut rng);
        let c = &calibrate_with(&res, &m, Options { confidence }).unwrap()[0];
        hits += (c.beta_low <= truth && truth <= c.beta_high) as usize;
    }
    hits as f64 / 200.0
}

#[test]
fn intervals_cover_the_truth_at_the_stated_confidence_when_packings_scatter() {
    // Single runs scatter by 0.5 mm, three replicates, measured SD 0.3 mm. At 95% the
    // interval must cover the truth in at least 90% of 200 trials (the binomial SD of the
    // count at 95% is 3 trials: 90% is 3 SD below), and at 68.27% in 58-78% (3 SD either
    // side). One run per beta with its scatter ignored covers far less: the interval then
    // pretends to a precision the packings do not have.
    let c95 = coverage(0.95, true);
    let c68 = coverage(grainfall::analysis::calibrate::DEFAULT_CONFIDENCE, true);
    let single = coverage(0.95, false);
    eprintln!("coverage: {c95} at 95%, {c68} at 68.27%, {single} with one run at 95%");
    assert!(c95 >= 0.90, "{c95}");
    assert!((0.58..=0.78).contains(&c68), "{c68}");
    assert!(single < c95 - 0.05, "{single} vs {c95}");
}

#[test]
fn scatter_larger_than_the_beta_effect_is_too_noisy() {
    use rand::SeedableRng;
    // Between neighbouring betas h_lin changes by at most (1.5 - 0.1) ln 2 = 0.97 mm (at
    // h0 = 100 mm, betas a factor 2 apart). A scatter of 3 mm between packings (2.4 mm on the
    // difference of two means of three runs) hides it; one of 0.2 mm (0.16 mm) does not.
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
    let m = measured_lin(0.0015, 0.3);
    let res = noisy_rows(&BETAS, &HEIGHTS, 3, 3.0, &mut rng);
    let c = &calibrate(&res, &m).unwrap()[0];
    assert_eq!(c.verdict, Verdict::TooNoisy, "{}", c.message);
    assert!(c.message.contains("run more replicates"), "{}", c.message);
    let sd = c.sim_sd_mm[1].unwrap();
    assert!(
        (1.5..4.5).contains(&sd),
        "pooled SD {sd} from 15 estimates of 3 mm"
    );
    let res = noisy_rows(&BETAS, &HEIGHTS, 3, 0.2, &mut rng);
    let c = &calibrate(&res, &m).unwrap()[0];
    assert_ne!(c.verdict, Verdict::TooNoisy, "{}", c.message);
    assert_eq!(c.replicates, vec![3; 5]);
}

fn measured_lin(beta: f64, sd: f64) -> Vec<Measured> {
    HEIGHTS
        .iter()
        .map(|&h| Measured {
            material: "aluminium".into(),
            h0_mm: h,
            h_f_mm: h_lin(beta, h),
            sd_mm: sd,
            repeats: 5,
        })
        .collect()
}

#[test]
fn simulated_betas_at_the_ends_are_reported_exactly_and_as_edges() {
    let betas = [0.002, 0.003, 0.005];
    let res = rows("aluminium", &betas, &HEIGHTS);
    // Measurements equal to the results at the smallest beta: the interval starts there,
    // exactly (not at 0.0020000000000000005), and the tool says the range may go on below.
    let m = measured("aluminium", 0.002, &HEIGHTS, 0.3, 0.0);
    let c = &calibrate(&res, &m).unwrap()[0];
    assert_eq!(c.beta_low, 0.002);
    assert_eq!(c.beta_best, 0.002);
    assert_eq!(c.consistent_betas, vec![0.002]);
    assert!(
        c.message.contains("0.002 is the smallest simulated beta")
            && c.message.contains("add betas 0.0013 and 0.00089"),
        "{}",
        c.message
    );
    // The same at the largest: "betas 0.005 match" never stands alone.
    let m = measured("aluminium", 0.005, &HEIGHTS, 0.3, 0.0);
    let c = &calibrate(&res, &m).unwrap()[0];
    assert_eq!(c.beta_high, 0.005);
    assert!(
        c.message.contains("0.005 is the largest simulated beta")
            && c.message.contains("add betas 0.0083 and 0.014"),
        "{}",
        c.message
    );
}

#[test]
fn refinement_finds_a_beta_between_the_simulated_ones() {
    use grainfall::analysis::refine::{refine, Plan, RefineOptions};
    // Only 0.001 and 0.002 simulated; the truth 0.0013 between them, on the curved h_f (so
    // that interpolating across the whole window is off, and simulations near the answer
    // are needed). The first step adds a second replicate (the scatter between packings is
    // unknown without one; here it is zero), then each added beta costs 6 drops.
    let m = measured("aluminium", 0.0013, &HEIGHTS, 0.05, 0.0);
    let opts = RefineOptions {
        tolerance: 1.1,
        budget: 40,
        confidence: 0.95,
    };
    let mut simulate = |p: &Plan| {
        Ok((1..=p.replicates)
            .flat_map(|r| {
                let mut v = rows("aluminium", &p.betas, &HEIGHTS);
                v.iter_mut().for_each(|x| x.replicate = r);
                v
            })
            .collect())
    };
    let mut seen = Vec::new();
    let start = Plan {
        betas: vec![0.001, 0.002],
        replicates: 1,
    };
    let rounds = refine(start, &m, opts, &mut simulate, &mut |r| {
        seen.push(r.clone())
    })
    .unwrap();
    assert_eq!(rounds, seen);
    let last = rounds.last().unwrap();
    let c = &last.materials[0];
    assert!(
        last.stopped.as_deref().unwrap().starts_with("refined"),
        "{last:?}"
    );
    assert!(
        c.beta_low <= 0.0013 && 0.0013 <= c.beta_high && c.beta_high / c.beta_low <= 1.1,
        "{c:?}"
    );
    // The path: log-spaced bisections towards the truth, never past the budget.
    let added: Vec<f64> = rounds.iter().flat_map(|r| r.added_betas.clone()).collect();
    for r in &rounds {
        let c = &r.materials[0];
        eprintln!(
            "round: betas {:?} -> interval {} … {} (best {}), added {:?}",
            r.plan.betas, c.beta_low, c.beta_high, c.beta_best, r.added_betas
        );
    }
    assert!(added.len() >= 2 && last.drops <= 40, "{rounds:?}");
    assert_eq!(rounds[0].added_replicates, 1);
    assert_eq!(added[0], 0.00141);
    assert!(
        added.iter().all(|&b| (0.001..0.002).contains(&b)),
        "{added:?}"
    );
    // A budget too small for a second round stops after the first, and says so.
    let small = RefineOptions { budget: 11, ..opts };
    let start = Plan {
        betas: vec![0.001, 0.002],
        replicates: 1,
    };
    let rounds = refine(start, &m, small, &mut simulate, &mut |_| {}).unwrap();
    assert_eq!(rounds.len(), 1);
    assert!(
        rounds[0].stopped.as_deref().unwrap().contains("budget"),
        "{rounds:?}"
    );
}
