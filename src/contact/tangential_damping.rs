//! Tangential damping: a dashpot on the relative tangential velocity of each contact, acting
//! inside the Coulomb cap (the spring plus dashpot force is what the cap limits, as in LAMMPS'
//! `tangential mindlin` with a nonzero `x_gammat`, and in EDEM's Hertz–Mindlin).
//!
//! Two forms:
//!
//! - **`x_gammat`** (LAMMPS): eta_t = x_gammat eta_n, with eta_n the contact's normal dashpot
//!   coefficient (so it needs a contact dashpot: `damping = "tsuji"`).
//! - **`tsuji`** (EDEM's Hertz–Mindlin, Tsuji et al. 1992): eta_t = 2 beta_t sqrt(m k_t), the
//!   normal dashpot's form on the tangential stiffness k_t = 8 G* a, with m the mass the
//!   normal dashpot uses (m* by default). EDEM writes it
//!   c_t = 2 sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2) sqrt(m* k_t); so beta_t defaults to the
//!   damping's beta (EDEM damps both directions with one restitution), and a tangential
//!   restitution e gives beta_t = sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2)
//!   ([`beta_from_restitution`]).
//!
//! The dashpot's work is its own term of the energy ledger
//! ([`crate::pipeline::EnergyLedger::tangential_damping`]).

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// The tangential dashpot of a contact model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum TangentialDamping {
    /// No tangential damping (the paper's law; default).
    #[default]
    None,
    /// LAMMPS' form: eta_t = x_gammat eta_n (x_gammat >= 0).
    XGammat(f64),
    /// EDEM's (Tsuji's) form: eta_t = 2 beta_t sqrt(m k_t); `None`: beta_t is the damping
    /// model's beta.
    Tsuji(Option<f64>),
}

/// The tangential damping forms by keyword, as scenario files, `--tangential-damping` and
/// Python take them: (keyword, aliases, what it is).
pub const TANGENTIAL_DAMPING_MODELS: &[(&str, &[&str], &str)] = &[
    ("none", &[], "no tangential damping (the paper's law)"),
    (
        "x_gammat",
        &["lammps"],
        "LAMMPS' form: eta_t = x_gammat eta_n, eta_n the normal contact dashpot's coefficient (needs damping = tsuji)",
    ),
    (
        "tsuji",
        &["edem"],
        "EDEM's form: eta_t = 2 beta_t sqrt(m* k_t), beta_t the damping's beta or tangential_beta, or from tangential_restitution",
    ),
];

/// sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2): the damping ratio of EDEM's tangential dashpot for a
/// restitution `e` (0 < e <= 1), written as grainfall's beta (c = 2 beta sqrt(m k)).
pub fn beta_from_restitution(e: f64) -> Result<f64> {
    if !(e.is_finite() && e > 0.0 && e <= 1.0) {
        return Err(Error::param(
            "tangential_restitution",
            e,
            "0 < restitution <= 1",
        ));
    }
    let l = e.ln().abs();
    Ok((5.0f64 / 6.0).sqrt() * l / (l * l + std::f64::consts::PI.powi(2)).sqrt())
}

impl TangentialDamping {
    /// Builds a form from its keyword, with `x_gammat` for LAMMPS' form and, for Tsuji's, an
    /// explicit `beta_t` or a tangential restitution (at most one of the two).
    pub fn from_name(
        name: &str,
        x_gammat: f64,
        beta_t: Option<f64>,
        restitution: Option<f64>,
    ) -> Result<TangentialDamping> {
        match name {
            "none" => Ok(TangentialDamping::None),
            "x_gammat" | "lammps" => {
                if !(x_gammat.is_finite() && x_gammat >= 0.0) {
                    return Err(Error::param("x_gammat", x_gammat, "x_gammat >= 0"));
                }
                Ok(TangentialDamping::XGammat(x_gammat))
            }
            "tsuji" | "edem" => {
                let beta = match (beta_t, restitution) {
                    (Some(_), Some(_)) => {
                        return Err(Error::param(
                            "tangential_beta",
                            "given with tangential_restitution",
                            "one of tangential_beta and tangential_restitution",
                        ))
                    }
                    (Some(b), None) => {
                        if !(b.is_finite() && (0.0..=1.0).contains(&b)) {
                            return Err(Error::param("tangential_beta", b, "0 <= beta <= 1"));
                        }
                        Some(b)
                    }
                    (None, Some(e)) => Some(beta_from_restitution(e)?),
                    (None, None) => None,
                };
                Ok(TangentialDamping::Tsuji(beta))
            }
            other => Err(Error::param(
                "tangential_damping",
                other,
                &format!(
                    "one of {}",
                    crate::contact::keywords(TANGENTIAL_DAMPING_MODELS)
                ),
            )),
        }
    }

    /// The keyword of this form.
    pub fn name(&self) -> &'static str {
        match self {
            TangentialDamping::None => "none",
            TangentialDamping::XGammat(_) => "x_gammat",
            TangentialDamping::Tsuji(_) => "tsuji",
        }
    }

    /// Whether there is a dashpot.
    pub fn is_some(&self) -> bool {
        !matches!(self, TangentialDamping::None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edem_restitution_gives_the_damping_ratio_of_its_formula() {
        // e = 0.5: |ln e| = 0.693147, sqrt(ln^2 + pi^2) = 3.217150, sqrt(5/6) = 0.912871.
        let b = beta_from_restitution(0.5).unwrap();
        assert!((b - 0.196_681).abs() < 1e-6, "{b}");
        assert_eq!(beta_from_restitution(1.0).unwrap(), 0.0);
        assert!(beta_from_restitution(0.0).is_err());
        assert!(beta_from_restitution(1.5).is_err());
    }

    #[test]
    fn keywords_build_their_forms_and_bad_ones_name_the_field() {
        for &(name, aliases, _) in TANGENTIAL_DAMPING_MODELS {
            let m = TangentialDamping::from_name(name, 0.5, None, None).unwrap();
            assert_eq!(m.name(), name);
            for a in aliases {
                assert_eq!(TangentialDamping::from_name(a, 0.5, None, None).unwrap(), m);
            }
        }
        let e = TangentialDamping::from_name("x_gammat", -1.0, None, None).unwrap_err();
        assert!(e.to_string().contains("x_gammat"), "{e}");
        let e = TangentialDamping::from_name("tsuji", 0.0, Some(0.1), Some(0.5)).unwrap_err();
        assert!(e.to_string().contains("tangential_beta"), "{e}");
        let e = TangentialDamping::from_name("bogus", 0.0, None, None).unwrap_err();
        assert!(e.to_string().contains("none, x_gammat, tsuji"), "{e}");
    }
}
