//! `grainfall calibrate --params ...`: several parameters at once, with a posterior, by rounds
//! of a sequential design, each round a sweep into one folder (so the sweep's own resume
//! serves a killed calibration).

use anyhow::{anyhow, bail, Context, Result};
use grainfall::analysis::posterior::{
    read_targets, runs_from_sweep, sequential, Observable, Posterior, Prior, Run, SeqState,
    SequentialOptions, Target, PARAMETERS,
};
use grainfall::analysis::refine::Plan;
use grainfall::io::plot::{self, BoxMark, Plot, Series, Style};
use grainfall::io::results::read_results;
use grainfall::io::sweep::SweepFile;
use std::path::Path;

/// `DIR/calibration-state.json`: what the calibration was started with and its rounds, kept
/// after every change (the same command continues it).
#[derive(serde::Serialize, serde::Deserialize)]
struct State {
    /// The sweep file it started from.
    sweep: String,
    /// The priors, in posterior.json's parameter order.
    priors: Vec<Prior>,
    /// The measurements.
    targets: Vec<Target>,
    /// Budget of drops.
    budget: usize,
    /// The design and its rounds.
    design: SeqState,
    /// The last posterior's notes (ridges, unconstrained parameters, surrogate errors).
    #[serde(default)]
    notes: Vec<String>,
    /// The last posterior's surrogate checks against held-back simulations.
    #[serde(default)]
    surrogates: Vec<grainfall::analysis::posterior::SurrogateCheck>,
}

/// Parses --params and --prior into priors in [`PARAMETERS`] order, checked against the
/// sweep's samples (rolling friction needs a rolling resistance model).
fn priors_of(params: &[String], specs: &[String]) -> Result<Vec<Prior>> {
    let mut given: Vec<Prior> = Vec::new();
    for s in specs {
        let p = Prior::parse(s)?;
        if given.iter().any(|g| g.name == p.name) {
            bail!("--prior {s}: {} has a prior already", p.name);
        }
        given.push(p);
    }
    let mut priors = Vec::new();
    for name in params {
        let name = name.trim();
        if !PARAMETERS.contains(&name) {
            bail!(
                "--params: '{name}' is not a parameter of the contact model (allowed: {})",
                PARAMETERS.join(", ")
            );
        }
        if params.iter().filter(|p| p.trim() == name).count() > 1 {
            bail!("--params: {name} is listed twice");
        }
    }
    for name in PARAMETERS {
        if !params.iter().any(|p| p.trim() == name) {
            if given.iter().any(|g| g.name == name) {
                bail!("--prior {name}=...: {name} is not in --params");
            }
            continue;
        }
        let p = given.iter().find(|g| g.name == name).ok_or_else(|| {
            anyhow!(
                "--params {name}: no --prior for it (e.g. {})",
                match name {
                    "beta" => "--prior beta=log:0.0005:0.01",
                    "friction" => "--prior friction=0.1:0.5",
                    _ => "--prior rolling_friction=0:0.2",
                }
            )
        })?;
        priors.push(p.clone());
    }
    Ok(priors)
}

/// `grainfall calibrate --params`.
pub fn posterior_cmd(
    params: &[String],
    prior_specs: &[String],
    sweep: &Path,
    measured: &Path,
    budget: Option<usize>,
    out: Option<&Path>,
    jobs: Option<usize>,
) -> Result<()> {
    let Some(out) = out else {
        bail!("--params needs --out: the folder of the calibration (its rounds' sweep, posterior.json and figures)");
    };
    let priors = priors_of(params, prior_specs)?;
    let targets = read_targets(measured)?;
    let base = SweepFile::from_file(sweep)?;
    let parent = match sweep.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let dir = std::path::absolute(parent)
        .with_context(|| format!("cannot locate {}", sweep.display()))?;
    // Every check before any drop runs.
    let named = |n: &str| priors.iter().position(|p| p.name == n);
    if named("rolling_friction").is_some() {
        for s in &base.samples {
            let sc = super::study::load_scenario(&super::sweep::resolve(&dir, &s.scenario))?;
            if sc.physics.rolling == "none" {
                bail!(
                    "--params rolling_friction: sample {} ({}) has physics.rolling = \"none\", so the rolling friction does nothing (allowed: a scenario with rolling = \"constant-torque\" or \"sds\")",
                    s.name,
                    s.scenario
                );
            }
        }
    }
    for t in &targets {
        if !base.h0_mm.iter().any(|h| (h - t.h0_mm).abs() < 1e-9) {
            bail!(
                "{}: {} is measured at h0 = {} mm, which the sweep {} does not drop from (its h0_mm: {:?})",
                measured.display(),
                t.observable.name(),
                t.h0_mm,
                sweep.display(),
                base.h0_mm
            );
        }
    }
    let replicates = (0..base.samples.len())
        .map(|k| base.seeds_of(k).map_or(1, <[u64]>::len))
        .max()
        .unwrap_or(1);
    let per_point = base.samples.len() * replicates * base.h0_mm.len();
    let budget = budget.unwrap_or(40 * per_point);
    let opts = SequentialOptions::for_parameters(priors.len(), budget, per_point);
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let state_path = out.join("calibration-state.json");
    let mut state = if state_path.is_file() {
        let text = std::fs::read_to_string(&state_path)
            .with_context(|| format!("cannot read {}", state_path.display()))?;
        let st: State = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a calibration state", state_path.display()))?;
        if st.priors != priors || st.targets != targets {
            bail!(
                "{} holds a calibration with other parameters, priors or measurements; use a new --out folder",
                out.display()
            );
        }
        eprintln!(
            "continuing the calibration in {} after {} round(s), {} design point(s)",
            out.display(),
            st.design.rounds.len(),
            st.design.points.len()
        );
        st
    } else {
        State {
            sweep: sweep.display().to_string(),
            priors: priors.clone(),
            targets: targets.clone(),
            budget,
            design: SeqState::default(),
            notes: Vec::new(),
            surrogates: Vec::new(),
        }
    };
    state.budget = budget;
    let planned = out.join("design-sweep.toml");
    let folder = out.join("sweep");
    let exe = std::env::current_exe().context("cannot find the grainfall executable")?;
    // The fixed values where a parameter is not calibrated: the sweep's first beta, and the
    // scenario's friction (the sweep's when it gives one value).
    let fixed_beta = base.betas[0];
    let sweep_of = |points: &[Vec<f64>]| -> Result<SweepFile> {
        let col = |n: &str| named(n).map(|i| points.iter().map(|p| p[i]).collect::<Vec<f64>>());
        let plan = Plan {
            betas: col("beta").unwrap_or_else(|| vec![fixed_beta; points.len()]),
            replicates,
        };
        let mut sw = base.clone();
        sw.betas = vec![fixed_beta];
        sw.frictions = base.frictions.as_ref().map(|f| vec![f[0]]);
        sw.rolling_frictions = base.rolling_frictions.as_ref().map(|f| vec![f[0]]);
        let mut sw = super::calibrate::planned_sweep(
            &sw,
            &dir,
            &Plan {
                betas: vec![fixed_beta],
                replicates,
            },
        )?;
        sw.betas = plan.betas;
        let n = points.len();
        let fill = |given: Option<Vec<f64>>, old: &Option<Vec<f64>>| -> Option<Vec<f64>> {
            given.or_else(|| old.as_ref().map(|f| vec![f[0]; n]))
        };
        sw.frictions = fill(col("friction"), &sw.frictions);
        sw.rolling_frictions = fill(col("rolling_friction"), &sw.rolling_frictions);
        if n > 1
            && sw.frictions.is_none()
            && sw.rolling_frictions.is_none()
            && named("beta").is_none()
        {
            bail!("nothing to calibrate");
        }
        sw.validate()
            .map_err(|e| anyhow!("the design's sweep: {}: {}", e.field, e.message))?;
        Ok(sw)
    };
    let save_state = |st: &State| -> Result<()> {
        let text = serde_json::to_string_pretty(st)?;
        grainfall::io::write_atomically(&state_path, |w| w.write_all(text.as_bytes()))?;
        Ok(())
    };
    let other = |e: anyhow::Error| grainfall::Error::Other(format!("{e:#}"));
    let mut simulate = |points: &[Vec<f64>]| -> grainfall::Result<Vec<Run>> {
        let sw = sweep_of(points).map_err(other)?;
        let text = toml::to_string(&sw)
            .map_err(|e| grainfall::Error::Other(format!("cannot write the sweep: {e}")))?;
        grainfall::io::write_atomically(&planned, |w| w.write_all(text.as_bytes()))?;
        eprintln!(
            "round: {} design point(s), {} drops in all",
            points.len(),
            sw.cases().len()
        );
        let mut cmd = std::process::Command::new(&exe);
        cmd.arg("sweep").arg(&planned).arg("--out").arg(&folder);
        if let Some(j) = jobs {
            cmd.arg("--jobs").arg(j.to_string());
        }
        let status = cmd
            .status()
            .map_err(|e| grainfall::Error::Other(format!("cannot run the sweep: {e}")))?;
        if !status.success() {
            return Err(grainfall::Error::Other(format!(
                "the sweep {} into {} failed ({status}); run the same command again to continue",
                planned.display(),
                folder.display()
            )));
        }
        let rows = read_results(&folder.join("results.csv"))?;
        runs_from_sweep(&priors, &sw, &rows)
    };
    let mut design = std::mem::take(&mut state.design);
    let fixed = State {
        design: SeqState::default(),
        ..state
    };
    let mut save = |d: &SeqState| -> grainfall::Result<()> {
        let st = State {
            sweep: fixed.sweep.clone(),
            priors: fixed.priors.clone(),
            targets: fixed.targets.clone(),
            budget: fixed.budget,
            design: d.clone(),
            notes: Vec::new(),
            surrogates: Vec::new(),
        };
        save_state(&st).map_err(other)
    };
    let started = std::time::Instant::now();
    let (post, converged) = sequential(
        &priors,
        &targets,
        opts,
        &mut design,
        &mut simulate,
        &mut save,
    )?;
    let drops = post.drops;
    let st = State {
        design,
        notes: post.notes.clone(),
        surrogates: post.surrogates.clone(),
        ..fixed
    };
    save_state(&st)?;
    write_outputs(&post, drops, converged, out)?;
    for r in &st.design.rounds {
        eprintln!(
            "  after {} drops: {}{}",
            r.drops,
            priors
                .iter()
                .zip(r.mean.iter().zip(&r.sd))
                .map(|(p, (m, s))| format!("{} {m:.5} ± {s:.5}", p.name))
                .collect::<Vec<_>>()
                .join(", "),
            r.stopped
                .as_deref()
                .map(|s| format!("; {s}"))
                .unwrap_or_default()
        );
    }
    for (p, m) in priors.iter().zip(&post.marginals) {
        println!(
            "{}: mean {:.5}, sd {:.5}, 68% {:.5} … {:.5}, 95% {:.5} … {:.5}",
            p.name, m.mean, m.sd, m.ci68[0], m.ci68[1], m.ci95[0], m.ci95[1]
        );
    }
    for n in &post.notes {
        println!("note: {n}");
    }
    println!(
        "{drops} drops, {}converged; wrote {}/posterior.json, corner.png/.svg and the fits (this run {:.0} s)",
        if converged { "" } else { "not " },
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// posterior.json, the corner plot and a fit plot per observable into `out`.
pub fn write_outputs(post: &Posterior, drops: usize, converged: bool, out: &Path) -> Result<()> {
    let file = post.file(drops, converged);
    let path = out.join("posterior.json");
    grainfall::io::write_atomically(&path, |w| {
        w.write_all(serde_json::to_string_pretty(&file)?.as_bytes())
    })?;
    plot::save_corner(post, &out.join("corner")).map_err(|e| anyhow!("{e}"))?;
    let mut kinds: Vec<(Observable, String)> = Vec::new();
    for f in &post.fits {
        let k = (f.target.observable, f.target.material.clone());
        if !kinds.contains(&k) {
            kinds.push(k);
        }
    }
    for (obs, material) in kinds {
        let fits: Vec<_> = post
            .fits
            .iter()
            .filter(|f| f.target.observable == obs && f.target.material == material)
            .collect();
        let boxes: Vec<BoxMark> = fits
            .iter()
            .map(|f| BoxMark {
                x: f.target.h0_mm,
                y: f.target.value,
                y_low: f.target.value - f.target.sd,
                y_high: f.target.value + f.target.sd,
            })
            .collect();
        let at = |s: f64| -> Vec<(f64, f64)> {
            fits.iter()
                .map(|f| (f.target.h0_mm, f.at_mean + s * f.band_sd))
                .collect()
        };
        let series = [
            Series {
                label: "surrogate at the posterior mean".into(),
                points: at(0.0),
            },
            Series {
                label: "+ 1 SD (scatter between packings and model error)".into(),
                points: at(1.0),
            },
            Series {
                label: "− 1 SD".into(),
                points: at(-1.0),
            },
            Series {
                label: "design points (simulated means)".into(),
                points: fits
                    .iter()
                    .flat_map(|f| f.points.iter().map(|p| (f.target.h0_mm, p.1)))
                    .collect(),
            },
        ];
        let title = format!("{material}: {} measured and fitted", obs.name());
        let p = Plot {
            title: &title,
            x_label: "drop height h0 (mm)",
            y_label: obs.name(),
            series: &series,
            styles: &[Style::LinePoints, Style::Line, Style::Line, Style::Points],
            boxes: &boxes,
            boxes_label: "measured ± SD",
            ..Default::default()
        };
        plot::save(&p, &out.join(format!("fit_{}_{material}", obs.name())))
            .map_err(|e| anyhow!("{e}"))?;
    }
    eprintln!("wrote {}", path.display());
    Ok(())
}
