//! Bad TAWE scenario input gives one clear line naming the file, the key and what is
//! allowed: a filter covariance that is not positive definite, a covariance of the wrong
//! size, an unknown key, a control rate that does not divide the plant rate, a wrong
//! experiment, a BMFLC without frequencies.

use std::path::PathBuf;

use iorac_sim::tawe::TaweScenario;

fn path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/bad_tawe.toml")
}

fn scenario_text(extra: &str) -> String {
    format!(
        r#"name = "bad"
experiment = "tawe"
kinematics = "identified"

[models]
plant = "../models/tawe/plant.toml"
controller = "../models/tawe/controller.toml"

[timing]
duration_s = 1.0
warmup_s = 0.5
{extra}
"#
    )
}

fn error(extra: &str) -> String {
    let text = scenario_text(extra);
    let err = TaweScenario::from_str(&text, &path(), None).unwrap_err();
    let line = err.to_string();
    assert!(!line.contains('\n'), "not one line: {line}");
    assert!(line.contains("bad_tawe.toml"), "no file name: {line}");
    line
}

#[test]
fn the_good_scenario_loads() {
    assert!(TaweScenario::from_str(&scenario_text(""), &path(), None).is_ok());
}

#[test]
fn an_indefinite_initial_covariance_is_one_clear_line() {
    let line = error("[ekf]\np0 = -1e-6\n");
    assert!(line.contains("ekf"), "{line}");
    assert!(line.contains("P0"), "{line}");
    assert!(line.contains("positive definite"), "{line}");
    assert!(line.contains("smallest eigenvalue"), "{line}");
    println!("{line}");
}

#[test]
fn a_non_symmetric_or_negative_noise_covariance_is_rejected() {
    let mut rows = vec![vec![0.0; 7]; 7];
    for (i, r) in rows.iter_mut().enumerate() {
        r[i] = 1e-6;
    }
    rows[0][1] = 1e-3;
    let text = format!("[ekf]\nq = {rows:?}\n");
    let line = error(&text);
    assert!(line.contains("Q") && line.contains("symmetric"), "{line}");
    let line = error("[ekf]\nr_base = [1e-6, 1e-6, 1e-6, 1e-6, 1e-6, -1.0, 1.0, 1.0]\n");
    assert!(
        line.contains("R_base") && line.contains("semidefinite"),
        "{line}"
    );
}

#[test]
fn a_covariance_of_the_wrong_size_names_the_key() {
    let line = error("[ekf]\np0 = [1e-6, 1e-6]\n");
    assert!(line.contains("ekf.p0") && line.contains("17"), "{line}");
}

#[test]
fn other_bad_inputs() {
    let line = error("[signals]\ntremors = true\n");
    assert!(line.contains("tremors"), "{line}");
    let text = scenario_text("").replace(
        "duration_s = 1.0",
        "duration_s = 1.0\ncontrol_rate_hz = 300.0",
    );
    let line = TaweScenario::from_str(&text, &path(), None)
        .unwrap_err()
        .to_string();
    assert!(
        line.contains("timing.control_rate_hz") && line.contains("divide"),
        "{line}"
    );
    let text = scenario_text("").replace("experiment = \"tawe\"", "experiment = \"arm4d_fig2\"");
    let line = TaweScenario::from_str(&text, &path(), None)
        .unwrap_err()
        .to_string();
    assert!(line.contains("experiment"), "{line}");
    let line = error("[controller.bmflc]\nfrequencies = { kind = \"list\", hz = [] }\n");
    assert!(line.contains("controller.bmflc.frequencies"), "{line}");
    let line = error("[controller]\ngamma_hand = [1.0, 2.0]\n");
    assert!(
        line.contains("controller.gamma_hand") && line.contains("10"),
        "{line}"
    );
}
