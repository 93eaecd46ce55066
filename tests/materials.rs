//! A material of one's own: materials by name, their mixing, `[[pairs]]`, size distributions,
//! and a polydisperse mixture's drop from a scenario file (thread counts, a kill and resume).
//!
//! Tolerances:
//! - Kolmogorov–Smirnov at the 0.1 % level on 10^5 draws: D < 1.949 / sqrt(n) = 0.00616 (the
//!   asymptotic critical value; a correct sampler fails it with probability 0.001, and the
//!   seed is fixed, so the outcome is too). A sampler off by 10 % in spread fails it.
//! - Sieve mass fractions of 6000 spheres: the counts per class are fixed by the fractions,
//!   so only the spread of d³ within a class moves a drawn fraction; it must be within 4
//!   standard errors of the requested one (the error from the drawn d³'s own spread), plus
//!   the rounding of the count to whole spheres (one sphere's share of the class).
//! - Hertz with mixed E*, R*, m*: the contact time and peak force of a glass sphere on a steel
//!   one within 1 % of Johnson's closed form (the impact's step is 1/500 of the contact time,
//!   which resolves both to about 1e-4).
//! - A `[[pairs]]` restitution is turned into a beta by bisection to 1e-5 at one speed and
//!   size; measured at another speed and size it must hold within 2e-3 (e depends on beta
//!   alone for Hertz with a reduced-mass dashpot; what is left is the step's resolution of
//!   the release, about 1e-4, with margin).

use crate::common;
use grainfall::io::scenario::Scenario;
use grainfall::protocol::impact::{run_impact, HertzImpact, ImpactSpec, Target};
use grainfall::psd::{self, Component, SizeLaw};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn scenario(rel: &str) -> Scenario {
    Scenario::from_file(&Path::new(ROOT).join(rel)).unwrap()
}

/// The KS statistic of `draws` against the distribution function `cdf`.
fn ks(draws: &mut [f64], cdf: impl Fn(f64) -> f64) -> f64 {
    draws.sort_by(f64::total_cmp);
    let n = draws.len() as f64;
    draws
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = cdf(x);
            (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
        })
        .fold(0.0, f64::max)
}

#[test]
fn continuous_draws_pass_kolmogorov_smirnov_at_the_0_1_percent_level() {
    let n = 100_000;
    let critical = 1.949 / (n as f64).sqrt();
    let laws = [
        SizeLaw::Normal {
            d50: 2.5e-3,
            sd: 0.25e-3,
            lo: 1.75e-3,
            hi: 3.25e-3,
        },
        SizeLaw::LogNormal {
            d50: 2.5e-3,
            sigma: 0.2,
            lo: 2.0e-3,
            hi: 3.2e-3,
        },
        SizeLaw::Uniform {
            lo: 2.0e-3,
            hi: 3.0e-3,
        },
    ];
    for (seed, law) in (11..).zip(laws) {
        let comp = [Component {
            material: 0,
            law,
            mass_fraction: 1.0,
        }];
        let mut d: Vec<f64> = psd::draw(&comp, n, seed).into_iter().map(|x| x.0).collect();
        let (lo, hi) = law.limits();
        assert!(
            d.iter().all(|&x| x >= lo && x <= hi),
            "{law:?}: outside the limits"
        );
        let stat = ks(&mut d, |x| law.cdf(x));
        println!("{law:?}: KS D = {stat:.5} (critical {critical:.5})");
        assert!(stat < critical, "{law:?}: D = {stat}");
        // The test can fail: the same draws against a law 10 % wider do.
        let wider = match law {
            SizeLaw::Normal { d50, sd, lo, hi } => SizeLaw::Normal {
                d50,
                sd: sd * 1.1,
                lo,
                hi,
            },
            SizeLaw::LogNormal { d50, sigma, lo, hi } => SizeLaw::LogNormal {
                d50,
                sigma: sigma * 1.1,
                lo,
                hi,
            },
            SizeLaw::Uniform { lo, hi } => SizeLaw::Uniform {
                lo: lo - 0.05 * (hi - lo),
                hi: hi + 0.05 * (hi - lo),
            },
            l => l,
        };
        let off = ks(&mut d, |x| wider.cdf(x));
        println!("  against a 10 % wider law: D = {off:.5}");
        assert!(
            off > critical,
            "{law:?}: a 10 % wider law passes (D = {off})"
        );
    }
    // Reproducible from the seed, and another seed gives another sample.
    let comp = [Component {
        material: 0,
        law: laws[1],
        mass_fraction: 1.0,
    }];
    assert_eq!(psd::draw(&comp, 100, 5), psd::draw(&comp, 100, 5));
    assert_ne!(psd::draw(&comp, 100, 5), psd::draw(&comp, 100, 6));
}

#[test]
fn sieve_mass_fractions_hold_for_6000_spheres() {
    let mut sc = scenario("examples/scenarios/glass-beads.toml");
    sc.particles.count = 6000;
    let table = sc.material_table().unwrap();
    let spheres = sc.preparation_settings().unwrap().spheres.unwrap();
    assert_eq!(spheres.len(), 6000);
    let d3 = |r: f64| (2.0 * r).powi(3);
    let total: f64 = spheres.iter().map(|s| d3(s.0)).sum();
    for c in &table.components {
        let (lo, hi) = c.law.limits();
        let v: Vec<f64> = spheres
            .iter()
            .filter(|s| 2.0 * s.0 >= lo && 2.0 * s.0 < hi)
            .map(|s| d3(s.0))
            .collect();
        let m: f64 = v.iter().sum();
        let n = v.len() as f64;
        let mean = m / n;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let drawn = m / total;
        let se = drawn * sd / mean / n.sqrt();
        let tol = 4.0 * se + drawn / n;
        println!(
            "class {:.2}-{:.2} mm: {} spheres, mass fraction {drawn:.4} (requested {:.4}, tolerance {tol:.4})",
            lo * 1e3,
            hi * 1e3,
            v.len(),
            c.mass_fraction
        );
        assert!(
            (drawn - c.mass_fraction).abs() < tol,
            "{drawn} vs {}",
            c.mass_fraction
        );
    }
}

#[test]
fn unlike_spheres_give_hertz_with_the_mixed_moduli() {
    let sc = scenario("examples/scenarios/glass-beads.toml");
    let t = sc.material_table().unwrap();
    let (glass, steel) = (t.materials[0].clone(), t.materials[1].clone());
    assert_eq!(
        (glass.name.as_str(), steel.name.as_str()),
        ("glass", "steel")
    );
    // The mixing rules, from the file's E and nu (not through the code's own mixing).
    let part = |e: f64, nu: f64| (1.0 - nu * nu) / e;
    let e_star = 1.0 / (part(6.3e10, 0.22) + part(2.1e11, 0.29));
    let (r1, r2) = (1.2e-3, 1.6e-3);
    let m = |rho: f64, r: f64| rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let (m1, m2) = (m(2500.0, r1), m(7850.0, r2));
    let v = 0.3;
    let theory = HertzImpact::new(e_star, r1 * r2 / (r1 + r2), m1 * m2 / (m1 + m2), v);
    let mut spec = ImpactSpec::new(glass, Target::Sphere, v, 0.0).unwrap();
    spec.damping = grainfall::contact::DampingModel::None;
    spec.radius = r1;
    spec.target_material = Some(steel);
    spec.target_radius = Some(r2);
    let r = run_impact(&spec).unwrap();
    let dt = r.contact_time_s / theory.contact_time_s - 1.0;
    let df = r.max_force_n / theory.max_force_n - 1.0;
    println!(
        "glass on steel: contact time {:.4e} s (Hertz {:.4e}, {dt:+.2e}), peak force {:.4} N (Hertz {:.4}, {df:+.2e})",
        r.contact_time_s, theory.contact_time_s, r.max_force_n, theory.max_force_n
    );
    assert!(dt.abs() < 0.01 && df.abs() < 0.01, "{dt} {df}");
}

#[test]
fn a_pair_restitution_is_what_impact_measures_for_that_pair() {
    let sc = scenario("tests/data/tiny-mix.toml");
    let t = sc.material_table().unwrap();
    let drop = sc.drop_settings().unwrap();
    let pair = drop.pairs[0].clone();
    let beta = pair.beta.expect("the restitution became a beta");
    let at = |v: f64, r: f64, with_pair: bool| {
        let mut spec = ImpactSpec::new(t.materials[0].clone(), Target::Sphere, v, 0.0).unwrap();
        spec.damping = drop.damping;
        spec.radius = r;
        spec.target_material = Some(t.materials[1].clone());
        spec.target_radius = Some(1.3 * r);
        spec.pair = with_pair.then(|| pair.clone());
        run_impact(&spec).unwrap().restitution
    };
    // Another speed and size than the conversion's (0.1 m/s, the mass-median radius).
    let e = at(0.7, 2.0e-3, true);
    println!("al on st: pair beta {beta:.5}, restitution measured {e:.5} (requested 0.6)");
    assert!((e - 0.6).abs() < 2e-3, "{e}");
    // The drop's own beta (0.1) gives another restitution: the pair's is what acts.
    let e_drop = at(0.7, 2.0e-3, false);
    assert!((e_drop - 0.6).abs() > 0.05, "{e_drop}");
}

#[test]
fn bad_material_keys_name_the_file_line_and_field() {
    let text = std::fs::read_to_string(Path::new(ROOT).join("examples/scenarios/glass-beads.toml"))
        .unwrap();
    let cases = [
        (
            "poisson = 0.29",
            "poisson = 0.7",
            "materials[1].poisson",
            14,
        ),
        ("wall = \"steel\"", "wall = \"brass\"", "container.wall", 32),
        (
            "mass_fraction = 0.45",
            "mass_fraction = 1.45",
            "particles.sieve[1].mass_fraction",
            24,
        ),
        (
            "material = \"glass\", d_min_mm = 2.8",
            "material = \"gold\", d_min_mm = 2.8",
            "particles.sieve[2].material",
            25,
        ),
    ];
    for (from, to, field, line) in cases {
        let bad = text.replacen(from, to, 1);
        assert_ne!(bad, text);
        let e = Scenario::from_str_named(&bad, "g.toml").unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains(field) && s.starts_with(&format!("g.toml:{line}:")),
            "{s}"
        );
    }
    let e = Scenario::from_str_named(
        &format!("{text}\n[[pairs]]\nmaterials = [\"glass\", \"steel\"]\nrestitution = 0.5\n"),
        "g.toml",
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("pairs[0].restitution") && e.to_string().contains("tsuji"),
        "{e}"
    );
}

/// A scratch folder of this test process.
fn work_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainfall-mat-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_polydisperse_mixture_drops_resumes_and_ignores_the_thread_count() {
    let dir = work_dir();
    let bin = env!("CARGO_BIN_EXE_grainfall");
    let sample = dir.join("mix.sample");
    let o = Command::new(bin)
        .args([
            "prepare",
            &format!("{ROOT}/tests/data/tiny-mix.toml"),
            "--threads",
            "2",
            "--out",
        ])
        .arg(&sample)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let drop = |out: &Path, threads: &str, resume: bool| {
        let mut c = Command::new(bin);
        c.args([
            "drop",
            "--checkpoint-every-steps",
            "4000",
            "--threads",
            threads,
            "--sample",
        ])
        .arg(&sample)
        .arg("--out")
        .arg(out);
        if resume {
            c.arg("--resume");
        }
        c.stdout(Stdio::null()).stderr(Stdio::piped());
        c
    };
    let (a, b, c) = (dir.join("a"), dir.join("b"), dir.join("c"));
    for (out, threads) in [(&a, "1"), (&b, "2")] {
        let o = drop(out, threads, false).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let sa = common::summary_without_wall_clock(&a);
    assert_eq!(
        sa,
        common::summary_without_wall_clock(&b),
        "1 and 2 threads differ"
    );
    let report = &sa["sample"];
    assert!(
        report["column_rule"]
            .as_str()
            .unwrap()
            .contains("d50 by mass"),
        "{report}"
    );
    let groups: Vec<&str> = report["segregation"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["group"].as_str().unwrap())
        .collect();
    assert!(
        groups.contains(&"material al") && groups.contains(&"material st"),
        "{groups:?}"
    );
    assert_eq!(report["grading"]["classes"].as_array().unwrap().len(), 2);
    // Killed once it has written a checkpoint, then resumed on another thread count.
    let mut child = drop(&c, "2", false).spawn().unwrap();
    let t0 = Instant::now();
    while !c.join("checkpoint.bin").exists() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(150));
    let killed = child.try_wait().unwrap().is_none();
    child.kill().ok();
    child.wait().unwrap();
    let o = drop(&c, "1", true).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    println!("killed mid-run: {killed}");
    assert!(killed, "the drop finished before the kill");
    assert_eq!(
        sa,
        common::summary_without_wall_clock(&c),
        "the resumed drop differs"
    );
    let (oa, oc) = (common::run_outputs(&a), common::run_outputs(&c));
    assert_eq!(oa.len(), oc.len());
    for ((name, x), (_, y)) in oa.iter().zip(&oc) {
        assert!(x == y, "{name} differs");
    }
}

#[test]
fn the_glass_beads_example_resolves_as_written() {
    let sc = scenario("examples/scenarios/glass-beads.toml");
    let t = sc.material_table().unwrap();
    assert_eq!(t.names(), ["glass", "steel"]);
    assert_eq!(t.sphere_materials, 1);
    assert_eq!(t.wall, grainfall::walls::WallMaterial::Material(1));
    // E = 63 GPa and nu = 0.22 give G = E / (2 (1 + nu)).
    assert!((t.materials[0].shear_modulus - 6.3e10 / 2.44).abs() < 1.0);
    let fractions: Vec<f64> = t.components.iter().map(|c| c.mass_fraction).collect();
    assert_eq!(fractions, [0.25, 0.45, 0.30]);
    let prep = sc.preparation_settings().unwrap();
    assert_eq!(prep.spheres.as_ref().unwrap().len(), 3000);
    assert_eq!(prep.more_materials.len(), 1);
    // The file's grading: d50 by mass inside the middle class.
    let drop = sc.drop_settings().unwrap();
    assert!(
        drop.diameter > 2.36e-3 && drop.diameter < 2.8e-3,
        "{}",
        drop.diameter
    );
}

#[test]
fn an_imported_packing_takes_the_scenarios_named_materials_and_wall() {
    use grainfall::io::packing::{read_csv, sample_from_packing, ImportSettings};
    let mut csv = String::from("id,x,y,z,radius\n");
    for k in 0..8 {
        let (x, y, z) = ((k % 2) as f64, ((k / 2) % 2) as f64, (k / 4) as f64);
        csv += &format!(
            "{k},{},{},{},0.00125\n",
            0.00125 + 0.0026 * x,
            0.00125 + 0.0026 * y,
            0.00125 + 0.0026 * z
        );
    }
    let p = read_csv(&csv, "p.csv").unwrap();
    let settings = ImportSettings {
        scenario: scenario("examples/scenarios/glass-beads.toml"),
        container: None,
        source: "p.csv".into(),
        ..Default::default()
    };
    let (mut sample, _) = sample_from_packing(&p, &settings).unwrap();
    let names: Vec<&str> = sample
        .sim
        .materials
        .iter()
        .map(|m| m.name.as_str())
        .collect();
    assert_eq!(names, ["glass", "steel"]);
    assert!(sample
        .sim
        .walls
        .walls
        .iter()
        .all(|w| w.material == grainfall::walls::WallMaterial::Material(1)));
    sample.sim.run(10).unwrap();
}
