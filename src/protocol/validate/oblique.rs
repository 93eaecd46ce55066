//! Tests 4 and 5 of the benchmark: oblique impacts of a sphere on a rigid plane, at constant
//! speed over the incident angle (test 4) and at constant normal speed over the tangential
//! speed (test 5), against the rigid-body impulse solution where the contact slides
//! throughout and against the derived shape of the curves where it sticks.

use super::reference::{against_paper, digitised, series_of, T4_ANGLE, T4_ET, T4_SPIN, T5_SPIN};
use super::report::{at, figure, series, with_rigid, Row, TestReport};
use super::setup::{
    al_alloy, al_oxide, kappa, normal_trace, plate_spec, polyethylene, steel, tune,
};
use super::theory::{arm_factor, psi_gross, rigid_oblique, stick_bound};
use crate::contact::DampingModel;
use crate::error::Result;
use crate::material::Material;
use crate::protocol::impact::{run_impact, ImpactResult};

// ---------------------------------------------------------------------------------------------
// Test 4: oblique impacts at constant speed.

/// Incident angles of test 4, degrees.
pub fn test4_angles(quick: bool) -> Vec<f64> {
    if quick {
        vec![5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 45.0, 60.0, 80.0]
    } else {
        (1..=17).map(|k| 5.0 * k as f64).collect()
    }
}

/// One test-4 impact: `m` (R = 2.5 mm) on a rigid plane at 3.9 m/s, `angle` degrees, Tsuji beta
/// `beta`.
pub fn test4_impact(m: &Material, beta: f64, angle: f64) -> Result<ImpactResult> {
    let mut s = plate_spec(m.clone(), 0.0025);
    s.speed = 3.9;
    s.angle_deg = angle;
    s.damping.set_beta(beta)?;
    run_impact(&s)
}

/// Shape checks of test 4 in the sticking / micro-slip regime, for one material's impacts
/// `results` (sorted by angle) at friction `mu`, restitution `e`, stiffness ratio `kappa`:
///
/// 1. The minimum of the tangential restitution lies above theta_0 = atan(2 mu / (3 kappa))
///    and at or below theta_g = atan(mu psi_g): below theta_0 the spring sticks from the first
///    instant (its trial force k_t Vt t stays under mu F_n = mu (2/3) k_n Vn t) and the impact
///    is linear in Vt, so e_t is flat there; above theta_g e_t = 1 - mu (1+e)/tan(theta)
///    rises strictly.
/// 2. Its value is below the rigid body's 5/7: at theta_g the contact slides throughout but the
///    contact point has reversed (theta_g < theta_c), so e_t(theta_g) = 1 - mu(1+e)/tan
///    theta_g < 5/7; the minimum is no higher.
/// 3. The rebound angle changes sign at theta_c = atan(3.5 mu (1 + e)): it is negative between
///    theta_g and theta_c (J_t = mu J_n while the rigid contact point has reversed) and
///    positive above theta_c (|J_t| <= mu J_n always).
///
/// Returns the rows (pass/fail).
pub fn shape_checks_test4(
    name: &str,
    results: &[(f64, ImpactResult)],
    mu: f64,
    e: f64,
    kappa: f64,
) -> Vec<Row> {
    let mut rows = Vec::new();
    let x_name = "incident angle (deg)";
    let theta_0 = (2.0 * mu / (3.0 * kappa)).atan().to_degrees();
    let theta_g = (mu * psi_gross(kappa, e)).atan().to_degrees();
    let theta_c = (3.5 * mu * (1.0 + e)).atan().to_degrees();
    let (amin, emin) = results
        .iter()
        .map(|(a, r)| (*a, r.tangential_restitution.unwrap_or(f64::NAN)))
        .fold(
            (f64::NAN, f64::INFINITY),
            |b, p| if p.1 < b.1 { p } else { b },
        );
    at(&mut rows, name, x_name, amin).shape(
        &format!("angle of the e_t minimum (deg), > theta_0 = {theta_0:.2}"),
        amin,
        theta_0,
        amin > theta_0,
    );
    // On a grid of step h the sampled minimum may sit up to one step past the true one.
    let h = results
        .windows(2)
        .map(|w| w[1].0 - w[0].0)
        .fold(0.0f64, f64::max);
    at(&mut rows, name, x_name, amin).shape(
        &format!("angle of the e_t minimum (deg), <= theta_g = {theta_g:.2} (+ one grid step)"),
        amin,
        theta_g,
        amin <= theta_g + h,
    );
    let bound = 1.0 - (1.0 + e) / psi_gross(kappa, e);
    at(&mut rows, name, x_name, amin).shape(
        "minimum e_t, <= 1 - (1+e)/psi_g (< 5/7)",
        emin,
        bound,
        emin <= bound + 1e-3,
    );
    for (a, r) in results {
        if *a > theta_c {
            at(&mut rows, name, x_name, *a).shape(
                &format!("rebound angle (deg) above theta_c = {theta_c:.2}: > 0"),
                r.rebound_angle_deg,
                0.0,
                r.rebound_angle_deg > 0.0,
            );
        } else if *a > theta_g {
            at(&mut rows, name, x_name, *a).shape(
                &format!(
                    "rebound angle (deg) in (theta_g, theta_c] = ({theta_g:.2}, {theta_c:.2}]: < 0"
                ),
                r.rebound_angle_deg,
                0.0,
                r.rebound_angle_deg < 0.0,
            );
        }
    }
    rows
}

/// Test 4: oblique impacts of Al oxide and Al alloy (R = 2.5 mm) on a rigid plane at 3.9 m/s,
/// theta = 5..85 deg, e = 0.98, mu = 0.092.
pub fn test4(quick: bool) -> Result<TestReport> {
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    let (mu, e) = (0.092, 0.98);
    let et_paper = digitised(T4_ET)?;
    let spin_paper = digitised(T4_SPIN)?;
    let angle_paper = digitised(T4_ANGLE)?;
    let (mut f_et, mut f_w, mut f_a) = (Vec::new(), Vec::new(), Vec::new());
    let x_name = "incident angle (deg)";
    for (m, paper_name) in [(al_oxide(), "Oxide"), (al_alloy(mu), "Alloy")] {
        let mut s = plate_spec(m.clone(), 0.0025);
        s.speed = 3.9;
        let (beta, reached) = tune(&mut s, e)?;
        let k = kappa(&m);
        let psi_g = psi_gross(k, e);
        let theta_g = (mu * psi_g).atan().to_degrees();
        notes.push(format!(
            "{}: Tsuji beta {beta:.6} gives e = {reached:.6}; kappa = {k:.4}; gross sliding for theta > theta_g = {theta_g:.2} deg (psi_g = {psi_g:.3}); rigid-body transition theta_c = {:.2} deg",
            m.name,
            (3.5 * mu * (1.0 + e)).atan().to_degrees()
        ));
        let mut results = Vec::new();
        for a in test4_angles(quick) {
            results.push((a, test4_impact(&m, beta, a)?));
        }
        let (e_star, r_eff, _) = s.effective();
        let (mut et, mut w, mut ang) = (Vec::new(), Vec::new(), Vec::new());
        let (mut ret, mut rw, mut rang) = (Vec::new(), Vec::new(), Vec::new());
        for (a, r) in &results {
            let e_sim = r.restitution;
            let arm = arm_factor(r.hertz.max_overlap_m, 0.0025, 1.0);
            let (r_et, r_w, r_ang) = rigid_oblique(*a, 3.9, mu, e_sim, 0.0025, arm);
            let et_sim = r.tangential_restitution.unwrap_or(f64::NAN);
            et.push((*a, et_sim));
            w.push((*a, r.rebound_spin_rad_s));
            ang.push((*a, r.rebound_angle_deg));
            let mut n = s.clone();
            n.angle_deg = *a;
            let bound = stick_bound(
                &normal_trace(&n)?,
                e_star,
                r_eff,
                mu,
                k,
                r.tangential_speed_m_s,
            );
            if *a > theta_g && bound < 0.01 {
                ret.push((*a, r_et));
                rw.push((*a, r_w));
                rang.push((*a, r_ang));
                let mut here = at(&mut rows, &m.name, x_name, *a);
                here.rigid("tangential restitution", et_sim, r_et);
                here.rigid("rebound spin (rad/s)", r.rebound_spin_rad_s, r_w);
                here.rigid("rebound angle (deg)", r.rebound_angle_deg, r_ang);
            }
        }
        rows.extend(shape_checks_test4(&m.name, &results, mu, e, k));
        let p_et = series_of(&et_paper, paper_name);
        against_paper(
            &mut rows,
            &m.name,
            x_name,
            "tangential restitution",
            &et,
            p_et,
            &|a| a > theta_g,
        );
        f_et.push(series(&format!("{}, Chung & Ooi", m.name), p_et.to_vec()));
        if paper_name == "Oxide" {
            let p_w = series_of(&spin_paper, "Oxide");
            let p_a = series_of(&angle_paper, "Oxide");
            against_paper(
                &mut rows,
                &m.name,
                x_name,
                "rebound spin (rad/s)",
                &w,
                p_w,
                &|a| a > theta_g,
            );
            against_paper(
                &mut rows,
                &m.name,
                x_name,
                "rebound angle (deg)",
                &ang,
                p_a,
                &|a| a > theta_g,
            );
            f_w.push(series("Al oxide, Chung & Ooi", p_w.to_vec()));
            f_a.push(series("Al oxide, Chung & Ooi", p_a.to_vec()));
        }
        with_rigid(&mut f_et, &m.name, et, ret);
        with_rigid(&mut f_w, &m.name, w, rw);
        with_rigid(&mut f_a, &m.name, ang, rang);
    }
    f_et.insert(
        0,
        series(
            "Kharaz et al. 2001, experiment",
            series_of(&et_paper, "Experiment").to_vec(),
        ),
    );
    Ok(TestReport {
        number: 4,
        title: "oblique impact on a rigid plane at constant speed".into(),
        rows,
        figures: vec![
            figure(
                "test4_tangential_restitution",
                "Test 4: tangential restitution",
                "incident angle (deg)",
                "tangential coefficient of restitution Vt'/Vt",
                f_et,
            ),
            figure(
                "test4_rebound_spin",
                "Test 4: rebound angular velocity",
                "incident angle (deg)",
                "angular velocity after impact (rad/s)",
                f_w,
            ),
            figure(
                "test4_rebound_angle",
                "Test 4: rebound angle of the contact point",
                "incident angle (deg)",
                "rebound angle atan((Vt' + R w')/Vn') (deg)",
                f_a,
            ),
        ],
        notes,
    })
}

// ---------------------------------------------------------------------------------------------
// Test 5: constant normal speed, varying tangential speed.

/// Normalised incident angles psi_1 = Vt/(mu Vn) of test 5.
pub fn test5_psis(quick: bool) -> Vec<f64> {
    if quick {
        vec![0.5, 2.0, 4.0, 8.0, 14.0]
    } else {
        vec![
            0.1, 0.35, 0.7, 1.0, 1.35, 1.7, 2.0, 2.35, 3.0, 3.35, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0,
            12.0, 14.0,
        ]
    }
}

/// One test-5 impact of `m` (R = 10 µm) on a rigid plane: Vn = 5 m/s, Vt = psi mu Vn, e = 1.
pub fn test5_impact(m: &Material, psi: f64) -> Result<ImpactResult> {
    let mut s = plate_spec(m.clone(), 10e-6);
    s.damping = DampingModel::None;
    s.set_velocity(5.0, psi * m.friction * 5.0);
    run_impact(&s)
}

/// Test 5: steel and polyethylene (R = 10 µm) at Vn = 5 m/s, Vt = 0.1 mu Vn .. 14 mu Vn (up to
/// 21 m/s), e = 1, mu = 0.3.
pub fn test5(quick: bool) -> Result<TestReport> {
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    let paper = digitised(T5_SPIN)?;
    let (mut f_u, mut f_w) = (Vec::new(), Vec::new());
    let x_name = "Vt/(mu Vn)";
    let e = 1.0;
    for (m, pname) in [(steel(), "Steel"), (polyethylene(), "Polyethylene")] {
        let mu = m.friction;
        let k = kappa(&m);
        let psi_g = psi_gross(k, e);
        notes.push(format!(
            "{}: kappa = {k:.4}, gross sliding for Vt/(mu Vn) > psi_g = {psi_g:.3} (rigid-body limit 7)",
            m.name
        ));
        let (mut u, mut w, mut ru, mut rw) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for psi in test5_psis(quick) {
            let r = test5_impact(&m, psi)?;
            let vn = 5.0;
            let radius = 10e-6;
            let u_sim = (r.rebound_tangential_velocity_m_s + radius * r.rebound_spin_rad_s)
                / (mu * r.rebound_normal_velocity_m_s);
            let w_sim = radius * r.rebound_spin_rad_s / (mu * vn);
            u.push((psi, u_sim));
            w.push((psi, w_sim));
            if psi > psi_g {
                let e_sim = r.restitution;
                let arm = arm_factor(r.hertz.max_overlap_m, radius, 1.0);
                let u_ref = (psi - (1.0 + e_sim) * (1.0 + 2.5 * arm)) / e_sim;
                let w_ref = -2.5 * (1.0 + e_sim) * arm;
                ru.push((psi, u_ref));
                rw.push((psi, w_ref));
                let mut here = at(&mut rows, &m.name, x_name, psi);
                // Near psi = 7 the recoil passes through zero; compare it on the scale of 1.
                if u_ref.abs() < 1.0 {
                    here.rigid(
                        "(Vt' + R w')/(mu Vn') (absolute, near 0)",
                        u_sim - u_ref,
                        0.0,
                    );
                } else {
                    here.rigid("(Vt' + R w')/(mu Vn')", u_sim, u_ref);
                }
                here.rigid("R w'/(mu Vn)", w_sim, w_ref);
            }
        }
        let p = series_of(&paper, pname);
        against_paper(&mut rows, &m.name, x_name, "R w'/(mu Vn)", &w, p, &|x| {
            x > psi_g
        });
        f_w.push(series(&format!("{}, Chung & Ooi", m.name), p.to_vec()));
        with_rigid(&mut f_u, &m.name, u, ru);
        with_rigid(&mut f_w, &m.name, w, rw);
    }
    f_w.push(series(
        "FEM (Chung & Ooi)",
        series_of(&paper, "FEM").to_vec(),
    ));
    notes.push("No digitised recoil-angle curve was found for test 5; it is compared with the rigid-body limit only.".into());
    Ok(TestReport {
        number: 5,
        title: "oblique impact on a rigid plane at constant normal speed".into(),
        rows,
        figures: vec![
            figure(
                "test5_recoil",
                "Test 5: normalised recoil angle",
                "normalised incident angle Vt/(mu Vn)",
                "normalised recoil angle (Vt' + R w')/(mu Vn')",
                f_u,
            ),
            figure(
                "test5_rebound_spin",
                "Test 5: normalised rebound angular velocity",
                "normalised incident angle Vt/(mu Vn)",
                "normalised angular velocity R w'/(mu Vn)",
                f_w,
            ),
        ],
        notes,
    })
}
