//! URDF import: the loaded model equals the same arm built with the builder API, and every
//! rejected document gives a one-line typed error naming the offending element.

use std::path::PathBuf;

use iorac_dynamics::{
    coriolis_matrix, generalized_gravity, inertia_matrix, inverse_dynamics, link_regressor,
    load_urdf_file, load_urdf_str, model_from_urdf_file, model_from_urdf_str, regressor, BodySpec,
    Data, DynamicsError, Factorisation, JointKind, JointLimits, Model, ModelBuilder, Pose,
    SpatialInertia, UrdfOptions,
};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

fn data_file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// Placement from URDF xyz/rpy, with nalgebra's own roll-pitch-yaw (Rz Ry Rx).
fn placement(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
    Pose::new(*r.matrix(), Vector3::from(xyz))
}

/// Link inertia from URDF inertial data: the centroidal inertia moved from the COM frame
/// to the link frame with `SpatialInertia::to_parent`.
fn inertia(mass: f64, xyz: [f64; 3], rpy: [f64; 3], i: [f64; 6]) -> SpatialInertia {
    let [ixx, ixy, ixz, iyy, iyz, izz] = i;
    let tensor = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
    SpatialInertia::from_com(mass, Vector3::zeros(), tensor).to_parent(&placement(xyz, rpy))
}

/// The bodies of tests/data/arm3.urdf for the builder API (in another valid order: the
/// tool before link3).
fn arm3_specs() -> Vec<BodySpec> {
    let link1 = inertia(
        2.5,
        [0.02, -0.01, 0.15],
        [0.1, 0.0, -0.2],
        [0.031, 0.001, -0.002, 0.029, 0.0005, 0.012],
    );
    let link2 = inertia(
        1.7,
        [0.2, 0.01, -0.02],
        [0.3, -0.4, 0.5],
        [0.004, 0.0002, 0.0001, 0.021, -0.0003, 0.02],
    );
    let tool = inertia(
        0.4,
        [0.03, 0.0, 0.01],
        [0.0, 0.0, 0.0],
        [0.0003, 0.0, 0.0, 0.0004, 0.0, 0.0005],
    );
    let link3 = inertia(
        0.9,
        [0.12, -0.02, 0.005],
        [-0.2, 0.15, 1.1],
        [0.0011, -0.0001, 0.00005, 0.006, 0.0002, 0.0062],
    );
    vec![
        BodySpec::revolute(
            "link1",
            None,
            placement([0.0, 0.0, 0.3], [0.0, 0.0, 0.4]),
            Vector3::z(),
            link1,
        )
        .with_joint_name("shoulder")
        .with_damping(0.1),
        BodySpec::revolute(
            "link2",
            Some("link1"),
            placement([0.05, 0.0, 0.3], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
            Vector3::new(0.0, 1.0, 1.0),
            link2,
        )
        .with_joint_name("elbow"),
        BodySpec::fixed(
            "tool",
            Some("link2"),
            placement([0.25, 0.0, 0.04], [0.1, 0.2, 0.3]),
            tool,
        )
        .with_joint_name("tool_mount"),
        BodySpec::revolute(
            "link3",
            Some("link2"),
            placement([0.3, 0.05, 0.0], [0.3, -0.2, 0.5]),
            Vector3::x(),
            link3,
        )
        .with_joint_name("wrist")
        .with_damping(0.05),
    ]
}

/// tests/data/arm3.urdf built with the builder API, the tool merged into link2.
fn arm3_by_hand() -> Model {
    let mut b = ModelBuilder::new();
    for spec in arm3_specs() {
        b.add_body(spec).unwrap();
    }
    b.build().merge_fixed_links(&[]).unwrap()
}

const STATES: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [0.4, -1.1, 0.7],
    [-2.3, 0.9, 3.0],
    [1.7, 2.5, -0.6],
];

/// arm3.urdf imported without merging: every link is a body.
fn arm3_unmerged() -> Model {
    let options = UrdfOptions {
        merge_fixed_links: false,
        ..UrdfOptions::default()
    };
    load_urdf_file(&data_file("arm3.urdf"), &options)
        .unwrap()
        .model
}

#[test]
fn arm_with_revolute_continuous_and_fixed_joints_loads() {
    let model = arm3_unmerged();
    assert_eq!(model.nq(), 3);
    let bodies: Vec<&str> = model.bodies().iter().map(|b| b.name.as_str()).collect();
    assert_eq!(bodies, ["link1", "link2", "link3", "tool"]);
    assert_eq!(model.coordinate_names(), ["shoulder", "elbow", "wrist"]);
    assert_eq!(model.damping(), &[0.1, 0.0, 0.05]);
    assert_eq!(model.bodies()[3].joint.kind, JointKind::Fixed);
    let JointKind::Revolute { axis } = model.bodies()[1].joint.kind else {
        panic!("elbow (continuous) must be revolute");
    };
    let s = std::f64::consts::FRAC_1_SQRT_2;
    assert!((axis - Vector3::new(0.0, s, s)).norm() < 1e-15);
    // Parents: the tree of the file.
    let parents: Vec<Option<usize>> = model.bodies().iter().map(|b| b.parent).collect();
    assert_eq!(parents, [None, Some(0), Some(1), Some(1)]);
    // Every non-root link is a frame on its own body; the root is the world.
    for (i, name) in bodies.iter().enumerate() {
        let f = model.frame_index(name).unwrap();
        assert_eq!(model.frames()[f].body, Some(i));
        assert_eq!(model.frames()[f].placement, Pose::identity());
    }
    assert!(model.frame_index("base").is_err());
    assert_eq!(model.parameter_names()[0], "link1.m");
    assert_eq!(model.parameter_names()[29], "link3.Izz");
    assert_eq!(model.parameter_names()[39], "tool.Izz");
    assert_eq!(model.gravity(), Vector3::new(0.0, 0.0, -9.81));
    // Limits: <limit> of the revolute joints, none for the continuous elbow.
    let limits = model.joint_limits();
    assert_eq!(
        limits[0],
        JointLimits {
            lower: -3.0,
            upper: 3.0,
            velocity: 2.0,
            effort: 40.0
        }
    );
    assert_eq!(limits[1], JointLimits::unlimited());
    assert_eq!((limits[2].lower, limits[2].upper), (-2.0, 2.0));
    assert_eq!((limits[2].velocity, limits[2].effort), (3.0, 10.0));
}

#[test]
fn fixed_links_are_merged_into_their_bodies_by_default() {
    let merged = model_from_urdf_file(&data_file("arm3.urdf")).unwrap();
    let unmerged = arm3_unmerged();
    let bodies: Vec<&str> = merged.bodies().iter().map(|b| b.name.as_str()).collect();
    assert_eq!(bodies, ["link1", "link2", "link3"]);
    assert_eq!(merged.coordinate_names(), unmerged.coordinate_names());
    assert_eq!(merged.joint_limits(), unmerged.joint_limits());
    // The tool is a frame of link2 at its joint placement, and listed as merged.
    let tool = merged.frame_index("tool").unwrap();
    let link2 = merged.body_index("link2").unwrap();
    assert_eq!(merged.frames()[tool].body, Some(link2));
    let mount = unmerged.bodies()[unmerged.body_index("tool").unwrap()].placement;
    assert_eq!(merged.frames()[tool].placement, mount);
    let [link] = merged.merged_links() else {
        panic!("one merged link expected: {:?}", merged.merged_links());
    };
    assert_eq!(
        (link.name.as_str(), link.joint_name.as_str()),
        ("tool", "tool_mount")
    );
    assert_eq!(link.body, Some(link2));
    // link2's inertia is its own plus the tool's moved to link2.
    let own = unmerged.bodies()[1].inertia;
    let tool_inertia = unmerged.bodies()[3].inertia;
    let sum = own + tool_inertia.to_parent(&mount);
    assert_eq!(merged.bodies()[link2].inertia, sum);
    // Per-link parameters: the body block, then the merged links'.
    let names = merged.link_parameter_names();
    assert_eq!(names.len(), 40);
    assert_eq!(names[30], "tool.m");
    let pi = merged.link_parameters();
    let expected: Vec<f64> = own
        .parameters()
        .into_iter()
        .chain(tool_inertia.parameters())
        .collect();
    for (k, (a, b)) in pi[10..20]
        .iter()
        .chain(&pi[30..40])
        .zip(&expected)
        .enumerate()
    {
        assert!((a - b).abs() <= 1e-15 * (1.0 + b.abs()), "{k}: {a} vs {b}");
    }
    // keep_links keeps the tool a body: the unmerged model again.
    let options = UrdfOptions {
        keep_links: vec!["tool".into()],
        ..UrdfOptions::default()
    };
    let kept = load_urdf_file(&data_file("arm3.urdf"), &options)
        .unwrap()
        .model;
    assert_eq!(kept, unmerged);
    let options = UrdfOptions {
        keep_links: vec!["sensor".into()],
        ..UrdfOptions::default()
    };
    let (_, message, display) =
        urdf_error(load_urdf_file(&data_file("arm3.urdf"), &options).map(|u| u.model));
    assert!(message.contains("keep_links names 'sensor'"), "{display}");
}

#[test]
fn merged_model_has_the_dynamics_and_the_per_link_regressor_of_the_unmerged_one() {
    let merged = model_from_urdf_file(&data_file("arm3.urdf")).unwrap();
    let unmerged = arm3_unmerged();
    let mut dm = Data::new(&merged);
    let mut du = Data::new(&unmerged);
    let (qdot, v, a) = ([0.3, -0.8, 1.2], [1.2, 0.4, -0.5], [-0.5, 0.25, 0.9]);
    // unmerged columns in merged link order: link1, link2, link3, tool
    for q in &STATES {
        for f in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
            let yu = regressor(&unmerged, &mut du, q, &qdot, &v, &a, f)
                .unwrap()
                .clone();
            let tu = inverse_dynamics(&unmerged, &mut du, q, &qdot, &v, &a, f)
                .unwrap()
                .clone();
            let tm = inverse_dynamics(&merged, &mut dm, q, &qdot, &v, &a, f)
                .unwrap()
                .clone();
            assert!((&tu - &tm).amax() <= 1e-13 * (1.0 + tu.amax()), "{f:?}");
            let cu = coriolis_matrix(&unmerged, &mut du, q, &qdot, f)
                .unwrap()
                .clone();
            let cm = coriolis_matrix(&merged, &mut dm, q, &qdot, f)
                .unwrap()
                .clone();
            assert!((&cu - &cm).amax() <= 1e-13 * (1.0 + cu.amax()), "{f:?}");
            regressor(&merged, &mut dm, q, &qdot, &v, &a, f).unwrap();
            let mut yl = DMatrix::zeros(3, 40);
            link_regressor(&merged, &dm, &mut yl).unwrap();
            let scale = 1.0 + yu.amax();
            assert!(
                (&yl - &yu).amax() <= 1e-13 * scale,
                "{f:?}: {}",
                (&yl - &yu).amax()
            );
            let pi = DVector::from_vec(merged.link_parameters());
            assert!((&yl * pi - &tu).amax() <= 1e-12 * (1.0 + tu.amax()));
        }
    }
}

/// M, g and tau (at qdot = (0.3, -0.8, 1.2), a = (-0.5, 0.25, 0.9)) of two 3-joint models
/// agree to 1e-12 at `STATES`.
fn assert_same_dynamics(loaded: &Model, by_hand: &Model) {
    let mut dl = Data::new(loaded);
    let mut dh = Data::new(by_hand);
    let (qdot, a) = ([0.3, -0.8, 1.2], [-0.5, 0.25, 0.9]);
    for q in &STATES {
        let ml = inertia_matrix(loaded, &mut dl, q).unwrap().clone();
        let mh = inertia_matrix(by_hand, &mut dh, q).unwrap().clone();
        assert!(
            (&ml - &mh).amax() < 1e-12,
            "M differs at q = {q:?}: {ml} vs {mh}"
        );
        // M must depend on q (else the comparison proves little).
        assert!(ml.amax() > 1e-3);
        let gl = generalized_gravity(loaded, &mut dl, q).unwrap().clone();
        let gh = generalized_gravity(by_hand, &mut dh, q).unwrap().clone();
        assert!((&gl - &gh).amax() < 1e-12, "g differs at q = {q:?}");
        let f = Factorisation::Christoffel;
        let tl = inverse_dynamics(loaded, &mut dl, q, &qdot, &qdot, &a, f)
            .unwrap()
            .clone();
        let th = inverse_dynamics(by_hand, &mut dh, q, &qdot, &qdot, &a, f)
            .unwrap()
            .clone();
        assert!((&tl - &th).amax() < 1e-12, "tau differs at q = {q:?}");
    }
}

#[test]
fn loaded_arm_has_the_dynamics_of_the_hand_built_arm() {
    let loaded = model_from_urdf_file(&data_file("arm3.urdf")).unwrap();
    let by_hand = arm3_by_hand();
    assert_same_dynamics(&loaded, &by_hand);
    let mut dl = Data::new(&loaded);
    let m0 = inertia_matrix(&loaded, &mut dl, &STATES[1])
        .unwrap()
        .clone();
    let m1 = inertia_matrix(&loaded, &mut dl, &STATES[2])
        .unwrap()
        .clone();
    assert!((m0 - m1).amax() > 1e-3, "M should change with q");
}

/// The URDF error of `result`, as (location, message, display).
fn urdf_error(result: iorac_dynamics::Result<Model>) -> (String, String, String) {
    match result {
        Err(e @ DynamicsError::Urdf { .. }) => {
            let display = e.to_string();
            assert!(!display.contains('\n'), "error is not one line: {display}");
            let DynamicsError::Urdf { location, message } = e else {
                unreachable!()
            };
            (location, message, display)
        }
        Err(e) => panic!("expected a URDF error, got {e:?}"),
        Ok(_) => panic!("expected a URDF error, the document loaded"),
    }
}

#[test]
fn malformed_xml_names_the_file_and_the_parser_message() {
    let (location, message, display) =
        urdf_error(model_from_urdf_file(&data_file("malformed.urdf")));
    assert!(location.ends_with("malformed.urdf"), "{display}");
    assert!(
        message.starts_with("not a valid URDF document: "),
        "{display}"
    );
    // the parser's words, then where the nesting breaks: link1 (line 8) is never closed
    assert!(
        message.contains("Elements not properly nested"),
        "{display}"
    );
    assert!(message.contains("closes <link> of line 8"), "{display}");
}

#[test]
fn prismatic_joint_loads_as_a_translation_along_its_axis() {
    let loaded = model_from_urdf_file(&data_file("prismatic.urdf")).unwrap();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let Some(JointKind::Prismatic { axis }) = loaded.coordinate_kind(1) else {
        panic!("elbow must be prismatic: {:?}", loaded.coordinate_kind(1));
    };
    assert!((axis - Vector3::new(0.0, s, s)).norm() < 1e-15);
    // The same arm by hand, elbow prismatic: equal dynamics.
    let mut b = ModelBuilder::new();
    for spec in arm3_specs() {
        let spec = if spec.name == "link2" {
            BodySpec {
                joint: JointKind::Prismatic {
                    axis: Vector3::new(0.0, 1.0, 1.0),
                },
                ..spec
            }
        } else {
            spec
        };
        b.add_body(spec).unwrap();
    }
    let by_hand = b.build().merge_fixed_links(&[]).unwrap();
    assert_same_dynamics(&loaded, &by_hand);
    let mut dl = Data::new(&loaded);
    // Moving the elbow by d translates link2 by d along its world axis.
    let link2 = loaded.frame_index("link2").unwrap();
    let at = |d: f64, data: &mut Data| {
        iorac_dynamics::forward_kinematics(&loaded, data, &[0.4, d, -0.3]).unwrap();
        iorac_dynamics::frame_pose(&loaded, data, link2).unwrap()
    };
    let (p0, p1) = (at(0.0, &mut dl), at(0.25, &mut dl));
    assert_eq!(p0.rotation, p1.rotation);
    assert!(((p1.translation - p0.translation) - p0.rotation * axis * 0.25).norm() < 1e-15);
}

#[test]
fn floating_joint_is_rejected_with_its_name() {
    let (location, message, display) =
        urdf_error(model_from_urdf_file(&data_file("floating.urdf")));
    assert!(
        location.contains("joint 'tool_mount' (line 61)"),
        "{display}"
    );
    assert!(message.contains("'floating' is not supported"), "{display}");
}

#[test]
fn a_link_without_inertial_is_a_massless_frame() {
    let model = model_from_urdf_file(&data_file("missing_inertial.urdf")).unwrap();
    let tool = model.frame_index("tool").unwrap();
    assert_eq!(
        model.frames()[tool].body,
        Some(model.body_index("link2").unwrap())
    );
    let with_tool = model_from_urdf_file(&data_file("arm3.urdf")).unwrap();
    // link2 carries no tool inertia: its parameters are link2's own, as in arm3 minus the tool.
    let own = &with_tool.link_parameters()[10..20];
    let link2 = model.bodies()[1].inertia.parameters();
    for (a, b) in link2.iter().zip(own) {
        assert!((a - b).abs() <= 1e-15 * (1.0 + b.abs()), "{a} vs {b}");
    }
    assert_eq!(model.merged_links()[0].inertia, SpatialInertia::zero());
    // Unmerged, the tool is a massless body.
    let options = UrdfOptions {
        merge_fixed_links: false,
        ..UrdfOptions::default()
    };
    let unmerged = load_urdf_file(&data_file("missing_inertial.urdf"), &options)
        .unwrap()
        .model;
    let t = unmerged.body_index("tool").unwrap();
    assert_eq!(unmerged.bodies()[t].inertia, SpatialInertia::zero());
}

#[test]
fn indefinite_inertia_names_the_link_and_the_eigenvalues() {
    let (location, message, display) =
        urdf_error(model_from_urdf_file(&data_file("indefinite_inertia.urdf")));
    assert!(
        location.contains("link 'link3' (line 35) <inertial>"),
        "{display}"
    );
    assert!(
        message.contains("not positive definite, not even semidefinite"),
        "{display}"
    );
    assert!(message.contains("principal moments"), "{display}");
}

#[test]
fn missing_file_names_the_path() {
    let (location, message, display) = urdf_error(model_from_urdf_file(&data_file("no_such.urdf")));
    assert!(location.ends_with("no_such.urdf"), "{display}");
    assert!(message.starts_with("cannot read the file"), "{display}");
}

const INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#;

/// A document with links `base, a, b, c` (a..c with unit inertials) and the given joints.
fn robot(joints: &str) -> String {
    format!(
        "<robot name=\"r\">\n<link name=\"base\"/>\n<link name=\"a\">{INERTIAL}</link>\n\
         <link name=\"b\">{INERTIAL}</link>\n<link name=\"c\">{INERTIAL}</link>\n{joints}\n</robot>"
    )
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        "<joint name=\"{name}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/>{extra}</joint>\n"
    )
}

#[test]
fn branching_tree_is_ordered_depth_first_in_file_order() {
    let joints = joint("jc", "revolute", "a", "c", "")
        + &joint("ja", "revolute", "base", "a", "")
        + &joint("jb", "revolute", "base", "b", "");
    let model = model_from_urdf_str(&robot(&joints), "<tree>").unwrap();
    let bodies: Vec<&str> = model.bodies().iter().map(|b| b.name.as_str()).collect();
    assert_eq!(bodies, ["a", "c", "b"]);
    assert_eq!(model.coordinate_names(), ["ja", "jc", "jb"]);
    // default axis is x
    assert_eq!(
        model.bodies()[0].joint.kind,
        JointKind::Revolute { axis: Vector3::x() }
    );
}

#[test]
fn tree_structure_errors_name_the_problem() {
    let cases: Vec<(String, &str)> = vec![
        (
            joint("ja", "revolute", "base", "a", "") + &joint("jb", "revolute", "base", "b", ""),
            "2 root links (links that are no joint's child): 'base', 'c'",
        ),
        (
            joint("ja", "revolute", "base", "a", "")
                + &joint("jb", "revolute", "a", "b", "")
                + &joint("jc", "revolute", "nowhere", "c", ""),
            "parent link 'nowhere' is not defined",
        ),
        (
            joint("ja", "revolute", "base", "a", "")
                + &joint("jb", "revolute", "a", "b", "")
                + &joint("jc", "revolute", "b", "c", "")
                + &joint("jd", "revolute", "c", "b", ""),
            "link is the child of joints 'jb' and 'jd'",
        ),
        (
            joint("ja", "revolute", "base", "a", "")
                + &joint("jb", "revolute", "c", "b", "")
                + &joint("jc", "revolute", "b", "c", ""),
            "joint is not connected to the root link 'base'",
        ),
        (
            joint("ja", "revolute", "base", "a", "")
                + &joint("ja", "revolute", "a", "b", "")
                + &joint("jc", "revolute", "b", "c", ""),
            "joint name defined twice",
        ),
    ];
    for (joints, expected) in cases {
        let (_, message, display) = urdf_error(model_from_urdf_str(&robot(&joints), "<tree>"));
        assert!(
            message.contains(expected),
            "expected '{expected}' in: {display}"
        );
    }
}

#[test]
fn joint_errors_name_the_joint() {
    let chain = |kind: &str, extra: &str| {
        joint("ja", "revolute", "base", "a", "")
            + &joint("jb", kind, "a", "b", extra)
            + &joint("jc", "fixed", "b", "c", "")
    };
    let cases = [
        (chain("planar", ""), "joint type 'planar' is not supported"),
        (
            chain("spherical", ""),
            "joint type 'spherical' is not supported",
        ),
        (chain("screw", ""), "unknown joint type 'screw'"),
        (
            chain("revolute", "<axis xyz=\"0 0 0\"/>"),
            "<axis xyz=\"0 0 0\"> is invalid",
        ),
        (
            chain("revolute", "<dynamics damping=\"-0.5\"/>"),
            "<dynamics damping=\"-0.5\"> is invalid",
        ),
        (
            chain("revolute", "<mimic joint=\"ja\"/>"),
            "<mimic> joints are not supported",
        ),
        (
            chain("revolute", "<origin xyz=\"0 nan 0\"/>"),
            "<origin> xyz and rpy must be finite",
        ),
    ];
    for (joints, expected) in cases {
        let (location, message, display) = urdf_error(model_from_urdf_str(&robot(&joints), "<s>"));
        assert!(location.starts_with("<s>, joint 'jb' (line "), "{display}");
        assert!(
            message.contains(expected),
            "expected '{expected}' in: {display}"
        );
    }
}

#[test]
fn inertia_errors_and_massless_links() {
    let joints = joint("ja", "revolute", "base", "a", "")
        + &joint("jb", "revolute", "a", "b", "")
        + &joint("jc", "fixed", "b", "c", "");
    let with_c = |inertial: &str| {
        robot(&joints).replace(
            &format!("<link name=\"c\">{INERTIAL}</link>"),
            &format!("<link name=\"c\">{inertial}</link>"),
        )
    };
    // triangle inequality: 0.1 + 0.1 < 0.5
    let bad = with_c(
        r#"<inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.5"/></inertial>"#,
    );
    let (location, message, display) = urdf_error(model_from_urdf_str(&bad, "<s>"));
    assert!(
        location.contains("link 'c' (line 5) <inertial>"),
        "{display}"
    );
    assert!(message.contains("triangle inequality"), "{display}");
    let bad = with_c(
        r#"<inertial><mass value="-1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#,
    );
    let (_, message, display) = urdf_error(model_from_urdf_str(&bad, "<s>"));
    assert!(message.contains("mass -1 kg is not positive"), "{display}");
    // an explicit all-zero inertial and a missing one are massless frames
    for inertial in [
        r#"<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#,
        "",
    ] {
        let model = model_from_urdf_str(&with_c(inertial), "<s>").unwrap();
        let c = model.frame_index("c").unwrap();
        assert_eq!(model.frames()[c].body, Some(model.body_index("b").unwrap()));
        assert_eq!(model.merged_links()[0].inertia, SpatialInertia::zero());
    }
    // point masses (zero tensor, also at an offset) and thin rods (moments 0, I, I) load
    for inertial in [
        r#"<inertial><mass value="1e-9"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#,
        r#"<inertial><origin xyz="0.3 -0.2 0.1"/><mass value="1e-4"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#,
        r#"<inertial><origin xyz="0 0 0.2" rpy="0.3 0.2 0.1"/><mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>"#,
    ] {
        let model = model_from_urdf_str(&with_c(inertial), "<s>").unwrap();
        assert!(model.merged_links()[0].inertia.mass > 0.0, "{inertial}");
    }
    // mass 0 with a tensor is not physical
    let bad = with_c(
        r#"<inertial><mass value="0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#,
    );
    let (_, message, display) = urdf_error(model_from_urdf_str(&bad, "<s>"));
    assert!(message.contains("mass 0 kg with a non-zero"), "{display}");
    assert!(message.contains("allow_nonphysical_inertia"), "{display}");
}

#[test]
fn nonphysical_inertias_load_with_a_warning_naming_the_link_when_allowed() {
    let joints = joint("ja", "revolute", "base", "a", "")
        + &joint("jb", "revolute", "a", "b", "")
        + &joint("jc", "fixed", "b", "c", "");
    let bad = robot(&joints).replace(
        &format!("<link name=\"b\">{INERTIAL}</link>"),
        r#"<link name="b"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.5"/></inertial></link>"#,
    );
    assert!(model_from_urdf_str(&bad, "<s>").is_err());
    let options = UrdfOptions {
        allow_nonphysical_inertia: true,
        ..UrdfOptions::default()
    };
    let loaded = load_urdf_str(&bad, "<s>", &options).unwrap();
    let [warning] = loaded.warnings.as_slice() else {
        panic!("one warning expected: {:?}", loaded.warnings);
    };
    assert!(
        warning.contains("link 'b' (line 4) <inertial>"),
        "{warning}"
    );
    assert!(warning.contains("triangle inequality"), "{warning}");
    assert!(warning.contains("loaded anyway"), "{warning}");
    assert!(!warning.contains('\n'));
    let b = loaded.model.body_index("b").unwrap();
    // b's own izz 0.5, plus c's 0.1 merged at b's origin
    let izz = loaded.model.bodies()[b].inertia.rotational[(2, 2)];
    assert!((izz - 0.6).abs() < 1e-15, "{izz}");
    assert_eq!(loaded.root_link, "base");
}

#[test]
fn joint_limits_are_checked_and_continuous_joints_have_no_position_limit() {
    let limit = |kind: &str, l: &str| {
        robot(
            &(joint(
                "ja",
                kind,
                "base",
                "a",
                &format!("<axis xyz=\"0 0 1\"/>{l}"),
            ) + &joint("jb", "fixed", "a", "b", "")
                + &joint("jc", "fixed", "b", "c", "")),
        )
    };
    let m = model_from_urdf_str(
        &limit(
            "continuous",
            r#"<limit lower="-1" upper="1" effort="5" velocity="2"/>"#,
        ),
        "<s>",
    )
    .unwrap();
    let l = m.joint_limits()[0];
    assert_eq!(
        (l.lower, l.upper, l.velocity, l.effort),
        (f64::NEG_INFINITY, f64::INFINITY, 2.0, 5.0)
    );
    let m = model_from_urdf_str(
        &limit(
            "prismatic",
            r#"<limit lower="0.0" upper="0.08" effort="200" velocity="0.05"/>"#,
        ),
        "<s>",
    )
    .unwrap();
    assert_eq!(
        m.joint_limits()[0],
        JointLimits {
            lower: 0.0,
            upper: 0.08,
            velocity: 0.05,
            effort: 200.0
        }
    );
    let (location, message, display) = urdf_error(model_from_urdf_str(
        &limit(
            "revolute",
            r#"<limit lower="1" upper="-1" effort="5" velocity="2"/>"#,
        ),
        "<s>",
    ));
    assert!(
        location.contains("joint 'ja' (line 6) <limit>"),
        "{display}"
    );
    assert!(
        message.contains("lower position limit of joint 'ja' = 1 is invalid"),
        "{display}"
    );
    let (_, message, display) = urdf_error(model_from_urdf_str(
        &limit(
            "revolute",
            r#"<limit lower="-1" upper="1" effort="-5" velocity="2"/>"#,
        ),
        "<s>",
    ));
    assert!(message.contains("effort limit"), "{display}");
}

#[test]
fn deep_nesting_and_huge_documents_are_refused_before_parsing() {
    // 13,000 nested elements overflowed the recursive XML parser's stack.
    let deep = format!(
        "<robot name=\"r\"><link name=\"base\"/>{}{}</robot>",
        "<a>".repeat(13_000),
        "</a>".repeat(13_000)
    );
    let (location, message, display) = urdf_error(model_from_urdf_str(&deep, "deep.urdf"));
    assert_eq!(location, "deep.urdf");
    assert!(message.contains("nested more than 100 levels"), "{display}");
    // Unclosed elements count too.
    let unclosed = format!("<robot>{}", "<link>".repeat(200));
    let (_, message, display) = urdf_error(model_from_urdf_str(&unclosed, "u.urdf"));
    assert!(message.contains("nested more than 100 levels"), "{display}");
    // 100 levels are fine for the parser (robot, gazebo, then 98 more).
    let ok = format!(
        "<robot name=\"r\"><link name=\"base\"/><gazebo>{}{}</gazebo></robot>",
        "<a>".repeat(98),
        "</a>".repeat(98)
    );
    if let Err(e) = model_from_urdf_str(&ok, "ok.urdf") {
        panic!("{e}");
    }
    // A stream without end is read up to the size limit only.
    #[cfg(unix)]
    {
        let (location, message, display) =
            urdf_error(model_from_urdf_file(std::path::Path::new("/dev/zero")));
        assert_eq!(location, "/dev/zero");
        assert!(message.contains("larger than 33554432 bytes"), "{display}");
    }
}

#[test]
fn a_document_without_links_or_joints() {
    let (_, message, display) =
        urdf_error(model_from_urdf_str("<robot name=\"r\"></robot>", "<s>"));
    assert!(message.contains("no <link>"), "{display}");
    let only_root =
        model_from_urdf_str("<robot name=\"r\"><link name=\"base\"/></robot>", "<s>").unwrap();
    assert_eq!((only_root.nq(), only_root.nbodies()), (0, 0));
}
