//! Versions of the binary layout that sample and checkpoint files hold (postcard, which is not
//! self-describing: a field added to a saved type changes the layout).
//!
//! A field added after version 1 is marked `#[serde(default, with = "crate::format::since_v2")]`:
//! it is always written, and read only from files of version 2 or later; a version-1 file gives
//! it its default (the behaviour such a file was written with). The file readers say which
//! version they decode with [`reading`]. Human-readable formats (TOML, JSON) always carry the
//! field.

use std::cell::Cell;

/// The layout version this program writes.
pub const CURRENT: u32 = 5;

thread_local! {
    static READING: Cell<u32> = const { Cell::new(CURRENT) };
}

/// Runs `f` (a decode) with the layout of version `version`, then restores the current one.
pub fn reading<R>(version: u32, f: impl FnOnce() -> R) -> R {
    crate::scoped::with(&READING, version, f)
}

/// The version being decoded on this thread ([`CURRENT`] outside [`reading`]).
pub fn read_version() -> u32 {
    READING.with(|r| r.get())
}

/// A serde adapter module `$name` for a field added in layout version `$v`: the field is
/// always written, and read only from files of version `$v` or later (or human-readable ones);
/// an older binary file gives its default.
macro_rules! since_version {
    ($(#[$doc:meta])* $name:ident, $v:literal) => {
        $(#[$doc])*
        pub mod $name {
            use serde::{Deserialize, Deserializer, Serialize, Serializer};

            /// Writes the field (every file written now has it).
            pub fn serialize<S: Serializer, T: Serialize>(
                v: &T,
                s: S,
            ) -> Result<S::Ok, S::Error> {
                v.serialize(s)
            }

            /// Reads the field, or gives its default for a binary file of an older version.
            pub fn deserialize<'de, D, T>(d: D) -> Result<T, D::Error>
            where
                D: Deserializer<'de>,
                T: Deserialize<'de> + Default,
            {
                if d.is_human_readable() || super::read_version() >= $v {
                    T::deserialize(d)
                } else {
                    Ok(T::default())
                }
            }
        }
    };
}

since_version!(
    /// Serde adapter for a field added in layout version 2 (see the module's comment).
    since_v2,
    2
);
since_version!(
    /// Serde adapter for a field added in layout version 3 (the materials by name, size
    /// distributions and pair overrides).
    since_v3,
    3
);
since_version!(
    /// Serde adapter for a field added in layout version 4 (the packing files' ids, the
    /// imported types' materials and the preparation's local damping).
    since_v4,
    4
);
since_version!(
    /// Serde adapter for a field added in layout version 5 (the preparation's gravity ramp).
    since_v5,
    5
);

#[cfg(test)]
mod tests {
    use super::*;
    use serde::{Deserialize, Serialize};

    #[derive(Serialize, Deserialize, Debug, PartialEq)]
    struct V1 {
        a: u32,
        b: Vec<f64>,
    }

    #[derive(Serialize, Deserialize, Debug, PartialEq)]
    struct V2 {
        a: u32,
        #[serde(default, with = "since_v2")]
        added: Option<f64>,
        b: Vec<f64>,
        #[serde(default, with = "since_v2")]
        last: u8,
    }

    #[test]
    fn a_version_one_layout_reads_with_defaults_and_version_two_round_trips() {
        let old = postcard::to_stdvec(&V1 {
            a: 7,
            b: vec![1.5, -2.0],
        })
        .unwrap();
        let v: V2 = reading(1, || postcard::from_bytes(&old)).unwrap();
        assert_eq!(
            v,
            V2 {
                a: 7,
                added: None,
                b: vec![1.5, -2.0],
                last: 0
            }
        );
        assert_eq!(read_version(), CURRENT);
        let new = V2 {
            a: 1,
            added: Some(0.25),
            b: vec![3.0],
            last: 9,
        };
        let bytes = postcard::to_stdvec(&new).unwrap();
        assert_eq!(postcard::from_bytes::<V2>(&bytes).unwrap(), new);
        // Read as version 1, a version-2 layout is not what it seems: the reader must say.
        assert!(reading(1, || postcard::from_bytes::<V2>(&bytes)) != Ok(new));
    }
}
