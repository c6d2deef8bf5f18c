//! Runs `steps` TAWE control instants of Fig. 6(f) exactly as the `closed_chain_step`
//! bench's `tawe_control_step/wki_bmflc` does (filter step, estimate, reduced IO-RAC step
//! with the BMFLC block, the controller's model following the geometry at every instant),
//! for instruction counts: run it under `valgrind --tool=callgrind` with two step counts and
//! divide the difference of the totals by the difference of the counts
//! (`--collect-atstart=no --toggle-collect='*measured_loop*'` leaves out the warm-up).
//!
//! `cargo run --release -p iorac-sim --example tawe_control_steps -- 2000`

use std::hint::black_box;

use iorac_control::Reference;
use iorac_sim::control_stage::{ControlStage, Sensed};
use iorac_sim::sim_plant::SimulatedPlant;
use iorac_sim::warmup::warm_up;
use iorac_sim::wrist_estimator::WristEstimator;
use nalgebra::{Vector3, Vector6};

#[path = "shared/tawe_setup.rs"]
mod tawe_setup;
use tawe_setup::{measured_state, scenario};

/// The measured loop (callgrind: `--toggle-collect='*measured_loop*'` counts only it).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn measured_loop(
    steps: usize,
    estimator: &mut WristEstimator,
    stage: &mut ControlStage,
    u: &iorac_estimation::wki::WkiInput,
    omega: &Vector3<f64>,
    q: &[f64],
    qdot: &[f64],
    reference: &Reference,
) -> f64 {
    let mut t = 0.0;
    let mut torque = 0.0;
    for _ in 0..steps {
        t += 0.004;
        estimator.update(black_box(u)).expect("filter step");
        let est = estimator.estimate(omega).expect("estimate");
        let sensed = Sensed {
            t,
            measured_at: t,
            q: black_box(q),
            qdot,
            constraint_residual: None,
        };
        stage
            .step(&sensed, Some(&est), reference)
            .expect("control step");
        torque = black_box(stage.torque()[0]);
    }
    torque
}

fn main() {
    let steps: usize = std::env::args()
        .nth(1)
        .map_or(1000, |s| s.parse().expect("a step count"));
    let d = scenario("fig6f");
    let warmup = warm_up(&d).expect("warm-up");
    let mut plant = SimulatedPlant::new(&d.plant, &d.controller.controlled);
    let (q, qdot) = measured_state(&mut plant);
    let model = plant.model().clone();
    let e = d.estimator.as_ref().expect("estimator");
    let mut estimator = WristEstimator::new(e, &model, Some(&warmup)).expect("filter");
    let start = estimator.estimate(&Vector3::zeros()).expect("estimate");
    let mut stage = ControlStage::new(&d, 0, Some(&start)).expect("controller");
    let noise = Vector6::new(1e-4, -2e-4, 0.0, 1e-3, 0.0, -1e-3);
    let (u, omega) = estimator.measure(&model, &q, &qdot, &noise).expect("IMU");
    let r = [0.1, -0.2];
    let reference = Reference {
        r: &r,
        rdot: &[0.0; 2],
        rddot: &[0.0; 2],
    };
    let torque = measured_loop(
        steps,
        &mut estimator,
        &mut stage,
        &u,
        &omega,
        &q,
        &qdot,
        &reference,
    );
    println!("{steps} control steps, last torque {torque:e}");
}
