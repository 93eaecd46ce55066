//! `grainfall import` and `grainfall export`: packings from and to other codes (CSV, LAMMPS).

use anyhow::{anyhow, bail, Result};
use clap::Args;
use grainfall::io::packing::{
    packing_of, read_packing, sample_from_packing, write_csv, write_lammps_data, ImportSettings,
    PackingFormat,
};
use grainfall::io::sample::{write_atomic, Sample};
use grainfall::io::scenario::Scenario;
use grainfall::math::fmt_decimals;
use grainfall::Vec3;
use std::path::{Path, PathBuf};

/// Arguments of `grainfall import`.
#[derive(Args, Debug)]
pub struct ImportArgs {
    /// The packing file.
    file: PathBuf,
    /// Its format: csv (id,x,y,z,radius[,vx,vy,vz] with a header, m), lammps-data
    /// (atom_style sphere, units si) or lammps-dump (dump custom: id, x y z, radius or
    /// diameter; the last frame).
    #[arg(long)]
    format: String,
    /// Sphere material: aluminium or steel (the paper's, mass-scaled like the study: use
    /// --scenario for other physics).
    #[arg(long, default_value = "aluminium")]
    material: String,
    /// Wall material: same (the spheres') or rigid.
    #[arg(long, default_value = "same")]
    wall: String,
    /// The container prism [0, W] x [0, D] x [0, H] as W,D,H in mm (default: the LAMMPS box,
    /// or for CSV the spheres' bounding box, moved to the origin).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    container_mm: Option<Vec<f64>>,
    /// A scenario file whose physics and drop settings the sample takes (default: the paper's
    /// aluminium study); its particle and container sections are replaced by the packing's.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// The sample's name (default: the file's stem).
    #[arg(long)]
    name: Option<String>,
    /// Sample file to write.
    #[arg(long)]
    out: PathBuf,
}

/// Arguments of `grainfall export`.
#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The sample file.
    sample: PathBuf,
    /// Output format: csv or lammps-data.
    #[arg(long)]
    format: String,
    /// File to write.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `grainfall import`.
pub fn import_cmd(a: ImportArgs) -> Result<()> {
    let format: PackingFormat = a.format.parse().map_err(|e| anyhow!("--{e}"))?;
    let mut sc = match &a.scenario {
        Some(p) => Scenario::from_file(p)?,
        None => Scenario::default(),
    };
    if grainfall::Material::by_name(&a.material).is_none() {
        bail!(
            "--material {}: unknown material (allowed: aluminium, steel)",
            a.material
        );
    }
    if a.material != sc.material.base {
        sc.material.base = a.material.clone();
    }
    if !matches!(a.wall.as_str(), "same" | "rigid") {
        bail!(
            "--wall {}: unknown wall material (allowed: same, rigid)",
            a.wall
        );
    }
    sc.container.wall = a.wall.clone();
    sc.name = a.name.clone().unwrap_or_else(|| {
        a.file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "imported".into())
    });
    let container = match &a.container_mm {
        None => None,
        Some(v) => {
            if v.len() != 3 || !v.iter().all(|x| x.is_finite() && *x > 0.0) {
                bail!(
                    "--container-mm {}: out of range (allowed: three sizes W,D,H > 0 mm)",
                    v.iter()
                        .map(|x| x.to_string())
                        .collect::<Vec<_>>()
                        .join(",")
                );
            }
            Some(Vec3::new(v[0], v[1], v[2]) * 1e-3)
        }
    };
    let packing = read_packing(&a.file, format)?;
    let settings = ImportSettings {
        scenario: sc,
        container,
        source: a.file.display().to_string(),
    };
    let (sample, shift) = sample_from_packing(&packing, &settings)?;
    sample.save(&a.out)?;
    let c = &sample.scenario.container;
    eprintln!(
        "imported {} spheres from {} into a {} x {} x {} mm prism{}: packing fraction {:.4}, height {:.2} mm; wrote {}",
        sample.sim.particles.len(),
        a.file.display(),
        // to the micrometre: the mm values come from metres and carry their rounding
        fmt_decimals(c.width_mm, 3),
        fmt_decimals(c.depth_mm, 3),
        fmt_decimals(c.height_mm, 3),
        if shift == Vec3::ZERO {
            String::new()
        } else {
            format!(" (moved by {:.3} mm)", shift * 1e3)
        },
        sample.preparation.packing_fraction,
        sample.preparation.height_mm,
        a.out.display()
    );
    Ok(())
}

/// Runs `grainfall export`.
pub fn export_cmd(a: ExportArgs) -> Result<()> {
    let sample = Sample::load(&a.sample)?;
    let packing = packing_of(&sample.sim);
    let text = match a.format.as_str() {
        "csv" => write_csv(&packing),
        "lammps-data" => {
            let c = &sample.scenario.container;
            let hi = Vec3::new(c.width_mm, c.depth_mm, c.height_mm) * 1e-3;
            let density = sample.sim.materials.first().map_or(0.0, |m| m.density);
            write_lammps_data(&packing, Vec3::ZERO, hi, density, &sample.scenario.name)
        }
        other => bail!("--format {other}: unknown export format (allowed: csv, lammps-data)"),
    };
    write_atomic(Path::new(&a.out), text.as_bytes())?;
    eprintln!(
        "wrote {} spheres of {} to {}",
        packing.spheres.len(),
        a.sample.display(),
        a.out.display()
    );
    Ok(())
}
