//! Bad closed-chain scenario input gives one clear line naming the file, the line, the key
//! and what is allowed: a filter covariance that is not positive definite, not symmetric or
//! of the wrong size, an unknown key, a control rate that does not divide the plant rate, a
//! BMFLC without frequencies, a block Gamma of the wrong length, unknown frames and
//! constraints, the authors' Coriolis form on a closed chain, a warm-up without estimator.

use std::path::PathBuf;

use iorac_sim::scenario::{compile, parse};

fn path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/bad_closed_chain.toml")
}

fn base() -> String {
    let good = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/fig6f.toml");
    std::fs::read_to_string(good).unwrap()
}

fn load(text: &str) -> Result<(), String> {
    let file = parse(text, "bad_closed_chain.toml").map_err(|e| e.to_string())?;
    compile(file, &path(), text, None)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

fn error(text: &str) -> String {
    let line = load(text).expect_err("must be rejected");
    assert!(!line.contains('\n'), "not one line: {line}");
    assert!(
        line.contains("bad_closed_chain.toml"),
        "no file name: {line}"
    );
    println!("{line}");
    line
}

fn with(extra_after: &str, insert: &str) -> String {
    base().replacen(extra_after, &format!("{extra_after}\n{insert}"), 1)
}

#[test]
fn the_good_scenario_loads() {
    load(&base()).unwrap();
}

#[test]
fn bad_covariances_are_one_clear_line() {
    let line = error(&base().replace(
        "[estimator.controller_model]",
        "[estimator.covariances]\np0 = -1e-6\n\n[estimator.controller_model]",
    ));
    assert!(line.contains("estimator.covariances"), "{line}");
    assert!(
        line.contains("P0") && line.contains("positive definite"),
        "{line}"
    );
    assert!(line.contains("smallest eigenvalue"), "{line}");
    let mut rows = vec![vec![0.0; 7]; 7];
    for (i, r) in rows.iter_mut().enumerate() {
        r[i] = 1e-6;
    }
    rows[0][1] = 1e-3;
    let line = error(&base().replace(
        "[estimator.controller_model]",
        &format!("[estimator.covariances]\nq = {rows:?}\n\n[estimator.controller_model]"),
    ));
    assert!(line.contains('Q') && line.contains("symmetric"), "{line}");
    let line = error(&base().replace(
        "[estimator.controller_model]",
        "[estimator.covariances]\nr_base = [1e-6, 1e-6, 1e-6, 1e-6, 1e-6, -1.0, 1.0, 1.0]\n\n[estimator.controller_model]",
    ));
    assert!(
        line.contains("R_base") && line.contains("semidefinite"),
        "{line}"
    );
    let line = error(&base().replace(
        "[estimator.controller_model]",
        "[estimator.covariances]\np0 = [1e-6, 1e-6]\n\n[estimator.controller_model]",
    ));
    assert!(
        line.contains("estimator.covariances.p0") && line.contains("17"),
        "{line}"
    );
    assert!(line.contains("line "), "{line}");
}

#[test]
fn keys_rates_blocks_and_names() {
    let line = error(&with("[warmup]", "durations = 3.0"));
    assert!(line.contains("durations"), "{line}");
    let line = error(&base().replace("control_rate_hz = 250.0", "control_rate_hz = 300.0"));
    assert!(
        line.contains("timing.control_rate_hz") && line.contains("divide"),
        "{line}"
    );
    let line = error(&base().replace(
        "frequencies = { kind = \"linspace\", lo_hz = 2.0, hi_hz = 7.0, n = 16 }",
        "frequencies = { kind = \"list\", hz = [] }",
    ));
    assert!(line.contains("blocks[2].frequencies"), "{line}");
    let line = error(&base().replace(
        "gamma_inv = [1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0]",
        "gamma_inv = [1.0, 2.0]",
    ));
    assert!(
        line.contains("blocks[0].gamma_inv") && line.contains("10"),
        "{line}"
    );
    let line = error(&base().replace("hand_imu = \"ArmIMU2Frame\"", "hand_imu = \"Nowhere\""));
    assert!(
        line.contains("estimator.hand_imu") && line.contains("Nowhere"),
        "{line}"
    );
    let line = error(&base().replace(
        "coupling_constraint = \"wrist_sp_coupling\"",
        "coupling_constraint = \"wrist\"",
    ));
    assert!(
        line.contains("coupling_constraint") && line.contains("'wrist'"),
        "{line}"
    );
    let line = error(&base().replace("axis_frame = \"ArmDevFlexFrame\"", "axis_frame = \"Flex\""));
    assert!(line.contains("user_torques[1].axis_frame"), "{line}");
    let line = error(&base().replace(
        "factorisation = \"christoffel\"",
        "factorisation = \"reference\"",
    ));
    assert!(
        line.contains("controller.factorisation") && line.contains("tree"),
        "{line}"
    );
    let start = base().find("# Wrist identification").unwrap();
    let end = base().find("# 30 s initialisation").unwrap();
    let mut no_estimator = base();
    no_estimator.replace_range(start..end, "");
    let line = error(&no_estimator);
    assert!(
        line.contains("warmup") && line.contains("estimator"),
        "{line}"
    );
}
