//! Criterion benchmarks of the closed-chain TAWE model (models/tawe/plant.toml, 9
//! coordinates, 7 constraint rows, 2 independent coordinates): one evaluation of the reduced
//! model of paper Eq. 23 (T, Tdot, M_r, C_r, C_r qdot_r, h_r), its parts, the reduced
//! regressor, and one constrained forward-dynamics evaluation (docs/models/tawe.md#plant).

use criterion::{criterion_group, criterion_main, Criterion};
use iorac_dynamics::model_file::load_constrained_model_file;
use iorac_dynamics::*;
use std::hint::black_box;
use std::path::PathBuf;

fn bench(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/tawe/plant.toml");
    let cm = load_constrained_model_file(&path).expect("TAWE plant model");
    let model = &cm.model;
    let reduction = cm.reduction().expect("reduction");
    let mut rd = ReducedData::new(model, &reduction);
    // A consistent state inside the fixture's range.
    let mut q = vec![0.0; model.nq()];
    q[reduction.independent()[0]] = 0.2;
    q[reduction.independent()[1]] = -0.5;
    let mut qd = vec![0.0; model.nq()];
    consistent_state(
        model,
        &reduction,
        &mut rd,
        &mut q,
        &[0.7, 1.9],
        &mut qd,
        &NewtonSettings::default(),
    )
    .expect("consistent state");
    let f = Factorisation::Christoffel;
    let mut g = c.benchmark_group("tawe");
    g.bench_function(
        "reduced_dynamics (T, Tdot, M_r, C_r, C_r qdot_r, h_r)",
        |b| {
            b.iter(|| {
                reduced_dynamics(model, &reduction, &mut rd, black_box(&q), black_box(&qd), f)
                    .unwrap()
                    .coriolis_qdot()[0]
            })
        },
    );
    g.bench_function("tangent_basis (J, T)", |b| {
        b.iter(|| tangent_basis(model, &reduction, &mut rd, black_box(&q)).unwrap()[(1, 0)])
    });
    g.bench_function("tangent_basis_derivative (J, Jdot, T, Tdot)", |b| {
        b.iter(|| {
            tangent_basis_derivative(model, &reduction, &mut rd, black_box(&q), black_box(&qd))
                .unwrap()[(1, 0)]
        })
    });
    let (v_r, a_r) = ([0.3, -0.2], [1.0, 2.0]);
    g.bench_function("reduced_regressor", |b| {
        b.iter(|| {
            reduced_regressor(
                model,
                &reduction,
                &mut rd,
                black_box(&q),
                &qd,
                &v_r,
                &a_r,
                f,
            )
            .unwrap()[(0, 0)]
        })
    });
    let mut data = Data::new(model);
    let mut cdata = ConstraintData::new(model, &cm.constraints);
    let tau = vec![0.0; model.nq()];
    let settings = ConstrainedDynamicsSettings::default();
    g.bench_function("constrained_forward_dynamics", |b| {
        b.iter(|| {
            constrained_forward_dynamics(
                model,
                &cm.constraints,
                &mut data,
                &mut cdata,
                black_box(&q),
                black_box(&qd),
                &tau,
                &settings,
            )
            .unwrap()[0]
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
