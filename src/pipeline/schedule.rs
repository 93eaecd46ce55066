//! How a step's sphere pairs and gather are scheduled over the threads: on one thread
//! interleaved ([`interleave`]), on a team in one share per thread ([`Shares`]). Every chunk
//! does the same work whoever runs it and whenever, so the schedule never changes the bits;
//! what it must keep is the order between the chunks of pairs that read a sphere and the
//! gather of the sphere's chunk, which moves it.

use super::chunk_times::ChunkClock;
use super::{CONTACT_CHUNK, PARTICLE_CHUNK};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU32, AtomicU64, AtomicUsize, Ordering};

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

/// The sphere pairs' kernel and the gather of `n` spheres on this thread, interleaved: before
/// chunk c of the spheres is gathered, the kernel has run every chunk of the list that holds a
/// pair of a sphere up to the chunk's last (the list `pair_i` is sorted by i with i < j: then
/// every pair of those spheres, as i or as j, is done), and no pair of a later chunk reads a
/// sphere the gather has moved. The same chunks do the same work as on a team.
/// `points` are [`gather_points`] of the list and the spheres; `clock`, where the chunks are
/// timed.
pub(super) fn interleave(
    pair_job: &impl RunChunk,
    gather: &impl RunChunk,
    points: &[u32],
    pair_chunks: usize,
    clock: Option<&ChunkClock>,
) {
    let pairs = |ch: usize| ChunkClock::pair(clock, 0, ch, || pair_job.run(ch));
    let mut next = 0;
    for (c, &point) in points.iter().enumerate() {
        while next < point as usize {
            pairs(next);
            next += 1;
        }
        ChunkClock::gather(clock, 0, c, || gather.run(c));
    }
    (next..pair_chunks).for_each(pairs);
}

/// For each chunk c of `n` spheres, the number of chunks of the list (`pair_i`, sorted by i
/// with i < j) that [`interleave`] runs before gathering it: those that hold a pair whose i
/// is in or before chunk c. Kept from one rebuild to the next (a search per chunk and step
/// would read the list's i column out of cache order).
pub(super) fn gather_points(pair_i: &[u32], n: usize, out: &mut Vec<u32>) {
    let pair_chunks = pair_i.len().div_ceil(CONTACT_CHUNK);
    out.clear();
    out.extend((0..n.div_ceil(PARTICLE_CHUNK)).map(|c| {
        let end = ((c + 1) * PARTICLE_CHUNK).min(n) as u32;
        let needed = pair_i.partition_point(|&i| i < end);
        needed.div_ceil(CONTACT_CHUNK).min(pair_chunks) as u32
    }));
}

/// A share's chunks of the pair list not yet claimed, `front..back`, in one word, so that
/// its owner (at one end) and a thread that steals (at the other) never claim the same.
#[derive(Debug)]
struct Span(AtomicU64);

impl Span {
    fn new(front: usize, back: usize) -> Span {
        Span(AtomicU64::new(((back as u64) << 32) | front as u64))
    }

    /// Claims the chunk at the front, or at the back.
    fn claim(&self, at_back: bool) -> Option<usize> {
        let mut cur = self.0.load(Ordering::Acquire);
        loop {
            let (front, back) = (cur & 0xffff_ffff, cur >> 32);
            if front >= back {
                return None;
            }
            let (next, got) = if at_back {
                (((back - 1) << 32) | front, back - 1)
            } else {
                ((back << 32) | (front + 1), front)
            };
            match self
                .0
                .compare_exchange_weak(cur, next, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return Some(got as usize),
                Err(v) => cur = v,
            }
        }
    }
}

/// The shares of a team's pass over the pairs and the gather, one per thread, in one phase.
/// Share t owns a part of the chunks of the list (its [`Span`]) and the chunks
/// `spheres[t]..spheres[t + 1]` of the spheres. A chunk of spheres may be gathered once the
/// gather is published (after the sphere–wall pairs, which the gather sums and which read the spheres) and every chunk of
/// the list that may read one of its spheres (the range [`readers`] gives) is done. So no pair
/// reads a sphere the gather has moved, and every result a gather sums is in.
///
/// A thread first does its own share: the next of its chunks of spheres that may be gathered,
/// else its next chunk of pairs. The last share runs its pairs in list order, so it gathers
/// each chunk of spheres right after their pairs, whose results are still in its core's cache;
/// the others run theirs from last to first, so that the pairs that read a later share's
/// spheres (which sit mostly at the end of a share, the list being sorted by i along a
/// space-filling curve) are done first, and gather after. With its own share done, a thread
/// takes another's chunks of pairs from the end that share reaches last, then its chunks of
/// spheres that may be gathered: so the threads end together whatever the machine does. Every
/// chunk is claimed once (its pairs through the share's [`Span`], a chunk of spheres by its
/// flag); a pass ends when every chunk of spheres is gathered, which needs every chunk of pairs
/// done.
pub(super) struct Shares<'a> {
    b: &'a ShareBuffers,
    readers: &'a [(u32, u32)],
    /// Chunks of spheres gathered.
    gathered: AtomicUsize,
    /// Threads inside [`Shares::take`].
    active: AtomicUsize,
    /// Set when the pass is over: a thread that comes late does nothing.
    closed: AtomicBool,
    /// The gather (a `G` of [`Shares::lead`]), once the sphere–wall pairs are done; it
    /// outlives every thread that reads it.
    gather: AtomicPtr<()>,
    /// Set when a chunk or the leader panicked: the threads stop.
    poisoned: AtomicBool,
    /// Where the chunks are timed.
    clock: Option<&'a ChunkClock>,
}

/// The state of [`Shares`] that is reset for each pass and kept between them, so that a step
/// allocates nothing once the buffers have grown (scratch: a clone starts empty).
#[derive(Debug, Default)]
pub(super) struct ShareBuffers {
    /// First chunk of spheres of each share, and the end.
    spheres: Vec<usize>,
    /// First chunk of the list of each share, and the end (the spans' starting points).
    pairs: Vec<usize>,
    spans: Vec<Span>,
    /// Per chunk of the list: run.
    pair_done: Vec<AtomicBool>,
    /// Per chunk of spheres: claimed by a thread that gathers it.
    claimed: Vec<AtomicBool>,
    /// Per chunk of spheres: a chunk of the list below which every reader is known done (it
    /// only grows in a pass, since the done flags are only ever set).
    from: Vec<AtomicU32>,
}

impl Clone for ShareBuffers {
    fn clone(&self) -> Self {
        ShareBuffers::default()
    }
}

/// `v` as `n` values `f()`, in the room it has.
fn refill<T>(v: &mut Vec<T>, n: usize, f: impl Fn(usize) -> T) {
    v.clear();
    v.extend((0..n).map(f));
}

impl Shares<'_> {
    /// `threads` shares of about equal parts of the list `pair_i` (sorted by i, `chunks`
    /// chunks of it) for `n` spheres, cut at chunks of spheres; `clock`, where the chunks are
    /// timed (with room for them).
    pub(super) fn new<'a>(
        b: &'a mut ShareBuffers,
        threads: usize,
        pair_i: &[u32],
        chunks: usize,
        n: usize,
        readers: &'a [(u32, u32)],
        clock: Option<&'a ChunkClock>,
    ) -> Shares<'a> {
        let np = pair_i.len();
        let sphere_chunks = n.div_ceil(PARTICLE_CHUNK);
        assert!(chunks < u32::MAX as usize && readers.len() == sphere_chunks);
        refill(&mut b.spheres, threads + 1, |_| 0);
        refill(&mut b.pairs, threads + 1, |_| 0);
        let (spheres, pairs) = (&mut b.spheres, &mut b.pairs);
        for t in 1..threads {
            let s = pair_i.get(t * np / threads).map_or(n, |&i| i as usize);
            spheres[t] = (s / PARTICLE_CHUNK).clamp(spheres[t - 1], sphere_chunks);
            let first = pair_i.partition_point(|&i| (i as usize) < spheres[t] * PARTICLE_CHUNK);
            pairs[t] = first.div_ceil(CONTACT_CHUNK).clamp(pairs[t - 1], chunks);
        }
        spheres[threads] = sphere_chunks;
        pairs[threads] = chunks;
        let pairs = &b.pairs;
        refill(&mut b.spans, threads, |t| Span::new(pairs[t], pairs[t + 1]));
        refill(&mut b.pair_done, chunks, |_| AtomicBool::new(false));
        refill(&mut b.claimed, sphere_chunks, |_| AtomicBool::new(false));
        refill(&mut b.from, sphere_chunks, |c| {
            AtomicU32::new(readers[c].0.min(readers[c].1))
        });
        Shares {
            b,
            readers,
            gathered: AtomicUsize::new(0),
            active: AtomicUsize::new(0),
            closed: AtomicBool::new(false),
            gather: AtomicPtr::new(std::ptr::null_mut()),
            poisoned: AtomicBool::new(false),
            clock,
        }
    }

    /// Whether share `u` runs its pairs from last to first.
    fn backwards(&self, u: usize) -> bool {
        u + 1 < self.b.spans.len()
    }

    /// Whether every chunk of the list that may read a sphere of chunk `c` is done (looked at
    /// from where any thread's last look found the first one not done).
    fn ready(&self, c: usize) -> bool {
        let end = self.readers[c].1;
        let from = &self.b.from[c];
        // Acquire and release: a thread that skips the flags below the mark another has set
        // sees the results that thread saw done.
        let mut f = from.load(Ordering::Acquire);
        while f < end && self.b.pair_done[f as usize].load(Ordering::Acquire) {
            f += 1;
        }
        from.fetch_max(f, Ordering::AcqRel);
        f >= end
    }

    /// Does share `t`, then helps the others, until the pass is over.
    pub(super) fn take<G: RunChunk>(&self, t: usize, pair_job: &impl RunChunk) {
        // Counted inside until it leaves; a panic stops every thread.
        struct Leave<'s, 'a>(&'s Shares<'a>);
        impl Drop for Leave<'_, '_> {
            fn drop(&mut self) {
                if std::thread::panicking() {
                    self.0.poisoned.store(true, Ordering::SeqCst);
                }
                self.0.active.fetch_sub(1, Ordering::SeqCst);
            }
        }
        self.active.fetch_add(1, Ordering::SeqCst);
        let _leave = Leave(self);
        if self.closed.load(Ordering::SeqCst) {
            return;
        }
        let threads = self.b.spans.len();
        let total = self.b.claimed.len();
        // Timed from here to the return (or unwinding) below.
        struct Inside<'k>(Option<&'k ChunkClock>, usize, u64);
        impl Drop for Inside<'_> {
            fn drop(&mut self) {
                if let Some(k) = self.0 {
                    k.inside(self.1, self.2);
                }
            }
        }
        let _inside = Inside(self.clock, t, self.clock.map_or(0, |k| k.now()));
        let run_pairs = |ch: usize| {
            ChunkClock::pair(self.clock, t, ch, || pair_job.run(ch));
            self.b.pair_done[ch].store(true, Ordering::Release);
        };
        let gather_one = |gather: *mut (), c: usize| {
            if !self.b.claimed[c].swap(true, Ordering::AcqRel) {
                // SAFETY: published by `lead`, which keeps it alive until no thread is in
                // `take`.
                ChunkClock::gather(self.clock, t, c, || unsafe {
                    (*(gather as *const G)).run(c)
                });
                self.gathered.fetch_add(1, Ordering::AcqRel);
            }
        };
        let (c0, c1) = (self.b.spheres[t], self.b.spheres[t + 1]);
        let mut own = c0;
        let mut idle = 0u32;
        loop {
            if self.poisoned.load(Ordering::Acquire) {
                return;
            }
            let gather = self.gather.load(Ordering::Acquire);
            while own < c1 && self.b.claimed[own].load(Ordering::Acquire) {
                own += 1;
            }
            // 1. Own share: the next chunk of spheres, else the next chunk of pairs.
            if !gather.is_null() && own < c1 && self.ready(own) {
                gather_one(gather, own);
                idle = 0;
                continue;
            }
            if let Some(ch) = self.b.spans[t].claim(self.backwards(t)) {
                run_pairs(ch);
                idle = 0;
                continue;
            }
            if !gather.is_null() {
                if let Some(c) =
                    (own..c1).find(|&c| !self.b.claimed[c].load(Ordering::Acquire) && self.ready(c))
                {
                    gather_one(gather, c);
                    idle = 0;
                    continue;
                }
            }
            // 2. The others': pairs from the end their owner reaches last, then spheres.
            let steal = (1..threads)
                .map(|o| (t + o) % threads)
                .find_map(|u| self.b.spans[u].claim(!self.backwards(u)));
            if let Some(ch) = steal {
                run_pairs(ch);
                idle = 0;
                continue;
            }
            if !gather.is_null() {
                if let Some(c) = (0..total)
                    .rev()
                    .find(|&c| !self.b.claimed[c].load(Ordering::Acquire) && self.ready(c))
                {
                    gather_one(gather, c);
                    idle = 0;
                    continue;
                }
            }
            if self.gathered.load(Ordering::Acquire) == total {
                return;
            }
            // Nothing to do yet: spin a little, then let a thread that has work have the core
            // (the team may have more threads than the machine has cores).
            idle += 1;
            if idle < 64 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
            continue;
        }
    }

    /// The leader's part, on the calling thread: `walls` (the sphere–wall pairs and what
    /// builds the gather), then the gather published, then share 0 and the others' help;
    /// returns once the pass is over and no thread is in [`Shares::take`], so the gather
    /// outlives them. The leader's and the others' `G` must be the same type.
    pub(super) fn lead<G: RunChunk>(&self, pair_job: &impl RunChunk, walls: impl FnOnce() -> G) {
        // Declared before `gather`, so dropped after it is gone; but `Stop` below is dropped
        // first, and waits for every thread to leave.
        struct Poison<'s, 'a>(&'s Shares<'a>);
        impl Drop for Poison<'_, '_> {
            fn drop(&mut self) {
                if std::thread::panicking() {
                    self.0.poisoned.store(true, Ordering::SeqCst);
                }
            }
        }
        let poison = Poison(self);
        // Declared before `Stop` below, so dropped after every thread has left.
        struct Pass<'k>(Option<&'k ChunkClock>, u64);
        impl Drop for Pass<'_> {
            fn drop(&mut self) {
                if let Some(k) = self.0 {
                    k.pass(self.1);
                }
            }
        }
        let pass = Pass(self.clock, self.clock.map_or(0, |k| k.now()));
        let gather = walls();
        if let Some(k) = self.clock {
            k.walls(0, pass.1);
        }
        self.gather
            .store(&gather as *const G as *mut (), Ordering::Release);
        drop(poison);
        // Declared after `gather`, so dropped before it: closes the pass (stopping it after a
        // panic) and waits until no thread is in `take` (one that comes later sees it
        // closed: both sides use sequentially consistent order).
        struct Stop<'s, 'a>(&'s Shares<'a>);
        impl Drop for Stop<'_, '_> {
            fn drop(&mut self) {
                let s = self.0;
                if std::thread::panicking() {
                    s.poisoned.store(true, Ordering::SeqCst);
                }
                s.closed.store(true, Ordering::SeqCst);
                crate::team::wait_until(|| s.active.load(Ordering::SeqCst) == 0);
            }
        }
        let _stop = Stop(self);
        self.take::<G>(0, pair_job);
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

    impl<'a> Check<'a> {
        fn new(pair_i: &'a [u32], pair_j: &'a [u32], n: usize) -> Check<'a> {
            let chunks = pair_i.len().div_ceil(CONTACT_CHUNK);
            Check {
                pair_i,
                pair_j,
                pairs_done: (0..chunks).map(|_| AtomicBool::new(false)).collect(),
                gathered: (0..n.div_ceil(PARTICLE_CHUNK))
                    .map(|_| AtomicBool::new(false))
                    .collect(),
                runs: AtomicUsize::new(0),
            }
        }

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

    /// On teams of 1 to 4: each chunk of pairs and of spheres runs once, in
    /// an order that keeps every pair before the gather of its spheres, and after none.
    #[test]
    fn shares_run_every_chunk_once_in_a_safe_order() {
        // One set of buffers for every pass, as the pipeline keeps it.
        let mut bufs = ShareBuffers::default();
        for (n, seed) in [(3000, 1), (700, 2), (256, 3), (1, 4), (0, 5)] {
            let (pi, pj) = list(n, seed);
            let mut rd = Vec::new();
            readers(&pi, &pj, n, &mut rd);
            let chunks = pi.len().div_ceil(CONTACT_CHUNK);
            let spheres = n.div_ceil(PARTICLE_CHUNK);
            for threads in 1..=4 {
                let check = Check::new(&pi, &pj, n);
                // Timed, so that the clock's counts are checked against the same runs.
                let mut clock = ChunkClock::default();
                clock.fit(threads, chunks, spheres);
                let shares = Shares::new(&mut bufs, threads, &pi, chunks, n, &rd, Some(&clock));
                let pairs = Pairs(&check);
                Team::new(threads).scope(|crew| {
                    crew.for_each_led(
                        threads - 1,
                        || shares.lead(&pairs, || Gather(&check)),
                        &|c| shares.take::<Gather>(c + 1, &pairs),
                    )
                });
                assert_eq!(
                    check.runs.load(Ordering::SeqCst),
                    chunks + spheres,
                    "n {n}, {threads} threads"
                );
                let k = clock.report();
                assert_eq!(k.passes, 1);
                assert_eq!(k.threads.len(), threads);
                assert_eq!(
                    (k.pair_chunks.len(), k.sphere_chunks.len()),
                    (chunks, spheres)
                );
                for c in k.pair_chunks.iter().chain(&k.sphere_chunks) {
                    assert_eq!(c.runs, 1, "n {n}, {threads} threads: {c:?}");
                    assert!(c.most_by.is_some_and(|t| t < threads), "{c:?}");
                }
                let ran = |f: fn(&crate::pipeline::ThreadTimes) -> f64| {
                    k.threads.iter().map(f).sum::<f64>()
                };
                assert_eq!(ran(|t| t.pair_chunks_per_pass), chunks as f64);
                assert_eq!(ran(|t| t.gather_chunks_per_pass), spheres as f64);
                // Each chunk of pairs spins 30 µs (see `Pairs`).
                // A thread that ran chunks was timed inside the pass (one that came after
                // the pass was over was not).
                for t in &k.threads {
                    if t.pair_chunks_per_pass > 0.0 {
                        assert!(t.pair_chunk_us.unwrap() >= 30.0, "{t:?}");
                    }
                    if t.pair_chunks_per_pass + t.gather_chunks_per_pass > 0.0 {
                        assert!(t.outside_chunks_us_per_pass.is_some(), "{t:?}");
                    }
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
        let mut bufs = ShareBuffers::default();
        for threads in 1..=3 {
            for bad in [0, chunks / 2, chunks - 1, usize::MAX] {
                let shares = Shares::new(&mut bufs, threads, &pi, chunks, n, &rd, None);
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
        let check = Check::new(&pi, &pj, n);
        let mut points = Vec::new();
        gather_points(&pi, n, &mut points);
        interleave(&Pairs(&check), &Gather(&check), &points, chunks, None);
        assert_eq!(check.runs.load(Ordering::SeqCst), chunks + spheres);
    }
}
