//! Bad materials and bad `impact` arguments give an error message naming the problem and a
//! non-zero exit status, never a panic.

use std::process::Command;

fn run(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(args)
        .output()
        .expect("run grainfall");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    (out.status.code().unwrap_or(-1), stderr)
}

#[test]
fn bad_impact_arguments_are_reported_not_panicked() {
    let cases: &[(&[&str], &str)] = &[
        (&["impact", "--material", "unobtainium"], "material"),
        (&["impact", "--poisson", "0.7"], "poisson"),
        (&["impact", "--poisson", "-1.5"], "poisson"),
        (&["impact", "--shear-modulus-pa", "-5"], "shear_modulus"),
        (&["impact", "--density", "0"], "density"),
        (&["impact", "--speed", "-1"], "speed"),
        (&["impact", "--speed", "0"], "speed"),
        (&["impact", "--speed", "abc"], "speed"),
        (&["impact", "--speed", "NaN"], "speed"),
        (&["impact", "--beta", "-0.1"], "beta"),
        (&["impact", "--beta", "2"], "beta"),
        (&["impact", "--damping", "magic"], "damping"),
        (&["impact", "--target", "cube"], "target"),
        (&["impact", "--wall", "jelly"], "wall"),
        (&["impact", "--radius-mm", "0"], "radius"),
        (&["impact", "--dt-s", "-1"], "dt"),
        (&["impact", "--bogus-flag"], "bogus"),
        (&["frobnicate"], "frobnicate"),
    ];
    for (args, word) in cases {
        let (code, err) = run(args);
        assert_ne!(code, 0, "{args:?} exited 0");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
        assert!(
            err.contains(word),
            "{args:?}: message does not name '{word}': {err}"
        );
    }
}

#[test]
fn good_impact_prints_json() {
    let out = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args([
            "impact",
            "--material",
            "steel",
            "--target",
            "plate",
            "--speed",
            "0.1",
            "--beta",
            "0",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "restitution",
        "contact_time_s",
        "max_overlap_m",
        "max_force_n",
        "dt_s",
        "steps",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert!((v["restitution"].as_f64().unwrap() - 1.0).abs() < 1e-3);
}

#[test]
fn drop_and_demo_options_name_the_option_and_what_is_allowed() {
    let cases: &[(&[&str], &[&str])] = &[
        (
            &[
                "drop",
                "--sample",
                "none.sample",
                "--damping",
                "foo",
                "--out",
                "none",
            ],
            &["--damping", "paper-no-rotation", "tsuji-particle-mass"],
        ),
        (
            &["demo", "--particles", "-5", "--out", "none"],
            &["--particles", "at least 1"],
        ),
        (
            &["demo", "--threads", "-2", "--out", "none"],
            &["--threads", "automatic"],
        ),
    ];
    for (args, words) in cases {
        let (code, err) = run(args);
        assert_ne!(code, 0, "{args:?} exited 0");
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
        for w in *words {
            assert!(
                err.contains(w),
                "{args:?}: message does not name '{w}': {err}"
            );
        }
    }
    // `drop --help` lists every damping model with what it is.
    let out = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(["drop", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    for m in [
        "paper",
        "paper-no-rotation",
        "tsuji",
        "tsuji-particle-mass",
        "none",
    ] {
        assert!(
            help.contains(&format!("- {m}:")),
            "drop --help lacks {m}: {help}"
        );
    }
}
