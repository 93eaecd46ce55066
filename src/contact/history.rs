//! The contact list: candidate pairs from the neighbour search, each with its tangential history.
//!
//! Pairs are kept sorted by (i, j) with i < j (a half list), and particle–wall pairs by
//! (particle, wall). A pair's history is the tangential displacement xi (m); it is zero while
//! the pair does not touch and is forgotten the moment it stops touching. When the neighbour
//! list is rebuilt the history of every surviving pair is carried over by a merge of the two
//! sorted lists.

use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// The history of one contact: what the tangential law remembers between steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct History {
    /// Tangential displacement of the first body relative to the second, m.
    pub xi: Vec3,
    /// Tangential stiffness at the last step, N/m (0 for a new contact).
    pub k_t: f64,
}

/// Particle–particle and particle–wall candidate pairs with their history, plus what the
/// neighbour-list rebuild criterion needs (positions at the last build).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ContactSet {
    /// First sphere (slot) of each pair.
    pub pair_i: Vec<u32>,
    /// Second sphere (slot) of each pair, > `pair_i`.
    pub pair_j: Vec<u32>,
    /// Tangential history of each pair.
    pub pair_hist: Vec<History>,
    /// Sphere (slot) of each particle–wall pair.
    pub wall_p: Vec<u32>,
    /// Wall index of each particle–wall pair.
    pub wall_w: Vec<u32>,
    /// Tangential history of each particle–wall pair.
    pub wall_hist: Vec<History>,
    /// Sphere positions at the last neighbour build, m.
    pub pos_at_build: Vec<Vec3>,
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

impl ContactSet {
    /// Number of particle–particle candidate pairs.
    pub fn num_pairs(&self) -> usize {
        self.pair_i.len()
    }

    /// Replaces the particle–particle pairs by `new_i`/`new_j` (sorted by (i, j)), carrying
    /// over the history of the pairs present in both lists. `new_xi` is scratch space that
    /// becomes the old history buffer (no allocation once capacities have grown).
    pub fn replace_pairs(
        &mut self,
        new_i: &mut Vec<u32>,
        new_j: &mut Vec<u32>,
        new_xi: &mut Vec<History>,
    ) {
        merge_history(
            (&self.pair_i, &self.pair_j, &self.pair_hist),
            (new_i, new_j),
            new_xi,
        );
        std::mem::swap(&mut self.pair_i, new_i);
        std::mem::swap(&mut self.pair_j, new_j);
        std::mem::swap(&mut self.pair_hist, new_xi);
    }

    /// Replaces the particle–wall pairs, as [`ContactSet::replace_pairs`].
    pub fn replace_wall_pairs(
        &mut self,
        new_p: &mut Vec<u32>,
        new_w: &mut Vec<u32>,
        new_xi: &mut Vec<History>,
    ) {
        merge_history(
            (&self.wall_p, &self.wall_w, &self.wall_hist),
            (new_p, new_w),
            new_xi,
        );
        std::mem::swap(&mut self.wall_p, new_p);
        std::mem::swap(&mut self.wall_w, new_w);
        std::mem::swap(&mut self.wall_hist, new_xi);
    }

    /// Renames sphere slots after a reordering: slot `s` becomes `new_slot[s]`. The lists are
    /// re-sorted so they stay ordered by their new slots.
    pub fn renumber(&mut self, new_slot: &[u32]) {
        let mut pp: Vec<(u32, u32, History)> = (0..self.pair_i.len())
            .map(|k| {
                let a = new_slot[self.pair_i[k] as usize];
                let b = new_slot[self.pair_j[k] as usize];
                let mut h = self.pair_hist[k];
                if a > b {
                    h.xi = -h.xi;
                }
                (a.min(b), a.max(b), h)
            })
            .collect();
        pp.sort_unstable_by_key(|&(a, b, _)| (a, b));
        self.pair_i = pp.iter().map(|p| p.0).collect();
        self.pair_j = pp.iter().map(|p| p.1).collect();
        self.pair_hist = pp.iter().map(|p| p.2).collect();
        let mut wp: Vec<(u32, u32, History)> = (0..self.wall_p.len())
            .map(|k| {
                (
                    new_slot[self.wall_p[k] as usize],
                    self.wall_w[k],
                    self.wall_hist[k],
                )
            })
            .collect();
        wp.sort_unstable_by_key(|&(a, b, _)| (a, b));
        self.wall_p = wp.iter().map(|p| p.0).collect();
        self.wall_w = wp.iter().map(|p| p.1).collect();
        self.wall_hist = wp.iter().map(|p| p.2).collect();
        let old = std::mem::take(&mut self.pos_at_build);
        if !old.is_empty() {
            self.pos_at_build = vec![Vec3::ZERO; old.len()];
            for (s, p) in old.into_iter().enumerate() {
                self.pos_at_build[new_slot[s] as usize] = p;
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

/// Fills `out_xi` with the history of each new pair: the old pair's where (a, b) was already
/// listed, zero otherwise. Both lists are sorted lexicographically, so one merge pass does it.
fn merge_history(
    old: (&[u32], &[u32], &[History]),
    new: (&[u32], &[u32]),
    out_xi: &mut Vec<History>,
) {
    let (oa, ob, oxi) = old;
    let (na, nb) = new;
    out_xi.clear();
    out_xi.resize(na.len(), History::default());
    let mut k = 0;
    for m in 0..na.len() {
        let key = (na[m], nb[m]);
        while k < oa.len() && (oa[k], ob[k]) < key {
            k += 1;
        }
        if k < oa.len() && (oa[k], ob[k]) == key {
            out_xi[m] = oxi[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn history_survives_a_rebuild_and_new_pairs_start_at_zero() {
        let mut c = ContactSet {
            pair_i: vec![0, 0, 1],
            pair_j: vec![1, 2, 2],
            pair_hist: [Vec3::X, Vec3::Y, Vec3::Z]
                .map(|xi| History { xi, k_t: 1.0 })
                .to_vec(),
            ..Default::default()
        };
        let mut ni = vec![0, 1, 1];
        let mut nj = vec![2, 2, 3];
        let mut nx = Vec::new();
        c.replace_pairs(&mut ni, &mut nj, &mut nx);
        let xi: Vec<Vec3> = c.pair_hist.iter().map(|h| h.xi).collect();
        assert_eq!(xi, vec![Vec3::Y, Vec3::Z, Vec3::ZERO]);
    }
}
