//! Fuzzing the readers (bounded, for CI): the scenario reader on random bytes and on generated
//! TOML built from the scenario's own sections and keys with random values, and the sample and
//! checkpoint readers on random bytes, on valid files cut or mutated, and on mutated payloads
//! under a correct checksum (so the decoder and the state checks are reached). Nothing may
//! panic; every error must name the file. Set PROPTEST_CASES to fuzz longer.

use grainfall::io::checkpoint::{self, Checkpoint, OutputState};
use grainfall::io::sample::Sample;
use grainfall::io::scenario::Scenario;
use grainfall::protocol::prepare::start_prepare;
use grainfall::protocol::prepare::Preparation;
use grainfall::protocol::ResumePoint;
use proptest::prelude::*;
use std::sync::OnceLock;

const KEYS: &[(&str, &[&str])] = &[
    ("", &["name"]),
    (
        "material",
        &[
            "base",
            "shear_modulus_pa",
            "poisson",
            "density_kg_m3",
            "friction",
            "friction_preparation",
        ],
    ),
    (
        "particles",
        &[
            "count",
            "radius_mm",
            "radius_spread",
            "initial_radius_mm",
            "seed",
        ],
    ),
    ("container", &["width_mm", "depth_mm", "height_mm", "wall"]),
    (
        "physics",
        &[
            "gravity_m_s2",
            "dt_fraction",
            "skin_fraction",
            "damping",
            "beta",
            "beta_preparation",
            "damping_preparation",
            "mass_scaling",
            "threads",
        ],
    ),
    (
        "preparation",
        &[
            "ratio_target",
            "growth_steps",
            "top_wall_raised_mm",
            "top_stress_kpa",
            "press_speed_m_s",
            "check_every_steps",
            "min_steps_per_phase",
            "max_steps_per_phase",
        ],
    ),
    (
        "drop",
        &[
            "h0_mm",
            "ratio_target",
            "kinetic_fraction",
            "check_every_steps",
            "max_real_time_s",
        ],
    ),
    (
        "output",
        &["series_every_steps", "vtk_every_real_s", "plots"],
    ),
    ("checkpoint", &["every_wall_s", "every_steps"]),
    (
        "checks",
        &[
            "every_steps",
            "max_overlap_fraction",
            "max_energy_created_fraction",
            "max_dt_fraction",
        ],
    ),
    ("bogus", &["x"]),
];

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        (0u64..100_000).prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        (-1e3f64..1e3).prop_map(|v| format!("{v:?}")),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("true".to_string()),
        prop::sample::select(vec![
            "aluminium",
            "steel",
            "paper",
            "tsuji",
            "none",
            "same",
            "rigid",
            "é",
            ""
        ])
        .prop_map(|s| format!("\"{s}\"")),
        "[ -~]{0,12}".prop_map(|s| format!("\"{}\"", s.replace(['"', '\\'], ""))),
        "[ -~]{0,8}",
        Just("[1, 2]".to_string()),
        Just("{ a = 1 }".to_string()),
    ]
}

fn line() -> impl Strategy<Value = String> {
    (
        0..KEYS.len(),
        any::<prop::sample::Index>(),
        value(),
        0u8..10,
    )
        .prop_map(|(s, k, v, junk)| {
            let (section, keys) = KEYS[s];
            let key = k.get(keys);
            let head = if section.is_empty() {
                String::new()
            } else {
                format!("[{section}]\n")
            };
            match junk {
                0 => format!("{head}{key} = {v}\n{key} = {v}\n"),
                1 => format!("[{section}\n{key} = {v}\n"),
                2 => format!("{head}{key} {v}\n"),
                _ => format!("{head}{key} = {v}\n"),
            }
        })
}

fn files() -> &'static (Vec<u8>, Vec<u8>) {
    static F: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
    F.get_or_init(|| {
        let mut sc = Scenario::default();
        sc.particles.count = 30;
        sc.container.width_mm = 30.0;
        sc.container.depth_mm = 30.0;
        sc.container.height_mm = 30.0;
        sc.preparation.top_wall_raised_mm = 100.0;
        let (mut sim, state) = start_prepare(&sc.preparation_settings().unwrap()).unwrap();
        sim.run(200).unwrap();
        let cp = checkpoint::encode(
            "prepare",
            &sc,
            None,
            &OutputState::default(),
            ResumePoint::<Preparation> {
                sim: &sim,
                state: &state,
            },
        )
        .unwrap();
        let sample = Sample {
            program_version: "fuzz".into(),
            scenario: sc,
            preparation: serde_json::from_str(
                r#"{"phases":[],"top_stress_phase1_kpa":0,"top_stress_phase2_kpa":0,"floor_stress_kpa":0,"weight_stress_kpa":0,"packing_fraction":0,"height_mm":0,"prism_height_phase1_mm":0,"wall_clock_s":0}"#,
            )
            .unwrap(),
            sim,
        };
        (sample.to_bytes().unwrap(), cp)
    })
}

/// Offset of the payload in a framed file.
fn head(magic: &[u8]) -> usize {
    magic.len() + 20
}

/// Re-frames `payload` with a correct length and checksum.
fn reframe(file: &[u8], magic: &[u8], payload: &[u8]) -> Vec<u8> {
    let mut out = file[..magic.len() + 4].to_vec();
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&grainfall::io::sample::fnv1a(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

fn mutate(bytes: &[u8], edits: &[(prop::sample::Index, u8, u8)], from: usize) -> Vec<u8> {
    let mut v = bytes.to_vec();
    for (at, kind, b) in edits {
        if v.len() <= from {
            break;
        }
        let k = from + at.index(v.len() - from);
        match kind % 4 {
            0 => v[k] = *b,
            1 => v[k] ^= 1 << (b % 8),
            2 => v.insert(k, *b),
            _ => {
                v.remove(k);
            }
        }
    }
    v
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(1000)
    ))]

    #[test]
    fn the_scenario_reader_never_panics_on_bytes(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = Scenario::from_str_named(&text, "fuzz.toml") {
            prop_assert!(e.to_string().starts_with("fuzz.toml"));
        }
    }

    #[test]
    fn the_scenario_reader_never_panics_on_generated_toml(lines in prop::collection::vec(line(), 0..12)) {
        let text: String = lines.concat();
        match Scenario::from_str_named(&text, "gen.toml") {
            Ok(sc) => prop_assert!(sc.validate().is_ok()),
            Err(e) => prop_assert!(e.to_string().starts_with("gen.toml"), "{}", e),
        }
    }

    #[test]
    fn the_file_readers_never_panic_on_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400), magic in 0u8..3) {
        let mut b = match magic {
            0 => grainfall::io::sample::MAGIC.to_vec(),
            1 => checkpoint::MAGIC.to_vec(),
            _ => Vec::new(),
        };
        b.extend_from_slice(&bytes);
        prop_assert!(Sample::from_bytes(&b, "f").is_err());
        prop_assert!(Checkpoint::from_bytes(&b, "f").is_err());
    }

    #[test]
    fn the_file_readers_never_panic_on_mutated_files(
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), any::<u8>()), 1..6),
        cut in any::<prop::sample::Index>(),
    ) {
        let (sample, cp) = files();
        for (file, magic) in [(sample, grainfall::io::sample::MAGIC), (cp, checkpoint::MAGIC)] {
            let m = mutate(file, &edits, 0);
            let cut_file = &file[..cut.index(file.len())];
            let payload = mutate(&file[head(magic)..], &edits, 0);
            let reframed = reframe(file, magic, &payload);
            for bytes in [&m[..], cut_file, &reframed[..]] {
                // Either refused with the file's name, or accepted as a consistent state.
                match Sample::from_bytes(bytes, "f") {
                    Ok(s) => prop_assert!(s.sim.validate_state().is_ok()),
                    Err(e) => prop_assert!(e.to_string().starts_with("f: ")),
                }
                match Checkpoint::from_bytes(bytes, "f") {
                    Ok(c) => prop_assert!(c.sim.validate_state().is_ok()),
                    Err(e) => prop_assert!(e.to_string().starts_with("f: ")),
                }
            }
        }
    }
}

#[test]
fn the_unmutated_files_load() {
    let (sample, cp) = files();
    Sample::from_bytes(sample, "s").unwrap();
    Checkpoint::from_bytes(cp, "c").unwrap();
}
