//! Pictures of the spheres of a run folder's VTK snapshots (`grainfall render`): one PNG per
//! chosen snapshot and an optional animated GIF, both encoded by the [`image`] crate.
//!
//! Each sphere is a disc of its true radius in an orthographic view: `side` looks along +y
//! (x to the right, z up, gravity down the picture, as in the paper's Fig. 9), `top` looks
//! down along -z (x to the right, y up). Discs are drawn far to near (the painter's
//! algorithm), shaded as a sphere lit from the upper left and front, with anti-aliased edges.
//! Every frame of one rendering shares the view, the scale and the colour range (fixed over
//! all chosen snapshots), so that the frames compare and animate. Each frame carries its
//! colour bar (or the material legend), a scale bar and the real-equivalent time.
//!
//! Real-equivalent time: the index `vtk/particles.pvd` holds each snapshot's real-equivalent
//! seconds since the release (t / sqrt(L) for the mass-scaling factor L). Speeds are shown
//! real-equivalent too (v sqrt(L)); sqrt(L) comes from the run's `summary.json`
//! (`sim_time_s / real_time_s`), else from two snapshots' simulated and real-equivalent times,
//! else from [`RenderOptions::time_scale`].
//!
//! Text uses the embedded DejaVu Sans font (the plots' font), laid out and rasterised by
//! `ab_glyph` (which plotters uses too), so no system font is needed.

use crate::error::{Error, Result};
use crate::io::vtk::{read_pvd, read_vtp, read_walls_vtp, VtpSnapshot, WallPolygon};
use crate::io::write_atomically;
use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use image::codecs::gif::{GifEncoder, Repeat};
use image::codecs::png::PngEncoder;
use image::{Delay, Frame, ImageEncoder, RgbImage, RgbaImage};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The direction the spheres are seen from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Along +y: x to the right, z up (the paper's Fig. 9); the spheres of smallest y in front.
    Side,
    /// Down along -z: x to the right, y up; the highest spheres in front.
    Top,
}

impl View {
    /// Its keyword (`side`, `top`).
    pub fn name(self) -> &'static str {
        match self {
            View::Side => "side",
            View::Top => "top",
        }
    }
}

/// What the colour of a sphere shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorBy {
    /// Speed |v|, real-equivalent m/s (viridis from 0 to the fastest sphere).
    Speed,
    /// Height of the centre above z = 0, mm (viridis from the lowest to the highest).
    Height,
    /// The sphere's material (one colour each, with a legend).
    Material,
    /// Contacts of the sphere (spheres and walls) in the last force evaluation (viridis
    /// from 0 to the most).
    Contacts,
}

impl ColorBy {
    /// Its keyword (`speed`, `height`, `material`, `contacts`).
    pub fn name(self) -> &'static str {
        match self {
            ColorBy::Speed => "speed",
            ColorBy::Height => "height",
            ColorBy::Material => "material",
            ColorBy::Contacts => "contacts",
        }
    }
}

/// How a rendering looks.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// The view.
    pub view: View,
    /// The colouring.
    pub color: ColorBy,
    /// Height of every frame, pixels (200 ..= 8000); the width follows from the view.
    pub height_px: u32,
    /// The colour range (low, high) in the field's display unit (m/s, mm, contacts); None:
    /// from the chosen snapshots. Ignored for `material`.
    pub range: Option<(f64, f64)>,
    /// The first line of each frame's label (None: the run's test name, or its folder name).
    pub title: Option<String>,
    /// sqrt(L), the factor from simulated to real-equivalent time (None: found in the run).
    pub time_scale: Option<f64>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            view: View::Side,
            color: ColorBy::Speed,
            height_px: 900,
            range: None,
            title: None,
            time_scale: None,
        }
    }
}

/// Smallest and largest frame height, pixels (the labels take 136 of them).
pub const HEIGHT_PX_RANGE: (u32, u32) = (200, 8000);

/// A run folder's snapshots, as listed by its index.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSnapshots {
    /// The folder the run was given as (for titles).
    pub run: PathBuf,
    /// The index file read (`vtk/particles.pvd`).
    pub pvd: PathBuf,
    /// `(real-equivalent time since the release s, .vtp file)` of each snapshot, in index
    /// order.
    pub index: Vec<(f64, PathBuf)>,
    /// The walls' snapshot beside each (`walls_NNNN_LABEL.vtp`), where the run wrote one.
    pub walls: Vec<Option<PathBuf>>,
    /// The test name of `summary.json`, when there is one.
    pub test: Option<String>,
    /// The material name of `summary.json` (the drop's material 0), when there is one.
    pub material: Option<String>,
    /// sqrt(L) from `summary.json` (`sim_time_s / real_time_s`), when it has both.
    pub time_scale: Option<f64>,
}

/// Opens the snapshots of `run`: a run folder (with `vtk/particles.pvd`), its `vtk` folder,
/// or a `.pvd` file.
///
/// # Errors
/// An error naming the folder when it has no snapshot index, or the index when it cannot be
/// read or lists no snapshot. (The snapshots themselves are read by [`load`].)
pub fn open_run(run: &Path) -> Result<RunSnapshots> {
    let pvd = if run.is_file() {
        run.to_path_buf()
    } else if run.join("vtk").join("particles.pvd").is_file() {
        run.join("vtk").join("particles.pvd")
    } else if run.join("particles.pvd").is_file() {
        run.join("particles.pvd")
    } else if !run.exists() {
        return Err(Error::Other(format!(
            "render: {} does not exist (give a run folder of grainfall drop, run or demo)",
            run.display()
        )));
    } else {
        return Err(Error::Other(format!(
            "render: {} has no VTK snapshots: no {} (a drop writes them when \
             output.vtk_every_real_s > 0 or with --snapshot-at-real-s)",
            run.display(),
            run.join("vtk").join("particles.pvd").display()
        )));
    };
    let idx = read_pvd(&pvd)?;
    if idx.is_empty() {
        return Err(Error::Other(format!(
            "render: {} lists no snapshot",
            pvd.display()
        )));
    }
    let base = pvd.parent().map(Path::to_path_buf).unwrap_or_default();
    let index: Vec<(f64, PathBuf)> = idx
        .entries()
        .iter()
        .map(|(t, f)| (*t, base.join(f)))
        .collect();
    let walls = index
        .iter()
        .map(|(_, f)| {
            let name = f.file_name()?.to_str()?;
            let w = f.with_file_name(format!("walls_{}", name.strip_prefix("particles_")?));
            w.is_file().then_some(w)
        })
        .collect();
    // summary.json sits in the run folder, the .pvd's parent's parent.
    let summary = base
        .parent()
        .map(|d| d.join("summary.json"))
        .filter(|p| p.is_file())
        .and_then(|p| std::fs::read_to_string(p).ok())
        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok());
    let text = |k: &str| {
        summary
            .as_ref()
            .and_then(|s| s.get(k))
            .and_then(|v| v.as_str())
            .map(str::to_string)
    };
    let num = |k: &str| {
        summary
            .as_ref()
            .and_then(|s| s.get(k))
            .and_then(|v| v.as_f64())
    };
    let time_scale = match (num("sim_time_s"), num("real_time_s")) {
        (Some(s), Some(r)) if s > 0.0 && r > 0.0 && (s / r).is_finite() => Some(s / r),
        _ => None,
    };
    Ok(RunSnapshots {
        run: run.to_path_buf(),
        pvd,
        index,
        walls,
        test: text("test"),
        material: text("material"),
        time_scale,
    })
}

/// The index of the snapshot nearest each of `at` (real-equivalent s; the earlier one on a
/// tie), in the order of `at`; every snapshot when `at` is None.
pub fn select(times: &[f64], at: Option<&[f64]>) -> Vec<usize> {
    match at {
        None => (0..times.len()).collect(),
        Some(at) => at
            .iter()
            .filter_map(|&a| {
                (0..times.len()).min_by(|&i, &j| {
                    (times[i] - a)
                        .abs()
                        .total_cmp(&(times[j] - a).abs())
                        .then(i.cmp(&j))
                })
            })
            .collect(),
    }
}

/// Reads the snapshot files `index` of `run` (errors name the file).
pub fn load(run: &RunSnapshots, index: &[usize]) -> Result<Vec<VtpSnapshot>> {
    index.iter().map(|&k| read_vtp(&run.index[k].1)).collect()
}

/// Reads the walls beside the snapshots `index` of `run` (None where the run wrote none;
/// errors name the file).
pub fn load_walls(run: &RunSnapshots, index: &[usize]) -> Result<Vec<Option<Vec<WallPolygon>>>> {
    index
        .iter()
        .map(|&k| {
            run.walls
                .get(k)
                .and_then(Option::as_ref)
                .map(|p| read_walls_vtp(p))
                .transpose()
        })
        .collect()
}

/// The viridis colour map at `f` (0 ..= 1, clamped): matplotlib's values at tenths,
/// interpolated linearly.
pub fn viridis(f: f64) -> [u8; 3] {
    const V: [[f64; 3]; 11] = [
        [68.0, 1.0, 84.0],
        [72.0, 36.0, 117.0],
        [65.0, 68.0, 135.0],
        [53.0, 95.0, 141.0],
        [42.0, 120.0, 142.0],
        [33.0, 145.0, 140.0],
        [34.0, 168.0, 132.0],
        [68.0, 191.0, 112.0],
        [122.0, 209.0, 81.0],
        [189.0, 223.0, 38.0],
        [253.0, 231.0, 37.0],
    ];
    let f = if f.is_nan() { 0.0 } else { f.clamp(0.0, 1.0) } * 10.0;
    let k = (f.floor() as usize).min(9);
    let w = f - k as f64;
    let mut c = [0u8; 3];
    for (ch, out) in c.iter_mut().enumerate() {
        *out = (V[k][ch] + w * (V[k + 1][ch] - V[k][ch])).round() as u8;
    }
    c
}

/// Colours of materials 0, 1, ... (matplotlib's tab10, repeating).
pub const MATERIAL_COLORS: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// Background of the frames.
const BACKGROUND: [u8; 3] = [255, 255, 255];
/// Colour of text and scale bar.
const INK: [u8; 3] = [25, 25, 25];
/// Colour of the walls (and the floor).
const WALL: [u8; 3] = [120, 120, 120];
/// Margins around the drawing: above (two lines of label), below (scale bar), left, pixels.
const TOP: u32 = 62;
const BOTTOM: u32 = 74;
const LEFT: u32 = 24;
/// Width of the panel right of the drawing (colour bar or legend), pixels.
const PANEL: u32 = 150;
/// Narrowest frame, pixels (the labels must fit).
const MIN_WIDTH: u32 = 440;
/// Widest frame or montage, pixels.
const MAX_WIDTH: u32 = 30_000;
/// Font sizes, pixels.
const FONT_TITLE: f64 = 19.0;
const FONT: f64 = 15.0;
/// Light direction (towards the light) in view coordinates: right, up, towards the viewer.
const LIGHT: [f64; 3] = [-0.38, 0.5, 0.78];
/// Ambient and diffuse shares of the shading.
const AMBIENT: f64 = 0.35;
const DIFFUSE: f64 = 0.65;

/// A rendering's fixed view, scale and colour range, from its snapshots (see the module
/// notes); it draws each of them with [`Scene::draw`].
#[derive(Clone, Debug)]
pub struct Scene {
    opts: RenderOptions,
    /// Lower corner of the drawn region in view coordinates (m).
    lo: [f64; 2],
    /// Upper corner, m.
    hi: [f64; 2],
    /// Pixels per metre.
    scale: f64,
    /// Pixel position of the region's upper left corner.
    origin: [f64; 2],
    width: u32,
    height: u32,
    /// Colour range in the field's display unit.
    range: (f64, f64),
    /// sqrt(L), when known.
    time_scale: Option<f64>,
    /// The materials present (indices), for the legend.
    materials: Vec<i32>,
    /// Name of material 0, when known.
    material0: Option<String>,
    /// Whether the floor z = 0 is drawn (side view, every sphere above it).
    floor: bool,
    title: String,
}

impl Scene {
    /// The scene of `snapshots` (all that will be drawn) of `run` with `opts`.
    ///
    /// # Errors
    /// An error naming the option when `height_px` or `range` is out of range, or when no
    /// snapshot has a sphere or one lacks the array the colouring needs (`velocity`,
    /// `contacts`, `material`).
    pub fn new(
        run: &RunSnapshots,
        snapshots: &[&VtpSnapshot],
        opts: &RenderOptions,
    ) -> Result<Scene> {
        Scene::with_walls(run, snapshots, &[], opts)
    }

    /// [`Scene::new`] that also frames `walls` (the walls of the snapshots, as far as they
    /// are seen edge-on: the prism's sides and floor from the side, its sides from above).
    ///
    /// # Errors
    /// As [`Scene::new`].
    pub fn with_walls(
        run: &RunSnapshots,
        snapshots: &[&VtpSnapshot],
        walls: &[&[WallPolygon]],
        opts: &RenderOptions,
    ) -> Result<Scene> {
        let (hmin, hmax) = HEIGHT_PX_RANGE;
        if !(hmin..=hmax).contains(&opts.height_px) {
            return Err(Error::Param {
                field: "render height_px".into(),
                value: opts.height_px.to_string(),
                allowed: format!("{hmin} ..= {hmax} pixels"),
            });
        }
        if let Some((a, b)) = opts.range {
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err(Error::Param {
                    field: "render range".into(),
                    value: format!("{a},{b}"),
                    allowed: "two finite numbers LOW,HIGH with LOW < HIGH".into(),
                });
            }
        }
        if let Some(s) = opts.time_scale {
            if !(s.is_finite() && s > 0.0) {
                return Err(Error::Param {
                    field: "render time_scale (sqrt of the mass scaling)".into(),
                    value: s.to_string(),
                    allowed: "> 0".into(),
                });
            }
        }
        let time_scale = opts
            .time_scale
            .or(run.time_scale)
            .or_else(|| time_scale_of_index(run));
        for s in snapshots {
            let missing = match opts.color {
                ColorBy::Speed if s.velocity.is_none() => Some("velocity"),
                ColorBy::Contacts if s.contacts.is_none() => Some("contacts"),
                ColorBy::Material if s.material.is_none() => Some("material"),
                _ => None,
            };
            if let Some(a) = missing {
                return Err(Error::Other(format!(
                    "render --color {}: a snapshot of {} has no '{a}' array (written by an \
                     older grainfall?); choose another --color",
                    opts.color.name(),
                    run.pvd.display()
                )));
            }
        }

        // The drawn region: every sphere of every snapshot, the floor, a margin.
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut low_z = f64::INFINITY;
        for s in snapshots {
            for (p, &r) in s.pos.iter().zip(&s.radius) {
                let q = view_xy(opts.view, *p);
                for k in 0..2 {
                    lo[k] = lo[k].min(q[k] - r);
                    hi[k] = hi[k].max(q[k] + r);
                }
                low_z = low_z.min(p[2] - r);
            }
        }
        for w in walls
            .iter()
            .flat_map(|w| w.iter())
            .filter(|w| edge_on(opts.view, w))
        {
            for c in &w.corners {
                let q = view_xy(opts.view, *c);
                for k in 0..2 {
                    lo[k] = lo[k].min(q[k]);
                    hi[k] = hi[k].max(q[k]);
                }
            }
        }
        if !lo[0].is_finite() {
            return Err(Error::Other(format!(
                "render: the chosen snapshots of {} hold no sphere",
                run.pvd.display()
            )));
        }
        // A drop's floor is z = 0: drawn when every sphere is above it (to within 1 %).
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let floor = opts.view == View::Side && low_z >= -0.01 * span;
        if floor {
            lo[1] = lo[1].min(0.0);
        }
        // A margin of 2 % of each side and half the largest radius, so that a narrow
        // column is not framed by the other side's margin.
        let r_max = snapshots
            .iter()
            .flat_map(|s| s.radius.iter().copied())
            .fold(0.0, f64::max);
        for k in 0..2 {
            let pad = 0.02 * (hi[k] - lo[k]) + 0.5 * r_max;
            lo[k] -= pad;
            hi[k] += pad;
        }
        let draw_h = f64::from(opts.height_px - TOP - BOTTOM).max(10.0);
        let scale = draw_h / (hi[1] - lo[1]);
        let draw_w = ((hi[0] - lo[0]) * scale).ceil();
        // A region much wider than high would make a frame too large to hold.
        if draw_w > f64::from(MAX_WIDTH - LEFT - PANEL) {
            return Err(Error::Other(format!(
                "render: the {} view of {} is {:.0} pixels wide at {} pixels high (at most \
                 {MAX_WIDTH}): choose a smaller --height-px or the other view",
                opts.view.name(),
                run.pvd.display(),
                draw_w + f64::from(LEFT + PANEL),
                opts.height_px
            )));
        }
        let draw_w = draw_w as u32;
        let width = (LEFT + draw_w + PANEL).max(MIN_WIDTH);
        // A narrow drawing is centred in the room the labels need.
        let left = f64::from(LEFT) + f64::from(width - (LEFT + draw_w + PANEL)) / 2.0;

        let values = |f: &dyn Fn(&VtpSnapshot, usize) -> f64| {
            snapshots
                .iter()
                .flat_map(|s| (0..s.len()).map(move |i| f(s, i)))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                })
        };
        let probe = Scene {
            opts: opts.clone(),
            lo,
            hi,
            scale,
            origin: [left, f64::from(TOP)],
            width,
            height: opts.height_px,
            range: (0.0, 1.0),
            time_scale,
            materials: Vec::new(),
            material0: run.material.clone(),
            floor,
            title: opts
                .title
                .clone()
                .or_else(|| run.test.clone())
                .unwrap_or_else(|| folder_name(&run.run)),
        };
        let (vmin, vmax) = values(&|s, i| probe.value(s, i));
        let range = opts.range.unwrap_or(match opts.color {
            ColorBy::Speed | ColorBy::Contacts => (0.0, if vmax > 0.0 { vmax } else { 1.0 }),
            ColorBy::Height => {
                if vmax > vmin {
                    (vmin, vmax)
                } else {
                    (vmin - 0.5, vmin + 0.5)
                }
            }
            ColorBy::Material => (0.0, 1.0),
        });
        let mut materials: Vec<i32> = snapshots
            .iter()
            .flat_map(|s| s.material.iter().flatten().copied())
            .collect();
        materials.sort_unstable();
        materials.dedup();
        Ok(Scene {
            range,
            materials,
            ..probe
        })
    }

    /// Width and height of every frame, pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Pixels per metre.
    pub fn pixels_per_m(&self) -> f64 {
        self.scale
    }

    /// The colour range (low, high) in the field's display unit.
    pub fn range(&self) -> (f64, f64) {
        self.range
    }

    /// The pixel position (x to the right, y down, in pixels from the frame's upper left
    /// corner; pixel (i, j) covers [i, i + 1) x [j, j + 1)) of the point `p` (m).
    pub fn project(&self, p: [f64; 3]) -> (f64, f64) {
        let q = view_xy(self.opts.view, p);
        (
            self.origin[0] + (q[0] - self.lo[0]) * self.scale,
            self.origin[1] + (self.hi[1] - q[1]) * self.scale,
        )
    }

    /// The value sphere `i` of `s` is coloured by, in the field's display unit (m/s
    /// real-equivalent, mm, contacts, material index).
    pub fn value(&self, s: &VtpSnapshot, i: usize) -> f64 {
        match self.opts.color {
            ColorBy::Speed => {
                let v = s.velocity.as_ref().map_or([0.0; 3], |v| v[i]);
                (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() * self.time_scale.unwrap_or(1.0)
            }
            ColorBy::Height => s.pos[i][2] * 1e3,
            ColorBy::Contacts => s.contacts.as_ref().map_or(0.0, |c| f64::from(c[i])),
            ColorBy::Material => s.material.as_ref().map_or(0.0, |m| f64::from(m[i])),
        }
    }

    /// The colour of a sphere whose value (see [`Scene::value`]) is `v`: viridis over the
    /// range, or the material's colour.
    pub fn color(&self, v: f64) -> [u8; 3] {
        match self.opts.color {
            ColorBy::Material => MATERIAL_COLORS[(v.max(0.0) as usize) % MATERIAL_COLORS.len()],
            _ => {
                let (a, b) = self.range;
                viridis((v - a) / (b - a))
            }
        }
    }

    /// The label of the colour bar, with its unit.
    fn field_label(&self) -> String {
        match self.opts.color {
            ColorBy::Speed if self.time_scale.is_some() => "speed (m/s)".into(),
            ColorBy::Speed => "speed (m/s, simulated)".into(),
            ColorBy::Height => "height (mm)".into(),
            ColorBy::Contacts => "contacts".into(),
            ColorBy::Material => "material".into(),
        }
    }

    /// Draws snapshot `s`, labelled with its real-equivalent time `t_real_s` (s since the
    /// release) and, when given, the snapshot's kind (`first contact`, ...).
    ///
    /// # Errors
    /// An error if the text cannot be drawn (the embedded font failed to load).
    pub fn draw(&self, s: &VtpSnapshot, t_real_s: f64, kind: Option<&str>) -> Result<RgbImage> {
        self.draw_with_walls(s, None, t_real_s, kind)
    }

    /// [`Scene::draw`] with the snapshot's `walls` drawn as grey lines where they are seen
    /// edge-on (without walls, the floor z = 0 is drawn in the side view when every sphere is
    /// above it).
    ///
    /// # Errors
    /// As [`Scene::draw`].
    pub fn draw_with_walls(
        &self,
        s: &VtpSnapshot,
        walls: Option<&[WallPolygon]>,
        t_real_s: f64,
        kind: Option<&str>,
    ) -> Result<RgbImage> {
        let (w, h) = (self.width, self.height);
        let mut px = Canvas::new(w, h, BACKGROUND);
        let mut texts = Vec::new();
        self.draw_spheres(&mut px, s, walls, self.origin[0]);
        let region_w = (self.hi[0] - self.lo[0]) * self.scale;
        self.draw_legend(&mut px, &mut texts, self.origin[0] + region_w + 22.0);
        self.draw_frame_labels(&mut texts, self.origin[0], w);
        let kind = kind.map(|k| format!(" ({k})")).unwrap_or_default();
        texts.push(Label::new(
            format!(
                "t = {t_real_s:.3} s real-equivalent{kind}, {} spheres",
                s.len()
            ),
            10.0,
            34.0,
            FONT,
            Anchor::Start,
            Anchor::Start,
        ));
        px.text(&texts)?;
        RgbImage::from_raw(w, h, px.buf)
            .ok_or_else(|| Error::Other("render: frame buffer of the wrong size".into()))
    }

    /// Draws the snapshots `frames` `(snapshot, real-equivalent time s)` side by side in one
    /// picture, as the paper's Fig. 9: each column lettered (a), (b), ... with its time
    /// below, one colour bar and one scale bar for all. Its height is the frames' height; its
    /// width grows with the number of columns.
    ///
    /// # Errors
    /// An error if there is no frame or the picture would be wider than 30000 pixels.
    /// (Each column is as wide as the drawn region, at least 72 pixels.)
    pub fn draw_montage(
        &self,
        frames: &[(&VtpSnapshot, Option<&[WallPolygon]>, f64)],
    ) -> Result<RgbImage> {
        if frames.is_empty() {
            return Err(Error::Other(
                "render: a montage needs at least one frame".into(),
            ));
        }
        let region_w = (self.hi[0] - self.lo[0]) * self.scale;
        // Room for the time under each column.
        let col_w = (region_w + 16.0).max(72.0).ceil();
        let n = frames.len() as f64;
        let width = (f64::from(LEFT) + n * col_w + f64::from(PANEL)).max(f64::from(MIN_WIDTH));
        if width > f64::from(MAX_WIDTH) {
            return Err(Error::Other(format!(
                "render: a montage of {} frames would be {width:.0} pixels wide (at most \
                 {MAX_WIDTH}): choose fewer frames or a smaller --height-px",
                frames.len()
            )));
        }
        let (w, h) = (width as u32, self.height);
        let mut px = Canvas::new(w, h, BACKGROUND);
        let mut texts = Vec::new();
        for (k, (s, walls, t)) in frames.iter().enumerate() {
            let col = f64::from(LEFT) + k as f64 * col_w;
            let left = col + (col_w - region_w) / 2.0;
            self.draw_spheres(&mut px, s, *walls, left);
            let mid = col + col_w / 2.0;
            texts.push(Label::new(
                format!("({})", letter(k)),
                mid,
                f64::from(TOP) - 4.0,
                FONT,
                Anchor::Middle,
                Anchor::End,
            ));
            texts.push(Label::new(
                format!("{t:.3} s"),
                mid,
                f64::from(h - BOTTOM) + 2.0,
                FONT,
                Anchor::Middle,
                Anchor::Start,
            ));
        }
        self.draw_legend(&mut px, &mut texts, f64::from(LEFT) + n * col_w + 22.0);
        self.draw_frame_labels(&mut texts, f64::from(LEFT), w);
        texts.push(Label::new(
            format!(
                "{} spheres; under each picture its real-equivalent time since the release",
                frames[0].0.len()
            ),
            f64::from(w) - 8.0,
            f64::from(h) - 24.0,
            FONT - 2.0,
            Anchor::End,
            Anchor::End,
        ));
        px.text(&texts)?;
        RgbImage::from_raw(w, h, px.buf)
            .ok_or_else(|| Error::Other("render: montage buffer of the wrong size".into()))
    }

    /// The walls (or the floor) and the spheres of `s`, the drawn region's left edge at pixel
    /// `left`.
    fn draw_spheres(
        &self,
        px: &mut Canvas,
        s: &VtpSnapshot,
        walls: Option<&[WallPolygon]>,
        left: f64,
    ) {
        let shift = left - self.origin[0];
        let region_w = (self.hi[0] - self.lo[0]) * self.scale;
        if let Some(walls) = walls {
            for w in walls.iter().filter(|w| edge_on(self.opts.view, w)) {
                let n = w.corners.len();
                for k in 0..n {
                    let (a, b) = (
                        self.project(w.corners[k]),
                        self.project(w.corners[(k + 1) % n]),
                    );
                    px.line((a.0 + shift, a.1), (b.0 + shift, b.1), 3.0, WALL);
                }
            }
        } else if self.floor {
            let (_, y0) = self.project([0.0, 0.0, 0.0]);
            px.fill_rect(left, y0, left + region_w, y0 + 4.0, WALL);
        }
        // Far to near: the painter's algorithm.
        let depth = |i: usize| match self.opts.view {
            View::Side => -s.pos[i][1],
            View::Top => s.pos[i][2],
        };
        let mut order: Vec<usize> = (0..s.len()).collect();
        order.sort_by(|&a, &b| depth(a).total_cmp(&depth(b)).then(a.cmp(&b)));
        for i in order {
            let (cx, cy) = self.project(s.pos[i]);
            px.disc(
                cx + shift,
                cy,
                s.radius[i] * self.scale,
                self.color(self.value(s, i)),
            );
        }
    }

    /// The colour bar (or material legend) with its label, at pixel column `panel_x`.
    fn draw_legend(&self, px: &mut Canvas, texts: &mut Vec<Label>, panel_x: f64) {
        let h = self.height;
        let bar_top = f64::from(TOP) + 28.0;
        let bar_h = (f64::from(h - TOP - BOTTOM) - 40.0).clamp(40.0, 320.0);
        texts.push(Label::new(
            self.field_label(),
            panel_x - 4.0,
            f64::from(TOP) + 4.0,
            FONT,
            Anchor::Start,
            Anchor::Start,
        ));
        if self.opts.color == ColorBy::Material {
            for (k, &m) in self.materials.iter().enumerate() {
                let y = bar_top + 24.0 * k as f64;
                px.fill_rect(
                    panel_x,
                    y,
                    panel_x + 16.0,
                    y + 16.0,
                    self.color(f64::from(m)),
                );
                let name = match (&self.material0, m) {
                    (Some(n), 0) => format!("{m}: {n}"),
                    _ => m.to_string(),
                };
                texts.push(Label::new(
                    name,
                    panel_x + 24.0,
                    y + 8.0,
                    FONT,
                    Anchor::Start,
                    Anchor::Middle,
                ));
            }
            return;
        }
        let (a, b) = self.range;
        let bw = 18.0;
        for row in 0..bar_h.round() as u32 {
            let f = 1.0 - (f64::from(row) + 0.5) / bar_h;
            let y = bar_top + f64::from(row);
            px.fill_rect(panel_x, y, panel_x + bw, y + 1.0, viridis(f));
        }
        px.frame(panel_x, bar_top, panel_x + bw, bar_top + bar_h, INK);
        let integer = self.opts.color == ColorBy::Contacts;
        for (v, label) in ticks(a, b, integer) {
            let y = bar_top + (b - v) / (b - a) * bar_h;
            px.fill_rect(panel_x + bw, y - 0.5, panel_x + bw + 5.0, y + 0.5, INK);
            texts.push(Label::new(
                label,
                panel_x + bw + 8.0,
                y,
                FONT,
                Anchor::Start,
                Anchor::Middle,
            ));
        }
    }

    /// The title, the scale bar (starting at pixel column `left`) and the view's note of a
    /// picture `w` pixels wide. The scale bar goes on the canvas when the labels are drawn.
    fn draw_frame_labels(&self, texts: &mut Vec<Label>, left: f64, w: u32) {
        let h = self.height;
        // Scale bar: the largest 1-2-5 length within 30 % of the picture's width (at most
        // 500 pixels).
        let bar_mm = nice_below((0.3 * f64::from(w)).min(500.0) / self.scale * 1e3);
        let len = bar_mm * 1e-3 * self.scale;
        let sy = f64::from(h - BOTTOM) + 34.0;
        texts.push(Label::rule(left, sy, left + len, sy + 3.0));
        texts.push(Label::rule(left, sy - 4.0, left + 1.5, sy + 7.0));
        texts.push(Label::rule(
            left + len - 1.5,
            sy - 4.0,
            left + len,
            sy + 7.0,
        ));
        texts.push(Label::new(
            format!("{} mm", fmt_number(bar_mm)),
            left + len + 8.0,
            sy + 1.5,
            FONT,
            Anchor::Start,
            Anchor::Middle,
        ));
        let view = match self.opts.view {
            View::Side => "side view, x right, z up",
            View::Top => "top view, x right, y up",
        };
        texts.push(Label::new(
            view,
            f64::from(w) - 8.0,
            f64::from(h) - 6.0,
            FONT - 2.0,
            Anchor::End,
            Anchor::End,
        ));
        texts.push(Label::new(
            self.title.clone(),
            10.0,
            8.0,
            FONT_TITLE,
            Anchor::Start,
            Anchor::Start,
        ));
    }
}

/// The letter of column `k` of a montage: a, b, ..., z, then aa, ab, ...
fn letter(k: usize) -> String {
    let a = |i: usize| char::from(b'a' + (i % 26) as u8);
    if k < 26 {
        a(k).to_string()
    } else {
        format!("{}{}", a(k / 26 - 1), a(k))
    }
}

/// sqrt(L) from the first and last snapshots of the index: their simulated times over their
/// real-equivalent times (None when they cannot be read or have the same time).
fn time_scale_of_index(run: &RunSnapshots) -> Option<f64> {
    let (first, last) = (run.index.first()?, run.index.last()?);
    let (a, b) = (read_vtp(&first.1).ok()?, read_vtp(&last.1).ok()?);
    let s = (b.time_s - a.time_s) / (last.0 - first.0);
    (s.is_finite() && s > 0.0).then_some(s)
}

/// Whether wall `w` is seen edge-on in `view` (its normal across the line of sight), so that
/// it is drawn as a line rather than hiding the spheres behind it.
fn edge_on(view: View, w: &WallPolygon) -> bool {
    let along = match view {
        View::Side => w.normal[1],
        View::Top => w.normal[2],
    };
    along.abs() < 0.5
}

/// The two picture coordinates of `p` in `view` (m).
fn view_xy(view: View, p: [f64; 3]) -> [f64; 2] {
    match view {
        View::Side => [p[0], p[2]],
        View::Top => [p[0], p[1]],
    }
}

/// The last component of `path`, for a title.
fn folder_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// The largest 1, 2 or 5 times a power of ten not above `x` (> 0).
fn nice_below(x: f64) -> f64 {
    let e = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * e)
        .find(|&v| v <= x * (1.0 + 1e-9))
        .unwrap_or(e)
}

/// A number without trailing zeros (`50`, `0.2`).
fn fmt_number(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// Ticks of a colour bar from `a` to `b`: three to seven at 1-2-5 steps (whole numbers when
/// `integer`), with their labels (the same decimals on each).
fn ticks(a: f64, b: f64, integer: bool) -> Vec<(f64, String)> {
    let raw = (b - a) / 6.0;
    let e = 10f64.powf(raw.log10().floor());
    let mut step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * e)
        .find(|&s| s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * e);
    if integer {
        step = step.max(1.0).round();
    }
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let first = (a / step - 1e-9).ceil() as i64;
    let last = (b / step + 1e-9).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            (
                v,
                format!("{:.*}", decimals, if v == 0.0 { 0.0 } else { v }),
            )
        })
        .collect()
}

/// An RGB frame being drawn.
struct Canvas {
    w: u32,
    h: u32,
    buf: Vec<u8>,
}

impl Canvas {
    fn new(w: u32, h: u32, bg: [u8; 3]) -> Canvas {
        let mut buf = Vec::with_capacity(3 * (w * h) as usize);
        for _ in 0..w * h {
            buf.extend_from_slice(&bg);
        }
        Canvas { w, h, buf }
    }

    /// Mixes `c` into pixel (x, y) with weight `a` (0 ..= 1).
    fn blend(&mut self, x: i64, y: i64, c: [f64; 3], a: f64) {
        if x < 0 || y < 0 || x >= i64::from(self.w) || y >= i64::from(self.h) || a <= 0.0 {
            return;
        }
        let k = 3 * (y as usize * self.w as usize + x as usize);
        for (px, new) in self.buf[k..k + 3].iter_mut().zip(c) {
            let old = f64::from(*px);
            *px = (old + a.min(1.0) * (new - old)).round().clamp(0.0, 255.0) as u8;
        }
    }

    /// Fills the pixels whose centres lie in [x0, x1) x [y0, y1).
    fn fill_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: [u8; 3]) {
        let c = c.map(f64::from);
        let (i0, i1) = ((x0 - 0.5).ceil() as i64, (x1 - 0.5).ceil() as i64);
        let (j0, j1) = ((y0 - 0.5).ceil() as i64, (y1 - 0.5).ceil() as i64);
        for j in j0..j1.max(j0 + 1) {
            for i in i0..i1.max(i0 + 1) {
                self.blend(i, j, c, 1.0);
            }
        }
    }

    /// A line from `a` to `b` (pixels), `width` pixels wide.
    fn line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, c: [u8; 3]) {
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let steps = len.ceil().max(1.0) as usize;
        let h = width / 2.0;
        for k in 0..=steps {
            let f = k as f64 / steps as f64;
            let (x, y) = (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1));
            self.fill_rect(x - h, y - h, x + h, y + h, c);
        }
    }

    /// A one-pixel outline of the rectangle.
    fn frame(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, c: [u8; 3]) {
        self.fill_rect(x0 - 1.0, y0 - 1.0, x1 + 1.0, y0, c);
        self.fill_rect(x0 - 1.0, y1, x1 + 1.0, y1 + 1.0, c);
        self.fill_rect(x0 - 1.0, y0, x0, y1, c);
        self.fill_rect(x1, y0, x1 + 1.0, y1, c);
    }

    /// A sphere of radius `r` pixels centred at (cx, cy), base colour `c`, shaded by
    /// [`LIGHT`]: its centre has exactly `c` (the colour its value maps to), the side away
    /// from the light is darker, a highlight on the lit side brightens towards white, the rim
    /// is darker, and the edge is anti-aliased over one pixel.
    fn disc(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
        let base = c.map(f64::from);
        let norm = (LIGHT[0] * LIGHT[0] + LIGHT[1] * LIGHT[1] + LIGHT[2] * LIGHT[2]).sqrt();
        let l = LIGHT.map(|v| v / norm);
        let centre = AMBIENT + DIFFUSE * l[2];
        let brightest = (AMBIENT + DIFFUSE) / centre;
        let reach = r + 0.5;
        let (i0, i1) = ((cx - reach).floor() as i64, (cx + reach).ceil() as i64);
        let (j0, j1) = ((cy - reach).floor() as i64, (cy + reach).ceil() as i64);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let (dx, dy) = (i as f64 + 0.5 - cx, j as f64 + 0.5 - cy);
                let d = (dx * dx + dy * dy).sqrt();
                let cover = (reach - d).clamp(0.0, 1.0);
                if cover <= 0.0 {
                    continue;
                }
                // The sphere's normal there (picture y points down).
                let (nx, ny) = ((dx / r).clamp(-1.0, 1.0), (-dy / r).clamp(-1.0, 1.0));
                let nz = (1.0 - nx * nx - ny * ny).max(0.0).sqrt();
                let lit = (nx * l[0] + ny * l[1] + nz * l[2]).max(0.0);
                let mut k = (AMBIENT + DIFFUSE * lit) / centre;
                // The rim darker, so that touching spheres stay apart.
                let rim = ((d - (r - 1.2)) / 1.2).clamp(0.0, 1.0);
                k *= 1.0 - 0.3 * rim;
                // The highlight starts a little off the centre, so that the centre's
                // neighbourhood keeps the base colour (the colour a value maps to).
                let col = if k <= 1.0 {
                    base.map(|v| v * k)
                } else {
                    let from = 1.0 + 0.25 * (brightest - 1.0);
                    let w = 0.6 * ((k - from) / (brightest - from)).max(0.0);
                    base.map(|v| v + w * (255.0 - v))
                };
                self.blend(i, j, col, cover);
            }
        }
    }

    /// Draws the labels `(text, x, y, size px, horizontal and vertical anchor)`, in DejaVu
    /// Sans laid out with its advances and kerning at sub-pixel positions.
    fn text(&mut self, texts: &[Label]) -> Result<()> {
        let font = font()?;
        let ink = INK.map(f64::from);
        for label in texts {
            if let Some([x0, y0, x1, y1]) = label.rule {
                self.fill_rect(x0, y0, x1, y1, INK);
                continue;
            }
            let scaled = font.as_scaled(PxScale::from(label.size as f32));
            // Lay out along a baseline at 0, then anchor.
            let mut glyphs = Vec::new();
            let mut x = 0.0f32;
            let mut prev = None;
            for c in label.text.chars() {
                let id = font.glyph_id(c);
                if let Some(p) = prev {
                    x += scaled.kern(p, id);
                }
                glyphs.push(id.with_scale_and_position(scaled.scale(), ab_glyph::point(x, 0.0)));
                x += scaled.h_advance(id);
                prev = Some(id);
            }
            let width = f64::from(x);
            let (ascent, descent) = (f64::from(scaled.ascent()), f64::from(scaled.descent()));
            let dx = match label.h {
                Anchor::Start => 0.0,
                Anchor::Middle => -width / 2.0,
                Anchor::End => -width,
            };
            // y: the top of the ascent, the middle of the capitals, or the bottom of the descent.
            let baseline = match label.v {
                Anchor::Start => label.y + ascent,
                Anchor::Middle => label.y + 0.36 * label.size,
                Anchor::End => label.y + descent,
            };
            let (ox, oy) = (label.x + dx, baseline);
            for g in glyphs {
                let Some(outline) = font.outline_glyph(ab_glyph::Glyph {
                    position: ab_glyph::point(g.position.x + ox as f32, g.position.y + oy as f32),
                    ..g
                }) else {
                    continue;
                };
                let b = outline.px_bounds();
                outline.draw(|gx, gy, cover| {
                    let (x, y) = (
                        b.min.x as i64 + i64::from(gx),
                        b.min.y as i64 + i64::from(gy),
                    );
                    self.blend(x, y, ink, f64::from(cover));
                });
            }
        }
        Ok(())
    }
}

/// Where a label's point is: at its start, middle or end (left, centre, right; top, middle,
/// bottom).
#[derive(Clone, Copy, Debug)]
enum Anchor {
    Start,
    Middle,
    End,
}

/// A line of text in a frame, or (with `rule`) a filled rectangle in ink.
struct Label {
    /// Rectangle (x0, y0, x1, y1) to fill instead of text.
    rule: Option<[f64; 4]>,
    text: String,
    x: f64,
    y: f64,
    /// Font size, pixels.
    size: f64,
    h: Anchor,
    v: Anchor,
}

impl Label {
    /// A rectangle filled in ink.
    fn rule(x0: f64, y0: f64, x1: f64, y1: f64) -> Label {
        Label {
            rule: Some([x0, y0, x1, y1]),
            ..Label::new("", 0.0, 0.0, FONT, Anchor::Start, Anchor::Start)
        }
    }

    fn new(text: impl Into<String>, x: f64, y: f64, size: f64, h: Anchor, v: Anchor) -> Label {
        Label {
            rule: None,
            text: text.into(),
            x,
            y,
            size,
            h,
            v,
        }
    }
}

/// The labels' font: the embedded DejaVu Sans (the plots' font), loaded once.
fn font() -> Result<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(dejavu::sans::regular()).ok())
        .as_ref()
        .ok_or_else(|| {
            Error::Other("render: the embedded DejaVu Sans font could not be loaded".into())
        })
}

/// Writes `img` as a PNG file at `path` (atomically: temporary file, then rename).
///
/// # Errors
/// An error naming the file if it cannot be encoded or written.
pub fn save_png(img: &RgbImage, path: &Path) -> Result<()> {
    let mut bytes = Vec::new();
    PngEncoder::new(&mut bytes)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ColorType::Rgb8,
        )
        .map_err(|e| Error::Other(format!("cannot encode PNG {}: {e}", path.display())))?;
    write_atomically(path, |w| w.write_all(&bytes))
}

/// Writes `frames` as an animated GIF at `path` that loops forever, each frame shown
/// `frame_ms` milliseconds (atomically: temporary file, then rename). Each frame gets its own
/// 256-colour palette (NeuQuant).
///
/// # Errors
/// An error naming the file if there is no frame, the frames differ in size, or the file
/// cannot be encoded or written.
pub fn save_gif(frames: &[RgbImage], path: &Path, frame_ms: u32) -> Result<()> {
    let fail = |m: String| Error::Other(format!("cannot write GIF {}: {m}", path.display()));
    let first = frames.first().ok_or_else(|| fail("no frame".into()))?;
    if frames.iter().any(|f| f.dimensions() != first.dimensions()) {
        return Err(fail("the frames differ in size".into()));
    }
    let mut bytes = Vec::new();
    {
        // Speed 10 of 1 ..= 30: the quantiser's default trade of quality for time.
        let mut enc = GifEncoder::new_with_speed(&mut bytes, 10);
        enc.set_repeat(Repeat::Infinite)
            .map_err(|e| fail(e.to_string()))?;
        for f in frames {
            let rgba: RgbaImage = image::DynamicImage::ImageRgb8(f.clone()).into_rgba8();
            let frame = Frame::from_parts(rgba, 0, 0, Delay::from_numer_denom_ms(frame_ms, 1));
            enc.encode_frame(frame).map_err(|e| fail(e.to_string()))?;
        }
    }
    write_atomically(path, |w| w.write_all(&bytes))
}

/// One frame written by [`render_run`].
#[derive(Clone, Debug, PartialEq)]
pub struct RenderedFrame {
    /// The PNG written.
    pub png: PathBuf,
    /// The snapshot drawn.
    pub snapshot: PathBuf,
    /// Its real-equivalent time since the release, s.
    pub t_real_s: f64,
    /// The time asked for (`--at-real-s`), if any.
    pub requested_real_s: Option<f64>,
}

/// What [`render_run`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderReport {
    /// The frames, in order.
    pub frames: Vec<RenderedFrame>,
    /// Frame size, pixels.
    pub size: (u32, u32),
    /// The colour range used (display unit of the field).
    pub range: (f64, f64),
    /// sqrt(L) used for speeds, when known.
    pub time_scale: Option<f64>,
}

/// What [`render_run`] writes.
#[derive(Clone, Copy, Debug)]
pub struct RenderOutputs<'a> {
    /// The folder of the frames (created): `frame_000.png`, `frame_001.png`, ... in order,
    /// and `frames.csv` listing each frame's snapshot and times.
    pub dir: &'a Path,
    /// An animated GIF of the frames (a `.gif` path), each shown `frame_ms` ms.
    pub animation: Option<&'a Path>,
    /// All frames side by side in one PNG ([`Scene::draw_montage`]).
    pub montage: Option<&'a Path>,
    /// How long the animation shows each frame, ms.
    pub frame_ms: u32,
}

/// Which snapshots of each run [`render_runs`] draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pick<'a> {
    /// Those nearest these real-equivalent times since the release, s, in this order (None:
    /// every snapshot).
    Times(Option<&'a [f64]>),
    /// The one written when the first sphere reached the floor (the paper's Fig. 17).
    FirstContact,
}

/// Draws the snapshots `at` of a run folder (see [`render_runs`]).
pub fn render_run(
    run: &Path,
    opts: &RenderOptions,
    at: Option<&[f64]>,
    out: &RenderOutputs,
) -> Result<RenderReport> {
    render_runs(&[run], opts, Pick::Times(at), out)
}

/// Draws the snapshots `pick` of each run folder in `runs`, in that order, as PNG frames in
/// `out.dir` (`frame_000.png`, ... and `frames.csv`), and optionally as an animated GIF and a
/// montage. Every frame has the same drawn region and colour range (those of all the frames),
/// so several runs compare picture by picture (the paper's Fig. 17: ten drops at their first
/// floor contact); each frame is labelled with its own run's test name unless `opts.title`
/// is given, and the montage with the first run's.
pub fn render_runs(
    runs: &[&Path],
    opts: &RenderOptions,
    pick: Pick,
    out: &RenderOutputs,
) -> Result<RenderReport> {
    let (out_dir, animation, frame_ms) = (out.dir, out.animation, out.frame_ms);
    if runs.is_empty() {
        return Err(Error::Other("render: no run folder given".into()));
    }
    if let Some(a) = animation {
        let gif = a.extension().is_some_and(|e| e.eq_ignore_ascii_case("gif"));
        if !gif {
            return Err(Error::Other(format!(
                "render --animation {}: the animation is an animated GIF: give a file name \
                 ending in .gif",
                a.display()
            )));
        }
    }
    let at = match pick {
        Pick::Times(at) => at,
        Pick::FirstContact => None,
    };
    if let Some(t) = at.and_then(|a| a.iter().find(|t| !t.is_finite())) {
        return Err(Error::Param {
            field: "render --at-real-s".into(),
            value: t.to_string(),
            allowed: "finite times, s".into(),
        });
    }
    // Per run: its snapshots, the indices chosen, and each unique one read once.
    struct Chosen {
        snaps: RunSnapshots,
        chosen: Vec<usize>,
        unique: Vec<usize>,
        loaded: Vec<VtpSnapshot>,
        walls: Vec<Option<Vec<WallPolygon>>>,
    }
    let mut all_runs = Vec::with_capacity(runs.len());
    for run in runs {
        let snaps = open_run(run)?;
        let chosen = match pick {
            Pick::Times(at) => {
                let times: Vec<f64> = snaps.index.iter().map(|e| e.0).collect();
                select(&times, at)
            }
            Pick::FirstContact => {
                let k = snaps
                    .index
                    .iter()
                    .position(|(_, f)| snapshot_kind(f).as_deref() == Some("first contact"))
                    .ok_or_else(|| {
                        Error::Other(format!(
                            "render --first-contact: {} has no first-contact snapshot \
                             (particles_NNNN_first_contact.vtp: written by grainfall drop, \
                             run and demo when the first sphere reaches the floor)",
                            snaps.pvd.display()
                        ))
                    })?;
                vec![k]
            }
        };
        let mut unique = chosen.clone();
        unique.sort_unstable();
        unique.dedup();
        let loaded = load(&snaps, &unique)?;
        let walls = load_walls(&snaps, &unique)?;
        all_runs.push(Chosen {
            snaps,
            chosen,
            unique,
            loaded,
            walls,
        });
    }
    let all: Vec<&VtpSnapshot> = all_runs.iter().flat_map(|r| r.loaded.iter()).collect();
    let all_walls: Vec<&[WallPolygon]> = all_runs
        .iter()
        .flat_map(|r| r.walls.iter().flatten().map(Vec::as_slice))
        .collect();
    // One scene per run (its title and time scale) over every frame drawn (one region and
    // one colour range).
    let scenes = all_runs
        .iter()
        .map(|r| Scene::with_walls(&r.snaps, &all, &all_walls, opts))
        .collect::<Result<Vec<Scene>>>()?;
    std::fs::create_dir_all(out_dir)
        .map_err(|e| Error::Other(format!("cannot create {}: {e}", out_dir.display())))?;
    let mut frames = Vec::new();
    let mut images = Vec::new();
    let mut columns: Vec<(&VtpSnapshot, Option<&[WallPolygon]>, f64)> = Vec::new();
    for (r, scene) in all_runs.iter().zip(&scenes) {
        let at_k = |k: usize| r.unique.binary_search(&k).expect("loaded");
        for (m, &k) in r.chosen.iter().enumerate() {
            let (t, file) = &r.snaps.index[k];
            let (snap, walls) = (&r.loaded[at_k(k)], r.walls[at_k(k)].as_deref());
            let img = scene.draw_with_walls(snap, walls, *t, snapshot_kind(file).as_deref())?;
            let png = out_dir.join(format!("frame_{:03}.png", frames.len()));
            save_png(&img, &png)?;
            if animation.is_some() {
                images.push(img);
            }
            columns.push((snap, walls, *t));
            frames.push(RenderedFrame {
                png,
                snapshot: file.clone(),
                t_real_s: *t,
                requested_real_s: at.map(|a| a[m]),
            });
        }
    }
    let csv = out_dir.join("frames.csv");
    write_atomically(&csv, |w| {
        writeln!(w, "frame,snapshot,t_real_s,requested_real_s")?;
        for f in &frames {
            writeln!(
                w,
                "{},{},{},{}",
                folder_name(&f.png),
                folder_name(&f.snapshot),
                f.t_real_s,
                f.requested_real_s
                    .map(|t| t.to_string())
                    .unwrap_or_default()
            )?;
        }
        Ok(())
    })?;
    if let Some(a) = animation {
        save_gif(&images, a, frame_ms)?;
    }
    if let Some(m) = out.montage {
        save_png(&scenes[0].draw_montage(&columns)?, m)?;
    }
    Ok(RenderReport {
        frames,
        size: scenes[0].size(),
        range: scenes[0].range(),
        time_scale: scenes[0].time_scale,
    })
}

/// The kind of a snapshot from its file name `particles_NNNN_KIND.vtp`, in words
/// (`first contact`), except the plain `interval` and `time` ones.
fn snapshot_kind(file: &Path) -> Option<String> {
    let stem = file.file_stem()?.to_str()?;
    let rest = stem.strip_prefix("particles_")?;
    let (_, kind) = rest.split_once('_')?;
    match kind {
        "interval" | "time" => None,
        k => Some(k.replace('_', " ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_middle() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(0.5), [33, 145, 140]);
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }

    #[test]
    fn ticks_and_nice_lengths() {
        let t = ticks(0.0, 2.9, false);
        let labels: Vec<&str> = t.iter().map(|x| x.1.as_str()).collect();
        assert_eq!(labels, ["0.0", "0.5", "1.0", "1.5", "2.0", "2.5"]);
        let t = ticks(0.0, 3.0, true);
        assert_eq!(t.len(), 4);
        assert_eq!(nice_below(52.0), 50.0);
        assert_eq!(nice_below(19.9), 10.0);
        assert_eq!(nice_below(0.3), 0.2);
        assert_eq!(fmt_number(50.0), "50");
        assert_eq!(fmt_number(0.2), "0.2");
    }

    #[test]
    fn nearest_snapshots_are_chosen() {
        let t = [0.0, 0.1, 0.2, 0.3];
        assert_eq!(select(&t, None), [0, 1, 2, 3]);
        assert_eq!(select(&t, Some(&[0.26, 0.0, 0.15, 9.0])), [3, 0, 1, 3]);
    }

    #[test]
    fn snapshot_kinds() {
        let k = |s: &str| snapshot_kind(Path::new(s));
        assert_eq!(
            k("vtk/particles_0004_first_contact.vtp").as_deref(),
            Some("first contact")
        );
        assert_eq!(k("particles_0001_interval.vtp"), None);
        assert_eq!(k("particles_0000_start.vtp").as_deref(), Some("start"));
        assert_eq!(k("other.vtp"), None);
    }
}
