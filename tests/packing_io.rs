//! `grainfall import` / `export` on the command line: a CSV packing becomes a sample that
//! exports back to the same bytes, goes to LAMMPS and back unchanged, and drops like a
//! prepared sample; bad files and bad packings are refused naming line, column or ids.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainfall-packing-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn grainfall(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) {
    let o = grainfall(args);
    assert!(
        o.status.success(),
        "grainfall {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn fails(args: &[&str]) -> String {
    let o = grainfall(args);
    assert_eq!(o.status.code(), Some(1), "grainfall {args:?} should fail");
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!e.contains("panicked"), "{e}");
    e
}

/// A 3 x 3 x 2 stack of 4 mm spheres, each 1 um above its lower neighbour and 1 um apart
/// sideways (no contacts), in a 24.006 mm wide box; values with all 17 digits.
fn stack_csv() -> String {
    let mut s = String::from("id,x,y,z,radius,vx,vy,vz\n");
    let r = 0.004f64;
    let gap = 1e-6;
    let mut id = 0;
    for k in 0..2 {
        for j in 0..3 {
            for i in 0..3 {
                let c = |n: usize| gap + r + n as f64 * (2.0 * r + gap);
                let _ = writeln!(
                    s,
                    "{id},{:.16e},{:.16e},{:.16e},{:.16e},{:.16e},{:.16e},{:.16e}",
                    c(i),
                    c(j),
                    c(k),
                    r,
                    0.0,
                    0.0,
                    -1e-4 / 3.0
                );
                id += 1;
            }
        }
    }
    s
}

fn p(d: &Path, f: &str) -> String {
    d.join(f).display().to_string()
}

#[test]
fn csv_and_lammps_round_trips_are_exact_and_the_sample_drops() {
    let d = dir("round");
    std::fs::write(d.join("in.csv"), stack_csv()).unwrap();
    ok(&[
        "import",
        &p(&d, "in.csv"),
        "--format",
        "csv",
        "--material",
        "aluminium",
        "--container-mm",
        "24.006,24.006,30",
        "--scenario",
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tiny.toml"),
        "--out",
        &p(&d, "s.sample"),
    ]);
    ok(&[
        "export",
        &p(&d, "s.sample"),
        "--format",
        "csv",
        "--out",
        &p(&d, "out.csv"),
    ]);
    assert_eq!(
        std::fs::read_to_string(d.join("out.csv")).unwrap(),
        stack_csv()
    );
    // to LAMMPS and back: the same spheres, to the bit
    ok(&[
        "export",
        &p(&d, "s.sample"),
        "--format",
        "lammps-data",
        "--out",
        &p(&d, "s.data"),
    ]);
    ok(&[
        "import",
        &p(&d, "s.data"),
        "--format",
        "lammps-data",
        "--scenario",
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tiny.toml"),
        "--out",
        &p(&d, "l.sample"),
    ]);
    ok(&[
        "export",
        &p(&d, "l.sample"),
        "--format",
        "csv",
        "--out",
        &p(&d, "l.csv"),
    ]);
    assert_eq!(
        std::fs::read_to_string(d.join("l.csv")).unwrap(),
        stack_csv()
    );
    // the imported sample drops like a prepared one
    ok(&[
        "drop",
        "--sample",
        &p(&d, "s.sample"),
        "--h0-mm",
        "10",
        "--out",
        &p(&d, "drop"),
    ]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("drop/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["particles"], 18);
    // The lowest layer falls 10 mm plus its 1 um gap: free fall sqrt(2 h / 9.81) in real time
    // (the study's mass scaling keeps real-equivalent times), to a step.
    let t = summary["first_floor_contact_real_s"].as_f64().unwrap();
    let t_free = (2.0 * 0.010001f64 / 9.81).sqrt();
    assert!(
        (t / t_free - 1.0).abs() < 0.01,
        "first contact {t} s vs {t_free} s"
    );
    // two layers of 8 mm spheres stacked: h_f between one and two layers' height
    let h = summary["h_f_mm"].as_f64().unwrap();
    assert!(h > 8.0 && h <= 16.01, "h_f {h} mm");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_files_and_packings_are_refused_by_line_column_or_id() {
    let d = dir("bad");
    let import = |file: &str, fmt: &str, extra: &[&str]| {
        let mut a = vec!["import", file, "--format", fmt, "--out"];
        let out = p(&d, "x.sample");
        a.push(&out);
        a.extend_from_slice(extra);
        fails(&a)
    };
    std::fs::write(
        d.join("a.csv"),
        "id,x,y,z,radius\n0,0.01,0.01,0.01,0.004\n1,0.02,0.0x1,0.01,0.004\n",
    )
    .unwrap();
    let e = import(&p(&d, "a.csv"), "csv", &[]);
    assert!(e.contains("a.csv: line 3: column 3 (y): '0.0x1'"), "{e}");
    std::fs::write(
        d.join("b.csv"),
        "id,x,y,z,radius\n5,0.01,0.01,0.01,0.004\n6,0.017,0.01,0.01,0.004\n7,0.03,0.01,0.01,0.004\n",
    )
    .unwrap();
    let e = import(&p(&d, "b.csv"), "csv", &[]);
    assert!(e.contains("5 and 6 (0.250 R)"), "{e}");
    let e = import(&p(&d, "b.csv"), "csv", &["--container-mm", "30,30,30"]);
    assert!(
        e.contains("outside the container") && e.contains("ids 7"),
        "{e}"
    );
    let e = import(&p(&d, "b.csv"), "xyz", &[]);
    assert!(
        e.contains("format = xyz") && e.contains("csv, lammps-data or lammps-dump"),
        "{e}"
    );
    let e = import(&p(&d, "missing.csv"), "csv", &[]);
    assert!(e.contains("missing.csv: cannot read"), "{e}");
    let e = fails(&[
        "export",
        &p(&d, "missing.sample"),
        "--format",
        "csv",
        "--out",
        &p(&d, "o"),
    ]);
    assert!(e.contains("missing.sample"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_import_message_reads_in_millimetres_at_a_sensible_precision() {
    // 24.1 mm becomes 0.0241 m inside and 24.100000000000005 mm again on the way out: the
    // message rounds to the micrometre and drops trailing zeros.
    let d = dir("message");
    std::fs::write(d.join("in.csv"), stack_csv()).unwrap();
    let o = grainfall(&[
        "import",
        &p(&d, "in.csv"),
        "--format",
        "csv",
        "--container-mm",
        "24.1,24.1,50",
        "--scenario",
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tiny.toml"),
        "--out",
        &p(&d, "s.sample"),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("imported 18 spheres from"), "{e}");
    assert!(e.contains("into a 24.1 x 24.1 x 50 mm prism"), "{e}");
    assert!(!e.contains("00000"), "{e}");
}
