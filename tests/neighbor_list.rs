//! The Verlet list built from the cell grid holds exactly the pairs a brute-force search finds
//! (|x_i - x_j| < r_i + r_j + skin), on random configurations with several radii, including
//! spread-out ones that force the grid to coarsen, and wide size ratios (up to 40) that the
//! size-class grids serve.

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

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Size classes: radii over a factor 8 or 40 (one to five classes, some empty), spheres
    /// spread or bunched, touching or apart.
    #[test]
    fn size_class_grids_equal_brute_force(
        pts in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), 1..300),
        extent in prop::sample::select(vec![0.02, 0.1, 0.5, 20.0]),
        ratio in prop::sample::select(vec![2.5, 8.0, 40.0]),
        skin in 0.0f64..0.002,
        big_share in 0.0f64..0.3,
    ) {
        let r_min = 0.001;
        let pos: Vec<Vec3> = pts.iter().map(|p| Vec3::new(p.0, p.1, p.2) * extent).collect();
        // A few large spheres among many small ones, the rest between.
        let r: Vec<f64> = pts
            .iter()
            .map(|p| if p.3 < big_share { r_min * ratio } else { r_min * (1.0 + p.3 * 0.5) })
            .collect();
        let mut grid = CellGrid::default();
        let (mut a, mut b) = (Vec::new(), Vec::new());
        grid.build_pairs(&pos, &r, skin, &mut a, &mut b);
        let got: Vec<(u32, u32)> = a.into_iter().zip(b).collect();
        prop_assert_eq!(got, brute(&pos, &r, skin));
    }
}

/// One grid sized by the largest sphere tests far more candidates than the size classes on a
/// bimodal cloud of diameter ratio 8 (the count the classes exist to cut), and both list the
/// same pairs.
#[test]
fn size_classes_cut_the_candidates_of_a_bimodal_cloud() {
    use rand::SeedableRng;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
    let (mut pos, mut r) = (Vec::new(), Vec::new());
    for k in 0..3000 {
        pos.push(
            Vec3::new(
                rng.random::<f64>(),
                rng.random::<f64>(),
                rng.random::<f64>(),
            ) * 0.03,
        );
        r.push(if k % 400 == 0 { 0.004 } else { 0.0005 });
    }
    let mut grid = CellGrid::default();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    grid.build_pairs(&pos, &r, 5e-5, &mut a, &mut b);
    assert!(grid.classes > 1);
    let multi = grid.candidates;
    let got: Vec<(u32, u32)> = a.into_iter().zip(b).collect();
    assert_eq!(got, brute(&pos, &r, 5e-5));
    let mut one = CellGrid::default();
    let (mut a1, mut b1) = (Vec::new(), Vec::new());
    one.build_pairs_one_grid(&pos, &r, 5e-5, &mut a1, &mut b1);
    assert_eq!(one.classes, 1);
    let got1: Vec<(u32, u32)> = a1.into_iter().zip(b1).collect();
    assert_eq!(got1, got);
    assert!(
        one.candidates > 10 * multi,
        "one grid {} candidates, size classes {multi}",
        one.candidates
    );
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
