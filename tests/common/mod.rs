//! Helpers shared by the integration tests.
// Each test crate uses some of these.
#![allow(dead_code)]

use grainfall::particles::ParticleSet;
use grainfall::{Simulation, Vec3};
use std::path::PathBuf;

/// A per-sphere vector of the state (`ParticleSet::pos`, `vel`, `omega`, `force`, `torque`).
pub type Of = fn(&ParticleSet, usize) -> Vec3;

/// The bits of the vectors `of` of every sphere, sphere by sphere, for comparing states to
/// the bit.
pub fn sphere_bits(s: &Simulation, of: &[Of]) -> Vec<u64> {
    let p = &s.particles;
    let mut v = Vec::new();
    for i in 0..p.len() {
        for f in of {
            let x = f(p, i);
            v.extend([x.x.to_bits(), x.y.to_bits(), x.z.to_bits()]);
        }
    }
    v
}

/// The bits of the tangential contact history: the spring `xi` and, `with_k_t`, its stiffness,
/// of sphere pairs and, `with_walls`, of sphere-wall contacts.
pub fn history_bits(s: &Simulation, with_walls: bool, with_k_t: bool) -> Vec<u64> {
    let mut columns = vec![&s.contacts.pair_hist];
    if with_walls {
        columns.push(&s.contacts.wall_hist);
    }
    let mut v = Vec::new();
    for h in columns.into_iter().flat_map(|c| c.iter()) {
        v.extend([h.xi.x.to_bits(), h.xi.y.to_bits(), h.xi.z.to_bits()]);
        if with_k_t {
            v.push(h.k_t.to_bits());
        }
        // An SDS rolling spring's displacement (zero without one).
        v.extend([h.roll.x.to_bits(), h.roll.y.to_bits(), h.roll.z.to_bits()]);
    }
    v
}

/// The files of `tests/data/<dir>` with what each one's error must name, from its first line
/// (`# expect: FIELD`), in file-name order.
pub fn expected_failures(dir: &str) -> Vec<(PathBuf, String)> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let text = std::fs::read_to_string(&path).unwrap();
            let expect = text
                .lines()
                .next()
                .unwrap_or_default()
                .trim_start_matches("# expect:")
                .trim()
                .to_string();
            (path, expect)
        })
        .collect()
}

/// Runs the `grainfall` binary of this build with `args`: whether it succeeded, and its
/// standard output followed by its standard error.
pub fn grainfall(args: &[&str]) -> (bool, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(args)
        .output()
        .expect("grainfall runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}
