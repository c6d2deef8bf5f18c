//! Zero heap allocations in the constraint and reduction algorithms once the workspaces
//! (`Data`, `ConstraintData`, `ReducedData`) exist: residual, J, Jdot, velocity products,
//! constrained forward dynamics, T, Tdot, the reduced model, regressor and inverse dynamics,
//! the reduced input Jacobian and Newton's method. Counting global allocator.

mod tawe_common;

use iorac_dynamics::*;
use nalgebra::DMatrix;
use tawe_common::*;

#[global_allocator]
static ALLOCATOR: iorac_testkit::CountingAllocator = iorac_testkit::CountingAllocator;

fn allocations_during(f: impl FnOnce()) -> usize {
    iorac_testkit::count_allocations(f).0
}

#[test]
fn constraint_and_reduction_algorithms_do_not_allocate() {
    let cm = plant();
    let model = &cm.model;
    let set = &cm.constraints;
    let reduction = cm.reduction().unwrap();
    let mut rd = ReducedData::new(model, &reduction);
    let (q, qd) = consistent(model, &reduction, &mut rd, [0.2, -0.5], [0.7, 1.9]).unwrap();
    let mut data = Data::new(model);
    let mut cdata = ConstraintData::new(model, set);
    let tau = vec![0.01; model.nq()];
    let settings = ConstrainedDynamicsSettings::default();
    let input = DMatrix::from_element(model.nq(), 8, 0.5);
    let mut reduced_input = DMatrix::zeros(2, 8);
    let (v_r, a_r) = ([0.3, -0.2], [1.0, 2.0]);
    let f = Factorisation::Christoffel;
    let mut q_newton = q.clone();
    let mut sink = 0.0;
    let mut run = |sink: &mut f64| {
        *sink += set.residual(model, &mut data, &mut cdata, &q).unwrap()[0];
        *sink += set.residual_norm(model, &mut data, &mut cdata, &q).unwrap();
        *sink += set.jacobian(model, &mut data, &mut cdata, &q).unwrap()[(0, 0)];
        *sink += set
            .jacobian_derivative(model, &mut data, &mut cdata, &q, &qd)
            .unwrap()[(6, 0)];
        for kind in [VelocityProduct::Exact, VelocityProduct::Reference] {
            *sink += set
                .velocity_product(model, &mut data, &mut cdata, &q, &qd, kind)
                .unwrap()[3];
        }
        *sink += constrained_forward_dynamics(
            model, set, &mut data, &mut cdata, &q, &qd, &tau, &settings,
        )
        .unwrap()[0];
        *sink += tangent_basis(model, &reduction, &mut rd, &q).unwrap()[(1, 0)];
        *sink += tangent_basis_derivative(model, &reduction, &mut rd, &q, &qd).unwrap()[(1, 0)];
        let red = reduced_dynamics(model, &reduction, &mut rd, &q, &qd, f).unwrap();
        *sink += red.mass()[(0, 0)] + red.coriolis_qdot()[1] + red.h()[0];
        reduced_input_jacobian(&rd, &input, &mut reduced_input).unwrap();
        *sink += reduced_input[(0, 0)];
        *sink +=
            reduced_regressor(model, &reduction, &mut rd, &q, &qd, &v_r, &a_r, f).unwrap()[(0, 40)];
        *sink += reduced_inverse_dynamics(model, &reduction, &mut rd, &q, &qd, &v_r, &a_r, f)
            .unwrap()[1];
        q_newton[1] += 1e-3;
        q_newton[5] -= 1e-3;
        let report = solve_dependent_coordinates(
            model,
            &reduction,
            &mut rd,
            &mut q_newton,
            &NewtonSettings::default(),
        )
        .unwrap();
        *sink += report.residual + report.iterations as f64;
        *sink += frame_quaternion(model, &q, 3).unwrap()[0];
    };
    run(&mut sink); // warm-up
    let n = allocations_during(|| run(&mut sink));
    assert!(sink.is_finite());
    assert_eq!(
        n, 0,
        "{n} allocations in the constraint and reduction algorithms"
    );
}
