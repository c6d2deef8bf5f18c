//! `iorac run` and `iorac reproduce` on closed-chain scenarios (the wrist exoskeleton)
//! through the built binary: a short run with the estimator writes its outputs with the
//! expected schema, `reproduce` adds the Fig. 6 overview, and a filter covariance that is not
//! positive definite is one clear stderr line with exit code 1.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("closed_chain_cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// The repository's scenario `name` shortened to 2 s after a 1 s warm-up, with absolute
/// model paths and the seed 2.
fn scenario(name: &str, extra_estimator: &str) -> String {
    let text = std::fs::read_to_string(root().join(format!("scenarios/{name}.toml"))).unwrap();
    let models = root().join("models/tawe");
    text.replace("\"../models/tawe/", &format!("\"{}/", models.display()))
        .replace("duration_s = 120.0", "duration_s = 2.0")
        .replace("duration_s = 30.0", "duration_s = 1.0")
        .replace("seed = 1 ", "seed = 2 ")
        .replace("windows = [[20.0, 120.0]]", "windows = [[0.5, 2.0]]")
        .replace(
            "kind = \"tawe_fig6\"",
            "kind = \"tawe_fig6\"\ntremor_window_s = 1.0",
        )
        .replace(
            "[estimator.controller_model]",
            &format!("{extra_estimator}\n[estimator.controller_model]"),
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
fn a_short_run_with_the_estimator_writes_its_outputs() {
    let dir = scratch("run");
    std::fs::write(dir.join("fig6d.toml"), scenario("fig6d", "")).unwrap();
    let out = iorac(&["run", "fig6d.toml", "--out", "out", "--quiet"], &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "timeseries.csv",
        "summary.json",
        "fig6d.png",
        "fig6d.svg",
        "fig6d_overview.png",
    ] {
        assert!(dir.join("out").join(f).is_file(), "{f} missing");
    }
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(
        summary["controlled_coordinates"],
        serde_json::json!(["rud", "fe"])
    );
    assert_eq!(summary["motors"], serde_json::json!(["w1", "w2"]));
    let run = &summary["analysis"]["run"];
    assert!(run["residual"]["max"].as_f64().unwrap() < 1e-6);
    assert!(run["estimator"]["after_warmup"]["d0_error_mm"].is_number());
    assert!(summary["analysis"]["tremor_band"]["lines"]
        .as_array()
        .unwrap()
        .is_empty());
    let csv = std::fs::read_to_string(dir.join("out/timeseries.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with(
            "t,r.rud,r.fe,rdot.rud,rdot.fe,w.w1,w.w2,u_user.rud,u_user.fe,iorac.q.rud,"
        ),
        "{header}"
    );
    for col in [
        "iorac.q_hat.sp",
        "iorac.residual",
        "iorac.est.c_w",
        "iorac.p_hat.hand.m",
    ] {
        assert!(header.split(',').any(|h| h == col), "{col} missing");
    }
    // 2 s at 500 Hz, every 5th sample: 1001 samples -> 201 rows
    assert_eq!(csv.lines().count(), 1 + 201);
}

#[test]
fn reproduce_adds_the_fig6_overview() {
    let dir = scratch("reproduce");
    let sc = dir.join("scenarios");
    std::fs::create_dir_all(&sc).unwrap();
    std::fs::write(sc.join("fig6d.toml"), scenario("fig6d", "")).unwrap();
    std::fs::write(sc.join("fig6e.toml"), scenario("fig6e", "")).unwrap();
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
    assert!(report.contains("## fig6d: Fig. 6 (d)"), "{report}");
    assert!(report.contains("## fig6_overview"));
    assert!(report.contains("fig6e.tremor_increases_oscillation"));
    assert!(report.contains("![fig6e](fig6e/fig6e.png)"));
}

#[test]
fn an_indefinite_filter_covariance_is_one_error_line() {
    let dir = scratch("bad");
    std::fs::write(
        dir.join("bad.toml"),
        scenario(
            "fig6d",
            "[estimator.covariances]\np0 = [1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, -1e-6]\n",
        ),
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
