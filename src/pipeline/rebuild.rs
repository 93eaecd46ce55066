//! Neighbour-list rebuilds: the Verlet list with history carried over, the Morton reordering
//! of the spheres, and the per-sphere contact index the gather reads.

use super::{Pipeline, StepParams};
use crate::contact::ContactSet;
use crate::neighbor::build_wall_pairs;
use crate::particles::ParticleSet;
use crate::walls::WallSet;

impl Pipeline {
    /// Rebuilds the Verlet list (pairs and wall pairs), carrying history over.
    pub fn rebuild(
        &mut self,
        params: &StepParams,
        particles: &mut ParticleSet,
        walls: &WallSet,
        contacts: &mut ContactSet,
    ) {
        contacts.skin = params.skin;
        if params.reorder {
            self.reorder(particles, contacts);
        }
        // The grid works on a list of vectors: copied once per build into scratch space.
        self.tmp_pos.clear();
        self.tmp_pos.extend(particles.pos.iter());
        let build = if self.one_grid {
            crate::neighbor::CellGrid::build_pairs_one_grid
        } else {
            crate::neighbor::CellGrid::build_pairs
        };
        build(
            &mut self.grid,
            &self.tmp_pos,
            &particles.radius,
            params.skin,
            &mut self.tmp_a,
            &mut self.tmp_b,
        );
        contacts.replace_pairs(&mut self.tmp_a, &mut self.tmp_b, &mut self.tmp_xi);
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
        self.wall_ref.clone_from(&particles.pos);
        self.wall_ref_valid = true;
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
        self.wall_builds += 1;
        if self.adj_valid {
            self.build_wall_index(particles.len(), contacts);
        }
    }

    /// Renumbers the spheres in Morton order of their cells (ties by slot, so the order is a
    /// function of the state alone), carrying the contact list along.
    pub(super) fn reorder(&mut self, particles: &mut ParticleSet, contacts: &mut ContactSet) {
        let n = particles.len();
        if n < 2 {
            return;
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
            return;
        }
        let order: Vec<usize> = keys.iter().map(|&(_, i)| i as usize).collect();
        let mut new_slot = vec![0u32; n];
        for (k, &old) in order.iter().enumerate() {
            new_slot[old] = k as u32;
        }
        particles.permute(&order);
        contacts.renumber(&new_slot);
        self.adj_valid = false;
    }

    /// Builds the per-sphere contact index from the contact set (serial, in a fixed order).
    pub(super) fn build_adjacency(&mut self, n: usize, contacts: &mut ContactSet) {
        // The gather relies on the half list's order (sorted by (i, j), i < j): then a
        // sphere's pairs as i are one contiguous range, and come after all its pairs as j.
        contacts.sort_if_needed();
        let np = contacts.pair_i.len();
        assert!(
            2 * np < u32::MAX as usize,
            "contact list too long for u32 entries"
        );
        self.adj_start.clear();
        self.adj_start.resize(n + 1, 0);
        for k in 0..np {
            self.adj_start[contacts.pair_i[k] as usize + 1] += 1;
            self.adj_start[contacts.pair_j[k] as usize + 1] += 1;
        }
        for i in 0..n {
            self.adj_start[i + 1] += self.adj_start[i];
        }
        self.adj.clear();
        self.adj.resize(self.adj_start[n] as usize, 0);
        self.tmp_a.clear();
        self.tmp_a.extend_from_slice(&self.adj_start[..n]);
        // As j first (every pair with this sphere as j has a smaller i, so it comes earlier in
        // the list), then as i, both in list order.
        for k in 0..np {
            let j = contacts.pair_j[k] as usize;
            self.adj[self.tmp_a[j] as usize] = (np + k) as u32;
            self.tmp_a[j] += 1;
        }
        self.adj_mid.clear();
        self.adj_mid.extend_from_slice(&self.tmp_a);
        for k in 0..np {
            let i = contacts.pair_i[k] as usize;
            self.adj[self.tmp_a[i] as usize] = k as u32;
            self.tmp_a[i] += 1;
        }
        super::schedule::readers(&contacts.pair_i, &contacts.pair_j, n, &mut self.readers);
        self.adj_pairs = np;
        let (pi, pj) = (&contacts.pair_i, &contacts.pair_j);
        self.half_ordered = (0..np).all(|k| pi[k] < pj[k] && (k == 0 || pi[k - 1] <= pi[k]));
        self.build_wall_index(n, contacts);
        self.adj_valid = true;
    }

    /// The per-sphere ranges of the sphere–wall list (sorted by sphere).
    fn build_wall_index(&mut self, n: usize, contacts: &ContactSet) {
        crate::neighbor::bucket_starts(contacts.wall_p.iter().copied(), n, &mut self.wall_start);
    }
}
