//! Forward dynamics of a tree, `qddot = M^-1 (tau - C qdot - g - D qdot)` (paper Eq. 1
//! solved for the accelerations), by the articulated-body algorithm in O(n) (Featherstone,
//! "Rigid Body Dynamics Algorithms", 2008, Sec. 7.3), in world coordinates (about the world
//! origin): the articulated inertias of a subtree then add without a change of frame.
//!
//! Gravity enters as the external wrench of each body's weight and of the point weights
//! (bodies whose weight is switched off, and gravity-only point weights, as in
//! [`crate::generalized_gravity`]), not as an acceleration of the base.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use crate::data::Data;
use crate::error::{DynamicsError, Result};
use crate::model::Model;
use crate::spatial::{Force, Motion, SpatialInertia};

/// A motion as the 6-vector `(w, v)`.
#[inline]
fn motion_vector(m: &Motion) -> Vector6<f64> {
    Vector6::new(m.w.x, m.w.y, m.w.z, m.v.x, m.v.y, m.v.z)
}

/// A force as the 6-vector `(n, f)`.
#[inline]
fn force_vector(f: &Force) -> Vector6<f64> {
    Vector6::new(f.n.x, f.n.y, f.n.z, f.f.x, f.f.y, f.f.z)
}

/// A rigid-body inertia as the 6 x 6 matrix `[[I_o, S(h)], [S(h)^T, m 1]]` (motion to
/// momentum).
#[inline]
fn inertia_matrix6(inertia: &SpatialInertia) -> Matrix6<f64> {
    let h = &inertia.first_moment;
    let s = crate::spatial::skew(h);
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&inertia.rotational);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&s);
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&s.transpose());
    out.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(Matrix3::identity() * inertia.mass));
    out
}

/// The weight wrench on the left-hand side (`-weight`) of body `i` and its point weights,
/// world coordinates about the world origin (`world`: the body's inertia there).
#[inline]
fn gravity_wrench_in_world(
    model: &Model,
    data: &Data,
    i: usize,
    world: &SpatialInertia,
) -> Vector6<f64> {
    let minus_g = -model.gravity;
    let mut n = Vector3::zeros();
    let mut f = Vector3::zeros();
    if model.bodies[i].gravity_enabled && model.massive[i] {
        n += world.first_moment.cross(&minus_g);
        f += minus_g * world.mass;
    }
    for &k in model.point_weights_of(i) {
        let pw = &model.point_weights[k];
        let x =
            data.body_in_world[i].transform_point(&model.frames[pw.frame].placement.translation);
        let force = minus_g * pw.mass;
        n += x.cross(&force);
        f += force;
    }
    Vector6::new(n.x, n.y, n.z, f.x, f.y, f.z)
}

/// The articulated-body algorithm (module doc) into `data.qddot`; world poses current,
/// arguments checked by the caller. A root body's articulated inertia and bias are left
/// without its own joint's projection (nothing reads them). A joint whose articulated
/// inertia `S^T IA S` is not positive (a massless end of a chain) is
/// [`DynamicsError::SingularInertia`].
pub(crate) fn articulated_body_pass(
    model: &Model,
    data: &mut Data,
    qdot: &[f64],
    tau: &[f64],
) -> Result<()> {
    // Pass 1: twists, velocity-product accelerations, rigid inertias and bias forces.
    for (i, body) in model.bodies.iter().enumerate() {
        let mut velocity = match body.parent {
            Some(p) => data.world_velocity[p],
            None => Motion::zero(),
        };
        let mut product = Motion::zero();
        if let Some(c) = body.joint.coordinate {
            let s = model.joint_motions[i].in_world(&data.body_in_world[i]);
            data.world_motion[c] = s;
            // c_i = V_parent x S qdot (world coordinates)
            product = velocity.cross_motion(&(s * qdot[c]));
            velocity = velocity + s * qdot[c];
        }
        data.world_velocity[i] = velocity;
        data.acceleration[i] = product;
        let (inertia, bias) = if model.massive[i] {
            let world = body.inertia.to_parent(&data.body_in_world[i]);
            let momentum = world.apply(&velocity);
            let product = force_vector(&velocity.cross_force(&momentum));
            (
                inertia_matrix6(&world),
                product + gravity_wrench_in_world(model, data, i, &world),
            )
        } else {
            (
                Matrix6::zeros(),
                gravity_wrench_in_world(model, data, i, &SpatialInertia::zero()),
            )
        };
        data.articulated[i] = inertia;
        data.articulated_bias[i] = bias;
    }
    // Pass 2: articulated inertias and bias forces, leaves to root.
    for (i, body) in model.bodies.iter().enumerate().rev() {
        let mut ia = data.articulated[i];
        let mut pa = data.articulated_bias[i];
        if let Some(c) = body.joint.coordinate {
            let s = motion_vector(&data.world_motion[c]);
            let u = ia * s;
            let d = s.dot(&u);
            if d <= 0.0 || !d.is_finite() {
                return Err(DynamicsError::SingularInertia { pivot: c, value: d });
            }
            let torque = tau[c] - model.damping[c] * qdot[c] - s.dot(&pa);
            data.joint_force[c] = u;
            data.joint_inertia[c] = d;
            data.joint_bias[c] = torque;
            if body.parent.is_none() {
                // a root's articulated inertia and bias go nowhere further
                continue;
            }
            ia -= u * (u.transpose() / d);
            pa += ia * motion_vector(&data.acceleration[i]) + u * (torque / d);
        } else {
            pa += ia * motion_vector(&data.acceleration[i]);
        }
        if let Some(p) = body.parent {
            data.articulated[p] += ia;
            data.articulated_bias[p] += pa;
        }
    }
    // Pass 3: accelerations, root to leaves.
    for (i, body) in model.bodies.iter().enumerate() {
        let mut a = match body.parent {
            Some(p) => motion_vector(&data.acceleration[p]),
            None => Vector6::zeros(),
        } + motion_vector(&data.acceleration[i]);
        if let Some(c) = body.joint.coordinate {
            let qddot = (data.joint_bias[c] - data.joint_force[c].dot(&a)) / data.joint_inertia[c];
            data.qddot[c] = qddot;
            a += motion_vector(&data.world_motion[c]) * qddot;
        }
        data.acceleration[i] = Motion {
            w: Vector3::new(a[0], a[1], a[2]),
            v: Vector3::new(a[3], a[4], a[5]),
        };
    }
    Ok(())
}
