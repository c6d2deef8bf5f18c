//! Eq. (16) on one URDF serving as plant and controller model: the exoskeleton of
//! models/upper_limb (revolute and prismatic joints, merged fixed links) is the plant; the
//! controller's model is the same description with the uncertain links' nominal set to
//! zero (`controller_from_entries`), and with the true offsets `p` of the blocks
//! (`ParameterBlock::true_offset`, joint damping of the prismatic joint)
//! `J_p^T p + u_f = M zeta_dot + C zeta + g + D qdot` of the plant, for both factorisations.

use iorac_control::{controller_from_entries, CoriolisMode, ParameterBlock, PlantModel, TreePlant};
use iorac_dynamics::model_file::{Nominal, UncertainEntry};
use iorac_dynamics::{
    damping_force, inverse_dynamics, model_from_urdf_file, Data, Factorisation, Model,
};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

fn exoskeleton() -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/upper_limb/upper_limb_exo.urdf");
    model_from_urdf_file(&path).unwrap()
}

fn entry(
    kind: &str,
    name: &str,
    body: Option<&str>,
    joints: Option<Vec<&str>>,
    nominal: Option<Nominal>,
) -> UncertainEntry {
    UncertainEntry {
        kind: kind.into(),
        name: name.into(),
        body: body.map(str::to_string),
        vertices: None,
        joints: joints.map(|j| j.into_iter().map(str::to_string).collect()),
        frequencies_hz: None,
        nominal,
    }
}

fn vec7() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-1.5..1.5f64, 7)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    #[test]
    fn eq16_holds_with_the_urdf_as_plant_and_zero_nominal(q in vec7(), qd in vec7(), zeta in vec7(), zeta_dot in vec7(), extra_damping in 0.0..20.0f64) {
        let plant_model = exoskeleton();
        let entries = vec![
            // the hand (with the merged tool and IMU frames) and the slider behind the prismatic joint
            entry("rigid_body", "hand", Some("hand_link"), None, Some(Nominal::Zero)),
            entry("rigid_body", "slider", Some("upper_arm_slider_link"), None, Some(Nominal::Zero)),
            entry("joint_damping", "lead_screw", None, Some(vec!["upper_arm_length"]), None),
        ];
        let (controller, blocks) = controller_from_entries(&plant_model, &entries, true, "exo").unwrap();
        let hand = plant_model.body_index("hand_link").unwrap();
        prop_assert!(controller.bodies()[hand].inertia.is_zero());
        prop_assert!(!plant_model.bodies()[hand].inertia.is_zero());
        // the plant has extra damping on the prismatic joint: the damping block's truth
        let truth = &plant_model;
        let slider_joint = truth.coordinate_index("upper_arm_length").unwrap();
        let mut p: Vec<f64> = Vec::new();
        for b in &blocks {
            match b {
                ParameterBlock::JointDamping { .. } => p.push(extra_damping),
                _ => p.extend(b.true_offset(&plant_model, &controller).unwrap()),
            }
        }
        for f in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
            let mut plant = TreePlant::new(controller.clone(), blocks.clone(), CoriolisMode::Exact(f), DMatrix::identity(7, 7)).unwrap();
            let mut ff = DVector::zeros(7);
            let mut jp = DMatrix::zeros(plant.np(), 7);
            plant.evaluate(0.0, &q, &qd, &zeta, &zeta_dot, &p, &mut ff, &mut jp).unwrap();
            let mut data = Data::new(truth);
            let mut rhs = inverse_dynamics(truth, &mut data, &q, &qd, &zeta, &zeta_dot, f).unwrap().clone();
            let mut d = DVector::zeros(7);
            damping_force(truth, &qd, &mut d).unwrap();
            rhs += d;
            rhs[slider_joint] += extra_damping * qd[slider_joint];
            prop_assert!((&ff - &rhs).amax() <= 1e-11 * (1.0 + rhs.amax()), "{f:?}: {}", (&ff - &rhs).amax());
        }
    }
}

/// The paper's body (mass at the origin, diagonal moments, weight through four tetrahedron
/// vertices) on the hand, whose support includes the prismatic joint: the vertex weights'
/// generalized gravity has prismatic columns `-a . g`.
#[test]
fn eq16_holds_for_a_paper_body_behind_the_prismatic_joint() {
    let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/upper_limb/upper_limb_exo.urdf");
    let vertices = [
        [-0.05, -0.03, -0.02],
        [0.05, -0.03, -0.02],
        [0.0, 0.06, -0.02],
        [0.0, 0.0, -0.12],
    ];
    let weights = [0.2, 0.3, 0.25, 0.35];
    let mut text = format!(
        "urdf = {:?}\n[[body_overrides]]\nname = \"hand_link\"\ngravity = false\n",
        urdf.display().to_string()
    );
    for (k, v) in vertices.iter().enumerate() {
        text += &format!(
            "[[frames]]\nname = \"v{k}\"\nbody = \"hand_link\"\nxyz = [{}, {}, {}]\n",
            v[0], v[1], v[2]
        );
    }
    let controller_text = text.clone()
        + "[[uncertain]]\nkind = \"paper_body\"\nname = \"load\"\nbody = \"hand_link\"\n\
           vertices = [\"v0\", \"v1\", \"v2\", \"v3\"]\nnominal = \"zero\"\n";
    for (k, w) in weights.iter().enumerate() {
        text += &format!("[[point_weights]]\nframe = \"v{k}\"\nmass = {w}\n");
    }
    let dir = std::path::Path::new(".");
    let file = iorac_dynamics::model_file::parse_model_file(&controller_text, "c.toml").unwrap();
    let described = iorac_dynamics::model_file::build_model(&file, "c.toml", dir).unwrap();
    let (controller, blocks) =
        controller_from_entries(&described, &file.uncertain, true, "c.toml").unwrap();
    let hand = controller.body_index("hand_link").unwrap();
    let m: f64 = weights.iter().sum();
    let phi = [0.004, 0.003, 0.002];
    let truth = iorac_dynamics::model_file::model_from_toml_str(&text, "t.toml", dir)
        .unwrap()
        .with_body_inertia(
            hand,
            iorac_dynamics::SpatialInertia::from_parameters(&[
                m, 0.0, 0.0, 0.0, phi[0], 0.0, phi[1], 0.0, 0.0, phi[2],
            ]),
        )
        .unwrap();
    let p = [
        m, phi[0], phi[1], phi[2], weights[0], weights[1], weights[2],
    ];
    let q = [0.3, 0.5, -0.2, 0.04, 1.2, 0.3, -0.4];
    let qd = [0.1, 0.2, 0.3, 0.01, -0.5, 0.4, 0.2];
    let zeta = [0.2, -0.1, 0.3, 0.02, 0.5, -0.4, 0.1];
    let zeta_dot = [1.0, -0.5, 0.2, 0.05, 0.3, 0.1, 0.2];
    for f in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
        let mut plant = TreePlant::new(
            controller.clone(),
            blocks.clone(),
            CoriolisMode::Exact(f),
            DMatrix::identity(7, 7),
        )
        .unwrap();
        let mut ff = DVector::zeros(7);
        let mut jp = DMatrix::zeros(7, 7);
        plant
            .evaluate(0.0, &q, &qd, &zeta, &zeta_dot, &p, &mut ff, &mut jp)
            .unwrap();
        let mut data = Data::new(&truth);
        let mut rhs = inverse_dynamics(&truth, &mut data, &q, &qd, &zeta, &zeta_dot, f)
            .unwrap()
            .clone();
        let mut d = DVector::zeros(7);
        damping_force(&truth, &qd, &mut d).unwrap();
        rhs += d;
        assert!(
            (&ff - &rhs).amax() <= 1e-11 * (1.0 + rhs.amax()),
            "{f:?}: {} vs {}",
            ff,
            rhs
        );
        // the mass row has a prismatic column (-a . g of the 4th vertex weight plus the
        // inertial part); the vertex differences c1..c3 cancel there: -a . g is the same at
        // every vertex
        assert!(jp[(0, 3)].abs() > 1.0, "{jp}");
        assert!(jp[(4, 3)].abs() < 1e-12, "{jp}");
    }
}

/// An uncertain block on a merged link names the body it went into and how to keep it.
#[test]
fn a_block_on_a_merged_link_says_how_to_keep_it() {
    let model = exoskeleton();
    let entries = vec![entry(
        "rigid_body",
        "imu",
        Some("upper_arm_imu_link"),
        None,
        None,
    )];
    let e = controller_from_entries(&model, &entries, true, "exo")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("merged into body 'upper_arm_link'") && e.contains("keep_links"),
        "{e}"
    );
}
