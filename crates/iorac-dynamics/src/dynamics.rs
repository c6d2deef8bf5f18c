//! Eq. (1) terms of a tree: inertia matrix M(q) (CRBA), Coriolis matrix C(q, qdot) (in
//! [`crate::coriolis`]), generalized gravity g(q), viscous damping, Slotine-Li inverse dynamics
//! `tau = M(q) a + C(q, qdot) v + g(q)` in O(n), forward dynamics and energies.
//!
//! Sign convention (paper Eq. 1): generalized forces on the left-hand side,
//! `M qddot + C qdot + g + D qdot = tau`.

use nalgebra::{DMatrix, DVector};

use crate::articulated::articulated_body_pass;
pub use crate::coriolis::{coriolis_matrix, coriolis_matrix_subset};
use crate::data::Data;
use crate::error::{
    all_finite_of_length, check_each_vector, check_len, check_vector, check_vectors, DynamicsError,
    Result,
};
use crate::kinematics::{gravity_in_body_of, update_local_placements, update_placements};
use crate::model::Model;
use crate::spatial::{Factorisation, Force, Motion, SpatialInertia};

#[inline]
pub(crate) fn included(include: Option<&[bool]>, body: usize) -> bool {
    include.is_none_or(|m| m.get(body).copied().unwrap_or(false))
}

pub(crate) fn check_include(model: &Model, include: Option<&[bool]>) -> Result<()> {
    match include {
        Some(m) => check_len("body selection", m.len(), model.nbodies()),
        None => Ok(()),
    }
}

/// Gravity wrench (left-hand side, `-weight`) on body `i` in body coordinates, including
/// the point weights fixed on it: `(h x (-g_b), -m g_b)` plus [`add_point_weights`].
#[inline]
pub(crate) fn gravity_wrench(
    model: &Model,
    data: &Data,
    i: usize,
    include: Option<&[bool]>,
) -> Force {
    let mut f = Force::zero();
    let g = data.gravity_in_body[i];
    let body = &model.bodies[i];
    if body.gravity_enabled && included(include, i) {
        let inertia = &body.inertia;
        f = Force {
            n: inertia.first_moment.cross(&(-g)),
            f: -g * inertia.mass,
        };
    }
    add_point_weights(model, data, i, &mut f);
    f
}

/// Adds to `f` the gravity wrenches (left-hand side) of the point weights fixed on body
/// `i`, body coordinates: `(p x (-m_k g_b), -m_k g_b)` for each point weight `k` at `p`.
#[inline]
fn add_point_weights(model: &Model, data: &Data, i: usize, f: &mut Force) {
    let g = data.gravity_in_body[i];
    for &k in model.point_weights_of(i) {
        let pw = &model.point_weights[k];
        let p = model.frames[pw.frame].placement.translation;
        let force = -g * pw.mass;
        f.n += p.cross(&force);
        f.f += force;
    }
}

/// What the base acceleration `-g` of a [`torque_pass`] leaves out of body `i`'s weight
/// wrench (gravity in the body current): minus the weight of a massive body with gravity
/// disabled, `(h x g, m g)`, plus the point weights fixed on it.
#[inline]
fn weight_corrections(model: &Model, data: &Data, i: usize) -> Force {
    let body = &model.bodies[i];
    let mut f = Force::zero();
    if !body.gravity_enabled && model.massive[i] {
        let g = data.gravity_in_body[i];
        let inertia = &body.inertia;
        f = Force {
            n: inertia.first_moment.cross(&g),
            f: g * inertia.mass,
        };
    }
    add_point_weights(model, data, i, &mut f);
    f
}

/// Slotine-Li recursive pass (placements must be current): writes
/// `M a + C(q, qdot) v` (if `inertial`) plus `g(q)` (if `gravity`) into `data.tau`; with
/// neither, only the forward pass (velocities, accelerations and gravity in the body
/// axes; `data.tau` untouched). The forward-pass quantities are left in `data` for the
/// regressor.
///
/// With `v = qdot` bit for bit and the Christoffel factorisation (ordinary inverse
/// dynamics) it runs [`recursive_pass`] written for that case: the reference twists are
/// the twists and are not propagated a second time.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn slotine_li_pass(
    model: &Model,
    data: &mut Data,
    qdot: &[f64],
    v: &[f64],
    a: &[f64],
    factorisation: Factorisation,
    inertial: bool,
    gravity: bool,
    include: Option<&[bool]>,
) {
    let terms = PassTerms {
        inertial,
        gravity,
        include,
    };
    if factorisation == Factorisation::Christoffel && same_bits(qdot, v) {
        recursive_pass::<true, false>(model, data, qdot, v, Some(a), factorisation, terms);
    } else {
        recursive_pass::<false, false>(model, data, qdot, v, Some(a), factorisation, terms);
    }
}

/// `M a + C(q, qdot) v + g(q)` of the bodies in `include` (all for `None`) into `data.tau`
/// (placements must be current; `a = None` is `a = 0`), by the fastest form of
/// [`recursive_pass`] that gives it: the reference twists not propagated when they are the
/// twists, and, with every body included, gravity entered as an acceleration `-g` of the
/// base (Featherstone, "Rigid Body Dynamics Algorithms", 2008, Sec. 5.3) instead of a
/// weight wrench on every body. The forward-pass quantities left in `data` are then not
/// the kinematics: use [`slotine_li_pass`] where they are read.
pub(crate) fn torque_pass(
    model: &Model,
    data: &mut Data,
    qdot: &[f64],
    v: &[f64],
    a: Option<&[f64]>,
    factorisation: Factorisation,
    include: Option<&[bool]>,
) {
    let terms = PassTerms {
        inertial: true,
        gravity: true,
        include,
    };
    let twist_reference = factorisation == Factorisation::Christoffel && same_bits(qdot, v);
    let pass = recursive_pass_of(twist_reference, include.is_none());
    pass(model, data, qdot, v, a, factorisation, terms);
}

/// A [`recursive_pass`] (its arguments after the two constant ones).
type RecursivePass =
    fn(&Model, &mut Data, &[f64], &[f64], Option<&[f64]>, Factorisation, PassTerms);

/// The [`recursive_pass`] with `TWIST_REFERENCE = twist_reference` and
/// `BASE_GRAVITY = base_gravity`.
fn recursive_pass_of(twist_reference: bool, base_gravity: bool) -> RecursivePass {
    match (twist_reference, base_gravity) {
        (true, true) => recursive_pass::<true, true>,
        (true, false) => recursive_pass::<true, false>,
        (false, true) => recursive_pass::<false, true>,
        (false, false) => recursive_pass::<false, false>,
    }
}

/// `x` and `y` hold the same numbers bit for bit (the same slice, or equal copies).
#[inline]
pub(crate) fn same_bits(x: &[f64], y: &[f64]) -> bool {
    std::ptr::eq(x, y)
        || (x.len() == y.len() && x.iter().zip(y).all(|(a, b)| a.to_bits() == b.to_bits()))
}

/// Which terms a [`recursive_pass`] adds into `data.tau`.
#[derive(Clone, Copy)]
pub(crate) struct PassTerms<'a> {
    /// `M a + C(q, qdot) v` of the included massive bodies.
    inertial: bool,
    /// `g(q)` of the included bodies and of every point weight.
    gravity: bool,
    /// Bodies counted (`None`: all).
    include: Option<&'a [bool]>,
}

/// The Slotine-Li recursive Newton-Euler pass behind [`slotine_li_pass`] and
/// [`torque_pass`] (placements current; `a = None` is `a = 0`).
///
/// With `TWIST_REFERENCE` the caller guarantees `v = qdot` and the Christoffel
/// factorisation: the reference twists are the twists (stored as they are) and the
/// velocity product is `v x* I v`, the same operations on the same numbers as the general
/// form takes for `w = v`, so the same `data.tau`.
///
/// With `BASE_GRAVITY` the caller guarantees both terms and every body included: the base
/// accelerates at `-g`, so each body's acceleration carries its `-g` and `I (a - g)` holds
/// the weight wrench `(h x (-g), -m g)`. Only a model with `gravity_corrections` then
/// needs gravity in the body axes, to take the weight off the bodies without gravity and
/// to add the point weights ([`weight_corrections`]); otherwise `data.gravity_in_body` is
/// not written. The torques are those of the separate weight wrenches up to rounding (a
/// different order of the same sums).
#[inline]
fn recursive_pass<const TWIST_REFERENCE: bool, const BASE_GRAVITY: bool>(
    model: &Model,
    data: &mut Data,
    qdot: &[f64],
    v: &[f64],
    a: Option<&[f64]>,
    factorisation: Factorisation,
    terms: PassTerms,
) {
    for (i, body) in model.bodies.iter().enumerate() {
        if !BASE_GRAVITY || model.gravity_corrections {
            data.gravity_in_body[i] = gravity_in_body_of(model, data, i);
        }
        let x = &data.body_in_parent[i];
        let (mut vel, mut wel, mut acc) = match body.parent {
            Some(p) if model.same_frame_as_parent[i] => (
                data.velocity[p],
                data.reference_velocity[p],
                data.acceleration[p],
            ),
            Some(p) => (
                x.motion_to_child(&data.velocity[p]),
                if TWIST_REFERENCE {
                    Motion::zero()
                } else {
                    x.motion_to_child(&data.reference_velocity[p])
                },
                x.motion_to_child(&data.acceleration[p]),
            ),
            // The base's acceleration (0, -g) in the root's axes: without an angular part
            // its transform is the rotation of the linear part (R^T (v + 0 x p)).
            None if BASE_GRAVITY => (
                Motion::zero(),
                Motion::zero(),
                Motion {
                    w: nalgebra::Vector3::zeros(),
                    v: x.rotation.transpose() * -model.gravity,
                },
            ),
            None => (Motion::zero(), Motion::zero(), Motion::zero()),
        };
        if let Some(c) = body.joint.coordinate {
            let s = &model.joint_motions[i];
            s.add_scaled(&mut vel, qdot[c]);
            if !TWIST_REFERENCE {
                s.add_scaled(&mut wel, v[c]);
            }
            // a = 0 added as a = 0 is (it can turn a -0 into +0)
            s.add_scaled(&mut acc, a.map_or(0.0, |a| a[c]));
            if body.parent.is_some() {
                // (at a root both twists are along S, and S x S = 0)
                let reference = if TWIST_REFERENCE { &vel } else { &wel };
                acc = acc + s.cross_scaled(reference, qdot[c]);
            }
        }
        if TWIST_REFERENCE {
            wel = vel;
        }
        data.velocity[i] = vel;
        if !TWIST_REFERENCE {
            // (with TWIST_REFERENCE the reference twists are the twists: not stored, not read)
            data.reference_velocity[i] = wel;
        }
        data.acceleration[i] = acc;
        let mut f = Force::zero();
        if terms.inertial && included(terms.include, i) && model.massive[i] {
            let inertia = &body.inertia;
            f = match factorisation {
                // With w = v the Christoffel form is v x* I v (the same numbers: the other
                // terms are exact zeros and halves).
                Factorisation::Christoffel if TWIST_REFERENCE || vel == wel => {
                    inertia.apply(&acc) + vel.cross_force(&inertia.apply(&vel))
                }
                // I a + 1/2 [v x* I w + I (v x w) + w x* I v], with the two products of I
                // by motions that are not twists added first: I (a + 1/2 v x w) + ...
                Factorisation::Christoffel => {
                    let turning = vel.cross_force(&inertia.apply(&wel))
                        + wel.cross_force(&inertia.apply(&vel));
                    inertia.apply(&(acc + vel.cross_motion(&wel) * 0.5)) + turning * 0.5
                }
                Factorisation::BodyJacobian => {
                    inertia.apply(&acc) + inertia.coriolis_wrench(factorisation, &vel, &wel)
                }
            };
        }
        if BASE_GRAVITY {
            if model.gravity_corrections {
                f += weight_corrections(model, data, i);
            }
        } else if terms.gravity {
            f += gravity_wrench(model, data, i, terms.include);
        }
        data.force[i] = f;
    }
    if terms.inertial || terms.gravity {
        backward_pass(model, data);
    }
}

/// Accumulates body wrenches towards the root and projects them on the joints into `tau`.
#[inline]
fn backward_pass(model: &Model, data: &mut Data) {
    for i in (0..model.bodies.len()).rev() {
        let body = &model.bodies[i];
        let f = data.force[i];
        if let Some(c) = body.joint.coordinate {
            data.tau[c] = model.joint_motions[i].dot(&f);
        }
        if let Some(p) = body.parent {
            let fp = if model.same_frame_as_parent[i] {
                f
            } else {
                data.body_in_parent[i].force_to_parent(&f)
            };
            data.force[p] += fp;
        }
    }
}

/// Checks the state (q, qdot) of a kernel: each of length `nq` with finite entries.
#[inline]
pub(crate) fn check_state(model: &Model, q: &[f64], qdot: &[f64]) -> Result<()> {
    check_vectors([("q", q), ("qdot", qdot)], model.nq())
}

/// Checks the four joint-space vectors of Slotine-Li inverse dynamics and of the regressor,
/// in the order q, qdot, v, a; `v` is not checked again when it is `qdot` (the same slice).
#[inline]
pub(crate) fn check_slotine_li_inputs(
    model: &Model,
    q: &[f64],
    qdot: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<()> {
    let n = model.nq();
    if all_finite_of_length([q, qdot, v, a], n) {
        Ok(())
    } else if std::ptr::eq(v, qdot) {
        check_each_vector([("q", q), ("qdot", qdot), ("a", a)], n)
    } else {
        check_each_vector([("q", q), ("qdot", qdot), ("v", v), ("a", a)], n)
    }
}

/// Slotine-Li inverse dynamics `tau = M(q) a + C(q, qdot) v + g(q)` for arbitrary `v`, `a`
/// (with `v = qdot` it is the ordinary inverse dynamics). O(n) recursive Newton-Euler.
/// Damping is not included (see [`damping_force`]).
#[allow(clippy::too_many_arguments)]
pub fn inverse_dynamics<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qdot: &[f64],
    v: &[f64],
    a: &[f64],
    factorisation: Factorisation,
) -> Result<&'a DVector<f64>> {
    inverse_dynamics_subset(model, data, q, qdot, v, a, factorisation, None)
}

/// [`inverse_dynamics`] counting only the bodies with `include[b] == true` (all bodies for
/// `None`); point weights always count. With the unknown bodies left out this is the known
/// part `M0 a + C0 v + g0` of paper Eq. (3).
#[allow(clippy::too_many_arguments)]
pub fn inverse_dynamics_subset<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qdot: &[f64],
    v: &[f64],
    a: &[f64],
    factorisation: Factorisation,
    include: Option<&[bool]>,
) -> Result<&'a DVector<f64>> {
    data.check_matches(model)?;
    check_slotine_li_inputs(model, q, qdot, v, a)?;
    check_include(model, include)?;
    update_local_placements(model, data, q);
    torque_pass(model, data, qdot, v, Some(a), factorisation, include);
    Ok(&data.tau)
}

/// The velocity-product and gravity bias `C(q, qdot) qdot + g(q)` (inverse dynamics at zero
/// acceleration). Independent of the factorisation.
pub fn bias_force<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qdot: &[f64],
) -> Result<&'a DVector<f64>> {
    data.check_matches(model)?;
    check_state(model, q, qdot)?;
    update_local_placements(model, data, q);
    bias_pass(model, data, qdot);
    Ok(&data.tau)
}

/// [`torque_pass`] with `v = qdot`, `a = 0`, all bodies (local placements current):
/// `C(q, qdot) qdot + g(q)` into `data.tau`, without a vector of zeros.
pub(crate) fn bias_pass(model: &Model, data: &mut Data, qdot: &[f64]) {
    torque_pass(
        model,
        data,
        qdot,
        qdot,
        None,
        Factorisation::Christoffel,
        None,
    );
}

/// Generalized gravity g(q) (left-hand side: `M qddot + C qdot + g = tau`), from the weight
/// of every body with gravity enabled and of every point weight.
pub fn generalized_gravity<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> Result<&'a DVector<f64>> {
    generalized_gravity_subset(model, data, q, None)
}

/// [`generalized_gravity`] of the bodies with `include[b] == true` plus all point weights.
pub fn generalized_gravity_subset<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    include: Option<&[bool]>,
) -> Result<&'a DVector<f64>> {
    data.check_matches(model)?;
    check_vector("q", q, model.nq())?;
    check_include(model, include)?;
    update_local_placements(model, data, q);
    for i in 0..model.bodies.len() {
        data.gravity_in_body[i] = gravity_in_body_of(model, data, i);
        data.force[i] = gravity_wrench(model, data, i, include);
    }
    backward_pass(model, data);
    data.gravity.copy_from(&data.tau);
    Ok(&data.gravity)
}

/// Viscous joint damping force `D qdot` (left-hand side), written into `out`.
pub fn damping_force(model: &Model, qdot: &[f64], out: &mut DVector<f64>) -> Result<()> {
    check_vector("qdot", qdot, model.nq())?;
    check_len("damping output", out.len(), model.nq())?;
    for (i, d) in model.damping.iter().enumerate() {
        out[i] = d * qdot[i];
    }
    Ok(())
}

/// Inertia matrix M(q) by the composite-rigid-body algorithm.
pub fn inertia_matrix<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> Result<&'a DMatrix<f64>> {
    inertia_matrix_subset(model, data, q, None)
}

/// Inertia matrix of the bodies with `include[b] == true` (the known part M0 of Eq. 3a when
/// the unknown bodies are left out).
pub fn inertia_matrix_subset<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    include: Option<&[bool]>,
) -> Result<&'a DMatrix<f64>> {
    data.check_matches(model)?;
    check_vector("q", q, model.nq())?;
    check_include(model, include)?;
    if model.nq() <= LOCAL_CRBA_MAX_NQ {
        update_local_placements(model, data, q);
        crba_local_pass(model, data, include);
    } else {
        update_placements(model, data, q);
        crba_pass(model, data, include);
    }
    Ok(&data.inertia_matrix)
}

/// Up to this many coordinates [`inertia_matrix_subset`] runs the CRBA in body
/// coordinates ([`crba_local_pass`]: no world poses, `I S` a column of the composite for
/// a coordinate axis, one force transform per (body, ancestor) pair below a root), above
/// it in world coordinates ([`crba_pass`], one pairing per pair). Measured (callgrind,
/// instructions a call, local / world): serial chains of 4 coordinates 0.77, 8: 0.95,
/// 16: 1.22; the UR5-like arm (6) 0.86, the upper-limb exoskeleton (7) 0.93, the human
/// body tree (41) 1.26. In time the body-coordinate pass loses earlier than in
/// instructions (each composite waits for its child's transform; the world transforms are
/// independent): the fastest batch (of about 100, `kernel_times` with each pass forced,
/// interleaved) took 1.43x the world pass's on the 8-joint chain, 0.85x on the UR5-like
/// arm.
const LOCAL_CRBA_MAX_NQ: usize = 7;

/// The composite-rigid-body pass in body coordinates into `data.inertia_matrix` (local
/// poses current; Featherstone 2008, Table 6.2): from the leaves, `F = Ic_b S_b` moved to
/// each ancestor `a` by its joint transform, `M[a, c] = S_a . F`, and the composite moved
/// to the parent and added; the upper triangle is written, then mirrored.
///
/// A root body's composite is read only for its own diagonal entry `S . Ic S`, so a child
/// of a root adds `s . Ic_child s` (`s`: the root's `S` in the child's axes) to that entry
/// instead of moving its whole composite, and a column's entry of a root is `s . F` with
/// `F` in the axes of the root's child, instead of `S . (X F)` (the same matrix up to
/// rounding).
pub(crate) fn crba_local_pass(model: &Model, data: &mut Data, include: Option<&[bool]>) {
    let n = model.nq();
    let m = data.inertia_matrix.as_mut_slice();
    for (i, body) in model.bodies.iter().enumerate() {
        data.composite[i] = if included(include, i) && model.massive[i] {
            body.inertia
        } else {
            SpatialInertia::zero()
        };
        match body.parent {
            None => {
                if let Some(c) = body.joint.coordinate {
                    m[c * n + c] = 0.0;
                }
            }
            Some(p) => {
                if model.bodies[p].parent.is_none() && model.bodies[p].joint.coordinate.is_some() {
                    data.root_motion_in_child[i] =
                        model.joint_motions[p].in_child(&data.body_in_parent[i]);
                }
            }
        }
    }
    for (i, body) in model.bodies.iter().enumerate().rev() {
        if let Some(c) = body.joint.coordinate {
            let column = &mut m[c * n..(c + 1) * n];
            let mut f = model.joint_motions[i].inertia_times(&data.composite[i]);
            let diagonal = model.joint_motions[i].dot(&f);
            if body.parent.is_none() {
                column[c] += diagonal;
            } else {
                column[c] = diagonal;
            }
            let mut j = i;
            while let Some(p) = model.bodies[j].parent {
                match (model.bodies[p].parent, model.bodies[p].joint.coordinate) {
                    (Some(_), coordinate) => {
                        f = data.body_in_parent[j].force_to_parent(&f);
                        if let Some(a) = coordinate {
                            column[a] = model.joint_motions[p].dot(&f);
                        }
                        j = p;
                    }
                    (None, Some(a)) => {
                        column[a] = data.root_motion_in_child[j].dot(&f);
                        break;
                    }
                    (None, None) => break,
                }
            }
        }
        if let Some(p) = body.parent {
            match (model.bodies[p].parent, model.bodies[p].joint.coordinate) {
                (Some(_), _) => {
                    let c = data.composite[i].to_parent(&data.body_in_parent[i]);
                    data.composite[p] += c;
                }
                (None, Some(a)) => {
                    let s = &data.root_motion_in_child[i];
                    m[a * n + a] += s.dot(&data.composite[i].apply(s));
                }
                (None, None) => {}
            }
        }
    }
    mirror_upper_triangle(m, n);
}

/// The composite-rigid-body pass into `data.inertia_matrix` (world poses current): column
/// c, rows of the coordinates supporting it (ancestors first),
/// `M[a, c] = S_a . (Ic_c S_c)` in world coordinates (Featherstone 2008, Sec. 6.2), each
/// written to both triangles (the entries of coordinates on different branches are the
/// zeros the matrix holds from its creation: only the CRBA writes it, always these
/// entries of the model the workspace was made for).
pub(crate) fn crba_pass(model: &Model, data: &mut Data, include: Option<&[bool]>) {
    composite_inertias_in_world(model, data, include);
    update_world_motions(model, data);
    let n = model.nq();
    let m = data.inertia_matrix.as_mut_slice();
    for (c, &b) in model.coordinate_body.iter().enumerate() {
        let momentum = data.composite[b].apply(&data.world_motion[c]);
        for &a in &model.support[b] {
            let entry = data.world_motion[a].dot(&momentum);
            m[c * n + a] = entry;
            m[a * n + c] = entry;
        }
    }
}

/// Copies the upper triangle of the column-major `n x n` matrix `m` onto its lower one.
#[inline]
pub(crate) fn mirror_upper_triangle(m: &mut [f64], n: usize) {
    for c in 0..n {
        for r in c + 1..n {
            m[c * n + r] = m[r * n + c];
        }
    }
}

/// Composite inertias in world coordinates (about the world origin) of the bodies with
/// `include[b] == true` into `data.composite`: each body's inertia moved to the world once,
/// then the subtrees summed (world poses current).
pub(crate) fn composite_inertias_in_world(
    model: &Model,
    data: &mut Data,
    include: Option<&[bool]>,
) {
    for (i, body) in model.bodies.iter().enumerate() {
        data.composite[i] = if included(include, i) && model.massive[i] {
            body.inertia.to_parent(&data.body_in_world[i])
        } else {
            SpatialInertia::zero()
        };
    }
    for (i, body) in model.bodies.iter().enumerate().rev() {
        if let Some(p) = body.parent {
            let c = data.composite[i];
            data.composite[p] += c;
        }
    }
}

/// The motion subspace of every coordinate in world coordinates into `data.world_motion`
/// (world poses current).
pub(crate) fn update_world_motions(model: &Model, data: &mut Data) {
    for (c, &b) in model.coordinate_body.iter().enumerate() {
        data.world_motion[c] = model.joint_motions[b].in_world(&data.body_in_world[b]);
    }
}

/// Forward dynamics: `qddot = M^-1 (tau - C qdot - g - D qdot)` by the articulated-body
/// algorithm in O(n) ([`crate::articulated`]). A joint with no articulated inertia (a
/// massless end of a chain: `M` singular) is [`DynamicsError::SingularInertia`].
pub fn forward_dynamics<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qdot: &[f64],
    tau: &[f64],
) -> Result<&'a DVector<f64>> {
    data.check_matches(model)?;
    check_vectors([("q", q), ("qdot", qdot), ("tau", tau)], model.nq())?;
    update_placements(model, data, q);
    articulated_body_pass(model, data, qdot, tau)?;
    Ok(&data.qddot)
}

/// Cholesky factorisation `A = L L^T` in place (lower triangle holds L). No allocation.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<()> {
    let n = a.nrows();
    check_len("Cholesky columns", a.ncols(), n)?;
    // Entry (row r, column c) is x[c * n + r].
    let x = a.as_mut_slice();
    for j in 0..n {
        let mut d = x[j * n + j];
        for k in 0..j {
            d -= x[k * n + j] * x[k * n + j];
        }
        if d <= 0.0 || !d.is_finite() {
            return Err(DynamicsError::SingularInertia { pivot: j, value: d });
        }
        let d = d.sqrt();
        x[j * n + j] = d;
        for i in (j + 1)..n {
            let mut s = x[j * n + i];
            for k in 0..j {
                s -= x[k * n + i] * x[k * n + j];
            }
            x[j * n + i] = s / d;
        }
    }
    Ok(())
}

/// Solves `L L^T x = b` in place with the factor of [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = l.nrows().min(b.len());
    let rows = l.nrows();
    let x = l.as_slice();
    let b = b.as_mut_slice();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= x[k * rows + i] * b[k];
        }
        b[i] = s / x[i * rows + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            s -= x[i * rows + k] * b[k];
        }
        b[i] = s / x[i * rows + i];
    }
}

/// Kinetic energy `1/2 qdot^T M(q) qdot`.
pub fn kinetic_energy(model: &Model, data: &mut Data, q: &[f64], qdot: &[f64]) -> Result<f64> {
    data.check_matches(model)?;
    check_state(model, q, qdot)?;
    inertia_matrix(model, data, q)?;
    let mut e = 0.0;
    for i in 0..model.nq() {
        for j in 0..model.nq() {
            e += 0.5 * qdot[i] * data.inertia_matrix[(i, j)] * qdot[j];
        }
    }
    Ok(e)
}

/// Potential energy of gravity: `-sum m g . p` over the bodies with gravity enabled (at their
/// centres of mass) and the point weights.
pub fn potential_energy(model: &Model, data: &mut Data, q: &[f64]) -> Result<f64> {
    data.check_matches(model)?;
    check_vector("q", q, model.nq())?;
    update_placements(model, data, q);
    let g = model.gravity;
    let mut e = 0.0;
    for (i, b) in model.bodies.iter().enumerate() {
        if b.gravity_enabled {
            let pose = &data.body_in_world[i];
            // m * (world position of com) = m p + R h
            let mp = pose.translation * b.inertia.mass + pose.rotation * b.inertia.first_moment;
            e -= g.dot(&mp);
        }
    }
    for pw in &model.point_weights {
        let p = crate::kinematics::frame_origin(data, &model.frames[pw.frame]);
        e -= pw.mass * g.dot(&p);
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::update_local_placements;
    use crate::{BodySpec, ModelBuilder, Pose};
    use nalgebra::{Matrix3, Vector3};

    /// A branched tree of revolute (coordinate and general axes) and prismatic joints.
    fn tree() -> Model {
        tree_with(None, false, false)
    }

    /// [`tree`] with gravity off on body `without_gravity` (massless if `massless`) and, if
    /// `point_weight`, a point weight of 0.8 kg on body `b5`.
    fn tree_with(without_gravity: Option<usize>, point_weight: bool, massless: bool) -> Model {
        let inertia = SpatialInertia::from_com(
            1.5,
            Vector3::new(0.05, -0.02, 0.2),
            Matrix3::new(0.02, 0.001, 0.0, 0.001, 0.025, 0.002, 0.0, 0.002, 0.015),
        );
        let place = Pose::new(
            nalgebra::Rotation3::from_euler_angles(0.2, -0.1, 0.4).into_inner(),
            Vector3::new(0.1, 0.0, 0.3),
        );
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
        let mut b = ModelBuilder::new();
        for (i, p) in parents.iter().enumerate() {
            let name = format!("b{i}");
            let inertia = if massless && without_gravity == Some(i) {
                SpatialInertia::zero()
            } else {
                inertia
            };
            let spec = if i == 4 {
                BodySpec::prismatic(&name, *p, place, axes[3], inertia)
            } else {
                BodySpec::revolute(&name, *p, place, axes[i % 4], inertia)
            };
            b.add_body(spec.with_gravity(without_gravity != Some(i)))
                .unwrap();
        }
        if point_weight {
            let at = Pose::from_translation(Vector3::new(0.02, 0.1, -0.05));
            b.add_frame("load", "b5", at).unwrap();
            b.add_point_weight("load", 0.8).unwrap();
        }
        b.build()
    }

    /// The pass written for `v = qdot` gives the numbers of the general pass, bit for bit:
    /// torques, twists, reference twists and accelerations, for `a = 0` (the bias) and a
    /// general `a`, all bodies and a subset, with and without gravity.
    #[test]
    fn twist_reference_pass_equals_the_general_pass() {
        let model = tree();
        let mut data = Data::new(&model);
        let q = [0.3, -0.7, 1.1, 0.4, 0.25, -1.3];
        let qdot = [1.2, -0.4, 0.0, 2.5, -0.8, 0.6];
        let a = [0.7, 1.9, -2.2, 0.0, 0.35, -0.1];
        let subset = [true, false, true, true, false, true];
        update_local_placements(&model, &mut data, &q);
        let bits = |x: &[Motion]| -> Vec<u64> {
            x.iter()
                .flat_map(|m| m.w.iter().chain(m.v.iter()))
                .map(|x| x.to_bits())
                .collect()
        };
        for acceleration in [None, Some(&a[..])] {
            for include in [None, Some(&subset[..])] {
                for gravity in [false, true] {
                    let terms = PassTerms {
                        inertial: true,
                        gravity,
                        include,
                    };
                    let run = |data: &mut Data, twist: bool| {
                        data.tau.fill(f64::NAN);
                        let f = Factorisation::Christoffel;
                        let pass = recursive_pass_of(twist, false);
                        pass(&model, data, &qdot, &qdot, acceleration, f, terms);
                        let tau: Vec<u64> = data.tau.iter().map(|x| x.to_bits()).collect();
                        (
                            tau,
                            bits(&data.velocity),
                            bits(&data.reference_velocity),
                            bits(&data.acceleration),
                        )
                    };
                    let general = run(&mut data, false);
                    assert!(general.0.iter().all(|x| !f64::from_bits(*x).is_nan()));
                    assert_eq!(
                        run(&mut data, true),
                        general,
                        "{acceleration:?} {include:?}"
                    );
                }
            }
        }
    }

    /// Gravity entered as the base's acceleration `-g` gives the torques of the separate
    /// weight wrenches to rounding, for `v = qdot` and a general `v`, both factorisations
    /// and `a = 0` (the bias pass); also with a body without gravity and with a point
    /// weight, whose corrections the pass adds (they change the torques by more than
    /// rounding, so a missing correction fails).
    #[test]
    fn base_gravity_pass_equals_the_weight_wrenches() {
        let q = [0.3, -0.7, 1.1, 0.4, 0.25, -1.3];
        let qdot = [1.2, -0.4, 0.0, 2.5, -0.8, 0.6];
        let v = [-0.3, 0.9, 1.4, -2.0, 0.1, 0.5];
        let a = [0.7, 1.9, -2.2, 0.0, 0.35, -0.1];
        let terms = PassTerms {
            inertial: true,
            gravity: true,
            include: None,
        };
        let close = |x: &DVector<f64>, y: &DVector<f64>| {
            let scale = y.amax().max(1.0);
            assert!((x - y).amax() <= 1e-14 * scale, "{x} against {y}");
        };
        let plain = tree();
        let mut plain_data = Data::new(&plain);
        update_local_placements(&plain, &mut plain_data, &q);
        let variants = [
            (None, false),
            (Some(3), false),
            (None, true),
            (Some(2), true),
        ];
        for (without_gravity, point_weight) in variants {
            let model = tree_with(without_gravity, point_weight, false);
            let corrected = without_gravity.is_some() || point_weight;
            assert_eq!(model.gravity_corrections, corrected);
            let mut data = Data::new(&model);
            update_local_placements(&model, &mut data, &q);
            for f in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
                for reference in [&qdot, &v] {
                    for acceleration in [None, Some(&a[..])] {
                        let run = |data: &mut Data, base: bool| {
                            let pass = recursive_pass_of(false, base);
                            pass(&model, data, &qdot, reference, acceleration, f, terms);
                            data.tau.clone()
                        };
                        let separate = run(&mut data, false);
                        close(&run(&mut data, true), &separate);
                        torque_pass(&model, &mut data, &qdot, reference, acceleration, f, None);
                        close(&data.tau, &separate);
                        let bias = acceleration.is_none()
                            && f == Factorisation::Christoffel
                            && reference == &qdot;
                        if bias {
                            bias_pass(&model, &mut data, &qdot);
                            close(&data.tau, &separate);
                        }
                        let other = &mut plain_data;
                        let pass = recursive_pass_of(false, true);
                        pass(&plain, other, &qdot, reference, acceleration, f, terms);
                        assert_eq!((&other.tau - &separate).amax() > 1e-3, corrected);
                    }
                }
            }
        }
    }

    /// A body without gravity that was massless when the model was built and gets its mass
    /// from `with_body_inertia` (a controller's adapted body) keeps its weight off.
    #[test]
    fn base_gravity_corrects_a_body_given_mass_after_the_build() {
        let q = [0.3, -0.7, 1.1, 0.4, 0.25, -1.3];
        let qdot = [1.2, -0.4, 0.0, 2.5, -0.8, 0.6];
        let a = [0.7, 1.9, -2.2, 0.0, 0.35, -0.1];
        let model = tree_with(Some(3), false, true)
            .with_body_inertia(3, tree().bodies[3].inertia)
            .unwrap();
        let mut data = Data::new(&model);
        update_local_placements(&model, &mut data, &q);
        let f = Factorisation::Christoffel;
        slotine_li_pass(&model, &mut data, &qdot, &qdot, &a, f, true, true, None);
        let separate = data.tau.clone();
        torque_pass(&model, &mut data, &qdot, &qdot, Some(&a), f, None);
        assert!((&data.tau - &separate).amax() <= 1e-14 * separate.amax().max(1.0));
    }

    /// The CRBA in body coordinates and in world coordinates give the same M (to
    /// rounding), with all bodies and with a subset.
    #[test]
    fn local_and_world_crba_agree() {
        let model = tree();
        let mut data = Data::new(&model);
        let q = [0.3, -0.7, 1.1, 0.4, 0.25, -1.3];
        for include in [None, Some(&[true, false, true, true, false, true][..])] {
            update_local_placements(&model, &mut data, &q);
            crba_local_pass(&model, &mut data, include);
            let local = data.inertia_matrix.clone();
            update_placements(&model, &mut data, &q);
            crba_pass(&model, &mut data, include);
            let world = &data.inertia_matrix;
            let scale = world.amax();
            assert!(
                (&local - world).amax() <= 1e-14 * scale,
                "{local} vs {world}"
            );
            assert_eq!(local, local.transpose());
        }
    }

    /// The one-loop check of q, qdot, v, a accepts good input and reports, for bad input,
    /// the first bad argument in that order (a wrong length before a later NaN), as the
    /// vector-by-vector checks do.
    #[test]
    fn slotine_li_input_check_reports_the_first_bad_argument() {
        let model = tree();
        let n = model.nq();
        let good = vec![0.3; n];
        let short = vec![0.3; n - 1];
        let mut nan = good.clone();
        nan[n - 1] = f64::NAN;
        let mut infinite = good.clone();
        infinite[0] = f64::INFINITY;
        let check = |q: &[f64], qdot: &[f64], v: &[f64], a: &[f64]| {
            check_slotine_li_inputs(&model, q, qdot, v, a)
        };
        assert!(check(&good, &good, &good, &good).is_ok());
        assert!(check(&good, &good, &good.clone(), &good).is_ok());
        let what = |r: Result<()>| match r {
            Err(DynamicsError::DimensionMismatch { what, .. }) => format!("length {what}"),
            Err(DynamicsError::NonFinite { what, index, .. }) => format!("{what}[{index}]"),
            other => format!("{other:?}"),
        };
        let last = format!("[{}]", n - 1);
        assert_eq!(what(check(&nan, &good, &good, &good)), format!("q{last}"));
        assert_eq!(what(check(&good, &infinite, &good, &good)), "qdot[0]");
        assert_eq!(what(check(&good, &good, &nan, &good)), format!("v{last}"));
        assert_eq!(what(check(&good, &good, &good, &infinite)), "a[0]");
        assert_eq!(what(check(&good, &good, &good, &short)), "length a");
        // the first bad argument wins, whatever the kind of the later one
        assert_eq!(what(check(&nan, &short, &good, &good)), format!("q{last}"));
        assert_eq!(what(check(&short, &nan, &good, &good)), "length q");
        assert_eq!(
            what(check(&good, &nan, &short, &infinite)),
            format!("qdot{last}")
        );
        // v is the same slice as qdot: checked once, as qdot
        assert_eq!(what(check(&good, &nan, &nan, &good)), format!("qdot{last}"));
    }
}
