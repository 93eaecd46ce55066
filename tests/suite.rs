//! Every integration test in one binary: `cargo test --release` builds and links it once and
//! runs all of the files' tests side by side on every core, which 44 binaries run one after
//! another cannot. Each file of `tests/` stays one behaviour, a module here; one file's tests:
//! `cargo test --release --test suite hertz_impact::`.

mod common;

mod adaptive_dt;
mod bad_input;
mod bad_samples;
mod bad_scenarios;
mod bad_sweeps;
mod bench_pile;
mod calibration;
mod calibration_coverage;
mod calibration_posterior;
mod calibration_posterior_cli;
mod checkpoint_resume;
mod chung_ooi;
mod contact_keywords;
mod contact_models;
mod docs_links;
mod drop_workflow;
mod energy_balance;
mod figures_svg;
mod fuzz_readers;
mod hertz_impact;
mod instability;
mod lammps_crosscode;
mod lammps_crosscode_contact;
mod local_damping;
mod mass_scaling;
mod materials;
mod neighbor_list;
mod packing_io;
mod rebuild_criterion;
mod render;
mod restitution_beta;
mod sample_format;
mod scenario_cli;
mod settle_ramp;
mod simd_paths;
mod sliding_to_rolling;
mod static_column;
mod sweep_concurrency;
mod sweep_estimate;
mod sweep_mixture;
mod sweep_replicates;
mod sweep_workflow;
mod thread_independence;

/// With `autotests = false` a file of `tests/` that is not a module here would never run: every
/// one must be.
#[test]
fn every_file_of_tests_is_a_module_of_the_suite() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let suite = std::fs::read_to_string(dir.join("suite.rs")).unwrap();
    let mut missing = Vec::new();
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        if let Some(stem) = name.strip_suffix(".rs") {
            if stem != "suite" && !suite.lines().any(|l| l == format!("mod {stem};")) {
                missing.push(name);
            }
        }
    }
    assert!(missing.is_empty(), "not in tests/suite.rs: {missing:?}");
}
