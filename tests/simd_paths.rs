//! Every instruction set of the batched contact kernels (scalar, AVX2, AVX-512, those this CPU
//! has) gives the same bits: the state, the contact histories and the energy ledger after a
//! few hundred steps of a stirred, compressed pile, for each contact law variant (Hertz or
//! Hooke, paper damping or Tsuji dashpot, with or without friction, one or two materials),
//! through neighbour-list rebuilds and a moving wall. It also checks the default path against
//! the scalar reference law pair by pair.

use crate::common;

use grainfall::contact::{
    ContactModel, DampingModel, Hooke, NormalModel, RollingModel, TangentialDamping,
    TangentialModel,
};
use grainfall::particles::ParticleSet;
use grainfall::pipeline::{Pipelining, SimdPath};
use grainfall::protocol::pile::compressed_lattice;
use grainfall::{Material, Simulation, Vec3};

/// The stirred pile, before its steps.
fn pile_setup(model: ContactModel, two_materials: bool, path: SimdPath) -> Simulation {
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -9.81));
    // Rolling friction for the laws with rolling resistance (the others do not read it).
    let mut al = Material::paper_aluminium();
    al.rolling_friction = 0.05;
    let m = sim.add_material(al).unwrap();
    // 999 spheres: the pair list's length is not a multiple of the lane count, so the tail
    // (pairs handled one by one) is exercised too.
    compressed_lattice(&mut sim, m, 999, 0.004, 9, 9, 0.3, 7).unwrap();
    if two_materials {
        let mut st = Material::paper_steel();
        st.rolling_friction = 0.03;
        let s = sim.add_material(st).unwrap();
        for i in (0..sim.particles.len()).step_by(3) {
            sim.particles.material[i] = s;
        }
        sim.invalidate();
    }
    sim.walls.by_name_mut("top").unwrap().velocity = Vec3::new(0.0, 0.0, 0.05);
    sim.set_dt_fraction(0.2).unwrap();
    sim.set_threads(1).unwrap();
    sim.set_simd(path).unwrap();
    sim
}

/// The stirred pile after 400 steps.
fn pile(model: ContactModel, two_materials: bool, path: SimdPath) -> Simulation {
    let mut sim = pile_setup(model, two_materials, path);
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
        l.tangential_damping.to_bits(),
        l.rolling.to_bits(),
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
    let options = |damping: &str, tangential: &str, td, rolling| ContactModel {
        damping: DampingModel::from_name(damping, 0.2).unwrap(),
        tangential: TangentialModel::from_name(tangential).unwrap(),
        tangential_damping: td,
        rolling,
        ..Default::default()
    };
    let sds = RollingModel::Sds {
        k_roll: 2e4,
        gamma_roll: 0.05,
    };
    vec![
        ("paper", ContactModel::default(), false),
        ("paper, two materials", ContactModel::default(), true),
        ("tsuji", tsuji, false),
        ("tsuji particle mass, two materials", tsuji_pm, true),
        ("hooke", hooke, false),
        ("frictionless", frictionless, false),
        (
            "dem-benchmark's law, SDS rolling, two materials",
            options(
                "tsuji",
                "mindlin_rescale/force",
                TangentialDamping::Tsuji(None),
                sds,
            ),
            true,
        ),
        (
            "x_gammat, constant-torque rolling",
            options(
                "tsuji",
                "mindlin",
                TangentialDamping::XGammat(1.0),
                RollingModel::ConstantTorque,
            ),
            false,
        ),
        (
            "paper damping, a tangential dashpot alone",
            options(
                "paper",
                "mindlin",
                TangentialDamping::Tsuji(Some(0.3)),
                RollingModel::None,
            ),
            false,
        ),
        (
            "paper damping, mindlin/force, SDS",
            options("paper", "mindlin/force", TangentialDamping::None, sds),
            false,
        ),
        (
            "mindlin_deresiewicz, tsuji dashpot, constant-torque rolling, two materials",
            options(
                "tsuji",
                "mindlin_deresiewicz",
                TangentialDamping::Tsuji(None),
                RollingModel::ConstantTorque,
            ),
            true,
        ),
        (
            "paper damping, mindlin_deresiewicz",
            options(
                "paper",
                "mindlin_deresiewicz",
                TangentialDamping::None,
                RollingModel::None,
            ),
            false,
        ),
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
            // (LAMMPS' cap with x_gammat can make the slip term negative: see physics.md.)
            reference.ledger.friction != 0.0 || name == "frictionless",
            "{name}: contacts must slide, so the Coulomb branch is exercised"
        );
        // The optional laws' energies are compared too: each must have been taken.
        let l = &reference.ledger;
        assert!(
            (l.tangential_damping > 0.0) == model.tangential_damping.is_some()
                && (l.rolling > 0.0) == (model.rolling != RollingModel::None),
            "{name}: the tangential dashpot's and rolling's energies ({}, {} J) must be taken \
             where the law has them",
            l.tangential_damping,
            l.rolling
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

/// `run(n)` lets each step's gather do the next step's first half kick and drift, and
/// `run_until` stops after the step its predicate names: both leave exactly the bits of the
/// same steps taken one by one, on every path, the ledger included, for the paper's law and
/// for laws whose work is taken with the end-of-step velocities, which the fused drift keeps
/// in columns of their own (a contact dashpot; tangential dashpots with SDS rolling; a
/// tangential dashpot alone).
#[test]
fn a_run_gives_the_bits_of_its_steps_taken_one_by_one() {
    let all = models();
    assert!(all[6].1.rolling != RollingModel::None && all[8].1.tangential_damping.is_some());
    for (name, model, two) in [all[0], all[2], all[6], all[8]] {
        for p in SimdPath::all_supported() {
            // A hook before each step may read or change the state: these steps are taken one
            // by one, each with its own drift.
            let mut one = pile_setup(model, two, p);
            one.run_with(400, |_| {}).unwrap();
            let want = bits(&one);
            let fused = pile(model, two, p);
            assert!(
                want == bits(&fused),
                "{name}, {p:?}: run(400) differs from 400 single steps"
            );
            // What the observers read after the run (the steps of a run write it only at its
            // last step): the resultants and the contact counts.
            let observed = |s: &Simulation| {
                let pl = s.pipeline();
                let r: Vec<[u64; 3]> = pl
                    .resultant
                    .iter()
                    .map(|f| [f.x, f.y, f.z].map(f64::to_bits))
                    .collect();
                (r, pl.contacts_pp.clone(), pl.contacts_pw.clone())
            };
            assert!(
                observed(&one) == observed(&fused),
                "{name}, {p:?}: the observed resultants and counts after run(400)"
            );
            let mut until = pile_setup(model, two, p);
            let (t0, dt) = (until.time, until.params.dt);
            let k = until.run_until(400, |_, t| t > t0 + 149.5 * dt).unwrap();
            assert_eq!(
                k, 150,
                "{name}, {p:?}: run_until stops after the step it names"
            );
            for _ in 0..50 {
                until.step().unwrap();
            }
            assert_eq!(until.run_until(200, |_, _| false).unwrap(), 200);
            assert!(
                want == bits(&until),
                "{name}, {p:?}: two run_until calls differ from 400 single steps"
            );
        }
    }
}

/// Where every sphere has one radius the kernel writes one record per contact and the gather
/// negates the force for the second body (folding): the bits are those of the two records
/// written out, on every path, through rebuilds and for the law with a contact dashpot too.
#[test]
fn folded_results_give_the_bits_of_both_records_written() {
    let all = models();
    for (name, model, two) in [all[0], all[2], all[4]] {
        for p in SimdPath::all_supported() {
            let folded = pile(model, two, p);
            assert!(
                folded.pipeline().pair_forces.folded(),
                "{name}, {p:?}: one radius folds the results"
            );
            let mut sim = pile_setup(model, two, p);
            sim.set_folding(false);
            sim.run(400).unwrap();
            assert!(!sim.pipeline().pair_forces.folded());
            assert!(
                bits(&folded) == bits(&sim),
                "{name}, {p:?}: folded results change the bits"
            );
        }
    }
}

/// On one thread the kernel may also write each pair's records into a ring of slots reused in
/// turn, which the gather reads, the records themselves then stored past the caches (`--record-ring`):
/// the spheres, histories, ledger and every pair's results have the bits of the records read
/// where they are, for every law, on every path, through rebuilds; with the default ring and
/// with rings so small that most pairs have slots of their own and the others share a few
/// hundred (a slot reused too soon would give another pair's forces).
#[test]
fn the_records_ring_gives_the_bits_of_the_records_read_where_they_are() {
    use grainfall::pipeline::RecordRing;
    for (name, model, two) in models() {
        for p in SimdPath::all_supported() {
            let run = |ring: RecordRing, reuse: usize| {
                let mut sim = pile_setup(model, two, p);
                sim.set_record_ring(ring);
                sim.set_record_ring_reuse(reuse);
                sim.run(400).unwrap();
                assert!(sim.contacts.builds > 1, "{name}: the pile rebuilds");
                sim
            };
            let off = run(RecordRing::Off, 0);
            assert_eq!(off.pipeline().record_ring_slots(), None);
            let np = off.contacts.pair_i.len();
            for reuse in [0, 700, 512, 97] {
                let on = run(RecordRing::On, reuse);
                let what = format!("{name}, {p:?}, {reuse} slots reused");
                assert!(bits(&on) == bits(&off), "{what}: the bits");
                assert!(
                    on.pipeline().pair_forces == off.pipeline().pair_forces,
                    "{what}: the pairs' results"
                );
                let (reused, own) = on
                    .pipeline()
                    .record_ring_slots()
                    .expect("the ring was read");
                assert_eq!(
                    reused,
                    if reuse == 0 { np.min(8192) } else { reuse },
                    "{what}"
                );
                if reuse > 0 {
                    assert!(
                        own > np / 4,
                        "{what}: {own} pairs of {np} with slots of their own"
                    );
                }
            }
        }
    }
}

/// With the ring, a step that the next one follows straight away writes the ring alone and
/// leaves the records themselves (and their known-zero flags) as they were; the last step of
/// each run, and one that a stop condition ends the run after, writes them. Run in pieces of
/// several lengths, through rebuilds, contacts opening and closing under the rising lid and the
/// change to a dilute state (whose gather reads the records), the pairs' results after each
/// piece, and the spheres' bits, are those of the records written every step, for every law, on
/// every path.
#[test]
fn records_left_between_the_steps_of_a_run_are_written_by_its_last() {
    use grainfall::pipeline::RecordRing;
    for (name, model, two) in models() {
        for p in SimdPath::all_supported() {
            let mut sims = [RecordRing::Off, RecordRing::On].map(|ring| {
                let mut sim = pile_setup(model, two, p);
                sim.set_record_ring(ring);
                sim
            });
            // The lid lifts the pile apart: the last piece ends in a dilute state, where the
            // gather reads the records (marks) rather than the ring.
            let mut read = 0;
            for (piece, steps) in [1u64, 37, 2, 150, 210].into_iter().enumerate() {
                for sim in sims.iter_mut() {
                    if piece == 3 {
                        // Stopped by the condition partway: that step is the run's last.
                        let t_stop = sim.time + 60.5 * sim.params.dt;
                        let taken = sim.run_until(steps, |_, t| t > t_stop).unwrap();
                        assert_eq!(taken, 61, "{name}, {p:?}: the stop");
                    } else {
                        sim.run(steps).unwrap();
                    }
                }
                let [off, on] = &sims;
                let what = format!("{name}, {p:?}, after piece {piece}");
                read += on.pipeline().record_ring_slots().is_some() as usize;
                assert!(bits(on) == bits(off), "{what}: the bits");
                assert!(
                    on.pipeline().pair_forces == off.pipeline().pair_forces,
                    "{what}: the pairs' results"
                );
            }
            assert!(sims[1].contacts.builds > 1, "{name}: the pile rebuilds");
            assert!(
                read >= 4,
                "{name}, {p:?}: the ring was read after {read} pieces of 5"
            );
        }
    }
}

/// A rebuild puts the touching pairs first within each chunk of the list, so the kernel meets
/// the apart ones in blocks it skips; the records and the gather keep (i, j) order. The
/// spheres' bits are those of the sorted list for every law, on every path, on one and two
/// threads, through rebuilds, and so are each pair's history and results; the energies the
/// kernel sums by list position differ only by the order of their sums (within 1e-12); and the
/// list is then in the engine's order but not sorted.
#[test]
fn touching_pairs_first_in_the_list_give_the_bits_of_the_sorted_list() {
    type Pairs = Vec<(u32, u32, Vec<u64>)>;
    let by_pair = |s: &Simulation| -> Pairs {
        let c = &s.contacts;
        let f = &s.pipeline().pair_forces;
        let mut v: Pairs = (0..c.pair_i.len())
            .map(|k| {
                let (h, r) = (c.pair_hist.get(k), f.get(k));
                let mut b: Vec<u64> = [h.xi.x, h.xi.y, h.xi.z, h.k_t, h.roll.x, h.roll.y, h.roll.z]
                    .map(f64::to_bits)
                    .to_vec();
                for v in [r.force, r.torque[0], r.torque[1]] {
                    b.extend([v.x, v.y, v.z].map(f64::to_bits));
                }
                b.extend([r.stiffness.to_bits(), r.damping.to_bits()]);
                (c.pair_i[k], c.pair_j[k], b)
            })
            .collect();
        v.sort();
        v
    };
    for (name, model, two) in models() {
        for p in SimdPath::all_supported() {
            for threads in [1, 2] {
                let run = |on: bool| {
                    let mut sim = pile_setup(model, two, p);
                    sim.set_threads(threads).unwrap();
                    sim.set_pair_partition(on);
                    sim.run(400).unwrap();
                    assert!(sim.contacts.builds > 1, "{name}: the pile rebuilds");
                    assert!(sim.contacts.is_in_order());
                    assert_eq!(sim.contacts.is_sorted(), !on, "{name}, {p:?}: sorted");
                    sim
                };
                let (on, off) = (run(true), run(false));
                let spheres = |s: &Simulation| {
                    common::sphere_bits(
                        s,
                        &[
                            ParticleSet::pos,
                            ParticleSet::vel,
                            ParticleSet::omega,
                            ParticleSet::force,
                            ParticleSet::torque,
                        ],
                    )
                };
                let what = format!("{name}, {p:?}, {threads} threads");
                assert!(spheres(&on) == spheres(&off), "{what}: the spheres' bits");
                assert!(
                    by_pair(&on) == by_pair(&off),
                    "{what}: the pairs' histories and results"
                );
                let (a, b) = (&on.ledger, &off.ledger);
                for (x, y) in [
                    (a.damping, b.damping),
                    (a.friction, b.friction),
                    (a.stiffening, b.stiffening),
                    (a.wall_work, b.wall_work),
                    (a.tangential_damping, b.tangential_damping),
                    (a.rolling, b.rolling),
                ] {
                    assert!(
                        (x - y).abs() <= 1e-12 * x.abs().max(y.abs()),
                        "{what}: energies {x} and {y}"
                    );
                }
            }
        }
    }
}

/// The pair kernel with and without its software pipelining (the next block's geometry
/// before this block's law; off by default on AMD Zen and Zen+) gives the same bits: for every
/// law on the widest path, and for the paper's law on every path.
#[test]
fn the_pair_kernel_pipelined_or_not_gives_the_same_bits() {
    let all = models();
    let best = SimdPath::best();
    let mut cases: Vec<_> = all.iter().map(|&m| (m, best)).collect();
    cases.extend(SimdPath::all_supported().into_iter().map(|p| (all[0], p)));
    for ((name, model, two), p) in cases {
        let run = |on: bool| {
            let mut sim = pile_setup(model, two, p);
            sim.set_pipelining(Pipelining(on));
            sim.run(400).unwrap();
            assert_eq!(sim.pipelining(), Pipelining(on));
            bits(&sim)
        };
        assert!(
            run(true) == run(false),
            "{name}, {p:?}: the pipelined kernel changes the bits"
        );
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

/// A dilute cloud: 600 spheres on a lattice 5% apart, thrown at the floor at 1 m/s with random
/// velocities of up to 0.3 m/s, so that a few collide and some hit the floor.
fn cloud(path: SimdPath, marks: bool) -> Simulation {
    use rand::{RngExt, SeedableRng};
    let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81));
    let m = sim.add_material(Material::paper_aluminium()).unwrap();
    let (r, a) = (0.004, 0.0084);
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
    for n in 0..600 {
        let (x, y, z) = (n % 10, (n / 10) % 10, n / 100);
        let s = sim
            .add_sphere(
                Vec3::new(
                    a * (x as f64 + 1.0),
                    a * (y as f64 + 1.0),
                    r + 0.002 + a * z as f64,
                ),
                r,
                m,
            )
            .unwrap();
        let mut u = || 0.6 * (rng.random::<f64>() - 0.5);
        let v = Vec3::new(u(), u(), u() - 1.0);
        sim.particles.set_vel(s, v);
    }
    sim.walls
        .add(grainfall::walls::Wall::new("floor", Vec3::ZERO, Vec3::Z).unwrap());
    sim.set_dt_fraction(0.2).unwrap();
    sim.set_threads(1).unwrap();
    sim.set_simd(path).unwrap();
    sim.set_touch_marks(marks);
    sim.run(400).unwrap();
    sim
}

/// The touch marks of a dilute state (the pair kernel marks the spheres that touch another;
/// the gather then gives the others the free-flight force by vector code) change only the
/// work: with and without them, on every path, the bits are the same.
#[test]
fn touch_marks_in_a_dilute_cloud_do_not_change_the_bits() {
    let reference = cloud(SimdPath::Scalar, false);
    let c = grainfall::observe::coordination(&reference);
    assert!(
        c.particles > 0.0 && c.particles < 0.5,
        "the cloud must be dilute with a few contacts: {} per sphere",
        c.particles
    );
    assert!(c.walls > 0.0, "some spheres must touch the floor");
    let want = bits(&reference);
    for p in SimdPath::all_supported() {
        assert!(
            want == bits(&cloud(p, true)),
            "{p:?} with the marks differs from scalar without"
        );
    }
}
