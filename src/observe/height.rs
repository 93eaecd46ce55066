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
    /// floor and h_f (sphere volumes counted by centre).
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
    if ix1 > ix0 && iy1 > iy0 && iz1 > iz0 {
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
        packing_fraction_interior: if inner_vol > 0.0 {
            inner / inner_vol
        } else {
            f64::NAN
        },
        top_layer,
    }
}
