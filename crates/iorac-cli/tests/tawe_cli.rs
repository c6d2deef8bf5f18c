//! `iorac run` and `iorac reproduce` on TAWE scenarios through the built binary: a short
//! WKI run writes its outputs with the expected schema, `reproduce` adds the Fig. 6 sections,
//! and a filter covariance that is not positive definite is one clear stderr line with exit
//! code 1.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn models() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/tawe")
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("tawe_cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn scenario(name: &str, tremor: bool, extra: &str) -> String {
    let m = models();
    format!(
        r#"name = "{name}"
description = "short TAWE run"
experiment = "tawe"
kinematics = "identified"

[models]
plant = "{plant}"
controller = "{ctrl}"

[timing]
duration_s = 2.0
warmup_s = 1.0

[signals]
seed = 2
disturbance = true
noise = true
tremor = {tremor}

[analysis]
error_window = [0.5, 2.0]
tremor_window_s = 1.0
{extra}
"#,
        plant = m.join("plant.toml").display(),
        ctrl = m.join("controller.toml").display()
    )
}

fn iorac(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iorac"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("iorac runs")
}

#[test]
fn a_short_wki_run_writes_its_outputs() {
    let dir = scratch("run");
    std::fs::write(dir.join("fig6d.toml"), scenario("fig6d", false, "")).unwrap();
    let out = iorac(&["run", "fig6d.toml", "--out", "out", "--quiet"], &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "timeseries.csv",
        "estimates.csv",
        "summary.json",
        "fig6d.png",
        "fig6d.svg",
    ] {
        assert!(dir.join("out").join(f).is_file(), "{f} missing");
    }
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["experiment"], "tawe");
    let merit = &summary["figures_of_merit"];
    assert!(merit["max_constraint_residual"].as_f64().unwrap() < 1e-6);
    assert!(merit["wki_after_warmup"]["d0_error_mm"].is_number());
    assert_eq!(merit["tremor"]["lines"].as_array().unwrap().len(), 7);
    let csv = std::fs::read_to_string(dir.join("out/timeseries.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("t,r_rud,r_fe,"), "{header}");
    // 2 s at 500 Hz, every 5th sample: 1001 samples -> 201 rows
    assert_eq!(csv.lines().count(), 1 + 201);
}

#[test]
fn reproduce_adds_the_fig6_overview() {
    let dir = scratch("reproduce");
    let sc = dir.join("scenarios");
    std::fs::create_dir_all(&sc).unwrap();
    std::fs::write(sc.join("fig6d.toml"), scenario("fig6d", false, "")).unwrap();
    std::fs::write(sc.join("fig6e.toml"), scenario("fig6e", true, "")).unwrap();
    let out = iorac(
        &[
            "reproduce",
            "--scenarios",
            "scenarios",
            "--out",
            "rep",
            "--quiet",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = std::fs::read_to_string(dir.join("rep/REPORT.md")).unwrap();
    assert!(report.contains("## fig6d: short TAWE run"));
    assert!(report.contains("## fig6_overview"));
    assert!(report.contains("fig6e.tremor_increases_oscillation"));
    assert!(report.contains("![fig6e](fig6e/fig6e.png)"));
}

#[test]
fn an_indefinite_filter_covariance_is_one_error_line() {
    let dir = scratch("bad");
    std::fs::write(
        dir.join("bad.toml"),
        scenario("bad", false, "\n[ekf]\np0 = [1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, -1e-6]\n"),
    )
    .unwrap();
    let out = iorac(&["run", "bad.toml", "--out", "out", "--quiet"], &dir);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(
        err.contains("bad.toml") && err.contains("P0") && err.contains("positive definite"),
        "{err}"
    );
}
