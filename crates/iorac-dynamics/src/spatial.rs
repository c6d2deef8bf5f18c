//! Spatial (6D) algebra in body coordinates: motion and force vectors, rigid transforms
//! and spatial inertias (Featherstone's notation, angular part first).
//!
//! All quantities are stored as pairs of 3-vectors, which is faster than 6x6 matrices for
//! the recursive algorithms of this crate.

use nalgebra::{Matrix3, Vector3};

/// Skew-symmetric matrix of a 3-vector: `skew(a) * b = a x b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Rotation matrix of angle `angle` about the unit axis `axis` (Rodrigues' formula).
#[inline]
pub fn axis_angle_rotation(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    axis_sin_cos_rotation(axis, s, c)
}

/// Rotation about the unit axis `axis` by the angle of sine `s` and cosine `c`
/// (Rodrigues' formula `R = c I + s [a]x + (1 - c) a a^T`).
#[inline]
pub(crate) fn axis_sin_cos_rotation(axis: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let t = 1.0 - c;
    let (x, y, z) = (axis.x, axis.y, axis.z);
    Matrix3::new(
        c + t * x * x,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        c + t * y * y,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        c + t * z * z,
    )
}

/// A spatial motion vector (twist or spatial acceleration): angular part `w`, linear part
/// `v` (velocity of the point at the origin of the frame of expression).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Motion {
    /// Angular part.
    pub w: Vector3<f64>,
    /// Linear part.
    pub v: Vector3<f64>,
}

/// A spatial force vector (wrench): moment `n` about the frame origin and force `f`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Force {
    /// Moment about the origin of the frame of expression.
    pub n: Vector3<f64>,
    /// Force.
    pub f: Vector3<f64>,
}

impl Motion {
    /// The zero motion.
    pub fn zero() -> Self {
        Self::default()
    }
    /// Motion cross product `self x m` (the derivative of `m` in a frame moving with `self`).
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            w: self.w.cross(&m.w),
            v: self.w.cross(&m.v) + self.v.cross(&m.w),
        }
    }
    /// Force cross product `self x* f`.
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            n: self.w.cross(&f.n) + self.v.cross(&f.f),
            f: self.w.cross(&f.f),
        }
    }
    /// Power pairing `self . f`.
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.w.dot(&f.n) + self.v.dot(&f.f)
    }
}

impl std::ops::Add for Motion {
    type Output = Motion;
    #[inline]
    fn add(self, o: Motion) -> Motion {
        Motion {
            w: self.w + o.w,
            v: self.v + o.v,
        }
    }
}

impl std::ops::Mul<f64> for Motion {
    type Output = Motion;
    #[inline]
    fn mul(self, s: f64) -> Motion {
        Motion {
            w: self.w * s,
            v: self.v * s,
        }
    }
}

impl Force {
    /// The zero force.
    pub fn zero() -> Self {
        Self::default()
    }
}

impl std::ops::Add for Force {
    type Output = Force;
    #[inline]
    fn add(self, o: Force) -> Force {
        Force {
            n: self.n + o.n,
            f: self.f + o.f,
        }
    }
}

impl std::ops::AddAssign for Force {
    #[inline]
    fn add_assign(&mut self, o: Force) {
        self.n += o.n;
        self.f += o.f;
    }
}

impl std::ops::Mul<f64> for Force {
    type Output = Force;
    #[inline]
    fn mul(self, s: f64) -> Force {
        Force {
            n: self.n * s,
            f: self.f * s,
        }
    }
}

/// A rigid placement of a child frame in a parent frame: `rotation` maps child axes to
/// parent axes and `translation` is the child origin in parent coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation from child axes to parent axes.
    pub rotation: Matrix3<f64>,
    /// Child origin in parent coordinates.
    pub translation: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self::identity()
    }
}

impl Pose {
    /// The identity placement.
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }
    /// A placement from a rotation and a translation.
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation,
        }
    }
    /// A pure translation.
    pub fn from_translation(translation: Vector3<f64>) -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation,
        }
    }
    /// Composition `self * other`: `other` is given in the frame of `self`.
    #[inline]
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rotation: self.rotation * other.rotation,
            translation: self.translation + self.rotation * other.translation,
        }
    }
    /// Maps a point given in child coordinates to parent coordinates.
    #[inline]
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.translation + self.rotation * p
    }
    /// Expresses a parent-frame motion vector in child coordinates.
    #[inline]
    pub fn motion_to_child(&self, m: &Motion) -> Motion {
        let rt = self.rotation.transpose();
        Motion {
            w: rt * m.w,
            v: rt * (m.v + m.w.cross(&self.translation)),
        }
    }
    /// Expresses a child-frame force vector in parent coordinates.
    #[inline]
    pub fn force_to_parent(&self, f: &Force) -> Force {
        let fp = self.rotation * f.f;
        Force {
            n: self.rotation * f.n + self.translation.cross(&fp),
            f: fp,
        }
    }
}

/// A spatial inertia about the origin of a body frame, in body axes: mass `m`, first moment
/// `h = m c` (c = centre of mass) and rotational inertia `i_origin` about the frame origin.
///
/// It is linear in the ten standard inertial parameters
/// `(m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)` (see [`SpatialInertia::from_parameters`]).
/// No physical-consistency check is made here: the model builder validates where asked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialInertia {
    /// Mass (kg).
    pub mass: f64,
    /// First moment of mass `m c` (kg m), body axes.
    pub first_moment: Vector3<f64>,
    /// Rotational inertia about the body frame origin, body axes (kg m^2).
    pub rotational: Matrix3<f64>,
}

impl Default for SpatialInertia {
    fn default() -> Self {
        Self::zero()
    }
}

/// Number of standard inertial parameters per body.
pub const PARAMETERS_PER_BODY: usize = 10;

/// Names of the ten standard inertial parameters, in regressor order.
pub const PARAMETER_SUFFIXES: [&str; PARAMETERS_PER_BODY] = [
    "m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz",
];

impl SpatialInertia {
    /// The zero inertia (a massless body).
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            first_moment: Vector3::zeros(),
            rotational: Matrix3::zeros(),
        }
    }

    /// Whether every inertial parameter is zero (a massless body; the algorithms skip it).
    #[inline]
    pub fn is_zero(&self) -> bool {
        let (h, i) = (&self.first_moment, &self.rotational);
        self.mass == 0.0
            && h.x == 0.0
            && h.y == 0.0
            && h.z == 0.0
            && i.m11 == 0.0
            && i.m12 == 0.0
            && i.m13 == 0.0
            && i.m21 == 0.0
            && i.m22 == 0.0
            && i.m23 == 0.0
            && i.m31 == 0.0
            && i.m32 == 0.0
            && i.m33 == 0.0
    }

    /// From mass, centre of mass `com` (body coordinates) and the inertia tensor
    /// `inertia_com` about the centre of mass in body axes (parallel-axis theorem applied).
    pub fn from_com(mass: f64, com: Vector3<f64>, inertia_com: Matrix3<f64>) -> Self {
        let sc = skew(&com);
        Self {
            mass,
            first_moment: com * mass,
            rotational: inertia_com - sc * sc * mass,
        }
    }

    /// From the ten standard parameters `(m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`:
    /// mass, first moment, and the inertia about the frame origin in body axes.
    pub fn from_parameters(p: &[f64; PARAMETERS_PER_BODY]) -> Self {
        Self {
            mass: p[0],
            first_moment: Vector3::new(p[1], p[2], p[3]),
            rotational: Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9]),
        }
    }

    /// The ten standard parameters, in the order of [`SpatialInertia::from_parameters`].
    pub fn parameters(&self) -> [f64; PARAMETERS_PER_BODY] {
        let i = &self.rotational;
        let h = &self.first_moment;
        [
            self.mass,
            h.x,
            h.y,
            h.z,
            i[(0, 0)],
            i[(0, 1)],
            i[(1, 1)],
            i[(0, 2)],
            i[(1, 2)],
            i[(2, 2)],
        ]
    }

    /// The unit inertia of parameter `k` (all parameters zero except `k`, which is one).
    pub fn basis(k: usize) -> Self {
        let mut p = [0.0; PARAMETERS_PER_BODY];
        if k < PARAMETERS_PER_BODY {
            p[k] = 1.0;
        }
        Self::from_parameters(&p)
    }

    /// Centre of mass (body coordinates); `None` for a massless body.
    pub fn com(&self) -> Option<Vector3<f64>> {
        (self.mass != 0.0).then(|| self.first_moment / self.mass)
    }

    /// Rotational inertia about the centre of mass; `None` for a massless body.
    pub fn inertia_about_com(&self) -> Option<Matrix3<f64>> {
        self.com().map(|c| {
            let sc = skew(&c);
            self.rotational + sc * sc * self.mass
        })
    }

    /// Momentum `I * m`.
    #[inline]
    pub fn apply(&self, m: &Motion) -> Force {
        Force {
            n: self.rotational * m.w + self.first_moment.cross(&m.v),
            f: m.v * self.mass - self.first_moment.cross(&m.w),
        }
    }

    /// The same inertia expressed in the parent frame of `pose` (about the parent origin,
    /// in parent axes): [`SpatialInertia::rotated`] by the rotation, then
    /// [`SpatialInertia::translated`] by the translation.
    #[inline(always)]
    pub fn to_parent(&self, pose: &Pose) -> SpatialInertia {
        self.rotated(&pose.rotation).translated(&pose.translation)
    }

    /// The same inertia about the same origin in axes rotated by `r` (`r` maps the current
    /// axes to the new ones): `(m, R h, R I R^T)`, the six distinct entries of the
    /// symmetric `R I R^T` computed once.
    #[inline]
    pub fn rotated(&self, r: &Matrix3<f64>) -> SpatialInertia {
        SpatialInertia {
            mass: self.mass,
            first_moment: r * self.first_moment,
            rotational: rotate_symmetric(r, &self.rotational),
        }
    }

    /// The same inertia about the origin of a frame in which the current origin sits at `p`
    /// (same axes; parallel axes): `h' = h + m p`,
    /// `I' = I - m S(p) S(p) - S(p) S(h) - S(h) S(p)`.
    #[inline]
    pub fn translated(&self, p: &Vector3<f64>) -> SpatialInertia {
        let (h, m, i) = (&self.first_moment, self.mass, &self.rotational);
        // With h' = h + m p and g = h + h' = 2 h + m p:
        // -m S(p)S(p) - S(p)S(h) - S(h)S(p) = m (|p|^2 I - p p^T) + 2 (p.h) I - h p^T - p h^T
        // has the diagonal p.g - p_j g_j and the entries -(h'_j p_k + p_j h_k) off it
        // (15 products).
        let moved = Vector3::new(h.x + m * p.x, h.y + m * p.y, h.z + m * p.z);
        let g = Vector3::new(h.x + moved.x, h.y + moved.y, h.z + moved.z);
        let diag = p.x * g.x + p.y * g.y + p.z * g.z;
        let xx = i.m11 + (diag - p.x * g.x);
        let yy = i.m22 + (diag - p.y * g.y);
        let zz = i.m33 + (diag - p.z * g.z);
        let xy = i.m12 - (moved.x * p.y + p.x * h.y);
        let xz = i.m13 - (moved.x * p.z + p.x * h.z);
        let yz = i.m23 - (moved.y * p.z + p.y * h.z);
        SpatialInertia {
            mass: m,
            first_moment: moved,
            rotational: Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
        }
    }
}

/// `R S R^T` of a symmetric `S` (its upper triangle is read) for a rotation `R`, in 28
/// products instead of the 45 of `(R S) R^T` on one triangle, by the decomposition of
/// the `Symmetric3::rotate` of the Metapod and Pinocchio libraries (the identities below,
/// derived here): with `S' = S - s22 I` (so `R S R^T = R S' R^T + s22 I`),
/// `S' = L E^T - [w]x` where `E` holds the first two columns of the identity,
/// `L = [[a, b], [b, d], [2c, 2e]]` and `w = (e, -c, 0)` (`a = s00 - s22`, `b = s01`,
/// `c = s02`, `d = s11 - s22`, `e = s12`). Then `R S' R^T = (R L)(R E)^T - [R w]x`: its
/// lower triangle is that of `X = (R L)(R E)^T` less that of `[R w]x`, and its first
/// diagonal entry follows from the trace, `a + d` (which a rotation keeps). The same
/// matrix as the direct product up to rounding.
#[inline]
pub(crate) fn rotate_symmetric(r: &Matrix3<f64>, s: &Matrix3<f64>) -> Matrix3<f64> {
    let s22 = s.m33;
    let (a, b, c, d, e) = (s.m11 - s22, s.m12, s.m13, s.m22 - s22, s.m23);
    let (two_c, two_e) = (c + c, e + e);
    // rows 1 and 2 of R L
    let p1 = [
        r.m21 * a + r.m22 * b + r.m23 * two_c,
        r.m21 * b + r.m22 * d + r.m23 * two_e,
    ];
    let p2 = [
        r.m31 * a + r.m32 * b + r.m33 * two_c,
        r.m31 * b + r.m32 * d + r.m33 * two_e,
    ];
    // X[i][j] = (R L)_i . (R E)_j, (R E)_j = (R[j][0], R[j][1])
    let x10 = p1[0] * r.m11 + p1[1] * r.m12;
    let x11 = p1[0] * r.m21 + p1[1] * r.m22;
    let x20 = p2[0] * r.m11 + p2[1] * r.m12;
    let x21 = p2[0] * r.m21 + p2[1] * r.m22;
    let x22 = p2[0] * r.m31 + p2[1] * r.m32;
    // u = R w
    let u0 = r.m11 * e - r.m12 * c;
    let u1 = r.m21 * e - r.m22 * c;
    let u2 = r.m31 * e - r.m32 * c;
    let xx = (a + d - x11 - x22) + s22;
    let (xy, xz, yz) = (x10 - u2, x20 + u1, x21 - u0);
    let (yy, zz) = (x11 + s22, x22 + s22);
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

/// The linear map `A` of the ten standard parameters under a change of frame: for a body
/// whose frame sits at `pose` in a parent frame, `pi_parent = A pi` with `pi` its parameters
/// about its own origin in its axes and `pi_parent` those of the same body about the parent
/// origin in parent axes ([`SpatialInertia::to_parent`]). Row `j`, column `k`:
/// `A[j][k]` = parameter `j` of the unit inertia `k` moved to the parent.
pub fn parameter_map(pose: &Pose) -> [[f64; PARAMETERS_PER_BODY]; PARAMETERS_PER_BODY] {
    let columns: [[f64; PARAMETERS_PER_BODY]; PARAMETERS_PER_BODY] =
        std::array::from_fn(|k| SpatialInertia::basis(k).to_parent(pose).parameters());
    std::array::from_fn(|j| std::array::from_fn(|k| columns[k][j]))
}

impl std::ops::Add for SpatialInertia {
    type Output = SpatialInertia;
    fn add(self, o: SpatialInertia) -> SpatialInertia {
        SpatialInertia {
            mass: self.mass + o.mass,
            first_moment: self.first_moment + o.first_moment,
            rotational: self.rotational + o.rotational,
        }
    }
}

impl std::ops::Sub for SpatialInertia {
    type Output = SpatialInertia;
    fn sub(self, o: SpatialInertia) -> SpatialInertia {
        SpatialInertia {
            mass: self.mass - o.mass,
            first_moment: self.first_moment - o.first_moment,
            rotational: self.rotational - o.rotational,
        }
    }
}

impl std::ops::AddAssign for SpatialInertia {
    fn add_assign(&mut self, o: SpatialInertia) {
        self.mass += o.mass;
        self.first_moment += o.first_moment;
        self.rotational += o.rotational;
    }
}

/// Coriolis factorisation: which bilinear form `B(I, V) W` splits the velocity-product
/// wrench `V x* I V` of each body. Both make `Mdot - 2C` skew and give the same `C qdot`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub enum Factorisation {
    /// The Christoffel-consistent factorisation (unique `C` with `C_ij = Gamma_ijk qdot_k`,
    /// Christoffel symbols of the first kind). In body coordinates
    /// `B(V) W = 1/2 [V x* (I W) + I (V x W) + W x* (I V)]`.
    #[default]
    Christoffel,
    /// The classical body-Jacobian factorisation about each body frame origin,
    /// `C = sum_b J_b^T (M_b Jdot_b + B_b J_b)` with, in body axes,
    /// `B_b = [[S(w) I_o + I_o S(w), S(h) S(w)], [-S(w) S(h), m S(w)]]` (torque rows first,
    /// angular columns first). For a body whose centre of mass is at its frame origin this
    /// is `m J_v^T Jdot_v + J_w^T I Jdot_w + J_w^T S(w) I J_w`, the form used by the
    /// authors' code for the inertial part.
    BodyJacobian,
}

impl SpatialInertia {
    /// The factorised velocity-product wrench `B(I, v) w` (bilinear in `v`, `w`; equal to
    /// `v x* I v` when `w = v`).
    #[inline]
    pub fn coriolis_wrench(&self, factorisation: Factorisation, v: &Motion, w: &Motion) -> Force {
        match factorisation {
            Factorisation::Christoffel => {
                let iw = self.apply(w);
                let iv = self.apply(v);
                let a = v.cross_force(&iw);
                let b = self.apply(&v.cross_motion(w));
                let c = w.cross_force(&iv);
                Force {
                    n: (a.n + b.n + c.n) * 0.5,
                    f: (a.f + b.f + c.f) * 0.5,
                }
            }
            Factorisation::BodyJacobian => {
                let om = &v.w;
                let h = &self.first_moment;
                let io = &self.rotational;
                Force {
                    n: om.cross(&(io * w.w)) + io * om.cross(&w.w) + h.cross(&om.cross(&w.v)),
                    f: -om.cross(&h.cross(&w.w)) + om.cross(&w.v) * self.mass,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_inertia() -> SpatialInertia {
        SpatialInertia::from_com(
            2.0,
            Vector3::new(0.1, -0.2, 0.3),
            Matrix3::new(0.3, 0.01, 0.02, 0.01, 0.2, -0.03, 0.02, -0.03, 0.25),
        )
    }

    #[test]
    fn rotate_symmetric_is_the_congruence_by_the_rotation() {
        let tensors = [
            Matrix3::new(0.3, 0.01, 0.02, 0.01, 0.2, -0.03, 0.02, -0.03, 0.25),
            // the last diagonal entry dominant, and indefinite
            Matrix3::new(1e-3, 0.4, -0.2, 0.4, -0.7, 0.9, -0.2, 0.9, 25.0),
        ];
        for (k, s) in tensors.iter().enumerate() {
            for (axis, angle) in [
                (Vector3::new(0.0, 0.6, 0.8), 0.7),
                (Vector3::new(1.0, -2.0, 0.5), -2.9),
                (Vector3::z(), std::f64::consts::FRAC_PI_2),
            ] {
                let r = axis_angle_rotation(&axis.normalize(), angle);
                let direct = r * s * r.transpose();
                let rotated = rotate_symmetric(&r, s);
                assert_eq!(rotated, rotated.transpose());
                let scale = s.norm();
                assert!(
                    (rotated - direct).norm() < 1e-15 * 8.0 * scale,
                    "tensor {k}: {rotated} vs {direct}"
                );
            }
        }
    }

    #[test]
    fn factorisations_give_velocity_product() {
        let i = sample_inertia();
        let v = Motion {
            w: Vector3::new(0.3, -1.2, 0.7),
            v: Vector3::new(-0.4, 0.5, 2.0),
        };
        let exact = v.cross_force(&i.apply(&v));
        for f in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
            let b = i.coriolis_wrench(f, &v, &v);
            assert!((b.n - exact.n).norm() < 1e-13, "{f:?}");
            assert!((b.f - exact.f).norm() < 1e-13, "{f:?}");
        }
    }

    #[test]
    fn parameters_round_trip_and_transform() {
        let i = sample_inertia();
        let j = SpatialInertia::from_parameters(&i.parameters());
        assert_eq!(i, j);
        let pose = Pose::new(
            axis_angle_rotation(&Vector3::new(0.0, 0.6, 0.8), 0.7),
            Vector3::new(0.2, 0.1, -0.4),
        );
        // momentum transforms as a force: X^T I X v = I_parent v_parent
        let vp = Motion {
            w: Vector3::new(0.1, 0.2, 0.3),
            v: Vector3::new(-0.3, 0.2, 0.5),
        };
        let vc = pose.motion_to_child(&vp);
        let lhs = pose.force_to_parent(&i.apply(&vc));
        let rhs = i.to_parent(&pose).apply(&vp);
        assert!((lhs.n - rhs.n).norm() < 1e-14 && (lhs.f - rhs.f).norm() < 1e-14);
    }

    #[test]
    fn parameter_map_moves_parameters_like_to_parent() {
        let i = sample_inertia();
        let pose = Pose::new(
            axis_angle_rotation(&Vector3::new(0.6, 0.0, 0.8), -1.1),
            Vector3::new(0.3, -0.2, 0.5),
        );
        let a = parameter_map(&pose);
        let p = i.parameters();
        let moved = i.to_parent(&pose).parameters();
        for j in 0..PARAMETERS_PER_BODY {
            let ap: f64 = (0..PARAMETERS_PER_BODY).map(|k| a[j][k] * p[k]).sum();
            assert!((ap - moved[j]).abs() < 1e-14, "{j}: {ap} vs {}", moved[j]);
        }
    }
}
