//! Contact laws, composed from small sub-models in a fixed order (as LAMMPS' `pair granular`):
//!
//! 1. geometry: overlap delta, unit normal n (from sphere i towards its partner), relative
//!    velocity of the contact points;
//! 2. normal elastic force and stiffness ([`normal`]);
//! 3. normal damping, for contact dashpots ([`damping`]); the total normal force is clamped at
//!    zero so a contact never pulls;
//! 4. Coulomb limit mu F_n and tangential spring-slider ([`tangential`]).
//!
//! The paper's mass-proportional damping acts on particles, not contacts: the contact law only
//! reports the contact's normal stiffness so the pipeline can find each particle's stiffest.

pub mod damping;
pub mod history;
pub mod normal;
pub mod tangential;

pub use damping::{ContactDashpot, DampingModel, DashpotMass, MassProportional, StiffnessSource};
pub use history::{ContactSet, History, HistoryColumns};
pub use normal::{Hertz, Hooke, NormalEval, NormalModel};
pub use tangential::{Mindlin, TangentialModel};

use crate::material::PairProps;
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// The complete contact law: one normal, one tangential and one damping sub-model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactModel {
    /// Elastic normal law (Hertz by default).
    pub normal: NormalModel,
    /// Tangential law (simplified Mindlin with Coulomb cap by default).
    pub tangential: TangentialModel,
    /// Damping law (the paper's mass-proportional model by default).
    pub damping: DampingModel,
}

/// What the contact law needs to know about one touching pair.
#[derive(Clone, Copy, Debug)]
pub struct ContactInput {
    /// Unit normal from sphere i towards its partner.
    pub normal: Vec3,
    /// Overlap, m (> 0).
    pub overlap: f64,
    /// Velocity of i's contact point relative to the partner's, m/s.
    pub rel_velocity: Vec3,
    /// Effective radius R*, m.
    pub r_eff: f64,
    /// Effective mass m*, kg.
    pub m_eff: f64,
    /// The "particle mass" for dashpots built on it, kg.
    pub m_particle: f64,
    /// Effective moduli and friction.
    pub props: PairProps,
}

/// The contact law's answer for one pair and one step.
#[derive(Clone, Copy, Debug)]
pub struct ContactOutput {
    /// Force on sphere i, N (the partner gets the opposite).
    pub force: Vec3,
    /// Tangential part of `force`, N (for torques).
    pub tangential: Vec3,
    /// Normal tangent stiffness k_n, N/m.
    pub stiffness: f64,
    /// Energy dissipated in the step by sliding, J.
    pub slip_energy: f64,
    /// Energy the tangential spring gained by its stiffness change in the step, J.
    pub stiffening_energy: f64,
    /// Normal force of the contact dashpot, N (positive: repulsive); its work is accounted by
    /// the pipeline with the end-of-step velocities.
    pub damping_force: f64,
}

impl ContactModel {
    /// Evaluates the contact law for one step of `dt` (s), updating the tangential history
    /// `hist`. Pass `dt = 0` to evaluate forces without advancing the history.
    #[inline(always)]
    pub fn evaluate(&self, c: &ContactInput, hist: &mut History, dt: f64) -> ContactOutput {
        let n = c.normal;
        let el = self.normal.eval(c.props.e_star, c.r_eff, c.overlap);
        // Approach speed along n (positive while the overlap grows).
        let v_n = c.rel_velocity.dot(n);
        let mut f_n = el.force;
        if let Some(d) = self.damping.contact_dashpot() {
            let cn = d.coefficient(c.m_eff, c.m_particle, el.stiffness);
            f_n = (el.force + cn * v_n).max(0.0);
        }
        let mut out = ContactOutput {
            force: n * (-f_n),
            tangential: Vec3::ZERO,
            stiffness: el.stiffness,
            slip_energy: 0.0,
            stiffening_energy: 0.0,
            damping_force: f_n - el.force,
        };
        if let TangentialModel::Mindlin(_) = self.tangential {
            let v_t = c.rel_velocity - n * v_n;
            let k_t = Mindlin::stiffness(el.stiffness, c.props.kt_over_kn);
            let t = Mindlin::update(hist, n, v_t, dt, k_t, c.props.friction * f_n);
            out.force += t.force;
            out.tangential = t.force;
            out.slip_energy = t.slip_energy;
            out.stiffening_energy = t.stiffening_energy;
        }
        out
    }

    /// Forgets the history of a pair that does not touch; returns the stiffening source of a
    /// contact that opened this step (see [`Mindlin::release`]), J.
    #[inline(always)]
    pub fn release(&self, hist: &mut History, n: Vec3, rel_velocity: Vec3, dt: f64) -> f64 {
        if hist.k_t == 0.0 {
            *hist = History::default();
            return 0.0;
        }
        let v_t = rel_velocity - n * rel_velocity.dot(n);
        Mindlin::release(hist, n, v_t, dt)
    }

    /// Elastic energy stored in a contact at overlap `overlap` (m) with history `xi` (m), J:
    /// normal U_n plus tangential k_t |xi|^2 / 2.
    pub fn elastic_energy(&self, props: &PairProps, r_eff: f64, overlap: f64, xi: Vec3) -> f64 {
        let u_n = self.normal.energy(props.e_star, r_eff, overlap);
        let u_t = match self.tangential {
            TangentialModel::Mindlin(_) => {
                let k_n = self.normal.eval(props.e_star, r_eff, overlap).stiffness;
                0.5 * Mindlin::stiffness(k_n, props.kt_over_kn) * xi.norm2()
            }
            TangentialModel::Frictionless => 0.0,
        };
        u_n + u_t
    }
}
