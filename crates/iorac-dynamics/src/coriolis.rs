//! The Coriolis matrix C(q, qdot) of paper Eq. (1) in one sweep over the tree, for both
//! factorisations ([`Factorisation`]), in O(n d) (n coordinates, d the depth of the tree).
//!
//! With every quantity in world coordinates (about the world origin), the Jacobian of a body
//! has the columns `S_k` of the coordinates supporting it and its derivative the columns
//! `Sdot_k = V_k x S_k` (`V_k` the twist of the body of coordinate `k`), the same for every
//! body they move. So `C = sum_b J_b^T (I_b Jdot_b + B_b J_b)` collapses to subtree sums
//! (Carpentier et al., "The Pinocchio C++ library", SII 2019, and Featherstone, "Rigid Body
//! Dynamics Algorithms", 2008, Sec. 6.2, for the composite-body form): for a coordinate `k`
//! supporting coordinate `l` (or `k = l`),
//!
//! `C[k, l] = S_k . (Ic_l Sdot_l + Bc_l S_l)`,
//! `C[l, k] = Sdot_k . (Ic_l S_l) + S_k . (Bc_l^T S_l)`,
//!
//! with `Ic_l` and `Bc_l` the sums of `I_b` and of the world-frame operators `B_b` over the
//! subtree of `l`'s body; every other entry is zero.
//!
//! The world-frame operator of each factorisation is a structured 6 x 6 matrix:
//!
//! * Christoffel: the body-frame `B(V) W = 1/2 [V x* (I W) + I (V x W) + W x* (I V)]` less the
//!   `I (V x W)` that the world-frame `Jdot` carries, `B = sym(A) + 1/2 D(h)` with
//!   `A = V x* I`, `h = I V` the momentum and `D(h) W = W x* h` (skew). `sym(A)` is
//!   `[[T, 1/2 S(p)], [-1/2 S(p), 0]]` with `p` the linear momentum and the symmetric
//!   `T = 1/2 [S(w) I_o - I_o S(w)] - 1/2 [S(v) S(h_o) + S(h_o) S(v)]` (`I_o`, `h_o` about the
//!   world origin, `V = (w, v)`), so a subtree needs `Ic`, the momentum sum `hc = (Lc, pc)`
//!   and `Tc`: `Bc S = (Tc S_w + 1/2 S_w x Lc, S_w x pc)` and
//!   `Bc^T S = (Tc S_w + pc x S_v - 1/2 S_w x Lc, 0)`.
//! * Body-Jacobian: the body-frame `B_b - I_b (V x)` acts on the angular part only,
//!   `[[S(w) I_o - S(h) S(v), 0], [-S(p), 0]]` (body origin, body axes); in world coordinates
//!   `E_b = [[Q_b, 0], [-S(p), 0]]` with `Q_b = R (S(w) I_o - S(h) S(v)) R^T - S(o) S(p)`
//!   (`o` the body origin), so a subtree needs `Ic`, `pc` and the 3 x 3 sum `Qc`.
//!
//! Both give the `C` of the body-by-body definitions (see [`crate::spatial::Factorisation`]).

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::data::Data;
use crate::dynamics::{check_include, check_state, included};
use crate::kinematics::update_placements;
use crate::model::Model;
use crate::spatial::{Factorisation, Force, Motion, SpatialInertia};

/// Coriolis matrix C(q, qdot) of the chosen factorisation (module doc): O(n d).
pub fn coriolis_matrix<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qdot: &[f64],
    factorisation: Factorisation,
) -> crate::error::Result<&'a DMatrix<f64>> {
    coriolis_matrix_subset(model, data, q, qdot, factorisation, None)
}

/// [`coriolis_matrix`] of the bodies with `include[b] == true` (C0 of Eq. 3b).
pub fn coriolis_matrix_subset<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qdot: &[f64],
    factorisation: Factorisation,
    include: Option<&[bool]>,
) -> crate::error::Result<&'a DMatrix<f64>> {
    data.check_matches(model)?;
    check_state(model, q, qdot)?;
    check_include(model, include)?;
    update_placements(model, data, q);
    forward_sweep(model, data, qdot, factorisation, include);
    subtree_sums(model, data);
    let n = model.nq();
    let c = data.coriolis_matrix.as_mut_slice();
    for (l, &b) in model.coordinate_body.iter().enumerate() {
        let s = &data.world_motion[l];
        let inertia = &data.composite[b];
        let (f, h) = match factorisation {
            Factorisation::Christoffel => {
                christoffel_columns(&data.coriolis_block[b], &data.momentum[b], s)
            }
            Factorisation::BodyJacobian => {
                body_jacobian_columns(&data.coriolis_block[b], &data.momentum[b].f, s)
            }
        };
        // F = Ic Sdot_l + Bc S_l, G = Ic S_l, H = Bc^T S_l.
        let f = inertia.apply(&data.world_motion_rate[l]) + f;
        let g = inertia.apply(s);
        for &k in &model.support[b] {
            c[l * n + k] = data.world_motion[k].dot(&f);
            if k != l {
                c[k * n + l] = data.world_motion_rate[k].dot(&g) + data.world_motion[k].dot(&h);
            }
        }
    }
    Ok(&data.coriolis_matrix)
}

/// World twists, joint motions and their rates, and each body's share of the subtree sums
/// (world inertia, momentum, factorisation block); world poses current.
fn forward_sweep(
    model: &Model,
    data: &mut Data,
    qdot: &[f64],
    factorisation: Factorisation,
    include: Option<&[bool]>,
) {
    for (i, body) in model.bodies.iter().enumerate() {
        let mut velocity = match body.parent {
            Some(p) => data.world_velocity[p],
            None => Motion::zero(),
        };
        let pose = data.body_in_world[i];
        if let Some(c) = body.joint.coordinate {
            let s = model.joint_motions[i].in_world(&pose);
            velocity = velocity + s * qdot[c];
            data.world_motion[c] = s;
            data.world_motion_rate[c] = velocity.cross_motion(&s);
        }
        data.world_velocity[i] = velocity;
        if !included(include, i) || !model.massive[i] {
            data.composite[i] = SpatialInertia::zero();
            data.momentum[i] = Force::zero();
            data.coriolis_block[i] = Matrix3::zeros();
            continue;
        }
        // The body's inertia about its own origin in world axes, then about the world origin.
        let at_origin = body.inertia.rotated(&pose.rotation);
        let inertia = at_origin.translated(&pose.translation);
        let momentum = inertia.apply(&velocity);
        data.coriolis_block[i] = match factorisation {
            Factorisation::Christoffel => christoffel_block(&inertia, &velocity),
            Factorisation::BodyJacobian => {
                body_jacobian_block(&at_origin, &pose.translation, &velocity, &momentum.f)
            }
        };
        data.composite[i] = inertia;
        data.momentum[i] = momentum;
    }
}

/// Sums the body shares over every subtree (children before parents).
fn subtree_sums(model: &Model, data: &mut Data) {
    for (i, body) in model.bodies.iter().enumerate().rev() {
        if let Some(p) = body.parent {
            let (inertia, momentum, block) =
                (data.composite[i], data.momentum[i], data.coriolis_block[i]);
            data.composite[p] += inertia;
            data.momentum[p] += momentum;
            data.coriolis_block[p] += block;
        }
    }
}

/// The symmetric block `T = 1/2 [S(w) I_o - I_o S(w)] - 1/2 [S(v) S(h) + S(h) S(v)]` of one
/// body (inertia about the world origin, world twist `(w, v)`):
/// `S(w) I_o - I_o S(w) = X + X^T` with `X = S(w) I_o`, and
/// `S(v) S(h) + S(h) S(v) = h v^T + v h^T - 2 (v . h) 1`.
#[inline]
fn christoffel_block(inertia: &SpatialInertia, velocity: &Motion) -> Matrix3<f64> {
    let (w, v, h) = (&velocity.w, &velocity.v, &inertia.first_moment);
    let io = &inertia.rotational;
    let x = Matrix3::from_columns(&[
        w.cross(&io.column(0).into_owned()),
        w.cross(&io.column(1).into_owned()),
        w.cross(&io.column(2).into_owned()),
    ]);
    let vh = v.dot(h);
    let mut t = Matrix3::zeros();
    for a in 0..3 {
        for b in a..3 {
            let mut e = 0.5 * (x[(a, b)] + x[(b, a)]) - 0.5 * (h[a] * v[b] + v[a] * h[b]);
            if a == b {
                e += vh;
            }
            t[(a, b)] = e;
            t[(b, a)] = e;
        }
    }
    t
}

/// `F - Ic Sdot` and `H` of a Christoffel column: with `symA(S) = (Tc S_w + 1/2 pc x S_v,
/// -1/2 pc x S_w)` and `1/2 S x* hc` (`hc = (Lc, pc)`),
/// `Bc S = symA(S) + 1/2 S x* hc = (Tc S_w + 1/2 S_w x Lc, S_w x pc)` and
/// `Bc^T S = symA(S) - 1/2 S x* hc = (Tc S_w + pc x S_v - 1/2 S_w x Lc, 0)`.
#[inline]
fn christoffel_columns(t: &Matrix3<f64>, momentum: &Force, s: &Motion) -> (Force, Force) {
    let ts = t * s.w;
    let half_cross = s.w.cross(&momentum.n) * 0.5;
    (
        Force {
            n: ts + half_cross,
            f: s.w.cross(&momentum.f),
        },
        Force {
            n: ts + momentum.f.cross(&s.v) - half_cross,
            f: Vector3::zeros(),
        },
    )
}

/// The block `Q = S(w) J_o - S(h) S(v_o) - S(o) S(p)` of one body in world axes
/// (`at_origin`: its inertia about its origin `o` in world axes, first moment `h`; `v_o` the
/// velocity of `o`; `p` the linear momentum), with `S(a) S(b) = b a^T - (a . b) 1`.
#[inline]
fn body_jacobian_block(
    at_origin: &SpatialInertia,
    origin: &Vector3<f64>,
    velocity: &Motion,
    linear_momentum: &Vector3<f64>,
) -> Matrix3<f64> {
    let w = &velocity.w;
    let v_origin = velocity.v + w.cross(origin);
    let h = &at_origin.first_moment;
    let jo = &at_origin.rotational;
    let mut q = Matrix3::from_columns(&[
        w.cross(&jo.column(0).into_owned()),
        w.cross(&jo.column(1).into_owned()),
        w.cross(&jo.column(2).into_owned()),
    ]);
    q -= v_origin * h.transpose() + linear_momentum * origin.transpose();
    let diagonal = h.dot(&v_origin) + origin.dot(linear_momentum);
    for a in 0..3 {
        q[(a, a)] += diagonal;
    }
    q
}

/// `F - Ic Sdot` and `H` of a body-Jacobian column: `E S = (Qc S_w, -pc x S_w)`,
/// `E^T S = (Qc^T S_w + pc x S_v, 0)`.
#[inline]
fn body_jacobian_columns(q: &Matrix3<f64>, p: &Vector3<f64>, s: &Motion) -> (Force, Force) {
    (
        Force {
            n: q * s.w,
            f: s.w.cross(p),
        },
        Force {
            n: q.tr_mul(&s.w) + p.cross(&s.v),
            f: Vector3::zeros(),
        },
    )
}
