//! The recorded time series of a scenario run as the replay reads it: the columns of
//! `timeseries.csv` (shared columns `t, r.<c>.., rdot.<c>..`, then per feedback variant
//! `<variant>.<column>`; `iorac_sim::output`), either read back from the file or taken from
//! the runs in memory. Both give the same samples, bit for bit: the file is written in
//! shortest round-trip form, and the runs in memory are taken every `output.csv_stride`-th
//! sample, as the file is.

use std::borrow::Cow;
use std::io::{BufRead, BufReader};
use std::path::Path;

use iorac_sim::runner::{RecordLayout, RunOutput};
use iorac_sim::scenario::RunDescription;

use crate::error::{Result, ViewError};

/// Named columns of equal length, one row per written sample.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeSeries {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

/// Column `c` of the recorder of `r` (`None` past its last column).
fn recorded(r: &RunOutput, c: usize) -> Result<Option<Cow<'_, [f64]>>> {
    r.recorder
        .column_at(c)
        .map_err(|e| ViewError::data(format!("run '{}'", r.name), e.to_string()))
}

impl TimeSeries {
    /// A time series of the given columns; every column must have the length of the first.
    pub fn new(names: Vec<String>, columns: Vec<Vec<f64>>) -> Result<Self> {
        if names.len() != columns.len() {
            return Err(ViewError::data(
                "time series",
                format!("{} names for {} columns", names.len(), columns.len()),
            ));
        }
        let rows = columns.first().map_or(0, Vec::len);
        if let Some((name, c)) = names.iter().zip(&columns).find(|(_, c)| c.len() != rows) {
            return Err(ViewError::data(
                format!("time series column '{name}'"),
                format!("{} rows, the first column has {rows}", c.len()),
            ));
        }
        Ok(Self { names, columns })
    }

    /// The columns `write_timeseries` of `iorac_sim::output` writes for `runs`: the shared
    /// columns of the longest run, then each run's own columns prefixed with its name; a run
    /// that ended early is NaN after its last sample; every `output.csv_stride`-th sample.
    pub fn from_runs(d: &RunDescription, runs: &[RunOutput]) -> Result<Self> {
        let shared = RecordLayout::of(d).shared;
        let Some(longest) = runs.iter().max_by_key(|r| r.recorder.len()) else {
            return Err(ViewError::data("runs", "there is no run to replay"));
        };
        let rows = longest.recorder.len();
        let stride = d.output.csv_stride.max(1);
        let take = |column: &[f64]| -> Vec<f64> {
            (0..rows)
                .step_by(stride)
                .map(|k| column.get(k).copied().unwrap_or(f64::NAN))
                .collect()
        };
        let mut names = Vec::new();
        let mut columns = Vec::new();
        for c in 0..shared {
            if let Some(col) = recorded(longest, c)? {
                names.push(longest.recorder.column_names()[c].clone());
                columns.push(take(&col));
            }
        }
        for r in runs {
            for c in shared..r.recorder.column_count() {
                if let Some(col) = recorded(r, c)? {
                    names.push(format!("{}.{}", r.name, r.recorder.column_names()[c]));
                    columns.push(take(&col));
                }
            }
        }
        Self::new(names, columns)
    }

    /// Reads a `timeseries.csv` (a header line of column names, then one line of numbers per
    /// sample; `NaN` and `inf` allowed). Errors name the file, the line and the column.
    pub fn read_csv(path: &Path) -> Result<Self> {
        let file = std::fs::File::open(path)
            .map_err(|e| ViewError::input(path, format!("cannot read the file: {e}")))?;
        let mut lines = BufReader::with_capacity(1 << 20, file).lines();
        let header =
            match lines.next() {
                Some(Ok(h)) => h,
                Some(Err(e)) => {
                    return Err(ViewError::input(path, format!("cannot read the file: {e}")))
                }
                None => return Err(ViewError::input(
                    path,
                    "the file is empty; a time series starts with a header line of column names",
                )),
            };
        let names: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
        if names.first().map(String::as_str) != Some("t") {
            return Err(ViewError::input(
                path,
                "line 1: the first column must be 't' (a timeseries.csv written by iorac run)",
            ));
        }
        let mut columns: Vec<Vec<f64>> = names.iter().map(|_| Vec::new()).collect();
        for (i, line) in lines.enumerate() {
            let number = i + 2;
            let line = line.map_err(|e| {
                ViewError::input(path, format!("line {number}: cannot read the file: {e}"))
            })?;
            if line.is_empty() {
                continue;
            }
            let mut count = 0;
            for (k, field) in line.split(',').enumerate() {
                let Some(column) = columns.get_mut(k) else {
                    count = k + 1;
                    continue;
                };
                let value: f64 = field.trim().parse().map_err(|_| {
                    ViewError::input(
                        path,
                        format!(
                            "line {number}, column '{}': '{field}' is not a number (numbers, \
                             NaN and inf are allowed)",
                            names[k]
                        ),
                    )
                })?;
                column.push(value);
                count = k + 1;
            }
            if count != names.len() {
                return Err(ViewError::input(
                    path,
                    format!(
                        "line {number}: {count} fields, the header names {} columns",
                        names.len()
                    ),
                ));
            }
        }
        Self::new(names, columns)
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Column names in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The column named `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// The column named `name`, or an error naming it and what the series holds.
    pub fn require(&self, name: &str) -> Result<&[f64]> {
        self.column(name).ok_or_else(|| {
            ViewError::data(
                format!("time series column '{name}'"),
                format!(
                    "missing; the time series has {} columns, from '{}' to '{}' (is it the \
                     output of this scenario?)",
                    self.names.len(),
                    self.names.first().map_or("", String::as_str),
                    self.names.last().map_or("", String::as_str)
                ),
            )
        })
    }

    /// The columns named `names`, in order, or an error naming the first one missing.
    pub fn require_all<I: IntoIterator<Item = String>>(&self, names: I) -> Result<Vec<&[f64]>> {
        names.into_iter().map(|n| self.require(&n)).collect()
    }

    /// The times `t` (s).
    pub fn times(&self) -> Result<&[f64]> {
        self.require("t")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("iorac-view-ts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn a_csv_reads_back_exactly_with_nan() {
        let path = temp("ok.csv", "t,a.q.x\n0.0,0.1\n0.002,NaN\n0.004,-2.5e-7\n");
        let ts = TimeSeries::read_csv(&path).unwrap();
        assert_eq!(ts.len(), 3);
        assert_eq!(ts.times().unwrap(), &[0.0, 0.002, 0.004]);
        let x = ts.column("a.q.x").unwrap();
        assert_eq!(x[0], 0.1);
        assert!(x[1].is_nan());
        assert_eq!(x[2], -2.5e-7);
        assert!(ts.column("missing").is_none());
        let e = ts.require("b.q.x").unwrap_err().to_string();
        assert!(e.contains("'b.q.x'") && e.contains("missing"), "{e}");
    }

    #[test]
    fn malformed_csv_lines_are_errors_naming_line_and_column() {
        let path = temp("bad.csv", "t,a\n0.0,1.0\n0.1,abc\n");
        let e = TimeSeries::read_csv(&path).unwrap_err().to_string();
        assert!(
            e.contains("line 3, column 'a'") && e.contains("'abc'"),
            "{e}"
        );
        let path = temp("short.csv", "t,a\n0.0\n");
        let e = TimeSeries::read_csv(&path).unwrap_err().to_string();
        assert!(
            e.contains("line 2: 1 fields") && e.contains("2 columns"),
            "{e}"
        );
        let path = temp("notime.csv", "x,a\n0.0,1.0\n");
        let e = TimeSeries::read_csv(&path).unwrap_err().to_string();
        assert!(e.contains("first column must be 't'"), "{e}");
    }
}
