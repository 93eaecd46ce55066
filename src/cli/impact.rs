//! `grainfall impact`.

use anyhow::{bail, Result};
use clap::Args;
use grainfall::contact::DampingModel;
use grainfall::protocol::impact::{run_impact, ImpactSpec, Target};
use grainfall::walls::WallMaterial;
use grainfall::Material;

/// Arguments of `grainfall impact`.
#[derive(Args, Debug)]
pub struct ImpactArgs {
    /// Sphere material: aluminium or steel (the paper's, mass-scaled densities).
    #[arg(long, default_value = "aluminium")]
    material: String,
    /// What the sphere hits: plate or sphere.
    #[arg(long, default_value = "plate")]
    target: String,
    /// Impact speed, m/s.
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    speed: f64,
    /// Damping ratio beta.
    #[arg(long, default_value_t = 0.002, allow_negative_numbers = true)]
    beta: f64,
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
    /// Override the material's shear modulus, Pa.
    #[arg(long, allow_negative_numbers = true)]
    shear_modulus_pa: Option<f64>,
    /// Override the material's Poisson's ratio.
    #[arg(long, allow_negative_numbers = true)]
    poisson: Option<f64>,
    /// Override the material's density, kg/m^3.
    #[arg(long, allow_negative_numbers = true)]
    density: Option<f64>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs `grainfall impact`.
pub fn run(a: ImpactArgs) -> Result<()> {
    let Some(material) = Material::by_name(&a.material) else {
        bail!(
            "--material {}: unknown material (allowed: aluminium, steel)",
            a.material
        );
    };
    let material = material
        .with_overrides(a.shear_modulus_pa, a.poisson, a.density, None)
        .map_err(|e| anyhow::anyhow!("--material: {e}"))?;
    let target: Target = a.target.parse().map_err(|e| anyhow::anyhow!("--{e}"))?;
    let wall = match a.wall.as_str() {
        "same" => WallMaterial::SameAsParticle,
        "rigid" => WallMaterial::Rigid,
        other => bail!("--wall {other}: unknown wall material (allowed: same, rigid)"),
    };
    let damping =
        DampingModel::from_name(&a.damping, a.beta).map_err(|e| anyhow::anyhow!("--{e}"))?;
    let spec = ImpactSpec {
        material,
        target,
        speed: a.speed,
        radius: a.radius_mm * 1e-3,
        damping,
        wall,
        dt: a.dt_s,
    };
    let r = run_impact(&spec).map_err(|e| anyhow::anyhow!("{e}"))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "{} sphere on {:?} at {} m/s, {} damping beta {}",
            r.material, r.target, r.speed_m_s, a.damping, r.beta
        );
        println!("  restitution        {:.6}", r.restitution);
        if target == Target::Sphere {
            println!("  struck/striker     {:.6}", r.restitution_struck);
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
        println!("  dt {:.3e} s, {} steps", r.dt_s, r.steps);
    }
    Ok(())
}
