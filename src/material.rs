//! Materials of spheres and walls, and the pair properties of a contact.
//!
//! A [`Material`] is what a user gives: shear modulus G (Pa), Poisson's ratio nu, density
//! (kg/m^3) and a friction coefficient. Contact laws need *effective* pair values, obtained by the
//! usual Hertz–Mindlin mixing rules:
//!
//! - Young's modulus E = 2 G (1 + nu);
//! - 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2 (for two identical materials E* = G/(1 - nu));
//! - 1/G* = (2 - nu1)/G1 + (2 - nu2)/G2 (so that k_t = 8 G* a; for identical materials
//!   k_t / k_n = 2(1 - nu)/(2 - nu), the simplified Mindlin ratio of the paper's Eq. 2);
//! - friction: the geometric mean sqrt(mu1 mu2) (the identity for like materials);
//! - R* = R1 R2 / (R1 + R2), m* = m1 m2 / (m1 + m2).
//!
//! A rigid body (a rigid wall) contributes nothing to 1/E* and 1/G*.

use crate::error::{check_finite, Error, Result};
use serde::{Deserialize, Serialize};

/// Mechanical properties of a sphere material, in SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// A name for reports ("aluminium").
    pub name: String,
    /// Shear modulus G, Pa (> 0).
    pub shear_modulus: f64,
    /// Poisson's ratio nu (-1 < nu < 0.5).
    pub poisson: f64,
    /// Density, kg/m^3 (> 0). The paper's values are mass-scaled by 1000.
    pub density: f64,
    /// Coulomb friction coefficient mu (>= 0), used for contacts with spheres and walls.
    pub friction: f64,
    /// Rolling friction coefficient mu_r (>= 0, dimensionless; default 0), used by a rolling
    /// resistance model ([`crate::contact::RollingModel`]): the torque is mu_r R* F_n.
    #[serde(default, with = "crate::format::since_v2")]
    pub rolling_friction: f64,
}

impl Material {
    /// Builds a material, rejecting values outside their physical ranges with an error that
    /// names the field.
    pub fn new(
        name: &str,
        shear_modulus: f64,
        poisson: f64,
        density: f64,
        friction: f64,
    ) -> Result<Material> {
        let m = Material {
            name: name.to_string(),
            shear_modulus,
            poisson,
            density,
            friction,
            rolling_friction: 0.0,
        };
        m.validate()?;
        Ok(m)
    }

    /// Checks the ranges: G > 0, -1 < nu < 0.5, density > 0, friction >= 0, all finite.
    pub fn validate(&self) -> Result<()> {
        check_finite("shear_modulus", self.shear_modulus, "G > 0 Pa")?;
        if self.shear_modulus <= 0.0 {
            return Err(Error::param(
                "shear_modulus",
                self.shear_modulus,
                "G > 0 Pa",
            ));
        }
        check_finite("poisson", self.poisson, "-1 < nu < 0.5")?;
        if !(self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(Error::param("poisson", self.poisson, "-1 < nu < 0.5"));
        }
        check_finite("density", self.density, "density > 0 kg/m^3")?;
        if self.density <= 0.0 {
            return Err(Error::param("density", self.density, "density > 0 kg/m^3"));
        }
        check_finite("friction", self.friction, "friction >= 0")?;
        if self.friction < 0.0 {
            return Err(Error::param("friction", self.friction, "friction >= 0"));
        }
        check_finite(
            "rolling_friction",
            self.rolling_friction,
            "rolling_friction >= 0",
        )?;
        if self.rolling_friction < 0.0 {
            return Err(Error::param(
                "rolling_friction",
                self.rolling_friction,
                "rolling_friction >= 0",
            ));
        }
        Ok(())
    }

    /// The paper's aluminium (sample SA): G 26 GPa, nu 0.34, density 2.70e6 kg/m^3 (x1000 mass
    /// scaling), friction 0.18.
    pub fn paper_aluminium() -> Material {
        Material {
            name: "aluminium".into(),
            shear_modulus: 26e9,
            poisson: 0.34,
            density: 2.70e6,
            friction: 0.18,
            rolling_friction: 0.0,
        }
    }

    /// The paper's steel (sample SS): G 80 GPa, nu 0.26, density 7.85e6 kg/m^3 (x1000 mass
    /// scaling), friction 0.15.
    pub fn paper_steel() -> Material {
        Material {
            name: "steel".into(),
            shear_modulus: 80e9,
            poisson: 0.26,
            density: 7.85e6,
            friction: 0.15,
            rolling_friction: 0.0,
        }
    }

    /// Looks a built-in material up by name (`aluminium`/`aluminum`, `steel`).
    pub fn by_name(name: &str) -> Option<Material> {
        match name.to_ascii_lowercase().as_str() {
            "aluminium" | "aluminum" | "al" | "sa" => Some(Self::paper_aluminium()),
            "steel" | "ss" => Some(Self::paper_steel()),
            _ => None,
        }
    }

    /// This material with the given properties replaced (G in Pa, nu, density in kg/m^3,
    /// friction), validated.
    pub fn with_overrides(
        mut self,
        shear_modulus: Option<f64>,
        poisson: Option<f64>,
        density: Option<f64>,
        friction: Option<f64>,
    ) -> Result<Material> {
        self.shear_modulus = shear_modulus.unwrap_or(self.shear_modulus);
        self.poisson = poisson.unwrap_or(self.poisson);
        self.density = density.unwrap_or(self.density);
        self.friction = friction.unwrap_or(self.friction);
        self.validate()?;
        Ok(self)
    }

    /// This material with the rolling friction `mu_r` where given, validated.
    pub fn with_rolling_friction(mut self, mu_r: Option<f64>) -> Result<Material> {
        self.rolling_friction = mu_r.unwrap_or(self.rolling_friction);
        self.validate()?;
        Ok(self)
    }

    /// The shear modulus G = E / (2 (1 + nu)), Pa, of a Young's modulus `e` (Pa) and Poisson's
    /// ratio `nu`.
    pub fn shear_of_young(e: f64, nu: f64) -> f64 {
        e / (2.0 * (1.0 + nu))
    }

    /// Young's modulus E = 2 G (1 + nu), Pa.
    pub fn young(&self) -> f64 {
        2.0 * self.shear_modulus * (1.0 + self.poisson)
    }

    /// This material's share of 1/E*: (1 - nu^2)/E, 1/Pa.
    pub fn inv_e_star_part(&self) -> f64 {
        (1.0 - self.poisson * self.poisson) / self.young()
    }

    /// This material's share of 1/G*: (2 - nu)/G, 1/Pa.
    pub fn inv_g_star_part(&self) -> f64 {
        (2.0 - self.poisson) / self.shear_modulus
    }

    /// Rayleigh time of a sphere of radius `r` (m) of this material, s:
    /// t_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766).
    pub fn rayleigh_time(&self, r: f64) -> f64 {
        std::f64::consts::PI * r * (self.density / self.shear_modulus).sqrt()
            / (0.1631 * self.poisson + 0.8766)
    }
}

/// Effective elastic and friction properties of a pair of bodies in contact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairProps {
    /// Effective Young's modulus E*, Pa.
    pub e_star: f64,
    /// Effective shear modulus G*, Pa.
    pub g_star: f64,
    /// Friction coefficient of the pair.
    pub friction: f64,
    /// Rolling friction coefficient of the pair (the geometric mean, as for friction).
    pub rolling_friction: f64,
    /// Tangential over normal stiffness, 4 G*/E* (= 2(1-nu)/(2-nu) for like materials).
    pub kt_over_kn: f64,
    /// Damping ratio of the pair's contact dashpot, where a [`PairOverride`] sets one (None:
    /// the contact model's beta).
    #[serde(default)]
    pub beta: Option<f64>,
}

/// An override of the mixed properties of one pair of materials, as LIGGGHTS' per-pair
/// matrices give them (a scenario's `[[pairs]]` entry, its restitution already turned into the
/// beta that gives it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairOverride {
    /// The two materials, by index in the simulation's material table (either order; the
    /// same index twice for the contacts of one material).
    pub materials: [u16; 2],
    /// Friction coefficient of the pair (None: the geometric mean of the two).
    pub friction: Option<f64>,
    /// Damping ratio beta of the pair's contact dashpot (None: the contact model's). Only a
    /// contact dashpot (`tsuji` damping) has a per-pair beta.
    pub beta: Option<f64>,
}

impl PairOverride {
    /// Whether this override is for the pair of materials `a` and `b` (either order).
    pub fn is_for(&self, a: u16, b: u16) -> bool {
        self.materials == [a, b] || self.materials == [b, a]
    }

    /// `p` with this override's friction and beta where it has them.
    pub fn apply(&self, mut p: PairProps) -> PairProps {
        if let Some(f) = self.friction {
            p.friction = f;
        }
        if let Some(b) = self.beta {
            p.beta = Some(b);
        }
        p
    }
}

impl PairProps {
    /// Pair properties of two sphere materials.
    pub fn between(a: &Material, b: &Material) -> PairProps {
        PairProps::new(
            1.0 / (a.inv_e_star_part() + b.inv_e_star_part()),
            1.0 / (a.inv_g_star_part() + b.inv_g_star_part()),
            (a.friction * b.friction).sqrt(),
        )
        .with_rolling_friction((a.rolling_friction * b.rolling_friction).sqrt())
    }

    /// These properties with the rolling friction `mu_r`.
    pub fn with_rolling_friction(mut self, mu_r: f64) -> PairProps {
        self.rolling_friction = mu_r;
        self
    }

    /// Pair properties from E* (Pa), G* (Pa) and a friction coefficient.
    pub fn new(e_star: f64, g_star: f64, friction: f64) -> PairProps {
        PairProps {
            e_star,
            g_star,
            friction,
            rolling_friction: 0.0,
            kt_over_kn: 4.0 * g_star / e_star,
            beta: None,
        }
    }

    /// Pair properties of a sphere material against a rigid body with friction `friction`
    /// (and the sphere's rolling friction).
    pub fn against_rigid(a: &Material, friction: f64) -> PairProps {
        PairProps::new(
            1.0 / a.inv_e_star_part(),
            1.0 / a.inv_g_star_part(),
            friction,
        )
        .with_rolling_friction(a.rolling_friction)
    }
}

/// Mass of a sphere of density `density` (kg/m^3) and radius `r` (m), kg: the density times
/// [`crate::math::sphere_volume`]. Evaluated as `density * 4 / 3 * pi * r^3` from the left, the
/// order the particle set has always used, so that masses keep their bits.
#[inline]
pub fn sphere_mass(density: f64, r: f64) -> f64 {
    density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
}

/// Effective radius R* = R1 R2 / (R1 + R2) of two spheres, m. A wall is a sphere of infinite
/// radius: use [`f64::INFINITY`] for it and get R* = R1.
pub fn effective_radius(r1: f64, r2: f64) -> f64 {
    if r2.is_infinite() {
        r1
    } else if r1.is_infinite() {
        r2
    } else {
        r1 * r2 / (r1 + r2)
    }
}

/// Effective mass m* = m1 m2 / (m1 + m2), kg; an infinite mass stands for a wall.
pub fn effective_mass(m1: f64, m2: f64) -> f64 {
    if m2.is_infinite() {
        m1
    } else if m1.is_infinite() {
        m2
    } else {
        m1 * m2 / (m1 + m2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn like_materials_give_the_papers_effective_moduli() {
        let al = Material::paper_aluminium();
        let p = PairProps::between(&al, &al);
        // E* = G/(1-nu) for identical spheres (spec section 2).
        let expected = al.shear_modulus / (1.0 - al.poisson);
        assert!((p.e_star - expected).abs() / expected < 1e-12);
        // k_t/k_n = 8G*/(2E*) = 2(1-nu)/(2-nu).
        let ratio = 8.0 * p.g_star / (2.0 * p.e_star);
        let expected = 2.0 * (1.0 - al.poisson) / (2.0 - al.poisson);
        assert!((ratio - expected).abs() < 1e-12);
    }

    #[test]
    fn rigid_wall_doubles_e_star() {
        let st = Material::paper_steel();
        let soft = PairProps::between(&st, &st);
        let rigid = PairProps::against_rigid(&st, st.friction);
        assert!((rigid.e_star / soft.e_star - 2.0).abs() < 1e-12);
    }

    #[test]
    fn nonsense_is_rejected_naming_the_field() {
        let e = Material::new("x", 1e9, 0.6, 1000.0, 0.1).unwrap_err();
        assert!(e.to_string().contains("poisson"), "{e}");
        let e = Material::new("x", -1e9, 0.3, 1000.0, 0.1).unwrap_err();
        assert!(e.to_string().contains("shear_modulus"), "{e}");
        let e = Material::new("x", 1e9, 0.3, -1.0, 0.1).unwrap_err();
        assert!(e.to_string().contains("density"), "{e}");
        let e = Material::new("x", 1e9, 0.3, 1000.0, -0.1).unwrap_err();
        assert!(e.to_string().contains("friction"), "{e}");
        let e = Material::new("x", f64::NAN, 0.3, 1000.0, 0.1).unwrap_err();
        assert!(e.to_string().contains("shear_modulus"), "{e}");
    }
}
