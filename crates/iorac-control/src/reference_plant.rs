//! The authors' controller form (paper Eqs. 14-15 as their code computes them), for
//! comparison only: a plant view of its own beside [`TreePlant`]. Jacobian rates come from a
//! forward difference with step `fd_step` at `q + fd_step qdot`; the compensation uses the
//! rotational term `-J_w^T S(I w) J_w` and `J_p` the term `+J_w^T S(w) I J_w`
//! (docs/departures.md, ARM-D3). `Mdot - 2C` is then not skew and paper Eq. 16 holds only
//! approximately: this form violates the stability proof's assumptions and exists to
//! reproduce the authors' numbers (scenario `controller.factorisation = "reference"`).

use iorac_dynamics::{
    body_origin_jacobian, generalized_gravity, spatial::skew, Factorisation, Model,
};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::blocks::ParameterBlock;
use crate::error::{ControlError, Result};
use crate::plant::{CoriolisMode, PlantModel, TreePlant};

/// The authors' controller form on a tree model (module doc).
#[derive(Clone, Debug)]
pub struct ReferencePlant {
    /// The shared parts: the model, the blocks, the gravity rows of the tetrahedron vertices.
    tree: TreePlant,
    /// Forward-difference step (s; 0.002 in the authors' code).
    fd_step: f64,
    workspace: ReferenceWorkspace,
}

/// Per-call storage of [`ReferencePlant::evaluate`] (sizes: n_b bodies, n_q coordinates).
#[derive(Clone, Debug)]
struct ReferenceWorkspace {
    /// Body-origin Jacobians at q (n_b of 6 x n_q).
    jac: Vec<DMatrix<f64>>,
    /// Body-origin Jacobians at q + fd_step qdot (n_b of 6 x n_q).
    jac_ahead: Vec<DMatrix<f64>>,
    /// q + fd_step qdot (n_q).
    q_ahead: Vec<f64>,
    /// World rotational inertia of each body with the estimates added (n_b).
    inertia_world: Vec<Matrix3<f64>>,
    /// Mass of each body with the estimates added (n_b).
    mass: Vec<f64>,
    /// Estimated inertia matrix (n_q x n_q).
    m_hat: DMatrix<f64>,
    /// Estimated Coriolis matrix (n_q x n_q).
    c_hat: DMatrix<f64>,
    /// `J zeta_dot + Jdot zeta` of one body (6).
    six: DVector<f64>,
    /// `J_w zeta` of one body (first 3 of 6).
    six_b: DVector<f64>,
}

impl ReferencePlant {
    /// Builds the authors' form on `model` with `blocks` (paper bodies, damping and BMFLC
    /// blocks only) and the constant input Jacobian `input_jacobian` (n_u x n_q). Errors:
    /// a step that is not finite and positive, a body with a first moment (the authors'
    /// model has every mass at its frame origin), a rigid-body or full-inertia block.
    pub fn new(
        model: Model,
        blocks: Vec<ParameterBlock>,
        fd_step: f64,
        input_jacobian: DMatrix<f64>,
    ) -> Result<Self> {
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
        let (nq, nb) = (model.nq(), model.nbodies());
        let tree = TreePlant::new(
            model,
            blocks,
            CoriolisMode::Exact(Factorisation::Christoffel),
            input_jacobian,
        )?;
        Ok(Self {
            tree,
            fd_step,
            workspace: ReferenceWorkspace {
                jac: vec![DMatrix::zeros(6, nq); nb],
                jac_ahead: vec![DMatrix::zeros(6, nq); nb],
                q_ahead: vec![0.0; nq],
                inertia_world: vec![Matrix3::zeros(); nb],
                mass: vec![0.0; nb],
                m_hat: DMatrix::zeros(nq, nq),
                c_hat: DMatrix::zeros(nq, nq),
                six: DVector::zeros(6),
                six_b: DVector::zeros(6),
            },
        })
    }

    /// The tree view holding the model and the blocks.
    pub fn tree(&self) -> &TreePlant {
        &self.tree
    }
    /// The tree view, mutably (to move frames of the model).
    pub fn tree_mut(&mut self) -> &mut TreePlant {
        &mut self.tree
    }
    /// `CoriolisMode::Reference` with this step.
    pub fn mode(&self) -> CoriolisMode {
        CoriolisMode::Reference {
            fd_step: self.fd_step,
        }
    }
}

impl PlantModel for ReferencePlant {
    fn nq(&self) -> usize {
        self.tree.nq()
    }
    fn np(&self) -> usize {
        self.tree.np()
    }
    fn nu(&self) -> usize {
        self.tree.nu()
    }
    fn parameter_names(&self) -> Vec<String> {
        self.tree.parameter_names()
    }
    /// The authors' feed-forward torque and `J_p` (module doc); `t` is not used (their
    /// BMFLC rows have no time).
    fn evaluate(
        &mut self,
        _t: f64,
        q: &[f64],
        qdot: &[f64],
        zeta: &[f64],
        zeta_dot: &[f64],
        p_hat: &[f64],
        feedforward: &mut DVector<f64>,
        jp: &mut DMatrix<f64>,
    ) -> Result<()> {
        self.tree.check_outputs(p_hat, feedforward, jp)?;
        let tree = &mut self.tree;
        let nq = tree.model.nq();
        let nb = tree.model.nbodies();
        let h = self.fd_step;
        let ws = &mut self.workspace;
        let data = &mut tree.ws.data;
        for i in 0..nq {
            ws.q_ahead[i] = q[i] + h * qdot[i];
        }
        // Masses and world inertias per body, with the estimates of paper bodies added.
        for b in 0..nb {
            let inertia = &tree.model.bodies()[b].inertia;
            ws.mass[b] = inertia.mass;
            ws.inertia_world[b] = inertia.rotational;
        }
        for (blk, &off) in tree.blocks.iter().zip(&tree.offsets) {
            if let ParameterBlock::PaperBody { body, .. } = blk {
                ws.mass[*body] += p_hat[off];
                for k in 0..3 {
                    ws.inertia_world[*body][(k, k)] += p_hat[off + 1 + k];
                }
            }
        }
        for b in 0..nb {
            body_origin_jacobian(&tree.model, data, &ws.q_ahead, b)?;
            ws.jac_ahead[b].copy_from(data.jacobian());
        }
        for b in 0..nb {
            body_origin_jacobian(&tree.model, data, q, b)?;
            ws.jac[b].copy_from(data.jacobian());
            let r = data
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
        let g = generalized_gravity(&tree.model, data, q)?;
        *feedforward += g;
        iorac_dynamics::damping_force(&tree.model, qdot, &mut tree.ws.damping)?;
        *feedforward += &tree.ws.damping;
        jp.fill(0.0);
        // world poses are those of the last body Jacobian, at q
        tree.update_vertex_gravity();
        tree.fill_common_rows(0.0, qdot, jp);
        let ws = &mut self.workspace;
        let vertex_gravity = &tree.ws.vertex_gravity;
        let data = &tree.ws.data;
        for (blk, &off) in tree.blocks.iter().zip(&tree.offsets) {
            if let ParameterBlock::PaperBody { body, vertices, .. } = blk {
                let masses = ParameterBlock::vertex_masses(&p_hat[off..off + 7]);
                for (k, &v) in vertices.iter().enumerate() {
                    for c in 0..nq {
                        feedforward[c] += masses[k] * vertex_gravity[v][c];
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
                let r = data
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
        for (blk, &off) in tree.blocks.iter().zip(&tree.offsets) {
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
    fn input_jacobian(&self) -> &DMatrix<f64> {
        self.tree.input_jacobian()
    }
    fn input_jacobian_is_constant(&self) -> bool {
        true
    }
    fn inertia_matrix_at(&mut self, q: &[f64], p: &[f64], out: &mut DMatrix<f64>) -> Result<()> {
        self.tree.inertia_matrix_at(q, p, out)
    }
}
