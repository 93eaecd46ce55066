//! `grainfall bench`'s pile settled by the gravity ramp (the way piles from 20000 spheres are
//! made): a small one must come out settled at the study's gravity, stay so while timed, and
//! be the same pile when loaded from the cache; bad settings are reported before any settling.

use std::process::Command;

fn bench(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .arg("bench")
        .args(args)
        .output()
        .expect("run grainfall bench");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// A fresh folder for a test's cache (removed by the test when it passes).
fn cache_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("grainfall-bench-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn json(stdout: &str) -> serde_json::Value {
    serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {stdout}"))
}

#[test]
fn bad_settle_and_case_are_reported_before_settling() {
    let dir = cache_dir("bad");
    let cache = dir.to_str().unwrap();
    for (args, words) in [
        (
            &["--settle", "quick", "--cache", cache][..],
            &["--settle quick", "auto, lattice, ramp"][..],
        ),
        (
            &["--case", "heap", "--cache", cache][..],
            &["--case heap", "pile, fall, lattice"][..],
        ),
    ] {
        let (code, _, err) = bench(args);
        assert_ne!(code, 0, "{args:?} exited 0");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        for w in words {
            assert!(
                err.contains(w),
                "{args:?}: message does not name {w:?}: {err}"
            );
        }
        assert!(
            !err.contains("bench: settling"),
            "{args:?} settled first: {err}"
        );
    }
    assert!(!dir.exists(), "a pile was cached");
}

/// 600 spheres (a 38 mm prism, the 6000 pile's height) settled by the ramp, 500 timed steps.
/// Settled means what the lattice pile's settling asks (more than 3 sphere contacts per
/// sphere and an unbalanced force ratio below 0.02 at the study's gravity), and the timed run
/// with the paper's damping must keep it: no neighbour rebuild (nothing moved by a tenth of a
/// radius) and its contacts per sphere changed by less than the lattice pile of 6000 changes
/// in its first 300 timed steps (0.033). Piles that were not settled failed this on 6000
/// spheres: the ramp without the quench (0.05 contacts per sphere lost in 1000 steps, 7
/// rebuilds) and the quenched ramp in 3000 steps instead of 9000 (0.045 gained). The
/// cached pile must give the same timed state to the bit.
#[test]
fn ramp_pile_is_settled_stable_and_cached() {
    let dir = cache_dir("ramp");
    let cache = dir.to_str().unwrap();
    let args = [
        "--case",
        "pile",
        "--particles",
        "600",
        "--settle",
        "ramp",
        "--steps",
        "500",
        "--cache",
        cache,
        "--json",
    ];
    let (code, out, err) = bench(&args);
    assert_eq!(code, 0, "{err}");
    let first = json(&out);
    assert_eq!(first["settle"], "ramp");
    let steps = first["settle_steps"].as_u64().expect("settled in this run");
    // Collapse (a few thousand steps), the 9000-step ramp, at least one 1000-step hold.
    assert!((10_000..=60_000).contains(&steps), "settle steps {steps}");
    assert!(dir.join("pile-600-ramp.sample").exists());
    let c0 = first["contacts_per_particle_at_start"].as_f64().unwrap();
    let c1 = first["mean_contacts_per_particle"].as_f64().unwrap();
    let u0 = first["unbalanced_force_ratio_at_start"].as_f64().unwrap();
    // A random pile of frictional spheres (mu 0.18) has 4 to 5 sphere contacts per sphere in
    // the bulk; at 600 spheres a fifth of the contacts a sphere could have are walls.
    assert!(
        (3.5..5.5).contains(&c0),
        "contacts per sphere at the start {c0}"
    );
    assert!(u0 < 0.02, "unbalanced force ratio at the start {u0}");
    assert!(
        c1 > c0 - 0.05,
        "contacts per sphere fell from {c0} to {c1} in 500 steps"
    );
    assert_eq!(first["neighbor_rebuilds"], 0, "the settled pile moved");

    let (code, out, err) = bench(&args);
    assert_eq!(code, 0, "{err}");
    let second = json(&out);
    assert!(second["settle_steps"].is_null(), "not taken from the cache");
    assert_eq!(second["peak_memory_includes_setup"], false);
    assert_eq!(first["state_hash"], second["state_hash"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A loose packing of two sizes (diameter ratio 4: 360 spheres of 1.5 mm on a jittered
/// lattice, 4 of 6 mm above them, all at rest, in a 14 x 14 x 30 mm box) as `grainfall import`
/// reads it, imported into `dir`.
fn loose_bimodal_sample(dir: &std::path::Path) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let mut csv = String::from("id,x,y,z,radius\n");
    // A fixed linear congruential sequence: the same packing on every machine.
    let mut state: u64 = 12345;
    let mut jitter = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.4e-3
    };
    let mut id = 1;
    for k in 0..10 {
        for j in 0..6 {
            for i in 0..6 {
                let (x, y, z) = (
                    1.5e-3 + 2.2e-3 * i as f64 + jitter(),
                    1.5e-3 + 2.2e-3 * j as f64 + jitter(),
                    1.5e-3 + 2.2e-3 * k as f64 + jitter(),
                );
                csv += &format!("{id},{x:e},{y:e},{z:e},7.5e-4\n");
                id += 1;
            }
        }
    }
    for (x, y) in [
        (3.5e-3, 3.5e-3),
        (10.5e-3, 3.5e-3),
        (3.5e-3, 10.5e-3),
        (10.5e-3, 10.5e-3),
    ] {
        csv += &format!("{id},{x:e},{y:e},2.6e-2,3e-3\n");
        id += 1;
    }
    let path = dir.join("loose.csv");
    std::fs::write(&path, csv).unwrap();
    let sample = dir.join("loose.sample");
    let out = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(["import", path.to_str().unwrap(), "--format", "csv"])
        .args([
            "--container-mm",
            "14,14,30",
            "--out",
            sample.to_str().unwrap(),
        ])
        .output()
        .expect("run grainfall import");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    sample
}

/// `--settle ramp` with `--sample` settles a given (here: loose, two-size) packing into a pile
/// at the sample's own gravity before timing, as the ramp settles the built pile: the same
/// criteria hold (more than 3 sphere contacts per sphere, unbalanced force ratio below 0.02,
/// no neighbour rebuild in the timed steps), the settled sample is cached under the sample's
/// stem and state hash (`settled_sample` in the JSON) and gives the same timed state when
/// taken from there; the sample itself is left as it was. `--settle lattice` cannot settle a
/// sample and says so before anything runs.
#[test]
fn a_given_sample_is_settled_by_the_ramp_and_cached() {
    let dir = cache_dir("sample");
    let sample = loose_bimodal_sample(&dir.join("in"));
    let before = std::fs::read(&sample).unwrap();
    let cache = dir.join("cache");
    let args = [
        "--sample",
        sample.to_str().unwrap(),
        "--settle",
        "ramp",
        "--steps",
        "300",
        "--cache",
        cache.to_str().unwrap(),
        "--json",
    ];
    let (code, out, err) = bench(&args);
    assert_eq!(code, 0, "{err}");
    let first = json(&out);
    assert_eq!(first["settle"], "ramp");
    assert_eq!(first["particles"], 364);
    assert!(first["settle_steps"].as_u64().is_some(), "not settled here");
    let settled = first["settled_sample"].as_str().expect("settled_sample");
    assert!(
        settled.contains("loose-") && settled.ends_with("-ramp.sample"),
        "{settled}"
    );
    assert!(std::path::Path::new(settled).exists(), "{settled} missing");
    let c0 = first["contacts_per_particle_at_start"].as_f64().unwrap();
    let u0 = first["unbalanced_force_ratio_at_start"].as_f64().unwrap();
    assert!(c0 > 3.0, "contacts per sphere at the start {c0}");
    assert!(u0 < 0.02, "unbalanced force ratio at the start {u0}");
    assert_eq!(first["neighbor_rebuilds"], 0, "the settled pile moved");
    assert!(
        first["neighbor_size_classes"].as_u64().unwrap() >= 2,
        "{}",
        first["neighbor_size_classes"]
    );
    assert!(
        first["first_build_candidates_per_listed_pair"]
            .as_f64()
            .unwrap()
            >= 1.0
    );
    assert_eq!(
        std::fs::read(&sample).unwrap(),
        before,
        "the sample changed"
    );

    let (code, out, err) = bench(&args);
    assert_eq!(code, 0, "{err}");
    let second = json(&out);
    assert!(second["settle_steps"].is_null(), "not taken from the cache");
    assert_eq!(first["state_hash"], second["state_hash"]);
    // The cached pile timed as a plain --sample is the same run.
    let (code, out, err) = bench(&["--sample", settled, "--steps", "300", "--json"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(json(&out)["state_hash"], first["state_hash"]);

    let (code, _, err) = bench(&["--sample", sample.to_str().unwrap(), "--settle", "lattice"]);
    assert_ne!(code, 0);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("--settle lattice") && err.contains("ramp"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The options of a quick bench of `steps` steps: the 500-sphere lattice, built instantly, and
/// the JSON.
fn small_lattice(steps: &'static str) -> [&'static str; 7] {
    [
        "--case",
        "lattice",
        "--particles",
        "500",
        "--steps",
        steps,
        "--json",
    ]
}

/// `--segments` times the same steps in parts: the state is the one of an untimed run of
/// those steps (the same hash as one segment), each segment has its rate, and the best is
/// no smaller than the median; a count of 0 or above --steps is refused by name.
#[test]
fn segments_time_the_same_steps_in_parts() {
    let base = small_lattice("100");
    let run = |segments: &str| {
        let mut args = base.to_vec();
        args.extend(["--segments", segments]);
        let (code, out, err) = bench(&args);
        assert_eq!(code, 0, "--segments {segments}: {err}");
        json(&out)
    };
    let one = run("1");
    let seven = run("7");
    assert_eq!(one["state_hash"], seven["state_hash"]);
    assert_eq!(one["steps"], seven["steps"]);
    let rates = seven["segment_particle_steps_per_s"].as_array().unwrap();
    assert_eq!(rates.len(), 7);
    assert!(rates.iter().all(|r| r.as_f64().unwrap() > 0.0));
    let (best, median) = (
        seven["best_segment_particle_steps_per_s"].as_f64().unwrap(),
        seven["median_segment_particle_steps_per_s"]
            .as_f64()
            .unwrap(),
    );
    assert!(
        best >= median && median > 0.0,
        "best {best}, median {median}"
    );
    for bad in ["0", "101"] {
        let mut args = base.to_vec();
        args.extend(["--segments", bad]);
        let (code, _, err) = bench(&args);
        assert_ne!(code, 0, "--segments {bad} exited 0");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains(&format!("--segments {bad}")) && err.contains("1 to --steps, 100"),
            "--segments {bad}: {err}"
        );
    }
}

/// `--chunk-times` times every chunk of each timed step's pass without changing a bit: on one
/// thread and on two, each chunk of the list and of the spheres runs once a pass, the
/// threads' chunks per pass add up to the chunks there are, and the times are positive;
/// without the option the JSON has no times.
#[test]
fn chunk_times_count_every_chunk_once_a_pass() {
    for threads in ["1", "2"] {
        let run = |extra: &[&str]| {
            let mut args = vec![
                "--case",
                "lattice",
                "--particles",
                "2000",
                "--steps",
                "60",
                "--threads",
                threads,
                "--json",
            ];
            args.extend(extra);
            let (code, out, err) = bench(&args);
            assert_eq!(code, 0, "{args:?}: {err}");
            json(&out)
        };
        let plain = run(&[]);
        assert!(plain["chunk_times"].is_null());
        let timed = run(&["--chunk-times"]);
        assert_eq!(
            plain["state_hash"], timed["state_hash"],
            "{threads} threads"
        );
        // The lattice keeps its list through the 60 steps, so every pass has the same chunks.
        assert_eq!(timed["neighbor_rebuilds"], 0);
        let k = &timed["chunk_times"];
        assert_eq!(k["passes"], 60, "{threads} threads: {k}");
        assert!(k["pass_us"].as_f64().unwrap() > 0.0);
        let th = k["threads"].as_array().unwrap();
        assert_eq!(th.len().to_string(), threads);
        for (rows, per_pass) in [
            ("pair_chunks", "pair_chunks_per_pass"),
            ("sphere_chunks", "gather_chunks_per_pass"),
        ] {
            let rows = k[rows].as_array().unwrap();
            assert!(rows.len() > 1, "{rows:?}");
            for (c, r) in rows.iter().enumerate() {
                assert_eq!(r["runs"], 60, "{threads} threads, chunk {c}: {r}");
                assert!(r["us"].as_f64().unwrap() > 0.0, "{r}");
                assert!(r["most_by"].as_u64().unwrap() < th.len() as u64, "{r}");
            }
            let total: f64 = th.iter().map(|t| t[per_pass].as_f64().unwrap()).sum();
            assert!(
                (total - rows.len() as f64).abs() < 1e-9,
                "{threads} threads: {per_pass} add up to {total}, {} chunks",
                rows.len()
            );
        }
        assert!(th[0]["walls_us_per_pass"].as_f64().unwrap() > 0.0);
        assert_eq!(
            th[0]["outside_chunks_us_per_pass"].is_null(),
            threads == "1",
            "{th:?}"
        );
    }
}

/// `--alternate` runs every second segment with one setting changed: one trajectory, so the
/// state is that of a plain run of the same steps; the report pairs neighbouring segments
/// (their ratio, alternate over main, and the medians); a setting it does not know, or one
/// segment, is refused by name.
#[test]
fn alternate_changes_a_setting_in_every_second_segment() {
    let base = small_lattice("120");
    let run = |extra: &[&str]| {
        let mut args = base.to_vec();
        args.extend(extra);
        let (code, out, err) = bench(&args);
        assert_eq!(code, 0, "{extra:?}: {err}");
        json(&out)
    };
    let plain = run(&[]);
    assert!(plain["alternate"].is_null());
    for setting in [
        "pipeline=off",
        "simd=scalar",
        "record-ring=on",
        "list-hints=on",
    ] {
        let alt = run(&["--segments", "6", "--alternate", setting]);
        assert_eq!(plain["state_hash"], alt["state_hash"], "{setting}");
        let a = &alt["alternate"];
        assert_eq!(a["setting"], setting);
        let floats = |v: &serde_json::Value| -> Vec<f64> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|r| r.as_f64().unwrap())
                .collect()
        };
        let rates = floats(&alt["segment_particle_steps_per_s"]);
        let ratios = floats(&a["pair_ratios"]);
        assert_eq!(ratios.len(), 3, "{setting}");
        for (m, r) in ratios.iter().enumerate() {
            let want = rates[2 * m + 1] / rates[2 * m];
            assert!(
                (r - want).abs() <= 1e-12 * want,
                "{setting}: pair {m}: {r} against {want}"
            );
        }
        let mut sorted = ratios.clone();
        sorted.sort_by(f64::total_cmp);
        assert_eq!(
            a["median_pair_ratio"].as_f64().unwrap(),
            sorted[1],
            "{setting}"
        );
    }
    for (extra, want) in [
        (
            &["--segments", "4", "--alternate", "pipeline=maybe"][..],
            "--alternate pipeline=maybe",
        ),
        (
            &["--segments", "4", "--alternate", "simd=auto"][..],
            "--alternate simd=auto",
        ),
        (&["--alternate", "pipeline=off"][..], "--segments 2 or more"),
    ] {
        let mut args = base.to_vec();
        args.extend(extra);
        let (code, _, err) = bench(&args);
        assert_ne!(code, 0, "{extra:?} exited 0");
        assert!(
            !err.contains("panicked") && err.contains(want),
            "{extra:?}: {err}"
        );
    }
}

/// The JSON names the machine: figures from an AVX2-only machine and an AVX-512 one must never
/// be compared by mistake, so the flags are the process's own detection, consistent with the
/// instruction set the kernel chose.
#[test]
fn json_records_the_machine() {
    let (code, out, err) = bench(&[
        "--case",
        "lattice",
        "--particles",
        "200",
        "--steps",
        "10",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let j = json(&out);
    let flags = j["cpu_flags"].as_object().expect("cpu_flags object");
    for k in ["avx2", "avx512f", "fma"] {
        assert!(flags[k].is_boolean(), "cpu_flags.{k} = {}", flags[k]);
    }
    assert!(j["logical_cpus"].as_u64().unwrap() >= 1);
    // The architecture the binary was built for (x86_64, aarch64, ...).
    assert_eq!(j["arch"].as_str(), Some(std::env::consts::ARCH));
    // Which CPU, beyond a model name that clouds shorten: on Linux x86 /proc/cpuinfo and
    // sysfs give all of it.
    let id = j["cpu_id"].as_object().expect("cpu_id object");
    for k in [
        "vendor",
        "family",
        "model",
        "stepping",
        "microarchitecture",
        "l1d_kib",
        "l2_kib",
        "l3_kib",
    ] {
        assert!(id.contains_key(k), "cpu_id.{k} missing: {id:?}");
    }
    if cfg!(all(target_os = "linux", target_arch = "x86_64")) {
        assert!(
            id["family"].as_u64().is_some(),
            "cpu_id.family = {}",
            id["family"]
        );
        assert!(
            id["model"].as_u64().is_some(),
            "cpu_id.model = {}",
            id["model"]
        );
        let l2 = id["l2_kib"].as_u64().expect("cpu_id.l2_kib");
        assert!((64..=65536).contains(&l2), "cpu_id.l2_kib = {l2}");
    }
    match j["simd"].as_str().unwrap() {
        "avx512" => assert_eq!(flags["avx512f"], true),
        "avx2" => assert_eq!(flags["avx2"], true),
        _ => {}
    }
}

/// A reader that stops early (`grainfall bench | head -1`) ends the command quietly, as it
/// ends a Unix tool, instead of a panic printing to the closed pipe.
#[test]
fn a_closed_pipe_is_not_a_panic() {
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args([
            "bench",
            "--case",
            "lattice",
            "--particles",
            "200",
            "--steps",
            "10",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run grainfall bench");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait for grainfall bench");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
}
