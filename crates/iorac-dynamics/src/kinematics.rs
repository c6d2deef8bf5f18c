//! Forward kinematics of revolute, prismatic and fixed joints: body and frame poses, twists
//! and spatial accelerations, frame Jacobians (translational and rotational, world axes) and
//! `Jdot qdot`.

use nalgebra::Vector3;

use crate::data::Data;
use crate::error::{check_len, check_vector, check_vectors, Result};
use crate::joint_motion::JointMotion;
use crate::model::{JointKind, Model};
use crate::spatial::{Motion, Pose};

/// Updates the pose of every body (in its parent and in the world) for configuration `q`.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<()> {
    data.check_matches(model)?;
    check_vector("q", q, model.nq())?;
    update_placements(model, data, q);
    Ok(())
}

/// Whether `data` holds the poses of `model` at `q` (bit for bit), in the world too if
/// `world`.
#[inline]
fn poses_current(model: &Model, data: &Data, q: &[f64], world: bool) -> bool {
    data.placed_stamp == model.kinematics_stamp
        && (data.placed_in_world || !world)
        && data.placed_q.len() == q.len()
        && data
            .placed_q
            .iter()
            .zip(q)
            .all(|(a, b)| a.to_bits() == b.to_bits())
}

/// Remembers that `data` holds the poses of `model` at `q`.
#[inline]
fn record_poses(model: &Model, data: &mut Data, q: &[f64], world: bool) {
    data.placed_stamp = model.kinematics_stamp;
    data.placed_in_world = world;
    data.placed_q.copy_from_slice(q);
}

/// Placement pass without argument checks (callers check): local and world poses. The
/// poses of the last configuration are kept: an unchanged `q` on an unchanged model costs
/// one comparison.
pub(crate) fn update_placements(model: &Model, data: &mut Data, q: &[f64]) {
    if poses_current(model, data, q, true) {
        return;
    }
    if !poses_current(model, data, q, false) {
        compute_local_placements(model, data, q);
    }
    for (i, body) in model.bodies.iter().enumerate() {
        let local = data.body_in_parent[i];
        data.body_in_world[i] = match body.parent {
            Some(p) => data.body_in_world[p].compose(&local),
            None => local,
        };
    }
    record_poses(model, data, q, true);
}

/// Poses of the bodies in their parents only (what the body-frame recursions need); world
/// poses are left as they were (and kept if `q` and the model are unchanged).
pub(crate) fn update_local_placements(model: &Model, data: &mut Data, q: &[f64]) {
    if poses_current(model, data, q, false) {
        return;
    }
    compute_local_placements(model, data, q);
    record_poses(model, data, q, false);
}

/// The poses of the bodies in their parents. The sine and cosine of a revolute coordinate
/// are computed once for each new value of the coordinate (kept in `data`).
fn compute_local_placements(model: &Model, data: &mut Data, q: &[f64]) {
    for (i, body) in model.bodies.iter().enumerate() {
        let placement = &body.placement;
        data.body_in_parent[i] = match (&model.joint_motions[i], body.joint.coordinate) {
            (JointMotion::Revolute(axis), Some(c)) => {
                let trigonometry = &mut data.joint_trigonometry[c];
                if trigonometry[0].to_bits() != q[c].to_bits() {
                    let (sin, cos) = q[c].sin_cos();
                    *trigonometry = [q[c], sin, cos];
                }
                Pose {
                    rotation: axis.rotate(&placement.rotation, trigonometry[1], trigonometry[2]),
                    translation: placement.translation,
                }
            }
            (JointMotion::Prismatic(axis), Some(c)) => Pose {
                rotation: placement.rotation,
                translation: placement.translation + axis.rotated_scaled(&placement.rotation, q[c]),
            },
            _ => *placement,
        };
    }
}

/// Gravity in the axes of body `i` from its parent's entry of `data.gravity_in_body` (the
/// parent's entry and the local placements current): one step of the recursion over the
/// local rotations, run inside the passes that need it.
#[inline(always)]
pub(crate) fn gravity_in_body_of(model: &Model, data: &Data, i: usize) -> Vector3<f64> {
    match model.bodies[i].parent {
        Some(p) if model.same_frame_as_parent[i] => data.gravity_in_body[p],
        Some(p) => data.body_in_parent[i]
            .rotation
            .tr_mul(&data.gravity_in_body[p]),
        None => data.body_in_parent[i].rotation.tr_mul(&model.gravity),
    }
}

/// Body twists for joint rates `qdot` (placements must be current).
pub(crate) fn update_velocities(model: &Model, data: &mut Data, qdot: &[f64]) {
    for (i, body) in model.bodies.iter().enumerate() {
        let mut v = match body.parent {
            Some(p) => data.body_in_parent[i].motion_to_child(&data.velocity[p]),
            None => Motion::zero(),
        };
        if let Some(c) = body.joint.coordinate {
            model.joint_motions[i].add_scaled(&mut v, qdot[c]);
        }
        data.velocity[i] = v;
    }
}

/// World pose of frame `frame` (call [`forward_kinematics`] first).
pub fn frame_pose(model: &Model, data: &Data, frame: usize) -> Result<Pose> {
    data.check_matches(model)?;
    let f = frame_checked(model, frame)?;
    Ok(match f.body {
        Some(b) => data.body_in_world[b].compose(&f.placement),
        None => f.placement,
    })
}

fn frame_checked(model: &Model, frame: usize) -> Result<&crate::model::Frame> {
    model
        .frames
        .get(frame)
        .ok_or(crate::error::DynamicsError::DimensionMismatch {
            what: "frame index",
            expected: model.frames.len(),
            got: frame,
        })
}

/// World position of the origin of frame `f` (placements current).
#[inline]
pub(crate) fn frame_origin(data: &Data, f: &crate::model::Frame) -> Vector3<f64> {
    match f.body {
        Some(b) => data.body_in_world[b].transform_point(&f.placement.translation),
        None => f.placement.translation,
    }
}

/// Linear velocity of the origin of frame `frame` and angular velocity of the frame, both
/// in world axes, at `(q, qdot)`. Returns `(linear, angular)`; zero for a world frame.
pub fn frame_velocity(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qdot: &[f64],
    frame: usize,
) -> Result<(Vector3<f64>, Vector3<f64>)> {
    data.check_matches(model)?;
    check_vectors([("q", q), ("qdot", qdot)], model.nq())?;
    let f = frame_checked(model, frame)?;
    update_placements(model, data, q);
    update_velocities(model, data, qdot);
    let Some(b) = f.body else {
        return Ok((Vector3::zeros(), Vector3::zeros()));
    };
    let p = f.placement.translation;
    let v = &data.velocity[b];
    let r = &data.body_in_world[b].rotation;
    Ok((r * (v.v + v.w.cross(&p)), r * v.w))
}

/// Frame Jacobian at `q`: a 6 x nq matrix (rows: linear velocity of the frame origin
/// x, y, z, then angular velocity x, y, z; world axes), stored in `data` and returned.
pub fn frame_jacobian<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    frame: usize,
) -> Result<&'a nalgebra::DMatrix<f64>> {
    data.check_matches(model)?;
    check_vector("q", q, model.nq())?;
    let f = frame_checked(model, frame)?;
    update_placements(model, data, q);
    let point = frame_origin(data, f);
    point_jacobian_into(model, data, f.body, &point);
    Ok(&data.jacobian)
}

/// The rotational Jacobian of frame `frame` at `q` along the world axis `axis`:
/// `out[c] = axis . J_w[:, c]`, the rate of rotation of the frame about `axis` per unit rate
/// of coordinate `c` (`R a_c . axis` for a revolute joint of body axis `a_c` supporting the
/// frame, 0 otherwise). The numbers of the dot products of `axis` with the angular rows of
/// [`frame_jacobian`], without the linear rows. `out` has one entry per coordinate.
pub fn frame_angular_jacobian_along(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    frame: usize,
    axis: &Vector3<f64>,
    out: &mut [f64],
) -> Result<()> {
    data.check_matches(model)?;
    check_vector("q", q, model.nq())?;
    check_len("angular Jacobian row", out.len(), model.nq())?;
    let f = frame_checked(model, frame)?;
    update_placements(model, data, q);
    out.fill(0.0);
    let Some(body) = f.body else {
        return Ok(());
    };
    for &c in &model.support[body] {
        let bc = model.coordinate_body[c];
        if let JointKind::Revolute { axis: joint_axis } = model.bodies[bc].joint.kind {
            let a = data.body_in_world[bc].rotation * joint_axis;
            out[c] = a.dot(axis);
        }
    }
    Ok(())
}

/// Jacobian of a world point rigidly attached to body `body` (the world for `None`;
/// placements current): column `c` is `(a x (p - o), a)` for a revolute joint of world axis
/// `a` through `o`, `(a, 0)` for a prismatic joint.
pub(crate) fn point_jacobian_into(
    model: &Model,
    data: &mut Data,
    body: Option<usize>,
    point: &Vector3<f64>,
) {
    data.jacobian.fill(0.0);
    let Some(body) = body else {
        return;
    };
    for &c in &model.support[body] {
        let bc = model.coordinate_body[c];
        let pose = &data.body_in_world[bc];
        let (lin, ang) = match model.bodies[bc].joint.kind {
            JointKind::Revolute { axis } => {
                let a = pose.rotation * axis;
                (a.cross(&(point - pose.translation)), a)
            }
            JointKind::Prismatic { axis } => (pose.rotation * axis, Vector3::zeros()),
            JointKind::Fixed => continue,
        };
        for k in 0..3 {
            data.jacobian[(k, c)] = lin[k];
            data.jacobian[(k + 3, c)] = ang[k];
        }
    }
}

/// `Jdot(q, qdot) qdot` of frame `frame`: the classical acceleration of the frame origin and
/// the angular acceleration of the frame at zero joint acceleration (world axes).
/// Returns `(linear, angular)`.
pub fn frame_jdot_qdot(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qdot: &[f64],
    frame: usize,
) -> Result<(Vector3<f64>, Vector3<f64>)> {
    data.check_matches(model)?;
    check_vectors([("q", q), ("qdot", qdot)], model.nq())?;
    let f = frame_checked(model, frame)?;
    update_placements(model, data, q);
    update_velocities(model, data, qdot);
    for (i, body) in model.bodies.iter().enumerate() {
        let mut a = match body.parent {
            Some(p) => data.body_in_parent[i].motion_to_child(&data.acceleration[p]),
            None => Motion::zero(),
        };
        if let Some(c) = body.joint.coordinate {
            a = a + model.joint_motions[i].cross_scaled(&data.velocity[i], qdot[c]);
        }
        data.acceleration[i] = a;
    }
    let Some(b) = f.body else {
        return Ok((Vector3::zeros(), Vector3::zeros()));
    };
    let p = f.placement.translation;
    let v = &data.velocity[b];
    let a = &data.acceleration[b];
    let r = &data.body_in_world[b].rotation;
    let lin = a.v + a.w.cross(&p) + v.w.cross(&(v.v + v.w.cross(&p)));
    Ok((r * lin, r * a.w))
}

/// Jacobian of the origin of body `body` at `q` (6 x nq: linear rows first, world axes),
/// stored in `data` and returned.
pub fn body_origin_jacobian<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    body: usize,
) -> Result<&'a nalgebra::DMatrix<f64>> {
    data.check_matches(model)?;
    check_vector("q", q, model.nq())?;
    if body >= model.nbodies() {
        return Err(crate::error::DynamicsError::DimensionMismatch {
            what: "body index",
            expected: model.nbodies(),
            got: body,
        });
    }
    update_placements(model, data, q);
    let point = data.body_in_world[body].translation;
    point_jacobian_into(model, data, Some(body), &point);
    Ok(&data.jacobian)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BodySpec, ModelBuilder, SpatialInertia};

    /// The angular Jacobian along an axis is the axis times the angular rows of the frame
    /// Jacobian (bit for bit on the supporting coordinates, zero elsewhere).
    #[test]
    fn angular_jacobian_along_an_axis_is_the_projected_frame_jacobian() {
        let inertia = SpatialInertia::from_com(
            1.0,
            Vector3::new(0.1, 0.0, 0.0),
            nalgebra::Matrix3::identity() * 0.01,
        );
        let mut b = ModelBuilder::new();
        b.add_body(BodySpec::revolute(
            "a",
            None,
            Pose::identity(),
            Vector3::new(0.0, 0.6, 0.8),
            inertia,
        ))
        .unwrap();
        let elbow = Pose::from_translation(Vector3::new(0.5, 0.0, 0.0));
        b.add_body(BodySpec::prismatic(
            "p",
            Some("a"),
            elbow,
            Vector3::x(),
            inertia,
        ))
        .unwrap();
        b.add_body(BodySpec::revolute(
            "b",
            Some("p"),
            elbow,
            Vector3::y(),
            inertia,
        ))
        .unwrap();
        let tip = Pose::from_translation(Vector3::new(0.2, 0.1, 0.0));
        b.add_frame("on_a", "a", tip).unwrap();
        b.add_frame("tip", "b", tip).unwrap();
        let model = b.build();
        let mut data = Data::new(&model);
        let q = [0.4, 0.2, -0.3];
        let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
        assert!(model.frames.len() >= 2, "the two frames");
        for frame in 0..model.frames.len() {
            let mut row = [f64::NAN; 3];
            frame_angular_jacobian_along(&model, &mut data, &q, frame, &axis, &mut row).unwrap();
            let j = frame_jacobian(&model, &mut data, &q, frame).unwrap();
            for c in 0..3 {
                let w = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
                assert_eq!(row[c], w.dot(&axis), "frame {frame}, coordinate {c}");
            }
        }
        assert!(
            frame_angular_jacobian_along(&model, &mut data, &q, 0, &axis, &mut [0.0; 2]).is_err()
        );
    }

    fn arm() -> Model {
        let inertia = SpatialInertia::from_com(
            1.0,
            Vector3::new(0.1, 0.0, 0.0),
            nalgebra::Matrix3::identity() * 0.01,
        );
        let mut b = ModelBuilder::new();
        b.add_body(BodySpec::revolute(
            "a",
            None,
            Pose::identity(),
            Vector3::z(),
            inertia,
        ))
        .unwrap();
        let elbow = Pose::from_translation(Vector3::new(0.5, 0.0, 0.0));
        b.add_body(BodySpec::revolute(
            "b",
            Some("a"),
            elbow,
            Vector3::y(),
            inertia,
        ))
        .unwrap();
        b.build()
    }

    /// The poses kept for an unchanged configuration follow a moved body placement, and a
    /// workspace used with another model of the same shape recomputes them.
    #[test]
    fn kept_poses_follow_the_model() {
        let mut model = arm();
        let mut data = Data::new(&model);
        let q = [0.4, -0.3];
        forward_kinematics(&model, &mut data, &q).unwrap();
        let before = data.body_in_world[1];
        let moved = Pose::from_translation(Vector3::new(0.7, 0.0, 0.1));
        model.set_body_placement(1, moved).unwrap();
        forward_kinematics(&model, &mut data, &q).unwrap();
        let after = data.body_in_world[1];
        assert!((after.translation - before.translation).norm() > 0.1);
        let original = arm();
        forward_kinematics(&original, &mut data, &q).unwrap();
        assert_eq!(data.body_in_world[1], before);
        // the same poses from a fresh workspace
        let mut fresh = Data::new(&model);
        forward_kinematics(&model, &mut fresh, &q).unwrap();
        forward_kinematics(&model, &mut data, &q).unwrap();
        assert_eq!(fresh.body_in_world[1], data.body_in_world[1]);
    }
}
