//! Energies of the system and the energy balance.

use crate::material::{effective_radius, PairProps};
use crate::math::Vec3;
use crate::sim::Simulation;
use serde::Serialize;

/// Energies at one instant, J. Potential energy is -sum m g.x (zero at the origin).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct EnergyReport {
    /// Translational kinetic energy, sum m v^2 / 2.
    pub kinetic: f64,
    /// Rotational kinetic energy, sum I omega^2 / 2.
    pub rotational: f64,
    /// Gravitational potential energy, -sum m g.x.
    pub potential: f64,
    /// Elastic energy stored in the contacts (normal and tangential springs).
    pub elastic: f64,
    /// Energy dissipated by damping so far.
    pub damping: f64,
    /// Energy dissipated by friction so far.
    pub friction: f64,
    /// Work done on the spheres by moving walls so far.
    pub wall_work: f64,
    /// Energy the tangential springs gained from their stiffness changes so far (see
    /// [`crate::pipeline::EnergyLedger::stiffening`]).
    pub stiffening: f64,
    /// Energy dissipated by tangential dashpots so far.
    pub tangential_damping: f64,
    /// Energy dissipated by rolling resistance so far.
    pub rolling: f64,
}

impl EnergyReport {
    /// Mechanical energy: kinetic + rotational + potential (the paper's "total energy").
    pub fn mechanical(&self) -> f64 {
        self.kinetic + self.rotational + self.potential
    }

    /// The balance that stays constant: mechanical + elastic + dissipated - wall work -
    /// spring stiffening.
    pub fn balance(&self) -> f64 {
        self.mechanical()
            + self.elastic
            + self.damping
            + self.friction
            + self.tangential_damping
            + self.rolling
            - self.wall_work
            - self.stiffening
    }
}

/// Measures the energies of `sim` (sums in slot order, so the result is deterministic).
pub fn energy(sim: &Simulation) -> EnergyReport {
    let p = &sim.particles;
    let g = sim.params.gravity;
    let mut r = EnergyReport {
        damping: sim.ledger.damping,
        friction: sim.ledger.friction,
        wall_work: sim.ledger.wall_work,
        stiffening: sim.ledger.stiffening,
        tangential_damping: sim.ledger.tangential_damping,
        rolling: sim.ledger.rolling,
        ..Default::default()
    };
    // The columns as slices, each vector read where it is needed (the same values and
    // operations as through `Vec3Column::get`, without a call and three bounds checks each).
    let (x, y, z, radius) = (&p.pos.x[..], &p.pos.y[..], &p.pos.z[..], &p.radius[..]);
    let at = |i: usize| Vec3::new(x[i], y[i], z[i]);
    for i in 0..p.len() {
        let v = Vec3::new(p.vel.x[i], p.vel.y[i], p.vel.z[i]);
        let w = Vec3::new(p.omega.x[i], p.omega.y[i], p.omega.z[i]);
        r.kinetic += 0.5 * p.mass[i] * v.norm2();
        r.rotational += 0.5 * p.inertia[i] * w.norm2();
        r.potential -= p.mass[i] * g.dot(at(i));
    }
    let model = &sim.params.model;
    let c = &sim.contacts;
    // The pair properties once per pair of materials, not once per contact (the same values:
    // `PairProps::between` is a function of the two materials).
    let mats = &sim.materials;
    let nm = mats.len();
    let table: Vec<PairProps> = (0..nm * nm)
        .map(|ab| PairProps::between(&mats[ab / nm], &mats[ab % nm]))
        .collect();
    for (k, (&i, &j)) in c.pair_i.iter().zip(c.pair_j.iter()).enumerate() {
        let (i, j) = (i as usize, j as usize);
        let overlap = radius[i] + radius[j] - (at(j) - at(i)).norm();
        if overlap > 0.0 {
            let props = &table[p.material[i] as usize * nm + p.material[j] as usize];
            let r_eff = effective_radius(radius[i], radius[j]);
            let h = &c.pair_hist;
            let xi = Vec3::new(h.x[k], h.y[k], h.z[k]);
            r.elastic += model.elastic_energy(props, r_eff, overlap, xi);
        }
    }
    for k in 0..c.wall_p.len() {
        let (i, w) = (c.wall_p[k] as usize, c.wall_w[k] as usize);
        let wall = &sim.walls.walls[w];
        let overlap = p.radius[i] - wall.distance(p.pos.get(i));
        if wall.active && overlap > 0.0 {
            let m = &sim.materials[p.material[i] as usize];
            let props = wall.material.pair_props(m);
            r.elastic += model.elastic_energy(&props, p.radius[i], overlap, c.wall_hist.get(k).xi);
        }
    }
    r
}
