//! docs/experiments.md#common: column-oriented time-series recorder (one named column per recorded
//! quantity, one row per sample) with deterministic CSV output.
//!
//! Columns are preallocated with a capacity, so pushing rows within that capacity
//! allocates nothing. CSV numbers are written with Rust's shortest round-trip `f64`
//! formatting (`{:?}`: e.g. `0.1`, `1.0`, `-2.5e-7`, `NaN`, `inf`), so reading a file back
//! gives the recorded bits exactly and the same run always writes the same bytes.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::error::{SimError, SimResult};

/// Recorded time series: `names[c]` labels `columns[c]`; all columns have the same length.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorder {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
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

impl Recorder {
    /// Recorder with the given column names, each column preallocated for `capacity` rows.
    ///
    /// Errors: an empty name, a repeated name, or a name with a comma, double quote or line
    /// break (they would need CSV quoting).
    pub fn new<I, S>(names: I, capacity: usize) -> SimResult<Self>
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
        let columns = checked
            .iter()
            .map(|_| Vec::with_capacity(capacity))
            .collect();
        Ok(Self {
            names: checked,
            columns,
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
        self.columns.first().map_or(0, Vec::len)
    }

    /// True if no row was recorded.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Rows that fit before a column has to grow (the smallest column capacity).
    pub fn capacity(&self) -> usize {
        self.columns.iter().map(Vec::capacity).min().unwrap_or(0)
    }

    /// Reserve room for `additional` more rows in every column.
    pub fn reserve(&mut self, additional: usize) {
        for column in &mut self.columns {
            column.reserve(additional);
        }
    }

    /// Append one row: `row[c]` goes to column `c`. Allocates nothing while
    /// [`len`](Self::len) < [`capacity`](Self::capacity).
    ///
    /// Errors: `row.len()` different from the number of columns (nothing is appended).
    pub fn push_row(&mut self, row: &[f64]) -> SimResult<()> {
        if row.len() != self.columns.len() {
            return Err(SimError::DimensionMismatch {
                context: "Recorder::push_row",
                what: "row",
                expected: self.columns.len(),
                actual: row.len(),
            });
        }
        for (column, &value) in self.columns.iter_mut().zip(row) {
            column.push(value);
        }
        Ok(())
    }

    /// Position of the column called `name`, if any.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The column called `name`.
    ///
    /// Errors: no such column (the message lists the available names).
    pub fn column(&self, name: &str) -> SimResult<&[f64]> {
        match self.column_index(name) {
            Some(index) => Ok(&self.columns[index]),
            None => Err(SimError::UnknownColumn {
                name: name.to_string(),
                available: self.names.join(", "),
            }),
        }
    }

    /// The column at position `index`, if any.
    pub fn column_at(&self, index: usize) -> Option<&[f64]> {
        self.columns.get(index).map(Vec::as_slice)
    }

    /// Write the CSV text: a header line with the column names, then one line per row,
    /// fields separated by `,`, lines ended by `\n`.
    ///
    /// Errors: a write error of `writer` (reported with the path `<writer>`).
    pub fn write_csv<W: Write>(&self, writer: W) -> SimResult<()> {
        self.write_csv_inner(writer).map_err(|source| SimError::Io {
            path: "<writer>".into(),
            source,
        })
    }

    /// Write the CSV file at `path` (created or truncated).
    ///
    /// Errors: the file cannot be created or written.
    pub fn save_csv(&self, path: impl AsRef<Path>) -> SimResult<()> {
        let path = path.as_ref();
        let io_error = |source| SimError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::create(path).map_err(io_error)?;
        self.write_csv_inner(BufWriter::new(file)).map_err(io_error)
    }

    fn write_csv_inner<W: Write>(&self, writer: W) -> std::io::Result<()> {
        let mut out = BufWriter::new(writer);
        out.write_all(self.names.join(",").as_bytes())?;
        out.write_all(b"\n")?;
        for row in 0..self.len() {
            for (c, column) in self.columns.iter().enumerate() {
                if c > 0 {
                    out.write_all(b",")?;
                }
                write!(out, "{:?}", column[row])?;
            }
            out.write_all(b"\n")?;
        }
        out.flush()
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
        assert_eq!(rec.column("t").expect("t"), &[0.0, 0.002, 0.004]);
        assert_eq!(rec.column_index("u"), Some(2));
        assert_eq!(rec.column_at(1).map(|c| c[1]), Some(1.0 / 3.0));
        assert!(rec.column_at(3).is_none());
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
}
