//! The wrist exoskeleton set-ups shared by the `closed_chain_step` bench and the examples
//! that count its steps' instructions (`tawe_control_steps`, `tawe_plant_steps`), so that
//! the counts and the times measure the same calls. Included with `#[path]`; not part of
//! the library.

// each includer uses a part
#![allow(dead_code)]

use std::path::PathBuf;

use iorac_sim::integrate::Rk4;
use iorac_sim::scenario::{compile, parse, RunDescription};
use iorac_sim::sim_plant::SimulatedPlant;
use nalgebra::DVector;

/// The compiled scenario `scenarios/<name>.toml`; with a filter, the controller's model
/// follows the identified geometry at every step (the worst case).
pub fn scenario(name: &str) -> RunDescription {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).expect("scenario");
    let mut file = parse(&text, name).expect("parses");
    if let Some(e) = &mut file.estimator {
        e.geometry_tolerance = Some(f64::MIN_POSITIVE);
    }
    compile(file, &path, &text, None).expect("compiles")
}

/// The closed state `(q, qdot)` of the measurements: controlled coordinates (0.1, -0.2)
/// rad and rates (0.4, 0.7) rad/s, the others from the constraints.
pub fn measured_state(plant: &mut SimulatedPlant) -> (Vec<f64>, Vec<f64>) {
    plant
        .consistent_state(&[0.1, -0.2], &[0.4, 0.7])
        .expect("state")
}

/// One 500 Hz RK4 step of the plant from `x` (in place) with held motor torques
/// (0.1, 0.05) N m and user torques (0.05, -0.03) N m; whether it succeeded.
pub fn plant_rk4_step(plant: &mut SimulatedPlant, rk4: &mut Rk4, x: &mut DVector<f64>) -> bool {
    rk4.try_step(
        |_, x, dx| {
            plant
                .derivative(
                    x.as_slice(),
                    &[0.1, 0.05],
                    &[0.05, -0.03],
                    dx.as_mut_slice(),
                )
                .map_err(|_| iorac_sim::error::SimError::InvalidParameter {
                    context: "bench",
                    name: "state",
                    value: String::new(),
                    allowed: "a state the plant accepts",
                })
        },
        0.0,
        0.002,
        x,
    )
    .is_ok()
}
