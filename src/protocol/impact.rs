//! A single normal impact: a sphere hits a plane wall or an identical sphere at rest, with no
//! gravity. Checks the contact and damping laws against Hertz theory and gives the restitution
//! coefficient of the paper's Fig. 8.

use crate::contact::{ContactModel, ContactOptions, DampingModel};
use crate::error::{Error, Result};
use crate::material::{effective_mass, effective_radius, sphere_mass, Material, PairProps};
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

/// Density factor that makes a "fixed" target: its mass is this many times a free one's, so it
/// moves by about 1e-12 of what a free target would and the reduced mass of the contact differs
/// from the striker's mass by 1e-12 relative (far below every tolerance of the impact tests).
pub const FIXED_DENSITY_FACTOR: f64 = 1e12;

/// Description of one impact.
///
/// Geometry: the plane of incidence is x–z. The striker comes down along -z (normal speed
/// `speed cos(angle)`) with tangential velocity `speed sin(angle)` along +x. Spins are about
/// the y axis with the sign convention that a positive spin W moves the striker's lowest
/// point (its contact point) along +x: angular velocity (0, -W, 0), so the striker's contact
/// point moves at Vt + R W along x (positive W with positive Vt is backspin). A target
/// sphere's spin uses the same axis and sign (angular velocity (0, -W_target, 0)): equal spins
/// turn the same way, and two spheres with opposite spins (Chung & Ooi's test 7) have contact
/// points that move together.
#[derive(Clone, Debug)]
pub struct ImpactSpec {
    /// Material of the striker (and of the wall, with [`WallMaterial::SameAsParticle`]); its
    /// friction coefficient is the contact's (against a sphere target: the geometric mean of
    /// both).
    pub material: Material,
    /// What is hit.
    pub target: Target,
    /// Impact speed, m/s (> 0): the magnitude of the striker's incident velocity.
    pub speed: f64,
    /// Incidence angle from the surface normal, degrees (0 <= angle < 90; 0: normal impact).
    pub angle_deg: f64,
    /// Striker's initial spin W about the axis normal to the plane of incidence, rad/s (sign
    /// convention above).
    pub spin: f64,
    /// Striker radius, m (> 0).
    pub radius: f64,
    /// Damping model.
    pub damping: DampingModel,
    /// Tangential law, tangential dashpot and rolling resistance (default: the paper's law;
    /// the rolling friction is the materials').
    pub contact: ContactOptions,
    /// Wall material for plate impacts.
    pub wall: WallMaterial,
    /// Sphere targets: the target's material (None: the striker's).
    pub target_material: Option<Material>,
    /// Sphere targets: the target's radius, m (None: the striker's).
    pub target_radius: Option<f64>,
    /// Sphere targets: the target's speed towards the striker along the normal, m/s (>= 0).
    pub target_speed: f64,
    /// Sphere targets: the target's initial spin, rad/s (same axis and sign as `spin`).
    pub target_spin: f64,
    /// Sphere targets: hold the target fixed (it is given [`FIXED_DENSITY_FACTOR`] times its
    /// density); refused with a target speed.
    pub target_fixed: bool,
    /// Sphere targets: an override of the pair's friction and beta (a scenario's
    /// `[[pairs]]`; its material indices are ignored: the striker's and the target's).
    pub pair: Option<crate::material::PairOverride>,
    /// Keep the time history of the contact in [`ImpactResult::trace`].
    pub trace: bool,
    /// Time step, s; None: 1/500 of the Hertz contact time.
    pub dt: Option<f64>,
}

impl ImpactSpec {
    /// The paper's sphere (radius 4 mm) of `material` hitting `target` at `speed` m/s with the
    /// paper's damping at `beta`: a normal impact, no spin, the target an identical sphere at
    /// rest.
    pub fn new(material: Material, target: Target, speed: f64, beta: f64) -> Result<ImpactSpec> {
        Ok(ImpactSpec {
            material,
            target,
            speed,
            angle_deg: 0.0,
            spin: 0.0,
            radius: 0.004,
            damping: DampingModel::from_name("paper", beta)?,
            contact: ContactOptions::default(),
            wall: WallMaterial::SameAsParticle,
            target_material: None,
            target_radius: None,
            target_speed: 0.0,
            target_spin: 0.0,
            target_fixed: false,
            pair: None,
            trace: false,
            dt: None,
        })
    }

    /// Sets the striker's velocity from its normal (> 0, towards the target) and tangential
    /// (along +x) components, m/s.
    pub fn set_velocity(&mut self, normal: f64, tangential: f64) {
        self.speed = normal.hypot(tangential);
        self.angle_deg = tangential.atan2(normal).to_degrees();
    }

    /// Normal (towards the target) and tangential (+x) components of the striker's incident
    /// velocity, m/s.
    pub fn velocity_components(&self) -> (f64, f64) {
        let a = self.angle_deg.to_radians();
        if self.angle_deg == 0.0 {
            // exactly the old normal impact
            return (self.speed, 0.0);
        }
        (self.speed * a.cos(), self.speed * a.sin())
    }

    /// The same bodies, materials and damping hitting head-on at this description's normal
    /// speed: no tangential velocity and no spins (the impact that tunes beta, or that traces
    /// the normal force alone).
    pub fn head_on(&self) -> ImpactSpec {
        let mut s = self.clone();
        let (vn, _) = self.velocity_components();
        s.set_velocity(vn, 0.0);
        s.spin = 0.0;
        s.target_spin = 0.0;
        s
    }

    /// This description, checked: every value in its range (the error names the field).
    pub fn checked(self) -> Result<ImpactSpec> {
        self.validate()?;
        Ok(self)
    }

    fn validate(&self) -> Result<()> {
        self.material.validate()?;
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(Error::param("speed", self.speed, "speed > 0 m/s"));
        }
        if !(self.angle_deg.is_finite() && (0.0..90.0).contains(&self.angle_deg)) {
            return Err(Error::param(
                "angle_deg",
                self.angle_deg,
                "0 <= angle < 90 degrees from the normal",
            ));
        }
        if !self.spin.is_finite() {
            return Err(Error::param("spin", self.spin, "a finite spin in rad/s"));
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(Error::param("radius", self.radius, "radius > 0 m"));
        }
        if let Some(dt) = self.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(Error::param("dt", dt, "dt > 0 s"));
            }
        }
        let sphere_only = self.target_material.is_some()
            || self.target_radius.is_some()
            || self.target_speed != 0.0
            || self.target_spin != 0.0
            || self.target_fixed
            || self.pair.is_some();
        if self.target == Target::Plate && sphere_only {
            return Err(Error::param(
                "target",
                "plate",
                "sphere when a target radius, density, speed, spin, fixed or pair is given",
            ));
        }
        if let Some(m) = &self.target_material {
            m.validate().map_err(|e| prefix("target", e))?;
        }
        if let WallMaterial::Material(_) = self.wall {
            return Err(Error::param(
                "wall",
                "a material of a table",
                "same or rigid (an impact has no material table for its plate)",
            ));
        }
        if let Some(r) = self.target_radius {
            if !(r.is_finite() && r > 0.0) {
                return Err(Error::param("target_radius", r, "radius > 0 m"));
            }
        }
        if !(self.target_speed.is_finite() && self.target_speed >= 0.0) {
            return Err(Error::param(
                "target_speed",
                self.target_speed,
                "speed >= 0 m/s (towards the striker)",
            ));
        }
        if self.target_fixed && self.target_speed != 0.0 {
            return Err(Error::param(
                "target_speed",
                self.target_speed,
                "0 for a fixed target",
            ));
        }
        if !self.target_spin.is_finite() {
            return Err(Error::param(
                "target_spin",
                self.target_spin,
                "a finite spin in rad/s",
            ));
        }
        Ok(())
    }

    fn target_material(&self) -> Material {
        self.target_material
            .clone()
            .unwrap_or_else(|| self.material.clone())
    }

    fn target_radius(&self) -> f64 {
        self.target_radius.unwrap_or(self.radius)
    }

    /// Mass of the striker, kg.
    pub fn striker_mass(&self) -> f64 {
        sphere_mass(self.material.density, self.radius)
    }

    /// Effective E* (Pa), R* (m) and m* (kg) of the collision.
    pub fn effective(&self) -> (f64, f64, f64) {
        let m = &self.material;
        let mass = self.striker_mass();
        match self.target {
            Target::Plate => {
                let props = self.wall.pair_props(m);
                (props.e_star, self.radius, mass)
            }
            Target::Sphere => {
                let tm = self.target_material();
                let r2 = self.target_radius();
                let m2 = if self.target_fixed {
                    f64::INFINITY
                } else {
                    sphere_mass(tm.density, r2)
                };
                (
                    PairProps::between(m, &tm).e_star,
                    effective_radius(self.radius, r2),
                    effective_mass(mass, m2),
                )
            }
        }
    }

    /// Normal approach speed of the two bodies, m/s.
    pub fn approach_speed(&self) -> f64 {
        self.velocity_components().0 + self.target_speed
    }

    /// Hertz theory of this impact without damping (at the normal approach speed).
    pub fn theory(&self) -> HertzImpact {
        let (e, r, m) = self.effective();
        HertzImpact::new(e, r, m, self.approach_speed())
    }
}

fn prefix(what: &str, e: Error) -> Error {
    match e {
        Error::Param {
            field,
            value,
            allowed,
        } => Error::Param {
            field: format!("{what}_{field}"),
            value,
            allowed,
        },
        other => other,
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
    simpson_unit(|u: f64| -> f64 {
        if u == 0.0 {
            // limit of 2u / sqrt(1 - (1-u^2)^(5/2)) as u -> 0 is 2/sqrt(5/2)
            return 2.0 / 2.5f64.sqrt();
        }
        let x = 1.0 - u * u;
        2.0 * u / (1.0 - x.powf(2.5)).sqrt()
    })
}

/// int_0^1 sqrt(1 - x^(5/2)) dx (= Gamma(7/5) Gamma(3/2) / Gamma(19/10) = 0.81758), the
/// Hertz impact's mean overlap over the peak overlap with the force as weight (see
/// [`crate::protocol::validate::arm_factor`]), by Simpson's rule after the substitution
/// x = 1 - u^2 (which makes the integrand smooth at x = 1).
pub fn hertz_overlap_weight() -> f64 {
    simpson_unit(|u: f64| -> f64 {
        let x = 1.0 - u * u;
        2.0 * u * (1.0 - x.powf(2.5)).max(0.0).sqrt()
    })
}

/// Simpson's rule for int_0^1 f(u) du on 2000 intervals (the Hertz integrals' integrands are
/// smooth after their substitution, so this is exact to far below 1e-9).
fn simpson_unit(f: impl Fn(f64) -> f64) -> f64 {
    let n = 2000;
    let h = 1.0 / n as f64;
    let mut s = f(0.0) + f(1.0);
    for k in 1..n {
        s += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

/// One sample of the contact's time history (one per step while the bodies touch).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TracePoint {
    /// Time since the first touch, s.
    pub t_s: f64,
    /// Overlap, m.
    pub overlap_m: f64,
    /// Normal contact force (elastic plus dashpot), N.
    pub normal_force_n: f64,
    /// Magnitude of the tangential contact force, N.
    pub tangential_force_n: f64,
}

/// Measured outcome of an impact. Velocities are those of the striker unless named otherwise;
/// spins follow the sign convention of [`ImpactSpec`].
#[derive(Clone, Debug, Serialize)]
pub struct ImpactResult {
    /// Material name.
    pub material: String,
    /// Target.
    pub target: Target,
    /// Impact speed (magnitude of the striker's incident velocity), m/s.
    pub speed_m_s: f64,
    /// Incidence angle from the normal, degrees.
    pub incident_angle_deg: f64,
    /// Normal component of the striker's incident velocity, m/s.
    pub normal_speed_m_s: f64,
    /// Tangential component of the striker's incident velocity, m/s.
    pub tangential_speed_m_s: f64,
    /// Initial spin of the striker, rad/s.
    pub spin_rad_s: f64,
    /// Friction coefficient of the contact.
    pub friction: f64,
    /// Damping ratio.
    pub beta: f64,
    /// Separation speed over approach speed along the normal (relative velocities).
    pub restitution: f64,
    /// The same as `restitution` (the name the oblique-impact literature uses).
    pub normal_restitution: f64,
    /// For sphere targets: the struck sphere's change of normal speed over the approach speed
    /// (the other way the paper may have measured e); equals `restitution` for plates.
    pub restitution_struck: f64,
    /// The striker centre's tangential velocity after over before; null when the striker had
    /// no tangential velocity (the ratio is undefined: a spinning striker hitting head-on, as in
    /// Chung & Ooi's tests 6–8, is described by `rebound_tangential_velocity_m_s` instead).
    pub tangential_restitution: Option<f64>,
    /// Normal velocity of the striker after the impact (positive: away from the target), m/s.
    pub rebound_normal_velocity_m_s: f64,
    /// Tangential velocity of the striker's centre after the impact (along +x), m/s.
    pub rebound_tangential_velocity_m_s: f64,
    /// Spin of the striker after the impact, rad/s.
    pub rebound_spin_rad_s: f64,
    /// Rebound angle of the contact point, degrees: atan of the relative tangential velocity
    /// of the contact points (Vt' + R W' for a plate) over the relative normal separation
    /// speed (Vn'). Negative: the contact point comes back against the incident direction.
    pub rebound_angle_deg: f64,
    /// Sphere targets: the target centre's tangential velocity after the impact, m/s.
    pub target_rebound_tangential_velocity_m_s: Option<f64>,
    /// Sphere targets: the target's spin after the impact, rad/s.
    pub target_rebound_spin_rad_s: Option<f64>,
    /// Duration of the contact, s (start and end interpolated within a step).
    pub contact_time_s: f64,
    /// Largest overlap, m.
    pub max_overlap_m: f64,
    /// Largest normal contact force, N.
    pub max_force_n: f64,
    /// Largest tangential contact force, N.
    pub max_tangential_force_n: f64,
    /// Share of the contact's steps at which the tangential force was at the Coulomb limit
    /// mu F_n (to 1e-9 relative); where that limit is zero (mu = 0, or a dashpot holding the
    /// total normal force at 0), steps with a tangential slip count as at the limit.
    pub sliding_fraction: f64,
    /// Time step, s.
    pub dt_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// The undamped Hertz theory of this impact.
    pub hertz: HertzImpact,
    /// Where the energy went, J: normal damping, friction slip, the tangential dashpot,
    /// rolling resistance, and the tangential springs' stiffening source.
    pub dissipation: Dissipation,
    /// The contact's time history (only with [`ImpactSpec::trace`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub trace: Vec<TracePoint>,
}

/// The energy ledger of one impact, J (see [`crate::pipeline::EnergyLedger`]).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Dissipation {
    /// Taken by damping (particle or normal contact dashpot).
    pub damping_j: f64,
    /// Taken by friction slip.
    pub friction_j: f64,
    /// Taken by the tangential dashpot.
    pub tangential_damping_j: f64,
    /// Taken by rolling resistance.
    pub rolling_j: f64,
    /// Gained by the tangential springs from their stiffness changes (a source).
    pub stiffening_j: f64,
}

/// Runs one impact.
pub fn run_impact(spec: &ImpactSpec) -> Result<ImpactResult> {
    spec.validate()?;
    let theory = spec.theory();
    let dt = spec.dt.unwrap_or(theory.contact_time_s / 500.0);
    let r = spec.radius;
    let r2 = spec.target_radius();
    let (vn, vt) = spec.velocity_components();
    let v_app = spec.approach_speed();
    let model = ContactModel {
        damping: spec.damping,
        ..Default::default()
    }
    .with_options(spec.contact);
    model.check()?;
    let mut sim = Simulation::new(model, Vec3::ZERO);
    let mat = sim.add_material(spec.material.clone())?;
    // Start a few steps before contact so the approach is resolved from its first instant.
    let gap = 3.0 * v_app * dt;
    let striker;
    let mut struck = None;
    let target_mat = spec.target_material();
    let friction = match spec.target {
        Target::Plate => spec.material.friction,
        Target::Sphere => spec
            .pair
            .as_ref()
            .and_then(|p| p.friction)
            .unwrap_or((spec.material.friction * target_mat.friction).sqrt()),
    };
    match spec.target {
        Target::Plate => {
            let mut w = Wall::new("plate", Vec3::ZERO, Vec3::Z)?;
            w.material = spec.wall;
            sim.walls.add(w);
            striker = sim.add_sphere(Vec3::new(0.0, 0.0, r + gap), r, mat)?;
        }
        Target::Sphere => {
            let mut tm = target_mat.clone();
            if spec.target_fixed {
                tm.density *= FIXED_DENSITY_FACTOR;
            }
            let tmat = sim.add_material(tm)?;
            if let Some(p) = &spec.pair {
                sim.params.pairs = vec![crate::material::PairOverride {
                    materials: [mat, tmat],
                    ..p.clone()
                }];
            }
            struck = Some(sim.add_sphere(Vec3::ZERO, r2, tmat)?);
            // Start the striker back along x by what it travels before the first touch, so the
            // line of centres is along z when the spheres meet.
            let x0 = -vt * gap / v_app;
            striker = sim.add_sphere(Vec3::new(x0, 0.0, r + r2 + gap), r, mat)?;
        }
    }
    sim.particles.set_vel(striker, Vec3::new(vt, 0.0, -vn));
    sim.particles
        .set_omega(striker, Vec3::new(0.0, -spec.spin, 0.0));
    if let Some(k) = struck {
        sim.particles
            .set_vel(k, Vec3::new(0.0, 0.0, spec.target_speed));
        sim.particles
            .set_omega(k, Vec3::new(0.0, -spec.target_spin, 0.0));
    }
    sim.params.dt = dt;
    sim.params.skin = 0.1 * r.min(r2);
    // The protocol follows its spheres by slot: keep them where they are.
    sim.params.reorder = false;
    sim.set_threads(1)?;
    sim.invalidate();

    // Unit normal from the target towards the striker.
    let normal = |s: &Simulation| -> Vec3 {
        match struck {
            None => Vec3::Z,
            Some(k) => {
                let d = s.particles.pos(striker) - s.particles.pos(k);
                d * (1.0 / d.norm())
            }
        }
    };
    let overlap = |s: &Simulation| -> f64 {
        match struck {
            None => r - s.particles.pos(striker).z,
            Some(k) => r + r2 - (s.particles.pos(striker) - s.particles.pos(k)).norm(),
        }
    };
    // Normal and tangential magnitudes of the contact force.
    let forces = |s: &Simulation| -> (f64, f64) {
        let pl = s.pipeline();
        let mut f = Vec3::ZERO;
        for c in pl.pair_forces.iter().chain(pl.wall_forces.iter()) {
            f += c.force;
        }
        let n = normal(s);
        let f_n = f.dot(n);
        (f_n.abs(), (f - n * f_n).norm())
    };
    // Tangential slip speed of the contact points (striker relative to target).
    let slip = |s: &Simulation| -> f64 {
        let n = normal(s);
        let p = &s.particles;
        let (mut rel, lever) = (p.vel(striker), -n * r);
        rel += p.omega(striker).cross(lever);
        if let Some(k) = struck {
            rel -= p.vel(k) + p.omega(k).cross(n * r2);
        }
        (rel - n * rel.dot(n)).norm()
    };
    let max_steps = ((200.0 * theory.contact_time_s + 10.0 * gap / v_app) / dt).ceil() as u64 + 100;
    let mut prev = overlap(&sim);
    let (mut t_start, mut t_end) = (None, None);
    // The last three (time, overlap) and (time, force) samples, for parabolic peak refinement.
    let mut peak_o = (f64::NEG_INFINITY, [0.0f64; 3]);
    let mut peak_f = (f64::NEG_INFINITY, [0.0f64; 3]);
    let mut hist_o = [0.0f64; 3];
    let mut hist_f = [0.0f64; 3];
    let (mut max_ft, mut contact_steps, mut sliding_steps) = (0.0f64, 0u64, 0u64);
    let mut trace = Vec::new();
    while sim.steps < max_steps {
        let t_prev = sim.time;
        sim.step()?;
        let o = overlap(&sim);
        let (f, ft) = forces(&sim);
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
        if o > 0.0 {
            max_ft = max_ft.max(ft);
            contact_steps += 1;
            // The Coulomb limit is zero where the dashpot has pulled the total normal force
            // down to its clamp (0) while the spheres still overlap: a slipping contact is at
            // the limit there too.
            let at_limit = if friction > 0.0 && f > 0.0 {
                ft >= friction * f * (1.0 - 1e-9)
            } else {
                slip(&sim) > 0.0
            };
            if at_limit {
                sliding_steps += 1;
            }
            if spec.trace {
                trace.push(TracePoint {
                    t_s: sim.time - t_start.unwrap_or(sim.time),
                    overlap_m: o,
                    normal_force_n: f,
                    tangential_force_n: ft,
                });
            }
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
    let p = &sim.particles;
    let v1 = p.vel(striker);
    let w1 = -p.omega(striker).y;
    let (restitution, restitution_struck, u_rel, vn_rel, target_vt, target_w) = match struck {
        None => (v1.z / v_app, v1.z / v_app, v1.x + r * w1, v1.z, None, None),
        Some(k) => {
            let v2 = p.vel(k);
            let w2 = -p.omega(k).y;
            (
                (v1.z - v2.z) / v_app,
                (spec.target_speed - v2.z) / v_app,
                (v1.x + r * w1) - (v2.x - r2 * w2),
                v1.z - v2.z,
                Some(v2.x),
                Some(w2),
            )
        }
    };
    Ok(ImpactResult {
        material: spec.material.name.clone(),
        target: spec.target,
        speed_m_s: spec.speed,
        incident_angle_deg: spec.angle_deg,
        normal_speed_m_s: vn,
        tangential_speed_m_s: vt,
        spin_rad_s: spec.spin,
        friction,
        beta: spec
            .pair
            .as_ref()
            .and_then(|p| p.beta)
            .unwrap_or(spec.damping.beta()),
        restitution,
        normal_restitution: restitution,
        restitution_struck,
        tangential_restitution: (vt != 0.0).then(|| v1.x / vt),
        rebound_normal_velocity_m_s: v1.z,
        rebound_tangential_velocity_m_s: v1.x,
        rebound_spin_rad_s: w1,
        rebound_angle_deg: u_rel.atan2(vn_rel).to_degrees(),
        target_rebound_tangential_velocity_m_s: target_vt,
        target_rebound_spin_rad_s: target_w,
        contact_time_s: t1 - t0,
        max_overlap_m: parabolic_peak(peak_o.1),
        max_force_n: parabolic_peak(peak_f.1),
        max_tangential_force_n: max_ft,
        sliding_fraction: if contact_steps > 0 {
            sliding_steps as f64 / contact_steps as f64
        } else {
            0.0
        },
        dt_s: dt,
        steps: sim.steps,
        hertz: theory,
        dissipation: Dissipation {
            damping_j: sim.ledger.damping,
            friction_j: sim.ledger.friction,
            tangential_damping_j: sim.ledger.tangential_damping,
            rolling_j: sim.ledger.rolling,
            stiffening_j: sim.ledger.stiffening,
        },
        trace,
    })
}

/// The beta of `spec`'s damping model that gives the normal restitution `e` (0 < e <= 1) in a
/// normal impact of `spec`'s bodies at `spec`'s normal approach speed, found by bisection on
/// beta in [0, 1] (restitution falls as beta grows) until the restitution is within 1e-5 of
/// `e` or the bracket is narrower than 1e-9. Returns (beta, restitution at that beta). For
/// `e = 1` beta is 0. Refused for damping `none` unless `e = 1`, and when even beta = 1 does
/// not damp the impact down to `e`.
pub fn beta_for_restitution(spec: &ImpactSpec, e: f64) -> Result<(f64, f64)> {
    if !(e.is_finite() && e > 0.0 && e <= 1.0) {
        return Err(Error::param("restitution", e, "0 < e <= 1"));
    }
    if e == 1.0 {
        return Ok((0.0, 1.0));
    }
    if spec.damping == DampingModel::None {
        return Err(Error::param(
            "restitution",
            e,
            "1 with damping none (choose a damping model to get e < 1)",
        ));
    }
    let mut s = spec.head_on();
    s.trace = false;
    let mut restitution_at = |beta: f64| -> Result<f64> {
        s.damping.set_beta(beta)?;
        Ok(run_impact(&s)?.restitution)
    };
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let e_hi = restitution_at(hi)?;
    if e_hi > e {
        return Err(Error::param(
            "restitution",
            e,
            &format!("e >= {e_hi:.4}, the restitution of this damping model at beta = 1"),
        ));
    }
    let mut best = (hi, e_hi);
    while hi - lo > 1e-9 {
        let mid = 0.5 * (lo + hi);
        let e_mid = restitution_at(mid)?;
        if (e_mid - e).abs() < (best.1 - e).abs() {
            best = (mid, e_mid);
        }
        if (e_mid - e).abs() < 1e-5 {
            break;
        }
        if e_mid > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(best)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_weight_is_the_beta_function_value() {
        // int_0^1 (1 - x^p)^(1/2) dx = Gamma(1 + 1/p) Gamma(3/2) / Gamma(1/p + 3/2), p = 5/2:
        // 0.887264 * 0.886227 / 0.961766 = 0.817576.
        assert!((hertz_overlap_weight() - 0.817_576).abs() < 1e-5);
    }
}
