//! The control step allocates nothing once the controller exists, from the first step on
//! (counting allocator), for every feedback variant and Coriolis mode.

use iorac_control::*;
use iorac_dynamics::{BodySpec, Factorisation, ModelBuilder, Pose, SpatialInertia};
use nalgebra::{DMatrix, DVector, Vector3};

#[global_allocator]
static ALLOCATOR: iorac_testkit::CountingAllocator = iorac_testkit::CountingAllocator;

#[test]
fn control_step_does_not_allocate() {
    let mut b = ModelBuilder::new();
    let inertia =
        SpatialInertia::from_parameters(&[2.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.1, 0.0, 0.0, 0.1]);
    let axes = [Vector3::y(), Vector3::x(), Vector3::y(), Vector3::x()];
    let mut parent: Option<String> = None;
    for (i, axis) in axes.iter().enumerate() {
        let name = format!("l{i}");
        b.add_body(
            BodySpec::revolute(
                &name,
                parent.as_deref(),
                Pose::from_translation(Vector3::new(0.0, 0.2, 0.0)),
                *axis,
                inertia,
            )
            .with_damping(0.01),
        )
        .unwrap();
        parent = Some(name);
    }
    b.add_body(BodySpec::fixed(
        "load",
        Some("l3"),
        Pose::identity(),
        SpatialInertia::zero(),
    ))
    .unwrap();
    for j in 0..4 {
        b.add_frame(
            &format!("v{j}"),
            "l3",
            Pose::from_translation(Vector3::new(0.1 * j as f64, 0.1, -0.05 * j as f64)),
        )
        .unwrap();
    }
    let model = b.build();
    let load = model.body_index("load").unwrap();
    let vertices = [0, 1, 2, 3].map(|j| model.frame_index(&format!("v{j}")).unwrap());
    let blocks = vec![
        ParameterBlock::PaperBody {
            name: "load".into(),
            body: load,
            vertices,
        },
        ParameterBlock::JointDamping {
            name: "d".into(),
            coordinates: vec![0, 1, 2, 3],
        },
        ParameterBlock::Bmflc {
            name: "t".into(),
            coordinates: vec![0, 1],
            frequencies: vec![20.0, 30.0],
            time_in_regressor: true,
        },
    ];
    let np: usize = blocks.iter().map(|b| b.len()).sum();
    let modes = [
        CoriolisMode::Exact(Factorisation::Christoffel),
        CoriolisMode::Exact(Factorisation::BodyJacobian),
        CoriolisMode::Reference { fd_step: 0.002 },
    ];
    let feedbacks = [
        Feedback::IoRac,
        Feedback::Pd,
        Feedback::SlidingMode {
            switching_gain: DVector::from_element(4, 0.5),
            sharpness: 100.0,
        },
    ];
    for mode in modes {
        for fb in feedbacks.clone() {
            let plant =
                TreePlant::new(model.clone(), blocks.clone(), mode, DMatrix::identity(4, 4))
                    .unwrap();
            let gains = Gains {
                k1: DMatrix::identity(4, 4) * 4.0,
                k2: DMatrix::identity(4, 4) * 0.25,
                k3: DMatrix::identity(4, 4) * 2.0,
                c1: 2.0,
                c2: 1.0,
                jw: DMatrix::identity(4, 4),
                gamma_inv: DMatrix::identity(np, np) * 2.0,
            };
            let mut c = Controller::new(plant, gains, fb, &vec![0.0; np], vec![true; np]).unwrap();
            let (q, qd, r, rd, rdd) = (
                [0.1, -0.2, 0.3, 0.4],
                [0.2, 0.1, -0.1, 0.0],
                [0.0; 4],
                [0.1; 4],
                [0.5; 4],
            );
            let (n, ()) = iorac_testkit::count_allocations(|| {
                for k in 0..100 {
                    c.step(0.004 * k as f64, &q, &qd, &r, &rd, &rdd, 0.004)
                        .unwrap();
                }
            });
            assert_eq!(n, 0, "{mode:?}: {n} allocations in 100 steps");
        }
    }
}
