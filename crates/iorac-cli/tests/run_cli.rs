//! `iorac run` and `iorac reproduce` end to end through the built binary: outputs and their
//! schemas, bit-identical reruns, and one clear stderr line with a non-zero exit for every
//! bad scenario (c1 < 2, Gamma not positive definite, unknown key, missing model, NaN).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn models() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/arm4d")
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("run_cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// A short Arm4D scenario (Fig. 4 setting: both bodies, disturbance, PD and IO-RAC).
fn scenario_text(duration: f64) -> String {
    let m = models();
    format!(
        r#"name = "short"
seed = 3

[models]
plant = "{plant}"
controller = "{ctrl}"

[timing]
sim_rate_hz = 500.0
control_rate_hz = 250.0
duration_s = {duration}

[initial]
q = [0.5235987755982988, -1.0471975511965976, -0.7853981633974483, 1.0471975511965976]
qdot = [0.0, 0.0, 0.0, 0.0]

[[blocks]]
kind = "paper_body"
name = "body1"
body = "upper_arm"
vertices = ["Link3Tetra1", "Link3Tetra2", "Link3Tetra3", "Link3Tetra4"]

[[blocks]]
kind = "paper_body"
name = "body2"
body = "forearm"
vertices = ["Link4Tetra1", "Link4Tetra2", "Link4Tetra3", "Link4Tetra4"]

[controller]
k1 = 4.0
k2 = 0.25
k3 = 2.0
c1 = 2.0
jw = [1.2, 0.4, 1.2, 0.4]
gamma_inv = [2.0, 0.2, 0.2, 0.2, 2.0, 2.0, 2.0, 2.0, 0.2, 0.2, 0.2, 2.0, 2.0, 2.0]

[[feedback]]
name = "pd"
kind = "pd"

[[feedback]]
name = "iorac"
kind = "iorac"

[reference]
frequencies = {{ kind = "linspace", lo_hz = 0.2, hi_hz = 0.3, n = 10 }}
amplitudes = {{ kind = "seeded", base = 0.4 }}
scale = [1.0, 1.0, 0.5, 1.0]
offset = [0.5235987755982988, -1.0471975511965976, -0.7853981633974483, 1.0471975511965976]

[disturbance]
frequencies = {{ kind = "linspace", lo_hz = 4.0, hi_hz = 8.94427190999916, n = 20 }}
amplitudes = {{ kind = "seeded", base = 1.0 }}
seed_offset = 1
scale = [3.0, 1.0, 3.0, 1.0]
"#,
        plant = m.join("plant.toml").display(),
        ctrl = m.join("controller_both.toml").display(),
    )
}

fn iorac(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iorac"))
        .args(args)
        .output()
        .expect("the iorac binary runs")
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write scenario");
    p.display().to_string()
}

/// Runs a bad scenario: exit code 1, exactly one stderr line starting with `error:` that
/// contains every `needle`.
fn expect_error(name: &str, text: &str, needles: &[&str]) {
    let dir = scratch(name);
    let path = write(&dir, &format!("{name}.toml"), text);
    let out_dir = dir.join("out").display().to_string();
    let out = iorac(&["run", &path, "--out", &out_dir, "--quiet"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{name}: {stderr}");
    assert_eq!(
        out.status.code(),
        Some(1),
        "{name}: exit status {:?}",
        out.status
    );
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{name}: stderr must be one line: {stderr}");
    assert!(lines[0].starts_with("error: "), "{name}: {stderr}");
    for n in needles {
        assert!(lines[0].contains(n), "{name}: '{n}' missing from: {stderr}");
    }
    assert!(out.stdout.is_empty(), "{name}: nothing on stdout");
}

#[test]
fn run_writes_csv_summary_and_figures() {
    let dir = scratch("ok");
    let path = write(&dir, "short.toml", &scenario_text(2.0));
    let out_dir = dir.join("out");
    let out = iorac(&[
        "run",
        &path,
        "--out",
        &out_dir.display().to_string(),
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(out_dir.join("timeseries.csv")).expect("csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(&header[..4], &["t", "r.q1", "r.q2", "r.q3"]);
    for col in [
        "w.q4",
        "pd.q.q1",
        "pd.qdot.q4",
        "pd.p_hat.body2.c3",
        "pd.u.q1",
        "pd.u_b.q4",
        "iorac.q.q1",
        "iorac.u_b.q4",
        "iorac.p_hat.body1.m",
    ] {
        assert!(header.contains(&col), "column {col} missing");
    }
    // 1 (t) + 3 x 4 shared + 2 x (4 + 4 + 14 + 4 + 4)
    assert_eq!(header.len(), 13 + 2 * 30);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().expect("number")).collect())
        .collect();
    assert_eq!(rows.len(), 1001, "2 s at 500 Hz, both ends included");
    assert_eq!(rows[1][0], 0.002);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    // zero torque in the first step, held for two steps after
    let u1 = header.iter().position(|h| *h == "iorac.u.q1").expect("u1");
    assert_eq!(rows[0][u1], 0.0);
    assert_ne!(rows[1][u1], 0.0);
    assert_eq!(rows[1][u1], rows[2][u1]);
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(out_dir.join("summary.json")).expect("summary"),
    )
    .expect("json");
    assert_eq!(summary["scenario"], "short");
    assert_eq!(summary["signal_seeds"]["reference"], 3);
    assert_eq!(summary["signal_seeds"]["disturbance"], 4);
    assert_eq!(summary["controllers"], serde_json::json!(["pd", "iorac"]));
    let variants = summary["figures_of_merit"]["variants"]
        .as_array()
        .expect("variants");
    assert_eq!(variants.len(), 2);
    assert_eq!(variants[1]["name"], "iorac");
    assert_eq!(
        variants[1]["tracking"][0]["rms_rad"]
            .as_array()
            .expect("rms")
            .len(),
        4
    );
    assert_eq!(
        summary["joint_names"],
        serde_json::json!(["q1", "q2", "q3", "q4"])
    );
    for f in ["short_overview.png", "short_overview.svg"] {
        let len = std::fs::metadata(out_dir.join(f)).expect(f).len();
        assert!(len > 10_000, "{f} has {len} bytes");
    }
}

#[test]
fn same_scenario_and_seed_give_bit_identical_outputs() {
    let dir = scratch("determinism");
    let path = write(&dir, "short.toml", &scenario_text(3.0));
    let mut csv = Vec::new();
    let mut summaries = Vec::new();
    for (k, jobs) in ["1", "2"].iter().enumerate() {
        let out_dir = dir.join(format!("out{k}"));
        let out = iorac(&[
            "run",
            &path,
            "--out",
            &out_dir.display().to_string(),
            "--quiet",
            "--jobs",
            jobs,
        ]);
        assert!(
            out.status.success(),
            "stderr: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        csv.push(std::fs::read(out_dir.join("timeseries.csv")).expect("csv"));
        summaries.push(std::fs::read(out_dir.join("summary.json")).expect("summary"));
    }
    assert!(csv[0].len() > 100_000);
    assert!(csv[0] == csv[1], "CSV differs between two runs");
    assert!(
        summaries[0] == summaries[1],
        "summary.json differs between two runs"
    );
    // another seed gives another run
    let out_dir = dir.join("other");
    let out = iorac(&[
        "run",
        &path,
        "--out",
        &out_dir.display().to_string(),
        "--quiet",
        "--seed",
        "9",
    ]);
    assert!(out.status.success());
    assert!(std::fs::read(out_dir.join("timeseries.csv")).expect("csv") != csv[0]);
}

#[test]
fn c1_below_two_is_rejected() {
    let text = scenario_text(1.0).replace("c1 = 2.0", "c1 = 1.0");
    expect_error("c1", &text, &["c1.toml", "controller", "c1 >= 2", "c1 = 1"]);
}

#[test]
fn gamma_not_positive_definite_is_rejected() {
    let text = scenario_text(1.0).replace("gamma_inv = [2.0, 0.2,", "gamma_inv = [2.0, -0.2,");
    expect_error(
        "gamma",
        &text,
        &["gamma.toml", "Gamma", "positive definite"],
    );
}

#[test]
fn full_gamma_not_symmetric_is_rejected() {
    let rows: Vec<String> = (0..14)
        .map(|i| {
            let r: Vec<String> = (0..14)
                .map(|j| match (i, j) {
                    _ if i == j => "1.0".to_string(),
                    (0, 1) => "0.5".to_string(),
                    _ => "0.0".to_string(),
                })
                .collect();
            format!("[{}]", r.join(", "))
        })
        .collect();
    let text = scenario_text(1.0).replace(
        "gamma_inv = [2.0, 0.2, 0.2, 0.2, 2.0, 2.0, 2.0, 2.0, 0.2, 0.2, 0.2, 2.0, 2.0, 2.0]",
        &format!("gamma_inv = [{}]", rows.join(", ")),
    );
    expect_error(
        "gamma_full",
        &text,
        &["gamma_full.toml", "Gamma", "asymmetry"],
    );
}

#[test]
fn unknown_keys_are_rejected_with_their_name() {
    let text = scenario_text(1.0).replace("k3 = 2.0", "k3 = 2.0\nk5 = 1.0");
    let line = text
        .lines()
        .position(|l| l.starts_with("k5"))
        .expect("k5 line")
        + 1;
    let at = format!("line {line}:");
    expect_error(
        "unknown",
        &text,
        &["unknown.toml", &at, "unknown field `k5`"],
    );
    let text = scenario_text(1.0).replace("body = \"forearm\"", "body = \"forearm\"\nmass = 1.0");
    expect_error(
        "unknown_block",
        &text,
        &["unknown_block.toml", "unknown field `mass`"],
    );
    let text = scenario_text(1.0).replace("[timing]", "[timming]");
    expect_error("unknown_table", &text, &["unknown_table.toml", "timming"]);
}

#[test]
fn missing_model_file_is_rejected() {
    let text = scenario_text(1.0).replace("plant.toml", "no_such_plant.toml");
    expect_error(
        "missing",
        &text,
        &[
            "missing.toml",
            "models.plant",
            "no_such_plant.toml",
            "does not exist",
        ],
    );
}

#[test]
fn nan_in_the_initial_state_is_rejected() {
    let text =
        scenario_text(1.0).replace("qdot = [0.0, 0.0, 0.0, 0.0]", "qdot = [0.0, nan, 0.0, 0.0]");
    expect_error(
        "nan",
        &text,
        &["nan.toml", "initial.qdot[1]", "NaN", "finite"],
    );
}

#[test]
fn missing_scenario_file_is_rejected() {
    let dir = scratch("nofile");
    let out = iorac(&[
        "run",
        &dir.join("absent.toml").display().to_string(),
        "--out",
        &dir.display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1);
    assert!(stderr.contains("absent.toml") && stderr.contains("cannot read"));
}

#[test]
fn reproduce_runs_every_scenario_of_a_directory_and_writes_the_report() {
    let dir = scratch("reproduce");
    let scen = dir.join("scenarios");
    std::fs::create_dir_all(&scen).expect("dir");
    write(
        &scen,
        "b_second.toml",
        &scenario_text(1.0).replace("name = \"short\"", "name = \"second\""),
    );
    write(
        &scen,
        "a_first.toml",
        &scenario_text(1.0).replace("name = \"short\"", "name = \"first\""),
    );
    std::fs::write(scen.join("notes.txt"), "not a scenario").expect("write");
    let out_dir = dir.join("out");
    let out = iorac(&[
        "reproduce",
        "--scenarios",
        &scen.display().to_string(),
        "--out",
        &out_dir.display().to_string(),
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = std::fs::read_to_string(out_dir.join("REPORT.md")).expect("report");
    let (a, b) = (
        report.find("## first").expect("first"),
        report.find("## second").expect("second"),
    );
    assert!(a < b, "scenarios in file-name order");
    assert!(report.contains("(a_first/first_overview.png)"), "{report}");
    for sub in ["a_first", "b_second"] {
        assert!(out_dir.join(sub).join("summary.json").exists());
        assert!(out_dir.join(sub).join("timeseries.csv").exists());
    }
    // an empty directory is an error
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).expect("dir");
    let out = iorac(&[
        "reproduce",
        "--scenarios",
        &empty.display().to_string(),
        "--out",
        &out_dir.display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no *.toml"));
    // an unknown --only name is an error that lists the scenarios
    let out = iorac(&[
        "reproduce",
        "--scenarios",
        &scen.display().to_string(),
        "--out",
        &out_dir.display().to_string(),
        "--only",
        "nosuch",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("nosuch") && stderr.contains("a_first, b_second"),
        "{stderr}"
    );
}

#[test]
fn an_output_path_that_is_a_file_is_rejected_before_the_run() {
    let dir = scratch("out_file");
    let path = write(&dir, "short.toml", &scenario_text(1.0));
    let file = dir.join("taken");
    std::fs::write(&file, "x").expect("write");
    let out = iorac(&[
        "run",
        &path,
        "--out",
        &file.display().to_string(),
        "--quiet",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("taken") && stderr.contains("directory"),
        "{stderr}"
    );
}
