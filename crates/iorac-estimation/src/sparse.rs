//! Products `A B` and `B Aᵀ` of a dense matrix `B` with a mostly-zero fixed-size matrix
//! `A` whose non-zero pattern is found at run time ([`RowPattern`]); each entry is summed
//! over the non-zero terms in ascending order, as nalgebra's dense product sums all terms.
//!
//! The EKF step of [`crate::ekf`] uses them for `F_x P F_xᵀ`, `F_v Q F_vᵀ`, `H_x P⁻ H_xᵀ`,
//! `H_w R H_wᵀ` and `P⁻ H_xᵀ`: most states of the WKI model are constant parameters
//! (identity rows of `F_x`) and the residual rows touch few states, so these products cost
//! a fraction of the dense ones. A skipped term is an exact zero times a finite number, so
//! for finite inputs the result equals the dense product (to the sign of a zero entry).

use nalgebra::SMatrix;

/// Column indices of the non-zero entries of each row of an `R × C` matrix, ascending
/// (fixed capacity: building or updating it never allocates).
#[derive(Clone, Debug)]
pub struct RowPattern<const R: usize, const C: usize> {
    len: [usize; R],
    columns: [[usize; C]; R],
}

/// Two patterns are equal when they list the same columns in every row.
impl<const R: usize, const C: usize> PartialEq for RowPattern<R, C> {
    fn eq(&self, other: &Self) -> bool {
        (0..R).all(|i| self.row(i) == other.row(i))
    }
}

impl<const R: usize, const C: usize> Eq for RowPattern<R, C> {}

impl<const R: usize, const C: usize> Default for RowPattern<R, C> {
    fn default() -> Self {
        Self {
            len: [0; R],
            columns: [[0; C]; R],
        }
    }
}

impl<const R: usize, const C: usize> RowPattern<R, C> {
    /// The pattern of `a` (entries that compare unequal to 0; NaN counts as non-zero).
    pub fn of(a: &SMatrix<f64, R, C>) -> Self {
        let mut pattern = Self::default();
        pattern.update(a);
        pattern
    }

    /// Replaces the pattern by that of `a`.
    pub fn update(&mut self, a: &SMatrix<f64, R, C>) {
        self.len = [0; R];
        for j in 0..C {
            for i in 0..R {
                if a[(i, j)] != 0.0 {
                    self.columns[i][self.len[i]] = j;
                    self.len[i] += 1;
                }
            }
        }
    }

    /// Every entry (the pattern of a matrix without zeros).
    pub fn full() -> Self {
        Self {
            len: [C; R],
            columns: [std::array::from_fn(|j| j); R],
        }
    }

    /// Replaces the pattern by that of `a` read at the entries of `structure` only: the
    /// same pattern as [`RowPattern::update`] when `a` is zero outside `structure`.
    pub fn update_within(&mut self, a: &SMatrix<f64, R, C>, structure: &RowPattern<R, C>) {
        for i in 0..R {
            let mut len = 0;
            for &j in structure.row(i) {
                if a[(i, j)] != 0.0 {
                    self.columns[i][len] = j;
                    len += 1;
                }
            }
            self.len[i] = len;
        }
    }

    /// Sets the entries of this pattern in `a` to zero.
    pub fn clear_entries(&self, a: &mut SMatrix<f64, R, C>) {
        for i in 0..R {
            for &j in self.row(i) {
                a[(i, j)] = 0.0;
            }
        }
    }

    /// The columns of the non-zero entries of row `i`, ascending.
    pub fn row(&self, i: usize) -> &[usize] {
        &self.columns[i][..self.len[i]]
    }

    /// Number of non-zero entries.
    pub fn count(&self) -> usize {
        self.len.iter().sum()
    }
}

/// `out = A B` for `A` with the row pattern `pattern`:
/// `out[i, j] = Σ_{k ∈ nz(A_i)} A[i, k] B[k, j]`, `k` ascending (row `i` of `out` is a
/// combination of the rows of `B`; an empty row of `A` gives a zero row).
pub fn sparse_times_dense<const R: usize, const K: usize, const C: usize>(
    a: &SMatrix<f64, R, K>,
    pattern: &RowPattern<R, K>,
    b: &SMatrix<f64, K, C>,
    out: &mut SMatrix<f64, R, C>,
) {
    // Column-major storage: row i of `out` is out[i], out[i + R], ..; row k of `B` is
    // b[k], b[k + K], ...
    let b = b.as_slice();
    let out = out.as_mut_slice();
    for i in 0..R {
        let Some((&first, rest)) = pattern.row(i).split_first() else {
            for j in 0..C {
                out[i + j * R] = 0.0;
            }
            continue;
        };
        let a_ik = a[(i, first)];
        for j in 0..C {
            out[i + j * R] = a_ik * b[first + j * K];
        }
        for &k in rest {
            let a_ik = a[(i, k)];
            for j in 0..C {
                out[i + j * R] += a_ik * b[k + j * K];
            }
        }
    }
}

/// `out = B Aᵀ` for `A` with the row pattern `pattern`:
/// `out[:, j] = Σ_{k ∈ nz(A_j)} A[j, k] B[:, k]`, `k` ascending.
pub fn dense_times_sparse_transpose<const R: usize, const K: usize, const C: usize>(
    b: &SMatrix<f64, R, K>,
    a: &SMatrix<f64, C, K>,
    pattern: &RowPattern<C, K>,
    out: &mut SMatrix<f64, R, C>,
) {
    let b = b.as_slice();
    for (j, out_j) in out.as_mut_slice().chunks_exact_mut(R).enumerate() {
        out_j.fill(0.0);
        for &k in pattern.row(j) {
            let a_jk = a[(j, k)];
            for (o, &b_ik) in out_j.iter_mut().zip(&b[k * R..(k + 1) * R]) {
                *o += a_jk * b_ik;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_rng::TestRng;

    /// A matrix with about `density` of its entries non-zero, some rows identity rows and
    /// some rows empty.
    fn sparse<const R: usize, const C: usize>(
        rng: &mut TestRng,
        density: f64,
    ) -> SMatrix<f64, R, C> {
        let mut a = SMatrix::<f64, R, C>::zeros();
        for i in 0..R {
            match i % 4 {
                0 if i < C => a[(i, i)] = 1.0,
                1 => {}
                _ => {
                    for j in 0..C {
                        if (rng.next() + 1.0) * 0.5 < density {
                            a[(i, j)] = rng.next();
                        }
                    }
                }
            }
        }
        a
    }

    fn dense<const R: usize, const C: usize>(rng: &mut TestRng) -> SMatrix<f64, R, C> {
        SMatrix::from_fn(|_, _| rng.next())
    }

    #[test]
    fn pattern_lists_the_non_zero_columns_of_each_row_in_order() {
        let a = nalgebra::Matrix3x4::new(
            0.0, 2.0, 0.0, -1.0, //
            0.0, 0.0, 0.0, 0.0, //
            5.0, 0.0, 3.0, 0.0,
        );
        let p = RowPattern::of(&a);
        assert_eq!(p.row(0), &[1, 3]);
        assert_eq!(p.row(1), &[] as &[usize]);
        assert_eq!(p.row(2), &[0, 2]);
        assert_eq!(p.count(), 4);
        let mut q = p.clone();
        q.update(&nalgebra::Matrix3x4::zeros());
        assert_eq!(q.count(), 0);
    }

    #[test]
    fn structured_products_equal_the_dense_products() {
        let mut rng = TestRng(7);
        for density in [0.0, 0.2, 0.5, 1.0] {
            let a: SMatrix<f64, 8, 17> = sparse(&mut rng, density);
            let f: SMatrix<f64, 17, 17> = sparse(&mut rng, density);
            let p: SMatrix<f64, 17, 17> = dense(&mut rng);
            let b: SMatrix<f64, 8, 17> = dense(&mut rng);
            let pattern_a = RowPattern::of(&a);
            let pattern_f = RowPattern::of(&f);

            let mut fp = SMatrix::<f64, 17, 17>::zeros();
            sparse_times_dense(&f, &pattern_f, &p, &mut fp);
            assert_eq!(fp, f * p);
            let mut fpft = SMatrix::<f64, 17, 17>::zeros();
            dense_times_sparse_transpose(&fp, &f, &pattern_f, &mut fpft);
            assert_eq!(fpft, f * p * f.transpose());

            let mut ap = SMatrix::<f64, 8, 17>::zeros();
            sparse_times_dense(&a, &pattern_a, &p, &mut ap);
            assert_eq!(ap, a * p);
            let mut pat = SMatrix::<f64, 17, 8>::zeros();
            dense_times_sparse_transpose(&p, &a, &pattern_a, &mut pat);
            assert_eq!(pat, p * a.transpose());
            let mut bat = SMatrix::<f64, 8, 8>::zeros();
            dense_times_sparse_transpose(&b, &a, &pattern_a, &mut bat);
            assert_eq!(bat, b * a.transpose());
        }
    }

    #[test]
    fn pattern_within_a_structure_equals_the_full_scan_when_zero_outside_it() {
        let mut rng = TestRng(9);
        for density in [0.0, 0.3, 0.7, 1.0] {
            let structure_mask: SMatrix<f64, 8, 17> = sparse(&mut rng, density);
            let structure = RowPattern::of(&structure_mask);
            // Values on the structure, some of them exact zeros; zero elsewhere.
            let mut a = SMatrix::<f64, 8, 17>::zeros();
            for i in 0..8 {
                for &j in structure.row(i) {
                    let x = rng.next();
                    a[(i, j)] = if x > 0.5 { 0.0 } else { x };
                }
            }
            let mut within = RowPattern::full();
            within.update_within(&a, &structure);
            assert_eq!(within, RowPattern::of(&a));
            let mut cleared = a;
            structure.clear_entries(&mut cleared);
            assert_eq!(cleared, SMatrix::<f64, 8, 17>::zeros());
        }
        let full = RowPattern::<3, 4>::full();
        assert_eq!(full.row(2), &[0, 1, 2, 3]);
        assert_eq!(full, RowPattern::of(&SMatrix::<f64, 3, 4>::repeat(1.0)));
    }

    #[test]
    fn a_structure_that_misses_an_entry_misses_it_in_the_pattern() {
        // The structure must contain every entry that can be non-zero.
        let a = nalgebra::Matrix2::new(1.0, 2.0, 0.0, 3.0);
        let structure = RowPattern::of(&nalgebra::Matrix2::new(1.0, 0.0, 0.0, 1.0));
        let mut within = RowPattern::full();
        within.update_within(&a, &structure);
        assert_ne!(within, RowPattern::of(&a));
    }

    #[test]
    fn a_stale_pattern_gives_a_different_product() {
        // The products read only the listed entries: the pattern must be current.
        let mut rng = TestRng(8);
        let f: SMatrix<f64, 6, 6> = sparse(&mut rng, 0.5);
        let p: SMatrix<f64, 6, 6> = dense(&mut rng);
        let stale = RowPattern::of(&SMatrix::<f64, 6, 6>::identity());
        let mut out = SMatrix::<f64, 6, 6>::zeros();
        sparse_times_dense(&f, &stale, &p, &mut out);
        assert_ne!(out, f * p);
    }
}
