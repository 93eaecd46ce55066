//! `grainfall restitution`: the coefficient of restitution against beta (spec section 6, the
//! paper's Fig. 8), for every reading of the damping model (spec section 3).

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use grainfall::contact::damping::{MassProportional, StiffnessSource};
use grainfall::contact::DampingModel;
use grainfall::io::plot::{self, Plot, Series, Style};
use grainfall::io::table;
use grainfall::material::PairProps;
use grainfall::protocol::impact::{run_impact, ImpactResult, ImpactSpec, Target};
use grainfall::Material;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The readings of the damping model compared by `--damping all`.
const READINGS: [&str; 5] = [
    "paper",
    "paper-fixed-k",
    "paper-no-rotation",
    "tsuji",
    "tsuji-particle-mass",
];

/// Gravity of the paper's mass-scaled study, m/s² (for the static reference stiffness).
const SCALED_GRAVITY: f64 = 9.81e-3;

/// `grainfall restitution`.
#[derive(Args, Debug)]
pub struct RestitutionArgs {
    /// aluminium, steel or all.
    #[arg(long, default_value = "all")]
    material: String,
    /// plate, sphere or all.
    #[arg(long, default_value = "all")]
    target: String,
    /// Comma-separated damping ratios.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.0005,0.001,0.002,0.003,0.005,0.01,0.02,0.05,0.1",
        allow_negative_numbers = true
    )]
    betas: Vec<f64>,
    /// Impact speed, m/s (the drops hit the floor at 0.02 … 0.2 m/s).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    speed: f64,
    /// Damping reading: paper, paper-fixed-k, paper-no-rotation, tsuji, tsuji-particle-mass,
    /// or all.
    #[arg(long, default_value = "paper")]
    damping: String,
    /// Output folder (restitution.csv and plots).
    #[arg(long)]
    out: PathBuf,
}

/// The reference stiffness of reading (a), N/m: the Hertz tangent stiffness of the sphere
/// resting on a plate of its own material under its own (mass-scaled) weight. A per-material
/// constant, as in codes that freeze k.
pub fn static_reference_stiffness(m: &Material, radius: f64) -> f64 {
    let e = PairProps::between(m, m).e_star;
    let mass = grainfall::material::sphere_mass(m.density, radius);
    let f = mass * SCALED_GRAVITY;
    let delta = (3.0 * f / (4.0 * e * radius.sqrt())).powf(2.0 / 3.0);
    2.0 * e * (radius * delta).sqrt()
}

fn model(reading: &str, beta: f64, m: &Material, radius: f64) -> Result<DampingModel> {
    if reading == "paper-fixed-k" {
        let mut d = MassProportional::new(beta).map_err(|e| anyhow!("--{e}"))?;
        d.stiffness = StiffnessSource::Fixed(static_reference_stiffness(m, radius));
        return Ok(DampingModel::Paper(d));
    }
    DampingModel::from_name(reading, beta).map_err(|e| anyhow!("--{e}"))
}

struct Row {
    reading: String,
    r: ImpactResult,
}

/// A row of `restitution.csv` (numbers as `{}` prints them).
#[derive(Serialize, Deserialize)]
struct CsvLine {
    /// The reading of the damping model.
    damping: String,
    material: String,
    /// `plate` or `sphere`.
    target: String,
    #[serde(with = "table::display")]
    beta: f64,
    #[serde(with = "table::display")]
    speed_m_s: f64,
    #[serde(with = "table::display")]
    restitution: f64,
    #[serde(with = "table::display")]
    restitution_struck: f64,
    #[serde(with = "table::display")]
    contact_time_s: f64,
}

/// Runs `grainfall restitution`.
pub fn restitution_cmd(a: RestitutionArgs) -> Result<()> {
    let materials: Vec<Material> = match a.material.as_str() {
        "all" => vec![Material::paper_aluminium(), Material::paper_steel()],
        m => vec![Material::by_name(m).ok_or_else(|| {
            anyhow!("--material {m}: unknown material (allowed: aluminium, steel, all)")
        })?],
    };
    let targets: Vec<Target> = match a.target.as_str() {
        "all" => vec![Target::Plate, Target::Sphere],
        t => vec![t.parse().map_err(|e| anyhow!("--{e}"))?],
    };
    let readings: Vec<String> = match a.damping.as_str() {
        "all" => READINGS.iter().map(|s| s.to_string()).collect(),
        d if READINGS.contains(&d) => vec![d.to_string()],
        d => bail!(
            "--damping {d}: unknown reading (allowed: {}, all)",
            READINGS.join(", ")
        ),
    };
    if a.betas.is_empty() {
        bail!("--betas: give at least one value");
    }
    if !(a.speed.is_finite() && a.speed > 0.0) {
        bail!("--speed {}: out of range (allowed: > 0 m/s)", a.speed);
    }
    let mut betas = a.betas.clone();
    for &b in &betas {
        if !(b.is_finite() && (0.0..=1.0).contains(&b)) {
            bail!("--betas: {b} is out of range (allowed: 0 <= beta <= 1)");
        }
    }
    betas.sort_by(f64::total_cmp);
    betas.dedup();
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create {}", a.out.display()))?;
    let radius = 0.004;
    let mut rows = Vec::new();
    for reading in &readings {
        for m in &materials {
            for &t in &targets {
                for &b in &betas {
                    let mut spec = ImpactSpec::new(m.clone(), t, a.speed, b)?;
                    spec.damping = model(reading, b, m, radius)?;
                    let r = run_impact(&spec)
                        .map_err(|e| anyhow!("{reading} {} {t:?} beta {b}: {e}", m.name))?;
                    rows.push(Row {
                        reading: reading.clone(),
                        r,
                    });
                }
            }
        }
    }
    let lines: Vec<CsvLine> = rows
        .iter()
        .map(|w| CsvLine {
            damping: w.reading.clone(),
            material: w.r.material.clone(),
            target: match w.r.target {
                Target::Plate => "plate",
                Target::Sphere => "sphere",
            }
            .into(),
            beta: w.r.beta,
            speed_m_s: w.r.speed_m_s,
            restitution: w.r.restitution,
            restitution_struck: w.r.restitution_struck,
            contact_time_s: w.r.contact_time_s,
        })
        .collect();
    let path = a.out.join("restitution.csv");
    grainfall::io::write_atomically(&path, |w| table::write(w, &lines))?;

    let find = |reading: &str, mat: &str, t: Target, b: f64| {
        rows.iter()
            .find(|w| {
                w.reading == reading && w.r.material == mat && w.r.target == t && w.r.beta == b
            })
            .map(|w| &w.r)
    };
    let x_log = betas.iter().all(|&b| b > 0.0) && betas.len() > 1;
    for reading in &readings {
        let mut e_series = Vec::new();
        let mut ratio_series = Vec::new();
        for m in &materials {
            for &t in &targets {
                e_series.push(Series {
                    label: format!(
                        "{} on {}",
                        m.name,
                        if t == Target::Plate {
                            "plate"
                        } else {
                            "sphere"
                        }
                    ),
                    points: betas
                        .iter()
                        .filter_map(|&b| find(reading, &m.name, t, b).map(|r| (b, r.restitution)))
                        .collect(),
                });
            }
            if targets.len() == 2 {
                let ratio = |struck: bool| -> Vec<(f64, f64)> {
                    betas
                        .iter()
                        .filter_map(|&b| {
                            let p = find(reading, &m.name, Target::Plate, b)?;
                            let s = find(reading, &m.name, Target::Sphere, b)?;
                            let es = if struck {
                                s.restitution_struck
                            } else {
                                s.restitution
                            };
                            Some((b, es / p.restitution))
                        })
                        .collect()
                };
                ratio_series.push(Series {
                    label: format!("{}: relative normal velocity", m.name),
                    points: ratio(false),
                });
                ratio_series.push(Series {
                    label: format!("{}: struck over striker speed", m.name),
                    points: ratio(true),
                });
            }
        }
        let title = format!(
            "restitution against beta, {reading} damping, {} m/s (Fig. 8)",
            a.speed
        );
        plot::save(
            &Plot {
                title: &title,
                x_label: "damping ratio beta",
                y_label: "coefficient of restitution e",
                series: &e_series,
                style: Style::LinePoints,
                x_log,
                ..Default::default()
            },
            &a.out.join(format!("restitution_{reading}")),
        )
        .map_err(|e| anyhow!("{e}"))?;
        if !ratio_series.is_empty() {
            let title = format!("e sphere-sphere / e sphere-plate, {reading} (paper: about 0.81)");
            plot::save(
                &Plot {
                    title: &title,
                    x_label: "damping ratio beta",
                    y_label: "e sphere-sphere / e sphere-plate",
                    series: &ratio_series,
                    style: Style::LinePoints,
                    x_log,
                    ..Default::default()
                },
                &a.out.join(format!("restitution_ratio_{reading}")),
            )
            .map_err(|e| anyhow!("{e}"))?;
        }
        // The paper's Fig. 8 trends, checked for this reading.
        println!("{reading}:");
        for m in &materials {
            for &t in &targets {
                let e: Vec<f64> = betas
                    .iter()
                    .filter_map(|&b| find(reading, &m.name, t, b).map(|r| r.restitution))
                    .collect();
                let falls = e.windows(2).all(|w| w[1] < w[0]);
                println!(
                    "  {:<9} {:<6} e = {} … {}  falls with beta: {}",
                    m.name,
                    if t == Target::Plate {
                        "plate"
                    } else {
                        "sphere"
                    },
                    e.first().map(|v| format!("{v:.4}")).unwrap_or_default(),
                    e.last().map(|v| format!("{v:.4}")).unwrap_or_default(),
                    if falls { "yes" } else { "no" }
                );
            }
            if targets.len() == 2 {
                let b = *betas.last().unwrap();
                if let (Some(p), Some(s)) = (
                    find(reading, &m.name, Target::Plate, b),
                    find(reading, &m.name, Target::Sphere, b),
                ) {
                    println!(
                        "  {:<9} at beta {b}: sphere/plate = {:.3} (relative velocity), {:.3} (struck/striker); paper: about 0.81",
                        m.name,
                        s.restitution / p.restitution,
                        s.restitution_struck / p.restitution
                    );
                }
            }
        }
        if materials.len() == 2 {
            for &t in &targets {
                let d: Vec<(f64, f64)> = betas
                    .iter()
                    .filter_map(|&b| {
                        Some((
                            b,
                            find(reading, "aluminium", t, b)?.restitution
                                - find(reading, "steel", t, b)?.restitution,
                        ))
                    })
                    .collect();
                let max = d.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
                let min = d.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
                println!(
                    "  e(aluminium) - e(steel) on {}: {min:+.2e} … {max:+.2e} (paper: aluminium above steel)",
                    if t == Target::Plate { "plate" } else { "sphere" }
                );
            }
        }
    }
    eprintln!("wrote {} and plots in {}", path.display(), a.out.display());
    Ok(())
}
