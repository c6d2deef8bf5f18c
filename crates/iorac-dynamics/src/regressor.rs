//! Paper Eqs. (3), (16): the inertial-parameter regressor `Y(q, qdot, v, a)` with
//! `Y pi = M(q) a + C(q, qdot) v + g(q)` (point weights excluded: they are known content),
//! split into its inertial part (`M a + C v`) and its gravity part (`g`).
//!
//! Columns: ten per body, in body order, parameters
//! `(m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)` = mass, first moment `m c` and inertia
//! about the body frame origin in body axes (see [`crate::Model::parameter_names`]).

use nalgebra::{DMatrix, Vector3};

use crate::data::Data;
use crate::dynamics::slotine_li_pass;
use crate::error::{check_vector, Result};
use crate::kinematics::{joint_motion, update_placements};
use crate::model::Model;
use crate::spatial::{Factorisation, Force, Motion, SpatialInertia, PARAMETERS_PER_BODY};

/// Computes the inertial part `Y_I` (with `Y_I pi = M a + C v`), the gravity part `Y_g`
/// (`Y_g pi = g` without point weights) and their sum `Y`, all nq x 10 nbodies; returns `Y`.
/// Read the parts with [`Data::regressor_inertial`] and [`Data::regressor_gravity`].
#[allow(clippy::too_many_arguments)]
pub fn regressor<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    qdot: &[f64],
    v: &[f64],
    a: &[f64],
    factorisation: Factorisation,
) -> Result<&'a DMatrix<f64>> {
    let n = model.nq();
    check_vector("q", q, n)?;
    check_vector("qdot", qdot, n)?;
    check_vector("v", v, n)?;
    check_vector("a", a, n)?;
    update_placements(model, data, q);
    // Forward pass only (the torques it writes are not used).
    slotine_li_pass(model, data, qdot, v, a, factorisation, false, false, None);
    // Inertial part.
    for i in 0..model.bodies.len() {
        let (vel, wel, acc) = (
            data.velocity[i],
            data.reference_velocity[i],
            data.acceleration[i],
        );
        for k in 0..PARAMETERS_PER_BODY {
            let unit = SpatialInertia::basis(k);
            data.parameter_force[i][k] =
                unit.apply(&acc) + unit.coriolis_wrench(factorisation, &vel, &wel);
        }
    }
    project_parameter_forces(model, data, true);
    // Gravity part.
    for (i, body) in model.bodies.iter().enumerate() {
        let g = data.gravity_in_body[i];
        for k in 0..PARAMETERS_PER_BODY {
            data.parameter_force[i][k] = if body.gravity_enabled {
                SpatialInertia::basis(k).apply(&Motion {
                    w: Vector3::zeros(),
                    v: -g,
                })
            } else {
                Force::zero()
            };
        }
    }
    project_parameter_forces(model, data, false);
    data.regressor.copy_from(&data.regressor_inertial);
    data.regressor += &data.regressor_gravity;
    Ok(&data.regressor)
}

/// Maps each body's per-parameter wrenches onto the joints that support the body.
fn project_parameter_forces(model: &Model, data: &mut Data, inertial: bool) {
    let target = if inertial {
        &mut data.regressor_inertial
    } else {
        &mut data.regressor_gravity
    };
    target.fill(0.0);
    for b in 0..model.bodies.len() {
        let col0 = b * PARAMETERS_PER_BODY;
        let mut forces = data.parameter_force[b];
        let mut j = b;
        loop {
            let body = &model.bodies[j];
            if let Some(c) = body.joint.coordinate {
                let s = joint_motion(&body.joint.kind);
                for (k, f) in forces.iter().enumerate() {
                    target[(c, col0 + k)] = s.dot(f);
                }
            }
            let Some(p) = body.parent else { break };
            let x = &data.body_in_parent[j];
            for f in forces.iter_mut() {
                *f = x.force_to_parent(f);
            }
            j = p;
        }
    }
}
