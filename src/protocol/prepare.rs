//! Sample preparation (spec section 4, paper Fig. 7), phase by phase:
//!
//! 1. random non-overlapping placement at the initial radius in the prism; growth to the final
//!    radius with the low preparation friction and no gravity; equilibrium (unbalanced force
//!    ratio at most the target); gravity on; equilibrium;
//! 2. friction raised; equilibrium; top wall raised; equilibrium.
//!
//! The result is the prepared sample at rest in the prism. Phase 3 (the lift by h0 onto a
//! support) belongs to each drop, so that one sample serves every drop height (see
//! [`crate::protocol::drop`]).

use crate::contact::{ContactModel, DampingModel};
use crate::error::{Error, Result};
use crate::guard::Guard;
use crate::material::Material;
use crate::math::{sphere_volume, Vec3};
use crate::observe::{coordination, measure_height, unbalanced_force_ratio};
use crate::protocol::pile::{ramp_gravity, run_quenched, RAMP_CHUNKS, RAMP_CHUNK_STEPS};
use crate::protocol::servo::Press;
use crate::protocol::setup::{
    auto_threads, guard_of, phase_report, set_dt, Prism, RunSettings, MIN_EQUILIBRIUM_COORDINATION,
};
use crate::protocol::{Monitor, PhaseReport, Progress, Protocol, ResumePoint};
use crate::sim::Simulation;
use crate::walls::WallMaterial;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Everything a preparation needs, in SI units (built from a scenario file by
/// `Scenario::preparation_settings`, which checks every range).
#[derive(Clone, Debug, PartialEq)]
pub struct PreparationSettings {
    /// Time step, gravity (switched on in phase 1), threads, instability guard.
    pub run: RunSettings,
    /// The prism, m.
    pub prism: Prism,
    /// The sphere material, with the friction of phase 2 on.
    pub material: Material,
    /// Friction during phase 1 (growth and the first equilibria).
    pub friction_preparation: f64,
    /// The material table after `material` (index 0): a mixture's other sphere materials and
    /// a wall material of its own, with the friction of phase 2 on (empty: one material).
    pub more_materials: Vec<Material>,
    /// The spheres' final radii (m) and material indices, drawn from a size distribution
    /// (None: `count` radii from `radius` and `radius_spread`).
    pub spheres: Option<Vec<(f64, u16)>>,
    /// Overrides of pairs of materials from phase 2 on (their friction: a pair's beta is
    /// the drop's).
    pub pairs: Vec<crate::material::PairOverride>,
    /// The damping model during the preparation.
    pub damping: DampingModel,
    /// The tangential law, tangential dashpot and rolling resistance.
    pub contact: crate::contact::ContactOptions,
    /// What the walls are made of.
    pub wall: WallMaterial,
    /// Number of spheres.
    pub count: usize,
    /// Final (nominal) radius, m.
    pub radius: f64,
    /// Relative radius spread: each radius is radius * (1 + spread * u), u uniform in [-1, 1].
    pub radius_spread: f64,
    /// Radius at the random placement, m; the spheres then grow to `radius`.
    pub initial_radius: f64,
    /// Seed of the random placement.
    pub seed: u64,
    /// Verlet skin over the final radius.
    pub skin_fraction: f64,
    /// Equilibrium when the unbalanced force ratio is at most this.
    pub ratio_target: f64,
    /// Steps over which the spheres grow from the initial to the final radius.
    pub growth_steps: u64,
    /// Height the top wall is raised to in phase 2, m.
    pub top_wall_raised: f64,
    /// Phase-1 top-wall stress, Pa: the top wall presses to it (None: the top wall stays at the
    /// prism height).
    pub top_stress_pa: Option<f64>,
    /// Speed of the pressing top wall, m/s.
    pub press_speed_m_s: f64,
    /// Steps between equilibrium checks.
    pub check_every_steps: u64,
    /// Fewest steps in an equilibrium phase.
    pub min_steps_per_phase: u64,
    /// Most steps in an equilibrium phase (reaching it is reported).
    pub max_steps_per_phase: u64,
    /// Cundall's local damping of the equilibria after the gravity settle (None: none).
    pub local_damping: Option<crate::contact::LocalDamping>,
    /// Multiple of gravity at which the gravity settle collapses the packing before gravity is
    /// ramped down (1: no ramp; see `PreparationSection::settle_gravity_factor`).
    pub settle_gravity_factor: f64,
}

impl PreparationSettings {
    /// The nominal sphere diameter, m (the column width of the height measurement).
    pub fn diameter(&self) -> f64 {
        2.0 * self.radius
    }
}

/// The preparation protocol's types, for its monitors.
pub struct Preparation;

impl Protocol for Preparation {
    type Row = ();
    type State = PrepareState;
    type Result = PreparationReport;
}

/// The preparation's figures, phase by phase (default: empty, for a state not prepared here).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PreparationReport {
    /// One report per phase, in order.
    pub phases: Vec<PhaseReport>,
    /// Top-wall stress at the end of phase 1 (before gravity), kPa (paper: 0.302 SA, 0.625 SS).
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub top_stress_phase1_kpa: f64,
    /// Top-wall stress at the end of phase 2's friction step, kPa (paper: 0.215 SA, 0.447 SS).
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub top_stress_phase2_kpa: f64,
    /// Floor stress with the top wall raised, kPa.
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub floor_stress_kpa: f64,
    /// Weight of the spheres over the floor area, kPa.
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub weight_stress_kpa: f64,
    /// Solid fraction of the prepared sample.
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub packing_fraction: f64,
    /// Height of the prepared sample (column rule), mm.
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub height_mm: f64,
    /// Height of the top wall at the end of phase 1, mm (moved by the servo, if any).
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub prism_height_phase1_mm: f64,
    /// Wall-clock time of the whole preparation, s.
    #[serde(deserialize_with = "crate::protocol::nullable::f64")]
    pub wall_clock_s: f64,
}

/// Builds the simulation of the prism with its spheres randomly placed at the initial radius
/// (no overlap, none touching a wall), no gravity, the preparation friction and damping.
pub fn place(s: &PreparationSettings) -> Result<Simulation> {
    let mut mat = s.material.clone();
    mat.friction = s.friction_preparation;
    let model = ContactModel {
        damping: s.damping,
        ..Default::default()
    }
    .with_options(s.contact);
    model.check()?;
    let mut sim = Simulation::new(model, Vec3::ZERO);
    let m = sim.add_material(mat)?;
    for more in &s.more_materials {
        let mut more = more.clone();
        more.friction = s.friction_preparation;
        sim.add_material(more)?;
    }
    let (w, d, h) = (s.prism.width, s.prism.depth, s.prism.height);
    sim.walls.add_box(Vec3::ZERO, Vec3::new(w, d, h))?;
    for wl in sim.walls.walls.iter_mut() {
        wl.material = s.wall;
    }
    let r_final = s.radius;
    let shrink = s.initial_radius / s.radius;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(s.seed);
    let (radii, materials): (Vec<f64>, Vec<u16>) = match &s.spheres {
        // A distribution's radii were drawn from a stream of their own; placing them in
        // their (shuffled) order puts a mixture's materials and sizes at random.
        Some(list) => list.iter().map(|&(r, k)| (r * shrink, k)).unzip(),
        None => (0..s.count)
            .map(|_| {
                (
                    r_final * (1.0 + s.radius_spread * rng.random_range(-1.0..=1.0)) * shrink,
                    m,
                )
            })
            .unzip(),
    };
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    // Random sequential addition with a cell grid for the overlap checks.
    let cell = 2.0 * r_max;
    let dims = [
        (w / cell).ceil().max(1.0) as usize,
        (d / cell).ceil().max(1.0) as usize,
        (h / cell).ceil().max(1.0) as usize,
    ];
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let mut placed: Vec<(Vec3, f64)> = Vec::with_capacity(s.count);
    let cell_of = |q: Vec3| -> [usize; 3] {
        [
            ((q.x / cell) as usize).min(dims[0] - 1),
            ((q.y / cell) as usize).min(dims[1] - 1),
            ((q.z / cell) as usize).min(dims[2] - 1),
        ]
    };
    let max_attempts = 100_000;
    for (k, &r) in radii.iter().enumerate() {
        let mut ok = None;
        for _ in 0..max_attempts {
            let q = Vec3::new(
                rng.random_range(r..=w - r),
                rng.random_range(r..=d - r),
                rng.random_range(r..=h - r),
            );
            let [cx, cy, cz] = cell_of(q);
            let mut free = true;
            'search: for z in cz.saturating_sub(1)..=(cz + 1).min(dims[2] - 1) {
                for y in cy.saturating_sub(1)..=(cy + 1).min(dims[1] - 1) {
                    for x in cx.saturating_sub(1)..=(cx + 1).min(dims[0] - 1) {
                        for &j in &grid[x + dims[0] * (y + dims[1] * z)] {
                            let (pj, rj) = placed[j as usize];
                            if (pj - q).norm2() < (r + rj) * (r + rj) {
                                free = false;
                                break 'search;
                            }
                        }
                    }
                }
            }
            if free {
                ok = Some(q);
                break;
            }
        }
        let q = ok.ok_or_else(|| {
            Error::Other(format!(
                "particles.count: could not place sphere {} of {} without overlap after {max_attempts} tries: more spheres than fit the container at the initial radius",
                k + 1,
                radii.len()
            ))
        })?;
        let [cx, cy, cz] = cell_of(q);
        grid[cx + dims[0] * (cy + dims[1] * cz)].push(placed.len() as u32);
        placed.push((q, r));
    }
    for ((q, r), k) in placed.into_iter().zip(materials) {
        sim.add_sphere(q, r, k)?;
    }
    sim.params.skin = s.skin_fraction * r_final;
    set_dt(&mut sim, &s.run)?;
    sim.set_threads(auto_threads(s.run.threads, s.count))?;
    Ok(sim)
}

/// Solid fraction the grown spheres would fill when the top wall is raised for growth (a
/// target top-wall stress is then applied by pressing); below random loose packing, so the
/// spheres cannot jam while they grow.
pub const GROWTH_SOLID_FRACTION: f64 = 0.55;

/// The stages of the preparation, in the order they run (the two orders of phase 1 share the
/// later stages).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum PrepStage {
    /// 1: growth to the final radius.
    Growth,
    /// 1: gravity on, settle (with a target top-wall stress).
    Gravity,
    /// 1: the top wall presses to the target stress.
    Press,
    /// 1: equilibrium under the pressed wall.
    PressedEquilibrium,
    /// 1: equilibrium without gravity (fixed top wall, the paper's literal order).
    Equilibrium,
    /// 1: gravity on after it (fixed top wall).
    GravityAfter,
    /// 2: friction raised.
    Friction,
    /// 2: top wall raised.
    Raised,
    /// Finished.
    Done,
}

impl PrepStage {
    /// The phase's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            PrepStage::Growth => "1: growth",
            PrepStage::Gravity | PrepStage::GravityAfter => "1: gravity",
            PrepStage::Press => "1: press",
            PrepStage::PressedEquilibrium | PrepStage::Equilibrium => "1: equilibrium",
            PrepStage::Friction => "2: friction",
            PrepStage::Raised => "2: top wall raised",
            PrepStage::Done => "done",
        }
    }
}

/// Where a preparation is: everything besides the simulation that a resumed preparation needs
/// to continue exactly as an uninterrupted one (saved in checkpoints).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PrepareState {
    /// The current stage.
    pub stage: PrepStage,
    /// Steps taken in the current stage.
    pub steps: u64,
    /// Unbalanced force ratio at the last check of the stage.
    pub ratio: f64,
    /// The press of stage [`PrepStage::Press`].
    pub press: Option<Press>,
    /// Whether the press reached its target.
    pub press_reached: bool,
    /// Radius at placement of each sphere, by identity, m.
    pub initial_radius_by_id: Vec<f64>,
    /// Reports of the finished phases.
    pub phases: Vec<PhaseReport>,
    /// See [`PreparationReport::top_stress_phase1_kpa`].
    pub top_stress_phase1_kpa: f64,
    /// See [`PreparationReport::prism_height_phase1_mm`].
    pub prism_height_phase1_mm: f64,
    /// See [`PreparationReport::top_stress_phase2_kpa`].
    pub top_stress_phase2_kpa: f64,
    /// Wall-clock time of the whole preparation so far, s (over all resumed sessions).
    pub wall_clock_s: f64,
    /// Wall-clock time of the current stage so far, s.
    pub phase_wall_clock_s: f64,
    /// The instability detection.
    pub guard: Guard,
    /// With a gravity ramp (`settle_gravity_factor` > 1): the step of the gravity stage at
    /// which the collapse at the raised gravity ended and the ramp began (None: collapsing).
    #[serde(default, with = "crate::format::since_v5")]
    pub settle_ramp_at: Option<u64>,
}

/// Prepares the sample of `settings` (phases 1 and 2).
pub fn prepare(
    settings: &PreparationSettings,
    monitor: &mut dyn Monitor<Preparation>,
) -> Result<(Simulation, PreparationReport)> {
    let (sim, state) = start_prepare(settings)?;
    continue_prepare(sim, state, settings, monitor)
}

/// Places the spheres and sets up the growth: the state at the start of the preparation, to
/// run with [`continue_prepare`].
pub fn start_prepare(s: &PreparationSettings) -> Result<(Simulation, PrepareState)> {
    let mut sim = place(s)?;
    // Phase 1a: growth from the initial to the final radius, in small increments. With a
    // target top-wall stress the top wall first moves up to where the grown spheres fill only
    // GROWTH_SOLID_FRACTION, so they cannot jam while growing.
    let (w, d) = (s.prism.width, s.prism.depth);
    let top = sim.walls.index("top");
    if let (Some(_), Some(top)) = (s.top_stress_pa, top) {
        let scale3 = (s.radius / s.initial_radius).powi(3);
        let solid: f64 = sim
            .particles
            .radius
            .iter()
            .map(|&r| sphere_volume(r) * scale3)
            .sum();
        let h = (solid / (w * d * GROWTH_SOLID_FRACTION)).max(s.prism.height);
        sim.walls.walls[top].point.z = h;
        sim.walls.walls[top].area = Some(w * d);
        sim.invalidate();
    }
    // Slots may be renumbered at neighbour rebuilds; the radii are kept by identity.
    let mut r0 = vec![0.0; sim.particles.len()];
    for slot in 0..r0.len() {
        r0[sim.particles.id[slot] as usize] = sim.particles.radius[slot];
    }
    let state = PrepareState {
        stage: PrepStage::Growth,
        steps: 0,
        ratio: f64::INFINITY,
        press: None,
        press_reached: false,
        initial_radius_by_id: r0,
        phases: Vec::new(),
        top_stress_phase1_kpa: 0.0,
        prism_height_phase1_mm: f64::NAN,
        top_stress_phase2_kpa: 0.0,
        wall_clock_s: 0.0,
        phase_wall_clock_s: 0.0,
        guard: guard_of(&s.run),
        settle_ramp_at: None,
    };
    Ok((sim, state))
}

/// Runs a preparation from `st` (from [`start_prepare`], or a checkpoint) to its end.
pub fn continue_prepare(
    mut sim: Simulation,
    mut st: PrepareState,
    s: &PreparationSettings,
    monitor: &mut dyn Monitor<Preparation>,
) -> Result<(Simulation, PreparationReport)> {
    sim.set_threads(auto_threads(s.run.threads, sim.particles.len()))?;
    if st.initial_radius_by_id.len() != sim.particles.len() {
        return Err(Error::Other(
            "prepare: the saved initial radii do not match the spheres".into(),
        ));
    }
    let started = Instant::now();
    let wall_before = st.wall_clock_s;
    let mut phase_started = Instant::now();
    let mut phase_before = st.phase_wall_clock_s;
    let pr = s;
    let top = sim.walls.index("top");
    let top_stress = |sim: &Simulation| {
        sim.walls
            .by_name("top")
            .and_then(|t| t.normal_stress())
            .unwrap_or(0.0)
            * 1e-3
    };
    let growth = pr.growth_steps.max(1);
    let chunk = 10u64;
    let scale = s.radius / s.initial_radius;
    loop {
        // A resumable point: between chunks, after their observations.
        if monitor.checkpoint_due(sim.steps) {
            st.guard.check(&sim)?;
            st.wall_clock_s = wall_before + started.elapsed().as_secs_f64();
            st.phase_wall_clock_s = phase_before + phase_started.elapsed().as_secs_f64();
            monitor.checkpoint(ResumePoint {
                sim: &sim,
                state: &st,
            })?;
        }
        let stage = st.stage;
        // Not stored in checkpoints: set for every chunk. Not while the spheres grow, where it
        // holds back the rearrangement that keeps the growing packing from jamming, nor in the
        // gravity settle, whose collapse it slows (alpha 0.7 at 1500 spheres: 503,000 steps
        // instead of 337,000); it is for the equilibria of a packing already in place.
        sim.params.local_damping = match stage {
            PrepStage::Growth | PrepStage::Gravity | PrepStage::GravityAfter => None,
            _ => s.local_damping,
        };
        // Advance the stage by one chunk, or end it.
        let finished: Option<bool> = match stage {
            PrepStage::Done => break,
            PrepStage::Growth => {
                if st.steps >= growth {
                    set_dt(&mut sim, &s.run)?;
                    st.ratio = unbalanced_force_ratio(&sim);
                    Some(true)
                } else {
                    let n = chunk.min(growth - st.steps);
                    sim.run(n)?;
                    st.steps += n;
                    let f = st.steps as f64 / growth as f64;
                    for slot in 0..sim.particles.len() {
                        let r = st.initial_radius_by_id[sim.particles.id[slot] as usize];
                        sim.set_radius(slot, r * (1.0 + (scale - 1.0) * f))?;
                    }
                    if st.steps % pr.check_every_steps < chunk {
                        st.ratio = unbalanced_force_ratio(&sim);
                        monitor.progress(
                            &Progress {
                                phase: stage.name(),
                                steps: st.steps,
                                max_steps: growth,
                                ratio: st.ratio,
                            },
                            &sim,
                        );
                    }
                    if st.steps % s.run.guard_every_steps < chunk {
                        st.guard.check(&sim)?;
                    }
                    None
                }
            }
            PrepStage::Gravity if s.settle_gravity_factor > 1.0 => {
                ramped_settle(&mut sim, &mut st, s, monitor)?
            }
            PrepStage::Press => {
                if st.steps >= pr.max_steps_per_phase || st.press_reached {
                    if let Some(top) = top {
                        sim.walls.walls[top].velocity = Vec3::ZERO;
                    }
                    st.ratio = unbalanced_force_ratio(&sim);
                    Some(st.press_reached)
                } else {
                    let n = pr.check_every_steps;
                    let mut press = st.press.ok_or_else(|| {
                        Error::Other("prepare: press stage without a press".into())
                    })?;
                    let mut reached = st.press_reached;
                    sim.run_with(n, |s| {
                        if !reached {
                            reached = press.update(s);
                        }
                    })?;
                    st.press = Some(press);
                    st.press_reached = reached;
                    st.steps += n;
                    st.ratio = unbalanced_force_ratio(&sim);
                    monitor.progress(
                        &Progress {
                            phase: stage.name(),
                            steps: st.steps,
                            max_steps: pr.max_steps_per_phase,
                            ratio: st.ratio,
                        },
                        &sim,
                    );
                    st.guard.check(&sim)?;
                    None
                }
            }
            _ => {
                // An equilibrium stage.
                if st.steps >= pr.max_steps_per_phase {
                    Some(false)
                } else {
                    let n = pr.check_every_steps.min(pr.max_steps_per_phase - st.steps);
                    sim.run(n)?;
                    st.steps += n;
                    st.ratio = unbalanced_force_ratio(&sim);
                    let packed = coordination(&sim).particles >= MIN_EQUILIBRIUM_COORDINATION;
                    monitor.progress(
                        &Progress {
                            phase: stage.name(),
                            steps: st.steps,
                            max_steps: pr.max_steps_per_phase,
                            ratio: st.ratio,
                        },
                        &sim,
                    );
                    st.guard.check(&sim)?;
                    if st.steps >= pr.min_steps_per_phase && st.ratio <= pr.ratio_target && packed {
                        Some(true)
                    } else {
                        None
                    }
                }
            }
        };
        let Some(reached) = finished else { continue };
        // The stage ended: report it, then enter the next one.
        st.guard.check(&sim)?;
        let wall = phase_before + phase_started.elapsed().as_secs_f64();
        let r = phase_report(
            &sim,
            &s.prism,
            s.diameter(),
            stage.name(),
            st.steps,
            st.ratio,
            reached,
            wall,
        );
        monitor.phase_done(&r);
        st.phases.push(r);
        let pressing = pr.top_stress_pa.is_some() && top.is_some();
        let next = match stage {
            PrepStage::Growth if pressing => PrepStage::Gravity,
            PrepStage::Growth => PrepStage::Equilibrium,
            PrepStage::Gravity => PrepStage::Press,
            PrepStage::Press => PrepStage::PressedEquilibrium,
            PrepStage::PressedEquilibrium => PrepStage::Friction,
            PrepStage::Equilibrium => PrepStage::GravityAfter,
            PrepStage::GravityAfter => PrepStage::Friction,
            PrepStage::Friction => PrepStage::Raised,
            PrepStage::Raised | PrepStage::Done => PrepStage::Done,
        };
        // What the ended stage measured.
        match stage {
            PrepStage::PressedEquilibrium | PrepStage::Equilibrium => {
                st.top_stress_phase1_kpa = top_stress(&sim);
                st.prism_height_phase1_mm = top
                    .map(|t| sim.walls.walls[t].point.z * 1e3)
                    .unwrap_or(f64::NAN);
            }
            PrepStage::Friction => st.top_stress_phase2_kpa = top_stress(&sim),
            _ => {}
        }
        // The next stage's set-up.
        match next {
            PrepStage::Gravity if s.settle_gravity_factor > 1.0 => {
                sim.params.gravity =
                    Vec3::new(0.0, 0.0, -s.run.gravity_m_s2 * s.settle_gravity_factor);
                st.settle_ramp_at = None;
                sim.invalidate_forces();
            }
            PrepStage::Gravity | PrepStage::GravityAfter => {
                sim.params.gravity = Vec3::new(0.0, 0.0, -s.run.gravity_m_s2);
                sim.invalidate_forces();
            }
            PrepStage::Press => {
                let wall = top.expect("pressing needs a top wall");
                let target_pa = pr.top_stress_pa.unwrap_or(0.0);
                st.press = Some(Press {
                    wall,
                    target_pa,
                    speed: pr.press_speed_m_s,
                    hold_steps: 500,
                    held: 0,
                    relieving: sim.walls.walls[wall].normal_stress().unwrap_or(0.0) > target_pa,
                });
                st.press_reached = false;
            }
            PrepStage::Friction => {
                sim.materials[0].friction = s.material.friction;
                for (k, more) in s.more_materials.iter().enumerate() {
                    sim.materials[k + 1].friction = more.friction;
                }
                sim.params.pairs = s.pairs.clone();
                sim.invalidate_forces();
            }
            PrepStage::Raised => {
                if let Some(top) = sim.walls.by_name_mut("top") {
                    top.point.z = pr.top_wall_raised;
                }
                sim.invalidate();
            }
            _ => {}
        }
        st.stage = next;
        st.steps = 0;
        st.ratio = f64::INFINITY;
        phase_started = Instant::now();
        phase_before = 0.0;
        st.guard.reset_energy(&sim);
    }

    sim.params.local_damping = None;
    let last = st
        .phases
        .last()
        .ok_or_else(|| Error::Other("prepare: no phase was run".into()))?;
    let report = PreparationReport {
        top_stress_phase1_kpa: st.top_stress_phase1_kpa,
        top_stress_phase2_kpa: st.top_stress_phase2_kpa,
        floor_stress_kpa: last.floor_stress_kpa.unwrap_or(0.0),
        weight_stress_kpa: last.weight_stress_kpa,
        packing_fraction: last.packing_fraction,
        height_mm: measure_height(&sim, s.prism.floor(), 0.0, s.diameter()).h_f * 1e3,
        prism_height_phase1_mm: st.prism_height_phase1_mm,
        wall_clock_s: wall_before + started.elapsed().as_secs_f64(),
        phases: st.phases,
    };
    monitor.finished(&sim, &report)?;
    Ok((sim, report))
}

/// One chunk of the gravity settle with a ramp (`settle_gravity_factor` k > 1), or its end:
/// the collapse at k g until an equilibrium there (the stage's equilibrium criteria), then
/// gravity lowered to g over [`RAMP_CHUNKS`] chunks of [`RAMP_CHUNK_STEPS`] quenched steps
/// (see [`run_quenched`]), then held at g, still quenched, until the equilibrium criteria hold
/// at g. Returns what an equilibrium stage returns: `Some(reached)` where the stage ends.
fn ramped_settle(
    sim: &mut Simulation,
    st: &mut PrepareState,
    s: &PreparationSettings,
    monitor: &mut dyn Monitor<Preparation>,
) -> Result<Option<bool>> {
    let g = s.run.gravity_m_s2;
    let ramp_steps = RAMP_CHUNKS * RAMP_CHUNK_STEPS;
    if st.steps >= s.max_steps_per_phase {
        return Ok(Some(false));
    }
    let stage = st.stage;
    let n = match st.settle_ramp_at {
        Some(at) if st.steps < at + ramp_steps => {
            let k = (st.steps - at) / RAMP_CHUNK_STEPS + 1;
            let gk = if k == RAMP_CHUNKS {
                g
            } else {
                ramp_gravity(g * s.settle_gravity_factor, g, k)
            };
            sim.params.gravity = Vec3::new(0.0, 0.0, -gk);
            sim.invalidate_forces();
            // The weight changed: the energy balance starts again from here.
            st.guard.reset_energy(sim);
            run_quenched(sim, RAMP_CHUNK_STEPS)?;
            RAMP_CHUNK_STEPS
        }
        Some(_) => {
            let n = s.check_every_steps.min(s.max_steps_per_phase - st.steps);
            run_quenched(sim, n)?;
            n
        }
        None => {
            let n = s.check_every_steps.min(s.max_steps_per_phase - st.steps);
            sim.run(n)?;
            n
        }
    };
    let before = st.steps;
    st.steps += n;
    // Checked and reported every check_every_steps, as an equilibrium stage is.
    if st.steps / s.check_every_steps == before / s.check_every_steps && st.settle_ramp_at.is_some()
    {
        if st.steps % s.run.guard_every_steps < n {
            st.guard.check(sim)?;
        }
        return Ok(None);
    }
    st.ratio = unbalanced_force_ratio(sim);
    let packed = coordination(sim).particles >= MIN_EQUILIBRIUM_COORDINATION;
    monitor.progress(
        &Progress {
            phase: stage.name(),
            steps: st.steps,
            max_steps: s.max_steps_per_phase,
            ratio: st.ratio,
        },
        sim,
    );
    st.guard.check(sim)?;
    let settled = st.steps >= s.min_steps_per_phase && st.ratio <= s.ratio_target && packed;
    Ok(match st.settle_ramp_at {
        None => {
            if settled {
                st.settle_ramp_at = Some(st.steps);
            }
            None
        }
        Some(at) if st.steps <= at + ramp_steps => None,
        Some(_) => settled.then_some(true),
    })
}
