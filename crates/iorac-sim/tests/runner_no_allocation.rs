//! The closed-loop run (docs/experiments.md, timing) allocates nothing once prepared:
//! `Simulation::run` over 2 s of the Arm4D loop (controller steps, RK4 plant steps with 4
//! forward dynamics each, disturbance samples, recorder rows, J_p snapshots) makes no heap
//! allocation, for the Christoffel and the reference factorisation and for the SMC feedback.
//!
//! The counting allocator of `iorac-testkit` counts only this thread's allocations.

use std::path::PathBuf;

use iorac_sim::runner::Simulation;
use iorac_sim::scenario::file::{
    AmplitudeSpec, FactorisationSpec, FeedbackKind, FeedbackSection, SignalSection,
};
use iorac_sim::scenario::{compile, parse, RunDescription};
use iorac_sim::signals::FrequencyConfig;
use iorac_testkit::{count_allocations, CountingAllocator};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn scenario(factorisation: FactorisationSpec, smc: bool) -> RunDescription {
    let path = data("fixture_body2.toml");
    let text = std::fs::read_to_string(&path).expect("scenario present");
    let mut file = parse(&text, "fixture_body2.toml").expect("scenario parses");
    file.controller.factorisation = factorisation;
    if factorisation != FactorisationSpec::Reference {
        file.controller.fd_step = None;
    }
    file.timing.duration_s = 2.0;
    file.output.regressor_every_s = 0.1;
    file.disturbance = Some(SignalSection {
        frequencies: FrequencyConfig::Linspace {
            lo_hz: 4.0,
            hi_hz: 8.94427190999916,
            n: 20,
        },
        amplitudes: AmplitudeSpec::Seeded {
            base: 1.0,
            dims: None,
            seed: Some(2),
        },
        seed_offset: None,
        scale: Some(vec![3.0, 1.0, 3.0, 1.0]),
        offset: None,
    });
    if smc {
        file.feedback = vec![FeedbackSection {
            name: "smc".into(),
            kind: FeedbackKind::Smc,
            switching_gain: Some(vec![1.0, 0.5, 1.0, 0.5]),
            sharpness: Some(100.0),
        }];
    }
    compile(file, &path, &text, None).expect("scenario is valid")
}

#[test]
fn closed_loop_run_allocates_nothing() {
    // The counter sees allocations of this thread (e.g. preparing a run).
    let probe = scenario(FactorisationSpec::Christoffel, false);
    let (n, sim) = count_allocations(|| Simulation::new(&probe, 0, None));
    assert!(sim.is_ok() && n > 0);
    drop(sim);
    for (f, smc) in [
        (FactorisationSpec::Christoffel, false),
        (FactorisationSpec::Reference, false),
        (FactorisationSpec::BodyJacobian, true),
    ] {
        let sc = scenario(f, smc);
        let mut sim = Simulation::new(&sc, 0, None).expect("simulation");
        let mut calls = 0usize;
        let mut progress = |_: usize, _: usize| calls += 1;
        let (n, result) = count_allocations(|| sim.run(None, &mut progress));
        result.expect("run completes");
        let out = sim.into_output(None);
        assert_eq!(out.recorder.len(), 1001);
        assert_eq!(out.regressors.len(), 20);
        assert!(calls >= 1);
        assert_eq!(n, 0, "{f:?} (smc: {smc}): {n} allocations during the run");
    }
}
