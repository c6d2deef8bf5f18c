//! Criterion benchmarks of the TAWE controller (experiments §0, timing claim; issue target
//! < 20 us per control step):
//!
//! * `tawe_control_step/wki_bmflc`: one control instant of Fig. 6(f) — WKI filter step
//!   (17 states, 8 residual rows), controller state from the estimates, the reduction
//!   (T and Tdot of the 9-coordinate closed chain with the Eq. 25 SP row), the reduced
//!   IO-RAC step with the hand (10), damping (9) and BMFLC (64) blocks, the motor command;
//! * `tawe_control_step/known`: the same without the filter (Fig. 6 a-c, 19 parameters);
//! * `tawe_geometry_update`: moving the wrist placements of the controller's model to a new
//!   filter geometry (in place, allocation-free);
//! * `tawe_plant_rk4_step`: one 500 Hz RK4 step of the constrained plant (4 constrained
//!   forward-dynamics evaluations).

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use iorac_estimation::wki::WristGeometry;
use iorac_sim::integrate::Rk4;
use iorac_sim::tawe::instant::ImuSample;
use iorac_sim::tawe::run::{control_instant, warm_up};
use iorac_sim::tawe::TaweScenario;
use nalgebra::{DVector, Vector3, Vector6};

fn scenario(name: &str) -> TaweScenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{name}.toml"));
    let mut sc = TaweScenario::load(&path, None).expect("scenario");
    // worst case: the controller model's wrist geometry follows the filter at every step
    sc.controller.geometry_tolerance = 0.0;
    sc
}

fn bench_control_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("tawe_control_step");
    // Fig. 6(f) with the filter after the full 30 s initialisation.
    let mut sc = scenario("fig6f");
    let warmup = warm_up(&mut sc).expect("warm-up");
    let (q, qdot) = sc
        .plant
        .consistent_state(&[0.1, -0.2], &[0.4, 0.7])
        .expect("state");
    let mut instant = control_instant(&sc, Some(&warmup), &q).expect("controller");
    let noise = Vector6::new(1e-4, -2e-4, 0.0, 1e-3, 0.0, -1e-3);
    let (u, omega) = sc.plant.imu_measurement(&q, &qdot, &noise).expect("IMU");
    let r = [0.1, -0.2];
    let mut t = 0.0;
    group.bench_function("wki_bmflc", |b| {
        b.iter(|| {
            t += 0.004;
            let imu = ImuSample {
                input: &u,
                body_rate: &omega,
            };
            black_box(
                instant
                    .step(
                        t,
                        black_box(&q),
                        &qdot,
                        Some(imu),
                        &r,
                        &[0.0; 2],
                        &[0.0; 2],
                        0.004,
                    )
                    .map(|x| x[0]),
            )
        })
    });
    let sc = scenario("fig6abc");
    let mut known = control_instant(&sc, None, &q).expect("controller");
    group.bench_function("known", |b| {
        b.iter(|| {
            black_box(
                known
                    .step(
                        0.0,
                        black_box(&q),
                        &qdot,
                        None,
                        &r,
                        &[0.0; 2],
                        &[0.0; 2],
                        0.004,
                    )
                    .map(|x| x[0]),
            )
        })
    });
    group.finish();
}

fn bench_geometry_update(c: &mut Criterion) {
    let mut sc = scenario("fig6d");
    sc.controller.geometry_tolerance = 0.0;
    sc.warmup_samples = 501;
    let warmup = warm_up(&mut sc).expect("warm-up");
    let (q, _) = sc
        .plant
        .consistent_state(&[0.0, 0.0], &[0.0, 0.0])
        .expect("state");
    let mut instant = control_instant(&sc, Some(&warmup), &q).expect("controller");
    let truth = WristGeometry::reference_true();
    let mut k = 0u32;
    c.bench_function("tawe_geometry_update", |b| {
        b.iter(|| {
            k += 1;
            let g = WristGeometry {
                d0: truth.d0 + Vector3::new(1e-5 * f64::from(k % 7), 0.0, 0.0),
                ..truth
            };
            black_box(instant.controller_mut().set_geometry(&g).is_ok())
        })
    });
}

fn bench_plant_step(c: &mut Criterion) {
    let mut sc = scenario("fig6e");
    let (q, qdot) = sc
        .plant
        .consistent_state(&[0.1, -0.2], &[0.4, 0.7])
        .expect("state");
    let n = q.len();
    let x0 = DVector::from_iterator(2 * n, q.iter().chain(&qdot).copied());
    let mut x = x0.clone();
    let mut rk4 = Rk4::new(2 * n);
    c.bench_function("tawe_plant_rk4_step", |b| {
        b.iter(|| {
            x.copy_from(&x0);
            let plant = &mut sc.plant;
            let r = rk4.try_step(
                |_, x, dx| {
                    plant
                        .derivative(x.as_slice(), [0.05, -0.03], [0.1, 0.05], dx.as_mut_slice())
                        .map_err(|_| iorac_sim::error::SimError::InvalidParameter {
                            context: "bench",
                            name: "state",
                            value: String::new(),
                            allowed: "a state the plant accepts",
                        })
                },
                0.0,
                0.002,
                &mut x,
            );
            black_box(r.is_ok())
        })
    });
}

criterion_group!(
    benches,
    bench_control_step,
    bench_geometry_update,
    bench_plant_step
);
criterion_main!(benches);
