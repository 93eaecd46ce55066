//! The Verlet list built from the cell grid holds exactly the pairs a brute-force search finds
//! (|x_i - x_j| < r_i + r_j + skin), on random configurations with several radii, including
//! spread-out ones that force the grid to coarsen.

use grainfall::math::Vec3;
use grainfall::neighbor::CellGrid;
use proptest::prelude::*;

fn brute(pos: &[Vec3], r: &[f64], skin: f64) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let c = r[i] + r[j] + skin;
            if (pos[j] - pos[i]).norm2() < c * c {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn cell_list_equals_brute_force(
        pts in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0usize..3), 1..300),
        extent in prop::sample::select(vec![0.05, 0.2, 1.0, 50.0]),
        skin in 0.0f64..0.02,
    ) {
        let radii = [0.004, 0.006, 0.011];
        let pos: Vec<Vec3> = pts.iter().map(|p| Vec3::new(p.0, p.1, p.2 * 0.3) * extent).collect();
        let r: Vec<f64> = pts.iter().map(|p| radii[p.3]).collect();
        let mut grid = CellGrid::default();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        grid.build_pairs(&pos, &r, skin, &mut a, &mut b);
        let got: Vec<(u32, u32)> = a.into_iter().zip(b).collect();
        prop_assert_eq!(got, brute(&pos, &r, skin));
    }
}

#[test]
fn a_far_outlier_does_not_blow_up_the_grid() {
    let mut pos: Vec<Vec3> = (0..1000)
        .map(|k| Vec3::new((k % 10) as f64, ((k / 10) % 10) as f64, (k / 100) as f64) * 0.008)
        .collect();
    pos.push(Vec3::new(1e6, -1e6, 1e6));
    let r = vec![0.004; pos.len()];
    let mut grid = CellGrid::default();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    grid.build_pairs(&pos, &r, 0.0004, &mut a, &mut b);
    let cells = grid.dims.iter().product::<usize>();
    assert!(cells <= 8 * pos.len() + 64, "{cells} cells");
    let got: Vec<(u32, u32)> = a.into_iter().zip(b).collect();
    assert_eq!(got, brute(&pos, &r, 0.0004));
}
