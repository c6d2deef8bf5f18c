//! Cross-check of the WKI filter against `tests/data/wki_ekf_reference.json`
//! (docs/estimators.md#checks and 1.8: reference functions recovered from `taweWKI.mat`,
//! stepped by `ekfStep.m` in GNU Octave for the first 500 steps and by a numpy
//! translation of the same functions for all 2500 steps).
//!
//! Tolerance: every compared value `a` (Rust) against `b` (reference) must satisfy
//! `|a - b| <= 1e-9 · max(|b|, s)`, i.e. 1e-9 relative, with an absolute floor `1e-9 s`
//! where `s` is the natural magnitude of the quantity, because some entries cross or sit
//! at zero where a relative error is meaningless:
//!
//! * states: `s` = the largest magnitude of that state component over the 500-step
//!   record (e.g. d1_3 passes through zero);
//! * residuals: the same per row, except row 5 (`μ0·μ0 - 1`, ~1e-16 after the
//!   normalisation of 1.6), a difference of O(1) terms, whose scale is `s = 1`;
//! * covariance after step 500: `s = sqrt(P_ii P_jj)` (off-diagonal entries can be
//!   near zero through cancellation);
//! * after 2500 steps: the state with the per-component `s` above, the covariance
//!   diagonal (strictly positive) purely relative (`s = 0`).
//!
//! The implementation differs from the reference only in the order of floating-point
//! operations (the fixture says ~1e-12 is expected); the measured differences are
//! printed with `--nocapture`.

use iorac_estimation::ekf::EkfOptions;
use iorac_estimation::wki::{
    WkiCovariance, WkiFilter, WkiInput, WkiParameters, WkiSettings, WkiState, RESIDUAL_DIM,
    STATE_DIM,
};
use serde_json::Value;

const TOLERANCE: f64 = 1e-9;

fn fixture() -> Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/wki_ekf_reference.json"
    ))
    .expect("fixture file tests/data/wki_ekf_reference.json");
    serde_json::from_str(&text).expect("fixture JSON")
}

fn vector(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .expect("array")
        .iter()
        .map(|v| v.as_f64().expect("number"))
        .collect()
}

fn rows(value: &Value) -> Vec<Vec<f64>> {
    value
        .as_array()
        .expect("array")
        .iter()
        .map(vector)
        .collect()
}

/// Tracks the worst normalised error `|a - b| / max(|b|, s)` of one quantity.
struct Worst {
    name: &'static str,
    ratio: f64,
    absolute: f64,
    at: String,
}

impl Worst {
    fn new(name: &'static str) -> Self {
        Self {
            name,
            ratio: 0.0,
            absolute: 0.0,
            at: String::new(),
        }
    }

    fn compare(&mut self, actual: f64, expected: f64, scale: f64, at: impl FnOnce() -> String) {
        let difference = (actual - expected).abs();
        let ratio = difference / expected.abs().max(scale);
        assert!(
            ratio <= TOLERANCE,
            "{} at {}: {actual:e} vs reference {expected:e} (|diff| = {difference:e}, \
             normalised {ratio:e} > {TOLERANCE:e})",
            self.name,
            at()
        );
        self.absolute = self.absolute.max(difference);
        if ratio > self.ratio {
            self.ratio = ratio;
            self.at = at();
        }
    }

    fn report(&self) {
        println!(
            "{:<34} max |diff| {:.2e}, max normalised {:.2e} (at {})",
            self.name, self.absolute, self.ratio, self.at
        );
    }
}

struct Reference {
    parameters: WkiParameters,
    inputs: Vec<WkiInput>,
    states: Vec<Vec<f64>>,
    residuals: Vec<Vec<f64>>,
    covariance_500: Vec<Vec<f64>>,
    final_state: Vec<f64>,
    final_covariance_diagonal: Vec<f64>,
}

fn reference() -> Reference {
    let data = fixture();
    let pp = vector(&data["pp"]);
    assert_eq!(pp.len(), 5);
    assert_eq!(data["steps"].as_u64(), Some(500));
    assert_eq!(data["checkpoint"]["steps"].as_u64(), Some(2500));
    let inputs: Vec<WkiInput> = rows(&data["inputs"])
        .iter()
        .map(|u| WkiInput::from_column_slice(u))
        .collect();
    assert_eq!(inputs.len(), 2500);
    Reference {
        parameters: WkiParameters::from_vector([pp[0], pp[1], pp[2], pp[3], pp[4]]),
        inputs,
        states: rows(&data["posterior_states"]),
        residuals: rows(&data["prior_residuals"]),
        covariance_500: rows(&data["final_covariance"]),
        final_state: vector(&data["checkpoint"]["posterior_state"]),
        final_covariance_diagonal: vector(&data["checkpoint"]["covariance_diagonal"]),
    }
}

fn filter_for(reference: &Reference, options: EkfOptions) -> WkiFilter {
    let settings = WkiSettings {
        parameters: reference.parameters,
        options,
        ..WkiSettings::default()
    };
    assert_eq!(settings.parameters, WkiParameters::default());
    WkiFilter::new(&settings).expect("reference settings are valid")
}

fn run_and_compare(options: EkfOptions) {
    let reference = reference();
    let mut filter = filter_for(&reference, options);

    let state_scale: Vec<f64> = (0..STATE_DIM)
        .map(|i| {
            reference
                .states
                .iter()
                .map(|x| x[i].abs())
                .fold(0.0, f64::max)
        })
        .collect();
    let mut residual_scale: Vec<f64> = (0..RESIDUAL_DIM)
        .map(|i| {
            reference
                .residuals
                .iter()
                .map(|y| y[i].abs())
                .fold(0.0, f64::max)
        })
        .collect();
    residual_scale[4] = 1.0;

    let mut states = Worst::new("posterior states, steps 1-500");
    let mut residuals = Worst::new("prior residuals, steps 1-500");
    let mut covariance = Worst::new("covariance after step 500");
    let mut final_state = Worst::new("posterior state after 2500");
    let mut final_diagonal = Worst::new("covariance diagonal after 2500");

    for (k, u) in reference.inputs.iter().enumerate() {
        let y = *filter.step(u).expect("reference inputs are valid");
        if k < reference.states.len() {
            for (i, &scale) in state_scale.iter().enumerate() {
                states.compare(filter.state()[i], reference.states[k][i], scale, || {
                    format!("step {}, state {}", k + 1, i + 1)
                });
            }
            for i in 0..RESIDUAL_DIM {
                residuals.compare(y[i], reference.residuals[k][i], residual_scale[i], || {
                    format!("step {}, row {}", k + 1, i + 1)
                });
            }
        }
        if k + 1 == reference.states.len() {
            let p = &reference.covariance_500;
            for i in 0..STATE_DIM {
                for j in 0..STATE_DIM {
                    let scale = (p[i][i] * p[j][j]).sqrt();
                    covariance.compare(filter.covariance()[(i, j)], p[i][j], scale, || {
                        format!("({}, {})", i + 1, j + 1)
                    });
                }
            }
        }
    }
    assert_eq!(filter.ekf().steps(), 2500);
    for (i, &scale) in state_scale.iter().enumerate() {
        final_state.compare(filter.state()[i], reference.final_state[i], scale, || {
            format!("state {}", i + 1)
        });
        final_diagonal.compare(
            filter.covariance()[(i, i)],
            reference.final_covariance_diagonal[i],
            0.0,
            || format!("P({0}, {0})", i + 1),
        );
    }
    println!("options: {options:?}");
    for worst in [
        &states,
        &residuals,
        &covariance,
        &final_state,
        &final_diagonal,
    ] {
        worst.report();
    }
}

#[test]
fn reproduces_the_reference_filter_plain_covariance_update() {
    run_and_compare(EkfOptions::default());
}

#[test]
fn symmetrised_covariance_update_stays_within_the_same_tolerance() {
    run_and_compare(EkfOptions {
        symmetrize_covariance: true,
    });
}

#[test]
fn repeated_runs_are_bit_identical() {
    let reference = reference();
    let run = || -> (WkiState, WkiCovariance) {
        let mut filter = filter_for(&reference, EkfOptions::default());
        for u in &reference.inputs {
            filter.step(u).expect("valid input");
        }
        (*filter.state(), *filter.covariance())
    };
    let (x1, p1) = run();
    let (x2, p2) = run();
    assert!(x1
        .iter()
        .zip(x2.iter())
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(p1
        .iter()
        .zip(p2.iter())
        .all(|(a, b)| a.to_bits() == b.to_bits()));
}

#[test]
fn restarting_from_a_stored_posterior_continues_identically() {
    // docs/estimators.md#warm-up: the control runs restart the filter from the stored state and covariance.
    let reference = reference();
    let mut continuous = filter_for(&reference, EkfOptions::default());
    for u in &reference.inputs[..1000] {
        continuous.step(u).expect("valid input");
    }
    let mut restarted = filter_for(&reference, EkfOptions::default());
    restarted
        .set_state(*continuous.state(), *continuous.covariance())
        .expect("a posterior covariance is positive definite");
    for u in &reference.inputs[1000..] {
        continuous.step(u).expect("valid input");
        restarted.step(u).expect("valid input");
    }
    assert_eq!(continuous.state(), restarted.state());
    assert_eq!(continuous.covariance(), restarted.covariance());
}
