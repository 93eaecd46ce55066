//! Tests 1–3 of the benchmark: elastic normal impacts against Hertz (two spheres; a sphere on
//! a rigid plane) and the restitution a tuned Tsuji dashpot gives.

use super::reference::{
    digitised, interp, series_of, Reference, T1_FORCE_OVERLAP, T1_FORCE_TIME, T2_FORCE_OVERLAP,
};
use super::report::{at, figure, series, FigureSeries, Row, TestReport, HERTZ};
use super::setup::{
    al_alloy_t2, al_oxide, cast_iron, glass, limestone, mg_alloy, plate_spec, tune,
};
use crate::contact::DampingModel;
use crate::error::Result;
use crate::material::Material;
use crate::protocol::impact::{run_impact, ImpactResult, ImpactSpec, Target};

// ---------------------------------------------------------------------------------------------
// Tests 1 and 2: elastic normal impacts against Hertz.

/// Hertz checks of one elastic impact: contact time, peak overlap, peak force within 1%.
fn hertz_rows(rows: &mut Vec<Row>, r: &ImpactResult, name: &str, x_name: &str, x: f64) {
    let h = r.hertz;
    let tol = Some(0.01);
    let mut here = at(rows, name, x_name, x);
    here.check(
        "contact time (s)",
        r.contact_time_s,
        h.contact_time_s,
        HERTZ,
        tol,
    );
    here.check(
        "peak overlap (m)",
        r.max_overlap_m,
        h.max_overlap_m,
        HERTZ,
        tol,
    );
    here.check("peak force (N)", r.max_force_n, h.max_force_n, HERTZ, tol);
    here.check("normal restitution", r.restitution, 1.0, HERTZ, tol);
}

/// Hertz force–overlap curve F = (4/3) E* sqrt(R*) delta^1.5 up to the peak, in (µm, kN).
fn hertz_curve(r: &ImpactResult, e_star: f64, r_eff: f64) -> Vec<(f64, f64)> {
    let d = r.hertz.max_overlap_m;
    (0..=40)
        .map(|k| {
            let x = d * k as f64 / 40.0;
            (
                x * 1e6,
                4.0 / 3.0 * e_star * r_eff.sqrt() * x.powf(1.5) * 1e-3,
            )
        })
        .collect()
}

/// Every k-th point of `pts` (and the last), at most about 80: a plot's markers then do not
/// hide the curves beside them.
fn thin(pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let k = pts.len().div_ceil(80).max(1);
    let last = pts.last().copied();
    let mut out: Vec<(f64, f64)> = pts.into_iter().step_by(k).collect();
    if let (Some(l), Some(o)) = (last, out.last()) {
        if *o != l {
            out.push(l);
        }
    }
    out
}

fn trace_fd(r: &ImpactResult) -> Vec<(f64, f64)> {
    r.trace
        .iter()
        .map(|p| (p.overlap_m * 1e6, p.normal_force_n * 1e-3))
        .collect()
}

fn trace_ft(r: &ImpactResult) -> Vec<(f64, f64)> {
    r.trace
        .iter()
        .map(|p| (p.t_s * 1e6, p.normal_force_n * 1e-3))
        .collect()
}

/// The loading branch of a force–overlap trace (up to the peak overlap).
fn loading(fd: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for &p in fd {
        if out.last().is_some_and(|l: &(f64, f64)| p.0 < l.0) {
            break;
        }
        out.push(p);
    }
    out
}

fn elastic_test(
    number: u32,
    title: &str,
    cases: Vec<(Material, ImpactSpec)>,
    paper_fd: (&str, Reference),
    paper_ft: Option<(&str, Reference)>,
) -> Result<TestReport> {
    let mut rows = Vec::new();
    let (mut fd, mut ft) = (Vec::new(), Vec::new());
    let x_name = "impact speed (m/s)";
    for (m, spec) in cases {
        let r = run_impact(&spec)?;
        let x = spec.approach_speed();
        hertz_rows(&mut rows, &r, &m.name, x_name, x);
        let (e_star, r_eff, _) = spec.effective();
        let sim_fd = trace_fd(&r);
        if paper_fd.0 == m.name {
            let d = digitised(paper_fd.1)?;
            let pts = series_of(&d, &d[0].0).to_vec();
            for &(x, y) in &pts {
                if let Some(s) = interp(&loading(&sim_fd), x) {
                    let loading_force = "normal force on loading (kN)";
                    at(&mut rows, &m.name, "overlap (µm)", x).paper(loading_force, s, y, "");
                }
            }
            fd.push(series(&format!("{}, Chung & Ooi (digitised)", m.name), pts));
        }
        if let Some((name, text)) = paper_ft {
            if name == m.name {
                let d = digitised(text)?;
                ft.push(series(
                    &format!("{}, Chung & Ooi (digitised)", m.name),
                    series_of(&d, &d[0].0).to_vec(),
                ));
            }
        }
        fd.push(series(
            &format!("{}, Hertz", m.name),
            hertz_curve(&r, e_star, r_eff),
        ));
        fd.push(series(&format!("{}, grainfall", m.name), thin(sim_fd)));
        ft.push(series(
            &format!("{}, grainfall", m.name),
            thin(trace_ft(&r)),
        ));
    }
    Ok(TestReport {
        number,
        title: title.into(),
        rows,
        figures: vec![
            figure(
                &format!("test{number}_force_overlap"),
                &format!("Test {number}: normal force against overlap"),
                "overlap (µm)",
                "normal contact force (kN)",
                fd,
            ),
            figure(
                &format!("test{number}_force_time"),
                &format!("Test {number}: normal force against time"),
                "time (µs)",
                "normal contact force (kN)",
                ft,
            ),
        ],
        notes: vec![
            "Elastic (no damping, e = 1), frictionless; dt = 1/500 of the Hertz contact time."
                .into(),
        ],
    })
}

/// Test 1: two identical spheres, R = 10 mm, each at 10 m/s towards the other.
pub fn test1() -> Result<TestReport> {
    let cases = [glass(), limestone()]
        .into_iter()
        .map(|m| {
            let mut s = ImpactSpec::new(m.clone(), Target::Sphere, 10.0, 0.0).expect("valid");
            s.radius = 0.01;
            s.target_speed = 10.0;
            s.damping = DampingModel::None;
            s.trace = true;
            (m, s)
        })
        .collect();
    elastic_test(
        1,
        "two identical spheres, normal elastic impact",
        cases,
        ("glass", T1_FORCE_OVERLAP),
        Some(("glass", T1_FORCE_TIME)),
    )
}

/// Test 2: a sphere of R = 0.1 m on a rigid plane at 0.2 m/s.
pub fn test2() -> Result<TestReport> {
    let cases = [al_alloy_t2(), mg_alloy()]
        .into_iter()
        .map(|m| {
            let mut s = plate_spec(m.clone(), 0.1);
            s.speed = 0.2;
            s.damping = DampingModel::None;
            s.trace = true;
            (m, s)
        })
        .collect();
    elastic_test(
        2,
        "sphere on a rigid plane, normal elastic impact",
        cases,
        ("Al alloy", T2_FORCE_OVERLAP),
        None,
    )
}

// ---------------------------------------------------------------------------------------------
// Test 3: restitution.

/// Input restitutions of test 3. The Tsuji dashpot with Hertz contact cannot go below
/// e = 0.119 with beta <= 1 (grainfall's range for a damping ratio), so 0.1 is left out.
pub fn test3_restitutions(quick: bool) -> Vec<f64> {
    if quick {
        vec![0.2, 0.5, 0.8, 1.0]
    } else {
        vec![0.125, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    }
}

/// Test 3: sphere of R = 2.5 mm on a rigid plane at 3.9 m/s, e in (0.119, 1]. Beta is found by
/// bisection for Al oxide; the same beta is then used for cast iron (and for Al oxide at 1/10
/// of the speed): the Hertz–Tsuji impact is self-similar (the dashpot c = 2 beta sqrt(m* k_n)
/// scales like the elastic force), so e depends on beta alone, and the cast-iron row checks
/// that grainfall's law has that property rather than reading back the bisection.
pub fn test3(quick: bool) -> Result<TestReport> {
    let mut rows = Vec::new();
    let mut curves: Vec<FigureSeries> = Vec::new();
    let x_name = "input restitution";
    let mut pts_ox = Vec::new();
    let mut pts_ci = Vec::new();
    let mut pts_slow = Vec::new();
    let mut betas = Vec::new();
    for e in test3_restitutions(quick) {
        let mut ox = plate_spec(al_oxide(), 0.0025);
        ox.speed = 3.9;
        let (beta, _) = tune(&mut ox, e)?;
        betas.push((e, beta));
        let r_ox = run_impact(&ox)?;
        let mut ci = plate_spec(cast_iron(), 0.0025);
        ci.speed = 3.9;
        ci.damping.set_beta(beta)?;
        let r_ci = run_impact(&ci)?;
        let mut slow = ox.clone();
        slow.speed = 0.39;
        let r_slow = run_impact(&slow)?;
        let tol = Some(0.01);
        let src = "input restitution";
        for (material, r) in [
            ("Al oxide (beta by bisection)", &r_ox),
            ("cast iron (Al oxide's beta)", &r_ci),
            ("Al oxide at 0.39 m/s (same beta)", &r_slow),
        ] {
            at(&mut rows, material, x_name, e).check(
                "output restitution",
                r.restitution,
                e,
                src,
                tol,
            );
        }
        pts_ox.push((e, r_ox.restitution));
        pts_ci.push((e, r_ci.restitution));
        pts_slow.push((e, r_slow.restitution));
    }
    curves.push(series("input = output", vec![(0.0, 0.0), (1.0, 1.0)]));
    curves.push(series("Al oxide, grainfall", pts_ox));
    curves.push(series("cast iron, grainfall (Al oxide's beta)", pts_ci));
    curves.push(series("Al oxide at 0.39 m/s, grainfall", pts_slow));
    let notes = vec![
        "Tsuji dashpot; beta by bisection on the Al-oxide impact (to 1e-5 in e), reused unchanged for cast iron and for 1/10 of the speed.".into(),
        format!(
            "beta for e: {}",
            betas
                .iter()
                .map(|(e, b)| format!("{e}: {b:.5}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        "e = 0.1 is out of reach: with beta <= 1 (the damping ratio's allowed range) the Hertz-Tsuji impact keeps e >= 0.119.".into(),
    ];
    Ok(TestReport {
        number: 3,
        title: "sphere on a rigid plane, normal impact with restitution".into(),
        rows,
        figures: vec![figure(
            "test3_restitution",
            "Test 3: output against input restitution",
            "input coefficient of restitution",
            "output coefficient of restitution",
            curves,
        )],
        notes,
    })
}
