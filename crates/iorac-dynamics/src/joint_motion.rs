//! The motion subspace `S` of a joint (the twist of unit joint rate, body coordinates),
//! specialised by axis: a joint about or along a coordinate axis (X, Y, Z) touches one
//! component where a general axis needs a full 3-vector product (Featherstone, "Rigid Body
//! Dynamics Algorithms", 2008, Sec. 4.4: joint models).
//!
//! The specialised operations give the same numbers as the general formulas (a product
//! with an exact 0 or 1 is exact), so they change no result; they only skip the work.

use nalgebra::{Matrix3, Vector3};

use crate::model::JointKind;
#[cfg(test)]
use crate::spatial::axis_angle_rotation;
use crate::spatial::{axis_sin_cos_rotation, Force, Motion, Pose, SpatialInertia};

/// A unit joint axis in body coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Axis {
    /// `(1, 0, 0)`.
    X,
    /// `(0, 1, 0)`.
    Y,
    /// `(0, 0, 1)`.
    Z,
    /// Any other unit vector.
    General(Vector3<f64>),
}

impl Axis {
    /// The axis class of the unit vector `axis` (a coordinate axis only when exact).
    pub(crate) fn of(axis: &Vector3<f64>) -> Self {
        if *axis == Vector3::x() {
            Axis::X
        } else if *axis == Vector3::y() {
            Axis::Y
        } else if *axis == Vector3::z() {
            Axis::Z
        } else {
            Axis::General(*axis)
        }
    }

    /// The axis as a 3-vector.
    pub(crate) fn vector(&self) -> Vector3<f64> {
        match self {
            Axis::X => Vector3::x(),
            Axis::Y => Vector3::y(),
            Axis::Z => Vector3::z(),
            Axis::General(a) => *a,
        }
    }

    /// `a . x`.
    #[inline]
    pub(crate) fn dot(&self, x: &Vector3<f64>) -> f64 {
        match self {
            Axis::X => x.x,
            Axis::Y => x.y,
            Axis::Z => x.z,
            Axis::General(a) => a.dot(x),
        }
    }

    /// `x + s a`.
    #[inline]
    pub(crate) fn add_scaled(&self, x: &mut Vector3<f64>, s: f64) {
        match self {
            Axis::X => x.x += s,
            Axis::Y => x.y += s,
            Axis::Z => x.z += s,
            Axis::General(a) => *x += a * s,
        }
    }

    /// `x cross (s a)`.
    #[inline(always)]
    pub(crate) fn cross_scaled(&self, x: &Vector3<f64>, s: f64) -> Vector3<f64> {
        match self {
            Axis::X => Vector3::new(0.0, x.z * s, -(x.y * s)),
            Axis::Y => Vector3::new(-(x.z * s), 0.0, x.x * s),
            Axis::Z => Vector3::new(x.y * s, -(x.x * s), 0.0),
            Axis::General(a) => x.cross(&(a * s)),
        }
    }

    /// `a x x` (the same values as the general cross product, up to the sign of a zero).
    #[inline(always)]
    pub(crate) fn cross(&self, x: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Axis::X => Vector3::new(0.0, -x.z, x.y),
            Axis::Y => Vector3::new(x.z, 0.0, -x.x),
            Axis::Z => Vector3::new(-x.y, x.x, 0.0),
            Axis::General(a) => a.cross(x),
        }
    }

    /// `r a` (a column of `r` for a coordinate axis).
    #[inline]
    pub(crate) fn rotated(&self, r: &Matrix3<f64>) -> Vector3<f64> {
        match self {
            Axis::X => r.column(0).into_owned(),
            Axis::Y => r.column(1).into_owned(),
            Axis::Z => r.column(2).into_owned(),
            Axis::General(a) => r * a,
        }
    }

    /// `r^T a` (a row of `r` for a coordinate axis).
    #[inline]
    pub(crate) fn rotated_back(&self, r: &Matrix3<f64>) -> Vector3<f64> {
        match self {
            Axis::X => r.row(0).transpose(),
            Axis::Y => r.row(1).transpose(),
            Axis::Z => r.row(2).transpose(),
            Axis::General(a) => r.tr_mul(a),
        }
    }

    /// `r (s a)` (a scaled column of `r` for a coordinate axis; the same numbers as the
    /// general product).
    #[inline]
    pub(crate) fn rotated_scaled(&self, r: &Matrix3<f64>, s: f64) -> Vector3<f64> {
        match self {
            Axis::General(a) => r * (a * s),
            _ => self.rotated(r) * s,
        }
    }

    /// `r Rot(a, angle)` from the sine and cosine of the angle: for a coordinate axis two
    /// columns of `r` mix, otherwise a product with Rodrigues' matrix.
    #[inline]
    pub(crate) fn rotate(&self, r: &Matrix3<f64>, sin: f64, cos: f64) -> Matrix3<f64> {
        // Rot about the k-th axis maps e_i -> c e_i + s e_j and e_j -> -s e_i + c e_j
        // ((i, j) = (1, 2), (2, 0), (0, 1) for x, y, z): columns i and j of r mix. The result
        // is assembled from its three columns at once (writing two columns into a copy of
        // `r` went through memory in pieces that the reads of the result could not forward).
        let mix = |i: usize, j: usize| {
            let (ci, cj) = (r.column(i), r.column(j));
            (ci * cos + cj * sin, cj * cos - ci * sin)
        };
        match self {
            Axis::X => {
                let (c1, c2) = mix(1, 2);
                Matrix3::from_columns(&[r.column(0).into_owned(), c1, c2])
            }
            Axis::Y => {
                let (c2, c0) = mix(2, 0);
                Matrix3::from_columns(&[c0, r.column(1).into_owned(), c2])
            }
            Axis::Z => {
                let (c0, c1) = mix(0, 1);
                Matrix3::from_columns(&[c0, c1, r.column(2).into_owned()])
            }
            Axis::General(a) => r * axis_sin_cos_rotation(a, sin, cos),
        }
    }
}

/// The motion subspace of a joint: `(axis, 0)` for a revolute joint, `(0, axis)` for a
/// prismatic joint, nothing for a fixed joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum JointMotion {
    /// Rotation about the axis.
    Revolute(Axis),
    /// Translation along the axis.
    Prismatic(Axis),
    /// No motion.
    Fixed,
}

impl JointMotion {
    /// The motion subspace of a joint of kind `kind`.
    pub(crate) fn of(kind: &JointKind) -> Self {
        match kind {
            JointKind::Revolute { axis } => JointMotion::Revolute(Axis::of(axis)),
            JointKind::Prismatic { axis } => JointMotion::Prismatic(Axis::of(axis)),
            JointKind::Fixed => JointMotion::Fixed,
        }
    }

    /// `S` as a motion vector (body coordinates).
    #[cfg(test)]
    pub(crate) fn motion(&self) -> Motion {
        match self {
            JointMotion::Revolute(a) => Motion {
                w: a.vector(),
                v: Vector3::zeros(),
            },
            JointMotion::Prismatic(a) => Motion {
                w: Vector3::zeros(),
                v: a.vector(),
            },
            JointMotion::Fixed => Motion::zero(),
        }
    }

    /// `m + S s`.
    #[inline]
    pub(crate) fn add_scaled(&self, m: &mut Motion, s: f64) {
        match self {
            JointMotion::Revolute(a) => a.add_scaled(&mut m.w, s),
            JointMotion::Prismatic(a) => a.add_scaled(&mut m.v, s),
            JointMotion::Fixed => {}
        }
    }

    /// `I S` for a spatial inertia `inertia` in the joint's body axes: `(I a, a x h)` for a
    /// revolute joint (a column of `I` for a coordinate axis), `(h x a, m a)` for a
    /// prismatic one.
    #[inline]
    pub(crate) fn inertia_times(&self, inertia: &SpatialInertia) -> Force {
        let h = &inertia.first_moment;
        match self {
            JointMotion::Revolute(a) => Force {
                n: a.rotated(&inertia.rotational),
                f: a.cross_scaled(h, -1.0),
            },
            JointMotion::Prismatic(a) => Force {
                n: a.cross_scaled(h, 1.0),
                f: a.vector() * inertia.mass,
            },
            JointMotion::Fixed => Force::zero(),
        }
    }

    /// `S . f` (the joint's share of a wrench).
    #[inline]
    pub(crate) fn dot(&self, f: &Force) -> f64 {
        match self {
            JointMotion::Revolute(a) => a.dot(&f.n),
            JointMotion::Prismatic(a) => a.dot(&f.f),
            JointMotion::Fixed => 0.0,
        }
    }

    /// `m x (S s)` (motion cross product).
    #[inline(always)]
    pub(crate) fn cross_scaled(&self, m: &Motion, s: f64) -> Motion {
        match self {
            JointMotion::Revolute(a) => Motion {
                w: a.cross_scaled(&m.w, s),
                v: a.cross_scaled(&m.v, s),
            },
            JointMotion::Prismatic(a) => Motion {
                w: Vector3::zeros(),
                v: a.cross_scaled(&m.w, s),
            },
            JointMotion::Fixed => Motion::zero(),
        }
    }

    /// `S` expressed in the axes of a child frame at pose `pose` in this joint's body
    /// frame (about the child origin): `(R^T a, R^T (a x t))` for a revolute joint (a row
    /// of `R` for a coordinate axis), `(0, R^T a)` for a prismatic one.
    #[inline]
    pub(crate) fn in_child(&self, pose: &Pose) -> Motion {
        let r = &pose.rotation;
        match self {
            JointMotion::Revolute(a) => Motion {
                w: a.rotated_back(r),
                v: r.tr_mul(&a.cross(&pose.translation)),
            },
            JointMotion::Prismatic(a) => Motion {
                w: Vector3::zeros(),
                v: a.rotated_back(r),
            },
            JointMotion::Fixed => Motion::zero(),
        }
    }

    /// `S` in world coordinates (about the world origin) for a body at world pose `pose`:
    /// `(R a, o x R a)` for a revolute joint, `(0, R a)` for a prismatic one.
    #[inline]
    pub(crate) fn in_world(&self, pose: &Pose) -> Motion {
        match self {
            JointMotion::Revolute(a) => {
                let w = a.rotated(&pose.rotation);
                Motion {
                    w,
                    v: pose.translation.cross(&w),
                }
            }
            JointMotion::Prismatic(a) => Motion {
                w: Vector3::zeros(),
                v: a.rotated(&pose.rotation),
            },
            JointMotion::Fixed => Motion::zero(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn general_axis() -> Vector3<f64> {
        Vector3::new(0.0, 0.6, 0.8)
    }

    #[test]
    fn specialised_operations_equal_the_general_formulas() {
        let m = Motion {
            w: Vector3::new(0.3, -1.2, 0.7),
            v: Vector3::new(-0.4, 0.5, 2.0),
        };
        let f = Force {
            n: Vector3::new(1.1, -0.2, 0.4),
            f: Vector3::new(0.6, 0.9, -1.3),
        };
        let r = axis_angle_rotation(&Vector3::new(0.48, 0.6, 0.64), 0.9);
        let pose = Pose::new(r, Vector3::new(0.2, -0.1, 0.5));
        for axis in [Vector3::x(), Vector3::y(), Vector3::z(), general_axis()] {
            for kind in [JointKind::Revolute { axis }, JointKind::Prismatic { axis }] {
                let j = JointMotion::of(&kind);
                let s = j.motion();
                let mut sum = m;
                j.add_scaled(&mut sum, 0.7);
                assert_eq!(sum, m + s * 0.7, "{kind:?}");
                assert_eq!(j.dot(&f), s.dot(&f), "{kind:?}");
                if let JointMotion::Revolute(a) | JointMotion::Prismatic(a) = j {
                    assert_eq!(a.cross(&m.v), a.vector().cross(&m.v), "{kind:?}");
                }
                let cross = m.cross_motion(&(s * 0.7));
                assert!((j.cross_scaled(&m, 0.7).w - cross.w).norm() < 1e-15);
                assert!((j.cross_scaled(&m, 0.7).v - cross.v).norm() < 1e-15);
                let child = j.in_child(&pose);
                let expected_child = pose.motion_to_child(&s);
                assert!((child.w - expected_child.w).norm() < 1e-15, "{kind:?}");
                assert!((child.v - expected_child.v).norm() < 1e-15, "{kind:?}");
                let world = j.in_world(&pose);
                // S in world coordinates is the body-frame S moved out of the body frame.
                let expected = Pose::new(r.transpose(), -(r.transpose() * pose.translation))
                    .motion_to_child(&s);
                assert!((world.w - expected.w).norm() < 1e-15, "{kind:?}");
                assert!((world.v - expected.v).norm() < 1e-15, "{kind:?}");
            }
        }
        assert_eq!(Axis::of(&general_axis()), Axis::General(general_axis()));
        assert_eq!(JointMotion::of(&JointKind::Fixed).dot(&f), 0.0);
    }

    #[test]
    fn rotation_about_an_axis_matches_rodrigues() {
        let r = axis_angle_rotation(&Vector3::new(0.48, 0.6, 0.64), 0.9);
        let angle = -1.3_f64;
        let (s, c) = angle.sin_cos();
        for axis in [Vector3::x(), Vector3::y(), Vector3::z(), general_axis()] {
            let fast = Axis::of(&axis).rotate(&r, s, c);
            let exact = r * axis_angle_rotation(&axis, angle);
            assert!((fast - exact).norm() < 1e-15, "{axis:?}");
        }
    }
}
