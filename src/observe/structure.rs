//! Structural measures: coordination number, unbalanced force ratio, overlaps.

use crate::sim::Simulation;
use serde::Serialize;

/// Contacts per sphere (spec section 4.3: the average number of contacts per particle).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Coordination {
    /// Sphere–sphere contacts per sphere (each contact counts for both spheres).
    pub particles: f64,
    /// Sphere–wall contacts per sphere.
    pub walls: f64,
}

/// Coordination number from the last force evaluation (0 with no spheres).
pub fn coordination(sim: &Simulation) -> Coordination {
    let pl = sim.pipeline();
    let n = sim.particles.len();
    if n == 0 || pl.contacts_pp.len() != n {
        return Coordination::default();
    }
    let pp: u64 = pl.contacts_pp.iter().map(|&c| c as u64).sum();
    let pw: u64 = pl.contacts_pw.iter().map(|&c| c as u64).sum();
    Coordination {
        particles: pp as f64 / n as f64,
        walls: pw as f64 / n as f64,
    }
}

/// Coordination number counted from the geometry rather than from a force evaluation: the
/// pairs of the contact list that overlap, and the spheres overlapping an active wall. For a
/// state whose forces have not been evaluated yet, such as a prepared sample at its release.
pub fn touching_coordination(sim: &Simulation) -> Coordination {
    let p = &sim.particles;
    let c = &sim.contacts;
    let n = p.len();
    if n == 0 {
        return Coordination::default();
    }
    let pairs = (0..c.pair_i.len())
        .filter(|&k| {
            let (i, j) = (c.pair_i[k] as usize, c.pair_j[k] as usize);
            p.radius[i] + p.radius[j] > (p.pos(j) - p.pos(i)).norm()
        })
        .count();
    let walls = (0..c.wall_p.len())
        .filter(|&k| {
            let (i, w) = (c.wall_p[k] as usize, c.wall_w[k] as usize);
            let wall = &sim.walls.walls[w];
            wall.active && p.radius[i] > wall.distance(p.pos(i))
        })
        .count();
    Coordination {
        particles: 2.0 * pairs as f64 / n as f64,
        walls: walls as f64 / n as f64,
    }
}

/// Unbalanced force ratio (spec section 4): the mean over spheres of the magnitude of the
/// resultant of contact, wall and gravity forces (damping excluded), over the mean magnitude of
/// the contact forces (sphere–sphere and sphere–wall). Infinite when nothing touches. Computed
/// from the forces of the last evaluation, i.e. of the current state after a step.
pub fn unbalanced_force_ratio(sim: &Simulation) -> f64 {
    let pl = sim.pipeline();
    let n = sim.particles.len();
    if n == 0 || pl.resultant.len() != n {
        return f64::INFINITY;
    }
    let mut sum_contact = 0.0;
    let mut count = 0u64;
    for cf in pl.pair_forces.iter().chain(pl.wall_forces.iter()) {
        if cf.stiffness > 0.0 {
            sum_contact += cf.force.norm();
            count += 1;
        }
    }
    if count == 0 || sum_contact == 0.0 {
        return f64::INFINITY;
    }
    let sum_res: f64 = pl.resultant.iter().map(|f| f.norm()).sum();
    (sum_res / n as f64) / (sum_contact / count as f64)
}

/// Largest overlap over radius among all touching pairs and wall contacts (0 if none).
pub fn max_overlap_ratio(sim: &Simulation) -> f64 {
    let p = &sim.particles;
    let c = &sim.contacts;
    let mut worst = 0.0f64;
    for k in 0..c.pair_i.len() {
        let (i, j) = (c.pair_i[k] as usize, c.pair_j[k] as usize);
        let ov = p.radius[i] + p.radius[j] - (p.pos.get(j) - p.pos.get(i)).norm();
        if ov > 0.0 {
            worst = worst.max(ov / p.radius[i].min(p.radius[j]));
        }
    }
    for k in 0..c.wall_p.len() {
        let (i, w) = (c.wall_p[k] as usize, c.wall_w[k] as usize);
        let wall = &sim.walls.walls[w];
        if wall.active {
            let ov = p.radius[i] - wall.distance(p.pos.get(i));
            worst = worst.max(ov / p.radius[i]);
        }
    }
    worst
}
