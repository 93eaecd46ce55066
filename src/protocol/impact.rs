//! A single normal impact: a sphere hits a plane wall or an identical sphere at rest, with no
//! gravity. Checks the contact and damping laws against Hertz theory and gives the restitution
//! coefficient of the paper's Fig. 8.

use crate::contact::{ContactModel, DampingModel};
use crate::error::{Error, Result};
use crate::material::{Material, PairProps};
use crate::math::Vec3;
use crate::sim::Simulation;
use crate::walls::{Wall, WallMaterial};
use serde::Serialize;

/// What the sphere hits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Target {
    /// A plane wall.
    Plate,
    /// An identical sphere at rest.
    Sphere,
}

impl std::str::FromStr for Target {
    type Err = Error;
    fn from_str(s: &str) -> Result<Target> {
        match s {
            "plate" | "wall" => Ok(Target::Plate),
            "sphere" => Ok(Target::Sphere),
            _ => Err(Error::param("target", s, "plate or sphere")),
        }
    }
}

/// Description of one impact.
#[derive(Clone, Debug)]
pub struct ImpactSpec {
    /// Material of the sphere(s) (and of the wall, with [`WallMaterial::SameAsParticle`]).
    pub material: Material,
    /// What is hit.
    pub target: Target,
    /// Impact speed, m/s (> 0).
    pub speed: f64,
    /// Sphere radius, m (> 0).
    pub radius: f64,
    /// Damping model (friction plays no part in a normal impact).
    pub damping: DampingModel,
    /// Wall material for plate impacts.
    pub wall: WallMaterial,
    /// Time step, s; None: 1/500 of the Hertz contact time.
    pub dt: Option<f64>,
}

impl ImpactSpec {
    /// The paper's sphere (radius 4 mm) of `material` hitting `target` at `speed` m/s with the
    /// paper's damping at `beta`.
    pub fn new(material: Material, target: Target, speed: f64, beta: f64) -> Result<ImpactSpec> {
        Ok(ImpactSpec {
            material,
            target,
            speed,
            radius: 0.004,
            damping: DampingModel::from_name("paper", beta)?,
            wall: WallMaterial::SameAsParticle,
            dt: None,
        })
    }

    fn validate(&self) -> Result<()> {
        self.material.validate()?;
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(Error::param("speed", self.speed, "speed > 0 m/s"));
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(Error::param("radius", self.radius, "radius > 0 m"));
        }
        if let Some(dt) = self.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(Error::param("dt", dt, "dt > 0 s"));
            }
        }
        Ok(())
    }

    /// Effective E* (Pa), R* (m) and m* (kg) of the collision.
    pub fn effective(&self) -> (f64, f64, f64) {
        let m = &self.material;
        let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * self.radius.powi(3);
        match self.target {
            Target::Plate => {
                let props = match self.wall {
                    WallMaterial::SameAsParticle => PairProps::between(m, m),
                    WallMaterial::Rigid => PairProps::against_rigid(m, m.friction),
                };
                (props.e_star, self.radius, mass)
            }
            Target::Sphere => (
                PairProps::between(m, m).e_star,
                0.5 * self.radius,
                0.5 * mass,
            ),
        }
    }

    /// Hertz theory of this impact without damping.
    pub fn theory(&self) -> HertzImpact {
        let (e, r, m) = self.effective();
        HertzImpact::new(e, r, m, self.speed)
    }
}

/// Closed-form undamped Hertz impact (e.g. Johnson, Contact Mechanics, 1985, section 11.4).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct HertzImpact {
    /// Peak overlap, m: (15 m* v^2 / (16 E* sqrt(R*)))^(2/5).
    pub max_overlap_m: f64,
    /// Peak force, N: (4/3) E* sqrt(R*) delta_max^(3/2).
    pub max_force_n: f64,
    /// Contact duration, s: 2 (delta_max / v) int_0^1 dx / sqrt(1 - x^(5/2)) = 2.9432 delta_max / v.
    pub contact_time_s: f64,
}

impl HertzImpact {
    /// Theory for effective modulus `e_star` (Pa), radius `r_eff` (m), mass `m_eff` (kg) and
    /// approach speed `v` (m/s).
    pub fn new(e_star: f64, r_eff: f64, m_eff: f64, v: f64) -> HertzImpact {
        let k = 4.0 / 3.0 * e_star * r_eff.sqrt();
        let d = (15.0 * m_eff * v * v / (16.0 * e_star * r_eff.sqrt())).powf(0.4);
        HertzImpact {
            max_overlap_m: d,
            max_force_n: k * d.powf(1.5),
            contact_time_s: 2.0 * hertz_time_integral() * d / v,
        }
    }
}

/// int_0^1 dx / sqrt(1 - x^(5/2)) (= 1.47164...), by Simpson's rule after the substitution
/// x = 1 - u^2 that removes the endpoint singularity.
pub fn hertz_time_integral() -> f64 {
    let f = |u: f64| -> f64 {
        if u == 0.0 {
            // limit of 2u / sqrt(1 - (1-u^2)^(5/2)) as u -> 0 is 2/sqrt(5/2)
            return 2.0 / 2.5f64.sqrt();
        }
        let x = 1.0 - u * u;
        2.0 * u / (1.0 - x.powf(2.5)).sqrt()
    };
    let n = 2000;
    let h = 1.0 / n as f64;
    let mut s = f(0.0) + f(1.0);
    for k in 1..n {
        s += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

/// Measured outcome of an impact.
#[derive(Clone, Debug, Serialize)]
pub struct ImpactResult {
    /// Material name.
    pub material: String,
    /// Target.
    pub target: Target,
    /// Impact speed, m/s.
    pub speed_m_s: f64,
    /// Damping ratio.
    pub beta: f64,
    /// Separation speed over approach speed along the normal.
    pub restitution: f64,
    /// For sphere targets: the struck sphere's outgoing speed over the striker's incoming
    /// speed (the other way the paper may have measured e); equals `restitution` for plates.
    pub restitution_struck: f64,
    /// Duration of the contact, s (start and end interpolated within a step).
    pub contact_time_s: f64,
    /// Largest overlap, m.
    pub max_overlap_m: f64,
    /// Largest contact force, N.
    pub max_force_n: f64,
    /// Time step, s.
    pub dt_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// The undamped Hertz theory of this impact.
    pub hertz: HertzImpact,
}

/// Runs one impact.
pub fn run_impact(spec: &ImpactSpec) -> Result<ImpactResult> {
    spec.validate()?;
    let theory = spec.theory();
    let dt = spec.dt.unwrap_or(theory.contact_time_s / 500.0);
    let r = spec.radius;
    let model = ContactModel {
        damping: spec.damping,
        ..Default::default()
    };
    let mut sim = Simulation::new(model, Vec3::ZERO);
    let mat = sim.add_material(spec.material.clone())?;
    // Start a few steps before contact so the approach is resolved from its first instant.
    let gap = 3.0 * spec.speed * dt;
    let striker;
    let mut struck = None;
    match spec.target {
        Target::Plate => {
            let mut w = Wall::new("plate", Vec3::ZERO, Vec3::Z)?;
            w.material = spec.wall;
            sim.walls.add(w);
            striker = sim.add_sphere(Vec3::new(0.0, 0.0, r + gap), r, mat)?;
        }
        Target::Sphere => {
            struck = Some(sim.add_sphere(Vec3::ZERO, r, mat)?);
            striker = sim.add_sphere(Vec3::new(0.0, 0.0, 2.0 * r + gap), r, mat)?;
        }
    }
    sim.particles
        .set_vel(striker, Vec3::new(0.0, 0.0, -spec.speed));
    sim.params.dt = dt;
    sim.params.skin = 0.1 * r;
    // The protocol follows its spheres by slot: keep them where they are.
    sim.params.reorder = false;
    sim.set_threads(1)?;
    sim.invalidate();

    let overlap = |s: &Simulation| -> f64 {
        let zs = s.particles.pos.get(striker).z;
        match struck {
            None => r - zs,
            Some(k) => 2.0 * r - (zs - s.particles.pos.get(k).z),
        }
    };
    let force = |s: &Simulation| -> f64 {
        let pl = s.pipeline();
        pl.pair_forces
            .iter()
            .chain(pl.wall_forces.iter().copied())
            .map(|f| f.force.norm())
            .fold(0.0, f64::max)
    };
    let max_steps =
        ((200.0 * theory.contact_time_s + 10.0 * gap / spec.speed) / dt).ceil() as u64 + 100;
    let mut prev = overlap(&sim);
    let (mut t_start, mut t_end) = (None, None);
    // The last three (time, overlap) and (time, force) samples, for parabolic peak refinement.
    let mut peak_o = (f64::NEG_INFINITY, [0.0f64; 3]);
    let mut peak_f = (f64::NEG_INFINITY, [0.0f64; 3]);
    let mut hist_o = [0.0f64; 3];
    let mut hist_f = [0.0f64; 3];
    while sim.steps < max_steps {
        let t_prev = sim.time;
        sim.step()?;
        let o = overlap(&sim);
        let f = force(&sim);
        hist_o = [hist_o[1], hist_o[2], o];
        hist_f = [hist_f[1], hist_f[2], f];
        // Track the peaks with the neighbouring samples (completed one step later).
        if hist_o[1] > peak_o.0 && hist_o[1] >= hist_o[2] && hist_o[1] >= hist_o[0] {
            peak_o = (hist_o[1], hist_o);
        }
        if hist_f[1] > peak_f.0 && hist_f[1] >= hist_f[2] && hist_f[1] >= hist_f[0] {
            peak_f = (hist_f[1], hist_f);
        }
        if t_start.is_none() && prev <= 0.0 && o > 0.0 {
            t_start = Some(t_prev + dt * (-prev) / (o - prev));
        }
        if t_start.is_some() && prev > 0.0 && o <= 0.0 {
            t_end = Some(t_prev + dt * prev / (prev - o));
            break;
        }
        prev = o;
    }
    let (t0, t1) = match (t_start, t_end) {
        (Some(a), Some(b)) => (a, b),
        (None, _) => return Err(Error::Other("impact: the spheres never touched".into())),
        (Some(_), None) => {
            return Err(Error::Other(format!(
                "impact: the contact had not ended after {} steps ({} s)",
                sim.steps, sim.time
            )))
        }
    };
    // A couple more steps so that no contact force acts on the outgoing velocities.
    sim.run(2)?;
    let v_striker = sim.particles.vel.get(striker).z;
    let (restitution, restitution_struck) = match struck {
        None => (v_striker / spec.speed, v_striker / spec.speed),
        Some(k) => {
            let v_struck = sim.particles.vel.get(k).z;
            ((v_striker - v_struck) / spec.speed, -v_struck / spec.speed)
        }
    };
    Ok(ImpactResult {
        material: spec.material.name.clone(),
        target: spec.target,
        speed_m_s: spec.speed,
        beta: spec.damping.beta(),
        restitution,
        restitution_struck,
        contact_time_s: t1 - t0,
        max_overlap_m: parabolic_peak(peak_o.1),
        max_force_n: parabolic_peak(peak_f.1),
        dt_s: dt,
        steps: sim.steps,
        hertz: theory,
    })
}

/// Peak of the parabola through three equally spaced samples around a maximum.
fn parabolic_peak(y: [f64; 3]) -> f64 {
    let denom = y[0] - 2.0 * y[1] + y[2];
    if denom >= 0.0 {
        return y[1];
    }
    let s = 0.5 * (y[0] - y[2]) / denom;
    y[1] - 0.25 * (y[0] - y[2]) * s
}
