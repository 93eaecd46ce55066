//! VTK output that ParaView (and VisIt) open: one XML PolyData file (`.vtp`) per snapshot and
//! a `.pvd` collection that strings the snapshots into a time series; the spheres
//! ([`write_vtp`]) and the walls ([`write_walls_vtp`]: each plane clipped to the container as
//! one polygon) are two series side by side.
//!
//! The data arrays are binary by default (base64 inline, uncompressed, `header_type="UInt64"`:
//! bit-exact, and 0.72 of the ASCII size on a 70-sphere sample: a float takes 10.7 characters
//! instead of about 22), ASCII on request ([`VtkEncoding`]); ParaView
//! reads both as is. Every file is written to a
//! temporary file in the destination folder, flushed, then renamed into place, so a reader never
//! sees a half-written file and an interrupted run leaves the previous version intact.
//!
//! Units are SI: positions and radii in m, velocities in m/s, angular velocities in rad/s,
//! time in s.

use crate::error::{Error, Result};
use crate::math::Vec3;
use crate::Simulation;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Writes one VTK XML PolyData file (`.vtp`) of the spheres of `sim`.
///
/// There is one point per sphere (its centre, m) and one vertex cell per point, so ParaView
/// shows them directly (apply a "Glyph" filter with sphere glyphs, scale by `radius`, scale
/// factor 2, to see the spheres). The point data arrays are:
///
/// - `radius` (Float64, m);
/// - `velocity` (3 × Float64, m/s);
/// - `spin` (3 × Float64, angular velocity, rad/s);
/// - `contacts` (Int32, sphere–sphere plus sphere–wall contacts in the last force evaluation);
/// - `wall_contacts` (Int32, sphere–wall contacts in the last force evaluation);
/// - `id` (Int32, the sphere's stable id);
/// - `material` (Int32, the index of the sphere's material in the simulation's table).
///
/// Contact counts are 0 when no force evaluation has happened yet. The field data holds
/// `TimeValue` (the simulated time, s) and `Step` (steps taken).
///
/// The file is written atomically (temporary file in the same folder, then rename).
///
/// # Errors
/// An error naming the file if it cannot be written, or naming the array and the sphere if a
/// value is not finite (NaN or infinite values are never written); in those cases no file is
/// left at `path` (a previous file there is kept).
pub fn write_vtp(path: &Path, sim: &Simulation) -> Result<()> {
    write_vtp_with(path, sim, VtkEncoding::Binary)
}

/// How the data arrays of a `.vtp` file are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum VtkEncoding {
    /// `format="binary"`: each array inline as base64 of a UInt64 byte count followed by the
    /// values in little-endian order (uncompressed): exact, and smaller (see the module notes).
    /// VTK 9.7's vtkXMLPolyDataReader reads it to the same arrays as the ASCII file.
    #[default]
    Binary,
    /// `format="ascii"`: values as text (shortest form that reads back to the same bits).
    Ascii,
}

/// [`write_vtp`] with the data arrays in the given encoding (the field data `TimeValue` and
/// `Step` are always ASCII: one value each).
pub fn write_vtp_with(path: &Path, sim: &Simulation, encoding: VtkEncoding) -> Result<()> {
    let p = &sim.particles;
    let n = p.len();
    let fail =
        |what: String| Error::Other(format!("cannot write VTK file {}: {what}", path.display()));

    // Check everything before touching the disk.
    if !sim.time.is_finite() {
        return Err(fail(format!(
            "the simulated time is not finite ({})",
            sim.time
        )));
    }
    let columns = [
        p.id.len(),
        p.pos.len(),
        p.vel.len(),
        p.omega.len(),
        p.radius.len(),
    ];
    if columns.iter().any(|&len| len != n) {
        return Err(fail(format!(
            "inconsistent particle arrays (lengths of id, pos, vel, omega, radius: {columns:?})"
        )));
    }
    check_vec3s(&p.pos.to_vec(), "Points (position)", &p.id).map_err(fail)?;
    check_vec3s(&p.vel.to_vec(), "velocity", &p.id).map_err(fail)?;
    check_vec3s(&p.omega.to_vec(), "spin", &p.id).map_err(fail)?;
    if let Some(i) = p.radius.iter().position(|r| !r.is_finite()) {
        return Err(fail(format!(
            "array 'radius' has a non-finite value ({}) at sphere slot {i} (id {})",
            p.radius[i], p.id[i]
        )));
    }
    if let Some(i) = p.id.iter().position(|&id| i32::try_from(id).is_err()) {
        return Err(fail(format!(
            "array 'id' value {} at sphere slot {i} does not fit in Int32",
            p.id[i]
        )));
    }

    let pl = sim.pipeline();
    let count = |v: &[u16], i: usize| -> i32 {
        if v.len() == n {
            i32::from(v[i])
        } else {
            0
        }
    };

    let contacts: Vec<i32> = (0..n)
        .map(|i| count(&pl.contacts_pp, i) + count(&pl.contacts_pw, i))
        .collect();
    let wall_contacts: Vec<i32> = (0..n).map(|i| count(&pl.contacts_pw, i)).collect();
    let ids: Vec<i32> = p.id.iter().map(|&id| id as i32).collect();
    // An empty column (a state built without materials) reads as material 0.
    let materials: Vec<i32> = (0..n)
        .map(|i| p.material.get(i).map_or(0, |&m| i32::from(m)))
        .collect();
    let connectivity: Vec<i64> = (0..n as i64).collect();
    let offsets: Vec<i64> = (1..=n as i64).collect();
    let vec3s = |v: Vec<Vec3>| -> Vec<f64> { v.iter().flat_map(|a| [a.x, a.y, a.z]).collect() };
    let (vel, spin, points) = (
        vec3s(p.vel.to_vec()),
        vec3s(p.omega.to_vec()),
        vec3s(p.pos.to_vec()),
    );

    let g = Geometry {
        points: &points,
        cells: "Verts",
        connectivity: &connectivity,
        offsets: &offsets,
    };
    write_polydata(path, sim, encoding, g, |w| {
        writeln!(
            w,
            r#"    <Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="0">"#
        )?;

        writeln!(
            w,
            r#"      <PointData Scalars="radius" Vectors="velocity">"#
        )?;
        let e = encoding;
        write_array(w, e, "radius", 1, Column::F64(&p.radius))?;
        write_array(w, e, "velocity", 3, Column::F64(&vel))?;
        write_array(w, e, "spin", 3, Column::F64(&spin))?;
        write_array(w, e, "contacts", 1, Column::I32(&contacts))?;
        write_array(w, e, "wall_contacts", 1, Column::I32(&wall_contacts))?;
        write_array(w, e, "id", 1, Column::I32(&ids))?;
        write_array(w, e, "material", 1, Column::I32(&materials))?;
        writeln!(w, "      </PointData>")
    })
}

/// The box the walls are drawn in, m: the bounding box of the spheres (centre ± radius) and
/// of the points of the active walls, so that a prism of walls (`WallSet::add_box`, the
/// study's container) is its own box, and a side wall reaches from the floor to the top of the
/// spheres once the top wall is gone. An axis of no extent (a lone floor) is widened by half
/// the largest extent (0.05 m without one) on each side. None when there is nothing to
/// bound (no spheres and no active wall).
pub fn container_box(sim: &Simulation) -> Option<(Vec3, Vec3)> {
    let p = &sim.particles;
    let mut lo = Vec3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut hi = -lo;
    for i in 0..p.len() {
        let (c, r) = (p.pos(i), p.radius[i]);
        let r = Vec3::new(r, r, r);
        lo = lo.min(c - r);
        hi = hi.max(c + r);
    }
    for w in sim.walls.walls.iter().filter(|w| w.active) {
        lo = lo.min(w.point);
        hi = hi.max(w.point);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return None;
    }
    let d = hi - lo;
    let widest = d.x.max(d.y).max(d.z);
    let pad = if widest > 0.0 { 0.5 * widest } else { 0.05 };
    let widen = |l: &mut f64, h: &mut f64| {
        if *h - *l <= 1e-12 * widest {
            *l -= pad;
            *h += pad;
        }
    };
    widen(&mut lo.x, &mut hi.x);
    widen(&mut lo.y, &mut hi.y);
    widen(&mut lo.z, &mut hi.z);
    Some((lo, hi))
}

/// The plane through `point` with unit `normal`, clipped to the box `lo..hi`: the corners of
/// the convex polygon where they meet, counter-clockwise seen from the side the normal points
/// to (the spheres' side). Empty when the plane misses the box or only touches an edge or a
/// corner of it.
pub fn clip_plane_to_box(point: Vec3, normal: Vec3, lo: Vec3, hi: Vec3) -> Vec<Vec3> {
    let corner = |k: usize| {
        Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let eps = 1e-12 * (hi - lo).norm();
    let dist = |c: Vec3| {
        let d = (c - point).dot(normal);
        if d.abs() <= eps {
            0.0
        } else {
            d
        }
    };
    let mut pts: Vec<Vec3> = Vec::new();
    let add = |q: Vec3, pts: &mut Vec<Vec3>| {
        if !pts.iter().any(|p| (*p - q).norm() <= eps) {
            pts.push(q);
        }
    };
    // The twelve edges: corner pairs that differ in one bit.
    for a in 0..8usize {
        for bit in [1usize, 2, 4] {
            let b = a | bit;
            if b == a {
                continue;
            }
            let (ca, cb) = (corner(a), corner(b));
            let (da, db) = (dist(ca), dist(cb));
            if da == 0.0 {
                add(ca, &mut pts);
            }
            if db == 0.0 {
                add(cb, &mut pts);
            }
            if da * db < 0.0 {
                add(
                    onto_plane(ca + (cb - ca) * (da / (da - db)), point, normal),
                    &mut pts,
                );
            }
        }
    }
    if pts.len() < 3 {
        return Vec::new();
    }
    // Order by angle about the centroid in a basis (u, v) of the plane with u x v = normal.
    let centre = pts.iter().fold(Vec3::ZERO, |s, p| s + *p) / pts.len() as f64;
    let helper = if normal.x.abs() < 0.9 {
        Vec3::X
    } else {
        Vec3::Y
    };
    let u = normal.cross(helper);
    let u = u / u.norm();
    let v = normal.cross(u);
    let angle = |p: &Vec3| {
        let d = *p - centre;
        d.dot(v).atan2(d.dot(u))
    };
    pts.sort_by(|a, b| angle(a).total_cmp(&angle(b)));
    pts
}

/// `q` moved along `normal` onto the plane through `point`: an intersection's rounding error
/// taken off (exactly, for a plane normal to an axis).
fn onto_plane(q: Vec3, point: Vec3, normal: Vec3) -> Vec3 {
    q - normal * (q - point).dot(normal)
}

/// The part of the convex polygon `poly` on the side of the plane (`point`, `normal`) that the
/// normal points to (Sutherland–Hodgman for one plane: the order of the corners is kept).
pub fn clip_polygon(poly: &[Vec3], point: Vec3, normal: Vec3) -> Vec<Vec3> {
    let scale = poly
        .iter()
        .map(|q| (*q - point).norm())
        .fold(0.0f64, f64::max);
    let eps = 1e-12 * scale;
    let d = |q: Vec3| (q - point).dot(normal);
    let mut out = Vec::with_capacity(poly.len() + 1);
    for (k, &a) in poly.iter().enumerate() {
        let b = poly[(k + 1) % poly.len()];
        let (da, db) = (d(a), d(b));
        if da >= -eps {
            out.push(a);
        }
        if (da < -eps && db > eps) || (da > eps && db < -eps) {
            out.push(onto_plane(a + (b - a) * (da / (da - db)), point, normal));
        }
    }
    if out.len() < 3 {
        out.clear();
    }
    out
}

/// One polygon per active wall, as [`write_walls_vtp`] draws it: `(index in the wall set,
/// corners)`. Each plane is clipped to [`container_box`] and then to the spheres' side of every
/// other active wall that is not parallel to it, so the walls of a prism meet at its edges and
/// the side walls end at a top wall wherever it has moved to (a parallel wall, such as the
/// drop's support above the real floor, does not cut another). Walls that end up with no area
/// are left out.
pub fn wall_polygons(sim: &Simulation) -> Vec<(usize, Vec<Vec3>)> {
    let Some((lo, hi)) = container_box(sim) else {
        return Vec::new();
    };
    let walls = &sim.walls.walls;
    let mut out = Vec::new();
    for (k, w) in walls.iter().enumerate() {
        if !w.active {
            continue;
        }
        let mut poly = clip_plane_to_box(w.point, w.normal, lo, hi);
        for (j, o) in walls.iter().enumerate() {
            if j == k || !o.active || w.normal.dot(o.normal).abs() > 1.0 - 1e-9 {
                continue;
            }
            if poly.is_empty() {
                break;
            }
            poly = clip_polygon(&poly, o.point, o.normal);
        }
        if !poly.is_empty() {
            out.push((k, poly));
        }
    }
    out
}

/// Writes one VTK XML PolyData file (`.vtp`) of the walls of `sim` as they are now: one
/// polygon per active wall, its plane clipped to the container ([`wall_polygons`]; moving walls
/// where they are at this time, switched-off walls left out). The cell data arrays are:
///
/// - `wall` (Int32, the wall's index in the simulation's wall set);
/// - `name` (String, the wall's name: `floor`, `top`, `x-`, ...);
/// - `normal` (3 × Float64, the unit normal, pointing towards the spheres);
/// - `velocity` (3 × Float64, m/s);
/// - `force` (3 × Float64, N: the force of the spheres on the wall in the last step).
///
/// The field data holds `TimeValue` (the simulated time, s) and `Step`, as in [`write_vtp`].
/// Written atomically, with the same checks (no non-finite value is written).
pub fn write_walls_vtp(path: &Path, sim: &Simulation) -> Result<()> {
    write_walls_vtp_with(path, sim, VtkEncoding::Binary)
}

/// [`write_walls_vtp`] with the numeric data arrays in the given encoding (the names are
/// always ASCII, as VTK writes string arrays).
pub fn write_walls_vtp_with(path: &Path, sim: &Simulation, encoding: VtkEncoding) -> Result<()> {
    let fail =
        |what: String| Error::Other(format!("cannot write VTK file {}: {what}", path.display()));
    if !sim.time.is_finite() {
        return Err(fail(format!(
            "the simulated time is not finite ({})",
            sim.time
        )));
    }
    for w in sim.walls.walls.iter().filter(|w| w.active) {
        for (what, v) in [
            ("point", w.point),
            ("normal", w.normal),
            ("velocity", w.velocity),
            ("force", w.force),
        ] {
            if !v.is_finite() {
                return Err(fail(format!(
                    "wall '{}' has a non-finite {what} {v}",
                    w.name
                )));
            }
        }
    }
    let (mut points, mut connectivity, mut offsets) = (Vec::new(), Vec::new(), Vec::new());
    let (mut index, mut names) = (Vec::new(), Vec::new());
    let (mut normal, mut velocity, mut force) = (Vec::new(), Vec::new(), Vec::new());
    for (k, poly) in wall_polygons(sim) {
        let w = &sim.walls.walls[k];
        for q in &poly {
            if !q.is_finite() {
                return Err(fail(format!(
                    "wall '{}' has a non-finite corner {q} (the container box is not finite)",
                    w.name
                )));
            }
            connectivity.push((points.len() / 3) as i64);
            points.extend([q.x, q.y, q.z]);
        }
        offsets.push(connectivity.len() as i64);
        index.push(i32::try_from(k).unwrap_or(i32::MAX));
        names.push(w.name.as_str());
        normal.extend([w.normal.x, w.normal.y, w.normal.z]);
        velocity.extend([w.velocity.x, w.velocity.y, w.velocity.z]);
        force.extend([w.force.x, w.force.y, w.force.z]);
    }
    let (np, nc) = (points.len() / 3, index.len());

    let g = Geometry {
        points: &points,
        cells: "Polys",
        connectivity: &connectivity,
        offsets: &offsets,
    };
    write_polydata(path, sim, encoding, g, |w| {
        writeln!(
            w,
            r#"    <Piece NumberOfPoints="{np}" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="{nc}">"#
        )?;
        writeln!(w, r#"      <CellData Scalars="wall" Normals="normal">"#)?;
        let e = encoding;
        write_array(w, e, "wall", 1, Column::I32(&index))?;
        // VTK's string arrays: each string as its byte values, ended by a 0.
        writeln!(
            w,
            r#"        <Array type="String" Name="name" NumberOfTuples="{nc}" format="ascii">"#
        )?;
        let codes: Vec<String> = names
            .iter()
            .flat_map(|n| n.bytes().chain([0]).map(|b| b.to_string()))
            .collect();
        writeln!(w, "{}", codes.join(" "))?;
        writeln!(w, "        </Array>")?;
        write_array(w, e, "normal", 3, Column::F64(&normal))?;
        write_array(w, e, "velocity", 3, Column::F64(&velocity))?;
        write_array(w, e, "force", 3, Column::F64(&force))?;
        writeln!(w, "      </CellData>")
    })
}

/// An index of `.vtp` snapshots for a ParaView `.pvd` collection file (a time series).
///
/// Collect one entry per snapshot with [`PvdIndex::push`], then write the collection with
/// [`PvdIndex::write`] (it can be rewritten after each snapshot so that a running or
/// interrupted simulation always has a usable index).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PvdIndex {
    /// `(time_s, file_name)` pairs, in the order pushed: simulated time in s and the snapshot's
    /// file name, relative to the folder of the `.pvd` file.
    entries: Vec<(f64, String)>,
}

impl PvdIndex {
    /// An empty index.
    pub fn new() -> PvdIndex {
        PvdIndex::default()
    }

    /// Adds a snapshot: its simulated time `time_s` (s) and its file name, relative to the folder
    /// the `.pvd` file will be written to (e.g. `"frames/frame_000042.vtp"`). An absolute path
    /// inside that folder is made relative when the index is written.
    pub fn push(&mut self, time_s: f64, file_name: impl Into<String>) {
        self.entries.push((time_s, file_name.into()));
    }

    /// The `(time_s, file_name)` entries pushed so far, in order.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Number of snapshots in the index.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the index has no snapshot.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Writes the `.pvd` collection file at `path` (atomically: temporary file, then rename).
    ///
    /// Each entry becomes `<DataSet timestep="t" group="" part="0" file="name"/>`. File names
    /// are written relative to `path`'s folder, with `/` separators, XML-escaped.
    ///
    /// # Errors
    /// An error naming the file if it cannot be written, or naming the entry if its time is not
    /// finite or its file name is empty.
    pub fn write(&self, path: &Path) -> Result<()> {
        let fail = |what: String| {
            Error::Other(format!("cannot write PVD file {}: {what}", path.display()))
        };
        let base = parent_dir(path);
        let mut lines = Vec::with_capacity(self.entries.len());
        for (k, (t, name)) in self.entries.iter().enumerate() {
            if !t.is_finite() {
                return Err(fail(format!(
                    "entry {k} ('{name}') has a non-finite time ({t})"
                )));
            }
            if name.is_empty() {
                return Err(fail(format!(
                    "entry {k} (time {t} s) has an empty file name"
                )));
            }
            let p = Path::new(name);
            let rel = if p.is_absolute() {
                p.strip_prefix(&base).unwrap_or(p)
            } else {
                p
            };
            let rel = rel.to_string_lossy().replace('\\', "/");
            lines.push(format!(
                r#"    <DataSet timestep="{t:e}" group="" part="0" file="{}"/>"#,
                xml_escape(&rel)
            ));
        }
        crate::io::write_atomically(path, |w| {
            writeln!(w, r#"<?xml version="1.0"?>"#)?;
            writeln!(
                w,
                r#"<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">"#
            )?;
            writeln!(w, "  <Collection>")?;
            for line in &lines {
                writeln!(w, "{line}")?;
            }
            writeln!(w, "  </Collection>")?;
            writeln!(w, "</VTKFile>")?;
            Ok(())
        })
    }
}

/// The geometry of a PolyData piece: its points (x, y, z each, m) and its cells, of one kind
/// (`Verts` or `Polys`), as VTK's connectivity (point numbers) and offsets (where each cell
/// ends in the connectivity).
struct Geometry<'a> {
    points: &'a [f64],
    cells: &'static str,
    connectivity: &'a [i64],
    offsets: &'a [i64],
}

/// Writes `path` atomically as a VTK PolyData file holding `sim`'s time and step (ParaView's
/// `TimeValue` and our `Step`) and one piece: its opening tag and data arrays as `data`
/// writes them, then its geometry `g` in `encoding`.
fn write_polydata(
    path: &Path,
    sim: &Simulation,
    encoding: VtkEncoding,
    g: Geometry<'_>,
    data: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    crate::io::write_atomically(path, |w| {
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(
            w,
            r#"<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
        )?;
        writeln!(w, "  <PolyData>")?;
        writeln!(w, "    <FieldData>")?;
        writeln!(
            w,
            r#"      <DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">{:e}</DataArray>"#,
            sim.time
        )?;
        writeln!(
            w,
            r#"      <DataArray type="Int64" Name="Step" NumberOfTuples="1" format="ascii">{}</DataArray>"#,
            sim.steps.min(i64::MAX as u64)
        )?;
        writeln!(w, "    </FieldData>")?;
        data(w)?;
        let e = encoding;
        writeln!(w, "      <Points>")?;
        write_array(w, e, "Points", 3, Column::F64(g.points))?;
        writeln!(w, "      </Points>")?;
        writeln!(w, "      <{}>", g.cells)?;
        write_array(w, e, "connectivity", 1, Column::I64(g.connectivity))?;
        write_array(w, e, "offsets", 1, Column::I64(g.offsets))?;
        writeln!(w, "      </{}>", g.cells)?;
        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </PolyData>")?;
        writeln!(w, "</VTKFile>")?;
        Ok(())
    })
}

/// The folder of `path` (`.` for a bare file name).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Escapes the five XML special characters for use in an attribute value.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Error message if a component of `v` is not finite.
fn check_vec3s(v: &[Vec3], array: &str, ids: &[u32]) -> std::result::Result<(), String> {
    match v
        .iter()
        .position(|a| !(a.x.is_finite() && a.y.is_finite() && a.z.is_finite()))
    {
        None => Ok(()),
        Some(i) => Err(format!(
            "array '{array}' has a non-finite value {} at sphere slot {i} (id {})",
            v[i], ids[i]
        )),
    }
}

/// One data array's values.
enum Column<'a> {
    F64(&'a [f64]),
    I32(&'a [i32]),
    I64(&'a [i64]),
}

impl Column<'_> {
    fn vtk_type(&self) -> &'static str {
        match self {
            Column::F64(_) => "Float64",
            Column::I32(_) => "Int32",
            Column::I64(_) => "Int64",
        }
    }

    /// The values as little-endian bytes.
    fn bytes(&self) -> Vec<u8> {
        match self {
            Column::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Column::I32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Column::I64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }
}

/// Writes one `<DataArray>` of `components` values per tuple (one tuple per line in ASCII).
fn write_array(
    w: &mut dyn Write,
    encoding: VtkEncoding,
    name: &str,
    components: usize,
    col: Column,
) -> io::Result<()> {
    let ty = col.vtk_type();
    let format = match encoding {
        VtkEncoding::Binary => "binary",
        VtkEncoding::Ascii => "ascii",
    };
    writeln!(
        w,
        r#"        <DataArray type="{ty}" Name="{name}" NumberOfComponents="{components}" format="{format}">"#
    )?;
    match encoding {
        VtkEncoding::Binary => {
            // Uncompressed inline binary: base64 of (byte count as UInt64 LE, then the data),
            // encoded as one stream (VTK's vtkXMLWriter and meshio do the same).
            let data = col.bytes();
            let mut block = (data.len() as u64).to_le_bytes().to_vec();
            block.extend_from_slice(&data);
            writeln!(w, "{}", base64(&block))?;
        }
        VtkEncoding::Ascii => {
            let line = |w: &mut dyn Write, vals: Vec<String>| writeln!(w, "{}", vals.join(" "));
            let c = components.max(1);
            match col {
                Column::F64(v) => {
                    for t in v.chunks(c) {
                        line(w, t.iter().map(|x| format!("{x:e}")).collect())?;
                    }
                }
                Column::I32(v) => {
                    for t in v.chunks(c) {
                        line(w, t.iter().map(|x| x.to_string()).collect())?;
                    }
                }
                Column::I64(v) => {
                    for t in v.chunks(c) {
                        line(w, t.iter().map(|x| x.to_string()).collect())?;
                    }
                }
            }
        }
    }
    writeln!(w, "        </DataArray>")
}

/// Standard base64 (RFC 4648, with padding).
fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let v = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        out.push(A[(v >> 18) as usize & 63] as char);
        out.push(A[(v >> 12) as usize & 63] as char);
        out.push(if c.len() > 1 {
            A[(v >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if c.len() > 2 {
            A[v as usize & 63] as char
        } else {
            '='
        });
    }
    out
}

/// One snapshot read back from a `.vtp` file of [`write_vtp`] (or any VTK XML PolyData file
/// with inline ASCII or uncompressed binary arrays). SI units, as written: positions and radii
/// in m, velocities in (simulated) m/s, the time in simulated s.
///
/// `pos` and `radius` are always there (one entry per sphere); the other arrays are `None`
/// when the file lacks them (`material` is missing in files of grainfall 0.1 before `render`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VtpSnapshot {
    /// `TimeValue` of the field data: the simulated time, s (NaN when the file has none).
    pub time_s: f64,
    /// `Step` of the field data: steps taken, when the file has it.
    pub step: Option<i64>,
    /// Sphere centres (`Points`), m.
    pub pos: Vec<[f64; 3]>,
    /// Radii, m.
    pub radius: Vec<f64>,
    /// Velocities, simulated m/s.
    pub velocity: Option<Vec<[f64; 3]>>,
    /// Sphere–sphere plus sphere–wall contacts of each sphere.
    pub contacts: Option<Vec<i32>>,
    /// Stable sphere ids.
    pub id: Option<Vec<i32>>,
    /// Index of each sphere's material in the run's material table.
    pub material: Option<Vec<i32>>,
}

impl VtpSnapshot {
    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether the snapshot has no sphere.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
}

/// Reads a `.vtp` snapshot (see [`VtpSnapshot`]).
///
/// # Errors
/// An error naming the file if it cannot be read, is not VTK XML PolyData, uses an encoding
/// this reader does not support (appended or compressed data, big-endian), lacks `Points` or
/// `radius`, has an array whose length does not match the number of points, or holds a
/// value that is not finite.
pub fn read_vtp(path: &Path) -> Result<VtpSnapshot> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Other(format!("cannot read VTK file {}: {e}", path.display())))?;
    parse_vtp(&text).map_err(|m| Error::Other(format!("VTK file {}: {m}", path.display())))
}

/// Parses the text of a `.vtp` file; the error says what is wrong (without the file name).
pub fn parse_vtp(text: &str) -> std::result::Result<VtpSnapshot, String> {
    let head = tag_at(text, "VTKFile").ok_or("not a VTK XML file (no <VTKFile> element)")?;
    match attr_of(head, "type") {
        Some("PolyData") => {}
        other => {
            return Err(format!(
                "VTKFile type is {}, expected PolyData",
                other.unwrap_or("missing")
            ))
        }
    }
    if attr_of(head, "byte_order").is_some_and(|b| b != "LittleEndian") {
        return Err("big-endian data are not supported (only LittleEndian)".into());
    }
    if attr_of(head, "compressor").is_some() {
        return Err("compressed data are not supported (write the file uncompressed)".into());
    }
    let header_bytes = match attr_of(head, "header_type").unwrap_or("UInt32") {
        "UInt32" => 4,
        "UInt64" => 8,
        h => return Err(format!("header_type {h} is not supported (UInt32, UInt64)")),
    };
    if text.contains("<AppendedData") {
        return Err("appended data are not supported (only inline ascii or binary arrays)".into());
    }
    let piece = tag_at(text, "Piece").ok_or("no <Piece> element")?;
    let n: usize = attr_of(piece, "NumberOfPoints")
        .ok_or("<Piece> has no NumberOfPoints")?
        .trim()
        .parse()
        .map_err(|_| "<Piece> NumberOfPoints is not a whole number".to_string())?;

    let mut snap = VtpSnapshot {
        time_s: f64::NAN,
        ..VtpSnapshot::default()
    };
    let mut rest = text;
    while let Some(start) = rest.find("<DataArray") {
        let after = &rest[start..];
        let open_end = after.find('>').ok_or("a <DataArray> tag is not closed")?;
        let tag = &after[..open_end];
        let name = attr_of(tag, "Name").unwrap_or("").to_string();
        let (body, next) = if tag.ends_with('/') {
            ("", &after[open_end + 1..])
        } else {
            let close = after
                .find("</DataArray>")
                .ok_or_else(|| format!("array '{name}' is not closed"))?;
            (
                &after[open_end + 1..close],
                &after[close + "</DataArray>".len()..],
            )
        };
        rest = next;
        let wanted = [
            "TimeValue",
            "Step",
            "Points",
            "radius",
            "velocity",
            "contacts",
            "id",
            "material",
        ];
        if !wanted.contains(&name.as_str()) {
            continue;
        }
        let values =
            array_values(tag, body, header_bytes).map_err(|m| format!("array '{name}': {m}"))?;
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(format!(
                "array '{name}' has a non-finite value ({}) at entry {i}",
                values[i]
            ));
        }
        let comps: usize = attr_of(tag, "NumberOfComponents")
            .unwrap_or("1")
            .trim()
            .parse()
            .map_err(|_| format!("array '{name}': NumberOfComponents is not a whole number"))?;
        let per_point = |want: usize| -> std::result::Result<(), String> {
            if comps != want || values.len() != n * want {
                Err(format!(
                    "array '{name}' has {} values in {comps} component(s), expected {} ({n} points x {want})",
                    values.len(),
                    n * want
                ))
            } else {
                Ok(())
            }
        };
        let triples = |v: &[f64]| v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect::<Vec<_>>();
        let ints = |v: &[f64]| v.iter().map(|&x| x as i32).collect::<Vec<_>>();
        match name.as_str() {
            "TimeValue" => snap.time_s = *values.first().ok_or("array 'TimeValue' is empty")?,
            "Step" => snap.step = values.first().map(|&s| s as i64),
            "Points" => {
                per_point(3)?;
                snap.pos = triples(&values);
            }
            "radius" => {
                per_point(1)?;
                if let Some(i) = values.iter().position(|&r| r <= 0.0) {
                    return Err(format!(
                        "array 'radius' has a radius {} <= 0 at point {i}",
                        values[i]
                    ));
                }
                snap.radius = values;
            }
            "velocity" => {
                per_point(3)?;
                snap.velocity = Some(triples(&values));
            }
            "contacts" => {
                per_point(1)?;
                snap.contacts = Some(ints(&values));
            }
            "id" => {
                per_point(1)?;
                snap.id = Some(ints(&values));
            }
            _ => {
                per_point(1)?;
                snap.material = Some(ints(&values));
            }
        }
    }
    if snap.pos.len() != n {
        return Err(format!("no 'Points' array for the {n} points"));
    }
    if snap.radius.len() != n {
        return Err(format!("no 'radius' array for the {n} points"));
    }
    Ok(snap)
}

/// The text of the first `<name ...>` opening tag in `xml` (without the angle brackets).
fn tag_at<'a>(xml: &'a str, name: &str) -> Option<&'a str> {
    let open = format!("<{name}");
    let mut from = 0;
    while let Some(k) = xml[from..].find(&open) {
        let s = from + k;
        let after = &xml[s + open.len()..];
        // `<Piece` must not match `<PieceX`.
        if after.starts_with(|c: char| c.is_whitespace() || c == '>' || c == '/') {
            let end = after.find('>')?;
            return Some(&xml[s + 1..s + open.len() + end]);
        }
        from = s + open.len();
    }
    None
}

/// The value of attribute `name` in an opening tag's text.
fn attr_of<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!("{name}=\"");
    let mut from = 0;
    while let Some(k) = tag[from..].find(&key) {
        let s = from + k;
        // A whole attribute name: preceded by white space.
        if tag[..s].ends_with(char::is_whitespace) {
            let start = s + key.len();
            let len = tag[start..].find('"')?;
            return Some(&tag[start..start + len]);
        }
        from = s + key.len();
    }
    None
}

/// The values of one `<DataArray>` (ascii, or inline uncompressed binary with a byte-count
/// header of `header_bytes`), as f64.
fn array_values(
    tag: &str,
    body: &str,
    header_bytes: usize,
) -> std::result::Result<Vec<f64>, String> {
    let ty = attr_of(tag, "type").ok_or("no type")?;
    let size = match ty {
        "Int8" | "UInt8" => 1,
        "Int16" | "UInt16" => 2,
        "Int32" | "UInt32" | "Float32" => 4,
        "Int64" | "UInt64" | "Float64" => 8,
        t => return Err(format!("type {t} is not supported")),
    };
    match attr_of(tag, "format").unwrap_or("ascii") {
        "ascii" => body
            .split_whitespace()
            .map(|v| {
                v.parse::<f64>()
                    .map_err(|_| format!("'{v}' is not a number"))
            })
            .collect(),
        "binary" => {
            let bytes = unbase64(body.trim())?;
            if bytes.len() < header_bytes {
                return Err("binary data shorter than its header".into());
            }
            let (head, data) = bytes.split_at(header_bytes);
            let mut h = [0u8; 8];
            h[..header_bytes].copy_from_slice(head);
            let count = u64::from_le_bytes(h) as usize;
            if count > data.len() || !count.is_multiple_of(size) {
                return Err(format!(
                    "binary header says {count} bytes, the data hold {} (values of {size} bytes)",
                    data.len()
                ));
            }
            let data = &data[..count];
            let mut b = [0u8; 8];
            Ok(data
                .chunks(size)
                .map(|c| {
                    b[..size].copy_from_slice(c);
                    match ty {
                        "Float64" => f64::from_le_bytes(b),
                        "Float32" => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                        "Int8" => b[0] as i8 as f64,
                        "UInt8" => b[0] as f64,
                        "Int16" => i16::from_le_bytes([b[0], b[1]]) as f64,
                        "UInt16" => u16::from_le_bytes([b[0], b[1]]) as f64,
                        "Int32" => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                        "UInt32" => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                        "Int64" => i64::from_le_bytes(b) as f64,
                        _ => u64::from_le_bytes(b) as f64,
                    }
                })
                .collect())
        }
        f => Err(format!("format {f} is not supported (ascii, binary)")),
    }
}

/// Decodes standard base64 (RFC 4648). Each group of four characters may end in padding, so
/// a header and data encoded as two streams one after the other decode too.
fn unbase64(s: &str) -> std::result::Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(s.len() / 4 * 3);
    let mut group = [0u8; 4];
    let mut k = 0;
    let mut pad = 0;
    for c in s.bytes().filter(|c| !c.is_ascii_whitespace()) {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            b'=' => {
                pad += 1;
                0
            }
            _ => return Err(format!("'{}' is not a base64 character", c as char)),
        };
        if pad > 0 && c != b'=' {
            return Err("base64 padding in the middle of a group".into());
        }
        group[k] = v;
        k += 1;
        if k == 4 {
            if pad > 2 {
                return Err("bad base64 padding".into());
            }
            let v = (u32::from(group[0]) << 18)
                | (u32::from(group[1]) << 12)
                | (u32::from(group[2]) << 6)
                | u32::from(group[3]);
            out.extend_from_slice(&v.to_be_bytes()[1..4 - pad]);
            k = 0;
            pad = 0;
        }
    }
    if k != 0 {
        return Err("base64 data end inside a group of four characters".into());
    }
    Ok(out)
}

/// One wall read back from a walls `.vtp` file of [`write_walls_vtp`]: its polygon (the
/// plane clipped to the container) and its unit normal, m.
#[derive(Clone, Debug, PartialEq)]
pub struct WallPolygon {
    /// The unit normal (towards the spheres).
    pub normal: [f64; 3],
    /// The polygon's corners, m, in order.
    pub corners: Vec<[f64; 3]>,
}

/// Reads the wall polygons of a walls `.vtp` file (see [`write_walls_vtp`]).
///
/// # Errors
/// As [`read_vtp`]: an error naming the file if it cannot be read, is not VTK XML PolyData
/// in a supported encoding, lacks `Points`, `connectivity`, `offsets` or `normal`, or has
/// indices or lengths that do not fit together.
pub fn read_walls_vtp(path: &Path) -> Result<Vec<WallPolygon>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Other(format!("cannot read VTK file {}: {e}", path.display())))?;
    parse_walls_vtp(&text).map_err(|m| Error::Other(format!("VTK file {}: {m}", path.display())))
}

/// Parses the text of a walls `.vtp` file; the error says what is wrong.
fn parse_walls_vtp(text: &str) -> std::result::Result<Vec<WallPolygon>, String> {
    let head = tag_at(text, "VTKFile").ok_or("not a VTK XML file (no <VTKFile> element)")?;
    if attr_of(head, "type") != Some("PolyData") {
        return Err("VTKFile type is not PolyData".into());
    }
    if attr_of(head, "compressor").is_some() || text.contains("<AppendedData") {
        return Err("compressed or appended data are not supported".into());
    }
    let header_bytes = match attr_of(head, "header_type").unwrap_or("UInt32") {
        "UInt64" => 8,
        _ => 4,
    };
    let mut arrays: Vec<(String, Vec<f64>)> = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find("<DataArray") {
        let after = &rest[start..];
        let open_end = after.find('>').ok_or("a <DataArray> tag is not closed")?;
        let tag = &after[..open_end];
        let name = attr_of(tag, "Name").unwrap_or("").to_string();
        let close = after
            .find("</DataArray>")
            .ok_or_else(|| format!("array '{name}' is not closed"))?;
        if ["Points", "connectivity", "offsets", "normal"].contains(&name.as_str()) {
            let v = array_values(tag, &after[open_end + 1..close], header_bytes)
                .map_err(|m| format!("array '{name}': {m}"))?;
            if v.iter().any(|x| !x.is_finite()) {
                return Err(format!("array '{name}' has a non-finite value"));
            }
            arrays.push((name, v));
        }
        rest = &after[close + "</DataArray>".len()..];
    }
    let get = |n: &str| {
        arrays
            .iter()
            .find(|a| a.0 == n)
            .map(|a| a.1.as_slice())
            .ok_or_else(|| format!("no '{n}' array"))
    };
    let (points, conn, offsets, normals) = (
        get("Points")?,
        get("connectivity")?,
        get("offsets")?,
        get("normal")?,
    );
    if points.len() % 3 != 0 || normals.len() != 3 * offsets.len() {
        return Err(format!(
            "{} point values and {} normal values for {} polygons do not fit",
            points.len(),
            normals.len(),
            offsets.len()
        ));
    }
    let mut walls = Vec::with_capacity(offsets.len());
    let mut from = 0usize;
    for (k, &end) in offsets.iter().enumerate() {
        let end = end as usize;
        if end < from || end > conn.len() {
            return Err(format!("polygon {k}: offset {end} out of order or range"));
        }
        let mut corners = Vec::with_capacity(end - from);
        for &c in &conn[from..end] {
            let c = c as usize;
            if 3 * c + 2 >= points.len() {
                return Err(format!("polygon {k}: point index {c} out of range"));
            }
            corners.push([points[3 * c], points[3 * c + 1], points[3 * c + 2]]);
        }
        walls.push(WallPolygon {
            normal: [normals[3 * k], normals[3 * k + 1], normals[3 * k + 2]],
            corners,
        });
        from = end;
    }
    Ok(walls)
}

/// Reads a `.pvd` collection (as [`PvdIndex::write`] writes it): one `(time, file)` entry per
/// `<DataSet>`, in file order, the file names as written (relative to the `.pvd`'s folder).
///
/// # Errors
/// An error naming the file if it cannot be read, is not a VTK Collection, or has a
/// `<DataSet>` without a `file` or with a `timestep` that is not a finite number.
pub fn read_pvd(path: &Path) -> Result<PvdIndex> {
    let fail = |m: String| Error::Other(format!("PVD file {}: {m}", path.display()));
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Other(format!("cannot read PVD file {}: {e}", path.display())))?;
    let head = tag_at(&text, "VTKFile").ok_or_else(|| fail("not a VTK XML file".into()))?;
    if attr_of(head, "type") != Some("Collection") {
        return Err(fail("VTKFile type is not Collection".into()));
    }
    let mut idx = PvdIndex::new();
    let mut rest = text.as_str();
    let mut k = 0;
    while let Some(s) = rest.find("<DataSet") {
        let after = &rest[s..];
        let end = after
            .find('>')
            .ok_or_else(|| fail(format!("DataSet {k} is not closed")))?;
        let tag = &after[..end];
        let file = attr_of(tag, "file")
            .filter(|f| !f.is_empty())
            .ok_or_else(|| fail(format!("DataSet {k} has no file")))?;
        let t: f64 = attr_of(tag, "timestep")
            .unwrap_or("0")
            .trim()
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite())
            .ok_or_else(|| fail(format!("DataSet {k} ('{file}') has no finite timestep")))?;
        idx.push(t, xml_unescape(file));
        rest = &after[end..];
        k += 1;
    }
    Ok(idx)
}

/// Undoes [`xml_escape`] (and numeric character references are left as they are).
fn xml_unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::walls::Wall;
    use crate::{ContactModel, Material};
    use std::fs;
    use std::sync::atomic::{AtomicU64, Ordering};

    /// A fresh, empty folder under the system temp dir.
    fn temp_dir(tag: &str) -> PathBuf {
        static K: AtomicU64 = AtomicU64::new(0);
        let d = std::env::temp_dir().join(format!(
            "grainfall-vtk-{tag}-{}-{}",
            std::process::id(),
            K.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn small_sim() -> Simulation {
        let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81));
        let m = sim.add_material(Material::paper_aluminium()).unwrap();
        // Two touching spheres on a floor, plus one in the air.
        sim.add_sphere(Vec3::new(0.0, 0.0, 0.00399), 0.004, m)
            .unwrap();
        sim.add_sphere(Vec3::new(0.00799, 0.0, 0.00399), 0.004, m)
            .unwrap();
        sim.add_sphere(Vec3::new(0.0, 0.0, 0.05), 0.003, m).unwrap();
        sim.particles.set_vel(2, Vec3::new(0.1, -0.2, -1.5));
        sim.particles.set_omega(2, Vec3::new(3.0, 0.0, -1e-300));
        sim.walls
            .add(Wall::new("floor", Vec3::ZERO, Vec3::Z).unwrap());
        sim
    }

    fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
        let key = format!(" {name}=\"");
        let start = tag.find(&key)? + key.len();
        let len = tag[start..].find('"')?;
        Some(&tag[start..start + len])
    }

    /// Parses every `<DataArray ...>values</DataArray>` into (open tag, values).
    fn data_arrays(xml: &str) -> Vec<(String, Vec<String>)> {
        let mut out = Vec::new();
        let mut rest = xml;
        while let Some(s) = rest.find("<DataArray") {
            let after = &rest[s..];
            let close_tag = after.find('>').unwrap();
            let tag = after[..close_tag].to_string();
            let body_end = after.find("</DataArray>").expect("DataArray not closed");
            assert!(
                !after[close_tag + 1..body_end].contains('<'),
                "nested tag in DataArray"
            );
            let body = &after[close_tag + 1..body_end];
            let values = if attr(&tag, "format") == Some("binary") {
                decode_binary(&tag, body.trim())
            } else {
                assert_eq!(attr(&tag, "format"), Some("ascii"), "{tag}");
                body.split_whitespace().map(str::to_string).collect()
            };
            out.push((tag, values));
            rest = &after[body_end + "</DataArray>".len()..];
        }
        out
    }

    /// Decodes standard base64, checking the alphabet and the padding.
    fn unbase64(s: &str) -> Vec<u8> {
        const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        assert_eq!(
            s.len() % 4,
            0,
            "base64 length {} is not a multiple of 4",
            s.len()
        );
        let mut out = Vec::new();
        for chunk in s.as_bytes().chunks(4) {
            let pad = chunk.iter().rev().take_while(|&&c| c == b'=').count();
            assert!(pad <= 2 && !chunk[..4 - pad].contains(&b'='), "bad padding");
            let mut v = 0u32;
            for &c in &chunk[..4 - pad] {
                let k = A
                    .iter()
                    .position(|&a| a == c)
                    .expect("not a base64 character");
                v = (v << 6) | k as u32;
            }
            v <<= 6 * pad as u32;
            out.extend_from_slice(&v.to_be_bytes()[1..4 - pad]);
        }
        out
    }

    /// The values of an inline binary array, as the ASCII writer spells them; checks the
    /// UInt64 byte-count header against the data that follows it.
    fn decode_binary(tag: &str, body: &str) -> Vec<String> {
        let bytes = unbase64(body);
        assert!(bytes.len() >= 8, "{tag}: no header");
        let count = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        let data = &bytes[8..];
        assert_eq!(count, data.len(), "{tag}: header byte count");
        match attr(tag, "type").unwrap() {
            "Float64" => data
                .chunks(8)
                .map(|c| format!("{:e}", f64::from_le_bytes(c.try_into().unwrap())))
                .collect(),
            "Int32" => data
                .chunks(4)
                .map(|c| i32::from_le_bytes(c.try_into().unwrap()).to_string())
                .collect(),
            "Int64" => data
                .chunks(8)
                .map(|c| i64::from_le_bytes(c.try_into().unwrap()).to_string())
                .collect(),
            t => panic!("{tag}: unexpected type {t}"),
        }
    }

    fn check_vtp(xml: &str, n: usize) -> Vec<(String, Vec<String>)> {
        assert!(xml.starts_with("<?xml"));
        assert!(xml.contains(
            r#"<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#
        ));
        for tag in [
            "VTKFile",
            "PolyData",
            "Piece",
            "PointData",
            "Points",
            "Verts",
            "FieldData",
        ] {
            assert_eq!(xml.matches(&format!("<{tag}")).count(), 1, "<{tag}");
            assert_eq!(xml.matches(&format!("</{tag}>")).count(), 1, "</{tag}>");
        }
        assert_eq!(
            xml.matches("<DataArray").count(),
            xml.matches("</DataArray>").count()
        );
        let piece = &xml[xml.find("<Piece").unwrap()..];
        let piece = &piece[..piece.find('>').unwrap()];
        assert_eq!(attr(piece, "NumberOfPoints"), Some(n.to_string().as_str()));
        assert_eq!(attr(piece, "NumberOfVerts"), Some(n.to_string().as_str()));
        let arrays = data_arrays(xml);
        for (tag, values) in &arrays {
            let tuples = match attr(tag, "NumberOfTuples") {
                Some(t) => t.parse::<usize>().unwrap(),
                None => n,
            };
            let comps: usize = attr(tag, "NumberOfComponents")
                .unwrap_or("1")
                .parse()
                .unwrap();
            assert_eq!(values.len(), tuples * comps, "{tag}");
            for v in values {
                let x: f64 = v.parse().unwrap_or_else(|_| panic!("{tag}: bad value {v}"));
                assert!(x.is_finite());
            }
        }
        arrays
    }

    fn array<'a>(arrays: &'a [(String, Vec<String>)], name: &str) -> &'a [String] {
        &arrays
            .iter()
            .find(|(t, _)| attr(t, "Name") == Some(name))
            .unwrap_or_else(|| panic!("no array {name}"))
            .1
    }

    #[test]
    fn vtp_is_well_formed_before_and_after_stepping() {
        for encoding in [VtkEncoding::Binary, VtkEncoding::Ascii] {
            well_formed(encoding);
        }
    }

    fn well_formed(encoding: VtkEncoding) {
        let dir = temp_dir("vtp");
        let mut sim = small_sim();
        let path = dir.join("frame_0.vtp");
        write_vtp_with(&path, &sim, encoding).unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        let arrays = check_vtp(&xml, 3);
        for name in [
            "radius",
            "velocity",
            "spin",
            "contacts",
            "wall_contacts",
            "id",
            "material",
            "Points",
        ] {
            array(&arrays, name);
        }
        assert_eq!(array(&arrays, "material"), ["0", "0", "0"]);
        assert_eq!(array(&arrays, "contacts"), ["0", "0", "0"]);
        assert_eq!(array(&arrays, "id"), ["0", "1", "2"]);
        assert_eq!(array(&arrays, "offsets"), ["1", "2", "3"]);
        assert_eq!(array(&arrays, "connectivity"), ["0", "1", "2"]);
        let vel: Vec<f64> = array(&arrays, "velocity")
            .iter()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(&vel[6..], &[0.1, -0.2, -1.5]);
        let spin: Vec<f64> = array(&arrays, "spin")
            .iter()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(&spin[6..], &[3.0, 0.0, -1e-300]);
        let radius: Vec<f64> = array(&arrays, "radius")
            .iter()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(radius, [0.004, 0.004, 0.003]);

        sim.set_dt_fraction(0.2).unwrap();
        sim.run(3).unwrap();
        write_vtp_with(&path, &sim, encoding).unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        let arrays = check_vtp(&xml, 3);
        // Sphere 0 touches sphere 1 and the floor; sphere 1 touches sphere 0 and the floor.
        assert_eq!(array(&arrays, "contacts"), ["2", "2", "0"]);
        assert_eq!(array(&arrays, "wall_contacts"), ["1", "1", "0"]);
        let t: f64 = array(&arrays, "TimeValue")[0].parse().unwrap();
        assert_eq!(t, sim.time);
        assert_eq!(array(&arrays, "Step"), ["3"]);
        // Only the final file is left: no temporary files.
        let names: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["frame_0.vtp"]);
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn binary_is_the_default_and_decodes_to_the_ascii_values() {
        let dir = temp_dir("enc");
        let mut sim = small_sim();
        sim.set_dt_fraction(0.2).unwrap();
        sim.run(7).unwrap();
        // awkward values: the last bit matters
        sim.particles
            .set_vel(0, Vec3::new(0.1 + 0.2, 1.0 / 3.0, -5e-324));
        let (b, a) = (dir.join("b.vtp"), dir.join("a.vtp"));
        write_vtp(&b, &sim).unwrap();
        write_vtp_with(&a, &sim, VtkEncoding::Ascii).unwrap();
        let (xb, xa) = (
            fs::read_to_string(&b).unwrap(),
            fs::read_to_string(&a).unwrap(),
        );
        let bin = data_arrays(&xb);
        let asc = data_arrays(&xa);
        // every point and cell array is binary in one file, ASCII in the other
        assert_eq!(xb.matches(r#"format="binary""#).count(), 10);
        assert_eq!(xa.matches(r#"format="ascii""#).count(), 12);
        assert_eq!(bin.len(), asc.len());
        for ((tb, vb), (ta, va)) in bin.iter().zip(&asc) {
            assert_eq!(attr(tb, "Name"), attr(ta, "Name"));
            assert_eq!(attr(tb, "type"), attr(ta, "type"));
            assert_eq!(vb, va, "{tb}");
        }
        let vel = array(&bin, "velocity");
        assert_eq!(
            vel[0].parse::<f64>().unwrap().to_bits(),
            (0.1f64 + 0.2).to_bits()
        );
        assert_eq!(vel[2], "-5e-324");
        check_vtp(&xb, 3);
        // Header counts: 3 Float64 radii = 24 bytes after the 8-byte header, and so on.
        let radius_tag = &bin
            .iter()
            .find(|(t, _)| attr(t, "Name") == Some("radius"))
            .unwrap()
            .0;
        let body_start = xb.find(radius_tag.as_str()).unwrap() + radius_tag.len() + 1;
        let body = xb[body_start..].trim_start();
        let body = &body[..body.find('<').unwrap()].trim();
        assert_eq!(unbase64(body).len(), 8 + 24);
        assert_eq!(&unbase64(body)[..8], &24u64.to_le_bytes());
        let _ = fs::remove_dir_all(&dir);
    }

    /// A 20 x 20 x 30 mm box of walls with one sphere in it, its top wall moving down.
    fn boxed_sim() -> Simulation {
        let mut sim = Simulation::new(ContactModel::default(), Vec3::new(0.0, 0.0, -9.81));
        let m = sim.add_material(Material::paper_aluminium()).unwrap();
        sim.add_sphere(Vec3::new(0.01, 0.01, 0.004), 0.004, m)
            .unwrap();
        sim.walls
            .add_box(Vec3::ZERO, Vec3::new(0.02, 0.02, 0.03))
            .unwrap();
        sim.walls.by_name_mut("top").unwrap().velocity = Vec3::new(0.0, 0.0, -0.1);
        sim.set_dt_fraction(0.2).unwrap();
        sim
    }

    /// The polygons of a walls file: (name, corners), with the file's structure checked.
    fn read_walls(xml: &str) -> Vec<(String, Vec<Vec3>)> {
        assert!(xml.starts_with("<?xml"));
        for tag in [
            "VTKFile", "PolyData", "Piece", "CellData", "Points", "Polys",
        ] {
            assert_eq!(xml.matches(&format!("<{tag}")).count(), 1, "<{tag}");
            assert_eq!(xml.matches(&format!("</{tag}>")).count(), 1, "</{tag}>");
        }
        let piece = &xml[xml.find("<Piece").unwrap()..];
        let piece = &piece[..piece.find('>').unwrap()];
        let np: usize = attr(piece, "NumberOfPoints").unwrap().parse().unwrap();
        let nc: usize = attr(piece, "NumberOfPolys").unwrap().parse().unwrap();
        let arrays = data_arrays(xml);
        let f = |name: &str| -> Vec<f64> {
            array(&arrays, name)
                .iter()
                .map(|v| v.parse().unwrap())
                .collect()
        };
        let points = f("Points");
        let (conn, offs) = (f("connectivity"), f("offsets"));
        assert_eq!(points.len(), 3 * np);
        assert_eq!(
            (offs.len(), f("wall").len(), f("force").len()),
            (nc, nc, 3 * nc)
        );
        assert_eq!(offs.last().copied().unwrap_or(0.0) as usize, conn.len());
        // The names: a String array, each name's bytes ended by a 0.
        let s = xml.find(r#"<Array type="String" Name="name""#).unwrap();
        let body = &xml[s..];
        let body = &body[body.find('>').unwrap() + 1..body.find("</Array>").unwrap()];
        let bytes: Vec<u8> = body
            .split_whitespace()
            .map(|b| b.parse().unwrap())
            .collect();
        let names: Vec<String> = bytes
            .split(|&b| b == 0)
            .take(nc)
            .map(|n| String::from_utf8(n.to_vec()).unwrap())
            .collect();
        assert_eq!(bytes.iter().filter(|&&b| b == 0).count(), nc);
        let mut start = 0;
        names
            .into_iter()
            .zip(&offs)
            .map(|(n, &end)| {
                let corners = conn[start..end as usize]
                    .iter()
                    .map(|&c| {
                        let c = c as usize;
                        Vec3::new(points[3 * c], points[3 * c + 1], points[3 * c + 2])
                    })
                    .collect();
                start = end as usize;
                (n, corners)
            })
            .collect()
    }

    /// Twice the area vector of a polygon (its corners' cross products summed).
    fn area2(p: &[Vec3]) -> Vec3 {
        (0..p.len()).fold(Vec3::ZERO, |s, k| s + p[k].cross(p[(k + 1) % p.len()]))
    }

    #[test]
    fn planes_are_clipped_to_the_box_counter_clockwise_about_their_normal() {
        let (lo, hi) = (Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0));
        let z = clip_plane_to_box(Vec3::new(0.0, 0.0, 1.5), Vec3::Z, lo, hi);
        assert_eq!(z.len(), 4);
        assert!(z.iter().all(|p| p.z == 1.5));
        assert_eq!(area2(&z), Vec3::new(0.0, 0.0, 4.0)); // 1 x 2, counter-clockwise about +z
        let face = clip_plane_to_box(hi, -Vec3::X, lo, hi);
        assert_eq!(face.len(), 4);
        assert!((area2(&face) - Vec3::new(-12.0, 0.0, 0.0)).norm() < 1e-12);
        // Through the centre of a cube, normal (1, 1, 1): a regular hexagon.
        let n = Vec3::new(1.0, 1.0, 1.0) / 3f64.sqrt();
        let hex = clip_plane_to_box(Vec3::new(0.5, 0.5, 0.5), n, lo, Vec3::new(1.0, 1.0, 1.0));
        assert_eq!(hex.len(), 6);
        for p in &hex {
            assert!((*p - Vec3::new(0.5, 0.5, 0.5)).dot(n).abs() < 1e-15);
        }
        assert!(area2(&hex).dot(n) > 0.0);
        // Missing the box, or touching it only at a corner: nothing.
        assert!(clip_plane_to_box(Vec3::new(0.0, 0.0, 4.0), Vec3::Z, lo, hi).is_empty());
        assert!(clip_plane_to_box(hi, n, lo, hi).is_empty());
        // The half of a square on the normal's side.
        let half = clip_polygon(&z, Vec3::new(0.25, 0.0, 0.0), -Vec3::X);
        assert_eq!(half.len(), 4);
        assert!(half.iter().all(|p| p.x <= 0.25));
        assert!((area2(&half) - Vec3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
    }

    #[test]
    fn walls_are_written_as_the_container_with_moving_walls_where_they_are() {
        let dir = temp_dir("walls");
        let mut sim = boxed_sim();
        sim.run(40).unwrap();
        let top_z = sim.walls.by_name("top").unwrap().point.z;
        assert!(top_z < 0.03, "the top wall moved: {top_z}");
        for encoding in [VtkEncoding::Binary, VtkEncoding::Ascii] {
            let path = dir.join("walls.vtp");
            write_walls_vtp_with(&path, &sim, encoding).unwrap();
            let polys = read_walls(&fs::read_to_string(&path).unwrap());
            let names: Vec<&str> = polys.iter().map(|(n, _)| n.as_str()).collect();
            assert_eq!(names, ["x-", "x+", "y-", "y+", "floor", "top"]);
            for (name, corners) in &polys {
                assert_eq!(corners.len(), 4, "{name}");
                let w = sim.walls.by_name(name).unwrap();
                // each polygon lies in its plane, faces the spheres, and spans the box
                for c in corners {
                    assert!(w.distance(*c).abs() < 1e-15, "{name}: {c}");
                    assert!(
                        c.x >= 0.0 && c.x <= 0.02 && c.z >= 0.0 && c.z <= top_z,
                        "{c}"
                    );
                }
                assert!(area2(corners).dot(w.normal) > 0.0, "{name}");
            }
            let x_minus = &polys[0].1;
            let z_max = x_minus.iter().map(|c| c.z).fold(0.0, f64::max);
            assert_eq!(z_max, top_z, "the side walls end at the moved top wall");
            let top = &polys[5].1;
            assert!(top.iter().all(|c| c.z == top_z));
        }
        // A switched-off wall is left out; the side walls then reach the spheres' top or the
        // highest wall point (the box's corner where add_box put x+, y+).
        sim.walls.by_name_mut("top").unwrap().active = false;
        let path = dir.join("open.vtp");
        write_walls_vtp(&path, &sim).unwrap();
        let polys = read_walls(&fs::read_to_string(&path).unwrap());
        assert_eq!(polys.len(), 5);
        let z_max = polys[0].1.iter().map(|c| c.z).fold(0.0, f64::max);
        assert_eq!(z_max, 0.03);
        // No walls, no spheres: an empty but valid file.
        let empty = Simulation::new(ContactModel::default(), Vec3::ZERO);
        write_walls_vtp(&path, &empty).unwrap();
        assert!(read_walls(&fs::read_to_string(&path).unwrap()).is_empty());
        // A lone floor under one sphere: a square around it.
        let floor = read_walls(&{
            write_walls_vtp(&path, &small_sim()).unwrap();
            fs::read_to_string(&path).unwrap()
        });
        assert_eq!(floor.len(), 1);
        assert_eq!(floor[0].1.len(), 4);
        // A non-finite wall is refused by name, and no file is written.
        let mut bad = boxed_sim();
        bad.walls.by_name_mut("x+").unwrap().velocity.y = f64::NAN;
        let e = write_walls_vtp(&dir.join("bad.vtp"), &bad)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("x+") && e.contains("velocity") && e.contains("(0, NaN, 0)"),
            "{e}"
        );
        assert!(!dir.join("bad.vtp").exists());
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (plain, enc) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), enc);
            assert_eq!(unbase64(enc), plain.as_bytes());
        }
    }

    #[test]
    fn vtp_of_empty_simulation() {
        let dir = temp_dir("empty");
        let sim = Simulation::new(ContactModel::default(), Vec3::ZERO);
        let path = dir.join("empty.vtp");
        write_vtp(&path, &sim).unwrap();
        check_vtp(&fs::read_to_string(&path).unwrap(), 0);
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn non_finite_values_are_refused() {
        let dir = temp_dir("nan");
        let mut sim = small_sim();
        sim.particles.vel.y[1] = f64::NAN;
        let path = dir.join("bad.vtp");
        let e = write_vtp(&path, &sim).unwrap_err().to_string();
        assert!(
            e.contains("velocity") && e.contains("bad.vtp") && e.contains("slot 1"),
            "{e}"
        );
        assert!(
            fs::read_dir(&dir).unwrap().next().is_none(),
            "no file must be left"
        );

        sim.particles.vel.y[1] = 0.0;
        sim.particles.omega.z[0] = f64::INFINITY;
        let e = write_vtp(&path, &sim).unwrap_err().to_string();
        assert!(e.contains("spin"), "{e}");
        sim.particles.omega.z[0] = 0.0;
        sim.particles.pos.x[2] = f64::NAN;
        let e = write_vtp(&path, &sim).unwrap_err().to_string();
        assert!(e.contains("Points"), "{e}");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn io_errors_name_the_file() {
        let dir = temp_dir("io");
        let path = dir.join("no_such_folder").join("x.vtp");
        let e = write_vtp(&path, &small_sim()).unwrap_err().to_string();
        assert!(e.contains("x.vtp") && e.contains("no_such_folder"), "{e}");
        let e = PvdIndex::new()
            .write(&dir.join("missing/run.pvd"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("run.pvd"), "{e}");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn pvd_collection() {
        let dir = temp_dir("pvd");
        let mut idx = PvdIndex::new();
        assert!(idx.is_empty());
        idx.push(0.0, "frames/f_0.vtp");
        idx.push(
            1.5e-4,
            dir.join("frames")
                .join("f_1.vtp")
                .to_string_lossy()
                .into_owned(),
        );
        idx.push(3e-4, "a&b.vtp");
        assert_eq!(idx.len(), 3);
        let path = dir.join("run.pvd");
        idx.write(&path).unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        assert!(xml.contains(r#"<VTKFile type="Collection""#));
        assert_eq!(xml.matches("<Collection>").count(), 1);
        assert_eq!(xml.matches("</Collection>").count(), 1);
        let sets: Vec<&str> = xml.lines().filter(|l| l.contains("<DataSet")).collect();
        assert_eq!(sets.len(), 3);
        let files: Vec<&str> = sets.iter().map(|l| attr(l, "file").unwrap()).collect();
        assert_eq!(files, ["frames/f_0.vtp", "frames/f_1.vtp", "a&amp;b.vtp"]);
        let times: Vec<f64> = sets
            .iter()
            .map(|l| attr(l, "timestep").unwrap().parse().unwrap())
            .collect();
        assert_eq!(times, [0.0, 1.5e-4, 3e-4]);
        assert!(sets.iter().all(|l| l.trim_end().ends_with("/>")));

        idx.push(f64::NAN, "bad.vtp");
        let e = idx.write(&path).unwrap_err().to_string();
        assert!(e.contains("run.pvd") && e.contains("bad.vtp"), "{e}");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn vtp_reads_back_as_written_in_both_encodings() {
        let dir = temp_dir("read");
        let mut sim = small_sim();
        sim.set_dt_fraction(0.2).unwrap();
        sim.run(3).unwrap();
        sim.particles
            .set_vel(0, Vec3::new(0.1 + 0.2, 1.0 / 3.0, -5e-324));
        for encoding in [VtkEncoding::Binary, VtkEncoding::Ascii] {
            let path = dir.join("r.vtp");
            write_vtp_with(&path, &sim, encoding).unwrap();
            let snap = read_vtp(&path).unwrap();
            let p = &sim.particles;
            assert_eq!(snap.len(), 3);
            assert_eq!(snap.time_s.to_bits(), sim.time.to_bits());
            assert_eq!(snap.step, Some(3));
            for i in 0..3 {
                let (x, v) = (p.pos.get(i), p.vel.get(i));
                assert_eq!(snap.pos[i], [x.x, x.y, x.z]);
                assert_eq!(snap.velocity.as_ref().unwrap()[i], [v.x, v.y, v.z]);
                assert_eq!(snap.radius[i], p.radius[i]);
            }
            assert_eq!(snap.contacts.as_deref(), Some(&[2, 2, 0][..]));
            assert_eq!(snap.id.as_deref(), Some(&[0, 1, 2][..]));
            assert_eq!(snap.material.as_deref(), Some(&[0, 0, 0][..]));
        }
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn corrupt_vtp_files_give_errors_that_name_the_file_and_the_array() {
        let dir = temp_dir("corrupt");
        let path = dir.join("ok.vtp");
        write_vtp_with(&path, &small_sim(), VtkEncoding::Ascii).unwrap();
        let good = fs::read_to_string(&path).unwrap();
        let bad = dir.join("bad.vtp");
        let cases: [(String, &str); 6] = [
            (String::new(), "no <VTKFile>"),
            (good[..good.len() / 2].to_string(), "not closed"),
            (good.replace("Name=\"radius\"", "Name=\"r\""), "no 'radius'"),
            (good.replacen("4e-3", "nan", 1), "non-finite"),
            (good.replacen("4e-3", "x4", 1), "'x4' is not a number"),
            (
                good.replace("NumberOfPoints=\"3\"", "NumberOfPoints=\"4\""),
                "expected 4 (4 points",
            ),
        ];
        for (text, want) in cases {
            fs::write(&bad, text).unwrap();
            let e = read_vtp(&bad).unwrap_err().to_string();
            assert!(e.contains("bad.vtp") && e.contains(want), "{want}: {e}");
        }
        let e = read_vtp(&dir.join("missing.vtp")).unwrap_err().to_string();
        assert!(e.contains("missing.vtp"), "{e}");
        // A broken binary array.
        write_vtp(&path, &small_sim()).unwrap();
        let good = fs::read_to_string(&path).unwrap();
        let k = good.find("Name=\"radius\"").unwrap();
        let body = k + good[k..].find('>').unwrap() + 10;
        let mut broken = good.clone();
        broken.replace_range(body..body + 1, "*");
        fs::write(&bad, broken).unwrap();
        let e = read_vtp(&bad).unwrap_err().to_string();
        assert!(e.contains("'radius'") && e.contains("base64"), "{e}");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn pvd_reads_back_as_written() {
        let dir = temp_dir("pvdread");
        let mut idx = PvdIndex::new();
        idx.push(0.0, "a.vtp");
        idx.push(0.126, "a&b.vtp");
        let path = dir.join("run.pvd");
        idx.write(&path).unwrap();
        assert_eq!(read_pvd(&path).unwrap(), idx);
        fs::write(&path, "<VTKFile type=\"PolyData\">").unwrap();
        let e = read_pvd(&path).unwrap_err().to_string();
        assert!(e.contains("run.pvd") && e.contains("Collection"), "{e}");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn walls_read_back_as_written() {
        let dir = temp_dir("wallsread");
        let mut sim = small_sim();
        sim.walls
            .add(Wall::new("x-", Vec3::new(-0.01, 0.0, 0.0), Vec3::X).unwrap());
        for encoding in [VtkEncoding::Binary, VtkEncoding::Ascii] {
            let path = dir.join("w.vtp");
            write_walls_vtp_with(&path, &sim, encoding).unwrap();
            let walls = read_walls_vtp(&path).unwrap();
            let polys = wall_polygons(&sim);
            assert_eq!(walls.len(), polys.len());
            for (w, (k, poly)) in walls.iter().zip(&polys) {
                let n = sim.walls.walls[*k].normal;
                assert_eq!(w.normal, [n.x, n.y, n.z]);
                let corners: Vec<[f64; 3]> = poly.iter().map(|q| [q.x, q.y, q.z]).collect();
                assert_eq!(w.corners, corners);
            }
        }
        fs::write(dir.join("bad.vtp"), "<VTKFile type=\"PolyData\">").unwrap();
        let e = read_walls_vtp(&dir.join("bad.vtp"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bad.vtp") && e.contains("no 'Points'"), "{e}");
        let _ = fs::remove_dir_all(&dir);
    }
}
