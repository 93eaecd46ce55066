//! `grainfall sweep` and `grainfall collect`: many drops from samples prepared once.
//!
//! Each case runs as a child `grainfall drop` writing `cases/NAME.partial/`, renamed to
//! `cases/NAME/` when it has finished: a folder without `.partial` is a finished case, so a
//! re-run skips it, and an interrupted sweep loses at most the cases in flight. Cases of one
//! sweep may run on many machines into one shared folder (`--case`), as a job array does.

use super::study::load_scenario;
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use grainfall::io::results::{write_results, ResultRow};
use grainfall::io::sample::Sample;
use grainfall::io::scenario::Scenario;
use grainfall::io::sweep::{SweepCase, SweepFile};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// `grainfall sweep`.
#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Sweep file (see scenarios/sweeps/quick.toml).
    sweep: PathBuf,
    /// Sweep folder: samples/, cases/, logs/, results.csv.
    #[arg(long)]
    out: PathBuf,
    /// Cases run at once (default: the number of cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only this case, by name (TA3b) or 0-based index, e.g. from a job array.
    #[arg(long)]
    case: Option<String>,
    /// Worker threads per case (default: 1 when several cases run at once, else automatic).
    #[arg(long)]
    threads: Option<usize>,
    /// Wall-clock seconds between each case's checkpoints (default: the drop's, 600).
    #[arg(long, allow_negative_numbers = true)]
    checkpoint_every_s: Option<f64>,
}

/// `grainfall collect`.
#[derive(Args, Debug)]
pub struct CollectArgs {
    /// Sweep folder.
    dir: PathBuf,
}

/// Where a sample of the sweep lives and where it comes from.
struct SampleSource {
    name: String,
    scenario: Scenario,
    scenario_spec: String,
    file: PathBuf,
    /// Given by the sweep file (used as it is) rather than prepared by the sweep.
    given: bool,
}

fn resolve(base: &Path, spec: &str) -> String {
    if spec.starts_with("paper:") || Path::new(spec).is_absolute() {
        spec.to_string()
    } else {
        base.join(spec).display().to_string()
    }
}

/// Scenario of a sample, normalised for comparison (threads and name do not change results).
fn comparable(sc: &Scenario) -> Scenario {
    let mut s = sc.physics_only();
    s.name.clear();
    s
}

fn exe() -> Result<PathBuf> {
    std::env::current_exe().context("cannot find the grainfall executable to run cases")
}

/// Runs `cmd` with its output to `log`; Ok(()) when it exits with status 0.
fn run_logged(mut cmd: Command, log: &Path, what: &str) -> Result<()> {
    let f = std::fs::File::create(log)
        .with_context(|| format!("cannot create log {}", log.display()))?;
    let f2 = f.try_clone().context("cannot duplicate the log handle")?;
    let status = cmd
        .stdin(Stdio::null())
        .stdout(f)
        .stderr(f2)
        .status()
        .with_context(|| format!("cannot start {what}"))?;
    if status.success() {
        return Ok(());
    }
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let last: Vec<&str> = text.lines().rev().take(3).collect();
    let last: Vec<&str> = last.into_iter().rev().collect();
    bail!(
        "{what} failed ({status}); see {}: {}",
        log.display(),
        last.join(" | ")
    )
}

/// Makes sure the sample exists (preparing it if needed) and matches the sweep's scenario.
fn ensure_sample(s: &SampleSource, logs: &Path, threads: usize) -> Result<()> {
    if s.file.exists() {
        if !s.given {
            let sample = Sample::load(&s.file)?;
            if comparable(&sample.scenario) != comparable(&s.scenario) {
                bail!(
                    "sample {} was prepared from another scenario than {} (delete it to prepare it again)",
                    s.file.display(),
                    s.scenario_spec
                );
            }
        }
        return Ok(());
    }
    if s.given {
        bail!(
            "sample_file {} of sample {} does not exist",
            s.file.display(),
            s.name
        );
    }
    eprintln!("preparing sample {} from {} ...", s.name, s.scenario_spec);
    let started = Instant::now();
    let mut cmd = Command::new(exe()?);
    cmd.arg("prepare")
        .arg(&s.scenario_spec)
        .arg("--out")
        .arg(&s.file)
        .arg("--threads")
        .arg(threads.to_string());
    run_logged(
        cmd,
        &logs.join(format!("prepare-{}.log", s.name)),
        &format!("preparing sample {}", s.name),
    )?;
    eprintln!(
        "prepared sample {} in {:.0} s",
        s.name,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

fn case_dir(out: &Path, c: &SweepCase) -> PathBuf {
    out.join("cases").join(&c.name)
}

/// Whether the case has finished (its folder exists with a summary).
fn finished(out: &Path, c: &SweepCase) -> bool {
    case_dir(out, c).join("summary.json").is_file()
}

fn run_case(
    sw: &SweepFile,
    samples: &[SampleSource],
    out: &Path,
    c: &SweepCase,
    threads: usize,
    checkpoint_every_s: Option<f64>,
) -> Result<()> {
    let done = case_dir(out, c);
    let partial = out.join("cases").join(format!("{}.partial", c.name));
    // An interrupted case continues from its last checkpoint; anything else unfinished goes.
    let resume = partial.join("checkpoint.bin").is_file();
    let remove = |p: &Path| {
        std::fs::remove_dir_all(p)
            .with_context(|| format!("cannot remove the unfinished {}", p.display()))
    };
    if partial.exists() && !resume {
        remove(&partial)?;
    }
    let log = out.join("logs").join(format!("{}.log", c.name));
    let child = |resume: bool| {
        drop_child(
            sw,
            samples,
            c,
            threads,
            checkpoint_every_s,
            &partial,
            resume,
            &log,
        )
    };
    match child(resume) {
        Err(e) if resume => {
            eprintln!("  {}: resuming failed ({e:#}); starting it again", c.name);
            remove(&partial)?;
            child(false)?;
        }
        r => r?,
    }
    if done.exists() {
        std::fs::remove_dir_all(&done)
            .with_context(|| format!("cannot replace {}", done.display()))?;
    }
    std::fs::rename(&partial, &done)
        .with_context(|| format!("cannot rename {} to {}", partial.display(), done.display()))?;
    // The drop's last log line names the .partial folder it wrote: say where it is now.
    if let Ok(mut f) = std::fs::OpenOptions::new().append(true).open(&log) {
        let _ = std::io::Write::write_all(
            &mut f,
            format!("finished: renamed to {}/\n", done.display()).as_bytes(),
        );
    }
    Ok(())
}

/// Runs the child `grainfall drop` of case `c` into `partial` (continuing its checkpoint with
/// `resume`), its output to `log`.
#[allow(clippy::too_many_arguments)]
fn drop_child(
    sw: &SweepFile,
    samples: &[SampleSource],
    c: &SweepCase,
    threads: usize,
    checkpoint_every_s: Option<f64>,
    partial: &Path,
    resume: bool,
    log: &Path,
) -> Result<()> {
    let mut cmd = Command::new(exe()?);
    cmd.arg("drop")
        .arg("--sample")
        .arg(&samples[c.sample].file)
        .arg("--beta")
        .arg(format!("{}", c.beta))
        .arg("--h0-mm")
        .arg(format!("{}", c.h0_mm))
        .arg("--name")
        .arg(&c.name)
        .arg("--threads")
        .arg(threads.to_string())
        .arg("--out")
        .arg(partial);
    if let Some(d) = &sw.damping {
        cmd.arg("--damping").arg(d);
    }
    if resume {
        cmd.arg("--resume");
    }
    if let Some(s) = checkpoint_every_s {
        cmd.arg("--checkpoint-every-s").arg(format!("{s}"));
    }
    run_logged(cmd, log, &format!("case {}", c.name))
}

/// Reads the sweep file, records it in the folder (refusing a folder of another sweep).
fn open_sweep(path: &Path, out: &Path) -> Result<(SweepFile, Vec<SampleSource>)> {
    let sw = SweepFile::from_file(path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    for sub in ["samples", "cases", "logs"] {
        std::fs::create_dir_all(out.join(sub))
            .with_context(|| format!("cannot create {}", out.join(sub).display()))?;
    }
    let record = out.join("sweep.toml");
    let text = toml::to_string(&sw).context("cannot write the sweep file")?;
    if record.exists() {
        let old = SweepFile::from_file(&record)?;
        if old != sw {
            bail!(
                "{} holds another sweep ({}); use a new --out folder",
                out.display(),
                record.display()
            );
        }
    } else {
        grainfall::io::write_atomically(&record, |w| w.write_all(text.as_bytes()))?;
    }
    let mut samples = Vec::new();
    for s in &sw.samples {
        let spec = resolve(base, &s.scenario);
        let scenario = load_scenario(&spec).with_context(|| {
            format!("{}: samples.scenario of sample {}", path.display(), s.name)
        })?;
        let (file, given) = match &s.sample_file {
            Some(f) => (PathBuf::from(resolve(base, f)), true),
            None => (
                out.join("samples").join(format!("{}.sample", s.name)),
                false,
            ),
        };
        samples.push(SampleSource {
            name: s.name.clone(),
            scenario,
            scenario_spec: spec,
            file,
            given,
        });
    }
    Ok((sw, samples))
}

/// `grainfall sweep`.
pub fn sweep_cmd(a: SweepArgs) -> Result<()> {
    if let Some(s) = a.checkpoint_every_s {
        if !(s.is_finite() && s >= 0.0) {
            bail!("--checkpoint-every-s {s}: out of range (allowed: >= 0 s; 0: none by time)");
        }
    }
    let (sw, samples) = open_sweep(&a.sweep, &a.out)?;
    let all = sw.cases();
    let chosen: Vec<SweepCase> = match &a.case {
        Some(k) => vec![sw.case(k).map_err(|e| anyhow!("--case: {e}"))?],
        None => all.clone(),
    };
    let pending: Vec<SweepCase> = chosen
        .iter()
        .filter(|c| !finished(&a.out, c))
        .cloned()
        .collect();
    let cores = grainfall::team::available_cores();
    let jobs = match a.jobs {
        Some(0) => bail!("--jobs must be at least 1"),
        Some(j) => j,
        None => cores,
    }
    .min(pending.len().max(1));
    let threads = a.threads.unwrap_or(if jobs > 1 { 1 } else { 0 });
    eprintln!(
        "sweep {}: {} cases, {} finished already, {} to run, {jobs} at a time, {} thread(s) each",
        sw.name,
        chosen.len(),
        chosen.len() - pending.len(),
        pending.len(),
        if threads == 0 {
            "auto".to_string()
        } else {
            threads.to_string()
        }
    );
    // Samples first, those the pending cases need, several at once.
    let needed: Vec<&SampleSource> = samples
        .iter()
        .enumerate()
        .filter(|(k, _)| pending.iter().any(|c| c.sample == *k))
        .map(|(_, s)| s)
        .collect();
    let errors: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(needed.len()) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(s) = needed.get(k) else { break };
                let t = if needed.len() > 1 {
                    threads.max(1)
                } else {
                    threads
                };
                if let Err(e) = ensure_sample(s, &a.out.join("logs"), t) {
                    errors.lock().unwrap().push(format!("{e:#}"));
                }
            });
        }
    });
    let errs = errors.into_inner().unwrap_or_default();
    if !errs.is_empty() {
        bail!("{}", errs.join("\n"));
    }
    let started = Instant::now();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let failures: Mutex<Vec<String>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(c) = pending.get(k) else { break };
                eprintln!("  {} (beta {}, h0 {} mm) started", c.name, c.beta, c.h0_mm);
                let t0 = Instant::now();
                let r = run_case(&sw, &samples, &a.out, c, threads, a.checkpoint_every_s);
                let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                let per = started.elapsed().as_secs_f64() / n as f64;
                let left = pending.len() - n;
                match r {
                    Ok(()) => {
                        let h = read_row(&a.out, c)
                            .map(|r| format!("h_f {:.2} mm, {} steps", r.h_f_mm, r.steps))
                            .unwrap_or_else(|e| format!("{e:#}"));
                        eprintln!(
                            "  {} done in {:.0} s: {h} [{n}/{} done, about {:.0} s to go]",
                            c.name,
                            t0.elapsed().as_secs_f64(),
                            pending.len(),
                            per * left as f64
                        );
                    }
                    Err(e) => {
                        eprintln!("  {} FAILED: {e:#}", c.name);
                        failures.lock().unwrap().push(c.name.clone());
                    }
                }
            });
        }
    });
    let rows = collect(&a.out, Some(&sw))?;
    eprintln!(
        "wrote {} ({} rows) in {:.0} s",
        a.out.join("results.csv").display(),
        rows.len(),
        started.elapsed().as_secs_f64()
    );
    let failures = failures.into_inner().unwrap_or_default();
    if !failures.is_empty() {
        bail!(
            "{} case(s) failed: {} (their logs are in {}; run the sweep again to retry them)",
            failures.len(),
            failures.join(", "),
            a.out.join("logs").display()
        );
    }
    Ok(())
}

fn read_row(out: &Path, c: &SweepCase) -> Result<ResultRow> {
    read_summary(&case_dir(out, c).join("summary.json"))
}

fn read_summary(path: &Path) -> Result<ResultRow> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    Ok(ResultRow::from_summary(&v, &path.display().to_string())?)
}

/// Merges the finished cases of a sweep folder into `results.csv`, in the sweep's case order
/// (or by name without a recorded sweep file). Returns the rows.
pub fn collect(dir: &Path, sw: Option<&SweepFile>) -> Result<Vec<ResultRow>> {
    let cases = dir.join("cases");
    let mut names: Vec<String> = Vec::new();
    if cases.is_dir() {
        for e in
            std::fs::read_dir(&cases).with_context(|| format!("cannot read {}", cases.display()))?
        {
            let e = e.with_context(|| format!("cannot read {}", cases.display()))?;
            let name = e.file_name().to_string_lossy().to_string();
            if !name.ends_with(".partial") && e.path().join("summary.json").is_file() {
                names.push(name);
            }
        }
    }
    let order = |n: &String| -> (usize, String) {
        let pos = sw
            .and_then(|s| s.cases().iter().position(|c| &c.name == n))
            .unwrap_or(usize::MAX);
        (pos, n.clone())
    };
    names.sort_by_key(order);
    let mut rows = Vec::new();
    for n in &names {
        rows.push(read_summary(&cases.join(n).join("summary.json"))?);
    }
    write_results(&dir.join("results.csv"), &rows)?;
    Ok(rows)
}

/// `grainfall collect`.
pub fn collect_cmd(a: CollectArgs) -> Result<()> {
    if !a.dir.is_dir() {
        bail!("{}: no such sweep folder", a.dir.display());
    }
    let record = a.dir.join("sweep.toml");
    let sw = if record.is_file() {
        Some(SweepFile::from_file(&record)?)
    } else {
        None
    };
    let rows = collect(&a.dir, sw.as_ref())?;
    let total = sw.as_ref().map(|s| s.cases().len());
    println!(
        "{:<8} {:<10} {:>8} {:>8} {:>9} {:>10} {:>9} {:>8}",
        "test", "material", "beta", "h0_mm", "h_f_mm", "surface_mm", "packing", "steps"
    );
    for r in &rows {
        println!(
            "{:<8} {:<10} {:>8} {:>8} {:>9.2} {:>10.2} {:>9.4} {:>8}",
            r.test,
            r.material,
            r.beta,
            r.h0_mm,
            r.h_f_mm,
            r.h_f_surface_mm,
            r.packing_fraction,
            r.steps
        );
    }
    eprintln!(
        "wrote {}: {} finished case(s){}",
        a.dir.join("results.csv").display(),
        rows.len(),
        total.map(|t| format!(" of {t}")).unwrap_or_default()
    );
    Ok(())
}
