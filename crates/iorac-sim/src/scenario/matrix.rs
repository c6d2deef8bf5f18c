//! Matrices in scenario files: a number `s` (`s I`), a list (the diagonal) or a list of
//! rows (the full matrix).

use nalgebra::{DMatrix, DVector};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};

/// A matrix in a scenario: a number `s` (`s I`), a list (diagonal) or a list of rows.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum MatrixSpec {
    /// `s I`.
    Scalar(f64),
    /// `diag(d)`.
    Diagonal(Vec<f64>),
    /// Rows.
    Full(Vec<Vec<f64>>),
}

impl<'de> Deserialize<'de> for MatrixSpec {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct MatrixVisitor;
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Entry {
            Number(f64),
            Row(Vec<f64>),
        }
        impl<'de> Visitor<'de> for MatrixVisitor {
            type Value = MatrixSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number (times the identity), a list of numbers (the diagonal) or a list of rows")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<MatrixSpec, E> {
                Ok(MatrixSpec::Scalar(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<MatrixSpec, E> {
                Ok(MatrixSpec::Scalar(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<MatrixSpec, E> {
                Ok(MatrixSpec::Scalar(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<MatrixSpec, A::Error> {
                let mut numbers = Vec::new();
                let mut rows = Vec::new();
                while let Some(e) = seq.next_element::<Entry>()? {
                    match e {
                        Entry::Number(x) => numbers.push(x),
                        Entry::Row(r) => rows.push(r),
                    }
                }
                match (numbers.is_empty(), rows.is_empty()) {
                    (_, true) => Ok(MatrixSpec::Diagonal(numbers)),
                    (true, false) => Ok(MatrixSpec::Full(rows)),
                    (false, false) => Err(de::Error::custom(
                        "a matrix is either a list of numbers (the diagonal) or a list of rows, not a mix",
                    )),
                }
            }
        }
        deserializer.deserialize_any(MatrixVisitor)
    }
}

impl MatrixSpec {
    /// The matrix with `cols` columns (square unless given as full rows).
    pub fn to_matrix(&self, cols: usize) -> Result<DMatrix<f64>, String> {
        let m = match self {
            MatrixSpec::Scalar(s) => DMatrix::from_diagonal_element(cols, cols, *s),
            MatrixSpec::Diagonal(d) => {
                if d.len() != cols {
                    return Err(format!(
                        "the diagonal has {} entries, expected {cols}",
                        d.len()
                    ));
                }
                DMatrix::from_diagonal(&DVector::from_column_slice(d))
            }
            MatrixSpec::Full(rows) => {
                if rows.is_empty() {
                    return Err("the matrix has no rows".into());
                }
                if let Some((i, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != cols) {
                    return Err(format!("row {i} has {} entries, expected {cols}", r.len()));
                }
                DMatrix::from_fn(rows.len(), cols, |i, j| rows[i][j])
            }
        };
        if let Some(x) = m.iter().find(|x| !x.is_finite()) {
            return Err(format!("holds {x}; all entries must be finite"));
        }
        Ok(m)
    }
}
