//! Normal contact laws: the elastic repulsion along the line of centres.
//!
//! Hertz (1882), as in the paper's Eq. 1 and spec section 2:
//!
//! - force      F_n = (4/3) E* sqrt(R*) delta^(3/2)
//! - stiffness  k_n = dF_n/d(delta) = 2 E* a,  a = sqrt(R* delta) (contact radius)
//! - energy     U_n = (8/15) E* sqrt(R*) delta^(5/2) = (2/5) F_n delta
//!
//! with delta the overlap (m), E* and R* the pair's effective modulus and radius.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Elastic normal force, tangent stiffness and stored energy of one contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalEval {
    /// Repulsive force, N (>= 0).
    pub force: f64,
    /// Tangent stiffness dF/d(delta), N/m.
    pub stiffness: f64,
}

/// The Hertz law for elastic spheres; its only parameters are the pair's E* and R*.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Hertz;

impl Hertz {
    /// Force and stiffness at overlap `delta` (m, > 0) for effective modulus `e_star` (Pa) and
    /// effective radius `r_eff` (m).
    #[inline(always)]
    pub fn eval(e_star: f64, r_eff: f64, delta: f64) -> NormalEval {
        let a = (r_eff * delta).sqrt();
        NormalEval {
            force: (4.0 / 3.0) * e_star * a * delta,
            stiffness: 2.0 * e_star * a,
        }
    }

    /// Elastic energy stored at overlap `delta`, J: (8/15) E* sqrt(R*) delta^(5/2), written
    /// as (8/15) E* sqrt(R* delta) delta^2: the square root that [`Hertz::eval`] takes, where
    /// a call of `powf` per contact was most of an energy report's time.
    #[inline]
    pub fn energy(e_star: f64, r_eff: f64, delta: f64) -> f64 {
        (8.0 / 15.0) * e_star * (r_eff * delta).sqrt() * (delta * delta)
    }
}

/// A linear (Hooke) spring of fixed stiffness, N/m: F = k delta. Not the paper's law; kept as
/// a reference model whose damped impact has a closed-form restitution.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hooke {
    /// Spring stiffness, N/m (> 0).
    pub stiffness: f64,
}

impl Hooke {
    /// A linear spring; rejects a stiffness that is not positive and finite.
    pub fn new(stiffness: f64) -> Result<Hooke> {
        if !(stiffness.is_finite() && stiffness > 0.0) {
            return Err(Error::param("normal.stiffness", stiffness, "k > 0 N/m"));
        }
        Ok(Hooke { stiffness })
    }
}

/// The normal law of a contact model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum NormalModel {
    /// Hertz, the paper's law (default).
    Hertz(Hertz),
    /// Linear spring, for reference tests.
    Hooke(Hooke),
}

impl Default for NormalModel {
    fn default() -> Self {
        NormalModel::Hertz(Hertz)
    }
}

impl NormalModel {
    /// Force and stiffness at overlap `delta` (> 0).
    #[inline(always)]
    pub fn eval(&self, e_star: f64, r_eff: f64, delta: f64) -> NormalEval {
        match self {
            NormalModel::Hertz(_) => Hertz::eval(e_star, r_eff, delta),
            NormalModel::Hooke(h) => NormalEval {
                force: h.stiffness * delta,
                stiffness: h.stiffness,
            },
        }
    }

    /// Elastic energy stored at overlap `delta`, J.
    pub fn energy(&self, e_star: f64, r_eff: f64, delta: f64) -> f64 {
        match self {
            NormalModel::Hertz(_) => Hertz::energy(e_star, r_eff, delta),
            NormalModel::Hooke(h) => 0.5 * h.stiffness * delta * delta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hertz_stiffness_is_the_derivative_of_the_force() {
        let (e, r, d) = (3.9e10, 2e-3, 1e-6);
        let h = 1e-12;
        let fd = (Hertz::eval(e, r, d + h).force - Hertz::eval(e, r, d - h).force) / (2.0 * h);
        let k = Hertz::eval(e, r, d).stiffness;
        assert!((fd - k).abs() / k < 1e-6, "{fd} vs {k}");
    }

    #[test]
    fn hertz_energy_is_two_fifths_force_times_overlap() {
        let (e, r, d) = (3.9e10, 2e-3, 1e-6);
        let u = Hertz::energy(e, r, d);
        let f = Hertz::eval(e, r, d).force;
        assert!((u - 0.4 * f * d).abs() / u < 1e-12);
    }
}
