//! The TAWE real-time parts allocate nothing once built: one control instant (WKI filter
//! step, controller state from the estimates, reduction T and Tdot, the reduced IO-RAC
//! step with the hand, damping and BMFLC blocks) with identified and with known kinematics,
//! the plant's constrained forward dynamics and the IMU measurement. The wrist geometry of
//! the controller's model follows the filter in place (zero geometry tolerance here, so it
//! moves at every instant) without allocating.

use std::path::PathBuf;

use iorac_sim::tawe::instant::ImuSample;
use iorac_sim::tawe::run::{control_instant, warm_up};
use iorac_sim::tawe::TaweScenario;
use iorac_testkit::{count_allocations, CountingAllocator};
use nalgebra::Vector6;

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn scenario(name: &str) -> TaweScenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(format!("{name}.toml"));
    let mut sc = TaweScenario::load(&path, None).unwrap();
    sc.warmup_samples = 501;
    sc.controller.geometry_tolerance = 0.0;
    sc
}

#[test]
fn a_wki_control_instant_allocates_nothing() {
    let mut sc = scenario("fig6f");
    let warmup = warm_up(&mut sc).unwrap();
    let (q, qdot) = sc
        .plant
        .consistent_state(&[0.1, -0.2], &[0.4, 0.7])
        .unwrap();
    let mut instant = control_instant(&sc, Some(&warmup), &q).unwrap();
    let noise = Vector6::new(1e-4, -2e-4, 0.0, 1e-3, 0.0, -1e-3);
    let r = [0.1, -0.2];
    for k in 0..5 {
        let (u, omega) = sc.plant.imu_measurement(&q, &qdot, &noise).unwrap();
        let imu = ImuSample {
            input: &u,
            body_rate: &omega,
        };
        let t = 0.004 * k as f64;
        let (n, out) = count_allocations(|| {
            instant.step(t, &q, &qdot, Some(imu), &r, &[0.0; 2], &[0.0; 2], 0.004)
        });
        let torque = out.unwrap();
        assert!(torque.iter().all(|x| x.is_finite()));
        if k > 0 {
            assert_eq!(n, 0, "control instant {k} allocated {n} times");
        }
    }
    assert!(instant.controller().geometry_updates() >= 4);
}

#[test]
fn a_known_kinematics_instant_the_plant_and_the_measurement_allocate_nothing() {
    let mut sc = scenario("fig6abc");
    let (q, qdot) = sc
        .plant
        .consistent_state(&[0.2, 0.1], &[-0.3, 0.5])
        .unwrap();
    let mut instant = control_instant(&sc, None, &q).unwrap();
    let n = q.len();
    let x: Vec<f64> = q.iter().chain(&qdot).copied().collect();
    let mut dx = vec![0.0; 2 * n];
    for k in 0..3 {
        let (a, out) = count_allocations(|| {
            instant.step(
                0.004 * k as f64,
                &q,
                &qdot,
                None,
                &[0.2, 0.1],
                &[0.0; 2],
                &[0.0; 2],
                0.004,
            )
        });
        out.unwrap();
        let (b, out) =
            count_allocations(|| sc.plant.derivative(&x, [0.05, -0.02], [0.1, 0.2], &mut dx));
        out.unwrap();
        let (c, out) = count_allocations(|| sc.plant.imu_measurement(&q, &qdot, &Vector6::zeros()));
        out.unwrap();
        let (d, out) = count_allocations(|| {
            sc.plant
                .warmup_user_torque(&q, &qdot, &[0.0; 2], &[0.0; 2], &[0.0; 2])
        });
        out.unwrap();
        if k > 0 {
            assert_eq!(
                (a, b, c, d),
                (0, 0, 0, 0),
                "allocations (instant, plant, IMU, user)"
            );
        }
    }
}
