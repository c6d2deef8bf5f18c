//! Criterion benchmarks of the dynamics core on 4- and 7-DOF chains: M (CRBA), C (Coriolis
//! matrix), Slotine-Li inverse dynamics (RNEA), regressor.

use criterion::{criterion_group, criterion_main, Criterion};
use iorac_dynamics::*;
use nalgebra::{Matrix3, Vector3};
use std::hint::black_box;

fn chain(n: usize) -> Model {
    let mut b = ModelBuilder::new();
    let axes = [
        Vector3::z(),
        Vector3::y(),
        Vector3::x(),
        Vector3::new(0.0, 0.6, 0.8),
    ];
    let mut parent: Option<String> = None;
    for i in 0..n {
        let inertia = SpatialInertia::from_com(
            2.0,
            Vector3::new(0.02, 0.01, 0.15),
            Matrix3::new(0.02, 0.001, 0.0, 0.001, 0.018, 0.0005, 0.0, 0.0005, 0.01),
        );
        let placement = Pose::new(
            nalgebra::Rotation3::from_euler_angles(0.1, -0.2, 0.3).into_inner(),
            Vector3::new(0.0, 0.02, 0.3),
        );
        let name = format!("link{i}");
        b.add_body(BodySpec::revolute(
            &name,
            parent.as_deref(),
            placement,
            axes[i % 4],
            inertia,
        ))
        .unwrap();
        parent = Some(name);
    }
    b.build()
}

fn bench(c: &mut Criterion) {
    for n in [4usize, 7] {
        let model = chain(n);
        let mut data = Data::new(&model);
        let q: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.5).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.2 - 0.1 * i as f64).collect();
        let v: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
        let a: Vec<f64> = (0..n).map(|i| 1.0 - 0.3 * i as f64).collect();
        let mut g = c.benchmark_group(format!("{n}dof"));
        g.bench_function("inertia_matrix (CRBA)", |b| {
            b.iter(|| inertia_matrix(&model, &mut data, black_box(&q)).unwrap()[(0, 0)])
        });
        for (name, f) in [
            ("christoffel", Factorisation::Christoffel),
            ("body_jacobian", Factorisation::BodyJacobian),
        ] {
            g.bench_function(format!("coriolis_matrix ({name})"), |b| {
                b.iter(|| {
                    coriolis_matrix(&model, &mut data, black_box(&q), black_box(&qd), f).unwrap()
                        [(0, 0)]
                })
            });
        }
        g.bench_function("inverse_dynamics (Slotine-Li RNEA)", |b| {
            b.iter(|| {
                inverse_dynamics(
                    &model,
                    &mut data,
                    black_box(&q),
                    black_box(&qd),
                    black_box(&v),
                    black_box(&a),
                    Factorisation::Christoffel,
                )
                .unwrap()[0]
            })
        });
        g.bench_function("inverse_dynamics (ordinary, v = qdot)", |b| {
            b.iter(|| {
                inverse_dynamics(
                    &model,
                    &mut data,
                    black_box(&q),
                    black_box(&qd),
                    black_box(&qd),
                    black_box(&a),
                    Factorisation::Christoffel,
                )
                .unwrap()[0]
            })
        });
        g.bench_function("regressor", |b| {
            b.iter(|| {
                regressor(
                    &model,
                    &mut data,
                    black_box(&q),
                    black_box(&qd),
                    black_box(&v),
                    black_box(&a),
                    Factorisation::Christoffel,
                )
                .unwrap()[(0, 0)]
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
