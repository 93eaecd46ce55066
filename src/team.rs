//! A fixed team of threads for the stepping, in the style of an OpenMP parallel region.
//!
//! A step has a few short phases (drift, contact forces, gather and kick) of well under a
//! millisecond each. A work-stealing pool hands every phase out afresh, and on a small machine
//! its hand-offs cost more than the second core brings (measured: two rayon threads ran at
//! 0.9–1.3x of one). The team instead starts its threads once per [`Team::scope`] (one
//! `Simulation::run`), gives each thread the same contiguous block of chunks in every phase
//! (so a thread keeps touching the same spheres and contacts, which stay in its core's cache),
//! and separates phases with a spinning barrier that yields the core after a short while, so a
//! team that shares its cores with other work does not starve it.
//!
//! Results never depend on the team: a phase is a list of chunks fixed by the data, each chunk
//! writes only its own outputs, and whatever is summed over chunks is summed in chunk order
//! afterwards.

use std::marker::PhantomData;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// A team of `threads` threads (the calling thread is one of them).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Team {
    threads: usize,
}

impl Default for Team {
    fn default() -> Self {
        Team { threads: 1 }
    }
}

type Job<'a> = &'a (dyn Fn(usize) + Sync);

/// What the calling thread and the workers share while a scope lasts.
struct Shared {
    /// Incremented once per phase; workers wait for it to change.
    epoch: AtomicUsize,
    /// Workers still busy with the current phase.
    busy: AtomicUsize,
    quit: AtomicBool,
    panicked: AtomicBool,
    /// The current phase: its job (lifetime erased; valid until `busy` reaches zero) and its
    /// number of chunks.
    job: Mutex<Option<(Job<'static>, usize)>>,
}

/// The handle the phases are run through, inside [`Team::scope`].
pub struct Crew<'s> {
    threads: usize,
    shared: Option<&'s Shared>,
}

impl Team {
    /// A team of `threads` threads (at least 1).
    pub fn new(threads: usize) -> Team {
        Team {
            threads: threads.max(1),
        }
    }

    /// Number of threads.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Starts the workers, runs `f` on the calling thread with a [`Crew`] to run phases
    /// through, and stops the workers when `f` returns.
    pub fn scope<R>(&self, f: impl FnOnce(&Crew) -> R) -> R {
        if self.threads == 1 {
            return f(&Crew {
                threads: 1,
                shared: None,
            });
        }
        let shared = Shared {
            epoch: AtomicUsize::new(0),
            busy: AtomicUsize::new(0),
            quit: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
            job: Mutex::new(None),
        };
        let threads = self.threads;
        std::thread::scope(|s| {
            for t in 1..threads {
                let shared = &shared;
                s.spawn(move || worker(shared, t, threads));
            }
            // Stops the workers even if `f` panics, so the scope can end.
            struct Stop<'a>(&'a Shared);
            impl Drop for Stop<'_> {
                fn drop(&mut self) {
                    self.0.quit.store(true, Ordering::Release);
                    self.0.epoch.fetch_add(1, Ordering::Release);
                }
            }
            let _stop = Stop(&shared);
            f(&Crew {
                threads,
                shared: Some(&shared),
            })
        })
    }
}

/// The chunks of `0..nchunks` that thread `t` of `threads` runs: a contiguous block.
#[inline]
fn block(t: usize, threads: usize, nchunks: usize) -> std::ops::Range<usize> {
    (t * nchunks / threads)..((t + 1) * nchunks / threads)
}

/// Waits until `done()` holds: spins briefly (the usual wait is microseconds), then yields the
/// core on each try so that other work sharing it can run.
#[inline]
fn wait_until(done: impl Fn() -> bool) {
    let mut spins = 0u32;
    while !done() {
        if spins < 2000 {
            std::hint::spin_loop();
            spins += 1;
        } else {
            std::thread::yield_now();
        }
    }
}

fn worker(shared: &Shared, t: usize, threads: usize) {
    let mut seen = 0usize;
    loop {
        wait_until(|| shared.epoch.load(Ordering::Acquire) != seen);
        seen = shared.epoch.load(Ordering::Acquire);
        if shared.quit.load(Ordering::Acquire) {
            return;
        }
        let job = *shared.job.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((job, nchunks)) = job {
            let r = catch_unwind(AssertUnwindSafe(|| {
                for c in block(t, threads, nchunks) {
                    job(c);
                }
            }));
            if r.is_err() {
                shared.panicked.store(true, Ordering::Release);
            }
        }
        shared.busy.fetch_sub(1, Ordering::AcqRel);
    }
}

impl Crew<'_> {
    /// Number of threads in the team.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `f(c)` exactly once for every chunk `c` in `0..nchunks`, spread over the team in
    /// contiguous blocks, and returns when all have run.
    pub fn for_each(&self, nchunks: usize, f: &(dyn Fn(usize) + Sync)) {
        let Some(shared) = self.shared else {
            (0..nchunks).for_each(f);
            return;
        };
        // SAFETY: the job is only called by workers before they decrement `busy`, and this
        // function does not return (nor unwind past the wait below) until `busy` is zero, so
        // the erased borrow never outlives `f`.
        let job: Job<'static> = unsafe { std::mem::transmute::<Job<'_>, Job<'static>>(f) };
        *shared.job.lock().unwrap_or_else(|e| e.into_inner()) = Some((job, nchunks));
        shared.busy.store(self.threads - 1, Ordering::Release);
        shared.epoch.fetch_add(1, Ordering::AcqRel);
        let mine = catch_unwind(AssertUnwindSafe(|| {
            for c in block(0, self.threads, nchunks) {
                f(c);
            }
        }));
        wait_until(|| shared.busy.load(Ordering::Acquire) == 0);
        *shared.job.lock().unwrap_or_else(|e| e.into_inner()) = None;
        if let Err(e) = mine {
            std::panic::resume_unwind(e);
        }
        if shared.panicked.load(Ordering::Acquire) {
            panic!("a worker thread of the stepping panicked");
        }
    }
}

/// A mutable slice that the phases of a team write in disjoint chunks.
pub struct Parts<'a, T> {
    ptr: *mut T,
    len: usize,
    _borrow: PhantomData<&'a mut [T]>,
}

// SAFETY: `Parts` hands out disjoint `&mut` chunks only (see `chunk`), like `chunks_mut`.
unsafe impl<T: Send> Send for Parts<'_, T> {}
unsafe impl<T: Send> Sync for Parts<'_, T> {}

impl<'a, T> Parts<'a, T> {
    /// Borrows `s` for chunked writing.
    pub fn new(s: &'a mut [T]) -> Parts<'a, T> {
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
    pub unsafe fn chunk(&self, c: usize, size: usize) -> &mut [T] {
        let start = (c * size).min(self.len);
        let end = (start + size).min(self.len);
        std::slice::from_raw_parts_mut(self.ptr.add(start), end - start)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
