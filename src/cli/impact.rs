//! `grainfall impact`.

use anyhow::{anyhow, bail, Result};
use clap::Args;
use grainfall::contact::DampingModel;
use grainfall::protocol::impact::{
    beta_for_restitution, run_impact, ImpactResult, ImpactSpec, Target,
};
use grainfall::walls::WallMaterial;
use grainfall::Material;
use serde::Serialize;

/// Arguments of `grainfall impact`.
#[derive(Args, Debug)]
pub struct ImpactArgs {
    /// Sphere material: aluminium or steel (the paper's, mass-scaled densities); the options
    /// below override its properties.
    #[arg(long, default_value = "aluminium")]
    material: String,
    /// What the sphere hits: plate or sphere.
    #[arg(long, default_value = "plate")]
    target: String,
    /// Impact speed, m/s: the magnitude of the incident velocity (normal and tangential).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    speed: f64,
    /// Incidence angle measured from the surface normal, degrees (0 = normal impact, < 90).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    angle_deg: f64,
    /// Initial spin of the striker about the axis normal to the plane of incidence, rad/s.
    /// Sign: positive spin moves the striker's contact point forward (along the tangential
    /// incident velocity), i.e. backspin; the contact point then slides at Vt + R W.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    spin_rad_s: f64,
    /// Damping ratio beta (default 0.002; exclusive with --restitution).
    #[arg(long, allow_negative_numbers = true, conflicts_with = "restitution")]
    beta: Option<f64>,
    /// Normal restitution wanted (0 < e <= 1), instead of --beta: grainfall finds the beta of
    /// the damping model that gives it by bisection on normal impacts of these bodies at this
    /// normal speed (to 1e-5 in e) and reports that beta.
    #[arg(long, allow_negative_numbers = true)]
    restitution: Option<f64>,
    /// Damping model: paper, paper-no-rotation, tsuji, tsuji-particle-mass, none.
    #[arg(long, default_value = "paper")]
    damping: String,
    /// Wall material for plate impacts: same (the sphere's) or rigid.
    #[arg(long, default_value = "same")]
    wall: String,
    /// Sphere radius, mm.
    #[arg(long, default_value_t = 4.0, allow_negative_numbers = true)]
    radius_mm: f64,
    /// Time step, s (default: 1/500 of the Hertz contact time).
    #[arg(long, allow_negative_numbers = true)]
    dt_s: Option<f64>,
    /// Override the material's shear modulus, Pa (exclusive with --youngs-modulus-pa).
    #[arg(
        long,
        allow_negative_numbers = true,
        conflicts_with = "youngs_modulus_pa"
    )]
    shear_modulus_pa: Option<f64>,
    /// Override the material's Young's modulus, Pa (G = E / (2 (1 + nu)) with the Poisson's
    /// ratio in effect).
    #[arg(long, allow_negative_numbers = true)]
    youngs_modulus_pa: Option<f64>,
    /// Override the material's Poisson's ratio.
    #[arg(long, allow_negative_numbers = true)]
    poisson: Option<f64>,
    /// Override the material's density, kg/m^3.
    #[arg(long, allow_negative_numbers = true)]
    density: Option<f64>,
    /// Override the sliding friction coefficient (>= 0).
    #[arg(long, allow_negative_numbers = true)]
    friction: Option<f64>,
    /// Sphere targets: the target's radius, mm (default: the striker's).
    #[arg(long, allow_negative_numbers = true)]
    target_radius_mm: Option<f64>,
    /// Sphere targets: the target's density, kg/m^3 (default: the striker's).
    #[arg(long, allow_negative_numbers = true)]
    target_density: Option<f64>,
    /// Sphere targets: the target's speed towards the striker, m/s (default 0).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    target_speed: f64,
    /// Sphere targets: the target's initial spin, rad/s, about the same axis with the same
    /// sign as --spin-rad-s (opposite values: counter-spinning spheres whose contact points
    /// move together).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    target_spin_rad_s: f64,
    /// Sphere targets: hold the target fixed.
    #[arg(long)]
    target_fixed: bool,
    #[command(flatten)]
    contact: super::contact::ContactArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// The JSON of `grainfall impact`: the protocol's result and the restitution asked for.
#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    result: &'a ImpactResult,
    /// The normal restitution given with --restitution (null with --beta).
    restitution_requested: Option<f64>,
}

fn positive(name: &str, v: Option<f64>) -> Result<()> {
    if let Some(x) = v {
        if !(x.is_finite() && x > 0.0) {
            bail!("--{name} {x}: out of range (allowed: > 0)");
        }
    }
    Ok(())
}

/// Builds the impact of `grainfall impact`'s options, finding beta when asked.
fn spec_of(a: &ImpactArgs) -> Result<ImpactSpec> {
    let Some(base) = Material::by_name(&a.material) else {
        bail!(
            "--material {}: unknown material (allowed: aluminium, steel)",
            a.material
        );
    };
    positive("youngs-modulus-pa", a.youngs_modulus_pa)?;
    positive("radius-mm", Some(a.radius_mm))?;
    positive("target-radius-mm", a.target_radius_mm)?;
    positive("target-density", a.target_density)?;
    let nu = a.poisson.unwrap_or(base.poisson);
    let shear = match a.youngs_modulus_pa {
        Some(e) => Some(e / (2.0 * (1.0 + nu))),
        None => a.shear_modulus_pa,
    };
    let overridden = shear.is_some() || a.poisson.is_some() || a.density.is_some();
    let mut material = base
        .with_overrides(shear, a.poisson, a.density, a.friction)
        .map_err(|e| anyhow!("--{e}"))?;
    material = material
        .with_rolling_friction(a.contact.rolling_friction)
        .map_err(|e| anyhow!("--{e}"))?;
    if overridden {
        material.name = format!("custom (from {})", material.name);
    }
    let target: Target = a.target.parse().map_err(|e| anyhow!("--{e}"))?;
    let wall = match a.wall.as_str() {
        "same" => WallMaterial::SameAsParticle,
        "rigid" => WallMaterial::Rigid,
        other => bail!("--wall {other}: unknown wall material (allowed: same, rigid)"),
    };
    let damping = DampingModel::from_name(&a.damping, a.beta.unwrap_or(0.002))
        .map_err(|e| anyhow!("--{e}"))?;
    let mut spec = ImpactSpec::new(material, target, a.speed, 0.0)?;
    spec.angle_deg = a.angle_deg;
    spec.spin = a.spin_rad_s;
    spec.radius = a.radius_mm * 1e-3;
    spec.damping = damping;
    spec.contact = a
        .contact
        .options(spec.contact)
        .map_err(|e| anyhow!("--{e}"))?;
    grainfall::ContactModel {
        damping,
        ..Default::default()
    }
    .with_options(spec.contact)
    .check()
    .map_err(|e| anyhow!("--{e}"))?;
    spec.wall = wall;
    spec.dt = a.dt_s;
    if let Some(d) = a.target_density {
        let mut tm = spec.material.clone();
        tm.density = d;
        spec.target_material = Some(tm);
    }
    spec.target_radius = a.target_radius_mm.map(|r| r * 1e-3);
    spec.target_speed = a.target_speed;
    spec.target_spin = a.target_spin_rad_s;
    spec.target_fixed = a.target_fixed;
    // Check the whole description before a bisection runs many impacts of it.
    spec.clone().checked().map_err(|e| anyhow!("--{e}"))?;
    if let Some(e) = a.restitution {
        let (beta, _) = beta_for_restitution(&spec, e).map_err(|err| anyhow!("--{err}"))?;
        spec.damping.set_beta(beta)?;
    }
    Ok(spec)
}

/// Runs `grainfall impact`.
pub fn run(a: ImpactArgs) -> Result<()> {
    let spec = spec_of(&a)?;
    let r = run_impact(&spec).map_err(|e| anyhow!("{e}"))?;
    if a.json {
        let out = Output {
            result: &r,
            restitution_requested: a.restitution,
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "{} sphere on {:?} at {} m/s, {} deg from the normal, spin {} rad/s, {} damping beta {}",
        r.material, r.target, r.speed_m_s, r.incident_angle_deg, r.spin_rad_s, a.damping, r.beta
    );
    println!("  restitution        {:.6}", r.restitution);
    if spec.target == Target::Sphere {
        println!("  struck/striker     {:.6}", r.restitution_struck);
    }
    if r.tangential_speed_m_s != 0.0 || r.spin_rad_s != 0.0 || spec.target_spin != 0.0 {
        match r.tangential_restitution {
            Some(et) => println!("  tangential restit. {et:.6}"),
            None => println!("  tangential restit. - (no incident tangential velocity)"),
        }
        println!(
            "  rebound spin       {:.6e} rad/s, rebound angle {:.4} deg, sliding {:.1}% of the contact",
            r.rebound_spin_rad_s,
            r.rebound_angle_deg,
            100.0 * r.sliding_fraction
        );
    }
    println!(
        "  contact time       {:.6e} s   (Hertz {:.6e} s)",
        r.contact_time_s, r.hertz.contact_time_s
    );
    println!(
        "  peak overlap       {:.6e} m   (Hertz {:.6e} m)",
        r.max_overlap_m, r.hertz.max_overlap_m
    );
    println!(
        "  peak force         {:.6e} N   (Hertz {:.6e} N)",
        r.max_force_n, r.hertz.max_force_n
    );
    let d = &r.dissipation;
    println!(
        "  dissipated         damping {:.4e} J, friction {:.4e} J, tangential dashpot {:.4e} J, rolling {:.4e} J",
        d.damping_j, d.friction_j, d.tangential_damping_j, d.rolling_j
    );
    println!("  dt {:.3e} s, {} steps", r.dt_s, r.steps);
    Ok(())
}
