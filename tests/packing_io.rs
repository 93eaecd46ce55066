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

/// A 3 x 3 x 2 stack of 4 mm aluminium spheres (ids 1..18), each 1 um above its lower
/// neighbour and 1 um apart sideways (no contacts), in a 24.006 mm wide box; values with all
/// 17 digits, in the columns `grainfall export` writes.
fn stack_csv() -> String {
    let mut s = String::from("id,x,y,z,radius,material,type,vx,vy,vz\n");
    let r = 0.004f64;
    let gap = 1e-6;
    let mut id = 1;
    for k in 0..2 {
        for j in 0..3 {
            for i in 0..3 {
                let c = |n: usize| gap + r + n as f64 * (2.0 * r + gap);
                let _ = writeln!(
                    s,
                    "{id},{:.16e},{:.16e},{:.16e},{:.16e},aluminium,1,{:.16e},{:.16e},{:.16e}",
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
    // to LAMMPS and back: the same spheres and ids, to the bit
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
    assert!(e.contains("imported 18 spheres (aluminium) from"), "{e}");
    assert!(e.contains("into a 24.1 x 24.1 x 50 mm prism"), "{e}");
    assert!(!e.contains("00000"), "{e}");
}

const SCENARIO: &str = "name = \"typed\"

[[materials]]
name = \"glass\"
youngs_modulus_pa = 6.3e10
poisson = 0.22
density_kg_m3 = 2.5e6
friction = 0.35

[[materials]]
name = \"steel\"
preset = \"steel\"

[container]
wall = \"steel\"
";

/// Three 4 mm spheres with ids 7, 3, 12 and types 1, 2, 1, one above the other but not in id
/// order (so that the neighbour build's Morton sort reorders their slots).
fn typed_csv() -> String {
    let mut s = String::from("id,type,x,y,z,radius\n");
    for (id, t, z) in [(7, 1, 0.030), (3, 2, 0.004 + 1e-7 / 3.0), (12, 1, 0.017)] {
        let _ = writeln!(
            s,
            "{id},{t},{:.16e},{:.16e},{:.16e},{:.16e}",
            0.015 + 1e-9 / 7.0,
            0.015,
            z,
            0.004
        );
    }
    s
}

#[test]
fn types_become_named_materials_and_ids_survive_export_import_and_steps() {
    use grainfall::io::sample::Sample;
    let d = dir("typed");
    std::fs::write(d.join("in.csv"), typed_csv()).unwrap();
    std::fs::write(d.join("s.toml"), SCENARIO).unwrap();
    let import = |file: &str, fmt: &str, out: &str| {
        ok(&[
            "import",
            &p(&d, file),
            "--format",
            fmt,
            "--material",
            "1=glass,2=steel",
            "--scenario",
            &p(&d, "s.toml"),
            "--container-mm",
            "30,30,40",
            "--out",
            &p(&d, out),
        ])
    };
    import("in.csv", "csv", "a.sample");
    let s = Sample::load(&d.join("a.sample")).unwrap();
    let names: Vec<&str> = s.sim.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["glass", "steel"]);
    assert_eq!(s.scenario.particles.types, ["glass", "steel"]);
    let ps = &s.sim.particles;
    // The import's force evaluation sorted the slots by height: ids 3, 12, 7.
    assert_eq!(
        ps.id,
        [0, 2, 1],
        "slots not reordered: the test would not test"
    );
    let by_slot: Vec<(i64, &str)> = (0..3)
        .map(|k| (ps.file_id(k), names[ps.material[k] as usize]))
        .collect();
    assert_eq!(by_slot, [(3, "steel"), (12, "glass"), (7, "glass")]);
    // The density is each sphere's own material's.
    let rho = |k: usize| ps.mass[k] / (4.0 / 3.0 * std::f64::consts::PI * 0.004f64.powi(3));
    assert!((rho(0) / s.sim.materials[1].density - 1.0).abs() < 1e-12);
    assert!((rho(1) / 2.5e6 - 1.0).abs() < 1e-12);

    // Export: ids, materials, types and the file's digits; import again: the same bytes.
    ok(&[
        "export",
        &p(&d, "a.sample"),
        "--format",
        "csv",
        "--out",
        &p(&d, "a.csv"),
    ]);
    let a = std::fs::read_to_string(d.join("a.csv")).unwrap();
    let lines: Vec<&str> = a.lines().collect();
    assert_eq!(lines[0], "id,x,y,z,radius,material,type,vx,vy,vz");
    let input = typed_csv();
    for (row, id, material, t) in [
        (1, "3", "steel", "2"),
        (2, "7", "glass", "1"),
        (3, "12", "glass", "1"),
    ] {
        let f: Vec<&str> = lines[row].split(',').collect();
        assert_eq!((f[0], f[5], f[6]), (id, material, t), "{a}");
        let src = input
            .lines()
            .find(|l| l.starts_with(&format!("{id},")))
            .unwrap();
        let g: Vec<&str> = src.split(',').collect();
        assert_eq!(
            f[1..5],
            g[2..6],
            "positions and radius of sphere {id} changed"
        );
    }
    import("a.csv", "csv", "b.sample");
    ok(&[
        "export",
        &p(&d, "b.sample"),
        "--format",
        "csv",
        "--out",
        &p(&d, "b.csv"),
    ]);
    assert_eq!(std::fs::read_to_string(d.join("b.csv")).unwrap(), a);
    // Through LAMMPS: the types, named in a comment, and the same ids and bits.
    ok(&[
        "export",
        &p(&d, "a.sample"),
        "--format",
        "lammps-data",
        "--out",
        &p(&d, "a.data"),
    ]);
    let data = std::fs::read_to_string(d.join("a.data")).unwrap();
    assert!(
        data.contains("# atom types (grainfall materials): 1 glass, 2 steel\n"),
        "{data}"
    );
    assert!(
        data.contains("\n2 atom types\n") && data.contains("\n7 1 "),
        "{data}"
    );
    import("a.data", "lammps-data", "c.sample");
    ok(&[
        "export",
        &p(&d, "c.sample"),
        "--format",
        "csv",
        "--out",
        &p(&d, "c.csv"),
    ]);
    assert_eq!(std::fs::read_to_string(d.join("c.csv")).unwrap(), a);

    // The ids follow the spheres through steps (slots reorder at each neighbour build) and a
    // sample file's bytes.
    let mut sim = s.sim;
    let id_of = |sim: &grainfall::Simulation| {
        let p = &sim.particles;
        let mut v = vec![0; p.len()];
        for k in 0..p.len() {
            v[p.id[k] as usize] = p.file_id(k);
        }
        v
    };
    sim.run(20_000).unwrap();
    assert_eq!(id_of(&sim), [3, 7, 12]);
    let again = Sample::from_bytes(
        &Sample::load(&d.join("a.sample"))
            .unwrap()
            .to_bytes()
            .unwrap(),
        "x",
    )
    .unwrap();
    assert_eq!(again.sim.particles.file_ids, [3, 12, 7]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_type_maps_name_the_file_and_the_field() {
    let d = dir("badmap");
    std::fs::write(d.join("in.csv"), typed_csv()).unwrap();
    std::fs::write(d.join("s.toml"), SCENARIO).unwrap();
    let import = |file: &str, map: &str| {
        fails(&[
            "import",
            &p(&d, file),
            "--format",
            "csv",
            "--material",
            map,
            "--scenario",
            &p(&d, "s.toml"),
            "--container-mm",
            "30,30,40",
            "--out",
            &p(&d, "x.sample"),
        ])
    };
    let e = import("in.csv", "1=glass");
    assert!(
        e.contains("in.csv: line 3: column 2 (type): type 2 has no material in --material 1=glass (allowed types: 1)"),
        "{e}"
    );
    let e = import("in.csv", "1=glass,2=stone");
    assert!(
        e.contains("unknown material 'stone'")
            && e.contains("s.toml")
            && e.contains("(allowed: glass, steel, aluminium)"),
        "{e}"
    );
    let e = import("in.csv", "1=glass,two=steel");
    assert!(e.contains("'two=steel' has no integer type"), "{e}");
    let untyped: String = typed_csv()
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{},{}\n", f[0], f[2..].join(","))
        })
        .collect();
    std::fs::write(d.join("untyped.csv"), untyped).unwrap();
    let e = import("untyped.csv", "1=glass,2=steel");
    assert!(e.contains("untyped.csv: the file has no types"), "{e}");
    // An exported file names each sphere's material: a map that contradicts it is refused.
    let exported = "id,x,y,z,radius,material,type\n3,0.015,0.015,0.004,0.004,steel,2\n";
    std::fs::write(d.join("e.csv"), exported).unwrap();
    let e = import("e.csv", "1=steel,2=glass");
    assert!(
        e.contains("e.csv: line 2: column 6 (material): 'steel', but --material 1=steel,2=glass makes type 2 glass"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
