//! The halo of a team's pass: copies of the spheres that one share's pairs read from another
//! share, written by the chunk of the gather that drifts them, so that the reading core finds
//! them on a few contiguous lines instead of scattered through the other core's columns.
//!
//! On a team, each thread runs the pairs of its share of the list and then gathers (and
//! drifts) its share of the spheres (see `schedule::Shares`). A pair near the shares' boundary
//! reads a second sphere that the other thread drifted in the last pass: each such read is a
//! cache line written by one core and read by the other, and in the settled 6000 pile the 331
//! spheres read that way lie on 109 lines of each of the nine columns the kernel loads them
//! from (position, velocity, spin). In the halo they take 42 lines of each. The halo lives in
//! each column's own allocation, past its padding ([`crate::columns::Column::reserve_tail`]),
//! so the kernel loads a crossing pair's second sphere through the same base pointer with
//! another index (`ContactJob::load_second_from`): the same values, so the same bits.

use super::integrate::Cols;
use super::schedule::cuts;
use super::{CONTACT_CHUNK, PARTICLE_CHUNK};
use crate::columns::Column;
use crate::particles::ParticleSet;

/// The halo's layout and whether it holds the spheres' present values (see the module).
#[derive(Clone, Debug, Default)]
pub(crate) struct Halo {
    /// What the layout was built for: the index's generation, the threads and the spheres.
    key: Option<(u64, usize, usize)>,
    /// The spheres that a pair of another share reads as its second sphere, sorted; entry h
    /// is at h past each column's padding.
    spheres: Vec<u32>,
    /// For each chunk of spheres, its first entry of `spheres`, and the end.
    start: Vec<u32>,
    /// The list's second spheres as the kernel loads them (in the list's own order): a pair
    /// of one share whose second sphere is another's names the sphere's halo entry,
    /// `padded + h`; the others name the sphere.
    pub(super) pjk: Vec<u32>,
    /// The columns' padded length, where the halo starts.
    padded: usize,
    /// Whether the halo holds the spheres' present values: written by the last pass's fused
    /// drift, and nothing has moved a sphere since (`Pipeline::step` clears it when it drifts
    /// the spheres itself, `invalidate` when anything may have changed them).
    pub(super) fresh: bool,
    /// The columns' base addresses when it was last written (a reallocation drops it).
    bases: [usize; 9],
    /// Scratch: the shares' cuts, and each chunk of spheres' share.
    cut_spheres: Vec<usize>,
    cut_pairs: Vec<usize>,
    owner: Vec<u32>,
}

/// The nine columns the kernel loads a second sphere from, in the halo's order.
fn columns(ps: &mut ParticleSet) -> [&mut Column; 9] {
    let ParticleSet {
        pos, vel, omega, ..
    } = ps;
    [
        &mut pos.x,
        &mut pos.y,
        &mut pos.z,
        &mut vel.x,
        &mut vel.y,
        &mut vel.z,
        &mut omega.x,
        &mut omega.y,
        &mut omega.z,
    ]
}

impl Halo {
    /// Makes the halo ready for a team's pass of `threads` over the list (`sorted_i` its
    /// first spheres in (i, j) order, `pair_j` its second spheres in the kernel's order)
    /// whose index is of generation `generation`: the layout built if it is not this
    /// list's, the room past the columns' padding made, and the halo filled from the
    /// columns unless the last pass left it fresh. After this, every entry of `pjk` indexes
    /// a value of the nine columns that holds its pair's second sphere's present value.
    pub(super) fn prepare(
        &mut self,
        generation: u64,
        threads: usize,
        sorted_i: &[u32],
        pair_j: &[u32],
        ps: &mut ParticleSet,
    ) {
        let n = ps.len();
        let key = (generation, threads, n);
        if self.key != Some(key) {
            self.build(threads, sorted_i, pair_j, n, ps.pos.x.padded_len());
            self.key = Some(key);
            self.fresh = false;
        }
        let h = self.spheres.len();
        let mut bases = [0usize; 9];
        for (b, col) in bases.iter_mut().zip(columns(ps)) {
            if col.tail_room() < h {
                col.reserve_tail(h);
            }
            assert!(col.tail_room() >= h && col.padded_len() == self.padded);
            *b = col.base_mut() as usize;
        }
        if bases != self.bases {
            self.bases = bases;
            self.fresh = false;
        }
        if !self.fresh {
            for col in columns(ps) {
                let base = col.base_mut();
                for (e, &s) in self.spheres.iter().enumerate() {
                    // SAFETY: s < n; entry e is within the room reserved above.
                    unsafe { *base.add(self.padded + e) = *base.add(s as usize) };
                }
            }
        }
    }

    /// The layout for `threads` shares cut as `schedule::Shares` cuts them.
    fn build(&mut self, threads: usize, sorted_i: &[u32], pair_j: &[u32], n: usize, padded: usize) {
        let np = pair_j.len();
        let chunks = np.div_ceil(CONTACT_CHUNK);
        let sphere_chunks = n.div_ceil(PARTICLE_CHUNK);
        cuts(
            threads,
            sorted_i,
            chunks,
            n,
            &mut self.cut_spheres,
            &mut self.cut_pairs,
        );
        self.owner.clear();
        self.owner.resize(sphere_chunks, 0);
        for t in 0..threads {
            for c in self.cut_spheres[t]..self.cut_spheres[t + 1] {
                self.owner[c] = t as u32;
            }
        }
        // A sphere read across is marked with 0, then given its entry.
        const NONE: u32 = u32::MAX;
        let mut entry = vec![NONE; n];
        let crosses = |k: usize, t: usize| {
            let j = pair_j[k] as usize;
            self.owner[j / PARTICLE_CHUNK] as usize != t
        };
        for t in 0..threads {
            let (lo, hi) = (
                self.cut_pairs[t] * CONTACT_CHUNK,
                (self.cut_pairs[t + 1] * CONTACT_CHUNK).min(np),
            );
            for k in lo..hi {
                if crosses(k, t) {
                    entry[pair_j[k] as usize] = 0;
                }
            }
        }
        self.spheres.clear();
        for (s, e) in entry.iter_mut().enumerate() {
            if *e != NONE {
                *e = self.spheres.len() as u32;
                self.spheres.push(s as u32);
            }
        }
        assert!(padded + self.spheres.len() < u32::MAX as usize);
        self.padded = padded;
        self.pjk.clear();
        self.pjk.extend_from_slice(pair_j);
        for t in 0..threads {
            let (lo, hi) = (
                self.cut_pairs[t] * CONTACT_CHUNK,
                (self.cut_pairs[t + 1] * CONTACT_CHUNK).min(np),
            );
            for k in lo..hi {
                if crosses(k, t) {
                    self.pjk[k] = (padded + entry[pair_j[k] as usize] as usize) as u32;
                }
            }
        }
        self.start.clear();
        self.start.extend((0..=sphere_chunks).map(|c| {
            self.spheres
                .partition_point(|&s| (s as usize) < c * PARTICLE_CHUNK) as u32
        }));
    }

    /// What the gather's chunks copy (see `gather::HaloCopy`), for the columns `cols`.
    pub(super) fn copy(&self, n: usize, cols: &Cols) -> super::gather::HaloCopy<'_> {
        assert!(self.start.len() == n.div_ceil(PARTICLE_CHUNK) + 1);
        let mut tail = [std::ptr::null_mut(); 9];
        for (k, t) in tail.iter_mut().enumerate() {
            let c = [cols.pos, cols.vel, cols.omega][k / 3][k % 3];
            // SAFETY: `prepare` made room for every entry past the padding of each column.
            *t = unsafe { c.add(self.padded) };
        }
        super::gather::HaloCopy {
            spheres: &self.spheres,
            start: &self.start,
            tail,
        }
    }

    /// Forgets the layout and the values (after anything may have changed the list or the
    /// spheres).
    pub(super) fn invalidate(&mut self) {
        self.key = None;
        self.fresh = false;
    }
}
