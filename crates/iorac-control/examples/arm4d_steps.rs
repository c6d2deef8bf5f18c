//! Runs `steps` Arm4D IO-RAC control updates exactly as the `arm4d_step` bench's
//! `arm4d_iorac_step_christoffel` does, for instruction counts: run it under
//! `valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*measured_loop*'`
//! with two step counts and divide the difference of the totals by the difference of the
//! counts.
//!
//! `cargo run --release -p iorac-control --example arm4d_steps -- 100000`

use std::hint::black_box;

use iorac_control::{AnyPlant, Controller, CoriolisMode};
use iorac_dynamics::Factorisation;

#[path = "shared/arm4d_setup.rs"]
mod arm4d_setup;
use arm4d_setup::{controller, Q, QDOT, R, RDDOT, RDOT};

/// The measured loop (callgrind: `--toggle-collect='*measured_loop*'` counts only it).
#[inline(never)]
fn measured_loop(steps: usize, controller: &mut Controller<AnyPlant>) -> Result<f64, String> {
    let mut command = 0.0;
    for _ in 0..steps {
        let out = controller
            .step(
                0.1,
                black_box(&Q),
                black_box(&QDOT),
                &R,
                &RDOT,
                &RDDOT,
                0.004,
            )
            .map_err(|e| e.to_string())?;
        command = black_box(out.u[0]);
    }
    Ok(command)
}

fn main() {
    let steps = match std::env::args().nth(1).map(|s| s.parse::<usize>()) {
        None => 10_000,
        Some(Ok(n)) => n,
        Some(Err(e)) => {
            eprintln!("arm4d_steps: the step count must be a whole number ({e})");
            std::process::exit(2);
        }
    };
    let mut ctl = controller(CoriolisMode::Exact(Factorisation::Christoffel));
    match measured_loop(steps, &mut ctl) {
        Ok(u) => println!("{steps} control steps, last command {u:e}"),
        Err(e) => {
            eprintln!("arm4d_steps: {e}");
            std::process::exit(1);
        }
    }
}
