//! Eqs. (1)-(3), (15b), (15c), (16): the controller's view of a tree model. For the
//! controller's reference velocity `zeta` and its rate `zeta_dot` it gives the feed-forward
//! torque `J_p^T p_hat + u_f` (with `u_f = M0 zeta_dot + C0 zeta + h0`) and the parameter
//! Jacobian `J_p` whose rows come from the uncertain-parameter blocks.

use iorac_dynamics::{
    inverse_dynamics, inverse_dynamics_and_regressor_columns, regressor, Data, Factorisation,
    JointKind, Model, ParameterColumns, PARAMETERS_PER_BODY,
};
use nalgebra::{DMatrix, DVector, Vector3};

use crate::blocks::{ParameterBlock, FULL_INERTIA_STANDARD_COLUMNS};
use crate::error::{check_finite, check_len, ControlError, Result};
use crate::jacobian_pattern::JacobianPattern;

/// The standard-parameter columns a paper body reads from the inertial regressor: mass,
/// `Ixx`, `Iyy`, `Izz` (paper Eq. 17; its first moment comes from the vertex weights).
const PAPER_BODY_COLUMNS: [usize; 4] = [0, 4, 6, 9];

/// Which Coriolis factorisation the controller compensates with (and builds `J_p` with).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CoriolisMode {
    /// A skew-consistent factorisation of the dynamics crate; the regressor uses the same one,
    /// so Eq. (16) holds to round-off and `Mdot - 2C` is skew, as the stability proof needs.
    Exact(Factorisation),
    /// The authors' controller, for comparison only: its own plant view,
    /// [`crate::ReferencePlant`] (built by [`crate::AnyPlant::tree_view`]). `Mdot - 2C` is NOT
    /// skew and Eq. (16) does not hold exactly: this violates the proof's assumptions.
    Reference {
        /// Forward-difference step (s); 0.002 in the reference.
        fd_step: f64,
    },
}

/// Anything the controller can regulate: n_q controlled coordinates, n_p uncertain
/// parameters, an input Jacobian J_u (n_u x n_q).
pub trait PlantModel {
    /// Number of controlled coordinates.
    fn nq(&self) -> usize;
    /// Number of uncertain parameters.
    fn np(&self) -> usize;
    /// Number of inputs.
    fn nu(&self) -> usize;
    /// Parameter names, in `p` order.
    fn parameter_names(&self) -> Vec<String>;
    /// Evaluates, at time `t` and state `(q, qdot)`, the feed-forward torque
    /// `J_p^T p_hat + u_f` into `feedforward` (n_q) and `J_p` into `jp` (n_p x n_q).
    #[allow(clippy::too_many_arguments)]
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
    ) -> Result<()>;
    /// Input Jacobian `J_u` (n_u x n_q) at the last evaluated state.
    fn input_jacobian(&self) -> &DMatrix<f64>;
    /// Whether `J_u` never changes (the controller then factorises `J_u^T J_u` once).
    fn input_jacobian_is_constant(&self) -> bool {
        false
    }
    /// Inertia matrix of the controller's model with parameters `p` at the last evaluated
    /// state (for monitors).
    fn inertia_matrix_at(&mut self, q: &[f64], p: &[f64], out: &mut DMatrix<f64>) -> Result<()>;
}

/// What an evaluation clears in `J_p` before writing the entries of the pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Clear {
    /// Every entry (a `J_p` given by the caller).
    Everything,
    /// Only the entries the evaluation sums onto (a `J_p` already zero outside the pattern).
    SumsOnly,
}

/// The plant view of a tree [`Model`] (the controller's model: the known part, with the
/// uncertain bodies carrying their known inertia, usually zero) plus parameter blocks.
#[derive(Clone, Debug)]
pub struct TreePlant {
    pub(crate) model: Model,
    pub(crate) blocks: Vec<ParameterBlock>,
    pub(crate) offsets: Vec<usize>,
    np: usize,
    factorisation: Factorisation,
    input_jacobian: DMatrix<f64>,
    /// The regressor columns the blocks use, per body (n_bodies).
    regressor_columns: Vec<ParameterColumns>,
    /// The frames used as tetrahedron vertices by the blocks, each once, in block order.
    vertex_frames: Vec<usize>,
    /// The entries of `J_p` the blocks write (all others are zero).
    pattern: JacobianPattern,
    pub(crate) ws: Workspace,
}

#[derive(Clone, Debug)]
pub(crate) struct Workspace {
    pub(crate) data: Data,
    /// Generalized weight (left-hand side) of a unit mass at each frame used as a vertex.
    pub(crate) vertex_gravity: Vec<DVector<f64>>,
    tmp: DVector<f64>,
    pub(crate) damping: DVector<f64>,
    zeros: Vec<f64>,
    /// World axis and `a . (o x g)` of each joint (tetrahedron weights).
    joint_axis: Vec<Vector3<f64>>,
    joint_offset: Vec<f64>,
}

impl TreePlant {
    /// Builds the plant view. `input_jacobian` is `J_u` (n_u x n_q, constant; identity for
    /// one motor per joint). Validates the blocks, the mode and Assumption 1 (rank J_u = n_q).
    pub fn new(
        model: Model,
        blocks: Vec<ParameterBlock>,
        mode: CoriolisMode,
        input_jacobian: DMatrix<f64>,
    ) -> Result<Self> {
        let nq = model.nq();
        if input_jacobian.ncols() != nq {
            return Err(ControlError::Dimension {
                what: "input Jacobian J_u columns",
                expected: nq.to_string(),
                got: input_jacobian.ncols().to_string(),
            });
        }
        check_finite("input Jacobian J_u", input_jacobian.as_slice())?;
        if input_jacobian.rank(1e-10) < nq {
            return Err(ControlError::InputRank { nq });
        }
        let mut offsets = Vec::with_capacity(blocks.len());
        let mut np = 0;
        for b in &blocks {
            b.validate(&model)?;
            offsets.push(np);
            np += b.len();
        }
        let factorisation = match mode {
            CoriolisMode::Exact(f) => f,
            CoriolisMode::Reference { .. } => {
                return Err(ControlError::Block {
                    block: "reference".into(),
                    message: "the authors' controller form is its own plant view: build it with ReferencePlant::new (or AnyPlant::tree_view)".into(),
                })
            }
        };
        let nb = model.nbodies();
        let nf = model.frames().len();
        let ws = Workspace {
            data: Data::new(&model),
            vertex_gravity: vec![DVector::zeros(nq); nf],
            tmp: DVector::zeros(nq),
            damping: DVector::zeros(nq),
            zeros: vec![0.0; nq],
            joint_axis: vec![Vector3::zeros(); nq],
            joint_offset: vec![0.0; nq],
        };
        let mut regressor_columns = vec![ParameterColumns::NONE; nb];
        for b in &blocks {
            let (body, columns) = match b {
                ParameterBlock::RigidBody { body, .. } => (*body, ParameterColumns::ALL),
                ParameterBlock::PaperBody { body, .. } => {
                    (*body, ParameterColumns::from_columns(&PAPER_BODY_COLUMNS))
                }
                ParameterBlock::PaperBodyFullInertia { body, .. } => (
                    *body,
                    ParameterColumns::from_columns(&[0]).union(ParameterColumns::from_columns(
                        &FULL_INERTIA_STANDARD_COLUMNS,
                    )),
                ),
                _ => continue,
            };
            regressor_columns[body] = regressor_columns[body].union(columns);
        }
        let mut vertex_frames: Vec<usize> = Vec::new();
        for &v in blocks
            .iter()
            .filter_map(|b| b.tetrahedron_vertices())
            .flatten()
        {
            if !vertex_frames.contains(&v) {
                vertex_frames.push(v);
            }
        }
        let pattern = JacobianPattern::of_blocks(&blocks, &offsets, np, nq);
        Ok(Self {
            model,
            blocks,
            vertex_frames,
            pattern,
            offsets,
            np,
            factorisation,
            input_jacobian,
            regressor_columns,
            ws,
        })
    }

    /// The controller's model.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// Moves the joint frame of body `body` of the controller's model (identified kinematics;
    /// see [`Model::set_body_placement`]); no allocation.
    pub fn set_body_placement(
        &mut self,
        body: usize,
        placement: iorac_dynamics::Pose,
    ) -> Result<()> {
        Ok(self.model.set_body_placement(body, placement)?)
    }
    /// Moves a frame of the controller's model (e.g. a tetrahedron or sensor frame); no
    /// allocation.
    pub fn set_frame_placement(
        &mut self,
        frame: usize,
        placement: iorac_dynamics::Pose,
    ) -> Result<()> {
        Ok(self.model.set_frame_placement(frame, placement)?)
    }
    /// The parameter blocks.
    pub fn blocks(&self) -> &[ParameterBlock] {
        &self.blocks
    }
    /// Offset of each block's parameters in `p`.
    pub fn block_offsets(&self) -> &[usize] {
        &self.offsets
    }
    /// The entries of `J_p` that the evaluation writes; all others are zero.
    pub(crate) fn jacobian_pattern(&self) -> &JacobianPattern {
        &self.pattern
    }
    /// The Coriolis mode (always an exact factorisation; the authors' form is
    /// [`crate::ReferencePlant`]).
    pub fn mode(&self) -> CoriolisMode {
        CoriolisMode::Exact(self.factorisation)
    }

    /// Generalized weight (left-hand side) of a unit mass at every tetrahedron vertex:
    /// `G_c = -(a_c x (x - o_c)) . g` for each revolute joint c supporting the vertex,
    /// `G_c = -a_c . g` for a prismatic one. World poses in the workspace must be current
    /// (the regressor and the body Jacobians update them).
    pub(crate) fn update_vertex_gravity(&mut self) {
        // Revolute: G_c(x) = -(a_c x (x - o_c)) . g = -a_c . (x x g) + a_c . (o_c x g), i.e.
        // axis a_c and offset a_c . (o_c x g); prismatic: axis 0 and offset -a_c . g.
        let g = self.model.gravity();
        let ws = &mut self.ws;
        for c in 0..self.model.nq() {
            let Some(bc) = self.model.coordinate_body(c) else {
                continue;
            };
            let Some(pc) = ws.data.body_pose(bc) else {
                continue;
            };
            match self.model.bodies()[bc].joint.kind {
                JointKind::Revolute { axis } => {
                    let a = pc.rotation * axis;
                    ws.joint_axis[c] = a;
                    ws.joint_offset[c] = a.dot(&pc.translation.cross(&g));
                }
                JointKind::Prismatic { axis } => {
                    ws.joint_axis[c] = Vector3::zeros();
                    ws.joint_offset[c] = -(pc.rotation * axis).dot(&g);
                }
                JointKind::Fixed => {}
            }
        }
        for &v in &self.vertex_frames {
            let frame = &self.model.frames()[v];
            let out = ws.vertex_gravity[v].as_mut_slice();
            out.fill(0.0);
            let Some(body) = frame.body else {
                continue;
            };
            let Some(pose) = ws.data.body_pose(body) else {
                continue;
            };
            let xg = pose.transform_point(&frame.placement.translation).cross(&g);
            for &c in self.model.support(body) {
                out[c] = ws.joint_offset[c] - ws.joint_axis[c].dot(&xg);
            }
        }
    }

    /// Rows of the blocks that do not depend on the Coriolis form (damping, BMFLC, load
    /// rows of paper bodies).
    pub(crate) fn fill_common_rows(&self, t: f64, qdot: &[f64], jp: &mut DMatrix<f64>) {
        for (b, &off) in self.blocks.iter().zip(&self.offsets) {
            match b {
                ParameterBlock::JointDamping { coordinates, .. } => {
                    for (k, &c) in coordinates.iter().enumerate() {
                        jp[(off + k, c)] = qdot[c];
                    }
                }
                ParameterBlock::Bmflc {
                    coordinates,
                    frequencies,
                    time_in_regressor,
                    ..
                } => {
                    let eta = frequencies.len();
                    let tt = if *time_in_regressor { t } else { 0.0 };
                    // The channels share the frequencies: one sin_cos per frequency.
                    for (i, w) in frequencies.iter().enumerate() {
                        let (s, co) = (w * tt).sin_cos();
                        for (ch, &c) in coordinates.iter().enumerate() {
                            let base = off + ch * 2 * eta;
                            jp[(base + i, c)] = s;
                            jp[(base + eta + i, c)] = co;
                        }
                    }
                }
                ParameterBlock::PaperBody { vertices, .. }
                | ParameterBlock::PaperBodyFullInertia { vertices, .. } => {
                    let first = b.first_vertex_parameter().unwrap_or(4);
                    let g4 = self.ws.vertex_gravity[vertices[3]].as_slice();
                    let [g1, g2, g3] =
                        [0, 1, 2].map(|j| self.ws.vertex_gravity[vertices[j]].as_slice());
                    let np = jp.nrows();
                    // J_p is column-major: row r of column c at r + np c.
                    for (c, column) in jp.as_mut_slice().chunks_exact_mut(np).enumerate() {
                        column[off] = g4[c];
                        column[off + first] = g1[c] - g4[c];
                        column[off + first + 1] = g2[c] - g4[c];
                        column[off + first + 2] = g3[c] - g4[c];
                    }
                }
                ParameterBlock::RigidBody { .. } => {}
            }
        }
    }

    /// Checks the sizes of `p_hat` (n_p), `feedforward` (n_q) and `jp` (n_p x n_q).
    pub(crate) fn check_outputs(
        &self,
        p_hat: &[f64],
        feedforward: &DVector<f64>,
        jp: &DMatrix<f64>,
    ) -> Result<()> {
        let nq = self.model.nq();
        check_len("p_hat", p_hat.len(), self.np)?;
        check_len("feed-forward output", feedforward.len(), nq)?;
        if jp.nrows() != self.np || jp.ncols() != nq {
            return Err(ControlError::Dimension {
                what: "J_p output",
                expected: format!("{}x{}", self.np, nq),
                got: format!("{}x{}", jp.nrows(), jp.ncols()),
            });
        }
        Ok(())
    }

    /// [`PlantModel::evaluate`] for a `jp` that is already zero outside
    /// [`TreePlant::jacobian_pattern`], the entries the blocks write (e.g. a buffer that only
    /// this writes, zeroed once): writes those entries and no other, so that nothing has to
    /// be cleared.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn evaluate_pattern(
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
        self.check_outputs(p_hat, feedforward, jp)?;
        let f = self.factorisation;
        let clear = Clear::SumsOnly;
        self.evaluate_exact(t, q, qdot, zeta, zeta_dot, p_hat, f, clear, feedforward, jp)
    }

    /// The evaluation: clears `jp` as `clear` says, then writes the entries of the pattern.
    #[allow(clippy::too_many_arguments)]
    fn evaluate_exact(
        &mut self,
        t: f64,
        q: &[f64],
        qdot: &[f64],
        zeta: &[f64],
        zeta_dot: &[f64],
        p_hat: &[f64],
        factorisation: Factorisation,
        clear: Clear,
        feedforward: &mut DVector<f64>,
        jp: &mut DMatrix<f64>,
    ) -> Result<()> {
        let nq = self.model.nq();
        // u_f = M0 zeta_dot + C0 zeta + g0 + D0 qdot, and the regressor of the uncertain
        // bodies from the same recursion
        let needs_regressor = self.regressor_columns.iter().any(|c| !c.is_empty());
        if needs_regressor {
            inverse_dynamics_and_regressor_columns(
                &self.model,
                &mut self.ws.data,
                q,
                qdot,
                zeta,
                zeta_dot,
                factorisation,
                &self.regressor_columns,
            )?;
            self.update_vertex_gravity();
        } else {
            inverse_dynamics(
                &self.model,
                &mut self.ws.data,
                q,
                qdot,
                zeta,
                zeta_dot,
                factorisation,
            )?;
        }
        iorac_dynamics::damping_force(&self.model, qdot, &mut self.ws.damping)?;
        for ((out, tau), damping) in feedforward
            .iter_mut()
            .zip(self.ws.data.tau().as_slice())
            .zip(self.ws.damping.as_slice())
        {
            *out = tau + damping;
        }
        match clear {
            Clear::Everything => jp.as_mut_slice().fill(0.0),
            Clear::SumsOnly => {
                // The inertia rows of paper bodies are sums onto zero (their mass row starts
                // from the vertex weight of fill_common_rows); every other entry of the
                // pattern is assigned below.
                let np = self.np;
                for (b, &off) in self.blocks.iter().zip(&self.offsets) {
                    if let Some(first) = b.first_vertex_parameter() {
                        for column in jp.as_mut_slice().chunks_exact_mut(np.max(1)) {
                            column[off + 1..off + first].fill(0.0);
                        }
                    }
                }
            }
        }
        self.fill_common_rows(t, qdot, jp);
        let y = &self.ws.data;
        for (b, &off) in self.blocks.iter().zip(&self.offsets) {
            match b {
                ParameterBlock::RigidBody { body, .. } => {
                    let col0 = body * PARAMETERS_PER_BODY;
                    let full = y.regressor();
                    for k in 0..PARAMETERS_PER_BODY {
                        for c in 0..nq {
                            jp[(off + k, c)] = full[(c, col0 + k)];
                        }
                    }
                }
                ParameterBlock::PaperBody { body, .. } => {
                    let col0 = body * PARAMETERS_PER_BODY;
                    let yi = y.regressor_inertial();
                    // m (plus the 4th-vertex weight already in the row), Ixx, Iyy, Izz
                    for (k, col) in PAPER_BODY_COLUMNS.into_iter().enumerate() {
                        for c in 0..nq {
                            jp[(off + k, c)] += yi[(c, col0 + col)];
                        }
                    }
                }
                ParameterBlock::PaperBodyFullInertia { body, .. } => {
                    let col0 = body * PARAMETERS_PER_BODY;
                    let yi = y.regressor_inertial();
                    // m (plus the 4th-vertex weight already in the row), then the six tensor
                    // entries I_xx, I_xy, I_xz, I_yy, I_yz, I_zz
                    for c in 0..nq {
                        jp[(off, c)] += yi[(c, col0)];
                    }
                    for (k, &col) in FULL_INERTIA_STANDARD_COLUMNS.iter().enumerate() {
                        for c in 0..nq {
                            jp[(off + 1 + k, c)] += yi[(c, col0 + col)];
                        }
                    }
                }
                _ => {}
            }
        }
        // feedforward += J_p^T p_hat, column c of J_p (contiguous) dotted with p_hat; the terms
        // are added in the order of p_hat, skipping zero estimates (all of them in the
        // reduced view's evaluation, which passes p_hat = 0)
        if self.np > 0 && p_hat.iter().any(|&p| p != 0.0) {
            for (out, column) in feedforward
                .iter_mut()
                .zip(jp.as_slice().chunks_exact(self.np))
            {
                for (&j, &p) in column.iter().zip(p_hat) {
                    if p != 0.0 {
                        *out += j * p;
                    }
                }
            }
        }
        Ok(())
    }
}

impl PlantModel for TreePlant {
    fn nq(&self) -> usize {
        self.model.nq()
    }
    fn np(&self) -> usize {
        self.np
    }
    fn nu(&self) -> usize {
        self.input_jacobian.nrows()
    }
    fn parameter_names(&self) -> Vec<String> {
        self.blocks
            .iter()
            .flat_map(|b| b.parameter_names(&self.model))
            .collect()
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
        self.check_outputs(p_hat, feedforward, jp)?;
        let f = self.factorisation;
        let clear = Clear::Everything;
        self.evaluate_exact(t, q, qdot, zeta, zeta_dot, p_hat, f, clear, feedforward, jp)
    }
    fn input_jacobian(&self) -> &DMatrix<f64> {
        &self.input_jacobian
    }
    fn input_jacobian_is_constant(&self) -> bool {
        true
    }
    fn inertia_matrix_at(&mut self, q: &[f64], p: &[f64], out: &mut DMatrix<f64>) -> Result<()> {
        // M(p) = M0 + sum over inertial parameters: columns of the regressor with a = e_j.
        let nq = self.model.nq();
        check_len("p", p.len(), self.np)?;
        let m0 = iorac_dynamics::inertia_matrix(&self.model, &mut self.ws.data, q)?;
        out.copy_from(m0);
        for (blk, &off) in self.blocks.iter().zip(&self.offsets) {
            let (body, params): (usize, [f64; 10]) = match blk {
                ParameterBlock::RigidBody { body, .. } => {
                    let mut a = [0.0; 10];
                    a.copy_from_slice(&p[off..off + 10]);
                    (*body, a)
                }
                ParameterBlock::PaperBody { body, .. } => {
                    let x = &p[off..off + 7];
                    (
                        *body,
                        [x[0], 0.0, 0.0, 0.0, x[1], 0.0, x[2], 0.0, 0.0, x[3]],
                    )
                }
                ParameterBlock::PaperBodyFullInertia { body, .. } => {
                    let x = &p[off..off + 10];
                    (
                        *body,
                        [x[0], 0.0, 0.0, 0.0, x[1], x[2], x[4], x[3], x[5], x[6]],
                    )
                }
                _ => continue,
            };
            for j in 0..nq {
                for v in self.ws.tmp.iter_mut() {
                    *v = 0.0;
                }
                self.ws.tmp[j] = 1.0;
                regressor(
                    &self.model,
                    &mut self.ws.data,
                    q,
                    &self.ws.zeros,
                    &self.ws.zeros,
                    self.ws.tmp.as_slice(),
                    Factorisation::Christoffel,
                )?;
                let yi = self.ws.data.regressor_inertial();
                for i in 0..nq {
                    let mut s = 0.0;
                    for (k, pk) in params.iter().enumerate() {
                        s += yi[(i, body * 10 + k)] * pk;
                    }
                    out[(i, j)] += s;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use iorac_dynamics::{BodySpec, ModelBuilder, Pose, SpatialInertia};
    use nalgebra::Matrix3;

    /// A 4-joint arm with a payload (four vertex frames) on the last link and a tool on the
    /// third; its plant view has a full-inertia paper body, a rigid body, damping on three
    /// joints and a two-channel BMFLC.
    fn plant() -> TreePlant {
        let mut b = ModelBuilder::new().validate_inertia(false);
        let axes = [Vector3::z(), Vector3::y(), Vector3::y(), Vector3::x()];
        let mut parent: Option<String> = None;
        for (i, axis) in axes.iter().enumerate() {
            let name = format!("l{i}");
            let inertia = SpatialInertia::from_com(
                1.0 + 0.3 * i as f64,
                Vector3::new(0.0, 0.12, 0.01),
                Matrix3::from_diagonal(&Vector3::new(0.02, 0.01, 0.02)),
            );
            let placement = Pose::from_translation(Vector3::new(0.0, 0.25, 0.0));
            b.add_body(
                BodySpec::revolute(&name, parent.as_deref(), placement, *axis, inertia)
                    .with_damping(0.01),
            )
            .unwrap();
            parent = Some(name);
        }
        let at = |y: f64| Pose::from_translation(Vector3::new(0.0, y, 0.0));
        b.add_body(
            BodySpec::fixed("payload", Some("l3"), at(0.05), SpatialInertia::zero())
                .with_gravity(false),
        )
        .unwrap();
        b.add_body(BodySpec::fixed(
            "tool",
            Some("l2"),
            at(0.1),
            SpatialInertia::zero(),
        ))
        .unwrap();
        for (j, v) in [
            [0.05, 0.1, -0.02],
            [0.25, 0.12, 0.01],
            [0.12, 0.3, 0.03],
            [0.14, 0.15, 0.22],
        ]
        .iter()
        .enumerate()
        {
            let pose = Pose::from_translation(Vector3::new(v[0], v[1], v[2]));
            b.add_frame(&format!("v{j}"), "payload", pose).unwrap();
        }
        let model = b.build();
        let blocks = vec![
            ParameterBlock::PaperBodyFullInertia {
                name: "payload".into(),
                body: model.body_index("payload").unwrap(),
                vertices: [0, 1, 2, 3].map(|j| model.frame_index(&format!("v{j}")).unwrap()),
            },
            ParameterBlock::JointDamping {
                name: "damping".into(),
                coordinates: vec![0, 2, 3],
            },
            ParameterBlock::Bmflc {
                name: "tremor".into(),
                coordinates: vec![3, 1],
                frequencies: vec![25.0, 40.0],
                time_in_regressor: true,
            },
            ParameterBlock::RigidBody {
                name: "tool".into(),
                body: model.body_index("tool").unwrap(),
            },
        ];
        let mode = CoriolisMode::Exact(Factorisation::Christoffel);
        TreePlant::new(model, blocks, mode, DMatrix::identity(4, 4)).unwrap()
    }

    #[test]
    fn evaluation_writes_exactly_the_entries_of_the_pattern() {
        let mut plant = plant();
        let (nq, np) = (plant.nq(), plant.np());
        let pattern = plant.jacobian_pattern().clone();
        // body rows (10 + 10) in all 4 columns, 3 damping entries, 2 channels of 4 rows
        let listed: usize = (0..nq)
            .map(|c| pattern.column(c).iter().map(|r| r.len()).sum::<usize>())
            .sum();
        assert_eq!(listed, 20 * 4 + 3 + 2 * 4);
        let mut jp = DMatrix::from_element(np, nq, f64::NAN);
        let mut feedforward = DVector::zeros(nq);
        plant
            .evaluate_pattern(
                0.37,
                &[0.3, -0.2, 0.7, 0.1],
                &[0.4, -0.7, 0.3, 0.2],
                &[0.1, -0.3, 0.2, 0.05],
                &[-0.2, 0.1, 0.3, -0.4],
                &vec![0.0; np],
                &mut feedforward,
                &mut jp,
            )
            .unwrap();
        for c in 0..nq {
            for r in 0..np {
                assert_eq!(
                    !jp[(r, c)].is_nan(),
                    pattern.contains(r, c),
                    "entry ({r}, {c}) written: {}",
                    jp[(r, c)]
                );
            }
        }
    }

    #[test]
    fn pattern_evaluation_into_a_kept_buffer_equals_the_full_evaluation() {
        let mut plant = plant();
        let (nq, np) = (plant.nq(), plant.np());
        let mut kept = DMatrix::zeros(np, nq);
        let mut kept_feedforward = DVector::zeros(nq);
        let mut fresh = DMatrix::from_element(np, nq, f64::NAN);
        let mut fresh_feedforward = DVector::zeros(nq);
        let zeros = vec![0.0; np];
        let p: Vec<f64> = (0..np).map(|i| 0.1 * (i % 5) as f64 - 0.1).collect();
        for step in 0..20 {
            let s = f64::from(step);
            let q = [0.3 * s.sin(), -0.2 + 0.05 * s, 0.7 * (0.3 * s).cos(), 0.1];
            // zero rates on some steps: written entries that are exact zeros
            let qdot = [0.4 * (step % 3) as f64, -0.7, 0.0, 0.2 * (step % 2) as f64];
            let zeta = [0.1, -0.3 * s.cos(), 0.2, 0.05];
            let zeta_dot = [-0.2, 0.1, 0.3 * s.sin(), -0.4];
            let t = 0.004 * s;
            let estimate = if step % 2 == 0 { &zeros } else { &p };
            plant
                .evaluate_pattern(
                    t,
                    &q,
                    &qdot,
                    &zeta,
                    &zeta_dot,
                    estimate,
                    &mut kept_feedforward,
                    &mut kept,
                )
                .unwrap();
            fresh.fill(f64::NAN);
            plant
                .evaluate(
                    t,
                    &q,
                    &qdot,
                    &zeta,
                    &zeta_dot,
                    estimate,
                    &mut fresh_feedforward,
                    &mut fresh,
                )
                .unwrap();
            let bits = |m: &[f64]| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(kept.as_slice()),
                bits(fresh.as_slice()),
                "J_p, step {step}"
            );
            assert_eq!(
                bits(kept_feedforward.as_slice()),
                bits(fresh_feedforward.as_slice()),
                "feed-forward, step {step}"
            );
        }
    }
}
