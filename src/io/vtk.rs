//! VTK output that ParaView (and VisIt) open: one XML PolyData file (`.vtp`) per snapshot and
//! a `.pvd` collection that strings the snapshots into a time series.
//!
//! The files are ASCII (simple and robust; ParaView reads them as is). Every file is written to a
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
/// - `id` (Int32, the sphere's stable id).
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
        writeln!(
            w,
            r#"    <Piece NumberOfPoints="{n}" NumberOfVerts="{n}" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="0">"#
        )?;

        writeln!(
            w,
            r#"      <PointData Scalars="radius" Vectors="velocity">"#
        )?;
        open_array(w, "Float64", "radius", 1)?;
        for r in p.radius.iter() {
            writeln!(w, "{r:e}")?;
        }
        close_array(w)?;
        write_vec3_array(w, "velocity", &p.vel.to_vec())?;
        write_vec3_array(w, "spin", &p.omega.to_vec())?;
        open_array(w, "Int32", "contacts", 1)?;
        for i in 0..n {
            writeln!(
                w,
                "{}",
                count(&pl.contacts_pp, i) + count(&pl.contacts_pw, i)
            )?;
        }
        close_array(w)?;
        open_array(w, "Int32", "wall_contacts", 1)?;
        for i in 0..n {
            writeln!(w, "{}", count(&pl.contacts_pw, i))?;
        }
        close_array(w)?;
        open_array(w, "Int32", "id", 1)?;
        for id in &p.id {
            writeln!(w, "{id}")?;
        }
        close_array(w)?;
        writeln!(w, "      </PointData>")?;

        writeln!(w, "      <Points>")?;
        write_vec3_array(w, "Points", &p.pos.to_vec())?;
        writeln!(w, "      </Points>")?;

        writeln!(w, "      <Verts>")?;
        open_array(w, "Int64", "connectivity", 1)?;
        for i in 0..n {
            writeln!(w, "{i}")?;
        }
        close_array(w)?;
        open_array(w, "Int64", "offsets", 1)?;
        for i in 1..=n {
            writeln!(w, "{i}")?;
        }
        close_array(w)?;
        writeln!(w, "      </Verts>")?;

        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </PolyData>")?;
        writeln!(w, "</VTKFile>")?;
        Ok(())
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
            "array '{array}' has a non-finite value ({:?}) at sphere slot {i} (id {})",
            v[i], ids[i]
        )),
    }
}

fn open_array(w: &mut dyn Write, ty: &str, name: &str, components: usize) -> io::Result<()> {
    writeln!(
        w,
        r#"        <DataArray type="{ty}" Name="{name}" NumberOfComponents="{components}" format="ascii">"#
    )
}

fn close_array(w: &mut dyn Write) -> io::Result<()> {
    writeln!(w, "        </DataArray>")
}

fn write_vec3_array(w: &mut dyn Write, name: &str, v: &[Vec3]) -> io::Result<()> {
    open_array(w, "Float64", name, 3)?;
    for a in v {
        writeln!(w, "{:e} {:e} {:e}", a.x, a.y, a.z)?;
    }
    close_array(w)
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
            let values = after[close_tag + 1..body_end]
                .split_whitespace()
                .map(str::to_string)
                .collect();
            out.push((tag, values));
            rest = &after[body_end + "</DataArray>".len()..];
        }
        out
    }

    fn check_vtp(xml: &str, n: usize) -> Vec<(String, Vec<String>)> {
        assert!(xml.starts_with("<?xml"));
        assert!(xml.contains(r#"<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian""#));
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
        let dir = temp_dir("vtp");
        let mut sim = small_sim();
        let path = dir.join("frame_0.vtp");
        write_vtp(&path, &sim).unwrap();
        let xml = fs::read_to_string(&path).unwrap();
        let arrays = check_vtp(&xml, 3);
        for name in [
            "radius",
            "velocity",
            "spin",
            "contacts",
            "wall_contacts",
            "id",
            "Points",
        ] {
            array(&arrays, name);
        }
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
        write_vtp(&path, &sim).unwrap();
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
}
