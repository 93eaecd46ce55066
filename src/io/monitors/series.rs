//! `series.csv`: the drop's time series, one [`SeriesRow`] per line under a header.

use super::{Kept, Output};
use crate::error::{Error, Result};
use crate::io::checkpoint::OutputState;
use crate::io::table;
use crate::protocol::drop::{DropTest, SeriesRow};
use crate::protocol::{Monitor, ResumePoint};
use crate::sim::Simulation;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The header of `series.csv`: [`SeriesRow`]'s field names.
pub fn header() -> String {
    table::header::<SeriesRow>()
}

/// One row of `series.csv` (no newline): every field in [`table::sci9_text`]'s format (an
/// infinite value, such as the ratio before any contact, as `inf`; a NaN as `NaN`, which the
/// writer refuses).
pub fn line(row: &SeriesRow) -> String {
    // Every field of a SeriesRow is an f64, which always reads back as a number.
    table::numbers_line(row, table::sci9_text).expect("a row of numbers")
}

/// Writes `series.csv` row by row (flushed at every checkpoint and at the end). On a resume the
/// file is rewritten from the rows the checkpoint holds, so it never has a row twice.
pub struct SeriesCsv {
    path: PathBuf,
    file: BufWriter<File>,
    rows: Vec<SeriesRow>,
    error: Kept,
}

impl SeriesCsv {
    /// Creates `dir/series.csv` with its header and the rows of `restored` (empty for a fresh
    /// run).
    pub fn create(dir: &Path, restored: &OutputState) -> Result<SeriesCsv> {
        let path = dir.join("series.csv");
        let fail =
            |e: std::io::Error| Error::Other(format!("cannot write {}: {e}", path.display()));
        let mut file = BufWriter::new(
            File::create(&path)
                .map_err(|e| Error::Other(format!("cannot create {}: {e}", path.display())))?,
        );
        writeln!(file, "{}", header()).map_err(fail)?;
        for row in &restored.series_rows {
            writeln!(file, "{}", line(row)).map_err(fail)?;
        }
        file.flush().map_err(fail)?;
        Ok(SeriesCsv {
            path,
            file,
            rows: restored.series_rows.clone(),
            error: Kept::default(),
        })
    }

    /// The rows so far (restored and new).
    pub fn rows(&self) -> &[SeriesRow] {
        &self.rows
    }

    fn flush(&mut self) -> Result<()> {
        self.error.take()?;
        self.file
            .flush()
            .map_err(|e| Error::Other(format!("cannot write {}: {e}", self.path.display())))
    }
}

impl Monitor<DropTest> for SeriesCsv {
    fn series_row(&mut self, row: &SeriesRow) {
        let line = line(row);
        // The guard runs before every row; this is the last line of defence for the file.
        if line.contains("NaN") {
            self.error.keep(Err(Error::Other(format!(
                "refusing to write a NaN into series.csv at t = {} s",
                row.t_s
            ))));
            return;
        }
        let r = writeln!(self.file, "{line}")
            .map_err(|e| Error::Other(format!("cannot write {}: {e}", self.path.display())));
        self.error.keep(r);
        self.rows.push(*row);
    }
    fn checkpoint(&mut self, _point: ResumePoint<DropTest>) -> Result<()> {
        self.flush()
    }
    fn finished(
        &mut self,
        _sim: &Simulation,
        _result: &<DropTest as crate::protocol::Protocol>::Result,
    ) -> Result<()> {
        self.flush()
    }
}

impl Output<DropTest> for SeriesCsv {
    fn save(&self, out: &mut OutputState) {
        out.series_rows = self.rows.clone();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::monitors::tests::{row, temp_dir};

    #[test]
    fn rows_follow_the_header_and_come_back_after_a_resume() {
        let dir = temp_dir("series");
        let mut s = SeriesCsv::create(&dir, &OutputState::default()).unwrap();
        s.series_row(&row(0.0));
        s.series_row(&row(0.5));
        s.flush().unwrap();
        let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0], header());
        assert_eq!(lines[2], line(&row(0.5)));
        assert!(lines[1].ends_with(",inf"), "{}", lines[1]);
        // Saved into a checkpoint's state, then a resumed writer rewrites the same file.
        let mut out = OutputState::default();
        s.save(&mut out);
        drop(s);
        let mut again = SeriesCsv::create(&dir, &out).unwrap();
        again.series_row(&row(1.0));
        again.flush().unwrap();
        let text2 = std::fs::read_to_string(dir.join("series.csv")).unwrap();
        assert_eq!(text2, format!("{text}{}\n", line(&row(1.0))));
        assert_eq!(again.rows().len(), 3);
    }

    #[test]
    fn a_nan_row_is_refused_at_the_next_flush() {
        let dir = temp_dir("series-nan");
        let mut s = SeriesCsv::create(&dir, &OutputState::default()).unwrap();
        let mut bad = row(0.0);
        bad.kinetic_j = f64::NAN;
        s.series_row(&bad);
        let e = s.flush().unwrap_err().to_string();
        assert!(e.contains("refusing to write a NaN"), "{e}");
        assert!(s.rows().is_empty());
    }

    #[test]
    fn header_and_numbers_keep_the_files_text() {
        assert_eq!(
            header(),
            "t_s,t_real_s,potential_j,kinetic_j,rotational_j,total_j,elastic_j,damping_j,\
             friction_j,coordination,wall_coordination,unbalanced_ratio"
        );
        let r = SeriesRow {
            t_s: 0.0,
            t_real_s: 1.5e-3,
            potential_j: 21.44566477,
            kinetic_j: -0.0,
            rotational_j: 6.44591008e-7,
            total_j: 1e300,
            elastic_j: 5e-324,
            damping_j: f64::NEG_INFINITY,
            friction_j: 123456789.0,
            coordination: 5.196666667,
            wall_coordination: 0.172,
            unbalanced_ratio: f64::INFINITY,
        };
        // The text the hand-written writer gave (`{:.9e}`, `inf`, `-inf`).
        assert_eq!(
            line(&r),
            "0.000000000e0,1.500000000e-3,2.144566477e1,-0.000000000e0,6.445910080e-7,\
             1.000000000e300,4.940656458e-324,-inf,1.234567890e8,5.196666667e0,1.720000000e-1,inf"
        );
    }
}
