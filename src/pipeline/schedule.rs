//! How a step's sphere pairs and gather are scheduled over the threads: on one thread
//! interleaved ([`interleave`]), on a team in one share per thread ([`Shares`]). Every chunk
//! does the same work whoever runs it and whenever, so the schedule never changes the bits;
//! what it must keep is the order between the chunks of pairs that read a sphere and the
//! gather of the sphere's chunk, which moves it.

use super::{CONTACT_CHUNK, PARTICLE_CHUNK};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};

/// A job of chunks run one by one (the pair kernel's chunks of the list, the gather's of the
/// spheres).
pub(super) trait RunChunk: Sync {
    /// Chunk `c`, once.
    fn run(&self, c: usize);
}

impl RunChunk for super::forces::ContactJob<'_, super::forces::PairCtx> {
    fn run(&self, c: usize) {
        super::forces::ContactJob::run(self, c)
    }
}

impl RunChunk for super::gather::GatherJob<'_> {
    fn run(&self, c: usize) {
        super::gather::GatherJob::run(self, c)
    }
}

/// For each chunk of `n` spheres, the range of the chunks of the pair list (`pair_i`,
/// `pair_j`) that hold a pair of one of its spheres, as i or as j: the first, and 1 + the
/// last; (u32::MAX, 0) where none does.
pub(super) fn readers(pair_i: &[u32], pair_j: &[u32], n: usize, out: &mut Vec<(u32, u32)>) {
    out.clear();
    out.resize(n.div_ceil(PARTICLE_CHUNK), (u32::MAX, 0));
    for (k, (&i, &j)) in pair_i.iter().zip(pair_j).enumerate() {
        let ch = (k / CONTACT_CHUNK) as u32;
        for s in [i, j] {
            let r = &mut out[s as usize / PARTICLE_CHUNK];
            *r = (r.0.min(ch), r.1.max(ch + 1));
        }
    }
}

/// The sphere pairs' kernel and the gather on this thread, interleaved, for the first
/// `gather_chunks` chunks of the `n` spheres and the first `pair_chunks` chunks of the list
/// (those that hold a pair of one of those spheres as i): before chunk c of the spheres is
/// gathered, the kernel has run every chunk of the list that holds a pair of a sphere up to the
/// chunk's last (the list `pair_i` is sorted by i with i < j: then every pair of those spheres,
/// as i or as j, is done), and no pair of a later chunk reads a sphere the gather has moved.
/// The same chunks do the same work as on a team.
pub(super) fn interleave(
    pair_job: &impl RunChunk,
    gather: &impl RunChunk,
    pair_i: &[u32],
    n: usize,
    gather_chunks: usize,
    pair_chunks: usize,
) {
    let mut next = 0;
    for c in 0..gather_chunks {
        let end = ((c + 1) * PARTICLE_CHUNK).min(n) as u32;
        let needed = pair_i.partition_point(|&i| i < end);
        while next < pair_chunks && next * CONTACT_CHUNK < needed {
            pair_job.run(next);
            next += 1;
        }
        gather.run(c);
    }
    (next..pair_chunks).for_each(|ch| pair_job.run(ch));
}

/// How much of the list the leader's share moves to the others' from one pass to the next,
/// towards balance (see [`Shares::next_bias`]).
const BIAS_STEP: f64 = 0.004;

/// How far one share of a team has gone through its chunks of the pair list (see
/// [`Shares`]), on a cache-line pair of its own: its thread writes it while the others read
/// it.
#[derive(Debug, Default)]
#[repr(align(128))]
struct Progress(AtomicUsize);

/// The shares of a team's pass over the pairs and the gather: share t runs the chunks
/// `pairs[t]..pairs[t + 1]` of the list and gathers the chunks `spheres[t]..spheres[t + 1]` of
/// the spheres, each chunk of spheres as soon as the gather is published (after the
/// sphere–wall pairs, which the gather sums and which read the spheres) and every chunk of
/// the list that reads one of its spheres (see [`readers`]) is done, whichever share
/// runs it; chunks of pairs meanwhile. So no pair reads a sphere the gather has moved, and
/// every result a gather sums is in.
///
/// The last share runs its pairs in list order, so it gathers each chunk of spheres right after
/// their pairs, whose results are still in its core's cache; the others run theirs from last to
/// first, so that the pairs that read a later share's spheres (which sit mostly at the end of
/// a share, the list being sorted by i along a space-filling curve) are done first, and gather
/// after. A share waits only on earlier ones (a sphere's pairs have no later sphere as i) and
/// on the gather being published, so the pass ends.
pub(super) struct Shares<'a> {
    pairs: Vec<usize>,
    spheres: Vec<usize>,
    readers: &'a [(u32, u32)],
    progress: Vec<Progress>,
    /// Whether a thread has taken the share.
    claimed: Vec<AtomicBool>,
    /// Shares finished (or given up after a panic).
    finished: AtomicUsize,
    /// The gather (a `G` of [`Shares::lead`]), once the sphere–wall pairs are done; it
    /// outlives every share that reads it.
    gather: AtomicPtr<()>,
    /// Set when the leader panicked: the shares stop.
    poisoned: AtomicBool,
    /// When each share finished, ns after `start`.
    ends: Vec<AtomicU64>,
    start: std::time::Instant,
}

impl Shares<'_> {
    /// `threads` shares of the list `pair_i` (sorted by i, `chunks` chunks of it) for `n`
    /// spheres, cut at chunks of spheres: of about equal parts, but for the first share (the
    /// leader's, who also runs the sphere–wall pairs), which is smaller by `bias` times the
    /// list.
    pub(super) fn new<'a>(
        threads: usize,
        pair_i: &[u32],
        chunks: usize,
        n: usize,
        readers: &'a [(u32, u32)],
        bias: f64,
    ) -> Shares<'a> {
        let np = pair_i.len();
        let sphere_chunks = n.div_ceil(PARTICLE_CHUNK);
        let mut spheres = vec![0; threads + 1];
        let mut pairs = vec![0; threads + 1];
        for t in 1..threads {
            // The others share what the first does not take.
            let first = 1.0 / threads as f64 - bias;
            let f = first + (1.0 - first) * (t - 1) as f64 / (threads - 1) as f64;
            let cut = (f.clamp(0.0, 1.0) * np as f64) as usize;
            let s = pair_i.get(cut).map_or(n, |&i| i as usize);
            spheres[t] = (s / PARTICLE_CHUNK).clamp(spheres[t - 1], sphere_chunks);
            let first = pair_i.partition_point(|&i| (i as usize) < spheres[t] * PARTICLE_CHUNK);
            pairs[t] = first.div_ceil(CONTACT_CHUNK).clamp(pairs[t - 1], chunks);
        }
        spheres[threads] = sphere_chunks;
        pairs[threads] = chunks;
        Shares {
            pairs,
            spheres,
            readers,
            progress: (0..threads).map(|_| Progress::default()).collect(),
            claimed: (0..threads).map(|_| AtomicBool::new(false)).collect(),
            finished: AtomicUsize::new(0),
            gather: AtomicPtr::new(std::ptr::null_mut()),
            poisoned: AtomicBool::new(false),
            ends: (0..threads).map(|_| Default::default()).collect(),
            start: std::time::Instant::now(),
        }
    }

    /// The leader's share's bias for the next pass (see [`Shares::new`]), from this pass's:
    /// a step towards the first share finishing with the last of the others.
    pub(super) fn next_bias(&self, bias: f64) -> f64 {
        let end = |t: usize| self.ends[t].load(Ordering::Acquire);
        let others = (1..self.ends.len()).map(end).max().unwrap_or(0);
        let step = if end(0) > others {
            BIAS_STEP
        } else {
            -BIAS_STEP
        };
        (bias + step).clamp(-0.5, 0.5)
    }

    /// Whether share `u` runs its pairs from last to first.
    fn backwards(&self, u: usize) -> bool {
        u + 1 < self.progress.len()
    }

    /// Whether every chunk of the list that reads a sphere of chunk `c` is done.
    fn pairs_done(&self, c: usize) -> bool {
        let (first, end) = self.readers[c];
        let (first, end) = (first as usize, end as usize);
        self.progress.iter().enumerate().all(|(u, p)| {
            let (lo, hi) = (self.pairs[u], self.pairs[u + 1]);
            // How many of its chunks the share must have run: up to the last reader, or
            // (backwards) down to the first.
            let need = if end <= lo || first >= hi {
                0
            } else if self.backwards(u) {
                hi - first.max(lo)
            } else {
                end.min(hi) - lo
            };
            need == 0 || p.0.load(Ordering::Acquire) >= need
        })
    }

    /// Runs share `t` if no thread has taken it yet.
    pub(super) fn take<G: RunChunk>(&self, t: usize, pair_job: &impl RunChunk) {
        if self.claimed[t].swap(true, Ordering::AcqRel) {
            return;
        }
        // Counted finished however it ends; after a panic also counted done, so that no
        // other share waits for it forever (the phase then reports the panic).
        struct Finish<'s, 'a>(&'s Shares<'a>, usize);
        impl Drop for Finish<'_, '_> {
            fn drop(&mut self) {
                if std::thread::panicking() {
                    self.0.progress[self.1]
                        .0
                        .store(usize::MAX, Ordering::Release);
                }
                let ns = self.0.start.elapsed().as_nanos() as u64;
                self.0.ends[self.1].store(ns, Ordering::Release);
                self.0.finished.fetch_add(1, Ordering::AcqRel);
            }
        }
        let _finish = Finish(self, t);
        let (p0, p1) = (self.pairs[t], self.pairs[t + 1]);
        let back = self.backwards(t);
        let pair_step = |done: &mut usize| {
            let ch = if back { p1 - 1 - *done } else { p0 + *done };
            pair_job.run(ch);
            *done += 1;
            self.progress[t].0.store(*done, Ordering::Release);
        };
        let mut done = 0;
        let (c0, c1) = (self.spheres[t], self.spheres[t + 1]);
        // The chunks of spheres not yet gathered, from `c` on (any ready one goes next: the
        // order of the gathers does not change what each writes).
        let mut gathered = vec![false; c1 - c0];
        let mut c = c0;
        let next_ready = |c: usize, gathered: &[bool]| {
            (c..c1).find(|&d| !gathered[d - c0] && self.pairs_done(d))
        };
        while c < c1 {
            let gather = self.gather.load(Ordering::Acquire);
            if self.poisoned.load(Ordering::Acquire) {
                return;
            }
            let ready = if gather.is_null() {
                None
            } else {
                next_ready(c, &gathered)
            };
            if let Some(d) = ready {
                // SAFETY: published by `lead`, which keeps it alive until every share is
                // finished.
                unsafe { (*(gather as *const G)).run(d) };
                gathered[d - c0] = true;
                while c < c1 && gathered[c - c0] {
                    c += 1;
                }
            } else if done < p1 - p0 {
                pair_step(&mut done);
            } else {
                crate::team::wait_until(|| {
                    self.poisoned.load(Ordering::Acquire)
                        || (!self.gather.load(Ordering::Acquire).is_null()
                            && next_ready(c, &gathered).is_some())
                });
            }
        }
        while done < p1 - p0 {
            pair_step(&mut done);
        }
    }

    /// The leader's part, on the calling thread: `walls` (the sphere–wall pairs and what
    /// builds the gather), then the gather published, then share 0 and any share no thread
    /// has taken; returns once every share is finished, so the gather outlives them.
    /// The leader's and the others' `G` must be the same type.
    pub(super) fn lead<G: RunChunk>(&self, pair_job: &impl RunChunk, walls: impl FnOnce() -> G) {
        struct Poison<'s, 'a>(&'s Shares<'a>);
        impl Drop for Poison<'_, '_> {
            fn drop(&mut self) {
                if std::thread::panicking() {
                    self.0.poisoned.store(true, Ordering::Release);
                }
            }
        }
        let poison = Poison(self);
        let gather = walls();
        self.gather
            .store(&gather as *const G as *mut (), Ordering::Release);
        drop(poison);
        // Declared after `gather`, so dropped before it: if a share of the leader's panics,
        // the shares stop, none starts any more, and those running end before the gather
        // goes.
        struct Stop<'s, 'a>(&'s Shares<'a>);
        impl Drop for Stop<'_, '_> {
            fn drop(&mut self) {
                let s = self.0;
                if std::thread::panicking() {
                    s.poisoned.store(true, Ordering::Release);
                    for c in &s.claimed {
                        if !c.swap(true, Ordering::AcqRel) {
                            s.finished.fetch_add(1, Ordering::AcqRel);
                        }
                    }
                }
                crate::team::wait_until(|| s.finished.load(Ordering::Acquire) == s.progress.len());
            }
        }
        let _stop = Stop(self);
        for t in 0..self.progress.len() {
            self.take::<G>(t, pair_job);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::team::Team;
    use rand::{RngExt, SeedableRng};

    /// Records the order of the chunks and checks it as they run: no chunk of pairs after
    /// the gather of a sphere it reads, no gather before every pair of its spheres.
    struct Check<'a> {
        pair_i: &'a [u32],
        pair_j: &'a [u32],
        pairs_done: Vec<AtomicBool>,
        gathered: Vec<AtomicBool>,
        runs: AtomicUsize,
    }

    impl Check<'_> {
        fn chunk_of(s: u32) -> usize {
            s as usize / PARTICLE_CHUNK
        }
    }

    struct Pairs<'c, 'a>(&'c Check<'a>);
    struct Gather<'c, 'a>(&'c Check<'a>);

    impl RunChunk for Pairs<'_, '_> {
        fn run(&self, ch: usize) {
            let c = self.0;
            let lo = ch * CONTACT_CHUNK;
            let hi = (lo + CONTACT_CHUNK).min(c.pair_i.len());
            for k in lo..hi {
                for s in [c.pair_i[k], c.pair_j[k]] {
                    assert!(
                        !c.gathered[Check::chunk_of(s)].load(Ordering::SeqCst),
                        "pair chunk {ch} ran after the gather of sphere {s}"
                    );
                }
            }
            // A chunk of pairs takes a while, as the kernel's do, so that the shares overlap.
            let t0 = std::time::Instant::now();
            while t0.elapsed() < std::time::Duration::from_micros(30) {
                std::hint::spin_loop();
            }
            assert!(
                !c.pairs_done[ch].swap(true, Ordering::SeqCst),
                "pair chunk {ch} twice"
            );
            c.runs.fetch_add(1, Ordering::SeqCst);
        }
    }

    impl RunChunk for Gather<'_, '_> {
        fn run(&self, g: usize) {
            let c = self.0;
            for k in 0..c.pair_i.len() {
                if [c.pair_i[k], c.pair_j[k]]
                    .iter()
                    .any(|&s| Check::chunk_of(s) == g)
                {
                    assert!(
                        c.pairs_done[k / CONTACT_CHUNK].load(Ordering::SeqCst),
                        "sphere chunk {g} gathered before pair {k}"
                    );
                }
            }
            assert!(
                !c.gathered[g].swap(true, Ordering::SeqCst),
                "sphere chunk {g} twice"
            );
            c.runs.fetch_add(1, Ordering::SeqCst);
        }
    }

    /// A half list sorted by i of `n` spheres, mostly near neighbours and some far ones
    /// (where a space-filling curve jumps).
    fn list(n: usize, seed: u64) -> (Vec<u32>, Vec<u32>) {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut pairs = Vec::new();
        for i in 0..n as u32 {
            for _ in 0..rng.random_range(0..6) {
                let far = rng.random_bool(0.05);
                let reach = if far { n as u32 } else { 40 };
                let j = i + 1 + rng.random_range(0..reach);
                if (j as usize) < n {
                    pairs.push((i, j));
                }
            }
        }
        pairs.sort();
        pairs.dedup();
        pairs.into_iter().unzip()
    }

    /// On teams of 1 to 4, with every bias: each chunk of pairs and of spheres runs once, in
    /// an order that keeps every pair before the gather of its spheres, and after none.
    #[test]
    fn shares_run_every_chunk_once_in_a_safe_order() {
        for (n, seed) in [(3000, 1), (700, 2), (256, 3), (1, 4), (0, 5)] {
            let (pi, pj) = list(n, seed);
            let mut rd = Vec::new();
            readers(&pi, &pj, n, &mut rd);
            let chunks = pi.len().div_ceil(CONTACT_CHUNK);
            let spheres = n.div_ceil(PARTICLE_CHUNK);
            for threads in 1..=4 {
                for bias in [0.0, 0.2, -0.2, 0.5] {
                    let check = Check {
                        pair_i: &pi,
                        pair_j: &pj,
                        pairs_done: (0..chunks).map(|_| AtomicBool::new(false)).collect(),
                        gathered: (0..spheres).map(|_| AtomicBool::new(false)).collect(),
                        runs: AtomicUsize::new(0),
                    };
                    let shares = Shares::new(threads, &pi, chunks, n, &rd, bias);
                    let (pairs, gather) = (Pairs(&check), Gather(&check));
                    Team::new(threads).scope(|crew| {
                        crew.for_each_led(
                            threads - 1,
                            || shares.lead(&pairs, || Gather(&check)),
                            &|c| shares.take::<Gather>(c + 1, &pairs),
                        )
                    });
                    let _ = &gather;
                    assert_eq!(
                        check.runs.load(Ordering::SeqCst),
                        chunks + spheres,
                        "n {n}, {threads} threads, bias {bias}"
                    );
                    let b = shares.next_bias(bias);
                    assert!((b - bias).abs() <= BIAS_STEP + 1e-12 && b.abs() <= 0.5);
                }
            }
        }
    }

    struct Panics(usize);

    impl RunChunk for Panics {
        fn run(&self, c: usize) {
            assert!(c != self.0, "chunk {c} fails");
        }
    }

    /// A chunk that panics, in any share or in the leader's part: the phase reports it and
    /// no share waits forever.
    #[test]
    fn a_panic_in_a_share_ends_the_pass() {
        let n = 3000;
        let (pi, pj) = list(n, 11);
        let mut rd = Vec::new();
        readers(&pi, &pj, n, &mut rd);
        let chunks = pi.len().div_ceil(CONTACT_CHUNK);
        for threads in 1..=3 {
            for bad in [0, chunks / 2, chunks - 1, usize::MAX] {
                let shares = Shares::new(threads, &pi, chunks, n, &rd, 0.0);
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    Team::new(threads).scope(|crew| {
                        crew.for_each_led(
                            threads - 1,
                            || {
                                shares.lead(&Panics(bad), || {
                                    // The leader's own part fails too, before the gather.
                                    assert!(bad != usize::MAX, "the leader fails");
                                    Panics(usize::MAX - 1)
                                })
                            },
                            &|c| shares.take::<Panics>(c + 1, &Panics(bad)),
                        )
                    })
                }));
                assert!(
                    r.is_err(),
                    "{threads} threads, chunk {bad}: no panic reported"
                );
            }
        }
    }

    /// One thread: the same, interleaved.
    #[test]
    fn interleave_runs_every_chunk_once_in_a_safe_order() {
        let n = 3000;
        let (pi, pj) = list(n, 9);
        let chunks = pi.len().div_ceil(CONTACT_CHUNK);
        let spheres = n.div_ceil(PARTICLE_CHUNK);
        let check = Check {
            pair_i: &pi,
            pair_j: &pj,
            pairs_done: (0..chunks).map(|_| AtomicBool::new(false)).collect(),
            gathered: (0..spheres).map(|_| AtomicBool::new(false)).collect(),
            runs: AtomicUsize::new(0),
        };
        interleave(&Pairs(&check), &Gather(&check), &pi, n, spheres, chunks);
        assert_eq!(check.runs.load(Ordering::SeqCst), chunks + spheres);
    }
}
