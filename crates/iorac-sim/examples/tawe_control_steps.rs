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

#[path = "shared/tawe_setup.rs"]
mod tawe_setup;
use tawe_setup::{reference, step_count, ControlSetup};

/// The measured loop (callgrind: `--toggle-collect='*measured_loop*'` counts only it).
#[inline(never)]
fn measured_loop(steps: usize, setup: &mut ControlSetup, reference: &Reference) -> f64 {
    let mut t = 0.0;
    let mut torque = 0.0;
    for _ in 0..steps {
        t += 0.004;
        torque = black_box(setup.control_instant(t, reference));
    }
    torque
}

fn main() {
    let steps = step_count();
    let mut setup = ControlSetup::fig6f();
    let torque = measured_loop(steps, &mut setup, &reference());
    println!("{steps} control steps, last torque {torque:e}");
}
