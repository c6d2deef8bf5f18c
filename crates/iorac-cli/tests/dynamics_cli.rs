//! `iorac dynamics` end to end: the built binary's JSON is consistent (M symmetric,
//! Y pi = tau, tau = M a + C v + g) and equal to the library's numbers, and every bad input
//! exits non-zero with exactly one line on stderr naming the problem.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

use iorac_dynamics::urdf::model_from_urdf_file;
use iorac_dynamics::{inertia_matrix, Data};
use serde_json::Value;

fn data_file(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
        .display()
        .to_string()
}

/// Runs `iorac` with `args`, feeding `stdin` (if any) to its standard input.
fn iorac(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_iorac"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the iorac binary starts");
    {
        let mut input = child.stdin.take().expect("stdin is piped");
        if let Some(text) = stdin {
            input
                .write_all(text.as_bytes())
                .expect("stdin accepts the states");
        }
    }
    child.wait_with_output().expect("iorac finishes")
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .expect("a list of rows")
        .iter()
        .map(numbers)
        .collect()
}

fn mat_vec(m: &[Vec<f64>], x: &[f64]) -> Vec<f64> {
    m.iter()
        .map(|row| {
            assert_eq!(row.len(), x.len());
            row.iter().zip(x).map(|(a, b)| a * b).sum()
        })
        .collect()
}

fn assert_close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-12 * (1.0 + x.abs().max(y.abs())),
            "{what}[{i}]: {x} vs {y}"
        );
    }
}

/// Runs a good command and returns its parsed JSON.
fn good_run(args: &[&str], stdin: Option<&str>) -> Value {
    let out = iorac(args, stdin);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "iorac failed: {stderr}");
    assert!(stderr.is_empty(), "unexpected stderr: {stderr}");
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

#[test]
fn good_run_is_consistent_and_equals_the_library() {
    let urdf = data_file("arm3.urdf");
    let report = good_run(
        &[
            "dynamics",
            "--urdf",
            &urdf,
            "--states",
            &data_file("states.json"),
        ],
        None,
    );
    let model = model_from_urdf_file(std::path::Path::new(&urdf)).unwrap();
    let pi = model.parameters();
    assert_eq!(
        report["joint_names"],
        serde_json::json!(["shoulder", "elbow", "wrist"])
    );
    assert_eq!(
        report["parameter_names"],
        serde_json::json!(model.parameter_names())
    );
    assert_eq!(
        numbers(&report["parameters"]),
        pi,
        "parameters are printed exactly"
    );
    assert_eq!(numbers(&report["damping"]), [0.1, 0.0, 0.05]);
    assert_eq!(report["factorisation"], "christoffel");
    let states = report["states"].as_array().unwrap();
    assert_eq!(states.len(), 3);
    let mut data = Data::new(&model);
    for (k, s) in states.iter().enumerate() {
        let (q, qdot, v, a) = (
            numbers(&s["q"]),
            numbers(&s["qdot"]),
            numbers(&s["v"]),
            numbers(&s["a"]),
        );
        let m = matrix(&s["M"]);
        let c = matrix(&s["C"]);
        let g = numbers(&s["gravity"]);
        let tau = numbers(&s["tau"]);
        let y = matrix(&s["regressor"]);
        assert_eq!(m.len(), 3);
        for (i, row) in m.iter().enumerate() {
            assert_eq!(row.len(), 3);
            for (j, mij) in row.iter().enumerate() {
                assert!(
                    (mij - m[j][i]).abs() <= 1e-12 * row[i].abs(),
                    "M symmetric, state {k}"
                );
            }
        }
        // M is the library's M, bit for bit (JSON round-trips f64 exactly).
        let lib_m = inertia_matrix(&model, &mut data, &q).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(m[i][j], lib_m[(i, j)], "M[{i}][{j}], state {k}");
            }
        }
        assert_eq!(y.len(), 3);
        assert!(y.iter().all(|row| row.len() == pi.len()));
        assert_close(&mat_vec(&y, &pi), &tau, &format!("Y pi vs tau, state {k}"));
        let ma = mat_vec(&m, &a);
        let cv = mat_vec(&c, &v);
        let rhs: Vec<f64> = (0..3).map(|i| ma[i] + cv[i] + g[i]).collect();
        assert_close(&rhs, &tau, &format!("M a + C v + g vs tau, state {k}"));
        assert_close(&mat_vec(&c, &qdot), &numbers(&s["C_qdot"]), "C_qdot");
    }
    // Defaults: v = qdot and a = 0 where not given.
    assert_eq!(states[1]["v"], states[1]["qdot"]);
    assert_eq!(numbers(&states[1]["a"]), [0.0; 3]);
    assert_eq!(numbers(&states[2]["v"]), [1.2, 0.4, -0.5]);
    // At rest tau is the gravity torque, and gravity acts (the arm is not balanced).
    assert_eq!(states[0]["tau"], states[0]["gravity"]);
    assert!(numbers(&states[0]["gravity"]).iter().any(|x| x.abs() > 0.1));
}

#[test]
fn bare_array_on_stdin_and_body_jacobian_factorisation() {
    let urdf = data_file("arm3.urdf");
    let states = r#"[{"q": [0.4, -1.1, 0.7], "qdot": [0.3, -0.8, 1.2], "v": [1, 2, 3]}]"#;
    let christoffel = good_run(
        &["dynamics", "--urdf", &urdf, "--states", "-"],
        Some(states),
    );
    let body = good_run(
        &[
            "dynamics",
            "--urdf",
            &urdf,
            "--states",
            "-",
            "--factorisation",
            "body_jacobian",
        ],
        Some(states),
    );
    assert_eq!(body["factorisation"], "body_jacobian");
    let (sc, sb) = (&christoffel["states"][0], &body["states"][0]);
    // Same C qdot, different C.
    assert_close(&numbers(&sc["C_qdot"]), &numbers(&sb["C_qdot"]), "C_qdot");
    let (cc, cb) = (matrix(&sc["C"]), matrix(&sb["C"]));
    let diff = cc
        .iter()
        .flatten()
        .zip(cb.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(
        diff > 1e-6,
        "the factorisations should differ, max |dC| = {diff}"
    );
    // Y pi = tau holds for both.
    let pi = numbers(&body["parameters"]);
    assert_close(
        &mat_vec(&matrix(&sb["regressor"]), &pi),
        &numbers(&sb["tau"]),
        "Y pi",
    );
}

/// Runs a bad command; checks exit code 1, empty stdout and a one-line stderr containing
/// every `expected` piece; returns the line.
fn bad_run(args: &[&str], stdin: Option<&str>, expected: &[&str]) -> String {
    let out = iorac(args, stdin);
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(1), "exit code, stderr: {stderr}");
    assert!(out.stdout.is_empty(), "nothing on stdout");
    assert_eq!(stderr.lines().count(), 1, "exactly one line: {stderr:?}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    for piece in expected {
        assert!(stderr.contains(piece), "expected '{piece}' in: {stderr}");
    }
    stderr
}

#[test]
fn bad_urdf_inputs_give_one_line_errors() {
    let states = data_file("states.json");
    bad_run(
        &[
            "dynamics",
            "--urdf",
            "no/such/robot.urdf",
            "--states",
            &states,
        ],
        None,
        &["no/such/robot.urdf", "cannot read the file"],
    );
    bad_run(
        &[
            "dynamics",
            "--urdf",
            &data_file("malformed.urdf"),
            "--states",
            &states,
        ],
        None,
        &[
            "malformed.urdf",
            "not a valid URDF document",
            "closes <link> of line 8",
        ],
    );
    bad_run(
        &[
            "dynamics",
            "--urdf",
            &data_file("mimic.urdf"),
            "--states",
            &states,
        ],
        None,
        &[
            "mimic.urdf, joint 'elbow' (line 68)",
            "<mimic> joints are not supported",
        ],
    );
    bad_run(
        &[
            "dynamics",
            "--urdf",
            &data_file("arm3.urdf"),
            "--keep-link",
            "sensor",
            "--states",
            &states,
        ],
        None,
        &["arm3.urdf", "keep_links names 'sensor'"],
    );
}

/// A prismatic elbow, merged fixed links and the per-link regressor end to end; a
/// non-physical inertia loads with --allow-nonphysical-inertia and one warning line.
#[test]
fn prismatic_joints_merged_links_and_warnings() {
    let urdf = data_file("prismatic.urdf");
    let states = r#"[{"q": [0.4, 0.05, 0.7], "qdot": [0.3, -0.2, 1.2], "v": [1.2, 0.4, -0.5], "a": [-0.5, 0.25, 0.9]}]"#;
    let report = good_run(
        &["dynamics", "--urdf", &urdf, "--states", "-"],
        Some(states),
    );
    let joints = report["joints"].as_array().unwrap();
    assert_eq!(joints[1]["name"], "elbow");
    assert_eq!(joints[1]["type"], "prismatic");
    assert_eq!(joints[0]["type"], "revolute");
    assert_eq!(joints[0]["limits"]["effort"], 40.0);
    assert!(
        joints[1]["limits"]["lower"].is_null(),
        "no <limit>: no limit"
    );
    assert_eq!(
        report["merged_links"],
        serde_json::json!([{"link": "tool", "joint": "tool_mount", "body": "link2"}])
    );
    assert_eq!(report["parameter_names"].as_array().unwrap().len(), 30);
    let s = &report["states"][0];
    let tau = numbers(&s["tau"]);
    assert_close(
        &mat_vec(&matrix(&s["regressor"]), &numbers(&report["parameters"])),
        &tau,
        "Y pi",
    );
    assert_eq!(report["link_parameter_names"][30], "tool.m");
    assert_close(
        &mat_vec(
            &matrix(&s["link_regressor"]),
            &numbers(&report["link_parameters"]),
        ),
        &tau,
        "Y_link pi_link",
    );
    // --no-merge: the tool is a body and its columns are the per-link ones.
    let unmerged = good_run(
        &["dynamics", "--urdf", &urdf, "--no-merge", "--states", "-"],
        Some(states),
    );
    assert_eq!(unmerged["merged_links"], serde_json::json!([]));
    assert!(unmerged.get("link_regressor").is_none());
    let y = matrix(&unmerged["states"][0]["regressor"]);
    let yl = matrix(&s["link_regressor"]);
    for (r, (a, b)) in y.iter().zip(&yl).enumerate() {
        assert_close(a, b, &format!("row {r} of the per-link regressor"));
    }
    // A non-physical tensor: an error naming the link, or one warning line when allowed.
    let text = std::fs::read_to_string(&urdf).unwrap().replace(
        r#"ixx="0.0003" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0005""#,
        r#"ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0005""#,
    );
    let dir = std::env::temp_dir().join(format!("iorac-dynamics-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad_tool.urdf").display().to_string();
    std::fs::write(&bad, text).unwrap();
    // states from a file: the failing run exits before it would read standard input
    let states_file = dir.join("states.json").display().to_string();
    std::fs::write(&states_file, states).unwrap();
    bad_run(
        &["dynamics", "--urdf", &bad, "--states", &states_file],
        None,
        &[
            "link 'tool' (line 27) <inertial>",
            "triangle inequality",
            "--allow-nonphysical-inertia",
        ],
    );
    let out = iorac(
        &[
            "dynamics",
            "--urdf",
            &bad,
            "--allow-nonphysical-inertia",
            "--states",
            "-",
        ],
        Some(states),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("warning: URDF ") && stderr.contains("link 'tool'"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_states_give_one_line_errors() {
    let urdf = data_file("arm3.urdf");
    let args = ["dynamics", "--urdf", urdf.as_str(), "--states", "-"];
    bad_run(
        &[
            "dynamics",
            "--urdf",
            &urdf,
            "--states",
            "no/such/states.json",
        ],
        None,
        &["no/such/states.json", "cannot read the states file"],
    );
    bad_run(
        &args,
        Some("{\"states\": [}"),
        &["<stdin>: not valid JSON", "line 1"],
    );
    bad_run(
        &args,
        Some(
            r#"{"states": [{"q": [0, 0, 0], "qdot": [0, 0, 0]}, {"q": [0, 0, 0], "qd": [0, 0, 0]}]}"#,
        ),
        &["<stdin>: state 1: unknown key 'qd' (allowed: q, qdot, v, a, zeta, zeta_dot)"],
    );
    bad_run(
        &args,
        Some(r#"[{"q": [0, 0, 0], "qdot": [0, 0, 0]}, {"q": [0, 0], "qdot": [0, 0, 0]}]"#),
        &["<stdin>: state 1: 'q' has 2 entries, expected 3 (one per joint: shoulder, elbow, wrist)"],
    );
    bad_run(
        &args,
        Some(r#"[{"q": [0, 0, 0], "qdot": [0, 0, 0], "v": [1, 2, 3, 4]}]"#),
        &["state 0: 'v' has 4 entries, expected 3"],
    );
    bad_run(
        &args,
        Some(r#"[{"q": [0, 0, 0]}]"#),
        &["state 0: missing key 'qdot'"],
    );
}

#[test]
fn usage_errors_are_clap_errors_and_help_explains_the_conventions() {
    let out = iorac(&["dynamics", "--urdf", "x.urdf"], None);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--states"));
    let out = iorac(
        &[
            "dynamics",
            "--urdf",
            "x.urdf",
            "--states",
            "s.json",
            "--factorisation",
            "bogus",
        ],
        None,
    );
    assert_eq!(out.status.code(), Some(2));
    let out = iorac(&["dynamics", "--help"], None);
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    for piece in [
        "STATES",
        "parameter_names",
        "M(q) qddot + C(q, qdot) qdot + g(q) = tau",
        "body_jacobian",
    ] {
        assert!(help.contains(piece), "--help lacks '{piece}':\n{help}");
    }
}
