//! Paper Eq. (23), supplemental Eqs. 23-24, and Eq. (16) on independent coordinates: the
//! controller's view of a closed-chain model reduced to `m` independent coordinates
//! `q_r` by the constraint map `qdot = T q_r_dot` (`T = [I; -J_rho^-1 J_q]`, docs/models/tawe.md#reduction).
//!
//! With the full-coordinate plant view (a [`TreePlant`] of the `n`-coordinate tree) and the
//! reduced reference velocity `zeta_r`, its rate `zeta_dot_r`:
//!
//! * full reference velocity and acceleration `v = T zeta_r`, `a = T zeta_dot_r + Tdot zeta_r`,
//!   full velocity `qdot = T q_r_dot`;
//! * reduced feed-forward `T^T (u_f + J_p^T p_hat)` evaluated at `(q, qdot, v, a)`, which is
//!   `M_r zeta_dot_r + C_r zeta_r + h_r` with `M_r = T^T M T`, `C_r = T^T C T + T^T M Tdot`,
//!   `h_r = T^T h` (Eq. 16 on the reduced model);
//! * reduced parameter Jacobian `J_p,r = J_p T` (n_p x m);
//! * reduced input Jacobian `J_u,r = J_u T` (n_u x m; generalized force `J_u,r^T u`).
//!
//! The closure itself (full configuration, `T`, `Tdot`, the full input Jacobian) is computed
//! by the caller and handed over with [`ReducedPlant::set_state`] before each control step,
//! so that the same view serves a controller with known or identified kinematics.
//! `C_r` is skew-consistent whenever the full factorisation is:
//! `Mdot_r - 2 C_r = Tdot^T M T - T^T M Tdot + T^T (Mdot - 2 C) T`.

use nalgebra::{DMatrix, DVector};

use crate::blocks::ParameterBlock;
use crate::error::{check_finite, check_len, ControlError, Result};
use crate::plant::{PlantModel, TreePlant};

/// Largest accepted difference between the reduced coordinates passed to
/// [`PlantModel::evaluate`] and the independent entries of the full configuration given to
/// [`ReducedPlant::set_state`] (rad).
pub const CONFIGURATION_TOLERANCE: f64 = 1e-9;

/// The velocity the joint-damping blocks use in their regressor and compensation term.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DampingVelocity {
    /// The full velocity of the reduced model, `qdot = T q_r_dot` (the controller's own state;
    /// the paper's intent; docs/departures.md#est-d4).
    #[default]
    Reduced,
    /// A velocity given with [`ReducedPlant::set_damping_velocity`] (e.g. the simulation's
    /// true velocities, reproducing the authors' departure EST-D4).
    External,
}

/// The reduced plant view of a closed-chain model (module doc).
#[derive(Clone, Debug)]
pub struct ReducedPlant {
    full: TreePlant,
    independent: Vec<usize>,
    damping_velocity: DampingVelocity,
    damping_rows: Vec<(usize, usize)>,
    has_state: bool,
    q_full: Vec<f64>,
    t_map: DMatrix<f64>,
    t_dot: DMatrix<f64>,
    full_input_jacobian: DMatrix<f64>,
    input_jacobian: DMatrix<f64>,
    external_velocity: Vec<f64>,
    ws: Workspace,
}

#[derive(Clone, Debug)]
struct Workspace {
    qdot: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    zeros: Vec<f64>,
    feedforward: DVector<f64>,
    /// `J_p` of the full model; zero outside the blocks' pattern at all times (see
    /// `TreePlant::evaluate_pattern`).
    jp: DMatrix<f64>,
    inertia: DMatrix<f64>,
}

impl ReducedPlant {
    /// The reduced view of `full` (the controller's `n`-coordinate tree with its parameter
    /// blocks, in an exact Coriolis mode) on the independent coordinates `independent`
    /// (indices into the full `q`, e.g. `[0, 1]` for TAWE's `[theta_RUD, theta_FE]`), with
    /// `n_inputs` motor inputs. The state must be set with [`ReducedPlant::set_state`] before
    /// the first evaluation.
    pub fn new(full: TreePlant, independent: Vec<usize>, n_inputs: usize) -> Result<Self> {
        let n = full.nq();
        let m = independent.len();
        let bad = |message: String| ControlError::Block {
            block: "reduced plant".into(),
            message,
        };
        if m == 0 || m > n {
            return Err(bad(format!(
                "needs between 1 and n = {n} independent coordinates, got {m}"
            )));
        }
        for (k, &i) in independent.iter().enumerate() {
            if i >= n {
                return Err(bad(format!(
                    "independent coordinate {i} out of range (n = {n})"
                )));
            }
            if independent[..k].contains(&i) {
                return Err(bad(format!("independent coordinate {i} listed twice")));
            }
        }
        if n_inputs < m {
            return Err(ControlError::InputRank { nq: m });
        }
        let mut damping_rows = Vec::new();
        for (b, &off) in full.blocks().iter().zip(full.block_offsets()) {
            if let ParameterBlock::JointDamping { coordinates, .. } = b {
                for (k, &c) in coordinates.iter().enumerate() {
                    damping_rows.push((off + k, c));
                }
            }
        }
        let np = full.np();
        Ok(Self {
            independent,
            damping_velocity: DampingVelocity::Reduced,
            damping_rows,
            has_state: false,
            q_full: vec![0.0; n],
            t_map: DMatrix::zeros(n, m),
            t_dot: DMatrix::zeros(n, m),
            full_input_jacobian: DMatrix::zeros(n_inputs, n),
            input_jacobian: DMatrix::zeros(n_inputs, m),
            external_velocity: vec![0.0; n],
            ws: Workspace {
                qdot: vec![0.0; n],
                v: vec![0.0; n],
                a: vec![0.0; n],
                zeros: vec![0.0; np],
                feedforward: DVector::zeros(n),
                jp: DMatrix::zeros(np, n),
                inertia: DMatrix::zeros(n, n),
            },
            full,
        })
    }

    /// Selects the velocity of the joint-damping blocks (default [`DampingVelocity::Reduced`]).
    pub fn with_damping_velocity(mut self, which: DampingVelocity) -> Self {
        self.damping_velocity = which;
        self
    }

    /// Sets the closure at the current control instant: the full configuration `q_full`
    /// (n), the constraint map `T` (n x m), its rate `Tdot` (n x m) and the full input
    /// Jacobian `J_u` (n_u x n; generalized input force `J_u^T u`). Allocation-free.
    pub fn set_state(
        &mut self,
        q_full: &[f64],
        t_map: &DMatrix<f64>,
        t_dot: &DMatrix<f64>,
        full_input_jacobian: &DMatrix<f64>,
    ) -> Result<()> {
        let n = self.q_full.len();
        let m = self.independent.len();
        check_len("full configuration", q_full.len(), n)?;
        check_finite("full configuration", q_full)?;
        let shape = |what: &'static str, a: &DMatrix<f64>, r: usize, c: usize| -> Result<()> {
            if a.nrows() != r || a.ncols() != c {
                return Err(ControlError::Dimension {
                    what,
                    expected: format!("{r}x{c}"),
                    got: format!("{}x{}", a.nrows(), a.ncols()),
                });
            }
            check_finite(what, a.as_slice())
        };
        shape("constraint map T", t_map, n, m)?;
        shape("constraint map rate Tdot", t_dot, n, m)?;
        shape(
            "full input Jacobian J_u",
            full_input_jacobian,
            self.full_input_jacobian.nrows(),
            n,
        )?;
        self.q_full.copy_from_slice(q_full);
        self.t_map.copy_from(t_map);
        self.t_dot.copy_from(t_dot);
        self.full_input_jacobian.copy_from(full_input_jacobian);
        // J_u,r = J_u T (explicit loops: no allocation for any size)
        for r in 0..self.input_jacobian.nrows() {
            for k in 0..m {
                self.input_jacobian[(r, k)] = (0..n)
                    .map(|i| self.full_input_jacobian[(r, i)] * self.t_map[(i, k)])
                    .sum();
            }
        }
        self.has_state = true;
        Ok(())
    }

    /// Sets the velocity used by the damping blocks when they are configured with
    /// [`DampingVelocity::External`] (n entries). Allocation-free.
    pub fn set_damping_velocity(&mut self, qdot_full: &[f64]) -> Result<()> {
        check_len("damping velocity", qdot_full.len(), self.q_full.len())?;
        check_finite("damping velocity", qdot_full)?;
        self.external_velocity.copy_from_slice(qdot_full);
        Ok(())
    }

    /// Replaces the full-coordinate plant view by `full` (e.g. the controller's model rebuilt
    /// with new kinematic parameters), keeping the state. The new view must have the same
    /// coordinates and parameters (names and order). Allocates only if the block layout
    /// changes (then it is an error).
    pub fn replace_full(&mut self, full: TreePlant) -> Result<()> {
        if full.nq() != self.full.nq() || full.np() != self.full.np() {
            return Err(ControlError::Block {
                block: "reduced plant".into(),
                message: format!(
                    "replacement model has {} coordinates and {} parameters, expected {} and {}",
                    full.nq(),
                    full.np(),
                    self.full.nq(),
                    self.full.np()
                ),
            });
        }
        if full.blocks() != self.full.blocks() {
            return Err(ControlError::Block {
                block: "reduced plant".into(),
                message: "replacement model has different parameter blocks".into(),
            });
        }
        self.full = full;
        Ok(())
    }

    /// The full-coordinate plant view, mutably (e.g. to move identified placements with
    /// [`TreePlant::set_body_placement`]).
    pub fn full_mut(&mut self) -> &mut TreePlant {
        &mut self.full
    }

    /// The full-coordinate plant view.
    pub fn full(&self) -> &TreePlant {
        &self.full
    }
    /// The independent coordinates (indices into the full `q`).
    pub fn independent(&self) -> &[usize] {
        &self.independent
    }
    /// The current full configuration.
    pub fn full_configuration(&self) -> &[f64] {
        &self.q_full
    }
    /// The current constraint map `T` (n x m).
    pub fn constraint_map(&self) -> &DMatrix<f64> {
        &self.t_map
    }
    /// The current rate `Tdot` of the constraint map (n x m).
    pub fn constraint_map_rate(&self) -> &DMatrix<f64> {
        &self.t_dot
    }
    /// The full velocity `T q_r_dot` of the last evaluation.
    pub fn full_velocity(&self) -> &[f64] {
        &self.ws.qdot
    }
    /// The damping-velocity setting.
    pub fn damping_velocity(&self) -> DampingVelocity {
        self.damping_velocity
    }

    fn check_configuration(&self, q: &[f64]) -> Result<()> {
        if !self.has_state {
            return Err(ControlError::Block {
                block: "reduced plant".into(),
                message: "no closure state: call set_state before evaluating".into(),
            });
        }
        for (k, &i) in self.independent.iter().enumerate() {
            if (q[k] - self.q_full[i]).abs() > CONFIGURATION_TOLERANCE {
                return Err(ControlError::Block {
                    block: "reduced plant".into(),
                    message: format!(
                        "reduced coordinate {k} is {} but the full configuration set with set_state has {} (allowed difference {CONFIGURATION_TOLERANCE:e})",
                        q[k], self.q_full[i]
                    ),
                });
            }
        }
        Ok(())
    }
}

impl PlantModel for ReducedPlant {
    fn nq(&self) -> usize {
        self.independent.len()
    }
    fn np(&self) -> usize {
        self.full.np()
    }
    fn nu(&self) -> usize {
        self.input_jacobian.nrows()
    }
    fn parameter_names(&self) -> Vec<String> {
        self.full.parameter_names()
    }
    fn evaluate(
        &mut self,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        zeta: &[f64],
        zeta_dot: &[f64],
        p_hat: &[f64],
        feedforward: &mut DVector<f64>,
        jp: &mut DMatrix<f64>,
    ) -> Result<()> {
        let m = self.independent.len();
        let n = self.q_full.len();
        let np = self.full.np();
        for (what, v) in [
            ("q", q),
            ("qdot", qdot),
            ("zeta", zeta),
            ("zeta_dot", zeta_dot),
        ] {
            check_len(what, v.len(), m)?;
        }
        check_len("p_hat", p_hat.len(), np)?;
        check_len("feed-forward output", feedforward.len(), m)?;
        if jp.nrows() != np || jp.ncols() != m {
            return Err(ControlError::Dimension {
                what: "J_p output",
                expected: format!("{np}x{m}"),
                got: format!("{}x{}", jp.nrows(), jp.ncols()),
            });
        }
        self.check_configuration(q)?;
        let ws = &mut self.ws;
        // qdot = T q_r_dot, v = T zeta_r, a = T zeta_dot_r + Tdot zeta_r
        for i in 0..n {
            let mut qd = 0.0;
            let mut v = 0.0;
            let mut a = 0.0;
            for k in 0..m {
                let tik = self.t_map[(i, k)];
                qd += tik * qdot[k];
                v += tik * zeta[k];
                a += tik * zeta_dot[k] + self.t_dot[(i, k)] * zeta[k];
            }
            ws.qdot[i] = qd;
            ws.v[i] = v;
            ws.a[i] = a;
        }
        // u_f and J_p of the full model (p_hat = 0: the known part only). ws.jp is zero
        // outside the blocks' pattern (zeroed at construction, only the pattern written).
        self.full.evaluate_pattern(
            t,
            &self.q_full,
            &ws.qdot,
            &ws.v,
            &ws.a,
            &ws.zeros,
            &mut ws.feedforward,
            &mut ws.jp,
        )?;
        if self.damping_velocity == DampingVelocity::External {
            for &(row, c) in &self.damping_rows {
                ws.jp[(row, c)] = self.external_velocity[c];
            }
        }
        // feedforward_r = T^T u_f + J_p,r^T p_hat, J_p,r = J_p T (explicit loops on the
        // column-major slices: nalgebra's packed products allocate for larger dynamic
        // sizes). Each entry is summed over c = 0, 1, .. in order, as `Iterator::sum`; J_p T
        // over the blocks' pattern only, with the dense product's result.
        let t_map = self.t_map.as_slice();
        for k in 0..m {
            feedforward[k] = (0..n).map(|i| t_map[k * n + i] * ws.feedforward[i]).sum();
        }
        self.full
            .jacobian_pattern()
            .times(ws.jp.as_slice(), t_map, jp.as_mut_slice());
        // Without uncertain parameters J_p,r is empty (and a chunk size of 0 is not allowed).
        if np > 0 {
            for (out, column) in feedforward.iter_mut().zip(jp.as_slice().chunks_exact(np)) {
                for (&x, &p) in column.iter().zip(p_hat) {
                    if p != 0.0 {
                        *out += x * p;
                    }
                }
            }
        }
        Ok(())
    }
    fn input_jacobian(&self) -> &DMatrix<f64> {
        &self.input_jacobian
    }
    fn inertia_matrix_at(&mut self, q: &[f64], p: &[f64], out: &mut DMatrix<f64>) -> Result<()> {
        let m = self.independent.len();
        check_len("q", q.len(), m)?;
        if out.nrows() != m || out.ncols() != m {
            return Err(ControlError::Dimension {
                what: "reduced inertia output",
                expected: format!("{m}x{m}"),
                got: format!("{}x{}", out.nrows(), out.ncols()),
            });
        }
        self.check_configuration(q)?;
        self.full
            .inertia_matrix_at(&self.q_full, p, &mut self.ws.inertia)?;
        // M_r = T^T M T
        for r in 0..m {
            for c in 0..m {
                let mut s = 0.0;
                for i in 0..self.q_full.len() {
                    let mut mt = 0.0;
                    for j in 0..self.q_full.len() {
                        mt += self.ws.inertia[(i, j)] * self.t_map[(j, c)];
                    }
                    s += self.t_map[(i, r)] * mt;
                }
                out[(r, c)] = s;
            }
        }
        Ok(())
    }
}
