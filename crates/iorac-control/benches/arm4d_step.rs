//! Criterion benchmark of one Arm4D IO-RAC control update (paper Eqs. 14-15,
//! docs/experiments.md#controller): the controller_both model (both uncertain bodies, 14 parameters), evaluation of the
//! feed-forward `J_p^T p_hat + u_f`, the regressor `J_p`, the feedback `u_b`, the motor
//! command and the Euler adaptation step, for the skew-consistent (Christoffel) controller
//! and the authors' forward-difference form. The same Christoffel step behind the safety
//! supervisor with both bodies projected onto their physical sets (plain next to it in one
//! run), once with the estimate inside the sets (the projection only checks) and once with
//! it on the boundary so that the active-set solver runs at every step. Also the plant's
//! forward dynamics (4 per RK4 step of the simulator) for the simulation budget, and the
//! cost of one rigid-body (LMI) projection and one natural-law step.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use iorac_control::{
    supervised_step, AdaptationConfig, AntiWindup, AnyPlant, AxisBox, BlockLaw, Controller,
    CoriolisMode, JointLimits, Measurement, PhysicalSet, Reference, SafeState, Supervisor,
    SupervisorConfig, Watchdog,
};
use iorac_dynamics::{forward_dynamics, Data, Factorisation};

#[path = "../examples/shared/arm4d_setup.rs"]
mod arm4d_setup;
use arm4d_setup::{blocks, controller, model, Q, QDOT, R, RDDOT, RDOT};

/// Projection onto mass >= 0.5 kg, the triangle inequalities and a centre-of-mass box around
/// each body (paper Table I: d1 = (-5.6, 83, -2.7) mm, d2 = (93.6, 174.6, -3.1) mm).
fn projected(c: Controller<AnyPlant>) -> Controller<AnyPlant> {
    let m = model("controller_both.toml");
    let set = |lower: [f64; 3], upper: [f64; 3]| {
        BlockLaw::Projection(PhysicalSet::PaperBody {
            minimum_mass: 0.5,
            centre_of_mass: Some(AxisBox { lower, upper }),
        })
    };
    c.with_adaptation(
        &m,
        &blocks(&m),
        AdaptationConfig {
            laws: vec![
                set([-0.1, -0.05, -0.1], [0.1, 0.25, 0.1]),
                set([-0.05, 0.0, -0.1], [0.25, 0.35, 0.1]),
            ],
            anti_windup: AntiWindup::Pause,
            ..AdaptationConfig::default()
        },
    )
    .expect("projection")
}

/// Torque 150 N m, 2000 N m/s, soft range +-3 rad, 5 rad/s (k_position 5 1/s, k_velocity
/// 50 N m s/rad: the bounds stay clear of the commanded torque at the benchmark state),
/// watchdog 10 ms, damping brake.
fn supervisor() -> Supervisor {
    let joints = (0..4)
        .map(|c| {
            let mut l =
                JointLimits::from_urdf_limit(c, Some(-3.1), Some(3.1), Some(150.0), Some(5.0), 0.1);
            l.torque_rate_limit = Some(2000.0);
            l.position_gain = 5.0;
            l.velocity_gain = 50.0;
            l.brake_damping = 2.0;
            l
        })
        .collect();
    Supervisor::new(
        SupervisorConfig {
            joints,
            watchdog: Watchdog {
                max_measurement_age: Some(0.01),
                require_time_advance: true,
            },
            safe_state: SafeState::DampingBrake,
            ..SupervisorConfig::default()
        },
        4,
    )
    .expect("supervisor")
}

fn bench(c: &mut Criterion) {
    let (q, qd, r, rd, rdd) = (Q, QDOT, R, RDOT, RDDOT);
    for (label, mode) in [
        (
            "arm4d_iorac_step_christoffel",
            CoriolisMode::Exact(Factorisation::Christoffel),
        ),
        (
            "arm4d_iorac_step_reference_fd",
            CoriolisMode::Reference { fd_step: 0.002 },
        ),
    ] {
        let mut ctl = controller(mode);
        c.bench_function(label, |b| {
            b.iter(|| {
                let out = ctl
                    .step(0.1, black_box(&q), black_box(&qd), &r, &rd, &rdd, 0.004)
                    .expect("step");
                black_box(out.u[0]);
            })
        });
    }
    // plain and projection + supervisor in one run; both start every step from the same
    // estimate (inside the sets), so that the fixed benchmark state does not drift the
    // estimate onto a boundary
    let mut plain = controller(CoriolisMode::Exact(Factorisation::Christoffel));
    let start = plain.p_hat().clone();
    c.bench_function("arm4d_iorac_step_plain", |b| {
        b.iter(|| {
            plain.set_p_hat(start.as_slice()).expect("estimate");
            let out = plain
                .step(0.1, black_box(&q), black_box(&qd), &r, &rd, &rdd, 0.004)
                .expect("step");
            black_box(out.u[0]);
        })
    });
    let mut safe = projected(controller(CoriolisMode::Exact(Factorisation::Christoffel)));
    let mut guard = supervisor();
    let mut torque = [0.0; 4];
    let mut t = 0.0;
    let reference = Reference {
        r: &r,
        rdot: &rd,
        rddot: &rdd,
    };
    assert!(safe
        .adaptation()
        .projection()
        .expect("projection")
        .set()
        .contains(start.as_slice()));
    // the first periods ramp the torque up from zero (rate limit, adaptation paused); the
    // benchmark starts after them
    let supervised = |controller: &mut Controller<AnyPlant>, guard: &mut Supervisor, t: f64| {
        let m = Measurement {
            t,
            measured_at: t,
            q: &q,
            qdot: &qd,
            constraint_residual: None,
        };
        supervised_step(controller, guard, &m, &reference, 0.004, &mut [0.0; 4]).map(|_| ())
    };
    for _ in 0..50 {
        t += 0.004;
        safe.set_p_hat(start.as_slice()).expect("estimate");
        supervised(&mut safe, &mut guard, t).expect("step");
    }
    let ramp = guard.counts().clone();
    let paused = safe.adaptation().statistics().paused_steps;
    c.bench_function("arm4d_iorac_step_projection_supervisor", |b| {
        b.iter(|| {
            safe.set_p_hat(start.as_slice()).expect("estimate");
            t += 0.004;
            let m = Measurement {
                t,
                measured_at: t,
                q: black_box(&q),
                qdot: black_box(&qd),
                constraint_residual: None,
            };
            let s = supervised_step(&mut safe, &mut guard, &m, &reference, 0.004, &mut torque)
                .expect("step");
            black_box(s.applied()[0]);
        })
    });
    // an estimate outside both sets (body 1 below its minimum mass, body 2's moments
    // violating the triangle inequality), set before each step: the projection solves for
    // both bodies at every step (worst case)
    let mut active = projected(controller(CoriolisMode::Exact(Factorisation::Christoffel)));
    let boundary = [
        0.3, 0.1, 0.05, 0.15, 0.1, 0.2, 0.1, 4.0, 0.8, 0.2, 1.3, -0.2, 1.6, 0.6,
    ];
    active.set_p_hat(&boundary).expect("estimate");
    active
        .step(0.1, &q, &qd, &r, &rd, &rdd, 0.004)
        .expect("step");
    assert!(
        active
            .adaptation()
            .projection_statistics()
            .iter()
            .all(|s| s.moved_steps == 1),
        "the estimate should be projected"
    );
    // after the ramp the supervisor only checked: no limit acted, no safe state, no pause
    assert_eq!(guard.counts().safe_state_periods, 0);
    for kind in iorac_control::JointIntervention::ALL {
        assert_eq!(
            guard.counts().total(kind),
            ramp.total(kind),
            "{} acted",
            kind.name()
        );
    }
    assert_eq!(safe.adaptation().statistics().paused_steps, paused);
    let mut guard = supervisor();
    c.bench_function("arm4d_iorac_step_projection_active_supervisor", |b| {
        b.iter(|| {
            t += 0.004;
            active.set_p_hat(&boundary).expect("estimate");
            let m = Measurement {
                t,
                measured_at: t,
                q: black_box(&q),
                qdot: black_box(&qd),
                constraint_residual: None,
            };
            let s = supervised_step(&mut active, &mut guard, &m, &reference, 0.004, &mut torque)
                .expect("step");
            black_box(s.applied()[0]);
        })
    });
    let plant = model("plant.toml");
    let mut data = Data::new(&plant);
    let tau = [70.0, 5.0, -6.0, -7.0];
    c.bench_function("arm4d_plant_forward_dynamics", |b| {
        b.iter(|| {
            let qdd = forward_dynamics(&plant, &mut data, black_box(&q), black_box(&qd), &tau)
                .expect("fd");
            black_box(qdd[0]);
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
