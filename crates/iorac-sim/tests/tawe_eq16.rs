//! Paper Eq. (16) on the reduced TAWE model, for each parameter block and for all three
//! together, at random consistent states of the closed chain:
//! `J_p,r^T p + u_f,r = M_r(p) zeta_dot + C_r(p) zeta + h_r(p)`.
//!
//! The left-hand side is the controller's reduced plant view ([`ReducedPlant`] over the
//! TAWE controller model with the hand, damping and BMFLC blocks). The right-hand side comes
//! from a different code path: the dynamics crate's reduced model (`M_r = T^T M T`,
//! `C_r = T^T C T + T^T M Tdot`, `h_r = T^T (g + D qdot)`) of a model that holds `p`
//! explicitly (the hand load's mass and tensor, point weights at the four tetrahedron
//! vertices, joint damping), plus the BMFLC torques on the two wrist coordinates.

use std::path::PathBuf;

use iorac_control::{CoriolisMode, ParameterBlock, PlantModel, ReducedPlant, TreePlant};
use iorac_dynamics::model_file::{
    build_constraints, build_model, parse_model_file, InertiaAbout, ModelFile, PointWeightEntry,
};
use iorac_dynamics::{
    consistent_state, reduced_dynamics, tangent_basis_derivative, Factorisation, Model,
    NewtonSettings, ReducedData, Reduction,
};
use nalgebra::{DMatrix, DVector, Matrix3};
use proptest::prelude::*;

const VERTICES: [&str; 4] = [
    "Handmpt1Frame",
    "Handmpt2Frame",
    "Handmpt3Frame",
    "Handmpt4Frame",
];
/// BMFLC lines (Hz) of the test: a short grid keeps the case count reasonable.
const LINES_HZ: [f64; 3] = [2.0, 4.5, 7.0];

fn controller_file() -> (ModelFile, PathBuf) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/tawe/controller.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    (parse_model_file(&text, "controller.toml").unwrap(), path)
}

fn build(file: &ModelFile, path: &std::path::Path) -> (Model, Reduction) {
    let model = build_model(file, "controller.toml", path.parent().unwrap()).unwrap();
    let (set, independent) = build_constraints(file, &model, "controller.toml").unwrap();
    let reduction = Reduction::new(&model, set, &independent.unwrap()).unwrap();
    (model, reduction)
}

/// Which blocks a case uses.
#[derive(Clone, Copy, Debug)]
struct Blocks {
    hand: bool,
    damping: bool,
    bmflc: bool,
}

fn blocks(model: &Model, which: Blocks) -> Vec<ParameterBlock> {
    let mut b = Vec::new();
    if which.hand {
        b.push(ParameterBlock::PaperBodyFullInertia {
            name: "hand".into(),
            body: model.body_index("hand_load").unwrap(),
            vertices: VERTICES.map(|v| model.frame_index(v).unwrap()),
        });
    }
    if which.damping {
        b.push(ParameterBlock::JointDamping {
            name: "damping".into(),
            coordinates: (0..model.nq()).collect(),
        });
    }
    if which.bmflc {
        b.push(ParameterBlock::Bmflc {
            name: "bmflc".into(),
            coordinates: vec![
                model.coordinate_index("rud").unwrap(),
                model.coordinate_index("fe").unwrap(),
            ],
            frequencies: LINES_HZ.iter().map(|f| f * std::f64::consts::TAU).collect(),
            time_in_regressor: true,
        });
    }
    b
}

/// The truth model: the controller model with the hand load `hand` (m, tensor), vertex
/// masses and damping `damping` (model order).
fn truth_model(hand: &[f64], damping: &[f64], path: &std::path::Path) -> (Model, Reduction) {
    let (mut file, _) = controller_file();
    file.validate_inertia = Some(false);
    let names: Vec<String> = {
        let (m, _) = build(&file, path);
        m.coordinate_names()
    };
    for b in &mut file.bodies {
        if b.name == "hand_load" {
            b.mass = hand[0];
            b.com = [0.0; 3];
            b.inertia = [hand[1], hand[2], hand[3], hand[4], hand[5], hand[6]];
            b.inertia_about = InertiaAbout::Origin;
        }
        if let Some(j) = &b.joint {
            if let Some(k) = names.iter().position(|n| n == j) {
                b.damping = Some(damping[k]);
            }
        }
    }
    let c = [
        hand[7],
        hand[8],
        hand[9],
        hand[0] - hand[7] - hand[8] - hand[9],
    ];
    for (k, v) in VERTICES.iter().enumerate() {
        file.point_weights.push(PointWeightEntry {
            frame: v.to_string(),
            mass: c[k],
        });
    }
    build(&file, path)
}

fn v(n: usize, lo: f64, hi: f64) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(lo..hi, n)
}

#[allow(clippy::too_many_arguments)]
fn check(
    which: Blocks,
    q_r: &[f64],
    qd_r: &[f64],
    zeta: &[f64],
    zeta_dot: &[f64],
    hand_raw: &[f64],
    damping: &[f64],
    bmflc: &[f64],
    t: f64,
) -> Result<(), TestCaseError> {
    let (file, path) = controller_file();
    let (model, reduction) = build(&file, &path);
    let n = model.nq();
    let ind = reduction.independent().to_vec();
    // consistent state
    let mut rd = ReducedData::new(&model, &reduction);
    let mut q = vec![0.0; n];
    q[ind[0]] = q_r[0];
    q[ind[1]] = q_r[1];
    let mut qdot = vec![0.0; n];
    consistent_state(
        &model,
        &reduction,
        &mut rd,
        &mut q,
        qd_r,
        &mut qdot,
        &NewtonSettings::default(),
    )
    .unwrap();
    // parameters: a positive definite tensor from the raw entries
    let l = Matrix3::new(
        hand_raw[1],
        0.0,
        0.0,
        hand_raw[2],
        hand_raw[4],
        0.0,
        hand_raw[3],
        hand_raw[5],
        hand_raw[6],
    );
    let i = l * l.transpose() * 1e-2 + Matrix3::identity() * 1e-4;
    let hand = [
        hand_raw[0],
        i[(0, 0)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 1)],
        i[(1, 2)],
        i[(2, 2)],
        hand_raw[7],
        hand_raw[8],
        hand_raw[9],
    ];
    let mut p = Vec::new();
    if which.hand {
        p.extend_from_slice(&hand);
    }
    if which.damping {
        p.extend_from_slice(damping);
    }
    if which.bmflc {
        p.extend_from_slice(bmflc);
    }
    // left-hand side: the plant view
    let tree = TreePlant::new(
        model.clone(),
        blocks(&model, which),
        CoriolisMode::Exact(Factorisation::Christoffel),
        DMatrix::identity(n, n),
    )
    .unwrap();
    let mut plant = ReducedPlant::new(tree, ind.clone(), 2).unwrap();
    tangent_basis_derivative(&model, &reduction, &mut rd, &q, &qdot).unwrap();
    let mut motor = DMatrix::zeros(2, n);
    motor[(0, model.coordinate_index("w1").unwrap())] = 1.0;
    motor[(1, model.coordinate_index("w2").unwrap())] = 1.0;
    plant
        .set_state(
            &q,
            rd.tangent_basis(),
            rd.tangent_basis_derivative(),
            &motor,
        )
        .unwrap();
    let mut ff = DVector::zeros(2);
    let mut jp = DMatrix::zeros(plant.np(), 2);
    let qr = [q[ind[0]], q[ind[1]]];
    plant
        .evaluate(t, &qr, qd_r, zeta, zeta_dot, &p, &mut ff, &mut jp)
        .unwrap();
    // right-hand side: the reduced model of the model holding p
    let zero_hand = [0.0; 10];
    let zero_damping = vec![0.0; n];
    let (tm, tr) = truth_model(
        if which.hand { &hand } else { &zero_hand },
        if which.damping {
            damping
        } else {
            &zero_damping
        },
        &path,
    );
    let mut trd = ReducedData::new(&tm, &tr);
    let red = reduced_dynamics(&tm, &tr, &mut trd, &q, &qdot, Factorisation::Christoffel).unwrap();
    let mut expected = red.mass() * DVector::from_column_slice(zeta_dot)
        + red.coriolis() * DVector::from_column_slice(zeta)
        + red.h();
    if which.bmflc {
        let eta = LINES_HZ.len();
        for ch in 0..2 {
            for (k, f) in LINES_HZ.iter().enumerate() {
                let (s, c) = (f * std::f64::consts::TAU * t).sin_cos();
                expected[ch] += bmflc[ch * 2 * eta + k] * s + bmflc[ch * 2 * eta + eta + k] * c;
            }
        }
    }
    // the same T in both views
    prop_assert!((red.tangent_basis() - rd.tangent_basis()).amax() < 1e-15);
    let err = (&ff - &expected).amax();
    prop_assert!(
        err <= 1e-12 * (1.0 + expected.amax()),
        "{which:?}: |lhs - rhs| = {err:e}, rhs = {expected}"
    );
    // J_p,r^T p is the parameter-dependent part
    let mut ff0 = DVector::zeros(2);
    plant
        .evaluate(
            t,
            &qr,
            qd_r,
            zeta,
            zeta_dot,
            &vec![0.0; p.len()],
            &mut ff0,
            &mut jp,
        )
        .unwrap();
    let via = jp.transpose() * DVector::from_column_slice(&p) + ff0;
    prop_assert!((&via - &ff).amax() <= 1e-13 * (1.0 + ff.amax()));
    // M_r(p) of the view equals the truth's reduced inertia
    let mut m_r = DMatrix::zeros(2, 2);
    plant.inertia_matrix_at(&qr, &p, &mut m_r).unwrap();
    prop_assert!((&m_r - red.mass()).amax() <= 1e-13 * (1.0 + red.mass().amax()));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    #[test]
    fn eq16_on_the_reduced_tawe_model(q_r in v(2, -0.4, 0.4), fe_scale in 1.0..2.0f64,
                                      qd_r in v(2, -2.0, 2.0), zeta in v(2, -2.0, 2.0),
                                      zeta_dot in v(2, -5.0, 5.0),
                                      hand in v(10, -0.5, 1.0), damping in v(9, 0.0, 0.2),
                                      bmflc in v(12, -0.3, 0.3), t in 0.0..120.0f64) {
        let q_r = [q_r[0], q_r[1] * fe_scale];
        for which in [
            Blocks { hand: true, damping: false, bmflc: false },
            Blocks { hand: false, damping: true, bmflc: false },
            Blocks { hand: false, damping: false, bmflc: true },
            Blocks { hand: true, damping: true, bmflc: true },
        ] {
            check(which, &q_r, &qd_r, &zeta, &zeta_dot, &hand, &damping, &bmflc, t)?;
        }
    }
}
