//! Scenario files (TOML): everything a study run needs, with documented defaults and units.
//!
//! Every field has a default (the paper's aluminium sample SA and test TA3b), so an empty file
//! is a valid scenario. Unknown keys, wrong types and out-of-range values are errors that name
//! the file, the line and the field. Lengths are in millimetres at this edge (`_mm` fields),
//! converted to SI metres inside.

use crate::contact::DampingModel;
use crate::error::ValidationError;
use crate::guard::GuardLimits;
use crate::material::Material;
use crate::math::sphere_volume;
use crate::protocol::drop::DropSettings;
use crate::protocol::prepare::PreparationSettings;
use crate::protocol::setup::{Prism, RunSettings};
use crate::walls::WallMaterial;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A whole study run: sample preparation and drop.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// A name for reports (e.g. "SA").
    pub name: String,
    /// The sphere material (of files without `[[materials]]`) and the preparation friction.
    pub material: MaterialSection,
    /// `[[materials]]`: named materials of spheres and walls (default none: `[material]`).
    #[serde(with = "crate::format::since_v3")]
    pub materials: Vec<MaterialEntry>,
    /// `[[pairs]]`: overrides of the mixed properties of pairs of materials (default none).
    #[serde(with = "crate::format::since_v3")]
    pub pairs: Vec<PairEntry>,
    /// Sphere count and size.
    pub particles: ParticlesSection,
    /// The prism the sample is prepared in.
    pub container: ContainerSection,
    /// Gravity, time step, damping.
    pub physics: PhysicsSection,
    /// The preparation protocol (spec section 4).
    pub preparation: PreparationSection,
    /// The drop test (spec section 5).
    pub drop: DropSection,
    /// What is written.
    pub output: OutputSection,
    /// When checkpoints are written (run control: not stored in sample or checkpoint files,
    /// since it does not change results).
    #[serde(with = "run_control")]
    pub checkpoint: CheckpointSection,
    /// Instability and nonsense detection during a run (run control, as `checkpoint`).
    #[serde(with = "run_control")]
    pub checks: ChecksSection,
    /// The optional adaptive time step of the drop. Not stored in sample files (a sample is
    /// prepared with the fixed step; old files stay readable); a drop's checkpoint keeps it.
    #[serde(with = "run_control")]
    pub timestep: TimestepSection,
}

/// `[timestep]`: the drop's optional adaptive time step (see `src/timestep.rs`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct TimestepSection {
    /// Adapt dt to the stiffest contact and the fastest impact (default false: the fixed
    /// `physics.dt_fraction` t_R).
    pub adaptive: bool,
    /// Upper bound of the adaptive dt over the Rayleigh time (default 0.5; at most 1).
    pub max_fraction: f64,
}

impl Default for TimestepSection {
    fn default() -> Self {
        TimestepSection {
            adaptive: false,
            max_fraction: 0.5,
        }
    }
}

/// `[material]`: a built-in base material and overrides.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct MaterialSection {
    /// Built-in base: `aluminium` or `steel` (the paper's, mass-scaled densities).
    pub base: String,
    /// Shear modulus G, Pa (default: the base's).
    pub shear_modulus_pa: Option<f64>,
    /// Poisson's ratio (default: the base's).
    pub poisson: Option<f64>,
    /// Density, kg/m^3 (default: the base's, i.e. x1000 mass-scaled).
    pub density_kg_m3: Option<f64>,
    /// Friction from preparation phase 2 on and in the drop (default: the base's, 0.18 / 0.15).
    pub friction: Option<f64>,
    /// Friction in preparation phase 1 (default 0.01).
    pub friction_preparation: f64,
    /// Rolling friction mu_r, for `physics.rolling` (default: the base's, 0).
    #[serde(with = "crate::format::since_v2")]
    pub rolling_friction: Option<f64>,
}

/// A `[[materials]]` entry: a named material of spheres or walls, in SI units. Either a
/// `preset` (the paper's `aluminium` or `steel`) with overrides, or every property given.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MaterialEntry {
    /// The name other keys use (`particles.material`, `container.wall`, `[[pairs]]`).
    pub name: String,
    /// Start from a built-in material: `aluminium` or `steel` (the paper's, mass-scaled).
    #[serde(default)]
    pub preset: Option<String>,
    /// Young's modulus E, Pa (or `shear_modulus_pa`; one of the two).
    #[serde(default)]
    pub youngs_modulus_pa: Option<f64>,
    /// Shear modulus G, Pa (or `youngs_modulus_pa`).
    #[serde(default)]
    pub shear_modulus_pa: Option<f64>,
    /// Poisson's ratio.
    #[serde(default)]
    pub poisson: Option<f64>,
    /// Density as simulated, kg/m^3: the real one with `physics.mass_scaling = 1`, or the
    /// real one times L with `mass_scaling = L` (the presets are x1000).
    #[serde(default)]
    pub density_kg_m3: Option<f64>,
    /// Coulomb friction coefficient (pairs mix it as the geometric mean).
    #[serde(default)]
    pub friction: Option<f64>,
    /// Rolling friction mu_r (default 0, or the preset's).
    #[serde(default)]
    pub rolling_friction: Option<f64>,
}

/// A `[[pairs]]` entry: the properties of the contacts of two materials, instead of the
/// mixed ones.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PairEntry {
    /// The two materials' names (the same name twice for one material's own contacts).
    pub materials: Vec<String>,
    /// Friction coefficient of the pair.
    #[serde(default)]
    pub friction: Option<f64>,
    /// Normal restitution of the pair in the drop (needs a contact dashpot, damping tsuji):
    /// turned into the pair's beta by simulated impacts.
    #[serde(default)]
    pub restitution: Option<f64>,
    /// Damping ratio of the pair's contact dashpot in the drop (or `restitution`).
    #[serde(default)]
    pub beta: Option<f64>,
}

/// A row of `particles.sieve`: a size class of a grading curve (a lab's sieve table).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SieveRow {
    /// The class's material (default: `particles.material`).
    #[serde(default)]
    pub material: Option<String>,
    /// Smaller sieve size, mm.
    pub d_min_mm: f64,
    /// Larger sieve size, mm.
    pub d_max_mm: f64,
    /// Fraction of the sample's mass in this class (the rows sum to 1).
    pub mass_fraction: f64,
}

/// A row of `particles.blend`: one material's continuous distribution and its share of the
/// mass, for mixtures.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BlendRow {
    /// The component's material.
    pub material: String,
    /// single, uniform, normal or lognormal.
    pub distribution: String,
    /// Median diameter by number, mm (single: the diameter).
    #[serde(default)]
    pub d50_mm: Option<f64>,
    /// normal: standard deviation over d50; lognormal: standard deviation of ln d.
    #[serde(default)]
    pub spread: Option<f64>,
    /// Lower truncation limit, mm.
    #[serde(default)]
    pub d_min_mm: Option<f64>,
    /// Upper truncation limit, mm.
    #[serde(default)]
    pub d_max_mm: Option<f64>,
    /// Fraction of the sample's mass (the rows sum to 1).
    pub mass_fraction: f64,
}

/// `[particles]`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct ParticlesSection {
    /// Number of spheres (default 6000).
    pub count: usize,
    /// Final radius, mm (default 4).
    pub radius_mm: f64,
    /// Relative radius spread: each radius is radius * (1 + spread * u), u uniform in [-1, 1]
    /// (default 0).
    pub radius_spread: f64,
    /// Radius at random placement, mm (default 3); spheres then grow to `radius_mm`.
    pub initial_radius_mm: f64,
    /// Seed of the random placement (default 1).
    pub seed: u64,
    /// The spheres' material, a `[[materials]]` name or a preset (default: the first
    /// `[[materials]]` entry, or `[material]` without any).
    #[serde(with = "crate::format::since_v3")]
    pub material: Option<String>,
    /// Size distribution: single, uniform, normal, lognormal (default none: `radius_mm` and
    /// `radius_spread`).
    #[serde(with = "crate::format::since_v3")]
    pub distribution: Option<String>,
    /// Median diameter by number, mm (single: the diameter).
    #[serde(with = "crate::format::since_v3")]
    pub d50_mm: Option<f64>,
    /// normal: standard deviation over d50; lognormal: standard deviation of ln d.
    #[serde(with = "crate::format::since_v3")]
    pub spread: Option<f64>,
    /// Lower truncation limit, mm (normal: default d50 (1 - 3 spread); lognormal:
    /// d50 exp(-3 spread); needed by uniform).
    #[serde(with = "crate::format::since_v3")]
    pub d_min_mm: Option<f64>,
    /// Upper truncation limit, mm (default as `d_min_mm`, with +3).
    #[serde(with = "crate::format::since_v3")]
    pub d_max_mm: Option<f64>,
    /// A grading curve: size classes with mass fractions (default none).
    #[serde(with = "crate::format::since_v3")]
    pub sieve: Vec<SieveRow>,
    /// A mixture: one continuous distribution per material, with mass fractions (default
    /// none).
    #[serde(with = "crate::format::since_v3")]
    pub blend: Vec<BlendRow>,
    /// With a distribution, each sphere is placed at this fraction of its final radius, then
    /// grows to it (default 0.75, the paper's 3 mm of 4 mm).
    #[serde(with = "crate::format::since_v3")]
    pub initial_radius_fraction: Option<f64>,
    /// The materials of an imported packing's types, type 1 first: `grainfall import
    /// --material TYPE=NAME,...` writes it, and the sample's table of materials starts with
    /// them (default none; not with a distribution or `material`).
    #[serde(with = "crate::format::since_v4")]
    pub types: Vec<String>,
}

/// `[container]`: the prism [0, width] x [0, depth] x [0, height].
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct ContainerSection {
    /// Width along x, mm (default 130).
    pub width_mm: f64,
    /// Depth along y, mm (default 130).
    pub depth_mm: f64,
    /// Height of the top wall during preparation, mm (default 154 for SA, 150 for SS).
    pub height_mm: f64,
    /// Wall material: `same` (the spheres'), `rigid`, or a material's name (a
    /// `[[materials]]` entry or a preset) (default same).
    pub wall: String,
}

/// `[physics]`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsSection {
    /// Gravitational acceleration, m/s^2, acting along -z (default 9.81e-3, the paper's scaled).
    pub gravity_m_s2: f64,
    /// Time step over the Rayleigh time (default 0.2).
    pub dt_fraction: f64,
    /// Verlet skin over the final radius (default 0.1).
    pub skin_fraction: f64,
    /// Damping model: paper, paper-no-rotation, tsuji, tsuji-particle-mass, none (default paper).
    pub damping: String,
    /// Damping ratio in the drop (default 0.002).
    pub beta: f64,
    /// Damping ratio during preparation (default 0.002).
    pub beta_preparation: f64,
    /// Damping model during preparation (default: the same as `damping`). The paper's model
    /// damps absolute velocities, so at large beta it makes a settling packing creep; a fast
    /// preparation should use `tsuji` (relative velocities) instead.
    pub damping_preparation: Option<String>,
    /// Mass-scaling factor L of the density (default 1000): real-equivalent time is
    /// t / sqrt(L). Only used for reporting.
    pub mass_scaling: f64,
    /// Worker threads (0: automatic, one per 1000 spheres, at most one per core; default 0).
    /// Results do not depend on it.
    pub threads: usize,
    /// Tangential law: mindlin, mindlin_rescale, mindlin/force, mindlin_rescale/force,
    /// frictionless (default mindlin, the paper's).
    #[serde(with = "crate::format::since_v2")]
    pub tangential: String,
    /// Tangential dashpot: none, x_gammat (LAMMPS: x_gammat times the normal dashpot's
    /// coefficient; needs damping = tsuji), tsuji (EDEM: 2 beta_t sqrt(m* k_t)) (default none).
    #[serde(with = "crate::format::since_v2")]
    pub tangential_damping: String,
    /// LAMMPS' x_gammat, eta_t / eta_n (>= 0; default 1), for tangential_damping = x_gammat.
    #[serde(with = "crate::format::since_v2")]
    pub x_gammat: f64,
    /// beta_t of tangential_damping = tsuji (0 ..= 1; default: `beta`).
    #[serde(with = "crate::format::since_v2")]
    pub tangential_beta: Option<f64>,
    /// Tangential restitution e for tangential_damping = tsuji, instead of tangential_beta:
    /// beta_t = sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2) (0 < e <= 1).
    #[serde(with = "crate::format::since_v2")]
    pub tangential_restitution: Option<f64>,
    /// Rolling resistance: none, constant-torque (torque mu_r R* F_n against the rolling,
    /// mu_r = material.rolling_friction), sds (LAMMPS' spring-dashpot-slider, with k_roll and
    /// gamma_roll; the slider is mu_r) (default none).
    #[serde(with = "crate::format::since_v2")]
    pub rolling: String,
    /// SDS rolling spring stiffness, N/m (> 0; needed by rolling = sds).
    #[serde(with = "crate::format::since_v2")]
    pub k_roll: Option<f64>,
    /// SDS rolling dashpot coefficient, N s/m (>= 0; default 0).
    #[serde(with = "crate::format::since_v2")]
    pub gamma_roll: Option<f64>,
}

/// `[preparation]`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct PreparationSection {
    /// Equilibrium when the unbalanced force ratio is at most this (default 0.01).
    pub ratio_target: f64,
    /// Steps over which the spheres grow from the initial to the final radius (default 20000).
    pub growth_steps: u64,
    /// Height the top wall is raised to in phase 2, mm (default 1000).
    pub top_wall_raised_mm: f64,
    /// Phase 1 top-wall stress, kPa. When set, the spheres grow under a top wall raised to
    /// where they fill a solid fraction of 0.55, then the wall presses down at
    /// `press_speed_m_s` until it carries this stress and stops: the prism height becomes an
    /// outcome. When absent, the top wall stays at `container.height_mm` (the paper's literal
    /// protocol, which over-compresses packings that jam below the prism's solid fraction).
    /// Default 0.302 (the paper's phase-1 figure for SA).
    pub top_stress_kpa: Option<f64>,
    /// Speed of the pressing top wall, m/s (default 0.005: the bulk's dynamic pressure is then
    /// about 0.02 kPa for the scaled aluminium).
    pub press_speed_m_s: f64,
    /// Steps between equilibrium checks (default 500).
    pub check_every_steps: u64,
    /// Fewest steps in an equilibrium phase, so a momentary low ratio does not end it
    /// (default 2000).
    pub min_steps_per_phase: u64,
    /// Most steps in an equilibrium phase; reaching it is reported (default 3000000).
    pub max_steps_per_phase: u64,
    /// Cundall's local damping alpha of the preparation's equilibria of a packing in place
    /// (after the press, and in phase 2; not the growth nor the gravity settle), on top of the
    /// preparation's damping model: a force -alpha |F| sign(v) on each component of a sphere's
    /// resultant, so those phases reach equilibrium in fewer steps (default 0: none;
    /// 0 <= alpha < 1). Drops never have it.
    #[serde(with = "crate::format::since_v4")]
    pub local_damping: f64,
    /// The gravity settle after the growth collapses the packing at this multiple of gravity,
    /// then lowers gravity to the scenario's over 9000 steps with a global velocity quench and
    /// holds it there, quenched, until equilibrium (the bench pile's ramp). In the rigid limit
    /// the collapse under k g is the same motion as under g, sqrt(k) times faster, so the
    /// settle takes far fewer steps (default 1: the whole settle at the scenario's gravity, the
    /// paper's; 1 to 10000, and k g small enough that overlaps stay far below the radius:
    /// 1000 gives real gravity for the study's mass scaling).
    #[serde(with = "crate::format::since_v5")]
    pub settle_gravity_factor: f64,
}

/// `[drop]`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct DropSection {
    /// Drop height h0: the lift of the sample's floor above the real floor, mm (default 425).
    pub h0_mm: f64,
    /// The drop ends when the unbalanced force ratio is below this after the first floor
    /// contact (default 0.01).
    pub ratio_target: f64,
    /// The drop also waits until the kinetic energy (translational + rotational) is below
    /// this fraction of its peak (default 1e-4): while spheres still hit the floor their
    /// impact forces inflate the mean contact force, which alone would let the unbalanced
    /// force ratio pass the target too early.
    pub kinetic_fraction: f64,
    /// Steps between checks (default 500).
    pub check_every_steps: u64,
    /// Safety net on the drop's duration, real-equivalent seconds (default 5); reaching it is
    /// reported in the summary.
    pub max_real_time_s: f64,
}

/// Most entries of `output.snapshot_times_real_s`.
pub const MAX_SNAPSHOT_TIMES: usize = 100_000;

/// `[output]`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSection {
    /// Steps between rows of `series.csv` (default 500).
    pub series_every_steps: u64,
    /// Real-equivalent seconds between VTK snapshots (default 0.05; 0: only the first floor
    /// contact and the final state).
    pub vtk_every_real_s: f64,
    /// Whether to draw PNG/SVG plots (default true).
    pub plots: bool,
    /// Real-equivalent times since the release at which a drop writes a VTK snapshot, s
    /// (default none), e.g. the paper's Fig. 9: `[0, 0.126, 0.210, 0.269, 0.295, 0.320,
    /// 0.379, 0.463, 0.632, 0.800]`. Each time gets the first snapshot at or after it (or
    /// within half a step before it), at a point where the drop's loop stops anyway, so at
    /// most `checks.every_steps` steps (100, 0.09 ms real-equivalent in the paper's drops)
    /// late; a time already served by another snapshot (the start, an interval one, the
    /// first floor contact) gets no second file. Times after the drop's end are not written. Run control: it changes no result, and
    /// sample and checkpoint files do not keep it (`drop --snapshot-at-real-s` sets it).
    #[serde(with = "run_control")]
    pub snapshot_times_real_s: Vec<f64>,
}

/// `[checkpoint]`: when the long commands write the checkpoint of their run (see the README,
/// "Checkpoints and resume"). A checkpoint is written when either interval has passed since
/// the last one, at the start of each protocol, and on SIGINT/SIGTERM.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct CheckpointSection {
    /// Wall-clock seconds between checkpoints (default 600; 0: no timed checkpoints).
    pub every_wall_s: f64,
    /// Steps between checkpoints (default 0: none by step count).
    pub every_steps: u64,
}

/// `[checks]`: limits of the instability detection. A run that breaks one stops with a message
/// naming the step, the sphere and the likely cause.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct ChecksSection {
    /// Steps between checks (default 100); outputs and checkpoints are always checked first.
    pub every_steps: u64,
    /// Largest overlap over the smaller radius of a contact (default 0.1; Hertz contacts of the
    /// paper's drops stay below 0.01).
    pub max_overlap_fraction: f64,
    /// The run stops when the integration created more energy than this fraction of the
    /// energy in play since the last reference point (default 0.5; healthy runs stay below
    /// 0.01): kinetic energy growing without a source.
    pub max_energy_created_fraction: f64,
    /// Largest `physics.dt_fraction` accepted (default 1). Raise it only to test the
    /// instability detection: above about 0.3 t_R the results are not trustworthy.
    pub max_dt_fraction: f64,
}

impl Default for CheckpointSection {
    fn default() -> Self {
        CheckpointSection {
            every_wall_s: 600.0,
            every_steps: 0,
        }
    }
}
impl Default for ChecksSection {
    fn default() -> Self {
        ChecksSection {
            every_steps: 100,
            max_overlap_fraction: 0.1,
            max_energy_created_fraction: 0.5,
            max_dt_fraction: 1.0,
        }
    }
}

/// Serde adapter for run-control sections: they travel in human-readable formats (TOML, JSON)
/// but take no bytes in binary ones (sample and checkpoint files), so sample files written
/// before these sections existed stay readable, and the defaults come back on reading.
mod run_control {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer, T: Serialize>(v: &T, s: S) -> Result<S::Ok, S::Error> {
        if s.is_human_readable() {
            v.serialize(s)
        } else {
            s.serialize_unit()
        }
    }

    pub fn deserialize<'de, D, T>(d: D) -> Result<T, D::Error>
    where
        D: Deserializer<'de>,
        T: Deserialize<'de> + Default,
    {
        if d.is_human_readable() {
            T::deserialize(d)
        } else {
            <()>::deserialize(d)?;
            Ok(T::default())
        }
    }
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: "SA".into(),
            material: MaterialSection::default(),
            materials: Vec::new(),
            pairs: Vec::new(),
            particles: ParticlesSection::default(),
            container: ContainerSection::default(),
            physics: PhysicsSection::default(),
            preparation: PreparationSection::default(),
            drop: DropSection::default(),
            output: OutputSection::default(),
            checkpoint: CheckpointSection::default(),
            checks: ChecksSection::default(),
            timestep: TimestepSection::default(),
        }
    }
}
impl Default for MaterialSection {
    fn default() -> Self {
        MaterialSection {
            base: "aluminium".into(),
            shear_modulus_pa: None,
            poisson: None,
            density_kg_m3: None,
            friction: None,
            friction_preparation: 0.01,
            rolling_friction: None,
        }
    }
}
impl Default for ParticlesSection {
    fn default() -> Self {
        ParticlesSection {
            count: 6000,
            radius_mm: 4.0,
            radius_spread: 0.0,
            initial_radius_mm: 3.0,
            seed: 1,
            material: None,
            distribution: None,
            d50_mm: None,
            spread: None,
            d_min_mm: None,
            d_max_mm: None,
            sieve: Vec::new(),
            blend: Vec::new(),
            initial_radius_fraction: None,
            types: Vec::new(),
        }
    }
}
impl Default for ContainerSection {
    fn default() -> Self {
        ContainerSection {
            width_mm: 130.0,
            depth_mm: 130.0,
            height_mm: 154.0,
            wall: "same".into(),
        }
    }
}
impl Scenario {
    /// Gives the keys added after layout version `version` (that of the binary file just
    /// read) the defaults such a file was written with: a file without them read their type's
    /// zero (see [`crate::format`]).
    pub(crate) fn set_defaults_before(&mut self, version: u32) {
        if version < 2 {
            self.physics.set_v1_defaults();
        }
        if version < 5 {
            self.preparation.settle_gravity_factor =
                PreparationSection::default().settle_gravity_factor;
        }
    }
}
impl PhysicsSection {
    /// Gives the keys added in layout version 2 (the contact options) the defaults a version-1
    /// file was written with: a file without them read their type's zero (see
    /// [`crate::format`]).
    pub(crate) fn set_v1_defaults(&mut self) {
        let d = PhysicsSection::default();
        self.tangential = d.tangential;
        self.tangential_damping = d.tangential_damping;
        self.x_gammat = d.x_gammat;
        self.tangential_beta = d.tangential_beta;
        self.tangential_restitution = d.tangential_restitution;
        self.rolling = d.rolling;
        self.k_roll = d.k_roll;
        self.gamma_roll = d.gamma_roll;
    }
}

impl Default for PhysicsSection {
    fn default() -> Self {
        PhysicsSection {
            gravity_m_s2: 9.81e-3,
            dt_fraction: 0.2,
            skin_fraction: 0.1,
            damping: "paper".into(),
            beta: 0.002,
            beta_preparation: 0.002,
            damping_preparation: None,
            mass_scaling: 1000.0,
            threads: 0,
            tangential: "mindlin".into(),
            tangential_damping: "none".into(),
            x_gammat: 1.0,
            tangential_beta: None,
            tangential_restitution: None,
            rolling: "none".into(),
            k_roll: None,
            gamma_roll: None,
        }
    }
}
impl Default for PreparationSection {
    fn default() -> Self {
        PreparationSection {
            ratio_target: 0.01,
            growth_steps: 20_000,
            top_wall_raised_mm: 1000.0,
            top_stress_kpa: Some(0.302),
            press_speed_m_s: 0.005,
            check_every_steps: 500,
            min_steps_per_phase: 2000,
            max_steps_per_phase: 3_000_000,
            local_damping: 0.0,
            settle_gravity_factor: 1.0,
        }
    }
}
impl Default for DropSection {
    fn default() -> Self {
        DropSection {
            h0_mm: 425.0,
            ratio_target: 0.01,
            kinetic_fraction: 1e-4,
            check_every_steps: 500,
            max_real_time_s: 5.0,
        }
    }
}
impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            series_every_steps: 500,
            vtk_every_real_s: 0.05,
            plots: true,
            snapshot_times_real_s: Vec::new(),
        }
    }
}

/// A scenario error: the file, the line (when known), the field and what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("{file}{}: {field}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct ScenarioError {
    /// The file (or `<built-in>`).
    pub file: String,
    /// Line number, 1-based, when known.
    pub line: Option<usize>,
    /// The field, as `section.key`.
    pub field: String,
    /// What is wrong, with the allowed range.
    pub message: String,
}

/// The contact keywords a command line or a Python call gives over a scenario's or a run's
/// contact law: the `[physics]` keys of the tangential law, the tangential dashpot and rolling
/// resistance, and `material.rolling_friction` (the units are those keys'). Each `None` keeps
/// what the scenario (or the base options) had.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactKeywords {
    /// `physics.tangential`.
    pub tangential: Option<String>,
    /// `physics.tangential_damping`.
    pub tangential_damping: Option<String>,
    /// `physics.x_gammat`.
    pub x_gammat: Option<f64>,
    /// `physics.tangential_beta`.
    pub tangential_beta: Option<f64>,
    /// `physics.tangential_restitution`.
    pub tangential_restitution: Option<f64>,
    /// `physics.rolling`.
    pub rolling: Option<String>,
    /// `physics.k_roll`, N/m.
    pub k_roll: Option<f64>,
    /// `physics.gamma_roll`, N s/m.
    pub gamma_roll: Option<f64>,
    /// `material.rolling_friction`.
    pub rolling_friction: Option<f64>,
}

impl ContactKeywords {
    /// The keywords given, over `base` (the rolling friction is a material's, so it is not
    /// among the options). A dashpot parameter given alone keeps `base`'s dashpot; a rolling
    /// parameter given alone keeps `base`'s rolling model.
    pub fn options(
        &self,
        base: crate::contact::ContactOptions,
    ) -> crate::Result<crate::contact::ContactOptions> {
        use crate::contact::{RollingModel, TangentialDamping, TangentialModel};
        let mut o = base;
        if let Some(t) = &self.tangential {
            o.tangential = TangentialModel::from_name(t)?;
        }
        if self.tangential_damping.is_some()
            || self.x_gammat.is_some()
            || self.tangential_beta.is_some()
            || self.tangential_restitution.is_some()
        {
            let name = match &self.tangential_damping {
                Some(n) => n.as_str(),
                None => base.tangential_damping.name(),
            };
            let x = match base.tangential_damping {
                TangentialDamping::XGammat(x) => x,
                _ => 1.0,
            };
            o.tangential_damping = TangentialDamping::from_name(
                name,
                self.x_gammat.unwrap_or(x),
                self.tangential_beta,
                self.tangential_restitution,
            )?;
        }
        if self.rolling.is_some() || self.k_roll.is_some() || self.gamma_roll.is_some() {
            let name = match &self.rolling {
                Some(n) => n.as_str(),
                None => base.rolling.name(),
            };
            let (k0, g0) = match base.rolling {
                RollingModel::Sds { k_roll, gamma_roll } => (k_roll, gamma_roll),
                _ => (f64::NAN, 0.0),
            };
            o.rolling = RollingModel::from_name_with(
                name,
                self.k_roll.unwrap_or(k0),
                self.gamma_roll.unwrap_or(g0),
            )?;
        }
        Ok(o)
    }
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = read_text(path)?;
        Scenario::from_str_named(&text, &path.display().to_string())
    }

    /// Parses and validates scenario text; `file` names it in errors.
    pub fn from_str_named(text: &str, file: &str) -> Result<Scenario, ScenarioError> {
        let sc: Scenario = toml::from_str(text).map_err(|e| toml_error(text, file, &e))?;
        sc.validate().map_err(|e| ScenarioError {
            file: file.into(),
            line: crate::io::materials::locate_entry(text, &e.field)
                .or_else(|| locate(text, &e.field)),
            field: e.field.clone(),
            message: e.message.clone(),
        })?;
        Ok(sc)
    }

    /// Checks every range; the error names the field (`section.key`), the value and the
    /// allowed range (no file: [`Scenario::from_str_named`] adds it, with the line). Boxed, as
    /// errors are rare and results are passed around often.
    pub fn validate(&self) -> Result<(), Box<ValidationError>> {
        fn bad(
            field: &str,
            value: impl std::fmt::Display,
            allowed: &str,
        ) -> Result<(), Box<ValidationError>> {
            Err(Box::new(ValidationError::range(field, value, allowed)))
        }
        let m = &self.material;
        if Material::by_name(&m.base).is_none() {
            return Err(Box::new(ValidationError::new(
                "material.base",
                &m.base,
                "aluminium, steel",
                format!("unknown material '{}' (allowed: aluminium, steel)", m.base),
            )));
        }
        let mat = self.material().map_err(|e| {
            let s = e.to_string();
            let (key, value, allowed) = match &e {
                crate::Error::Param {
                    field,
                    value,
                    allowed,
                } => (field.clone(), value.clone(), allowed.clone()),
                _ => (
                    s.split(' ').next().unwrap_or("").to_string(),
                    String::new(),
                    String::new(),
                ),
            };
            let key = match key.as_str() {
                "shear_modulus" => "shear_modulus_pa",
                "density" => "density_kg_m3",
                k => k,
            };
            Box::new(ValidationError::new(
                &format!("material.{key}"),
                value,
                &allowed,
                s,
            ))
        })?;
        let fp = m.friction_preparation;
        if !(fp.is_finite() && fp >= 0.0) {
            return bad("material.friction_preparation", fp, "friction >= 0");
        }
        let _ = mat;
        // Named materials, pairs and size distributions (None for files without them).
        let table = if crate::io::materials::is_extended(self) {
            Some(crate::io::materials::material_table(self)?)
        } else {
            None
        };
        let p = &self.particles;
        if p.count == 0 || p.count > 50_000_000 {
            return bad("particles.count", p.count, "1 ..= 50000000");
        }
        if !(p.radius_mm.is_finite() && p.radius_mm > 0.0) {
            return bad("particles.radius_mm", p.radius_mm, "radius > 0 mm");
        }
        if !(p.radius_spread.is_finite() && (0.0..0.5).contains(&p.radius_spread)) {
            return bad(
                "particles.radius_spread",
                p.radius_spread,
                "0 <= spread < 0.5",
            );
        }
        if !(p.initial_radius_mm.is_finite()
            && p.initial_radius_mm > 0.0
            && p.initial_radius_mm <= p.radius_mm)
        {
            return bad(
                "particles.initial_radius_mm",
                p.initial_radius_mm,
                "0 < initial radius <= radius_mm",
            );
        }
        let c = &self.container;
        let components = table
            .as_ref()
            .map(|t| t.components.as_slice())
            .unwrap_or(&[]);
        let dmax = if components.is_empty() {
            2.0 * p.radius_mm * (1.0 + p.radius_spread)
        } else {
            components
                .iter()
                .map(|c| c.law.limits().1 * 1e3)
                .fold(0.0, f64::max)
        };
        if let Some(f) = p.initial_radius_fraction {
            if !(f.is_finite() && f > 0.0 && f <= 1.0) {
                return bad(
                    "particles.initial_radius_fraction",
                    f,
                    "0 < initial/final radius <= 1",
                );
            }
        }
        for (k, v) in [
            ("container.width_mm", c.width_mm),
            ("container.depth_mm", c.depth_mm),
            ("container.height_mm", c.height_mm),
        ] {
            if !(v.is_finite() && v > dmax) {
                return bad(k, v, &format!("wider than one sphere diameter ({dmax} mm)"));
            }
        }
        if table.is_none() && self.wall_material().is_none() {
            return Err(Box::new(ValidationError::new(
                "container.wall",
                &c.wall,
                "same, rigid",
                format!("unknown wall material '{}' (allowed: same, rigid)", c.wall),
            )));
        }
        // At the initial radius, random placement fails well before a solid fraction of 0.35.
        let (r0, solid) = if components.is_empty() {
            let r0 = p.initial_radius_mm * (1.0 + p.radius_spread);
            (r0, p.count as f64 * sphere_volume(r0))
        } else {
            // The expected solid volume of the drawn spheres at their initial radii.
            let f = self.initial_radius_fraction();
            let n = crate::psd::counts(components, p.count);
            let v: f64 = components
                .iter()
                .zip(&n)
                .map(|(c, &k)| k as f64 * c.law.mean_d3() * 1e9 * std::f64::consts::PI / 6.0)
                .sum();
            (0.5 * dmax * f, v * f * f * f)
        };
        let free = (c.width_mm - 2.0 * r0) * (c.depth_mm - 2.0 * r0) * (c.height_mm - 2.0 * r0);
        if free <= 0.0 || solid / (c.width_mm * c.depth_mm * c.height_mm) > 0.35 {
            return bad(
                "particles.count",
                p.count,
                &format!(
                    "at most {} spheres of radius {} mm fit the container for random placement (solid fraction 0.35)",
                    if components.is_empty() {
                        (0.35 * c.width_mm * c.depth_mm * c.height_mm / sphere_volume(r0)) as u64
                    } else {
                        (0.35 * c.width_mm * c.depth_mm * c.height_mm * p.count as f64 / solid)
                            as u64
                    },
                    if components.is_empty() {
                        p.initial_radius_mm
                    } else {
                        r0
                    }
                ),
            );
        }
        let ph = &self.physics;
        if !(ph.gravity_m_s2.is_finite() && ph.gravity_m_s2 >= 0.0) {
            return bad("physics.gravity_m_s2", ph.gravity_m_s2, ">= 0 m/s^2");
        }
        let ts = &self.timestep;
        if !(ts.max_fraction.is_finite() && ts.max_fraction > 0.0 && ts.max_fraction <= 1.0) {
            return bad(
                "timestep.max_fraction",
                ts.max_fraction,
                "0 < dt_max/t_R <= 1",
            );
        }
        let ck = &self.checks;
        if !(ck.max_dt_fraction.is_finite() && (1.0..=100.0).contains(&ck.max_dt_fraction)) {
            return bad("checks.max_dt_fraction", ck.max_dt_fraction, "1 ..= 100");
        }
        if !(ph.dt_fraction.is_finite()
            && ph.dt_fraction > 0.0
            && ph.dt_fraction <= ck.max_dt_fraction)
        {
            return bad(
                "physics.dt_fraction",
                ph.dt_fraction,
                &format!(
                    "0 < dt/t_R <= {} (checks.max_dt_fraction)",
                    ck.max_dt_fraction
                ),
            );
        }
        if !(ph.skin_fraction.is_finite() && ph.skin_fraction > 0.0 && ph.skin_fraction <= 2.0) {
            return bad(
                "physics.skin_fraction",
                ph.skin_fraction,
                "0 < skin/radius <= 2",
            );
        }
        // A word, not a number: say which words are allowed rather than "out of range".
        let unknown = |field: &str, d: &str| {
            let allowed = crate::contact::damping::damping_names();
            Box::new(ValidationError::new(
                field,
                d,
                &allowed,
                format!("'{d}' is not a damping model (allowed: {allowed})"),
            ))
        };
        if DampingModel::from_name(&ph.damping, 0.0).is_err() {
            return Err(unknown("physics.damping", &ph.damping));
        }
        if let Some(d) = &ph.damping_preparation {
            if DampingModel::from_name(d, 0.0).is_err() {
                return Err(unknown("physics.damping_preparation", d));
            }
        }
        for (k, v) in [
            ("physics.beta", ph.beta),
            ("physics.beta_preparation", ph.beta_preparation),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return bad(k, v, "0 <= beta <= 1");
            }
        }
        if !(ph.mass_scaling.is_finite() && ph.mass_scaling > 0.0) {
            return bad("physics.mass_scaling", ph.mass_scaling, "> 0");
        }
        if ph.threads > 1024 {
            return bad("physics.threads", ph.threads, "0 ..= 1024");
        }
        // The contact sub-models: each keyword and number, then whether they fit the damping
        // of the drop and of the preparation.
        let word = |field: &str, given: &str, table: &crate::contact::Registry| {
            let allowed = crate::contact::keywords(table);
            Box::new(ValidationError::new(
                field,
                given,
                &allowed,
                format!("'{given}' is not one of: {allowed}"),
            ))
        };
        if crate::contact::TangentialModel::from_name(&ph.tangential).is_err() {
            return Err(word(
                "physics.tangential",
                &ph.tangential,
                crate::contact::tangential::TANGENTIAL_MODELS,
            ));
        }
        let rolling_table = crate::contact::rolling::ROLLING_MODELS;
        if !crate::contact::is_keyword(rolling_table, &ph.rolling) {
            return Err(word("physics.rolling", &ph.rolling, rolling_table));
        }
        if ph.rolling == "sds" {
            match ph.k_roll {
                Some(k) if k.is_finite() && k > 0.0 => {}
                Some(k) => return bad("physics.k_roll", k, "> 0 N/m"),
                None => {
                    return bad(
                        "physics.k_roll",
                        "absent",
                        "> 0 N/m (rolling = sds needs its spring stiffness)",
                    )
                }
            }
        }
        if let Some(g) = ph.gamma_roll {
            if !(g.is_finite() && g >= 0.0) {
                return bad("physics.gamma_roll", g, ">= 0 N s/m");
            }
        }
        let td = crate::contact::tangential_damping::TANGENTIAL_DAMPING_MODELS;
        if !crate::contact::is_keyword(td, &ph.tangential_damping) {
            return Err(word(
                "physics.tangential_damping",
                &ph.tangential_damping,
                td,
            ));
        }
        if !(ph.x_gammat.is_finite() && ph.x_gammat >= 0.0) {
            return bad("physics.x_gammat", ph.x_gammat, ">= 0");
        }
        if let Some(b) = ph.tangential_beta {
            if !(b.is_finite() && (0.0..=1.0).contains(&b)) {
                return bad("physics.tangential_beta", b, "0 <= beta <= 1");
            }
            if ph.tangential_restitution.is_some() {
                return bad(
                    "physics.tangential_beta",
                    b,
                    "absent when physics.tangential_restitution is given (one of the two)",
                );
            }
        }
        if let Some(e) = ph.tangential_restitution {
            if !(e.is_finite() && e > 0.0 && e <= 1.0) {
                return bad("physics.tangential_restitution", e, "0 < e <= 1");
            }
        }
        if let Some(mu_r) = self.material.rolling_friction {
            if !(mu_r.is_finite() && mu_r >= 0.0) {
                return bad("material.rolling_friction", mu_r, ">= 0");
            }
        }
        let opts = self.contact_options().map_err(|e| {
            Box::new(ValidationError::range(
                "physics.tangential_damping",
                &ph.tangential_damping,
                &e.to_string(),
            ))
        })?;
        for (field, damping) in [
            (
                "physics.damping",
                DampingModel::from_name(&ph.damping, ph.beta),
            ),
            (
                "physics.damping_preparation",
                DampingModel::from_name(
                    ph.damping_preparation.as_deref().unwrap_or(&ph.damping),
                    ph.beta_preparation,
                ),
            ),
        ] {
            let model = crate::contact::ContactModel {
                damping: damping.unwrap_or_default(),
                ..Default::default()
            }
            .with_options(opts);
            if let Err(e) = model.check() {
                if let crate::error::Error::Param { field, allowed, .. } = &e {
                    if field == "rolling" {
                        return bad("physics.rolling", &ph.rolling, allowed);
                    }
                }
                return bad(
                    "physics.tangential_damping",
                    &ph.tangential_damping,
                    &format!("{e} (with {field})"),
                );
            }
        }
        let pr = &self.preparation;
        if !(pr.ratio_target.is_finite() && pr.ratio_target > 0.0 && pr.ratio_target < 1.0) {
            return bad("preparation.ratio_target", pr.ratio_target, "0 < ratio < 1");
        }
        if pr.check_every_steps == 0 {
            return bad("preparation.check_every_steps", 0, ">= 1");
        }
        if let Some(t) = pr.top_stress_kpa {
            if !(t.is_finite() && t > 0.0) {
                return bad(
                    "preparation.top_stress_kpa",
                    t,
                    "> 0 kPa (or leave it out for a fixed top wall)",
                );
            }
        }
        if !(pr.press_speed_m_s.is_finite() && pr.press_speed_m_s > 0.0) {
            return bad("preparation.press_speed_m_s", pr.press_speed_m_s, "> 0 m/s");
        }
        if !(pr.local_damping.is_finite() && (0.0..1.0).contains(&pr.local_damping)) {
            return bad(
                "preparation.local_damping",
                pr.local_damping,
                "0 <= alpha < 1",
            );
        }
        if !(pr.settle_gravity_factor.is_finite()
            && (1.0..=1e4).contains(&pr.settle_gravity_factor))
        {
            return bad(
                "preparation.settle_gravity_factor",
                pr.settle_gravity_factor,
                "1 to 10000",
            );
        }
        if pr.max_steps_per_phase < pr.min_steps_per_phase {
            return bad(
                "preparation.max_steps_per_phase",
                pr.max_steps_per_phase,
                ">= min_steps_per_phase",
            );
        }
        if !(pr.top_wall_raised_mm.is_finite() && pr.top_wall_raised_mm >= c.height_mm) {
            return bad(
                "preparation.top_wall_raised_mm",
                pr.top_wall_raised_mm,
                ">= container.height_mm",
            );
        }
        let d = &self.drop;
        if !(d.h0_mm.is_finite() && d.h0_mm >= 0.0 && d.h0_mm <= 100_000.0) {
            return bad("drop.h0_mm", d.h0_mm, "0 ..= 100000 mm");
        }
        if !(d.ratio_target.is_finite() && d.ratio_target > 0.0 && d.ratio_target < 1.0) {
            return bad("drop.ratio_target", d.ratio_target, "0 < ratio < 1");
        }
        if d.check_every_steps == 0 {
            return bad("drop.check_every_steps", 0, ">= 1");
        }
        if !(d.kinetic_fraction.is_finite()
            && d.kinetic_fraction > 0.0
            && d.kinetic_fraction <= 1.0)
        {
            return bad(
                "drop.kinetic_fraction",
                d.kinetic_fraction,
                "0 < fraction <= 1",
            );
        }
        if !(d.max_real_time_s.is_finite() && d.max_real_time_s > 0.0) {
            return bad("drop.max_real_time_s", d.max_real_time_s, "> 0 s");
        }
        let o = &self.output;
        if o.series_every_steps == 0 {
            return bad("output.series_every_steps", 0, ">= 1");
        }
        if !(o.vtk_every_real_s.is_finite() && o.vtk_every_real_s >= 0.0) {
            return bad("output.vtk_every_real_s", o.vtk_every_real_s, ">= 0 s");
        }
        if o.snapshot_times_real_s.len() > MAX_SNAPSHOT_TIMES {
            return bad(
                "output.snapshot_times_real_s",
                format!("{} times", o.snapshot_times_real_s.len()),
                &format!("at most {MAX_SNAPSHOT_TIMES} times"),
            );
        }
        if let Some(t) = o
            .snapshot_times_real_s
            .iter()
            .find(|t| !(t.is_finite() && **t >= 0.0))
        {
            return bad(
                "output.snapshot_times_real_s",
                t,
                "times >= 0 s (real-equivalent, since the release)",
            );
        }
        let cp = &self.checkpoint;
        if !(cp.every_wall_s.is_finite() && cp.every_wall_s >= 0.0) {
            return bad(
                "checkpoint.every_wall_s",
                cp.every_wall_s,
                ">= 0 s (0: no timed checkpoints)",
            );
        }
        if ck.every_steps == 0 {
            return bad("checks.every_steps", 0, ">= 1");
        }
        if !(ck.max_overlap_fraction.is_finite()
            && ck.max_overlap_fraction > 0.0
            && ck.max_overlap_fraction <= 1.0)
        {
            return bad(
                "checks.max_overlap_fraction",
                ck.max_overlap_fraction,
                "0 < overlap/radius <= 1",
            );
        }
        if !(ck.max_energy_created_fraction.is_finite() && ck.max_energy_created_fraction > 0.0) {
            return bad(
                "checks.max_energy_created_fraction",
                ck.max_energy_created_fraction,
                "> 0",
            );
        }
        Ok(())
    }

    /// Validates a scenario read back from a sample or checkpoint file. Its run-control
    /// sections are not stored, so a time step above 1 t_R that `checks.max_dt_fraction`
    /// allowed when the file was written is accepted here (a command using it must allow it
    /// again).
    pub fn validate_stored(&self) -> Result<(), Box<ValidationError>> {
        let mut s = self.clone();
        if s.physics.dt_fraction.is_finite() {
            s.checks.max_dt_fraction = s.physics.dt_fraction.clamp(1.0, 100.0);
        }
        s.validate()
    }

    /// The sphere material with the drop's friction.
    pub fn material(&self) -> crate::Result<Material> {
        let m = &self.material;
        let mat = Material::by_name(&m.base)
            .ok_or_else(|| crate::Error::param("material.base", &m.base, "aluminium or steel"))?
            .with_overrides(m.shear_modulus_pa, m.poisson, m.density_kg_m3, m.friction)?
            .with_rolling_friction(m.rolling_friction)?;
        Ok(mat)
    }

    /// The wall material keyword, parsed (a material's name gives its index in
    /// [`Scenario::material_table`]).
    pub fn wall_material(&self) -> Option<WallMaterial> {
        match self.container.wall.as_str() {
            "same" => Some(WallMaterial::SameAsParticle),
            "rigid" => Some(WallMaterial::Rigid),
            _ => crate::io::materials::material_table(self)
                .ok()
                .map(|t| t.wall),
        }
    }

    /// The resolved materials, wall, pairs and size distribution (see
    /// [`crate::io::materials`]).
    pub fn material_table(
        &self,
    ) -> Result<crate::io::materials::MaterialTable, Box<ValidationError>> {
        crate::io::materials::material_table(self)
    }

    /// The resolved table of a scenario that uses named materials, pairs or a distribution
    /// (None for one that does not: it runs exactly as before they existed).
    pub fn extended_table(&self) -> crate::Result<Option<crate::io::materials::MaterialTable>> {
        if crate::io::materials::is_extended(self) {
            Ok(Some(self.material_table()?))
        } else {
            Ok(None)
        }
    }

    /// The drop's pair overrides of `t`, each restitution turned into the beta of the drop's
    /// damping model that gives it: bisection on simulated normal impacts of the pair's two
    /// materials ([`crate::protocol::impact::beta_for_restitution`]). With a contact dashpot
    /// on the reduced mass, Hertz contacts have a restitution that depends on beta alone, so
    /// this beta holds at every speed and size.
    pub fn pair_overrides(
        &self,
        t: &crate::io::materials::MaterialTable,
    ) -> crate::Result<Vec<crate::material::PairOverride>> {
        use crate::protocol::impact::{beta_for_restitution, ImpactSpec, Target};
        let mut out = Vec::new();
        for (o, e) in &t.pairs {
            let mut o = o.clone();
            if let Some(e) = e {
                let a = t.materials[o.materials[0] as usize].clone();
                let b = t.materials[o.materials[1] as usize].clone();
                let mut spec = ImpactSpec::new(a, Target::Sphere, 0.1, 0.0)?;
                spec.damping = self.damping(0.0)?;
                spec.target_material = Some(b);
                spec.radius = 0.5 * self.drop_settings_diameter(t);
                o.beta = Some(beta_for_restitution(&spec, *e)?.0);
            }
            out.push(o);
        }
        Ok(out)
    }

    /// The nominal diameter of `t`'s spheres, m: the requested mass-median, or `radius_mm`'s.
    fn drop_settings_diameter(&self, t: &crate::io::materials::MaterialTable) -> f64 {
        if t.components.is_empty() {
            2.0 * self.particles.radius_mm * 1e-3
        } else {
            crate::psd::requested_mass_percentile(&t.components, 0.5)
        }
    }

    /// Placement radius over final radius of a distribution's spheres (default 0.75).
    pub fn initial_radius_fraction(&self) -> f64 {
        self.particles.initial_radius_fraction.unwrap_or(0.75)
    }

    /// The contact sub-models of `[physics]` (tangential law, tangential dashpot, rolling
    /// resistance).
    pub fn contact_options(&self) -> crate::Result<crate::contact::ContactOptions> {
        let ph = &self.physics;
        Ok(crate::contact::ContactOptions {
            tangential: crate::contact::TangentialModel::from_name(&ph.tangential)?,
            tangential_damping: crate::contact::TangentialDamping::from_name(
                &ph.tangential_damping,
                ph.x_gammat,
                ph.tangential_beta,
                ph.tangential_restitution,
            )?,
            rolling: crate::contact::RollingModel::from_name_with(
                &ph.rolling,
                ph.k_roll.unwrap_or(f64::NAN),
                ph.gamma_roll.unwrap_or(0.0),
            )?,
        })
    }

    /// Writes the contact keywords given into `[physics]` and `material.rolling_friction`
    /// (not validated: [`Scenario::validate`] checks them with the rest). A tangential beta or
    /// restitution given replaces both, since the two exclude each other.
    pub fn set_contact_keywords(&mut self, k: &ContactKeywords) {
        let ph = &mut self.physics;
        if let Some(t) = &k.tangential {
            ph.tangential = t.clone();
        }
        if let Some(t) = &k.tangential_damping {
            ph.tangential_damping = t.clone();
        }
        if let Some(x) = k.x_gammat {
            ph.x_gammat = x;
        }
        if k.tangential_beta.is_some() || k.tangential_restitution.is_some() {
            ph.tangential_beta = k.tangential_beta;
            ph.tangential_restitution = k.tangential_restitution;
        }
        if let Some(r) = &k.rolling {
            ph.rolling = r.clone();
        }
        if k.k_roll.is_some() {
            ph.k_roll = k.k_roll;
        }
        if k.gamma_roll.is_some() {
            ph.gamma_roll = k.gamma_roll;
        }
        if k.rolling_friction.is_some() {
            self.material.rolling_friction = k.rolling_friction;
        }
    }

    /// The drop's damping model.
    pub fn damping(&self, beta: f64) -> crate::Result<DampingModel> {
        DampingModel::from_name(&self.physics.damping, beta)
    }

    /// The preparation's damping model.
    pub fn damping_preparation(&self) -> crate::Result<DampingModel> {
        let name = self
            .physics
            .damping_preparation
            .as_deref()
            .unwrap_or(&self.physics.damping);
        DampingModel::from_name(name, self.physics.beta_preparation)
    }

    /// The engine settings of a run: time step, gravity, threads, instability guard (not
    /// validated: [`Scenario::preparation_settings`] and [`Scenario::drop_settings`] are).
    pub fn run_settings(&self) -> RunSettings {
        RunSettings {
            dt_fraction: self.physics.dt_fraction,
            max_dt_fraction: self.checks.max_dt_fraction,
            gravity_m_s2: self.physics.gravity_m_s2,
            threads: self.physics.threads,
            guard: GuardLimits {
                max_overlap_fraction: self.checks.max_overlap_fraction,
                max_energy_created_fraction: self.checks.max_energy_created_fraction,
            },
            guard_every_steps: self.checks.every_steps,
        }
    }

    /// The prism of `[container]`, m.
    pub fn prism(&self) -> Prism {
        Prism {
            width: self.container.width_mm * 1e-3,
            depth: self.container.depth_mm * 1e-3,
            height: self.container.height_mm * 1e-3,
        }
    }

    /// The preparation's settings, after checking every range (the error names the field
    /// and the allowed range).
    pub fn preparation_settings(&self) -> crate::Result<PreparationSettings> {
        self.validate()?;
        let (p, pr) = (&self.particles, &self.preparation);
        let table = self.extended_table()?;
        let (material, more_materials, wall, pairs) = match &table {
            Some(t) => (
                t.materials[0].clone(),
                t.materials[1..].to_vec(),
                t.wall,
                // A pair's beta is the drop's; its friction holds from phase 2 on.
                t.pairs
                    .iter()
                    .map(|(o, _)| crate::material::PairOverride {
                        beta: None,
                        ..o.clone()
                    })
                    .collect(),
            ),
            None => (
                self.material()?,
                Vec::new(),
                self.wall_material().unwrap_or_default(),
                Vec::new(),
            ),
        };
        let components = table
            .as_ref()
            .map(|t| t.components.as_slice())
            .unwrap_or(&[]);
        let (spheres, radius, initial_radius) = if components.is_empty() {
            (None, p.radius_mm * 1e-3, p.initial_radius_mm * 1e-3)
        } else {
            let drawn = crate::psd::draw(components, p.count, p.seed);
            let r = 0.5 * crate::psd::requested_mass_percentile(components, 0.5);
            (
                Some(drawn.into_iter().map(|(d, k)| (0.5 * d, k)).collect()),
                r,
                r * self.initial_radius_fraction(),
            )
        };
        Ok(PreparationSettings {
            run: self.run_settings(),
            prism: self.prism(),
            material,
            friction_preparation: self.material.friction_preparation,
            more_materials,
            spheres,
            pairs,
            damping: self.damping_preparation()?,
            contact: self.contact_options()?,
            wall,
            count: p.count,
            radius,
            radius_spread: p.radius_spread,
            initial_radius,
            seed: p.seed,
            skin_fraction: self.physics.skin_fraction,
            ratio_target: pr.ratio_target,
            growth_steps: pr.growth_steps,
            top_wall_raised: pr.top_wall_raised_mm * 1e-3,
            top_stress_pa: pr.top_stress_kpa.map(|t| t * 1e3),
            press_speed_m_s: pr.press_speed_m_s,
            check_every_steps: pr.check_every_steps,
            min_steps_per_phase: pr.min_steps_per_phase,
            max_steps_per_phase: pr.max_steps_per_phase,
            local_damping: crate::contact::LocalDamping::new(pr.local_damping)?,
            settle_gravity_factor: pr.settle_gravity_factor,
        })
    }

    /// The drop's settings, after checking every range (the error names the field and the
    /// allowed range).
    pub fn drop_settings(&self) -> crate::Result<DropSettings> {
        self.validate()?;
        let d = &self.drop;
        let table = self.extended_table()?;
        let first = match &table {
            Some(t) => t.materials[0].clone(),
            None => self.material()?,
        };
        let mut diameter = 2.0 * self.particles.radius_mm * 1e-3;
        let grading = match &table {
            Some(t) => {
                let (rule, bounds) = if t.components.is_empty() {
                    (
                        format!(
                            "columns of one diameter, {} mm",
                            2.0 * self.particles.radius_mm
                        ),
                        Vec::new(),
                    )
                } else {
                    // h_f's columns are as wide as the mass-median diameter: the size most
                    // of the sample's mass is near (d90 columns would average the surface
                    // over more spheres but miss its dips).
                    let pct = |q| crate::psd::requested_mass_percentile(&t.components, q);
                    diameter = pct(0.5);
                    let mut bounds: Vec<f64> = if self.particles.sieve.is_empty() {
                        vec![pct(0.1), diameter, pct(0.9)]
                    } else {
                        let mut b: Vec<f64> =
                            t.components.iter().map(|c| c.law.limits().1).collect();
                        b.sort_by(f64::total_cmp);
                        b.dedup();
                        b.pop();
                        b
                    };
                    bounds.dedup();
                    (
                        format!(
                            "columns of d50 by mass, {:.3} mm (the requested grading's)",
                            diameter * 1e3
                        ),
                        bounds,
                    )
                };
                Some(crate::protocol::drop::GradingSettings {
                    components: t.components.clone(),
                    names: t.names(),
                    column_rule: rule,
                    class_bounds: bounds,
                })
            }
            None => None,
        };
        let (more_materials, pairs) = match &table {
            Some(t) => (t.materials[1..].to_vec(), self.pair_overrides(t)?),
            None => (Vec::new(), Vec::new()),
        };
        Ok(DropSettings {
            run: self.run_settings(),
            name: self.name.clone(),
            prism: self.prism(),
            diameter,
            friction: first.friction,
            rolling_friction: first.rolling_friction,
            more_materials,
            pairs,
            grading,
            contact: self.contact_options()?,
            damping: self.damping(self.physics.beta)?,
            damping_name: self.physics.damping.clone(),
            beta: self.physics.beta,
            h0_mm: d.h0_mm,
            adaptive_max_fraction: self.timestep.adaptive.then_some(self.timestep.max_fraction),
            mass_scaling: self.physics.mass_scaling,
            max_real_time_s: d.max_real_time_s,
            ratio_target: d.ratio_target,
            kinetic_fraction: d.kinetic_fraction,
            check_every_steps: d.check_every_steps,
            series_every_steps: self.output.series_every_steps,
            vtk_every_real_s: self.output.vtk_every_real_s,
        })
    }

    /// The scenario with its run-control settings (checkpoint intervals, check limits, worker
    /// threads, snapshot times) set to their defaults: two scenarios that agree here give bit-identical runs.
    pub fn physics_only(&self) -> Scenario {
        let mut s = self.clone();
        s.checkpoint = CheckpointSection::default();
        s.checks = ChecksSection::default();
        s.physics.threads = 0;
        s.output.snapshot_times_real_s.clear();
        s
    }

    /// The first field (`section.key`) in which `self` and `other` differ, if any.
    pub fn first_difference(&self, other: &Scenario) -> Option<String> {
        let a = serde_json::to_value(self).ok()?;
        let b = serde_json::to_value(other).ok()?;
        fn walk(a: &serde_json::Value, b: &serde_json::Value, at: &str) -> Option<String> {
            match (a, b) {
                (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
                    for (k, va) in x {
                        let path = if at.is_empty() {
                            k.clone()
                        } else {
                            format!("{at}.{k}")
                        };
                        match y.get(k) {
                            Some(vb) => {
                                if let Some(d) = walk(va, vb, &path) {
                                    return Some(d);
                                }
                            }
                            None => return Some(path),
                        }
                    }
                    None
                }
                _ if a == b => None,
                _ => Some(format!("{at} ({a} vs {b})")),
            }
        }
        walk(&a, &b, "")
    }

    /// Real-equivalent time of a simulated time, s: t / sqrt(L).
    pub fn real_time(&self, t: f64) -> f64 {
        t / self.physics.mass_scaling.sqrt()
    }
}

/// The field named in a toml/serde message such as "unknown field `foo`" or "invalid type ...
/// for key `particles.count`".
fn field_of_message(msg: &str) -> Option<String> {
    if !(msg.contains("field") || msg.contains("key")) {
        return None;
    }
    let start = msg.find('`')?;
    let rest = &msg[start + 1..];
    let end = rest.find('`')?;
    Some(rest[..end].to_string())
}

/// The text of a TOML input file, or an error naming it.
pub(crate) fn read_text(path: &Path) -> Result<String, ScenarioError> {
    std::fs::read_to_string(path).map_err(|e| ScenarioError {
        file: path.display().to_string(),
        line: None,
        field: "(file)".into(),
        message: format!("cannot read: {e}"),
    })
}

/// A TOML parse error of `text` (read from `file`) as a [`ScenarioError`] naming the line and
/// the field.
pub(crate) fn toml_error(text: &str, file: &str, e: &toml::de::Error) -> ScenarioError {
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].lines().count().max(1));
    let msg = e.message().to_string();
    let field = field_of_message(&msg)
        .or_else(|| line.and_then(|l| field_at_line(text, l)))
        .unwrap_or_else(|| "(syntax)".into());
    // An unknown key's span is its whole table: point at the key's own line.
    let line = locate_key(text, &field, line.unwrap_or(1)).or(line);
    ScenarioError {
        file: file.into(),
        line,
        field,
        message: msg,
    }
}

/// `section.key` set on line `line` (1-based), if that line sets a key.
fn field_at_line(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let (lhs, _) = lines.get(line.checked_sub(1)?)?.split_once('=')?;
    let key = lhs.trim();
    let section = lines[..line - 1]
        .iter()
        .rev()
        .find(|l| l.trim().starts_with('['))
        .map(|l| {
            l.trim()
                .trim_matches(|c| c == '[' || c == ']')
                .trim()
                .to_string()
        });
    Some(match section {
        Some(s) => format!("{s}.{key}"),
        None => key.to_string(),
    })
}

/// First line (1-based) at or after `from` whose key is `key`.
pub(crate) fn locate_key(text: &str, key: &str, from: usize) -> Option<usize> {
    text.lines()
        .enumerate()
        .skip(from.saturating_sub(1))
        .find(|(_, l)| l.split_once('=').is_some_and(|(lhs, _)| lhs.trim() == key))
        .map(|(k, _)| k + 1)
}

/// Line (1-based) where `section.key` is set in `text`, if it is.
pub(crate) fn locate(text: &str, field: &str) -> Option<usize> {
    let (section, key) = field.split_once('.')?;
    let mut in_section = false;
    for (k, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            in_section = t.trim_matches(|c| c == '[' || c == ']').trim() == section;
            continue;
        }
        if in_section {
            if let Some((lhs, _)) = t.split_once('=') {
                if lhs.trim() == key {
                    return Some(k + 1);
                }
            }
        }
    }
    None
}

/// The paper's test names (spec section 5): `T` + `A`|`S` + beta number 1..5 + h0 letter a..h.
pub mod paper {
    use super::Scenario;

    /// beta values numbered 1..5.
    pub const BETAS: [f64; 5] = [0.0005, 0.001, 0.002, 0.003, 0.005];
    /// h0 (mm) lettered a..h.
    pub const HEIGHTS_MM: [(char, f64); 8] = [
        ('a', 225.0),
        ('b', 425.0),
        ('c', 800.0),
        ('d', 100.0),
        ('e', 150.0),
        ('f', 600.0),
        ('g', 1000.0),
        ('h', 1200.0),
    ];
    /// The paper's sample SA (aluminium), as a scenario file.
    pub const SA_TOML: &str = include_str!("../../scenarios/paper/sa.toml");
    /// The paper's sample SS (steel), as a scenario file.
    pub const SS_TOML: &str = include_str!("../../scenarios/paper/ss.toml");

    /// The built-in demo: the paper's aluminium drop at a quarter of the size (1500 spheres,
    /// the cross-section halved to 65 x 65 mm so the pile keeps its height), h0 = 225 mm, beta
    /// 0.002, with a quicker preparation (50000 growth steps, preparation dashpot beta 0.5).
    pub fn demo() -> Scenario {
        let mut sc = Scenario::from_str_named(SA_TOML, "scenarios/paper/sa.toml")
            .expect("built-in scenario is valid");
        sc.name = "demo".into();
        sc.particles.count = 1500;
        sc.container.width_mm = 65.0;
        sc.container.depth_mm = 65.0;
        sc.drop.h0_mm = 225.0;
        sc.output.vtk_every_real_s = 0.05;
        // A quicker preparation (the drop's physics is the paper's): half the growth steps and
        // a stronger preparation dashpot, so the demo finishes in a few minutes on two cores.
        sc.preparation.growth_steps = 50_000;
        sc.physics.beta_preparation = 0.5;
        sc
    }

    /// The named presets of [`preset`]: (name, what it is).
    pub const PRESETS: &[(&str, &str)] = &[
        (
            "paper:SA",
            "the paper's sample SA: 6000 aluminium spheres (scenarios/paper/sa.toml)",
        ),
        (
            "paper:SS",
            "the paper's sample SS: 6000 steel spheres (scenarios/paper/ss.toml)",
        ),
        (
            "paper:T<A|S><1..5><a..h>",
            "one of the paper's 80 tests, e.g. paper:TA3b (SA dropped at beta 0.002 from 425 mm)",
        ),
        (
            "demo",
            "the built-in demo: 1500 aluminium spheres dropped from 225 mm (`grainfall demo`)",
        ),
        (
            "default",
            "the code's defaults: what an empty scenario file gives",
        ),
    ];

    /// A named scenario: `paper:SA`, `paper:SS`, a paper test (`paper:TA3b`), `demo` or
    /// `default`; an unknown name is an error listing the allowed ones.
    pub fn preset(name: &str) -> Result<Scenario, String> {
        let allowed = || PRESETS.iter().map(|p| p.0).collect::<Vec<_>>().join(", ");
        match name {
            "paper:SA" => Scenario::from_str_named(SA_TOML, "scenarios/paper/sa.toml")
                .map_err(|e| e.to_string()),
            "paper:SS" => Scenario::from_str_named(SS_TOML, "scenarios/paper/ss.toml")
                .map_err(|e| e.to_string()),
            "demo" => Ok(demo()),
            "default" => Ok(Scenario::default()),
            _ => match name.strip_prefix("paper:") {
                Some(t) if t.starts_with('T') => test(t)
                    .map_err(|e| format!("unknown preset '{name}': {e}; allowed: {}", allowed())),
                _ => Err(format!("unknown preset '{name}' (allowed: {})", allowed())),
            },
        }
    }

    /// The 80 test names, in Table 2/3 order.
    pub fn all_tests() -> Vec<String> {
        let mut v = Vec::new();
        for s in ['A', 'S'] {
            for b in 1..=5 {
                for (h, _) in HEIGHTS_MM {
                    v.push(format!("T{s}{b}{h}"));
                }
            }
        }
        v
    }

    /// The scenario of a named test (e.g. `TA3b`), or an error listing what is allowed.
    pub fn test(name: &str) -> Result<Scenario, String> {
        let c: Vec<char> = name.chars().collect();
        let err = || {
            format!(
                "unknown paper test '{name}' (allowed: T + A|S + 1..5 + a..h, e.g. TA3b; 80 tests)"
            )
        };
        if c.len() != 4 || c[0] != 'T' {
            return Err(err());
        }
        let (text, file) = match c[1] {
            'A' => (SA_TOML, "scenarios/paper/sa.toml"),
            'S' => (SS_TOML, "scenarios/paper/ss.toml"),
            _ => return Err(err()),
        };
        let b = c[2]
            .to_digit(10)
            .filter(|d| (1..=5).contains(d))
            .ok_or_else(err)? as usize;
        let h = HEIGHTS_MM
            .iter()
            .find(|(l, _)| *l == c[3])
            .ok_or_else(err)?
            .1;
        let mut sc = Scenario::from_str_named(text, file).map_err(|e| e.to_string())?;
        sc.name = name.to_string();
        sc.physics.beta = BETAS[b - 1];
        sc.drop.h0_mm = h;
        Ok(sc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_default() {
        let s = Scenario::from_str_named("", "x.toml").unwrap();
        assert_eq!(s, Scenario::default());
    }

    #[test]
    fn errors_name_file_line_and_field() {
        let e = Scenario::from_str_named("[particles]\ncount = 10\nradius_mm = -1\n", "f.toml")
            .unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("f.toml:3") && s.contains("particles.radius_mm"),
            "{s}"
        );
        let e = Scenario::from_str_named("[particles]\ncolour = 1\n", "f.toml").unwrap_err();
        assert!(e.to_string().contains("colour"), "{e}");
        assert_eq!(e.line, Some(2));
    }

    #[test]
    fn validation_errors_are_typed_and_convert_into_the_engine_error() {
        let mut sc = Scenario::default();
        sc.physics.beta = 1.5;
        let e = sc.validate().unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.value.as_str(), e.allowed.as_str()),
            ("physics.beta", "1.5", "0 <= beta <= 1")
        );
        let shown = "physics.beta: 1.5 is out of range (allowed: 0 <= beta <= 1)";
        assert_eq!(e.to_string(), shown);
        assert_eq!(
            (*e).clone().in_file("s.toml", Some(7)).to_string(),
            format!("s.toml:7: {shown}")
        );
        // Through `?` into crate::Error, the message is kept whole.
        let err = sc.drop_settings().unwrap_err();
        assert!(matches!(err, crate::Error::Invalid(_)));
        assert_eq!(err.to_string(), shown);
        sc.physics.beta = 0.002;
        sc.physics.damping = "viscous".into();
        let e = sc.validate().unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.value.as_str()),
            ("physics.damping", "viscous")
        );
        assert!(e.message.contains("allowed: paper,"), "{e}");
    }

    #[test]
    fn all_80_paper_tests_resolve() {
        let names = paper::all_tests();
        assert_eq!(names.len(), 80);
        for n in &names {
            paper::test(n).unwrap();
        }
        let t = paper::test("TS4g").unwrap();
        assert_eq!(
            (t.physics.beta, t.drop.h0_mm, t.material.base.as_str()),
            (0.003, 1000.0, "steel")
        );
        assert!(paper::test("TA6a").is_err());
    }
}
