//! Neighbour search: a uniform cell grid feeding a Verlet list with a skin.
//!
//! Two spheres are listed when their surfaces are closer than the skin:
//! |x_i - x_j| < r_i + r_j + skin. The list stays valid until some sphere has moved more than
//! half the skin since the build (then two spheres may have closed the gap), or a wall has.
//! Building is O(N): spheres are counting-sorted into cubic cells of side 2 r_max + skin and each
//! sphere looks at the 27 cells around its own.
//!
//! Where the radii differ by more than a factor [`CLASS_RATIO`], one grid sized by the largest
//! sphere makes every small sphere test hundreds of others: then the spheres are split into
//! size classes (radius bands of a factor 2), each with a grid of its own sized by its own
//! largest sphere, and each pair of classes is searched on the coarser class's grid from the
//! finer class's spheres, over the cells within r_i + r_max(class) + skin (LAMMPS'
//! `neighbor multi`, in 't Veld, Plimpton & Grest 2008). The pairs come out sorted by (i, j)
//! whatever the grid, so the list, and the results, do not depend on how it was found.

use crate::math::Vec3;
use crate::team::Crew;
use crate::walls::WallSet;

/// Spheres per run of a one-grid search on a team (see [`CellGrid::build_pairs_on`]): enough
/// that a run's set-up is small beside its search.
const SEARCH_RUN: usize = 512;

/// Reusable scratch space of the cell grid (kept between builds so no step allocates once the
/// buffers have grown).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    scratch: Vec<u32>,
    /// Cell counts along x, y, z of the last build.
    pub dims: [usize; 3],
    /// Cell side of the last build, m (of the finest class's grid where there are several).
    pub cell_size: f64,
    /// Size classes of the last build: 1 where one grid served (the one-radius path).
    pub classes: usize,
    /// Distance tests of the last build (candidate pairs checked).
    pub candidates: u64,
    /// Distance tests over all builds.
    pub candidates_total: u64,
    /// Pairs listed over all builds.
    pub pairs_total: u64,
    multi: MultiScratch,
}

/// Largest ratio r_max / r_min that one grid serves; above it the spheres are split into size
/// classes. At 2 a sphere's 27 cells hold at most 8 times the spheres of its own size's cells
/// (so the one-grid path, and its bits, stay for a sample with a small spread).
pub const CLASS_RATIO: f64 = 2.0;

/// At most this many size classes (radius bands of a factor 2: a ratio of 2^15).
const MAX_CLASSES: usize = 16;

/// Scratch space of the size-class grids.
#[derive(Clone, Debug, Default)]
struct MultiScratch {
    class_of: Vec<u8>,
    /// Per class: its cell grid.
    grids: Vec<ClassGrid>,
    /// Cell starts of all classes' grids, one after the other (`ClassGrid::start` offsets).
    cell_start: Vec<u32>,
    /// Sphere indices by cell, all classes one after the other, increasing within a cell.
    cell_items: Vec<u32>,
    /// Pairs as found (lower index, higher index), before the sort.
    found_lo: Vec<u32>,
    found_hi: Vec<u32>,
    count: Vec<u32>,
}

/// One size class's grid.
#[derive(Clone, Copy, Debug, Default)]
struct ClassGrid {
    /// Spheres in the class.
    members: usize,
    /// Largest radius in the class, m.
    r_max: f64,
    /// Cell side, m.
    cell: f64,
    dims: [usize; 3],
    /// Offset of the class's cells in `cell_start`.
    start: usize,
}

/// The starts of `n` buckets (n + 1 entries, the last the total) of the keys (each below `n`)
/// for a counting sort: bucket k holds positions `out[k]..out[k + 1]`.
pub(crate) fn bucket_starts(keys: impl Iterator<Item = u32>, n: usize, out: &mut Vec<u32>) {
    out.clear();
    out.resize(n + 1, 0);
    for k in keys {
        out[k as usize + 1] += 1;
    }
    for k in 0..n {
        out[k + 1] += out[k];
    }
}

impl CellGrid {
    /// Lists every pair (i < j) with |x_i - x_j| < r_i + r_j + skin into `out_i`/`out_j`,
    /// sorted by (i, j).
    pub fn build_pairs(
        &mut self,
        pos: &[Vec3],
        radius: &[f64],
        skin: f64,
        out_i: &mut Vec<u32>,
        out_j: &mut Vec<u32>,
    ) {
        self.build_pairs_on(None, pos, radius, skin, out_i, out_j);
    }

    /// [`CellGrid::build_pairs`], the one-grid search on `crew`'s threads where there is one
    /// (the same list: each thread searches from a run of spheres, and the runs' pairs are
    /// joined in sphere order).
    pub(crate) fn build_pairs_on(
        &mut self,
        crew: Option<&Crew>,
        pos: &[Vec3],
        radius: &[f64],
        skin: f64,
        out_i: &mut Vec<u32>,
        out_j: &mut Vec<u32>,
    ) {
        out_i.clear();
        out_j.clear();
        let n = pos.len();
        if n == 0 {
            return;
        }
        let r_max = radius.iter().cloned().fold(0.0, f64::max);
        let r_min = radius.iter().cloned().fold(f64::INFINITY, f64::min);
        // (Written so that a NaN radius, which the checks refuse elsewhere, takes one grid.)
        if r_min > 0.0 && r_max > CLASS_RATIO * r_min && r_max.is_finite() {
            self.build_pairs_multi(pos, radius, skin, r_min, out_i, out_j);
            return;
        }
        self.one_grid(crew, pos, radius, skin, out_i, out_j);
    }

    /// As [`CellGrid::build_pairs`], always on one grid sized by the largest sphere (what
    /// `build_pairs` does where the radii differ by at most [`CLASS_RATIO`]).
    pub fn build_pairs_one_grid(
        &mut self,
        pos: &[Vec3],
        radius: &[f64],
        skin: f64,
        out_i: &mut Vec<u32>,
        out_j: &mut Vec<u32>,
    ) {
        self.one_grid(None, pos, radius, skin, out_i, out_j);
    }

    /// [`CellGrid::build_pairs_one_grid`], its search on `crew` where there is one.
    pub(crate) fn one_grid(
        &mut self,
        crew: Option<&Crew>,
        pos: &[Vec3],
        radius: &[f64],
        skin: f64,
        out_i: &mut Vec<u32>,
        out_j: &mut Vec<u32>,
    ) {
        out_i.clear();
        out_j.clear();
        let n = pos.len();
        if n == 0 {
            return;
        }
        let mut lo = pos[0];
        let mut hi = pos[0];
        for p in pos {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let r_max = radius.iter().cloned().fold(0.0, f64::max);
        self.classes = 1;
        let (c, dims) = fit_cells(hi - lo, 2.0 * r_max + skin, (8 * n + 64) as f64);
        self.dims = dims;
        self.cell_size = c;
        let ncell = dims[0] * dims[1] * dims[2];
        let inv = 1.0 / c;
        let coord = |p: Vec3| -> [usize; 3] {
            let q = (p - lo) * inv;
            [
                (q.x as usize).min(dims[0] - 1),
                (q.y as usize).min(dims[1] - 1),
                (q.z as usize).min(dims[2] - 1),
            ]
        };
        self.cell_of.clear();
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for p in pos {
            let [x, y, z] = coord(*p);
            let cell = (x + dims[0] * (y + dims[1] * z)) as u32;
            self.cell_of.push(cell);
            self.cell_start[cell as usize + 1] += 1;
        }
        for k in 0..ncell {
            self.cell_start[k + 1] += self.cell_start[k];
        }
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        {
            // Fill cells in slot order so each cell lists its spheres in increasing slot.
            self.scratch.clear();
            self.scratch.extend_from_slice(&self.cell_start[..ncell]);
            for (i, &cell) in self.cell_of.iter().enumerate() {
                let at = &mut self.scratch[cell as usize];
                self.cell_items[*at as usize] = i as u32;
                *at += 1;
            }
        }
        let (cell_start, cell_items) = (&self.cell_start, &self.cell_items);
        // The pairs (i, j > i) of spheres `range`, appended in (i, j) order; the distance
        // tests made.
        let search = |range: std::ops::Range<usize>,
                      found: &mut Vec<u32>,
                      out_i: &mut Vec<u32>,
                      out_j: &mut Vec<u32>| {
            let mut checked = 0u64;
            for i in range {
                let pi = pos[i];
                let ri = radius[i];
                let [cx, cy, cz] = coord(pi);
                found.clear();
                // The cells x - 1 ..= x + 1 of a row are consecutive, so their spheres are one
                // run of `cell_items`, in the order the cells would give them one by one.
                let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(dims[0] - 1));
                for z in cz.saturating_sub(1)..=(cz + 1).min(dims[2] - 1) {
                    for y in cy.saturating_sub(1)..=(cy + 1).min(dims[1] - 1) {
                        let row = dims[0] * (y + dims[1] * z);
                        let (a, b) = (cell_start[row + x0], cell_start[row + x1 + 1]);
                        for &j in &cell_items[a as usize..b as usize] {
                            if j as usize <= i {
                                continue;
                            }
                            checked += 1;
                            let cut = ri + radius[j as usize] + skin;
                            if (pos[j as usize] - pi).norm2() < cut * cut {
                                found.push(j);
                            }
                        }
                    }
                }
                found.sort_unstable();
                for &j in found.iter() {
                    out_i.push(i as u32);
                    out_j.push(j);
                }
            }
            checked
        };
        let runs = match crew {
            Some(c) if !c.is_serial() => (n / SEARCH_RUN).clamp(1, 16 * c.threads()),
            _ => 1,
        };
        let checked = if runs == 1 {
            let mut found = std::mem::take(&mut self.scratch);
            let checked = search(0..n, &mut found, out_i, out_j);
            self.scratch = found;
            checked
        } else {
            // Each run's pairs in buffers of its own, joined in run order below: the list is
            // the one the single search gives.
            type Run = (Vec<u32>, Vec<u32>, u64);
            let found: Vec<std::sync::Mutex<Run>> = (0..runs).map(|_| Default::default()).collect();
            let per = n.div_ceil(runs);
            crew.expect("a crew when runs > 1").for_each(runs, &|r| {
                let mut out = found[r].lock().unwrap_or_else(|e| e.into_inner());
                let (a, b, checked) = &mut *out;
                let mut scratch = Vec::new();
                *checked = search(r * per..((r + 1) * per).min(n), &mut scratch, a, b);
            });
            let mut checked = 0;
            for run in found {
                let (a, b, c) = run.into_inner().unwrap_or_else(|e| e.into_inner());
                out_i.extend_from_slice(&a);
                out_j.extend_from_slice(&b);
                checked += c;
            }
            checked
        };
        self.note(checked, out_i.len());
    }

    fn note(&mut self, checked: u64, pairs: usize) {
        self.candidates = checked;
        self.candidates_total += checked;
        self.pairs_total += pairs as u64;
    }

    /// The size-class search (see the module's notes): classes of radii in [r_min 2^k,
    /// r_min 2^(k+1)), a grid per class, each pair of classes searched from the finer class
    /// into the coarser's grid, the pairs sorted by (i, j) at the end.
    fn build_pairs_multi(
        &mut self,
        pos: &[Vec3],
        radius: &[f64],
        skin: f64,
        r_min: f64,
        out_i: &mut Vec<u32>,
        out_j: &mut Vec<u32>,
    ) {
        let n = pos.len();
        let mut lo = pos[0];
        let mut hi = pos[0];
        for p in pos {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let m = &mut self.multi;
        m.class_of.clear();
        m.grids.clear();
        m.grids.resize(MAX_CLASSES, ClassGrid::default());
        for &r in radius {
            // Bands by doubling (no logarithm): the class only decides where a sphere is
            // looked for, never whether a pair is listed.
            let mut k = 0;
            let mut top = 2.0 * r_min;
            while r >= top && k + 1 < MAX_CLASSES {
                k += 1;
                top *= 2.0;
            }
            m.class_of.push(k as u8);
            let g = &mut m.grids[k];
            g.members += 1;
            g.r_max = g.r_max.max(r);
        }
        let classes = m
            .grids
            .iter()
            .rposition(|g| g.members > 0)
            .map_or(0, |k| k + 1);
        m.grids.truncate(classes);
        let ext = hi - lo;
        let mut total = 0;
        for g in m.grids.iter_mut() {
            if g.members == 0 {
                g.dims = [1, 1, 1];
                g.cell = f64::INFINITY;
            } else {
                (g.cell, g.dims) =
                    fit_cells(ext, 2.0 * g.r_max + skin, (8 * g.members + 64) as f64);
            }
            g.start = total;
            total += g.dims[0] * g.dims[1] * g.dims[2] + 1;
        }
        let cell_of = |g: &ClassGrid, p: Vec3| -> [usize; 3] {
            let q = (p - lo) * (1.0 / g.cell);
            [
                (q.x as usize).min(g.dims[0] - 1),
                (q.y as usize).min(g.dims[1] - 1),
                (q.z as usize).min(g.dims[2] - 1),
            ]
        };
        let flat =
            |g: &ClassGrid, [x, y, z]: [usize; 3]| g.start + x + g.dims[0] * (y + g.dims[1] * z);
        m.cell_start.clear();
        m.cell_start.resize(total, 0);
        self.cell_of.clear();
        for (i, p) in pos.iter().enumerate() {
            let g = &m.grids[m.class_of[i] as usize];
            let cell = flat(g, cell_of(g, *p));
            self.cell_of.push(cell as u32);
            m.cell_start[cell + 1] += 1;
        }
        // One running sum over all grids: each grid's last entry (its end) is the next one's
        // start, so a class's cells index `cell_items` directly.
        for k in 0..total - 1 {
            m.cell_start[k + 1] += m.cell_start[k];
        }
        m.cell_items.clear();
        m.cell_items.resize(n, 0);
        self.scratch.clear();
        self.scratch.extend_from_slice(&m.cell_start);
        for (i, &cell) in self.cell_of.iter().enumerate() {
            let at = &mut self.scratch[cell as usize];
            m.cell_items[*at as usize] = i as u32;
            *at += 1;
        }
        m.found_lo.clear();
        m.found_hi.clear();
        let mut checked = 0u64;
        for i in 0..n {
            let pi = pos[i];
            let ri = radius[i];
            let a = m.class_of[i] as usize;
            for (b, g) in m.grids.iter().enumerate().skip(a) {
                if g.members == 0 {
                    continue;
                }
                // The cells within reach r_i + r_max(b) + skin of the sphere's centre. The
                // reach is at most the cell side (a finer or equal class has r_i <= r_max(b)),
                // so at most 3 cells per axis; those whose box is out of reach are skipped.
                let reach = ri + g.r_max + skin;
                // Rounding in the cell coordinates must not drop a cell: the reach is widened
                // by a hair (relative to it and to the cell), and a point clamped into an edge
                // cell, which may lie outside its box, is never out of reach of that cell.
                let wide = reach * (1.0 + 1e-9)
                    + if g.cell.is_finite() {
                        1e-9 * g.cell
                    } else {
                        0.0
                    };
                let [x0, y0, z0] = cell_of(g, pi - Vec3::new(wide, wide, wide));
                let [x1, y1, z1] = cell_of(g, pi + Vec3::new(wide, wide, wide));
                let q = (pi - lo) * (1.0 / g.cell);
                let reach_c = wide / g.cell;
                let reach_c2 = reach_c * reach_c;
                let gap = |q: f64, k: usize, d: usize| -> f64 {
                    let below = if k == 0 { 0.0 } else { (k as f64 - q).max(0.0) };
                    let above = if k + 1 == d {
                        0.0
                    } else {
                        (q - (k + 1) as f64).max(0.0)
                    };
                    below + above
                };
                for z in z0..=z1 {
                    let gz = gap(q.z, z, g.dims[2]);
                    for y in y0..=y1 {
                        let gy = gap(q.y, y, g.dims[1]);
                        let gyz = gy * gy + gz * gz;
                        if gyz > reach_c2 {
                            continue;
                        }
                        for x in x0..=x1 {
                            let cell = flat(g, [x, y, z]);
                            let (s, e) = (m.cell_start[cell], m.cell_start[cell + 1]);
                            if s == e {
                                continue;
                            }
                            let gx = gap(q.x, x, g.dims[0]);
                            if gx * gx + gyz > reach_c2 {
                                continue;
                            }
                            for &j in &m.cell_items[s as usize..e as usize] {
                                // Within a class each pair once, from its lower index; across
                                // classes each pair once, from the finer class.
                                if b == a && j as usize <= i {
                                    continue;
                                }
                                checked += 1;
                                let cut = ri + radius[j as usize] + skin;
                                if (pos[j as usize] - pi).norm2() < cut * cut {
                                    let (l, h) = if (j as usize) < i {
                                        (j, i as u32)
                                    } else {
                                        (i as u32, j)
                                    };
                                    m.found_lo.push(l);
                                    m.found_hi.push(h);
                                }
                            }
                        }
                    }
                }
            }
        }
        // Counting sort by the lower index, then each sphere's partners sorted: the list's
        // order is (i, j) whatever the classes and cells.
        bucket_starts(m.found_lo.iter().copied(), n, &mut m.count);
        let np = m.found_lo.len();
        out_i.resize(np, 0);
        out_j.resize(np, 0);
        for k in 0..np {
            let l = m.found_lo[k] as usize;
            let at = m.count[l] as usize;
            out_i[at] = l as u32;
            out_j[at] = m.found_hi[k];
            m.count[l] += 1;
        }
        let mut s = 0;
        for l in 0..n {
            let e = m.count[l] as usize;
            out_j[s..e].sort_unstable();
            s = e;
        }
        self.classes = classes;
        self.dims = m.grids[0].dims;
        self.cell_size = m.grids[0].cell;
        self.note(checked, np);
    }
}

/// The cell side (at least `c`) and the cell counts of a grid over extent `ext` with no more
/// than `limit` cells.
fn fit_cells(ext: Vec3, mut c: f64, limit: f64) -> (f64, [usize; 3]) {
    // A larger cell is still correct, only slower: grow it until the grid has no more than
    // a few cells per sphere, so a sphere that flew far away cannot blow the memory up.
    // Counted in floating point, so that a state gone wild (huge or non-finite positions,
    // which the instability checks then report) cannot overflow or loop forever: a
    // non-finite extent or cell gets a single cell.
    loop {
        if !(ext.is_finite() && c.is_finite() && c > 0.0) {
            return (f64::INFINITY, [1, 1, 1]);
        }
        let d = [
            (ext.x / c).floor() + 1.0,
            (ext.y / c).floor() + 1.0,
            (ext.z / c).floor() + 1.0,
        ];
        if d[0] * d[1] * d[2] <= limit {
            return (c, d.map(|x| x as usize));
        }
        c *= 1.25;
    }
}

/// Lists every (sphere, active wall) pair whose gap is below the skin, sorted by
/// (sphere, wall), into `out_p`/`out_w`.
pub fn build_wall_pairs(
    pos: &[Vec3],
    radius: &[f64],
    walls: &WallSet,
    skin: f64,
    out_p: &mut Vec<u32>,
    out_w: &mut Vec<u32>,
) {
    out_p.clear();
    out_w.clear();
    let near = |wall: &crate::walls::Wall, i: usize| wall.distance(pos[i]) - radius[i] < skin;
    if walls.walls.len() > 64 {
        for i in 0..pos.len() {
            for (w, wall) in walls.walls.iter().enumerate() {
                if wall.active && near(wall, i) {
                    out_p.push(i as u32);
                    out_w.push(w as u32);
                }
            }
        }
        return;
    }
    // One wall at a time over every sphere (a loop without branches, where the sphere-major
    // order had a branch per test), into a mask of walls per sphere, then the pairs in
    // (sphere, wall) order: the same tests, so the same list.
    let mut mask = vec![0u64; pos.len()];
    for (w, wall) in walls.walls.iter().enumerate().filter(|(_, w)| w.active) {
        for (i, m) in mask.iter_mut().enumerate() {
            *m |= (near(wall, i) as u64) << w;
        }
    }
    for (i, &m) in mask.iter().enumerate() {
        let mut m = m;
        while m != 0 {
            out_p.push(i as u32);
            out_w.push(m.trailing_zeros());
            m &= m - 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_close_pair_and_skips_a_far_one() {
        let pos = vec![
            Vec3::ZERO,
            Vec3::new(2.05, 0.0, 0.0),
            Vec3::new(10.0, 0.0, 0.0),
        ];
        let r = vec![1.0; 3];
        let mut g = CellGrid::default();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        g.build_pairs(&pos, &r, 0.1, &mut a, &mut b);
        assert_eq!((a, b), (vec![0], vec![1]));
    }

    /// The sphere–wall list is every active (sphere, wall) within the skin, in that order,
    /// with few walls and with more than a mask holds.
    #[test]
    fn wall_pairs_are_every_near_active_wall_in_sphere_order() {
        use crate::walls::Wall;
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let pos: Vec<Vec3> = (0..700)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * 0.1)
            .collect();
        let r: Vec<f64> = (0..700)
            .map(|_| 0.002 + 0.003 * rng.random::<f64>())
            .collect();
        for nw in [6, 70] {
            let mut walls = WallSet::new();
            for k in 0..nw {
                let n = Vec3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, 0.3);
                let n = n / n.norm();
                let at = Vec3::new(0.05, 0.05, 0.05) - n * 0.045;
                let mut w = Wall::new(&format!("w{k}"), at, n).unwrap();
                w.active = k % 5 != 2;
                walls.add(w);
            }
            let (mut p, mut w) = (Vec::new(), Vec::new());
            build_wall_pairs(&pos, &r, &walls, 0.004, &mut p, &mut w);
            let want: Vec<(u32, u32)> = (0..pos.len())
                .flat_map(|i| (0..nw).map(move |k| (i, k)))
                .filter(|&(i, k)| {
                    let wall = &walls.walls[k];
                    wall.active && wall.distance(pos[i]) - r[i] < 0.004
                })
                .map(|(i, k)| (i as u32, k as u32))
                .collect();
            assert!(want.len() > 100 && want.len() < pos.len() * nw / 2);
            let got: Vec<(u32, u32)> = p.into_iter().zip(w).collect();
            assert_eq!(got, want, "{nw} walls");
        }
    }

    /// On a team the one-grid search runs from runs of spheres on each thread: the list, and
    /// the count of distance tests, are those of the search on one thread (5000 spheres in
    /// a box, about ten runs).
    #[test]
    fn the_search_on_a_team_lists_what_one_thread_lists() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let pos: Vec<Vec3> = (0..5000)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * 0.1)
            .collect();
        let r: Vec<f64> = (0..5000)
            .map(|_| 0.002 + 0.001 * rng.random::<f64>())
            .collect();
        let mut one = CellGrid::default();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        one.build_pairs(&pos, &r, 0.0005, &mut a, &mut b);
        assert!(a.len() > 5000, "{} pairs", a.len());
        for threads in [2, 3] {
            let mut team = crate::team::Team::new(threads);
            let mut g = CellGrid::default();
            let (mut a2, mut b2) = (vec![9], vec![9]);
            team.scope(|crew| g.build_pairs_on(Some(crew), &pos, &r, 0.0005, &mut a2, &mut b2));
            assert_eq!((&a2, &b2), (&a, &b), "{threads} threads");
            assert_eq!(g.candidates, one.candidates);
        }
    }
}
