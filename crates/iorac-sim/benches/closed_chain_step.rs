//! Criterion benchmarks of the closed-chain parts of a run, on the wrist exoskeleton's
//! scenarios (docs/experiments.md, timing claim):
//!
//! * `tawe_control_step/wki_bmflc`: one control instant of Fig. 6(f): filter step (17
//!   states, 8 residual rows) and estimate, the controller's state from it, the reduction
//!   (T and Tdot of the 9-coordinate closed chain with the identified coupling row), the
//!   reduced IO-RAC step with the hand (10), damping (9) and BMFLC (64) blocks, the motor
//!   command; the controller's model follows the identified geometry at every instant;
//! * `tawe_control_step/known`: the controller stage without the filter (Fig. 6 a-c, 19
//!   parameters);
//! * `tawe_geometry_update`: moving the wrist placements of the controller's model to a new
//!   identified geometry (in place, allocation-free);
//! * `tawe_plant_rk4_step`: one 500 Hz RK4 step of the constrained plant (4 constrained
//!   forward-dynamics evaluations with the user torques).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use iorac_sim::control_stage::{ControlStage, Sensed};
use iorac_sim::integrate::Rk4;
use iorac_sim::sim_plant::SimulatedPlant;
use nalgebra::{DVector, Vector3};

#[path = "../examples/shared/tawe_setup.rs"]
mod tawe_setup;
use tawe_setup::{measured_state, plant_rk4_step, reference, scenario, ControlSetup};

fn bench_control_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("tawe_control_step");
    // Fig. 6(f) with the filter after the full 30 s warm-up.
    let mut setup = ControlSetup::fig6f();
    let reference = reference();
    let mut t = 0.0;
    group.bench_function("wki_bmflc", |b| {
        b.iter(|| {
            t += 0.004;
            black_box(setup.control_instant(t, &reference))
        })
    });
    let (q, qdot) = (&setup.q, &setup.qdot);
    let known = scenario("fig6abc");
    let mut stage = ControlStage::new(&known, 0, None).expect("controller");
    group.bench_function("known", |b| {
        b.iter(|| {
            let sensed = Sensed {
                t: 0.0,
                measured_at: 0.0,
                q: black_box(q),
                qdot,
                constraint_residual: None,
            };
            black_box(
                stage
                    .step(&sensed, None, &reference)
                    .map(|()| stage.torque()[0]),
            )
        })
    });
    group.finish();
}

fn bench_geometry_update(c: &mut Criterion) {
    let d = scenario("fig6d");
    let mut stage = ControlStage::new(&d, 0, None).expect("controller");
    let truth = d.estimator.as_ref().expect("estimator").truth;
    let mut k = 0u32;
    c.bench_function("tawe_geometry_update", |b| {
        b.iter(|| {
            k += 1;
            let g = iorac_estimation::wki::WristGeometry {
                d0: truth.d0 + Vector3::new(1e-5 * f64::from(k % 7), 0.0, 0.0),
                ..truth
            };
            black_box(stage.follow_geometry(&g).is_ok())
        })
    });
}

fn bench_plant_step(c: &mut Criterion) {
    let d = scenario("fig6e");
    let mut plant = SimulatedPlant::new(&d.plant, &d.controller.controlled);
    let (q, qdot) = measured_state(&mut plant);
    let n = q.len();
    let x0 = DVector::from_iterator(2 * n, q.iter().chain(&qdot).copied());
    let mut x = x0.clone();
    let mut rk4 = Rk4::new(2 * n);
    c.bench_function("tawe_plant_rk4_step", |b| {
        b.iter(|| {
            x.copy_from(&x0);
            black_box(plant_rk4_step(&mut plant, &mut rk4, &mut x))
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
