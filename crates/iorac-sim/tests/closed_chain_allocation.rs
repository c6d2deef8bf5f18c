//! A closed-chain run with the estimator allocates nothing once prepared: `Simulation::run`
//! over 2 s of the wrist exoskeleton's Fig. 6(f) scenario (IMU measurements, filter steps,
//! the controller on the reduced chain with the hand, damping and BMFLC blocks, the identified
//! geometry followed in place at every instant, constrained plant steps, user torques, the
//! recorder) and of the known-kinematics scenario, and the warm-up driver, the plant and the
//! estimator separately.

use std::path::PathBuf;

use iorac_sim::runner::Simulation;
use iorac_sim::scenario::{compile, parse, RunDescription};
use iorac_sim::sim_plant::SimulatedPlant;
use iorac_sim::warmup::warm_up;
use iorac_sim::wrist_estimator::WristEstimator;
use iorac_testkit::{count_allocations, CountingAllocator};
use nalgebra::Vector6;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn scenario(name: &str) -> RunDescription {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut file = parse(&text, name).unwrap();
    file.timing.duration_s = 2.0;
    file.metrics.windows = None;
    file.analysis = None;
    if let Some(w) = &mut file.warmup {
        w.duration_s = 1.0;
    }
    if let Some(e) = &mut file.estimator {
        // worst case: the controller's model follows the filter at every instant (any change
        // beyond the smallest positive tolerance; a tolerance of 0 is refused)
        e.geometry_tolerance = Some(f64::MIN_POSITIVE);
    }
    compile(file, &path, &text, None).unwrap()
}

#[test]
fn closed_chain_runs_allocate_nothing() {
    for name in ["fig6f", "fig6abc"] {
        let d = scenario(name);
        let warmup = d.warmup.as_ref().map(|_| warm_up(&d).unwrap());
        let mut sim = Simulation::new(&d, 0, warmup.as_ref()).unwrap();
        let (n, result) = count_allocations(|| sim.run(None, &mut |_, _| {}));
        result.unwrap();
        let out = sim.into_output(None);
        assert_eq!(out.recorder.len(), 1001);
        assert_eq!(n, 0, "{name}: {n} allocations during the run");
        if name == "fig6f" {
            assert!(out.geometry_updates >= 200, "{}", out.geometry_updates);
        }
    }
}

#[test]
fn the_plant_the_warmup_driver_and_the_estimator_allocate_nothing() {
    let d = scenario("fig6f");
    let mut plant = SimulatedPlant::new(&d.plant, &d.controller.controlled);
    let (q, qdot) = plant.consistent_state(&[0.2, 0.1], &[-0.3, 0.5]).unwrap();
    let model = plant.model().clone();
    let e = d.estimator.as_ref().unwrap();
    let mut estimator = WristEstimator::new(e, &model, None).unwrap();
    let x: Vec<f64> = q.iter().chain(&qdot).copied().collect();
    let mut dx = vec![0.0; x.len()];
    let mut user = [0.0; 2];
    let noise = Vector6::new(1e-4, -2e-4, 0.0, 1e-3, 0.0, -1e-3);
    for k in 0..3 {
        let (a, r) =
            count_allocations(|| plant.derivative(&x, &[0.1, 0.2], &[0.05, -0.02], &mut dx));
        r.unwrap();
        let (b, r) = count_allocations(|| {
            plant.computed_torque_user(&q, &qdot, &[0.0; 2], &[0.0; 2], &[0.0; 2], &mut user)
        });
        r.unwrap();
        let (c, r) = count_allocations(|| {
            let (u, omega) = estimator.measure(&model, &q, &qdot, &noise)?;
            estimator.update(&u)?;
            estimator.estimate(&omega)
        });
        r.unwrap();
        if k > 0 {
            assert_eq!((a, b, c), (0, 0, 0), "allocations (plant, user, estimator)");
        }
    }
}
