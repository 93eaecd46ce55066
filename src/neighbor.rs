//! Neighbour search: a uniform cell grid feeding a Verlet list with a skin.
//!
//! Two spheres are listed when their surfaces are closer than the skin:
//! |x_i - x_j| < r_i + r_j + skin. The list stays valid until some sphere has moved more than
//! half the skin since the build (then two spheres may have closed the gap), or a wall has.
//! Building is O(N): spheres are counting-sorted into cubic cells of side 2 r_max + skin and each
//! sphere looks at the 27 cells around its own.

use crate::math::Vec3;
use crate::walls::WallSet;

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
    /// Cell side of the last build, m.
    pub cell_size: f64,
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
        // A larger cell is still correct, only slower: grow it until the grid has no more than
        // a few cells per sphere, so a sphere that flew far away cannot blow the memory up.
        let mut c = 2.0 * r_max + skin;
        let ext = hi - lo;
        let limit = (8 * n + 64) as f64;
        // Counted in floating point, so that a state gone wild (huge or non-finite positions,
        // which the instability checks then report) cannot overflow or loop forever: a
        // non-finite extent or cell gets a single cell.
        let dims = loop {
            if !(ext.is_finite() && c.is_finite() && c > 0.0) {
                c = f64::INFINITY;
                break [1, 1, 1];
            }
            let d = [
                (ext.x / c).floor() + 1.0,
                (ext.y / c).floor() + 1.0,
                (ext.z / c).floor() + 1.0,
            ];
            if d[0] * d[1] * d[2] <= limit {
                break d.map(|x| x as usize);
            }
            c *= 1.25;
        };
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
        let mut found: Vec<u32> = std::mem::take(&mut self.scratch);
        for i in 0..n {
            let pi = pos[i];
            let ri = radius[i];
            let [cx, cy, cz] = coord(pi);
            found.clear();
            for z in cz.saturating_sub(1)..=(cz + 1).min(dims[2] - 1) {
                for y in cy.saturating_sub(1)..=(cy + 1).min(dims[1] - 1) {
                    for x in cx.saturating_sub(1)..=(cx + 1).min(dims[0] - 1) {
                        let cell = x + dims[0] * (y + dims[1] * z);
                        let (a, b) = (self.cell_start[cell], self.cell_start[cell + 1]);
                        for &j in &self.cell_items[a as usize..b as usize] {
                            if j as usize <= i {
                                continue;
                            }
                            let cut = ri + radius[j as usize] + skin;
                            if (pos[j as usize] - pi).norm2() < cut * cut {
                                found.push(j);
                            }
                        }
                    }
                }
            }
            found.sort_unstable();
            for &j in &found {
                out_i.push(i as u32);
                out_j.push(j);
            }
        }
        self.scratch = found;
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
    for i in 0..pos.len() {
        for (w, wall) in walls.walls.iter().enumerate() {
            if wall.active && wall.distance(pos[i]) - radius[i] < skin {
                out_p.push(i as u32);
                out_w.push(w as u32);
            }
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
}
