//! Quaternion algebra, rotation matrices and z-y-x Euler maps (docs/estimators.md#conventions
//! and docs/models/tawe.md#conventions).
//!
//! Quaternions are plain 4-vectors `q = [w, x, y, z]` (scalar first). The product is
//! Hamilton's (`a ⊗ b` applies `b` first), so that `Rq(a ⊗ b) = Rq(a) Rq(b)`.
//!
//! The rotation matrix [`rotation_matrix`] is always the "unit" form of docs/estimators.md#conventions, used as
//! is for non-unit quaternions: the WKI filter's Jacobians are derivatives of exactly that
//! polynomial, see [`rotation_matrix_derivatives`].
//!
//! Euler vectors `e = [e1, e2, e3]` are [roll about x, pitch about y, yaw about z] with
//! `R(e) = Rz(e3) Ry(e2) Rx(e1)` (intrinsic z-y-x) and `Q(e) = qz(e3) ⊗ qy(e2) ⊗ qx(e1)`.
//! The inverse map [`euler_from_quaternion`] (`E(p)`) clamps the argument of its `asin`,
//! so a rounding excursion cannot produce NaN. The maps that divide by `cos e2`
//! ([`euler_jacobian`], [`euler_rate_matrix`]) return [`EulerSingularityError`] near
//! `e2 = ±90°` instead of huge or non-finite numbers.

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3, Vector4};
use thiserror::Error;

/// Smallest `cos e2` (cosine of the pitch angle) accepted by the maps that divide by it;
/// it corresponds to `|e2| ≤ 90° - 5.7e-5°`.
pub const MIN_COS_PITCH: f64 = 1e-6;

/// The z-y-x Euler parametrisation is singular at the given pitch (`e2 = ±90°`).
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[error(
    "{map}: pitch angle e2 = {pitch_deg:.6} deg is at the z-y-x Euler singularity \
     (cos e2 = {cos_pitch:e}); |cos e2| must be at least {MIN_COS_PITCH:e} \
     (|e2| below about 89.99994 deg)"
)]
pub struct EulerSingularityError {
    /// Which map detected the singularity.
    pub map: &'static str,
    /// The pitch angle `e2` in degrees (`asin` of the clamped argument).
    pub pitch_deg: f64,
    /// The cosine of the pitch angle as computed by the map.
    pub cos_pitch: f64,
}

/// Identity quaternion `[1, 0, 0, 0]`.
pub fn identity() -> Vector4<f64> {
    Vector4::new(1.0, 0.0, 0.0, 0.0)
}

/// Hamilton product `a ⊗ b = [a_w b_w - a_v·b_v, a_w b_v + b_w a_v + a_v × b_v]` (docs/estimators.md#conventions).
pub fn hamilton_product(a: &Vector4<f64>, b: &Vector4<f64>) -> Vector4<f64> {
    Vector4::new(
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    )
}

/// Conjugate `q* = [w, -x, -y, -z]` (docs/estimators.md#conventions).
pub fn conjugate(q: &Vector4<f64>) -> Vector4<f64> {
    Vector4::new(q[0], -q[1], -q[2], -q[3])
}

/// Left product matrix `L(a)` with `a ⊗ b = L(a) b` (docs/estimators.md#conventions).
pub fn left_product_matrix(a: &Vector4<f64>) -> Matrix4<f64> {
    Matrix4::new(
        a[0], -a[1], -a[2], -a[3], //
        a[1], a[0], -a[3], a[2], //
        a[2], a[3], a[0], -a[1], //
        a[3], -a[2], a[1], a[0],
    )
}

/// Right product matrix `Rr(b)` with `a ⊗ b = Rr(b) a` (docs/estimators.md#conventions).
pub fn right_product_matrix(b: &Vector4<f64>) -> Matrix4<f64> {
    Matrix4::new(
        b[0], -b[1], -b[2], -b[3], //
        b[1], b[0], b[3], -b[2], //
        b[2], -b[3], b[0], b[1], //
        b[3], b[2], -b[1], b[0],
    )
}

/// Rotation matrix `Rq(q)` in the unit form of docs/estimators.md#conventions, used as is for non-unit `q`.
pub fn rotation_matrix(q: &Vector4<f64>) -> Matrix3<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    Matrix3::new(
        1.0 - 2.0 * y * y - 2.0 * z * z,
        2.0 * x * y - 2.0 * z * w,
        2.0 * x * z + 2.0 * y * w,
        2.0 * x * y + 2.0 * z * w,
        1.0 - 2.0 * x * x - 2.0 * z * z,
        2.0 * y * z - 2.0 * x * w,
        2.0 * x * z - 2.0 * y * w,
        2.0 * y * z + 2.0 * x * w,
        1.0 - 2.0 * x * x - 2.0 * y * y,
    )
}

/// Partial derivatives `[∂Rq/∂w, ∂Rq/∂x, ∂Rq/∂y, ∂Rq/∂z]` of the unit form
/// [`rotation_matrix`] (docs/estimators.md#residual, rows 2-4).
pub fn rotation_matrix_derivatives(q: &Vector4<f64>) -> [Matrix3<f64>; 4] {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    let d_w = Matrix3::new(0.0, -z, y, z, 0.0, -x, -y, x, 0.0) * 2.0;
    let d_x = Matrix3::new(0.0, y, z, y, -2.0 * x, -w, z, w, -2.0 * x) * 2.0;
    let d_y = Matrix3::new(-2.0 * y, x, w, x, 0.0, z, -w, z, -2.0 * y) * 2.0;
    let d_z = Matrix3::new(-2.0 * z, -w, x, w, -2.0 * z, y, x, y, 0.0) * 2.0;
    [d_w, d_x, d_y, d_z]
}

/// Elementary rotation `Rx(a)` about x (docs/models/tawe.md#conventions).
pub fn rotation_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Elementary rotation `Ry(a)` about y (docs/models/tawe.md#conventions).
pub fn rotation_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Elementary rotation `Rz(a)` about z (docs/models/tawe.md#conventions).
pub fn rotation_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Derivative `dRx/da` of the elementary rotation about x (the `Rx'` of docs/estimators.md#residual).
pub fn rotation_x_derivative(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(0.0, 0.0, 0.0, 0.0, -s, -c, 0.0, c, -s)
}

/// Derivative `dRy/da` of the elementary rotation about y (the `Ry'` of docs/estimators.md#residual).
pub fn rotation_y_derivative(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-s, 0.0, c, 0.0, 0.0, 0.0, -c, 0.0, -s)
}

/// Derivative `dRz/da` of the elementary rotation about z (the `Rz'` of docs/estimators.md#residual).
pub fn rotation_z_derivative(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-s, -c, 0.0, c, -s, 0.0, 0.0, 0.0, 0.0)
}

/// Rotation matrix of an Euler vector, `R(e) = Rz(e3) Ry(e2) Rx(e1)` (docs/estimators.md#conventions).
pub fn euler_rotation_matrix(e: &Vector3<f64>) -> Matrix3<f64> {
    rotation_z(e[2]) * rotation_y(e[1]) * rotation_x(e[0])
}

/// Elementary quaternion `qx(a) = [cos a/2, sin a/2, 0, 0]` (docs/estimators.md#conventions).
pub fn quaternion_x(a: f64) -> Vector4<f64> {
    let (s, c) = (0.5 * a).sin_cos();
    Vector4::new(c, s, 0.0, 0.0)
}

/// Elementary quaternion `qy(a) = [cos a/2, 0, sin a/2, 0]` (docs/estimators.md#conventions).
pub fn quaternion_y(a: f64) -> Vector4<f64> {
    let (s, c) = (0.5 * a).sin_cos();
    Vector4::new(c, 0.0, s, 0.0)
}

/// Elementary quaternion `qz(a) = [cos a/2, 0, 0, sin a/2]` (docs/estimators.md#conventions).
pub fn quaternion_z(a: f64) -> Vector4<f64> {
    let (s, c) = (0.5 * a).sin_cos();
    Vector4::new(c, 0.0, 0.0, s)
}

/// Quaternion of an Euler vector, `Q(e) = qz(e3) ⊗ qy(e2) ⊗ qx(e1)` (docs/estimators.md#conventions).
pub fn quaternion_from_euler(e: &Vector3<f64>) -> Vector4<f64> {
    hamilton_product(
        &hamilton_product(&quaternion_z(e[2]), &quaternion_y(e[1])),
        &quaternion_x(e[0]),
    )
}

/// Argument `s = 2 (p0 p2 - p1 p3)` of the pitch `asin`, clamped to `[-1, 1]`.
fn pitch_sine(p: &Vector4<f64>) -> f64 {
    (2.0 * (p[0] * p[2] - p[1] * p[3])).clamp(-1.0, 1.0)
}

/// Euler vector of a 4-vector, the map `E(p)` of docs/estimators.md#conventions (not normalised, invariant to
/// the sign of `p`; the `asin` argument is clamped to `[-1, 1]`).
pub fn euler_from_quaternion(p: &Vector4<f64>) -> Vector3<f64> {
    let (p0, p1, p2, p3) = (p[0], p[1], p[2], p[3]);
    let roll = (2.0 * (p2 * p3 + p0 * p1)).atan2(p0 * p0 - p1 * p1 - p2 * p2 + p3 * p3);
    let pitch = pitch_sine(p).asin();
    let yaw = (2.0 * (p1 * p2 + p0 * p3)).atan2(p0 * p0 + p1 * p1 - p2 * p2 - p3 * p3);
    Vector3::new(roll, pitch, yaw)
}

/// Jacobian `J_E(p) = ∂E/∂p` (3×4) of [`euler_from_quaternion`] (docs/estimators.md#prediction).
///
/// The pitch row divides by `sqrt(1 - s²)` with the clamped `s`; it returns an error when
/// that cosine is below [`MIN_COS_PITCH`] (or when an `atan2` denominator vanishes, which
/// happens only at the same singularity or at `p = 0`).
pub fn euler_jacobian(p: &Vector4<f64>) -> Result<Matrix3x4<f64>, EulerSingularityError> {
    let (p0, p1, p2, p3) = (p[0], p[1], p[2], p[3]);
    let s = pitch_sine(p);
    let cos_pitch = (1.0 - s * s).max(0.0).sqrt();
    let n1 = 2.0 * (p2 * p3 + p0 * p1);
    let d1 = p0 * p0 - p1 * p1 - p2 * p2 + p3 * p3;
    let n3 = 2.0 * (p1 * p2 + p0 * p3);
    let d3 = p0 * p0 + p1 * p1 - p2 * p2 - p3 * p3;
    let den1 = n1 * n1 + d1 * d1;
    let den3 = n3 * n3 + d3 * d3;
    // The negated comparisons also reject NaN.
    let regular = cos_pitch >= MIN_COS_PITCH && den1 > 0.0 && den3 > 0.0;
    if !regular {
        return Err(EulerSingularityError {
            map: "Euler Jacobian J_E(p)",
            pitch_deg: s.asin().to_degrees(),
            cos_pitch,
        });
    }
    let grad_n1 = [p1, p0, p3, p2];
    let grad_d1 = [p0, -p1, -p2, p3];
    let grad_s = [p2, -p3, p0, -p1];
    let grad_n3 = [p3, p2, p1, p0];
    let grad_d3 = [p0, p1, -p2, -p3];
    let mut jacobian = Matrix3x4::zeros();
    for k in 0..4 {
        jacobian[(0, k)] = (d1 * 2.0 * grad_n1[k] - n1 * 2.0 * grad_d1[k]) / den1;
        jacobian[(1, k)] = 2.0 * grad_s[k] / cos_pitch;
        jacobian[(2, k)] = (d3 * 2.0 * grad_n3[k] - n3 * 2.0 * grad_d3[k]) / den3;
    }
    Ok(jacobian)
}

/// Euler-rate matrix `T(e)` of the z-y-x convention, `ė = T(e) ω` with `ω` the body
/// angular velocity (docs/estimators.md#controller-outputs, `φ = e1`, `θ = e2`):
/// `T = [[1, sin φ tan θ, cos φ tan θ], [0, cos φ, -sin φ], [0, sin φ / cos θ, cos φ / cos θ]]`.
///
/// Returns an error when `|cos θ| <` [`MIN_COS_PITCH`] (or `θ` is not finite).
pub fn euler_rate_matrix(e: &Vector3<f64>) -> Result<Matrix3<f64>, EulerSingularityError> {
    let (sin_roll, cos_roll) = e[0].sin_cos();
    let (sin_pitch, cos_pitch) = e[1].sin_cos();
    let regular = cos_pitch.abs() >= MIN_COS_PITCH; // false for NaN too
    if !regular {
        return Err(EulerSingularityError {
            map: "Euler-rate matrix T(e)",
            pitch_deg: e[1].to_degrees(),
            cos_pitch,
        });
    }
    let tan_pitch = sin_pitch / cos_pitch;
    Ok(Matrix3::new(
        1.0,
        sin_roll * tan_pitch,
        cos_roll * tan_pitch,
        0.0,
        cos_roll,
        -sin_roll,
        0.0,
        sin_roll / cos_pitch,
        cos_roll / cos_pitch,
    ))
}

/// Rotation angle (rad, in `[0, π]`) of the relative rotation between two quaternions,
/// `2 atan2(|v|, |w|)` of `a* ⊗ b`; both are normalised first, the sign is irrelevant.
pub fn angle_between(a: &Vector4<f64>, b: &Vector4<f64>) -> f64 {
    let relative = hamilton_product(&conjugate(&a.normalize()), &b.normalize());
    let vector_norm = Vector3::new(relative[1], relative[2], relative[3]).norm();
    2.0 * vector_norm.atan2(relative[0].abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_rng::TestRng;

    impl TestRng {
        fn vector4(&mut self) -> Vector4<f64> {
            Vector4::new(self.next(), self.next(), self.next(), self.next())
        }
        fn vector3(&mut self, scale: f64) -> Vector3<f64> {
            Vector3::new(self.next(), self.next(), self.next()) * scale
        }
    }

    fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
        Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)
    }

    #[test]
    fn product_matrices_reproduce_the_hamilton_product() {
        let mut rng = TestRng(1);
        for _ in 0..50 {
            let a = rng.vector4();
            let b = rng.vector4();
            let ab = hamilton_product(&a, &b);
            assert!((left_product_matrix(&a) * b - ab).norm() < 1e-15);
            assert!((right_product_matrix(&b) * a - ab).norm() < 1e-15);
        }
    }

    #[test]
    fn hamilton_product_matches_vector_formula_and_conjugate_inverts() {
        let mut rng = TestRng(2);
        for _ in 0..50 {
            let a = rng.vector4();
            let b = rng.vector4();
            let av = Vector3::new(a[1], a[2], a[3]);
            let bv = Vector3::new(b[1], b[2], b[3]);
            let w = a[0] * b[0] - av.dot(&bv);
            let v = bv * a[0] + av * b[0] + av.cross(&bv);
            let ab = hamilton_product(&a, &b);
            assert!((ab - Vector4::new(w, v[0], v[1], v[2])).norm() < 1e-15);
            let u = a.normalize();
            let should_be_identity = hamilton_product(&u, &conjugate(&u));
            assert!((should_be_identity - identity()).norm() < 1e-15);
        }
    }

    #[test]
    fn rotation_matrix_is_multiplicative_and_orthonormal_for_unit_quaternions() {
        let mut rng = TestRng(3);
        for _ in 0..50 {
            let a = rng.vector4().normalize();
            let b = rng.vector4().normalize();
            let lhs = rotation_matrix(&hamilton_product(&a, &b));
            let rhs = rotation_matrix(&a) * rotation_matrix(&b);
            assert!((lhs - rhs).norm() < 1e-14);
            let r = rotation_matrix(&a);
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
            assert!((r.determinant() - 1.0).abs() < 1e-14);
            // Rotating a vector equals q ⊗ (0, v) ⊗ q*.
            let v = rng.vector3(1.0);
            let rotated = hamilton_product(
                &hamilton_product(&a, &Vector4::new(0.0, v[0], v[1], v[2])),
                &conjugate(&a),
            );
            let rv = r * v;
            assert!((Vector3::new(rotated[1], rotated[2], rotated[3]) - rv).norm() < 1e-14);
        }
    }

    #[test]
    fn rotation_matrix_derivatives_match_central_differences_for_non_unit_q() {
        let mut rng = TestRng(4);
        let h = 1e-6;
        for _ in 0..20 {
            let q = rng.vector4() * 1.3;
            let analytic = rotation_matrix_derivatives(&q);
            for (k, derivative) in analytic.iter().enumerate() {
                let mut plus = q;
                let mut minus = q;
                plus[k] += h;
                minus[k] -= h;
                let numeric = (rotation_matrix(&plus) - rotation_matrix(&minus)) / (2.0 * h);
                assert!((numeric - derivative).norm() < 1e-9, "component {k}");
            }
        }
    }

    #[test]
    fn elementary_rotation_derivatives_match_central_differences() {
        let h = 1e-6;
        for &a in &[-2.5, -0.7, 0.0, 0.3, 1.9] {
            type Elementary = fn(f64) -> Matrix3<f64>;
            let pairs: [(Elementary, Elementary); 3] = [
                (rotation_x, rotation_x_derivative),
                (rotation_y, rotation_y_derivative),
                (rotation_z, rotation_z_derivative),
            ];
            for (rotation, derivative) in pairs {
                let numeric = (rotation(a + h) - rotation(a - h)) / (2.0 * h);
                assert!((numeric - derivative(a)).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn euler_quaternion_round_trips() {
        let mut rng = TestRng(5);
        for _ in 0..200 {
            // Pitch inside (-90°, 90°), roll and yaw in (-π, π).
            let e = Vector3::new(rng.next() * 3.1, rng.next() * 1.55, rng.next() * 3.1);
            let q = quaternion_from_euler(&e);
            assert!((q.norm() - 1.0).abs() < 1e-15);
            assert!((euler_from_quaternion(&q) - e).norm() < 1e-12);
            assert!((euler_from_quaternion(&(-q)) - e).norm() < 1e-12);
            assert!((rotation_matrix(&q) - euler_rotation_matrix(&e)).norm() < 1e-14);
        }
        // And from a random unit quaternion through E and back (up to sign).
        for _ in 0..200 {
            let q = rng.vector4().normalize();
            let back = quaternion_from_euler(&euler_from_quaternion(&q));
            assert!((back - q).norm().min((back + q).norm()) < 1e-12);
        }
    }

    #[test]
    fn euler_map_clamps_rounding_excursions() {
        // s = 2(p0 p2 - p1 p3) slightly above 1.
        let p = Vector4::new(0.5f64.sqrt(), 0.0, 0.5f64.sqrt(), 0.0) * (1.0 + 1e-12);
        let e = euler_from_quaternion(&p);
        assert!(e.iter().all(|v| v.is_finite()));
        assert!((e[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let error = euler_jacobian(&p).unwrap_err();
        assert!(error.to_string().contains("Euler singularity"), "{error}");
    }

    #[test]
    fn euler_jacobian_matches_central_differences_for_non_unit_p() {
        let mut rng = TestRng(6);
        let h = 1e-6;
        let mut checked = 0;
        while checked < 100 {
            let p = rng.vector4() * 0.9;
            // Stay in the domain where the unclamped asin is smooth.
            if (2.0 * (p[0] * p[2] - p[1] * p[3])).abs() > 0.9 {
                continue;
            }
            let analytic = euler_jacobian(&p).unwrap();
            for k in 0..4 {
                let mut plus = p;
                let mut minus = p;
                plus[k] += h;
                minus[k] -= h;
                let mut numeric =
                    (euler_from_quaternion(&plus) - euler_from_quaternion(&minus)) / (2.0 * h);
                // Unwrap the atan2 branch cut.
                for value in numeric.iter_mut() {
                    if value.abs() > 1e5 {
                        *value = f64::NAN;
                    }
                }
                for row in 0..3 {
                    if numeric[row].is_nan() {
                        continue;
                    }
                    let tolerance = 1e-7 * (1.0 + analytic[(row, k)].abs());
                    assert!(
                        (numeric[row] - analytic[(row, k)]).abs() < tolerance,
                        "p = {p:?}, row {row}, column {k}: {} vs {}",
                        numeric[row],
                        analytic[(row, k)]
                    );
                }
            }
            checked += 1;
        }
    }

    #[test]
    fn euler_rate_matrix_maps_body_rates_to_euler_rates() {
        // ω = vee(Rᵀ Ṙ) for a known Euler trajectory; T(e) ω must equal ė.
        let mut rng = TestRng(7);
        let h = 1e-6;
        for _ in 0..50 {
            let e = Vector3::new(rng.next() * 1.5, rng.next() * 1.2, rng.next() * 3.0);
            let e_dot = rng.vector3(2.0);
            let r = euler_rotation_matrix(&e);
            let r_dot = (euler_rotation_matrix(&(e + e_dot * h))
                - euler_rotation_matrix(&(e - e_dot * h)))
                / (2.0 * h);
            let omega_skew = r.transpose() * r_dot;
            let omega = Vector3::new(omega_skew[(2, 1)], omega_skew[(0, 2)], omega_skew[(1, 0)]);
            assert!((skew(&omega) - omega_skew).norm() < 1e-8);
            let t = euler_rate_matrix(&e).unwrap();
            assert!((t * omega - e_dot).norm() < 1e-8);
        }
    }

    #[test]
    fn euler_rate_matrix_reports_the_singularity() {
        let e = Vector3::new(0.1, std::f64::consts::FRAC_PI_2, 0.2);
        let error = euler_rate_matrix(&e).unwrap_err();
        assert!(error.to_string().contains("89.99994"), "{error}");
        let nan = Vector3::new(0.1, f64::NAN, 0.2);
        assert!(euler_rate_matrix(&nan).is_err());
        assert!(euler_rate_matrix(&Vector3::new(0.0, 1.5, 0.0)).is_ok());
    }

    #[test]
    fn angle_between_measures_the_relative_rotation() {
        let a = quaternion_from_euler(&Vector3::new(0.1, -0.2, 0.3));
        let b = hamilton_product(&a, &quaternion_x(0.25));
        assert!((angle_between(&a, &b) - 0.25).abs() < 1e-14);
        assert!((angle_between(&a, &(-b)) - 0.25).abs() < 1e-14);
        assert!(angle_between(&a, &a) < 1e-7);
    }
}
