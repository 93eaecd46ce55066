//! `grainfall prepare`, `drop`, `run` and `demo`: the drop-test study from the command line.

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use grainfall::io::plot::{self, Plot, Series, Style};
use grainfall::io::sample::{write_atomic, Sample};
use grainfall::io::scenario::{paper, Scenario};
use grainfall::io::vtk::{write_vtp, PvdIndex};
use grainfall::observe::measure_height;
use grainfall::protocol::drop::{drop_test, DropResult, SeriesRow};
use grainfall::protocol::prepare::{prepare, PreparationReport};
use grainfall::protocol::{Monitor, PhaseReport, Progress};
use grainfall::Simulation;
use indicatif::{ProgressBar, ProgressStyle};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Where a scenario comes from: a file, or `paper:SA`, `paper:SS`, `paper:TA3b`, ...
pub fn load_scenario(spec: &str) -> Result<Scenario> {
    if let Some(name) = spec.strip_prefix("paper:") {
        return match name {
            "SA" => Ok(Scenario::from_str_named(
                paper::SA_TOML,
                "scenarios/paper/sa.toml",
            )?),
            "SS" => Ok(Scenario::from_str_named(
                paper::SS_TOML,
                "scenarios/paper/ss.toml",
            )?),
            _ => paper::test(name).map_err(|e| anyhow!(e)),
        };
    }
    Ok(Scenario::from_file(Path::new(spec))?)
}

/// The built-in demo: the paper's aluminium drop at a quarter of the size (1500 spheres, the
/// cross-section halved to 65 x 65 mm so the pile keeps its height), h0 = 225 mm, beta 0.002,
/// with a quicker preparation (50000 growth steps, preparation dashpot beta 0.5).
pub fn demo_scenario() -> Scenario {
    let mut sc = Scenario::from_str_named(paper::SA_TOML, "scenarios/paper/sa.toml")
        .expect("built-in scenario is valid");
    sc.name = "demo".into();
    sc.particles.count = 1500;
    sc.container.width_mm = 65.0;
    sc.container.depth_mm = 65.0;
    sc.drop.h0_mm = 225.0;
    sc.output.vtk_every_real_s = 0.05;
    // A quicker preparation (the drop's physics is the paper's): half the growth steps and a
    // stronger preparation dashpot, so the demo finishes in a few minutes on two cores.
    sc.preparation.growth_steps = 50_000;
    sc.physics.beta_preparation = 0.5;
    sc
}

/// Settings shared by the long commands.
#[derive(Args, Debug, Clone)]
pub struct Common {
    /// Worker threads (0: all cores). Results are identical for any number.
    #[arg(long)]
    threads: Option<usize>,
    /// Override the number of spheres (the cross-section is scaled to keep the pile height).
    #[arg(long)]
    particles: Option<usize>,
}

impl Common {
    fn apply(&self, sc: &mut Scenario) -> Result<()> {
        if let Some(t) = self.threads {
            sc.physics.threads = t;
        }
        if let Some(n) = self.particles {
            if n == 0 {
                bail!("--particles must be at least 1");
            }
            let f = (n as f64 / sc.particles.count as f64).sqrt();
            sc.particles.count = n;
            sc.container.width_mm *= f;
            sc.container.depth_mm *= f;
        }
        sc.validate().map_err(|(f, m)| anyhow!("{f}: {m}"))?;
        Ok(())
    }
}

/// `grainfall prepare`.
#[derive(Args, Debug)]
pub struct PrepareArgs {
    /// Scenario file, or paper:SA / paper:SS (default: from --material).
    scenario: Option<String>,
    /// The paper's sample of this material: aluminium (SA) or steel (SS).
    #[arg(long)]
    material: Option<String>,
    /// Sample file to write.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    common: Common,
}

/// `grainfall drop`.
#[derive(Args, Debug)]
pub struct DropArgs {
    /// Sample file from `grainfall prepare`.
    #[arg(long)]
    sample: PathBuf,
    /// Damping ratio of the drop (default: the sample's scenario).
    #[arg(long, allow_negative_numbers = true)]
    beta: Option<f64>,
    /// Drop height, mm (default: the sample's scenario).
    #[arg(long, allow_negative_numbers = true)]
    h0_mm: Option<f64>,
    /// Damping model (default: the sample's scenario).
    #[arg(long)]
    damping: Option<String>,
    /// Test name for the summary.
    #[arg(long)]
    name: Option<String>,
    /// Run folder to write.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (0: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// `grainfall run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Scenario file, or a paper test by name: paper:TA3b ... paper:TS5h.
    scenario: String,
    /// Run folder to write (default: runs/NAME).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    common: Common,
}

/// `grainfall demo`.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Run folder to write.
    #[arg(long, default_value = "runs/demo")]
    out: PathBuf,
    #[command(flatten)]
    common: Common,
}

/// Progress bar, phase log and run-folder writer.
struct RunMonitor {
    bar: ProgressBar,
    phase: String,
    out: Option<PathBuf>,
    series: Option<BufWriter<File>>,
    rows: Vec<SeriesRow>,
    pvd: PvdIndex,
    snapshots: u32,
    root_l: f64,
    error: Option<anyhow::Error>,
    /// Off a terminal the bar is silent; a status line goes to the log every 30 s instead.
    log_every: Option<std::time::Duration>,
    last_log: std::time::Instant,
    /// Simulated time of the drop's release (its "start" snapshot), s.
    t0: f64,
}

impl RunMonitor {
    fn new(out: Option<PathBuf>, root_l: f64) -> Result<RunMonitor> {
        let bar = ProgressBar::new(1);
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix:>20} [{bar:30}] {pos}/{len} steps, {per_sec}, ETA {eta} {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        let mut series = None;
        if let Some(dir) = &out {
            std::fs::create_dir_all(dir.join("vtk"))
                .with_context(|| format!("cannot create run folder {}", dir.display()))?;
            let path = dir.join("series.csv");
            let mut f = BufWriter::new(
                File::create(&path).with_context(|| format!("cannot create {}", path.display()))?,
            );
            writeln!(f, "{}", SeriesRow::HEADER)
                .with_context(|| format!("cannot write {}", path.display()))?;
            series = Some(f);
        }
        Ok(RunMonitor {
            bar,
            phase: String::new(),
            out,
            series,
            rows: Vec::new(),
            pvd: PvdIndex::default(),
            snapshots: 0,
            root_l,
            error: None,
            log_every: (!std::io::IsTerminal::is_terminal(&std::io::stderr()))
                .then(|| std::time::Duration::from_secs(30)),
            last_log: std::time::Instant::now(),
            t0: 0.0,
        })
    }

    fn keep(&mut self, r: Result<()>) {
        if let Err(e) = r {
            if self.error.is_none() {
                self.error = Some(e);
            }
        }
    }

    fn finish(mut self) -> Result<Vec<SeriesRow>> {
        self.bar.finish_and_clear();
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        if let Some(mut f) = self.series.take() {
            f.flush().context("cannot write series.csv")?;
        }
        if let Some(dir) = &self.out {
            self.pvd.write(&dir.join("vtk").join("particles.pvd"))?;
        }
        Ok(self.rows)
    }
}

impl Monitor for RunMonitor {
    fn progress(&mut self, p: &Progress, sim: &Simulation) {
        if p.phase != self.phase {
            self.phase = p.phase.to_string();
            self.bar.reset();
            self.bar.set_prefix(p.phase.to_string());
        }
        self.bar.set_length(p.max_steps);
        self.bar.set_position(p.steps);
        let rate = self.bar.per_sec();
        let msg = format!(
            "{rate:.0} steps/s, t = {:.3} s (real {:.4} s), ratio {:.3e}",
            sim.time,
            sim.time / self.root_l,
            p.ratio
        );
        if let Some(every) = self.log_every {
            if self.last_log.elapsed() >= every {
                self.last_log = std::time::Instant::now();
                eprintln!(
                    "  {}: {} of at most {} steps, {msg}",
                    p.phase, p.steps, p.max_steps
                );
            }
        }
        self.bar.set_message(msg);
    }

    fn phase_done(&mut self, r: &PhaseReport) {
        let stress = |s: Option<f64>| {
            s.map(|v| format!("{v:.3} kPa"))
                .unwrap_or_else(|| "-".into())
        };
        self.bar.suspend(|| {
            eprintln!(
                "phase {:<20} {:>8} steps {:>8.1} s wall  ratio {:.2e}{}  top {}  floor {} (weight {:.3} kPa)  packing {:.3}  coordination {:.2}",
                r.name,
                r.steps,
                r.wall_clock_s,
                r.ratio,
                if r.reached { "" } else { " (step limit hit)" },
                stress(r.top_stress_kpa),
                stress(r.floor_stress_kpa),
                r.weight_stress_kpa,
                r.packing_fraction,
                r.coordination
            )
        });
    }

    fn snapshot(&mut self, label: &str, sim: &Simulation) {
        let Some(dir) = self.out.clone() else { return };
        if label == "start" {
            self.t0 = sim.time;
        }
        let name = format!("particles_{:04}_{label}.vtp", self.snapshots);
        self.snapshots += 1;
        let r = write_vtp(&dir.join("vtk").join(&name), sim).map_err(|e| anyhow!("{e}"));
        // Times in the index are real-equivalent seconds since the release, as in series.csv.
        self.pvd.push((sim.time - self.t0) / self.root_l, name);
        self.keep(r);
        if label == "first_contact" {
            let r = write_vtp(&dir.join("vtk").join("first_contact.vtp"), sim)
                .map_err(|e| anyhow!("{e}"));
            self.keep(r);
            let mut s = String::from("id,x_m,y_m,z_m,radius_m\n");
            let p = &sim.particles;
            for i in 0..p.len() {
                s += &format!(
                    "{},{:.9e},{:.9e},{:.9e},{:.9e}\n",
                    p.id[i], p.pos[i].x, p.pos[i].y, p.pos[i].z, p.radius[i]
                );
            }
            let r = write_atomic(&dir.join("first_contact.csv"), s.as_bytes())
                .map_err(|e| anyhow!("{e}"));
            self.keep(r);
        }
    }

    fn series_row(&mut self, row: &SeriesRow) {
        self.rows.push(*row);
        if let Some(f) = self.series.as_mut() {
            let r = writeln!(f, "{}", row.csv()).context("cannot write series.csv");
            self.keep(r);
        }
    }
}

fn print_preparation(rep: &PreparationReport, sc: &Scenario) {
    let (p1, p2) = match sc.material.base.as_str() {
        "steel" => (0.625, 0.447),
        _ => (0.302, 0.215),
    };
    eprintln!(
        "prepared: top-wall stress phase 1 {:.3} kPa (paper {p1}), phase 2 {:.3} kPa (paper {p2}); floor {:.3} kPa vs weight {:.3} kPa; packing {:.3}; height {:.1} mm; {:.0} s",
        rep.top_stress_phase1_kpa, rep.top_stress_phase2_kpa, rep.floor_stress_kpa, rep.weight_stress_kpa, rep.packing_fraction, rep.height_mm, rep.wall_clock_s
    );
}

fn prepare_sample(sc: &Scenario) -> Result<Sample> {
    let mut mon = RunMonitor::new(None, sc.physics.mass_scaling.sqrt())?;
    let (sim, rep) = prepare(sc, &mut mon)?;
    mon.finish()?;
    print_preparation(&rep, sc);
    Ok(Sample {
        program_version: env!("CARGO_PKG_VERSION").to_string(),
        scenario: sc.clone(),
        preparation: rep,
        sim,
    })
}

/// Runs a drop from `sample` with scenario `sc`, writing the run folder `out`.
fn run_drop(sample: &Sample, sc: &Scenario, out: &Path) -> Result<DropResult> {
    let mut mon = RunMonitor::new(Some(out.to_path_buf()), sc.physics.mass_scaling.sqrt())?;
    let (sim, result) = drop_test(sample.sim.clone(), sc, &mut mon)?;
    let rows = mon.finish()?;
    let summary = serde_json::json!({
        "test": result.test,
        "material": result.material,
        "damping": result.damping,
        "beta": result.beta,
        "h0_mm": result.h0_mm,
        "particles": result.particles,
        "h_f_mm": result.h_f_mm,
        "h_f_surface_mm": result.h_f_surface_mm,
        "packing_fraction": result.packing_fraction,
        "packing_fraction_interior": result.packing_fraction_interior,
        "steps": result.steps,
        "dt_s": result.dt_s,
        "dt_over_rayleigh": result.dt_over_rayleigh,
        "sim_time_s": result.sim_time_s,
        "real_time_s": result.real_time_s,
        "first_floor_contact_s": result.first_floor_contact_s,
        "first_floor_contact_real_s": result.first_floor_contact_real_s,
        "max_kinetic_j": result.max_kinetic_j,
        "potential_at_first_contact_j": result.potential_at_first_contact_j,
        "kinetic_at_first_contact_j": result.kinetic_at_first_contact_j,
        "final_ratio": result.final_ratio,
        "reached_target": result.reached_target,
        "hit_max_time": result.hit_max_time,
        "wall_clock_s": result.wall_clock_s,
        "preparation": sample.preparation,
        "grainfall_version": env!("CARGO_PKG_VERSION"),
    });
    write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    if sc.output.plots {
        draw_plots(&sim, sc, &rows, out)?;
    }
    eprintln!(
        "{}: h_f = {:.2} mm (surface rule {:.2} mm), packing {:.4} (interior {}), first floor contact at {} s real, {} steps, {:.0} s{}",
        result.test,
        result.h_f_mm,
        result.h_f_surface_mm,
        result.packing_fraction,
        result.packing_fraction_interior.map(|v| format!("{v:.4}")).unwrap_or_else(|| "-".into()),
        result.first_floor_contact_real_s.map(|v| format!("{v:.4}")).unwrap_or_else(|| "-".into()),
        result.steps,
        result.wall_clock_s,
        if result.hit_max_time { " (time limit hit before equilibrium)" } else { "" }
    );
    eprintln!(
        "wrote {}/ (summary.json, series.csv, vtk/particles.pvd, plots)",
        out.display()
    );
    Ok(result)
}

fn save_plot(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    style: Style,
    stem: &Path,
) -> Result<()> {
    let plot = Plot {
        title,
        x_label,
        y_label,
        series,
        style,
        ..Default::default()
    };
    plot::save(&plot, stem).map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

fn draw_plots(sim: &Simulation, sc: &Scenario, rows: &[SeriesRow], out: &Path) -> Result<()> {
    let col = |f: fn(&SeriesRow) -> f64, label: &str| Series {
        label: label.into(),
        points: rows.iter().map(|r| (r.t_real_s, f(r))).collect(),
    };
    let time = "real-equivalent time since release (s)";
    let energies = [
        col(|r| r.potential_j, "potential"),
        col(|r| r.kinetic_j, "kinetic"),
        col(|r| r.rotational_j, "rotational"),
        col(|r| r.total_j, "total"),
    ];
    save_plot(
        &format!("{}: energies", sc.name),
        time,
        "energy (J)",
        &energies,
        Style::Line,
        &out.join("energies"),
    )?;
    let coord = [
        col(|r| r.coordination, "sphere-sphere"),
        col(|r| r.wall_coordination, "sphere-wall"),
    ];
    save_plot(
        &format!("{}: coordination number", sc.name),
        time,
        "contacts per sphere",
        &coord,
        Style::Line,
        &out.join("coordination"),
    )?;
    let (w, d) = (sc.container.width_mm * 1e-3, sc.container.depth_mm * 1e-3);
    let hr = measure_height(
        sim,
        [0.0, w, 0.0, d],
        0.0,
        2.0 * sc.particles.radius_mm * 1e-3,
    );
    let top = Series {
        label: "top-layer spheres".into(),
        points: hr
            .top_layer
            .iter()
            .map(|t| (t.0 * 1e3, t.2 * 1e3))
            .collect(),
    };
    // The mean as a dense row of dots, so it reads as a line in a points plot.
    let mean = Series {
        label: format!("h_f = {:.1} mm", hr.h_f * 1e3),
        points: (0..=200)
            .map(|k| (k as f64 / 200.0 * w * 1e3, hr.h_f * 1e3))
            .collect(),
    };
    save_plot(
        &format!("{}: top layer (x, z)", sc.name),
        "x (mm)",
        "top of sphere above floor (mm)",
        &[top, mean],
        Style::Points,
        &out.join("profile"),
    )
}

/// `grainfall prepare`.
pub fn prepare_cmd(a: PrepareArgs) -> Result<()> {
    let spec = match (&a.scenario, &a.material) {
        (Some(s), None) => s.clone(),
        (None, Some(m)) => match m.as_str() {
            "aluminium" | "aluminum" => "paper:SA".to_string(),
            "steel" => "paper:SS".to_string(),
            other => bail!("--material {other}: unknown material (allowed: aluminium, steel)"),
        },
        (None, None) => "paper:SA".to_string(),
        (Some(_), Some(_)) => bail!("give a scenario or --material, not both"),
    };
    let mut sc = load_scenario(&spec)?;
    a.common.apply(&mut sc)?;
    let sample = prepare_sample(&sc)?;
    sample.save(&a.out)?;
    eprintln!("wrote sample {}", a.out.display());
    Ok(())
}

/// `grainfall drop`.
pub fn drop_cmd(a: DropArgs) -> Result<()> {
    let sample = Sample::load(&a.sample)?;
    let mut sc = sample.scenario.clone();
    if let Some(b) = a.beta {
        sc.physics.beta = b;
    }
    if let Some(h) = a.h0_mm {
        sc.drop.h0_mm = h;
    }
    if let Some(d) = a.damping {
        sc.physics.damping = d;
    }
    if let Some(t) = a.threads {
        sc.physics.threads = t;
    }
    sc.name = a
        .name
        .unwrap_or_else(|| format!("{}-beta{}-h{}", sc.name, sc.physics.beta, sc.drop.h0_mm));
    sc.validate().map_err(|(f, m)| anyhow!("{f}: {m}"))?;
    run_drop(&sample, &sc, &a.out)?;
    Ok(())
}

/// `grainfall run`.
pub fn run_cmd(a: RunArgs) -> Result<()> {
    let mut sc = load_scenario(&a.scenario)?;
    a.common.apply(&mut sc)?;
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(&sc.name));
    let sample = prepare_sample(&sc)?;
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    sample.save(&out.join("sample.sample"))?;
    run_drop(&sample, &sc, &out)?;
    Ok(())
}

/// `grainfall demo`.
pub fn demo_cmd(a: DemoArgs) -> Result<()> {
    let mut sc = demo_scenario();
    a.common.apply(&mut sc)?;
    eprintln!(
        "demo: {} aluminium spheres in a {} x {} mm prism, dropped from {} mm with the paper's damping (beta {})",
        sc.particles.count, sc.container.width_mm, sc.container.depth_mm, sc.drop.h0_mm, sc.physics.beta
    );
    let started = std::time::Instant::now();
    let sample = prepare_sample(&sc)?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create {}", a.out.display()))?;
    run_drop(&sample, &sc, &a.out)?;
    eprintln!("demo done in {:.0} s: open {}/vtk/particles.pvd in ParaView, see {}/summary.json and the PNG plots", started.elapsed().as_secs_f64(), a.out.display(), a.out.display());
    Ok(())
}
