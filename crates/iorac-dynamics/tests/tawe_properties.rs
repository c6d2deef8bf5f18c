//! Property tests of the reduced TAWE model (paper Eq. 23) on random consistent states
//! (q_r in [-0.4, 0.4] x [-0.8, 0.8] rad, qdot_r in [-1.5, 1.5] x [-3, 3] rad/s, the range of
//! the reference fixture; dependent coordinates by Newton):
//!
//! * `M_r` symmetric positive definite;
//! * `Mdot_r - 2 C_r` skew, `Mdot_r` by central differences along the consistent trajectory
//!   `q_r(t) = q_r + t qdot_r` (dependent coordinates re-solved at `t = +-h`);
//! * paper Eq. (16) on the reduced model: `T^T (Y pi)` of the hand body equals
//!   `T^T (M T a_r + (C T + M Tdot) v_r + g)` of the hand alone, and the full reduced
//!   regressor times all parameters equals `M_r a_r + C_r v_r + T^T g`.

mod tawe_common;

use iorac_dynamics::*;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use tawe_common::*;

/// Step of the central differences of `M_r` (s).
const H: f64 = 1e-5;
/// `|sym(Mdot_r - 2 C_r)| / |Mdot_r|`: the differencing error is ~h^2 |M_r'''| plus
/// ~eps |M_r| / h (Newton solves to 1e-14), about 1e-9 of |Mdot_r| here.
const SKEW_TOLERANCE: f64 = 1e-7;
/// Eq. (16): two evaluations of the same polynomial, round-off only.
const EQ16_TOLERANCE: f64 = 1e-12;

struct Setup {
    cm: iorac_dynamics::model_file::ConstrainedModel,
    reduction: Reduction,
    rd: ReducedData,
}

fn setup() -> Setup {
    let cm = plant();
    let reduction = cm.reduction().expect("reduction");
    let rd = ReducedData::new(&cm.model, &reduction);
    Setup { cm, reduction, rd }
}

fn reduced_mass(s: &mut Setup, q_r: [f64; 2], qd_r: [f64; 2]) -> DMatrix<f64> {
    let (q, qd) = consistent(&s.cm.model, &s.reduction, &mut s.rd, q_r, qd_r).unwrap();
    reduced_dynamics(
        &s.cm.model,
        &s.reduction,
        &mut s.rd,
        &q,
        &qd,
        Factorisation::Christoffel,
    )
    .unwrap()
    .mass()
    .clone()
}

fn state() -> impl Strategy<Value = ([f64; 2], [f64; 2])> {
    ([-0.4..0.4f64, -0.8..0.8f64], [-1.5..1.5f64, -3.0..3.0f64])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn reduced_inertia_is_symmetric_positive_definite((q_r, qd_r) in state()) {
        let mut s = setup();
        let m = reduced_mass(&mut s, q_r, qd_r);
        let asym = (&m - m.transpose()).amax() / m.amax();
        prop_assert!(asym < 1e-14, "asymmetry {asym:e}");
        let eig = nalgebra::SymmetricEigen::new(m.clone()).eigenvalues;
        prop_assert!(eig.min() > 0.0, "eigenvalues {eig}");
    }

    #[test]
    fn reduced_mdot_minus_two_c_is_skew((q_r, qd_r) in state()) {
        let mut s = setup();
        let shift = |t: f64| [q_r[0] + t * qd_r[0], q_r[1] + t * qd_r[1]];
        let mdot = (reduced_mass(&mut s, shift(H), qd_r) - reduced_mass(&mut s, shift(-H), qd_r))
            / (2.0 * H);
        let (q, qd) = consistent(&s.cm.model, &s.reduction, &mut s.rd, q_r, qd_r).unwrap();
        for f in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
            let red = reduced_dynamics(&s.cm.model, &s.reduction, &mut s.rd, &q, &qd, f).unwrap();
            let n = &mdot - red.coriolis() * 2.0;
            let sym = (&n + n.transpose()).amax() / 2.0;
            let rel = sym / mdot.amax();
            prop_assert!(rel < SKEW_TOLERANCE, "{f:?}: symmetric part {rel:e} of |Mdot_r|");
            // The same C_r reproduces C_r qdot_r of any factorisation.
            let cqd = red.coriolis_qdot().clone();
            let r2 = reduced_dynamics(&s.cm.model, &s.reduction, &mut s.rd, &q, &qd,
                Factorisation::Christoffel).unwrap();
            let e = (&cqd - r2.coriolis_qdot()).amax() / cqd.amax().max(1e-300);
            prop_assert!(e < 1e-12, "C_r qdot_r depends on the factorisation: {e:e}");
        }
    }

    #[test]
    fn reduced_regressor_satisfies_eq16(
        (q_r, qd_r) in state(),
        v_r in [-2.0..2.0f64, -2.0..2.0f64],
        a_r in [-5.0..5.0f64, -5.0..5.0f64],
    ) {
        let mut s = setup();
        let model = s.cm.model.clone();
        let (q, qd) = consistent(&model, &s.reduction, &mut s.rd, q_r, qd_r).unwrap();
        let f = Factorisation::Christoffel;
        let y = reduced_regressor(&model, &s.reduction, &mut s.rd, &q, &qd, &v_r, &a_r, f)
            .unwrap()
            .clone();
        // Hand body alone: Y_r columns of the hand times its parameters.
        let hand = model.body_index("hand").unwrap();
        let pi_hand = DVector::from_column_slice(&model.bodies()[hand].inertia.parameters());
        let lhs = y.columns(10 * hand, 10) * &pi_hand;
        let t = s.rd.tangent_basis().clone();
        let tdot = s.rd.tangent_basis_derivative().clone();
        let include: Vec<bool> = (0..model.nbodies()).map(|b| b == hand).collect();
        let mut data = Data::new(&model);
        let m = inertia_matrix_subset(&model, &mut data, &q, Some(&include)).unwrap().clone();
        let c = coriolis_matrix_subset(&model, &mut data, &q, &qd, f, Some(&include)).unwrap().clone();
        let g = generalized_gravity_subset(&model, &mut data, &q, Some(&include)).unwrap().clone();
        let (vr, ar) = (DVector::from_column_slice(&v_r), DVector::from_column_slice(&a_r));
        let rhs = t.transpose() * (&m * &t * &ar + (&c * &t + &m * &tdot) * &vr + &g);
        let e = (&lhs - &rhs).amax() / rhs.amax();
        prop_assert!(e < EQ16_TOLERANCE, "hand: T^T(Y pi) vs reduced model: {e:e}");
        prop_assert!(rhs.amax() > 1e-3, "hand term is not trivially small: {rhs}");

        // All bodies: Y_r pi = M_r a_r + C_r v_r + T^T g = reduced inverse dynamics.
        let pi = DVector::from_vec(model.parameters());
        let all = &y * &pi;
        let red = reduced_dynamics(&model, &s.reduction, &mut s.rd, &q, &qd, f).unwrap();
        let g_all = generalized_gravity(&model, &mut data, &q).unwrap().clone();
        let expect = red.mass() * &ar + red.coriolis() * &vr + t.transpose() * g_all;
        let e = (&all - &expect).amax() / expect.amax();
        prop_assert!(e < EQ16_TOLERANCE, "all bodies: {e:e}");
        let tau = reduced_inverse_dynamics(&model, &s.reduction, &mut s.rd, &q, &qd, &v_r, &a_r, f)
            .unwrap()
            .clone();
        let e = (&tau - &expect).amax() / expect.amax();
        prop_assert!(e < EQ16_TOLERANCE, "reduced inverse dynamics: {e:e}");
    }
}

/// The exact closure at q_r = 0 (docs/models/tawe.md#closure-at-zero): rho = (0, 2.4e-5, -4.7e-5, -2.6e-5,
/// 4.4e-5, -3.9e-5, 3e-6) rad (given to the digits shown).
#[test]
fn closure_at_zero_matches_the_spec() {
    let mut s = setup();
    let model = &s.cm.model;
    let (q, _) = consistent(model, &s.reduction, &mut s.rd, [0.0, 0.0], [0.0, 0.0]).unwrap();
    let rho: Vec<f64> = s.reduction.dependent().iter().map(|&c| q[c]).collect();
    let spec = [0.0, 2.4e-5, -4.7e-5, -2.6e-5, 4.4e-5, -3.9e-5, 3e-6];
    for (k, (a, b)) in rho.iter().zip(spec).enumerate() {
        assert!((a - b).abs() <= 0.5e-6, "rho[{k}] = {a:e}, spec {b:e}");
    }
    // The residual at q = 0 (docs/models/tawe.md#closure-at-zero).
    let mut data = Data::new(model);
    let mut cdata = ConstraintData::new(model, &s.cm.constraints);
    let r =
        s.cm.constraints
            .residual(model, &mut data, &mut cdata, &[0.0; 9])
            .unwrap();
    // Four significant digits: half a unit of the last digit shown.
    let spec_r: [f64; 7] = [
        -3.544e-6, -2.907e-6, -7.656e-6, -1.974e-5, -1.195e-5, 1.904e-5, 0.0,
    ];
    for (k, (a, b)) in r.iter().zip(spec_r).enumerate() {
        let tol = if b == 0.0 {
            1e-16
        } else {
            0.5e-3 * 10f64.powf(b.abs().log10().floor())
        };
        assert!((a - b).abs() <= tol, "r[{k}] = {a:e}, spec {b:e}");
    }
}

#[test]
fn tangent_basis_rate_reuses_the_basis_only_at_the_same_configuration() {
    let mut s = setup();
    let (q, qd) = consistent(
        &s.cm.model,
        &s.reduction,
        &mut s.rd,
        [0.2, -0.3],
        [0.7, -1.1],
    )
    .unwrap();
    let (q2, qd2) = consistent(
        &s.cm.model,
        &s.reduction,
        &mut s.rd,
        [-0.1, 0.5],
        [-0.4, 2.0],
    )
    .unwrap();
    let mut fresh = ReducedData::new(&s.cm.model, &s.reduction);
    let expected = tangent_basis_derivative(&s.cm.model, &s.reduction, &mut fresh, &q, &qd)
        .unwrap()
        .clone();
    let expected2 = tangent_basis_derivative(&s.cm.model, &s.reduction, &mut fresh, &q2, &qd2)
        .unwrap()
        .clone();
    assert_ne!(expected, expected2);
    // After T at q: the stored factors give the same Tdot, bit for bit.
    tangent_basis(&s.cm.model, &s.reduction, &mut s.rd, &q).unwrap();
    let rate = tangent_basis_rate(&s.cm.model, &s.reduction, &mut s.rd, &q, &qd).unwrap();
    assert_eq!(rate, &expected);
    // T held at q, Tdot asked at q2: T is evaluated again at q2 first.
    tangent_basis(&s.cm.model, &s.reduction, &mut s.rd, &q).unwrap();
    let rate = tangent_basis_rate(&s.cm.model, &s.reduction, &mut s.rd, &q2, &qd2).unwrap();
    assert_eq!(rate, &expected2);
    // A Newton solve overwrites the factors: they are not reused afterwards.
    tangent_basis(&s.cm.model, &s.reduction, &mut s.rd, &q).unwrap();
    let mut moved = q2.clone();
    solve_dependent_coordinates(
        &s.cm.model,
        &s.reduction,
        &mut s.rd,
        &mut moved,
        &NewtonSettings::default(),
    )
    .unwrap();
    let rate = tangent_basis_rate(&s.cm.model, &s.reduction, &mut s.rd, &q, &qd).unwrap();
    assert_eq!(rate, &expected);
}

/// The one-pass evaluation of the constraints (residual, Jacobian, its derivative and the
/// velocity product of either kind) gives the numbers of the separate calls, bit for bit,
/// at consistent and at non-consistent states, from a fresh and from a used workspace.
#[test]
fn one_pass_constraint_evaluation_equals_the_separate_calls() {
    let mut s = setup();
    let (q0, qd0) = consistent(
        &s.cm.model,
        &s.reduction,
        &mut s.rd,
        [0.3, -0.6],
        [1.1, -2.4],
    )
    .unwrap();
    let model = &s.cm.model;
    let set = &s.cm.constraints;
    let off: Vec<f64> = q0
        .iter()
        .enumerate()
        .map(|(k, q)| q + 0.01 * k as f64)
        .collect();
    let mut used = Data::new(model);
    for (q, qd) in [(&q0, &qd0), (&off, &qd0)] {
        for kind in [VelocityProduct::Exact, VelocityProduct::Reference] {
            let mut data = Data::new(model);
            let mut separate = ConstraintData::new(model, set);
            set.residual(model, &mut data, &mut separate, q).unwrap();
            set.jacobian(model, &mut data, &mut separate, q).unwrap();
            let kappa = set
                .velocity_product(model, &mut data, &mut separate, q, qd, kind)
                .unwrap()
                .clone();
            for data in [&mut Data::new(model), &mut used] {
                let mut one = ConstraintData::new(model, set);
                let k = set
                    .evaluate(model, data, &mut one, q, qd, kind)
                    .unwrap()
                    .clone();
                assert_eq!(k, kappa, "{kind:?}");
                assert_eq!(one.residual(), separate.residual());
                assert_eq!(one.jacobian(), separate.jacobian());
                assert_eq!(one.jacobian_derivative(), separate.jacobian_derivative());
                assert_eq!(one.velocity_product(), separate.velocity_product());
            }
        }
    }
}
