//! Neighbour-list rebuilds: the Verlet list with history carried over, the Morton reordering
//! of the spheres, and the per-sphere contact index the gather reads.

use super::{Pipeline, StepParams, CONTACT_CHUNK, PARTICLE_CHUNK, REC_F64, RING_SLOTS};
use crate::contact::ContactSet;
use crate::neighbor::build_wall_pairs;
use crate::particles::ParticleSet;
use crate::team::Crew;
use crate::walls::WallSet;

impl Pipeline {
    /// Rebuilds the Verlet list (pairs and wall pairs), carrying history over.
    pub fn rebuild(
        &mut self,
        crew: Option<&Crew>,
        params: &StepParams,
        particles: &mut ParticleSet,
        walls: &WallSet,
        contacts: &mut ContactSet,
    ) {
        contacts.skin = params.skin;
        // The history carries over by a merge of two lists sorted by (i, j): a renumbering
        // sorts the whole list (its pairs are distinct, so the result does not depend on the
        // order it had); else the chunks' runs are merged in place (the whole list sorted only
        // if it was out of the engine's order).
        if !(params.reorder && self.reorder(particles, contacts)) {
            contacts.sort_chunks();
            contacts.sort_if_needed();
        }
        // The grid works on a list of vectors: copied once per build into scratch space.
        self.tmp_pos.clear();
        self.tmp_pos.extend(particles.pos.iter());
        let build = if self.one_grid {
            crate::neighbor::CellGrid::one_grid
        } else {
            crate::neighbor::CellGrid::build_pairs_on
        };
        build(
            &mut self.grid,
            crew,
            &self.tmp_pos,
            &particles.radius,
            params.skin,
            &mut self.tmp_a,
            &mut self.tmp_b,
        );
        contacts.replace_pairs(&mut self.tmp_a, &mut self.tmp_b, &mut self.tmp_xi);
        // About a third of the listed pairs of a settled pile are apart, spread through the
        // list: within each chunk of it, the pairs that touch now go first, so the kernel
        // finds the others together in blocks that it skips once their distances are known.
        // The records and the gather keep (i, j) order (see `build_adjacency`): the bits do
        // not depend on this order.
        if !self.no_partition {
            let (pos, radius) = (&self.tmp_pos, &particles.radius);
            let (pi, pj) = (&contacts.pair_i, &contacts.pair_j);
            let touch: Vec<bool> = (0..pi.len())
                .map(|k| {
                    let (i, j) = (pi[k] as usize, pj[k] as usize);
                    let sum = radius[i] + radius[j];
                    (pos[j] - pos[i]).norm2() < sum * sum
                })
                .collect();
            contacts.partition_pairs(|k| touch[k]);
        }
        build_wall_pairs(
            &self.tmp_pos,
            &particles.radius,
            walls,
            params.skin,
            &mut self.tmp_a,
            &mut self.tmp_b,
        );
        contacts.replace_wall_pairs(&mut self.tmp_a, &mut self.tmp_b, &mut self.tmp_xi);
        contacts.pos_at_build.clone_from(&particles.pos);
        // The sphere-wall list was built from these positions too: `wall_ref` is not read
        // until a rebuild of that list alone writes it.
        self.wall_ref_valid = true;
        self.wall_ref_same = true;
        contacts.radius_at_build.clear();
        contacts
            .radius_at_build
            .extend_from_slice(&particles.radius);
        contacts.wall_at_build.clear();
        contacts
            .wall_at_build
            .extend(walls.walls.iter().map(|w| w.point));
        contacts.needs_rebuild = false;
        contacts.radius_growth = 0.0;
        contacts.builds += 1;
        self.adj_valid = false;
    }

    /// Rebuilds the sphere–wall list alone (history carried over), when the spheres moved
    /// towards a wall by up to half the skin but not relative to each other.
    pub(super) fn rebuild_walls(
        &mut self,
        particles: &ParticleSet,
        walls: &WallSet,
        contacts: &mut ContactSet,
    ) {
        self.tmp_pos.clear();
        self.tmp_pos.extend(particles.pos.iter());
        build_wall_pairs(
            &self.tmp_pos,
            &particles.radius,
            walls,
            contacts.skin,
            &mut self.tmp_a,
            &mut self.tmp_b,
        );
        contacts.replace_wall_pairs(&mut self.tmp_a, &mut self.tmp_b, &mut self.tmp_xi);
        self.wall_ref.clone_from(&particles.pos);
        self.wall_ref_valid = true;
        self.wall_ref_same = false;
        self.wall_builds += 1;
        if self.adj_valid {
            self.build_wall_index(particles.len(), contacts);
        }
    }

    /// Renumbers the spheres in Morton order of their cells (ties by slot, so the order is a
    /// function of the state alone), carrying the contact list along; whether it did (the
    /// lists are then sorted: see [`ContactSet::renumber`]).
    pub(super) fn reorder(
        &mut self,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet,
    ) -> bool {
        let n = particles.len();
        if n < 2 {
            return false;
        }
        let mut lo = particles.pos(0);
        for p in particles.pos.iter() {
            lo = lo.min(p);
        }
        let cell = 2.0 * particles.max_radius();
        let spread = |v: f64| -> u64 {
            // 21 bits per axis, spread to every third bit.
            let mut x = (v.max(0.0) as u64).min((1 << 21) - 1);
            x = (x | (x << 32)) & 0x1f00000000ffff;
            x = (x | (x << 16)) & 0x1f0000ff0000ff;
            x = (x | (x << 8)) & 0x100f00f00f00f00f;
            x = (x | (x << 4)) & 0x10c30c30c30c30c3;
            (x | (x << 2)) & 0x1249249249249249
        };
        let mut keys: Vec<(u64, u32)> = (0..n)
            .map(|i| {
                let q = (particles.pos(i) - lo) * (1.0 / cell);
                (
                    spread(q.x) | (spread(q.y) << 1) | (spread(q.z) << 2),
                    i as u32,
                )
            })
            .collect();
        keys.sort_unstable();
        if keys.iter().enumerate().all(|(k, &(_, i))| k == i as usize) {
            return false;
        }
        let order: Vec<usize> = keys.iter().map(|&(_, i)| i as usize).collect();
        let mut new_slot = vec![0u32; n];
        for (k, &old) in order.iter().enumerate() {
            new_slot[old] = k as u32;
        }
        particles.permute(&order);
        contacts.renumber(&new_slot);
        self.adj_valid = false;
        true
    }

    /// Builds the per-sphere contact index from the contact set (serial, in a fixed order).
    pub(super) fn build_adjacency(&mut self, n: usize, contacts: &mut ContactSet) {
        // The gather relies on the half list's (i, j) order, i < j: then a sphere's pairs as
        // i are one contiguous range, and come after all its pairs as j. The kernel runs the
        // list in the contact set's order, which may differ within chunks (see
        // `ContactSet::pair_ranks`), and puts each pair's records at its rank in (i, j) order.
        let ranks = contacts.ordered_pair_ranks();
        let np = contacts.pair_i.len();
        assert!(
            2 * np * REC_F64 < u32::MAX as usize,
            "contact list too long for u32 entries"
        );
        // The list in (i, j) order: the pair of rank r.
        let (mut si, mut sj) = (
            std::mem::take(&mut self.sorted_i),
            std::mem::take(&mut self.tmp_b),
        );
        match &ranks {
            None => {
                si.clear();
                si.extend_from_slice(&contacts.pair_i);
                sj.clear();
                sj.extend_from_slice(&contacts.pair_j);
            }
            Some(r) => {
                si.resize(np, 0);
                sj.resize(np, 0);
                for (k, &r) in r.iter().enumerate() {
                    si[r as usize] = contacts.pair_i[k];
                    sj[r as usize] = contacts.pair_j[k];
                }
            }
        }
        self.adj_start.clear();
        self.adj_start.resize(n + 1, 0);
        for k in 0..np {
            self.adj_start[si[k] as usize + 1] += 1;
            self.adj_start[sj[k] as usize + 1] += 1;
        }
        for i in 0..n {
            self.adj_start[i + 1] += self.adj_start[i];
        }
        self.adj.clear();
        self.adj.resize(self.adj_start[n] as usize, 0);
        self.tmp_a.clear();
        self.tmp_a.extend_from_slice(&self.adj_start[..n]);
        // As j first (every pair with this sphere as j has a smaller i, so it comes earlier in
        // (i, j) order), then as i, both in that order; an entry names its record (rank r's
        // at r, its second at np + r) by the record's first f64, so that the gather's load
        // takes it as an address's scaled index.
        for (r, &j) in sj.iter().enumerate() {
            let j = j as usize;
            self.adj[self.tmp_a[j] as usize] = ((np + r) * REC_F64) as u32;
            self.tmp_a[j] += 1;
        }
        self.adj_mid.clear();
        self.adj_mid.extend_from_slice(&self.tmp_a);
        for (r, &i) in si.iter().enumerate() {
            let i = i as usize;
            self.adj[self.tmp_a[i] as usize] = (r * REC_F64) as u32;
            self.tmp_a[i] += 1;
        }
        // A chunk of the list holds the same pairs in either order.
        super::schedule::readers(&si, &sj, n, &mut self.readers);
        super::schedule::gather_points(&si, n, &mut self.gather_points);
        self.adj_pairs = np;
        self.half_ordered = (0..np).all(|k| si[k] < sj[k] && (k == 0 || si[k - 1] <= si[k]));
        self.sorted_i = si;
        self.tmp_b = sj;
        self.pair_forces.set_layout(ranks.as_deref().unwrap_or(&[]));
        self.build_wall_index(n, contacts);
        self.adj_valid = true;
        self.ring_valid = false;
        self.pair_rows_ok = false;
    }

    /// The slots of the records' ring (see [`super::RecordRing`]) for the present index, and
    /// the ring's index `ring_adj`. `interleave` gathers chunk c of the spheres once the kernel
    /// has run the list up to `g(c)`, the first multiple of the chunk length at or past the
    /// pairs with i in or before c; the gather reads a pair's records when it gathers the
    /// chunks of its i and of its j, the later being j's. The pair of rank r (in (i, j)
    /// order, where the kernel writes each pair's records) may then take slot r mod L of L
    /// slots reused in turn where the next pair that takes that slot, of rank r + L or later,
    /// is run no sooner than j's chunk is gathered: where g(chunk of j) <= r + L. The others
    /// (a few, whose j lies far along the curve from i) get slots of their own after those L.
    pub(super) fn build_ring(&mut self, n: usize, contacts: &ContactSet) {
        let np = contacts.pair_i.len();
        assert!(self.adj_valid && self.adj_pairs == np && self.sorted_i.len() == np);
        // Sized for the list first, as the kernel would (which would forget the ring's slots).
        self.pair_forces.resize(np);
        let slot = &self.pair_forces.slot;
        let rank = |k: usize| if slot.is_empty() { k } else { slot[k] as usize };
        // j by rank.
        let mut sj = vec![0u32; np];
        for (k, &j) in contacts.pair_j.iter().enumerate() {
            sj[rank(k)] = j;
        }
        let (pc, cc) = (PARTICLE_CHUNK, CONTACT_CHUNK);
        // The interleave's gather points, in pairs (a chunk of the list at most past the
        // list's end, which no rank reaches).
        assert!(self.gather_points.len() == n.div_ceil(pc));
        let g: Vec<usize> = self
            .gather_points
            .iter()
            .map(|&p| p as usize * cc)
            .collect();
        let reuse = if self.ring_reuse == 0 {
            RING_SLOTS
        } else {
            self.ring_reuse
        };
        let reused = reuse.min(np).max(1);
        let mut far = 0;
        let by_rank: Vec<u32> = sj
            .iter()
            .enumerate()
            .map(|(r, &j)| {
                if g[j as usize / pc] <= r + reused {
                    (r % reused) as u32
                } else {
                    far += 1;
                    (reused + far - 1) as u32
                }
            })
            .collect();
        let len = reused + far;
        assert!(
            2 * len * REC_F64 < u32::MAX as usize,
            "contact list too long for u32 entries"
        );
        let ring = &mut self.pair_forces.ring;
        ring.slot.clear();
        ring.slot.extend((0..np).map(|k| by_rank[rank(k)]));
        ring.len = len;
        // Sized by the kernel, which knows whether the second records are written.
        ring.rec.clear();
        self.ring_adj.clear();
        self.ring_adj.extend(self.adj.iter().map(|&e| {
            let e = e as usize / REC_F64;
            let s = if e >= np {
                len as u32 + by_rank[e - np]
            } else {
                by_rank[e]
            };
            s * REC_F64 as u32
        }));
        self.ring_slots = len;
        self.ring_reused = reused;
        self.ring_valid = true;
    }

    /// The per-sphere ranges of the sphere–wall list (sorted by sphere).
    fn build_wall_index(&mut self, n: usize, contacts: &ContactSet) {
        crate::neighbor::bucket_starts(contacts.wall_p.iter().copied(), n, &mut self.wall_start);
    }
}
