//! Sample files: a prepared sample (spheres, walls, contacts with their tangential history,
//! the scenario it came from and its preparation figures), so that one preparation serves many
//! drops.
//!
//! Layout: the magic line `GRAINFALL-SAMPLE\n`, the format version (u32 LE), the payload
//! length (u64 LE), an FNV-1a 64 checksum of the payload (u64 LE), then the payload (postcard).
//! Files are written to a temporary name, flushed and renamed, so a crash never leaves a
//! half-written sample under the real name.

use crate::error::{Error, Result};
use crate::io::scenario::Scenario;
use crate::protocol::prepare::PreparationReport;
use crate::sim::Simulation;
use serde::{Deserialize, Serialize};
use std::path::Path;

const MAGIC: &[u8] = b"GRAINFALL-SAMPLE\n";
/// Version of the sample file format this program writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// A prepared sample.
#[derive(Serialize, Deserialize)]
pub struct Sample {
    /// Version of grainfall that wrote it.
    pub program_version: String,
    /// The scenario it was prepared from.
    pub scenario: Scenario,
    /// The preparation's figures.
    pub preparation: PreparationReport,
    /// The state.
    pub sim: Simulation,
}

/// FNV-1a 64-bit hash.
pub fn fnv1a(data: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in data {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Writes `bytes` to `path` atomically (see [`crate::io::write_atomically`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::io::write_atomically(path, |w| std::io::Write::write_all(w, bytes))
}

impl Sample {
    /// Encodes the sample with its header.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let payload = postcard::to_stdvec(self)
            .map_err(|e| Error::Other(format!("cannot encode sample: {e}")))?;
        let mut out = Vec::with_capacity(payload.len() + 64);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&fnv1a(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        Ok(out)
    }

    /// Decodes a sample; `name` is used in error messages.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Sample> {
        let err = |m: String| Error::Other(format!("{name}: {m}"));
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(err("not a grainfall sample file (bad magic)".into()));
        }
        let head = MAGIC.len() + 4 + 8 + 8;
        if bytes.len() < head {
            return Err(err(format!(
                "truncated: {} bytes, the header alone is {head}",
                bytes.len()
            )));
        }
        let u32_at = |k: usize| u32::from_le_bytes(bytes[k..k + 4].try_into().expect("4 bytes"));
        let u64_at = |k: usize| u64::from_le_bytes(bytes[k..k + 8].try_into().expect("8 bytes"));
        let version = u32_at(MAGIC.len());
        if version != FORMAT_VERSION {
            return Err(err(format!(
                "sample format version {version}; this grainfall ({}) reads version {FORMAT_VERSION}",
                env!("CARGO_PKG_VERSION")
            )));
        }
        let len = u64_at(MAGIC.len() + 4);
        let sum = u64_at(MAGIC.len() + 12);
        let payload = &bytes[head..];
        if payload.len() as u64 != len {
            return Err(err(format!(
                "truncated or padded: payload is {} bytes, the header says {len}",
                payload.len()
            )));
        }
        if fnv1a(payload) != sum {
            return Err(err("corrupt: checksum mismatch".into()));
        }
        let s: Sample =
            postcard::from_bytes(payload).map_err(|e| err(format!("cannot decode: {e}")))?;
        Ok(s)
    }

    /// Writes the sample to `path` atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        write_atomic(path, &self.to_bytes()?)
    }

    /// Reads a sample file.
    pub fn load(path: &Path) -> Result<Sample> {
        let bytes = std::fs::read(path)
            .map_err(|e| Error::Other(format!("{}: cannot read: {e}", path.display())))?;
        Sample::from_bytes(&bytes, &path.display().to_string())
    }
}
