//! Small dense linear-algebra helpers: symmetry and positive-definiteness checks.

use nalgebra::DMatrix;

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
