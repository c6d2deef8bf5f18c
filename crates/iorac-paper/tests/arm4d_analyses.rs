//! Figures of merit and claims on short Arm4D runs (docs/experiments.md): the COM of the true
//! parameters against the paper's Table I, the identifiability analysis of Fig. 3
//! (structural, so it holds on a short run), the chattering measure of Fig. 4, claims that
//! can come out "does not hold", and determinism of parallel runs.

use std::path::PathBuf;

use iorac_paper::common::{paper_bodies, paper_body_com};
use iorac_paper::{analyse, compile as compile_analysis};
use iorac_sim::runner::run_all;
use iorac_sim::scenario::{compile, parse, RunDescription, ScenarioFile};
use iorac_sim::warmup::WarmupCache;

fn scenario_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
}

fn shortened(name: &str, edit: impl FnOnce(&mut ScenarioFile)) -> RunDescription {
    let path = scenario_path(name);
    let text = std::fs::read_to_string(&path).expect("scenario present");
    let mut file = parse(&text, name).expect("scenario parses");
    edit(&mut file);
    compile(file, &path, &text, None).expect("valid")
}

fn set(file: &mut ScenarioFile, key: &str, value: toml::Value) {
    file.analysis
        .as_mut()
        .expect("[analysis]")
        .insert(key.to_string(), value);
}

fn windows(w: &[[f64; 2]]) -> toml::Value {
    toml::Value::Array(
        w.iter()
            .map(|[a, b]| toml::Value::Array(vec![(*a).into(), (*b).into()]))
            .collect(),
    )
}

fn claims(d: &RunDescription, jobs: usize) -> (Vec<iorac_paper::report::Claim>, serde_json::Value) {
    let runs = run_all(d, jobs, &WarmupCache::new(), &|_, _, _| {}).expect("run");
    let a = compile_analysis(d)
        .expect("analysis keys")
        .expect("[analysis]");
    let out = analyse(d, &runs, &a).expect("analysis");
    (out.claims, out.merit)
}

#[test]
fn true_parameters_give_the_com_of_table_one() {
    let d = iorac_sim::scenario::load(&scenario_path("fig3.toml"), None).expect("fig3 loads");
    // docs/models/arm4d.md, true values (m): d1 on link 3, d2 on link 4
    let expected = [
        [-0.005569284, 0.082953081, -0.002701444],
        [0.093565517, 0.174636537, -0.003056239],
    ];
    let bodies = paper_bodies(&d, "test").expect("paper bodies");
    assert_eq!(bodies.len(), 2);
    for (b, e) in expected.iter().enumerate() {
        let p = &d.controller.p_true[7 * b..7 * b + 7];
        let c = paper_body_com(&bodies[b].vertices, p);
        for i in 0..3 {
            assert!(
                (c[i] - e[i]).abs() < 1e-8,
                "body {}: d[{i}] = {} vs {}",
                b + 1,
                c[i],
                e[i]
            );
        }
    }
}

#[test]
fn identifiability_of_fig3_on_a_short_run() {
    let d = shortened("fig3.toml", |f| {
        f.timing.duration_s = 30.0;
        f.metrics.windows = Some(vec![[0.0, 10.0], [20.0, 30.0]]);
        f.metrics.sample_times_s = Some(vec![10.0, 30.0]);
    });
    let (claims, merit) = claims(&d, 1);
    let ident = claims
        .iter()
        .find(|c| c.id == "fig3.identifiability")
        .expect("claim");
    println!("{}", ident.measured);
    assert!(ident.holds, "{}", ident.measured);
    let id = &merit["identifiability"];
    assert_eq!(id["snapshots"], 300);
    let sv: Vec<f64> = id["singular_values"]
        .as_array()
        .expect("sv")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect();
    assert_eq!(sv.len(), 14);
    assert!(sv.windows(2).all(|w| w[0] >= w[1]), "descending");
    // two exact null directions: Eq. 22 and the exchange of x-moments between the bodies
    assert!(sv[11] > 1e-6 * sv[0] && sv[12] < 1e-12 * sv[0]);
    let distance = id["expected_direction_distance"]
        .as_f64()
        .expect("distance");
    assert!(distance < 1e-9);
}

#[test]
fn fig4_chattering_and_effort_pattern_on_a_short_run() {
    let d = shortened("fig4.toml", |f| {
        f.timing.duration_s = 40.0;
        f.metrics.windows = Some(vec![[20.0, 40.0]]);
        f.metrics.sample_times_s = Some(vec![40.0]);
        set(f, "comparison_windows", windows(&[[20.0, 40.0]]));
    });
    let (claims, merit) = claims(&d, 2);
    for id in ["fig4.smc_chatters", "fig4.iorac_effort_pattern"] {
        let c = claims.iter().find(|c| c.id == id).expect("claim");
        println!("{id}: {}", c.measured);
        assert!(c.holds, "{id}: {}", c.measured);
    }
    assert_eq!(
        merit["windows"][0]["controllers"]
            .as_array()
            .expect("runs")
            .len(),
        3
    );
}

#[test]
fn fig4_claims_can_fail_without_switching_and_with_a_demanding_criterion() {
    // SMC without switching gain is a plain PD-like law: it does not chatter more.
    let d = shortened("fig4.toml", |f| {
        f.timing.duration_s = 20.0;
        f.metrics.windows = Some(vec![[10.0, 20.0]]);
        f.metrics.sample_times_s = Some(vec![20.0]);
        set(f, "comparison_windows", windows(&[[10.0, 20.0]]));
        set(f, "error_spread", 1.01.into());
        f.feedback[0].switching_gain = Some(vec![0.0; 4]);
    });
    let (claims, _) = claims(&d, 2);
    let verdict = |id: &str| claims.iter().find(|c| c.id == id).expect("claim").holds;
    assert!(
        !verdict("fig4.smc_chatters"),
        "zero switching gain must not chatter"
    );
    assert!(
        !verdict("fig4.similar_tracking"),
        "a spread limit of 1.01 must fail"
    );
}

#[test]
fn fig2_claims_fail_with_a_tiny_adaptation_gain() {
    let d = shortened("fig2.toml", |f| {
        f.controller.gamma_inv = Some(iorac_sim::scenario::MatrixSpec::Scalar(1e-9));
    });
    let (claims, _) = claims(&d, 1);
    for id in ["fig2.mass_within_tolerance", "fig2.phi_com_converge"] {
        let c = claims.iter().find(|c| c.id == id).expect("claim");
        println!("{id}: {}", c.measured);
        assert!(
            !c.holds,
            "{id} must not hold without adaptation: {}",
            c.measured
        );
    }
}

#[test]
fn parallel_runs_equal_sequential_runs_bit_for_bit() {
    let d = shortened("fig4.toml", |f| {
        f.timing.duration_s = 3.0;
        f.metrics.windows = None;
        f.metrics.sample_times_s = None;
        f.analysis = None;
    });
    let cache = WarmupCache::new();
    let a = run_all(&d, 1, &cache, &|_, _, _| {}).expect("sequential");
    let b = run_all(&d, 3, &cache, &|_, _, _| {}).expect("parallel");
    assert_eq!(a.len(), 3);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.name, y.name);
        assert!(x.recorder == y.recorder, "run {} differs", x.name);
    }
    let (mut ca, mut cb) = (Vec::new(), Vec::new());
    iorac_sim::output::write_timeseries(&d, &a, &mut ca).expect("csv");
    iorac_sim::output::write_timeseries(&d, &b, &mut cb).expect("csv");
    assert!(ca == cb);
}
