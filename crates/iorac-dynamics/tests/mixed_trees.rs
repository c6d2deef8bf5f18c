//! Property tests on random trees (URDF in) with revolute, continuous, prismatic and fixed
//! joints, rigid bodies, point masses and massless frames: the oracles of the chain tests
//! (M from unit accelerations, Christoffel C from unit-velocity inverse dynamics, Mdot - 2C
//! skew, Y pi = tau, frame kinematics against finite differences), and the model with its
//! fixed links merged equals the unmerged one, per-link regressor columns included.

mod common;

use common::{
    christoffel_by_unit_velocities, max_abs, skew_and_bias_defects, tree_and_state, tree_dofs,
    tree_urdf, unit_acceleration_defect,
};
use iorac_dynamics::*;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

const FACTORISATIONS: [Factorisation; 2] =
    [Factorisation::Christoffel, Factorisation::BodyJacobian];

/// The merged (default) and the unmerged model of a URDF document.
fn models(urdf: &str) -> (Model, Model) {
    let merged = model_from_urdf_str(urdf, "<tree>").unwrap();
    let options = UrdfOptions {
        merge_fixed_links: false,
        ..UrdfOptions::default()
    };
    let unmerged = load_urdf_str(urdf, "<tree>", &options).unwrap().model;
    (merged, unmerged)
}

fn first(x: &[f64], n: usize) -> Vec<f64> {
    x[..n].to_vec()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, .. ProptestConfig::default() })]

    /// M is symmetric positive definite and column j equals ID(q, 0, 0, e_j) - g(q); merged
    /// and unmerged models agree on M, C (both factorisations), g and tau.
    #[test]
    fn merged_and_unmerged_trees_agree((links, q, qd, v, a) in tree_and_state()) {
        let urdf = tree_urdf(&links);
        let (merged, unmerged) = models(&urdf);
        let n = tree_dofs(&links);
        prop_assert_eq!(merged.nq(), n);
        prop_assert_eq!(merged.coordinate_names(), unmerged.coordinate_names());
        let fixed = links.iter().filter(|l| l.joint == common::TreeJoint::Fixed).count();
        prop_assert_eq!(merged.nbodies(), n);
        prop_assert_eq!(merged.merged_links().len(), fixed);
        let (q, qd, v, a) = (first(&q, n), first(&qd, n), first(&v, n), first(&a, n));
        let mut dm = Data::new(&merged);
        let mut du = Data::new(&unmerged);
        let m = inertia_matrix(&merged, &mut dm, &q).unwrap().clone();
        let mu = inertia_matrix(&unmerged, &mut du, &q).unwrap().clone();
        let scale = 1.0 + max_abs(&m);
        prop_assert!(max_abs(&(&m - &mu)) <= 1e-12 * scale, "M: {}", max_abs(&(&m - &mu)));
        prop_assert!(max_abs(&(&m - m.transpose())) <= 1e-13 * scale);
        let eig = m.clone().symmetric_eigen().eigenvalues;
        prop_assert!(eig.min() > 0.0, "eigenvalues {eig}\n{urdf}");
        let g = generalized_gravity(&merged, &mut dm, &q).unwrap().clone();
        let gu = generalized_gravity(&unmerged, &mut du, &q).unwrap().clone();
        prop_assert!((&g - &gu).amax() <= 1e-12 * (1.0 + g.amax()));
        prop_assert!(unit_acceleration_defect(&merged, &mut dm, &q, &m) <= 1e-12 * scale);
        // The Christoffel C is unique, so merging cannot change it; the body-Jacobian C is
        // taken about the body frame origins, which merging moves: only C qdot (and tau at
        // v = qdot) must agree for it.
        let qdv = DVector::from_column_slice(&qd);
        for f in FACTORISATIONS {
            let c = coriolis_matrix(&merged, &mut dm, &q, &qd, f).unwrap().clone();
            let cu = coriolis_matrix(&unmerged, &mut du, &q, &qd, f).unwrap().clone();
            let cs = 1.0 + max_abs(&c);
            let (a_, b_) = if f == Factorisation::Christoffel {
                (c.clone(), cu.clone())
            } else {
                (DMatrix::from_column_slice(n, 1, (&c * &qdv).as_slice()),
                 DMatrix::from_column_slice(n, 1, (&cu * &qdv).as_slice()))
            };
            prop_assert!(max_abs(&(&a_ - &b_)) <= 1e-12 * cs, "{f:?} C: {}", max_abs(&(&a_ - &b_)));
            let vf = if f == Factorisation::Christoffel { v.clone() } else { qd.clone() };
            let t = inverse_dynamics(&merged, &mut dm, &q, &qd, &vf, &a, f).unwrap().clone();
            let tu = inverse_dynamics(&unmerged, &mut du, &q, &qd, &vf, &a, f).unwrap().clone();
            prop_assert!((&t - &tu).amax() <= 1e-12 * (1.0 + t.amax()), "{f:?} tau");
        }
    }

    /// Forward dynamics (articulated-body algorithm, world coordinates) solves
    /// `M qddot = tau - C qdot - g - D qdot` with M by CRBA and the bias by inverse dynamics,
    /// on the merged and on the unmerged tree (fixed bodies, massless frames).
    #[test]
    fn forward_dynamics_inverts_the_inertia_matrix((links, q, qd, v, _a) in tree_and_state()) {
        let (merged, unmerged) = models(&tree_urdf(&links));
        let n = merged.nq();
        let (q, qd, tau) = (first(&q, n), first(&qd, n), first(&v, n));
        for model in [&merged, &unmerged] {
            let mut data = Data::new(model);
            let m = inertia_matrix(model, &mut data, &q).unwrap().clone();
            let bias = bias_force(model, &mut data, &q, &qd).unwrap().clone();
            let mut damping = DVector::zeros(n);
            damping_force(model, &qd, &mut damping).unwrap();
            let qdd = forward_dynamics(model, &mut data, &q, &qd, &tau).unwrap().clone();
            let residual = &m * &qdd + &bias + &damping - DVector::from_column_slice(&tau);
            let scale = 1.0 + bias.amax() + DVector::from_column_slice(&tau).amax();
            prop_assert!(residual.amax() <= 1e-10 * scale, "residual {}", residual.amax());
        }
    }

    /// Mdot - 2C is skew for both factorisations (central differences along qdot, step 1e-6,
    /// tolerance 1e-7 |M|, as for chains), C qdot = bias - g; the Christoffel C equals the
    /// matrix of Christoffel symbols recovered from unit-velocity inverse dynamics.
    #[test]
    fn coriolis_is_skew_and_christoffel_consistent((links, q, qd, _v, _a) in tree_and_state()) {
        let (model, _) = models(&tree_urdf(&links));
        let n = model.nq();
        let (q, qd) = (first(&q, n), first(&qd, n));
        let mut data = Data::new(&model);
        for f in FACTORISATIONS {
            let (skew, bias, scale) = skew_and_bias_defects(&model, &mut data, &q, &qd, f);
            prop_assert!(skew <= 1e-7 * scale, "{f:?}: |N + N^T| = {skew}");
            prop_assert!(bias <= 1e-12 * scale, "{f:?}: C qdot vs bias - g: {bias}");
        }
        let built = christoffel_by_unit_velocities(&model, &mut data, &q, &qd);
        let c = coriolis_matrix(&model, &mut data, &q, &qd, Factorisation::Christoffel).unwrap().clone();
        let cs = 1.0 + max_abs(&c);
        prop_assert!(max_abs(&(&c - &built)) <= 1e-11 * cs, "diff {}", max_abs(&(&c - &built)));
    }

    /// Y(q, qdot, v, a) pi = Slotine-Li tau for both factorisations; the per-link regressor
    /// of the merged model equals the regressor of the unmerged one column by column (matched
    /// by parameter name; for the body-Jacobian factorisation at v = qdot, where it does not
    /// depend on the body frames), and gives the same tau with the per-link parameters.
    #[test]
    fn regressor_and_per_link_columns((links, q, qd, v, a) in tree_and_state()) {
        let (merged, unmerged) = models(&tree_urdf(&links));
        let n = merged.nq();
        let (q, qd, v, a) = (first(&q, n), first(&qd, n), first(&v, n), first(&a, n));
        let mut dm = Data::new(&merged);
        let mut du = Data::new(&unmerged);
        let pi = DVector::from_vec(merged.parameters());
        let names = merged.link_parameter_names();
        let unmerged_names = unmerged.parameter_names();
        let mut per_link = DMatrix::zeros(n, names.len());
        for f in FACTORISATIONS {
            let v = if f == Factorisation::Christoffel { v.clone() } else { qd.clone() };
            let tau = inverse_dynamics(&merged, &mut dm, &q, &qd, &v, &a, f).unwrap().clone();
            let y = regressor(&merged, &mut dm, &q, &qd, &v, &a, f).unwrap().clone();
            let scale = 1.0 + tau.amax();
            prop_assert!((&y * &pi - &tau).amax() <= 1e-12 * scale, "{f:?}");
            let g = generalized_gravity(&merged, &mut dm, &q).unwrap().clone();
            prop_assert!((dm.regressor_gravity() * &pi - &g).amax() <= 1e-12 * scale);
            link_regressor(&merged, &dm, &mut per_link).unwrap();
            let yu = regressor(&unmerged, &mut du, &q, &qd, &v, &a, f).unwrap().clone();
            let ys = 1.0 + yu.amax();
            for (k, name) in names.iter().enumerate() {
                let ku = unmerged_names.iter().position(|x| x == name).unwrap();
                for r in 0..n {
                    prop_assert!((per_link[(r, k)] - yu[(r, ku)]).abs() <= 1e-12 * ys,
                        "{f:?} column {name} row {r}: {} vs {}", per_link[(r, k)], yu[(r, ku)]);
                }
            }
            let pl = DVector::from_vec(merged.link_parameters());
            prop_assert!((&per_link * pl - &tau).amax() <= 1e-12 * scale);
        }
    }

    /// Every link frame (merged massless and massive links included): the Jacobian gives the
    /// frame velocity, and Jdot qdot is the derivative of J qdot along qdot (central
    /// differences, step 1e-6, tolerance 1e-6 relative as for chains).
    #[test]
    fn frame_kinematics_match_finite_differences((links, q, qd, _v, _a) in tree_and_state()) {
        let (model, _) = models(&tree_urdf(&links));
        let n = model.nq();
        let (q, qd) = (first(&q, n), first(&qd, n));
        let mut data = Data::new(&model);
        let h = 1e-6;
        let qp: Vec<f64> = (0..n).map(|i| q[i] + h * qd[i]).collect();
        let qm: Vec<f64> = (0..n).map(|i| q[i] - h * qd[i]).collect();
        for frame in 0..model.frames().len() {
            let j = frame_jacobian(&model, &mut data, &q, frame).unwrap().clone();
            let (lin, ang) = frame_velocity(&model, &mut data, &q, &qd, frame).unwrap();
            let jv = &j * DVector::from_column_slice(&qd);
            for k in 0..3 {
                prop_assert!((jv[k] - lin[k]).abs() < 1e-12 * (1.0 + lin.amax()));
                prop_assert!((jv[k + 3] - ang[k]).abs() < 1e-12 * (1.0 + ang.amax()));
            }
            // finite differences of the frame position along qdot give J qdot too
            forward_kinematics(&model, &mut data, &qp).unwrap();
            let pp = frame_pose(&model, &data, frame).unwrap().translation;
            forward_kinematics(&model, &mut data, &qm).unwrap();
            let pm = frame_pose(&model, &data, frame).unwrap().translation;
            let fd = (pp - pm) / (2.0 * h);
            prop_assert!((fd - lin).amax() < 1e-6 * (1.0 + lin.amax()), "{fd} vs {lin}");
            let (lp, ap) = frame_velocity(&model, &mut data, &qp, &qd, frame).unwrap();
            let (lm, am) = frame_velocity(&model, &mut data, &qm, &qd, frame).unwrap();
            let (al, aa) = frame_jdot_qdot(&model, &mut data, &q, &qd, frame).unwrap();
            prop_assert!(((lp - lm) / (2.0 * h) - al).amax() < 1e-6 * (1.0 + al.amax()));
            prop_assert!(((ap - am) / (2.0 * h) - aa).amax() < 1e-6 * (1.0 + aa.amax()));
        }
    }
}
