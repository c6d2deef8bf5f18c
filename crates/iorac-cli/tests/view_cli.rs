//! `iorac run --view` and `iorac view` through the built binary: the replay is written and
//! named on stdout, `iorac view` on the outputs rewrites the same bytes, and bad inputs are
//! one `error:` line with exit code 1.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("view_cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn scenario() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../iorac-view/tests/data/mesh_arm/mesh_arm.toml")
}

fn iorac(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iorac"))
        .args(args)
        .output()
        .expect("the iorac binary runs")
}

/// `iorac run` of the mesh_arm scenario into `out`, with `extra` arguments.
fn run_into(out: &Path, extra: &[&str]) -> Output {
    let s = scenario();
    let mut args = vec![
        "run",
        s.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    iorac(&args)
}

fn one_error_line(out: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one line: {stderr}");
    assert!(lines[0].starts_with("error: "), "{stderr}");
    for n in needles {
        assert!(lines[0].contains(n), "'{n}' missing from: {stderr}");
    }
}

#[test]
fn run_with_view_writes_the_replay_and_view_rewrites_it_identically() {
    let dir = scratch("run");
    let out = dir.join("out");
    let o = run_into(&out, &["--view"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let page = out.join("replay.html");
    assert!(
        stdout
            .lines()
            .any(|l| l.starts_with(&format!("replay: {}", page.display()))),
        "{stdout}"
    );
    let first = std::fs::read(&page).unwrap();
    assert!(first.starts_with(b"<!DOCTYPE html>"));
    std::fs::remove_file(&page).unwrap();
    let o = iorac(&["view", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("replay: "));
    assert!(
        std::fs::read(&page).unwrap() == first,
        "iorac view wrote other bytes"
    );
    // Without --view, no replay.
    let plain = dir.join("plain");
    assert!(run_into(&plain, &[]).status.success());
    assert!(!Path::new(&plain.join("replay.html")).exists());
}

#[test]
fn bad_view_inputs_are_one_error_line() {
    let dir = scratch("errors");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    one_error_line(
        &iorac(&["view", empty.to_str().unwrap()]),
        &["replay", "summary.json", "cannot read"],
    );
    let out = dir.join("out");
    assert!(run_into(&out, &[]).status.success());
    one_error_line(
        &iorac(&["view", out.to_str().unwrap(), "--scenario", "missing.toml"]),
        &["missing.toml", "--scenario"],
    );
    one_error_line(
        &iorac(&["view", out.to_str().unwrap(), "--frame-rate", "0"]),
        &["--frame-rate", "> 0"],
    );
}
