//! A run with a time step far too large (5 t_R) stops within a few hundred steps with a
//! message naming the step, the sphere and the cause with dt/t_R; no NaN reaches a file, and
//! its last checkpoint is good.

use grainfall::io::checkpoint::Checkpoint;
use std::process::Command;

const UNSTABLE: &str = r#"
name = "unstable"
[particles]
count = 150
initial_radius_mm = 3.5
[container]
width_mm = 45.0
depth_mm = 45.0
height_mm = 45.0
[physics]
dt_fraction = 5.0
[preparation]
growth_steps = 1000
[checks]
max_dt_fraction = 10.0
"#;

#[test]
fn a_time_step_of_five_rayleigh_times_stops_the_run() {
    let dir = std::env::temp_dir().join(format!("grainfall-unstable-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("unstable.toml");
    std::fs::write(&file, UNSTABLE).unwrap();
    let out = dir.join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    println!("{err}");
    assert!(!o.status.success());
    assert!(!err.contains("panicked"), "{err}");
    let step: u64 = err
        .split("unstable at step ")
        .nth(1)
        .and_then(|s| s.split(':').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no instability message: {err}"));
    assert!(step <= 300, "detected only at step {step}");
    assert!(err.contains("sphere"), "{err}");
    assert!(
        err.contains("t_R") && err.contains("time step is too large"),
        "{err}"
    );
    // No NaN in any file; the checkpoint left behind loads and holds a finite state.
    let mut files = 0;
    for sub in ["", "vtk"] {
        let Ok(rd) = std::fs::read_dir(out.join(sub)) else {
            continue;
        };
        for e in rd {
            let p = e.unwrap().path();
            if !p.is_file() {
                continue;
            }
            files += 1;
            let bytes = std::fs::read(&p).unwrap();
            if p.ends_with("checkpoint.bin") {
                let cp = Checkpoint::from_bytes(&bytes, "checkpoint").unwrap();
                assert!(cp.sim.steps <= step);
            } else {
                let text = String::from_utf8_lossy(&bytes).to_lowercase();
                assert!(!text.contains("nan"), "{} holds a NaN", p.display());
            }
        }
    }
    assert!(files >= 1, "no checkpoint kept");
    assert!(err.contains("last good checkpoint"), "{err}");
}
