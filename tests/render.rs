//! `grainfall render` draws what the snapshots hold: frames decode as PNG, a sphere lands on
//! the pixels its position projects to, in the colour-map colour of its value (the map's two
//! ends for the slowest and fastest sphere), on the background elsewhere; the GIF has one
//! frame per snapshot; a folder without snapshots, a missing and a corrupt snapshot give
//! errors that name them. And a drop's snapshots at given real-equivalent times come at the
//! first point after each, leaving the run bit-identical.

use crate::common::grainfall;
use grainfall::io::render::{
    load_walls, open_run, viridis, ColorBy, RenderOptions, Scene, View, MATERIAL_COLORS,
};
use grainfall::io::vtk::{read_pvd, read_vtp, write_vtp, write_walls_vtp, PvdIndex};
use grainfall::math::Vec3;
use grainfall::walls::Wall;
use grainfall::{ContactModel, Material, Simulation};
use std::path::{Path, PathBuf};

/// A fresh folder under the system's temporary folder.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainfall-render-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Spheres `(centre m, radius m, velocity m/s)`, no gravity, nothing evaluated.
fn sim_of(spheres: &[([f64; 3], f64, [f64; 3])]) -> Simulation {
    let mut sim = Simulation::new(ContactModel::default(), Vec3::ZERO);
    let m = sim.add_material(Material::paper_aluminium()).unwrap();
    for (k, (p, r, v)) in spheres.iter().enumerate() {
        sim.add_sphere(Vec3::new(p[0], p[1], p[2]), *r, m).unwrap();
        sim.particles.set_vel(k, Vec3::new(v[0], v[1], v[2]));
    }
    sim
}

/// A run folder `dir` with one snapshot per state of `frames`, at the real-equivalent times
/// `times` (s), and a summary.json with sqrt(L) = `root_l`.
fn run_folder(dir: &Path, frames: &[Simulation], times: &[f64], root_l: f64) {
    let vtk = dir.join("vtk");
    std::fs::create_dir_all(&vtk).unwrap();
    let mut idx = PvdIndex::new();
    for (k, (sim, t)) in frames.iter().zip(times).enumerate() {
        let name = format!("particles_{k:04}_interval.vtp");
        write_vtp(&vtk.join(&name), sim).unwrap();
        idx.push(*t, name);
    }
    idx.write(&vtk.join("particles.pvd")).unwrap();
    let summary = format!(
        r#"{{"test": "T1", "material": "aluminium", "sim_time_s": {}, "real_time_s": 1.0}}"#,
        root_l
    );
    std::fs::write(dir.join("summary.json"), summary).unwrap();
}

/// The colour of pixel (x, y) of `img` (the pixel that holds that point).
fn pixel(img: &image::RgbImage, (x, y): (f64, f64)) -> [u8; 3] {
    img.get_pixel(x.floor() as u32, y.floor() as u32).0
}

/// Whether two colours agree to within `tol` in every channel.
fn near(a: [u8; 3], b: [u8; 3], tol: i32) -> bool {
    a.iter()
        .zip(&b)
        .all(|(x, y)| (i32::from(*x) - i32::from(*y)).abs() <= tol)
}

#[test]
fn a_sphere_is_drawn_where_it_is_to_scale_on_the_background() {
    let dir = temp_dir("where");
    // A sphere high up on the left, one low on the right, both at rest.
    let a = [0.0, 0.0, 0.05];
    let b = [0.1, 0.0, 0.01];
    let r = 0.004;
    run_folder(
        &dir,
        &[sim_of(&[(a, r, [0.0; 3]), (b, r, [0.0; 3])])],
        &[0.0],
        1.0,
    );
    let run = open_run(&dir).unwrap();
    let snap = read_vtp(&run.index[0].1).unwrap();
    for view in [View::Side, View::Top] {
        let opts = RenderOptions {
            view,
            height_px: 400,
            ..RenderOptions::default()
        };
        let scene = Scene::new(&run, &[&snap], &opts).unwrap();
        let img = scene.draw(&snap, 0.0, None).unwrap();
        assert_eq!(img.dimensions(), scene.size());
        let slow = viridis(0.0);
        for c in [a, b] {
            let (x, y) = scene.project(c);
            assert!(
                near(pixel(&img, (x, y)), slow, 6),
                "{view:?}: centre {:?}",
                pixel(&img, (x, y))
            );
            // The disc has the sphere's radius: inside at 0.8 r, background at 1.3 r.
            let rp = r * scene.pixels_per_m();
            assert!(rp > 10.0, "{rp} px");
            for (dx, dy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
                let inside = pixel(&img, (x + 0.8 * rp * dx, y + 0.8 * rp * dy));
                let outside = pixel(&img, (x + 1.3 * rp * dx, y + 1.3 * rp * dy));
                assert_ne!(inside, [255, 255, 255], "{view:?}: inside at 0.8 r");
                // The floor lies under the low sphere in the side view.
                if !(view == View::Side && c == b && dy > 0.0) {
                    assert_eq!(outside, [255, 255, 255], "{view:?}: outside at 1.3 r");
                }
            }
        }
        // Far from both: background.
        let mid = scene.project([0.05, 0.0, 0.03]);
        assert_eq!(pixel(&img, mid), [255, 255, 255], "{view:?}");
        // Side view: z up (the high sphere above the low one); x to the right in both.
        let (pa, pb) = (scene.project(a), scene.project(b));
        assert!(pb.0 > pa.0);
        if view == View::Side {
            assert!(pa.1 < pb.1, "higher z is higher in the picture");
            // The floor z = 0 is drawn below the low sphere.
            let floor = scene.project([0.1, 0.0, 0.0]);
            assert_ne!(pixel(&img, (floor.0, floor.1 + 1.0)), [255, 255, 255]);
        }
    }
}

#[test]
fn walls_seen_edge_on_are_drawn_where_they_are() {
    let dir = temp_dir("walls");
    let mut sim = sim_of(&[([0.025, 0.025, 0.03], 0.004, [0.0; 3])]);
    for (name, p, n) in [
        ("floor", Vec3::ZERO, Vec3::Z),
        ("x-", Vec3::ZERO, Vec3::X),
        ("x+", Vec3::new(0.05, 0.0, 0.0), -Vec3::X),
        ("y-", Vec3::ZERO, Vec3::Y),
        ("y+", Vec3::new(0.0, 0.05, 0.0), -Vec3::Y),
    ] {
        sim.walls.add(Wall::new(name, p, n).unwrap());
    }
    run_folder(&dir, std::slice::from_ref(&sim), &[0.0], 1.0);
    write_walls_vtp(&dir.join("vtk/walls_0000_interval.vtp"), &sim).unwrap();
    let run = open_run(&dir).unwrap();
    assert!(run.walls[0].is_some());
    let snap = read_vtp(&run.index[0].1).unwrap();
    let walls = load_walls(&run, &[0]).unwrap().remove(0).unwrap();
    let grey = [120, 120, 120];
    for view in [View::Side, View::Top] {
        let opts = RenderOptions {
            view,
            height_px: 400,
            ..RenderOptions::default()
        };
        let scene = Scene::with_walls(&run, &[&snap], &[&walls], &opts).unwrap();
        let img = scene
            .draw_with_walls(&snap, Some(&walls), 0.0, None)
            .unwrap();
        // The side walls x = 0 and x = 0.05 in both views (the y walls face the viewer in the
        // side view and are not drawn over the spheres); the floor from the side.
        let z_mid = 0.02;
        for x in [0.0, 0.05] {
            let at = scene.project([x, 0.01, z_mid]);
            assert_eq!(pixel(&img, at), grey, "{view:?}: wall at x = {x}");
        }
        if view == View::Side {
            assert_eq!(pixel(&img, scene.project([0.01, 0.0, 0.0])), grey, "floor");
        } else {
            assert_eq!(
                pixel(&img, scene.project([0.01, 0.05, 0.0])),
                grey,
                "y+ from above"
            );
        }
        // Inside the box, away from the sphere: background; the sphere: its colour.
        assert_eq!(
            pixel(&img, scene.project([0.01, 0.01, 0.01])),
            [255, 255, 255],
            "{view:?}"
        );
        let centre = pixel(&img, scene.project([0.025, 0.025, 0.03]));
        assert!(near(centre, viridis(0.0), 6), "{view:?}: {centre:?}");
    }
}

#[test]
fn the_slowest_and_fastest_spheres_get_the_ends_of_the_colour_map() {
    let dir = temp_dir("colours");
    let root_l = 1000f64.sqrt();
    let (a, b) = ([0.0, 0.0, 0.02], [0.05, 0.01, 0.02]);
    run_folder(
        &dir,
        &[sim_of(&[
            (a, 0.004, [0.0; 3]),
            (b, 0.004, [0.0, 0.0, -2.0]),
        ])],
        &[0.1],
        root_l,
    );
    let run = open_run(&dir).unwrap();
    assert_eq!(run.time_scale, Some(root_l));
    let snap = read_vtp(&run.index[0].1).unwrap();
    let opts = RenderOptions {
        color: ColorBy::Speed,
        height_px: 300,
        ..RenderOptions::default()
    };
    let scene = Scene::new(&run, &[&snap], &opts).unwrap();
    // Speeds are real-equivalent: 2 m/s simulated is 2 sqrt(L) m/s real.
    let (lo, hi) = scene.range();
    assert_eq!(lo, 0.0);
    assert!((hi - 2.0 * root_l).abs() < 1e-9, "{hi}");
    let img = scene.draw(&snap, 0.1, None).unwrap();
    assert!(near(pixel(&img, scene.project(a)), viridis(0.0), 6));
    assert!(near(pixel(&img, scene.project(b)), viridis(1.0), 6));
    // A range of the user's: the fast sphere at its middle.
    let opts = RenderOptions {
        range: Some((0.0, 4.0 * root_l)),
        ..opts
    };
    let scene = Scene::new(&run, &[&snap], &opts).unwrap();
    let img = scene.draw(&snap, 0.1, None).unwrap();
    assert!(near(pixel(&img, scene.project(b)), viridis(0.5), 6));
    // Height: the map over the lowest to the highest centre.
    let low = [0.0, 0.0, 0.01];
    run_folder(
        &dir,
        &[sim_of(&[(low, 0.004, [0.0; 3]), (b, 0.004, [0.0; 3])])],
        &[0.1],
        root_l,
    );
    let snap = read_vtp(&open_run(&dir).unwrap().index[0].1).unwrap();
    let opts = RenderOptions {
        color: ColorBy::Height,
        height_px: 300,
        ..RenderOptions::default()
    };
    let scene = Scene::new(&run, &[&snap], &opts).unwrap();
    assert_eq!(scene.range(), (10.0, 20.0));
    let img = scene.draw(&snap, 0.1, None).unwrap();
    assert!(near(pixel(&img, scene.project(low)), viridis(0.0), 6));
    assert!(near(pixel(&img, scene.project(b)), viridis(1.0), 6));
    // Material: material 0's colour.
    let opts = RenderOptions {
        color: ColorBy::Material,
        ..opts
    };
    let scene = Scene::new(&run, &[&snap], &opts).unwrap();
    let img = scene.draw(&snap, 0.1, None).unwrap();
    assert!(near(pixel(&img, scene.project(low)), MATERIAL_COLORS[0], 6));
}

#[test]
fn frames_decode_and_the_gif_has_one_frame_per_snapshot() {
    let dir = temp_dir("cli");
    let frames: Vec<Simulation> = (0..4)
        .map(|k| {
            let z = 0.1 - 0.02 * k as f64;
            sim_of(&[
                ([0.0, 0.0, z], 0.004, [0.0, 0.0, -(k as f64)]),
                ([0.02, 0.0, z + 0.01], 0.004, [0.0; 3]),
            ])
        })
        .collect();
    run_folder(&dir, &frames, &[0.0, 0.1, 0.2, 0.3], 1.0);
    let out = dir.join("frames");
    let gif = out.join("drop.gif");
    let montage = dir.join("montage.png");
    let (ok, text) = grainfall(&[
        "render",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--animation",
        gif.to_str().unwrap(),
        "--montage",
        montage.to_str().unwrap(),
        "--height-px",
        "300",
    ]);
    assert!(ok, "{text}");
    let mut size = None;
    for k in 0..4 {
        let img = image::open(out.join(format!("frame_{k:03}.png")))
            .unwrap_or_else(|e| panic!("frame {k}: {e}"))
            .to_rgb8();
        assert_eq!(img.height(), 300);
        assert_eq!(*size.get_or_insert(img.dimensions()), img.dimensions());
    }
    assert!(!out.join("frame_004.png").exists());
    use image::AnimationDecoder;
    let decoder = image::codecs::gif::GifDecoder::new(std::fs::File::open(&gif).unwrap()).unwrap();
    let gif_frames = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(gif_frames.len(), 4);
    assert_eq!(gif_frames[0].buffer().dimensions(), size.unwrap());
    // The montage: the four side by side, as high as a frame and wider.
    let m = image::open(&montage).unwrap().to_rgb8();
    assert_eq!(m.height(), 300);
    assert!(m.width() > size.unwrap().0, "{} px", m.width());

    // Nearest snapshots to given times, in the order given, listed in frames.csv.
    let out2 = dir.join("at");
    let (ok, text) = grainfall(&[
        "render",
        dir.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
        "--at-real-s",
        "0.26,0.04",
        "--view",
        "top",
        "--color",
        "contacts",
    ]);
    assert!(ok, "{text}");
    let csv = std::fs::read_to_string(out2.join("frames.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 3, "{csv}");
    assert!(
        rows[1].starts_with("frame_000.png,particles_0003_interval.vtp,0.3,0.26"),
        "{csv}"
    );
    assert!(
        rows[2].starts_with("frame_001.png,particles_0000_interval.vtp,0,0.04"),
        "{csv}"
    );
}

#[test]
fn missing_and_corrupt_snapshots_are_errors_that_name_them() {
    let dir = temp_dir("errors");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    // A folder with no snapshots.
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let (ok, text) = grainfall(&["render", empty.to_str().unwrap(), "--out", o]);
    assert!(!ok);
    assert!(
        text.contains("no VTK snapshots") && text.contains("empty"),
        "{text}"
    );
    assert!(!text.contains("panicked"), "{text}");
    let (ok, text) = grainfall(&["render", dir.join("nowhere").to_str().unwrap(), "--out", o]);
    assert!(!ok && text.contains("does not exist"), "{text}");
    // An index with no entry.
    let vtk = empty.join("vtk");
    std::fs::create_dir_all(&vtk).unwrap();
    PvdIndex::new().write(&vtk.join("particles.pvd")).unwrap();
    let (ok, text) = grainfall(&["render", empty.to_str().unwrap(), "--out", o]);
    assert!(!ok && text.contains("lists no snapshot"), "{text}");

    // A snapshot the index lists is missing, another is corrupt.
    let run = dir.join("run");
    let frames = [
        sim_of(&[([0.0, 0.0, 0.01], 0.004, [0.0; 3])]),
        sim_of(&[([0.0, 0.0, 0.02], 0.004, [0.0; 3])]),
    ];
    run_folder(&run, &frames, &[0.0, 0.1], 1.0);
    let r = run.to_str().unwrap();
    std::fs::remove_file(run.join("vtk/particles_0001_interval.vtp")).unwrap();
    let (ok, text) = grainfall(&["render", r, "--out", o]);
    assert!(
        !ok && text.contains("particles_0001_interval.vtp"),
        "{text}"
    );
    // The first one alone still renders.
    let (ok, text) = grainfall(&["render", r, "--out", o, "--at-real-s", "0"]);
    assert!(ok, "{text}");
    std::fs::write(
        run.join("vtk/particles_0001_interval.vtp"),
        "<VTKFile type=\"PolyData\">",
    )
    .unwrap();
    let (ok, text) = grainfall(&["render", r, "--out", o]);
    assert!(
        !ok && text.contains("particles_0001_interval.vtp") && text.contains("Piece"),
        "{text}"
    );
    // A region far wider than high would be too large a frame.
    let wide = dir.join("wide");
    run_folder(
        &wide,
        &[sim_of(&[
            ([0.0, 0.0, 0.01], 0.004, [0.0; 3]),
            ([100.0, 0.0, 0.01], 0.004, [0.0; 3]),
        ])],
        &[0.0],
        1.0,
    );
    let (ok, text) = grainfall(&["render", wide.to_str().unwrap(), "--out", o]);
    assert!(
        !ok && text.contains("pixels wide") && text.contains("--height-px"),
        "{text}"
    );
    // Options out of range name themselves.
    for (args, want) in [
        (&["--height-px", "5"][..], "--height-px"),
        (&["--range", "3,1"][..], "--range"),
        (&["--animation", "x.mp4"][..], ".gif"),
        (&["--at-real-s", "-1"][..], "--at-real-s"),
        (&["--mass-scaling", "0"][..], "--mass-scaling"),
    ] {
        let mut a = vec!["render", r, "--out", o, "--at-real-s", "0"];
        if want == "--at-real-s" {
            a.truncate(4);
        }
        a.extend_from_slice(args);
        let (ok, text) = grainfall(&a);
        assert!(!ok && text.contains(want), "{args:?}: {text}");
    }
}

#[test]
fn a_drop_writes_snapshots_at_given_times_and_stays_bit_identical() {
    let dir = temp_dir("drop");
    let sample = dir.join("tiny.sample");
    let tiny = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tiny.toml");
    let s = sample.to_str().unwrap();
    let (ok, text) = grainfall(&["prepare", tiny, "--out", s]);
    assert!(ok, "{text}");
    let (with, without) = (dir.join("with"), dir.join("without"));
    let times = [0.0, 0.013, 0.03, 0.045, 5.0];
    let list = times.map(|t| t.to_string()).join(",");
    let (ok, text) = grainfall(&[
        "drop",
        "--sample",
        s,
        "--out",
        with.to_str().unwrap(),
        "--snapshot-at-real-s",
        &list,
    ]);
    assert!(ok, "{text}");
    let (ok, text) = grainfall(&["drop", "--sample", s, "--out", without.to_str().unwrap()]);
    assert!(ok, "{text}");
    let hash = |d: &Path| {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap())
                .unwrap();
        (
            v["state_hash"].as_str().unwrap().to_string(),
            v["dt_s"].as_f64().unwrap(),
        )
    };
    let (h1, dt) = hash(&with);
    let (h2, _) = hash(&without);
    assert_eq!(h1, h2, "the snapshot times changed the run");
    // tiny.toml writes an interval snapshot every 0.02 s: 0 is the start's, 0.013, 0.03 and
    // 0.045 get their own, each at most checks.every_steps (100) steps late; 5 s never comes.
    let root_l = 1000f64.sqrt();
    let late = 100.0 * dt / root_l;
    let pvd = read_pvd(&with.join("vtk/particles.pvd")).unwrap();
    let timed: Vec<f64> = pvd
        .entries()
        .iter()
        .filter(|e| e.1.ends_with("_time.vtp"))
        .map(|e| e.0)
        .collect();
    assert_eq!(timed.len(), 3, "{:?}", pvd.entries());
    for (t, want) in timed.iter().zip([0.013, 0.03, 0.045]) {
        assert!(
            *t >= want - 0.5 * dt / root_l && *t <= want + late,
            "{t} for {want}"
        );
    }
    let other = read_pvd(&without.join("vtk/particles.pvd")).unwrap();
    assert_eq!(pvd.len(), other.len() + 3);
    // Rendering them at those times picks them.
    let out = dir.join("frames");
    let (ok, text) = grainfall(&[
        "render",
        with.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--at-real-s",
        &list,
        "--height-px",
        "200",
    ]);
    assert!(ok, "{text}");
    assert!(text.contains("particles_0000_start.vtp"), "{text}");
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), times.len() + 1);
}

/// `--first-contact` with several runs draws each run's first-contact snapshot, in the order
/// of the runs, in one region (frames of one size) and colour range; a run without one is an
/// error naming its index file.
#[test]
fn first_contact_frames_of_several_runs_side_by_side() {
    let dir = temp_dir("first-contact");
    let mut runs = Vec::new();
    for (r, z0) in [(0usize, 0.05), (1, 0.2)] {
        let run = dir.join(format!("run{r}"));
        let vtk = run.join("vtk");
        std::fs::create_dir_all(&vtk).unwrap();
        let mut idx = PvdIndex::new();
        for (k, kind) in ["start", "interval", "first_contact", "interval"]
            .iter()
            .enumerate()
        {
            let z = z0 - 0.01 * k as f64;
            let sim = sim_of(&[([0.0, 0.0, z], 0.004, [0.0, 0.0, -(k as f64)])]);
            let name = format!("particles_{k:04}_{kind}.vtp");
            write_vtp(&vtk.join(&name), &sim).unwrap();
            idx.push(0.1 * k as f64 + r as f64, name);
        }
        idx.write(&vtk.join("particles.pvd")).unwrap();
        runs.push(run);
    }
    let out = dir.join("fig17");
    let montage = dir.join("fig17.png");
    let (ok, text) = grainfall(&[
        "render",
        runs[0].to_str().unwrap(),
        runs[1].to_str().unwrap(),
        "--first-contact",
        "--out",
        out.to_str().unwrap(),
        "--montage",
        montage.to_str().unwrap(),
        "--height-px",
        "300",
        "--mass-scaling",
        "1",
    ]);
    assert!(ok, "{text}");
    let csv = std::fs::read_to_string(out.join("frames.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 3, "{csv}");
    assert!(
        rows[1].starts_with("frame_000.png,particles_0002_first_contact.vtp,0.2,"),
        "{csv}"
    );
    assert!(
        rows[2].starts_with("frame_001.png,particles_0002_first_contact.vtp,1.2,"),
        "{csv}"
    );
    let a = image::open(out.join("frame_000.png")).unwrap().to_rgb8();
    let b = image::open(out.join("frame_001.png")).unwrap().to_rgb8();
    assert_eq!(a.dimensions(), b.dimensions());
    let m = image::open(&montage).unwrap().to_rgb8();
    assert_eq!(m.height(), 300);
    // And --at-real-s cannot be given with it; a run without a first contact is refused.
    let (ok, text) = grainfall(&[
        "render",
        runs[0].to_str().unwrap(),
        "--first-contact",
        "--at-real-s",
        "0.1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && text.contains("cannot be used with"), "{text}");
    let plain = dir.join("plain");
    let frames = vec![sim_of(&[([0.0, 0.0, 0.05], 0.004, [0.0; 3])])];
    run_folder(&plain, &frames, &[0.0], 1.0);
    let (ok, text) = grainfall(&[
        "render",
        plain.to_str().unwrap(),
        "--first-contact",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        !ok && text.contains("no first-contact snapshot") && text.contains("particles.pvd"),
        "{text}"
    );
}
