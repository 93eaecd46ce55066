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
//! spinning back.
//!
//! **Spring–dashpot–slider** (`sds`; LAMMPS' `rolling sds k_roll gamma_roll mu_roll`, Luding
//! 2008, Wang et al. 2015): a rolling displacement psi, rotated into the tangent plane each step
//! (its length kept) and incremented by the rolling velocity v_r = R* (w_i - w_j) x n times dt;
//! the rolling "force" F_r = -k_roll psi - gamma_roll v_r, capped at mu_r F_n as the tangential
//! force is by Coulomb (LAMMPS' rule: the spring is set so that it plus the dashpot make the
//! cap), gives the torque R* n x F_r on the first body and its opposite on the second. At rest
//! the spring holds a sphere on a slope up to tan(theta) = mu_r (the slider's limit); in steady
//! rolling the torque is mu_r F_n R*.
//!
//! The work of either model's torque is its own term of the energy ledger
//! ([`crate::pipeline::EnergyLedger::rolling`]): all of it is dissipated for the constant
//! torque; for SDS it is the dissipation plus what the rolling spring holds at that moment (it
//! gives that back, and it is nothing once the contacts have opened).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The rolling resistance of a contact model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum RollingModel {
    /// No rolling resistance (the paper's law; default).
    #[default]
    None,
    /// Constant directional torque mu_r R* F_n, limited to stop the rolling within a step.
    ConstantTorque,
    /// Spring–dashpot–slider (LAMMPS `rolling sds`): stiffness k_roll, N/m, and damping
    /// gamma_roll, N s/m; the slider is the pair's rolling friction.
    Sds {
        /// Rolling spring stiffness, N/m (> 0).
        k_roll: f64,
        /// Rolling dashpot coefficient, N s/m (>= 0).
        gamma_roll: f64,
    },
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
    (
        "sds",
        &[],
        "LAMMPS' spring-dashpot-slider: F_r = -k_roll psi - gamma_roll v_r capped at mu_r F_n, torque R* n x F_r (with k_roll, gamma_roll)",
    ),
];

impl RollingModel {
    /// Builds a model from its keyword (see [`ROLLING_MODELS`]); `sds` takes `k_roll` (N/m,
    /// > 0) and `gamma_roll` (N s/m, >= 0).
    pub fn from_name_with(name: &str, k_roll: f64, gamma_roll: f64) -> Result<RollingModel> {
        match name {
            "sds" => {
                if !(k_roll.is_finite() && k_roll > 0.0) {
                    return Err(Error::param("k_roll", k_roll, "k_roll > 0 N/m"));
                }
                if !(gamma_roll.is_finite() && gamma_roll >= 0.0) {
                    return Err(Error::param(
                        "gamma_roll",
                        gamma_roll,
                        "gamma_roll >= 0 N s/m",
                    ));
                }
                Ok(RollingModel::Sds { k_roll, gamma_roll })
            }
            other => RollingModel::from_name(other),
        }
    }

    /// Builds a model without parameters from its keyword (see [`ROLLING_MODELS`]; `sds` needs
    /// [`RollingModel::from_name_with`]).
    pub fn from_name(name: &str) -> Result<RollingModel> {
        match name {
            "none" => Ok(RollingModel::None),
            "constant-torque" | "cdt" | "constant_torque" => Ok(RollingModel::ConstantTorque),
            "sds" => Err(Error::param(
                "rolling",
                "sds",
                "sds with k_roll and gamma_roll (--k-roll, --gamma-roll; physics.k_roll, physics.gamma_roll)",
            )),
            other => Err(Error::param(
                "rolling",
                other,
                &format!("one of {}", crate::contact::keywords(ROLLING_MODELS)),
            )),
        }
    }

    /// The keyword of this model.
    pub fn name(&self) -> &'static str {
        match self {
            RollingModel::None => "none",
            RollingModel::ConstantTorque => "constant-torque",
            RollingModel::Sds { .. } => "sds",
        }
    }
}

/// The SDS law for one contact: (torque on the first body, N m; the new rolling displacement,
/// m) from the rolling displacement `psi` (m), the relative spin `w_rel` (rad/s), the unit
/// normal `n`, rolling friction `mu_r`, effective radius `r_eff` (m), normal force `f_n` (N),
/// `k_roll` (N/m), `gamma_roll` (N s/m) and step `dt` (s). Written operation for operation as
/// the batched kernel.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn sds(
    psi: crate::math::Vec3,
    w_rel: crate::math::Vec3,
    n: crate::math::Vec3,
    mu_r: f64,
    r_eff: f64,
    f_n: f64,
    k_roll: f64,
    gamma_roll: f64,
    dt: f64,
) -> (crate::math::Vec3, crate::math::Vec3) {
    let v_r = w_rel.cross(n) * r_eff;
    let psi0 = crate::contact::tangential::rotate_into_plane(psi, n);
    let psi1 = psi0 + v_r * dt;
    let f = psi1 * (-k_roll) - v_r * gamma_roll;
    let cap = mu_r * f_n;
    let f2 = f.norm2();
    let (psi, f) = if f2 > cap * cap {
        let f = f * (cap / f2.sqrt());
        ((f + v_r * gamma_roll) / (-k_roll), f)
    } else {
        (psi1, f)
    };
    (n.cross(f) * r_eff, psi)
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
