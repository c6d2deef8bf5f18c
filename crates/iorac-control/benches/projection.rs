//! Criterion benchmark of the per-step costs of keeping a ten-parameter rigid body physical
//! (not part of the Arm4D budget, whose bodies are paper bodies): one Gamma-metric LMI
//! projection (log-barrier path following, `spectrahedral`) of an update that leaves the set
//! by a control-period step from a projected estimate, and one natural (log-det mirror
//! descent) step.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use iorac_control::natural::natural_step;
use iorac_control::parameter_set::{Ellipsoid, MassRegion, ParameterSet, PhysicalSet};
use iorac_control::projection::ParameterProjection;
use iorac_control::ParameterBlock;
use iorac_dynamics::{BodySpec, ModelBuilder, Pose, SpatialInertia};
use nalgebra::{DMatrix, Vector3};

fn bench(c: &mut Criterion) {
    let mut b = ModelBuilder::new();
    b.add_body(BodySpec::revolute(
        "link",
        None,
        Pose::identity(),
        Vector3::z(),
        SpatialInertia::zero(),
    ))
    .expect("body");
    let model = b.build();
    let block = ParameterBlock::RigidBody {
        name: "tool".into(),
        body: 0,
    };
    let set = ParameterSet::new(
        &model,
        std::slice::from_ref(&block),
        &[PhysicalSet::RigidBody {
            minimum_mass: 0.2,
            centre_of_mass: None,
            mass_region: Some(MassRegion::Ellipsoid(Ellipsoid {
                centre: [0.0, 0.05, 0.0],
                semi_axes: [0.1, 0.15, 0.1],
            })),
        }],
    )
    .expect("set");
    let mut projection =
        ParameterProjection::new(set, &(DMatrix::identity(10, 10) * 2.0), &[true; 10])
            .expect("projection");
    // a body on the boundary: project a point outside once
    let mut previous = [1.0, 0.0, 0.05, 0.0, 0.0005, 0.0, 0.02, 0.0, 0.0, 0.02];
    projection.project(
        &[1.0, 0.0, 0.05, 0.0, 0.01, 0.0, 0.01, 0.0, 0.0, 0.01],
        &mut previous,
    );
    // a control-period step outwards
    let step = [0.0, 0.0, 0.0, 0.0, -2e-4, 1e-4, 1e-4, 0.0, 0.0, 0.0];
    c.bench_function("rigid_body_lmi_projection_of_one_step", |bench| {
        bench.iter(|| {
            let mut y = previous;
            for k in 0..10 {
                y[k] += step[k];
            }
            projection.project(black_box(&previous), &mut y);
            black_box(y[0]);
        })
    });
    assert!(projection.statistics()[0].moved_steps > 1);
    let p = [1.0, 0.0, 0.05, 0.0, 0.01, 0.0, 0.012, 0.0, 0.0, 0.01];
    let g = [0.3, -0.1, 0.2, 0.05, 0.4, 0.0, -0.3, 0.1, 0.0, 0.2];
    c.bench_function("rigid_body_natural_step", |bench| {
        bench.iter(|| {
            let mut x = p;
            natural_step(&mut x, black_box(&g), 0.5, 0.004, 0.0, None);
            black_box(x[0]);
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
