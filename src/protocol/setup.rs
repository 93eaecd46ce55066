//! The pieces every protocol shares: the time step, the instability guard, the equilibrium
//! test and its phase report, and the thread policy.

use crate::error::Result;
use crate::guard::{Guard, GuardLimits};
use crate::observe::{coordination, measure_height, unbalanced_force_ratio};
use crate::protocol::{Monitor, PhaseReport, Progress, Protocol};
use crate::sim::Simulation;

/// The engine settings every protocol run needs: time step, gravity, threads and the
/// instability guard (built from a scenario's `[physics]` and `[checks]` by
/// `Scenario::run_settings`).
#[derive(Clone, Debug, PartialEq)]
pub struct RunSettings {
    /// Time step over the Rayleigh time t_R.
    pub dt_fraction: f64,
    /// Largest `dt_fraction` accepted; above 1 only to test the instability detection.
    pub max_dt_fraction: f64,
    /// Gravitational acceleration along -z, m/s^2 (its magnitude).
    pub gravity_m_s2: f64,
    /// Worker threads (0: automatic, see [`auto_threads`]). Results do not depend on it.
    pub threads: usize,
    /// Limits of the instability detection.
    pub guard: GuardLimits,
    /// Steps between instability checks (outputs and checkpoints are always checked first).
    pub guard_every_steps: u64,
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            dt_fraction: 0.2,
            max_dt_fraction: 1.0,
            gravity_m_s2: 9.81e-3,
            threads: 0,
            guard: GuardLimits::default(),
            guard_every_steps: 100,
        }
    }
}

/// The prism [0, width] x [0, depth] x [0, height] a sample is prepared in, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prism {
    /// Along x, m.
    pub width: f64,
    /// Along y, m.
    pub depth: f64,
    /// Height of the top wall during preparation, m.
    pub height: f64,
}

impl Prism {
    /// The floor's extent `[x0, x1, y0, y1]`, m, as the height measurement takes it.
    pub fn floor(&self) -> [f64; 4] {
        [0.0, self.width, 0.0, self.depth]
    }
}

/// The instability guard of `run`.
pub fn guard_of(run: &RunSettings) -> Guard {
    Guard::new(run.guard)
}

/// Sets dt = `run.dt_fraction` t_R (fractions above 1 only when `run.max_dt_fraction` allows
/// them).
pub fn set_dt(sim: &mut Simulation, run: &RunSettings) -> Result<f64> {
    if run.dt_fraction > 1.0 && run.dt_fraction <= run.max_dt_fraction {
        sim.set_dt_fraction_unchecked(run.dt_fraction)
    } else {
        sim.set_dt_fraction(run.dt_fraction)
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
pub fn run_to_equilibrium<P: Protocol>(
    sim: &mut Simulation,
    phase: &str,
    target: f64,
    check: u64,
    min: u64,
    max: u64,
    monitor: &mut dyn Monitor<P>,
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

/// The phase report of the current state in `prism`; `diameter` (m) is the column width of the
/// height measurement (the nominal sphere diameter).
#[allow(clippy::too_many_arguments)]
pub fn phase_report(
    sim: &Simulation,
    prism: &Prism,
    diameter: f64,
    name: &str,
    steps: u64,
    ratio: f64,
    reached: bool,
    wall_clock_s: f64,
) -> PhaseReport {
    let (w, d) = (prism.width, prism.depth);
    let floor = sim.walls.by_name("floor");
    let floor_z = floor.map(|f| f.point.z).unwrap_or(0.0);
    let top = sim.walls.by_name("top").filter(|t| t.active);
    let weight: f64 = sim.particles.mass.iter().sum::<f64>() * -sim.params.gravity.z;
    let hr = measure_height(sim, prism.floor(), floor_z, diameter);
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
