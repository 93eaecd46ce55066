//! Rolling resistance: a torque against the relative rolling of two bodies in contact, which
//! stands in for the shape of real grains (EDEM users calibrate it most often).
//!
//! **Constant directional torque** (`constant-torque`; EDEM's standard rolling friction, Ai et
//! al. 2011's model A): M_r = -mu_r R* F_n w_r / |w_r| on the first body (the opposite on the
//! second), with w_r the rolling part of the relative spin, (w_i - w_j) less its component
//! along the normal (twisting is not resisted), mu_r the pair's rolling friction
//! ([`crate::material::Material::rolling_friction`]), F_n the normal force.
//!
//! A torque of constant size reverses a small spin within one step and then chatters about
//! rest. The regularisation used here has no parameter: the torque is limited to what stops the
//! relative rolling within the step, |M_r| <= I* |w_r| / dt, with I* = I_i I_j / (I_i + I_j)
//! (the sphere's I against a wall), so a contact that stops rolling stays at rest instead of
//! spinning back. Its work is its own term of the energy ledger
//! ([`crate::pipeline::EnergyLedger::rolling`]).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The rolling resistance of a contact model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RollingModel {
    /// No rolling resistance (the paper's law; default).
    #[default]
    None,
    /// Constant directional torque mu_r R* F_n, limited to stop the rolling within a step.
    ConstantTorque,
}

/// The rolling resistance models by keyword, as scenario files, `--rolling` and Python take
/// them: (keyword, aliases, what it is).
pub const ROLLING_MODELS: &[(&str, &[&str], &str)] = &[
    ("none", &[], "no rolling resistance (the paper's law)"),
    (
        "constant-torque",
        &["cdt", "constant_torque"],
        "EDEM's rolling friction: M = -mu_r R* F_n w_r/|w_r|, at most what stops the rolling within a step",
    ),
];

impl RollingModel {
    /// Builds a model from its keyword (see [`ROLLING_MODELS`]).
    pub fn from_name(name: &str) -> Result<RollingModel> {
        match name {
            "none" => Ok(RollingModel::None),
            "constant-torque" | "cdt" | "constant_torque" => Ok(RollingModel::ConstantTorque),
            other => Err(Error::param(
                "rolling",
                other,
                &format!(
                    "one of {}",
                    ROLLING_MODELS
                        .iter()
                        .map(|m| m.0)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )),
        }
    }

    /// The keyword of this model.
    pub fn name(&self) -> &'static str {
        match self {
            RollingModel::None => "none",
            RollingModel::ConstantTorque => "constant-torque",
        }
    }
}

/// The constant-torque law for one contact: the torque on the first body, N m, for a relative
/// spin `w_rel` = w_i - w_j (rad/s) at a contact of unit normal `n`, rolling friction `mu_r`,
/// effective radius `r_eff` (m), normal force `f_n` (N), reduced inertia `i_red` (kg m^2) and
/// step `dt` (s; 0: no limit). Written operation for operation as the batched kernel.
#[inline(always)]
pub fn constant_torque(
    w_rel: crate::math::Vec3,
    n: crate::math::Vec3,
    mu_r: f64,
    r_eff: f64,
    f_n: f64,
    i_red: f64,
    dt: f64,
) -> crate::math::Vec3 {
    let w_r = w_rel - n * w_rel.dot(n);
    let wr = w_r.norm2().sqrt();
    let m_max = mu_r * r_eff * f_n;
    let m = if dt > 0.0 {
        let m_stop = i_red * wr / dt;
        if m_stop < m_max {
            m_stop
        } else {
            m_max
        }
    } else {
        m_max
    };
    if wr > 0.0 {
        w_r * (-(m / wr))
    } else {
        crate::math::Vec3::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;

    #[test]
    fn the_torque_opposes_rolling_ignores_twist_and_stops_within_a_step() {
        let n = Vec3::Z;
        // Rolling about x at 10 rad/s, twisting about z (ignored).
        let m = constant_torque(Vec3::new(10.0, 0.0, 3.0), n, 0.1, 0.004, 2.0, 1e-9, 1e-6);
        assert!(
            (m.x + 0.1 * 0.004 * 2.0).abs() < 1e-18 && m.y == 0.0 && m.z == 0.0,
            "{m:?}"
        );
        // A slow spin: the torque only stops it (I* w / dt).
        let m = constant_torque(Vec3::new(1e-6, 0.0, 0.0), n, 0.1, 0.004, 2.0, 1e-9, 1e-6);
        assert!((m.x + 1e-9 * 1e-6 / 1e-6).abs() < 1e-24, "{m:?}");
        assert_eq!(
            constant_torque(Vec3::ZERO, n, 0.1, 0.004, 2.0, 1e-9, 1e-6),
            Vec3::ZERO
        );
        assert!(RollingModel::from_name("bogus")
            .unwrap_err()
            .to_string()
            .contains("none, constant-torque"));
    }
}
