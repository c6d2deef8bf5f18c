//! Holonomic constraints `r(q) = 0` of closed kinematic loops and coupled joints
//! (supplemental Eqs. 21-22; docs/models/tawe.md#constraints): residual `r(q)`, Jacobian `J(q)` with
//! `rdot = J qdot`, its time derivative `Jdot(q, qdot)` and the velocity product
//! `kappa = Jdot qdot` (`rddot = J qddot + kappa`), and constrained forward dynamics with
//! Lagrange multipliers and Baumgarte stabilisation (docs/models/tawe.md#plant).
//!
//! Two constraint kinds are provided, both generic:
//!
//! * [`FrameCoincidence`]: two frames on different branches coincide in position
//!   (`r = d_a - d_b`, world axes) and/or orientation (`r = vec(mu_a ⊗ mu_b*)` with
//!   chain-propagated unit quaternions, see [`frame_quaternion`]);
//! * [`JointConstraint`]: a scalar joint-space constraint `phi(q) = 0` given by a
//!   [`JointSpaceFunction`] with its analytic gradient and gradient rate, e.g.
//!   [`LinearCoupling`] or [`HalfRotationCoupling`] (the supination-pronation coupling of a
//!   wrist modelled as two identical joints in series).
//!
//! Any other constraint implements the [`Constraint`] trait. A [`ConstraintSet`] stacks
//! constraints; [`ConstraintData`] is its preallocated workspace: once it exists, no function
//! of this module allocates.
//!
//! Convention (paper Eq. 1, generalized forces on the left-hand side): the constrained

//! dynamics is `M qddot + C qdot + g + D qdot = tau + J^T lambda`.

use std::fmt;
use std::ops::{Add, Div, Mul, Neg, Sub};
use std::sync::Arc;

use nalgebra::{DMatrix, DMatrixViewMut, DVector, Matrix3, Vector3};

use crate::data::Data;
use crate::dynamics::{bias_force, cholesky_in_place, cholesky_solve_in_place, inertia_matrix};
use crate::error::{check_len, check_vector, check_vectors, DynamicsError, Result};
use crate::kinematics::{update_placements, update_velocities};
use crate::model::{JointKind, Model};
use crate::spatial::skew;
use crate::tree_factor::{tree_factor_in_place, tree_solve_many_in_place};

/// A unit quaternion `[w, x, y, z]` (scalar first, Hamilton product; docs/models/tawe.md#conventions).
pub type Quaternion = [f64; 4];

mod authors;
mod dual;
mod dynamics;
mod frame_coincidence;
mod joint_space;
mod products;
mod quaternion;
mod set;

use self::dual::*;
pub(crate) use self::products::*;

pub use self::dynamics::*;
pub use self::frame_coincidence::*;
pub use self::joint_space::*;
pub use self::quaternion::*;
pub use self::set::*;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_numbers_differentiate_exactly() {
        // f(x) = sin(x) sqrt(x) / cos(x); compare with the analytic derivatives.
        let f = |x: Dual<Dual<f64>>| x.sin() * x.sqrt() / x.cos();
        let x0 = 0.7_f64;
        let x = Dual {
            re: Dual { re: x0, eps: 1.0 },
            eps: Dual { re: 1.0, eps: 0.0 },
        };
        let y = f(x);
        let g = |x: f64| x.sin() * x.sqrt() / x.cos();
        let d1 = |x: f64| {
            (x.cos() * x.sqrt() + x.sin() / (2.0 * x.sqrt())) / x.cos()
                + x.sin() * x.sqrt() * x.sin() / (x.cos() * x.cos())
        };
        let h = 1e-5;
        let d2 = (d1(x0 + h) - d1(x0 - h)) / (2.0 * h);
        assert!((y.re.re - g(x0)).abs() < 1e-15);
        assert!((y.eps.re - d1(x0)).abs() < 1e-14);
        assert!((y.re.eps - d1(x0)).abs() < 1e-14);
        assert!((y.eps.eps - d2).abs() < 1e-8 * d2.abs());
    }

    #[test]
    fn quaternion_of_rotation_round_trips_with_positive_scalar() {
        let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
        for angle in [0.0, 0.4, -2.0, 3.0, -3.1] {
            let r = crate::spatial::axis_angle_rotation(&axis, angle);
            let q = quaternion_from_rotation(&r);
            let expect: Quaternion = quat_axis_angle(&axis, angle);
            let sign = if expect[0] < 0.0 { -1.0 } else { 1.0 };
            for k in 0..4 {
                assert!((q[k] - sign * expect[k]).abs() < 1e-15, "{angle}: {q:?}");
            }
            assert!(q[0] >= 0.0);
        }
    }

    #[test]
    fn batched_gradients_equal_the_partials_one_by_one() {
        let coupling = HalfRotationCoupling {
            coordinates: vec![0, 2, 3],
            axes: vec![Vector3::z(), Vector3::y(), Vector3::x()],
            placements: vec![quat_normalize([0.9, 0.1, -0.3, 0.2]), [1.0, 0.0, 0.0, 0.0]],
            gain: 0.5,
        };
        let q = [0.3, 9.0, -0.45, 0.8];
        let qdot = [1.1, 9.0, -0.7, 0.35];
        let (mut gradient, mut rate) = ([0.0; 3], [0.0; 3]);
        coupling.gradient(&q, &mut gradient);
        coupling.gradient_rate(&q, &qdot, &mut rate);
        for (j, &c) in coupling.coordinates.iter().enumerate() {
            assert_eq!(gradient[j], coupling.partial(&q, c), "gradient {c}");
            assert_eq!(rate[j], coupling.partial_rate(&q, &qdot, c), "rate {c}");
            assert!(gradient[j] != 0.0 && rate[j] != 0.0);
        }
        // All three from one evaluation: the same numbers.
        let (mut g, mut r) = ([0.0; 3], [0.0; 3]);
        let value = coupling.value_gradient_rate(&q, &qdot, &mut g, &mut r);
        assert_eq!(value.to_bits(), coupling.value(&q).to_bits());
        assert_eq!((g, r), (gradient, rate));
    }

    #[test]
    fn dual_shortcuts_equal_the_general_operations() {
        let j: Jet<Dual<f64>, 2> = Jet {
            re: Dual { re: 0.7, eps: 1.3 },
            grad: [Dual { re: -0.4, eps: 2.0 }, Dual { re: 0.5, eps: -1.1 }],
        };
        let flat = |x: Jet<Dual<f64>, 2>| {
            [
                x.re.re,
                x.re.eps,
                x.grad[0].re,
                x.grad[0].eps,
                x.grad[1].re,
                x.grad[1].eps,
            ]
        };
        // == on the numbers (a scale may differ from the product in the sign of a zero)
        assert_eq!(flat(j.scale(-0.3)), flat(j * Jet::constant(-0.3)));
        assert_eq!(flat(j.square()), flat(j * j));
        let a = [j, j.sin(), j.scale(0.2), -j];
        let b = [0.9, -0.1, 0.3, 0.2];
        let (p, r) = (
            quat_mul_constant(a, &b),
            quat_mul(a, quat_constant_for_test(&b)),
        );
        for k in 0..4 {
            assert_eq!(flat(p[k]), flat(r[k]));
        }
    }

    #[test]
    fn products_with_axis_quaternions_skip_only_zeros() {
        let a = quat_normalize([0.3, -0.5, 0.7, 0.4]);
        let (s, c) = (0.6_f64, 0.8_f64);
        let general = Vector3::new(0.0, 0.6, 0.8);
        for axis in [Vector3::x(), Vector3::y(), Vector3::z(), general] {
            let full = quat_mul(a, [c, s * axis.x, s * axis.y, s * axis.z]);
            assert_eq!(quat_mul_axis(a, &axis, s, c), full, "{axis:?}");
        }
    }

    fn quat_constant_for_test<T: Real>(a: &Quaternion) -> [T; 4] {
        a.map(T::constant)
    }

    #[test]
    fn dual_sin_cos_are_sin_and_cos() {
        let x = Dual {
            re: Dual { re: 0.7, eps: 1.3 },
            eps: Dual { re: -0.4, eps: 2.0 },
        };
        let (s, c) = x.sin_cos();
        let (s1, c1) = (x.sin(), x.cos());
        for (a, b) in [(s, s1), (c, c1)] {
            assert_eq!(
                [a.re.re, a.re.eps, a.eps.re, a.eps.eps],
                [b.re.re, b.re.eps, b.eps.re, b.eps.eps]
            );
        }
        let j: Jet<Dual<f64>, 2> = Jet {
            re: x.re,
            grad: [x.eps, Dual { re: 0.5, eps: -1.0 }],
        };
        let (s, c) = j.sin_cos();
        let (s1, c1) = (j.sin(), j.cos());
        for (a, b) in [(s, s1), (c, c1)] {
            assert_eq!((a.re.re, a.re.eps), (b.re.re, b.re.eps));
            for k in 0..2 {
                assert_eq!((a.grad[k].re, a.grad[k].eps), (b.grad[k].re, b.grad[k].eps));
            }
        }
    }

    #[test]
    fn half_rotation_coupling_vanishes_on_squared_rotations() {
        // R = (Rz(a) Rx(b))^2 expressed as Rz(q1) Ry(q3) Rx(q2): extract the zyx angles.
        let (a, b) = (0.3_f64, -0.5_f64);
        let half = quat_mul(
            quat_axis_angle(&Vector3::z(), a),
            quat_axis_angle(&Vector3::x(), b),
        );
        let mu = quat_mul(half, half);
        let (w, x, y, z) = (mu[0], mu[1], mu[2], mu[3]);
        let roll = (2.0 * (y * z + w * x)).atan2(w * w - x * x - y * y + z * z);
        let pitch = (-2.0 * (x * z - w * y)).asin();
        let yaw = (2.0 * (x * y + w * z)).atan2(w * w + x * x - y * y - z * z);
        let coupling = HalfRotationCoupling {
            coordinates: vec![0, 1, 2],
            axes: vec![Vector3::z(), Vector3::y(), Vector3::x()],
            placements: vec![[1.0, 0.0, 0.0, 0.0]; 2],
            gain: 0.5,
        };
        // Coordinates in chain order z, y, x.
        let q = [yaw, pitch, roll];
        assert!(coupling.value(&q).abs() < 1e-15, "{}", coupling.value(&q));
        // Not zero off the constraint.
        assert!(coupling.value(&[yaw, pitch + 0.1, roll]).abs() > 1e-3);
    }
}
