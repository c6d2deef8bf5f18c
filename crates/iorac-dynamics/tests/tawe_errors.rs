//! Error handling of constraints, reduction and the constraint sections of model files:
//! every problem is a typed one-line error that names what is wrong.

mod tawe_common;

use iorac_dynamics::model_file::constrained_model_from_toml_str;
use iorac_dynamics::*;
use std::path::Path;
use tawe_common::*;

fn one_line(e: &DynamicsError) -> String {
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "multi-line error: {msg}");
    msg
}

#[test]
fn closure_between_frames_of_one_body_is_an_error() {
    let cm = plant();
    // ArmIMU2Frame and ArmDevFlexFrame are both fixed on the body wrist_fe.
    let e = FrameCoincidence::new(
        &cm.model,
        "bad",
        "ArmIMU2Frame",
        "ArmDevFlexFrame",
        Coincidence::Full,
    )
    .unwrap_err();
    assert!(matches!(e, DynamicsError::ClosureOnOneBody { .. }), "{e:?}");
    let msg = one_line(&e);
    for part in ["'bad'", "'ArmIMU2Frame'", "'ArmDevFlexFrame'", "'wrist_fe'"] {
        assert!(msg.contains(part), "{msg}");
    }
    // The same in a model file names the file and the entry.
    let text = std::fs::read_to_string(model_path("plant.toml"))
        .unwrap()
        .replace(
            "frame_b = \"ExoIMU2Frame\"",
            "frame_b = \"ArmDevFlexFrame\"",
        );
    let e = constrained_model_from_toml_str(&text, "plant.toml", Path::new(".")).unwrap_err();
    let msg = one_line(&e);
    assert!(
        msg.contains("plant.toml") && msg.contains("closures[0] 'imu2_closure'"),
        "{msg}"
    );
    assert!(
        msg.contains("same body") || msg.contains("both fixed on body"),
        "{msg}"
    );
}

/// With (RUD, SP) as independent coordinates, J_rho is singular at the zero state: there the
/// wrist-coupling row depends on SP only (docs/models/tawe.md#constraints row 7: dmu_y/dq = (0, 0, 1/2) at q = 0).
#[test]
fn singular_dependent_block_at_the_initial_state_is_an_error() {
    let cm = plant();
    let model = &cm.model;
    let reduction =
        Reduction::from_joint_names(model, cm.constraints.clone(), &["rud", "sp"]).unwrap();
    let mut rd = ReducedData::new(model, &reduction);
    let q0 = [0.0; 9];
    let e = tangent_basis(model, &reduction, &mut rd, &q0).unwrap_err();
    assert!(
        matches!(e, DynamicsError::SingularConstraintJacobian { .. }),
        "{e:?}"
    );
    let msg = one_line(&e);
    assert!(
        msg.contains("singular") && msg.contains("independent coordinates"),
        "{msg}"
    );
    // Newton from the same state reports the same error.
    let mut q = q0;
    let e = solve_dependent_coordinates(
        model,
        &reduction,
        &mut rd,
        &mut q,
        &NewtonSettings::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e, DynamicsError::SingularConstraintJacobian { .. }),
        "{e:?}"
    );
    // Away from it (and with the model's own choice at the same state) it is regular.
    let good = cm.reduction().unwrap();
    let mut rd = ReducedData::new(model, &good);
    assert!(tangent_basis(model, &good, &mut rd, &q0).is_ok());
}

/// A user-defined scalar constraint: the tip of a planar two-link arm stays on the line
/// x = l1 + l2; at the stretched configuration q = 0 the Jacobian vanishes.
#[derive(Debug)]
struct TipOnLine {
    coordinates: [usize; 2],
}

impl JointSpaceFunction for TipOnLine {
    fn coordinates(&self) -> &[usize] {
        &self.coordinates
    }
    fn value(&self, q: &[f64]) -> f64 {
        q[0].cos() + (q[0] + q[1]).cos() - 2.0
    }
    fn partial(&self, q: &[f64], k: usize) -> f64 {
        let s12 = -(q[0] + q[1]).sin();
        if k == 0 {
            -q[0].sin() + s12
        } else {
            s12
        }
    }
    fn partial_rate(&self, q: &[f64], qdot: &[f64], k: usize) -> f64 {
        let c12 = -(q[0] + q[1]).cos() * (qdot[0] + qdot[1]);
        if k == 0 {
            -q[0].cos() * qdot[0] + c12
        } else {
            c12
        }
    }
}

#[test]
fn user_constraint_singular_at_stretched_arm() {
    let mut b = ModelBuilder::new();
    let link = SpatialInertia::from_com(
        1.0,
        nalgebra::Vector3::new(0.5, 0.0, 0.0),
        nalgebra::Matrix3::identity() * 0.01,
    );
    b.add_body(BodySpec::revolute(
        "l1",
        None,
        Pose::identity(),
        nalgebra::Vector3::z(),
        link,
    ))
    .unwrap();
    let elbow = Pose::from_translation(nalgebra::Vector3::new(1.0, 0.0, 0.0));
    b.add_body(BodySpec::revolute(
        "l2",
        Some("l1"),
        elbow,
        nalgebra::Vector3::z(),
        link,
    ))
    .unwrap();
    let model = b.build();
    let mut set = ConstraintSet::new(&model);
    let tip = JointConstraint::new(
        &model,
        "tip_on_line",
        TipOnLine {
            coordinates: [0, 1],
        },
    )
    .unwrap();
    set.push(tip).unwrap();
    let reduction = Reduction::new(&model, set, &[0]).unwrap();
    let mut rd = ReducedData::new(&model, &reduction);
    let e = tangent_basis(&model, &reduction, &mut rd, &[0.0, 0.0]).unwrap_err();
    let msg = one_line(&e);
    assert!(msg.contains("'l2_joint'"), "{msg}");
    // Bent: regular, and T = [1; -dphi/dq1 / dphi/dq2].
    let q = [0.3, -0.9];
    let t = tangent_basis(&model, &reduction, &mut rd, &q).unwrap();
    let f = TipOnLine {
        coordinates: [0, 1],
    };
    let expect = -f.partial(&q, 0) / f.partial(&q, 1);
    assert!(
        (t[(0, 0)] - 1.0).abs() < 1e-15 && (t[(1, 0)] - expect).abs() < 1e-14,
        "{t}"
    );
}

#[test]
fn reduction_and_newton_errors() {
    let cm = plant();
    let model = &cm.model;
    let set = cm.constraints.clone();
    // 7 rows need 7 dependent coordinates.
    let e = Reduction::from_joint_names(model, set.clone(), &["rud"]).unwrap_err();
    let msg = one_line(&e);
    assert!(
        msg.contains("7 constraint rows but 8 dependent coordinates"),
        "{msg}"
    );
    let e = Reduction::new(model, set.clone(), &[0, 0]).unwrap_err();
    assert!(one_line(&e).contains("listed twice"));
    let e = Reduction::new(model, set.clone(), &[0, 42]).unwrap_err();
    assert!(one_line(&e).contains("42"));
    let e = Reduction::from_joint_names(model, set.clone(), &["rud", "elbow"]).unwrap_err();
    assert!(one_line(&e).contains("'elbow'"));
    // Newton without iterations from the slightly open q = 0 (residual 2e-5, docs/models/tawe.md#closure-at-zero).
    let reduction = cm.reduction().unwrap();
    let mut rd = ReducedData::new(model, &reduction);
    let mut q = [0.0; 9];
    let settings = NewtonSettings {
        tolerance: 1e-14,
        max_iterations: 0,
    };
    let e = solve_dependent_coordinates(model, &reduction, &mut rd, &mut q, &settings).unwrap_err();
    assert!(
        matches!(
            e,
            DynamicsError::ConstraintNotSatisfied { iterations: 0, .. }
        ),
        "{e:?}"
    );
    assert!(one_line(&e).contains("Newton"));
    // Wrong lengths and non-finite input.
    let e = tangent_basis(model, &reduction, &mut rd, &[0.0; 8]).unwrap_err();
    assert!(
        matches!(e, DynamicsError::DimensionMismatch { .. }),
        "{e:?}"
    );
    let mut bad = [0.0; 9];
    bad[4] = f64::NAN;
    let e = tangent_basis(model, &reduction, &mut rd, &bad).unwrap_err();
    assert!(
        matches!(e, DynamicsError::NonFinite { index: 4, .. }),
        "{e:?}"
    );
}

#[test]
fn constraint_set_and_dynamics_errors() {
    let cm = plant();
    let model = &cm.model;
    // Duplicate names.
    let mut set = cm.constraints.clone();
    let again = FrameCoincidence::new(
        model,
        "imu2_closure",
        "ArmIMU2Frame",
        "ExoIMU2Frame",
        Coincidence::Position,
    )
    .unwrap();
    let e = set.push(again).unwrap_err();
    assert!(one_line(&e).contains("duplicate constraint name 'imu2_closure'"));
    // The same closure twice under another name: dependent rows, J M^-1 J^T singular.
    let twice = FrameCoincidence::new(
        model,
        "copy",
        "ArmIMU2Frame",
        "ExoIMU2Frame",
        Coincidence::Position,
    )
    .unwrap();
    set.push(twice).unwrap();
    let mut data = Data::new(model);
    let mut cdata = ConstraintData::new(model, &set);
    let q = [0.0; 9];
    let e = constrained_forward_dynamics(
        model,
        &set,
        &mut data,
        &mut cdata,
        &q,
        &q,
        &q,
        &ConstrainedDynamicsSettings::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e, DynamicsError::DependentConstraints { .. }),
        "{e:?}"
    );
    assert!(one_line(&e).contains("linearly dependent"));
    // A workspace of another set is rejected, not misused.
    let mut small = ConstraintData::new(model, &cm.constraints);
    let e = set.residual(model, &mut data, &mut small, &q).unwrap_err();
    assert!(
        matches!(e, DynamicsError::DimensionMismatch { .. }),
        "{e:?}"
    );
    // Couplings need consecutive revolute joints.
    let e = HalfRotationCoupling::new(model, &["rud", "fe"], 0.5).unwrap_err();
    assert!(one_line(&e).contains("does not follow joint 'rud'"));
    let e = HalfRotationCoupling::new(model, &["rud", "sp", "hand_fixed"], 0.5).unwrap_err();
    assert!(one_line(&e).contains("'hand_fixed' is fixed"));
    let e = LinearCoupling::new(&[0, 1], &[1.0], 0.0).unwrap_err();
    assert!(
        matches!(e, DynamicsError::DimensionMismatch { .. }),
        "{e:?}"
    );
}

#[test]
fn model_file_constraint_section_errors() {
    let base = std::fs::read_to_string(model_path("plant.toml")).unwrap();
    let load = |text: &str| constrained_model_from_toml_str(text, "plant.toml", Path::new("."));
    let cases = [
        (
            base.replace("kind = \"half_rotation_coupling\"", "kind = \"spline\""),
            "spline",
        ),
        (
            base.replace(
                "joints = [\"rud\", \"sp\", \"fe\"]",
                "joints = [\"rud\", \"fe\"]",
            ),
            "joint_constraints[0] 'wrist_sp_coupling'",
        ),
        (base.replace("gain = 0.5\n", ""), "needs gain"),
        (
            base.replace("gain = 0.5\n", "gain = 0.5\noffset = 1.0\n"),
            "coefficients and offset belong",
        ),
        (
            base.replace("frame_a = \"ArmIMU2Frame\"", "frame_a = \"Nowhere\""),
            "closures[0] 'imu2_closure'",
        ),
        (
            base.replace("independent = [\"rud\", \"fe\"]", "independent = [\"rud\"]"),
            "reduction",
        ),
        (base.replace("kind = \"full\"", "kind = \"both\""), "both"),
    ];
    for (text, expect) in cases {
        let e = load(&text).unwrap_err();
        let msg = one_line(&e);
        assert!(
            msg.contains(expect) && msg.contains("plant.toml"),
            "expected '{expect}' in: {msg}"
        );
    }
    // The unmodified file loads, with 7 rows and (rud, fe) independent.
    let cm = load(&base).unwrap();
    assert_eq!(cm.constraints.rows(), 7);
    let red = cm.reduction().unwrap();
    assert_eq!(red.independent(), &[0, 2]);
    assert_eq!(red.dependent(), &[1, 3, 4, 5, 6, 7, 8]);
    // A file without [reduction]: constraints but no reduction.
    let text = base
        .replace("[reduction]", "#")
        .replace("independent = [\"rud\", \"fe\"]", "");
    let cm = load(&text).unwrap();
    assert!(cm.independent.is_none());
    assert!(one_line(&cm.reduction().unwrap_err()).contains("[reduction]"));
}

#[test]
fn linear_coupling_in_a_model_file() {
    // Gear coupling q2 = 2 q1 on a two-joint chain: T = [1; 2], Tdot = 0.
    let text = r#"
[[bodies]]
name = "a"
joint = "q1"
type = "revolute"
axis = [0.0, 0.0, 1.0]
mass = 1.0
com = [0.3, 0.0, 0.0]
inertia = [0.01, 0.0, 0.0, 0.01, 0.0, 0.01]

[[bodies]]
name = "b"
parent = "a"
joint = "q2"
type = "revolute"
axis = [0.0, 0.0, 1.0]
xyz = [0.6, 0.0, 0.0]
mass = 1.0
com = [0.3, 0.0, 0.0]
inertia = [0.01, 0.0, 0.0, 0.01, 0.0, 0.01]

[[joint_constraints]]
name = "gear"
kind = "linear"
joints = ["q1", "q2"]
coefficients = [2.0, -1.0]

[reduction]
independent = ["q1"]
"#;
    let cm = constrained_model_from_toml_str(text, "gear.toml", Path::new(".")).unwrap();
    let red = cm.reduction().unwrap();
    let mut rd = ReducedData::new(&cm.model, &red);
    let q = [0.4, 0.8];
    let tdot = tangent_basis_derivative(&cm.model, &red, &mut rd, &q, &[1.0, 2.0]).unwrap();
    assert!(tdot.amax() == 0.0);
    let t = rd.tangent_basis();
    assert!(
        (t[(0, 0)] - 1.0).abs() < 1e-15 && (t[(1, 0)] - 2.0).abs() < 1e-15,
        "{t}"
    );
    let e = constrained_model_from_toml_str(
        &text.replace("coefficients = [2.0, -1.0]", "gain = 1.0"),
        "gear.toml",
        Path::new("."),
    )
    .unwrap_err();
    assert!(one_line(&e).contains("gain belongs"));
}
