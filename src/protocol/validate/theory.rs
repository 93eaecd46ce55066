//! The closed forms the tests compare with and the bounds of their regimes: where grainfall's
//! contact slides throughout an impact (so that the rigid-body impulse solution holds), the
//! torque arm of a sliding contact, the share of the impulse an initial stick withholds, and
//! the rigid-body oblique impact.

use crate::protocol::impact::{hertz_overlap_weight, ImpactResult};

/// The normalised slip psi = u/(mu Vn) above which grainfall's contact slides throughout the
/// impact, so that the rigid-body gross-sliding results hold exactly (up to the lever arm R -
/// delta and the time step).
///
/// Derivation, for the simplified Mindlin spring (F_t = k_t xi, k_t = kappa k_n, k_n the Hertz
/// tangent stiffness, F_n = (2/3) k_n delta): while sliding, the spring sits at the Coulomb cap
/// xi_c = mu F_n / k_t = (2 mu / (3 kappa)) delta, and the slip rate is u - d(xi_c)/dt. The
/// rigid-body slip falls as the normal impulse grows: u(t) = mu Vn (psi - 3.5 J_n(t)/(m* Vn)),
/// with J_n = m* (Vn + s Vn) in restitution, s = |d delta/dt| / Vn rising from 0 to e.
/// - loading: d(xi_c)/dt <= (2 mu/(3 kappa)) Vn and u >= mu Vn (psi - 3.5), so sliding goes on
///   if psi > 3.5 + 2/(3 kappa);
/// - restitution: d(xi_c)/dt = -(2 mu/(3 kappa)) s Vn, so sliding goes on while
///   psi - 3.5 (1 + s) > -(2/(3 kappa)) s, i.e. up to separation if
///   psi > 3.5 (1 + e) - 2 e / (3 kappa).
///
/// Between psi_g and the rigid-body limit 3.5 (1 + e) the slider still slides at separation
/// although the rigid contact point has reversed: J_t = mu J_n holds and the rebound angle is
/// negative. (Below psi_g the contact sticks for a while and the impulse is smaller.)
pub fn psi_gross(kappa: f64, e: f64) -> f64 {
    let loading = 3.5 + 2.0 / (3.0 * kappa);
    let unloading = 3.5 * (1.0 + e) - 2.0 * e / (3.0 * kappa);
    loading.max(unloading)
}

/// The torque arm of a sliding contact over the radius, averaged over the impact with the
/// tangential force as weight. grainfall applies the tangential force at the contact point,
/// R - delta from the centre on a rigid plane (R - delta/2 for two spheres: `share` = 1 or
/// 1/2), where the rigid-body theory has R. With F_t = mu F_n and the Hertz impact,
/// int F_n delta dt / int F_n dt = delta_max int_0^1 sqrt(1 - x^(5/2)) dx (by parts:
/// int m delta'' delta dt = -m int delta'^2 dt, and delta'^2 = V^2 (1 - (delta/delta_max)^(5/2))),
/// so the arm is R (1 - 0.8176 share delta_max / R). Exact for an elastic impact; for the
/// damped impacts of the benchmark (delta_max/R <= 0.3%) the correction itself is below 0.25%.
pub fn arm_factor(delta_max: f64, r: f64, share: f64) -> f64 {
    1.0 - hertz_overlap_weight() * share * delta_max / r
}

/// Upper bound on the share of the rigid-body tangential impulse mu J_n that an initial stick
/// withholds, for a slip speed `u0` (m/s), from a traced frictionless impact `normal` of the
/// same bodies: with a contact dashpot inside the Coulomb cap, mu (F_el + c d(delta)/dt), the
/// cap of the spring's displacement, xi_c = mu F_n / k_t, starts infinite (c grows only like
/// k_n^(1/2), F_el like k_n^3) and the contact sticks until u0 t reaches xi_c(t) at t1. Before
/// t1 the tangential force is between 0 and mu F_n, so the impulse falls short of mu J_n by at
/// most mu J_n(t1): the bound is J_n(t1) / J_n. Without a dashpot xi_c = (2 mu/(3 kappa))
/// delta and the bound is 0 for u0/(mu Vn) > 2/(3 kappa).
pub fn stick_bound(
    normal: &ImpactResult,
    e_star: f64,
    r_eff: f64,
    mu: f64,
    kappa: f64,
    u0: f64,
) -> f64 {
    let tr = &normal.trace;
    let mut jn = Vec::with_capacity(tr.len());
    let mut acc = 0.0;
    let mut prev = (0.0, 0.0);
    for p in tr {
        acc += 0.5 * (p.normal_force_n + prev.1) * (p.t_s - prev.0);
        prev = (p.t_s, p.normal_force_n);
        jn.push(acc);
    }
    let total = acc;
    for (k, p) in tr.iter().enumerate() {
        let k_n = 2.0 * e_star * (r_eff * p.overlap_m).sqrt();
        let xi_c = mu * p.normal_force_n / (kappa * k_n);
        if u0 * p.t_s >= xi_c {
            return if k == 0 { 0.0 } else { jn[k - 1] / total };
        }
    }
    1.0
}

/// Rigid-body values of an oblique plane impact in gross sliding, for incident angle `theta`
/// (deg), speed `v`, friction `mu`, restitution `e`, radius `r`, torque arm over radius `arm`
/// (1 for the textbook solution, see [`arm_factor`]): (tangential restitution, rebound spin
/// rad/s, contact-point rebound angle deg).
pub fn rigid_oblique(theta: f64, v: f64, mu: f64, e: f64, r: f64, arm: f64) -> (f64, f64, f64) {
    let t = theta.to_radians();
    let (vn, vt) = (v * t.cos(), v * t.sin());
    let et = 1.0 - mu * (1.0 + e) * vn / vt;
    let w = -2.5 * mu * (1.0 + e) * vn / r * arm;
    let u = vt - mu * (1.0 + e) * vn * (1.0 + 2.5 * arm);
    (et, w, u.atan2(e * vn).to_degrees())
}

/// The contact-point slip of the striker relative to the target after the impact, m/s.
pub(super) fn slip_after(r: &ImpactResult) -> f64 {
    r.rebound_angle_deg.to_radians().tan() * r.restitution * (r.normal_speed_m_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gross_sliding_starts_before_the_rigid_transition() {
        // For kappa = 0.87, e = 0.98: max(3.5 + 0.766, 6.93 - 0.751) = 6.179 < 3.5 (1 + e).
        let k = 0.87;
        let psi = psi_gross(k, 0.98);
        assert!((psi - (3.5 * 1.98 - 2.0 * 0.98 / (3.0 * k))).abs() < 1e-12);
        assert!(psi < 3.5 * 1.98);
        // Elastic and frictionless limits: e = 0 leaves only the loading condition.
        assert!((psi_gross(k, 0.0) - (3.5 + 2.0 / (3.0 * k))).abs() < 1e-12);
    }
}
