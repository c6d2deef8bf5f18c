//! Property tests of the dynamics core on random chains of 1-7 revolute joints
//! (issue acceptance item 1).

mod common;

use common::{
    build_chain, chain_and_state, christoffel_by_unit_velocities, max_abs, skew_and_bias_defects,
    unit_acceleration_defect,
};
use iorac_dynamics::*;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

const FACTORISATIONS: [Factorisation; 2] =
    [Factorisation::Christoffel, Factorisation::BodyJacobian];

fn mat(m: &DMatrix<f64>) -> DMatrix<f64> {
    m.clone()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, .. ProptestConfig::default() })]

    /// M symmetric positive definite; column j of M equals ID(q, 0, 0, e_j) - g(q).
    #[test]
    fn inertia_matrix_is_spd_and_matches_unit_accelerations((links, q, _qd, _v, _a) in chain_and_state()) {
        let model = build_chain(&links);
        let mut data = Data::new(&model);
        let m = mat(inertia_matrix(&model, &mut data, &q).unwrap());
        let scale = 1.0 + max_abs(&m);
        prop_assert!(max_abs(&(&m - m.transpose())) <= 1e-13 * scale);
        let eig = m.clone().symmetric_eigen().eigenvalues;
        prop_assert!(eig.min() > 0.0, "eigenvalues {eig}");
        prop_assert!(unit_acceleration_defect(&model, &mut data, &q, &m) <= 1e-12 * scale);
    }

    /// Mdot - 2C is skew for both factorisations (Mdot by central differences along qdot,
    /// step 1e-6: truncation error ~1e-12 |M'''|, round-off ~1e-10 |M|; tolerance 1e-7 |M|),
    /// and C qdot = bias - g for both.
    #[test]
    fn coriolis_is_skew_consistent((links, q, qd, _v, _a) in chain_and_state()) {
        let model = build_chain(&links);
        let mut data = Data::new(&model);
        for f in FACTORISATIONS {
            let (skew, bias, scale) = skew_and_bias_defects(&model, &mut data, &q, &qd, f);
            prop_assert!(skew <= 1e-7 * scale, "{f:?}: |N + N^T| = {skew}");
            prop_assert!(bias <= 1e-12 * scale, "{f:?}: C qdot vs bias - g: {bias}");
        }
    }

    /// The Christoffel C equals the matrix built from Christoffel symbols recovered by
    /// unit-velocity inverse-dynamics calls: Gamma_ijk from c(e_j + e_k) - c(e_j) - c(e_k).
    #[test]
    fn christoffel_matches_unit_velocity_calls((links, q, qd, _v, _a) in chain_and_state()) {
        let model = build_chain(&links);
        let mut data = Data::new(&model);
        let c_built = christoffel_by_unit_velocities(&model, &mut data, &q, &qd);
        let c = mat(coriolis_matrix(&model, &mut data, &q, &qd, Factorisation::Christoffel).unwrap());
        let scale = 1.0 + max_abs(&c);
        prop_assert!(max_abs(&(&c - &c_built)) <= 1e-11 * scale, "diff {}", max_abs(&(&c - &c_built)));
    }

    /// Y(q, qdot, v, a) pi equals the Slotine-Li inverse dynamics for random v, a, for both
    /// factorisations; the inertial and gravity parts add up.
    #[test]
    fn regressor_times_parameters_is_inverse_dynamics((links, q, qd, v, a) in chain_and_state()) {
        let model = build_chain(&links);
        let mut data = Data::new(&model);
        let pi = DVector::from_vec(model.parameters());
        for f in FACTORISATIONS {
            let tau = inverse_dynamics(&model, &mut data, &q, &qd, &v, &a, f).unwrap().clone();
            let y = regressor(&model, &mut data, &q, &qd, &v, &a, f).unwrap().clone();
            let yp = &y * &pi;
            let scale = 1.0 + tau.amax();
            prop_assert!((&yp - &tau).amax() <= 1e-12 * scale, "{f:?}: {}", (&yp - &tau).amax());
            // one shared recursion gives the same regressor and the same torque (to rounding:
            // `inverse_dynamics` enters gravity as the base's acceleration, the shared
            // recursion as weight wrenches, which the regressor's gravity columns need)
            inverse_dynamics_and_regressor(&model, &mut data, &q, &qd, &v, &a, f, None).unwrap();
            prop_assert!(data.regressor() == &y);
            prop_assert!((data.tau() - &tau).amax() <= 1e-14 * scale, "{}", (data.tau() - &tau).amax());
            let g = generalized_gravity(&model, &mut data, &q).unwrap().clone();
            let yg = data.regressor_gravity() * &pi;
            prop_assert!((&yg - &g).amax() <= 1e-12 * scale);
            // C v = M a + C v - M a
            let m = mat(inertia_matrix(&model, &mut data, &q).unwrap());
            let c = mat(coriolis_matrix(&model, &mut data, &q, &qd, f).unwrap());
            let direct = &m * DVector::from_column_slice(&a) + &c * DVector::from_column_slice(&v) + &g;
            prop_assert!((&direct - &tau).amax() <= 1e-11 * scale, "{f:?} matrix form");
        }
    }

    /// Known part + unknown part: the subset algorithms add up to the full ones.
    #[test]
    fn subsets_add_up((links, q, qd, v, a) in chain_and_state()) {
        let model = build_chain(&links);
        let nb = model.nbodies();
        let mut data = Data::new(&model);
        let known: Vec<bool> = (0..nb).map(|i| i % 2 == 0).collect();
        let unknown: Vec<bool> = known.iter().map(|x| !x).collect();
        let f = Factorisation::Christoffel;
        let full = inverse_dynamics(&model, &mut data, &q, &qd, &v, &a, f).unwrap().clone();
        let k = inverse_dynamics_subset(&model, &mut data, &q, &qd, &v, &a, f, Some(&known)).unwrap().clone();
        let u = inverse_dynamics_subset(&model, &mut data, &q, &qd, &v, &a, f, Some(&unknown)).unwrap().clone();
        prop_assert!((&k + &u - &full).amax() <= 1e-12 * (1.0 + full.amax()));
        // Regressor of a subset: the selected columns, zeros elsewhere (also after a full call).
        let y = mat(regressor(&model, &mut data, &q, &qd, &v, &a, f).unwrap());
        let yu = mat(regressor_subset(&model, &mut data, &q, &qd, &v, &a, f, Some(&unknown)).unwrap());
        for (b, &is_unknown) in unknown.iter().enumerate() {
            for col in model.body_parameter_columns(b) {
                for r in 0..model.nq() {
                    let expected = if is_unknown { y[(r, col)] } else { 0.0 };
                    prop_assert!(yu[(r, col)] == expected);
                }
            }
        }
        let m = mat(inertia_matrix(&model, &mut data, &q).unwrap());
        let mk = mat(inertia_matrix_subset(&model, &mut data, &q, Some(&known)).unwrap());
        let mu = mat(inertia_matrix_subset(&model, &mut data, &q, Some(&unknown)).unwrap());
        prop_assert!(max_abs(&(&mk + &mu - &m)) <= 1e-12 * (1.0 + max_abs(&m)));
    }

    /// Regressor of chosen columns per body: the chosen columns bit for bit as the full
    /// regressor (inertial, gravity and sum), zeros elsewhere, also after a call that wrote
    /// other columns, and the same torque.
    #[test]
    fn chosen_columns_are_those_of_the_full_regressor(
        (links, q, qd, v, a) in chain_and_state(),
        masks in proptest::collection::vec(0u16..1024, 8),
        previous in proptest::collection::vec(0u16..1024, 8),
    ) {
        let model = build_chain(&links);
        let nb = model.nbodies();
        let set = |bits: u16| {
            let columns: Vec<usize> = (0..PARAMETERS_PER_BODY).filter(|k| bits >> k & 1 == 1).collect();
            ParameterColumns::from_columns(&columns)
        };
        let chosen: Vec<ParameterColumns> = (0..nb).map(|b| set(masks[b % masks.len()])).collect();
        let before: Vec<ParameterColumns> = (0..nb).map(|b| set(previous[b % previous.len()])).collect();
        let mut data = Data::new(&model);
        for f in FACTORISATIONS {
            inverse_dynamics_and_regressor(&model, &mut data, &q, &qd, &v, &a, f, None).unwrap();
            let (tau, y, yi, yg) = (
                data.tau().clone(),
                data.regressor().clone(),
                data.regressor_inertial().clone(),
                data.regressor_gravity().clone(),
            );
            inverse_dynamics_and_regressor_columns(&model, &mut data, &q, &qd, &v, &a, f, &before).unwrap();
            inverse_dynamics_and_regressor_columns(&model, &mut data, &q, &qd, &v, &a, f, &chosen).unwrap();
            prop_assert!(data.tau() == &tau);
            for (b, columns) in chosen.iter().enumerate() {
                for (k, col) in model.body_parameter_columns(b).enumerate() {
                    for r in 0..model.nq() {
                        let keep = |m: &DMatrix<f64>| if columns.contains(k) { m[(r, col)] } else { 0.0 };
                        prop_assert!(data.regressor()[(r, col)] == keep(&y), "{f:?} Y body {b} column {k}");
                        prop_assert!(data.regressor_inertial()[(r, col)] == keep(&yi), "{f:?} Y_I");
                        prop_assert!(data.regressor_gravity()[(r, col)] == keep(&yg), "{f:?} Y_g");
                    }
                }
            }
        }
        let short = vec![ParameterColumns::ALL; nb + 1];
        prop_assert!(inverse_dynamics_and_regressor_columns(&model, &mut data, &q, &qd, &v, &a, FACTORISATIONS[0], &short).is_err());
    }

    /// Frame Jacobian and Jdot qdot agree with finite differences of the frame motion.
    #[test]
    fn frame_kinematics_match_finite_differences((links, q, qd, _v, _a) in chain_and_state()) {
        let model = build_chain(&links);
        let n = model.nq();
        let mut data = Data::new(&model);
        let frame = model.frames().len() - 1;
        let j = frame_jacobian(&model, &mut data, &q, frame).unwrap().clone();
        let (lin, ang) = frame_velocity(&model, &mut data, &q, &qd, frame).unwrap();
        let jv = &j * DVector::from_column_slice(&qd);
        for k in 0..3 {
            prop_assert!((jv[k] - lin[k]).abs() < 1e-12 * (1.0 + lin.amax()));
            prop_assert!((jv[k + 3] - ang[k]).abs() < 1e-12 * (1.0 + ang.amax()));
        }
        // d/dt (J qdot) at constant qdot = Jdot qdot: central difference along qdot.
        let h = 1e-6;
        let qp: Vec<f64> = (0..n).map(|i| q[i] + h * qd[i]).collect();
        let qm: Vec<f64> = (0..n).map(|i| q[i] - h * qd[i]).collect();
        let (lp, ap) = frame_velocity(&model, &mut data, &qp, &qd, frame).unwrap();
        let (lm, am) = frame_velocity(&model, &mut data, &qm, &qd, frame).unwrap();
        let (al, aa) = frame_jdot_qdot(&model, &mut data, &q, &qd, frame).unwrap();
        let fl = (lp - lm) / (2.0 * h);
        let fa = (ap - am) / (2.0 * h);
        prop_assert!((fl - al).amax() < 1e-6 * (1.0 + al.amax()), "{fl} vs {al}");
        prop_assert!((fa - aa).amax() < 1e-6 * (1.0 + aa.amax()));
    }
}
