//! Zero heap allocations in M, C, inverse dynamics, gravity, regressor and forward dynamics
//! once `Data` exists (issue acceptance item 4). Counting global allocator.

use iorac_dynamics::*;
use nalgebra::{Matrix3, Vector3};

#[global_allocator]
static ALLOCATOR: iorac_testkit::CountingAllocator = iorac_testkit::CountingAllocator;

fn allocations_during(f: impl FnOnce()) -> usize {
    iorac_testkit::count_allocations(f).0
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
            inertia_matrix(&model, &mut data, &q).unwrap();
            inertia_matrix_subset(&model, &mut data, &q, Some(&include)).unwrap();
            coriolis_matrix(&model, &mut data, &q, &qd, f).unwrap();
            inverse_dynamics(&model, &mut data, &q, &qd, &v, &a, f).unwrap();
            inverse_dynamics_subset(&model, &mut data, &q, &qd, &v, &a, f, Some(&include)).unwrap();
            generalized_gravity(&model, &mut data, &q).unwrap();
            bias_force(&model, &mut data, &q, &qd).unwrap();
            regressor(&model, &mut data, &q, &qd, &v, &a, f).unwrap();
            forward_dynamics(&model, &mut data, &q, &qd, &a).unwrap();
            frame_jacobian(&model, &mut data, &q, tip).unwrap();
            frame_jdot_qdot(&model, &mut data, &q, &qd, tip).unwrap();
            point_force_generalized(
                &model,
                &mut data,
                &q,
                tip,
                &Vector3::new(0.0, 1.0, 0.0),
                &mut out,
            )
            .unwrap();
            damping_force(&model, &qd, &mut out).unwrap();
        });
        assert_eq!(n, 0, "{f:?}: {n} allocations");
    }
    // The counter works: an allocation is seen.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 16]))) > 0);
}
