//! The state after 1000 steps of a 2000-sphere pile is bit-identical with 1, 2 and 3 worker
//! threads (forces are summed in an order fixed by the data, never by the threads), through
//! neighbour-list rebuilds and a moving wall.

use crate::common;

use grainfall::contact::ContactModel;
use grainfall::particles::ParticleSet;
use grainfall::protocol::pile::compressed_lattice;
use grainfall::{Material, Simulation, Vec3};

fn pile(threads: usize) -> Simulation {
    pile_with(
        ContactModel::default(),
        Material::paper_aluminium(),
        threads,
        1000,
    )
}

/// The pile of `pile` with another contact law and material, after `steps` steps.
fn pile_with(model: ContactModel, material: Material, threads: usize, steps: u64) -> Simulation {
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -9.81e-3));
    let m = sim.add_material(material).unwrap();
    // A slightly compressed 10 x 10 x 20 lattice in a box that fits it exactly: every sphere
    // touches its neighbours and the walls, and random velocities stir it.
    compressed_lattice(&mut sim, m, 2000, 0.004, 10, 10, 0.05, 11).unwrap();
    // The top wall is drawn up, which also forces neighbour-list rebuilds mid-run.
    sim.walls.by_name_mut("top").unwrap().velocity = Vec3::new(0.0, 0.0, 0.02);
    sim.set_dt_fraction(0.2).unwrap();
    sim.set_threads(threads).unwrap();
    sim.run(steps).unwrap();
    sim
}

fn bits(s: &Simulation) -> Vec<u64> {
    let mut v = common::sphere_bits(s, &[ParticleSet::pos, ParticleSet::vel, ParticleSet::omega]);
    v.extend(common::history_bits(s, false, false));
    v.push(s.ledger.damping.to_bits());
    v.push(s.ledger.friction.to_bits());
    v
}

#[test]
fn one_two_and_three_threads_give_identical_bits() {
    let a = pile(1);
    let c = grainfall::observe::coordination(&a);
    println!(
        "contacts per sphere {:.2} (walls {:.2}), neighbour builds {}",
        c.particles, c.walls, a.contacts.builds
    );
    assert!(c.particles > 1.0, "the pile must be in contact");
    assert!(
        a.contacts.builds > 1,
        "the run must rebuild the neighbour list"
    );
    let ba = bits(&a);
    assert!(ba == bits(&pile(2)), "1 and 2 threads differ");
    assert!(ba == bits(&pile(3)), "1 and 3 threads differ");
}

/// A bimodal mix (diameter ratio 8: 1 mm and 8 mm radii) stirred in a box under gravity, on
/// `threads` threads, its neighbours found by size classes or (`classes` false) on one grid.
fn bimodal(threads: usize, classes: bool) -> Simulation {
    use rand::{RngExt, SeedableRng};
    let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81));
    let m = sim.add_material(Material::paper_aluminium()).unwrap();
    let (w, h) = (0.04, 0.04);
    sim.walls.add_box(Vec3::ZERO, Vec3::new(w, w, h)).unwrap();
    let (r_big, r) = (0.008, 0.001);
    let big = [
        Vec3::new(0.0095, 0.0095, 0.0085),
        Vec3::new(0.0295, 0.0185, 0.0085),
        Vec3::new(0.0150, 0.0290, 0.0250),
    ];
    for &p in &big {
        sim.add_sphere(p, r_big, m).unwrap();
    }
    // Small spheres on a lattice 0.02 mm apart, none closer than that to a large one.
    let a = 2.02 * r;
    let k = (w / a) as usize;
    for z in 0..k {
        for y in 0..k {
            for x in 0..k {
                let p = Vec3::new(x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5) * a;
                if big
                    .iter()
                    .all(|&b| (p - b).norm2().sqrt() > r_big + r + 2e-5)
                {
                    sim.add_sphere(p, r, m).unwrap();
                }
            }
        }
    }
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(9);
    for i in 0..sim.particles.len() {
        let v =
            Vec3::new(rng.random(), rng.random(), rng.random()) * 0.2 - Vec3::new(0.1, 0.1, 0.1);
        sim.particles.set_vel(i, v);
    }
    sim.set_dt_fraction(0.2).unwrap();
    sim.set_threads(threads).unwrap();
    sim.set_size_classes(classes);
    sim.run(600).unwrap();
    sim
}

#[test]
fn a_bimodal_mix_gives_identical_bits_on_one_and_two_threads_and_on_either_grid() {
    let a = bimodal(1, true);
    let c = grainfall::observe::coordination(&a);
    let grid = a.pipeline().neighbor_grid();
    println!(
        "{} spheres, contacts per sphere {:.3}, neighbour builds {}, size classes {}, {:.1} candidates per listed pair",
        a.particles.len(),
        c.particles,
        a.contacts.builds,
        grid.classes,
        grid.candidates_total as f64 / grid.pairs_total as f64
    );
    assert!(grid.classes > 1, "the mix must take the size classes");
    assert!(c.particles > 0.05, "the mix must be in contact");
    assert!(a.contacts.builds > 1, "the run must rebuild the list");
    let ba = bits(&a);
    assert!(ba == bits(&bimodal(2, true)), "1 and 2 threads differ");
    assert!(
        ba == bits(&bimodal(1, false)),
        "size classes and one grid differ"
    );
}

/// The same pile with a contact dashpot (the preparation's damping), whose dissipated power the
/// team takes and sums by chunks of the pair list.
fn dashpot_pile(threads: usize, steps: u64) -> Simulation {
    use grainfall::contact::DampingModel;
    let model = ContactModel {
        damping: DampingModel::from_name("tsuji", 0.3).unwrap(),
        ..Default::default()
    };
    pile_with(model, Material::paper_aluminium(), threads, steps)
}

#[test]
fn the_contact_dashpots_work_has_the_bits_of_a_sum_by_chunks_on_any_team() {
    let a = dashpot_pile(1, 600);
    let ba = bits(&a);
    assert!(a.ledger.damping > 0.0, "the dashpots must dissipate");
    assert!(ba == bits(&dashpot_pile(2, 600)), "1 and 2 threads differ");
    assert!(ba == bits(&dashpot_pile(3, 600)), "1 and 3 threads differ");
    // One more step on three threads from a ledger set to zero: what it adds is the step's
    // dashpot power (the pairs' by chunks of CONTACT_CHUNK, each in list order and the chunks'
    // sums in order, less the walls' by chunks the same way), times dt, as one serial pass over the
    // end-of-step state gives it, bit for bit; one sum in plain list order does not.
    let mut s = dashpot_pile(3, 600);
    s.ledger.damping = 0.0;
    s.run(1).unwrap();
    let (p, pf, wf) = (
        &s.particles,
        &s.pipeline().pair_forces,
        &s.pipeline().wall_forces,
    );
    let chunk = grainfall::pipeline::CONTACT_CHUNK;
    assert!(pf.len() > 4 * chunk, "a list of several chunks");
    let (mut sum, mut plain, mut part) = (0.0, 0.0, 0.0);
    for k in 0..pf.len() {
        let d = pf.damping(k);
        if d != 0.0 {
            let (i, j) = (s.contacts.pair_i[k] as usize, s.contacts.pair_j[k] as usize);
            // The kernel's normal, found at the end-of-step positions.
            let n = pf.dashpot_normal(k);
            let dist = p.pos(j) - p.pos(i);
            assert!(
                (n - dist / dist.norm()).norm() < 1e-12,
                "contact {k}: the kernel's normal {n:?} is not the end-of-step positions' one"
            );
            let t = d * (p.vel(i) - p.vel(j)).dot(n);
            part += t;
            plain += t;
        }
        if (k + 1) % chunk == 0 || k + 1 == pf.len() {
            sum += part;
            part = 0.0;
        }
    }
    assert_ne!(
        sum.to_bits(),
        plain.to_bits(),
        "the two orders give the same bits here"
    );
    assert!(wf.len() > chunk, "a sphere-wall list of several chunks");
    let (mut walls, mut part) = (Vec::new(), 0.0);
    for k in 0..wf.len() {
        let d = wf.damping(k);
        if d != 0.0 {
            let w = &s.walls.walls[s.contacts.wall_w[k] as usize];
            part += d * (p.vel(s.contacts.wall_p[k] as usize) - w.velocity).dot(w.normal);
        }
        if (k + 1) % chunk == 0 || k + 1 == wf.len() {
            walls.push(part);
            part = 0.0;
        }
    }
    for w in walls {
        sum -= w;
    }
    println!(
        "dashpot power {sum:.6e} W over one step; ledger {:.6e} J",
        s.ledger.damping
    );
    assert!(sum > 0.0, "the pile's dashpots must take power");
    assert_eq!(s.ledger.damping.to_bits(), (sum * s.params.dt).to_bits());
}

/// The pile of [`pile_with`] with a tangential dashpot and SDS rolling resistance, 400 steps.
fn tangential_rolling_pile(threads: usize) -> Simulation {
    use grainfall::contact::{DampingModel, RollingModel, TangentialDamping};
    let model = ContactModel {
        damping: DampingModel::from_name("tsuji", 0.3).unwrap(),
        tangential_damping: TangentialDamping::Tsuji(Some(0.3)),
        rolling: RollingModel::Sds {
            k_roll: 1e3,
            gamma_roll: 0.01,
        },
        ..Default::default()
    };
    let mut al = Material::paper_aluminium();
    al.rolling_friction = 0.1;
    pile_with(model, al, threads, 400)
}

/// The pile with a tangential dashpot and SDS rolling resistance, whose energies the team also
/// takes by chunks of the lists and sums in list order: 1, 2 and 3 threads give the same bits,
/// the ledger's tangential-dashpot and rolling energies included.
#[test]
fn the_tangential_dashpot_and_rolling_energies_have_the_same_bits_on_any_team() {
    let run = |threads: usize| {
        let sim = tangential_rolling_pile(threads);
        let mut b = bits(&sim);
        b.push(sim.ledger.tangential_damping.to_bits());
        b.push(sim.ledger.rolling.to_bits());
        (b, sim.ledger.tangential_damping, sim.ledger.rolling)
    };
    let (a, t, r) = run(1);
    println!(
        "tangential dashpots {t:.6e} J, rolling {r:.6e} J (bits {:016x}, {:016x})",
        t.to_bits(),
        r.to_bits()
    );
    assert!(t > 0.0 && r > 0.0, "both must take energy: {t}, {r}");
    assert!(a == run(2).0, "1 and 2 threads differ");
    assert!(a == run(3).0, "1 and 3 threads differ");
    // One more step on three threads from a ledger set to zero: what it adds is the step's
    // powers (the pairs' by chunks of CONTACT_CHUNK, each chunk's terms subtracted in list
    // order from eight sums by list position mod 8, those added in order; then the walls' by
    // chunks, each in list order; the chunks' sums in order), times dt, as one serial pass
    // over the end-of-step state gives them, bit for bit; one sum in list order does not.
    let mut s = tangential_rolling_pile(3);
    s.ledger.tangential_damping = 0.0;
    s.ledger.rolling = 0.0;
    s.run(1).unwrap();
    let (p, pf, wf) = (
        &s.particles,
        &s.pipeline().pair_forces,
        &s.pipeline().wall_forces,
    );
    let chunk = grainfall::pipeline::CONTACT_CHUNK;
    assert!(
        pf.len() > 4 * chunk && wf.len() > chunk,
        "lists of several chunks"
    );
    let (mut sum, mut plain) = ([0.0; 2], [0.0; 2]);
    let mut lanes = [[0.0f64; 8]; 2];
    let mut add = |lane: usize, t: [f64; 2], last: bool| {
        for l in 0..2 {
            plain[l] -= t[l];
            lanes[l][lane] -= t[l];
            if last {
                sum[l] += lanes[l].iter().fold(0.0, |s, &x| s + x);
                lanes[l] = [0.0; 8];
            }
        }
    };
    for k in 0..pf.len() {
        let (i, j) = (s.contacts.pair_i[k] as usize, s.contacts.pair_j[k] as usize);
        let (f, [a, b], m) = (
            pf.tangential_damping(k),
            pf.tangential_damping_torques(k),
            pf.rolling_torque(k),
        );
        let td = f.dot(p.vel(i)) + a.dot(p.omega(i)) + (-f.dot(p.vel(j)) + b.dot(p.omega(j)));
        let last = (k + 1) % chunk == 0 || k + 1 == pf.len();
        add(k % 8, [td, m.dot(p.omega(i) - p.omega(j))], last);
    }
    for k in 0..wf.len() {
        let i = s.contacts.wall_p[k] as usize;
        let v = s.walls.walls[s.contacts.wall_w[k] as usize].velocity;
        let (f, [a, _], m) = (
            wf.tangential_damping(k),
            wf.tangential_damping_torques(k),
            wf.rolling_torque(k),
        );
        let td = f.dot(p.vel(i)) + a.dot(p.omega(i)) + -f.dot(v);
        let last = (k + 1) % chunk == 0 || k + 1 == wf.len();
        // A wall's chunk is summed in list order: one running sum.
        add(0, [td, m.dot(p.omega(i))], last);
    }
    println!(
        "one step: tangential dashpots {:.6e} W, rolling {:.6e} W (one sum in list order: {:.6e}, {:.6e})",
        sum[0], sum[1], plain[0], plain[1]
    );
    assert!(
        sum[0] > 0.0 && sum[1] > 0.0,
        "both must take power: {sum:?}"
    );
    assert_ne!(
        (sum[0].to_bits(), sum[1].to_bits()),
        (plain[0].to_bits(), plain[1].to_bits()),
        "the two orders give the same bits here"
    );
    let dt = s.params.dt;
    assert_eq!(
        [
            s.ledger.tangential_damping.to_bits(),
            s.ledger.rolling.to_bits()
        ],
        [(sum[0] * dt).to_bits(), (sum[1] * dt).to_bits()]
    );
}

/// The same state in a fresh engine (a round trip through the sample files' encoding: the
/// engine's scratch is not state).
fn fresh(s: &Simulation) -> Simulation {
    let mut f: Simulation = postcard::from_bytes(&postcard::to_stdvec(s).unwrap()).unwrap();
    f.set_threads(1).unwrap();
    f
}

/// Runs `a` 20 steps beside a fresh engine on a copy of its state: the same bits.
fn runs_as_a_fresh_engine(a: &mut Simulation) {
    let mut same = fresh(a);
    a.run(20).unwrap();
    same.run(20).unwrap();
    assert_eq!(
        bits(a),
        bits(&same),
        "a fresh engine should give the same bits"
    );
}

/// The engine keeps what it found of the spheres' radii and masses (alike or not) only between
/// the steps of one run: a radius changed by hand between two runs is seen by the next step,
/// as a fresh engine sees it.
#[test]
fn a_radius_changed_between_runs_is_seen_by_the_next_step() {
    let mut a = pile(1);
    runs_as_a_fresh_engine(&mut a);
    let r = a.particles.radius[0];
    a.set_radius(0, 0.97 * r).unwrap();
    let mut b = fresh(&a);
    a.run(20).unwrap();
    b.run(20).unwrap();
    assert_eq!(bits(&a), bits(&b));
}

/// With several materials the engine keeps each listed pair's property row from the list's
/// last change, but only between the steps of one run: a sphere's material changed by hand
/// between two runs is seen by the next step, as a fresh engine sees it.
#[test]
fn a_material_changed_between_runs_is_seen_by_the_next_step() {
    let mut a = pile(1);
    let steel = a.add_material(Material::paper_steel()).unwrap();
    for i in (0..a.particles.len()).step_by(2) {
        a.particles.material[i] = steel;
    }
    runs_as_a_fresh_engine(&mut a);
    // Sphere 1 touches others (the lattice is compressed): its pairs' rows change.
    assert_eq!(a.particles.material[1], 0);
    a.particles.material[1] = steel;
    let mut b = fresh(&a);
    a.run(20).unwrap();
    b.run(20).unwrap();
    assert_eq!(bits(&a), bits(&b));
}
