//! Tangential contact laws: the spring-slider in the contact plane.
//!
//! Simplified Mindlin (Mindlin 1949, initial tangent stiffness; paper Eq. 2, spec section 2):
//! k_t = 8 G* a, which for two like spheres is k_n 2(1-nu)/(2-nu). The history is the
//! tangential displacement xi of sphere i relative to its partner, and F_t = -k_t(a) xi, so the
//! elastic energy is |F_t|^2 / (2 k_t) whatever the load path. Each step xi is rotated into the
//! current tangent plane (its length kept), incremented by the relative tangential velocity
//! times dt, and capped by Coulomb's law |F_t| <= mu F_n; the energy the slider takes is the
//! friction dissipation.

use crate::contact::history::History;
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// Result of one tangential update.
#[derive(Clone, Copy, Debug)]
pub struct TangentialEval {
    /// Tangential force on sphere i, N.
    pub force: Vec3,
    /// Energy dissipated by sliding during this step, J (>= 0).
    pub slip_energy: f64,
    /// Energy the spring gained because its stiffness changed at fixed displacement,
    /// (k_new - k_old) |xi|^2 / 2, J. The simplified Mindlin law with k_t following the contact
    /// radius is not conservative; this term is what closes the energy balance.
    pub stiffening_energy: f64,
}

/// The simplified Mindlin law with an incremental displacement history and a Coulomb slider.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mindlin;

impl Mindlin {
    /// Tangent stiffness k_t, N/m, from the normal stiffness `k_n` and the pair's
    /// `kt_over_kn` = 4 G*/E*: k_t = 8 G* a = k_n 4 G*/E* (for Hertz, where k_n = 2 E* a).
    #[inline(always)]
    pub fn stiffness(k_n: f64, kt_over_kn: f64) -> f64 {
        k_n * kt_over_kn
    }

    /// Advances the history `hist` by one step of `dt` (s) with relative tangential velocity
    /// `v_t` (m/s) at a contact of unit normal `n`, stiffness `k_t` (N/m) and slip limit
    /// `f_max` = mu F_n (N).
    ///
    /// Energy bookkeeping. Velocity Verlet does trapezoidal work on each step's displacement
    /// ds, so the spring takes W = (k_old x_old + k x).ds / 2 from the spheres. Of W minus the
    /// change of stored energy, the part an elastic step would also show is the stiffening
    /// source S = (k - k_old) x_old.(x_old + ds) / 2; the rest is the slip dissipation D
    /// (zero in an elastic step, f_max |ds| in steady sliding).
    #[inline(always)]
    pub fn update(
        hist: &mut History,
        n: Vec3,
        v_t: Vec3,
        dt: f64,
        k_t: f64,
        f_max: f64,
    ) -> TangentialEval {
        let x_old = rotate_into_plane(hist.xi, n);
        let k_old = hist.k_t;
        let ds = v_t * dt;
        let x_trial = x_old + ds;
        let mut x = x_trial;
        let mut f = x * (-k_t);
        let f2 = f.norm2();
        let stiffening_energy = 0.5 * (k_t - k_old) * x_old.dot(x_trial);
        let mut slip_energy = 0.0;
        if f2 > f_max * f_max {
            let scale = f_max / f2.sqrt();
            x *= scale;
            f *= scale;
            slip_energy = 0.5 * (x_old * k_old + x * k_t).dot(ds) - 0.5 * k_t * x.norm2()
                + 0.5 * k_old * x_old.norm2()
                + stiffening_energy;
        }
        hist.xi = x;
        hist.k_t = k_t;
        TangentialEval {
            force: f,
            slip_energy,
            stiffening_energy,
        }
    }

    /// Forgets the history of a contact that has just opened, returning the stiffening source
    /// of that last step (the spring's stored energy that vanishes with it, less the work of
    /// its last half step), J. Zero if the contact was not touching before.
    #[inline]
    pub fn release(hist: &mut History, n: Vec3, v_t: Vec3, dt: f64) -> f64 {
        let mut s = 0.0;
        if hist.k_t > 0.0 {
            let x_old = rotate_into_plane(hist.xi, n);
            s = -0.5 * hist.k_t * x_old.dot(x_old + v_t * dt);
        }
        *hist = History::default();
        s
    }
}

/// Rotates `xi` into the plane normal to `n`, keeping its length, so that a rolling or turning
/// contact neither gains nor loses stored energy.
#[inline(always)]
fn rotate_into_plane(xi: Vec3, n: Vec3) -> Vec3 {
    let len2 = xi.norm2();
    if len2 == 0.0 {
        return xi;
    }
    let p = xi - n * xi.dot(n);
    let p2 = p.norm2();
    if p2 > 0.0 {
        p * (len2 / p2).sqrt()
    } else {
        Vec3::ZERO
    }
}

/// The tangential law of a contact model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TangentialModel {
    /// Simplified Mindlin with Coulomb cap, the paper's law (default).
    Mindlin(Mindlin),
    /// No tangential force at all.
    Frictionless,
}

impl Default for TangentialModel {
    fn default() -> Self {
        TangentialModel::Mindlin(Mindlin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_into_the_tangent_plane_keeps_length() {
        let mut h = History {
            xi: Vec3::new(1e-6, 0.0, 1e-7),
            k_t: 1e5,
        };
        let e = Mindlin::update(&mut h, Vec3::Z, Vec3::ZERO, 1e-6, 1e5, 1e9);
        assert!(h.xi.z.abs() < 1e-20);
        assert!((h.xi.norm() - (1e-12f64 + 1e-14).sqrt()).abs() < 1e-18);
        assert_eq!(e.slip_energy, 0.0);
        assert_eq!(e.stiffening_energy, 0.0);
    }

    #[test]
    fn coulomb_cap_limits_force_and_reports_slip_energy() {
        let mut h = History::default();
        let k = 1e6;
        let fmax = 0.5;
        // displacement 1e-6 m -> trial force 1 N, capped at 0.5 N.
        let e = Mindlin::update(&mut h, Vec3::Z, Vec3::new(1.0, 0.0, 0.0), 1e-6, k, fmax);
        let xi = h.xi;
        assert!((e.force.norm() - fmax).abs() < 1e-12);
        // from rest: (k/2)(0 + x_c).ds - (k/2)|x_c|^2 = (k/2)(0.5e-6 * 1e-6 - 0.25e-12)
        let expected = 0.5 * k * (0.5e-12 - 0.25e-12);
        assert!((e.slip_energy - expected).abs() < 1e-15);
        assert!((xi.norm() - 0.5e-6).abs() < 1e-18);
    }
}
