//! Chung & Ooi's (2011) impact benchmarks: oblique and spinning impacts against Hertz theory,
//! the input restitution and the rigid-body impulse solution, with the regime limits derived in
//! `grainfall::protocol::validate` (see `psi_gross`, `stick_bound`, `arm_factor`), and the
//! shape of the curves where the contact sticks.
//!
//! Tolerances. 1% is the issue's standard for every closed-form comparison. What the
//! simulation can still differ by, and why it stays far inside 1%: the time step (1/500 of the
//! Hertz contact time, with interpolated contact start and end and parabolic peaks: ~1e-5), the
//! restitution's bisection (to 1e-5 in e) and, for spins against the textbook rigid-body
//! formula, the torque arm R - delta at which grainfall applies the tangential force (0.2% in
//! test 4, 0.02% in tests 6 and 8; test 5's polyethylene has 2.2%, so there the arm is part
//! of the reference and the comparison is to 1e-4).

use grainfall::contact::DampingModel;
use grainfall::protocol::impact::{run_impact, ImpactSpec, Target};
use grainfall::protocol::validate::{
    self, al_alloy, al_oxide, arm_factor, kappa, nylon, plate_spec, psi_gross, rigid_oblique,
    shape_checks_test4, spin_impact, spin_spec, steel, test4_impact, test5_impact, test7_impact,
    tune, HERTZ,
};
use std::process::Command;

fn within(sim: f64, reference: f64, tol: f64, what: &str) {
    let err = (sim - reference).abs() / reference.abs();
    assert!(
        err <= tol,
        "{what}: simulated {sim}, reference {reference}, relative error {err:.3e} > {tol}"
    );
}

#[test]
fn tests_1_and_2_match_hertz_within_one_percent() {
    // Contact time, peak overlap, peak force (and e = 1) of the elastic impacts: two glass or
    // limestone spheres at 10 m/s each; Al- or Mg-alloy spheres of R = 0.1 m on a rigid plane.
    for report in [validate::test1().unwrap(), validate::test2().unwrap()] {
        let hertz: Vec<_> = report.rows.iter().filter(|r| r.source == HERTZ).collect();
        assert_eq!(
            hertz.len(),
            8,
            "test {}: 4 quantities x 2 materials",
            report.number
        );
        for r in hertz {
            assert!(!r.absolute_error);
            assert!(
                r.error <= 0.01,
                "test {} {} {}: {} vs {} ({:.2e})",
                report.number,
                r.material,
                r.quantity,
                r.simulated,
                r.reference,
                r.error
            );
        }
    }
}

#[test]
fn test_3_output_restitution_is_the_input_one() {
    // Beta is found by bisection for the Al-oxide impact, then reused for cast iron: the
    // Hertz–Tsuji impact is self-similar (the dashpot 2 beta sqrt(m k_n) scales as the elastic
    // force), so e depends on beta alone; this catches a dashpot that does not. 1%: the
    // issue's tolerance; the time step's share is ~1e-5.
    let cast_iron = validate::material("cast iron", 100e9, 0.25, 7000.0, 0.0);
    for e in validate::test3_restitutions(false) {
        let mut ox = plate_spec(al_oxide(), 0.0025);
        ox.speed = 3.9;
        let (beta, reached) = tune(&mut ox, e).unwrap();
        within(reached, e, 1e-4, "bisection");
        within(run_impact(&ox).unwrap().restitution, e, 0.01, "Al oxide");
        let mut ci = plate_spec(cast_iron.clone(), 0.0025);
        ci.speed = 3.9;
        ci.damping.set_beta(beta).unwrap();
        within(
            run_impact(&ci).unwrap().restitution,
            e,
            0.01,
            "cast iron, Al oxide's beta",
        );
    }
    // e = 0.1 needs an overdamped dashpot (beta > 1), which grainfall refuses, naming the
    // lowest e it can reach.
    let mut ox = plate_spec(al_oxide(), 0.0025);
    ox.speed = 3.9;
    let err = tune(&mut ox, 0.1).unwrap_err().to_string();
    assert!(
        err.contains("restitution") && err.contains("beta = 1"),
        "{err}"
    );
}

#[test]
fn test_4_gross_sliding_matches_the_rigid_body_solution() {
    // Gross sliding: theta above theta_g = atan(mu psi_g) (29.6 deg for Al oxide, 29.4 for Al
    // alloy), where J_t = mu (1 + e) m Vn exactly. References: e_t = 1 - mu (1+e)/tan(theta),
    // R w' = -(5/2) mu (1+e) Vn, tan(rebound) = (tan(theta) - 3.5 mu (1+e))/e, the textbook
    // solution (arm R), with the measured e. The arm R - delta costs the spin 0.2%.
    let (mu, e) = (0.092, 0.98);
    for m in [al_oxide(), al_alloy(mu)] {
        let mut s = plate_spec(m.clone(), 0.0025);
        s.speed = 3.9;
        let (beta, _) = tune(&mut s, e).unwrap();
        let theta_g = (mu * psi_gross(kappa(&m), e)).atan().to_degrees();
        assert!(theta_g < 40.0, "{}: theta_g = {theta_g}", m.name);
        for theta in [40.0, 60.0, 80.0] {
            let r = test4_impact(&m, beta, theta).unwrap();
            let (et, w, ang) = rigid_oblique(theta, 3.9, mu, r.restitution, 0.0025, 1.0);
            let what = format!("{} at {theta} deg", m.name);
            within(
                r.tangential_restitution.unwrap(),
                et,
                0.01,
                &format!("{what}: e_t"),
            );
            within(r.rebound_spin_rad_s, w, 0.01, &format!("{what}: spin"));
            within(
                r.rebound_angle_deg,
                ang,
                0.01,
                &format!("{what}: rebound angle"),
            );
            assert!(
                r.sliding_fraction > 0.99,
                "{what}: slid {}",
                r.sliding_fraction
            );
        }
    }
}

#[test]
fn test_4_sticking_regime_has_the_published_shape() {
    // Below theta_g the contact sticks for part of the impact and no closed form exists. The
    // bounds derived in `shape_checks_test4`: the minimum of e_t lies in (theta_0, theta_g]
    // (flat below theta_0 where the spring sticks from the first instant; rising above theta_g)
    // and is below 1 - (1+e)/psi_g < 5/7; the rebound angle is negative in (theta_g, theta_c]
    // and positive above theta_c = atan(3.5 mu (1+e)). The paper's curves (minimum of e_t at
    // 20 deg, rebound angle crossing zero at 32 deg for Al oxide) satisfy the same bounds.
    let (mu, e) = (0.092, 0.98);
    for m in [al_oxide(), al_alloy(mu)] {
        let mut s = plate_spec(m.clone(), 0.0025);
        s.speed = 3.9;
        let (beta, _) = tune(&mut s, e).unwrap();
        let results: Vec<_> = (1..=17)
            .map(|k| 5.0 * k as f64)
            .map(|a| (a, test4_impact(&m, beta, a).unwrap()))
            .collect();
        let rows = shape_checks_test4(&m.name, &results, mu, e, kappa(&m));
        assert!(
            rows.len() >= 3 + 10,
            "{}: {} shape rows",
            m.name,
            rows.len()
        );
        for r in &rows {
            assert_eq!(
                r.pass,
                Some(true),
                "{}: {} = {} (bound {})",
                m.name,
                r.quantity,
                r.simulated,
                r.reference
            );
        }
        // And negative rebound angles where the contact reverses, as in the paper (10-30 deg).
        let negative = results
            .iter()
            .filter(|(_, r)| r.rebound_angle_deg < 0.0)
            .count();
        assert!(
            negative >= 3,
            "{}: {negative} negative rebound angles",
            m.name
        );
    }
}

#[test]
fn test_5_gross_sliding_matches_the_rigid_body_solution() {
    // e = 1 (no damping), Vn = 5 m/s, R = 10 µm: above psi_g (6.19 for steel, 6.11 for
    // polyethylene) R w'/(mu Vn) = -(5/2)(1+e) arm and (Vt'+R w')/(mu Vn') = (psi - (1+e)(1 +
    // 2.5 arm))/e, arm = 1 - 0.8176 delta_max/R (0.995 for steel, 0.978 for polyethylene,
    // whose overlap reaches 2.7% of R). Elastic, so the arm is exact: 1e-4.
    for m in [
        steel(),
        validate::material("polyethylene", 1e9, 0.40, 1400.0, 0.3),
    ] {
        let psi_g = psi_gross(kappa(&m), 1.0);
        for psi in [8.0, 10.0, 14.0] {
            assert!(psi > psi_g);
            let r = test5_impact(&m, psi).unwrap();
            let e_sim = r.restitution;
            within(e_sim, 1.0, 1e-4, "undamped restitution");
            let arm = arm_factor(r.hertz.max_overlap_m, 10e-6, 1.0);
            let w = 10e-6 * r.rebound_spin_rad_s / (m.friction * 5.0);
            within(
                w,
                -2.5 * (1.0 + e_sim) * arm,
                1e-4,
                &format!("{} psi {psi}: spin", m.name),
            );
            // The textbook -5 is within 1% only for steel: the arm's 2.2% is the difference.
            let textbook = (w + 5.0).abs() / 5.0;
            if m.name == "steel" {
                assert!(textbook < 0.01, "steel: {textbook}");
            } else {
                assert!(textbook > 0.015, "polyethylene's arm shows: {textbook}");
            }
            let u = (r.rebound_tangential_velocity_m_s + 10e-6 * r.rebound_spin_rad_s)
                / (m.friction * r.rebound_normal_velocity_m_s);
            let u_ref = (psi - (1.0 + e_sim) * (1.0 + 2.5 * arm)) / e_sim;
            within(u, u_ref, 1e-4, &format!("{} psi {psi}: recoil", m.name));
        }
    }
}

#[test]
fn tests_6_and_8_gross_sliding_matches_the_rigid_body_solution() {
    // Spinning spheres (R = 0.1 m, Vn = 0.2 m/s, e = 0.5, mu = 0.4) on a rigid plane (test 6)
    // or a free sphere of R2 = 0.5 m and 1000 x the density (test 8). Gross sliding needs both
    // R w0/(mu Vn) > psi_g and a short initial stick: the Tsuji dashpot inside the Coulomb cap
    // makes the cap start infinite, which withholds at most J_n(t1)/J_n of mu J_n
    // (`stick_bound`: below 1% from w0 = 11.3 rad/s for
    // Al alloy, 22.9 for nylon; the actual shortfall is about half the bound). References: Vt' = -mu (1+e) Vn m*/m,
    // w' = w0 - (5/2) mu (1+e) Vn (m*/m)/R.
    for big in [None, Some(1000.0)] {
        for m in [al_alloy(0.4), nylon()] {
            let mut s = spin_spec(&m, big);
            let (beta, _) = tune(&mut s, 0.5).unwrap();
            let (_, _, m_eff) = s.effective();
            let mr = m_eff / s.striker_mass();
            let spins: &[f64] = if m.name == "nylon" {
                &[22.86]
            } else {
                &[11.34, 22.86]
            };
            for &w0 in spins {
                let r = spin_impact(&m, big, beta, w0).unwrap();
                let jt = 0.4 * (1.0 + r.restitution) * 0.2;
                let what = format!("{} on {big:?} at w0 {w0}", m.name);
                within(
                    r.rebound_tangential_velocity_m_s,
                    -jt * mr,
                    0.01,
                    &format!("{what}: Vt'"),
                );
                within(
                    r.rebound_spin_rad_s,
                    w0 - 2.5 * jt * mr / 0.1,
                    0.01,
                    &format!("{what}: w'"),
                );
                assert!(r.tangential_restitution.is_none(), "{what}: no incident Vt");
            }
        }
    }
}

#[test]
fn test_7_counter_spinning_spheres_do_not_slip() {
    // Spins +-w0 about the same axis: the contact points move together, so no tangential force
    // can arise; the centre keeps Vt = 0 and the spin w0, exactly (the normal stays along z).
    for m in [
        al_alloy(0.4),
        validate::material("copper", 120e9, 0.35, 8900.0, 0.4),
    ] {
        for w0 in [0.175, 2.0, 22.86] {
            let r = test7_impact(&m, 0.2, w0).unwrap();
            assert_eq!(r.rebound_tangential_velocity_m_s, 0.0, "{}", m.name);
            assert_eq!(r.rebound_spin_rad_s, w0, "{}", m.name);
            assert_eq!(r.target_rebound_spin_rad_s, Some(-w0), "{}", m.name);
            // What is left is the rounding of splitting the force along a normal computed
            // twice (in the contact law and by the protocol).
            assert!(r.max_tangential_force_n <= 1e-12 * r.max_force_n);
        }
    }
    // The same spheres spinning the same way slip at 2 R w0 and are sheared: the check above
    // is not blind to the spins.
    let mut s = ImpactSpec::new(al_alloy(0.4), Target::Sphere, 0.2, 0.0).unwrap();
    s.radius = 0.1;
    s.target_speed = 0.2;
    s.spin = 5.0;
    s.target_spin = 5.0;
    s.damping = DampingModel::None;
    let r = run_impact(&s).unwrap();
    assert!(r.rebound_tangential_velocity_m_s.abs() > 1e-3);
    assert!(r.max_tangential_force_n > 0.0);
}

#[test]
fn zero_friction_keeps_tangential_velocity_and_spin_exactly() {
    // mu = 0: the Coulomb cap is zero, the contact force is along the normal, no torque acts.
    for target in [Target::Plate, Target::Sphere] {
        let mut s = plate_spec(
            validate::material("frictionless", 70e9, 0.3, 2700.0, 0.0),
            0.01,
        );
        s.target = target;
        if target == Target::Sphere {
            s.wall = grainfall::walls::WallMaterial::SameAsParticle;
        }
        s.speed = 1.0;
        s.angle_deg = 50.0;
        s.spin = 37.0;
        s.target_spin = if target == Target::Sphere { -12.0 } else { 0.0 };
        s.damping.set_beta(0.1).unwrap();
        let r = run_impact(&s).unwrap();
        // No torque: the normal force points through the centres.
        assert_eq!(r.rebound_spin_rad_s, 37.0, "{target:?}");
        if target == Target::Plate {
            // The plane's normal is fixed, so the tangential velocity is untouched.
            assert_eq!(r.rebound_tangential_velocity_m_s, r.tangential_speed_m_s);
            assert_eq!(r.tangential_restitution, Some(1.0));
            assert_eq!(r.max_tangential_force_n, 0.0);
        } else {
            // Two spheres: the line of centres turns while they touch (the striker slides
            // over the target), so the normal force has an x part; spins are kept exactly and
            // the x momentum of the pair (equal masses) to rounding.
            assert_eq!(r.target_rebound_spin_rad_s, Some(-12.0));
            let px = r.rebound_tangential_velocity_m_s
                + r.target_rebound_tangential_velocity_m_s.unwrap();
            within(px, r.tangential_speed_m_s, 1e-12, "x momentum");
            assert!(r.max_tangential_force_n <= 1e-12 * r.max_force_n);
        }
        assert!(r.restitution < 0.99, "damped: {}", r.restitution);
    }
}

#[test]
fn validate_quick_writes_every_output() {
    let dir = std::env::temp_dir().join(format!("grainfall-validate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(["validate", "--quick", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for n in 1..=8 {
        assert!(
            stdout.contains(&format!("\n| {n} | ")),
            "table line {n}: {stdout}"
        );
        let csv = std::fs::read_to_string(dir.join(format!("test{n}.csv"))).unwrap();
        assert!(csv.starts_with("test,material,x_name,x,quantity,simulated,reference,source"));
        assert!(csv.lines().count() > 2, "test {n}: empty CSV");
    }
    for stem in [
        "test4_tangential_restitution",
        "test6_recoil",
        "test8_recoil",
    ] {
        assert!(dir.join(format!("{stem}.png")).is_file(), "{stem}.png");
        assert!(dir.join(format!("{stem}.svg")).is_file(), "{stem}.svg");
    }
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("validation.json")).unwrap()).unwrap();
    assert_eq!(json["passed"], true);
    assert_eq!(json["tests"].as_array().unwrap().len(), 8);
    let html = std::fs::read_to_string(dir.join("validation.html")).unwrap();
    assert!(html.contains("data:image/png;base64,"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_issues_impact_command_prints_the_oblique_fields() {
    let out = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args([
            "impact",
            "--target",
            "plate",
            "--wall",
            "rigid",
            "--youngs-modulus-pa",
            "3.8e11",
            "--poisson",
            "0.23",
            "--density",
            "4000",
            "--radius-mm",
            "2.5",
            "--friction",
            "0.092",
            "--damping",
            "tsuji",
            "--restitution",
            "0.98",
            "--speed",
            "3.9",
            "--angle-deg",
            "20",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    within(v["normal_restitution"].as_f64().unwrap(), 0.98, 1e-4, "e");
    within(
        v["incident_angle_deg"].as_f64().unwrap(),
        20.0,
        1e-12,
        "angle",
    );
    for key in [
        "tangential_restitution",
        "rebound_spin_rad_s",
        "rebound_angle_deg",
        "beta",
        "max_tangential_force_n",
        "sliding_fraction",
    ] {
        assert!(v[key].is_number(), "{key}: {}", v[key]);
    }
    // Bad combinations are refused, naming the option.
    let bad: &[(&[&str], &str)] = &[
        (&["impact", "--target-speed", "1"], "target"),
        (&["impact", "--angle-deg", "90"], "angle"),
        (
            &[
                "impact",
                "--youngs-modulus-pa",
                "1e9",
                "--shear-modulus-pa",
                "1e9",
            ],
            "youngs",
        ),
        (
            &["impact", "--beta", "0.1", "--restitution", "0.5"],
            "restitution",
        ),
        (
            &["impact", "--damping", "tsuji", "--restitution", "0.05"],
            "restitution",
        ),
        (
            &["impact", "--damping", "none", "--restitution", "0.5"],
            "restitution",
        ),
        (
            &[
                "impact",
                "--target",
                "sphere",
                "--target-fixed",
                "--target-speed",
                "1",
            ],
            "target_speed",
        ),
        (&["impact", "--friction", "-1"], "friction"),
        (&["validate", "--test", "9"], "test"),
    ];
    for (args, word) in bad {
        let out = Command::new(env!("CARGO_BIN_EXE_grainfall"))
            .args(*args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} succeeded");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(err.contains(word), "{args:?}: {err}");
    }
}
