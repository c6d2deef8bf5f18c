//! Allocation-free matrix products of the constrained dynamics.

use super::*;

// ---------------------------------------------------------------------------------------
// Allocation-free products (nalgebra hands large dynamic products to a packing GEMM that
// allocates).

/// `out = a b` (shapes must agree).
pub(crate) fn mul_into(a: &DMatrix<f64>, b: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    debug_assert!(a.ncols() == b.nrows() && out.nrows() == a.nrows() && out.ncols() == b.ncols());
    let (rows, inner) = (a.nrows(), a.ncols());
    out.fill(0.0);
    if rows == 0 || inner == 0 {
        return;
    }
    let (a, b, out) = (a.as_slice(), b.as_slice(), out.as_mut_slice());
    for (b_column, out_column) in b.chunks_exact(inner).zip(out.chunks_exact_mut(rows)) {
        for (k, &bkj) in b_column.iter().enumerate() {
            if bkj != 0.0 {
                let a_column = &a[k * rows..(k + 1) * rows];
                for (o, &x) in out_column.iter_mut().zip(a_column) {
                    *o += x * bkj;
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
