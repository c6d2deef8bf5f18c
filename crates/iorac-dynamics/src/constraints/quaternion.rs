//! Chain-propagated unit quaternions of frames (the orientation of a frame as the product
//! of the joint rotations along its chain), and the quaternion of a rotation matrix.

use super::*;

// ---------------------------------------------------------------------------------------
// Quaternions.

pub(crate) fn quat_mul<T: Real>(a: [T; 4], b: [T; 4]) -> [T; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// `a ⊗ b` for a constant `b`: [`quat_mul`] with `b` as constants, each product a
/// [`Real::scale`] (the same numbers up to the sign of a zero derivative).
pub(crate) fn quat_mul_constant<T: Real>(a: [T; 4], b: &Quaternion) -> [T; 4] {
    [
        a[0].scale(b[0]) - a[1].scale(b[1]) - a[2].scale(b[2]) - a[3].scale(b[3]),
        a[0].scale(b[1]) + a[1].scale(b[0]) + a[2].scale(b[3]) - a[3].scale(b[2]),
        a[0].scale(b[2]) - a[1].scale(b[3]) + a[2].scale(b[0]) + a[3].scale(b[1]),
        a[0].scale(b[3]) + a[1].scale(b[2]) - a[2].scale(b[1]) + a[3].scale(b[0]),
    ]
}

/// `a ⊗ [c, s axis]`, the product with the quaternion of a rotation about the unit `axis`
/// whose half angle has sine `s` and cosine `c`: for a coordinate axis the four products
/// with its two zero components are skipped (the numbers of [`quat_mul`] with
/// `[c, s axis]`, up to the sign of a zero), otherwise [`quat_mul`].
pub(crate) fn quat_mul_axis<T: Real>(a: [T; 4], axis: &Vector3<f64>, s: T, c: T) -> [T; 4] {
    if *axis == Vector3::x() {
        [
            a[0] * c - a[1] * s,
            a[0] * s + a[1] * c,
            a[2] * c + a[3] * s,
            a[3] * c - a[2] * s,
        ]
    } else if *axis == Vector3::y() {
        [
            a[0] * c - a[2] * s,
            a[1] * c - a[3] * s,
            a[0] * s + a[2] * c,
            a[1] * s + a[3] * c,
        ]
    } else if *axis == Vector3::z() {
        [
            a[0] * c - a[3] * s,
            a[1] * c + a[2] * s,
            a[2] * c - a[1] * s,
            a[0] * s + a[3] * c,
        ]
    } else {
        quat_mul(a, [c, s.scale(axis.x), s.scale(axis.y), s.scale(axis.z)])
    }
}

/// Quaternion of the rotation by `angle` about the unit `axis`: `[cos a/2, sin a/2 axis]`.
pub(crate) fn quat_axis_angle<T: Real>(axis: &Vector3<f64>, angle: T) -> [T; 4] {
    let half = angle.scale(0.5);
    let (s, c) = half.sin_cos();
    [c, s.scale(axis.x), s.scale(axis.y), s.scale(axis.z)]
}

pub(crate) fn quat_normalize(a: Quaternion) -> Quaternion {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3]).sqrt();
    if n > 0.0 {
        a.map(|x| x / n)
    } else {
        [1.0, 0.0, 0.0, 0.0]
    }
}

/// The quaternion of a rotation matrix with non-negative scalar part (Shepperd's method).
pub fn quaternion_from_rotation(r: &Matrix3<f64>) -> Quaternion {
    let tr = r[(0, 0)] + r[(1, 1)] + r[(2, 2)];
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        [
            0.25 * s,
            (r[(2, 1)] - r[(1, 2)]) / s,
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(1, 0)] - r[(0, 1)]) / s,
        ]
    } else if r[(0, 0)] > r[(1, 1)] && r[(0, 0)] > r[(2, 2)] {
        let s = (1.0 + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]).sqrt() * 2.0;
        [
            (r[(2, 1)] - r[(1, 2)]) / s,
            0.25 * s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
        ]
    } else if r[(1, 1)] > r[(2, 2)] {
        let s = (1.0 + r[(1, 1)] - r[(0, 0)] - r[(2, 2)]).sqrt() * 2.0;
        [
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            0.25 * s,
            (r[(1, 2)] + r[(2, 1)]) / s,
        ]
    } else {
        let s = (1.0 + r[(2, 2)] - r[(0, 0)] - r[(1, 1)]).sqrt() * 2.0;
        [
            (r[(1, 0)] - r[(0, 1)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
            (r[(1, 2)] + r[(2, 1)]) / s,
            0.25 * s,
        ]
    };
    let q = if q[0] < 0.0 { q.map(|x| -x) } else { q };
    quat_normalize(q)
}

/// Quaternion of the link of body `i` (placement rotation, then joint rotation). With
/// `half_angles` (`[angle, sin, cos]` of half each coordinate, as in `Data`) the sine and
/// cosine of an unchanged coordinate are reused (the same numbers).
pub(crate) fn link_quaternion(
    model: &Model,
    i: usize,
    q: &[f64],
    half_angles: Option<&mut [[f64; 3]]>,
) -> Quaternion {
    let body = &model.bodies[i];
    let p = model.body_quaternions[i];
    match (&body.joint.kind, body.joint.coordinate) {
        (JointKind::Revolute { axis }, Some(c)) => match half_angles {
            None => quat_mul(p, quat_axis_angle(axis, q[c])),
            Some(cache) => {
                let t = &mut cache[c];
                if t[0].to_bits() != q[c].to_bits() {
                    let half = q[c] * 0.5;
                    *t = [q[c], half.sin(), half.cos()];
                }
                quat_mul_axis(p, axis, t[1], t[2])
            }
        },
        _ => p,
    }
}

/// World orientation of frame `frame` as a unit quaternion **propagated along the kinematic
/// chain** (docs/models/tawe.md#conventions): `mu_child = mu_parent ⊗ mu_link`, where the quaternion of a
/// fixed rotation (body or frame placement) is the one with non-negative scalar part and that
/// of a revolute joint of angle `q` about the unit axis `a` is `[cos q/2, sin q/2 a]`.
/// Unlike a quaternion extracted from the rotation matrix, its sign is a continuous function
/// of `q`; the orientation rows of a [`FrameCoincidence`] depend on it.
pub fn frame_quaternion(model: &Model, q: &[f64], frame: usize) -> Result<Quaternion> {
    check_vector("q", q, model.nq())?;
    let f = model
        .frames
        .get(frame)
        .ok_or(DynamicsError::DimensionMismatch {
            what: "frame index",
            expected: model.frames.len(),
            got: frame,
        })?;
    Ok(chain_quaternion(
        model,
        q,
        f.body,
        model.frame_quaternions[frame],
        None,
    ))
}

/// The chain-propagated quaternion of a frame on `body` with placement quaternion
/// `placement` (see [`frame_quaternion`]); `half_angles` as in [`link_quaternion`].
pub(crate) fn chain_quaternion(
    model: &Model,
    q: &[f64],
    body: Option<usize>,
    placement: Quaternion,
    mut half_angles: Option<&mut [[f64; 3]]>,
) -> Quaternion {
    let mut mu = placement;
    let mut b = body;
    while let Some(i) = b {
        mu = quat_mul(link_quaternion(model, i, q, half_angles.as_deref_mut()), mu);
        b = model.bodies[i].parent;
    }
    quat_normalize(mu)
}
