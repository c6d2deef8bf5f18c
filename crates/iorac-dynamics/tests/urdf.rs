//! URDF import: the loaded model equals the same arm built with the builder API, and every
//! rejected document gives a one-line typed error naming the offending element.

use std::path::PathBuf;

use iorac_dynamics::urdf::{model_from_urdf_file, model_from_urdf_str};
use iorac_dynamics::{
    generalized_gravity, inertia_matrix, inverse_dynamics, BodySpec, Data, DynamicsError,
    Factorisation, JointKind, Model, ModelBuilder, Pose, SpatialInertia,
};
use nalgebra::{Matrix3, Rotation3, Vector3};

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

/// tests/data/arm3.urdf built with the builder API (bodies in another valid order: the
/// tool before link3).
fn arm3_by_hand() -> Model {
    let mut b = ModelBuilder::new();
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
    b.add_body(
        BodySpec::revolute(
            "link1",
            None,
            placement([0.0, 0.0, 0.3], [0.0, 0.0, 0.4]),
            Vector3::z(),
            link1,
        )
        .with_joint_name("shoulder")
        .with_damping(0.1),
    )
    .unwrap();
    b.add_body(
        BodySpec::revolute(
            "link2",
            Some("link1"),
            placement([0.05, 0.0, 0.3], [std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
            Vector3::new(0.0, 1.0, 1.0),
            link2,
        )
        .with_joint_name("elbow"),
    )
    .unwrap();
    b.add_body(
        BodySpec::fixed(
            "tool",
            Some("link2"),
            placement([0.25, 0.0, 0.04], [0.1, 0.2, 0.3]),
            tool,
        )
        .with_joint_name("tool_mount"),
    )
    .unwrap();
    b.add_body(
        BodySpec::revolute(
            "link3",
            Some("link2"),
            placement([0.3, 0.05, 0.0], [0.3, -0.2, 0.5]),
            Vector3::x(),
            link3,
        )
        .with_joint_name("wrist")
        .with_damping(0.05),
    )
    .unwrap();
    b.build()
}

const STATES: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [0.4, -1.1, 0.7],
    [-2.3, 0.9, 3.0],
    [1.7, 2.5, -0.6],
];

#[test]
fn arm_with_revolute_continuous_and_fixed_joints_loads() {
    let model = model_from_urdf_file(&data_file("arm3.urdf")).unwrap();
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
        assert_eq!(model.frames()[f].body, i);
        assert_eq!(model.frames()[f].placement, Pose::identity());
    }
    assert!(model.frame_index("base").is_err());
    assert_eq!(model.parameter_names()[0], "link1.m");
    assert_eq!(model.parameter_names()[29], "link3.Izz");
    assert_eq!(model.parameter_names()[39], "tool.Izz");
    assert_eq!(model.gravity(), Vector3::new(0.0, 0.0, -9.81));
}

#[test]
fn loaded_arm_has_the_dynamics_of_the_hand_built_arm() {
    let loaded = model_from_urdf_file(&data_file("arm3.urdf")).unwrap();
    let by_hand = arm3_by_hand();
    let mut dl = Data::new(&loaded);
    let mut dh = Data::new(&by_hand);
    for q in &STATES {
        let ml = inertia_matrix(&loaded, &mut dl, q).unwrap().clone();
        let mh = inertia_matrix(&by_hand, &mut dh, q).unwrap().clone();
        assert!(
            (&ml - &mh).amax() < 1e-12,
            "M differs at q = {q:?}: {ml} vs {mh}"
        );
        // M must depend on q (else the comparison proves little).
        assert!(ml.amax() > 1e-3);
        let gl = generalized_gravity(&loaded, &mut dl, q).unwrap().clone();
        let gh = generalized_gravity(&by_hand, &mut dh, q).unwrap().clone();
        assert!((&gl - &gh).amax() < 1e-12, "g differs at q = {q:?}");
        let qdot = [0.3, -0.8, 1.2];
        let a = [-0.5, 0.25, 0.9];
        let tl = inverse_dynamics(
            &loaded,
            &mut dl,
            q,
            &qdot,
            &qdot,
            &a,
            Factorisation::Christoffel,
        )
        .unwrap()
        .clone();
        let th = inverse_dynamics(
            &by_hand,
            &mut dh,
            q,
            &qdot,
            &qdot,
            &a,
            Factorisation::Christoffel,
        )
        .unwrap()
        .clone();
        assert!((&tl - &th).amax() < 1e-12, "tau differs at q = {q:?}");
    }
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
fn prismatic_joint_is_rejected_with_its_name_and_line() {
    let (location, message, display) =
        urdf_error(model_from_urdf_file(&data_file("prismatic.urdf")));
    assert!(
        location.contains("prismatic.urdf, joint 'elbow' (line 67)"),
        "{display}"
    );
    assert!(
        message.contains("'prismatic' is not supported"),
        "{display}"
    );
    assert!(message.contains("revolute, continuous, fixed"), "{display}");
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
fn missing_inertial_names_the_link() {
    let (location, message, display) =
        urdf_error(model_from_urdf_file(&data_file("missing_inertial.urdf")));
    assert!(location.contains("link 'tool' (line 27)"), "{display}");
    assert!(message.contains("no <inertial> element"), "{display}");
    assert!(message.contains("root 'base'"), "{display}");
}

#[test]
fn indefinite_inertia_names_the_link_and_the_eigenvalues() {
    let (location, message, display) =
        urdf_error(model_from_urdf_file(&data_file("indefinite_inertia.urdf")));
    assert!(
        location.contains("link 'link3' (line 35) <inertial>"),
        "{display}"
    );
    assert!(message.contains("not positive definite"), "{display}");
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
    // an explicit all-zero inertial is a massless link
    let massless = with_c(
        r#"<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#,
    );
    let model = model_from_urdf_str(&massless, "<s>").unwrap();
    let c = model.body_index("c").unwrap();
    assert_eq!(model.bodies()[c].inertia, SpatialInertia::zero());
    // but a missing one is an error, and the root needs none
    let missing = with_c("");
    let (location, message, display) = urdf_error(model_from_urdf_str(&missing, "<s>"));
    assert!(location.contains("link 'c'"), "{display}");
    assert!(message.contains("no <inertial> element"), "{display}");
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
