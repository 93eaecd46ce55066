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
use crate::io::scenario::Scenario;
use crate::math::Vec3;
use crate::observe::{coordination, measure_height, unbalanced_force_ratio};
use crate::protocol::servo::Press;
use crate::protocol::{Monitor, PhaseReport, Progress};
use crate::sim::Simulation;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Serialize;
use std::time::Instant;

/// The preparation's figures, phase by phase.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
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
    sim.set_dt_fraction(sc.physics.dt_fraction)?;
    sim.set_threads(auto_threads(sc.physics.threads, p.count))?;
    Ok(sim)
}

/// Fewest sphere–sphere contacts per sphere of a state counted as an equilibrium: in a dilute
/// state the few collision forces are large against gravity and would let the unbalanced force
/// ratio pass its target although nothing is at rest.
pub const MIN_EQUILIBRIUM_COORDINATION: f64 = 1.0;

/// Solid fraction the grown spheres would fill when the top wall is raised for growth (a
/// target top-wall stress is then applied by pressing); below random loose packing, so the
/// spheres cannot jam while they grow.
pub const GROWTH_SOLID_FRACTION: f64 = 0.55;

/// The worker threads for `requested` (0: automatic) and `n` spheres: automatic is one thread
/// below 4000 spheres, where waking a second thread every step costs more than it saves.
pub fn auto_threads(requested: usize, n: usize) -> usize {
    match requested {
        0 if n < 4000 => 1,
        t => t,
    }
}

/// Runs until the unbalanced force ratio is at most `target` (checked every `check` steps,
/// after at least `min` steps) with at least [`MIN_EQUILIBRIUM_COORDINATION`], or `max` steps
/// have passed. Returns (steps, ratio, reached).
#[allow(clippy::too_many_arguments)]
pub fn run_to_equilibrium(
    sim: &mut Simulation,
    phase: &str,
    target: f64,
    check: u64,
    min: u64,
    max: u64,
    monitor: &mut dyn Monitor,
) -> Result<(u64, f64, bool)> {
    let mut steps = 0;
    let mut ratio = f64::INFINITY;
    while steps < max {
        let n = check.min(max - steps);
        sim.run(n)?;
        steps += n;
        ratio = unbalanced_force_ratio(sim);
        let packed = coordination(sim).particles >= MIN_EQUILIBRIUM_COORDINATION;
        monitor.progress(
            &Progress {
                phase,
                steps,
                max_steps: max,
                ratio,
            },
            sim,
        );
        if steps >= min && ratio <= target && packed {
            return Ok((steps, ratio, true));
        }
    }
    Ok((steps, ratio, false))
}

fn kpa(stress_pa: Option<f64>) -> Option<f64> {
    stress_pa.map(|s| s * 1e-3)
}

/// The phase report of the current state.
pub fn phase_report(
    sim: &Simulation,
    sc: &Scenario,
    name: &str,
    steps: u64,
    ratio: f64,
    reached: bool,
    started: Instant,
) -> PhaseReport {
    let (w, d) = (sc.container.width_mm * 1e-3, sc.container.depth_mm * 1e-3);
    let floor = sim.walls.by_name("floor");
    let floor_z = floor.map(|f| f.point.z).unwrap_or(0.0);
    let top = sim.walls.by_name("top").filter(|t| t.active);
    let weight: f64 = sim.particles.mass.iter().sum::<f64>() * -sim.params.gravity.z;
    let hr = measure_height(
        sim,
        [0.0, w, 0.0, d],
        floor_z,
        2.0 * sc.particles.radius_mm * 1e-3,
    );
    PhaseReport {
        name: name.to_string(),
        steps,
        sim_time_s: steps as f64 * sim.params.dt,
        wall_clock_s: started.elapsed().as_secs_f64(),
        ratio,
        reached,
        top_stress_kpa: top.and_then(|t| kpa(t.normal_stress())),
        floor_stress_kpa: floor.and_then(|f| kpa(f.normal_stress())),
        weight_stress_kpa: weight / (w * d) * 1e-3,
        packing_fraction: hr.packing_fraction,
        coordination: coordination(sim).particles,
    }
}

/// Prepares the sample of scenario `sc` (phases 1 and 2).
pub fn prepare(
    sc: &Scenario,
    monitor: &mut dyn Monitor,
) -> Result<(Simulation, PreparationReport)> {
    let t_all = Instant::now();
    let mut sim = place(sc)?;
    let pr = &sc.preparation;
    let mut phases = Vec::new();
    let mut done = |sim: &Simulation,
                    name: &str,
                    steps: u64,
                    ratio: f64,
                    reached: bool,
                    t0: Instant,
                    monitor: &mut dyn Monitor| {
        let r = phase_report(sim, sc, name, steps, ratio, reached, t0);
        monitor.phase_done(&r);
        phases.push(r);
    };

    // Phase 1a: growth from the initial to the final radius, in small increments. With a
    // target top-wall stress the top wall first moves up to where the grown spheres fill only
    // GROWTH_SOLID_FRACTION, so they cannot jam while growing.
    let t0 = Instant::now();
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
    let r0: Vec<f64> = sim.particles.radius.clone();
    let scale = sc.particles.radius_mm / sc.particles.initial_radius_mm;
    let growth = pr.growth_steps.max(1);
    let chunk = 10u64;
    let mut steps = 0;
    while steps < growth {
        let n = chunk.min(growth - steps);
        sim.run(n)?;
        steps += n;
        let f = steps as f64 / growth as f64;
        // Slots may be renumbered at neighbour rebuilds; `r0` is indexed by identity.
        for slot in 0..r0.len() {
            let r = r0[sim.particles.id[slot] as usize];
            sim.set_radius(slot, r * (1.0 + (scale - 1.0) * f))?;
        }
        if steps % pr.check_every_steps < chunk {
            let ratio = unbalanced_force_ratio(&sim);
            monitor.progress(
                &Progress {
                    phase: "1: growth",
                    steps,
                    max_steps: growth,
                    ratio,
                },
                &sim,
            );
        }
    }
    sim.set_dt_fraction(sc.physics.dt_fraction)?;
    let ratio = unbalanced_force_ratio(&sim);
    done(&sim, "1: growth", steps, ratio, true, t0, monitor);

    let equilibrium = |sim: &mut Simulation, name: &str, monitor: &mut dyn Monitor| {
        run_to_equilibrium(
            sim,
            name,
            pr.ratio_target,
            pr.check_every_steps,
            pr.min_steps_per_phase,
            pr.max_steps_per_phase,
            monitor,
        )
    };
    let top_stress = |sim: &Simulation| {
        sim.walls
            .by_name("top")
            .and_then(|t| t.normal_stress())
            .unwrap_or(0.0)
            * 1e-3
    };
    let gravity_on = |sim: &mut Simulation| {
        sim.params.gravity = Vec3::new(0.0, 0.0, -sc.physics.gravity_m_s2);
        sim.invalidate_forces();
    };

    let top1;
    let prism1;
    match (pr.top_stress_kpa, top) {
        (Some(kpa), Some(top)) => {
            // Phase 1b: gravity on, settle: loose spheres without gravity never come to rest.
            let t0 = Instant::now();
            gravity_on(&mut sim);
            let (s, ratio, ok) = equilibrium(&mut sim, "1: gravity", monitor)?;
            done(&sim, "1: gravity", s, ratio, ok, t0, monitor);
            // Phase 1c: the top wall presses down slowly until it carries the target stress.
            let t0 = Instant::now();
            let mut press = Press {
                wall: top,
                target_pa: kpa * 1e3,
                speed: pr.press_speed_m_s,
                hold_steps: 500,
                held: 0,
            };
            let mut steps = 0;
            let mut reached = false;
            while steps < pr.max_steps_per_phase && !reached {
                let n = pr.check_every_steps;
                sim.run_with(n, |s| {
                    if !reached {
                        reached = press.update(s);
                    }
                })?;
                steps += n;
                let ratio = unbalanced_force_ratio(&sim);
                monitor.progress(
                    &Progress {
                        phase: "1: press",
                        steps,
                        max_steps: pr.max_steps_per_phase,
                        ratio,
                    },
                    &sim,
                );
            }
            sim.walls.walls[top].velocity = Vec3::ZERO;
            let ratio = unbalanced_force_ratio(&sim);
            done(&sim, "1: press", steps, ratio, reached, t0, monitor);
            // Phase 1d: equilibrium under the pressed wall.
            let t0 = Instant::now();
            let (s, ratio, ok) = equilibrium(&mut sim, "1: equilibrium", monitor)?;
            done(&sim, "1: equilibrium", s, ratio, ok, t0, monitor);
            top1 = top_stress(&sim);
            prism1 = sim.walls.walls[top].point.z * 1e3;
        }
        _ => {
            // The paper's literal order: equilibrium without gravity, then gravity on.
            let t0 = Instant::now();
            let (s, ratio, ok) = equilibrium(&mut sim, "1: equilibrium", monitor)?;
            done(&sim, "1: equilibrium", s, ratio, ok, t0, monitor);
            top1 = top_stress(&sim);
            prism1 = sim
                .walls
                .by_name("top")
                .map(|t| t.point.z * 1e3)
                .unwrap_or(f64::NAN);
            let t0 = Instant::now();
            gravity_on(&mut sim);
            let (s, ratio, ok) = equilibrium(&mut sim, "1: gravity", monitor)?;
            done(&sim, "1: gravity", s, ratio, ok, t0, monitor);
        }
    }

    // Phase 2a: friction raised.
    let t0 = Instant::now();
    sim.materials[0].friction = sc.material()?.friction;
    sim.invalidate_forces();
    let (s, ratio, ok) = equilibrium(&mut sim, "2: friction", monitor)?;
    done(&sim, "2: friction", s, ratio, ok, t0, monitor);
    let top2 = top_stress(&sim);

    // Phase 2b: top wall raised.
    let t0 = Instant::now();
    if let Some(top) = sim.walls.by_name_mut("top") {
        top.point.z = pr.top_wall_raised_mm * 1e-3;
    }
    sim.invalidate();
    let (s, ratio, ok) = equilibrium(&mut sim, "2: top wall raised", monitor)?;
    done(&sim, "2: top wall raised", s, ratio, ok, t0, monitor);

    let last = phases.last().expect("phases were run");
    let report = PreparationReport {
        top_stress_phase1_kpa: top1,
        top_stress_phase2_kpa: top2,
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
        prism_height_phase1_mm: prism1,
        wall_clock_s: t_all.elapsed().as_secs_f64(),
        phases,
    };
    Ok((sim, report))
}
