//! The set-up every test shares: the paper's materials, the sphere on a rigid plane with a
//! Tsuji dashpot that each test starts from, the contact options the run takes, and the
//! tuning of beta to a restitution.

use crate::contact::{ContactOptions, DampingModel};
use crate::error::Result;
use crate::material::{Material, PairProps};
use crate::protocol::impact::{beta_for_restitution, run_impact, ImpactResult, ImpactSpec, Target};
use crate::walls::WallMaterial;

thread_local! {
    /// The contact options of the tests running on this thread (see [`with_contact`]).
    static CONTACT: std::cell::Cell<ContactOptions> =
        std::cell::Cell::new(ContactOptions::default());
}

/// Runs `f` with every impact that [`plate_spec`] describes (all the tests' impacts) taking
/// the contact options `c`; the paper's law before and after.
pub fn with_contact<R>(c: ContactOptions, f: impl FnOnce() -> R) -> R {
    crate::scoped::with(&CONTACT, c, f)
}

// ---------------------------------------------------------------------------------------------
// Materials of the paper (E in Pa, nu, density in kg/m^3).

/// A material from Young's modulus `e` (Pa), Poisson's ratio, density (kg/m^3), friction.
pub fn material(name: &str, e: f64, nu: f64, density: f64, friction: f64) -> Material {
    Material {
        name: name.into(),
        shear_modulus: e / (2.0 * (1.0 + nu)),
        poisson: nu,
        density,
        friction,
        rolling_friction: 0.0,
    }
}

pub(super) fn glass() -> Material {
    material("glass", 48e9, 0.20, 2800.0, 0.0)
}
pub(super) fn limestone() -> Material {
    material("limestone", 20e9, 0.25, 2500.0, 0.0)
}
pub(super) fn al_alloy_t2() -> Material {
    material("Al alloy", 70e9, 0.30, 2699.0, 0.0)
}
pub(super) fn mg_alloy() -> Material {
    material("Mg alloy", 40e9, 0.35, 1800.0, 0.0)
}
/// Aluminium oxide of tests 3–4 (friction of test 4).
pub fn al_oxide() -> Material {
    material("Al oxide", 380e9, 0.23, 4000.0, 0.092)
}
pub(super) fn cast_iron() -> Material {
    material("cast iron", 100e9, 0.25, 7000.0, 0.0)
}
/// Aluminium alloy of tests 4 and 6–8 (with friction `mu`).
pub fn al_alloy(mu: f64) -> Material {
    material("Al alloy", 70e9, 0.33, 2700.0, mu)
}
/// Steel of test 5.
pub fn steel() -> Material {
    material("steel", 208e9, 0.30, 7850.0, 0.3)
}
pub(super) fn polyethylene() -> Material {
    material("polyethylene", 1e9, 0.40, 1400.0, 0.3)
}
/// Nylon of tests 6 and 8.
pub fn nylon() -> Material {
    material("nylon", 2.5e9, 0.40, 1000.0, 0.4)
}
pub(super) fn copper() -> Material {
    material("copper", 120e9, 0.35, 8900.0, 0.4)
}

/// A sphere of `m` and radius `r` (m) on a rigid plane, Tsuji dashpot (beta 0).
pub fn plate_spec(m: Material, r: f64) -> ImpactSpec {
    let mut s = ImpactSpec::new(m, Target::Plate, 1.0, 0.0).expect("beta 0 is valid");
    s.radius = r;
    s.wall = WallMaterial::Rigid;
    s.damping = DampingModel::from_name("tsuji", 0.0).expect("beta 0 is valid");
    s.contact = CONTACT.with(|c| c.get());
    s
}

/// Sets the Tsuji beta of `s` for normal restitution `e` (bisection on normal impacts of `s`'s
/// bodies at its normal speed); returns (beta, restitution reached).
pub fn tune(s: &mut ImpactSpec, e: f64) -> Result<(f64, f64)> {
    let (beta, reached) = beta_for_restitution(s, e)?;
    s.damping.set_beta(beta)?;
    Ok((beta, reached))
}

/// Simplified-Mindlin stiffness ratio kappa = k_t/k_n of `m` against a rigid body or a sphere of
/// its own material: 2(1-nu)/(2-nu).
pub fn kappa(m: &Material) -> f64 {
    PairProps::against_rigid(m, m.friction).kt_over_kn
}

/// A frictionless normal impact of `s`'s bodies at `s`'s normal speed, traced.
pub(super) fn normal_trace(s: &ImpactSpec) -> Result<ImpactResult> {
    let mut n = s.head_on();
    n.trace = true;
    run_impact(&n)
}
