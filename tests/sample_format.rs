//! Sample files across layout versions: a version-1 file (written by grainfall before the
//! contact options existed: `tests/data/format_v1_tiny.sample`, the `tests/data/tiny.toml`
//! sample as that version prepared it) reads with the paper's law for every new option and drops
//! to the very state that version's drop reached; a version-2 file keeps the options and the
//! SDS rolling displacements bit for bit.

use grainfall::contact::{RollingModel, TangentialDamping, TangentialModel};
use grainfall::io::sample::Sample;
use std::path::PathBuf;
use std::process::Command;

fn v1() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/format_v1_tiny.sample")
}

#[test]
fn a_version_one_sample_reads_with_the_papers_law_and_drops_as_it_did() {
    let s = Sample::load(&v1()).unwrap();
    let model = s.sim.params.model;
    assert_eq!(model.tangential, TangentialModel::default());
    assert_eq!(model.tangential_damping, TangentialDamping::None);
    assert_eq!(model.rolling, RollingModel::None);
    assert_eq!(s.scenario.physics.tangential, "mindlin");
    assert_eq!(s.scenario.physics.x_gammat, 1.0);
    assert!(!s.sim.contacts.pair_hist.has_roll());
    // The drop of this sample by the version that wrote it ended in state 3d3b30ac9427850d
    // (h_f 37.635 mm, 258500 steps): the paper's law has kept its bits since.
    let out = std::env::temp_dir().join(format!("grainfall-v1-drop-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(["drop", "--threads", "1", "--sample"])
        .arg(v1())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["state_hash"], "3d3b30ac9427850d", "{summary}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_version_two_sample_keeps_the_contact_options_and_rolling_histories() {
    let mut s = Sample::load(&v1()).unwrap();
    let sim = &mut s.sim;
    sim.params.model.tangential = TangentialModel::from_name("mindlin_rescale/force").unwrap();
    sim.params.model.tangential_damping = TangentialDamping::Tsuji(Some(0.1));
    sim.params.model.rolling = RollingModel::Sds {
        k_roll: 5e4,
        gamma_roll: 0.01,
    };
    sim.materials[0].rolling_friction = 0.1;
    sim.invalidate();
    sim.run(200).unwrap();
    assert!(sim.contacts.pair_hist.has_roll());
    let live = sim
        .contacts
        .pair_hist
        .iter()
        .filter(|h| h.roll != grainfall::Vec3::ZERO)
        .count();
    assert!(
        live > 10,
        "{live} live rolling displacements: nothing to keep"
    );
    let back = Sample::from_bytes(&s.to_bytes().unwrap(), "round trip").unwrap();
    assert_eq!(back.sim.params.model, s.sim.params.model);
    assert_eq!(back.sim.materials, s.sim.materials);
    assert!(back.sim.contacts.pair_hist == s.sim.contacts.pair_hist);
    assert!(back.sim.contacts.wall_hist == s.sim.contacts.wall_hist);
    assert_eq!(
        back.sim.ledger.tangential_damping.to_bits(),
        s.sim.ledger.tangential_damping.to_bits()
    );
}
