//! A 120 s simulation of the closed-chain TAWE plant (docs/models/tawe.md#plant): constrained forward
//! dynamics with Lagrange multipliers, the exact velocity product and the reference's soft
//! constraint (Baumgarte, stiffness 100), classical RK4 at 500 Hz, the two servos driven by
//! sinusoidal torques. The constraint residual must stay below 1e-6 over the whole run.

mod tawe_common;

use iorac_dynamics::*;
use tawe_common::*;

const STEP: f64 = 1.0 / 500.0;
const DURATION: f64 = 120.0;

/// Servo torques u3, u4 (N m) on joints w1, w2 (docs/estimators.md: generalized force u3 on q_w1,
/// u4 on q_w2).
fn servo_torques(t: f64) -> [f64; 2] {
    use std::f64::consts::PI;
    [
        0.15 * (2.0 * PI * 0.3 * t).sin(),
        0.15 * (2.0 * PI * 0.45 * t + 1.0).sin(),
    ]
}

struct Plant {
    cm: iorac_dynamics::model_file::ConstrainedModel,
    data: Data,
    cdata: ConstraintData,
    settings: ConstrainedDynamicsSettings,
    w1: usize,
    w2: usize,
    tau: Vec<f64>,
}

impl Plant {
    /// xdot = (qdot, qddot) at time t.
    fn derivative(&mut self, t: f64, x: &[f64], out: &mut [f64]) {
        let n = self.cm.model.nq();
        let (q, qd) = x.split_at(n);
        let u = servo_torques(t);
        self.tau.iter_mut().for_each(|v| *v = 0.0);
        self.tau[self.w1] = u[0];
        self.tau[self.w2] = u[1];
        let qdd = constrained_forward_dynamics(
            &self.cm.model,
            &self.cm.constraints,
            &mut self.data,
            &mut self.cdata,
            q,
            qd,
            &self.tau,
            &self.settings,
        )
        .expect("constrained forward dynamics");
        out[..n].copy_from_slice(qd);
        out[n..].copy_from_slice(qdd.as_slice());
    }
}

/// Maxima over a run: constraint residual, velocity residual |J qdot|, |q_RUD|, |q_FE|.
struct RunStats {
    residual: f64,
    velocity_residual: f64,
    rud: f64,
    fe: f64,
}

fn simulate(duration: f64, velocity_product: VelocityProduct) -> RunStats {
    let cm = plant();
    let model = cm.model.clone();
    let n = model.nq();
    let reduction = cm.reduction().unwrap();
    let mut rd = ReducedData::new(&model, &reduction);
    let (q0, qd0) = consistent(&model, &reduction, &mut rd, [0.1, -0.2], [0.5, -1.0]).unwrap();
    let mut plant = Plant {
        data: Data::new(&model),
        cdata: ConstraintData::new(&model, &cm.constraints),
        settings: ConstrainedDynamicsSettings {
            stabilisation: Stabilisation::soft(100.0),
            velocity_product,
        },
        w1: model.coordinate_index("w1").unwrap(),
        w2: model.coordinate_index("w2").unwrap(),
        tau: vec![0.0; n],
        cm,
    };
    let mut x: Vec<f64> = q0.iter().chain(&qd0).copied().collect();
    let mut k = vec![vec![0.0; 2 * n]; 4];
    let mut tmp = vec![0.0; 2 * n];
    let steps = (duration / STEP).round() as usize;
    let mut stats = RunStats {
        residual: 0.0,
        velocity_residual: 0.0,
        rud: 0.0,
        fe: 0.0,
    };
    let (rud, fe) = (reduction.independent()[0], reduction.independent()[1]);
    for i in 0..steps {
        let t = i as f64 * STEP;
        // Classical RK4, inputs evaluated at the stage times.
        for stage in 0..4 {
            let (dt, weight) = match stage {
                0 => (0.0, 0.0),
                1 | 2 => (0.5 * STEP, 0.5 * STEP),
                _ => (STEP, STEP),
            };
            for j in 0..2 * n {
                tmp[j] = if stage == 0 {
                    x[j]
                } else {
                    x[j] + weight * k[stage - 1][j]
                };
            }
            plant.derivative(t + dt, &tmp, &mut k[stage]);
        }
        for j in 0..2 * n {
            x[j] += STEP / 6.0 * (k[0][j] + 2.0 * k[1][j] + 2.0 * k[2][j] + k[3][j]);
        }
        assert!(x.iter().all(|v| v.is_finite()), "state diverged at t = {t}");
        let (q, qd) = x.split_at(n);
        let set = &plant.cm.constraints;
        let r = set
            .residual_norm(&model, &mut plant.data, &mut plant.cdata, q)
            .unwrap();
        let j = set
            .jacobian(&model, &mut plant.data, &mut plant.cdata, q)
            .unwrap();
        let jqd = (j * nalgebra::DVector::from_column_slice(qd)).amax();
        stats.residual = stats.residual.max(r);
        stats.velocity_residual = stats.velocity_residual.max(jqd);
        stats.rud = stats.rud.max(q[rud].abs());
        stats.fe = stats.fe.max(q[fe].abs());
    }
    stats
}

#[test]
fn closed_chain_stays_closed_for_120_s() {
    let s = simulate(DURATION, VelocityProduct::Exact);
    println!(
        "120 s RK4 at 500 Hz: max |r| = {:.3e}, max |J qdot| = {:.3e}, max |q_RUD| = {:.3} rad, \
         max |q_FE| = {:.3} rad",
        s.residual, s.velocity_residual, s.rud, s.fe
    );
    assert!(
        s.residual < 1e-6,
        "constraint residual reached {:e}",
        s.residual
    );
    // The servos really move the wrist (the test is not trivially at rest).
    assert!(
        s.fe > 0.05 && s.rud > 0.02,
        "wrist hardly moved: {} {}",
        s.rud,
        s.fe
    );
}

/// With the reference's doubled velocity product (departure TAWE-D1) the soft term only bounds the
/// drift: over 10 s the residual is orders of magnitude larger than with the exact term
/// (docs/estimators.md reports 1.2e-4 m along the reference's closed-loop run).
#[test]
fn reference_velocity_product_drifts() {
    let exact = simulate(10.0, VelocityProduct::Exact);
    let reference = simulate(10.0, VelocityProduct::Reference);
    println!(
        "10 s: max |r| exact kappa {:.3e}, reference kappa (TAWE-D1) {:.3e}",
        exact.residual, reference.residual
    );
    assert!(reference.residual > 100.0 * exact.residual);
    assert!(reference.residual < 1e-2, "bounded by the soft term");
}
