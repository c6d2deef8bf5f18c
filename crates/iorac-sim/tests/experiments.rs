//! Figures of merit and claims on short Arm4D runs (experiments.md §1): COM of the true
//! parameters against Table I, the identifiability analysis of Fig. 3 (structural, so it
//! holds on a short run), the chattering measure of Fig. 4, and determinism of parallel runs.

use std::path::PathBuf;

use iorac_sim::experiments::{analyse, paper_body_com};
use iorac_sim::runner::run_all;
use iorac_sim::scenario::{Scenario, ScenarioFile};

fn scenario_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios")
        .join(name)
}

fn shortened(name: &str, edit: impl FnOnce(&mut ScenarioFile)) -> Scenario {
    let path = scenario_path(name);
    let text = std::fs::read_to_string(&path).expect("scenario present");
    let mut file: ScenarioFile = toml::from_str(&text).expect("scenario parses");
    edit(&mut file);
    Scenario::from_file(file, &path, path.parent().expect("dir")).expect("valid")
}

#[test]
fn true_parameters_give_the_com_of_table_one() {
    let sc = Scenario::load(&scenario_path("fig3.toml")).expect("fig3 loads");
    // spec arm4d.md 4.2 (m): d1 on link 3, d2 on link 4
    let expected = [
        [-0.005569284, 0.082953081, -0.002701444],
        [0.093565517, 0.174636537, -0.003056239],
    ];
    for (b, e) in expected.iter().enumerate() {
        let d = paper_body_com(&sc, b, &sc.p_true[7 * b..7 * b + 7]).expect("paper block");
        for i in 0..3 {
            assert!(
                (d[i] - e[i]).abs() < 1e-8,
                "body {}: d[{i}] = {} vs {}",
                b + 1,
                d[i],
                e[i]
            );
        }
    }
    assert!(paper_body_com(&sc, 2, &sc.p_true[..7]).is_none());
}

#[test]
fn identifiability_of_fig3_on_a_short_run() {
    let sc = shortened("fig3.toml", |f| {
        f.timing.duration_s = 30.0;
        f.analysis.sample_times_s = vec![10.0, 30.0];
    });
    let runs = run_all(&sc, 1, &|_, _| {}).expect("run");
    let a = analyse(&sc, &runs).expect("analysis");
    let ident = a
        .claims
        .iter()
        .find(|c| c.id == "fig3.identifiability")
        .expect("claim");
    println!("{}", ident.measured);
    assert!(ident.holds, "{}", ident.measured);
    let id = &a.merit["identifiability"];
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
    let d: f64 = id["expected_direction_distance_from_null_space"]
        .as_f64()
        .expect("distance");
    assert!(d < 1e-9);
}

#[test]
fn fig4_chattering_and_effort_pattern_on_a_short_run() {
    let sc = shortened("fig4.toml", |f| {
        f.timing.duration_s = 40.0;
        f.analysis.comparison_windows = vec![[20.0, 40.0]];
    });
    let runs = run_all(&sc, 2, &|_, _| {}).expect("run");
    let a = analyse(&sc, &runs).expect("analysis");
    for id in ["fig4.smc_chatters", "fig4.iorac_effort_pattern"] {
        let c = a.claims.iter().find(|c| c.id == id).expect("claim");
        println!("{id}: {}", c.measured);
        assert!(c.holds, "{id}: {}", c.measured);
    }
    let w = &a.merit["windows"][0];
    assert_eq!(w["controllers"].as_array().expect("runs").len(), 3);
}

#[test]
fn parallel_runs_equal_sequential_runs_bit_for_bit() {
    let sc = shortened("fig4.toml", |f| f.timing.duration_s = 3.0);
    let a = run_all(&sc, 1, &|_, _| {}).expect("sequential");
    let b = run_all(&sc, 3, &|_, _| {}).expect("parallel");
    assert_eq!(a.len(), 3);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.name, y.name);
        assert!(x.recorder == y.recorder, "run {} differs", x.name);
    }
    let (mut ca, mut cb) = (Vec::new(), Vec::new());
    iorac_sim::report::write_timeseries(&sc, &a, &mut ca).expect("csv");
    iorac_sim::report::write_timeseries(&sc, &b, &mut cb).expect("csv");
    assert!(ca == cb);
}
