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
/// integrated with RK4 at step `h` for `duration` s.
fn energy_drift(n: usize, h: f64, duration: f64) -> f64 {
    let q: Vec<f64> = (0..n).map(|i| 0.4 - 0.2 * i as f64).collect();
    let qd: Vec<f64> = (0..n).map(|i| 0.5 * (-1.0f64).powi(i as i32)).collect();
    rk4_energy_drift(&chain(n), &q, &qd, h, duration)
}

/// Largest relative energy deviation of `model`, passive (no torque), released from `q0`,
/// `qd0` and integrated with RK4 at step `h` for `duration` s; relative to kinetic plus
/// |potential| energy at the start, so that a near-zero total cannot hide drift.
fn rk4_energy_drift(model: &Model, q0: &[f64], qd0: &[f64], h: f64, duration: f64) -> f64 {
    let n = model.nq();
    let mut data = Data::new(model);
    let mut energy_data = Data::new(model);
    let (mut q, mut qd) = (q0.to_vec(), qd0.to_vec());
    let tau = vec![0.0; n];
    let e0 = energy(model, &mut data, &q, &qd);
    let scale = kinetic_energy(model, &mut data, &q, &qd).unwrap().abs()
        + potential_energy(model, &mut data, &q).unwrap().abs();
    let mut worst = 0.0f64;
    let mut acc = |q: &[f64], qd: &[f64]| -> Vec<f64> {
        forward_dynamics(model, &mut data, q, qd, &tau)
            .unwrap()
            .as_slice()
            .to_vec()
    };
    for _step in 0..(duration / h).round() as usize {
        let k1a = acc(&q, &qd);
        let q2: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * h * qd[i]).collect();
        let v2: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * h * k1a[i]).collect();
        let k2a = acc(&q2, &v2);
        let q3: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * h * v2[i]).collect();
        let v3: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * h * k2a[i]).collect();
        let k3a = acc(&q3, &v3);
        let q4: Vec<f64> = (0..n).map(|i| q[i] + h * v3[i]).collect();
        let v4: Vec<f64> = (0..n).map(|i| qd[i] + h * k3a[i]).collect();
        let k4a = acc(&q4, &v4);
        for i in 0..n {
            q[i] += h / 6.0 * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += h / 6.0 * (k1a[i] + 2.0 * k2a[i] + 2.0 * k3a[i] + k4a[i]);
        }
        let e = energy(model, &mut energy_data, &q, &qd);
        worst = worst.max((e - e0).abs() / scale);
    }
    worst
}

/// 2- and 4-joint chains at 1 kHz: relative drift below 1e-6 (measured about 3e-9 and 4e-7).
#[test]
fn rk4_conserves_energy_of_passive_chain() {
    for n in [2, 4] {
        let drift = energy_drift(n, 1e-3, 10.0);
        println!("{n} joints, 1 kHz: max relative energy drift over 10 s = {drift:.3e}");
        assert!(drift < 1e-6, "{n} joints: relative energy drift {drift:e}");
    }
}

/// The 7-joint chain swings fast enough (tip speeds of several m/s) that RK4 at 1 kHz drifts
/// by about 5e-7 in 2 s; halving the step must cut the drift by at least the RK4 order factor
/// (2^4 = 16, minus margin), which shows the drift is integration error and not an
/// inconsistency between M, C and g; at 2 kHz it is below 1e-6. The horizon is 2 s because
/// the passive chain is chaotic: over 10 s a change of 1e-15 rad in the initial angles (a
/// round-off difference in any kernel) moves the ratio of the two drifts between 6 and 53,
/// while over 2 s both drifts stay the same to four digits for changes up to 1e-14 rad.
#[test]
fn energy_drift_of_seven_joint_chain_is_integration_error() {
    let coarse = energy_drift(7, 1e-3, 2.0);
    let fine = energy_drift(7, 5e-4, 2.0);
    println!("7 joints: drift {coarse:.3e} at 1 kHz, {fine:.3e} at 2 kHz");
    assert!(coarse / fine > 12.0, "ratio {}", coarse / fine);
    assert!(fine < 1e-6);
}

/// Largest relative energy deviation of a URDF model with its damping removed (see
/// [`rk4_energy_drift`]).
fn urdf_energy_drift(urdf: &str, q0: &[f64], qd0: &[f64], h: f64, duration: f64) -> f64 {
    let mut text = urdf.to_string();
    while let Some(k) = text.find("damping=\"") {
        let end = k + 9 + text[k + 9..].find('"').unwrap();
        text.replace_range(k..=end, "damping_off=\"\"");
    }
    let text = text.replace("damping_off=\"\"", "damping=\"0\"");
    let model = model_from_urdf_str(&text, "<passive>").unwrap();
    assert!(model.damping().iter().all(|&d| d == 0.0));
    rk4_energy_drift(&model, q0, qd0, h, duration)
}

/// The exoskeleton of models/upper_limb (revolute and prismatic joints, merged fixed links
/// with mass, massless frames), passive for 4 s: RK4 at 1 kHz conserves its energy to 1e-9;
/// at 100 Hz and 200 Hz (where truncation, not round-off, dominates) halving the step cuts
/// the drift by at least 12 (RK4 is fourth order): the drift is integration error, M, C and
/// g of the mixed tree are consistent.
#[test]
fn energy_of_the_passive_exoskeleton_is_conserved() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/upper_limb/upper_limb_exo.urdf");
    let urdf = std::fs::read_to_string(path).unwrap();
    let q0 = [0.6, 0.9, -0.4, 0.03, 1.1, 0.5, -0.3];
    let qd0 = [0.5, -0.8, 1.0, 0.05, -1.2, 1.5, 2.0];
    let at_1khz = urdf_energy_drift(&urdf, &q0, &qd0, 1e-3, 4.0);
    let coarse = urdf_energy_drift(&urdf, &q0, &qd0, 1e-2, 4.0);
    let fine = urdf_energy_drift(&urdf, &q0, &qd0, 5e-3, 4.0);
    println!(
        "exoskeleton: drift {at_1khz:.3e} at 1 kHz; {coarse:.3e} at 100 Hz, {fine:.3e} at 200 Hz"
    );
    assert!(at_1khz < 1e-9, "drift {at_1khz:e}");
    assert!(coarse / fine > 12.0, "ratio {}", coarse / fine);
}
