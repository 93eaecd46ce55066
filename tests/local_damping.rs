//! Cundall's local damping of the preparation (`preparation.local_damping`, alpha), against
//! closed forms:
//!
//! - a free sphere under a constant force falls with the acceleration (1 - alpha) g: the
//!   damping -alpha |F| sign(v) opposes the motion the force drives (exact, to rounding, once
//!   the first half step, which starts from rest and is undamped, is counted);
//! - an elastic head-on impact on a plate rebounds with e = sqrt((1 - alpha)/(1 + alpha)) for
//!   any elastic law: while the overlap grows the damping adds alpha |F| to the decelerating
//!   contact force, so the stored energy is KE/(1 + alpha); while it shrinks it takes alpha |F|
//!   from the accelerating force, so (1 - alpha) of it comes back as kinetic energy. The only
//!   error is the step at which v changes sign (tolerance 0.1% at 200 steps per contact; measured
//!   at most 3.4e-4, at alpha 0.7);
//! - every SIMD path gives the same bits with it on, and alpha = 0 is no damping at all.

use crate::common;

use grainfall::contact::{ContactModel, DampingModel, LocalDamping, TangentialModel};
use grainfall::particles::ParticleSet;
use grainfall::pipeline::SimdPath;
use grainfall::protocol::pile::compressed_lattice;
use grainfall::walls::Wall;
use grainfall::{Material, Simulation, Vec3};

fn elastic() -> ContactModel {
    ContactModel {
        damping: DampingModel::None,
        tangential: TangentialModel::Frictionless,
        ..Default::default()
    }
}

#[test]
fn a_free_sphere_falls_at_one_minus_alpha_g() {
    for alpha in [0.2, 0.7] {
        let g = 9.81;
        let mut sim = Simulation::new(elastic(), Vec3::new(0.0, 0.0, -g));
        let m = sim
            .add_material(Material::paper_aluminium())
            .expect("material");
        sim.add_sphere(Vec3::new(0.0, 0.0, 1.0), 0.004, m)
            .expect("sphere");
        sim.params.dt = 1e-4;
        sim.params.skin = 4e-4;
        sim.params.local_damping = LocalDamping::new(alpha).unwrap();
        let n = 1000u64;
        sim.run(n).unwrap();
        let t = n as f64 * sim.params.dt;
        // The first half kick starts from v = 0 (no sign, no damping); every later half kick
        // has (1 - alpha) g.
        let want = -(1.0 - alpha) * g * t - alpha * g * 0.5 * sim.params.dt;
        let v = sim.particles.vel.get(0).z;
        println!("alpha {alpha}: v {v:.9} m/s, closed form {want:.9} m/s");
        assert!(
            ((v - want) / want).abs() < 1e-12,
            "alpha {alpha}: v = {v}, want {want}"
        );
    }
}

/// Rebound speed over impact speed of a sphere hitting a plate head-on at `v0`, with `alpha`.
fn restitution(alpha: f64, v0: f64) -> f64 {
    let mut sim = Simulation::new(elastic(), Vec3::ZERO);
    let m = sim.add_material(Material::paper_steel()).expect("material");
    let r = 0.004;
    sim.walls
        .add(Wall::new("floor", Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0)).unwrap());
    sim.add_sphere(Vec3::new(0.0, 0.0, r * 1.0001), r, m)
        .expect("sphere");
    sim.particles.vel.set(0, Vec3::new(0.0, 0.0, -v0));
    sim.params.local_damping = LocalDamping::new(alpha).unwrap();
    // 200 steps per Hertz contact time.
    let spec = grainfall::protocol::impact::ImpactSpec::new(
        Material::paper_steel(),
        grainfall::protocol::impact::Target::Plate,
        v0,
        0.0,
    )
    .unwrap();
    let tc = spec.theory().contact_time_s;
    sim.params.dt = tc / 200.0;
    sim.params.skin = 0.1 * r;
    for _ in 0..2000 {
        sim.run(10).unwrap();
        let p = sim.particles.pos.get(0);
        if p.z > r * 1.01 && sim.particles.vel.get(0).z > 0.0 {
            break;
        }
    }
    sim.particles.vel.get(0).z / v0
}

#[test]
fn an_elastic_impact_rebounds_with_the_closed_form_restitution() {
    for alpha in [0.0, 0.2, 0.5, 0.7] {
        for v0 in [0.01, 0.5] {
            let e = restitution(alpha, v0);
            let want = ((1.0 - alpha) / (1.0 + alpha)).sqrt();
            println!("alpha {alpha}, v0 {v0} m/s: e = {e:.5}, closed form {want:.5}");
            assert!(
                ((e - want) / want).abs() < 1e-3,
                "alpha {alpha}, v0 {v0}: e = {e}, want {want}"
            );
        }
    }
}

#[test]
fn alpha_zero_is_no_local_damping_and_out_of_range_is_refused() {
    assert_eq!(LocalDamping::new(0.0).unwrap(), None);
    for bad in [-0.1, 1.0, f64::NAN] {
        let e = LocalDamping::new(bad).unwrap_err().to_string();
        assert!(e.contains("0 <= alpha < 1"), "{e}");
    }
    let l = LocalDamping::new(0.5).unwrap().unwrap();
    assert_eq!(l.component(-2.0, 1.0), -1.0);
    assert_eq!(l.component(-2.0, -1.0), 1.0);
    assert_eq!(l.component(3.0, 0.0), 0.0);
}

/// A stirred, compressed pile after 300 steps with local damping `alpha`.
fn pile(path: SimdPath, threads: usize, alpha: f64) -> Simulation {
    let mut sim = Simulation::new(
        ContactModel {
            damping: DampingModel::from_name("tsuji", 0.3).unwrap(),
            ..Default::default()
        },
        Vec3::new(0.0, 0.0, -9.81),
    );
    let m = sim.add_material(Material::paper_aluminium()).unwrap();
    compressed_lattice(&mut sim, m, 999, 0.004, 9, 9, 0.3, 7).unwrap();
    sim.walls.by_name_mut("top").unwrap().velocity = Vec3::new(0.0, 0.0, 0.05);
    sim.set_dt_fraction(0.2).unwrap();
    sim.set_threads(threads).unwrap();
    sim.set_simd(path).unwrap();
    sim.params.local_damping = LocalDamping::new(alpha).unwrap();
    sim.run(300).unwrap();
    sim
}

#[test]
fn every_simd_path_and_thread_count_gives_the_same_bits() {
    let bits = |s: &Simulation| {
        common::sphere_bits(
            s,
            &[
                ParticleSet::pos,
                ParticleSet::vel,
                ParticleSet::omega,
                ParticleSet::force,
            ],
        )
    };
    let reference = pile(SimdPath::Scalar, 1, 0.3);
    let want = bits(&reference);
    for p in SimdPath::all_supported() {
        for threads in [1, 2] {
            let s = pile(p, threads, 0.3);
            assert!(
                want == bits(&s) && s.ledger.damping == reference.ledger.damping,
                "{p:?} on {threads} threads differs from the scalar path"
            );
        }
    }
    // It is on (without it the pile ends elsewhere, with less damped energy) and it takes
    // energy.
    let off = pile(SimdPath::Scalar, 1, 0.0);
    assert_ne!(want, bits(&off));
    assert!(reference.ledger.damping > off.ledger.damping);
}

/// Local damping is a setting of the preparation, not state in its checkpoints: a preparation
/// resumed from a checkpoint in a phase that has it ends with the bits of the uninterrupted
/// one, and the prepared simulation no longer has it.
#[test]
fn a_preparation_with_local_damping_resumes_bit_identically() {
    use grainfall::io::scenario::Scenario;
    use grainfall::protocol::prepare::prepare;
    let mut sc = Scenario::from_file(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/tiny.toml"
    )))
    .unwrap();
    sc.physics.threads = 1;
    // The undamped preparation, beside the damped one.
    let plain_settings = sc.preparation_settings().unwrap();
    let plain = std::thread::spawn(move || {
        prepare(&plain_settings, &mut grainfall::protocol::Quiet)
            .unwrap()
            .0
    });
    sc.preparation.local_damping = 0.5;
    let taker = common::prepare_with_checkpoints(&sc, (1..40).map(|k| k * 10_000).collect());
    let sim = taker.sim;
    assert!(sim.params.local_damping.is_none());
    fn bits(s: &Simulation) -> Vec<u64> {
        common::sphere_bits(s, &[ParticleSet::pos, ParticleSet::vel, ParticleSet::omega])
    }
    let plain = plain.join().unwrap();
    assert_ne!(bits(&sim), bits(&plain), "local damping changed nothing");
    let damped = ["press", "equilibrium", "friction", "top wall raised"];
    // The first checkpoint in each phase with local damping, each resumed to the next of them
    // (the last to the end): every stretch runs once.
    let mut seen: Vec<&str> = Vec::new();
    let picked: Vec<usize> = (0..taker.taken.len())
        .filter(|&k| {
            let stage = common::stage_of(&taker.taken[k].0);
            let first = damped.iter().any(|d| stage.contains(d)) && !seen.contains(&stage);
            if first {
                seen.push(stage);
            }
            first
        })
        .collect();
    common::check_stretches(&taker.taken, &picked, &|_| sc.clone(), bits, &bits(&sim));
    let resumed = picked.len();
    println!(
        "{} checkpoints in phases with local damping resumed identically ({} taken)",
        resumed,
        taker.taken.len()
    );
    assert!(resumed >= 1, "no checkpoint in a phase with local damping");
}
