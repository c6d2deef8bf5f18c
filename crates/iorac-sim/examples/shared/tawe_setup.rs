//! The wrist exoskeleton set-ups shared by the `closed_chain_step` bench and the examples
//! that count its steps' instructions (`tawe_control_steps`, `tawe_plant_steps`), so that
//! the counts and the times measure the same calls. Included with `#[path]`; not part of
//! the library.

// each includer uses a part
#![allow(dead_code)]

use std::hint::black_box;
use std::path::PathBuf;

use iorac_control::Reference;
use iorac_estimation::wki::WkiInput;
use iorac_sim::control_stage::{ControlStage, Sensed};
use iorac_sim::integrate::Rk4;
use iorac_sim::scenario::{compile, parse, RunDescription};
use iorac_sim::sim_plant::SimulatedPlant;
use iorac_sim::warmup::warm_up;
use iorac_sim::wrist_estimator::WristEstimator;
use nalgebra::{DVector, Vector3, Vector6};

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

/// The step count of a counting example: its first argument, 1000 without one.
pub fn step_count() -> usize {
    std::env::args()
        .nth(1)
        .map_or(1000, |s| s.parse().expect("a step count"))
}

/// The reference of the measured control instants: r = (0.1, -0.2) rad, at rest.
pub fn reference() -> Reference<'static> {
    Reference {
        r: &[0.1, -0.2],
        rdot: &[0.0; 2],
        rddot: &[0.0; 2],
    }
}

/// Fig. 6(f) after the full 30 s warm-up, ready for control instants with the filter: the
/// filter and the controller, one filter input `u` with the hand IMU's body rate `omega`
/// (IMU noise of 1e-4 to 1e-3), and the measured state.
pub struct ControlSetup {
    pub estimator: WristEstimator,
    pub stage: ControlStage,
    pub u: WkiInput,
    pub omega: Vector3<f64>,
    pub q: Vec<f64>,
    pub qdot: Vec<f64>,
}

impl ControlSetup {
    pub fn fig6f() -> Self {
        let d = scenario("fig6f");
        let warmup = warm_up(&d).expect("warm-up");
        let mut plant = SimulatedPlant::new(&d.plant, &d.controller.controlled);
        let (q, qdot) = measured_state(&mut plant);
        let model = plant.model().clone();
        let e = d.estimator.as_ref().expect("estimator");
        let mut estimator = WristEstimator::new(e, &model, Some(&warmup)).expect("filter");
        let start = estimator.estimate(&Vector3::zeros()).expect("estimate");
        let stage = ControlStage::new(&d, 0, Some(&start)).expect("controller");
        let noise = Vector6::new(1e-4, -2e-4, 0.0, 1e-3, 0.0, -1e-3);
        let (u, omega) = estimator.measure(&model, &q, &qdot, &noise).expect("IMU");
        Self {
            estimator,
            stage,
            u,
            omega,
            q,
            qdot,
        }
    }

    /// One control instant at time `t`: filter step, estimate, controller step; the first
    /// motor torque.
    pub fn control_instant(&mut self, t: f64, reference: &Reference) -> f64 {
        self.estimator
            .update(black_box(&self.u))
            .expect("filter step");
        let estimate = self.estimator.estimate(&self.omega).expect("estimate");
        let sensed = Sensed {
            t,
            measured_at: t,
            q: black_box(&self.q),
            qdot: &self.qdot,
            constraint_residual: None,
        };
        self.stage
            .step(&sensed, Some(&estimate), reference)
            .expect("control step");
        self.stage.torque()[0]
    }
}
