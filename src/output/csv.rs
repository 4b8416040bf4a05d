//! Time series CSV: one header line of column names, then one row of numbers per output
//! time (first column: simulated time, s), written at full precision and flushed row by
//! row so a crash keeps what was written; resumed after a restart; read back for plots.
//!
//! Records are written and read by the `csv` crate (RFC 4180 quoting, `\n` or `\r\n` line
//! ends, positions for error messages), so other CSV tools read the files and we read
//! theirs. The numbers are formatted here with Rust's `{:?}` for f64: the shortest text
//! that parses back to the same value (`0.1`, `1.0`, `1e-300`), `NaN`, `inf` and `-inf` for
//! non-finite values; none of them needs quoting.

use std::fmt::Write as _;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use super::atomic::{io_error, write_atomic};
use super::OutputError;

/// An open time series file that rows are appended to.
#[derive(Debug)]
pub struct TimeSeries {
    path: PathBuf,
    columns: Vec<String>,
    out: csv::Writer<File>,
    /// One formatted number, reused from field to field.
    field: String,
    /// Data rows in the file (the header left out): kept by a resume, then appended.
    rows: u64,
}

fn check_columns(path: &Path, columns: &[&str]) -> Result<(), OutputError> {
    if columns.is_empty() {
        return Err(io_error(path, "a time series needs at least one column"));
    }
    for name in columns {
        if name.is_empty() || name.contains([',', '"', '\n', '\r']) {
            return Err(io_error(
                path,
                format!("column name {name:?} must be non-empty and free of commas, quotes and line breaks"),
            ));
        }
    }
    Ok(())
}

/// A CSV writer on `out` for our files: no header of its own, `\n` line ends.
fn csv_writer<W: Write>(out: W) -> csv::Writer<W> {
    csv::WriterBuilder::new()
        .has_headers(false)
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(out)
}

/// A CSV reader on `text` that takes the first record as the header and lets rows of
/// another length through (the callers name the line in their error).
fn csv_reader(text: &[u8], trim: csv::Trim) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(trim)
        .from_reader(text)
}

/// The line a record starts on (1 for the header).
fn line_of(record: &csv::StringRecord) -> u64 {
    record.position().map_or(0, csv::Position::line)
}

impl TimeSeries {
    /// Creates (or truncates) `path` and writes the header.
    pub fn create(path: &Path, columns: &[&str]) -> Result<Self, OutputError> {
        check_columns(path, columns)?;
        write_atomic(path, |out| {
            let mut header = csv_writer(out);
            header.write_record(columns)?;
            header.flush()
        })?;
        Self::open_append(path, columns)
    }

    /// Reopens the series of a run being restarted at `up_to_time`: keeps the header and
    /// the rows whose time (first column) is `<= up_to_time`, field for field (so byte for
    /// byte), drops the rest (rewriting the file atomically), then appends. An incomplete
    /// last line (a crash mid-write) is dropped. A missing file is created afresh. The
    /// header must name the same columns.
    pub fn resume(path: &Path, columns: &[&str], up_to_time: f64) -> Result<Self, OutputError> {
        check_columns(path, columns)?;
        let text = match std::fs::read(path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Self::create(path, columns)
            }
            Err(e) => return Err(io_error(path, format!("cannot read: {e}"))),
        };
        let complete = match text.iter().rposition(|&b| b == b'\n') {
            Some(end) => &text[..=end],
            None => &[],
        };
        let mut reader = csv_reader(complete, csv::Trim::None);
        let unreadable = |e: csv::Error| io_error(path, format!("cannot resume: {e}"));
        let found = reader.headers().map_err(unreadable)?.clone();
        if found.iter().ne(columns.iter().copied()) {
            return Err(io_error(
                path,
                format!(
                    "cannot resume: the file has columns [{}], the run writes [{}]",
                    found.iter().collect::<Vec<_>>().join(", "),
                    columns.join(", ")
                ),
            ));
        }
        let mut kept = Vec::new();
        for record in reader.records() {
            let record = record.map_err(unreadable)?;
            let time_text = record.get(0).unwrap_or("");
            let time: f64 = time_text.trim().parse().map_err(|_| {
                io_error(
                    path,
                    format!(
                        "cannot resume: line {} starts with {time_text:?}, not a time",
                        line_of(&record)
                    ),
                )
            })?;
            if time <= up_to_time {
                kept.push(record);
            }
        }
        write_atomic(path, |out| {
            let mut rewrite = csv_writer(out);
            rewrite.write_record(columns)?;
            for record in &kept {
                rewrite.write_record(record)?;
            }
            rewrite.flush()
        })?;
        let mut series = Self::open_append(path, columns)?;
        series.rows = kept.len() as u64;
        Ok(series)
    }

    fn open_append(path: &Path, columns: &[&str]) -> Result<Self, OutputError> {
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| io_error(path, format!("cannot open for appending: {e}")))?;
        Ok(Self {
            path: path.to_path_buf(),
            columns: columns.iter().map(|c| c.to_string()).collect(),
            out: csv_writer(file),
            field: String::new(),
            rows: 0,
        })
    }

    /// The column names, in order.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Data rows in the file so far (kept by [`TimeSeries::resume`], then appended).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one row (one value per column) and flushes it to the file.
    pub fn row(&mut self, values: &[f64]) -> Result<(), OutputError> {
        if values.len() != self.columns.len() {
            return Err(io_error(
                &self.path,
                format!(
                    "a row has {} values for {} columns ({})",
                    values.len(),
                    self.columns.len(),
                    self.columns.join(", ")
                ),
            ));
        }
        let mut write = || -> csv::Result<()> {
            for v in values {
                self.field.clear();
                let _ = write!(self.field, "{v:?}");
                self.out.write_field(&self.field)?;
            }
            self.out.write_record(None::<&[u8]>)?;
            Ok(self.out.flush()?)
        };
        write().map_err(|e| io_error(&self.path, format!("cannot write a row: {e}")))?;
        self.rows += 1;
        Ok(())
    }
}

/// Reads a time series: the column names and the values **by column**
/// (`values[column][row]`). Lines must all have as many fields as the header; blank
/// lines are skipped; fields may be quoted and padded with spaces.
pub fn read_columns(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), OutputError> {
    let text = std::fs::read(path).map_err(|e| io_error(path, format!("cannot read: {e}")))?;
    let unreadable = |e: csv::Error| io_error(path, format!("cannot read: {e}"));
    let mut reader = csv_reader(&text, csv::Trim::All);
    let header: Vec<String> = reader
        .headers()
        .map_err(unreadable)?
        .iter()
        .map(str::to_string)
        .collect();
    if header.iter().all(String::is_empty) {
        return Err(io_error(path, "empty file: no header line"));
    }
    let mut values = vec![Vec::new(); header.len()];
    for record in reader.records() {
        let record = record.map_err(unreadable)?;
        if record.len() == 1 && record[0].is_empty() {
            continue;
        }
        let line_number = line_of(&record);
        if record.len() != header.len() {
            return Err(io_error(
                path,
                format!(
                    "line {line_number} has {} fields, the header has {}",
                    record.len(),
                    header.len()
                ),
            ));
        }
        for (column, field) in record.iter().enumerate() {
            let v: f64 = field.parse().map_err(|_| {
                io_error(
                    path,
                    format!(
                        "line {line_number}, column {}: {field:?} is not a number",
                        header[column]
                    ),
                )
            })?;
            values[column].push(v);
        }
    }
    Ok((header, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_at_full_precision() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("series.csv");
        let mut ts = TimeSeries::create(&path, &["time", "height", "energy"]).unwrap();
        let rows = [
            [0.0, 0.1 + 0.2, -0.0],
            [1e-300, 1.0 / 3.0, 5e-324],
            [2.5, f64::NAN, f64::INFINITY],
            [3.0, 123456789012345680000.0, f64::NEG_INFINITY],
        ];
        for r in &rows {
            ts.row(r).unwrap();
        }
        // Flushed row by row: readable while the writer is still open.
        let (header, columns) = read_columns(&path).unwrap();
        assert_eq!(header, ["time", "height", "energy"]);
        for (i, r) in rows.iter().enumerate() {
            for (j, v) in r.iter().enumerate() {
                let back = columns[j][i];
                assert!(
                    back.to_bits() == v.to_bits() || (v.is_nan() && back.is_nan()),
                    "row {i} column {j}: {v:?} came back as {back:?}"
                );
            }
        }
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("time,height,energy\n0.0,0.30000000000000004,-0.0\n"));
        assert!(text.contains("1e-300,"), "{text}");
    }

    #[test]
    fn wrong_row_length_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        let mut ts = TimeSeries::create(&path, &["time", "x"]).unwrap();
        let err = ts.row(&[1.0]).unwrap_err().to_string();
        assert!(err.contains("1 values for 2 columns (time, x)"), "{err}");
    }

    #[test]
    fn bad_column_names_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        assert!(TimeSeries::create(&path, &["time", "a,b"]).is_err());
        assert!(TimeSeries::create(&path, &[]).is_err());
    }

    #[test]
    fn resume_keeps_rows_up_to_the_restart_time_and_appends() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        let mut ts = TimeSeries::create(&path, &["time", "x"]).unwrap();
        for i in 0..5 {
            ts.row(&[i as f64 * 0.1, i as f64]).unwrap();
        }
        drop(ts);
        // A crash in the middle of a row.
        let mut f = OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(b"0.5,12").unwrap();
        drop(f);

        let mut ts = TimeSeries::resume(&path, &["time", "x"], 0.2).unwrap();
        ts.row(&[0.25, 99.0]).unwrap();
        let (_, columns) = read_columns(&path).unwrap();
        assert_eq!(columns[0], vec![0.0, 0.1, 0.2, 0.25]);
        assert_eq!(columns[1], vec![0.0, 1.0, 2.0, 99.0]);
        assert!(!dir.path().join("s.csv.tmp").exists());
    }

    #[test]
    fn resume_refuses_other_columns_and_creates_missing_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        TimeSeries::create(&path, &["time", "x"]).unwrap();
        let err = TimeSeries::resume(&path, &["time", "y"], 1.0)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("[time, x]") && err.contains("[time, y]"),
            "{err}"
        );

        let fresh = dir.path().join("new.csv");
        let mut ts = TimeSeries::resume(&fresh, &["time"], 1.0).unwrap();
        ts.row(&[0.5]).unwrap();
        let (header, columns) = read_columns(&fresh).unwrap();
        assert_eq!(header, ["time"]);
        assert_eq!(columns, vec![vec![0.5]]);
    }

    #[test]
    fn read_columns_takes_quoted_fields_and_crlf() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        std::fs::write(&path, "time,\"x\"\r\n\"0.5\", 2\r\n\r\n1e-3,-inf\r\n").unwrap();
        let (header, columns) = read_columns(&path).unwrap();
        assert_eq!(header, ["time", "x"]);
        assert_eq!(columns, vec![vec![0.5, 1e-3], vec![2.0, f64::NEG_INFINITY]]);
    }

    #[test]
    fn read_columns_names_the_bad_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.csv");
        std::fs::write(&path, "time,x\n0,1\n1,abc\n").unwrap();
        let err = read_columns(&path).unwrap_err().to_string();
        assert!(err.contains("line 3, column x: \"abc\""), "{err}");
        std::fs::write(&path, "time,x\n0\n").unwrap();
        let err = read_columns(&path).unwrap_err().to_string();
        assert!(err.contains("line 2 has 1 fields"), "{err}");
        std::fs::write(&path, "").unwrap();
        assert!(read_columns(&path).is_err());
    }
}
