//! numpy arrays in and out: a state or a batch of states in, matrices (batched) out.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayDyn, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// An argument given as anything numpy converts to `float64`.
pub type ArrayArg<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// One vector of length `n` or a batch of them (`(N, n)`), copied row-major.
pub struct Batch {
    pub data: Vec<f64>,
    pub rows: usize,
    pub batched: bool,
    pub n: usize,
}

impl Batch {
    /// Row `k`.
    pub fn row(&self, k: usize) -> &[f64] {
        &self.data[k * self.n..(k + 1) * self.n]
    }
}

/// Reads `name` as a vector of length `n` or an `(N, n)` batch.
pub fn batch(name: &str, a: &ArrayArg<'_>, n: usize) -> PyResult<Batch> {
    let shape = a.shape().to_vec();
    let (rows, batched) = match shape.as_slice() {
        [len] if *len == n => (1, false),
        [rows, len] if *len == n => (*rows, true),
        _ => {
            return Err(PyValueError::new_err(format!(
                "{name} has shape {shape:?}, expected ({n},) or (N, {n})"
            )))
        }
    };
    let view = a.as_array();
    let data = match view.as_slice() {
        Some(s) => s.to_vec(),
        None => view.iter().copied().collect(),
    };
    Ok(Batch {
        data,
        rows,
        batched,
        n,
    })
}

/// An optional batch argument: `default(k)` fills row `k` when absent.
pub fn batch_or(
    name: &str,
    a: Option<&ArrayArg<'_>>,
    n: usize,
    like: &Batch,
    default: impl Fn(usize) -> Vec<f64>,
) -> PyResult<Batch> {
    match a {
        Some(a) => {
            let b = batch(name, a, n)?;
            if b.batched != like.batched || b.rows != like.rows {
                return Err(PyValueError::new_err(format!(
                    "{name} has {} state(s), the first argument {}",
                    b.rows, like.rows
                )));
            }
            Ok(b)
        }
        None => Ok(Batch {
            data: (0..like.rows).flat_map(default).collect(),
            rows: like.rows,
            batched: like.batched,
            n,
        }),
    }
}

/// The states `(q, qdot, v, a)` of the Slotine-Li terms: `v` defaults to `qdot`, `a` to
/// zeros; all with the same number of states.
pub fn slotine_li_states(
    n: usize,
    q: &ArrayArg<'_>,
    qdot: &ArrayArg<'_>,
    v: Option<&ArrayArg<'_>>,
    a: Option<&ArrayArg<'_>>,
) -> PyResult<[Batch; 4]> {
    let q = batch("q", q, n)?;
    let qdot = batch("qdot", qdot, n)?;
    same_rows(&q, &[("qdot", &qdot)])?;
    let v = batch_or("v", v, n, &q, |k| qdot.row(k).to_vec())?;
    let a = batch_or("a", a, n, &q, |_| vec![0.0; n])?;
    Ok([q, qdot, v, a])
}

/// Checks that the batches have the same number of states as `first`.
pub fn same_rows(first: &Batch, others: &[(&str, &Batch)]) -> PyResult<()> {
    for (name, b) in others {
        if b.rows != first.rows || b.batched != first.batched {
            return Err(PyValueError::new_err(format!(
                "{name} has {} state(s), the first argument {}",
                b.rows, first.rows
            )));
        }
    }
    Ok(())
}

/// A vector argument of exactly length `n` (no batch), as a contiguous copy.
pub fn vector(name: &str, a: &ArrayArg<'_>, n: usize) -> PyResult<Vec<f64>> {
    let b = batch(name, a, n)?;
    if b.batched {
        return Err(PyValueError::new_err(format!(
            "{name} must be one vector of length {n}, got shape ({}, {n})",
            b.rows
        )));
    }
    Ok(b.data)
}

/// Collects per-state blocks of shape `shape` into an array of shape `shape` (one state)
/// or `(N, *shape)`.
pub struct Stack {
    data: Vec<f64>,
    shape: Vec<usize>,
    rows: usize,
    batched: bool,
}

impl Stack {
    pub fn new(like: &Batch, shape: &[usize]) -> Self {
        let size: usize = shape.iter().product();
        Self {
            data: Vec::with_capacity(size * like.rows),
            shape: shape.to_vec(),
            rows: like.rows,
            batched: like.batched,
        }
    }

    /// Appends a matrix (row-major in the output).
    pub fn push_matrix(&mut self, m: &nalgebra::DMatrix<f64>) {
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                self.data.push(m[(i, j)]);
            }
        }
    }

    /// Appends values in order.
    pub fn push(&mut self, values: &[f64]) {
        self.data.extend_from_slice(values);
    }

    pub fn into_py<'py>(self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let mut shape = self.shape;
        if self.batched {
            shape.insert(0, self.rows);
        }
        let array = ArrayD::from_shape_vec(IxDyn(&shape), self.data)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(array.into_pyarray(py))
    }
}

/// A matrix as a 2-D array.
pub fn matrix<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> Bound<'py, PyArrayDyn<f64>> {
    let array = ArrayD::from_shape_fn(IxDyn(&[m.nrows(), m.ncols()]), |ix| m[(ix[0], ix[1])]);
    array.into_pyarray(py)
}

/// A vector as a 1-D array.
pub fn vector_out<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, numpy::PyArray1<f64>> {
    numpy::PyArray1::from_slice(py, v)
}
