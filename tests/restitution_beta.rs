//! With the paper's damping model the restitution coefficient is 1 at beta = 0 (within 1e-3) and
//! falls strictly as beta rises, for sphere–plate and sphere–sphere impacts of both materials.

use grainfall::protocol::impact::{run_impact, ImpactSpec, Target};
use grainfall::Material;

#[test]
fn restitution_falls_monotonically_with_beta() {
    let betas = [0.0, 0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1];
    for material in [Material::paper_aluminium(), Material::paper_steel()] {
        for target in [Target::Plate, Target::Sphere] {
            let e: Vec<f64> = betas
                .iter()
                .map(|&b| {
                    run_impact(&ImpactSpec::new(material.clone(), target, 0.1, b).unwrap())
                        .unwrap()
                        .restitution
                })
                .collect();
            println!("{} {:?}: {:?}", material.name, target, e);
            assert!((e[0] - 1.0).abs() < 1e-3, "e(0) = {}", e[0]);
            for k in 1..e.len() {
                assert!(
                    e[k] < e[k - 1],
                    "e({}) = {} is not below e({}) = {}",
                    betas[k],
                    e[k],
                    betas[k - 1],
                    e[k - 1]
                );
            }
            // beta = 0.1 is a strong damping: the rebound must have lost a clear share.
            assert!(e[e.len() - 1] < 0.9);
        }
    }
}

#[test]
fn tsuji_dashpot_also_falls_with_beta() {
    let mut last = 1.0 + 1e-3;
    for b in [0.0, 0.01, 0.05, 0.1] {
        let mut s = ImpactSpec::new(Material::paper_steel(), Target::Plate, 0.1, 0.0).unwrap();
        s.damping = grainfall::contact::DampingModel::from_name("tsuji", b).unwrap();
        let e = run_impact(&s).unwrap().restitution;
        assert!(e < last, "tsuji e({b}) = {e} not below {last}");
        last = e;
    }
}
