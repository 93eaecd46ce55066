//! The contact list: candidate pairs from the neighbour search, each with its tangential history.
//!
//! Pairs are kept with i < j (a half list), sorted by (i, j) except that a rebuild puts, within
//! each chunk of [`LIST_CHUNK`] positions, the pairs that touch first (two sorted runs: see
//! [`ContactSet::pair_ranks`]); particle–wall pairs sorted by (particle, wall). A pair's history is the tangential displacement xi (m); it is zero while
//! the pair does not touch and is forgotten the moment it stops touching. When the neighbour
//! list is rebuilt the history of every surviving pair is carried over by a merge of the two
//! sorted lists.

use crate::columns::IndexColumn;
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// The history of one contact: what the tangential and rolling laws remember between steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct History {
    /// Tangential displacement of the first body relative to the second, m (the tangential
    /// force on it, N, for the force-history Mindlin variants).
    pub xi: Vec3,
    /// Tangential stiffness at the last step, N/m (0 for a new contact).
    pub k_t: f64,
    /// Rolling displacement of an SDS rolling spring, m (zero without one). Stored in the
    /// columns' own layout (see [`HistoryColumns`]), not with each history.
    #[serde(skip)]
    pub roll: Vec3,
}

/// The histories of a list of contacts, one column per component (x, y, z of xi, and k_t), so
/// the batched contact law loads and stores them as vectors. Serialised as a list of
/// [`History`], so sample and checkpoint files keep their format.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HistoryColumns {
    /// x components of xi, m.
    pub x: Vec<f64>,
    /// y components of xi, m.
    pub y: Vec<f64>,
    /// z components of xi, m.
    pub z: Vec<f64>,
    /// k_t at the last step, N/m.
    pub k: Vec<f64>,
    /// Whether `roll` is kept.
    roll_on: bool,
    /// Rolling displacement (x, y, z), m: empty without an SDS rolling spring, else one per
    /// contact.
    pub roll: [Vec<f64>; 3],
}

impl HistoryColumns {
    /// Number of contacts.
    #[inline]
    pub fn len(&self) -> usize {
        self.k.len()
    }
    /// Whether there are none.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.k.is_empty()
    }
    /// History of contact `k`.
    #[inline]
    pub fn get(&self, k: usize) -> History {
        History {
            xi: Vec3::new(self.x[k], self.y[k], self.z[k]),
            k_t: self.k[k],
            roll: if self.has_roll() {
                Vec3::new(self.roll[0][k], self.roll[1][k], self.roll[2][k])
            } else {
                Vec3::ZERO
            },
        }
    }
    /// Sets the history of contact `k` (its rolling displacement where the columns keep one).
    #[inline]
    pub fn set(&mut self, k: usize, h: History) {
        self.x[k] = h.xi.x;
        self.y[k] = h.xi.y;
        self.z[k] = h.xi.z;
        self.k[k] = h.k_t;
        if self.has_roll() {
            self.roll[0][k] = h.roll.x;
            self.roll[1][k] = h.roll.y;
            self.roll[2][k] = h.roll.z;
        }
    }
    /// Appends a history (its rolling displacement where the columns keep one).
    pub fn push(&mut self, h: History) {
        let keep_roll = self.has_roll();
        self.x.push(h.xi.x);
        self.y.push(h.xi.y);
        self.z.push(h.xi.z);
        self.k.push(h.k_t);
        if keep_roll {
            self.roll[0].push(h.roll.x);
            self.roll[1].push(h.roll.y);
            self.roll[2].push(h.roll.z);
        }
    }
    /// Whether the columns keep rolling displacements (see [`HistoryColumns::keep_roll`]).
    #[inline]
    pub fn has_roll(&self) -> bool {
        self.roll_on
    }
    /// Keeps rolling displacements (zero where there were none) or drops them.
    pub fn keep_roll(&mut self, on: bool) {
        self.roll_on = on;
        let n = if on { self.len() } else { 0 };
        for c in &mut self.roll {
            c.resize(n, 0.0);
        }
    }
    /// Rewrites each tangential history from a displacement xi (m) to the force it carries,
    /// F = -k_t xi (N), or back (`to_force` false: xi = -F / k_t), with each contact's k_t of
    /// its last step, so that a law of the other kind reads the same spring force. A contact
    /// with no stiffness yet (k_t = 0) carries no force and keeps a zero history.
    pub fn reinterpret_tangential(&mut self, to_force: bool) {
        for x in [&mut self.x, &mut self.y, &mut self.z] {
            for (v, &k) in x.iter_mut().zip(&self.k) {
                *v = if k > 0.0 {
                    if to_force {
                        -k * *v
                    } else {
                        -*v / k
                    }
                } else {
                    0.0
                };
            }
        }
    }
    /// Removes every history (keeping the capacity and whether rolling is kept).
    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.k.clear();
        self.roll.iter_mut().for_each(Vec::clear);
    }
    /// Resizes to `n` contacts, new ones with zero history.
    pub fn resize(&mut self, n: usize) {
        self.x.resize(n, 0.0);
        self.y.resize(n, 0.0);
        self.z.resize(n, 0.0);
        self.k.resize(n, 0.0);
        if self.roll_on {
            self.roll.iter_mut().for_each(|c| c.resize(n, 0.0));
        }
    }
    /// The histories in list order.
    pub fn iter(&self) -> impl Iterator<Item = History> + '_ {
        (0..self.len()).map(|k| self.get(k))
    }
    /// Whether all columns have the same length (the rolling ones: that, or none kept).
    pub fn is_consistent(&self) -> bool {
        let n = self.k.len();
        let r = if self.roll_on { n } else { 0 };
        self.x.len() == n
            && self.y.len() == n
            && self.z.len() == n
            && self.roll.iter().all(|c| c.len() == r)
    }

    /// The histories of contacts `order` (positions in these columns), in that order, with
    /// xi negated where `flip` (by output position; all kept where `flip` is empty) says so;
    /// rolling displacements kept if these columns keep them.
    pub fn gathered(
        &self,
        order: impl ExactSizeIterator<Item = usize> + Clone,
        flip: &[bool],
    ) -> HistoryColumns {
        let n = order.len();
        assert!(flip.is_empty() || flip.len() == n);
        let col = |c: &[f64], signed: bool| -> Vec<f64> {
            let mut out = Vec::with_capacity(n);
            if signed && !flip.is_empty() {
                out.extend(
                    order
                        .clone()
                        .zip(flip)
                        .map(|(k, &f)| if f { -c[k] } else { c[k] }),
                );
            } else {
                out.extend(order.clone().map(|k| c[k]));
            }
            out
        };
        let roll = if self.roll_on {
            [
                col(&self.roll[0], false),
                col(&self.roll[1], false),
                col(&self.roll[2], false),
            ]
        } else {
            Default::default()
        };
        HistoryColumns {
            x: col(&self.x, true),
            y: col(&self.y, true),
            z: col(&self.z, true),
            k: col(&self.k, false),
            roll_on: self.roll_on,
            roll,
        }
    }

    /// `v` as columns, keeping rolling displacements if `roll`.
    pub fn from_histories(v: Vec<History>, roll: bool) -> HistoryColumns {
        let mut c = HistoryColumns::default();
        c.keep_roll(roll);
        for h in v {
            c.push(h);
        }
        c
    }
}

impl From<Vec<History>> for HistoryColumns {
    fn from(v: Vec<History>) -> Self {
        let mut c = HistoryColumns::default();
        for h in v {
            c.push(h);
        }
        c
    }
}

/// The histories as a list of [`History`] (the layout sample and checkpoint files have always
/// had), then, from layout version 2 on, the rolling displacements (empty without them).
impl Serialize for HistoryColumns {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        struct List<'a>(&'a HistoryColumns);
        impl Serialize for List<'_> {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                use serde::ser::SerializeSeq;
                let mut seq = s.serialize_seq(Some(self.0.len()))?;
                for h in self.0.iter() {
                    seq.serialize_element(&h)?;
                }
                seq.end()
            }
        }
        let mut t = s.serialize_tuple(2)?;
        t.serialize_element(&List(self))?;
        t.serialize_element(&self.roll)?;
        t.end()
    }
}

impl<'de> Deserialize<'de> for HistoryColumns {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        if !d.is_human_readable() && crate::format::read_version() < 2 {
            return Ok(Vec::<History>::deserialize(d)?.into());
        }
        let (list, roll) = <(Vec<History>, [Vec<f64>; 3])>::deserialize(d)?;
        let mut c: HistoryColumns = list.into();
        let n = c.len();
        if roll.iter().all(|r| r.len() == n) && n > 0 && !roll[0].is_empty() {
            c.roll_on = true;
            c.roll = roll;
        } else if roll.iter().any(|r| !r.is_empty()) {
            return Err(serde::de::Error::custom(
                "rolling displacements of another length than the histories",
            ));
        }
        Ok(c)
    }
}

/// Particle–particle and particle–wall candidate pairs with their history, plus what the
/// neighbour-list rebuild criterion needs (positions at the last build).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ContactSet {
    /// First sphere (slot) of each pair.
    pub pair_i: IndexColumn,
    /// Second sphere (slot) of each pair, > `pair_i`.
    pub pair_j: IndexColumn,
    /// Tangential history of each pair.
    pub pair_hist: HistoryColumns,
    /// Sphere (slot) of each particle–wall pair.
    pub wall_p: IndexColumn,
    /// Wall index of each particle–wall pair.
    pub wall_w: IndexColumn,
    /// Tangential history of each particle–wall pair.
    pub wall_hist: HistoryColumns,
    /// Sphere positions at the last neighbour build, m.
    pub pos_at_build: crate::columns::Vec3Column,
    /// Sphere radii at the last neighbour build, m.
    pub radius_at_build: Vec<f64>,
    /// Wall points at the last neighbour build, m.
    pub wall_at_build: Vec<Vec3>,
    /// Verlet skin the list was built with, m.
    pub skin: f64,
    /// Whether the list must be rebuilt before the next force evaluation.
    pub needs_rebuild: bool,
    /// Largest radius growth of any sphere since the last build, m (it eats into the skin
    /// like a displacement does).
    pub radius_growth: f64,
    /// Number of builds so far.
    pub builds: u64,
}

/// Pairs of the list per chunk within which the list may leave (i, j) order (see
/// [`ContactSet::pair_ranks`]): the pair kernel's chunk of work.
pub const LIST_CHUNK: usize = 512;

/// One chunk's worth of a column, for [`ContactSet::reorder_chunks`].
#[derive(Default)]
struct ChunkScratch {
    u: Vec<u32>,
    f: Vec<f64>,
}

/// Why a pair list is not in the engine's order: the first position found out of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OutOfOrder(pub usize);

impl ContactSet {
    /// Where each pair of the list stands in (i, j) order, for a list in the engine's order:
    /// i < j in every pair, and each chunk of [`LIST_CHUNK`] positions holds the same pairs as
    /// the sorted list's, in at most two runs sorted by (i, j) (a rebuild puts the pairs that
    /// touch first, [`ContactSet::partition_pairs`], so the pair kernel finds the others in
    /// blocks it skips). `Ok(None)` where the list is sorted; else each position's rank.
    pub fn pair_ranks(&self) -> Result<Option<Vec<u32>>, OutOfOrder> {
        let (pi, pj) = (&self.pair_i[..], &self.pair_j[..]);
        let np = pi.len().min(pj.len());
        let key = |k: usize| (pi[k], pj[k]);
        if let Some(k) = (0..np).find(|&k| pi[k] >= pj[k]) {
            return Err(OutOfOrder(k));
        }
        let mut ranks: Option<Vec<u32>> = None;
        let mut last: Option<(u32, u32)> = None;
        for lo in (0..np).step_by(LIST_CHUNK) {
            let hi = (lo + LIST_CHUNK).min(np);
            // The second run starts at the first descent, if any; there must be no other.
            let mid = (lo + 1..hi).find(|&k| key(k - 1) >= key(k)).unwrap_or(hi);
            if let Some(k) = (mid + 1..hi).find(|&k| key(k - 1) >= key(k)) {
                return Err(OutOfOrder(k));
            }
            let first = if mid < hi {
                key(lo).min(key(mid))
            } else {
                key(lo)
            };
            if last.is_some_and(|l| l >= first) {
                return Err(OutOfOrder(lo));
            }
            last = Some(if mid < hi {
                key(mid - 1).max(key(hi - 1))
            } else {
                key(hi - 1)
            });
            if mid == hi {
                if let Some(r) = ranks.as_mut() {
                    r.extend(lo as u32..hi as u32);
                }
                continue;
            }
            let r = ranks.get_or_insert_with(|| (0..lo as u32).collect());
            // Merge the two runs: each position's rank is lo + the pairs before it.
            let (mut a, mut b, mut at) = (lo, mid, lo as u32);
            r.resize(hi, 0);
            while a < mid || b < hi {
                let take_a = b == hi || (a < mid && key(a) < key(b));
                if a < mid && b < hi && key(a) == key(b) {
                    return Err(OutOfOrder(b));
                }
                let k = if take_a { &mut a } else { &mut b };
                r[*k] = at;
                *k += 1;
                at += 1;
            }
        }
        Ok(ranks)
    }

    /// Whether the pair list is in the engine's order (see [`ContactSet::pair_ranks`]) and
    /// the particle–wall list sorted by (particle, wall).
    pub fn is_in_order(&self) -> bool {
        self.pair_ranks().is_ok() && self.wall_pairs_in_order()
    }

    /// Whether the particle–wall list is sorted by (particle, wall).
    fn wall_pairs_in_order(&self) -> bool {
        let m = self.wall_p.len().min(self.wall_w.len());
        (1..m).all(|k| (self.wall_p[k - 1], self.wall_w[k - 1]) <= (self.wall_p[k], self.wall_w[k]))
    }

    /// [`ContactSet::pair_ranks`] of the lists put in the engine's order first if they were
    /// not ([`ContactSet::order_if_needed`]): found once where they were.
    pub fn ordered_pair_ranks(&mut self) -> Option<Vec<u32>> {
        match self.pair_ranks() {
            Ok(r) if self.wall_pairs_in_order() => r,
            _ => {
                self.sort();
                self.pair_ranks()
                    .expect("the contact list was just put in order")
            }
        }
    }

    /// Within each chunk of [`LIST_CHUNK`] positions of a sorted pair list, the pairs where
    /// `first(k)` holds (k a position) moved before the others, each in their order; histories
    /// follow their pairs. Chunk by chunk, through one chunk's scratch space (a large pile's
    /// rebuild holds no second copy of the list).
    pub fn partition_pairs(&mut self, first: impl Fn(usize) -> bool) {
        self.reorder_chunks(|_, lo, hi, order| {
            order.extend((lo..hi).filter(|&k| first(k)));
            order.extend((lo..hi).filter(|&k| !first(k)));
            !order.iter().enumerate().all(|(m, &k)| k == lo + m)
        });
    }

    /// Sorts each chunk of [`LIST_CHUNK`] positions of the pair list by (i, j), chunk by chunk
    /// through one chunk's scratch: a list in the engine's order is then sorted, with no
    /// second copy of it (what [`ContactSet::partition_pairs`] did is undone).
    pub fn sort_chunks(&mut self) {
        self.reorder_chunks(|s, lo, hi, order| {
            let key = |k: usize| (s.pair_i[k], s.pair_j[k]);
            if (lo + 1..hi).all(|k| key(k - 1) < key(k)) {
                return false;
            }
            order.extend(lo..hi);
            order.sort_by_key(|&k| key(k));
            true
        });
    }

    /// Rewrites the pair list chunk by chunk ([`LIST_CHUNK`] positions each, through one
    /// chunk's scratch): `order_of(self, lo, hi, order)` fills the empty `order` with a
    /// permutation of `lo..hi` and says whether the chunk is to be put in it (false leaves
    /// the chunk as it is).
    fn reorder_chunks(
        &mut self,
        mut order_of: impl FnMut(&ContactSet, usize, usize, &mut Vec<usize>) -> bool,
    ) {
        let np = self
            .pair_i
            .len()
            .min(self.pair_j.len())
            .min(self.pair_hist.len());
        let mut order: Vec<usize> = Vec::with_capacity(LIST_CHUNK);
        let mut kept = ChunkScratch::default();
        for lo in (0..np).step_by(LIST_CHUNK) {
            let hi = (lo + LIST_CHUNK).min(np);
            order.clear();
            if order_of(self, lo, hi, &mut order) {
                self.reorder_chunk(lo, &order, &mut kept);
            }
        }
    }

    /// Puts the pairs (with their histories) at positions `order`, a permutation of `lo..lo +
    /// order.len()`, at `lo`, `lo + 1`, … in that order, column by column through the scratch
    /// `kept`.
    fn reorder_chunk(&mut self, lo: usize, order: &[usize], kept: &mut ChunkScratch) {
        let hi = lo + order.len();
        for c in [&mut self.pair_i[..], &mut self.pair_j[..]] {
            kept.u.clear();
            kept.u.extend(order.iter().map(|&k| c[k]));
            c[lo..hi].copy_from_slice(&kept.u);
        }
        let h = &mut self.pair_hist;
        let roll = h.roll_on;
        let [r0, r1, r2] = &mut h.roll;
        for (c, on) in [
            (&mut h.x, true),
            (&mut h.y, true),
            (&mut h.z, true),
            (&mut h.k, true),
            (r0, roll),
            (r1, roll),
            (r2, roll),
        ] {
            if on {
                kept.f.clear();
                kept.f.extend(order.iter().map(|&k| c[k]));
                c[lo..hi].copy_from_slice(&kept.f);
            }
        }
    }

    /// Number of particle–particle candidate pairs.
    pub fn num_pairs(&self) -> usize {
        self.pair_i.len()
    }

    /// Whether every pair names spheres below `spheres` and every sphere–wall pair a sphere
    /// below `spheres` and a wall below `walls`: what the batched kernels need to read the
    /// lists unchecked. A scan of a column only after it changed (see [`IndexColumn`]).
    pub fn indices_in_range(&mut self, spheres: usize, walls: usize) -> bool {
        self.pair_i.all_below(spheres)
            && self.pair_j.all_below(spheres)
            && self.wall_p.all_below(spheres)
            && self.wall_w.all_below(walls)
    }

    /// Replaces the particle–particle pairs by `new_i`/`new_j` (sorted by (i, j)), carrying
    /// over the history of the pairs present in both lists. `new_xi` is scratch space that
    /// becomes the old history buffer (no allocation once capacities have grown).
    pub fn replace_pairs(
        &mut self,
        new_i: &mut Vec<u32>,
        new_j: &mut Vec<u32>,
        new_xi: &mut HistoryColumns,
    ) {
        merge_history(
            (&self.pair_i, &self.pair_j, &self.pair_hist),
            (new_i, new_j),
            new_xi,
        );
        self.pair_i.swap_vec(new_i);
        self.pair_j.swap_vec(new_j);
        std::mem::swap(&mut self.pair_hist, new_xi);
    }

    /// Replaces the particle–wall pairs, as [`ContactSet::replace_pairs`].
    pub fn replace_wall_pairs(
        &mut self,
        new_p: &mut Vec<u32>,
        new_w: &mut Vec<u32>,
        new_xi: &mut HistoryColumns,
    ) {
        merge_history(
            (&self.wall_p, &self.wall_w, &self.wall_hist),
            (new_p, new_w),
            new_xi,
        );
        self.wall_p.swap_vec(new_p);
        self.wall_w.swap_vec(new_w);
        std::mem::swap(&mut self.wall_hist, new_xi);
    }

    /// Whether the lists are sorted: pairs by (i, j) with i < j, particle–wall pairs by
    /// (particle, wall) (the engine's order at its strictest, see [`ContactSet::is_in_order`]).
    pub fn is_sorted(&self) -> bool {
        let n = self.pair_i.len().min(self.pair_j.len());
        let pairs = (0..n).all(|k| {
            self.pair_i[k] < self.pair_j[k]
                && (k == 0
                    || (self.pair_i[k - 1], self.pair_j[k - 1]) < (self.pair_i[k], self.pair_j[k]))
        });
        let m = self.wall_p.len().min(self.wall_w.len());
        let walls = (1..m)
            .all(|k| (self.wall_p[k - 1], self.wall_w[k - 1]) <= (self.wall_p[k], self.wall_w[k]));
        pairs && walls
    }

    /// Puts the lists back in the engine's order (see [`ContactSet::is_in_order`]) if
    /// something else (a hand edit, a file) left them out of it; histories follow their pairs.
    pub fn order_if_needed(&mut self) {
        if !self.is_in_order() {
            self.sort();
        }
    }

    /// Sorts the lists by (i, j) (or (particle, wall)) if they are not; histories follow
    /// their pairs.
    pub fn sort_if_needed(&mut self) {
        if !self.is_sorted() {
            self.sort();
        }
    }

    fn sort(&mut self) {
        let n = self.pos_at_build.len().max(
            self.pair_i
                .iter()
                .chain(&self.pair_j)
                .chain(&self.wall_p)
                .map(|&s| s as usize + 1)
                .max()
                .unwrap_or(0),
        );
        let identity: Vec<u32> = (0..n as u32).collect();
        self.renumber(&identity);
    }

    /// Renames sphere slots after a reordering: slot `s` becomes `new_slot[s]`. The lists are
    /// re-sorted so they stay ordered by their new slots.
    pub fn renumber(&mut self, new_slot: &[u32]) {
        let slots = |k: usize| {
            (
                new_slot[self.pair_i[k] as usize],
                new_slot[self.pair_j[k] as usize],
            )
        };
        let rows = (0..self.pair_i.len()).map(|k| {
            let (a, b) = slots(k);
            (a.min(b), a.max(b))
        });
        // xi is the first body's displacement relative to the second: it changes sign where
        // the two swap roles (the rolling displacement, of the bodies' relative spin about
        // the normal's line, does not).
        let swapped = |k: usize| {
            let (a, b) = slots(k);
            a > b
        };
        (self.pair_i, self.pair_j, self.pair_hist) =
            sort_rows(rows, &self.pair_hist, Some(&swapped));
        let rows =
            (0..self.wall_p.len()).map(|k| (new_slot[self.wall_p[k] as usize], self.wall_w[k]));
        (self.wall_p, self.wall_w, self.wall_hist) = sort_rows(rows, &self.wall_hist, None);
        let old = std::mem::take(&mut self.pos_at_build);
        if !old.is_empty() {
            self.pos_at_build.resize(old.len(), Vec3::ZERO);
            for (s, p) in old.iter().enumerate() {
                self.pos_at_build.set(new_slot[s] as usize, p);
            }
        }
        let old = std::mem::take(&mut self.radius_at_build);
        if !old.is_empty() {
            self.radius_at_build = vec![0.0; old.len()];
            for (s, r) in old.into_iter().enumerate() {
                self.radius_at_build[new_slot[s] as usize] = r;
            }
        }
    }
}

/// A list's rows (first, second), distinct, sorted, with their histories `hist` (by the rows'
/// positions) following them, xi negated where `flip(position)`. Sorted as (key, position)
/// pairs of 16 bytes and each history column then gathered once: the order a sort of whole
/// (first, second, history) rows gives, without moving the histories through the sort.
fn sort_rows(
    rows: impl Iterator<Item = (u32, u32)>,
    hist: &HistoryColumns,
    flip: Option<&dyn Fn(usize) -> bool>,
) -> (IndexColumn, IndexColumn, HistoryColumns) {
    let mut keys: Vec<(u64, u32)> = rows
        .enumerate()
        .map(|(k, (a, b))| (((a as u64) << 32) | b as u64, k as u32))
        .collect();
    keys.sort_unstable();
    let order = keys.iter().map(|&(_, k)| k as usize);
    let flips: Vec<bool> = flip.map_or(Vec::new(), |f| order.clone().map(f).collect());
    (
        keys.iter().map(|&(key, _)| (key >> 32) as u32).collect(),
        keys.iter().map(|&(key, _)| key as u32).collect(),
        hist.gathered(order, &flips),
    )
}

/// Fills `out_xi` with the history of each new pair: the old pair's where (a, b) was already
/// listed, zero otherwise. Both lists are sorted lexicographically, so one merge pass does it.
fn merge_history(
    old: (&[u32], &[u32], &HistoryColumns),
    new: (&[u32], &[u32]),
    out_xi: &mut HistoryColumns,
) {
    let (oa, ob, oxi) = old;
    let (na, nb) = new;
    out_xi.clear();
    out_xi.keep_roll(oxi.has_roll());
    out_xi.resize(na.len());
    let mut k = 0;
    for m in 0..na.len() {
        let key = (na[m], nb[m]);
        while k < oa.len() && (oa[k], ob[k]) < key {
            k += 1;
        }
        if k < oa.len() && (oa[k], ob[k]) == key {
            out_xi.set(m, oxi.get(k));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn history_survives_a_rebuild_and_new_pairs_start_at_zero() {
        let mut c = ContactSet {
            pair_i: vec![0, 0, 1].into(),
            pair_j: vec![1, 2, 2].into(),
            pair_hist: [Vec3::X, Vec3::Y, Vec3::Z]
                .map(|xi| History {
                    xi,
                    k_t: 1.0,
                    ..Default::default()
                })
                .to_vec()
                .into(),
            ..Default::default()
        };
        let mut ni = vec![0, 1, 1];
        let mut nj = vec![2, 2, 3];
        let mut nx = HistoryColumns::default();
        c.replace_pairs(&mut ni, &mut nj, &mut nx);
        let xi: Vec<Vec3> = c.pair_hist.iter().map(|h| h.xi).collect();
        assert_eq!(xi, vec![Vec3::Y, Vec3::Z, Vec3::ZERO]);
    }

    /// `renumber` gives what sorting whole (i, j, history) rows by the renamed (i, j) gives
    /// (the way it was done before): pairs, walls, xi negated where the bodies swap, the
    /// rolling displacements and stiffnesses as they were, every bit.
    #[test]
    fn renumber_matches_sorting_whole_rows() {
        let n = 300u32;
        // A permutation of the slots, and a list with pairs and wall pairs in any order.
        let new_slot: Vec<u32> = (0..n).map(|s| (s * 113 + 7) % n).collect();
        let mut pairs = Vec::new();
        for i in 0..n {
            for d in [1, 2, 17, 40] {
                if i + d < n && (i * 7 + d) % 5 != 0 {
                    pairs.push((i, i + d));
                }
            }
        }
        // Not in order (renumber also sorts a list left unsorted).
        pairs.reverse();
        let hist = |k: usize| History {
            xi: Vec3::new(
                k as f64 + 0.5,
                -(k as f64),
                if k.is_multiple_of(3) { 0.0 } else { 1.0 },
            ),
            k_t: 1e3 + k as f64,
            roll: Vec3::new(0.25 * k as f64, 1.0, -2.0),
        };
        for roll in [false, true] {
            let mut ph = HistoryColumns::default();
            ph.keep_roll(roll);
            (0..pairs.len()).for_each(|k| ph.push(hist(k)));
            let walls: Vec<(u32, u32)> = (0..n).rev().step_by(3).map(|p| (p, p % 4)).collect();
            let mut wh = HistoryColumns::default();
            wh.keep_roll(roll);
            (0..walls.len()).for_each(|k| wh.push(hist(1000 + k)));
            let mut c = ContactSet {
                pair_i: pairs.iter().map(|p| p.0).collect(),
                pair_j: pairs.iter().map(|p| p.1).collect(),
                pair_hist: ph.clone(),
                wall_p: walls.iter().map(|w| w.0).collect(),
                wall_w: walls.iter().map(|w| w.1).collect(),
                wall_hist: wh.clone(),
                ..Default::default()
            };
            c.renumber(&new_slot);
            let mut rows: Vec<(u32, u32, History)> = pairs
                .iter()
                .enumerate()
                .map(|(k, &(i, j))| {
                    let (a, b) = (new_slot[i as usize], new_slot[j as usize]);
                    let mut h = ph.get(k);
                    if a > b {
                        h.xi = -h.xi;
                    }
                    (a.min(b), a.max(b), h)
                })
                .collect();
            rows.sort_by_key(|&(a, b, _)| (a, b));
            assert!(rows.iter().any(|r| r.2.xi.x < 0.0), "some pairs swap");
            assert_eq!(
                c.pair_i.to_vec(),
                rows.iter().map(|r| r.0).collect::<Vec<_>>()
            );
            assert_eq!(
                c.pair_j.to_vec(),
                rows.iter().map(|r| r.1).collect::<Vec<_>>()
            );
            let want = HistoryColumns::from_histories(rows.iter().map(|r| r.2).collect(), roll);
            let bits = |h: &HistoryColumns| -> Vec<u64> {
                h.iter()
                    .flat_map(|h| [h.xi.x, h.xi.y, h.xi.z, h.k_t, h.roll.x, h.roll.y, h.roll.z])
                    .map(f64::to_bits)
                    .collect()
            };
            assert_eq!(c.pair_hist.has_roll(), roll);
            assert_eq!(bits(&c.pair_hist), bits(&want));
            let mut wrows: Vec<(u32, u32, History)> = walls
                .iter()
                .enumerate()
                .map(|(k, &(p, w))| (new_slot[p as usize], w, wh.get(k)))
                .collect();
            wrows.sort_by_key(|&(a, b, _)| (a, b));
            assert_eq!(
                c.wall_p.to_vec(),
                wrows.iter().map(|r| r.0).collect::<Vec<_>>()
            );
            assert_eq!(
                c.wall_w.to_vec(),
                wrows.iter().map(|r| r.1).collect::<Vec<_>>()
            );
            let want = HistoryColumns::from_histories(wrows.iter().map(|r| r.2).collect(), roll);
            assert_eq!(bits(&c.wall_hist), bits(&want));
        }
    }

    /// A sorted list of `np` pairs (i, i + 1 + m), each with its position as the history's x.
    fn sorted_list(np: usize) -> ContactSet {
        let (pi, pj): (Vec<u32>, Vec<u32>) =
            (0..np as u32).map(|k| (k / 3, k / 3 + 1 + k % 3)).unzip();
        let hist: Vec<History> = (0..np)
            .map(|k| History {
                xi: Vec3::new(k as f64, 0.0, 0.0),
                ..Default::default()
            })
            .collect();
        ContactSet {
            pair_i: pi.into(),
            pair_j: pj.into(),
            pair_hist: hist.into(),
            ..Default::default()
        }
    }

    #[test]
    fn pairs_partitioned_within_chunks_keep_their_ranks_and_histories() {
        // Three chunks and a short last one.
        let np = 3 * LIST_CHUNK + 77;
        let sorted = sorted_list(np);
        assert_eq!(sorted.pair_ranks(), Ok(None));
        let mut c = sorted.clone();
        let first = |k: usize| k % 3 == 1 || k.is_multiple_of(7);
        c.partition_pairs(first);
        assert!(c.is_in_order() && !c.is_sorted());
        let ranks = c.pair_ranks().unwrap().expect("not sorted");
        for (k, &r) in ranks.iter().enumerate() {
            let r = r as usize;
            assert_eq!(r / LIST_CHUNK, k / LIST_CHUNK, "a pair left its chunk");
            assert_eq!(
                (c.pair_i[k], c.pair_j[k]),
                (sorted.pair_i[r], sorted.pair_j[r])
            );
            assert_eq!(
                c.pair_hist.get(k).xi.x,
                r as f64,
                "the history follows its pair"
            );
        }
        // In each chunk the chosen pairs come first, each run in (i, j) order.
        for lo in (0..np).step_by(LIST_CHUNK) {
            let hi = (lo + LIST_CHUNK).min(np);
            let chosen = (lo..hi).filter(|&r| first(r)).count();
            assert!((lo..lo + chosen).all(|k| first(ranks[k] as usize)));
            assert!((lo + 1..lo + chosen).all(|k| ranks[k - 1] < ranks[k]));
            assert!((lo + chosen + 1..hi).all(|k| ranks[k - 1] < ranks[k]));
        }
        // Sorting its chunks gives the list back.
        c.sort_chunks();
        assert!(c.is_sorted());
        assert!(c.pair_i == sorted.pair_i && c.pair_j == sorted.pair_j);
        assert!(c.pair_hist.iter().eq(sorted.pair_hist.iter()));
        // A partition that chooses every pair, or none, leaves the sorted list as it is.
        for all in [true, false] {
            let mut d = sorted.clone();
            d.partition_pairs(|_| all);
            assert!(d.pair_i == sorted.pair_i && d.pair_j == sorted.pair_j);
            assert!(d.pair_hist.iter().eq(sorted.pair_hist.iter()));
        }
    }

    #[test]
    fn lists_out_of_the_engines_order_are_found() {
        let np = 2 * LIST_CHUNK;
        let swap = |a: usize, b: usize| {
            let mut c = sorted_list(np);
            c.pair_i.swap(a, b);
            c.pair_j.swap(a, b);
            c
        };
        // One descent within a chunk is two runs: in order.
        let mut two_runs = sorted_list(np);
        two_runs.partition_pairs(|k| k.is_multiple_of(2));
        assert!(two_runs.pair_ranks().unwrap().is_some());
        // Three runs in a chunk.
        let c = swap(10, 20);
        assert!(matches!(c.pair_ranks(), Err(OutOfOrder(_))));
        // A pair in another chunk.
        let c = swap(LIST_CHUNK - 1, LIST_CHUNK);
        assert!(c.pair_ranks().is_err());
        // i >= j.
        let mut c = sorted_list(np);
        c.pair_j[5] = c.pair_i[5];
        assert_eq!(c.pair_ranks(), Err(OutOfOrder(5)));
        // A pair listed twice, once in each run.
        let mut c = sorted_list(8);
        let (i, j) = (c.pair_i[2], c.pair_j[2]);
        c.pair_i[7] = i;
        c.pair_j[7] = j;
        c.pair_i[6] = 0;
        c.pair_j[6] = 1;
        assert!(c.pair_ranks().is_err());
        // Put back in order by sorting.
        let mut c = swap(10, 20);
        c.order_if_needed();
        assert_eq!(c.pair_ranks(), Ok(None));
    }
}
