//! Parameter projection in the metric of the adaptation gain (Ioannou & Sun, "Robust
//! Adaptive Control", 1996, Ch. 4, adaptive laws with projection; applied after each
//! explicit-Euler step of paper Eq. 14b): the updated estimate `y` is replaced by
//! `argmin_{x in C} ½ (x - y)^T Gamma (x - y)` over the physical set `C`
//! ([`crate::parameter_set`]). For a true parameter `p` in the convex set `C`,
//! `|x - p|_Gamma^2 <= |y - p|_Gamma^2 - |y - x|_Gamma^2`, so the projection can only lower the
//! parameter term `½ p_tilde^T Gamma p_tilde` of the Lyapunov function (paper Eq. 17).
//!
//! The metric is block-diagonal: `Gamma^-1` may not couple adapted parameters of different
//! blocks, so the projection splits into one problem per block, each in the metric of the
//! block's part of `Gamma` (over its adapted entries; entries that are not adapted stay
//! fixed):
//! * box sets with a diagonal metric: clamping (exact);
//! * other polyhedra (paper bodies, boxes with a full metric): [`crate::polyhedral`];
//! * sets with an LMI (rigid bodies, full-inertia paper bodies; all ten parameters adapted):
//!   [`crate::spectrahedral`], certified to a relative duality gap.
//!
//! If a block's projection fails numerically, the block keeps its previous estimate (which
//! lies in `C`: a paused step) and the failure is counted. Allocation-free after
//! construction.

use nalgebra::{DMatrix, SMatrix};

use crate::error::{ControlError, Result};
use crate::parameter_set::ParameterSet;
use crate::polyhedral::{PolyhedralProjector, ProjectionFailure};
use crate::spectrahedral::{SpectrahedralProjector, BODY_PARAMETERS};

/// Counters of one block's projections.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProjectionStatistics {
    /// Steps in which the updated estimate was outside the set and was moved.
    pub moved_steps: u64,
    /// Steps in which the projection failed numerically and the previous estimate was kept.
    pub failures: u64,
    /// Largest certified duality gap of an LMI projection (0 for polyhedra: exact).
    pub max_gap: f64,
    /// LMI projections whose certified gap stayed above the tolerance
    /// ([`crate::spectrahedral::RELATIVE_GAP`] of the update size; the result is still
    /// strictly feasible).
    pub inexact_steps: u64,
}

#[derive(Clone, Debug)]
enum Projector {
    /// No constraint, or nothing adapted.
    Free,
    /// Entry-wise bounds with a diagonal metric.
    Clamp {
        lower: Vec<f64>,
        upper: Vec<f64>,
        adapted: Vec<bool>,
    },
    /// A polyhedron over the adapted entries `free`; `fixed` entries fold into the bounds.
    Polyhedral {
        free: Vec<usize>,
        fixed: Vec<usize>,
        solver: Box<PolyhedralProjector>,
        bounds: Vec<f64>,
        point: Vec<f64>,
    },
    /// A ten-parameter body with an LMI, every entry adapted.
    Body {
        solver: Box<SpectrahedralProjector>,
        point: [f64; BODY_PARAMETERS],
    },
}

/// The Gamma-metric projection onto the physical set of every block (module doc).
#[derive(Clone, Debug)]
pub struct ParameterProjection {
    set: ParameterSet,
    projectors: Vec<Projector>,
    statistics: Vec<ProjectionStatistics>,
}

impl ParameterProjection {
    /// The projection onto `set` in the metric `Gamma = gamma_inv^-1` restricted to the
    /// adapted entries (`adapt`). Errors if `Gamma^-1` couples two blocks' adapted entries or
    /// an LMI block is only partly adapted.
    pub fn new(set: ParameterSet, gamma_inv: &DMatrix<f64>, adapt: &[bool]) -> Result<Self> {
        let np = set.len();
        if gamma_inv.nrows() != np || gamma_inv.ncols() != np || adapt.len() != np {
            return Err(ControlError::Dimension {
                what: "Gamma^-1 and adaptation mask of the projection",
                expected: format!("{np}x{np} and {np}"),
                got: format!(
                    "{}x{} and {}",
                    gamma_inv.nrows(),
                    gamma_inv.ncols(),
                    adapt.len()
                ),
            });
        }
        let offsets = set.offsets().to_vec();
        let mut projectors = Vec::with_capacity(set.blocks().len());
        for (b, &o) in set.blocks().iter().zip(&offsets) {
            let n = b.len();
            for i in o..o + n {
                for j in (0..np).filter(|j| !(o..o + n).contains(j)) {
                    if adapt[i] && adapt[j] && gamma_inv[(i, j)] != 0.0 {
                        return Err(ControlError::Adaptation {
                            option: "projection",
                            message: format!(
                                "Gamma^-1 couples parameter {i} of block '{}' with parameter {j} of another block; the projection works block by block, so Gamma^-1 must be block-diagonal over the adapted parameters",
                                b.name()
                            ),
                        });
                    }
                }
            }
            let free: Vec<usize> = (0..n).filter(|&k| adapt[o + k]).collect();
            let fixed: Vec<usize> = (0..n).filter(|&k| !adapt[o + k]).collect();
            let metric_inverse = DMatrix::from_fn(free.len(), free.len(), |r, c| {
                gamma_inv[(o + free[r], o + free[c])]
            });
            let diagonal = (0..free.len())
                .all(|r| (0..free.len()).all(|c| r == c || metric_inverse[(r, c)] == 0.0));
            let projector = if b.is_unconstrained() || free.is_empty() {
                Projector::Free
            } else if let Some(lmi) = b.lmi() {
                if free.len() != n || n != BODY_PARAMETERS {
                    return Err(ControlError::Adaptation {
                        option: "projection",
                        message: format!(
                            "block '{}' has an inertia LMI; its projection needs all {n} parameters adapted (or none), {} are",
                            b.name(),
                            free.len()
                        ),
                    });
                }
                let metric = metric_inverse.clone().try_inverse().ok_or_else(|| {
                    ControlError::Adaptation {
                        option: "projection",
                        message: format!("the block of Gamma^-1 of '{}' is singular", b.name()),
                    }
                })?;
                let to10 = |m: &DMatrix<f64>| SMatrix::<f64, 10, 10>::from_fn(|r, c| m[(r, c)]);
                let mut basis = [nalgebra::Matrix4::zeros(); BODY_PARAMETERS];
                basis.copy_from_slice(&lmi.basis);
                let rows: Vec<[f64; BODY_PARAMETERS]> = (0..b.rows().nrows())
                    .map(|i| std::array::from_fn(|k| b.rows()[(i, k)]))
                    .collect();
                let mut interior = [0.0; BODY_PARAMETERS];
                interior.copy_from_slice(b.interior_point().unwrap_or(&[0.0; BODY_PARAMETERS]));
                let size = if lmi.constant[(3, 3)] == 1.0 { 3 } else { 4 };
                Projector::Body {
                    solver: Box::new(SpectrahedralProjector::new(
                        lmi.constant,
                        basis,
                        size,
                        rows,
                        b.bounds().as_slice().to_vec(),
                        to10(&metric),
                        to10(&metric_inverse),
                        interior,
                    )),
                    point: [0.0; BODY_PARAMETERS],
                }
            } else if let (Some((lower, upper)), true) = (b.entry_box(), diagonal) {
                Projector::Clamp {
                    lower: lower.to_vec(),
                    upper: upper.to_vec(),
                    adapted: (0..n).map(|k| adapt[o + k]).collect(),
                }
            } else {
                let rows =
                    DMatrix::from_fn(b.rows().nrows(), free.len(), |i, k| b.rows()[(i, free[k])]);
                Projector::Polyhedral {
                    solver: Box::new(PolyhedralProjector::new(rows, metric_inverse)),
                    bounds: vec![0.0; b.rows().nrows()],
                    point: vec![0.0; free.len()],
                    free,
                    fixed,
                }
            };
            projectors.push(projector);
        }
        let statistics = vec![ProjectionStatistics::default(); projectors.len()];
        Ok(Self {
            set,
            projectors,
            statistics,
        })
    }

    /// The physical sets.
    pub fn set(&self) -> &ParameterSet {
        &self.set
    }

    /// Per-block counters.
    pub fn statistics(&self) -> &[ProjectionStatistics] {
        &self.statistics
    }

    /// Projects block `index` of `p` in place; `previous` is a point of the set (warm start
    /// of LMI blocks). Returns whether the block moved.
    fn project_block(
        &mut self,
        index: usize,
        previous: &[f64],
        p: &mut [f64],
    ) -> std::result::Result<(bool, f64, bool), ProjectionFailure> {
        let offset = self.set.offsets()[index];
        let block = &self.set.blocks()[index];
        let n = block.len();
        let x = &mut p[offset..offset + n];
        match &mut self.projectors[index] {
            Projector::Free => Ok((false, 0.0, true)),
            Projector::Clamp {
                lower,
                upper,
                adapted,
            } => {
                let mut moved = false;
                for k in 0..n {
                    if adapted[k] {
                        let c = x[k].clamp(lower[k], upper[k]);
                        moved |= c != x[k];
                        x[k] = c;
                    }
                }
                Ok((moved, 0.0, true))
            }
            Projector::Polyhedral {
                free,
                fixed,
                solver,
                bounds,
                point,
            } => {
                if fixed.is_empty() {
                    // every entry adapted: the block itself is the variable
                    let outcome = solver.project(x, block.bounds().as_slice())?;
                    return Ok((outcome.moved, 0.0, true));
                }
                let rows = block.rows();
                for (i, bi) in bounds.iter_mut().enumerate() {
                    let mut v = block.bounds()[i];
                    for &k in fixed.iter() {
                        v -= rows[(i, k)] * x[k];
                    }
                    *bi = v;
                }
                for (j, &k) in free.iter().enumerate() {
                    point[j] = x[k];
                }
                let outcome = solver.project(point, bounds)?;
                for (j, &k) in free.iter().enumerate() {
                    x[k] = point[j];
                }
                Ok((outcome.moved, 0.0, true))
            }
            Projector::Body { solver, point } => {
                point.copy_from_slice(x);
                let outcome = solver.project(point, &previous[offset..offset + n])?;
                x.copy_from_slice(point);
                Ok((outcome.moved, outcome.gap, outcome.converged()))
            }
        }
    }

    /// Projects `p` (the updated estimate) block by block; `previous` is the estimate before
    /// the update (in the set). A block whose projection fails keeps its `previous` entries.
    /// Returns the number of blocks that moved. No allocation.
    pub fn project(&mut self, previous: &[f64], p: &mut [f64]) -> usize {
        let mut moved = 0;
        for index in 0..self.projectors.len() {
            match self.project_block(index, previous, p) {
                Ok((m, gap, converged)) => {
                    if m {
                        moved += 1;
                        let s = &mut self.statistics[index];
                        s.moved_steps += 1;
                        s.max_gap = s.max_gap.max(gap);
                        if !converged {
                            s.inexact_steps += 1;
                        }
                    }
                }
                Err(_) => {
                    let offset = self.set.offsets()[index];
                    let n = self.set.blocks()[index].len();
                    p[offset..offset + n].copy_from_slice(&previous[offset..offset + n]);
                    self.statistics[index].failures += 1;
                }
            }
        }
        moved
    }

    /// Projects an initial estimate onto the set (each block from its own interior point);
    /// errors name a block whose fixed (not adapted) entries leave no valid point or whose
    /// projection fails.
    pub fn project_initial(&mut self, p: &mut [f64]) -> Result<()> {
        if p.len() != self.set.len() {
            return Err(ControlError::Dimension {
                what: "initial parameter estimate",
                expected: self.set.len().to_string(),
                got: p.len().to_string(),
            });
        }
        let previous = p.to_vec();
        for index in 0..self.projectors.len() {
            let offset = self.set.offsets()[index];
            let block = &self.set.blocks()[index];
            let n = block.len();
            let mut start = previous.clone();
            if let Some(interior) = block.interior_point() {
                start[offset..offset + n].copy_from_slice(interior);
            }
            let name = block.name().to_string();
            let failed = |why: String| ControlError::Set {
                block: name.clone(),
                message: why,
            };
            self.project_block(index, &start, p).map_err(|e| {
                failed(format!(
                    "the initial estimate cannot be projected onto the set ({e:?}); check that the parameters that are not adapted admit a valid body"
                ))
            })?;
            let values = &p[offset..offset + n];
            if !self.set.blocks()[index].contains(values) {
                return Err(failed(format!(
                    "the estimate violates the set and its fixed (not adapted) entries keep it there: {}",
                    self.set.blocks()[index].violations(values).join("; ")
                )));
            }
        }
        Ok(())
    }

    /// Recomputes geometry-dependent constraints (paper-body centre-of-mass boxes) after the
    /// controller's model moved its tetrahedron frames; no allocation.
    pub fn refresh_geometry(&mut self, model: &iorac_dynamics::Model) -> Result<()> {
        self.set.refresh_geometry(model)?;
        for (index, projector) in self.projectors.iter_mut().enumerate() {
            let block = &self.set.blocks()[index];
            match projector {
                Projector::Polyhedral { free, solver, .. } => {
                    solver.set_rows_from(block.rows(), free);
                }
                Projector::Body { solver, .. } => {
                    if let Some(interior) = block.interior_point() {
                        solver.set_rows_and_interior(block.rows(), interior);
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }
}
