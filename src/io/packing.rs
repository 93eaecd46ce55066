//! Packings in and out: sphere lists from other codes (CSV, LAMMPS data and dump files) made
//! into sample files, and samples written back as CSV or LAMMPS data files.
//!
//! - CSV: a header naming the columns `id,x,y,z,radius` and optionally `type` (an integer),
//!   `material` (a name) and `vx,vy,vz` (any order), SI units (m, m/s); `#` starts a comment
//!   line. Written as `id,x,y,z,radius,material,type,vx,vy,vz` with 17 significant digits, so
//!   a CSV read and written again is bit-identical.
//! - LAMMPS data files of `atom_style sphere` (`id type diameter density x y z [ix iy iz]` in
//!   the `Atoms` section, `id vx vy vz wx wy wz` in `Velocities`), in `units si`.
//! - LAMMPS `dump custom` files with `id`, `x y z` (or `xu yu zu`, or scaled `xs ys zs`),
//!   `radius` or `diameter`, optionally `type` and `vx vy vz`; the last frame is read.
//!
//! A sample keeps each sphere's id from the file ([`crate::ParticleSet::file_ids`]); its
//! permanent identities 0..N-1 follow the order of those ids. A file's types become materials
//! by [`MaterialChoice::ByType`]; exports write type k for the sample's k-th material
//! (1-based). Every reader error names the file, the line and, for a bad value, the column.

use crate::contact::ContactModel;
use crate::error::{Error, Result};
use crate::io::sample::Sample;
use crate::io::scenario::Scenario;
use crate::io::table::{self, TableError};
use crate::material::Material;
use crate::math::Vec3;
use crate::observe::measure_height;
use crate::protocol::prepare::PreparationReport;
use crate::sim::Simulation;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// Largest overlap accepted between two spheres, or a sphere and a container wall, as a
/// fraction of the smaller radius: beyond it the file is not a packing at rest (Hertz forces
/// at such overlaps would blow the spheres apart).
pub const MAX_IMPORT_OVERLAP: f64 = 0.1;

/// A file format of sphere packings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PackingFormat {
    /// `id,x,y,z,radius[,vx,vy,vz]` with a header, m.
    Csv,
    /// LAMMPS data file, `atom_style sphere`.
    LammpsData,
    /// LAMMPS `dump custom` file (read only).
    LammpsDump,
}

impl std::str::FromStr for PackingFormat {
    type Err = Error;
    fn from_str(s: &str) -> Result<PackingFormat> {
        match s {
            "csv" => Ok(PackingFormat::Csv),
            "lammps-data" => Ok(PackingFormat::LammpsData),
            "lammps-dump" => Ok(PackingFormat::LammpsDump),
            _ => Err(Error::param("format", s, "csv, lammps-data or lammps-dump")),
        }
    }
}

/// One sphere of a packing file.
#[derive(Clone, Debug, PartialEq)]
pub struct PackedSphere {
    /// Id in the file.
    pub id: i64,
    /// Type in the file (LAMMPS' atom type, a CSV `type` column), if it gives one.
    pub kind: Option<i64>,
    /// Material name in the file (a CSV `material` column), if it gives one.
    pub material: Option<String>,
    /// Line of the file the sphere is on (0 for a packing not read from a file).
    pub line: usize,
    /// Centre, m.
    pub pos: Vec3,
    /// Radius, m.
    pub radius: f64,
    /// Velocity, m/s (zero when the file has none).
    pub vel: Vec3,
    /// Angular velocity, rad/s (zero when the file has none).
    pub omega: Vec3,
}

/// A packing read from a file: spheres sorted by id, and the box the file gives (LAMMPS).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Packing {
    /// The spheres, in id order.
    pub spheres: Vec<PackedSphere>,
    /// The file's box (lo, hi), m, if it has one.
    pub bounds: Option<(Vec3, Vec3)>,
    /// Column (1-based) of the type on a sphere's line, where the file has types.
    pub type_column: Option<usize>,
    /// Column (1-based) of the material name on a sphere's line, where the file has them.
    pub material_column: Option<usize>,
}

/// What an imported packing's spheres are made of (`grainfall import --material`).
#[derive(Clone, Debug, PartialEq)]
pub enum MaterialChoice {
    /// Every sphere of one material: a preset (`aluminium`, `steel`) or a material of the
    /// scenario's `[[materials]]`.
    One(String),
    /// By the file's type: (type, material name), each type once, sorted by type.
    ByType(Vec<(i64, String)>),
}

impl std::str::FromStr for MaterialChoice {
    type Err = Error;
    /// `NAME`, or `TYPE=NAME,...` (e.g. `1=glass,2=steel`).
    fn from_str(s: &str) -> Result<MaterialChoice> {
        let s = s.trim();
        if !s.contains('=') {
            if s.is_empty() {
                return Err(Error::param(
                    "material",
                    "''",
                    "a material's name, or TYPE=NAME,... (e.g. 1=glass,2=steel)",
                ));
            }
            return Ok(MaterialChoice::One(s.to_string()));
        }
        let mut map: Vec<(i64, String)> = Vec::new();
        for item in s.split(',') {
            let bad = |why: &str| {
                Error::Other(format!(
                    "--material {s}: '{}' {why} (allowed: TYPE=NAME,..., TYPE an integer, e.g. 1=glass,2=steel)",
                    item.trim()
                ))
            };
            let (t, name) = item
                .split_once('=')
                .ok_or_else(|| bad("is not TYPE=NAME"))?;
            let t: i64 = t.trim().parse().map_err(|_| bad("has no integer type"))?;
            let name = name.trim();
            if name.is_empty() {
                return Err(bad("has no material name"));
            }
            if map.iter().any(|(k, _)| *k == t) {
                return Err(bad("maps a type given before"));
            }
            map.push((t, name.to_string()));
        }
        map.sort_by_key(|(t, _)| *t);
        Ok(MaterialChoice::ByType(map))
    }
}

fn at(name: &str, line: usize, msg: impl std::fmt::Display) -> Error {
    Error::Other(format!("{name}: line {line}: {msg}"))
}

fn number(name: &str, line: usize, col: usize, what: &str, s: &str) -> Result<f64> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(at(
            name,
            line,
            format!(
                "column {col} ({what}): '{}' is not a finite number",
                s.trim()
            ),
        )),
    }
}

fn integer(name: &str, line: usize, col: usize, what: &str, s: &str) -> Result<i64> {
    s.trim().parse::<i64>().map_err(|_| {
        at(
            name,
            line,
            format!("column {col} ({what}): '{}' is not an integer", s.trim()),
        )
    })
}

/// Sorts by id and checks ids are unique and radii positive.
fn finish(
    name: &str,
    mut spheres: Vec<(usize, PackedSphere)>,
    bounds: Option<(Vec3, Vec3)>,
    type_column: Option<usize>,
    material_column: Option<usize>,
) -> Result<Packing> {
    if spheres.is_empty() {
        return Err(Error::Other(format!("{name}: no spheres in the file")));
    }
    spheres.sort_by_key(|(_, s)| s.id);
    for w in spheres.windows(2) {
        if w[0].1.id == w[1].1.id {
            return Err(at(
                name,
                w[1].0,
                format!(
                    "sphere id {} appears twice (also on line {})",
                    w[1].1.id, w[0].0
                ),
            ));
        }
    }
    for (line, s) in &spheres {
        if s.radius <= 0.0 {
            return Err(at(
                name,
                *line,
                format!("sphere {}: radius {} m (allowed: > 0)", s.id, s.radius),
            ));
        }
    }
    Ok(Packing {
        spheres: spheres
            .into_iter()
            .map(|(line, s)| PackedSphere { line, ..s })
            .collect(),
        bounds,
        type_column,
        material_column,
    })
}

/// Splits off a `#` comment.
fn strip(line: &str) -> &str {
    line.split('#').next().unwrap_or("").trim()
}

/// A row of a CSV packing: `id,x,y,z,radius` and, where the file has them, `material`,
/// `type` and `vx,vy,vz` (m, m/s). Numbers are written with 17 significant digits
/// (`{:.16e}`), which read back to the same bits; reading, every number must be finite.
#[derive(Serialize, Deserialize)]
struct CsvSphere {
    #[serde(deserialize_with = "csv_integer")]
    id: i64,
    #[serde(with = "csv_g17")]
    x: f64,
    #[serde(with = "csv_g17")]
    y: f64,
    #[serde(with = "csv_g17")]
    z: f64,
    #[serde(with = "csv_g17")]
    radius: f64,
    #[serde(default)]
    material: Option<String>,
    #[serde(rename = "type", default, deserialize_with = "csv_integer_opt")]
    kind: Option<i64>,
    #[serde(default, with = "csv_g17_opt")]
    vx: Option<f64>,
    #[serde(default, with = "csv_g17_opt")]
    vy: Option<f64>,
    #[serde(default, with = "csv_g17_opt")]
    vz: Option<f64>,
}

fn csv_integer<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<i64, D::Error> {
    let s = String::deserialize(d)?;
    s.parse::<i64>()
        .map_err(|_| serde::de::Error::custom(format!("'{s}' is not an integer")))
}

fn csv_integer_opt<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<i64>, D::Error> {
    csv_integer(d).map(Some)
}

mod csv_g17 {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&super::g17(*x))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        let s = String::deserialize(d)?;
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(serde::de::Error::custom(format!(
                "'{s}' is not a finite number"
            ))),
        }
    }
}

mod csv_g17_opt {
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(x: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match x {
            Some(v) => super::csv_g17::serialize(v, s),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        super::csv_g17::deserialize(d).map(Some)
    }
}

/// Reads a CSV packing; `name` is used in error messages.
pub fn read_csv(text: &str, name: &str) -> Result<Packing> {
    let in_file = |e: TableError| match e {
        TableError::Empty => Error::Other(format!(
            "{name}: empty file (expected a header id,x,y,z,radius)"
        )),
        TableError::FieldCount { line, got, want } => {
            at(name, line, format!("{got} fields, the header has {want}"))
        }
        TableError::Field {
            line,
            column,
            name: col,
            message,
        } => at(name, line, format!("column {column} ({col}): {message}")),
        TableError::MissingColumn { name: col, header } => Error::Other(format!(
            "{name}: the header has no column '{col}' ({header})"
        )),
        TableError::Other {
            line: Some(line),
            message,
        } => at(name, line, message),
        TableError::Other {
            line: None,
            message,
        } => Error::Other(format!("{name}: {message}")),
    };
    let raw = table::records(text).map_err(in_file)?;
    let hline = raw.header_line;
    let has = |c: &str| raw.header.iter().any(|h| h == c);
    for c in ["id", "x", "y", "z", "radius"] {
        if !has(c) {
            return Err(at(
                name,
                hline,
                format!("the header has no column '{c}' (expected id,x,y,z,radius[,material][,type][,vx,vy,vz])"),
            ));
        }
    }
    let v = ["vx", "vy", "vz"].map(has);
    if v.iter().any(|&b| b) && !v.iter().all(|&b| b) {
        return Err(at(
            name,
            hline,
            "give all three of vx, vy, vz or none of them",
        ));
    }
    let column = |c: &str| raw.header.iter().position(|h| h == c).map(|k| k + 1);
    let (type_column, material_column) = (column("type"), column("material"));
    let rows = raw.deserialize::<CsvSphere>().map_err(in_file)?.rows;
    let spheres = rows
        .into_iter()
        .map(|(ln, s)| {
            let vel = match (s.vx, s.vy, s.vz) {
                (Some(x), Some(y), Some(z)) => Vec3::new(x, y, z),
                _ => Vec3::ZERO,
            };
            (
                ln,
                PackedSphere {
                    id: s.id,
                    kind: s.kind,
                    material: s.material,
                    line: ln,
                    pos: Vec3::new(s.x, s.y, s.z),
                    radius: s.radius,
                    vel,
                    omega: Vec3::ZERO,
                },
            )
        })
        .collect();
    finish(name, spheres, None, type_column, material_column)
}

/// Reads a LAMMPS data file of `atom_style sphere` (units si).
pub fn read_lammps_data(text: &str, name: &str) -> Result<Packing> {
    let lines: Vec<(usize, &str)> = text.lines().enumerate().map(|(k, l)| (k + 1, l)).collect();
    // The first line is a title, always skipped.
    let mut k = 1;
    let mut n_atoms: Option<usize> = None;
    let mut n_types: usize = 0;
    let mut lo = [f64::NAN; 3];
    let mut hi = [f64::NAN; 3];
    let mut atoms: HashMap<i64, (usize, PackedSphere)> = HashMap::new();
    let mut have_atoms = false;
    let mut vels: Vec<(usize, i64, Vec3, Vec3)> = Vec::new();
    while k < lines.len() {
        let (ln, raw) = lines[k];
        let l = strip(raw);
        k += 1;
        if l.is_empty() {
            continue;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        // header keywords
        if f.len() == 2 && f[1] == "atoms" {
            n_atoms = Some(integer(name, ln, 1, "atoms", f[0])?.max(0) as usize);
            continue;
        }
        if f.len() == 3 && f[1] == "atom" && f[2] == "types" {
            n_types = integer(name, ln, 1, "atom types", f[0])?.max(0) as usize;
            continue;
        }
        if f.len() == 4 && f[3].len() == 3 && f[2].len() == 3 && f[2].ends_with("lo") {
            let d = match f[2] {
                "xlo" => 0,
                "ylo" => 1,
                "zlo" => 2,
                _ => return Err(at(name, ln, format!("unknown box line '{l}'"))),
            };
            lo[d] = number(name, ln, 1, f[2], f[0])?;
            hi[d] = number(name, ln, 2, f[3], f[1])?;
            continue;
        }
        if f.len() == 6 && f[3] == "xy" {
            return Err(at(
                name,
                ln,
                "a triclinic box (xy xz yz): only orthogonal boxes can become a container",
            ));
        }
        if f.len() >= 2
            && f.last().is_some_and(|w| {
                w.ends_with("bonds")
                    || w.ends_with("angles")
                    || w.ends_with("dihedrals")
                    || w.ends_with("impropers")
                    || *w == "types"
            })
        {
            continue; // other counts of the header (bond types, ...): spheres have none
        }
        // sections
        let section = f[0];
        let count = match section {
            "Atoms" => {
                if let Some(style) = raw.split('#').nth(1).map(str::trim) {
                    if !style.is_empty() && style != "sphere" {
                        return Err(at(
                            name,
                            ln,
                            format!("Atoms section of style '{style}' (allowed: sphere)"),
                        ));
                    }
                }
                n_atoms.ok_or_else(|| at(name, ln, "Atoms section before the 'N atoms' line"))?
            }
            "Velocities" => n_atoms
                .ok_or_else(|| at(name, ln, "Velocities section before the 'N atoms' line"))?,
            "Masses" => n_types,
            _ => {
                return Err(at(
                    name,
                    ln,
                    format!(
                        "unknown or unsupported line '{l}' (expected a header line, or the sections Atoms, Velocities, Masses)"
                    ),
                ))
            }
        };
        let mut read = 0;
        while read < count {
            let Some(&(ln, raw)) = lines.get(k) else {
                return Err(Error::Other(format!(
                    "{name}: the {section} section ends after {read} of {count} lines"
                )));
            };
            k += 1;
            let l = strip(raw);
            if l.is_empty() {
                continue;
            }
            read += 1;
            let f: Vec<&str> = l.split_whitespace().collect();
            match section {
                "Atoms" => {
                    if f.len() != 7 && f.len() != 10 {
                        return Err(at(
                            name,
                            ln,
                            format!(
                                "{} fields (atom_style sphere: id type diameter density x y z [ix iy iz])",
                                f.len()
                            ),
                        ));
                    }
                    let id = integer(name, ln, 1, "id", f[0])?;
                    let kind = integer(name, ln, 2, "type", f[1])?;
                    let d = number(name, ln, 3, "diameter", f[2])?;
                    let _rho = number(name, ln, 4, "density", f[3])?;
                    let pos = Vec3::new(
                        number(name, ln, 5, "x", f[4])?,
                        number(name, ln, 6, "y", f[5])?,
                        number(name, ln, 7, "z", f[6])?,
                    );
                    let s = PackedSphere {
                        id,
                        kind: Some(kind),
                        material: None,
                        line: ln,
                        pos,
                        radius: 0.5 * d,
                        vel: Vec3::ZERO,
                        omega: Vec3::ZERO,
                    };
                    if let Some((first, _)) = atoms.insert(id, (ln, s)) {
                        return Err(at(
                            name,
                            ln,
                            format!("sphere id {id} appears twice (also on line {first})"),
                        ));
                    }
                }
                "Velocities" => {
                    if f.len() != 7 {
                        return Err(at(
                            name,
                            ln,
                            format!(
                                "{} fields (atom_style sphere: id vx vy vz wx wy wz)",
                                f.len()
                            ),
                        ));
                    }
                    let g = |c: usize, w: &str| number(name, ln, c + 1, w, f[c]);
                    vels.push((
                        ln,
                        integer(name, ln, 1, "id", f[0])?,
                        Vec3::new(g(1, "vx")?, g(2, "vy")?, g(3, "vz")?),
                        Vec3::new(g(4, "wx")?, g(5, "wy")?, g(6, "wz")?),
                    ));
                }
                _ => {} // Masses: per-type masses, unused (atom_style sphere sets them per atom)
            }
        }
        if section == "Atoms" {
            have_atoms = true;
        }
    }
    if !have_atoms {
        return Err(Error::Other(format!("{name}: no Atoms section")));
    }
    for (ln, id, v, w) in vels {
        let Some((_, s)) = atoms.get_mut(&id) else {
            return Err(at(
                name,
                ln,
                format!("velocity of sphere {id}, which is not in Atoms"),
            ));
        };
        s.vel = v;
        s.omega = w;
    }
    let bounds = if lo.iter().chain(hi.iter()).all(|v| v.is_finite()) {
        Some((
            Vec3::new(lo[0], lo[1], lo[2]),
            Vec3::new(hi[0], hi[1], hi[2]),
        ))
    } else {
        None
    };
    finish(name, atoms.into_values().collect(), bounds, Some(2), None)
}

/// Reads the last frame of a LAMMPS `dump custom` file (units si).
pub fn read_lammps_dump(text: &str, name: &str) -> Result<Packing> {
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l.trim()))
        .collect();
    // Find the last frame's "ITEM: TIMESTEP".
    let start = lines
        .iter()
        .rposition(|(_, l)| l.starts_with("ITEM: TIMESTEP"))
        .ok_or_else(|| {
            Error::Other(format!(
                "{name}: no 'ITEM: TIMESTEP' line: not a LAMMPS dump file"
            ))
        })?;
    let mut k = start + 1;
    let mut n: Option<usize> = None;
    let mut bounds: Option<(Vec3, Vec3)> = None;
    let next = |k: &mut usize, what: &str| -> Result<(usize, &str)> {
        let r = lines
            .get(*k)
            .copied()
            .ok_or_else(|| Error::Other(format!("{name}: the file ends before {what}")))?;
        *k += 1;
        Ok(r)
    };
    while k < lines.len() {
        let (ln, l) = next(&mut k, "the atoms")?;
        if l.starts_with("ITEM: NUMBER OF ATOMS") {
            let (ln2, v) = next(&mut k, "the number of atoms")?;
            n = Some(integer(name, ln2, 1, "number of atoms", v)?.max(0) as usize);
        } else if l.starts_with("ITEM: BOX BOUNDS") {
            if l.contains("xy") {
                return Err(at(
                    name,
                    ln,
                    "a triclinic box: only orthogonal boxes can become a container",
                ));
            }
            let mut lo = [0.0; 3];
            let mut hi = [0.0; 3];
            for d in 0..3 {
                let (ln2, v) = next(&mut k, "the box bounds")?;
                let f: Vec<&str> = v.split_whitespace().collect();
                if f.len() < 2 {
                    return Err(at(name, ln2, "expected 'lo hi'"));
                }
                lo[d] = number(name, ln2, 1, "lo", f[0])?;
                hi[d] = number(name, ln2, 2, "hi", f[1])?;
            }
            bounds = Some((
                Vec3::new(lo[0], lo[1], lo[2]),
                Vec3::new(hi[0], hi[1], hi[2]),
            ));
        } else if let Some(cols) = l.strip_prefix("ITEM: ATOMS") {
            let cols: Vec<&str> = cols.split_whitespace().collect();
            let find = |c: &str| cols.iter().position(|h| *h == c);
            let n = n.ok_or_else(|| at(name, ln, "ITEM: ATOMS before ITEM: NUMBER OF ATOMS"))?;
            let id_col = find("id").ok_or_else(|| at(name, ln, "no 'id' column"))?;
            let type_col = find("type");
            let (pos_cols, scaled) =
                if let (Some(a), Some(b), Some(c)) = (find("x"), find("y"), find("z")) {
                    ([a, b, c], false)
                } else if let (Some(a), Some(b), Some(c)) = (find("xu"), find("yu"), find("zu")) {
                    ([a, b, c], false)
                } else if let (Some(a), Some(b), Some(c)) = (find("xs"), find("ys"), find("zs")) {
                    ([a, b, c], true)
                } else {
                    return Err(at(
                        name,
                        ln,
                        "no position columns (x y z, xu yu zu or xs ys zs)",
                    ));
                };
            if scaled && bounds.is_none() {
                return Err(at(name, ln, "scaled positions without ITEM: BOX BOUNDS"));
            }
            let (r_col, r_factor) = match (find("radius"), find("diameter")) {
                (Some(c), _) => (c, 1.0),
                (None, Some(c)) => (c, 0.5),
                _ => return Err(at(name, ln, "no 'radius' or 'diameter' column")),
            };
            let v_cols = match (find("vx"), find("vy"), find("vz")) {
                (Some(a), Some(b), Some(c)) => Some([a, b, c]),
                _ => None,
            };
            let w_cols = match (find("omegax"), find("omegay"), find("omegaz")) {
                (Some(a), Some(b), Some(c)) => Some([a, b, c]),
                _ => None,
            };
            let mut spheres = Vec::with_capacity(n);
            for _ in 0..n {
                let (ln, l) = next(&mut k, "all atoms are listed")?;
                let f: Vec<&str> = l.split_whitespace().collect();
                if f.len() != cols.len() {
                    return Err(at(
                        name,
                        ln,
                        format!("{} fields, ITEM: ATOMS names {}", f.len(), cols.len()),
                    ));
                }
                let num = |c: usize| number(name, ln, c + 1, cols[c], f[c]);
                let mut pos = Vec3::new(num(pos_cols[0])?, num(pos_cols[1])?, num(pos_cols[2])?);
                if scaled {
                    let (lo, hi) = bounds.expect("checked");
                    pos = Vec3::new(
                        lo.x + pos.x * (hi.x - lo.x),
                        lo.y + pos.y * (hi.y - lo.y),
                        lo.z + pos.z * (hi.z - lo.z),
                    );
                }
                let vec = |c: Option<[usize; 3]>| -> Result<Vec3> {
                    Ok(match c {
                        Some([a, b, c]) => Vec3::new(num(a)?, num(b)?, num(c)?),
                        None => Vec3::ZERO,
                    })
                };
                spheres.push((
                    ln,
                    PackedSphere {
                        id: integer(name, ln, id_col + 1, "id", f[id_col])?,
                        kind: match type_col {
                            Some(c) => Some(integer(name, ln, c + 1, "type", f[c])?),
                            None => None,
                        },
                        material: None,
                        line: ln,
                        pos,
                        radius: r_factor * num(r_col)?,
                        vel: vec(v_cols)?,
                        omega: vec(w_cols)?,
                    },
                ));
            }
            return finish(name, spheres, bounds, type_col.map(|c| c + 1), None);
        }
    }
    Err(Error::Other(format!(
        "{name}: the last frame has no ITEM: ATOMS section"
    )))
}

/// Reads a packing file of format `format`.
pub fn read_packing(path: &Path, format: PackingFormat) -> Result<Packing> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::Other(format!("{name}: cannot read: {e}")))?;
    match format {
        PackingFormat::Csv => read_csv(&text, &name),
        PackingFormat::LammpsData => read_lammps_data(&text, &name),
        PackingFormat::LammpsDump => read_lammps_dump(&text, &name),
    }
}

/// The spheres of `sim` in the order of their permanent identities, as a packing: each with
/// its packing-file id, its type (the 1-based index of its material) and material name, its
/// velocity and spin.
pub fn packing_of(sim: &Simulation) -> Packing {
    let p = &sim.particles;
    let mut spheres: Vec<Option<PackedSphere>> = vec![None; p.len()];
    for s in 0..p.len() {
        let m = p.material[s] as usize;
        spheres[p.id[s] as usize] = Some(PackedSphere {
            id: p.file_id(s),
            kind: Some(m as i64 + 1),
            material: sim.materials.get(m).map(|x| x.name.clone()),
            line: 0,
            pos: p.pos(s),
            radius: p.radius[s],
            vel: p.vel(s),
            omega: p.omega(s),
        });
    }
    Packing {
        // validate_state makes the identities a permutation of 0..N
        spheres: spheres.into_iter().flatten().collect(),
        ..Default::default()
    }
}

/// 17 significant digits: enough for every f64 to read back to the same bits.
fn g17(v: f64) -> String {
    format!("{v:.16e}")
}

/// The CSV text of a packing: `id,x,y,z,radius,material,type,vx,vy,vz`, m and m/s, 17
/// significant digits (a sphere without a material or type has an empty field there).
pub fn write_csv(p: &Packing) -> String {
    let rows: Vec<CsvSphere> = p
        .spheres
        .iter()
        .map(|s| CsvSphere {
            id: s.id,
            x: s.pos.x,
            y: s.pos.y,
            z: s.pos.z,
            radius: s.radius,
            material: s.material.clone(),
            kind: s.kind,
            vx: Some(s.vel.x),
            vy: Some(s.vel.y),
            vz: Some(s.vel.z),
        })
        .collect();
    table::to_string(&rows)
}

/// What is added to every id of `p` in a LAMMPS data file: LAMMPS atom ids start at 1, so a
/// packing with an id below 1 (a CSV numbered from 0) is shifted to start there; 0 otherwise.
pub fn lammps_id_shift(p: &Packing) -> i64 {
    let min = p.spheres.iter().map(|s| s.id).min().unwrap_or(1);
    if min < 1 {
        1 - min
    } else {
        0
    }
}

/// The LAMMPS data file (`atom_style sphere`, units si) of a packing in the box `lo..hi` (m):
/// a sphere of type k (1 without a type) has the density of `materials[k - 1]` (kg/m^3), and
/// a comment line after the title names each type's material. Ids are written plus
/// [`lammps_id_shift`].
pub fn write_lammps_data(
    p: &Packing,
    lo: Vec3,
    hi: Vec3,
    materials: &[Material],
    title: &str,
) -> String {
    let shift = lammps_id_shift(p);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "LAMMPS data file: {title} (grainfall, atom_style sphere, units si)\n"
    );
    let max_kind = p.spheres.iter().filter_map(|s| s.kind).max().unwrap_or(1);
    let types = (materials.len() as i64).max(max_kind).max(1);
    let names: Vec<String> = (1..=types)
        .map(|k| {
            let name = materials
                .get(k as usize - 1)
                .map_or("?", |m| m.name.as_str());
            format!("{k} {name}")
        })
        .collect();
    let _ = writeln!(
        out,
        "# atom types (grainfall materials): {}",
        names.join(", ")
    );
    if shift != 0 {
        let _ = writeln!(
            out,
            "# ids are grainfall's plus {shift} (LAMMPS atom ids start at 1)"
        );
    }
    let _ = writeln!(out, "\n{} atoms", p.spheres.len());
    let _ = writeln!(out, "{types} atom types\n");
    for (a, b, n) in [(lo.x, hi.x, "x"), (lo.y, hi.y, "y"), (lo.z, hi.z, "z")] {
        let _ = writeln!(out, "{} {} {n}lo {n}hi", g17(a), g17(b));
    }
    let _ = writeln!(out, "\nAtoms # sphere\n");
    for s in &p.spheres {
        let kind = s.kind.unwrap_or(1);
        let density = usize::try_from(kind - 1)
            .ok()
            .and_then(|k| materials.get(k))
            .or(materials.first())
            .map_or(0.0, |m| m.density);
        let _ = writeln!(
            out,
            "{} {kind} {} {} {} {} {}",
            s.id + shift,
            g17(2.0 * s.radius),
            g17(density),
            g17(s.pos.x),
            g17(s.pos.y),
            g17(s.pos.z)
        );
    }
    let _ = writeln!(out, "\nVelocities\n");
    for s in &p.spheres {
        let _ = writeln!(
            out,
            "{} {} {} {} {} {} {}",
            s.id + shift,
            g17(s.vel.x),
            g17(s.vel.y),
            g17(s.vel.z),
            g17(s.omega.x),
            g17(s.omega.y),
            g17(s.omega.z)
        );
    }
    out
}

/// The text of `sample`'s spheres as a packing file of `format` (CSV or LAMMPS data, in the
/// sample's container), and the shift added to its ids ([`lammps_id_shift`]).
pub fn export_text(sample: &Sample, format: PackingFormat) -> Result<(String, i64)> {
    let packing = packing_of(&sample.sim);
    match format {
        PackingFormat::Csv => Ok((write_csv(&packing), 0)),
        PackingFormat::LammpsData => {
            let c = &sample.scenario.container;
            let hi = Vec3::new(c.width_mm, c.depth_mm, c.height_mm) * 1e-3;
            let text = write_lammps_data(
                &packing,
                Vec3::ZERO,
                hi,
                &sample.sim.materials,
                &sample.scenario.name,
            );
            Ok((text, lammps_id_shift(&packing)))
        }
        PackingFormat::LammpsDump => Err(Error::param(
            "format",
            "lammps-dump",
            "csv or lammps-data (a dump is read only)",
        )),
    }
}

/// Checks that every sphere lies in the prism `lo..hi` (crossing a wall by at most
/// [`MAX_IMPORT_OVERLAP`] of its radius) and no two overlap by more than that fraction of the
/// smaller radius. The error lists (up to ten of) the offending ids.
pub fn check_packing(p: &Packing, lo: Vec3, hi: Vec3, name: &str) -> Result<()> {
    let tol = MAX_IMPORT_OVERLAP;
    let mut outside = Vec::new();
    for s in &p.spheres {
        let r = s.radius;
        let m = (1.0 - tol) * r;
        if s.pos.x - m < lo.x
            || s.pos.y - m < lo.y
            || s.pos.z - m < lo.z
            || s.pos.x + m > hi.x
            || s.pos.y + m > hi.y
            || s.pos.z + m > hi.z
        {
            outside.push(s.id);
        }
    }
    let list = |v: &[i64]| {
        let mut s: Vec<String> = v.iter().take(10).map(|i| i.to_string()).collect();
        if v.len() > 10 {
            s.push(format!("... ({} in all)", v.len()));
        }
        s.join(", ")
    };
    if !outside.is_empty() {
        return Err(Error::Other(format!(
            "{name}: {} sphere(s) outside the container [{}, {}] x [{}, {}] x [{}, {}] m (by more than {tol} of their radius): ids {}",
            outside.len(),
            lo.x,
            hi.x,
            lo.y,
            hi.y,
            lo.z,
            hi.z,
            list(&outside)
        )));
    }
    // Overlaps, with a cell grid of twice the largest radius.
    let r_max = p.spheres.iter().map(|s| s.radius).fold(0.0, f64::max);
    let cell = 2.0 * r_max;
    let key = |v: Vec3| {
        (
            ((v.x - lo.x) / cell).floor() as i64,
            ((v.y - lo.y) / cell).floor() as i64,
            ((v.z - lo.z) / cell).floor() as i64,
        )
    };
    let mut grid: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
    for (k, s) in p.spheres.iter().enumerate() {
        grid.entry(key(s.pos)).or_default().push(k);
    }
    let mut pairs = Vec::new();
    for (a, s) in p.spheres.iter().enumerate() {
        let (cx, cy, cz) = key(s.pos);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let Some(cellv) = grid.get(&(cx + dx, cy + dy, cz + dz)) else {
                        continue;
                    };
                    for &b in cellv {
                        if b <= a {
                            continue;
                        }
                        let t = &p.spheres[b];
                        let overlap = s.radius + t.radius - (s.pos - t.pos).norm();
                        if overlap > tol * s.radius.min(t.radius) {
                            pairs.push((
                                s.id.min(t.id),
                                s.id.max(t.id),
                                overlap / s.radius.min(t.radius),
                            ));
                        }
                    }
                }
            }
        }
    }
    if !pairs.is_empty() {
        pairs.sort_by_key(|a| (a.0, a.1));
        let shown: Vec<String> = pairs
            .iter()
            .take(10)
            .map(|(i, j, o)| format!("{i} and {j} ({o:.3} R)"))
            .collect();
        return Err(Error::Other(format!(
            "{name}: {} pair(s) of spheres overlap by more than {tol} of the smaller radius: {}{}",
            pairs.len(),
            shown.join(", "),
            if pairs.len() > 10 { ", ..." } else { "" }
        )));
    }
    Ok(())
}

/// How an imported packing becomes a sample.
#[derive(Clone, Debug, Default)]
pub struct ImportSettings {
    /// The scenario the sample's physics (material, gravity, damping, dt, drop settings) comes
    /// from; its particle and container sections are replaced by the packing's.
    pub scenario: Scenario,
    /// Container size W, D, H (m) of the prism [0, W] x [0, D] x [0, H]; None: the file's box
    /// (LAMMPS) or the spheres' bounding box, with the spheres moved so that its lower corner
    /// is the origin.
    pub container: Option<Vec3>,
    /// What the sample is called in messages (the file name).
    pub source: String,
    /// The spheres' materials (None: the scenario's spheres' material for every sphere).
    pub materials: Option<MaterialChoice>,
    /// What the scenario is called in messages (its file), where it has a name.
    pub scenario_source: Option<String>,
}

/// Applies `choice` to the import's scenario `sc` and returns, for `ByType`, each sphere's
/// material name (in the packing's order). `One` sets the material of every sphere; `ByType`
/// writes the mapped names into `particles.types`, type order.
fn choose_materials(
    sc: &mut Scenario,
    p: &Packing,
    settings: &ImportSettings,
) -> Result<Option<Vec<String>>> {
    let name = &settings.source;
    let Some(choice) = &settings.materials else {
        return Ok(None);
    };
    let mut known: Vec<String> = sc.materials.iter().map(|e| e.name.clone()).collect();
    for preset in ["aluminium", "steel"] {
        if !known.iter().any(|k| k == preset) {
            known.push(preset.into());
        }
    }
    let unknown = |m: &str, given: &str| {
        let of = match &settings.scenario_source {
            Some(f) => format!("the scenario {f}'s [[materials]] or a preset"),
            None => "a preset or the scenario's [[materials]]".into(),
        };
        Error::Other(format!(
            "--material {given}: unknown material '{m}', not {of} (allowed: {})",
            known.join(", ")
        ))
    };
    match choice {
        MaterialChoice::One(m) => {
            if !known.contains(m) {
                return Err(unknown(m, m));
            }
            if sc.materials.is_empty() && sc.particles.material.is_none() {
                sc.material.base = m.clone();
            } else {
                sc.particles.material = Some(m.clone());
            }
            Ok(None)
        }
        MaterialChoice::ByType(map) => {
            let given = map
                .iter()
                .map(|(t, m)| format!("{t}={m}"))
                .collect::<Vec<_>>()
                .join(",");
            for (_, m) in map {
                if !known.contains(m) {
                    return Err(unknown(m, &given));
                }
            }
            let Some(tc) = p.type_column else {
                return Err(Error::Other(format!(
                    "{name}: the file has no types, which --material {given} maps (allowed: a CSV column 'type', a LAMMPS data file's atom type, a dump's column 'type'; or --material NAME for every sphere)"
                )));
            };
            let types = map
                .iter()
                .map(|(t, _)| t.to_string())
                .collect::<Vec<_>>()
                .join(", ");
            let mut out = Vec::with_capacity(p.spheres.len());
            for s in &p.spheres {
                let t = s
                    .kind
                    .ok_or_else(|| at(name, s.line, format!("column {tc} (type): no type")))?;
                let Some((_, m)) = map.iter().find(|(k, _)| *k == t) else {
                    return Err(at(
                        name,
                        s.line,
                        format!(
                            "column {tc} (type): type {t} has no material in --material {given} (allowed types: {types})"
                        ),
                    ));
                };
                if let (Some(f), Some(mc)) = (&s.material, p.material_column) {
                    if f != m {
                        return Err(at(
                            name,
                            s.line,
                            format!(
                                "column {mc} (material): '{f}', but --material {given} makes type {t} {m}"
                            ),
                        ));
                    }
                }
                out.push(m.clone());
            }
            let mut names: Vec<String> = Vec::new();
            for (_, m) in map {
                if !names.contains(m) {
                    names.push(m.clone());
                }
            }
            sc.particles.material = None;
            sc.particles.types = names;
            Ok(Some(out))
        }
    }
}

/// A sample of the packing `p`: its spheres in the prism, gravity on, the scenario's drop
/// physics, no contact history (the first step builds it). Returns the sample and the shift
/// applied to the positions (m).
pub fn sample_from_packing(p: &Packing, settings: &ImportSettings) -> Result<(Sample, Vec3)> {
    let name = &settings.source;
    let (lo, hi) = match settings.container {
        Some(c) => {
            if !(c.is_finite() && c.x > 0.0 && c.y > 0.0 && c.z > 0.0) {
                return Err(Error::param(
                    "container-mm",
                    format!("{},{},{}", c.x * 1e3, c.y * 1e3, c.z * 1e3),
                    "three sizes > 0 mm",
                ));
            }
            (Vec3::ZERO, c)
        }
        None => match p.bounds {
            Some(b) => b,
            None => {
                let mut lo = Vec3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
                let mut hi = -lo;
                for s in &p.spheres {
                    let r = Vec3::new(s.radius, s.radius, s.radius);
                    lo = lo.min(s.pos - r);
                    hi = hi.max(s.pos + r);
                }
                (lo, hi)
            }
        },
    };
    if !(hi.x > lo.x && hi.y > lo.y && hi.z > lo.z) {
        return Err(Error::Other(format!(
            "{name}: the box is empty ({lo} m .. {hi} m)"
        )));
    }
    check_packing(p, lo, hi, name)?;
    let shift = -lo;
    let size = hi - lo;
    let n = p.spheres.len();
    let (r_min, r_max) = p.spheres.iter().fold((f64::INFINITY, 0.0f64), |(a, b), s| {
        (a.min(s.radius), b.max(s.radius))
    });
    // Spheres of one size keep that radius exactly: a floating-point sum of n equal radii
    // over n is off by some ulps (300 spheres of 4 mm give 4.000000000000003 mm), and the
    // height rule's column count, round(W / 2r), flips where W / 2r is a half-integer (the
    // quick sample's 60 mm prism is 7.5 diameters wide), so the imported sample measured h_f
    // on other columns than the prepared one.
    let r_mean = if r_min == r_max {
        r_min
    } else {
        p.spheres.iter().map(|s| s.radius).sum::<f64>() / n as f64
    };

    let mut sc = settings.scenario.clone();
    sc.container.width_mm = size.x * 1e3;
    sc.container.depth_mm = size.y * 1e3;
    sc.container.height_mm = size.z * 1e3;
    sc.particles.count = n;
    sc.particles.radius_mm = r_mean * 1e3;
    // The spread and the initial radius only drive random placement, which an imported
    // packing skips; they are set so that the scenario's placement checks pass.
    sc.particles.radius_spread =
        (((r_max - r_min) / (2.0 * r_mean)).max((r_max - r_mean) / r_mean)).min(0.49);
    let volume = size.x * size.y * size.z;
    let r_fit = (0.3 * volume / (n as f64 * 4.0 / 3.0 * std::f64::consts::PI)).cbrt()
        / (1.0 + sc.particles.radius_spread);
    sc.particles.initial_radius_mm = (r_fit * 1e3).min(sc.particles.radius_mm);
    // The packing gives the sizes: a distribution of the scenario does not apply (its
    // materials do: the spheres are of `particles.material`, the walls of `container.wall`).
    let p_sc = &mut sc.particles;
    p_sc.distribution = None;
    p_sc.d50_mm = None;
    p_sc.spread = None;
    p_sc.d_min_mm = None;
    p_sc.d_max_mm = None;
    p_sc.sieve.clear();
    p_sc.blend.clear();
    p_sc.initial_radius_fraction = None;
    p_sc.types.clear();
    let by_type = choose_materials(&mut sc, p, settings)?;
    sc.validate()
        .map_err(|e| Error::Other(format!("{name}: the imported sample's scenario: {e}")))?;

    let table = sc.extended_table()?;
    let (mat, more) = match &table {
        Some(t) => (t.materials[0].clone(), t.materials[1..].to_vec()),
        None => (sc.material()?, Vec::new()),
    };
    let model = ContactModel {
        damping: sc.damping(sc.physics.beta)?,
        ..Default::default()
    };
    let mut sim = Simulation::new(model, Vec3::new(0.0, 0.0, -sc.physics.gravity_m_s2));
    let m = sim.add_material(mat)?;
    for x in more {
        sim.add_material(x)?;
    }
    if let Some(t) = &table {
        sim.params.pairs = sc.pair_overrides(t)?;
    }
    sim.walls.add_box(Vec3::ZERO, size)?;
    let wall = match &table {
        Some(t) => t.wall,
        None => sc.wall_material().unwrap_or_default(),
    };
    for w in sim.walls.walls.iter_mut() {
        w.material = wall;
    }
    let names = table.as_ref().map(|t| t.names()).unwrap_or_default();
    for (k, s) in p.spheres.iter().enumerate() {
        let m = match &by_type {
            // particles.types are the table's first materials
            Some(v) => names.iter().position(|n| *n == v[k]).ok_or_else(|| {
                Error::Other(format!("{name}: material {} is not in the sample", v[k]))
            })? as u16,
            None => m,
        };
        let slot = sim
            .add_sphere(s.pos + shift, s.radius, m)
            .map_err(|e| Error::Other(format!("{name}: sphere {}: {e}", s.id)))?;
        sim.particles.set_vel(slot, s.vel);
        sim.particles.set_omega(slot, s.omega);
    }
    // Before the first force evaluation, whose neighbour build may reorder the slots.
    sim.particles
        .set_file_ids(p.spheres.iter().map(|s| s.id).collect())?;
    sim.params.skin = sc.physics.skin_fraction * r_mean;
    crate::protocol::setup::set_dt(&mut sim, &sc.run_settings())?;
    sim.set_threads(crate::protocol::setup::auto_threads(sc.physics.threads, n))?;
    sim.refresh_forces()?;
    let hr = measure_height(&sim, [0.0, size.x, 0.0, size.y], 0.0, 2.0 * r_mean);
    let weight: f64 = sim.particles.mass.iter().sum::<f64>() * sc.physics.gravity_m_s2;
    let preparation = PreparationReport {
        packing_fraction: hr.packing_fraction,
        height_mm: hr.h_f * 1e3,
        weight_stress_kpa: weight / (size.x * size.y) * 1e-3,
        floor_stress_kpa: sim
            .walls
            .by_name("floor")
            .and_then(|w| w.normal_stress())
            .unwrap_or(0.0)
            * 1e-3,
        prism_height_phase1_mm: size.z * 1e3,
        ..Default::default()
    };
    let sample = Sample {
        program_version: format!("grainfall {} (import of {name})", env!("CARGO_PKG_VERSION")),
        scenario: sc,
        preparation,
        sim,
    };
    Ok((sample, shift))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_csv() -> String {
        // A 2 x 2 x 2 lattice of 4 mm spheres touching (no overlap), with awkward digits.
        let mut s = String::from("id,x,y,z,radius,material,type,vx,vy,vz\n");
        let mut id = 0;
        for k in 0..2 {
            for j in 0..2 {
                for i in 0..2 {
                    let r = 0.004_f64;
                    let x = r + 2.0 * r * i as f64 + 1e-7 / 3.0;
                    let y = r + 2.0 * r * j as f64 + 0.1f64.powi(9) * 7.0;
                    let z = r + 2.0 * r * k as f64 + std::f64::consts::PI * 1e-9;
                    let v = [x, y, z, r].map(g17).join(",");
                    let w = [0.1 / 7.0, 0.0, -1e-3].map(g17).join(",");
                    let _ = writeln!(s, "{id},{v},aluminium,1,{w}");
                    id += 1;
                }
            }
        }
        s
    }

    #[test]
    fn csv_round_trip_is_bit_exact() {
        let text = sample_csv();
        let p = read_csv(&text, "t.csv").unwrap();
        assert_eq!(p.spheres.len(), 8);
        let again = write_csv(&p);
        assert_eq!(again, text, "written text differs");
        let q = read_csv(&again, "t.csv").unwrap();
        for (a, b) in p.spheres.iter().zip(&q.spheres) {
            for (u, v) in [
                (a.pos.x, b.pos.x),
                (a.pos.y, b.pos.y),
                (a.pos.z, b.pos.z),
                (a.radius, b.radius),
                (a.vel.x, b.vel.x),
            ] {
                assert_eq!(u.to_bits(), v.to_bits());
            }
        }
        // 17 significant digits survive any value, not just these: check awkward ones.
        for v in [
            0.1 + 0.2,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            6.02214076e23,
            -2.2250738585072014e-308,
        ] {
            assert_eq!(g17(v).parse::<f64>().unwrap().to_bits(), v.to_bits());
        }
    }

    #[test]
    fn csv_through_a_sample_is_bit_exact() {
        let p = read_csv(&sample_csv(), "t.csv").unwrap();
        let settings = ImportSettings {
            scenario: Scenario::default(),
            container: Some(Vec3::new(0.016, 0.016, 0.02)),
            source: "t.csv".into(),
            ..Default::default()
        };
        let (sample, shift) = sample_from_packing(&p, &settings).unwrap();
        assert_eq!(shift, Vec3::ZERO);
        let back = packing_of(&sample.sim);
        assert_eq!(write_csv(&back), sample_csv());
        // bounding-box default: the lower corner moves to the origin
        let settings = ImportSettings {
            container: None,
            ..settings
        };
        let (sample, shift) = sample_from_packing(&p, &settings).unwrap();
        assert!((shift.x + 1e-7 / 3.0).abs() < 1e-18);
        assert!((sample.scenario.container.width_mm - 16.0).abs() < 1e-9);
    }

    #[test]
    fn equal_spheres_keep_their_radius_and_the_height_rule_its_columns() {
        // 300 spheres of 4 mm on a 7 x 7 lattice 8.1 mm apart, layer over layer, in a 60 x 60
        // mm prism (7.5 diameters: the column count round(W / 2r) is at a tie). The sum of
        // 300 radii over 300 is 4.000000000000003 mm, which gave 7 columns instead of 8.
        let r = 0.004;
        let mut text = String::from("id,x,y,z,radius\n");
        for k in 0..300 {
            let (i, j, l) = (k % 7, (k / 7) % 7, k / 49);
            let c = |n: usize| g17(r + 0.0081 * n as f64);
            let _ = writeln!(text, "{k},{},{},{},{}", c(i), c(j), c(l), g17(r));
        }
        let p = read_csv(&text, "eq.csv").unwrap();
        let sum: f64 = p.spheres.iter().map(|s| s.radius).sum();
        assert_ne!(
            sum / 300.0,
            r,
            "the naive mean must show the rounding this guards against"
        );
        let settings = ImportSettings {
            scenario: Scenario::default(),
            container: Some(Vec3::new(0.06, 0.06, 0.06)),
            source: "eq.csv".into(),
            ..Default::default()
        };
        let (sample, _) = sample_from_packing(&p, &settings).unwrap();
        assert_eq!(sample.scenario.particles.radius_mm, 4.0);
        let d = 2.0 * sample.scenario.particles.radius_mm * 1e-3;
        let w = sample.scenario.container.width_mm * 1e-3;
        assert_eq!((w / d).round(), 8.0);
    }

    #[test]
    fn lammps_data_round_trip() {
        let p = read_csv(&sample_csv(), "t.csv").unwrap();
        let al = Material::by_name("aluminium").unwrap();
        let text = write_lammps_data(&p, Vec3::ZERO, Vec3::new(0.016, 0.016, 0.02), &[al], "t");
        assert!(text.contains("# atom types (grainfall materials): 1 aluminium\n"));
        assert!(text.contains("# ids are grainfall's plus 1"));
        let q = read_lammps_data(&text, "t.data").unwrap();
        assert_eq!(q.bounds, Some((Vec3::ZERO, Vec3::new(0.016, 0.016, 0.02))));
        assert_eq!(q.spheres.len(), 8);
        for (a, b) in p.spheres.iter().zip(&q.spheres) {
            assert_eq!(a.pos, b.pos);
            // the diameter is written: r -> 2r -> r is exact in binary
            assert_eq!(a.radius.to_bits(), b.radius.to_bits());
            assert_eq!(a.vel, b.vel);
            // the file's ids start at 0, LAMMPS' at 1
            assert_eq!(b.id, a.id + 1);
            assert_eq!(b.kind, Some(1));
        }
    }

    #[test]
    fn material_choices_parse_and_refuse_bad_maps() {
        let one: MaterialChoice = "glass".parse().unwrap();
        assert_eq!(one, MaterialChoice::One("glass".into()));
        let map: MaterialChoice = " 2=steel, 1 = glass".parse().unwrap();
        assert_eq!(
            map,
            MaterialChoice::ByType(vec![(1, "glass".into()), (2, "steel".into())])
        );
        for (bad, why) in [
            ("1=glass,x=steel", "'x=steel' has no integer type"),
            ("1=glass,2=", "'2=' has no material name"),
            ("1=glass,1=steel", "'1=steel' maps a type given before"),
            ("1=glass,steel", "'steel' is not TYPE=NAME"),
        ] {
            let e = bad.parse::<MaterialChoice>().unwrap_err().to_string();
            assert!(e.contains(why) && e.contains("1=glass,2=steel"), "{e}");
        }
    }

    #[test]
    fn lammps_dump_last_frame_with_diameter_and_scaled_positions() {
        let frame = |t: u32, z: f64| {
            format!(
                "ITEM: TIMESTEP\n{t}\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n0 0.02\n0 0.02\n0 0.04\nITEM: ATOMS id type xs ys zs diameter vx vy vz\n2 1 0.5 0.5 {z} 0.008 0 0 -0.1\n1 1 0.25 0.25 0.1 0.008 0 0 0\n"
            )
        };
        let text = frame(0, 0.9) + &frame(100, 0.5);
        let p = read_lammps_dump(&text, "t.dump").unwrap();
        assert_eq!(p.spheres.len(), 2);
        assert_eq!(p.spheres[0].id, 1);
        assert_eq!(p.spheres[1].pos, Vec3::new(0.01, 0.01, 0.02));
        assert_eq!(p.spheres[1].radius, 0.004);
        assert_eq!(p.spheres[1].vel, Vec3::new(0.0, 0.0, -0.1));
    }

    #[test]
    fn bad_files_name_line_and_column() {
        let e = read_csv("id,x,y,z,radius\n0,1,2,3,0.1\n1,1,zz,3,0.1\n", "b.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("b.csv: line 3: column 3 (y): 'zz'"), "{e}");
        let e = read_csv("id,x,y,radius\n", "b.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1") && e.contains("no column 'z'"), "{e}");
        let e = read_csv("id,x,y,z,radius\n0,1,2,3\n", "b.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2: 4 fields, the header has 5"), "{e}");
        let e = read_csv("id,x,y,z,radius\n0,1,2,3,1\n0,5,2,3,1\n", "b.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 3: sphere id 0 appears twice (also on line 2)"),
            "{e}"
        );
        let e = read_csv("id,x,y,z,radius\n0,1,2,3,-1\n", "b.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2: sphere 0: radius -1"), "{e}");
        let e = read_csv("id,x,y,z,radius\n0,1,2,3,inf\n", "b.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("column 5 (radius)"), "{e}");
        let data = "title\n\n2 atoms\n1 atom types\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # sphere\n\n1 1 0.1 2700 0.5 0.5 0.5\n2 1 0.1 2700 0.5 0.5\n";
        let e = read_lammps_data(data, "b.data").unwrap_err().to_string();
        assert!(e.contains("b.data: line 12: 6 fields"), "{e}");
        let data = "title\n\n1 atoms\n\nAtoms # atomic\n\n1 1 0.5 0.5 0.5\n";
        let e = read_lammps_data(data, "b.data").unwrap_err().to_string();
        assert!(e.contains("line 5") && e.contains("style 'atomic'"), "{e}");
        let data = "title\n\n2 atoms\n\nAtoms\n\n1 1 0.1 2700 0.5 0.5 0.5\n";
        let e = read_lammps_data(data, "b.data").unwrap_err().to_string();
        assert!(e.contains("ends after 1 of 2"), "{e}");
        let e = read_lammps_dump(
            "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: ATOMS id x y z\n1 0 0 0\n",
            "b.dump",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("line 5") && e.contains("no 'radius' or 'diameter'"),
            "{e}"
        );
        assert!(read_lammps_dump("hello", "b.dump")
            .unwrap_err()
            .to_string()
            .contains("not a LAMMPS dump"));
    }

    #[test]
    fn spheres_outside_or_overlapping_are_refused_by_id() {
        let mk = |id, x: f64, r| PackedSphere {
            id,
            kind: None,
            material: None,
            line: 0,
            pos: Vec3::new(x, 0.5, 0.5),
            radius: r,
            vel: Vec3::ZERO,
            omega: Vec3::ZERO,
        };
        let (lo, hi) = (Vec3::ZERO, Vec3::new(1.0, 1.0, 1.0));
        // 0.09 R into the wall and 0.09 R overlap: accepted
        let ok = Packing {
            spheres: vec![mk(3, 0.091, 0.1), mk(4, 0.282, 0.1)],
            ..Default::default()
        };
        check_packing(&ok, lo, hi, "ok").unwrap();
        let out = Packing {
            spheres: vec![mk(3, 0.089, 0.1), mk(4, 0.5, 0.1), mk(9, 0.95, 0.1)],
            ..Default::default()
        };
        let e = check_packing(&out, lo, hi, "f").unwrap_err().to_string();
        assert!(
            e.contains("2 sphere(s) outside") && e.contains("ids 3, 9"),
            "{e}"
        );
        let ov = Packing {
            spheres: vec![mk(3, 0.3, 0.1), mk(7, 0.5, 0.1), mk(8, 0.688, 0.1)],
            ..Default::default()
        };
        let e = check_packing(&ov, lo, hi, "f").unwrap_err().to_string();
        assert!(
            e.contains("1 pair(s)") && e.contains("7 and 8 (0.120 R)"),
            "{e}"
        );
    }
}
