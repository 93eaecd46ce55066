//! The optional adaptive time step: dt from the current largest contact stiffness and the
//! fastest approach, bounded above by a set fraction of the Rayleigh time.
//!
//! Two limits, each a fraction of a time scale of the present state:
//!
//! - the period of the stiffest contact, T = 2 pi sqrt(m*/k) with k the largest current normal
//!   tangent stiffness and m* = m/2 of the lightest sphere it acts on (conservative for walls);
//! - the Hertz contact time of the fastest possible new impact, t_c = 2.87 (m*² / (R* E*² v))^(1/5)
//!   with v twice the largest sphere speed, m* and R* of two of the smallest spheres and the
//!   stiffest E* of the material table (Johnson 1985, section 11.4).
//!
//! The step may shrink at once but grows by at most [`GROWTH`] per step, so the velocity-Verlet
//! steps change smoothly. With the defaults dt takes 1/50 of the period and 1/20 of the
//! contact time. Measured (tests/adaptive_dt.rs): in a collisional pour of soft spheres a fixed
//! 0.2 t_R is already about 1/27 of the period and 1/10 of the contact time, and the adaptive
//! step needs more steps than it for no more energy drift; in a dense, lightly loaded packing
//! (the paper's settled samples: contacts far softer than t_R assumes) it grows to its bound.

use crate::error::{Error, Result};
use crate::material::PairProps;
use crate::sim::Simulation;
use crate::walls::WallMaterial;

/// Largest relative growth of dt from one step to the next.
pub const GROWTH: f64 = 1.02;
/// Default fraction of the period of the stiffest contact that dt may take.
pub const PERIOD_RESOLUTION: f64 = 1.0 / 50.0;
/// Default fraction of the Hertz contact time of the fastest possible impact that dt may take.
pub const IMPACT_RESOLUTION: f64 = 1.0 / 20.0;

/// Settings and constants of an adaptive time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveDt {
    /// Upper bound of dt, s.
    pub dt_max: f64,
    /// Lower bound of dt, s (a floor against a runaway stiffness; 1e-3 dt_max).
    pub dt_min: f64,
    /// Fraction of the period of the stiffest contact that dt may take.
    pub period_resolution: f64,
    /// Fraction of the Hertz contact time of the fastest possible impact that dt may take.
    pub impact_resolution: f64,
    /// (m*² / (R* E*²))^(1/5) of the most demanding pair, s m^(1/5) / s^(1/5).
    impact: f64,
}

impl AdaptiveDt {
    /// An adaptive step for `sim`'s spheres and materials, bounded by `max_fraction` of the
    /// Rayleigh time (0 < max_fraction <= 1).
    pub fn new(sim: &Simulation, max_fraction: f64) -> Result<AdaptiveDt> {
        if !(max_fraction.is_finite() && max_fraction > 0.0 && max_fraction <= 1.0) {
            return Err(Error::param(
                "adaptive_dt_max_fraction",
                max_fraction,
                "0 < dt_max/t_R <= 1",
            ));
        }
        let t_r = sim.rayleigh_time();
        if !t_r.is_finite() {
            return Err(Error::Other("adaptive time step: no spheres yet".into()));
        }
        let p = &sim.particles;
        let m_min = p.mass.iter().copied().fold(f64::INFINITY, f64::min);
        let r_min = p.radius.iter().copied().fold(f64::INFINITY, f64::min);
        let mut e_max = 0.0f64;
        for a in &sim.materials {
            for b in &sim.materials {
                e_max = e_max.max(PairProps::between(a, b).e_star);
            }
            e_max = e_max.max(WallMaterial::Rigid.pair_props(a).e_star);
        }
        let (m_eff, r_eff) = (0.5 * m_min, 0.5 * r_min);
        let dt_max = max_fraction * t_r;
        Ok(AdaptiveDt {
            dt_max,
            dt_min: 1e-3 * dt_max,
            period_resolution: PERIOD_RESOLUTION,
            impact_resolution: IMPACT_RESOLUTION,
            impact: (m_eff * m_eff / (r_eff * e_max * e_max)).powf(0.2),
        })
    }

    /// The next step from the current one, the largest stiffness over mass `k_over_m` (1/s²)
    /// and the largest squared speed `v2` (m²/s²).
    pub fn next_dt(&self, dt: f64, k_over_m: f64, v2: f64) -> f64 {
        let mut target = self.dt_max;
        if k_over_m > 0.0 {
            // k/m of the sphere, so k/m* = 2 k/m for a pair of equal spheres.
            let period = 2.0 * std::f64::consts::PI / (2.0 * k_over_m).sqrt();
            target = target.min(self.period_resolution * period);
        }
        if v2 > 0.0 {
            let t_c = 2.868 * self.impact * (2.0 * v2.sqrt()).powf(-0.2);
            target = target.min(self.impact_resolution * t_c);
        }
        target.min(dt * GROWTH).clamp(self.dt_min, self.dt_max)
    }
}
