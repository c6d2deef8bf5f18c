//! The C entry points of the real-time loop allocate nothing: `iorac_controller_step`,
//! `iorac_controller_output`, `iorac_scenario_reference` and `iorac_plant_step` on the
//! Arm4D scenario of paper Fig. 2, counted by a counting global allocator.

use std::ffi::CString;
use std::ptr::null_mut;

use iorac_ffi::*;

#[global_allocator]
static ALLOCATOR: iorac_testkit::CountingAllocator = iorac_testkit::CountingAllocator;

fn scenario_path() -> CString {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/fig2.toml");
    CString::new(root).unwrap()
}

#[test]
fn the_control_loop_does_not_allocate() {
    let path = scenario_path();
    let mut scenario = null_mut();
    let mut controller = null_mut();
    let mut plant = null_mut();
    unsafe {
        assert_eq!(
            iorac_scenario_load(path.as_ptr(), std::ptr::null(), &mut scenario),
            IoracStatus::Ok
        );
        assert_eq!(
            iorac_controller_create(scenario, 0, &mut controller),
            IoracStatus::Ok
        );
        assert_eq!(iorac_plant_create(scenario, &mut plant), IoracStatus::Ok);
    }
    let mut dim = IoracDimensions::default();
    let mut timing = IoracTiming::default();
    unsafe {
        iorac_scenario_dimensions(scenario, &mut dim);
        iorac_scenario_timing(scenario, &mut timing);
    }
    let (n, m, nu, np) = (
        dim.n_coordinates,
        dim.n_controlled,
        dim.n_motors,
        dim.n_parameters,
    );
    assert_eq!((n, m, nu, np), (4, 4, 4, 7));
    let (mut q, mut qdot) = (vec![0.0; n], vec![0.0; n]);
    let (mut r, mut rdot, mut rddot) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    let (mut u, mut xi, mut p_hat) = (vec![0.0; nu], vec![0.0; m], vec![0.0; np]);
    let mut t = 0.0;
    let mut p_hat_changed = false;
    let (allocations, statuses) = iorac_testkit::count_allocations(|| {
        let mut worst = IoracStatus::Ok;
        for k in 1..=500usize {
            let tk = (k - 1) as f64 / timing.sim_rate_hz;
            let mut s = [IoracStatus::Ok; 6];
            unsafe {
                s[0] = iorac_plant_state(plant, &mut t, q.as_mut_ptr(), qdot.as_mut_ptr(), n);
                s[1] = iorac_scenario_reference(
                    scenario,
                    tk,
                    r.as_mut_ptr(),
                    rdot.as_mut_ptr(),
                    rddot.as_mut_ptr(),
                    m,
                );
                if k % timing.control_every == 0 {
                    s[2] = iorac_controller_step(
                        controller,
                        tk,
                        q.as_ptr(),
                        qdot.as_ptr(),
                        n,
                        r.as_ptr(),
                        rdot.as_ptr(),
                        rddot.as_ptr(),
                        m,
                        u.as_mut_ptr(),
                        nu,
                    );
                    s[3] = iorac_controller_output(
                        controller,
                        IoracQuantity::Xi as u32,
                        xi.as_mut_ptr(),
                        m,
                    );
                    s[4] = iorac_controller_output(
                        controller,
                        IoracQuantity::ParameterEstimate as u32,
                        p_hat.as_mut_ptr(),
                        np,
                    );
                    p_hat_changed |= p_hat.iter().any(|&p| p != 0.0);
                }
                s[5] = iorac_plant_step(plant, u.as_ptr(), nu, timing.sim_step_s);
            }
            if let Some(bad) = s.iter().find(|x| **x != IoracStatus::Ok) {
                worst = *bad;
            }
        }
        worst
    });
    assert_eq!(statuses, IoracStatus::Ok);
    assert_eq!(allocations, 0, "the real-time calls allocated");
    assert!(p_hat_changed, "the estimate adapted");
    assert!(
        u.iter().any(|&x| x != 0.0),
        "the controller produced a torque"
    );
    assert!(t > 0.99, "the plant advanced to t = {t}");
    unsafe {
        iorac_plant_destroy(plant);
        iorac_controller_destroy(controller);
        iorac_scenario_destroy(scenario);
    }
}

#[test]
fn errors_carry_the_library_message() {
    let mut controller = null_mut();
    let missing = CString::new("no/such/scenario.toml").unwrap();
    let status = unsafe {
        iorac_controller_create_from_files(missing.as_ptr(), std::ptr::null(), 0, &mut controller)
    };
    assert_eq!(status, IoracStatus::Load);
    assert!(controller.is_null());
    let message = unsafe { std::ffi::CStr::from_ptr(iorac_last_error_message()) };
    let message = message.to_str().unwrap();
    assert!(
        message.contains("no/such/scenario.toml") && message.contains("cannot read"),
        "{message}"
    );

    let path = scenario_path();
    let status = unsafe {
        iorac_controller_create_from_files(path.as_ptr(), std::ptr::null(), 0, &mut controller)
    };
    assert_eq!(status, IoracStatus::Ok);
    let q = [0.0; 4];
    let nan = [f64::NAN, 0.0, 0.0, 0.0];
    let mut u = [7.0; 4];
    let step = |q: &[f64], n: usize, u: &mut [f64]| unsafe {
        iorac_controller_step(
            controller,
            0.0,
            q.as_ptr(),
            q.as_ptr(),
            n,
            q.as_ptr(),
            q.as_ptr(),
            q.as_ptr(),
            4,
            u.as_mut_ptr(),
            4,
        )
    };
    assert_eq!(step(&q, 3, &mut u), IoracStatus::InvalidArgument);
    let message = unsafe { std::ffi::CStr::from_ptr(iorac_last_error_message()) };
    assert_eq!(message.to_str().unwrap(), "q has length 3, expected 4");
    assert_eq!(step(&nan, 4, &mut u), IoracStatus::Control);
    let message = unsafe { std::ffi::CStr::from_ptr(iorac_last_error_message()) };
    assert!(
        message.to_str().unwrap().contains("not finite"),
        "{message:?}"
    );
    assert_eq!(u, [7.0; 4], "a failed step leaves u unchanged");
    let status = unsafe {
        iorac_controller_step(
            null_mut(),
            0.0,
            q.as_ptr(),
            q.as_ptr(),
            4,
            q.as_ptr(),
            q.as_ptr(),
            q.as_ptr(),
            4,
            u.as_mut_ptr(),
            4,
        )
    };
    assert_eq!(status, IoracStatus::NullArgument);
    let status = unsafe { iorac_controller_output(controller, 99, u.as_mut_ptr(), 4) };
    assert_eq!(status, IoracStatus::InvalidArgument);
    unsafe { iorac_controller_destroy(controller) };
}
