//! Where a step's pass over the sphere pairs and the gather spends its time, thread by thread
//! (`bench --chunk-times`): each chunk of the pair list and of the spheres timed by the thread
//! that runs it, the sphere–wall pairs the leading thread runs first, and what a thread of a
//! team spends inside the pass outside any chunk (waiting for chunks another thread has not
//! finished, claiming, stealing). It reads the clock and changes no bits; on, it costs two
//! clock reads per chunk (tens of nanoseconds against chunks of a few microseconds); off,
//! nothing. Timed are the dense passes (one thread's interleave, a team's shares); a team in
//! a dilute state, which runs the pairs and the gather as two plain phases, is not.
//!
//! Why it exists: a team's rate says how much two threads gain, not why they gain less than
//! twice. Comparing each chunk's time with the same chunk's on one thread tells a slower thread
//! (every chunk it runs slower, as when the host slows its CPU) from a costly boundary (the
//! chunks that read the other share's spheres slower) and from waiting.

use serde::Serialize;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::time::Instant;

/// One thread's sums, written only by that thread (on lines of their own, so that two threads
/// timing their chunks do not share a line).
#[derive(Debug, Default)]
#[repr(align(128))]
struct ThreadSums {
    /// Per chunk of the list: nanoseconds, runs.
    pair_ns: Vec<AtomicU64>,
    pair_runs: Vec<AtomicU64>,
    /// Per chunk of spheres: nanoseconds, runs.
    gather_ns: Vec<AtomicU64>,
    gather_runs: Vec<AtomicU64>,
    /// The sphere–wall pairs and what the gather needs of them (the leading thread's).
    walls_ns: AtomicU64,
    /// Inside a team's pass (from joining it to leaving it).
    inside_ns: AtomicU64,
}

/// Room past the end of each per-chunk column, so that one thread's columns never end on a
/// line where another thread's begin.
const PAD: usize = 16;

fn grow(v: &mut Vec<AtomicU64>, n: usize) {
    if v.len() < n + PAD {
        v.resize_with(n + PAD, Default::default);
    }
}

/// The clock of a simulation's passes: see the module's documentation. A clone starts empty.
#[derive(Debug)]
pub struct ChunkClock {
    origin: Instant,
    threads: Vec<ThreadSums>,
    /// Passes timed, and their nanoseconds on the leading thread (from its start to the last
    /// thread leaving).
    passes: AtomicU64,
    pass_ns: AtomicU64,
    /// Chunks of the list and of the spheres the columns have room for (the most seen).
    pair_chunks: usize,
    sphere_chunks: usize,
}

impl Default for ChunkClock {
    fn default() -> Self {
        ChunkClock {
            origin: Instant::now(),
            threads: Vec::new(),
            passes: AtomicU64::new(0),
            pass_ns: AtomicU64::new(0),
            pair_chunks: 0,
            sphere_chunks: 0,
        }
    }
}

impl Clone for ChunkClock {
    fn clone(&self) -> Self {
        ChunkClock::default()
    }
}

impl ChunkClock {
    /// Room for a pass of `threads` threads over `pair_chunks` chunks of the list and
    /// `sphere_chunks` of spheres (columns only grow: a rebuild that shortens the list keeps
    /// the sums of the chunks past its end).
    pub(super) fn fit(&mut self, threads: usize, pair_chunks: usize, sphere_chunks: usize) {
        if self.threads.len() < threads {
            self.threads.resize_with(threads, Default::default);
        }
        self.pair_chunks = self.pair_chunks.max(pair_chunks);
        self.sphere_chunks = self.sphere_chunks.max(sphere_chunks);
        for t in &mut self.threads {
            grow(&mut t.pair_ns, self.pair_chunks);
            grow(&mut t.pair_runs, self.pair_chunks);
            grow(&mut t.gather_ns, self.sphere_chunks);
            grow(&mut t.gather_runs, self.sphere_chunks);
        }
    }

    /// Nanoseconds since the clock was made.
    pub(super) fn now(&self) -> u64 {
        self.origin.elapsed().as_nanos() as u64
    }

    /// Runs `f`, chunk `ch` of the list, on thread `t`: timed where there is a clock.
    #[inline]
    pub(super) fn pair(clock: Option<&Self>, t: usize, ch: usize, f: impl FnOnce()) {
        Self::timed(clock, t, ch, f, |s| (&s.pair_ns, &s.pair_runs))
    }

    /// Runs `f`, the gather of chunk `c` of the spheres, on thread `t`: timed where there is a
    /// clock.
    #[inline]
    pub(super) fn gather(clock: Option<&Self>, t: usize, c: usize, f: impl FnOnce()) {
        Self::timed(clock, t, c, f, |s| (&s.gather_ns, &s.gather_runs))
    }

    /// Runs `f` on thread `t`, adding its time and one run to entry `c` of the columns `cols`
    /// picks from the thread's sums, where there is a clock.
    #[inline]
    fn timed(
        clock: Option<&Self>,
        t: usize,
        c: usize,
        f: impl FnOnce(),
        cols: fn(&ThreadSums) -> (&Vec<AtomicU64>, &Vec<AtomicU64>),
    ) {
        match clock {
            Some(k) => {
                let from = k.now();
                f();
                let (ns, runs) = cols(&k.threads[t]);
                ns[c].fetch_add(k.now().saturating_sub(from), Relaxed);
                runs[c].fetch_add(1, Relaxed);
            }
            None => f(),
        }
    }

    /// Thread `t` ran the sphere–wall pairs from `from` until now.
    pub(super) fn walls(&self, t: usize, from: u64) {
        self.threads[t]
            .walls_ns
            .fetch_add(self.now().saturating_sub(from), Relaxed);
    }

    /// Thread `t` was inside a team's pass from `from` until now.
    pub(super) fn inside(&self, t: usize, from: u64) {
        self.threads[t]
            .inside_ns
            .fetch_add(self.now().saturating_sub(from), Relaxed);
    }

    /// A pass that began at `from` ended now.
    pub(super) fn pass(&self, from: u64) {
        self.passes.fetch_add(1, Relaxed);
        self.pass_ns
            .fetch_add(self.now().saturating_sub(from), Relaxed);
    }

    /// What the clock has summed so far.
    pub fn report(&self) -> ChunkTimes {
        let passes = self.passes.load(Relaxed);
        let per_pass = |ns: u64| ns as f64 / 1e3 / passes.max(1) as f64;
        let sum = |v: &[AtomicU64]| v.iter().map(|a| a.load(Relaxed)).sum::<u64>();
        let mean_us = |ns: u64, runs: u64| (runs > 0).then(|| ns as f64 / 1e3 / runs as f64);
        let threads = self
            .threads
            .iter()
            .map(|s| {
                let (pn, pr) = (sum(&s.pair_ns), sum(&s.pair_runs));
                let (gn, gr) = (sum(&s.gather_ns), sum(&s.gather_runs));
                let inside = s.inside_ns.load(Relaxed);
                ThreadTimes {
                    pair_chunks_per_pass: pr as f64 / passes.max(1) as f64,
                    pair_chunk_us: mean_us(pn, pr),
                    gather_chunks_per_pass: gr as f64 / passes.max(1) as f64,
                    gather_chunk_us: mean_us(gn, gr),
                    walls_us_per_pass: per_pass(s.walls_ns.load(Relaxed)),
                    outside_chunks_us_per_pass: (inside > 0)
                        .then(|| per_pass(inside.saturating_sub(pn + gn))),
                }
            })
            .collect();
        let rows = |n: usize,
                    ns: &dyn Fn(&ThreadSums) -> &[AtomicU64],
                    runs: &dyn Fn(&ThreadSums) -> &[AtomicU64]| {
            (0..n)
                .map(|c| {
                    let by: Vec<(u64, u64)> = self
                        .threads
                        .iter()
                        .map(|s| (ns(s)[c].load(Relaxed), runs(s)[c].load(Relaxed)))
                        .collect();
                    let (total_ns, total_runs) =
                        by.iter().fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
                    ChunkTime {
                        us: mean_us(total_ns, total_runs),
                        runs: total_runs,
                        most_by: by
                            .iter()
                            .enumerate()
                            .max_by_key(|(_, b)| b.1)
                            .filter(|(_, b)| b.1 > 0)
                            .map(|(t, _)| t),
                    }
                })
                .collect()
        };
        ChunkTimes {
            passes,
            pass_us: per_pass(self.pass_ns.load(Relaxed)),
            threads,
            pair_chunks: rows(self.pair_chunks, &|s| &s.pair_ns, &|s| &s.pair_runs),
            sphere_chunks: rows(self.sphere_chunks, &|s| &s.gather_ns, &|s| &s.gather_runs),
        }
    }
}

/// The times of a run's passes ([`ChunkClock::report`]): per thread, and per chunk.
#[derive(Clone, Debug, Serialize)]
pub struct ChunkTimes {
    /// Passes timed (one per step).
    pub passes: u64,
    /// Mean wall time of a pass on the leading thread (the sphere–wall pairs, then the pairs
    /// and the gather until the last thread leaves), µs.
    pub pass_us: f64,
    /// Per thread, the leading one first.
    pub threads: Vec<ThreadTimes>,
    /// Per chunk of the pair list, in list order.
    pub pair_chunks: Vec<ChunkTime>,
    /// Per chunk of spheres (the gather's), in sphere order.
    pub sphere_chunks: Vec<ChunkTime>,
}

/// One thread's part of the passes.
#[derive(Clone, Debug, Serialize)]
pub struct ThreadTimes {
    /// Chunks of the pair list it ran, per pass.
    pub pair_chunks_per_pass: f64,
    /// Their mean time, µs.
    pub pair_chunk_us: Option<f64>,
    /// Chunks of spheres it gathered, per pass.
    pub gather_chunks_per_pass: f64,
    /// Their mean time, µs.
    pub gather_chunk_us: Option<f64>,
    /// The sphere–wall pairs and what the gather needs of them, µs per pass (the leading
    /// thread's; 0 for the others).
    pub walls_us_per_pass: f64,
    /// Inside a team's pass but in no chunk (waiting, claiming, stealing), µs per pass; none
    /// on one thread.
    pub outside_chunks_us_per_pass: Option<f64>,
}

/// One chunk's mean time over the passes.
#[derive(Clone, Debug, Serialize)]
pub struct ChunkTime {
    /// Mean time per run, µs (none if it never ran).
    pub us: Option<f64>,
    /// Runs (one per pass while the list had the chunk).
    pub runs: u64,
    /// The thread that ran it most often.
    pub most_by: Option<usize>,
}
