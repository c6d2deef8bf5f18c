//! Generalized forces of applied loads (right-hand side of paper Eq. 1): a point force at a
//! frame (`J_v^T F`) and joint torques (`J_u^T u`, the identity map for joint motors).

use nalgebra::{DVector, Vector3};

use crate::data::Data;
use crate::error::{check_len, check_vector, Result};
use crate::kinematics::{point_jacobian_into, update_placements};
use crate::model::Model;

/// Generalized force `J_v(q)^T F` of a force `force` (world axes, N) applied at the origin of
/// frame `frame`, written into `out` (right-hand side: it adds to `tau`).
pub fn point_force_generalized(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    frame: usize,
    force: &Vector3<f64>,
    out: &mut DVector<f64>,
) -> Result<()> {
    data.check_matches(model)?;
    check_vector("q", q, model.nq())?;
    check_len("output", out.len(), model.nq())?;
    let f = model
        .frames
        .get(frame)
        .ok_or(crate::error::DynamicsError::DimensionMismatch {
            what: "frame index",
            expected: model.frames.len(),
            got: frame,
        })?;
    update_placements(model, data, q);
    let point = crate::kinematics::frame_origin(data, f);
    point_jacobian_into(model, data, f.body, &point);
    for c in 0..model.nq() {
        out[c] = (0..3).map(|k| data.jacobian[(k, c)] * force[k]).sum();
    }
    Ok(())
}

/// Generalized force of a torque `torque` (N m) of the motor of joint coordinate
/// `coordinate` (acting on the child, reaction on the parent): the unit vector e_i scaled
/// by the torque, added into `out` (right-hand side).
pub fn joint_torque_generalized(
    model: &Model,
    coordinate: usize,
    torque: f64,
    out: &mut DVector<f64>,
) -> Result<()> {
    check_len("output", out.len(), model.nq())?;
    if coordinate >= model.nq() {
        return Err(crate::error::DynamicsError::DimensionMismatch {
            what: "joint coordinate index",
            expected: model.nq(),
            got: coordinate,
        });
    }
    out[coordinate] += torque;
    Ok(())
}
