//! Every bad sweep file in tests/data/bad_sweeps fails with a message naming its field (the
//! first line of each file says which) and the file; none panics, in the library or through
//! `grainfall sweep`.

use crate::common;

use grainfall::io::sweep::SweepFile;
use std::process::Command;

#[test]
fn each_bad_sweep_names_its_field() {
    let out = std::env::temp_dir().join(format!("grainfall-bad-sweep-{}", std::process::id()));
    let mut n = 0;
    for (path, expect) in common::expected_failures("bad_sweeps") {
        let name = path.display().to_string();
        // The reader alone (a missing scenario file is only found when the sweep opens it).
        if let Err(e) = SweepFile::from_file(&path) {
            let e = e.to_string();
            assert!(
                e.contains(&expect) && e.contains(&name),
                "{name}: '{e}' lacks {expect}"
            );
        }
        let o = Command::new(env!("CARGO_BIN_EXE_grainfall"))
            .args(["sweep", path.to_str().unwrap(), "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        println!(
            "{}: {}",
            path.file_name().unwrap().to_string_lossy(),
            err.trim()
        );
        assert!(!o.status.success(), "{name}: exit 0");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(
            err.contains(&expect) && err.contains(&name),
            "{name}: '{err}' lacks {expect}"
        );
        let _ = std::fs::remove_dir_all(&out);
        n += 1;
    }
    assert!(n >= 10, "only {n} bad sweep files");
}

#[test]
fn the_shipped_sweeps_are_valid() {
    for f in ["scenarios/sweeps/quick.toml", "scenarios/sweeps/paper.toml"] {
        let sw = SweepFile::from_file(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(f))
            .unwrap();
        assert!(!sw.cases().is_empty());
    }
}
