//! The closed-loop run (docs/experiments.md, timing) allocates nothing once prepared:
//! `Simulation::run` over 2 s of the Arm4D loop (controller steps, RK4 plant steps with 4
//! forward dynamics each, disturbance samples, recorder rows, J_p snapshots) makes no heap
//! allocation, for the Christoffel and the reference factorisation and for the SMC feedback,
//! and with the safety layer on (projection with sigma-modification, a supervisor with
//! torque, rate, range and velocity limits and injected sensor faults that reach its safe
//! state).
//!
//! The counting allocator of `iorac-testkit` counts only this thread's allocations.

use std::path::PathBuf;

use iorac_sim::runner::Simulation;
use iorac_sim::scenario::file::{
    AdaptationSection, AmplitudeSpec, BlockSetSection, FactorisationSpec, FeedbackKind,
    FeedbackSection, LawSpec, LeakageSpec, PerMotor, RecoverySpec, SafeStateSpec, SensorFaultKind,
    SensorFaultSection, SignalSection, SupervisorSection,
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
            adaptation: None,
        }];
    }
    compile(file, &path, &text, None).expect("scenario is valid")
}

/// The fixture scenario with the safety layer on (module doc).
fn safe_scenario() -> RunDescription {
    let path = data("fixture_body2.toml");
    let text = std::fs::read_to_string(&path).expect("scenario present");
    let mut file = parse(&text, "fixture_body2.toml").expect("scenario parses");
    file.controller.factorisation = FactorisationSpec::Christoffel;
    file.controller.fd_step = None;
    file.timing.duration_s = 2.0;
    file.blocks[0].law = Some(LawSpec::Projection);
    file.blocks[0].set = Some(BlockSetSection {
        minimum_mass: Some(0.01),
        ..BlockSetSection::default()
    });
    file.controller.adaptation = Some(AdaptationSection {
        leakage: Some(LeakageSpec::Sigma { sigma: 1e-3 }),
        ..AdaptationSection::default()
    });
    file.supervisor = Some(SupervisorSection {
        torque_limit: Some(PerMotor::Each(vec![120.0, 45.0, 15.0, 18.0])),
        torque_rate_limit: Some(PerMotor::All(2000.0)),
        velocity_limit: Some(PerMotor::All(3.0)),
        position_gain: Some(PerMotor::All(10.0)),
        velocity_gain: Some(PerMotor::All(20.0)),
        brake_damping: Some(PerMotor::All(2.0)),
        safe_state: SafeStateSpec::DampingBrake,
        recovery: Some(RecoverySpec::AfterValidPeriods {
            after_valid_periods: 5,
        }),
        max_measurement_age_s: Some(0.01),
        ..SupervisorSection::default()
    });
    file.sensor_faults = vec![
        SensorFaultSection {
            kind: SensorFaultKind::NonFinite,
            start_s: 0.5,
            end_s: 0.52,
            coordinate: Some("q2".into()),
        },
        SensorFaultSection {
            kind: SensorFaultKind::Frozen,
            start_s: 1.0,
            end_s: 1.1,
            coordinate: None,
        },
    ];
    compile(file, &path, &text, None).expect("scenario is valid")
}

#[test]
fn closed_loop_run_with_projection_and_supervisor_allocates_nothing() {
    let sc = safe_scenario();
    let mut sim = Simulation::new(&sc, 0, None).expect("simulation");
    let mut progress = |_: usize, _: usize| {};
    let (n, result) = count_allocations(|| sim.run(None, &mut progress));
    result.expect("run completes");
    let out = sim.into_output(None);
    assert_eq!(out.recorder.len(), 1001);
    assert_eq!(n, 0, "{n} allocations during the supervised run");
    let counts = out.supervisor.expect("supervisor counters");
    assert!(counts.safe_state_entries >= 2, "{counts:?}");
    assert!(counts.faults["non_finite_measurement"] >= 1, "{counts:?}");
    assert!(counts.faults["stale_measurement"] >= 1, "{counts:?}");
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
