//! The safety supervisor end to end through the built binary: the example scenario
//! `scenarios/examples/arm4d_supervised.toml` injects a NaN position (3.0-3.2 s) and a
//! frozen measurement (6.0-6.1 s); the run must complete, the time series must show the
//! safe state over each fault and control again one second after it, every applied torque
//! must respect the limits, and summary.json must count the faults.

mod common;

use common::*;

use std::process::Command;

use serde_json::Value;

#[test]
fn sensor_faults_bring_the_safe_state_and_control_resumes() {
    let out = scratch("safety_cli", "supervised");
    let o = Command::new(env!("CARGO_BIN_EXE_iorac"))
        .current_dir(root())
        .args(["run", "scenarios/examples/arm4d_supervised.toml", "--out"])
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("INCOMPLETE").exists());

    let (names, columns) = read_csv(&out.join("timeseries.csv"));
    let col = |name: &str| {
        let i = names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("no column {name}"));
        &columns[i]
    };
    let t = col("t");
    let safe = col("iorac.supervisor.safe_state");
    let fault = col("iorac.supervisor.fault");
    let at = |time: f64| t.iter().position(|&x| (x - time).abs() < 1e-9).unwrap();
    // Normal before the first fault; the safe state over each fault; control again after
    // 250 valid periods (1 s) following each fault.
    assert!(safe[..at(2.99)].iter().all(|&s| s == 0.0));
    for time in [3.05, 3.19, 4.0, 6.05, 6.5] {
        assert_eq!(safe[at(time)], 1.0, "safe state at t = {time} s");
    }
    for time in [4.5, 5.9, 7.5, 10.0] {
        assert_eq!(safe[at(time)], 0.0, "control at t = {time} s");
    }
    // The fault codes name the faults (1 + index in summary.json's supervisor_fault_codes).
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let codes: Vec<&str> = summary["supervisor_fault_codes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    let code_of = |name: &str| 1.0 + codes.iter().position(|c| *c == name).unwrap() as f64;
    assert!(fault[at(3.0)..at(3.2)]
        .iter()
        .any(|&f| f == code_of("non_finite_measurement")));
    assert!(fault[at(6.0)..at(6.1)]
        .iter()
        .any(|&f| f == code_of("stale_measurement")));
    // Every applied torque is finite and within the scenario's limits [160, 60, 20, 25] N m,
    // including the damping brake of the safe state.
    for (m, limit) in [("q1", 160.0), ("q2", 60.0), ("q3", 20.0), ("q4", 25.0)] {
        let u = col(&format!("iorac.u.{m}"));
        assert!(
            u.iter().all(|x| x.is_finite() && x.abs() <= limit + 1e-12),
            "torque of {m} beyond {limit} N m"
        );
    }
    // summary.json counts the two entries and the faulted periods.
    let sup = &summary["safety"][0]["supervisor"];
    assert_eq!(sup["safe_state_entries"], 2);
    assert!(sup["faults"]["non_finite_measurement"].as_u64().unwrap() >= 40);
    assert!(sup["faults"]["stale_measurement"].as_u64().unwrap() >= 10);
    assert_eq!(sup["periods"], 2500);
}
