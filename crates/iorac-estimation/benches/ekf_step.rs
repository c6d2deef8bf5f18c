//! Criterion benchmark of one WKI EKF step (docs/estimators.md#step) on measurements of
//! the true wrist geometry (docs/estimators.md#wrist-model).

use criterion::{criterion_group, criterion_main, Criterion};
use iorac_estimation::imu::{hand_pose, relative_measurement, ImuPose};
use iorac_estimation::quaternion::quaternion_from_euler;
use iorac_estimation::wki::{WkiFilter, WkiInput, WristGeometry};
use nalgebra::{Vector3, Vector6};
use std::hint::black_box;

/// 2500 measurements (10 s at 250 Hz) of a smooth wrist motion.
fn measurements() -> Vec<WkiInput> {
    let geometry = WristGeometry::reference_true();
    let forearm = ImuPose {
        position: Vector3::new(0.1, -0.2, 0.9),
        orientation: quaternion_from_euler(&Vector3::new(0.3, -0.1, 0.8)),
    };
    (0..2500)
        .filter_map(|k| {
            let t = k as f64 * 0.004;
            let kappa = Vector3::new(
                0.4 * (1.3 * t).sin(),
                -0.02 * (0.7 * t).sin(),
                0.3 * (1.9 * t + 0.4).sin(),
            );
            let hand = hand_pose(&forearm, &geometry, &kappa);
            relative_measurement(&forearm, &hand, &Vector6::zeros()).ok()
        })
        .collect()
}

fn bench_wki_step(c: &mut Criterion) {
    let inputs = measurements();
    let Ok(initial) = WkiFilter::with_reference_settings() else {
        return;
    };
    // Warm the filter up so the benchmark steps a converging, realistic state.
    let mut filter = initial.clone();
    for u in &inputs[..500] {
        if filter.step(u).is_err() {
            return;
        }
    }
    let mut index = 500;
    c.bench_function("wki_ekf_step", |b| {
        b.iter(|| {
            let u = &inputs[index];
            index += 1;
            if index == inputs.len() {
                index = 500;
            }
            black_box(filter.step(black_box(u)).map(|y| y[0]))
        })
    });
}

criterion_group!(benches, bench_wki_step);
criterion_main!(benches);
