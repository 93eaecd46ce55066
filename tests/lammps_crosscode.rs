//! Cross-code check against LAMMPS: the same small packing dropped in grainfall and in LAMMPS'
//! `pair granular` with the same laws (Hertz from the material, Mindlin tangential stiffness
//! without tangential damping, Coulomb friction, a Tsuji normal dashpot, the normal force
//! clamped at zero, no rolling resistance), the same walls, time step and gravity.
//!
//! - `lammps_tsuji_impact_matches_grainfall` (runs with the suite, well under a second; says
//!   it is skipped and passes when LAMMPS is not installed): one sphere hits the floor plane
//!   in both codes; LAMMPS' `damping tsuji` with input e = 0.8 and grainfall's Tsuji dashpot
//!   with the beta that the two laws' forms map it to must give the same restitution and the
//!   same contact time.
//! - `lammps_drop_matches_grainfall` (opt-in, a few minutes: `cargo test --release --test
//!   lammps_crosscode -- --ignored --nocapture`): prepares the quick sample
//!   (`scenarios/sweeps/quick-sample.toml`, 300 spheres) with several seeds, drops each in
//!   both codes from the same state, and compares the first floor contact, the kinetic energy
//!   history and h_f (grainfall's height rule on the positions LAMMPS dumps) against the
//!   scatter between the packings.
//!
//! Environment: `GRAINFALL_LAMMPS` (the LAMMPS executable; default `lmp`, `lmp_serial` or
//! `lmp_mpi` on the PATH), `GRAINFALL_XC_SEEDS` (default `1,2,3`), `GRAINFALL_XC_H0_MM`
//! (default 50), `GRAINFALL_XC_OUT` (a folder to keep everything in, with `crosscode.json`,
//! `crosscode.csv` and the plot `kinetic_energy.png`; prepared samples found there are
//! reused). The LAMMPS inputs are `scripts/crosscode/impact.in.lmp` and `drop.in.lmp`; the
//! figures of a run are in `docs/validation/lammps-crosscode.md`.

use grainfall::io::packing::{read_packing, sample_from_packing, ImportSettings, PackingFormat};
use grainfall::io::plot::{self, Plot, RefLine, Series, Style};
use grainfall::io::sample::Sample;
use grainfall::observe::measure_height;
use grainfall::Vec3;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{beta_of_lammps_e, lammps};

/// The input restitution given to LAMMPS' `damping tsuji`.
const LAMMPS_E_IN: f64 = 0.8;
/// Impact speed of the one-sphere impacts, m/s (about what the drops' spheres hit the floor
/// with: free fall from 50 mm in the mass-scaled gravity is 0.03 m/s, the Tsuji law's
/// restitution does not depend on the speed).
const IMPACT_SPEED: f64 = 0.1;
/// Steps between rows of the energy series (grainfall's `output.series_every_steps` default).
const SERIES_EVERY: u64 = 500;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The version line of LAMMPS' help text.
fn lammps_version(lmp: &Path) -> String {
    let o = Command::new(lmp).arg("-h").output().unwrap();
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .find(|l| l.contains("Large-scale Atomic/Molecular"))
        .map(|l| l.trim().to_string())
        .unwrap_or_default()
}

fn skip(test: &str) {
    eprintln!(
        "{test}: SKIPPED: no LAMMPS with pair granular and fix wall/gran found (install \
         Debian's `lammps` package, or set GRAINFALL_LAMMPS to the lmp executable)"
    );
}

/// Runs grainfall with `args`; returns its standard output (panics with its error output).
fn grainfall(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_grainfall"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "grainfall {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Runs LAMMPS on `scripts/crosscode/<input>` with the variables `vars`, its log in `dir`.
fn run_lammps(lmp: &Path, input: &str, vars: &[(&str, String)], dir: &Path) {
    let log = dir.join("log.lammps");
    let mut cmd = Command::new(lmp);
    cmd.arg("-in")
        .arg(root().join("scripts/crosscode").join(input))
        .arg("-log")
        .arg(&log)
        .args(["-screen", "none", "-nocite"]);
    for (k, v) in vars {
        cmd.args(["-var", k, v]);
    }
    let o = cmd.output().unwrap();
    let text = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(
        o.status.success() && !text.contains("ERROR"),
        "LAMMPS on {input} failed ({}): {}{}",
        o.status,
        String::from_utf8_lossy(&o.stderr),
        text.lines()
            .rev()
            .take(15)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect::<Vec<_>>()
            .join("\n")
    );
}

fn number(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number {key} in {v}"))
}

/// The material of a scenario as LAMMPS variables: G, nu, density, friction (SI).
struct Physics {
    g_pa: f64,
    nu: f64,
    density: f64,
    friction: f64,
    radius: f64,
    gravity: f64,
}

impl Physics {
    fn of(sc: &grainfall::io::scenario::Scenario) -> Physics {
        let m = sc.material().unwrap();
        assert_eq!(
            sc.container.wall, "same",
            "LAMMPS' hertz/material walls are of a finite modulus: the check needs walls of \
             the spheres' material"
        );
        Physics {
            g_pa: m.shear_modulus,
            nu: m.poisson,
            density: m.density,
            friction: m.friction,
            radius: sc.particles.radius_mm * 1e-3,
            gravity: sc.physics.gravity_m_s2,
        }
    }

    /// The impact options of `grainfall impact` for this material.
    fn impact_args(&self) -> Vec<String> {
        vec![
            "--shear-modulus-pa".into(),
            self.g_pa.to_string(),
            "--poisson".into(),
            self.nu.to_string(),
            "--density".into(),
            self.density.to_string(),
            "--friction".into(),
            self.friction.to_string(),
            "--radius-mm".into(),
            (self.radius * 1e3).to_string(),
            "--speed".into(),
            IMPACT_SPEED.to_string(),
        ]
    }
}

/// grainfall's normal impact on its floor plane with the Tsuji dashpot: `--beta` or
/// `--restitution` as `what`, at time step `dt` (None: the default, 1/500 of Hertz's contact
/// time). Returns the JSON result.
fn grainfall_impact(ph: &Physics, what: (&str, f64), dt: Option<f64>) -> Value {
    let mut args: Vec<String> = ["impact", "--json", "--damping", "tsuji", "--wall", "same"]
        .map(String::from)
        .to_vec();
    args.extend(ph.impact_args());
    args.extend([what.0.to_string(), what.1.to_string()]);
    if let Some(dt) = dt {
        args.extend(["--dt-s".to_string(), format!("{dt:e}")]);
    }
    let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    serde_json::from_str(&grainfall(&a)).unwrap()
}

/// LAMMPS' normal impact of one sphere on the floor plane at time step `dt`, for a contact
/// time of about `t_contact` (s): (restitution, steps in contact).
fn lammps_impact(lmp: &Path, ph: &Physics, dt: f64, t_contact: f64, dir: &Path) -> (f64, usize) {
    std::fs::create_dir_all(dir).unwrap();
    // The approach (1e-4 R at the impact speed), the contact, and as long again in flight.
    let steps = ((2.0 * t_contact + 1e-4 * ph.radius / IMPACT_SPEED) / dt).ceil() as u64 + 10;
    run_lammps(
        lmp,
        "impact.in.lmp",
        &[
            ("G", format!("{:e}", ph.g_pa)),
            ("nu", ph.nu.to_string()),
            ("rho", format!("{:e}", ph.density)),
            ("R", format!("{:e}", ph.radius)),
            ("v", IMPACT_SPEED.to_string()),
            ("e", LAMMPS_E_IN.to_string()),
            ("mu", ph.friction.to_string()),
            ("dt", format!("{dt:e}")),
            ("nsteps", steps.to_string()),
            ("out", dir.display().to_string()),
        ],
        dir,
    );
    let text = std::fs::read_to_string(dir.join("impact.txt")).unwrap();
    let rows: Vec<(f64, f64)> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("step"))
        .map(|l| {
            let f: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            (f[1], f[2])
        })
        .collect();
    let in_contact = rows.iter().filter(|r| r.0 < 0.0).count();
    let last = rows.last().unwrap();
    assert!(last.0 > 0.0 && last.1 > 0.0, "the sphere did not rebound");
    (last.1 / IMPACT_SPEED, in_contact)
}

#[test]
fn lammps_tsuji_impact_matches_grainfall() {
    let Some(lmp) = lammps() else {
        skip("lammps_tsuji_impact_matches_grainfall");
        return;
    };
    let dir = std::env::temp_dir().join(format!("grainfall-xc-impact-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let sc = grainfall::io::scenario::Scenario::from_file(
        &root().join("scenarios/sweeps/quick-sample.toml"),
    )
    .unwrap();
    let ph = Physics::of(&sc);
    let beta = beta_of_lammps_e(LAMMPS_E_IN);
    let gf = grainfall_impact(&ph, ("--beta", beta), None);
    let dt = number(&gf, "dt_s");
    let gf_half = grainfall_impact(&ph, ("--beta", beta), Some(dt / 2.0));
    let t_g = number(&gf, "contact_time_s");
    let (e_l, n_l) = lammps_impact(&lmp, &ph, dt, t_g, &dir.join("dt"));
    let (e_l2, _) = lammps_impact(&lmp, &ph, dt / 2.0, t_g, &dir.join("dt2"));
    let (e_g, e_g2) = (number(&gf, "restitution"), number(&gf_half, "restitution"));
    // Velocity Verlet resolves the contact's start and end to a step, where the dashpot force
    // jumps, so e carries a first-order error; its size in each code is the change of e when
    // dt is halved. At dt/2 each code is then within about half that change of the converged
    // e: if the two laws are the same, |e_gf - e_lmp| at dt/2 is within the sum of the
    // changes (twice it, for the crudeness of the estimate).
    let tol_e = 2.0 * ((e_g - e_g2).abs() + (e_l - e_l2).abs());
    eprintln!(
        "impact at {IMPACT_SPEED} m/s: LAMMPS tsuji e_in {LAMMPS_E_IN}: e = {e_l:.6} (dt \
         {dt:.4e} s), {e_l2:.6} (dt/2); grainfall tsuji beta {beta:.6}: e = {e_g:.6}, {e_g2:.6}; \
         |difference| at dt/2 {:.2e} (tolerance {tol_e:.2e})",
        (e_g2 - e_l2).abs()
    );
    assert!(
        (e_g2 - e_l2).abs() <= tol_e,
        "restitution: grainfall {e_g2} vs LAMMPS {e_l2} (tolerance {tol_e:.2e})"
    );
    // The contact time checks the walls' modulus (E_wall = 2 G in drop.in.lmp; LAMMPS' own
    // wall modulus for E would shorten the contact by 11%): LAMMPS counts whole steps in
    // contact, so they agree to a step and a half.
    let t_l = n_l as f64 * dt;
    eprintln!("contact time: LAMMPS {t_l:.6e} s ({n_l} steps), grainfall {t_g:.6e} s");
    assert!(
        (t_l - t_g).abs() <= 1.5 * dt,
        "contact time: LAMMPS {t_l:e} s vs grainfall {t_g:e} s (dt {dt:e} s)"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// What a drop measured, in either code.
#[derive(Clone, Debug, Default)]
struct DropRun {
    /// Time step, s.
    dt: f64,
    /// Simulated time of the first floor contact, s.
    t_contact: f64,
    /// Kinetic energy (translational + rotational) at the first floor contact, J.
    ke_contact: f64,
    /// Largest kinetic energy, J.
    ke_peak: f64,
    /// (t s, kinetic J, potential J) every SERIES_EVERY steps.
    series: Vec<(f64, f64, f64)>,
    /// Final height by the column rule, mm.
    h_f_mm: f64,
    /// Final height by the (highest + lowest)/2 rule, mm.
    h_f_surface_mm: f64,
}

/// One compared quantity of a drop.
struct Measure {
    /// Name with its unit.
    name: &'static str,
    /// Its value.
    value: f64,
    /// The resolution with which the run gives it (a time found on a step or a series row),
    /// the smallest tolerance that makes sense.
    resolution: f64,
    /// Whether the check asserts it (or only reports it).
    asserted: bool,
}

/// The compared quantities of a drop.
fn measures(r: &DropRun) -> Vec<Measure> {
    let tc = r.t_contact;
    let row = SERIES_EVERY as f64 * r.dt;
    // Mean kinetic energy over windows of the time since the first floor contact, in units of
    // the fall time tc: the impact, the first bounces, the settling (single instants after the
    // impact are dominated by which sphere happens to be bouncing).
    let window = |a: f64, b: f64| {
        let v: Vec<f64> = r
            .series
            .iter()
            .filter(|s| s.0 >= tc * (1.0 + a) && s.0 < tc * (1.0 + b))
            .map(|s| s.1)
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let at = |t: f64| {
        r.series
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .unwrap()
            .1
    };
    // How long after the first floor contact the kinetic energy first falls below 1% of its
    // peak (infinite if it never does, which fails the comparison).
    let settled = r
        .series
        .iter()
        .find(|s| s.0 > tc && s.1 < 0.01 * r.ke_peak)
        .map_or(f64::INFINITY, |s| s.0 - tc);
    let m = |name, value, resolution| Measure {
        name,
        value,
        resolution,
        asserted: true,
    };
    vec![
        m("first floor contact t (s)", tc, r.dt),
        m("KE at first contact (J)", r.ke_contact, 0.0),
        m("peak KE (J)", r.ke_peak, 0.0),
        m("KE at 0.5 tc (J)", at(0.5 * tc), 0.0),
        m("mean KE over tc..1.1 tc (J)", window(0.0, 0.1), 0.0),
        m("mean KE over 1.1..1.5 tc (J)", window(0.1, 0.5), 0.0),
        m("mean KE over 1.5..3 tc (J)", window(0.5, 2.0), 0.0),
        m("KE below 1% of peak after tc (s)", settled, row),
        m(
            "final potential energy (J)",
            r.series.last().unwrap().2,
            0.0,
        ),
        m("h_f (mm)", r.h_f_mm, 0.0),
        // Reported, not asserted: (highest + lowest)/2 of the top layer is set by two single
        // spheres, the lowest column top mostly, so its scatter between packings is not
        // Gaussian and a few runs do not estimate it (README: the demo's replicates).
        Measure {
            asserted: false,
            ..m("h_f surface rule (mm)", r.h_f_surface_mm, 0.0)
        },
    ]
}

/// The two-sided 95% quantile of Student's t with `dof` degrees of freedom.
fn student_t95(dof: usize) -> f64 {
    const T: [f64; 10] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    ];
    match dof {
        0 => f64::INFINITY,
        1..=10 => T[dof - 1],
        // (within 0.7% of the quantile beyond 10)
        _ => 1.96 + 2.5 / dof as f64,
    }
}

fn read_rows(path: &Path, sep: char) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            l.split(sep)
                .filter(|x| !x.is_empty())
                .map(|x| x.trim().parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect()
}

/// The contact options of the drops (`GRAINFALL_XC_CONTACT`): `paper` (the default: Mindlin,
/// no tangential damping, no rolling resistance) or `options`, LAMMPS' `mindlin_rescale/force`
/// with `x_gammat` 1 and `rolling sds` 1e5 N/m, 50 N s/m, mu_r 0.05 in both codes: (grainfall's
/// `drop` options, LAMMPS' variables).
fn xc_contact() -> (Vec<String>, Vec<(&'static str, String)>) {
    match std::env::var("GRAINFALL_XC_CONTACT").as_deref() {
        Err(_) | Ok("paper") => (Vec::new(), Vec::new()),
        Ok("options") => (
            [
                "--tangential",
                "mindlin_rescale/force",
                "--tangential-damping",
                "x_gammat",
                "--x-gammat",
                "1",
                "--rolling",
                "sds",
                "--k-roll",
                "1e5",
                "--gamma-roll",
                "50",
                "--rolling-friction",
                "0.05",
            ]
            .map(String::from)
            .to_vec(),
            vec![
                ("tang", "mindlin_rescale/force".to_string()),
                ("xg", "1.0".to_string()),
                ("roll", "rolling sds 1e5 50 0.05".to_string()),
            ],
        ),
        Ok(other) => panic!("GRAINFALL_XC_CONTACT = {other}: paper or options"),
    }
}

/// The grainfall drop of `sample` (Tsuji dashpot `beta`, from `h0_mm`) into `dir`.
fn grainfall_drop(sample: &Path, beta: f64, h0_mm: f64, dir: &Path) -> (DropRun, Value) {
    let _ = std::fs::remove_dir_all(dir);
    let extra = xc_contact().0;
    let (beta, h0_mm) = (beta.to_string(), h0_mm.to_string());
    let mut args: Vec<&str> = vec![
        "drop",
        "--sample",
        sample.to_str().unwrap(),
        "--damping",
        "tsuji",
        "--beta",
        &beta,
        "--h0-mm",
        &h0_mm,
        "--threads",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ];
    args.extend(extra.iter().map(String::as_str));
    grainfall(&args);
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    // t_s, t_real_s, potential_j, kinetic_j, rotational_j, ...
    let series = read_rows(&dir.join("series.csv"), ',')
        .into_iter()
        .map(|r| (r[0], r[3] + r[4], r[2]))
        .collect();
    let run = DropRun {
        dt: number(&s, "dt_s"),
        t_contact: number(&s, "first_floor_contact_s"),
        ke_contact: number(&s, "kinetic_at_first_contact_j"),
        ke_peak: number(&s, "max_kinetic_j"),
        series,
        h_f_mm: number(&s, "h_f_mm"),
        h_f_surface_mm: number(&s, "h_f_surface_mm"),
    };
    (run, s)
}

/// The LAMMPS drop of the data file `data` for `steps` steps of `dt`, h_f measured on its
/// final positions with grainfall's rule for `sample` (its prism and sphere diameter).
#[allow(clippy::too_many_arguments)]
fn lammps_drop(
    lmp: &Path,
    ph: &Physics,
    data: &Path,
    sample: &Sample,
    h0: f64,
    dt: f64,
    steps: u64,
    dir: &Path,
) -> DropRun {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let c = &sample.scenario.container;
    let (w, d, h) = (c.width_mm * 1e-3, c.depth_mm * 1e-3, c.height_mm * 1e-3);
    run_lammps(
        lmp,
        "drop.in.lmp",
        &[
            ("data", data.display().to_string()),
            ("h0", format!("{h0:e}")),
            ("W", format!("{w:e}")),
            ("D", format!("{d:e}")),
            ("H", format!("{h:e}")),
            ("dt", format!("{dt:e}")),
            ("nsteps", steps.to_string()),
            ("every", SERIES_EVERY.to_string()),
            ("G", format!("{:e}", ph.g_pa)),
            ("nu", ph.nu.to_string()),
            ("mu", ph.friction.to_string()),
            ("g", format!("{:e}", ph.gravity)),
            ("e", LAMMPS_E_IN.to_string()),
            ("out", dir.display().to_string()),
        ]
        .into_iter()
        .chain(xc_contact().1)
        .collect::<Vec<_>>(),
        dir,
    );
    // t_s kinetic_j rotational_j potential_j lowest_bottom_m
    let series: Vec<(f64, f64, f64)> = read_rows(&dir.join("series.txt"), ' ')
        .into_iter()
        .map(|r| (r[0], r[1] + r[2], r[3]))
        .collect();
    let fc = std::fs::read_to_string(dir.join("first_contact.txt")).unwrap();
    let f: Vec<f64> = fc
        .split_whitespace()
        .skip(1)
        .map(|x| x.parse().unwrap())
        .collect();
    let (t_contact, ke_contact) = (f[0], f[1] + f[2]);
    let ke_peak = series.iter().map(|s| s.1).fold(ke_contact, f64::max);
    // grainfall's height rule on the final positions: the drop's call (its prism's floor
    // rectangle, one sphere diameter of the sample's scenario as the column width).
    let packing = read_packing(&dir.join("final.dump"), PackingFormat::LammpsDump).unwrap();
    let top = packing
        .spheres
        .iter()
        .map(|s| s.pos.z + s.radius)
        .fold(h0 + h, f64::max);
    let settings = ImportSettings {
        scenario: sample.scenario.clone(),
        container: Some(Vec3::new(w, d, top)),
        source: "final.dump".into(),
        ..Default::default()
    };
    let (end, _) = sample_from_packing(&packing, &settings).unwrap();
    let hr = measure_height(
        &end.sim,
        [0.0, w, 0.0, d],
        0.0,
        2.0 * sample.scenario.particles.radius_mm * 1e-3,
    );
    DropRun {
        dt,
        t_contact,
        ke_contact,
        ke_peak,
        series,
        h_f_mm: hr.h_f * 1e3,
        h_f_surface_mm: hr.h_f_surface * 1e3,
    }
}

fn sd(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

#[test]
#[ignore = "needs LAMMPS and a few minutes: cargo test --release --test suite lammps_crosscode:: -- --ignored --nocapture"]
fn lammps_drop_matches_grainfall() {
    let Some(lmp) = lammps() else {
        skip("lammps_drop_matches_grainfall");
        return;
    };
    let seeds: Vec<u64> = std::env::var("GRAINFALL_XC_SEEDS")
        .unwrap_or_else(|_| "1,2,3".into())
        .split(',')
        .map(|s| {
            s.trim()
                .parse()
                .expect("GRAINFALL_XC_SEEDS: comma-separated seeds")
        })
        .collect();
    assert!(
        seeds.len() >= 2,
        "GRAINFALL_XC_SEEDS: at least two seeds (the tolerances come from their scatter)"
    );
    let h0_mm: f64 = std::env::var("GRAINFALL_XC_H0_MM")
        .map(|s| s.parse().expect("GRAINFALL_XC_H0_MM: a height in mm"))
        .unwrap_or(50.0);
    let keep = std::env::var_os("GRAINFALL_XC_OUT").map(PathBuf::from);
    let out = keep.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("grainfall-xc-drop-{}", std::process::id()))
    });
    std::fs::create_dir_all(&out).unwrap();
    eprintln!(
        "cross-code drop: LAMMPS {} ({}), files in {}",
        lmp.display(),
        lammps_version(&lmp),
        out.display()
    );
    let scenario = root().join("scenarios/sweeps/quick-sample.toml");
    let sc = grainfall::io::scenario::Scenario::from_file(&scenario).unwrap();
    let ph = Physics::of(&sc);

    // 1. grainfall's beta for LAMMPS' restitution, both measured in a one-sphere impact.
    let gf0 = grainfall_impact(&ph, ("--beta", beta_of_lammps_e(LAMMPS_E_IN)), None);
    let dt_imp = number(&gf0, "dt_s");
    let t_imp = number(&gf0, "contact_time_s");
    let (e_lmp, _) = lammps_impact(&lmp, &ph, dt_imp, t_imp, &out.join("impact"));
    let matched = grainfall_impact(&ph, ("--restitution", e_lmp), None);
    let beta = number(&matched, "beta");
    eprintln!(
        "LAMMPS damping tsuji, input e {LAMMPS_E_IN}: measured e = {e_lmp:.6}; grainfall's \
         Tsuji beta for it: {beta:.6} (e = {:.6}; the forms' mapping gives {:.6})",
        number(&matched, "restitution"),
        beta_of_lammps_e(LAMMPS_E_IN)
    );

    // 2. Each packing in both codes, from the same state: the prepared sample goes to a LAMMPS
    // data file and is imported back (so grainfall starts, like LAMMPS, without the
    // preparation's tangential springs; positions and velocities are written with 17 digits).
    let mut runs: Vec<(u64, DropRun, DropRun)> = Vec::new();
    for &seed in &seeds {
        let prepared = out.join(format!("q{seed}.sample"));
        if !prepared.is_file() {
            grainfall(&[
                "prepare",
                scenario.to_str().unwrap(),
                "--seed",
                &seed.to_string(),
                "--threads",
                "1",
                "--out",
                prepared.to_str().unwrap(),
            ]);
        }
        let data = out.join(format!("q{seed}.data"));
        let imported = out.join(format!("q{seed}-imported.sample"));
        grainfall(&[
            "export",
            prepared.to_str().unwrap(),
            "--format",
            "lammps-data",
            "--out",
            data.to_str().unwrap(),
        ]);
        grainfall(&[
            "import",
            data.to_str().unwrap(),
            "--format",
            "lammps-data",
            "--scenario",
            scenario.to_str().unwrap(),
            "--out",
            imported.to_str().unwrap(),
        ]);
        let sample = Sample::load(&imported).unwrap();
        let (g, summary) = grainfall_drop(
            &imported,
            beta,
            h0_mm,
            &out.join(format!("grainfall-q{seed}")),
        );
        let dt = number(&summary, "dt_s");
        let steps = summary["steps"].as_u64().unwrap();
        let l = lammps_drop(
            &lmp,
            &ph,
            &data,
            &sample,
            h0_mm * 1e-3,
            dt,
            steps,
            &out.join(format!("lammps-q{seed}")),
        );
        assert_eq!(
            g.series.len(),
            l.series.len(),
            "seed {seed}: both series every {SERIES_EVERY} steps over {steps} steps"
        );
        for (a, b) in g.series.iter().zip(&l.series) {
            assert!(
                (a.0 - b.0).abs() < 0.5 * dt,
                "seed {seed}: rows at {} / {} s",
                a.0,
                b.0
            );
        }
        // Before the first floor contact both integrate the same fall from the same state.
        let before = g
            .series
            .iter()
            .zip(&l.series)
            .filter(|(a, _)| a.0 < g.t_contact.min(l.t_contact) && a.1 > 0.0)
            .map(|(a, b)| ((a.1 - b.1) / a.1).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "seed {seed}: first floor contact grainfall {:.6} s, LAMMPS {:.6} s; KE before it \
             differs by at most {before:.2e} (relative); h_f {:.3} / {:.3} mm",
            g.t_contact, l.t_contact, g.h_f_mm, l.h_f_mm
        );
        // The first floor contact is found at the end of a step in both codes: the same step
        // for the paper's law; within one step with the options, whose rolling displacements
        // the codes rotate into the tangent plane differently (LAMMPS only where psi.n > 0),
        // which the falling sample's lowest sphere can feel by a step.
        let steps = if xc_contact().1.is_empty() { 0.5 } else { 1.5 };
        assert!(
            (g.t_contact - l.t_contact).abs() < steps * dt,
            "seed {seed}: first floor contact at {} s (grainfall) and {} s (LAMMPS), dt {dt} s",
            g.t_contact,
            l.t_contact
        );
        runs.push((seed, g, l));
    }

    // 3. Tolerances from the scatter between packings: s, the sample SD over the seeds of
    // grainfall's values. Two single runs of different packings differ by SD sqrt(2) sigma;
    // with sigma estimated by s from n runs, the 95% range of such a difference is
    // t(95%, n - 1) sqrt(2) s. A difference between the codes on the same packing within it is
    // below what a study of one run per packing can resolve. (Never below the resolution of a
    // quantity: a time found on a step or a series row.)
    let names: Vec<&str> = measures(&runs[0].1).iter().map(|m| m.name).collect();
    let t95 = student_t95(runs.len() - 1);
    let mut report = Vec::new();
    let mut failures = Vec::new();
    let mut csv =
        String::from("quantity,seed,grainfall,lammps,difference,scatter_sd,tolerance,asserted\n");
    for (k, name) in names.iter().enumerate() {
        let gm: Vec<Measure> = runs.iter().map(|r| measures(&r.1).swap_remove(k)).collect();
        let gv: Vec<f64> = gm.iter().map(|m| m.value).collect();
        let lv: Vec<f64> = runs.iter().map(|r| measures(&r.2)[k].value).collect();
        let asserted = gm[0].asserted;
        let s = sd(&gv);
        let resolution = gm.iter().map(|m| m.resolution).fold(0.0, f64::max);
        let tol = (t95 * 2f64.sqrt() * s).max(resolution);
        let worst = gv
            .iter()
            .zip(&lv)
            .map(|(a, b)| (b - a).abs())
            // (a NaN, e.g. from a quantity infinite in both codes, stays NaN and fails)
            .fold(0.0, |m: f64, x| {
                if m.is_nan() || x.is_nan() {
                    f64::NAN
                } else {
                    m.max(x)
                }
            });
        let pass = worst <= tol;
        let mean_gf = gv.iter().sum::<f64>() / gv.len() as f64;
        let mean_diff = gv.iter().zip(&lv).map(|(a, b)| b - a).sum::<f64>() / gv.len() as f64;
        eprintln!(
            "{name:>33}: grainfall mean {mean_gf:.6e}, scatter SD {s:.3e}; LAMMPS - grainfall: \
             mean {mean_diff:+.3e}, worst |{worst:.3e}| (tolerance {tol:.3e}){}",
            match (pass, asserted) {
                (true, _) => "",
                (false, true) => "  FAIL",
                (false, false) => "  (beyond; reported only)",
            }
        );
        for (r, (a, b)) in runs.iter().zip(gv.iter().zip(&lv)) {
            csv.push_str(&format!(
                "{name},{},{a:.9e},{b:.9e},{:.9e},{s:.9e},{tol:.9e},{asserted}\n",
                r.0,
                b - a
            ));
        }
        report.push(serde_json::json!({
            "quantity": name,
            "seeds": runs.iter().map(|r| r.0).collect::<Vec<_>>(),
            "grainfall": gv,
            "lammps": lv,
            "scatter_sd": s,
            "tolerance": tol,
            "mean_difference": mean_diff,
            "worst_difference": worst,
            "asserted": asserted,
            "pass": pass,
        }));
        if asserted && !pass {
            failures.push(format!(
                "{name}: |LAMMPS - grainfall| up to {worst:.3e}, tolerance {tol:.3e}"
            ));
        }
    }
    let json = serde_json::json!({
        "lammps": lmp.display().to_string(),
        "seeds": seeds,
        "h0_mm": h0_mm,
        "lammps_tsuji_e_in": LAMMPS_E_IN,
        "lammps_version": lammps_version(&lmp),
        "tolerance_rule": "max(t(95%, n-1) sqrt(2) SD over the seeds of grainfall's values, resolution)",
        "t95": t95,
        "lammps_restitution": e_lmp,
        "grainfall_beta": beta,
        "quantities": report,
    });
    std::fs::write(
        out.join("crosscode.json"),
        serde_json::to_string_pretty(&json).unwrap(),
    )
    .unwrap();
    std::fs::write(out.join("crosscode.csv"), csv).unwrap();

    // 4. The kinetic energy of the first packing in both codes.
    let (seed, g, l) = &runs[0];
    let root_l = sc.physics.mass_scaling.sqrt();
    let pts = |r: &DropRun| r.series.iter().map(|s| (s.0 / root_l, s.1)).collect();
    let series = [
        Series {
            label: "grainfall".into(),
            points: pts(g),
        },
        Series {
            label: "LAMMPS".into(),
            points: pts(l),
        },
    ];
    let title = format!(
        "Kinetic energy of the quick sample (seed {seed}) dropped from {h0_mm} mm: grainfall and LAMMPS"
    );
    let note = format!(
        "Translational + rotational, every {SERIES_EVERY} steps; Tsuji dashpot (LAMMPS e_in \
         {LAMMPS_E_IN}, grainfall beta {beta:.5}), same packing, walls, dt and gravity."
    );
    plot::save(
        &Plot {
            title: &title,
            x_label: "time since the release (real-equivalent s)",
            y_label: "kinetic energy (J)",
            series: &series,
            style: Style::Line,
            y_log: true,
            lines: &[RefLine {
                label: "first floor contact".into(),
                vertical: true,
                at: g.t_contact / root_l,
            }],
            note: &note,
            ..Default::default()
        },
        &out.join("kinetic_energy"),
    )
    .unwrap();

    assert!(failures.is_empty(), "{}", failures.join("\n"));
    if keep.is_none() {
        let _ = std::fs::remove_dir_all(&out);
    }
}
