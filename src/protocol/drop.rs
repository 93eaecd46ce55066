//! The drop test (spec sections 4 phase 3 and 5): lift a prepared sample by h0 onto a support,
//! remove the support, and let the spheres fall into the prism onto the real floor until the
//! unbalanced force ratio falls below the target after the first floor contact.

use crate::contact::DampingModel;
use crate::error::{Error, Result};
use crate::guard::Guard;
use crate::math::Vec3;
use crate::observe::{measure_height, Look};
use crate::pipeline::EnergyLedger;
use crate::protocol::setup::{
    auto_threads, guard_of, set_dt, Prism, RunSettings, MIN_EQUILIBRIUM_COORDINATION,
};
use crate::protocol::{Monitor, Progress, Protocol, ResumePoint};
use crate::sim::Simulation;
use crate::walls::Wall;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Everything a drop needs (built from a scenario file by `Scenario::drop_settings`, which
/// checks every range). SI units, except the drop height, which the result reports as given.
#[derive(Clone, Debug, PartialEq)]
pub struct DropSettings {
    /// Time step, gravity, threads, instability guard.
    pub run: RunSettings,
    /// Test name, for the result.
    pub name: String,
    /// The prism the sample was prepared in (its floor area and column grid), m.
    pub prism: Prism,
    /// Nominal sphere diameter, m (the column width of the height measurement).
    pub diameter: f64,
    /// Sphere friction in the drop.
    pub friction: f64,
    /// Sphere rolling friction in the drop (for a rolling resistance model).
    pub rolling_friction: f64,
    /// The materials after the first (index 1 on) with their friction and rolling friction
    /// in the drop (empty: one material).
    pub more_materials: Vec<crate::material::Material>,
    /// Overrides of pairs of materials in the drop (friction, beta).
    pub pairs: Vec<crate::material::PairOverride>,
    /// The sample's size distribution and how h_f's columns are sized, for the summary
    /// (None: one nominal diameter, as the paper's samples).
    pub grading: Option<GradingSettings>,
    /// The drop's tangential law, tangential dashpot and rolling resistance.
    pub contact: crate::contact::ContactOptions,
    /// The damping model of the drop.
    pub damping: DampingModel,
    /// Its keyword, for the result (e.g. `paper`).
    pub damping_name: String,
    /// Its damping ratio, for the result.
    pub beta: f64,
    /// Drop height h0: the lift of the sample's floor above the real floor, mm.
    pub h0_mm: f64,
    /// Upper bound of the adaptive time step over t_R (None: the fixed step).
    pub adaptive_max_fraction: Option<f64>,
    /// Mass-scaling factor L of the density: real-equivalent time is t / sqrt(L).
    pub mass_scaling: f64,
    /// Safety limit of the drop's duration, real-equivalent s.
    pub max_real_time_s: f64,
    /// The drop ends when the unbalanced force ratio is below this after the first floor
    /// contact ...
    pub ratio_target: f64,
    /// ... and the kinetic energy is below this fraction of its peak.
    pub kinetic_fraction: f64,
    /// Steps between the end checks.
    pub check_every_steps: u64,
    /// Steps between time-series rows.
    pub series_every_steps: u64,
    /// Real-equivalent seconds between interval snapshots (0: none).
    pub vtk_every_real_s: f64,
}

/// A polydisperse or mixed sample's report settings: its requested distribution and the
/// column rule of h_f.
#[derive(Clone, Debug, PartialEq)]
pub struct GradingSettings {
    /// The requested components (empty: one size).
    pub components: Vec<crate::psd::Component>,
    /// The materials' names, by index.
    pub names: Vec<String>,
    /// The rule, in words (e.g. "columns of d50 by mass = 2.61 mm").
    pub column_rule: String,
    /// Size classes of the segregation report, m (bounds between classes).
    pub class_bounds: Vec<f64>,
}

/// Mean height of one group of spheres (a material, or a size class) before and after the
/// drop: segregation shows as groups whose mean heights move apart.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegregationRow {
    /// The group: `material NAME` or `d A-B mm`.
    pub group: String,
    /// Spheres in the group.
    pub count: usize,
    /// Mean height of the group's centres above the sample's floor before the drop, mm.
    pub mean_height_before_mm: f64,
    /// Mean height above the real floor after the drop, mm.
    pub mean_height_after_mm: f64,
    /// The same over the sample's mean height before and after (1: no segregation).
    pub relative_before: f64,
    /// After the drop, over the whole sample's mean height.
    pub relative_after: f64,
}

/// The materials and size distribution of a drop's sample (in its summary).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleReport {
    /// How h_f's columns are sized.
    pub column_rule: String,
    /// The drawn distribution against the requested one (None: one size).
    pub grading: Option<crate::psd::GradingReport>,
    /// Mean heights of each material and size class before and after the drop.
    pub segregation: Vec<SegregationRow>,
}

/// (group, count, mean height m) of each material and size class of `sim`'s spheres, heights
/// above `floor_z` (m).
pub fn group_heights(
    sim: &Simulation,
    g: &GradingSettings,
    floor_z: f64,
) -> Vec<(String, usize, f64)> {
    let ps = &sim.particles;
    let mut groups: Vec<(String, usize, f64)> = Vec::new();
    let mut add = |name: String, z: f64| match groups.iter_mut().find(|x| x.0 == name) {
        Some(x) => {
            x.1 += 1;
            x.2 += z;
        }
        None => groups.push((name, 1, z)),
    };
    // Groups in a fixed order (materials by index, classes by size) whatever the slots' order.
    let mut order: Vec<usize> = (0..ps.len()).collect();
    order.sort_by_key(|&i| ps.id[i]);
    for &i in &order {
        let z = ps.pos(i).z - floor_z;
        if g.names.len() > 1 {
            let name = g
                .names
                .get(ps.material[i] as usize)
                .cloned()
                .unwrap_or_default();
            add(format!("material {name}"), z);
        }
        let d = 2.0 * ps.radius[i];
        let k = g.class_bounds.iter().filter(|&&b| d > b).count();
        let lo = if k == 0 {
            None
        } else {
            Some(g.class_bounds[k - 1])
        };
        let hi = g.class_bounds.get(k).copied();
        let label = match (lo, hi) {
            (None, Some(h)) => format!("d <= {:.3} mm", h * 1e3),
            (Some(l), None) => format!("d > {:.3} mm", l * 1e3),
            (Some(l), Some(h)) => format!("d {:.3}-{:.3} mm", l * 1e3, h * 1e3),
            (None, None) => "all".into(),
        };
        add(label, z);
    }
    groups.sort_by(|a, b| a.0.cmp(&b.0));
    groups
        .into_iter()
        .map(|(n, c, z)| (n, c, z / c as f64))
        .collect()
}

/// The drop protocol's types, for its monitors.
pub struct DropTest;

impl Protocol for DropTest {
    type Row = SeriesRow;
    type State = DropState;
    type Result = DropResult;
}

/// One row of a drop's time series (energies relative to the real floor at z = 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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

/// The name of the spheres' material, or for a mixture the names of its materials joined by
/// `+` in table order (`al+glass`): the label results, summaries and calibrations group by.
pub fn sphere_materials_label(sim: &Simulation) -> String {
    let mut used = vec![false; sim.materials.len()];
    for &m in &sim.particles.material {
        if let Some(u) = used.get_mut(m as usize) {
            *u = true;
        }
    }
    let names: Vec<&str> = sim
        .materials
        .iter()
        .zip(&used)
        .filter(|(_, &u)| u)
        .map(|(m, _)| m.name.as_str())
        .collect();
    if names.is_empty() {
        sim.materials
            .first()
            .map(|m| m.name.clone())
            .unwrap_or_default()
    } else {
        names.join("+")
    }
}

/// What a drop measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DropResult {
    /// Test name (the scenario's).
    pub test: String,
    /// The spheres' material ([`sphere_materials_label`]: a mixture's names joined by `+`).
    pub material: String,
    /// Damping model keyword.
    pub damping: String,
    /// Damping ratio of the drop.
    pub beta: f64,
    /// The contact sub-models of the drop, in words (`tangential mindlin, tangential damping
    /// none, rolling none` for the paper's law), with the rolling friction where it is used.
    #[serde(default)]
    pub contact: String,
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
    /// Time step over the Rayleigh time (the first step's, with an adaptive step).
    pub dt_over_rayleigh: f64,
    /// Whether the time step was adaptive.
    pub adaptive_dt: bool,
    /// Smallest time step used, s.
    pub dt_min_s: f64,
    /// Largest time step used, s.
    pub dt_max_s: f64,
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
    /// A polydisperse or mixed sample's distribution, column rule and segregation (None for
    /// one size and one material).
    #[serde(default)]
    pub sample: Option<SampleReport>,
}

/// Phase 3: lifts the whole sample by `h0` (m) with its floor, which becomes the support
/// "support"; adds the real floor "floor" at z = 0 (the side walls are infinite planes, so
/// they reach down to it); removes the top wall. Contacts and history are unchanged.
pub fn lift(sim: &mut Simulation, h0: f64) -> Result<()> {
    let up = Vec3::new(0.0, 0.0, h0);
    // The neighbour list moves with the spheres, so it stays valid and no history is lost.
    for c in [&mut sim.particles.pos, &mut sim.contacts.pos_at_build] {
        c.x.iter_mut().for_each(|x| *x += up.x);
        c.y.iter_mut().for_each(|y| *y += up.y);
        c.z.iter_mut().for_each(|z| *z += up.z);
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

/// Where a drop is: everything besides the simulation that a resumed drop needs to continue
/// exactly as an uninterrupted one (saved in checkpoints).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DropState {
    /// Steps of the drop so far.
    pub steps: u64,
    /// Safety limit on the drop's steps.
    pub max_steps: u64,
    /// (time since release s, potential J, kinetic J) at the first floor contact.
    pub first_contact: Option<(f64, f64, f64)>,
    /// Largest kinetic energy so far, J.
    pub max_kinetic_j: f64,
    /// Unbalanced force ratio at the last check.
    pub ratio: f64,
    /// Whether the end criterion was met.
    pub reached: bool,
    /// The energy ledger at the release (dissipation in the series counts from it).
    pub ledger0: EnergyLedger,
    /// Simulated time at the release, s.
    pub t_start_s: f64,
    /// Wall-clock time spent on the drop so far, s (over all resumed sessions).
    pub wall_clock_s: f64,
    /// The instability detection.
    pub guard: Guard,
    /// Upper bound of the adaptive time step over t_R, when it is on.
    pub adaptive_max_fraction: Option<f64>,
    /// Smallest and largest dt used up to the last checkpoint, s (during the run,
    /// `Simulation::dt_range` has the current range).
    pub dt_range_s: (f64, f64),
    /// The first step's dt, s (sets the snapshot interval in steps).
    pub dt_start_s: f64,
    /// Mean heights of the groups of [`group_heights`] before the drop (empty without a
    /// grading).
    #[serde(default, with = "crate::format::since_v3")]
    pub heights_before: Vec<(String, usize, f64)>,
}

/// Runs the drop of `sim` (a prepared sample at rest in its prism, from
/// [`crate::protocol::prepare::prepare`]) with `settings`.
pub fn drop_test(
    sim: Simulation,
    settings: &DropSettings,
    monitor: &mut dyn Monitor<DropTest>,
) -> Result<(Simulation, DropResult)> {
    let (sim, state) = start_drop(sim, settings, monitor)?;
    continue_drop(sim, state, settings, monitor)
}

/// The drop's set-up: lifts the sample, removes the support, sets the drop's physics; returns
/// the state at the release, to run with [`continue_drop`].
pub fn start_drop(
    mut sim: Simulation,
    s: &DropSettings,
    monitor: &mut dyn Monitor<DropTest>,
) -> Result<(Simulation, DropState)> {
    let h0 = s.h0_mm * 1e-3;
    let heights_before = match &s.grading {
        Some(g) => group_heights(&sim, g, 0.0),
        None => Vec::new(),
    };
    lift(&mut sim, h0)?;
    sim.params.model.damping = s.damping;
    let prepared = sim.params.model.second_history();
    let force_before = sim.params.model.tangential.history().map(|h| h.force);
    sim.params.model = sim.params.model.with_options(s.contact);
    sim.params.model.check()?;
    // A sample prepared with a displacement history and dropped with a force history (or the
    // reverse) carries the same spring forces into the drop, converted with each contact's k_t.
    if let (Some(a), Some(b)) = (
        force_before,
        sim.params.model.tangential.history().map(|h| h.force),
    ) {
        if a != b {
            sim.contacts.pair_hist.reinterpret_tangential(b);
            sim.contacts.wall_hist.reinterpret_tangential(b);
        }
    }
    // A rolling displacement is not a load reversal: where the drop's law reads the second
    // history vector otherwise than the preparation's wrote it, it starts from zero.
    if prepared != sim.params.model.second_history() {
        sim.contacts.pair_hist.keep_roll(false);
        sim.contacts.wall_hist.keep_roll(false);
    }
    sim.materials[0].friction = s.friction;
    sim.materials[0].rolling_friction = s.rolling_friction;
    for (k, more) in s.more_materials.iter().enumerate() {
        let m = sim.materials.get_mut(k + 1).ok_or_else(|| {
            Error::Other(format!(
                "drop: the sample has {} materials, the scenario {}",
                k + 1,
                s.more_materials.len() + 1
            ))
        })?;
        m.friction = more.friction;
        m.rolling_friction = more.rolling_friction;
    }
    sim.params.pairs = s.pairs.clone();
    sim.params.gravity = Vec3::new(0.0, 0.0, -s.run.gravity_m_s2);
    set_dt(&mut sim, &s.run)?;
    let support = sim.walls.index("support").expect("lift adds it");
    sim.walls.walls[support].active = false;
    sim.invalidate();
    let adaptive_max_fraction = s.adaptive_max_fraction;
    let adaptive = sim.set_adaptive_dt(adaptive_max_fraction)?;
    let dt = sim.params.dt;
    let root_l = s.mass_scaling.sqrt();
    // The time limit counts; with an adaptive step the count allows for its smallest dt.
    let dt_floor = adaptive.map_or(dt, |a| a.dt_min);
    let max_steps = (s.max_real_time_s * root_l / dt_floor).ceil() as u64;
    let mut guard = guard_of(&s.run);
    guard.reset_energy(&sim);
    let state = DropState {
        steps: 0,
        max_steps,
        first_contact: None,
        max_kinetic_j: 0.0,
        ratio: f64::INFINITY,
        reached: false,
        ledger0: sim.ledger.clone(),
        t_start_s: sim.time,
        wall_clock_s: 0.0,
        guard,
        adaptive_max_fraction,
        dt_range_s: (dt, dt),
        dt_start_s: dt,
        heights_before,
    };
    guard_of(&s.run).check(&sim)?;
    monitor.snapshot("start", &sim);
    // The first row is the state at the release: the prepared sample, at rest in its contacts
    // (so the coordination and energy histories start from the prepared state).
    monitor.series_row(&series_row(&Look::new(&sim), 0.0, root_l, &state.ledger0));
    Ok((sim, state))
}

/// The row of `series.csv` at time `t` (s since the release, simulated) with dissipation
/// counted from the ledger `ledger0` at the release; `root_l` is sqrt of the mass scaling.
fn series_row(look: &Look<'_>, t: f64, root_l: f64, ledger0: &EnergyLedger) -> SeriesRow {
    let sim = look.sim();
    let e = look.energy();
    // At the release no force has been evaluated in the drop's set-up yet: count the contacts.
    let c = if sim.forces_current() {
        look.coordination()
    } else {
        crate::observe::structure::touching_coordination(sim)
    };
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
        unbalanced_ratio: look.ratio(),
    }
}

/// Steps from `done` to the next multiple of `every` (an `every` of 0 never comes).
fn steps_to_multiple(done: u64, every: u64) -> u64 {
    if every == 0 {
        u64::MAX
    } else {
        every - done % every
    }
}

/// Runs a drop from `st` (from [`start_drop`], or a checkpoint) to its end.
pub fn continue_drop(
    mut sim: Simulation,
    mut st: DropState,
    s: &DropSettings,
    monitor: &mut dyn Monitor<DropTest>,
) -> Result<(Simulation, DropResult)> {
    let started = Instant::now();
    let wall_before = st.wall_clock_s;
    sim.set_threads(auto_threads(s.run.threads, sim.particles.len()))?;
    let floor = sim
        .walls
        .index("floor")
        .ok_or_else(|| Error::Other("drop: no floor (not a lifted sample)".into()))?;
    if sim.adaptive.is_none() && st.adaptive_max_fraction.is_some() {
        // Resumed: the checkpoint's dt is where the adaptive step had got to.
        let dt_now = sim.params.dt;
        sim.set_adaptive_dt(st.adaptive_max_fraction)?;
        sim.params.dt = dt_now;
    }
    // The simulation tracks the range of an adaptive step from here on; the state keeps it
    // across checkpoints.
    sim.dt_range = Some(st.dt_range_s);
    let dt = st.dt_start_s;
    let root_l = s.mass_scaling.sqrt();
    let max_steps = st.max_steps;
    let max_time = s.max_real_time_s * root_l;
    let series_every = s.series_every_steps;
    let check_every = s.check_every_steps;
    let guard_every = s.run.guard_every_steps;
    let vtk_every = if s.vtk_every_real_s > 0.0 {
        ((s.vtk_every_real_s * root_l / dt).round() as u64).max(1)
    } else {
        u64::MAX
    };
    let ledger0 = st.ledger0.clone();
    let t_start = st.t_start_s;
    let row = |look: &Look<'_>, t: f64| series_row(look, t, root_l, &ledger0);
    loop {
        // A resumable point: the state after the last step's observations.
        if monitor.checkpoint_due(sim.steps) {
            st.guard.check(&sim)?;
            st.wall_clock_s = wall_before + started.elapsed().as_secs_f64();
            st.dt_range_s = sim.dt_range.unwrap_or(st.dt_range_s);
            monitor.checkpoint(ResumePoint {
                sim: &sim,
                state: &st,
            })?;
        }
        if st.reached || st.steps >= max_steps || sim.time - st.t_start_s >= max_time {
            break;
        }
        // Up to the next step that something looks at: a multiple of an output's or check's
        // period, the step limit, the time limit or the first floor contact. Nothing reads
        // the state in between (see `Simulation::run_until`).
        let next = [series_every, vtk_every, guard_every, check_every]
            .into_iter()
            .map(|every| steps_to_multiple(st.steps, every))
            .fold(max_steps - st.steps, u64::min);
        let watch_floor = st.first_contact.is_none();
        st.steps += sim.run_until(next, |walls, time| {
            (watch_floor && walls.walls[floor].force.norm2() > 0.0)
                || time - st.t_start_s >= max_time
        })?;
        let steps = st.steps;
        let t = sim.time - t_start;
        let contact_now = st.first_contact.is_none() && sim.walls.walls[floor].force.norm2() > 0.0;
        let series_now = steps.is_multiple_of(series_every);
        let vtk_now = steps.is_multiple_of(vtk_every);
        // This step's checks and outputs measure the state once between them.
        let look = Look::new(&sim);
        // Nothing reaches an output before the state passed the checks.
        if contact_now || series_now || vtk_now || steps.is_multiple_of(guard_every) {
            st.guard.check_look(&look)?;
        }
        if contact_now {
            let e = look.energy();
            st.first_contact = Some((t, e.potential, e.kinetic + e.rotational));
            st.max_kinetic_j = st.max_kinetic_j.max(e.kinetic + e.rotational);
            monitor.snapshot("first_contact", &sim);
        }
        if series_now {
            let r = row(&look, t);
            st.max_kinetic_j = st.max_kinetic_j.max(r.kinetic_j + r.rotational_j);
            monitor.series_row(&r);
        }
        if vtk_now {
            monitor.snapshot("interval", &sim);
        }
        if steps.is_multiple_of(check_every) {
            st.ratio = look.ratio();
            monitor.progress(
                &Progress {
                    phase: "drop",
                    steps,
                    max_steps,
                    ratio: st.ratio,
                },
                &sim,
            );
            // The ratio alone passes too early while spheres still hit the floor (their impact
            // forces inflate the mean contact force): also wait for the kinetic energy to fall
            // below a fraction of its peak, with the spheres packed.
            let e = look.energy();
            let ke = e.kinetic + e.rotational;
            st.max_kinetic_j = st.max_kinetic_j.max(ke);
            let packed = look.coordination().particles >= MIN_EQUILIBRIUM_COORDINATION;
            if st.first_contact.is_some()
                && st.ratio < s.ratio_target
                && ke < s.kinetic_fraction * st.max_kinetic_j
                && packed
            {
                st.reached = true;
            }
        }
    }
    st.guard.check(&sim)?;
    st.dt_range_s = sim.dt_range.unwrap_or(st.dt_range_s);
    let steps = st.steps;
    let first_contact = st.first_contact;
    let mut max_kinetic = st.max_kinetic_j;
    let ratio = st.ratio;
    let reached = st.reached;
    if !steps.is_multiple_of(series_every) {
        let r = row(&Look::new(&sim), sim.time - t_start);
        max_kinetic = max_kinetic.max(r.kinetic_j + r.rotational_j);
        monitor.series_row(&r);
    }
    monitor.snapshot("final", &sim);
    let hr = measure_height(&sim, s.prism.floor(), 0.0, s.diameter);
    let sim_time = sim.time - t_start;
    let result = DropResult {
        test: s.name.clone(),
        material: sphere_materials_label(&sim),
        damping: s.damping_name.clone(),
        beta: s.beta,
        contact: if s.contact.rolling == crate::contact::RollingModel::None {
            s.contact.describe()
        } else {
            format!(
                "{}, rolling friction {}",
                s.contact.describe(),
                s.rolling_friction
            )
        },
        h0_mm: s.h0_mm,
        particles: sim.particles.len(),
        h_f_mm: hr.h_f * 1e3,
        h_f_surface_mm: hr.h_f_surface * 1e3,
        packing_fraction: hr.packing_fraction,
        packing_fraction_interior: Some(hr.packing_fraction_interior).filter(|x| x.is_finite()),
        steps,
        dt_s: dt,
        dt_over_rayleigh: dt / sim.rayleigh_time(),
        adaptive_dt: st.adaptive_max_fraction.is_some(),
        dt_min_s: st.dt_range_s.0,
        dt_max_s: st.dt_range_s.1,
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
        wall_clock_s: wall_before + started.elapsed().as_secs_f64(),
        sample: s
            .grading
            .as_ref()
            .map(|g| sample_report(&sim, g, &st.heights_before)),
    };
    monitor.finished(&sim, &result)?;
    Ok((sim, result))
}

/// The sample report of a finished drop: the drawn grading against the requested one, the
/// column rule, and the groups' mean heights before (`before`) and now.
fn sample_report(
    sim: &Simulation,
    g: &GradingSettings,
    before: &[(String, usize, f64)],
) -> SampleReport {
    let after = group_heights(sim, g, 0.0);
    let mean = |rows: &[(String, usize, f64)]| {
        // Every sphere is in one size class: the classes' rows give the sample's mean.
        let (n, z) = rows
            .iter()
            .filter(|r| !r.0.starts_with("material"))
            .fold((0usize, 0.0), |(n, z), r| (n + r.1, z + r.2 * r.1 as f64));
        z / n.max(1) as f64
    };
    let (mb, ma) = (mean(before), mean(&after));
    let segregation = after
        .iter()
        .map(|(name, n, za)| {
            let zb = before
                .iter()
                .find(|b| &b.0 == name)
                .map(|b| b.2)
                .unwrap_or(f64::NAN);
            SegregationRow {
                group: name.clone(),
                count: *n,
                mean_height_before_mm: zb * 1e3,
                mean_height_after_mm: za * 1e3,
                relative_before: zb / mb,
                relative_after: za / ma,
            }
        })
        .collect();
    let grading = (!g.components.is_empty()).then(|| {
        let ps = &sim.particles;
        let mut drawn: Vec<(u32, f64, u16)> = (0..ps.len())
            .map(|i| (ps.id[i], 2.0 * ps.radius[i], ps.material[i]))
            .collect();
        drawn.sort_by_key(|x| x.0);
        let drawn: Vec<(f64, u16)> = drawn.into_iter().map(|x| (x.1, x.2)).collect();
        crate::psd::GradingReport::of(&g.components, &drawn, &g.names)
    });
    SampleReport {
        column_rule: g.column_rule.clone(),
        grading,
        segregation,
    }
}
