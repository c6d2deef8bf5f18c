//! Zero heap allocations in M, C, inverse dynamics, gravity, regressor and forward dynamics
//! once `Data` exists (issue acceptance item 4). Counting global allocator.

mod common;

use iorac_dynamics::*;
use nalgebra::{Matrix3, Vector3};

#[global_allocator]
static ALLOCATOR: iorac_testkit::CountingAllocator = iorac_testkit::CountingAllocator;

fn allocations_during(f: impl FnOnce()) -> usize {
    iorac_testkit::count_allocations(f).0
}

/// Calls every tree kernel once at the state `[q, qdot, v, a]` for factorisation `f`, with
/// body selection `include` and frame `frame` (no allocation expected).
fn call_kernels(
    model: &Model,
    data: &mut Data,
    [q, qd, v, a]: [&[f64]; 4],
    f: Factorisation,
    include: &[bool],
    frame: usize,
    out: &mut nalgebra::DVector<f64>,
) {
    inertia_matrix(model, data, q).unwrap();
    inertia_matrix_subset(model, data, q, Some(include)).unwrap();
    coriolis_matrix(model, data, q, qd, f).unwrap();
    inverse_dynamics(model, data, q, qd, v, a, f).unwrap();
    inverse_dynamics_subset(model, data, q, qd, v, a, f, Some(include)).unwrap();
    generalized_gravity(model, data, q).unwrap();
    bias_force(model, data, q, qd).unwrap();
    regressor_subset(model, data, q, qd, v, a, f, Some(include)).unwrap();
    regressor(model, data, q, qd, v, a, f).unwrap();
    forward_dynamics(model, data, q, qd, a).unwrap();
    frame_jacobian(model, data, q, frame).unwrap();
    frame_jdot_qdot(model, data, q, qd, frame).unwrap();
    frame_velocity(model, data, q, qd, frame).unwrap();
    point_force_generalized(model, data, q, frame, &Vector3::new(0.0, 1.0, 0.0), out).unwrap();
    damping_force(model, qd, out).unwrap();
}

#[test]
fn algorithms_do_not_allocate() {
    let mut b = ModelBuilder::new();
    let inertia = SpatialInertia::from_com(
        1.2,
        Vector3::new(0.1, 0.05, 0.0),
        Matrix3::identity() * 0.03,
    );
    let mut parent: Option<String> = None;
    for i in 0..7 {
        let name = format!("l{i}");
        let axis = if i % 2 == 0 {
            Vector3::z()
        } else {
            Vector3::y()
        };
        b.add_body(BodySpec::revolute(
            &name,
            parent.as_deref(),
            Pose::from_translation(Vector3::new(0.0, 0.0, 0.3)),
            axis,
            inertia,
        ))
        .unwrap();
        parent = Some(name);
    }
    b.add_frame(
        "tip",
        "l6",
        Pose::from_translation(Vector3::new(0.0, 0.0, 0.1)),
    )
    .unwrap();
    b.add_point_weight("tip", 0.5).unwrap();
    let model = b.build();
    let mut data = Data::new(&model);
    let q = [0.1, 0.2, -0.3, 0.4, 0.5, -0.6, 0.7];
    let qd = [0.3, -0.2, 0.1, 0.5, -0.4, 0.2, 0.1];
    let v = [0.1, 0.1, -0.2, 0.3, 0.2, 0.0, -0.1];
    let a = [1.0, -0.5, 0.2, 0.0, 0.3, 0.1, 0.2];
    let tip = model.frame_index("tip").unwrap();
    let include = vec![true, false, true, false, true, false, true];
    let mut out = nalgebra::DVector::zeros(7);
    for f in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
        let n = allocations_during(|| {
            call_kernels(
                &model,
                &mut data,
                [&q, &qd, &v, &a],
                f,
                &include,
                tip,
                &mut out,
            );
        });
        assert_eq!(n, 0, "{f:?}: {n} allocations");
    }
    // The counter works: an allocation is seen.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 16]))) > 0);
}

/// The same kernels on a URDF with prismatic, revolute and merged fixed links (massless and
/// massive frames, world frames), the per-link regressor, and a closed chain of prismatic
/// joints (constraints, constrained forward dynamics, reduction).
#[test]
fn prismatic_merged_and_closed_chain_kernels_do_not_allocate() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/upper_limb/upper_limb_exo.urdf");
    let model = model_from_urdf_file(&path).unwrap();
    assert!(model
        .coordinate_kind(3)
        .is_some_and(|k| matches!(k, JointKind::Prismatic { .. })));
    let mut data = Data::new(&model);
    let q = [0.3, 0.5, -0.2, 0.04, 1.2, 0.3, -0.4];
    let qd = [0.1, 0.2, 0.3, 0.01, -0.5, 0.4, 0.2];
    let v = [0.2, -0.1, 0.3, 0.02, 0.5, -0.4, 0.1];
    let a = [1.0, -0.5, 0.2, 0.05, 0.3, 0.1, 0.2];
    let tool = model.frame_index("tool0").unwrap();
    let world_frame = model.frame_index("base_link").unwrap();
    let include: Vec<bool> = (0..model.nbodies()).map(|b| b % 2 == 0).collect();
    let mut out = nalgebra::DVector::zeros(7);
    let mut per_link = nalgebra::DMatrix::zeros(7, model.link_parameter_names().len());
    for f in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
        let n = allocations_during(|| {
            for frame in [tool, world_frame] {
                call_kernels(
                    &model,
                    &mut data,
                    [&q, &qd, &v, &a],
                    f,
                    &include,
                    frame,
                    &mut out,
                );
            }
            link_regressor(&model, &data, &mut per_link).unwrap();
        });
        assert_eq!(n, 0, "{f:?}: {n} allocations");
    }

    let (chain, reduction) = common::prismatic_closed_chain();
    let set = reduction.constraints().clone();
    let mut data = Data::new(&chain);
    let mut cdata = ConstraintData::new(&chain, &set);
    let mut rd = ReducedData::new(&chain, &reduction);
    let mut q = vec![0.4, -0.3, 0.0, 0.0, 0.0];
    let mut qd = vec![0.0; 5];
    let qdr = [0.2, -0.5];
    let tau = [0.1, -0.2, 0.3, 0.0, 0.1];
    let settings = ConstrainedDynamicsSettings::default();
    let n = allocations_during(|| {
        consistent_state(
            &chain,
            &reduction,
            &mut rd,
            &mut q,
            &qdr,
            &mut qd,
            &NewtonSettings::default(),
        )
        .unwrap();
        set.residual(&chain, &mut data, &mut cdata, &q).unwrap();
        set.jacobian(&chain, &mut data, &mut cdata, &q).unwrap();
        set.jacobian_derivative(&chain, &mut data, &mut cdata, &q, &qd)
            .unwrap();
        constrained_forward_dynamics(
            &chain, &set, &mut data, &mut cdata, &q, &qd, &tau, &settings,
        )
        .unwrap();
        reduced_dynamics(
            &chain,
            &reduction,
            &mut rd,
            &q,
            &qd,
            Factorisation::Christoffel,
        )
        .unwrap();
        reduced_regressor(
            &chain,
            &reduction,
            &mut rd,
            &q,
            &qd,
            &qdr,
            &qdr,
            Factorisation::Christoffel,
        )
        .unwrap();
    });
    assert_eq!(n, 0, "closed chain: {n} allocations");
}
