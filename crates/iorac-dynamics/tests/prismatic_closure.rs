//! Closed chains with prismatic joints (paper Eq. 23): constraint Jacobian and its rate
//! against finite differences, constrained forward dynamics, and the reduced model
//! (Mdot_r - 2 C_r skew, reduced regressor Y_r pi = reduced inverse dynamics) on a crank-arm
//! loop closed by a Cartesian slider.

mod common;

use common::{max_abs, prismatic_closed_chain};
use iorac_dynamics::*;
use nalgebra::DVector;
use proptest::prelude::*;

/// A consistent state from the independent coordinates (crank, arm) and their rates.
fn consistent(
    model: &Model,
    reduction: &Reduction,
    rd: &mut ReducedData,
    qr: [f64; 2],
    qdr: [f64; 2],
) -> (Vec<f64>, Vec<f64>) {
    let mut q = vec![qr[0], qr[1], 0.0, 0.0, 0.0];
    let mut qd = vec![0.0; 5];
    consistent_state(
        model,
        reduction,
        rd,
        &mut q,
        &qdr,
        &mut qd,
        &NewtonSettings::default(),
    )
    .unwrap();
    (q, qd)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn prismatic_closure_and_reduction(qr in [-1.5..1.5f64, -1.5..1.5f64],
                                       qdr in [-1.0..1.0f64, -1.0..1.0f64],
                                       vr in [-1.0..1.0f64, -1.0..1.0f64],
                                       ar in [-1.0..1.0f64, -1.0..1.0f64],
                                       tau in [-2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64, -2.0..2.0f64]) {
        let (model, reduction) = prismatic_closed_chain();
        let set = reduction.constraints().clone();
        let mut rd = ReducedData::new(&model, &reduction);
        let (q, qd) = consistent(&model, &reduction, &mut rd, qr, qdr);
        let mut data = Data::new(&model);
        let mut cdata = ConstraintData::new(&model, &set);
        prop_assert!(set.residual_norm(&model, &mut data, &mut cdata, &q).unwrap() <= 1e-14);
        // J against central differences of r; Jdot against differences of J along qdot.
        let j = set.jacobian(&model, &mut data, &mut cdata, &q).unwrap().clone();
        let h = 1e-6;
        for k in 0..5 {
            let mut qp = q.clone();
            let mut qm = q.clone();
            qp[k] += h;
            qm[k] -= h;
            let rp = set.residual(&model, &mut data, &mut cdata, &qp).unwrap().clone();
            let rm = set.residual(&model, &mut data, &mut cdata, &qm).unwrap().clone();
            let fd = (rp - rm) / (2.0 * h);
            for r in 0..3 {
                prop_assert!((fd[r] - j[(r, k)]).abs() < 1e-8, "J[{r},{k}]: {} vs {}", fd[r], j[(r, k)]);
            }
        }
        let qp: Vec<f64> = (0..5).map(|i| q[i] + h * qd[i]).collect();
        let qm: Vec<f64> = (0..5).map(|i| q[i] - h * qd[i]).collect();
        let jp = set.jacobian(&model, &mut data, &mut cdata, &qp).unwrap().clone();
        let jm = set.jacobian(&model, &mut data, &mut cdata, &qm).unwrap().clone();
        let jdot = set.jacobian_derivative(&model, &mut data, &mut cdata, &q, &qd).unwrap().clone();
        prop_assert!(max_abs(&((jp - jm) / (2.0 * h) - &jdot)) < 1e-7 * (1.0 + max_abs(&jdot)));
        // Constrained forward dynamics without stabilisation keeps J qddot + Jdot qdot = 0.
        let settings = ConstrainedDynamicsSettings { stabilisation: Stabilisation::none(), ..Default::default() };
        let qdd = constrained_forward_dynamics(&model, &set, &mut data, &mut cdata, &q, &qd, &tau, &settings).unwrap().clone();
        let rdd = &j * &qdd + &jdot * DVector::from_column_slice(&qd);
        prop_assert!(rdd.amax() < 1e-10 * (1.0 + qdd.amax()), "rddot {rdd}");
        // Reduced model: Mdot_r - 2 C_r skew along the manifold.
        let f = Factorisation::Christoffel;
        reduced_dynamics(&model, &reduction, &mut rd, &q, &qd, f).unwrap();
        let (mr, cr) = (rd.mass().clone(), rd.coriolis().clone());
        prop_assert!(mr.clone().symmetric_eigen().eigenvalues.min() > 0.0);
        let at = |s: f64, rd: &mut ReducedData| {
            let (q, qd) = consistent(&model, &reduction, rd, [qr[0] + s * qdr[0], qr[1] + s * qdr[1]], qdr);
            reduced_dynamics(&model, &reduction, rd, &q, &qd, f).unwrap();
            rd.mass().clone()
        };
        let hs = 1e-5;
        let mdot = (at(hs, &mut rd) - at(-hs, &mut rd)) / (2.0 * hs);
        let n = &mdot - &cr * 2.0;
        prop_assert!(max_abs(&(&n + n.transpose())) < 1e-7 * (1.0 + max_abs(&mr)), "|N + N^T| = {}", max_abs(&(&n + n.transpose())));
        // Reduced regressor times pi is the reduced inverse dynamics, = M_r a_r + C_r v_r + T^T g.
        for f in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
            let pi = DVector::from_vec(model.parameters());
            let y = reduced_regressor(&model, &reduction, &mut rd, &q, &qd, &vr, &ar, f).unwrap().clone();
            let t = reduced_inverse_dynamics(&model, &reduction, &mut rd, &q, &qd, &vr, &ar, f).unwrap().clone();
            prop_assert!((&y * &pi - &t).amax() < 1e-12 * (1.0 + t.amax()), "{f:?}");
            reduced_dynamics(&model, &reduction, &mut rd, &q, &qd, f).unwrap();
            let g = generalized_gravity(&model, &mut data, &q).unwrap().clone();
            let tt = rd.tangent_basis().clone();
            let direct = rd.mass() * DVector::from_column_slice(&ar) + rd.coriolis() * DVector::from_column_slice(&vr) + tt.transpose() * g;
            prop_assert!((&direct - &t).amax() < 1e-11 * (1.0 + t.amax()), "{f:?} matrix form");
        }
    }
}
