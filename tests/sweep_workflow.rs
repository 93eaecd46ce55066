//! A sweep end to end through the command line: sweep, resume after a deleted case,
//! figures, calibration on synthetic measurements, the HTML report and restitution. The sweep
//! is `tests/data/workflow.toml` (120 spheres, about 20 s), the quick sweep's shape at a size
//! the suite can afford.

use crate::common::{calibrate_against, grainfall};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The workflow sweep, relative to the crate root (the tests' working directory).
const SWEEP: &str = "tests/data/workflow.toml";

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainfall-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn results(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("test,material,beta,h0_mm,h_f_mm,h_f_surface_mm,packing_fraction,max_kinetic_j,potential_at_first_contact_j,kinetic_at_first_contact_j,steps,wall_clock_s"), "{header}");
    lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn check_image(stem: &Path) {
    let png = std::fs::read(format!("{}.png", stem.display()))
        .unwrap_or_else(|e| panic!("{}.png: {e}", stem.display()));
    assert!(
        png.len() > 1000 && png.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{}",
        stem.display()
    );
    let svg = std::fs::read_to_string(format!("{}.svg", stem.display())).unwrap();
    assert!(
        svg.contains("<svg") && svg.trim_end().ends_with("</svg>"),
        "{}",
        stem.display()
    );
}

#[test]
fn a_sweep_resumes_and_makes_every_figure() {
    let dir = temp_dir("sweep");
    let d = dir.to_str().unwrap();
    let (ok, log) = grainfall(&["sweep", SWEEP, "--out", d]);
    assert!(ok, "{log}");
    assert!(log.contains("6 to run"), "{log}");
    let first = results(&dir);
    assert_eq!(first.len(), 6);
    let names: Vec<&str> = first.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(names, ["TW1a", "TW1b", "TW1c", "TW2a", "TW2b", "TW2c"]);
    for r in &first {
        let h_f: f64 = r[4].parse().unwrap();
        // 120 spheres of 8 mm in a 40 x 40 mm prism: about 4.5 layers.
        assert!(h_f > 30.0 && h_f < 50.0, "{r:?}");
        assert_eq!(r[15], "true", "{r:?} did not reach equilibrium");
    }

    // Delete one finished case and leave a broken partial one, as a kill would: the re-run
    // redoes exactly that case, bit-identically, and leaves the others alone.
    let other = dir.join("cases/TW2c/summary.json");
    let before = std::fs::metadata(&other).unwrap().modified().unwrap();
    std::fs::remove_dir_all(dir.join("cases/TW1b")).unwrap();
    std::fs::create_dir_all(dir.join("cases/TW1b.partial/vtk")).unwrap();
    std::fs::write(dir.join("cases/TW1b.partial/series.csv"), "garbage").unwrap();
    let (ok, log) = grainfall(&["sweep", SWEEP, "--out", d]);
    assert!(ok, "{log}");
    assert!(log.contains("5 finished already, 1 to run"), "{log}");
    assert!(!dir.join("cases/TW1b.partial").exists());
    let second = results(&dir);
    assert_eq!(second.len(), 6);
    for (a, b) in first.iter().zip(&second) {
        // Everything but the wall-clock time is identical.
        assert_eq!(a[..11], b[..11], "{a:?} vs {b:?}");
    }
    assert_eq!(
        std::fs::metadata(&other).unwrap().modified().unwrap(),
        before
    );

    // Interrupt a sweep in the middle of a case (SIGINT to its process group, as Ctrl-C does):
    // the case's drop leaves a checkpoint, and the next run continues it from there.
    std::fs::remove_dir_all(dir.join("cases/TW2a")).unwrap();
    let spawn = |err: &Path| {
        use std::os::unix::process::CommandExt;
        Command::new(env!("CARGO_BIN_EXE_grainfall"))
            .args(["sweep", SWEEP, "--out", d, "--jobs", "1"])
            .stdout(std::process::Stdio::null())
            .stderr(std::fs::File::create(err).unwrap())
            .process_group(0)
            .spawn()
            .unwrap()
    };
    // SIGINT to the sweep's process group; waits until all of it has ended.
    let interrupt = |mut child: std::process::Child| {
        let pgid = child.id().to_string();
        Command::new("kill")
            .args(["-INT", "--", &format!("-{pgid}")])
            .status()
            .unwrap();
        let _ = child.wait();
        let t0 = std::time::Instant::now();
        while Command::new("pgrep")
            .args(["-g", &pgid])
            .output()
            .map(|o| !o.stdout.is_empty())
            .unwrap_or(false)
            && t0.elapsed().as_secs() < 30
        {
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    };
    let case_log = || std::fs::read_to_string(dir.join("logs/TW2a.log")).unwrap_or_default();
    // The steps after "pat" in the case's log, in order ("interrupted at step N", "at step N").
    let steps_after = |pat: &str| -> Vec<u64> {
        case_log()
            .lines()
            .filter(|l| l.contains(pat))
            .filter_map(|l| {
                l.rsplit("at step ")
                    .next()?
                    .split([':', ' '])
                    .next()?
                    .parse()
                    .ok()
            })
            .collect()
    };
    let cp = dir.join("cases/TW2a.partial/checkpoint.bin");
    // The interruptions land at fractions of the case's own wall clock in the first run, so
    // that they fall inside the case on a fast machine as on a slow one (a fixed 1.5 s let the
    // whole drop finish first on an AMD Zen 5).
    let case_s: f64 = first.iter().find(|r| r[0] == "TW2a").unwrap()[11]
        .parse()
        .unwrap();
    let after = |fraction: f64, most_s: f64| {
        std::time::Duration::from_secs_f64((fraction * case_s).clamp(0.02, most_s))
    };
    let child = spawn(&dir.join("interrupt-1.log"));
    let t0 = std::time::Instant::now();
    while !cp.is_file() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(after(0.25, 1.5));
    interrupt(child);
    assert!(cp.is_file(), "no checkpoint left in the interrupted case");
    let first_stop = steps_after("interrupted at step");
    assert_eq!(first_stop.len(), 1, "{}", case_log());

    // Interrupted again while it continues from that checkpoint: the sweep neither starts the
    // case over (which would throw the checkpoint away) nor takes another, and the checkpoint
    // left is a later one.
    let err = dir.join("interrupt-2.log");
    let child = spawn(&err);
    let t0 = std::time::Instant::now();
    while !case_log().contains("resuming from") && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(after(0.1, 0.3));
    interrupt(child);
    let said = std::fs::read_to_string(&err).unwrap();
    assert!(!said.contains("starting it again"), "{said}");
    assert!(
        !dir.join("cases/TW2a").exists(),
        "TW2a finished before the second interruption: make it later in the case"
    );
    assert!(said.contains("TW2a was interrupted"), "{said}");
    let stops = steps_after("interrupted at step");
    assert_eq!(stops.len(), 2, "{}", case_log());
    assert!(stops[1] >= stops[0], "{stops:?}");
    assert!(cp.is_file());

    let (ok, log) = grainfall(&["sweep", SWEEP, "--out", d]);
    assert!(ok, "{log}");
    // The last run continued from the second interruption's checkpoint.
    assert_eq!(
        steps_after("resuming from").last(),
        Some(&stops[1]),
        "{}",
        case_log()
    );
    let third = results(&dir);
    for (a, b) in first.iter().zip(&third) {
        assert_eq!(a[..11], b[..11], "{a:?} vs {b:?}");
    }

    // A single case, as a job array runs it: finished already, so nothing to do.
    let (ok, log) = grainfall(&["sweep", SWEEP, "--out", d, "--case", "TW1a"]);
    assert!(ok && log.contains("0 to run"), "{log}");
    let (ok, log) = grainfall(&["sweep", SWEEP, "--out", d, "--case", "TX9z"]);
    assert!(
        !ok && log.contains("--case") && log.contains("TW1a"),
        "{log}"
    );
    let (ok, log) = grainfall(&["collect", d]);
    assert!(ok && log.contains("6 finished case(s) of 6"), "{log}");

    // Synthetic measurements from the beta = 0.02 cases: calibration recovers that beta.
    let measured: Vec<(String, String, String)> = second
        .iter()
        .filter(|r| r[2] == "0.02")
        .map(|r| (r[1].clone(), r[3].clone(), r[4].clone()))
        .collect();
    let (cal, j) = calibrate_against(&dir, "calibration", &measured, 0.2);
    let meas = dir.join("measured.csv");
    let text = std::fs::read_to_string(&meas).unwrap();
    let m = &j["materials"][0];
    assert_eq!(m["material"], "aluminium");
    assert_eq!(m["consistent_betas"], serde_json::json!([0.02]), "{m}");
    let (lo, hi) = (
        m["beta_low"].as_f64().unwrap(),
        m["beta_high"].as_f64().unwrap(),
    );
    assert!(lo <= 0.02 && 0.02 <= hi, "{m}");
    check_image(&cal.join("misfit_aluminium"));

    // Heights 20 mm above anything simulated: no beta fits, and the tool says so.
    let bad = dir.join("impossible.csv");
    std::fs::write(
        &bad,
        text.lines()
            .enumerate()
            .map(|(k, l)| {
                if k == 0 {
                    format!("{l}\n")
                } else {
                    let f: Vec<&str> = l.split(',').collect();
                    format!(
                        "{},{},{},0.2\n",
                        f[0],
                        f[1],
                        f[2].parse::<f64>().unwrap() + 20.0
                    )
                }
            })
            .collect::<String>(),
    )
    .unwrap();
    let cal2 = dir.join("calibration2");
    let (ok, log) = grainfall(&[
        "calibrate",
        "--measured",
        bad.to_str().unwrap(),
        "--results",
        dir.join("results.csv").to_str().unwrap(),
        "--out",
        cal2.to_str().unwrap(),
    ]);
    assert!(ok, "{log}");
    assert!(log.contains("NO beta"), "{log}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cal2.join("calibration.json")).unwrap())
            .unwrap();
    assert_eq!(j["materials"][0]["verdict"], "no_fit");

    // Every figure, as valid PNG and SVG, and the report that holds them all.
    let (ok, log) = grainfall(&["report", d, "--measured", meas.to_str().unwrap()]);
    assert!(ok, "{log}");
    let figs = dir.join("figures");
    let mut stems = vec![
        "hf_vs_h0_aluminium".to_string(),
        "hf_vs_beta_aluminium".into(),
        "potential_at_first_contact_aluminium".into(),
        "kinetic_at_first_contact_aluminium".into(),
    ];
    for h in ["50", "100", "150"] {
        for f in [
            "energy_potential",
            "energy_kinetic",
            "energy_total",
            "coordination",
            "dispersion",
        ] {
            stems.push(format!("{f}_aluminium_h{h}"));
        }
    }
    for s in &stems {
        check_image(&figs.join(s));
    }
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    assert!(html.contains("<td>TW2c</td>"));
    // Every figure inlined (plus the calibration's misfit plot), nothing linked.
    assert_eq!(
        html.matches("src=\"data:image/png;base64,").count(),
        stems.len() + 1
    );

    // One drop without its series (as where a study went on on another machine): the
    // time-series figures of its height name it, on the image and in the report's words, and
    // no other figure does.
    std::fs::remove_file(dir.join("cases").join("TW2c").join("series.csv")).unwrap();
    let (ok, log) = grainfall(&["report", d]);
    assert!(ok, "{log}");
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let named = "Not drawn: TW2c (no series.csv in this run folder).";
    assert_eq!(
        html.matches(named).count(),
        5,
        "the energy (3), coordination and dispersion figures at 150 mm name the missing drop"
    );

    // A sweep kept with its summaries alone (as docs/paper-study/run is published): the
    // figures from the tables still come, the time-series ones are left out and named.
    for e in std::fs::read_dir(dir.join("cases")).unwrap() {
        let _ = std::fs::remove_file(e.unwrap().path().join("series.csv"));
    }
    let figs2 = dir.join("figures-summaries");
    let (ok, log) = grainfall(&["figures", d, "--out", figs2.to_str().unwrap()]);
    assert!(ok, "{log}");
    assert!(
        log.contains("leave out") && log.contains("TW2c"),
        "the cases without series are named: {log}"
    );
    for s in &stems[..4] {
        check_image(&figs2.join(s));
    }
    assert!(!figs2.join("coordination_aluminium_h150.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn restitution_command_writes_the_table_and_falls_with_beta() {
    let dir = temp_dir("restitution");
    let (ok, log) = grainfall(&[
        "restitution",
        "--damping",
        "paper",
        "--betas",
        "0.001,0.01,0.1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{log}");
    let text = std::fs::read_to_string(dir.join("restitution.csv")).unwrap();
    let mut lines = text.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("damping,material,target,beta,speed_m_s,restitution"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2 * 2 * 3);
    for group in rows.chunks(3) {
        let e: Vec<f64> = group.iter().map(|r| r[5].parse().unwrap()).collect();
        assert!(e[0] > e[1] && e[1] > e[2] && e[2] > 0.0, "{group:?}");
    }
    check_image(&dir.join("restitution_paper"));
    check_image(&dir.join("restitution_ratio_paper"));
    let (ok, log) = grainfall(&[
        "restitution",
        "--damping",
        "bogus",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!ok && log.contains("allowed"), "{log}");
    let _ = std::fs::remove_dir_all(&dir);
}
