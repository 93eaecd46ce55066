//! The gather: each sphere sums its contacts' forces in a fixed order (its entries of the
//! per-sphere contact index), adds gravity and the paper's particle damping, and gets its
//! second half kick. Every sum is in an order fixed by the data, never by the threads.

use super::integrate::{Cols, DriftStats, KickCtx, Refs};
use super::simd::{run_blocks, Blocks, Lanes, RecordSums, SimdPath, V};
use super::{ForceColumns, Pipeline, Record, StepParams, PARTICLE_CHUNK};
use crate::math::Vec3;
use crate::team::Parts;
use std::sync::atomic::{AtomicU8, Ordering};

// The damping power sums below start each chunk at a multiple of 8.
const _: () = assert!(PARTICLE_CHUNK.is_multiple_of(8));

/// Raw views of contact results as the gather reads them: the records of `contacts`
/// contacts, `2 contacts` of them (see [`ForceColumns`]; the walls' second halves are unused).
#[derive(Clone, Copy)]
pub(super) struct Results {
    rec: *const Record,
    contacts: usize,
    /// Whether the second records are unwritten (see [`ForceColumns`]).
    folded: bool,
    /// Whether these are the records' ring (see `RecordRing`), which the ring's index names.
    pub(super) ring: bool,
}

impl Results {
    /// The results in `f`.
    pub(super) fn of(f: &ForceColumns) -> Results {
        assert!(f.rec.len() == 2 * f.len());
        Results {
            rec: f.rec.as_ptr(),
            contacts: f.len(),
            folded: f.folded,
            ring: false,
        }
    }

    /// The results a kernel writes through `rec` (see `ContactJob::records`) for
    /// `contacts` contacts (or ring slots), folded or not, the ring or not.
    pub(super) fn of_records(
        (rec, contacts, folded, ring): (*const Record, usize, bool, bool),
    ) -> Results {
        Results {
            rec,
            contacts,
            folded,
            ring,
        }
    }

    /// The records as a slice.
    ///
    /// # Safety
    /// The pointed-to records are alive, and nothing writes them while the slice is used.
    unsafe fn slice<'a>(&self) -> &'a [Record] {
        // Folded, only the first records are read (and a ring has only those).
        let len = if self.folded { 1 } else { 2 } * self.contacts;
        std::slice::from_raw_parts(self.rec, len)
    }
}

/// One pass of the gather, damping and kick (and, with `drift`, the next step's drift), in
/// chunks of [`PARTICLE_CHUNK`] spheres: built by [`Pipeline::gather_job`], it holds the
/// borrows of the buffers it writes. Chunk c reads only the results of the contacts of its
/// spheres and writes only its spheres, so chunks may run in any order once those results
/// are in (on a team, after the contact phase; alone, right after the kernel has passed the
/// pairs of the chunk's last sphere).
pub(super) struct GatherJob<'a> {
    n: usize,
    path: SimdPath,
    g: Vec3,
    track_dt: bool,
    kick: bool,
    dt: f64,
    drift: Option<Refs>,
    cols: Cols,
    kctx: KickCtx,
    pairs: Results,
    walls: Results,
    adj_start: &'a [u32],
    adj_mid: &'a [u32],
    adj: &'a [u32],
    wall_start: &'a [u32],
    marks: Option<&'a [AtomicU8]>,
    res: Parts<'a, Vec3>,
    cpp: Parts<'a, u16>,
    cpw: Parts<'a, u16>,
    dissip: Parts<'a, f64>,
    dts: Parts<'a, [f64; 2]>,
    drifts: Parts<'a, DriftStats>,
}

// SAFETY: each chunk writes only its own spheres and its own partials (see `run`); the
// results it reads are not written while the job runs a chunk that reads them.
unsafe impl Sync for GatherJob<'_> {}

impl Pipeline {
    /// The gather of contact forces per sphere into the sphere columns' force and torque and
    /// the observers' buffers, from the sphere pairs' results `pairs` and the walls' (in
    /// `wall_forces`); with `kick`, the second half kick of `0.5 dt`, each chunk's damping
    /// power going to `partial_p`. With `drift` (and `kick`), the next step's first half kick
    /// and drift, of the same dt, measuring displacements from those references into
    /// `partial_drift`. `cols` are the sphere columns (`n` spheres); `marks`, where the kernel
    /// marked the spheres that touch another (see `use_marks`).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn gather_job<'a>(
        &'a mut self,
        params: &StepParams,
        cols: Cols,
        n: usize,
        dt: f64,
        kick: bool,
        drift: Option<Refs>,
        pairs: Results,
        marks: Option<&'a [AtomicU8]>,
    ) -> GatherJob<'a> {
        assert!(kick || drift.is_none());
        self.resultant.resize(n, Vec3::ZERO);
        self.contacts_pp.resize(n, 0);
        self.contacts_pw.resize(n, 0);
        let nchunks = n.div_ceil(PARTICLE_CHUNK);
        self.partial_p.clear();
        self.partial_p.resize(nchunks, 0.0);
        self.partial_dt.clear();
        self.partial_dt.resize(nchunks, [0.0; 2]);
        let np = pairs.contacts;
        // The index was built for this list (`build_adjacency`): every entry of `adj` names a
        // record below 2 np (a pair index, plus np for the pairs where the sphere is j); of
        // the ring's index, below twice the ring's slots, np here (`build_ring`). Checked here
        // once, so the loops can index without a check per entry.
        assert!(self.adj_valid);
        let adj = if pairs.ring {
            assert!(self.ring_valid && self.ring_slots == np);
            &self.ring_adj
        } else {
            assert!(self.adj_pairs == np);
            &self.adj
        };
        assert!(adj.len() == self.adj.len());
        assert!(self.adj_start.len() == n + 1 && self.adj_start[n] as usize == self.adj.len());
        assert!(self.adj_mid.len() == n);
        assert!(
            self.wall_start.len() == n + 1 && self.wall_start[n] as usize == self.wall_forces.len()
        );
        if let Some(m) = marks {
            assert!(m.len() == n);
        }
        // Each chunk points these at its own buffer (see `GatherJob::chunk`).
        // The fused drift moves the velocities on to the next step's half kick: the
        // end-of-step ones, which a contact dashpot's, tangential dashpot's or rolling
        // torque's work is taken with, go to columns of their own.
        let end = if drift.is_some() && params.model.needs_end_velocities() {
            for c in &mut self.end_vel {
                c.resize(n, 0.0);
            }
            Some(self.end_vel.each_mut().map(|c| c.as_mut_ptr()))
        } else {
            None
        };
        let kctx = KickCtx {
            kmax: std::ptr::null_mut(),
            power: std::ptr::null_mut(),
            sums: None,
            end,
            damping: params.model.damping.particle_damping(),
            local: params.local_damping,
            kick,
            half: 0.5 * dt,
        };
        self.partial_drift.clear();
        if drift.is_some() {
            self.partial_drift.resize(nchunks, DriftStats::EMPTY);
        }
        GatherJob {
            n,
            path: self.path(),
            g: params.gravity,
            track_dt: self.track_dt,
            kick,
            dt,
            drift,
            cols,
            kctx,
            pairs,
            walls: Results::of(&self.wall_forces),
            adj_start: &self.adj_start,
            adj_mid: &self.adj_mid,
            adj,
            wall_start: &self.wall_start,
            marks,
            res: Parts::new(&mut self.resultant),
            cpp: Parts::new(&mut self.contacts_pp),
            cpw: Parts::new(&mut self.contacts_pw),
            dissip: Parts::new(&mut self.partial_p),
            dts: Parts::new(&mut self.partial_dt),
            drifts: Parts::new(&mut self.partial_drift),
        }
    }
}

impl GatherJob<'_> {
    /// Number of chunks.
    pub(super) fn chunks(&self) -> usize {
        self.n.div_ceil(PARTICLE_CHUNK)
    }

    /// Chunk `c` (each chunk exactly once per pass), once the results of every contact of its
    /// spheres are in, and before any contact that reads its spheres is evaluated again.
    pub(super) fn run(&self, c: usize) {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        unsafe fn avx2(job: &GatherJob<'_>, c: usize) {
            job.chunk::<super::simd::Avx2>(c)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f")]
        unsafe fn avx512(job: &GatherJob<'_>, c: usize) {
            job.chunk::<super::simd::Avx512>(c)
        }
        // The sums are the same additions whatever the instruction set; the wider ones add a
        // record in fewer instructions.
        match self.path {
            // SAFETY: the path was checked against the CPU when it was chosen.
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => unsafe { avx512(self, c) },
            // SAFETY: as above.
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => unsafe { avx2(self, c) },
            _ => self.chunk::<super::simd::Scalar>(c),
        }
    }

    /// The body of [`GatherJob::run`].
    #[inline(always)]
    fn chunk<R: RecordSums>(&self, c: usize) {
        let GatherJob {
            n,
            path,
            g,
            track_dt,
            kick,
            dt,
            drift,
            ref cols,
            ref kctx,
            ref pairs,
            ref walls,
            adj_start,
            adj_mid,
            adj,
            wall_start,
            marks,
            ref res,
            ref cpp,
            ref cpw,
            ref dissip,
            ref dts,
            ref drifts,
        } = *self;
        let drift = drift.as_ref();
        let observed = drift.is_none();
        // SAFETY: the results are alive and not written during this chunk (see `GatherJob`);
        // the mass column has n entries.
        let (pe, we, mass) = unsafe {
            (
                pairs.slice(),
                walls.slice(),
                std::slice::from_raw_parts(cols.mass, n),
            )
        };
        let np = pairs.contacts;
        const P: usize = PARTICLE_CHUNK;
        // SAFETY: `c` is this job's own chunk.
        let (res, cpp, cpw, dissip, dts) = unsafe {
            (
                res.chunk(c, P),
                cpp.chunk(c, P),
                cpw.chunk(c, P),
                &mut dissip.chunk(c, 1)[0],
                &mut dts.chunk(c, 1)[0],
            )
        };
        let base = c * PARTICLE_CHUNK;
        let hi = base + res.len();
        let (mut k_over_m, mut v2) = (0.0f64, 0.0f64);
        // A dilute state (the marks are on): every sphere first gets the force of one in
        // free flight, gravity alone, by vector code that writes exactly what the loop
        // below would; the loop then does only the spheres that touch another (by the
        // marks) or have wall pairs.
        let prefilled = marks.is_some() && !track_dt;
        let res_len = res.len();
        // This chunk's stiffnesses and damping powers, and, where nothing reads them after
        // the step (the fused drift, every sphere gathered here), its forces and torques:
        // rows of P entries on this thread's stack rather than n-long columns, which a large
        // pile would stream through the caches. Each row is reached as sphere i's through
        // `wrapping_add(i)` from its start less `base`. Every entry read is written first.
        let mut local = std::mem::MaybeUninit::<[f64; 8 * P]>::uninit();
        let start = local.as_mut_ptr() as *mut f64;
        let row = |q: usize| start.wrapping_add(q * P).wrapping_sub(base);
        let in_local = drift.is_some() && !prefilled;
        let sums: [*mut f64; 6] = std::array::from_fn(row);
        let kctx = &KickCtx {
            kmax: row(6),
            power: row(7),
            sums: in_local.then(|| sums.map(|p| p as *const f64)),
            ..*kctx
        };
        if prefilled {
            // SAFETY: spheres base..hi are this chunk's; the columns have n entries; the
            // path was checked against the CPU.
            unsafe { quiet_on(path, cols, kctx.kmax, base, hi, g, res) };
            cpp.fill(0);
            cpw.fill(0);
        }
        // One sphere's sums (written once, used by the loops below). The flags are the job's
        // (`$folded`: `pairs.folded`; `$track`: `track_dt`; `$observed`, `$local`: as above;
        // `$marked`: whether the marks may skip the sphere), given as literals where the loop
        // is the common case's, so that its spheres test none of them.
        macro_rules! sphere {
            ($k:expr, $folded:expr, $track:expr, $observed:expr, $local:expr, $marked:expr) => {{
                let i = base + $k;
                // Force, torque, (unused) and touching count, summed record by record; and,
                // lane by lane, the largest value, of which lane 6 is the largest stiffness.
                let mut acc = R::zero();
                let mut kacc = R::zero();
                // In list order: first the pairs where this sphere is j (their i is smaller,
                // so they come first in the sorted list), then its own (see `Pipeline::adj`
                // and `ForceColumns`).
                // Branch-free: a pair that does not touch has zero force and torque.
                // A sphere the kernel did not mark touches no other: its pairs add nothing.
                let skip = $marked && marks.is_some_and(|m| m[i].load(Ordering::Relaxed) == 0);
                // SAFETY: i < n, and the index has n + 1 entries (checked above), its middles
                // n, each between its sphere's start and end (by construction).
                let (a0, am, a1) = unsafe {
                    (
                        *adj_start.get_unchecked(i) as usize,
                        *adj_mid.get_unchecked(i) as usize,
                        *adj_start.get_unchecked(i + 1) as usize,
                    )
                };
                let (a0, am, a1) = if skip { (0, 0, 0) } else { (a0, am, a1) };
                // Unfolded, every entry names its own record (a second body's at np + k):
                // one loop over both roles.
                let am = if $folded { am } else { a0 };
                // An entry is its record's first f64 (see `Pipeline::adj`); the entries as j
                // name second records, np on, which folded results leave unwritten: those
                // are read at the first records, np records down.
                let base = pe.as_ptr() as *const f64;
                let base_j = if $folded {
                    base.wrapping_sub(np * super::REC_F64)
                } else {
                    base
                };
                // Folded, the second body's record is the first's with the force negated,
                // which is what is added (the sign bit flipped; the kernel's own negation, for
                // unfolded results, leaves a NaN's sign: only a NaN force, which the
                // instability check stops, could tell the two apart). An untouched record's
                // force is +0, as the second one's would be: adding -0 is the same as adding
                // +0 to a sum that started at +0 and so never holds -0.
                // SAFETY: folded, the entries as j are at least np and below 2 np (by
                // construction), so each less np is a record written.
                for &e in unsafe { adj.get_unchecked(a0..am) } {
                    let r = base_j.wrapping_add(e as usize);
                    // SAFETY: as above.
                    unsafe { (acc, kacc) = (R::sub_force(acc, r), R::max(kacc, r)) };
                }
                // SAFETY: the entries are below 2 np (checked above), the records' number;
                // folded, those as i are below np.
                for &e in unsafe { adj.get_unchecked(am..a1) } {
                    let r = base.wrapping_add(e as usize);
                    // SAFETY: as above.
                    unsafe { (acc, kacc) = (R::add(acc, r), R::max(kacc, r)) };
                }
                // Counts are small integers, exact in f64: the walls' is the total less this.
                let npp = R::out(acc)[7];
                let (w0, w1) = unsafe {
                    (
                        *wall_start.get_unchecked(i) as usize,
                        *wall_start.get_unchecked(i + 1) as usize,
                    )
                };
                // SAFETY: the wall ranges lie within the wall pairs (checked above).
                for q in w0..w1 {
                    let r = we.as_ptr().wrapping_add(q) as *const f64;
                    // SAFETY: as above.
                    unsafe { (acc, kacc) = (R::add(acc, r), R::max(kacc, r)) };
                }
                let (acc, kmax) = (R::out(acc), R::out(kacc)[6]);
                let npw = (acc[7] - npp) as u16;
                let npp = npp as u16;
                let mut f = Vec3::new(acc[0], acc[1], acc[2]);
                let t = Vec3::new(acc[3], acc[4], acc[5]);
                // SAFETY: i < n = mass.len().
                let m = unsafe { *mass.get_unchecked(i) };
                if $track {
                    k_over_m = k_over_m.max(kmax / m);
                    // SAFETY: sphere i belongs to this chunk; the columns have n entries.
                    let v = unsafe {
                        Vec3::new(
                            *cols.vel[0].add(i),
                            *cols.vel[1].add(i),
                            *cols.vel[2].add(i),
                        )
                    };
                    v2 = v2.max(v.norm2());
                }
                f += g * m;
                // The observers' resultants and wall counts of a step whose gather does the
                // next step's drift are never read: that step follows at once and writes its
                // own (the touching counts are read after every step).
                if $observed {
                    res[$k] = f;
                    cpw[$k] = npw;
                }
                cpp[$k] = npp;
                // SAFETY: as above; the damping and kick below read these back.
                unsafe {
                    *start.add(6 * P + $k) = kmax;
                    if $local {
                        *start.add($k) = f.x;
                        *start.add(P + $k) = f.y;
                        *start.add(2 * P + $k) = f.z;
                        *start.add(3 * P + $k) = t.x;
                        *start.add(4 * P + $k) = t.y;
                        *start.add(5 * P + $k) = t.z;
                    } else {
                        *cols.force[0].add(i) = f.x;
                        *cols.force[1].add(i) = f.y;
                        *cols.force[2].add(i) = f.z;
                        *cols.torque[0].add(i) = t.x;
                        *cols.torque[1].add(i) = t.y;
                        *cols.torque[2].add(i) = t.z;
                    }
                }
            }};
        }
        if prefilled {
            for k in 0..res_len {
                let i = base + k;
                // Prefilled, touching no sphere and without wall pairs: nothing to add
                // to the free-flight force.
                // SAFETY: i < n; marks and wall_start have n and n + 1 entries.
                let quiet = unsafe {
                    marks.is_some_and(|m| m.get_unchecked(i).load(Ordering::Relaxed) == 0)
                        && *wall_start.get_unchecked(i) == *wall_start.get_unchecked(i + 1)
                };
                if !quiet {
                    sphere!(k, pairs.folded, track_dt, observed, in_local, true);
                }
            }
        } else if pairs.folded && !track_dt && !observed && in_local && marks.is_none() {
            // A dense state's fused run of alike spheres: nearly every step of a drop's
            // settled phase and of the bench pile.
            for k in 0..res_len {
                sphere!(k, true, false, false, true, false);
            }
        } else {
            for k in 0..res_len {
                sphere!(k, pairs.folded, track_dt, observed, in_local, true);
            }
        }
        // The damping force F_d evaluated here acts in this step's second half kick and
        // the next step's first; under velocity Verlet its work over both is exactly
        // F_d . v(n+1) dt. Each sphere's F_d . v(n+1) + M_d . omega(n+1) is summed in
        // sphere order, so the ledger does not depend on the lane width.
        // SAFETY: spheres base..hi are this chunk's; `path` was checked against the CPU;
        // the references have n entries (as the drift's); chunk c of the drift stats
        // is this job's.
        unsafe {
            match drift {
                Some(refs) => {
                    drifts.chunk(c, 1)[0] =
                        super::integrate::kick_and_drift(path, cols, kctx, refs, base, hi, dt)
                }
                None => super::integrate::damp_and_kick(path, cols, kctx, base, hi),
            }
        }
        // Eight running sums, by sphere index mod 8 (a chunk starts at a multiple of 8),
        // each in sphere order, combined pairwise in a fixed order: the same whatever the
        // lane width, without one long chain of dependent subtractions.
        let mut acc = [0.0f64; 8];
        if kick {
            // SAFETY: written just now by this thread for this chunk.
            let power = unsafe { std::slice::from_raw_parts(start.add(7 * P), hi - base) };
            for block in power.chunks(8) {
                for (a, &p) in acc.iter_mut().zip(block) {
                    *a -= p;
                }
            }
        }
        *dissip = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
        *dts = [k_over_m, v2];
    }
}

/// Spheres that touch nothing: gravity alone, as the gather's loop computes it
/// (`Vec3::ZERO + g m`), also into the resultants `res` (indexed from `lo`); zero torque and
/// stiffness.
struct Quiet<'a> {
    c: &'a Cols,
    kmax: *mut f64,
    g: Vec3,
    lo: usize,
    res: *mut Vec3,
}

impl Blocks for Quiet<'_> {
    #[inline(always)]
    unsafe fn block<S: Lanes>(&self, i: usize) {
        let c = self.c;
        let zero = V::<S>::splat(0.0);
        let m = V::<S>(S::load(c.mass.add(i)));
        let mut out = [[0.0f64; 8]; 3];
        for (a, ga) in [self.g.x, self.g.y, self.g.z].into_iter().enumerate() {
            let f = zero + V::splat(ga) * m;
            S::store(c.force[a].add(i), f.0);
            S::store(out[a].as_mut_ptr(), f.0);
            S::store(c.torque[a].add(i), zero.0);
        }
        S::store(self.kmax.wrapping_add(i), zero.0);
        let res = std::slice::from_raw_parts_mut(self.res.add(i - self.lo), S::N);
        for (q, r) in res.iter_mut().enumerate() {
            *r = Vec3::new(out[0][q], out[1][q], out[2][q]);
        }
    }
}

/// [`Quiet`] for spheres `lo..hi` with the chosen instruction set (`res.len() == hi - lo`).
///
/// # Safety
/// As [`run_blocks`]: the spheres are in bounds of the columns and of `kmax`.
unsafe fn quiet_on(
    path: SimdPath,
    c: &Cols,
    kmax: *mut f64,
    lo: usize,
    hi: usize,
    g: Vec3,
    res: &mut [Vec3],
) {
    assert!(res.len() == hi - lo);
    let q = Quiet {
        c,
        kmax,
        g,
        lo,
        res: res.as_mut_ptr(),
    };
    run_blocks(path, &q, lo, hi);
}
