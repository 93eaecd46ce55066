//! Simple granular set-ups on the public API: spheres on a jittered lattice in a box.

use crate::error::{Error, Result};
use crate::math::Vec3;
use crate::sim::Simulation;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A lattice fill of an axis-aligned box.
#[derive(Clone, Debug)]
pub struct LatticeFill {
    /// Number of spheres.
    pub count: usize,
    /// Sphere radius, m (each sphere gets radius * (1 + spread * u), u uniform in [-1, 1]).
    pub radius: f64,
    /// Relative radius spread (0 for monodisperse).
    pub spread: f64,
    /// Lower corner of the region filled, m.
    pub lo: Vec3,
    /// Upper x, y of the region (the fill grows upwards in z as needed), m.
    pub hi_xy: (f64, f64),
    /// Lattice spacing over the largest diameter (>= 1 for no initial overlap).
    pub spacing: f64,
    /// Random velocity amplitude, m/s (each component uniform in [-v, v]).
    pub velocity: f64,
    /// Seed of the random generator.
    pub seed: u64,
}

impl LatticeFill {
    /// Adds the spheres to `sim` with material `material`; returns the top z of the fill, m.
    pub fn apply(&self, sim: &mut Simulation, material: u16) -> Result<f64> {
        let dmax = 2.0 * self.radius * (1.0 + self.spread);
        let a = dmax * self.spacing;
        let nx = ((self.hi_xy.0 - self.lo.x) / a).floor() as usize;
        let ny = ((self.hi_xy.1 - self.lo.y) / a).floor() as usize;
        if nx == 0 || ny == 0 {
            return Err(Error::param(
                "container",
                format!(
                    "{:.4} x {:.4} m",
                    self.hi_xy.0 - self.lo.x,
                    self.hi_xy.1 - self.lo.y
                ),
                "wider than one sphere diameter in x and y",
            ));
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(self.seed);
        let mut top = self.lo.z;
        for k in 0..self.count {
            let (ix, iy, iz) = (k % nx, (k / nx) % ny, k / (nx * ny));
            let c = self.lo + Vec3::new(ix as f64 + 0.5, iy as f64 + 0.5, iz as f64 + 0.5) * a;
            let r = self.radius * (1.0 + self.spread * rng.random_range(-1.0..=1.0));
            let slot = sim.add_sphere(c, r, material)?;
            let v = self.velocity;
            if v > 0.0 {
                sim.particles.set_vel(
                    slot,
                    Vec3::new(
                        rng.random_range(-v..=v),
                        rng.random_range(-v..=v),
                        rng.random_range(-v..=v),
                    ),
                );
            }
            top = top.max(c.z + r);
        }
        sim.invalidate();
        Ok(top)
    }
}

/// Fills `sim` with `count` spheres of radius `radius` (m) on a cubic lattice of `nx` x `ny`
/// spheres per layer, compressed by 1e-4 of the diameter, inside six walls that fit it exactly:
/// every sphere touches its neighbours and the walls, and random velocities up to `velocity`
/// (m/s) stir it. Built instantly, so tests and benchmarks use it as a dense packing. Returns
/// the height of the box, m.
#[allow(clippy::too_many_arguments)]
pub fn compressed_lattice(
    sim: &mut Simulation,
    material: u16,
    count: usize,
    radius: f64,
    nx: usize,
    ny: usize,
    velocity: f64,
    seed: u64,
) -> Result<f64> {
    let spacing = 0.9999;
    let a = 2.0 * radius * spacing;
    let layers = count.div_ceil((nx * ny).max(1));
    let (w, d, h) = (nx as f64 * a, ny as f64 * a, layers as f64 * a);
    sim.walls.add_box(Vec3::ZERO, Vec3::new(w, d, h))?;
    LatticeFill {
        count,
        radius,
        spread: 0.0,
        lo: Vec3::ZERO,
        hi_xy: (w + 1e-9, d + 1e-9),
        spacing,
        velocity,
        seed,
    }
    .apply(sim, material)?;
    Ok(h)
}

/// Chunks of the gravity ramp: gravity is lowered by the same factor each chunk.
pub const RAMP_CHUNKS: u64 = 90;

/// Steps per chunk of the gravity ramp (9000 steps in all).
pub const RAMP_CHUNK_STEPS: u64 = 100;

/// Gravity of chunk `k` (1 ..= [`RAMP_CHUNKS`]) of a ramp from `high` down to `low`, m/s^2:
/// a geometric descent, `low` exactly at the last chunk's value up to rounding (the caller
/// sets `low` itself after the ramp).
pub fn ramp_gravity(high: f64, low: f64, k: u64) -> f64 {
    high * (low / high).powf(k as f64 / RAMP_CHUNKS as f64)
}

/// Runs `steps` steps with a global velocity quench (the "quick-min" of energy minimisation):
/// before each step, where the power of the last evaluation's resultants (contacts, walls,
/// gravity; no damping) on the velocities is negative, every velocity and spin is set to zero.
/// While gravity is lowered, a pile's stored elastic energy would otherwise lift it apart: a
/// contact dashpot does not damp the pile's slow collective motion, and a strong velocity
/// damping makes it creep. The power is a serial sum in slot order, so the result is the same
/// for any number of threads.
pub fn run_quenched(sim: &mut Simulation, steps: u64) -> Result<()> {
    sim.run_with(steps, |s| {
        let n = s.particles.len();
        let pl = s.pipeline();
        if pl.resultant.len() != n {
            return;
        }
        let power: f64 = (0..n)
            .map(|i| pl.resultant[i].dot(s.particles.vel(i)))
            .sum();
        if power < 0.0 {
            for i in 0..n {
                s.particles.set_vel(i, Vec3::ZERO);
                s.particles.set_omega(i, Vec3::ZERO);
            }
            // The damping forces of the last evaluation belong to the old velocities.
            s.invalidate_forces();
        }
    })
}
