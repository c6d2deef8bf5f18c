//! Through the C interface, a scenario with a `[supervisor]` (the example
//! `scenarios/examples/arm4d_supervised.toml`) bounds the torque `iorac_controller_step`
//! writes: every motor within its torque limit, and after a measurement with a NaN
//! position the safe state (here the damping brake `-brake_damping qdot`) instead of a
//! non-finite command.

use std::ffi::CString;
use std::ptr::null_mut;

use iorac_ffi::*;

#[test]
fn the_supervised_step_limits_the_torque_and_brakes_on_a_nan_measurement() {
    let path = CString::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/examples/arm4d_supervised.toml"
    ))
    .unwrap();
    let (mut scenario, mut controller) = (null_mut(), null_mut());
    unsafe {
        assert_eq!(
            iorac_scenario_load(path.as_ptr(), std::ptr::null(), &mut scenario),
            IoracStatus::Ok
        );
        assert_eq!(
            iorac_controller_create(scenario, 0, &mut controller),
            IoracStatus::Ok
        );
    }
    let limits = [160.0, 60.0, 20.0, 25.0];
    let brake = [20.0, 10.0, 4.0, 4.0];
    // A state far from the reference: the unlimited command would exceed the limits.
    let mut q = [0.5, -1.0, -0.8, 1.0];
    let qdot = [0.3, -0.2, 0.1, 0.4];
    let r = [2.0, -2.0, 1.0, 2.5];
    let zeros = [0.0; 4];
    let mut u = [0.0; 4];
    let step = |t: f64, q: &[f64; 4], u: &mut [f64; 4]| unsafe {
        iorac_controller_step(
            controller,
            t,
            q.as_ptr(),
            qdot.as_ptr(),
            4,
            r.as_ptr(),
            zeros.as_ptr(),
            zeros.as_ptr(),
            4,
            u.as_mut_ptr(),
            4,
        )
    };
    let period = 1.0 / 250.0;
    let mut saturated = false;
    for k in 0..200 {
        assert_eq!(step(k as f64 * period, &q, &mut u), IoracStatus::Ok);
        for (j, (&x, &limit)) in u.iter().zip(&limits).enumerate() {
            assert!(x.is_finite() && x.abs() <= limit + 1e-12, "u[{j}] = {x}");
            saturated |= x.abs() >= limit - 1e-9;
        }
    }
    assert!(saturated, "the test state never reached a torque limit");
    // A NaN position: the safe state, the damping brake on the measured velocity (reached
    // within the torque-rate limit, 16 N m per period, so after at most 10 periods).
    q[1] = f64::NAN;
    for k in 200..220 {
        assert_eq!(step(k as f64 * period, &q, &mut u), IoracStatus::Ok);
        assert!(u.iter().all(|x| x.is_finite()), "{u:?}");
    }
    for j in 0..4 {
        assert!(
            (u[j] + brake[j] * qdot[j]).abs() <= 1e-12,
            "u[{j}] = {} is not the brake {}",
            u[j],
            -brake[j] * qdot[j]
        );
    }
    unsafe {
        iorac_controller_destroy(controller);
        iorac_scenario_destroy(scenario);
    }
}
