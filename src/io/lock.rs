//! Lock files for tasks that share one folder, on one machine or many (a job array writing
//! into a network file system).
//!
//! A lock is a small JSON file ([`LockInfo`]: host, process id, start time, heartbeat) that
//! appears atomically: it is written under a temporary name and hard-linked to the lock's
//! name, which fails when the lock exists, so at most one task creates it and nobody reads a
//! half-written one. (Where the file system has no hard links, `O_EXCL` creation is used
//! instead.) `flock` is not used: it is not reliable on network file systems.
//!
//! The holder refreshes the heartbeat (a new file renamed over the lock) every
//! [`LockTiming::heartbeat`]. A waiting task takes a lock over when its content has not changed
//! for [`LockTiming::stale`], as seen on the waiting task's own clock, so clocks that disagree
//! between machines do not matter. Taking over renames the stale file to a private name (a
//! rename succeeds for one task only) and creates a fresh lock. A holder whose lock was taken
//! over (it stalled for longer than the timeout) sees a foreign token at its next heartbeat
//! and [`LockGuard::lost`] turns true: it must stop the work the lock protects.

use serde::{Deserialize, Serialize};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Environment variable that sets the stale timeout, seconds.
pub const STALE_ENV: &str = "GRAINFALL_LOCK_STALE_S";
/// Stale timeout without [`STALE_ENV`], seconds: ten heartbeats of 30 s, so a network file
/// system's attribute caching (up to a minute) never makes a live lock look stale.
pub const DEFAULT_STALE_S: f64 = 300.0;
/// Largest stale timeout accepted, seconds (a week).
pub const MAX_STALE_S: f64 = 604_800.0;

/// How often a lock is refreshed and checked, and when it counts as stale.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LockTiming {
    /// A lock whose content has not changed for this long is stale.
    pub stale: Duration,
    /// Interval between the holder's heartbeats: a quarter of `stale`, at most 30 s.
    pub heartbeat: Duration,
    /// Interval between a waiting task's looks: a twentieth of `stale`, 0.05 s to 2 s.
    pub poll: Duration,
}

impl LockTiming {
    /// Timing for a stale timeout of `stale_s` seconds (0 < stale_s <= a week).
    pub fn new(stale_s: f64) -> Result<LockTiming, String> {
        if !(stale_s.is_finite() && stale_s > 0.0 && stale_s <= MAX_STALE_S) {
            return Err(format!(
                "{stale_s} s is out of range (allowed: 0 < timeout <= {MAX_STALE_S} s)"
            ));
        }
        Ok(LockTiming {
            stale: Duration::from_secs_f64(stale_s),
            heartbeat: Duration::from_secs_f64((stale_s / 4.0).min(30.0)),
            poll: Duration::from_secs_f64((stale_s / 20.0).clamp(0.05, 2.0)),
        })
    }

    /// Timing from [`STALE_ENV`] if set, else [`DEFAULT_STALE_S`].
    pub fn from_env() -> Result<LockTiming, String> {
        match std::env::var(STALE_ENV) {
            Err(_) => LockTiming::new(DEFAULT_STALE_S),
            Ok(v) => {
                let s: f64 = v.trim().parse().map_err(|_| {
                    format!("{STALE_ENV}={v}: not a number (allowed: 0 < seconds <= {MAX_STALE_S})")
                })?;
                LockTiming::new(s).map_err(|e| format!("{STALE_ENV}={v}: {e}"))
            }
        }
    }
}

/// What a lock file holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LockInfo {
    /// What the lock protects, e.g. "preparing sample Q".
    pub purpose: String,
    /// Host name of the holder.
    pub host: String,
    /// Process id of the holder (on its host).
    pub pid: u32,
    /// When the holder took the lock, seconds since 1970 (UTC).
    pub started_unix_s: f64,
    /// The holder's last heartbeat, seconds since 1970 (UTC, the holder's clock).
    pub heartbeat_unix_s: f64,
    /// Heartbeats so far.
    pub beats: u64,
    /// Unique to this holding of the lock.
    pub token: String,
    /// Where the process id means something: the boot and the process-id namespace (Linux;
    /// empty elsewhere). Containers sharing a host name do not share it.
    #[serde(default)]
    pub pid_space: String,
}

/// This process's boot id and process-id namespace (see [`LockInfo::pid_space`]).
pub fn pid_space() -> String {
    let boot = std::fs::read_to_string("/proc/sys/kernel/random/boot_id").unwrap_or_default();
    let ns = std::fs::read_link("/proc/self/ns/pid")
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    if boot.trim().is_empty() || ns.is_empty() {
        return String::new();
    }
    format!("{} {ns}", boot.trim())
}

impl LockInfo {
    /// "host node7, pid 4711, since 07:45:12 UTC, last heartbeat 3 s ago".
    pub fn describe(&self) -> String {
        let ago = (unix_now() - self.heartbeat_unix_s).max(0.0);
        format!(
            "host {}, pid {}, since {} UTC, last heartbeat {:.0} s ago",
            self.host,
            self.pid,
            clock_time(self.started_unix_s),
            ago
        )
    }
}

/// Seconds since 1970.
pub fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// `HH:MM:SS` of a time in seconds since 1970, UTC.
fn clock_time(unix_s: f64) -> String {
    let s = unix_s.max(0.0) as u64 % 86_400;
    format!("{:02}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// This machine's host name (or "unknown").
pub fn host_name() -> String {
    #[cfg(unix)]
    {
        let mut buf = [0u8; 256];
        // SAFETY: the buffer is valid for its length; gethostname writes at most that much.
        let r = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
        if r == 0 {
            let n = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
            let s = String::from_utf8_lossy(&buf[..n]).to_string();
            if !s.is_empty() {
                return s;
            }
        }
    }
    std::env::var("HOSTNAME").unwrap_or_else(|_| "unknown".into())
}

/// Whether the holder of `info` is a process of this host (and boot, and process-id
/// namespace) that no longer exists (so its lock is stale at once, without waiting for the
/// timeout). A reused process id only makes the
/// answer "alive", and the timeout decides.
pub fn holder_gone(info: &LockInfo) -> bool {
    #[cfg(unix)]
    {
        // Only where this process sees the holder's process ids: same host, same boot, same
        // process-id namespace (otherwise two containers could take each other's locks).
        let here = pid_space();
        if info.host != host_name()
            || here.is_empty()
            || info.pid_space != here
            || info.pid == std::process::id()
        {
            return false;
        }
        let Ok(pid) = libc::pid_t::try_from(info.pid) else {
            return false;
        };
        // SAFETY: signal 0 only checks whether the process exists.
        let r = unsafe { libc::kill(pid, 0) };
        r != 0 && io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH)
    }
    #[cfg(not(unix))]
    {
        let _ = info;
        false
    }
}

/// A lock as read from its file: the raw text (compared to see whether it changes) and its
/// content when it parses.
#[derive(Clone, Debug, PartialEq)]
pub struct Seen {
    /// The file's text.
    pub raw: String,
    /// The parsed content (None: not a lock written by grainfall, or damaged).
    pub info: Option<LockInfo>,
}

impl Seen {
    /// Who holds it, in words.
    pub fn describe(&self) -> String {
        match &self.info {
            Some(i) => i.describe(),
            None => "an unreadable lock file".into(),
        }
    }
}

/// Reads the lock at `path`; None when there is none.
pub fn read_lock(path: &Path) -> io::Result<Option<Seen>> {
    match std::fs::read_to_string(path) {
        Ok(raw) => {
            let info = serde_json::from_str(&raw).ok();
            Ok(Some(Seen { raw, info }))
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e),
    }
}

/// Writes `info` under a temporary name next to `path` and returns that name.
fn write_temp(path: &Path, info: &LockInfo) -> io::Result<PathBuf> {
    let tmp = crate::io::temp_path_for(path)
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file path"))?;
    let text = serde_json::to_string_pretty(info).map_err(io::Error::other)?;
    let r = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.write_all(b"\n")?;
        f.sync_all()
    })();
    if let Err(e) = r {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    Ok(tmp)
}

/// Creates the lock file at `path` holding `info`, unless it exists: Ok(false) then.
fn create_exclusive(path: &Path, info: &LockInfo) -> io::Result<bool> {
    let tmp = write_temp(path, info)?;
    let linked = std::fs::hard_link(&tmp, path);
    let _ = std::fs::remove_file(&tmp);
    match linked {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => Ok(false),
        Err(_) => {
            // No hard links here (some network and FUSE file systems): O_EXCL creation. A
            // reader may then see the file before its content; it counts as held all the same.
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(path)
            {
                Ok(mut f) => {
                    let text = serde_json::to_string_pretty(info).map_err(io::Error::other)?;
                    f.write_all(text.as_bytes())?;
                    f.write_all(b"\n")?;
                    f.sync_all()?;
                    Ok(true)
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => Ok(false),
                Err(e) => Err(e),
            }
        }
    }
}

/// A lock held by this process; its heartbeat thread runs until it is released or dropped.
/// Dropping it removes the lock file (when it is still this holder's).
#[derive(Debug)]
pub struct LockGuard {
    path: PathBuf,
    token: String,
    lost: Arc<AtomicBool>,
    stop: Arc<(Mutex<bool>, Condvar)>,
    thread: Option<JoinHandle<()>>,
}

impl LockGuard {
    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether another task took the lock over (this holder stalled for longer than the stale
    /// timeout): the work it protects must stop.
    pub fn lost(&self) -> bool {
        self.lost.load(Ordering::SeqCst)
    }

    /// The flag behind [`LockGuard::lost`], for a loop that watches a child process.
    pub fn lost_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.lost)
    }

    /// Stops the heartbeat (the lock file stays).
    pub fn stop_heartbeat(&mut self) {
        {
            let (m, cv) = &*self.stop;
            *m.lock().unwrap_or_else(|e| e.into_inner()) = true;
            cv.notify_all();
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }

    /// Stops the heartbeat and leaves the lock file where it is (for a lock that is moved away
    /// with its folder, or removed by the caller).
    pub fn forget(mut self) {
        self.stop_heartbeat();
        self.token.clear();
    }

    /// Stops the heartbeat and removes the lock file if it is still this holder's.
    pub fn release(mut self) -> io::Result<()> {
        self.release_inner()
    }

    fn release_inner(&mut self) -> io::Result<()> {
        self.stop_heartbeat();
        if self.token.is_empty() {
            return Ok(());
        }
        let token = std::mem::take(&mut self.token);
        match read_lock(&self.path)? {
            Some(Seen { info: Some(i), .. }) if i.token == token => {
                match std::fs::remove_file(&self.path) {
                    Err(e) if e.kind() != io::ErrorKind::NotFound => Err(e),
                    _ => Ok(()),
                }
            }
            _ => Ok(()),
        }
    }
}

impl Drop for LockGuard {
    fn drop(&mut self) {
        let _ = self.release_inner();
    }
}

/// A counter making tokens unique within the process.
fn next_token() -> String {
    static K: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    format!(
        "{}-{}-{nanos:x}-{}",
        host_name(),
        std::process::id(),
        K.fetch_add(1, Ordering::Relaxed)
    )
}

/// Takes the lock at `path` if nobody holds it: Ok(None) when it is held.
pub fn try_lock(path: &Path, purpose: &str, timing: LockTiming) -> io::Result<Option<LockGuard>> {
    let now = unix_now();
    let info = LockInfo {
        purpose: purpose.to_string(),
        host: host_name(),
        pid: std::process::id(),
        started_unix_s: now,
        heartbeat_unix_s: now,
        beats: 0,
        token: next_token(),
        pid_space: pid_space(),
    };
    if !create_exclusive(path, &info)? {
        return Ok(None);
    }
    let lost = Arc::new(AtomicBool::new(false));
    let stop = Arc::new((Mutex::new(false), Condvar::new()));
    let thread = {
        let (path, lost, stop) = (path.to_path_buf(), Arc::clone(&lost), Arc::clone(&stop));
        let mut info = info.clone();
        std::thread::Builder::new()
            .name("lock-heartbeat".into())
            .spawn(move || heartbeat(&path, &mut info, timing.heartbeat, &lost, &stop))?
    };
    Ok(Some(LockGuard {
        path: path.to_path_buf(),
        token: info.token,
        lost,
        stop,
        thread: Some(thread),
    }))
}

/// The holder's heartbeat loop: every `every`, checks that the lock is still this holder's
/// and renames a refreshed copy over it.
fn heartbeat(
    path: &Path,
    info: &mut LockInfo,
    every: Duration,
    lost: &AtomicBool,
    stop: &(Mutex<bool>, Condvar),
) {
    let (m, cv) = stop;
    let mut stopped = m.lock().unwrap_or_else(|e| e.into_inner());
    loop {
        let deadline = Instant::now() + every;
        while !*stopped {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            stopped = cv
                .wait_timeout(stopped, left)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        }
        if *stopped {
            return;
        }
        match read_lock(path) {
            Ok(Some(Seen { info: Some(i), .. })) if i.token == info.token => {}
            Ok(_) => {
                lost.store(true, Ordering::SeqCst);
                return;
            }
            // A read error (a network file system's hiccup): try again at the next beat.
            Err(_) => continue,
        }
        info.beats += 1;
        info.heartbeat_unix_s = unix_now();
        if let Ok(tmp) = write_temp(path, info) {
            if std::fs::rename(&tmp, path).is_err() {
                let _ = std::fs::remove_file(&tmp);
            }
        }
    }
}

/// What [`acquire`] tells its caller while it waits.
#[derive(Clone, Debug)]
pub enum Event {
    /// The lock is held by someone else (said when first seen and when the holder changes).
    Waiting(Seen),
    /// The lock was stale and this task has removed it (it takes the lock next).
    TakingOver(Seen),
}

/// How [`acquire`] ended.
#[derive(Debug)]
pub enum Acquired {
    /// The lock is this task's; `took_over` is the stale lock it replaced, if any.
    Lock {
        /// The held lock.
        guard: LockGuard,
        /// The stale lock that was taken over.
        took_over: Option<Box<Seen>>,
    },
    /// `done()` turned true while waiting: the work was finished by another task.
    Done,
}

/// Takes over the stale lock `seen` at `path`: only one of several waiting tasks succeeds.
/// Ok(true) when the stale lock was removed by this task.
fn break_stale(path: &Path, seen: &Seen) -> io::Result<bool> {
    let mut private = path.as_os_str().to_owned();
    private.push(format!(".stale-{}", next_token()));
    let private = PathBuf::from(private);
    match std::fs::rename(path, &private) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(false),
        Err(e) => return Err(e),
        Ok(()) => {}
    }
    let moved = std::fs::read_to_string(&private).unwrap_or_default();
    if moved == seen.raw {
        let _ = std::fs::remove_file(&private);
        return Ok(true);
    }
    // Another task took it over between our last look and the rename: put its lock back.
    // (Should a third have created one meanwhile, the one moved away sees that it lost at its
    // next heartbeat.)
    let _ = std::fs::hard_link(&private, path);
    let _ = std::fs::remove_file(&private);
    Ok(false)
}

/// Waits for the lock at `path` and takes it: polls every `timing.poll`, takes over a lock
/// whose content has not changed for `timing.stale` (or at once when its holder was a process
/// of this host that has gone, see [`holder_gone`]), and returns [`Acquired::Done`] as soon as
/// `done()` is true (checked before every attempt). `report` hears whom it waits for.
pub fn acquire(
    path: &Path,
    purpose: &str,
    timing: LockTiming,
    done: &dyn Fn() -> bool,
    report: &mut dyn FnMut(Event),
) -> io::Result<Acquired> {
    let mut last: Option<(Seen, Instant)> = None;
    let mut took_over = None;
    loop {
        if done() {
            return Ok(Acquired::Done);
        }
        if let Some(guard) = try_lock(path, purpose, timing)? {
            return Ok(Acquired::Lock { guard, took_over });
        }
        match read_lock(path)? {
            // Released between the attempt and the look: try again at once.
            None => continue,
            Some(seen) => {
                let unchanged_since = match &last {
                    Some((s, t)) if s.raw == seen.raw => Some(*t),
                    _ => None,
                };
                let gone = seen.info.as_ref().is_some_and(holder_gone);
                match unchanged_since {
                    _ if gone && last.is_some() => {
                        // Reported by the one task whose rename won, not by every task
                        // that found the lock stale at the same moment.
                        if break_stale(path, &seen)? {
                            report(Event::TakingOver(seen.clone()));
                            took_over = Some(Box::new(seen));
                        }
                        last = None;
                        continue;
                    }
                    Some(t) if t.elapsed() >= timing.stale => {
                        // Reported by the one task whose rename won, not by every task
                        // that found the lock stale at the same moment.
                        if break_stale(path, &seen)? {
                            report(Event::TakingOver(seen.clone()));
                            took_over = Some(Box::new(seen));
                        }
                        last = None;
                        continue;
                    }
                    Some(_) => {}
                    None => {
                        let holder_changed = last
                            .as_ref()
                            .map(|(s, _)| s.info.as_ref().map(|i| &i.token))
                            != Some(seen.info.as_ref().map(|i| &i.token));
                        if holder_changed {
                            report(Event::Waiting(seen.clone()));
                        }
                        last = Some((seen, Instant::now()));
                    }
                }
            }
        }
        std::thread::sleep(timing.poll);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("grainfall-lock-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn quick() -> LockTiming {
        LockTiming::new(0.4).unwrap()
    }

    #[test]
    fn timing_follows_the_timeout_and_refuses_nonsense() {
        let t = LockTiming::new(300.0).unwrap();
        assert_eq!(t.heartbeat, Duration::from_secs(30));
        assert_eq!(t.poll, Duration::from_secs(2));
        let t = LockTiming::new(2.0).unwrap();
        assert_eq!(t.heartbeat, Duration::from_millis(500));
        assert_eq!(t.poll, Duration::from_millis(100));
        for bad in [0.0, -1.0, f64::NAN, 1e9] {
            assert!(
                LockTiming::new(bad).unwrap_err().contains("allowed"),
                "{bad}"
            );
        }
    }

    #[test]
    fn one_holder_at_a_time_and_released_on_drop() {
        let d = dir("once");
        let p = d.join("x.lock");
        let g = try_lock(&p, "testing", quick())
            .unwrap()
            .expect("free lock");
        assert!(try_lock(&p, "testing", quick()).unwrap().is_none());
        let seen = read_lock(&p).unwrap().unwrap();
        let info = seen.info.unwrap();
        assert_eq!(
            (info.pid, info.purpose.as_str()),
            (std::process::id(), "testing")
        );
        assert!(info.describe().contains(&format!("pid {}", info.pid)));
        drop(g);
        assert!(!p.exists());
        assert!(try_lock(&p, "testing", quick()).unwrap().is_some());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn many_threads_racing_get_it_once() {
        let d = dir("race");
        let p = d.join("x.lock");
        let got: Vec<bool> = std::thread::scope(|s| {
            let hs: Vec<_> = (0..8)
                .map(|_| {
                    s.spawn(|| {
                        try_lock(&p, "race", quick())
                            .unwrap()
                            .map(LockGuard::forget)
                            .is_some()
                    })
                })
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert_eq!(got.iter().filter(|&&g| g).count(), 1, "{got:?}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_live_lock_beats_and_is_not_taken_over() {
        let d = dir("live");
        let p = d.join("x.lock");
        // A longer timeout than the other tests': a loaded machine must not delay a heartbeat
        // past it.
        let t = LockTiming::new(1.0).unwrap();
        let g = try_lock(&p, "live", t).unwrap().unwrap();
        let start = Instant::now();
        let mut waits = 0;
        // Waits two stale timeouts for a lock that keeps beating: never taken.
        let r = acquire(
            &p,
            "waiter",
            t,
            &|| start.elapsed() > 2 * t.stale,
            &mut |e| match e {
                Event::Waiting(_) => waits += 1,
                Event::TakingOver(s) => panic!("took over a live lock: {}", s.raw),
            },
        )
        .unwrap();
        assert!(matches!(r, Acquired::Done));
        assert_eq!(waits, 1);
        let beats = read_lock(&p).unwrap().unwrap().info.unwrap().beats;
        assert!(beats >= 4, "{beats} heartbeats in {:?}", start.elapsed());
        assert!(!g.lost());
        g.release().unwrap();
        assert!(!p.exists());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_stale_lock_is_taken_over_after_the_timeout_and_its_holder_learns_it() {
        let d = dir("stale");
        let p = d.join("x.lock");
        let t = quick();
        // A holder that stopped beating (as a killed one does), and a damaged lock file.
        for content in [None, Some("not json")] {
            let mut old = try_lock(&p, "old", t).unwrap().unwrap();
            old.stop_heartbeat();
            if let Some(c) = content {
                std::fs::write(&p, c).unwrap();
            }
            let start = Instant::now();
            let mut events = Vec::new();
            let r = acquire(&p, "new", t, &|| false, &mut |e| events.push(e)).unwrap();
            let waited = start.elapsed();
            assert!(waited >= t.stale, "taken over after {waited:?}");
            assert!(waited < t.stale * 4, "taken over only after {waited:?}");
            let Acquired::Lock { guard, took_over } = r else {
                panic!("not acquired")
            };
            assert!(took_over.is_some());
            assert!(matches!(events[0], Event::Waiting(_)));
            assert!(matches!(events.last(), Some(Event::TakingOver(_))));
            let now = read_lock(&p).unwrap().unwrap().info.unwrap();
            assert_eq!(now.purpose, "new");
            // The old holder's release leaves the new lock alone.
            old.release().unwrap();
            assert!(p.exists());
            guard.release().unwrap();
        }
        // A holder that stalled (its heartbeat resumes after a takeover) sees that it lost.
        let old = try_lock(&p, "old", t).unwrap().unwrap();
        std::fs::remove_file(&p).unwrap();
        let new = try_lock(&p, "new", t).unwrap().unwrap();
        std::thread::sleep(t.heartbeat * 3);
        assert!(old.lost());
        assert!(!new.lost());
        drop(old);
        assert!(p.exists());
        drop(new);
        let leftovers: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_lock_of_a_process_of_this_host_that_has_gone_is_taken_over_at_once() {
        let d = dir("gone");
        let p = d.join("x.lock");
        // A process that has exited: its id is free (until reused).
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let t = LockTiming::new(60.0).unwrap();
        let mut g = try_lock(&p, "old", t).unwrap().unwrap();
        g.stop_heartbeat();
        let mut info = read_lock(&p).unwrap().unwrap().info.unwrap();
        assert!(!holder_gone(&info), "this process counts as gone");
        info.pid = dead;
        assert!(holder_gone(&info));
        std::fs::write(&p, serde_json::to_string(&info).unwrap()).unwrap();
        let start = Instant::now();
        let r = acquire(&p, "new", t, &|| false, &mut |_| {}).unwrap();
        assert!(start.elapsed() < Duration::from_secs(10));
        assert!(matches!(
            r,
            Acquired::Lock {
                took_over: Some(_),
                ..
            }
        ));
        // The same in another process-id namespace (a container) or on another host: only
        // the timeout decides.
        let mut other = info.clone();
        other.pid_space = "another boot pid:[1]".into();
        assert!(!holder_gone(&other));
        info.host = format!("not-{}", host_name());
        assert!(!holder_gone(&info));
        drop(r);
        drop(g);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn waiting_ends_when_the_work_is_done_elsewhere() {
        let d = dir("done");
        let p = d.join("x.lock");
        let flag = d.join("finished");
        let g = try_lock(&p, "worker", quick()).unwrap().unwrap();
        let r = std::thread::scope(|s| {
            s.spawn(|| {
                std::thread::sleep(Duration::from_millis(150));
                std::fs::write(&flag, "").unwrap();
            });
            acquire(&p, "waiter", quick(), &|| flag.exists(), &mut |_| {}).unwrap()
        });
        assert!(matches!(r, Acquired::Done));
        drop(g);
        let _ = std::fs::remove_dir_all(&d);
    }
}
