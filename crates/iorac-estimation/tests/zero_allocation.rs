//! Proves that one WKI EKF step (docs/estimators.md#step, 1.13) allocates nothing,
//! using a counting global allocator (this file is its own test binary).

use iorac_estimation::imu::{hand_pose, relative_measurement, ImuPose};
use iorac_estimation::quaternion::quaternion_from_euler;
use iorac_estimation::wki::{WkiFilter, WkiInput, WristGeometry};
use nalgebra::{Vector3, Vector6};

/// Counts every allocation, reallocation and zeroed allocation made through it.
#[global_allocator]
static ALLOCATOR: iorac_testkit::CountingAllocator = iorac_testkit::CountingAllocator;

fn measurements(count: usize) -> Vec<WkiInput> {
    let geometry = WristGeometry::reference_true();
    let forearm = ImuPose {
        position: Vector3::new(0.1, -0.2, 0.9),
        orientation: quaternion_from_euler(&Vector3::new(0.3, -0.1, 0.8)),
    };
    (0..count)
        .map(|k| {
            let t = k as f64 * 0.004;
            let kappa = Vector3::new(0.4 * (1.3 * t).sin(), -0.02, 0.3 * (1.9 * t).sin());
            let hand = hand_pose(&forearm, &geometry, &kappa);
            relative_measurement(&forearm, &hand, &Vector6::zeros()).expect("valid poses")
        })
        .collect()
}

// A single test in this binary, so no other thread allocates while counting.
#[test]
fn wki_ekf_step_does_not_allocate() {
    let inputs = measurements(200);
    let mut filter = WkiFilter::with_reference_settings().expect("reference settings");
    // The counter must see allocations at all (sanity check of the instrument).
    let (seen, ()) = iorac_testkit::count_allocations(|| {
        drop(std::hint::black_box(Box::new([0u8; 64])));
    });
    assert!(seen > 0);

    let mut residual_sum = 0.0;
    let (count, (rejected, angles, rates)) = iorac_testkit::count_allocations(|| {
        for u in &inputs {
            let y = filter.step(u).expect("valid input");
            residual_sum += y[0];
        }
        // Also the error path (rejected NaN input) and the controller outputs.
        let mut bad = inputs[0];
        bad[5] = f64::NAN;
        let rejected = filter.step(&bad).is_err();
        let angles = filter.wrist_angles();
        let rates = filter.wrist_rates(&Vector3::new(0.1, 0.2, 0.3));
        (rejected, angles, rates)
    });

    assert!(rejected);
    assert!(residual_sum.is_finite() && angles.iter().all(|v| v.is_finite()) && rates.is_ok());
    assert_eq!(
        count,
        0,
        "{count} allocations during {} WKI EKF steps",
        inputs.len()
    );
}
