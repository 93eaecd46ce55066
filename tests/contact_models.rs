//! The contact sub-models beyond the paper's law, each against its analytic result:
//!
//! - constant-torque rolling resistance: a sphere rolling on a plane decelerates at
//!   (5/7) mu_r g and stops after v0^2 / (2 a), then stays at rest (no chatter);
//! - the tangential dashpots (Tsuji/EDEM and LAMMPS' x_gammat): a sphere resting on a plane and
//!   nudged sideways oscillates on its tangential spring with the damping ratio the dashpot's
//!   coefficient gives the contact point's mass, m/3.5.
//!
//! Derivations. Rolling without slip on a plane, with the rolling torque M = mu_r R F_n
//! (R* = R against a wall, F_n = m g) against the spin and the friction force F at the contact
//! point: m a = -F and I alpha = F R - M with a = alpha R give a (m + I/R^2) = -M/R, so
//! a = -mu_r m g / (1.4 m) = -(5/7) mu_r g. The contact point of a sphere on a plane moves at
//! s' = v + R w (for the sign convention where rolling has s' = 0); the tangential force F acts
//! on both: m v' = -F, I w' = -F R, so s'' = -F (1/m + R^2/I) = -3.5 F/m: an oscillator of mass
//! m/3.5 on the spring k_t with the dashpot c_t, damping ratio zeta = c_t / (2 sqrt(k_t m/3.5)).
//! The lever arm is R - delta in grainfall, which moves these by delta/R (3e-4 here).

use grainfall::contact::{ContactModel, DampingModel, RollingModel, TangentialDamping};
use grainfall::material::PairProps;
use grainfall::walls::Wall;
use grainfall::{Material, Simulation, Vec3};

const G: f64 = 9.81;
const R: f64 = 0.005;

/// A soft sphere (short runs; the laws are those of metal) of friction `mu` and rolling
/// friction `mu_r` resting on a floor at its static Hertz overlap, under gravity.
fn resting_sphere(model: ContactModel, mu: f64, mu_r: f64) -> (Simulation, f64) {
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -G));
    let mut m = Material::new("soft", 5e7, 0.3, 2500.0, mu).unwrap();
    m.rolling_friction = mu_r;
    let e_star = PairProps::between(&m, &m).e_star;
    let mat = sim.add_material(m).unwrap();
    let s = sim.add_sphere(Vec3::new(0.0, 0.0, R), R, mat).unwrap();
    let mass = sim.particles.mass[s];
    // F = (4/3) E* sqrt(R) delta^1.5 = m g.
    let delta = (3.0 * mass * G / (4.0 * e_star * R.sqrt())).powf(2.0 / 3.0);
    sim.particles.set_pos(s, Vec3::new(0.0, 0.0, R - delta));
    sim.walls
        .add(Wall::new("floor", Vec3::ZERO, Vec3::Z).unwrap());
    sim.set_dt_fraction(0.1).unwrap();
    sim.invalidate();
    (sim, delta)
}

#[test]
fn constant_torque_rolling_decelerates_at_five_sevenths_mu_r_g_and_stops_for_good() {
    let mu_r = 0.05;
    let model = ContactModel {
        damping: DampingModel::from_name("tsuji", 0.3).unwrap(),
        rolling: RollingModel::ConstantTorque,
        ..Default::default()
    };
    let (mut sim, delta) = resting_sphere(model, 0.5, mu_r);
    let v0 = 0.05;
    // Rolling along +x without slip: the contact point (at -R z) is at rest, v + w x (-R z) = 0.
    sim.particles.set_vel(0, Vec3::new(v0, 0.0, 0.0));
    sim.particles
        .set_omega(0, Vec3::new(0.0, v0 / (R - delta), 0.0));
    let a_theory = 5.0 / 7.0 * mu_r * G;
    let t_stop = v0 / a_theory;
    let dt = sim.params.dt;
    // The deceleration between 10% and 70% of the stopping time.
    let (t1, t2) = (0.1 * t_stop, 0.7 * t_stop);
    sim.run((t1 / dt).round() as u64).unwrap();
    let (ta, va) = (sim.time, sim.particles.vel(0).x);
    sim.run(((t2 - t1) / dt).round() as u64).unwrap();
    let (tb, vb) = (sim.time, sim.particles.vel(0).x);
    let a = (va - vb) / (tb - ta);
    println!(
        "deceleration {a:.6} m/s^2, (5/7) mu_r g = {a_theory:.6} (ratio {:.5})",
        a / a_theory
    );
    assert!(
        (a / a_theory - 1.0).abs() < 0.01,
        "deceleration {a} vs {a_theory}"
    );
    // Well past the stop: the distance is v0^2 / (2 a), and the sphere is at rest.
    sim.run((0.6 * t_stop / dt).round() as u64).unwrap();
    let x_stop = sim.particles.pos(0).x;
    let x_theory = v0 * v0 / (2.0 * a_theory);
    println!(
        "stopped after {:.6} mm (v0^2/(2a) = {:.6} mm)",
        1e3 * x_stop,
        1e3 * x_theory
    );
    assert!(
        (x_stop / x_theory - 1.0).abs() < 0.01,
        "stop distance {x_stop} vs {x_theory}"
    );
    let (v, w) = (sim.particles.vel(0), sim.particles.omega(0));
    sim.run((0.3 * t_stop / dt).round() as u64).unwrap();
    let drift = (sim.particles.pos(0).x - x_stop).abs();
    println!(
        "at rest: |v| {:.2e} m/s, |w| {:.2e} rad/s, drift {drift:.2e} m",
        v.norm(),
        w.norm()
    );
    assert!(
        v.x.abs() < 1e-4 * v0 && w.y.abs() * R < 1e-4 * v0,
        "still rolling: {v:?} {w:?}"
    );
    assert!(drift < 1e-4 * x_theory, "crept {drift} m at rest");
    // Its work is the rolling term of the ledger: all of the kinetic energy (less what the
    // normal dashpot and the friction took, which here is little).
    let ke0 = 0.5 * sim.particles.mass[0] * v0 * v0 * 1.4;
    println!(
        "rolling term {:.4e} J of the initial kinetic energy {ke0:.4e} J",
        sim.ledger.rolling
    );
    assert!(
        (sim.ledger.rolling / ke0 - 1.0).abs() < 0.02,
        "rolling energy {}",
        sim.ledger.rolling
    );
}

/// The successive peaks of the tangential contact force of the floor on the sphere after a
/// sideways nudge, with their times.
fn tangential_ringdown(model: ContactModel) -> (Vec<(f64, f64)>, Simulation, f64) {
    let (mut sim, delta) = resting_sphere(model, 1.0, 0.0);
    sim.particles.set_vel(0, Vec3::new(1e-4, 0.0, 0.0));
    let mut peaks = Vec::new();
    let mut last = [0.0f64; 3];
    for _ in 0..40_000 {
        sim.step().unwrap();
        let f = sim.pipeline().wall_forces.get(0).force.x;
        last = [last[1], last[2], f];
        if last[1].abs() > last[0].abs() && last[1].abs() >= last[2].abs() && last[1] != 0.0 {
            peaks.push((sim.time - sim.params.dt, last[1]));
        }
        if peaks.len() == 9 {
            break;
        }
    }
    (peaks, sim, delta)
}

#[test]
fn tangential_dashpots_damp_the_contact_points_oscillation_as_their_coefficients_say() {
    for (name, td, damping) in [
        ("tsuji", TangentialDamping::Tsuji(Some(0.05)), "tsuji"),
        ("x_gammat", TangentialDamping::XGammat(0.5), "tsuji"),
    ] {
        let beta_n = 0.1;
        let model = ContactModel {
            damping: DampingModel::from_name(damping, beta_n).unwrap(),
            tangential_damping: td,
            ..Default::default()
        };
        let (peaks, sim, delta) = tangential_ringdown(model);
        assert!(peaks.len() == 9, "{name}: {} peaks", peaks.len());
        let m = sim.particles.mass[0];
        let mat = &sim.materials[0];
        let p = PairProps::between(mat, mat);
        let k_n = 2.0 * p.e_star * (R * delta).sqrt();
        let k_t = k_n * p.kt_over_kn;
        let c_t = match td {
            TangentialDamping::Tsuji(Some(b)) => 2.0 * b * (m * k_t).sqrt(),
            TangentialDamping::XGammat(x) => x * 2.0 * beta_n * (m * k_n).sqrt(),
            _ => unreachable!(),
        };
        let m_t = m / 3.5;
        let zeta = c_t / (2.0 * (k_t * m_t).sqrt());
        let omega_d = (k_t / m_t).sqrt() * (1.0 - zeta * zeta).sqrt();
        // Peaks of alternating sign half a damped period apart, shrinking by
        // exp(-zeta omega_n T/2) each.
        let half_period = std::f64::consts::PI / omega_d;
        let ratio_theory = (-zeta * (k_t / m_t).sqrt() * half_period).exp();
        let n = peaks.len() - 1;
        let period = (peaks[n].0 - peaks[1].0) / (n - 1) as f64;
        let ratio = (peaks[n].1.abs() / peaks[1].1.abs()).powf(1.0 / (n - 1) as f64);
        println!(
            "{name}: zeta {zeta:.4}; half period {period:.4e} s (theory {half_period:.4e}), peak ratio {ratio:.5} (theory {ratio_theory:.5})"
        );
        assert!((period / half_period - 1.0).abs() < 0.01, "{name}: period");
        assert!((ratio / ratio_theory - 1.0).abs() < 0.01, "{name}: decay");
        assert!(
            sim.ledger.tangential_damping > 0.0,
            "{name}: no dashpot energy"
        );
    }
}

/// A sphere on a plane tilted by `theta` (gravity tilted instead, the plane stays z = 0), with
/// SDS rolling resistance of slider `mu_r`, released at rest: its displacement down the slope
/// after `t1` and `t2` seconds.
fn on_a_slope(theta: f64, mu_r: f64, t1: f64, t2: f64) -> (f64, f64, f64) {
    let model = ContactModel {
        damping: DampingModel::from_name("tsuji", 0.3).unwrap(),
        rolling: RollingModel::Sds {
            k_roll: 100.0,
            gamma_roll: 0.1,
        },
        ..Default::default()
    };
    let (mut sim, _) = resting_sphere(model, 1.0, mu_r);
    sim.params.gravity = Vec3::new(G * theta.sin(), 0.0, -G * theta.cos());
    let dt = sim.params.dt;
    sim.run((t1 / dt).round() as u64).unwrap();
    let x1 = sim.particles.pos(0).x;
    sim.run(((t2 - t1) / dt).round() as u64).unwrap();
    let x2 = sim.particles.pos(0).x;
    (x1, x2, sim.particles.vel(0).x)
}

#[test]
fn sds_rolling_holds_a_sphere_below_the_sliders_angle_and_rolls_at_its_torque_above() {
    let mu_r: f64 = 0.1;
    // Below tan(theta) = mu_r the rolling spring holds the sphere: released at rest, it rolls
    // a little (the spring's reach, mu_r F_n / k_roll = 1.3e-5 m, and what the slider lets go
    // while the spring-dashpot overshoots), then stays at rest.
    let theta = (0.9 * mu_r).atan();
    let (x1, x2, v) = on_a_slope(theta, mu_r, 0.2, 0.5);
    println!(
        "tan(theta) = 0.9 mu_r: {x1:.4e} m after 0.2 s, {x2:.4e} m after 0.5 s, v {v:.2e} m/s"
    );
    assert!(x2.abs() < 1e-3, "rolled {x2} m down the slope");
    assert!(
        (x2 - x1).abs() < 1e-3 * x2.abs() && v.abs() < 1e-6,
        "still moving: {x1} -> {x2}, v {v}"
    );
    // Above it the slider gives the steady torque mu_r F_n R*: rolling without slip then
    // accelerates at g (sin theta - mu_r cos theta) / 1.4 (as in the constant-torque test, with
    // the slope's g sin theta driving).
    let theta = (1.5 * mu_r).atan();
    let (t1, t2) = (0.2, 0.4);
    let (x1, x2, _) = on_a_slope(theta, mu_r, t1, t2);
    // From rest once the spring has yielded (within its first few ms), x = x0 + a t^2 / 2:
    // the two displacements give a without x0's offset by the velocity's rise between them.
    let a_theory = G * (theta.sin() - mu_r * theta.cos()) / 1.4;
    let (_, x3, _) = on_a_slope(theta, mu_r, 0.2, 0.6);
    // Equal intervals: x(t + h) - 2 x(t) + x(t - h) = a h^2.
    let a = (x3 - 2.0 * x2 + x1) / (0.2 * 0.2);
    println!("tan(theta) = 1.5 mu_r: acceleration {a:.5} m/s^2, g (sin - mu_r cos)/1.4 = {a_theory:.5} (ratio {:.5})", a / a_theory);
    assert!(
        (a / a_theory - 1.0).abs() < 0.01,
        "acceleration {a} vs {a_theory}"
    );
}

/// One Mindlin–Deresiewicz step (`tangential = mindlin_deresiewicz`) of the scalar law at a
/// contact of normal z, stiffness `k` and slip limit `f_max`, displaced by `ds` along x:
/// (force along x, slip energy).
fn md_step(h: &mut grainfall::contact::History, ds: f64, k: f64, f_max: f64) -> (f64, f64) {
    use grainfall::contact::{Mindlin, TangentialModel};
    let dt = 1e-6;
    let flavour = TangentialModel::MindlinDeresiewicz.history().unwrap();
    let v = Vec3::new(ds / dt, 0.0, 0.0);
    let g = Mindlin::update_general(h, Vec3::Z, v, dt, k, f_max, flavour, 0.0, false, true);
    (g.eval.force.x, g.eval.slip_energy)
}

/// Mindlin & Deresiewicz (1953) at constant normal force N, initial tangent stiffness
/// k = 8 G* a, slip limit mu N: loading from rest follows T = mu N (1 - (1 - k s / (1.5 mu N))^1.5)
/// (full sliding at s = 1.5 mu N / k), unloading from (s_a, T_a) and reloading from
/// (-s_a, -T_a) follow the loading curve doubled (Masing): T = T_a - 2 mu N (1 - (1 - k (s_a - s)
/// / (3 mu N))^1.5), and the closed loop dissipates (Johnson 1985, Eq. 7.60, with
/// 9 mu^2 N^2 C / (10 a) = 7.2 mu^2 N^2 / k for the compliance C = 8 a / k)
/// W = 7.2 mu^2 N^2 / k [1 - (1 - x)^(5/3) - (5x/6)(1 + (1 - x)^(2/3))], x = T_a / (mu N).
///
/// Tolerances. The law advances dT/ds = k theta(T) with theta taken at the start of each step
/// (forward Euler), whose global error on a branch is at most (ds/2) k (1 - theta_end): with
/// 20000 steps per s_a and x = 0.8 (theta_end = 0.2^(1/3) = 0.58) that is 1.1e-5 mu N on
/// loading and twice that on the doubled branches; the curves are checked to 1e-4 mu N. The
/// ledger's slip energy over the loop is the trapezoidal work of that discrete path, so its
/// error is the curve error times the loop's width, 4 s_a 2e-5 mu N / W = 1e-4 of W here;
/// checked to 1e-3.
#[test]
fn mindlin_deresiewicz_follows_the_loading_unloading_curves_and_dissipates_the_hysteresis_loop() {
    let (mu_n, k) = (3.0f64, 1e6f64);
    let x = 0.8f64;
    let s_a = 1.5 * mu_n / k * (1.0 - (1.0 - x).powf(2.0 / 3.0));
    let t_a = x * mu_n;
    let n = 20000;
    let ds = s_a / n as f64;
    let mut h = grainfall::contact::History::default();
    let load = |s: f64| mu_n * (1.0 - (1.0 - k * s / (1.5 * mu_n)).powf(1.5));
    let branch = |d: f64| 2.0 * mu_n * (1.0 - (1.0 - k * d / (3.0 * mu_n)).powf(1.5));
    let mut worst: f64 = 0.0;
    let mut s = 0.0;
    for _ in 0..n {
        let (f, _) = md_step(&mut h, ds, k, mu_n);
        s += ds;
        worst = worst.max((-f - load(s)).abs());
    }
    let mut loop_slip = 0.0;
    for (sign, reference) in [(-1.0, 0), (1.0, 1)] {
        for _ in 0..2 * n {
            let (f, d) = md_step(&mut h, sign * ds, k, mu_n);
            s += sign * ds;
            loop_slip += d;
            // The force on the first body is -T.
            let t = if reference == 0 {
                t_a - branch(s_a - s)
            } else {
                -t_a + branch(s + s_a)
            };
            worst = worst.max((-f - t).abs());
        }
    }
    let w = 7.2 * mu_n * mu_n / k
        * (1.0 - (1.0 - x).powf(5.0 / 3.0) - 5.0 * x / 6.0 * (1.0 + (1.0 - x).powf(2.0 / 3.0)));
    let rel = (loop_slip - w).abs() / w;
    println!(
        "Mindlin-Deresiewicz cycle to T_a = {x} mu N: worst force error {:.2e} mu N, loop dissipation {loop_slip:.4e} J against {w:.4e} J ({rel:.1e})",
        worst / mu_n
    );
    assert!(
        worst < 1e-4 * mu_n,
        "force off the Mindlin-Deresiewicz curves by {worst} N"
    );
    assert!(
        rel < 1e-3,
        "hysteresis loop dissipates {loop_slip} J, theory {w} J"
    );
    // Below full sliding the loop closes: the force is back at -T_a.
    assert!((md_step(&mut h, 0.0, k, mu_n).0 + t_a).abs() < 1e-4 * mu_n);
}
