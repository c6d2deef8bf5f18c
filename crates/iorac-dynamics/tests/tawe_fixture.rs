//! The TAWE model files (models/tawe) against the reference model functions
//! (`tests/data/tawe_model_points.json`, values computed by the authors' code, docs/models/tawe.md#fixtures):
//! frames, M, C qdot, gravity and damping forces, input Jacobian, constraint residual and
//! Jacobian, the velocity products, T, Tdot, M_r, C_r qdot_r, h_r and the reduced input
//! Jacobian, for the plant (`sim`) and the controller (`ctrl`) parameter sets.
//!
//! Sign conventions: the reference's generalized forces are right-hand-side quantities of
//! `M qddot = ...`; iorac's are on the left (`M qddot + C qdot + g + D qdot = tau`), so
//! `C qdot = -GF_inertial`, `g = -(gravity columns)`, `D qdot = -(damping columns)`.
//! Coordinates: the model order is (rud, sp, fe, w1..w6), the reference order
//! (RUD, FE, SP, w1..w6); every comparison permutes.
//!
//! Error measure: `max |ours - reference| / max |reference|` per quantity and point.

mod tawe_common;

use iorac_dynamics::model_file::ConstrainedModel;
use iorac_dynamics::*;
use nalgebra::{DMatrix, Matrix3, Vector3};
use serde_json::Value;
use tawe_common::*;

/// Exact quantities: the reference agrees with an independent model to ~1e-14 (docs/models/tawe.md#fixtures).
const EXACT: f64 = 1e-9;
/// Central differences of step 1e-6 in the fixture (`*_cd`): truncation ~h^2 = 1e-12 and
/// round-off ~eps/h = 2e-10 of the differenced quantity; 1e-8 leaves a factor 10 or more.
const DIFFERENCED: f64 = 1e-8;

fn fixture() -> Value {
    let text = include_str!("data/tawe_model_points.json");
    serde_json::from_str(text).expect("fixture parses")
}

fn vector(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().expect("rows").iter().map(vector).collect()
}

fn flat(m: &[Vec<f64>]) -> Vec<f64> {
    m.iter().flatten().copied().collect()
}

/// Our matrix in reference order: `rows`/`cols` map reference index -> model index (None =
/// identity).
fn reordered(m: &DMatrix<f64>, rows: Option<&[usize]>, cols: Option<&[usize]>) -> Vec<f64> {
    let r = |i: usize| rows.map_or(i, |p| p[i]);
    let c = |j: usize| cols.map_or(j, |p| p[j]);
    let mut out = Vec::with_capacity(m.len());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            out.push(m[(r(i), c(j))]);
        }
    }
    out
}

/// The model of an evaluation: the plant, or the controller with the estimated hand load
/// p_hat1(1..7) (mass at the ArmIMU2Adjust origin, tensor about it; docs/models/tawe.md#hand-block).
fn evaluation_model(fix: &Value, which: &str) -> ConstrainedModel {
    if which == "sim" {
        return plant();
    }
    let mut cm = controller();
    let p = vector(&fix["pHat1_ctrl"]);
    let inertia = SpatialInertia {
        mass: p[0],
        first_moment: Vector3::zeros(),
        rotational: Matrix3::new(p[1], p[2], p[3], p[2], p[4], p[5], p[3], p[5], p[6]),
    };
    let body = cm.model.body_index("hand_load").expect("hand_load body");
    cm.model = cm
        .model
        .with_body_inertia(body, inertia)
        .expect("inertia set");
    cm
}

struct Comparison {
    name: &'static str,
    tolerance: f64,
    worst: f64,
}

fn record(
    out: &mut Vec<Comparison>,
    name: &'static str,
    tol: f64,
    ours: &[f64],
    reference: &[f64],
) {
    let e = relative(ours, reference);
    match out.iter_mut().find(|c| c.name == name) {
        Some(c) => c.worst = c.worst.max(e),
        None => out.push(Comparison {
            name,
            tolerance: tol,
            worst: e,
        }),
    }
}

/// Every comparison of one parameter set over all fixture points.
fn compare(which: &str) -> Vec<Comparison> {
    let fix = fixture();
    let cm = evaluation_model(&fix, which);
    let model = &cm.model;
    let reduction = cm.reduction().expect("reduction");
    let perm = permutation(model);
    let n = model.nq();
    assert_eq!(n, 9);
    let u_key = if which == "sim" { "u_sim" } else { "u_ctrl" };
    let u = vector(&fix[u_key]);
    let mut data = Data::new(model);
    let mut cdata = ConstraintData::new(model, &cm.constraints);
    let mut rd = ReducedData::new(model, &reduction);
    let mut out = Vec::new();
    let points = fix["points"].as_array().expect("points");
    assert_eq!(points.len(), 4);
    for pt in points {
        let ev = &pt[which];
        let q = to_model(&perm, &vector(&pt["q"]));
        let qd = to_model(&perm, &vector(&pt["qdot"]));

        // Frames 2..26: positions and chain-propagated quaternions.
        let names = [
            "ArmIMU1Frame",
            "ArmBaseDevFrame",
            "ArmDevFlexFrame",
            "ArmIMU2Frame",
            "ArmIMU2AdjustFrame",
            "ArmHandCOM",
            "Handmpt1Frame",
            "Handmpt2Frame",
            "Handmpt3Frame",
            "Handmpt4Frame",
            "ExoIMU1Frame",
            "ExoMedFrame",
            "ExoPanFrame",
            "ExoLink12Frame",
            "ExoLink23Frame",
            "ExoLink34Frame",
            "ExoLink45Frame",
            "ExoAttachFrame",
            "ExoIMU2Frame",
            "ExoPanCOM",
            "ExoLink1COM",
            "ExoLink2COM",
            "ExoLink3COM",
            "ExoLink4COM",
            "ExoLinkJointCOM",
        ];
        let fpos = matrix(&ev["frame_pos"]);
        let fquat = matrix(&ev["frame_quat"]);
        forward_kinematics(model, &mut data, &q).unwrap();
        for (k, name) in names.iter().enumerate() {
            let f = model.frame_index(name).unwrap();
            let pose = frame_pose(model, &data, f).unwrap();
            let col = k + 1;
            let rp: Vec<f64> = (0..3).map(|i| fpos[i][col]).collect();
            let rq: Vec<f64> = (0..4).map(|i| fquat[i][col]).collect();
            record(
                &mut out,
                "frame positions",
                EXACT,
                pose.translation.as_slice(),
                &rp,
            );
            let mu = frame_quaternion(model, &q, f).unwrap();
            record(&mut out, "frame quaternions (signed)", EXACT, &mu, &rq);
        }

        // M.
        let m = inertia_matrix(model, &mut data, &q).unwrap().clone();
        let mref = flat(&matrix(&ev["M"]));
        record(
            &mut out,
            "M",
            EXACT,
            &reordered(&m, Some(&perm), Some(&perm)),
            &mref,
        );

        // C qdot = bias - g; gravity; damping.
        let g = generalized_gravity(model, &mut data, &q).unwrap().clone();
        let bias = bias_force(model, &mut data, &q, &qd).unwrap().clone();
        let cqd: Vec<f64> = (0..n).map(|i| bias[i] - g[i]).collect();
        let gfi: Vec<f64> = vector(&ev["GF_inertial"]).iter().map(|x| -x).collect();
        record(
            &mut out,
            "C qdot (bias - g)",
            EXACT,
            &to_reference(&perm, &cqd),
            &gfi,
        );
        let c = coriolis_matrix(model, &mut data, &q, &qd, Factorisation::Christoffel).unwrap();
        let cqd = c * nalgebra::DVector::from_column_slice(&qd);
        record(
            &mut out,
            "C qdot (C matrix)",
            EXACT,
            &to_reference(&perm, cqd.as_slice()),
            &gfi,
        );
        let cols = matrix(&ev["GF_force_cols"]);
        let gref: Vec<f64> = (0..n)
            .map(|i| -(2..9).map(|j| cols[i][j]).sum::<f64>())
            .collect();
        record(
            &mut out,
            "gravity g",
            EXACT,
            &to_reference(&perm, g.as_slice()),
            &gref,
        );
        let mut damping = nalgebra::DVector::zeros(n);
        damping_force(model, &qd, &mut damping).unwrap();
        let dref: Vec<f64> = (0..n).map(|i| -(cols[i][0] + cols[i][1])).collect();
        if which == "sim" {
            record(
                &mut out,
                "damping D qdot",
                EXACT,
                &to_reference(&perm, damping.as_slice()),
                &dref,
            );
        } else {
            assert!(damping.amax() == 0.0 && dref.iter().all(|x| *x == 0.0));
        }

        // Input Jacobian.
        let jac_u = input_jacobian(model, &mut data, &q).unwrap();
        let uref = flat(&matrix(&ev["JacU"]));
        record(
            &mut out,
            "input Jacobian JacU",
            EXACT,
            &reordered(&jac_u, Some(&perm), None),
            &uref,
        );
        let gfu = &jac_u * nalgebra::DVector::from_column_slice(&u);
        record(
            &mut out,
            "input force JacU u",
            EXACT,
            &to_reference(&perm, gfu.as_slice()),
            &vector(&ev["GF_input"]),
        );

        // Constraints.
        let set = &cm.constraints;
        let r = set.residual(model, &mut data, &mut cdata, &q).unwrap();
        assert!(r.amax() < 1e-15, "residual {r}");
        let j = set
            .jacobian(model, &mut data, &mut cdata, &q)
            .unwrap()
            .clone();
        record(
            &mut out,
            "constraint Jacobian",
            EXACT,
            &reordered(&j, None, Some(&perm)),
            &flat(&matrix(&ev["JacCons"])),
        );
        let kappa = set
            .velocity_product(
                model,
                &mut data,
                &mut cdata,
                &q,
                &qd,
                VelocityProduct::Exact,
            )
            .unwrap()
            .clone();
        record(
            &mut out,
            "Jdot qdot vs dJqd_cd",
            DIFFERENCED,
            kappa.as_slice(),
            &vector(&ev["dJqd_cd"]),
        );
        let kref = set
            .velocity_product(
                model,
                &mut data,
                &mut cdata,
                &q,
                &qd,
                VelocityProduct::Reference,
            )
            .unwrap()
            .clone();
        record(
            &mut out,
            "reference kappa vs CorCons_ref",
            EXACT,
            kref.as_slice(),
            &vector(&ev["CorCons_ref"]),
        );
        // Soft-constraint term c (r + J qdot) vanishes at consistent states (absolute).
        let c = 100.0;
        let rq = set
            .residual(model, &mut data, &mut cdata, &q)
            .unwrap()
            .clone();
        let soft = (&rq + &j * nalgebra::DVector::from_column_slice(&qd)) * c;
        let soft_ref = vector(&ev["GFCons"]);
        for (a, b) in soft.iter().zip(&soft_ref) {
            assert!((a - b).abs() < 1e-12, "GFCons {a} vs {b}");
        }

        // Reduced model.
        let red = reduced_dynamics(
            model,
            &reduction,
            &mut rd,
            &q,
            &qd,
            Factorisation::Christoffel,
        )
        .unwrap();
        let t = red.tangent_basis().clone();
        record(
            &mut out,
            "T",
            EXACT,
            &reordered(&t, Some(&perm), None),
            &flat(&matrix(&ev["T"])),
        );
        let tdot = red.tangent_basis_derivative().clone();
        record(
            &mut out,
            "Tdot vs Tdot_cd",
            DIFFERENCED,
            &reordered(&tdot, Some(&perm), None),
            &flat(&matrix(&ev["Tdot_cd"])),
        );
        record(
            &mut out,
            "M_r",
            EXACT,
            &red.mass().as_slice_row_major(),
            &flat(&matrix(&ev["Mr"])),
        );
        record(
            &mut out,
            "C_r qdot_r vs Cr_qd_cd",
            DIFFERENCED,
            red.coriolis_qdot().as_slice(),
            &vector(&ev["Cr_qd_cd"]),
        );
        let tetra_u = nalgebra::DVector::from_column_slice(&u[4..8]);
        let tetra_lhs = -(jac_u.columns(4, 4) * tetra_u);
        let hr = red.h() + t.transpose() * tetra_lhs;
        record(&mut out, "h_r", EXACT, hr.as_slice(), &vector(&ev["hr"]));
        let mut jur = DMatrix::zeros(2, 8);
        reduced_input_jacobian(red, &jac_u, &mut jur).unwrap();
        record(
            &mut out,
            "reduced input Jacobian T^T JacU",
            EXACT,
            &jur.as_slice_row_major(),
            &flat(&matrix(&ev["Jur"])),
        );
        // M_r symmetric and consistent velocities: J T = 0, qdot = T qdot_r.
        let jt = &j * &t;
        assert!(jt.amax() < 1e-14, "J T = {jt}");
        let qr = [
            qd[reduction.independent()[0]],
            qd[reduction.independent()[1]],
        ];
        let lifted = &t * nalgebra::Vector2::new(qr[0], qr[1]);
        record(&mut out, "qdot = T qdot_r", EXACT, lifted.as_slice(), &qd);
    }
    out
}

/// Row-major flattening of a small matrix.
trait RowMajor {
    fn as_slice_row_major(&self) -> Vec<f64>;
}
impl RowMajor for DMatrix<f64> {
    fn as_slice_row_major(&self) -> Vec<f64> {
        reordered(self, None, None)
    }
}

fn check(which: &str) {
    let results = compare(which);
    println!("TAWE fixture, parameter set '{which}': max relative difference over 4 states");
    for c in &results {
        println!(
            "  {:<36} {:.2e}   (tolerance {:.0e})",
            c.name, c.worst, c.tolerance
        );
    }
    for c in &results {
        assert!(
            c.worst <= c.tolerance,
            "{which}: {} differs by {:.3e} > {:.0e}",
            c.name,
            c.worst,
            c.tolerance
        );
    }
}

#[test]
fn plant_model_matches_the_reference() {
    check("sim");
}

#[test]
fn controller_model_matches_the_reference() {
    check("ctrl");
}

/// `Jdot qdot` of the closure rows from the exact `Jdot` matrix equals the frames' classical
/// accelerations (`frame_jdot_qdot`), an independent computation in the crate.
#[test]
fn closure_velocity_product_matches_frame_accelerations() {
    let fix = fixture();
    let cm = plant();
    let model = &cm.model;
    let perm = permutation(model);
    let mut data = Data::new(model);
    let mut cdata = ConstraintData::new(model, &cm.constraints);
    let a = model.frame_index("ArmIMU2Frame").unwrap();
    let b = model.frame_index("ExoIMU2Frame").unwrap();
    for pt in fix["points"].as_array().unwrap() {
        let q = to_model(&perm, &vector(&pt["q"]));
        let qd = to_model(&perm, &vector(&pt["qdot"]));
        let kappa = cm
            .constraints
            .velocity_product(
                model,
                &mut data,
                &mut cdata,
                &q,
                &qd,
                VelocityProduct::Exact,
            )
            .unwrap()
            .clone();
        let (la, _) = frame_jdot_qdot(model, &mut data, &q, &qd, a).unwrap();
        let (lb, _) = frame_jdot_qdot(model, &mut data, &q, &qd, b).unwrap();
        let d = la - lb;
        let e = relative(&kappa.as_slice()[0..3], d.as_slice());
        assert!(e < 1e-13, "position rows of Jdot qdot differ by {e:.2e}");
    }
}
