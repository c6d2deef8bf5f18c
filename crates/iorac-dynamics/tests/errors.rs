//! Bad input gives typed errors, never panics: wrong lengths, NaN, a workspace of another
//! model, invalid builder input.

use iorac_dynamics::*;
use nalgebra::{Matrix3, Vector3};

fn two_link() -> Model {
    let i = SpatialInertia::from_com(1.0, Vector3::new(0.1, 0.0, 0.0), Matrix3::identity() * 0.01);
    let mut b = ModelBuilder::new();
    b.add_body(BodySpec::revolute(
        "a",
        None,
        Pose::identity(),
        Vector3::z(),
        i,
    ))
    .unwrap();
    b.add_body(BodySpec::revolute(
        "b",
        Some("a"),
        Pose::from_translation(Vector3::x()),
        Vector3::z(),
        i,
    ))
    .unwrap();
    b.build()
}

#[test]
fn wrong_lengths_and_nan_are_errors() {
    let m = two_link();
    let mut d = Data::new(&m);
    let e = inertia_matrix(&m, &mut d, &[0.0]).unwrap_err();
    assert_eq!(e.to_string(), "q has length 1, expected 2");
    let e = inverse_dynamics(
        &m,
        &mut d,
        &[0.0; 2],
        &[0.0, f64::NAN],
        &[0.0; 2],
        &[0.0; 2],
        Factorisation::Christoffel,
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("qdot[1] is not finite"), "{e}");
    let e = regressor(
        &m,
        &mut d,
        &[0.0; 2],
        &[0.0; 2],
        &[0.0; 3],
        &[0.0; 2],
        Factorisation::Christoffel,
    )
    .unwrap_err();
    assert!(e.to_string().contains("v has length 3"), "{e}");
}

#[test]
fn workspace_of_another_model_is_an_error() {
    let m = two_link();
    let mut b = ModelBuilder::new();
    b.add_body(BodySpec::revolute(
        "x",
        None,
        Pose::identity(),
        Vector3::z(),
        SpatialInertia::zero(),
    ))
    .unwrap();
    let other = b.build();
    let mut d = Data::new(&other);
    let e = inertia_matrix(&m, &mut d, &[0.0; 2]).unwrap_err();
    assert!(e.to_string().contains("made for another model"), "{e}");
    assert!(coriolis_matrix(&m, &mut d, &[0.0; 2], &[0.0; 2], Factorisation::Christoffel).is_err());
    assert!(frame_jacobian(&m, &mut d, &[0.0; 2], 0).is_err());
}

#[test]
fn builder_rejects_bad_input_with_named_errors() {
    let mut b = ModelBuilder::new();
    let e = b
        .add_body(BodySpec::revolute(
            "a",
            None,
            Pose::identity(),
            Vector3::zeros(),
            SpatialInertia::zero(),
        ))
        .unwrap_err();
    assert!(e.to_string().contains("joint 'a_joint': axis"), "{e}");
    let e = b
        .add_body(BodySpec::revolute(
            "a",
            Some("nope"),
            Pose::identity(),
            Vector3::z(),
            SpatialInertia::zero(),
        ))
        .unwrap_err();
    assert!(e.to_string().contains("unknown parent body 'nope'"), "{e}");
    let bad = SpatialInertia::from_com(
        1.0,
        Vector3::zeros(),
        Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)),
    );
    let e = b
        .add_body(BodySpec::revolute(
            "a",
            None,
            Pose::identity(),
            Vector3::z(),
            bad,
        ))
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("body 'a': inertia tensor about the centre of mass is not positive definite"),
        "{e}"
    );
    // ... but accepted for partial (known-part) inertias when validation is off
    let mut b = ModelBuilder::new().validate_inertia(false);
    assert!(b
        .add_body(BodySpec::revolute(
            "a",
            None,
            Pose::identity(),
            Vector3::z(),
            bad
        ))
        .is_ok());
}
