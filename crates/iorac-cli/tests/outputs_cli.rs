//! Outputs that survive faults, through the built binary: a run that meets a full disk (a
//! file-size limit), that is killed while writing, or that is killed while simulating
//! leaves its directory marked `INCOMPLETE` with no `summary.json` (never a mix of new and
//! earlier files that looks valid); a complete run leaves `summary.json` and no marker.

mod common;

use common::*;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

/// The Fig. 2 scenario cut to `duration` seconds (no analysis), written into `dir`.
fn short_fig2(dir: &Path, duration: f64) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/fig2.toml")).unwrap();
    let models = root().join("models").display().to_string();
    let body = &text[..text.find("[metrics]").expect("fig2 has [metrics]")];
    let body = body
        .replace("\"../models", &format!("\"{models}"))
        .replace("duration_s = 300.0", &format!("duration_s = {duration}"));
    let path = dir.join("short.toml");
    std::fs::write(&path, body).unwrap();
    path
}

/// `iorac run SCENARIO --out OUT` under `sh` with `prelude` run first (e.g. a `ulimit`).
fn run_in_shell(prelude: &str, scenario: &Path, out: &Path) -> Output {
    let script = format!(
        "{prelude}; exec \"{}\" run \"{}\" --out \"{}\" --quiet",
        env!("CARGO_BIN_EXE_iorac"),
        scenario.display(),
        out.display()
    );
    Command::new("sh").args(["-c", &script]).output().unwrap()
}

fn files_of(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// The directory is clearly failed: the marker, no summary.json, no partial file left under
/// a final name.
fn assert_failed_directory(out: &Path) {
    let names = files_of(out);
    assert!(names.contains(&"INCOMPLETE".to_string()), "{names:?}");
    assert!(!names.contains(&"summary.json".to_string()), "{names:?}");
}

#[test]
fn a_full_disk_leaves_a_failed_directory_and_an_error() {
    let dir = scratch("outputs_cli", "full_disk");
    let scenario = short_fig2(&dir, 20.0);
    let out = dir.join("out");
    // First a complete run: summary.json and its files, no marker.
    let o = run_in_shell("true", &scenario, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let complete = files_of(&out);
    assert!(complete.contains(&"summary.json".to_string()));
    assert!(complete.contains(&"timeseries.csv".to_string()));
    assert!(!complete.contains(&"INCOMPLETE".to_string()));
    // Then the same run with files limited to 512 blocks (the CSV is ~4 MB) and SIGXFSZ
    // ignored: writes fail as on a full disk.
    let o = run_in_shell("trap '' XFSZ; ulimit -f 512", &scenario, &out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one error line: {stderr}");
    assert!(lines[0].starts_with("error: "), "{stderr}");
    assert_failed_directory(&out);
    // The earlier run's files are gone rather than left next to the marker looking valid.
    let names = files_of(&out);
    assert!(!names.contains(&"timeseries.csv".to_string()), "{names:?}");
    assert!(
        !names.iter().any(|n| n.contains(".partial")),
        "a temporary file was left: {names:?}"
    );
}

#[test]
fn a_run_killed_while_writing_leaves_a_failed_directory() {
    let dir = scratch("outputs_cli", "killed_writing");
    let scenario = short_fig2(&dir, 20.0);
    let out = dir.join("out");
    // The file-size signal (SIGXFSZ) kills the process in the middle of writing the CSV.
    let o = run_in_shell("ulimit -f 512", &scenario, &out);
    assert!(
        o.status.code().is_none() || o.status.code() == Some(128 + 25),
        "expected a kill by SIGXFSZ: {:?} {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    assert_failed_directory(&out);
}

#[test]
fn a_run_killed_while_simulating_leaves_a_failed_directory() {
    let dir = scratch("outputs_cli", "killed_running");
    let scenario = short_fig2(&dir, 300.0);
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_iorac"))
        .args(["run"])
        .arg(&scenario)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .spawn()
        .unwrap();
    // Wait until the run has prepared its directory, then kill it (SIGKILL).
    for _ in 0..200 {
        if out.join("INCOMPLETE").exists() {
            break;
        }
        std::thread::sleep(Duration::from_millis(25));
    }
    std::thread::sleep(Duration::from_millis(100));
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "the 300 s run ended before the kill");
    assert_failed_directory(&out);
}
