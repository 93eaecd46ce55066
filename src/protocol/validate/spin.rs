//! Tests 6–8 of the benchmark: a spinning sphere hitting head-on a rigid plane (test 6) or a
//! larger free sphere (test 8), against the rigid-body impulse solution; and two identical
//! counter-spinning spheres, whose contact points move together (test 7).

use super::reference::{against_paper, digitised, series_of, T6_RATIO, T8_RECOIL};
use super::report::{at, figure, series, with_rigid, TestReport};
use super::setup::{al_alloy, copper, kappa, normal_trace, nylon, plate_spec, tune};
use super::theory::{arm_factor, psi_gross, slip_after, stick_bound};
use crate::error::Result;
use crate::material::Material;
use crate::protocol::impact::{run_impact, ImpactResult, ImpactSpec, Target};
use crate::walls::WallMaterial;

// ---------------------------------------------------------------------------------------------
// Tests 6 and 8: spinning sphere, no tangential velocity.

/// Initial spins w0 of tests 6–8, rad/s: (Vn / R) tan(theta) for theta = 5, 10, ... 85 deg
/// (0.175 to 22.9 rad/s), as in Kratos' set-up of the paper's tests.
pub fn spins(quick: bool) -> Vec<f64> {
    let angles: Vec<f64> = if quick {
        vec![10.0, 30.0, 50.0, 70.0, 85.0]
    } else {
        (1..=17).map(|k| 5.0 * k as f64).collect()
    };
    angles
        .into_iter()
        .map(|a| 0.2 / 0.1 * a.to_radians().tan())
        .collect()
}

/// A spinning-sphere impact of test 6 (`big = None`: rigid plane) or 8 (`big = Some(factor)`:
/// a free sphere of radius 0.5 m and `factor` times the density): R = 0.1 m, Vn = 0.2 m/s,
/// spin `w0`, Tsuji beta `beta`.
pub fn spin_impact(m: &Material, big: Option<f64>, beta: f64, w0: f64) -> Result<ImpactResult> {
    let mut s = spin_spec(m, big);
    s.spin = w0;
    s.damping.set_beta(beta)?;
    run_impact(&s)
}

/// The impact of tests 6 (`big = None`) and 8 (`big = Some(factor)`) without its spin and
/// dashpot: `m` (R = 0.1 m) at 0.2 m/s onto a rigid plane, or onto a free sphere of radius
/// 0.5 m and `factor` times the density.
pub fn spin_spec(m: &Material, big: Option<f64>) -> ImpactSpec {
    let mut s = plate_spec(m.clone(), 0.1);
    s.speed = 0.2;
    if let Some(factor) = big {
        s.target = Target::Sphere;
        let mut tm = m.clone();
        tm.density *= factor;
        s.target_material = Some(tm);
        s.target_radius = Some(0.5);
    }
    s
}

fn spin_test(number: u32, big: Option<f64>, quick: bool) -> Result<TestReport> {
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    let e = 0.5;
    let ratio_paper = digitised(T6_RATIO)?;
    let recoil_paper = digitised(T8_RECOIL)?;
    let (mut f_r, mut f_t) = (Vec::new(), Vec::new());
    let (xr, xt) = ("3.5 mu (1+e) Vn/(R w0)", "R w0/Vn");
    for (m, pname) in [(al_alloy(0.4), "Al. alloy"), (nylon(), "Nylon")] {
        let mu = m.friction;
        let mut s = spin_spec(&m, big);
        let (beta, reached) = tune(&mut s, e)?;
        let k = kappa(&m);
        let psi_g = psi_gross(k, e);
        // Mass ratio m*/m of the striker (1 on a plane).
        let (e_star, r_eff, m_eff) = s.effective();
        let mr = m_eff / s.striker_mass();
        let normal = normal_trace(&s)?;
        // Torque arms over radii: R - delta (plane) or R_i - delta/2 (two spheres).
        let share = if big.is_some() { 0.5 } else { 1.0 };
        let arm1 = arm_factor(normal.hertz.max_overlap_m, 0.1, share);
        let arm2 = arm_factor(normal.hertz.max_overlap_m, 0.5, share);
        notes.push(format!(
            "{}: Tsuji beta {beta:.6} gives e = {reached:.6}; kappa = {k:.4}; gross sliding for R w0/Vn > mu psi_g = {:.3}, i.e. 3.5 mu (1+e) Vn/(R w0) < {:.3}; m*/m = {mr:.9}",
            m.name,
            mu * psi_g,
            3.5 * (1.0 + e) / psi_g
        ));
        let (mut ratio, mut recoil, mut r_ratio, mut r_recoil) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut checked = Vec::new();
        for w0 in spins(quick) {
            let r = spin_impact(&m, big, beta, w0)?;
            let (vn, radius) = (0.2, 0.1);
            let u0 = radius * w0;
            let u1 = slip_after(&r);
            let chi = 3.5 * mu * (1.0 + e) * vn / u0;
            let y_ratio = -u1 / u0;
            let y_recoil = r.rebound_angle_deg.to_radians().tan();
            ratio.push((chi, y_ratio));
            recoil.push((u0 / vn, y_recoil));
            let e_sim = r.restitution;
            let bound = stick_bound(&normal, e_star, r_eff, mu, k, u0);
            if u0 / (mu * vn) > psi_g && bound < 0.01 {
                checked.push(format!("{w0:.2}"));
                let x_name = "spin w0 (rad/s)";
                let jt = mu * (1.0 + e_sim) * vn; // J_t / m*
                                                  // Slip change: J_t (1/m1 + R1^2 arm1/I1 + 1/m2 + R2^2 arm2/I2), m*/m2 = 1 - mr.
                let du = jt * (mr * (1.0 + 2.5 * arm1) + (1.0 - mr) * (1.0 + 2.5 * arm2));
                let ref_ratio = -(u0 - du) / u0;
                let ref_recoil = (u0 - du) / (e_sim * vn);
                let ref_vt = -jt * mr;
                let ref_w = w0 - 2.5 * jt * mr / radius * arm1;
                r_ratio.push((chi, ref_ratio));
                r_recoil.push((u0 / vn, ref_recoil));
                let mut here = at(&mut rows, &m.name, x_name, w0);
                here.rigid(
                    "centre tangential velocity Vt' (m/s)",
                    r.rebound_tangential_velocity_m_s,
                    ref_vt,
                );
                here.rigid("rebound spin w' (rad/s)", r.rebound_spin_rad_s, ref_w);
                if ref_ratio.abs() > 0.1 {
                    here.rigid("-(Vt' + R w')/(R w0)", y_ratio, ref_ratio);
                }
                if ref_recoil.abs() > 0.5 {
                    here.rigid("tan recoil (Vt' + R w')/Vn'", y_recoil, ref_recoil);
                }
            }
        }
        notes.push(format!(
            "{}: against the rigid body at w0 = {} rad/s, where also the Tsuji dashpot's initial stick withholds < 1% of mu J_n (stick_bound)",
            m.name,
            checked.join(", ")
        ));
        if big.is_none() {
            let p = series_of(&ratio_paper, pname);
            let chi_g = 3.5 * (1.0 + e) / psi_g;
            against_paper(
                &mut rows,
                &m.name,
                xr,
                "-(Vt' + R w')/(R w0)",
                &ratio,
                p,
                &|x| x < chi_g,
            );
            f_r.push(series(&format!("{}, Chung & Ooi", m.name), p.to_vec()));
        }
        with_rigid(&mut f_r, &m.name, ratio, r_ratio);
        with_rigid(&mut f_t, &m.name, recoil.clone(), r_recoil);
        let pname8 = if big.is_none() {
            "Sphere vs rigid surface (Test 6)"
        } else {
            "Two spheres impact (case A)"
        };
        if m.name == "Al alloy" {
            let p = series_of(&recoil_paper, pname8);
            against_paper(
                &mut rows,
                &m.name,
                xt,
                "tan recoil (Vt' + R w')/Vn'",
                &recoil,
                p,
                &|x| x / mu > psi_g,
            );
            f_t.push(series(&format!("Chung & Ooi: {pname8}"), p.to_vec()));
            if big.is_some() {
                let pb = series_of(&recoil_paper, "Two spheres impact (case B)");
                f_t.push(series(
                    "Chung & Ooi: Two spheres impact (case B)",
                    pb.to_vec(),
                ));
            }
        }
    }
    notes.push("The digitised recoil curve (Kratos' benchmark8_graph2) carries no material name; it is compared with the Al-alloy run.".into());
    let (title, stem_note) = match big {
        None => ("spinning sphere on a rigid plane, normal impact", "test6"),
        Some(_) => (
            "spinning sphere on a larger free sphere (R2 = 0.5 m, 1000 x density), normal impact",
            "test8",
        ),
    };
    Ok(TestReport {
        number,
        title: title.into(),
        rows,
        figures: vec![
            figure(
                &format!("{stem_note}_contact_velocity_ratio"),
                &format!("Test {number}: contact-point tangential velocity ratio"),
                xr,
                "-(Vt' + R w')/(R w0)",
                f_r,
            ),
            figure(
                &format!("{stem_note}_recoil"),
                &format!("Test {number}: tangent of the recoil angle"),
                "tangent of the incident angle R w0/Vn",
                "tangent of the recoil angle (Vt' + R w')/Vn'",
                f_t,
            ),
        ],
        notes,
    })
}

/// Test 6: Al alloy and nylon (R = 0.1 m) spinning at w0, hitting a rigid plane at 0.2 m/s,
/// e = 0.5, mu = 0.4.
pub fn test6(quick: bool) -> Result<TestReport> {
    spin_test(6, None, quick)
}

/// Test 8: as test 6, onto a free sphere of R2 = 0.5 m with 1000 times the density.
pub fn test8(quick: bool) -> Result<TestReport> {
    spin_test(8, Some(1000.0), quick)
}

// ---------------------------------------------------------------------------------------------
// Test 7: counter-spinning identical spheres.

/// One test-7 impact: two spheres of `m`, R = 0.1 m, each at 0.2 m/s towards the other, with
/// opposite spins +-w0 (their contact points move together), Tsuji beta `beta`.
pub fn test7_impact(m: &Material, beta: f64, w0: f64) -> Result<ImpactResult> {
    let mut s = test7_spec(m);
    s.spin = w0;
    s.target_spin = -w0;
    s.damping.set_beta(beta)?;
    run_impact(&s)
}

fn test7_spec(m: &Material) -> ImpactSpec {
    let mut s = plate_spec(m.clone(), 0.1);
    s.target = Target::Sphere;
    s.wall = WallMaterial::SameAsParticle;
    s.speed = 0.2;
    s.target_speed = 0.2;
    s
}

/// Test 7: two identical spheres (Al alloy, copper; R = 0.1 m) at +-0.2 m/s spinning at +-w0,
/// e = 0.5, mu = 0.4: the contact points move together, so no tangential force acts: Vt' = 0
/// and w' = w0 (the test catches sign errors in the relative velocity).
pub fn test7(quick: bool) -> Result<TestReport> {
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    let (mut f_v, mut f_w) = (Vec::new(), Vec::new());
    let x_name = "spin w0 (rad/s)";
    for m in [al_alloy(0.4), copper()] {
        let mut s = test7_spec(&m);
        let (beta, reached) = tune(&mut s, 0.5)?;
        notes.push(format!(
            "{}: Tsuji beta {beta:.6} gives e = {reached:.6}",
            m.name
        ));
        let (mut v, mut w) = (Vec::new(), Vec::new());
        for w0 in spins(quick) {
            let r = test7_impact(&m, beta, w0)?;
            v.push((w0, r.rebound_tangential_velocity_m_s));
            w.push((w0, r.rebound_spin_rad_s));
            let no_slip = "no slip (contact points move together)";
            let mut here = at(&mut rows, &m.name, x_name, w0);
            let vt = r.rebound_tangential_velocity_m_s;
            here.check(
                "centre tangential velocity Vt' (m/s, absolute)",
                vt,
                0.0,
                no_slip,
                Some(1e-9),
            );
            here.check(
                "rebound spin w' (rad/s)",
                r.rebound_spin_rad_s,
                w0,
                no_slip,
                Some(0.01),
            );
        }
        f_v.push(series(&format!("{}, grainfall", m.name), v));
        f_w.push(series(&format!("{}, grainfall", m.name), w));
    }
    let w_all = spins(quick);
    f_v.push(series(
        "no slip: Vt' = 0",
        w_all.iter().map(|&x| (x, 0.0)).collect(),
    ));
    f_w.push(series(
        "no slip: w' = w0",
        w_all.iter().map(|&x| (x, x)).collect(),
    ));
    notes.push("The paper's curves of test 7 are these limits (Kratos' digitised file holds Vt' = 0 at every w0); no separate digitised data are used.".into());
    Ok(TestReport {
        number: 7,
        title: "two identical counter-spinning spheres, normal impact".into(),
        rows,
        figures: vec![
            figure(
                "test7_tangential_velocity",
                "Test 7: tangential velocity of the centre after impact",
                "initial angular velocity (rad/s)",
                "tangential velocity after impact (m/s)",
                f_v,
            ),
            figure(
                "test7_rebound_spin",
                "Test 7: angular velocity after impact",
                "initial angular velocity (rad/s)",
                "angular velocity after impact (rad/s)",
                f_w,
            ),
        ],
        notes,
    })
}
