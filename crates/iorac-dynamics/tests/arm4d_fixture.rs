//! The Arm4D model files (models/arm4d/*.toml, docs/models/arm4d.md#coordinates) against the reference
//! values of the authors' generated MATLAB model functions (tests/data/arm4d_model_points.json,
//! values computed by the authors' code, docs/models/arm4d.md#fixtures): plant M, gravity, damping, C qdot and
//! forward dynamics; the controller's nominal and estimated M, its known-part forces and the
//! load-tetrahedron weights. Everything through the public API, to 1e-9 relative.
//!
//! The fixture puts efforts on the right-hand side (`M qddot = -C qdot + gen_force + tau`);
//! this crate puts them on the left (`M qddot + C qdot + g + D qdot = tau`), so
//! `gravity = -g`, `damping = -D qdot`, `gen_force = -(g + D qdot)`.

use std::path::{Path, PathBuf};

use iorac_dynamics::model_file::{load_model_file, model_from_toml_str};
use iorac_dynamics::{
    bias_force, damping_force, forward_dynamics, frame_jacobian, generalized_gravity,
    inertia_matrix, Data, Model, Result, SpatialInertia,
};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde_json::Value;

/// Relative tolerance of every comparison (norm-wise, max-abs error over max-abs value).
const TOLERANCE: f64 = 1e-9;

fn models_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/arm4d")
}

fn load(name: &str) -> Result<Model> {
    load_model_file(&models_dir().join(name))
}

fn fixture() -> Value {
    serde_json::from_str(include_str!("data/arm4d_model_points.json"))
        .expect("fixture is valid JSON")
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn vector(v: &Value) -> DVector<f64> {
    DVector::from_vec(numbers(v))
}

/// A row-major nested list as a matrix.
fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().expect("rows").iter().map(numbers).collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

/// `max|a - b| / max|b|` (the absolute difference when `b` is zero).
fn relative(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape());
    let d = (a - b).amax();
    let s = b.amax();
    if s == 0.0 {
        d
    } else {
        d / s
    }
}

fn as_matrix(v: &DVector<f64>) -> DMatrix<f64> {
    DMatrix::from_column_slice(v.len(), 1, v.as_slice())
}

/// Largest relative difference per quantity, printed and checked at the end of a test.
#[derive(Default)]
struct Worst(Vec<(String, f64)>);

impl Worst {
    fn record(&mut self, what: &str, a: &DMatrix<f64>, b: &DMatrix<f64>) {
        let r = relative(a, b);
        assert!(r.is_finite(), "{what}: non-finite difference");
        match self.0.iter_mut().find(|(n, _)| n == what) {
            Some((_, worst)) => *worst = worst.max(r),
            None => self.0.push((what.to_string(), r)),
        }
    }
    fn vector(&mut self, what: &str, a: &DVector<f64>, b: &DVector<f64>) {
        self.record(what, &as_matrix(a), &as_matrix(b));
    }
    fn check(&self, test: &str) {
        for (what, r) in &self.0 {
            eprintln!("{test}: {what}: max relative difference {r:.3e}");
        }
        for (what, r) in &self.0 {
            assert!(
                *r <= TOLERANCE,
                "{test}: {what} differs by {r:.3e} relative"
            );
        }
    }
}

/// Generalized weight of a unit mass at the origin of each frame, one row per frame, right-
/// hand side: row j = J_v(x_j)^T gravity.
fn unit_weights(model: &Model, data: &mut Data, q: &[f64], frames: &[&str]) -> DMatrix<f64> {
    let g = model.gravity();
    let mut out = DMatrix::zeros(frames.len(), model.nq());
    for (j, name) in frames.iter().enumerate() {
        let f = model.frame_index(name).expect("frame exists");
        let jac = frame_jacobian(model, data, q, f).expect("valid q");
        for i in 0..model.nq() {
            out[(j, i)] = g.x * jac[(0, i)] + g.y * jac[(1, i)] + g.z * jac[(2, i)];
        }
    }
    out
}

/// The uncertain-body inertia of docs/models/arm4d.md#uncertain-bodies: mass at the carrying link's origin, diagonal
/// moments in its axes.
fn uncertain_inertia(mass: f64, phi: &[f64]) -> SpatialInertia {
    SpatialInertia {
        mass,
        first_moment: Vector3::zeros(),
        rotational: Matrix3::from_diagonal(&Vector3::new(phi[0], phi[1], phi[2])),
    }
}

/// The controller model with the uncertain bodies set to `p` (parameter order of docs/models/arm4d.md#uncertain-bodies).
fn with_estimates(model: &Model, p: &[f64], both: bool) -> Result<Model> {
    let mut m = model.clone();
    if both {
        m = m.with_body_inertia(
            m.body_index("upper_arm")?,
            uncertain_inertia(p[0], &p[1..4]),
        )?;
    }
    m.with_body_inertia(m.body_index("forearm")?, uncertain_inertia(p[4], &p[5..8]))
}

/// The eight vertex masses of docs/models/arm4d.md#uncertain-bodies: (c_m,i,1..3, m_i - sum) for body 1, then body 2.
fn vertex_masses(p: &[f64]) -> [f64; 8] {
    let (c1, c2) = (&p[8..11], &p[11..14]);
    [
        c1[0],
        c1[1],
        c1[2],
        p[0] - c1.iter().sum::<f64>(),
        c2[0],
        c2[1],
        c2[2],
        p[4] - c2.iter().sum::<f64>(),
    ]
}

const TETRA3: [&str; 4] = ["Link3Tetra1", "Link3Tetra2", "Link3Tetra3", "Link3Tetra4"];
const TETRA4: [&str; 4] = ["Link4Tetra1", "Link4Tetra2", "Link4Tetra3", "Link4Tetra4"];

/// Plant terms with the fixture's right-hand-side signs.
struct PlantTerms {
    inertia: DMatrix<f64>,
    gravity: DVector<f64>,
    damping: DVector<f64>,
    c_qdot: DVector<f64>,
    qddot: DVector<f64>,
}

fn plant_terms(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qdot: &[f64],
    tau: &[f64],
) -> Result<PlantTerms> {
    let inertia = inertia_matrix(model, data, q)?.clone();
    let g = generalized_gravity(model, data, q)?.clone();
    let mut d = DVector::zeros(model.nq());
    damping_force(model, qdot, &mut d)?;
    let c_qdot = bias_force(model, data, q, qdot)? - &g;
    let qddot = forward_dynamics(model, data, q, qdot, tau)?.clone();
    Ok(PlantTerms {
        inertia,
        gravity: -g,
        damping: -d,
        c_qdot,
        qddot,
    })
}

/// `sum_j masses[j] * rows.row(j)` as a column: the weight of masses at the vertices whose
/// unit weights are the rows.
fn weighted_rows(rows: &DMatrix<f64>, masses: &[f64]) -> DVector<f64> {
    rows.transpose() * DVector::from_column_slice(masses)
}

#[test]
fn plant_matches_the_reference_model() -> Result<()> {
    let fx = fixture();
    let plant = load("plant.toml")?;
    assert_eq!(plant.coordinate_names(), vec!["q1", "q2", "q3", "q4"]);
    let mut data = Data::new(&plant);
    let mut worst = Worst::default();
    let points = fx["points"].as_array().expect("points");
    assert_eq!(points.len(), 5);
    for p in points {
        let (q, qdot, tau) = (numbers(&p["q"]), numbers(&p["qdot"]), numbers(&p["tau"]));
        let t = plant_terms(&plant, &mut data, &q, &qdot, &tau)?;
        worst.record("M", &t.inertia, &matrix(&p["M"]));
        worst.vector("gravity", &t.gravity, &vector(&p["gravity"]));
        worst.vector("damping", &t.damping, &vector(&p["damping"]));
        let gen_force = &t.gravity + &t.damping;
        worst.vector("gen_force", &gen_force, &vector(&p["gen_force"]));
        worst.vector("c_qdot", &t.c_qdot, &vector(&p["c_qdot"]));
        worst.vector("qddot", &t.qddot, &vector(&p["qddot"]));
    }
    worst.check("plant");
    Ok(())
}

#[test]
fn plant_reproduces_the_spec_sanity_values_at_q0() -> Result<()> {
    // docs/models/arm4d.md#dynamics-checks, printed with 10 decimals.
    let plant = load("plant.toml")?;
    let mut data = Data::new(&plant);
    let q0 = [
        std::f64::consts::FRAC_PI_6,
        -std::f64::consts::FRAC_PI_3,
        -std::f64::consts::FRAC_PI_4,
        std::f64::consts::FRAC_PI_3,
    ];
    let m_spec = DMatrix::from_row_slice(
        4,
        4,
        &[
            9.2473255373,
            0.5989022769,
            0.4045729055,
            0.8087562922,
            0.5989022769,
            1.8591801925,
            0.4085554736,
            0.4389764533,
            0.4045729055,
            0.4085554736,
            0.9874858463,
            0.1669181468,
            0.8087562922,
            0.4389764533,
            0.1669181468,
            0.9026059262,
        ],
    );
    let f_grav_spec = DVector::from_vec(vec![
        -91.1108261996,
        -21.3065243019,
        -0.8284081441,
        -8.0839880486,
    ]);
    let m = inertia_matrix(&plant, &mut data, &q0)?;
    assert!((m - &m_spec).amax() < 1e-9, "M(q0) = {m}");
    let g = generalized_gravity(&plant, &mut data, &q0)?;
    assert!((-g - &f_grav_spec).amax() < 1e-9, "g(q0) = {g}");
    // End point at q0 (docs/models/arm4d.md#coordinates notes).
    iorac_dynamics::forward_kinematics(&plant, &mut data, &q0)?;
    let end = iorac_dynamics::frame_pose(&plant, &data, plant.frame_index("End")?)?;
    let end_spec = Vector3::new(-0.089027, 0.900209, -0.147177);
    assert!(
        (end.translation - end_spec).amax() < 1e-6,
        "{}",
        end.translation
    );
    Ok(())
}

#[test]
fn controller_nominal_model_matches_the_reference() -> Result<()> {
    let fx = fixture();
    let controller = load("controller_both.toml")?;
    let mut data = Data::new(&controller);
    let mut worst = Worst::default();
    let mut min_eigenvalue = f64::INFINITY;
    for p in fx["points"].as_array().expect("points") {
        let (q, qdot) = (numbers(&p["q"]), numbers(&p["qdot"]));
        let c = &p["controller_model"];
        let m = inertia_matrix(&controller, &mut data, &q)?.clone();
        min_eigenvalue = min_eigenvalue.min(m.clone().symmetric_eigenvalues().min());
        worst.record("M_nominal", &m, &matrix(&c["M_nominal"]));
        let g = generalized_gravity(&controller, &mut data, &q)?.clone();
        let mut d = DVector::zeros(4);
        damping_force(&controller, &qdot, &mut d)?;
        worst.vector(
            "gen_force_nominal",
            &-(g + d),
            &vector(&c["gen_force_nominal"]),
        );
    }
    eprintln!("controller: smallest eigenvalue of M_nominal over the points {min_eigenvalue:.4}");
    worst.check("controller nominal");
    Ok(())
}

#[test]
fn controller_model_with_estimates_matches_the_reference() -> Result<()> {
    let fx = fixture();
    let controller = load("controller_both.toml")?;
    let text = std::fs::read_to_string(models_dir().join("controller_both.toml"))
        .expect("model file readable");
    let mut data = Data::new(&controller);
    let mut worst = Worst::default();
    for p in fx["points"].as_array().expect("points") {
        let q = numbers(&p["q"]);
        let c = &p["controller_model"];
        let p_hat = numbers(&c["p_hat"]);

        let estimated = with_estimates(&controller, &p_hat, true)?;
        let m = inertia_matrix(&estimated, &mut data, &q)?.clone();
        worst.record("M_phat", &m, &matrix(&c["M_phat"]));

        let g3 = unit_weights(&controller, &mut data, &q, &TETRA3);
        let g4 = unit_weights(&controller, &mut data, &q, &TETRA4);
        worst.record(
            "vertex_gravity_link3",
            &g3,
            &matrix(&c["vertex_gravity_link3"]),
        );
        worst.record(
            "vertex_gravity_link4",
            &g4,
            &matrix(&c["vertex_gravity_link4"]),
        );

        // F_load by frame Jacobians: sum_j c_j g_j.
        let masses = vertex_masses(&p_hat);
        let load = weighted_rows(&g3, &masses[..4]) + weighted_rows(&g4, &masses[4..]);
        let load_reference = vector(&c["load_force_phat"]);
        worst.vector("load_force_phat (Jacobians)", &load, &load_reference);

        // F_load by point weights in the model file: the extra weight of the vertices.
        let mut loaded_text = text.clone();
        for (name, mass) in TETRA3.iter().chain(TETRA4.iter()).zip(masses) {
            loaded_text.push_str(&format!(
                "\n[[point_weights]]\nframe = \"{name}\"\nmass = {mass:?}\n"
            ));
        }
        let loaded = model_from_toml_str(&loaded_text, "loaded.toml", &models_dir())?;
        let g_loaded = generalized_gravity(&loaded, &mut data, &q)?.clone();
        let g_nominal = generalized_gravity(&controller, &mut data, &q)?.clone();
        worst.vector(
            "load_force_phat (point weights)",
            &-(g_loaded - g_nominal),
            &load_reference,
        );
    }
    worst.check("controller with p_hat");
    Ok(())
}

/// With the true parameters both controller models reproduce the plant (docs/models/arm4d.md#uncertain-bodies): M with
/// the uncertain inertias, gravity with the known parts plus the true vertex weights.
#[test]
fn controller_models_with_true_parameters_reproduce_the_plant() -> Result<()> {
    let fx = fixture();
    let p_true = numbers(&fx["p_true"]);
    let masses = vertex_masses(&p_true);
    let mut worst = Worst::default();
    for (file, both) in [
        ("controller_both.toml", true),
        ("controller_body2.toml", false),
    ] {
        let controller = load(file)?;
        assert_eq!(controller.nq(), 4);
        let truth = with_estimates(&controller, &p_true, both)?;
        let mut data = Data::new(&truth);
        for p in fx["points"].as_array().expect("points") {
            let q = numbers(&p["q"]);
            let m = inertia_matrix(&truth, &mut data, &q)?.clone();
            worst.record(
                &format!("{file}: M(p_true) vs plant M"),
                &m,
                &matrix(&p["M"]),
            );
            let mut gravity = -generalized_gravity(&truth, &mut data, &q)?;
            let g4 = unit_weights(&truth, &mut data, &q, &TETRA4);
            gravity += weighted_rows(&g4, &masses[4..]);
            if both {
                let g3 = unit_weights(&truth, &mut data, &q, &TETRA3);
                gravity += weighted_rows(&g3, &masses[..4]);
                worst.record(
                    &format!("{file}: vertex_gravity_link3"),
                    &g3,
                    &matrix(&p["controller_model"]["vertex_gravity_link3"]),
                );
            }
            worst.record(
                &format!("{file}: vertex_gravity_link4"),
                &g4,
                &matrix(&p["controller_model"]["vertex_gravity_link4"]),
            );
            worst.vector(
                &format!("{file}: gravity(p_true) vs plant gravity"),
                &gravity,
                &vector(&p["gravity"]),
            );
        }
    }
    worst.check("true parameters");
    Ok(())
}

#[test]
fn model_files_have_the_documented_structure() -> Result<()> {
    let plant = load("plant.toml")?;
    let body2 = load("controller_body2.toml")?;
    let both = load("controller_both.toml")?;
    for m in [&plant, &body2, &both] {
        assert_eq!(m.damping(), &[0.01; 4]);
        for name in [
            "Link1COM", "Link2COM", "Link3COM", "Link4COM", "End", "Link4",
        ] {
            m.frame_index(name)?;
        }
        assert!(m.bodies().iter().all(|b| !b.gravity_enabled));
        let weights: f64 = m.point_weights().iter().map(|w| w.mass).sum();
        let masses: f64 = m.bodies().iter().map(|b| b.inertia.mass).sum();
        assert!((weights - masses).abs() < 1e-12, "{weights} vs {masses}");
    }
    assert_eq!(plant.nbodies(), 4);
    assert_eq!(body2.nbodies(), 5);
    assert_eq!(both.nbodies(), 6);
    let forearm = &body2.bodies()[body2.body_index("forearm")?];
    assert_eq!(forearm.parent, Some(body2.body_index("Link4")?));
    assert_eq!(forearm.inertia, SpatialInertia::zero());
    assert!(body2.frame_index("Link3Tetra1").is_err());
    let upper_arm = &both.bodies()[both.body_index("upper_arm")?];
    assert_eq!(upper_arm.parent, Some(both.body_index("Link3")?));
    // The known link-4 tensor is indefinite (docs/departures.md#arm-d2 item 2): the file must switch
    // validation off, and the same bodies with validation on are rejected.
    let text = std::fs::read_to_string(models_dir().join("controller_both.toml"))
        .expect("model file readable");
    let validated = text.replace("validate_inertia = false", "validate_inertia = true");
    assert_ne!(text, validated);
    let err = model_from_toml_str(&validated, "validated.toml", Path::new("."))
        .expect_err("indefinite known link-4 inertia must be rejected")
        .to_string();
    eprintln!("{err}");
    assert!(
        err.contains("bodies[3] 'Link4'") && err.contains("not positive definite"),
        "{err}"
    );
    Ok(())
}
