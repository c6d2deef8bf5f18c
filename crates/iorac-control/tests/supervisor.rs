//! The safety supervisor in closed loop (a model-class plant simulated by RK4 at 500 Hz,
//! control at 250 Hz): the applied torque never exceeds its limit under saturation, and the
//! rate limit holds; a non-finite, stale or clock-stalled measurement, a controller error or a
//! constraint residual over its limit brings the safe state in the same control period, is
//! counted, and the run goes on; a joint driven towards its limit stays inside the soft range;
//! invalid settings are rejected.
#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use iorac_control::supervisor::{Fault, JointIntervention};
use iorac_control::{
    supervised_step, AdaptationConfig, AntiWindup, BlockLaw, Controller, CoriolisMode, Feedback,
    Gains, JointLimits, Measurement, ParameterBlock, PhysicalSet, Recovery, Reference, SafeState,
    SoftRange, Supervisor, SupervisorConfig, TreePlant, Watchdog,
};
use iorac_dynamics::{BodySpec, Factorisation, Model, ModelBuilder, Pose, SpatialInertia};
use nalgebra::{DMatrix, Matrix3, Vector3};

const H: f64 = 0.002;
const PERIOD: f64 = 0.004;

/// The arm's payload, true values.
fn payload_truth() -> Vec<f64> {
    let mut rng = Rng::new(2);
    random_paper_body(&mut rng).to_vec()
}

fn gains(nq: usize, np: usize) -> Gains {
    common::gains(nq, 4.0, DMatrix::identity(np, np) * 2.0)
}

/// A closed loop: controller, supervisor, model-class plant, state.
struct Rig {
    controller: Controller<TreePlant>,
    supervisor: Supervisor,
    plant: ModelClassPlant,
    q: Vec<f64>,
    qd: Vec<f64>,
    torque: Vec<f64>,
    n: usize,
}

fn arm_rig(config: SupervisorConfig, adaptation: AdaptationConfig) -> Rig {
    let model = arm();
    let blocks = vec![paper_block(&model)];
    let view = common::plant_view(&model, &blocks);
    let controller = Controller::new(
        view.clone(),
        gains(4, 7),
        Feedback::IoRac,
        &[1.0, 0.0, 0.0, 0.0, 0.25, 0.25, 0.25],
        vec![true; 7],
    )
    .unwrap()
    .with_adaptation(&model, &blocks, adaptation)
    .unwrap();
    Rig {
        controller,
        supervisor: Supervisor::new(config, 4).unwrap(),
        plant: ModelClassPlant::new(view, payload_truth()),
        q: vec![0.3, -0.4, 0.5, 0.2],
        qd: vec![0.0; 4],
        torque: vec![0.0; 4],
        n: 0,
    }
}

fn arm_reference(t: f64) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let q0 = [0.3, -0.4, 0.5, 0.2];
    let (mut r, mut rd, mut rdd) = (q0, [0.0; 4], [0.0; 4]);
    for j in 0..4 {
        let w = std::f64::consts::TAU * (0.3 + 0.1 * j as f64);
        let a = 0.6;
        r[j] += a * (w * t).sin();
        rd[j] += a * w * (w * t).cos();
        rdd[j] -= a * w * w * (w * t).sin();
    }
    (r, rd, rdd)
}

impl Rig {
    fn t(&self) -> f64 {
        self.n as f64 * H
    }

    /// One control period (two plant steps); `spoil` may change the measurement
    /// (q, qdot, t, measured_at, residual) and the reference.
    fn period(
        &mut self,
        reference: impl Fn(f64) -> ([f64; 4], [f64; 4], [f64; 4]),
        spoil: impl FnOnce(
            &mut Vec<f64>,
            &mut Vec<f64>,
            &mut f64,
            &mut f64,
            &mut Option<f64>,
            &mut [f64; 4],
        ),
    ) {
        let mut t = self.t();
        let (mut r, rd, rdd) = reference(t);
        let (mut q, mut qd) = (self.q.clone(), self.qd.clone());
        let mut measured_at = t;
        let mut residual = Some(0.0);
        spoil(
            &mut q,
            &mut qd,
            &mut t,
            &mut measured_at,
            &mut residual,
            &mut r,
        );
        let m = Measurement {
            t,
            measured_at,
            q: &q,
            qdot: &qd,
            constraint_residual: residual,
        };
        let refs = Reference {
            r: &r,
            rdot: &rd,
            rddot: &rdd,
        };
        supervised_step(
            &mut self.controller,
            &mut self.supervisor,
            &m,
            &refs,
            PERIOD,
            &mut self.torque,
        )
        .expect("a supervised step never fails on faults");
        for _ in 0..2 {
            let t = self.t();
            self.plant
                .step(t, &mut self.q, &mut self.qd, &self.torque, H);
            self.n += 1;
        }
    }
}

fn limited(torque: f64, rate: Option<f64>) -> JointLimits {
    let mut l = JointLimits::unlimited(0);
    l.torque_limit = Some(torque);
    l.torque_rate_limit = rate;
    l.brake_damping = 2.0;
    l.hold_stiffness = 20.0;
    l
}

fn channels(template: JointLimits) -> Vec<JointLimits> {
    (0..4)
        .map(|c| JointLimits {
            coordinate: c,
            ..template
        })
        .collect()
}

#[test]
fn saturation_bounds_every_applied_torque_and_pauses_the_adaptation() {
    let (limit, rate) = (4.0, 400.0);
    let config = SupervisorConfig {
        joints: channels(limited(limit, Some(rate))),
        ..SupervisorConfig::default()
    };
    let mut rig = arm_rig(
        config,
        AdaptationConfig {
            laws: vec![BlockLaw::Projection(paper_set())],
            anti_windup: AntiWindup::Pause,
            ..AdaptationConfig::default()
        },
    );
    let mut previous = [0.0; 4];
    let mut saturated_periods = 0u64;
    for k in 0..2500 {
        rig.period(arm_reference, |_, _, _, _, _, _| {});
        let s = rig.supervisor.status();
        assert!(!s.is_safe_state(), "period {k}");
        for c in 0..4 {
            let u = rig.torque[c];
            assert!(
                u.abs() <= limit,
                "period {k} channel {c}: |u| = {}",
                u.abs()
            );
            // from zero torque in the first period; round-off of u_prev +- rate T at
            // |u| <= limit
            assert!(
                (u - previous[c]).abs() <= rate * PERIOD + 4.0 * f64::EPSILON * limit,
                "period {k} channel {c}: rate limit {} -> {u}",
                previous[c]
            );
            previous[c] = u;
        }
        if (0..4).any(|c| s.active(c, JointIntervention::TorqueSaturation)) {
            saturated_periods += 1;
        }
    }
    let counts = rig.supervisor.counts();
    let saturations = counts.total(JointIntervention::TorqueSaturation);
    println!(
        "saturation in {saturated_periods} of 2500 periods ({saturations} channel-periods), rate limit {} channel-periods; adaptation paused {} times",
        counts.total(JointIntervention::TorqueRate),
        rig.controller.adaptation().statistics().paused_steps
    );
    assert!(saturated_periods > 100, "the limit should bind");
    assert!(counts.total(JointIntervention::TorqueRate) > 0);
    // every period with a limited command paused the update
    assert!(rig.controller.adaptation().statistics().paused_steps >= saturated_periods);
    assert!(rig.controller.p_hat().iter().all(|v| v.is_finite()));
}

#[test]
fn a_non_finite_measurement_brings_the_safe_state_in_the_same_period_and_the_run_goes_on() {
    let config = SupervisorConfig {
        joints: channels(limited(30.0, None)),
        safe_state: SafeState::DampingBrake,
        recovery: Recovery::AfterValidPeriods(5),
        ..SupervisorConfig::default()
    };
    let mut rig = arm_rig(config, AdaptationConfig::default());
    for _ in 0..200 {
        rig.period(arm_reference, |_, _, _, _, _, _| {});
    }
    let p_before = rig.controller.p_hat().clone();
    let qd_seen = rig.qd.clone();
    rig.period(arm_reference, |_, qd, _, _, _, _| qd[2] = f64::NAN);
    let s = rig.supervisor.status();
    assert!(s.is_safe_state());
    assert_eq!(s.fault(), Some(Fault::NonFiniteMeasurement));
    assert!(s.active(2, JointIntervention::NonFiniteMeasurement));
    // damping brake on the finite channels, zero where the velocity is unknown
    for c in 0..4 {
        let expected = if c == 2 { 0.0 } else { -2.0 * qd_seen[c] };
        assert_eq!(rig.torque[c], expected, "channel {c}");
    }
    assert_eq!(
        rig.controller.p_hat(),
        &p_before,
        "no adaptation on a fault"
    );
    let counts = rig.supervisor.counts();
    assert_eq!(counts.fault(Fault::NonFiniteMeasurement), 1);
    assert_eq!(counts.joint(2, JointIntervention::NonFiniteMeasurement), 1);
    assert_eq!(counts.safe_state_entries, 1);
    // five valid periods in the safe state, then the controller is back
    for k in 0..5 {
        rig.period(arm_reference, |_, _, _, _, _, _| {});
        assert_eq!(
            rig.supervisor.status().is_safe_state(),
            k < 4,
            "recovery period {k}"
        );
    }
    for _ in 0..300 {
        rig.period(arm_reference, |_, _, _, _, _, _| {});
        assert!(!rig.supervisor.status().is_safe_state());
    }
    assert_ne!(rig.controller.p_hat(), &p_before, "adaptation resumed");
    assert_eq!(rig.supervisor.counts().safe_state_periods, 5);
    assert!(rig.q.iter().all(|v| v.is_finite()));
}

#[test]
fn a_stale_measurement_brings_the_latched_safe_state_and_zero_torque() {
    let config = SupervisorConfig {
        joints: channels(limited(30.0, None)),
        watchdog: Watchdog {
            max_measurement_age: Some(0.01),
            require_time_advance: true,
        },
        safe_state: SafeState::ZeroTorque,
        recovery: Recovery::Latch,
        ..SupervisorConfig::default()
    };
    let mut rig = arm_rig(config, AdaptationConfig::default());
    for _ in 0..100 {
        rig.period(arm_reference, |_, _, t, at, _, _| *at = *t - 0.008);
        assert!(!rig.supervisor.status().is_safe_state());
    }
    rig.period(arm_reference, |_, _, t, at, _, _| *at = *t - 0.05);
    assert!(rig.supervisor.status().is_safe_state());
    assert_eq!(
        rig.supervisor.status().fault(),
        Some(Fault::StaleMeasurement)
    );
    assert_eq!(rig.torque, vec![0.0; 4]);
    for _ in 0..50 {
        rig.period(arm_reference, |_, _, _, _, _, _| {});
        assert!(rig.supervisor.status().is_safe_state(), "latched");
        assert_eq!(rig.torque, vec![0.0; 4]);
    }
    let counts = rig.supervisor.counts();
    assert_eq!(counts.fault(Fault::StaleMeasurement), 1);
    assert_eq!(counts.safe_state_periods, 51);
    assert_eq!(counts.periods, 151);
    rig.supervisor.reset();
    rig.period(arm_reference, |_, _, _, _, _, _| {});
    assert!(!rig.supervisor.status().is_safe_state());
}

#[test]
fn clock_controller_and_residual_faults_bring_the_hold_state() {
    let config = SupervisorConfig {
        joints: channels(limited(30.0, None)),
        max_constraint_residual: Some(1e-3),
        safe_state: SafeState::Hold,
        recovery: Recovery::AfterValidPeriods(1),
        ..SupervisorConfig::default()
    };
    let mut rig = arm_rig(config, AdaptationConfig::default());
    type Spoil = Box<dyn Fn(&mut f64, &mut Option<f64>, &mut [f64; 4])>;
    let spoilers: [(Fault, Spoil); 3] = [
        (Fault::ClockNotAdvancing, Box::new(|t, _, _| *t -= PERIOD)),
        (Fault::ControllerError, Box::new(|_, _, r| r[1] = f64::NAN)),
        (
            Fault::ConstraintResidual,
            Box::new(|_, res, _| *res = Some(2e-3)),
        ),
    ];
    for (fault, spoil) in spoilers.iter() {
        for _ in 0..50 {
            rig.period(arm_reference, |_, _, _, _, _, _| {});
        }
        let q_hold = rig.q.clone();
        let qd = rig.qd.clone();
        rig.period(arm_reference, |_, _, t, _, res, r| spoil(t, res, r));
        let s = rig.supervisor.status();
        assert!(s.is_safe_state(), "{fault:?}");
        assert_eq!(s.fault(), Some(*fault));
        // hold about the position at entry: -k (q - q_hold) - d qdot with q = q_hold
        for c in 0..4 {
            assert_eq!(rig.torque[c], -20.0 * (q_hold[c] - q_hold[c]) - 2.0 * qd[c]);
        }
        assert_eq!(rig.supervisor.counts().fault(*fault), 1);
    }
    assert_eq!(rig.supervisor.counts().safe_state_entries, 3);
}

/// One joint about the vertical axis (gravity exerts no torque) with inertia 0.05 kg m^2,
/// or about a horizontal axis with a 1 kg mass 0.1 m off the axis whose weight pulls towards
/// positive angles, `0.981 cos(q)` N m (`with_gravity`).
fn pendulum(with_gravity: bool) -> Model {
    let mut b = ModelBuilder::new();
    let (axis, offset) = if with_gravity {
        (Vector3::x(), -0.1)
    } else {
        (Vector3::z(), 0.1)
    };
    let inertia = SpatialInertia::from_com(
        1.0,
        Vector3::new(0.0, offset, 0.0),
        Matrix3::from_diagonal(&Vector3::new(0.04, 0.04, 0.04)),
    );
    b.add_body(BodySpec::revolute(
        "link",
        None,
        Pose::identity(),
        axis,
        inertia,
    ))
    .unwrap();
    b.build()
}

/// Drives the joint with a reference going well beyond the soft upper limit; returns the
/// largest position seen at any plant step and the position-limit count.
fn drive_to_the_limit(
    with_gravity: bool,
    soft: SoftRange,
    k_position: f64,
    k_velocity: f64,
) -> (f64, u64) {
    let model = pendulum(with_gravity);
    let view = TreePlant::new(
        model,
        Vec::<ParameterBlock>::new(),
        CoriolisMode::Exact(Factorisation::Christoffel),
        DMatrix::identity(1, 1),
    )
    .unwrap();
    let mut controller =
        Controller::new(view.clone(), gains(1, 0), Feedback::IoRac, &[], vec![]).unwrap();
    let mut limits =
        JointLimits::from_urdf_limit(0, Some(-1.0), Some(1.0), Some(20.0), Some(3.0), 0.0);
    limits.soft_range = Some(soft);
    limits.position_gain = k_position;
    limits.velocity_gain = k_velocity;
    let mut supervisor = Supervisor::new(
        SupervisorConfig {
            joints: vec![limits],
            ..SupervisorConfig::default()
        },
        1,
    )
    .unwrap();
    let mut plant = ModelClassPlant::new(view, vec![]);
    let (mut q, mut qd) = (vec![0.0], vec![0.0]);
    let mut torque = vec![0.0];
    let mut highest = f64::NEG_INFINITY;
    for n in 0..5000 {
        let t = n as f64 * H;
        if n % 2 == 0 {
            // a ramp at 1.5 rad/s towards 3 rad, then held
            let (r, rd) = if t < 2.0 { (1.5 * t, 1.5) } else { (3.0, 0.0) };
            let m = Measurement {
                t,
                measured_at: t,
                q: &q,
                qdot: &qd,
                constraint_residual: None,
            };
            supervised_step(
                &mut controller,
                &mut supervisor,
                &m,
                &Reference {
                    r: &[r],
                    rdot: &[rd],
                    rddot: &[0.0],
                },
                PERIOD,
                &mut torque,
            )
            .unwrap();
        }
        plant.step(t, &mut q, &mut qd, &torque, H);
        highest = highest.max(q[0]);
    }
    (
        highest,
        supervisor
            .counts()
            .joint(0, JointIntervention::PositionLimit),
    )
}

#[test]
fn a_joint_driven_towards_its_limit_stays_inside_the_soft_range() {
    // inertia about the axis M = 0.04 + 1 * 0.1^2 = 0.05 kg m^2; k_velocity = 5 >= 4 M
    // k_position = 1 (overdamped)
    let soft = SoftRange {
        lower: -0.8,
        upper: 0.8,
    };
    let (highest, count) = drive_to_the_limit(false, soft, 5.0, 5.0);
    println!("horizontal joint: highest position {highest:.6} rad (soft upper 0.8), position limit active in {count} periods");
    assert!(count > 100);
    assert!(
        highest <= soft.upper,
        "the joint left the soft range: {highest}"
    );
    assert!(
        highest > soft.upper - 0.05,
        "the joint should get close to the limit"
    );
}

#[test]
fn a_constant_torque_towards_the_limit_moves_the_rest_point_by_the_documented_amount() {
    // gravity pushes towards the limit with at most f = m g l = 0.981 N m: the rest point
    // lies at most f / (k_velocity k_position) = 0.981 / 50 = 0.0196 rad beyond the soft
    // limit, inside the hard range (1 rad)
    let soft = SoftRange {
        lower: -0.8,
        upper: 0.8,
    };
    let (k_position, k_velocity) = (5.0, 10.0);
    let (highest, _) = drive_to_the_limit(true, soft, k_position, k_velocity);
    let bound = 1.0 * 9.81 * 0.1 / (k_velocity * k_position);
    println!(
        "joint under gravity: highest position {highest:.6} rad, soft upper 0.8, bound 0.8 + {bound:.4}"
    );
    assert!(
        highest > soft.upper,
        "gravity should push the joint past the soft limit"
    );
    assert!(highest <= soft.upper + bound, "{highest}");
    assert!(highest < 1.0);
}

#[test]
fn invalid_settings_are_rejected_with_what_is_allowed() {
    let err = |joint: JointLimits, safe_state: SafeState, recovery: Recovery| {
        Supervisor::new(
            SupervisorConfig {
                joints: vec![joint],
                safe_state,
                recovery,
                ..SupervisorConfig::default()
            },
            2,
        )
        .unwrap_err()
        .to_string()
    };
    let ok = JointLimits::unlimited(0);
    let e = err(
        JointLimits {
            coordinate: 2,
            ..ok
        },
        SafeState::ZeroTorque,
        Recovery::Latch,
    );
    assert!(
        e.contains("joint 0 coordinate") && e.contains("n_q = 2"),
        "{e}"
    );
    let e = err(
        JointLimits {
            torque_limit: Some(-1.0),
            ..ok
        },
        SafeState::ZeroTorque,
        Recovery::Latch,
    );
    assert!(e.contains("torque_limit") && e.contains("> 0 (N m)"), "{e}");
    let e = err(
        JointLimits {
            soft_range: Some(SoftRange {
                lower: 0.5,
                upper: -0.5,
            }),
            position_gain: 1.0,
            velocity_gain: 1.0,
            ..ok
        },
        SafeState::ZeroTorque,
        Recovery::Latch,
    );
    assert!(
        e.contains("soft_range") && e.contains("lower < upper"),
        "{e}"
    );
    let e = err(
        JointLimits {
            velocity_limit: Some(2.0),
            ..ok
        },
        SafeState::ZeroTorque,
        Recovery::Latch,
    );
    assert!(
        e.contains("velocity_gain") && e.contains("k_velocity > 0"),
        "{e}"
    );
    let e = err(ok, SafeState::Hold, Recovery::Latch);
    assert!(e.contains("hold_stiffness"), "{e}");
    let e = err(ok, SafeState::ZeroTorque, Recovery::AfterValidPeriods(0));
    assert!(e.contains("recovery") && e.contains("at least 1"), "{e}");
    let mut s = Supervisor::new(SupervisorConfig::default(), 2).unwrap();
    let e = s.actuate(None, PERIOD, &mut []).unwrap_err().to_string();
    assert!(e.contains("admit()"), "{e}");
}

#[test]
fn urdf_limits_map_to_torque_velocity_and_soft_range() {
    let l = JointLimits::from_urdf_limit(3, Some(-1.2), Some(0.9), Some(40.0), Some(2.5), 0.1);
    assert_eq!(l.coordinate, 3);
    assert_eq!(l.torque_limit, Some(40.0));
    assert_eq!(l.velocity_limit, Some(2.5));
    let r = l.soft_range.unwrap();
    assert!((r.lower + 1.1).abs() < 1e-15 && (r.upper - 0.8).abs() < 1e-15);
    let open = JointLimits::from_urdf_limit(0, None, Some(1.0), None, None, 0.1);
    assert_eq!(open.soft_range, None);
    let _ = PhysicalSet::Unconstrained;
}
