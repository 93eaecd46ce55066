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

/// First bytes of a sample file.
pub const MAGIC: &[u8] = b"GRAINFALL-SAMPLE\n";
/// Version of the sample file format this program writes; it reads this one and every
/// earlier one (see [`crate::format`]).
pub const FORMAT_VERSION: u32 = crate::format::CURRENT;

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

/// Frames `payload` as `magic`, `version` (u32 LE), length (u64 LE), FNV-1a 64 checksum
/// (u64 LE), payload: the layout of sample and checkpoint files.
pub(crate) fn encode_framed(magic: &[u8], version: u32, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + magic.len() + 20);
    out.extend_from_slice(magic);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// The other kinds of framed file, for a message that says what was given instead.
const KNOWN_MAGICS: [(&[u8], &str); 2] = [
    (MAGIC, "a grainfall sample file"),
    (crate::io::checkpoint::MAGIC, "a grainfall checkpoint"),
];

/// Checks the frame of `bytes` (see [`encode_framed`]) and returns the payload and its format
/// version, one of `versions`. `what` names the kind of file ("sample", "checkpoint") and
/// `name` the file, in errors.
pub(crate) fn decode_framed<'a>(
    bytes: &'a [u8],
    magic: &[u8],
    versions: std::ops::RangeInclusive<u32>,
    what: &str,
    name: &str,
) -> Result<(&'a [u8], u32)> {
    let err = |m: String| Error::Other(format!("{name}: {m}"));
    if bytes.len() < magic.len() || &bytes[..magic.len()] != magic {
        if bytes.is_empty() {
            return Err(err(format!("empty file, not a grainfall {what}")));
        }
        if magic.starts_with(bytes) {
            return Err(err(format!(
                "truncated: {} bytes, the header alone is {}",
                bytes.len(),
                magic.len() + 20
            )));
        }
        for (m, kind) in KNOWN_MAGICS {
            if bytes.starts_with(m) {
                return Err(err(format!("this is {kind}, not a grainfall {what}")));
            }
        }
        return Err(err(format!("not a grainfall {what} (bad magic)")));
    }
    let head = magic.len() + 4 + 8 + 8;
    if bytes.len() < head {
        return Err(err(format!(
            "truncated: {} bytes, the header alone is {head}",
            bytes.len()
        )));
    }
    let u32_at =
        |k: usize| u32::from_le_bytes([bytes[k], bytes[k + 1], bytes[k + 2], bytes[k + 3]]);
    let u64_at = |k: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&bytes[k..k + 8]);
        u64::from_le_bytes(b)
    };
    let found = u32_at(magic.len());
    if !versions.contains(&found) {
        let reads = if versions.start() == versions.end() {
            format!("version {}", versions.end())
        } else {
            format!("versions {} to {}", versions.start(), versions.end())
        };
        return Err(err(format!(
            "{what} format version {found}; this grainfall ({}) reads {reads}",
            env!("CARGO_PKG_VERSION")
        )));
    }
    let len = u64_at(magic.len() + 4);
    let sum = u64_at(magic.len() + 12);
    let payload = &bytes[head..];
    if (payload.len() as u64) < len {
        return Err(err(format!(
            "truncated: payload is {} bytes, the header says {len}",
            payload.len()
        )));
    }
    if payload.len() as u64 != len {
        return Err(err(format!(
            "padded: payload is {} bytes, the header says {len}",
            payload.len()
        )));
    }
    if fnv1a(payload) != sum {
        return Err(err("corrupt: checksum mismatch".into()));
    }
    Ok((payload, found))
}

impl Sample {
    /// Encodes the sample with its header.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let payload = postcard::to_stdvec(self)
            .map_err(|e| Error::Other(format!("cannot encode sample: {e}")))?;
        Ok(encode_framed(MAGIC, FORMAT_VERSION, &payload))
    }

    /// Decodes a sample; `name` is used in error messages. The state is checked for
    /// consistency and the scenario validated, so a sample that decodes can be run.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Sample> {
        let err = |m: String| Error::Other(format!("{name}: {m}"));
        let (payload, version) = decode_framed(bytes, MAGIC, 1..=FORMAT_VERSION, "sample", name)?;
        crate::format::reading(version, || Sample::from_payload(payload))
            .map_err(|e| err(e.to_string()))
    }

    /// Decodes the payload of a sample file (no frame) and checks it; public for fuzzing the
    /// decoder past the checksum.
    pub fn from_payload(payload: &[u8]) -> Result<Sample> {
        let mut s: Sample = postcard::from_bytes(payload)
            .map_err(|e| Error::Other(format!("cannot decode: {e}")))?;
        s.scenario
            .set_defaults_before(crate::format::read_version());
        s.sim.validate_state()?;
        s.scenario
            .validate_stored()
            .map_err(|e| Error::Other(format!("its scenario: {e}")))?;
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
