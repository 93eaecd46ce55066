//! The drop-test workflow on a small sample: preparation reaches equilibrium in every phase
//! with small overlaps and a floor carrying the spheres' weight; a sample written and read back
//! continues bit-identically; a drop keeps every sphere, ends in equilibrium, and its h_f lies
//! between the lowest and highest top-of-sphere elevations.

use crate::common;

use grainfall::io::sample::Sample;
use grainfall::io::scenario::Scenario;
use grainfall::observe::{max_overlap_ratio, measure_height};
use grainfall::particles::ParticleSet;
use grainfall::protocol::drop::drop_test;
use grainfall::protocol::prepare::prepare;
use grainfall::protocol::Quiet;
use grainfall::Simulation;
use std::path::Path;
use std::sync::OnceLock;

fn scenario() -> Scenario {
    Scenario::from_file(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/small.toml"
    )))
    .unwrap()
}

fn prepared() -> &'static (Simulation, grainfall::protocol::prepare::PreparationReport) {
    static S: OnceLock<(Simulation, grainfall::protocol::prepare::PreparationReport)> =
        OnceLock::new();
    S.get_or_init(|| prepare(&scenario().preparation_settings().unwrap(), &mut Quiet).unwrap())
}

fn state_bits(s: &Simulation) -> Vec<u64> {
    let mut v = common::sphere_bits(s, &[ParticleSet::pos, ParticleSet::vel, ParticleSet::omega]);
    v.extend(common::history_bits(s, true, true));
    v
}

#[test]
fn preparation_reaches_equilibrium_with_the_weight_on_the_floor() {
    let (sim, rep) = prepared();
    for ph in &rep.phases {
        println!(
            "{:<20} {:>7} steps ratio {:.2e} reached {} top {:?} floor {:?} weight {:.4}",
            ph.name,
            ph.steps,
            ph.ratio,
            ph.reached,
            ph.top_stress_kpa,
            ph.floor_stress_kpa,
            ph.weight_stress_kpa
        );
        assert!(ph.reached, "phase {} did not reach its target", ph.name);
        if ph.name != "1: growth" && ph.name != "1: press" {
            assert!(ph.ratio <= 0.01, "phase {}: ratio {}", ph.name, ph.ratio);
        }
    }
    let ov = max_overlap_ratio(sim);
    println!("largest overlap {:.2e} of the radius", ov);
    assert!(ov < 0.01, "overlap {ov} of the radius");
    let e = (rep.floor_stress_kpa - rep.weight_stress_kpa).abs() / rep.weight_stress_kpa;
    println!(
        "floor {:.4} kPa vs weight {:.4} kPa: {:.2}%",
        rep.floor_stress_kpa,
        rep.weight_stress_kpa,
        100.0 * e
    );
    assert!(
        e < 0.02,
        "floor stress {} kPa is not the weight {} kPa",
        rep.floor_stress_kpa,
        rep.weight_stress_kpa
    );
}

#[test]
fn a_sample_read_back_continues_bit_identically() {
    let (sim, rep) = prepared();
    let sample = Sample {
        program_version: "test".into(),
        scenario: scenario(),
        preparation: rep.clone(),
        sim: sim.clone(),
    };
    let dir = std::env::temp_dir().join(format!("grainfall-sample-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("small.sample");
    sample.save(&path).unwrap();
    let mut back = Sample::load(&path).unwrap().sim;
    let mut mem = sim.clone();
    // Disturb it so the continuation exercises contacts and their history.
    for s in [&mut back, &mut mem] {
        s.params.gravity.x = 2e-3;
        s.invalidate_forces();
        s.run(3000).unwrap();
    }
    assert!(
        state_bits(&back) == state_bits(&mem),
        "the read-back sample diverged"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_drop_keeps_its_spheres_and_settles() {
    let (sim, _) = prepared();
    let sc = scenario();
    let (after, r) = drop_test(sim.clone(), &sc.drop_settings().unwrap(), &mut Quiet).unwrap();
    println!("h_f {:.2} mm, surface {:.2} mm, packing {:.4}, steps {}, ratio {:.2e}, first contact {:?} s real", r.h_f_mm, r.h_f_surface_mm, r.packing_fraction, r.steps, r.final_ratio, r.first_floor_contact_real_s);
    assert_eq!(after.particles.len(), sc.particles.count);
    let (w, d) = (sc.container.width_mm * 1e-3, sc.container.depth_mm * 1e-3);
    for (i, q) in after.particles.pos.iter().enumerate() {
        let r = after.particles.radius[i];
        assert!(
            q.x > 0.0 && q.x < w && q.y > 0.0 && q.y < d && q.z > -0.01 * r,
            "sphere {i} left the prism: {q:?}"
        );
    }
    assert!(
        r.reached_target && !r.hit_max_time,
        "the drop did not settle: ratio {}",
        r.final_ratio
    );
    assert!(r.final_ratio < sc.drop.ratio_target);
    // At rest, not merely past the ratio: the kinetic energy has fallen far below its peak.
    let e = grainfall::observe::energy(&after);
    let ke = e.kinetic + e.rotational;
    assert!(
        ke < 1e-3 * r.max_kinetic_j,
        "still moving: kinetic {ke} J, peak {} J",
        r.max_kinetic_j
    );
    assert!(
        r.sim_time_s > 1.5 * r.first_floor_contact_s.unwrap(),
        "ended {} s after a first contact at {} s",
        r.sim_time_s,
        r.first_floor_contact_s.unwrap()
    );
    let hr = measure_height(&after, [0.0, w, 0.0, d], 0.0, 0.008);
    assert!(
        r.h_f_mm > hr.top_min * 1e3 && r.h_f_mm < hr.top_max * 1e3,
        "h_f {} outside [{}, {}]",
        r.h_f_mm,
        hr.top_min * 1e3,
        hr.top_max * 1e3
    );
    // Free fall of h0 takes sqrt(2 h0 / g) in real-equivalent time.
    let t_ff = (2.0 * sc.drop.h0_mm * 1e-3 / 9.81f64).sqrt();
    let t = r.first_floor_contact_real_s.unwrap();
    assert!(
        (t - t_ff).abs() / t_ff < 0.05,
        "first contact at {t} s, free fall {t_ff} s"
    );
}

/// The paper's SA sample at 400 spheres in a prism scaled as `--particles 400` scales it
/// (33.6 mm wide, four diameters): growth jams the narrow prism (the walls lower the packing
/// fraction a random packing reaches), so the top wall starts phase 1's press on a packing that
/// already carries some 300 kPa. The press must back off to the paper's 0.302 kPa before
/// pressing, as on a full-size sample, rather than stop at once and leave the sample a
/// thousand times over the target (as it did).
#[test]
fn a_narrow_prism_is_pressed_down_to_the_target_not_left_jammed() {
    let mut sc = grainfall::io::scenario::paper::preset("paper:SA").unwrap();
    let f = (400.0 / sc.particles.count as f64).sqrt();
    sc.particles.count = 400;
    sc.container.width_mm *= f;
    sc.container.depth_mm *= f;
    let (_, rep) = prepare(&sc.preparation_settings().unwrap(), &mut Quiet).unwrap();
    let target_kpa = 0.302;
    let after_growth = rep.phases.iter().find(|p| p.name == "1: gravity").unwrap();
    println!(
        "top stress after gravity {:?} kPa, after phase 1 {:.4} kPa",
        after_growth.top_stress_kpa, rep.top_stress_phase1_kpa
    );
    assert!(
        after_growth.top_stress_kpa.unwrap() > 10.0 * target_kpa,
        "the case no longer starts jammed: it tests nothing"
    );
    // After the press the packing relaxes under the stopped wall (full-size samples keep
    // 0.001-0.025 kPa: docs/physics.md), so the bound is that of a press that stopped at the
    // target, not a tolerance on a stress the protocol does not keep.
    assert!(
        rep.top_stress_phase1_kpa > 0.0 && rep.top_stress_phase1_kpa < 2.0 * target_kpa,
        "top stress after phase 1 {} kPa, target {target_kpa}",
        rep.top_stress_phase1_kpa
    );
}

/// A sample prepared with the paper's displacement history and dropped with a force history
/// (`--tangential mindlin/force`) carries its tangential forces into the drop: each history
/// is converted with its contact's k_t, F = -k_t xi. After one step the spheres' torques, set
/// by the tangential forces of the settled packing, differ between the two laws only by that
/// step's change of k_t, (k_old - k_new) xi, as the release shifts the overlaps (3.5e-4 of the
/// largest torque here); read as a force unconverted, the displacement (m) left the torques
/// off by their own size.
#[test]
fn a_force_history_drop_reads_a_displacement_history_sample() {
    use grainfall::contact::tangential::MindlinHistory;
    use grainfall::contact::TangentialModel;
    use grainfall::protocol::drop::start_drop;
    let (sim, _) = prepared();
    let sc = scenario();
    let torques = |force: bool| {
        let mut s = sc.drop_settings().unwrap();
        if force {
            s.contact.tangential = TangentialModel::MindlinVariant(MindlinHistory {
                force: true,
                rescale: false,
                micro_slip: false,
            });
        }
        let (mut d, _) = start_drop(sim.clone(), &s, &mut Quiet).unwrap();
        d.run(1).unwrap();
        (0..d.particles.len())
            .map(|i| d.particles.torque.get(i))
            .collect::<Vec<_>>()
    };
    let (a, b) = (torques(false), torques(true));
    let scale = a.iter().map(|t| t.norm()).fold(0.0, f64::max);
    assert!(
        scale > 0.0,
        "no tangential forces in the sample: it tests nothing"
    );
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (*x - *y).norm())
        .fold(0.0, f64::max);
    println!("largest torque {scale:.3e} N m, largest difference {worst:.3e}");
    assert!(
        worst < 1e-2 * scale,
        "torques differ by {worst} (largest {scale})"
    );
}
