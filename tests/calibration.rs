//! Calibration of beta against measured final heights, on synthetic data with a known answer.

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
            v.push(ResultRow {
                test: format!("T{b}{h}"),
                material: material.into(),
                beta: b,
                h0_mm: h,
                h_f_mm: h_f(b, h),
                h_f_surface_mm: f64::NAN,
                packing_fraction: 0.6,
                max_kinetic_j: 1.0,
                potential_at_first_contact_j: 1.0,
                kinetic_at_first_contact_j: 1.0,
                steps: 1,
                wall_clock_s: 1.0,
                damping: "paper".into(),
                particles: 6000,
                first_floor_contact_real_s: 0.2,
                reached_target: true,
            });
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
