//! Proves that one WKI EKF step (spec `estimation.md` 1.8, 1.13) allocates nothing,
//! using a counting global allocator (this file is its own test binary).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use iorac_estimation::imu::{hand_pose, relative_measurement, ImuPose};
use iorac_estimation::quaternion::quaternion_from_euler;
use iorac_estimation::wki::{WkiFilter, WkiInput, WristGeometry};
use nalgebra::{Vector3, Vector6};

/// Counts every allocation, reallocation and zeroed allocation made through it.
struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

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
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let boxed = std::hint::black_box(Box::new([0u8; 64]));
    drop(boxed);
    assert!(ALLOCATIONS.load(Ordering::SeqCst) > before);

    let mut residual_sum = 0.0;
    let before = ALLOCATIONS.load(Ordering::SeqCst);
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
    let after = ALLOCATIONS.load(Ordering::SeqCst);

    assert!(rejected);
    assert!(residual_sum.is_finite() && angles.iter().all(|v| v.is_finite()) && rates.is_ok());
    assert_eq!(
        after - before,
        0,
        "{} allocations during {} WKI EKF steps",
        after - before,
        inputs.len()
    );
}
