//! Input and output at the edges: scenario files, sample files, CSV, VTK, plots, pictures.

pub mod checkpoint;
pub mod lock;
pub mod materials;
pub mod monitors;
pub mod packing;
#[cfg(feature = "plots")]
pub mod plot;
#[cfg(feature = "plots")]
pub mod render;
pub mod results;
pub mod sample;
pub mod scenario;
pub mod sweep;
pub mod table;
pub mod vtk;

use crate::error::{Error, Result};
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes a file atomically: `body` writes into a buffered temporary file in the same folder as
/// `path`, which is flushed, synced and renamed over `path`. On any failure the temporary file
/// is removed and the error names `path` and the cause.
pub fn write_atomically(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<()> {
    let fail = |what: &str, e: io::Error| {
        Error::Other(format!("cannot write {}: {what}: {e}", path.display()))
    };
    let tmp = temp_path_for(path)
        .ok_or_else(|| Error::Other(format!("cannot write {}: not a file path", path.display())))?;
    let file = File::create(&tmp).map_err(|e| fail("cannot create a temporary file there", e))?;
    let mut w = BufWriter::new(file);
    let written = body(&mut w)
        .and_then(|()| w.flush())
        .and_then(|()| w.get_ref().sync_all());
    drop(w);
    if let Err(e) = written {
        let _ = fs::remove_file(&tmp);
        return Err(fail("write failed", e));
    }
    if let Err(e) = fs::rename(&tmp, path) {
        let _ = fs::remove_file(&tmp);
        return Err(fail("cannot move the temporary file into place", e));
    }
    Ok(())
}

/// A temporary path next to `path` with the same extension: `.<name>.<pid>-<n>-<ns>.tmp.<ext>`
/// (`ns`: the clock's nanoseconds, so that processes of equal id on two machines writing into
/// one shared folder do not pick the same name).
pub fn temp_path_for(path: &Path) -> Option<PathBuf> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name()?;
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    tmp_name.push(format!(".{}-{k}-{ns}.tmp", std::process::id()));
    if let Some(ext) = path.extension() {
        tmp_name.push(".");
        tmp_name.push(ext);
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    Some(dir.join(tmp_name))
}
