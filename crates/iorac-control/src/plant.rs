//! Eqs. (1)-(3), (15b), (15c), (16): the controller's view of a tree model. For the
//! controller's reference velocity `zeta` and its rate `zeta_dot` it gives the feed-forward
//! torque `J_p^T p_hat + u_f` (with `u_f = M0 zeta_dot + C0 zeta + h0`) and the parameter
//! Jacobian `J_p` whose rows come from the uncertain-parameter blocks.

use iorac_dynamics::{
    body_origin_jacobian, generalized_gravity, inverse_dynamics, inverse_dynamics_and_regressor,
    regressor, spatial::skew, Data, Factorisation, JointKind, Model, PARAMETERS_PER_BODY,
};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::blocks::{ParameterBlock, FULL_INERTIA_STANDARD_COLUMNS};
use crate::error::{check_finite, check_len, ControlError, Result};

/// Which Coriolis factorisation the controller compensates with (and builds `J_p` with).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CoriolisMode {
    /// A skew-consistent factorisation of the dynamics crate; the regressor uses the same one,
    /// so Eq. (16) holds to round-off and `Mdot - 2C` is skew, as the stability proof needs.
    Exact(Factorisation),
    /// The authors' controller, for comparison only: Jacobian rates by forward difference
    /// with step `fd_step` at `q + fd_step qdot`, rotational term `-J_w^T S(I w) J_w` in the
    /// compensation and `+J_w^T S(w) I J_w` in `J_p` (docs/departures.md#arm-d3, #arm-d4). `Mdot - 2C` is
    /// NOT skew and Eq. (16) does not hold exactly: this violates the proof's assumptions.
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

/// The plant view of a tree [`Model`] (the controller's model: the known part, with the
/// uncertain bodies carrying their known inertia, usually zero) plus parameter blocks.
#[derive(Clone, Debug)]
pub struct TreePlant {
    model: Model,
    blocks: Vec<ParameterBlock>,
    offsets: Vec<usize>,
    np: usize,
    mode: CoriolisMode,
    input_jacobian: DMatrix<f64>,
    /// Bodies whose regressor columns the blocks use.
    regressor_bodies: Vec<bool>,
    ws: Workspace,
}

#[derive(Clone, Debug)]
struct Workspace {
    data: Data,
    /// Generalized weight (left-hand side) of a unit mass at each frame used as a vertex.
    vertex_gravity: Vec<DVector<f64>>,
    tmp: DVector<f64>,
    damping: DVector<f64>,
    // reference mode
    jac: Vec<DMatrix<f64>>,
    jac_ahead: Vec<DMatrix<f64>>,
    q_ahead: Vec<f64>,
    zeros: Vec<f64>,
    /// World axis and `a . (o x g)` of each joint (tetrahedron weights).
    joint_axis: Vec<Vector3<f64>>,
    joint_offset: Vec<f64>,
    inertia_world: Vec<Matrix3<f64>>,
    mass: Vec<f64>,
    m_hat: DMatrix<f64>,
    c_hat: DMatrix<f64>,
    six: DVector<f64>,
    six_b: DVector<f64>,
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
        if let CoriolisMode::Reference { fd_step } = mode {
            if !(fd_step.is_finite() && fd_step > 0.0) {
                return Err(ControlError::Block {
                    block: "reference".into(),
                    message: format!("forward-difference step {fd_step} must be > 0"),
                });
            }
            for (i, b) in model.bodies().iter().enumerate() {
                if b.inertia.first_moment.norm() > 0.0 {
                    return Err(ControlError::Block {
                        block: "reference".into(),
                        message: format!(
                            "the reference factorisation needs every body's mass at its frame origin (the authors' model); body '{}' (index {i}) has a first moment",
                            b.name
                        ),
                    });
                }
            }
            if let Some(b) = blocks
                .iter()
                .find(|b| matches!(b, ParameterBlock::RigidBody { .. }))
            {
                return Err(ControlError::Block {
                    block: b.name().into(),
                    message: "rigid-body blocks are not available with the reference factorisation"
                        .into(),
                });
            }
            if let Some(b) = blocks
                .iter()
                .find(|b| matches!(b, ParameterBlock::PaperBodyFullInertia { .. }))
            {
                return Err(ControlError::Block {
                    block: b.name().into(),
                    message: "full-inertia paper bodies are not available with the reference factorisation; use an exact factorisation"
                        .into(),
                });
            }
        }
        let nb = model.nbodies();
        let nf = model.frames().len();
        let ws = Workspace {
            data: Data::new(&model),
            vertex_gravity: vec![DVector::zeros(nq); nf],
            tmp: DVector::zeros(nq),
            damping: DVector::zeros(nq),
            jac: vec![DMatrix::zeros(6, nq); nb],
            jac_ahead: vec![DMatrix::zeros(6, nq); nb],
            q_ahead: vec![0.0; nq],
            zeros: vec![0.0; nq],
            joint_axis: vec![Vector3::zeros(); nq],
            joint_offset: vec![0.0; nq],
            inertia_world: vec![Matrix3::zeros(); nb],
            mass: vec![0.0; nb],
            m_hat: DMatrix::zeros(nq, nq),
            c_hat: DMatrix::zeros(nq, nq),
            six: DVector::zeros(6),
            six_b: DVector::zeros(6),
        };
        let mut regressor_bodies = vec![false; nb];
        for b in &blocks {
            if let ParameterBlock::RigidBody { body, .. }
            | ParameterBlock::PaperBody { body, .. }
            | ParameterBlock::PaperBodyFullInertia { body, .. } = b
            {
                regressor_bodies[*body] = true;
            }
        }
        Ok(Self {
            model,
            blocks,
            offsets,
            np,
            mode,
            input_jacobian,
            regressor_bodies,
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
    /// The Coriolis mode.
    pub fn mode(&self) -> CoriolisMode {
        self.mode
    }

    /// Generalized weight (left-hand side) of a unit mass at every tetrahedron vertex:
    /// `G_c = -(a_c x (x - o_c)) . g` for each revolute joint c supporting the vertex,
    /// `G_c = -a_c . g` for a prismatic one. World poses in the workspace must be current
    /// (the regressor and the body Jacobians update them).
    fn update_vertex_gravity(&mut self) {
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
        for b in &self.blocks {
            let Some(vertices) = b.tetrahedron_vertices() else {
                continue;
            };
            for &v in vertices {
                let frame = &self.model.frames()[v];
                let out = &mut ws.vertex_gravity[v];
                out.fill(0.0);
                let Some(pose) = frame.body.and_then(|body| ws.data.body_pose(body)) else {
                    continue;
                };
                let xg = pose.transform_point(&frame.placement.translation).cross(&g);
                for &c in self.model.frame_support(v) {
                    out[c] = ws.joint_offset[c] - ws.joint_axis[c].dot(&xg);
                }
            }
        }
    }

    /// Rows of the blocks that do not depend on the Coriolis form (damping, BMFLC, load
    /// rows of paper bodies).
    fn fill_common_rows(&self, t: f64, qdot: &[f64], jp: &mut DMatrix<f64>) {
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
                    for (ch, &c) in coordinates.iter().enumerate() {
                        let base = off + ch * 2 * eta;
                        for (i, w) in frequencies.iter().enumerate() {
                            let (s, co) = (w * tt).sin_cos();
                            jp[(base + i, c)] = s;
                            jp[(base + eta + i, c)] = co;
                        }
                    }
                }
                ParameterBlock::PaperBody { vertices, .. }
                | ParameterBlock::PaperBodyFullInertia { vertices, .. } => {
                    let first = b.first_vertex_parameter().unwrap_or(4);
                    let g4 = &self.ws.vertex_gravity[vertices[3]];
                    for j in 0..3 {
                        let gj = &self.ws.vertex_gravity[vertices[j]];
                        for c in 0..jp.ncols() {
                            jp[(off + first + j, c)] = gj[c] - g4[c];
                        }
                    }
                    for c in 0..jp.ncols() {
                        jp[(off, c)] = g4[c];
                    }
                }
                ParameterBlock::RigidBody { .. } => {}
            }
        }
    }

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
        feedforward: &mut DVector<f64>,
        jp: &mut DMatrix<f64>,
    ) -> Result<()> {
        let nq = self.model.nq();
        // u_f = M0 zeta_dot + C0 zeta + g0 + D0 qdot, and the regressor of the uncertain
        // bodies from the same recursion
        let needs_regressor = self.regressor_bodies.iter().any(|&b| b);
        if needs_regressor {
            inverse_dynamics_and_regressor(
                &self.model,
                &mut self.ws.data,
                q,
                qdot,
                zeta,
                zeta_dot,
                factorisation,
                Some(&self.regressor_bodies),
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
        feedforward.copy_from(self.ws.data.tau());
        iorac_dynamics::damping_force(&self.model, qdot, &mut self.ws.damping)?;
        *feedforward += &self.ws.damping;
        jp.fill(0.0);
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
                    for (k, col) in [(0usize, 0usize), (1, 4), (2, 6), (3, 9)] {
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
        // feedforward += J_p^T p_hat
        for i in 0..self.np {
            let p = p_hat[i];
            if p != 0.0 {
                for c in 0..nq {
                    feedforward[c] += jp[(i, c)] * p;
                }
            }
        }
        Ok(())
    }

    /// The authors' controller (docs/departures.md#arm-d3 and #arm-d4).
    #[allow(clippy::too_many_arguments)]
    fn evaluate_reference(
        &mut self,
        q: &[f64],
        qdot: &[f64],
        zeta: &[f64],
        zeta_dot: &[f64],
        p_hat: &[f64],
        h: f64,
        feedforward: &mut DVector<f64>,
        jp: &mut DMatrix<f64>,
    ) -> Result<()> {
        let nq = self.model.nq();
        let nb = self.model.nbodies();
        let ws = &mut self.ws;
        for i in 0..nq {
            ws.q_ahead[i] = q[i] + h * qdot[i];
        }
        // Masses and world inertias per body, with the estimates of paper bodies added.
        for b in 0..nb {
            let inertia = &self.model.bodies()[b].inertia;
            ws.mass[b] = inertia.mass;
            ws.inertia_world[b] = inertia.rotational;
        }
        for (blk, &off) in self.blocks.iter().zip(&self.offsets) {
            if let ParameterBlock::PaperBody { body, .. } = blk {
                ws.mass[*body] += p_hat[off];
                for k in 0..3 {
                    ws.inertia_world[*body][(k, k)] += p_hat[off + 1 + k];
                }
            }
        }
        for b in 0..nb {
            body_origin_jacobian(&self.model, &mut ws.data, &ws.q_ahead, b)?;
            ws.jac_ahead[b].copy_from(ws.data.jacobian());
        }
        for b in 0..nb {
            body_origin_jacobian(&self.model, &mut ws.data, q, b)?;
            ws.jac[b].copy_from(ws.data.jacobian());
            let r = ws
                .data
                .body_pose(b)
                .map(|p| p.rotation)
                .unwrap_or_else(Matrix3::identity);
            ws.inertia_world[b] = r * ws.inertia_world[b] * r.transpose();
        }
        // M_hat and C_hat = C_cor + C_cen
        ws.m_hat.fill(0.0);
        ws.c_hat.fill(0.0);
        for b in 0..nb {
            let m = ws.mass[b];
            let iw = ws.inertia_world[b];
            if m == 0.0 && iw.norm() == 0.0 {
                continue;
            }
            let j = &ws.jac[b];
            let ja = &ws.jac_ahead[b];
            // angular velocity
            let mut w = Vector3::zeros();
            for c in 0..nq {
                for k in 0..3 {
                    w[k] += j[(k + 3, c)] * qdot[c];
                }
            }
            let s_iw = skew(&(iw * w));
            for r in 0..nq {
                for c in 0..nq {
                    let mut mm = 0.0;
                    let mut cc = 0.0;
                    for k in 0..3 {
                        let jdot_v = (ja[(k, c)] - j[(k, c)]) / h;
                        mm += m * j[(k, r)] * j[(k, c)];
                        cc += m * j[(k, r)] * jdot_v;
                    }
                    for k in 0..3 {
                        for l in 0..3 {
                            let jdot_w = (ja[(l + 3, c)] - j[(l + 3, c)]) / h;
                            mm += j[(k + 3, r)] * iw[(k, l)] * j[(l + 3, c)];
                            cc += j[(k + 3, r)] * iw[(k, l)] * jdot_w;
                            cc -= j[(k + 3, r)] * s_iw[(k, l)] * j[(l + 3, c)];
                        }
                    }
                    ws.m_hat[(r, c)] += mm;
                    ws.c_hat[(r, c)] += cc;
                }
            }
        }
        // feedforward = M_hat zeta_dot + C_hat zeta + g_known + D qdot + sum c_j G_j
        let zd = nalgebra::DVectorView::from_slice(zeta_dot, nq);
        let z = nalgebra::DVectorView::from_slice(zeta, nq);
        feedforward.gemv(1.0, &ws.m_hat, &zd, 0.0);
        feedforward.gemv(1.0, &ws.c_hat, &z, 1.0);
        let g = generalized_gravity(&self.model, &mut ws.data, q)?;
        *feedforward += g;
        iorac_dynamics::damping_force(&self.model, qdot, &mut ws.damping)?;
        *feedforward += &ws.damping;
        jp.fill(0.0);
        // world poses are those of the last body Jacobian, at q
        self.update_vertex_gravity();
        self.fill_common_rows(0.0, qdot, jp);
        let ws = &mut self.ws;
        for (blk, &off) in self.blocks.iter().zip(&self.offsets) {
            if let ParameterBlock::PaperBody { body, vertices, .. } = blk {
                let masses = ParameterBlock::vertex_masses(&p_hat[off..off + 7]);
                for (k, &v) in vertices.iter().enumerate() {
                    for c in 0..nq {
                        feedforward[c] += masses[k] * ws.vertex_gravity[v][c];
                    }
                }
                let j = &ws.jac[*body];
                let ja = &ws.jac_ahead[*body];
                // six = J zeta_dot + Jdot zeta (linear; angular), w = J_w qdot
                let mut w = Vector3::zeros();
                for k in 0..6 {
                    let mut s = 0.0;
                    for c in 0..nq {
                        s += j[(k, c)] * zeta_dot[c] + (ja[(k, c)] - j[(k, c)]) / h * zeta[c];
                    }
                    ws.six[k] = s;
                }
                for k in 0..3 {
                    let mut s = 0.0;
                    let mut jz = 0.0;
                    for c in 0..nq {
                        s += j[(k + 3, c)] * qdot[c];
                        jz += j[(k + 3, c)] * zeta[c];
                    }
                    w[k] = s;
                    ws.six_b[k] = jz;
                }
                // world poses are those of the body Jacobians at q (above)
                let r = ws
                    .data
                    .body_pose(*body)
                    .map(|p| p.rotation)
                    .unwrap_or_else(Matrix3::identity);
                let jw_zeta = Vector3::new(ws.six_b[0], ws.six_b[1], ws.six_b[2]);
                let alpha = Vector3::new(ws.six[3], ws.six[4], ws.six[5]);
                let sw = skew(&w);
                for c in 0..nq {
                    // mass row: J_v^T (J_v zeta_dot + Jdot_v zeta)
                    let mut s = 0.0;
                    for k in 0..3 {
                        s += j[(k, c)] * ws.six[k];
                    }
                    jp[(off, c)] += s;
                }
                for l in 0..3 {
                    let e = r.column(l).into_owned();
                    let el = e * e.transpose();
                    let v = el * alpha + sw * (el * jw_zeta);
                    for c in 0..nq {
                        let mut s = 0.0;
                        for k in 0..3 {
                            s += j[(k + 3, c)] * v[k];
                        }
                        jp[(off + 1 + l, c)] += s;
                    }
                }
            }
        }
        // damping blocks (p_hat compensates damping through J_p^T p_hat)
        for (blk, &off) in self.blocks.iter().zip(&self.offsets) {
            if matches!(
                blk,
                ParameterBlock::JointDamping { .. } | ParameterBlock::Bmflc { .. }
            ) {
                for i in off..off + blk.len() {
                    for c in 0..nq {
                        feedforward[c] += jp[(i, c)] * p_hat[i];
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
        match self.mode {
            CoriolisMode::Exact(f) => {
                self.evaluate_exact(t, q, qdot, zeta, zeta_dot, p_hat, f, feedforward, jp)
            }
            CoriolisMode::Reference { fd_step } => {
                self.evaluate_reference(q, qdot, zeta, zeta_dot, p_hat, fd_step, feedforward, jp)
            }
        }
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
