//! `grainfall calibrate`: the damping ratios that reproduce measured final heights.

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use grainfall::analysis::calibrate::{calibrate_with, Options, Verdict, DEFAULT_CONFIDENCE};
use grainfall::analysis::refine::{refine, Plan, RefineOptions, Round};
use grainfall::io::plot::{self, Plot, Series, Style};
use grainfall::io::results::{read_measured, read_results, Measured};
use grainfall::io::sweep::SweepFile;
use std::path::{Path, PathBuf};

/// `grainfall calibrate`.
#[derive(Args, Debug)]
pub struct CalibrateArgs {
    /// Measured final heights: CSV with the header material,h0_mm,h_f_mm,sd_mm (one row per
    /// drop height, or one per repeat with sd_mm empty).
    #[arg(long)]
    measured: PathBuf,
    /// results.csv of a sweep (from `grainfall sweep` or `grainfall collect`).
    #[arg(long, required_unless_present = "refine", conflicts_with = "refine")]
    results: Option<PathBuf>,
    /// Refine adaptively: run this sweep file, then add betas (log-spaced bisection where
    /// the misfit is lowest) and replicates (where the scatter decides) round by round, into
    /// --out (resumable: the same command continues an interrupted refinement).
    #[arg(long)]
    refine: Option<PathBuf>,
    /// With --refine: most drops in all (default: four times the sweep's).
    #[arg(long)]
    budget: Option<usize>,
    /// With --refine: stop when the interval, and the simulated betas around the best
    /// estimate, are within this factor on beta (> 1).
    #[arg(long, allow_negative_numbers = true, default_value_t = 1.2)]
    tolerance: f64,
    /// Folder for calibration.json and the misfit plots (default: calibration/ beside the
    /// results file); with --refine the refinement's folder (required): refine.json, the
    /// sweep in sweep/, its calibration in sweep/calibration/.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Confidence of the interval on beta (0 < c < 1; default 0.6827: chi² <= chi²_min + 1).
    #[arg(long, allow_negative_numbers = true, default_value_t = DEFAULT_CONFIDENCE)]
    confidence: f64,
    /// Calibrate several parameters at once with a posterior (needs --refine, --out and a
    /// --prior for each): comma-separated, of beta, friction, rolling_friction.
    #[arg(long, value_delimiter = ',', requires = "refine")]
    params: Option<Vec<String>>,
    /// With --params: the prior box of one parameter, NAME=LO:HI (uniform) or NAME=log:LO:HI
    /// (log-uniform, for a range over decades); once per parameter.
    #[arg(long, requires = "params")]
    prior: Vec<String>,
    /// With --params: drops run at a time by each round's sweep (its --jobs; default 1).
    #[arg(long, requires = "params")]
    jobs: Option<usize>,
}

/// Runs `grainfall calibrate`.
pub fn calibrate_cmd(a: CalibrateArgs) -> Result<()> {
    grainfall::analysis::calibrate::delta_chi2(a.confidence)
        .map_err(|e| anyhow!("--confidence: {e}"))?;
    if let Some(params) = &a.params {
        return super::posterior::posterior_cmd(
            params,
            &a.prior,
            a.refine.as_deref().expect("clap requires --refine"),
            &a.measured,
            a.budget,
            a.out.as_deref(),
            a.jobs,
        );
    }
    let measured = read_measured(&a.measured)?;
    if let Some(sweep) = &a.refine {
        return refine_cmd(&a, sweep, &measured);
    }
    let results_path = a.results.clone().expect("clap requires --results");
    let out = a.out.clone().unwrap_or_else(|| {
        results_path
            .parent()
            .map(|p| p.join("calibration"))
            .unwrap_or_else(|| PathBuf::from("calibration"))
    });
    write_calibration(&a, &results_path, &measured, &out, None)
}

/// The state of a refinement, kept in `OUT/refine.json` after every round.
#[derive(serde::Serialize, serde::Deserialize)]
struct RefineState {
    /// The sweep file it started from.
    sweep: String,
    /// What is simulated now.
    plan: Plan,
    /// The rounds so far.
    rounds: Vec<Round>,
}

/// The sweep of `plan`: `base` (paths made absolute) with the plan's betas, and with more
/// replicates the seeds of each sample extended by the next unused numbers.
pub(super) fn planned_sweep(base: &SweepFile, dir: &Path, plan: &Plan) -> Result<SweepFile> {
    let mut sw = base.clone();
    sw.betas = plan.betas.clone();
    let abs = |p: &str| super::sweep::resolve(dir, p);
    for k in 0..sw.samples.len() {
        let have: Vec<u64> = match base.seeds_of(k) {
            Some(l) => l.to_vec(),
            None => vec![
                super::study::load_scenario(&abs(&base.samples[k].scenario))?
                    .particles
                    .seed,
            ],
        };
        if plan.replicates > have.len() {
            let mut seeds = have.clone();
            let mut next = have.iter().copied().max().unwrap_or(0);
            while seeds.len() < plan.replicates {
                next += 1;
                if !seeds.contains(&next) {
                    seeds.push(next);
                }
            }
            sw.samples[k].seeds = Some(seeds);
        } else if base.samples[k].seeds.is_none() && base.seeds.is_some() {
            sw.samples[k].seeds = Some(have);
        }
        let s = &mut sw.samples[k];
        s.scenario = abs(&s.scenario);
        s.sample_file = s.sample_file.as_deref().map(abs);
    }
    if sw.samples.iter().all(|s| s.seeds.is_some()) {
        sw.seeds = None;
    }
    sw.validate()
        .map_err(|e| anyhow!("the refined sweep: {}: {}", e.field, e.message))?;
    Ok(sw)
}

/// `grainfall calibrate --refine`.
fn refine_cmd(a: &CalibrateArgs, sweep: &Path, measured: &[Measured]) -> Result<()> {
    let Some(out) = a.out.clone() else {
        bail!("--refine needs --out: the folder of the refinement (its sweep, rounds and calibration)");
    };
    let base = SweepFile::from_file(sweep)?;
    // The refined sweep file lives in --out: its scenario paths are made absolute.
    let parent = match sweep.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let dir = std::path::absolute(parent)
        .with_context(|| format!("cannot locate {}", sweep.display()))?;
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let state_path = out.join("refine.json");
    let mut state = if state_path.is_file() {
        let text = std::fs::read_to_string(&state_path)
            .with_context(|| format!("cannot read {}", state_path.display()))?;
        let st: RefineState = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a refinement state", state_path.display()))?;
        eprintln!(
            "continuing the refinement in {} after {} round(s): betas {:?}, {} replicate(s)",
            out.display(),
            st.rounds.len(),
            st.plan.betas,
            st.plan.replicates
        );
        st
    } else {
        let replicates = (0..base.samples.len())
            .map(|k| base.seeds_of(k).map_or(1, <[u64]>::len))
            .max()
            .unwrap_or(1);
        RefineState {
            sweep: sweep.display().to_string(),
            plan: Plan {
                betas: base.betas.clone(),
                replicates,
            },
            rounds: Vec::new(),
        }
    };
    let budget = a.budget.unwrap_or(4 * base.cases().len());
    let opts = RefineOptions {
        tolerance: a.tolerance,
        budget,
        confidence: a.confidence,
    };
    let save = |st: &RefineState| -> Result<()> {
        let text = serde_json::to_string_pretty(st)?;
        grainfall::io::write_atomically(&state_path, |w| w.write_all(text.as_bytes()))?;
        Ok(())
    };
    let planned = out.join("refined-sweep.toml");
    let folder = out.join("sweep");
    let exe = std::env::current_exe().context("cannot find the grainfall executable")?;
    let state = std::cell::RefCell::new(&mut state);
    let mut simulate = |plan: &Plan| -> grainfall::Result<Vec<grainfall::io::results::ResultRow>> {
        let other = |e: anyhow::Error| grainfall::Error::Other(format!("{e:#}"));
        let sw = planned_sweep(&base, &dir, plan).map_err(other)?;
        {
            let mut st = state.borrow_mut();
            st.plan = plan.clone();
            save(&st).map_err(other)?;
        }
        let text = toml::to_string(&sw)
            .map_err(|e| grainfall::Error::Other(format!("cannot write the sweep: {e}")))?;
        grainfall::io::write_atomically(&planned, |w| w.write_all(text.as_bytes()))?;
        let status = std::process::Command::new(&exe)
            .arg("sweep")
            .arg(&planned)
            .arg("--out")
            .arg(&folder)
            .status()
            .map_err(|e| grainfall::Error::Other(format!("cannot run the sweep: {e}")))?;
        if !status.success() {
            return Err(grainfall::Error::Other(format!(
                "the sweep {} into {} failed ({status}); run the same command again to continue",
                planned.display(),
                folder.display()
            )));
        }
        read_results(&folder.join("results.csv"))
    };
    let mut report = |r: &Round| {
        let k = {
            let st = state.borrow();
            st.rounds.len() + 1 - st.rounds.last().is_some_and(|l| l.plan == r.plan) as usize
        };
        eprintln!(
            "round {k}: {} drops, betas {:?}, {} replicate(s)",
            r.drops, r.plan.betas, r.plan.replicates
        );
        for m in &r.materials {
            eprintln!(
                "  {}: interval {:.5} … {:.5} (factor {:.3}), best {:.5}, {}",
                m.material,
                m.beta_low,
                m.beta_high,
                m.beta_high / m.beta_low,
                m.beta_best,
                m.verdict
            );
        }
        match &r.stopped {
            Some(why) => eprintln!("  stopped: {why}"),
            None => eprintln!(
                "  next: betas {:?} added{}",
                r.added_betas,
                if r.added_replicates > 0 {
                    ", one more replicate"
                } else {
                    ""
                }
            ),
        }
        let mut st = state.borrow_mut();
        // A resumed refinement repeats the last round's calibration: one record of it.
        if st.rounds.last().is_some_and(|l| l.plan == r.plan) {
            st.rounds.pop();
        }
        st.rounds.push(r.clone());
        let _ = save(&st);
    };
    let start = state.borrow().plan.clone();
    refine(start, measured, opts, &mut simulate, &mut report)?;
    let rounds = state.borrow().rounds.clone();
    write_calibration(
        a,
        &folder.join("results.csv"),
        measured,
        // Where `grainfall report OUT/sweep` finds it.
        &folder.join("calibration"),
        Some(&rounds),
    )
}

/// Calibrates `results_path` against `measured` and writes calibration.json (with the
/// refinement's rounds when given) and the misfit plots into `out`.
fn write_calibration(
    a: &CalibrateArgs,
    results_path: &Path,
    measured: &[Measured],
    out: &Path,
    rounds: Option<&[Round]>,
) -> Result<()> {
    let results = read_results(results_path)?;
    let cals = calibrate_with(
        &results,
        measured,
        Options {
            confidence: a.confidence,
        },
    )?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    for c in &cals {
        println!("{}", c.message);
        println!(
            "  {:>10} {:>10} {:>10} {:>12}",
            "beta", "runs", "chi2", "all within SD"
        );
        for ((b, x), n) in c.betas.iter().zip(&c.chi2).zip(&c.replicates) {
            println!(
                "  {:>10} {:>10} {:>10.3} {:>12}",
                b,
                n,
                x,
                if c.consistent_betas.contains(b) {
                    "yes"
                } else {
                    "no"
                }
            );
        }
        let curve = Series {
            label: "interpolated chi²".into(),
            points: c.curve.clone(),
        };
        let sim = Series {
            label: "simulated betas".into(),
            points: c
                .betas
                .iter()
                .copied()
                .zip(c.chi2.iter().copied())
                .collect(),
        };
        let title = format!(
            "{}: misfit against beta (best {:.4}, interval {:.4} … {:.4})",
            c.material, c.beta_best, c.beta_low, c.beta_high
        );
        let ylog = c.curve.iter().all(|p| p.1 > 0.0);
        let p = Plot {
            title: &title,
            x_label: "damping ratio beta",
            y_label: "chi² = sum ((h_f sim - h_f measured) / SD)²",
            series: &[curve, sim],
            style: Style::LinePoints,
            y_log: ylog,
            x_log: c.betas.len() > 1 && c.betas[0] > 0.0,
            ..Default::default()
        };
        plot::save(&p, &out.join(format!("misfit_{}", c.material))).map_err(|e| anyhow!("{e}"))?;
    }
    let json = serde_json::json!({
        "measured": a.measured.display().to_string(),
        "results": results_path.display().to_string(),
        "refinement": rounds,
        "materials": cals.iter().map(|c| serde_json::json!({
            "material": c.material,
            "beta_best": c.beta_best,
            "beta_low": c.beta_low,
            "beta_high": c.beta_high,
            "chi2_min": c.chi2_min,
            "confidence": c.confidence,
            "delta_chi2": c.delta_chi2,
            "sim_sd_mm": c.sim_sd_mm,
            "replicates": c.replicates,
            "consistent_betas": c.consistent_betas,
            "matching_range": c.matching_range,
            "verdict": c.verdict,
            "h0_mm": c.h0_mm,
            "betas": c.betas,
            "chi2": c.chi2,
            "message": c.message,
        })).collect::<Vec<_>>(),
    });
    let path = out.join("calibration.json");
    grainfall::io::write_atomically(&path, |w| {
        w.write_all(serde_json::to_string_pretty(&json)?.as_bytes())
    })?;
    eprintln!(
        "wrote {} and misfit plots in {}",
        path.display(),
        out.display()
    );
    if cals.iter().any(|c| c.verdict == Verdict::NoFit) {
        eprintln!(
            "note: for at least one material no simulated beta fits the measurements (see above)"
        );
    }
    Ok(())
}
