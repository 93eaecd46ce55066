//! `grainfall render`: pictures of a run folder's VTK snapshots (see `grainfall::io::render`).

use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use grainfall::io::render::{
    render_runs, ColorBy, Pick, RenderOptions, RenderOutputs, View, HEIGHT_PX_RANGE,
};
use std::path::PathBuf;

/// The view, as `--view` spells it.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum ViewArg {
    /// Along +y: x to the right, z up, gravity down (the paper's Fig. 9).
    Side,
    /// Down along -z: x to the right, y up.
    Top,
}

/// The colouring, as `--color` spells it.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum ColorArg {
    /// Speed, real-equivalent m/s, from 0 to the fastest sphere.
    Speed,
    /// Height of the centre above the floor, mm.
    Height,
    /// The sphere's material.
    Material,
    /// Contacts per sphere (spheres and walls).
    Contacts,
}

/// `grainfall render`.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// Run folder of `grainfall drop`, `run` or `demo` (or its vtk folder, or a .pvd file);
    /// several, to draw them side by side in one region and one colour range (e.g. the
    /// paper's Fig. 17 with `--first-contact`).
    #[arg(required = true, num_args = 1..)]
    run: Vec<PathBuf>,
    /// Folder for the frames (created): frame_000.png, frame_001.png, ... and frames.csv.
    #[arg(long)]
    out: PathBuf,
    /// The view.
    #[arg(long, value_enum, default_value = "side")]
    view: ViewArg,
    /// What the colour shows.
    #[arg(long, value_enum, default_value = "speed")]
    color: ColorArg,
    /// Draw the snapshots nearest these real-equivalent times since the release, s,
    /// comma-separated (default: every snapshot), e.g. 0,0.126,0.210.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    at_real_s: Option<Vec<f64>>,
    /// Draw each run's snapshot of the moment its first sphere reached the floor (the paper's
    /// Fig. 17), instead of `--at-real-s`.
    #[arg(long, conflicts_with = "at_real_s")]
    first_contact: bool,
    /// Also write the frames as an animated GIF here (a .gif file name).
    #[arg(long)]
    animation: Option<PathBuf>,
    /// Also draw all frames side by side in one PNG here, lettered (a), (b), ... with their
    /// times (as the paper's Fig. 9).
    #[arg(long)]
    montage: Option<PathBuf>,
    /// How long the animation shows each frame, ms.
    #[arg(long, default_value_t = 400)]
    frame_ms: u32,
    /// Height of each frame, pixels (200 to 8000; the width follows from the view).
    #[arg(long, default_value_t = 900)]
    height_px: u32,
    /// Colour range LOW,HIGH in the field's unit (m/s, mm, contacts; default: from the
    /// snapshots drawn, the same for every frame).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    range: Option<Vec<f64>>,
    /// Mass-scaling factor L of the run, for real-equivalent speeds (default: from the run's
    /// summary.json, or its snapshots' times).
    #[arg(long)]
    mass_scaling: Option<f64>,
    /// First line of each frame's label (default: the run's test name).
    #[arg(long)]
    title: Option<String>,
}

/// `grainfall render`.
pub fn render_cmd(a: RenderArgs) -> Result<()> {
    let (lo, hi) = HEIGHT_PX_RANGE;
    if !(lo..=hi).contains(&a.height_px) {
        bail!(
            "--height-px {}: out of range (allowed: {lo} to {hi} pixels)",
            a.height_px
        );
    }
    if !(1..=60_000).contains(&a.frame_ms) {
        bail!(
            "--frame-ms {}: out of range (allowed: 1 to 60000 ms)",
            a.frame_ms
        );
    }
    let range = match a.range.as_deref() {
        None => None,
        Some(&[l, h]) if l.is_finite() && h.is_finite() && l < h => Some((l, h)),
        Some(r) => bail!(
            "--range {r:?}: give two finite numbers LOW,HIGH with LOW < HIGH (in m/s, mm or contacts)"
        ),
    };
    let time_scale = match a.mass_scaling {
        None => None,
        Some(l) if l.is_finite() && l > 0.0 => Some(l.sqrt()),
        Some(l) => bail!("--mass-scaling {l}: out of range (allowed: L > 0, e.g. 1000)"),
    };
    if let Some(t) = a
        .at_real_s
        .iter()
        .flatten()
        .find(|t| !(t.is_finite() && **t >= 0.0))
    {
        bail!("--at-real-s: {t} is not a time (allowed: real-equivalent seconds since the release, >= 0)");
    }
    let opts = RenderOptions {
        view: match a.view {
            ViewArg::Side => View::Side,
            ViewArg::Top => View::Top,
        },
        color: match a.color {
            ColorArg::Speed => ColorBy::Speed,
            ColorArg::Height => ColorBy::Height,
            ColorArg::Material => ColorBy::Material,
            ColorArg::Contacts => ColorBy::Contacts,
        },
        height_px: a.height_px,
        range,
        title: a.title,
        time_scale,
    };
    let started = std::time::Instant::now();
    let outputs = RenderOutputs {
        dir: &a.out,
        animation: a.animation.as_deref(),
        montage: a.montage.as_deref(),
        frame_ms: a.frame_ms,
    };
    let runs: Vec<&std::path::Path> = a.run.iter().map(PathBuf::as_path).collect();
    let pick = if a.first_contact {
        Pick::FirstContact
    } else {
        Pick::Times(a.at_real_s.as_deref())
    };
    let report = render_runs(&runs, &opts, pick, &outputs)?;
    for f in &report.frames {
        // A snapshot far from the time asked (the drop ended before it, or no snapshot was
        // written near it) is said so.
        let asked = match f.requested_real_s {
            Some(t) if (t - f.t_real_s).abs() > 1e-3 => format!(
                " (asked {t} s: the nearest snapshot is {:.4} s away)",
                (t - f.t_real_s).abs()
            ),
            Some(t) => format!(" (asked {t} s)"),
            None => String::new(),
        };
        eprintln!(
            "{}: {} at t = {:.4} s real-equivalent{asked}",
            f.png.display(),
            f.snapshot
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            f.t_real_s
        );
    }
    let (w, h) = report.size;
    eprintln!(
        "rendered {} frame(s) of {w} x {h} px ({} view, colour {} from {:.4} to {:.4}{}) into {}{} in {:.1} s",
        report.frames.len(),
        opts.view.name(),
        opts.color.name(),
        report.range.0,
        report.range.1,
        match (opts.color, report.time_scale) {
            (ColorBy::Speed, None) => ", simulated m/s: no time scale found, give --mass-scaling",
            _ => "",
        },
        a.out.display(),
        [("animation", &a.animation), ("montage", &a.montage)]
            .iter()
            .filter_map(|(what, p)| p.as_ref().map(|p| format!(", {what} {}", p.display())))
            .collect::<String>(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
