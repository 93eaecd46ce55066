//! A fixed team of threads for the stepping, in the style of an OpenMP parallel region.
//!
//! A step has a few short phases (drift, contact forces, gather and kick) of well under a
//! millisecond each. A work-stealing pool hands every phase out afresh, and on a small machine
//! its hand-offs cost more than the second core brings (measured: two rayon threads ran at
//! 0.9–1.3x of one). The team instead keeps its threads for its whole life (they are started
//! at its first parallel phase and stopped when it is dropped) and gives each thread the same
//! contiguous block of chunks in every phase,
//! so a thread keeps touching the same spheres and contacts, which stay in its core's cache. A
//! thread that finishes its block takes chunks from the end of another's, and a phase ends when
//! all its chunks are done, not when every thread has reported: a thread that the system has
//! not scheduled (another program is using the core) never holds the others up; its block is
//! simply done by them. Waiting threads spin briefly, then yield the core, and after about a
//! millisecond without work they sleep until the next phase.
//!
//! A phase may be led ([`Crew::for_each_led`]): the calling thread first runs work of its own
//! that the chunks do not touch (and that need not be `Send`), then joins the others, who
//! have started on the chunks and take the leader's block while it is busy.
//!
//! Results never depend on the team: a phase is a list of chunks fixed by the data, each chunk
//! writes only its own outputs, and whatever is summed over chunks is summed in chunk order
//! afterwards.

use std::marker::PhantomData;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;

/// A team of `threads` threads (the calling thread is one of them). A clone is a new team of
/// the same size, with threads of its own.
#[derive(Debug)]
pub struct Team {
    threads: usize,
    workers: Option<Workers>,
}

/// The running worker threads of a team.
struct Workers {
    shared: Arc<Shared>,
    handles: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for Workers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} worker threads", self.handles.len())
    }
}

impl Default for Team {
    fn default() -> Self {
        Team::new(1)
    }
}

impl Clone for Team {
    fn clone(&self) -> Self {
        Team::new(self.threads)
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        if let Some(w) = self.workers.take() {
            w.shared.quit.store(true, Ordering::SeqCst);
            w.shared.epoch.fetch_add(1, Ordering::SeqCst);
            w.shared.wake();
            for h in w.handles {
                // A worker catches the panics of its jobs, so it ends normally.
                let _ = h.join();
            }
        }
    }
}

/// A phase's job with its lifetime erased: only called for a chunk taken from a block of its
/// own phase, which keeps it alive (see [`Crew::for_each`]).
#[derive(Clone, Copy)]
struct Job(*const (dyn Fn(usize) + Sync));

// SAFETY: the pointee is `Sync`; the pointer is only dereferenced while its phase lasts.
unsafe impl Send for Job {}

/// What the calling thread and the workers share, for the team's life.
struct Shared {
    /// Incremented once per phase (and once to stop); workers wait for it to change.
    epoch: AtomicUsize,
    /// Chunks of the current phase finished.
    done: AtomicUsize,
    quit: AtomicBool,
    panicked: AtomicBool,
    /// The current phase: its number (low bits of `epoch`) and its job.
    job: Mutex<(u64, Option<Job>)>,
    /// Per thread, the chunks of its block not yet taken, tagged with the phase:
    /// `phase << 40 | first << 20 | end` (a worker that the system holds back for 2^24
    /// phases, hours of stepping, would be needed to confuse two phases).
    blocks: Vec<AtomicU64>,
    /// Workers asleep (or about to be) on `bell`.
    sleepers: AtomicUsize,
    sleep: Mutex<()>,
    bell: Condvar,
}

impl Shared {
    /// Wakes the sleeping workers (after `epoch` changed).
    fn wake(&self) {
        if self.sleepers.load(Ordering::SeqCst) > 0 {
            let _g = self.sleep.lock().unwrap_or_else(|e| e.into_inner());
            self.bell.notify_all();
        }
    }
}

/// The handle the phases are run through, inside [`Team::scope`]. Not `Sync`, so a job cannot
/// capture it and start a phase inside a phase.
pub struct Crew<'s> {
    threads: usize,
    shared: Option<&'s Shared>,
    _not_sync: PhantomData<std::cell::Cell<()>>,
}

/// The cores this process may use (1 if the system cannot say).
pub fn available_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |c| c.get())
}

/// Most chunks in one phase (20 bits of a block).
pub const MAX_CHUNKS: usize = (1 << 20) - 1;

impl Team {
    /// A team of `threads` threads (at least 1).
    pub fn new(threads: usize) -> Team {
        Team {
            threads: threads.max(1),
            workers: None,
        }
    }

    /// Number of threads.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `f` on the calling thread with a [`Crew`] to run parallel phases through (the
    /// workers are started the first time).
    pub fn scope<R>(&mut self, f: impl FnOnce(&Crew) -> R) -> R {
        if self.threads == 1 {
            return f(&Crew {
                threads: 1,
                shared: None,
                _not_sync: PhantomData,
            });
        }
        let threads = self.threads;
        let w = self.workers.get_or_insert_with(|| {
            let shared = Arc::new(Shared {
                epoch: AtomicUsize::new(0),
                done: AtomicUsize::new(0),
                quit: AtomicBool::new(false),
                panicked: AtomicBool::new(false),
                job: Mutex::new((0, None)),
                blocks: (0..threads).map(|_| AtomicU64::new(0)).collect(),
                sleepers: AtomicUsize::new(0),
                sleep: Mutex::new(()),
                bell: Condvar::new(),
            });
            let handles = (1..threads)
                .map(|t| {
                    let shared = shared.clone();
                    std::thread::Builder::new()
                        .name(format!("grainfall-{t}"))
                        .spawn(move || worker(&shared, t))
                })
                .collect::<std::io::Result<Vec<_>>>();
            match handles {
                Ok(handles) => Workers { shared, handles },
                // Without the threads the system refused, the phases run on the caller alone
                // (no worker is waited for, so the started ones are simply not needed).
                Err(_) => Workers {
                    shared,
                    handles: Vec::new(),
                },
            }
        });
        let shared: &Shared = &w.shared;
        f(&Crew {
            threads: w.handles.len() + 1,
            shared: (!w.handles.is_empty()).then_some(shared),
            _not_sync: PhantomData,
        })
    }
}

const PHASE_MASK: u64 = (1 << 24) - 1;
const FIELD: u64 = (1 << 20) - 1;

/// The block of chunks of `0..nchunks` that thread `t` of `threads` starts with, tagged with
/// `phase`.
#[inline]
fn block(phase: u64, t: usize, threads: usize, nchunks: usize) -> u64 {
    let (first, end) = (t * nchunks / threads, (t + 1) * nchunks / threads);
    (phase << 40) | ((first as u64) << 20) | end as u64
}

/// Takes the first (`front`) or last chunk left in a block of phase `phase`; None when the
/// block is empty or belongs to another phase.
#[inline]
fn take(b: &AtomicU64, phase: u64, front: bool) -> Option<usize> {
    let mut cur = b.load(Ordering::Acquire);
    loop {
        let (tag, first, end) = (cur >> 40, (cur >> 20) & FIELD, cur & FIELD);
        if tag != phase || first >= end {
            return None;
        }
        let (next, c) = if front {
            ((tag << 40) | ((first + 1) << 20) | end, first)
        } else {
            ((tag << 40) | (first << 20) | (end - 1), end - 1)
        };
        match b.compare_exchange_weak(cur, next, Ordering::AcqRel, Ordering::Acquire) {
            Ok(_) => return Some(c as usize),
            Err(now) => cur = now,
        }
    }
}

/// Thread `t`'s share of phase `phase`: its own block from the front, then what is left of the
/// others' from the back. Counts each chunk in `done` once it has run (or panicked).
fn run_share(shared: &Shared, phase: u64, t: usize, job: Job) {
    let n = shared.blocks.len();
    let run = |c: usize| {
        // SAFETY: chunk `c` of this phase was taken and is not yet counted done, so the phase
        // (and its job) is still running in `Crew::for_each`.
        let r = catch_unwind(AssertUnwindSafe(|| unsafe { (*job.0)(c) }));
        if r.is_err() {
            shared.panicked.store(true, Ordering::Release);
        }
        shared.done.fetch_add(1, Ordering::AcqRel);
    };
    while let Some(c) = take(&shared.blocks[t], phase, true) {
        run(c);
    }
    for o in 1..n {
        let b = &shared.blocks[(t + o) % n];
        while let Some(c) = take(b, phase, false) {
            run(c);
        }
    }
}

/// How a thread waits: it spins briefly (the usual wait is microseconds), then yields the core
/// on each try so that other work sharing it can run.
struct Backoff {
    tries: u32,
    yielding_since: Option<std::time::Instant>,
}

impl Backoff {
    fn new() -> Backoff {
        Backoff {
            tries: 0,
            yielding_since: None,
        }
    }

    /// Waits a little; returns how long it has been yielding.
    #[inline]
    fn snooze(&mut self) -> std::time::Duration {
        if self.tries < 2000 {
            self.tries += 1;
            std::hint::spin_loop();
            return std::time::Duration::ZERO;
        }
        let since = *self
            .yielding_since
            .get_or_insert_with(std::time::Instant::now);
        std::thread::yield_now();
        since.elapsed()
    }
}

/// Waits until `done()` holds (see [`Backoff`]).
#[inline]
pub(crate) fn wait_until(done: impl Fn() -> bool) {
    let mut b = Backoff::new();
    while !done() {
        b.snooze();
    }
}

/// How long a waiting worker spins and yields before it goes to sleep.
const AWAKE_WITHOUT_WORK: std::time::Duration = std::time::Duration::from_millis(1);

/// Waits for the next phase: spins, yields, then sleeps until woken.
fn wait_for_phase(shared: &Shared, seen: usize) {
    let changed = || shared.epoch.load(Ordering::SeqCst) != seen;
    let mut b = Backoff::new();
    while !changed() {
        if b.snooze() >= AWAKE_WITHOUT_WORK {
            let mut g = shared.sleep.lock().unwrap_or_else(|e| e.into_inner());
            shared.sleepers.fetch_add(1, Ordering::SeqCst);
            // Checked after counting itself a sleeper: a phase posted before this is seen
            // here, one posted after it finds the sleeper and rings (see `Shared::wake`).
            while !changed() {
                g = shared.bell.wait(g).unwrap_or_else(|e| e.into_inner());
            }
            shared.sleepers.fetch_sub(1, Ordering::SeqCst);
            return;
        }
    }
}

fn worker(shared: &Shared, t: usize) {
    let mut seen = 0usize;
    loop {
        wait_for_phase(shared, seen);
        seen = shared.epoch.load(Ordering::SeqCst);
        if shared.quit.load(Ordering::Acquire) {
            return;
        }
        let (phase, job) = *shared.job.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(job) = job {
            run_share(shared, phase, t, job);
        }
    }
}

impl Crew<'_> {
    /// Number of threads the phases run on.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Whether the phases run on the calling thread alone (a team of one).
    pub fn is_serial(&self) -> bool {
        self.shared.is_none()
    }

    /// Runs `f(c)` exactly once for every chunk `c` in `0..nchunks` (at most [`MAX_CHUNKS`]),
    /// spread over the team in contiguous blocks, and returns when all have run. A phase of
    /// one chunk runs on the calling thread alone.
    pub fn for_each(&self, nchunks: usize, f: &(dyn Fn(usize) + Sync)) {
        if nchunks <= 1 || self.shared.is_none() {
            return (0..nchunks).for_each(f);
        }
        self.for_each_led(nchunks, || {}, f)
    }

    /// As [`Crew::for_each`], but the calling thread first runs `lead` (which need not be
    /// `Send` or `Sync`: it runs on this thread alone, while the others start on the chunks)
    /// and then joins them. `lead` must not touch what the chunks touch.
    pub fn for_each_led(&self, nchunks: usize, lead: impl FnOnce(), f: &(dyn Fn(usize) + Sync)) {
        let shared = match self.shared {
            Some(s) if nchunks > 0 => s,
            _ => {
                lead();
                return (0..nchunks).for_each(f);
            }
        };
        assert!(nchunks <= MAX_CHUNKS, "too many chunks in a phase");
        // SAFETY (of the erased lifetime): workers call the job only for a chunk of this phase
        // that they took and have not yet counted done, and this function does not return (nor
        // unwind past the wait below) until every chunk is counted done.
        let job = Job(unsafe {
            std::mem::transmute::<*const (dyn Fn(usize) + Sync + '_), *const (dyn Fn(usize) + Sync)>(
                f,
            )
        });
        let epoch = {
            let mut slot = shared.job.lock().unwrap_or_else(|e| e.into_inner());
            let epoch = shared.epoch.load(Ordering::Acquire) + 1;
            let phase = epoch as u64 & PHASE_MASK;
            shared.done.store(0, Ordering::Release);
            for (t, b) in shared.blocks.iter().enumerate() {
                b.store(block(phase, t, self.threads, nchunks), Ordering::Release);
            }
            *slot = (phase, Some(job));
            epoch
        };
        shared.epoch.store(epoch, Ordering::SeqCst);
        shared.wake();
        // A panic in `lead` waits for the chunks (they borrow what this frame holds).
        let led = catch_unwind(AssertUnwindSafe(lead));
        run_share(shared, epoch as u64 & PHASE_MASK, 0, job);
        wait_until(|| shared.done.load(Ordering::Acquire) == nchunks);
        if shared.panicked.swap(false, Ordering::AcqRel) {
            panic!("a chunk of a parallel phase of the stepping panicked");
        }
        if let Err(e) = led {
            std::panic::resume_unwind(e);
        }
    }
}

/// A mutable slice that the phases of a team write in disjoint chunks. Crate-private: its
/// `chunk` is unsafe, and the public API has no `unsafe` in it.
pub(crate) struct Parts<'a, T> {
    ptr: *mut T,
    len: usize,
    _borrow: PhantomData<&'a mut [T]>,
}

// SAFETY: `Parts` hands out disjoint `&mut` chunks only (see `chunk`), like `chunks_mut`.
unsafe impl<T: Send> Send for Parts<'_, T> {}
unsafe impl<T: Send> Sync for Parts<'_, T> {}

impl<'a, T> Parts<'a, T> {
    /// Borrows `s` for chunked writing.
    pub(crate) fn new(s: &'a mut [T]) -> Parts<'a, T> {
        Parts {
            ptr: s.as_mut_ptr(),
            len: s.len(),
            _borrow: PhantomData,
        }
    }

    /// Chunk `c` of `size` elements (the last one may be shorter).
    ///
    /// # Safety
    /// No two chunks obtained with the same `c` and `size` may be alive at once; inside
    /// [`Crew::for_each`], call it only with the chunk index the job was given.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    pub(crate) unsafe fn chunk(&self, c: usize, size: usize) -> &mut [T] {
        let start = (c * size).min(self.len);
        let end = (start + size).min(self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(start), end - start)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_led_phase_runs_its_lead_once_on_the_caller_and_every_chunk_once() {
        for threads in 1..=3 {
            for nchunks in [0, 1, 2, 37] {
                let mut out = vec![0u32; 37 * 4];
                let caller = std::thread::current().id();
                let mut led_on = Vec::new();
                Team::new(threads).scope(|crew| {
                    for _ in 0..20 {
                        let parts = Parts::new(&mut out);
                        crew.for_each_led(
                            nchunks,
                            || led_on.push(std::thread::current().id()),
                            &|c| {
                                // SAFETY: `c` is this job's own chunk.
                                for v in unsafe { parts.chunk(c, 4) } {
                                    *v += 1;
                                }
                            },
                        );
                    }
                });
                assert_eq!(
                    led_on,
                    vec![caller; 20],
                    "threads {threads}, {nchunks} chunks"
                );
                let ran = out.iter().filter(|&&v| v == 20).count();
                assert_eq!(ran, 4 * nchunks, "threads {threads}, {nchunks} chunks");
                assert!(out.iter().all(|&v| v == 0 || v == 20));
            }
        }
    }

    #[test]
    fn a_panic_in_the_lead_reaches_the_caller_after_the_chunks() {
        let done = AtomicUsize::new(0);
        let r = catch_unwind(AssertUnwindSafe(|| {
            Team::new(2).scope(|crew| {
                crew.for_each_led(8, || panic!("lead"), &|_| {
                    done.fetch_add(1, Ordering::SeqCst);
                })
            })
        }));
        assert!(r.is_err());
        assert_eq!(done.load(Ordering::SeqCst), 8);
    }

    #[test]
    fn every_chunk_runs_once_for_any_team() {
        for threads in 1..=4 {
            let mut out = vec![0u32; 1000];
            Team::new(threads).scope(|crew| {
                for round in 0..50u32 {
                    let parts = Parts::new(&mut out);
                    crew.for_each(37, &|c| {
                        // SAFETY: `c` is this job's own chunk.
                        for v in unsafe { parts.chunk(c, 28) } {
                            *v += round + 1;
                        }
                    });
                }
            });
            let want: u32 = (1..=50).sum();
            assert!(out.iter().all(|&v| v == want), "threads {threads}");
        }
    }

    #[test]
    fn a_team_sleeps_between_runs_wakes_for_the_next_and_stops_when_dropped() {
        let mut team = Team::new(3);
        let mut out = vec![0u32; 100];
        for _ in 0..5 {
            team.scope(|crew| {
                let parts = Parts::new(&mut out);
                crew.for_each(10, &|c| {
                    // SAFETY: `c` is this job's own chunk.
                    for v in unsafe { parts.chunk(c, 10) } {
                        *v += 1;
                    }
                });
            });
            // The workers go to sleep after a millisecond without work.
            let w = team.workers.as_ref().expect("workers started");
            let t0 = std::time::Instant::now();
            while w.shared.sleepers.load(Ordering::SeqCst) < 2 {
                assert!(
                    t0.elapsed().as_secs() < 10,
                    "the workers never went to sleep"
                );
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
        assert!(out.iter().all(|&v| v == 5));
        // Joins the workers: returns only if they stop.
        drop(team);
    }

    #[test]
    fn a_panic_in_a_job_reaches_the_caller() {
        let r = catch_unwind(|| {
            Team::new(2).scope(|crew| {
                crew.for_each(8, &|c| {
                    if c == 7 {
                        panic!("chunk 7");
                    }
                })
            })
        });
        assert!(r.is_err());
    }
}
