//! Allocation-free matrix products of the constrained dynamics.

use super::*;

// ---------------------------------------------------------------------------------------
// Allocation-free products (nalgebra hands large dynamic products to a packing GEMM that
// allocates).

/// `out = a b` (shapes must agree).
pub(crate) fn mul_into(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    debug_assert!(a.ncols() == b.nrows() && out.nrows() == a.nrows() && out.ncols() == b.ncols());
    out.fill(0.0);
    for j in 0..b.ncols() {
        for k in 0..a.ncols() {
            let bkj = b[(k, j)];
            if bkj != 0.0 {
                for i in 0..a.nrows() {
                    out[(i, j)] += a[(i, k)] * bkj;
                }
            }
        }
    }
}

/// `out = a^T b` (shapes must agree); `b` and `out` may be column vectors.
pub(crate) fn tr_mul_into<C1, C2>(
    a: &DMatrix<f64>,
    b: &nalgebra::Matrix<f64, nalgebra::Dyn, C1, nalgebra::VecStorage<f64, nalgebra::Dyn, C1>>,
    out: &mut nalgebra::Matrix<
        f64,
        nalgebra::Dyn,
        C2,
        nalgebra::VecStorage<f64, nalgebra::Dyn, C2>,
    >,
) where
    C1: nalgebra::Dim,
    C2: nalgebra::Dim,
{
    debug_assert!(a.nrows() == b.nrows() && out.nrows() == a.ncols() && out.ncols() == b.ncols());
    for j in 0..b.ncols() {
        for i in 0..a.ncols() {
            out[(i, j)] = a.column(i).dot(&b.column(j));
        }
    }
}
