//! Final-height and packing measures of a deposited sample (spec section 5).

use crate::math::sphere_volume;
use crate::sim::Simulation;
use serde::Serialize;

/// Heights and packing fractions of a sample resting on a floor at `floor_z` inside the
/// rectangle [x0, x1] x [y0, y1].
#[derive(Clone, Debug, Serialize)]
pub struct HeightReport {
    /// h_f by the top-layer column rule: mean top elevation (z + r) of the highest sphere of
    /// each square column one diameter wide, above the floor, m.
    pub h_f: f64,
    /// The experiments' measure: (highest + lowest top-layer elevation) / 2, m.
    pub h_f_surface: f64,
    /// Highest and lowest top-layer elevations, m.
    pub top_max: f64,
    /// See `top_max`.
    pub top_min: f64,
    /// Solid volume over A h_f.
    pub packing_fraction: f64,
    /// Solid fraction of the interior region at least two diameters from the side walls, the
    /// floor and h_f (sphere volumes counted by centre); NaN where that region is less than
    /// two diameters across in any direction, where counting whole spheres by centre in a
    /// slab thinner than a sphere reads fractions above one (a 400-sphere prism of the paper's
    /// spheres, 33.6 mm wide, leaves a 1.6 mm slab that read 1.46).
    pub packing_fraction_interior: f64,
    /// The top-layer spheres: (x, y, top elevation above the floor), m.
    pub top_layer: Vec<(f64, f64, f64)>,
}

/// Measures heights and packing fractions; `diameter` (m) sets the column width. Spheres
/// outside the rectangle or below the floor are ignored.
pub fn measure_height(
    sim: &Simulation,
    rect: [f64; 4],
    floor_z: f64,
    diameter: f64,
) -> HeightReport {
    let [x0, x1, y0, y1] = rect;
    let p = &sim.particles;
    let nx = ((x1 - x0) / diameter).round().max(1.0) as usize;
    let ny = ((y1 - y0) / diameter).round().max(1.0) as usize;
    let (wx, wy) = ((x1 - x0) / nx as f64, (y1 - y0) / ny as f64);
    let mut best: Vec<Option<usize>> = vec![None; nx * ny];
    let mut solid = 0.0;
    for i in 0..p.len() {
        let q = p.pos.get(i);
        if q.x < x0 || q.x > x1 || q.y < y0 || q.y > y1 || q.z < floor_z {
            continue;
        }
        solid += sphere_volume(p.radius[i]);
        let cx = (((q.x - x0) / wx) as usize).min(nx - 1);
        let cy = (((q.y - y0) / wy) as usize).min(ny - 1);
        let c = &mut best[cx + nx * cy];
        let top = q.z + p.radius[i];
        if c.is_none_or(|j| top > p.pos.get(j).z + p.radius[j]) {
            *c = Some(i);
        }
    }
    let top_layer: Vec<(f64, f64, f64)> = best
        .iter()
        .flatten()
        .map(|&i| {
            (
                p.pos.get(i).x,
                p.pos.get(i).y,
                p.pos.get(i).z + p.radius[i] - floor_z,
            )
        })
        .collect();
    let n = top_layer.len().max(1) as f64;
    let h_f = top_layer.iter().map(|t| t.2).sum::<f64>() / n;
    let top_max = top_layer
        .iter()
        .map(|t| t.2)
        .fold(f64::NEG_INFINITY, f64::max);
    let top_min = top_layer.iter().map(|t| t.2).fold(f64::INFINITY, f64::min);
    let area = (x1 - x0) * (y1 - y0);
    // Interior: two diameters from every side wall, the floor and the surface.
    let m = 2.0 * diameter;
    let (ix0, ix1, iy0, iy1, iz0, iz1) = (
        x0 + m,
        x1 - m,
        y0 + m,
        y1 - m,
        floor_z + m,
        floor_z + h_f - m,
    );
    let mut inner = 0.0;
    let wide_enough = |a: f64, b: f64| b - a >= 2.0 * diameter;
    let measurable = wide_enough(ix0, ix1) && wide_enough(iy0, iy1) && wide_enough(iz0, iz1);
    if measurable {
        for i in 0..p.len() {
            let q = p.pos.get(i);
            if q.x > ix0 && q.x < ix1 && q.y > iy0 && q.y < iy1 && q.z > iz0 && q.z < iz1 {
                inner += sphere_volume(p.radius[i]);
            }
        }
    }
    let inner_vol = (ix1 - ix0).max(0.0) * (iy1 - iy0).max(0.0) * (iz1 - iz0).max(0.0);
    HeightReport {
        h_f,
        h_f_surface: 0.5 * (top_max + top_min),
        top_max,
        top_min,
        packing_fraction: if h_f > 0.0 { solid / (area * h_f) } else { 0.0 },
        packing_fraction_interior: if measurable && inner_vol > 0.0 {
            inner / inner_vol
        } else {
            f64::NAN
        },
        top_layer,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::ContactModel;
    use crate::material::Material;
    use crate::math::Vec3;

    /// A simple cubic stack of spheres of diameter d touching, `n` by `n` columns `layers`
    /// high, in a rectangle exactly `n` d wide.
    fn cubic(n: usize, layers: usize, d: f64) -> (Simulation, [f64; 4]) {
        let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81));
        let m = sim.add_material(Material::paper_aluminium()).unwrap();
        for k in 0..layers {
            for j in 0..n {
                for i in 0..n {
                    let c = |a: usize| (a as f64 + 0.5) * d;
                    sim.add_sphere(Vec3::new(c(i), c(j), c(k)), 0.5 * d, m)
                        .unwrap();
                }
            }
        }
        (sim, [0.0, n as f64 * d, 0.0, n as f64 * d])
    }

    #[test]
    fn interior_of_a_wide_cubic_stack_is_pi_over_six() {
        // 10 columns wide, 12 high: the interior is 6 d x 6 d x 8 d; counting by centre in a
        // region whose faces fall between sphere layers gives the lattice's pi/6 exactly
        // (rounding aside).
        let d = 0.008;
        let (sim, rect) = cubic(10, 12, d);
        let r = measure_height(&sim, rect, 0.0, d);
        assert!((r.h_f - 12.0 * d).abs() < 1e-12, "h_f {}", r.h_f);
        let want = std::f64::consts::PI / 6.0;
        assert!(
            (r.packing_fraction_interior - want).abs() < 1e-9,
            "interior {} against pi/6",
            r.packing_fraction_interior
        );
        assert!((r.packing_fraction - want).abs() < 1e-9);
    }

    #[test]
    fn interior_thinner_than_two_diameters_is_not_measured() {
        // 5 columns wide: 2 d from each wall leaves a slab one diameter across, where whole
        // spheres counted by centre would read twice the lattice's fraction.
        let d = 0.008;
        let (sim, rect) = cubic(5, 12, d);
        let r = measure_height(&sim, rect, 0.0, d);
        assert!(
            r.packing_fraction_interior.is_nan(),
            "{}",
            r.packing_fraction_interior
        );
        assert!((r.packing_fraction - std::f64::consts::PI / 6.0).abs() < 1e-9);
    }
}
