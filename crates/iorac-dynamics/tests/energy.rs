//! A passive, undamped chain integrated with RK4 at 1 kHz for 10 s conserves energy
//! (issue acceptance item 2).

use iorac_dynamics::*;
use nalgebra::{Matrix3, Vector3};

/// An arm-like chain: 0.3 m links, masses decreasing towards the tip (4 kg to 1 kg), centre
/// of mass mid-link, slender-rod inertias about the COM, joint axes across the links.
fn chain(n: usize) -> Model {
    let mut b = ModelBuilder::new();
    let axes = [
        Vector3::y(),
        Vector3::x(),
        Vector3::new(1.0, 1.0, 0.0),
        Vector3::new(0.6, -0.8, 0.0),
    ];
    let mut parent: Option<String> = None;
    for i in 0..n {
        let m = 4.0 - 3.0 * i as f64 / 6.0;
        let l = 0.3;
        let rod = m * l * l / 12.0;
        let inertia = SpatialInertia::from_com(
            m,
            Vector3::new(0.01, 0.005, l / 2.0),
            Matrix3::new(
                rod,
                0.001,
                0.0,
                0.001,
                rod * 0.9,
                0.0005,
                0.0,
                0.0005,
                0.3 * rod + 0.001,
            ),
        );
        let placement = Pose::new(
            nalgebra::Rotation3::from_euler_angles(0.1 * i as f64, -0.2, 0.3).into_inner(),
            Vector3::new(0.0, 0.02, if i == 0 { 0.0 } else { l }),
        );
        let name = format!("link{i}");
        b.add_body(BodySpec::revolute(
            &name,
            parent.as_deref(),
            placement,
            axes[i % axes.len()],
            inertia,
        ))
        .unwrap();
        parent = Some(name);
    }
    b.build()
}

fn energy(model: &Model, data: &mut Data, q: &[f64], qd: &[f64]) -> f64 {
    kinetic_energy(model, data, q, qd).unwrap() + potential_energy(model, data, q).unwrap()
}

/// Largest relative energy deviation of an `n`-joint chain released from a fixed state and
/// integrated with RK4 at step `h` for 10 s.
fn energy_drift(n: usize, h: f64) -> f64 {
    let model = chain(n);
    let mut data = Data::new(&model);
    let mut q: Vec<f64> = (0..n).map(|i| 0.4 - 0.2 * i as f64).collect();
    let mut qd: Vec<f64> = (0..n).map(|i| 0.5 * (-1.0f64).powi(i as i32)).collect();
    let tau = vec![0.0; n];
    let e0 = energy(&model, &mut data, &q, &qd);
    // energy scale: kinetic + |potential| so a near-zero total cannot hide drift
    let scale = kinetic_energy(&model, &mut data, &q, &qd).unwrap().abs()
        + potential_energy(&model, &mut data, &q).unwrap().abs();
    let mut worst = 0.0f64;
    let acc = |data: &mut Data, q: &[f64], qd: &[f64]| -> Vec<f64> {
        forward_dynamics(&model, data, q, qd, &tau)
            .unwrap()
            .as_slice()
            .to_vec()
    };
    for _step in 0..(10.0 / h).round() as usize {
        let k1v = qd.clone();
        let k1a = acc(&mut data, &q, &qd);
        let q2: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * h * k1v[i]).collect();
        let v2: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * h * k1a[i]).collect();
        let k2a = acc(&mut data, &q2, &v2);
        let q3: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * h * v2[i]).collect();
        let v3: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * h * k2a[i]).collect();
        let k3a = acc(&mut data, &q3, &v3);
        let q4: Vec<f64> = (0..n).map(|i| q[i] + h * v3[i]).collect();
        let v4: Vec<f64> = (0..n).map(|i| qd[i] + h * k3a[i]).collect();
        let k4a = acc(&mut data, &q4, &v4);
        for i in 0..n {
            q[i] += h / 6.0 * (k1v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += h / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]);
        }
        let e = energy(&model, &mut data, &q, &qd);
        worst = worst.max((e - e0).abs() / scale);
    }
    worst
}

/// 2- and 4-joint chains at 1 kHz: relative drift below 1e-6 (measured about 3e-9 and 4e-7).
#[test]
fn rk4_conserves_energy_of_passive_chain() {
    for n in [2, 4] {
        let drift = energy_drift(n, 1e-3);
        println!("{n} joints, 1 kHz: max relative energy drift over 10 s = {drift:.3e}");
        assert!(drift < 1e-6, "{n} joints: relative energy drift {drift:e}");
    }
}

/// The 7-joint chain swings fast enough (tip speeds of several m/s) that RK4 at 1 kHz drifts
/// by about 1e-5; halving the step must cut the drift by at least the RK4 order factor
/// (2^4 = 16, minus margin), which shows the drift is integration error and not an
/// inconsistency between M, C and g; at 2 kHz it is below 1e-6.
#[test]
fn energy_drift_of_seven_joint_chain_is_integration_error() {
    let coarse = energy_drift(7, 1e-3);
    let fine = energy_drift(7, 5e-4);
    println!("7 joints: drift {coarse:.3e} at 1 kHz, {fine:.3e} at 2 kHz");
    assert!(coarse / fine > 12.0, "ratio {}", coarse / fine);
    assert!(fine < 1e-6);
}
