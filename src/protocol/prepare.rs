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

use crate::contact::ContactModel;
use crate::error::{Error, Result};
use crate::guard::Guard;
use crate::io::scenario::Scenario;
use crate::math::Vec3;
use crate::observe::{coordination, measure_height, unbalanced_force_ratio};
use crate::protocol::servo::Press;
use crate::protocol::setup::{
    auto_threads, guard_of, phase_report, set_dt, MIN_EQUILIBRIUM_COORDINATION,
};
use crate::protocol::{Monitor, PhaseReport, Progress, ResumePoint};
use crate::sim::Simulation;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// The preparation's figures, phase by phase (default: empty, for a state not prepared here).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PreparationReport {
    /// One report per phase, in order.
    pub phases: Vec<PhaseReport>,
    /// Top-wall stress at the end of phase 1 (before gravity), kPa (paper: 0.302 SA, 0.625 SS).
    pub top_stress_phase1_kpa: f64,
    /// Top-wall stress at the end of phase 2's friction step, kPa (paper: 0.215 SA, 0.447 SS).
    pub top_stress_phase2_kpa: f64,
    /// Floor stress with the top wall raised, kPa.
    pub floor_stress_kpa: f64,
    /// Weight of the spheres over the floor area, kPa.
    pub weight_stress_kpa: f64,
    /// Solid fraction of the prepared sample.
    pub packing_fraction: f64,
    /// Height of the prepared sample (column rule), mm.
    pub height_mm: f64,
    /// Height of the top wall at the end of phase 1, mm (moved by the servo, if any).
    pub prism_height_phase1_mm: f64,
    /// Wall-clock time of the whole preparation, s.
    pub wall_clock_s: f64,
}

/// Builds the simulation of a scenario's prism with its spheres randomly placed at the
/// initial radius (no overlap, none touching a wall), no gravity, the preparation friction and
/// damping.
pub fn place(sc: &Scenario) -> Result<Simulation> {
    sc.validate()
        .map_err(|(f, m)| Error::Other(format!("{f}: {m}")))?;
    let mut mat = sc.material()?;
    mat.friction = sc.material.friction_preparation;
    let model = ContactModel {
        damping: sc.damping_preparation()?,
        ..Default::default()
    };
    let mut sim = Simulation::new(model, Vec3::ZERO);
    let m = sim.add_material(mat)?;
    let (w, d, h) = (
        sc.container.width_mm * 1e-3,
        sc.container.depth_mm * 1e-3,
        sc.container.height_mm * 1e-3,
    );
    sim.walls.add_box(Vec3::ZERO, Vec3::new(w, d, h))?;
    let wall = sc.wall_material().unwrap_or_default();
    for wl in sim.walls.walls.iter_mut() {
        wl.material = wall;
    }
    let p = &sc.particles;
    let r_final = p.radius_mm * 1e-3;
    let shrink = p.initial_radius_mm / p.radius_mm;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(p.seed);
    let radii: Vec<f64> = (0..p.count)
        .map(|_| r_final * (1.0 + p.radius_spread * rng.random_range(-1.0..=1.0)) * shrink)
        .collect();
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    // Random sequential addition with a cell grid for the overlap checks.
    let cell = 2.0 * r_max;
    let dims = [
        (w / cell).ceil().max(1.0) as usize,
        (d / cell).ceil().max(1.0) as usize,
        (h / cell).ceil().max(1.0) as usize,
    ];
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let mut placed: Vec<(Vec3, f64)> = Vec::with_capacity(p.count);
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
                p.count
            ))
        })?;
        let [cx, cy, cz] = cell_of(q);
        grid[cx + dims[0] * (cy + dims[1] * cz)].push(placed.len() as u32);
        placed.push((q, r));
    }
    for (q, r) in placed {
        sim.add_sphere(q, r, m)?;
    }
    sim.params.skin = sc.physics.skin_fraction * r_final;
    set_dt(&mut sim, sc)?;
    sim.set_threads(auto_threads(sc.physics.threads, p.count))?;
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
}

/// Prepares the sample of scenario `sc` (phases 1 and 2).
pub fn prepare(
    sc: &Scenario,
    monitor: &mut dyn Monitor,
) -> Result<(Simulation, PreparationReport)> {
    let (sim, state) = start_prepare(sc)?;
    continue_prepare(sim, state, sc, monitor)
}

/// Places the spheres and sets up the growth: the state at the start of the preparation, to
/// run with [`continue_prepare`].
pub fn start_prepare(sc: &Scenario) -> Result<(Simulation, PrepareState)> {
    let mut sim = place(sc)?;
    let pr = &sc.preparation;
    // Phase 1a: growth from the initial to the final radius, in small increments. With a
    // target top-wall stress the top wall first moves up to where the grown spheres fill only
    // GROWTH_SOLID_FRACTION, so they cannot jam while growing.
    let (w, d) = (sc.container.width_mm * 1e-3, sc.container.depth_mm * 1e-3);
    let top = sim.walls.index("top");
    if let (Some(_), Some(top)) = (pr.top_stress_kpa, top) {
        let scale3 = (sc.particles.radius_mm / sc.particles.initial_radius_mm).powi(3);
        let solid: f64 = sim
            .particles
            .radius
            .iter()
            .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * scale3)
            .sum();
        let h = (solid / (w * d * GROWTH_SOLID_FRACTION)).max(sc.container.height_mm * 1e-3);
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
        guard: guard_of(sc),
    };
    Ok((sim, state))
}

/// Runs a preparation from `st` (from [`start_prepare`], or a checkpoint) to its end.
pub fn continue_prepare(
    mut sim: Simulation,
    mut st: PrepareState,
    sc: &Scenario,
    monitor: &mut dyn Monitor,
) -> Result<(Simulation, PreparationReport)> {
    sc.validate()
        .map_err(|(f, m)| Error::Other(format!("{f}: {m}")))?;
    sim.set_threads(auto_threads(sc.physics.threads, sim.particles.len()))?;
    if st.initial_radius_by_id.len() != sim.particles.len() {
        return Err(Error::Other(
            "prepare: the saved initial radii do not match the spheres".into(),
        ));
    }
    let started = Instant::now();
    let wall_before = st.wall_clock_s;
    let mut phase_started = Instant::now();
    let mut phase_before = st.phase_wall_clock_s;
    let pr = &sc.preparation;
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
    let scale = sc.particles.radius_mm / sc.particles.initial_radius_mm;
    loop {
        // A resumable point: between chunks, after their observations.
        if monitor.checkpoint_due(sim.steps) {
            st.guard.check(&sim)?;
            st.wall_clock_s = wall_before + started.elapsed().as_secs_f64();
            st.phase_wall_clock_s = phase_before + phase_started.elapsed().as_secs_f64();
            monitor.checkpoint(ResumePoint::Prepare {
                sim: &sim,
                state: &st,
            })?;
        }
        let stage = st.stage;
        // Advance the stage by one chunk, or end it.
        let finished: Option<bool> = match stage {
            PrepStage::Done => break,
            PrepStage::Growth => {
                if st.steps >= growth {
                    set_dt(&mut sim, sc)?;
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
                    if st.steps % sc.checks.every_steps < chunk {
                        st.guard.check(&sim)?;
                    }
                    None
                }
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
        let r = phase_report(&sim, sc, stage.name(), st.steps, st.ratio, reached, wall);
        monitor.phase_done(&r);
        st.phases.push(r);
        let pressing = pr.top_stress_kpa.is_some() && top.is_some();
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
            PrepStage::Gravity | PrepStage::GravityAfter => {
                sim.params.gravity = Vec3::new(0.0, 0.0, -sc.physics.gravity_m_s2);
                sim.invalidate_forces();
            }
            PrepStage::Press => {
                st.press = Some(Press {
                    wall: top.expect("pressing needs a top wall"),
                    target_pa: pr.top_stress_kpa.unwrap_or(0.0) * 1e3,
                    speed: pr.press_speed_m_s,
                    hold_steps: 500,
                    held: 0,
                });
                st.press_reached = false;
            }
            PrepStage::Friction => {
                sim.materials[0].friction = sc.material()?.friction;
                sim.invalidate_forces();
            }
            PrepStage::Raised => {
                if let Some(top) = sim.walls.by_name_mut("top") {
                    top.point.z = pr.top_wall_raised_mm * 1e-3;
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
        height_mm: {
            let (w, d) = (sc.container.width_mm * 1e-3, sc.container.depth_mm * 1e-3);
            measure_height(
                &sim,
                [0.0, w, 0.0, d],
                0.0,
                2.0 * sc.particles.radius_mm * 1e-3,
            )
            .h_f * 1e3
        },
        prism_height_phase1_mm: st.prism_height_phase1_mm,
        wall_clock_s: wall_before + started.elapsed().as_secs_f64(),
        phases: st.phases,
    };
    Ok((sim, report))
}
