//! Damping models: where the energy of a collision goes besides friction.
//!
//! **The paper's model** (Eqs. 3–5, spec section 3), [`MassProportional`]: a dashpot on each
//! particle's own velocity, c = 2 beta sqrt(m k), with k the largest current normal tangent
//! stiffness among the particle's contacts (walls included). It acts on the absolute velocity
//! (F = -c v) and, unless switched off, on the spin (M = -c (I/m) omega), and only while the
//! particle touches something: in free fall there is no damping. This is the classic
//! mass-proportional (Rayleigh alpha) damping of TRUBAL-style codes.
//!
//! **Contact dashpot** ([`ContactDashpot`]): a viscous force on the relative normal velocity at
//! each contact, c_n = 2 beta sqrt(m k_n) (Tsuji et al. 1992 with the Hertz k_n), with m the
//! pair's reduced mass m* (default) or the particle mass (the spec's reading (d)).
//!
//! **None**: no damping.
//!
//! **Local damping** ([`LocalDamping`]): Cundall's non-viscous damping of quasi-static
//! preparation, F_d = -alpha |F| sign(v) on each component of a sphere's force (and likewise on
//! its torque and spin), as PFC's local damping and Yade's `NewtonIntegrator.damping`. It is
//! not a model of a material: it takes the energy of the oscillations that keep a packing from
//! settling, and acts only during a preparation (`preparation.local_damping`); drops never
//! have it.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Which stiffness the paper's model uses for k.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub enum StiffnessSource {
    /// The largest current normal tangent stiffness among the particle's contacts (default).
    #[default]
    Current,
    /// A fixed reference stiffness, N/m (the spec's reading (a)).
    Fixed(f64),
}

/// The paper's mass-proportional damping on a particle's absolute velocity and spin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MassProportional {
    /// Damping ratio beta (0 <= beta <= 1).
    pub beta: f64,
    /// Whether the spin is damped too (the spec's reading (b) switches it off).
    pub rotation: bool,
    /// Which stiffness k is.
    pub stiffness: StiffnessSource,
}

impl MassProportional {
    /// The paper's model as read by the spec: current stiffness, rotation damped.
    pub fn new(beta: f64) -> Result<MassProportional> {
        check_beta(beta)?;
        Ok(MassProportional {
            beta,
            rotation: true,
            stiffness: StiffnessSource::Current,
        })
    }

    /// Dashpot coefficient c = 2 beta sqrt(m k), kg/s, for a particle of mass `m` (kg) whose
    /// stiffest contact has `k_max` (N/m); zero without contact (`k_max == 0`).
    #[inline(always)]
    pub fn coefficient(&self, m: f64, k_max: f64) -> f64 {
        if k_max <= 0.0 {
            return 0.0;
        }
        let k = match self.stiffness {
            StiffnessSource::Current => k_max,
            StiffnessSource::Fixed(k) => k,
        };
        2.0 * self.beta * (m * k).sqrt()
    }
}

/// Cundall's local damping: on each component of a sphere's resultant force F (contacts, walls
/// and gravity, before any other damping) a force -alpha |F| sign(v), with v the velocity at
/// the half step; likewise for the torque against the spin. It removes the fraction alpha of the
/// work of the resultant where the resultant speeds a sphere up and gives it back where it
/// slows the sphere down, so a static packing (F = 0) feels nothing.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocalDamping {
    /// The fraction alpha, 0 < alpha < 1 (PFC's default is 0.7, Yade's 0.2).
    pub alpha: f64,
}

impl LocalDamping {
    /// The damping of `alpha`: None for 0 (no local damping); an error outside 0 <= alpha < 1.
    pub fn new(alpha: f64) -> Result<Option<LocalDamping>> {
        if !(alpha.is_finite() && (0.0..1.0).contains(&alpha)) {
            return Err(Error::Other(format!(
                "local damping {alpha} is out of range (allowed: 0 <= alpha < 1)"
            )));
        }
        Ok((alpha > 0.0).then_some(LocalDamping { alpha }))
    }

    /// The damping force (or torque) component for a resultant component `f` and a velocity
    /// (or spin) component `v`: -alpha |f| sign(v), zero where v is zero. The reference for
    /// the integrator's kernel, which computes the same bits.
    #[inline(always)]
    pub fn component(&self, f: f64, v: f64) -> f64 {
        let a = self.alpha * f.abs();
        if v > 0.0 {
            -a
        } else if v < 0.0 {
            a
        } else {
            0.0
        }
    }
}

/// Which mass a contact dashpot uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum DashpotMass {
    /// The reduced mass m* = m1 m2/(m1 + m2) (Tsuji's form, default).
    #[default]
    Reduced,
    /// The particle mass: the mean of the two masses, or the sphere's mass against a wall.
    Particle,
}

/// A viscous dashpot on the relative normal velocity of each contact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactDashpot {
    /// Damping ratio beta (0 <= beta <= 1).
    pub beta: f64,
    /// Which mass enters c_n.
    pub mass: DashpotMass,
}

impl ContactDashpot {
    /// Tsuji's form with the reduced mass.
    pub fn new(beta: f64) -> Result<ContactDashpot> {
        check_beta(beta)?;
        Ok(ContactDashpot {
            beta,
            mass: DashpotMass::Reduced,
        })
    }

    /// Dashpot coefficient c_n = 2 beta sqrt(m k_n), kg/s.
    #[inline(always)]
    pub fn coefficient(&self, m_reduced: f64, m_particle: f64, k_n: f64) -> f64 {
        let m = match self.mass {
            DashpotMass::Reduced => m_reduced,
            DashpotMass::Particle => m_particle,
        };
        2.0 * self.beta * (m * k_n).sqrt()
    }
}

/// The damping models by keyword, as scenario files, `--damping` and Python take them:
/// (keyword, aliases, what it is). [`DampingModel::from_name`] builds each; a new model is a
/// variant, its arm there and its row here.
pub const DAMPING_MODELS: &[(&str, &[&str], &str)] = &[
    (
        "paper",
        &["mass", "mass-proportional"],
        "the paper's mass-proportional damping: c = 2 beta sqrt(m k) on the absolute velocity and spin of each sphere that touches something",
    ),
    ("paper-no-rotation", &[], "as paper, spin undamped"),
    (
        "tsuji",
        &["dashpot"],
        "Tsuji dashpot on the relative normal velocity, c_n = 2 beta sqrt(m* k_n)",
    ),
    (
        "tsuji-particle-mass",
        &[],
        "as tsuji, with the particle mass instead of m*",
    ),
    ("none", &[], "no damping"),
];

/// The keywords of [`DAMPING_MODELS`], comma-separated (for messages naming what is allowed).
pub fn damping_names() -> String {
    crate::contact::keywords(DAMPING_MODELS)
}

/// The damping law of a contact model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum DampingModel {
    /// The paper's mass-proportional damping (default, beta 0.002).
    Paper(MassProportional),
    /// A contact dashpot on the relative normal velocity.
    Tsuji(ContactDashpot),
    /// No damping.
    None,
}

impl Default for DampingModel {
    fn default() -> Self {
        DampingModel::Paper(MassProportional {
            beta: 0.002,
            rotation: true,
            stiffness: StiffnessSource::Current,
        })
    }
}

impl DampingModel {
    /// Builds a model from its keyword (`paper`, `tsuji`, `none`) and beta.
    pub fn from_name(name: &str, beta: f64) -> Result<DampingModel> {
        match name {
            "paper" | "mass" | "mass-proportional" => {
                Ok(DampingModel::Paper(MassProportional::new(beta)?))
            }
            "tsuji" | "dashpot" => Ok(DampingModel::Tsuji(ContactDashpot::new(beta)?)),
            "tsuji-particle-mass" => {
                let mut d = ContactDashpot::new(beta)?;
                d.mass = DashpotMass::Particle;
                Ok(DampingModel::Tsuji(d))
            }
            "paper-no-rotation" => {
                let mut d = MassProportional::new(beta)?;
                d.rotation = false;
                Ok(DampingModel::Paper(d))
            }
            "none" => Ok(DampingModel::None),
            other => Err(Error::param(
                "damping",
                other,
                &format!("one of {}", damping_names()),
            )),
        }
    }

    /// The contact dashpot of this model, if it has one: the contact laws add it to the
    /// normal force.
    #[inline]
    pub fn contact_dashpot(&self) -> Option<ContactDashpot> {
        match self {
            DampingModel::Tsuji(d) => Some(*d),
            _ => None,
        }
    }

    /// The particle damping of this model, if it has one: the gather applies it to each
    /// sphere's velocity and spin.
    #[inline]
    pub fn particle_damping(&self) -> Option<MassProportional> {
        match self {
            DampingModel::Paper(d) => Some(*d),
            _ => None,
        }
    }

    /// The damping ratio beta (0 for `None`).
    pub fn beta(&self) -> f64 {
        match self {
            DampingModel::Paper(d) => d.beta,
            DampingModel::Tsuji(d) => d.beta,
            DampingModel::None => 0.0,
        }
    }

    /// Sets beta (rejects values outside 0..=1); does nothing for `None`.
    pub fn set_beta(&mut self, beta: f64) -> Result<()> {
        check_beta(beta)?;
        match self {
            DampingModel::Paper(d) => d.beta = beta,
            DampingModel::Tsuji(d) => d.beta = beta,
            DampingModel::None => {}
        }
        Ok(())
    }
}

fn check_beta(beta: f64) -> Result<()> {
    if beta.is_finite() && (0.0..=1.0).contains(&beta) {
        Ok(())
    } else {
        Err(Error::param("beta", beta, "0 <= beta <= 1"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_damping_is_off_without_contact() {
        let d = MassProportional::new(0.1).unwrap();
        assert_eq!(d.coefficient(1.0, 0.0), 0.0);
        assert!((d.coefficient(2.0, 8.0) - 0.8).abs() < 1e-15);
    }

    #[test]
    fn negative_beta_is_rejected() {
        let e = DampingModel::from_name("paper", -0.1).unwrap_err();
        assert!(e.to_string().contains("beta"));
        assert!(DampingModel::from_name("bogus", 0.1).is_err());
    }

    #[test]
    fn every_listed_keyword_and_alias_builds_its_model() {
        for &(name, aliases, _) in DAMPING_MODELS {
            let m = DampingModel::from_name(name, 0.01).unwrap();
            for a in aliases {
                assert_eq!(DampingModel::from_name(a, 0.01).unwrap(), m, "{a}");
            }
        }
        let e = DampingModel::from_name("bogus", 0.1)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("paper, paper-no-rotation, tsuji, tsuji-particle-mass, none"),
            "{e}"
        );
    }
}
