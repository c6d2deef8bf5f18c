//! Shared helpers of the TAWE tests: the model files, the coordinate order of the reference,
//! the reference's input map (docs/models/tawe.md#inputs) and the error measure.
#![allow(dead_code)]

use std::path::PathBuf;

use iorac_dynamics::model_file::{load_constrained_model_file, ConstrainedModel};
use iorac_dynamics::{frame_jacobian, frame_pose, Data, Model, Result};
use nalgebra::{DMatrix, Vector3};

/// Gravity of the reference (p1), m/s^2.
pub const G: f64 = 9.8067;

/// Joint names in the reference order of q (θ_RUD, θ_FE, θ_SP, w1..w6; docs/models/tawe.md#coordinates).
pub const REFERENCE_ORDER: [&str; 9] = ["rud", "fe", "sp", "w1", "w2", "w3", "w4", "w5", "w6"];

pub fn model_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/tawe")
        .join(name)
}

/// The true plant (`sim` parameters).
pub fn plant() -> ConstrainedModel {
    load_constrained_model_file(&model_path("plant.toml")).expect("models/tawe/plant.toml loads")
}

/// The controller model (`ctrl` parameters, estimated body empty).
pub fn controller() -> ConstrainedModel {
    load_constrained_model_file(&model_path("controller.toml"))
        .expect("models/tawe/controller.toml loads")
}

/// `perm[i]` = model index of reference coordinate `i`.
pub fn permutation(model: &Model) -> Vec<usize> {
    REFERENCE_ORDER
        .iter()
        .map(|j| model.coordinate_index(j).expect("TAWE joint exists"))
        .collect()
}

/// Reference-ordered vector -> model-ordered vector.
pub fn to_model(perm: &[usize], x: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; x.len()];
    for (i, &p) in perm.iter().enumerate() {
        out[p] = x[i];
    }
    out
}

/// Model-ordered vector -> reference order.
pub fn to_reference(perm: &[usize], x: &[f64]) -> Vec<f64> {
    perm.iter().map(|&p| x[p]).collect()
}

/// The reference's input Jacobian JacU (nq x 8, model row order; docs/models/tawe.md#inputs): columns user
/// RUD, user FE, servo 1, servo 2, tetrahedron vertex loads 1-4 (right-hand side).
pub fn input_jacobian(model: &Model, data: &mut Data, q: &[f64]) -> Result<DMatrix<f64>> {
    let n = model.nq();
    let mut b = DMatrix::zeros(n, 8);
    let f = |name: &str| model.frame_index(name);
    let axis = |data: &mut Data, frame: &str, e: Vector3<f64>| -> Result<Vector3<f64>> {
        iorac_dynamics::forward_kinematics(model, data, q)?;
        Ok(frame_pose(model, data, f(frame)?)?.rotation * e)
    };
    let angular = |data: &mut Data, frame: &str| -> Result<DMatrix<f64>> {
        Ok(frame_jacobian(model, data, q, f(frame)?)?
            .rows(3, 3)
            .into_owned())
    };
    let linear = |data: &mut Data, frame: &str| -> Result<DMatrix<f64>> {
        Ok(frame_jacobian(model, data, q, f(frame)?)?
            .rows(0, 3)
            .into_owned())
    };
    let a1 = axis(data, "ArmBaseDevFrame", Vector3::z())?;
    let a2 = axis(data, "ArmDevFlexFrame", Vector3::x())?;
    let a3 = axis(data, "ExoPanFrame", Vector3::z())?;
    let a4 = axis(data, "ExoLink12Frame", Vector3::x())?;
    let jh = angular(data, "ArmHandCOM")?;
    let jp = angular(data, "ExoPanCOM")?;
    let jl = angular(data, "ExoLink1COM")?;
    b.set_column(0, &(jh.transpose() * a1));
    b.set_column(1, &(jh.transpose() * a2));
    b.set_column(2, &(jp.transpose() * a3));
    b.set_column(3, &((jl - &jp).transpose() * a4));
    for k in 0..4 {
        let jv = linear(data, &format!("Handmpt{}Frame", k + 1))?;
        b.set_column(4 + k, &(jv.transpose() * Vector3::new(0.0, 0.0, -G)));
    }
    Ok(b)
}

/// max |a - b| / max |b|.
pub fn relative(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0_f64, |m, (x, y)| m.max((x - y).abs()));
    diff / scale
}

/// A consistent state of the closed chain: the independent coordinates `q_r` (RUD, FE) and
/// rates `qdot_r`, the dependent ones solved by Newton from zero; returns `(q, qdot)`.
pub fn consistent(
    model: &Model,
    reduction: &iorac_dynamics::Reduction,
    rd: &mut iorac_dynamics::ReducedData,
    q_r: [f64; 2],
    qdot_r: [f64; 2],
) -> Result<(Vec<f64>, Vec<f64>)> {
    let mut q = vec![0.0; model.nq()];
    for (k, &c) in reduction.independent().iter().enumerate() {
        q[c] = q_r[k];
    }
    let mut qdot = vec![0.0; model.nq()];
    iorac_dynamics::consistent_state(
        model,
        reduction,
        rd,
        &mut q,
        &qdot_r,
        &mut qdot,
        &iorac_dynamics::NewtonSettings::default(),
    )?;
    Ok((q, qdot))
}
