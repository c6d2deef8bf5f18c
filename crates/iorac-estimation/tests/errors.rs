//! Error behaviour of the EKF and the WKI filter: invalid covariances at construction,
//! non-finite inputs and failing models during a step (docs/estimators.md#step, 1.13).

use iorac_estimation::ekf::{
    state_from_dynamic, CovarianceKind, Ekf, EkfCovariances, EkfError, EkfModel, EkfOptions,
    ModelError,
};
use iorac_estimation::wki::{
    WkiError, WkiFilter, WkiInput, WkiModel, WkiParameters, WkiSettings, STATE_DIM,
};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};

/// A scalar random walk driven by the input, `x⁻ = x + u`, with the residual of the
/// pseudo-measurement "x is 2", `y = x⁻ - 2`: small enough to check the recursion by hand.
#[derive(Debug)]
struct RandomWalk;

impl EkfModel<1, 1, 1> for RandomWalk {
    fn predict(
        &self,
        x: &SVector<f64, 1>,
        u: &SVector<f64, 1>,
    ) -> Result<SVector<f64, 1>, ModelError> {
        Ok(x + u)
    }
    fn predict_jacobians(
        &self,
        _x: &SVector<f64, 1>,
        _u: &SVector<f64, 1>,
        f_x: &mut SMatrix<f64, 1, 1>,
        f_v: &mut SMatrix<f64, 1, 1>,
    ) -> Result<(), ModelError> {
        f_x[(0, 0)] = 1.0;
        f_v[(0, 0)] = 1.0;
        Ok(())
    }
    fn observe(
        &self,
        x: &SVector<f64, 1>,
        _u: &SVector<f64, 1>,
    ) -> Result<SVector<f64, 1>, ModelError> {
        // Residual of "x should be 2".
        Ok(SVector::<f64, 1>::new(x[0] - 2.0))
    }
    fn observe_jacobians(
        &self,
        _x: &SVector<f64, 1>,
        _u: &SVector<f64, 1>,
        h_x: &mut SMatrix<f64, 1, 1>,
        _h_w: &mut SMatrix<f64, 1, 1>,
    ) -> Result<(), ModelError> {
        h_x[(0, 0)] = 1.0;
        Ok(())
    }
}

fn scalar(v: f64) -> SMatrix<f64, 1, 1> {
    SMatrix::<f64, 1, 1>::new(v)
}

fn random_walk_covariances() -> EkfCovariances<1, 1, 1> {
    EkfCovariances {
        p0: scalar(1.0),
        q: scalar(0.1),
        r: scalar(0.0),
        q_base: scalar(0.0),
        r_base: scalar(0.5),
    }
}

#[test]
fn generic_filter_matches_the_scalar_kalman_recursion() {
    let mut filter = Ekf::new(
        RandomWalk,
        SVector::<f64, 1>::new(0.0),
        random_walk_covariances(),
        EkfOptions::default(),
    )
    .unwrap();
    let (mut x, mut p) = (0.0f64, 1.0f64);
    for k in 0..20 {
        let u = 0.01 * k as f64;
        let y = filter.step(&SVector::<f64, 1>::new(u)).unwrap()[0];
        let x_prior = x + u;
        let p_prior = p + 0.1;
        let s = p_prior + 0.5;
        let gain = p_prior / s;
        assert!((y - (x_prior - 2.0)).abs() < 1e-15);
        x = x_prior - gain * (x_prior - 2.0);
        p = p_prior - gain * s * gain;
        assert!((filter.state()[0] - x).abs() < 1e-14);
        assert!((filter.covariance()[(0, 0)] - p).abs() < 1e-14);
    }
    assert_eq!(filter.steps(), 20);
}

#[test]
fn non_positive_definite_p0_is_rejected_with_a_one_line_message() {
    let mut settings = WkiSettings::default();
    settings.covariances.p0[(3, 3)] = -1e-3;
    let error = WkiFilter::new(&settings).unwrap_err();
    let message = error.to_string();
    assert!(
        matches!(
            error,
            WkiError::Ekf(EkfError::CovarianceNotPositive {
                matrix: CovarianceKind::P0,
                ..
            })
        ),
        "{message}"
    );
    assert!(message.contains("P0 is not positive definite"), "{message}");
    assert!(message.contains("-1e-3"), "{message}");
    assert!(message.contains("symmetric positive definite"), "{message}");
    assert!(!message.contains('\n'));

    // Singular (semidefinite) P0 is not enough.
    let mut settings = WkiSettings::default();
    settings.covariances.p0[(0, 0)] = 0.0;
    assert!(WkiFilter::new(&settings).is_err());
}

#[test]
fn each_covariance_is_checked_and_named() {
    type Corruption = fn(&mut WkiSettings);
    let cases: [(CovarianceKind, Corruption); 4] = [
        (CovarianceKind::Q, |s| s.covariances.q[(2, 2)] = -1e-6),
        (CovarianceKind::R, |s| s.covariances.r[(5, 5)] = -1e-6),
        (CovarianceKind::QBase, |s| {
            s.covariances.q_base[(9, 9)] = -1e-9
        }),
        (CovarianceKind::RBase, |s| {
            s.covariances.r_base[(7, 7)] = -1.0
        }),
    ];
    for (kind, corrupt) in cases {
        let mut settings = WkiSettings::default();
        corrupt(&mut settings);
        let error = WkiFilter::new(&settings).unwrap_err();
        let message = error.to_string();
        assert!(
            matches!(error, WkiError::Ekf(EkfError::CovarianceNotPositive { matrix, .. }) if matrix == kind),
            "{message}"
        );
        assert!(
            message.contains(&format!(
                "covariance {} is not positive semidefinite",
                kind.name()
            )),
            "{message}"
        );
    }

    // Positive semidefinite (zero) Q, R and Q_base are allowed.
    let mut settings = WkiSettings::default();
    settings.covariances.q = SMatrix::zeros();
    settings.covariances.r = SMatrix::zeros();
    settings.covariances.q_base = SMatrix::zeros();
    assert!(WkiFilter::new(&settings).is_ok());

    // Asymmetric and non-finite matrices.
    let mut settings = WkiSettings::default();
    settings.covariances.q_base[(0, 1)] = 1e-9;
    let message = WkiFilter::new(&settings).unwrap_err().to_string();
    assert!(message.contains("Q_base is not symmetric"), "{message}");
    let mut settings = WkiSettings::default();
    settings.covariances.r[(1, 1)] = f64::INFINITY;
    let message = WkiFilter::new(&settings).unwrap_err().to_string();
    assert!(
        message.contains("covariance R has a non-finite entry"),
        "{message}"
    );
}

#[test]
fn dynamic_construction_checks_dimensions() {
    let identity = DMatrix::<f64>::identity(1, 1);
    let error = EkfCovariances::<1, 1, 1>::from_dynamic(
        &DMatrix::identity(2, 2),
        &identity,
        &identity,
        &identity,
        &identity,
    )
    .unwrap_err();
    assert_eq!(
        error.to_string(),
        "EKF covariance P0 has dimensions 2×2; it must be 1×1"
    );
    let error = EkfCovariances::<1, 1, 1>::from_dynamic(
        &identity,
        &identity,
        &identity,
        &identity,
        &DMatrix::identity(1, 3),
    )
    .unwrap_err();
    assert!(matches!(
        error,
        EkfError::DimensionMismatch {
            what: "covariance R_base",
            ..
        }
    ));
    let error = state_from_dynamic::<1>(&DVector::from_element(3, 0.0)).unwrap_err();
    assert!(matches!(
        error,
        EkfError::DimensionMismatch {
            what: "initial state x0",
            rows: 3,
            ..
        }
    ));
    let covariances = EkfCovariances::<1, 1, 1>::from_dynamic(
        &identity,
        &identity,
        &DMatrix::zeros(1, 1),
        &DMatrix::zeros(1, 1),
        &identity,
    )
    .unwrap();
    let x0 = state_from_dynamic::<1>(&DVector::from_element(1, 0.5)).unwrap();
    let filter = Ekf::new(RandomWalk, x0, covariances, EkfOptions::default()).unwrap();
    assert_eq!(filter.state()[0], 0.5);
}

/// The first input of the reference fixture.
fn reference_input() -> WkiInput {
    WkiInput::from_column_slice(&[
        0.988_682_748_385_446_3,
        0.036_457_905_321_710_71,
        0.135_084_460_435_316_22,
        0.054_124_234_252_807_3,
        -0.005_005_073_707_787_268_5,
        0.129_004_962_893_070_3,
        -0.008_649_306_430_765_401,
    ])
}

#[test]
fn nan_or_infinite_input_returns_an_error_and_leaves_the_filter_unchanged() {
    let mut filter = WkiFilter::with_reference_settings().unwrap();
    let good = reference_input();
    for _ in 0..10 {
        filter.step(&good).unwrap();
    }
    let state = *filter.state();
    let covariance = *filter.covariance();
    let residual = *filter.residual();
    for (index, value) in [(0, f64::NAN), (6, f64::INFINITY), (3, f64::NEG_INFINITY)] {
        let mut bad = good;
        bad[index] = value;
        let error = filter.step(&bad).unwrap_err();
        assert!(
            matches!(error, WkiError::Ekf(EkfError::InputNotFinite { index: i, .. }) if i == index),
            "{error}"
        );
        assert!(error.to_string().contains("must be finite"), "{error}");
        assert_eq!(filter.state(), &state);
        assert_eq!(filter.covariance(), &covariance);
        assert_eq!(filter.residual(), &residual);
        assert_eq!(filter.ekf().steps(), 10);
    }
    // The filter keeps working afterwards.
    filter.step(&good).unwrap();
    assert_eq!(filter.ekf().steps(), 11);
}

#[test]
fn euler_singularity_in_the_prediction_is_an_error_not_nan() {
    let mut filter = WkiFilter::with_reference_settings().unwrap();
    // q_AB = qy(90°): SP = +90° exactly.
    let half = std::f64::consts::FRAC_PI_4;
    let u = WkiInput::from_column_slice(&[half.cos(), 0.0, half.sin(), 0.0, 0.0, 0.1, 0.0]);
    let error = filter.step(&u).unwrap_err();
    assert!(
        matches!(error, WkiError::Ekf(EkfError::Model(_))),
        "{error}"
    );
    assert!(error.to_string().contains("Euler singularity"), "{error}");
    assert_eq!(filter.ekf().steps(), 0);
    assert!(filter.state().iter().all(|v| v.is_finite()));
}

#[test]
fn non_finite_state_or_restored_covariance_is_rejected() {
    let mut settings = WkiSettings::default();
    settings.initial_state[7] = f64::NAN;
    let message = WkiFilter::new(&settings).unwrap_err().to_string();
    assert!(message.contains("state entry 7 is NaN"), "{message}");

    let mut filter = WkiFilter::with_reference_settings().unwrap();
    let x = *filter.state();
    let mut p = *filter.covariance();
    p[(STATE_DIM - 1, STATE_DIM - 1)] = -1.0;
    assert!(filter.set_state(x, p).is_err());
    assert_eq!(filter.covariance()[(STATE_DIM - 1, STATE_DIM - 1)], 1e-6);
}

#[test]
fn innovation_covariance_failure_is_reported() {
    // A residual that depends neither on the state nor on the input noise, with
    // R_base = 0, gives S = 0.
    #[derive(Debug)]
    struct Blind;
    impl EkfModel<1, 1, 1> for Blind {
        fn predict(
            &self,
            x: &SVector<f64, 1>,
            _u: &SVector<f64, 1>,
        ) -> Result<SVector<f64, 1>, ModelError> {
            Ok(*x)
        }
        fn predict_jacobians(
            &self,
            _x: &SVector<f64, 1>,
            _u: &SVector<f64, 1>,
            f_x: &mut SMatrix<f64, 1, 1>,
            _f_v: &mut SMatrix<f64, 1, 1>,
        ) -> Result<(), ModelError> {
            f_x[(0, 0)] = 1.0;
            Ok(())
        }
        fn observe(
            &self,
            _x: &SVector<f64, 1>,
            _u: &SVector<f64, 1>,
        ) -> Result<SVector<f64, 1>, ModelError> {
            Ok(SVector::<f64, 1>::new(1.0))
        }
        fn observe_jacobians(
            &self,
            _x: &SVector<f64, 1>,
            _u: &SVector<f64, 1>,
            _h_x: &mut SMatrix<f64, 1, 1>,
            _h_w: &mut SMatrix<f64, 1, 1>,
        ) -> Result<(), ModelError> {
            Ok(())
        }
    }
    let covariances = EkfCovariances {
        r_base: scalar(0.0),
        ..random_walk_covariances()
    };
    let mut filter = Ekf::new(
        Blind,
        SVector::<f64, 1>::new(3.0),
        covariances,
        EkfOptions::default(),
    )
    .unwrap();
    let error = filter.step(&SVector::<f64, 1>::new(0.0)).unwrap_err();
    assert_eq!(error, EkfError::InnovationNotPositiveDefinite);
    assert!(error.to_string().contains("not positive definite"));
    assert_eq!(filter.state()[0], 3.0);
}

#[test]
fn invalid_model_parameters_are_rejected() {
    let parameters = WkiParameters {
        dt: -0.004,
        ..WkiParameters::default()
    };
    let error = WkiModel::new(parameters).unwrap_err();
    assert_eq!(
        error.to_string(),
        "WKI parameter dt = -0.004 is invalid; the filter step must be finite and positive (s)"
    );
}
