//! The pieces every protocol shares: the time step, the instability guard, the equilibrium
//! test and its phase report, and the thread policy.

use crate::error::Result;
use crate::guard::{Guard, GuardLimits};
use crate::io::scenario::Scenario;
use crate::observe::{coordination, measure_height, unbalanced_force_ratio};
use crate::protocol::{Monitor, PhaseReport, Progress};
use crate::sim::Simulation;

/// The guard of scenario `sc`.
pub fn guard_of(sc: &Scenario) -> Guard {
    Guard::new(GuardLimits {
        max_overlap_fraction: sc.checks.max_overlap_fraction,
        max_energy_created_fraction: sc.checks.max_energy_created_fraction,
    })
}

/// Sets dt = `sc.physics.dt_fraction` t_R (fractions above 1 only when the scenario's
/// `checks.max_dt_fraction` allowed them).
pub fn set_dt(sim: &mut Simulation, sc: &Scenario) -> Result<f64> {
    if sc.physics.dt_fraction > 1.0 && sc.physics.dt_fraction <= sc.checks.max_dt_fraction {
        sim.set_dt_fraction_unchecked(sc.physics.dt_fraction)
    } else {
        sim.set_dt_fraction(sc.physics.dt_fraction)
    }
}

/// Fewest sphere–sphere contacts per sphere of a state counted as an equilibrium: in a dilute
/// state the few collision forces are large against gravity and would let the unbalanced force
/// ratio pass its target although nothing is at rest.
pub const MIN_EQUILIBRIUM_COORDINATION: f64 = 1.0;

/// Spheres per thread under automatic threading: with fewer, a thread's share of a step lasts
/// only tens of microseconds and the team's hand-offs would take a good part of it.
pub const AUTO_SPHERES_PER_THREAD: usize = 1000;

/// The threads for `requested` (0: automatic) and `n` spheres. Automatic is one thread per
/// [`AUTO_SPHERES_PER_THREAD`] spheres, at least one and at most one per available core.
/// Results are identical for any count; independent runs side by side (`grainfall sweep
/// --jobs`) use one thread each.
pub fn auto_threads(requested: usize, n: usize) -> usize {
    match requested {
        0 => {
            let cores = crate::team::available_cores();
            (n / AUTO_SPHERES_PER_THREAD).clamp(1, cores)
        }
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
    wall_clock_s: f64,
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
        wall_clock_s,
        ratio,
        reached,
        top_stress_kpa: top.and_then(|t| kpa(t.normal_stress())),
        floor_stress_kpa: floor.and_then(|f| kpa(f.normal_stress())),
        weight_stress_kpa: weight / (w * d) * 1e-3,
        packing_fraction: hr.packing_fraction,
        coordination: coordination(sim).particles,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn automatic_threads_follow_the_sphere_count_up_to_the_cores() {
        let cores = crate::team::available_cores();
        assert_eq!(auto_threads(0, 120), 1);
        assert_eq!(auto_threads(0, 1999), 1);
        assert_eq!(auto_threads(0, 2000), 2.min(cores));
        assert_eq!(auto_threads(0, 6000), 6.min(cores));
        assert_eq!(auto_threads(0, 10_000_000), cores);
        // An explicit count is kept, even above the cores.
        assert_eq!(auto_threads(3, 120), 3);
    }
}
