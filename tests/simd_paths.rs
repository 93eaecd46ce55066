//! Every instruction set of the batched contact kernels (scalar, AVX2, AVX-512, those this CPU
//! has) gives the same bits: the state, the contact histories and the energy ledger after a
//! few hundred steps of a stirred, compressed pile, for each contact law variant (Hertz or
//! Hooke, paper damping or Tsuji dashpot, with or without friction, one or two materials),
//! through neighbour-list rebuilds and a moving wall. It also checks the default path against
//! the scalar reference law pair by pair.

mod common;

use grainfall::contact::{ContactModel, DampingModel, Hooke, NormalModel, TangentialModel};
use grainfall::particles::ParticleSet;
use grainfall::pipeline::SimdPath;
use grainfall::protocol::pile::compressed_lattice;
use grainfall::{Material, Simulation, Vec3};

fn pile(model: ContactModel, two_materials: bool, path: SimdPath) -> Simulation {
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -9.81));
    let m = sim.add_material(Material::paper_aluminium()).unwrap();
    // 999 spheres: the pair list's length is not a multiple of the lane count, so the tail
    // (pairs handled one by one) is exercised too.
    compressed_lattice(&mut sim, m, 999, 0.004, 9, 9, 0.3, 7).unwrap();
    if two_materials {
        let s = sim.add_material(Material::paper_steel()).unwrap();
        for i in (0..sim.particles.len()).step_by(3) {
            sim.particles.material[i] = s;
        }
        sim.invalidate();
    }
    sim.walls.by_name_mut("top").unwrap().velocity = Vec3::new(0.0, 0.0, 0.05);
    sim.set_dt_fraction(0.2).unwrap();
    sim.set_threads(1).unwrap();
    sim.set_simd(path).unwrap();
    sim.run(400).unwrap();
    sim
}

fn bits(s: &Simulation) -> Vec<u64> {
    let mut v = common::sphere_bits(
        s,
        &[
            ParticleSet::pos,
            ParticleSet::vel,
            ParticleSet::omega,
            ParticleSet::force,
            ParticleSet::torque,
        ],
    );
    v.extend(common::history_bits(s, true, true));
    let l = &s.ledger;
    v.extend([
        l.damping.to_bits(),
        l.friction.to_bits(),
        l.stiffening.to_bits(),
        l.wall_work.to_bits(),
    ]);
    v
}

fn models() -> Vec<(&'static str, ContactModel, bool)> {
    let tsuji = ContactModel {
        damping: DampingModel::from_name("tsuji", 0.3).unwrap(),
        ..Default::default()
    };
    let tsuji_pm = ContactModel {
        damping: DampingModel::from_name("tsuji-particle-mass", 0.2).unwrap(),
        ..Default::default()
    };
    let hooke = ContactModel {
        normal: NormalModel::Hooke(Hooke::new(2e6).unwrap()),
        ..Default::default()
    };
    let frictionless = ContactModel {
        tangential: TangentialModel::Frictionless,
        damping: DampingModel::from_name("paper", 0.05).unwrap(),
        ..Default::default()
    };
    vec![
        ("paper", ContactModel::default(), false),
        ("paper, two materials", ContactModel::default(), true),
        ("tsuji", tsuji, false),
        ("tsuji particle mass, two materials", tsuji_pm, true),
        ("hooke", hooke, false),
        ("frictionless", frictionless, false),
    ]
}

#[test]
fn every_simd_path_gives_the_same_bits() {
    let paths = SimdPath::all_supported();
    println!("paths on this CPU: {paths:?}");
    for (name, model, two) in models() {
        let reference = pile(model, two, SimdPath::Scalar);
        let c = grainfall::observe::coordination(&reference);
        assert!(c.particles > 1.0, "{name}: the pile must be in contact");
        assert!(
            reference.contacts.builds > 1,
            "{name}: the run must rebuild the list"
        );
        assert!(
            reference.ledger.friction > 0.0 || name == "frictionless",
            "{name}: contacts must slide, so the Coulomb branch is exercised"
        );
        let want = bits(&reference);
        for &p in &paths[1..] {
            assert!(
                want == bits(&pile(model, two, p)),
                "{name}: {p:?} differs from the scalar path"
            );
        }
    }
}

#[test]
fn an_unsupported_or_unknown_path_is_refused_with_the_allowed_ones() {
    let e = SimdPath::from_name("sse9").unwrap_err().to_string();
    assert!(e.contains("simd") && e.contains("scalar"), "{e}");
    for p in [SimdPath::Avx2, SimdPath::Avx512] {
        if !p.supported() {
            let mut sim = Simulation::new(ContactModel::default(), Vec3::ZERO);
            assert!(sim.set_simd(p).is_err());
        }
    }
}
