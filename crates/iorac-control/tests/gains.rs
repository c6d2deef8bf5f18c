//! Gain checks name the violated condition of the proof; NaN inputs give errors, not torques.

use iorac_control::*;
use iorac_dynamics::{BodySpec, Factorisation, ModelBuilder, Pose, SpatialInertia};
use nalgebra::{DMatrix, Vector3};

fn plant() -> TreePlant {
    let mut b = ModelBuilder::new();
    let i = SpatialInertia::from_parameters(&[1.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.1, 0.0, 0.0, 0.1]);
    b.add_body(BodySpec::revolute(
        "a",
        None,
        Pose::identity(),
        Vector3::y(),
        i,
    ))
    .unwrap();
    b.add_body(BodySpec::revolute(
        "b",
        Some("a"),
        Pose::from_translation(Vector3::new(0.0, 0.3, 0.0)),
        Vector3::x(),
        i,
    ))
    .unwrap();
    let m = b.build();
    TreePlant::new(
        m,
        vec![ParameterBlock::JointDamping {
            name: "d".into(),
            coordinates: vec![0, 1],
        }],
        CoriolisMode::Exact(Factorisation::Christoffel),
        DMatrix::identity(2, 2),
    )
    .unwrap()
}

fn gains() -> Gains {
    Gains {
        k1: DMatrix::identity(2, 2) * 4.0,
        k2: DMatrix::identity(2, 2) * 0.25,
        k3: DMatrix::identity(2, 2) * 2.0,
        c1: 2.0,
        c2: 1.0,
        jw: DMatrix::identity(2, 2),
        gamma_inv: DMatrix::identity(2, 2),
    }
}

fn err(g: Gains) -> String {
    Controller::new(plant(), g, Feedback::IoRac, &[0.0; 2], vec![true; 2])
        .unwrap_err()
        .to_string()
}

#[test]
fn violated_conditions_are_named() {
    assert!(err(Gains { c1: 1.0, ..gains() }).contains("c1 >= 2"));
    assert!(err(Gains { c2: 0.0, ..gains() }).contains("c2 in (0, 2]"));
    assert!(err(Gains { c2: 2.5, ..gains() }).contains("c2 in (0, 2]"));
    assert!(err(Gains {
        k1: DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, -1.0])),
        ..gains()
    })
    .contains("K1 symmetric positive definite"));
    assert!(err(Gains {
        k2: DMatrix::identity(2, 2) * 0.01,
        ..gains()
    })
    .contains("K2 - K4/c1 > 0"));
    assert!(err(Gains {
        gamma_inv: DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]),
        ..gains()
    })
    .contains("Gamma symmetric positive definite"));
    assert!(err(Gains {
        k2: DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0]),
        ..gains()
    })
    .contains("K2 symmetric"));
    let ok = Controller::new(plant(), gains(), Feedback::IoRac, &[0.0; 2], vec![true; 2]);
    assert!(ok.is_ok());
}

#[test]
fn rank_deficient_input_jacobian_is_rejected() {
    let mut b = ModelBuilder::new();
    let i = SpatialInertia::from_parameters(&[1.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.1, 0.0, 0.0, 0.1]);
    b.add_body(BodySpec::revolute(
        "a",
        None,
        Pose::identity(),
        Vector3::y(),
        i,
    ))
    .unwrap();
    b.add_body(BodySpec::revolute(
        "b",
        Some("a"),
        Pose::identity(),
        Vector3::x(),
        i,
    ))
    .unwrap();
    let e = TreePlant::new(
        b.build(),
        vec![],
        CoriolisMode::Exact(Factorisation::Christoffel),
        DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]),
    )
    .unwrap_err();
    assert!(e.to_string().contains("Assumption 1"), "{e}");
}

#[test]
fn non_finite_measurements_return_errors() {
    let mut c =
        Controller::new(plant(), gains(), Feedback::IoRac, &[0.0; 2], vec![true; 2]).unwrap();
    let e = c
        .step(
            0.0,
            &[f64::NAN, 0.0],
            &[0.0; 2],
            &[0.0; 2],
            &[0.0; 2],
            &[0.0; 2],
            0.004,
        )
        .unwrap_err();
    assert!(e.to_string().contains("q[0] is not finite"), "{e}");
    let e = c
        .step(
            0.0,
            &[0.0; 2],
            &[0.0; 2],
            &[0.0; 2],
            &[0.0, f64::INFINITY],
            &[0.0; 2],
            0.004,
        )
        .unwrap_err();
    assert!(e.to_string().contains("rdot[1]"), "{e}");
    assert_eq!(c.p_hat().as_slice(), &[0.0, 0.0]);
}
