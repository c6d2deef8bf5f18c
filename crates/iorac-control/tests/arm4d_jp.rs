//! J_p of the Arm4D controller model (paper Eq. 15b) against the reference fixture
//! `model_points.json` (issue acceptance 1): `J_p_exact_python` is the authors' J_p with
//! exact Jacobian rates (inertial rows with the `+J_w^T S(w) I J_w` rotational form, i.e.
//! the body-Jacobian factorisation), and `J_p` is the authors' forward-difference version;
//! `J_p_body2_only` is the forward-difference J_p of the 7-parameter controller model of
//! paper Fig. 2 (forearm unknown).

use iorac_control::{blocks_from_entries, AnyPlant, CoriolisMode, PlantModel};
use iorac_dynamics::model_file::{load_model_file, parse_model_file};
use iorac_dynamics::Factorisation;
use nalgebra::{DMatrix, DVector};
use serde_json::Value;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn fixture() -> Value {
    let text = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/arm4d_model_points.json"),
    )
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

fn vector(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().unwrap().iter().map(vector).collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn plant(mode: CoriolisMode) -> AnyPlant {
    plant_of("controller_both.toml", mode)
}

/// The plant view of the controller model `models/arm4d/<file>`.
fn plant_of(file: &str, mode: CoriolisMode) -> AnyPlant {
    let path = root().join("models/arm4d").join(file);
    let model = load_model_file(&path).unwrap();
    let parsed = parse_model_file(&std::fs::read_to_string(&path).unwrap(), file).unwrap();
    let blocks = blocks_from_entries(&model, &parsed.uncertain, true).unwrap();
    AnyPlant::tree_view(model, blocks, mode, DMatrix::identity(4, 4)).unwrap()
}

/// Our row of each fixture parameter (fixture order m1, phi1, m2, phi2, cm1, cm2; ours is
/// upper_arm [m, phi, c], forearm [m, phi, c]).
const ROW_OF_FIXTURE: [usize; 14] = [0, 1, 2, 3, 7, 8, 9, 10, 4, 5, 6, 11, 12, 13];

fn jp_at(plant: &mut AnyPlant, point: &Value) -> DMatrix<f64> {
    let q = vector(&point["q"]);
    let qd = vector(&point["qdot"]);
    let z = vector(&point["zeta"]);
    let zd = vector(&point["zeta_dot"]);
    let mut ff = DVector::zeros(4);
    let mut jp = DMatrix::zeros(14, 4);
    plant
        .evaluate(0.0, &q, &qd, &z, &zd, &[0.0; 14], &mut ff, &mut jp)
        .unwrap();
    DMatrix::from_fn(14, 4, |i, j| jp[(ROW_OF_FIXTURE[i], j)])
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>, rows: &[usize]) -> f64 {
    let scale = rows
        .iter()
        .flat_map(|&r| b.row(r).iter().copied().collect::<Vec<_>>())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    rows.iter()
        .flat_map(|&r| (0..4).map(move |c| (r, c)))
        .map(|(r, c)| (a[(r, c)] - b[(r, c)]).abs())
        .fold(0.0, f64::max)
        / scale
}

const MASS_AND_LOAD_ROWS: [usize; 8] = [0, 4, 8, 9, 10, 11, 12, 13];
const MOMENT_ROWS: [usize; 6] = [1, 2, 3, 5, 6, 7];

#[test]
fn mass_and_load_rows_equal_the_exact_reference_for_both_factorisations() {
    let f = fixture();
    for mode in [Factorisation::Christoffel, Factorisation::BodyJacobian] {
        let mut p = plant(CoriolisMode::Exact(mode));
        let mut worst = 0.0f64;
        for point in f["points"].as_array().unwrap() {
            let jp = jp_at(&mut p, point);
            let exact = matrix(&point["J_p_exact_python"]);
            worst = worst.max(rel(&jp, &exact, &MASS_AND_LOAD_ROWS));
        }
        println!("{mode:?}: mass and load rows, max relative difference {worst:.2e}");
        assert!(worst < 1e-9, "{mode:?}: {worst}");
    }
}

/// The moment rows: with the body-Jacobian factorisation they equal the exact reference
/// (same rotational form); the Christoffel rows differ, because the Christoffel C of a
/// rotating body is not `J_w^T S(w) I J_w`, although both give the same `C qdot` (checked:
/// at zeta = qdot the rows agree).
#[test]
fn moment_rows_match_the_body_jacobian_form_and_differ_for_christoffel() {
    let f = fixture();
    let mut bj = plant(CoriolisMode::Exact(Factorisation::BodyJacobian));
    let mut ch = plant(CoriolisMode::Exact(Factorisation::Christoffel));
    let (mut worst_bj, mut min_ch) = (0.0f64, f64::INFINITY);
    for point in f["points"].as_array().unwrap() {
        let exact = matrix(&point["J_p_exact_python"]);
        worst_bj = worst_bj.max(rel(&jp_at(&mut bj, point), &exact, &MOMENT_ROWS));
        // C is linear in qdot: at rest (the fixture's first point) both forms vanish.
        if vector(&point["qdot"]).iter().any(|x| *x != 0.0) {
            min_ch = min_ch.min(rel(&jp_at(&mut ch, point), &exact, &MOMENT_ROWS));
        }
        // with zeta = qdot (and any zeta_dot) both factorisations give the same rows
        let mut same = point.clone();
        same["zeta"] = point["qdot"].clone();
        let a = jp_at(&mut bj, &same);
        let b = jp_at(&mut ch, &same);
        assert!(rel(&a, &b, &MOMENT_ROWS) < 1e-12);
    }
    println!("moment rows: body_jacobian {worst_bj:.2e}; christoffel differs (moving states) by at least {min_ch:.2e}");
    assert!(worst_bj < 1e-9);
    assert!(min_ch > 1e-3);
}

/// The forward-difference J_p of the authors (`J_p`) is reproduced by the reference mode.
#[test]
fn reference_mode_reproduces_the_forward_difference_jp() {
    let f = fixture();
    let mut r = plant(CoriolisMode::Reference { fd_step: 0.002 });
    let mut worst = 0.0f64;
    for point in f["points"].as_array().unwrap() {
        let jp = jp_at(&mut r, point);
        let fd = matrix(&point["J_p"]);
        worst = worst.max(rel(&jp, &fd, &(0..14).collect::<Vec<_>>()));
    }
    println!("reference mode vs forward-difference J_p: {worst:.2e}");
    assert!(worst < 1e-9, "{worst}");
}

/// The authors' feed-forward torque with p_hat (`u_ff_phat`, right-hand-side fixture
/// convention: the compensation torque itself) is reproduced by the reference mode.
#[test]
fn reference_mode_reproduces_the_feedforward_torque() {
    let f = fixture();
    let mut r = plant(CoriolisMode::Reference { fd_step: 0.002 });
    let mut worst = 0.0f64;
    for point in f["points"].as_array().unwrap() {
        let cm = &point["controller_model"];
        let p_fixture = vector(&cm["p_hat"]);
        let mut p = [0.0; 14];
        for (i, &row) in ROW_OF_FIXTURE.iter().enumerate() {
            p[row] = p_fixture[i];
        }
        let q = vector(&point["q"]);
        let qd = vector(&point["qdot"]);
        let mut ff = DVector::zeros(4);
        let mut jp = DMatrix::zeros(14, 4);
        r.evaluate(
            0.0,
            &q,
            &qd,
            &vector(&point["zeta"]),
            &vector(&point["zeta_dot"]),
            &p,
            &mut ff,
            &mut jp,
        )
        .unwrap();
        let expected = DVector::from_vec(vector(&cm["u_ff_phat"]));
        worst = worst.max((&ff - &expected).amax() / expected.amax());
    }
    println!("reference feed-forward vs u_ff_phat: {worst:.2e}");
    assert!(worst < 1e-9, "{worst}");
}

/// The 7-parameter controller model of Fig. 2 (`controller_body2.toml`, forearm unknown):
/// the reference mode reproduces the fixture's `J_p_body2_only`, and its rows are the
/// forearm rows of the 14-parameter J_p (the fixture's rows 5-8 and 12-14, 1-based).
#[test]
fn body2_only_jp_equals_the_fixture_and_the_forearm_rows() {
    let f = fixture();
    let mut body2 = plant_of(
        "controller_body2.toml",
        CoriolisMode::Reference { fd_step: 0.002 },
    );
    let mut both = plant(CoriolisMode::Reference { fd_step: 0.002 });
    let (mut worst_fixture, mut worst_rows) = (0.0f64, 0.0f64);
    for point in f["points"].as_array().unwrap() {
        let q = vector(&point["q"]);
        let qd = vector(&point["qdot"]);
        let z = vector(&point["zeta"]);
        let zd = vector(&point["zeta_dot"]);
        let mut ff = DVector::zeros(4);
        let mut jp = DMatrix::zeros(7, 4);
        body2
            .evaluate(0.0, &q, &qd, &z, &zd, &[0.0; 7], &mut ff, &mut jp)
            .unwrap();
        let expected = matrix(&point["J_p_body2_only"]);
        let all: Vec<usize> = (0..7).collect();
        worst_fixture = worst_fixture.max(rel(&jp, &expected, &all));
        let full = jp_at(&mut both, point);
        let forearm = DMatrix::from_fn(7, 4, |i, j| full[([4, 5, 6, 7, 11, 12, 13][i], j)]);
        worst_rows = worst_rows.max(rel(&forearm, &expected, &all));
    }
    println!(
        "J_p body 2 only: vs fixture {worst_fixture:.2e}, forearm rows of J_p {worst_rows:.2e}"
    );
    assert!(worst_fixture < 1e-9, "{worst_fixture}");
    assert!(worst_rows < 1e-9, "{worst_rows}");
}
