//! The pseudo-inertia matrix of a rigid body (Wensing, Kim & Slotine, RA-L 2018, Eq. 6):
//! `J(pi) = [[Sigma, h], [h^T, m]]` with `Sigma = tr(I)/2 1 - I` the second moment of the
//! mass distribution about the body frame origin, as a linear bijection between the ten
//! standard inertial parameters `pi = (m, mx, my, mz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)` and the
//! symmetric 4x4 matrices, and its adjoint. A parameter vector is realised by some mass
//! distribution exactly when `J(pi)` is positive semidefinite (ibid., Theorem 1).

use iorac_dynamics::SpatialInertia;
use nalgebra::{Matrix3, Matrix4, Vector3};

/// Number of standard inertial parameters of a rigid body.
pub const RIGID_BODY_PARAMETERS: usize = iorac_dynamics::PARAMETERS_PER_BODY;

/// `Sigma = tr(I)/2 1 - I` of a rotational inertia `I` (and the inverse map
/// `I = tr(Sigma) 1 - Sigma`, see [`rotational_inertia_of_second_moment`]).
pub fn second_moment_of_rotational_inertia(inertia: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * (0.5 * inertia.trace()) - inertia
}

/// `I = tr(Sigma) 1 - Sigma`, the rotational inertia of a second-moment matrix.
pub fn rotational_inertia_of_second_moment(sigma: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::identity() * sigma.trace() - sigma
}

/// `J(pi)` (Wensing, Kim & Slotine 2018, Eq. 6).
pub fn pseudo_inertia(pi: &[f64; RIGID_BODY_PARAMETERS]) -> Matrix4<f64> {
    let sigma =
        second_moment_of_rotational_inertia(&SpatialInertia::from_parameters(pi).rotational);
    let mut j = Matrix4::zeros();
    j.fixed_view_mut::<3, 3>(0, 0).copy_from(&sigma);
    for k in 0..3 {
        j[(k, 3)] = pi[1 + k];
        j[(3, k)] = pi[1 + k];
    }
    j[(3, 3)] = pi[0];
    j
}

/// The parameters `pi` of a pseudo-inertia `J` (the inverse of [`pseudo_inertia`]; only the
/// symmetric part of `J` is read).
pub fn parameters_of_pseudo_inertia(j: &Matrix4<f64>) -> [f64; RIGID_BODY_PARAMETERS] {
    let mut sigma = Matrix3::zeros();
    for r in 0..3 {
        for c in 0..3 {
            sigma[(r, c)] = 0.5 * (j[(r, c)] + j[(c, r)]);
        }
    }
    let h = |k: usize| 0.5 * (j[(k, 3)] + j[(3, k)]);
    SpatialInertia {
        mass: j[(3, 3)],
        first_moment: Vector3::new(h(0), h(1), h(2)),
        rotational: rotational_inertia_of_second_moment(&sigma),
    }
    .parameters()
}

/// The adjoint of `J`: the vector `a` with `a^T d_pi = <S, J(d_pi)>` (Frobenius inner
/// product) for every `d_pi`; e.g. the gradient of `log det J(pi)` is the adjoint of
/// `J(pi)^-1`.
pub fn pseudo_inertia_adjoint(s: &Matrix4<f64>) -> [f64; RIGID_BODY_PARAMETERS] {
    let sym = |r: usize, c: usize| 0.5 * (s[(r, c)] + s[(c, r)]);
    // <S_sigma, tr(dI)/2 1 - dI> = <tr(S_sigma)/2 1 - S_sigma, dI>; an off-diagonal entry of
    // dI appears twice in the Frobenius product.
    let half_trace = 0.5 * (s[(0, 0)] + s[(1, 1)] + s[(2, 2)]);
    [
        s[(3, 3)],
        2.0 * sym(0, 3),
        2.0 * sym(1, 3),
        2.0 * sym(2, 3),
        half_trace - s[(0, 0)],
        -2.0 * sym(0, 1),
        half_trace - s[(1, 1)],
        -2.0 * sym(0, 2),
        -2.0 * sym(1, 2),
        half_trace - s[(2, 2)],
    ]
}

/// The inverse of the adjoint: the symmetric `S` with `<S, J(d_pi)> = g^T d_pi` for every
/// `d_pi` (the gradient `g` in parameter coordinates written as a matrix on pseudo-inertias).
pub fn pseudo_inertia_adjoint_inverse(g: &[f64; RIGID_BODY_PARAMETERS]) -> Matrix4<f64> {
    // <S_sigma, tr(dI)/2 1 - dI> = <G_I, dI> with G_I the symmetric matrix of the inertia
    // gradient (off-diagonals halved) gives tr(S_sigma)/2 1 - S_sigma = G_I, i.e.
    // S_sigma = tr(G_I) 1 - G_I.
    let g_inertia = Matrix3::new(
        g[4],
        0.5 * g[5],
        0.5 * g[7],
        0.5 * g[5],
        g[6],
        0.5 * g[8],
        0.5 * g[7],
        0.5 * g[8],
        g[9],
    );
    let s_sigma = rotational_inertia_of_second_moment(&g_inertia);
    let mut s = Matrix4::zeros();
    s.fixed_view_mut::<3, 3>(0, 0).copy_from(&s_sigma);
    for k in 0..3 {
        s[(k, 3)] = 0.5 * g[1 + k];
        s[(3, k)] = 0.5 * g[1 + k];
    }
    s[(3, 3)] = g[0];
    s
}

/// The pseudo-inertia `J(e_k)` of the k-th unit parameter vector (the basis of the map).
pub fn pseudo_inertia_basis(k: usize) -> Matrix4<f64> {
    let mut e = [0.0; RIGID_BODY_PARAMETERS];
    if k < RIGID_BODY_PARAMETERS {
        e[k] = 1.0;
    }
    pseudo_inertia(&e)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> [f64; RIGID_BODY_PARAMETERS] {
        [2.0, 0.1, -0.3, 0.2, 0.5, 0.01, 0.4, -0.02, 0.03, 0.3]
    }

    #[test]
    fn the_map_and_its_inverse_round_trip() {
        let p = sample();
        let back = parameters_of_pseudo_inertia(&pseudo_inertia(&p));
        for k in 0..RIGID_BODY_PARAMETERS {
            assert!((back[k] - p[k]).abs() <= 1e-15 * (1.0 + p[k].abs()), "{k}");
        }
    }

    #[test]
    fn the_adjoint_matches_the_frobenius_product() {
        let s = Matrix4::new(
            1.0, 0.2, -0.1, 0.3, 0.2, 2.0, 0.4, -0.5, -0.1, 0.4, 3.0, 0.6, 0.3, -0.5, 0.6, 4.0,
        );
        let a = pseudo_inertia_adjoint(&s);
        for (k, ak) in a.iter().enumerate() {
            let direct = s.component_mul(&pseudo_inertia_basis(k)).sum();
            assert!((ak - direct).abs() <= 1e-14, "{k}: {ak} vs {direct}");
        }
        let s_back = pseudo_inertia_adjoint_inverse(&a);
        assert!((s_back - s).norm() <= 1e-14);
    }

    #[test]
    fn a_uniform_box_has_a_positive_definite_pseudo_inertia_and_a_thin_rod_a_singular_one() {
        // uniform box 0.2 x 0.4 x 0.6 m, 3 kg, centred at the origin
        let (m, a, b, c) = (3.0, 0.2f64, 0.4f64, 0.6f64);
        let ixx = m * (b * b + c * c) / 12.0;
        let iyy = m * (a * a + c * c) / 12.0;
        let izz = m * (a * a + b * b) / 12.0;
        let p = [m, 0.0, 0.0, 0.0, ixx, 0.0, iyy, 0.0, 0.0, izz];
        let j = pseudo_inertia(&p);
        assert!((j[(0, 0)] - m * a * a / 12.0).abs() < 1e-15);
        assert!(j.cholesky().is_some());
        // a thin rod along x: Ixx = 0, Iyy = Izz: Sigma_yy = Sigma_zz = 0
        let rod = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.1];
        let e = pseudo_inertia(&rod).symmetric_eigen().eigenvalues;
        assert!(e.min().abs() < 1e-15);
    }
}
