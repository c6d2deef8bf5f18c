//! docs/experiments.md#common: column-oriented time-series recorder (one named column per
//! recorded quantity, one row per sample) whose memory does not grow with the run: the
//! first rows stay in memory up to a byte budget, later rows go in chunks to an anonymous
//! temporary file (deleted when the recorder is dropped) and are read back on request.
//!
//! * Within the resident rows, pushing allocates nothing (the columns are preallocated);
//!   past them, rows are copied into one preallocated chunk that is written to the spill
//!   file when full (file I/O, no allocation after the first spill).
//! * [`Recorder::column`] borrows the column when every row is resident and assembles it
//!   otherwise; [`Recorder::column_range`] reads only the rows asked for, so an analysis of
//!   a window, or a writer going through the rows block by block, never holds a whole long
//!   column.
//! * CSV numbers are written with Rust's shortest round-trip `f64` formatting (`{:?}`: e.g.
//!   `0.1`, `1.0`, `-2.5e-7`, `NaN`, `inf`), so reading a file back gives the recorded bits
//!   exactly and the same run always writes the same bytes.

use std::borrow::Cow;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::ops::Range;
use std::path::Path;

use crate::error::{SimError, SimResult};

/// Default resident budget of a recorder (bytes): 16 MiB.
pub const DEFAULT_RESIDENT_BYTES: usize = 16 << 20;

/// Rows per spilled chunk.
const CHUNK_ROWS: usize = 4096;

/// The spilled rows: full chunks in the file, the last partial chunk in memory.
#[derive(Debug)]
struct Spill {
    /// Column-major chunk: `buffer[c * CHUNK_ROWS + i]` is row `i` of the chunk, column `c`.
    buffer: Vec<f64>,
    /// Byte staging of one chunk.
    bytes: Vec<u8>,
    /// Rows in `buffer`.
    rows_in_buffer: usize,
    /// Chunks in the file.
    chunks_written: usize,
    /// The anonymous file.
    file: Option<File>,
}

/// Recorded time series: `names[c]` labels column `c`; all columns have the same length.
#[derive(Debug)]
pub struct Recorder {
    names: Vec<String>,
    /// The resident rows, one vector per column.
    columns: Vec<Vec<f64>>,
    /// Rows kept in memory before spilling.
    resident_rows: usize,
    spill: Spill,
    len: usize,
}

fn check_name(name: &str, index: usize, earlier: &[String]) -> SimResult<()> {
    let problem = if name.is_empty() {
        Some("column names must not be empty")
    } else if name
        .chars()
        .any(|c| c == ',' || c == '"' || c == '\n' || c == '\r')
    {
        Some("column names must not contain commas, double quotes or line breaks")
    } else if earlier.iter().any(|e| e == name) {
        Some("column names must be unique")
    } else {
        None
    };
    match problem {
        Some(problem) => Err(SimError::InvalidColumnName {
            name: name.to_string(),
            index,
            problem,
        }),
        None => Ok(()),
    }
}

fn spill_error(source: std::io::Error) -> SimError {
    SimError::Io {
        path: std::env::temp_dir().join("<recorder spill file>"),
        source,
    }
}

#[cfg(unix)]
fn read_at(file: &File, bytes: &mut [u8], offset: u64) -> std::io::Result<()> {
    std::os::unix::fs::FileExt::read_exact_at(file, bytes, offset)
}

#[cfg(windows)]
fn read_at(file: &File, mut bytes: &mut [u8], mut offset: u64) -> std::io::Result<()> {
    while !bytes.is_empty() {
        let n = std::os::windows::fs::FileExt::seek_read(file, bytes, offset)?;
        if n == 0 {
            return Err(std::io::ErrorKind::UnexpectedEof.into());
        }
        bytes = &mut bytes[n..];
        offset += n as u64;
    }
    Ok(())
}

impl Recorder {
    /// Recorder with the given column names, every row resident, each column preallocated
    /// for `capacity` rows.
    ///
    /// Errors: an empty name, a repeated name, or a name with a comma, double quote or line
    /// break (they would need CSV quoting).
    pub fn new<I, S>(names: I, capacity: usize) -> SimResult<Self>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        Self::with_budget(names, capacity, usize::MAX)
    }

    /// Recorder for about `rows` rows that keeps at most `resident_bytes` of them in memory
    /// (at least one chunk's worth) and spills the rest (module doc). The resident columns
    /// are preallocated.
    ///
    /// Errors: as [`Recorder::new`].
    pub fn with_budget<I, S>(names: I, rows: usize, resident_bytes: usize) -> SimResult<Self>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut checked: Vec<String> = Vec::new();
        for (index, name) in names.into_iter().enumerate() {
            let name = name.into();
            check_name(&name, index, &checked)?;
            checked.push(name);
        }
        let row_bytes = 8 * checked.len().max(1);
        let resident_rows = if resident_bytes == usize::MAX {
            usize::MAX
        } else {
            (resident_bytes / row_bytes).max(CHUNK_ROWS)
        };
        let capacity = rows.min(resident_rows);
        let columns = checked
            .iter()
            .map(|_| Vec::with_capacity(capacity))
            .collect();
        Ok(Self {
            names: checked,
            columns,
            resident_rows,
            spill: Spill {
                buffer: Vec::new(),
                bytes: Vec::new(),
                rows_in_buffer: 0,
                chunks_written: 0,
                file: None,
            },
            len: 0,
        })
    }

    /// Column names in order.
    pub fn column_names(&self) -> &[String] {
        &self.names
    }

    /// Number of columns.
    pub fn column_count(&self) -> usize {
        self.names.len()
    }

    /// Number of rows recorded.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True if no row was recorded.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Rows that fit before a resident column has to grow (the smallest column capacity).
    pub fn capacity(&self) -> usize {
        self.columns.iter().map(Vec::capacity).min().unwrap_or(0)
    }

    /// Rows kept in memory (the rest is spilled).
    pub fn resident_rows(&self) -> usize {
        self.len.min(self.resident_rows)
    }

    /// Reserve room for `additional` more resident rows in every column.
    pub fn reserve(&mut self, additional: usize) {
        for column in &mut self.columns {
            column.reserve(additional);
        }
    }

    /// Append one row: `row[c]` goes to column `c`. Allocates nothing while the row is
    /// resident and within [`capacity`](Self::capacity), nor when it is spilled after the
    /// first spill.
    ///
    /// Errors: `row.len()` different from the number of columns (nothing is appended); the
    /// spill file cannot be created or written (e.g. a full disk).
    pub fn push_row(&mut self, row: &[f64]) -> SimResult<()> {
        if row.len() != self.columns.len() {
            return Err(SimError::DimensionMismatch {
                context: "Recorder::push_row",
                what: "row",
                expected: self.columns.len(),
                actual: row.len(),
            });
        }
        if self.len < self.resident_rows {
            for (column, &value) in self.columns.iter_mut().zip(row) {
                column.push(value);
            }
        } else {
            let n = self.columns.len();
            let spill = &mut self.spill;
            if spill.buffer.is_empty() {
                spill.buffer = vec![0.0; n * CHUNK_ROWS];
                spill.bytes = vec![0; 8 * n * CHUNK_ROWS];
            }
            let i = spill.rows_in_buffer;
            for (c, &value) in row.iter().enumerate() {
                spill.buffer[c * CHUNK_ROWS + i] = value;
            }
            spill.rows_in_buffer += 1;
            if spill.rows_in_buffer == CHUNK_ROWS {
                self.flush_chunk()?;
            }
        }
        self.len += 1;
        Ok(())
    }

    /// Writes the full in-memory chunk to the spill file.
    fn flush_chunk(&mut self) -> SimResult<()> {
        let spill = &mut self.spill;
        if spill.file.is_none() {
            spill.file = Some(tempfile::tempfile().map_err(spill_error)?);
        }
        for (value, bytes) in spill.buffer.iter().zip(spill.bytes.chunks_exact_mut(8)) {
            bytes.copy_from_slice(&value.to_le_bytes());
        }
        if let Some(file) = &mut spill.file {
            file.write_all(&spill.bytes).map_err(spill_error)?;
        }
        spill.chunks_written += 1;
        spill.rows_in_buffer = 0;
        Ok(())
    }

    /// Position of the column called `name`, if any.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    fn index_of(&self, name: &str) -> SimResult<usize> {
        self.column_index(name)
            .ok_or_else(|| SimError::UnknownColumn {
                name: name.to_string(),
                available: self.names.join(", "),
            })
    }

    /// The column called `name` (borrowed when every row is resident).
    ///
    /// Errors: no such column (the message lists the available names); the spill file
    /// cannot be read.
    pub fn column(&self, name: &str) -> SimResult<Cow<'_, [f64]>> {
        let index = self.index_of(name)?;
        self.rows_of(index, 0..self.len)
    }

    /// Rows `rows` (clipped to the recorded ones) of the column called `name`.
    ///
    /// Errors: as [`Recorder::column`].
    pub fn column_range(&self, name: &str, rows: Range<usize>) -> SimResult<Cow<'_, [f64]>> {
        let index = self.index_of(name)?;
        self.rows_of(index, rows)
    }

    /// The column at position `index` (borrowed when every row is resident), if any.
    ///
    /// Errors: the spill file cannot be read.
    pub fn column_at(&self, index: usize) -> SimResult<Option<Cow<'_, [f64]>>> {
        if index >= self.columns.len() {
            return Ok(None);
        }
        self.rows_of(index, 0..self.len).map(Some)
    }

    /// Rows `rows` of column `c` (clipped to the recorded rows).
    fn rows_of(&self, c: usize, rows: Range<usize>) -> SimResult<Cow<'_, [f64]>> {
        let end = rows.end.min(self.len);
        let start = rows.start.min(end);
        let resident = &self.columns[c];
        if end <= resident.len() {
            return Ok(Cow::Borrowed(&resident[start..end]));
        }
        let mut out = Vec::with_capacity(end - start);
        if start < resident.len() {
            out.extend_from_slice(&resident[start..]);
        }
        let first_spilled = resident.len();
        let n = self.columns.len();
        let mut row = start.max(first_spilled);
        let mut bytes = Vec::new();
        while row < end {
            let chunk = (row - first_spilled) / CHUNK_ROWS;
            let within = (row - first_spilled) % CHUNK_ROWS;
            let take = (CHUNK_ROWS - within).min(end - row);
            if chunk < self.spill.chunks_written {
                let file = self.spill.file.as_ref().ok_or_else(|| {
                    spill_error(std::io::Error::other("the spill file is missing"))
                })?;
                bytes.resize(8 * take, 0);
                let offset = 8 * (chunk * n * CHUNK_ROWS + c * CHUNK_ROWS + within);
                read_at(file, &mut bytes, offset as u64).map_err(spill_error)?;
                out.extend(
                    bytes.chunks_exact(8).map(|b| {
                        f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])
                    }),
                );
            } else {
                let base = c * CHUNK_ROWS + within;
                out.extend_from_slice(&self.spill.buffer[base..base + take]);
            }
            row += take;
        }
        Ok(Cow::Owned(out))
    }

    /// Write the CSV text: a header line with the column names, then one line per row,
    /// fields separated by `,`, lines ended by `\n`.
    ///
    /// Errors: a write error of `writer` (reported with the path `<writer>`), a read error
    /// of the spill file.
    pub fn write_csv<W: Write>(&self, writer: W) -> SimResult<()> {
        let mut out = BufWriter::new(writer);
        let io = |source| SimError::Io {
            path: "<writer>".into(),
            source,
        };
        out.write_all(self.names.join(",").as_bytes()).map_err(io)?;
        out.write_all(b"\n").map_err(io)?;
        let mut start = 0;
        while start < self.len {
            let end = (start + CHUNK_ROWS).min(self.len);
            let block = (0..self.columns.len())
                .map(|c| self.rows_of(c, start..end))
                .collect::<SimResult<Vec<_>>>()?;
            for i in 0..end - start {
                for (c, column) in block.iter().enumerate() {
                    if c > 0 {
                        out.write_all(b",").map_err(io)?;
                    }
                    write!(out, "{:?}", column[i]).map_err(io)?;
                }
                out.write_all(b"\n").map_err(io)?;
            }
            start = end;
        }
        out.flush().map_err(io)
    }

    /// Write the CSV file at `path` (created or truncated).
    ///
    /// Errors: the file cannot be created or written.
    pub fn save_csv(&self, path: impl AsRef<Path>) -> SimResult<()> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        self.write_csv(file).map_err(|e| match e {
            SimError::Io { source, .. } => SimError::Io {
                path: path.to_path_buf(),
                source,
            },
            other => other,
        })
    }
}

/// Same names and the same values, row by row (as `f64` equality: a NaN differs from
/// everything), wherever the rows are kept; a spill file that cannot be read compares unequal.
impl PartialEq for Recorder {
    fn eq(&self, other: &Self) -> bool {
        self.names == other.names
            && self.len == other.len
            && (0..self.columns.len()).all(|c| {
                matches!(
                    (self.rows_of(c, 0..self.len), other.rows_of(c, 0..other.len)),
                    (Ok(a), Ok(b)) if a == b
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> Recorder {
        let mut rec = Recorder::new(["t", "q1", "u"], 4).expect("names");
        rec.push_row(&[0.0, 0.1, -2.5e-7]).expect("row");
        rec.push_row(&[0.002, 1.0 / 3.0, 1e300]).expect("row");
        rec.push_row(&[0.004, f64::NAN, f64::NEG_INFINITY])
            .expect("row");
        rec
    }

    #[test]
    fn columns_by_name_and_index() {
        let rec = example();
        assert_eq!(rec.len(), 3);
        assert_eq!(rec.column_count(), 3);
        assert_eq!(&*rec.column("t").expect("t"), &[0.0, 0.002, 0.004]);
        assert_eq!(rec.column_index("u"), Some(2));
        assert_eq!(
            rec.column_at(1).expect("read").map(|c| c[1]),
            Some(1.0 / 3.0)
        );
        assert!(rec.column_at(3).expect("read").is_none());
        match rec.column("q2") {
            Err(SimError::UnknownColumn { available, .. }) => assert_eq!(available, "t, q1, u"),
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn wrong_row_length_is_rejected_and_appends_nothing() {
        let mut rec = example();
        assert!(matches!(
            rec.push_row(&[1.0, 2.0]),
            Err(SimError::DimensionMismatch {
                expected: 3,
                actual: 2,
                ..
            })
        ));
        assert_eq!(rec.len(), 3);
    }

    #[test]
    fn bad_names_are_rejected() {
        assert!(Recorder::new(["a", "a"], 0).is_err());
        assert!(Recorder::new(["a", ""], 0).is_err());
        assert!(Recorder::new(["a,b"], 0).is_err());
        assert!(Recorder::new(["x\"y"], 0).is_err());
        assert!(Recorder::new(Vec::<String>::new(), 0).is_ok());
    }

    #[test]
    fn csv_text_is_exact_and_round_trips() {
        let rec = example();
        let mut bytes = Vec::new();
        rec.write_csv(&mut bytes).expect("csv");
        let text = String::from_utf8(bytes).expect("utf8");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "t,q1,u");
        assert_eq!(lines[1], "0.0,0.1,-2.5e-7");
        assert_eq!(lines[3], "0.004,NaN,-inf");
        assert_eq!(lines.len(), 4);
        // Every finite value parses back to the same bits.
        let fields: Vec<f64> = lines[2]
            .split(',')
            .map(|f| f.parse::<f64>().expect("number"))
            .collect();
        assert_eq!(fields[0].to_bits(), 0.002f64.to_bits());
        assert_eq!(fields[1].to_bits(), (1.0f64 / 3.0).to_bits());
        assert_eq!(fields[2].to_bits(), 1e300f64.to_bits());
    }

    #[test]
    fn save_csv_writes_a_file_and_reports_bad_paths() {
        let dir = std::env::temp_dir().join(format!("iorac-sim-recorder-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("run.csv");
        let rec = example();
        rec.save_csv(&path).expect("save");
        let mut in_memory = Vec::new();
        rec.write_csv(&mut in_memory).expect("csv");
        assert_eq!(std::fs::read(&path).expect("read"), in_memory);
        let missing = dir.join("no-such-dir").join("run.csv");
        match rec.save_csv(&missing) {
            Err(SimError::Io { path, .. }) => assert_eq!(path, missing),
            other => panic!("unexpected {other:?}"),
        }
        std::fs::remove_dir_all(&dir).expect("cleanup");
    }

    #[test]
    fn capacity_is_preallocated() {
        let mut rec = Recorder::new(["a", "b"], 1000).expect("names");
        assert!(rec.capacity() >= 1000);
        rec.reserve(5000);
        assert!(rec.capacity() >= 5000);
        assert!(rec.is_empty());
    }

    /// A recorder past its budget gives back exactly what an all-resident one holds, by
    /// column, by range (across the resident/spilled boundary, chunk boundaries and the
    /// unflushed last chunk) and as CSV.
    #[test]
    fn spilled_rows_read_back_exactly() {
        let names = ["t", "a", "b"];
        let rows = 3 * CHUNK_ROWS + 1234;
        let mut spilling = Recorder::with_budget(names, rows, 1).expect("names");
        let mut resident = Recorder::new(names, rows).expect("names");
        for k in 0..rows {
            let x = k as f64;
            let row = [
                x * 0.002,
                (x * 0.37).sin(),
                if k % 977 == 0 { f64::NAN } else { -x },
            ];
            spilling.push_row(&row).expect("row");
            resident.push_row(&row).expect("row");
        }
        assert_eq!(spilling.resident_rows(), CHUNK_ROWS);
        assert_eq!(spilling.len(), rows);
        for name in names {
            let a = spilling.column(name).expect("spilled");
            let b = resident.column(name).expect("resident");
            assert!(matches!(a, Cow::Owned(_)) && matches!(b, Cow::Borrowed(_)));
            assert!(a
                .iter()
                .zip(b.iter())
                .all(|(x, y)| x.to_bits() == y.to_bits()));
            for range in [
                0..10,
                CHUNK_ROWS - 3..CHUNK_ROWS + 5,
                2 * CHUNK_ROWS - 1..3 * CHUNK_ROWS + 7,
                rows - 5..rows + 100,
                rows..rows + 1,
            ] {
                let a = spilling.column_range(name, range.clone()).expect("range");
                let b = resident.column_range(name, range.clone()).expect("range");
                assert_eq!(a.len(), b.len(), "{range:?}");
                assert!(a
                    .iter()
                    .zip(b.iter())
                    .all(|(x, y)| x.to_bits() == y.to_bits()));
            }
        }
        let (mut a, mut b) = (Vec::new(), Vec::new());
        spilling.write_csv(&mut a).expect("csv");
        resident.write_csv(&mut b).expect("csv");
        assert_eq!(a, b);
    }
}
