//! Paper Eq. (17) along a closed loop with the projection law: the plant is the controller's
//! own model class (the Arm4D Fig. 2 controller model with the forearm's true parameters,
//! simulated here by RK4 on `M(q, p) qddot = u - C(q, qdot) qdot - h(q, qdot)` from the plant
//! view itself), no disturbance, the skew-consistent controller, the forearm's estimate
//! started at zero and projected onto its physical set. The Lyapunov function
//! `V = ½ xi^T M xi + ½ eps^T K3 eps + ½ p_tilde^T Gamma p_tilde` never increases between
//! control instants beyond the discretisation terms of the sampled loop (the same per-period
//! tolerance as the simulator's Lyapunov test: Euler adaptation `½ T^2 |J_p xi|^2_Gamma^-1`,
//! zero-order hold `½ T max|xi| |u_{k+1} - u_k|`, sampled cross term
//! `½ T |p_tilde| |(J_p xi)_{k+1} - (J_p xi)_k|`, each doubled), and the projection never raises
//! the parameter term above that of the unprojected Euler update. A set that excludes the
//! true parameters breaks the second property (the check can fail).

use std::path::PathBuf;

use iorac_control::monitor::lyapunov;
use iorac_control::{
    AdaptationConfig, BlockLaw, Controller, CoriolisMode, Feedback, Gains, ParameterBlock,
    ParameterSet, PhysicalSet, PlantModel, TreePlant,
};
use iorac_dynamics::model_file::load_model_file;
use iorac_dynamics::Factorisation;
use nalgebra::{DMatrix, DVector};

/// The forearm's true parameters in the controller model's form (paper Table I).
const P_TRUE: [f64; 7] = [
    4.5045,
    0.87233067625,
    0.18046539550000001,
    1.0314239787500001,
    -0.23973783138190252,
    1.655625044775672,
    0.6495358936062304,
];
const GAMMA_INV: [f64; 7] = [2.0, 0.2, 0.2, 0.2, 2.0, 2.0, 2.0];
const Q0: [f64; 4] = [
    std::f64::consts::FRAC_PI_6,
    -std::f64::consts::FRAC_PI_3,
    -std::f64::consts::FRAC_PI_4,
    std::f64::consts::FRAC_PI_3,
];

fn plant_view() -> (iorac_dynamics::Model, ParameterBlock, TreePlant) {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/arm4d/controller_body2.toml");
    let model = load_model_file(&path).expect("Arm4D controller model");
    let block = ParameterBlock::PaperBody {
        name: "forearm".into(),
        body: model.body_index("forearm").unwrap(),
        vertices: [1, 2, 3, 4].map(|j| model.frame_index(&format!("Link4Tetra{j}")).unwrap()),
    };
    let view = TreePlant::new(
        model.clone(),
        vec![block.clone()],
        CoriolisMode::Exact(Factorisation::Christoffel),
        DMatrix::identity(4, 4),
    )
    .unwrap();
    (model, block, view)
}

fn gains() -> Gains {
    Gains {
        k1: DMatrix::identity(4, 4) * 4.0,
        k2: DMatrix::identity(4, 4) * 0.25,
        k3: DMatrix::identity(4, 4) * 2.0,
        c1: 4.0,
        c2: 2.0,
        jw: DMatrix::identity(4, 4),
        gamma_inv: DMatrix::from_diagonal(&DVector::from_column_slice(&GAMMA_INV)),
    }
}

/// Reference: q0 plus three harmonics per joint, 0.2-0.4 Hz.
fn reference(t: f64) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let (mut r, mut rd, mut rdd) = (Q0, [0.0; 4], [0.0; 4]);
    for j in 0..4 {
        for (i, f) in [0.2, 0.31, 0.4].iter().enumerate() {
            let w = std::f64::consts::TAU * f;
            let a = 0.12 * (1.0 + 0.3 * i as f64) * if j == 2 { 0.5 } else { 1.0 };
            let phase = 0.7 * (i + j) as f64;
            r[j] += a * ((w * t + phase).sin() - phase.sin());
            rd[j] += a * w * (w * t + phase).cos();
            rdd[j] -= a * w * w * (w * t + phase).sin();
        }
    }
    (r, rd, rdd)
}

/// The model-class plant: `qddot = M(q, p)^-1 (u - C qdot - h)`, `C qdot + h` from the plant
/// view with `zeta = qdot`, `zeta_dot = 0`.
struct Plant {
    view: TreePlant,
    bias: DVector<f64>,
    jp: DMatrix<f64>,
    inertia: DMatrix<f64>,
}

impl Plant {
    fn acceleration(&mut self, t: f64, q: &[f64], qd: &[f64], u: &[f64]) -> [f64; 4] {
        self.view
            .evaluate(
                t,
                q,
                qd,
                qd,
                &[0.0; 4],
                &P_TRUE,
                &mut self.bias,
                &mut self.jp,
            )
            .unwrap();
        self.view
            .inertia_matrix_at(q, &P_TRUE, &mut self.inertia)
            .unwrap();
        let rhs = DVector::from_iterator(4, (0..4).map(|i| u[i] - self.bias[i]));
        let a = self.inertia.clone().cholesky().unwrap().solve(&rhs);
        [a[0], a[1], a[2], a[3]]
    }
    fn inertia(&mut self, q: &[f64]) -> DMatrix<f64> {
        self.view
            .inertia_matrix_at(q, &P_TRUE, &mut self.inertia)
            .unwrap();
        self.inertia.clone()
    }
}

/// Per control instant: xi, the held torque, J_p xi and |p_tilde| of the estimate used.
struct Sample {
    xi: DVector<f64>,
    u: DVector<f64>,
    jp_xi: DVector<f64>,
    p_tilde_norm: f64,
}

struct Outcome {
    periods: usize,
    upper_failures: usize,
    increases: usize,
    decrease: f64,
    projection_rises: usize,
    projected_steps: u64,
    invalid_samples: usize,
}

fn run(set: PhysicalSet, duration: f64, projected: bool) -> Outcome {
    let (model, block, view) = plant_view();
    let gains = gains();
    let mut controller = Controller::new(
        view.clone(),
        gains.clone(),
        Feedback::IoRac,
        &[0.0; 7],
        vec![true; 7],
    )
    .unwrap()
    .with_adaptation(
        &model,
        std::slice::from_ref(&block),
        AdaptationConfig {
            laws: vec![if projected {
                BlockLaw::Projection(set.clone())
            } else {
                BlockLaw::Gradient
            }],
            ..AdaptationConfig::default()
        },
    )
    .unwrap();
    let physical = ParameterSet::new(&model, std::slice::from_ref(&block), &[set]).unwrap();
    let mut plant = Plant {
        view,
        bias: DVector::zeros(4),
        jp: DMatrix::zeros(7, 4),
        inertia: DMatrix::zeros(4, 4),
    };
    let (h, every) = (0.002, 2);
    let period = h * every as f64;
    let steps = (duration / h).round() as usize;
    let gamma = DMatrix::from_diagonal(&DVector::from_iterator(
        7,
        GAMMA_INV.iter().map(|g| 1.0 / g),
    ));
    let p_true = DVector::from_column_slice(&P_TRUE);
    let (mut q, mut qd) = (Q0, [0.0; 4]);
    let mut u = [0.0; 4];
    // per control instant
    let mut v = Vec::new();
    let mut samples: Vec<Sample> = Vec::new();
    let mut projection_rises = 0;
    let mut invalid_samples = 0;
    for n in 0..steps {
        let t = n as f64 * h;
        if n % every == 0 {
            let (r, rd, rdd) = reference(t);
            let p_used = controller.p_hat().clone();
            if !physical.contains(p_used.as_slice()) {
                invalid_samples += 1;
            }
            let out = controller.command(t, &q, &qd, &r, &rd, &rdd).unwrap();
            let jp_xi = &out.jp * &out.xi;
            let (eps, xi) = (out.eps.clone(), out.xi.clone());
            u.copy_from_slice(out.u.as_slice());
            let m = plant.inertia(&q);
            let p_tilde = &p_used - &p_true;
            v.push(lyapunov(&gains, &m, &eps, &xi, &p_tilde).unwrap());
            let p_tilde_norm = p_tilde.norm();
            samples.push(Sample {
                xi,
                u: DVector::from_column_slice(&u),
                jp_xi: jp_xi.clone(),
                p_tilde_norm,
            });
            controller.adapt(period, None).unwrap();
            // the unprojected Euler update and its parameter term
            let y = DVector::from_iterator(
                7,
                (0..7).map(|i| p_used[i] - period * GAMMA_INV[i] * jp_xi[i]),
            );
            let term = |p: &DVector<f64>| 0.5 * (p - &p_true).dot(&(&gamma * (p - &p_true)));
            if term(controller.p_hat()) > term(&y) {
                projection_rises += 1;
            }
        }
        // RK4 with the held torque
        let f = |plant: &mut Plant, t: f64, q: &[f64; 4], qd: &[f64; 4]| {
            plant.acceleration(t, q, qd, &u)
        };
        let add = |a: &[f64; 4], b: &[f64; 4], s: f64| {
            std::array::from_fn::<f64, 4, _>(|i| a[i] + s * b[i])
        };
        let k1q = qd;
        let k1v = f(&mut plant, t, &q, &qd);
        let (q2, v2) = (add(&q, &k1q, 0.5 * h), add(&qd, &k1v, 0.5 * h));
        let k2v = f(&mut plant, t + 0.5 * h, &q2, &v2);
        let (q3, v3) = (add(&q, &v2, 0.5 * h), add(&qd, &k2v, 0.5 * h));
        let k3v = f(&mut plant, t + 0.5 * h, &q3, &v3);
        let (q4, v4) = (add(&q, &v3, h), add(&qd, &k3v, h));
        let k4v = f(&mut plant, t + h, &q4, &v4);
        for i in 0..4 {
            q[i] += h / 6.0 * (k1q[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            qd[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
        }
    }
    let gamma_inv = &gains.gamma_inv;
    let mut upper_failures = 0;
    let mut increases = 0;
    for k in 0..v.len() - 1 {
        let dv = v[k + 1] - v[k];
        let (a, b) = (&samples[k], &samples[k + 1]);
        let y = &a.jp_xi;
        let euler = 0.5 * period * period * y.dot(&(gamma_inv * y));
        let hold = 0.5 * period * a.xi.norm().max(b.xi.norm()) * (&b.u - &a.u).norm();
        let cross = 0.5 * period * a.p_tilde_norm * (&b.jp_xi - y).norm();
        let tol = 2.0 * (euler + hold + cross);
        if dv > 0.0 {
            increases += 1;
        }
        if dv > tol {
            upper_failures += 1;
        }
    }
    Outcome {
        periods: v.len() - 1,
        upper_failures,
        increases,
        decrease: v[0] - v[v.len() - 1],
        projection_rises,
        projected_steps: controller
            .adaptation()
            .projection_statistics()
            .first()
            .map_or(0, |s| s.moved_steps),
        invalid_samples,
    }
}

#[test]
fn lyapunov_function_does_not_increase_with_projection() {
    let set = PhysicalSet::PaperBody {
        minimum_mass: 1.0,
        centre_of_mass: None,
    };
    let o = run(set, 20.0, true);
    println!(
        "20 s, 500/250 Hz: {} periods, V rose in {} (none beyond the tolerance: {} failures), V fell by {:.4e}; projection moved the estimate in {} periods, raised the parameter term in {}; {} invalid samples",
        o.periods, o.increases, o.upper_failures, o.decrease, o.projected_steps, o.projection_rises, o.invalid_samples
    );
    assert!(o.projected_steps > 100, "the projection should be active");
    assert_eq!(o.invalid_samples, 0);
    assert_eq!(o.projection_rises, 0);
    assert_eq!(
        o.upper_failures, 0,
        "V increased beyond the discretisation tolerance"
    );
    assert!(o.decrease > 0.0);
}

#[test]
fn a_set_without_the_true_parameters_can_raise_the_parameter_term() {
    // the true mass 4.5 kg lies below the minimum: projecting onto m >= 6 kg moves the
    // estimate away from p whenever the update lands between 4.5 and 6 kg
    let set = PhysicalSet::PaperBody {
        minimum_mass: 6.0,
        centre_of_mass: None,
    };
    let o = run(set, 5.0, true);
    println!(
        "m >= 6 kg: projection raised the parameter term in {} of {} periods",
        o.projection_rises, o.periods
    );
    assert!(o.projection_rises > 0);
}

#[test]
fn the_plain_law_leaves_the_physical_set_in_the_same_run() {
    let set = PhysicalSet::PaperBody {
        minimum_mass: 0.0,
        centre_of_mass: None,
    };
    let o = run(set, 20.0, false);
    println!(
        "plain law: {} of {} control instants with a physically invalid estimate",
        o.invalid_samples,
        o.periods + 1
    );
    assert!(o.invalid_samples > 0);
}
