//! The equivalent ellipsoid of inertia: the homogeneous solid ellipsoid of the same mass
//! whose inertia tensor about its centre is the given one. For principal moments
//! `I_1, I_2, I_3` and mass `m` its semi-axes are
//! `a_i = sqrt(5 / (2 m) (I_j + I_k - I_i))` along the principal axes, since the ellipsoid's
//! moments are `I_i = m (a_j^2 + a_k^2) / 5`. A tensor that breaks the triangle inequality
//! (or a mass <= 0), as an adapting estimate can, has no such ellipsoid: the offending
//! semi-axes are drawn as zero and the ellipsoid is flagged not physical.

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, UnitQuaternion, Vector3};

/// An ellipsoid: centre, orientation of its principal axes and semi-axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid {
    /// Centre.
    pub centre: Vector3<f64>,
    /// Rotation whose columns are the principal axes (a proper rotation).
    pub axes: Matrix3<f64>,
    /// Semi-axis lengths along the columns of `axes` (m).
    pub semi_axes: Vector3<f64>,
    /// Whether mass and tensor are those of a real body (mass > 0, triangle inequality).
    pub physical: bool,
}

impl Ellipsoid {
    /// The equivalent ellipsoid of mass `mass` with inertia `inertia` about `centre` (the
    /// symmetric part of `inertia` is used); `None` if an input is not finite.
    pub fn of_inertia(mass: f64, inertia: &Matrix3<f64>, centre: Vector3<f64>) -> Option<Self> {
        if !mass.is_finite()
            || !inertia.iter().all(|x| x.is_finite())
            || !centre.iter().all(|x| x.is_finite())
        {
            return None;
        }
        let symmetric = (inertia + inertia.transpose()) * 0.5;
        let eigen = SymmetricEigen::new(symmetric);
        let mut axes = eigen.eigenvectors;
        if axes.determinant() < 0.0 {
            axes.set_column(2, &(-axes.column(2)));
        }
        let i = eigen.eigenvalues;
        let mut semi_axes = Vector3::zeros();
        let mut physical = mass > 0.0;
        for k in 0..3 {
            let square = 2.5 / mass * (i[(k + 1) % 3] + i[(k + 2) % 3] - i[k]);
            if mass > 0.0 && square >= 0.0 {
                semi_axes[k] = square.sqrt();
            } else {
                physical = false;
            }
        }
        Some(Self {
            centre,
            axes,
            semi_axes,
            physical,
        })
    }

    /// The orientation as a unit quaternion `(x, y, z, w)`.
    pub fn quaternion(&self) -> [f64; 4] {
        quaternion_of(&self.axes)
    }
}

/// The unit quaternion `(x, y, z, w)` of a rotation matrix (Shepperd's method; exact to
/// round-off for an orthonormal matrix).
pub fn quaternion_of(rotation: &Matrix3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rotation));
    [q.i, q.j, q.k, q.w]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_solid_ellipsoid_gives_back_its_semi_axes() {
        let (m, a, b, c) = (2.0, 0.3, 0.2, 0.1);
        let inertia = Matrix3::from_diagonal(&Vector3::new(
            m * (b * b + c * c) / 5.0,
            m * (a * a + c * c) / 5.0,
            m * (a * a + b * b) / 5.0,
        ));
        // Rotate it by 0.6 rad about z: the semi-axes stay, the axes turn.
        let r = *nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 0.6).matrix();
        let e = Ellipsoid::of_inertia(
            m,
            &(r * inertia * r.transpose()),
            Vector3::new(1.0, 2.0, 3.0),
        )
        .unwrap();
        assert!(e.physical);
        assert!((e.axes.determinant() - 1.0).abs() < 1e-12);
        let mut found: Vec<(f64, Vector3<f64>)> = (0..3)
            .map(|k| (e.semi_axes[k], e.axes.column(k).into_owned()))
            .collect();
        found.sort_by(|x, y| y.0.total_cmp(&x.0));
        for ((s, axis), (expected, direction)) in found.iter().zip([
            (a, r * Vector3::x()),
            (b, r * Vector3::y()),
            (c, r * Vector3::z()),
        ]) {
            assert!((s - expected).abs() < 1e-12, "{s} vs {expected}");
            assert!(axis.dot(&direction).abs() > 1.0 - 1e-12);
        }
        assert_eq!(e.centre, Vector3::new(1.0, 2.0, 3.0));
    }

    #[test]
    fn a_tensor_breaking_the_triangle_inequality_is_not_physical() {
        let inertia = Matrix3::from_diagonal(&Vector3::new(1.0, 0.1, 0.1));
        let e = Ellipsoid::of_inertia(1.0, &inertia, Vector3::zeros()).unwrap();
        assert!(!e.physical);
        assert!(e.semi_axes.iter().all(|s| s.is_finite() && *s >= 0.0));
        let e = Ellipsoid::of_inertia(-1.0, &Matrix3::identity(), Vector3::zeros()).unwrap();
        assert!(!e.physical);
        assert!(Ellipsoid::of_inertia(f64::NAN, &Matrix3::identity(), Vector3::zeros()).is_none());
    }

    #[test]
    fn quaternions_are_unit_and_match_the_rotation() {
        let r = *nalgebra::Rotation3::from_euler_angles(0.3, -0.4, 1.2).matrix();
        let [x, y, z, w] = quaternion_of(&r);
        assert!(((x * x + y * y + z * z + w * w) - 1.0).abs() < 1e-14);
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        assert!((q.to_rotation_matrix().matrix() - r).norm() < 1e-14);
    }
}
