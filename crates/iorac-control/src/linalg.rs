//! Small dense linear-algebra helpers: positive-definiteness checks and allocation-free
//! symmetric solves.

use nalgebra::{DMatrix, DVector};

/// Smallest eigenvalue of the symmetric part of `m` and its asymmetry `|m - m^T| / |m|`.
pub fn symmetric_check(m: &DMatrix<f64>) -> (f64, f64) {
    let asym = (m - m.transpose()).norm() / m.norm().max(f64::MIN_POSITIVE);
    let sym = (m + m.transpose()) * 0.5;
    let min_eig = sym.symmetric_eigen().eigenvalues.min();
    (min_eig, asym)
}

/// Whether `m` is square, symmetric (to 1e-12 relative) and positive definite.
pub fn is_spd(m: &DMatrix<f64>) -> bool {
    m.is_square() && m.nrows() > 0 && m.iter().all(|x| x.is_finite()) && {
        let (e, a) = symmetric_check(m);
        e > 0.0 && a <= 1e-12
    }
}

/// Solves `A x = b` for symmetric positive-definite `A` using the workspace `l` (same size
/// as `A`) for the factor; `b` is overwritten with `x`. Returns false if `A` is not PD.
pub fn spd_solve_in_place(a: &DMatrix<f64>, l: &mut DMatrix<f64>, b: &mut DVector<f64>) -> bool {
    l.copy_from(a);
    if iorac_dynamics::cholesky_in_place(l).is_err() {
        return false;
    }
    iorac_dynamics::cholesky_solve_in_place(l, b);
    true
}
