//! The control step allocates nothing once the controller exists, from the first step on
//! (counting allocator), for every feedback variant and Coriolis mode.

use iorac_control::*;
use iorac_dynamics::{BodySpec, Factorisation, ModelBuilder, Pose, SpatialInertia};
use nalgebra::{DMatrix, DVector, Vector3};

#[global_allocator]
static ALLOCATOR: iorac_testkit::CountingAllocator = iorac_testkit::CountingAllocator;

#[test]
fn control_step_does_not_allocate() {
    let mut b = ModelBuilder::new();
    let inertia =
        SpatialInertia::from_parameters(&[2.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.1, 0.0, 0.0, 0.1]);
    let axes = [Vector3::y(), Vector3::x(), Vector3::y(), Vector3::x()];
    let mut parent: Option<String> = None;
    for (i, axis) in axes.iter().enumerate() {
        let name = format!("l{i}");
        b.add_body(
            BodySpec::revolute(
                &name,
                parent.as_deref(),
                Pose::from_translation(Vector3::new(0.0, 0.2, 0.0)),
                *axis,
                inertia,
            )
            .with_damping(0.01),
        )
        .unwrap();
        parent = Some(name);
    }
    b.add_body(BodySpec::fixed(
        "load",
        Some("l3"),
        Pose::identity(),
        SpatialInertia::zero(),
    ))
    .unwrap();
    for j in 0..4 {
        b.add_frame(
            &format!("v{j}"),
            "l3",
            Pose::from_translation(Vector3::new(0.1 * j as f64, 0.1, -0.05 * j as f64)),
        )
        .unwrap();
    }
    let model = b.build();
    let load = model.body_index("load").unwrap();
    let vertices = [0, 1, 2, 3].map(|j| model.frame_index(&format!("v{j}")).unwrap());
    let blocks = vec![
        ParameterBlock::PaperBody {
            name: "load".into(),
            body: load,
            vertices,
        },
        ParameterBlock::JointDamping {
            name: "d".into(),
            coordinates: vec![0, 1, 2, 3],
        },
        ParameterBlock::Bmflc {
            name: "t".into(),
            coordinates: vec![0, 1],
            frequencies: vec![20.0, 30.0],
            time_in_regressor: true,
        },
    ];
    let np: usize = blocks.iter().map(|b| b.len()).sum();
    let modes = [
        CoriolisMode::Exact(Factorisation::Christoffel),
        CoriolisMode::Exact(Factorisation::BodyJacobian),
        CoriolisMode::Reference { fd_step: 0.002 },
    ];
    let feedbacks = [
        Feedback::IoRac,
        Feedback::Pd,
        Feedback::SlidingMode {
            switching_gain: DVector::from_element(4, 0.5),
            sharpness: 100.0,
        },
    ];
    for mode in modes {
        for fb in feedbacks.clone() {
            let plant =
                TreePlant::new(model.clone(), blocks.clone(), mode, DMatrix::identity(4, 4))
                    .unwrap();
            let gains = Gains {
                k1: DMatrix::identity(4, 4) * 4.0,
                k2: DMatrix::identity(4, 4) * 0.25,
                k3: DMatrix::identity(4, 4) * 2.0,
                c1: 2.0,
                c2: 1.0,
                jw: DMatrix::identity(4, 4),
                gamma_inv: DMatrix::identity(np, np) * 2.0,
            };
            let mut c = Controller::new(plant, gains, fb, &vec![0.0; np], vec![true; np]).unwrap();
            let (q, qd, r, rd, rdd) = (
                [0.1, -0.2, 0.3, 0.4],
                [0.2, 0.1, -0.1, 0.0],
                [0.0; 4],
                [0.1; 4],
                [0.5; 4],
            );
            let (n, ()) = iorac_testkit::count_allocations(|| {
                for k in 0..100 {
                    c.step(0.004 * k as f64, &q, &qd, &r, &rd, &rdd, 0.004)
                        .unwrap();
                }
            });
            assert_eq!(n, 0, "{mode:?}: {n} allocations in 100 steps");
        }
    }
}

mod common;

#[test]
fn supervised_step_with_projection_natural_law_and_modifications_does_not_allocate() {
    use iorac_control::supervisor::{JointLimits, SoftRange};
    let model = common::arm();
    // the paper body projected onto its set with a centre-of-mass box (active-set solver),
    // the tool rigid body with the natural law, damping projected with a full metric, the
    // BMFLC clamped to a box
    let blocks = vec![
        common::paper_block(&model),
        common::rigid_block(&model),
        common::damping_block(),
        common::bmflc_block(),
    ];
    let np: usize = blocks.iter().map(|b| b.len()).sum();
    let n_tremor = blocks[3].len();
    let mut gamma_inv = DMatrix::identity(np, np) * 20.0;
    gamma_inv[(17, 18)] = 1.0;
    gamma_inv[(18, 17)] = 1.0;
    let plant = common::plant_view(&model, &blocks);
    let gains = common::gains(4, 2.0, gamma_inv);
    let mut p0 = vec![0.0; np];
    // a strictly physical tool: a spread of mass about its origin
    p0[7..17].copy_from_slice(&[1.0, 0.0, 0.05, 0.0, 0.02, 0.0, 0.02, 0.0, 0.0, 0.02]);
    let config = AdaptationConfig {
        laws: vec![
            BlockLaw::Projection(common::paper_set()),
            BlockLaw::Natural { gain: 5.0 },
            BlockLaw::Projection(PhysicalSet::Damping {
                maximum: Some(vec![0.5; 4]),
            }),
            BlockLaw::Projection(PhysicalSet::Box {
                lower: vec![-0.2; n_tremor],
                upper: vec![0.2; n_tremor],
            }),
        ],
        leakage: Leakage::Sigma { sigma: 1e-3 },
        dead_zone: Some(1e-3),
        anti_windup: AntiWindup::ExcludeLimitedJoints,
        ..AdaptationConfig::default()
    };
    let mut controller = Controller::new(plant, gains, Feedback::IoRac, &p0, vec![true; np])
        .unwrap()
        .with_adaptation(&model, &blocks, config)
        .unwrap();
    let mut limits =
        JointLimits::from_urdf_limit(0, Some(-2.0), Some(2.0), Some(3.0), Some(2.0), 0.2);
    limits.torque_rate_limit = Some(200.0);
    limits.position_gain = 5.0;
    limits.velocity_gain = 2.0;
    limits.brake_damping = 1.0;
    let joints = (0..4)
        .map(|c| JointLimits {
            coordinate: c,
            soft_range: Some(SoftRange {
                lower: -1.8,
                upper: 0.15,
            }),
            ..limits
        })
        .collect();
    let mut supervisor = Supervisor::new(
        SupervisorConfig {
            joints,
            watchdog: Watchdog {
                max_measurement_age: Some(0.01),
                require_time_advance: true,
            },
            safe_state: SafeState::DampingBrake,
            recovery: Recovery::AfterValidPeriods(3),
            ..SupervisorConfig::default()
        },
        4,
    )
    .unwrap();
    let mut torque = [0.0; 4];
    let mut rng = common::Rng::new(4);
    let mut samples = Vec::with_capacity(200);
    for _ in 0..200 {
        let q: [f64; 4] = std::array::from_fn(|_| rng.range(-1.0, 1.0));
        let qd: [f64; 4] = std::array::from_fn(|_| 2.0 * rng.normal());
        samples.push((q, qd));
    }
    let (n, ()) = iorac_testkit::count_allocations(|| {
        for (k, (q, qd)) in samples.iter().enumerate() {
            let t = 0.004 * k as f64;
            let mut qd = *qd;
            if k == 50 {
                qd[1] = f64::NAN;
            }
            let m = Measurement {
                t,
                measured_at: if k == 120 { t - 1.0 } else { t },
                q,
                qdot: &qd,
                constraint_residual: None,
            };
            let reference = Reference {
                r: &[0.0; 4],
                rdot: &[0.3; 4],
                rddot: &[0.5; 4],
            };
            supervised_step(
                &mut controller,
                &mut supervisor,
                &m,
                &reference,
                0.004,
                &mut torque,
            )
            .unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations in 200 supervised steps");
    // the paths were taken
    let counts = supervisor.counts();
    assert_eq!(counts.safe_state_entries, 2);
    assert!(counts.total(iorac_control::JointIntervention::TorqueSaturation) > 0);
    assert!(counts.total(iorac_control::JointIntervention::PositionLimit) > 0);
    let stats = controller.adaptation().projection_statistics();
    assert!(stats[0].moved_steps > 0 && stats[2].moved_steps > 0 && stats[3].moved_steps > 0);
    assert!(controller.adaptation().statistics().excluded_steps > 0);
    // identified geometry: moving a tetrahedron vertex and refreshing the set's rows
    let v0 = model.frame_index("v0").unwrap();
    let placement = iorac_dynamics::Pose::from_translation(Vector3::new(0.06, 0.1, -0.02));
    let (n, ()) = iorac_testkit::count_allocations(|| {
        controller
            .plant_mut()
            .set_frame_placement(v0, placement)
            .unwrap();
        controller.refresh_set_geometry().unwrap();
    });
    assert_eq!(n, 0, "{n} allocations in a geometry refresh");
}

#[test]
fn rigid_body_projection_does_not_allocate() {
    let model = common::arm();
    let blocks = vec![common::rigid_block(&model)];
    let plant = common::plant_view(&model, &blocks);
    let gains = common::gains(4, 2.0, DMatrix::identity(10, 10) * 50.0);
    let set = PhysicalSet::RigidBody {
        minimum_mass: 0.2,
        centre_of_mass: None,
        mass_region: Some(MassRegion::Box(iorac_control::AxisBox {
            lower: [-0.1, -0.05, -0.1],
            upper: [0.1, 0.2, 0.1],
        })),
    };
    let mut controller = Controller::new(plant, gains, Feedback::IoRac, &[0.0; 10], vec![true; 10])
        .unwrap()
        .with_adaptation(
            &model,
            &blocks,
            AdaptationConfig {
                laws: vec![BlockLaw::Projection(set)],
                ..AdaptationConfig::default()
            },
        )
        .unwrap();
    let mut rng = common::Rng::new(6);
    let samples: Vec<([f64; 4], [f64; 4])> = (0..100)
        .map(|_| {
            (
                std::array::from_fn(|_| rng.range(-1.0, 1.0)),
                std::array::from_fn(|_| 2.0 * rng.normal()),
            )
        })
        .collect();
    let (n, ()) = iorac_testkit::count_allocations(|| {
        for (k, (q, qd)) in samples.iter().enumerate() {
            controller
                .step(
                    0.004 * k as f64,
                    q,
                    qd,
                    &[0.0; 4],
                    &[0.0; 4],
                    &[1.0; 4],
                    0.004,
                )
                .unwrap();
        }
    });
    assert_eq!(n, 0, "{n} allocations in 100 steps");
    assert!(controller.adaptation().projection_statistics()[0].moved_steps > 10);
}
