//! The README walk-through "Your own exoskeleton from one URDF" through the built binary:
//! `scenarios/examples/upper_limb.toml` (the 7-DOF URDF of `models/upper_limb` as plant and as
//! controller model, the hand link's inertia unknown, a supervisor from the URDF limits) must
//! run, write its figures of merit, track with a small bounded error once the start-up
//! transient is over, learn the hand's parameters, and keep every applied torque and every
//! joint position inside the URDF's limits.

mod common;

use common::*;

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

/// `(joint, lower, upper, effort)` of the URDF's `<limit>` elements, in file order.
fn urdf_limits() -> Vec<(String, f64, f64, f64)> {
    let text = std::fs::read_to_string(root().join("models/upper_limb/upper_limb_exo.urdf"))
        .expect("URDF");
    let attr = |s: &str, name: &str| -> f64 {
        let key = format!("{name}=\"");
        let i = s.find(&key).expect(name) + key.len();
        s[i..s[i..].find('"').unwrap() + i].parse().unwrap()
    };
    let mut out = Vec::new();
    let mut joint = String::new();
    for line in text.lines() {
        if let Some(i) = line.find("<joint name=\"") {
            if line.contains("type=") {
                let rest = &line[i + 13..];
                joint = rest[..rest.find('"').unwrap()].to_string();
            }
        }
        if line.contains("<limit ") {
            out.push((
                joint.clone(),
                attr(line, "lower"),
                attr(line, "upper"),
                attr(line, "effort"),
            ));
        }
    }
    out
}

#[test]
fn upper_limb_walkthrough_runs_tracks_and_respects_the_urdf_limits() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("upper_limb_cli");
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_iorac"))
        .current_dir(root())
        .args(["run", "scenarios/examples/upper_limb.toml", "--out"])
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.starts_with("upper_limb: 1 run(s), 20 s simulated"),
        "{stdout}"
    );
    assert!(!out.join("INCOMPLETE").exists());

    // summary.json: claims (none of the paper's for a generic scenario), figures of merit.
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary["claims"].is_array());
    assert_eq!(summary["failed_runs"].as_array().unwrap().len(), 0);
    let joints: Vec<&str> = summary["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_str().unwrap())
        .collect();
    assert_eq!(joints.len(), 7);
    assert!(joints.contains(&"upper_arm_length"));
    let merit = &summary["figures_of_merit"]["variants"][0];
    assert_eq!(merit["name"], "iorac");
    let windows = merit["tracking"].as_array().unwrap();
    assert_eq!(windows.len(), 3);
    // After the start-up transient ([5, 20] s and [15, 20] s) the RMS tracking error is
    // finite and below 5 mrad (5 mm on the slider) on every joint (measured: at most 0.37).
    for w in &windows[1..] {
        for rms in w["rms_rad"].as_array().unwrap() {
            let rms = rms.as_f64().unwrap();
            assert!(rms.is_finite() && rms < 5e-3, "{w}");
        }
    }
    // The hand's ten parameters are learned from zero: the error shrinks tenfold
    // (measured: 0.311 -> 0.0034).
    let p = &merit["parameters"];
    let (initial, last) = (
        p["initial_norm"].as_f64().unwrap(),
        p["final_norm"].as_f64().unwrap(),
    );
    assert!(last.is_finite() && last < 0.1 * initial, "{p}");
    // The supervisor ran in every control period and never needed its safe state.
    let sup = &summary["safety"][0]["supervisor"];
    assert_eq!(sup["periods"], 5000);
    assert_eq!(sup["safe_state_entries"], 0);

    // The time series: every applied torque within the URDF effort, every position within
    // the URDF range, the whole run long.
    let (names, columns) = read_csv(&out.join("timeseries.csv"));
    let col = |name: &str| {
        let i = names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("no column {name}"));
        &columns[i]
    };
    let limits = urdf_limits();
    assert_eq!(limits.len(), 7);
    for (joint, lower, upper, effort) in &limits {
        for (k, u) in col(&format!("iorac.u.{joint}")).iter().enumerate() {
            assert!(
                u.is_finite() && u.abs() <= effort + 1e-12,
                "{joint}: u = {u} at row {k}"
            );
        }
        for (k, q) in col(&format!("iorac.q.{joint}")).iter().enumerate() {
            assert!(
                q.is_finite() && *q >= *lower && *q <= *upper,
                "{joint}: q = {q} outside [{lower}, {upper}] at row {k}"
            );
        }
        for flags in col(&format!("iorac.supervisor.flags.{joint}")) {
            // no non-finite measurement (16) or command (32)
            assert!(*flags < 16.0, "{joint}: flags {flags}");
        }
    }
    assert!(col("iorac.supervisor.safe_state").iter().all(|s| *s == 0.0));
}
