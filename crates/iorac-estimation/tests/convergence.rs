//! Convergence of the WKI filter on a simulated wrist with the true geometry of
//! docs/estimators.md#wrist-model: μ0 = Q([-10°, 15°, 5°]), d0 = [-6.28, 70, -41] mm,
//! d1 = [-1.01, 61.99, 27.98] mm; FE and RUD smooth multi-sines (amplitude ≤ 0.45 and
//! 0.35 rad), SP solved from Eq. 25 with c_w = 0.5. Measurements come from the `imu`
//! module (docs/estimators.md#imu) at 250 Hz; the filter starts from the reference initial state of 1.2
//! with the covariances of 1.7. Noise (when on): the multi-harmonic records of docs/experiments.md#signal-catalogue
//! (displacement A = 5e-4 m, Euler angles A = 2e-3 rad, 20 frequencies 20-44.72 Hz),
//! with amplitudes drawn from a seeded ChaCha8 generator.
//!
//! Run with `--nocapture` to see the final errors.

use std::f64::consts::PI;

use iorac_estimation::imu::{hand_body_rate, hand_pose, relative_measurement, ImuPose};
use iorac_estimation::quaternion::{
    angle_between, euler_rate_matrix, quaternion_from_euler, rotation_matrix,
};
use iorac_estimation::wki::{kappa_to_q1, sp_constraint, WkiFilter, WkiSettings, WristGeometry};
use nalgebra::{Matrix3, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const DT: f64 = 0.004;
const TRUE_C_W: f64 = 0.5;

/// `Σ a_j sin(2π f_j t + φ_j)` and its time derivative.
struct MultiSine(&'static [(f64, f64, f64)]);

impl MultiSine {
    fn value(&self, t: f64) -> f64 {
        self.0
            .iter()
            .map(|&(a, f, phase)| a * (2.0 * PI * f * t + phase).sin())
            .sum()
    }
    fn rate(&self, t: f64) -> f64 {
        self.0
            .iter()
            .map(|&(a, f, phase)| a * 2.0 * PI * f * (2.0 * PI * f * t + phase).cos())
            .sum()
    }
}

/// Flexion-extension (rad), peak ≤ 0.45 rad.
const FE: MultiSine = MultiSine(&[(0.2, 0.21, 0.0), (0.15, 0.33, 1.1), (0.1, 0.47, 2.3)]);
/// Radial-ulnar deviation (rad), peak ≤ 0.35 rad.
const RUD: MultiSine = MultiSine(&[(0.15, 0.26, 0.7), (0.12, 0.39, 2.9), (0.08, 0.53, 4.1)]);

/// SP half angle b solving Eq. 25, `cos a cos g sin b + sin a sin g cos b = c_w sin a sin g`
/// (a, g the FE and RUD half angles), on the branch through b = 0.
fn sp_half_angle(a: f64, g: f64, c_w: f64) -> f64 {
    let p = a.cos() * g.cos();
    let q = a.sin() * g.sin();
    let rho = p.hypot(q);
    (c_w * q / rho).asin() - q.atan2(p)
}

/// True wrist angles κ = [FE, SP, RUD] at time t.
fn true_kappa(t: f64) -> Vector3<f64> {
    let fe = FE.value(t);
    let rud = RUD.value(t);
    let sp = 2.0 * sp_half_angle(0.5 * fe, 0.5 * rud, TRUE_C_W);
    Vector3::new(fe, sp, rud)
}

/// Multi-harmonic noise of docs/experiments.md#signal-generator: `Σ a_j sin(ω_j t) + b_j cos(ω_j t)`,
/// `a_j, b_j ~ U[-A/2, A/2]`, 20 frequencies linspace(20, 20√5) Hz, 6 rows.
struct Noise {
    rows: Vec<(Vec<f64>, Vec<f64>)>,
    omegas: Vec<f64>,
}

impl Noise {
    fn new(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let count = 20;
        let high = 20.0 * 5f64.sqrt();
        let omegas = (0..count)
            .map(|j| 2.0 * PI * (20.0 + (high - 20.0) * j as f64 / (count - 1) as f64))
            .collect();
        let rows = (0..6)
            .map(|row| {
                let amplitude = if row < 3 { 5e-4 } else { 2e-3 };
                let mut draw = || {
                    (0..count)
                        .map(|_| amplitude * rng.random_range(-0.5..0.5))
                        .collect::<Vec<f64>>()
                };
                let sines = draw();
                let cosines = draw();
                (sines, cosines)
            })
            .collect();
        Self { rows, omegas }
    }

    fn sample(&self, t: f64) -> Vector6<f64> {
        Vector6::from_fn(|row, _| {
            let (sines, cosines) = &self.rows[row];
            self.omegas
                .iter()
                .zip(sines.iter().zip(cosines))
                .map(|(w, (a, b))| a * (w * t).sin() + b * (w * t).cos())
                .sum()
        })
    }
}

struct Outcome {
    mu0_error_deg: f64,
    d0_error_mm: f64,
    d1_error_mm: f64,
    c_w: f64,
    kappa_rms_mrad: Vector3<f64>,
    rate_rms: Vector3<f64>,
}

fn run(duration_s: f64, noise: Option<&Noise>, anti_drift: bool) -> Outcome {
    let geometry = WristGeometry::reference_true();
    let forearm = ImuPose {
        position: Vector3::new(0.15, -0.25, 0.95),
        orientation: quaternion_from_euler(&Vector3::new(0.35, -0.15, 0.9)),
    };
    let mut settings = WkiSettings::default();
    if !anti_drift {
        settings.parameters.anti_drift_weights = [0.0; 3];
    }
    let mut filter = WkiFilter::new(&settings).expect("reference settings");
    let steps = (duration_s / DT).round() as usize;
    let last_window = (10.0 / DT) as usize;
    let mut kappa_square_error = Vector3::zeros();
    let mut rate_square_error = Vector3::zeros();
    for k in 1..=steps {
        let t = k as f64 * DT;
        let kappa = true_kappa(t);
        let hand = hand_pose(&forearm, &geometry, &kappa);
        let n = noise.map_or_else(Vector6::zeros, |n| n.sample(t));
        let u = relative_measurement(&forearm, &hand, &n).expect("valid poses");
        filter.step(&u).expect("filter step");

        if k > steps - last_window {
            let error = filter.kappa() - kappa;
            kappa_square_error += error.component_mul(&error);
            // True κ̇ (SP by central difference of the exact constraint solution); the
            // hand's body rate is ω_B = T(κ)⁻¹ κ̇, rotated to the world frame and back
            // through `hand_body_rate` as the simulator would.
            let h = 1e-6;
            let kappa_rate = Vector3::new(
                FE.rate(t),
                (true_kappa(t + h)[1] - true_kappa(t - h)[1]) / (2.0 * h),
                RUD.rate(t),
            );
            let t_matrix: Matrix3<f64> = euler_rate_matrix(&kappa).expect("regular pose");
            let omega_body = t_matrix.try_inverse().expect("regular pose") * kappa_rate;
            let omega_world = rotation_matrix(&hand.orientation) * omega_body;
            let omega_measured = hand_body_rate(&hand.orientation, &omega_world);
            let rates = filter
                .wrist_rates(&omega_measured)
                .expect("regular estimate");
            let rate_error = rates - kappa_to_q1(&kappa_rate);
            rate_square_error += rate_error.component_mul(&rate_error);
        }
    }
    let n = last_window as f64;
    Outcome {
        mu0_error_deg: angle_between(&filter.mu0(), &geometry.mu0).to_degrees(),
        d0_error_mm: (filter.d0() - geometry.d0).norm() * 1e3,
        d1_error_mm: (filter.d1() - geometry.d1).norm() * 1e3,
        c_w: filter.c_w(),
        kappa_rms_mrad: (kappa_square_error / n).map(f64::sqrt) * 1e3,
        rate_rms: (rate_square_error / n).map(f64::sqrt),
    }
}

fn report(label: &str, outcome: &Outcome) {
    println!(
        "{label}: mu0 error {:.4} deg, d0 error {:.2e} mm, d1 error {:.2e} mm, c_w {:.4} \
         (true {TRUE_C_W}), kappa RMS (last 10 s) [FE, SP, RUD] = [{:.3}, {:.3}, {:.3}] mrad, \
         wrist-rate RMS [RUD, FE, SP] = [{:.4}, {:.4}, {:.4}] rad/s",
        outcome.mu0_error_deg,
        outcome.d0_error_mm,
        outcome.d1_error_mm,
        outcome.c_w,
        outcome.kappa_rms_mrad[0],
        outcome.kappa_rms_mrad[1],
        outcome.kappa_rms_mrad[2],
        outcome.rate_rms[0],
        outcome.rate_rms[1],
        outcome.rate_rms[2],
    );
}

#[test]
fn sp_constraint_solution_satisfies_eq_25() {
    for k in 0..1000 {
        let kappa = true_kappa(k as f64 * 0.15);
        let residual = sp_constraint(&kappa, TRUE_C_W);
        assert!(
            residual.abs() < 1e-15,
            "t = {}: {residual}",
            k as f64 * 0.15
        );
    }
}

#[test]
fn converges_without_noise() {
    let outcome = run(150.0, None, true);
    report("noise-free, 150 s", &outcome);
    assert!(outcome.d0_error_mm < 1.0);
    assert!(outcome.d1_error_mm < 1.0);
    assert!(outcome.mu0_error_deg < 1.5);
    assert!((outcome.c_w - TRUE_C_W).abs() < 0.1);
}

#[test]
fn converges_with_multi_harmonic_noise() {
    let noise = Noise::new(20_240_611);
    let outcome = run(150.0, Some(&noise), true);
    report("with noise, 150 s", &outcome);
    assert!(outcome.d0_error_mm < 1.0);
    assert!(outcome.d1_error_mm < 1.0);
    assert!(outcome.mu0_error_deg < 2.0);
    assert!((outcome.c_w - TRUE_C_W).abs() < 0.1);
}

/// Without the anti-drift rows (s = 0) and without noise the model is exact, so the
/// filter must recover the true geometry and c_w closely (docs/estimators.md#wrist-model: the anti-drift rows
/// bias μ0 because they force the integral of κ to zero).
#[test]
fn recovers_the_true_geometry_without_anti_drift_and_noise() {
    let outcome = run(300.0, None, false);
    report("noise-free, s = 0, 300 s", &outcome);
    assert!(outcome.d0_error_mm < 0.01);
    assert!(outcome.d1_error_mm < 0.01);
    assert!(outcome.mu0_error_deg < 0.05);
    assert!((outcome.c_w - TRUE_C_W).abs() < 0.01);
    assert!(outcome.kappa_rms_mrad.amax() < 1.0);
}

#[test]
fn estimates_improve_between_30_and_60_s() {
    let early = run(30.0, None, true);
    let later = run(60.0, None, true);
    report("noise-free, 30 s", &early);
    report("noise-free, 60 s", &later);
    assert!(later.d0_error_mm < early.d0_error_mm);
    assert!(later.d1_error_mm < early.d1_error_mm);
    assert!(later.mu0_error_deg < early.mu0_error_deg);
    assert!((later.c_w - TRUE_C_W).abs() < (early.c_w - TRUE_C_W).abs());
}
