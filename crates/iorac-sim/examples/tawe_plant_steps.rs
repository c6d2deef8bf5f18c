//! Runs `steps` RK4 steps of the wrist exoskeleton's constrained plant (Fig. 6 e, 500 Hz,
//! four constrained forward-dynamics evaluations with the user torques) exactly as the
//! `closed_chain_step` bench's `tawe_plant_rk4_step` does (each from the same state), for
//! instruction counts: run it under `valgrind --tool=callgrind
//! --collect-atstart=no --toggle-collect='*measured_loop*'` with two step counts and divide
//! the difference of the totals by the difference of the counts.
//!
//! `cargo run --release -p iorac-sim --example tawe_plant_steps -- 2000`

use std::hint::black_box;

use iorac_sim::integrate::Rk4;
use iorac_sim::sim_plant::SimulatedPlant;
use nalgebra::DVector;

#[path = "shared/tawe_setup.rs"]
mod tawe_setup;
use tawe_setup::{measured_state, plant_rk4_step, scenario, step_count};

/// The measured loop (callgrind: `--toggle-collect='*measured_loop*'` counts only it).
#[inline(never)]
fn measured_loop(
    steps: usize,
    plant: &mut SimulatedPlant,
    rk4: &mut Rk4,
    x0: &DVector<f64>,
    x: &mut DVector<f64>,
) -> usize {
    let mut succeeded = 0;
    for _ in 0..steps {
        x.copy_from(black_box(x0));
        succeeded += usize::from(plant_rk4_step(plant, rk4, x));
        black_box(&x);
    }
    succeeded
}

fn main() {
    let steps = step_count();
    let d = scenario("fig6e");
    let mut plant = SimulatedPlant::new(&d.plant, &d.controller.controlled);
    let (q, qdot) = measured_state(&mut plant);
    let x0 = DVector::from_iterator(2 * q.len(), q.iter().chain(&qdot).copied());
    let mut x = x0.clone();
    let mut rk4 = Rk4::new(x0.len());
    let succeeded = measured_loop(steps, &mut plant, &mut rk4, &x0, &mut x);
    println!(
        "{succeeded} of {steps} plant steps, last state entry {:e}",
        x[0]
    );
}
