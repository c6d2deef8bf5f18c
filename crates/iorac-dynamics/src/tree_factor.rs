//! The sparse `M = L^T D L` factorisation of the joint-space inertia matrix of a tree
//! (Featherstone, "Efficient factorization of the joint-space inertia matrix for branched
//! kinematic trees", IJRR 2005; "Rigid Body Dynamics Algorithms", 2008, Sec. 6.5): `L` is
//! unit lower triangular with the sparsity of `M` itself (entry `(i, j)` only for `j` a
//! coordinate supporting `i`), so the factorisation costs O(n d^2) and a solve O(n d)
//! (`d` the depth of the tree) instead of O(n^3) and O(n^2), with no fill-in.

use nalgebra::DMatrix;

use crate::error::{check_len, DynamicsError, Result};
use crate::model::Model;

/// Factorises the inertia matrix `m` of `model` (full, symmetric) in place: its strict lower
/// triangle becomes `L` (within the tree's sparsity), its diagonal `D`. A pivot `D_k <= 0`
/// (or not finite) is [`DynamicsError::SingularInertia`]. No allocation.
pub fn tree_factor_in_place(model: &Model, m: &mut DMatrix<f64>) -> Result<()> {
    let n = model.nq();
    check_len("inertia matrix rows", m.nrows(), n)?;
    check_len("inertia matrix columns", m.ncols(), n)?;
    let parent = &model.coordinate_parent;
    let a = m.as_mut_slice();
    // Entry (row r, column c) is a[c * n + r].
    for k in (0..n).rev() {
        let d = a[k * n + k];
        if d <= 0.0 || !d.is_finite() {
            return Err(DynamicsError::SingularInertia { pivot: k, value: d });
        }
        let mut i = parent[k];
        while let Some(row) = i {
            let factor = a[row * n + k] / d;
            let mut j = Some(row);
            while let Some(column) = j {
                a[column * n + row] -= factor * a[column * n + k];
                j = parent[column];
            }
            a[row * n + k] = factor;
            i = parent[row];
        }
    }
    Ok(())
}

/// Solves `M x = b` in place (`x` holds `b` on entry) with the factor of
/// [`tree_factor_in_place`]: `L^T z = b`, `y = D^-1 z`, `L x = y`. No allocation; `x` must
/// have `model.nq()` entries.
pub fn tree_solve_in_place(model: &Model, factor: &DMatrix<f64>, x: &mut [f64]) {
    let n = model.nq();
    let a = factor.as_slice();
    // The coordinates supporting coordinate i (root first, i last) are a slice of the
    // model; walking it avoids chasing parents one load at a time.
    let ancestors = |i: usize| {
        let chain = &model.support[model.coordinate_body[i]];
        &chain[..chain.len() - 1]
    };
    for i in (0..n).rev() {
        let xi = x[i];
        let row = &a[i..];
        for &column in ancestors(i).iter().rev() {
            x[column] -= row[column * n] * xi;
        }
    }
    for i in 0..n {
        x[i] /= a[i * n + i];
    }
    for i in 0..n {
        let mut s = x[i];
        let row = &a[i..];
        for &column in ancestors(i).iter().rev() {
            s -= row[column * n] * x[column];
        }
        x[i] = s;
    }
}

/// Solves `M X = B` for `width` right-hand sides at once, in place, with the factor of
/// [`tree_factor_in_place`]. `x` holds `B` by coordinate: entry (coordinate `i`, right-hand
/// side `j`) at `x[i * width + j]` (`B^T` column-major, e.g. a Jacobian `J` for `B = J^T`),
/// and receives `X` in the same layout. For each right-hand side the arithmetic of
/// [`tree_solve_in_place`] operation for operation (the same numbers), with one walk of the
/// tree's sparsity for all of them and contiguous updates of the `width` entries of a
/// coordinate. No allocation.
pub fn tree_solve_many_in_place(
    model: &Model,
    factor: &DMatrix<f64>,
    x: &mut [f64],
    width: usize,
) -> Result<()> {
    let n = model.nq();
    check_len("inertia factor rows", factor.nrows(), n)?;
    check_len("inertia factor columns", factor.ncols(), n)?;
    check_len("right-hand sides of the tree solve", x.len(), n * width)?;
    let a = factor.as_slice();
    let ancestors = |i: usize| {
        let chain = &model.support[model.coordinate_body[i]];
        &chain[..chain.len() - 1]
    };
    // L^T Z = B: from the leaves, each coordinate's entries scaled into its ancestors'.
    for i in (0..n).rev() {
        let (head, tail) = x.split_at_mut(i * width);
        let xi = &tail[..width];
        let row = &a[i..];
        for &column in ancestors(i).iter().rev() {
            let l = row[column * n];
            let target = &mut head[column * width..(column + 1) * width];
            for (t, &v) in target.iter_mut().zip(xi) {
                *t -= l * v;
            }
        }
    }
    // Y = D^-1 Z.
    for (i, block) in x.chunks_exact_mut(width.max(1)).enumerate().take(n) {
        let d = a[i * n + i];
        for v in block {
            *v /= d;
        }
    }
    // L X = Y: from the root.
    for i in 0..n {
        let (head, tail) = x.split_at_mut(i * width);
        let xi = &mut tail[..width];
        let row = &a[i..];
        for &column in ancestors(i).iter().rev() {
            let l = row[column * n];
            let source = &head[column * width..(column + 1) * width];
            for (t, &v) in xi.iter_mut().zip(source) {
                *t -= l * v;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{inertia_matrix, BodySpec, Data, ModelBuilder, Pose, SpatialInertia};
    use nalgebra::{DVector, Matrix3, Vector3};

    /// A branched tree: a trunk of two joints carrying two arms of two joints each.
    fn tree() -> Model {
        let inertia = SpatialInertia::from_com(
            1.5,
            Vector3::new(0.05, -0.02, 0.2),
            Matrix3::new(0.02, 0.001, 0.0, 0.001, 0.025, 0.002, 0.0, 0.002, 0.015),
        );
        let place = Pose::new(
            nalgebra::Rotation3::from_euler_angles(0.2, -0.1, 0.4).into_inner(),
            Vector3::new(0.1, 0.0, 0.3),
        );
        let mut b = ModelBuilder::new();
        let axes = [
            Vector3::z(),
            Vector3::y(),
            Vector3::x(),
            Vector3::new(0.0, 0.6, 0.8),
        ];
        let parents = [
            None,
            Some("b0"),
            Some("b1"),
            Some("b2"),
            Some("b1"),
            Some("b4"),
        ];
        for (i, p) in parents.iter().enumerate() {
            b.add_body(BodySpec::revolute(
                &format!("b{i}"),
                *p,
                place,
                axes[i % 4],
                inertia,
            ))
            .unwrap();
        }
        b.build()
    }

    #[test]
    fn factor_solves_like_the_dense_matrix() {
        let model = tree();
        let mut data = Data::new(&model);
        let q = [0.3, -0.7, 1.1, 0.2, -0.4, 0.9];
        let m = inertia_matrix(&model, &mut data, &q).unwrap().clone();
        let mut factor = m.clone();
        tree_factor_in_place(&model, &mut factor).unwrap();
        // entries outside the tree's sparsity stay zero: coordinates 2 and 4 are on
        // different arms
        assert_eq!(factor[(4, 2)], 0.0);
        let b = DVector::from_column_slice(&[1.0, -2.0, 0.5, 3.0, -1.0, 0.25]);
        let mut x = b.clone();
        tree_solve_in_place(&model, &factor, x.as_mut_slice());
        let residual = (&m * &x - &b).amax();
        assert!(residual < 1e-12, "residual {residual}");
    }

    /// Many right-hand sides at once: the numbers of one solve each, bit for bit.
    #[test]
    fn many_right_hand_sides_solve_like_one_each() {
        let model = tree();
        let mut data = Data::new(&model);
        let q = [0.3, -0.7, 1.1, 0.2, -0.4, 0.9];
        let mut factor = inertia_matrix(&model, &mut data, &q).unwrap().clone();
        tree_factor_in_place(&model, &mut factor).unwrap();
        let width = 3;
        let b = DMatrix::from_fn(width, 6, |j, i| {
            (i as f64 + 1.0) * 0.7 - j as f64 * 1.3 + 0.1
        });
        let mut x = b.clone();
        tree_solve_many_in_place(&model, &factor, x.as_mut_slice(), width).unwrap();
        for j in 0..width {
            let mut one: Vec<f64> = (0..6).map(|i| b[(j, i)]).collect();
            tree_solve_in_place(&model, &factor, &mut one);
            for i in 0..6 {
                assert_eq!(
                    x[(j, i)].to_bits(),
                    one[i].to_bits(),
                    "rhs {j}, coordinate {i}"
                );
            }
        }
        assert!(tree_solve_many_in_place(&model, &factor, &mut [0.0; 5], 1).is_err());
    }

    #[test]
    fn indefinite_matrix_is_an_error() {
        let model = tree();
        let mut m = DMatrix::identity(6, 6);
        m[(3, 3)] = -1.0;
        assert!(matches!(
            tree_factor_in_place(&model, &mut m),
            Err(DynamicsError::SingularInertia { pivot: 3, .. })
        ));
    }
}
