//! Paper Eq. (17) along a closed-loop run: with the plant inside the model class (Fig. 2
//! setting: the controller's model with p = p_true is the plant), no disturbance and the
//! skew-consistent (Christoffel) controller, the Lyapunov function
//! `V = 1/2 xi^T M xi + 1/2 eps^T K3 eps + 1/2 p_tilde^T Gamma p_tilde` (true plant M,
//! p_tilde = p_hat - p_true) never increases between control instants beyond the
//! discretisation error of the sampled controller.
//!
//! In continuous time `Vdot = -D`, `D = c1 xi^T R^-1 xi - eps^T K3 xi + eps^T K3 K1 eps > 0`.
//! The sampled loop differs in three ways over one control period T = t_{k+1} - t_k (derived
//! from `M xi_dot + C xi = J_p^T p_tilde + u_b + delta`, delta = held torque minus the torque
//! the controller would compute at t):
//! 1. Euler adaptation: the Gamma term changes by exactly
//!    `-T p_tilde^T J_p xi + 1/2 T^2 |J_p xi|^2_{Gamma^-1}` (the second part is >= 0);
//! 2. zero-order hold: `|int xi^T delta dt| <= 1/2 T max|xi| |u_{k+1} - u_k|` (delta grows
//!    about linearly from 0 to the change of the command over the period);
//! 3. the cross term `int xi^T J_p^T p_tilde dt` vs its sample `T (J_p xi)_k^T p_tilde`:
//!    `<= 1/2 T |p_tilde| |(J_p xi)_{k+1} - (J_p xi)_k|`.
//!
//! The tolerance per period is the sum of these three bounds, each doubled (the secant
//! estimates of the rates can be below their maximum over the period): all O(T^2), while
//! the decrease `int D dt` is O(T). The test checks at every period `V_{k+1} - V_k <= tol_k`
//! and the two-sided `|V_{k+1} - V_k + T (D_k + D_{k+1})/2| <= tol_k` (the sampled loop
//! follows Eq. 17's derivative), and that this residual shrinks like T^2 when the rates are
//! doubled. (At the paper's 500/250 Hz, V measured decreases at every period: the
//! dissipation dominates the discretisation terms.)

use std::path::PathBuf;

use iorac_control::monitor::lyapunov;
use iorac_control::ControlOutput;
use iorac_dynamics::{inertia_matrix, Data};
use iorac_sim::runner::{ControlObserver, Simulation};
use iorac_sim::scenario::file::FactorisationSpec;
use iorac_sim::scenario::{compile, parse, RunDescription};
use nalgebra::{DMatrix, DVector};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// The fixture's Fig. 2 setting with the Christoffel controller for `duration` s at
/// `sim_rate` / `sim_rate / 2` Hz.
fn scenario(duration: f64, sim_rate: f64) -> RunDescription {
    let path = data("fixture_body2.toml");
    let text = std::fs::read_to_string(&path).expect("scenario present");
    let mut file = parse(&text, "fixture_body2.toml").expect("scenario parses");
    file.controller.factorisation = FactorisationSpec::Christoffel;
    file.controller.fd_step = None;
    file.timing.duration_s = duration;
    file.timing.sim_rate_hz = sim_rate;
    file.timing.control_rate_hz = sim_rate / 2.0;
    compile(file, &path, &text, None).expect("scenario is valid")
}

/// Per control instant: eps, xi, u, J_p xi and p_hat used.
struct Samples {
    eps: Vec<DVector<f64>>,
    xi: Vec<DVector<f64>>,
    u: Vec<DVector<f64>>,
    jp_xi: Vec<DVector<f64>>,
    p_used: Vec<DVector<f64>>,
    q: Vec<Vec<f64>>,
    last_p: DVector<f64>,
}

impl ControlObserver for Samples {
    fn control_instant(
        &mut self,
        _n: usize,
        _t: f64,
        q: &[f64],
        _qdot: &[f64],
        out: &ControlOutput,
        p_next: &DVector<f64>,
    ) {
        self.eps.push(out.eps.clone());
        self.xi.push(out.xi.clone());
        self.u.push(out.u.clone());
        self.jp_xi.push(&out.jp * &out.xi);
        self.p_used.push(self.last_p.clone());
        self.q.push(q.to_vec());
        self.last_p = p_next.clone();
    }
}

struct Result {
    /// Periods with Delta V > tol.
    upper_failures: usize,
    /// Periods with |Delta V + int D dt| > tol.
    two_sided_failures: usize,
    /// Largest |Delta V + T (D_k + D_{k+1})/2| / tol over the periods.
    max_residual_ratio: f64,
    /// Largest |Delta V + T (D_k + D_{k+1})/2|.
    max_residual: f64,
    violations: usize,
    periods: usize,
    max_violation: f64,
    max_ratio: f64,
    total_tolerance: f64,
    decrease: f64,
}

/// Runs and checks; `true_scale` multiplies the p_true used in V (1 = the real one).
fn analyse(duration: f64, sim_rate: f64, true_scale: f64) -> Result {
    let sc = scenario(duration, sim_rate);
    let mut obs = Samples {
        eps: Vec::new(),
        xi: Vec::new(),
        u: Vec::new(),
        jp_xi: Vec::new(),
        p_used: Vec::new(),
        q: Vec::new(),
        last_p: DVector::from_column_slice(&sc.controller.p_hat0),
    };
    let mut sim = Simulation::new(&sc, 0, None).expect("simulation");
    sim.run(Some(&mut obs), &mut |_, _| {}).expect("run");
    let gains = sim.stage().controller().gains().clone();
    let gamma_inv = &gains.gamma_inv;
    let p_true = DVector::from_column_slice(&sc.controller.p_true) * true_scale;
    let mut data = Data::new(&sc.plant.model);
    let period = sc.timing.control_every as f64 / sc.timing.sim_rate_hz;
    let n = obs.xi.len();
    let v: Vec<f64> = (0..n)
        .map(|k| {
            let m: DMatrix<f64> = inertia_matrix(&sc.plant.model, &mut data, &obs.q[k])
                .expect("M")
                .clone();
            let p_tilde = &obs.p_used[k] - &p_true;
            lyapunov(&gains, &m, &obs.eps[k], &obs.xi[k], &p_tilde).expect("Gamma invertible")
        })
        .collect();
    let r_inv = gains.r_inverse();
    let dissipation = |k: usize| -> f64 {
        let (e, x) = (&obs.eps[k], &obs.xi[k]);
        gains.c1 * x.dot(&(&r_inv * x)) - e.dot(&(&gains.k3 * x))
            + e.dot(&(&gains.k3 * (&gains.k1 * e)))
    };
    let mut out = Result {
        upper_failures: 0,
        two_sided_failures: 0,
        max_residual_ratio: 0.0,
        max_residual: 0.0,
        violations: 0,
        periods: n - 1,
        max_violation: 0.0,
        max_ratio: 0.0,
        total_tolerance: 0.0,
        decrease: v[0] - v[n - 1],
    };
    for k in 0..n - 1 {
        let dv = v[k + 1] - v[k];
        let y = &obs.jp_xi[k];
        let euler = 0.5 * period * period * y.dot(&(gamma_inv * y));
        let xi_max = obs.xi[k].norm().max(obs.xi[k + 1].norm());
        let hold = 0.5 * period * xi_max * (&obs.u[k + 1] - &obs.u[k]).norm();
        let p_tilde = (&obs.p_used[k] - &p_true).norm();
        let cross = 0.5 * period * p_tilde * (&obs.jp_xi[k + 1] - y).norm();
        let tol = 2.0 * (euler + hold + cross);
        out.total_tolerance += tol;
        if dv > 0.0 {
            out.violations += 1;
            out.max_violation = out.max_violation.max(dv);
            out.max_ratio = out.max_ratio.max(dv / tol);
        }
        if dv > tol {
            out.upper_failures += 1;
        }
        // Two-sided: Delta V equals the continuous-time decrease -int D dt (trapezoid) up to
        // the same discretisation terms.
        let residual = (dv + 0.5 * period * (dissipation(k) + dissipation(k + 1))).abs();
        out.max_residual = out.max_residual.max(residual);
        out.max_residual_ratio = out.max_residual_ratio.max(residual / tol);
        if residual > tol {
            out.two_sided_failures += 1;
        }
    }
    out
}

#[test]
fn lyapunov_function_does_not_increase_beyond_discretisation_error() {
    let r = analyse(20.0, 500.0, 1.0);
    println!(
        "500/250 Hz, 20 s: {} of {} periods with V increasing (max increase {:.3e}, max increase/tolerance {:.3}); V decreases by {:.4e} in total; sum of tolerances {:.3e}",
        r.violations, r.periods, r.max_violation, r.max_ratio, r.decrease, r.total_tolerance
    );
    println!(
        "|Delta V + int D dt|: max {:.3e}, max relative to the tolerance {:.3}",
        r.max_residual, r.max_residual_ratio
    );
    assert_eq!(r.upper_failures, 0, "V increased beyond the tolerance");
    assert_eq!(
        r.two_sided_failures, 0,
        "Delta V departs from -int D dt beyond the tolerance"
    );
    assert!(r.decrease > 0.0);
}

#[test]
fn discretisation_residual_shrinks_like_the_square_of_the_period() {
    let coarse = analyse(5.0, 500.0, 1.0);
    let fine = analyse(5.0, 1000.0, 1.0);
    assert_eq!(coarse.two_sided_failures + fine.two_sided_failures, 0);
    let ratio = coarse.max_residual / fine.max_residual;
    println!(
        "max |Delta V + int D dt| over 5 s: T = 4 ms {:.3e}, T = 2 ms {:.3e}, ratio {ratio:.2} (O(T^2) per period: 4); relative to the tolerance {:.3} / {:.3}",
        coarse.max_residual, fine.max_residual, coarse.max_residual_ratio, fine.max_residual_ratio
    );
    assert!(
        (3.0..5.5).contains(&ratio),
        "the residual should scale like T^2, ratio {ratio}"
    );
}

#[test]
fn the_two_sided_check_detects_a_wrong_true_parameter_vector() {
    // With p_true off by 2 % V is not the Lyapunov function of the loop: Delta V picks up
    // the term xi^T J_p^T (p_true - p_used_in_V) and the check must fail somewhere.
    let r = analyse(20.0, 500.0, 1.02);
    println!(
        "p_true x 1.02: {} of {} periods fail the two-sided check",
        r.two_sided_failures, r.periods
    );
    assert!(r.two_sided_failures > 0);
}
