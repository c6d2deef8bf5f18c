//! Which entries of the parameter Jacobian `J_p` (n_p x n_q) the parameter blocks write,
//! fixed when a plant view is built: a body block writes its rows in every column, a
//! damping row only the column of its coordinate, a BMFLC channel's rows only the column of
//! the channel's coordinate. Every other entry of `J_p` is zero at every state.
//!
//! The reduced plant view keeps its full-coordinate `J_p` zero outside the pattern (the
//! evaluation writes only the pattern, so nothing has to be cleared at each step) and forms
//! `J_p T` from the pattern's entries only ([`JacobianPattern::times`]), with the result of
//! the dense product bit for bit.

use std::ops::Range;

use crate::blocks::ParameterBlock;

/// The entries of an `rows x columns` column-major matrix that may be non-zero: per column,
/// ascending disjoint row ranges (adjacent ranges merged).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct JacobianPattern {
    rows: usize,
    columns: usize,
    /// The row ranges of every column, column after column.
    ranges: Vec<Range<usize>>,
    /// Column c's ranges are `ranges[column_starts[c]..column_starts[c + 1]]`.
    column_starts: Vec<usize>,
}

impl JacobianPattern {
    /// The entries of `J_p` (n_p = `rows` x n_q = `columns`) that `blocks` (parameters from
    /// `offsets`) write; see [`crate::TreePlant`]'s evaluation. A block coordinate out of
    /// range is left out (the blocks are validated against the model before this is built).
    pub(crate) fn of_blocks(
        blocks: &[ParameterBlock],
        offsets: &[usize],
        rows: usize,
        columns: usize,
    ) -> Self {
        let mut written = vec![false; rows * columns];
        let mut mark = |row: usize, column: usize| {
            if row < rows && column < columns {
                written[row + column * rows] = true;
            }
        };
        for (block, &offset) in blocks.iter().zip(offsets) {
            match block {
                ParameterBlock::RigidBody { .. }
                | ParameterBlock::PaperBody { .. }
                | ParameterBlock::PaperBodyFullInertia { .. } => {
                    for column in 0..columns {
                        for row in offset..offset + block.len() {
                            mark(row, column);
                        }
                    }
                }
                ParameterBlock::JointDamping { coordinates, .. } => {
                    for (k, &column) in coordinates.iter().enumerate() {
                        mark(offset + k, column);
                    }
                }
                ParameterBlock::Bmflc {
                    coordinates,
                    frequencies,
                    ..
                } => {
                    let per_channel = 2 * frequencies.len();
                    for (channel, &column) in coordinates.iter().enumerate() {
                        let first = offset + channel * per_channel;
                        for row in first..first + per_channel {
                            mark(row, column);
                        }
                    }
                }
            }
        }
        Self::from_mask(rows, columns, &written)
    }

    /// The pattern of the `true` entries of a column-major `rows x columns` mask.
    pub(crate) fn from_mask(rows: usize, columns: usize, mask: &[bool]) -> Self {
        let mut ranges = Vec::new();
        let mut column_starts = Vec::with_capacity(columns + 1);
        column_starts.push(0);
        for column in mask.chunks_exact(rows.max(1)).take(columns) {
            let mut row = 0;
            while row < rows {
                if column[row] {
                    let start = row;
                    while row < rows && column[row] {
                        row += 1;
                    }
                    ranges.push(start..row);
                } else {
                    row += 1;
                }
            }
            column_starts.push(ranges.len());
        }
        // A mask without rows has empty columns.
        column_starts.resize(columns + 1, ranges.len());
        Self {
            rows,
            columns,
            ranges,
            column_starts,
        }
    }

    /// The row ranges of column `column`, ascending.
    pub(crate) fn column(&self, column: usize) -> &[Range<usize>] {
        &self.ranges[self.column_starts[column]..self.column_starts[column + 1]]
    }

    /// Whether entry `(row, column)` is in the pattern.
    #[cfg(test)]
    pub(crate) fn contains(&self, row: usize, column: usize) -> bool {
        column < self.columns && self.column(column).iter().any(|r| r.contains(&row))
    }

    /// `out = J T` for `J` (`rows x columns`, column-major, zero outside the pattern) and
    /// `T` (`columns x k`, column-major, finite), `out` `rows x k`. Equal bit for bit, signed
    /// zeros included, to the dense product that sums every entry over `c = 0, 1, ..` from
    /// `-0.0` (as `Iterator::sum`): a left-out term is `+0 * T[c, k]`, an exact zero, which
    /// can only turn a sum of `-0` into `+0`; the entries that sum to `-0` get the sign of
    /// the dense sum. Does nothing if the slices do not have these sizes.
    pub(crate) fn times(&self, j: &[f64], t: &[f64], out: &mut [f64]) {
        let (rows, n) = (self.rows, self.columns);
        if rows == 0 || j.len() != rows * n || !out.len().is_multiple_of(rows) {
            return;
        }
        if t.len() != n * (out.len() / rows) {
            return;
        }
        for (k, out_column) in out.chunks_exact_mut(rows).enumerate() {
            out_column.fill(-0.0);
            let t_column = &t[k * n..(k + 1) * n];
            for (c, (&t_ck, j_column)) in t_column.iter().zip(j.chunks_exact(rows)).enumerate() {
                for range in self.column(c) {
                    let range = range.clone();
                    for (o, &x) in out_column[range.clone()].iter_mut().zip(&j_column[range]) {
                        *o += x * t_ck;
                    }
                }
            }
            // A sum of -0 has only -0 terms (a non-zero term or a cancellation leaves no
            // -0): the dense sum, whose other terms are +0 * T[c, k], is -0 if all its terms
            // are -0 and +0 if one is +0.
            for (r, o) in out_column.iter_mut().enumerate() {
                if o.to_bits() == (-0.0f64).to_bits() {
                    let positive_zero = t_column
                        .iter()
                        .enumerate()
                        .any(|(c, &t_ck)| (j[r + c * rows] * t_ck).to_bits() == 0);
                    if positive_zero {
                        *o = 0.0;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic generator of values in [-1, 1) (a 64-bit LCG).
    struct Values(u64);

    impl Values {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
        /// Mostly random values, some exact zeros of either sign.
        fn entry(&mut self) -> f64 {
            let x = self.next();
            match ((x + 1.0) * 8.0) as u32 {
                0 => 0.0,
                1 => -0.0,
                _ => x,
            }
        }
    }

    /// The dense product the reduced view used to form: `-0.0` plus the terms in order.
    fn dense_times(j: &[f64], t: &[f64], rows: usize, n: usize, k: usize) -> Vec<f64> {
        let mut out = vec![-0.0; rows * k];
        for kk in 0..k {
            for c in 0..n {
                for r in 0..rows {
                    out[r + kk * rows] += j[r + c * rows] * t[c + kk * n];
                }
            }
        }
        out
    }

    fn bits(values: &[f64]) -> Vec<u64> {
        values.iter().map(|x| x.to_bits()).collect()
    }

    fn blocks() -> (Vec<ParameterBlock>, Vec<usize>, usize) {
        let blocks = vec![
            ParameterBlock::PaperBodyFullInertia {
                name: "hand".into(),
                body: 3,
                vertices: [0, 1, 2, 3],
            },
            ParameterBlock::JointDamping {
                name: "damping".into(),
                coordinates: vec![0, 2, 3, 4],
            },
            ParameterBlock::Bmflc {
                name: "tremor".into(),
                coordinates: vec![4, 1],
                frequencies: vec![1.0, 2.0, 3.0],
                time_in_regressor: true,
            },
            ParameterBlock::RigidBody {
                name: "tool".into(),
                body: 2,
            },
        ];
        let mut offsets = Vec::new();
        let mut np = 0;
        for b in &blocks {
            offsets.push(np);
            np += b.len();
        }
        (blocks, offsets, np)
    }

    #[test]
    fn block_pattern_lists_exactly_the_entries_the_blocks_own() {
        let (blocks, offsets, np) = blocks();
        let n = 5;
        let pattern = JacobianPattern::of_blocks(&blocks, &offsets, np, n);
        assert_eq!(np, 10 + 4 + 12 + 10);
        for c in 0..n {
            for r in 0..np {
                let expected = match r {
                    0..10 => true,
                    10..14 => [0, 2, 3, 4][r - 10] == c,
                    14..20 => c == 4,
                    20..26 => c == 1,
                    _ => true,
                };
                assert_eq!(pattern.contains(r, c), expected, "entry ({r}, {c})");
            }
        }
        // Column 4: the hand rows, its damping row, the first BMFLC channel and the tool's
        // rows, adjacent ranges merged.
        assert_eq!(pattern.column(4), &[0..10, 13..20, 26..36]);
        assert_eq!(pattern.column(1), &[0..10, 20..36]);
        assert!(!pattern.contains(0, n));
    }

    #[test]
    fn mask_pattern_round_trips() {
        let mut values = Values(3);
        let (rows, n) = (7, 4);
        let mask: Vec<bool> = (0..rows * n).map(|_| values.next() > 0.2).collect();
        let pattern = JacobianPattern::from_mask(rows, n, &mask);
        for c in 0..n {
            for r in 0..rows {
                assert_eq!(pattern.contains(r, c), mask[r + c * rows]);
            }
        }
        let empty = JacobianPattern::from_mask(0, 3, &[]);
        assert!(empty.column(2).is_empty());
    }

    #[test]
    fn pattern_product_equals_the_dense_product_bit_for_bit() {
        let mut values = Values(11);
        let (blocks, offsets, np) = blocks();
        let n = 5;
        let block_pattern = JacobianPattern::of_blocks(&blocks, &offsets, np, n);
        for trial in 0..400 {
            let pattern = if trial % 2 == 0 {
                block_pattern.clone()
            } else {
                let mask: Vec<bool> = (0..np * n).map(|_| values.next() > 0.0).collect();
                JacobianPattern::from_mask(np, n, &mask)
            };
            // J: random inside the pattern (zeros of both signs included), +0 outside.
            let mut j = vec![0.0; np * n];
            for c in 0..n {
                for r in 0..np {
                    if pattern.contains(r, c) {
                        j[r + c * np] = values.entry();
                    }
                }
            }
            let k = 1 + trial % 3;
            // T: some columns of one sign only (a sum of left-out terms of one sign).
            let t: Vec<f64> = (0..n * k)
                .map(|i| match trial % 4 {
                    0 => -values.entry().abs(),
                    1 => values.entry().abs(),
                    _ => values.entry(),
                } * if i % 7 == 3 { 0.0 } else { 1.0 })
                .collect();
            let mut out = vec![f64::NAN; np * k];
            pattern.times(&j, &t, &mut out);
            assert_eq!(
                bits(&out),
                bits(&dense_times(&j, &t, np, n, k)),
                "trial {trial}"
            );
        }
    }

    #[test]
    fn a_pattern_that_misses_an_entry_gives_a_different_product() {
        // The product reads only the pattern's entries: J must be zero outside it.
        let (blocks, offsets, np) = blocks();
        let n = 5;
        let pattern = JacobianPattern::of_blocks(&blocks, &offsets, np, n);
        let mut j = vec![0.0; np * n];
        j[14 + 4 * np] = 0.5; // row 14 (a BMFLC row of column 4)
        j[14] = 1.0; // and the same row in column 0, outside the pattern
        let t = vec![1.0; n];
        let mut out = vec![0.0; np];
        pattern.times(&j, &t, &mut out);
        assert_ne!(bits(&out), bits(&dense_times(&j, &t, np, n, 1)));
    }

    #[test]
    fn mismatched_sizes_leave_the_output_alone() {
        let (blocks, offsets, np) = blocks();
        let pattern = JacobianPattern::of_blocks(&blocks, &offsets, np, 5);
        let mut out = vec![7.0; np];
        pattern.times(&[0.0; 3], &[1.0; 5], &mut out);
        pattern.times(&vec![0.0; np * 5], &[1.0; 4], &mut out);
        assert!(out.iter().all(|&x| x == 7.0));
    }
}
