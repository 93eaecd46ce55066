//! A run with a time step far too large (5 t_R) stops within a few hundred steps with a
//! message naming the step, the sphere and the cause with dt/t_R; no NaN reaches a file, and
//! its last checkpoint is good. A contact list past what the engine can index is an error, not
//! a panic.

use crate::common;
use grainfall::io::checkpoint::Checkpoint;
use std::process::Command;

const UNSTABLE: &str = r#"
name = "unstable"
[particles]
count = 150
initial_radius_mm = 3.5
[container]
width_mm = 45.0
depth_mm = 45.0
height_mm = 45.0
[physics]
dt_fraction = 5.0
[preparation]
growth_steps = 1000
[checks]
max_dt_fraction = 10.0
"#;

#[test]
fn a_time_step_of_five_rayleigh_times_stops_the_run() {
    let dir = std::env::temp_dir().join(format!("grainfall-unstable-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("unstable.toml");
    std::fs::write(&file, UNSTABLE).unwrap();
    let out = dir.join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    println!("{err}");
    assert!(!o.status.success());
    assert!(!err.contains("panicked"), "{err}");
    let step: u64 = err
        .split("unstable at step ")
        .nth(1)
        .and_then(|s| s.split(':').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no instability message: {err}"));
    assert!(step <= 300, "detected only at step {step}");
    assert!(err.contains("sphere"), "{err}");
    assert!(
        err.contains("t_R") && err.contains("time step is too large"),
        "{err}"
    );
    // No NaN in any file; the checkpoint left behind loads and holds a finite state.
    let mut files = 0;
    for sub in ["", "vtk"] {
        let Ok(rd) = std::fs::read_dir(out.join(sub)) else {
            continue;
        };
        for e in rd {
            let p = e.unwrap().path();
            if !p.is_file() {
                continue;
            }
            files += 1;
            let bytes = std::fs::read(&p).unwrap();
            if p.ends_with("checkpoint.bin") {
                let cp = Checkpoint::from_bytes(&bytes, "checkpoint").unwrap();
                assert!(cp.sim.steps <= step);
            } else {
                let text = String::from_utf8_lossy(&bytes).to_lowercase();
                assert!(!text.contains("nan"), "{} holds a NaN", p.display());
            }
        }
    }
    assert!(files >= 1, "no checkpoint kept");
    assert!(err.contains("last good checkpoint"), "{err}");
}

/// A contact list longer than the engine can index (`pipeline::MAX_PAIRS`, some 100 GB of
/// spheres; lowered here with `set_pair_limit`) stops the step with an error naming the count
/// and the limit, from `run`, `run_until`, `run_with` and `refresh_forces` alike; it never
/// panics, and a limit the list fits leaves the run's bits as they were.
#[test]
fn a_contact_list_past_the_pair_limit_is_an_error_not_a_panic() {
    use grainfall::contact::ContactModel;
    use grainfall::material::Material;
    use grainfall::math::Vec3;
    use grainfall::particles::ParticleSet;
    use grainfall::Simulation;
    let fresh = || {
        let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81));
        let m = Material::new("soft", 5e7, 0.3, 2500.0, 0.3).unwrap();
        let mat = sim.add_material(m).unwrap();
        // Spheres 2 mm in radius side by side on a lattice, so that every neighbour is listed.
        let (w, r) = (0.03, 0.002);
        sim.walls.add_box(Vec3::ZERO, Vec3::new(w, w, 0.2)).unwrap();
        grainfall::protocol::pile::LatticeFill {
            count: 300,
            radius: r,
            spread: 0.0,
            lo: Vec3::new(0.0, 0.0, 0.005),
            hi_xy: (w, w),
            spacing: 1.0,
            velocity: 0.05,
            seed: 7,
        }
        .apply(&mut sim, mat)
        .unwrap();
        sim.set_dt_fraction(0.2).unwrap();
        sim
    };
    // The list this scene builds at its first step.
    let mut reference = fresh();
    reference.run(20).unwrap();
    let listed = reference.contacts.pair_i.len();
    assert!(listed > 10, "only {listed} pairs listed");
    // A limit the list fits within changes nothing.
    let mut fits = fresh();
    fits.set_pair_limit(listed + 100);
    fits.run(20).unwrap();
    let of: [common::Of; 2] = [ParticleSet::pos, ParticleSet::vel];
    assert_eq!(
        common::sphere_bits(&fits, &of),
        common::sphere_bits(&reference, &of)
    );
    let limit = listed / 2;
    let check = |r: grainfall::Result<()>, call: &str| {
        let e = r.expect_err(call).to_string();
        assert!(
            e.contains("sphere–sphere pairs in the contact list")
                && e.contains(&format!("at most {limit}"))
                && e.contains("skin"),
            "{call}: {e}"
        );
    };
    let mut sim = fresh();
    sim.set_pair_limit(limit);
    check(sim.run(20), "run");
    let mut sim = fresh();
    sim.set_pair_limit(limit);
    check(sim.run_until(20, |_, _| false).map(|_| ()), "run_until");
    let mut sim = fresh();
    sim.set_pair_limit(limit);
    check(sim.run_with(20, |_| {}), "run_with");
    let mut sim = fresh();
    sim.set_pair_limit(limit);
    check(sim.refresh_forces(), "refresh_forces");
    // The engine's own limit is what its u32 index can hold.
    let max = grainfall::pipeline::MAX_PAIRS;
    assert!(16 * max < u32::MAX as usize && 16 * (max + 1) >= u32::MAX as usize);
}
