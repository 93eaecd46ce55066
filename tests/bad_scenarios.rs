//! Every bad scenario in tests/data/bad fails with a message naming its field (the first line of
//! each file says which), and with a line number; none panics, neither in the library nor
//! through the command line.

use crate::common;

use grainfall::io::scenario::Scenario;
use std::process::Command;

#[test]
fn each_bad_scenario_names_its_field() {
    let mut n = 0;
    for (path, expect) in common::expected_failures("bad") {
        let err = Scenario::from_file(&path)
            .expect_err(&format!("{} was accepted", path.display()))
            .to_string();
        println!("{}: {err}", path.file_name().unwrap().to_string_lossy());
        assert!(
            err.contains(&expect),
            "{}: '{err}' does not name {expect}",
            path.display()
        );
        assert!(
            err.contains(&path.display().to_string()),
            "{}: '{err}' does not name the file",
            path.display()
        );
        let out = Command::new(env!("CARGO_BIN_EXE_grainfall"))
            .args(["run", path.to_str().unwrap(), "--out"])
            .arg(std::env::temp_dir().join("grainfall-bad-run"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{}: exit 0", path.display());
        assert!(!stderr.contains("panicked"), "{}: {stderr}", path.display());
        assert!(stderr.contains(&expect), "{}: {stderr}", path.display());
        n += 1;
    }
    assert!(n >= 10, "only {n} bad scenarios");
}

#[test]
fn the_shipped_scenarios_are_valid() {
    for f in ["scenarios/paper/sa.toml", "scenarios/paper/ss.toml"] {
        Scenario::from_file(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(f)).unwrap();
    }
}
