//! CSV tables through the `csv` crate and serde: the one reader and the one writer behind every
//! CSV file grainfall reads or writes (`results.csv`, `summary.csv`, measured heights, packings,
//! `restitution.csv`, the validation tables, the digitised reference curves, and the columns of
//! a run's `series.csv`).
//!
//! A row is a serde struct: its field names are the file's column names, in field order, so a
//! column is added by adding a field. Reading goes by the header's names (columns in any order,
//! extra columns ignored); a line that is blank or starts with `#` (after leading spaces) is
//! skipped, and fields are trimmed. Quoted fields (RFC 4180) are read and, where a text holds a
//! comma, quote or line break, written.
//!
//! Numbers are written as their modules choose (see [`num`] and the packing writer): the csv
//! crate's own `f64` text (ryu's, `225.0`, `1e-7`) is not used, so the files keep the text they
//! have always had.

use serde::de::{self, DeserializeOwned, Deserializer, Visitor};
use serde::{Deserialize, Serialize};
use std::io::{self, Write};

/// A table read from a CSV file: its header, and its rows with the line each starts on.
#[derive(Clone, Debug)]
pub struct Table<T> {
    /// Column names, trimmed, as in the file.
    pub header: Vec<String>,
    /// Line number of the header (1-based; blank and comment lines before it are counted).
    pub header_line: usize,
    /// The rows, each with its line number (1-based).
    pub rows: Vec<(usize, T)>,
}

/// Why a CSV table could not be read. The caller adds the file's name in its own style.
#[derive(Clone, Debug, PartialEq)]
pub enum TableError {
    /// No header line (the text is empty, blank or comments only).
    Empty,
    /// A row whose number of fields differs from the header's.
    FieldCount {
        /// Line of the row.
        line: usize,
        /// Its number of fields.
        got: usize,
        /// The header's.
        want: usize,
    },
    /// A column the row type needs is not in the header.
    MissingColumn {
        /// The column's name.
        name: String,
        /// The header's names, comma-separated.
        header: String,
    },
    /// A field that does not read as its column's type.
    Field {
        /// Line of the row.
        line: usize,
        /// Column number (1-based).
        column: usize,
        /// Column name (from the header).
        name: String,
        /// What is wrong, with the field's text.
        message: String,
    },
    /// Anything else the csv crate reports (e.g. text that is not UTF-8).
    Other {
        /// Line, where known.
        line: Option<usize>,
        /// The csv crate's message.
        message: String,
    },
}

impl TableError {
    /// The message in the `FILE:LINE: COLUMN: what` style (`results.csv`, measured heights).
    pub fn colon_style(&self, source: &str) -> String {
        match self {
            TableError::Empty => format!("{source}: empty file (a header line is needed)"),
            TableError::FieldCount { line, got, want } => {
                format!("{source}:{line}: {got} fields, but the header has {want}")
            }
            TableError::MissingColumn { name, header } => {
                format!("{source}: no column '{name}' in the header ({header})")
            }
            TableError::Field {
                line,
                name,
                message,
                ..
            } => format!("{source}:{line}: {name}: {message}"),
            TableError::Other {
                line: Some(l),
                message,
            } => format!("{source}:{l}: {message}"),
            TableError::Other {
                line: None,
                message,
            } => format!("{source}: {message}"),
        }
    }
}

/// `text` without its blank and comment lines, and the line number in `text` of each line
/// kept (the csv crate would skip blank lines itself, but then number the next record from
/// the end of the last one).
fn content_lines(text: &str) -> (String, Vec<usize>) {
    let mut out = String::with_capacity(text.len());
    let mut lines = Vec::new();
    for (k, l) in text.split_inclusive('\n').enumerate() {
        let t = l.trim();
        if !(t.is_empty() || t.starts_with('#')) {
            out.push_str(l);
            if !l.ends_with('\n') {
                out.push('\n');
            }
            lines.push(k + 1);
        }
    }
    (out, lines)
}

fn other(e: &csv::Error, lines: &[usize]) -> TableError {
    TableError::Other {
        line: e.position().map(|p| line_of(lines, p)),
        message: match e.kind() {
            csv::ErrorKind::Utf8 { err, .. } => format!("not UTF-8 text ({err})"),
            _ => e.to_string(),
        },
    }
}

/// The line in the text of a position in its content lines.
fn line_of(lines: &[usize], p: &csv::Position) -> usize {
    let k = (p.line() as usize).saturating_sub(1);
    lines.get(k).copied().unwrap_or(k + 1)
}

/// The rows of `text` as raw records, every one with as many fields as the header.
pub fn records(text: &str) -> Result<Table<csv::StringRecord>, TableError> {
    let (clean, lines) = content_lines(text);
    let Some(&header_line) = lines.first() else {
        return Err(TableError::Empty);
    };
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(clean.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| other(&e, &lines))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| other(&e, &lines))?;
        let line = rec.position().map_or(0, |p| line_of(&lines, p));
        if rec.len() != header.len() {
            return Err(TableError::FieldCount {
                line,
                got: rec.len(),
                want: header.len(),
            });
        }
        rows.push((line, rec));
    }
    Ok(Table {
        header,
        header_line,
        rows,
    })
}

/// The rows of `text` read as `T` by the header's column names.
pub fn parse<T: DeserializeOwned>(text: &str) -> Result<Table<T>, TableError> {
    records(text)?.deserialize()
}

impl Table<csv::StringRecord> {
    /// The rows read as `T` by the header's column names (for a caller that checks the
    /// header first).
    pub fn deserialize<T: DeserializeOwned>(self) -> Result<Table<T>, TableError> {
        let names = csv::StringRecord::from(self.header.clone());
        let mut rows = Vec::with_capacity(self.rows.len());
        for (line, rec) in &self.rows {
            match rec.deserialize::<T>(Some(&names)) {
                Ok(v) => rows.push((*line, v)),
                Err(e) => return Err(field_error::<T>(&e, *line, rec, &self.header)),
            }
        }
        Ok(Table {
            header: self.header,
            header_line: self.header_line,
            rows,
        })
    }
}

fn field_error<T: DeserializeOwned>(
    e: &csv::Error,
    line: usize,
    rec: &csv::StringRecord,
    header: &[String],
) -> TableError {
    let csv::ErrorKind::Deserialize { err, .. } = e.kind() else {
        return TableError::Other {
            line: Some(line),
            message: e.to_string(),
        };
    };
    // serde's built-in readers (integers, booleans) fail inside the csv crate, which names the
    // field; a row type's own readers (`num`, ...) fail through `de::Error::custom`, which
    // carries no field, but their messages name the field's text.
    let message = match err.kind() {
        csv::DeserializeErrorKind::Message(m) => m.clone(),
        k => format!(
            "'{}': {k}",
            err.field().and_then(|i| rec.get(i as usize)).unwrap_or("")
        ),
    };
    if let Some(name) = message
        .strip_prefix("missing field `")
        .and_then(|m| m.strip_suffix('`'))
    {
        return TableError::MissingColumn {
            name: name.into(),
            header: header.join(","),
        };
    }
    let column = err.field().map(|f| f as usize).or_else(|| {
        // serde reads the fields in the file's order and stops at the first bad one: it is
        // the column whose removal (a name no field has) changes the error.
        let again = |h: &[String]| match rec.deserialize::<T>(Some(&csv::StringRecord::from(h))) {
            Err(e) => Some(e.to_string()),
            Ok(_) => None,
        };
        let first = again(header);
        (0..header.len()).find(|&i| {
            let mut h = header.to_vec();
            h[i] = "\u{0}".into();
            again(&h) != first
        })
    });
    match column {
        Some(i) if i < header.len() => TableError::Field {
            line,
            column: i + 1,
            name: header[i].clone(),
            message,
        },
        _ => TableError::Other {
            line: Some(line),
            message,
        },
    }
}

/// The field names of the struct `T` (its columns), from its `Deserialize` implementation.
pub fn columns<'de, T: Deserialize<'de>>() -> &'static [&'static str] {
    struct Probe<'a>(&'a mut &'static [&'static str]);
    impl<'de> Deserializer<'de> for Probe<'_> {
        type Error = de::value::Error;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
            Err(de::Error::custom("not a struct"))
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Self::Error> {
            *self.0 = fields;
            Err(de::Error::custom("names taken"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
            option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
            ignored_any
        }
    }
    let mut names: &'static [&'static str] = &[];
    let _ = T::deserialize(Probe(&mut names));
    names
}

/// Writes `rows` as CSV into `w`: a header of `T`'s field names (also when there are no rows),
/// then one line per row, `\n`-terminated.
pub fn write<T>(w: &mut dyn Write, rows: &[T]) -> io::Result<()>
where
    T: Serialize + DeserializeOwned,
{
    let mut wtr = csv::WriterBuilder::new().has_headers(false).from_writer(w);
    wtr.write_record(columns::<T>()).map_err(io::Error::other)?;
    for r in rows {
        wtr.serialize(r).map_err(io::Error::other)?;
    }
    wtr.flush()
}

/// [`write()`] into a string.
pub fn to_string<T>(rows: &[T]) -> String
where
    T: Serialize + DeserializeOwned,
{
    let mut out = Vec::new();
    // Writing into memory fails only on a type serde-csv cannot flatten (a nested struct),
    // which the unit tests of each row type rule out.
    write(&mut out, rows).expect("a flat row type");
    String::from_utf8(out).expect("CSV of UTF-8 strings")
}

/// A number as the time series and snapshot tables write it: nine decimals in scientific
/// notation (`1.234567890e-3`), infinities as `inf` and `-inf`, NaN as `NaN`.
pub fn sci9_text(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.9e}")
    } else if x.is_nan() {
        "NaN".into()
    } else if x > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}

/// [`sci9_text`] as a serde field format, for row types that exist only as table lines; reads
/// any text Rust reads as an `f64`.
pub mod sci9 {
    use serde::{Deserializer, Serializer};

    /// Writes [`super::sci9_text`].
    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&super::sci9_text(*x))
    }

    /// Reads any `f64` text.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        super::display::deserialize(d)
    }
}

/// The header line of `T`'s columns (no newline).
pub fn header<'de, T: Deserialize<'de>>() -> String {
    columns::<T>().join(",")
}

/// `row` as one CSV line (no newline) with every field written by `fmt`, for a row type whose
/// fields are all numbers and which is also stored elsewhere in its own form (a checkpoint, a
/// JSON result), so that its fields cannot carry a table format. The csv crate writes each
/// number as the shortest text that reads back to its bits, which is read back here and
/// handed to `fmt`. Fails (naming the column) on a field that is not a number.
pub fn numbers_line<'de, T>(row: &T, fmt: fn(f64) -> String) -> Result<String, String>
where
    T: Serialize + Deserialize<'de>,
{
    let mut wtr = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    wtr.serialize(row).map_err(|e| e.to_string())?;
    let bytes = wtr.into_inner().map_err(|e| e.to_string())?;
    let text = String::from_utf8(bytes).map_err(|e| e.to_string())?;
    let names = columns::<T>();
    let mut out = Vec::with_capacity(names.len());
    for (k, field) in text.trim_end_matches(['\r', '\n']).split(',').enumerate() {
        let x: f64 = field.parse().map_err(|_| {
            format!(
                "column {}: '{field}' is not a number",
                names.get(k).copied().unwrap_or("?")
            )
        })?;
        out.push(fmt(x));
    }
    Ok(out.join(","))
}

/// Numbers as `{}` prints them (the shortest text that reads back to the same bits, without
/// an exponent), NaN and infinities as an empty field; an empty field reads as NaN, any other
/// field must be a finite number.
pub mod num {
    use serde::{Deserializer, Serializer};

    /// Writes `x` (finite: `{x}`; else empty).
    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.collect_str(x)
        } else {
            s.serialize_none()
        }
    }

    /// Reads a finite number, or NaN from an empty field.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(super::opt_num::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// Numbers as `{}` prints them, NaN and infinities included (`NaN`, `inf`), for tables that
/// have always written them so; reading accepts any text Rust reads as an `f64`.
pub mod display {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes `{x}`.
    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(x)
    }

    /// Reads any `f64` text.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        let s = String::deserialize(d)?;
        s.parse::<f64>()
            .map_err(|_| serde::de::Error::custom(format!("'{s}' is not a number")))
    }
}

/// As [`num`], but an empty field is an error ("empty").
pub mod required_num {
    use serde::{Deserializer, Serializer};

    /// Writes `x` as [`super::num`] does.
    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        super::num::serialize(x, s)
    }

    /// Reads a finite number; an empty field is an error.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        super::opt_num::deserialize(d)?.ok_or_else(|| serde::de::Error::custom("empty"))
    }
}

/// A number that may be missing: `None` is an empty field.
pub mod opt_num {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes `Some(x)` as [`super::num`] does, `None` as an empty field.
    pub fn serialize<S: Serializer>(x: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        super::num::serialize(&x.unwrap_or(f64::NAN), s)
    }

    /// Reads a finite number, or None from an empty field.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
        let s = String::deserialize(d)?;
        if s.is_empty() {
            return Ok(None);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(serde::de::Error::custom(format!("'{s}' is not a number"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Row {
        name: String,
        #[serde(with = "num")]
        x: f64,
        #[serde(default, with = "opt_num")]
        y: Option<f64>,
    }

    #[test]
    fn header_is_the_field_names_and_rows_read_back() {
        assert_eq!(columns::<Row>(), ["name", "x", "y"]);
        let rows = vec![
            Row {
                name: "a, \"b\"".into(),
                x: 225.0,
                y: None,
            },
            Row {
                name: "c".into(),
                x: 1e-7 / 3.0,
                y: Some(-0.5),
            },
        ];
        let text = to_string(&rows);
        assert_eq!(
            text,
            "name,x,y\n\"a, \"\"b\"\"\",225,\nc,0.000000033333333333333334,-0.5\n"
        );
        let back: Vec<Row> = parse::<Row>(&text)
            .unwrap()
            .rows
            .into_iter()
            .map(|(_, r)| r)
            .collect();
        assert_eq!(back, rows);
        assert_eq!(to_string::<Row>(&[]), "name,x,y\n");
    }

    #[test]
    fn comments_blank_lines_and_errors_keep_their_line_numbers() {
        let text = "# a comment\n\n  name , x\n  # another\n\na, 1\n\n b ,zz\n";
        let e = parse::<Row>(text).unwrap_err();
        assert_eq!(
            e,
            TableError::Field {
                line: 8,
                column: 2,
                name: "x".into(),
                message: "'zz' is not a number".into()
            }
        );
        let t = records(text).unwrap();
        assert_eq!(t.header_line, 3);
        assert_eq!(t.rows.iter().map(|r| r.0).collect::<Vec<_>>(), [6, 8]);
        assert_eq!(
            records("a,b\n1,2\n3\n").unwrap_err(),
            TableError::FieldCount {
                line: 3,
                got: 1,
                want: 2
            }
        );
        assert_eq!(
            parse::<Row>("name,y\na,1\n").unwrap_err(),
            TableError::MissingColumn {
                name: "x".into(),
                header: "name,y".into()
            }
        );
        assert_eq!(records("# only\n\n").unwrap_err(), TableError::Empty);
    }

    use proptest::prelude::*;

    /// Pieces of CSV text: the column names the readers look for, numbers good and bad,
    /// quotes, comments, separators and line breaks.
    fn piece() -> impl Strategy<Value = String> {
        prop_oneof![
            prop::sample::select(vec![
                "test",
                "material",
                "beta",
                "h0_mm",
                "h_f_mm",
                "sd_mm",
                "steps",
                "seed",
                "replicate",
                "reached_target",
                "id",
                "x",
                "y",
                "z",
                "radius",
                "vx",
                "series",
            ])
            .prop_map(str::to_string),
            any::<f64>().prop_map(|v| v.to_string()),
            any::<i64>().prop_map(|v| v.to_string()),
            prop::sample::select(vec![
                ",", ",", ",", "\n", "\n", "\r\n", "\"", "#", " ", "", "true", "inf", "NaN", "-",
                "e", "1e400", "\u{0}", "ü",
            ])
            .prop_map(str::to_string),
        ]
    }

    fn finite_or_nan() -> impl Strategy<Value = f64> {
        prop_oneof![
            any::<f64>().prop_filter("finite", |v| v.is_finite()),
            Just(f64::NAN),
            Just(-0.0),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        #[test]
        fn the_csv_readers_never_panic(head in prop::collection::vec(piece(), 0..12),
                                      body in prop::collection::vec(piece(), 0..60)) {
            let text = head.concat() + "\n" + &body.concat();
            for e in [
                crate::io::results::parse_results(&text, "f.csv").err(),
                crate::io::results::parse_measured_str(&text, "f.csv").err(),
                crate::io::packing::read_csv(&text, "f.csv").err(),
            ]
            .into_iter()
            .flatten()
            {
                prop_assert!(e.to_string().starts_with("f.csv"), "{e}");
            }
            let _ = records(&text);
        }

        #[test]
        fn a_row_of_any_numbers_reads_back_to_the_same_bits(
            x in finite_or_nan(), y in finite_or_nan(), name in "[a-z ,\"]{0,8}"
        ) {
            let rows = vec![Row { name: name.clone(), x, y: y.is_finite().then_some(y) }];
            let back = parse::<Row>(&to_string(&rows)).unwrap();
            let r = &back.rows[0].1;
            prop_assert_eq!(r.x.to_bits(), x.to_bits());
            prop_assert_eq!(r.y.map(f64::to_bits), rows[0].y.map(f64::to_bits));
            prop_assert_eq!(&r.name, name.trim());
        }
    }
}
