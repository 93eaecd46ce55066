//! Instability and nonsense detection: a [`Guard`] looks at the state between steps and stops
//! a run whose state has stopped being physics, with a message that names what happened, the
//! step, the sphere and the likely cause.
//!
//! It checks, in order:
//!
//! 1. every position, velocity, spin, force and torque is finite;
//! 2. no sphere has left the container (its centre more than a radius beyond an active wall);
//! 3. no contact overlaps more than a set fraction of the smaller radius;
//! 4. no energy appears from nowhere: since the last reference point, the growth of the energy
//!    balance (kinetic + rotational + potential + elastic + dissipated - wall work - spring
//!    stiffening, constant for a correct integration) stays below a set fraction of the energy
//!    in play (the kinetic and elastic energy at the reference, the potential energy released
//!    and the work of walls and springs since). An unstable integration feeds kinetic energy
//!    in without a source, which this catches long before the values overflow.
//!
//! The guard only reads the state, so checking never changes a result.

use crate::error::{Error, Result};
use crate::math::Vec3;
use crate::observe::{energy, Look};
use crate::sim::Simulation;
use serde::{Deserialize, Serialize};

/// The limits a [`Guard`] enforces.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GuardLimits {
    /// Largest overlap over the smaller radius of a contact.
    pub max_overlap_fraction: f64,
    /// Largest energy created by the integration since the reference point, as a fraction of
    /// the energy in play (healthy runs stay below 0.01).
    pub max_energy_created_fraction: f64,
}

impl Default for GuardLimits {
    fn default() -> Self {
        GuardLimits {
            max_overlap_fraction: 0.1,
            max_energy_created_fraction: 0.5,
        }
    }
}

/// The energies at the reference point of the energy check, J.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct EnergyRef {
    kinetic: f64,
    elastic: f64,
    potential: f64,
    wall_work: f64,
    stiffening: f64,
    balance: f64,
}

/// Instability detection state: the limits and the energy check's reference point (saved in
/// checkpoints, so a resumed run checks exactly as an uninterrupted one).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Guard {
    /// The limits.
    pub limits: GuardLimits,
    reference: Option<EnergyRef>,
}

impl Guard {
    /// A guard with `limits` and no energy reference yet.
    pub fn new(limits: GuardLimits) -> Guard {
        Guard {
            limits,
            reference: None,
        }
    }

    /// Takes the current state as the energy check's reference: call it after the protocol
    /// changed the state by hand (gravity on, a wall moved, friction changed).
    pub fn reset_energy(&mut self, sim: &Simulation) {
        let e = energy(sim);
        self.reference = Some(EnergyRef {
            kinetic: e.kinetic + e.rotational,
            elastic: e.elastic,
            potential: e.potential,
            wall_work: e.wall_work,
            stiffening: e.stiffening,
            balance: e.balance(),
        });
    }

    /// Drops the energy reference, so only the other checks run (while spheres grow, growth
    /// feeds energy in that no ledger accounts for).
    pub fn forget_energy(&mut self) {
        self.reference = None;
    }

    /// Checks the state; an [`Error::Unstable`] says what is wrong.
    pub fn check(&self, sim: &Simulation) -> Result<()> {
        self.check_look(&Look::new(sim))
    }

    /// [`Guard::check`] of the state `look` looks at, taking its energy report from `look`
    /// (where the same step's outputs read it too).
    pub fn check_look(&self, look: &Look<'_>) -> Result<()> {
        let sim = look.sim();
        let p = &sim.particles;
        let step = sim.steps;
        let unstable = |what: String| Error::Unstable {
            step,
            message: format!("{what}; {}", likely_cause(sim)),
        };
        // 1. Non-finite values: a quick pass over the columns (a sum is finite only if every
        // term is, unless it overflows, which is worth the detailed look as well), then, only
        // when that fails, the sphere and the quantity.
        let finite = [&p.pos, &p.vel, &p.omega, &p.force, &p.torque]
            .iter()
            .all(|c| [&c.x, &c.y, &c.z].iter().all(|v| sum_is_finite(v)));
        for i in (0..p.len()).filter(|_| !finite) {
            for (name, v) in [
                ("position", p.pos.get(i)),
                ("velocity", p.vel.get(i)),
                ("angular velocity", p.omega.get(i)),
                ("force", p.force.get(i)),
                ("torque", p.torque.get(i)),
            ] {
                if !v.is_finite() {
                    return Err(unstable(format!(
                        "sphere {} has a non-finite {name} ({}, {}, {})",
                        p.id[i], v.x, v.y, v.z
                    )));
                }
            }
        }
        for w in &sim.walls.walls {
            if !(w.point.is_finite() && w.force.is_finite()) {
                return Err(unstable(format!(
                    "wall {} has a non-finite position or force",
                    w.name
                )));
            }
        }
        // 2. Spheres outside the container.
        let (x, y, z, radius) = (&p.pos.x[..], &p.pos.y[..], &p.pos.z[..], &p.radius[..]);
        let at = |i: usize| Vec3::new(x[i], y[i], z[i]);
        for w in sim.walls.walls.iter().filter(|w| w.active) {
            for (i, &r) in radius.iter().enumerate() {
                let d = w.distance(at(i));
                if d < -r {
                    return Err(unstable(format!(
                        "sphere {} left the container through wall {}: its centre is {} mm beyond it (radius {:.3} mm)",
                        p.id[i],
                        w.name,
                        short(-d * 1e3),
                        p.radius[i] * 1e3
                    )));
                }
            }
        }
        // 3. Overlaps.
        let limit = self.limits.max_overlap_fraction;
        let c = &sim.contacts;
        for (&i, &j) in c.pair_i.iter().zip(c.pair_j.iter()) {
            let (i, j) = (i as usize, j as usize);
            let (ri, rj) = (radius[i], radius[j]);
            let r = ri.min(rj);
            let ov = ri + rj - (at(j) - at(i)).norm();
            if ov > limit * r {
                return Err(unstable(format!(
                    "spheres {} and {} overlap by {:.3} of the smaller radius (limit {limit}, checks.max_overlap_fraction)",
                    p.id[i],
                    p.id[j],
                    ov / r
                )));
            }
        }
        for k in 0..c.wall_p.len() {
            let (i, w) = (c.wall_p[k] as usize, &sim.walls.walls[c.wall_w[k] as usize]);
            let ov = radius[i] - w.distance(at(i));
            if w.active && ov > limit * p.radius[i] {
                return Err(unstable(format!(
                    "sphere {} overlaps wall {} by {:.3} of its radius (limit {limit}, checks.max_overlap_fraction)",
                    p.id[i],
                    w.name,
                    ov / p.radius[i]
                )));
            }
        }
        // 4. Energy from nowhere.
        if let Some(r) = self.reference {
            let e = look.energy();
            let in_play = r.kinetic
                + r.elastic
                + (r.potential - e.potential).max(0.0)
                + (e.wall_work - r.wall_work).abs()
                + (e.stiffening - r.stiffening).abs();
            let created = e.balance() - r.balance;
            let limit = self.limits.max_energy_created_fraction;
            // A floor for states at rest: the energy of every sphere falling by a thousandth
            // of its radius, or moving at a millionth of R/t_R. It is never negative, so it
            // is only worth finding (a scan of every sphere) where the energy created
            // exceeds the fraction alone.
            let floor = || {
                let mass: f64 = p.mass.iter().sum();
                let r_max = p.max_radius();
                let t_r = sim.rayleigh_time();
                let v = if t_r.is_finite() && t_r > 0.0 {
                    1e-6 * r_max / t_r
                } else {
                    0.0
                };
                mass * (1e-3 * sim.params.gravity.norm() * r_max + v * v)
            };
            if created > limit * in_play && created > limit * in_play + floor() {
                let fastest = (0..p.len())
                    .max_by(|&a, &b| p.vel.get(a).norm2().total_cmp(&p.vel.get(b).norm2()))
                    .map(|i| {
                        format!(
                            "; fastest sphere {} at {:.3e} m/s",
                            p.id[i],
                            p.vel.get(i).norm()
                        )
                    })
                    .unwrap_or_default();
                return Err(unstable(format!(
                    "energy grew without a source: {created:.3e} J created, {:.2} of the {in_play:.3e} J in play (limit {limit}, checks.max_energy_created_fraction); kinetic energy {:.3e} J{fastest}",
                    created / in_play.max(f64::MIN_POSITIVE),
                    e.kinetic + e.rotational
                )));
            }
        }
        Ok(())
    }
}

/// Whether the sum of `v` is finite: it is unless some term is infinite or NaN, or the sum
/// overflows (which the detailed look that follows a failure then tells apart), whatever the
/// order of the additions. So it is summed in eight independent lanes, which the compiler can
/// keep in vector registers, not in one chain of additions each waiting for the last.
fn sum_is_finite(v: &[f64]) -> bool {
    let mut lanes = [0.0f64; 8];
    let chunks = v.chunks_exact(8);
    let tail: f64 = chunks.remainder().iter().sum();
    for c in chunks {
        for (l, x) in lanes.iter_mut().zip(c) {
            *l += x;
        }
    }
    (lanes.iter().sum::<f64>() + tail).is_finite()
}

/// The likely cause of an instability, in words, with dt/t_R.
fn likely_cause(sim: &Simulation) -> String {
    let ratio = sim.dt_over_rayleigh();
    if !(ratio.is_finite() && ratio <= 0.3) {
        format!(
            "likely cause: the time step is too large for the contact stiffness (dt = {:.3e} s = {ratio:.3} t_R; stable runs use dt <= 0.2 t_R, physics.dt_fraction)",
            sim.params.dt
        )
    } else {
        format!(
            "likely cause: an impact or wall speed too high for the stiffness at dt = {ratio:.3} t_R, or a state edited by hand; try a smaller physics.dt_fraction"
        )
    }
}

/// A number for a message: fixed-point while it is of a reasonable size, scientific beyond.
fn short(x: f64) -> String {
    if x.abs() < 1e6 {
        format!("{x:.3}")
    } else {
        format!("{x:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::ContactModel;
    use crate::material::Material;
    use crate::math::Vec3;

    /// Two aluminium spheres 4 mm in radius whose centres are `gap` apart along x, their
    /// contact listed and forces evaluated (no step taken), in a box of walls.
    fn two_spheres(gap: f64) -> Simulation {
        let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81));
        let m = sim.add_material(Material::paper_aluminium()).unwrap();
        sim.add_sphere(Vec3::new(0.0, 0.0, 0.01), 0.004, m).unwrap();
        sim.add_sphere(Vec3::new(gap, 0.0, 0.01), 0.004, m).unwrap();
        sim.walls
            .add_box(Vec3::new(-0.02, -0.02, 0.0), Vec3::new(0.03, 0.02, 0.04))
            .unwrap();
        sim.set_dt_fraction(0.2).unwrap();
        sim.refresh_forces().unwrap();
        sim
    }

    /// Each of the checks 2 to 4 stops a state just past its limit with its message, and
    /// passes one just inside it (an energy created below the floor of a state at rest
    /// passes: the floor is found only where the fraction alone is exceeded).
    #[test]
    fn each_check_stops_a_state_past_its_limit_and_passes_one_inside() {
        let guard = Guard::new(GuardLimits::default());
        // 3. Overlaps: 0.11 and 0.09 of the radius against the limit 0.1.
        let err = guard.check(&two_spheres(0.008 - 0.11 * 0.004)).unwrap_err();
        assert!(err.to_string().contains("overlap by 0.110"), "{err}");
        assert!(guard.check(&two_spheres(0.008 - 0.09 * 0.004)).is_ok());
        // 2. A centre more than a radius beyond a wall (x = -0.02).
        let mut sim = two_spheres(0.009);
        sim.particles.set_pos(0, Vec3::new(-0.0245, 0.0, 0.01));
        let err = guard.check(&sim).unwrap_err();
        assert!(err.to_string().contains("left the container"), "{err}");
        sim.particles.set_pos(0, Vec3::new(-0.0235, 0.0, 0.01));
        assert!(guard.check(&sim).is_ok());
        // 4. Energy from nowhere, from a state at rest: a sphere given 0.1 m/s creates
        // far more than the floor; one given 1e-7 m/s creates energy (above 0.5 of the
        // none in play) but below the floor.
        let mut g = guard.clone();
        let mut sim = two_spheres(0.009);
        g.reset_energy(&sim);
        assert!(g.check(&sim).is_ok());
        sim.particles.set_vel(1, Vec3::new(0.0, 1e-7, 0.0));
        assert!(g.check(&sim).is_ok());
        sim.particles.set_vel(1, Vec3::new(0.0, 0.1, 0.0));
        let err = g.check(&sim).unwrap_err();
        assert!(
            err.to_string().contains("energy grew without a source"),
            "{err}"
        );
    }

    /// A non-finite value anywhere is found and named (the quick pass over the columns must
    /// not hide it), and a finite state passes.
    #[test]
    fn a_non_finite_value_is_named_with_its_sphere_and_quantity() {
        let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81));
        let m = sim.add_material(Material::paper_aluminium()).unwrap();
        for k in 0..20 {
            sim.add_sphere(Vec3::new(0.01 * k as f64, 0.0, 0.1), 0.004, m)
                .unwrap();
        }
        let guard = Guard::new(GuardLimits::default());
        assert!(guard.check(&sim).is_ok());
        // Sphere 13 is summed in the quick pass's lanes, 19 in its tail (20 = 2 x 8 + 4).
        for (what, bad, i) in [
            ("velocity", f64::NAN, 13),
            ("angular velocity", f64::INFINITY, 13),
            ("velocity", f64::NEG_INFINITY, 19),
        ] {
            let mut s = sim.clone();
            let v = Vec3::new(0.0, bad, 0.0);
            if what == "velocity" {
                s.particles.set_vel(i, v);
            } else {
                s.particles.set_omega(i, v);
            }
            let e = guard.check(&s).unwrap_err().to_string();
            let id = s.particles.id[i];
            assert!(
                e.contains(&format!("sphere {id} has a non-finite {what}")),
                "{e}"
            );
        }
    }
}
