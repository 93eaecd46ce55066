//! Contact laws, composed from small sub-models in a fixed order (as LAMMPS' `pair granular`):
//!
//! 1. geometry: overlap delta, unit normal n (from sphere i towards its partner), relative
//!    velocity of the contact points;
//! 2. normal elastic force and stiffness ([`normal`]);
//! 3. normal damping, for contact dashpots ([`damping`]); the total normal force is clamped at
//!    zero so a contact never pulls;
//! 4. Coulomb limit mu F_n and tangential spring-slider ([`tangential`]), with an optional
//!    tangential dashpot inside the cap ([`tangential_damping`]);
//! 5. rolling resistance ([`rolling`]), a torque on the relative rolling.
//!
//! The paper's mass-proportional damping acts on particles, not contacts: the contact law only
//! reports the contact's normal stiffness so the pipeline can find each particle's stiffest.

pub mod damping;
pub mod history;
pub mod normal;
pub mod rolling;
pub mod tangential;
pub mod tangential_damping;

pub use damping::{
    ContactDashpot, DampingModel, DashpotMass, LocalDamping, MassProportional, StiffnessSource,
};
pub use history::{ContactSet, History, HistoryColumns};
pub use normal::{Hertz, Hooke, NormalEval, NormalModel};
pub use rolling::RollingModel;
pub use tangential::{Mindlin, MindlinHistory, TangentialModel};
pub use tangential_damping::TangentialDamping;

use crate::material::PairProps;

/// A sub-model's keyword table: (keyword, aliases, what it is), one row per model.
pub type Registry = [(&'static str, &'static [&'static str], &'static str)];

/// The keywords of a sub-model's table, comma-separated (for messages naming what is allowed).
pub fn keywords(table: &Registry) -> String {
    table.iter().map(|m| m.0).collect::<Vec<_>>().join(", ")
}

/// Whether `name` is a keyword or an alias of `table`.
pub fn is_keyword(table: &Registry, name: &str) -> bool {
    table.iter().any(|m| m.0 == name || m.1.contains(&name))
}
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// The complete contact law: one normal, one tangential, one damping, one tangential
/// damping and one rolling sub-model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactModel {
    /// Elastic normal law (Hertz by default).
    pub normal: NormalModel,
    /// Tangential law (simplified Mindlin with Coulomb cap by default).
    pub tangential: TangentialModel,
    /// Damping law (the paper's mass-proportional model by default).
    pub damping: DampingModel,
    /// Tangential dashpot (none by default).
    #[serde(default, with = "crate::format::since_v2")]
    pub tangential_damping: TangentialDamping,
    /// Rolling resistance (none by default).
    #[serde(default, with = "crate::format::since_v2")]
    pub rolling: RollingModel,
}

/// The settings of [`ContactModel::options`]: what the tangential, tangential damping and
/// rolling sub-models are, apart from the damping model (which protocols set on their own).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactOptions {
    /// Tangential law.
    pub tangential: TangentialModel,
    /// Tangential dashpot.
    pub tangential_damping: TangentialDamping,
    /// Rolling resistance.
    pub rolling: RollingModel,
}

/// Named sets of contact options: (name, what it sets). [`ContactOptions::preset`] builds
/// each.
pub const CONTACT_PRESETS: &[(&str, &str)] = &[
    (
        "paper",
        "the paper's law: simplified Mindlin, no tangential damping, no rolling resistance",
    ),
    (
        "dem-benchmark",
        "Kratos' Hertz-Mindlin (DEM_D_Hertz_viscous_Coulomb, the benchmark's reference results): force history rescaled on unloading (tangential = mindlin_rescale/force) and a Tsuji tangential dashpot of the normal dashpot's beta (tangential_damping = tsuji), no rolling resistance",
    ),
];

impl ContactOptions {
    /// The options of a preset of [`CONTACT_PRESETS`].
    pub fn preset(name: &str) -> crate::error::Result<ContactOptions> {
        match name {
            "paper" => Ok(ContactOptions::default()),
            "dem-benchmark" => Ok(ContactOptions {
                tangential: TangentialModel::MindlinVariant(MindlinHistory {
                    force: true,
                    rescale: true,
                    micro_slip: false,
                }),
                tangential_damping: TangentialDamping::Tsuji(None),
                rolling: RollingModel::None,
            }),
            other => Err(crate::error::Error::param(
                "contact-preset",
                other,
                &format!(
                    "one of {}",
                    CONTACT_PRESETS
                        .iter()
                        .map(|p| p.0)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )),
        }
    }

    /// A short description, e.g. `mindlin, tangential damping tsuji, rolling none`.
    pub fn describe(&self) -> String {
        let td = match self.tangential_damping {
            TangentialDamping::None => "none".to_string(),
            TangentialDamping::XGammat(x) => format!("x_gammat {x}"),
            TangentialDamping::Tsuji(None) => "tsuji (beta_t = beta)".to_string(),
            TangentialDamping::Tsuji(Some(b)) => format!("tsuji (beta_t = {b})"),
        };
        format!(
            "tangential {}, tangential damping {td}, rolling {}",
            self.tangential.name(),
            self.rolling.name()
        )
    }

    /// Whether these are the paper's law's options (Mindlin, no tangential damping, no
    /// rolling resistance).
    pub fn is_paper(&self) -> bool {
        *self == ContactOptions::default()
    }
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
    /// Spin of i less the partner's, rad/s (for rolling resistance).
    pub rel_spin: Vec3,
    /// Reduced moment of inertia I_i I_j / (I_i + I_j) (I_i against a wall), kg m^2.
    pub i_red: f64,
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
    /// Force of the tangential dashpot on sphere i, N (part of `tangential`), accounted as
    /// `damping_force` is.
    pub tangential_damping: Vec3,
    /// Rolling resistance torque on sphere i, N m (the partner gets the opposite), accounted
    /// with the end-of-step spins.
    pub rolling_torque: Vec3,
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
        let mut cn = 0.0;
        if let Some(mut d) = self.damping.contact_dashpot() {
            // A pair of materials may have a beta of its own (`[[pairs]]`).
            d.beta = c.props.beta.unwrap_or(d.beta);
            cn = d.coefficient(c.m_eff, c.m_particle, el.stiffness);
            f_n = (el.force + cn * v_n).max(0.0);
        }
        let mut out = ContactOutput {
            force: n * (-f_n),
            tangential: Vec3::ZERO,
            stiffness: el.stiffness,
            slip_energy: 0.0,
            stiffening_energy: 0.0,
            damping_force: f_n - el.force,
            tangential_damping: Vec3::ZERO,
            rolling_torque: Vec3::ZERO,
        };
        if let Some(h) = self.tangential.history() {
            let v_t = c.rel_velocity - n * v_n;
            let k_t = Mindlin::stiffness(el.stiffness, c.props.kt_over_kn);
            let f_max = c.props.friction * f_n;
            let t = if self.plain_mindlin() {
                Mindlin::update(hist, n, v_t, dt, k_t, f_max)
            } else {
                let eta = self.tangential_eta(cn, c, k_t);
                let lammps_cap = matches!(self.tangential_damping, TangentialDamping::XGammat(_));
                let g =
                    Mindlin::update_general(hist, n, v_t, dt, k_t, f_max, h, eta, lammps_cap, true);
                out.tangential_damping = g.damping;
                g.eval
            };
            out.force += t.force;
            out.tangential = t.force;
            out.slip_energy = t.slip_energy;
            out.stiffening_energy = t.stiffening_energy;
        }
        match self.rolling {
            RollingModel::None => {}
            RollingModel::ConstantTorque => {
                out.rolling_torque = rolling::constant_torque(
                    c.rel_spin,
                    n,
                    c.props.rolling_friction,
                    c.r_eff,
                    f_n,
                    c.i_red,
                    dt,
                );
            }
            RollingModel::Sds { k_roll, gamma_roll } => {
                let (torque, psi) = rolling::sds(
                    hist.roll,
                    c.rel_spin,
                    n,
                    c.props.rolling_friction,
                    c.r_eff,
                    f_n,
                    k_roll,
                    gamma_roll,
                    dt,
                );
                out.rolling_torque = torque;
                hist.roll = psi;
            }
        }
        out
    }

    /// Whether the tangential law is the paper's simplified Mindlin spring with no dashpot
    /// (the law whose bits the paper's runs keep).
    #[inline(always)]
    pub fn plain_mindlin(&self) -> bool {
        matches!(self.tangential, TangentialModel::Mindlin(_)) && !self.tangential_damping.is_some()
    }

    /// 2 beta_t of a Tsuji tangential dashpot (its beta, or the damping model's).
    pub fn tangential_two_beta(&self) -> f64 {
        match self.tangential_damping {
            TangentialDamping::Tsuji(b) => 2.0 * b.unwrap_or(self.damping.beta()),
            _ => 0.0,
        }
    }

    /// Whether a Tsuji tangential dashpot (or the normal contact dashpot) takes the particle
    /// mass instead of m*.
    pub fn dashpot_particle_mass(&self) -> bool {
        matches!(self.damping.contact_dashpot(), Some(d) if d.mass == DashpotMass::Particle)
    }

    /// The tangential dashpot coefficient eta_t, kg/s, from the normal dashpot's `cn` and the
    /// tangential stiffness `k_t`.
    #[inline(always)]
    fn tangential_eta(&self, cn: f64, c: &ContactInput, k_t: f64) -> f64 {
        match self.tangential_damping {
            TangentialDamping::None => 0.0,
            TangentialDamping::XGammat(x) => x * cn,
            TangentialDamping::Tsuji(_) => {
                let m = if self.dashpot_particle_mass() {
                    c.m_particle
                } else {
                    c.m_eff
                };
                self.tangential_two_beta() * (m * k_t).sqrt()
            }
        }
    }

    /// The sub-models apart from the normal law and the damping model.
    pub fn options(&self) -> ContactOptions {
        ContactOptions {
            tangential: self.tangential,
            tangential_damping: self.tangential_damping,
            rolling: self.rolling,
        }
    }

    /// This model with the sub-models of `o`.
    pub fn with_options(mut self, o: ContactOptions) -> ContactModel {
        self.tangential = o.tangential;
        self.tangential_damping = o.tangential_damping;
        self.rolling = o.rolling;
        self
    }

    /// Checks that the sub-models fit together: LAMMPS' tangential damping needs a normal
    /// contact dashpot, and a tangential dashpot needs a tangential spring.
    pub fn check(&self) -> crate::error::Result<()> {
        use crate::error::Error;
        if let TangentialDamping::XGammat(_) = self.tangential_damping {
            if self.damping.contact_dashpot().is_none() {
                return Err(Error::param(
                    "tangential_damping",
                    "x_gammat",
                    "x_gammat with a contact dashpot (damping = tsuji or tsuji-particle-mass); with another damping model use tangential_damping = tsuji",
                ));
            }
        }
        if self.tangential_damping.is_some() && self.tangential.history().is_none() {
            return Err(Error::param(
                "tangential_damping",
                self.tangential_damping.name(),
                "none with a frictionless tangential law",
            ));
        }
        // The Mindlin–Deresiewicz law keeps its last load reversal in the columns of the SDS
        // rolling spring's displacement (one more history vector for the one law that needs it).
        if self.tangential == TangentialModel::MindlinDeresiewicz
            && matches!(self.rolling, RollingModel::Sds { .. })
        {
            return Err(Error::param(
                "rolling",
                "sds",
                "none or constant-torque with tangential mindlin_deresiewicz",
            ));
        }
        Ok(())
    }

    /// What the history's second vector (the `roll` columns) holds under this law: the SDS
    /// rolling displacement (m), Mindlin–Deresiewicz's last load reversal (N), or nothing.
    pub fn second_history(&self) -> Option<&'static str> {
        if matches!(self.rolling, RollingModel::Sds { .. }) {
            Some("sds rolling displacement")
        } else if self.tangential == TangentialModel::MindlinDeresiewicz {
            Some("mindlin_deresiewicz load reversal")
        } else {
            None
        }
    }

    /// Whether a step's dissipation needs the end-of-step velocities (a contact dashpot,
    /// tangential damping or rolling resistance: their work is taken with them).
    pub fn needs_end_velocities(&self) -> bool {
        self.damping.contact_dashpot().is_some()
            || self.tangential_damping.is_some()
            || self.rolling != RollingModel::None
    }

    /// Forgets the history of a pair that does not touch; returns the stiffening source of a
    /// contact that opened this step (see [`Mindlin::release`]), J.
    #[inline(always)]
    pub fn release(&self, hist: &mut History, n: Vec3, rel_velocity: Vec3, dt: f64) -> f64 {
        // A frictionless law keeps no tangential history (and the kernel leaves it as it is);
        // a rolling displacement is forgotten.
        if self.tangential.history().is_none() {
            hist.roll = Vec3::ZERO;
            return 0.0;
        }
        if hist.k_t == 0.0 {
            *hist = History::default();
            return 0.0;
        }
        let v_t = rel_velocity - n * rel_velocity.dot(n);
        match self.tangential.history() {
            Some(h) if !self.plain_mindlin() => {
                Mindlin::update_general(hist, n, v_t, dt, 0.0, 0.0, h, 0.0, false, false)
                    .eval
                    .stiffening_energy
            }
            _ => Mindlin::release(hist, n, v_t, dt),
        }
    }

    /// Elastic energy stored in a contact at overlap `overlap` (m) with history `xi` (m, or N
    /// for a force history), J: normal U_n plus tangential k_t |xi|^2 / 2 (|F_t|^2 / (2 k_t)).
    pub fn elastic_energy(&self, props: &PairProps, r_eff: f64, overlap: f64, xi: Vec3) -> f64 {
        let u_n = self.normal.energy(props.e_star, r_eff, overlap);
        let u_t = match self.tangential.history() {
            Some(h) => {
                let k_n = self.normal.eval(props.e_star, r_eff, overlap).stiffness;
                let k_t = Mindlin::stiffness(k_n, props.kt_over_kn);
                if h.force {
                    // The history is the force: U = |F_t|^2 / (2 k_t).
                    0.5 * xi.norm2() / k_t
                } else {
                    0.5 * k_t * xi.norm2()
                }
            }
            None => 0.0,
        };
        u_n + u_t
    }
}
