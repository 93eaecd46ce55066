//! The drop test (spec sections 4 phase 3 and 5): lift a prepared sample by h0 onto a support,
//! remove the support, and let the spheres fall into the prism onto the real floor until the
//! unbalanced force ratio falls below the target after the first floor contact.

use crate::error::{Error, Result};
use crate::io::scenario::Scenario;
use crate::math::Vec3;
use crate::observe::{coordination, energy, measure_height, unbalanced_force_ratio};
use crate::protocol::prepare::MIN_EQUILIBRIUM_COORDINATION;
use crate::protocol::{Monitor, Progress};
use crate::sim::Simulation;
use crate::walls::Wall;
use serde::Serialize;
use std::time::Instant;

/// One row of a drop's time series (energies relative to the real floor at z = 0).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SeriesRow {
    /// Simulated (mass-scaled) time since the support was removed, s.
    pub t_s: f64,
    /// Real-equivalent time, t / sqrt(L), s.
    pub t_real_s: f64,
    /// Gravitational potential energy above the floor, J.
    pub potential_j: f64,
    /// Translational kinetic energy, J.
    pub kinetic_j: f64,
    /// Rotational kinetic energy, J.
    pub rotational_j: f64,
    /// Potential + kinetic + rotational (the paper's total energy), J.
    pub total_j: f64,
    /// Elastic energy in the contacts, J.
    pub elastic_j: f64,
    /// Energy dissipated by damping since the drop began, J.
    pub damping_j: f64,
    /// Energy dissipated by friction since the drop began, J.
    pub friction_j: f64,
    /// Sphere–sphere contacts per sphere.
    pub coordination: f64,
    /// Sphere–wall contacts per sphere.
    pub wall_coordination: f64,
    /// Unbalanced force ratio (infinite when nothing touches).
    pub unbalanced_ratio: f64,
}

impl SeriesRow {
    /// Column names of the CSV file, in field order.
    pub const HEADER: &'static str = "t_s,t_real_s,potential_j,kinetic_j,rotational_j,total_j,elastic_j,damping_j,friction_j,coordination,wall_coordination,unbalanced_ratio";

    /// The row as CSV (a non-finite ratio is written as `inf`).
    pub fn csv(&self) -> String {
        let f = |x: f64| {
            if x.is_finite() {
                format!("{x:.9e}")
            } else {
                "inf".into()
            }
        };
        [
            self.t_s,
            self.t_real_s,
            self.potential_j,
            self.kinetic_j,
            self.rotational_j,
            self.total_j,
            self.elastic_j,
            self.damping_j,
            self.friction_j,
            self.coordination,
            self.wall_coordination,
            self.unbalanced_ratio,
        ]
        .map(f)
        .join(",")
    }
}

/// What a drop measured.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct DropResult {
    /// Test name (the scenario's).
    pub test: String,
    /// Material name.
    pub material: String,
    /// Damping model keyword.
    pub damping: String,
    /// Damping ratio of the drop.
    pub beta: f64,
    /// Drop height, mm.
    pub h0_mm: f64,
    /// Number of spheres.
    pub particles: usize,
    /// Final height by the top-layer column rule, mm.
    pub h_f_mm: f64,
    /// Final height by the experiments' (highest + lowest)/2 rule, mm.
    pub h_f_surface_mm: f64,
    /// Solid fraction over A h_f.
    pub packing_fraction: f64,
    /// Solid fraction of the interior region (two diameters from walls, floor and surface);
    /// None when the sample is too small to have one.
    pub packing_fraction_interior: Option<f64>,
    /// Steps of the drop.
    pub steps: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// Time step over the Rayleigh time.
    pub dt_over_rayleigh: f64,
    /// Simulated time of the drop, s.
    pub sim_time_s: f64,
    /// Real-equivalent time of the drop, s.
    pub real_time_s: f64,
    /// Simulated time of the first floor contact, s (None if it never happened).
    pub first_floor_contact_s: Option<f64>,
    /// Real-equivalent time of the first floor contact, s (free fall: sqrt(2 h0 / 9.81)).
    pub first_floor_contact_real_s: Option<f64>,
    /// Largest kinetic energy (translational + rotational) during the drop, J.
    pub max_kinetic_j: f64,
    /// Potential energy at the first floor contact, J.
    pub potential_at_first_contact_j: Option<f64>,
    /// Kinetic energy (translational + rotational) at the first floor contact, J.
    pub kinetic_at_first_contact_j: Option<f64>,
    /// Unbalanced force ratio at the end.
    pub final_ratio: f64,
    /// Whether the ratio target was reached (false: stopped at the time limit).
    pub reached_target: bool,
    /// Whether the safety time limit was hit.
    pub hit_max_time: bool,
    /// Wall-clock time of the drop, s.
    pub wall_clock_s: f64,
}

/// Phase 3: lifts the whole sample by `h0` (m) with its floor, which becomes the support
/// "support"; adds the real floor "floor" at z = 0 (the side walls are infinite planes, so
/// they reach down to it); removes the top wall. Contacts and history are unchanged.
pub fn lift(sim: &mut Simulation, h0: f64) -> Result<()> {
    let up = Vec3::new(0.0, 0.0, h0);
    for p in sim.particles.pos.iter_mut() {
        *p += up;
    }
    // The neighbour list moves with the spheres, so it stays valid and no history is lost.
    for p in sim.contacts.pos_at_build.iter_mut() {
        *p += up;
    }
    let floor = sim
        .walls
        .index("floor")
        .ok_or_else(|| Error::Other("drop: the sample has no wall named floor".into()))?;
    let area = sim.walls.walls[floor].area;
    let material = sim.walls.walls[floor].material;
    {
        let f = &mut sim.walls.walls[floor];
        f.name = "support".into();
        f.point += up;
    }
    if let Some(p) = sim.contacts.wall_at_build.get_mut(floor) {
        *p += up;
    }
    if let Some(top) = sim.walls.by_name_mut("top") {
        top.active = false;
    }
    let mut real = Wall::new("floor", Vec3::ZERO, Vec3::Z)?;
    real.area = area;
    real.material = material;
    sim.walls.add(real);
    sim.invalidate_forces();
    Ok(())
}

/// Runs the drop of `sample` (a prepared sample at rest in its prism, from
/// [`crate::protocol::prepare::prepare`]) with the drop settings of `sc`.
pub fn drop_test(
    mut sim: Simulation,
    sc: &Scenario,
    monitor: &mut dyn Monitor,
) -> Result<(Simulation, DropResult)> {
    sc.validate()
        .map_err(|(f, m)| Error::Other(format!("{f}: {m}")))?;
    let started = Instant::now();
    let h0 = sc.drop.h0_mm * 1e-3;
    lift(&mut sim, h0)?;
    sim.params.model.damping = sc.damping(sc.physics.beta)?;
    sim.materials[0].friction = sc.material()?.friction;
    sim.params.gravity = Vec3::new(0.0, 0.0, -sc.physics.gravity_m_s2);
    sim.set_dt_fraction(sc.physics.dt_fraction)?;
    sim.set_threads(crate::protocol::prepare::auto_threads(
        sc.physics.threads,
        sim.particles.len(),
    ))?;
    let support = sim.walls.index("support").expect("lift adds it");
    sim.walls.walls[support].active = false;
    sim.invalidate();
    let floor = sim.walls.index("floor").expect("lift adds it");

    let dt = sim.params.dt;
    let root_l = sc.physics.mass_scaling.sqrt();
    let max_steps = (sc.drop.max_real_time_s * root_l / dt).ceil() as u64;
    let series_every = sc.output.series_every_steps;
    let check_every = sc.drop.check_every_steps;
    let vtk_every = if sc.output.vtk_every_real_s > 0.0 {
        ((sc.output.vtk_every_real_s * root_l / dt).round() as u64).max(1)
    } else {
        u64::MAX
    };
    let ledger0 = sim.ledger.clone();
    let t_start = sim.time;
    let row = |sim: &Simulation, t: f64| -> SeriesRow {
        let e = energy(sim);
        let c = coordination(sim);
        SeriesRow {
            t_s: t,
            t_real_s: t / root_l,
            potential_j: e.potential,
            kinetic_j: e.kinetic,
            rotational_j: e.rotational,
            total_j: e.mechanical(),
            elastic_j: e.elastic,
            damping_j: e.damping - ledger0.damping,
            friction_j: e.friction - ledger0.friction,
            coordination: c.particles,
            wall_coordination: c.walls,
            unbalanced_ratio: unbalanced_force_ratio(sim),
        }
    };
    monitor.snapshot("start", &sim);
    let mut steps = 0u64;
    let mut first_contact: Option<(f64, f64, f64)> = None;
    let mut max_kinetic = 0.0f64;
    let mut ratio = f64::INFINITY;
    let mut reached = false;
    while steps < max_steps {
        sim.step()?;
        steps += 1;
        let t = sim.time - t_start;
        if first_contact.is_none() && sim.walls.walls[floor].force.norm2() > 0.0 {
            let e = energy(&sim);
            first_contact = Some((t, e.potential, e.kinetic + e.rotational));
            max_kinetic = max_kinetic.max(e.kinetic + e.rotational);
            monitor.snapshot("first_contact", &sim);
        }
        if steps.is_multiple_of(series_every) {
            let r = row(&sim, t);
            max_kinetic = max_kinetic.max(r.kinetic_j + r.rotational_j);
            monitor.series_row(&r);
        }
        if steps.is_multiple_of(vtk_every) {
            monitor.snapshot("interval", &sim);
        }
        if steps.is_multiple_of(check_every) {
            ratio = unbalanced_force_ratio(&sim);
            monitor.progress(
                &Progress {
                    phase: "drop",
                    steps,
                    max_steps,
                    ratio,
                },
                &sim,
            );
            // The ratio alone passes too early while spheres still hit the floor (their impact
            // forces inflate the mean contact force): also wait for the kinetic energy to fall
            // below a fraction of its peak, with the spheres packed.
            let e = energy(&sim);
            let ke = e.kinetic + e.rotational;
            max_kinetic = max_kinetic.max(ke);
            let packed = coordination(&sim).particles >= MIN_EQUILIBRIUM_COORDINATION;
            if first_contact.is_some()
                && ratio < sc.drop.ratio_target
                && ke < sc.drop.kinetic_fraction * max_kinetic
                && packed
            {
                reached = true;
                break;
            }
        }
    }
    if !steps.is_multiple_of(series_every) {
        let r = row(&sim, sim.time - t_start);
        max_kinetic = max_kinetic.max(r.kinetic_j + r.rotational_j);
        monitor.series_row(&r);
    }
    monitor.snapshot("final", &sim);
    let (w, d) = (sc.container.width_mm * 1e-3, sc.container.depth_mm * 1e-3);
    let hr = measure_height(
        &sim,
        [0.0, w, 0.0, d],
        0.0,
        2.0 * sc.particles.radius_mm * 1e-3,
    );
    let sim_time = sim.time - t_start;
    let result = DropResult {
        test: sc.name.clone(),
        material: sim.materials[0].name.clone(),
        damping: sc.physics.damping.clone(),
        beta: sc.physics.beta,
        h0_mm: sc.drop.h0_mm,
        particles: sim.particles.len(),
        h_f_mm: hr.h_f * 1e3,
        h_f_surface_mm: hr.h_f_surface * 1e3,
        packing_fraction: hr.packing_fraction,
        packing_fraction_interior: Some(hr.packing_fraction_interior).filter(|x| x.is_finite()),
        steps,
        dt_s: dt,
        dt_over_rayleigh: sim.dt_over_rayleigh(),
        sim_time_s: sim_time,
        real_time_s: sim_time / root_l,
        first_floor_contact_s: first_contact.map(|f| f.0),
        first_floor_contact_real_s: first_contact.map(|f| f.0 / root_l),
        max_kinetic_j: max_kinetic,
        potential_at_first_contact_j: first_contact.map(|f| f.1),
        kinetic_at_first_contact_j: first_contact.map(|f| f.2),
        final_ratio: ratio,
        reached_target: reached,
        hit_max_time: !reached,
        wall_clock_s: started.elapsed().as_secs_f64(),
    };
    Ok((sim, result))
}
