//! Undamped Hertz impacts match the closed-form contact time, peak overlap and peak force
//! within 1%, and restitution is 1 within 1e-3 (sphere–plate and sphere–sphere, both of the
//! paper's materials, speeds from 0.01 to 1 m/s).

use grainfall::contact::DampingModel;
use grainfall::protocol::impact::{hertz_time_integral, run_impact, ImpactSpec, Target};
use grainfall::walls::WallMaterial;
use grainfall::Material;

#[test]
fn the_time_integral_is_the_known_constant() {
    // int_0^1 (1 - x^(5/2))^(-1/2) dx = (2/5) B(2/5, 1/2) = 1.4716...
    assert!(
        (hertz_time_integral() - 1.471_65).abs() < 1e-4,
        "{}",
        hertz_time_integral()
    );
}

#[test]
fn undamped_impacts_match_hertz_theory() {
    let mut worst = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for material in [Material::paper_aluminium(), Material::paper_steel()] {
        for target in [Target::Plate, Target::Sphere] {
            for wall in [WallMaterial::SameAsParticle, WallMaterial::Rigid] {
                if target == Target::Sphere && wall == WallMaterial::Rigid {
                    continue;
                }
                for speed in [0.01, 0.1, 1.0] {
                    let mut spec = ImpactSpec::new(material.clone(), target, speed, 0.0).unwrap();
                    spec.damping = DampingModel::None;
                    spec.wall = wall;
                    let r = run_impact(&spec).unwrap();
                    let h = r.hertz;
                    let e_t = (r.contact_time_s - h.contact_time_s).abs() / h.contact_time_s;
                    let e_d = (r.max_overlap_m - h.max_overlap_m).abs() / h.max_overlap_m;
                    let e_f = (r.max_force_n - h.max_force_n).abs() / h.max_force_n;
                    let e_e = (r.restitution - 1.0).abs();
                    println!(
                        "{:9} {:?} {:?} v={speed}: contact time {e_t:.2e}, overlap {e_d:.2e}, force {e_f:.2e}, |e-1| {e_e:.2e}",
                        material.name, target, wall
                    );
                    assert!(e_t < 0.01, "contact time off by {e_t}");
                    assert!(e_d < 0.01, "peak overlap off by {e_d}");
                    assert!(e_f < 0.01, "peak force off by {e_f}");
                    assert!(e_e < 1e-3, "restitution {} not 1", r.restitution);
                    worst = (
                        worst.0.max(e_t),
                        worst.1.max(e_d),
                        worst.2.max(e_f),
                        worst.3.max(e_e),
                    );
                }
            }
        }
    }
    println!(
        "worst relative errors: contact time {:.2e}, overlap {:.2e}, force {:.2e}; |e-1| {:.2e}",
        worst.0, worst.1, worst.2, worst.3
    );
}

#[test]
fn a_coarse_step_is_still_accurate_to_one_percent() {
    // dt = 1/50 of the contact time: the interpolation of the contact start and end must keep
    // the contact time within 1% although it spans only ~50 steps.
    let mut spec = ImpactSpec::new(Material::paper_steel(), Target::Plate, 0.1, 0.0).unwrap();
    spec.damping = DampingModel::None;
    let tc = spec.theory().contact_time_s;
    spec.dt = Some(tc / 50.0);
    let r = run_impact(&spec).unwrap();
    let e_t = (r.contact_time_s - tc).abs() / tc;
    assert!(e_t < 0.01, "contact time off by {e_t}");
    assert!((r.restitution - 1.0).abs() < 1e-3);
}
