//! `grainfall sweep` and `grainfall collect`: many drops from samples prepared once.
//!
//! Each case runs as a child `grainfall drop` writing `cases/NAME.partial/`, renamed to
//! `cases/NAME/` when it has finished: a folder without `.partial` is a finished case, so a
//! re-run skips it, and an interrupted sweep loses at most the cases in flight. Cases of one
//! sweep may run on many machines into one shared folder (`--case`), as a job array does: a
//! missing sample is prepared by the task holding `samples/NAME.sample.lock` while the others
//! wait, and a case is run by the task holding its claim `cases/NAME.partial/claim.lock` (see
//! `grainfall::io::lock`: heartbeats, and a stale lock taken over and its work continued from
//! its checkpoint).

use super::study::load_scenario;
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use grainfall::io::lock::{self, Acquired, Event, LockGuard, LockTiming};
use grainfall::io::results::{summarize, write_results, write_summary, ResultRow};
use grainfall::io::sample::Sample;
use grainfall::io::scenario::Scenario;
use grainfall::io::sweep::{SweepCase, SweepFile};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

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
    /// Seconds after which a sample lock or case claim whose heartbeat has stopped is taken
    /// over (default: $GRAINFALL_LOCK_STALE_S, else 300).
    #[arg(long, allow_negative_numbers = true)]
    lock_stale_s: Option<f64>,
}

/// Fills in the friction and rolling friction of rows whose summary.json did not record them
/// (versions before they were): the sweep case's own where it sets one (`frictions`), else
/// that of another case of the same sample without one (they all drop at the sample
/// scenario's), so that runs of one point from before and after are still replicates.
fn fill_frictions(rows: &mut [ResultRow], sw: &SweepFile) {
    let cases: std::collections::HashMap<String, SweepCase> = sw
        .cases()
        .into_iter()
        .map(|c| (c.name.clone(), c))
        .collect();
    fill_level(rows, &cases, |r| &mut r.friction, |c| c.friction);
    fill_level(
        rows,
        &cases,
        |r| &mut r.rolling_friction,
        |c| c.rolling_friction,
    );
}

/// Fills the NaN `field` of each row: with `set`, the sweep case's own value, where it has
/// one; else with the recorded value of another case of the same sample that has none.
fn fill_level(
    rows: &mut [ResultRow],
    cases: &std::collections::HashMap<String, SweepCase>,
    field: fn(&mut ResultRow) -> &mut f64,
    set: fn(&SweepCase) -> Option<f64>,
) {
    let mut known: Vec<(usize, f64)> = Vec::new();
    for r in rows.iter_mut() {
        if let Some(c) = cases.get(&r.test) {
            let v = field(r);
            match set(c) {
                Some(x) if v.is_nan() => *v = x,
                None if !v.is_nan() => known.push((c.sample, *v)),
                _ => {}
            }
        }
    }
    for r in rows.iter_mut() {
        if let Some(c) = cases.get(&r.test) {
            let v = field(r);
            if let (true, Some(&(_, k))) = (v.is_nan(), known.iter().find(|k| k.0 == c.sample)) {
                *v = k;
            }
        }
    }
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
    /// Seed of the placement given to `grainfall prepare` (None: the scenario's own).
    seed: Option<u64>,
    scenario: Scenario,
    scenario_spec: String,
    file: PathBuf,
    /// Given by the sweep file (used as it is) rather than prepared by the sweep.
    given: bool,
}

/// A scenario or sample path of a sweep file, relative to the file's folder, as usable from
/// anywhere (paper: names as they are).
pub fn resolve(base: &Path, spec: &str) -> String {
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

/// How a child process ended.
#[derive(Debug, PartialEq)]
enum Ran {
    /// It exited with status 0.
    Done,
    /// It was stopped because the lock protecting its work was taken over.
    Lost,
    /// It was ended by a signal: by SIGINT or SIGTERM after writing its checkpoint (exit
    /// status 130 or 143), or killed. Its folder is kept as it is, to be continued.
    Interrupted,
}

/// Whether a child's exit status says a signal ended it (see [`Ran::Interrupted`]).
fn interrupted(status: &std::process::ExitStatus) -> bool {
    #[cfg(unix)]
    if std::os::unix::process::ExitStatusExt::signal(status).is_some() {
        return true;
    }
    matches!(status.code(), Some(130 | 143))
}

/// Makes the child die with this process (Linux): a task killed by the scheduler or with
/// SIGKILL takes its preparation or drop with it, so that the heartbeat's stopping and the
/// work's stopping go together and a task taking over never races an orphan.
fn die_with_parent(cmd: &mut Command) {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        let parent = std::process::id() as libc::pid_t;
        // SAFETY: between fork and exec only async-signal-safe calls (prctl, getppid, _exit).
        unsafe {
            cmd.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                if libc::getppid() != parent {
                    libc::_exit(1);
                }
                Ok(())
            });
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = cmd;
}

/// Runs `cmd` with its output appended to `log`; Ok(Ran::Done) when it exits with status 0,
/// Ok(Ran::Lost) when `lost` turned true first (the child is then killed), Ok(Ran::Interrupted)
/// when a signal ended it.
fn run_logged(mut cmd: Command, log: &Path, what: &str, lost: Option<&AtomicBool>) -> Result<Ran> {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)
        .with_context(|| format!("cannot open log {}", log.display()))?;
    writeln!(
        f,
        "--- {what}: host {}, pid {}, started at unix time {:.0} s ---",
        lock::host_name(),
        std::process::id(),
        lock::unix_now()
    )
    .with_context(|| format!("cannot write log {}", log.display()))?;
    let f2 = f.try_clone().context("cannot duplicate the log handle")?;
    die_with_parent(&mut cmd);
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(f)
        .stderr(f2)
        .spawn()
        .with_context(|| format!("cannot start {what}"))?;
    let status = loop {
        if let Some(st) = child
            .try_wait()
            .with_context(|| format!("cannot wait for {what}"))?
        {
            break st;
        }
        if lost.is_some_and(|l| l.load(Ordering::SeqCst)) {
            let _ = child.kill();
            let _ = child.wait();
            return Ok(Ran::Lost);
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    if status.success() {
        return Ok(Ran::Done);
    }
    if interrupted(&status) {
        return Ok(Ran::Interrupted);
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

/// Settings shared by the tasks of one sweep process.
struct Ctx<'a> {
    sw: &'a SweepFile,
    samples: &'a [SampleSource],
    out: &'a Path,
    threads: usize,
    checkpoint_every_s: Option<f64>,
    timing: LockTiming,
    /// Set by SIGINT/SIGTERM: no new work starts (the children write checkpoints and stop).
    stop: Arc<AtomicBool>,
}

/// A path with `suffix` appended to its file name.
fn with_suffix(p: &Path, suffix: &str) -> PathBuf {
    let mut s = p.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// Prints whom a waiting task waits for.
fn say_waiting(what: &str, e: Event, timing: LockTiming) {
    match e {
        Event::Waiting(seen) => eprintln!(
            "  {what}: in progress elsewhere ({}); waiting (a lock whose heartbeat stops for {:.0} s is taken over)",
            seen.describe(),
            timing.stale.as_secs_f64()
        ),
        Event::TakingOver(seen) => eprintln!(
            "  {what}: the lock of {} is stale{}; taking over and continuing from its checkpoint",
            seen.describe(),
            if seen.info.as_ref().is_some_and(lock::holder_gone) {
                " (its process on this machine is gone)"
            } else {
                ""
            }
        ),
    }
}

/// Checks that an existing sample matches the sweep's scenario.
fn check_sample(s: &SampleSource) -> Result<()> {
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
    Ok(())
}

/// Makes sure the sample exists and matches the sweep's scenario. A missing one is prepared by
/// whichever task holds its lock (`NAME.sample.lock`), continuing any checkpoint a killed
/// holder left (`--resume`); the other tasks wait until the sample appears, which it does only
/// by an atomic rename once complete.
fn ensure_sample(ctx: &Ctx, s: &SampleSource, threads: usize) -> Result<()> {
    if s.given {
        if !s.file.exists() {
            bail!(
                "sample_file {} of sample {} does not exist",
                s.file.display(),
                s.name
            );
        }
        return Ok(());
    }
    let lock_path = with_suffix(&s.file, ".lock");
    let what = format!("sample {}", s.name);
    loop {
        if s.file.exists() {
            return check_sample(s);
        }
        if ctx.stop.load(Ordering::SeqCst) {
            bail!("interrupted before sample {} was prepared", s.name);
        }
        let acquired = lock::acquire(
            &lock_path,
            &format!("preparing sample {}", s.name),
            ctx.timing,
            &|| s.file.exists() || ctx.stop.load(Ordering::SeqCst),
            &mut |e| say_waiting(&what, e, ctx.timing),
        )
        .with_context(|| format!("cannot lock {}", lock_path.display()))?;
        let guard = match acquired {
            Acquired::Done => continue,
            Acquired::Lock { guard, .. } if s.file.exists() => {
                guard.release().ok();
                continue;
            }
            Acquired::Lock { guard, .. } => guard,
        };
        eprintln!("preparing sample {} from {} ...", s.name, s.scenario_spec);
        let started = Instant::now();
        let mut cmd = Command::new(exe()?);
        cmd.arg("prepare")
            .arg(&s.scenario_spec)
            .arg("--out")
            .arg(&s.file)
            .arg("--threads")
            .arg(threads.to_string())
            .arg("--resume");
        if let Some(seed) = s.seed {
            cmd.arg("--seed").arg(seed.to_string());
        }
        if let Some(t) = ctx.checkpoint_every_s {
            cmd.arg("--checkpoint-every-s").arg(format!("{t}"));
        }
        let lost = guard.lost_flag();
        let ran = run_logged(
            cmd,
            &ctx.out.join("logs").join(format!("prepare-{}.log", s.name)),
            &format!("preparing sample {}", s.name),
            Some(&lost),
        );
        match ran? {
            Ran::Lost => {
                eprintln!(
                    "  sample {}: this task's lock was taken over (it stalled for longer than {:.0} s); waiting for the new holder",
                    s.name,
                    ctx.timing.stale.as_secs_f64()
                );
                drop(guard);
                continue;
            }
            Ran::Interrupted => bail!(
                "preparing sample {} was interrupted; its checkpoint is kept: run the same command again to continue",
                s.name
            ),
            Ran::Done => {
                guard
                    .release()
                    .with_context(|| format!("cannot remove {}", lock_path.display()))?;
                eprintln!(
                    "prepared sample {} in {:.0} s",
                    s.name,
                    started.elapsed().as_secs_f64()
                );
            }
        }
    }
}

fn case_dir(out: &Path, c: &SweepCase) -> PathBuf {
    out.join("cases").join(&c.name)
}

/// Whether the case has finished (its folder exists with a summary).
fn finished(out: &Path, c: &SweepCase) -> bool {
    case_dir(out, c).join("summary.json").is_file()
}

/// Name of a case's claim file inside `cases/NAME.partial/`.
const CLAIM_FILE: &str = "claim.lock";

/// How a case's turn ended.
enum CaseRun {
    /// This task ran it to the end.
    Ran,
    /// It is finished (by another task, or before this one looked).
    Finished,
    /// Another task holds its claim (only without waiting).
    Busy,
}

/// Removes everything in `dir` but the claim file.
fn clear_but_claim(dir: &Path) -> Result<()> {
    let rd = std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
    for e in rd {
        let e = e.with_context(|| format!("cannot read {}", dir.display()))?;
        if e.file_name() == CLAIM_FILE {
            continue;
        }
        let p = e.path();
        let r = if p.is_dir() {
            std::fs::remove_dir_all(&p)
        } else {
            std::fs::remove_file(&p)
        };
        r.with_context(|| format!("cannot remove the unfinished {}", p.display()))?;
    }
    Ok(())
}

/// Claims case `c` (`cases/NAME.partial/claim.lock`) and runs it, continuing its checkpoint
/// if it has one; renames the folder to `cases/NAME/` when done. With `wait`, a case claimed
/// by another task is waited for (and its claim taken over when stale); without, it is left
/// to that task ([`CaseRun::Busy`]).
fn run_case(ctx: &Ctx, c: &SweepCase, mut wait: bool) -> Result<CaseRun> {
    let out = ctx.out;
    let done = case_dir(out, c);
    let partial = out.join("cases").join(format!("{}.partial", c.name));
    let claim = partial.join(CLAIM_FILE);
    let what = format!("case {}", c.name);
    let purpose = format!("running case {}", c.name);
    loop {
        if finished(out, c) {
            return Ok(CaseRun::Finished);
        }
        if ctx.stop.load(Ordering::SeqCst) {
            bail!("interrupted before case {} ran", c.name);
        }
        std::fs::create_dir_all(&partial)
            .with_context(|| format!("cannot create {}", partial.display()))?;
        let got = if wait {
            lock::acquire(
                &claim,
                &purpose,
                ctx.timing,
                &|| finished(out, c) || ctx.stop.load(Ordering::SeqCst),
                &mut |e| say_waiting(&what, e, ctx.timing),
            )
            .map(|a| match a {
                Acquired::Lock { guard, .. } => Some(guard),
                Acquired::Done => None,
            })
        } else {
            match lock::try_lock(&claim, &purpose, ctx.timing) {
                // A claim whose holder is a dead process of this machine (a killed sweep run
                // again) is taken over now rather than left to nobody.
                Ok(None)
                    if lock::read_lock(&claim)
                        .ok()
                        .flatten()
                        .and_then(|s| s.info)
                        .is_some_and(|i| lock::holder_gone(&i)) =>
                {
                    wait = true;
                    continue;
                }
                Ok(None) => return Ok(CaseRun::Busy),
                r => r,
            }
        };
        let guard: LockGuard = match got {
            Ok(Some(g)) => g,
            Ok(None) => continue,
            // The folder went away under us: the case finished (renamed) meanwhile.
            Err(_) if finished(out, c) || !partial.exists() => continue,
            Err(e) => return Err(e).with_context(|| format!("cannot claim {}", claim.display())),
        };
        if finished(out, c) {
            drop(guard);
            let _ = std::fs::remove_dir_all(&partial);
            return Ok(CaseRun::Finished);
        }
        eprintln!("  {} (beta {}, h0 {} mm) started", c.name, c.beta, c.h0_mm);
        // An interrupted case continues from its last checkpoint; anything else unfinished
        // goes.
        let resume = partial.join("checkpoint.bin").is_file();
        if !resume {
            clear_but_claim(&partial)?;
        }
        let log = out.join("logs").join(format!("{}.log", c.name));
        let lost = guard.lost_flag();
        let child = |resume: bool| drop_child(ctx, c, &partial, resume, &log, &lost);
        let ran = match child(resume) {
            Ok(r) => r,
            // A drop that fails while the sweep is being stopped is not started again: the
            // next run continues it from what it left.
            Err(e) if ctx.stop.load(Ordering::SeqCst) => return Err(e),
            Err(e) if resume && !guard.lost() => {
                // The checkpoint could not be continued (another version wrote it, or it is
                // damaged): it is kept beside the log, where the start from scratch cannot
                // remove it, and the case starts again.
                let kept = out
                    .join("logs")
                    .join(format!("{}.unresumed-checkpoint.bin", c.name));
                let _ = std::fs::rename(partial.join("checkpoint.bin"), &kept);
                eprintln!(
                    "  {}: resuming failed ({e:#}); starting it again (its checkpoint is kept as {})",
                    c.name,
                    kept.display()
                );
                clear_but_claim(&partial)?;
                child(false)?
            }
            Err(e) => return Err(e),
        };
        // Ended by a signal (this sweep's stop, or one sent to the drop alone): the checkpoint
        // it wrote is the work so far, and stays for the next run.
        if ran == Ran::Interrupted {
            bail!(
                "case {} was interrupted; its checkpoint in {} is kept: run the same command again to continue",
                c.name,
                partial.display()
            );
        }
        if ran == Ran::Lost || guard.lost() {
            eprintln!(
                "  {}: this task's claim was taken over (it stalled for longer than {:.0} s); waiting for the new holder",
                c.name,
                ctx.timing.stale.as_secs_f64()
            );
            drop(guard);
            wait = true;
            continue;
        }
        // The claim travels with the folder and is removed from the finished one.
        guard.forget();
        if done.exists() {
            std::fs::remove_dir_all(&done)
                .with_context(|| format!("cannot replace {}", done.display()))?;
        }
        std::fs::rename(&partial, &done).with_context(|| {
            format!("cannot rename {} to {}", partial.display(), done.display())
        })?;
        let _ = std::fs::remove_file(done.join(CLAIM_FILE));
        // The drop's last log line names the .partial folder it wrote: say where it is now.
        if let Ok(mut f) = std::fs::OpenOptions::new().append(true).open(&log) {
            let _ = std::io::Write::write_all(
                &mut f,
                format!("finished: renamed to {}/\n", done.display()).as_bytes(),
            );
        }
        return Ok(CaseRun::Ran);
    }
}

/// Runs the child `grainfall drop` of case `c` into `partial` (continuing its checkpoint with
/// `resume`), its output to `log`; stops it when `lost` turns true.
fn drop_child(
    ctx: &Ctx,
    c: &SweepCase,
    partial: &Path,
    resume: bool,
    log: &Path,
    lost: &AtomicBool,
) -> Result<Ran> {
    let mut cmd = Command::new(exe()?);
    cmd.arg("drop")
        .arg("--sample")
        .arg(&ctx.samples[c.source].file)
        .arg("--beta")
        .arg(format!("{}", c.beta))
        .arg("--h0-mm")
        .arg(format!("{}", c.h0_mm))
        .arg("--name")
        .arg(&c.name)
        .arg("--threads")
        .arg(ctx.threads.to_string())
        .arg("--out")
        .arg(partial);
    if let Some(d) = &ctx.sw.damping {
        cmd.arg("--damping").arg(d);
    }
    if let Some(f) = c.friction {
        cmd.arg("--friction").arg(format!("{f}"));
    }
    if let Some(f) = c.rolling_friction {
        cmd.arg("--rolling-friction").arg(format!("{f}"));
    }
    if resume {
        cmd.arg("--resume");
    }
    if let Some(s) = ctx.checkpoint_every_s {
        cmd.arg("--checkpoint-every-s").arg(format!("{s}"));
    }
    run_logged(cmd, log, &format!("case {}", c.name), Some(lost))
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
        if old != sw && sw.extends(&old) {
            // Betas or seeds added (as `calibrate --refine` does): the record grows with them.
            grainfall::io::write_atomically(&record, |w| w.write_all(text.as_bytes()))?;
        } else if old != sw {
            bail!(
                "{} holds another sweep ({}); use a new --out folder",
                out.display(),
                record.display()
            );
        }
    } else {
        grainfall::io::write_atomically(&record, |w| w.write_all(text.as_bytes()))?;
    }
    // One prepared sample per (sample, seed), in the order of SweepFile::replicates.
    let mut samples = Vec::new();
    for rep in sw.replicates() {
        let s = &sw.samples[rep.sample];
        let spec = resolve(base, &s.scenario);
        let mut scenario = load_scenario(&spec).with_context(|| {
            format!("{}: samples.scenario of sample {}", path.display(), s.name)
        })?;
        if let Some(seed) = rep.seed {
            scenario.particles.seed = seed;
        }
        let (file, given) = match &s.sample_file {
            Some(f) => (PathBuf::from(resolve(base, f)), true),
            None => (
                out.join("samples").join(format!("{}.sample", rep.name)),
                false,
            ),
        };
        samples.push(SampleSource {
            name: rep.name.clone(),
            seed: rep.seed,
            scenario,
            scenario_spec: spec,
            file,
            given,
        });
    }
    Ok((sw, samples))
}

/// The flag set by SIGINT and SIGTERM in a sweep: no new sample or case starts, the running
/// children (which get the signal too) write their checkpoints and stop, and the sweep ends
/// with an error once they have. A second signal ends the sweep at once (its children with it).
fn sweep_stop_flag() -> Result<Arc<AtomicBool>> {
    super::study::signal_flag()
}

/// Runs `cases` on `jobs` workers; returns the names of those that failed and the cases left
/// to other tasks (claimed elsewhere; only without `wait`).
fn run_cases(
    ctx: &Ctx,
    cases: &[SweepCase],
    jobs: usize,
    wait: bool,
    started: Instant,
    counted: &AtomicUsize,
    total: usize,
) -> (Vec<String>, Vec<SweepCase>) {
    let next = AtomicUsize::new(0);
    let failures: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let busy: Mutex<Vec<SweepCase>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(cases.len()) {
            scope.spawn(|| loop {
                if ctx.stop.load(Ordering::SeqCst) {
                    break;
                }
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(c) = cases.get(k) else { break };
                let t0 = Instant::now();
                let r = run_case(ctx, c, wait);
                if let Ok(CaseRun::Busy) = r {
                    eprintln!("  {}: claimed by another task; left to it for now", c.name);
                    busy.lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push(c.clone());
                    continue;
                }
                let n = counted.fetch_add(1, Ordering::SeqCst) + 1;
                let per = started.elapsed().as_secs_f64() / n as f64;
                let left = total.saturating_sub(n);
                let tally = format!("[{n}/{total} done, about {:.0} s to go]", per * left as f64);
                match r {
                    Ok(CaseRun::Ran) => {
                        let h = read_row(ctx.out, c)
                            .map(|r| format!("h_f {:.2} mm, {} steps", r.h_f_mm, r.steps))
                            .unwrap_or_else(|e| format!("{e:#}"));
                        eprintln!(
                            "  {} done in {:.0} s: {h} {tally}",
                            c.name,
                            t0.elapsed().as_secs_f64(),
                        );
                    }
                    Ok(_) => eprintln!("  {}: finished by another task {tally}", c.name),
                    Err(e) => {
                        eprintln!("  {} FAILED: {e:#}", c.name);
                        failures
                            .lock()
                            .unwrap_or_else(|e| e.into_inner())
                            .push(c.name.clone());
                    }
                }
            });
        }
    });
    (
        failures.into_inner().unwrap_or_default(),
        busy.into_inner().unwrap_or_default(),
    )
}

/// `grainfall sweep`.
pub fn sweep_cmd(a: SweepArgs) -> Result<()> {
    if let Some(s) = a.checkpoint_every_s {
        if !(s.is_finite() && s >= 0.0) {
            bail!("--checkpoint-every-s {s}: out of range (allowed: >= 0 s; 0: none by time)");
        }
    }
    let timing = match a.lock_stale_s {
        Some(s) => LockTiming::new(s).map_err(|e| anyhow!("--lock-stale-s {s}: {e}"))?,
        None => LockTiming::from_env().map_err(|e| anyhow!("{e}"))?,
    };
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
    let ctx = Ctx {
        sw: &sw,
        samples: &samples,
        out: &a.out,
        threads,
        checkpoint_every_s: a.checkpoint_every_s,
        timing,
        stop: sweep_stop_flag()?,
    };
    // Samples first, those the pending cases need, several at once.
    let needed: Vec<&SampleSource> = samples
        .iter()
        .enumerate()
        .filter(|(k, _)| pending.iter().any(|c| c.source == *k))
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
                if let Err(e) = ensure_sample(&ctx, s, t) {
                    errors
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push(format!("{e:#}"));
                }
            });
        }
    });
    let errs = errors.into_inner().unwrap_or_default();
    if !errs.is_empty() {
        bail!("{}", errs.join("\n"));
    }
    let started = Instant::now();
    let counted = AtomicUsize::new(0);
    // Cases claimed by other tasks are left to them at first, then waited for (and taken over
    // should their task die), so that the sweep ends with every case it was given finished.
    let (mut failures, busy) = run_cases(
        &ctx,
        &pending,
        jobs,
        false,
        started,
        &counted,
        pending.len(),
    );
    if !busy.is_empty() && !ctx.stop.load(Ordering::SeqCst) {
        let (f, _) = run_cases(&ctx, &busy, jobs, true, started, &counted, pending.len());
        failures.extend(f);
    }
    if ctx.stop.load(Ordering::SeqCst) {
        bail!(
            "interrupted: the cases in flight wrote checkpoints; run the same command again to continue"
        );
    }
    // A single case does not rewrite the table with a partial view: the task that finds every
    // case finished writes it (or `grainfall collect` does).
    let unfinished = all.iter().filter(|c| !finished(&a.out, c)).count();
    if a.case.is_none() || unfinished == 0 {
        let rows = collect(&a.out, Some(&sw))?;
        eprintln!(
            "wrote {} ({} rows) in {:.0} s",
            a.out.join("results.csv").display(),
            rows.len(),
            started.elapsed().as_secs_f64()
        );
    } else {
        eprintln!(
            "{} of the sweep's {} cases not finished yet: results.csv is written by the task that finishes the last (or run grainfall collect {})",
            unfinished,
            all.len(),
            a.out.display()
        );
    }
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
/// (or by name without a recorded sweep file), and their replicates per (material, beta, h0)
/// into `summary.csv`. Returns the rows.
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
    if let Some(sw) = sw {
        fill_frictions(&mut rows, sw);
    }
    write_results(&dir.join("results.csv"), &rows)?;
    write_summary(&dir.join("summary.csv"), &summarize(&rows))?;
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
    if let Some(sw) = &sw {
        for line in progress(&a.dir, sw) {
            eprintln!("{line}");
        }
    }
    Ok(())
}

/// What is missing from a sweep folder, in lines: samples being prepared, cases in progress
/// (with their claim's holder), interrupted (a folder without a claim) and not started.
fn progress(dir: &Path, sw: &SweepFile) -> Vec<String> {
    let mut lines = Vec::new();
    for s in &sw.samples {
        if s.sample_file.is_some() {
            continue;
        }
        let file = dir.join("samples").join(format!("{}.sample", s.name));
        if file.exists() {
            continue;
        }
        match lock::read_lock(&with_suffix(&file, ".lock")) {
            Ok(Some(seen)) => lines.push(format!(
                "sample {}: being prepared ({})",
                s.name,
                seen.describe()
            )),
            _ => lines.push(format!("sample {}: not prepared yet", s.name)),
        }
    }
    let (mut running, mut interrupted, mut waiting) = (Vec::new(), Vec::new(), Vec::new());
    for c in sw.cases() {
        if finished(dir, &c) {
            continue;
        }
        let partial = dir.join("cases").join(format!("{}.partial", c.name));
        match lock::read_lock(&partial.join(CLAIM_FILE)) {
            Ok(Some(seen)) => running.push(format!("{} ({})", c.name, seen.describe())),
            _ if partial.exists() => interrupted.push(c.name),
            _ => waiting.push(c.name),
        }
    }
    if !running.is_empty() {
        lines.push(format!(
            "in progress ({}): {}",
            running.len(),
            running.join(", ")
        ));
    }
    if !interrupted.is_empty() {
        lines.push(format!(
            "interrupted, to be continued by the next run ({}): {}",
            interrupted.len(),
            interrupted.join(", ")
        ));
    }
    if !waiting.is_empty() {
        lines.push(format!(
            "not started ({}): {}",
            waiting.len(),
            waiting.join(", ")
        ));
    }
    lines
}
