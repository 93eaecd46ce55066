//! `grainfall scenario init` and `grainfall scenario check`: the written file has every section
//! and key with the guide's comments and loads back to exactly its preset; `check` accepts a
//! good file and prints its resolved settings, and names the file, line and field of a bad one.

use grainfall::io::scenario::{paper, Scenario};
use std::path::PathBuf;
use std::process::{Command, Output};

fn grainfall(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(args)
        .output()
        .unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "grainfall-scenario-cli-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Every key of a scenario as `section.key` (top-level keys bare), unset options included, as
/// tests/docs_links.rs enumerates them.
fn all_keys() -> Vec<(String, String)> {
    let v = serde_json::to_value(Scenario::default()).unwrap();
    let mut out = Vec::new();
    for (name, value) in v.as_object().unwrap() {
        match value.as_object() {
            Some(section) => {
                for key in section.keys() {
                    out.push((name.clone(), key.clone()));
                }
            }
            None => out.push((String::new(), name.clone())),
        }
    }
    out
}

#[test]
fn init_writes_every_key_and_loads_back_to_each_preset() {
    let presets = ["paper:SA", "paper:SS", "demo", "default", "paper:TS4g"];
    for preset in presets {
        let o = grainfall(&["scenario", "init", "--preset", preset]);
        assert!(o.status.success(), "{preset}: {}", stderr(&o));
        let text = stdout(&o);
        let back = Scenario::from_str_named(&text, preset)
            .unwrap_or_else(|e| panic!("{preset}: the written file does not load: {e}\n{text}"));
        let want = paper::preset(preset).unwrap();
        assert_eq!(back, want, "{preset}: {:?}", back.first_difference(&want));
        // Every section and key is written, set or (an unset option) commented out, with the
        // guide's documentation above it.
        let lines: Vec<&str> = text.lines().collect();
        for (section, key) in all_keys() {
            // the key's own section: from its header (top-level keys: before the first one)
            let start = if section.is_empty() {
                0
            } else {
                lines
                    .iter()
                    .position(|l| *l == format!("[{section}]"))
                    .unwrap_or_else(|| panic!("{preset}: no [{section}]"))
            };
            let end = lines[start + 1..]
                .iter()
                .position(|l| l.starts_with('['))
                .map_or(lines.len(), |k| start + 1 + k);
            let at = (start..end)
                .find(|&k| {
                    let l = lines[k].strip_prefix("# ").unwrap_or(lines[k]);
                    l.starts_with(&format!("{key} ="))
                })
                .unwrap_or_else(|| panic!("{preset}: no line for {section}.{key}"));
            // the comment block above it says its default
            let block: Vec<&str> = lines[..at]
                .iter()
                .rev()
                .take_while(|l| l.starts_with("# "))
                .copied()
                .collect();
            assert!(
                block.iter().any(|l| l.contains("default")),
                "{preset}: {section}.{key} has no comment with its default above it: {block:?}"
            );
        }
        assert!(
            !text.contains("not documented"),
            "{preset}: a key without a row in docs/guide.md"
        );
    }
    // The guide's words, units and ranges are in the comments.
    let o = grainfall(&["scenario", "init", "--preset", "paper:SA"]);
    let text = stdout(&o);
    assert!(text.contains("# final radius"), "{text}");
    assert!(text.contains("unit mm; default 4; allowed > 0"), "{text}");
    assert!(text.contains("damping ratio of the drop"), "{text}");
    assert!(text.contains("\nbeta = 0.002\n"), "{text}");
    assert!(text.contains("\ngrowth_steps = 100000\n"), "{text}");
    // unset options: commented out, with the value they take where the code can say it
    assert!(
        text.contains("# shear_modulus_pa = 26000000000.0"),
        "{text}"
    );
    assert!(text.contains("# k_roll =    (unset)"), "{text}");
    assert!(!text.contains("]("), "markdown links left in: {text}");
}

#[test]
fn init_writes_a_file_and_refuses_to_overwrite_it() {
    let d = temp_dir("init");
    let f = d.join("mine.toml");
    let fs = f.to_str().unwrap();
    let o = grainfall(&["scenario", "init", "--preset", "demo", "--out", fs]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(Scenario::from_file(&f).unwrap(), paper::demo());
    let o = grainfall(&["scenario", "init", "--out", fs]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    let o = grainfall(&["scenario", "init", "--out", fs, "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        Scenario::from_file(&f).unwrap(),
        paper::preset("paper:SA").unwrap()
    );
}

#[test]
fn an_unknown_preset_is_an_error_listing_the_allowed_ones() {
    for bad in ["paper:XX", "nonsense", "paper:TA9z"] {
        let o = grainfall(&["scenario", "init", "--preset", bad]);
        assert_eq!(o.status.code(), Some(1), "{bad}");
        let e = stderr(&o);
        assert!(e.contains(bad), "{bad}: {e}");
        for allowed in ["paper:SA", "paper:SS", "demo", "default"] {
            assert!(e.contains(allowed), "{bad}: {e}");
        }
        assert!(!e.contains("panicked"), "{e}");
    }
}

#[test]
fn check_prints_the_resolved_settings_of_a_good_file() {
    let d = temp_dir("check-good");
    let f = d.join("small.toml");
    std::fs::write(
        &f,
        "name = \"small\"\n[particles]\ncount = 1500\n[container]\nwidth_mm = 65.0\ndepth_mm = 65.0\n\
         [physics]\nrolling = \"constant-torque\"\n[material]\nrolling_friction = 0.05\n",
    )
    .unwrap();
    let o = grainfall(&["scenario", "check", f.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for want in [
        "a valid scenario, 'small'",
        "Rayleigh time",
        "t_R = ",
        "dt = 0.2 t_R = ",
        "contact options",
        "rolling constant-torque",
        "aluminium",
        "[particles]",
        "count = 1500",
        "growth_steps = 20000",
    ] {
        assert!(out.contains(want), "no '{want}' in:\n{out}");
    }
    // The time step in seconds is the Rayleigh time's fraction: SA's spheres, 4 mm.
    let m = Scenario::default().material().unwrap();
    let dt = 0.2 * m.rayleigh_time(4e-3);
    let shown = out
        .lines()
        .find(|l| l.contains("dt = 0.2 t_R = "))
        .unwrap()
        .split("dt = 0.2 t_R = ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse::<f64>()
        .unwrap();
    assert!((shown / dt - 1.0).abs() < 1e-3, "{shown} vs {dt}");
    // --toml: the resolved scenario alone, which loads back to the file's scenario.
    let o = grainfall(&["scenario", "check", f.to_str().unwrap(), "--toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let back = Scenario::from_str_named(&stdout(&o), "resolved").unwrap();
    assert_eq!(back, Scenario::from_file(&f).unwrap());
    // A paper preset is checked as well.
    let o = grainfall(&["scenario", "check", "paper:SS"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("steel"), "{}", stdout(&o));
}

#[test]
fn check_names_the_file_line_field_and_range_of_a_bad_file() {
    let d = temp_dir("check-bad");
    let f = d.join("bad.toml");
    let fs = f.to_str().unwrap();
    std::fs::write(&f, "[particles]\ncount = 100\nradius_mm = -1\n").unwrap();
    let o = grainfall(&["scenario", "check", fs]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains(&format!("{fs}:3"))
            && e.contains("particles.radius_mm")
            && e.contains("radius > 0 mm"),
        "{e}"
    );
    std::fs::write(&f, "[physics]\nbeta = 0.002\ncolour = 1\n").unwrap();
    let o = grainfall(&["scenario", "check", fs]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains(&format!("{fs}:3")) && e.contains("colour"),
        "{e}"
    );
    // An init file with a value broken still names the line it is on.
    let o = grainfall(&["scenario", "init", "--preset", "demo"]);
    let text = stdout(&o).replace("\nbeta = 0.002\n", "\nbeta = 2.0\n");
    std::fs::write(&f, &text).unwrap();
    let line = text.lines().position(|l| l == "beta = 2.0").unwrap() + 1;
    let o = grainfall(&["scenario", "check", fs]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains(&format!("{fs}:{line}: physics.beta")) && e.contains("0 <= beta <= 1"),
        "{e}"
    );
    let o = grainfall(&["scenario", "check", d.join("absent.toml").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("absent.toml"), "{}", stderr(&o));
}
