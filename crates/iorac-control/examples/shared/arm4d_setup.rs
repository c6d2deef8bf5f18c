//! The Arm4D controller of the `arm4d_step` bench (the controller_both model, both
//! uncertain bodies, 14 parameters) and its benchmark state, shared by the bench and the
//! `arm4d_steps` example (included with `#[path]`).

#![allow(dead_code)]

use std::path::PathBuf;

use iorac_control::{AnyPlant, Controller, CoriolisMode, Feedback, Gains, ParameterBlock};
use iorac_dynamics::model_file::load_model_file;
use iorac_dynamics::Model;
use nalgebra::{DMatrix, DVector};

/// The benchmark state: q, qdot and the reference r, rdot, rddot (rad, rad/s, rad/s^2).
pub const Q: [f64; 4] = [0.55, -1.0, -0.8, 1.1];
pub const QDOT: [f64; 4] = [0.3, -0.2, 0.5, -0.4];
pub const R: [f64; 4] = [0.5, -1.05, -0.75, 1.05];
pub const RDOT: [f64; 4] = [0.25, -0.3, 0.45, -0.35];
pub const RDDOT: [f64; 4] = [-0.8, 0.6, 0.4, -0.9];

/// The Arm4D model file `name` of the repository.
pub fn model(name: &str) -> Model {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/arm4d")
        .join(name);
    load_model_file(&path).expect("Arm4D model file")
}

/// The two uncertain bodies as paper bodies (mass, principal moments, tetrahedron vertices).
pub fn blocks(m: &Model) -> Vec<ParameterBlock> {
    let block = |name: &str, body: &str, link: &str| ParameterBlock::PaperBody {
        name: name.into(),
        body: m.body_index(body).expect("body"),
        vertices: [1, 2, 3, 4].map(|j| m.frame_index(&format!("{link}Tetra{j}")).expect("vertex")),
    };
    vec![
        block("body1", "upper_arm", "Link3"),
        block("body2", "forearm", "Link4"),
    ]
}

/// The IO-RAC controller of the bench with Coriolis form `mode`.
pub fn controller(mode: CoriolisMode) -> Controller<AnyPlant> {
    let m = model("controller_both.toml");
    let plant = AnyPlant::tree_view(m.clone(), blocks(&m), mode, DMatrix::identity(4, 4))
        .expect("plant view");
    let gamma = [
        2.0, 0.2, 0.2, 0.2, 2.0, 2.0, 2.0, 2.0, 0.2, 0.2, 0.2, 2.0, 2.0, 2.0,
    ];
    let gains = Gains {
        k1: DMatrix::identity(4, 4) * 4.0,
        k2: DMatrix::identity(4, 4) * 0.25,
        k3: DMatrix::identity(4, 4) * 2.0,
        c1: 2.0,
        c2: 2.0,
        jw: DMatrix::from_diagonal(&DVector::from_column_slice(&[1.2, 0.4, 1.2, 0.4])),
        gamma_inv: DMatrix::from_diagonal(&DVector::from_column_slice(&gamma)),
    };
    let p0 = [
        3.0, 0.1, 0.05, 0.1, 0.4, 1.5, 0.9, 4.0, 0.8, 0.2, 0.9, -0.2, 1.6, 0.6,
    ];
    Controller::new(plant, gains, Feedback::IoRac, &p0, vec![true; 14]).expect("controller")
}
