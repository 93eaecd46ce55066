//! Tangential contact laws: the spring-slider in the contact plane.
//!
//! Simplified Mindlin (Mindlin 1949, initial tangent stiffness; paper Eq. 2, spec section 2):
//! k_t = 8 G* a, which for two like spheres is k_n 2(1-nu)/(2-nu). The history is the
//! tangential displacement xi of sphere i relative to its partner, and F_t = -k_t(a) xi, so the
//! elastic energy is |F_t|^2 / (2 k_t) whatever the load path. Each step xi is rotated into the
//! current tangent plane (its length kept), incremented by the relative tangential velocity
//! times dt, and capped by Coulomb's law |F_t| <= mu F_n; the energy the slider takes is the
//! friction dissipation.

use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// Result of one tangential update.
#[derive(Clone, Copy, Debug)]
pub struct TangentialEval {
    /// Tangential force on sphere i, N.
    pub force: Vec3,
    /// Energy dissipated by sliding during this step, J (>= 0).
    pub slip_energy: f64,
}

/// The simplified Mindlin law with an incremental displacement history and a Coulomb slider.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mindlin;

impl Mindlin {
    /// Tangent stiffness k_t, N/m, from the normal stiffness `k_n` and the pair moduli:
    /// k_t = 8 G* a = k_n 4 G*/E* (for Hertz, where k_n = 2 E* a).
    #[inline(always)]
    pub fn stiffness(k_n: f64, e_star: f64, g_star: f64) -> f64 {
        k_n * 4.0 * g_star / e_star
    }

    /// Advances the history `xi` (m) by one step of `dt` (s) with relative tangential velocity
    /// `v_t` (m/s) at a contact of unit normal `n`, stiffness `k_t` (N/m) and slip limit
    /// `f_max` = mu F_n (N).
    #[inline(always)]
    pub fn update(xi: &mut Vec3, n: Vec3, v_t: Vec3, dt: f64, k_t: f64, f_max: f64) -> TangentialEval {
        // Rotate the old displacement into the current tangent plane, keeping its length, so
        // a rolling or turning contact neither gains nor loses stored energy.
        let len2 = xi.norm2();
        let mut x = *xi;
        if len2 > 0.0 {
            let p = x - n * x.dot(n);
            let p2 = p.norm2();
            x = if p2 > 0.0 { p * (len2 / p2).sqrt() } else { Vec3::ZERO };
        }
        x += v_t * dt;
        let mut f = x * (-k_t);
        let f2 = f.norm2();
        let mut slip_energy = 0.0;
        if f2 > f_max * f_max {
            let fmag = f2.sqrt();
            let scale = if fmag > 0.0 { f_max / fmag } else { 0.0 };
            let x_capped = x * scale;
            slip_energy = 0.5 * k_t * (x.norm2() - x_capped.norm2());
            x = x_capped;
            f *= scale;
        }
        *xi = x;
        TangentialEval { force: f, slip_energy }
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
        let mut xi = Vec3::new(1e-6, 0.0, 1e-7);
        let n = Vec3::Z;
        let _ = Mindlin::update(&mut xi, n, Vec3::ZERO, 1e-6, 1e5, 1e9);
        assert!(xi.z.abs() < 1e-20);
        assert!((xi.norm() - (1e-12f64 + 1e-14).sqrt()).abs() < 1e-18);
    }

    #[test]
    fn coulomb_cap_limits_force_and_reports_slip_energy() {
        let mut xi = Vec3::ZERO;
        let k = 1e6;
        let fmax = 0.5;
        // displacement 1e-6 m -> trial force 1 N, capped at 0.5 N.
        let e = Mindlin::update(&mut xi, Vec3::Z, Vec3::new(1.0, 0.0, 0.0), 1e-6, k, fmax);
        assert!((e.force.norm() - fmax).abs() < 1e-12);
        let expected = 0.5 * k * (1e-12 - 0.25e-12);
        assert!((e.slip_energy - expected).abs() < 1e-15);
        assert!((xi.norm() - 0.5e-6).abs() < 1e-18);
    }
}
