//! `grainfall import` and `grainfall export`: packings from and to other codes (CSV, LAMMPS).

use anyhow::{anyhow, bail, Result};
use clap::Args;
use grainfall::io::packing::{
    export_text, read_packing, sample_from_packing, ImportSettings, MaterialChoice, PackingFormat,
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
    /// Its format: csv (id,x,y,z,radius[,type][,material][,vx,vy,vz] with a header, m),
    /// lammps-data (atom_style sphere, units si) or lammps-dump (dump custom: id, x y z,
    /// radius or diameter, optionally type; the last frame).
    #[arg(long)]
    format: String,
    /// Sphere material: NAME for every sphere (aluminium or steel, the paper's mass-scaled
    /// presets, or a [[materials]] name of --scenario; default: the scenario's, or aluminium),
    /// or TYPE=NAME,... by the file's type (e.g. 1=glass,2=steel).
    #[arg(long)]
    material: Option<String>,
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
    let materials = match &a.material {
        Some(m) => Some(m.parse::<MaterialChoice>().map_err(|e| match e {
            grainfall::Error::Param { allowed, .. } => {
                anyhow!("--material {m}: not a material (allowed: {allowed})")
            }
            e => anyhow!("{e}"),
        })?),
        // The paper's aluminium, as before named materials existed; a scenario with its own
        // materials keeps them.
        None if sc.materials.is_empty() && sc.particles.material.is_none() => {
            Some(MaterialChoice::One("aluminium".into()))
        }
        None => None,
    };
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
        materials,
        scenario_source: a.scenario.as_ref().map(|p| p.display().to_string()),
    };
    let (sample, shift) = sample_from_packing(&packing, &settings)?;
    sample.save(&a.out)?;
    let mats = &sample.sim.materials;
    let used: Vec<&str> = (0..mats.len())
        .filter(|&k| {
            sample
                .sim
                .particles
                .material
                .iter()
                .any(|&m| m as usize == k)
        })
        .map(|k| mats[k].name.as_str())
        .collect();
    let c = &sample.scenario.container;
    eprintln!(
        "imported {} spheres ({}) from {} into a {} x {} x {} mm prism{}: packing fraction {:.4}, height {:.2} mm; wrote {}",
        sample.sim.particles.len(),
        used.join(", "),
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
    let format = match a.format.as_str() {
        "csv" => PackingFormat::Csv,
        "lammps-data" => PackingFormat::LammpsData,
        other => bail!("--format {other}: unknown export format (allowed: csv, lammps-data)"),
    };
    let sample = Sample::load(&a.sample)?;
    let (text, id_shift) = export_text(&sample, format)?;
    write_atomic(Path::new(&a.out), text.as_bytes())?;
    eprintln!(
        "wrote {} spheres of {} to {}{}",
        sample.sim.particles.len(),
        a.sample.display(),
        a.out.display(),
        if id_shift == 0 {
            String::new()
        } else {
            format!(" (ids plus {id_shift}: LAMMPS atom ids start at 1)")
        }
    );
    Ok(())
}
